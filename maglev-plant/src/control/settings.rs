//! Settings of a levitation controller (the default design) and their
//! JSON loader.
//!
//! Every field is optional in the file; missing fields take the defaults below. Unknown fields
//! are rejected so that a misspelt name is reported. Example (all defaults):
//!
//! ```json
//! {
//!   "set_point": 0.0025,
//!   "poles": [-60, -120, -150, -250],
//!   "integral_time": 1.0,
//!   "filter_time": 0.1,
//!   "derivative_time": 0.0005,
//!   "sample_frequency": 5000,
//!   "voltage_limit": 48,
//!   "current_limit": 8,
//!   "current_limit_time": 0.001,
//!   "gap_noise_rms": 1e-6,
//!   "current_noise_rms": 0.01,
//!   "anti_windup": true,
//!   "zero_power": { "enabled": false, "rate": 1.0, "delay": 0.5,
//!                   "min_set_point": 0.0015, "max_set_point": 0.0035 }
//! }
//! ```
//!
//! A pole is a number (real pole) or `[re, im]`; complex poles must be listed with their
//! conjugates, e.g. `[[-100, 50], [-100, -50], -150, -250]`.

use std::path::Path;

use maglev_geometry::{Document, Field, InputError, Num};
use nalgebra::Complex;

use super::design::DesignSpec;
use super::placement;

/// Optional zero-power mode (the default design): a slow outer loop w' = -k_zp theta that
/// moves the set point until the coil current is zero (for a hybrid magnet the permanent
/// magnet then carries the load alone).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct ZeroPowerSettings {
    /// Whether the mode is used at all (default false).
    pub enabled: bool,
    /// k_zp \[m/(A s)\]; `None` (default): derived from `rate` as k_zp = rate / (d theta /
    /// d delta) with the equilibrium slope of the design
    /// ([`super::design::ControllerDesign::equilibrium_slope`]).
    pub gain: Option<f64>,
    /// Desired bandwidth of the outer loop \[rad/s\] when `gain` is not given (default 1 rad/s,
    /// well below the 1/T_w = 10 rad/s of the set-point filter).
    pub rate: f64,
    /// Time after switch-on when the mode starts \[s\] (default 0.5 s: after lift-off, once the
    /// set-point filter has settled, 5 T_w).
    pub delay: f64,
    /// Lower limit of the set point w \[m\] (default 1.5 mm).
    pub min_set_point: f64,
    /// Upper limit of the set point w \[m\] (default 3.5 mm).
    pub max_set_point: f64,
}

impl Default for ZeroPowerSettings {
    fn default() -> Self {
        ZeroPowerSettings {
            enabled: false,
            gain: None,
            rate: 1.0,
            delay: 0.5,
            min_set_point: 1.5e-3,
            max_set_point: 3.5e-3,
        }
    }
}

/// All settings of one levitation controller (paper Fig. 7; the default design).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSettings {
    /// Set point w \[m\], also the operating-point gap of the design (default 2.5 mm).
    pub set_point: f64,
    /// Closed-loop poles of the design \[rad/s\] (default {-60, -120, -150, -250}), each of
    /// magnitude below pi `sample_frequency`. The design is assigned on the continuous model;
    /// whether the sampled controller realises it is checked on the sampled closed loop
    /// ([`super::sampled::SampledLoop`], [`super::design::ControllerDesign::check_sampled_loop`]).
    #[serde(deserialize_with = "deserialize_poles")]
    #[cfg_attr(feature = "schemars", schemars(with = "Vec<PoleFormat>"))]
    pub poles: Vec<Complex<f64>>,
    /// Integral time T_i \[s\] (default 1 s). Used by the design; the running controller takes
    /// T_i from the design's gains, so that k_r and T_i always belong together.
    pub integral_time: f64,
    /// Time constant T_w of the P-T1 set-point filter \[s\] (default 0.1 s).
    pub filter_time: f64,
    /// Time constant T_d of the DT1 velocity estimate \[s\] (default 0.5 ms).
    pub derivative_time: f64,
    /// Sampling frequency of the discrete controller \[Hz\] (default 5 kHz).
    pub sample_frequency: f64,
    /// Amplifier voltage limit, |u| <= this \[V\] (default 48 V).
    pub voltage_limit: f64,
    /// Amplifier current limit, |theta / N| <= this \[A\] (default 8 A).
    pub current_limit: f64,
    /// Time constant of the current limiter \[s\] (default 1 ms): near the limit the voltage is
    /// clamped so that the current returns to the limit within about this time (see
    /// the levitation controller).
    pub current_limit_time: f64,
    /// Gap sensor noise, standard deviation per sample \[m\] (default 1 um).
    pub gap_noise_rms: f64,
    /// Current sensor noise, standard deviation per sample of the coil current \[A\] (default
    /// 10 mA; on theta it is N times this).
    pub current_noise_rms: f64,
    /// Gain of the gap sensor, a model error the design does not know: the controller reads
    /// `gap_sensor_gain` delta + `gap_sensor_offset` (before noise) \[-\] (default 1).
    pub gap_sensor_gain: f64,
    /// Offset of the gap sensor \[m\] (default 0).
    pub gap_sensor_offset: f64,
    /// Anti-windup of the integrator while the voltage is limited (default true).
    pub anti_windup: bool,
    /// Zero-power mode.
    pub zero_power: ZeroPowerSettings,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        ControllerSettings {
            set_point: 2.5e-3,
            poles: DesignSpec::default_poles(),
            integral_time: 1.0,
            filter_time: 0.1,
            derivative_time: 0.5e-3,
            sample_frequency: 5000.0,
            voltage_limit: 48.0,
            current_limit: 8.0,
            current_limit_time: 1e-3,
            gap_noise_rms: 1e-6,
            current_noise_rms: 0.01,
            gap_sensor_gain: 1.0,
            gap_sensor_offset: 0.0,
            anti_windup: true,
            zero_power: ZeroPowerSettings::default(),
        }
    }
}

impl ControllerSettings {
    /// The sampling period T_s = 1 / `sample_frequency` \[s\].
    pub fn sample_period(&self) -> f64 {
        1.0 / self.sample_frequency
    }

    /// What the design needs from these settings.
    pub fn design_spec(&self) -> DesignSpec {
        DesignSpec {
            set_point: self.set_point,
            poles: self.poles.clone(),
            integral_time: self.integral_time,
        }
    }

    /// Reads settings from a JSON file (all fields optional).
    pub fn read(path: &Path) -> Result<Self, InputError> {
        ControllerSettings::from_document(&Document::read(path)?)
    }

    /// Parses settings from JSON text; `file` names the source in error messages.
    pub fn parse(file: &Path, text: &str) -> Result<Self, InputError> {
        ControllerSettings::from_document(&Document::parse(file, text)?)
    }

    fn from_document(doc: &Document) -> Result<Self, InputError> {
        let settings: ControllerSettings = doc.deserialize()?;
        settings.check(&doc.top())?;
        Ok(settings)
    }

    /// Checks settings read from a file (`at` is where they are, e.g. a scenario's
    /// `controller`): positive times, rates and limits, noise >= 0, four poles in the left
    /// half-plane that a controller sampled at `sample_frequency` can place, complex ones with
    /// their conjugates, and a zero-power band that is not empty.
    pub fn check(&self, at: &Field<'_>) -> Result<(), InputError> {
        for (key, value) in [
            ("set_point", self.set_point),
            ("integral_time", self.integral_time),
            ("filter_time", self.filter_time),
            ("derivative_time", self.derivative_time),
            ("sample_frequency", self.sample_frequency),
            ("voltage_limit", self.voltage_limit),
            ("current_limit", self.current_limit),
            ("current_limit_time", self.current_limit_time),
        ] {
            at.child(key).positive(value)?;
        }
        at.child("gap_noise_rms").non_negative(self.gap_noise_rms)?;
        at.child("current_noise_rms").non_negative(self.current_noise_rms)?;
        at.child("gap_sensor_gain").positive(self.gap_sensor_gain)?;
        check_poles(&self.poles, self.sample_frequency, &at.child("poles"))?;
        let zp = &self.zero_power;
        let zp_at = at.child("zero_power");
        if let Some(gain) = zp.gain {
            zp_at.child("gain").positive(gain)?;
        }
        zp_at.child("rate").positive(zp.rate)?;
        zp_at.child("delay").non_negative(zp.delay)?;
        zp_at.child("min_set_point").positive(zp.min_set_point)?;
        zp_at.child("max_set_point").positive(zp.max_set_point)?;
        if zp.min_set_point >= zp.max_set_point {
            return Err(zp_at.error(format!(
                "min_set_point ({}) must be below max_set_point ({})",
                zp.min_set_point, zp.max_set_point
            )));
        }
        Ok(())
    }
}

/// A pole as files write it: a real number, or `[re, im]` \[rad/s\].
#[derive(serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(untagged, expecting = "expected a number (a real pole) or [re, im] (a complex one)")]
enum PoleFormat {
    Real(f64),
    Complex([f64; 2]),
}

fn deserialize_poles<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Vec<Complex<f64>>, D::Error> {
    let poles: Vec<PoleFormat> = serde::Deserialize::deserialize(deserializer)?;
    Ok(poles
        .into_iter()
        .map(|p| match p {
            PoleFormat::Real(re) => Complex::new(re, 0.0),
            PoleFormat::Complex([re, im]) => Complex::new(re, im),
        })
        .collect())
}

fn check_poles(
    poles: &[Complex<f64>],
    sample_frequency: f64,
    at: &Field<'_>,
) -> Result<(), InputError> {
    if poles.len() != 4 {
        return Err(at.error(format!(
            "expected 4 poles (gap, velocity, current linkage, integral state), found {}",
            poles.len()
        )));
    }
    // A controller sampled at f_s cannot place a pole beyond the Nyquist frequency pi f_s (and
    // far slower ones already suffer from the one-sample delay).
    let nyquist = std::f64::consts::PI * sample_frequency;
    for (i, p) in poles.iter().enumerate() {
        if p.re >= 0.0 {
            return Err(at.item(i).error(format!(
                "pole must lie in the left half-plane (negative real part), found {p}"
            )));
        }
        if !(p.norm() < nyquist) {
            return Err(at.item(i).error(format!(
                "pole {p} rad/s is beyond what a controller sampled at {} Hz can place (|pole| \
                 must stay below pi f_s = {:.0} rad/s)",
                Num(sample_frequency),
                Num(nyquist)
            )));
        }
    }
    placement::characteristic_polynomial(poles).map_err(|err| at.error(err.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ControllerSettings, InputError> {
        ControllerSettings::parse(Path::new("ctl.json"), text)
    }

    #[test]
    fn poles_beyond_the_nyquist_frequency_are_refused() {
        let e = parse(r#"{"poles": [-60, -120, -150, -1e300]}"#).unwrap_err();
        assert_eq!(e.field, "poles[3]");
        assert!(e.reason.contains("sampled at 5000 Hz"), "{e}");
        let e = parse(r#"{"poles": [-60, -120, [-150, 20000], [-150, -20000]]}"#).unwrap_err();
        assert_eq!(e.field, "poles[2]");
        // Just below pi f_s is allowed; a faster sample rate allows faster poles.
        assert!(parse(r#"{"poles": [-60, -120, -150, -15000]}"#).is_ok());
        assert!(parse(r#"{"sample_frequency": 20000, "poles": [-60, -120, -150, -20000]}"#).is_ok());
    }

    #[test]
    fn empty_object_gives_defaults() {
        assert_eq!(parse("{}").unwrap(), ControllerSettings::default());
    }

    #[test]
    fn fields_are_read() {
        let s = parse(
            r#"{"poles": [[-100, 50], -150, [-100, -50], -250], "sample_frequency": 10000,
                "zero_power": {"enabled": true, "gain": 2e-6}, "anti_windup": false}"#,
        )
        .unwrap();
        assert_eq!(s.poles[0], Complex::new(-100.0, 50.0));
        assert_eq!(s.sample_period(), 1e-4);
        assert!(s.zero_power.enabled && s.zero_power.gain == Some(2e-6) && !s.anti_windup);
    }

    #[test]
    fn errors_name_file_field_and_reason() {
        let e = parse(r#"{"filter_time": -1}"#).unwrap_err();
        assert_eq!(e.to_string(), "ctl.json:1:17: field `filter_time`: must be positive, found -1");
        let e = parse(r#"{"zero_power": {"rat": 1}}"#).unwrap_err();
        assert_eq!(e.field, "zero_power.rat");
        assert!(e.reason.starts_with("unknown field"));
        let e = parse(r#"{"poles": [-1, [-2, 3], -4, -5]}"#).unwrap_err();
        assert_eq!(e.field, "poles");
        assert!(e.reason.contains("conjugate"), "{}", e.reason);
        let e = parse(r#"{"poles": [-1, 2, -4, -5]}"#).unwrap_err();
        assert_eq!(e.field, "poles[1]");
        let e = parse(r#"{"voltage_limit": "48"}"#).unwrap_err();
        assert_eq!(e.field, "voltage_limit");
    }
}
