//! Models of the conveyor's parts: the blocks of the paper's Fig. 9 around the vehicle's
//! equations of motion, in four namespaces:
//!
//! - [`magnet`]: the support magnets ([`MagnetModel`](magnet::MagnetModel)): the
//!   hybrid-excited magnet from a look-up table ([`MagnetTable`](magnet::MagnetTable),
//!   [`TableMagnet`](magnet::TableMagnet); [`default_table`](magnet::default_table) computes it
//!   from the magnetic equivalent circuit) and the analytic electromagnet of eqs. 5-6
//!   ([`Electromagnet`](magnet::Electromagnet)): levitation force F(θ, δ), flux linkage
//!   ψ(θ, δ) and their partial derivatives, which the voltage equation (eq. 3) needs.
//! - [`control`]: levitation control (Fig. 7): [`design`](control::design()) finds the
//!   operating point, linearises eqs. 3-4 and assigns eigenvalues;
//!   [`LevitationController`](control::LevitationController) is the discrete controller with
//!   its delay, filters, limits and anti-windup; [`SampledLoop`](control::SampledLoop) is its
//!   closed loop with the linearised plant, sampled, whose eigenvalues tell whether the discrete
//!   loop realises the design.
//! - [`drive`]: the linear drive ([`NormalForce`](drive::NormalForce), eq. 4;
//!   [`Propulsion`](drive::Propulsion), [`SpeedController`](drive::SpeedController)).
//! - [`track`]: the [`Guideway`](track::Guideway) with its right-hand bend, the mechanical
//!   [`Stops`](track::Stops), and the position [`Encoder`](track::Encoder) (section III.E,
//!   Fig. 8).
//!
//! The models know nothing of the vehicle's equations of motion: `maglev-sim` connects them
//! to a `maglev_dynamics::DynamicsEngine`.
//!
//! ```
//! use maglev_plant::magnet::{Electromagnet, MagnetInput, MagnetModel};
//!
//! // The analytic electromagnet attracts the rail harder as the gap closes (eq. 5).
//! let magnet = Electromagnet::default();
//! let force = |air_gap: f64| {
//!     let input = MagnetInput { current_linkage: 1000.0, air_gap, lateral_offset: 0.0 };
//!     magnet.evaluate(input).unwrap().lift_force
//! };
//! assert!(force(2.0e-3) > force(3.0e-3));
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod control;
mod csv_text;
pub mod drive;
pub mod magnet;
pub mod track;
