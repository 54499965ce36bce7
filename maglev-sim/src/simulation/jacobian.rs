//! The plant's exact Jacobian: x' = f(x, u) of Fig. 9 differentiated by the chain rule through
//! every block, with no step size.
//!
//! x = \[Y, Yd, theta\] (the speed controller's integral left out, as in the linearisation;
//! on flexible spans then the modal coordinates q and their rates qd), u the coil voltages,
//! y the heads' air gaps. The blocks and where their derivatives come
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
//! - on flexible spans, each gap and lateral offset less the rail's deflection
//!   d = sum_j q_j phi_j(s) at the arc length s(p) of the point's foot, and each rate less
//!   d' = sum_j (qd_j phi_j + q_j phi_j'(s) s'), s' = (ds/dp) . v: their rows by q, qd and,
//!   through s and s', by Y and Yd (`SpanLoad::subtract`); the spans' rows
//!   qd' = -2 zeta omega qd - omega^2 q + Q / M with the modal forces Q_j = sum F phi_j(s) of
//!   the heads' pull (lift, stops, a motor at the head; guidance sideways) and of a motor away
//!   from the heads, whose rows are phi_j dF/dx + F phi_j' ds/dx;
//! - on an irregular profile, each gap plus the rail's height z(s) and each lateral offset less
//!   its shift y(s), their rates plus z'(s) s' and less y'(s) s': their rows through s and s'
//!   with the profile's slope and curvature (rails with joints are refused: their steps and
//!   gaps in the iron are not differentiated);
//! - the accelerations Ydd(Y, Yd, F): the engine's `equation_partials` and
//!   `forward_dynamics_derivatives`, dYdd/dx = [dYdd/dY dYdd/dYd 0] + dYdd/dF dF/dx.
//!
//! A clamped magnet input (outside its table) keeps the model's derivatives at the clamped
//! point, and a change of stop contact or of drive phase is an event, not part of the
//! derivative: the Jacobian is that of the smooth piece the state is on.

use maglev_dynamics::{
    DMatrix, DynamicsEngine, EquationPartials, ForwardDynamicsDerivatives, PointJacobian,
    PointKinematics, Vector3,
};
use maglev_plant::magnet::MagnetInput;
use maglev_plant::track::{FlexibleRails, Guideway, RailLocation, Segment, SpanPoint};

use super::error::SimError;
use super::plant::{load_tree_state, state_of, Dynamics, Plant};

/// A, B and C of the plant at one state
/// ([`Simulation::plant_jacobian`](crate::Simulation::plant_jacobian)): x' ≈ f + A dx + B du,
/// y ≈ y0 + C dx, for x = \[Y, Yd, theta\] (n = 2 (6 + joints) + heads; the speed
/// controller's integral held) and on flexible spans their m modal coordinates and rates after
/// them (n + 2 m), u the coil voltages, y the heads' air gaps; beside them the
/// derivatives by the drive's total force and of the other signals the heads and the drive see.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantJacobian {
    /// ∂x'/∂x, n x n.
    pub a: DMatrix<f64>,
    /// ∂x'/∂u, n x heads \[per V\].
    pub b: DMatrix<f64>,
    /// ∂(air gaps)/∂x, heads x n.
    pub c: DMatrix<f64>,
    /// ∂x'/∂F_p, n x 1: x' by the drive's total force along body axis 1, shared equally by
    /// the motors \[per N\] (zero without motors). The propulsion law's own dependence on the
    /// state (a speed controller) is in `a`.
    pub thrust: DMatrix<f64>,
    /// ∂(lateral offsets)/∂x, heads x n: each head's offset from its rail's centre along the
    /// rail's horizontal normal.
    pub lateral_offsets: DMatrix<f64>,
    /// ∂(air gaps' rates)/∂x, heads x n: the rate of each gap as its sensor sees it, which a
    /// moving head's rate changes with its place too (the turning normal, the spans' and the
    /// profile's slopes under it), so that it is not C A away from rest.
    pub gap_rates: DMatrix<f64>,
    /// ∂(forward speed)/∂x, 1 x n: the speed of O along body axis 1.
    pub speed: DMatrix<f64>,
    /// ∂Ydd/∂F, (6 + joints) x 3 points: the accelerations by a force on each point, in its
    /// body's axes, column 3 i + axis \[per N\] (what a force from outside moves).
    pub accelerations_by_point_forces: DMatrix<f64>,
}

/// What [`Plant::jacobian`] computes into, kept by the plant between calls so that a caller
/// in a loop (the FMU's directional derivatives, a Python batch) does not allocate it each time.
pub(crate) struct JacobianWorkspace {
    dx: Vec<f64>,
    kinematics: Vec<PointKinematics>,
    jacobians: Vec<PointJacobian>,
    partials: EquationPartials,
    dynamics: ForwardDynamicsDerivatives,
}

impl JacobianWorkspace {
    fn new(coordinates: usize, points: usize, state: usize) -> JacobianWorkspace {
        JacobianWorkspace {
            dx: vec![0.0; state],
            kinematics: vec![PointKinematics::default(); points],
            jacobians: vec![PointJacobian::zeros(coordinates); points],
            partials: EquationPartials::zeros(coordinates, points),
            dynamics: ForwardDynamicsDerivatives::zeros(coordinates),
        }
    }

    fn fits(&self, coordinates: usize, points: usize, state: usize) -> bool {
        self.dx.len() == state
            && self.jacobians.len() == points
            && self.partials.coordinate_count() == coordinates
    }
}

/// A row vector over x.
type Row = nalgebra::RowDVector<f64>;

/// out += scale x, entry by entry (`out` a row of a matrix or a [`Row`]).
fn add_scaled<'a>(out: impl Iterator<Item = &'a mut f64>, scale: f64, x: &Row) {
    for (o, v) in out.zip(x.iter()) {
        *o += scale * v;
    }
}

/// Where a point is along its rail as x moves it: its arc length s's row over x, its rate
/// s''s row, and s' \[m/s\] ([`arc_gradients`] through the point's Jacobian).
#[derive(Clone)]
struct ArcRows {
    d_s: Row,
    d_s_rate: Row,
    s_rate: f64,
}

/// A load on the flexible spans (a head's pull, or a motor's away from any head): where it
/// acts, the rows over x of its arc length s and arc rate s', and the forces it puts on the
/// rail with their rows.
struct SpanLoad {
    at: SpanPoint,
    /// The head whose pull it is, if one.
    head: Option<usize>,
    arc: ArcRows,
    /// The force down on the rail \[N\] and its row.
    down: f64,
    d_down: Row,
    /// The force on the rail toward the vehicle's left \[N\] and its row.
    side: f64,
    d_side: Row,
}

impl SpanLoad {
    /// The load at a point at `location` moving along its rail as `arc` says, if the point is
    /// over the spans; its forces zero.
    fn at(rails: &FlexibleRails, location: &RailLocation, arc: &ArcRows) -> Option<SpanLoad> {
        let at = rails.locate(location.rail, location.location.foot.arc_length)?;
        let n = arc.d_s.len();
        Some(SpanLoad {
            at,
            head: None,
            arc: arc.clone(),
            down: 0.0,
            d_down: Row::zeros(n),
            side: 0.0,
            d_side: Row::zeros(n),
        })
    }

    /// The rail's deflection d = sum_j q_j phi_j(s) here (down, or with `sideways` toward
    /// the vehicle's left) and its rate d' = sum_j (qd_j phi_j + q_j phi_j'(s) s'), for the
    /// spans' states `states` (q then qd) whose columns in x begin at `column`: subtracts the
    /// rows of d from `value_row` and of d' from `rate_row`, and returns (d, d', d's row).
    /// d's row is phi_j at q_j and d/ds (d) ds/dx; d''s is phi_j at qd_j, phi_j' s' at q_j,
    /// and (sum_j qd_j phi_j' + sum_j q_j phi_j'' s') ds/dx + (d/ds (d)) ds'/dx.
    fn subtract(
        &self,
        rails: &FlexibleRails,
        states: &[f64],
        column: usize,
        sideways: bool,
        value_row: &mut Row,
        rate_row: &mut Row,
    ) -> (f64, f64, Row) {
        let modal = states.len() / 2;
        let (q, qd) = states.split_at(modal);
        let s_rate = self.arc.s_rate;
        let (mut d, mut d_rate) = (0.0, 0.0);
        // d/ds (d), d2/ds2 (d) and d/ds of the rates' part.
        let (mut slope, mut curvature, mut rate_slope) = (0.0, 0.0, 0.0);
        let mut d_row = Row::zeros(value_row.len());
        rails.for_each_shape_derivative(&self.at, sideways, |j, phi, phi_slope, phi_curvature| {
            d += q[j] * phi;
            d_rate += qd[j] * phi + q[j] * phi_slope * s_rate;
            slope += q[j] * phi_slope;
            curvature += q[j] * phi_curvature;
            rate_slope += qd[j] * phi_slope;
            d_row[column + j] += phi;
            rate_row[column + j] -= phi_slope * s_rate;
            rate_row[column + modal + j] -= phi;
        });
        add_scaled(d_row.iter_mut(), slope, &self.arc.d_s);
        add_scaled(rate_row.iter_mut(), -(rate_slope + curvature * s_rate), &self.arc.d_s);
        add_scaled(rate_row.iter_mut(), -slope, &self.arc.d_s_rate);
        *value_row -= &d_row;
        (d, d_rate, d_row)
    }
}

/// The gradients of the arc length s of a point p's foot on its rail at `location`, and of
/// its rate s' = (ds/dp) . v by p, for a point moving at v: ds/dp = (R / rho) t in the bend (R
/// the rail's radius, rho the point's horizontal distance from the bend's centre, t the
/// tangent), t on the straights; d(s')/dp = vᵀ d(ds/dp)/dp = -(R / rho²) ((v . t) r +
/// (v . r) t) in the bend (r the horizontal unit vector from the centre to p, so that
/// dt/dp = -r tᵀ / rho and d(1 / rho)/dp = -rᵀ / rho²), zero on the straights.
fn arc_gradients(
    guideway: &Guideway,
    location: &RailLocation,
    p: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let foot = &location.location.foot;
    let t = foot.tangent;
    if foot.segment != Segment::Bend {
        return (t, Vector3::zeros());
    }
    let rho = p.xy().norm();
    let r = Vector3::new(p.x / rho, p.y / rho, 0.0);
    let radius = guideway.rail_radius(location.rail);
    (t * (radius / rho), (r * v.dot(&t) + t * v.dot(&r)) * (-radius / (rho * rho)))
}

impl Plant {
    /// The exact Jacobian of x' = f(t, x) with the voltages, contacts and propulsion held now
    /// (module documentation). `x` is the whole state (with the speed controller's integral,
    /// which the Jacobian leaves out). Fails where an evaluation of the plant would.
    ///
    /// `mechanics`, if given, supplies the partials and point Jacobians instead of the plant's
    /// own engine (an engine of the same geometry with exact ones, where the run's has none).
    pub(crate) fn jacobian(
        &mut self,
        t: f64,
        x: &[f64],
        mechanics: Option<&DynamicsEngine>,
    ) -> Result<PlantJacobian, SimError> {
        if self.model.irregularity.as_ref().is_some_and(|r| r.joints().is_some()) {
            // Its A would leave out the joints' steps (a ramp of a few centimetres) and their
            // gaps in the iron, which change the voltage equation.
            return Err(SimError::new(
                t,
                "the exact Jacobian does not take rail joints (`guideway.irregularity.joints`) \
                 yet; linearise by central differences \
                 (`Simulation::linearisation_by_differences`)"
                    .to_string(),
            ));
        }
        let (nc, points) = (self.model.coordinates, self.work.forces.len());
        let mut work = match self.work.jacobian.take() {
            Some(w) if w.fits(nc, points, x.len()) => w,
            _ => Box::new(JacobianWorkspace::new(nc, points, x.len())),
        };
        let result = self.jacobian_in(t, x, mechanics, &mut work);
        self.work.jacobian = Some(work);
        self.forget_sampled_state();
        result
    }

    fn jacobian_in(
        &mut self,
        t: f64,
        x: &[f64],
        mechanics: Option<&DynamicsEngine>,
        work: &mut JacobianWorkspace,
    ) -> Result<PlantJacobian, SimError> {
        let nc = self.model.coordinates;
        let heads = self.model.heads.len();
        // On flexible spans x ends in the modal coordinates q and their rates qd (after the
        // speed controller's integral, which the Jacobian leaves out): columns from `span`.
        let modal = self.model.spans.as_ref().map_or(0, |s| s.count());
        let span = 2 * nc + heads;
        let n = span + 2 * modal;
        let theta = 2 * nc;
        // x' and the point forces at x (and every check of an evaluation).
        let JacobianWorkspace { dx, kinematics, jacobians, partials, dynamics } = work;
        self.forget_sampled_state();
        self.evaluate(t, x, dx, None)?;
        let forces = &self.work.forces;
        // Every point's kinematics and Jacobians.
        let parameters = self.held.parameters;
        let gravity = self.model.gravity;
        match &self.model.dynamics {
            Dynamics::Rigid { engine, .. } => {
                let state = state_of(x);
                engine.point_kinematics(&state, kinematics);
                engine.point_jacobians(&state, jacobians);
                engine.equation_partials(&parameters, &state, forces, gravity, partials);
            }
            Dynamics::Tree { engine } => {
                let state = &mut self.work.tree.state;
                load_tree_state(state, x);
                engine.point_kinematics(state, kinematics);
                engine.point_jacobians(state, jacobians);
                engine.equation_partials(&parameters, state, forces, gravity, partials);
            }
        }
        if let Some(engine) = mechanics {
            let state = (&x[..nc], &x[nc..2 * nc]);
            engine.point_jacobians(state, jacobians);
            engine.equation_partials(&parameters, state, forces, gravity, partials);
        }
        dynamics
            .compute(partials)
            .map_err(|e| SimError::new(t, format!("the vehicle's dynamics: {e}")))?;
        let (partials, dynamics, kinematics, jacobians, dx) =
            (&*partials, &*dynamics, &*kinematics, &*jacobians, &*dx);
        // The rows over x (length n; only Y and Yd entries, the current linkages added by
        // index) of a point's position and velocity components: a point's Jacobian as rows.
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, heads);
        let mut c = DMatrix::zeros(heads, n);
        let mut lateral_offsets = DMatrix::zeros(heads, n);
        let mut gap_rates = DMatrix::zeros(heads, n);
        // d(g)/dx = dg/dF dF/dx, accumulated force row by force row (a head's lift and
        // guidance, a motor's thrust and normal force; the other rows of dF/dx are zero).
        let mut generalized_forces_by_state = DMatrix::zeros(nc, n);
        let mut add_force_row = |force_row: usize, row: &Row| {
            let column = partials.generalized_forces_by_forces.column(force_row);
            for (j, &r) in row.iter().enumerate() {
                if r != 0.0 {
                    generalized_forces_by_state.column_mut(j).axpy(r, &column, 1.0);
                }
            }
        };
        // Rows of the components' derivatives: position by Y; velocity by Y, then Yd.
        let weighted = |m: &DMatrix<f64>, weights: &Vector3<f64>, out: &mut [f64]| {
            for (o, column) in out.iter_mut().zip(m.column_iter()) {
                *o = weights.dot(&column);
            }
        };
        let position_row = |j: &PointJacobian, weights: &Vector3<f64>, out: &mut Row| {
            out.fill(0.0);
            weighted(&j.position_by_coordinates, weights, &mut out.as_mut_slice()[..nc]);
        };
        let velocity_row = |j: &PointJacobian, weights: &Vector3<f64>, out: &mut Row| {
            out.fill(0.0);
            let (by_coordinates, by_rates) = out.as_mut_slice().split_at_mut(nc);
            weighted(&j.velocity_by_coordinates, weights, by_coordinates);
            weighted(&j.velocity_by_rates, weights, &mut by_rates[..nc]);
        };
        let (mut d_gap, mut d_gap_rate, mut d_offset, mut d_offset_rate, mut turn, mut row) = (
            Row::zeros(n),
            Row::zeros(n),
            Row::zeros(n),
            Row::zeros(n),
            Row::zeros(n),
            Row::zeros(n),
        );
        let down = Vector3::new(0.0, 0.0, -1.0);
        let model = &self.model;
        // On flexible spans: the rails, and q then qd.
        let spans =
            model.spans.as_ref().map(|s| (&s.rails, &x[s.first..s.first + 2 * modal], span));
        // (The third is the first span column of the Jacobian, `span`.)
        let irregular = model.irregularity.as_ref();
        // The rows of a point's arc length s (by Y) and of its rate s' (by Y and Yd), and s'.
        let arc_of = |j: &PointJacobian, location: &RailLocation, k: &PointKinematics| {
            let (gradient, rate_by_position) =
                arc_gradients(&model.guideway, location, &k.position, &k.velocity);
            let (mut d_s, mut d_s_rate, mut turn) = (Row::zeros(n), Row::zeros(n), Row::zeros(n));
            position_row(j, &gradient, &mut d_s);
            velocity_row(j, &gradient, &mut d_s_rate);
            position_row(j, &rate_by_position, &mut turn);
            d_s_rate += &turn;
            ArcRows { d_s, d_s_rate, s_rate: gradient.dot(&k.velocity) }
        };
        let moving_rails = spans.is_some() || irregular.is_some();
        let (turns, resistance) = (model.magnet.turns(), model.magnet.resistance());
        // Each head's drop w (the rail's deflection there) and its row; every load on the spans.
        let mut drops: Vec<Option<(f64, Row)>> = vec![None; heads];
        let mut loads: Vec<SpanLoad> = Vec::new();
        for (i, head) in model.heads.iter().enumerate() {
            let k = &kinematics[head.point];
            let jacobian = &jacobians[head.point];
            let location = model.guideway.locate(head.rail, &k.position);
            let normal = location.location.foot.normal;
            let (mut gap, mut lateral_offset) = (location.air_gap, location.lateral_offset());
            let (mut gap_rate, mut offset_rate) = (-k.velocity.z, k.velocity.dot(&normal));
            // delta = z_rail - p_z, its rate -v_z, eps with gradient n, its rate n . v with
            // gradient n dv/dx + vᵀ (dn/dp) dp/dx.
            position_row(jacobian, &down, &mut d_gap);
            velocity_row(jacobian, &down, &mut d_gap_rate);
            position_row(jacobian, &normal, &mut d_offset);
            velocity_row(jacobian, &normal, &mut d_offset_rate);
            let normal_turn = location.location.normal_derivative(&k.position);
            position_row(jacobian, &(normal_turn.transpose() * k.velocity), &mut turn);
            d_offset_rate += &turn;
            // Off rigid, ideal rails the rail's departure under the head moves with s.
            let arc = moving_rails.then(|| arc_of(jacobian, &location, k));
            // On the spans, less the rail's deflection: down from the gap, sideways from the
            // lateral offset.
            let mut on_span = None;
            if let (Some((rails, states, first)), Some(arc)) = (spans, &arc) {
                if let Some(mut load) = SpanLoad::at(rails, &location, arc) {
                    load.head = Some(i);
                    let (w, w_rate, w_row) =
                        load.subtract(rails, states, first, false, &mut d_gap, &mut d_gap_rate);
                    let (v, v_rate, _) = load.subtract(
                        rails,
                        states,
                        first,
                        true,
                        &mut d_offset,
                        &mut d_offset_rate,
                    );
                    (gap, gap_rate) = (gap - w, gap_rate - w_rate);
                    (lateral_offset, offset_rate) = (lateral_offset - v, offset_rate - v_rate);
                    drops[i] = Some((w, w_row));
                    on_span = Some(load);
                }
            }
            // On irregular rails, plus the profile's height z(s) and less its shift y(s), with
            // their rates z' s' and y' s' (z'' s' and y'' s' by s, z' and y' by s').
            if let (Some(irregular), Some(ArcRows { d_s, d_s_rate, s_rate })) = (irregular, &arc) {
                let (s, s_rate) = (location.location.foot.arc_length, *s_rate);
                let (z, z_slope, z_curvature) = irregular.profile_height(head.rail, s);
                let (y, y_slope, y_curvature) = irregular.profile_shift(head.rail, s);
                (gap, gap_rate) = (gap + z, gap_rate + z_slope * s_rate);
                add_scaled(d_gap.iter_mut(), z_slope, d_s);
                add_scaled(d_gap_rate.iter_mut(), z_curvature * s_rate, d_s);
                add_scaled(d_gap_rate.iter_mut(), z_slope, d_s_rate);
                (lateral_offset, offset_rate) =
                    (lateral_offset - y, offset_rate - y_slope * s_rate);
                add_scaled(d_offset.iter_mut(), -y_slope, d_s);
                add_scaled(d_offset_rate.iter_mut(), -y_curvature * s_rate, d_s);
                add_scaled(d_offset_rate.iter_mut(), -y_slope, d_s_rate);
                // The head's drop, which a motor at it shares, is w - z.
                let (w, mut drop_row) = drops[i].take().unwrap_or((0.0, Row::zeros(n)));
                add_scaled(drop_row.iter_mut(), -z_slope, d_s);
                drops[i] = Some((w - z, drop_row));
            }
            let th = theta + i;
            let input = MagnetInput { current_linkage: x[th], air_gap: gap, lateral_offset };
            let magnet_error = |e: maglev_plant::magnet::OutOfRange| {
                SimError::new(
                    t,
                    format!("support magnet `{}` left its model's range: {e}", head.name),
                )
            };
            let m = model.magnet.evaluate(input).map_err(magnet_error)?;
            let h = model.magnet.flux_second_derivatives(input).map_err(magnet_error)?;
            // Lift (with the stops) on axis 3 and guidance on axis 2 of the head's point.
            let contact = self.held.contacts[i];
            let (stiffness, damping) = model.stops.force_derivatives(contact);
            row.copy_from(&d_gap);
            row *= m.dforce_dair_gap + stiffness;
            add_scaled(row.iter_mut(), m.dforce_dlateral_offset, &d_offset);
            add_scaled(row.iter_mut(), damping, &d_gap_rate);
            row[th] += m.dforce_dcurrent_linkage;
            add_force_row(3 * head.point + 2, &row);
            if let Some(load) = &mut on_span {
                // The head pulls the rail down as much as the rail lifts it.
                load.down = m.lift_force + model.stops.force(contact, gap, gap_rate);
                load.d_down.copy_from(&row);
            }
            row.copy_from(&d_gap);
            row *= m.dguidance_dair_gap;
            add_scaled(row.iter_mut(), m.dguidance_dlateral_offset, &d_offset);
            row[th] += m.dguidance_dcurrent_linkage;
            add_force_row(3 * head.point + 1, &row);
            if let Some(mut load) = on_span {
                // ... and toward the vehicle as much as it pulls the vehicle toward the rail.
                load.side = -m.guidance_force;
                load.d_side.copy_from(&row);
                load.d_side.neg_mut();
                loads.push(load);
            }
            // theta' = (u - R theta / N - psi_delta delta' - psi_eps eps') / psi_theta of eq. 3:
            // its derivative, term by term of d(psi_theta), d(psi_delta), d(psi_eps).
            let theta_rate = dx[th];
            let by_gap =
                -(gap_rate * h.gap_gap + offset_rate * h.gap_offset + theta_rate * h.theta_gap);
            let by_offset = -(gap_rate * h.gap_offset
                + offset_rate * h.offset_offset
                + theta_rate * h.theta_offset);
            let by_theta = -(resistance / turns)
                - (gap_rate * h.theta_gap
                    + offset_rate * h.theta_offset
                    + theta_rate * h.theta_theta);
            let inverse = 1.0 / m.dflux_dcurrent_linkage;
            let mut theta_row = a.row_mut(th);
            add_scaled(theta_row.iter_mut(), by_gap * inverse, &d_gap);
            add_scaled(theta_row.iter_mut(), by_offset * inverse, &d_offset);
            add_scaled(theta_row.iter_mut(), -m.dflux_dair_gap * inverse, &d_gap_rate);
            add_scaled(theta_row.iter_mut(), -m.dflux_dlateral_offset * inverse, &d_offset_rate);
            theta_row[th] += by_theta * inverse;
            b[(th, i)] = inverse;
            c.row_mut(i).copy_from(&d_gap);
            lateral_offsets.row_mut(i).copy_from(&d_offset);
            gap_rates.row_mut(i).copy_from(&d_gap_rate);
        }
        // The forward speed of O along body axis 1: forward . v, with
        // forward = R e1 = (cos b cos g, cos b sin g, -sin b).
        let angles = maglev_dynamics::Vector6::from_column_slice(&x[..6]);
        let forward = maglev_dynamics::forward_axis(&angles);
        let velocity = Vector3::new(x[nc], x[nc + 1], x[nc + 2]);
        let mut d_speed = Row::zeros(n);
        let (sb, cb) = x[4].sin_cos();
        let (sg, cg) = x[5].sin_cos();
        d_speed[4] = Vector3::new(-sb * cg, -sb * sg, -cb).dot(&velocity);
        d_speed[5] = Vector3::new(-cb * sg, cb * cg, 0.0).dot(&velocity);
        for axis in 0..3 {
            d_speed[nc + axis] = forward[axis];
        }
        // The generalised forces of one newton of the drive's total force.
        let mut generalized_forces_by_thrust = nalgebra::DVector::zeros(nc);
        if !model.motors.is_empty() {
            // The propulsion force, shared by the motors, by the speed along the forward axis.
            let speed = forward.dot(&velocity);
            let share = 1.0 / model.motors.len() as f64;
            let slope = self.held.propulsion.dforce_dspeed(speed, x[theta + heads]) * share;
            let d_share = &d_speed * slope;
            for motor in &model.motors {
                let k = &kinematics[motor.point];
                let mut gap = model.guideway.air_gap(&k.position);
                position_row(&jacobians[motor.point], &down, &mut row);
                // On the spans the reaction rail sags with its girder: at the head the motor
                // shares a point with, or where the motor is.
                let mut own = None;
                match (motor.head, spans) {
                    (Some(i), _) => {
                        if let Some((w, w_row)) = &drops[i] {
                            gap -= w;
                            row -= w_row;
                        }
                    }
                    (None, _) if moving_rails => {
                        let location = model.guideway.locate(motor.rail, &k.position);
                        let arc = arc_of(&jacobians[motor.point], &location, k);
                        if let Some((rails, states, first)) = spans {
                            if let Some(load) = SpanLoad::at(rails, &location, &arc) {
                                let mut rate_row = Row::zeros(n);
                                let (w, _, _) = load.subtract(
                                    rails,
                                    states,
                                    first,
                                    false,
                                    &mut row,
                                    &mut rate_row,
                                );
                                gap -= w;
                                own = Some(load);
                            }
                        }
                        if let Some(irregular) = irregular {
                            let s = location.location.foot.arc_length;
                            let (z, z_slope, _) = irregular.profile_height(motor.rail, s);
                            gap += z;
                            add_scaled(row.iter_mut(), z_slope, &arc.d_s);
                        }
                    }
                    (None, _) => {}
                }
                let normal_force = model.normal_force.force(gap);
                row *= model.normal_force.dforce_dair_gap(gap);
                if slope != 0.0 {
                    add_force_row(3 * motor.point, &d_share);
                }
                add_force_row(3 * motor.point + 2, &row);
                // Its normal force pulls the rail down where it sags.
                match (motor.head, own) {
                    (Some(i), _) => {
                        if let Some(load) = loads.iter_mut().find(|l| l.head == Some(i)) {
                            load.down += normal_force;
                            load.d_down += &row;
                        }
                    }
                    (None, Some(mut load)) => {
                        load.down = normal_force;
                        load.d_down.copy_from(&row);
                        loads.push(load);
                    }
                    (None, None) => {}
                }
                let column = partials.generalized_forces_by_forces.column(3 * motor.point);
                generalized_forces_by_thrust.axpy(share, &column, 1.0);
            }
        }
        // The spans' rows: q' = qd; qd' = -2 zeta omega qd - omega^2 q + Q / M, with the modal
        // forces Q_j = sum over the loads of F phi_j(s), whose rows are
        // phi_j dF/dx + F phi_j'(s) ds/dx.
        if let Some((rails, _, first)) = spans {
            for j in 0..modal {
                let (damping, stiffness, _) = rails.coordinate_coefficients(j);
                a[(first + j, first + modal + j)] = 1.0;
                a[(first + modal + j, first + modal + j)] = -damping;
                a[(first + modal + j, first + j)] = -stiffness;
            }
            for load in &loads {
                for (sideways, force, d_force) in
                    [(false, load.down, &load.d_down), (true, load.side, &load.d_side)]
                {
                    rails.for_each_shape_derivative(&load.at, sideways, |j, phi, slope, _| {
                        let (_, _, inverse_mass) = rails.coordinate_coefficients(j);
                        let mut modal_row = a.row_mut(first + modal + j);
                        add_scaled(modal_row.iter_mut(), inverse_mass * phi, d_force);
                        let d_s = &load.arc.d_s;
                        add_scaled(modal_row.iter_mut(), inverse_mass * force * slope, d_s);
                    });
                }
            }
        }
        let mut thrust = DMatrix::zeros(n, 1);
        thrust
            .view_mut((nc, 0), (nc, 1))
            .copy_from(&(&dynamics.by_generalized_forces * generalized_forces_by_thrust));
        // Y' = Yd; Yd' = Ydd, by the chain rule through the point forces.
        a.view_mut((0, nc), (nc, nc)).fill_with_identity();
        let mut accelerations = &dynamics.by_generalized_forces * generalized_forces_by_state;
        let mut by_coordinates = accelerations.columns_mut(0, nc);
        by_coordinates += &dynamics.by_coordinates;
        let mut by_rates = accelerations.columns_mut(nc, nc);
        by_rates += &dynamics.by_rates;
        a.rows_mut(nc, nc).copy_from(&accelerations);
        let speed = DMatrix::from_row_slice(1, n, d_speed.as_slice());
        let accelerations_by_point_forces =
            &dynamics.by_generalized_forces * &partials.generalized_forces_by_forces;
        Ok(PlantJacobian {
            a,
            b,
            c,
            thrust,
            lateral_offsets,
            gap_rates,
            speed,
            accelerations_by_point_forces,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use maglev_plant::track::Rail;

    /// ds/dp and d(s')/dp against central differences of the guideway's own arc length, at
    /// points beside both rails on the entry straight, in the bend and on the exit straight.
    #[test]
    fn the_arc_lengths_gradients_are_its_differences_on_the_straights_and_in_the_bend() {
        let guideway = Guideway::default();
        let v = Vector3::new(0.7, -0.4, 0.05);
        let mut segments = Vec::new();
        for rail in [Rail::Inner, Rail::Outer] {
            for (_, foot) in guideway.rail(rail).sample(0.25) {
                let p = foot + Vector3::new(0.011, -0.017, -0.08);
                let location = guideway.locate(rail, &p);
                segments.push(location.location.foot.segment);
                let (gradient, rate_gradient) = arc_gradients(&guideway, &location, &p, &v);
                let h = 1e-6;
                for axis in 0..3 {
                    let mut e = Vector3::zeros();
                    e[axis] = h;
                    let s = |p: Vector3<f64>| guideway.locate(rail, &p).location.foot.arc_length;
                    let rate = |p: Vector3<f64>| {
                        arc_gradients(&guideway, &guideway.locate(rail, &p), &p, &v).0.dot(&v)
                    };
                    let ds = (s(p + e) - s(p - e)) / (2.0 * h);
                    let d_rate = (rate(p + e) - rate(p - e)) / (2.0 * h);
                    assert!((gradient[axis] - ds).abs() < 1e-6, "{p:?} {axis}: {gradient:?} {ds}");
                    assert!(
                        (rate_gradient[axis] - d_rate).abs() < 1e-6,
                        "{p:?} {axis}: {rate_gradient:?} {d_rate}"
                    );
                }
            }
        }
        for segment in [Segment::Entry, Segment::Bend, Segment::Exit] {
            assert!(segments.contains(&segment), "no point on {segment:?}");
        }
    }
}
