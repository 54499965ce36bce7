//! Simulation of the magnetic levitation conveyor vehicle of the paper: magnets, levitation
//! controllers, linear drive, guideway, sensors and encoder, integrator, scenarios, output.
#![warn(missing_docs)]

pub use maglev_dynamics as dynamics;

pub mod cli;
pub mod controller;
pub mod drive;
pub mod encoder;
pub mod guideway;
pub mod integrator;
pub mod magnet;
pub mod output;
pub mod plot;
pub mod scenario;
pub mod simulation;
pub mod stops;
pub mod timeseries;
