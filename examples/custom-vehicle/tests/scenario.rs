//! `scenario.json` on the generated engine: the six heads lift off the stops to the set point
//! and hold it under the load.

use std::path::Path;
use std::process::Command;

use maglev_report::SETTLING_BAND;

const SCENARIO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenario.json");
const HEADS: [&str; 6] = [
    "magnet_front_left",
    "magnet_front_right",
    "magnet_middle_left",
    "magnet_middle_right",
    "magnet_rear_left",
    "magnet_rear_right",
];

#[test]
fn all_six_heads_lift_off_to_the_set_point() {
    let (scenario, out) = custom_vehicle::simulate(Path::new(SCENARIO)).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    assert_eq!(out.output.engine.name(), "custom");
    assert_eq!(out.output.heads, HEADS);
    let set_point = scenario.controller().set_point;
    let lift_off = 0.2;
    let time = out.record.column("time").unwrap();
    assert_eq!(time.last().copied(), Some(scenario.duration()));
    for head in HEADS {
        let gap = out.record.column(&format!("air_gap.{head}")).unwrap();
        let current = out.record.column(&format!("current_linkage.{head}")).unwrap();
        let samples = time.iter().zip(gap.iter().zip(&current));
        for (&t, (&g, &theta)) in samples {
            if t < lift_off {
                // On the lower stops (4 mm) with the coil off: only the settling on the stops
                // induces a little current.
                assert!((g - 4.0e-3).abs() < 50e-6, "{head}: gap {g} m at {t} s");
                assert!(theta.abs() < 0.1, "{head}: current linkage {theta} A at {t} s");
            } else {
                // Never closer to the rail than the set point (up to sensor noise), never
                // lower than the stops.
                assert!(g > set_point - 5e-6 && g < 4.1e-3, "{head}: gap {g} m at {t} s");
            }
        }
        // Levitating before the load, and again at the end with the load on.
        for (from, to) in [(0.9, 1.0), (1.9, 2.0 + 1e-9)] {
            let window: Vec<f64> = time
                .iter()
                .zip(&gap)
                .filter(|(&t, _)| t >= from && t < to)
                .map(|(_, &g)| g)
                .collect();
            assert!(!window.is_empty());
            for g in window {
                assert!((g - set_point).abs() < SETTLING_BAND, "{head}: {g} m in [{from}, {to}) s");
            }
        }
    }
    let summary = custom_vehicle::summary(&scenario, &out);
    assert_eq!(summary["heads"], 6);
    assert_eq!(summary["heads_at_set_point"], 6);
    assert_eq!(summary["completed"], true);
}

#[test]
fn binary_prints_the_summary_of_the_run() {
    let out = Command::new(env!("CARGO_BIN_EXE_custom-vehicle"))
        .args(["--scenario", SCENARIO])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["geometry"], "six-head-carrier");
    assert_eq!(summary["engine"], "custom");
    assert_eq!(summary["heads_at_set_point"], 6);
    let magnets = summary["magnets"].as_object().unwrap();
    assert_eq!(magnets.keys().collect::<Vec<_>>(), HEADS);
    for (name, m) in magnets {
        let gap = m["final_air_gap"].as_f64().unwrap();
        assert!((gap - 2.5e-3).abs() < SETTLING_BAND, "{name}: final gap {gap} m");
    }
}

#[test]
fn a_scenario_for_another_geometry_is_refused() {
    let dir = std::env::temp_dir().join(format!("custom-vehicle-refused-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let conveyor = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../geometry/conveyor.json");
    let scenario = dir.join("scenario.json");
    let text = std::fs::read_to_string(SCENARIO).unwrap().replace(
        "\"vehicle.json\"",
        &serde_json::Value::from(conveyor.to_str().unwrap()).to_string(),
    );
    std::fs::write(&scenario, text).unwrap();
    let error = custom_vehicle::simulate(&scenario).unwrap_err();
    std::fs::remove_dir_all(&dir).unwrap();
    for part in ["six-head-carrier", "conveyor.json", "magnet_front_left", "[0.7, 0.5, -0.08]"] {
        assert!(error.contains(part), "`{part}` not in: {error}");
    }
}
