//! Runs in which the vehicle fails say so: the paper's straight ride, changed so that the
//! vehicle cannot do its job, reports the limit it broke (and the unchanged ride reports none:
//! `straight_ride.rs`).

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::{run, RunOutput, Scenario, ViolationKind};

/// The straight ride with `edit` applied to its JSON (paths stay relative to `scenarios/`).
fn ride_with(edit: impl FnOnce(&mut serde_json::Value)) -> RunOutput {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut json);
    let doc = Document::parse(&path, &json.to_string()).unwrap();
    let scenario = Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&scenario, &mut |_| {}).unwrap();
    assert!(out.error.is_none(), "{:?}", out.error);
    out
}

fn kinds(out: &RunOutput) -> Vec<(ViolationKind, Option<String>)> {
    out.violations.iter().map(|v| (v.kind, v.point.clone())).collect()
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
            .violations
            .iter()
            .find(|v| v.kind == ViolationKind::NoLiftOff && v.point.as_deref() == Some(head))
            .unwrap_or_else(|| panic!("{head}: {:?}", kinds(&out)));
        // Reported one lift-off time after levitation was switched on, still on the stop.
        assert_eq!(v.first_time, 1.0 + maglev_sim::LIFT_OFF_TIME);
        assert!(v.worst_value >= 4.0e-3, "{v}");
    }
    // The amplifiers sat at their limit trying.
    assert!(out.violations.iter().any(|v| v.kind == ViolationKind::AmplifierLimit));
}

#[test]
fn poles_too_fast_for_the_sampled_controller_let_the_gaps_hit_the_stops() {
    let out = ride_with(|s| {
        s["controller"]["poles"] = serde_json::json!([-600, -1200, -1500, -2500]);
        s["timeline"] = serde_json::json!([{ "time": 1.0, "event": "levitation_on" }]);
        s["duration"] = serde_json::json!(2.0);
    });
    assert!(
        out.violations.iter().any(|v| v.kind == ViolationKind::StopContact),
        "{:?}",
        kinds(&out)
    );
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
        .violations
        .iter()
        .find(|v| v.kind == ViolationKind::OffGuideway)
        .unwrap_or_else(|| panic!("{:?}", kinds(&out)));
    assert!(off.worst_value > off.limit, "{off}");
    assert!(out.violations.iter().any(|v| v.kind == ViolationKind::LateralOffset));
}
