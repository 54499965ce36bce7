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

use maglev_geometry::{Document, InputError, Node};
use nalgebra::Complex;

use super::design::DesignSpec;
use super::placement;

/// Optional zero-power mode (the default design): a slow outer loop w' = -k_zp theta that
/// moves the set point until the coil current is zero (for a hybrid magnet the permanent
/// magnet then carries the load alone).
#[derive(Debug, Clone, PartialEq)]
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
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// Set point w \[m\], also the operating-point gap of the design (default 2.5 mm).
    pub set_point: f64,
    /// Closed-loop poles of the design \[rad/s\] (default {-60, -120, -150, -250}), each of
    /// magnitude below pi `sample_frequency`. The design is assigned on the continuous model;
    /// whether the sampled controller realises it is checked on the sampled closed loop
    /// ([`super::sampled::SampledLoop`], [`super::design::ControllerDesign::check_sampled_loop`]).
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
    /// [`crate::LevitationController`]).
    pub current_limit_time: f64,
    /// Gap sensor noise, standard deviation per sample \[m\] (default 1 um).
    pub gap_noise_rms: f64,
    /// Current sensor noise, standard deviation per sample of the coil current \[A\] (default
    /// 10 mA; on theta it is N times this).
    pub current_noise_rms: f64,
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
            anti_windup: true,
            zero_power: ZeroPowerSettings::default(),
        }
    }
}

const FIELDS: &[&str] = &[
    "set_point",
    "poles",
    "integral_time",
    "filter_time",
    "derivative_time",
    "sample_frequency",
    "voltage_limit",
    "current_limit",
    "current_limit_time",
    "gap_noise_rms",
    "current_noise_rms",
    "anti_windup",
    "zero_power",
];

const ZERO_POWER_FIELDS: &[&str] =
    &["enabled", "gain", "rate", "delay", "min_set_point", "max_set_point"];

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
        let doc = Document::read(path)?;
        ControllerSettings::from_node(&doc.top())
    }

    /// Parses settings from JSON text; `file` names the source in error messages.
    pub fn parse(file: &Path, text: &str) -> Result<Self, InputError> {
        let doc = Document::parse(file, text)?;
        ControllerSettings::from_node(&doc.top())
    }

    /// Reads settings from a JSON object (e.g. a `controller` member of a scenario file).
    /// Errors name the file, the field and the reason.
    pub fn from_node(node: &Node<'_>) -> Result<Self, InputError> {
        node.only(FIELDS)?;
        let mut s = ControllerSettings::default();
        let positive = |key: &str, dst: &mut f64| -> Result<(), InputError> {
            if let Some(n) = node.get_opt(key)? {
                *dst = n.positive()?;
            }
            Ok(())
        };
        let non_negative = |key: &str, dst: &mut f64| -> Result<(), InputError> {
            if let Some(n) = node.get_opt(key)? {
                *dst = n.non_negative()?;
            }
            Ok(())
        };
        positive("set_point", &mut s.set_point)?;
        positive("integral_time", &mut s.integral_time)?;
        positive("filter_time", &mut s.filter_time)?;
        positive("derivative_time", &mut s.derivative_time)?;
        positive("sample_frequency", &mut s.sample_frequency)?;
        positive("voltage_limit", &mut s.voltage_limit)?;
        positive("current_limit", &mut s.current_limit)?;
        positive("current_limit_time", &mut s.current_limit_time)?;
        non_negative("gap_noise_rms", &mut s.gap_noise_rms)?;
        non_negative("current_noise_rms", &mut s.current_noise_rms)?;
        if let Some(n) = node.get_opt("anti_windup")? {
            s.anti_windup = n.bool()?;
        }
        if let Some(n) = node.get_opt("poles")? {
            s.poles = read_poles(&n)?;
            // A controller sampled at f_s cannot place a pole beyond the Nyquist frequency
            // pi f_s (and far slower ones already suffer from the one-sample delay).
            let nyquist = std::f64::consts::PI * s.sample_frequency;
            for (p, e) in s.poles.iter().zip(n.elements()?) {
                if !(p.norm() < nyquist) {
                    return Err(e.error(format!(
                        "pole {p} rad/s is beyond what a controller sampled at {} Hz can \
                         place (|pole| must stay below pi f_s = {nyquist:.0} rad/s)",
                        s.sample_frequency
                    )));
                }
            }
        }
        if let Some(zp) = node.get_opt("zero_power")? {
            zp.only(ZERO_POWER_FIELDS)?;
            let z = &mut s.zero_power;
            if let Some(n) = zp.get_opt("enabled")? {
                z.enabled = n.bool()?;
            }
            if let Some(n) = zp.get_opt("gain")? {
                z.gain = Some(n.positive()?);
            }
            if let Some(n) = zp.get_opt("rate")? {
                z.rate = n.positive()?;
            }
            if let Some(n) = zp.get_opt("delay")? {
                z.delay = n.non_negative()?;
            }
            if let Some(n) = zp.get_opt("min_set_point")? {
                z.min_set_point = n.positive()?;
            }
            if let Some(n) = zp.get_opt("max_set_point")? {
                z.max_set_point = n.positive()?;
            }
            if z.min_set_point >= z.max_set_point {
                return Err(zp.error(format!(
                    "min_set_point ({}) must be below max_set_point ({})",
                    z.min_set_point, z.max_set_point
                )));
            }
        }
        Ok(s)
    }
}

fn read_poles(node: &Node<'_>) -> Result<Vec<Complex<f64>>, InputError> {
    let elems = node.elements()?;
    if elems.len() != 4 {
        return Err(node.error(format!(
            "expected 4 poles (gap, velocity, current linkage, integral state), found {}",
            elems.len()
        )));
    }
    let mut poles = Vec::with_capacity(4);
    for e in &elems {
        let p = if e.value().is_array() {
            let [re, im] = e.array::<2>()?;
            Complex::new(re, im)
        } else {
            Complex::new(e.f64()?, 0.0)
        };
        if p.re >= 0.0 {
            return Err(e.error(format!(
                "pole must lie in the left half-plane (negative real part), found {p}"
            )));
        }
        poles.push(p);
    }
    placement::characteristic_polynomial(&poles).map_err(|err| node.error(err.to_string()))?;
    Ok(poles)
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
        assert_eq!(e.to_string(), "ctl.json: field `filter_time`: must be positive, found -1");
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
