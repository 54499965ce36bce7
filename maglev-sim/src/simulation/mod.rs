//! The vehicle simulation (paper Fig. 9): the vehicle's dynamics (any engine, rigid or tree),
//! support magnets with their voltage equations (eq. 3), levitation controllers (Fig. 7),
//! linear drive (eq. 4 normal force, propulsion), mechanical stops, guideway, encoder and
//! integrator, run by one door: [`Simulation::run`].
//!
//! One job a file: `plant.rs` (the continuous plant and its state x), `loads.rs` (the forces
//! at one state), `engine.rs` (which engine, and whether a given one fits), `design.rs` (the
//! controllers' design), `setup.rs` and `start.rs` (building a simulation and its initial
//! state), `record.rs` (the columns of a row and how each is read), `run.rs` (the run loop,
//! [`RunControl`], [`RunOutput`], [`StopReason`]), `jacobian.rs` (the plant's exact
//! Jacobian), `open_loop.rs` ([`OpenLoopPlant`]: the plant driven from outside), `error.rs`.
//!
//! Discrete state: the held controller voltages, the contact state of every stop, the
//! propulsion phase, the load. The run steps from controller sample to controller sample (and
//! to every timeline event in between) with RK4; contact changes and the end of a
//! constant-force drive phase are located by bisection so that they fall between steps.

mod comfort_watch;
mod design;
mod engine;
mod error;
mod jacobian;
mod line;
mod loads;
mod open_loop;
mod plant;
mod record;
mod run;
mod setup;
mod span_peaks;
mod start;

pub use comfort_watch::{RideComfort, SPERLING_STRETCH};
pub use design::{controller_design, module_suspension};
pub use engine::{check_engine, engine_for, engine_reason, MAX_SIMULATED_COORDINATES};
pub use error::{RunError, SetupError, SimError};
pub use jacobian::PlantJacobian;
pub use line::{Line, LineOutput};
pub use open_loop::{OpenLoopPlant, PlantOutputs, EVENT_INDICATORS_PER_HEAD};
pub use plant::{Head, HeldState, Observation, Plant};
pub use run::{
    run, Discard, HeadPeaks, RecordedRun, RunControl, RunOutput, RunStatus, StopReason,
    MAX_ROWS_IN_MEMORY,
};
pub use span_peaks::{LateralPeaks, SpanPeaks};

use maglev_dynamics::{DynamicsEngine, EngineKind, InertialParameters, Vector3};
use maglev_plant::{
    control::ControllerDesign, control::LevitationController, drive::Propulsion, track::Encoder,
};

use crate::columns::{Column, RecordedPoint};
use crate::integrator::{dormand_prince, locate_crossing, rk4_step, AdaptiveError, Rk4Workspace};
use crate::scenario::{Event, EventKind, Integration, Scenario};
use crate::summary::RunObserver;
use comfort_watch::ComfortWatch;
use run::Progress;
use span_peaks::SpanWatch;

/// A scenario set up to run: the plant of its geometry on a dynamics engine, one controller
/// per head designed for it, the initial state, and where the run has got to. Made by
/// [`Simulation::new`] (or [`Simulation::with_engine`]), driven by [`Simulation::run`], which
/// may be called again to go on from where a run paused ([`RunControl::until`]).
pub struct Simulation {
    pub(crate) plant: Plant,
    /// One controller per head.
    pub(crate) controllers: Vec<LevitationController>,
    /// The design the controllers run.
    pub(crate) design: ControllerDesign,
    /// Continuous state.
    pub(crate) x: Vec<f64>,
    /// Time \[s\].
    pub(crate) time: f64,
    pub(crate) base_parameters: InertialParameters,
    pub(crate) sample_period: f64,
    pub(crate) integration: Integration,
    pub(crate) workspace: Rk4Workspace,
    pub(crate) x0: Vec<f64>,
    /// Number of located state events (contact changes, drive-phase ends).
    pub(crate) state_events: usize,
    /// How the dynamics engine computes.
    pub(crate) engine_kind: EngineKind,
    /// The position encoder (paper III.E), if the geometry has light barriers.
    pub(crate) encoder: Option<Encoder>,
    /// Geometry indices of the light barriers, in encoder order.
    pub(crate) barrier_points: Vec<usize>,
    pub(crate) barrier_positions: Vec<Vector3<f64>>,
    pub(crate) barrier_velocities: Vec<Vector3<f64>>,
    /// The row being recorded (kept so that a row needs no allocation).
    pub(crate) row_buffer: Vec<f64>,
    /// Centre-line position of O at the start, and the mean centre-line equivalent of the
    /// barriers' homed arc lengths.
    pub(crate) encoder_home: (f64, f64),
    /// What every column of a row holds, in order: its quantity and the index of its point
    /// within its group of [`LAYOUT`](crate::LAYOUT) (`RecordedCounts::sources`).
    pub(crate) row_sources: Vec<(crate::Quantity, usize)>,
    /// The scenario's events, in time order.
    pub(crate) timeline: Vec<Event>,
    /// Controller samples of the whole run, and samples per recorded row.
    pub(crate) samples: u64,
    pub(crate) every: u64,
    /// Where the run has got to (sample, next event, peaks, how it ended).
    pub(crate) progress: Progress,
    /// The columns of every row and the points they refer to.
    pub(crate) columns: Vec<Column>,
    pub(crate) points: Vec<RecordedPoint>,
    /// Names of the support magnets, in column order.
    pub(crate) head_names: Vec<String>,
    /// The violations, metrics and air-gap summary, gathered row by row.
    pub(crate) observer: RunObserver,
    /// On flexible rails, the spans' peaks, gathered row by row (a line's vehicle has none:
    /// the line gathers them under all its vehicles).
    span_watch: Option<SpanWatch>,
    /// The carriage's ride comfort, gathered row by row.
    comfort_watch: ComfortWatch,
    /// The scenario file, for messages.
    pub(crate) scenario_file: std::path::PathBuf,
}

impl Simulation {
    /// Sets up a scenario's plant, controllers and initial state, on the engine the scenario
    /// asks for ([`engine_for`]).
    pub fn new(scenario: &Scenario) -> Result<Simulation, SetupError> {
        let (engine, kind) = engine_for(scenario)?;
        Self::setup(scenario, engine, kind)
    }

    /// As [`Simulation::new`], but the vehicle runs on `engine`: say the code another crate
    /// generated at build time for its own geometry (`codegen::generate_vehicle`; the
    /// generated type converts into a [`DynamicsEngine`]), or a tree engine for a geometry
    /// without bodies (which then runs through the multibody path with 6 coordinates and
    /// records the columns of a single body). The scenario's `engine` field is ignored; the
    /// engine must fit the scenario's geometry ([`check_engine`]), mass and inertia come from
    /// the scenario's geometry. The run reports the engine as `custom`.
    pub fn with_engine(
        scenario: &Scenario,
        engine: impl Into<DynamicsEngine>,
    ) -> Result<Simulation, SetupError> {
        let engine = engine.into();
        check_engine(scenario, &engine)?;
        Self::setup(scenario, engine, EngineKind::Custom)
    }

    /// The plant (the continuous model between the voltages and x').
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, to evaluate at states of one's own ([`Plant::observe`]). The next step of
    /// a run evaluates its first stage afresh.
    pub fn plant_mut(&mut self) -> &mut Plant {
        self.workspace.forget_first_stage();
        &mut self.plant
    }

    /// The controller design every head's controller runs.
    pub fn design(&self) -> &ControllerDesign {
        &self.design
    }

    /// The continuous state now (module documentation of [`Plant`] for its layout).
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The simulated time now \[s\].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// How the dynamics engine computes.
    pub fn engine_kind(&self) -> EngineKind {
        self.engine_kind
    }

    /// The position encoder (paper III.E), if the geometry has light barriers.
    pub fn encoder(&self) -> Option<&Encoder> {
        self.encoder.as_ref()
    }

    /// The columns every row of the run has, and the points per-point columns refer to.
    pub fn columns(&self) -> (&[Column], &[RecordedPoint]) {
        (&self.columns, &self.points)
    }

    /// Sets the voltage held on every coil until the next controller sample \[V\] (for a
    /// linearisation about a chosen operating point). Panics if `voltages` has not one value
    /// per head.
    pub fn hold_voltages(&mut self, voltages: &[f64]) {
        self.workspace.forget_first_stage();
        self.plant.held.voltages.copy_from_slice(voltages);
    }

    /// The controller sampling period \[s\].
    pub fn sample_period(&self) -> f64 {
        self.sample_period
    }

    /// Applies a timeline event now.
    pub(crate) fn apply(&mut self, event: &EventKind) {
        self.workspace.forget_first_stage();
        match event {
            EventKind::LevitationOn => {
                let gaps = self.plant.gaps(&self.x);
                for (c, &(g, _)) in self.controllers.iter_mut().zip(gaps) {
                    c.switch_on(self.time, g);
                }
            }
            EventKind::LevitationOff => self.controllers.iter_mut().for_each(|c| c.switch_off()),
            EventKind::LoadOn(load) => {
                self.plant.held.parameters = self.base_parameters.with_load(load)
            }
            EventKind::LoadOff => self.plant.held.parameters = self.base_parameters,
            EventKind::Propel { acceleration, until_speed } => {
                // The whole vehicle accelerates: its body with the load and every other body.
                let mass = self.plant.held.parameters.mass + self.plant.model.body_mass;
                self.plant.held.propulsion = Propulsion::ConstantForce {
                    force: mass * acceleration,
                    until_speed: *until_speed,
                }
            }
            EventKind::SpeedControl(controller) => {
                self.x[self.plant.speed_integral()] = 0.0;
                self.plant.held.propulsion = Propulsion::SpeedControl(*controller);
            }
            EventKind::PropulsionOff => self.plant.held.propulsion = Propulsion::Off,
            EventKind::SetPoint(w) => self.controllers.iter_mut().for_each(|c| c.set_set_point(*w)),
        }
    }

    /// One controller sample at the current time: every controller reads its sensors and
    /// the voltage to hold until the next sample is set.
    pub(crate) fn sample_controllers(&mut self) {
        self.workspace.forget_first_stage();
        self.plant.update_gaps(&self.x);
        for (i, c) in self.controllers.iter_mut().enumerate() {
            let gap = self.plant.work.head_gaps[i].0;
            self.plant.held.voltages[i] = c.sample(self.time, gap, self.x[self.plant.theta() + i]);
        }
        if let Some(encoder) = &mut self.encoder {
            for (k, &i) in self.barrier_points.iter().enumerate() {
                self.barrier_positions[k] = self.plant.work.sampled_kinematics[i].position;
                self.barrier_velocities[k] = self.plant.work.sampled_kinematics[i].velocity;
            }
            encoder.update(self.time, &self.barrier_positions, &self.barrier_velocities);
        }
    }

    /// Integrates to `t_end` (no timeline event or sample may lie strictly inside), locating
    /// state events ([`advance`]).
    pub(crate) fn advance(&mut self, t_end: f64) -> Result<(), SimError> {
        let mut stepper = Stepper {
            integration: self.integration,
            sample_period: self.sample_period,
            time: &mut self.time,
            x: &mut self.x,
            x0: &mut self.x0,
            workspace: &mut self.workspace,
            state_events: &mut self.state_events,
        };
        stepper.advance(&mut self.plant, t_end)
    }
}

/// A continuous system whose discrete state state events switch, as [`Stepper::advance`]
/// integrates it: one vehicle's [`Plant`], or a line of vehicles coupled through the spans.
pub(crate) trait Switched: crate::integrator::System<Error = SimError> {
    /// True if some discrete state is wrong for x (a stop contact begins or ends, a drive
    /// phase reached its speed).
    fn needs_switch(&mut self, x: &[f64]) -> bool;
    /// Applies the discrete switches that x calls for.
    fn switch(&mut self, x: &[f64]);
    /// The error of a state x at t that has diverged, if it has.
    fn diverged(&mut self, t: f64, x: &[f64]) -> Option<SimError>;
}

impl Switched for Plant {
    fn needs_switch(&mut self, x: &[f64]) -> bool {
        Plant::needs_switch(self, x)
    }
    fn switch(&mut self, x: &[f64]) {
        Plant::switch(self, x)
    }
    fn diverged(&mut self, t: f64, x: &[f64]) -> Option<SimError> {
        Plant::diverged(self, t, x)
    }
}

/// What [`Stepper::advance`] steps: a run's integration settings, and its time, state and
/// scratch, borrowed for one interval.
pub(crate) struct Stepper<'a> {
    pub(crate) integration: Integration,
    pub(crate) sample_period: f64,
    pub(crate) time: &'a mut f64,
    pub(crate) x: &'a mut Vec<f64>,
    pub(crate) x0: &'a mut Vec<f64>,
    pub(crate) workspace: &'a mut Rk4Workspace,
    /// Number of located state events (contact changes, drive-phase ends).
    pub(crate) state_events: &'a mut usize,
}

impl Stepper<'_> {
    /// Integrates `system` to `t_end` (no timeline event or sample may lie strictly inside),
    /// locating state events: RK4 in steps of at most one sample period / steps_per_sample, or
    /// one adaptive Dormand-Prince integration per interval.
    pub(crate) fn advance<S: Switched>(
        &mut self,
        system: &mut S,
        t_end: f64,
    ) -> Result<(), SimError> {
        let integration = self.integration;
        let h_max = match integration {
            Integration::Rk4 { steps_per_sample } => self.sample_period / steps_per_sample as f64,
            Integration::DormandPrince(_) => f64::INFINITY,
        };
        let step = |system: &mut S, ws: &mut Rk4Workspace, t: f64, x: &mut [f64], h: f64| {
            match integration {
                Integration::Rk4 { .. } => rk4_step(system, t, x, h, ws),
                Integration::DormandPrince(tol) => {
                    dormand_prince(system, t, t + h, x, &tol).map(|_| ()).map_err(|e| match e {
                        AdaptiveError::System(e) => e,
                        AdaptiveError::StepTooSmall(t) => {
                            SimError::new(t, "adaptive step size fell below its minimum")
                        }
                    })
                }
            }
        };
        while *self.time < t_end - 1e-12 * t_end.max(1.0) {
            let remaining = t_end - *self.time;
            let steps = (remaining / h_max - 1e-9).ceil().max(1.0);
            let h = remaining / steps;
            self.x0.clone_from(self.x);
            step(system, self.workspace, *self.time, self.x, h)?;
            if system.needs_switch(self.x) {
                // Find the first moment the discrete state must change, step there, switch.
                let t0 = *self.time;
                let resolution = (1e-9 * h).max(1e-12);
                let (ws, x0, trial) = (&mut *self.workspace, &*self.x0, &mut *self.x);
                let hit = locate_crossing(h, resolution, |dt| {
                    trial.copy_from_slice(x0);
                    step(system, ws, t0, trial, dt)?;
                    Ok::<bool, SimError>(system.needs_switch(trial))
                })?;
                self.x.copy_from_slice(self.x0);
                step(system, self.workspace, t0, self.x, hit)?;
                system.switch(self.x);
                *self.state_events += 1;
                *self.time = t0 + hit;
            } else {
                *self.time += h;
            }
            if let Some(e) = system.diverged(*self.time, self.x) {
                return Err(e);
            }
        }
        *self.time = t_end;
        Ok(())
    }
}
