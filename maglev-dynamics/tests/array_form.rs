//! The two forms of emitted code give the same bits: every temporary a `let` (the shipped
//! `Conveyor` and `SprungConveyor`) or an element of one array (`ConveyorArrays`,
//! `SprungConveyorArrays`, generated with `EmitOptions::most_let_temporaries` 0: the form of
//! functions above 2000 temporaries, which a debug build of `let`s cannot compile). Every
//! method: equations, kinematics, selected kinematics, stage, partials, point Jacobians.

mod common;

use common::trees::SplitMix;
use common::{jacobian_bits, kinematics_bits, partials_bits};
use maglev_dynamics::{
    EquationPartials, Equations, InertialParameters, MultibodyDynamics, PointJacobian,
    PointKinematics, State, TreeState, Vector3, Vector6, VehicleDynamics,
};

mod arrays {
    use crate::common::fixture;
    fixture!(conveyor, "conveyor-arrays.rs", ConveyorArrays);
    fixture!(sprung, "sprung-conveyor-arrays.rs", SprungConveyorArrays);
}

fn geometry(file: &str) -> maglev_dynamics::Geometry {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry").join(file);
    maglev_dynamics::Geometry::read(&path).unwrap()
}

#[test]
fn the_rigid_conveyor_in_arrays_is_the_conveyor_bit_for_bit() {
    let (lets, arrays) = (maglev_dynamics::Conveyor::new(), arrays::ConveyorArrays::new());
    let points = lets.points().len();
    let parameters = InertialParameters::of_geometry(&geometry("conveyor.json"));
    let mut rng = SplitMix(11);
    for _ in 0..8 {
        let state = State {
            coordinates: Vector6::from_fn(|_, _| rng.next() * 0.4),
            rates: Vector6::from_fn(|_, _| rng.next()),
        };
        let forces: Vec<Vector3<f64>> =
            (0..points).map(|_| Vector3::new(rng.next(), rng.next(), rng.next()) * 100.0).collect();
        let (mut a, mut b) = (Equations::default(), Equations::default());
        lets.equations(&parameters, &state, &forces, 9.81, &mut a);
        arrays.equations(&parameters, &state, &forces, 9.81, &mut b);
        assert_eq!(a, b);
        let (mut ka, mut kb) =
            (vec![PointKinematics::default(); points], vec![PointKinematics::default(); points]);
        lets.point_kinematics(&state, &mut ka);
        arrays.point_kinematics(&state, &mut kb);
        assert_eq!(kinematics_bits(&ka), kinematics_bits(&kb));
        let chosen = [3, 0, 3, 7];
        let (mut sa, mut sb) =
            (vec![PointKinematics::default(); 4], vec![PointKinematics::default(); 4]);
        lets.selected_point_kinematics(&state, &chosen, &mut sa);
        arrays.selected_point_kinematics(&state, &chosen, &mut sb);
        assert_eq!(kinematics_bits(&sa), kinematics_bits(&sb));
        // One integration stage with forces from the kinematics.
        let stage = |engine: &dyn VehicleDynamics| {
            let selection = engine.select_points(&chosen);
            let mut kinematics = vec![PointKinematics::default(); chosen.len()];
            let mut stage_forces = vec![Vector3::zeros(); points];
            let mut out = Equations::default();
            let mut apply = |k: &[PointKinematics], f: &mut [Vector3<f64>]| {
                f[0] = Vector3::new(0.0, 0.0, 1e4 * k[0].position.z);
                true
            };
            assert!(engine.stage(
                &parameters,
                &state,
                &selection,
                &mut kinematics,
                &mut stage_forces,
                &mut apply,
                9.81,
                &mut out
            ));
            (kinematics_bits(&kinematics), out)
        };
        assert_eq!(stage(&lets), stage(&arrays));
        let (mut pa, mut pb) =
            (EquationPartials::zeros(6, points), EquationPartials::zeros(6, points));
        lets.equation_partials(&parameters, &state, &forces, 9.81, &mut pa);
        arrays.equation_partials(&parameters, &state, &forces, 9.81, &mut pb);
        assert_eq!(partials_bits(&pa), partials_bits(&pb));
        let (mut ja, mut jb) =
            (vec![PointJacobian::zeros(6); points], vec![PointJacobian::zeros(6); points]);
        lets.point_jacobians(&state, &mut ja);
        arrays.point_jacobians(&state, &mut jb);
        assert_eq!(jacobian_bits(&ja), jacobian_bits(&jb));
    }
}

#[test]
fn the_sprung_conveyor_in_arrays_is_the_sprung_conveyor_bit_for_bit() {
    let (lets, arrays) =
        (maglev_dynamics::SprungConveyor::new(), arrays::SprungConveyorArrays::new());
    let (n, points) = (lets.coordinate_count(), lets.points().len());
    let parameters = InertialParameters::of_geometry(&geometry("sprung-conveyor.json"));
    let mut rng = SplitMix(12);
    for _ in 0..8 {
        let state = TreeState {
            coordinates: maglev_dynamics::DVector::from_fn(n, |_, _| rng.next() * 0.4),
            rates: maglev_dynamics::DVector::from_fn(n, |_, _| rng.next()),
        };
        let forces: Vec<Vector3<f64>> =
            (0..points).map(|_| Vector3::new(rng.next(), rng.next(), rng.next()) * 100.0).collect();
        assert_eq!(
            lets.evaluate(&parameters, &state, &forces, 9.81),
            arrays.evaluate(&parameters, &state, &forces, 9.81)
        );
        let chosen = [5, 1, 1, 11];
        let (mut sa, mut sb) =
            (vec![PointKinematics::default(); 4], vec![PointKinematics::default(); 4]);
        lets.selected_point_kinematics(&state, &chosen, &mut sa);
        arrays.selected_point_kinematics(&state, &chosen, &mut sb);
        assert_eq!(kinematics_bits(&sa), kinematics_bits(&sb));
        let (mut pa, mut pb) =
            (EquationPartials::zeros(n, points), EquationPartials::zeros(n, points));
        lets.equation_partials(&parameters, &state, &forces, 9.81, &mut pa);
        arrays.equation_partials(&parameters, &state, &forces, 9.81, &mut pb);
        assert_eq!(partials_bits(&pa), partials_bits(&pb));
    }
}

#[test]
fn the_array_form_is_what_the_arrays_fixture_has() {
    // The comparison means something only if the fixture really is in the other form.
    let code = std::fs::read_to_string(concat!(env!("OUT_DIR"), "/conveyor-arrays.rs")).unwrap();
    let shipped = std::fs::read_to_string(concat!(env!("OUT_DIR"), "/conveyor.rs")).unwrap();
    assert!(code.matches("let mut t = [0.0f64;").count() >= 5, "every function in arrays");
    assert!(!code.contains("let t0 ="));
    assert!(shipped.contains("let t0 ="));
}
