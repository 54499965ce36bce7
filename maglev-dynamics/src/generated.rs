//! Engines generated at build time by `codegen` from the geometry files in `geometry/`.

mod conveyor {
    include!(concat!(env!("OUT_DIR"), "/conveyor.rs"));
}
mod test_vehicle {
    include!(concat!(env!("OUT_DIR"), "/test-vehicle.rs"));
}

pub use conveyor::Conveyor;
pub use test_vehicle::TestVehicle;

use crate::{Geometry, VehicleDynamics};

/// The generated engine for `geometry`, if code was generated for exactly that geometry.
pub fn for_geometry(geometry: &Geometry) -> Option<Box<dyn VehicleDynamics>> {
    if Conveyor::was_generated_from(geometry) {
        Some(Box::new(Conveyor::new()))
    } else if TestVehicle::was_generated_from(geometry) {
        Some(Box::new(TestVehicle::new()))
    } else {
        None
    }
}

/// Names of the geometries with generated engines.
pub const GEOMETRIES: [&str; 2] = [Conveyor::GEOMETRY_NAME, TestVehicle::GEOMETRY_NAME];
