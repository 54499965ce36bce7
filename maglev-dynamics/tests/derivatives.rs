//! The exact derivatives of the equations of motion (`equation_partials`: generated code and
//! the tape engines, from the CAS's derivative programs) against the tape engine, against
//! central differences of each engine's own equations, and the forward-dynamics derivatives
//! against central differences of the accelerations, for rigid vehicles and trees.

mod common;

use common::trees::SplitMix;
use maglev_dynamics::{
    central_difference_partials, forward_dynamics_derivatives, DMatrix, DVector, DynamicsEngine,
    EquationPartials, Equations, Geometry, InertialParameters, Load, Matrix3, PointJacobian, State,
    TreeEquations, TreeState, Vector3, Vector6,
};

#[path = "common/generated.rs"]
mod generated;

use generated::{fixture, generated_engines, shipped};

/// A chain, generated without partials (the trait's defaults difference its equations).
mod chain {
    use crate::common::fixture;
    fixture!(chain_2, "chain-2.rs", Chain2);
}

struct Inputs {
    parameters: InertialParameters,
    state: TreeState,
    forces: Vec<Vector3<f64>>,
}

fn random_inputs(rng: &mut SplitMix, geometry: &Geometry) -> Inputs {
    let n = geometry.coordinate_count();
    Inputs {
        parameters: InertialParameters::of_geometry(geometry).with_load(&Load {
            mass: rng.range(0.0, 30.0),
            position: Vector3::new(rng.next() * 0.3, rng.next() * 0.3, rng.next() * 0.3),
            inertia: Matrix3::from_diagonal(&Vector3::new(0.5, 0.6, 0.8)),
        }),
        state: TreeState {
            coordinates: DVector::from_fn(n, |i, _| rng.next() * if i < 3 { 2.0 } else { 0.6 }),
            rates: DVector::from_fn(n, |_, _| rng.next() * 1.5),
        },
        forces: (0..geometry.points().len())
            .map(|_| Vector3::new(rng.next(), rng.next(), rng.next()) * 200.0)
            .collect(),
    }
}

fn partials(engine: &DynamicsEngine, inputs: &Inputs) -> EquationPartials {
    let mut out = EquationPartials::zeros(engine.coordinate_count(), engine.points().len());
    let state = (inputs.state.coordinates.as_slice(), inputs.state.rates.as_slice());
    engine.equation_partials(&inputs.parameters, state, &inputs.forces, 9.81, &mut out);
    out
}

/// The engine's M, k and g from its `equations`.
fn equations(
    engine: &DynamicsEngine,
    inputs: &Inputs,
    state: &TreeState,
    forces: &[Vector3<f64>],
) -> TreeEquations {
    match engine {
        DynamicsEngine::Tree(e) => e.evaluate(&inputs.parameters, state, forces, 9.81),
        DynamicsEngine::Rigid(e) => {
            let rigid = State {
                coordinates: Vector6::from_column_slice(state.coordinates.as_slice()),
                rates: Vector6::from_column_slice(state.rates.as_slice()),
            };
            let mut eq = Equations::default();
            e.equations(&inputs.parameters, &rigid, forces, 9.81, &mut eq);
            TreeEquations {
                mass_matrix: DMatrix::from_column_slice(6, 6, eq.mass_matrix.as_slice()),
                gyroscopic: DVector::from_column_slice(eq.gyroscopic.as_slice()),
                generalized_forces: DVector::from_column_slice(eq.generalized_forces.as_slice()),
            }
        }
    }
}

/// Every block of two sets of partials, with names, as (name, a, b).
fn blocks<'a>(
    a: &'a EquationPartials,
    b: &'a EquationPartials,
) -> Vec<(String, &'a DMatrix<f64>, &'a DMatrix<f64>)> {
    let mut v = vec![
        ("M".to_string(), &a.equations.mass_matrix, &b.equations.mass_matrix),
        ("dk/dY".into(), &a.gyroscopic_by_coordinates, &b.gyroscopic_by_coordinates),
        ("dk/dYd".into(), &a.gyroscopic_by_rates, &b.gyroscopic_by_rates),
        (
            "dg/dY".into(),
            &a.generalized_forces_by_coordinates,
            &b.generalized_forces_by_coordinates,
        ),
        ("dg/dYd".into(), &a.generalized_forces_by_rates, &b.generalized_forces_by_rates),
        ("dg/dF".into(), &a.generalized_forces_by_forces, &b.generalized_forces_by_forces),
    ];
    for (k, (x, y)) in
        a.mass_matrix_by_coordinates.iter().zip(&b.mass_matrix_by_coordinates).enumerate()
    {
        v.push((format!("dM/dY{k}"), x, y));
    }
    v
}

/// The largest difference of two sets of partials, each block relative to its largest entry
/// in `b` (at least 1).
fn largest_difference(a: &EquationPartials, b: &EquationPartials) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for (name, x, y) in blocks(a, b) {
        let scale = y.amax().max(1.0);
        let d = (x - y).amax() / scale;
        if d > worst.0 {
            worst = (d, name);
        }
    }
    for (x, y) in [
        (&a.equations.gyroscopic, &b.equations.gyroscopic),
        (&a.equations.generalized_forces, &b.equations.generalized_forces),
    ] {
        let d = (x - y).amax() / y.amax().max(1.0);
        if d > worst.0 {
            worst = (d, "k or g".into());
        }
    }
    worst
}

#[test]
fn generated_partials_are_exact_and_agree_with_the_tape_and_with_differences() {
    let mut rng = SplitMix(2027);
    for (geometry, engine) in generated_engines() {
        let name = geometry.name().to_string();
        assert!(engine.exact_partials(), "{name}: the generated engine's partials are exact");
        let tape = DynamicsEngine::tape(&geometry).unwrap();
        assert!(tape.exact_partials());
        let reference = DynamicsEngine::reference(&geometry);
        assert!(!reference.exact_partials(), "{name}: the hand-written engine differences");
        for _ in 0..4 {
            let inputs = random_inputs(&mut rng, &geometry);
            let exact = partials(&engine, &inputs);
            // The values are the engine's equations.
            let values = equations(&engine, &inputs, &inputs.state, &inputs.forces);
            assert!(
                (&values.mass_matrix - &exact.equations.mass_matrix).amax()
                    <= 1e-12 * values.mass_matrix.amax()
            );
            let (d, block) = largest_difference(&exact, &partials(&tape, &inputs));
            assert!(d <= 1e-12, "{name}: generated and tape partials differ by {d:e} in {block}");
            // Central differences of the generated equations, and of the hand-written engine
            // (an independent derivation).
            let mut differences =
                EquationPartials::zeros(engine.coordinate_count(), engine.points().len());
            central_difference_partials(
                |s, f, o| *o = equations(&engine, &inputs, s, f),
                &inputs.state,
                &inputs.forces,
                &mut differences,
            );
            let (d, block) = largest_difference(&exact, &differences);
            assert!(d <= 1e-7, "{name}: exact partials and differences differ by {d:e} in {block}");
            let (d, block) = largest_difference(&exact, &partials(&reference, &inputs));
            assert!(
                d <= 1e-6,
                "{name}: exact and hand-written engine's partials differ by {d:e} in {block}"
            );
        }
    }
}

#[test]
fn a_wrong_partial_is_caught() {
    // The comparison can fail: one entry of dM/dY changed by 1e-6 of the block's scale.
    let geometry = shipped("geometry/sprung-conveyor.json");
    let engine: DynamicsEngine = maglev_dynamics::SprungConveyor::new().into();
    let inputs = random_inputs(&mut SplitMix(5), &geometry);
    let exact = partials(&engine, &inputs);
    let mut wrong = exact.clone();
    let scale = wrong.mass_matrix_by_coordinates[6].amax();
    wrong.mass_matrix_by_coordinates[6][(2, 6)] += 1e-6 * scale.max(1.0);
    assert!(largest_difference(&wrong, &exact).0 > 1e-7);
}

#[test]
fn forward_dynamics_derivatives_agree_with_differences_of_the_accelerations() {
    let mut rng = SplitMix(99);
    let accelerations = |engine: &DynamicsEngine,
                         inputs: &Inputs,
                         state: &TreeState,
                         forces: &[Vector3<f64>],
                         extra: &DVector<f64>| {
        let eq = equations(engine, inputs, state, forces);
        let rhs = &eq.generalized_forces - &eq.gyroscopic + extra;
        eq.mass_matrix.cholesky().unwrap().solve(&rhs)
    };
    for (geometry, engine) in generated_engines() {
        let name = geometry.name().to_string();
        let n = engine.coordinate_count();
        for _ in 0..3 {
            let inputs = random_inputs(&mut rng, &geometry);
            let p = partials(&engine, &inputs);
            let d = forward_dynamics_derivatives(&p).unwrap();
            let zero = DVector::zeros(n);
            let ydd = accelerations(&engine, &inputs, &inputs.state, &inputs.forces, &zero);
            assert!((&d.accelerations - &ydd).amax() <= 1e-10 * ydd.amax().max(1.0), "{name}");
            let by_forces = d.by_forces(&p);
            let scale = |m: &DMatrix<f64>| m.amax().max(1.0);
            for k in 0..2 * n {
                let h = 1e-6;
                let (mut up, mut down) = (inputs.state.clone(), inputs.state.clone());
                if k < n {
                    up.coordinates[k] += h;
                    down.coordinates[k] -= h;
                } else {
                    up.rates[k - n] += h;
                    down.rates[k - n] -= h;
                }
                let column = (accelerations(&engine, &inputs, &up, &inputs.forces, &zero)
                    - accelerations(&engine, &inputs, &down, &inputs.forces, &zero))
                    / (2.0 * h);
                let (exact, s) = if k < n {
                    (d.by_coordinates.column(k).into_owned(), scale(&d.by_coordinates))
                } else {
                    (d.by_rates.column(k - n).into_owned(), scale(&d.by_rates))
                };
                let e = (&exact - &column).amax() / s;
                assert!(e <= 1e-7, "{name}: dYdd/dx{k} differs from differences by {e:e}");
            }
            for k in 0..n {
                let h = 1e-3;
                let mut extra = DVector::zeros(n);
                extra[k] = h;
                let up = accelerations(&engine, &inputs, &inputs.state, &inputs.forces, &extra);
                extra[k] = -h;
                let down = accelerations(&engine, &inputs, &inputs.state, &inputs.forces, &extra);
                let e = (d.by_generalized_forces.column(k) - (up - down) / (2.0 * h)).amax()
                    / scale(&d.by_generalized_forces);
                assert!(e <= 1e-9, "{name}: dYdd/dQ{k} differs by {e:e}");
            }
            for c in [0, 3 * geometry.points().len() - 1] {
                let h = 1e-3;
                let (mut up, mut down) = (inputs.forces.clone(), inputs.forces.clone());
                up[c / 3][c % 3] += h;
                down[c / 3][c % 3] -= h;
                let column = (accelerations(&engine, &inputs, &inputs.state, &up, &zero)
                    - accelerations(&engine, &inputs, &inputs.state, &down, &zero))
                    / (2.0 * h);
                let e = (by_forces.column(c) - column).amax() / scale(&by_forces);
                assert!(e <= 1e-9, "{name}: dYdd/dF{c} differs by {e:e}");
            }
        }
    }
}

#[test]
fn an_engine_without_exact_partials_differences_its_equations() {
    // The chains are generated without partials: the trait's default differences them.
    let geometry = fixture("chain-2");
    let engine: DynamicsEngine = chain::Chain2::new().into();
    assert!(!engine.exact_partials());
    let tape = DynamicsEngine::tape(&geometry).unwrap();
    let inputs = random_inputs(&mut SplitMix(3), &geometry);
    let (d, block) = largest_difference(&partials(&engine, &inputs), &partials(&tape, &inputs));
    assert!(d <= 1e-7, "chain-2: differences and exact partials differ by {d:e} in {block}");
}

#[test]
fn generated_point_jacobians_agree_with_the_tape_and_with_differences() {
    let mut rng = SplitMix(41);
    for (geometry, engine) in generated_engines() {
        let name = geometry.name().to_string();
        let (n, points) = (engine.coordinate_count(), engine.points().len());
        let tape = DynamicsEngine::tape(&geometry).unwrap();
        let reference = DynamicsEngine::reference(&geometry);
        for _ in 0..3 {
            let inputs = random_inputs(&mut rng, &geometry);
            let state = (inputs.state.coordinates.as_slice(), inputs.state.rates.as_slice());
            let jacobians = |engine: &DynamicsEngine| {
                let mut out = vec![PointJacobian::zeros(n); points];
                engine.point_jacobians(state, &mut out);
                out
            };
            let (exact, taped, differenced) =
                (jacobians(&engine), jacobians(&tape), jacobians(&reference));
            for p in 0..points {
                let blocks = |j: &PointJacobian| {
                    [
                        j.position_by_coordinates.clone(),
                        j.velocity_by_coordinates.clone(),
                        j.velocity_by_rates.clone(),
                    ]
                };
                for (b, ((x, y), z)) in blocks(&exact[p])
                    .iter()
                    .zip(&blocks(&taped[p]))
                    .zip(&blocks(&differenced[p]))
                    .enumerate()
                {
                    let scale = y.amax().max(1.0);
                    let tape_error = (x - y).amax() / scale;
                    assert!(tape_error <= 1e-12, "{name}: point {p} block {b}: {tape_error:e}");
                    let difference_error = (x - z).amax() / scale;
                    assert!(
                        difference_error <= 1e-7,
                        "{name}: point {p} block {b}: {difference_error:e} from differences"
                    );
                }
            }
        }
    }
}
