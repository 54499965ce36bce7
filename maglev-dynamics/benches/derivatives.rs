//! Criterion group `derivatives`: the forward dynamics of the sprung conveyor
//! (`geometry/sprung-conveyor.json`, 10 coordinates, 12 points) and its derivatives, at the
//! same 64 states with a load on the vehicle and a force at every point.
//!
//! - `sprung_conveyor_forward_dynamics`: M, k and g by the generated engine and Ydd by the
//!   tree's L^T D L solve (`TreeSolver`), as the simulation computes them;
//! - `sprung_conveyor_forward_dynamics_derivatives`: the generated engine's exact partials
//!   (`equation_partials`) and the forward-dynamics derivatives
//!   (`ForwardDynamicsDerivatives::compute`, buffers reused): Ydd, dYdd/dY, dYdd/dYd and
//!   dYdd/dQ = M^-1;
//! - `sprung_conveyor_equation_partials`: the partials alone;
//! - `sprung_conveyor_forward_dynamics_derivatives_tape`: the same by the tape engine.
//!
//! Run: `cargo bench -p maglev-dynamics --bench derivatives`

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use maglev_dynamics::{
    DVector, EquationPartials, ForwardDynamicsDerivatives, Geometry, InertialParameters, Load,
    Matrix3, MultibodyDynamics, SprungConveyor, TreeEquations, TreeSolver, TreeState, TreeTape,
    Vector3,
};

const STATES: usize = 64;

fn states(n: usize) -> Vec<TreeState> {
    let mut x: u64 = 1;
    let mut next = move || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..STATES)
        .map(|_| TreeState {
            coordinates: DVector::from_fn(n, |i, _| {
                next()
                    * match i {
                        0..3 => 2.0,
                        3..6 => 0.05,
                        _ => 0.5,
                    }
            }),
            rates: DVector::from_fn(n, |_, _| next()),
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json");
    let geometry = Geometry::read(&path).unwrap();
    assert!(SprungConveyor::was_generated_from(&geometry));
    let parameters = InertialParameters::of_geometry(&geometry).with_load(&Load {
        mass: 25.0,
        position: Vector3::new(0.0, 0.0, 0.25),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.552, 1.151, 1.443)),
    });
    let points = geometry.points().len();
    let forces: Vec<Vector3<f64>> =
        (0..points).map(|i| Vector3::new(1.0 + i as f64, -2.0, 200.0 - i as f64)).collect();
    let generated = SprungConveyor::new();
    let tape = TreeTape::new(&geometry).unwrap();
    let n = generated.coordinate_count();
    let states = states(n);
    let mut group = c.benchmark_group("derivatives");
    group.throughput(Throughput::Elements(STATES as u64));

    let mut solver = TreeSolver::of_geometry(&geometry);
    let mut equations = TreeEquations::zeros(n);
    group.bench_function("sprung_conveyor_forward_dynamics", |b| {
        b.iter(|| {
            for state in &states {
                generated.equations(&parameters, black_box(state), &forces, 9.81, &mut equations);
                black_box(solver.accelerations(&equations).unwrap());
            }
        })
    });
    let mut partials = EquationPartials::zeros(n, points);
    let mut derivatives = ForwardDynamicsDerivatives::zeros(n);
    let engines: [(&str, &dyn MultibodyDynamics); 2] = [("", &generated), ("_tape", &tape)];
    for (suffix, engine) in engines {
        group.bench_function(
            format!("sprung_conveyor_forward_dynamics_derivatives{suffix}"),
            |b| {
                b.iter(|| {
                    for state in &states {
                        engine.equation_partials(
                            &parameters,
                            black_box(state),
                            &forces,
                            9.81,
                            &mut partials,
                        );
                        derivatives.compute(&partials).unwrap();
                        black_box(&derivatives);
                    }
                })
            },
        );
    }
    group.bench_function("sprung_conveyor_equation_partials", |b| {
        b.iter(|| {
            for state in &states {
                generated.equation_partials(
                    &parameters,
                    black_box(state),
                    &forces,
                    9.81,
                    &mut partials,
                );
                black_box(&partials);
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
