//! A small computer-algebra system that derives the equations of motion of a rigid vehicle
//! (paper section III.A, eqs. 1-2) and turns them into straight-line programs.
//!
//! The core is pure and deterministic: expressions are canonical polynomials in the
//! derivation's symbols ([`Expr`], [`Symbol`], exact rational [`Coef`]ficients) with the normal
//! form sin² → 1 − cos² applied on construction, so `==` is mathematical equality;
//! [`partial`] and [`time_derivative`] differentiate through named intermediates;
//! [`derive()`] projects the Newton-Euler equations about O onto the coordinates and checks its
//! own result; [`Builder`] eliminates common subexpressions into a [`Program`].
//! [`programs`] is the front door: geometry in, the two programs of a vehicle out. The tape
//! engine of `maglev-dynamics` interprets them at run time; `maglev-codegen` emits them as Rust.
//!
//! ```
//! use maglev_cas::{time_derivative, Context, Expr, Symbol};
//!
//! // The normal form makes equal expressions equal as data: sin^2 + cos^2 = 1.
//! let (s, c) = (Expr::symbol(Symbol::Sin(3)), Expr::symbol(Symbol::Cos(3)));
//! assert_eq!(s.mul(&s).add(&c.mul(&c)), Expr::int(1));
//! // d sin(alpha) / dt = cos(alpha) alpha'
//! let rate = Expr::symbol(Symbol::Rate(3));
//! assert_eq!(time_derivative(&Context::new(), &s), c.mul(&rate));
//!
//! // The whole derivation on a one-point vehicle.
//! let geometry = maglev_geometry::Geometry::parse(
//!     "inline.json".as_ref(),
//!     r#"{ "name": "puck", "vehicle": { "mass": 2.0,
//!            "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]] },
//!          "points": [ { "name": "pad", "kind": "support_magnet", "position": [0, 0, -0.1] } ] }"#,
//! )?;
//! let (_, programs) = maglev_cas::programs(&geometry)?;
//! assert_eq!(programs.equations.counts().trig, 6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod coef;
mod cse;
mod derive;
mod diff;
mod expr;
mod forward;
mod program;
mod simplify;
mod tree;
mod vehicle;

pub use coef::Coef;
pub use cse::Builder;
pub use derive::{check, derive, CheckFailed, Derivation, Vec3};
pub use diff::{partial, time_derivative, Partial, TimeDerivative};
pub use expr::{inertia_index, Context, Expander, Expr, Monomial, Symbol};
pub use forward::with_partials;
pub use program::{Counts, Instruction, Output, PointArm, PointSplit, Program};
pub use simplify::small_angle;
pub use tree::MAX_COORDINATES;
pub use vehicle::{
    counts, counts_and_equations, equation_partials, kinematics_partials, program, programs,
    state_and_force_symbols, Selection, VehiclePrograms,
};
