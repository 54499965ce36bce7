//! A small computer-algebra system and code generator for the equations of motion of a rigid
//! vehicle (paper section III.A, eqs. 1-2).
//!
//! The core is pure and deterministic: [`expr`] (canonical polynomials in the derivation's
//! symbols), [`simplify`] (sin^2 + cos^2 = 1, small angles), [`diff`] (partial and total time
//! derivatives), [`derive`](mod@derive) (Newton-Euler projection: M, k, g, point kinematics, self-checks),
//! [`cse`] and [`program`] (straight-line code), [`emit`] (Rust). [`build`] is the entry
//! point for build scripts; [`geometry`] and [`input`] read files.
//!
//! ```
//! use codegen::expr::{Context, Expr, Symbol};
//!
//! // The normal form makes equal expressions equal as data: sin^2 + cos^2 = 1.
//! let (s, c) = (Expr::symbol(Symbol::Sin(3)), Expr::symbol(Symbol::Cos(3)));
//! assert_eq!(s.mul(&s).add(&c.mul(&c)), Expr::int(1));
//! // d sin(alpha) / dt = cos(alpha) alpha'
//! let rate = Expr::symbol(Symbol::Rate(3));
//! assert_eq!(codegen::diff::time_derivative(&Context::new(), &s), c.mul(&rate));
//!
//! // The whole generator on a one-point vehicle.
//! let geometry = codegen::geometry::Geometry::parse(
//!     "inline.json".as_ref(),
//!     r#"{ "name": "puck", "vehicle": { "mass": 2.0,
//!            "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]] },
//!          "points": [ { "name": "pad", "kind": "support_magnet", "position": [0, 0, -0.1] } ] }"#,
//! )?;
//! let generated = codegen::generate::generate(&geometry, &Default::default())?;
//! assert!(generated.code.contains("impl dynamics::VehicleDynamics for Vehicle"));
//! assert_eq!(generated.summary.equations.trig, 6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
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
