//! The engines generated at build time by `codegen`: `Conveyor` from `geometry/conveyor.json`
//! and `SprungConveyor` from `geometry/sprung-conveyor.json`.
//!
//! `build.rs` also generates fixtures (the reference-data vehicles, random trees, chains) into
//! `$OUT_DIR`; only this crate's tests and benchmarks include them, so they are no public API.

mod conveyor {
    include!(concat!(env!("OUT_DIR"), "/conveyor.rs"));
}

mod sprung_conveyor {
    include!(concat!(env!("OUT_DIR"), "/sprung-conveyor.rs"));
}

pub use conveyor::Conveyor;
pub use sprung_conveyor::SprungConveyor;

use crate::{Geometry, MultibodyDynamics, VehicleDynamics};

/// The generated engine for `geometry`, if code was generated for exactly that geometry.
pub fn generated_engine(geometry: &Geometry) -> Option<Box<dyn VehicleDynamics>> {
    Conveyor::was_generated_from(geometry)
        .then(|| Box::new(Conveyor::new()) as Box<dyn VehicleDynamics>)
}

/// The generated engine for a geometry with bodies, if code was generated for exactly that
/// geometry.
pub fn generated_tree_engine(geometry: &Geometry) -> Option<Box<dyn MultibodyDynamics>> {
    SprungConveyor::was_generated_from(geometry)
        .then(|| Box::new(SprungConveyor::new()) as Box<dyn MultibodyDynamics>)
}

/// Names of the geometries with engines generated into this crate.
pub const GENERATED_GEOMETRIES: [&str; 2] =
    [Conveyor::GEOMETRY_NAME, SprungConveyor::GEOMETRY_NAME];
