//! Equations of motion of a rigid maglev vehicle (paper eq. 2):
//!
//! ```text
//! M(Y) Ydd + k(Y, Yd) = g(Y, Yd)
//! ```
//!
//! with Y = [x, y, z, alpha, beta, gamma] (paper eq. 1; conventions.md). Three engines implement
//! the one interface [`VehicleDynamics`]:
//!
//! - [`Conveyor`]: straight-line Rust generated at build time by `codegen` from
//!   `geometry/conveyor.json` (the fast one);
//! - [`tape::TapeDynamics`]: the same derivation, evaluated at run time for any geometry file;
//! - [`reference::ReferenceDynamics`]: a hand-written nalgebra implementation, for tests and
//!   benchmarks.
//!
//! The ten inertial parameters ([`InertialParameters`]: m, h, I_O) are run-time inputs, so a
//! load change needs no regeneration; the geometry (point positions) is folded in as constants.

#![warn(missing_docs)]

pub use codegen::geometry::{Geometry, Point, PointKind};
pub use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

mod body;
pub mod reference;
pub mod state;
pub mod tape;
pub mod trig;

pub use body::{InertialParameters, Load};

pub mod generated;
pub use generated::Conveyor;

/// Position and rates of the vehicle: Y (paper eq. 1) and Yd.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Y = [x, y, z, alpha, beta, gamma]: position of O in the inertial frame [m] and the
    /// Cardan angles [rad] of R = Rz(gamma) Ry(beta) Rx(alpha).
    pub coordinates: Vector6<f64>,
    /// Yd, the time derivative of Y [m/s, rad/s].
    pub rates: Vector6<f64>,
}

/// The three terms of eq. 2 at one state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Equations {
    /// M(Y), symmetric positive definite [kg, kg m, kg m^2].
    pub mass_matrix: Matrix6<f64>,
    /// k(Y, Yd), generalised gyroscopic forces [N, N m].
    pub gyroscopic: Vector6<f64>,
    /// g(Y, Yd), generalised applied forces: gravity at the mass centre plus
    /// J_p^T (R F_B) for every point force [N, N m].
    pub generalized_forces: Vector6<f64>,
}

/// Inertial position and velocity of one body point, p_I = r + R p (paper III.E, Fig. 8).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointKinematics {
    /// Inertial position [m].
    pub position: Vector3<f64>,
    /// Inertial velocity [m/s].
    pub velocity: Vector3<f64>,
}

/// Why accelerations could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum DynamicsError {
    /// M(Y) is not positive definite (impossible inertial parameters).
    SingularMassMatrix,
    /// An input or result is NaN or infinite.
    NonFinite(&'static str),
}

impl std::fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DynamicsError::SingularMassMatrix => {
                write!(f, "mass matrix is not positive definite (check mass and inertia)")
            }
            DynamicsError::NonFinite(what) => write!(f, "{what} is not finite"),
        }
    }
}

impl std::error::Error for DynamicsError {}

/// The dynamics of one vehicle geometry: what every engine (generated, tape, hand-written)
/// provides. The simulation runs on any implementation.
pub trait VehicleDynamics {
    /// Name of the geometry the engine was built for (`name` in the geometry file).
    fn name(&self) -> &str;

    /// The vehicle's points; `forces` arguments are indexed in this order.
    fn points(&self) -> &[Point];

    /// Evaluates M, k and g of eq. 2.
    ///
    /// `forces[i]` is the body-frame force on point `i` [N]; gravity `(0, 0, -g0)` acts at
    /// the mass centre c = h / m. Panics if `forces.len() != self.points().len()`.
    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut Equations,
    );

    /// Inertial position and velocity of every point (`out[i]` for point `i`).
    /// Panics if `out.len() != self.points().len()`.
    fn point_kinematics(&self, state: &State, out: &mut [PointKinematics]);

    /// Ydd from eq. 2, M Ydd = g - k, by a Cholesky solve [m/s^2, rad/s^2].
    fn accelerations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
    ) -> Result<Vector6<f64>, DynamicsError> {
        let mut eq = Equations::default();
        self.equations(parameters, state, forces, g0, &mut eq);
        eq.accelerations()
    }
}

impl Equations {
    /// Solves M Ydd = g - k for Ydd (Cholesky factorisation of the symmetric M).
    pub fn accelerations(&self) -> Result<Vector6<f64>, DynamicsError> {
        if !self.mass_matrix.iter().all(|x| x.is_finite()) {
            return Err(DynamicsError::NonFinite("mass matrix"));
        }
        let rhs = self.generalized_forces - self.gyroscopic;
        if !rhs.iter().all(|x| x.is_finite()) {
            return Err(DynamicsError::NonFinite("generalised force"));
        }
        cholesky_solve(&self.mass_matrix, &rhs).ok_or(DynamicsError::SingularMassMatrix)
    }
}

/// Solves M x = b for symmetric positive-definite 6x6 M by Cholesky factorisation
/// M = L L^T; `None` if M is not positive definite. Written out for the fixed size because
/// the simulation solves eq. 2 at every integration stage and nalgebra's general
/// factorisation cost more than the generated dynamics themselves.
fn cholesky_solve(m: &Matrix6<f64>, b: &Vector6<f64>) -> Option<Vector6<f64>> {
    let mut l = [[0.0f64; 6]; 6];
    let mut inv_diag = [0.0f64; 6];
    for j in 0..6 {
        let mut d = m[(j, j)];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0) {
            return None;
        }
        let inv = 1.0 / d.sqrt();
        inv_diag[j] = inv;
        for i in j + 1..6 {
            let mut s = m[(i, j)];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s * inv;
        }
    }
    let mut y = [0.0f64; 6];
    for i in 0..6 {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s * inv_diag[i];
    }
    let mut x = Vector6::zeros();
    for i in (0..6).rev() {
        let mut s = y[i];
        for k in i + 1..6 {
            s -= l[k][i] * x[k];
        }
        x[i] = s * inv_diag[i];
    }
    Some(x)
}
