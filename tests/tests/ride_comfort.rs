//! The ride comfort a run reports (`RunOutput::comfort`, `summary.json`'s `comfort`, the study
//! metrics) is that of the carriage's accelerations: the same ISO 2631-1 weighting and Sperling
//! index applied to accelerations differenced from the recorded position and angles agree with
//! it (to 0.5 %; 0.05 % and closer on the curve ride).

use std::path::Path;

use maglev_geometry::Document;
use maglev_sim::comfort::{sperling_index, WeightedRms, Weighting};
use maglev_sim::{run, Scenario, SPERLING_STRETCH};
use nalgebra::{Vector3, Vector6};

#[test]
fn the_reported_comfort_is_that_of_the_recorded_motion() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/curve-ride.json");
    let mut value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let rate = 5000.0;
    value["output_rate"] = serde_json::json!(rate);
    value["figures"] = serde_json::json!("none");
    let doc = Document::parse(&path, &value.to_string()).unwrap();
    let scenario = Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&scenario).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    let columns: Vec<Vec<f64>> = ["x", "y", "z", "alpha", "beta", "gamma"]
        .iter()
        .map(|c| out.record.column(c).unwrap())
        .collect();
    let rows = columns[0].len();
    // Central second differences of the position at the rows (the first and last row copied
    // from their neighbours), the lateral component along body axis 2 of the row's attitude.
    let dt = 1.0 / rate;
    let mut vertical = Vec::with_capacity(rows);
    let mut lateral = Vec::with_capacity(rows);
    for k in 0..rows {
        let j = k.clamp(1, rows - 2);
        let a = Vector3::from_fn(|i, _| {
            (columns[i][j + 1] - 2.0 * columns[i][j] + columns[i][j - 1]) / (dt * dt)
        });
        let y = Vector6::from_fn(|i, _| columns[i][k]);
        let axis = maglev_dynamics::rotation(&y).column(1).into_owned();
        vertical.push(a.z);
        lateral.push(a.dot(&axis));
    }
    let weighted = |weighting, a: &[f64]| {
        let mut rms = WeightedRms::new(weighting, rate);
        a.iter().for_each(|&a| {
            rms.push(a);
        });
        rms.value()
    };
    let stretch = (SPERLING_STRETCH * rate) as usize;
    let sperling = |weighting, a: &[f64]| {
        a.chunks(stretch)
            .filter(|c| c.len() as f64 >= rate || c.len() == a.len())
            .map(|c| sperling_index(weighting, c, rate))
            .fold(f64::NAN, f64::max)
    };
    let c = &out.output.comfort;
    let cases = [
        (
            "vertical weighted RMS",
            c.vertical_weighted_rms,
            weighted(Weighting::Vertical, &vertical),
        ),
        ("lateral weighted RMS", c.lateral_weighted_rms, weighted(Weighting::Horizontal, &lateral)),
        ("vertical Sperling", c.vertical_sperling, sperling(Weighting::Vertical, &vertical)),
        ("lateral Sperling", c.lateral_sperling, sperling(Weighting::Horizontal, &lateral)),
    ];
    for (what, reported, differenced) in cases {
        assert!(reported > 0.0, "{what}: {reported}");
        assert!(
            (reported - differenced).abs() < 5e-3 * differenced,
            "{what}: reported {reported}, from the differenced motion {differenced}"
        );
    }
    // The study metrics carry them.
    let metrics = out.output.metrics.to_json();
    assert_eq!(metrics["weighted_rms_vertical"].as_f64(), Some(c.vertical_weighted_rms));
    assert_eq!(metrics["sperling_lateral"].as_f64(), Some(c.lateral_sperling));
}
