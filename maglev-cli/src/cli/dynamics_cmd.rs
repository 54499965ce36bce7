//! `maglev dynamics`: M, k, g and point kinematics at one state (docs/formats.md).

use std::path::Path;

use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{dynamics_json, tree_dynamics_json, StateFile, TreeDynamics};
use maglev_dynamics::{Geometry, InertialParameters, VehicleDynamics};

use super::{CliError, EngineChoice};

pub fn run(
    geometry_path: &Path,
    state_path: &Path,
    engine: Option<EngineChoice>,
) -> Result<(), CliError> {
    let geometry = Geometry::read(geometry_path)?;
    if geometry.is_multibody() {
        return run_tree(geometry_path, &geometry, state_path, engine);
    }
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

/// A geometry with bodies: only the hand-written recursive engine handles trees so far.
fn run_tree(
    geometry_path: &Path,
    geometry: &Geometry,
    state_path: &Path,
    engine: Option<EngineChoice>,
) -> Result<(), CliError> {
    match engine {
        Some(EngineChoice::Reference) => {}
        None => eprintln!(
            "maglev: {}: geometry `{}` has bodies besides the vehicle; using the reference \
             engine (the only one that handles trees so far)",
            geometry_path.display(),
            geometry.name
        ),
        Some(choice @ (EngineChoice::Generated | EngineChoice::Tape)) => {
            let name = if choice == EngineChoice::Tape { "tape" } else { "generated" };
            return Err(CliError(format!(
                "{}: geometry `{}` has {} bodies besides the vehicle, and the {name} engine \
                 handles a single rigid body only; so far only the reference engine handles \
                 trees (--engine reference)",
                geometry_path.display(),
                geometry.name,
                geometry.bodies.len()
            )));
        }
    }
    let input = StateFile::read_for(state_path, geometry)?;
    let engine = TreeDynamics::new(geometry);
    let json = tree_dynamics_json(&engine, InertialParameters::of_geometry(geometry), &input);
    super::print_stdout(&maglev_report::pretty_json(&json))?;
    Ok(())
}
