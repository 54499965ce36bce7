//! The integrator on a smooth levitation scenario: RK4 converges at fourth order, and RK4
//! agrees with the adaptive Dormand-Prince method.

use std::path::Path;

use maglev_sim::run;
use maglev_sim::{Integration, Scenario};

/// Levitating at the set point, no noise, a set-point step and a load: smooth between samples
/// (no stop contact, no drive phase that ends on a state event). The analytic electromagnet
/// is used because a spline table's knots would cap the observed order, and the load is
/// centred laterally so the lateral offsets stay at zero, where the electromagnet's
/// guidance law has its kink. The controller samples at 1 kHz so that the integration
/// errors stand well above rounding.
fn smooth(integration: Integration) -> Scenario {
    let text = r#"{
        "geometry": "../geometry/conveyor.json",
        "magnet": { "model": "electromagnet" },
        "controller": { "gap_noise_rms": 0.0, "current_noise_rms": 0.0, "sample_frequency": 1000.0 },
        "guideway": { "entry_length": 10.0 },
        "start": { "position": [-6.0, 2.5], "levitating": true, "speed": 0.3 },
        "timeline": [
            { "time": 0.01, "event": "set_point", "air_gap": 0.0027 },
            { "time": 0.05, "event": "load_on", "mass": 10.0, "position": [0.1, 0.0, 0.2] }
        ],
        "duration": 0.15,
        "output_rate": 1000.0
    }"#;
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/smooth-test.json");
    let doc = maglev_geometry::Document::parse(&file, text).unwrap();
    let s = Scenario::from_document(&doc).unwrap();
    let integrator = match integration {
        Integration::Rk4 { steps_per_sample } => {
            serde_json::json!({ "method": "rk4", "steps_per_sample": steps_per_sample })
        }
        Integration::DormandPrince(t) => serde_json::json!({
            "method": "dormand_prince",
            "relative_tolerance": t.relative,
            "absolute_tolerance": t.absolute,
        }),
    };
    let s = s.edited(|json| json["integrator"] = integrator).unwrap();
    assert_eq!(s.integration(), integration);
    s
}

fn final_state(integration: Integration) -> Vec<f64> {
    let out = run(&smooth(integration)).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    assert_eq!(out.output.state_events, 0, "the scenario must stay smooth");
    out.record.last_row().unwrap().to_vec()
}

fn difference(a: &[f64], b: &[f64], columns: &[String]) -> f64 {
    // Gaps, angles and currents, each relative to its own scale.
    let mut worst: f64 = 0.0;
    for (k, c) in columns.iter().enumerate() {
        let scale = if c.starts_with("air_gap") || c == "z" {
            1e-3
        } else if c.starts_with("current_linkage") {
            100.0
        } else if c == "alpha" || c == "beta" {
            1e-3
        } else {
            continue;
        };
        worst = worst.max((a[k] - b[k]).abs() / scale);
    }
    worst
}

#[test]
fn rk4_converges_at_fourth_order_and_agrees_with_dormand_prince() {
    let columns = run(&smooth(Integration::Rk4 { steps_per_sample: 1 })).unwrap().record.names();
    let reference = final_state(Integration::Rk4 { steps_per_sample: 32 });
    let e1 =
        difference(&final_state(Integration::Rk4 { steps_per_sample: 1 }), &reference, &columns);
    let e2 =
        difference(&final_state(Integration::Rk4 { steps_per_sample: 2 }), &reference, &columns);
    let e4 =
        difference(&final_state(Integration::Rk4 { steps_per_sample: 4 }), &reference, &columns);
    let order_12 = (e1 / e2).log2();
    let order_24 = (e2 / e4).log2();
    eprintln!("errors {e1:e} {e2:e} {e4:e}; observed orders {order_12:.2} {order_24:.2}");
    assert!(e1 > 0.0 && e2 > 0.0 && e4 > 0.0);
    assert!((order_12 - 4.0).abs() < 0.5 && (order_24 - 4.0).abs() < 0.5);

    let tolerance =
        maglev_sim::Tolerance { relative: 1e-11, absolute: 1e-14, ..Default::default() };
    let adaptive = final_state(Integration::DormandPrince(tolerance));
    let d = difference(&adaptive, &reference, &columns);
    eprintln!("RK4 (32 steps per sample) vs Dormand-Prince: {d:e}");
    assert!(d < 1e-6, "RK4 and Dormand-Prince disagree by {d}");
    let d1 =
        difference(&adaptive, &final_state(Integration::Rk4 { steps_per_sample: 1 }), &columns);
    assert!(d1 < 1e-3, "default RK4 step is {d1} away from the adaptive solution");
}
