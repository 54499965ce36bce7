//! `stage` of every engine against the calls it stands for: for random states, inertial
//! parameters and selections (any order, repeats, empty), with a callback that derives the
//! forces from the kinematics (a spring-damper law of the positions and velocities),
//! `stage` gives the kinematics, forces and M, k, g that `selected_point_kinematics`, the
//! same law and `equations` give, bit for bit. Aborting leaves the equations untouched,
//! bad indices panic in `select_points`, and a selection made by another engine (or without
//! classes) gives the same results.
//!
//! Bit-for-bit is the right standard: the generated override evaluates the statements of
//! `selected_point_kinematics` and of `equations`, in their order, only with one
//! `sin_cos_all` call for both (whose result for an angle does not depend on the other
//! angles); the tape and hand-written engines use the trait's default, which makes the calls.

#[path = "common/engines.rs"]
mod shared;

use shared::{engines, geometry, panic_message, random_state, Rng};

use maglev_dynamics::Conveyor;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{
    Equations, Geometry, InertialParameters, Load, Matrix3, PointKinematics, PointSelection, State,
    Vector3, VehicleDynamics,
};

/// The geometry's inertial parameters with a random load.
fn random_parameters(rng: &mut Rng, geometry: &Geometry) -> InertialParameters {
    InertialParameters::of_geometry(geometry).with_load(&Load {
        mass: 10.0 + 20.0 * rng.signed().abs(),
        position: Vector3::new(rng.signed() * 0.2, rng.signed() * 0.2, 0.2 + rng.signed() * 0.1),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.5, 1.1, 1.4)),
    })
}

/// A selection of `n` points: 0 to 2n + 1 entries, any order, repeats.
fn random_points(rng: &mut Rng, n: usize) -> Vec<usize> {
    let len = rng.below(2 * n + 2);
    (0..len).map(|_| rng.below(n)).collect()
}

/// The law the tests' callbacks apply: a spring-damper force on each selected point from
/// its position and velocity (written twice for a repeated point, with the same value).
fn spring_law(points: &[usize], kinematics: &[PointKinematics], forces: &mut [Vector3<f64>]) {
    assert_eq!(points.len(), kinematics.len());
    for (&p, k) in points.iter().zip(kinematics) {
        let anchor = Vector3::new(p as f64 * 0.1, -0.3, 0.02);
        forces[p] = (anchor - k.position) * 4.0e4 - k.velocity * 150.0
            + Vector3::new(0.0, 0.0, k.position.x * k.velocity.y);
    }
}

/// Forces at every point before the callback: random, so that the unselected points carry
/// some too.
fn random_forces(rng: &mut Rng, n: usize) -> Vec<Vector3<f64>> {
    (0..n).map(|_| Vector3::new(rng.signed(), rng.signed(), rng.signed()) * 300.0).collect()
}

fn kinematics_bits(k: &PointKinematics) -> [u64; 6] {
    let mut b = [0u64; 6];
    for i in 0..3 {
        b[i] = k.position[i].to_bits();
        b[3 + i] = k.velocity[i].to_bits();
    }
    b
}

fn equations_bits(e: &Equations) -> Vec<u64> {
    e.mass_matrix
        .iter()
        .chain(e.gyroscopic.iter())
        .chain(e.generalized_forces.iter())
        .map(|x| x.to_bits())
        .collect()
}

/// Kinematics and equations filled with NaN, so that an entry nobody writes shows up.
fn garbage(len: usize) -> (Vec<PointKinematics>, Equations) {
    let k = PointKinematics { position: [f64::NAN; 3].into(), velocity: [f64::NAN; 3].into() };
    let e = Equations {
        mass_matrix: [[f64::NAN; 6]; 6].into(),
        gyroscopic: [f64::NAN; 6].into(),
        generalized_forces: [f64::NAN; 6].into(),
    };
    (vec![k; len], e)
}

/// What `stage` stands for: the selected kinematics, the law, the equations.
fn in_three_calls(
    engine: &dyn VehicleDynamics,
    parameters: &InertialParameters,
    state: &State,
    points: &[usize],
    forces: &mut [Vector3<f64>],
) -> (Vec<PointKinematics>, Equations) {
    let (mut kinematics, mut equations) = garbage(points.len());
    engine.selected_point_kinematics(state, points, &mut kinematics);
    spring_law(points, &kinematics, forces);
    engine.equations(parameters, state, forces, 9.81, &mut equations);
    (kinematics, equations)
}

/// Runs `stage` with the spring law and compares everything with [`in_three_calls`].
fn check_stage(
    what: &str,
    engine: &dyn VehicleDynamics,
    parameters: &InertialParameters,
    state: &State,
    selection: &PointSelection,
    initial_forces: &[Vector3<f64>],
) {
    let points = selection.points();
    let mut want_forces = initial_forces.to_vec();
    let (want_kinematics, want) =
        in_three_calls(engine, parameters, state, points, &mut want_forces);
    let (mut kinematics, mut got) = garbage(points.len());
    let mut forces = initial_forces.to_vec();
    let mut calls = 0;
    let done = engine.stage(
        parameters,
        state,
        selection,
        &mut kinematics,
        &mut forces,
        &mut |k, f| {
            calls += 1;
            spring_law(points, k, f);
            true
        },
        9.81,
        &mut got,
    );
    assert!(done, "{what}: stage returned false");
    assert_eq!(calls, 1, "{what}: the callback is called once");
    for (j, &p) in points.iter().enumerate() {
        assert_eq!(
            kinematics_bits(&kinematics[j]),
            kinematics_bits(&want_kinematics[j]),
            "{what}: entry {j} (point {p}) of {points:?}: {:?} against {:?}",
            kinematics[j],
            want_kinematics[j]
        );
    }
    assert_eq!(forces, want_forces, "{what}: forces");
    assert_eq!(
        equations_bits(&got),
        equations_bits(&want),
        "{what}: equations of {points:?}: {got:?} against {want:?}"
    );
}

#[test]
fn stage_has_the_bits_of_selected_kinematics_then_equations() {
    let mut rng = Rng(31);
    for (name, engine, geometry) in engines() {
        let n = engine.points().len();
        for case in 0..300 {
            let state = random_state(&mut rng, case % 2 == 0);
            let parameters = random_parameters(&mut rng, &geometry);
            let points = random_points(&mut rng, n);
            let forces = random_forces(&mut rng, n);
            let selection = engine.select_points(&points);
            assert_eq!(selection.points(), &points[..]);
            check_stage(
                &format!("{name}, case {case}"),
                engine.as_ref(),
                &parameters,
                &state,
                &selection,
                &forces,
            );
        }
    }
}

#[test]
fn the_support_magnets_every_point_alone_and_all_points_in_reverse() {
    let mut rng = Rng(5);
    for (name, engine, geometry) in engines() {
        let n = engine.points().len();
        let magnets: Vec<usize> = (0..n)
            .filter(|&p| geometry.points()[p].kind == maglev_dynamics::PointKind::SupportMagnet)
            .collect();
        let reversed: Vec<usize> = (0..n).rev().collect();
        let mut lists: Vec<Vec<usize>> = (0..n).map(|p| vec![p]).collect();
        lists.extend([magnets, reversed, Vec::new()]);
        for points in lists {
            for small_angles in [true, false] {
                let state = random_state(&mut rng, small_angles);
                let parameters = random_parameters(&mut rng, &geometry);
                let forces = random_forces(&mut rng, n);
                check_stage(
                    &format!("{name}: {points:?}"),
                    engine.as_ref(),
                    &parameters,
                    &state,
                    &engine.select_points(&points),
                    &forces,
                );
            }
        }
    }
}

#[test]
fn selections_of_other_engines_give_the_same_results() {
    let mut rng = Rng(77);
    static ALL_DISTINCT: [u16; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];
    let all = engines();
    for (name, engine, geometry) in &all {
        let n = engine.points().len();
        for case in 0..40 {
            let state = random_state(&mut rng, case % 2 == 0);
            let parameters = random_parameters(&mut rng, geometry);
            let points = random_points(&mut rng, n);
            let forces = random_forces(&mut rng, n);
            // Made by every engine of either geometry whose points include the chosen ones,
            // without classes, and grouped by classes that are not the engine's.
            let mut selections: Vec<(String, PointSelection)> = all
                .iter()
                .filter(|(_, other, _)| points.iter().all(|&p| p < other.points().len()))
                .map(|(other, e, _)| (format!("selection of {other}"), e.select_points(&points)))
                .collect();
            selections.push(("plain selection".into(), PointSelection::new(&points, n)));
            selections.push((
                "every point its own class".into(),
                PointSelection::with_classes(&points, &ALL_DISTINCT[..n]),
            ));
            for (what, selection) in selections {
                check_stage(
                    &format!("{name}, case {case}, {what}"),
                    engine.as_ref(),
                    &parameters,
                    &state,
                    &selection,
                    &forces,
                );
            }
        }
    }
}

#[test]
fn an_aborted_stage_leaves_the_equations_untouched() {
    let mut rng = Rng(11);
    for (name, engine, geometry) in engines() {
        let n = engine.points().len();
        for case in 0..50 {
            let state = random_state(&mut rng, case % 2 == 0);
            let parameters = random_parameters(&mut rng, &geometry);
            let points = random_points(&mut rng, n);
            let forces = random_forces(&mut rng, n);
            let selection = engine.select_points(&points);
            // `out` holds the equations of another state, as in a simulation.
            let mut out = Equations::default();
            let other = random_state(&mut rng, true);
            engine.equations(&parameters, &other, &forces, 9.81, &mut out);
            let before = equations_bits(&out);
            let mut want_forces = forces.clone();
            let (want_kinematics, _) =
                in_three_calls(engine.as_ref(), &parameters, &state, &points, &mut want_forces);
            let mut seen = Vec::new();
            let mut kinematics = vec![PointKinematics::default(); points.len()];
            let mut stage_forces = forces.clone();
            let done = engine.stage(
                &parameters,
                &state,
                &selection,
                &mut kinematics,
                &mut stage_forces,
                &mut |k, f| {
                    spring_law(&points, k, f);
                    seen = k.to_vec();
                    false
                },
                9.81,
                &mut out,
            );
            assert!(!done, "{name}, case {case}: an aborted stage returned true");
            assert_eq!(equations_bits(&out), before, "{name}, case {case}: `out` was written");
            // The callback saw the selected kinematics, and they stay in `kinematics`.
            let bits = |ks: &[PointKinematics]| ks.iter().map(kinematics_bits).collect::<Vec<_>>();
            assert_eq!(bits(&seen), bits(&want_kinematics), "{name}, case {case}");
            assert_eq!(bits(&kinematics), bits(&want_kinematics), "{name}, case {case}");
            assert_eq!(stage_forces, want_forces, "{name}, case {case}");
        }
    }
}

#[test]
fn bad_indices_panic_in_select_points_and_bad_lengths_in_stage() {
    let state = State::default();
    for (name, engine, geometry) in engines() {
        let n = engine.points().len();
        for bad in [vec![n], vec![0, n + 3], vec![usize::MAX], vec![n - 1, n]] {
            let message = panic_message(|| {
                engine.select_points(&bad);
            })
            .unwrap_or_else(|| panic!("{name}: {bad:?} did not panic"));
            assert!(message.contains("out of range"), "{name}: {bad:?}: {message}");
        }
        let parameters = InertialParameters::of_geometry(&geometry);
        let selection = engine.select_points(&[0, 1]);
        let mut out = Equations::default();
        for (kinematics_len, forces_len, expected) in [
            (1, n, "one output per selected point"),
            (3, n, "one output per selected point"),
            (2, n - 1, "one force per point"),
        ] {
            let mut kinematics = vec![PointKinematics::default(); kinematics_len];
            let mut forces = vec![Vector3::zeros(); forces_len];
            let message = panic_message(|| {
                engine.stage(
                    &parameters,
                    &state,
                    &selection,
                    &mut kinematics,
                    &mut forces,
                    &mut |_, _| true,
                    9.81,
                    &mut out,
                );
            })
            .unwrap_or_else(|| panic!("{name}: {kinematics_len}, {forces_len} did not panic"));
            assert!(message.contains(expected), "{name}: {message}");
        }
    }
}

#[test]
fn generated_selections_group_coincident_points() {
    // Conveyor: the motors sit at the magnets (points 4..8 at 0..4), the barriers elsewhere.
    let conveyor = Conveyor::new();
    let selection = conveyor.select_points(&[4, 8, 0, 1, 4, 5]);
    let classes = selection.classes().expect("the generated engine groups its selections");
    assert_eq!(classes.len(), 12);
    for p in 0..4 {
        assert_eq!(classes[p], classes[p + 4], "motor {} and magnet {p}", p + 4);
    }
    let mut distinct = classes.to_vec();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct, (0..8).collect::<Vec<u16>>());
    assert_eq!(selection.copies(), &[(2, 0), (4, 0), (5, 3)]);
    let slots = selection.class_slots(classes).unwrap();
    assert_eq!(slots[classes[4] as usize], 0);
    assert_eq!(slots[classes[8] as usize], 1);
    assert_eq!(slots[classes[1] as usize], 3);
    assert_eq!(slots[classes[11] as usize], PointSelection::ABSENT);
    // Default engines keep the plain list.
    let tape = TapeDynamics::new(&geometry("conveyor.json")).unwrap();
    assert_eq!(tape.select_points(&[4, 8]).classes(), None);
}
