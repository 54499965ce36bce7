//! The vehicle as a Functional Mock-up Unit (FMI 2.0) for Simulink,
//! Modelica tools, FMPy and hardware-in-the-loop rigs. docs/fmu.md is the user's guide.
//!
//! Two models: the plant ([`PlantFmu`]: Model Exchange and Co-Simulation, state events at
//! the stops, exact directional derivatives from the plant's Jacobian, state get/set and
//! serialisation) and the closed loop ([`ClosedLoopFmu`]: the whole scenario with its sampled
//! controllers and timeline, Co-Simulation). This crate is the safe part: the variables
//! ([`Variables`]), the models behind the FMI calls (the [`Model`] trait), the model
//! description and the archive ([`export`]). The C functions of the standard are in the
//! `maglev-fmu-abi` crate, a `cdylib` and the only place of `unsafe` code, which checks every
//! pointer and calls [`PlantFmu`].
//!
//! ```no_run
//! use maglev_fmu::{export, ExportOptions, FmiVersion, ModelKind};
//! let options = ExportOptions {
//!     fmi: FmiVersion::Two,
//!     model: ModelKind::Plant,
//!     binary: "target/release/libmaglev_fmu_abi.so".into(),
//! };
//! let made = export("scenarios/straight-ride.json".as_ref(), &options, "plant.fmu".as_ref())?;
//! println!("{} states, GUID {}", made.states, made.guid);
//! # Ok::<(), maglev_fmu::FmuError>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod archive;
mod closed_loop;
mod description;
mod model;
mod plant;
mod variables;

pub use archive::{export, ExportOptions, Exported, ModelKind, MODEL_FILE};
pub use closed_loop::ClosedLoopFmu;
pub use description::MODEL_IDENTIFIER;
pub use model::{FmiVersion, Interface, Mode, Model};
pub use plant::{instantiate, resource_folder, PlantFmu, Snapshot, SCENARIO_FILE};
pub use variables::{Causality, Role, Target, Type, Variable, Variables};

/// How bad an error is, in the standard's terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// The call could not be carried out at this state (a magnet beyond its range, a step
    /// that diverged); the instance is intact and the importer may try another.
    Discard,
    /// A wrong call or value; the instance may not be used further but to free it.
    Error,
}

/// An FMI call that failed: how badly, and why (file, field and reason where a file is at
/// fault).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct FmuError {
    /// How bad it is.
    pub severity: Severity,
    /// Why.
    pub message: String,
}

impl FmuError {
    /// An error: a wrong call or value.
    pub fn error(message: impl Into<String>) -> FmuError {
        FmuError { severity: Severity::Error, message: message.into() }
    }

    /// A discard: not computable at this state.
    pub fn discard(message: impl Into<String>) -> FmuError {
        FmuError { severity: Severity::Discard, message: message.into() }
    }
}
