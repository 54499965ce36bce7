//! Simulation of the magnetic levitation conveyor vehicle of the paper: magnets, levitation
//! controllers, linear drive, guideway, sensors and encoder, integrator, scenarios, output
//! (the blocks of the paper's Fig. 9). ARCHITECTURE.md maps the modules.
//!
//! A scenario is a JSON file ([`scenario`]); [`simulation::run`] runs it on the dynamics of
//! its geometry and returns the time series, which [`output`] writes as CSV, summary and
//! figures. Levitating the conveyor for 0.2 s with the analytic electromagnet:
//!
//! ```
//! use maglev_geometry::Document;
//! use maglev_sim::{scenario::Scenario, simulation::run};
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

pub mod integrator;
pub mod scenario;
pub mod simulation;
pub mod timeseries;
