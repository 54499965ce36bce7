//! The derived engines for trees (the tape engine `TreeTape`; the generated engines of the
//! build script) against MuJoCo's values for the two-body vehicle and against the recursive
//! engine on random trees.

mod common;

use std::path::Path;

use common::trees::{random_tree_json, SplitMix};
use maglev_dynamics::{forward_dynamics_derivatives, EquationPartials, PointJacobian};
use maglev_dynamics::{
    DVector, Geometry, InertialParameters, Load, Matrix3, MultibodyDynamics, PointKinematics,
    TreeDynamics, TreeState, TreeTape, Vector3,
};

fn two_body_geometry() -> Geometry {
    Geometry::read(&common::reference_data_dir().join("two-body.json")).unwrap()
}

#[test]
fn the_tree_tape_matches_mujoco_on_the_two_body_vehicle() {
    let geometry = two_body_geometry();
    let engine = TreeTape::new(&geometry).unwrap();
    let m = common::tree_mismatches(&engine, &geometry, "two-body-cases.json", "two-body.json");
    assert!(m.is_empty(), "{} disagreements:\n{}", m.len(), m.join("\n"));
}

#[test]
fn the_comparison_with_mujoco_fails_for_a_wrong_tree() {
    let geometry =
        common::tweaked(&two_body_geometry(), "/bodies/0/center_of_mass/0", |x| x + 0.001);
    let engine = TreeTape::new(&geometry).unwrap();
    let m = common::tree_mismatches(&engine, &geometry, "two-body-cases.json", "two-body.json");
    assert!(!m.is_empty());
}

fn random_state(rng: &mut SplitMix, n: usize) -> TreeState {
    TreeState {
        coordinates: DVector::from_fn(n, |i, _| rng.next() * if i < 3 { 2.0 } else { 1.2 }),
        rates: DVector::from_fn(n, |_, _| rng.next() * 1.5),
    }
}

fn random_parameters(rng: &mut SplitMix, geometry: &Geometry) -> InertialParameters {
    InertialParameters::of_geometry(geometry).with_load(&Load {
        mass: rng.range(0.0, 30.0),
        position: Vector3::new(rng.next() * 0.3, rng.next() * 0.3, rng.next() * 0.3),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.5, 0.6, 0.8)),
    })
}

/// Largest difference between two engines over `states` random states, relative to the
/// size of the recursive engine's values.
fn largest_difference(
    derived: &dyn MultibodyDynamics,
    recursive: &TreeDynamics,
    geometry: &Geometry,
    rng: &mut SplitMix,
    states: usize,
) -> f64 {
    let n = recursive.coordinate_count();
    assert_eq!(derived.coordinate_count(), n);
    assert_eq!(derived.point_bodies(), recursive.point_bodies());
    let mut worst: f64 = 0.0;
    let mut relative = |a: f64, b: f64, scale: f64| {
        worst = worst.max((a - b).abs() / scale.max(1.0));
    };
    for _ in 0..states {
        let parameters = random_parameters(rng, geometry);
        let state = random_state(rng, n);
        let forces: Vec<Vector3<f64>> = (0..geometry.points().len())
            .map(|_| Vector3::new(rng.next(), rng.next(), rng.next()) * 50.0)
            .collect();
        let a = derived.evaluate(&parameters, &state, &forces, 9.81);
        let b = recursive.evaluate(&parameters, &state, &forces, 9.81);
        let scale = b.mass_matrix.amax();
        for (x, y) in a.mass_matrix.iter().zip(b.mass_matrix.iter()) {
            relative(*x, *y, scale);
        }
        let scale = b.gyroscopic.amax().max(b.generalized_forces.amax());
        for (x, y) in a.gyroscopic.iter().zip(b.gyroscopic.iter()) {
            relative(*x, *y, scale);
        }
        for (x, y) in a.generalized_forces.iter().zip(b.generalized_forces.iter()) {
            relative(*x, *y, scale);
        }
        let points = geometry.points().len();
        let (mut ka, mut kb) =
            (vec![PointKinematics::default(); points], vec![PointKinematics::default(); points]);
        derived.point_kinematics(&state, &mut ka);
        recursive.point_kinematics(&state, &mut kb);
        for (x, y) in ka.iter().zip(&kb) {
            for k in 0..3 {
                relative(x.position[k], y.position[k], 1.0);
                relative(x.velocity[k], y.velocity[k], y.velocity.amax());
            }
        }
    }
    worst
}

#[test]
fn the_tree_tape_agrees_with_the_recursive_engine_on_random_trees() {
    let mut rng = SplitMix(2026);
    for tree in 0..40 {
        let bodies = 1 + tree % 7;
        let json = random_tree_json(&mut rng, &format!("random-{tree}"), bodies);
        let path = format!("random-{tree}.json");
        let geometry = Geometry::parse(Path::new(&path), &json).unwrap();
        let tape = TreeTape::new(&geometry).unwrap_or_else(|e| panic!("tree {tree}: {e}"));
        let recursive = TreeDynamics::new(&geometry);
        let worst = largest_difference(&tape, &recursive, &geometry, &mut rng, 5);
        assert!(
            worst < 1e-10,
            "tree {tree} ({bodies} bodies): relative difference {worst:e}\n{json}"
        );
    }
}

/// The build script's fixtures, each in its own module (every generated file names the
/// dynamics crate `dynamics`).
mod generated {
    use crate::common::fixture;
    fixture!(two_body, "two-body.rs", TwoBody);
    fixture!(random_tree_0, "random-tree-0.rs", RandomTree0);
    fixture!(random_tree_1, "random-tree-1.rs", RandomTree1);
    fixture!(random_tree_2, "random-tree-2.rs", RandomTree2);
    fixture!(chain_4, "chain-4.rs", Chain4);
}

fn out_dir_geometry(name: &str) -> Geometry {
    Geometry::read(&Path::new(env!("OUT_DIR")).join(format!("{name}.json"))).unwrap()
}

#[test]
fn the_generated_two_body_engine_matches_mujoco() {
    let geometry = two_body_geometry();
    assert!(generated::TwoBody::was_generated_from(&geometry));
    let engine = generated::TwoBody::new();
    let m = common::tree_mismatches(&engine, &geometry, "two-body-cases.json", "two-body.json");
    assert!(m.is_empty(), "{} disagreements:\n{}", m.len(), m.join("\n"));
}

#[test]
fn generated_engines_agree_with_the_recursive_engine_on_random_trees_and_a_chain() {
    let engines: [(&str, Box<dyn MultibodyDynamics>); 4] = [
        ("random-tree-0", Box::new(generated::RandomTree0::new())),
        ("random-tree-1", Box::new(generated::RandomTree1::new())),
        ("random-tree-2", Box::new(generated::RandomTree2::new())),
        ("chain-4", Box::new(generated::Chain4::new())),
    ];
    let mut rng = SplitMix(7);
    for (name, engine) in engines {
        let geometry = out_dir_geometry(name);
        assert_eq!(engine.name(), geometry.name());
        let recursive = TreeDynamics::new(&geometry);
        let worst = largest_difference(engine.as_ref(), &recursive, &geometry, &mut rng, 50);
        assert!(worst < 1e-10, "{name}: relative difference {worst:e}");
    }
    assert!(generated::RandomTree2::was_generated_from(&out_dir_geometry("random-tree-2")));
}

#[test]
fn the_sprung_conveyor_engines_agree_with_the_recursive_engine() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json");
    let geometry = Geometry::read(&path).unwrap();
    assert_eq!(geometry.coordinate_count(), 10);
    let recursive = TreeDynamics::new(&geometry);
    let mut rng = SplitMix(8);
    let generated = maglev_dynamics::SprungConveyor::new();
    assert!(maglev_dynamics::SprungConveyor::was_generated_from(&geometry));
    assert!(maglev_dynamics::generated_tree_engine(&geometry).is_some());
    let worst = largest_difference(&generated, &recursive, &geometry, &mut rng, 100);
    assert!(worst < 1e-10, "generated: relative difference {worst:e}");
    let tape = TreeTape::new(&geometry).unwrap();
    let worst = largest_difference(&tape, &recursive, &geometry, &mut rng, 100);
    assert!(worst < 1e-10, "tape: relative difference {worst:e}");
}

#[test]
fn a_generated_tree_engine_knows_its_geometry_to_the_last_number() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json");
    let geometry = Geometry::read(&path).unwrap();
    let fixed = geometry
        .edited(|json| {
            let position = json["bodies"][0]["joint"]["position"].clone();
            json["bodies"][0]["joint"] =
                serde_json::json!({ "type": "fixed", "position": position });
        })
        .unwrap();
    let other_body =
        geometry.edited(|json| json["points"][0]["body"] = "module_front_right".into()).unwrap();
    assert_eq!(other_body.point_body(0), 2);
    let changes = [
        common::tweaked(&geometry, "/bodies/1/joint/stiffness", |k| k + 1e-9),
        common::tweaked(&geometry, "/bodies/3/mass", |m| m * (1.0 + f64::EPSILON)),
        other_body,
        fixed,
    ];
    for (i, g) in changes.iter().enumerate() {
        assert!(g != &geometry, "change {i}");
        assert!(!maglev_dynamics::SprungConveyor::was_generated_from(g), "change {i}");
        assert!(maglev_dynamics::generated_tree_engine(g).is_none(), "change {i}");
    }
    // The vehicle's own mass and inertia are run-time inputs.
    let g = common::tweaked(&geometry, "/vehicle/mass", |m| m + 10.0);
    assert!(maglev_dynamics::SprungConveyor::was_generated_from(&g));
}

/// One RK4 step of the free motion (no point forces) of `engine`.
fn rk4_step(
    engine: &dyn MultibodyDynamics,
    p: &InertialParameters,
    s: &TreeState,
    h: f64,
    g0: f64,
) -> TreeState {
    let forces = vec![Vector3::zeros(); engine.points().len()];
    let derivative = |s: &TreeState| {
        let ydd = engine.evaluate(p, s, &forces, g0).accelerations().unwrap();
        (s.rates.clone(), ydd)
    };
    let at = |k: &(DVector<f64>, DVector<f64>), f: f64| TreeState {
        coordinates: &s.coordinates + &k.0 * f,
        rates: &s.rates + &k.1 * f,
    };
    let k1 = derivative(s);
    let k2 = derivative(&at(&k1, h / 2.0));
    let k3 = derivative(&at(&k2, h / 2.0));
    let k4 = derivative(&at(&k3, h));
    TreeState {
        coordinates: &s.coordinates + (&k1.0 + &k2.0 * 2.0 + &k3.0 * 2.0 + &k4.0) * (h / 6.0),
        rates: &s.rates + (&k1.1 + &k2.1 * 2.0 + &k3.1 * 2.0 + &k4.1) * (h / 6.0),
    }
}

/// The generalised momenta M Yd; the first three are the whole tree's linear momentum in the
/// inertial frame (dT/dx' = P_x).
fn momenta(engine: &dyn MultibodyDynamics, p: &InertialParameters, s: &TreeState) -> DVector<f64> {
    let eq = engine.evaluate(p, s, &vec![Vector3::zeros(); engine.points().len()], 0.0);
    &eq.mass_matrix * &s.rates
}

/// Kinetic energy and the springs' potential energy, from the recursive engine (another
/// computation than the engine under test's M).
fn energy(recursive: &TreeDynamics, p: &InertialParameters, s: &TreeState) -> f64 {
    recursive.kinetic_energy(p, s) + recursive.potential_energy(p, s, 0.0)
}

/// Without gravity the springs and dampers are internal forces: the tree's linear momentum
/// stays what it was, and its energy falls by exactly what the dampers dissipate.
fn check_momentum_and_dissipation(engine: &dyn MultibodyDynamics, geometry: &Geometry, seed: u64) {
    let recursive = TreeDynamics::new(geometry);
    let p = InertialParameters::of_geometry(geometry);
    let mut rng = SplitMix(seed);
    let n = engine.coordinate_count();
    let mut state = random_state(&mut rng, n);
    for i in 6..n {
        state.coordinates[i] *= 0.2;
    }
    let dampers: Vec<(usize, f64)> = {
        let mut c = 6;
        geometry
            .bodies()
            .iter()
            .filter(|b| b.joint.kind != maglev_dynamics::JointKind::Fixed)
            .map(|b| {
                c += 1;
                (c - 1, b.joint.damping)
            })
            .collect()
    };
    let power =
        |s: &TreeState| -> f64 { dampers.iter().map(|&(i, c)| c * s.rates[i].powi(2)).sum() };
    let (p0, e0) = (momenta(engine, &p, &state), energy(&recursive, &p, &state));
    let h = 2.5e-4;
    let mut dissipated = 0.0;
    // Simpson's rule over pairs of steps: its error, of the order of h^4 as RK4's, stays far
    // below the tolerance also for stiff dampers (the trapezoidal rule's h^2 did not).
    for _ in 0..1000 {
        let middle = rk4_step(engine, &p, &state, h, 0.0);
        let next = rk4_step(engine, &p, &middle, h, 0.0);
        dissipated += h / 3.0 * (power(&state) + 4.0 * power(&middle) + power(&next));
        state = next;
    }
    let p1 = momenta(engine, &p, &state);
    let e1 = energy(&recursive, &p, &state);
    let scale = p0.rows(0, 3).amax().max(1.0);
    for k in 0..3 {
        assert!(
            (p1[k] - p0[k]).abs() < 1e-9 * scale,
            "{}: momentum {k}: {} -> {}",
            geometry.name(),
            p0[k],
            p1[k]
        );
    }
    assert!(
        dissipated > 1e-3 * e0,
        "{}: the dampers must work ({dissipated} of {e0})",
        geometry.name()
    );
    assert!(
        (e0 - e1 - dissipated).abs() < 1e-5 * e0,
        "{}: energy {e0} -> {e1}, dissipated {dissipated}",
        geometry.name()
    );
}

#[test]
fn generated_and_tape_trees_conserve_momentum_and_lose_what_the_dampers_dissipate() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json");
    let sprung = Geometry::read(&path).unwrap();
    check_momentum_and_dissipation(&maglev_dynamics::SprungConveyor::new(), &sprung, 31);
    check_momentum_and_dissipation(&TreeTape::new(&sprung).unwrap(), &sprung, 32);
    check_momentum_and_dissipation(
        &generated::RandomTree1::new(),
        &out_dir_geometry("random-tree-1"),
        33,
    );
    check_momentum_and_dissipation(&generated::Chain4::new(), &out_dir_geometry("chain-4"), 34);
}

/// Central differences of the recursive engine's accelerations along one input.
fn accelerations_by_differences(
    recursive: &TreeDynamics,
    p: &InertialParameters,
    state: &TreeState,
    forces: &[Vector3<f64>],
    perturb: impl Fn(&mut TreeState, &mut Vec<Vector3<f64>>, f64),
) -> DVector<f64> {
    let h = 1e-6;
    let at = |sign: f64| {
        let (mut s, mut f) = (state.clone(), forces.to_vec());
        perturb(&mut s, &mut f, sign * h);
        recursive.evaluate(p, &s, &f, 9.81).accelerations().unwrap()
    };
    (at(1.0) - at(-1.0)) / (2.0 * h)
}

#[test]
fn the_tape_derivatives_match_central_differences_of_the_recursive_engine() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json");
    let geometries = [Geometry::read(&path).unwrap(), out_dir_geometry("random-tree-2")];
    let mut rng = SplitMix(99);
    for geometry in &geometries {
        let tape = TreeTape::new(geometry).unwrap();
        let recursive = TreeDynamics::new(geometry);
        let n = tape.coordinate_count();
        let p = random_parameters(&mut rng, geometry);
        let state = random_state(&mut rng, n);
        let forces: Vec<Vector3<f64>> = (0..geometry.points().len())
            .map(|_| Vector3::new(rng.next(), rng.next(), rng.next()) * 100.0)
            .collect();
        let mut partials = EquationPartials::zeros(n, forces.len());
        tape.equation_partials(&p, &state, &forces, 9.81, &mut partials);
        let lin = forward_dynamics_derivatives(&partials).unwrap();
        let by_forces = lin.by_forces(&partials);
        let direct = recursive.evaluate(&p, &state, &forces, 9.81).accelerations().unwrap();
        assert!((&lin.accelerations - &direct).amax() < 1e-9 * direct.amax().max(1.0));
        let compare = |what: String, analytic: DVector<f64>, numeric: DVector<f64>| {
            let scale = numeric.amax().max(1.0);
            let error = (&analytic - &numeric).amax();
            assert!(
                error < 1e-6 * scale,
                "{}: {what}: {error:e} (scale {scale:e})",
                geometry.name()
            );
        };
        for i in 0..n {
            let numeric =
                accelerations_by_differences(&recursive, &p, &state, &forces, |s, _, h| {
                    s.coordinates[i] += h
                });
            compare(format!("dYdd/dY{i}"), lin.by_coordinates.column(i).into_owned(), numeric);
            let numeric =
                accelerations_by_differences(&recursive, &p, &state, &forces, |s, _, h| {
                    s.rates[i] += h
                });
            compare(format!("dYdd/dYd{i}"), lin.by_rates.column(i).into_owned(), numeric);
        }
        for point in 0..geometry.points().len() {
            for a in 0..3 {
                let numeric =
                    accelerations_by_differences(&recursive, &p, &state, &forces, |_, f, h| {
                        f[point][a] += h
                    });
                let column = by_forces.column(3 * point + a).into_owned();
                compare(format!("dYdd/dF{point}.{a}"), column, numeric);
            }
        }
        // The points' Jacobians against differences of the recursive engine's kinematics.
        let mut jacobians = vec![PointJacobian::zeros(n); geometry.points().len()];
        tape.point_jacobians(&state, &mut jacobians);
        let kinematics = |s: &TreeState| {
            let mut k = vec![PointKinematics::default(); geometry.points().len()];
            recursive.point_kinematics(s, &mut k);
            k
        };
        let h = 1e-6;
        for i in 0..n {
            let (mut plus, mut minus) = (state.clone(), state.clone());
            plus.coordinates[i] += h;
            minus.coordinates[i] -= h;
            let (kp, km) = (kinematics(&plus), kinematics(&minus));
            let (mut rp, mut rm) = (state.clone(), state.clone());
            rp.rates[i] += h;
            rm.rates[i] -= h;
            let (vp, vm) = (kinematics(&rp), kinematics(&rm));
            for (j, jac) in jacobians.iter().enumerate() {
                for a in 0..3 {
                    let pairs = [
                        (
                            jac.position_by_coordinates[(a, i)],
                            (kp[j].position[a] - km[j].position[a]) / (2.0 * h),
                        ),
                        (
                            jac.velocity_by_coordinates[(a, i)],
                            (kp[j].velocity[a] - km[j].velocity[a]) / (2.0 * h),
                        ),
                        (
                            jac.velocity_by_rates[(a, i)],
                            (vp[j].velocity[a] - vm[j].velocity[a]) / (2.0 * h),
                        ),
                    ];
                    for (analytic, numeric) in pairs {
                        assert!(
                            (analytic - numeric).abs() < 1e-6,
                            "{}: point {j} axis {a} coordinate {i}: {analytic} vs {numeric}",
                            geometry.name()
                        );
                    }
                }
            }
        }
    }
}

/// `selected_point_kinematics` gives, for any choice of points (any order, repeats), the bits
/// `point_kinematics` gives for them, on every kind of tree engine.
#[test]
fn selected_point_kinematics_are_those_of_all_points() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json");
    let sprung = Geometry::read(&path).unwrap();
    let random = out_dir_geometry("random-tree-1");
    let engines: Vec<(Box<dyn MultibodyDynamics>, &Geometry)> = vec![
        (Box::new(maglev_dynamics::SprungConveyor::new()), &sprung),
        (Box::new(TreeDynamics::new(&sprung)), &sprung),
        (Box::new(TreeTape::new(&sprung).unwrap()), &sprung),
        (Box::new(generated::RandomTree1::new()), &random),
        (Box::new(TreeDynamics::new(&random)), &random),
    ];
    let mut rng = SplitMix(11);
    for (engine, geometry) in engines {
        let n = geometry.points().len();
        assert!(n >= 3, "{}: points to choose from", geometry.name());
        let state = random_state(&mut rng, engine.coordinate_count());
        let mut all = vec![PointKinematics::default(); n];
        engine.point_kinematics(&state, &mut all);
        for choice in [vec![0], vec![n - 1, 0, n - 1], (0..n).rev().collect(), vec![1, 2, 1, 0]] {
            let mut chosen = vec![PointKinematics::default(); choice.len()];
            engine.selected_point_kinematics(&state, &choice, &mut chosen);
            for (k, &p) in chosen.iter().zip(&choice) {
                let bits = |v: &Vector3<f64>| v.map(f64::to_bits);
                assert!(
                    bits(&k.position) == bits(&all[p].position)
                        && bits(&k.velocity) == bits(&all[p].velocity),
                    "{} ({}): point {p} of {choice:?}",
                    geometry.name(),
                    engine.name()
                );
            }
        }
    }
}
