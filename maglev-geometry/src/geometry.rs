//! The geometry file: a vehicle's inertia and the body-frame points where forces act.
//!
//! Schema (docs/formats.md): `name`, `vehicle.mass` (kg),
//! `vehicle.inertia` (3x3 tensor about O, body axes, kg m^2), `points[]` with `name`, `kind`
//! and body-frame `position` (m). Optional: `options.small_angle` (the paper's
//! sin a = a, cos a = 1 for alpha and beta, section III.A; default false), `bodies[]` (rigid
//! bodies hung on the vehicle in a tree by revolute, prismatic or fixed joints) and a point's
//! `body` (default `vehicle`).

use std::path::Path;

use crate::input::{Document, Field, InputError};

/// What sits at a point of the vehicle. The kind decides how the simulation uses the point;
/// the dynamics treat every point alike (a place where a body-frame force may act).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum PointKind {
    /// Working point of a support (levitation) magnet.
    SupportMagnet,
    /// Working point of a linear-motor head (propulsion and normal force).
    Motor,
    /// A light barrier of the position encoder (paper III.E).
    LightBarrier,
    /// Any other sensor location (e.g. an eddy-current gap sensor).
    Sensor,
}

impl PointKind {
    /// All kinds, in the order of their file names.
    pub const ALL: [PointKind; 4] =
        [PointKind::SupportMagnet, PointKind::Motor, PointKind::LightBarrier, PointKind::Sensor];

    /// The name used in geometry files.
    pub fn file_name(self) -> &'static str {
        match self {
            PointKind::SupportMagnet => "support_magnet",
            PointKind::Motor => "motor",
            PointKind::LightBarrier => "light_barrier",
            PointKind::Sensor => "sensor",
        }
    }

    /// Parses a kind from its file name.
    pub fn from_file_name(name: &str) -> Option<PointKind> {
        PointKind::ALL.into_iter().find(|k| k.file_name() == name)
    }
}

/// Largest number of points a geometry may have (the CAS indexes points with 16 bits).
pub const MAX_POINTS: usize = u16::MAX as usize;

/// The JSON Schema of a geometry file (docs/schemas/, kept equal to the one derived from
/// [`GeometryFile`] by tests/schemas.rs).
const SCHEMA: &str = include_str!("../../docs/schemas/geometry.schema.json");

/// A named point of the vehicle, fixed in the body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Unique name, e.g. `magnet_front_left`.
    pub name: String,
    /// What the point is.
    pub kind: PointKind,
    /// Body-frame position relative to O, the unloaded vehicle's mass centre \[m\].
    pub position: [f64; 3],
}

/// Options of the derivation, chosen in the geometry file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DerivationOptions {
    /// Apply sin a = a, cos a = 1 for a = alpha, beta (paper III.A). Off by default.
    pub small_angle: bool,
}

/// Largest number of bodies a geometry may add to the vehicle.
pub const MAX_BODIES: usize = 1024;

/// How a body is joined to its parent (docs/formats.md, "Bodies").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// The body turns by its coordinate q \[rad\] about the joint axis (right-hand rule).
    Revolute,
    /// The body's origin moves by its coordinate q \[m\] along the joint axis.
    Prismatic,
    /// Rigidly attached: no coordinate.
    Fixed,
}

impl JointKind {
    /// Whether the joint has a coordinate (revolute and prismatic joints do).
    pub fn has_coordinate(self) -> bool {
        self != JointKind::Fixed
    }
}

/// The joint between a body and its parent, in the parent's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    /// Revolute, prismatic or fixed.
    pub kind: JointKind,
    /// Unit axis in parent-frame components (zero for a fixed joint).
    pub axis: [f64; 3],
    /// The body's origin in the parent frame at zero joint coordinate \[m\].
    pub position: [f64; 3],
    /// Spring stiffness \[N/m or N m/rad\] (0: none).
    pub stiffness: f64,
    /// Damping \[N s/m or N m s/rad\] (0: none).
    pub damping: f64,
    /// Coordinate at which the spring is relaxed \[m or rad\].
    pub rest: f64,
}

/// A rigid body hung on the vehicle, or on another body, by a joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Unique name (not `vehicle`).
    pub name: String,
    /// The parent body: 0 is the vehicle, `i` > 0 is `bodies[i - 1]` (always an earlier
    /// body, so the list is in tree order).
    pub parent: usize,
    /// The joint to the parent.
    pub joint: Joint,
    /// Mass \[kg\] (> 0).
    pub mass: f64,
    /// Mass centre in the body frame, relative to the body's origin \[m\].
    pub center_of_mass: [f64; 3],
    /// Inertia tensor about the body's own mass centre, body axes \[kg m^2\].
    pub inertia: [[f64; 3]; 3],
}

/// A vehicle geometry: the input of the generator. A `Geometry` that exists has passed every
/// check of [`Geometry::from_document`]: its fields are read through methods, and a changed
/// geometry is made by [`Geometry::edited`] (its JSON edited and checked again).
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Name of the vehicle; the generated engine checks it against the geometry it is given.
    name: String,
    /// Mass of the unloaded vehicle m_v \[kg\].
    mass: f64,
    /// Inertia tensor of the unloaded vehicle about O in body axes, I_v \[kg m^2\].
    inertia: [[f64; 3]; 3],
    /// The points, in file order; force inputs are indexed in this order.
    points: Vec<Point>,
    /// Derivation options.
    options: DerivationOptions,
    /// Bodies hung on the vehicle in a tree, parents before children (empty: the single
    /// rigid body of the paper).
    bodies: Vec<Body>,
    /// The body of each point, by point index: 0 is the vehicle, `i` > 0 is
    /// `bodies[i - 1]`. Shorter than `points` (empty for a single body) means the points
    /// beyond its end are on the vehicle; read it with [`Geometry::point_body`].
    point_bodies: Vec<usize>,
    /// The file it was read from (for the messages of an edit), and its JSON.
    file: std::path::PathBuf,
    source: serde_json::Value,
}

/// Two geometries are equal if they describe the same vehicle, whatever file they came from.
impl PartialEq for Geometry {
    fn eq(&self, other: &Geometry) -> bool {
        self.name == other.name
            && self.mass == other.mass
            && self.inertia == other.inertia
            && self.points == other.points
            && self.options == other.options
            && self.bodies == other.bodies
            && self.point_bodies == other.point_bodies
    }
}

/// The geometry file as written (docs/formats.md); [`Geometry::from_document`] checks its
/// values.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GeometryFile {
    /// Name of the vehicle (non-empty).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The unloaded vehicle's inertia.
    pub vehicle: VehicleFile,
    /// The points where forces act or are measured.
    pub points: Vec<PointFile>,
    /// Derivation options.
    #[serde(default)]
    pub options: Option<OptionsFile>,
    /// Bodies hung on the vehicle (docs/formats.md, "Bodies"); none by default.
    #[serde(default)]
    pub bodies: Option<Vec<BodyFile>>,
}

/// One of `bodies` of a geometry file.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BodyFile {
    /// Unique name: letters, digits and `_`; not `vehicle`.
    pub name: String,
    /// `vehicle` or the name of an earlier body.
    pub parent: String,
    /// The joint to the parent.
    pub joint: JointFile,
    /// Mass \[kg\] (> 0).
    pub mass: f64,
    /// Mass centre in the body frame, relative to the body's origin \[m\].
    pub center_of_mass: [f64; 3],
    /// Inertia tensor about the body's mass centre, body axes, three rows \[kg m^2\].
    pub inertia: [[f64; 3]; 3],
}

/// `joint` of a body in a geometry file.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct JointFile {
    /// `revolute`, `prismatic` or `fixed`.
    #[serde(rename = "type")]
    pub kind: JointKind,
    /// Unit axis, parent-frame components (required unless fixed).
    #[serde(default)]
    pub axis: Option<[f64; 3]>,
    /// The body's origin in the parent frame at zero joint coordinate \[m\].
    pub position: [f64; 3],
    /// Spring stiffness \[N/m or N m/rad\] (>= 0, default 0).
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Damping \[N s/m or N m s/rad\] (>= 0, default 0).
    #[serde(default)]
    pub damping: Option<f64>,
    /// Coordinate at which the spring is relaxed \[m or rad\] (default 0).
    #[serde(default)]
    pub rest: Option<f64>,
}

/// `vehicle` of a geometry file.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct VehicleFile {
    /// Mass m_v \[kg\] (> 0).
    pub mass: f64,
    /// Inertia tensor about O in body axes, three rows \[kg m^2\].
    pub inertia: [[f64; 3]; 3],
}

/// One of `points` of a geometry file.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PointFile {
    /// Unique name: letters, digits and `_`.
    pub name: String,
    /// What sits at the point.
    pub kind: PointKind,
    /// Position \[m\] in the frame of the point's body, relative to its origin (O for the
    /// vehicle).
    pub position: [f64; 3],
    /// The body the point is fixed to: `vehicle` (the default) or one of `bodies`.
    #[serde(default)]
    pub body: Option<String>,
}

/// `options` of a geometry file.
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OptionsFile {
    /// sin a = a, cos a = 1 for alpha and beta (paper III.A; default false).
    #[serde(default)]
    pub small_angle: bool,
}

impl Geometry {
    /// Reads and validates a geometry file.
    pub fn read(path: &Path) -> Result<Geometry, InputError> {
        Geometry::from_document(&Document::read(path)?)
    }

    /// Parses and validates geometry JSON text; `file` names it in errors.
    pub fn parse(file: &Path, text: &str) -> Result<Geometry, InputError> {
        Geometry::from_document(&Document::parse(file, text)?)
    }

    /// Reads a geometry from a checked JSON document and checks its values.
    pub fn from_document(doc: &Document) -> Result<Geometry, InputError> {
        doc.refuse_arrays_for_objects(SCHEMA)?;
        let file: GeometryFile = doc.deserialize()?;
        let top = doc.top();
        if file.name.is_empty() {
            return Err(top.child("name").error("must not be empty"));
        }
        // The name goes into messages, the summary and generated code's comments: a line break
        // or another control character would split or garble them.
        if file.name.chars().any(char::is_control) {
            return Err(top
                .child("name")
                .error(format!("must not contain control characters, found {:?}", file.name)));
        }
        let vehicle = top.child("vehicle");
        let mass = vehicle.child("mass").positive(file.vehicle.mass)?;
        check_inertia(&vehicle.child("inertia"), &file.vehicle.inertia)?;
        // The CAS names a point by a 16-bit index (symbols, outputs, point classes).
        if file.points.len() > MAX_POINTS {
            return Err(top.child("points").error(format!(
                "{} points; at most {MAX_POINTS} are supported",
                file.points.len()
            )));
        }
        let bodies = check_bodies(&top, file.bodies.unwrap_or_default())?;
        let mut points: Vec<Point> = Vec::with_capacity(file.points.len());
        // Names seen so far: a search through the points was quadratic in their number.
        let mut names = std::collections::HashSet::with_capacity(file.points.len());
        let mut point_bodies = Vec::new();
        for (i, point) in file.points.into_iter().enumerate() {
            let at = top.child("points").item(i);
            let name_field = at.child("name");
            let name = point.name;
            if !is_identifier_like(&name) {
                return Err(name_field.error(format!(
                    "point name `{}` must be non-empty and use only letters, digits and `_`",
                    name.escape_debug()
                )));
            }
            if !names.insert(name.clone()) {
                return Err(name_field.error(format!("duplicate point name `{name}`")));
            }
            if let Some(body) = point.body {
                let index = body_index(&bodies, &body).ok_or_else(|| {
                    at.child("body").error(format!(
                        "unknown body `{body}` (expected `vehicle` or one of `bodies`)"
                    ))
                })?;
                if index != 0 {
                    point_bodies.resize(i, 0);
                    point_bodies.push(index);
                }
            }
            points.push(Point { name, kind: point.kind, position: point.position });
        }
        let options =
            DerivationOptions { small_angle: file.options.unwrap_or_default().small_angle };
        Ok(Geometry {
            name: file.name,
            mass,
            inertia: file.vehicle.inertia,
            points,
            options,
            bodies,
            point_bodies,
            file: doc.file().to_path_buf(),
            source: doc.value()?,
        })
    }

    /// Checks a geometry given as JSON, as if read from `file` (errors name it and the
    /// field).
    pub fn from_value(file: &Path, value: &serde_json::Value) -> Result<Geometry, InputError> {
        Geometry::from_document(&Document::parse(file, &value.to_string())?)
    }

    /// This geometry with its JSON changed by `edit` and checked again, as a file of that
    /// content would be.
    pub fn edited(
        &self,
        edit: impl FnOnce(&mut serde_json::Value),
    ) -> Result<Geometry, InputError> {
        let mut value = self.source.clone();
        edit(&mut value);
        Geometry::from_value(&self.file, &value)
    }

    /// The geometry as written, as JSON.
    pub fn to_value(&self) -> &serde_json::Value {
        &self.source
    }

    /// The file the geometry was read from (or named when given as a value).
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Name of the vehicle; the generated engine checks it against the geometry it is given.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Mass of the unloaded vehicle m_v \[kg\].
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Inertia tensor of the unloaded vehicle about O in body axes, I_v \[kg m^2\].
    pub fn inertia(&self) -> [[f64; 3]; 3] {
        self.inertia
    }

    /// The points, in file order; force inputs are indexed in this order.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// Derivation options.
    pub fn options(&self) -> &DerivationOptions {
        &self.options
    }

    /// Bodies hung on the vehicle in a tree, parents before children (empty: the single rigid
    /// body of the paper).
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The body of point `index`: 0 is the vehicle, `i` > 0 is `bodies[i - 1]`.
    pub fn point_body(&self, index: usize) -> usize {
        self.point_bodies.get(index).copied().unwrap_or(0)
    }

    /// Whether the geometry has bodies besides the vehicle.
    pub fn is_multibody(&self) -> bool {
        !self.bodies.is_empty()
    }

    /// Number of coordinates: 6 for the vehicle plus one per revolute or prismatic joint.
    pub fn coordinate_count(&self) -> usize {
        6 + self.bodies.iter().filter(|b| b.joint.kind.has_coordinate()).count()
    }

    /// Index of the body called `name`: 0 for `vehicle`, `i` > 0 for `bodies[i - 1]`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        body_index(&self.bodies, name)
    }

    /// Index of the point called `name`.
    pub fn point_index(&self, name: &str) -> Option<usize> {
        self.points.iter().position(|p| p.name == name)
    }
}

/// The name of the root body, which is the vehicle.
pub const VEHICLE_BODY: &str = "vehicle";

fn body_index(bodies: &[Body], name: &str) -> Option<usize> {
    if name == VEHICLE_BODY {
        return Some(0);
    }
    bodies.iter().position(|b| b.name == name).map(|i| i + 1)
}

/// Checks the `bodies` of a geometry file in order: names, parents (earlier bodies only),
/// joints, masses and inertias.
fn check_bodies(top: &Field<'_>, files: Vec<BodyFile>) -> Result<Vec<Body>, InputError> {
    let list = top.child("bodies");
    if files.len() > MAX_BODIES {
        return Err(
            list.error(format!("{} bodies; at most {MAX_BODIES} are supported", files.len()))
        );
    }
    let names: Vec<String> = files.iter().map(|b| b.name.clone()).collect();
    let mut bodies: Vec<Body> = Vec::with_capacity(files.len());
    for (i, file) in files.into_iter().enumerate() {
        let at = list.item(i);
        let name = file.name;
        if !is_identifier_like(&name) {
            return Err(at.child("name").error(format!(
                "body name `{name}` must be non-empty and use only letters, digits and `_`"
            )));
        }
        if name == VEHICLE_BODY || bodies.iter().any(|b| b.name == name) {
            return Err(at.child("name").error(format!("duplicate body name `{name}`")));
        }
        let parent = body_index(&bodies, &file.parent).ok_or_else(|| {
            let parent = &file.parent;
            let reason = match names.iter().position(|n| n == parent) {
                Some(j) if j == i => format!("body `{name}` cannot be its own parent"),
                Some(j) => format!(
                    "parent `{parent}` is listed later (bodies[{j}]); a parent must come \
                     before its children"
                ),
                None => format!(
                    "unknown parent `{parent}` (expected `vehicle` or a body listed before \
                     this one)"
                ),
            };
            at.child("parent").error(reason)
        })?;
        let joint = check_joint(&at.child("joint"), &file.joint)?;
        let mass = at.child("mass").positive(file.mass)?;
        check_inertia(&at.child("inertia"), &file.inertia)?;
        bodies.push(Body {
            name,
            parent,
            joint,
            mass,
            center_of_mass: file.center_of_mass,
            inertia: file.inertia,
        });
    }
    Ok(bodies)
}

/// Tolerance on the length of a joint axis: |axis| must be 1 within it.
const AXIS_TOLERANCE: f64 = 1e-9;

fn check_joint(at: &Field<'_>, file: &JointFile) -> Result<Joint, InputError> {
    let kind = file.kind;
    let axis = match (kind, file.axis) {
        (JointKind::Fixed, None) => [0.0; 3],
        (JointKind::Fixed, Some(_)) => {
            return Err(at.child("axis").error("a fixed joint has no axis"));
        }
        (_, None) => {
            return Err(at
                .child("axis")
                .error("missing required field (a revolute or prismatic joint needs an axis)"));
        }
        (_, Some(axis)) => {
            let length = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
            if !((length - 1.0).abs() <= AXIS_TOLERANCE) {
                return Err(at.child("axis").error(format!(
                    "must be a unit vector (length 1 within {AXIS_TOLERANCE:e}), found length {length}"
                )));
            }
            axis
        }
    };
    if kind == JointKind::Fixed {
        for (key, value) in
            [("stiffness", file.stiffness), ("damping", file.damping), ("rest", file.rest)]
        {
            if value.is_some() {
                return Err(at.child(key).error(format!("a fixed joint has no {key}")));
            }
        }
    }
    let stiffness = file.stiffness.map(|k| at.child("stiffness").non_negative(k)).transpose()?;
    let damping = file.damping.map(|c| at.child("damping").non_negative(c)).transpose()?;
    Ok(Joint {
        kind,
        axis,
        position: file.position,
        stiffness: stiffness.unwrap_or(0.0),
        damping: damping.unwrap_or(0.0),
        rest: file.rest.unwrap_or(0.0),
    })
}

fn is_identifier_like(name: &str) -> bool {
    !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Checks that an inertia tensor is physically possible: symmetric, positive definite, and its
/// principal moments satisfy the triangle inequality (I_a + I_b >= I_c), which holds for every
/// real mass distribution.
pub fn check_inertia(node: &Field<'_>, inertia: &[[f64; 3]; 3]) -> Result<(), InputError> {
    let scale = inertia.iter().flatten().fold(0.0f64, |a, &b| a.max(b.abs()));
    for i in 0..3 {
        for j in 0..i {
            if (inertia[i][j] - inertia[j][i]).abs() > 1e-12 * scale.max(1e-300) {
                return Err(node.error(format!(
                    "inertia tensor is not symmetric: entry [{i}][{j}] = {} but [{j}][{i}] = {}",
                    inertia[i][j], inertia[j][i]
                )));
            }
        }
    }
    // The tests run on the tensor divided by its largest entry, so that neither the
    // eigenvalue formula (squares and products of entries) nor the tolerance overflows or
    // underflows: at 1e308 or 1e-170 the unscaled formula gave NaN or dropped the
    // off-diagonal entries. A NaN moment is rejected too.
    let unit: [[f64; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|j| if scale > 0.0 { inertia[i][j] / scale } else { 0.0 })
    });
    let unit_moments = symmetric_eigenvalues(&unit);
    let moments = unit_moments.map(|l| l * scale);
    if unit_moments.iter().any(|&l| l <= 0.0 || l.is_nan()) {
        return Err(node.error(format!(
            "inertia tensor is not positive definite (principal moments {:.6e}, {:.6e}, {:.6e} kg m^2)",
            moments[0], moments[1], moments[2]
        )));
    }
    let tolerance = 1e-9 * unit_moments[2];
    if unit_moments[0] + unit_moments[1] < unit_moments[2] - tolerance {
        return Err(node.error(format!(
            "principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 violate the triangle inequality \
             (no mass distribution has I_a + I_b < I_c)",
            moments[0], moments[1], moments[2]
        )));
    }
    Ok(())
}

/// Eigenvalues of a symmetric 3x3 matrix in ascending order (closed form, trigonometric
/// solution of the characteristic cubic).
///
/// The matrix is scaled by its largest entry first, so that the formula neither overflows nor
/// underflows for any finite input.
pub fn symmetric_eigenvalues(a: &[[f64; 3]; 3]) -> [f64; 3] {
    let scale = a.iter().flatten().fold(0.0f64, |m, &x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return unit_symmetric_eigenvalues(a);
    }
    let unit: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] / scale));
    unit_symmetric_eigenvalues(&unit).map(|l| l * scale)
}

/// The closed form for a matrix with entries of order one.
fn unit_symmetric_eigenvalues(a: &[[f64; 3]; 3]) -> [f64; 3] {
    let p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    if p1 == 0.0 {
        let mut d = [a[0][0], a[1][1], a[2][2]];
        d.sort_by(f64::total_cmp);
        return d;
    }
    let p2 = (a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let b = |i: usize, j: usize| (a[i][j] - if i == j { q } else { 0.0 }) / p;
    let det_b = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let r = (det_b / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let middle = 3.0 * q - largest - smallest;
    [smallest, middle, largest]
}
