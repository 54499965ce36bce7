//! A vehicle of one's own: the six-head carrier of `vehicle.json`, whose equations of motion
//! `build.rs` generates at build time with `codegen::generate_vehicle`, simulated with
//! `maglev-sim` on that generated engine. Nothing here depends on what kind of vehicle the
//! file describes: write a tree of bodies into `vehicle.json` (a carriage on sprung magnet
//! modules, say) and the same code builds and runs it.
//!
//! - [`Carrier`]: the generated engine (rebuilt whenever `vehicle.json` changes), a
//!   `VehicleDynamics` for a single body or a `MultibodyDynamics` for a tree; either converts
//!   into a [`DynamicsEngine`];
//! - [`geometry`]: the geometry it was generated from (mass and inertia are read from it at
//!   run time, as every engine takes them as inputs);
//! - [`dynamics`]: what `maglev dynamics` prints for a state file, from the generated engine;
//! - [`simulate`] and [`summary`]: a scenario run on [`Carrier`], and its per-magnet summary.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

use std::path::Path;

use maglev_dynamics::{DynamicsEngine, Geometry, InertialParameters, StateFile};
use maglev_sim::{RecordedRun, Scenario, Simulation};
use serde_json::{json, Value};

mod generated {
    include!(concat!(env!("OUT_DIR"), "/vehicle.rs"));
}

pub use generated::Carrier;

/// Path of the geometry file the dynamics were generated from.
pub const GEOMETRY_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/vehicle.json");

/// The text of the geometry file, as it was at build time.
const GEOMETRY_TEXT: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/vehicle.json"));

/// The geometry [`Carrier`] was generated from (the build-time copy of `vehicle.json`, so the
/// binary does not depend on the file afterwards).
pub fn geometry() -> Geometry {
    let g = Geometry::parse(Path::new(GEOMETRY_FILE), GEOMETRY_TEXT)
        .expect("vehicle.json was valid when the dynamics were generated from it");
    assert!(Carrier::was_generated_from(&g), "vehicle.json and the generated code differ");
    g
}

/// M, k, g and the point kinematics at the state in `state_file`, as the JSON value that
/// `maglev dynamics --geometry vehicle.json --state STATE` prints, from the generated engine.
pub fn dynamics(state_file: &Path) -> Result<Value, String> {
    let engine = DynamicsEngine::from(Carrier::new());
    let geometry = geometry();
    let input = StateFile::read_for(state_file, &geometry).map_err(|e| e.to_string())?;
    Ok(engine.dynamics_json(InertialParameters::of_geometry(&geometry), &input))
}

/// Reads a scenario and runs it on the generated engine. The scenario's geometry must have
/// the points of `vehicle.json` (its mass and inertia are used); its `engine` field is
/// ignored.
pub fn simulate(scenario_file: &Path) -> Result<(Scenario, RecordedRun), String> {
    let scenario = Scenario::read(scenario_file).map_err(|e| e.to_string())?;
    let sim = Simulation::with_engine(&scenario, Carrier::new()).map_err(|e| e.to_string())?;
    let run = sim.run_in_memory().map_err(|e| e.to_string())?;
    Ok((scenario, run))
}

/// The summary of a run: `maglev run`'s `summary.json` (per magnet: extreme gaps, overshoot,
/// settling times, peaks) with each magnet's final air gap \[m\] and current \[A\] added, and
/// the number of heads that end within the settling band of the set point.
pub fn summary(scenario: &Scenario, run: &RecordedRun) -> Value {
    let (output, record) = (&run.output, &run.record);
    let mut s = maglev_report::summary(scenario, output);
    let set_point = scenario.controller().set_point;
    let turns = scenario.magnet().model().turns();
    let last = |column: &str| record.column(column).and_then(|v| v.last().copied());
    let mut at_set_point = 0;
    for name in &output.heads {
        let gap = last(&format!("air_gap.{name}"));
        let current = last(&format!("current_linkage.{name}")).map(|theta| theta / turns);
        if gap.is_some_and(|g| (g - set_point).abs() <= maglev_report::SETTLING_BAND) {
            at_set_point += 1;
        }
        let entry = &mut s["magnets"][name.as_str()];
        entry["final_air_gap"] = json!(gap);
        entry["final_current"] = json!(current);
    }
    s["heads"] = json!(output.heads.len());
    s["heads_at_set_point"] = json!(at_set_point);
    s
}
