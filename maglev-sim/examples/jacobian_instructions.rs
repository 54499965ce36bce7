//! The straight ride's plant Jacobian (`Simulation::plant_jacobian`) `count` times at its
//! levitation point: a fixed workload for `valgrind --tool=callgrind`, whose instruction
//! counts are repeatable where wall time is not (BENCHMARKS.md, "Derivatives").
//!
//!     cargo build --release -p maglev-sim --example jacobian_instructions
//!     valgrind --tool=callgrind target/release/examples/jacobian_instructions 2000

use maglev_sim::{controller_design, levitating_at_rest, Scenario, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let count: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(2000);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scenario = levitating_at_rest(&Scenario::read(&root.join("scenarios/straight-ride.json"))?);
    let design = controller_design(&scenario)?;
    let mut sim = Simulation::new(&scenario)?;
    let heads = sim.plant().heads().len();
    sim.hold_voltages(&vec![design.operating_point.voltage; heads]);
    let mut sum = 0.0;
    for _ in 0..count {
        sum += sim.plant_jacobian()?.a[(7, 3)];
    }
    println!("{sum}");
    Ok(())
}
