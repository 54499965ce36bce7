//! Physical limits a run broke: a run can finish and still describe a vehicle that failed (a
//! load it cannot lift, controllers that let the gaps hit the stops, a vehicle driven off its
//! guideway). [`ViolationMonitor`] watches the rows as the run records them, one at a time, so
//! it costs the integration nothing and needs no row kept. A state that diverges
//! ([`DivergenceLimits`](crate::DivergenceLimits)) is checked by the simulation itself after every integration step and
//! stops the run.

use maglev_geometry::Num;

use crate::columns::{Column, Quantity, RecordedPoint};
use crate::scenario::{EventKind, Scenario};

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
    /// The state diverged and the run stopped there ([`DivergenceLimits`](crate::DivergenceLimits)): a component of the
    /// state or of its rate is not finite (worst value: that value, which JSON writes as
    /// `null`; limit: the largest finite double), or the speed of O, the rate of the angles or
    /// the tilt passed its bound (worst value: the value found \[m/s, rad/s, rad\]; limit: the
    /// bound).
    Diverged,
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
            ViolationKind::Diverged => "diverged",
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
    /// The limit \[m, s, m/s, rad/s, rad\].
    pub limit: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = self.point.as_deref().unwrap_or("vehicle");
        let (kind, t, worst) =
            (self.kind.name(), maglev_geometry::Seconds(self.first_time), Num(self.worst_value));
        if self.limit == f64::MAX {
            // A value that had to be finite (a diverged state).
            write!(f, "{what}: {kind} from t = {t} s (worst {worst}, limit: finite)")
        } else {
            write!(f, "{what}: {kind} from t = {t} s (worst {worst}, limit {})", Num(self.limit))
        }
    }
}

/// The levitation windows of a scenario: the intervals `(from, to)` in which levitation is
/// switched on; one still on at the end of the timeline runs to infinity (until the run's end
/// is known).
pub(crate) fn levitation_windows(scenario: &Scenario) -> Vec<(f64, f64)> {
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
        windows.push((from, f64::INFINITY));
    }
    windows
}

/// A limit broken at some rows: the first such row's time and the worst value so far.
#[derive(Debug, Clone, Copy, Default)]
struct Hit(Option<(f64, f64)>);

impl Hit {
    /// A row at `t` broke the limit with value `v`; `worse(v, worst)` says whether `v` is the
    /// new worst.
    fn update(&mut self, t: f64, v: f64, worse: impl Fn(f64, f64) -> bool) {
        self.0 = Some(match self.0 {
            None => (t, v),
            Some((first, worst)) => (first, if worse(v, worst) { v } else { worst }),
        });
    }

    fn report(
        self,
        found: &mut Vec<Violation>,
        kind: ViolationKind,
        point: Option<&str>,
        limit: f64,
    ) {
        if let Some((first_time, worst_value)) = self.0 {
            found.push(Violation {
                kind,
                point: point.map(str::to_string),
                first_time,
                worst_value,
                limit,
            });
        }
    }
}

/// What the monitor knows of one head.
#[derive(Debug, Clone)]
struct HeadWatch {
    name: String,
    /// Columns of its air gap, lateral offset and voltage.
    gap: usize,
    offset: Option<usize>,
    voltage: Option<usize>,
    /// Per levitation window: the first row near the set point (the head levitates from then
    /// to the window's end) and the rows from one lift-off time after the window opened.
    arrived: Vec<Option<f64>>,
    late: Vec<Hit>,
    lower_stop: Hit,
    upper_stop: Hit,
    lateral: Hit,
    /// The stretch of rows at the amplifier's limit: since when, the longest, and the first
    /// row beyond the allowed time.
    limited_since: Option<f64>,
    longest_limited: f64,
    amplifier_first: Option<f64>,
}

/// Watches a run's rows for the physical limits of [`ViolationKind`] (all but
/// [`ViolationKind::Diverged`], which the simulation checks itself): fed every row in time
/// order ([`ViolationMonitor::observe`]), it keeps a few numbers per head and levitation
/// window, never the rows; [`ViolationMonitor::finish`] lists what was broken, head by head in
/// head order (lift-off that never happens, per levitation window; stop contact with the lower
/// stop, then the upper; lateral offset; amplifier limit), then the vehicle's (before the
/// guideway's start, past its end).
#[derive(Debug, Clone)]
pub struct ViolationMonitor {
    windows: Vec<(f64, f64)>,
    /// `(time, set point)` of the timeline's `set_point` events \[s, m\].
    set_points: Vec<(f64, f64)>,
    initial_set_point: f64,
    lower_gap: f64,
    upper_gap: f64,
    voltage_limit: f64,
    amplifier_limit_time: f64,
    pole_width: f64,
    guideway_length: f64,
    time: Option<usize>,
    track: Option<usize>,
    heads: Vec<HeadWatch>,
    before_start: Hit,
    past_end: Hit,
    /// Time of the last row seen \[s\].
    end: Option<f64>,
}

impl ViolationMonitor {
    /// A monitor for the rows of `scenario` with these columns (of these points): `heads` are
    /// the support magnets' names, `pole_width` the magnets' guidance range \[m\] and
    /// `guideway_length` the centre line's length \[m\]. A head without an air-gap column is
    /// not watched; without a `time` column nothing is.
    pub fn new(
        scenario: &Scenario,
        columns: &[Column],
        points: &[RecordedPoint],
        heads: &[String],
        pole_width: f64,
        guideway_length: f64,
    ) -> ViolationMonitor {
        let vehicle = |quantity: Quantity| {
            columns.iter().position(|c| matches!(c, Column::Vehicle(q) if *q == quantity))
        };
        let of = |quantity: Quantity, head: &str| {
            columns.iter().position(|c| match c {
                Column::Point { quantity: q, point } => {
                    *q == quantity && points[*point].name == head
                }
                _ => false,
            })
        };
        let windows = levitation_windows(scenario);
        let heads = heads
            .iter()
            .filter_map(|name| {
                Some(HeadWatch {
                    name: name.clone(),
                    gap: of(Quantity::AirGap, name)?,
                    offset: of(Quantity::LateralOffset, name),
                    voltage: of(Quantity::Voltage, name),
                    arrived: vec![None; windows.len()],
                    late: vec![Hit::default(); windows.len()],
                    lower_stop: Hit::default(),
                    upper_stop: Hit::default(),
                    lateral: Hit::default(),
                    limited_since: None,
                    longest_limited: 0.0,
                    amplifier_first: None,
                })
            })
            .collect();
        let set_points = scenario
            .timeline
            .iter()
            .filter_map(|e| match e.kind {
                EventKind::SetPoint(gap) => Some((e.time, gap)),
                _ => None,
            })
            .collect();
        ViolationMonitor {
            windows,
            set_points,
            initial_set_point: scenario.controller.set_point,
            lower_gap: scenario.stops.lower_gap,
            upper_gap: scenario.stops.upper_gap,
            voltage_limit: scenario.controller.voltage_limit,
            amplifier_limit_time: scenario.amplifier_limit_time,
            pole_width,
            guideway_length,
            time: vehicle(Quantity::Time),
            track: vehicle(Quantity::TrackPosition),
            heads,
            before_start: Hit::default(),
            past_end: Hit::default(),
            end: None,
        }
    }

    /// The set point in force at `t` \[m\].
    fn set_point_at(&self, t: f64) -> f64 {
        let mut set_point = self.initial_set_point;
        for &(time, gap) in &self.set_points {
            if time <= t {
                set_point = gap;
            }
        }
        set_point
    }

    /// Takes the next row (one value per column of [`ViolationMonitor::new`], rows in time
    /// order).
    pub fn observe(&mut self, row: &[f64]) {
        let Some(time) = self.time else { return };
        let t = row[time];
        self.end = Some(t);
        let set_point = self.set_point_at(t);
        let in_windows = self.windows.iter().any(|&(a, b)| t >= a && t <= b);
        let limited_voltage = self.voltage_limit * (1.0 - 1e-12);
        for h in &mut self.heads {
            let g = row[h.gap];
            for (w, &(from, to)) in self.windows.iter().enumerate() {
                if t >= from && t <= to {
                    if h.arrived[w].is_none() && (g - set_point).abs() <= LEVITATION_BAND {
                        h.arrived[w] = Some(t);
                    }
                    if t >= from + LIFT_OFF_TIME {
                        h.late[w].update(t, g, |v, worst| v > worst);
                    }
                }
            }
            // Levitating: from the head's first arrival near its set point in a window to the
            // window's end.
            let held = self
                .windows
                .iter()
                .zip(&h.arrived)
                .any(|(&(_, to), arrived)| arrived.is_some_and(|a| t >= a && t <= to));
            if held {
                if g >= self.lower_gap {
                    h.lower_stop.update(t, g, |v, worst| v > worst);
                }
                if g <= self.upper_gap {
                    h.upper_stop.update(t, g, |v, worst| v < worst);
                }
            }
            if let Some(j) = h.offset {
                let e = row[j].abs();
                if e > self.pole_width {
                    h.lateral.update(t, e, |v, worst| v > worst);
                }
            }
            if let Some(j) = h.voltage {
                // The longest stretch of rows at the limit while levitation is on.
                if row[j].abs() >= limited_voltage && in_windows {
                    let from = *h.limited_since.get_or_insert(t);
                    h.longest_limited = h.longest_limited.max(t - from);
                    if t - from > self.amplifier_limit_time && h.amplifier_first.is_none() {
                        h.amplifier_first = Some(t);
                    }
                } else {
                    h.limited_since = None;
                }
            }
        }
        if let Some(j) = self.track {
            let s = row[j];
            if s < 0.0 {
                self.before_start.update(t, s, |v, worst| v < worst);
            }
            if s > self.guideway_length {
                self.past_end.update(t, s, |v, worst| v > worst);
            }
        }
    }

    /// The limits broken by the rows seen (see [`ViolationMonitor`] for the order). A
    /// levitation window still open at the end closes at the last row.
    pub fn finish(self) -> Vec<Violation> {
        let end = self.end.unwrap_or(0.0);
        let windows: Vec<(f64, f64)> = self
            .windows
            .iter()
            .map(|&(from, to)| (from, if to.is_finite() { to } else { end }))
            .collect();
        let mut found = Vec::new();
        for h in &self.heads {
            let head = Some(h.name.as_str());
            for (w, &(from, to)) in windows.iter().enumerate() {
                if h.arrived[w].is_none() && to - from >= LIFT_OFF_TIME {
                    let limit = self.set_point_at(from + LIFT_OFF_TIME) + LEVITATION_BAND;
                    h.late[w].report(&mut found, ViolationKind::NoLiftOff, head, limit);
                }
            }
            h.lower_stop.report(&mut found, ViolationKind::StopContact, head, self.lower_gap);
            h.upper_stop.report(&mut found, ViolationKind::StopContact, head, self.upper_gap);
            h.lateral.report(&mut found, ViolationKind::LateralOffset, head, self.pole_width);
            if let Some(first_time) = h.amplifier_first {
                found.push(Violation {
                    kind: ViolationKind::AmplifierLimit,
                    point: Some(h.name.clone()),
                    first_time,
                    worst_value: h.longest_limited,
                    limit: self.amplifier_limit_time,
                });
            }
        }
        self.before_start.report(&mut found, ViolationKind::OffGuideway, None, 0.0);
        self.past_end.report(&mut found, ViolationKind::OffGuideway, None, self.guideway_length);
        found
    }
}

#[cfg(test)]
mod tests {
    //! The monitor against the scan of the recorded rows it replaced (kept here as the
    //! reference): the same violations, in the same order, with the same numbers.

    use super::*;
    use crate::timeseries::TimeSeries;
    use maglev_geometry::Document;

    fn offline_windows(scenario: &Scenario, end: f64) -> Vec<(f64, f64)> {
        levitation_windows(scenario)
            .into_iter()
            .map(|(a, b)| (a, if b.is_finite() { b } else { end }))
            .collect()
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

    fn scan(
        found: &mut Vec<Violation>,
        kind: ViolationKind,
        point: Option<&str>,
        limit: f64,
        rows: impl Iterator<Item = (f64, f64)>,
        broken: impl Fn(f64) -> bool,
        worse: impl Fn(f64, f64) -> bool,
    ) {
        let mut hit = Hit::default();
        for (t, v) in rows.filter(|&(_, v)| broken(v)) {
            hit.update(t, v, &worse);
        }
        hit.report(found, kind, point, limit);
    }

    /// The violations found by scanning a finished run's rows (the implementation before the
    /// monitor).
    fn find_violations(
        scenario: &Scenario,
        record: &TimeSeries,
        heads: &[String],
        pole_width: f64,
        guideway_length: f64,
    ) -> Vec<Violation> {
        let Some(time) = record.series(Quantity::Time, None) else { return Vec::new() };
        let end = time.last().copied().unwrap_or(0.0);
        let windows = offline_windows(scenario, end);
        let stops = &scenario.stops;
        let in_windows = |t: f64| windows.iter().any(|&(a, b)| t >= a && t <= b);
        let mut found = Vec::new();
        for head in heads {
            let Some(gap) = record.series(Quantity::AirGap, Some(head)) else { continue };
            let rows = || time.iter().copied().zip(gap.iter().copied());
            let mut levitating: Vec<(f64, f64)> = Vec::new();
            for &(from, to) in &windows {
                let near = |(t, g): &(f64, f64)| {
                    *t >= from
                        && *t <= to
                        && (g - set_point_at(scenario, *t)).abs() <= LEVITATION_BAND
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
            let length = guideway_length;
            scan(
                &mut found,
                ViolationKind::OffGuideway,
                None,
                0.0,
                rows(),
                |s| s < 0.0,
                |v, w| v < w,
            );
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

    /// The straight ride with `edit` applied to its JSON.
    fn straight_ride_with(edit: impl FnOnce(&mut serde_json::Value)) -> Scenario {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios/straight-ride.json");
        let mut json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        edit(&mut json);
        let doc = Document::parse(&path, &json.to_string()).unwrap();
        Scenario::from_document(&doc).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Runs `scenario` and checks that the monitor's violations are the reference's for the
    /// recorded rows; returns them.
    fn same_as_the_scan_of_the_rows(scenario: &Scenario) -> Vec<Violation> {
        let out = crate::run(scenario).unwrap();
        let reference = find_violations(
            scenario,
            &out.record,
            &out.output.heads,
            scenario.magnet.pole_width(),
            scenario.guideway.centre_line().length(),
        );
        assert_eq!(out.output.violations, reference);
        out.output.violations
    }

    #[test]
    fn the_monitor_finds_what_the_scan_of_the_rows_found() {
        use serde_json::json;
        let kinds = |found: &[Violation]| found.iter().map(|v| v.kind).collect::<Vec<_>>();
        // The paper's ride: nothing.
        assert!(same_as_the_scan_of_the_rows(&straight_ride_with(|_| {})).is_empty());
        // A load it cannot lift: no lift-off and the amplifier at its limit, every head.
        let heavy = same_as_the_scan_of_the_rows(&straight_ride_with(|s| {
            s["start"]["load"] = json!({ "mass": 400.0, "position": [0.0, 0.0, 0.25] });
            s["timeline"] = json!([{ "time": 1.0, "event": "levitation_on" }]);
            s["duration"] = json!(2.5);
        }));
        assert!(kinds(&heavy).contains(&ViolationKind::NoLiftOff), "{heavy:?}");
        assert!(kinds(&heavy).contains(&ViolationKind::AmplifierLimit), "{heavy:?}");
        // Poles too fast for the sampled controller: stop contact.
        let fast = same_as_the_scan_of_the_rows(&straight_ride_with(|s| {
            s["controller"]["poles"] = json!([-600, -1200, -1500, -2500]);
            s["timeline"] = json!([{ "time": 1.0, "event": "levitation_on" }]);
            s["duration"] = json!(2.0);
        }));
        assert!(kinds(&fast).contains(&ViolationKind::StopContact), "{fast:?}");
        // Past the end of a short guideway: off the guideway, lateral offset.
        let off = same_as_the_scan_of_the_rows(&straight_ride_with(|s| {
            s["guideway"] = json!({ "entry_length": 3.0, "exit_length": 1.0 });
            s["start"] = json!({ "position": [-2.5, 2.5], "levitating": true });
            s["timeline"] = json!([
                { "time": 0.1, "event": "accelerate", "acceleration": 1.0, "until_speed": 2.0 }
            ]);
            s["duration"] = json!(6.0);
        }));
        assert!(kinds(&off).contains(&ViolationKind::OffGuideway), "{off:?}");
        assert!(kinds(&off).contains(&ViolationKind::LateralOffset), "{off:?}");
        // Levitation switched off and on again, a set point moved, a window too short to
        // lift off in and one still open at the end: several windows per head.
        let windows = same_as_the_scan_of_the_rows(&straight_ride_with(|s| {
            s["start"]["load"] = json!({ "mass": 400.0, "position": [0.0, 0.0, 0.25] });
            s["timeline"] = json!([
                { "time": 0.2, "event": "levitation_on" },
                { "time": 0.7, "event": "levitation_off" },
                { "time": 0.8, "event": "set_point", "air_gap": 0.003 },
                { "time": 0.9, "event": "levitation_on" },
                { "time": 2.0, "event": "levitation_off" },
                { "time": 2.1, "event": "load_off" },
                { "time": 2.2, "event": "levitation_on" }
            ]);
            s["duration"] = json!(3.0);
        }));
        assert!(kinds(&windows).contains(&ViolationKind::NoLiftOff), "{windows:?}");
    }

    #[test]
    fn rows_without_a_time_column_break_nothing() {
        let scenario = straight_ride_with(|_| {});
        let columns = [Column::Point { quantity: Quantity::AirGap, point: 0 }];
        let points = [RecordedPoint { name: "magnet_front_left".into(), body_position: [0.0; 3] }];
        let mut monitor = ViolationMonitor::new(
            &scenario,
            &columns,
            &points,
            &["magnet_front_left".to_string()],
            0.02,
            10.0,
        );
        monitor.observe(&[1.0]);
        assert!(monitor.finish().is_empty());
    }
}
