//! Levitation control (paper III.C, Fig. 7): one state controller with an integral element per
//! support magnet.
//!
//! - `design`: operating point, linearised 1-DOF plant (eqs. 3 and 4) and gains by
//!   eigenvalue assignment, for any [`MagnetModel`](crate::magnet::MagnetModel), mass and operating point;
//! - `placement`: Ackermann's formula and an eigenvalue solver with balancing;
//! - `levitation`: the discrete controller as it runs in the simulation (5 kHz, one-sample
//!   delay, zero-order hold, P-T1 set-point filter, DT1 velocity estimate, amplifier limits,
//!   anti-windup, sensor noise, optional zero-power mode);
//! - `sampled`: the sampled closed loop of one head (ZOH plant, one-sample delay, DT1, integrator,
//!   P-T1) and its eigenvalues, so that a design the discrete loop cannot realise is refused;
//! - `settings`: all controller settings with defaults and their JSON loader;
//! - `noise`: the deterministic pseudo-random sensor noise.
//!
//! # Sign conventions
//! The gap delta grows when the vehicle falls (docs/formats.md) and u = k_w w_f - k_s^T x_s +
//! k_r x_I (Fig. 7) with T_i x_I' = w_f - delta. A larger gap needs a larger voltage, so for
//! the usual magnet k_s1 = k_w < 0, k_s2 < 0 and k_r < 0 while k_s3 > 0: the signs of Fig. 7's
//! summing points are kept and the gains carry the signs that stability demands.

mod design;
mod levitation;
mod noise;
mod placement;
mod sampled;
mod settings;

pub use design::{
    design, design_with_suspension, linearise, operating_point, ControllerDesign, DesignError,
    DesignSpec, Gains, HeadLinearisation, OperatingPoint, PlantParameters, Suspension,
    STANDARD_GRAVITY,
};
pub use levitation::{ControllerError, ControllerState, LevitationController, Limit};
pub use noise::GaussianNoise;
pub use placement::{
    ackermann, characteristic_polynomial, eigenvalues, sort_poles, try_eigenvalues, PlacementError,
};
pub use sampled::{zero_order_hold, SampledLoop, SampledLoopError, REALISED_DECAY_FRACTION};
pub use settings::{ControllerSettings, ZeroPowerSettings};
