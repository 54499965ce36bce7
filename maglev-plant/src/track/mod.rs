//! The track: the guideway with its right-hand bend (where every point is against the rails:
//! air gap, lateral offset, arc length), the mechanical stops between the vehicle and the
//! rails, and the position encoder of the slotted reaction rail and the light barriers
//! (section III.E, Fig. 8).

mod encoder;
mod flexible;
mod girder;
mod guideway;
mod irregularity;
mod joints;
mod span;
mod stops;

pub use encoder::{
    BarrierReading, ChannelEstimate, ChannelKind, EdgeCounter, EdgeEvent, Encoder, InvalidEncoder,
    Level, LightBarrier, PieceLayout, QuadratureCounter, ReactionRail, ReactionRailParams,
    DEFAULT_PIECE_LENGTH, DEFAULT_PITCH, DEFAULT_START_OFFSET,
};
pub use flexible::{
    FlexibleRails, SpanPoint, SpansFormat, DEFAULT_SPAN_DAMPING, DEFAULT_SPAN_MODES, MAX_SPANS,
};
pub use girder::{Girder, GirderPoint, MAX_GIRDER_DOFS};
pub use guideway::{
    Guideway, GuidewayFormat, GuidewayParams, InvalidGuideway, Line, LineLocation, LinePoint, Rail,
    RailLocation, Segment, TrackLine, DEFAULT_BEND_ANGLE, DEFAULT_ENTRY_LENGTH,
    DEFAULT_EXIT_LENGTH, DEFAULT_INNER_RADIUS, DEFAULT_OUTER_RADIUS, DEFAULT_RAIL_HEIGHT,
};
pub use irregularity::{
    InvalidIrregularity, IrregularRails, IrregularityFormat, IrregularitySpectrum, MeasuredProfile,
    MeasuredRails, RailProfile, DEFAULT_LONGEST_WAVELENGTH, DEFAULT_PROFILE_COMPONENTS,
    DEFAULT_SHORTEST_WAVELENGTH, MAX_PROFILE_COMPONENTS, MAX_TABLE_NODES,
};
pub use joints::{
    JointsFormat, RailJoints, DEFAULT_POLE_LENGTH, DEFAULT_RAMP_LENGTH, MAX_JOINTS,
    MAX_JOINT_OFFSET_RMS,
};
pub use span::{dynamic_amplification, moving_load_modes, InvalidSpan, Span, MAX_SPAN_MODES};
pub use stops::{Contact, Stops};
