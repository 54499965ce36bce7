//! The sprung conveyor's (or with `conveyor`, the conveyor's) M, k and g, `count` times at one
//! state, by the engine compiled at run time (`compiled`: `TreeTape::compiled`,
//! `TapeDynamics::compiled`) or the generated one (`generated`): a fixed workload for
//! `valgrind --tool=callgrind` (instruction counts are repeatable where wall time is not).
//!
//!     cargo build --release -p maglev-dynamics --example compiled_instructions
//!     valgrind --tool=callgrind target/release/examples/compiled_instructions compiled 10000
//!     valgrind --tool=callgrind target/release/examples/compiled_instructions compiled 10000 conveyor

use std::hint::black_box;
use std::path::Path;

use maglev_dynamics::{
    Conveyor, DynamicsEngine, Equations, Geometry, InertialParameters, SprungConveyor,
    TapeDynamics, TreeEquations, TreeState, TreeTape, Vector3,
};

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "compiled".into());
    let count: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let rigid = args.next().as_deref() == Some("conveyor");
    let file = if rigid { "conveyor.json" } else { "sprung-conveyor.json" };
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry").join(file);
    let geometry = Geometry::read(&path).unwrap();
    let engine: DynamicsEngine = match (mode.as_str(), rigid) {
        ("compiled", false) => DynamicsEngine::tree(TreeTape::compiled(&geometry).unwrap()),
        ("compiled", true) => DynamicsEngine::rigid(TapeDynamics::compiled(&geometry).unwrap()),
        ("generated", false) => SprungConveyor::new().into(),
        ("generated", true) => Conveyor::new().into(),
        (other, _) => panic!("mode `{other}`: compiled or generated"),
    };
    let parameters = InertialParameters::of_geometry(&geometry);
    let n = engine.coordinate_count();
    let mut state = TreeState::zeros(n);
    for i in 0..n {
        state.coordinates[i] = 0.01 * i as f64;
        state.rates[i] = 0.1 - 0.02 * i as f64;
    }
    let forces = vec![Vector3::new(1.0, -2.0, 150.0); geometry.points().len()];
    match &engine {
        DynamicsEngine::Tree(engine) => {
            let mut out = TreeEquations::zeros(n);
            for _ in 0..count {
                engine.equations(&parameters, black_box(&state), &forces, 9.81, &mut out);
                black_box(&out);
            }
        }
        DynamicsEngine::Rigid(engine) => {
            let state = state.vehicle();
            let mut out = Equations::default();
            for _ in 0..count {
                engine.equations(&parameters, black_box(&state), &forces, 9.81, &mut out);
                black_box(&out);
            }
        }
    }
}
