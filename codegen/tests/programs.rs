//! The programs of the shipped geometries: the comparison counts of `generate::counts` are
//! those of separately built programs, `generate` emits the programs of `programs`, and the
//! operation counts stay within the limits.
use std::path::Path;

use codegen::generate;
use maglev_cas::{counts, program, programs, Selection};
use maglev_geometry::Geometry;

fn geometry(name: &str) -> Geometry {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry").join(name);
    Geometry::read(&path).unwrap()
}

#[test]
fn comparison_counts_are_those_of_separate_programs() {
    for name in ["conveyor.json", "test-vehicle.json"] {
        let g = geometry(name);
        let (d, p) = programs(&g).unwrap();
        let mk = Selection { generalized_forces: false, ..Selection::EQUATIONS };
        let all = Selection { kinematics: true, ..Selection::EQUATIONS };
        let separate = (
            program(&d, mk).counts(),
            program(&d, Selection::EQUATIONS).counts(),
            program(&d, all).counts(),
        );
        assert_eq!(counts(&d), separate, "{name}");
        let generated = generate(&g, &codegen::EmitOptions::default()).unwrap();
        assert_eq!(generated.programs.equations, p.equations, "{name}");
        assert_eq!(generated.programs.kinematics, p.kinematics, "{name}");
        assert_eq!(generated.summary.equations, p.equations.counts(), "{name}");
    }
}

#[test]
fn operation_counts_stay_within_limits() {
    // M + k at most 200 operations and 6 sin/cos (the issue); the test vehicle at most
    // 195 / 299 / 503 (M + k, with g, with the point kinematics).
    for (name, limits) in
        [("conveyor.json", [200, 316, 508]), ("test-vehicle.json", [195, 299, 503])]
    {
        let (d, _) = programs(&geometry(name)).unwrap();
        let (mk, eq, all) = counts(&d);
        assert!(mk.trig <= 6, "{name}: {mk:?}");
        for (c, limit) in [mk, eq, all].iter().zip(limits) {
            assert!(c.operations() <= limit, "{name}: {c:?} above {limit}");
        }
    }
}

/// Evaluates only the instructions at `indices` (in that order), all other registers NaN.
fn evaluate_only(p: &maglev_cas::Program, indices: &[u32], inputs: &[f64; 12]) -> Vec<f64> {
    use maglev_cas::Instruction;
    use maglev_cas::Symbol;
    let mut r = vec![f64::NAN; p.instructions.len()];
    for &i in indices {
        let i = i as usize;
        r[i] = match p.instructions[i] {
            Instruction::Input(Symbol::Coordinate(q)) => inputs[q as usize],
            Instruction::Input(Symbol::Rate(q)) => inputs[6 + q as usize],
            Instruction::Input(Symbol::Sin(q)) => inputs[q as usize].sin(),
            Instruction::Input(Symbol::Cos(q)) => inputs[q as usize].cos(),
            Instruction::Input(s) => panic!("input {s} in a kinematics program"),
            Instruction::Constant(bits) => f64::from_bits(bits),
            Instruction::Add(a, b) => r[a as usize] + r[b as usize],
            Instruction::Sub(a, b) => r[a as usize] - r[b as usize],
            Instruction::Mul(a, b) => r[a as usize] * r[b as usize],
            Instruction::Neg(a) => -r[a as usize],
        };
    }
    r
}

#[test]
fn point_split_partitions_the_kinematics_program() {
    for name in ["conveyor.json", "test-vehicle.json"] {
        let g = geometry(name);
        let n = g.points().len();
        let (_, p) = programs(&g).unwrap();
        let k = &p.kinematics;
        let split = k.split_by_point(n);
        let generated = generate(&g, &codegen::EmitOptions::default()).unwrap();
        assert_eq!(generated.point_split, split, "{name}");
        assert_eq!(generated.summary.kinematics, k.counts(), "{name}");
        // Every point in exactly one arm; every instruction (the program has no dead code)
        // in exactly one place, each place in program order.
        let mut points: Vec<u16> = split.arms.iter().flat_map(|a| a.points.clone()).collect();
        points.sort();
        assert_eq!(points, (0..n as u16).collect::<Vec<_>>(), "{name}");
        let mut all: Vec<u32> = split.prefix.clone();
        for arm in &split.arms {
            assert!(arm.instructions.windows(2).all(|w| w[0] < w[1]), "{name}");
            assert!(!arm.instructions.is_empty(), "{name}: arm {:?} is empty", arm.points);
            all.extend(&arm.instructions);
        }
        assert!(split.prefix.windows(2).all(|w| w[0] < w[1]), "{name}");
        all.sort();
        assert_eq!(all, (0..k.instructions.len() as u32).collect::<Vec<_>>(), "{name}");
        let arm_total: usize = split.arms.iter().map(|a| a.counts.operations()).sum();
        assert_eq!(split.prefix_counts.operations() + arm_total, k.counts().operations());
        assert_eq!(split.prefix_counts.trig, k.counts().trig);
        // The prefix and one arm alone give that arm's points' outputs (so no arm needs an
        // instruction of another); the prefix needs nothing else.
        let inputs: [f64; 12] = std::array::from_fn(|i| 0.3 + 0.17 * i as f64);
        let mut full = Vec::new();
        k.run(&|s| evaluate_only_input(s, &inputs), &mut full);
        for arm in &split.arms {
            let order: Vec<u32> = split.prefix.iter().chain(&arm.instructions).copied().collect();
            let r = evaluate_only(k, &order, &inputs);
            for &(o, i) in &k.outputs {
                let (maglev_cas::Output::Position(q, _) | maglev_cas::Output::Velocity(q, _)) = o
                else {
                    panic!("{o:?}")
                };
                if arm.points.contains(&q) {
                    assert_eq!(r[i as usize].to_bits(), full[i as usize].to_bits(), "{name} {o:?}");
                }
            }
        }
        // Coincident points share an arm, and only they do.
        for arm in &split.arms {
            for &q in &arm.points {
                assert_eq!(
                    g.points()[q as usize].position,
                    g.points()[arm.points[0] as usize].position,
                    "{name}"
                );
            }
        }
    }
}

fn evaluate_only_input(s: maglev_cas::Symbol, inputs: &[f64; 12]) -> f64 {
    match s {
        maglev_cas::Symbol::Coordinate(q) => inputs[q as usize],
        maglev_cas::Symbol::Rate(q) => inputs[6 + q as usize],
        other => panic!("input {other}"),
    }
}

#[test]
fn conveyor_magnets_cost_less_than_all_points() {
    let g = geometry("conveyor.json");
    let (_, p) = programs(&g).unwrap();
    let split = p.kinematics.split_by_point(g.points().len());
    let classes: Vec<Vec<u16>> = split.arms.iter().map(|a| a.points.clone()).collect();
    let expected: Vec<Vec<u16>> =
        vec![vec![0, 4], vec![1, 5], vec![2, 6], vec![3, 7], vec![8], vec![9], vec![10], vec![11]];
    assert_eq!(classes, expected, "motors coincide with magnets");
    let magnets = split.cost(&[0, 1, 2, 3]).operations();
    let all = p.kinematics.counts().operations();
    assert!(magnets * 10 <= all * 6, "magnets {magnets} of {all} operations");
    // A repeated or coincident point costs nothing more.
    let arm = split.arm_of(0).unwrap().counts.operations();
    for points in [&[0][..], &[0, 0], &[4, 0, 4]] {
        assert_eq!(split.cost(points).operations(), split.prefix_counts.operations() + arm);
    }
    assert_eq!(split.cost(&[]), split.prefix_counts);
    let all_points: Vec<usize> = (0..12).collect();
    assert_eq!(split.cost(&all_points), p.kinematics.counts());
}
