//! Criterion group `codegen`: derivation + CSE + emission of `geometry/conveyor.json`.
//!
//! Group `multibody`: the whole generator on trees: `geometry/sprung-conveyor.json`
//! (`sprung_conveyor`, 10 coordinates) and the chain of 16 revolute links with skewed axes of
//! `maglev-dynamics/fixtures/trees.rs` (`chain_16`, 22 coordinates).
//!
//! Run: `cargo bench -p maglev-codegen --bench codegen`

use std::hint::black_box;
use std::path::Path;

use codegen::generate;
use criterion::{criterion_group, criterion_main, Criterion};
use maglev_geometry::Geometry;

#[allow(dead_code)]
#[path = "../../maglev-dynamics/fixtures/trees.rs"]
mod trees;

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    let geometry = maglev_geometry::Geometry::read(&path).unwrap();
    let options = codegen::EmitOptions::default();
    let mut group = c.benchmark_group("codegen");
    group.sample_size(30);
    group.bench_function("conveyor", |b| {
        b.iter(|| {
            let (_, programs) = maglev_cas::programs(&geometry).unwrap();
            codegen::emit(&geometry, &programs, &options).unwrap()
        })
    });
    group.bench_function("derive", |b| b.iter(|| maglev_cas::derive(&geometry).unwrap()));
    group.finish();

    let sprung = Geometry::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/sprung-conveyor.json"),
    )
    .unwrap();
    let chain = Geometry::parse("chain-16.json".as_ref(), &trees::chain_json(16)).unwrap();
    let mut group = c.benchmark_group("multibody");
    group.sample_size(10);
    for (id, geometry) in [("sprung_conveyor", &sprung), ("chain_16", &chain)] {
        group.bench_function(id, |b| b.iter(|| generate(black_box(geometry), &options).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
