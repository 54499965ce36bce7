//! The sprung conveyor's exact partials and forward-dynamics derivatives, `count` times at one
//! state: a fixed workload for `valgrind --tool=callgrind` (instruction counts are repeatable
//! where wall time is not).
//!
//!     cargo build --release -p maglev-dynamics --example derivative_instructions
//!     valgrind --tool=callgrind target/release/examples/derivative_instructions 10000

use std::hint::black_box;
use std::path::Path;

use maglev_dynamics::{
    forward_dynamics_derivatives, EquationPartials, Geometry, InertialParameters,
    MultibodyDynamics, SprungConveyor, TreeState, Vector3,
};

fn main() {
    let count: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json");
    let geometry = Geometry::read(&path).unwrap();
    let engine = SprungConveyor::new();
    let parameters = InertialParameters::of_geometry(&geometry);
    let n = engine.coordinate_count();
    let points = geometry.points().len();
    let mut state = TreeState::zeros(n);
    for i in 0..n {
        state.coordinates[i] = 0.01 * i as f64;
        state.rates[i] = 0.1 - 0.02 * i as f64;
    }
    let forces = vec![Vector3::new(1.0, -2.0, 150.0); points];
    let mut partials = EquationPartials::zeros(n, points);
    let mut sum = 0.0;
    for _ in 0..count {
        engine.equation_partials(&parameters, black_box(&state), &forces, 9.81, &mut partials);
        let d = forward_dynamics_derivatives(black_box(&partials)).unwrap();
        sum += d.by_coordinates[(2, 6)];
    }
    println!("{sum}");
}
