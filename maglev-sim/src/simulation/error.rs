//! What can go wrong: a scenario that cannot be set up ([`SetupError`]), a run whose sink
//! failed ([`RunError`]), and the cause of a run that stopped early ([`SimError`], carried by
//! [`StopReason::Failed`](crate::StopReason::Failed): a failed run still returns what it
//! computed).

use std::fmt;
use std::path::PathBuf;

use maglev_plant::{
    control::ControllerError, control::DesignError, control::SampledLoopError,
    track::InvalidEncoder,
};

use crate::violations::{Violation, ViolationKind};

/// Why a run stopped early: when and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SimError {
    /// Simulated time at which the run stopped \[s\].
    pub time: f64,
    /// What happened.
    pub cause: String,
    /// The limit whose breaking stopped the run, if one did: a state that diverged
    /// ([`ViolationKind::Diverged`], see [`DivergenceLimits`](crate::DivergenceLimits)). [`RunOutput::violations`](crate::RunOutput::violations) lists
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
    pub(crate) fn diverged(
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

/// Why a scenario could not be set up for a run: nothing was simulated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// The scenario asks for generated code that was not built for its geometry.
    #[error(
        "{file}: field `engine`: \"generated\" was requested but code was generated only for \
         {available:?}; use \"tape\""
    )]
    NotGenerated {
        /// The scenario file.
        file: PathBuf,
        /// The geometries generated code exists for.
        available: Vec<&'static str>,
    },
    /// The tree has more coordinates than a run takes ([`crate::MAX_SIMULATED_COORDINATES`]).
    #[error(
        "{file}: field `geometry`: the geometry `{geometry}` has {coordinates} coordinates; a \
         run takes trees of at most {limit} (the vehicle's six and {joints} joints) on every \
         engine: the tape and generated engines' CAS derives at most that many, and the \
         recursive engine's mass matrix of a chain is dense, its factorisation n^3/3 operations \
         an evaluation (0.4 s at 1 030 coordinates: hours a simulated second). `maglev \
         dynamics --engine reference` evaluates larger trees", joints = limit - 6
    )]
    TooManyCoordinates {
        /// The scenario file.
        file: PathBuf,
        /// The geometry's name.
        geometry: String,
        /// Its coordinates, the vehicle's six and the joints'.
        coordinates: usize,
        /// The most the CAS derives.
        limit: usize,
    },
    /// The CAS could not derive (or refused its self-check of) the geometry's equations for
    /// the tape engine.
    #[error("{0}")]
    Derivation(#[source] maglev_dynamics::CheckFailed),
    /// The scenario asks for the compiled engine (`"engine": "compiled"`), and the geometry's
    /// programs could not be compiled to machine code here.
    #[error("{file}: field `engine`: \"compiled\" cannot run here: {reason}; use \"tape\", which interprets the same equations")]
    Compiler {
        /// The scenario file.
        file: PathBuf,
        /// Why (from Cranelift, or a build without the compiler).
        reason: String,
    },
    /// An engine given by the caller is not of the scenario's geometry.
    #[error("{reason}")]
    EngineMismatch {
        /// The first difference, with the engine and the geometry file named.
        reason: String,
    },
    /// No controller could be designed for the vehicle (the message starts with "controller
    /// design: ").
    #[error("{0}")]
    Design(#[source] DesignError),
    /// The design's sampled closed loop is unstable, or cannot be built.
    #[error("field `{field}`: {source}{note}")]
    SampledLoop {
        /// `controller.poles` (unstable) or `controller.sample_frequency` (invalid).
        field: &'static str,
        /// What is wrong with the loop (boxed: it carries the loop's eigenvalues).
        #[source]
        source: Box<SampledLoopError>,
        /// What the per-head plant was, where that explains the loop.
        note: String,
    },
    /// A controller setting is out of its domain.
    #[error("controller: {0}")]
    Controller(#[source] ControllerError),
    /// The light barriers' encoder cannot be set up on this guideway.
    #[error("encoder: {0}")]
    Encoder(#[source] InvalidEncoder),
    /// The scenario's rails have a feature that the part asked for does not take yet (joints,
    /// `guideway.irregularity.joints`).
    #[error("{file}: field `{field}`: {what} does not take it yet; run the scenario with `maglev run`, or remove the field")]
    NonIdealRails {
        /// The scenario file.
        file: PathBuf,
        /// The field: `guideway.irregularity.joints`.
        field: &'static str,
        /// The part: the open-loop plant of the FMU and the Python package.
        what: &'static str,
    },
    /// A vehicle of a line could not be set up.
    #[error("vehicle `{name}`: {source}")]
    Vehicle {
        /// Its name in the line.
        name: String,
        /// Why.
        #[source]
        source: Box<SetupError>,
    },
    /// The start the scenario asks for does not exist (a vehicle that cannot rest on its
    /// stops, a tree without a static equilibrium near the set point).
    #[error("{reason}")]
    Start {
        /// Why, with the file and field where the scenario names them.
        reason: String,
    },
}

/// Why a run returned no [`RunOutput`](crate::RunOutput).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scenario could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The sink failed (a full disk, say); the run stopped at that row.
    #[error("cannot write the rows: {0}")]
    Sink(#[source] std::io::Error),
    /// A run kept in memory ([`run`](crate::run)) would hold more rows than
    /// [`MAX_ROWS_IN_MEMORY`](crate::MAX_ROWS_IN_MEMORY) or more numbers than
    /// [`MAX_VALUES`](crate::MAX_VALUES).
    #[error(
        "{file}: `duration`: {duration} s at an output rate of {output_rate} Hz is {rows} rows of \
         {columns} columns, more than a run keeps in memory ({limit} rows, {max_values:.1e} \
         numbers); lower `output_rate`, or stream the rows (`Simulation::run` into a \
         `RowSink`, as `maglev run` does)", max_values = crate::MAX_VALUES
    )]
    TooManyRows {
        /// The scenario file.
        file: PathBuf,
        /// Its duration \[s\].
        duration: f64,
        /// Its output rate \[Hz\].
        output_rate: f64,
        /// The rows it would record.
        rows: u64,
        /// The columns of a row.
        columns: usize,
        /// The most a run keeps in memory.
        limit: usize,
    },
}
