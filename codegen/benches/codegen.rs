//! Criterion group `codegen`: derivation + CSE + emission of `geometry/conveyor.json`.
//!
//! Run: `cargo bench -p maglev-codegen --bench codegen`

use criterion::{criterion_group, criterion_main, Criterion};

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
}

criterion_group!(benches, bench);
criterion_main!(benches);
