//! Criterion group `batch`: M(Y) and k(Y, Yd) (paper eq. 2, with g of gravity alone) of 64
//! states of one vehicle, one state at a time (`equations` with zero point forces) against
//! the batch API (`equations_batch` without point forces: four states at once in SIMD lanes,
//! `maglev_dynamics::Batch`), per state (throughput in states), for the conveyor (6
//! coordinates, 12 points) and the sprung conveyor (10 coordinates, 12 points). The same
//! states in both, attitudes within 0.05 rad (a levitating vehicle).
//!
//! - `conveyor_scalar`, `sprung_conveyor_scalar`: `equations` for each state;
//! - `conveyor_batch`, `sprung_conveyor_batch`: one `equations_batch` of all 64, reading the
//!   states from and writing the results to flat row-major arrays;
//! - `conveyor_scalar_with_forces`, `conveyor_batch_with_forces`: the same with a force on
//!   every point (g of the point forces too).
//!
//! Group `batch_sizes`: the call the Python package makes for `dynamics.equations(q, qd)`,
//! `DynamicsEngine::equations_batch` of N = 1, 100 and 10 000 states into a new
//! `EquationBatch` (allocated in the call, as a NumPy result is), for both conveyors; the
//! figure to set beside benchmarks/python/batch.py's.
//!
//! Run: `cargo bench -p maglev-dynamics --bench batch`

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use maglev_dynamics::{
    Conveyor, DVector, EquationBatch, Equations, Geometry, InertialParameters, MultibodyDynamics,
    SprungConveyor, State, TreeEquations, TreeState, Vector3, Vector6, VehicleDynamics,
};

const STATES: usize = 64;

/// 64 states of `n` coordinates, flat (state after state): positions to 2 m, angles and joint
/// coordinates to 0.05 rad or m, rates to 1.
fn flat_states(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x: u64 = 1;
    let mut next = move || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let coordinates =
        (0..STATES * n).map(|i| next() * if i % n < 3 { 2.0 } else { 0.05 }).collect();
    let rates = (0..STATES * n).map(|_| next()).collect();
    (coordinates, rates)
}

fn geometry(file: &str) -> Geometry {
    Geometry::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry").join(file)).unwrap()
}

/// The same force on every point of every state, flat, and as the scalar code takes it.
fn forces(points: usize) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let one: Vec<Vector3<f64>> =
        (0..points).map(|i| Vector3::new(1.0 + i as f64, -2.0, 200.0 - i as f64)).collect();
    let flat = (0..STATES).flat_map(|_| one.iter().flat_map(|f| f.iter().copied())).collect();
    (flat, one)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("batch");
    group.throughput(Throughput::Elements(STATES as u64));

    let conveyor = Conveyor::new();
    let parameters = InertialParameters::of_geometry(&geometry("conveyor.json"));
    let (coordinates, rates) = flat_states(6);
    let (flat_forces, point_forces) = forces(conveyor.points().len());
    let states: Vec<State> = (0..STATES)
        .map(|i| State {
            coordinates: Vector6::from_column_slice(&coordinates[i * 6..(i + 1) * 6]),
            rates: Vector6::from_column_slice(&rates[i * 6..(i + 1) * 6]),
        })
        .collect();
    let zero_forces = vec![Vector3::zeros(); conveyor.points().len()];
    for (suffix, scalar_forces, batch_forces) in
        [("", &zero_forces, None), ("_with_forces", &point_forces, Some(flat_forces.as_slice()))]
    {
        group.bench_function(format!("conveyor_scalar{suffix}"), |b| {
            let mut out = Equations::default();
            b.iter(|| {
                for state in &states {
                    conveyor.equations(&parameters, state, scalar_forces, 9.81, &mut out);
                    black_box(&out);
                }
            })
        });
        group.bench_function(format!("conveyor_batch{suffix}"), |b| {
            let mut out = EquationBatch::zeros(6, STATES);
            b.iter(|| {
                let states = (coordinates.as_slice(), rates.as_slice());
                conveyor.equations_batch(&parameters, states, batch_forces, 9.81, &mut out);
                black_box(&out);
            })
        });
    }

    let sprung = SprungConveyor::new();
    let parameters = InertialParameters::of_geometry(&geometry("sprung-conveyor.json"));
    let n = sprung.coordinate_count();
    let (coordinates, rates) = flat_states(n);
    let zero_forces = vec![Vector3::zeros(); sprung.points().len()];
    let states: Vec<TreeState> = (0..STATES)
        .map(|i| TreeState {
            coordinates: DVector::from_column_slice(&coordinates[i * n..(i + 1) * n]),
            rates: DVector::from_column_slice(&rates[i * n..(i + 1) * n]),
        })
        .collect();
    group.bench_function("sprung_conveyor_scalar", |b| {
        let mut out = TreeEquations::zeros(n);
        b.iter(|| {
            for state in &states {
                sprung.equations(&parameters, state, &zero_forces, 9.81, &mut out);
                black_box(&out);
            }
        })
    });
    group.bench_function("sprung_conveyor_batch", |b| {
        let mut out = EquationBatch::zeros(n, STATES);
        b.iter(|| {
            let states = (coordinates.as_slice(), rates.as_slice());
            sprung.equations_batch(&parameters, states, None, 9.81, &mut out);
            black_box(&out);
        })
    });
    group.finish();
}

/// `count` states of `n` coordinates, flat, drawn as [`flat_states`] draws 64.
fn many_states(n: usize, count: usize) -> (Vec<f64>, Vec<f64>) {
    let (coordinates, rates) = flat_states(n);
    let cycle = |v: Vec<f64>| v.iter().copied().cycle().take(count * n).collect::<Vec<_>>();
    (cycle(coordinates), cycle(rates))
}

fn sizes(c: &mut Criterion) {
    let mut group = c.benchmark_group("batch_sizes");
    for file in ["conveyor.json", "sprung-conveyor.json"] {
        let geometry = geometry(file);
        let engine = maglev_dynamics::DynamicsEngine::generated(&geometry).expect("generated");
        let parameters = InertialParameters::of_geometry(&geometry);
        let n = engine.coordinate_count();
        for count in [1, 100, 10_000] {
            let (coordinates, rates) = many_states(n, count);
            group.throughput(Throughput::Elements(count as u64));
            group.bench_function(format!("{}_{count}", geometry.name()), |b| {
                b.iter(|| {
                    let mut out = EquationBatch::zeros(n, count);
                    let states = (coordinates.as_slice(), rates.as_slice());
                    engine.equations_batch(&parameters, states, None, 9.81, &mut out);
                    black_box(out)
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench, sizes);
criterion_main!(benches);
