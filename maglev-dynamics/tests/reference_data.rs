//! ReferenceDynamics against the external reference data and engine-independent identities.

mod common;

use maglev_dynamics::ReferenceDynamics;
use maglev_dynamics::{
    Equations, InertialParameters, Point, PointKinematics, State, Vector3, VehicleDynamics,
};

fn engine() -> ReferenceDynamics {
    ReferenceDynamics::new(&common::reference_geometry())
}

#[test]
fn reference_engine_matches_reference_data() {
    common::assert_matches_reference_data(&engine());
}

#[test]
fn point_velocity_is_time_derivative_of_position() {
    common::check_point_kinematics_by_differences(&engine());
}

#[test]
fn mass_matrix_is_hessian_of_kinetic_energy() {
    common::check_mass_matrix_is_hessian_of_kinetic_energy(&engine());
}

#[test]
fn gyroscopic_and_applied_forces_satisfy_lagrange_equations() {
    common::check_lagrange_equations_by_differences(&engine());
}

#[test]
fn angular_velocity_formula_matches_rotation_matrix() {
    common::check_angular_velocity_formula();
}

#[test]
fn engine_keeps_geometry_name_and_points() {
    let geometry = common::reference_geometry();
    let engine = ReferenceDynamics::new(&geometry);
    assert_eq!(engine.name(), "test-vehicle");
    assert_eq!(engine.points(), geometry.points());
}

#[test]
fn accelerations_solve_equations_of_motion() {
    let engine = engine();
    for (parameters, input) in common::sample_states() {
        let ydd = engine.accelerations(&parameters, &input.state, &input.forces, input.g0).unwrap();
        let mut eq = Equations::default();
        engine.equations(&parameters, &input.state, &input.forces, input.g0, &mut eq);
        let residual = eq.mass_matrix * ydd + eq.gyroscopic - eq.generalized_forces;
        assert!(residual.abs().max() < 1e-9 * eq.generalized_forces.abs().max().max(1.0));
    }
}

#[test]
#[should_panic(expected = "one force per point")]
fn wrong_number_of_forces_panics() {
    let engine = engine();
    let parameters = InertialParameters::of_geometry(&common::reference_geometry());
    let mut eq = Equations::default();
    engine.equations(&parameters, &State::default(), &[Vector3::zeros()], 9.81, &mut eq);
}

// The comparison helper must be able to fail: an engine that is off by a little more than the
// tolerance in any single output has to be reported.

/// Which output the perturbed engine gets wrong.
#[derive(Clone, Copy, Debug)]
enum Fault {
    MassMatrix,
    Gyroscopic,
    GeneralizedForces,
    Position,
    Velocity,
}

struct Perturbed {
    inner: ReferenceDynamics,
    fault: Fault,
}

/// Relative error slightly above the reference tolerance (scales are at least 1).
const ERROR: f64 = 3.0 * common::REFERENCE_TOLERANCE;

impl VehicleDynamics for Perturbed {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn points(&self) -> &[Point] {
        self.inner.points()
    }

    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut Equations,
    ) {
        self.inner.equations(parameters, state, forces, g0, out);
        let scale = |x: f64| x.abs().max(1.0) * ERROR;
        match self.fault {
            Fault::MassMatrix => out.mass_matrix[(4, 5)] += scale(out.mass_matrix.abs().max()),
            Fault::Gyroscopic => out.gyroscopic[3] += scale(out.gyroscopic.abs().max()),
            Fault::GeneralizedForces => {
                out.generalized_forces[5] += scale(out.generalized_forces.abs().max())
            }
            Fault::Position | Fault::Velocity => {}
        }
    }

    fn point_kinematics(&self, state: &State, out: &mut [PointKinematics]) {
        self.inner.point_kinematics(state, out);
        let last = out.len() - 1;
        match self.fault {
            Fault::Position => {
                out[last].position[1] += ERROR * out[last].position.abs().max().max(1.0)
            }
            Fault::Velocity => {
                out[last].velocity[2] += ERROR * out[last].velocity.abs().max().max(1.0)
            }
            _ => {}
        }
    }
}

#[test]
fn comparison_reports_every_kind_of_output_error() {
    let cases = common::reference_cases(&common::reference_geometry()).len();
    for (fault, label) in [
        (Fault::MassMatrix, "mass_matrix[29]"),
        (Fault::Gyroscopic, "gyroscopic[3]"),
        (Fault::GeneralizedForces, "generalized_forces[5]"),
        (Fault::Position, "motor_rear_right.position[1]"),
        (Fault::Velocity, "motor_rear_right.velocity[2]"),
    ] {
        let mismatches = common::reference_mismatches(&Perturbed { inner: engine(), fault });
        assert_eq!(mismatches.len(), cases, "{fault:?}: {mismatches:#?}");
        assert!(mismatches.iter().all(|m| m.contains(label)), "{fault:?}: {mismatches:#?}");
    }
}
