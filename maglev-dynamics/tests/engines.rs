//! The generated and tape engines against the external reference data, the engine-independent
//! identities, and each other.

mod common;

use maglev_dynamics::Conveyor;
use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{
    Equations, Geometry, InertialParameters, Matrix3, PointKinematics, State, Vector3, Vector6,
    VehicleDynamics,
};

fn tape() -> TapeDynamics {
    TapeDynamics::new(&common::reference_geometry()).unwrap()
}

#[test]
fn generated_engine_matches_reference_data() {
    common::assert_matches_reference_data(&TestVehicle::new());
}

#[test]
fn tape_engine_matches_reference_data() {
    common::assert_matches_reference_data(&tape());
}

#[test]
fn generated_engine_satisfies_kinematic_and_lagrange_identities() {
    let engine = TestVehicle::new();
    common::check_point_kinematics_by_differences(&engine);
    common::check_mass_matrix_is_hessian_of_kinetic_energy(&engine);
    common::check_lagrange_equations_by_differences(&engine);
}

#[test]
fn tape_engine_satisfies_kinematic_and_lagrange_identities() {
    let engine = tape();
    common::check_point_kinematics_by_differences(&engine);
    common::check_mass_matrix_is_hessian_of_kinetic_energy(&engine);
    common::check_lagrange_equations_by_differences(&engine);
}

fn conveyor_geometry() -> Geometry {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    Geometry::read(&path).unwrap()
}

/// A small deterministic generator for test states.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[test]
fn three_engines_agree_on_the_conveyor() {
    let geometry = conveyor_geometry();
    assert!(Conveyor::was_generated_from(&geometry));
    let engines: [Box<dyn VehicleDynamics>; 3] = [
        Box::new(Conveyor::new()),
        Box::new(TapeDynamics::new(&geometry).unwrap()),
        Box::new(ReferenceDynamics::new(&geometry)),
    ];
    let mut rng = Lcg(7);
    let n = geometry.points().len();
    for _ in 0..50 {
        let state = State {
            coordinates: Vector6::from_fn(|i, _| rng.next() * if i < 3 { 3.0 } else { 1.5 }),
            rates: Vector6::from_fn(|_, _| rng.next() * 2.0),
        };
        let parameters = InertialParameters {
            mass: 80.0 + 30.0 * rng.next().abs(),
            first_moment: Vector3::from_fn(|_, _| rng.next() * 5.0),
            inertia: Matrix3::new(14.0, 0.3, -0.2, 0.3, 15.0, 0.1, -0.2, 0.1, 27.0),
        };
        let forces: Vec<Vector3<f64>> =
            (0..n).map(|_| Vector3::from_fn(|_, _| rng.next() * 300.0)).collect();
        let mut results = Vec::new();
        for e in &engines {
            let mut eq = Equations::default();
            e.equations(&parameters, &state, &forces, 9.81, &mut eq);
            let mut kin = vec![PointKinematics::default(); n];
            e.point_kinematics(&state, &mut kin);
            results.push((eq, kin));
        }
        for (eq, kin) in &results[1..] {
            let (eq0, kin0) = &results[0];
            let scale = |m: f64| m.max(1.0) * 1e-10;
            assert!(
                (eq.mass_matrix - eq0.mass_matrix).abs().max() < scale(eq0.mass_matrix.abs().max())
            );
            assert!(
                (eq.gyroscopic - eq0.gyroscopic).abs().max() < scale(eq0.gyroscopic.abs().max())
            );
            assert!(
                (eq.generalized_forces - eq0.generalized_forces).abs().max()
                    < scale(eq0.generalized_forces.abs().max())
            );
            for (a, b) in kin.iter().zip(kin0) {
                assert!((a.position - b.position).abs().max() < 1e-12);
                assert!((a.velocity - b.velocity).abs().max() < 1e-12);
            }
        }
    }
}

#[test]
fn generated_engine_refuses_other_geometries() {
    let geometry = conveyor_geometry();
    assert!(maglev_dynamics::generated_engine(&geometry).is_some());
    let geometry = common::tweaked(&geometry, "/points/0/position/0", |x| x + 1e-3);
    assert!(!Conveyor::was_generated_from(&geometry));
    assert!(maglev_dynamics::generated_engine(&geometry).is_none());
    let renamed = conveyor_geometry().edited(|json| json["name"] = "other".into()).unwrap();
    assert!(maglev_dynamics::generated_engine(&renamed).is_none());
}

#[test]
fn accelerations_solve_eq2_with_and_without_the_block_structure() {
    // The conveyor's M has the m E translational block (block elimination); a perturbed copy
    // does not (general Cholesky). Both must satisfy M Ydd = g - k.
    let engine = Conveyor::new();
    let parameters = InertialParameters {
        mass: 105.0,
        first_moment: Vector3::new(0.3, -0.2, 6.25),
        inertia: Matrix3::new(15.0, 0.2, -0.1, 0.2, 16.0, 0.05, -0.1, 0.05, 27.0),
    };
    let state = State {
        coordinates: Vector6::new(0.1, 2.4, -0.001, 0.02, -0.03, 0.7),
        rates: Vector6::new(0.9, -0.1, 0.01, 0.2, -0.3, 0.5),
    };
    let forces = vec![Vector3::new(10.0, -5.0, 200.0); 12];
    let mut eq = Equations::default();
    engine.equations(&parameters, &state, &forces, 9.81, &mut eq);
    let mut general = eq;
    general.mass_matrix[(0, 1)] = 1e-3;
    general.mass_matrix[(1, 0)] = 1e-3;
    for e in [eq, general] {
        let ydd = e.accelerations().unwrap();
        let residual = e.mass_matrix * ydd + e.gyroscopic - e.generalized_forces;
        assert!(residual.abs().max() < 1e-10 * e.generalized_forces.abs().max());
    }
    let mut singular = eq;
    singular.mass_matrix[(3, 3)] = -1.0;
    assert!(singular.accelerations().is_err());
}

/// `geometry/test-vehicle.json`, the vehicle of the reference data: `build.rs` generates it
/// into `$OUT_DIR` for the tests only (a fixture, not public API), through the public API as
/// any other crate's generated engine.
#[allow(dead_code)] // each test uses a different part of it
mod test_vehicle {
    include!(concat!(env!("OUT_DIR"), "/test-vehicle.rs"));
}
use test_vehicle::TestVehicle;
