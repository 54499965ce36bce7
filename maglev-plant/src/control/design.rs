//! Operating point, linearised plant and gains of one levitation controller (paper III.B-C).
//!
//! # Plant
//! One support magnet carries a quarter of the vehicle (paper III.B.1): a one-degree-of-freedom
//! system with states gap delta \[m\], gap velocity delta' \[m/s\] and current linkage theta \[A\],
//! driven by the coil voltage u \[V\]:
//!
//! ```text
//! m delta''  = -F(theta, delta) - f_h (delta_A - delta) + m g                      (eq. 4)
//! u          = R theta / N + dpsi/dtheta theta' + dpsi/ddelta delta'               (eq. 3)
//! ```
//!
//! F > 0 attracts the magnet toward the rail, so it shrinks the gap; the gap grows when the
//! vehicle falls (docs/formats.md). The motor normal-force term -f_h (delta_A - delta) is the
//! deviation of an attractive force that weakens with the gap (slope f_h = 130 N/mm about
//! delta_A = 2.5 mm); set f_h = 0 to leave it out.
//!
//! # Controller (Fig. 7)
//! With the integral element T_i x_I' = w - delta the controller's state is
//! z = \[delta, delta', theta, x_I\] and its law
//!
//! ```text
//! u = u_ff + k_w w_f - k_s^T x_s + k_r x_I,   x_s = [delta, delta', theta]
//! ```
//!
//! * k_s (3 entries) and k_r come from eigenvalue assignment on the linearised, augmented
//!   4-state system (Ackermann's formula, [`super::placement::ackermann`]): with
//!   z' = A z + b u and u = -K z, K = \[k_s1, k_s2, k_s3, -k_r\].
//! * k_w = k_s1, so that the proportional path acts on the error: k_w w_f - k_s1 delta =
//!   k_s1 (w_f - delta). k_w does not move the poles (w_f is an input).
//! * u_ff = u0 + k_s3 theta0 is a constant feed-forward (this program's choice, not drawn in
//!   Fig. 7): with it the design operating point (delta0, 0, theta0) is an equilibrium with
//!   x_I = 0, so the integrator starts from zero at switch-on and only has to take up what the
//!   model does not know (load, normal force, model error). Without it the integrator would
//!   have to wind up to x_I = u_ff / k_r first; the closed-loop poles are the same either way.
//!
//! # A magnet module on a suspension
//! On a vehicle whose magnets sit on modules hung from the carriage by vertical spring-dampers
//! ([`Suspension`]), the magnet carries the module m_1 directly and its share of the carriage
//! m_2 through the spring k and damper c. With e the carriage's height over the module's (from
//! their rest), the plant has five states x = \[delta, delta', theta, e, e'\]:
//!
//! ```text
//! m_1 delta'' = (f_h - F_d) delta - F_t theta - k e - c e'
//! m_2 (e'' - delta'') = -k e - c e'
//! ```
//!
//! and the controller, which measures delta, delta' and theta only, has the same four gains.
//! With six closed-loop eigenvalues and four gains the design ([`design_with_suspension`])
//! assigns the four requested poles exactly: det(sI - A + b K) = det(sI - A) (1 + K (sI - A)^-1
//! b) is affine in K, so the four conditions K (p_i I - A)^-1 b = -1 (real and imaginary parts
//! of one pole of each conjugate pair) are four linear equations for the four gains. The other
//! two eigenvalues, the carriage bouncing on its spring, fall where those gains put them (the
//! design reports them; the whole vehicle's loop is checked by the simulation crate).
//!
//! The eigenvalue assignment is done on a scaled system (states, input and time scaled to
//! order one, see [`design`]) so that Ackermann's formula stays well conditioned for any
//! magnet; the closed-loop poles reported are the eigenvalues of the unscaled closed-loop
//! matrix A - b K computed afresh ([`super::placement::eigenvalues`]).

use nalgebra::{Complex, DMatrix, DVector};
use serde_json::{json, Value};

use super::placement::{self, PlacementError};
use super::sampled::{SampledLoop, SampledLoopError};
use super::settings::ControllerSettings;
use crate::magnet::{MagnetInput, MagnetModel, MagnetOutput, OutOfRange};

use maglev_geometry::Num;
pub use maglev_geometry::STANDARD_GRAVITY;

/// Mechanical parameters of the 1-DOF plant of eq. 4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParameters {
    /// Mass m carried by this magnet \[kg\] (paper: a quarter of the vehicle's total mass).
    pub mass: f64,
    /// Gravitational acceleration g \[m/s^2\].
    pub gravity: f64,
    /// Slope f_h of the motor normal force \[N/m\] (paper: 130 N/mm = 1.3e5 N/m); 0 leaves the
    /// term out.
    pub normal_force_slope: f64,
    /// Gap delta_A about which the normal force is linearised \[m\] (paper: 2.5 mm).
    pub normal_force_gap: f64,
}

impl PlantParameters {
    /// A quarter of `total_mass` \[kg\] with the paper's motor normal force (f_h = 130 N/mm,
    /// delta_A = 2.5 mm) and g = 9.81 m/s^2.
    pub fn quarter_vehicle(total_mass: f64) -> Self {
        PlantParameters {
            mass: total_mass / 4.0,
            gravity: STANDARD_GRAVITY,
            normal_force_slope: 130.0e3,
            normal_force_gap: 2.5e-3,
        }
    }

    /// `mass` \[kg\] per magnet without the motor normal-force term (f_h = 0).
    pub fn without_motor(mass: f64) -> Self {
        PlantParameters {
            mass,
            gravity: STANDARD_GRAVITY,
            normal_force_slope: 0.0,
            normal_force_gap: 2.5e-3,
        }
    }

    /// The lift force F \[N\] that holds the magnet in equilibrium at gap `air_gap` \[m\]:
    /// F = m g - f_h (delta_A - delta) (eq. 4 with delta'' = 0).
    pub fn required_lift(&self, air_gap: f64) -> f64 {
        self.mass * self.gravity - self.normal_force_slope * (self.normal_force_gap - air_gap)
    }

    /// Gap acceleration delta'' \[m/s^2\] of eq. 4 for lift force `lift_force` \[N\] at gap
    /// `air_gap` \[m\].
    pub fn gap_acceleration(&self, lift_force: f64, air_gap: f64) -> f64 {
        (-lift_force - self.normal_force_slope * (self.normal_force_gap - air_gap)
            + self.mass * self.gravity)
            / self.mass
    }

    fn validate(&self) -> Result<(), DesignError> {
        let ok = self.mass > 0.0
            && self.mass.is_finite()
            && self.gravity.is_finite()
            && self.normal_force_slope.is_finite()
            && self.normal_force_gap.is_finite();
        if ok {
            Ok(())
        } else {
            Err(DesignError::InvalidParameter(format!(
                "plant parameters must be finite with a positive mass: {self:?}"
            )))
        }
    }
}

/// What the design is asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    /// Set-point gap delta0 of the operating point \[m\] (paper: 2.5 mm).
    pub set_point: f64,
    /// The four closed-loop poles \[rad/s\] of the augmented system (default
    /// {-60, -120, -150, -250}); complex poles in conjugate pairs.
    pub poles: Vec<Complex<f64>>,
    /// Integral time T_i of the integral element \[s\] (default 1 s).
    pub integral_time: f64,
}

impl DesignSpec {
    /// The default closed-loop poles {-60, -120, -150, -250} rad/s.
    pub fn default_poles() -> Vec<Complex<f64>> {
        [-60.0, -120.0, -150.0, -250.0].iter().map(|&re| Complex::new(re, 0.0)).collect()
    }
}

impl Default for DesignSpec {
    fn default() -> Self {
        DesignSpec { set_point: 2.5e-3, poles: DesignSpec::default_poles(), integral_time: 1.0 }
    }
}

/// Why no controller could be designed.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignError {
    /// The magnet model rejected an input.
    Magnet(OutOfRange),
    /// F(theta, delta0) = required lift has no solution on the rising branch of F in theta
    /// within the model's range.
    NoOperatingPoint {
        /// The set-point gap \[m\].
        air_gap: f64,
        /// The lift force needed there \[N\].
        required_lift: f64,
        /// Details.
        reason: String,
    },
    /// Pole assignment failed (invalid poles or uncontrollable plant).
    Placement(PlacementError),
    /// A parameter is out of its domain.
    InvalidParameter(String),
}

impl std::fmt::Display for DesignError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DesignError::Magnet(e) => write!(f, "controller design: {e}"),
            DesignError::NoOperatingPoint { air_gap, required_lift, reason } => write!(
                f,
                "controller design: no operating point at gap {:.4} mm (lift force needed \
                 {required_lift:.3} N): {reason}",
                air_gap * 1e3
            ),
            DesignError::Placement(e) => write!(f, "controller design: {e}"),
            DesignError::InvalidParameter(why) => write!(f, "controller design: {why}"),
        }
    }
}

impl std::error::Error for DesignError {}

impl From<PlacementError> for DesignError {
    fn from(e: PlacementError) -> Self {
        DesignError::Placement(e)
    }
}

/// The operating point of one magnet (eq. 4 and eq. 3 in equilibrium).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    /// Gap delta0 \[m\].
    pub air_gap: f64,
    /// Current linkage theta0 \[A\] with F(theta0, delta0) = m g - f_h (delta_A - delta0).
    pub current_linkage: f64,
    /// Coil current i0 = theta0 / N \[A\].
    pub current: f64,
    /// Voltage u0 = R theta0 / N \[V\].
    pub voltage: f64,
    /// Lift force F(theta0, delta0) \[N\].
    pub lift_force: f64,
}

/// The plant linearised at the operating point, augmented with the integral element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadLinearisation {
    /// dF/dtheta at the operating point \[N/A\].
    pub dforce_dcurrent_linkage: f64,
    /// dF/ddelta \[N/m\].
    pub dforce_dair_gap: f64,
    /// dpsi/dtheta \[Wb/A\].
    pub dflux_dcurrent_linkage: f64,
    /// dpsi/ddelta \[Wb/m\].
    pub dflux_dair_gap: f64,
    /// A of z' = A z + b u for z = \[delta, delta', theta, x_I\] (x_I' = (w - delta) / T_i with
    /// w as an external input):
    /// ```text
    /// [ 0                  1                     0                 0 ]
    /// [ (f_h - F_d)/m      0                     -F_t/m            0 ]
    /// [ 0                  -psi_d/psi_t          -R/(N psi_t)      0 ]
    /// [ -1/T_i             0                     0                 0 ]
    /// ```
    /// (F_t = dF/dtheta, F_d = dF/ddelta, psi_t = dpsi/dtheta, psi_d = dpsi/ddelta). The
    /// upper-left 3 x 3 block is the plant alone.
    pub state_matrix: [[f64; 4]; 4],
    /// b = \[0, 0, 1/psi_t, 0\] \[A/(V s)\].
    pub input_vector: [f64; 4],
}

impl HeadLinearisation {
    /// A as a matrix (4 x 4, augmented) or, with `plant_only`, its 3 x 3 plant block.
    pub fn a_matrix(&self, plant_only: bool) -> DMatrix<f64> {
        let n = if plant_only { 3 } else { 4 };
        DMatrix::from_fn(n, n, |i, j| self.state_matrix[i][j])
    }

    /// b as a vector (4 entries, or 3 with `plant_only`).
    pub fn b_vector(&self, plant_only: bool) -> DVector<f64> {
        let n = if plant_only { 3 } else { 4 };
        DVector::from_fn(n, |i, _| self.input_vector[i])
    }
}

/// Gains of the state controller of Fig. 7.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// k_s = [k_delta \[V/m\], k_velocity \[V s/m\], k_theta \[V/A\]] on x_s = \[delta, delta', theta\].
    pub k_s: [f64; 3],
    /// k_r, gain of the integral state x_I \[V/m\].
    pub k_r: f64,
    /// k_w, gain of the filtered set point w_f \[V/m\]; k_w = k_s\[0\].
    pub k_w: f64,
    /// Integral time T_i the gains were designed for \[s\].
    pub integral_time: f64,
    /// Constant feed-forward u_ff = u0 + k_s3 theta0 \[V\] (see the module documentation).
    pub feed_forward: f64,
}

impl Gains {
    /// The continuous control law u = u_ff + k_w w_f - k_s^T x_s + k_r x_I \[V\], before the
    /// amplifier's limits. `filtered_set_point` w_f \[m\]; `state` x_s = [delta \[m\], delta'
    /// \[m/s\], theta \[A\]]; `integral` x_I \[m\].
    pub fn voltage(&self, filtered_set_point: f64, state: [f64; 3], integral: f64) -> f64 {
        self.feed_forward + self.k_w * filtered_set_point
            - self.k_s[0] * state[0]
            - self.k_s[1] * state[1]
            - self.k_s[2] * state[2]
            + self.k_r * integral
    }

    /// The feedback row K of u = -K z on z = \[delta, delta', theta, x_I\]: \[k_s, -k_r\].
    pub fn feedback_row(&self) -> [f64; 4] {
        [self.k_s[0], self.k_s[1], self.k_s[2], -self.k_r]
    }
}

/// A magnet's module on a vertical spring-damper under its share of the carriage: the
/// two-mass plant of a design with a suspension (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Suspension {
    /// Mass m_1 of the module the magnet is on \[kg\].
    pub module_mass: f64,
    /// The carriage's share m_2 carried by this module's spring \[kg\].
    pub carried_mass: f64,
    /// Spring stiffness k \[N/m\].
    pub stiffness: f64,
    /// Damping c \[N s/m\].
    pub damping: f64,
}

/// A complete levitation-controller design for one magnet, mass and operating point.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerDesign {
    /// The operating point.
    pub operating_point: OperatingPoint,
    /// The plant the design was made for.
    pub plant: PlantParameters,
    /// Coil turns N.
    pub turns: f64,
    /// Coil resistance R \[ohm\].
    pub resistance: f64,
    /// The linearised plant (of the whole mass m as one body; the magnet's partial derivatives
    /// also serve the two-mass plant of [`Self::suspension`]).
    pub linearisation: HeadLinearisation,
    /// The module's suspension, if the design was made for the two-mass plant
    /// ([`design_with_suspension`]); `plant.mass` is then m_1 + m_2.
    pub suspension: Option<Suspension>,
    /// The closed-loop poles asked for \[rad/s\], sorted (see [`sort_poles`](crate::control::sort_poles)).
    pub requested_poles: Vec<Complex<f64>>,
    /// Eigenvalues of the plant alone (3 states, or 5 with a suspension; without the
    /// integrator, whose open-loop pole is s = 0) \[rad/s\].
    pub open_loop_poles: Vec<Complex<f64>>,
    /// The gains.
    pub gains: Gains,
    /// Eigenvalues of the closed-loop matrix A - b K \[rad/s\] (4, or 6 with a suspension),
    /// computed by the eigenvalue solver (not copied from the request).
    pub closed_loop_poles: Vec<Complex<f64>>,
    /// The sampled closed loop (controller at its sample rate with its one-sample delay, DT1
    /// velocity estimate and P-T1 set-point filter) once [`Self::check_sampled_loop`] has built
    /// it; `None` from [`design`], which knows nothing of the sample rate.
    pub sampled_loop: Option<SampledLoop>,
}

impl ControllerDesign {
    /// The plant's A and b: of x = \[delta, delta', theta\], or with a suspension of
    /// x = \[delta, delta', theta, e, e'\] (module documentation).
    pub fn plant_model(&self) -> (DMatrix<f64>, DVector<f64>) {
        let (a, b) = augmented_model(&self.linearisation, self.suspension.as_ref());
        let keep: Vec<usize> = (0..a.nrows()).filter(|&i| i != INTEGRAL_STATE).collect();
        let a = DMatrix::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
        let b = DVector::from_fn(keep.len(), |i, _| b[keep[i]]);
        (a, b)
    }

    /// The closed-loop matrix A - b K of z = \[delta, delta', theta, x_I\] (w held constant), or
    /// with a suspension of z = \[delta, delta', theta, x_I, e, e'\].
    pub fn closed_loop_matrix(&self) -> DMatrix<f64> {
        self.closed_loop_matrix_with(&self.gains)
    }

    /// As [`Self::closed_loop_matrix`], with other gains.
    fn closed_loop_matrix_with(&self, gains: &Gains) -> DMatrix<f64> {
        let (a, b) = augmented_model(&self.linearisation, self.suspension.as_ref());
        let mut k = DVector::zeros(a.nrows());
        k.rows_mut(0, 4).copy_from_slice(&gains.feedback_row());
        a - b * k.transpose()
    }

    /// The continuous closed-loop poles a sampled loop with `gains` (made for `requested`) is
    /// held to \[rad/s\]: the requested ones; with a suspension, all six eigenvalues of the
    /// two-mass loop, since the carriage's bounce, which the gains cannot place, may be slower.
    pub(crate) fn promised_poles(
        &self,
        gains: &Gains,
        requested: &[Complex<f64>],
    ) -> Vec<Complex<f64>> {
        match self.suspension {
            None => requested.to_vec(),
            Some(_) => placement::eigenvalues(&self.closed_loop_matrix_with(gains)),
        }
    }

    /// The gains that assign `poles` \[rad/s\] on this design's plant (with or without its
    /// suspension), at its operating point and integral time.
    pub fn gains_for(&self, poles: &[Complex<f64>]) -> Result<Gains, DesignError> {
        let ti = self.gains.integral_time;
        match &self.suspension {
            None => place(&self.plant, &self.operating_point, &self.linearisation, poles, ti),
            Some(s) => place_with_suspension(
                &self.plant,
                &self.operating_point,
                &self.linearisation,
                s,
                poles,
                ti,
            ),
        }
    }

    /// Largest distance between a requested pole and the closest computed closed-loop pole,
    /// relative to the requested pole's magnitude.
    pub fn pole_placement_error(&self) -> f64 {
        let mut free: Vec<Complex<f64>> = self.closed_loop_poles.clone();
        let mut worst: f64 = 0.0;
        for p in &self.requested_poles {
            let (idx, d) = free
                .iter()
                .enumerate()
                .map(|(i, q)| (i, (q - p).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .expect("as many computed poles as requested");
            free.swap_remove(idx);
            worst = worst.max(d / p.norm().max(f64::MIN_POSITIVE));
        }
        worst
    }

    /// Slope d(theta)/d(delta) \[A/m\] of the equilibrium current linkage along the equilibrium
    /// gap, at the operating point: (f_h - dF/ddelta) / (dF/dtheta). Used to scale the
    /// zero-power outer loop.
    pub fn equilibrium_slope(&self) -> f64 {
        let l = &self.linearisation;
        (self.plant.normal_force_slope - l.dforce_dair_gap) / l.dforce_dcurrent_linkage
    }

    /// Incremental inductance N dpsi/dtheta at the operating point \[H\].
    pub fn inductance(&self) -> f64 {
        self.turns * self.linearisation.dflux_dcurrent_linkage
    }

    /// Builds the sampled closed loop of this design run with the discrete-time `settings`
    /// ([`SampledLoop::new`]), keeps it in [`Self::sampled_loop`] (also when it is unstable,
    /// for reporting) and refuses an unstable one: [`SampledLoopError::Unstable`] names the
    /// eigenvalues on or outside the unit circle and the slower poles that would do.
    pub fn check_sampled_loop(
        &mut self,
        settings: &ControllerSettings,
    ) -> Result<&SampledLoop, SampledLoopError> {
        let sampled = SampledLoop::new(self, settings)?;
        let verdict = sampled.check(self);
        let sampled = self.sampled_loop.insert(sampled);
        verdict.map(|()| &*sampled)
    }

    /// The warning of [`SampledLoop::slow_decay_warning`] for the checked sampled loop, if any.
    pub fn sampled_loop_warning(&self) -> Option<String> {
        self.sampled_loop.as_ref().and_then(|l| l.slow_decay_warning(self))
    }

    /// The design as JSON, for `maglev design`: keys `operating_point`, `open_loop_poles`,
    /// `gains`, `closed_loop_poles` (pole lists as `[[re, im], ...]` in rad/s) and, in
    /// addition, `requested_poles`, `pole_placement_error`, `plant`, `linearisation` and, once
    /// checked, `sampled_loop` ([`SampledLoop::to_json`]).
    pub fn to_json(&self) -> Value {
        let poles = |ps: &[Complex<f64>]| -> Value {
            Value::Array(ps.iter().map(|p| json!([p.re, p.im])).collect())
        };
        let op = &self.operating_point;
        let g = &self.gains;
        let l = &self.linearisation;
        let mut value = json!({
            "operating_point": {
                "air_gap": op.air_gap,
                "current_linkage": op.current_linkage,
                "current": op.current,
                "voltage": op.voltage,
                "lift_force": op.lift_force,
            },
            "open_loop_poles": poles(&self.open_loop_poles),
            "gains": {
                "k_s": g.k_s,
                "k_r": g.k_r,
                "k_w": g.k_w,
                "integral_time": g.integral_time,
                "feed_forward": g.feed_forward,
            },
            "closed_loop_poles": poles(&self.closed_loop_poles),
            "requested_poles": poles(&self.requested_poles),
            "pole_placement_error": self.pole_placement_error(),
            "plant": {
                "mass": self.plant.mass,
                "gravity": self.plant.gravity,
                "normal_force_slope": self.plant.normal_force_slope,
                "normal_force_gap": self.plant.normal_force_gap,
                "turns": self.turns,
                "resistance": self.resistance,
            },
            "linearisation": {
                "dforce_dcurrent_linkage": l.dforce_dcurrent_linkage,
                "dforce_dair_gap": l.dforce_dair_gap,
                "dflux_dcurrent_linkage": l.dflux_dcurrent_linkage,
                "dflux_dair_gap": l.dflux_dair_gap,
                "state_matrix": l.state_matrix,
                "input_vector": l.input_vector,
            },
        });
        if let (Some(sampled), Some(object)) = (&self.sampled_loop, value.as_object_mut()) {
            object.insert("sampled_loop".into(), sampled.to_json());
        }
        if let (Some(s), Some(object)) = (&self.suspension, value.as_object_mut()) {
            object.insert(
                "suspension".into(),
                json!({
                    "module_mass": s.module_mass,
                    "carried_mass": s.carried_mass,
                    "stiffness": s.stiffness,
                    "damping": s.damping,
                }),
            );
        }
        value
    }
}

fn evaluate(
    magnet: &dyn MagnetModel,
    current_linkage: f64,
    air_gap: f64,
) -> Result<MagnetOutput, DesignError> {
    let out = magnet
        .evaluate(MagnetInput { current_linkage, air_gap, lateral_offset: 0.0 })
        .map_err(DesignError::Magnet)?;
    // A model whose parameters are far out of range can give infinities or NaN, which would
    // steer the search below nowhere and end up in its messages.
    let numbers = [
        out.lift_force,
        out.flux_linkage,
        out.dforce_dcurrent_linkage,
        out.dforce_dair_gap,
        out.dflux_dcurrent_linkage,
        out.dflux_dair_gap,
    ];
    if numbers.iter().all(|x| x.is_finite()) {
        Ok(out)
    } else {
        Err(DesignError::InvalidParameter(format!(
            "the magnet model gives numbers beyond the range of 64-bit floats at {} A and {} m \
             (a parameter far out of its range)",
            Num(current_linkage),
            Num(air_gap)
        )))
    }
}

/// Solves F(theta0, delta0) = m g - f_h (delta_A - delta0) for theta0 at zero lateral offset,
/// on the branch where F rises with theta (the branch a controller can work on), and returns
/// the operating point with u0 = R theta0 / N.
///
/// Method: from theta = 0, steps of 1, 2, 4, ... A in the direction that brings F toward the
/// required value until the residual changes sign (bracketing; a model's current-linkage range
/// from an [`OutOfRange`] error is respected by trying its bound); if dF/dtheta turns
/// non-positive first, the extremum of F is located by bisection on dF/dtheta and used as the
/// far end of the bracket if it reaches the required force. The root is then found by
/// bisection to a relative width of 1e-13.
pub fn operating_point(
    magnet: &dyn MagnetModel,
    plant: &PlantParameters,
    air_gap: f64,
) -> Result<OperatingPoint, DesignError> {
    plant.validate()?;
    if !(air_gap > 0.0 && air_gap.is_finite()) {
        return Err(DesignError::InvalidParameter(format!(
            "set-point gap must be positive, found {air_gap}"
        )));
    }
    let target = plant.required_lift(air_gap);
    let fail =
        |reason: String| DesignError::NoOperatingPoint { air_gap, required_lift: target, reason };
    if target <= 0.0 {
        return Err(fail("an attracting magnet cannot supply a negative lift".into()));
    }
    let eval = |theta: f64| evaluate(magnet, theta, air_gap);
    let out0 = eval(0.0)?;
    let r0 = out0.lift_force - target;
    let theta0 = if r0 == 0.0 {
        0.0
    } else {
        let dir = if r0 < 0.0 { 1.0 } else { -1.0 };
        let same_side = |r: f64| (r < 0.0) == (r0 < 0.0) && r != 0.0;
        // Find the bracket [near, far]: r(near) on the side of r0, r(far) across (or zero).
        let mut near = 0.0;
        let mut far = None;
        let mut step = 1.0;
        for _ in 0..80 {
            let theta = dir * step;
            let (theta, out, at_bound) = match evaluate(magnet, theta, air_gap) {
                Ok(o) => (theta, o, o.clamped),
                Err(DesignError::Magnet(e)) if e.input == "current_linkage" => {
                    let bound = if dir > 0.0 { e.max } else { e.min };
                    if (bound - near) * dir <= 0.0 {
                        return Err(fail(format!(
                            "the magnet model's current-linkage range [{}, {}] A ends before \
                             the required force is reached",
                            e.min, e.max
                        )));
                    }
                    (bound, eval(bound)?, true)
                }
                Err(e) => return Err(e),
            };
            let r = out.lift_force - target;
            if out.dforce_dcurrent_linkage <= 0.0 {
                // Past an extremum of F: find it and see whether it reaches the target.
                let (mut lo, mut hi) = (near, theta);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid == lo || mid == hi {
                        break;
                    }
                    if eval(mid)?.dforce_dcurrent_linkage > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let r_ext = eval(lo)?.lift_force - target;
                if same_side(r_ext) {
                    return Err(fail(format!(
                        "the lift force has an extremum of {:.3} N at theta = {lo:.1} A",
                        r_ext + target
                    )));
                }
                far = Some(lo);
                break;
            }
            if !same_side(r) {
                far = Some(theta);
                break;
            }
            if at_bound {
                return Err(fail(format!(
                    "the lift force at the model's current-linkage limit {theta} A is only \
                     {:.3} N",
                    out.lift_force
                )));
            }
            near = theta;
            step *= 2.0;
        }
        let mut far = far.ok_or_else(|| fail("no bracket found".into()))?;
        for _ in 0..300 {
            let mid = 0.5 * (near + far);
            if (far - near).abs() <= 1e-13 * near.abs().max(far.abs()).max(1.0)
                || mid == near
                || mid == far
            {
                break;
            }
            if same_side(eval(mid)?.lift_force - target) {
                near = mid;
            } else {
                far = mid;
            }
        }
        // The end with the smaller residual.
        let rn = (eval(near)?.lift_force - target).abs();
        let rf = (eval(far)?.lift_force - target).abs();
        if rn <= rf {
            near
        } else {
            far
        }
    };
    let out = eval(theta0)?;
    let n = magnet.turns();
    let r = magnet.resistance();
    Ok(OperatingPoint {
        air_gap,
        current_linkage: theta0,
        current: theta0 / n,
        voltage: r * theta0 / n,
        lift_force: out.lift_force,
    })
}

/// Linearises eq. 3 and 4 at `op` and augments the integral element with time `integral_time`.
pub fn linearise(
    magnet: &dyn MagnetModel,
    plant: &PlantParameters,
    op: &OperatingPoint,
    integral_time: f64,
) -> Result<HeadLinearisation, DesignError> {
    let out = evaluate(magnet, op.current_linkage, op.air_gap)?;
    let n = magnet.turns();
    let r = magnet.resistance();
    let m = plant.mass;
    let (ft, fd) = (out.dforce_dcurrent_linkage, out.dforce_dair_gap);
    let (pt, pd) = (out.dflux_dcurrent_linkage, out.dflux_dair_gap);
    if !(pt > 0.0 && pt.is_finite()) {
        return Err(DesignError::InvalidParameter(format!(
            "dpsi/dtheta at the operating point must be positive, found {pt:e} Wb/A"
        )));
    }
    if !(integral_time > 0.0 && integral_time.is_finite()) {
        return Err(DesignError::InvalidParameter(format!(
            "integral time must be positive, found {integral_time}"
        )));
    }
    // The theta' row: theta' = (u - R theta / N - psi_d delta') / psi_t. At the operating point
    // u0 = R theta0 / N and delta' = 0, so the derivatives of 1/psi_t multiply zero and only
    // the first partials of psi enter.
    let a = [
        [0.0, 1.0, 0.0, 0.0],
        [(plant.normal_force_slope - fd) / m, 0.0, -ft / m, 0.0],
        [0.0, -pd / pt, -r / (n * pt), 0.0],
        [-1.0 / integral_time, 0.0, 0.0, 0.0],
    ];
    Ok(HeadLinearisation {
        dforce_dcurrent_linkage: ft,
        dforce_dair_gap: fd,
        dflux_dcurrent_linkage: pt,
        dflux_dair_gap: pd,
        state_matrix: a,
        input_vector: [0.0, 0.0, 1.0 / pt, 0.0],
    })
}

/// The gains that give the augmented linearised plant `lin` (operating point `op`, integral
/// time `integral_time` \[s\]) the closed-loop poles `poles` \[rad/s\]: Ackermann's formula on
/// the scaled system described at [`design`], and the feed-forward u_ff = u0 + k_s3 theta0.
pub(crate) fn place(
    plant: &PlantParameters,
    op: &OperatingPoint,
    lin: &HeadLinearisation,
    poles: &[Complex<f64>],
    integral_time: f64,
) -> Result<Gains, DesignError> {
    let a = lin.a_matrix(false);
    let b = lin.b_vector(false);
    let Scaling { w0, states: s, input: u_s } = Scaling::new(plant, op, lin, poles, integral_time)?;
    let a_s = DMatrix::from_fn(4, 4, |i, j| a[(i, j)] * s[j] / s[i] / w0);
    let b_s = DVector::from_fn(4, |i, _| b[i] * u_s / s[i] / w0);
    let poles_s: Vec<Complex<f64>> = poles.iter().map(|p| p / w0).collect();
    let k_s = placement::ackermann(&a_s, &b_s, &poles_s)?;
    Gains::from_scaled_row(std::array::from_fn(|j| k_s[j]), &s, u_s, op, integral_time)
}

/// The scales of [`design`]'s eigenvalue assignment: w0, the state scales S and the input
/// scale u_s.
struct Scaling {
    w0: f64,
    states: [f64; 4],
    input: f64,
}

impl Scaling {
    fn new(
        plant: &PlantParameters,
        op: &OperatingPoint,
        lin: &HeadLinearisation,
        poles: &[Complex<f64>],
        integral_time: f64,
    ) -> Result<Scaling, DesignError> {
        let w0 = poles.iter().map(|p| p.norm().ln()).sum::<f64>() / poles.len() as f64;
        let w0 = w0.exp();
        if !(w0 > 0.0 && w0.is_finite()) {
            return Err(PlacementError::InvalidPoles("poles must not be zero".into()).into());
        }
        let d0 = op.air_gap;
        let ft = lin.dforce_dcurrent_linkage;
        if ft == 0.0 || !ft.is_finite() {
            return Err(PlacementError::Uncontrollable { reciprocal_condition: 0.0 }.into());
        }
        let theta_s = plant.mass * d0 * w0 * w0 / ft.abs();
        let u_s = w0 * theta_s * lin.dflux_dcurrent_linkage;
        let s = [d0, d0 * w0, theta_s, d0 / (w0 * integral_time)];
        if s.iter().chain([&u_s]).any(|x| !(x.is_finite() && *x != 0.0)) {
            return Err(DesignError::InvalidParameter(format!(
                "the poles (geometric mean of their magnitudes {w0:e} rad/s) are out of all \
                 proportion to the plant: the scaled design leaves the range of 64-bit floats"
            )));
        }
        Ok(Scaling { w0, states: s, input: u_s })
    }
}

impl Gains {
    /// The gains of the scaled feedback row K' (K = u_s K' S^-1) and the feed-forward
    /// u_ff = u0 + k_s3 theta0.
    fn from_scaled_row(
        scaled: [f64; 4],
        states: &[f64; 4],
        input: f64,
        op: &OperatingPoint,
        integral_time: f64,
    ) -> Result<Gains, DesignError> {
        let k: [f64; 4] = std::array::from_fn(|j| input * scaled[j] / states[j]);
        if let Some(bad) = k.iter().find(|x| !x.is_finite()) {
            return Err(DesignError::InvalidParameter(format!(
                "the gains for these poles are not finite numbers (found {bad}): the poles are \
                 out of all proportion to the plant"
            )));
        }
        Ok(Gains {
            k_s: [k[0], k[1], k[2]],
            k_r: -k[3],
            k_w: k[0],
            integral_time,
            feed_forward: op.voltage + k[2] * op.current_linkage,
        })
    }
}

/// Index of the integral state x_I in the augmented models.
const INTEGRAL_STATE: usize = 3;

/// The augmented plant A, b of z = \[delta, delta', theta, x_I\] from `lin`, or with a
/// suspension of z = \[delta, delta', theta, x_I, e, e'\] (module documentation).
fn augmented_model(
    lin: &HeadLinearisation,
    suspension: Option<&Suspension>,
) -> (DMatrix<f64>, DVector<f64>) {
    let Some(s) = suspension else {
        return (lin.a_matrix(false), lin.b_vector(false));
    };
    let mut a = DMatrix::zeros(6, 6);
    let mut b = DVector::zeros(6);
    for i in 0..4 {
        for j in 0..4 {
            a[(i, j)] = lin.state_matrix[i][j];
        }
        b[i] = lin.input_vector[i];
    }
    let (e, e_rate) = (4, 5);
    let (m1, m2, k, c) = (s.module_mass, s.carried_mass, s.stiffness, s.damping);
    // delta'' carries the module alone: its gap and current terms over m_1 instead of m,
    // and the spring-damper.
    let total = m1 + m2;
    a[(1, 0)] *= total / m1;
    a[(1, 2)] *= total / m1;
    a[(1, e)] = -k / m1;
    a[(1, e_rate)] = -c / m1;
    a[(e, e_rate)] = 1.0;
    // e'' = delta'' - (k e + c e') / m_2.
    for j in 0..6 {
        a[(e_rate, j)] = a[(1, j)];
    }
    a[(e_rate, e)] -= k / m2;
    a[(e_rate, e_rate)] -= c / m2;
    (a, b)
}

/// As [`place`], on the two-mass plant of `suspension`: the four gains that make the requested
/// `poles` four of the six closed-loop eigenvalues (module documentation), solved on the
/// scaling of [`design`].
pub(crate) fn place_with_suspension(
    plant: &PlantParameters,
    op: &OperatingPoint,
    lin: &HeadLinearisation,
    suspension: &Suspension,
    poles: &[Complex<f64>],
    integral_time: f64,
) -> Result<Gains, DesignError> {
    let (a, b) = augmented_model(lin, Some(suspension));
    // The scales of `place` (the whole share's), in which the equations' entries are of order
    // one.
    let Scaling { states: scale, input: u_s, .. } =
        Scaling::new(plant, op, lin, poles, integral_time)?;
    // The distinct poles with their multiplicities, one of each conjugate pair (tolerances of
    // `characteristic_polynomial`, which has checked the pairs).
    let mut distinct: Vec<(Complex<f64>, usize)> = Vec::new();
    for p in poles {
        let tolerance = 1e-9 * p.norm().max(f64::MIN_POSITIVE);
        if p.im < -tolerance {
            continue;
        }
        let p = if p.im.abs() <= tolerance { Complex::new(p.re, 0.0) } else { *p };
        match distinct.iter_mut().find(|(q, _)| (q - p).norm() <= tolerance) {
            Some((_, multiplicity)) => *multiplicity += 1,
            None => distinct.push((p, 1)),
        }
    }
    // A pole p of multiplicity m: 1 + K (sI - A)^-1 b and its first m - 1 derivatives vanish
    // at p, K (pI - A)^-1 b = -1 and K (pI - A)^-(r+1) b = 0 for r = 1 .. m - 1; one row per
    // condition on a real pole, two (real and imaginary part) on a complex one.
    let mut rows: Vec<[f64; 4]> = Vec::new();
    let mut right: Vec<f64> = Vec::new();
    for &(p, multiplicity) in &distinct {
        let shifted = DMatrix::from_fn(6, 6, |i, j| {
            let diagonal = if i == j { p } else { Complex::new(0.0, 0.0) };
            diagonal - Complex::new(a[(i, j)], 0.0)
        });
        let lu = shifted.lu();
        let mut x = b.map(|v| Complex::new(v, 0.0));
        for order in 0..multiplicity {
            x = lu
                .solve(&x)
                .filter(|x| x.iter().all(|v| v.re.is_finite() && v.im.is_finite()))
                .ok_or_else(|| {
                    DesignError::Placement(PlacementError::InvalidPoles(format!(
                        "the requested pole {} is an eigenvalue of the plant with its suspension",
                        fmt_pole(p)
                    )))
                })?;
            let row = |part: fn(&Complex<f64>) -> f64| -> [f64; 4] {
                std::array::from_fn(|j| u_s * part(&x[j]) / scale[j])
            };
            rows.push(row(|v| v.re));
            right.push(if order == 0 { -1.0 } else { 0.0 });
            if p.im != 0.0 {
                rows.push(row(|v| v.im));
                right.push(0.0);
            }
        }
    }
    if rows.len() != 4 {
        return Err(PlacementError::InvalidPoles(format!(
            "the augmented plant's controller has 4 gains; {} poles given",
            poles.len()
        ))
        .into());
    }
    let m = DMatrix::from_fn(4, 4, |i, j| rows[i][j]);
    let y = m
        .full_piv_lu()
        .solve(&DVector::from_vec(right))
        .ok_or(PlacementError::Uncontrollable { reciprocal_condition: 0.0 })?;
    Gains::from_scaled_row(std::array::from_fn(|j| y[j]), &scale, u_s, op, integral_time)
}

/// A pole for messages: `-60`, `-50±20j`.
fn fmt_pole(p: Complex<f64>) -> String {
    if p.im == 0.0 {
        format!("{} rad/s", Num(p.re))
    } else {
        format!("{}±{}j rad/s", Num(p.re), Num(p.im.abs()))
    }
}

/// As [`design`], for a magnet on a module hung from the carriage by a vertical spring-damper
/// (module documentation): `plant.mass` is the whole share m_1 + m_2, which sets the operating
/// point; the gains assign the requested poles on the two-mass plant.
pub fn design_with_suspension(
    magnet: &dyn MagnetModel,
    plant: &PlantParameters,
    spec: &DesignSpec,
    suspension: &Suspension,
) -> Result<ControllerDesign, DesignError> {
    let s = suspension;
    for (name, v, positive) in [
        ("module mass", s.module_mass, true),
        ("carried mass", s.carried_mass, true),
        ("stiffness", s.stiffness, true),
        ("damping", s.damping, false),
    ] {
        if !(v.is_finite() && (v > 0.0 || (!positive && v == 0.0))) {
            return Err(DesignError::InvalidParameter(format!(
                "the suspension's {name} must be {}, found {}",
                if positive { "positive" } else { "zero or positive" },
                Num(v)
            )));
        }
    }
    let shares = s.module_mass + s.carried_mass;
    if !((plant.mass - shares).abs() <= 1e-9 * plant.mass) {
        return Err(DesignError::InvalidParameter(format!(
            "the magnet's share of the mass, {} kg, must be the module's and the carried mass's \
             sum, {} kg",
            Num(plant.mass),
            Num(shares)
        )));
    }
    let rigid = design(magnet, plant, spec)?;
    let gains = place_with_suspension(
        plant,
        &rigid.operating_point,
        &rigid.linearisation,
        suspension,
        &spec.poles,
        spec.integral_time,
    )?;
    let mut d = ControllerDesign { suspension: Some(*suspension), gains, ..rigid };
    d.open_loop_poles = placement::eigenvalues(&d.plant_model().0);
    d.closed_loop_poles = placement::eigenvalues(&d.closed_loop_matrix());
    Ok(d)
}

/// Designs the levitation controller of one magnet: operating point ([`operating_point`]),
/// linearisation ([`linearise`]), gains by eigenvalue assignment and a check of the result by
/// an eigenvalue computation.
///
/// Scaling: with the pole magnitude scale w0 (geometric mean of |p_i|), the state scales
/// S = diag(delta0, delta0 w0, theta_s, delta0 / (w0 T_i)) where theta_s = m delta0 w0^2 / |F_t|,
/// and the input scale u_s = w0 theta_s psi_t, Ackermann's formula is applied to
/// A' = S^-1 A S / w0, b' = S^-1 b u_s / w0 with poles p_i / w0, whose entries are all of
/// order one; then K = u_s K' S^-1.
pub fn design(
    magnet: &dyn MagnetModel,
    plant: &PlantParameters,
    spec: &DesignSpec,
) -> Result<ControllerDesign, DesignError> {
    if spec.poles.len() != 4 {
        return Err(PlacementError::InvalidPoles(format!(
            "the augmented plant has 4 states; {} poles given",
            spec.poles.len()
        ))
        .into());
    }
    // Validates the pole set (conjugate pairs, finite) before any magnet evaluation.
    placement::characteristic_polynomial(&spec.poles)?;
    let op = operating_point(magnet, plant, spec.set_point)?;
    let lin = linearise(magnet, plant, &op, spec.integral_time)?;
    let gains = place(plant, &op, &lin, &spec.poles, spec.integral_time)?;
    let mut requested = spec.poles.clone();
    placement::sort_poles(&mut requested);
    let open_loop_poles = placement::eigenvalues(&lin.a_matrix(true));
    let mut d = ControllerDesign {
        operating_point: op,
        plant: *plant,
        turns: magnet.turns(),
        resistance: magnet.resistance(),
        linearisation: lin,
        suspension: None,
        requested_poles: requested,
        open_loop_poles,
        gains,
        closed_loop_poles: Vec::new(),
        sampled_loop: None,
    };
    d.closed_loop_poles = placement::eigenvalues(&d.closed_loop_matrix());
    Ok(d)
}
