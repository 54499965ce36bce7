//! The analytic model of a conventional electromagnet (paper section III.B.2, eqs. 5 and 6,
//! after the paper's reference \[4\]); the magnet of the curve ride.
//!
//! # Model
//! Co-energy of the U-core magnet with pole width `a` and length `l` over a rail offset
//! laterally by `eps`, both air gaps `delta` in series (the default design):
//!
//! ```text
//! W'(theta, delta, eps) = 1/4 theta^2 mu0 l [ (a - e)/delta + (4/pi) ln(1 + pi e/(4 delta)) ],
//! e = |eps| <= a,
//! ```
//!
//! i.e. `W' = 1/2 theta^2 P_g` with the gap permeance [`super::circuit::gap_permeance`].
//! Outputs (all partial derivatives analytic, no iron, no PM, no leakage):
//!
//! - flux linkage `psi = N dW'/dtheta = N theta P_g`;
//! - lift `F = -dW'/ddelta` (> 0: attracts toward the rail, docs/formats.md);
//! - guidance `f_y = +dW'/deps` along body axis 2: the generalised force along increasing
//!   `eps`, which is negative for `eps > 0`, i.e. restoring.
//!
//! Lift and psi are even in `eps`, guidance is odd. For `|eps| >= a` the model is invalid: the
//! offset is clamped to `+-a` and [`MagnetOutput::clamped`] is set (outputs and derivatives are
//! those at the clamped offset). `delta <= 0` or non-finite inputs are errors.
//!
//! # Paper eqs. 5, 6 and the signs
//! Differentiating `W'` gives
//!
//! ```text
//! dW'/ddelta = 1/4 theta^2 mu0 l ( -(a - eps)/delta^2 - 4 eps/(4 delta^2 + pi delta eps) )
//! dW'/deps   = 1/4 theta^2 mu0 l ( -1/delta + 4/(4 delta + pi eps) )
//! ```
//!
//! which are exactly the printed eqs. 5 (`f_z`) and 6 (`f_y`) for `eps >= 0`. So the printed
//! equations are `f_z = +dW'/ddelta`, `f_y = +dW'/deps`: forces along increasing `delta` and
//! increasing `eps`. The expressions need no correction, only a sign convention: `f_z < 0`
//! (attraction closes the gap), so this module's lift is `F = -f_z = -dW'/ddelta`; `f_y` of
//! eq. 6 is already the restoring guidance force (negative for `eps > 0`) and is used as is.
//! A reading of the eqs. as `-dW'/ddelta`, `-dW'/deps` would give a repulsive lift and a
//! destabilising guidance force. The printed formulas hold only for `eps >= 0` (for
//! `eps < -4 delta/pi` the logarithm's argument becomes negative); negative offsets use `|eps|`
//! as above. Near `eps = 0`, `f_y = -(pi F / (4 a)) eps + (pi^2 F / (16 a delta)) eps |eps| +
//! O(eps^3)`: the linear guidance law used for the hybrid magnet, and, through the `eps |eps|`
//! term, a guidance force that is C1 but not C2 at `eps = 0` (its stiffness `df_y/deps` has a
//! kink there; lift and psi are C2).

use std::path::Path;

use maglev_geometry::{Document, Field, InputError};

use super::circuit::{CircuitParameters, GapShape, MU0};
use super::{FluxSecondDerivatives, MagnetInput, MagnetModel, MagnetOutput, OutOfRange};

/// The analytic electromagnet of paper eqs. 5, 6 (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct Electromagnet {
    /// Pole (yoke) width a \[m\]; default 0.020.
    pub pole_width: f64,
    /// Pole (yoke) length l \[m\]; default 0.060.
    pub length: f64,
    /// Number of turns N \[-\]; default 600.
    pub turns: f64,
    /// Coil resistance R \[ohm\]; default 6.5.
    pub resistance: f64,
}

impl Default for Electromagnet {
    /// The same a, l, N, R as the default hybrid magnet (the default design).
    fn default() -> Self {
        Electromagnet::from_circuit(&CircuitParameters::default())
    }
}

impl Electromagnet {
    /// The electromagnet with the geometry and coil of a hybrid magnet's circuit (its PM,
    /// leakage and iron are ignored).
    pub fn from_circuit(p: &CircuitParameters) -> Electromagnet {
        Electromagnet {
            pole_width: p.pole_width,
            length: p.length,
            turns: p.turns,
            resistance: p.resistance,
        }
    }

    /// Co-energy W'(theta, delta, eps) \[J\] (`theta` \[A\], `delta` \[m\] > 0, `eps` \[m\],
    /// `|eps| <= a`; no clamping here).
    pub fn coenergy(&self, theta: f64, delta: f64, eps: f64) -> f64 {
        0.25 * theta * theta * MU0 * self.length * GapShape::new(self.pole_width, delta, eps).g
    }

    /// Current linkage theta \[A\] at which the lift at `eps = 0` and gap `delta` \[m\] equals
    /// `force` \[N\] (the bias current linkage that carries a given weight):
    /// `theta = delta sqrt(4 F / (mu0 l a))`.
    pub fn current_linkage_for(&self, force: f64, delta: f64) -> f64 {
        delta * (4.0 * force / (MU0 * self.length * self.pole_width)).sqrt()
    }

    /// Checks the values read from a file (`at` is where they are): positive dimensions and
    /// turns, resistance >= 0.
    pub fn check(&self, at: &Field<'_>) -> Result<(), InputError> {
        at.child("pole_width").positive(self.pole_width)?;
        at.child("length").positive(self.length)?;
        at.child("turns").positive(self.turns)?;
        at.child("resistance").non_negative(self.resistance)?;
        Ok(())
    }

    /// Reads an electromagnet from a JSON file (fields `pole_width`, `length`, `turns`, `resistance`, all optional).
    pub fn read(path: &Path) -> Result<Electromagnet, InputError> {
        let doc = Document::read(path)?;
        let magnet: Electromagnet = doc.deserialize()?;
        magnet.check(&doc.top())?;
        Ok(magnet)
    }
}

impl MagnetModel for Electromagnet {
    fn evaluate(&self, input: MagnetInput) -> Result<MagnetOutput, OutOfRange> {
        let MagnetInput { current_linkage: theta, air_gap: delta, lateral_offset: eps } = input;
        let a = self.pole_width;
        super::check_current_and_gap(theta, delta)?;
        if eps.is_nan() {
            return Err(OutOfRange { input: "lateral_offset", value: eps, min: -a, max: a });
        }
        let clamped = eps.abs() >= a;
        let eps = eps.clamp(-a, a);
        let g = GapShape::new(a, delta, eps);
        let c = 0.25 * MU0 * self.length;
        let n = self.turns;
        let t2 = theta * theta;
        Ok(MagnetOutput {
            lift_force: -c * t2 * g.g_d,
            guidance_force: c * t2 * g.g_e,
            flux_linkage: 2.0 * c * n * theta * g.g,
            dforce_dcurrent_linkage: -2.0 * c * theta * g.g_d,
            dforce_dair_gap: -c * t2 * g.g_dd,
            dforce_dlateral_offset: -c * t2 * g.g_de,
            dguidance_dcurrent_linkage: 2.0 * c * theta * g.g_e,
            dguidance_dair_gap: c * t2 * g.g_de,
            dguidance_dlateral_offset: c * t2 * g.g_ee,
            dflux_dcurrent_linkage: 2.0 * c * n * g.g,
            dflux_dair_gap: 2.0 * c * n * theta * g.g_d,
            dflux_dlateral_offset: 2.0 * c * n * theta * g.g_e,
            clamped,
        })
    }

    fn evaluate_all(
        &self,
        inputs: &[MagnetInput],
        outputs: &mut [MagnetOutput],
    ) -> Result<(), (usize, OutOfRange)> {
        super::evaluate_each(self, inputs, outputs)
    }

    /// psi = 2 c N theta G(delta, eps) (c = mu0 l / 4) differentiated twice: linear in theta.
    fn flux_second_derivatives(
        &self,
        input: MagnetInput,
    ) -> Result<FluxSecondDerivatives, OutOfRange> {
        let MagnetInput { current_linkage: theta, air_gap: delta, lateral_offset: eps } = input;
        let a = self.pole_width;
        super::check_current_and_gap(theta, delta)?;
        if eps.is_nan() {
            return Err(OutOfRange { input: "lateral_offset", value: eps, min: -a, max: a });
        }
        let g = GapShape::new(a, delta, eps.clamp(-a, a));
        let k = 0.5 * MU0 * self.length * self.turns;
        Ok(FluxSecondDerivatives {
            theta_theta: 0.0,
            theta_gap: k * g.g_d,
            theta_offset: k * g.g_e,
            gap_gap: k * theta * g.g_dd,
            gap_offset: k * theta * g.g_de,
            offset_offset: k * theta * g.g_ee,
        })
    }

    fn turns(&self) -> f64 {
        self.turns
    }

    fn resistance(&self) -> f64 {
        self.resistance
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn input(theta: f64, delta: f64, eps: f64) -> MagnetInput {
        MagnetInput { current_linkage: theta, air_gap: delta, lateral_offset: eps }
    }

    /// Paper eq. 5 as printed (valid for eps >= 0).
    fn eq5(m: &Electromagnet, eps: f64, delta: f64, theta: f64) -> f64 {
        let a = m.pole_width;
        0.25 * theta
            * theta
            * MU0
            * m.length
            * (-(a - eps) / (delta * delta) - 4.0 * eps / (4.0 * delta * delta + PI * delta * eps))
    }

    /// Paper eq. 6 as printed (valid for eps >= 0).
    fn eq6(m: &Electromagnet, eps: f64, delta: f64, theta: f64) -> f64 {
        0.25 * theta * theta * MU0 * m.length * (-1.0 / delta + 4.0 / (4.0 * delta + PI * eps))
    }

    const POINTS: [(f64, f64, f64); 6] = [
        (1800.0, 2.5e-3, 0.0),
        (1800.0, 2.5e-3, 1.0e-3),
        (-2500.0, 1.5e-3, -4.0e-3),
        (900.0, 4.0e-3, 12.0e-3),
        (3000.0, 0.7e-3, -0.3e-3),
        (1200.0, 3.0e-3, 19.0e-3),
    ];

    fn rel(a: f64, b: f64, scale: f64) -> f64 {
        (a - b).abs() / scale.abs().max(1e-300)
    }

    #[test]
    fn outputs_are_derivatives_of_the_coenergy() {
        let m = Electromagnet::default();
        let w = |t: f64, d: f64, e: f64| m.coenergy(t, d, e);
        for &(t, d, e) in &POINTS {
            let o = m.evaluate(input(t, d, e)).unwrap();
            assert!(!o.clamped);
            let (ht, hd, he) = (1e-3 * t.abs(), 1e-4 * d, 1e-7);
            let dw_dt = (w(t + ht, d, e) - w(t - ht, d, e)) / (2.0 * ht);
            let dw_dd = (w(t, d + hd, e) - w(t, d - hd, e)) / (2.0 * hd);
            let dw_de = (w(t, d, e + he) - w(t, d, e - he)) / (2.0 * he);
            assert!(
                rel(o.flux_linkage, m.turns * dw_dt, o.flux_linkage) < 1e-7,
                "psi at {t} {d} {e}"
            );
            assert!(rel(o.lift_force, -dw_dd, o.lift_force) < 1e-7, "F at {t} {d} {e}");
            assert!(rel(o.guidance_force, dw_de, o.lift_force) < 1e-7, "f_y at {t} {d} {e}");
            assert!(o.lift_force > 0.0);
            assert!(o.guidance_force * e <= 0.0, "guidance must be restoring");
        }
    }

    #[test]
    fn partial_derivatives_match_finite_differences() {
        let m = Electromagnet::default();
        let ev = |t: f64, d: f64, e: f64| m.evaluate(input(t, d, e)).unwrap();
        for &(t, d, e) in &POINTS {
            let o = ev(t, d, e);
            // f_y is only C1 at eps = 0 (a term in eps |eps|): a small eps step.
            let (ht, hd, he) = (1e-3 * t.abs(), 1e-4 * d, 1e-8);
            let fd = |f: &dyn Fn(&MagnetOutput) -> f64, dt: f64, dd: f64, de: f64, h: f64| {
                (f(&ev(t + dt, d + dd, e + de)) - f(&ev(t - dt, d - dd, e - de))) / (2.0 * h)
            };
            let lift = |o: &MagnetOutput| o.lift_force;
            let guid = |o: &MagnetOutput| o.guidance_force;
            let psi = |o: &MagnetOutput| o.flux_linkage;
            let checks: [(&str, f64, f64, f64); 9] = [
                (
                    "dF/dtheta",
                    o.dforce_dcurrent_linkage,
                    fd(&lift, ht, 0.0, 0.0, ht),
                    o.lift_force / t,
                ),
                ("dF/ddelta", o.dforce_dair_gap, fd(&lift, 0.0, hd, 0.0, hd), o.lift_force / d),
                (
                    "dF/deps",
                    o.dforce_dlateral_offset,
                    fd(&lift, 0.0, 0.0, he, he),
                    o.lift_force / d,
                ),
                (
                    "dfy/dtheta",
                    o.dguidance_dcurrent_linkage,
                    fd(&guid, ht, 0.0, 0.0, ht),
                    o.lift_force / t,
                ),
                ("dfy/ddelta", o.dguidance_dair_gap, fd(&guid, 0.0, hd, 0.0, hd), o.lift_force / d),
                (
                    "dfy/deps",
                    o.dguidance_dlateral_offset,
                    fd(&guid, 0.0, 0.0, he, he),
                    o.lift_force / d,
                ),
                (
                    "dpsi/dtheta",
                    o.dflux_dcurrent_linkage,
                    fd(&psi, ht, 0.0, 0.0, ht),
                    o.flux_linkage / t,
                ),
                ("dpsi/ddelta", o.dflux_dair_gap, fd(&psi, 0.0, hd, 0.0, hd), o.flux_linkage / d),
                (
                    "dpsi/deps",
                    o.dflux_dlateral_offset,
                    fd(&psi, 0.0, 0.0, he, he),
                    o.flux_linkage / d,
                ),
            ];
            for (name, analytic, numeric, scale) in checks {
                assert!(
                    rel(analytic, numeric, scale) < 1e-6,
                    "{name} at ({t}, {d}, {e}): analytic {analytic:e}, finite diff. {numeric:e}"
                );
            }
            // Reciprocity N dF/dtheta = -dpsi/ddelta holds exactly for the analytic model.
            assert!(
                rel(m.turns * o.dforce_dcurrent_linkage, -o.dflux_dair_gap, o.dflux_dair_gap)
                    < 1e-14
            );
        }
    }

    #[test]
    fn printed_equations_5_and_6_are_coenergy_derivatives() {
        let m = Electromagnet::default();
        for &(t, d, e) in &POINTS {
            let e = e.abs(); // the printed equations are for eps >= 0
            let (hd, he) = (1e-4 * d, 1e-7);
            let dw_dd = (m.coenergy(t, d + hd, e) - m.coenergy(t, d - hd, e)) / (2.0 * hd);
            // W' is even in eps, so the central difference is valid at eps = 0 too.
            let dw_de = (m.coenergy(t, d, e + he) - m.coenergy(t, d, e - he)) / (2.0 * he);
            let f5 = eq5(&m, e, d, t);
            let f6 = eq6(&m, e, d, t);
            assert!(rel(f5, dw_dd, f5) < 1e-7, "eq. 5 = +dW'/ddelta");
            assert!(rel(f6, dw_de, f5) < 1e-6, "eq. 6 = +dW'/deps");
            let o = m.evaluate(input(t, d, e)).unwrap();
            assert!(rel(o.lift_force, -f5, f5) < 1e-14, "lift = -eq. 5");
            assert!(rel(o.guidance_force, f6, f5) < 1e-13, "guidance = eq. 6");
            assert!(f5 < 0.0 && f6 <= 0.0);
        }
    }

    #[test]
    fn symmetry_in_the_lateral_offset() {
        let m = Electromagnet::default();
        for &(t, d, e) in &POINTS {
            let p = m.evaluate(input(t, d, e)).unwrap();
            let n = m.evaluate(input(t, d, -e)).unwrap();
            assert_eq!(p.lift_force, n.lift_force);
            assert_eq!(p.flux_linkage, n.flux_linkage);
            assert_eq!(p.guidance_force, -n.guidance_force);
            assert_eq!(p.dforce_dlateral_offset, -n.dforce_dlateral_offset);
            assert_eq!(p.dflux_dlateral_offset, -n.dflux_dlateral_offset);
            assert_eq!(p.dguidance_dlateral_offset, n.dguidance_dlateral_offset);
        }
        // Linear guidance law near eps = 0: f_y = -(pi F / (4 a)) eps.
        let e = 1e-6;
        let o = m.evaluate(input(1800.0, 2.5e-3, e)).unwrap();
        let k = PI * o.lift_force / (4.0 * m.pole_width);
        assert!(rel(o.guidance_force, -k * e, k * e) < 1e-3);
    }

    #[test]
    fn offsets_beyond_the_pole_width_are_clamped() {
        let m = Electromagnet::default();
        let edge = m.evaluate(input(1500.0, 2e-3, 0.02)).unwrap();
        let out = m.evaluate(input(1500.0, 2e-3, 0.035)).unwrap();
        assert!(edge.clamped && out.clamped);
        assert_eq!(edge.lift_force, out.lift_force);
        let neg = m.evaluate(input(1500.0, 2e-3, -0.035)).unwrap();
        assert!(neg.clamped);
        assert_eq!(neg.guidance_force, -out.guidance_force);
        assert!(!m.evaluate(input(1500.0, 2e-3, 0.0199)).unwrap().clamped);
        assert_eq!(m.evaluate(input(1500.0, 0.0, 0.0)).unwrap_err().input, "air_gap");
        assert_eq!(m.evaluate(input(1500.0, 1e-3, f64::NAN)).unwrap_err().input, "lateral_offset");
    }

    #[test]
    fn bias_current_linkage_carries_the_weight() {
        let m = Electromagnet::default();
        let f = 80.0 * 9.81 / 4.0;
        let t = m.current_linkage_for(f, 2.5e-3);
        let o = m.evaluate(input(t, 2.5e-3, 0.0)).unwrap();
        assert!(rel(o.lift_force, f, f) < 1e-13);
    }

    #[test]
    fn loader() {
        let read = |text: &str| {
            let doc = Document::parse(Path::new("em.json"), text)?;
            let magnet: Electromagnet = doc.deserialize()?;
            magnet.check(&doc.top()).map(|()| magnet)
        };
        let e = read(r#"{"turns": 500, "colour": 1}"#).unwrap_err();
        assert_eq!((e.file.to_str().unwrap(), e.field.as_str()), ("em.json", "colour"));
        let e = read(r#"{"turns": -500}"#).unwrap_err();
        assert_eq!(e.field, "turns");
        let m = read(r#"{"turns": 500}"#).unwrap();
        assert_eq!((m.turns, m.pole_width), (500.0, 0.020));
    }
}
