//! `maglev dynamics`: M, k, g and point kinematics at one state (docs/formats.md).

use std::path::Path;

use maglev_dynamics::MultibodyDynamics;
use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{dynamics_json, tree_dynamics_json, StateFile, TreeDynamics, TreeTape};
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
                geometry.name()
            )))
        }
        (None, None) => {
            super::eprint_line(&format!(
                "maglev: {}: no code was generated for geometry `{}`; using the tape engine",
                geometry_path.display(),
                geometry.name()
            ));
            Box::new(TapeDynamics::new(&geometry)?)
        }
        (Some(EngineChoice::Tape), _) => Box::new(TapeDynamics::new(&geometry)?),
        (Some(EngineChoice::Compiled), _) => Box::new(
            TapeDynamics::compiled(&geometry).map_err(|e| compile_error(geometry_path, e))?,
        ),
        (Some(EngineChoice::Reference), _) => Box::new(ReferenceDynamics::new(&geometry)),
    };
    let input = StateFile::read(state_path, geometry.points())?;
    let json = dynamics_json(engine.as_ref(), InertialParameters::of_geometry(&geometry), &input);
    // JSON has no infinity or NaN (serde_json writes them as null): a state, load or force so
    // large that a term overflows is refused rather than printed as nulls.
    if let Some(field) = first_null(&json, String::new()) {
        return Err(CliError(format!(
            "{}: `{field}` of the dynamics at this state is beyond the range of 64-bit floats (a \
             value of the state file or the geometry is far out of range)",
            state_path.display()
        )));
    }
    super::print_stdout(&maglev_report::pretty_json(&json))?;
    Ok(())
}

/// `--engine compiled` that could not compile `geometry_path`'s programs.
fn compile_error(geometry_path: &Path, e: maglev_dynamics::CompileError) -> CliError {
    let hint = match e {
        maglev_dynamics::CompileError::Compiler(_) => {
            "; --engine tape interprets the same equations"
        }
        maglev_dynamics::CompileError::Derivation(_) => "",
    };
    CliError(format!("{}: --engine compiled: {e}{hint}", geometry_path.display()))
}

/// The path (`gyroscopic[2]`) of the first null in `value`, where a number was not finite.
fn first_null(value: &serde_json::Value, path: String) -> Option<String> {
    use serde_json::Value;
    match value {
        Value::Null => Some(path),
        Value::Array(items) => {
            items.iter().enumerate().find_map(|(i, v)| first_null(v, format!("{path}[{i}]")))
        }
        Value::Object(map) => map.iter().find_map(|(k, v)| {
            first_null(v, if path.is_empty() { k.clone() } else { format!("{path}.{k}") })
        }),
        _ => None,
    }
}

/// A geometry with bodies: the generated engine if code was generated for it, else the tape
/// engine for trees; `reference` is the hand-written recursive engine.
fn run_tree(
    geometry_path: &Path,
    geometry: &Geometry,
    state_path: &Path,
    engine: Option<EngineChoice>,
) -> Result<(), CliError> {
    let generated = maglev_dynamics::generated_tree_engine(geometry);
    let engine: Box<dyn MultibodyDynamics> = match (engine, generated) {
        (None | Some(EngineChoice::Generated), Some(engine)) => engine,
        (Some(EngineChoice::Generated), None) => {
            return Err(CliError(format!(
                "{}: the generated engine was built for the geometries {:?} only, and this \
                 geometry (`{}`) is not one of them; use --engine tape (any tree, no rebuild) \
                 or generate code for it with `maglev codegen`",
                geometry_path.display(),
                maglev_dynamics::GENERATED_GEOMETRIES,
                geometry.name()
            )))
        }
        (None, None) => {
            super::eprint_line(&format!(
                "maglev: {}: no code was generated for geometry `{}`; using the tape engine",
                geometry_path.display(),
                geometry.name()
            ));
            Box::new(TreeTape::new(geometry)?)
        }
        (Some(EngineChoice::Tape), _) => Box::new(TreeTape::new(geometry)?),
        (Some(EngineChoice::Compiled), _) => {
            Box::new(TreeTape::compiled(geometry).map_err(|e| compile_error(geometry_path, e))?)
        }
        (Some(EngineChoice::Reference), _) => Box::new(TreeDynamics::new(geometry)),
    };
    let input = StateFile::read_for(state_path, geometry)?;
    let json =
        tree_dynamics_json(engine.as_ref(), InertialParameters::of_geometry(geometry), &input);
    if let Some(field) = first_null(&json, String::new()) {
        return Err(CliError(format!(
            "{}: `{field}` of the dynamics at this state is beyond the range of 64-bit floats (a \
             value of the state file or the geometry is far out of range)",
            state_path.display()
        )));
    }
    super::print_stdout(&maglev_report::pretty_json(&json))?;
    Ok(())
}
