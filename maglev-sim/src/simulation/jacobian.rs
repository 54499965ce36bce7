//! The plant's exact Jacobian: x' = f(x, u) of Fig. 9 differentiated by the chain rule through
//! every block, with no step size.
//!
//! x = \[Y, Yd, theta\] (the speed controller's integral left out, as in the linearisation),
//! u the coil voltages, y the heads' air gaps. The blocks and where their derivatives come
//! from:
//!
//! - the points' positions p(Y) and velocities v(Y, Yd): the engine's `point_jacobians` (the
//!   CAS's kinematics differentiated, for generated and tape engines);
//! - each head's air gap delta = z_rail - p_z, gap rate -v_z, lateral offset eps (gradient:
//!   the rail's horizontal normal n at the foot) and its rate n . v (with dn/dp in the bend,
//!   `LineLocation::normal_derivative`);
//! - the magnet's lift and guidance forces: their first derivatives by theta, delta, eps (every
//!   `MagnetModel` gives them); the voltage equation (eq. 3) solved for theta',
//!   theta' = (u - R theta / N - psi_delta delta' - psi_eps eps') / psi_theta, needs the second
//!   derivatives of psi (`MagnetModel::flux_second_derivatives`);
//! - the stops in their contact state (stiffness and damping), the motors' normal force
//!   (`NormalForce::dforce_dair_gap`), the speed controller's force by the speed
//!   (`Propulsion::dforce_dspeed`), the speed by the attitude and the rates;
//! - the accelerations Ydd(Y, Yd, F): the engine's `equation_partials` and
//!   `forward_dynamics_derivatives`, dYdd/dx = [dYdd/dY dYdd/dYd 0] + dYdd/dF dF/dx.
//!
//! A clamped magnet input (outside its table) keeps the model's derivatives at the clamped
//! point, and a change of stop contact or of drive phase is an event, not part of the
//! derivative: the Jacobian is that of the smooth piece the state is on.

use maglev_dynamics::{
    forward_dynamics_derivatives, DMatrix, EquationPartials, PointJacobian, PointKinematics,
    Vector3,
};
use maglev_plant::magnet::MagnetInput;

use super::error::SimError;
use super::plant::{load_tree_state, state_of, Dynamics, Plant};

/// A, B and C of the plant at one state ([`Plant::jacobian`]): x' ≈ f + A dx + B du,
/// y ≈ y0 + C dx, for x = \[Y, Yd, theta\] (n = 2 (6 + joints) + heads), u the coil voltages,
/// y the heads' air gaps.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantJacobian {
    /// ∂x'/∂x, n x n.
    pub a: DMatrix<f64>,
    /// ∂x'/∂u, n x heads \[per V\].
    pub b: DMatrix<f64>,
    /// ∂(air gaps)/∂x, heads x n.
    pub c: DMatrix<f64>,
}

/// A row vector over x.
type Row = nalgebra::RowDVector<f64>;

impl Plant {
    /// The exact Jacobian of x' = f(t, x) with the voltages, contacts and propulsion held now
    /// (module documentation). `x` is the whole state (with the speed controller's integral,
    /// which the Jacobian leaves out). Fails where an evaluation of the plant would.
    pub(crate) fn jacobian(&mut self, t: f64, x: &[f64]) -> Result<PlantJacobian, SimError> {
        let nc = self.model.coordinates;
        let heads = self.model.heads.len();
        let n = 2 * nc + heads;
        let theta = 2 * nc;
        // x' and the point forces at x (and every check of an evaluation).
        let mut dx = vec![0.0; x.len()];
        self.forget_sampled_state();
        self.evaluate(t, x, &mut dx, None)?;
        let forces = self.work.forces.clone();
        let points = forces.len();
        // Every point's kinematics and Jacobians.
        let mut kinematics = vec![PointKinematics::default(); points];
        let mut jacobians = vec![PointJacobian::zeros(nc); points];
        let mut partials = EquationPartials::zeros(nc, points);
        let parameters = self.held.parameters;
        let gravity = self.model.gravity;
        match &self.model.dynamics {
            Dynamics::Rigid { engine, .. } => {
                let state = state_of(x);
                engine.point_kinematics(&state, &mut kinematics);
                engine.point_jacobians(&state, &mut jacobians);
                engine.equation_partials(&parameters, &state, &forces, gravity, &mut partials);
            }
            Dynamics::Tree { engine } => {
                let state = &mut self.work.tree.state;
                load_tree_state(state, x);
                engine.point_kinematics(state, &mut kinematics);
                engine.point_jacobians(state, &mut jacobians);
                engine.equation_partials(&parameters, state, &forces, gravity, &mut partials);
            }
        }
        let dynamics = forward_dynamics_derivatives(&partials)
            .map_err(|e| SimError::new(t, format!("the vehicle's dynamics: {e}")))?;
        // d position / dx and d velocity / dx of a point: 3 x n.
        let position_by_state = |j: &PointJacobian| {
            let mut m = DMatrix::zeros(3, n);
            m.columns_mut(0, nc).copy_from(&j.position_by_coordinates);
            m
        };
        let velocity_by_state = |j: &PointJacobian| {
            let mut m = DMatrix::zeros(3, n);
            m.columns_mut(0, nc).copy_from(&j.velocity_by_coordinates);
            m.columns_mut(nc, nc).copy_from(&j.velocity_by_rates);
            m
        };
        let unit = |i: usize| {
            let mut r = Row::zeros(n);
            r[i] = 1.0;
            r
        };
        // d(point forces)/dx, 3P x n, and the rows of theta' and of C.
        let mut forces_by_state = DMatrix::zeros(3 * points, n);
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, heads);
        let mut c = DMatrix::zeros(heads, n);
        let model = &self.model;
        let (turns, resistance) = (model.magnet.turns(), model.magnet.resistance());
        for (i, head) in model.heads.iter().enumerate() {
            let k = &kinematics[head.point];
            let (dp, dv) = (
                position_by_state(&jacobians[head.point]),
                velocity_by_state(&jacobians[head.point]),
            );
            let location = model.guideway.locate(head.rail, &k.position);
            let normal = location.location.foot.normal;
            let gap = location.air_gap;
            let d_gap: Row = -dp.row(2);
            let d_gap_rate: Row = -dv.row(2);
            let d_offset: Row = normal.transpose() * &dp;
            let normal_turn = location.location.normal_derivative(&k.position);
            let d_offset_rate: Row =
                normal.transpose() * &dv + (k.velocity.transpose() * normal_turn) * &dp;
            let d_theta = unit(theta + i);
            let input = MagnetInput {
                current_linkage: x[theta + i],
                air_gap: gap,
                lateral_offset: location.lateral_offset(),
            };
            let magnet_error = |e: maglev_plant::magnet::OutOfRange| {
                SimError::new(
                    t,
                    format!("support magnet `{}` left its model's range: {e}", head.name),
                )
            };
            let m = model.magnet.evaluate(input).map_err(magnet_error)?;
            let h = model.magnet.flux_second_derivatives(input).map_err(magnet_error)?;
            // Lift (with the stops) and guidance on the head's point, body axes 3 and 2.
            let (stiffness, damping) = model.stops.force_derivatives(self.held.contacts[i]);
            let d_lift = &d_theta * m.dforce_dcurrent_linkage
                + &d_gap * (m.dforce_dair_gap + stiffness)
                + &d_offset * m.dforce_dlateral_offset
                + &d_gap_rate * damping;
            let d_guidance = &d_theta * m.dguidance_dcurrent_linkage
                + &d_gap * m.dguidance_dair_gap
                + &d_offset * m.dguidance_dlateral_offset;
            forces_by_state.row_mut(3 * head.point + 1).copy_from(&d_guidance);
            forces_by_state.row_mut(3 * head.point + 2).copy_from(&d_lift);
            // theta' of eq. 3 and its derivative.
            let (gap_rate, offset_rate) = (-k.velocity.z, k.velocity.dot(&normal));
            let theta_rate = dx[theta + i];
            let d_psi_theta =
                &d_theta * h.theta_theta + &d_gap * h.theta_gap + &d_offset * h.theta_offset;
            let d_psi_gap = &d_theta * h.theta_gap + &d_gap * h.gap_gap + &d_offset * h.gap_offset;
            let d_psi_offset =
                &d_theta * h.theta_offset + &d_gap * h.gap_offset + &d_offset * h.offset_offset;
            let d_numerator = -&d_theta * (resistance / turns)
                - (d_psi_gap * gap_rate + &d_gap_rate * m.dflux_dair_gap)
                - (d_psi_offset * offset_rate + &d_offset_rate * m.dflux_dlateral_offset);
            let d_theta_rate = (d_numerator - d_psi_theta * theta_rate) / m.dflux_dcurrent_linkage;
            a.row_mut(theta + i).copy_from(&d_theta_rate);
            b[(theta + i, i)] = 1.0 / m.dflux_dcurrent_linkage;
            c.row_mut(i).copy_from(&d_gap);
        }
        if !model.motors.is_empty() {
            // The propulsion force, shared by the motors, by the speed along the forward axis.
            let angles = maglev_dynamics::Vector6::from_column_slice(&x[..6]);
            let forward = maglev_dynamics::forward_axis(&angles);
            let velocity = Vector3::new(x[nc], x[nc + 1], x[nc + 2]);
            let speed = forward.dot(&velocity);
            let slope = self.held.propulsion.dforce_dspeed(speed, x[theta + heads])
                / model.motors.len() as f64;
            let mut d_share = Row::zeros(n);
            if slope != 0.0 {
                // forward = R e1 = (cos b cos g, cos b sin g, -sin b).
                let (sb, cb) = x[4].sin_cos();
                let (sg, cg) = x[5].sin_cos();
                let by_beta = Vector3::new(-sb * cg, -sb * sg, -cb);
                let by_gamma = Vector3::new(-cb * sg, cb * cg, 0.0);
                d_share[4] = slope * by_beta.dot(&velocity);
                d_share[5] = slope * by_gamma.dot(&velocity);
                for axis in 0..3 {
                    d_share[nc + axis] = slope * forward[axis];
                }
            }
            for motor in &model.motors {
                let dp = position_by_state(&jacobians[motor.point]);
                let gap = model.guideway.air_gap(&kinematics[motor.point].position);
                let d_normal: Row = -dp.row(2) * model.normal_force.dforce_dair_gap(gap);
                forces_by_state.row_mut(3 * motor.point).copy_from(&d_share);
                forces_by_state.row_mut(3 * motor.point + 2).copy_from(&d_normal);
            }
        }
        // Y' = Yd; Yd' = Ydd by the chain rule through the point forces.
        a.view_mut((0, nc), (nc, nc)).fill_with_identity();
        let mut accelerations = dynamics.by_forces(&partials) * forces_by_state;
        let mut by_coordinates = accelerations.columns_mut(0, nc);
        by_coordinates += &dynamics.by_coordinates;
        let mut by_rates = accelerations.columns_mut(nc, nc);
        by_rates += &dynamics.by_rates;
        a.rows_mut(nc, nc).copy_from(&accelerations);
        self.forget_sampled_state();
        Ok(PlantJacobian { a, b, c })
    }
}
