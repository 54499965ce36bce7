//! Time integration of x' = f(t, x): fixed-step classical Runge-Kutta (RK4) for the runs, and
//! an adaptive, error-controlled Dormand-Prince 5(4) method used in tests to check accuracy.
//!
//! Discontinuities (controller samples with their zero-order hold, timeline events, contact
//! with the mechanical stops, the end of a drive phase) are kept out of the steps by the
//! caller: it steps exactly to each sample and event time, and [`locate_crossing`] finds the
//! time at which a state event (a guard function changing sign) happens, so that the mode
//! switches between steps. Inside a step the right-hand side is smooth and evaluated at every
//! stage (forces are never held through a step).

/// A system x' = f(t, x).
pub trait System {
    /// Why the right-hand side cannot be evaluated (e.g. a model left its valid range).
    type Error;

    /// Writes f(t, x) into `dx`.
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), Self::Error>;
}

/// Scratch space of [`rk4_step`], so that stepping allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct Rk4Workspace {
    k: [Vec<f64>; 4],
    stage: Vec<f64>,
    /// `k[0]` already holds f(t, x) of the next step.
    first_stage_known: bool,
}

impl Rk4Workspace {
    /// Workspace for systems of dimension `n`.
    pub fn new(n: usize) -> Self {
        Rk4Workspace {
            k: std::array::from_fn(|_| vec![0.0; n]),
            stage: vec![0.0; n],
            first_stage_known: false,
        }
    }

    /// Supplies f(t, x) for the first stage of the next [`rk4_step`], which must start at the
    /// same t and x with the system unchanged; that step then skips one evaluation. For a
    /// caller that has just evaluated f there anyway (the simulation, when it records a row).
    pub fn provide_first_stage(&mut self, derivative: &[f64]) {
        if self.stage.len() != derivative.len() {
            *self = Rk4Workspace::new(derivative.len());
        }
        self.k[0].copy_from_slice(derivative);
        self.first_stage_known = true;
    }

    /// Forgets a first stage supplied by [`Self::provide_first_stage`] (the system changed).
    pub fn forget_first_stage(&mut self) {
        self.first_stage_known = false;
    }
}

/// One classical Runge-Kutta step of size `h` from (t, x); `x` is updated in place.
pub fn rk4_step<S: System>(
    system: &mut S,
    t: f64,
    x: &mut [f64],
    h: f64,
    w: &mut Rk4Workspace,
) -> Result<(), S::Error> {
    let n = x.len();
    if w.stage.len() != n {
        *w = Rk4Workspace::new(n);
    }
    let [k1, k2, k3, k4] = &mut w.k;
    let stage = &mut w.stage;
    if !std::mem::take(&mut w.first_stage_known) {
        system.derivative(t, x, k1)?;
    }
    // Each stage state x + c h k over zipped slices (no bounds checks in the loops).
    let stage_from = |stage: &mut [f64], k: &[f64], c: f64| {
        for ((s, &xi), &ki) in stage.iter_mut().zip(x.iter()).zip(k) {
            *s = xi + c * ki;
        }
    };
    stage_from(stage, k1, 0.5 * h);
    system.derivative(t + 0.5 * h, stage, k2)?;
    stage_from(stage, k2, 0.5 * h);
    system.derivative(t + 0.5 * h, stage, k3)?;
    stage_from(stage, k3, h);
    system.derivative(t + h, stage, k4)?;
    let sixth = h / 6.0;
    for ((((xi, &a), &b), &c), &d) in
        x.iter_mut().zip(k1.iter()).zip(k2.iter()).zip(k3.iter()).zip(k4.iter())
    {
        *xi += sixth * (a + 2.0 * (b + c) + d);
    }
    Ok(())
}

/// Tolerances and limits of [`dormand_prince`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance per component.
    pub relative: f64,
    /// Absolute tolerance per component.
    pub absolute: f64,
    /// Largest step \[s\].
    pub max_step: f64,
    /// Smallest step before giving up \[s\].
    pub min_step: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance { relative: 1e-10, absolute: 1e-12, max_step: 1e-3, min_step: 1e-14 }
    }
}

/// Why an adaptive integration failed.
#[derive(Debug, Clone, PartialEq)]
pub enum AdaptiveError<E> {
    /// The system's right-hand side failed.
    System(E),
    /// The step size fell below the minimum at time t (stiffness or a singularity).
    StepTooSmall(f64),
}

/// Integrates from `t0` to `t1` with the Dormand-Prince 5(4) pair and step-size control
/// (error per step below `tol`); `x` is updated in place. Returns the number of accepted
/// steps.
pub fn dormand_prince<S: System>(
    system: &mut S,
    t0: f64,
    t1: f64,
    x: &mut [f64],
    tol: &Tolerance,
) -> Result<usize, AdaptiveError<S::Error>> {
    // Butcher tableau of Dormand and Prince (1980).
    const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ];
    const B5: [f64; 7] =
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
    const B4: [f64; 7] = [
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ];
    let n = x.len();
    let mut k = vec![vec![0.0; n]; 7];
    let mut stage = vec![0.0; n];
    let mut next = vec![0.0; n];
    let mut t = t0;
    let mut h = tol.max_step.min(t1 - t0);
    let mut steps = 0;
    while t < t1 {
        h = h.min(t1 - t);
        if h < tol.min_step {
            return Err(AdaptiveError::StepTooSmall(t));
        }
        for s in 0..7 {
            for i in 0..n {
                stage[i] = x[i] + h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>();
            }
            let (done, rest) = k.split_at_mut(s);
            let _ = done;
            system.derivative(t + C[s] * h, &stage, &mut rest[0]).map_err(AdaptiveError::System)?;
        }
        let mut err: f64 = 0.0;
        for i in 0..n {
            let y5 = x[i] + h * (0..7).map(|j| B5[j] * k[j][i]).sum::<f64>();
            let y4 = x[i] + h * (0..7).map(|j| B4[j] * k[j][i]).sum::<f64>();
            next[i] = y5;
            let scale = tol.absolute + tol.relative * x[i].abs().max(y5.abs());
            err = err.max(((y5 - y4) / scale).abs());
        }
        if err <= 1.0 {
            t += h;
            x.copy_from_slice(&next);
            steps += 1;
        }
        let factor = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
        h = (h * factor).min(tol.max_step);
    }
    Ok(steps)
}

/// Finds where a guard changes sign within a step, by bisection on the step length.
///
/// `guard_after(h)` integrates a trial step of length `h` from the step's start and returns
/// whether the guard's sign has already changed at its end. Returns a step length `h` in
/// (0, `step`] at which the sign has just changed, to within `resolution` \[s\].
pub fn locate_crossing<E>(
    step: f64,
    resolution: f64,
    mut guard_after: impl FnMut(f64) -> Result<bool, E>,
) -> Result<f64, E> {
    let (mut lo, mut hi) = (0.0, step);
    while hi - lo > resolution {
        let mid = 0.5 * (lo + hi);
        if guard_after(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x'' = -x as a first-order system: exact solution cos t, -sin t.
    struct Oscillator;
    impl System for Oscillator {
        type Error = ();
        fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), ()> {
            dx[0] = x[1];
            dx[1] = -x[0];
            Ok(())
        }
    }

    fn rk4_error(h: f64) -> f64 {
        let mut x = [1.0, 0.0];
        let mut w = Rk4Workspace::new(2);
        let steps = (2.0 / h).round() as usize;
        for k in 0..steps {
            rk4_step(&mut Oscillator, k as f64 * h, &mut x, h, &mut w).unwrap();
        }
        (x[0] - 2f64.cos()).abs().max((x[1] + 2f64.sin()).abs())
    }

    /// Counts its evaluations.
    struct Counted(usize);
    impl System for Counted {
        type Error = ();
        fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), ()> {
            self.0 += 1;
            dx[0] = x[1] + t;
            dx[1] = -x[0] * x[0];
            Ok(())
        }
    }

    #[test]
    fn a_provided_first_stage_saves_one_evaluation_of_one_step_and_changes_nothing() {
        let (t, h) = (0.3, 0.05);
        let mut plain = [1.0, -0.5];
        let mut w = Rk4Workspace::new(2);
        let mut counted = Counted(0);
        rk4_step(&mut counted, t, &mut plain, h, &mut w).unwrap();
        assert_eq!(counted.0, 4);

        let mut reused = [1.0, -0.5];
        let mut first = [0.0; 2];
        Counted(0).derivative(t, &reused, &mut first).unwrap();
        let mut counted = Counted(0);
        w.provide_first_stage(&first);
        rk4_step(&mut counted, t, &mut reused, h, &mut w).unwrap();
        assert_eq!(counted.0, 3);
        assert_eq!(plain.map(f64::to_bits), reused.map(f64::to_bits));
        // Used once: the next step evaluates its own first stage.
        rk4_step(&mut counted, t + h, &mut reused, h, &mut w).unwrap();
        assert_eq!(counted.0, 7);
        // Forgotten: a wrong first stage supplied and withdrawn does no harm.
        let mut again = [1.0, -0.5];
        w.provide_first_stage(&[1e9, 1e9]);
        w.forget_first_stage();
        rk4_step(&mut Counted(0), t, &mut again, h, &mut w).unwrap();
        assert_eq!(again.map(f64::to_bits), plain.map(f64::to_bits));
    }

    #[test]
    fn rk4_converges_at_fourth_order() {
        let (e1, e2) = (rk4_error(0.02), rk4_error(0.01));
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.1, "observed order {order}");
    }

    #[test]
    fn dormand_prince_meets_its_tolerance() {
        let mut x = [1.0, 0.0];
        let tol = Tolerance { relative: 1e-10, absolute: 1e-12, ..Tolerance::default() };
        dormand_prince(&mut Oscillator, 0.0, 10.0, &mut x, &tol).unwrap();
        assert!((x[0] - 10f64.cos()).abs() < 1e-8 && (x[1] + 10f64.sin()).abs() < 1e-8);
    }

    #[test]
    fn crossing_is_located_to_resolution() {
        // Guard t - 0.3 within a step of 1.
        let h = locate_crossing::<()>(1.0, 1e-9, |h| Ok(h >= 0.3)).unwrap();
        assert!((h - 0.3).abs() <= 1e-9 && h >= 0.3);
    }
}
