//! The discrete levitation controller of one magnet as it runs in the simulation (paper Fig. 7).
//!
//! # Timing
//! The caller samples the controller at t_k = t_0 + k T_s (T_s = 1 / `sample_frequency`,
//! default 200 us) by calling [`LevitationController::sample`] and holds the returned voltage
//! (zero-order hold) on [t_k, t_k + T_s). The controller has a one-sample computation delay:
//! the voltage *computed* from the measurements taken at t_k is returned by the *next* call,
//! i.e. it acts on [t_{k+1}, t_{k+2}). The value returned at t_k was computed at t_{k-1}
//! ([`ControllerState::applied_voltage`]); the value just computed is
//! [`ControllerState::computed_voltage`]. The first call returns 0 V.
//!
//! # One sample at t_k
//! 1. Sensors: delta_m = delta + n_gap, theta_m = theta + N n_i, with seeded Gaussian white
//!    noise n_gap (rms `gap_noise_rms`) and n_i (rms `current_noise_rms`, on the coil current)
//!    drawn from [`super::noise::GaussianNoise`] (gap first, then current, two draws per
//!    sample whether levitation is on or off, so that the noise sequence depends only on the
//!    seed and the number of samples).
//! 2. Velocity estimate, DT1 stage G(s) = s / (T_d s + 1), discretised *ramp-invariantly*
//!    (exact for a gap that varies linearly between samples: the first-order lag
//!    1 / (T_d s + 1), exactly discretised for a piecewise-constant input, applied to the
//!    difference quotient):
//!    `v_k = a v_{k-1} + (1 - a) (delta_m,k - delta_m,k-1) / T_s`, a = exp(-T_s / T_d).
//!    Its pole is the exact image of -1/T_d and a ramp of slope V gives v = V exactly in steady
//!    state (a ZOH discretisation of the DT1 would overestimate it by T_s / (T_d (1 - a)),
//!    21 % at the defaults). The first sample gives v = 0. The stage runs while levitation is
//!    off, too.
//! 3. If levitation is on, the control law (design module; Fig. 7):
//!    `u* = u_ff + k_w w_f,k - k_s1 delta_m,k - k_s2 v_k - k_s3 theta_m,k + k_r x_I,k`.
//!    If off, u* = 0.
//! 4. Amplifier limits (average model of the switching amplifier): u = clamp(u*, lo, hi) with
//!    `hi = clamp(R i_m + L (I_max - i_m) / T_c, -U_max, U_max)`,
//!    `lo = clamp(R i_m + L (-I_max - i_m) / T_c, -U_max, U_max)`,
//!    where i_m = theta_m / N, L = N dpsi/dtheta at the design point, T_c =
//!    `current_limit_time`. Far from the current limit the bounds are just +-U_max (48 V);
//!    near it the voltage is clamped to what holds the current at I_max (8 A) plus a
//!    proportional correction that brings an excess back within about T_c. The motional
//!    voltage dpsi/ddelta delta' is not included, so a fast gap motion can push the current
//!    slightly past I_max for a moment.
//! 5. Integral element T_i x_I' = w_f - delta_m (forward Euler, exact for sampled inputs):
//!    `x_I,k+1 = x_I,k + T_s (w_f,k - delta_m,k) / T_i`, skipped (anti-windup by conditional
//!    integration) while u is limited and the step would drive u* further into the limit
//!    (sign of k_r times the step).
//! 6. Set-point filter (P-T1) T_w w_f' = w - w_f, exact for a piecewise-constant w:
//!    `w_f,k+1 = b w_f,k + (1 - b) w_k`, b = exp(-T_s / T_w).
//! 7. Zero-power mode (optional, from `switch-on time + delay`): `w_k+1 = clamp(w_k - T_s k_zp
//!    theta_m,k, w_min, w_max)`.
//!
//! Without noise and limits, and linearised about the design's operating point, one sample of
//! this controller with the plant is the transition matrix of [`super::sampled::SampledLoop`],
//! whose eigenvalues tell whether the sampled loop is stable.
//!
//! # Switching
//! [`LevitationController::switch_on`] starts the filter at the measured gap (so w_f moves
//! from there to w without a step: lift-off without overshoot), clears the integrator and
//! restores the nominal set point; [`LevitationController::switch_off`] makes the controller
//! compute 0 V from the next sample on.

use maglev_geometry::Num;

use super::design::{ControllerDesign, Gains};
use super::noise::GaussianNoise;
use super::settings::ControllerSettings;

/// Why a controller could not be built from a design and settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerError(pub String);

impl std::fmt::Display for ControllerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "levitation controller: {}", self.0)
    }
}

impl std::error::Error for ControllerError {}

/// Which amplifier limit is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Limit {
    /// Not limited.
    #[default]
    None,
    /// Clamped at +-`voltage_limit`.
    Voltage,
    /// Clamped by the current limiter.
    Current,
}

/// A snapshot of the controller's internal signals after a sample, for logging.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerState {
    /// Time of the last sample \[s\].
    pub time: f64,
    /// Levitation on.
    pub on: bool,
    /// Zero-power outer loop running.
    pub zero_power_active: bool,
    /// Set point w \[m\] (changed by the zero-power loop when that runs).
    pub set_point: f64,
    /// Filtered set point w_f \[m\], the value that will be used at the next sample.
    pub filtered_set_point: f64,
    /// Integral state x_I \[m\], the value that will be used at the next sample.
    pub integral: f64,
    /// Gap velocity estimate v \[m/s\] of the last sample.
    pub velocity_estimate: f64,
    /// Measured gap delta_m of the last sample (with noise) \[m\].
    pub measured_gap: f64,
    /// Measured current linkage theta_m of the last sample (with noise) \[A\].
    pub measured_current_linkage: f64,
    /// The control law's output u* before the amplifier's limits \[V\].
    pub unlimited_voltage: f64,
    /// The voltage computed at the last sample, applied from the next sample on \[V\].
    pub computed_voltage: f64,
    /// The voltage returned by the last sample, held until the next one \[V\].
    pub applied_voltage: f64,
    /// The limit active in the last computation.
    pub limit: Limit,
}

/// The discrete levitation controller of one magnet (module documentation).
#[derive(Debug, Clone)]
pub struct LevitationController {
    gains: Gains,
    turns: f64,
    resistance: f64,
    inductance: f64,
    settings: ControllerSettings,
    zero_power_gain: f64,
    sample_period: f64,
    filter_pole: f64,
    velocity_pole: f64,
    noise: GaussianNoise,
    nominal_set_point: f64,
    switch_on_time: f64,
    previous_gap: Option<f64>,
    state: ControllerState,
}

impl LevitationController {
    /// A controller in the off state, running the gains of `design` with the discrete-time
    /// `settings`, its sensor noise fixed by `seed`. The set point starts at
    /// `settings.set_point`.
    pub fn new(
        design: &ControllerDesign,
        settings: &ControllerSettings,
        seed: u64,
    ) -> Result<Self, ControllerError> {
        let s = settings;
        let positive = [
            ("sample_frequency", s.sample_frequency),
            ("filter_time", s.filter_time),
            ("derivative_time", s.derivative_time),
            ("voltage_limit", s.voltage_limit),
            ("current_limit", s.current_limit),
            ("current_limit_time", s.current_limit_time),
            ("set_point", s.set_point),
            ("design integral_time", design.gains.integral_time),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(ControllerError(format!("{name} must be positive, found {}", Num(v))));
            }
        }
        for (name, v) in
            [("gap_noise_rms", s.gap_noise_rms), ("current_noise_rms", s.current_noise_rms)]
        {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ControllerError(format!(
                    "{name} must not be negative, found {}",
                    Num(v)
                )));
            }
        }
        let inductance = design.inductance();
        if !(inductance > 0.0 && inductance.is_finite()) {
            return Err(ControllerError(format!(
                "the design's inductance must be positive, found {} H",
                Num(inductance)
            )));
        }
        let zp = &s.zero_power;
        let zero_power_gain = if !zp.enabled {
            0.0
        } else if let Some(g) = zp.gain {
            g
        } else {
            let slope = design.equilibrium_slope();
            if !(slope > 0.0 && slope.is_finite()) {
                return Err(ControllerError(format!(
                    "zero-power gain cannot be derived: the equilibrium current linkage does \
                     not rise with the gap (d theta / d delta = {slope} A/m); give \
                     zero_power.gain"
                )));
            }
            zp.rate / slope
        };
        let ts = s.sample_period();
        let state = ControllerState {
            set_point: s.set_point,
            filtered_set_point: s.set_point,
            ..ControllerState::default()
        };
        Ok(LevitationController {
            gains: design.gains,
            turns: design.turns,
            resistance: design.resistance,
            inductance,
            settings: s.clone(),
            zero_power_gain,
            sample_period: ts,
            filter_pole: (-ts / s.filter_time).exp(),
            velocity_pole: (-ts / s.derivative_time).exp(),
            noise: GaussianNoise::new(seed),
            nominal_set_point: s.set_point,
            switch_on_time: 0.0,
            previous_gap: None,
            state,
        })
    }

    /// The sampling period T_s \[s\] at which [`Self::sample`] must be called.
    pub fn sample_period(&self) -> f64 {
        self.sample_period
    }

    /// The zero-power gain k_zp in use \[m/(A s)\] (0 when the mode is disabled).
    pub fn zero_power_gain(&self) -> f64 {
        self.zero_power_gain
    }

    /// The gains in use.
    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    /// The settings in use.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// Internal signals after the last sample.
    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    /// Whether levitation is on.
    pub fn is_on(&self) -> bool {
        self.state.on
    }

    /// Switches levitation on at time `time` \[s\]: the set-point filter starts at the gap the
    /// sensor reads at the true gap `gap` \[m\] (its gain and offset, no noise), the integrator
    /// at zero and the set point at its nominal value. The next [`Self::sample`] computes the
    /// first non-zero voltage, which acts one sample later. Calling it while on restarts the
    /// transition.
    pub fn switch_on(&mut self, time: f64, gap: f64) {
        let s = &self.settings;
        self.state.on = true;
        self.switch_on_time = time;
        self.state.filtered_set_point = s.gap_sensor_gain * gap + s.gap_sensor_offset;
        self.state.integral = 0.0;
        self.state.set_point = self.nominal_set_point;
        self.state.zero_power_active = false;
    }

    /// Switches levitation off: from the next sample on the computed voltage is 0 V (the
    /// voltage computed before still acts for one sample).
    pub fn switch_off(&mut self) {
        self.state.on = false;
        self.state.zero_power_active = false;
        self.state.integral = 0.0;
    }

    /// Changes the nominal set point w \[m\] (takes effect through the set-point filter; the
    /// zero-power loop, if running, continues from it).
    pub fn set_set_point(&mut self, set_point: f64) {
        self.nominal_set_point = set_point;
        self.state.set_point = set_point;
    }

    /// One controller sample at time `t` \[s\] with the true gap `gap` \[m\] and current linkage
    /// `current_linkage` \[A\] at the sensors (noise is added here). Returns the voltage \[V\] to
    /// hold on [t, t + T_s): the value computed at the previous sample (module documentation).
    pub fn sample(&mut self, t: f64, gap: f64, current_linkage: f64) -> f64 {
        let s = &self.settings;
        let ts = self.sample_period;
        let st = &mut self.state;
        let applied = st.computed_voltage;

        // 1. Sensors (with their model errors).
        let delta_m =
            s.gap_sensor_gain * gap + s.gap_sensor_offset + self.noise.normal(s.gap_noise_rms);
        let theta_m = current_linkage + self.turns * self.noise.normal(s.current_noise_rms);

        // 2. DT1 velocity estimate (ramp-invariant).
        let a = self.velocity_pole;
        st.velocity_estimate = match self.previous_gap {
            Some(prev) => a * st.velocity_estimate + (1.0 - a) * (delta_m - prev) / ts,
            None => 0.0,
        };
        self.previous_gap = Some(delta_m);

        let (u_star, u, limit) = if st.on {
            // 3. Control law.
            let g = &self.gains;
            let u_star = g.voltage(
                st.filtered_set_point,
                [delta_m, st.velocity_estimate, theta_m],
                st.integral,
            );
            // 4. Amplifier limits.
            let u_max = s.voltage_limit;
            let i_m = theta_m / self.turns;
            let i_max = s.current_limit;
            let tc = s.current_limit_time;
            let hi_i = self.resistance * i_m + self.inductance * (i_max - i_m) / tc;
            let lo_i = self.resistance * i_m + self.inductance * (-i_max - i_m) / tc;
            let hi = hi_i.clamp(-u_max, u_max);
            let lo = lo_i.clamp(-u_max, u_max);
            let (u, limit) = if u_star > hi {
                (hi, if hi_i < u_max { Limit::Current } else { Limit::Voltage })
            } else if u_star < lo {
                (lo, if lo_i > -u_max { Limit::Current } else { Limit::Voltage })
            } else {
                (u_star, Limit::None)
            };
            // 5. Integrator with conditional integration.
            let dx = ts * (st.filtered_set_point - delta_m) / g.integral_time;
            let pushes = g.k_r * dx;
            let winds_up = (u_star > hi && pushes > 0.0) || (u_star < lo && pushes < 0.0);
            if !(s.anti_windup && winds_up) {
                st.integral += dx;
            }
            // 6. Set-point filter.
            let b = self.filter_pole;
            st.filtered_set_point = b * st.filtered_set_point + (1.0 - b) * st.set_point;
            // 7. Zero-power outer loop.
            if s.zero_power.enabled && t >= self.switch_on_time + s.zero_power.delay {
                st.zero_power_active = true;
                st.set_point = (st.set_point - ts * self.zero_power_gain * theta_m)
                    .clamp(s.zero_power.min_set_point, s.zero_power.max_set_point);
            }
            (u_star, u, limit)
        } else {
            (0.0, 0.0, Limit::None)
        };

        st.time = t;
        st.measured_gap = delta_m;
        st.measured_current_linkage = theta_m;
        st.unlimited_voltage = u_star;
        st.computed_voltage = u;
        st.applied_voltage = applied;
        st.limit = limit;
        applied
    }
}
