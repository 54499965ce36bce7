//! Criterion group `derivatives` (the plant's part; the equations' part is in
//! `maglev-dynamics/benches/derivatives.rs`): the whole plant's Jacobian A, B, C of the
//! straight ride's vehicle (the rigid conveyor, 16 states, 4 coil voltages) levitating at rest
//! at its operating point, where `maglev linearize` and `maglev design` take it.
//!
//! - `conveyor_plant_jacobian_exact`: `Simulation::plant_jacobian`, the chain rule through the
//!   generated code's exact partials, the magnet table's bicubic, the guideway, stops, drive;
//! - `conveyor_plant_jacobian_differences`: `Simulation::plant_jacobian_by_differences`, central
//!   differences of the plant (2 evaluations per state and per input);
//! - `flexible_guideway_plant_jacobian_exact` and `_differences`: the same on
//!   `scenarios/flexible-guideway.json`'s spans, whose 48 modal coordinates and their rates
//!   make 112 states.
//!
//! Run: `cargo bench -p maglev-sim --bench jacobian`

use criterion::{criterion_group, criterion_main, Criterion};
use maglev_sim::{controller_design, levitating_at_rest, Scenario, Simulation};

/// The scenario `name` levitating at rest at its operating point.
fn levitating(name: &str) -> Simulation {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name);
    let scenario = levitating_at_rest(&Scenario::read(&path).unwrap());
    let design = controller_design(&scenario).unwrap();
    let mut sim = Simulation::new(&scenario).unwrap();
    let heads = sim.plant().heads().len();
    sim.hold_voltages(&vec![design.operating_point.voltage; heads]);
    sim
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("derivatives");
    for (id, name) in
        [("conveyor", "straight-ride.json"), ("flexible_guideway", "flexible-guideway.json")]
    {
        let mut sim = levitating(name);
        group.bench_function(format!("{id}_plant_jacobian_exact"), |b| {
            b.iter(|| sim.plant_jacobian().unwrap())
        });
        group.bench_function(format!("{id}_plant_jacobian_differences"), |b| {
            b.iter(|| sim.plant_jacobian_by_differences().unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
