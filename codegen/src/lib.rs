//! A small computer-algebra system and code generator for the equations of motion of a rigid
//! vehicle (paper section III.A, eqs. 1-2).
#![warn(missing_docs)]

pub mod build;
pub mod geometry;
pub mod input;
