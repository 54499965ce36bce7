//! What every FMU model answers: the calls of the standard in safe Rust, one trait for the
//! plant ([`crate::PlantFmu`]) and the closed loop ([`crate::ClosedLoopFmu`]). A call a model
//! does not support fails with an error that says so (the C layer reports `fmi2Error`).

use crate::variables::Variables;
use crate::{FmuError, Snapshot};

/// Which interface of the standard an instance serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    /// The importer integrates: derivatives, event indicators, discrete-state updates.
    ModelExchange,
    /// The FMU integrates from one communication point to the next.
    CoSimulation,
}

/// Where in the standard's state machine an instance is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Made, parameters and start values may be set.
    Instantiated,
    /// Between entering and leaving initialisation mode.
    Initialization,
    /// Model Exchange's event mode.
    Event,
    /// Model Exchange's continuous-time mode.
    ContinuousTime,
    /// Co-Simulation's step mode.
    Step,
    /// After `terminate`.
    Terminated,
}

/// The version of the standard an FMU follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    Two,
    /// FMI 3.0.
    Three,
}

impl FmiVersion {
    /// `2.0` or `3.0`, as the model description's `fmiVersion`.
    pub fn name(self) -> &'static str {
        match self {
            FmiVersion::Two => "2.0",
            FmiVersion::Three => "3.0",
        }
    }
}

/// Ok if `mode` is one of `modes`, else the error that `call` is not allowed in it.
pub(crate) fn require(mode: Mode, modes: &[Mode], call: &str) -> Result<(), FmuError> {
    if modes.contains(&mode) {
        Ok(())
    } else {
        Err(FmuError::error(format!("{call} is not allowed in {mode:?} mode")))
    }
}

/// The error of a call that `model` does not support.
fn unsupported(call: &str, model: &str) -> FmuError {
    FmuError::error(format!("{call}: not supported by the {model} FMU"))
}

/// The calls of the standard on one instance, in the order of its state machine.
pub trait Model {
    /// `plant` or `closed-loop`, for messages.
    fn kind(&self) -> &'static str;
    /// Its variables, a value reference an index.
    fn variables(&self) -> &Variables;
    /// Where in the state machine it is.
    fn mode(&self) -> Mode;
    /// The interface it serves.
    fn interface(&self) -> Interface;
    /// The time \[s\].
    fn time(&self) -> f64;
    /// Number of continuous states (0 for Co-Simulation only).
    fn state_count(&self) -> usize;
    /// Number of event indicators.
    fn event_indicator_count(&self) -> usize;
    /// The start time of the experiment \[s\].
    fn setup_experiment(&mut self, start_time: f64) -> Result<(), FmuError>;
    /// Enters initialisation mode.
    fn enter_initialization(&mut self) -> Result<(), FmuError>;
    /// Leaves initialisation mode: the parameters take effect.
    fn exit_initialization(&mut self) -> Result<(), FmuError>;
    /// Ends the simulation.
    fn terminate(&mut self) -> Result<(), FmuError>;
    /// Back to the state just after instantiation.
    fn reset(&mut self) -> Result<(), FmuError>;
    /// Reads a real variable.
    fn get_real(&mut self, reference: u32) -> Result<f64, FmuError>;
    /// Sets a real variable.
    fn set_real(&mut self, reference: u32, value: f64) -> Result<(), FmuError>;
    /// Reads an integer variable.
    fn get_integer(&mut self, reference: u32) -> Result<i64, FmuError>;
    /// Sets an integer variable.
    fn set_integer(&mut self, reference: u32, value: i64) -> Result<(), FmuError>;
    /// Co-Simulation: integrates from `time` over `step` \[s\].
    fn do_step(&mut self, time: f64, step: f64) -> Result<(), FmuError>;
    /// True once the model has nothing more to simulate (the scenario's end).
    fn finished(&self) -> bool {
        false
    }

    /// Model Exchange: sets the time \[s\].
    fn set_time(&mut self, _time: f64) -> Result<(), FmuError> {
        Err(unsupported("setTime", self.kind()))
    }
    /// Model Exchange: sets the continuous states.
    fn set_continuous_states(&mut self, _x: &[f64]) -> Result<(), FmuError> {
        Err(unsupported("setContinuousStates", self.kind()))
    }
    /// Model Exchange: the continuous states.
    fn continuous_states(&self, _out: &mut [f64]) -> Result<(), FmuError> {
        Err(unsupported("getContinuousStates", self.kind()))
    }
    /// Model Exchange: the states' nominal sizes.
    fn nominals(&self, _out: &mut [f64]) -> Result<(), FmuError> {
        Err(unsupported("getNominalsOfContinuousStates", self.kind()))
    }
    /// Model Exchange: the states' derivatives.
    fn derivatives(&mut self, _out: &mut [f64]) -> Result<(), FmuError> {
        Err(unsupported("getDerivatives", self.kind()))
    }
    /// Model Exchange: the event indicators.
    fn event_indicators(&mut self, _out: &mut [f64]) -> Result<(), FmuError> {
        Err(unsupported("getEventIndicators", self.kind()))
    }
    /// Model Exchange: enters event mode.
    fn enter_event_mode(&mut self) -> Result<(), FmuError> {
        Err(unsupported("enterEventMode", self.kind()))
    }
    /// Model Exchange: enters continuous-time mode.
    fn enter_continuous_time_mode(&mut self) -> Result<(), FmuError> {
        Err(unsupported("enterContinuousTimeMode", self.kind()))
    }
    /// Model Exchange: the discrete states at an event; true if one changed.
    fn new_discrete_states(&mut self) -> Result<bool, FmuError> {
        Err(unsupported("newDiscreteStates", self.kind()))
    }
    /// FMI 3: v_known = Jᵀ v_unknown (the adjoint derivative), exact.
    fn adjoint_derivative(
        &mut self,
        _unknowns: &[u32],
        _knowns: &[u32],
        _seed: &[f64],
        _out: &mut [f64],
    ) -> Result<(), FmuError> {
        Err(unsupported("getAdjointDerivative", self.kind()))
    }
    /// dv_unknown = J dv_known, exact.
    fn directional_derivative(
        &mut self,
        _unknowns: &[u32],
        _knowns: &[u32],
        _seed: &[f64],
        _out: &mut [f64],
    ) -> Result<(), FmuError> {
        Err(unsupported("getDirectionalDerivative", self.kind()))
    }
    /// The instance's state now.
    fn snapshot(&self) -> Result<Snapshot, FmuError> {
        Err(unsupported("getFMUstate", self.kind()))
    }
    /// Ok if `snapshot` is a state of this model (of the same kind and parameters), without
    /// going back to it.
    fn check_snapshot(&self, _snapshot: &Snapshot) -> Result<(), FmuError> {
        Err(unsupported("deserializeFMUstate", self.kind()))
    }
    /// Goes back to a state from [`Model::snapshot`].
    fn restore(&mut self, _snapshot: &Snapshot) -> Result<(), FmuError> {
        Err(unsupported("setFMUstate", self.kind()))
    }
}
