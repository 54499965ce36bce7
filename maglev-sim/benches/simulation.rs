//! Criterion group `simulation`, id `straight_ride`: the whole 5 s straight ride of the paper
//! (`scenarios/straight-ride.json`: set-up, controller design, 25 000 controller samples with
//! RK4 steps, recording at 1 kHz) without file output. The scenario file and its magnet table
//! are read once, outside the measurement.
//!
//! Run: `cargo bench -p maglev-sim --bench simulation`

use criterion::{criterion_group, criterion_main, Criterion};
use maglev_sim::Scenario;

fn bench(c: &mut Criterion) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let scenario = Scenario::read(&path).unwrap();
    let mut group = c.benchmark_group("simulation");
    group.sample_size(20);
    group.bench_function("straight_ride", |b| {
        b.iter(|| {
            let out = maglev_sim::run(&scenario, &mut |_| {}).unwrap();
            assert!(out.error.is_none());
            out
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
