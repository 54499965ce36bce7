//! The paper's first simulation (section IV, Figs. 10-15), run from `scenarios/straight-ride.json`:
//! the statements the paper makes about it, checked on the simulated data.

use std::path::Path;
use std::sync::OnceLock;

use maglev_sim::Scenario;
use maglev_sim::TimeSeries;
use maglev_sim::{run, RecordedRun};

const MAGNETS: [&str; 4] =
    ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"];
const SET_POINT: f64 = 2.5e-3;

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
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

/// Values of `column` for t in [from, to).
fn window(record: &TimeSeries, column: &str, from: f64, to: f64) -> Vec<f64> {
    let t = record.column("time").unwrap();
    let v = record.column(column).unwrap_or_else(|| panic!("no column {column}"));
    t.iter().zip(v).filter(|(&t, _)| t >= from && t < to).map(|(_, v)| v).collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn gap(name: &str) -> String {
    format!("air_gap.{name}")
}

#[test]
fn rests_on_the_lower_stops_until_levitation_starts() {
    let r = &ride().record;
    for m in MAGNETS {
        for g in window(r, &gap(m), 0.0, 1.0) {
            assert!((g - 4.0e-3).abs() < 50e-6, "{m}: gap {g} m before lift-off");
        }
    }
    assert!(window(r, "speed", 0.0, 1.0).iter().all(|v| v.abs() < 1e-9));
    assert!(window(r, "speed", 1.0, 2.0).iter().all(|v| v.abs() < 1e-3));
}

#[test]
fn reaches_the_set_point_after_lift_off_without_overshoot() {
    let r = &ride().record;
    for m in MAGNETS {
        let lift = window(r, &gap(m), 1.0, 1.5);
        let lowest = lift.iter().copied().fold(f64::INFINITY, f64::min);
        // Sensor noise (1 um rms) makes the controlled gap jitter by a fraction of a micrometre.
        assert!(lowest > SET_POINT - 3e-6, "{m}: overshoot to {lowest} m");
        let settled = mean(&window(r, &gap(m), 1.45, 1.5));
        assert!((settled - SET_POINT).abs() < 10e-6, "{m}: {settled} m at 1.5 s");
        // The gap falls monotonically (up to noise) from the stop to the set point.
        let coarse: Vec<f64> = lift.chunks(20).map(mean).collect();
        assert!(coarse.windows(2).all(|w| w[1] <= w[0] + 2e-6), "{m}: gap not monotone");
    }
}

#[test]
fn load_moves_all_gaps_equally_down_and_the_integrator_restores_them() {
    let r = &ride().record;
    let rise: Vec<f64> = MAGNETS
        .iter()
        .map(|m| {
            let peak = window(r, &gap(m), 1.5, 1.7).iter().copied().fold(0.0, f64::max);
            peak - mean(&window(r, &gap(m), 1.4, 1.5))
        })
        .collect();
    for (m, d) in MAGNETS.iter().zip(&rise) {
        assert!(*d > 30e-6, "{m}: the load should push the gap open (rise {d} m)");
        assert!((d - mean(&rise)).abs() < 0.05 * mean(&rise), "{m}: unequal rise {rise:?}");
    }
    for angle in ["alpha", "beta"] {
        let worst = window(r, angle, 1.5, 2.0).iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(worst < 2e-5, "{angle} reaches {worst} rad under the centred load");
    }
    for m in MAGNETS {
        let back = mean(&window(r, &gap(m), 1.9, 2.0));
        assert!((back - SET_POINT).abs() < 10e-6, "{m}: {back} m before the drive starts");
    }
}

#[test]
fn front_gaps_shrink_while_accelerating_and_grow_while_braking() {
    let r = &ride().record;
    let change = |m: &str, at: f64| {
        mean(&window(r, &gap(m), at, at + 0.05)) - mean(&window(r, &gap(m), at - 0.05, at))
    };
    for (front, rear) in [(MAGNETS[0], MAGNETS[2]), (MAGNETS[1], MAGNETS[3])] {
        assert!(change(front, 2.0) < -3e-6 && change(rear, 2.0) > 3e-6, "accelerating");
        assert!(change(front, 3.0) > 3e-6 && change(rear, 3.0) < -3e-6, "braking");
    }
    let speed = window(r, "speed", 2.95, 3.0);
    assert!((mean(&speed) - 1.0).abs() < 0.06, "top speed {}", mean(&speed));
    let v_end = window(r, "speed", 4.5, 5.0);
    assert!(v_end.iter().all(|v| v.abs() < 1e-3), "not at standstill after braking");
    let a = window(r, "acceleration", 2.2, 2.8);
    assert!((mean(&a) - 1.0).abs() < 0.05, "acceleration {}", mean(&a));
}

#[test]
fn after_unloading_the_gaps_return_to_the_set_point_and_stay() {
    let r = &ride().record;
    for m in MAGNETS {
        let disturbed = window(r, &gap(m), 4.2, 4.4);
        let worst = disturbed.iter().fold(0.0f64, |a, g| a.max((g - SET_POINT).abs()));
        assert!(worst > 30e-6, "{m}: unloading should disturb the gap");
        for g in window(r, &gap(m), 4.5, 5.01) {
            assert!((g - SET_POINT).abs() < 10e-6, "{m}: {g} m after 4.5 s");
        }
    }
}

#[test]
fn same_seed_gives_identical_output_and_another_seed_does_not() {
    let a = maglev_report::csv(&ride().record);
    let again = run(&scenario()).unwrap();
    assert!(a == maglev_report::csv(&again.record), "same seed, different output");
    let other = scenario().edited(|json| json["seed"] = (scenario().seed() + 1).into()).unwrap();
    let b = run(&other).unwrap();
    assert!(a != maglev_report::csv(&b.record));
}

/// Recording does not touch the integration: a row's plant evaluation serves as the next
/// step's first RK4 stage, so the rows of a coarser output rate must have the same bits as the
/// matching rows of the full ride (whose rows are taken ten times as often).
#[test]
fn recorded_rows_do_not_change_the_ride() {
    let coarse = scenario().edited(|json| json["output_rate"] = 100.0.into()).unwrap();
    let coarse = run(&coarse).unwrap();
    assert!(coarse.output.error().is_none(), "{:?}", coarse.output.stop);
    let fine = &ride().record;
    assert_eq!(coarse.record.names(), fine.names());
    let mut compared = 0;
    for row in coarse.record.rows() {
        let twin = fine.rows().find(|r| r[0] == row[0]).expect("the fine ride has the row");
        for (k, (a, b)) in row.iter().zip(twin).enumerate() {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "t = {} s, column {}: {a} against {b}",
                row[0],
                fine.names()[k]
            );
        }
        compared += 1;
    }
    assert!(compared >= 500, "{compared} rows compared");
}

#[test]
fn csv_has_the_columns_of_the_conventions() {
    let r = &ride().record;
    for c in ["time", "x", "y", "z", "alpha", "beta", "gamma", "speed", "acceleration"] {
        assert!(r.names().iter().any(|x| x == c), "missing {c}");
    }
    for m in MAGNETS {
        for q in ["air_gap", "lateral_offset", "current_linkage", "voltage", "lift_force"] {
            let c = format!("{q}.{m}");
            assert!(r.names().contains(&c), "missing {c}");
        }
    }
    assert_eq!(r.len(), 5001);
}

#[test]
fn the_vehicle_breaks_no_physical_limit() {
    // No stop contact while levitating, no lost lift-off, no lateral offset beyond the poles,
    // no amplifier held at its limit, never off the guideway.
    assert_eq!(ride().output.violations, []);
}
