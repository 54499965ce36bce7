//! A small computer-algebra system and code generator for the equations of motion of a rigid
//! vehicle (paper section III.A, eqs. 1-2).
#![warn(missing_docs)]

pub mod build;
pub mod coef;
pub mod cse;
pub mod derive;
pub mod diff;
pub mod emit;
pub mod expr;
pub mod generate;
pub mod geometry;
pub mod input;
pub mod program;
pub mod simplify;
