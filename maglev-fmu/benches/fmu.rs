//! Criterion group `fmu`: the FMU models against the simulator's own calls, on the straight
//! ride's vehicle (the rigid conveyor: 16 states, 4 coils).
//!
//! - `plant_evaluation`: `OpenLoopPlant::derivative`, the simulator's plant x' = f(x) at the
//!   levitation point;
//! - `fmu_get_derivatives`: what `fmi2SetContinuousStates` + `fmi2GetDerivatives` do at the
//!   same state (`PlantFmu`, without the C layer's pointer checks);
//! - `fmu_jacobian_directional`: the whole Jacobian (every derivative and output by every state
//!   and input) from one directional derivative per known after a state change;
//! - `fmu_jacobian_differences`: the derivatives' part of it by central differences, 2n calls
//!   of the derivatives, as an importer without directional derivatives does;
//! - `closed_loop_straight_ride`: the closed-loop FMU stepped over the 5 s straight ride at its
//!   output rate (1 ms, 5 000 `doStep`s, every output readable after each);
//! - `run_straight_ride`: the same scenario through the run door (`Simulation::run`, rows
//!   computed and discarded), what `maglev run` does before writing.
//!
//! Run: `cargo bench -p maglev-fmu --bench fmu`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use maglev_fmu::{ClosedLoopFmu, FmiVersion, Interface, Model, PlantFmu, Role};
use maglev_sim::{levitating_at_rest, Discard, OpenLoopPlant, RunControl, Scenario, Simulation};

fn started(model: &mut dyn Model) {
    model.setup_experiment(0.0).unwrap();
    model.enter_initialization().unwrap();
    model.exit_initialization().unwrap();
}

fn bench(c: &mut Criterion) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/straight-ride.json");
    let ride = Scenario::read(&path).unwrap();
    let levitating = levitating_at_rest(&ride);
    let mut group = c.benchmark_group("fmu");

    let mut plant = OpenLoopPlant::new(&levitating).unwrap();
    let x = plant.start_state().to_vec();
    let n = x.len();
    let mut dx = vec![0.0; n];
    group.bench_function("plant_evaluation", |b| {
        b.iter(|| plant.derivative(0.0, black_box(&x), &mut dx).unwrap())
    });

    let mut fmu =
        PlantFmu::new(levitating.clone(), Interface::ModelExchange, FmiVersion::Two).unwrap();
    started(&mut fmu);
    fmu.enter_continuous_time_mode().unwrap();
    group.bench_function("fmu_get_derivatives", |b| {
        b.iter(|| {
            fmu.set_continuous_states(black_box(&x)).unwrap();
            fmu.derivatives(&mut dx).unwrap();
        })
    });

    let list = fmu.variables().list.clone();
    let references = |keep: &dyn Fn(Role) -> bool| -> Vec<u32> {
        (0..list.len() as u32).filter(|&r| keep(list[r as usize].role)).collect()
    };
    let unknowns = references(&|r| {
        matches!(
            r,
            Role::Derivative(_)
                | Role::AirGap(_)
                | Role::LateralOffset(_)
                | Role::Current(_)
                | Role::Speed
                | Role::Pose(_)
        )
    });
    let knowns = references(&|r| matches!(r, Role::State(_) | Role::Voltage(_) | Role::Thrust));
    let mut column = vec![0.0; unknowns.len()];
    group.bench_function("fmu_jacobian_directional", |b| {
        b.iter(|| {
            fmu.set_continuous_states(black_box(&x)).unwrap();
            for &known in &knowns {
                fmu.directional_derivative(&unknowns, &[known], &[1.0], &mut column).unwrap();
            }
        })
    });
    let (mut up, mut down) = (x.clone(), x.clone());
    let (mut above, mut below) = (vec![0.0; n], vec![0.0; n]);
    group.bench_function("fmu_jacobian_differences", |b| {
        b.iter(|| {
            for j in 0..n {
                let h = 1e-6 * x[j].abs().max(1.0);
                up.copy_from_slice(&x);
                down.copy_from_slice(&x);
                up[j] += h;
                down[j] -= h;
                fmu.set_continuous_states(&up).unwrap();
                fmu.derivatives(&mut above).unwrap();
                fmu.set_continuous_states(&down).unwrap();
                fmu.derivatives(&mut below).unwrap();
                black_box((&above, &below));
            }
        })
    });

    group.sample_size(10);
    group.bench_function("closed_loop_straight_ride", |b| {
        b.iter(|| {
            let mut model = ClosedLoopFmu::new(ride.clone(), FmiVersion::Two).unwrap();
            started(&mut model);
            for k in 0..5000 {
                model.do_step(k as f64 * 1e-3, 1e-3).unwrap();
            }
            model.time()
        })
    });
    group.bench_function("run_straight_ride", |b| {
        b.iter(|| {
            let mut sim = Simulation::new(&ride).unwrap();
            sim.run(&mut Discard, &RunControl::new()).unwrap().stop
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
