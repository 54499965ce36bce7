//! The paper's straight ride over irregular rails (`guideway.irregularity`): what the magnets and
//! their gap sensors see is the one drawn surface (the recorded air gaps are the rails' heights
//! from the spectrum's sum of cosines less the working points' heights, at every row of a moving
//! ride), and the rails, drawn apart, roll the carriage more than the ideal ones.

use std::path::Path;

use maglev_geometry::Document;
use maglev_plant::track::{IrregularitySpectrum, RailProfile};
use maglev_sim::{run, RecordedRun, Scenario};
use nalgebra::{Vector3, Vector6};
use serde_json::{json, Value};

const MAGNETS: [&str; 4] =
    ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"];
/// The shape of railway practice's low-disturbance track, forty times smoother (A = 1e-8 m rad).
const SPECTRUM: IrregularitySpectrum =
    IrregularitySpectrum { roughness: 1e-8, cutoff: 0.8246, roll_off: 0.0206 };

fn straight_ride(irregularity: Option<Value>) -> (Scenario, RecordedRun) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let mut s: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    if let Some(irregularity) = irregularity {
        s["guideway"]["irregularity"] = irregularity;
    }
    s["figures"] = json!("none");
    let doc = Document::parse(&path, &s.to_string()).unwrap();
    let scenario = Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&scenario).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    (scenario, out)
}

#[test]
fn the_magnets_and_sensors_see_the_drawn_rails() {
    let irregularity = json!({ "roughness": SPECTRUM.roughness, "cutoff": SPECTRUM.cutoff,
        "roll_off": SPECTRUM.roll_off, "shortest_wavelength": 0.2, "longest_wavelength": 10.0,
        "components": 400, "seed": 11 });
    let (scenario, rough) = straight_ride(Some(irregularity));
    let (_, ideal) = straight_ride(None);
    // The rails as the spectrum draws them, summed cosine by cosine (not the run's table).
    let inner = RailProfile::draw(&SPECTRUM, 0.2, 10.0, 400, 11).unwrap();
    let outer = RailProfile::draw(&SPECTRUM, 0.2, 10.0, 400, 12).unwrap();
    let rms = inner.variance().sqrt();
    assert!(rms > 1e-5, "{rms}");
    let column = |out: &RecordedRun, name: &str| out.record.column(name).unwrap();
    let pose: Vec<Vec<f64>> =
        ["x", "y", "z", "alpha", "beta", "gamma"].iter().map(|c| column(&rough, c)).collect();
    let rail_height = scenario.guideway().params().rail_height;
    let geometry = scenario.geometry();
    for m in MAGNETS {
        let point = geometry.points().iter().find(|p| p.name == m).unwrap();
        let body = Vector3::from(point.position);
        // The left magnets run under the outer rail (y > 0 in the body frame).
        let profile = if point.position[1] > 0.0 { &outer } else { &inner };
        let gaps = column(&rough, &format!("air_gap.{m}"));
        let mut worst: f64 = 0.0;
        for (k, gap) in gaps.iter().enumerate() {
            let y = Vector6::from_fn(|i, _| pose[i][k]);
            let p = Vector3::new(y[0], y[1], y[2]) + maglev_dynamics::rotation(&y) * body;
            // On the entry straight a rail's arc length is x + 10 m.
            let expected = rail_height + profile.height(p.x + 10.0) - p.z;
            worst = worst.max((gap - expected).abs());
        }
        assert!(worst < 1e-4 * rms, "{m}: the recorded gap is {worst:e} m off the rail");
    }
    // The rails, drawn apart, roll the carriage: its lateral acceleration (along body axis 2,
    // which tilts with it) is several times the ideal rails' (the vertical one is the lift-off's
    // and the load steps' here, on both).
    let (r, i) = (rough.output.comfort, ideal.output.comfort);
    assert!(r.lateral_weighted_rms > 3.0 * i.lateral_weighted_rms, "{r:?} {i:?}");
}

#[test]
fn an_irregularity_that_is_not_physical_is_refused_naming_its_field() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let text = std::fs::read_to_string(&path).unwrap();
    for (field, value, reason) in [
        ("roughness", json!(-1.0), "at least 0"),
        ("cutoff", json!(0.0), "positive"),
        ("shortest_wavelength", json!(30.0), "shortest"),
        ("components", json!(0), "components"),
    ] {
        let mut s: Value = serde_json::from_str(&text).unwrap();
        s["guideway"]["irregularity"] =
            json!({ "roughness": 4e-7, "cutoff": 0.8, "roll_off": 0.02 });
        s["guideway"]["irregularity"][field] = value;
        let doc = Document::parse(&path, &s.to_string()).unwrap();
        let e = Scenario::from_document(&doc).unwrap_err().to_string();
        assert!(e.contains("straight-ride.json"), "{field}: {e}");
        assert!(e.contains(&format!("guideway.irregularity.{field}")), "{field}: {e}");
        assert!(e.contains(reason), "{field}: {e}");
    }
}
