//! A state that diverges stops the run with a `diverged` violation instead of writing rows of
//! numbers that mean nothing: a state (or rate) that is not a number, and a numerical blow-up
//! caught by the bounds of `DivergenceLimits` while its values are still finite.

use std::path::Path;

use maglev_dynamics::{
    Conveyor, Equations, InertialParameters, Point, PointKinematics, State, Vector3,
    VehicleDynamics,
};
use maglev_geometry::Document;
use maglev_sim::{run, DynamicsEngine, RecordedRun, Scenario, Simulation, ViolationKind};

/// The straight ride with `edit` applied to its JSON (paths stay relative to `scenarios/`).
fn straight_ride_with(edit: impl FnOnce(&mut serde_json::Value)) -> Result<Scenario, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut json);
    let doc = Document::parse(&path, &json.to_string()).unwrap();
    Scenario::from_document(&doc).map_err(|e| e.to_string())
}

/// Every recorded value is a number, and the last row is not after the stop.
fn rows_are_numbers_up_to_the_stop(out: &RecordedRun) {
    assert!(!out.record.is_empty());
    for row in out.record.rows() {
        assert!(row.iter().all(|v| !v.is_nan()), "{row:?}");
    }
    let stopped = out.output.error().unwrap().time;
    assert!(out.record.last_row().unwrap()[0] <= stopped);
}

/// The conveyor's dynamics, broken once O has passed x = -5.9 m (what a broken engine, or an
/// overflow, gives): a generalised force that is not a number, or heads that move up at an
/// infinite speed.
struct BrokenAhead(Conveyor, Broken);

#[derive(Clone, Copy, PartialEq)]
enum Broken {
    Force,
    HeadSpeed,
}

impl VehicleDynamics for BrokenAhead {
    fn name(&self) -> &str {
        self.0.name()
    }

    fn points(&self) -> &[Point] {
        self.0.points()
    }

    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut Equations,
    ) {
        self.0.equations(parameters, state, forces, g0, out);
        if self.1 == Broken::Force && state.coordinates[0] > -5.9 {
            out.generalized_forces[0] = f64::NAN;
        }
    }

    fn point_kinematics(&self, state: &State, out: &mut [PointKinematics]) {
        self.0.point_kinematics(state, out);
        if self.1 == Broken::HeadSpeed && state.coordinates[0] > -5.9 {
            for (k, p) in out.iter_mut().zip(self.0.points()) {
                if p.name == "magnet_front_left" {
                    k.velocity.z = f64::INFINITY;
                }
            }
        }
    }
}

/// Levitating, moving at 1 m/s from x = -6 m: the engine breaks after 0.1 s.
fn run_broken(broken: Broken) -> (Scenario, RecordedRun) {
    let scenario = straight_ride_with(|s| {
        s["start"] =
            serde_json::json!({ "position": [-6.0, 2.5], "speed": 1.0, "levitating": true });
        s["timeline"] = serde_json::json!([]);
        s["duration"] = serde_json::json!(0.5);
    })
    .unwrap();
    let engine = DynamicsEngine::rigid(BrokenAhead(Conveyor::new(), broken));
    let out = Simulation::with_engine(&scenario, engine).unwrap().run_in_memory().unwrap();
    (scenario, out)
}

#[test]
fn a_rate_that_is_not_a_number_stops_the_run_as_diverged() {
    let (scenario, out) = run_broken(Broken::Force);
    let error = out.output.error().expect("the run stops");
    assert!(error.cause.contains("the state diverged"), "{error}");
    assert!(error.cause.contains("generalised force is not finite"), "{error}");
    assert!((error.time - 0.1).abs() < 2e-3, "{error}");
    let v = out.output.violations.last().unwrap();
    assert_eq!(v.kind, ViolationKind::Diverged);
    assert_eq!((v.point.as_deref(), v.first_time), (None, error.time));
    assert!(v.worst_value.is_nan() && v.limit == f64::MAX, "{v}");
    assert!(v.to_string().ends_with("(worst not a number, limit: finite)"), "{v}");
    let on_error = error.violation.as_ref().unwrap();
    assert_eq!((on_error.kind, on_error.first_time), (v.kind, v.first_time));
    rows_are_numbers_up_to_the_stop(&out);
    // The summary: stopped, the violation listed (a value that is not a number as null).
    let s = maglev_report::summary(&scenario, &out.output);
    assert_eq!(s["status"], "stopped");
    let listed = s["violations"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(listed["kind"], "diverged");
    assert_eq!(listed["worst_value"], serde_json::Value::Null);
    assert_eq!(listed["limit"].as_f64(), Some(f64::MAX));
    // A head whose speed is infinite makes its coil's current linkage change at an infinite
    // rate (eq. 3): the violation names the head.
    let (_, out) = run_broken(Broken::HeadSpeed);
    let error = out.output.error().expect("the run stops");
    assert!(
        error.cause.contains("the rate of the current linkage of `magnet_front_left`"),
        "{error}"
    );
    let v = out.output.violations.last().unwrap();
    assert_eq!((v.kind, v.point.as_deref()), (ViolationKind::Diverged, Some("magnet_front_left")));
    rows_are_numbers_up_to_the_stop(&out);
}

/// Stops a hundred times stiffer than the default: RK4 with one step per sample is unstable in
/// contact, the resting vehicle is thrown off its stops and its speed explodes within a
/// millisecond. The bound on the speed stops the run while the state still means something.
#[test]
fn a_numerical_blow_up_is_caught_by_the_bound_on_the_speed() {
    let scenario = straight_ride_with(|s| {
        s["stops"] = serde_json::json!({ "stiffness": 1e11, "damping": 0.0 });
        s["figures"] = serde_json::json!("none");
    })
    .unwrap();
    let out = run(&scenario).unwrap();
    let error = out.output.error().expect("the run stops");
    assert!(error.cause.contains("the speed of O") && error.cause.contains("max_speed"), "{error}");
    assert!(error.time < 0.01, "{error}");
    let v = out.output.violations.last().unwrap();
    assert_eq!(v.kind, ViolationKind::Diverged);
    assert_eq!(v.limit, 100.0);
    assert!(v.worst_value > 100.0 && v.worst_value.is_finite(), "{v}");
    rows_are_numbers_up_to_the_stop(&out);
    // The default stops do not blow up (the straight ride's own tests: no violation at all).
    let gentle = straight_ride_with(|s| {
        s["timeline"] = serde_json::json!([{ "time": 0.5, "event": "levitation_on" }]);
        s["duration"] = serde_json::json!(1.2);
    })
    .unwrap();
    let out = run(&gentle).unwrap();
    assert!(
        out.output.error().is_none() && out.output.violations.is_empty(),
        "{:?}",
        out.output.violations
    );
}

#[test]
fn the_bounds_are_the_scenarios() {
    // The ride accelerates at 1 m/s² from 2 s: past 0.5 m/s at 2.5 s.
    let slow =
        straight_ride_with(|s| s["monitor"] = serde_json::json!({ "max_speed": 0.5 })).unwrap();
    let out = run(&slow).unwrap();
    let v = out.output.violations.last().unwrap();
    assert_eq!((v.kind, v.limit), (ViolationKind::Diverged, 0.5));
    assert!((v.first_time - 2.5).abs() < 1e-3, "{v}");
    assert!(v.worst_value > 0.5 && v.worst_value < 0.501, "{v}");
    // The load tilts the vehicle by a few microradians when it comes on board at 1.5 s.
    let stiff =
        straight_ride_with(|s| s["monitor"] = serde_json::json!({ "max_tilt": 1e-9 })).unwrap();
    let out = run(&stiff).unwrap();
    let error = out.output.error().cloned().unwrap();
    assert!(error.cause.contains("max_tilt"), "{error}");
    for (field, value) in [("max_speed", -1.0), ("max_angular_rate", 0.0), ("max_tilt", -0.5)] {
        let e =
            straight_ride_with(|s| s["monitor"] = serde_json::json!({ field: value })).unwrap_err();
        assert!(e.contains(&format!("`monitor.{field}`")) && e.contains("positive"), "{e}");
    }
}
