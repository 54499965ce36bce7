//! Simulation of the magnetic levitation conveyor vehicle of the paper: the plant of Fig. 9
//! (the vehicle's equations of motion, eq. 2, from `maglev-dynamics`, the magnets with their
//! voltage equations, eq. 3, the controllers, drive, stops, guideway and encoder of
//! `maglev-plant`), the RK4 run loop aligned to controller samples and events, scenario files,
//! and the recorded [`TimeSeries`].
//!
//! A scenario is a JSON file ([`Scenario`]). [`Simulation::new`] sets it up (engine, plant,
//! controllers, initial state; a [`SetupError`] says why not), and [`Simulation::run`] is the
//! one door through which every run goes: it hands every row to a [`RowSink`] as it is
//! computed and returns a [`RunOutput`] whose [`StopReason`] says how it ended; a
//! [`RunControl`] pauses it at a time (a later call goes on), lets a signal interrupt it, and
//! reports progress. `maglev run` streams the rows into `maglev-report`'s writer, so a long run
//! needs no more memory than a short one; [`run`] keeps them in a [`TimeSeries`].
//!
//! Levitating the conveyor for 0.2 s with the analytic electromagnet, into a sink of one's own
//! that keeps the largest distance of the front-left air gap from its 2.5 mm set point:
//!
//! ```
//! use maglev_geometry::Document;
//! use maglev_sim::{Column, RecordedPoint, RowSink, RunControl, Scenario, Simulation, StopReason};
//!
//! /// The largest |air gap - 2.5 mm| of one column.
//! struct Worst { column: usize, worst: f64 }
//!
//! impl RowSink for Worst {
//!     fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> std::io::Result<()> {
//!         let name = |c: &Column| c.name(points);
//!         self.column = columns.iter().position(|c| name(c) == "air_gap.magnet_front_left").unwrap();
//!         Ok(())
//!     }
//!     fn push(&mut self, row: &[f64]) -> std::io::Result<()> {
//!         self.worst = self.worst.max((row[self.column] - 2.5e-3).abs());
//!         Ok(())
//!     }
//! }
//!
//! let geometry = concat!(env!("CARGO_MANIFEST_DIR"), "/../geometry/conveyor.json");
//! let text = format!(
//!     r#"{{ "geometry": "{geometry}", "magnet": {{ "model": "electromagnet" }},
//!          "guideway": {{ "entry_length": 10.0 }},
//!          "start": {{ "position": [-5.0, 2.5], "levitating": true }},
//!          "duration": 0.2 }}"#
//! );
//! let scenario = Scenario::from_document(&Document::parse("doc.json".as_ref(), &text)?)?;
//! let mut sink = Worst { column: 0, worst: 0.0 };
//! let output = Simulation::new(&scenario)?.run(&mut sink, &RunControl::new())?;
//! assert_eq!(output.stop, StopReason::Completed);
//! assert!(output.violations.is_empty());
//! assert!(sink.worst < 20e-6); // stays within 20 um of the set point
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

/// The dynamics and plant crates this one is built on, so that a user of `maglev-sim` alone can
/// name their types (`plant::control::ControllerDesign` of [`RunOutput::design`], ...).
pub use maglev_dynamics as dynamics;
pub use maglev_dynamics::{DynamicsEngine, EngineKind};
pub use maglev_plant as plant;

/// The README's code, compiled and run as doc tests (`cargo test --doc -p maglev-sim`).
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
struct ReadmeDoctests;

mod columns;
pub mod comfort;
mod integrator;
mod line;
mod linear_model;
mod linearize;
mod metrics;
mod scenario;
mod simulation;
mod summary;
mod timeseries;
mod violations;

pub use columns::{Column, ColumnsOf, Quantity, RecordedCounts, RecordedPoint, LAYOUT};
pub use integrator::{dormand_prince, rk4_step, AdaptiveError, Rk4Workspace, System, Tolerance};
pub use line::{is_line, LineScenario, LineVehicle, VehicleFormat, MAX_LINE_VEHICLES};
pub use linear_model::{
    linear_model, name_matches, LinearModel, LinearModelRequest, LoopKind, Mode,
};
pub use linearize::{
    check_whole_loop, closed_loop, design_closed_loop, is_neutral, left_out_states,
    levitating_at_rest, linearise_scenario, linearise_scenario_by_differences, ClosedLoop,
    Linearisation, LinearisationError, WholeLoopCheck,
};
pub use metrics::RunMetrics;
pub use scenario::{
    recorded_columns, DivergenceLimits, Engine, Event, EventFormat, EventKind, Figures,
    Integration, IntegratorFormat, IntegratorMethod, MagnetChoice, MagnetFormat, MonitorFormat,
    Scenario, ScenarioFormat, Start, StartFormat, MAX_ROWS, MAX_SAMPLES, MAX_STEPS_PER_SAMPLE,
    MAX_VALUES,
};
pub use simulation::{
    check_engine, controller_design, engine_for, engine_reason, module_suspension, run, Discard,
    Head, HeadPeaks, HeldState, LateralPeaks, Line, LineOutput, Observation, OpenLoopPlant, Plant,
    PlantJacobian, PlantOutputs, RecordedRun, RideComfort, RunControl, RunError, RunOutput,
    RunStatus, SetupError, SimError, Simulation, SpanPeaks, StopReason, EVENT_INDICATORS_PER_HEAD,
    MAX_ROWS_IN_MEMORY, MAX_SIMULATED_COORDINATES, SPERLING_STRETCH,
};
pub use summary::{AirGapSummary, HeadSummary, SETTLING_BAND};
pub use timeseries::{RowSink, Tee, TimeSeries};
pub use violations::{Violation, ViolationKind, ViolationMonitor, LEVITATION_BAND, LIFT_OFF_TIME};
