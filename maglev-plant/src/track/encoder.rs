//! The position encoder of the linear drive (paper section III.E, Fig. 8).
//!
//! The motor reaction rail is slotted: it is built of flux-concentrating pieces laid along each
//! rail. Light barriers on the vehicle (at its four corners) look at the reaction rail; a
//! barrier gives a high level (1) between two pieces and a low level (0) on a piece. The caller
//! computes a barrier's inertial position r + R p (p constant in the body frame, R from the
//! Cardan angles); comparing it with the known positions of the pieces gives the signal.
//!
//! # Layout of the pieces ([`PieceLayout`])
//! Along a rail's own arc length s (measured from the start of its entry straight, see
//! [`Guideway`](crate::track::Guideway)), piece j (j = 0, 1, ...) covers s in [s0 + j p, s0 + j p + l) with pitch
//! p (default 20 mm), piece length l (default 10 mm) and start offset s0 (default 0). Pieces are
//! laid up to the rail's end; a piece cut by the rail's end ends there. Before the first piece
//! and beyond the rail's end there are no pieces (high level). Because the pieces follow each
//! rail's arc length, the outer rail carries more pieces in the bend than the inner one.
//!
//! The edges of the signal, numbered k = 0, 1, 2, ..., are the piece starts (k = 2j, falling
//! edges for forward travel) and ends (k = 2j + 1, rising edges). The zone of a position s is
//! the number of edges at or before s; an odd zone is on a piece (low), an even zone between
//! pieces (high). With l = p / 2 the edges are equally spaced by p / 2 = 10 mm: the resolution
//! of one barrier. In general consecutive edges are l and p - l apart.
//!
//! # Counting ([`EdgeCounter`], [`QuadratureCounter`], [`Encoder`])
//! A counter starts from a known arc length (homing: the initial position is known) and then
//! sees only the sampled levels. Each change of level is one edge; the zone index moves by one
//! in the direction of travel, and the position estimate is the arc length of the edge last
//! crossed (exact at the instant of crossing, otherwise within one edge spacing of the truth,
//! i.e. within p - min(l, p - l) <= one pitch).
//!
//! A single barrier cannot tell the direction. Two ways are offered:
//! - direction from the sign of the motion ([`EdgeCounter`]): the caller supplies the sign of the
//!   barrier's velocity along the rail (in the simulation, v . t; on the real vehicle the drive
//!   controller's commanded direction). At each sampled level change the count moves by +-1.
//! - quadrature ([`QuadratureCounter`]): two barriers on the same rail, the second ahead of the
//!   first by a lead q whose phase q mod p lies in (0, min(l, p - l)) (best: p/4 = 5 mm for the
//!   defaults). The pair of levels then runs through the Gray cycle 11 -> 10 -> 00 -> 01 -> 11
//!   forward (reverse backward), which gives the direction without any other information, and
//!   four edges per pitch (5 mm resolution with the defaults). The default vehicle's corner
//!   barriers (1.1 m apart along the track, 55 pitches) are in phase and cannot be paired; a
//!   quadrature pair needs an extra barrier.
//!
//! The sampling must be fine enough that a barrier crosses at most one edge per sample (at
//! 1 m/s and 5 kHz it moves 0.2 mm per sample against 10 mm between edges). A single-barrier
//! counter cannot detect a missed pair of edges; a quadrature counter counts a double change as
//! a skip ([`QuadratureCounter::skips`]) and applies it in the last known direction.
//!
//! # Cost of a sample
//! A full reading of a barrier (the guideway look-up and the piece layout) is needed only when
//! its level may have changed. [`Encoder::update`] keeps, per barrier, a bound of how far the
//! arc length can have moved since the last full reading, from the barrier's horizontal
//! displacement and the guideway's geometry (in the bend a point inside the rail's radius moves
//! along the rail faster than it moves itself); while the bound keeps the barrier between the
//! same two edges, the level and the direction of travel are known without a reading, and the
//! counters see exactly what full readings would have shown them. The readings themselves
//! ([`Encoder::readings`], [`Encoder::estimate`]'s lateral deflection) are computed when asked
//! for.
//!
//! # Lateral deflection
//! "Calculation of the lateral deflection is done in a similar way" (III.E): a barrier's
//! lateral deflection is its signed lateral offset eps from its rail's centre line, along the
//! rail's normal, positive toward the vehicle's left ([`BarrierReading::lateral_offset`]).

use std::fmt;
use std::sync::{Mutex, OnceLock, PoisonError};

use maglev_geometry::{Field, InputError, Num};
use nalgebra::Vector3;

use crate::track::{Guideway, Rail, RailLocation, Segment, TrackLine};

/// Default pitch of the flux-concentrating pieces p \[m\] (the default design).
pub const DEFAULT_PITCH: f64 = 0.020;
/// Default length of a flux-concentrating piece l \[m\] (the default design).
pub const DEFAULT_PIECE_LENGTH: f64 = 0.010;
/// Default arc length of the first piece's start from the start of the entry straight s0 \[m\].
pub const DEFAULT_START_OFFSET: f64 = 0.0;

/// Level of a light barrier's signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Level {
    /// 0: the barrier is on a piece.
    Low,
    /// 1: the barrier is between two pieces (or where there are no pieces).
    High,
}

impl Level {
    /// 0 for low, 1 for high.
    pub fn bit(self) -> u8 {
        match self {
            Level::Low => 0,
            Level::High => 1,
        }
    }
}

/// Parameters of the slotted reaction rail (the same on both rails).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct ReactionRailParams {
    /// Pitch of the pieces p \[m\], > 0.
    pub pitch: f64,
    /// Length of one piece l \[m\], 0 < l < p.
    pub piece_length: f64,
    /// Arc length of the first piece's start, from the start of the rail's entry straight,
    /// s0 \[m\], >= 0.
    pub start_offset: f64,
}

impl Default for ReactionRailParams {
    fn default() -> Self {
        ReactionRailParams {
            pitch: DEFAULT_PITCH,
            piece_length: DEFAULT_PIECE_LENGTH,
            start_offset: DEFAULT_START_OFFSET,
        }
    }
}

/// Invalid encoder or reaction-rail parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidEncoder {
    /// The offending parameter (JSON field name where there is one).
    pub field: &'static str,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for InvalidEncoder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "encoder `{}`: {}", self.field, self.reason)
    }
}

impl std::error::Error for InvalidEncoder {}

impl ReactionRailParams {
    /// Checks the parameters: finite, p > 0, 0 < l < p, s0 >= 0.
    pub fn validate(&self) -> Result<(), InvalidEncoder> {
        let fail = |field, reason: String| Err(InvalidEncoder { field, reason });
        for (field, v) in [
            ("pitch", self.pitch),
            ("piece_length", self.piece_length),
            ("start_offset", self.start_offset),
        ] {
            if !v.is_finite() {
                return fail(field, format!("must be a finite number, found {}", Num(v)));
            }
        }
        if self.pitch <= 0.0 {
            return fail("pitch", format!("must be positive, found {}", Num(self.pitch)));
        }
        if self.piece_length <= 0.0 || self.piece_length >= self.pitch {
            return fail(
                "piece_length",
                format!(
                    "must lie strictly between 0 and the pitch ({}), found {}",
                    Num(self.pitch),
                    Num(self.piece_length)
                ),
            );
        }
        if self.start_offset < 0.0 {
            return fail(
                "start_offset",
                format!("must not be negative, found {}", Num(self.start_offset)),
            );
        }
        Ok(())
    }

    /// Checks the values read from a file (`at` is where they are), as [`Self::validate`].
    pub fn check(&self, at: &Field<'_>) -> Result<(), InputError> {
        self.validate().map_err(|e| at.child(e.field).error(e.reason))
    }
}

/// The most pieces a rail may hold (a rail 20 000 km long at the default pitch): the count and
/// the pieces' arc lengths stay exact, and the layout is found in a few steps.
pub const MAX_PIECES: f64 = 1e9;

/// The pieces along one rail's arc length (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PieceLayout {
    params: ReactionRailParams,
    /// Arc length of the rail's end \[m\].
    end: f64,
    /// Number of pieces (at least partly) on the rail.
    pieces: usize,
}

impl PieceLayout {
    /// The pieces on a rail of length `rail_length` \[m\].
    pub fn new(
        params: ReactionRailParams,
        rail_length: f64,
    ) -> Result<PieceLayout, InvalidEncoder> {
        params.validate()?;
        if !(rail_length.is_finite() && rail_length >= 0.0) {
            return Err(InvalidEncoder {
                field: "rail_length",
                reason: format!("must be finite and non-negative, found {}", Num(rail_length)),
            });
        }
        let count = (rail_length - params.start_offset) / params.pitch;
        if count > MAX_PIECES {
            return Err(InvalidEncoder {
                field: "pitch",
                reason: format!(
                    "a rail of {} m holds {:.3} pieces of pitch {} m, more than the limit of \
                     {MAX_PIECES:e} (a longer pitch or a shorter guideway)",
                    Num(rail_length),
                    Num(count),
                    Num(params.pitch)
                ),
            });
        }
        let mut layout = PieceLayout { params, end: rail_length, pieces: 0 };
        if rail_length > params.start_offset {
            let mut n = ((rail_length - params.start_offset) / params.pitch).ceil() as usize;
            // Make the count agree exactly with piece_start (a piece exists iff it starts before
            // the rail's end).
            while n > 0 && layout.piece_start(n - 1) >= rail_length {
                n -= 1;
            }
            while layout.piece_start(n) < rail_length {
                n += 1;
            }
            layout.pieces = n;
        }
        Ok(layout)
    }

    /// The parameters.
    pub fn params(&self) -> &ReactionRailParams {
        &self.params
    }

    /// Arc length of the rail's end \[m\].
    pub fn rail_length(&self) -> f64 {
        self.end
    }

    /// Number of pieces on the rail.
    pub fn piece_count(&self) -> usize {
        self.pieces
    }

    /// Number of edges on the rail (two per piece).
    pub fn edge_count(&self) -> usize {
        2 * self.pieces
    }

    /// Start of piece j, s0 + j p \[m\] (also for j beyond the rail's end).
    fn piece_start(&self, j: usize) -> f64 {
        self.params.start_offset + j as f64 * self.params.pitch
    }

    /// Arc length of edge k \[m\]: the start of piece k / 2 for even k, its end (cut at the
    /// rail's end) for odd k; `None` past the last edge.
    pub fn edge(&self, k: usize) -> Option<f64> {
        let j = k / 2;
        if j >= self.pieces {
            return None;
        }
        let start = self.piece_start(j);
        Some(if k % 2 == 1 { (start + self.params.piece_length).min(self.end) } else { start })
    }

    /// The piece j whose start is at or before s and the next one's after (s >= s0), searched
    /// from a guess off by rounding; out of line, since the guess is nearly always right.
    #[cold]
    #[inline(never)]
    fn correct_piece(&self, mut j: usize, s: f64) -> usize {
        while j > 0 && s < self.piece_start(j) {
            j -= 1;
        }
        while j + 1 < self.pieces && s >= self.piece_start(j + 1) {
            j += 1;
        }
        j
    }

    /// Number of edges at or before arc length s (the zone of s).
    pub fn zone(&self, s: f64) -> usize {
        if self.pieces == 0 || s < self.params.start_offset || s.is_nan() {
            return 0;
        }
        // q >= 0 here, so floor(q) >= n iff q >= n for an integer n, and truncation is floor.
        let q = (s - self.params.start_offset) / self.params.pitch;
        if q >= self.pieces as f64 {
            return self.edge_count();
        }
        // Agree exactly with `edge` at the piece starts, whatever the rounding of the division.
        let mut j = q as usize;
        if (j > 0 && s < self.piece_start(j))
            || (j + 1 < self.pieces && s >= self.piece_start(j + 1))
        {
            j = self.correct_piece(j, s);
        }
        let end = self.edge(2 * j + 1).unwrap_or(self.end);
        if s < end {
            2 * j + 1
        } else {
            2 * j + 2
        }
    }

    /// The level seen at arc length s: low on a piece, high elsewhere.
    pub fn level(&self, s: f64) -> Level {
        if self.zone(s) % 2 == 1 {
            Level::Low
        } else {
            Level::High
        }
    }

    /// The level in zone z.
    pub fn zone_level(z: usize) -> Level {
        if z % 2 == 1 {
            Level::Low
        } else {
            Level::High
        }
    }

    /// Nominal resolution of one barrier: the largest spacing of consecutive edges,
    /// max(l, p - l) \[m\] (10 mm for the defaults). Counting errs by less than this.
    pub fn resolution(&self) -> f64 {
        self.params.piece_length.max(self.params.pitch - self.params.piece_length)
    }
}

/// What a light barrier sees at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrierReading {
    /// Signal level.
    pub level: Level,
    /// Arc length along the barrier's rail of the barrier's nearest rail point \[m\].
    pub arc_length: f64,
    /// Lateral deflection: signed lateral offset eps from the rail's centre line \[m\], positive
    /// toward the vehicle's left.
    pub lateral_offset: f64,
    /// Where the barrier is relative to its rail.
    pub location: RailLocation,
}

/// The slotted reaction rails of a guideway: one [`PieceLayout`] per rail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactionRail {
    guideway: Guideway,
    inner: PieceLayout,
    outer: PieceLayout,
}

impl ReactionRail {
    /// Lays pieces with `params` along both rails of `guideway`.
    pub fn new(
        guideway: &Guideway,
        params: ReactionRailParams,
    ) -> Result<ReactionRail, InvalidEncoder> {
        Ok(ReactionRail {
            guideway: *guideway,
            inner: PieceLayout::new(params, guideway.rail(Rail::Inner).length())?,
            outer: PieceLayout::new(params, guideway.rail(Rail::Outer).length())?,
        })
    }

    /// The guideway.
    pub fn guideway(&self) -> &Guideway {
        &self.guideway
    }

    /// The pieces of a rail.
    pub fn layout(&self, rail: Rail) -> &PieceLayout {
        match rail {
            Rail::Inner => &self.inner,
            Rail::Outer => &self.outer,
        }
    }

    /// What a light barrier over `rail` at inertial position `p` (= r + R p_body) sees.
    pub fn read(&self, rail: Rail, p: &Vector3<f64>) -> BarrierReading {
        self.read_zone(rail, p).0
    }

    /// [`ReactionRail::read`] and the zone of the arc length read.
    fn read_zone(&self, rail: Rail, p: &Vector3<f64>) -> (BarrierReading, usize) {
        let location = self.guideway.locate(rail, p);
        let zone = self.layout(rail).zone(location.arc_length());
        (Self::reading(location, PieceLayout::zone_level(zone)), zone)
    }

    /// [`ReactionRail::read`] where the level is known to be `level` (the piece layout is not
    /// consulted).
    fn read_with_level(&self, rail: Rail, p: &Vector3<f64>, level: Level) -> BarrierReading {
        Self::reading(self.guideway.locate(rail, p), level)
    }

    /// A full reading of a barrier over `rail` at `p` with velocity `v`, and a [`Tracker`]
    /// anchored there (with the rate if `needs_rate`).
    #[inline(never)]
    fn full_reading(
        &self,
        rail: Rail,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        needs_rate: bool,
    ) -> (Tracker, BarrierReading) {
        let (reading, zone) = self.read_zone(rail, p);
        let line = self.guideway.rail(rail);
        let mut t = Tracker::new(&line, self.layout(rail), &reading, zone, p, needs_rate);
        if needs_rate {
            t.rate = v.dot(&reading.location.location.foot.tangent);
        }
        (t, reading)
    }

    fn reading(location: RailLocation, level: Level) -> BarrierReading {
        BarrierReading {
            level,
            arc_length: location.arc_length(),
            lateral_offset: location.lateral_offset(),
            location,
        }
    }
}

/// An edge seen by a counter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeEvent {
    /// Time of the sample that showed the edge \[s\].
    pub time: f64,
    /// +1 forward (increasing arc length), -1 backward.
    pub direction: i8,
    /// Arc length of the edge crossed \[m\] (for a quadrature pair: of the first barrier).
    pub arc_length: f64,
}

/// Speed estimate from the last two edges: their distance over their time difference (signed,
/// m/s); `None` before two edges or for edges at the same time.
fn speed_from(prev: Option<EdgeEvent>, last: Option<EdgeEvent>) -> Option<f64> {
    match (prev, last) {
        (Some(a), Some(b)) if b.time > a.time => {
            Some((b.arc_length - a.arc_length) / (b.time - a.time))
        }
        _ => None,
    }
}

/// Edge counter of one light barrier, the direction given by the sign of the motion (see the
/// module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeCounter {
    layout: PieceLayout,
    zone: usize,
    level: Level,
    count: i64,
    direction: i8,
    initial: f64,
    estimate: f64,
    last: Option<EdgeEvent>,
    prev: Option<EdgeEvent>,
}

impl EdgeCounter {
    /// A counter over `layout` whose barrier is known to be at arc length `initial_arc_length`
    /// \[m\].
    pub fn new(layout: PieceLayout, initial_arc_length: f64) -> EdgeCounter {
        let zone = layout.zone(initial_arc_length);
        EdgeCounter {
            layout,
            zone,
            level: PieceLayout::zone_level(zone),
            count: 0,
            direction: 1,
            initial: initial_arc_length,
            estimate: initial_arc_length,
            last: None,
            prev: None,
        }
    }

    /// Takes one sample: the barrier's `level` at `time` \[s\], `rate` = any quantity with the
    /// sign of the barrier's velocity along the rail (ds/dt; 0 keeps the last direction).
    /// Returns the edge if the level changed.
    pub fn update(&mut self, time: f64, level: Level, rate: f64) -> Option<EdgeEvent> {
        // Without a branch on the sign: at rest the rate is rounding noise of either sign, which
        // the processor would mispredict.
        let sign = (rate > 0.0) as i8 - (rate < 0.0) as i8;
        self.direction = if sign != 0 { sign } else { self.direction };
        if level == self.level {
            return None;
        }
        self.level = level;
        let arc_length = if self.direction > 0 {
            self.zone += 1;
            self.layout.edge(self.zone - 1)
        } else {
            let e = self.zone.checked_sub(1).and_then(|z| self.layout.edge(z));
            self.zone = self.zone.saturating_sub(1);
            e
        };
        // Past the known edges (an inconsistent sample sequence): keep the last estimate.
        let arc_length = arc_length.unwrap_or(self.estimate);
        self.count += self.direction as i64;
        self.estimate = arc_length;
        let event = EdgeEvent { time, direction: self.direction, arc_length };
        self.prev = self.last;
        self.last = Some(event);
        Some(event)
    }

    /// Signed number of edges counted (forward minus backward).
    pub fn count(&self) -> i64 {
        self.count
    }

    /// Position estimate along the rail \[m\]: the arc length of the edge last crossed (the
    /// initial arc length before the first edge).
    pub fn position(&self) -> f64 {
        self.estimate
    }

    /// Estimated distance travelled along the rail since the start, position - initial \[m\].
    pub fn distance(&self) -> f64 {
        self.estimate - self.initial
    }

    /// The current zone index (edges at or before the estimated position).
    pub fn zone(&self) -> usize {
        self.zone
    }

    /// The last edge seen.
    pub fn last_edge(&self) -> Option<EdgeEvent> {
        self.last
    }

    /// Speed estimate along the rail from the last two edges \[m/s\].
    pub fn speed(&self) -> Option<f64> {
        speed_from(self.prev, self.last)
    }

    /// The pieces counted.
    pub fn layout(&self) -> &PieceLayout {
        &self.layout
    }
}

/// Quadrature counter of two light barriers A and B on the same rail, B ahead of A by the lead
/// q along the rail (see the module documentation). The direction comes from the signals alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadratureCounter {
    layout: PieceLayout,
    lead: f64,
    zone_a: usize,
    zone_b: usize,
    level_a: Level,
    level_b: Level,
    count: i64,
    direction: i8,
    skips: u64,
    initial: f64,
    estimate: f64,
    last: Option<EdgeEvent>,
    prev: Option<EdgeEvent>,
}

impl QuadratureCounter {
    /// A counter whose barrier A is known to be at arc length `initial_arc_length` \[m\] and whose
    /// barrier B is `lead` \[m\] ahead along the rail. The lead's phase (lead mod p) must lie in
    /// (0, min(l, p - l)).
    pub fn new(
        layout: PieceLayout,
        initial_arc_length: f64,
        lead: f64,
    ) -> Result<QuadratureCounter, InvalidEncoder> {
        let p = layout.params.pitch;
        let l = layout.params.piece_length;
        let phase = lead.rem_euclid(p);
        if !(lead.is_finite() && phase > 0.0 && phase < l.min(p - l)) {
            return Err(InvalidEncoder {
                field: "lead",
                reason: format!(
                    "the second barrier must lead the first by a phase (lead mod pitch) in \
                     (0, {}) m, found lead {lead} m (phase {phase} m)",
                    l.min(p - l)
                ),
            });
        }
        let zone_a = layout.zone(initial_arc_length);
        let zone_b = layout.zone(initial_arc_length + lead);
        Ok(QuadratureCounter {
            layout,
            lead,
            zone_a,
            zone_b,
            level_a: PieceLayout::zone_level(zone_a),
            level_b: PieceLayout::zone_level(zone_b),
            count: 0,
            direction: 1,
            skips: 0,
            initial: initial_arc_length,
            estimate: initial_arc_length,
            last: None,
            prev: None,
        })
    }

    /// One step of A's (`a` = true) or B's signal in direction `dir`: moves the zone and
    /// returns the arc length of A at the edge crossed.
    fn step(&mut self, a: bool, dir: i8) -> f64 {
        let zone = if a { &mut self.zone_a } else { &mut self.zone_b };
        let edge = if dir > 0 {
            *zone += 1;
            self.layout.edge(*zone - 1)
        } else {
            let e = zone.checked_sub(1).and_then(|z| self.layout.edge(z));
            *zone = zone.saturating_sub(1);
            e
        };
        let shift = if a { 0.0 } else { self.lead };
        edge.map(|e| e - shift).unwrap_or(self.estimate)
    }

    /// Takes one sample of both levels at `time` \[s\]. Returns the (last) edge if a level
    /// changed.
    pub fn update(&mut self, time: f64, level_a: Level, level_b: Level) -> Option<EdgeEvent> {
        let ca = level_a != self.level_a;
        let cb = level_b != self.level_b;
        let arc_length = match (ca, cb) {
            (false, false) => return None,
            // Gray decoding: forward iff (A changed to B's level) or (B changed away from A's).
            (true, false) => {
                self.direction = if level_a == level_b { 1 } else { -1 };
                self.step(true, self.direction)
            }
            (false, true) => {
                self.direction = if level_b != level_a { 1 } else { -1 };
                self.step(false, self.direction)
            }
            (true, true) => {
                // Two edges between samples: direction unknown; assume the last one.
                self.skips += 1;
                let d = self.direction;
                let x = self.step(true, d);
                let y = self.step(false, d);
                if d > 0 {
                    x.max(y)
                } else {
                    x.min(y)
                }
            }
        };
        self.level_a = level_a;
        self.level_b = level_b;
        self.count += self.direction as i64 * if ca && cb { 2 } else { 1 };
        self.estimate = arc_length;
        let event = EdgeEvent { time, direction: self.direction, arc_length };
        self.prev = self.last;
        self.last = Some(event);
        Some(event)
    }

    /// Signed number of edges counted on both barriers.
    pub fn count(&self) -> i64 {
        self.count
    }

    /// Number of samples in which both levels changed at once (sampling too slow).
    pub fn skips(&self) -> u64 {
        self.skips
    }

    /// Direction of the last edge: +1 forward, -1 backward.
    pub fn direction(&self) -> i8 {
        self.direction
    }

    /// Position estimate of barrier A along the rail \[m\]: the arc length of A when it or B last
    /// crossed an edge.
    pub fn position(&self) -> f64 {
        self.estimate
    }

    /// Estimated distance travelled along the rail since the start \[m\].
    pub fn distance(&self) -> f64 {
        self.estimate - self.initial
    }

    /// The lead of B over A along the rail \[m\].
    pub fn lead(&self) -> f64 {
        self.lead
    }

    /// Speed estimate along the rail from the last two edges \[m/s\].
    pub fn speed(&self) -> Option<f64> {
        speed_from(self.prev, self.last)
    }
}

/// A light barrier of the vehicle: a name and the rail it looks at.
#[derive(Debug, Clone, PartialEq)]
pub struct LightBarrier {
    /// Name (e.g. the geometry file's point name).
    pub name: String,
    /// The rail under the barrier (left barriers: outer rail; see [`Rail::for_body_point`]).
    pub rail: Rail,
}

/// How a channel of an [`Encoder`] decides the direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelKind {
    /// One barrier (index into the barrier list), direction from the sign of its velocity along
    /// the rail.
    Single(usize),
    /// Two barriers on the same rail (indices), the second ahead of the first; the lead is
    /// taken from their initial positions.
    Quadrature(usize, usize),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Counter {
    /// The barrier's index and its counter.
    Single(usize, EdgeCounter),
    /// The barriers' indices and their counter.
    Quadrature(usize, usize, QuadratureCounter),
}

/// One channel's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelEstimate {
    /// Position estimate along the rail of the channel's (first) barrier \[m\].
    pub position: f64,
    /// Estimated distance travelled along the rail since the start \[m\].
    pub distance: f64,
    /// Signed number of edges counted.
    pub edges: i64,
    /// Speed estimate from the last two edges \[m/s\].
    pub speed: Option<f64>,
    /// Lateral deflection of the channel's (first) barrier at the last sample \[m\].
    pub lateral_deflection: f64,
}

/// Margin \[relative to the size of the coordinates\] that keeps a barrier's cheap samples clear
/// of the guideway's joints and of the border of the region where the arc length is a smooth
/// function of the position (see [`Tracker::new`]).
const JOINT_MARGIN: f64 = 1e-6;

/// Allowance \[relative to the size of the coordinates\] for the rounding of the arc lengths
/// computed by the guideway look-up and of the bounds themselves.
const ROUNDING_SLACK: f64 = 1e-11;

/// One light barrier between full readings: the level and position of its last full reading
/// (the anchor) and a bound of how far the arc length of its foot point can have moved since, as
/// a function of the horizontal displacement d from the anchor.
///
/// Near the anchor the exact arc length s(p) of the nearest rail point is a smooth function of
/// the horizontal position p:
/// - on the entry straight (region x < 0, |y - R| < R / 2) s = L_entry + x, on the exit straight
///   (region beyond the bend's end, within R / 2 of the line) s = s_end + (p - E) . t: linear,
///   with the gradient g = t, the foot tangent, the same for every point of the region;
/// - in the bend (the sector 0 < phi < Theta, radius rho in (R / 2, 3 R / 2)) s = L_entry +
///   R atan2(x, y), gradient R (y, -x) / rho^2, whose change over a displacement d is at most
///   R |d| / rho_min^2; hence |s(p0 + d) - s(p0) - g . d| <= R |d|^2 / (2 rho_min^2).
///
/// In these regions the point's nearest rail point lies on the anchor's piece of the guideway
/// (its normal line through the point meets no other piece within R / 2), so the guideway
/// look-up returns it. As long as the displacement keeps the segment p0 -> p0 + d inside the
/// region (|d|^2 < `reach_squared`), s(p0 + d) - s(p0) lies within g . d +- `curvature` |d|^2;
/// if that interval lies inside (`low`, `high`), the arc lengths that keep the anchor's zone
/// (with [`ROUNDING_SLACK`] taken off), the level cannot have changed.
#[derive(Debug, Clone, Copy)]
struct Tracker {
    /// Level of the anchor's zone.
    level: Level,
    /// Whether the last sample was a full reading.
    fresh: bool,
    /// A number with the sign of the barrier's velocity along the rail at the last sample (what
    /// its single-barrier channel is given; 0 for barriers without one).
    rate: f64,
    /// Whether a single-barrier channel needs `rate`.
    needs_rate: bool,
    /// Horizontal position of the anchor \[m\].
    anchor: [f64; 2],
    /// Gradient g of the arc length with respect to the horizontal position at the anchor.
    gradient: [f64; 2],
    /// Coefficient of the bound of the non-linear part of the arc length's change \[1/m\].
    curvature: f64,
    /// Squared displacement \[m^2\] below which the bound holds (0: no cheap samples).
    reach_squared: f64,
    /// Lower end of the open interval of arc-length changes that keep the zone \[m\].
    low: f64,
    /// Upper end of that interval \[m\].
    high: f64,
    /// On a straight, the foot tangent: the tangent of every point of the region.
    tangent: Option<Vector3<f64>>,
}

impl Tracker {
    /// A tracker anchored at the full reading `reading` (zone `zone`) at position `p`, on the
    /// rail `line` with pieces `layout`.
    fn new(
        line: &TrackLine,
        layout: &PieceLayout,
        reading: &BarrierReading,
        zone: usize,
        p: &Vector3<f64>,
        needs_rate: bool,
    ) -> Tracker {
        let (x, y) = (p.x, p.y);
        let r = line.radius;
        let s = reading.arc_length;
        let scale = 1.0 + x.abs() + y.abs() + r + s.abs();
        let margin = JOINT_MARGIN * scale;
        let slack = ROUNDING_SLACK * scale;
        let foot = &reading.location.location.foot;
        let (gradient, curvature, reach, tangent) = match foot.segment {
            Segment::Entry => {
                let reach = (-x).min(0.5 * r - (y - r).abs()) - margin;
                ([1.0, 0.0], 0.0, reach, Some(foot.tangent))
            }
            Segment::Exit => {
                let along = s - line.bend_end();
                let reach = along.min(0.5 * r - reading.lateral_offset.abs()) - margin;
                ([foot.tangent.x, foot.tangent.y], 0.0, reach, Some(foot.tangent))
            }
            Segment::Bend => {
                let rho_squared = x * x + y * y;
                let rho = rho_squared.sqrt();
                let phi = (s - line.entry_length) / r;
                let room = phi.min(line.bend_angle - phi) - margin / r;
                let radial = (0.1 * r).min(rho - 0.5 * r).min(1.5 * r - rho) - margin;
                // The angle changes by at most |d| / rho_min along the displacement.
                let reach = radial.min(room * (rho - radial));
                let rho_min = rho - reach.max(0.0);
                let g = r / rho_squared;
                ([g * y, -g * x], r / (rho_min * rho_min), reach, None)
            }
        };
        let low = match zone.checked_sub(1).and_then(|k| layout.edge(k)) {
            Some(e) => e - s + slack,
            None => f64::NEG_INFINITY,
        };
        let high = match layout.edge(zone) {
            Some(e) => e - s - slack,
            None => f64::INFINITY,
        };
        Tracker {
            level: reading.level,
            fresh: true,
            rate: 0.0,
            needs_rate,
            anchor: [x, y],
            gradient,
            curvature,
            reach_squared: if reach > 0.0 { reach * reach * (1.0 - 1e-6) } else { 0.0 },
            low,
            high,
            tangent,
        }
    }

    /// Whether the barrier at `p` provably is in the anchor's zone (false if not sure).
    #[inline]
    fn keeps_zone(&self, p: &Vector3<f64>) -> bool {
        let dx = p.x - self.anchor[0];
        let dy = p.y - self.anchor[1];
        let d_squared = dx * dx + dy * dy;
        let change = self.gradient[0] * dx + self.gradient[1] * dy;
        let bend = self.curvature * d_squared;
        // Written so that NaN anywhere fails.
        (d_squared < self.reach_squared && change - bend > self.low && change + bend < self.high)
            || self.at_anchor(p)
    }

    /// Whether `p` has the anchor's horizontal position bit for bit: then the guideway look-up
    /// gives the anchor's arc length (e.g. a vehicle at rest with a barrier on an edge).
    #[cold]
    fn at_anchor(&self, p: &Vector3<f64>) -> bool {
        p.x.to_bits() == self.anchor[0].to_bits() && p.y.to_bits() == self.anchor[1].to_bits()
    }

    /// For a barrier at `p` that [`Tracker::keeps_zone`]: a number with the sign of v . t, the
    /// velocity along the foot tangent a full reading would give (`None` if not sure).
    #[inline]
    fn rate(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Option<f64> {
        if let Some(t) = &self.tangent {
            // The same tangent as the full reading's, bit for bit.
            return Some(v.dot(t));
        }
        // In the bend t = (y, -x) / rho: v . t has the sign of a = v_x y - v_y x. The reading's
        // tangent (cos phi, -sin phi) of the computed angle differs from t by a few ulp.
        if !v.z.is_finite() {
            return None;
        }
        if v.x == 0.0 && v.y == 0.0 {
            return Some(0.0);
        }
        let a = v.x * p.y - v.y * p.x;
        // The absolute floor keeps subnormal products (whose rounding the relative bound does
        // not cover) on the full reading's side.
        let tolerance = 1e-12 * (v.x.abs() + v.y.abs()) * (p.x.abs() + p.y.abs()) + 1e-290;
        if a.abs() > tolerance {
            Some(a)
        } else {
            None
        }
    }
}

/// The vehicle's position encoder: light barriers over the reaction rails, sampled over time,
/// their edges counted per channel (paper III.E).
#[derive(Debug)]
pub struct Encoder {
    rail: ReactionRail,
    barriers: Vec<LightBarrier>,
    kinds: Vec<ChannelKind>,
    counters: Vec<Counter>,
    trackers: Vec<Tracker>,
    /// The barriers' last full readings.
    anchors: Vec<BarrierReading>,
    /// The barriers' positions at the last sample.
    positions: Vec<Vector3<f64>>,
    /// The readings of the last sample, computed on demand.
    readings: OnceLock<Vec<BarrierReading>>,
    /// The buffer of `readings` between samples.
    spare: Mutex<Vec<BarrierReading>>,
    /// Number of full readings taken by [`Encoder::update`].
    full_readings: u64,
    time: f64,
}

impl Clone for Encoder {
    fn clone(&self) -> Encoder {
        Encoder {
            rail: self.rail,
            barriers: self.barriers.clone(),
            kinds: self.kinds.clone(),
            counters: self.counters.clone(),
            trackers: self.trackers.clone(),
            anchors: self.anchors.clone(),
            positions: self.positions.clone(),
            readings: self.readings.clone(),
            spare: Mutex::new(Vec::new()),
            full_readings: self.full_readings,
            time: self.time,
        }
    }
}

impl Encoder {
    /// An encoder over `rail` with `barriers` at the inertial positions `initial_positions`
    /// (one per barrier; these are taken as known, i.e. the counters are homed there) and the
    /// given channels. For a quadrature channel both barriers must look at the same rail.
    pub fn new(
        rail: ReactionRail,
        barriers: Vec<LightBarrier>,
        channels: Vec<ChannelKind>,
        initial_positions: &[Vector3<f64>],
    ) -> Result<Encoder, InvalidEncoder> {
        if initial_positions.len() != barriers.len() {
            return Err(InvalidEncoder {
                field: "initial_positions",
                reason: format!(
                    "{} positions for {} barriers",
                    initial_positions.len(),
                    barriers.len()
                ),
            });
        }
        let read: Vec<(BarrierReading, usize)> = barriers
            .iter()
            .zip(initial_positions)
            .map(|(b, p)| rail.read_zone(b.rail, p))
            .collect();
        let readings: Vec<BarrierReading> = read.iter().map(|r| r.0).collect();
        let check = |i: usize| {
            if i < barriers.len() {
                Ok(())
            } else {
                Err(InvalidEncoder {
                    field: "channels",
                    reason: format!("barrier index {i} out of range ({} barriers)", barriers.len()),
                })
            }
        };
        let mut counters = Vec::with_capacity(channels.len());
        for kind in &channels {
            counters.push(match *kind {
                ChannelKind::Single(i) => {
                    check(i)?;
                    Counter::Single(
                        i,
                        EdgeCounter::new(*rail.layout(barriers[i].rail), readings[i].arc_length),
                    )
                }
                ChannelKind::Quadrature(a, b) => {
                    check(a)?;
                    check(b)?;
                    if barriers[a].rail != barriers[b].rail {
                        return Err(InvalidEncoder {
                            field: "channels",
                            reason: format!(
                                "quadrature pair `{}`, `{}` looks at two different rails",
                                barriers[a].name, barriers[b].name
                            ),
                        });
                    }
                    let lead = readings[b].arc_length - readings[a].arc_length;
                    Counter::Quadrature(
                        a,
                        b,
                        QuadratureCounter::new(
                            *rail.layout(barriers[a].rail),
                            readings[a].arc_length,
                            lead,
                        )?,
                    )
                }
            });
        }
        let trackers = barriers
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let needs_rate = channels.contains(&ChannelKind::Single(i));
                let line = rail.guideway.rail(b.rail);
                let (reading, zone) = &read[i];
                let p = &initial_positions[i];
                Tracker::new(&line, rail.layout(b.rail), reading, *zone, p, needs_rate)
            })
            .collect();
        Ok(Encoder {
            rail,
            barriers,
            kinds: channels,
            counters,
            trackers,
            anchors: readings.clone(),
            positions: initial_positions.to_vec(),
            readings: OnceLock::from(readings),
            spare: Mutex::new(Vec::new()),
            full_readings: 0,
            time: f64::NAN,
        })
    }

    /// Samples all barriers at `time` \[s\]: `positions` and `velocities` are the barriers'
    /// inertial positions r + R p \[m\] and velocities \[m/s\] (velocities only give the direction
    /// of single-barrier channels: the sign of v . t along the rail).
    ///
    /// The counters see exactly the levels and directions of full readings
    /// ([`ReactionRail::read`]) of every barrier at every sample, but a barrier is only read in
    /// full when its level may have changed: between full readings a bound of how far its arc
    /// length can have moved, from its horizontal displacement and the guideway's geometry,
    /// shows that it is still in the same zone (between the same two edges). The readings
    /// ([`Encoder::readings`]) of barriers not read in full are computed when asked for.
    pub fn update(&mut self, time: f64, positions: &[Vector3<f64>], velocities: &[Vector3<f64>]) {
        assert_eq!(positions.len(), self.barriers.len(), "one position per light barrier");
        assert_eq!(velocities.len(), self.barriers.len(), "one velocity per light barrier");
        self.time = time;
        if let Some(old) = self.readings.take() {
            *self.spare.get_mut().unwrap_or_else(PoisonError::into_inner) = old;
        }
        for (i, t) in self.trackers.iter_mut().enumerate() {
            let (p, v) = (&positions[i], &velocities[i]);
            let cheap = if !t.keeps_zone(p) {
                None
            } else if t.needs_rate {
                t.rate(p, v)
            } else {
                Some(0.0)
            };
            match cheap {
                Some(rate) => {
                    t.fresh = false;
                    t.rate = rate;
                }
                None => {
                    let (tracker, reading) =
                        self.rail.full_reading(self.barriers[i].rail, p, v, t.needs_rate);
                    *t = tracker;
                    self.anchors[i] = reading;
                    self.full_readings += 1;
                }
            }
        }
        self.positions.copy_from_slice(positions);
        for counter in &mut self.counters {
            match counter {
                Counter::Single(i, c) => {
                    let t = &self.trackers[*i];
                    c.update(time, t.level, t.rate);
                }
                Counter::Quadrature(a, b, c) => {
                    c.update(time, self.trackers[*a].level, self.trackers[*b].level);
                }
            }
        }
    }

    /// The reading of barrier `i` at the last sample.
    fn reading(&self, i: usize) -> BarrierReading {
        if let Some(r) = self.readings.get() {
            return r[i];
        }
        let t = &self.trackers[i];
        if t.fresh {
            self.anchors[i]
        } else {
            self.rail.read_with_level(self.barriers[i].rail, &self.positions[i], t.level)
        }
    }

    /// The barriers.
    pub fn barriers(&self) -> &[LightBarrier] {
        &self.barriers
    }

    /// The channels.
    pub fn channels(&self) -> &[ChannelKind] {
        &self.kinds
    }

    /// The barriers' readings at the last sample (at the initial positions before any).
    pub fn readings(&self) -> &[BarrierReading] {
        self.readings.get_or_init(|| {
            let mut all =
                std::mem::take(&mut *self.spare.lock().unwrap_or_else(PoisonError::into_inner));
            all.clear();
            all.extend((0..self.barriers.len()).map(|i| self.reading(i)));
            all
        })
    }

    /// Time of the last sample \[s\] (NaN before any).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The reaction rail.
    pub fn reaction_rail(&self) -> &ReactionRail {
        &self.rail
    }

    /// The estimate of channel `i`.
    pub fn estimate(&self, i: usize) -> ChannelEstimate {
        let first = match self.kinds[i] {
            ChannelKind::Single(a) | ChannelKind::Quadrature(a, _) => a,
        };
        // The cached readings first: a reading is large to copy.
        let lateral_deflection = match self.readings.get() {
            Some(r) => r[first].lateral_offset,
            None => self.reading(first).lateral_offset,
        };
        match &self.counters[i] {
            Counter::Single(_, c) => ChannelEstimate {
                position: c.position(),
                distance: c.distance(),
                edges: c.count(),
                speed: c.speed(),
                lateral_deflection,
            },
            Counter::Quadrature(_, _, c) => ChannelEstimate {
                position: c.position(),
                distance: c.distance(),
                edges: c.count(),
                speed: c.speed(),
                lateral_deflection,
            },
        }
    }

    /// The estimates of all channels, in channel order.
    pub fn estimates(&self) -> Vec<ChannelEstimate> {
        (0..self.counters.len()).map(|i| self.estimate(i)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::{GuidewayParams, Line};
    use maglev_geometry::Document;
    use nalgebra::Rotation3;
    use std::path::Path;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    fn default_layout(len: f64) -> PieceLayout {
        PieceLayout::new(ReactionRailParams::default(), len).unwrap()
    }

    #[test]
    fn layout_levels_and_edges() {
        let l = default_layout(1.0);
        assert_eq!(l.piece_count(), 50);
        assert_eq!(l.level(0.005), Level::Low); // on piece 0 [0, 10 mm)
        assert_eq!(l.level(0.015), Level::High); // slot [10, 20 mm)
        assert_eq!(l.level(0.025), Level::Low);
        assert_eq!(l.level(-0.001), Level::High); // before the first piece
        assert_eq!(l.level(1.001), Level::High); // beyond the rail's end
        assert_eq!(l.edge(0), Some(0.0));
        assert_eq!(l.edge(1), Some(0.01));
        assert_eq!(l.edge(2), Some(0.02));
        assert_eq!(l.edge(3), Some(0.03));
        assert!((l.edge(99).unwrap() - 0.99).abs() < 1e-15);
        assert_eq!(l.edge(100), None);
        assert_eq!(l.resolution(), 0.01);
        // Levels change exactly at the edges: low on [start, start + l), high on
        // [start + l, start + p).
        for k in 0..l.edge_count() {
            let e = l.edge(k).unwrap();
            assert_eq!(l.zone(e), k + 1, "edge {k} at {e}");
            assert_eq!(l.zone(e - 1e-12), k, "just before edge {k}");
            let before = if k % 2 == 1 { Level::Low } else { Level::High };
            let after = if k % 2 == 1 { Level::High } else { Level::Low };
            assert_eq!(l.level(e - 1e-12), before);
            assert_eq!(l.level(e), after);
        }
        // Start offset 3 mm.
        let p = ReactionRailParams { start_offset: 0.003, ..Default::default() };
        let l = PieceLayout::new(p, 1.0).unwrap();
        assert_eq!(l.edge(0), Some(0.003));
        assert_eq!(l.level(0.002), Level::High);
        assert_eq!(l.level(0.004), Level::Low);
        assert_eq!(l.level(0.0135), Level::High);
        // The rail's end cuts a piece: pieces [0, 10), [20, 25) mm.
        let l = default_layout(0.025);
        assert_eq!(l.piece_count(), 2);
        assert_eq!(l.edge(3), Some(0.025));
        assert_eq!(l.level(0.024), Level::Low);
        assert_eq!(l.level(0.026), Level::High);
        assert_eq!(default_layout(0.04).piece_count(), 2);
        // Unequal piece and slot: pitch 20 mm, piece 6 mm: edges 0, 6, 20, 26 mm.
        let p = ReactionRailParams { piece_length: 0.006, ..Default::default() };
        let l = PieceLayout::new(p, 1.0).unwrap();
        assert!((l.edge(3).unwrap() - 0.026).abs() < 1e-15);
        assert_eq!(l.resolution(), 0.014);
    }

    /// A pitch far below the rail's length used to count pieces for ever (the estimate
    /// saturated and the correction loop wrapped around); now it is refused.
    #[test]
    fn a_rail_with_too_many_pieces_is_refused() {
        for (pitch, len) in [(1e-300, 10.0), (0.02, 1e300), (1e-8, 100.0)] {
            let p = ReactionRailParams { pitch, piece_length: pitch / 2.0, start_offset: 0.0 };
            let e = PieceLayout::new(p, len).unwrap_err();
            assert_eq!(e.field, "pitch");
            assert!(e.reason.contains("limit of 1e9"), "{e}");
        }
        let p = ReactionRailParams { pitch: 1e-8, piece_length: 5e-9, start_offset: 0.0 };
        assert_eq!(PieceLayout::new(p, 10.0).unwrap().piece_count(), 1_000_000_000);
    }

    #[test]
    fn default_rails_piece_counts() {
        let rr = ReactionRail::new(&Guideway::default(), ReactionRailParams::default()).unwrap();
        // Outer rail 4 + 1.5 pi = 8.7124 m: pieces start at 0, 0.02, ..., 8.70.
        assert_eq!(rr.layout(Rail::Outer).piece_count(), 436);
        // Inner rail 4 + pi = 7.1416 m: the last piece starts at 7.14 and is cut at the end.
        let inner = rr.layout(Rail::Inner);
        assert_eq!(inner.piece_count(), 358);
        assert!((inner.edge(715).unwrap() - (4.0 + std::f64::consts::PI)).abs() < 1e-12);
    }

    #[test]
    fn invalid_parameters() {
        let bad = |p: ReactionRailParams| PieceLayout::new(p, 1.0).unwrap_err().field;
        let d = ReactionRailParams::default();
        assert_eq!(bad(ReactionRailParams { pitch: 0.0, ..d }), "pitch");
        assert_eq!(bad(ReactionRailParams { piece_length: 0.02, ..d }), "piece_length");
        assert_eq!(bad(ReactionRailParams { start_offset: -0.1, ..d }), "start_offset");
        let l = default_layout(1.0);
        for lead in [0.0, 0.01, 0.015, 0.02, -0.005] {
            assert!(QuadratureCounter::new(l, 0.1, lead).is_err(), "lead {lead}");
        }
        for lead in [0.005, 0.001, 0.025, -0.015] {
            assert!(QuadratureCounter::new(l, 0.1, lead).is_ok(), "lead {lead}");
        }
    }

    #[test]
    fn json_loader() {
        let f = Path::new("r.json");
        let top = |text: &str| {
            let doc = Document::parse(f, text).unwrap();
            let params: ReactionRailParams = doc.deserialize()?;
            params.check(&doc.top()).map(|()| params)
        };
        assert_eq!(top("{}").unwrap(), ReactionRailParams::default());
        let p = top(r#"{"pitch": 0.03, "piece_length": 0.012, "start_offset": 0.5}"#).unwrap();
        assert_eq!((p.pitch, p.piece_length, p.start_offset), (0.03, 0.012, 0.5));
        assert_eq!(top(r#"{"pitch": 0.005}"#).unwrap_err().field, "piece_length");
        assert_eq!(top(r#"{"piece_length": 0.02}"#).unwrap_err().field, "piece_length");
        assert_eq!(top(r#"{"pich": 0.02}"#).unwrap_err().field, "pich");
        assert_eq!(top(r#"{"start_offset": -1}"#).unwrap_err().field, "start_offset");
    }

    /// Finds where the level along a path changes in (a, b), by bisection to 1e-15.
    fn transition(f: impl Fn(f64) -> Level, mut a: f64, mut b: f64) -> f64 {
        let la = f(a);
        assert_ne!(la, f(b));
        while b - a > 1e-15 {
            let m = 0.5 * (a + b);
            if f(m) == la {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    }

    #[test]
    fn signal_edges_where_the_barrier_crosses_piece_edges() {
        let g = Guideway::default();
        let rr = ReactionRail::new(&g, ReactionRailParams::default()).unwrap();
        // In the bend on the outer rail, 2 cm to its left (radius 3.02 m): the barrier at bend
        // angle phi is over rail arc length 2 + 3 phi. Edge at s = 4.00 m (start of piece 200,
        // a falling edge): phi = 2/3 rad.
        let at = |phi: f64| v(3.02 * phi.sin(), 3.02 * phi.cos(), -0.08);
        let level = |phi: f64| rr.read(Rail::Outer, &at(phi)).level;
        assert_eq!(level(2.0 / 3.0 - 1e-9), Level::High);
        assert_eq!(level(2.0 / 3.0 + 1e-9), Level::Low);
        // Piece 200 ends at 4.01 m: phi = 2.01 / 3.
        assert_eq!(level(2.01 / 3.0 - 1e-9), Level::Low);
        assert_eq!(level(2.01 / 3.0 + 1e-9), Level::High);
        let r = rr.read(Rail::Outer, &at(0.7));
        assert!((r.arc_length - 4.1).abs() < 1e-12);
        assert!((r.lateral_offset - 0.02).abs() < 1e-12);
        // Inner rail, 1 cm inside (radius 1.99): s = 2 + 2 phi; 4.00 m at phi = 1.
        let at_in = |phi: f64| v(1.99 * phi.sin(), 1.99 * phi.cos(), -0.08);
        let t = transition(|phi| rr.read(Rail::Inner, &at_in(phi)).level, 0.999, 1.001);
        assert!((t - 1.0).abs() < 1e-12, "{t}");
        assert!((rr.read(Rail::Inner, &at_in(1.0)).lateral_offset + 0.01).abs() < 1e-12);
        // Every transition along a bend arc and along both straights lies on an edge.
        let check = |rail: Rail, path: &dyn Fn(f64) -> Vector3<f64>, u0: f64, u1: f64| {
            let layout = rr.layout(rail);
            let n = 4000;
            let mut found = 0;
            for i in 0..n {
                let a = u0 + (u1 - u0) * i as f64 / n as f64;
                let b = u0 + (u1 - u0) * (i + 1) as f64 / n as f64;
                let f = |u: f64| rr.read(rail, &path(u)).level;
                if f(a) != f(b) {
                    let u = transition(f, a, b);
                    let s = rr.read(rail, &path(u)).arc_length;
                    let k = layout.zone(s + 1e-9) - 1;
                    let e = layout.edge(k).unwrap();
                    assert!((s - e).abs() < 1e-11, "{rail} transition at s = {s}, edge {e}");
                    found += 1;
                }
            }
            found
        };
        // Bend, outer rail at radius 3.02: phi in [0.5001, 0.6001] covers s in
        // [3.5003, 3.8003]: edges at 3.51, 3.52, ..., 3.80 m, 30 of them.
        assert_eq!(check(Rail::Outer, &at, 0.5001, 0.6001), 30);
        // Entry straight, inner rail, 3 cm left of it: x in [-1.505, -1.395] = s in
        // [0.495, 0.605]: edges 0.50, ..., 0.60 m.
        let entry = |x: f64| v(x, 2.03, -0.08);
        assert_eq!(check(Rail::Inner, &entry, -1.505, -1.395), 11);
        // Exit straight, outer rail (x = 3 + eps, heading -y): s = 2 + 1.5 pi - y, so y in
        // [-1.0, -0.9] is s in [7.6124, 7.7124]: edges 7.62, ..., 7.71 m.
        let exit = |y: f64| v(2.99, y, -0.08);
        let found = check(Rail::Outer, &exit, -1.0, -0.9);
        assert_eq!(found, 10);
    }

    /// A rigid vehicle whose O follows the centre line at arc length s_c with yaw = heading:
    /// the inertial position of body point `p`.
    fn on_centre_line(g: &Guideway, s_c: f64, p: &Vector3<f64>) -> Vector3<f64> {
        let c = g.centre_line();
        let o = c.point(s_c).position;
        let o = v(o.x, o.y, 0.0);
        o + Rotation3::from_axis_angle(&Vector3::z_axis(), c.heading(s_c)) * p
    }

    #[test]
    fn corner_barriers_through_the_bend() {
        let g = Guideway::default();
        let rr = ReactionRail::new(&g, ReactionRailParams::default()).unwrap();
        let body = [
            v(0.55, 0.5, -0.08),
            v(0.55, -0.5, -0.08),
            v(-0.55, 0.5, -0.08),
            v(-0.55, -0.5, -0.08),
        ];
        let names = ["front_left", "front_right", "rear_left", "rear_right"];
        let barriers: Vec<LightBarrier> = body
            .iter()
            .zip(names)
            .map(|(p, n)| LightBarrier { name: n.into(), rail: Rail::for_body_point(p).unwrap() })
            .collect();
        let channels = (0..4).map(ChannelKind::Single).collect();
        // From the entry straight (O at s_c = 0.8) through the bend to the exit (s_c = 7.0),
        // 0.5 m/s, sampled at 1 kHz (0.5 mm per sample).
        let (s_start, s_end, speed, dt) = (0.8, 7.0, 0.5, 1e-3);
        let pos = |s_c: f64| body.map(|p| on_centre_line(&g, s_c, &p));
        let mut enc = Encoder::new(rr, barriers, channels, &pos(s_start)).unwrap();
        let initial: Vec<f64> = enc.readings().iter().map(|r| r.arc_length).collect();
        let steps = ((s_end - s_start) / (speed * dt)).round() as usize;
        let mut prev = pos(s_start);
        let mut worst = 0.0f64;
        let mut mid_bend = None;
        for i in 1..=steps {
            let t = i as f64 * dt;
            let s_c = s_start + speed * t;
            let p = pos(s_c);
            let vel: Vec<Vector3<f64>> = p.iter().zip(&prev).map(|(a, b)| (a - b) / dt).collect();
            enc.update(t, &p, &vel);
            for (est, r) in enc.estimates().iter().zip(enc.readings()) {
                // Moving forward: the estimate is the last edge crossed, at most one edge
                // spacing (10 mm) behind the truth and never ahead of it.
                let err = r.arc_length - est.position;
                assert!((-1e-12..0.01 + 1e-9).contains(&err), "error {err} at t = {t}");
                worst = worst.max(err);
            }
            if (s_c - (2.0 + 2.5 * std::f64::consts::FRAC_PI_4)).abs() < 0.25 * speed * dt {
                mid_bend = Some(enc.estimates());
            }
            prev = p;
        }
        assert!(worst > 0.009, "the estimate should lag by up to one edge spacing: {worst}");
        let layouts = [Rail::Outer, Rail::Inner, Rail::Outer, Rail::Inner]
            .map(|r| *enc.reaction_rail().layout(r));
        for (i, est) in enc.estimates().iter().enumerate() {
            let r = enc.readings()[i];
            // Distance travelled along the barrier's rail, within one pitch.
            let travelled = r.arc_length - initial[i];
            assert!((est.distance - travelled).abs() < 0.02, "{} {}", est.distance, travelled);
            // Edges counted = edges between the initial and final true positions.
            let expected =
                layouts[i].zone(r.arc_length) as i64 - layouts[i].zone(initial[i]) as i64;
            assert_eq!(est.edges, expected);
            // Speed from the last two edges.
            let sp = est.speed.unwrap();
            assert!((sp - speed).abs() < 0.05 * speed, "speed {sp}");
        }
        // The front-left barrier travels 6.2 m along the straights and 3 pi / 2 along the
        // outer rail's bend instead of the centre line's 2.5 pi / 2: hand-computed distance.
        let fl = enc.estimates()[0];
        let expected_fl = (s_end - s_start) + 0.5 * std::f64::consts::FRAC_PI_2;
        assert!((fl.distance - expected_fl).abs() < 0.02, "{}", fl.distance);
        // Lateral deflection in the bend: the front-left barrier at radius
        // hypot(2.5 + 0.5, 0.55) from the origin, i.e. 4.996 cm left of the outer rail; the
        // front-right one at hypot(2.0, 0.55), 7.425 cm left of the inner rail.
        let mid = mid_bend.expect("sampled mid-bend");
        assert!((mid[0].lateral_deflection - (9.3025f64.sqrt() - 3.0)).abs() < 1e-9);
        assert!((mid[1].lateral_deflection - (4.3025f64.sqrt() - 2.0)).abs() < 1e-9);
        // On the exit straight the corners are back over their rails.
        assert!(enc.estimates()[0].lateral_deflection.abs() < 1e-12);
        assert!(enc.estimates()[3].lateral_deflection.abs() < 1e-12);
    }

    #[test]
    fn single_barrier_forward_and_back() {
        let g = Guideway::default();
        let rr = ReactionRail::new(&g, ReactionRailParams::default()).unwrap();
        let outer = g.rail(Rail::Outer);
        let layout = *rr.layout(Rail::Outer);
        // Along the outer rail from s = 1.005 (on piece 50), wobbling laterally, forward to
        // s = 6.995 (slot after piece 349), then back to s = 3.3.
        let path = |s: f64| {
            let lp = outer.point(s);
            lp.position + 0.01 * (7.0 * s).sin() * lp.normal - v(0.0, 0.0, 0.0025)
        };
        let mut c = EdgeCounter::new(layout, 1.005);
        assert_eq!(c.zone(), 101);
        let ds: f64 = 2e-4;
        let mut s: f64 = 1.005;
        let n = ((6.995 - 1.005) / ds).round() as usize;
        for i in 1..=n {
            s = 1.005 + i as f64 * ds;
            c.update(i as f64, rr.read(Rail::Outer, &path(s)).level, 1.0);
        }
        // Edges at 1.01, 1.02, ..., 6.99 m: 599 of them; the last crossed is 6.99 m.
        assert_eq!(c.count(), 599);
        assert!((c.position() - 6.99).abs() < 1e-12);
        assert!((c.distance() - (6.99 - 1.005)).abs() < 1e-12);
        let n_back = ((s - 3.3) / ds).round() as usize;
        for i in 1..=n_back {
            let sb = s - i as f64 * ds;
            c.update((n + i) as f64, rr.read(Rail::Outer, &path(sb)).level, -1.0);
        }
        // Back over 6.99 ... 3.30 m: 370 edges; the last crossed (backwards) is 3.30 m.
        assert_eq!(c.count(), 599 - 370);
        assert!((c.position() - 3.30).abs() < 1e-12, "{}", c.position());
        assert_eq!(c.last_edge().unwrap().direction, -1);
        // A wrong direction sign makes the count wrong: the sign really is used.
        let mut c = EdgeCounter::new(layout, 1.005);
        for i in 1..=100 {
            c.update(i as f64, layout.level(1.005 + i as f64 * ds), -1.0);
        }
        assert!(c.count() < 0);
    }

    #[test]
    fn quadrature_pair() {
        let g = Guideway::default();
        let rr = ReactionRail::new(&g, ReactionRailParams::default()).unwrap();
        let outer = g.rail(Rail::Outer);
        let layout = *rr.layout(Rail::Outer);
        let lead = 0.005; // a quarter pitch
        let at = |s: f64| {
            let lp = outer.point(s);
            lp.position + 0.02 * lp.normal
        };
        // Forward from s = 1.5 (entry) to 5.0 (bend), back to 2.2, forward to 2.5: no velocity
        // is given, the direction comes from the two signals.
        let legs: [(f64, f64); 3] = [(1.5, 5.0), (5.0, 2.2), (2.2, 2.5)];
        let mut q = QuadratureCounter::new(layout, 1.5, lead).unwrap();
        let ds: f64 = 2e-4;
        let mut time = 0.0;
        for (a, b) in legs {
            let n = ((b - a) / ds).abs().round() as usize;
            for i in 1..=n {
                let s = a + (b - a) * i as f64 / n as f64;
                time += 1.0;
                let la = rr.read(Rail::Outer, &at(s)).level;
                let lb = rr.read(Rail::Outer, &at(s + lead)).level;
                let dir = if b > a { 1 } else { -1 };
                if let Some(edge) = q.update(time, la, lb) {
                    assert_eq!(edge.direction, dir, "at s = {s}");
                    assert_eq!(q.direction(), dir);
                }
                // Four edges per pitch: the estimate is within 5 mm.
                assert!((q.position() - s).abs() <= 0.005 + 1e-9, "{} vs {s}", q.position());
            }
            // Net count: 4 edges per pitch = 200 per metre.
        }
        assert_eq!(q.skips(), 0);
        assert_eq!(q.count(), ((2.5 - 1.5) * 200.0f64).round() as i64);
        assert!((q.distance() - 1.0).abs() <= 0.005 + 1e-9);
        // Skipping: sample too coarsely (a step of 7 mm crosses two edges at times).
        let mut q = QuadratureCounter::new(layout, 1.5, lead).unwrap();
        for i in 1..=100 {
            let s = 1.5 + 0.007 * i as f64;
            q.update(i as f64, layout.level(s), layout.level(s + lead));
        }
        assert!(q.skips() > 0);
    }

    #[test]
    fn encoder_quadrature_channel_and_errors() {
        let g = Guideway::default();
        let rr = ReactionRail::new(&g, ReactionRailParams::default()).unwrap();
        let b = |n: &str, rail| LightBarrier { name: n.into(), rail };
        let barriers = vec![b("a", Rail::Outer), b("b", Rail::Outer), b("c", Rail::Inner)];
        let p = [v(-1.0, 3.0, -0.08), v(-0.995, 3.0, -0.08), v(-1.0, 2.0, -0.08)];
        let enc =
            Encoder::new(rr, barriers.clone(), vec![ChannelKind::Quadrature(0, 1)], &p).unwrap();
        assert_eq!(enc.estimate(0).position, 1.0);
        let err = Encoder::new(rr, barriers.clone(), vec![ChannelKind::Quadrature(0, 2)], &p)
            .unwrap_err();
        assert_eq!(err.field, "channels");
        let err = Encoder::new(rr, barriers.clone(), vec![ChannelKind::Single(3)], &p).unwrap_err();
        assert_eq!(err.field, "channels");
        let err = Encoder::new(rr, barriers, vec![], &p[..2]).unwrap_err();
        assert_eq!(err.field, "initial_positions");
        // Other guideway: straight (bend angle 0), start offset 0.5 m.
        let g = Guideway::new(GuidewayParams { bend_angle: 0.0, ..Default::default() }).unwrap();
        let params = ReactionRailParams { start_offset: 0.5, ..Default::default() };
        let rr = ReactionRail::new(&g, params).unwrap();
        assert_eq!(rr.read(Rail::Inner, &v(-1.6, 2.0, 0.0)).level, Level::High);
        assert_eq!(rr.read(Rail::Inner, &v(-1.495, 2.0, 0.0)).level, Level::Low);
        assert!(
            (g.convert_arc_length(1.0, Line::Centre, Line::Rail(Rail::Outer)) - 1.0).abs() < 1e-15
        );
    }

    /// The encoder as it was before cheap samples: every barrier read in full at every sample.
    struct FullReader {
        rail: ReactionRail,
        barriers: Vec<LightBarrier>,
        counters: Vec<Counter>,
        readings: Vec<BarrierReading>,
    }

    impl FullReader {
        fn new(enc: &Encoder, initial_positions: &[Vector3<f64>]) -> FullReader {
            let rail = *enc.reaction_rail();
            let barriers = enc.barriers().to_vec();
            let readings =
                barriers.iter().zip(initial_positions).map(|(b, p)| rail.read(b.rail, p)).collect();
            FullReader { rail, barriers, counters: enc.counters.clone(), readings }
        }

        fn update(&mut self, time: f64, positions: &[Vector3<f64>], velocities: &[Vector3<f64>]) {
            for (i, b) in self.barriers.iter().enumerate() {
                self.readings[i] = self.rail.read(b.rail, &positions[i]);
            }
            for counter in &mut self.counters {
                match counter {
                    Counter::Single(i, c) => {
                        let r = &self.readings[*i];
                        let rate = velocities[*i].dot(&r.location.location.foot.tangent);
                        c.update(time, r.level, rate);
                    }
                    Counter::Quadrature(a, b, c) => {
                        c.update(time, self.readings[*a].level, self.readings[*b].level);
                    }
                }
            }
        }
    }

    /// Drives an encoder on `guideway` along a random trajectory and checks every sample
    /// against [`FullReader`]; returns (full readings, barrier samples).
    fn compare_with_full_readings(
        guideway: &Guideway,
        params: ReactionRailParams,
        seed: u64,
        samples: usize,
    ) -> (u64, u64) {
        use rand_distr::{Distribution, StandardUniform};
        use rand_xoshiro::rand_core::SeedableRng;
        let mut rng = rand_xoshiro::Xoshiro256StarStar::seed_from_u64(seed);
        let mut uniform = |a: f64, b: f64| {
            let u: f64 = StandardUniform.sample(&mut rng);
            a + (b - a) * u
        };
        let rr = ReactionRail::new(guideway, params).unwrap();
        let c = guideway.centre_line();
        // Corner barriers, a quadrature partner 5 mm ahead of the front-left one, and a barrier
        // without a channel.
        let body = [
            v(0.55, 0.5, -0.08),
            v(0.55, -0.5, -0.08),
            v(-0.55, 0.5, -0.08),
            v(-0.55, -0.5, -0.08),
            v(0.555, 0.5, -0.08),
            v(0.0, -0.45, -0.08),
        ];
        let barriers: Vec<LightBarrier> = body
            .iter()
            .enumerate()
            .map(|(i, p)| LightBarrier {
                name: format!("b{i}"),
                rail: Rail::for_body_point(p).unwrap(),
            })
            .collect();
        let channels = vec![
            ChannelKind::Single(0),
            ChannelKind::Single(1),
            ChannelKind::Single(2),
            ChannelKind::Single(3),
            ChannelKind::Quadrature(0, 4),
        ];
        // The vehicle: O on the centre line at arc length s_c, shifted laterally by e, yawed by
        // psi from the heading; the start puts the rear barriers exactly on an edge.
        let pose = |s_c: f64, e: f64, psi: f64| -> Vec<Vector3<f64>> {
            let lp = c.point(s_c);
            let o = lp.position + e * lp.normal;
            let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), c.heading(s_c) + psi);
            body.iter().map(|p| v(o.x, o.y, 0.0) + rot * p).collect()
        };
        let (mut s_c, mut e, mut psi) = (0.55, 0.0, 0.0);
        let dt = 2e-4;
        let mut prev = pose(s_c, e, psi);
        let mut enc = Encoder::new(rr, barriers, channels, &prev).unwrap();
        let mut reference = FullReader::new(&enc, &prev);
        let (mut speed, mut wobble, mut phase_left, mut jitter) = (0.0, 0.0, 0usize, false);
        let joints = [c.bend_start(), c.bend_end()];
        for step in 1..=samples {
            if phase_left == 0 {
                // A new phase: at rest, slow or fast, either way, with or without wobble, or
                // jumping about near a joint of the guideway.
                phase_left = uniform(50.0, 3000.0) as usize;
                jitter = false;
                speed = match uniform(0.0, 7.0) as usize {
                    0 => 0.0,
                    1 => uniform(-0.3, 0.3),
                    2 => uniform(-25.0, 25.0),
                    3 => {
                        jitter = true;
                        s_c = joints[uniform(0.0, 2.0) as usize] + uniform(-0.7, 0.7);
                        0.0
                    }
                    _ => uniform(-1.5, 1.5),
                };
                wobble = if uniform(0.0, 1.0) < 0.3 { 0.0 } else { uniform(0.0, 0.2) };
            }
            phase_left -= 1;
            let t = step as f64 * dt;
            // Keep the vehicle on (or just beyond the ends of) the track.
            if (s_c < -0.3 && speed < 0.0) || (s_c > c.length() + 0.3 && speed > 0.0) {
                speed = -speed;
            }
            s_c += speed * dt;
            e = 0.06 * wobble * (37.0 * t).sin() + 1e-5 * wobble * uniform(-1.0, 1.0);
            psi = 0.05 * wobble * (23.0 * t).cos();
            let p = if jitter {
                // Jumps of up to 3 cm along and 15 cm across the track.
                pose(s_c + uniform(-0.03, 0.03), uniform(-0.15, 0.15), uniform(-0.1, 0.1))
            } else {
                pose(s_c, e, psi)
            };
            let mut vel: Vec<Vector3<f64>> =
                p.iter().zip(&prev).map(|(a, b)| (a - b) / dt).collect();
            match uniform(0.0, 50.0) as usize {
                // A velocity along the radius in the bend (its sign along the rail is unclear).
                0 => {
                    let k = uniform(-2.0, 2.0);
                    vel.iter_mut().zip(&p).for_each(|(w, q)| *w = k * v(q.x, q.y, 0.3))
                }
                1 => vel.iter_mut().for_each(|w| *w = Vector3::zeros()),
                _ => {}
            }
            enc.update(t, &p, &vel);
            reference.update(t, &p, &vel);
            assert_eq!(enc.counters, reference.counters, "seed {seed}, sample {step}");
            for (k, tr) in enc.trackers.iter().enumerate() {
                assert_eq!(tr.level, reference.readings[k].level, "seed {seed}, sample {step}");
            }
            if uniform(0.0, 1.0) < 0.1 {
                assert_eq!(enc.readings(), &reference.readings[..], "seed {seed}, sample {step}");
                for i in 0..enc.channels().len() {
                    let first = match enc.channels()[i] {
                        ChannelKind::Single(a) | ChannelKind::Quadrature(a, _) => a,
                    };
                    assert_eq!(
                        enc.estimate(i).lateral_deflection,
                        reference.readings[first].lateral_offset
                    );
                }
            } else if uniform(0.0, 1.0) < 0.1 {
                // An estimate without the readings asked for first.
                assert_eq!(
                    enc.estimate(1).lateral_deflection,
                    reference.readings[1].lateral_offset,
                    "seed {seed}, sample {step}"
                );
            }
            prev = p;
        }
        (enc.full_readings, (samples * body.len()) as u64)
    }

    /// A subnormal velocity in the bend: v . t of a full reading rounds to zero (the channel
    /// keeps its last direction), so the cheap path must not take a direction from it either.
    #[test]
    fn subnormal_velocities_in_the_bend_keep_the_last_direction() {
        let g = Guideway::new(GuidewayParams::default()).unwrap();
        let rail = ReactionRail::new(&g, ReactionRailParams::default()).unwrap();
        let line = g.rail(Rail::Outer);
        let r = line.radius;
        let at = |phi: f64| v(r * phi.sin(), r * phi.cos(), 0.0);
        let tangent = |phi: f64| v(phi.cos(), -phi.sin(), 0.0);
        // The middle of the zone at 70 degrees into the bend.
        let layout = *rail.layout(Rail::Outer);
        let zone = layout.zone(line.entry_length + r * 70f64.to_radians());
        let lower_edge = layout.edge(zone - 1).unwrap();
        let middle = 0.5 * (lower_edge + layout.edge(zone).unwrap());
        let phi = (middle - line.entry_length) / r;
        let barriers = vec![LightBarrier { name: "b".into(), rail: Rail::Outer }];
        let start = at(phi);
        let mut encoder =
            Encoder::new(rail, barriers, vec![ChannelKind::Single(0)], &[start]).unwrap();
        let mut full = FullReader::new(&encoder, &[start]);
        let samples = [
            // Backwards, slowly, within the zone.
            (at(phi - 1e-6 / r), -0.01 * tangent(phi)),
            // The same place with a subnormal velocity along +x.
            (at(phi - 1e-6 / r), v(5e-324, 0.0, 0.0)),
            // Across the lower edge at rest: the count follows the last direction.
            (at((lower_edge - 0.002 - line.entry_length) / r), v(0.0, 0.0, 0.0)),
        ];
        for (k, (p, velocity)) in samples.iter().enumerate() {
            let time = 0.1 * (k + 1) as f64;
            encoder.update(time, &[*p], &[*velocity]);
            full.update(time, &[*p], &[*velocity]);
            assert_eq!(encoder.counters, full.counters, "sample {k}");
        }
    }

    #[test]
    fn cheap_samples_agree_with_full_readings() {
        // Joints on edges (the defaults) and between them.
        let guideways = [
            GuidewayParams::default(),
            GuidewayParams { entry_length: 2.0043, ..Default::default() },
            GuidewayParams { bend_angle: std::f64::consts::PI, ..Default::default() },
            GuidewayParams { bend_angle: 0.3, entry_length: 1.0, ..Default::default() },
            GuidewayParams { bend_angle: 0.0, ..Default::default() },
            GuidewayParams {
                inner_radius: 0.8,
                outer_radius: 1.8,
                exit_length: 0.5,
                ..Default::default()
            },
        ];
        let (mut full, mut all) = (0, 0);
        for (k, params) in guideways.iter().enumerate() {
            let g = Guideway::new(*params).unwrap();
            for seed in 0..3 {
                let pieces = ReactionRailParams {
                    start_offset: [0.0, 0.0037, 0.0121][seed],
                    piece_length: [0.01, 0.01, 0.006][seed],
                    ..Default::default()
                };
                let seed = 100 * k as u64 + seed as u64;
                let (f, a) = compare_with_full_readings(&g, pieces, seed, 40_000);
                full += f;
                all += a;
            }
        }
        // Most samples are cheap (here about 1 in 6 is a full reading: the trajectories cross
        // edges and jump about far more often than a real ride).
        assert!(full > 0 && full * 4 < all, "{full} full readings of {all}");
    }
}
