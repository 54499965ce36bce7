//! Runs integration stages of the generated conveyor engine for an instruction count with
//! callgrind: the kinematics of the 4 support magnets, a lift force on each from them, then
//! M, k and g, either as `selected_point_kinematics` + `equations` (`separate`) or as one
//! `stage` call (`stage`), through the trait object as the simulation calls it.
//!
//! ```text
//! cargo build --release -p maglev-dynamics --example stage_instructions
//! valgrind --tool=callgrind --callgrind-out-file=/tmp/stage.out \
//!     target/release/examples/stage_instructions both 100000
//! callgrind_annotate --inclusive=yes /tmp/stage.out | grep -E 'run_|Conveyor'
//! ```
//!
//! The two loops are functions of their own (`run_separate`, `run_stage`), so their
//! inclusive counts divided by the number of stages are the cost per stage; both print the
//! same checksum.

use std::hint::black_box;

use maglev_dynamics::{
    Conveyor, Equations, InertialParameters, Matrix3, PointKinematics, State, Vector3, Vector6,
    VehicleDynamics,
};

/// The support magnets of the conveyor.
const MAGNETS: [usize; 4] = [0, 1, 2, 3];

/// A lift on each magnet falling with its height.
fn lift(kinematics: &[PointKinematics], forces: &mut [Vector3<f64>]) {
    for (&p, k) in MAGNETS.iter().zip(kinematics) {
        forces[p] = Vector3::new(0.0, 0.0, 257.0 - 1.0e3 * k.position.z);
    }
}

/// The state of stage `i`: small angles, changing from stage to stage.
fn state(i: usize) -> State {
    let t = i as f64 * 1e-4;
    State {
        coordinates: Vector6::new(t, 0.01 * t.sin(), -0.01, 1e-3 * t.cos(), 2e-3, 0.05 * t.sin()),
        rates: Vector6::new(1.0, 0.01, 1e-3, 1e-3, -2e-3, 0.05),
    }
}

#[inline(never)]
fn run_separate(engine: &dyn VehicleDynamics, parameters: &InertialParameters, n: usize) -> f64 {
    let mut kinematics = [PointKinematics::default(); 4];
    let mut forces = vec![Vector3::zeros(); engine.points().len()];
    let mut out = Equations::default();
    let mut sum = 0.0;
    for i in 0..n {
        let s = black_box(state(i));
        engine.selected_point_kinematics(&s, &MAGNETS, &mut kinematics);
        lift(&kinematics, &mut forces);
        engine.equations(parameters, &s, &forces, 9.81, &mut out);
        sum += out.generalized_forces[2] + out.mass_matrix[(3, 4)];
    }
    sum
}

#[inline(never)]
fn run_stage(engine: &dyn VehicleDynamics, parameters: &InertialParameters, n: usize) -> f64 {
    let selection = engine.select_points(&MAGNETS);
    let mut kinematics = [PointKinematics::default(); 4];
    let mut forces = vec![Vector3::zeros(); engine.points().len()];
    let mut out = Equations::default();
    let mut sum = 0.0;
    for i in 0..n {
        let s = black_box(state(i));
        let done = engine.stage(
            parameters,
            &s,
            &selection,
            &mut kinematics,
            &mut forces,
            &mut |k, f| {
                lift(k, f);
                true
            },
            9.81,
            &mut out,
        );
        assert!(done);
        sum += out.generalized_forces[2] + out.mass_matrix[(3, 4)];
    }
    sum
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map_or("both", String::as_str);
    let n: usize = args.get(2).map_or(100_000, |a| a.parse().expect("a number of stages"));
    let engine: Box<dyn VehicleDynamics> = Box::new(Conveyor::new());
    let parameters =
        InertialParameters::vehicle(105.0, Matrix3::from_diagonal(&Vector3::new(14.5, 15.2, 27.9)));
    if which == "separate" || which == "both" {
        println!(
            "separate: {n} stages, checksum {}",
            run_separate(engine.as_ref(), &parameters, n)
        );
    }
    if which == "stage" || which == "both" {
        println!("stage:    {n} stages, checksum {}", run_stage(engine.as_ref(), &parameters, n));
    }
}
