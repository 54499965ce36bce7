//! Evaluation cost of the magnet models (called 4 times per RK4 stage for each of the four
//! magnets at 5 kHz and more) and of generating the default table.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use maglev_plant::{
    magnet::default_table, magnet::Electromagnet, magnet::MagnetInput, magnet::MagnetModel,
    magnet::MagnetOutput, magnet::PlantMagnetOutput,
};

fn inputs() -> Vec<MagnetInput> {
    (0..64)
        .map(|k| MagnetInput {
            current_linkage: -3000.0 + 140.0 * k as f64,
            air_gap: 1.5e-3 + 4e-5 * k as f64,
            lateral_offset: -2e-3 + 6e-5 * k as f64,
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let table = default_table().model();
    let em = Electromagnet::default();
    let xs = inputs();
    c.bench_function("TableMagnet::evaluate (64 calls)", |b| {
        b.iter(|| {
            for x in &xs {
                black_box(table.evaluate(black_box(*x)).unwrap());
            }
        })
    });
    // The plant's call: all four magnets of a stage through one dynamic call, 16 stages.
    let model: &dyn MagnetModel = &table;
    c.bench_function("evaluate_all_4 (16 calls)", |b| {
        let mut out = [MagnetOutput::default(); 4];
        b.iter(|| {
            for x in xs.chunks_exact(4) {
                black_box(model).evaluate_all(black_box(x), &mut out).unwrap();
                black_box(&out);
            }
        })
    });
    c.bench_function("evaluate_for_plant_4 (16 calls)", |b| {
        let mut out = [PlantMagnetOutput::default(); 4];
        b.iter(|| {
            for x in xs.chunks_exact(4) {
                black_box(model).evaluate_for_plant(black_box(x), &mut out).unwrap();
                black_box(&out);
            }
        })
    });
    c.bench_function("Electromagnet::evaluate (64 calls)", |b| {
        b.iter(|| {
            for x in &xs {
                black_box(em.evaluate(black_box(*x)).unwrap());
            }
        })
    });
    c.bench_function("default_table()", |b| b.iter(|| black_box(default_table())));
    c.bench_function("TableMagnet::new(default table)", |b| {
        let t = default_table();
        b.iter(|| black_box(t.model()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
