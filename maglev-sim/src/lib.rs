//! Simulation of the magnetic levitation conveyor vehicle of the paper: the plant of Fig. 9
//! (the rigid body of eq. 2 from `maglev-dynamics`, the magnets with their voltage equations,
//! eq. 3, the controllers, drive, stops, guideway and encoder of `maglev-plant`), the RK4 run
//! loop aligned to controller samples and events, scenario files, and the recorded
//! [`TimeSeries`].
//!
//! A scenario is a JSON file ([`Scenario`]); [`run`] runs it on the dynamics of its geometry
//! and returns the time series, which `maglev-report` writes as CSV, summary and figures;
//! [`run_streaming`] hands every row to a [`RowSink`] as it is computed instead (`maglev run`
//! writes the CSV that way, so a long run needs no more memory than a short one).
//! Levitating the conveyor for 0.2 s with the analytic electromagnet:
//!
//! ```
//! use maglev_geometry::Document;
//! use maglev_sim::{run, Scenario};
//!
//! let geometry = concat!(env!("CARGO_MANIFEST_DIR"), "/../geometry/conveyor.json");
//! let text = format!(
//!     r#"{{ "geometry": "{geometry}", "magnet": {{ "model": "electromagnet" }},
//!          "guideway": {{ "entry_length": 10.0 }},
//!          "start": {{ "position": [-5.0, 2.5], "levitating": true }},
//!          "duration": 0.2 }}"#
//! );
//! let scenario = Scenario::from_document(&Document::parse("doc.json".as_ref(), &text)?)?;
//! let out = run(&scenario, &mut |_| {})?;
//! assert!(out.error.is_none());
//! let gap = out.record.column("air_gap.magnet_front_left").unwrap();
//! assert!(gap.iter().all(|g| (g - 2.5e-3).abs() < 20e-6)); // stays at the 2.5 mm set point
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

/// The dynamics and plant crates this one is built on, so that a user of `maglev-sim` alone can
/// name their types (`plant::ControllerDesign` of [`RunOutput::design`], ...).
pub use maglev_dynamics as dynamics;
pub use maglev_plant as plant;

mod columns;
mod integrator;
mod linearize;
mod metrics;
mod scenario;
mod simulation;
mod timeseries;
mod violations;

pub use columns::{Column, Quantity, RecordedPoint};
pub use integrator::{dormand_prince, AdaptiveError, System, Tolerance};
pub use linearize::{
    closed_loop, design_closed_loop, levitating_at_rest, linearise_scenario, ClosedLoop,
    Linearisation,
};
pub use metrics::{Metrics, RunMetrics};
pub use scenario::{
    recorded_columns, Engine, Event, EventFormat, EventKind, Figures, Integration,
    IntegratorFormat, IntegratorMethod, MagnetChoice, MagnetFormat, MonitorFormat, Scenario,
    ScenarioFormat, Start, StartFormat, MAX_ROWS, MAX_SAMPLES, MAX_STEPS_PER_SAMPLE, MAX_VALUES,
};
pub use simulation::{
    check_engine, check_tree_engine, controller_design, engine_for, module_suspension, run,
    run_interruptible, run_streaming, run_streaming_with_engine, run_with_engine,
    run_with_tree_engine, tree_engine_for, Head, HeadPeaks, Plant, RunOutput, SimError, Simulation,
    StreamError, CUSTOM_ENGINE, MAX_ROWS_IN_MEMORY,
};
pub use timeseries::{RowSink, TimeSeries};
pub use violations::{
    DivergenceLimits, Violation, ViolationKind, ViolationMonitor, LEVITATION_BAND, LIFT_OFF_TIME,
};
