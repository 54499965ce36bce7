//! Criterion group `dynamics`: the engines (generated, hand-written, tape, and the tape compiled
//! at run time) evaluate M, k and g (paper eq. 2) of the
//! conveyor at the same 64 states, with a load and with a force at every point.
//!
//! Group `point_kinematics`: the kinematics of all 12 conveyor points (`point_kinematics`)
//! against those of the 4 support magnets only (`selected_point_kinematics`), at the same
//! 64 states, for the generated and the hand-written engine.
//!
//! Group `stage`: one integration stage of the generated conveyor engine at the same 64
//! states, the kinematics of the 4 support magnets, forces from them (a trivial lift law),
//! then M, k and g: `selected_point_kinematics` + `equations` (`selected_then_equations`)
//! against `stage` with a selection made once by `select_points`.
//!
//! Run: `cargo bench -p maglev-dynamics --bench dynamics` (one group: append `-- dynamics/`,
//! `-- point_kinematics` or `-- stage/`)

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{
    Conveyor, Equations, Geometry, InertialParameters, Load, Matrix3, PointKind, PointKinematics,
    State, Vector3, Vector6, VehicleDynamics,
};

/// The forces of group `stage`: a lift on each magnet falling with its height.
fn lift(magnets: &[usize], kinematics: &[PointKinematics], forces: &mut [Vector3<f64>]) {
    for (&p, k) in magnets.iter().zip(kinematics) {
        forces[p] = Vector3::new(0.0, 0.0, 257.0 - 1.0e3 * k.position.z);
    }
}

const STATES: usize = 64;

fn states(seed: u64) -> Vec<State> {
    let mut x = seed;
    let mut next = move || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..STATES)
        .map(|_| State {
            coordinates: Vector6::from_fn(|i, _| next() * if i < 3 { 2.0 } else { 0.05 }),
            rates: Vector6::from_fn(|_, _| next()),
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    let geometry = Geometry::read(&path).unwrap();
    let parameters = InertialParameters::of_geometry(&geometry).with_load(&Load {
        mass: 25.0,
        position: Vector3::new(0.0, 0.0, 0.25),
        inertia: Matrix3::from_diagonal(&Vector3::new(0.552, 1.151, 1.443)),
    });
    let forces: Vec<Vector3<f64>> = (0..geometry.points().len())
        .map(|i| Vector3::new(1.0 + i as f64, -2.0, 200.0 - i as f64))
        .collect();
    let states = states(1);
    let engines: [(&str, Box<dyn VehicleDynamics>); 4] = [
        ("generated", Box::new(Conveyor::new())),
        ("hand_written", Box::new(ReferenceDynamics::new(&geometry))),
        ("tape", Box::new(TapeDynamics::new(&geometry).unwrap())),
        ("compiled", Box::new(TapeDynamics::compiled(&geometry).unwrap())),
    ];
    let mut group = c.benchmark_group("dynamics");
    group.throughput(Throughput::Elements(STATES as u64));
    for (id, engine) in &engines {
        group.bench_function(*id, |b| {
            let mut out = Equations::default();
            b.iter(|| {
                for s in &states {
                    engine.equations(&parameters, black_box(s), &forces, 9.81, &mut out);
                    black_box(&out);
                }
            })
        });
    }
    group.finish();

    let magnets: Vec<usize> = (0..geometry.points().len())
        .filter(|&i| geometry.points()[i].kind == PointKind::SupportMagnet)
        .collect();
    assert_eq!(magnets.len(), 4);
    let mut group = c.benchmark_group("point_kinematics");
    group.throughput(Throughput::Elements(STATES as u64));
    for (id, engine) in &engines[..2] {
        group.bench_function(format!("{id}_all_points"), |b| {
            let mut out = vec![PointKinematics::default(); geometry.points().len()];
            b.iter(|| {
                for s in &states {
                    engine.point_kinematics(black_box(s), &mut out);
                    black_box(&out);
                }
            })
        });
        group.bench_function(format!("{id}_magnets"), |b| {
            let mut out = vec![PointKinematics::default(); magnets.len()];
            b.iter(|| {
                for s in &states {
                    engine.selected_point_kinematics(black_box(s), &magnets, &mut out);
                    black_box(&out);
                }
            })
        });
    }
    group.finish();

    let mut group = c.benchmark_group("stage");
    group.throughput(Throughput::Elements(STATES as u64));
    // Through the trait object, as the simulation calls it.
    let conveyor: &dyn VehicleDynamics = engines[0].1.as_ref();
    let mut stage_forces = forces.clone();
    group.bench_function("selected_then_equations", |b| {
        let mut kinematics = vec![PointKinematics::default(); magnets.len()];
        let mut out = Equations::default();
        b.iter(|| {
            for s in &states {
                conveyor.selected_point_kinematics(black_box(s), &magnets, &mut kinematics);
                lift(&magnets, &kinematics, &mut stage_forces);
                conveyor.equations(&parameters, s, &stage_forces, 9.81, &mut out);
                black_box(&out);
            }
        })
    });
    let selection = conveyor.select_points(&magnets);
    group.bench_function("stage", |b| {
        let mut kinematics = vec![PointKinematics::default(); magnets.len()];
        let mut out = Equations::default();
        b.iter(|| {
            for s in &states {
                let done = conveyor.stage(
                    &parameters,
                    black_box(s),
                    &selection,
                    &mut kinematics,
                    &mut stage_forces,
                    &mut |k, f| {
                        lift(&magnets, k, f);
                        true
                    },
                    9.81,
                    &mut out,
                );
                black_box((done, &out));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
