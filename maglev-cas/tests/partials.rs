//! The derivative programs of `with_partials` against two independent computations: forward
//! mode with dual numbers on the value program (instruction by instruction, as a tape would)
//! and central differences of the values.
use std::collections::HashMap;
use std::path::Path;

use maglev_cas::{equation_partials, kinematics_partials, programs, Instruction, Output};
use maglev_cas::{Program, Symbol};
use maglev_geometry::Geometry;

fn geometry(relative: &str) -> Geometry {
    Geometry::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)).unwrap()
}

/// A deterministic pseudo-random number in [-1, 1) (SplitMix64).
fn uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Values of every input symbol at a random state: coordinates up to 0.5 (m or rad), rates up
/// to 2, forces up to 500 N, plausible inertial parameters.
fn random_inputs(n: usize, points: usize, seed: &mut u64) -> HashMap<Symbol, f64> {
    let mut v = HashMap::new();
    for i in 0..n as u8 {
        v.insert(Symbol::Coordinate(i), 0.5 * uniform(seed));
        v.insert(Symbol::Rate(i), 2.0 * uniform(seed));
    }
    for p in 0..points as u16 {
        for a in 0..3 {
            v.insert(Symbol::Force(p, a), 500.0 * uniform(seed));
        }
    }
    v.insert(Symbol::Mass, 120.0);
    for (k, h) in [0.3, -0.2, -4.0].into_iter().enumerate() {
        v.insert(Symbol::FirstMoment(k as u8), h);
    }
    for (k, j) in [9.0, 11.0, 15.0, 0.1, -0.2, 0.05].into_iter().enumerate() {
        v.insert(Symbol::Inertia(k as u8), j);
    }
    v.insert(Symbol::Gravity, 9.81);
    v
}

fn outputs(program: &Program, inputs: &HashMap<Symbol, f64>) -> HashMap<Output, f64> {
    let mut registers = Vec::new();
    program.run(&|s| inputs[&s], &mut registers);
    program.outputs.iter().map(|&(o, n)| (o, registers[n as usize])).collect()
}

/// Forward mode with dual numbers on `program`: d output / d `s`.
fn dual(program: &Program, inputs: &HashMap<Symbol, f64>, s: Symbol) -> HashMap<Output, f64> {
    let mut r: Vec<(f64, f64)> = Vec::new();
    for ins in &program.instructions {
        let v = match *ins {
            Instruction::Input(Symbol::Sin(q)) => {
                let x = inputs[&Symbol::Coordinate(q)];
                (x.sin(), if s == Symbol::Coordinate(q) { x.cos() } else { 0.0 })
            }
            Instruction::Input(Symbol::Cos(q)) => {
                let x = inputs[&Symbol::Coordinate(q)];
                (x.cos(), if s == Symbol::Coordinate(q) { -x.sin() } else { 0.0 })
            }
            Instruction::Input(x) => (inputs[&x], if x == s { 1.0 } else { 0.0 }),
            Instruction::Constant(bits) => (f64::from_bits(bits), 0.0),
            Instruction::Add(a, b) => {
                let ((va, da), (vb, db)) = (r[a as usize], r[b as usize]);
                (va + vb, da + db)
            }
            Instruction::Sub(a, b) => {
                let ((va, da), (vb, db)) = (r[a as usize], r[b as usize]);
                (va - vb, da - db)
            }
            Instruction::Mul(a, b) => {
                let ((va, da), (vb, db)) = (r[a as usize], r[b as usize]);
                (va * vb, da * vb + va * db)
            }
            Instruction::Neg(a) => (-r[a as usize].0, -r[a as usize].1),
        };
        r.push(v);
    }
    program.outputs.iter().map(|&(o, n)| (o, r[n as usize].1)).collect()
}

/// Checks the partial program of `values` with respect to `wrt` at a few random states.
fn check(
    name: &str,
    values: &Program,
    partials: &Program,
    wrt: &[Symbol],
    n: usize,
    points: usize,
) {
    let mut seed = 7;
    for _ in 0..3 {
        let inputs = random_inputs(n, points, &mut seed);
        let base = outputs(values, &inputs);
        let got = outputs(partials, &inputs);
        // The values are the value program's, bit for bit, where the partials program has
        // them (the kinematics partials have only the partials).
        for (o, v) in &base {
            if let Some(g) = got.get(o) {
                assert_eq!(g.to_bits(), v.to_bits(), "{name}: value {o:?}");
            }
        }
        let scale = base.values().fold(1.0f64, |m, v| m.max(v.abs()));
        for &s in wrt {
            let exact = dual(values, &inputs, s);
            let h = 1e-6 * (1.0 + inputs[&s].abs());
            let (mut plus, mut minus) = (inputs.clone(), inputs.clone());
            *plus.get_mut(&s).unwrap() += h;
            *minus.get_mut(&s).unwrap() -= h;
            let (plus, minus) = (outputs(values, &plus), outputs(values, &minus));
            for (&o, &d) in &exact {
                let p = got.get(&o.partial(s)).copied().unwrap_or(0.0);
                assert!(
                    (p - d).abs() <= 1e-12 * (1.0 + d.abs()) * scale.max(1.0),
                    "{name}: d{o:?}/d{s}: program {p}, dual numbers {d}"
                );
                let difference = (plus[&o] - minus[&o]) / (2.0 * h);
                assert!(
                    (p - difference).abs() <= 1e-7 * (d.abs() + scale),
                    "{name}: d{o:?}/d{s}: program {p}, central difference {difference}"
                );
            }
        }
        // No partial that the dual numbers say is zero is missing a reason to be zero: every
        // output of the partial program is a value or a partial of a value by a symbol asked.
        for &(o, _) in &partials.outputs {
            if let Some((of, s)) = o.as_partial() {
                assert!(base.contains_key(&of) && wrt.contains(&s), "{name}: stray output {o:?}");
            }
        }
    }
}

fn check_geometry(relative: &str) {
    let g = geometry(relative);
    let (d, p) = programs(&g).unwrap();
    let (n, points) = (d.coordinate_count, g.points().len());
    let equations = equation_partials(&p.equations, n, points);
    let wrt = maglev_cas::state_and_force_symbols(n, points);
    check(relative, &p.equations, &equations, &wrt, n, points);
    let kinematics = kinematics_partials(&p.kinematics, n);
    check(relative, &p.kinematics, &kinematics, &wrt[..2 * n], n, points);
}

#[test]
fn conveyor_partials_are_exact() {
    check_geometry("../geometry/conveyor.json");
}

#[test]
fn sprung_conveyor_partials_are_exact() {
    check_geometry("../geometry/sprung-conveyor.json");
}

#[test]
fn two_body_partials_are_exact() {
    check_geometry("../tests/reference-data/two-body.json");
}

#[test]
fn a_derivative_that_must_vanish_is_absent() {
    // The rigid conveyor's equations do not depend on its position x, y, z: no partial by them.
    let g = geometry("../geometry/conveyor.json");
    let (_, p) = programs(&g).unwrap();
    let partials = equation_partials(&p.equations, 6, g.points().len());
    for &(o, _) in &partials.outputs {
        if let Some((_, s)) = o.as_partial() {
            assert!(
                !matches!(s, Symbol::Coordinate(0..=2)),
                "{o:?}: the equations do not depend on the position"
            );
        }
    }
    // M does not depend on the rates.
    assert!(!partials
        .outputs
        .iter()
        .any(|(o, _)| matches!(o, Output::MassMatrixPartial(_, _, Symbol::Rate(_)))));
}
