//! Model errors (`magnet.force_scale`, `flux_linkage_scale`, `resistance_scale`,
//! `controller.gap_sensor_gain`, `gap_sensor_offset`): the plant applies them, the controller
//! design does not know them, and the steady state they lead to is the one physics predicts.

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::{run, Quantity, RecordedRun, Scenario};

/// The straight ride started levitating, with no events, for 1.5 s, with `edit` applied.
fn hover_with(edit: impl FnOnce(&mut serde_json::Value)) -> (Scenario, RecordedRun) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    json["start"]["levitating"] = true.into();
    json["timeline"] = serde_json::json!([]);
    json["duration"] = 1.5.into();
    json["figures"] = "none".into();
    edit(&mut json);
    let doc = Document::parse(&file, &json.to_string()).unwrap();
    let scenario = Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&scenario).unwrap();
    assert!(
        out.output.error().is_none() && out.output.violations.is_empty(),
        "{:?}",
        out.output.violations
    );
    (scenario, out)
}

/// The mean over the last 0.3 s of a per-head quantity, averaged over the heads.
fn settled(out: &RecordedRun, quantity: Quantity) -> f64 {
    let time = out.record.series(Quantity::Time, None).unwrap();
    let from = time.iter().position(|&t| t >= 1.2).unwrap();
    let mut sum = 0.0;
    let mut n = 0;
    for head in &out.output.heads {
        let series = out.record.series(quantity, Some(head)).unwrap();
        sum += series[from..].iter().sum::<f64>();
        n += series.len() - from;
    }
    sum / n as f64
}

#[test]
fn a_gap_sensor_with_gain_and_offset_moves_the_gap_the_integrator_holds() {
    let (_, nominal) = hover_with(|_| {});
    let (gain, offset) = (1.04, 1e-4);
    let (_, biased) = hover_with(|s| {
        s["controller"]["gap_sensor_gain"] = gain.into();
        s["controller"]["gap_sensor_offset"] = offset.into();
    });
    // The integrator drives the measured gap g delta + o to the set point w.
    let w = 2.5e-3;
    assert!((settled(&nominal, Quantity::AirGap) - w).abs() < 2e-6);
    let expected = (w - offset) / gain;
    let got = settled(&biased, Quantity::AirGap);
    assert!((got - expected).abs() < 2e-6, "{got} vs {expected}");
    // The design is the nominal one: the errors are unknown to it.
    assert_eq!(nominal.output.design.gains, biased.output.design.gains);
}

#[test]
fn weaker_magnets_need_more_current_and_the_design_does_not_know() {
    let (_, nominal) = hover_with(|_| {});
    let (_, weak) = hover_with(|s| s["magnet"]["force_scale"] = 0.9.into());
    assert_eq!(nominal.output.design.gains, weak.output.design.gains);
    // Same gap, same weight: 0.9 F(theta', delta) = F(theta, delta) needs a larger current.
    let (theta, theta_weak) =
        (settled(&nominal, Quantity::CurrentLinkage), settled(&weak, Quantity::CurrentLinkage));
    assert!(theta_weak > theta + 50.0, "{theta} -> {theta_weak}");
    assert!((settled(&weak, Quantity::AirGap) - 2.5e-3).abs() < 2e-6);
}

#[test]
fn a_larger_coil_resistance_needs_a_proportionally_larger_voltage() {
    let (scenario, nominal) = hover_with(|_| {});
    let (_, hot) = hover_with(|s| s["magnet"]["resistance_scale"] = 1.2.into());
    // Eq. 3: u = R theta / N + dpsi/dt. The current that carries the weight, and the slow
    // drift of psi, are the same in both runs; the voltage differs by the extra R theta / N.
    let (u, u_hot) = (settled(&nominal, Quantity::Voltage), settled(&hot, Quantity::Voltage));
    let (theta, theta_hot) =
        (settled(&nominal, Quantity::CurrentLinkage), settled(&hot, Quantity::CurrentLinkage));
    assert!((theta_hot / theta - 1.0).abs() < 1e-3, "{theta} {theta_hot}");
    let magnet = scenario.magnet().model();
    let extra = 0.2 * magnet.resistance() * theta / magnet.turns();
    assert!(((u_hot - u) / extra - 1.0).abs() < 0.05, "{u} -> {u_hot}, expected {extra} more");
}

#[test]
fn factors_of_one_change_nothing_and_bad_factors_are_refused() {
    let (_, nominal) = hover_with(|_| {});
    let (_, ones) = hover_with(|s| {
        s["magnet"]["force_scale"] = 1.0.into();
        s["magnet"]["flux_linkage_scale"] = 1.0.into();
        s["magnet"]["resistance_scale"] = 1.0.into();
        s["controller"]["gap_sensor_gain"] = 1.0.into();
        s["controller"]["gap_sensor_offset"] = 0.0.into();
    });
    assert!(nominal.record.rows().eq(ones.record.rows()), "rows differ");
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let text = std::fs::read_to_string(&file).unwrap();
    for (from, to, field) in [
        (r#""model": "hybrid""#, r#""model": "hybrid", "force_scale": 0"#, "magnet.force_scale"),
        (
            r#""model": "hybrid""#,
            r#""model": "hybrid", "flux_linkage_scale": -1"#,
            "magnet.flux_linkage_scale",
        ),
        (
            r#""set_point": 0.0025"#,
            r#""set_point": 0.0025, "gap_sensor_gain": 0"#,
            "controller.gap_sensor_gain",
        ),
    ] {
        assert!(text.contains(from));
        let doc = Document::parse(&file, &text.replacen(from, to, 1)).unwrap();
        let e = Scenario::from_document(&doc).unwrap_err();
        assert_eq!(e.field, field, "{e}");
    }
}
