//! The sampled closed loop of one head: the linearised plant of the design (eqs. 3-4, the
//! mass share of one magnet) under the discrete controller exactly as
//! [`super::levitation::LevitationController`] runs it, and its stability.
//!
//! The gains come from eigenvalue assignment on the *continuous* model
//! ([`super::design()`]); the controller that runs samples at f_s = 1 / T_s, holds its voltage
//! (zero-order hold), applies it one sample late, estimates the gap velocity with a DT1 stage
//! and integrates with forward Euler. Poles that are fast next to f_s, or next to the DT1's
//! 1 / T_d, give a sampled loop that is unstable although the continuous design is not, or
//! stable but barely damped: at 5 kHz, ten times the default poles give |z| = 0.991 (a decay
//! of 44 rad/s instead of the 600 rad/s asked for, ringing at 2300 rad/s) and twelve times
//! them |z| = 1.058. Either way the gains are so high that the amplifier saturates and the
//! gaps hit both stops. This module builds the sampled loop's transition matrix and its
//! eigenvalues so that such a design is refused ([`SampledLoop::check`]: spectral radius >= 1)
//! or warned about ([`SampledLoop::slow_decay_warning`]: stable, but decaying at less than
//! half the rate of the slowest requested pole) before anything is simulated.
//!
//! Even the default design is not realised exactly: the DT1 lag and the delay turn its poles
//! {-60, -120, -150, -250} rad/s into about -62 +- 18j and -201 +- 172j (and three fast ones,
//! about -2200, -11000 rad/s and z = 0). As T_s and T_d go to zero together the sampled loop
//! tends to the continuous design, z = exp(p T_s).
//!
//! # The model
//! Deviations from the design's operating point (delta0, 0, theta0, u0); at the sample t_k the
//! state is
//!
//! ```text
//! xi_k = [delta_k, delta'_k, theta_k,   plant at t_k (m, m/s, A)
//!         p_k,                          gap measured at the previous sample (m)
//!         v_{k-1},                      previous velocity estimate (m/s)
//!         x_I,k,                        integral state (m)
//!         d_k,                          voltage applied on [t_k, t_k+1), computed at t_k-1 (V)
//!         w_f,k]                        filtered set point (m)
//! ```
//!
//! and one sample is (levitation.rs, steps 2-6, without noise and limits):
//!
//! ```text
//! v_k      = a v_{k-1} + (1 - a) (delta_k - p_k) / T_s               a = exp(-T_s / T_d)
//! u_k      = k_w w_f,k - k_s1 delta_k - k_s2 v_k - k_s3 theta_k + k_r x_I,k
//! x_k+1    = Phi x_k + Gamma d_k       (x = [delta, delta', theta]; ZOH of the design's A, b)
//! p_k+1    = delta_k
//! v_k      -> the next sample's v_{k-1}
//! x_I,k+1  = x_I,k + T_s (w_f,k - delta_k) / T_i
//! d_k+1    = u_k                       (the one-sample computation delay)
//! w_f,k+1  = b w_f,k + (1 - b) w_k                                    b = exp(-T_s / T_w)
//! ```
//!
//! so xi_k+1 = F xi_k + g w_k with Phi = e^(A T_s) and Gamma = int_0^T_s e^(A s) ds b, A and b
//! the 3-state plant block of [`super::design::HeadLinearisation`]. With a suspension
//! ([`super::design::Suspension`]) the plant's two further states e, e' follow the filtered set
//! point (F is 10 x 10). The set-point filter is driven by w alone and feeds the loop without
//! being fed back, so its eigenvalue b is not one of the loop's: the stability of the loop is
//! that of the other states, F without the filter's row and column (the upper-left 7 x 7 block
//! without a suspension; [`SampledLoop::loop_matrix`]). The amplifier's limits, the anti-windup and the
//! sensor noise are not in it (a small-signal model), nor is the optional zero-power outer
//! loop (a slow loop that moves w).

use nalgebra::{Complex, DMatrix, DVector};
use serde_json::{json, Value};

use super::design::{ControllerDesign, Gains};
use super::placement;
use super::settings::ControllerSettings;

/// Most halvings of the poles tried by [`SampledLoop::realising_pole_scale`] (down to 2^-20).
const SCALE_HALVINGS: usize = 20;
/// Bisection steps of [`SampledLoop::realising_pole_scale`] (a relative width of 2^-30).
const SCALE_BISECTIONS: usize = 30;
/// A sampled loop realises its poles if it is stable and decays at least this fraction as fast
/// as the slowest requested pole ([`SampledLoop::realises`]).
pub const REALISED_DECAY_FRACTION: f64 = 0.5;

/// Why the sampled loop could not be built or is refused.
#[derive(Debug, Clone, PartialEq)]
pub enum SampledLoopError {
    /// A setting the sampled model needs is out of its domain, or the model is not finite
    /// (a sample period so long that e^(A T_s) overflows).
    Invalid(String),
    /// The sampled loop is unstable: spectral radius >= 1.
    Unstable {
        /// Sample frequency f_s \[Hz\].
        sample_frequency: f64,
        /// The loop's eigenvalues with |z| >= 1, largest first.
        eigenvalues: Vec<Complex<f64>>,
        /// Their s-plane equivalents ln z / T_s \[rad/s\].
        s_plane: Vec<Complex<f64>>,
        /// The largest |z|.
        spectral_radius: f64,
        /// The largest factor c <= 1 found for which the requested poles times c give a
        /// sampled loop that realises them ([`SampledLoop::realising_pole_scale`]), with the
        /// magnitude of the fastest pole so scaled \[rad/s\]; `None` if no slowing down to
        /// 2^-20 helps.
        stable_scale: Option<(f64, f64)>,
    },
}

impl std::fmt::Display for SampledLoopError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SampledLoopError::Invalid(why) => write!(f, "sampled closed loop: {why}"),
            SampledLoopError::Unstable {
                sample_frequency,
                eigenvalues,
                s_plane,
                spectral_radius,
                stable_scale,
            } => {
                // One of each conjugate pair, written re±imj.
                let list: Vec<String> = eigenvalues
                    .iter()
                    .zip(s_plane)
                    .filter(|(z, _)| z.im >= 0.0)
                    .map(|(z, s)| {
                        format!(
                            "z = {}, |z| = {:.4}, ln z / T_s = {} rad/s",
                            fmt_pair(*z, 4),
                            z.norm(),
                            fmt_pair(*s, 1)
                        )
                    })
                    .collect();
                write!(
                    f,
                    "sampled loop unstable: |z| = {spectral_radius:.4} >= 1 at \
                     {sample_frequency} Hz with one sample of delay ({}); ",
                    list.join("; ")
                )?;
                write!(f, "{}", advice(*stable_scale))
            }
        }
    }
}

/// What to do about poles the sampled loop does not realise, given the realising scale.
fn advice(stable_scale: Option<(f64, f64)>) -> String {
    match stable_scale {
        Some((c, fastest)) => format!(
            "the requested poles are too fast for the sample rate: scaled by {c:.3} (the \
             fastest at {fastest:.0} rad/s) the sampled loop is stable and decays as designed, \
             so slow them below about {fastest:.0} rad/s"
        ),
        None => "slowing the poles down (to 2^-20 of the requested ones) does not help; \
                 check `controller.derivative_time` and `controller.sample_frequency`"
            .to_string(),
    }
}

impl std::error::Error for SampledLoopError {}

/// A complex number and its conjugate with `digits` decimals: `0.9881`, `-0.1000±0.2000j`.
fn fmt_pair(z: Complex<f64>, digits: usize) -> String {
    if z.im == 0.0 {
        format!("{:.*}", digits, z.re)
    } else {
        format!("{:.*}±{:.*}j", digits, z.re, digits, z.im.abs())
    }
}

/// F without the filtered set point's row and column.
fn loop_block(f: &DMatrix<f64>) -> DMatrix<f64> {
    let keep: Vec<usize> =
        (0..f.nrows()).filter(|&i| i != SampledLoop::FILTERED_SET_POINT).collect();
    DMatrix::from_fn(keep.len(), keep.len(), |i, j| f[(keep[i], keep[j])])
}

/// The sampled closed loop of one head (module documentation): its transition matrix and the
/// eigenvalues of its feedback loop.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledLoop {
    /// Sample frequency f_s \[Hz\].
    pub sample_frequency: f64,
    /// Sample period T_s = 1 / f_s \[s\].
    pub sample_period: f64,
    /// Time constant T_d of the DT1 velocity estimate \[s\].
    pub derivative_time: f64,
    /// Time constant T_w of the P-T1 set-point filter \[s\].
    pub filter_time: f64,
    /// F of xi_k+1 = F xi_k + g w_k (8 x 8, states in the order of the index constants,
    /// [`Self::AIR_GAP`] ...; 10 x 10 with a suspension's e, e' last).
    pub transition_matrix: DMatrix<f64>,
    /// g of xi_k+1 = F xi_k + g w_k (8 entries, 10 with a suspension; only the filter's,
    /// 1 - b, is non-zero).
    pub set_point_input: DVector<f64>,
    /// Eigenvalues z of the feedback loop ([`Self::loop_matrix`]), by decreasing |z|, then
    /// by increasing imaginary part.
    pub eigenvalues: Vec<Complex<f64>>,
    /// The largest |z| of [`Self::eigenvalues`]: the loop is stable if it is below 1.
    pub spectral_radius: f64,
}

/// The discrete-time settings the sampled loop depends on.
#[derive(Debug, Clone, Copy)]
struct Timing {
    sample_frequency: f64,
    derivative_time: f64,
    filter_time: f64,
}

impl SampledLoop {
    /// Index of the air gap delta_k \[m\] in the state (module documentation).
    pub const AIR_GAP: usize = 0;
    /// Index of the gap velocity delta'_k \[m/s\].
    pub const GAP_VELOCITY: usize = 1;
    /// Index of the current linkage theta_k \[A\].
    pub const CURRENT_LINKAGE: usize = 2;
    /// Index of the gap measured at the previous sample, p_k \[m\].
    pub const PREVIOUS_GAP: usize = 3;
    /// Index of the previous sample's velocity estimate v_{k-1} \[m/s\].
    pub const VELOCITY_ESTIMATE: usize = 4;
    /// Index of the integral state x_I,k \[m\].
    pub const INTEGRAL: usize = 5;
    /// Index of the voltage d_k applied on \[t_k, t_k+1) \[V\].
    pub const APPLIED_VOLTAGE: usize = 6;
    /// Index of the filtered set point w_f,k \[m\].
    pub const FILTERED_SET_POINT: usize = 7;
    /// Number of states of the sampled model (without a suspension).
    pub const STATES: usize = 8;
    /// Number of states of the feedback loop without a suspension: the first seven (the
    /// set-point filter is outside it).
    pub const LOOP_STATES: usize = 7;

    /// The sampled loop of `design` run with the discrete-time `settings` (sample frequency
    /// f_s, DT1 time constant T_d, filter time constant T_w; the gains and T_i are the
    /// design's).
    pub fn new(
        design: &ControllerDesign,
        settings: &ControllerSettings,
    ) -> Result<SampledLoop, SampledLoopError> {
        let timing = Timing {
            sample_frequency: settings.sample_frequency,
            derivative_time: settings.derivative_time,
            filter_time: settings.filter_time,
        };
        SampledLoop::build(design, &design.gains, timing)
    }

    fn timing(&self) -> Timing {
        Timing {
            sample_frequency: self.sample_frequency,
            derivative_time: self.derivative_time,
            filter_time: self.filter_time,
        }
    }

    /// F and g of the module documentation for the plant of `design`, `gains` and `timing`,
    /// and the eigenvalues of F's loop block.
    fn build(
        design: &ControllerDesign,
        gains: &Gains,
        timing: Timing,
    ) -> Result<SampledLoop, SampledLoopError> {
        for (name, v) in [
            ("sample_frequency", timing.sample_frequency),
            ("derivative_time", timing.derivative_time),
            ("filter_time", timing.filter_time),
            ("integral_time", gains.integral_time),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(SampledLoopError::Invalid(format!(
                    "{name} must be positive, found {v}"
                )));
            }
        }
        // The same expressions as LevitationController::new.
        let ts = 1.0 / timing.sample_frequency;
        let a = (-ts / timing.derivative_time).exp();
        let b = (-ts / timing.filter_time).exp();
        // The plant: delta, delta', theta, then (with a suspension) e, e' at the end of the state
        // after the filtered set point.
        let (plant_a, plant_b) = design.plant_model();
        let (phi, gamma) = zero_order_hold(&plant_a, &plant_b, ts)?;
        let plant_states = plant_a.nrows();
        let at = |i: usize| if i < 3 { i } else { Self::STATES + i - 3 };
        let states = Self::STATES + plant_states - 3;
        let c = (1.0 - a) / ts;
        let ti = gains.integral_time;
        let [k1, k2, k3] = gains.k_s;
        let (gap, current) = (Self::AIR_GAP, Self::CURRENT_LINKAGE);
        let (previous, velocity) = (Self::PREVIOUS_GAP, Self::VELOCITY_ESTIMATE);
        let (integral, voltage) = (Self::INTEGRAL, Self::APPLIED_VOLTAGE);
        let filtered = Self::FILTERED_SET_POINT;
        let mut f = DMatrix::<f64>::zeros(states, states);
        for i in 0..plant_states {
            for j in 0..plant_states {
                f[(at(i), at(j))] = phi[(i, j)];
            }
            f[(at(i), voltage)] = gamma[i];
        }
        f[(previous, gap)] = 1.0;
        f[(velocity, velocity)] = a;
        f[(velocity, gap)] = c;
        f[(velocity, previous)] = -c;
        f[(integral, integral)] = 1.0;
        f[(integral, gap)] = -ts / ti;
        f[(integral, filtered)] = ts / ti;
        // u_k, with v_k written out.
        f[(voltage, gap)] = -k1 - k2 * c;
        f[(voltage, previous)] = k2 * c;
        f[(voltage, velocity)] = -k2 * a;
        f[(voltage, current)] = -k3;
        f[(voltage, integral)] = gains.k_r;
        f[(voltage, filtered)] = gains.k_w;
        f[(filtered, filtered)] = b;
        let mut g = DVector::<f64>::zeros(states);
        g[filtered] = 1.0 - b;
        if f.iter().any(|x| !x.is_finite()) {
            return Err(SampledLoopError::Invalid(format!(
                "the transition matrix at T_s = {ts:e} s is not finite"
            )));
        }
        let loop_block = loop_block(&f);
        let mut eigenvalues = placement::try_eigenvalues(&loop_block).ok_or_else(|| {
            SampledLoopError::Invalid(
                "the eigenvalues of the transition matrix were not found".into(),
            )
        })?;
        eigenvalues.sort_by(|x, y| y.norm().total_cmp(&x.norm()).then(x.im.total_cmp(&y.im)));
        let spectral_radius = eigenvalues.iter().map(|z| z.norm()).fold(0.0, f64::max);
        Ok(SampledLoop {
            sample_frequency: timing.sample_frequency,
            sample_period: ts,
            derivative_time: timing.derivative_time,
            filter_time: timing.filter_time,
            transition_matrix: f,
            set_point_input: g,
            eigenvalues,
            spectral_radius,
        })
    }

    /// F without the set-point filter's row and column: the feedback loop (the upper-left
    /// 7 x 7 block, and a suspension's states).
    pub fn loop_matrix(&self) -> DMatrix<f64> {
        loop_block(&self.transition_matrix)
    }

    /// Whether the sampled loop is stable: spectral radius below 1.
    pub fn is_stable(&self) -> bool {
        self.spectral_radius < 1.0
    }

    /// The decay rate of the loop's slowest eigenvalue, -ln(spectral radius) / T_s \[rad/s\]
    /// (negative for an unstable loop): a deviation dies out at least as fast as
    /// e^(-rate t), up to a constant.
    pub fn decay_rate(&self) -> f64 {
        -self.spectral_radius.ln() / self.sample_period
    }

    /// Whether the loop realises the requested poles `requested` \[rad/s\] in the sense this
    /// program checks: stable, and decaying at least [`REALISED_DECAY_FRACTION`] (half) as
    /// fast as the slowest requested pole, min |Re p|. (The poles themselves move: the DT1
    /// stage and the delay are not in the continuous design.)
    pub fn realises(&self, requested: &[Complex<f64>]) -> bool {
        let promised = requested.iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
        self.is_stable() && self.decay_rate() >= REALISED_DECAY_FRACTION * promised
    }

    /// The s-plane equivalent ln z / T_s \[rad/s\] of each eigenvalue (principal logarithm,
    /// imaginary part in (-pi f_s, pi f_s\]; real part -inf for |z| <= 1e-12, zero to
    /// rounding).
    pub fn s_plane(&self) -> Vec<Complex<f64>> {
        self.eigenvalues.iter().map(|z| s_equivalent(*z, self.sample_period)).collect()
    }

    /// The eigenvalue b = exp(-T_s / T_w) of the set-point filter, outside the loop.
    pub fn set_point_filter_pole(&self) -> f64 {
        self.transition_matrix[(Self::FILTERED_SET_POINT, Self::FILTERED_SET_POINT)]
    }

    /// `Ok(())` if the loop is stable; otherwise [`SampledLoopError::Unstable`] with the
    /// eigenvalues on or outside the unit circle and the scale of the poles that would be
    /// realised ([`Self::realising_pole_scale`]). `design` is the design this loop was built
    /// from.
    pub fn check(&self, design: &ControllerDesign) -> Result<(), SampledLoopError> {
        if self.is_stable() {
            return Ok(());
        }
        let eigenvalues: Vec<Complex<f64>> =
            self.eigenvalues.iter().copied().filter(|z| z.norm() >= 1.0).collect();
        let s_plane = eigenvalues.iter().map(|z| s_equivalent(*z, self.sample_period)).collect();
        Err(SampledLoopError::Unstable {
            sample_frequency: self.sample_frequency,
            eigenvalues,
            s_plane,
            spectral_radius: self.spectral_radius,
            stable_scale: self.scale_and_fastest(design),
        })
    }

    /// A warning for a loop that is stable but does not realise the design's requested poles
    /// ([`Self::realises`]): how slowly it decays, and the scale of the poles that would be
    /// realised. `None` if the loop realises them or is unstable ([`Self::check`] refuses
    /// that).
    pub fn slow_decay_warning(&self, design: &ControllerDesign) -> Option<String> {
        let promised_poles = design.promised_poles(&design.gains, &design.requested_poles);
        if !self.is_stable() || self.realises(&promised_poles) {
            return None;
        }
        let promised = promised_poles.iter().map(|p| -p.re).fold(f64::INFINITY, f64::min);
        let slowest = if design.suspension.is_some() {
            "the continuous design's slowest pole (with the suspension)"
        } else {
            "the slowest requested pole"
        };
        Some(format!(
            "the sampled loop decays at only {:.1} rad/s (|z| = {:.4}), less than half the \
             {promised:.0} rad/s of {slowest}: at {} Hz with one sample of \
             delay the discrete loop does not realise these poles, and the amplifier's limits \
             may keep it from levitating at all; {}",
            self.decay_rate(),
            self.spectral_radius,
            self.sample_frequency,
            advice(self.scale_and_fastest(design))
        ))
    }

    fn scale_and_fastest(&self, design: &ControllerDesign) -> Option<(f64, f64)> {
        self.realising_pole_scale(design).map(|c| {
            let fastest = design.requested_poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
            (c, c * fastest)
        })
    }

    /// The largest factor c in (0, 1\] found for which the design's requested poles times c
    /// (gains by the same eigenvalue assignment on the same plant, this loop's timing) give a
    /// sampled loop that realises them ([`Self::realises`]): c = 1 if this one does; else the
    /// poles are halved until the loop realises them (at most 20 times) and the boundary is
    /// bisected (30 steps) between that scale and the next larger one. `None` if no scale down
    /// to 2^-20 does. Realisation need not be monotonic in c: the result is a scale that
    /// works, close to one that does not. At most 51 designs, each an Ackermann step (with a
    /// suspension, a 4 x 4 linear solve), a 3 x 3 (5 x 5) matrix exponential and 7 x 7 (9 x 9)
    /// eigenvalues.
    pub fn realising_pole_scale(&self, design: &ControllerDesign) -> Option<f64> {
        let timing = self.timing();
        let realised = |c: f64| -> bool {
            let poles: Vec<Complex<f64>> = design.requested_poles.iter().map(|p| p * c).collect();
            let Ok(gains) = design.gains_for(&poles) else {
                return false;
            };
            let promised = design.promised_poles(&gains, &poles);
            SampledLoop::build(design, &gains, timing).is_ok_and(|l| l.realises(&promised))
        };
        if realised(1.0) {
            return Some(1.0);
        }
        let mut hi = 1.0; // not realised
        let mut lo = None; // realised
        for _ in 0..SCALE_HALVINGS {
            let c = 0.5 * hi;
            if realised(c) {
                lo = Some(c);
                break;
            }
            hi = c;
        }
        let mut lo = lo?;
        for _ in 0..SCALE_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if realised(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(lo)
    }

    /// The sampled loop as JSON, the `sampled_loop` member of [`ControllerDesign::to_json`]:
    /// `sample_frequency` (Hz), `sample_period` (s), `delay_samples` (1), `derivative_time`
    /// and `filter_time` (s), `eigenvalues` (z, `[[re, im], ...]`, by decreasing |z|),
    /// `magnitudes` (|z|), `s_plane` (ln z / T_s as `[re, im]` in rad/s; `null` for
    /// |z| <= 1e-12),
    /// `spectral_radius`, `stable`, `decay_rate` (rad/s, [`Self::decay_rate`]) and
    /// `set_point_filter_pole` (b, outside the loop).
    pub fn to_json(&self) -> Value {
        let pair = |z: &Complex<f64>| -> Value {
            if z.re.is_finite() && z.im.is_finite() {
                json!([z.re, z.im])
            } else {
                Value::Null
            }
        };
        json!({
            "sample_frequency": self.sample_frequency,
            "sample_period": self.sample_period,
            "delay_samples": 1,
            "derivative_time": self.derivative_time,
            "filter_time": self.filter_time,
            "eigenvalues": self.eigenvalues.iter().map(pair).collect::<Vec<_>>(),
            "magnitudes": self.eigenvalues.iter().map(|z| z.norm()).collect::<Vec<_>>(),
            "s_plane": self.s_plane().iter().map(pair).collect::<Vec<_>>(),
            "spectral_radius": self.spectral_radius,
            "stable": self.is_stable(),
            "decay_rate": self.decay_rate(),
            "set_point_filter_pole": self.set_point_filter_pole(),
        })
    }
}

/// Eigenvalues below this magnitude are zero to rounding: their s-plane equivalent is -inf.
const ZERO_EIGENVALUE: f64 = 1e-12;

/// ln z / T_s \[rad/s\] (principal logarithm); real part -inf for |z| <= 1e-12.
fn s_equivalent(z: Complex<f64>, ts: f64) -> Complex<f64> {
    if z.norm() <= ZERO_EIGENVALUE {
        return Complex::new(f64::NEG_INFINITY, 0.0);
    }
    Complex::new(z.norm().ln(), z.im.atan2(z.re)) / ts
}

/// Largest entry of \[\[A, b\], \[0, 0\]\] T_s for which the zero-order hold is computed: a
/// sample period a million times the plant's time scale is refused rather than exponentiated.
const MAX_EXPONENT_ENTRY: f64 = 1e6;

/// Phi = e^(A T) and Gamma = int_0^T e^(A s) ds b, from the exponential of the augmented
/// matrix M = \[\[A, b\], \[0, 0\]\] T (Van Loan), balanced first (a diagonal similarity of
/// powers of two, found on M divided by its largest entry so that no norm overflows, and
/// undone exactly afterwards) so that states in m, m/s and A do not spoil the Pade
/// approximation. `t` \[s\]; an error if the result is not finite or M is out of all
/// proportion (an entry beyond 1e6).
pub fn zero_order_hold(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    t: f64,
) -> Result<(DMatrix<f64>, DVector<f64>), SampledLoopError> {
    let n = a.nrows();
    let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
    for i in 0..n {
        for j in 0..n {
            m[(i, j)] = a[(i, j)] * t;
        }
        m[(i, n)] = b[i] * t;
    }
    let out_of_proportion = || {
        SampledLoopError::Invalid(format!(
            "the plant's zero-order-hold discretisation at T_s = {t:e} s is not finite (the \
             sample period is out of all proportion to the plant)"
        ))
    };
    let amax = m.amax();
    if !(amax.is_finite() && amax <= MAX_EXPONENT_ENTRY) {
        return Err(out_of_proportion());
    }
    if amax > 0.0 {
        let mut unit = &m / amax;
        let d = nalgebra::linalg::balancing::balance_parlett_reinsch(&mut unit);
        m = DMatrix::from_fn(n + 1, n + 1, |i, j| m[(i, j)] * d[j] / d[i]);
        let mut e = m.exp();
        nalgebra::linalg::balancing::unbalance(&mut e, &d);
        m = e;
    } else {
        m = DMatrix::identity(n + 1, n + 1);
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(out_of_proportion());
    }
    let phi = m.view((0, 0), (n, n)).clone_owned();
    let gamma = DVector::from_fn(n, |i, _| m[(i, n)]);
    Ok((phi, gamma))
}
