//! The state file of `maglev dynamics` (docs/formats.md)
//! and the JSON the command prints.

use std::collections::BTreeMap;
use std::path::Path;

use maglev_geometry::{Document, Field, InputError, STANDARD_GRAVITY};
use nalgebra::{DVector, Matrix3, Vector3, Vector6};
use serde_json::{json, Value};

use crate::{
    Equations, InertialParameters, Load, MultibodyDynamics, PointKinematics, State, TreeState,
    VehicleDynamics,
};

/// Everything a state file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct StateFile {
    /// The vehicle's coordinates and rates (the first six entries of `Y` and `Yd`).
    pub state: State,
    /// The joint coordinates q_1..q_n of a tree (entries 7 onwards of `Y`; empty for a single
    /// body) \[rad or m\].
    pub joint_coordinates: Vec<f64>,
    /// The joint rates q_1'..q_n' (entries 7 onwards of `Yd`) \[rad/s or m/s\].
    pub joint_rates: Vec<f64>,
    /// The load, if any.
    pub load: Option<Load>,
    /// Force per point in its body's axes, in the geometry's point order (zero where not
    /// given) \[N\].
    pub forces: Vec<Vector3<f64>>,
    /// Gravitational acceleration g0 \[m/s^2\].
    pub g0: f64,
}

/// The state file as written (docs/formats.md).
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct StateFileFormat {
    /// Coordinates Y = (x, y, z \[m\], alpha, beta, gamma \[rad\], then a tree's joint
    /// coordinates \[rad or m\]): 6 + n numbers.
    #[serde(rename = "Y")]
    #[cfg_attr(feature = "schemars", schemars(length(min = 6)))]
    pub coordinates: Vec<f64>,
    /// Rates Yd = (x', y', z' \[m/s\], alpha', beta', gamma' \[rad/s\], then the joint rates):
    /// as many numbers as `Y`.
    #[serde(rename = "Yd")]
    #[cfg_attr(feature = "schemars", schemars(length(min = 6)))]
    pub rates: Vec<f64>,
    /// A load on board.
    #[serde(default)]
    pub load: Option<LoadFormat>,
    /// Force \[N\] per point in its body's axes, by point name; points not named get none.
    #[serde(default)]
    pub forces: BTreeMap<String, [f64; 3]>,
    /// Gravitational acceleration g0 \[m/s^2\] (default 9.81).
    #[serde(default)]
    pub g0: Option<f64>,
}

/// A load as files write it: in a state file, a scenario's `start.load` and its `load_on`
/// events.
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LoadFormat {
    /// Mass \[kg\] (>= 0).
    pub mass: f64,
    /// Mass centre in body axes \[m\].
    pub position: [f64; 3],
    /// Inertia about the load's own mass centre, body axes \[kg m^2\]: all zeros (a point
    /// mass, the default) or a tensor a body can have.
    #[serde(default)]
    pub inertia: Option<[[f64; 3]; 3]>,
}

impl LoadFormat {
    /// Checks the values; `at` is where the load sits in its file.
    pub fn check(&self, at: &Field<'_>) -> Result<Load, InputError> {
        let mass = at.child("mass").non_negative(self.mass)?;
        let rows = self.inertia.unwrap_or_default();
        if rows.iter().flatten().any(|&x| x != 0.0) {
            maglev_geometry::check_inertia(&at.child("inertia"), &rows)?;
        }
        Ok(Load {
            mass,
            position: Vector3::from(self.position),
            inertia: Matrix3::from_fn(|i, j| rows[i][j]),
        })
    }
}

impl StateFile {
    /// Reads a state file of a single rigid body (six coordinates); `points` are the
    /// geometry's point names (forces for any other name are an error).
    pub fn read(path: &Path, points: &[crate::Point]) -> Result<StateFile, InputError> {
        Self::from_document(&Document::read(path)?, points, 6)
    }

    /// Parses state JSON text of a single rigid body; `file` names it in errors.
    pub fn parse(
        file: &Path,
        text: &str,
        points: &[crate::Point],
    ) -> Result<StateFile, InputError> {
        Self::from_document(&Document::parse(file, text)?, points, 6)
    }

    /// Reads a state file for `geometry`, which may be a tree: `Y` and `Yd` must have
    /// [`Geometry::coordinate_count`](crate::Geometry::coordinate_count) numbers.
    pub fn read_for(path: &Path, geometry: &crate::Geometry) -> Result<StateFile, InputError> {
        Self::from_document(&Document::read(path)?, geometry.points(), geometry.coordinate_count())
    }

    /// Parses state JSON text for `geometry` (see [`StateFile::read_for`]).
    pub fn parse_for(
        file: &Path,
        text: &str,
        geometry: &crate::Geometry,
    ) -> Result<StateFile, InputError> {
        Self::from_document(
            &Document::parse(file, text)?,
            geometry.points(),
            geometry.coordinate_count(),
        )
    }

    /// The inertial parameters of `vehicle` with this file's load on board.
    pub fn parameters(&self, vehicle: InertialParameters) -> InertialParameters {
        match &self.load {
            Some(load) => vehicle.with_load(load),
            None => vehicle,
        }
    }

    /// The whole state of a tree: the vehicle's six coordinates and rates, then the joints'.
    pub fn tree_state(&self) -> TreeState {
        let coordinates = self.state.coordinates.iter().chain(&self.joint_coordinates);
        let rates = self.state.rates.iter().chain(&self.joint_rates);
        TreeState {
            coordinates: DVector::from_iterator(
                6 + self.joint_coordinates.len(),
                coordinates.copied(),
            ),
            rates: DVector::from_iterator(6 + self.joint_rates.len(), rates.copied()),
        }
    }

    fn from_document(
        doc: &Document,
        points: &[crate::Point],
        coordinate_count: usize,
    ) -> Result<StateFile, InputError> {
        doc.refuse_arrays_for_objects(include_str!("../../docs/schemas/state.schema.json"))?;
        let format: StateFileFormat = doc.deserialize()?;
        let top = doc.top();
        for (key, values) in [("Y", &format.coordinates), ("Yd", &format.rates)] {
            let why = if coordinate_count == 6 {
                String::new()
            } else {
                format!(": 6 for the vehicle and {} joint coordinates", coordinate_count - 6)
            };
            let found = values.len();
            if found < coordinate_count {
                return Err(top
                    .child(key)
                    .error(format!("expected {coordinate_count} elements{why}, found {found}")));
            }
            if found > coordinate_count {
                let expected = if coordinate_count == 6 {
                    String::new()
                } else {
                    format!("; expected {coordinate_count}{why}")
                };
                return Err(top
                    .child(key)
                    .error(format!("too many elements (found {found}{expected})")));
            }
        }
        let load = format.load.as_ref().map(|l| l.check(&top.child("load"))).transpose()?;
        let mut forces = vec![Vector3::zeros(); points.len()];
        for (name, force) in &format.forces {
            let index = points.iter().position(|p| &p.name == name).ok_or_else(|| {
                top.child("forces").child(name).error(format!(
                    "force given for point `{name}`, which the geometry does not have"
                ))
            })?;
            forces[index] = Vector3::from(*force);
        }
        let g0 = match format.g0 {
            None => STANDARD_GRAVITY,
            Some(g0) => top.child("g0").non_negative(g0)?,
        };
        let state = State {
            coordinates: Vector6::from_fn(|i, _| format.coordinates[i]),
            rates: Vector6::from_fn(|i, _| format.rates[i]),
        };
        Ok(StateFile {
            state,
            joint_coordinates: format.coordinates[6..].to_vec(),
            joint_rates: format.rates[6..].to_vec(),
            load,
            forces,
            g0,
        })
    }
}

/// Evaluates an engine at a state file's state and builds the JSON that `maglev dynamics`
/// prints (docs/formats.md): `mass_matrix`, `gyroscopic`, `generalized_forces`, `points`.
pub fn dynamics_json(
    engine: &dyn VehicleDynamics,
    vehicle: InertialParameters,
    input: &StateFile,
) -> Value {
    let parameters = input.parameters(vehicle);
    let mut eq = Equations::default();
    engine.equations(&parameters, &input.state, &input.forces, input.g0, &mut eq);
    let mut kin = vec![PointKinematics::default(); engine.points().len()];
    engine.point_kinematics(&input.state, &mut kin);
    let rows: Vec<Vec<f64>> =
        (0..6).map(|i| (0..6).map(|j| eq.mass_matrix[(i, j)]).collect()).collect();
    output_json(
        rows,
        eq.gyroscopic.as_slice(),
        eq.generalized_forces.as_slice(),
        engine.points(),
        &kin,
    )
}

/// As [`dynamics_json`] for a tree: M is (6 + n) x (6 + n), k and g have 6 + n entries.
/// `input` must have the tree's number of coordinates ([`StateFile::read_for`]); panics
/// otherwise.
pub fn tree_dynamics_json(
    engine: &dyn MultibodyDynamics,
    vehicle: InertialParameters,
    input: &StateFile,
) -> Value {
    let parameters = input.parameters(vehicle);
    let state = input.tree_state();
    let eq = engine.evaluate(&parameters, &state, &input.forces, input.g0);
    let mut kin = vec![PointKinematics::default(); engine.points().len()];
    engine.point_kinematics(&state, &mut kin);
    let n = engine.coordinate_count();
    let rows: Vec<Vec<f64>> =
        (0..n).map(|i| (0..n).map(|j| eq.mass_matrix[(i, j)]).collect()).collect();
    output_json(
        rows,
        eq.gyroscopic.as_slice(),
        eq.generalized_forces.as_slice(),
        engine.points(),
        &kin,
    )
}

/// The JSON of `maglev dynamics` from its parts.
fn output_json(
    mass_matrix: Vec<Vec<f64>>,
    gyroscopic: &[f64],
    generalized_forces: &[f64],
    points: &[crate::Point],
    kinematics: &[PointKinematics],
) -> Value {
    let mut by_name = serde_json::Map::new();
    for (p, k) in points.iter().zip(kinematics) {
        by_name.insert(
            p.name.clone(),
            json!({
                "position": k.position.as_slice(),
                "velocity": k.velocity.as_slice(),
            }),
        );
    }
    json!({
        "mass_matrix": mass_matrix,
        "gyroscopic": gyroscopic,
        "generalized_forces": generalized_forces,
        "points": by_name,
    })
}
