//! The first stage of the pipeline: a vehicle's geometry file, and the JSON reader every input
//! file of the project goes through.
//!
//! A geometry names the vehicle's mass and inertia tensor about its reference point O and the
//! body-frame points where forces act (support magnets, motors, light barriers, sensors).
//! Everything downstream (the CAS, the generated and run-time dynamics, the simulation) starts
//! from a [`Geometry`]. Errors in any input file are [`InputError`]s that name the file, the
//! field (`points[3].position`) and the reason.
//!
//! ```
//! use maglev_geometry::{Geometry, PointKind};
//!
//! let geometry = Geometry::parse(
//!     "inline.json".as_ref(),
//!     r#"{ "name": "puck", "vehicle": { "mass": 2.0,
//!            "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]] },
//!          "points": [ { "name": "pad", "kind": "support_magnet", "position": [0, 0, -0.1] } ] }"#,
//! )?;
//! assert_eq!(geometry.points()[0].kind, PointKind::SupportMagnet);
//!
//! // A negative mass is refused with the file, the field and the reason.
//! let error = Geometry::parse(
//!     "bad.json".as_ref(),
//!     r#"{ "name": "puck", "vehicle": { "mass": -2.0,
//!            "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]] }, "points": [] }"#,
//! )
//! .unwrap_err();
//! assert_eq!(error.field, "vehicle.mass");
//! # Ok::<(), maglev_geometry::InputError>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod geometry;
mod input;

pub use geometry::{
    check_inertia, symmetric_eigenvalues, Body, BodyFile, DerivationOptions, Geometry,
    GeometryFile, Joint, JointFile, JointKind, OptionsFile, Point, PointFile, PointKind,
    VehicleFile, MAX_BODIES, MAX_POINTS, VEHICLE_BODY,
};
pub use input::{
    read_text, relative_to, Document, Field, InputError, Num, Seconds, MAX_INPUT_BYTES,
};

/// Standard gravity g0, the default wherever a file gives none \[m/s^2\]: gravity is
/// (0, 0, -g0) in the inertial frame.
pub const STANDARD_GRAVITY: f64 = 9.81;
