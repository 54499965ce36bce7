//! Hand-written Newton-Euler dynamics with nalgebra: the engine the generated and tape engines
//! are checked against, and the baseline of the benchmarks.
//!
//! Newton-Euler about the body reference point O (the unloaded vehicle's mass centre, which is
//! not the mass centre c = h / m once a load is on), with v the inertial velocity of O and
//! omega_B = H(alpha, beta) (alphad, betad, gammad) the body angular velocity:
//!
//! ```text
//! m a + R (omegad_B x h) + R (omega_B x (omega_B x h))   = F_I        (inertial frame)
//! I_O omegad_B + omega_B x (I_O omega_B) + h x (R^T a)   = M_O,B      (body frame, about O)
//! ```
//!
//! Substituting a = (xdd, ydd, zdd) and omegad_B = H qdd_rot + Hd qd_rot and projecting the
//! rotational equation with H^T (the Jacobian of omega_B with respect to the angle rates) gives
//! the generalised form of paper eq. 2, M(Y) Ydd + k(Y, Yd) = g(Y, Yd). The projection is
//! Kane's method with partial velocities \[E, 0\] for O and \[0, H\] for omega_B, so the result is
//! identical to Lagrange's equations in Y.
//!
//! The exact trigonometric functions are always used: the geometry option `small_angle`
//! (paper III.A) is a simplification of the generator and does not apply here.

use nalgebra::{Matrix3, RowVector3, Vector3};

use crate::{
    Equations, Geometry, InertialParameters, Point, PointKinematics, State, VehicleDynamics,
};

/// The equations of motion of one geometry, evaluated directly from rotation matrices, cross
/// products and the angular-velocity Jacobian H. Works for any geometry file; clear rather than
/// fast. No heap allocation per call.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceDynamics {
    name: String,
    points: Vec<Point>,
    /// Body-frame positions p_i of the points relative to O \[m\], in point order.
    positions: Vec<Vector3<f64>>,
}

impl ReferenceDynamics {
    /// The dynamics of `geometry`: keeps its name, its points and their body-frame positions.
    /// The vehicle's inertia is not stored; it arrives with every call as
    /// [`InertialParameters`], so loads can change freely.
    pub fn new(geometry: &Geometry) -> Self {
        ReferenceDynamics {
            name: geometry.name().to_string(),
            points: geometry.points().to_vec(),
            positions: geometry.points().iter().map(|p| Vector3::from(p.position)).collect(),
        }
    }
}

/// Rotation trigonometry of one state: R and H (and Hd, given rates) share the sines and
/// cosines of the three angles.
pub(crate) struct Attitude {
    /// R = Rz(gamma) Ry(beta) Rx(alpha), maps body to inertial components.
    pub(crate) rotation: Matrix3<f64>,
    /// omega_B = H (alphad, betad, gammad) (docs/formats.md).
    pub(crate) h_matrix: Matrix3<f64>,
    /// dH/dt along the rates.
    pub(crate) h_dot: Matrix3<f64>,
}

impl Attitude {
    pub(crate) fn new(state: &State) -> Self {
        let y = &state.coordinates;
        let yd = &state.rates;
        let (sa, ca) = y[3].sin_cos();
        let (sb, cb) = y[4].sin_cos();
        let (sg, cg) = y[5].sin_cos();
        let (ad, bd) = (yd[3], yd[4]);

        let rx = Matrix3::from_rows(&[
            RowVector3::new(1.0, 0.0, 0.0),
            RowVector3::new(0.0, ca, -sa),
            RowVector3::new(0.0, sa, ca),
        ]);
        let ry = Matrix3::from_rows(&[
            RowVector3::new(cb, 0.0, sb),
            RowVector3::new(0.0, 1.0, 0.0),
            RowVector3::new(-sb, 0.0, cb),
        ]);
        let rz = Matrix3::from_rows(&[
            RowVector3::new(cg, -sg, 0.0),
            RowVector3::new(sg, cg, 0.0),
            RowVector3::new(0.0, 0.0, 1.0),
        ]);

        // Columns of H are the rotation axes of the three angles seen in the body frame:
        // e1, then Rx^T e2, then (Ry Rx)^T e3.
        let h_matrix = Matrix3::from_rows(&[
            RowVector3::new(1.0, 0.0, -sb),
            RowVector3::new(0.0, ca, sa * cb),
            RowVector3::new(0.0, -sa, ca * cb),
        ]);
        // H depends on alpha and beta only, so Hd = dH/dalpha alphad + dH/dbeta betad.
        let h_dot = Matrix3::from_rows(&[
            RowVector3::new(0.0, 0.0, -cb * bd),
            RowVector3::new(0.0, -sa * ad, ca * cb * ad - sa * sb * bd),
            RowVector3::new(0.0, -ca * ad, -sa * cb * ad - ca * sb * bd),
        ]);
        Attitude { rotation: rz * ry * rx, h_matrix, h_dot }
    }
}

/// The angle rates (alphad, betad, gammad): the rotational half of Yd.
fn angle_rates(state: &State) -> Vector3<f64> {
    state.rates.fixed_rows::<3>(3).into_owned()
}

impl VehicleDynamics for ReferenceDynamics {
    fn name(&self) -> &str {
        &self.name
    }

    fn points(&self) -> &[Point] {
        &self.points
    }

    /// M, k and g of paper eq. 2 from the Newton-Euler equations about O (module docs):
    ///
    /// ```text
    /// M = [[ m E,            -R [h]x H ],
    ///      [ H^T [h]x R^T,   H^T I_O H ]]
    /// k = [ R (Hd qd_rot x h) + R (omega x (omega x h));
    ///       H^T (I_O Hd qd_rot + omega x (I_O omega)) ]
    /// g = [ R sum_i F_i + m (0, 0, -g0);
    ///       H^T (sum_i p_i x F_i + h x R^T (0, 0, -g0)) ]
    /// ```
    fn equations(
        &self,
        parameters: &InertialParameters,
        state: &State,
        forces: &[Vector3<f64>],
        g0: f64,
        out: &mut Equations,
    ) {
        assert_eq!(
            forces.len(),
            self.positions.len(),
            "one force per point of geometry `{}`",
            self.name
        );
        let m = parameters.mass;
        let h = parameters.first_moment;
        let inertia = parameters.inertia;
        let Attitude { rotation: r, h_matrix: hm, h_dot } = Attitude::new(state);
        let qd_rot = angle_rates(state);
        let omega = hm * qd_rot;
        // The part of omegad_B that does not depend on the angle accelerations.
        let omega_dot_rates = h_dot * qd_rot;

        // R (omegad x h) = -R [h]x omegad, and omegad = H qdd_rot + ...: the coupling block.
        let h_cross = h.cross_matrix();
        let coupling = -(r * h_cross * hm);
        let mm = &mut out.mass_matrix;
        mm.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m));
        mm.fixed_view_mut::<3, 3>(0, 3).copy_from(&coupling);
        // The lower-left block is H^T [h]x R^T, the transpose of the upper-right one, because
        // both come from the one kinetic-energy term v . R (omega x h).
        mm.fixed_view_mut::<3, 3>(3, 0).copy_from(&coupling.transpose());
        mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&(hm.transpose() * inertia * hm));

        let k_translation = r * (omega_dot_rates.cross(&h) + omega.cross(&omega.cross(&h)));
        let k_rotation =
            hm.transpose() * (inertia * omega_dot_rates + omega.cross(&(inertia * omega)));
        out.gyroscopic.fixed_rows_mut::<3>(0).copy_from(&k_translation);
        out.gyroscopic.fixed_rows_mut::<3>(3).copy_from(&k_rotation);

        // Gravity acts at c = h / m, so about O its moment is c x (m g_B) = h x g_B.
        let gravity_inertial = Vector3::new(0.0, 0.0, -g0);
        let gravity_body = r.transpose() * gravity_inertial;
        let mut force_body = Vector3::zeros();
        let mut moment_body = h.cross(&gravity_body);
        for (p, f) in self.positions.iter().zip(forces) {
            force_body += f;
            moment_body += p.cross(f);
        }
        let g_translation = r * force_body + gravity_inertial * m;
        let g_rotation = hm.transpose() * moment_body;
        out.generalized_forces.fixed_rows_mut::<3>(0).copy_from(&g_translation);
        out.generalized_forces.fixed_rows_mut::<3>(3).copy_from(&g_rotation);
    }

    /// Position r + R p and velocity v + R (omega_B x p) of every point (paper III.E).
    fn point_kinematics(&self, state: &State, out: &mut [PointKinematics]) {
        assert_eq!(
            out.len(),
            self.positions.len(),
            "one output per point of geometry `{}`",
            self.name
        );
        let attitude = Attitude::new(state);
        let r = attitude.rotation;
        let omega = attitude.h_matrix * angle_rates(state);
        let origin = state.coordinates.fixed_rows::<3>(0).into_owned();
        let velocity = state.rates.fixed_rows::<3>(0).into_owned();
        for (p, k) in self.positions.iter().zip(out.iter_mut()) {
            k.position = origin + r * p;
            k.velocity = velocity + r * omega.cross(p);
        }
    }

    /// As [`point_kinematics`](Self::point_kinematics) for the chosen points only (the same
    /// operations per point, so the same bits).
    fn selected_point_kinematics(
        &self,
        state: &State,
        points: &[usize],
        out: &mut [PointKinematics],
    ) {
        assert_eq!(points.len(), out.len(), "one output per selected point");
        let n = self.positions.len();
        let attitude = Attitude::new(state);
        let r = attitude.rotation;
        let omega = attitude.h_matrix * angle_rates(state);
        let origin = state.coordinates.fixed_rows::<3>(0).into_owned();
        let velocity = state.rates.fixed_rows::<3>(0).into_owned();
        for (&i, k) in points.iter().zip(out.iter_mut()) {
            let p = self.positions.get(i).unwrap_or_else(|| {
                panic!("point index {i} out of range: the geometry has {n} points")
            });
            k.position = origin + r * p;
            k.velocity = velocity + r * omega.cross(p);
        }
    }
}
