//! The paper's second simulation (section IV, Figs. 16-17), run from `scenarios/curve-ride.json`:
//! the statements about it, checked on the simulated data against independent predictions.

use std::path::Path;
use std::sync::OnceLock;

use maglev_sim::Scenario;
use maglev_sim::TimeSeries;
use maglev_sim::{run, RecordedRun};

const MAGNETS: [&str; 4] =
    ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"];
const BARRIERS: [&str; 4] =
    ["barrier_front_left", "barrier_front_right", "barrier_rear_left", "barrier_rear_right"];

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/curve-ride.json");
    Scenario::read(&path).unwrap()
}

fn ride() -> &'static RecordedRun {
    static RIDE: OnceLock<RecordedRun> = OnceLock::new();
    RIDE.get_or_init(|| {
        let out = run(&scenario()).unwrap();
        assert!(out.output.error().is_none(), "{:?}", out.output.stop);
        out
    })
}

fn col(r: &TimeSeries, name: &str) -> Vec<f64> {
    r.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// Rows where the vehicle origin's centre-line arc length lies in [from, to).
fn rows_between(r: &TimeSeries, from: f64, to: f64) -> Vec<usize> {
    let s = col(r, "track_position");
    (0..s.len()).filter(|&i| s[i] >= from && s[i] < to).collect()
}

/// The bend of the scenario's guideway in centre-line arc length: [start, end).
fn bend() -> (f64, f64) {
    let g = *scenario().guideway();
    let c = g.centre_line();
    (c.bend_start(), c.bend_end())
}

#[test]
fn yaws_on_entering_and_keeps_oscillating_after_leaving() {
    let r = &ride().record;
    let gamma = col(r, "gamma");
    let (start, end) = bend();
    // Straight entry (well before the front heads reach the bend): no yaw.
    for &i in &rows_between(r, 0.0, start - 0.6) {
        assert!(gamma[i].abs() < 1e-6, "yaw {} rad before the bend", gamma[i]);
    }
    // Entering: yaw grows clockwise (negative).
    let entering = rows_between(r, start, start + 0.5);
    assert!(gamma[*entering.last().unwrap()] < -0.05, "no yaw on entering the bend");
    // Total yaw equals the bend angle (90 degrees clockwise).
    let angle = scenario().guideway().params().bend_angle;
    let last = *gamma.last().unwrap();
    assert!((last + angle).abs() < 2e-3, "total yaw {last} rad, bend {angle} rad");
    // After leaving: the yaw keeps oscillating about -90 degrees (the guidance forces have no
    // damping), with no decay between the first and the second half of the exit.
    let after = rows_between(r, end + 0.8, f64::INFINITY);
    let (a, b) = after.split_at(after.len() / 2);
    let swing = |rows: &[usize]| {
        let v: Vec<f64> = rows.iter().map(|&i| gamma[i] + angle).collect();
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let (first, second) = (swing(a), swing(b));
    assert!(first > 1e-5 && second > 1e-5, "no yaw oscillation after the bend: {first}, {second}");
    assert!(second > 0.3 * first, "yaw oscillation dies out: {first} then {second}");
}

/// The radius of the vehicle origin in steady cornering, predicted from the chord geometry
/// alone: heads at (+-d, +-w) in the body frame on rails of radii R_o (left heads) and R_i;
/// with the vehicle tangent to its circle of radius rho, a head's radius is
/// sqrt((rho +- w)^2 + d^2), and equal guidance stiffness on both sides balances the lateral
/// offsets: (r_outer - R_o) + (r_inner - R_i) = 0.
fn predicted_radius(d: f64, w: f64, r_outer: f64, r_inner: f64) -> f64 {
    let f = |rho: f64| {
        ((rho + w).powi(2) + d * d).sqrt() - r_outer + ((rho - w).powi(2) + d * d).sqrt() - r_inner
    };
    let (mut lo, mut hi) = (r_inner, r_outer);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn mass_centre_runs_on_a_smaller_radius_than_the_centre_line() {
    let r = &ride().record;
    let s = scenario();
    let p = s.guideway().params();
    let centre = 0.5 * (p.inner_radius + p.outer_radius);
    let head = &s.geometry().points()[s.geometry().point_index("magnet_front_left").unwrap()];
    let predicted =
        predicted_radius(head.position[0], head.position[1], p.outer_radius, p.inner_radius);
    assert!(predicted < centre - 0.04, "the prediction itself: {predicted}");
    let radius = col(r, "cm_radius");
    let (start, end) = bend();
    let mid = rows_between(r, start + 1.5, end - 1.5);
    assert!(mid.len() > 100);
    for &i in &mid {
        assert!(radius[i] < centre - 0.04, "mass centre at radius {} in the bend", radius[i]);
        assert!(
            (radius[i] - predicted).abs() < 2e-3,
            "radius {} vs predicted {predicted}",
            radius[i]
        );
    }
}

#[test]
fn air_gaps_stay_near_the_set_point_through_the_bend() {
    let r = &ride().record;
    let (start, end) = bend();
    let rows = rows_between(r, start - 0.5, end + 0.5);
    for m in MAGNETS {
        let gap = col(r, &format!("air_gap.{m}"));
        let eps = col(r, &format!("lateral_offset.{m}"));
        let worst = rows.iter().fold(0.0f64, |a, &i| a.max((gap[i] - 2.5e-3).abs()));
        assert!(worst < 30e-6, "{m}: gap {worst} m off the set point in the bend");
        // The controllers compensate the lift lost to a lateral offset of about 1 cm.
        let offset = rows.iter().fold(0.0f64, |a, &i| a.max(eps[i].abs()));
        assert!(offset > 5e-3 && offset < 0.02, "{m}: lateral offset {offset} m");
    }
    assert_eq!(ride().output.clamped_evaluations, 0, "an electromagnet left its valid range");
}

#[test]
fn encoder_follows_the_distance_travelled_and_its_edges_fall_on_piece_edges() {
    let r = &ride().record;
    let s = scenario();
    let pitch = s.encoder().pitch;
    for b in BARRIERS {
        let estimate = col(r, &format!("encoder_arc_length.{b}"));
        let truth = col(r, &format!("barrier_arc_length.{b}"));
        let level = col(r, &format!("encoder.{b}"));
        for i in 0..truth.len() {
            assert!((estimate[i] - truth[i]).abs() < pitch, "{b}: {} vs {}", estimate[i], truth[i]);
        }
        // The recorded level is high exactly where the barrier's true arc length lies between
        // two pieces: s0 + j p + l <= s < s0 + (j + 1) p.
        let (s0, l) = (s.encoder().start_offset, s.encoder().piece_length);
        for i in 0..truth.len() {
            let phase = (truth[i] - s0).rem_euclid(pitch);
            if (phase - l).abs() < 1e-6 || phase < 1e-6 || pitch - phase < 1e-6 {
                continue; // on an edge itself
            }
            let expected = if truth[i] >= s0 && phase >= l { 1.0 } else { 0.0 };
            assert_eq!(level[i], expected, "{b} at arc length {}", truth[i]);
        }
        assert!(level.contains(&0.0) && level.contains(&1.0));
    }
    let pos = col(r, "encoder_position");
    let track = col(r, "track_position");
    let worst = pos.iter().zip(&track).fold(0.0f64, |a, (p, t)| a.max((p - t).abs()));
    assert!(worst < 0.03, "vehicle position from the encoder {worst} m off");
}

#[test]
fn the_curve_ride_gets_the_curve_figures_and_none_of_the_straight_rides_zooms() {
    let dir = std::env::temp_dir().join(format!("maglev-curve-figures-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let written = maglev_report::write_run(&dir, &scenario(), ride()).unwrap();
    let names: Vec<String> =
        written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    for stem in [
        "fig16_path",
        "fig17_closeups",
        "yaw",
        "lateral_offsets",
        "air_gaps",
        "current_linkage",
        "voltage",
        "lift_force",
    ] {
        for ext in ["svg", "png"] {
            let name = format!("{stem}.{ext}");
            assert!(names.contains(&name), "{name} missing from {names:?}");
        }
    }
    // The straight ride's Figs. 10-15 (its zoom windows belong to its timeline) are not written.
    assert!(
        !names
            .iter()
            .any(|n| n.starts_with("fig1") && !n.starts_with("fig16") && !n.starts_with("fig17")),
        "{names:?}"
    );
    assert!(!dir.join("fig11_air_gap_front_left_zoom.svg").exists());
    // Each file once.
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "{names:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_vehicle_breaks_no_physical_limit() {
    // No stop contact while levitating, no lost lift-off, no lateral offset beyond the poles,
    // no amplifier held at its limit, never off the guideway.
    assert_eq!(ride().output.violations, []);
}
