//! A run that leaves its model's valid range stops with the time and the cause and still
//! writes what it had; bad scenario files are rejected with file, field and reason.

mod common;

use common::{maglev, root, straight_ride_json, temp_dir};
use maglev_plant::{magnet::default_table, magnet::OutOfRangePolicy};

#[test]
fn leaving_the_table_stops_the_run_and_keeps_the_data() {
    // The hybrid magnet's permanent magnet alone lifts a little more than the vehicle's
    // weight: with levitation switched off the vehicle climbs toward the rails; the upper
    // stop is set below the table's smallest gap (0.5 mm), whose policy is "error".
    let dir = temp_dir("range");
    let mut table = default_table();
    table.set_out_of_range(OutOfRangePolicy::Error);
    let table_path = dir.join("table.json");
    table.write_json(&table_path).unwrap();
    let scenario = format!(
        r#"{{
        "geometry": "{}",
        "magnet": {{ "model": "hybrid", "table": "{}" }},
        "stops": {{ "upper_gap": 0.0003, "lower_gap": 0.004 }},
        "guideway": {{ "entry_length": 10.0 }},
        "start": {{ "position": [-6.0, 2.5], "levitating": true }},
        "timeline": [ {{ "time": 0.1, "event": "levitation_off" }} ],
        "duration": 2.0, "figures": "none"
    }}"#,
        root().join("geometry/conveyor.json").display(),
        table_path.display()
    );
    let scenario_path = dir.join("climb.json");
    std::fs::write(&scenario_path, scenario).unwrap();
    let out_dir = dir.join("out");
    let (code, _, stderr) =
        maglev(&["run", scenario_path.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("simulation stopped at t = "), "{stderr}");
    assert!(stderr.contains("valid range") && stderr.contains("air_gap"), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["completed"], false);
    let stopped = summary["stopped"]["time"].as_f64().unwrap();
    assert!(stopped > 0.1 && stopped < 2.0, "stopped at {stopped}");
    let csv = std::fs::read_to_string(out_dir.join("timeseries.csv")).unwrap();
    let last: f64 = csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert!(last > 0.1 && last <= stopped, "CSV ends at {last} s, run stopped at {stopped} s");
}

#[test]
fn bad_scenarios_name_file_field_and_reason() {
    let dir = temp_dir("bad");
    let geometry = root().join("geometry/conveyor.json");
    let g = geometry.display();
    let cases = [
        (r#"{"duration": 1.0}"#.to_string(), "`geometry`", "missing"),
        (format!(r#"{{"geometry": "{g}"}}"#), "`duration`", "missing"),
        (
            r#"{"geometry": "/nonexistent.json", "duration": 1}"#.to_string(),
            "nonexistent.json",
            "cannot read",
        ),
        (format!(r#"{{"geometry": "{g}", "duration": -1}}"#), "`duration`", "positive"),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "timeline": [{{"time": 0.5, "event": "jump"}}]}}"#
            ),
            "`timeline[0].event`",
            "unknown value `jump`",
        ),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "timeline": [{{"time": 0.5, "event": "load_off"}}, {{"time": 0.2, "event": "load_off"}}]}}"#
            ),
            "`timeline[1].time`",
            "time order",
        ),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "magnet": {{"model": "superconductor"}}}}"#
            ),
            "`magnet.model`",
            "unknown value `superconductor`",
        ),
        (
            format!(r#"{{"geometry": "{g}", "duration": 1, "controller": {{"set_point": 0.01}}}}"#),
            "set_point",
            "between the stops",
        ),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "timeline": [{{"time": 0.5, "event": "set_point", "air_gap": 0.01}}]}}"#
            ),
            "`timeline[0].air_gap`",
            "between the stops",
        ),
        (
            format!(r#"{{"geometry": "{g}", "duration": 1, "output_rate": 3000}}"#),
            "`output_rate`",
            "does not divide the controller's sample rate of 5000 Hz",
        ),
        (
            format!(r#"{{"geometry": "{g}", "duration": 1, "output_rate": 6000}}"#),
            "`output_rate`",
            "does not divide the controller's sample rate of 5000 Hz (rows are written at \
             controller samples); 5000 Hz would",
        ),
        (
            // The nearest rates that divide 5 kHz and read as numbers: 5000/20 and 5000/16,
            // not 5000/17 = 294.11764705882354 Hz.
            format!(r#"{{"geometry": "{g}", "duration": 1, "output_rate": 300}}"#),
            "`output_rate`",
            "; 250 Hz or 312.5 Hz would",
        ),
        (
            format!(r#"{{"geometry": "{g}", "duration": 1e300}}"#),
            "`duration`",
            "more than the limit of 1e9",
        ),
        (
            format!(r#"{{"geometry": "{g}", "duration": 100800}}"#),
            "`duration`",
            "lower `output_rate`",
        ),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "integrator": {{"steps_per_sample": 1000000000}}}}"#
            ),
            "`integrator.steps_per_sample`",
            "must be from 1 to 1000",
        ),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "controller": {{"poles": [-60, -120, -150, -1e300]}}}}"#
            ),
            "`controller.poles[3]`",
            "sampled at 5000 Hz",
        ),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "controller": {{"poles": [-720, -1440, -1800, -3000]}}}}"#
            ),
            "`controller.poles`",
            "sampled loop unstable: |z| = 1.05",
        ),
        (
            format!(r#"{{"geometry": "{g}", "duration": 1, "durration": 2}}"#),
            "`durration`",
            "unknown field `durration` (expected one of: description, geometry, engine, magnet, controller, normal_force, stops, guideway, encoder, start, gravity, timeline, duration, output_rate, seed, integrator, figures, monitor, vehicles); did you mean `duration`?",
        ),
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "controller": {{"poles": [-60, -120, -150, 250]}}}}"#
            ),
            "`controller.poles[3]`",
            "left half-plane",
        ),
    ];
    for (n, (content, field, reason)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad-{n}.json"));
        std::fs::write(&path, content).unwrap();
        let (code, _, stderr) =
            maglev(&["run", path.to_str().unwrap(), "--out", dir.join("o").to_str().unwrap()]);
        assert_eq!(code, 1, "case {n}: {stderr}");
        assert!(stderr.contains(field) && stderr.contains(reason), "case {n}: {stderr}");
        assert!(!stderr.contains("panicked"), "case {n}: {stderr}");
    }
}

/// When several heads fail in one evaluation, the error names the first failure in the order
/// of the equations, head by head (gap, then magnet, then dpsi/dtheta): here the front-left
/// magnet's current linkage is not a number and the front-right head touches its rail.
#[test]
fn several_failing_heads_report_the_first_in_head_order() {
    let scenario = maglev_sim::Scenario::read(&root().join("scenarios/curve-ride.json")).unwrap();
    let mut sim = maglev_sim::Simulation::new(&scenario).unwrap();
    let heads: Vec<String> = sim.plant().heads().iter().map(|h| h.name.clone()).collect();
    assert_eq!(heads[0], "magnet_front_left");
    assert_eq!(heads[1], "magnet_front_right");
    let mut x = sim.state().to_vec();
    // Roll about the body x axis lifts the right side (y < 0) toward its rail.
    x[3] = -0.01;
    let theta = sim.plant().dimension() - heads.len() - 1;
    let gaps_only = sim.plant_mut().observe(0.0, &x).unwrap_err();
    assert!(gaps_only.cause.contains("`magnet_front_right` touches the rail"), "{gaps_only}");
    x[theta] = f64::NAN;
    let both = sim.plant_mut().observe(0.0, &x).unwrap_err();
    assert!(both.cause.contains("`magnet_front_left` left its model's valid range"), "{both}");
}

/// A run that finishes with a vehicle that failed its job exits 3, and its summary says what
/// broke; the paper's straight ride exits 0 with none.
#[test]
fn a_run_in_which_the_vehicle_fails_exits_3_and_lists_the_violations() {
    let dir = temp_dir("violations");
    let path = root().join("scenarios/straight-ride.json");
    let mut s = straight_ride_json();
    s["start"]["load"] = serde_json::json!({ "mass": 400.0, "position": [0.0, 0.0, 0.25] });
    s["timeline"] = serde_json::json!([{ "time": 1.0, "event": "levitation_on" }]);
    s["duration"] = serde_json::json!(2.5);
    s["figures"] = serde_json::json!("none");
    let heavy = dir.join("heavy.json");
    std::fs::write(&heavy, s.to_string()).unwrap();
    let out = dir.join("out");
    let (code, _, stderr) =
        maglev(&["run", heavy.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 3, "{stderr}");
    assert!(stderr.contains("no_lift_off") && stderr.contains("broke"), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "violations");
    let violations = summary["violations"].as_array().unwrap();
    assert!(violations.iter().any(|v| v["kind"] == "no_lift_off"
        && v["point"] == "magnet_front_left"
        && v["first_time"].as_f64() == Some(2.0)));
    // The unchanged ride: exit 0, status completed, no violations.
    let fine = dir.join("fine");
    let (code, _, stderr) =
        maglev(&["run", path.to_str().unwrap(), "--out", fine.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fine.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["violations"], serde_json::json!([]));
}

/// A state that diverges (stops a hundred times stiffer than the default throw the resting
/// vehicle off them, the speed explodes): the run stops with status `stopped`, exit code 1, the
/// `diverged` violation in the summary, one line on stderr, and only rows of numbers in the CSV.
#[test]
fn a_diverging_state_stops_the_run_and_is_reported_as_diverged() {
    let dir = temp_dir("diverged");
    let mut s = straight_ride_json();
    s["stops"] = serde_json::json!({ "stiffness": 1e11, "damping": 0.0 });
    s["figures"] = serde_json::json!("none");
    let scenario = dir.join("stiff.json");
    std::fs::write(&scenario, s.to_string()).unwrap();
    let out = dir.join("out");
    let (code, _, stderr) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 1, "{stderr}");
    // One line says why the run stopped; the violation itself is in the summary.
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("the state diverged: the speed of O"), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "stopped");
    let v = &summary["violations"][0];
    assert_eq!(
        (&v["kind"], &v["point"], &v["limit"]),
        (&"diverged".into(), &serde_json::Value::Null, &100.0.into())
    );
    assert!(v["worst_value"].as_f64().unwrap() > 100.0, "{v}");
    assert_eq!(v["first_time"], summary["stopped"]["time"]);
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let width = lines.next().unwrap().split(',').count();
    for line in lines {
        let fields: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        assert!(fields.len() == width && fields.iter().all(|f| f.is_finite()), "{line}");
    }
}
