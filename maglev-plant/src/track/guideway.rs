//! The guideway: a straight entry, a right-hand circular bend and a straight exit (paper
//! section III.A, Fig. 2; the curve of the second simulation, section IV, Fig. 16), and the
//! air gap and lateral offset of a point relative to a rail (docs/formats.md, "Air gap, lateral
//! offset and forces of a head").
//!
//! # Geometry
//! The inertial frame I has its origin at the centre point of the bend, z up. Every line of the
//! guideway (the two rails' centre lines and the guideway's centre line) is one member of a
//! family of concentric lines, fixed by its bend radius R:
//! - entry straight: from (-L_entry, R) to (0, R), heading +x;
//! - bend: clockwise seen from above about the origin, from the +y axis through the bend angle
//!   Theta; the point at bend angle phi in \[0, Theta\] is R (sin phi, cos phi), its tangent
//!   (cos phi, -sin phi);
//! - exit straight: from E = R (sin Theta, cos Theta) along (cos Theta, -sin Theta), length
//!   L_exit.
//!
//! All lines share the entry and exit lengths, and the joints of all lines lie on the same two
//! radial lines (the +y axis and the radial line at angle Theta). A line's arc length s is
//! measured from the start of its own entry straight, so the total length of a line of radius R
//! is L_entry + R Theta + L_exit; the outer rail is longer than the inner one.
//!
//! The inner rail has R = R_inner (default 2.0 m), the outer rail R = R_outer (3.0 m), the
//! guideway centre line R_centre = (R_inner + R_outer) / 2 (2.5 m). The direction of travel is
//! increasing s. The vehicle's left (body axis 2) is then the outside of the bend: its left
//! heads run on the outer rail, its right heads on the inner rail.
//!
//! # Signs
//! - Normal n of a line: the horizontal unit vector to the left of the tangent t,
//!   n = (-t_y, t_x, 0) = e_z x t. On the entry straight n = +y; in the bend n is radial outward,
//!   n = (sin phi, cos phi, 0).
//! - Lateral offset eps = (p - c(s)) . n, with c(s) the nearest point of the line: positive
//!   toward the vehicle's left. In the bend eps = r - R with r the horizontal distance of p from
//!   the origin; a point at radius 3.1 m has eps = +0.1 m relative to the outer rail.
//! - Air gap delta = z_rail - p_z (the rails' undersides are horizontal at height z_rail; a
//!   falling vehicle has a growing gap).
//!
//! # Rail height
//! The default rail-underside height is [`DEFAULT_RAIL_HEIGHT`] = -0.0775 m: the default
//! vehicle's support-magnet working points sit at body z = -0.08 m, so with O at z = 0 and a
//! level attitude their gap is -0.0775 - (-0.08) = 2.5 mm, the set point. Y = 0 (shifted along
//! the track) is then the levitating operating point, and a vehicle resting on the lower stops
//! (4.0 mm) has O at z = -1.5 mm.
//!
//! # Nearest point
//! [`TrackLine::locate`] projects a point's horizontal position on each of the three pieces (the
//! entry straight extended backwards without end, the bend where the point lies within its
//! angular sector, the exit straight extended forwards without end) and keeps the nearest. For
//! bend angles up to 180 degrees these regions cover the plane, the foot point is the exact
//! nearest point for any point closer to the line than its bend radius, and s and eps are
//! continuous across both joints. Points beyond the ends get s < 0 or s > length (the straights
//! are extrapolated); [`LineLocation::on_guideway`] tells.

use std::f64::consts::PI;
use std::fmt;
use std::path::Path;

use maglev_geometry::{Document, Field, InputError, Num};
use nalgebra::{Matrix3, Vector3};

/// Default length of the entry straight \[m\].
pub const DEFAULT_ENTRY_LENGTH: f64 = 2.0;
/// Default length of the exit straight \[m\].
pub const DEFAULT_EXIT_LENGTH: f64 = 2.0;
/// Default bend angle \[rad\] (90 degrees, paper Fig. 16).
pub const DEFAULT_BEND_ANGLE: f64 = PI / 2.0;
/// Default radius of the inner rail's centre line in the bend \[m\] (paper section IV: inner
/// radius 2 m).
pub const DEFAULT_INNER_RADIUS: f64 = 2.0;
/// Default radius of the outer rail's centre line in the bend \[m\] (paper section IV: width 1 m).
pub const DEFAULT_OUTER_RADIUS: f64 = 3.0;
/// Default height of the rails' undersides in I \[m\]: the default support-magnet working point
/// (body z = -0.08 m) has the 2.5 mm set-point gap when O is at z = 0 and the vehicle is level.
pub const DEFAULT_RAIL_HEIGHT: f64 = -0.08 + 0.0025;

/// One of the two rails.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rail {
    /// The inner rail (bend radius R_inner), under the vehicle's right heads.
    Inner,
    /// The outer rail (bend radius R_outer), under the vehicle's left heads.
    Outer,
}

impl Rail {
    /// Both rails, inner first.
    pub const BOTH: [Rail; 2] = [Rail::Inner, Rail::Outer];

    /// Its place in [`Rail::BOTH`]: 0 for the inner rail, 1 for the outer (how per-rail tables
    /// are indexed).
    pub fn index(self) -> usize {
        match self {
            Rail::Inner => 0,
            Rail::Outer => 1,
        }
    }

    /// The rail under a head at body position `p_body`: left heads (body y > 0) run on the outer
    /// rail, right heads (body y < 0) on the inner rail. `None` for body y = 0.
    pub fn for_body_point(p_body: &Vector3<f64>) -> Option<Rail> {
        if p_body.y > 0.0 {
            Some(Rail::Outer)
        } else if p_body.y < 0.0 {
            Some(Rail::Inner)
        } else {
            None
        }
    }

    /// `inner` or `outer`.
    pub fn name(self) -> &'static str {
        match self {
            Rail::Inner => "inner",
            Rail::Outer => "outer",
        }
    }
}

impl fmt::Display for Rail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A line of the guideway: one of the rails' centre lines or the guideway's centre line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Line {
    /// The guideway's centre line (radius (R_inner + R_outer) / 2 in the bend).
    Centre,
    /// A rail's centre line.
    Rail(Rail),
}

impl From<Rail> for Line {
    fn from(rail: Rail) -> Line {
        Line::Rail(rail)
    }
}

/// The piece of the guideway a location lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Segment {
    /// The entry straight (also its backward extension, s < 0).
    Entry,
    /// The circular bend.
    Bend,
    /// The exit straight (also its forward extension, s > length).
    Exit,
}

/// Adjustable parameters of the guideway (all lengths in m, the angle in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidewayParams {
    /// Length of the entry straight L_entry \[m\], >= 0.
    pub entry_length: f64,
    /// Length of the exit straight L_exit \[m\], >= 0.
    pub exit_length: f64,
    /// Bend angle Theta \[rad\], in \[0, pi\]; 0 gives a straight guideway.
    pub bend_angle: f64,
    /// Radius of the inner rail's centre line in the bend R_inner \[m\], > 0.
    pub inner_radius: f64,
    /// Radius of the outer rail's centre line in the bend R_outer \[m\], > R_inner.
    pub outer_radius: f64,
    /// Height of the rails' undersides z_rail in I \[m\].
    pub rail_height: f64,
}

impl Default for GuidewayParams {
    fn default() -> Self {
        GuidewayParams {
            entry_length: DEFAULT_ENTRY_LENGTH,
            exit_length: DEFAULT_EXIT_LENGTH,
            bend_angle: DEFAULT_BEND_ANGLE,
            inner_radius: DEFAULT_INNER_RADIUS,
            outer_radius: DEFAULT_OUTER_RADIUS,
            rail_height: DEFAULT_RAIL_HEIGHT,
        }
    }
}

/// Invalid guideway parameters: which parameter (the JSON field name) and why.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidGuideway {
    /// The offending parameter, named as in the JSON file.
    pub field: &'static str,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for InvalidGuideway {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "guideway `{}`: {}", self.field, self.reason)
    }
}

impl std::error::Error for InvalidGuideway {}

impl GuidewayParams {
    /// Checks the parameters (finite; lengths >= 0; 0 <= Theta <= pi; 0 < R_inner < R_outer).
    pub fn validate(&self) -> Result<(), InvalidGuideway> {
        let fail = |field, reason: String| Err(InvalidGuideway { field, reason });
        let all = [
            ("entry_length", self.entry_length),
            ("exit_length", self.exit_length),
            ("bend_angle", self.bend_angle),
            ("inner_radius", self.inner_radius),
            ("outer_radius", self.outer_radius),
            ("rail_height", self.rail_height),
        ];
        for (field, v) in all {
            if !v.is_finite() {
                return fail(field, format!("must be a finite number, found {}", Num(v)));
            }
        }
        if self.entry_length < 0.0 {
            return fail(
                "entry_length",
                format!("must not be negative, found {}", Num(self.entry_length)),
            );
        }
        if self.exit_length < 0.0 {
            return fail(
                "exit_length",
                format!("must not be negative, found {}", Num(self.exit_length)),
            );
        }
        if !(0.0..=PI).contains(&self.bend_angle) {
            return fail(
                "bend_angle",
                format!(
                    "must lie in [0, pi] rad ([0, 180] degrees), found {} rad",
                    Num(self.bend_angle)
                ),
            );
        }
        // Each length is finite, but the rails' sum need not be.
        if !(self.entry_length + self.outer_radius * self.bend_angle + self.exit_length).is_finite()
        {
            let field = if (self.outer_radius * self.bend_angle).is_finite() {
                "exit_length"
            } else {
                "outer_radius"
            };
            return fail(
                field,
                "the outer rail would be longer than the range of 64-bit floats".into(),
            );
        }
        if self.inner_radius <= 0.0 {
            return fail(
                "inner_radius",
                format!("must be positive, found {}", Num(self.inner_radius)),
            );
        }
        if self.outer_radius <= self.inner_radius {
            return fail(
                "outer_radius",
                format!(
                    "must be larger than inner_radius ({}), found {}",
                    Num(self.inner_radius),
                    Num(self.outer_radius)
                ),
            );
        }
        Ok(())
    }
}

/// A point of a line at a given arc length, with the line's frame there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinePoint {
    /// Arc length s along the line from the start of its entry straight \[m\].
    pub arc_length: f64,
    /// Position in I \[m\]; z = z_rail.
    pub position: Vector3<f64>,
    /// Unit tangent (direction of travel), horizontal.
    pub tangent: Vector3<f64>,
    /// Unit normal, horizontal, to the left of the tangent (n = e_z x t).
    pub normal: Vector3<f64>,
    /// Piece of the guideway.
    pub segment: Segment,
}

/// The nearest location on a line to a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineLocation {
    /// The nearest line point (its arc length s, position, tangent and normal).
    pub foot: LinePoint,
    /// Signed lateral offset eps = (p - foot) . n \[m\], positive toward the vehicle's left.
    pub lateral_offset: f64,
    /// Horizontal distance from the point to the foot point \[m\] (equals |eps| except for points
    /// whose nearest line point is a joint approached from outside its pieces' regions).
    pub distance: f64,
    /// Length of the line \[m\] (for [`LineLocation::on_guideway`]).
    pub line_length: f64,
}

impl LineLocation {
    /// The derivative of the foot's normal n by the located point `p` (a 3 x 3 matrix,
    /// horizontal): zero on the straights; in the bend, whose centre is the origin, n is the
    /// horizontal unit vector from the centre to p and turns with it, dn/dp = t tᵀ / rho (t
    /// the tangent, rho the horizontal distance of p from the centre). With it, the lateral
    /// offset eps has the gradient n and its rate n . v the gradient (dn/dp)ᵀ v.
    pub fn normal_derivative(&self, p: &Vector3<f64>) -> Matrix3<f64> {
        match self.foot.segment {
            Segment::Entry | Segment::Exit => Matrix3::zeros(),
            Segment::Bend => {
                let rho = (p.x * p.x + p.y * p.y).sqrt();
                self.foot.tangent * self.foot.tangent.transpose() / rho
            }
        }
    }

    /// Arc length s of the foot point \[m\].
    pub fn arc_length(&self) -> f64 {
        self.foot.arc_length
    }

    /// True if the foot point lies on the guideway (0 <= s <= length), false on the
    /// extrapolated straights beyond its ends.
    pub fn on_guideway(&self) -> bool {
        (0.0..=self.line_length).contains(&self.foot.arc_length)
    }
}

/// A point's position relative to a rail: where it is along the rail, its lateral offset and
/// its air gap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RailLocation {
    /// The rail.
    pub rail: Rail,
    /// Nearest location on the rail's centre line.
    pub location: LineLocation,
    /// Air gap delta = z_rail - p_z \[m\].
    pub air_gap: f64,
}

impl RailLocation {
    /// Arc length s along the rail \[m\].
    pub fn arc_length(&self) -> f64 {
        self.location.foot.arc_length
    }

    /// Signed lateral offset eps \[m\], positive toward the vehicle's left.
    pub fn lateral_offset(&self) -> f64 {
        self.location.lateral_offset
    }
}

/// The most points [`TrackLine::sample`] puts on one piece of a line.
const MAX_SAMPLES_PER_PIECE: f64 = 1e6;

/// One line of the concentric family (see the module documentation): entry straight at
/// y = radius, clockwise bend of that radius about the origin, exit straight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackLine {
    /// Bend radius R \[m\].
    pub radius: f64,
    /// Entry length \[m\].
    pub entry_length: f64,
    /// Bend angle \[rad\].
    pub bend_angle: f64,
    /// Exit length \[m\].
    pub exit_length: f64,
    /// Height z of the line's points \[m\].
    pub height: f64,
    /// (sin, cos) of the bend angle, kept because `locate` runs for every head at every
    /// integration stage.
    bend_sin_cos: (f64, f64),
}

impl TrackLine {
    /// Arc length of the bend, R Theta \[m\].
    pub fn bend_length(&self) -> f64 {
        self.radius * self.bend_angle
    }

    /// Arc length at the entry-bend joint, L_entry \[m\].
    pub fn bend_start(&self) -> f64 {
        self.entry_length
    }

    /// Arc length at the bend-exit joint, L_entry + R Theta \[m\].
    pub fn bend_end(&self) -> f64 {
        self.entry_length + self.bend_length()
    }

    /// Total length L_entry + R Theta + L_exit \[m\].
    pub fn length(&self) -> f64 {
        self.bend_end() + self.exit_length
    }

    /// Start of the exit straight E = R (sin Theta, cos Theta) and its tangent.
    fn exit_frame(&self) -> ([f64; 2], [f64; 2]) {
        let (sn, cs) = self.bend_sin_cos;
        ([self.radius * sn, self.radius * cs], [cs, -sn])
    }

    fn make_point(&self, s: f64, pos: [f64; 2], t: [f64; 2], segment: Segment) -> LinePoint {
        LinePoint {
            arc_length: s,
            position: Vector3::new(pos[0], pos[1], self.height),
            tangent: Vector3::new(t[0], t[1], 0.0),
            normal: Vector3::new(-t[1], t[0], 0.0),
            segment,
        }
    }

    /// The line's point, tangent and normal at arc length s \[m\]. Outside \[0, length\] the
    /// straights are extended.
    pub fn point(&self, s: f64) -> LinePoint {
        if s <= self.bend_start() {
            let x = s - self.entry_length;
            self.make_point(s, [x, self.radius], [1.0, 0.0], Segment::Entry)
        } else if s <= self.bend_end() {
            let phi = (s - self.entry_length) / self.radius;
            let (sn, cs) = phi.sin_cos();
            self.make_point(s, [self.radius * sn, self.radius * cs], [cs, -sn], Segment::Bend)
        } else {
            let v = s - self.bend_end();
            let (e, t) = self.exit_frame();
            self.make_point(s, [e[0] + v * t[0], e[1] + v * t[1]], t, Segment::Exit)
        }
    }

    /// Heading of the tangent at arc length s: the angle from +x to the tangent,
    /// counter-clockwise positive \[rad\]. 0 on the entry, -phi in the bend, -Theta on the exit
    /// (the yaw gamma of a vehicle aligned with the line; not wrapped).
    pub fn heading(&self, s: f64) -> f64 {
        if s <= self.bend_start() {
            0.0
        } else if s <= self.bend_end() {
            -(s - self.entry_length) / self.radius
        } else {
            -self.bend_angle
        }
    }

    /// The nearest location on the line to the point p (only its horizontal position is used).
    #[inline]
    pub fn locate(&self, p: &Vector3<f64>) -> LineLocation {
        let (px, py) = (p.x, p.y);
        let r = self.radius;
        // Entry straight, extended backwards: foot (u, R), u <= 0.
        let u = px.min(0.0);
        let entry = (
            ((px - u).powi(2) + (py - r).powi(2)).sqrt(),
            self.make_point(self.entry_length + u, [u, r], [1.0, 0.0], Segment::Entry),
        );
        let mut best = entry;
        // Bend, if p lies in its angular sector (angle measured clockwise from +y); with a
        // bend angle of at most pi the sector has px >= 0, which spares the atan2 elsewhere.
        let phi = if px >= 0.0 { px.atan2(py) } else { -1.0 };
        if self.bend_angle > 0.0 && (0.0..=self.bend_angle).contains(&phi) {
            let rho = (px * px + py * py).sqrt();
            let (sn, cs) = phi.sin_cos();
            let d = (rho - r).abs();
            if d < best.0 {
                let s = self.entry_length + r * phi;
                best = (d, self.make_point(s, [r * sn, r * cs], [cs, -sn], Segment::Bend));
            }
        }
        // Exit straight, extended forwards: foot E + v t, v >= 0.
        let (e, t) = self.exit_frame();
        // With a bend angle of at most pi/2 the exit straight has x >= 0 (E_x, t_x >= 0, so
        // also after rounding), hence lies at least -px away from a point with px < 0: if the
        // entry foot is clearly nearer, the exit cannot win and is not computed.
        let exit_beyond = px < 0.0 && e[0] >= 0.0 && t[0] >= 0.0 && best.0 * (1.0 + 1e-9) < -px;
        if !exit_beyond {
            let v = ((px - e[0]) * t[0] + (py - e[1]) * t[1]).max(0.0);
            let foot = [e[0] + v * t[0], e[1] + v * t[1]];
            let d = ((px - foot[0]).powi(2) + (py - foot[1]).powi(2)).sqrt();
            if d < best.0 {
                best = (d, self.make_point(self.bend_end() + v, foot, t, Segment::Exit));
            }
        }
        let (distance, foot) = best;
        let lateral_offset =
            (px - foot.position.x) * foot.normal.x + (py - foot.position.y) * foot.normal.y;
        LineLocation { foot, lateral_offset, distance, line_length: self.length() }
    }

    /// Samples the line as a polyline from s = 0 to its length, with points at most `step`
    /// apart in arc length (but at most a million points per piece: entry, bend, exit) and a
    /// point exactly at each end and at both joints.
    /// Each entry is (s, position).
    pub fn sample(&self, step: f64) -> Vec<(f64, Vector3<f64>)> {
        let step = if step > 0.0 && step.is_finite() { step } else { 0.01 };
        let knots = [0.0, self.bend_start(), self.bend_end(), self.length()];
        let mut out = vec![(0.0, self.point(0.0).position)];
        for w in knots.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            // A piece longer than a million steps gets its points farther apart.
            let n = ((b - a) / step).ceil().clamp(1.0, MAX_SAMPLES_PER_PIECE) as usize;
            for i in 1..=n {
                let s = if i == n { b } else { a + (b - a) * i as f64 / n as f64 };
                out.push((s, self.point(s).position));
            }
        }
        out
    }
}

/// The guideway: the two rails and the centre line (see the module documentation).
/// `Guideway::default()` has the default parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guideway {
    params: GuidewayParams,
    bend_sin_cos: (f64, f64),
}

impl Default for Guideway {
    fn default() -> Self {
        Guideway::new(GuidewayParams::default()).expect("the default parameters are valid")
    }
}

/// A guideway object as files write it (every field optional; defaults in
/// [`GuidewayParams::default`]): lengths \[m\], the bend angle in radians (`bend_angle`) or in
/// degrees (`bend_angle_deg`), not both.
#[derive(Debug, Clone, Default, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GuidewayFormat {
    /// Length of the entry straight \[m\] (default 2 m).
    pub entry_length: Option<f64>,
    /// Length of the exit straight \[m\] (default 2 m).
    pub exit_length: Option<f64>,
    /// Bend angle \[rad\], in \[0, pi\] (default pi/2).
    pub bend_angle: Option<f64>,
    /// Bend angle \[degrees\], instead of `bend_angle`.
    pub bend_angle_deg: Option<f64>,
    /// Radius of the inner rail's centre line in the bend \[m\] (default 2 m).
    pub inner_radius: Option<f64>,
    /// Radius of the outer rail's centre line in the bend \[m\] (default 3 m).
    pub outer_radius: Option<f64>,
    /// Height of the rails' undersides in the inertial frame \[m\] (default -0.0775 m).
    pub rail_height: Option<f64>,
    /// The flexible spans that carry the rails (default none: rigid rails).
    pub spans: Option<super::flexible::SpansFormat>,
    /// The rails' vertical irregularity (default none: ideal rails).
    pub irregularity: Option<super::irregularity::IrregularityFormat>,
}

impl GuidewayFormat {
    /// The flexible spans under the rails, if the object has any; `at` is the guideway object
    /// in its file.
    pub fn check_spans(
        &self,
        at: &Field<'_>,
    ) -> Result<Option<super::flexible::FlexibleRails>, InputError> {
        self.spans.as_ref().map(|s| s.check(&at.child("spans"))).transpose()
    }

    /// The rails' irregularity, if the object has any, tabulated over the rails of `guideway`
    /// (which these fields describe); `at` is the guideway object in its file.
    pub fn check_irregularity(
        &self,
        at: &Field<'_>,
        guideway: &Guideway,
    ) -> Result<Option<super::irregularity::IrregularRails>, InputError> {
        let lengths = [guideway.rail(Rail::Inner).length(), guideway.rail(Rail::Outer).length()];
        self.irregularity.as_ref().map(|i| i.check(&at.child("irregularity"), lengths)).transpose()
    }

    /// The guideway these fields describe; `at` is where they are in their file.
    pub fn check(&self, at: &Field<'_>) -> Result<Guideway, InputError> {
        let defaults = GuidewayParams::default();
        let bend_angle = match (self.bend_angle, self.bend_angle_deg) {
            (Some(_), Some(_)) => {
                return Err(at
                    .child("bend_angle_deg")
                    .error("give either bend_angle (rad) or bend_angle_deg, not both"))
            }
            (Some(rad), None) => rad,
            (None, Some(deg)) => deg.to_radians(),
            (None, None) => defaults.bend_angle,
        };
        let params = GuidewayParams {
            entry_length: self.entry_length.unwrap_or(defaults.entry_length),
            exit_length: self.exit_length.unwrap_or(defaults.exit_length),
            bend_angle,
            inner_radius: self.inner_radius.unwrap_or(defaults.inner_radius),
            outer_radius: self.outer_radius.unwrap_or(defaults.outer_radius),
            rail_height: self.rail_height.unwrap_or(defaults.rail_height),
        };
        Guideway::new(params).map_err(|e| {
            let field = if e.field == "bend_angle" && self.bend_angle_deg.is_some() {
                "bend_angle_deg"
            } else {
                e.field
            };
            at.child(field).error(e.reason)
        })
    }
}

impl Guideway {
    /// A guideway with checked parameters.
    pub fn new(params: GuidewayParams) -> Result<Guideway, InvalidGuideway> {
        params.validate()?;
        Ok(Guideway { params, bend_sin_cos: params.bend_angle.sin_cos() })
    }

    /// Reads a guideway file (a JSON object as for [`GuidewayFormat`]).
    pub fn read(path: &Path) -> Result<Guideway, InputError> {
        Guideway::from_document(&Document::read(path)?)
    }

    /// Parses guideway JSON text; `file` is used in error messages only.
    pub fn parse(file: &Path, text: &str) -> Result<Guideway, InputError> {
        Guideway::from_document(&Document::parse(file, text)?)
    }

    fn from_document(doc: &Document) -> Result<Guideway, InputError> {
        doc.deserialize::<GuidewayFormat>()?.check(&doc.top())
    }

    /// The parameters.
    pub fn params(&self) -> &GuidewayParams {
        &self.params
    }

    /// Rail-underside height z_rail \[m\].
    pub fn rail_height(&self) -> f64 {
        self.params.rail_height
    }

    /// Radius of the guideway's centre line in the bend, (R_inner + R_outer) / 2 \[m\].
    pub fn centre_radius(&self) -> f64 {
        0.5 * (self.params.inner_radius + self.params.outer_radius)
    }

    /// Bend radius of a rail's centre line \[m\].
    pub fn rail_radius(&self, rail: Rail) -> f64 {
        match rail {
            Rail::Inner => self.params.inner_radius,
            Rail::Outer => self.params.outer_radius,
        }
    }

    /// Bend radius of a line \[m\].
    pub fn radius(&self, line: Line) -> f64 {
        match line {
            Line::Centre => self.centre_radius(),
            Line::Rail(rail) => self.rail_radius(rail),
        }
    }

    /// A line of the guideway as a curve parametrised by its own arc length (z = z_rail).
    pub fn line(&self, line: Line) -> TrackLine {
        self.line_at_radius(self.radius(line))
    }

    /// The line of the concentric family with bend radius `radius` \[m\] (e.g. the limits of a
    /// rail of some width, radius = R_rail +- width / 2).
    pub fn line_at_radius(&self, radius: f64) -> TrackLine {
        TrackLine {
            radius,
            entry_length: self.params.entry_length,
            bend_angle: self.params.bend_angle,
            exit_length: self.params.exit_length,
            height: self.params.rail_height,
            bend_sin_cos: self.bend_sin_cos,
        }
    }

    /// The guideway's centre line.
    pub fn centre_line(&self) -> TrackLine {
        self.line(Line::Centre)
    }

    /// A rail's centre line.
    pub fn rail(&self, rail: Rail) -> TrackLine {
        self.line(Line::Rail(rail))
    }

    /// Air gap delta = z_rail - p_z \[m\] of a working point at inertial position p.
    pub fn air_gap(&self, p: &Vector3<f64>) -> f64 {
        self.params.rail_height - p.z
    }

    /// Where the inertial point p is relative to a rail: arc length along the rail, signed
    /// lateral offset (positive toward the vehicle's left) and air gap.
    #[inline]
    pub fn locate(&self, rail: Rail, p: &Vector3<f64>) -> RailLocation {
        RailLocation { rail, location: self.rail(rail).locate(p), air_gap: self.air_gap(p) }
    }

    /// Signed lateral offset eps \[m\] of the inertial point p from a rail's centre line.
    pub fn lateral_offset(&self, rail: Rail, p: &Vector3<f64>) -> f64 {
        self.rail(rail).locate(p).lateral_offset
    }

    /// Distance travelled along the guideway's centre line: the arc length s \[m\] of the
    /// centre-line point nearest to p.
    pub fn centre_line_arc_length(&self, p: &Vector3<f64>) -> f64 {
        self.centre_line().locate(p).foot.arc_length
    }

    /// Converts an arc length on one line to the arc length at the same place (same entry
    /// position, bend angle or exit position) on another line: unchanged on the entry, scaled by
    /// the radii in the bend, shifted by the difference of the bend lengths on the exit.
    pub fn convert_arc_length(&self, s: f64, from: Line, to: Line) -> f64 {
        let a = self.line(from);
        let b = self.line(to);
        if s <= a.bend_start() {
            s
        } else if s <= a.bend_end() {
            b.bend_start() + (s - a.bend_start()) * b.radius / a.radius
        } else {
            b.bend_end() + (s - a.bend_end())
        }
    }

    /// The guideway's centre line as a polyline (points at most `step` apart in arc length, plus
    /// the ends and joints), at z = z_rail.
    pub fn sample_centre_line(&self, step: f64) -> Vec<Vector3<f64>> {
        self.centre_line().sample(step).into_iter().map(|(_, p)| p).collect()
    }

    /// The guideway's limits as two polylines, (inner rail, outer rail) centre lines: the solid
    /// traces of paper Fig. 16 (inner radius 2 m, width 1 m).
    pub fn sample_limits(&self, step: f64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let poly = |rail| self.rail(rail).sample(step).into_iter().map(|(_, p)| p).collect();
        (poly(Rail::Inner), poly(Rail::Outer))
    }

    /// The two edges of a rail of width `width` \[m\] as polylines (inside edge at
    /// R_rail - width / 2, outside edge at R_rail + width / 2).
    pub fn sample_rail_edges(
        &self,
        rail: Rail,
        width: f64,
        step: f64,
    ) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let r = self.rail_radius(rail);
        let poly =
            |radius| self.line_at_radius(radius).sample(step).into_iter().map(|(_, p)| p).collect();
        (poly(r - 0.5 * width), poly(r + 0.5 * width))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    const TOL: f64 = 1e-12;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    macro_rules! assert_close {
        ($a:expr, $b:expr) => {
            assert_close!($a, $b, TOL)
        };
        ($a:expr, $b:expr, $tol:expr) => {{
            let (a, b) = ($a, $b);
            assert!(close(a, b, $tol), "{} = {a} but expected {b} (tol {})", stringify!($a), $tol);
        }};
    }

    #[test]
    fn defaults_and_lengths() {
        let g = Guideway::default();
        assert_eq!(g.centre_radius(), 2.5);
        assert_close!(g.rail_height(), -0.0775);
        // Total centre-line length = entry + R_c * angle + exit.
        assert_close!(g.centre_line().length(), 2.0 + 2.5 * PI / 2.0 + 2.0);
        assert_close!(g.rail(Rail::Inner).length(), 4.0 + PI);
        assert_close!(g.rail(Rail::Outer).length(), 4.0 + 1.5 * PI);
        let g = Guideway::new(GuidewayParams {
            entry_length: 1.5,
            exit_length: 0.7,
            bend_angle: PI / 3.0,
            inner_radius: 1.0,
            outer_radius: 2.0,
            rail_height: 0.0,
        })
        .unwrap();
        assert_close!(g.centre_line().length(), 1.5 + 1.5 * PI / 3.0 + 0.7);
        // The sampled polyline's length converges to the arc length.
        let poly = g.sample_centre_line(1e-3);
        let len: f64 = poly.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert_close!(len, g.centre_line().length(), 1e-6);
    }

    #[test]
    fn default_rail_height_gives_set_point_gap() {
        let g = Guideway::default();
        // Default head working point at body z = -0.08 m, O at z = 0, level.
        assert_close!(g.air_gap(&v(-1.0, 3.0, -0.08)), 0.0025);
        // Falling vehicle: growing gap.
        assert!(g.air_gap(&v(-1.0, 3.0, -0.081)) > 0.0025);
    }

    #[test]
    fn entry_straight() {
        let g = Guideway::default();
        let p = v(-1.0, 3.02, -0.079);
        let o = g.locate(Rail::Outer, &p);
        assert_eq!(o.location.foot.segment, Segment::Entry);
        assert_close!(o.arc_length(), 1.0);
        assert_close!(o.lateral_offset(), 0.02); // left of the outer rail
        assert_close!(o.air_gap, -0.0775 + 0.079);
        let i = g.locate(Rail::Inner, &p);
        assert_close!(i.arc_length(), 1.0);
        assert_close!(i.lateral_offset(), 1.02);
        // A right head 3 cm right of the inner rail.
        assert_close!(g.lateral_offset(Rail::Inner, &v(-0.3, 1.97, 0.0)), -0.03);
        assert_close!(g.centre_line_arc_length(&p), 1.0);
        // Start of the entry: s = 0 at x = -L_entry.
        assert_close!(g.centre_line_arc_length(&v(-2.0, 2.5, 0.0)), 0.0);
    }

    #[test]
    fn bend() {
        let g = Guideway::default();
        // Radius 3.1 m at 45 degrees into the bend: 0.1 m outside the outer rail = to the left.
        let p = v(3.1 * FRAC_PI_4.sin(), 3.1 * FRAC_PI_4.cos(), -0.079);
        let o = g.locate(Rail::Outer, &p);
        assert_eq!(o.location.foot.segment, Segment::Bend);
        assert_close!(o.lateral_offset(), 0.1);
        assert_close!(o.arc_length(), 2.0 + 3.0 * FRAC_PI_4);
        assert_close!(o.air_gap, 0.0015);
        let foot = o.location.foot;
        assert_close!(foot.position.x, 3.0 * FRAC_PI_4.sin());
        assert_close!(foot.position.y, 3.0 * FRAC_PI_4.cos());
        assert_close!(foot.position.z, -0.0775);
        // Tangent points clockwise (right-hand bend), normal radially outward (left).
        assert_close!(foot.tangent.x, FRAC_PI_4.cos());
        assert_close!(foot.tangent.y, -FRAC_PI_4.sin());
        assert_close!(foot.normal.x, FRAC_PI_4.sin());
        assert_close!(foot.normal.y, FRAC_PI_4.cos());
        assert_close!(g.lateral_offset(Rail::Inner, &p), 1.1);
        assert_close!(g.centre_line_arc_length(&p), 2.0 + 2.5 * FRAC_PI_4);
        // 1.95 m at 30 degrees: 5 cm inside (right of) the inner rail.
        let a = PI / 6.0;
        let q = v(1.95 * a.sin(), 1.95 * a.cos(), 0.0);
        assert_close!(g.lateral_offset(Rail::Inner, &q), -0.05);
        assert_close!(g.locate(Rail::Inner, &q).arc_length(), 2.0 + 2.0 * a);
        assert_close!(g.centre_line().heading(2.0 + 2.5 * a), -a);
    }

    #[test]
    fn exit_straight() {
        let g = Guideway::default();
        // Exit straight of the outer rail: from (3, 0) heading -y; left = +x.
        let p = v(2.97, -1.5, -0.08);
        let o = g.locate(Rail::Outer, &p);
        assert_eq!(o.location.foot.segment, Segment::Exit);
        assert_close!(o.arc_length(), 2.0 + 1.5 * PI + 1.5);
        assert_close!(o.lateral_offset(), -0.03);
        assert_close!(o.air_gap, 0.0025);
        assert_close!(o.location.foot.tangent.y, -1.0);
        assert_close!(o.location.foot.normal.x, 1.0);
        // Beyond the end of the exit: extrapolated.
        let c = g.centre_line().locate(&v(2.6, -3.0, 0.0));
        assert!(!c.on_guideway());
        assert_close!(c.arc_length(), 2.0 + 1.25 * PI + 3.0);
        assert_close!(c.lateral_offset, 0.1);
        // Before the start of the entry.
        let c = g.centre_line().locate(&v(-2.5, 2.4, 0.0));
        assert!(!c.on_guideway());
        assert_close!(c.arc_length(), -0.5);
        assert_close!(c.lateral_offset, -0.1);
        // Another bend angle: 60 degrees, exit from R (sin 60, cos 60) along (cos 60, -sin 60).
        let g =
            Guideway::new(GuidewayParams { bend_angle: PI / 3.0, ..Default::default() }).unwrap();
        let (sn, cs) = (PI / 3.0).sin_cos();
        let e = v(3.0 * sn, 3.0 * cs, 0.0);
        let t = v(cs, -sn, 0.0);
        let n = v(sn, cs, 0.0);
        let p = e + 0.8 * t - 0.04 * n;
        let o = g.locate(Rail::Outer, &p);
        assert_eq!(o.location.foot.segment, Segment::Exit);
        assert_close!(o.arc_length(), 2.0 + 3.0 * PI / 3.0 + 0.8);
        assert_close!(o.lateral_offset(), -0.04);
    }

    #[test]
    fn joints() {
        let g = Guideway::default();
        let outer = g.rail(Rail::Outer);
        // Exactly at the entry-bend joint.
        let o = outer.locate(&v(0.0, 3.05, 0.0));
        assert_close!(o.arc_length(), 2.0);
        assert_close!(o.lateral_offset, 0.05);
        // Just before and after it.
        let o = outer.locate(&v(-0.01, 3.05, 0.0));
        assert_eq!(o.foot.segment, Segment::Entry);
        assert_close!(o.arc_length(), 1.99);
        assert_close!(o.lateral_offset, 0.05);
        let o = outer.locate(&v(0.01, 3.05, 0.0));
        assert_eq!(o.foot.segment, Segment::Bend);
        assert_close!(o.arc_length(), 2.0 + 3.0 * 0.01f64.atan2(3.05));
        assert_close!(o.lateral_offset, (0.01f64.powi(2) + 3.05f64.powi(2)).sqrt() - 3.0);
        // Exactly at the bend-exit joint (3, 0) and around it.
        let o = outer.locate(&v(3.05, 0.0, 0.0));
        assert_close!(o.arc_length(), 2.0 + 1.5 * PI);
        assert_close!(o.lateral_offset, 0.05);
        let o = outer.locate(&v(3.05, 0.01, 0.0));
        assert_eq!(o.foot.segment, Segment::Bend);
        assert_close!(o.arc_length(), 2.0 + 3.0 * 3.05f64.atan2(0.01));
        let o = outer.locate(&v(3.05, -0.01, 0.0));
        assert_eq!(o.foot.segment, Segment::Exit);
        assert_close!(o.arc_length(), 2.0 + 1.5 * PI + 0.01);
        assert_close!(o.lateral_offset, 0.05);
    }

    #[test]
    fn continuity_across_joints() {
        // Walk straight lines through both joints at several lateral positions; s and eps must
        // not jump (steps of h = 1e-4 m: s grows by at most R/(R - |eps|) times h, eps changes
        // by at most h times the slope of the path against the line, here < 0.02), and eps
        // equals the hand-computed value: constant on the straights, hypot(u, R + eps) - R in
        // the bend at distance u past the joint's radial line.
        let g = Guideway::default();
        for rail in Rail::BOTH {
            let line = g.rail(rail);
            let r = line.radius;
            for eps in [-0.3, -0.05, 0.0, 0.02, 0.3] {
                let bend_eps = move |u: f64| u.hypot(r + eps) - r;
                // Through the first joint along y = R + eps (bend for u > 0), then through the
                // second along x = R + eps, y = -u (bend for u < 0).
                type Path = Box<dyn Fn(f64) -> (Vector3<f64>, f64)>;
                let paths: [Path; 2] = [
                    Box::new(move |u| {
                        (v(u, r + eps, 0.0), if u > 0.0 { bend_eps(u) } else { eps })
                    }),
                    Box::new(move |u| {
                        (v(r + eps, -u, 0.0), if u < 0.0 { bend_eps(u) } else { eps })
                    }),
                ];
                for path in &paths {
                    let mut prev: Option<LineLocation> = None;
                    let h = 1e-4;
                    for k in -200..=200 {
                        let (p, expected) = path(k as f64 * h);
                        let loc = line.locate(&p);
                        if let Some(p) = prev {
                            let ds = loc.arc_length() - p.arc_length();
                            assert!(ds > 0.0 && ds <= h * r / (r - eps.abs()) + 1e-12, "ds {ds}");
                            assert!((loc.lateral_offset - p.lateral_offset).abs() <= 0.02 * h);
                        }
                        assert_close!(loc.lateral_offset, expected, 1e-12);
                        prev = Some(loc);
                    }
                }
            }
        }
    }

    #[test]
    fn round_trip_point_and_locate() {
        // locate(point(s) + eps n) = (s, eps) along all lines, through both joints.
        for angle in [0.0, 0.3, PI / 2.0, 2.0, PI] {
            let g =
                Guideway::new(GuidewayParams { bend_angle: angle, ..Default::default() }).unwrap();
            for line in [Line::Centre, Line::Rail(Rail::Inner), Line::Rail(Rail::Outer)] {
                let tl = g.line(line);
                let n = 997;
                for i in 0..=n {
                    let s = -0.3 + (tl.length() + 0.6) * i as f64 / n as f64;
                    for eps in [-0.4, -0.01, 0.0, 0.07, 0.45] {
                        let lp = tl.point(s);
                        let p = lp.position + eps * lp.normal + v(0.0, 0.0, 0.3);
                        let loc = tl.locate(&p);
                        assert_close!(loc.arc_length(), s, 1e-9);
                        assert_close!(loc.lateral_offset, eps, 1e-9);
                        assert_close!(loc.distance, eps.abs(), 1e-9);
                    }
                    // Continuity of point(s) itself at the joints.
                    let a = tl.point(s);
                    let b = tl.point(s + 1e-7);
                    assert!((b.position - a.position).norm() < 1.01e-7);
                    assert!((b.tangent - a.tangent).norm() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn arc_length_conversion() {
        let g = Guideway::default();
        let c = Line::Centre;
        let o = Line::Rail(Rail::Outer);
        assert_close!(g.convert_arc_length(1.0, c, o), 1.0);
        assert_close!(g.convert_arc_length(2.0 + 2.5 * 0.4, c, o), 2.0 + 3.0 * 0.4);
        assert_close!(g.convert_arc_length(2.0 + 1.25 * PI + 0.5, c, o), 2.0 + 1.5 * PI + 0.5);
        assert_close!(g.convert_arc_length(2.0 + 3.0 * 0.4, o, c), 2.0 + 2.5 * 0.4);
    }

    #[test]
    fn sampled_limits_lie_on_the_rails() {
        let g = Guideway::default();
        let (inner, outer) = g.sample_limits(0.05);
        for (poly, rail) in [(&inner, Rail::Inner), (&outer, Rail::Outer)] {
            assert_close!(poly[0].x, -2.0);
            for p in poly.iter() {
                assert!(g.lateral_offset(rail, p).abs() < 1e-12);
            }
            for w in poly.windows(2) {
                assert!((w[1] - w[0]).norm() <= 0.05 + 1e-12);
            }
            // Both joints are vertices.
            let r = g.rail_radius(rail);
            assert!(poly.iter().any(|p| close(p.x, 0.0, 1e-15) && close(p.y, r, 1e-15)));
            assert!(poly.iter().any(|p| close(p.x, r, 1e-12) && close(p.y, 0.0, 1e-12)));
        }
        assert_close!(inner.last().unwrap().y, -2.0, 1e-12);
        assert_close!(outer.last().unwrap().x, 3.0, 1e-12);
        let (a, b) = g.sample_rail_edges(Rail::Outer, 0.06, 0.1);
        assert_close!(a[0].y, 2.97);
        assert_close!(b[0].y, 3.03);
    }

    #[test]
    fn rail_for_body_point() {
        assert_eq!(Rail::for_body_point(&v(0.5, 0.5, -0.08)), Some(Rail::Outer));
        assert_eq!(Rail::for_body_point(&v(0.5, -0.5, -0.08)), Some(Rail::Inner));
        assert_eq!(Rail::for_body_point(&v(0.5, 0.0, -0.08)), None);
    }

    #[test]
    fn json_loader() {
        let f = Path::new("g.json");
        let g = Guideway::parse(f, "{}").unwrap();
        assert_eq!(g, Guideway::default());
        let g = Guideway::parse(
            f,
            r#"{"entry_length": 3, "bend_angle_deg": 45, "inner_radius": 1.5,
                "outer_radius": 2.5, "rail_height": 0.0}"#,
        )
        .unwrap();
        assert_eq!(g.params().entry_length, 3.0);
        assert_eq!(g.params().exit_length, DEFAULT_EXIT_LENGTH);
        assert_close!(g.params().bend_angle, FRAC_PI_4);
        assert_eq!(g.centre_radius(), 2.0);
        assert_eq!(g.rail_height(), 0.0);

        let err = Guideway::parse(f, r#"{"entry_lenght": 3}"#).unwrap_err();
        assert_eq!(err.field, "entry_lenght");
        assert!(err.reason.contains("unknown field"), "{err}");
        let err = Guideway::parse(f, r#"{"inner_radius": 3.5}"#).unwrap_err();
        assert_eq!(err.field, "outer_radius");
        // The default outer radius is not in the file: the error is placed at the object.
        assert!(err.to_string().starts_with("g.json:1:1: field `outer_radius`"), "{err}");
        let err = Guideway::parse(f, r#"{"outer_radius": 1.0}"#).unwrap_err();
        assert_eq!(err.field, "outer_radius");
        let err = Guideway::parse(f, r#"{"bend_angle_deg": 200}"#).unwrap_err();
        assert_eq!(err.field, "bend_angle_deg");
        let err = Guideway::parse(f, r#"{"bend_angle": 1, "bend_angle_deg": 20}"#).unwrap_err();
        assert_eq!(err.field, "bend_angle_deg");
        let err = Guideway::parse(f, r#"{"exit_length": -1}"#).unwrap_err();
        assert_eq!(err.field, "exit_length");
        let err = Guideway::parse(f, r#"{"exit_length": "long"}"#).unwrap_err();
        assert_eq!(err.field, "exit_length");
        // Nested objects: the path includes the parent.
        let doc = Document::parse(f, r#"{"guideway": {"inner_radius": -1}}"#).unwrap();
        let format = GuidewayFormat { inner_radius: Some(-1.0), ..Default::default() };
        let err = format.check(&doc.top().child("guideway")).unwrap_err();
        assert_eq!(err.line, Some(1));
        assert_eq!(err.field, "guideway.inner_radius");
    }
}
