//! Rails carried by flexible spans: each rail of the guideway rests on a row of simply
//! supported spans ([`Span`]) laid end to end along the rail's own arc length, and deflects
//! under the heads that run on it.
//!
//! Each rail's deflection on a span of length L is w(xi, t) = sum_n q_n(t) sin(n pi xi / L)
//! (downward positive, xi the distance from the span's start), each mode a damped oscillator
//! driven by the forces of the heads on that span:
//!
//! ```text
//! q_n'' + 2 zeta omega_n q_n' + omega_n^2 q_n = (1 / M) sum_heads F_h sin(n pi xi_h / L)
//! ```
//!
//! with F_h the head's pull on the rail (its lift force plus its stop force, downward on the
//! rail). A deflected rail is lower: the head's air gap is delta = z_rail - w(s_h) - p_z, and its
//! rate has the span's motion under the moving head in it, w' = sum_n (q_n' phi_n + q_n phi_n'
//! s_h'). A head before the first span, past the last or on the other rail's spans feels no
//! deflection and loads no mode; at a pier both neighbouring spans' mode shapes are zero, so
//! a head crosses from one span to the next without a jump in its gap or its force.
//!
//! Spans may instead be continuous over their piers: consecutive spans form girders
//! ([`Girder`]), each one beam over several spans pinned at every pier, with the girder's modes
//! (a finite-element model's, at unit modal mass) in place of each span's sines. A girder has
//! as many modes as its spans have modes each; its modal coordinate j obeys
//! q_j'' + 2 zeta omega_j q_j' + omega_j^2 q_j = sum_heads F_h phi_j(s_h), and the deflection
//! under a head is sum_j q_j phi_j(s_h), its slope continuous over the piers within a girder.
//!
//! Where the file gives the girders' lateral bending stiffness, the rails also bend sideways:
//! the same modes (a uniform beam's mode shapes do not depend on its stiffness) at the
//! frequencies scaled by sqrt(EI_lateral / EI), driven by the heads' guidance forces on the
//! rails, shifting each rail's centre line toward the vehicle's left by v = sum q_j phi_j(s_h).
//!
//! The modal coordinates of every rail, span (or girder) and mode are states of the vehicle's
//! integration, the vertical ones first, then the lateral ones; [`FlexibleRails::accelerations`]
//! gives their rates.

use std::f64::consts::PI;

use std::sync::Arc;

use super::girder::{Girder, GirderPoint};
use super::guideway::Rail;
use super::span::Span;
use maglev_geometry::{Field, InputError};

/// The most spans a rail takes: at four modes each, both rails' spans add at most 32,000
/// states (64,000 where they bend sideways too), integrated with the vehicle's.
pub const MAX_SPANS: usize = 4000;

/// The spans under the rails as a guideway object writes them (`"spans"`; docs/formats.md).
/// Either `length` and `count` (equal spans) or `lengths` (one per span, in order).
#[derive(Debug, Clone, Default, PartialEq, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SpansFormat {
    /// Arc length along each rail where the first span begins \[m\] (default 0, the start of
    /// the entry straight).
    pub start: Option<f64>,
    /// Length of every span \[m\], with `count`.
    pub length: Option<f64>,
    /// Number of equal spans per rail, with `length`.
    pub count: Option<usize>,
    /// The length of each span in order \[m\], instead of `length` and `count`.
    pub lengths: Option<Vec<f64>>,
    /// Mass per length of a rail with its girder \[kg/m\].
    pub mass_per_length: f64,
    /// Bending stiffness EI of a rail's girder in the vertical plane \[N m^2\].
    pub bending_stiffness: f64,
    /// Modal damping ratio, the same for every mode, in \[0, 1) (default 0.02).
    pub damping_ratio: Option<f64>,
    /// Modes per span (default 4).
    pub modes: Option<usize>,
    /// How the spans rest on their piers: `"simply_supported"` (the default: each span a beam
    /// of its own) or `"continuous"` (girders over several spans, pinned at every pier).
    pub support: Option<String>,
    /// With `"continuous"`: spans per girder (default: every span in one girder), the last
    /// girder taking what is left.
    pub spans_per_girder: Option<usize>,
    /// Bending stiffness EI of a rail's girder in the horizontal plane \[N m^2\]: given, the
    /// rails bend sideways too (the same modes, driven by the guidance forces).
    pub lateral_bending_stiffness: Option<f64>,
}

/// The most work the distinct girders' eigenproblems may take (the sum of their models' sizes
/// cubed): 1 200 degrees of freedom cubed, fifty times over.
const MAX_GIRDER_WORK: f64 = 50.0 * 1200.0 * 1200.0 * 1200.0;

/// Default modal damping ratio of a span: 2 %, a welded steel girder's order.
pub const DEFAULT_SPAN_DAMPING: f64 = 0.02;
/// Default number of modes per span.
pub const DEFAULT_SPAN_MODES: usize = 4;

impl SpansFormat {
    /// The spans these fields describe; `at` is where they are in their file.
    pub fn check(&self, at: &Field<'_>) -> Result<FlexibleRails, InputError> {
        let continuous = match self.support.as_deref() {
            None | Some("simply_supported") => false,
            Some("continuous") => true,
            Some(other) => {
                return Err(at.child("support").error(format!(
                    "`{other}` is not a support: \"simply_supported\" or \"continuous\""
                )))
            }
        };
        if self.spans_per_girder.is_some() && !continuous {
            return Err(at.child("spans_per_girder").error(
                "goes with `\"support\": \"continuous\"`: simply supported spans are each a girder",
            ));
        }
        let start = self.start.unwrap_or(0.0);
        if !start.is_finite() {
            return Err(at.child("start").error(format!("must be a finite number, found {start}")));
        }
        let lengths = match (&self.lengths, self.length, self.count) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(at
                    .child("lengths")
                    .error("give either `lengths` or `length` with `count`, not both"))
            }
            (Some(lengths), None, None) => lengths.clone(),
            (None, Some(length), Some(count)) => {
                if count == 0 || count > MAX_SPANS {
                    return Err(at
                        .child("count")
                        .error(format!("must be 1 to {MAX_SPANS} spans, found {count}")));
                }
                vec![length; count]
            }
            (None, Some(_), None) => {
                return Err(at.child("count").error("is missing: how many spans of `length`"))
            }
            (None, None, Some(_)) => {
                return Err(at.child("length").error("is missing: the length of each span [m]"))
            }
            (None, None, None) => {
                return Err(at.error("needs the spans' lengths: `length` and `count`, or `lengths`"))
            }
        };
        if lengths.is_empty() || lengths.len() > MAX_SPANS {
            return Err(at
                .child("lengths")
                .error(format!("must list 1 to {MAX_SPANS} spans, found {}", lengths.len())));
        }
        let damping = self.damping_ratio.unwrap_or(DEFAULT_SPAN_DAMPING);
        let modes = self.modes.unwrap_or(DEFAULT_SPAN_MODES);
        let mut spans = Vec::with_capacity(lengths.len());
        for (k, &length) in lengths.iter().enumerate() {
            let span =
                Span::new(length, self.mass_per_length, self.bending_stiffness, damping, modes)
                    .map_err(|e| {
                        let field = match e.field {
                            "length" if self.lengths.is_some() => at.child("lengths").item(k),
                            "length" => at.child("length"),
                            other => at.child(other),
                        };
                        field.error(e.reason)
                    })?;
            spans.push(span);
        }
        let end = start + lengths.iter().sum::<f64>();
        if !end.is_finite() {
            return Err(at
                .child("lengths")
                .error("the spans end beyond the range of 64-bit floats"));
        }
        let lateral = match self.lateral_bending_stiffness {
            None => None,
            Some(ei) => {
                let ei = at.child("lateral_bending_stiffness").positive(ei)?;
                Some((ei / self.bending_stiffness).sqrt())
            }
        };
        if !continuous {
            return Ok(FlexibleRails::new(start, spans).with_lateral(lateral));
        }
        let per_girder = self.spans_per_girder.unwrap_or(lengths.len());
        if per_girder == 0 {
            return Err(at.child("spans_per_girder").error("must be at least 1"));
        }
        // Girders of the same spans share their modes: a guideway of equal girders solves one
        // eigenproblem.
        let mut solved: Vec<(Vec<f64>, Arc<Girder>)> = Vec::new();
        let mut girders = Vec::new();
        // Each distinct girder is a dense eigenproblem of its model's size n, some n^3 / 2
        // operations: held to about a minute's set-up in all.
        let mut distinct: Vec<&[f64]> = Vec::new();
        for group in lengths.chunks(per_girder) {
            if !distinct.contains(&group) {
                distinct.push(group);
            }
        }
        let work: f64 = distinct
            .iter()
            .map(|g| (Girder::degrees_of_freedom(g.len(), modes) as f64).powi(3))
            .sum();
        if work > MAX_GIRDER_WORK {
            return Err(at.child("lengths").error(format!(
                "{} girders of different spans, each a model of its own ({work:.1e} operations \
                 to solve, more than {MAX_GIRDER_WORK:.0e}): fewer distinct girders, fewer \
                 spans per girder or fewer modes",
                distinct.len()
            )));
        }
        for (g, group) in lengths.chunks(per_girder).enumerate() {
            let girder = match solved.iter().find(|(l, _)| l == group) {
                Some((_, girder)) => girder.clone(),
                None => {
                    let girder =
                        Girder::new(group, self.mass_per_length, self.bending_stiffness, modes)
                            .map_err(|reason| {
                                let field = if self.spans_per_girder.is_some() {
                                    at.child("spans_per_girder")
                                } else {
                                    at.child("support")
                                };
                                field.error(format!("girder {}: {reason}", g + 1))
                            })?;
                    let girder = Arc::new(girder);
                    solved.push((group.to_vec(), girder.clone()));
                    girder
                }
            };
            girders.push(girder);
        }
        Ok(FlexibleRails::continuous(start, spans, girders, per_girder).with_lateral(lateral))
    }
}

/// One mode's constants, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mode {
    /// omega_n^2 \[1/s^2\].
    stiffness: f64,
    /// 2 zeta omega_n \[1/s\].
    damping: f64,
}

/// A span's place on its rail and its modes' constants.
#[derive(Debug, Clone, PartialEq)]
struct PlacedSpan {
    span: Span,
    /// Arc length of its start \[m\].
    start: f64,
    /// pi / L \[1/m\].
    wavenumber: f64,
    /// 1 / M \[1/kg\].
    inverse_modal_mass: f64,
    modes: Vec<Mode>,
}

/// Where on the spans a point of a rail is: which span's modes, and the phase pi xi / L of the
/// first mode there; on a continuous girder, the girder and where on its elements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpanPoint {
    /// Index of the span's (or its girder's) first modal coordinate among the rails' modal
    /// coordinates.
    pub first_mode: usize,
    /// On continuous spans: the girder's index on its rail and where on it the point is.
    pub girder: Option<(usize, GirderPoint)>,
    /// Index of the span on its rail.
    pub span: usize,
    /// The sine and cosine of the phase pi xi / L (in \[0, pi\]), from which every mode's
    /// shape follows (computed once: a ride evaluates each head's shapes twice a stage, for its
    /// gap and for its force).
    pub phase_sin_cos: (f64, f64),
    /// pi / L \[1/m\].
    pub wavenumber: f64,
}

/// A girder's place on its rail.
#[derive(Debug, Clone, PartialEq)]
struct PlacedGirder {
    girder: Arc<Girder>,
    /// Arc length of its start \[m\].
    start: f64,
    /// Index of its first modal coordinate on its rail.
    first_coordinate: usize,
}

/// Both rails' spans: the same row of spans under each rail, along each rail's own arc length
/// (module documentation). The modal coordinates are ordered rail (inner, outer), span (or
/// girder), mode.
#[derive(Debug, Clone, PartialEq)]
pub struct FlexibleRails {
    spans: Vec<PlacedSpan>,
    /// The spans' end \[m\].
    end: f64,
    /// Modes per span (each span's sines, or what each span adds to its girder).
    modes: usize,
    /// Continuous spans: the girders on a rail and how many spans each holds (the last may
    /// hold fewer); empty for simply supported spans.
    girders: Vec<PlacedGirder>,
    spans_per_girder: usize,
    /// Modal coordinates per rail and direction.
    per_rail: usize,
    /// sqrt(EI_lateral / EI) if the rails bend sideways too.
    lateral: Option<f64>,
    /// Per span, the weights of its girder's coordinates in its midspan deflection (empty for
    /// simply supported spans, whose shapes at midspan are 1, 0, -1, 0, ...).
    midspan_weights: Vec<Vec<f64>>,
    /// Per modal coordinate (both rails, in the coordinates' order): 2 zeta omega, omega^2 and
    /// 1 / M, flat so that the modal accelerations are one loop the compiler vectorises.
    coordinate_damping: Vec<f64>,
    coordinate_stiffness: Vec<f64>,
    coordinate_inverse_mass: Vec<f64>,
}

impl FlexibleRails {
    /// The rails on `spans` laid end to end from arc length `start` \[m\]. Every span has the
    /// same number of modes ([`SpansFormat::check`] makes them so).
    pub fn new(start: f64, spans: Vec<Span>) -> FlexibleRails {
        let modes = spans.first().map_or(0, Span::modes);
        let mut at = start;
        let spans: Vec<PlacedSpan> = spans
            .into_iter()
            .map(|span| {
                let placed = PlacedSpan {
                    start: at,
                    wavenumber: PI / span.length(),
                    inverse_modal_mass: 1.0 / span.modal_mass(),
                    modes: (1..=span.modes())
                        .map(|n| {
                            let w = span.natural_frequency(n);
                            Mode { stiffness: w * w, damping: 2.0 * span.damping_ratio() * w }
                        })
                        .collect(),
                    span,
                };
                at += placed.span.length();
                placed
            })
            .collect();
        let per_coordinate = |of: &dyn Fn(&PlacedSpan, &Mode) -> f64| -> Vec<f64> {
            let one_rail = spans.iter().flat_map(|p| p.modes.iter().map(move |m| of(p, m)));
            one_rail.clone().chain(one_rail).collect()
        };
        FlexibleRails {
            coordinate_damping: per_coordinate(&|_, m| m.damping),
            coordinate_stiffness: per_coordinate(&|_, m| m.stiffness),
            coordinate_inverse_mass: per_coordinate(&|p, _| p.inverse_modal_mass),
            per_rail: spans.len() * modes,
            lateral: None,
            spans,
            end: at,
            modes,
            girders: Vec::new(),
            spans_per_girder: 1,
            midspan_weights: Vec::new(),
        }
    }

    /// The rails on `spans` laid end to end from arc length `start` \[m\], continuous over
    /// their piers: `girders` in order, each over `spans_per_girder` of the spans (the last
    /// over the rest), with modes at unit modal mass and the spans' damping ratio.
    pub fn continuous(
        start: f64,
        spans: Vec<Span>,
        girders: Vec<Arc<Girder>>,
        spans_per_girder: usize,
    ) -> FlexibleRails {
        let mut rails = FlexibleRails::new(start, spans);
        let damping = rails.spans.first().map_or(0.0, |p| p.span.damping_ratio());
        let mut first_coordinate = 0;
        rails.girders = girders
            .into_iter()
            .enumerate()
            .map(|(g, girder)| {
                let placed = PlacedGirder {
                    start: rails.spans[g * spans_per_girder].start,
                    first_coordinate,
                    girder,
                };
                first_coordinate += placed.girder.modes();
                placed
            })
            .collect();
        rails.spans_per_girder = spans_per_girder;
        rails.per_rail = first_coordinate;
        let one_rail: Vec<f64> =
            rails.girders.iter().flat_map(|g| g.girder.frequencies().to_vec()).collect();
        let both = || one_rail.iter().chain(&one_rail);
        rails.coordinate_damping = both().map(|w| 2.0 * damping * w).collect();
        rails.coordinate_stiffness = both().map(|w| w * w).collect();
        rails.coordinate_inverse_mass = vec![1.0; 2 * first_coordinate];
        rails.midspan_weights = (0..rails.spans.len())
            .map(|k| {
                let girder = &rails.girders[k / spans_per_girder].girder;
                let mut weights = vec![0.0; girder.modes()];
                let at = girder.span_point(k % spans_per_girder, 0.5);
                girder.for_each_shape(&at, |j, phi, _| weights[j] = phi);
                weights
            })
            .collect();
        rails
    }

    /// The same rails bending sideways too if `frequency_ratio` = sqrt(EI_lateral / EI) is
    /// given: lateral coordinates after the vertical ones, with the vertical modes' shapes,
    /// modal masses and damping ratio, at the frequencies times the ratio.
    pub fn with_lateral(mut self, frequency_ratio: Option<f64>) -> FlexibleRails {
        let Some(ratio) = frequency_ratio else { return self };
        self.lateral = Some(ratio);
        let n = self.coordinate_stiffness.len();
        for i in 0..n {
            self.coordinate_stiffness.push(self.coordinate_stiffness[i] * ratio * ratio);
            self.coordinate_damping.push(self.coordinate_damping[i] * ratio);
            self.coordinate_inverse_mass.push(self.coordinate_inverse_mass[i]);
        }
        self
    }

    /// True if the rails bend sideways too.
    pub fn bends_sideways(&self) -> bool {
        self.lateral.is_some()
    }

    /// The modal coordinates of both rails' vertical bending (the lateral ones follow them).
    pub fn vertical_coordinates(&self) -> usize {
        2 * self.per_rail
    }

    /// True if the spans are continuous over their piers (girders of several spans).
    pub fn is_continuous(&self) -> bool {
        !self.girders.is_empty()
    }

    /// The state's name of modal coordinate `j` of both rails (counted from 0), without its
    /// kind: `RAIL.SPAN.MODE`, or `RAIL.GIRDER.MODE` on continuous spans (RAIL `inner` or
    /// `outer`, the rest counted from 1); and the kind, `span_mode` or `girder_mode`, or for
    /// the sideways coordinates `lateral_span_mode` or `lateral_girder_mode`.
    pub fn coordinate_name(&self, j: usize) -> (&'static str, String) {
        let lateral = j >= self.vertical_coordinates();
        let j = j % self.vertical_coordinates().max(1);
        let rail = if j < self.per_rail { "inner" } else { "outer" };
        let j = j % self.per_rail.max(1);
        if self.girders.is_empty() {
            let modes = self.modes.max(1);
            let kind = if lateral { "lateral_span_mode" } else { "span_mode" };
            (kind, format!("{rail}.{}.{}", j / modes + 1, j % modes + 1))
        } else {
            let g = self.girders.partition_point(|g| g.first_coordinate <= j) - 1;
            let mode = j - self.girders[g].first_coordinate;
            let kind = if lateral { "lateral_girder_mode" } else { "girder_mode" };
            (kind, format!("{rail}.{}.{}", g + 1, mode + 1))
        }
    }

    /// Spans per rail.
    pub fn span_count(&self) -> usize {
        self.spans.len()
    }

    /// Modes per span.
    pub fn modes_per_span(&self) -> usize {
        self.modes
    }

    /// Modal coordinates of both rails (2 x spans x modes, twice if they bend sideways too);
    /// the state holds as many rates.
    pub fn modal_coordinates(&self) -> usize {
        2 * self.per_rail * (1 + usize::from(self.lateral.is_some()))
    }

    /// The `k`-th span of either rail.
    pub fn span(&self, k: usize) -> &Span {
        &self.spans[k].span
    }

    /// Arc length where span `k` begins \[m\].
    pub fn span_start(&self, k: usize) -> f64 {
        self.spans[k].start
    }

    /// The arc length where the first span begins and the last ends \[m\].
    pub fn extent(&self) -> (f64, f64) {
        (self.spans.first().map_or(self.end, |s| s.start), self.end)
    }

    /// Where arc length `s` \[m\] of `rail` lies on the spans, if it does.
    #[inline]
    pub fn locate(&self, rail: Rail, s: f64) -> Option<SpanPoint> {
        let (first, end) = self.extent();
        if !(s >= first && s <= end) {
            return None;
        }
        // The spans are ordered: the last one that starts at or before s.
        let k = self.spans.partition_point(|p| p.start <= s).saturating_sub(1);
        let p = &self.spans[k];
        let rail_index = rail.index();
        let phase = ((s - p.start) * p.wavenumber).clamp(0.0, PI);
        let (first_mode, girder) = if self.girders.is_empty() {
            ((rail_index * self.spans.len() + k) * self.modes, None)
        } else {
            self.girder_point(rail_index, k, s)
        };
        Some(SpanPoint {
            first_mode,
            girder,
            span: k,
            phase_sin_cos: phase.sin_cos(),
            wavenumber: p.wavenumber,
        })
    }

    /// The deflection w \[m, downward\] and its rate w' \[m/s\] at a point of the spans moving
    /// along the rail at `arc_rate` \[m/s\], at modal coordinates `q` and rates `qd` (all
    /// rails' and spans').
    #[inline]
    pub fn deflection(&self, at: &SpanPoint, arc_rate: f64, q: &[f64], qd: &[f64]) -> (f64, f64) {
        if at.girder.is_some() {
            return self.girder_deflection(at, arc_rate, q, qd);
        }
        let (q, qd) = (&q[at.first_mode..][..self.modes], &qd[at.first_mode..][..self.modes]);
        let mut shapes = ModeShapes::from_sin_cos(at.phase_sin_cos);
        let (mut w, mut rate) = (0.0, 0.0);
        for n in 0..self.modes {
            let (sin, cos) = shapes.next_pair();
            let slope = (n + 1) as f64 * at.wavenumber * cos;
            w += q[n] * sin;
            rate += qd[n] * sin + q[n] * slope * arc_rate;
        }
        (w, rate)
    }

    /// Calls `each(j, phi_j, dphi_j/ds, d2phi_j/ds2)` for every modal coordinate j (its index
    /// among all the rails' coordinates) that [`Self::deflection`] reads at `at`: the shape
    /// \[-\], slope \[1/m\] and curvature \[1/m^2\] there, so that w = sum_j q_j phi_j and
    /// w' = sum_j (qd_j phi_j + q_j phi_j' s') (the plant's exact Jacobian). With `sideways`,
    /// the lateral coordinates' (nothing if the rails do not bend sideways).
    pub fn for_each_shape_derivative(
        &self,
        at: &SpanPoint,
        sideways: bool,
        mut each: impl FnMut(usize, f64, f64, f64),
    ) {
        let first = match (sideways, self.lateral) {
            (false, _) => at.first_mode,
            (true, Some(_)) => at.first_mode + self.vertical_coordinates(),
            (true, None) => return,
        };
        if let Some((g, point)) = &at.girder {
            let girder = &self.girders[*g].girder;
            girder.for_each_shape_derivative(point, |j, phi, slope, curvature| {
                each(first + j, phi, slope, curvature)
            });
            return;
        }
        let mut shapes = ModeShapes::from_sin_cos(at.phase_sin_cos);
        for n in 0..self.modes {
            let (sin, cos) = shapes.next_pair();
            let k = (n + 1) as f64 * at.wavenumber;
            each(first + n, sin, k * cos, -k * k * sin);
        }
    }

    /// Modal coordinate `j`'s coefficients in q_j'' = -2 zeta omega q_j' - omega^2 q_j + Q_j / M
    /// ([`Self::accelerations`]): (2 zeta omega \[1/s\], omega^2 \[1/s^2\], 1 / M \[1/kg\]).
    pub fn coordinate_coefficients(&self, j: usize) -> (f64, f64, f64) {
        (self.coordinate_damping[j], self.coordinate_stiffness[j], self.coordinate_inverse_mass[j])
    }

    /// The modal coordinates whose values [`Self::deflection`] reads at `at`: its span's
    /// modes, or its girder's (indices among all the rails' modal coordinates; the rates are
    /// the same indices among the rates).
    pub fn deflection_coordinates(&self, at: &SpanPoint) -> std::ops::Range<usize> {
        let count = match &at.girder {
            Some((g, _)) => self.girders[*g].girder.modes(),
            None => self.modes,
        };
        at.first_mode..at.first_mode + count
    }

    /// The sideways shift v \[m, toward the vehicle's left\] of the rail's centre line and its
    /// rate v' \[m/s\] at a point of the spans moving along the rail at `arc_rate` \[m/s\]
    /// (0 if the rails do not bend sideways).
    #[inline]
    pub fn lateral_deflection(
        &self,
        at: &SpanPoint,
        arc_rate: f64,
        q: &[f64],
        qd: &[f64],
    ) -> (f64, f64) {
        if self.lateral.is_none() {
            return (0.0, 0.0);
        }
        self.sideways_deflection(at, arc_rate, q, qd)
    }

    /// [`Self::lateral_deflection`] of rails that bend sideways (out of line, so that the one
    /// call of [`Self::deflection`] a vertical evaluation makes is inlined).
    #[inline(never)]
    fn sideways_deflection(
        &self,
        at: &SpanPoint,
        arc_rate: f64,
        q: &[f64],
        qd: &[f64],
    ) -> (f64, f64) {
        self.deflection(&self.sideways(at), arc_rate, q, qd)
    }

    /// Adds a force `force` \[N, toward the vehicle's left on the rail\] at a point of the
    /// spans to the lateral modal forces in `modal_forces` (nothing if the rails do not bend
    /// sideways).
    #[inline]
    pub fn add_lateral_force(&self, at: &SpanPoint, force: f64, modal_forces: &mut [f64]) {
        if self.lateral.is_some() {
            self.add_sideways_force(at, force, modal_forces);
        }
    }

    /// The same point's place among the sideways coordinates (the vertical ones' shapes).
    fn sideways(&self, at: &SpanPoint) -> SpanPoint {
        SpanPoint { first_mode: at.first_mode + self.vertical_coordinates(), ..*at }
    }

    /// [`Self::add_lateral_force`] on rails that bend sideways (out of line, as
    /// [`Self::sideways_deflection`]).
    #[inline(never)]
    fn add_sideways_force(&self, at: &SpanPoint, force: f64, modal_forces: &mut [f64]) {
        self.add_force(&self.sideways(at), force, modal_forces);
    }

    /// Adds a force `force` \[N, downward on the rail\] at a point of the spans to the modal
    /// forces `modal_forces` (one per modal coordinate) \[N\].
    #[inline]
    pub fn add_force(&self, at: &SpanPoint, force: f64, modal_forces: &mut [f64]) {
        if at.girder.is_some() {
            return self.girder_add_force(at, force, modal_forces);
        }
        let out = &mut modal_forces[at.first_mode..][..self.modes];
        let mut shapes = ModeShapes::from_sin_cos(at.phase_sin_cos);
        for f in out {
            *f += force * shapes.next_pair().0;
        }
    }

    // The girders' paths out of line: inlined, they made the simply supported spans' callers
    // too large to inline these, which cost a four-vehicle line 8 % more instructions.

    /// Where on its girder arc length `s` \[m\] of span `k` of the rail `rail_index` is: the
    /// girder's first coordinate among all, the girder and the point.
    #[inline(never)]
    fn girder_point(
        &self,
        rail_index: usize,
        k: usize,
        s: f64,
    ) -> (usize, Option<(usize, GirderPoint)>) {
        let g = k / self.spans_per_girder;
        let placed = &self.girders[g];
        let at = placed.girder.locate(s - placed.start);
        (rail_index * self.per_rail + placed.first_coordinate, Some((g, at)))
    }

    /// [`Self::deflection`] on a girder.
    #[inline(never)]
    fn girder_deflection(
        &self,
        at: &SpanPoint,
        arc_rate: f64,
        q: &[f64],
        qd: &[f64],
    ) -> (f64, f64) {
        let Some((g, point)) = &at.girder else { return (0.0, 0.0) };
        let girder = &self.girders[*g].girder;
        let n = girder.modes();
        let (q, qd) = (&q[at.first_mode..][..n], &qd[at.first_mode..][..n]);
        let (mut w, mut rate) = (0.0, 0.0);
        girder.for_each_shape(point, |j, phi, slope| {
            w += q[j] * phi;
            rate += qd[j] * phi + q[j] * slope * arc_rate;
        });
        (w, rate)
    }

    /// [`Self::add_force`] on a girder.
    #[inline(never)]
    fn girder_add_force(&self, at: &SpanPoint, force: f64, modal_forces: &mut [f64]) {
        let Some((g, point)) = &at.girder else { return };
        let girder = &self.girders[*g].girder;
        let out = &mut modal_forces[at.first_mode..][..girder.modes()];
        girder.for_each_shape(point, |j, phi, _| out[j] += force * phi);
    }

    /// The modal accelerations: `qdd` = -2 zeta omega qd - omega^2 q + Q / M, for modal
    /// coordinates `q`, rates `qd` and modal forces `modal_forces` \[N\].
    pub fn accelerations(&self, q: &[f64], qd: &[f64], modal_forces: &[f64], qdd: &mut [f64]) {
        // One flat loop over the coordinates, every slice cut to its length first so that it
        // runs without bounds checks and vectorises (span by span, with a division per
        // coordinate, it cost a third of a ride's time; span by span without, 9 %).
        let n = qdd.len();
        let (q, qd, forces) = (&q[..n], &qd[..n], &modal_forces[..n]);
        let damping = &self.coordinate_damping[..n];
        let stiffness = &self.coordinate_stiffness[..n];
        let inverse_mass = &self.coordinate_inverse_mass[..n];
        for i in 0..n {
            qdd[i] = -damping[i] * qd[i] - stiffness[i] * q[i] + inverse_mass[i] * forces[i];
        }
    }

    /// The modal coordinates of the static deflection under modal forces `modal_forces`:
    /// q_n = Q_n / (M omega_n^2) \[m\], into `q`.
    pub fn static_coordinates(&self, modal_forces: &[f64], q: &mut [f64]) {
        for (i, (out, force)) in q.iter_mut().zip(modal_forces).enumerate() {
            *out = self.coordinate_inverse_mass[i] * force / self.coordinate_stiffness[i];
        }
    }

    /// Every span's deflection at midspan \[m, downward\] for modal coordinates `q`, into `out`
    /// (one per span, both rails' rows in turn, as the coordinates): sum_n q_n sin(n pi / 2),
    /// the shapes 1, 0, -1, 0, ... exactly (what a run's span peaks read at every row).
    pub fn midspan_deflections(&self, q: &[f64], out: &mut [f64]) {
        if !self.girders.is_empty() {
            let spans = self.spans.len();
            for (i, out) in out.iter_mut().enumerate() {
                let (rail, k) = (i / spans, i % spans);
                let first =
                    rail * self.per_rail + self.girders[k / self.spans_per_girder].first_coordinate;
                let weights = &self.midspan_weights[k];
                *out = q[first..][..weights.len()].iter().zip(weights).map(|(q, w)| q * w).sum();
            }
            return;
        }
        const SHAPES: [f64; 4] = [1.0, 0.0, -1.0, 0.0];
        for (q, out) in q.chunks_exact(self.modes).zip(out.iter_mut()) {
            *out = q.iter().zip(SHAPES.iter().cycle()).map(|(q, shape)| q * shape).sum();
        }
    }

    /// The deflection \[m, downward\] of span `k` of `rail` at the fraction `fraction` of its
    /// length, for modal coordinates `q` (a point fixed on the span: no arc rate).
    pub fn deflection_at(&self, rail: Rail, k: usize, fraction: f64, q: &[f64]) -> f64 {
        let rail_index = rail.index();
        if !self.girders.is_empty() {
            let s = self.spans[k].start + fraction.clamp(0.0, 1.0) * self.spans[k].span.length();
            // Only a fraction that is not a number puts the point off the spans.
            let at = self.locate(rail, s.min(self.end));
            return at.map_or(f64::NAN, |at| self.deflection(&at, 0.0, q, q).0);
        }
        let first = (rail_index * self.spans.len() + k) * self.modes;
        let mut shapes = ModeShapes::from_sin_cos((fraction.clamp(0.0, 1.0) * PI).sin_cos());
        q[first..first + self.modes].iter().map(|q| q * shapes.next_pair().0).sum()
    }
}

/// sin(n phi) and cos(n phi) for n = 1, 2, ... by the angle-addition recurrence: one sin/cos
/// for all modes of a point.
struct ModeShapes {
    step: (f64, f64),
    current: (f64, f64),
}

impl ModeShapes {
    /// The shapes at a phase phi from (sin phi, cos phi).
    fn from_sin_cos(step: (f64, f64)) -> ModeShapes {
        ModeShapes { step, current: (0.0, 1.0) }
    }

    /// (sin n phi, cos n phi) of the next n.
    #[inline]
    fn next_pair(&mut self) -> (f64, f64) {
        let ((s, c), (ds, dc)) = (self.current, self.step);
        self.current = (s * dc + c * ds, c * dc - s * ds);
        self.current
    }
}

#[cfg(test)]
mod tests {
    use super::super::span::moving_load_modes;
    use super::*;

    fn rails() -> FlexibleRails {
        let spans = (0..3).map(|k| Span::new(3.0 + k as f64, 40.0, 2e5, 0.02, 5).unwrap());
        FlexibleRails::new(1.0, spans.collect())
    }

    /// The shapes' slopes and curvatures are the central differences of the shapes and the
    /// slopes along the rail, on simply supported spans (sines) and continuous girders that
    /// bend sideways too (Hermite elements, away from their nodes, where the curvature
    /// jumps); and the shapes are those [`FlexibleRails::deflection`] sums.
    #[test]
    fn the_shapes_derivatives_are_their_differences_along_the_rail() {
        let girders: SpansFormat = serde_json::from_str(
            r#"{ "start": 1.0, "length": 2.5, "count": 4, "mass_per_length": 40,
            "bending_stiffness": 2e5, "modes": 3, "support": "continuous",
            "lateral_bending_stiffness": 1e5 }"#,
        )
        .unwrap();
        let doc = maglev_geometry::Document::parse(std::path::Path::new("g.json"), "{}").unwrap();
        let girders = girders.check(&doc.top().child("spans")).unwrap();
        for (rails, points) in [(rails(), [1.3, 4.1, 7.77, 9.9]), (girders, [1.3, 3.61, 6.1, 9.9])]
        {
            let n = rails.modal_coordinates();
            let q: Vec<f64> = (0..n).map(|i| 1e-3 * ((i * 7 % 11) as f64 - 5.0)).collect();
            for s in points {
                for sideways in [false, true] {
                    let shapes = |s: f64| {
                        let at = rails.locate(Rail::Outer, s).unwrap();
                        let mut out = Vec::new();
                        rails.for_each_shape_derivative(&at, sideways, |j, phi, slope, curv| {
                            out.push((j, phi, slope, curv))
                        });
                        out
                    };
                    let (here, h) = (shapes(s), 1e-5);
                    let (ahead, behind) = (shapes(s + h), shapes(s - h));
                    // Rails that do not bend sideways have no sideways shapes.
                    let expected = !sideways || rails.bends_sideways();
                    assert_eq!(!here.is_empty(), expected, "s = {s}, sideways {sideways}");
                    for ((&(j, phi, slope, curv), a), b) in here.iter().zip(&ahead).zip(&behind) {
                        let (d_phi, d_slope) = ((a.1 - b.1) / (2.0 * h), (a.2 - b.2) / (2.0 * h));
                        let scale = slope.abs().max(curv.abs()).max(1.0);
                        assert!((slope - d_phi).abs() < 1e-6 * scale, "{s} {j}: {slope} {d_phi}");
                        assert!((curv - d_slope).abs() < 1e-5 * scale, "{s} {j}: {curv} {d_slope}");
                        assert!(phi.is_finite());
                    }
                    // The shapes are those the deflection sums.
                    let at = rails.locate(Rail::Outer, s).unwrap();
                    let summed: f64 = here.iter().map(|&(j, phi, ..)| q[j] * phi).sum();
                    let (w, _) = if sideways {
                        rails.lateral_deflection(&at, 0.0, &q, &q)
                    } else {
                        rails.deflection(&at, 0.0, &q, &q)
                    };
                    assert!((summed - w).abs() < 1e-15, "{s}: {summed} {w}");
                }
            }
        }
    }

    /// The midspans read at once are each span's deflection at half its length.
    #[test]
    fn the_midspan_deflections_are_the_deflections_at_half_length() {
        let rails = rails();
        let q: Vec<f64> =
            (0..rails.modal_coordinates()).map(|i| 1e-3 * ((i * 7 % 11) as f64 - 5.0)).collect();
        let mut midspans = vec![0.0; 2 * rails.span_count()];
        rails.midspan_deflections(&q, &mut midspans);
        for (i, rail) in [Rail::Inner, Rail::Outer].into_iter().enumerate() {
            for k in 0..rails.span_count() {
                let at_half = rails.deflection_at(rail, k, 0.5, &q);
                let found = midspans[i * rails.span_count() + k];
                assert!((found - at_half).abs() < 1e-15, "{rail:?} {k}: {found} {at_half}");
            }
        }
    }

    #[test]
    fn a_point_is_on_the_span_that_holds_it_and_the_shapes_are_the_span_s() {
        let r = rails();
        assert_eq!(r.modal_coordinates(), 2 * 3 * 5);
        assert!(r.locate(Rail::Inner, 0.99).is_none());
        assert!(r.locate(Rail::Inner, 13.01).is_none());
        // 1 + 3 + 4 = 8: the third span, 0.5 m in, on the outer rail.
        let at = r.locate(Rail::Outer, 8.5).unwrap();
        assert_eq!((at.span, at.first_mode), (2, (3 + 2) * 5));
        let mut q = vec![0.0; 30];
        q[at.first_mode + 2] = 1e-3;
        let (w, _) = r.deflection(&at, 0.0, &q, &vec![0.0; 30]);
        let expected = 1e-3 * (3.0 * PI * 0.5 / 5.0).sin();
        assert!((w - expected).abs() < 1e-15, "{w} {expected}");
        // The same coordinates on the inner rail leave it straight.
        assert_eq!(r.deflection(&r.locate(Rail::Inner, 8.5).unwrap(), 0.0, &q, &q).0, 0.0);
        assert!((r.deflection_at(Rail::Outer, 2, 0.1, &q) - expected).abs() < 1e-15);
    }

    #[test]
    fn the_rate_of_a_moving_point_is_the_time_derivative_of_its_deflection() {
        let r = rails();
        let q: Vec<f64> = (0..30).map(|i| 1e-4 * ((i * 7 % 11) as f64 - 5.0)).collect();
        let qd: Vec<f64> = (0..30).map(|i| 1e-3 * ((i * 5 % 13) as f64 - 6.0)).collect();
        let (s0, v) = (5.3, 2.5);
        let w = |t: f64| {
            let qt: Vec<f64> = q.iter().zip(&qd).map(|(q, qd)| q + qd * t).collect();
            let at = r.locate(Rail::Inner, s0 + v * t).unwrap();
            r.deflection(&at, 0.0, &qt, &qd).0
        };
        let h = 1e-6;
        let numeric = (w(h) - w(-h)) / (2.0 * h);
        let (_, rate) = r.deflection(&r.locate(Rail::Inner, s0).unwrap(), v, &q, &qd);
        assert!((rate - numeric).abs() < 1e-8 * numeric.abs().max(1e-6), "{rate} {numeric}");
    }

    #[test]
    fn a_force_at_rest_deflects_its_span_as_the_span_alone_says() {
        let r = rails();
        let at = r.locate(Rail::Inner, 2.2).unwrap();
        let mut forces = vec![0.0; 30];
        r.add_force(&at, 500.0, &mut forces);
        let mut q = vec![0.0; 30];
        r.static_coordinates(&forces, &mut q);
        let span = r.span(0);
        for x in [0.3, 1.2, 2.0] {
            let here = r.deflection(&r.locate(Rail::Inner, 1.0 + x).unwrap(), 0.0, &q, &q).0;
            let alone = span.static_deflection(500.0, 1.2, x);
            assert!((here - alone).abs() < 1e-15, "{here} {alone}");
        }
        // At rest with those coordinates, nothing accelerates.
        let mut qdd = vec![1.0; 30];
        r.accelerations(&q, &vec![0.0; 30], &forces, &mut qdd);
        assert!(qdd.iter().all(|a| a.abs() < 1e-9), "{qdd:?}");
    }

    /// One RK4 step of the rails' modal coordinates `q`, rates `qd` from `t` by `h` \[s\],
    /// under a force `force(t)` \[N\] at arc length `at(t)` of the inner rail: the modal forces
    /// and accelerations a run integrates.
    fn rk4_step(
        r: &FlexibleRails,
        (q, qd): (&mut [f64], &mut [f64]),
        t: f64,
        h: f64,
        load: &dyn Fn(f64) -> Option<(f64, f64)>,
    ) {
        let m = q.len();
        let rates = |t: f64, q: &[f64], qd: &[f64]| -> (Vec<f64>, Vec<f64>) {
            let mut forces = vec![0.0; m];
            if let Some((s, f)) = load(t) {
                if let Some(at) = r.locate(Rail::Inner, s) {
                    r.add_force(&at, f, &mut forces);
                }
            }
            let mut qdd = vec![0.0; m];
            r.accelerations(q, qd, &forces, &mut qdd);
            (qd.to_vec(), qdd)
        };
        let shifted = |base: &[f64], k: &[f64], by: f64| -> Vec<f64> {
            base.iter().zip(k).map(|(b, k)| b + by * k).collect()
        };
        let (k1q, k1v) = rates(t, q, qd);
        let (k2q, k2v) =
            rates(t + h / 2.0, &shifted(q, &k1q, h / 2.0), &shifted(qd, &k1v, h / 2.0));
        let (k3q, k3v) =
            rates(t + h / 2.0, &shifted(q, &k2q, h / 2.0), &shifted(qd, &k2v, h / 2.0));
        let (k4q, k4v) = rates(t + h, &shifted(q, &k3q, h), &shifted(qd, &k3v, h));
        for i in 0..m {
            q[i] += h / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
            qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }

    /// A constant force crossing a span at constant speed, through the rails' modal forces and
    /// accelerations (what a run integrates), integrated by RK4: the modal coordinates follow
    /// Frýba's closed-form series mode by mode to 1e-6 of their largest value, slow, at the
    /// first mode's resonance (Omega_1 = omega_1) and fast, undamped and damped.
    #[test]
    fn a_force_crossing_a_span_follows_frybas_series() {
        for zeta in [0.0, 0.03] {
            let span = Span::new(20.0, 2000.0, 5e9, zeta, 3).unwrap();
            let resonance = span.natural_frequency(1) * span.length() / PI;
            for speed in [0.2 * resonance, resonance, 2.5 * resonance] {
                let r = FlexibleRails::new(0.0, vec![span.clone()]);
                let (mut q, mut qd) = (vec![0.0; 6], vec![0.0; 6]);
                let crossing = span.length() / speed;
                let steps = 4000;
                let h = crossing / steps as f64;
                let load = |t: f64| Some((speed * t, 1e5));
                let mut worst: f64 = 0.0;
                let mut largest: f64 = 0.0;
                for k in 0..steps {
                    rk4_step(&r, (&mut q, &mut qd), k as f64 * h, h, &load);
                    let exact = moving_load_modes(&span, 1e5, speed, (k + 1) as f64 * h);
                    for (n, e) in exact.iter().enumerate() {
                        worst = worst.max((q[n] - e).abs());
                        largest = largest.max(e.abs());
                    }
                }
                assert!(
                    worst < 1e-6 * largest,
                    "zeta {zeta}, {speed} m/s: {worst:e} of {largest:e}"
                );
                // The other rail's span stays at rest.
                assert!(q[3..].iter().all(|v| *v == 0.0));
            }
        }
    }

    /// Free vibration of a span through the rails' accelerations: undamped, its energy (kinetic
    /// and strain, `Span::energy`) stays what it was to 1e-8 over fifty periods of its first
    /// mode (RK4 itself loses (omega h)^6 / 72 of a mode's energy a step: 2e-9 here); damped, each mode decays as the damped oscillator's closed form,
    /// q0 e^(-zeta omega t) (cos omega_d t + zeta / sqrt(1 - zeta^2) sin omega_d t).
    #[test]
    fn free_vibration_keeps_its_energy_undamped_and_decays_at_the_damping_ratio() {
        let start = [1e-3, -5e-4, 2e-4];
        for zeta in [0.0, 0.05] {
            let span = Span::new(20.0, 2000.0, 5e9, zeta, 3).unwrap();
            let r = FlexibleRails::new(0.0, vec![span.clone()]);
            let (mut q, mut qd) = (vec![0.0; 6], vec![0.0; 6]);
            q[..3].copy_from_slice(&start);
            let energy = span.energy(&q[..3], &qd[..3]);
            let period = 2.0 * PI / span.natural_frequency(1);
            // omega_3 h = 0.01.
            let h = 0.01 / span.natural_frequency(3);
            let steps = (50.0 * period / h).round() as usize;
            for k in 0..steps {
                rk4_step(&r, (&mut q, &mut qd), k as f64 * h, h, &|_| None);
            }
            let t = steps as f64 * h;
            if zeta == 0.0 {
                let now = span.energy(&q[..3], &qd[..3]);
                assert!((now - energy).abs() < 1e-8 * energy, "{now} against {energy}");
            }
            for n in 1..=3 {
                let w = span.natural_frequency(n);
                let wd = w * (1.0 - zeta * zeta).sqrt();
                let exact = start[n - 1]
                    * (-zeta * w * t).exp()
                    * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
                assert!(
                    (q[n - 1] - exact).abs() < 1e-6 * start[n - 1].abs(),
                    "zeta {zeta}, mode {n}: {} against {exact}",
                    q[n - 1]
                );
            }
        }
    }

    #[test]
    fn a_layout_that_is_not_physical_is_refused_with_its_field() {
        let doc = maglev_geometry::Document::parse(std::path::Path::new("g.json"), "{}").unwrap();
        let at = doc.top().child("spans");
        let spans = |json: &str| -> SpansFormat { serde_json::from_str(json).unwrap() };
        let base = r#""mass_per_length": 40, "bending_stiffness": 2e5"#;
        let cases = [
            (format!(r#"{{"length": 3, {base}}}"#), "spans.count"),
            (format!(r#"{{"length": 3, "count": 0, {base}}}"#), "spans.count"),
            (format!(r#"{{"lengths": [3, -1], {base}}}"#), "spans.lengths[1]"),
            (format!(r#"{{"lengths": [3], "length": 3, {base}}}"#), "spans.lengths"),
            (
                format!(r#"{{"length": 3, "count": 2, "damping_ratio": 1.0, {base}}}"#),
                "damping_ratio",
            ),
            (
                r#"{"length": 3, "count": 2, "mass_per_length": 0, "bending_stiffness": 1}"#
                    .to_string(),
                "mass_per_length",
            ),
            (format!(r#"{{"length": 3, "count": 2, "support": "fixed", {base}}}"#), "support"),
            (
                format!(r#"{{"length": 3, "count": 2, "spans_per_girder": 2, {base}}}"#),
                "spans_per_girder",
            ),
            (
                format!(
                    r#"{{"length": 3, "count": 2, "support": "continuous", "spans_per_girder": 0,
                    {base}}}"#
                ),
                "spans_per_girder",
            ),
            (
                format!(r#"{{"length": 3, "count": 40, "support": "continuous", {base}}}"#),
                "spans.support",
            ),
        ];
        for (json, field) in cases {
            let e = spans(&json).check(&at).unwrap_err().to_string();
            assert!(e.contains("g.json") && e.contains(field), "{json}: {e}");
        }
        assert!(spans(&format!(r#"{{"length": 3, "count": 2, {base}}}"#)).check(&at).is_ok());
    }

    /// Two equal spans continuous over their middle pier, a force at rest at the middle of the
    /// first: the deflection under it is 23 F L^3 / (1536 EI) (a continuous beam's closed
    /// form; 0.72 of the simply supported span's F L^3 / (48 EI)), the second span lifts, and
    /// the midspans read at once are the deflections at half length.
    #[test]
    fn a_continuous_girder_deflects_as_the_continuous_beam_says() {
        let (length, ei, force) = (2.5, 2e5, 800.0);
        let spans: SpansFormat = serde_json::from_str(&format!(
            r#"{{ "start": 1.0, "length": {length}, "count": 4, "mass_per_length": 40,
            "bending_stiffness": {ei}, "modes": 16, "support": "continuous",
            "spans_per_girder": 2 }}"#
        ))
        .unwrap();
        let doc = maglev_geometry::Document::parse(std::path::Path::new("g.json"), "{}").unwrap();
        let r = spans.check(&doc.top().child("spans")).unwrap();
        assert!(r.is_continuous());
        assert_eq!(r.modal_coordinates(), 2 * 2 * 32);
        assert_eq!(r.coordinate_name(33), ("girder_mode", "inner.2.2".to_string()));
        assert_eq!(r.coordinate_name(64), ("girder_mode", "outer.1.1".to_string()));
        let n = r.modal_coordinates();
        // The first span of the second girder, on the outer rail.
        let at = r.locate(Rail::Outer, 1.0 + 2.0 * length + 0.5 * length).unwrap();
        let mut forces = vec![0.0; n];
        r.add_force(&at, force, &mut forces);
        let mut q = vec![0.0; n];
        r.static_coordinates(&forces, &mut q);
        let under = r.deflection(&at, 0.0, &q, &q).0;
        let exact = 23.0 * force * length.powi(3) / (1536.0 * ei);
        // 32 modes of the two spans: the truncated modal sum is within 1e-4 of it.
        assert!((under / exact - 1.0).abs() < 1e-4, "{under} {exact}");
        let next = r.deflection_at(Rail::Outer, 3, 0.5, &q);
        assert!(next < 0.0, "the loaded span's neighbour lifts: {next}");
        // The other girder and the other rail stay straight.
        assert_eq!(r.deflection_at(Rail::Outer, 1, 0.5, &q), 0.0);
        assert_eq!(r.deflection_at(Rail::Inner, 2, 0.5, &q), 0.0);
        let mut midspans = vec![0.0; 8];
        r.midspan_deflections(&q, &mut midspans);
        for (i, rail) in [Rail::Inner, Rail::Outer].into_iter().enumerate() {
            for k in 0..4 {
                let at_half = r.deflection_at(rail, k, 0.5, &q);
                assert!((midspans[4 * i + k] - at_half).abs() < 1e-15, "{rail:?} {k}");
            }
        }
        // At rest with those coordinates nothing accelerates, and the rate of a moving point is
        // the time derivative of its deflection.
        let mut qdd = vec![1.0; n];
        r.accelerations(&q, &vec![0.0; n], &forces, &mut qdd);
        assert!(qdd.iter().all(|a| a.abs() < 1e-9));
        let qd: Vec<f64> = (0..n).map(|i| 1e-3 * ((i * 5 % 13) as f64 - 6.0)).collect();
        let (s0, v) = (1.0 + 2.0 * length - 0.3, 2.0);
        let w = |t: f64| {
            let qt: Vec<f64> = q.iter().zip(&qd).map(|(q, qd)| q + qd * t).collect();
            r.deflection(&r.locate(Rail::Outer, s0 + v * t).unwrap(), 0.0, &qt, &qd).0
        };
        let numeric = (w(1e-6) - w(-1e-6)) / 2e-6;
        let (_, rate) = r.deflection(&r.locate(Rail::Outer, s0).unwrap(), v, &q, &qd);
        assert!((rate - numeric).abs() < 1e-7 * numeric.abs(), "{rate} {numeric}");
    }

    /// Rails that bend sideways have lateral coordinates after the vertical ones, at the
    /// frequencies of the beam with the lateral stiffness; a force sideways bends them as that
    /// beam says and leaves the vertical coordinates alone, and the reverse.
    #[test]
    fn rails_that_bend_sideways_are_the_same_spans_with_their_lateral_stiffness() {
        let spans: SpansFormat = serde_json::from_str(
            r#"{ "start": 1.0, "length": 3, "count": 2, "mass_per_length": 40,
            "bending_stiffness": 2e5, "lateral_bending_stiffness": 5e4, "modes": 5 }"#,
        )
        .unwrap();
        let doc = maglev_geometry::Document::parse(std::path::Path::new("g.json"), "{}").unwrap();
        let r = spans.check(&doc.top().child("spans")).unwrap();
        assert!(r.bends_sideways());
        assert_eq!((r.vertical_coordinates(), r.modal_coordinates()), (20, 40));
        assert_eq!(r.coordinate_name(23), ("lateral_span_mode", "inner.1.4".to_string()));
        let n = r.modal_coordinates();
        let at = r.locate(Rail::Outer, 4.0 + 1.1).unwrap();
        let mut forces = vec![0.0; n];
        r.add_lateral_force(&at, 300.0, &mut forces);
        assert!(forces[..20].iter().all(|f| *f == 0.0));
        let mut q = vec![0.0; n];
        r.static_coordinates(&forces, &mut q);
        let sideways = Span::new(3.0, 40.0, 5e4, 0.02, 5).unwrap();
        for x in [0.4, 1.1, 2.5] {
            let here = r.locate(Rail::Outer, 4.0 + x).unwrap();
            let (v, _) = r.lateral_deflection(&here, 0.0, &q, &q);
            let alone = sideways.static_deflection(300.0, 1.1, x);
            assert!((v - alone).abs() < 1e-15, "{v} {alone}");
            assert_eq!(r.deflection(&here, 0.0, &q, &q).0, 0.0);
        }
        // Free vibration of the first lateral mode: q'' = -omega^2 q at the lateral beam's omega.
        let mut q = vec![0.0; n];
        q[20 + 10] = 1e-3;
        let mut qdd = vec![0.0; n];
        r.accelerations(&q, &vec![0.0; n], &vec![0.0; n], &mut qdd);
        let w = sideways.natural_frequency(1);
        assert!((qdd[30] / (-w * w * 1e-3) - 1.0).abs() < 1e-12, "{}", qdd[30]);
    }

    /// Continuous girders that bend sideways too: the lateral coordinates are named after the
    /// girders, and a force sideways bends a rail as the same force downward does, times the
    /// ratio of the stiffnesses (the same beam, the same modes).
    #[test]
    fn continuous_girders_bend_sideways_as_they_bend_down_at_their_stiffness() {
        let spans: SpansFormat = serde_json::from_str(
            r#"{ "length": 2, "count": 3, "mass_per_length": 25, "bending_stiffness": 1.8e6,
            "lateral_bending_stiffness": 4.5e5, "modes": 3, "support": "continuous" }"#,
        )
        .unwrap();
        let doc = maglev_geometry::Document::parse(std::path::Path::new("g.json"), "{}").unwrap();
        let r = spans.check(&doc.top().child("spans")).unwrap();
        assert_eq!((r.vertical_coordinates(), r.modal_coordinates()), (18, 36));
        assert_eq!(r.coordinate_name(35), ("lateral_girder_mode", "outer.1.9".to_string()));
        let n = r.modal_coordinates();
        let at = r.locate(Rail::Inner, 2.7).unwrap();
        let (mut down, mut sideways) = (vec![0.0; n], vec![0.0; n]);
        r.add_force(&at, 100.0, &mut down);
        r.add_lateral_force(&at, 100.0, &mut sideways);
        let (mut q_down, mut q_sideways) = (vec![0.0; n], vec![0.0; n]);
        r.static_coordinates(&down, &mut q_down);
        r.static_coordinates(&sideways, &mut q_sideways);
        for s in [0.5, 2.7, 5.1] {
            let here = r.locate(Rail::Inner, s).unwrap();
            let w = r.deflection(&here, 0.0, &q_down, &q_down).0;
            let v = r.lateral_deflection(&here, 0.0, &q_sideways, &q_sideways).0;
            assert!((v - 4.0 * w).abs() < 1e-12 * w.abs().max(1e-9), "at {s}: {v} {w}");
        }
    }
}
