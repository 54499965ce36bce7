//! The engine generated at build time by `codegen` from `geometry/conveyor.json`.
//!
//! `build.rs` also generates `geometry/test-vehicle.json` (the reference-data vehicle) into
//! `$OUT_DIR/test-vehicle.rs`; only this crate's tests include it, so it is no public API.

mod conveyor {
    include!(concat!(env!("OUT_DIR"), "/conveyor.rs"));
}

pub use conveyor::Conveyor;

use crate::{Geometry, VehicleDynamics};

/// The generated engine for `geometry`, if code was generated for exactly that geometry.
pub fn generated_engine(geometry: &Geometry) -> Option<Box<dyn VehicleDynamics>> {
    Conveyor::was_generated_from(geometry)
        .then(|| Box::new(Conveyor::new()) as Box<dyn VehicleDynamics>)
}

/// Names of the geometries with engines generated into this crate.
pub const GENERATED_GEOMETRIES: [&str; 1] = [Conveyor::GEOMETRY_NAME];
