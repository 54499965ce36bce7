//! The state file of `maglev dynamics` (docs/formats.md)
//! and the JSON the command prints.

use std::collections::BTreeMap;
use std::path::Path;

use maglev_geometry::{Document, Field, InputError, STANDARD_GRAVITY};
use nalgebra::{Matrix3, Vector3, Vector6};
use serde_json::{json, Value};

use crate::{Equations, InertialParameters, Load, PointKinematics, State, VehicleDynamics};

/// Everything a state file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct StateFile {
    /// Coordinates and rates.
    pub state: State,
    /// The load, if any.
    pub load: Option<Load>,
    /// Body-frame force per point, in the geometry's point order (zero where not given) \[N\].
    pub forces: Vec<Vector3<f64>>,
    /// Gravitational acceleration g0 \[m/s^2\].
    pub g0: f64,
}

/// The state file as written (docs/formats.md).
#[derive(Debug, Clone, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct StateFileFormat {
    /// Coordinates Y = (x, y, z \[m\], alpha, beta, gamma \[rad\]).
    #[serde(rename = "Y")]
    pub coordinates: [f64; 6],
    /// Rates Yd = (x', y', z' \[m/s\], alpha', beta', gamma' \[rad/s\]).
    #[serde(rename = "Yd")]
    pub rates: [f64; 6],
    /// A load on board.
    #[serde(default)]
    pub load: Option<LoadFormat>,
    /// Body-frame force \[N\] per point, by point name; points not named get none.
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
    /// Reads a state file; `points` are the geometry's point names (forces for any other
    /// name are an error).
    pub fn read(path: &Path, points: &[crate::Point]) -> Result<StateFile, InputError> {
        Self::from_document(&Document::read(path)?, points)
    }

    /// Parses state JSON text; `file` names it in errors.
    pub fn parse(
        file: &Path,
        text: &str,
        points: &[crate::Point],
    ) -> Result<StateFile, InputError> {
        Self::from_document(&Document::parse(file, text)?, points)
    }

    fn from_document(doc: &Document, points: &[crate::Point]) -> Result<StateFile, InputError> {
        doc.refuse_arrays_for_objects(include_str!("../../docs/schemas/state.schema.json"))?;
        let format: StateFileFormat = doc.deserialize()?;
        let top = doc.top();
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
            coordinates: Vector6::from(format.coordinates),
            rates: Vector6::from(format.rates),
        };
        Ok(StateFile { state, load, forces, g0 })
    }
}

/// Evaluates an engine at a state file's state and builds the JSON that `maglev dynamics`
/// prints (docs/formats.md): `mass_matrix`, `gyroscopic`, `generalized_forces`, `points`.
pub fn dynamics_json(
    engine: &dyn VehicleDynamics,
    vehicle: InertialParameters,
    input: &StateFile,
) -> Value {
    let parameters = match &input.load {
        Some(load) => vehicle.with_load(load),
        None => vehicle,
    };
    let mut eq = Equations::default();
    engine.equations(&parameters, &input.state, &input.forces, input.g0, &mut eq);
    let mut kin = vec![PointKinematics::default(); engine.points().len()];
    engine.point_kinematics(&input.state, &mut kin);
    let rows: Vec<Vec<f64>> =
        (0..6).map(|i| (0..6).map(|j| eq.mass_matrix[(i, j)]).collect()).collect();
    let mut points = serde_json::Map::new();
    for (p, k) in engine.points().iter().zip(&kin) {
        points.insert(
            p.name.clone(),
            json!({
                "position": k.position.as_slice(),
                "velocity": k.velocity.as_slice(),
            }),
        );
    }
    json!({
        "mass_matrix": rows,
        "gyroscopic": eq.gyroscopic.as_slice(),
        "generalized_forces": eq.generalized_forces.as_slice(),
        "points": points,
    })
}
