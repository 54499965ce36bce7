//! The vehicle simulation (paper Fig. 9): rigid body (any [`VehicleDynamics`]), support
//! magnets with their voltage equations (eq. 3), levitation controllers (Fig. 7), linear drive
//! (eq. 4 normal force, propulsion), mechanical stops, guideway, integrator.
//!
//! Continuous state x = [Y (6 + n), Yd (6 + n), theta_i (one per support magnet), speed-error
//! integral], n the joint coordinates of a multibody geometry (none for a single rigid body).
//! A single rigid body runs on a [`VehicleDynamics`] engine (with its `stage` fast path), a
//! tree of bodies on a [`MultibodyDynamics`] engine: heads, motors and light barriers may sit on
//! any body, their forces act in their body's axes, loads stay on the vehicle body. Discrete
//! state: the held controller voltages, the contact state of every stop, the propulsion
//! phase, the load. The run steps from controller sample to controller sample
//! (and to every timeline event in between) with RK4; contact changes and the end of a
//! constant-force drive phase are located by bisection so that they fall between steps.

use std::fmt;

use maglev_geometry::{Num, Point, PointKind};

use std::sync::atomic::{AtomicBool, Ordering};

use crate::columns::{Column, Quantity, RecordedPoint};
use crate::violations::{DivergenceLimits, Violation, ViolationKind, ViolationMonitor};
use maglev_dynamics::{
    DVector, Equations, InertialParameters, MultibodyDynamics, PointKinematics, PointSelection,
    ReferenceDynamics, State, TapeDynamics, TreeDynamics, TreeEquations, TreeState, TreeTape,
    Vector3, Vector6, VehicleDynamics,
};

use crate::integrator::{dormand_prince, locate_crossing, rk4_step, Rk4Workspace, System};
use crate::scenario::{Engine, EventKind, Integration, Scenario};
use maglev_plant::{
    design, design_with_suspension, ControllerDesign, DesignSpec, LevitationController,
    PlantParameters, SampledLoopError, Suspension,
};
use maglev_plant::{ChannelKind, Encoder, LightBarrier, ReactionRail};
use maglev_plant::{Contact, Stops};
use maglev_plant::{Guideway, Line, Rail};
use maglev_plant::{MagnetInput, MagnetModel, PlantMagnetOutput};
use maglev_plant::{NormalForce, Propulsion};

/// Why a run stopped early: when and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SimError {
    /// Simulated time at which the run stopped \[s\].
    pub time: f64,
    /// What happened.
    pub cause: String,
    /// The limit whose breaking stopped the run, if one did: a state that diverged
    /// ([`ViolationKind::Diverged`], see [`DivergenceLimits`]). [`RunOutput::violations`] lists
    /// it last.
    pub violation: Option<Violation>,
}

impl SimError {
    /// A run stopped at `time` \[s\] because of `cause`, without a violation.
    pub fn new(time: f64, cause: impl Into<String>) -> SimError {
        SimError { time, cause: cause.into(), violation: None }
    }

    /// The run's state diverged at `time` \[s\]: `what` says how, `worst_value` and `limit`
    /// are the violation's (see [`ViolationKind::Diverged`]).
    fn diverged(
        time: f64,
        what: String,
        point: Option<&str>,
        worst_value: f64,
        limit: f64,
    ) -> SimError {
        SimError {
            time,
            cause: format!("the state diverged: {what}"),
            violation: Some(Violation {
                kind: ViolationKind::Diverged,
                point: point.map(str::to_string),
                first_time: time,
                worst_value,
                limit,
            }),
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "simulation stopped at t = {:.6} s: {}", self.time, self.cause)
    }
}

impl std::error::Error for SimError {}

/// A support magnet and where it runs.
#[derive(Debug, Clone)]
pub struct Head {
    /// Point name in the geometry.
    pub name: String,
    /// Index of the working point in the geometry.
    pub point: usize,
    /// The rail above it.
    pub rail: Rail,
    /// Index of its kinematics among the plant's stage points.
    slot: usize,
}

/// A motor point (its gap to the reaction rail, at the support rail's height, sets the normal
/// force).
#[derive(Debug, Clone)]
struct Motor {
    point: usize,
    /// Index of its kinematics among the plant's stage points (shared with a head at the same
    /// body position).
    slot: usize,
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
enum Dynamics {
    /// A single rigid body (6 coordinates), with the points an integration stage needs
    /// selected once for the engine's `stage`.
    Rigid { engine: Box<dyn VehicleDynamics>, selection: PointSelection },
    /// A tree of bodies (6 + n coordinates), with the state and equations reused between
    /// evaluations.
    Tree {
        engine: Box<dyn MultibodyDynamics>,
        state: TreeState,
        equations: TreeEquations,
        /// The factors of M and the solution of eq. 2, reused between evaluations (boxed: the
        /// enum stays small).
        solver: Box<TreeSolver>,
    },
}

impl Dynamics {
    /// Inertial position and velocity of every point at the state whose coordinates and rates
    /// are `x[..2 * coordinates]`.
    fn point_kinematics(&mut self, x: &[f64], out: &mut [PointKinematics]) {
        match self {
            Dynamics::Rigid { engine, .. } => engine.point_kinematics(&state_of(x), out),
            Dynamics::Tree { engine, state, .. } => {
                load_tree_state(state, x);
                engine.point_kinematics(state, out);
            }
        }
    }
}

/// Solves a tree's eq. 2, M Ydd = g - k, by the L^T D L factorisation of a branched tree
/// (Featherstone, "Efficient factorization of the joint-space inertia matrix for branched
/// kinematic trees", 2005) into buffers kept between evaluations.
///
/// M\[i\]\[k\] is zero unless one of the coordinates i, k is an ancestor of the other: the
/// vehicle's six coordinates form a chain (each the parent of the next, all of them ancestors
/// of every joint coordinate), a joint's coordinate hangs on its nearest ancestor body's joint
/// coordinate, or on the vehicle's last. Eliminating the coordinates from the leaves up
/// (M = L^T D L, L unit lower triangular with M's sparsity) creates no entry that is not
/// already there: the four magnet modules of the sprung conveyor never meet, and its 10 x 10 M
/// costs a dense 6 x 6 and four rank-one updates of it. The vehicle's block is kept in
/// fixed-size arrays: loops of a length known at compile time are unrolled, where the many
/// loops of one to six entries of a general sparse factorisation cost more in their set-up
/// than in their arithmetic (callgrind: 1 112 M instructions for the sprung ride against
/// 1 019 M for a dense Cholesky, and this layout's figure in BENCHMARKS.md).
struct TreeSolver {
    /// For each joint coordinate k (6 and up), its ancestors among the joint coordinates,
    /// nearest first: `chains[starts[k - 6]..starts[k - 5]]`. The ancestors of an ancestor of k
    /// are the rest of k's chain after it, and the vehicle's six.
    chains: Vec<usize>,
    starts: Vec<usize>,
    /// M's rows of the vehicle's six coordinates, columns 0 to 5 (only j <= k of row k is
    /// stored); then L below the diagonal and D on it.
    vehicle: [[f64; VEHICLE_COORDINATES]; VEHICLE_COORDINATES],
    /// M's rows of the joint coordinates (row k - 6 for coordinate k, all n columns,
    /// row-major; only the ancestors' columns are read or written); then L and D.
    joints: Vec<f64>,
    /// 1 / D\[k\]: the divisions are done once per coordinate, off the chain of the solves.
    inverse_pivots: Vec<f64>,
    /// g - k, then Ydd \[m/s^2, rad/s^2\].
    solution: DVector<f64>,
}

/// x, y, z, alpha, beta, gamma: the coordinates every tree's Y starts with.
const VEHICLE_COORDINATES: usize = 6;

impl TreeSolver {
    /// A solver for coordinates whose parents are `parents`: `None` and then 0 to 4 for the
    /// vehicle's six, an earlier coordinate for each joint coordinate.
    fn new(parents: &[Option<usize>]) -> TreeSolver {
        let n = parents.len();
        assert!(
            n >= VEHICLE_COORDINATES
                && (0..VEHICLE_COORDINATES).all(|k| parents[k] == k.checked_sub(1)),
            "the vehicle's six coordinates come first, in a chain"
        );
        let (mut chains, mut starts) = (Vec::new(), vec![0]);
        for k in VEHICLE_COORDINATES..n {
            let mut ancestor = parents[k];
            while let Some(i) = ancestor.filter(|&i| i >= VEHICLE_COORDINATES) {
                assert!(i < k, "a coordinate's parent comes before it");
                chains.push(i);
                ancestor = parents[i];
            }
            starts.push(chains.len());
        }
        TreeSolver {
            chains,
            starts,
            vehicle: [[0.0; VEHICLE_COORDINATES]; VEHICLE_COORDINATES],
            joints: vec![0.0; (n - VEHICLE_COORDINATES) * n],
            inverse_pivots: vec![0.0; n],
            solution: DVector::zeros(n),
        }
    }

    /// The parents of a geometry's coordinates: x, y, z, alpha, beta, gamma in a chain, then
    /// each joint coordinate on the coordinate of its nearest ancestor body that has one (the
    /// vehicle's gamma if none does).
    fn of_geometry(geometry: &maglev_dynamics::Geometry) -> TreeSolver {
        let mut parents: Vec<Option<usize>> = (0..6usize).map(|k| k.checked_sub(1)).collect();
        // The coordinate carried by each body's chain to the vehicle (index 0: the vehicle).
        let mut body_coordinate = vec![5];
        for body in &geometry.bodies {
            let above = body_coordinate[body.parent];
            if body.joint.kind.has_coordinate() {
                parents.push(Some(above));
                body_coordinate.push(parents.len() - 1);
            } else {
                body_coordinate.push(above);
            }
        }
        TreeSolver::new(&parents)
    }

    /// Whether coordinate `i` is an ancestor of coordinate `k` (`i < k`): the entries of M the
    /// solver reads above the diagonal, the only ones a tree's M may have.
    fn is_ancestor(&self, i: usize, k: usize) -> bool {
        const V: usize = VEHICLE_COORDINATES;
        i < k
            && (i < V
                || k >= V && self.chains[self.starts[k - V]..self.starts[k - V + 1]].contains(&i))
    }

    /// Ydd of `equations`, or why there is none.
    fn accelerations(
        &mut self,
        equations: &TreeEquations,
    ) -> Result<&DVector<f64>, maglev_dynamics::DynamicsError> {
        use maglev_dynamics::DynamicsError;
        let n = self.inverse_pivots.len();
        let m = equations.mass_matrix.as_slice();
        let (g, k) = (equations.generalized_forces.as_slice(), equations.gyroscopic.as_slice());
        assert_eq!(m.len(), n * n, "M of the solver's size");
        // A value that is not a number in M or g - k makes a pivot or the solution one: the
        // inputs are looked at only then (`failure`), off the common path.
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let failure = |singular: bool| {
            if !finite(m) {
                DynamicsError::NonFinite("mass matrix")
            } else if !g.iter().zip(k).all(|(g, k)| (g - k).is_finite()) {
                // g or k not a number, or g - k beyond the range of doubles.
                DynamicsError::NonFinite("generalised force")
            } else if singular {
                DynamicsError::SingularMassMatrix
            } else {
                DynamicsError::NonFinite("accelerations")
            }
        };
        let x = self.solution.as_mut_slice();
        for ((x, g), k) in x.iter_mut().zip(g).zip(k) {
            *x = g - k;
        }
        const V: usize = VEHICLE_COORDINATES;
        let (vehicle, joints, inverse) =
            (&mut self.vehicle, &mut self.joints, &mut self.inverse_pivots);
        let chain = |k: usize| &self.chains[self.starts[k - V]..self.starts[k - V + 1]];
        // nalgebra stores M column-major: its column k holds M[i][k] for i <= k (the upper
        // triangle, which the engines fill), row k of the symmetric M's lower triangle.
        for (k, row) in vehicle.iter_mut().enumerate() {
            row[..=k].copy_from_slice(&m[k * n..k * n + k + 1]);
        }
        for k in V..n {
            let (row, column) = (&mut joints[(k - V) * n..(k - V + 1) * n], &m[k * n..k * n + n]);
            row[k] = column[k];
            row[..V].copy_from_slice(&column[..V]);
            for &i in chain(k) {
                row[i] = column[i];
            }
        }
        // Joint coordinates from the leaves up: every ancestor i (and its own ancestors) loses
        // row k's share, M[i][j] -= M[k][i] M[k][j] / D[k]; then L[k][i] = M[k][i] / D[k].
        for k in (V..n).rev() {
            let (above, below) = joints.split_at_mut((k - V) * n);
            let row_k = &mut below[..n];
            let pivot = row_k[k];
            if !(pivot > 0.0) {
                return Err(failure(true));
            }
            let inverse_pivot = 1.0 / pivot;
            inverse[k] = inverse_pivot;
            let ancestors = chain(k);
            for (p, &i) in ancestors.iter().enumerate() {
                let row_i = &mut above[(i - V) * n..(i - V + 1) * n];
                let share = row_k[i] * inverse_pivot;
                row_i[i] -= share * row_k[i];
                for &j in &ancestors[p + 1..] {
                    row_i[j] -= share * row_k[j];
                }
                for j in 0..V {
                    row_i[j] -= share * row_k[j];
                }
                row_k[i] = share;
            }
            let row_k: &mut [f64; V] = (&mut row_k[..V]).try_into().expect("six columns");
            for i in (0..V).rev() {
                let share = row_k[i] * inverse_pivot;
                for j in 0..=i {
                    vehicle[i][j] -= share * row_k[j];
                }
                row_k[i] = share;
            }
        }
        // The vehicle's block, dense.
        for k in (0..V).rev() {
            let pivot = vehicle[k][k];
            if !(pivot > 0.0) {
                return Err(failure(true));
            }
            let inverse_pivot = 1.0 / pivot;
            inverse[k] = inverse_pivot;
            for i in (0..k).rev() {
                let share = vehicle[k][i] * inverse_pivot;
                for j in 0..=i {
                    vehicle[i][j] -= share * vehicle[k][j];
                }
                vehicle[k][i] = share;
            }
        }
        // M = L^T D L: L^T z = b from the leaves up, D w = z, L x = w from the root down.
        for k in (V..n).rev() {
            let (row_k, xk) = (&joints[(k - V) * n..(k - V + 1) * n], x[k]);
            for &i in chain(k) {
                x[i] -= row_k[i] * xk;
            }
            for j in 0..V {
                x[j] -= row_k[j] * xk;
            }
        }
        for k in (0..V).rev() {
            let xk = x[k];
            for i in 0..k {
                x[i] -= vehicle[k][i] * xk;
            }
        }
        for k in 0..V {
            let dot: f64 = (0..k).map(|i| vehicle[k][i] * x[i]).sum();
            x[k] = x[k] * inverse[k] - dot;
        }
        for k in V..n {
            let row_k = &joints[(k - V) * n..(k - V + 1) * n];
            let dot = chain(k).iter().map(|&i| row_k[i] * x[i]).sum::<f64>()
                + (0..V).map(|j| row_k[j] * x[j]).sum::<f64>();
            x[k] = x[k] * inverse[k] - dot;
        }
        // The sum of the solution is finite only if every entry is (short of an overflow of
        // the sum, which the entry-wise look settles).
        if !x.iter().sum::<f64>().is_finite() && !finite(x) {
            return Err(failure(false));
        }
        Ok(&self.solution)
    }
}

/// Copies Y and Yd from the front of `x` into a tree state of their size.
fn load_tree_state(state: &mut TreeState, x: &[f64]) {
    let n = state.coordinates.len();
    state.coordinates.as_mut_slice().copy_from_slice(&x[..n]);
    state.rates.as_mut_slice().copy_from_slice(&x[n..2 * n]);
}

/// The continuous plant: everything between the controllers' voltages and x'.
pub struct Plant {
    dynamics: Dynamics,
    /// Number of coordinates of Y: 6, plus the joint coordinates of a tree.
    coordinates: usize,
    /// Names of the coordinates of Y beyond the vehicle's six (the bodies with a joint
    /// coordinate), for messages.
    joint_names: Vec<String>,
    /// Mass of the bodies other than the vehicle \[kg\] (0 for a single rigid body).
    body_mass: f64,
    magnet: Box<dyn MagnetModel>,
    heads: Vec<Head>,
    motors: Vec<Motor>,
    normal_force: NormalForce,
    stops: Stops,
    guideway: Guideway,
    gravity: f64,
    /// Inertial parameters of vehicle + load now.
    pub parameters: InertialParameters,
    /// Voltage held on each coil \[V\].
    pub voltages: Vec<f64>,
    /// Contact state of each head's stops.
    pub contacts: Vec<Contact>,
    /// Propulsion now.
    pub propulsion: Propulsion,
    /// Magnet evaluations outside the model's range that were clamped: one per head and plant
    /// evaluation (RK4 stage or observation; a recorded row's evaluation is also its step's
    /// first stage and counts once).
    pub clamped_evaluations: u64,
    forces: Vec<Vector3<f64>>,
    /// Kinematics of every point (for observations).
    kinematics: Vec<PointKinematics>,
    /// The points an integration stage needs: heads and motors, one per body and body
    /// position.
    stage_points: Vec<usize>,
    /// Their kinematics at the state being evaluated.
    stage_kinematics: Vec<PointKinematics>,
    head_gaps: Vec<(f64, f64)>,
    magnet_inputs: Vec<MagnetInput>,
    magnet_outputs: Vec<PlantMagnetOutput>,
    /// Gap rate and lateral-offset rate per head at the state being evaluated \[m/s\].
    head_rates: Vec<(f64, f64)>,
    /// The coordinates and rates (x\[..2 * coordinates\]) of `head_gaps`.
    gaps_state: Vec<f64>,
    gaps_valid: bool,
    /// Point kinematics at the state of `head_gaps` (the last sampled state).
    sampled_kinematics: Vec<PointKinematics>,
    observation: Observation,
    observe_dx: Vec<f64>,
    /// M, k and g of a single rigid body, reused between evaluations.
    equations: Equations,
    /// Beyond these the state has diverged.
    divergence_limits: DivergenceLimits,
}

fn state_of(x: &[f64]) -> State {
    State {
        coordinates: Vector6::from_column_slice(&x[..6]),
        rates: Vector6::from_column_slice(&x[6..12]),
    }
}

/// The error of a state `x` (of `coordinates` coordinates) at `t` whose speed, rate of the
/// angles or tilt is beyond `limits` (checked in this order), if it is.
fn beyond_bounds(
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
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).fold(0, |any, (p, q)| any | (p.to_bits() ^ q.to_bits())) == 0
}

/// What acts on the body at one state, given the kinematics of the plant's stage points:
/// the magnets (through their voltage equations, paper eq. 3, which give theta'), the stops
/// and the motors (eq. 4 and propulsion). Borrowed from the plant for one evaluation, so that
/// the engine's `stage` can call it between the kinematics and the equations.
struct Loads<'a> {
    t: f64,
    x: &'a [f64],
    /// Index of the first current linkage in `x`.
    theta: usize,
    /// Number of coordinates of Y.
    coordinates: usize,
    magnet: &'a dyn MagnetModel,
    heads: &'a [Head],
    motors: &'a [Motor],
    guideway: &'a Guideway,
    stops: &'a Stops,
    normal_force: &'a NormalForce,
    voltages: &'a [f64],
    contacts: &'a [Contact],
    /// Total propulsion force \[N\].
    propulsion: f64,
    magnet_inputs: &'a mut [MagnetInput],
    magnet_outputs: &'a mut [PlantMagnetOutput],
    head_rates: &'a mut [(f64, f64)],
    clamped_evaluations: &'a mut u64,
    /// theta' per head \[A/s\] (out).
    theta_rates: &'a mut [f64],
    /// Beyond these the state being evaluated has diverged.
    divergence_limits: &'a DivergenceLimits,
}

impl Loads<'_> {
    /// Writes the force slots of heads and motors (every other slot stays zero) and theta'.
    fn apply(
        &mut self,
        kinematics: &[PointKinematics],
        forces: &mut [Vector3<f64>],
        mut obs: Option<&mut Observation>,
    ) -> Result<(), SimError> {
        let n = self.heads.len();
        // Every per-head slice cut to n once, so that the loops index without bounds checks.
        let (inputs, rates) = (&mut self.magnet_inputs[..n], &mut self.head_rates[..n]);
        let thetas = &self.x[self.theta..self.theta + n];
        // Gaps, offsets and their rates at every head, then all magnets in one call.
        for i in 0..n {
            let head = &self.heads[i];
            let k = &kinematics[head.slot];
            let location = self.guideway.locate(head.rail, &k.position);
            let gap = location.air_gap;
            if !(gap > 0.0) {
                return Err(self.first_failure(kinematics));
            }
            inputs[i] = MagnetInput {
                current_linkage: thetas[i],
                air_gap: gap,
                lateral_offset: location.lateral_offset(),
            };
            rates[i] = (-k.velocity.z, k.velocity.dot(&location.location.foot.normal));
        }
        if self.magnet.evaluate_for_plant(inputs, self.magnet_outputs).is_err() {
            return Err(self.first_failure(kinematics));
        }
        let (turns, resistance) = (self.magnet.turns(), self.magnet.resistance());
        let outputs = &self.magnet_outputs[..n];
        let (voltages, contacts) = (&self.voltages[..n], &self.contacts[..n]);
        let theta_rates = &mut self.theta_rates[..n];
        for i in 0..n {
            let (head, input, m) = (&self.heads[i], &inputs[i], &outputs[i]);
            let (gap_rate, eps_rate) = rates[i];
            if m.clamped {
                *self.clamped_evaluations += 1;
            }
            if !(m.dflux_dcurrent_linkage > 0.0) {
                return Err(self.first_failure(kinematics));
            }
            // Voltage equation (paper eq. 3) solved for theta'.
            theta_rates[i] = (voltages[i]
                - resistance * input.current_linkage / turns
                - m.dflux_dair_gap * gap_rate
                - m.dflux_dlateral_offset * eps_rate)
                / m.dflux_dcurrent_linkage;
            let stop = self.stops.force(contacts[i], input.air_gap, gap_rate);
            forces[head.point] = Vector3::new(0.0, m.guidance_force, m.lift_force + stop);
            if let Some(o) = obs.as_deref_mut() {
                o.air_gap[i] = input.air_gap;
                o.lateral_offset[i] = input.lateral_offset;
                o.lift_force[i] = m.lift_force;
                o.guidance_force[i] = m.guidance_force;
                o.stop_force[i] = stop;
            }
        }
        let share =
            if self.motors.is_empty() { 0.0 } else { self.propulsion / self.motors.len() as f64 };
        for motor in self.motors {
            let gap = self.guideway.air_gap(&kinematics[motor.slot].position);
            forces[motor.point] = Vector3::new(share, 0.0, self.normal_force.force(gap));
        }
        Ok(())
    }

    /// The error of an evaluation that failed, as a head-by-head evaluation finds it: for
    /// each head in order its air gap, its magnet, its dpsi/dtheta. (The fast path checks all
    /// gaps, then evaluates all magnets, then checks all dpsi/dtheta; when several heads fail
    /// at once this names the same head and cause as the order of the equations would.)
    ///
    /// A state beyond the bounds of [`DivergenceLimits`] (an integration stage of a step that
    /// blows up) has diverged, whatever its heads do.
    #[cold]
    fn first_failure(&self, kinematics: &[PointKinematics]) -> SimError {
        let t = self.t;
        if let Some(e) = beyond_bounds(t, self.x, self.coordinates, self.divergence_limits) {
            return e;
        }
        for (i, head) in self.heads.iter().enumerate() {
            let k = &kinematics[head.slot];
            let location = self.guideway.locate(head.rail, &k.position);
            let gap = location.air_gap;
            if gap.is_nan() {
                // Only a state (or an engine's kinematics) that is not a number gives one.
                return SimError::diverged(
                    t,
                    format!("the air gap of support magnet `{}` is not a number", head.name),
                    Some(&head.name),
                    gap,
                    f64::MAX,
                );
            }
            if !(gap > 0.0) {
                return SimError::new(
                    t,
                    format!("support magnet `{}` touches the rail (air gap {gap:e} m)", head.name),
                );
            }
            let input = MagnetInput {
                current_linkage: self.x[self.theta + i],
                air_gap: gap,
                lateral_offset: location.lateral_offset(),
            };
            let mut output = [PlantMagnetOutput::default()];
            if let Err((_, e)) = self.magnet.evaluate_for_plant(&[input], &mut output) {
                return SimError::new(
                    t,
                    format!("support magnet `{}` left its model's valid range: {e}", head.name),
                );
            }
            if !(output[0].dflux_dcurrent_linkage > 0.0) {
                return SimError::new(
                    t,
                    format!(
                        "support magnet `{}`: dpsi/dtheta = {} is not positive (singular voltage \
                         equation)",
                        head.name, output[0].dflux_dcurrent_linkage
                    ),
                );
            }
        }
        SimError::new(t, "a support magnet failed without a reason")
    }
}

impl Plant {
    /// Number of heads (support magnets).
    pub fn heads(&self) -> &[Head] {
        &self.heads
    }

    /// Dimension of the continuous state.
    pub fn dimension(&self) -> usize {
        self.theta() + self.heads.len() + 1
    }

    /// Index of the first current linkage in the continuous state: 2 (6 + n), after Y and Yd.
    pub fn theta(&self) -> usize {
        2 * self.coordinates
    }

    /// Number of coordinates of Y: 6, plus one per joint coordinate of a multibody geometry.
    pub fn coordinate_count(&self) -> usize {
        self.coordinates
    }

    /// The single-body dynamics engine in use (none for a multibody geometry).
    pub fn engine(&self) -> Option<&dyn VehicleDynamics> {
        match &self.dynamics {
            Dynamics::Rigid { engine, .. } => Some(engine.as_ref()),
            Dynamics::Tree { .. } => None,
        }
    }

    /// The tree dynamics engine in use (none for a single rigid body).
    pub fn tree_engine(&self) -> Option<&dyn MultibodyDynamics> {
        match &self.dynamics {
            Dynamics::Rigid { .. } => None,
            Dynamics::Tree { engine, .. } => Some(engine.as_ref()),
        }
    }

    /// x' = f(t, x); fills `obs` if given.
    fn evaluate(
        &mut self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        mut obs: Option<&mut Observation>,
    ) -> Result<(), SimError> {
        let nc = self.coordinates;
        let theta = 2 * nc;
        let vehicle_angles = Vector6::from_column_slice(&x[..6]);
        let n = self.heads.len();
        // The forward axis costs two sin/cos: only the speed controller and the observation
        // use the speed (a constant-force phase ends by a state event, `needs_switch`).
        let needs_speed = obs.is_some() || self.propulsion.depends_on_speed();
        let forward = if needs_speed {
            maglev_dynamics::forward_axis(&vehicle_angles)
        } else {
            Vector3::zeros()
        };
        let speed = forward.dot(&Vector3::new(x[nc], x[nc + 1], x[nc + 2]));
        let propulsion = self.propulsion.force(speed, x[theta + n]);
        if let Some(o) = obs.as_deref_mut() {
            for v in [
                &mut o.air_gap,
                &mut o.lateral_offset,
                &mut o.lift_force,
                &mut o.guidance_force,
                &mut o.stop_force,
            ] {
                v.resize(n, 0.0);
            }
        }
        let (state_derivative, theta_rates) = dx.split_at_mut(theta);
        let mut loads = Loads {
            t,
            x,
            theta,
            coordinates: nc,
            magnet: self.magnet.as_ref(),
            heads: &self.heads,
            motors: &self.motors,
            guideway: &self.guideway,
            stops: &self.stops,
            normal_force: &self.normal_force,
            voltages: &self.voltages,
            contacts: &self.contacts,
            propulsion,
            magnet_inputs: &mut self.magnet_inputs,
            magnet_outputs: &mut self.magnet_outputs,
            head_rates: &mut self.head_rates,
            clamped_evaluations: &mut self.clamped_evaluations,
            theta_rates: &mut theta_rates[..n],
            divergence_limits: &self.divergence_limits,
        };
        let sampled = self.gaps_valid && same_bits(&self.gaps_state, &x[..theta]);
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
        match &mut self.dynamics {
            Dynamics::Rigid { engine, selection } => {
                let equations = &mut self.equations;
                let state = state_of(x);
                if sampled || obs.is_some() {
                    if sampled {
                        // The first stage of a step is at the state the last sample looked at.
                        self.kinematics.copy_from_slice(&self.sampled_kinematics);
                    } else {
                        engine.point_kinematics(&state, &mut self.kinematics);
                    }
                    for (k, &p) in self.stage_kinematics.iter_mut().zip(selection.points()) {
                        *k = self.kinematics[p];
                    }
                    loads.apply(&self.stage_kinematics, &mut self.forces, obs.as_deref_mut())?;
                    // What the trait's `accelerations` does, into an `Equations` kept in the
                    // plant.
                    engine.equations(
                        &self.parameters,
                        &state,
                        &self.forces,
                        self.gravity,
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
                        &self.parameters,
                        &state,
                        selection,
                        &mut self.stage_kinematics,
                        &mut self.forces,
                        &mut apply,
                        self.gravity,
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
            Dynamics::Tree { engine, state, equations, solver } => {
                load_tree_state(state, x);
                if sampled || obs.is_some() {
                    if sampled {
                        self.kinematics.copy_from_slice(&self.sampled_kinematics);
                    } else {
                        engine.point_kinematics(state, &mut self.kinematics);
                    }
                    for (k, &p) in self.stage_kinematics.iter_mut().zip(&self.stage_points) {
                        *k = self.kinematics[p];
                    }
                } else {
                    // Between samples only the heads and motors are needed.
                    engine.selected_point_kinematics(
                        state,
                        &self.stage_points,
                        &mut self.stage_kinematics,
                    );
                }
                loads.apply(&self.stage_kinematics, &mut self.forces, obs.as_deref_mut())?;
                engine.equations(&self.parameters, state, &self.forces, self.gravity, equations);
                let ydd = solver.accelerations(equations).map_err(engine_error)?;
                state_derivative[..nc].copy_from_slice(&x[nc..theta]);
                state_derivative[nc..theta].copy_from_slice(ydd.as_slice());
                forward_acceleration = Vector3::new(ydd[0], ydd[1], ydd[2]);
                vertical_acceleration = ydd[2];
            }
        }
        dx[theta + n] = match self.propulsion {
            Propulsion::SpeedControl(c) => c.speed - speed,
            _ => 0.0,
        };
        // A rate that is not a number would make the next state one (and a recorded row's
        // acceleration one): the state diverges here. The accelerations were checked by
        // `accelerations`, x' is the state's own rates and the integral's rate is finite with
        // them: the current linkages' rates are left. Their sum is finite only if each is
        // (short of an overflow of the sum, which the entry-wise look settles).
        let theta_rates = &dx[theta..theta + n];
        if !theta_rates.iter().sum::<f64>().is_finite()
            && theta_rates.iter().any(|v| !v.is_finite())
        {
            return Err(self.rate_not_finite(t, dx));
        }
        if let Some(o) = obs {
            o.speed = speed;
            o.acceleration = forward.dot(&forward_acceleration);
            o.vertical_acceleration = vertical_acceleration;
            o.propulsion_force = propulsion;
            o.mass_centre = Vector3::new(x[0], x[1], x[2])
                + maglev_dynamics::rotation(&vehicle_angles) * self.parameters.mass_centre();
            o.points.clear();
            o.points.extend(self.kinematics.iter().map(|k| k.position));
        }
        Ok(())
    }

    /// What component `i` of the continuous state is, and the head it belongs to, if one.
    fn component(&self, i: usize) -> (String, Option<&str>) {
        const NAMES: [&str; 6] = ["x", "y", "z", "alpha", "beta", "gamma"];
        let nc = self.coordinates;
        let coordinate = |c: usize| match NAMES.get(c) {
            Some(name) => name.to_string(),
            None => format!("joint.{}", self.joint_names[c - 6]),
        };
        match i {
            _ if i < nc => (format!("`{}`", coordinate(i)), None),
            _ if i < 2 * nc => (format!("`{}'`", coordinate(i - nc)), None),
            _ => match self.heads.get(i - 2 * nc) {
                Some(h) => (format!("the current linkage of `{}`", h.name), Some(h.name.as_str())),
                None => ("the speed controller's integral".to_string(), None),
            },
        }
    }

    /// The name of component `i` of the continuous state: `x`, ..., `gamma`, `joint.NAME`,
    /// `x'`, ..., `gamma'`, `joint_rate.NAME`, `current_linkage.NAME`, `speed_integral`.
    pub(crate) fn state_name(&self, i: usize) -> String {
        const NAMES: [&str; 6] = ["x", "y", "z", "alpha", "beta", "gamma"];
        let nc = self.coordinates;
        match i {
            _ if i < 6 => NAMES[i].to_string(),
            _ if i < nc => format!("joint.{}", self.joint_names[i - 6]),
            _ if i < nc + 6 => format!("{}'", NAMES[i - nc]),
            _ if i < 2 * nc => format!("joint_rate.{}", self.joint_names[i - nc - 6]),
            _ => match self.heads.get(i - 2 * nc) {
                Some(h) => format!("current_linkage.{}", h.name),
                None => "speed_integral".to_string(),
            },
        }
    }

    /// Forgets the state the last sample's kinematics were computed at.
    pub(crate) fn forget_sampled_state(&mut self) {
        self.gaps_valid = false;
    }

    /// The force on every point of the geometry, in its body's axes, at the state of the last
    /// evaluation \[N\].
    pub(crate) fn point_forces(&self) -> &[Vector3<f64>] {
        &self.forces
    }

    /// The acceleration of gravity g0 \[m/s^2\].
    pub(crate) fn gravity(&self) -> f64 {
        self.gravity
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

    /// The air gap of every head at state `x` \[m\].
    pub(crate) fn air_gaps_at(&mut self, x: &[f64]) -> Vec<f64> {
        self.gaps_valid = false;
        let gaps = self.gaps(x).iter().map(|g| g.0).collect();
        self.gaps_valid = false;
        gaps
    }

    /// The error of an evaluation whose rates `dx` are not all finite.
    #[cold]
    fn rate_not_finite(&self, t: f64, dx: &[f64]) -> SimError {
        let i = dx.iter().position(|v| !v.is_finite()).unwrap_or(0);
        let (what, point) = self.component(i);
        let what = format!("the rate of {what} is {} (not finite)", Num(dx[i]));
        SimError::diverged(t, what, point, dx[i], f64::MAX)
    }

    /// The first way in which the state `x` at `t` has diverged (see [`DivergenceLimits`] for
    /// the checks and their order), if it has.
    fn diverged(&self, t: f64, x: &[f64]) -> Option<SimError> {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let (what, point) = self.component(i);
            let what = format!("{what} is {} (not finite)", Num(x[i]));
            return Some(SimError::diverged(t, what, point, x[i], f64::MAX));
        }
        beyond_bounds(t, x, self.coordinates, &self.divergence_limits)
    }

    /// Signals at a state (x' is computed and discarded).
    pub fn observe(&mut self, t: f64, x: &[f64]) -> Result<Observation, SimError> {
        let mut dx = vec![0.0; x.len()];
        let mut obs = Observation::default();
        self.evaluate(t, x, &mut dx, Some(&mut obs))?;
        Ok(obs)
    }

    /// Like [`Plant::observe`], into `self.observation` (buffers kept between recorded rows).
    fn observe_buffered(&mut self, t: f64, x: &[f64]) -> Result<(), SimError> {
        let mut dx = std::mem::take(&mut self.observe_dx);
        let mut obs = std::mem::take(&mut self.observation);
        dx.resize(x.len(), 0.0);
        let result = self.evaluate(t, x, &mut dx, Some(&mut obs));
        self.observe_dx = dx;
        self.observation = obs;
        result
    }

    /// Gap and gap rate of every head at a state, into `self.head_gaps`. The result is kept
    /// for the state it was computed at: the end-of-step event check and the next controller
    /// sample look at the same state.
    fn update_gaps(&mut self, x: &[f64]) {
        let theta = 2 * self.coordinates;
        if self.gaps_valid && same_bits(&self.gaps_state, &x[..theta]) {
            return;
        }
        self.dynamics.point_kinematics(x, &mut self.sampled_kinematics);
        self.head_gaps.clear();
        for h in &self.heads {
            let k = self.sampled_kinematics[h.point];
            self.head_gaps.push((self.guideway.air_gap(&k.position), -k.velocity.z));
        }
        self.gaps_state.clear();
        self.gaps_state.extend_from_slice(&x[..theta]);
        self.gaps_valid = true;
    }

    /// Gap and gap rate of every head at a state.
    fn gaps(&mut self, x: &[f64]) -> &[(f64, f64)] {
        self.update_gaps(x);
        &self.head_gaps
    }

    /// The forward speed of O at state `x` \[m/s\].
    fn speed(&self, x: &[f64]) -> f64 {
        let y = Vector6::from_column_slice(&x[..6]);
        let nc = self.coordinates;
        maglev_dynamics::forward_axis(&y).dot(&Vector3::new(x[nc], x[nc + 1], x[nc + 2]))
    }

    /// True if some discrete state is wrong for x: a stop contact begins or ends, or a
    /// constant-force phase reached its speed.
    fn needs_switch(&mut self, x: &[f64]) -> bool {
        self.update_gaps(x);
        let contact_change = self
            .head_gaps
            .iter()
            .zip(&self.contacts)
            .any(|(&(g, r), &c)| self.stops.changes(c, g, r));
        // Only a constant-force phase has an end guard: the speed only for it.
        let drive_end = matches!(self.propulsion, Propulsion::ConstantForce { .. })
            && self.propulsion.end_guard(self.speed(x)).is_some_and(|g| g >= 0.0);
        contact_change || drive_end
    }

    /// Applies the discrete switches that x calls for.
    fn switch(&mut self, x: &[f64]) {
        self.update_gaps(x);
        for (c, &(g, r)) in self.contacts.iter_mut().zip(&self.head_gaps) {
            *c = self.stops.next_contact(*c, g, r);
        }
        if self.propulsion.end_guard(self.speed(x)).is_some_and(|g| g >= 0.0) {
            self.propulsion = Propulsion::Off;
        }
    }
}

impl System for Plant {
    type Error = SimError;
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        self.evaluate(t, x, dx, None)
    }
}

/// Engine name of runs on a caller-supplied engine ([`Simulation::with_engine`]).
pub const CUSTOM_ENGINE: &str = "custom";

/// Builds the dynamics engine a scenario asks for; returns it with its name (`generated`,
/// `tape` or `reference`).
pub fn engine_for(scenario: &Scenario) -> Result<(Box<dyn VehicleDynamics>, &'static str), String> {
    let g = &scenario.geometry;
    let file = scenario.geometry_file.display();
    let tape = || -> Result<Box<dyn VehicleDynamics>, String> {
        Ok(Box::new(TapeDynamics::new(g).map_err(|e| e.to_string())?))
    };
    match scenario.engine {
        Some(Engine::Generated) => {
            maglev_dynamics::generated_engine(g).map(|e| (e, "generated")).ok_or_else(|| {
                format!(
                    "{file}: engine \"generated\" was requested but code was generated only for \
                 {:?}; use \"tape\"",
                    maglev_dynamics::GENERATED_GEOMETRIES
                )
            })
        }
        None => match maglev_dynamics::generated_engine(g) {
            Some(e) => Ok((e, "generated")),
            None => Ok((tape()?, "tape")),
        },
        Some(Engine::Tape) => Ok((tape()?, "tape")),
        Some(Engine::Reference) => Ok((Box::new(ReferenceDynamics::new(g)), "reference")),
    }
}

/// Builds the tree dynamics engine a scenario with a multibody geometry asks for; returns it
/// with its name, as [`engine_for`] does for a single body: the code generated at build time
/// when it was generated from exactly this geometry (`generated`, also the default), otherwise
/// the tape engine ([`TreeTape`], `tape`), or the hand-written recursive engine
/// ([`TreeDynamics`], `reference`).
pub fn tree_engine_for(
    scenario: &Scenario,
) -> Result<(Box<dyn MultibodyDynamics>, &'static str), String> {
    let g = &scenario.geometry;
    let tape = || -> Result<Box<dyn MultibodyDynamics>, String> {
        Ok(Box::new(TreeTape::new(g).map_err(|e| e.to_string())?))
    };
    match scenario.engine {
        Some(Engine::Generated) => {
            maglev_dynamics::generated_tree_engine(g).map(|e| (e, "generated")).ok_or_else(|| {
                format!(
                    "{}: field `engine`: \"generated\" was requested but code was generated only \
                     for {:?}; use \"tape\"",
                    scenario.file.display(),
                    maglev_dynamics::GENERATED_GEOMETRIES
                )
            })
        }
        None => match maglev_dynamics::generated_tree_engine(g) {
            Some(e) => Ok((e, "generated")),
            None => Ok((tape()?, "tape")),
        },
        Some(Engine::Tape) => Ok((tape()?, "tape")),
        Some(Engine::Reference) => Ok((Box::new(TreeDynamics::new(g)), "reference")),
    }
}

/// The controller design for a scenario's magnet, mass (every body and the initial load,
/// shared by the heads; for magnets on modules on a suspension, the module's two-mass plant,
/// see `design_for`) and set point, with its sampled closed loop checked
/// ([`ControllerDesign::check_sampled_loop`]): poles that the controller, at its sample rate
/// with its one-sample delay, DT1 velocity estimate and set-point filter, cannot realise
/// because the sampled loop is unstable are refused, naming the field `controller.poles`, the
/// eigenvalues outside the unit circle and the slower poles that would do. [`run`] refuses
/// such a scenario in the same words before it simulates.
pub fn controller_design(scenario: &Scenario) -> Result<ControllerDesign, String> {
    design_for(scenario, scenario.magnet.model().as_ref())
}

/// [`controller_design`] with the scenario's magnet model already built.
///
/// For a multibody geometry whose support magnets each sit on a module of its own, hung from
/// the vehicle by a vertical prismatic joint with a spring (all alike), every head's controller
/// is designed on the two-mass plant of its module and its share of the rest
/// ([`module_suspension`], [`maglev_plant::design_with_suspension`]): the requested poles are
/// assigned exactly there, and the carriage's bounce on the springs falls where the gains put
/// it. Any other multibody geometry is designed as a rigid vehicle on each head's share of the
/// whole mass. Either way `maglev design` checks the loop of all heads on the whole vehicle.
fn design_for(scenario: &Scenario, magnet: &dyn MagnetModel) -> Result<ControllerDesign, String> {
    let heads =
        scenario.geometry.points.iter().filter(|p| p.kind == PointKind::SupportMagnet).count();
    let load = scenario.start.load.map_or(0.0, |l| l.mass);
    let plant = PlantParameters {
        mass: (total_mass(&scenario.geometry) + load) / heads as f64,
        gravity: scenario.gravity,
        normal_force_slope: scenario.normal_force.design_slope(),
        normal_force_gap: scenario.normal_force.reference_gap,
    };
    let spec = DesignSpec {
        set_point: scenario.controller.set_point,
        poles: scenario.controller.poles.clone(),
        integral_time: scenario.controller.integral_time,
    };
    // DesignError's message starts with "controller design: ".
    let suspension = module_suspension(&scenario.geometry, load);
    let designed = match &suspension {
        Some(s) => design_with_suspension(magnet, &plant, &spec, s),
        None => design(magnet, &plant, &spec),
    };
    let mut d = designed.map_err(|e| e.to_string())?;
    // With a suspension the carriage's bounce is in each head's loop: say so.
    let plant_note = suspension.map_or_else(String::new, |s| {
        format!(
            "; each head's plant is its magnet's {} kg module on its spring-damper ({} N/m, {} N s/m) \
             under {} kg of the carriage, whose bounce is in this loop (more damping steadies it)",
            Num(s.module_mass),
            Num(s.stiffness),
            Num(s.damping),
            Num(s.carried_mass)
        )
    });
    match d.check_sampled_loop(&scenario.controller) {
        Ok(_) => Ok(d),
        Err(e @ SampledLoopError::Unstable { .. }) => {
            Err(format!("field `controller.poles`: {e}{plant_note}"))
        }
        Err(e) => Err(format!("field `controller.sample_frequency`: {e}")),
    }
}

/// The two-mass plant of every head of `geometry` with a load of `load` \[kg\] on the vehicle,
/// if every support magnet sits on a module of its own that hangs from the vehicle by a
/// prismatic joint along the vehicle's z axis with a spring, carries no other body, and all
/// modules are alike (mass, stiffness, damping), and every motor is on one of them (the
/// design puts the motor's normal force on the module): the module's mass, and the vehicle's
/// and the load's shares of the rest.
pub fn module_suspension(geometry: &maglev_geometry::Geometry, load: f64) -> Option<Suspension> {
    let magnets: Vec<usize> = (0..geometry.points.len())
        .filter(|&p| geometry.points[p].kind == PointKind::SupportMagnet)
        .collect();
    let modules: Vec<usize> = magnets.iter().map(|&p| geometry.point_body(p)).collect();
    let distinct = modules.iter().collect::<std::collections::BTreeSet<_>>().len();
    if magnets.is_empty() || distinct != modules.len() || modules.contains(&0) {
        return None;
    }
    let motors_on_modules = (0..geometry.points.len())
        .filter(|&p| geometry.points[p].kind == PointKind::Motor)
        .all(|p| modules.contains(&geometry.point_body(p)));
    if !motors_on_modules {
        return None;
    }
    let module = |b: usize| &geometry.bodies[b - 1];
    let vertical = |axis: [f64; 3]| axis[2].abs() >= 1.0 - 1e-9;
    let carries_another = |b: usize| geometry.bodies.iter().any(|c| c.parent == b);
    let first = module(modules[0]);
    let alike = modules.iter().all(|&b| {
        let m = module(b);
        m.parent == 0
            && m.joint.kind == maglev_geometry::JointKind::Prismatic
            && vertical(m.joint.axis)
            && m.joint.stiffness > 0.0
            && !carries_another(b)
            && (m.mass, m.joint.stiffness, m.joint.damping)
                == (first.mass, first.joint.stiffness, first.joint.damping)
    });
    let heads = magnets.len() as f64;
    let carried = (total_mass(geometry) + load - heads * first.mass) / heads;
    (alike && carried > 0.0).then_some(Suspension {
        module_mass: first.mass,
        carried_mass: carried,
        stiffness: first.joint.stiffness,
        damping: first.joint.damping,
    })
}

/// The mass of a geometry's bodies, the vehicle's and every other's \[kg\] (the vehicle's
/// alone, exactly, for a geometry without bodies).
fn total_mass(geometry: &maglev_geometry::Geometry) -> f64 {
    geometry.bodies.iter().fold(geometry.mass, |m, b| m + b.mass)
}

/// A simulation in progress.
pub struct Simulation {
    /// The plant.
    pub plant: Plant,
    /// One controller per head.
    pub controllers: Vec<LevitationController>,
    /// The design the controllers run.
    pub design: ControllerDesign,
    /// Continuous state.
    pub x: Vec<f64>,
    /// Time \[s\].
    pub time: f64,
    base_parameters: InertialParameters,
    sample_period: f64,
    integration: Integration,
    workspace: Rk4Workspace,
    x0: Vec<f64>,
    /// Number of located state events (contact changes, drive-phase ends).
    pub state_events: usize,
    /// Name of the dynamics engine (`generated`, `tape`, `reference`, or [`CUSTOM_ENGINE`]
    /// for a caller-supplied one).
    pub engine_name: &'static str,
    /// The position encoder (paper III.E), if the geometry has light barriers.
    pub encoder: Option<Encoder>,
    /// Geometry indices of the light barriers, in encoder order.
    barrier_points: Vec<usize>,
    barrier_positions: Vec<Vector3<f64>>,
    barrier_velocities: Vec<Vector3<f64>>,
    /// The row being recorded (kept so that a row needs no allocation).
    row_buffer: Vec<f64>,
    /// Centre-line position of O at the start, and the mean centre-line equivalent of the
    /// barriers' homed arc lengths.
    encoder_home: (f64, f64),
    /// True for a multibody geometry: the rows end with the vertical acceleration and the
    /// joint coordinates and rates.
    multibody_columns: bool,
    /// Every point's position in the vehicle's frame at zero joint coordinates \[m\].
    point_positions: Vec<[f64; 3]>,
}

/// Checks that an engine was built for a scenario's geometry: the same points (names, kinds
/// and positions, in the same order), so that forces and kinematics are indexed alike. Mass
/// and inertia are run-time inputs (taken from the scenario's geometry) and are not compared.
/// The error names the scenario's geometry file, the engine and the first difference.
pub fn check_engine(scenario: &Scenario, engine: &dyn VehicleDynamics) -> Result<(), String> {
    if scenario.geometry.is_multibody() {
        return Err(format!(
            "the dynamics engine `{}` is a single rigid body, but the geometry `{}` of {} has \
             bodies besides the vehicle; use a tree engine (`Simulation::with_tree_engine`)",
            engine.name(),
            scenario.geometry.name,
            scenario.geometry_file.display()
        ));
    }
    check_points(scenario, engine.name(), engine.points())
}

/// As [`check_engine`], for a tree engine: the same points, each on the same body, and the
/// same number of coordinates as the scenario's geometry (a geometry without bodies has 6).
pub fn check_tree_engine(
    scenario: &Scenario,
    engine: &dyn MultibodyDynamics,
) -> Result<(), String> {
    check_points(scenario, engine.name(), engine.points())?;
    let g = &scenario.geometry;
    let what = format!(
        "the dynamics engine `{}` does not fit the geometry `{}` of {}",
        engine.name(),
        g.name,
        scenario.geometry_file.display()
    );
    if engine.coordinate_count() != g.coordinate_count() {
        return Err(format!(
            "{what}: the geometry has {} coordinates, the engine {}",
            g.coordinate_count(),
            engine.coordinate_count()
        ));
    }
    let bodies = engine.point_bodies();
    for (i, p) in g.points.iter().enumerate() {
        if bodies.get(i).copied() != Some(g.point_body(i)) {
            return Err(format!(
                "{what}: point `{}` is on body {} in the geometry but on body {:?} in the engine",
                p.name,
                g.point_body(i),
                bodies.get(i)
            ));
        }
    }
    // The plant's solver reads only the entries of M between a coordinate and its ancestors
    // in the geometry's tree: an engine of another tree would have others.
    let n = g.coordinate_count();
    let solver = TreeSolver::of_geometry(g);
    let mut state = TreeState::zeros(n);
    for i in 0..n {
        state.coordinates[i] = 0.05 * (1.0 + i as f64).sin();
        state.rates[i] = 0.1 * (2.0 + i as f64).cos();
    }
    let parameters = InertialParameters::of_geometry(g);
    let forces = vec![Vector3::zeros(); g.points.len()];
    let m = engine.evaluate(&parameters, &state, &forces, scenario.gravity).mass_matrix;
    let largest = m.amax();
    for k in 0..n {
        for i in 0..k {
            if !solver.is_ancestor(i, k) && !(m[(i, k)].abs() <= 1e-12 * largest) {
                return Err(format!(
                    "{what}: its mass matrix couples coordinates {i} and {k} ({}), which the \
                     geometry's tree does not (neither is an ancestor of the other)",
                    Num(m[(i, k)])
                ));
            }
        }
    }
    Ok(())
}

/// The points of an engine called `name` against the scenario geometry's (see
/// [`check_engine`]).
fn check_points(
    scenario: &Scenario,
    name: &str,
    actual: &[maglev_dynamics::Point],
) -> Result<(), String> {
    let expected = &scenario.geometry.points;
    let what = || {
        format!(
            "the dynamics engine `{}` does not fit the geometry `{}` of {}",
            name,
            scenario.geometry.name,
            scenario.geometry_file.display()
        )
    };
    for (i, (e, a)) in expected.iter().zip(actual).enumerate() {
        if e.name != a.name {
            return Err(format!(
                "{}: point {i} is `{}` in the geometry but `{}` in the engine",
                what(),
                e.name,
                a.name
            ));
        }
        if e.kind != a.kind {
            return Err(format!(
                "{}: point `{}` is a {:?} in the geometry but a {:?} in the engine",
                what(),
                e.name,
                e.kind,
                a.kind
            ));
        }
        if e.position != a.position {
            return Err(format!(
                "{}: point `{}` is at {:?} in the geometry but at {:?} in the engine",
                what(),
                e.name,
                e.position,
                a.position
            ));
        }
    }
    if expected.len() != actual.len() {
        let extra = |longer: &[maglev_dynamics::Point]| {
            longer[expected.len().min(actual.len())..]
                .iter()
                .map(|p| format!("`{}`", p.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        return Err(if expected.len() > actual.len() {
            format!(
                "{}: the geometry has {} points, the engine {}; the engine lacks {}",
                what(),
                expected.len(),
                actual.len(),
                extra(expected)
            )
        } else {
            format!(
                "{}: the geometry has {} points, the engine {}; the geometry lacks {}",
                what(),
                expected.len(),
                actual.len(),
                extra(actual)
            )
        });
    }
    Ok(())
}

/// The engine a simulation is set up with.
enum DynamicsChoice {
    Rigid(Box<dyn VehicleDynamics>),
    Tree(Box<dyn MultibodyDynamics>),
}

impl Simulation {
    /// Sets up a scenario's plant, controllers and initial state, with the engine the
    /// scenario asks for ([`engine_for`]).
    pub fn new(scenario: &Scenario) -> Result<Simulation, String> {
        if scenario.geometry.is_multibody() {
            let (engine, engine_name) = tree_engine_for(scenario)?;
            return Self::setup(scenario, DynamicsChoice::Tree(engine), engine_name);
        }
        let (engine, engine_name) = engine_for(scenario)?;
        Self::setup(scenario, DynamicsChoice::Rigid(engine), engine_name)
    }

    /// As [`Simulation::new`], but the rigid body runs on `engine`, e.g. dynamics that another
    /// crate generated at build time for its own geometry (`codegen::generate_vehicle`). The scenario's
    /// `engine` field is ignored; the engine's points must equal the scenario geometry's
    /// ([`check_engine`]), mass and inertia come from the scenario's geometry. The run reports
    /// the engine as `custom`.
    pub fn with_engine(
        scenario: &Scenario,
        engine: Box<dyn VehicleDynamics>,
    ) -> Result<Simulation, String> {
        check_engine(scenario, engine.as_ref())?;
        Self::setup(scenario, DynamicsChoice::Rigid(engine), CUSTOM_ENGINE)
    }

    /// As [`Simulation::new`], but the vehicle runs on the tree engine `engine` (the code
    /// generated for a multibody geometry, the tape engine for trees, or [`TreeDynamics`]),
    /// whose points, their bodies and the coordinates must equal the scenario geometry's
    /// ([`check_tree_engine`]). A geometry without bodies runs through the same multibody
    /// path with 6 coordinates (and records the columns of a single body). The run reports the
    /// engine as `custom`.
    pub fn with_tree_engine(
        scenario: &Scenario,
        engine: Box<dyn MultibodyDynamics>,
    ) -> Result<Simulation, String> {
        check_tree_engine(scenario, engine.as_ref())?;
        Self::setup(scenario, DynamicsChoice::Tree(engine), CUSTOM_ENGINE)
    }

    fn setup(
        scenario: &Scenario,
        engine: DynamicsChoice,
        engine_name: &'static str,
    ) -> Result<Simulation, String> {
        // Building a table magnet computes its spline coefficients: once for design and run.
        let magnet = scenario.magnet.model();
        let design = design_for(scenario, magnet.as_ref())?;
        // The plant's magnets carry the scenario's model errors; the design above does not.
        let magnet: Box<dyn maglev_plant::MagnetModel> = if scenario.magnet_errors.is_none() {
            magnet
        } else {
            Box::new(maglev_plant::ScaledMagnet::new(magnet, scenario.magnet_errors))
        };
        let g = &scenario.geometry;
        // Where every point is in the vehicle's frame with every joint coordinate zero (a
        // point on another body has its position in that body's frame in the geometry): which
        // rail a head or light barrier runs under, and the recorded points' body positions.
        let point_positions: Vec<[f64; 3]> = match &engine {
            DynamicsChoice::Rigid(_) => g.points.iter().map(|p| p.position).collect(),
            DynamicsChoice::Tree(engine) => {
                let mut k = vec![PointKinematics::default(); g.points.len()];
                engine.point_kinematics(&TreeState::zeros(g.coordinate_count()), &mut k);
                k.iter().map(|k| k.position.into()).collect()
            }
        };
        let rail_of =
            |i: usize| if point_positions[i][1] >= 0.0 { Rail::Outer } else { Rail::Inner };
        let mut heads: Vec<Head> = g
            .points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::SupportMagnet)
            .map(|(i, p)| Head { name: p.name.clone(), point: i, rail: rail_of(i), slot: 0 })
            .collect();
        let mut motors: Vec<Motor> = g
            .points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::Motor)
            .map(|(i, _)| Motor { point: i, slot: 0 })
            .collect();
        // The stage points: every head, and every motor not at a head's body and body position
        // (the conveyor's motors sit at its magnets).
        let mut stage_points: Vec<usize> = Vec::new();
        let mut slot_of = |point: usize| {
            let at = (g.point_body(point), g.points[point].position);
            match stage_points.iter().position(|&q| (g.point_body(q), g.points[q].position) == at) {
                Some(slot) => slot,
                None => {
                    stage_points.push(point);
                    stage_points.len() - 1
                }
            }
        };
        for h in &mut heads {
            h.slot = slot_of(h.point);
        }
        for m in &mut motors {
            m.slot = slot_of(m.point);
        }
        let coordinates = g.coordinate_count();
        let dynamics = match engine {
            DynamicsChoice::Rigid(engine) => {
                Dynamics::Rigid { selection: engine.select_points(&stage_points), engine }
            }
            DynamicsChoice::Tree(engine) => Dynamics::Tree {
                engine,
                state: TreeState::zeros(coordinates),
                equations: TreeEquations::zeros(coordinates),
                solver: Box::new(TreeSolver::of_geometry(g)),
            },
        };
        let joint_names: Vec<String> = g
            .bodies
            .iter()
            .filter(|b| b.joint.kind.has_coordinate())
            .map(|b| b.name.clone())
            .collect();
        let base_parameters = InertialParameters::of_geometry(g);
        let parameters = match &scenario.start.load {
            Some(l) => base_parameters.with_load(l),
            None => base_parameters,
        };
        let n = heads.len();
        let mut controllers = Vec::with_capacity(n);
        for i in 0..n {
            let seed = scenario.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(i as u64);
            controllers.push(
                LevitationController::new(&design, &scenario.controller, seed)
                    .map_err(|e| format!("controller: {e}"))?,
            );
        }
        let mut plant = Plant {
            dynamics,
            coordinates,
            joint_names,
            body_mass: total_mass(g) - g.mass,
            magnet,
            heads,
            motors,
            normal_force: scenario.normal_force,
            stops: scenario.stops,
            guideway: scenario.guideway,
            gravity: scenario.gravity,
            parameters,
            voltages: vec![0.0; n],
            contacts: vec![Contact::None; n],
            propulsion: Propulsion::Off,
            clamped_evaluations: 0,
            forces: vec![Vector3::zeros(); g.points.len()],
            kinematics: vec![PointKinematics::default(); g.points.len()],
            stage_kinematics: vec![PointKinematics::default(); stage_points.len()],
            stage_points,
            head_gaps: Vec::with_capacity(n),
            magnet_inputs: vec![MagnetInput::default(); n],
            magnet_outputs: vec![PlantMagnetOutput::default(); n],
            head_rates: vec![(0.0, 0.0); n],
            sampled_kinematics: vec![PointKinematics::default(); g.points.len()],
            gaps_state: Vec::with_capacity(2 * coordinates),
            gaps_valid: false,
            observation: Observation::default(),
            observe_dx: Vec::new(),
            equations: Equations::default(),
            divergence_limits: scenario.divergence,
        };
        let x = initial_state(scenario, &mut plant, &design, &mut controllers)?;
        let sample_period = 1.0 / scenario.controller.sample_frequency;
        let barrier_points: Vec<usize> = g
            .points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::LightBarrier)
            .map(|(i, _)| i)
            .collect();
        let encoder = if barrier_points.is_empty() {
            None
        } else {
            let rail = ReactionRail::new(&scenario.guideway, scenario.encoder)
                .map_err(|e| format!("encoder: {e}"))?;
            let barriers = barrier_points
                .iter()
                .map(|&i| LightBarrier { name: g.points[i].name.clone(), rail: rail_of(i) })
                .collect();
            let channels = (0..barrier_points.len()).map(ChannelKind::Single).collect();
            plant.update_gaps(&x);
            let positions: Vec<Vector3<f64>> =
                barrier_points.iter().map(|&i| plant.sampled_kinematics[i].position).collect();
            Some(
                Encoder::new(rail, barriers, channels, &positions)
                    .map_err(|e| format!("encoder: {e}"))?,
            )
        };
        let nb = barrier_points.len();
        let origin = Vector3::new(x[0], x[1], x[2]);
        let encoder_home = match &encoder {
            None => (0.0, 0.0),
            Some(e) => {
                let gw = &scenario.guideway;
                let mean = e
                    .barriers()
                    .iter()
                    .zip(e.readings())
                    .map(|(b, r)| {
                        gw.convert_arc_length(r.arc_length, Line::Rail(b.rail), Line::Centre)
                    })
                    .sum::<f64>()
                    / nb as f64;
                (gw.centre_line_arc_length(&origin), mean)
            }
        };
        Ok(Simulation {
            plant,
            controllers,
            design,
            x,
            time: 0.0,
            base_parameters,
            sample_period,
            integration: scenario.integration,
            workspace: Rk4Workspace::default(),
            x0: Vec::new(),
            state_events: 0,
            engine_name,
            encoder,
            barrier_points,
            barrier_positions: vec![Vector3::zeros(); nb],
            barrier_velocities: vec![Vector3::zeros(); nb],
            row_buffer: Vec::new(),
            encoder_home,
            multibody_columns: g.is_multibody(),
            point_positions,
        })
    }

    /// The controller sampling period \[s\].
    pub fn sample_period(&self) -> f64 {
        self.sample_period
    }

    /// The error that stops the run if the state `x` at `t` has diverged
    /// ([`DivergenceLimits`]: the scenario's `monitor` bounds).
    pub fn divergence(&self, t: f64, x: &[f64]) -> Option<SimError> {
        self.plant.diverged(t, x)
    }

    /// Applies a timeline event now.
    pub fn apply(&mut self, event: &EventKind) {
        self.workspace.forget_first_stage();
        match event {
            EventKind::LevitationOn => {
                let gaps = self.plant.gaps(&self.x);
                for (c, &(g, _)) in self.controllers.iter_mut().zip(gaps) {
                    c.switch_on(self.time, g);
                }
            }
            EventKind::LevitationOff => self.controllers.iter_mut().for_each(|c| c.switch_off()),
            EventKind::LoadOn(load) => self.plant.parameters = self.base_parameters.with_load(load),
            EventKind::LoadOff => self.plant.parameters = self.base_parameters,
            EventKind::Propel { acceleration, until_speed } => {
                // The whole vehicle accelerates: its body with the load and every other body.
                let mass = self.plant.parameters.mass + self.plant.body_mass;
                self.plant.propulsion = Propulsion::ConstantForce {
                    force: mass * acceleration,
                    until_speed: *until_speed,
                }
            }
            EventKind::SpeedControl(controller) => {
                self.x[self.plant.dimension() - 1] = 0.0;
                self.plant.propulsion = Propulsion::SpeedControl(*controller);
            }
            EventKind::PropulsionOff => self.plant.propulsion = Propulsion::Off,
            EventKind::SetPoint(w) => self.controllers.iter_mut().for_each(|c| c.set_set_point(*w)),
        }
    }

    /// One controller sample at the current time: every controller reads its sensors and
    /// the voltage to hold until the next sample is set.
    pub fn sample_controllers(&mut self) {
        self.workspace.forget_first_stage();
        self.plant.update_gaps(&self.x);
        for (i, c) in self.controllers.iter_mut().enumerate() {
            let gap = self.plant.head_gaps[i].0;
            self.plant.voltages[i] = c.sample(self.time, gap, self.x[self.plant.theta() + i]);
        }
        if let Some(encoder) = &mut self.encoder {
            for (k, &i) in self.barrier_points.iter().enumerate() {
                self.barrier_positions[k] = self.plant.sampled_kinematics[i].position;
                self.barrier_velocities[k] = self.plant.sampled_kinematics[i].velocity;
            }
            encoder.update(self.time, &self.barrier_positions, &self.barrier_velocities);
        }
    }

    /// Integrates to `t_end` (no timeline event or sample may lie strictly inside), locating
    /// state events: RK4 in steps of at most one sample period / steps_per_sample, or one
    /// adaptive Dormand-Prince integration per interval.
    pub fn advance(&mut self, t_end: f64) -> Result<(), SimError> {
        let integration = self.integration;
        let h_max = match integration {
            Integration::Rk4 { steps_per_sample } => self.sample_period / steps_per_sample as f64,
            Integration::DormandPrince(_) => f64::INFINITY,
        };
        let step = |plant: &mut Plant, ws: &mut Rk4Workspace, t: f64, x: &mut [f64], h: f64| {
            match integration {
                Integration::Rk4 { .. } => rk4_step(plant, t, x, h, ws),
                Integration::DormandPrince(tol) => {
                    dormand_prince(plant, t, t + h, x, &tol).map(|_| ()).map_err(|e| match e {
                        crate::integrator::AdaptiveError::System(e) => e,
                        crate::integrator::AdaptiveError::StepTooSmall(t) => {
                            SimError::new(t, "adaptive step size fell below its minimum")
                        }
                    })
                }
            }
        };
        while self.time < t_end - 1e-12 * t_end.max(1.0) {
            let remaining = t_end - self.time;
            let steps = (remaining / h_max - 1e-9).ceil().max(1.0);
            let h = remaining / steps;
            self.x0.clone_from(&self.x);
            step(&mut self.plant, &mut self.workspace, self.time, &mut self.x, h)?;
            if self.plant.needs_switch(&self.x) {
                // Find the first moment the discrete state must change, step there, switch.
                let t0 = self.time;
                let resolution = (1e-9 * h).max(1e-12);
                let (plant, ws, x0, trial) =
                    (&mut self.plant, &mut self.workspace, &self.x0, &mut self.x);
                let hit = locate_crossing(h, resolution, |dt| {
                    trial.copy_from_slice(x0);
                    step(plant, ws, t0, trial, dt)?;
                    Ok::<bool, SimError>(plant.needs_switch(trial))
                })?;
                self.x.copy_from_slice(&self.x0);
                step(&mut self.plant, &mut self.workspace, t0, &mut self.x, hit)?;
                self.plant.switch(&self.x);
                self.state_events += 1;
                self.time = t0 + hit;
            } else {
                self.time += h;
            }
            if let Some(e) = self.divergence(self.time, &self.x) {
                return Err(e);
            }
        }
        self.time = t_end;
        Ok(())
    }
}

/// The initial state: at rest on the lower stops with the coils off, or levitating at the set
/// point with the operating-point current (controllers switched on at t = 0).
fn initial_state(
    scenario: &Scenario,
    plant: &mut Plant,
    design: &ControllerDesign,
    controllers: &mut [LevitationController],
) -> Result<Vec<f64>, String> {
    let n = plant.heads.len();
    let nc = plant.coordinates;
    let theta = plant.theta();
    let mut x = vec![0.0; plant.dimension()];
    let s = &scenario.start;
    x[0] = s.position[0];
    x[1] = s.position[1];
    x[5] = s.yaw;
    x[nc] = s.speed * s.yaw.cos();
    x[nc + 1] = s.speed * s.yaw.sin();
    let mean_z: f64 =
        plant.heads.iter().map(|h| scenario.geometry.points[h.point].position[2]).sum::<f64>()
            / n as f64;
    let rail = scenario.guideway.params().rail_height;
    let gap = if s.levitating {
        scenario.controller.set_point
    } else {
        // Resting on the lower stops: the stops carry what the magnets (coils off) and motors
        // do not, shared equally by the heads.
        let lower = scenario.stops.lower_gap;
        let magnet = plant
            .magnet
            .evaluate(MagnetInput { current_linkage: 0.0, air_gap: lower, lateral_offset: 0.0 })
            .map_err(|e| format!("magnet at the lower stop: {e}"))?;
        let per_head = (plant.parameters.mass + plant.body_mass) * scenario.gravity / n as f64
            - magnet.lift_force
            - plant.normal_force.force(lower) * plant.motors.len() as f64 / n as f64;
        if per_head <= 0.0 {
            return Err(format!(
                "the vehicle cannot rest on its lower stops: with the coils off the magnets \
                 already lift {:.1} N per head",
                magnet.lift_force
            ));
        }
        lower + per_head / scenario.stops.stiffness
    };
    x[2] = rail - mean_z - gap;
    if s.levitating {
        for i in 0..n {
            x[theta + i] = design.operating_point.current_linkage;
        }
        for c in controllers.iter_mut() {
            c.switch_on(0.0, gap);
        }
    } else {
        plant.contacts = vec![Contact::Lower; n];
    }
    // A tree with bodies settles into its joints (a geometry without bodies starts where the
    // single-body path starts it, also on a tree engine).
    if scenario.geometry.is_multibody() && matches!(plant.dynamics, Dynamics::Tree { .. }) {
        settle_joints(scenario, plant, &mut x, gap)?;
    }
    Ok(x)
}

/// The static equilibrium of a tree at the start: the height of O and the joint coordinates
/// at which the generalised forces of z and of every joint coordinate (gravity, the heads' and
/// motors' forces at the start's currents and contacts, the joints' springs) vanish, by
/// Newton's method with a forward-difference Jacobian from a first guess with the heads' mean
/// air gap at `gap` (that of the rigid vehicle's start). `x` gets the result.
fn settle_joints(
    scenario: &Scenario,
    plant: &mut Plant,
    x: &mut [f64],
    gap: f64,
) -> Result<(), String> {
    let nc = plant.coordinates;
    let unknowns = nc - 5;
    // The unknowns are z (x[2]) and the joint coordinates x[6..nc].
    let index = |u: usize| if u == 0 { 2 } else { 5 + u };
    let mut dx = vec![0.0; x.len()];
    // The first guess of z: the heads' mean gap at z = 0, less the one asked for.
    x[2] = 0.0;
    plant.gaps_valid = false;
    let heads = plant.heads.len() as f64;
    x[2] = plant.gaps(x).iter().map(|g| g.0).sum::<f64>() / heads - gap;
    let failed = |e: SimError| {
        format!(
            "{}: the start: the bodies of geometry `{}` find no static equilibrium near the \
             heads' mean air gap of {} m: {}",
            scenario.file.display(),
            scenario.geometry.name,
            Num(gap),
            e.cause
        )
    };
    let mut residual = |plant: &mut Plant, x: &[f64]| -> Result<DVector<f64>, SimError> {
        plant.gaps_valid = false;
        plant.evaluate(0.0, x, &mut dx, None)?;
        let Dynamics::Tree { equations, .. } = &plant.dynamics else {
            unreachable!("settle_joints is called for trees only")
        };
        let net = &equations.generalized_forces - &equations.gyroscopic;
        Ok(DVector::from_iterator(
            unknowns,
            std::iter::once(net[2]).chain(net.iter().skip(6).copied()),
        ))
    };
    const ITERATIONS: usize = 50;
    const STEP: f64 = 1e-7;
    for _ in 0..ITERATIONS {
        let r = residual(plant, x).map_err(failed)?;
        let mut jacobian = maglev_dynamics::DMatrix::zeros(unknowns, unknowns);
        for u in 0..unknowns {
            let saved = x[index(u)];
            x[index(u)] = saved + STEP;
            let shifted = residual(plant, x).map_err(failed)?;
            x[index(u)] = saved;
            jacobian.set_column(u, &((shifted - &r) / STEP));
        }
        let Some(update) = jacobian.lu().solve(&r) else {
            return Err(failed(SimError::new(0.0, "the equilibrium's Jacobian is singular")));
        };
        for u in 0..unknowns {
            x[index(u)] -= update[u];
        }
        if update.amax() < 1e-13 {
            plant.gaps_valid = false;
            return Ok(());
        }
    }
    Err(failed(SimError::new(
        0.0,
        format!("Newton's method did not converge in {ITERATIONS} steps"),
    )))
}

use crate::timeseries::{RowSink, TimeSeries};

/// Extremes per head, tracked at every controller sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HeadPeaks {
    /// Largest |u| applied \[V\].
    pub peak_voltage: f64,
    /// Largest |i| = |theta| / N \[A\].
    pub peak_current: f64,
    /// Samples at which the amplifier limited the voltage.
    pub limited_samples: u64,
}

/// Everything a run produced, also when it stopped early.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The time series: every row of [`run`]; the columns alone for [`run_streaming`], whose
    /// rows went to its sink.
    pub record: TimeSeries,
    /// Names of the support magnets, in column order.
    pub heads: Vec<String>,
    /// Peaks per head.
    pub peaks: Vec<HeadPeaks>,
    /// The controller design.
    pub design: ControllerDesign,
    /// Clamped magnet evaluations (out-of-range policy "clamp"), one per head and plant
    /// evaluation ([`Plant::clamped_evaluations`]).
    pub clamped_evaluations: u64,
    /// Located state events.
    pub state_events: usize,
    /// Why the run stopped early, if it did.
    pub error: Option<SimError>,
    /// The physical limits the run broke (empty for a vehicle that did its job), in the order
    /// of [`ViolationMonitor`]; a state that diverged ([`SimError::violation`]) last.
    pub violations: Vec<Violation>,
    /// The simulated time at which the run was interrupted ([`run_interruptible`]), if it was
    /// \[s\].
    pub interrupted: Option<f64>,
    /// Name of the dynamics engine that ran (`generated`, `tape`, `reference`, or
    /// [`CUSTOM_ENGINE`] for a caller-supplied one).
    pub engine: &'static str,
}

impl RunOutput {
    /// How the run ended, as `summary.json` says it: `stopped` (an error or a divergence ended
    /// it early), `interrupted` (asked to stop), `violations` (it finished, but the vehicle
    /// broke a physical limit) or `completed`.
    pub fn status(&self) -> &'static str {
        match (&self.error, self.interrupted, self.violations.is_empty()) {
            (Some(_), _, _) => "stopped",
            (None, Some(_), _) => "interrupted",
            (None, None, true) => "completed",
            (None, None, false) => "violations",
        }
    }
}

/// The columns of a run's record and the points they refer to: the heads, then the light
/// barriers, then for a multibody geometry the bodies with a joint coordinate (the order of
/// [`Simulation::record_row`]'s values).
fn schema(
    heads: &[Head],
    barriers: &[String],
    geometry: &maglev_geometry::Geometry,
    point_positions: &[[f64; 3]],
) -> (Vec<Column>, Vec<RecordedPoint>) {
    use Quantity::*;
    let geometry_points: &[Point] = &geometry.points;
    let mut points: Vec<RecordedPoint> = heads
        .iter()
        .map(|h| RecordedPoint { name: h.name.clone(), body_position: point_positions[h.point] })
        .collect();
    let mut c: Vec<Column> = [Time, X, Y, Z, Alpha, Beta, Gamma, Speed, Acceleration]
        .into_iter()
        .map(Column::Vehicle)
        .collect();
    let of = |quantity, point| Column::Point { quantity, point };
    for h in 0..heads.len() {
        c.extend([AirGap, LateralOffset, CurrentLinkage, Voltage, LiftForce].map(|q| of(q, h)));
    }
    for h in 0..heads.len() {
        c.extend([GuidanceForce, PointX, PointY].map(|q| of(q, h)));
    }
    c.extend(
        [PropulsionForce, MassCentreX, MassCentreY, MassCentreRadius, TrackPosition]
            .map(Column::Vehicle),
    );
    if !barriers.is_empty() {
        let first = points.len();
        // By name in one pass: a search per barrier was quadratic in their number.
        let positions: std::collections::HashMap<&str, [f64; 3]> = geometry_points
            .iter()
            .map(|p| p.name.as_str())
            .zip(point_positions.iter().copied())
            .collect();
        for b in barriers {
            let position = positions.get(b.as_str()).copied().unwrap_or([f64::NAN; 3]);
            points.push(RecordedPoint { name: b.clone(), body_position: position });
        }
        for k in 0..barriers.len() {
            c.push(of(EncoderLevel, first + k));
        }
        for k in 0..barriers.len() {
            c.extend([EncoderArcLength, BarrierArcLength].map(|q| of(q, first + k)));
        }
        c.push(Column::Vehicle(EncoderPosition));
    }
    if geometry.is_multibody() {
        c.push(Column::Vehicle(VerticalAcceleration));
        let first = points.len();
        let joints: Vec<&maglev_geometry::Body> =
            geometry.bodies.iter().filter(|b| b.joint.kind.has_coordinate()).collect();
        points.extend(
            joints
                .iter()
                .map(|b| RecordedPoint { name: b.name.clone(), body_position: b.joint.position }),
        );
        for quantity in [JointCoordinate, JointRate] {
            c.extend((0..joints.len()).map(|k| of(quantity, first + k)));
        }
    }
    (c, points)
}

impl Simulation {
    /// The vehicle's position along the guideway's centre line from the encoder alone: the
    /// homed start position plus the mean distance the light barriers counted, each mapped
    /// from its rail's arc length to the centre line's \[m\]. NaN without light barriers.
    pub fn encoder_position(&self) -> f64 {
        let Some(encoder) = &self.encoder else { return f64::NAN };
        self.encoder_position_from(
            (0..encoder.barriers().len()).map(|k| encoder.estimate(k).position),
        )
    }

    /// [`Simulation::encoder_position`] from each light barrier's position estimate on its
    /// rail, in barrier order \[m\].
    fn encoder_position_from(&self, rail_positions: impl Iterator<Item = f64>) -> f64 {
        let Some(encoder) = &self.encoder else { return f64::NAN };
        let g = &self.plant.guideway;
        let n = encoder.barriers().len() as f64;
        let moved: f64 = encoder
            .barriers()
            .iter()
            .zip(rail_positions)
            .map(|(b, s)| g.convert_arc_length(s, Line::Rail(b.rail), Line::Centre))
            .sum::<f64>()
            / n;
        self.encoder_home.0 + moved - self.encoder_home.1
    }

    /// The row of the current time and state (its columns are [`schema`]'s), in a buffer kept
    /// between rows.
    fn record_row(&mut self) -> Result<&[f64], SimError> {
        self.plant.observe_buffered(self.time, &self.x)?;
        if matches!(self.integration, Integration::Rk4 { .. }) {
            self.workspace.provide_first_stage(&self.plant.observe_dx);
        }
        let obs = &self.plant.observation;
        let mut r = std::mem::take(&mut self.row_buffer);
        r.clear();
        r.push(self.time);
        r.extend_from_slice(&self.x[..6]);
        r.push(obs.speed);
        r.push(obs.acceleration);
        for i in 0..self.plant.heads.len() {
            r.push(obs.air_gap[i]);
            r.push(obs.lateral_offset[i]);
            r.push(self.x[self.plant.theta() + i]);
            r.push(self.plant.voltages[i]);
            r.push(obs.lift_force[i]);
        }
        for (i, h) in self.plant.heads.iter().enumerate() {
            r.push(obs.guidance_force[i]);
            r.push(obs.points[h.point].x);
            r.push(obs.points[h.point].y);
        }
        r.push(obs.propulsion_force);
        r.push(obs.mass_centre.x);
        r.push(obs.mass_centre.y);
        r.push(obs.mass_centre.xy().norm());
        let origin = Vector3::new(self.x[0], self.x[1], self.x[2]);
        r.push(self.plant.guideway.centre_line_arc_length(&origin));
        if let Some(encoder) = &self.encoder {
            for reading in encoder.readings() {
                r.push(f64::from(reading.level.bit()));
            }
            let first = r.len();
            for (k, reading) in encoder.readings().iter().enumerate() {
                r.push(encoder.estimate(k).position);
                r.push(reading.arc_length);
            }
            let estimates = r[first..].iter().step_by(2).copied();
            let position = self.encoder_position_from(estimates);
            r.push(position);
        }
        if self.multibody_columns {
            let nc = self.plant.coordinates;
            r.push(obs.vertical_acceleration);
            r.extend_from_slice(&self.x[6..nc]);
            r.extend_from_slice(&self.x[nc + 6..2 * nc]);
        }
        // The state is finite (checked after every step), but a quantity derived from a far
        // too large one can overflow (the mass centre's radius of a vehicle 1e300 m away): the
        // run stops rather than write a number that is not one.
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            self.row_buffer = r;
            return Err(SimError::new(
                self.time,
                format!(
                    "column {} of the record is beyond the range of 64-bit floats (an input far \
                     out of range?)",
                    i + 1
                ),
            ));
        }
        self.row_buffer = r;
        Ok(&self.row_buffer)
    }
}

/// Runs a scenario to its end or to the first failure, with the engine the scenario asks for
/// ([`engine_for`]). `progress(fraction)` is called now and then (for a progress bar). The rows
/// are kept in memory ([`RunOutput::record`]), at most [`MAX_ROWS_IN_MEMORY`] of them; a long
/// run streams them instead ([`run_streaming`]).
/// A scenario whose controller design fails, or whose sampled closed loop is unstable
/// ([`controller_design`]), is refused before it simulates.
pub fn run(scenario: &Scenario, progress: &mut dyn FnMut(f64)) -> Result<RunOutput, String> {
    run_interruptible(scenario, progress, &AtomicBool::new(false))
}

/// As [`run`], but the run stops at the next controller sample once `stop` is set (by a signal
/// handler, say): the rows up to then are kept, a last one is taken at that sample, and
/// [`RunOutput::interrupted`] says when.
pub fn run_interruptible(
    scenario: &Scenario,
    progress: &mut dyn FnMut(f64),
    stop: &AtomicBool,
) -> Result<RunOutput, String> {
    run_in_memory(scenario, Simulation::new(scenario)?, progress, stop)
}

/// As [`run`], but the rigid body runs on `engine` (see [`Simulation::with_engine`]: its points
/// must equal the scenario geometry's). [`RunOutput::engine`] is `custom`.
pub fn run_with_engine(
    scenario: &Scenario,
    engine: Box<dyn VehicleDynamics>,
    progress: &mut dyn FnMut(f64),
) -> Result<RunOutput, String> {
    let never = AtomicBool::new(false);
    run_in_memory(scenario, Simulation::with_engine(scenario, engine)?, progress, &never)
}

/// As [`run`], but the vehicle runs on the tree engine `engine` (see
/// [`Simulation::with_tree_engine`]: its points, their bodies and its coordinates must be the
/// scenario geometry's). A geometry without bodies runs through the multibody path with its 6
/// coordinates. [`RunOutput::engine`] is `custom`.
pub fn run_with_tree_engine(
    scenario: &Scenario,
    engine: Box<dyn MultibodyDynamics>,
    progress: &mut dyn FnMut(f64),
) -> Result<RunOutput, String> {
    let never = AtomicBool::new(false);
    run_in_memory(scenario, Simulation::with_tree_engine(scenario, engine)?, progress, &never)
}

/// As [`run_interruptible`], but every row goes to `sink` as soon as it is computed and none is
/// kept: the memory a run takes does not grow with its duration (`maglev run` writes
/// `timeseries.csv` this way). The sink's [`RowSink::begin`] is called once the simulation is
/// set up, then [`RowSink::push`] with every row, in time order; the violations are watched
/// row by row ([`ViolationMonitor`]) and the peaks sample by sample, as in [`run`].
/// [`RunOutput::record`] holds the columns but no rows. An error of the sink stops the run
/// at that row ([`StreamError::Sink`]).
pub fn run_streaming(
    scenario: &Scenario,
    sink: &mut dyn RowSink,
    progress: &mut dyn FnMut(f64),
    stop: &AtomicBool,
) -> Result<RunOutput, StreamError> {
    let sim = Simulation::new(scenario).map_err(StreamError::Setup)?;
    run_simulation(scenario, sim, sink, progress, stop)
}

/// As [`run_streaming`], on a caller-supplied engine (as [`run_with_engine`]).
pub fn run_streaming_with_engine(
    scenario: &Scenario,
    engine: Box<dyn VehicleDynamics>,
    sink: &mut dyn RowSink,
    progress: &mut dyn FnMut(f64),
    stop: &AtomicBool,
) -> Result<RunOutput, StreamError> {
    let sim = Simulation::with_engine(scenario, engine).map_err(StreamError::Setup)?;
    run_simulation(scenario, sim, sink, progress, stop)
}

/// Why [`run_streaming`] gave no output.
#[derive(Debug)]
pub enum StreamError {
    /// The scenario cannot be set up (the `Err` of [`run`]: the engine, the controller design,
    /// the initial state).
    Setup(String),
    /// The sink failed (a full disk, say); the run stopped at that row.
    Sink(std::io::Error),
}

impl fmt::Display for StreamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StreamError::Setup(e) => f.write_str(e),
            StreamError::Sink(e) => write!(f, "cannot write the rows: {e}"),
        }
    }
}

impl std::error::Error for StreamError {}

/// The most rows a run keeps in memory ([`run`], [`run_interruptible`], [`run_with_engine`]):
/// about 0.5 kB a row for the conveyor, at 1 kHz about 33 minutes. [`run_streaming`] keeps none
/// (a scenario's limit is [`MAX_ROWS`](crate::MAX_ROWS)).
pub const MAX_ROWS_IN_MEMORY: usize = 2_000_000;

/// Rows of a run: every `every`-th of `samples` controller samples and the end.
fn rows_of(samples: u64, every: u64) -> u64 {
    samples.div_ceil(every) + 1
}

/// Controller samples of a run and samples per recorded row.
fn samples_and_every(scenario: &Scenario, sample_period: f64) -> (u64, u64) {
    let samples = (scenario.duration / sample_period).round() as u64;
    let every = ((1.0 / scenario.output_rate) / sample_period).round().max(1.0) as u64;
    (samples, every)
}

/// A sink that keeps the rows in a [`TimeSeries`] with room for all of them.
struct Memory {
    record: TimeSeries,
    rows: usize,
}

impl RowSink for Memory {
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> std::io::Result<()> {
        self.record = TimeSeries::with_schema(columns.to_vec(), points.to_vec(), self.rows);
        Ok(())
    }

    fn push(&mut self, row: &[f64]) -> std::io::Result<()> {
        self.record.push_row(row);
        Ok(())
    }
}

fn run_in_memory(
    scenario: &Scenario,
    sim: Simulation,
    progress: &mut dyn FnMut(f64),
    stop: &AtomicBool,
) -> Result<RunOutput, String> {
    let (samples, every) = samples_and_every(scenario, sim.sample_period);
    let rows = rows_of(samples, every);
    if rows > MAX_ROWS_IN_MEMORY as u64 {
        return Err(format!(
            "{}: `duration`: {} s at an output rate of {} Hz is {rows} rows, more than the \
             {MAX_ROWS_IN_MEMORY} a run keeps in memory; lower `output_rate`, or stream the rows \
             (`maglev_sim::run_streaming`, as `maglev run` does)",
            scenario.file.display(),
            scenario.duration,
            scenario.output_rate
        ));
    }
    let mut memory = Memory { record: TimeSeries::default(), rows: rows as usize };
    let mut out =
        run_simulation(scenario, sim, &mut memory, progress, stop).map_err(|e| match e {
            StreamError::Setup(e) => e,
            // Keeping a row in memory does not fail.
            StreamError::Sink(e) => e.to_string(),
        })?;
    out.record = memory.record;
    Ok(out)
}

/// Why the run loop ended early.
enum Halt {
    Sim(SimError),
    Sink(std::io::Error),
}

impl From<SimError> for Halt {
    fn from(e: SimError) -> Halt {
        Halt::Sim(e)
    }
}

fn run_simulation(
    scenario: &Scenario,
    mut sim: Simulation,
    sink: &mut dyn RowSink,
    progress: &mut dyn FnMut(f64),
    stop: &AtomicBool,
) -> Result<RunOutput, StreamError> {
    let heads = sim.plant.heads.clone();
    let head_names: Vec<String> = heads.iter().map(|h| h.name.clone()).collect();
    let barrier_names: Vec<String> = sim
        .encoder
        .as_ref()
        .map(|e| e.barriers().iter().map(|b| b.name.clone()).collect())
        .unwrap_or_default();
    let ts = sim.sample_period;
    let (samples, every) = samples_and_every(scenario, ts);
    let (columns, points) =
        schema(&heads, &barrier_names, &scenario.geometry, &sim.point_positions);
    let mut monitor = ViolationMonitor::new(
        scenario,
        &columns,
        &points,
        &head_names,
        scenario.magnet.pole_width(),
        scenario.guideway.centre_line().length(),
    );
    sink.begin(&columns, &points).map_err(StreamError::Sink)?;
    let mut peaks = vec![HeadPeaks::default(); heads.len()];
    let turns = sim.plant.magnet.turns();
    let theta = sim.plant.theta();
    let mut next_event = 0;
    let mut error = None;
    let report = (samples / 100).max(1);
    let mut interrupted = None;
    // A row goes to the monitor and to the sink.
    let mut record = |sim: &mut Simulation| -> Result<(), Halt> {
        let row = sim.record_row()?;
        monitor.observe(row);
        sink.push(row).map_err(Halt::Sink)
    };
    let result: Result<(), Halt> = (|| {
        for k in 0..samples {
            let t_k = k as f64 * ts;
            sim.time = t_k;
            if stop.load(Ordering::Relaxed) {
                // As at the end: a last row, at this sample, before it is taken.
                record(&mut sim)?;
                interrupted = Some(t_k);
                return Ok(());
            }
            let t_next = (k + 1) as f64 * ts;
            while next_event < scenario.timeline.len()
                && scenario.timeline[next_event].time <= t_k + 1e-12
            {
                sim.apply(&scenario.timeline[next_event].kind);
                next_event += 1;
            }
            sim.sample_controllers();
            for (i, c) in sim.controllers.iter().enumerate() {
                let p = &mut peaks[i];
                p.peak_voltage = p.peak_voltage.max(sim.plant.voltages[i].abs());
                p.peak_current = p.peak_current.max((sim.x[theta + i] / turns).abs());
                if c.state().limit != maglev_plant::Limit::None {
                    p.limited_samples += 1;
                }
            }
            // After the sample: a row shows the voltage held from t_k on (a zero-order hold
            // is right-continuous) and the encoder as sampled at t_k, and its evaluation of
            // the plant at (t_k, x_k) is the first stage of the next step.
            if k % every == 0 {
                record(&mut sim)?;
            }
            // Events strictly inside this sample interval get their own step boundary.
            while next_event < scenario.timeline.len()
                && scenario.timeline[next_event].time < t_next - 1e-12
            {
                sim.advance(scenario.timeline[next_event].time)?;
                sim.apply(&scenario.timeline[next_event].kind);
                next_event += 1;
            }
            sim.advance(t_next)?;
            if k % report == 0 {
                progress(k as f64 / samples as f64);
            }
        }
        sim.time = samples as f64 * ts;
        record(&mut sim)?;
        Ok(())
    })();
    match result {
        Ok(()) => {}
        Err(Halt::Sim(e)) => error = Some(e),
        Err(Halt::Sink(e)) => return Err(StreamError::Sink(e)),
    }
    progress(1.0);
    let mut violations = monitor.finish();
    violations.extend(error.as_ref().and_then(|e| e.violation.clone()));
    Ok(RunOutput {
        interrupted,
        violations,
        record: TimeSeries::with_schema(columns, points, 0),
        heads: head_names,
        peaks,
        design: sim.design.clone(),
        clamped_evaluations: sim.plant.clamped_evaluations,
        state_events: sim.state_events,
        error,
        engine: sim.engine_name,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use maglev_dynamics::{DMatrix, DynamicsError};

    /// A symmetric positive definite M = A A^T + n E of size n from a fixed pseudo-random A,
    /// and g, k, as a tree's equations.
    fn equations(n: usize) -> TreeEquations {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = DMatrix::from_fn(n, n, |_, _| next());
        let mass_matrix = &a * a.transpose() + DMatrix::identity(n, n) * n as f64;
        TreeEquations {
            mass_matrix,
            gyroscopic: DVector::from_fn(n, |_, _| next()),
            generalized_forces: DVector::from_fn(n, |_, _| next()),
        }
    }

    /// Parents that make every coordinate an ancestor of the later ones: a dense M.
    fn dense(n: usize) -> Vec<Option<usize>> {
        (0..n).map(|k| k.checked_sub(1)).collect()
    }

    #[test]
    fn the_tree_solver_agrees_with_nalgebras_cholesky() {
        for n in [6, 7, 10, 17] {
            let e = equations(n);
            let mut solver = TreeSolver::new(&dense(n));
            let ours = solver.accelerations(&e).unwrap().clone();
            let reference = e.accelerations().unwrap();
            let residual = &e.mass_matrix * &ours - (&e.generalized_forces - &e.gyroscopic);
            assert!(residual.amax() < 1e-12, "n = {n}: residual {}", residual.amax());
            assert!((&ours - &reference).amax() < 1e-12 * reference.amax(), "n = {n}");
            // Reused: the same answer again.
            assert_eq!(solver.accelerations(&e).unwrap(), &ours);
        }
    }

    /// On branched trees (the sprung conveyor; a random tree with fixed joints and bodies on
    /// bodies) the solver reads only the entries of ancestors, and solves M from the recursive
    /// engine as nalgebra's dense Cholesky does.
    #[test]
    fn the_tree_solver_solves_branched_trees_as_a_dense_factorisation() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry");
        let sprung = maglev_dynamics::Geometry::read(&dir.join("sprung-conveyor.json")).unwrap();
        let inertia = |i: f64| serde_json::json!([[i, 0.0, 0.0], [0.0, i, 0.0], [0.0, 0.0, i]]);
        let body = |name: &str, parent: &str, joint: serde_json::Value| {
            serde_json::json!({ "name": name, "parent": parent, "joint": joint, "mass": 2.0,
                "center_of_mass": [0.1, 0.0, -0.1], "inertia": inertia(0.1) })
        };
        let branched = serde_json::json!({
            "name": "branched",
            "vehicle": { "mass": 40.0, "inertia": inertia(3.0) },
            "bodies": [
                body("a", "vehicle",
                    serde_json::json!({ "type": "revolute", "axis": [0, 1, 0], "position": [0.5, 0, 0] })),
                body("b", "a", serde_json::json!({ "type": "fixed", "position": [0.2, 0, 0] })),
                body("c", "b",
                    serde_json::json!({ "type": "prismatic", "axis": [0, 0, 1], "position": [0, 0.1, 0] })),
                body("d", "vehicle",
                    serde_json::json!({ "type": "revolute", "axis": [1, 0, 0], "position": [-0.5, 0, 0] })),
                body("e", "c",
                    serde_json::json!({ "type": "revolute", "axis": [0, 0, 1], "position": [0, 0, 0.1] })),
            ],
            "points": []
        });
        let branched = maglev_dynamics::Geometry::parse(
            std::path::Path::new("branched.json"),
            &branched.to_string(),
        )
        .unwrap();
        for geometry in [sprung, branched] {
            let n = geometry.coordinate_count();
            let engine = TreeDynamics::new(&geometry);
            let params = InertialParameters::of_geometry(&geometry);
            let mut state = TreeState::zeros(n);
            for i in 0..n {
                state.coordinates[i] = 0.1 * (i as f64 + 1.0).sin();
                state.rates[i] = 0.3 * (i as f64 + 2.0).cos();
            }
            let forces = vec![Vector3::new(1.0, -2.0, 30.0); geometry.points.len()];
            let mut e = TreeEquations::zeros(n);
            engine.equations(&params, &state, &forces, 9.81, &mut e);
            let mut solver = TreeSolver::of_geometry(&geometry);
            let ours = solver.accelerations(&e).unwrap().clone();
            let reference = e.accelerations().unwrap();
            assert!(
                (&ours - &reference).amax() < 1e-11 * reference.amax(),
                "{}: {ours} against {reference}",
                geometry.name
            );
            // M is zero between coordinates of which neither is an ancestor of the other, and
            // the solver reads neither those entries nor the lower triangle: NaN there changes
            // no bit of the solution.
            let mut poisoned = e.clone();
            let mut unread = 0;
            for i in 0..n {
                for k in 0..n {
                    if i > k || (i < k && !solver.is_ancestor(i, k)) {
                        if i < k {
                            assert_eq!(
                                e.mass_matrix[(i, k)],
                                0.0,
                                "{}: M[{i}][{k}]",
                                geometry.name
                            );
                            unread += 1;
                        }
                        poisoned.mass_matrix[(i, k)] = f64::NAN;
                    }
                }
            }
            assert!(unread > 0 || geometry.name != "branched", "the tree is branched");
            let again = solver.accelerations(&poisoned).unwrap();
            assert!(again.iter().zip(ours.iter()).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn the_tree_solver_names_what_is_wrong() {
        let mut solver = TreeSolver::new(&dense(6));
        let mut e = equations(6);
        // M is symmetric by the engines' contract: the solver reads its upper triangle.
        e.mass_matrix[(1, 4)] = f64::NAN;
        assert!(matches!(solver.accelerations(&e), Err(DynamicsError::NonFinite("mass matrix"))));
        let mut e = equations(6);
        e.generalized_forces[3] = f64::INFINITY;
        let found = solver.accelerations(&e);
        assert!(matches!(found, Err(DynamicsError::NonFinite("generalised force"))), "{found:?}");
        let mut e = equations(6);
        e.mass_matrix[(2, 2)] = -1.0;
        assert!(matches!(solver.accelerations(&e), Err(DynamicsError::SingularMassMatrix)));
        // And it recovers on good equations.
        assert!(solver.accelerations(&equations(6)).is_ok());
    }
}
