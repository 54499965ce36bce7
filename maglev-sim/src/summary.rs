//! One observer of a run's rows: the violation monitor, the study metrics and the air-gap
//! summary of `summary.json`, fed together by the run door as each row is recorded, so that a
//! run's statistics are gathered once whatever its rows go to. [`RunOutput`] carries what they
//! found.

use crate::columns::{Column, Quantity, RecordedPoint};
use crate::metrics::{Metrics, RunMetrics};
use crate::scenario::{EventKind, Scenario};
use crate::simulation::RunOutput;
use crate::violations::{Violation, ViolationMonitor};

/// Half-width of the band around the set point in which `summary.json`'s settling times count a
/// head as settled \[m\]. (The metrics of a study count settling in the wider
/// [`LEVITATION_BAND`](crate::LEVITATION_BAND), as the violations do: two definitions that
/// give different numbers, kept as they were.)
pub const SETTLING_BAND: f64 = 10e-6;

/// One head's air gap over a run, as `summary.json` reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadSummary {
    /// The support magnet's name.
    pub name: String,
    /// The smallest and largest air gap of every row \[m\] (`None` without rows).
    pub air_gap: Option<(f64, f64)>,
    /// The smallest and largest air gap while the head levitates \[m\]: from its first row
    /// within [`LEVITATION_BAND`](crate::LEVITATION_BAND) of the set point after levitation is
    /// switched on until it is switched off, the definition of the study metrics and the
    /// violations (`None` if it never levitated).
    pub levitating_air_gap: Option<(f64, f64)>,
    /// The smallest air gap from lift-off to the next event \[m\] (`None` without rows then).
    pub lift_off_min_air_gap: Option<f64>,
    /// The settling time after each event from lift-off on (per [`AirGapSummary::events`]):
    /// the time from the event to the last row outside the band of [`SETTLING_BAND`] about
    /// the set point, if a row inside the band
    /// came after it before the next event \[s\]; 0 if no row left the band; `None` if the gap
    /// did not settle or no row fell in the event's stretch.
    pub settling_times: Vec<Option<f64>>,
}

/// The air gaps of a run summarised for `summary.json`: per head the extremes over the run,
/// from lift-off on and from lift-off to the next event, and the settling time after each
/// event from lift-off on.
#[derive(Debug, Clone, PartialEq)]
pub struct AirGapSummary {
    /// The time levitation is first switched on \[s\], if ever (0 for a start levitating).
    pub lift_off: Option<f64>,
    /// The timeline events that get a settling time, by index in the timeline: those from
    /// lift-off on.
    pub events: Vec<usize>,
    /// Per support magnet, in column order.
    pub heads: Vec<HeadSummary>,
    /// The time of the last row \[s\].
    pub end_time: Option<f64>,
}

/// The smallest and largest of some values, if any.
#[derive(Debug, Clone, Copy)]
struct Extremes {
    min: f64,
    max: f64,
    any: bool,
}

impl Default for Extremes {
    fn default() -> Extremes {
        Extremes { min: f64::INFINITY, max: f64::NEG_INFINITY, any: false }
    }
}

impl Extremes {
    fn add(&mut self, v: f64) {
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        self.any = true;
    }

    fn get(&self) -> Option<(f64, f64)> {
        self.any.then_some((self.min, self.max))
    }
}

/// What the air-gap summary keeps of one head while the rows come.
#[derive(Debug, Clone)]
struct HeadGaps {
    name: String,
    column: usize,
    all: Extremes,
    lift_off: Extremes,
    /// Per settling window: the last row out of the settling band and the last row in it.
    settling: Vec<(Option<f64>, Option<f64>)>,
}

/// The air-gap statistics, gathered row by row.
#[derive(Debug, Clone)]
struct GapStatistics {
    time: Option<usize>,
    set_point: f64,
    lift_off: Option<f64>,
    /// The first event after lift-off \[s\] (infinity if none).
    after_lift_off: f64,
    /// The events that get a settling time: their index in the timeline, the window from
    /// them to the next event \[s\].
    windows: Vec<(usize, f64, f64)>,
    heads: Vec<HeadGaps>,
    end_time: Option<f64>,
}

impl GapStatistics {
    fn new(scenario: &Scenario, columns: &[Column], points: &[RecordedPoint]) -> GapStatistics {
        let timeline = scenario.timeline();
        let lift_off = timeline
            .iter()
            .find(|e| e.kind == EventKind::LevitationOn)
            .map(|e| e.time)
            .or(if scenario.start().levitating { Some(0.0) } else { None });
        let after_lift_off = lift_off
            .and_then(|t_on| timeline.iter().map(|e| e.time).find(|&t| t > t_on))
            .unwrap_or(f64::INFINITY);
        let mut windows = Vec::new();
        for (k, e) in timeline.iter().enumerate() {
            if lift_off.is_none_or(|t_on| e.time < t_on) {
                continue;
            }
            let end = timeline.get(k + 1).map_or(f64::INFINITY, |n| n.time);
            windows.push((k, e.time, end));
        }
        let mut heads: Vec<HeadGaps> = Vec::new();
        for (column, c) in columns.iter().enumerate() {
            if let Column::Point { quantity: Quantity::AirGap, point } = c {
                let name = &points[*point].name;
                if !heads.iter().any(|h| &h.name == name) {
                    heads.push(HeadGaps {
                        name: name.clone(),
                        column,
                        all: Extremes::default(),
                        lift_off: Extremes::default(),
                        settling: vec![(None, None); windows.len()],
                    });
                }
            }
        }
        GapStatistics {
            time: columns.iter().position(|c| *c == Column::Vehicle(Quantity::Time)),
            set_point: scenario.controller().set_point,
            lift_off,
            after_lift_off,
            windows,
            heads,
            end_time: None,
        }
    }

    fn observe(&mut self, row: &[f64]) {
        let Some(time) = self.time else { return };
        let t = row[time];
        self.end_time = Some(t);
        for h in &mut self.heads {
            let g = row[h.column];
            h.all.add(g);
            if let Some(t_on) = self.lift_off {
                if t >= t_on && t < self.after_lift_off {
                    h.lift_off.add(g);
                }
            }
            for (w, &(_, from, to)) in self.windows.iter().enumerate() {
                if t >= from && t < to {
                    let (last_out, last) = &mut h.settling[w];
                    *last = Some(t);
                    if (g - self.set_point).abs() > SETTLING_BAND {
                        *last_out = Some(t);
                    }
                }
            }
        }
    }

    fn summary(&self) -> AirGapSummary {
        let heads = self
            .heads
            .iter()
            .map(|h| HeadSummary {
                name: h.name.clone(),
                air_gap: h.all.get(),
                // The run observer puts in the metrics' (one definition of levitating).
                levitating_air_gap: None,
                lift_off_min_air_gap: h.lift_off.get().map(|(min, _)| min),
                settling_times: self
                    .windows
                    .iter()
                    .zip(&h.settling)
                    .map(|(&(_, from, _), &settling)| match settling {
                        (None, Some(_)) => Some(0.0),
                        (Some(t), Some(t_end)) if t < t_end => Some(t - from),
                        _ => None,
                    })
                    .collect(),
            })
            .collect();
        AirGapSummary {
            lift_off: self.lift_off,
            events: self.windows.iter().map(|w| w.0).collect(),
            heads,
            end_time: self.end_time,
        }
    }
}

/// Everything a run measures of its rows: the physical limits broken ([`ViolationMonitor`]),
/// the metrics of a design study ([`RunMetrics`]) and the air-gap summary
/// ([`AirGapSummary`]). The run door feeds it every recorded row.
#[derive(Debug, Clone)]
pub(crate) struct RunObserver {
    monitor: ViolationMonitor,
    metrics: Metrics,
    gaps: GapStatistics,
    sample_frequency: f64,
}

impl RunObserver {
    /// An observer of the rows of `scenario` with these columns (of these points).
    pub(crate) fn new(
        scenario: &Scenario,
        columns: &[Column],
        points: &[RecordedPoint],
        heads: &[String],
    ) -> RunObserver {
        let monitor = ViolationMonitor::new(
            scenario,
            columns,
            points,
            heads,
            scenario.magnet().pole_width(),
            scenario.guideway().centre_line().length(),
        );
        let mut metrics = Metrics::new(scenario);
        metrics.start(columns, points);
        RunObserver {
            monitor,
            metrics,
            gaps: GapStatistics::new(scenario, columns, points),
            sample_frequency: scenario.controller().sample_frequency,
        }
    }

    /// The next row, in time order.
    pub(crate) fn observe(&mut self, row: &[f64]) {
        self.monitor.observe(row);
        self.metrics.observe(row);
        self.gaps.observe(row);
    }

    /// The violations found so far, in the monitor's order.
    pub(crate) fn violations(&self) -> Vec<Violation> {
        self.monitor.clone().finish()
    }

    /// The air-gap summary so far.
    pub(crate) fn air_gaps(&self) -> AirGapSummary {
        let mut summary = self.gaps.summary();
        for (head, levitating) in summary.heads.iter_mut().zip(self.metrics.levitating_air_gaps()) {
            head.levitating_air_gap = levitating;
        }
        summary
    }

    /// The metrics of a run that said `output` (its peaks and violations).
    pub(crate) fn metrics(&self, output: &RunOutput) -> RunMetrics {
        self.metrics.finish(output, self.sample_frequency)
    }
}
