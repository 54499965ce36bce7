//! The paper's straight ride over irregular rails (`guideway.irregularity`): what the magnets and
//! their gap sensors see is the one drawn surface (the recorded air gaps are the rails' heights
//! from the spectrum's sum of cosines less the working points' heights, at every row of a moving
//! ride), and the rails, drawn apart, roll the carriage more than the ideal ones; the same for a
//! measured profile read from CSV (a joint's step included) and for rails shifted sideways by a
//! lateral spectrum (the recorded lateral offsets).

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
        // Refused before the table is sized (a table of infinite length overflowed).
        ("shortest_wavelength", json!(0.0), "positive"),
        ("shortest_wavelength", json!(1e-300), "table of more than"),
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
    let mut s: Value = serde_json::from_str(&text).unwrap();
    s["guideway"]["irregularity"] =
        json!({ "lateral": { "roughness": 4e-7, "cutoff": -0.8, "roll_off": 0.02 } });
    let doc = Document::parse(&path, &s.to_string()).unwrap();
    let e = Scenario::from_document(&doc).unwrap_err().to_string();
    assert!(e.contains("guideway.irregularity.lateral.cutoff") && e.contains("positive"), "{e}");
    // A seed beside a lateral spectrum alone is the lateral one's default seed, not a vertical
    // spectrum without its numbers.
    s["guideway"]["irregularity"] =
        json!({ "seed": 5, "lateral": { "roughness": 4e-7, "cutoff": 0.8, "roll_off": 0.02 } });
    let doc = Document::parse(&path, &s.to_string()).unwrap();
    let scenario = Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    let rails = scenario.irregularity().unwrap();
    assert!(rails.profile(maglev_plant::track::Rail::Inner).is_none());
    let drawn = RailProfile::draw(
        &IrregularitySpectrum { roughness: 4e-7, cutoff: 0.8, roll_off: 0.02 },
        0.1,
        20.0,
        1000,
        7,
    )
    .unwrap();
    assert_eq!(rails.lateral_profile(maglev_plant::track::Rail::Inner), Some(&drawn));
}

/// Writes a profile CSV of `rows` (arc length, inner, outer) with a comment line on top.
fn profile_csv(dir: &Path, rows: impl Iterator<Item = (f64, f64, f64)>) -> std::path::PathBuf {
    let mut text =
        String::from("# measured 2026-12-24, heights in m, up\narc_length,inner,outer\n");
    for (s, inner, outer) in rows {
        text.push_str(&format!("{s},{inner},{outer}\n"));
    }
    let path = dir.join("rails.csv");
    std::fs::write(&path, text).unwrap();
    path
}

/// A measured profile (rows every 2 cm of two waves of 0.1 mm, a different one a rail, and a
/// 50 um step at a joint of the inner rail) is the surface the magnets ride on: the recorded gaps
/// are the waves' heights (and the step, past the joint) less the working points' at every row,
/// to 1 % of the waves, but for the 3 cm about the joint.
#[test]
fn a_measured_profile_is_the_surface_the_magnets_ride_on() {
    let dir = tempfile::tempdir().unwrap();
    let amplitude = 1e-4;
    // The arc length of the step on the inner rail: the front right magnet passes it at 0.5 m
    // of the 1 m ride (from 4.5 to 5.5 m), the rear right one does not reach it.
    let joint = 5.0;
    let step = 5e-5;
    let inner = |s: f64| {
        amplitude * (2.0 * std::f64::consts::PI * s / 0.8).sin()
            + if s > joint { step } else { 0.0 }
    };
    let outer = |s: f64| amplitude * (2.0 * std::f64::consts::PI * s / 1.3).cos();
    // The step: two rows 0.1 mm apart about the joint.
    let mut rows: Vec<(f64, f64, f64)> = (0..=1200)
        .map(|k| k as f64 * 0.02)
        .filter(|s| (s - joint).abs() > 1e-3)
        .map(|s| (s, inner(s), outer(s)))
        .collect();
    rows.push((joint - 5e-5, inner(joint - 5e-5), outer(joint - 5e-5)));
    rows.push((joint + 5e-5, inner(joint + 5e-5), outer(joint + 5e-5)));
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let csv = profile_csv(dir.path(), rows.into_iter());
    let (scenario, run) = straight_ride(Some(json!({ "profile": csv.to_string_lossy() })));
    let column = |name: &str| run.record.column(name).unwrap();
    let pose: Vec<Vec<f64>> =
        ["x", "y", "z", "alpha", "beta", "gamma"].iter().map(|c| column(c)).collect();
    let rail_height = scenario.guideway().params().rail_height;
    for m in MAGNETS {
        let point = scenario.geometry().points().iter().find(|p| p.name == m).unwrap();
        let body = Vector3::from(point.position);
        let left = point.position[1] > 0.0;
        let gaps = column(&format!("air_gap.{m}"));
        let (mut worst, mut crossed): (f64, bool) = (0.0, false);
        for (k, gap) in gaps.iter().enumerate() {
            let y = Vector6::from_fn(|i, _| pose[i][k]);
            let p = Vector3::new(y[0], y[1], y[2]) + maglev_dynamics::rotation(&y) * body;
            let s = p.x + 10.0;
            // The left magnets run under the outer rail; by the joint the cubic takes the step
            // over the 0.1 mm between its rows.
            if !left && (s - joint).abs() < 0.03 {
                crossed = true;
                continue;
            }
            let height = if left { outer(s) } else { inner(s) };
            worst = worst.max((gap - (rail_height + height - p.z)).abs());
        }
        assert!(worst < 1e-2 * amplitude, "{m}: the recorded gap is {worst:e} m off the rail");
        assert!(m != "magnet_front_right" || crossed, "{m} never crossed the joint");
    }
    // Outside the rows the rail is held at the last height: the profile file's own rows are
    // read back through the scenario.
    let rails = scenario.irregularity().unwrap();
    let (z, slope) = rails.height_and_slope(maglev_plant::track::Rail::Outer, 100.0);
    assert_eq!((z, slope), (outer(24.0), 0.0));
}

#[test]
fn a_profile_file_that_is_not_a_rail_is_refused_naming_the_file_the_line_and_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let scenario_with = |irregularity: Value| {
        let mut s: Value = serde_json::from_str(&text).unwrap();
        s["guideway"]["irregularity"] = irregularity;
        let doc = Document::parse(&path, &s.to_string()).unwrap();
        Scenario::from_document(&doc).map(|_| ()).unwrap_err().to_string()
    };
    let file = dir.path().join("rails.csv");
    let profile = json!({ "profile": file.to_string_lossy() });
    for (csv, wanted) in [
        ("arc_length,inner,outer\n0,0,0\n1,0,0\n0.5,0,0\n", "line 4, column arc_length"),
        ("arc_length,inner,outer\n0,0,0\n0.5,0,0\n1,0,0\n", ""),
        ("arc_length,inner,outer\n0,0,0\n1,0.2,0\n", "line 3, column inner"),
        ("arc_length,inner\n0,0\n1,0\n", "line 1"),
        ("arc_length,height\n0,0\n", "at least two rows"),
        ("arc_length,height\n0,0\n1,x\n", "line 3, column height`: not a number"),
        ("arc_length,height,grade\n0,0,0\n1,0,0\n", "unknown column `grade`"),
        ("arc_length,lateral\n0,0\n1,0.001\n", ""),
        ("arc_length,inner_lateral\n0,0\n1,0\n", "line 1"),
        (
            "arc_length,height,inner_lateral,outer_lateral\n0,0,0,0\n1,0,0.07,0\n",
            "line 3, column inner_lateral",
        ),
        ("arc_length\n0\n1\n", "line 1"),
    ] {
        std::fs::write(&file, csv).unwrap();
        if wanted.is_empty() {
            let mut s: Value = serde_json::from_str(&text).unwrap();
            s["guideway"]["irregularity"] = profile.clone();
            let doc = Document::parse(&path, &s.to_string()).unwrap();
            Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{csv}: {e}"));
            continue;
        }
        let e = scenario_with(profile.clone());
        assert!(e.contains("rails.csv"), "{csv}: {e}");
        assert!(e.contains(wanted), "{csv}: {e}");
    }
    // A spectrum and a profile at once; a spectrum without its numbers; a file not there.
    let e = scenario_with(json!({ "profile": file.to_string_lossy(), "roughness": 1e-7 }));
    assert!(e.contains("guideway.irregularity.roughness") && e.contains("not both"), "{e}");
    let e = scenario_with(json!({ "cutoff": 0.8, "roll_off": 0.02 }));
    assert!(e.contains("guideway.irregularity.roughness") && e.contains("needs"), "{e}");
    let e = scenario_with(json!({ "profile": "no-such-rails.csv" }));
    assert!(e.contains("guideway.irregularity.profile") && e.contains("no-such-rails.csv"), "{e}");
}

/// Rails shifted sideways by a lateral spectrum (and ideal vertically): the recorded lateral
/// offsets are the working points' offsets from the ideal centre lines less the drawn shifts
/// (summed cosine by cosine), at every row; the heights stay ideal; the carriage sways more.
#[test]
fn a_lateral_irregularity_shifts_the_rails_the_magnets_follow() {
    let irregularity = json!({ "lateral": { "roughness": SPECTRUM.roughness,
        "cutoff": SPECTRUM.cutoff, "roll_off": SPECTRUM.roll_off, "shortest_wavelength": 0.2,
        "longest_wavelength": 10.0, "components": 400, "seed": 21 } });
    let (scenario, shifted) = straight_ride(Some(irregularity));
    let (_, ideal) = straight_ride(None);
    let inner = RailProfile::draw(&SPECTRUM, 0.2, 10.0, 400, 21).unwrap();
    let outer = RailProfile::draw(&SPECTRUM, 0.2, 10.0, 400, 22).unwrap();
    let rms = inner.variance().sqrt();
    let rails = scenario.irregularity().unwrap();
    assert_eq!(rails.height_and_slope(maglev_plant::track::Rail::Inner, 4.3), (0.0, 0.0));
    let column = |out: &RecordedRun, name: &str| out.record.column(name).unwrap();
    let pose: Vec<Vec<f64>> =
        ["x", "y", "z", "alpha", "beta", "gamma"].iter().map(|c| column(&shifted, c)).collect();
    let guideway = scenario.guideway();
    for m in MAGNETS {
        let point = scenario.geometry().points().iter().find(|p| p.name == m).unwrap();
        let body = Vector3::from(point.position);
        let (rail, profile) = if point.position[1] > 0.0 {
            (maglev_plant::track::Rail::Outer, &outer)
        } else {
            (maglev_plant::track::Rail::Inner, &inner)
        };
        let offsets = column(&shifted, &format!("lateral_offset.{m}"));
        let mut worst: f64 = 0.0;
        for (k, offset) in offsets.iter().enumerate() {
            let y = Vector6::from_fn(|i, _| pose[i][k]);
            let p = Vector3::new(y[0], y[1], y[2]) + maglev_dynamics::rotation(&y) * body;
            let expected = guideway.lateral_offset(rail, &p) - profile.height(p.x + 10.0);
            worst = worst.max((offset - expected).abs());
        }
        assert!(worst < 1e-4 * rms, "{m}: the recorded offset is {worst:e} m off the rail");
    }
    let (r, i) = (shifted.output.comfort, ideal.output.comfort);
    assert!(r.lateral_weighted_rms > 3.0 * i.lateral_weighted_rms, "{r:?} {i:?}");
}

/// A measured profile with the rails' sideways shifts (`lateral`, both rails alike) beside
/// their heights (`inner`, `outer`): the recorded lateral offsets are the working points'
/// offsets from the ideal centre lines less the measured shift at every row, and the gaps still
/// see the heights; a lateral spectrum beside the shifts is refused.
#[test]
fn a_measured_profile_shifts_the_rails_sideways_too() {
    let dir = tempfile::tempdir().unwrap();
    let height = |s: f64| 5e-5 * (2.0 * std::f64::consts::PI * s / 1.1).sin();
    let shift = |s: f64| 1e-4 * (2.0 * std::f64::consts::PI * s / 0.9).cos();
    let mut text = String::from("arc_length,lateral,inner,outer\n");
    for k in 0..=1200 {
        let s = k as f64 * 0.02;
        text.push_str(&format!("{s},{},{},{}\n", shift(s), height(s), -height(s)));
    }
    let csv = dir.path().join("rails.csv");
    std::fs::write(&csv, text).unwrap();
    let (scenario, run) = straight_ride(Some(json!({ "profile": csv.to_string_lossy() })));
    let column = |name: &str| run.record.column(name).unwrap();
    let pose: Vec<Vec<f64>> =
        ["x", "y", "z", "alpha", "beta", "gamma"].iter().map(|c| column(c)).collect();
    let guideway = scenario.guideway();
    let rail_height = guideway.params().rail_height;
    for m in MAGNETS {
        let point = scenario.geometry().points().iter().find(|p| p.name == m).unwrap();
        let body = Vector3::from(point.position);
        let (rail, sign) = if point.position[1] > 0.0 {
            (maglev_plant::track::Rail::Outer, -1.0)
        } else {
            (maglev_plant::track::Rail::Inner, 1.0)
        };
        let offsets = column(&format!("lateral_offset.{m}"));
        let gaps = column(&format!("air_gap.{m}"));
        let (mut worst_offset, mut worst_gap): (f64, f64) = (0.0, 0.0);
        for k in 0..offsets.len() {
            let y = Vector6::from_fn(|i, _| pose[i][k]);
            let p = Vector3::new(y[0], y[1], y[2]) + maglev_dynamics::rotation(&y) * body;
            let s = p.x + 10.0;
            let expected = guideway.lateral_offset(rail, &p) - shift(s);
            worst_offset = worst_offset.max((offsets[k] - expected).abs());
            worst_gap = worst_gap.max((gaps[k] - (rail_height + sign * height(s) - p.z)).abs());
        }
        // Rows 2 cm apart: the cubic through them is within about 1e-3 of a wave of 0.9 m.
        assert!(worst_offset < 1e-2 * 1e-4, "{m}: the offset is {worst_offset:e} m off the rail");
        assert!(worst_gap < 1e-2 * 5e-5, "{m}: the gap is {worst_gap:e} m off the rail");
        assert!(offsets.iter().any(|o| o.abs() > 0.5e-4), "{m}: no shift was seen");
    }
    let both = json!({ "profile": csv.to_string_lossy(), "lateral": { "roughness": 1e-8,
        "cutoff": 0.8, "roll_off": 0.02 } });
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let mut s: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    s["guideway"]["irregularity"] = both;
    let doc = Document::parse(&path, &s.to_string()).unwrap();
    let e = Scenario::from_document(&doc).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("guideway.irregularity.lateral") && e.contains("not both"), "{e}");
}
