//! Models of the conveyor's parts, the blocks of the paper's Fig. 9 around the rigid body.
#![warn(missing_docs)]

pub mod controller;
pub mod drive;
pub mod encoder;
pub mod guideway;
pub mod magnet;
pub mod stops;
