//! Models of the conveyor's parts: the blocks of the paper's Fig. 9 around the rigid body.
//!
//! - Support magnets ([`MagnetModel`]): the hybrid-excited magnet from a look-up table
//!   ([`MagnetTable`], [`TableMagnet`]; [`default_table`] computes it from the magnetic
//!   equivalent circuit, [`CircuitParameters`]) and the analytic electromagnet of eqs. 5-6
//!   ([`Electromagnet`]): levitation force F(θ, δ), flux linkage ψ(θ, δ) and their partial
//!   derivatives, which the voltage equation (eq. 3) needs.
//! - Levitation control (Fig. 7): [`design()`] finds the operating point, linearises eqs. 3-4
//!   and assigns eigenvalues; [`LevitationController`] is the discrete controller with its
//!   delay, filters, limits and anti-windup; [`SampledLoop`] is its closed loop with the
//!   linearised plant, sampled, whose eigenvalues tell whether the discrete loop realises the
//!   design; [`GaussianNoise`] is the seeded sensor noise.
//! - Linear drive ([`NormalForce`], eq. 4; [`Propulsion`], [`SpeedController`]), mechanical
//!   [`Stops`], the [`Guideway`] with its right-hand bend, and the position [`Encoder`]
//!   (section III.E, Fig. 8).
//!
//! The models know nothing of the rigid body's equations of motion: `maglev-sim` connects
//! them to a `maglev_dynamics::VehicleDynamics`.
//!
//! ```
//! use maglev_plant::{Electromagnet, MagnetInput, MagnetModel};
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

mod controller;
mod drive;
mod encoder;
mod guideway;
mod magnet;
mod stops;

pub use controller::design::{linearise, operating_point, STANDARD_GRAVITY};
pub use controller::noise::GaussianNoise;
pub use controller::placement::{
    ackermann, characteristic_polynomial, eigenvalues, sort_poles, try_eigenvalues, PlacementError,
};
pub use controller::zero_order_hold;
pub use controller::{
    design, design_with_suspension, ControllerDesign, ControllerError, ControllerSettings,
    ControllerState, DesignError, DesignSpec, Gains, LevitationController, Limit, Linearisation,
    OperatingPoint, PlantParameters, SampledLoop, SampledLoopError, Suspension, ZeroPowerSettings,
    REALISED_DECAY_FRACTION,
};
pub use drive::{NormalForce, NormalForceLaw, Propulsion, SpeedController};
pub use encoder::{
    BarrierReading, ChannelEstimate, ChannelKind, EdgeCounter, EdgeEvent, Encoder, InvalidEncoder,
    Level, LightBarrier, PieceLayout, QuadratureCounter, ReactionRail, ReactionRailParams,
    DEFAULT_PIECE_LENGTH, DEFAULT_PITCH, DEFAULT_START_OFFSET,
};
pub use guideway::{
    Guideway, GuidewayFormat, GuidewayParams, InvalidGuideway, Line, LineLocation, LinePoint, Rail,
    RailLocation, Segment, TrackLine, DEFAULT_BEND_ANGLE, DEFAULT_ENTRY_LENGTH,
    DEFAULT_EXIT_LENGTH, DEFAULT_INNER_RADIUS, DEFAULT_OUTER_RADIUS, DEFAULT_RAIL_HEIGHT,
};
pub use magnet::circuit::{BhCurve, MU0};
pub use magnet::table::{CsvTableHeader, MAX_GRID_NODES, TABLE_FORMAT};
pub use magnet::{
    default_table, CircuitParameters, CircuitSolution, Electromagnet, MagnetErrors, MagnetInput,
    MagnetModel, MagnetOutput, MagnetTable, MagnetTableFormat, OutOfRange, OutOfRangePolicy,
    PlantMagnetOutput, ScaledMagnet, TableGrid, TableInfo, TableMagnet,
};
pub use stops::{Contact, Stops};
