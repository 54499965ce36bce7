//! The engines compiled at run time (`TapeDynamics::compiled`, `TreeTape::compiled`: the CAS's
//! programs turned into machine code by Cranelift) against the code generated at build time
//! and against the interpreted tape, bit for bit: the same programs, the same IEEE operations
//! in the same order, the same sin/cos kernels. Every method: equations, point kinematics,
//! exact partials, point Jacobians.

mod common;

use common::trees::SplitMix;
use common::{bits, jacobian_bits, kinematics_bits, partials_bits};
use maglev_dynamics::{
    DVector, DynamicsEngine, EquationPartials, Geometry, InertialParameters, PointJacobian,
    PointKinematics, TapeDynamics, TreeState, TreeTape, Vector3,
};

#[path = "common/generated.rs"]
mod generated;

use generated::{fixture, generated_engines};

/// Every method's results at one state, as bits.
fn everything(engine: &DynamicsEngine, geometry: &Geometry, rng: &mut SplitMix) -> Vec<u64> {
    let (n, points) = (engine.coordinate_count(), engine.points().len());
    let parameters = InertialParameters::of_geometry(geometry);
    let state = TreeState {
        coordinates: DVector::from_fn(n, |i, _| rng.next() * if i < 3 { 2.0 } else { 1.2 }),
        rates: DVector::from_fn(n, |_, _| rng.next() * 1.5),
    };
    let forces: Vec<Vector3<f64>> =
        (0..points).map(|_| Vector3::new(rng.next(), rng.next(), rng.next()) * 200.0).collect();
    let slices = (state.coordinates.as_slice(), state.rates.as_slice());
    let mut partials = EquationPartials::zeros(n, points);
    engine.equation_partials(&parameters, slices, &forces, 9.81, &mut partials);
    let mut jacobians = vec![PointJacobian::zeros(n); points];
    engine.point_jacobians(slices, &mut jacobians);
    let mut values = Vec::new();
    let mut kinematics = vec![PointKinematics::default(); points];
    let mut equations = maglev_dynamics::EquationBatch::zeros(n, 1);
    match engine {
        DynamicsEngine::Rigid(e) => {
            let state = state_of(&state);
            e.point_kinematics(&state, &mut kinematics);
            let mut out = maglev_dynamics::Equations::default();
            e.equations(&parameters, &state, &forces, 9.81, &mut out);
            values.extend(
                out.mass_matrix.iter().chain(&out.gyroscopic).chain(&out.generalized_forces),
            );
        }
        DynamicsEngine::Tree(e) => {
            e.point_kinematics(&state, &mut kinematics);
            let out = e.evaluate(&parameters, &state, &forces, 9.81);
            values.extend(
                out.mass_matrix.iter().chain(&out.gyroscopic).chain(&out.generalized_forces),
            );
        }
    }
    let flat: Vec<f64> = forces.iter().flat_map(|f| f.iter().copied()).collect();
    engine.equations_batch(&parameters, slices, Some(&flat), 9.81, &mut equations);
    values.extend(&equations.mass_matrices);
    let mut all = bits(values);
    all.extend(kinematics_bits(&kinematics));
    all.extend(partials_bits(&partials));
    all.extend(jacobian_bits(&jacobians));
    all
}

fn state_of(state: &TreeState) -> maglev_dynamics::State {
    maglev_dynamics::State {
        coordinates: maglev_dynamics::Vector6::from_column_slice(state.coordinates.as_slice()),
        rates: maglev_dynamics::Vector6::from_column_slice(state.rates.as_slice()),
    }
}

/// `a` and `b` agree bit for bit at a few random states.
fn assert_same_bits(what: &str, geometry: &Geometry, a: &DynamicsEngine, b: &DynamicsEngine) {
    for seed in 0..4 {
        let (mut ra, mut rb) = (SplitMix(seed), SplitMix(seed));
        let (va, vb) = (everything(a, geometry, &mut ra), everything(b, geometry, &mut rb));
        assert_eq!(va.len(), vb.len());
        let first = va.iter().zip(&vb).position(|(x, y)| x != y);
        assert!(first.is_none(), "{what}, {}: value {first:?} differs", geometry.name());
    }
}

#[test]
fn compiled_engines_are_the_generated_code_bit_for_bit() {
    let cases = generated_engines();
    for (geometry, generated) in cases {
        let compiled = DynamicsEngine::compiled(&geometry).unwrap();
        assert_same_bits("compiled against generated", &geometry, &compiled, &generated);
    }
}

#[test]
fn compiled_engines_are_the_interpreted_tape_bit_for_bit() {
    for links in [1, 4, 16] {
        let geometry = fixture(&format!("chain-{links}"));
        let compiled = DynamicsEngine::compiled(&geometry).unwrap();
        let tape = DynamicsEngine::tape(&geometry).unwrap();
        assert_same_bits("compiled against tape", &geometry, &compiled, &tape);
    }
}

#[test]
fn the_compiled_engines_say_so() {
    let rigid = generated::shipped("geometry/conveyor.json");
    assert!(TapeDynamics::compiled(&rigid).unwrap().is_compiled());
    assert!(!TapeDynamics::new(&rigid).unwrap().is_compiled());
    let tree = generated::shipped("geometry/sprung-conveyor.json");
    assert!(TreeTape::compiled(&tree).unwrap().is_compiled());
    assert!(!TreeTape::new(&tree).unwrap().is_compiled());
}
