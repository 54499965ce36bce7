//! `selected_point_kinematics` of every engine against its own `point_kinematics`: for random
//! states and random point lists (any order, repeats, empty), each selected result has the
//! same bits as the full result of that point, and bad arguments panic.
//!
//! Bit-for-bit is the right standard: the generated override evaluates the same operations
//! on the same operands as the generated `point_kinematics` (it only regroups them), the
//! hand-written override runs the same per-point loop body, and the tape engine uses the
//! trait's default (which copies the full results).

#[path = "common/engines.rs"]
mod shared;

use shared::{engines, panic_message, random_state, Rng};

use maglev_dynamics::{PointKinematics, State};

fn bits(k: &PointKinematics) -> [u64; 6] {
    let mut b = [0u64; 6];
    for i in 0..3 {
        b[i] = k.position[i].to_bits();
        b[3 + i] = k.velocity[i].to_bits();
    }
    b
}

#[test]
fn selected_points_have_the_bits_of_all_points() {
    let mut rng = Rng(2024);
    for (name, engine, _) in engines() {
        let n = engine.points().len();
        let mut all = vec![PointKinematics::default(); n];
        for case in 0..400 {
            let state = random_state(&mut rng, case % 2 == 0);
            engine.point_kinematics(&state, &mut all);
            // Lengths 0 to 2n + 1: empty, fewer than all, and more (necessarily repeats).
            let len = rng.below(2 * n + 2);
            let points: Vec<usize> = (0..len).map(|_| rng.below(n)).collect();
            // Outputs start as garbage, so a point the engine forgets to write shows up.
            let mut out = vec![
                PointKinematics {
                    position: [f64::NAN; 3].into(),
                    velocity: [f64::NAN; 3].into()
                };
                len
            ];
            engine.selected_point_kinematics(&state, &points, &mut out);
            for (j, &p) in points.iter().enumerate() {
                assert_eq!(
                    bits(&out[j]),
                    bits(&all[p]),
                    "{name}, case {case}: entry {j} (point {p}) of {points:?}: {:?} against {:?}",
                    out[j],
                    all[p]
                );
            }
        }
    }
}

#[test]
fn every_point_alone_and_all_points_in_reverse() {
    let mut rng = Rng(7);
    for (name, engine, _) in engines() {
        let n = engine.points().len();
        let state = random_state(&mut rng, false);
        let mut all = vec![PointKinematics::default(); n];
        engine.point_kinematics(&state, &mut all);
        for p in 0..n {
            let mut one = [PointKinematics::default()];
            engine.selected_point_kinematics(&state, &[p], &mut one);
            assert_eq!(bits(&one[0]), bits(&all[p]), "{name}: point {p}");
        }
        let reversed: Vec<usize> = (0..n).rev().collect();
        let mut out = vec![PointKinematics::default(); n];
        engine.selected_point_kinematics(&state, &reversed, &mut out);
        for (j, &p) in reversed.iter().enumerate() {
            assert_eq!(bits(&out[j]), bits(&all[p]), "{name}: reversed, point {p}");
        }
    }
}

#[test]
fn bad_point_indices_and_lengths_panic() {
    let state = State::default();
    for (name, engine, _) in engines() {
        let n = engine.points().len();
        for bad in [vec![n], vec![0, n + 3], vec![usize::MAX], vec![n - 1, n]] {
            let mut out = vec![PointKinematics::default(); bad.len()];
            let message =
                panic_message(|| engine.selected_point_kinematics(&state, &bad, &mut out))
                    .unwrap_or_else(|| panic!("{name}: {bad:?} did not panic"));
            assert!(message.contains("out of range"), "{name}: {bad:?}: {message}");
        }
        for (points, len) in [(vec![0, 1], 1), (vec![0], 2), (vec![], 1)] {
            let mut out = vec![PointKinematics::default(); len];
            let message =
                panic_message(|| engine.selected_point_kinematics(&state, &points, &mut out))
                    .unwrap_or_else(|| panic!("{name}: {points:?} into {len} did not panic"));
            assert!(message.contains("one output per selected point"), "{name}: {message}");
        }
        // The engine still works after the panics (the tape engine's scratch is not left
        // borrowed).
        let mut out = [PointKinematics::default()];
        engine.selected_point_kinematics(&state, &[n - 1], &mut out);
    }
}
