//! The paper's straight ride on the sprung conveyor (`scenarios/sprung-straight-ride.json`,
//! `geometry/sprung-conveyor.json`: the carriage on four magnet modules, each on a vertical
//! spring-damper): the paper's statements hold as on the rigid conveyor, the suspension settles
//! where statics puts it, the recorded multibody columns are what their names say (finite
//! differences of the recorded coordinates), and a rigid vehicle run through the multibody
//! path gives the rows of the rigid path.

use std::path::Path;
use std::sync::OnceLock;

use maglev_dynamics::{MultibodyDynamics, TreeDynamics};
use maglev_sim::{run, DynamicsEngine, RecordedRun, Scenario, Simulation, TimeSeries};

const MAGNETS: [&str; 4] =
    ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"];
const MODULES: [&str; 4] =
    ["module_front_left", "module_front_right", "module_rear_left", "module_rear_right"];
const SET_POINT: f64 = 2.5e-3;

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name);
    Scenario::read(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn ride() -> &'static RecordedRun {
    static RIDE: OnceLock<RecordedRun> = OnceLock::new();
    RIDE.get_or_init(|| {
        let out = run(&scenario("sprung-straight-ride.json")).unwrap();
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

fn joint(name: &str) -> String {
    format!("joint.{name}")
}

/// The joint coordinate at which a module's spring carries its quarter of `carried` \[kg\]: the
/// spring force k (q - rest) balances the weight above it, q = rest + carried g / (4 k).
fn static_deflection(scenario: &Scenario, carried: f64) -> f64 {
    let joint = &scenario.geometry().bodies()[0].joint;
    joint.rest + carried * scenario.gravity() / (4.0 * joint.stiffness)
}

#[test]
fn rests_on_the_lower_stops_in_the_springs_until_levitation_starts() {
    let s = scenario("sprung-straight-ride.json");
    let r = &ride().record;
    for m in MAGNETS {
        for g in window(r, &gap(m), 0.0, 1.0) {
            assert!((g - 4.0e-3).abs() < 50e-6, "{m}: gap {g} m before lift-off");
        }
    }
    // The start is the static equilibrium: the carriage hangs still in the springs, each
    // carrying a quarter of the carriage.
    let expected = static_deflection(&s, s.geometry().mass());
    for b in MODULES {
        for q in window(r, &joint(b), 0.0, 1.0) {
            assert!((q - expected).abs() < 1e-9, "{b}: {q} m at rest, statics says {expected} m");
        }
    }
    for a in window(r, "vertical_acceleration", 0.0, 1.0) {
        assert!(a.abs() < 1e-6, "the carriage accelerates at {a} m/s^2 at rest");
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
        assert!(lowest > SET_POINT - 3e-6, "{m}: overshoot to {lowest} m");
        let settled = mean(&window(r, &gap(m), 1.45, 1.5));
        assert!((settled - SET_POINT).abs() < 10e-6, "{m}: {settled} m at 1.5 s");
        // The gap falls to the set point without passing it; the carriage, settling on its
        // springs behind the module, draws it back once (by tens of micrometres, not to where
        // it started), then it settles.
        let coarse: Vec<f64> = lift.chunks(20).map(mean).collect();
        let retreat = coarse.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        assert!(retreat < 50e-6, "{m}: the gap grows by {retreat} m during lift-off");
    }
}

#[test]
fn load_moves_all_gaps_equally_down_and_the_integrator_restores_them() {
    let s = scenario("sprung-straight-ride.json");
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
    // The springs settle where they carry the loaded carriage (the load is centred).
    let expected = static_deflection(&s, s.geometry().mass() + 25.0);
    for b in MODULES {
        let q = mean(&window(r, &joint(b), 1.95, 2.0));
        assert!((q - expected).abs() < 2e-5, "{b}: {q} m loaded, statics says {expected} m");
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
    // The propulsion accelerates the whole vehicle, modules included, at the requested rate.
    let a = window(r, "acceleration", 2.2, 2.8);
    assert!((mean(&a) - 1.0).abs() < 0.05, "acceleration {}", mean(&a));
}

#[test]
fn after_unloading_the_gaps_return_to_the_set_point_and_the_modules_settle() {
    let s = scenario("sprung-straight-ride.json");
    let r = &ride().record;
    for m in MAGNETS {
        let disturbed = window(r, &gap(m), 4.2, 4.4);
        let worst = disturbed.iter().fold(0.0f64, |a, g| a.max((g - SET_POINT).abs()));
        assert!(worst > 30e-6, "{m}: unloading should disturb the gap");
        for g in window(r, &gap(m), 4.5, 5.01) {
            assert!((g - SET_POINT).abs() < 10e-6, "{m}: {g} m after 4.5 s");
        }
    }
    let expected = static_deflection(&s, s.geometry().mass());
    for b in MODULES {
        for q in window(r, &joint(b), 4.8, 5.01) {
            assert!((q - expected).abs() < 5e-6, "{b}: {q} m at the end, statics {expected} m");
        }
        for v in window(r, &format!("joint_rate.{b}"), 4.8, 5.01) {
            // The modules' jitter from the 1 um sensor noise, a few 0.1 mm/s.
            assert!(v.abs() < 1.5e-3, "{b}: still moving at {v} m/s");
        }
    }
}

#[test]
fn the_multibody_columns_are_the_derivatives_of_the_recorded_coordinates() {
    let r = &ride().record;
    let dt = 1e-3;
    let t = r.column("time").unwrap();
    let z = r.column("z").unwrap();
    let acceleration = r.column("vertical_acceleration").unwrap();
    // Central differences of the recorded z and joint coordinates, away from the events (at
    // which the accelerations jump) and the sensor-noise-driven first second on the stops.
    let smooth = |time: f64| (2.6..2.9).contains(&time) || (3.3..4.1).contains(&time);
    let mut compared = 0;
    for k in 1..t.len() - 1 {
        if !smooth(t[k]) {
            continue;
        }
        let second = (z[k + 1] - 2.0 * z[k] + z[k - 1]) / (dt * dt);
        // The O(dt^2) error of the difference, with the carriage's bounce and the 5 kHz
        // control ripple: a few per cent of the signal, plus a floor.
        let tolerance = 0.05 * acceleration[k].abs() + 2e-3;
        assert!(
            (second - acceleration[k]).abs() < tolerance,
            "t = {} s: z'' is {second} m/s^2 by differences, {} m/s^2 recorded",
            t[k],
            acceleration[k]
        );
        compared += 1;
    }
    assert!(compared > 1000, "{compared} rows compared");
    // The joint rates carry the modules' jitter from the sensor noise, too fast for a central
    // difference at the 1 kHz of the record: their trapezoidal integral over the springs' two
    // big swings (the load step and the unloading) against the change of the coordinate.
    for b in MODULES {
        let q = r.column(&joint(b)).unwrap();
        let rate = r.column(&format!("joint_rate.{b}")).unwrap();
        for (from, to) in [(1.501, 1.8), (4.201, 4.5)] {
            let rows: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= from && t[k] <= to).collect();
            let (first, last) = (rows[0], rows[rows.len() - 1]);
            let integral: f64 = (first..last).map(|k| 0.5 * (rate[k] + rate[k + 1]) * dt).sum();
            let change = q[last] - q[first];
            assert!(change.abs() > 1e-3, "{b}: the spring should swing ({change} m)");
            assert!(
                (integral - change).abs() < 5e-3 * change.abs(),
                "{b}, {from}-{to} s: the rates integrate to {integral} m, the coordinate moved \
                 {change} m"
            );
        }
    }
}

#[test]
fn csv_has_the_multibody_columns() {
    let r = &ride().record;
    let names = r.names();
    assert!(names.contains(&"vertical_acceleration".to_string()));
    for b in MODULES {
        for q in ["joint", "joint_rate"] {
            let c = format!("{q}.{b}");
            assert!(names.contains(&c), "missing {c}");
        }
    }
    assert_eq!(
        r.width(),
        maglev_sim::recorded_columns(scenario("sprung-straight-ride.json").geometry())
    );
    // The rigid ride records none of them.
    let rigid = run(&scenario("straight-ride.json")).unwrap();
    assert!(rigid
        .record
        .names()
        .iter()
        .all(|n| !n.starts_with("joint") && n != "vertical_acceleration"));
}

#[test]
fn the_sprung_vehicle_breaks_no_physical_limit() {
    assert_eq!(ride().output.violations, []);
    // The engine a multibody scenario runs on without `engine`: the code generated for it.
    assert_eq!(ride().output.engine.name(), "generated");
}

/// The rigid conveyor through the multibody path (the recursive tree engine with no bodies,
/// six coordinates) against the rigid path (the generated single-body engine with its `stage`
/// fast path): the same rows, up to the rounding in which the two engines differ.
#[test]
fn a_rigid_vehicle_through_the_multibody_path_gives_the_rows_of_the_rigid_path() {
    let s = scenario("straight-ride.json");
    assert!(!s.geometry().is_multibody());
    let rigid = run(&s).unwrap();
    let engine = TreeDynamics::new(s.geometry());
    assert_eq!(engine.coordinate_count(), 6);
    let tree = Simulation::with_engine(&s, DynamicsEngine::Tree(Box::new(engine)))
        .unwrap()
        .run_in_memory()
        .unwrap();
    assert!(rigid.output.error().is_none() && tree.output.error().is_none());
    assert_eq!(tree.output.engine.name(), "custom");
    assert_eq!(rigid.record.names(), tree.record.names());
    assert_eq!(rigid.record.len(), tree.record.len());
    assert_eq!(rigid.output.violations, tree.output.violations);
    assert_eq!(rigid.output.state_events, tree.output.state_events);
    let names = rigid.record.names();
    for (k, name) in names.iter().enumerate() {
        let a: Vec<f64> = rigid.record.rows().map(|r| r[k]).collect();
        let b: Vec<f64> = tree.record.rows().map(|r| r[k]).collect();
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-3);
        let worst = a.iter().zip(&b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        // The engines agree to about 1e-15 per evaluation; over the 25 000 samples of the
        // closed loop the columns stay within 4e-9 of their range (the guidance forces, near
        // zero, the farthest).
        assert!(worst <= 1e-8 * scale, "{name}: differs by {worst} (scale {scale})");
    }
}

/// An engine of another tree with the same points, bodies and coordinate count (the rear
/// modules hung on the front ones instead of on the carriage) is refused: its M couples
/// coordinates that the geometry's tree, and so the plant's solver, keeps apart.
#[test]
fn an_engine_of_another_tree_is_refused() {
    let s = scenario("sprung-straight-ride.json");
    let other = s
        .geometry()
        .edited(|json| {
            json["bodies"][2]["parent"] = "module_front_left".into();
            json["bodies"][3]["parent"] = "module_front_right".into();
        })
        .unwrap();
    assert_eq!((other.bodies()[2].parent, other.bodies()[3].parent), (1, 2));
    let engine = TreeDynamics::new(&other);
    assert_eq!(engine.coordinate_count(), s.geometry().coordinate_count());
    let e = Simulation::with_engine(&s, DynamicsEngine::Tree(Box::new(engine)))
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("couples coordinates 6 and 8"), "{e}");
}
