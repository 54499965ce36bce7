//! The linear drive (paper III.D): the homopolar motor's normal force (eq. 4) and the
//! propulsion force.
//!
//! Propulsion follows the paper's first approach: a constant force until a speed set point is
//! reached, then zero (and likewise for braking to standstill). The force is m a for the
//! requested acceleration a and the total mass m at the start of the phase, shared equally by
//! the motor points and acting along body axis 1. A speed controller (a PI law on the forward
//! speed) holds a constant speed for the curve ride.

use maglev_geometry::{Field, InputError};

/// How the motor's normal force depends on its air gap.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum NormalForceLaw {
    /// No normal force.
    Off,
    /// Deviation term of eq. 4: F_n = f_h (delta_A - delta) (the part at delta_A is carried
    /// with the static load).
    Linear,
    /// F_n = F_n0 (delta_A / delta)^2 - F_n0 with F_n0 = f_h delta_A / 2: the same slope at
    /// delta_A, with the 1/delta^2 growth of an attracting magnet.
    InverseSquare,
}

/// The motor normal-force model (the default design).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct NormalForce {
    /// The law.
    pub law: NormalForceLaw,
    /// Slope f_h \[N/m\] (paper: 130 N/mm).
    pub slope: f64,
    /// Reference gap delta_A \[m\] (paper: 2.5 mm).
    pub reference_gap: f64,
}

impl Default for NormalForce {
    fn default() -> Self {
        NormalForce { law: NormalForceLaw::Linear, slope: 130e3, reference_gap: 2.5e-3 }
    }
}

impl NormalForce {
    /// Normal force on the vehicle along body axis 3 \[N\] (positive: toward the rail) at motor
    /// air gap `air_gap` \[m\]. Eq. 4's term -f_h (delta_A - delta) on the gap acceleration is
    /// this force pulling the gap closed.
    pub fn force(&self, air_gap: f64) -> f64 {
        match self.law {
            NormalForceLaw::Off => 0.0,
            NormalForceLaw::Linear => self.slope * (self.reference_gap - air_gap),
            NormalForceLaw::InverseSquare => {
                let f0 = 0.5 * self.slope * self.reference_gap;
                f0 * (self.reference_gap / air_gap).powi(2) - f0
            }
        }
    }

    /// dF_n/ddelta of [`force`](Self::force) at motor air gap `air_gap` \[N/m\] (negative:
    /// the attraction grows as the gap closes).
    pub fn dforce_dair_gap(&self, air_gap: f64) -> f64 {
        match self.law {
            NormalForceLaw::Off => 0.0,
            NormalForceLaw::Linear => -self.slope,
            NormalForceLaw::InverseSquare => {
                let f0 = 0.5 * self.slope * self.reference_gap;
                -2.0 * f0 * self.reference_gap.powi(2) / air_gap.powi(3)
            }
        }
    }

    /// Slope of the attraction with the gap closing, -dF_n/d delta at delta_A \[N/m\], as the
    /// controller design's plant model uses it.
    pub fn design_slope(&self) -> f64 {
        match self.law {
            NormalForceLaw::Off => 0.0,
            _ => self.slope,
        }
    }

    /// Checks the values read from a file (`at` is where they are): slope >= 0, a positive
    /// reference gap.
    pub fn check(&self, at: &Field<'_>) -> Result<(), InputError> {
        at.child("slope").non_negative(self.slope)?;
        at.child("reference_gap").positive(self.reference_gap)?;
        Ok(())
    }
}

/// What the propulsion is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Propulsion {
    /// No propulsion force.
    Off,
    /// A constant total force \[N\] until the forward speed reaches `until_speed` \[m/s\]
    /// (from below if the force is positive, from above if negative).
    ConstantForce {
        /// Total force along body axis 1 \[N\].
        force: f64,
        /// Speed at which the phase ends \[m/s\].
        until_speed: f64,
    },
    /// A PI speed controller.
    SpeedControl(SpeedController),
}

/// A PI speed controller of the linear drive: total force
/// F = clamp(K ((v_set - v) + x_I / T_I), -F_max, F_max) with x_I the integrated speed error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedController {
    /// Set point v_set \[m/s\].
    pub speed: f64,
    /// Proportional gain K \[N s/m\].
    pub gain: f64,
    /// Integral time T_I \[s\].
    pub integral_time: f64,
    /// Force limit F_max \[N\].
    pub force_limit: f64,
}

impl SpeedController {
    /// The total force \[N\] at forward speed `speed` \[m/s\] and integral state `integral` \[m\].
    pub fn force(&self, speed: f64, integral: f64) -> f64 {
        (self.gain * ((self.speed - speed) + integral / self.integral_time))
            .clamp(-self.force_limit, self.force_limit)
    }
}

impl Propulsion {
    /// d[`force`](Self::force)/dspeed \[N s/m\] at forward speed `speed` with integral state
    /// `integral`: -K for the speed controller inside its force limit, zero at the limit and
    /// for the other phases.
    pub fn dforce_dspeed(&self, speed: f64, integral: f64) -> f64 {
        match *self {
            Propulsion::SpeedControl(c) => {
                let unclamped = c.gain * ((c.speed - speed) + integral / c.integral_time);
                if unclamped.abs() < c.force_limit {
                    -c.gain
                } else {
                    0.0
                }
            }
            Propulsion::Off | Propulsion::ConstantForce { .. } => 0.0,
        }
    }

    /// Total propulsion force \[N\] at forward speed `speed` with the speed controller's
    /// integral state `integral` \[m\] (the integrated speed error).
    pub fn force(&self, speed: f64, integral: f64) -> f64 {
        match *self {
            Propulsion::Off => 0.0,
            Propulsion::ConstantForce { force, .. } => force,
            Propulsion::SpeedControl(c) => c.force(speed, integral),
        }
    }

    /// Whether [`Self::force`] depends on the speed (only the speed controller's does).
    pub fn depends_on_speed(&self) -> bool {
        matches!(self, Propulsion::SpeedControl(_))
    }

    /// Guard of the constant-force phase: >= 0 once the speed set point is reached.
    pub fn end_guard(&self, speed: f64) -> Option<f64> {
        match *self {
            Propulsion::ConstantForce { force, until_speed } => {
                Some(if force >= 0.0 { speed - until_speed } else { until_speed - speed })
            }
            _ => None,
        }
    }
}
