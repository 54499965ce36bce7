//! The plant of a scenario driven from outside: no controllers and no timeline; the coils'
//! voltages and the drive's total force are inputs. What an FMU of the plant, a Python user or
//! one's own controller works with.

use maglev_dynamics::{DMatrix, Load, Vector3};
use maglev_plant::{drive::Propulsion, track::Contact};

use super::{Plant, PlantJacobian, SetupError, SimError, Simulation};
use crate::scenario::Scenario;

/// Event indicators per head ([`OpenLoopPlant::event_indicators`]).
pub const EVENT_INDICATORS_PER_HEAD: usize = 2;

/// The plant of Fig. 9 between the coils' voltages and x', for a scenario's vehicle, magnets,
/// stops, drive and guideway, with the scenario's start state. The state x = \[Y, Yd, theta\]
/// has n = 2 (6 + joints) + heads components, and on flexible spans the spans' modal
/// coordinates q and their rates qd after them, 2 m more (the names of
/// [`OpenLoopPlant::state_names`]);
/// the inputs are one voltage per coil \[V\] and the drive's total force along body axis 1
/// \[N\], shared equally by the motors; the stops' contacts are its discrete state, which
/// changes at state events ([`OpenLoopPlant::event_indicators`],
/// [`OpenLoopPlant::update_contacts`]).
pub struct OpenLoopPlant {
    sim: Simulation,
    /// The start state, n components.
    start: Vec<f64>,
    /// The vehicle's own components of x, 2 (6 + joints) + heads: the plant's own layout has
    /// the speed controller's integral after them, then the spans' states.
    own: usize,
    /// The voltages held at the start \[V\].
    start_voltages: Vec<f64>,
    /// The drive's total force \[N\].
    thrust: f64,
    /// x with the speed controller's integral (zero) appended, the plant's own layout.
    full: Vec<f64>,
    /// x' of the plant's own layout.
    full_rates: Vec<f64>,
    /// The head and motor points on the vehicle body with their positions in its frame
    /// \[m\]: what a force on the load is spread over.
    load_force_points: Vec<(usize, Vector3<f64>)>,
}

/// What the sensors and the drive see at one state ([`OpenLoopPlant::outputs`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlantOutputs {
    /// Air gap per head, as its gap sensor sees it \[m\].
    pub air_gaps: Vec<f64>,
    /// Lateral offset per head from its rail's centre \[m\] (the guidance gap's change).
    pub lateral_offsets: Vec<f64>,
    /// Coil current per head, theta / N \[A\].
    pub currents: Vec<f64>,
    /// Forward speed of O along body axis 1 \[m/s\].
    pub speed: f64,
}

impl OpenLoopPlant {
    /// The plant of `scenario` on the engine it asks for, at the scenario's start state with
    /// the voltages held at the start and no drive force. Refused for a scenario whose rails
    /// have joints (its exact Jacobian has no derivatives of their steps and gaps yet).
    pub fn new(scenario: &Scenario) -> Result<OpenLoopPlant, SetupError> {
        if scenario.irregularity().is_some_and(|r| r.joints().is_some()) {
            return Err(SetupError::NonIdealRails {
                file: scenario.file.clone(),
                field: "guideway.irregularity.joints",
                what: "the open-loop plant (of the FMU export and the Python package)",
            });
        }
        let mut sim = Simulation::new(scenario)?;
        sim.plant.held.propulsion = Propulsion::Off;
        let own = sim.plant.theta() + sim.plant.heads().len();
        // x without the speed controller's integral (at `own`), which no input drives.
        let start = sim.plant.linearised_states().iter().map(|&i| sim.x[i]).collect();
        let start_voltages = sim.plant.held.voltages.clone();
        let full = sim.x.clone();
        let full_rates = vec![0.0; full.len()];
        let g = scenario.geometry();
        let load_force_points = sim
            .plant
            .heads()
            .iter()
            .map(|h| h.point)
            .chain(sim.plant.model.motors.iter().map(|m| m.point))
            .filter(|&p| g.point_body(p) == 0)
            .map(|p| (p, Vector3::from(g.points()[p].position)))
            .collect();
        Ok(OpenLoopPlant {
            sim,
            start,
            own,
            start_voltages,
            thrust: 0.0,
            full,
            full_rates,
            load_force_points,
        })
    }

    /// Number of components of x, 2 (6 + joints) + heads, and 2 m more on flexible spans of m
    /// modal coordinates.
    pub fn state_dimension(&self) -> usize {
        self.start.len()
    }

    /// Number of coordinates of Y, 6 + joints.
    pub fn coordinate_count(&self) -> usize {
        self.sim.plant.coordinate_count()
    }

    /// The names of x's components: `x`, ..., `gamma`, `joint.NAME`, `x'`, ..., `gamma'`,
    /// `joint_rate.NAME`, `current_linkage.HEAD`, and on flexible spans
    /// `span_mode.RAIL.SPAN.MODE`... then `span_mode_rate...` (`girder_mode`, `lateral_...` as
    /// the spans have them).
    pub fn state_names(&self) -> Vec<String> {
        self.sim
            .plant
            .linearised_states()
            .into_iter()
            .map(|i| self.sim.plant.state_name(i))
            .collect()
    }

    /// The number of the vehicle's own components of x, 2 (6 + joints) + heads: the spans'
    /// states, if any, follow them.
    pub fn vehicle_states(&self) -> usize {
        self.own
    }

    /// The heads' (support magnets') names, in the order of the voltages and outputs.
    pub fn head_names(&self) -> Vec<String> {
        self.sim.plant.heads().iter().map(|h| h.name.clone()).collect()
    }

    /// The scenario's start state (at rest on the stops, or levitating).
    pub fn start_state(&self) -> &[f64] {
        &self.start
    }

    /// The voltages the scenario's start holds \[V\] (zero at rest; the operating point's
    /// when it starts levitating).
    pub fn start_voltages(&self) -> &[f64] {
        &self.start_voltages
    }

    /// The number of turns of a coil, N (current = theta / N).
    pub fn turns(&self) -> f64 {
        self.sim.plant.model.magnet.turns()
    }

    /// The largest integration step the scenario allows: its controller sample over its RK4
    /// steps per sample \[s\] (for a co-simulation's internal steps).
    pub fn max_step(&self) -> f64 {
        match self.sim.integration {
            crate::scenario::Integration::Rk4 { steps_per_sample } => {
                self.sim.sample_period / steps_per_sample as f64
            }
            crate::scenario::Integration::DormandPrince(_) => self.sim.sample_period,
        }
    }

    /// Holds `voltages` on the coils, one per head \[V\]. Panics if there is not one per head.
    pub fn set_voltages(&mut self, voltages: &[f64]) {
        self.sim.hold_voltages(voltages);
    }

    /// The voltages held now \[V\].
    pub fn voltages(&self) -> &[f64] {
        &self.sim.plant.held.voltages
    }

    /// Sets the drive's total force along body axis 1 \[N\], shared by the motors (no effect
    /// on a vehicle without motors).
    pub fn set_thrust(&mut self, force: f64) {
        self.sim.workspace.forget_first_stage();
        self.thrust = force;
        self.sim.plant.held.propulsion = if force == 0.0 {
            Propulsion::Off
        } else {
            let until_speed = if force > 0.0 { f64::INFINITY } else { f64::NEG_INFINITY };
            Propulsion::ConstantForce { force, until_speed }
        };
    }

    /// The drive's total force now \[N\].
    pub fn thrust(&self) -> f64 {
        self.thrust
    }

    /// Carries `load` on the vehicle body (none: the empty vehicle).
    pub fn set_load(&mut self, load: Option<&Load>) {
        self.sim.workspace.forget_first_stage();
        self.sim.plant.held.parameters = match load {
            Some(load) => self.sim.base_parameters.with_load(load),
            None => self.sim.base_parameters,
        };
    }

    /// The head and motor points of the vehicle body (geometry indices) that a force on the
    /// load is spread over ([`OpenLoopPlant::load_force_distribution`]).
    pub fn load_force_points(&self) -> Vec<usize> {
        self.load_force_points.iter().map(|(p, _)| *p).collect()
    }

    /// D, 3 k x 3: the forces at the k points of [`OpenLoopPlant::load_force_points`]
    /// (each in the vehicle's axes, rows 3 i..3 i + 3) equivalent to a force F at `position`
    /// on the vehicle body (vehicle axes, the columns): the least-norm forces f with
    /// sum f_i = F and sum r_i x f_i = position x F. A rigid body cannot tell the two apart
    /// (the same generalised forces, eq. 2's g). None if the points cannot carry every force
    /// and moment (fewer than three, or all on a line).
    pub fn load_force_distribution(&self, position: &Vector3<f64>) -> Option<DMatrix<f64>> {
        let k = self.load_force_points.len();
        let cross = |r: &Vector3<f64>| r.cross_matrix();
        let mut a = DMatrix::zeros(6, 3 * k);
        for (i, (_, r)) in self.load_force_points.iter().enumerate() {
            a.view_mut((0, 3 * i), (3, 3)).fill_with_identity();
            a.view_mut((3, 3 * i), (3, 3)).copy_from(&cross(r));
        }
        let mut w = DMatrix::zeros(6, 3);
        w.view_mut((0, 0), (3, 3)).fill_with_identity();
        w.view_mut((3, 0), (3, 3)).copy_from(&cross(position));
        let gram = &a * a.transpose();
        // The points span every wrench if A Aᵀ is well conditioned.
        let eigenvalues = gram.clone().symmetric_eigenvalues();
        let (low, high) = (eigenvalues.min(), eigenvalues.max());
        if k < 3 || !(low > 1e-10 * high) {
            return None;
        }
        let solved = gram.cholesky()?.solve(&w);
        Some(a.transpose() * solved)
    }

    /// Applies a force `force` (vehicle axes) \[N\] at `position` on the vehicle body (its
    /// frame) \[m\], spread over the head and motor points
    /// ([`OpenLoopPlant::load_force_distribution`]); a zero force removes it. False, and
    /// nothing applied, if the points cannot carry it.
    pub fn set_load_force(&mut self, position: &Vector3<f64>, force: &Vector3<f64>) -> bool {
        match self.load_force_distribution(position) {
            Some(d) => {
                self.spread_load_force(&d, force);
                true
            }
            None => false,
        }
    }

    /// As [`OpenLoopPlant::set_load_force`] with the distribution D of the load point
    /// computed once ([`OpenLoopPlant::load_force_distribution`]): for a caller that sets the
    /// force often at one point (an FMU's input, set at every communication point).
    pub fn spread_load_force(&mut self, distribution: &DMatrix<f64>, force: &Vector3<f64>) {
        self.sim.workspace.forget_first_stage();
        if *force == Vector3::zeros() {
            self.sim.plant.held.point_forces.clear();
            return;
        }
        let shares = distribution * nalgebra::DVector::from_column_slice(force.as_slice());
        self.sim.plant.held.point_forces = self
            .load_force_points
            .iter()
            .enumerate()
            .map(|(i, (p, _))| {
                (*p, Vector3::new(shares[3 * i], shares[3 * i + 1], shares[3 * i + 2]))
            })
            .collect();
    }

    /// The stops' contact state, one per head.
    pub fn contacts(&self) -> &[Contact] {
        &self.sim.plant.held.contacts
    }

    /// Sets the stops' contact state (a state saved by [`OpenLoopPlant::contacts`]). Panics
    /// if there is not one per head.
    pub fn set_contacts(&mut self, contacts: &[Contact]) {
        self.sim.workspace.forget_first_stage();
        self.sim.plant.held.contacts.copy_from_slice(contacts);
    }

    fn load_state(&mut self, x: &[f64]) {
        let n = self.state_dimension();
        assert_eq!(x.len(), n, "a state of {n} components");
        let own = self.own;
        self.full[..own].copy_from_slice(&x[..own]);
        self.full[own + 1..].copy_from_slice(&x[own..]);
        self.sim.plant.forget_sampled_state();
    }

    /// x from the plant's own layout `full` (the speed controller's integral left out).
    fn store_state(own: usize, full: &[f64], x: &mut [f64]) {
        x[..own].copy_from_slice(&full[..own]);
        x[own..].copy_from_slice(&full[own + 1..]);
    }

    /// x' = f(t, x) with the inputs and contacts held now (`dx` of x's length). Fails where
    /// a run would: a magnet beyond its model's range, a rate that is not finite.
    pub fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        self.load_state(x);
        self.sim.plant.derivative_at(t, &self.full, &mut self.full_rates)?;
        if self.full_rates.iter().any(|v| !v.is_finite()) {
            return Err(self.sim.plant.rate_not_finite(t, &self.full_rates));
        }
        Self::store_state(self.own, &self.full_rates, dx);
        Ok(())
    }

    /// What the sensors and the drive see at (t, x).
    pub fn outputs(&mut self, t: f64, x: &[f64]) -> Result<PlantOutputs, SimError> {
        self.load_state(x);
        let observation = self.sim.plant.observe(t, &self.full)?;
        let (theta, turns) = (self.sim.plant.theta(), self.turns());
        Ok(PlantOutputs {
            air_gaps: observation.air_gap,
            lateral_offsets: observation.lateral_offset,
            currents: x[theta..self.own].iter().map(|t| t / turns).collect(),
            speed: observation.speed,
        })
    }

    /// The event indicators at x, [`EVENT_INDICATORS_PER_HEAD`] per head, in metres, each
    /// positive while the head's contact state holds and at or below zero exactly where
    /// [`OpenLoopPlant::update_contacts`] would change it (`Stops::next_contact`): free, a stop
    /// is entered where the gap passes it and its spring-damper would push, so the indicator
    /// of the lower stop is max(lower_gap - delta, -F_lower / k) and that of the upper stop
    /// max(delta - upper_gap, F_upper / k); on a stop, it is left where the contact force
    /// F / k changes sign (the other indicator is 1).
    pub fn event_indicators(&mut self, x: &[f64], out: &mut [f64]) {
        self.load_state(x);
        let stops = self.sim.plant.model.stops;
        let gaps = self.sim.plant.gaps(&self.full).to_vec();
        for ((indicators, &(gap, rate)), contact) in
            out.chunks_mut(EVENT_INDICATORS_PER_HEAD).zip(&gaps).zip(&self.sim.plant.held.contacts)
        {
            // The contact forces as the stops' deflections (m): comparable with the gaps.
            let lower = stops.force(Contact::Lower, gap, rate) / stops.stiffness;
            let upper = stops.force(Contact::Upper, gap, rate) / stops.stiffness;
            let pair = match contact {
                Contact::None => {
                    [(stops.lower_gap - gap).max(-lower), (gap - stops.upper_gap).max(upper)]
                }
                Contact::Lower => [lower, 1.0],
                Contact::Upper => [1.0, -upper],
            };
            indicators.copy_from_slice(&pair);
        }
    }

    /// Changes the contacts that x calls for (a stop reached or left); true if one changed.
    pub fn update_contacts(&mut self, x: &[f64]) -> bool {
        self.load_state(x);
        let before = self.sim.plant.held.contacts.clone();
        self.sim.plant.switch(&self.full);
        self.sim.workspace.forget_first_stage();
        before != self.sim.plant.held.contacts
    }

    /// The contacts of a state set from outside: free, then every stop that x presses into
    /// (as an integration reaching x would have found it).
    pub fn settle_contacts(&mut self, x: &[f64]) {
        self.sim.plant.held.contacts.fill(Contact::None);
        self.update_contacts(x);
    }

    /// The exact Jacobian at (t, x) with the inputs and contacts held now ([`PlantJacobian`]:
    /// A, B by the voltages, and by the drive's force, C of the air gaps, the lateral
    /// offsets' and the speed's rows).
    pub fn jacobian(&mut self, t: f64, x: &[f64]) -> Result<PlantJacobian, SimError> {
        self.load_state(x);
        self.sim.plant.jacobian(t, &self.full, None)
    }

    /// Integrates x from `t` to `t_end` with the inputs held, by the scenario's integration
    /// (RK4 steps of at most [`OpenLoopPlant::max_step`]), locating every contact change by
    /// bisection. On an error x is where the integration stopped.
    pub fn advance(&mut self, t: f64, x: &mut [f64], t_end: f64) -> Result<(), SimError> {
        self.load_state(x);
        self.sim.x.clone_from(&self.full);
        self.sim.time = t;
        let result = self.sim.advance(t_end);
        Self::store_state(self.own, &self.sim.x, x);
        result
    }

    /// The plant itself.
    pub fn plant(&self) -> &Plant {
        &self.sim.plant
    }
}
