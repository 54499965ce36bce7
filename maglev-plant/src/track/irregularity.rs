//! Track irregularity: a rail's deviation from its ideal line, drawn from a power spectral
//! density with a seed.
//!
//! The spectrum is the form widely used for guideways and railway track,
//! S(Omega) = A Omega_c^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2)) \[m^2 / (rad/m)\],
//! one-sided in the spatial frequency Omega \[rad/m\] (the variance is the integral of S over
//! Omega > 0), with the roughness A \[m rad\] and the corner frequencies Omega_c and Omega_r
//! \[rad/m\]. [`RailProfile::draw`] realises it as a sum of cosines,
//! z(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x + phi_k), with the Omega_k evenly
//! spaced over the band of wavelengths asked for and phases phi_k uniform in \[0, 2 pi) from
//! xoshiro256** seeded with the seed: the same seed gives the same rail. What a gap sensor sees
//! and what the magnet sees is this one surface.

use std::f64::consts::PI;

use rand_xoshiro::rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256StarStar;

use std::path::Path;

use super::guideway::Rail;
use super::joints::{JointsFormat, RailJoints};
use maglev_geometry::{Field, InputError};

/// A spectrum's or profile's numbers that are not physical.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("irregularity: field `{field}`: {reason}")]
pub struct InvalidIrregularity {
    /// The field.
    pub field: &'static str,
    /// Why.
    pub reason: String,
}

/// The most cosines a profile sums: each evaluation of the height costs one per component.
pub const MAX_PROFILE_COMPONENTS: usize = 100_000;

/// S(Omega) = A Omega_c^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2)) (module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrregularitySpectrum {
    /// Roughness A \[m rad\].
    pub roughness: f64,
    /// Corner frequency Omega_c \[rad/m\].
    pub cutoff: f64,
    /// Corner frequency Omega_r \[rad/m\] (below Omega_c).
    pub roll_off: f64,
}

impl IrregularitySpectrum {
    /// Checks the numbers: A at least 0, the corners positive and finite.
    pub fn check(&self) -> Result<(), InvalidIrregularity> {
        if !(self.roughness >= 0.0 && self.roughness.is_finite()) {
            return Err(InvalidIrregularity {
                field: "roughness",
                reason: format!("must be a number of m rad, at least 0, found {}", self.roughness),
            });
        }
        for (field, value) in [("cutoff", self.cutoff), ("roll_off", self.roll_off)] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(InvalidIrregularity {
                    field,
                    reason: format!("must be a positive spatial frequency in rad/m, found {value}"),
                });
            }
        }
        Ok(())
    }

    /// S(Omega) \[m^2 / (rad/m)\] at the spatial frequency `omega` \[rad/m\].
    pub fn density(&self, omega: f64) -> f64 {
        let (c2, r2, w2) =
            (self.cutoff * self.cutoff, self.roll_off * self.roll_off, omega * omega);
        self.roughness * c2 / ((w2 + r2) * (w2 + c2))
    }
}

/// A rail's vertical (or lateral) deviation along its length, a sum of cosines (module
/// documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct RailProfile {
    /// (spatial frequency \[rad/m\], amplitude \[m\], phase \[rad\]) per component.
    components: Vec<(f64, f64, f64)>,
}

impl RailProfile {
    /// A profile of `spectrum` over wavelengths from `shortest` to `longest` \[m\] in
    /// `components` cosines, with phases drawn from `seed`.
    pub fn draw(
        spectrum: &IrregularitySpectrum,
        shortest: f64,
        longest: f64,
        components: usize,
        seed: u64,
    ) -> Result<RailProfile, InvalidIrregularity> {
        spectrum.check()?;
        if !(shortest > 0.0 && longest.is_finite() && shortest < longest) {
            return Err(InvalidIrregularity {
                field: "wavelengths",
                reason: format!(
                    "need the shortest below the longest, both positive lengths in m, found \
                     {shortest} and {longest}"
                ),
            });
        }
        if !(1..=MAX_PROFILE_COMPONENTS).contains(&components) {
            return Err(InvalidIrregularity {
                field: "components",
                reason: format!("must be 1 to {MAX_PROFILE_COMPONENTS}, found {components}"),
            });
        }
        let (lo, hi) = (2.0 * PI / longest, 2.0 * PI / shortest);
        let step = (hi - lo) / components as f64;
        let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
        let components = (0..components)
            .map(|k| {
                let omega = lo + (k as f64 + 0.5) * step;
                let amplitude = (2.0 * spectrum.density(omega) * step).sqrt();
                // 53 random bits: a phase uniform in [0, 2 pi).
                let phase = 2.0 * PI * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                (omega, amplitude, phase)
            })
            .collect();
        Ok(RailProfile { components })
    }

    /// The deviation z(x) \[m\] at `x` \[m\] along the rail.
    pub fn height(&self, x: f64) -> f64 {
        self.components.iter().map(|&(w, a, p)| a * (w * x + p).cos()).sum()
    }

    /// dz/dx at `x` \[-\] (what a moving vehicle's gap rate sees: v dz/dx).
    pub fn slope(&self, x: f64) -> f64 {
        self.components.iter().map(|&(w, a, p)| -a * w * (w * x + p).sin()).sum()
    }

    /// The variance the components carry, sum_k a_k^2 / 2 \[m^2\]: the integral of the spectrum
    /// over the band, to the resolution of the components.
    pub fn variance(&self) -> f64 {
        self.components.iter().map(|&(_, a, _)| 0.5 * a * a).sum()
    }
}

/// Default shortest wavelength of a guideway's irregularity \[m\].
pub const DEFAULT_SHORTEST_WAVELENGTH: f64 = 0.1;
/// Default longest wavelength \[m\].
pub const DEFAULT_LONGEST_WAVELENGTH: f64 = 20.0;
/// Default number of cosines per rail.
pub const DEFAULT_PROFILE_COMPONENTS: usize = 1000;
/// The most heights a rail's table holds (16 bytes each, with the slopes).
pub const MAX_TABLE_NODES: usize = 4_000_000;
/// The most cosines the tables of both rails evaluate when they are built.
const MAX_TABLE_WORK: f64 = 2e9;

/// The irregularity of a guideway's rails as a guideway object writes it (`"irregularity"`;
/// docs/formats.md): vertically either a spectrum, the band of wavelengths, the cosines per rail
/// and the seed (the inner rail drawn with `seed`, the outer with `seed + 1`), or a measured
/// `profile` read from a CSV file; and, if the object asks, a `lateral` spectrum.
#[derive(Debug, Clone, PartialEq, Default, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct IrregularityFormat {
    /// Roughness A \[m rad\] (a spectrum needs it).
    pub roughness: Option<f64>,
    /// Corner frequency Omega_c \[rad/m\] (a spectrum needs it).
    pub cutoff: Option<f64>,
    /// Corner frequency Omega_r \[rad/m\] (a spectrum needs it).
    pub roll_off: Option<f64>,
    /// Shortest wavelength drawn \[m\] (default 0.1 m).
    pub shortest_wavelength: Option<f64>,
    /// Longest wavelength drawn \[m\] (default 20 m).
    pub longest_wavelength: Option<f64>,
    /// Cosines per rail (default 1000).
    pub components: Option<usize>,
    /// Seed of the phases (default 1).
    pub seed: Option<u64>,
    /// A measured profile instead of a spectrum: a CSV file (relative to the scenario file) of
    /// `arc_length` \[m\] and the heights \[m, up\] of both rails (`height`) or of each
    /// (`inner`, `outer`), rows in increasing arc length ([`MeasuredProfile`]).
    pub profile: Option<String>,
    /// The rails' lateral irregularity: each rail's centre line shifted sideways by a profile
    /// drawn from this spectrum (without it the rails are straight sideways).
    pub lateral: Option<LateralIrregularityFormat>,
    /// The rails' joints: segments laid off their ideal lines, with gaps in the iron between
    /// them ([`JointsFormat`]), on top of the rest.
    pub joints: Option<JointsFormat>,
}

/// The spectrum of the rails' lateral irregularity (`irregularity.lateral`): the fields of a
/// vertical spectrum; its seed by default the vertical one's plus 2 (the inner rail drawn with
/// `seed`, the outer with `seed + 1`), so that no rail's lateral profile repeats a vertical one.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LateralIrregularityFormat {
    /// Roughness A \[m rad\].
    pub roughness: f64,
    /// Corner frequency Omega_c \[rad/m\].
    pub cutoff: f64,
    /// Corner frequency Omega_r \[rad/m\].
    pub roll_off: f64,
    /// Shortest wavelength drawn \[m\] (default 0.1 m).
    pub shortest_wavelength: Option<f64>,
    /// Longest wavelength drawn \[m\] (default 20 m).
    pub longest_wavelength: Option<f64>,
    /// Cosines per rail (default 1000).
    pub components: Option<usize>,
    /// Seed of the phases (default the vertical seed + 2).
    pub seed: Option<u64>,
}

/// A spectrum with its band, cosines and seed: what one pair of rails is drawn from.
struct Draw {
    spectrum: IrregularitySpectrum,
    shortest: f64,
    longest: f64,
    components: usize,
    seed: u64,
}

impl Draw {
    /// Both rails drawn and tabulated over `rail_lengths` \[m\]; `at` names the fields.
    fn rails(&self, at: &Field<'_>, rail_lengths: [f64; 2]) -> Result<RailPair, InputError> {
        let (shortest, components) = (self.shortest, self.components);
        let field = |f: &str| match f {
            "wavelengths" => at.child("shortest_wavelength"),
            other => at.child(other),
        };
        let draw = |seed| {
            RailProfile::draw(&self.spectrum, shortest, self.longest, components, seed)
                .map_err(|e| field(e.field).error(e.reason))
        };
        // Drawn first: the draw checks the spectrum and the band (a shortest wavelength of 0
        // would make the table's size below infinite). Drawing is cheap; the table is not.
        let inner = draw(self.seed)?;
        let outer = draw(self.seed.wrapping_add(1))?;
        // A cubic between table nodes a 32nd of the shortest wavelength apart: within 4e-6 of
        // the sum of cosines at that wavelength, closer at the others.
        let spacing = shortest / 32.0;
        if rail_lengths.iter().any(|l| !(l / spacing <= MAX_TABLE_NODES as f64)) {
            return Err(at.child("shortest_wavelength").error(format!(
                "{shortest} m on rails of {:.0} m is a table of more than {MAX_TABLE_NODES} \
                 heights a rail: a longer shortest wavelength",
                rail_lengths[0].max(rail_lengths[1])
            )));
        }
        let nodes: Vec<usize> =
            rail_lengths.iter().map(|l| (l / spacing).ceil() as usize + 2).collect();
        let most = nodes.iter().copied().max().unwrap_or(0);
        if most > MAX_TABLE_NODES {
            return Err(at.child("shortest_wavelength").error(format!(
                "{shortest} m on rails of {:.0} m is a table of {most} heights a rail, more than \
                 {MAX_TABLE_NODES}: a longer shortest wavelength",
                rail_lengths[0].max(rail_lengths[1])
            )));
        }
        let work = nodes.iter().sum::<usize>() as f64 * 2.0 * components as f64;
        if work > MAX_TABLE_WORK {
            return Err(at.child("components").error(format!(
                "{components} cosines at {} table heights is {work:.1e} evaluations to build the \
                 rails, more than {MAX_TABLE_WORK:.0e}: fewer components or a longer shortest \
                 wavelength",
                nodes.iter().sum::<usize>()
            )));
        }
        let tables = [
            RailTable::Drawn(SampledProfile::new(&inner, spacing, nodes[0])),
            RailTable::Drawn(SampledProfile::new(&outer, spacing, nodes[1])),
        ];
        Ok(RailPair { profiles: Some([inner, outer]), tables })
    }
}

impl IrregularityFormat {
    /// Both rails' profiles, tabulated over their lengths `rail_lengths` \[m\] (inner, outer);
    /// `at` is the irregularity object in its file (a relative `profile` is read from beside
    /// that file).
    pub fn check(
        &self,
        at: &Field<'_>,
        rail_lengths: [f64; 2],
    ) -> Result<IrregularRails, InputError> {
        let spectrum_fields = [
            ("roughness", self.roughness),
            ("cutoff", self.cutoff),
            ("roll_off", self.roll_off),
            ("shortest_wavelength", self.shortest_wavelength),
            ("longest_wavelength", self.longest_wavelength),
        ];
        let given = spectrum_fields.iter().find(|(_, v)| v.is_some()).map(|(name, _)| *name);
        let given = given.or(self.components.map(|_| "components"));
        // A seed alone sets the lateral spectrum's default seed (vertical seed + 2) where there
        // is one; without one it can only be meant for a vertical spectrum.
        let given = given.or(self.seed.filter(|_| self.lateral.is_none()).map(|_| "seed"));
        // Joints alone (or with a lateral spectrum) leave the rest of the rails ideal.
        let only_joints = self.joints.is_some() && given.is_none();
        let mut measured_lateral = None;
        let vertical = match (&self.profile, given, &self.lateral) {
            (Some(_), Some(name), _) => {
                return Err(at.child(name).error(
                    "a measured `profile` is the rails as they are: give it or a spectrum, not \
                     both",
                ))
            }
            (Some(file), None, _) => {
                let path = maglev_geometry::relative_to(at.document().file(), file);
                let rails = at.child("profile").named_file(&path, MeasuredProfile::read(&path))?;
                if rails.lateral.is_some() && self.lateral.is_some() {
                    return Err(at.child("lateral").error(format!(
                        "the profile `{file}` gives the rails' sideways shifts already: give \
                             them or a lateral spectrum, not both"
                    )));
                }
                measured_lateral = rails.lateral.map(RailPair::measured);
                rails.vertical.map(RailPair::measured)
            }
            // Only a lateral spectrum or joints: the rails are ideal vertically between the
            // joints.
            (None, None, Some(_)) => None,
            (None, None, None) if only_joints => None,
            (None, _, _) => {
                let needed = |name: &str, value: Option<f64>| {
                    value.ok_or_else(|| {
                        at.child(name).error(format!(
                            "a spectrum needs `{name}` (or give the rails as a measured `profile`)"
                        ))
                    })
                };
                let draw = Draw {
                    spectrum: IrregularitySpectrum {
                        roughness: needed("roughness", self.roughness)?,
                        cutoff: needed("cutoff", self.cutoff)?,
                        roll_off: needed("roll_off", self.roll_off)?,
                    },
                    shortest: self.shortest_wavelength.unwrap_or(DEFAULT_SHORTEST_WAVELENGTH),
                    longest: self.longest_wavelength.unwrap_or(DEFAULT_LONGEST_WAVELENGTH),
                    components: self.components.unwrap_or(DEFAULT_PROFILE_COMPONENTS),
                    seed: self.seed.unwrap_or(1),
                };
                Some(draw.rails(at, rail_lengths)?)
            }
        };
        let lateral = match &self.lateral {
            None => measured_lateral,
            Some(l) => {
                let draw = Draw {
                    spectrum: IrregularitySpectrum {
                        roughness: l.roughness,
                        cutoff: l.cutoff,
                        roll_off: l.roll_off,
                    },
                    shortest: l.shortest_wavelength.unwrap_or(DEFAULT_SHORTEST_WAVELENGTH),
                    longest: l.longest_wavelength.unwrap_or(DEFAULT_LONGEST_WAVELENGTH),
                    components: l.components.unwrap_or(DEFAULT_PROFILE_COMPONENTS),
                    seed: l.seed.unwrap_or(self.seed.unwrap_or(1).wrapping_add(2)),
                };
                Some(draw.rails(&at.child("lateral"), rail_lengths)?)
            }
        };
        let joints =
            self.joints.as_ref().map(|j| j.check(&at.child("joints"), rail_lengths)).transpose()?;
        Ok(IrregularRails { vertical, lateral, joints })
    }
}

/// The most rows a measured profile may have.
pub const MAX_PROFILE_ROWS: usize = MAX_TABLE_NODES;
/// The largest height a measured profile may give \[m\]: anything larger is no irregularity
/// of a rail a magnet holds to within millimetres (a profile written in mm, most likely).
pub const MAX_PROFILE_HEIGHT: f64 = 0.05;

/// A rail's measured profile: heights at arc lengths in increasing order, read between them by
/// the shape-preserving piecewise cubic (Fritsch and Carlson's slopes, as PCHIP: no overshoot
/// at a step, so a step at a rail joint is two rows close together), held at the first and last
/// height beyond the rows.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredProfile {
    arc_lengths: Vec<f64>,
    heights: Vec<f64>,
    slopes: Vec<f64>,
}

impl MeasuredProfile {
    /// A profile through `heights` \[m\] at `arc_lengths` \[m\] (at least two, strictly
    /// increasing, all finite: the caller checks).
    fn new(arc_lengths: Vec<f64>, heights: Vec<f64>) -> MeasuredProfile {
        let n = heights.len();
        let secant =
            |i: usize| (heights[i + 1] - heights[i]) / (arc_lengths[i + 1] - arc_lengths[i]);
        let mut slopes = vec![0.0; n];
        slopes[0] = secant(0);
        slopes[n - 1] = secant(n - 2);
        for i in 1..n - 1 {
            let (d0, d1) = (secant(i - 1), secant(i));
            // Zero at a local extremum or a flat piece; else the weighted harmonic mean of the
            // secants, which keeps the cubic within the neighbouring heights.
            if d0 * d1 > 0.0 {
                let (h0, h1) =
                    (arc_lengths[i] - arc_lengths[i - 1], arc_lengths[i + 1] - arc_lengths[i]);
                let (w0, w1) = (2.0 * h1 + h0, h1 + 2.0 * h0);
                slopes[i] = (w0 + w1) / (w0 / d0 + w1 / d1);
            }
        }
        MeasuredProfile { arc_lengths, heights, slopes }
    }

    /// Reads a profile CSV file (docs/formats.md): the inner and the outer rail's heights,
    /// sideways shifts, or both.
    pub fn read(path: &Path) -> Result<MeasuredRails, InputError> {
        let text = maglev_geometry::read_text(path)?;
        MeasuredProfile::from_csv_str(path, &text)
    }

    /// Parses a profile CSV from text; `file` names it in errors.
    pub fn from_csv_str(file: &Path, text: &str) -> Result<MeasuredRails, InputError> {
        let err = |field: String, reason: String| InputError::new(file, field, reason);
        let text = crate::csv_text::CsvText::new(text, &['#']);
        let mut records = text.records();
        let csv_error = |e: csv::Error| {
            let (line, reason) = crate::csv_text::csv_error(&e);
            err(line, reason)
        };
        const EXPECTED: &str =
            "`arc_length`, then the heights (`height`, or `inner` and `outer`), \
             the sideways shifts (`lateral`, or `inner_lateral` and `outer_lateral`) or both";
        const KNOWN: [&str; 7] =
            ["arc_length", "height", "inner", "outer", "lateral", "inner_lateral", "outer_lateral"];
        let Some(first) = records.next() else {
            return Err(err(String::new(), format!("empty file: expected a header of {EXPECTED}")));
        };
        let (header_line, header) = first.map_err(csv_error)?;
        let names: Vec<&str> = header.iter().collect();
        let find = |name: &str| names.iter().position(|n| *n == name);
        for (k, name) in names.iter().enumerate() {
            if !KNOWN.contains(name) {
                return Err(err(
                    format!("line {header_line}"),
                    format!("unknown column `{name}` in the header (expected {EXPECTED})"),
                ));
            }
            if names[..k].contains(name) {
                return Err(err(
                    format!("line {header_line}"),
                    format!("column `{name}` appears twice"),
                ));
            }
        }
        let bad_header =
            || err(format!("line {header_line}"), format!("the header must be {EXPECTED}"));
        // Each kind of departure is one column for both rails or one a rail (inner, outer).
        let pair =
            |both: &str, inner: &str, outer: &str| -> Result<Option<[usize; 2]>, InputError> {
                match (find(both), find(inner), find(outer)) {
                    (Some(b), None, None) => Ok(Some([b, b])),
                    (None, Some(i), Some(o)) => Ok(Some([i, o])),
                    (None, None, None) => Ok(None),
                    _ => Err(bad_header()),
                }
            };
        let arc_length = find("arc_length").ok_or_else(bad_header)?;
        let vertical = pair("height", "inner", "outer")?;
        let lateral = pair("lateral", "inner_lateral", "outer_lateral")?;
        if vertical.is_none() && lateral.is_none() {
            return Err(bad_header());
        }
        // The columns read, in the order of `values` below: the arc length, then each rail's
        // height and shift where the file gives them.
        let columns: Vec<usize> = std::iter::once(arc_length)
            .chain(vertical.into_iter().flatten())
            .chain(lateral.into_iter().flatten())
            .collect();
        let mut values: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
        for record in records {
            let (line, fields) = record.map_err(csv_error)?;
            if fields.len() != names.len() {
                return Err(err(
                    format!("line {line}"),
                    format!("expected {} values, found {}", names.len(), fields.len()),
                ));
            }
            if values[0].len() == MAX_PROFILE_ROWS {
                return Err(err(
                    format!("line {line}"),
                    format!("more than {MAX_PROFILE_ROWS} rows"),
                ));
            }
            for (column, &c) in values.iter_mut().zip(&columns) {
                let value = crate::csv_text::number(&fields[c], line, names[c])
                    .map_err(|(field, reason)| err(field, reason))?;
                if c != arc_length && value.abs() > MAX_PROFILE_HEIGHT {
                    return Err(err(
                        format!("line {line}, column {}", names[c]),
                        format!(
                            "{value} m is no rail irregularity (at most {MAX_PROFILE_HEIGHT} m \
                             either way; the file is in m, not mm)"
                        ),
                    ));
                }
                column.push(value);
            }
            let arc_lengths = &values[0];
            if let [.., before, now] = arc_lengths[..] {
                if now <= before {
                    return Err(err(
                        format!("line {line}, column arc_length"),
                        format!(
                            "{now} m is not beyond the row before ({before} m): the rows go in \
                             increasing arc length"
                        ),
                    ));
                }
            }
        }
        if values[0].len() < 2 {
            return Err(err(
                String::new(),
                format!("a profile needs at least two rows, found {}", values[0].len()),
            ));
        }
        let mut values = values.into_iter();
        let arc_lengths = values.next().unwrap_or_default();
        let mut rails = |given: bool| {
            given.then(|| {
                [values.next(), values.next()]
                    .map(|z| MeasuredProfile::new(arc_lengths.clone(), z.unwrap_or_default()))
            })
        };
        let vertical = rails(vertical.is_some());
        let lateral = rails(lateral.is_some());
        Ok(MeasuredRails { vertical, lateral })
    }

    /// (z, dz/ds) at arc length `s` \[m\]: the cubic between the rows about `s`, the end's
    /// height (and no slope) beyond the rows.
    #[inline]
    pub fn height_and_slope(&self, s: f64) -> (f64, f64) {
        let (z, slope, _) = self.height_slope_curvature(s);
        (z, slope)
    }

    /// [`MeasuredProfile::height_and_slope`] and the curvature d²z/ds² \[1/m\] of the cubic
    /// there (zero beyond the rows).
    #[inline]
    pub fn height_slope_curvature(&self, s: f64) -> (f64, f64, f64) {
        let last = self.heights.len() - 1;
        if s <= self.arc_lengths[0] {
            return (self.heights[0], 0.0, 0.0);
        }
        if s >= self.arc_lengths[last] {
            return (self.heights[last], 0.0, 0.0);
        }
        let i = self.arc_lengths.partition_point(|&a| a <= s) - 1;
        let h = self.arc_lengths[i + 1] - self.arc_lengths[i];
        let t = (s - self.arc_lengths[i]) / h;
        hermite(t, h, [self.heights[i], self.heights[i + 1]], [self.slopes[i], self.slopes[i + 1]])
    }
}

/// The cubic Hermite interpolant on an interval of length `h` \[m\] with end heights `z` and
/// slopes `m`, at the fraction `t` of it: (z, dz/ds, d²z/ds²).
#[inline]
fn hermite(t: f64, h: f64, z: [f64; 2], m: [f64; 2]) -> (f64, f64, f64) {
    let (m0, m1) = (m[0] * h, m[1] * h);
    let (t2, t3) = (t * t, t * t * t);
    let value = (2.0 * t3 - 3.0 * t2 + 1.0) * z[0]
        + (t3 - 2.0 * t2 + t) * m0
        + (-2.0 * t3 + 3.0 * t2) * z[1]
        + (t3 - t2) * m1;
    let rate = ((6.0 * t2 - 6.0 * t) * z[0]
        + (3.0 * t2 - 4.0 * t + 1.0) * m0
        + (-6.0 * t2 + 6.0 * t) * z[1]
        + (3.0 * t2 - 2.0 * t) * m1)
        / h;
    let curvature = ((12.0 * t - 6.0) * z[0]
        + (6.0 * t - 4.0) * m0
        + (6.0 - 12.0 * t) * z[1]
        + (6.0 * t - 2.0) * m1)
        / (h * h);
    (value, rate, curvature)
}

/// The rails as a profile file measured them: each rail's heights \[m, up\], its centre line's
/// sideways shifts \[m, toward the vehicle's left\], or both (inner rail first).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredRails {
    /// The heights of the inner and the outer rail, if the file gives them.
    pub vertical: Option<[MeasuredProfile; 2]>,
    /// The sideways shifts of the inner and the outer rail, if the file gives them.
    pub lateral: Option<[MeasuredProfile; 2]>,
}

/// How a rail's heights are looked up: the table of a drawn profile, or a measured one.
#[derive(Debug, Clone, PartialEq)]
enum RailTable {
    Drawn(SampledProfile),
    Measured(MeasuredProfile),
}

/// A profile's heights and slopes at evenly spaced arc lengths from 0, evaluated between them
/// by the cubic Hermite interpolant of both (exact at the nodes, slope continuous).
#[derive(Debug, Clone, PartialEq)]
struct SampledProfile {
    spacing: f64,
    heights: Vec<f64>,
    slopes: Vec<f64>,
}

impl SampledProfile {
    fn new(profile: &RailProfile, spacing: f64, nodes: usize) -> SampledProfile {
        let at = |k: usize| k as f64 * spacing;
        SampledProfile {
            spacing,
            heights: (0..nodes).map(|k| profile.height(at(k))).collect(),
            slopes: (0..nodes).map(|k| profile.slope(at(k))).collect(),
        }
    }

    /// (z, dz/ds, d²z/ds²) at arc length `s` \[m\]; beyond the table's ends the height is
    /// held, flat (as a measured profile's beyond its rows).
    #[inline]
    fn height_slope_curvature(&self, s: f64) -> (f64, f64, f64) {
        let last = self.heights.len() - 1;
        if s < 0.0 {
            return (self.heights[0], 0.0, 0.0);
        }
        if s > last as f64 * self.spacing {
            return (self.heights[last], 0.0, 0.0);
        }
        let u = s / self.spacing;
        let i = (u as usize).min(last - 1);
        let t = u - i as f64;
        hermite(
            t,
            self.spacing,
            [self.heights[i], self.heights[i + 1]],
            [self.slopes[i], self.slopes[i + 1]],
        )
    }
}

/// One kind of departure (vertical or lateral) of both rails: the tables it is read from and,
/// for a drawn one, the sums of cosines they were made from.
#[derive(Debug, Clone, PartialEq)]
struct RailPair {
    profiles: Option<[RailProfile; 2]>,
    tables: [RailTable; 2],
}

impl RailPair {
    fn measured([inner, outer]: [MeasuredProfile; 2]) -> RailPair {
        RailPair {
            profiles: None,
            tables: [RailTable::Measured(inner), RailTable::Measured(outer)],
        }
    }

    #[inline]
    fn value_and_slope(&self, rail: Rail, s: f64) -> (f64, f64) {
        let (value, slope, _) = self.value_slope_curvature(rail, s);
        (value, slope)
    }

    #[inline]
    fn value_slope_curvature(&self, rail: Rail, s: f64) -> (f64, f64, f64) {
        match &self.tables[rail.index()] {
            RailTable::Drawn(table) => table.height_slope_curvature(s),
            RailTable::Measured(profile) => profile.height_slope_curvature(s),
        }
    }
}

/// Both rails' irregularity along their own arc lengths: the height z \[m, up\] by which a
/// rail's underside lies above its ideal line, the same surface for the magnet and its gap
/// sensor, and the shift y \[m\] of its centre line sideways, toward the vehicle's left (+n).
#[derive(Debug, Clone, PartialEq)]
pub struct IrregularRails {
    vertical: Option<RailPair>,
    lateral: Option<RailPair>,
    joints: Option<RailJoints>,
}

impl IrregularRails {
    /// The height z \[m, up\] and slope dz/ds \[-\] of `rail` at its arc length `s` \[m\]
    /// (zero where the rails are ideal vertically).
    #[inline]
    pub fn height_and_slope(&self, rail: Rail, s: f64) -> (f64, f64) {
        let (z, slope) = self.vertical.as_ref().map_or((0.0, 0.0), |v| v.value_and_slope(rail, s));
        match &self.joints {
            None => (z, slope),
            Some(joints) => {
                let (step, step_slope) = joints.height_and_slope(rail, s);
                (z + step, slope + step_slope)
            }
        }
    }

    /// The sideways shift y \[m, toward the vehicle's left\] of `rail`'s centre line and its
    /// slope dy/ds \[-\] at its arc length `s` \[m\] (zero without a lateral irregularity).
    #[inline]
    pub fn shift_and_slope(&self, rail: Rail, s: f64) -> (f64, f64) {
        let (y, slope) = self.lateral.as_ref().map_or((0.0, 0.0), |l| l.value_and_slope(rail, s));
        match &self.joints {
            None => (y, slope),
            Some(joints) => {
                let (step, step_slope) = joints.shift_and_slope(rail, s);
                (y + step, slope + step_slope)
            }
        }
    }

    /// The fraction f \[-\] of a magnet's pole faces over a joint's gap when it is centred at
    /// arc length `s` \[m\] (the same on both rails), and df/ds \[1/m\]
    /// ([`RailJoints::gap_fraction`]); (0, 0) without gaps.
    #[inline]
    pub fn gap_fraction(&self, s: f64) -> (f64, f64) {
        self.joints.as_ref().map_or((0.0, 0.0), |j| j.gap_fraction(s))
    }

    /// The height z \[m, up\] of `rail` at arc length `s` \[m\], its slope \[-\] and curvature
    /// \[1/m\], of the profile alone (a joint's step left out): what the plant's exact Jacobian
    /// differentiates a moving head's gap with, on rails without joints.
    pub fn profile_height(&self, rail: Rail, s: f64) -> (f64, f64, f64) {
        self.vertical.as_ref().map_or((0.0, 0.0, 0.0), |v| v.value_slope_curvature(rail, s))
    }

    /// The sideways shift y \[m, toward the vehicle's left\] of `rail`'s centre line, its slope
    /// and curvature, of the profile alone ([`IrregularRails::profile_height`]).
    pub fn profile_shift(&self, rail: Rail, s: f64) -> (f64, f64, f64) {
        self.lateral.as_ref().map_or((0.0, 0.0, 0.0), |l| l.value_slope_curvature(rail, s))
    }

    /// The rails' joints, if they have any.
    pub fn joints(&self) -> Option<&RailJoints> {
        self.joints.as_ref()
    }

    /// The sum of cosines `rail`'s heights are tabulated from (its exact heights), if they were
    /// drawn from a spectrum (`None` for a measured profile or ideal heights).
    pub fn profile(&self, rail: Rail) -> Option<&RailProfile> {
        self.vertical.as_ref()?.profiles.as_ref().map(|p| &p[rail.index()])
    }

    /// The sum of cosines `rail`'s sideways shift is tabulated from, if it has one.
    pub fn lateral_profile(&self, rail: Rail) -> Option<&RailProfile> {
        self.lateral.as_ref()?.profiles.as_ref().map(|p| &p[rail.index()])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LOW_DISTURBANCE: IrregularitySpectrum =
        IrregularitySpectrum { roughness: 4.032e-7, cutoff: 0.8246, roll_off: 0.0206 };

    #[test]
    fn the_same_seed_gives_the_same_rail_and_another_seed_another() {
        let a = RailProfile::draw(&LOW_DISTURBANCE, 1.0, 100.0, 500, 7).unwrap();
        let b = RailProfile::draw(&LOW_DISTURBANCE, 1.0, 100.0, 500, 7).unwrap();
        let c = RailProfile::draw(&LOW_DISTURBANCE, 1.0, 100.0, 500, 8).unwrap();
        assert_eq!(a, b);
        let differs = (0..100).any(|k| a.height(k as f64 * 0.37) != c.height(k as f64 * 0.37));
        assert!(differs);
    }

    #[test]
    fn the_slope_is_the_heights_derivative_and_the_variance_the_spectrums_integral() {
        let profile = RailProfile::draw(&LOW_DISTURBANCE, 0.5, 200.0, 4000, 3).unwrap();
        let h = 1e-5;
        for x in [0.0, 3.3, 17.9, 120.4] {
            let difference = (profile.height(x + h) - profile.height(x - h)) / (2.0 * h);
            let slope = profile.slope(x);
            assert!(
                (difference - slope).abs() < 1e-6 * slope.abs().max(1e-6),
                "at {x} m: {difference:e} against {slope:e}"
            );
        }
        // The integral of S over the band by a fine midpoint rule.
        let (lo, hi) = (2.0 * PI / 200.0, 2.0 * PI / 0.5);
        let n = 400_000;
        let d = (hi - lo) / n as f64;
        let integral: f64 =
            (0..n).map(|k| LOW_DISTURBANCE.density(lo + (k as f64 + 0.5) * d) * d).sum();
        assert!(
            (profile.variance() - integral).abs() < 1e-3 * integral,
            "{} against {integral}",
            profile.variance()
        );
    }

    /// Welch's estimate (Hann window, segments of 512 samples overlapping by half) of the
    /// one-sided PSD \[m^2 / (rad/m)\] of `z` sampled every `dx` \[m\], at the spatial
    /// frequencies 2 pi k / (512 dx), k = 0 to 256; and the number of segments averaged.
    fn welch(z: &[f64], dx: f64) -> (Vec<(f64, f64)>, usize) {
        const N: usize = 512;
        let window: Vec<f64> =
            (0..N).map(|i| 0.5 * (1.0 - (2.0 * PI * i as f64 / N as f64).cos())).collect();
        let power: f64 = window.iter().map(|w| w * w).sum();
        let mut sums = vec![0.0; N / 2 + 1];
        let mut segments = 0;
        let mut start = 0;
        while start + N <= z.len() {
            let segment = &z[start..start + N];
            for (k, sum) in sums.iter_mut().enumerate() {
                let (mut re, mut im) = (0.0, 0.0);
                for (i, (&zi, &wi)) in segment.iter().zip(&window).enumerate() {
                    let angle = -2.0 * PI * (k * i % N) as f64 / N as f64;
                    re += wi * zi * angle.cos();
                    im += wi * zi * angle.sin();
                }
                *sum += re * re + im * im;
            }
            segments += 1;
            start += N / 2;
        }
        // One-sided in cycles per metre: 2 dx |Z_k|^2 / sum w^2; per rad/m: over 2 pi.
        let estimate = sums
            .iter()
            .enumerate()
            .map(|(k, sum)| {
                let omega = 2.0 * PI * k as f64 / (N as f64 * dx);
                (omega, 2.0 * dx * sum / (power * segments as f64) / (2.0 * PI))
            })
            .collect();
        (estimate, segments)
    }

    /// The drawn profile's sample spectrum is its PSD: Welch's estimate over 2 km of rail,
    /// where the spectrum is smooth on the scale of the window's main lobe (2 to 10 rad/m, so
    /// that the window's smoothing biases it by well under 1 %), bin by bin within 20 % and on
    /// average over the bins within 3 %; for two seeds. (77 segments of a random process would
    /// scatter by 12 % a bin; cosines of fixed amplitude and random phase scatter less, by the
    /// interference of the 40 a bin holds: 0.90 to 1.10 measured, means 1.013 and 1.006. A
    /// profile of amplitudes sqrt(S dOmega), half the power, fails.)
    #[test]
    fn the_drawn_profiles_sample_spectrum_is_its_density() {
        let dx = 0.1;
        for seed in [1, 2] {
            // Components 0.0031 rad/m apart: the profile repeats only after 2 km.
            let profile = RailProfile::draw(&LOW_DISTURBANCE, 0.5, 200.0, 4000, seed).unwrap();
            let z: Vec<f64> = (0..20_000).map(|j| profile.height(j as f64 * dx)).collect();
            let (estimate, segments) = welch(&z, dx);
            assert_eq!(segments, 77);
            let ratios: Vec<f64> = estimate
                .iter()
                .filter(|(omega, _)| (2.0..=10.0).contains(omega))
                .map(|&(omega, s)| s / LOW_DISTURBANCE.density(omega))
                .collect();
            assert!(ratios.len() > 60, "{} bins", ratios.len());
            for (k, r) in ratios.iter().enumerate() {
                assert!((0.8..1.2).contains(r), "seed {seed}, bin {k}: estimate over density {r}");
            }
            let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
            assert!((mean - 1.0).abs() < 0.03, "seed {seed}: mean ratio {mean}");
        }
    }

    /// The rails' tables give the sum of cosines' heights and slopes between their nodes, and
    /// the outer rail is another draw than the inner.
    #[test]
    fn the_tabulated_rails_are_the_profiles() {
        let format = IrregularityFormat {
            roughness: Some(LOW_DISTURBANCE.roughness),
            cutoff: Some(LOW_DISTURBANCE.cutoff),
            roll_off: Some(LOW_DISTURBANCE.roll_off),
            shortest_wavelength: Some(0.2),
            longest_wavelength: Some(30.0),
            components: Some(300),
            seed: Some(5),
            profile: None,
            lateral: None,
            joints: None,
        };
        let doc = maglev_geometry::Document::parse(std::path::Path::new("g.json"), "{}").unwrap();
        let rails = format.check(&doc.top().child("irregularity"), [12.0, 14.0]).unwrap();
        for rail in [Rail::Inner, Rail::Outer] {
            let p = rails.profile(rail).unwrap();
            let scale = p.variance().sqrt();
            for k in 0..960 {
                let s = k as f64 * 0.012_345;
                let (z, dz) = rails.height_and_slope(rail, s);
                assert!((z - p.height(s)).abs() < 1e-5 * scale, "{rail:?} at {s}: {z}");
                let slope_scale = scale * 2.0 * PI / 0.2;
                assert!((dz - p.slope(s)).abs() < 1e-4 * slope_scale, "{rail:?} at {s}: {dz}");
                // The cubic's curvature against the cosines' (their slope's differences), to
                // the accuracy of a cubic a 32nd of the shortest wavelength long.
                let (_, _, curvature) = rails.profile_height(rail, s);
                let h = 1e-6;
                let exact = (p.slope(s + h) - p.slope(s - h)) / (2.0 * h);
                let curvature_scale = slope_scale * 2.0 * PI / 0.2;
                assert!(
                    (curvature - exact).abs() < 2e-2 * curvature_scale,
                    "{rail:?} at {s}: {curvature} {exact}"
                );
            }
            // Beyond the table's ends the rail is held, flat.
            for s in [-1.0, 1e4] {
                let (z, slope, curvature) = rails.profile_height(rail, s);
                assert!(z.is_finite() && slope == 0.0 && curvature == 0.0, "{s}: {slope}");
            }
            assert!(rails.profile_height(rail, f64::NAN).0.is_nan());
        }
        assert_ne!(rails.profile(Rail::Inner), rails.profile(Rail::Outer));
        let bad = IrregularityFormat { shortest_wavelength: Some(50.0), ..format.clone() };
        let e = bad.check(&doc.top().child("irregularity"), [12.0, 14.0]).unwrap_err();
        assert!(e.to_string().contains("irregularity.shortest_wavelength"), "{e}");
        let bad = IrregularityFormat { roll_off: Some(-1.0), ..format };
        let e = bad.check(&doc.top().child("irregularity"), [12.0, 14.0]).unwrap_err();
        assert!(e.to_string().contains("irregularity.roll_off"), "{e}");
    }

    /// A measured profile passes through its rows, is exact on a straight line, and takes a
    /// step (two rows close together) without overshooting it on either side.
    #[test]
    fn a_measured_profile_goes_through_its_rows_and_does_not_overshoot_a_step() {
        let file = Path::new("rails.csv");
        let text = "arc_length,height\n0,0\n1,0.001\n2,0.002\n2.0001,0.003\n3,0.003\n4,0.003\n";
        let rails = MeasuredProfile::from_csv_str(file, text).unwrap();
        assert!(rails.lateral.is_none());
        let [inner, outer] = rails.vertical.unwrap();
        assert_eq!(inner, outer);
        for (s, z) in [(0.0, 0.0), (1.0, 0.001), (2.0, 0.002), (2.0001, 0.003), (4.0, 0.003)] {
            assert_eq!(inner.height_and_slope(s).0, z, "at {s} m");
        }
        // The rise of 1 mm per m is a line: between rows whose neighbours are on it too, the
        // cubic keeps it (the next piece bends toward the step's slope, as PCHIP does).
        for k in 1..=100 {
            let s = 0.01 * k as f64;
            let (z, slope) = inner.height_and_slope(s);
            assert!((z - 0.001 * s).abs() < 1e-15 && (slope - 0.001).abs() < 1e-12, "at {s}: {z}");
        }
        for k in 0..=1000 {
            let s = 2.0 + 1.0001e-7 * k as f64;
            let z = inner.height_and_slope(s).0;
            assert!((0.002..=0.003).contains(&z), "at {s}: {z}");
        }
        for k in 0..=100 {
            let s = 2.0001 + 0.02 * k as f64;
            assert!(inner.height_and_slope(s).0 <= 0.003 + 1e-18, "after the step, at {s}");
        }
    }

    #[test]
    fn numbers_that_are_not_physical_are_refused_with_their_field() {
        let bad = IrregularitySpectrum { roughness: -1.0, ..LOW_DISTURBANCE };
        assert_eq!(RailProfile::draw(&bad, 1.0, 10.0, 10, 1).unwrap_err().field, "roughness");
        let bad = IrregularitySpectrum { cutoff: 0.0, ..LOW_DISTURBANCE };
        assert_eq!(RailProfile::draw(&bad, 1.0, 10.0, 10, 1).unwrap_err().field, "cutoff");
        assert_eq!(
            RailProfile::draw(&LOW_DISTURBANCE, 10.0, 1.0, 10, 1).unwrap_err().field,
            "wavelengths"
        );
        assert_eq!(
            RailProfile::draw(&LOW_DISTURBANCE, 1.0, 10.0, 0, 1).unwrap_err().field,
            "components"
        );
    }
}
