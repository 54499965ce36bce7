//! The recursive tree engine (`TreeDynamics`) against MuJoCo's values for the two-body
//! reference vehicle, against the single-body reference data and engines, and against the
//! conservation laws: a free tree keeps its energy, a damped one loses it.

mod common;

use std::path::Path;

use maglev_dynamics::{
    Conveyor, DVector, Equations, Geometry, InertialParameters, Matrix3, MultibodyDynamics,
    PointKinematics, ReferenceDynamics, State, StateFile, TapeDynamics, TreeDynamics, TreeState,
    Vector3, Vector6, VehicleDynamics,
};
use serde_json::{json, Value};

fn two_body_geometry() -> Geometry {
    Geometry::read(&common::reference_data_dir().join("two-body.json")).unwrap()
}

/// The recursive engine's disagreements with the cases of `cases_file`.
fn mismatches(geometry: &Geometry, cases_file: &str, geometry_file: &str) -> Vec<String> {
    common::tree_mismatches(&TreeDynamics::new(geometry), geometry, cases_file, geometry_file)
}

/// The corrected reference data's loads are bodies that can exist (principal moments that
/// obey the triangle inequality): the state reader takes every case as `maglev dynamics`
/// would, and every second case has a load.
#[test]
fn the_state_reader_reads_every_case_of_the_reference_data() {
    let geometry = two_body_geometry();
    let path = common::reference_data_dir().join("two-body-cases.json");
    let file: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut loads = 0;
    for i in 0..12 {
        let text = file["cases"][i]["state"].to_string();
        let state = StateFile::parse_for(Path::new("case.json"), &text, &geometry)
            .unwrap_or_else(|e| panic!("case {i}: {e}"));
        loads += usize::from(state.load.is_some());
    }
    assert_eq!(loads, 6);
}

#[test]
fn the_tree_engine_matches_mujoco_on_the_two_body_vehicle() {
    let geometry = two_body_geometry();
    assert_eq!(geometry.coordinate_count(), 7);
    let m = mismatches(&geometry, "two-body-cases.json", "two-body.json");
    assert!(m.is_empty(), "{} disagreements:\n{}", m.len(), m.join("\n"));
}

#[test]
fn the_tree_engine_matches_the_single_body_reference_data() {
    let m =
        mismatches(&common::reference_geometry(), "test-vehicle-cases.json", "test-vehicle.json");
    assert!(m.is_empty(), "{} disagreements:\n{}", m.len(), m.join("\n"));
}

#[test]
fn the_comparison_fails_when_the_engine_is_wrong() {
    // The same check, on a tray 1 % heavier than the reference data's: it must fail.
    let geometry = common::tweaked(&two_body_geometry(), "/bodies/0/mass", |m| m * 1.01);
    assert!(!mismatches(&geometry, "two-body-cases.json", "two-body.json").is_empty());
    let geometry = two_body_geometry()
        .edited(|json| {
            let damping = json["bodies"][0]["joint"]["damping"].as_f64().unwrap_or(0.0);
            json["bodies"][0]["joint"]["damping"] = (damping + 1.0).into();
        })
        .unwrap();
    assert!(!mismatches(&geometry, "two-body-cases.json", "two-body.json").is_empty());
}

/// splitmix64, uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn close(what: &str, a: f64, b: f64, scale: f64) {
    assert!((a - b).abs() <= 1e-11 * scale.max(1.0), "{what}: {a:e} vs {b:e}");
}

#[test]
fn on_a_single_body_the_tree_engine_agrees_with_the_three_engines() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    let geometry = Geometry::read(&path).unwrap();
    let tree = TreeDynamics::new(&geometry);
    assert_eq!(tree.coordinate_count(), 6);
    let engines: [Box<dyn VehicleDynamics>; 3] = [
        Box::new(Conveyor::new()),
        Box::new(TapeDynamics::new(&geometry).unwrap()),
        Box::new(ReferenceDynamics::new(&geometry)),
    ];
    let mut rng = Rng(11);
    let n = geometry.points().len();
    for _ in 0..50 {
        let state = State {
            coordinates: Vector6::from_fn(|i, _| rng.next() * if i < 3 { 3.0 } else { 1.5 }),
            rates: Vector6::from_fn(|_, _| rng.next() * 2.0),
        };
        let tree_state = TreeState {
            coordinates: DVector::from_column_slice(state.coordinates.as_slice()),
            rates: DVector::from_column_slice(state.rates.as_slice()),
        };
        let parameters = InertialParameters {
            mass: 80.0 + 30.0 * rng.next().abs(),
            first_moment: Vector3::from_fn(|_, _| rng.next() * 5.0),
            inertia: Matrix3::new(14.0, 0.3, -0.2, 0.3, 15.0, 0.1, -0.2, 0.1, 27.0),
        };
        let forces: Vec<Vector3<f64>> =
            (0..n).map(|_| Vector3::from_fn(|_, _| rng.next() * 300.0)).collect();
        let got = tree.evaluate(&parameters, &tree_state, &forces, 9.81);
        let mut kin = vec![PointKinematics::default(); n];
        tree.point_kinematics(&tree_state, &mut kin);
        for engine in &engines {
            let mut want = Equations::default();
            engine.equations(&parameters, &state, &forces, 9.81, &mut want);
            for i in 0..6 {
                for j in 0..6 {
                    close("M", got.mass_matrix[(i, j)], want.mass_matrix[(i, j)], 100.0);
                }
                close("k", got.gyroscopic[i], want.gyroscopic[i], 100.0);
                close("g", got.generalized_forces[i], want.generalized_forces[i], 1000.0);
            }
            let mut want_kin = vec![PointKinematics::default(); n];
            engine.point_kinematics(&state, &mut want_kin);
            for (a, b) in kin.iter().zip(&want_kin) {
                assert!((a.position - b.position).abs().max() < 1e-12);
                assert!((a.velocity - b.velocity).abs().max() < 1e-12);
            }
        }
    }
}

/// A three-level tree with every joint type: a tray on a revolute joint about a skew axis, an
/// arm sliding on the tray, a pendulum on the arm, a fixed bracket on the vehicle; springs
/// and dampers only if `sprung`.
fn tree_geometry(sprung: bool, damped: bool) -> Geometry {
    let spring = |k: f64, c: f64| {
        let mut j = serde_json::Map::new();
        if sprung {
            j.insert("stiffness".into(), json!(k));
            j.insert("rest".into(), json!(0.2));
        }
        if damped {
            j.insert("damping".into(), json!(c));
        }
        j
    };
    let joint = |kind: &str, axis: [f64; 3], position: [f64; 3], k: f64, c: f64| {
        let mut j = spring(k, c);
        j.insert("type".into(), json!(kind));
        j.insert("axis".into(), json!(axis));
        j.insert("position".into(), json!(position));
        Value::Object(j)
    };
    let s = 1.0 / 3f64.sqrt();
    let v = json!({
        "name": "tree",
        "vehicle": { "mass": 80.0, "inertia": [[13.91, 0.2, 0], [0.2, 14.06, 0], [0, 0, 26.49]] },
        "bodies": [
            { "name": "tray", "parent": "vehicle",
              "joint": joint("revolute", [s, s, s], [0.1, 0.0, 0.18], 900.0, 25.0),
              "mass": 6.0, "center_of_mass": [0.02, 0.01, 0.05],
              "inertia": [[0.40, 0, 0.01], [0, 0.30, 0], [0.01, 0, 0.62]] },
            { "name": "bracket", "parent": "vehicle",
              "joint": { "type": "fixed", "position": [0.3, -0.2, -0.1] },
              "mass": 2.0, "center_of_mass": [0.05, 0, 0],
              "inertia": [[0.02, 0, 0], [0, 0.03, 0], [0, 0, 0.04]] },
            { "name": "arm", "parent": "tray",
              "joint": joint("prismatic", [0.0, 0.6, 0.8], [0.1, 0.0, 0.1], 400.0, 10.0),
              "mass": 1.5, "center_of_mass": [0, 0.1, 0.02],
              "inertia": [[0.012, 0, 0], [0, 0.011, 0.001], [0, 0.001, 0.012]] },
            { "name": "pendulum", "parent": "arm",
              "joint": joint("revolute", [0.0, 1.0, 0.0], [0.0, 0.2, 0.0], 50.0, 2.0),
              "mass": 0.8, "center_of_mass": [0, 0, -0.3],
              "inertia": [[0.006, 0, 0], [0, 0.006, 0], [0, 0, 0.001]] }
        ],
        "points": [
            { "name": "magnet", "kind": "support_magnet", "position": [0.5, 0.5, -0.08] },
            { "name": "tip", "kind": "sensor", "body": "pendulum", "position": [0.0, 0.0, -0.35] }
        ]
    });
    Geometry::parse(Path::new("tree.json"), &v.to_string()).unwrap()
}

fn random_state(rng: &mut Rng, n: usize) -> TreeState {
    TreeState {
        coordinates: DVector::from_fn(n, |i, _| rng.next() * if i < 3 { 2.0 } else { 1.2 }),
        rates: DVector::from_fn(n, |_, _| rng.next() * 1.5),
    }
}

#[test]
fn the_mass_matrix_gives_the_kinetic_energy_of_every_body() {
    // 1/2 Yd^T M Yd (M by composite inertias) equals the sum of 1/2 v^T I v over the bodies
    // (their velocities by the forward pass); M is symmetric and positive definite.
    let geometry = tree_geometry(true, true);
    let tree = TreeDynamics::new(&geometry);
    assert_eq!(tree.coordinate_count(), 9);
    let parameters = InertialParameters::of_geometry(&geometry);
    let mut rng = Rng(5);
    for _ in 0..50 {
        let state = random_state(&mut rng, 9);
        let eq = tree.evaluate(&parameters, &state, &[Vector3::zeros(); 2], 9.81);
        let m = &eq.mass_matrix;
        assert!((m - m.transpose()).abs().max() < 1e-12);
        assert!(m.clone().cholesky().is_some());
        let from_m = 0.5 * state.rates.dot(&(m * &state.rates));
        close("T", from_m, tree.kinetic_energy(&parameters, &state), 100.0);
    }
}

/// The derivative of (Y, Yd): (Yd, M^-1 (g - k)).
fn derivative(
    tree: &TreeDynamics,
    p: &InertialParameters,
    s: &TreeState,
    g0: f64,
) -> (DVector<f64>, DVector<f64>) {
    let forces = vec![Vector3::zeros(); tree.points().len()];
    let ydd = tree.evaluate(p, s, &forces, g0).accelerations().unwrap();
    (s.rates.clone(), ydd)
}

fn rk4_step(
    tree: &TreeDynamics,
    p: &InertialParameters,
    s: &TreeState,
    h: f64,
    g0: f64,
) -> TreeState {
    let at = |base: &TreeState, k: &(DVector<f64>, DVector<f64>), f: f64| TreeState {
        coordinates: &base.coordinates + &k.0 * f,
        rates: &base.rates + &k.1 * f,
    };
    let k1 = derivative(tree, p, s, g0);
    let k2 = derivative(tree, p, &at(s, &k1, h / 2.0), g0);
    let k3 = derivative(tree, p, &at(s, &k2, h / 2.0), g0);
    let k4 = derivative(tree, p, &at(s, &k3, h), g0);
    TreeState {
        coordinates: &s.coordinates + (&k1.0 + &k2.0 * 2.0 + &k3.0 * 2.0 + &k4.0) * (h / 6.0),
        rates: &s.rates + (&k1.1 + &k2.1 * 2.0 + &k3.1 * 2.0 + &k4.1) * (h / 6.0),
    }
}

/// 1/2 Yd^T M Yd, the kinetic energy from the mass matrix.
fn kinetic_energy(tree: &TreeDynamics, p: &InertialParameters, s: &TreeState) -> f64 {
    let eq = tree.evaluate(p, s, &vec![Vector3::zeros(); tree.points().len()], 0.0);
    0.5 * s.rates.dot(&(&eq.mass_matrix * &s.rates))
}

#[test]
fn a_free_tree_conserves_its_energy() {
    // No gravity, springs or damping: the kinetic energy stays constant while every
    // coordinate moves (k is right, or the energy drifts).
    let geometry = tree_geometry(false, false);
    let tree = TreeDynamics::new(&geometry);
    let p = InertialParameters::of_geometry(&geometry);
    let mut state = random_state(&mut Rng(21), 9);
    state.rates *= 2.0;
    let start = state.clone();
    let e0 = kinetic_energy(&tree, &p, &state);
    for _ in 0..2000 {
        state = rk4_step(&tree, &p, &state, 1e-3, 0.0);
    }
    let e1 = kinetic_energy(&tree, &p, &state);
    assert!((e1 - e0).abs() < 1e-8 * e0, "{e0} -> {e1}");
    // The joints did move a good deal.
    let moved = (&state.coordinates - &start.coordinates).rows(6, 3).abs().min();
    assert!(moved > 0.05, "{}", state.coordinates);
    // A wrong k (the joints' entries dropped) breaks the conservation: the check can fail.
    let e_wrong = {
        let mut s = start.clone();
        for _ in 0..2000 {
            let forces = vec![Vector3::zeros(); 2];
            let mut eq = tree.evaluate(&p, &s, &forces, 0.0);
            for i in 6..9 {
                eq.gyroscopic[i] = 0.0;
            }
            let ydd = eq.accelerations().unwrap();
            s.coordinates += &s.rates * 1e-3;
            s.rates += ydd * 1e-3;
        }
        kinetic_energy(&tree, &p, &s)
    };
    assert!((e_wrong - e0).abs() > 1e-3 * e0, "{e0} -> {e_wrong}");
}

#[test]
fn with_gravity_and_springs_the_total_energy_is_conserved() {
    let geometry = tree_geometry(true, false);
    let tree = TreeDynamics::new(&geometry);
    let p = InertialParameters::of_geometry(&geometry).with_load(&maglev_dynamics::Load {
        mass: 20.0,
        position: Vector3::new(0.1, -0.05, 0.2),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.5, 0.6, 0.7)),
    });
    let mut state = random_state(&mut Rng(8), 9);
    let total = |s: &TreeState| kinetic_energy(&tree, &p, s) + tree.potential_energy(&p, s, 9.81);
    let e0 = total(&state);
    let scale = kinetic_energy(&tree, &p, &state) + 100.0;
    for _ in 0..4000 {
        state = rk4_step(&tree, &p, &state, 2.5e-4, 9.81);
    }
    let e1 = total(&state);
    assert!((e1 - e0).abs() < 1e-8 * scale, "{e0} -> {e1}");
}

#[test]
fn with_damping_the_energy_decays_by_what_the_dampers_dissipate() {
    // No gravity or springs: dT/dt = -sum c q'^2 over the joints, so T falls at every step
    // and its loss equals the dissipated work (trapezoidal rule along the steps).
    let geometry = tree_geometry(false, true);
    let tree = TreeDynamics::new(&geometry);
    let p = InertialParameters::of_geometry(&geometry);
    let damping = [(6, 25.0), (7, 10.0), (8, 2.0)];
    let power =
        |s: &TreeState| -> f64 { damping.iter().map(|&(i, c)| c * s.rates[i].powi(2)).sum() };
    let mut state = random_state(&mut Rng(3), 9);
    let mut energy = kinetic_energy(&tree, &p, &state);
    let e0 = energy;
    let h = 2.5e-4;
    let mut dissipated = 0.0;
    for step in 0..4000 {
        let next = rk4_step(&tree, &p, &state, h, 0.0);
        dissipated += 0.5 * h * (power(&state) + power(&next));
        state = next;
        let e = kinetic_energy(&tree, &p, &state);
        assert!(e < energy, "step {step}: {energy} -> {e}");
        energy = e;
    }
    assert!(dissipated > 0.2, "{dissipated}");
    let lost = e0 - energy;
    assert!((lost - dissipated).abs() < 1e-4 * dissipated, "lost {lost}, dissipated {dissipated}");
}

#[test]
fn the_points_of_every_body_move_as_their_positions_change() {
    // Velocity = d/dt position, by central differences along the rates.
    let geometry = tree_geometry(true, true);
    let tree = TreeDynamics::new(&geometry);
    let mut rng = Rng(17);
    for _ in 0..20 {
        let state = random_state(&mut rng, 9);
        let h = 1e-6;
        let shifted = |f: f64| TreeState {
            coordinates: &state.coordinates + &state.rates * f,
            rates: state.rates.clone(),
        };
        let mut kin = [PointKinematics::default(); 2];
        let (mut ahead, mut behind) =
            ([PointKinematics::default(); 2], [PointKinematics::default(); 2]);
        tree.point_kinematics(&state, &mut kin);
        tree.point_kinematics(&shifted(h), &mut ahead);
        tree.point_kinematics(&shifted(-h), &mut behind);
        for i in 0..2 {
            let difference = (ahead[i].position - behind[i].position) / (2.0 * h);
            assert!((difference - kin[i].velocity).abs().max() < 1e-7, "point {i}");
        }
    }
}

#[test]
fn the_single_body_tape_engine_refuses_a_tree() {
    let e = TapeDynamics::new(&two_body_geometry()).unwrap_err();
    assert!(e.to_string().contains("TreeTape"), "{e}");
}
