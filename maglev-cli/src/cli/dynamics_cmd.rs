//! `maglev dynamics`: M, k, g and point kinematics at one state (docs/formats.md).

use std::path::Path;

use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{dynamics_json, StateFile};
use maglev_dynamics::{Geometry, InertialParameters, VehicleDynamics};

use super::{Args, CliError};

pub fn run(args: &Args) -> Result<(), CliError> {
    args.only(&["geometry", "state", "engine"])?;
    let geometry_path = Path::new(args.required("geometry")?);
    let state_path = Path::new(args.required("state")?);
    let geometry = Geometry::read(geometry_path)?;
    let engine: Box<dyn VehicleDynamics> = match args.value("engine").unwrap_or("generated") {
        "generated" => maglev_dynamics::generated_engine(&geometry).ok_or_else(|| {
            CliError::Failed(format!(
                "{}: the generated engine was built for the geometries {:?} only, and this \
                 geometry (`{}`) is not one of them; use --engine tape (any geometry, no \
                 rebuild) or generate code for it with `maglev codegen`",
                geometry_path.display(),
                maglev_dynamics::GENERATED_GEOMETRIES,
                geometry.name
            ))
        })?,
        "tape" => Box::new(TapeDynamics::new(&geometry)?),
        "reference" => Box::new(ReferenceDynamics::new(&geometry)),
        other => {
            return Err(CliError::Usage(format!(
                "unknown engine `{other}` (expected generated, tape or reference)"
            )))
        }
    };
    let input = StateFile::read(state_path, &geometry.points)?;
    let json = dynamics_json(engine.as_ref(), InertialParameters::of_geometry(&geometry), &input);
    super::print_stdout(&maglev_report::pretty_json(&json))?;
    Ok(())
}
