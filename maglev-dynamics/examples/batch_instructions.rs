//! The conveyor's M, k and g at 64 states, `count` times, one state at a time (`scalar`) or
//! through the batch API (`batch`, or `batch_without_forces`: no point forces): a fixed
//! workload for `valgrind --tool=callgrind`
//! (instruction counts are repeatable where wall time is not).
//!
//!     cargo build --release -p maglev-dynamics --example batch_instructions
//!     valgrind --tool=callgrind target/release/examples/batch_instructions batch 1000

use std::hint::black_box;
use std::path::Path;

use maglev_dynamics::{
    Conveyor, EquationBatch, Equations, Geometry, InertialParameters, State, Vector3, Vector6,
    VehicleDynamics,
};

const STATES: usize = 64;

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "batch".into());
    let count: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1000);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    let parameters = InertialParameters::of_geometry(&Geometry::read(&path).unwrap());
    let engine = Conveyor::new();
    let points = engine.points().len();
    let coordinates: Vec<f64> =
        (0..STATES * 6).map(|i| 0.01 * ((i * 7919) % 13) as f64 - 0.06).collect();
    let rates: Vec<f64> = (0..STATES * 6).map(|i| 0.1 - 0.02 * (i % 11) as f64).collect();
    let forces = vec![Vector3::new(1.0, -2.0, 150.0); points];
    let flat_forces: Vec<f64> = (0..STATES * points).flat_map(|_| [1.0, -2.0, 150.0]).collect();
    match mode.as_str() {
        "scalar" => {
            let mut out = Equations::default();
            for _ in 0..count {
                for i in 0..STATES {
                    let state = State {
                        coordinates: Vector6::from_column_slice(&coordinates[i * 6..i * 6 + 6]),
                        rates: Vector6::from_column_slice(&rates[i * 6..i * 6 + 6]),
                    };
                    engine.equations(&parameters, black_box(&state), &forces, 9.81, &mut out);
                    black_box(&out);
                }
            }
        }
        "batch" | "batch_without_forces" => {
            let mut out = EquationBatch::zeros(6, STATES);
            let forces = (mode == "batch").then_some(flat_forces.as_slice());
            for _ in 0..count {
                let states = (coordinates.as_slice(), rates.as_slice());
                engine.equations_batch(&parameters, black_box(states), forces, 9.81, &mut out);
                black_box(&out);
            }
        }
        other => panic!("mode `{other}`: scalar, batch or batch_without_forces"),
    }
}
