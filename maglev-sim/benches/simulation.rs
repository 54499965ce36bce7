//! Criterion group `simulation`: the whole 5 s straight ride of the paper, set-up, controller
//! design, 25 000 controller samples with RK4 steps, recording at 1 kHz, without file output,
//! on the rigid conveyor (id `straight_ride`, `scenarios/straight-ride.json`, the generated
//! single-body engine) and on the sprung conveyor (id `sprung_straight_ride`,
//! `scenarios/sprung-straight-ride.json`, ten coordinates on the tree engine a multibody
//! scenario runs on). The scenario files and their magnet table are read once, outside the
//! measurement.
//!
//! Run: `cargo bench -p maglev-sim --bench simulation`

use criterion::{criterion_group, criterion_main, Criterion};
use maglev_sim::Scenario;

fn bench(c: &mut Criterion) {
    let scenarios = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut group = c.benchmark_group("simulation");
    group.sample_size(20);
    for (id, file) in [
        ("straight_ride", "straight-ride.json"),
        ("sprung_straight_ride", "sprung-straight-ride.json"),
    ] {
        let scenario = Scenario::read(&scenarios.join(file)).unwrap();
        group.bench_function(id, |b| {
            b.iter(|| {
                let out = maglev_sim::run(&scenario).unwrap();
                assert!(out.output.error().is_none());
                out
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
