//! The state file of `maglev dynamics` (docs/formats.md)
//! and the JSON the command prints.

use std::path::Path;

use maglev_geometry::{Document, InputError, Node, STANDARD_GRAVITY};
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
        let top = doc.top();
        top.only(&["Y", "Yd", "load", "forces", "g0"])?;
        let coordinates = Vector6::from(top.get("Y")?.array::<6>()?);
        let rates = Vector6::from(top.get("Yd")?.array::<6>()?);
        let load = match top.get_opt("load")? {
            None => None,
            Some(node) => {
                node.only(&["mass", "position", "inertia"])?;
                Some(load_fields(&node)?)
            }
        };
        let mut forces = vec![Vector3::zeros(); points.len()];
        if let Some(node) = top.get_opt("forces")? {
            for (name, f) in node.entries()? {
                let index = points.iter().position(|p| p.name == name).ok_or_else(|| {
                    f.error(format!(
                        "force given for point `{name}`, which the geometry does not have"
                    ))
                })?;
                forces[index] = Vector3::from(f.array::<3>()?);
            }
        }
        let g0 = match top.get_opt("g0")? {
            None => STANDARD_GRAVITY,
            Some(node) => node.non_negative()?,
        };
        Ok(StateFile { state: State { coordinates, rates }, load, forces, g0 })
    }
}

/// Reads the fields `mass` \[kg\] (>= 0), `position` \[m\] (body frame) and optional `inertia`
/// \[kg m^2\] (about the load's own centre; all zeros, or symmetric positive definite and
/// physically possible) of a load object; other members are the caller's to check.
pub fn load_fields(node: &Node<'_>) -> Result<Load, InputError> {
    let mass = node.get("mass")?.non_negative()?;
    let position = Vector3::from(node.get("position")?.array::<3>()?);
    let inertia = match node.get_opt("inertia")? {
        None => Matrix3::zeros(),
        Some(inode) => {
            let rows = inode.matrix3()?;
            if rows.iter().flatten().any(|&x| x != 0.0) {
                maglev_geometry::check_inertia(&inode, &rows)?;
            }
            Matrix3::from_fn(|i, j| rows[i][j])
        }
    };
    Ok(Load { mass, position, inertia })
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
