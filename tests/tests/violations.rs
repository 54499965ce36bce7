//! Runs in which the vehicle fails say so: the paper's straight ride, changed so that the
//! vehicle cannot do its job, reports the limit it broke (and the unchanged ride reports none:
//! `straight_ride.rs`).

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::{run, RecordedRun, Scenario, ViolationKind};

/// The straight ride with `edit` applied to its JSON (paths stay relative to `scenarios/`).
fn ride_with(edit: impl FnOnce(&mut serde_json::Value)) -> RecordedRun {
    let scenario = scenario_with(edit);
    let out = run(&scenario).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    out
}

fn kinds(out: &RecordedRun) -> Vec<(ViolationKind, Option<String>)> {
    out.output.violations.iter().map(|v| (v.kind, v.point.clone())).collect()
}

#[test]
fn a_load_the_vehicle_cannot_lift_is_a_lift_off_that_never_happens() {
    let out = ride_with(|s| {
        s["start"]["load"] = serde_json::json!({ "mass": 400.0, "position": [0.0, 0.0, 0.25] });
        s["timeline"] = serde_json::json!([{ "time": 1.0, "event": "levitation_on" }]);
        s["duration"] = serde_json::json!(2.5);
    });
    for head in ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"]
    {
        let v = out
            .output
            .violations
            .iter()
            .find(|v| v.kind == ViolationKind::NoLiftOff && v.point.as_deref() == Some(head))
            .unwrap_or_else(|| panic!("{head}: {:?}", kinds(&out)));
        // Reported one lift-off time after levitation was switched on, still on the stop.
        assert_eq!(v.first_time, 1.0 + maglev_sim::LIFT_OFF_TIME);
        assert!(v.worst_value >= 4.0e-3, "{v}");
    }
    // The amplifiers sat at their limit trying.
    assert!(out.output.violations.iter().any(|v| v.kind == ViolationKind::AmplifierLimit));
}

/// The straight ride's JSON with `edit` applied, as a scenario.
fn scenario_with(edit: impl FnOnce(&mut serde_json::Value)) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut json);
    let doc = Document::parse(&path, &json.to_string()).unwrap();
    Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn poles_too_fast_for_the_sampled_controller_let_the_gaps_hit_the_stops() {
    // Ten times the default poles: the sampled loop is stable, so the run is not refused, but
    // it decays at 44 rad/s instead of 600 and rings at 2300 rad/s; the gains (3e8 V/m) put
    // the amplifier at its limit, and the gaps hit both stops. The design says so in advance.
    let out = ride_with(|s| {
        s["controller"]["poles"] = serde_json::json!([-600, -1200, -1500, -2500]);
        s["timeline"] = serde_json::json!([{ "time": 1.0, "event": "levitation_on" }]);
        s["duration"] = serde_json::json!(2.0);
    });
    let sampled = out.output.design.sampled_loop.as_ref().unwrap();
    assert!(sampled.is_stable() && !sampled.realises(&out.output.design.requested_poles));
    let warning = out.output.design.sampled_loop_warning().unwrap();
    assert!(warning.contains("does not realise these poles"), "{warning}");
    for stop in [4.0e-3, 1.5e-3] {
        assert!(
            out.output
                .violations
                .iter()
                .any(|v| v.kind == ViolationKind::StopContact && v.limit == stop),
            "no contact with the stop at {stop} m: {:?}",
            kinds(&out)
        );
    }
}

#[test]
fn poles_the_sampled_controller_cannot_realise_are_refused_before_the_run() {
    // Twelve times the default poles: the sampled loop is unstable; the run does not start.
    let scenario = scenario_with(|s| {
        s["controller"]["poles"] = serde_json::json!([-720, -1440, -1800, -3000]);
    });
    // Refused in the set-up: no row is computed.
    let err = run(&scenario).unwrap_err().to_string();
    assert!(
        err.starts_with("field `controller.poles`: sampled loop unstable: |z| = 1.05"),
        "{err}"
    );
    assert!(err.contains("slow them below about"), "{err}");
    // The same poles at four times the sample rate (and a DT1 four times as fast) are fine.
    let scenario = scenario_with(|s| {
        s["controller"]["poles"] = serde_json::json!([-720, -1440, -1800, -3000]);
        s["controller"]["sample_frequency"] = serde_json::json!(20000);
        s["controller"]["derivative_time"] = serde_json::json!(0.125e-3);
    });
    let d = maglev_sim::controller_design(&scenario).unwrap();
    assert!(d.sampled_loop.unwrap().is_stable());
}

#[test]
fn a_vehicle_driven_past_the_end_of_the_guideway_leaves_it() {
    let out = ride_with(|s| {
        s["guideway"] = serde_json::json!({ "entry_length": 3.0, "exit_length": 1.0 });
        s["start"] = serde_json::json!({ "position": [-2.5, 2.5], "levitating": true });
        s["timeline"] = serde_json::json!([
            { "time": 0.1, "event": "accelerate", "acceleration": 1.0, "until_speed": 2.0 }
        ]);
        s["duration"] = serde_json::json!(6.0);
    });
    let off = out
        .output
        .violations
        .iter()
        .find(|v| v.kind == ViolationKind::OffGuideway)
        .unwrap_or_else(|| panic!("{:?}", kinds(&out)));
    assert!(off.worst_value > off.limit, "{off}");
    assert!(out.output.violations.iter().any(|v| v.kind == ViolationKind::LateralOffset));
}

/// One definition of levitating: summary.json's gaps while levitating are the study metrics'
/// (from the first row within 20 µm of the set point on), not from the moment levitation is
/// switched on, when the head still rests on its lower stop.
#[test]
fn the_summary_and_the_metrics_share_one_definition_of_levitating() {
    let out = ride_with(|_| {});
    let metrics = &out.output.metrics;
    let value = |name: &str| metrics.values[metrics.names.iter().position(|n| n == name).unwrap()];
    let time = out.record.column("time").unwrap();
    for head in &out.output.air_gaps.heads {
        let (min, max) = head.levitating_air_gap.expect("the head levitated");
        assert_eq!(min, value(&format!("min_air_gap.{}", head.name)), "{}", head.name);
        assert_eq!(max, value(&format!("max_air_gap.{}", head.name)), "{}", head.name);
        // Independently of either: from the first row within the band on, the extremes of the
        // recorded gaps (the ride never switches levitation off).
        let gaps = out.record.column(&format!("air_gap.{}", head.name)).unwrap();
        let first = gaps.iter().position(|g| (g - 0.0025).abs() <= 20e-6).unwrap();
        assert!(time[first] >= 1.0, "levitation is switched on at 1 s");
        let held = &gaps[first..];
        assert_eq!(max, held.iter().cloned().fold(f64::NEG_INFINITY, f64::max), "{}", head.name);
        assert_eq!(min, held.iter().cloned().fold(f64::INFINITY, f64::min), "{}", head.name);
        assert!(max < 0.003, "{}: {max} is not the stop's 4 mm", head.name);
    }
}
