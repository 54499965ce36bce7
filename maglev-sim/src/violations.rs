//! Physical limits a run broke: a run can finish and still describe a vehicle that failed (a
//! load it cannot lift, controllers that let the gaps hit the stops, a vehicle driven off its
//! guideway). Found from the recorded rows after the run, so they cost the integration nothing.

use maglev_geometry::Num;

use crate::columns::Quantity;
use crate::scenario::{EventKind, Scenario};
use crate::timeseries::TimeSeries;

/// How close to its set point a head must come to count as levitating \[m\].
pub const LEVITATION_BAND: f64 = 20e-6;

/// How long a head may take after levitation is switched on to reach its set point \[s\].
pub const LIFT_OFF_TIME: f64 = 1.0;

/// What limit was broken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViolationKind {
    /// Levitation was on, but the head did not come within [`LEVITATION_BAND`] of its set
    /// point within [`LIFT_OFF_TIME`] (worst value: the largest gap after that time).
    NoLiftOff,
    /// A levitating head touched a stop: its gap reached the lower stop (worst value: the
    /// largest gap) or the upper one (the smallest gap).
    StopContact,
    /// A working point's lateral offset beyond its magnet's pole width, the guidance range
    /// (worst value: the largest |offset|).
    LateralOffset,
    /// The vehicle's mass centre left the guideway's length (worst value: the track position
    /// farthest outside; limit: the end it passed).
    OffGuideway,
    /// A coil's voltage held at the amplifier's limit for longer than the scenario allows
    /// (worst value: the longest stretch \[s\]).
    AmplifierLimit,
}

impl ViolationKind {
    /// The name in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            ViolationKind::NoLiftOff => "no_lift_off",
            ViolationKind::StopContact => "stop_contact",
            ViolationKind::LateralOffset => "lateral_offset",
            ViolationKind::OffGuideway => "off_guideway",
            ViolationKind::AmplifierLimit => "amplifier_limit",
        }
    }
}

/// One broken limit: of which point (none for the whole vehicle), from when, how far.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// What was broken.
    pub kind: ViolationKind,
    /// The head it concerns, if one.
    pub point: Option<String>,
    /// The first recorded instant at which the limit was broken \[s\].
    pub first_time: f64,
    /// The worst value reached (in the unit of the limit; see [`ViolationKind`]).
    pub worst_value: f64,
    /// The limit \[m, s\].
    pub limit: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = self.point.as_deref().unwrap_or("vehicle");
        write!(
            f,
            "{what}: {} from t = {} s (worst {}, limit {})",
            self.kind.name(),
            self.first_time,
            Num(self.worst_value),
            Num(self.limit)
        )
    }
}

/// The intervals `(from, to)` in which levitation is switched on.
fn levitation_windows(scenario: &Scenario, end: f64) -> Vec<(f64, f64)> {
    let mut windows = Vec::new();
    let mut on = scenario.start.levitating.then_some(0.0);
    for event in &scenario.timeline {
        match event.kind {
            EventKind::LevitationOn if on.is_none() => on = Some(event.time),
            EventKind::LevitationOff => {
                if let Some(from) = on.take() {
                    windows.push((from, event.time));
                }
            }
            _ => {}
        }
    }
    if let Some(from) = on {
        windows.push((from, end));
    }
    windows
}

fn set_point_at(scenario: &Scenario, t: f64) -> f64 {
    let mut set_point = scenario.controller.set_point;
    for event in &scenario.timeline {
        if let EventKind::SetPoint(gap) = event.kind {
            if event.time <= t {
                set_point = gap;
            }
        }
    }
    set_point
}

/// Extends `found` with a violation of `kind` for the rows `(time, value)` for which `broken`
/// holds: the first such time and the worst value by `worse`.
fn scan(
    found: &mut Vec<Violation>,
    kind: ViolationKind,
    point: Option<&str>,
    limit: f64,
    rows: impl Iterator<Item = (f64, f64)>,
    broken: impl Fn(f64) -> bool,
    worse: impl Fn(f64, f64) -> bool,
) {
    let mut hit: Option<(f64, f64)> = None;
    for (t, v) in rows.filter(|&(_, v)| broken(v)) {
        hit = Some(match hit {
            None => (t, v),
            Some((first, worst)) => (first, if worse(v, worst) { v } else { worst }),
        });
    }
    if let Some((first_time, worst_value)) = hit {
        found.push(Violation {
            kind,
            point: point.map(str::to_string),
            first_time,
            worst_value,
            limit,
        });
    }
}

/// The limits a run broke, head by head in head order, then the vehicle's. `heads` are the
/// support magnets' names; `pole_width` the magnets' guidance range \[m\]; `guideway_length`
/// the centre line's length \[m\].
pub fn find_violations(
    scenario: &Scenario,
    record: &TimeSeries,
    heads: &[String],
    pole_width: f64,
    guideway_length: f64,
) -> Vec<Violation> {
    let Some(time) = record.series(Quantity::Time, None) else { return Vec::new() };
    let end = time.last().copied().unwrap_or(0.0);
    let windows = levitation_windows(scenario, end);
    let stops = &scenario.stops;
    let in_windows = |t: f64| windows.iter().any(|&(a, b)| t >= a && t <= b);
    let mut found = Vec::new();
    for head in heads {
        let Some(gap) = record.series(Quantity::AirGap, Some(head)) else { continue };
        let rows = || time.iter().copied().zip(gap.iter().copied());
        // Levitating: from the head's first arrival near its set point in a window to the
        // window's end.
        let mut levitating: Vec<(f64, f64)> = Vec::new();
        for &(from, to) in &windows {
            let near = |(t, g): &(f64, f64)| {
                *t >= from && *t <= to && (g - set_point_at(scenario, *t)).abs() <= LEVITATION_BAND
            };
            match rows().find(near) {
                Some((arrived, _)) => levitating.push((arrived, to)),
                None if to - from >= LIFT_OFF_TIME => {
                    let late = from + LIFT_OFF_TIME;
                    let after = rows().filter(|&(t, _)| t >= late && t <= to);
                    scan(
                        &mut found,
                        ViolationKind::NoLiftOff,
                        Some(head),
                        set_point_at(scenario, late) + LEVITATION_BAND,
                        after,
                        |_| true,
                        |v, worst| v > worst,
                    );
                }
                None => {}
            }
        }
        let held = |t: f64| levitating.iter().any(|&(a, b)| t >= a && t <= b);
        let held_rows = || rows().filter(|&(t, _)| held(t));
        scan(
            &mut found,
            ViolationKind::StopContact,
            Some(head),
            stops.lower_gap,
            held_rows(),
            |g| g >= stops.lower_gap,
            |v, worst| v > worst,
        );
        scan(
            &mut found,
            ViolationKind::StopContact,
            Some(head),
            stops.upper_gap,
            held_rows(),
            |g| g <= stops.upper_gap,
            |v, worst| v < worst,
        );
        if let Some(offset) = record.series(Quantity::LateralOffset, Some(head)) {
            scan(
                &mut found,
                ViolationKind::LateralOffset,
                Some(head),
                pole_width,
                time.iter().copied().zip(offset.iter().map(|e| e.abs())),
                |e| e > pole_width,
                |v, worst| v > worst,
            );
        }
        if let Some(voltage) = record.series(Quantity::Voltage, Some(head)) {
            let limit = scenario.controller.voltage_limit;
            let allowed = scenario.amplifier_limit_time;
            // The longest stretch of rows at the limit while levitation is on.
            let (mut start, mut longest, mut first) = (None, 0.0f64, None);
            for (&t, &u) in time.iter().zip(&voltage) {
                if u.abs() >= limit * (1.0 - 1e-12) && in_windows(t) {
                    let from = *start.get_or_insert(t);
                    longest = longest.max(t - from);
                    if t - from > allowed && first.is_none() {
                        first = Some(t);
                    }
                } else {
                    start = None;
                }
            }
            if let Some(first_time) = first {
                found.push(Violation {
                    kind: ViolationKind::AmplifierLimit,
                    point: Some(head.clone()),
                    first_time,
                    worst_value: longest,
                    limit: allowed,
                });
            }
        }
    }
    if let Some(track) = record.series(Quantity::TrackPosition, None) {
        let rows = || time.iter().copied().zip(track.iter().copied());
        scan(&mut found, ViolationKind::OffGuideway, None, 0.0, rows(), |s| s < 0.0, |v, w| v < w);
        let length = guideway_length;
        scan(
            &mut found,
            ViolationKind::OffGuideway,
            None,
            length,
            rows(),
            |s| s > length,
            |v, w| v > w,
        );
    }
    found
}
