//! `maglev dynamics`: M, k, g and point kinematics at one state (docs/formats.md).

use std::path::Path;

use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{dynamics_json, StateFile};
use maglev_dynamics::{Geometry, InertialParameters, VehicleDynamics};

use super::{CliError, EngineChoice};

pub fn run(
    geometry_path: &Path,
    state_path: &Path,
    engine: Option<EngineChoice>,
) -> Result<(), CliError> {
    let geometry = Geometry::read(geometry_path)?;
    let generated = maglev_dynamics::generated_engine(&geometry);
    let engine: Box<dyn VehicleDynamics> = match (engine, generated) {
        (None | Some(EngineChoice::Generated), Some(engine)) => engine,
        (Some(EngineChoice::Generated), None) => {
            return Err(CliError(format!(
                "{}: the generated engine was built for the geometries {:?} only, and this \
                 geometry (`{}`) is not one of them; use --engine tape (any geometry, no \
                 rebuild) or generate code for it with `maglev codegen`",
                geometry_path.display(),
                maglev_dynamics::GENERATED_GEOMETRIES,
                geometry.name
            )))
        }
        (None, None) => {
            eprintln!(
                "maglev: {}: no code was generated for geometry `{}`; using the tape engine",
                geometry_path.display(),
                geometry.name
            );
            Box::new(TapeDynamics::new(&geometry)?)
        }
        (Some(EngineChoice::Tape), _) => Box::new(TapeDynamics::new(&geometry)?),
        (Some(EngineChoice::Reference), _) => Box::new(ReferenceDynamics::new(&geometry)),
    };
    let input = StateFile::read(state_path, &geometry.points)?;
    let json = dynamics_json(engine.as_ref(), InertialParameters::of_geometry(&geometry), &input);
    super::print_stdout(&maglev_report::pretty_json(&json))?;
    Ok(())
}
