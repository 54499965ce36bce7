//! Magnetic equivalent circuit of the hybrid-excited support magnet (the default design,
//! "Look-up tables by a magnetic equivalent circuit"), used in place of the paper's 3D finite
//! element model to compute the look-up tables F(theta, delta) and psi(theta, delta) of paper
//! section III.B.1 (Figs. 3-6).
//!
//! # The network
//! A U-core with two poles side by side faces a steel rail; an NdFeB block sits in the yoke back
//! in series with the coil. One loop with a leakage branch across the pole legs:
//!
//! ```text
//!   source branch (flux Phi_S):   theta + theta_pm = Phi_S R_m + l_core H(Phi_S / A) + V
//!   leakage branch:               Phi_sigma = P_sigma V
//!   gap branch (flux Phi_G):      V = Phi_G / P_g(delta, eps) + l_rail H(Phi_G / A)
//!   node:                         Phi_S = Phi_G + Phi_sigma
//! ```
//!
//! with `theta_pm = Hc h_m`, `Hc = Br / (mu0 mu_rec)`, `R_m = h_m / (mu0 mu_rec A)`, `A = a l`,
//! `H(B)` the inverse of the B-H curve [`BhCurve`] of core and rail, and `P_g` the permeance of
//! the two air gaps in series, [`gap_permeance`].
//!
//! # Solution
//! Eliminating `V` and `Phi_S` leaves one equation in the gap flux `Phi_G`; every term of it is
//! strictly increasing in `Phi_G` and odd, so it is solved by a bracketed (safeguarded) Newton
//! iteration on `[0, |Theta| P_g]`, `Theta = theta + theta_pm`. Each of its evaluations inverts
//! the B-H curve of rail and core, again by a bracketed Newton iteration (the B-H curve is
//! increasing and concave for H > 0). Both levels converge to machine precision, which the
//! finite-difference reciprocity tests rely on.
//!
//! Outputs: flux linkage `psi = N Phi_S`; lift `F = -dW'/ddelta` at constant theta, which for
//! this network is `F = -1/2 V_g^2 dP_g/ddelta` with the gap's magnetic voltage
//! `V_g = Phi_G / P_g` (only `P_g` depends on delta); guidance `f_y = dW'/deps =
//! 1/2 V_g^2 dP_g/deps` (restoring). Hence the reciprocity `N dF/dtheta = -dpsi/ddelta`.
//!
//! Switches: [`CircuitParameters::permanent_magnet`] (off: the PM block is replaced by ideal
//! iron, no MMF and no reluctance), [`CircuitParameters::leakage`] (off: `P_sigma = 0`) and
//! [`CircuitParameters::ideal_iron`] (on: `H = 0` in core and rail). With all three off/off/on
//! the circuit reduces exactly to the analytic electromagnet of paper eqs. 5, 6
//! ([`super::electromagnet`]): `Phi = theta P_g`.

use std::f64::consts::PI;
use std::path::Path;

use maglev_geometry::{Document, Field, InputError, Num};

use super::OutOfRange;

/// Permeability of free space mu0 \[H/m\].
pub const MU0: f64 = 4.0e-7 * PI;

/// Permeance of the two air gaps in series, `P_g(delta, eps) = 1/2 mu0 l G(delta, |eps|)` with
/// `G = (a - |eps|)/delta + (4/pi) ln(1 + pi |eps| / (4 delta))` (the default design; the
/// bracket of the co-energy behind paper eqs. 5, 6).
///
/// `a` pole width \[m\], `l` length \[m\], `delta` air gap \[m\] (> 0), `eps` lateral offset \[m\]
/// (`|eps| <= a` for the formula to be meaningful). Returns `(P_g \[H\], dP_g/ddelta \[H/m\],
/// dP_g/deps \[H/m\])`; the last is odd in `eps` and zero at `eps = 0`.
pub fn gap_permeance(a: f64, l: f64, delta: f64, eps: f64) -> (f64, f64, f64) {
    let g = GapShape::new(a, delta, eps);
    let k = 0.5 * MU0 * l;
    (k * g.g, k * g.g_d, k * g.g_e)
}

/// The dimensionless-per-length shape function `G(delta, |eps|)` of the gap permeance
/// (`P_g = 1/2 mu0 l G`) and its derivatives up to second order; `g_e`, `g_de` carry the sign
/// of `eps` (derivatives with respect to the signed offset).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GapShape {
    /// G \[1/1 ... m/m\]: (a - e)/delta + (4/pi) ln(1 + pi e/(4 delta)), e = |eps|.
    pub g: f64,
    /// dG/ddelta \[1/m\].
    pub g_d: f64,
    /// dG/deps \[1/m\].
    pub g_e: f64,
    /// d2G/ddelta2 \[1/m^2\].
    pub g_dd: f64,
    /// d2G/(ddelta deps) \[1/m^2\].
    pub g_de: f64,
    /// d2G/deps2 \[1/m^2\].
    pub g_ee: f64,
}

impl GapShape {
    pub(crate) fn new(a: f64, delta: f64, eps: f64) -> GapShape {
        let e = eps.abs();
        let s = if eps < 0.0 { -1.0 } else { 1.0 };
        let q = 4.0 * delta + PI * e;
        let g = (a - e) / delta + (4.0 / PI) * (PI * e / (4.0 * delta)).ln_1p();
        let g_d = -(a - e) / (delta * delta) - 4.0 * e / (delta * q);
        let g_e = -1.0 / delta + 4.0 / q;
        let g_dd = 2.0 * (a - e) / (delta * delta * delta)
            + 4.0 * e * (q + 4.0 * delta) / (delta * delta * q * q);
        let g_de = 1.0 / (delta * delta) - 16.0 / (q * q);
        let g_ee = -4.0 * PI / (q * q);
        GapShape { g, g_d, g_e: s * g_e, g_dd, g_de: s * g_de, g_ee }
    }
}

/// B-H curve of core and rail steel, `B(H) = mu0 H + (2 Js/pi) atan(pi mu0 (mu_ri - 1) H /
/// (2 Js))` (the default design): initial relative permeability `mu_ri`, saturation
/// polarisation `Js`. Odd, strictly increasing, concave for H > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BhCurve {
    /// Saturation polarisation Js \[T\].
    pub saturation_polarisation: f64,
    /// Initial relative permeability mu_ri \[-\] (> 1).
    pub initial_permeability: f64,
}

impl BhCurve {
    fn k(&self) -> f64 {
        PI * MU0 * (self.initial_permeability - 1.0) / (2.0 * self.saturation_polarisation)
    }

    /// Flux density B \[T\] at field strength `h` \[A/m\].
    pub fn b(&self, h: f64) -> f64 {
        MU0 * h + 2.0 * self.saturation_polarisation / PI * (self.k() * h).atan()
    }

    /// Differential permeability dB/dH \[H/m\] at `h` \[A/m\].
    pub fn db_dh(&self, h: f64) -> f64 {
        let kh = self.k() * h;
        MU0 + MU0 * (self.initial_permeability - 1.0) / (1.0 + kh * kh)
    }

    /// Field strength H \[A/m\] for flux density `b` \[T\] (inverse of [`BhCurve::b`]), by a
    /// bracketed Newton iteration to machine precision.
    pub fn h(&self, b: f64) -> f64 {
        let t = b.abs();
        if t == 0.0 {
            return 0.0;
        }
        let js = self.saturation_polarisation;
        // B(H) <= mu0 mu_ri H and B(H) <= Js + mu0 H: both guesses lie left of the root, and
        // Newton on an increasing concave function converges monotonically from the left.
        let x0 = (t / (MU0 * self.initial_permeability)).max((t - js) / MU0);
        let h = solve_increasing(0.0, t / MU0, x0, |h| (self.b(h) - t, self.db_dh(h)));
        h.copysign(b)
    }
}

/// Finds the root of a strictly increasing function on `[lo, hi]` (`f(lo) <= 0 <= f(hi)`) by
/// Newton steps from `x0`, falling back to bisection whenever a step leaves the bracket.
/// `f` returns the value and the derivative.
fn solve_increasing(mut lo: f64, mut hi: f64, x0: f64, f: impl Fn(f64) -> (f64, f64)) -> f64 {
    // A NaN bound (from parameters far out of range) has no root to find; `clamp` would panic.
    if !(lo <= hi) {
        return f64::NAN;
    }
    let mut x = x0.clamp(lo, hi);
    for _ in 0..200 {
        let (r, d) = f(x);
        if r == 0.0 {
            return x;
        }
        if r < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let mut xn = x - r / d;
        if !(xn > lo && xn < hi) {
            xn = 0.5 * (lo + hi);
        }
        if (xn - x).abs() <= 2.0 * f64::EPSILON * xn.abs()
            || hi - lo <= 2.0 * f64::EPSILON * hi.abs()
        {
            return xn;
        }
        x = xn;
    }
    x
}

/// All parameters of the magnetic equivalent circuit, with the defaults of the default design
/// ([`Default`]). SI units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct CircuitParameters {
    /// Pole width a (lateral) \[m\]; default 0.020.
    pub pole_width: f64,
    /// Pole length l (along travel) \[m\]; default 0.060.
    pub length: f64,
    /// Remanence Br of the permanent magnet \[T\]; default 1.20.
    pub remanence: f64,
    /// Relative recoil permeability mu_rec of the permanent magnet \[-\]; default 1.05.
    pub recoil_permeability: f64,
    /// Thickness h_m of the permanent magnet (along its magnetisation) \[m\]; default 0.0036.
    /// Its area is the pole area a l.
    pub magnet_thickness: f64,
    /// Number of turns N of the coil \[-\]; default 600.
    pub turns: f64,
    /// Coil resistance R \[ohm\]; default 6.5.
    pub resistance: f64,
    /// Iron path length l_core in the U-core \[m\]; default 0.12.
    pub core_length: f64,
    /// Iron path length l_rail in the rail \[m\]; default 0.06.
    pub rail_length: f64,
    /// Saturation polarisation Js of the B-H curve \[T\]; default 1.8.
    pub saturation_polarisation: f64,
    /// Initial relative permeability mu_ri of the B-H curve \[-\]; default 2000.
    pub initial_permeability: f64,
    /// Pole-to-pole leakage permeance per mu0 l: `P_sigma = mu0 l leakage_factor` \[-\];
    /// default 0.6.
    pub leakage_factor: f64,
    /// Whether the permanent magnet is present; `false` replaces it by ideal iron (no MMF, no
    /// reluctance). Default `true`.
    pub permanent_magnet: bool,
    /// Whether the leakage branch is present; `false` sets `P_sigma = 0`. Default `true`.
    pub leakage: bool,
    /// Whether core and rail are ideal iron (`H = 0`, infinite permeability) instead of the
    /// nonlinear B-H curve. Default `false`.
    pub ideal_iron: bool,
}

impl Default for CircuitParameters {
    fn default() -> Self {
        CircuitParameters {
            pole_width: 0.020,
            length: 0.060,
            remanence: 1.20,
            recoil_permeability: 1.05,
            magnet_thickness: 0.0036,
            turns: 600.0,
            resistance: 6.5,
            core_length: 0.12,
            rail_length: 0.06,
            saturation_polarisation: 1.8,
            initial_permeability: 2000.0,
            leakage_factor: 0.6,
            permanent_magnet: true,
            leakage: true,
            ideal_iron: false,
        }
    }
}

/// The solved state of the circuit at one (theta, delta, eps). SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CircuitSolution {
    /// Flux Phi_S of the source branch (coil, PM, core) \[Wb\].
    pub source_flux: f64,
    /// Flux Phi_G through the air gaps and the rail \[Wb\].
    pub gap_flux: f64,
    /// Leakage flux Phi_sigma between the pole legs \[Wb\].
    pub leakage_flux: f64,
    /// Magnetic voltage V across the pole legs \[A\].
    pub pole_mmf: f64,
    /// Magnetic voltage V_g = Phi_G / P_g across the two air gaps \[A\].
    pub gap_mmf: f64,
    /// Field strength in the core \[A/m\].
    pub core_field: f64,
    /// Field strength in the rail \[A/m\].
    pub rail_field: f64,
    /// Gap permeance P_g(delta, eps) \[H\].
    pub gap_permeance: f64,
    /// Flux linkage psi = N Phi_S \[Wb\].
    pub flux_linkage: f64,
    /// Lift force F = -1/2 V_g^2 dP_g/ddelta \[N\] (> 0: attracts toward the rail).
    pub lift_force: f64,
    /// Guidance force 1/2 V_g^2 dP_g/deps \[N\] along +eps (restoring).
    pub guidance_force: f64,
}

impl CircuitParameters {
    /// Pole cross-section A = a l \[m^2\] (also the PM's and the iron path's cross-section).
    pub fn area(&self) -> f64 {
        self.pole_width * self.length
    }

    /// The MMF theta_pm = Hc h_m of the permanent magnet \[A\] (`Hc = Br / (mu0 mu_rec)`); zero
    /// with the PM switched off.
    pub fn magnet_mmf(&self) -> f64 {
        if self.permanent_magnet {
            self.remanence / (MU0 * self.recoil_permeability) * self.magnet_thickness
        } else {
            0.0
        }
    }

    /// The internal reluctance R_m = h_m / (mu0 mu_rec A) of the permanent magnet \[1/H\]; zero
    /// with the PM switched off.
    pub fn magnet_reluctance(&self) -> f64 {
        if self.permanent_magnet {
            self.magnet_thickness / (MU0 * self.recoil_permeability * self.area())
        } else {
            0.0
        }
    }

    /// Leakage permeance P_sigma = mu0 l leakage_factor \[H\]; zero with leakage switched off.
    pub fn leakage_permeance(&self) -> f64 {
        if self.leakage {
            MU0 * self.length * self.leakage_factor
        } else {
            0.0
        }
    }

    /// The B-H curve of core and rail.
    pub fn bh_curve(&self) -> BhCurve {
        BhCurve {
            saturation_polarisation: self.saturation_polarisation,
            initial_permeability: self.initial_permeability,
        }
    }

    /// MMF drop over an iron path of `length` carrying `flux`, and its derivative with respect
    /// to the flux.
    fn iron_mmf(&self, bh: &BhCurve, length: f64, flux: f64) -> (f64, f64, f64) {
        if self.ideal_iron || length == 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let area = self.area();
        let h = bh.h(flux / area);
        (length * h, length / (area * bh.db_dh(h)), h)
    }

    /// Solves the circuit at current linkage `theta` \[A\], air gap `delta` \[m\] (> 0) and
    /// lateral offset `eps` \[m\] (`|eps| < a`).
    pub fn solve(&self, theta: f64, delta: f64, eps: f64) -> Result<CircuitSolution, OutOfRange> {
        let a = self.pole_width;
        super::check_current_and_gap(theta, delta)?;
        if eps.is_nan() || eps.abs() >= a {
            return Err(OutOfRange { input: "lateral_offset", value: eps, min: -a, max: a });
        }
        let (pg, dpg_d, dpg_e) = gap_permeance(a, self.length, delta, eps);
        let rm = self.magnet_reluctance();
        let ps = self.leakage_permeance();
        let bh = self.bh_curve();
        let total = theta + self.magnet_mmf();
        let t = total.abs();
        let sign = if total < 0.0 { -1.0 } else { 1.0 };

        // Everything below for the magnitude t >= 0; all quantities are odd in Theta.
        let branch = |phi_g: f64| {
            let (m_r, dm_r, h_r) = self.iron_mmf(&bh, self.rail_length, phi_g);
            let v = phi_g / pg + m_r;
            let dv = 1.0 / pg + dm_r;
            let phi_s = phi_g + ps * v;
            let dphi_s = 1.0 + ps * dv;
            let (m_c, dm_c, h_c) = self.iron_mmf(&bh, self.core_length, phi_s);
            let r = phi_s * rm + m_c + v - t;
            let dr = (rm + dm_c) * dphi_s + dv;
            (r, dr, v, phi_s, h_r, h_c)
        };
        let phi_g = if t == 0.0 {
            0.0
        } else {
            // Linear estimate with unsaturated iron as the starting point.
            let area = self.area();
            let (r_rail, r_core) = if self.ideal_iron {
                (0.0, 0.0)
            } else {
                let mu = MU0 * self.initial_permeability * area;
                (self.rail_length / mu, self.core_length / mu)
            };
            let rg = 1.0 / pg + r_rail;
            let x0 = t / ((1.0 + ps * rg) * (rm + r_core) + rg);
            // residual(phi) >= phi / P_g - t, so the root lies in [0, t P_g].
            solve_increasing(0.0, t * pg, x0, |x| {
                let (r, dr, ..) = branch(x);
                (r, dr)
            })
        };
        let (_, _, v, phi_s, h_r, h_c) = branch(phi_g);
        let vg = phi_g / pg;
        Ok(CircuitSolution {
            source_flux: sign * phi_s,
            gap_flux: sign * phi_g,
            leakage_flux: sign * ps * v,
            pole_mmf: sign * v,
            gap_mmf: sign * vg,
            core_field: sign * h_c,
            rail_field: sign * h_r,
            gap_permeance: pg,
            flux_linkage: sign * self.turns * phi_s,
            lift_force: -0.5 * vg * vg * dpg_d,
            guidance_force: 0.5 * vg * vg * dpg_e,
        })
    }

    /// Checks parameters read from a file (`at` is where they are): every field is optional
    /// in the file (defaults of [`CircuitParameters::default`]) and has the name of the
    /// struct's field; dimensions, turns, permeabilities and the saturation polarisation are
    /// positive, the initial permeability above 1, the rest >= 0.
    pub fn check(&self, at: &Field<'_>) -> Result<(), InputError> {
        for (key, value) in [
            ("pole_width", self.pole_width),
            ("length", self.length),
            ("recoil_permeability", self.recoil_permeability),
            ("turns", self.turns),
            ("saturation_polarisation", self.saturation_polarisation),
        ] {
            at.child(key).positive(value)?;
        }
        for (key, value) in [
            ("remanence", self.remanence),
            ("magnet_thickness", self.magnet_thickness),
            ("resistance", self.resistance),
            ("core_length", self.core_length),
            ("rail_length", self.rail_length),
            ("leakage_factor", self.leakage_factor),
        ] {
            at.child(key).non_negative(value)?;
        }
        if !(self.initial_permeability > 1.0) {
            return Err(at.child("initial_permeability").error(format!(
                "must be greater than 1, found {}",
                Num(self.initial_permeability)
            )));
        }
        Ok(())
    }

    /// The JSON Schema of a circuit file (docs/schemas/, with its `grid`; kept equal to the
    /// derived one by tests/schemas.rs).
    pub const SCHEMA: &'static str = include_str!("../../../docs/schemas/circuit.schema.json");

    /// Reads circuit parameters from a JSON file (the fields of [`CircuitParameters::check`]).
    pub fn read(path: &Path) -> Result<CircuitParameters, InputError> {
        let doc = Document::read(path)?;
        doc.refuse_arrays_for_objects(Self::SCHEMA)?;
        let parameters: CircuitParameters = doc.deserialize()?;
        parameters.check(&doc.top())?;
        Ok(parameters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<CircuitParameters, InputError> {
        let doc = Document::parse(Path::new("circuit.json"), text)?;
        let parameters: CircuitParameters = doc.deserialize()?;
        parameters.check(&doc.top()).map(|()| parameters)
    }

    /// Parameters far out of range (a pole width of 5e-324 m) gave a NaN flux density, and
    /// the inverse B-H curve panicked in `clamp`; the table of such a circuit is refused.
    #[test]
    fn a_circuit_far_out_of_range_gives_an_error_not_a_panic() {
        let bh = CircuitParameters::default().bh_curve();
        assert!(bh.h(f64::NAN).is_nan());
        let grid = crate::magnet::TableGrid::default();
        for params in [
            CircuitParameters { pole_width: 5e-324, ..Default::default() },
            CircuitParameters { recoil_permeability: 5e-324, ..Default::default() },
            CircuitParameters { magnet_thickness: 1.7e308, ..Default::default() },
        ] {
            let e = crate::magnet::MagnetTable::from_circuit(
                &params,
                &grid,
                crate::magnet::OutOfRangePolicy::Clamp,
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("not finite"), "{e}");
        }
    }

    #[test]
    fn bh_inverse_round_trip() {
        let bh = CircuitParameters::default().bh_curve();
        for &b in &[-3.0, -1.79, -0.2, 1e-9, 0.1, 1.0, 1.5, 1.8, 2.0, 2.5, 5.0] {
            let h = bh.h(b);
            assert!((bh.b(h) - b).abs() <= 4.0 * f64::EPSILON * b.abs(), "b {b}: {}", bh.b(h));
        }
        // Unsaturated: mu ~ mu0 mu_ri.
        let h = bh.h(0.01);
        assert!((0.01 / (MU0 * h) / 2000.0 - 1.0).abs() < 1e-3);
    }

    #[test]
    fn circuit_equations_hold() {
        let p = CircuitParameters::default();
        for &(theta, delta, eps) in &[
            (0.0, 2.5e-3, 0.0),
            (3000.0, 0.8e-3, 0.0),
            (-2000.0, 4e-3, 3e-3),
            (-5000.0, 2e-3, 0.0),
        ] {
            let s = p.solve(theta, delta, eps).unwrap();
            let bh = p.bh_curve();
            let a = p.area();
            let src = s.source_flux * p.magnet_reluctance()
                + p.core_length * bh.h(s.source_flux / a)
                + s.pole_mmf;
            let scale = (theta + p.magnet_mmf()).abs();
            assert!((src - theta - p.magnet_mmf()).abs() <= 1e-12 * scale, "{src}");
            let gap = s.gap_flux / s.gap_permeance + p.rail_length * bh.h(s.gap_flux / a);
            assert!((gap - s.pole_mmf).abs() <= 1e-12 * scale);
            assert!(
                (s.source_flux - s.gap_flux - s.leakage_flux).abs() <= 1e-15 * s.source_flux.abs()
            );
            assert!((s.leakage_flux - p.leakage_permeance() * s.pole_mmf).abs() <= 1e-15);
            assert!(s.lift_force >= 0.0);
        }
    }

    /// Central differences of (F, psi, f_y) of the circuit solution.
    fn circuit_fd(
        p: &CircuitParameters,
        t: f64,
        d: f64,
        e: f64,
        dt: f64,
        dd: f64,
        de: f64,
    ) -> [f64; 3] {
        let a = p.solve(t + dt, d + dd, e + de).unwrap();
        let b = p.solve(t - dt, d - dd, e - de).unwrap();
        let h = 2.0 * (dt + dd + de);
        [
            (a.lift_force - b.lift_force) / h,
            (a.flux_linkage - b.flux_linkage) / h,
            (a.guidance_force - b.guidance_force) / h,
        ]
    }

    #[test]
    fn reciprocity_of_the_circuit() {
        // N dF/dtheta = -dpsi/ddelta (both from finite differences of the circuit solution),
        // and likewise N df_y/dtheta = dpsi/deps; at points from the unsaturated to the
        // saturated range, with and without lateral offset, with reversed flux.
        let p = CircuitParameters::default();
        let points = [
            (0.0, 2.5e-3, 0.0),
            (1500.0, 1.0e-3, 0.0),
            (6000.0, 0.5e-3, 0.0),
            (-2000.0, 4.0e-3, 0.0),
            (-3900.0, 1.5e-3, 0.0),
            (800.0, 2.0e-3, 5.0e-3),
            (4000.0, 0.8e-3, -2.0e-3),
        ];
        for &(t, d, e) in &points {
            let [df_dt, _, dfy_dt] = circuit_fd(&p, t, d, e, 0.5, 0.0, 0.0);
            let [_, dpsi_dd, _] = circuit_fd(&p, t, d, e, 0.0, 1e-7, 0.0);
            let [_, dpsi_de, _] = circuit_fd(&p, t, d, e, 0.0, 0.0, 1e-7);
            let lhs = p.turns * df_dt;
            assert!(
                (lhs + dpsi_dd).abs() <= 1e-6 * dpsi_dd.abs(),
                "at ({t}, {d}, {e}): N dF/dtheta = {lhs:e}, -dpsi/ddelta = {:e}",
                -dpsi_dd
            );
            let lhs = p.turns * dfy_dt;
            assert!(
                (lhs - dpsi_de).abs() <= 1e-6 * dpsi_de.abs() + 1e-9 * dpsi_dd.abs(),
                "at ({t}, {d}, {e}): N dfy/dtheta = {lhs:e}, dpsi/deps = {dpsi_de:e}"
            );
        }
    }

    #[test]
    fn reciprocity_detects_a_wrong_force_formula() {
        // Negative control: F' = -1/2 V^2 dP_g/ddelta with the pole MMF V in place of the gap
        // MMF V_g violates reciprocity (the rail's MMF drop is not part of the gap), so the
        // finite-difference check above can fail.
        let p = CircuitParameters::default();
        let wrong = |t: f64, d: f64| {
            let s = p.solve(t, d, 0.0).unwrap();
            let (_, dpg, _) = gap_permeance(p.pole_width, p.length, d, 0.0);
            -0.5 * s.pole_mmf * s.pole_mmf * dpg
        };
        let (t, d) = (5000.0, 0.8e-3);
        let df_dt = (wrong(t + 0.5, d) - wrong(t - 0.5, d)) / 1.0;
        let [_, dpsi_dd, _] = circuit_fd(&p, t, d, 0.0, 0.0, 1e-7, 0.0);
        assert!((p.turns * df_dt + dpsi_dd).abs() > 1e-3 * dpsi_dd.abs());
    }

    #[test]
    fn ideal_circuit_reduces_to_the_analytic_electromagnet() {
        use crate::magnet::{Electromagnet, MagnetInput, MagnetModel};
        let p = CircuitParameters {
            permanent_magnet: false,
            leakage: false,
            ideal_iron: true,
            ..CircuitParameters::default()
        };
        let em = Electromagnet::from_circuit(&p);
        for &(t, d, e) in &[
            (1800.0, 2.5e-3, 0.0),
            (1800.0, 2.5e-3, 3.0e-3),
            (-2500.0, 1.0e-3, -7.0e-3),
            (5000.0, 0.5e-3, 0.0),
            (300.0, 6.0e-3, 15.0e-3),
        ] {
            let s = p.solve(t, d, e).unwrap();
            let o = em
                .evaluate(MagnetInput { current_linkage: t, air_gap: d, lateral_offset: e })
                .unwrap();
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-13 * y.abs().max(1e-300);
            assert!(close(s.lift_force, o.lift_force), "F {} vs {}", s.lift_force, o.lift_force);
            assert!(
                close(s.flux_linkage, o.flux_linkage),
                "psi {} vs {}",
                s.flux_linkage,
                o.flux_linkage
            );
            assert!(
                (s.guidance_force - o.guidance_force).abs() <= 1e-13 * o.lift_force,
                "f_y {} vs {}",
                s.guidance_force,
                o.guidance_force
            );
        }
        // Each switch matters: the full circuit differs from the analytic model.
        let full = CircuitParameters::default().solve(1800.0, 2.5e-3, 0.0).unwrap();
        assert!((full.lift_force - p.solve(1800.0, 2.5e-3, 0.0).unwrap().lift_force).abs() > 10.0);
    }

    #[test]
    fn default_magnet_carries_a_quarter_of_the_vehicle_without_current() {
        let s = CircuitParameters::default().solve(0.0, 2.5e-3, 0.0).unwrap();
        let target = 80.0 * 9.81 / 4.0;
        eprintln!(
            "default circuit, theta = 0, delta = 2.5 mm: F = {:.2} N (m_v g / 4 = {target:.2} N), \
             psi = {:.4} Wb, B_gap = {:.3} T, leakage {:.1} %",
            s.lift_force,
            s.flux_linkage,
            s.gap_flux / CircuitParameters::default().area(),
            100.0 * s.leakage_flux / s.source_flux
        );
        assert!((s.lift_force / target - 1.0).abs() < 0.15, "F = {}", s.lift_force);
    }

    #[test]
    fn zero_net_mmf_gives_zero_flux() {
        let p = CircuitParameters::default();
        let s = p.solve(-p.magnet_mmf(), 2.5e-3, 0.0).unwrap();
        assert!(s.source_flux.abs() < 1e-12 && s.lift_force.abs() < 1e-9);
    }

    #[test]
    fn rejects_invalid_inputs() {
        let p = CircuitParameters::default();
        assert_eq!(p.solve(0.0, 0.0, 0.0).unwrap_err().input, "air_gap");
        assert_eq!(p.solve(f64::NAN, 1e-3, 0.0).unwrap_err().input, "current_linkage");
        assert_eq!(p.solve(0.0, 1e-3, -0.02).unwrap_err().input, "lateral_offset");
    }

    #[test]
    fn loader_defaults_and_overrides() {
        assert_eq!(parse("{}").unwrap(), CircuitParameters::default());
        let p = parse(r#"{"turns": 400, "ideal_iron": true, "leakage": false}"#).unwrap();
        assert_eq!(p.turns, 400.0);
        assert!(p.ideal_iron && !p.leakage && p.permanent_magnet);
        assert_eq!(p.pole_width, 0.020);
    }

    #[test]
    fn loader_errors_name_file_and_field() {
        let e = parse(r#"{"turns": -3}"#).unwrap_err();
        assert_eq!((e.file.to_str().unwrap(), e.field.as_str()), ("circuit.json", "turns"));
        let e = parse(r#"{"pole_widht": 0.02}"#).unwrap_err();
        assert_eq!(e.field, "pole_widht");
        assert!(e.reason.contains("unknown field"), "{e}");
        let e = parse(r#"{"leakage": 1}"#).unwrap_err();
        assert_eq!(e.field, "leakage");
        let e = parse(r#"{"initial_permeability": 0.5}"#).unwrap_err();
        assert_eq!(e.field, "initial_permeability");
        assert!(
            e.to_string().starts_with("circuit.json:1:26: field `initial_permeability`"),
            "{e}"
        );
    }
}
