//! The closed-loop FMU: the whole scenario (its sampled controllers, speed control and
//! timeline) behind Co-Simulation's `doStep`, on the simulation's run door paused at each
//! communication point.

use std::path::Path;

use maglev_sim::{Discard, RunControl, Scenario, Simulation, StopReason};

use crate::model::{FmiVersion, Interface, Mode, Model};
use crate::plant::SCENARIO_FILE;
use crate::variables::{edited_scenario, Causality, Role, Type, Variables};
use crate::{FmuError, Snapshot};

/// The closed-loop FMU's model: a [`Simulation`] of the scenario, stepped by the importer in
/// multiples of the controller's sample; its outputs are the columns of the run's record at
/// the last communication point, its parameters every number of the scenario file.
pub struct ClosedLoopFmu {
    /// The scenario as exported (reset goes back to it).
    original: Scenario,
    /// The scenario with the parameters applied.
    scenario: Scenario,
    variables: Variables,
    sim: Simulation,
    parameters: Vec<f64>,
    scenario_changed: bool,
    fmi: FmiVersion,
    mode: Mode,
    time: f64,
    row: Vec<f64>,
    finished: bool,
}

/// The FMI unit of a column's unit (empty where it has none).
fn unit(column_unit: &'static str) -> &'static str {
    match column_unit {
        "m/s^2" => "m/s2",
        "-" => "",
        other => other,
    }
}

fn sim_error(e: impl std::fmt::Display) -> FmuError {
    FmuError::error(e.to_string())
}

impl ClosedLoopFmu {
    /// The instance of the FMU whose resources folder is `resources`.
    pub fn from_resources(resources: &Path, fmi: FmiVersion) -> Result<ClosedLoopFmu, FmuError> {
        let file = resources.join(SCENARIO_FILE);
        let scenario = Scenario::read(&file).map_err(sim_error)?;
        ClosedLoopFmu::new(scenario, fmi)
    }

    /// The closed loop of `scenario`, with the variables of version `fmi` of the standard.
    pub fn new(scenario: Scenario, fmi: FmiVersion) -> Result<ClosedLoopFmu, FmuError> {
        let sim = Simulation::new(&scenario).map_err(sim_error)?;
        let (columns, points) = sim.columns();
        let names: Vec<String> = columns.iter().map(|c| c.name(points)).collect();
        let units: Vec<&'static str> =
            columns.iter().map(|c| c.quantity().map_or("", |q| unit(q.unit()))).collect();
        let mut variables = Variables::of_closed_loop(&scenario, &names, &units);
        if fmi == FmiVersion::Three {
            variables.add_fmi3_variables(&[]);
        }
        let parameters = variables
            .list
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
            .map(|v| v.start.unwrap_or(0.0))
            .collect();
        let mut sim = sim;
        // Before initialisation ends the outputs are the start's, before its first sample.
        let row = sim.current_row().map_err(sim_error)?.to_vec();
        Ok(ClosedLoopFmu {
            original: scenario.clone(),
            scenario,
            variables,
            sim,
            parameters,
            scenario_changed: false,
            fmi,
            mode: Mode::Instantiated,
            time: 0.0,
            row,
            finished: false,
        })
    }

    /// The controller's sample period \[s\]: a communication step is a multiple of it.
    pub fn sample_period(&self) -> f64 {
        self.sim.sample_period()
    }

    /// Runs to the controller sample nearest `until` and reads the row there.
    fn run_until(&mut self, until: f64) -> Result<(), FmuError> {
        let control = RunControl::new().until(until);
        let stop = self.sim.run_to_stop(&mut Discard, &control).map_err(sim_error)?;
        match stop {
            StopReason::Paused { at } => self.time = at,
            StopReason::Completed => {
                self.time = self.scenario.duration();
                self.finished = true;
            }
            StopReason::Failed(e) => {
                self.finished = true;
                return Err(FmuError::error(format!("the run failed: {e}")));
            }
            StopReason::Interrupted { at } => self.time = at,
        }
        self.row.copy_from_slice(self.sim.current_row().map_err(sim_error)?);
        Ok(())
    }

    /// The mode of a snapshot of this model, or why it is not one.
    fn parse_snapshot(&self, snapshot: &Snapshot) -> Result<Mode, FmuError> {
        let mode = crate::plant::MODES.get(snapshot.mode as usize).copied();
        let Some(mode) = mode.filter(|_| snapshot.kind == self.kind()) else {
            return Err(FmuError::error("the state is not of this FMU"));
        };
        if snapshot.parameters != self.parameters {
            return Err(FmuError::error(
                "the state was saved with other scenario parameters than this instance's",
            ));
        }
        if !(snapshot.time >= 0.0 && snapshot.time <= self.scenario.duration()) {
            return Err(FmuError::error(format!(
                "the state's time {} s is outside the scenario",
                snapshot.time
            )));
        }
        Ok(mode)
    }

    fn set_value(&mut self, reference: u32, value: f64) -> Result<(), FmuError> {
        let variable = self.variables.get(reference)?.clone();
        if !value.is_finite() {
            return Err(FmuError::error(format!("`{}`: {value} is not finite", variable.name)));
        }
        match variable.role {
            Role::Parameter(i)
                if matches!(self.mode, Mode::Instantiated | Mode::Initialization) =>
            {
                if self.parameters[i] != value {
                    self.parameters[i] = value;
                    self.scenario_changed = true;
                }
                Ok(())
            }
            _ => Err(FmuError::error(format!(
                "`{}` cannot be set in {:?} mode",
                variable.name, self.mode
            ))),
        }
    }
}

impl Model for ClosedLoopFmu {
    fn kind(&self) -> &'static str {
        "closed-loop"
    }

    fn variables(&self) -> &Variables {
        &self.variables
    }

    fn mode(&self) -> Mode {
        self.mode
    }

    fn interface(&self) -> Interface {
        Interface::CoSimulation
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn state_count(&self) -> usize {
        0
    }

    fn event_indicator_count(&self) -> usize {
        0
    }

    fn finished(&self) -> bool {
        self.finished
    }

    /// The closed loop's state is where its run has got to: its time (with the parameters and
    /// mode). The run is deterministic (its noise seeded), so restoring replays it from the
    /// start to that time, which gives the same state bit for bit at a cost that grows with
    /// the time (a second of the ride takes about 7 ms here).
    fn snapshot(&self) -> Result<Snapshot, FmuError> {
        let mode = crate::plant::MODES.iter().position(|m| *m == self.mode).unwrap_or(0);
        Ok(Snapshot::of_closed_loop(self.time, self.parameters.clone(), mode as u8))
    }

    fn check_snapshot(&self, snapshot: &Snapshot) -> Result<(), FmuError> {
        self.parse_snapshot(snapshot).map(|_| ())
    }

    fn restore(&mut self, snapshot: &Snapshot) -> Result<(), FmuError> {
        let mode = self.parse_snapshot(snapshot)?;
        // The same scenario as the instance runs (its parameters applied) from the start.
        self.sim = Simulation::new(&self.scenario).map_err(sim_error)?;
        self.finished = false;
        self.time = 0.0;
        if matches!(mode, Mode::Step | Mode::Terminated) {
            self.run_until(snapshot.time)?;
        } else {
            self.row.copy_from_slice(self.sim.current_row().map_err(sim_error)?);
        }
        self.mode = mode;
        Ok(())
    }

    fn setup_experiment(&mut self, start_time: f64) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Instantiated], "setupExperiment")?;
        if start_time != 0.0 {
            return Err(FmuError::error(format!(
                "the scenario starts at t = 0 s, not at the start time {start_time} s"
            )));
        }
        Ok(())
    }

    fn enter_initialization(&mut self) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Instantiated], "enterInitializationMode")?;
        self.mode = Mode::Initialization;
        Ok(())
    }

    /// The parameters take effect (the simulation set up again if one changed), then the run
    /// takes its first controller sample: the outputs are the run's first row.
    fn exit_initialization(&mut self) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Initialization], "exitInitializationMode")?;
        if self.scenario_changed {
            let edited = edited_scenario(&self.original, &self.variables, &self.parameters)?;
            let sim = Simulation::new(&edited).map_err(sim_error)?;
            if sim.columns().0.len() != self.row.len() {
                return Err(FmuError::error(
                    "the parameters changed the record's columns; export the FMU again",
                ));
            }
            self.sim = sim;
            self.scenario = edited;
            self.scenario_changed = false;
        }
        self.run_until(0.0)?;
        self.mode = Mode::Step;
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), FmuError> {
        self.mode = Mode::Terminated;
        Ok(())
    }

    fn reset(&mut self) -> Result<(), FmuError> {
        *self = ClosedLoopFmu::new(self.original.clone(), self.fmi)?;
        Ok(())
    }

    fn get_real(&mut self, reference: u32) -> Result<f64, FmuError> {
        let variable = self.variables.typed(reference, Type::Real)?;
        match variable.role {
            Role::Column(i) => Ok(self.row[i]),
            Role::Parameter(i) => Ok(self.parameters[i]),
            Role::Time => Ok(self.time),
            _ => unreachable!("a closed loop has columns, parameters and time"),
        }
    }

    fn set_real(&mut self, reference: u32, value: f64) -> Result<(), FmuError> {
        self.variables.typed(reference, Type::Real)?;
        self.set_value(reference, value)
    }

    fn get_integer(&mut self, reference: u32) -> Result<i64, FmuError> {
        let variable = self.variables.typed(reference, Type::Integer)?;
        let Role::Parameter(i) = variable.role else { unreachable!("integers are parameters") };
        Ok(self.parameters[i] as i64)
    }

    fn set_integer(&mut self, reference: u32, value: i64) -> Result<(), FmuError> {
        self.variables.typed(reference, Type::Integer)?;
        self.set_value(reference, value as f64)
    }

    /// Runs the scenario from `time` over `step`, a multiple of the controller's sample: the
    /// controllers, the timeline's events and the drive act as in `maglev run`, and the
    /// outputs are the row the run records at the new time.
    fn do_step(&mut self, time: f64, step: f64) -> Result<(), FmuError> {
        crate::model::require(self.mode, &[Mode::Step], "doStep")?;
        let ts = self.sim.sample_period();
        let samples = step / ts;
        if !(samples.round() >= 1.0) || (samples - samples.round()).abs() > 1e-6 {
            return Err(FmuError::error(format!(
                "the communication step {step} s is not a positive multiple of the controller's \
                 sample {ts} s"
            )));
        }
        if (time - self.time).abs() > 1e-9 * ts.max(self.time.abs()) {
            return Err(FmuError::error(format!(
                "doStep from t = {time} s, but the FMU is at t = {} s",
                self.time
            )));
        }
        // From where the FMU is (the importer's sum of steps may differ in its last bits).
        let end = self.time + samples.round() * ts;
        if self.finished || end > self.scenario.duration() + 0.5 * ts {
            return Err(FmuError::discard(format!(
                "the scenario ends at t = {} s; a step to {end} s goes beyond it",
                self.scenario.duration()
            )));
        }
        self.run_until(end)
    }
}
