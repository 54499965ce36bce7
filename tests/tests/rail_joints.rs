//! The paper's straight ride over rail joints (`guideway.irregularity.joints`): the segments
//! between the joints lie off their ideal lines (the recorded gaps and lateral offsets follow
//! the segments' levels and the smooth steps between them at every row), and a magnet over a
//! joint's gap pulls with the part of its poles over iron only, its flux linkage too: the
//! recorded lift is the whole magnet's times 1 - f, and the coil's flux, (1 - f) psi_0, changes
//! by the integral of u - R i across every gap (eq. 3).

use std::path::Path;

use maglev_geometry::Document;
use maglev_plant::magnet::MagnetInput;
use maglev_plant::track::Rail;
use maglev_sim::{run, RecordedRun, Scenario};
use nalgebra::{Vector3, Vector6};
use serde_json::{json, Value};

const MAGNETS: [&str; 4] =
    ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"];

fn straight_ride(joints: Option<Value>) -> (Scenario, RecordedRun) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let mut s: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    if let Some(joints) = joints {
        s["guideway"]["irregularity"] = json!({ "joints": joints });
    }
    s["figures"] = json!("none");
    // A row at every controller sample, at 20 kHz: the voltage is constant between two rows,
    // and the trapezoidal rule over them integrates R theta / N closely.
    s["controller"]["sample_frequency"] = json!(20000.0);
    s["output_rate"] = json!(20000.0);
    let doc = Document::parse(&path, &s.to_string()).unwrap();
    let scenario = Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"));
    let out = run(&scenario).unwrap();
    assert!(out.output.error().is_none(), "{:?}", out.output.stop);
    (scenario, out)
}

/// Each magnet's working point in the inertial frame at every row.
fn working_points(scenario: &Scenario, out: &RecordedRun, magnet: &str) -> Vec<Vector3<f64>> {
    let point = scenario.geometry().points().iter().find(|p| p.name == magnet).unwrap();
    let body = Vector3::from(point.position);
    let pose: Vec<Vec<f64>> = ["x", "y", "z", "alpha", "beta", "gamma"]
        .iter()
        .map(|c| out.record.column(c).unwrap())
        .collect();
    (0..pose[0].len())
        .map(|k| {
            let y = Vector6::from_fn(|i, _| pose[i][k]);
            Vector3::new(y[0], y[1], y[2]) + maglev_dynamics::rotation(&y) * body
        })
        .collect()
}

/// Flux balance of eq. 3 over the rows: the largest |psi(t_k) - psi(t_0) - integral of
/// (u - R theta / N) dt| \[Wb\], psi = (1 - f) psi_0 with `off_iron` giving f at each row.
fn flux_balance(
    scenario: &Scenario,
    out: &RecordedRun,
    magnet: &str,
    off_iron: &[f64],
) -> (f64, f64) {
    let model = scenario.magnet().model();
    let column = |name: &str| out.record.column(name).unwrap();
    let (time, theta, gap, eps, u) = (
        column("time"),
        column(&format!("current_linkage.{magnet}")),
        column(&format!("air_gap.{magnet}")),
        column(&format!("lateral_offset.{magnet}")),
        column(&format!("voltage.{magnet}")),
    );
    let (turns, resistance) = (model.turns(), model.resistance());
    let psi = |k: usize| {
        let input =
            MagnetInput { current_linkage: theta[k], air_gap: gap[k], lateral_offset: eps[k] };
        (1.0 - off_iron[k]) * model.evaluate(input).unwrap().flux_linkage
    };
    let first = time.iter().position(|&t| t >= 2.0).unwrap();
    let last = time.iter().position(|&t| t >= 4.0).unwrap();
    let (mut integral, mut worst, mut largest) = (0.0, 0.0_f64, 0.0_f64);
    for k in first..last {
        let dt = time[k + 1] - time[k];
        let drop = 0.5 * resistance / turns * (theta[k] + theta[k + 1]);
        integral += (u[k] - drop) * dt;
        let change = psi(k + 1) - psi(first);
        worst = worst.max((change - integral).abs());
        largest = largest.max(change.abs());
    }
    (worst, largest)
}

/// The smooth step of a rail over its joints, written out again: the level of the segment
/// after the nearest joint, or `3 t^2 - 2 t^3` of the way from the one before over its ramp.
fn level(joints: &[f64], levels: &[f64], ramp: f64, s: f64) -> f64 {
    let k = (0..joints.len())
        .min_by(|&a, &b| (s - joints[a]).abs().total_cmp(&(s - joints[b]).abs()))
        .unwrap();
    let before = if k == 0 { 0.0 } else { levels[k - 1] };
    let t = ((s - joints[k]) / ramp + 0.5).clamp(0.0, 1.0);
    before + (levels[k] - before) * t * t * (3.0 - 2.0 * t)
}

/// The fraction of poles of `pole` length centred at `s` over the missing iron at the nearest
/// of `joints`, written out again: the triangle 1 - |x| / gap about the joint (a gap of width
/// `gap` with its edges faded over as much by the fringing flux), integrated over the poles
/// side by side of the triangle, each a straight line the trapezoidal rule integrates exactly.
fn off_iron(joints: &[f64], pole: f64, gap: f64, s: f64) -> f64 {
    let line = |x: f64, j: f64| 1.0 - (x - j).abs() / gap;
    let mut area = 0.0;
    for &j in joints {
        for (from, to) in [(j - gap, j), (j, j + gap)] {
            let (a, b) = ((s - pole / 2.0).max(from), (s + pole / 2.0).min(to));
            if b > a {
                area += 0.5 * (line(a, j) + line(b, j)) * (b - a);
            }
        }
    }
    area / pole
}

/// Segments 0.25 m long, laid up to 0.1 mm off their ideal lines and 0.05 mm sideways: every
/// recorded gap is the rail's height (its segment's, or on the ramp the smooth step between
/// two) less the working point's, and every lateral offset is less the segment's shift, at
/// every row; the joints shake the carriage more than the ideal rails do.
#[test]
fn the_rails_step_at_their_joints_as_their_segments_lie() {
    let (ramp, rms) = (0.03, 1e-4);
    let joints = json!({ "spacing": 0.25, "start": 4.1, "height_rms": rms, "lateral_rms": 0.5 * rms,
        "ramp_length": ramp, "seed": 3 });
    let (scenario, stepped) = straight_ride(Some(joints));
    let (_, ideal) = straight_ride(None);
    let guideway = scenario.guideway();
    let rail_height = guideway.params().rail_height;
    let joints = scenario.irregularity().unwrap().joints().unwrap();
    let at = joints.arc_lengths();
    assert_eq!((at[0], at[1]), (4.1, 4.35));
    for m in MAGNETS {
        let point = scenario.geometry().points().iter().find(|p| p.name == m).unwrap();
        let rail = if point.position[1] > 0.0 { Rail::Outer } else { Rail::Inner };
        let (heights, shifts) = (joints.segment_heights(rail), joints.segment_shifts(rail));
        let gaps = stepped.record.column(&format!("air_gap.{m}")).unwrap();
        let offsets = stepped.record.column(&format!("lateral_offset.{m}")).unwrap();
        let (mut worst_gap, mut worst_offset, mut on_ramp): (f64, f64, usize) = (0.0, 0.0, 0);
        for (k, p) in working_points(&scenario, &stepped, m).iter().enumerate() {
            // On the entry straight a rail's arc length is x + 10 m.
            let s = p.x + 10.0;
            let expected_gap = rail_height + level(at, heights, ramp, s) - p.z;
            worst_gap = worst_gap.max((gaps[k] - expected_gap).abs());
            let expected_offset = guideway.lateral_offset(rail, p) - level(at, shifts, ramp, s);
            worst_offset = worst_offset.max((offsets[k] - expected_offset).abs());
            on_ramp += usize::from(at.iter().any(|j| (s - j).abs() < 0.5 * ramp));
        }
        assert!(worst_gap < 1e-4 * rms, "{m}: the gap is {worst_gap:e} m off the rail");
        assert!(worst_offset < 1e-4 * rms, "{m}: the offset is {worst_offset:e} m off the rail");
        assert!(on_ramp > 50, "{m}: {on_ramp} rows on a ramp");
    }
    let (r, i) = (stepped.output.comfort, ideal.output.comfort);
    assert!(r.lateral_weighted_rms > 2.0 * i.lateral_weighted_rms, "{r:?} {i:?}");
}

/// Gaps of 5 mm at joints 0.25 m apart under poles 60 mm long: every recorded lift is the whole
/// magnet's at the row's current linkage, gap and offset times 1 - f, f the part of the poles
/// over a gap (up to 1/12), and the coil's flux (1 - f) psi_0 changes from 2 s to 4 s by the
/// integral of u - R theta / N to the accuracy of the trapezoidal rule (as on ideal rails):
/// eq. 3 with the flux the gap takes away.
#[test]
fn a_magnet_over_a_gap_pulls_and_links_flux_with_the_iron_under_it_only() {
    let (pole, gap) = (0.06, 0.005);
    let joints = json!({ "spacing": 0.25, "start": 4.1, "gap": gap, "pole_length": pole });
    let (scenario, out) = straight_ride(Some(joints));
    let at = scenario.irregularity().unwrap().joints().unwrap().arc_lengths().to_vec();
    let model = scenario.magnet().model();
    let column = |run: &RecordedRun, name: &str| run.record.column(name).unwrap();
    for m in MAGNETS {
        let fractions: Vec<f64> = working_points(&scenario, &out, m)
            .iter()
            .map(|p| off_iron(&at, pole, gap, p.x + 10.0))
            .collect();
        let (theta, gaps, eps, lift) = (
            column(&out, &format!("current_linkage.{m}")),
            column(&out, &format!("air_gap.{m}")),
            column(&out, &format!("lateral_offset.{m}")),
            column(&out, &format!("lift_force.{m}")),
        );
        let mut worst: f64 = 0.0;
        for k in 0..theta.len() {
            let input =
                MagnetInput { current_linkage: theta[k], air_gap: gaps[k], lateral_offset: eps[k] };
            let whole = model.evaluate(input).unwrap().lift_force;
            worst =
                worst.max((lift[k] - (1.0 - fractions[k]) * whole).abs() / whole.abs().max(1.0));
        }
        assert!(worst < 1e-12, "{m}: the lift is {worst:e} off (1 - f) F");
        let over = fractions.iter().filter(|&&f| f > 0.05).count();
        assert!(over > 100, "{m}: {over} rows over a gap");
        assert!(
            fractions.iter().any(|&f| (f - gap / pole).abs() < 1e-12),
            "{m}: never wholly over"
        );
        let (off, largest) = flux_balance(&scenario, &out, m, &fractions);
        // The flux the gaps take away, (gap / pole) psi_0, is about 0.035 Wb; the trapezoidal
        // rule's error in R theta / N is about 2e-8 Wb on ideal rails, 2e-7 with the gaps
        // (it falls as the square of the rows' spacing: 3e-6 Wb at 5 kHz).
        assert!(off < 1e-6 && off < 1e-4 * largest, "{m}: {off:e} of {largest} Wb");
    }
}

/// Joints that cannot be are refused naming the field in the scenario file.
#[test]
fn joints_that_cannot_be_are_refused_naming_their_field() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let text = std::fs::read_to_string(&path).unwrap();
    for (joints, field) in [
        (json!({ "spacing": 0.25, "gap": 0.06 }), "guideway.irregularity.joints.gap"),
        (json!({ "at": [4.0, 3.0] }), "guideway.irregularity.joints.at[1]"),
        (json!({ "spacing": 0.25, "height_rms": 0.02 }), "guideway.irregularity.joints.height_rms"),
        (json!({ "spacing": 0.25, "steps": 1 }), "steps"),
    ] {
        let mut s: Value = serde_json::from_str(&text).unwrap();
        s["guideway"]["irregularity"] = json!({ "joints": joints });
        let doc = Document::parse(&path, &s.to_string()).unwrap();
        let e = Scenario::from_document(&doc).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(field) && e.contains("straight-ride.json"), "{field}: {e}");
    }
}
