//! The derived engines for trees (the tape engine `TreeTape`; the generated engines of the
//! build script) against MuJoCo's values for the two-body vehicle and against the recursive
//! engine on random trees.

mod common;

use std::path::Path;

use common::{random_tree_json, SplitMix};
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
    let mut geometry = two_body_geometry();
    geometry.bodies[0].center_of_mass[0] += 0.001;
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
        let forces: Vec<Vector3<f64>> = (0..geometry.points.len())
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
        let points = geometry.points.len();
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
        let geometry = Geometry::parse(Path::new(&path), &json.to_string()).unwrap();
        let tape = TreeTape::new(&geometry).unwrap_or_else(|e| panic!("tree {tree}: {e}"));
        let recursive = TreeDynamics::new(&geometry);
        let worst = largest_difference(&tape, &recursive, &geometry, &mut rng, 5);
        assert!(
            worst < 1e-10,
            "tree {tree} ({bodies} bodies): relative difference {worst:e}\n{json}"
        );
    }
}
