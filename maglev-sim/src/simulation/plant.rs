//! The continuous plant of Fig. 9: everything between the controllers' voltages and x'. The
//! state x = \[Y (6 + n), Yd (6 + n), theta_i (one per support magnet), speed-error
//! integral, q (m), q' (m)\], n the joint coordinates of a multibody geometry (none for a
//! single rigid body), q the modal coordinates of a flexible guideway's spans (none on rigid
//! rails: m = 0, [`SpanStates`]).
//! A single rigid body runs on a [`VehicleDynamics`] engine (with its `stage` fast path), a
//! tree of bodies on a [`MultibodyDynamics`] engine with eq. 2 solved by the tree's
//! [`TreeSolver`].

use maglev_dynamics::{
    Equations, InertialParameters, MultibodyDynamics, PointKinematics, PointSelection, State,
    TreeEquations, TreeSolver, TreeState, Vector3, Vector6, VehicleDynamics,
};
use maglev_geometry::Num;
use maglev_plant::{
    drive::NormalForce, drive::Propulsion, magnet::MagnetInput, magnet::MagnetModel,
    magnet::PlantMagnetOutput, track::Contact, track::FlexibleRails, track::Guideway,
    track::IrregularRails, track::Rail, track::RailLocation, track::Segment, track::SpanPoint,
    track::Stops,
};

use super::error::SimError;
use super::loads::Loads;
use crate::integrator::System;
use crate::scenario::DivergenceLimits;

/// A support magnet and where it runs.
#[derive(Debug, Clone)]
pub struct Head {
    /// Point name in the geometry.
    pub name: String,
    /// Index of the working point in the geometry.
    pub point: usize,
    /// The rail above it.
    pub rail: Rail,
    /// Where it is in the vehicle's frame with every joint coordinate zero \[m\].
    pub(super) vehicle_position: [f64; 3],
    /// Index of its kinematics among the plant's stage points.
    pub(super) slot: usize,
}

/// A motor point (its gap to the reaction rail, at the support rail's height, sets the normal
/// force).
#[derive(Debug, Clone)]
pub(super) struct Motor {
    pub(super) point: usize,
    /// The rail whose reaction rail it runs under (on flexible spans its gap is the deflected
    /// one, and its normal force loads the span).
    pub(super) rail: Rail,
    /// Index of its kinematics among the plant's stage points (shared with a head at the same
    /// body position).
    pub(super) slot: usize,
    /// The head at its slot under the same rail, if one: the motor shares its rail offset.
    pub(super) head: Option<usize>,
}

/// What the plant computes at one state besides x': the signals a run records.
#[derive(Debug, Clone, Default)]
pub struct Observation {
    /// Air gap per head \[m\].
    pub air_gap: Vec<f64>,
    /// Lateral offset per head \[m\].
    pub lateral_offset: Vec<f64>,
    /// Lift force per head \[N\].
    pub lift_force: Vec<f64>,
    /// Guidance force per head \[N\].
    pub guidance_force: Vec<f64>,
    /// Stop contact force per head \[N\].
    pub stop_force: Vec<f64>,
    /// Deflection of the rail over each head \[m, downward\]: 0 on rigid rails and off the
    /// spans.
    pub rail_deflection: Vec<f64>,
    /// Sideways deflection of the rail over each head \[m, toward the vehicle's left\]: 0
    /// unless the spans bend sideways.
    pub rail_lateral_deflection: Vec<f64>,
    /// Forward speed along body axis 1 \[m/s\].
    pub speed: f64,
    /// Forward acceleration along body axis 1 \[m/s^2\].
    pub acceleration: f64,
    /// Inertial vertical acceleration of O (z'', up) \[m/s^2\].
    pub vertical_acceleration: f64,
    /// Total propulsion force \[N\].
    pub propulsion_force: f64,
    /// Inertial position of the mass centre of the vehicle body and its load \[m\] (the other
    /// bodies of a multibody geometry not included).
    pub mass_centre: Vector3<f64>,
    /// Inertial position of every point \[m\].
    pub points: Vec<Vector3<f64>>,
}

/// The equations of motion a plant runs on: a single rigid body, or a tree of bodies.
pub(super) enum Dynamics {
    /// A single rigid body (6 coordinates), with the points an integration stage needs
    /// selected once for the engine's `stage`.
    Rigid { engine: Box<dyn VehicleDynamics>, selection: PointSelection },
    /// A tree of bodies (6 + n coordinates); its buffers are the workspace's
    /// [`TreeBuffers`].
    Tree { engine: Box<dyn MultibodyDynamics> },
}

impl Dynamics {
    /// Inertial position and velocity of every point at the state whose coordinates and rates
    /// are `x[..2 * coordinates]` (a tree's state loaded into `tree`).
    fn point_kinematics(&self, x: &[f64], tree: &mut TreeState, out: &mut [PointKinematics]) {
        match self {
            Dynamics::Rigid { engine, .. } => engine.point_kinematics(&state_of(x), out),
            Dynamics::Tree { engine } => {
                load_tree_state(tree, x);
                engine.point_kinematics(tree, out);
            }
        }
    }
}

/// Copies Y and Yd from the front of `x` into a tree state of their size.
pub(super) fn load_tree_state(state: &mut TreeState, x: &[f64]) {
    let n = state.coordinates.len();
    state.coordinates.as_mut_slice().copy_from_slice(&x[..n]);
    state.rates.as_mut_slice().copy_from_slice(&x[n..2 * n]);
}

/// The continuous plant: everything between the controllers' voltages and x'. Three parts,
/// kept apart so that what may change is plain to see: the model (what the
/// vehicle is, fixed once set up), the [`HeldState`] (the discrete state the integration holds
/// between events and samples) and the workspace (buffers reused between evaluations, which
/// carry no meaning from one evaluation to the next beyond the cached kinematics of the last
/// sampled state). The continuous state x itself is the integrator's.
pub struct Plant {
    pub(crate) model: PlantModel,
    pub(crate) held: HeldState,
    pub(super) work: Workspace,
    /// Magnet evaluations outside the model's range that were clamped: one per head and plant
    /// evaluation (RK4 stage or observation; a recorded row's evaluation is also its step's
    /// first stage and counts once).
    pub(crate) clamped_evaluations: u64,
}

/// What the vehicle is: its dynamics engine, magnets, motors, stops, guideway; fixed once a
/// simulation is set up.
pub(crate) struct PlantModel {
    pub(super) dynamics: Dynamics,
    /// Number of coordinates of Y: 6, plus the joint coordinates of a tree.
    pub(super) coordinates: usize,
    /// Names of the coordinates of Y beyond the vehicle's six (the bodies with a joint
    /// coordinate), for messages.
    pub(super) joint_names: Vec<String>,
    /// Mass of the bodies other than the vehicle \[kg\] (0 for a single rigid body).
    pub(super) body_mass: f64,
    pub(super) magnet: Box<dyn MagnetModel>,
    pub(super) heads: Vec<Head>,
    pub(super) motors: Vec<Motor>,
    pub(super) normal_force: NormalForce,
    pub(super) stops: Stops,
    pub(super) guideway: Guideway,
    /// g0 \[m/s^2\].
    pub(super) gravity: f64,
    /// The points an integration stage needs: heads and motors, one per body and body
    /// position.
    pub(super) stage_points: Vec<usize>,
    /// Beyond these the state has diverged.
    pub(super) divergence_limits: DivergenceLimits,
    /// The flexible spans under the rails, if any.
    pub(super) spans: Option<SpanStates>,
    /// The rails' vertical irregularity, if any.
    pub(super) irregularity: Option<IrregularRails>,
    /// True for a vehicle of a line ([`Line`](super::Line)): its evaluation leaves the spans'
    /// accelerations to the line, which sums every vehicle's modal forces first.
    pub(super) shares_spans: bool,
}

/// The flexible spans under the rails and where their states are in x: the modal coordinates
/// q of both rails (ordered rail, span, mode: [`FlexibleRails`]) from `first`, then their
/// rates q', after the speed-error integral.
pub(crate) struct SpanStates {
    pub(crate) rails: FlexibleRails,
    /// Index of the first modal coordinate in x.
    pub(crate) first: usize,
}

impl SpanStates {
    /// Number of modal coordinates m (x holds 2 m span states).
    pub(crate) fn count(&self) -> usize {
        self.rails.modal_coordinates()
    }
}

/// How the rail's underside over a point departs from its ideal line: where the point is on
/// the spans, the spans' deflection there, and the whole drop below the ideal line.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct RailOffset {
    /// Where the point is on the spans, if it is.
    pub(super) at: Option<SpanPoint>,
    /// The spans' deflection w \[m, downward\] (0 off the spans or on rigid rails).
    pub(super) deflection: f64,
    /// The spans' sideways deflection v \[m, toward the vehicle's left\] (0 off the spans or
    /// on rails that do not bend sideways).
    pub(super) lateral_deflection: f64,
    /// w less the irregularity's height z \[m, downward\]: what the air gap loses.
    pub(super) drop: f64,
    /// Its rate \[m/s\].
    pub(super) drop_rate: f64,
    /// The rail's centre line shifted sideways by the spans' lateral deflection and the
    /// lateral irregularity, toward the vehicle's left \[m\]: what the lateral offset loses.
    pub(super) shift: f64,
    /// Its rate \[m/s\].
    pub(super) shift_rate: f64,
    /// The fraction f \[-\] of a magnet's pole faces at the point that lies over a rail joint's
    /// gap: its flux linkage and forces are the whole magnet's times 1 - f.
    pub(super) off_iron: f64,
    /// Its rate \[1/s\].
    pub(super) off_iron_rate: f64,
}

/// The rails' departures from their ideal lines as one evaluation sees them: the spans at
/// their states (q then q') and the irregularity.
#[derive(Clone, Copy)]
pub(super) struct RailSurface<'a> {
    pub(super) spans: Option<&'a FlexibleRails>,
    pub(super) irregularity: Option<&'a IrregularRails>,
    pub(super) guideway: &'a Guideway,
    pub(super) span_state: &'a [f64],
}

impl RailSurface<'_> {
    /// The [`RailOffset`] over a point at `location` moving as `k` ([`rail_offset`]); `None`
    /// on rigid, ideal rails.
    #[inline]
    pub(super) fn offset(
        &self,
        location: &maglev_plant::track::RailLocation,
        k: &maglev_dynamics::PointKinematics,
    ) -> Option<RailOffset> {
        (self.spans.is_some() || self.irregularity.is_some()).then(|| {
            rail_offset(
                self.spans,
                self.irregularity,
                self.guideway,
                location,
                &k.position,
                &k.velocity,
                self.span_state,
            )
        })
    }
}

/// The [`RailOffset`] over a point at `location` moving at `velocity` \[m/s\], on the spans
/// `spans` at states `span_state` (q then q') and the irregularity `irregularity`. A point in
/// the bend moves along the rail's centre line at R / rho of its own tangential speed (R the
/// rail's radius, rho the point's distance from the bend's centre).
#[inline]
pub(super) fn rail_offset(
    spans: Option<&FlexibleRails>,
    irregularity: Option<&IrregularRails>,
    guideway: &Guideway,
    location: &maglev_plant::track::RailLocation,
    position: &Vector3<f64>,
    velocity: &Vector3<f64>,
    span_state: &[f64],
) -> RailOffset {
    let foot = &location.location.foot;
    let mut arc_rate = velocity.dot(&foot.tangent);
    if foot.segment == Segment::Bend {
        arc_rate *= guideway.rail_radius(location.rail) / position.xy().norm();
    }
    let mut offset = RailOffset::default();
    if let Some(rails) = spans {
        if let Some(at) = rails.locate(location.rail, foot.arc_length) {
            let m = rails.modal_coordinates();
            let (q, qd) = (&span_state[..m], &span_state[m..2 * m]);
            let (w, rate) = rails.deflection(&at, arc_rate, q, qd);
            offset = RailOffset { at: Some(at), deflection: w, drop: w, drop_rate: rate, ..offset };
            if rails.bends_sideways() {
                let (v, rate) = rails.lateral_deflection(&at, arc_rate, q, qd);
                offset.lateral_deflection = v;
                offset.shift = v;
                offset.shift_rate = rate;
            }
        }
    }
    if let Some(rails) = irregularity {
        let (z, slope) = rails.height_and_slope(location.rail, foot.arc_length);
        offset.drop -= z;
        offset.drop_rate -= slope * arc_rate;
        let (y, slope) = rails.shift_and_slope(location.rail, foot.arc_length);
        offset.shift += y;
        offset.shift_rate += slope * arc_rate;
        let (f, slope) = rails.gap_fraction(foot.arc_length);
        offset.off_iron = f;
        offset.off_iron_rate = slope * arc_rate;
    }
    offset
}

/// The discrete state the integration holds constant between two events or samples: what a
/// snapshot of a simulation keeps besides x.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldState {
    /// Inertial parameters of vehicle + load now.
    pub parameters: InertialParameters,
    /// Voltage held on each coil \[V\].
    pub voltages: Vec<f64>,
    /// Contact state of each head's stops.
    pub contacts: Vec<Contact>,
    /// Propulsion now.
    pub propulsion: Propulsion,
    /// Forces applied from outside at points, each in its point's body axes \[N\], added to
    /// what the heads and motors exert there (an FMU's force on the load, spread over the
    /// vehicle body's heads and motors: `OpenLoopPlant::set_load_force`).
    pub point_forces: Vec<(usize, Vector3<f64>)>,
}

/// Buffers reused between evaluations, so that an evaluation allocates nothing.
pub(super) struct Workspace {
    pub(super) forces: Vec<Vector3<f64>>,
    /// Kinematics of every point (for observations).
    pub(super) kinematics: Vec<PointKinematics>,
    /// The stage points' kinematics at the state being evaluated.
    pub(super) stage_kinematics: Vec<PointKinematics>,
    pub(super) head_gaps: Vec<(f64, f64)>,
    pub(super) magnet_inputs: Vec<MagnetInput>,
    pub(super) magnet_outputs: Vec<PlantMagnetOutput>,
    /// Gap rate and lateral-offset rate per head at the state being evaluated \[m/s\].
    pub(super) head_rates: Vec<(f64, f64)>,
    /// The coordinates and rates (x\[..2 * coordinates\]) of `head_gaps`.
    pub(super) gaps_state: Vec<f64>,
    pub(super) gaps_valid: bool,
    /// The modal coordinates whose deflection `head_gaps` read (a span's or a girder's modes,
    /// each range once), and their values then: q over each range, then q' over it, range by
    /// range (empty on rigid rails). At the same vehicle state the heads are where they were, so
    /// these values are all of the spans' states that the gaps depend on.
    pub(super) gaps_span_coordinates: Vec<std::ops::Range<usize>>,
    pub(super) gaps_span_state: Vec<f64>,
    /// Each head's place on its rail and the rail's offset there at the state of `head_gaps`
    /// (empty on rigid, ideal rails): the first stage of the next step, at that state, reads
    /// them rather than finding them again.
    pub(super) sampled_rails: Vec<(RailLocation, RailOffset)>,
    /// Point kinematics at the state of `head_gaps` (the last sampled state).
    pub(super) sampled_kinematics: Vec<PointKinematics>,
    pub(super) observation: Observation,
    pub(super) observe_dx: Vec<f64>,
    /// M, k and g of a single rigid body.
    pub(super) equations: Equations,
    /// A tree's state, equations and eq. 2 solver (of six coordinates for a single body,
    /// unused).
    pub(super) tree: TreeBuffers,
    /// The buffers of [`Plant::jacobian`], made by its first call.
    pub(super) jacobian: Option<Box<super::jacobian::JacobianWorkspace>>,
    /// The heads' forces on the spans' modes at the state being evaluated \[N\] (one per
    /// modal coordinate; empty on rigid rails).
    pub(super) modal_forces: Vec<f64>,
    /// How the rail over each head departs from its ideal line at the state being evaluated.
    pub(super) head_offsets: Vec<RailOffset>,
    /// The motors' normal forces on the rail at each head \[N\] ([`Loads::rail_loads`]).
    pub(super) rail_loads: Vec<f64>,
}

impl Workspace {
    /// True if the spans' states `span_state` (q then q') hold the values `head_gaps` read
    /// at the modes it read ([`Workspace::gaps_span_coordinates`]).
    fn span_values_unchanged(&self, span_state: &[f64]) -> bool {
        let m = span_state.len() / 2;
        let mut kept = self.gaps_span_state.iter();
        self.gaps_span_coordinates.iter().all(|read| {
            let (q, q_rate) =
                (&span_state[read.clone()], &span_state[read.start + m..read.end + m]);
            q.iter().chain(q_rate).all(|v| kept.next().is_some_and(|k| k.to_bits() == v.to_bits()))
        })
    }
}

/// A tree's buffers: its state and equations, and the factors of M and the solution of eq. 2
/// (boxed: the workspace stays small).
pub(super) struct TreeBuffers {
    pub(super) state: TreeState,
    pub(super) equations: TreeEquations,
    pub(super) solver: Box<TreeSolver>,
}

pub(super) fn state_of(x: &[f64]) -> State {
    State {
        coordinates: Vector6::from_column_slice(&x[..6]),
        rates: Vector6::from_column_slice(&x[6..12]),
    }
}

/// The error of a state `x` (of `coordinates` coordinates) at `t` whose speed, rate of the
/// angles or tilt is beyond `limits` (checked in this order), if it is.
pub(super) fn beyond_bounds(
    t: f64,
    x: &[f64],
    coordinates: usize,
    limits: &DivergenceLimits,
) -> Option<SimError> {
    let norm = |v: &[f64]| v.iter().map(|c| c * c).sum::<f64>().sqrt();
    let rates = &x[coordinates..coordinates + 6];
    let (speed, rate) = (norm(&rates[..3]), norm(&rates[3..]));
    let tilt = x[3].abs().max(x[4].abs());
    // Every bound holds (the common case, after every step): one branch.
    if speed <= limits.speed && rate <= limits.angular_rate && tilt <= limits.tilt {
        return None;
    }
    let (what, worst, bound, field, unit) = if speed > limits.speed {
        ("the speed of O", speed, limits.speed, "max_speed", "m/s")
    } else if rate > limits.angular_rate {
        let what = "the rate of the angles (alpha', beta', gamma')";
        (what, rate, limits.angular_rate, "max_angular_rate", "rad/s")
    } else if tilt > limits.tilt {
        ("the tilt max(|alpha|, |beta|)", tilt, limits.tilt, "max_tilt", "rad")
    } else {
        // A bound that is not a number (not from a scenario file, which checks them).
        return None;
    };
    let what = format!(
        "{what} is {} {unit}, beyond `monitor.{field}` = {} {unit}",
        Num(worst),
        Num(bound)
    );
    Some(SimError::diverged(t, what, None, worst, bound))
}

/// True if `a` and `b` hold the same bits. Unlike `==` on slices it has no early exit (whose
/// data-dependent branch the processor would often mispredict: states differ in a varying
/// component); a -0 against a +0 counts as a difference, which only costs a recomputation.
pub(super) fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).fold(0, |any, (p, q)| any | (p.to_bits() ^ q.to_bits())) == 0
}

/// True if every one of `values` is finite. A sum is finite only if every term is; summed in
/// four lanes the loop has no early exit and vectorises (a search for the first value that
/// is not took 2 % of a flexible ride's instructions over its 120 states); a sum that
/// overflowed is settled value by value.
pub(super) fn all_finite(values: &[f64]) -> bool {
    let mut lanes = [0.0f64; 4];
    let chunks = values.chunks_exact(4);
    let rest: f64 = chunks.remainder().iter().sum();
    for chunk in chunks {
        for (lane, v) in lanes.iter_mut().zip(chunk) {
            *lane += v;
        }
    }
    (lanes.iter().sum::<f64>() + rest).is_finite() || values.iter().all(|v| v.is_finite())
}

impl Plant {
    /// The discrete state held now: the load's inertial parameters, the coils' voltages, the
    /// stops' contacts, the propulsion.
    pub fn held(&self) -> &HeldState {
        &self.held
    }

    /// Number of heads (support magnets).
    pub fn heads(&self) -> &[Head] {
        &self.model.heads
    }

    /// Dimension of the continuous state.
    pub fn dimension(&self) -> usize {
        self.speed_integral() + 1 + 2 * self.span_count()
    }

    /// Index of the speed controller's error integral in the continuous state, after the
    /// current linkages.
    pub fn speed_integral(&self) -> usize {
        self.theta() + self.model.heads.len()
    }

    /// Number of the spans' modal coordinates m (0 on rigid rails); the state holds them and
    /// their rates after the speed integral.
    pub fn span_count(&self) -> usize {
        self.model.spans.as_ref().map_or(0, SpanStates::count)
    }

    /// The components of the continuous state a linearisation keeps: Y, Yd, the current
    /// linkages and, on flexible rails, the spans' modal coordinates and their rates (the speed
    /// controller's integral left out: the linearisation holds the drive's force).
    pub(crate) fn linearised_states(&self) -> Vec<usize> {
        (0..self.speed_integral()).chain(self.speed_integral() + 1..self.dimension()).collect()
    }

    /// True if the rails have joints (`guideway.irregularity.joints`), whose steps and gaps in
    /// the iron the exact Jacobian does not differentiate.
    pub fn rails_have_joints(&self) -> bool {
        self.model.irregularity.as_ref().is_some_and(|r| r.joints().is_some())
    }

    /// The flexible spans under the rails, if any.
    pub fn spans(&self) -> Option<&FlexibleRails> {
        self.model.spans.as_ref().map(|s| &s.rails)
    }

    /// Index of the first current linkage in the continuous state: 2 (6 + n), after Y and Yd.
    pub fn theta(&self) -> usize {
        2 * self.model.coordinates
    }

    /// Number of coordinates of Y: 6, plus one per joint coordinate of a multibody geometry.
    pub fn coordinate_count(&self) -> usize {
        self.model.coordinates
    }

    /// The single-body dynamics engine in use (none for a multibody geometry).
    pub fn engine(&self) -> Option<&dyn VehicleDynamics> {
        match &self.model.dynamics {
            Dynamics::Rigid { engine, .. } => Some(engine.as_ref()),
            Dynamics::Tree { .. } => None,
        }
    }

    /// The tree dynamics engine in use (none for a single rigid body).
    pub fn tree_engine(&self) -> Option<&dyn MultibodyDynamics> {
        match &self.model.dynamics {
            Dynamics::Rigid { .. } => None,
            Dynamics::Tree { engine, .. } => Some(engine.as_ref()),
        }
    }

    /// x' = f(t, x); fills `obs` if given.
    pub(super) fn evaluate(
        &mut self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        obs: Option<&mut Observation>,
    ) -> Result<(), SimError> {
        let (own, span_state) = x.split_at(self.own_states());
        self.evaluate_parts(t, own, span_state, dx, obs)
    }

    /// Components of the state that are the vehicle's own: Y, Yd, the current linkages and
    /// the speed integral (the spans' states follow them).
    pub(super) fn own_states(&self) -> usize {
        self.speed_integral() + 1
    }

    /// [`Plant::evaluate`] of a state given as its two parts: the vehicle's own (`own`,
    /// [`Plant::own_states`] long) and the spans' (`span_state`, q then q'; empty on rigid
    /// rails). A line hands every vehicle the one copy of the spans' states this way. `dx` is
    /// the whole x', or only the vehicle's own rates if the spans are the line's
    /// (`shares_spans`).
    pub(super) fn evaluate_parts(
        &mut self,
        t: f64,
        x: &[f64],
        span_state: &[f64],
        dx: &mut [f64],
        mut obs: Option<&mut Observation>,
    ) -> Result<(), SimError> {
        let nc = self.model.coordinates;
        let theta = 2 * nc;
        let vehicle_angles = Vector6::from_column_slice(&x[..6]);
        let n = self.model.heads.len();
        // The forward axis costs two sin/cos: only the speed controller and the observation
        // use the speed (a constant-force phase ends by a state event, `needs_switch`).
        let needs_speed = obs.is_some() || self.held.propulsion.depends_on_speed();
        let forward = if needs_speed {
            maglev_dynamics::forward_axis(&vehicle_angles)
        } else {
            Vector3::zeros()
        };
        let speed = forward.dot(&Vector3::new(x[nc], x[nc + 1], x[nc + 2]));
        let propulsion = self.held.propulsion.force(speed, x[theta + n]);
        if let Some(o) = obs.as_deref_mut() {
            for v in [
                &mut o.air_gap,
                &mut o.lateral_offset,
                &mut o.lift_force,
                &mut o.guidance_force,
                &mut o.stop_force,
                &mut o.rail_deflection,
                &mut o.rail_lateral_deflection,
            ] {
                v.resize(n, 0.0);
            }
        }
        let (state_derivative, rest) = dx.split_at_mut(theta);
        let (theta_rates, rest) = rest.split_at_mut(n);
        let span_rates = &mut rest[1..];
        let sampled = self.work.gaps_valid && same_bits(&self.work.gaps_state, &x[..theta]);
        let rails_found = sampled
            && self.work.sampled_rails.len() == n
            && self.work.span_values_unchanged(span_state);
        let mut loads = Loads {
            t,
            x,
            theta,
            coordinates: nc,
            magnet: self.model.magnet.as_ref(),
            heads: &self.model.heads,
            motors: &self.model.motors,
            guideway: &self.model.guideway,
            stops: &self.model.stops,
            normal_force: &self.model.normal_force,
            voltages: &self.held.voltages,
            contacts: &self.held.contacts,
            propulsion,
            point_forces: &self.held.point_forces,
            magnet_inputs: &mut self.work.magnet_inputs,
            magnet_outputs: &mut self.work.magnet_outputs,
            head_rates: &mut self.work.head_rates,
            clamped_evaluations: &mut self.clamped_evaluations,
            theta_rates,
            divergence_limits: &self.model.divergence_limits,
            spans: self.model.spans.as_ref().map(|s| &s.rails),
            irregularity: self.model.irregularity.as_ref(),
            span_state,
            span_rates,
            modal_forces: &mut self.work.modal_forces,
            head_offsets: &mut self.work.head_offsets,
            rail_loads: &mut self.work.rail_loads,
            span_accelerations: !self.model.shares_spans,
            sampled_rails: rails_found.then_some(&self.work.sampled_rails),
        };
        let engine_error = |e: maglev_dynamics::DynamicsError| match e {
            // The accelerations, and so the next state, are not numbers.
            maglev_dynamics::DynamicsError::NonFinite(_) => SimError::diverged(
                t,
                format!("the accelerations of eq. 2 are not finite ({e})"),
                None,
                f64::NAN,
                f64::MAX,
            ),
            _ => SimError::new(t, format!("the vehicle's dynamics: {e}")),
        };
        let vertical_acceleration;
        let forward_acceleration;
        match &self.model.dynamics {
            Dynamics::Rigid { engine, selection } => {
                let equations = &mut self.work.equations;
                let state = state_of(x);
                if sampled || obs.is_some() {
                    if sampled {
                        // The first stage of a step is at the state the last sample looked at.
                        self.work.kinematics.copy_from_slice(&self.work.sampled_kinematics);
                    } else {
                        engine.point_kinematics(&state, &mut self.work.kinematics);
                    }
                    for (k, &p) in self.work.stage_kinematics.iter_mut().zip(selection.points()) {
                        *k = self.work.kinematics[p];
                    }
                    loads.apply(
                        &self.work.stage_kinematics,
                        &mut self.work.forces,
                        obs.as_deref_mut(),
                    )?;
                    // What the trait's `accelerations` does, into an `Equations` kept in the
                    // plant.
                    engine.equations(
                        &self.held.parameters,
                        &state,
                        &self.work.forces,
                        self.model.gravity,
                        equations,
                    );
                } else {
                    // Light barriers and other sensors are not needed between samples;
                    // kinematics, forces and M, k, g in one call (one sin/cos of the angles).
                    let mut failure = None;
                    let mut called = false;
                    let mut apply =
                        |kinematics: &[PointKinematics], forces: &mut [Vector3<f64>]| {
                            called = true;
                            loads
                                .apply(kinematics, forces, None)
                                .map_err(|e| failure = Some(e))
                                .is_ok()
                        };
                    let complete = engine.stage(
                        &self.held.parameters,
                        &state,
                        selection,
                        &mut self.work.stage_kinematics,
                        &mut self.work.forces,
                        &mut apply,
                        self.model.gravity,
                        equations,
                    );
                    if !complete || !called {
                        return Err(failure.unwrap_or_else(|| {
                            SimError::new(
                                t,
                                if called {
                                    "the dynamics engine stopped the stage without a reason"
                                } else {
                                    "the dynamics engine's `stage` did not ask for the forces"
                                },
                            )
                        }));
                    }
                }
                let ydd = equations.accelerations().map_err(engine_error)?;
                state_derivative[..6].copy_from_slice(&x[6..12]);
                state_derivative[6..12].copy_from_slice(ydd.as_slice());
                forward_acceleration = Vector3::new(ydd[0], ydd[1], ydd[2]);
                vertical_acceleration = ydd[2];
            }
            Dynamics::Tree { engine } => {
                let TreeBuffers { state, equations, solver } = &mut self.work.tree;
                load_tree_state(state, x);
                if sampled || obs.is_some() {
                    if sampled {
                        self.work.kinematics.copy_from_slice(&self.work.sampled_kinematics);
                    } else {
                        engine.point_kinematics(state, &mut self.work.kinematics);
                    }
                    for (k, &p) in
                        self.work.stage_kinematics.iter_mut().zip(&self.model.stage_points)
                    {
                        *k = self.work.kinematics[p];
                    }
                } else {
                    // Between samples only the heads and motors are needed.
                    engine.selected_point_kinematics(
                        state,
                        &self.model.stage_points,
                        &mut self.work.stage_kinematics,
                    );
                }
                loads.apply(
                    &self.work.stage_kinematics,
                    &mut self.work.forces,
                    obs.as_deref_mut(),
                )?;
                engine.equations(
                    &self.held.parameters,
                    state,
                    &self.work.forces,
                    self.model.gravity,
                    equations,
                );
                let ydd = solver.accelerations(equations).map_err(engine_error)?;
                state_derivative[..nc].copy_from_slice(&x[nc..theta]);
                state_derivative[nc..theta].copy_from_slice(ydd.as_slice());
                forward_acceleration = Vector3::new(ydd[0], ydd[1], ydd[2]);
                vertical_acceleration = ydd[2];
            }
        }
        dx[theta + n] = match self.held.propulsion {
            Propulsion::SpeedControl(c) => c.speed - speed,
            _ => 0.0,
        };
        // A rate that is not a number would make the next state one (and a recorded row's
        // acceleration one): the state diverges here. The accelerations were checked by
        // `accelerations`, x' is the state's own rates and the integral's rate is finite with
        // them: the current linkages' rates are left (and the spans' modes', unless a line
        // writes and checks those). Their sum is finite only if each is (short of an overflow of
        // the sum, which the entry-wise look settles).
        let checked = if self.model.shares_spans { theta + n + 1 } else { dx.len() };
        let own_rates = &dx[theta..checked];
        if !own_rates.iter().sum::<f64>().is_finite() && own_rates.iter().any(|v| !v.is_finite()) {
            return Err(self.rate_not_finite(t, dx));
        }
        if let Some(o) = obs {
            o.speed = speed;
            o.acceleration = forward.dot(&forward_acceleration);
            o.vertical_acceleration = vertical_acceleration;
            o.propulsion_force = propulsion;
            o.mass_centre = Vector3::new(x[0], x[1], x[2])
                + maglev_dynamics::rotation(&vehicle_angles) * self.held.parameters.mass_centre();
            o.points.clear();
            o.points.extend(self.work.kinematics.iter().map(|k| k.position));
        }
        Ok(())
    }

    /// What component `i` of the continuous state is, and the head it belongs to, if one.
    pub(super) fn component(&self, i: usize) -> (String, Option<&str>) {
        const NAMES: [&str; 6] = ["x", "y", "z", "alpha", "beta", "gamma"];
        let nc = self.model.coordinates;
        let coordinate = |c: usize| match NAMES.get(c) {
            Some(name) => name.to_string(),
            None => format!("joint.{}", self.model.joint_names[c - 6]),
        };
        match i {
            _ if i < nc => (format!("`{}`", coordinate(i)), None),
            _ if i < 2 * nc => (format!("`{}'`", coordinate(i - nc)), None),
            _ if i > self.speed_integral() => (format!("`{}`", self.state_name(i)), None),
            _ => match self.model.heads.get(i - 2 * nc) {
                Some(h) => (format!("the current linkage of `{}`", h.name), Some(h.name.as_str())),
                None => ("the speed controller's integral".to_string(), None),
            },
        }
    }

    /// The name of component `i` of the continuous state: `x`, ..., `gamma`, `joint.NAME`,
    /// `x'`, ..., `gamma'`, `joint_rate.NAME`, `current_linkage.NAME`, `speed_integral`.
    pub(crate) fn state_name(&self, i: usize) -> String {
        const NAMES: [&str; 6] = ["x", "y", "z", "alpha", "beta", "gamma"];
        let nc = self.model.coordinates;
        match i {
            _ if i < 6 => NAMES[i].to_string(),
            _ if i < nc => format!("joint.{}", self.model.joint_names[i - 6]),
            _ if i < nc + 6 => format!("{}'", NAMES[i - nc]),
            _ if i < 2 * nc => format!("joint_rate.{}", self.model.joint_names[i - nc - 6]),
            _ if i > self.speed_integral() => {
                // span_mode.RAIL.SPAN.MODE (or girder_mode.RAIL.GIRDER.MODE), then their rates
                // span_mode_rate.RAIL.SPAN.MODE, counted from 1.
                let m = self.span_count();
                let j = i - self.speed_integral() - 1;
                let (rate, j) = if j < m { ("", j) } else { ("_rate", j - m) };
                let (kind, label) =
                    self.spans().map_or(("span_mode", String::new()), |r| r.coordinate_name(j));
                format!("{kind}{rate}.{label}")
            }
            _ => match self.model.heads.get(i - 2 * nc) {
                Some(h) => format!("current_linkage.{}", h.name),
                None => "speed_integral".to_string(),
            },
        }
    }

    /// Forgets the state the last sample's kinematics were computed at.
    pub(crate) fn forget_sampled_state(&mut self) {
        self.work.gaps_valid = false;
    }

    /// Number of points of the geometry (the plant holds a force for each).
    pub(crate) fn work_points(&self) -> usize {
        self.work.forces.len()
    }

    /// x' = f(t, x) with the voltages, contacts and propulsion held now.
    pub(crate) fn derivative_at(
        &mut self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
    ) -> Result<(), SimError> {
        self.evaluate(t, x, dx, None)
    }

    /// The error of an evaluation whose rates `dx` are not all finite.
    #[cold]
    pub(super) fn rate_not_finite(&self, t: f64, dx: &[f64]) -> SimError {
        let i = dx.iter().position(|v| !v.is_finite()).unwrap_or(0);
        let (what, point) = self.component(i);
        let what = format!("the rate of {what} is {} (not finite)", Num(dx[i]));
        SimError::diverged(t, what, point, dx[i], f64::MAX)
    }

    /// The first way in which the state `x` at `t` has diverged (see [`DivergenceLimits`] for
    /// the checks and their order), if it has.
    pub(super) fn diverged(&self, t: f64, x: &[f64]) -> Option<SimError> {
        if !all_finite(x) {
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                let (what, point) = self.component(i);
                let what = format!("{what} is {} (not finite)", Num(x[i]));
                return Some(SimError::diverged(t, what, point, x[i], f64::MAX));
            }
        }
        beyond_bounds(t, x, self.model.coordinates, &self.model.divergence_limits)
    }

    /// Signals at a state (x' is computed and discarded).
    pub fn observe(&mut self, t: f64, x: &[f64]) -> Result<Observation, SimError> {
        let mut dx = vec![0.0; x.len()];
        let mut obs = Observation::default();
        self.evaluate(t, x, &mut dx, Some(&mut obs))?;
        Ok(obs)
    }

    /// Like [`Plant::observe`], into `self.work.observation` (buffers kept between recorded rows).
    pub(super) fn observe_buffered(&mut self, t: f64, x: &[f64]) -> Result<(), SimError> {
        let mut dx = std::mem::take(&mut self.work.observe_dx);
        let mut obs = std::mem::take(&mut self.work.observation);
        dx.resize(x.len(), 0.0);
        let result = self.evaluate(t, x, &mut dx, Some(&mut obs));
        self.work.observe_dx = dx;
        self.work.observation = obs;
        result
    }

    /// Gap and gap rate of every head at a state, into `self.work.head_gaps`. The result is kept
    /// for the state it was computed at: the end-of-step event check and the next controller
    /// sample look at the same state.
    ///
    /// On flexible spans the gaps depend on the spans' states too: they are kept for both, and
    /// computed afresh (from the kept kinematics, if the vehicle has not moved) when the spans'
    /// states differ.
    pub(super) fn update_gaps(&mut self, x: &[f64]) {
        let (own, span_state) = x.split_at(self.own_states());
        self.update_gaps_parts(own, span_state);
    }

    /// [`Plant::update_gaps`] of a state given as its two parts ([`Plant::evaluate_parts`]).
    pub(super) fn update_gaps_parts(&mut self, x: &[f64], span_state: &[f64]) {
        let theta = 2 * self.model.coordinates;
        let cached = self.work.gaps_valid && same_bits(&self.work.gaps_state, &x[..theta]);
        if cached && self.work.span_values_unchanged(span_state) {
            return;
        }
        let work = &mut self.work;
        if !cached {
            self.model.dynamics.point_kinematics(
                x,
                &mut work.tree.state,
                &mut work.sampled_kinematics,
            );
        }
        let guideway = &self.model.guideway;
        let spans = self.model.spans.as_ref();
        let surface = RailSurface {
            spans: spans.map(|s| &s.rails),
            irregularity: self.model.irregularity.as_ref(),
            guideway,
            span_state,
        };
        let ideal = spans.is_none() && self.model.irregularity.is_none();
        work.head_gaps.clear();
        work.gaps_span_coordinates.clear();
        work.gaps_span_state.clear();
        work.sampled_rails.clear();
        for h in &self.model.heads {
            let k = &work.sampled_kinematics[h.point];
            let (mut gap, mut rate) = (guideway.air_gap(&k.position), -k.velocity.z);
            if !ideal {
                let location = guideway.locate(h.rail, &k.position);
                if let Some(offset) = surface.offset(&location, k) {
                    work.sampled_rails.push((location, offset));
                    gap -= offset.drop;
                    rate -= offset.drop_rate;
                    if let (Some(at), Some(spans)) = (&offset.at, spans) {
                        // The modes this gap read, and their values (q, then q').
                        let read = spans.rails.deflection_coordinates(at);
                        if !work.gaps_span_coordinates.contains(&read) {
                            let m = span_state.len() / 2;
                            work.gaps_span_state.extend_from_slice(&span_state[read.clone()]);
                            work.gaps_span_state
                                .extend_from_slice(&span_state[read.start + m..read.end + m]);
                            work.gaps_span_coordinates.push(read);
                        }
                    }
                }
            }
            work.head_gaps.push((gap, rate));
        }
        if !cached {
            work.gaps_state.clear();
            work.gaps_state.extend_from_slice(&x[..theta]);
            work.gaps_valid = true;
        }
    }

    /// Gap and gap rate of every head at a state.
    pub(crate) fn gaps(&mut self, x: &[f64]) -> &[(f64, f64)] {
        self.update_gaps(x);
        &self.work.head_gaps
    }

    /// The forward speed of O at state `x` \[m/s\].
    pub(super) fn speed(&self, x: &[f64]) -> f64 {
        let y = Vector6::from_column_slice(&x[..6]);
        let nc = self.model.coordinates;
        maglev_dynamics::forward_axis(&y).dot(&Vector3::new(x[nc], x[nc + 1], x[nc + 2]))
    }

    /// True if some discrete state is wrong for x: a stop contact begins or ends, or a
    /// constant-force phase reached its speed.
    pub(super) fn needs_switch(&mut self, x: &[f64]) -> bool {
        let (own, span_state) = x.split_at(self.own_states());
        self.needs_switch_parts(own, span_state)
    }

    /// [`Plant::needs_switch`] of a state given as its two parts ([`Plant::evaluate_parts`]).
    pub(super) fn needs_switch_parts(&mut self, x: &[f64], span_state: &[f64]) -> bool {
        self.update_gaps_parts(x, span_state);
        let contact_change = self
            .work
            .head_gaps
            .iter()
            .zip(&self.held.contacts)
            .any(|(&(g, r), &c)| self.model.stops.changes(c, g, r));
        // Only a constant-force phase has an end guard: the speed only for it.
        let drive_end = matches!(self.held.propulsion, Propulsion::ConstantForce { .. })
            && self.held.propulsion.end_guard(self.speed(x)).is_some_and(|g| g >= 0.0);
        contact_change || drive_end
    }

    /// Applies the discrete switches that x calls for.
    pub(super) fn switch(&mut self, x: &[f64]) {
        let (own, span_state) = x.split_at(self.own_states());
        self.switch_parts(own, span_state);
    }

    /// [`Plant::switch`] of a state given as its two parts ([`Plant::evaluate_parts`]).
    pub(super) fn switch_parts(&mut self, x: &[f64], span_state: &[f64]) {
        self.update_gaps_parts(x, span_state);
        for (c, &(g, r)) in self.held.contacts.iter_mut().zip(&self.work.head_gaps) {
            *c = self.model.stops.next_contact(*c, g, r);
        }
        if self.held.propulsion.end_guard(self.speed(x)).is_some_and(|g| g >= 0.0) {
            self.held.propulsion = Propulsion::Off;
        }
    }
}

impl System for Plant {
    type Error = SimError;
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        self.evaluate(t, x, dx, None)
    }
}
