//! The metrics of one run (the columns of a design study's results, and `metrics` of
//! `summary.json`), gathered row by row: a run's time series need not be kept.

use crate::columns::{Column, Quantity, RecordedPoint};
use crate::scenario::{EventKind, Scenario};
use crate::simulation::{RideComfort, RunOutput, SpanPeaks};
use crate::violations::{levitation_windows, LEVITATION_BAND};

/// Per head, what is watched while it levitates.
#[derive(Debug, Clone)]
struct HeadWatch {
    name: String,
    air_gap: usize,
    current_linkage: Option<usize>,
    lateral_offset: Option<usize>,
    /// Since when the head is levitating (first within the band of its set point), in the
    /// current levitation window.
    levitating: bool,
    min_air_gap: f64,
    max_air_gap: f64,
    max_current_linkage: f64,
    max_lateral_offset: f64,
}

/// Per timeline event, the response until the next event.
#[derive(Debug, Clone, Copy)]
struct EventWatch {
    time: f64,
    end: f64,
    peak_deviation: f64,
    /// The last row time at which some levitating head was outside the band.
    last_outside: Option<f64>,
    /// The last row time in the event's stretch.
    last_row: f64,
    /// Whether any head levitated during the event's stretch.
    observed: bool,
}

/// Gathers a run's metrics from its rows (the run's observer feeds it), then
/// [`Metrics::finish`] with the run's output adds the peaks and violations. A head levitates from the moment it first comes
/// within [`LEVITATION_BAND`](crate::LEVITATION_BAND) of its set point after levitation is
/// switched on, until it is switched off.
#[derive(Debug, Clone)]
pub(crate) struct Metrics {
    upper_gap: f64,
    lower_gap: f64,
    /// (time, set point) from the start and every `set_point` event.
    set_points: Vec<(f64, f64)>,
    /// Levitation switched on in `[from, to)`.
    windows: Vec<(f64, f64)>,
    events: Vec<EventWatch>,
    /// The timeline's events' names, in order (the metrics' columns per event).
    event_names: Vec<&'static str>,
    time: usize,
    heads: Vec<HeadWatch>,
}

/// One run's metrics, in the order of [`RunMetrics::names`], as `RunOutput::metrics` carries them
/// (a line's, joined by [`RunMetrics::of_line`], in the order of [`RunMetrics::line_names`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunMetrics {
    /// The metrics' names.
    pub names: Vec<String>,
    /// The values; NaN where a metric does not apply (a head that never levitated, an event
    /// that did not settle).
    pub values: Vec<f64>,
    /// Number of violations the run reported.
    pub violations: usize,
    /// How the run ended (as `summary.json` says it).
    pub status: crate::RunStatus,
}

impl Metrics {
    /// Metrics of a run of `scenario`.
    pub(crate) fn new(scenario: &Scenario) -> Metrics {
        let mut set_points = vec![(0.0, scenario.controller.set_point)];
        for event in &scenario.timeline {
            if let EventKind::SetPoint(gap) = event.kind {
                set_points.push((event.time, gap));
            }
        }
        let windows = levitation_windows(scenario);
        let times: Vec<f64> = scenario.timeline.iter().map(|e| e.time).collect();
        let events = times
            .iter()
            .enumerate()
            .map(|(i, &time)| EventWatch {
                time,
                end: times.get(i + 1).copied().unwrap_or(f64::INFINITY),
                peak_deviation: f64::NAN,
                last_outside: None,
                last_row: f64::NAN,
                observed: false,
            })
            .collect();
        Metrics {
            upper_gap: scenario.stops.upper_gap,
            lower_gap: scenario.stops.lower_gap,
            set_points,
            windows,
            events,
            event_names: scenario.timeline.iter().map(|e| e.kind.name()).collect(),
            time: 0,
            heads: Vec::new(),
        }
    }

    /// The columns of the rows to come.
    pub(crate) fn start(&mut self, columns: &[Column], points: &[RecordedPoint]) {
        let find = |quantity: Quantity, point: usize| {
            columns.iter().position(|c| *c == Column::Point { quantity, point })
        };
        self.time = columns.iter().position(|c| *c == Column::Vehicle(Quantity::Time)).unwrap_or(0);
        self.heads = columns
            .iter()
            .filter_map(|c| match c {
                Column::Point { quantity: Quantity::AirGap, point } => Some(*point),
                _ => None,
            })
            .map(|point| HeadWatch {
                name: points[point].name.clone(),
                air_gap: find(Quantity::AirGap, point).expect("found above"),
                current_linkage: find(Quantity::CurrentLinkage, point),
                lateral_offset: find(Quantity::LateralOffset, point),
                levitating: false,
                min_air_gap: f64::INFINITY,
                max_air_gap: f64::NEG_INFINITY,
                max_current_linkage: 0.0,
                max_lateral_offset: 0.0,
            })
            .collect();
    }

    fn set_point(&self, t: f64) -> f64 {
        self.set_points.iter().rev().find(|(from, _)| *from <= t).map_or(f64::NAN, |p| p.1)
    }

    /// The next row, in time order.
    pub(crate) fn observe(&mut self, row: &[f64]) {
        let t = row[self.time];
        let switched_on = self.windows.iter().any(|&(from, to)| from <= t && t < to);
        let set_point = self.set_point(t);
        let event = self.events.iter().rposition(|e| e.time <= t && t < e.end);
        let mut any_outside = false;
        let mut worst = 0.0f64;
        let mut any_levitating = false;
        for head in &mut self.heads {
            let gap = row[head.air_gap];
            if let Some(c) = head.current_linkage {
                head.max_current_linkage = head.max_current_linkage.max(row[c].abs());
            }
            if let Some(c) = head.lateral_offset {
                head.max_lateral_offset = head.max_lateral_offset.max(row[c].abs());
            }
            if !switched_on {
                head.levitating = false;
                continue;
            }
            let deviation = (gap - set_point).abs();
            head.levitating |= deviation <= LEVITATION_BAND;
            if !head.levitating {
                continue;
            }
            any_levitating = true;
            head.min_air_gap = head.min_air_gap.min(gap);
            head.max_air_gap = head.max_air_gap.max(gap);
            worst = worst.max(deviation);
            any_outside |= deviation > LEVITATION_BAND;
        }
        if let Some(e) = event.map(|i| &mut self.events[i]) {
            e.last_row = t;
            if any_levitating {
                e.observed = true;
                e.peak_deviation =
                    if e.peak_deviation.is_nan() { worst } else { e.peak_deviation.max(worst) };
                if any_outside {
                    e.last_outside = Some(t);
                }
            }
        }
    }

    /// Per head in column order, its smallest and largest air gap while levitating \[m\]
    /// (`None` for a head that did not levitate): the one definition of levitating, which
    /// the metrics, the violations and `summary.json` share.
    pub(crate) fn levitating_air_gaps(&self) -> Vec<Option<(f64, f64)>> {
        self.heads
            .iter()
            .map(|h| h.min_air_gap.is_finite().then_some((h.min_air_gap, h.max_air_gap)))
            .collect()
    }

    pub(crate) fn heads(&self) -> Vec<String> {
        self.heads.iter().map(|h| h.name.clone()).collect()
    }

    /// The metrics, with the peaks and violations of the run's `output`; `sample_frequency`
    /// \[Hz\] turns the samples at the amplifier's limit into time.
    pub(crate) fn finish(&self, output: &RunOutput, sample_frequency: f64) -> RunMetrics {
        let nan_unless = |ok: bool, x: f64| if ok { x } else { f64::NAN };
        let levitated: Vec<bool> = self.heads.iter().map(|h| h.min_air_gap.is_finite()).collect();
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); HEAD_METRICS.len()];
        for (i, (head, &ok)) in self.heads.iter().zip(&levitated).enumerate() {
            let peaks = output.heads.iter().position(|h| *h == head.name).map(|k| output.peaks[k]);
            columns[0].push(nan_unless(ok, head.min_air_gap));
            columns[1].push(nan_unless(ok, head.max_air_gap));
            columns[2].push(nan_unless(ok, head.min_air_gap - self.upper_gap));
            columns[3].push(nan_unless(ok, self.lower_gap - head.max_air_gap));
            columns[4].push(head.max_current_linkage);
            columns[5].push(peaks.map_or(f64::NAN, |p| p.peak_voltage));
            columns[6]
                .push(peaks.map_or(f64::NAN, |p| p.limited_samples as f64 / sample_frequency));
            columns[7].push(head.max_lateral_offset);
            debug_assert_eq!(columns[0].len(), i + 1);
        }
        let mut values: Vec<f64> = columns.into_iter().flatten().collect();
        values.extend(self.events.iter().map(|e| e.peak_deviation));
        values.extend(self.events.iter().map(|e| {
            // Settled: back inside the band before the next event (or the end of the run);
            // the time is that of the last row outside it.
            match (e.observed, e.last_outside) {
                (false, _) => f64::NAN,
                (true, None) => 0.0,
                (true, Some(t)) if t < e.last_row => t - e.time,
                (true, Some(_)) => f64::NAN,
            }
        }));
        let min_margin = values[2 * self.heads.len()..4 * self.heads.len()]
            .iter()
            .copied()
            .filter(|m| !m.is_nan())
            .fold(f64::NAN, f64::min);
        let c = &output.comfort;
        values.extend(COMFORT_METRICS.map(|(_, of)| of(c)));
        values.extend(span_metrics(&output.spans));
        values.push(min_margin);
        RunMetrics {
            names: RunMetrics::names(&self.heads(), &self.event_names),
            values,
            violations: output.violations.len(),
            status: output.status(),
        }
    }
}

impl RunMetrics {
    /// The metric columns of a run of `scenario` with these heads, in order: per head
    /// `min_air_gap`, `max_air_gap`, `upper_stop_margin`, `lower_stop_margin`,
    /// `max_current_linkage`, `max_voltage`, `amplifier_limit_time`, `max_lateral_offset`
    /// (each `.NAME`), per timeline event `peak_deviation.EVENT` and `settling_time.EVENT`
    /// named by the event (`settling_time.load_on`; the same event again `load_on_2`,
    /// `load_on_3`), the carriage's ride comfort (`weighted_rms_vertical`,
    /// `weighted_rms_lateral`, `sperling_vertical`, `sperling_lateral`: [`RideComfort`]), the
    /// spans' peaks (`max_span_deflection`, `span_amplification`, `max_span_acceleration`,
    /// `span_critical_speed`, NaN on rigid rails: see [`SpanPeaks`]), then `min_margin`. `events` are the timeline's events' names, in order.
    pub fn names(heads: &[String], events: &[&str]) -> Vec<String> {
        let mut names = Vec::new();
        for metric in HEAD_METRICS {
            names.extend(heads.iter().map(|h| format!("{metric}.{h}")));
        }
        // How often each event has come so far: counted, not searched for (a timeline of 1e5
        // alike events took 25 s to name by searching).
        let mut seen: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
        let columns: Vec<String> = events
            .iter()
            .map(|&event| {
                let n = seen.entry(event).or_insert(0);
                *n += 1;
                match *n {
                    1 => event.to_string(),
                    n => format!("{event}_{n}"),
                }
            })
            .collect();
        for metric in ["peak_deviation", "settling_time"] {
            names.extend(columns.iter().map(|event| format!("{metric}.{event}")));
        }
        names.extend(COMFORT_METRICS.map(|(name, _)| name.to_string()));
        names.extend(SPAN_METRICS.map(str::to_string));
        names.push("min_margin".to_string());
        names
    }

    /// The metric columns of a line of vehicles, from each vehicle's name and the columns of
    /// its run alone ([`RunMetrics::names`]): every vehicle's own columns with `.VEHICLE`
    /// after them (`min_air_gap.front_left.lead`, `sperling_vertical.lead`,
    /// `min_margin.lead`), vehicle by vehicle in the line's order; then the spans' peaks once
    /// (the line's spans, under every vehicle); then `min_margin`, the smallest of the
    /// vehicles'.
    pub fn line_names(vehicles: &[(String, Vec<String>)]) -> Vec<String> {
        let mut names: Vec<String> = vehicles
            .iter()
            .flat_map(|(vehicle, own)| {
                own.iter()
                    .filter(|name| !SPAN_METRICS.contains(&name.as_str()))
                    .map(move |name| format!("{name}.{vehicle}"))
            })
            .collect();
        names.extend(SPAN_METRICS.map(str::to_string));
        names.push("min_margin".to_string());
        names
    }

    /// The metrics of a line's run from its vehicles' (each vehicle's name and its
    /// `RunOutput::metrics`), in the order of [`RunMetrics::line_names`]: the violations of
    /// all (a divergence of the spans, which is every vehicle's, counts once per vehicle), and
    /// the status of the vehicle that fared worst ([`RunStatus::severity`](crate::RunStatus::severity)).
    pub fn of_line(vehicles: &[(String, RunMetrics)]) -> RunMetrics {
        let own: Vec<(String, Vec<String>)> =
            vehicles.iter().map(|(name, m)| (name.clone(), m.names.clone())).collect();
        let mut values: Vec<f64> = vehicles
            .iter()
            .flat_map(|(_, m)| {
                m.names
                    .iter()
                    .zip(&m.values)
                    .filter(|(name, _)| !SPAN_METRICS.contains(&name.as_str()))
                    .map(|(_, &value)| value)
            })
            .collect();
        // The spans' peaks are the line's, the same in every vehicle's metrics.
        let first = &vehicles.first().expect("a line has a vehicle").1;
        values.extend(SPAN_METRICS.map(|span| {
            first
                .names
                .iter()
                .zip(&first.values)
                .find(|(n, _)| *n == span)
                .map_or(f64::NAN, |v| *v.1)
        }));
        let margin = |m: &RunMetrics| m.values.last().copied().unwrap_or(f64::NAN);
        values.push(vehicles.iter().map(|(_, m)| margin(m)).fold(f64::NAN, f64::min));
        RunMetrics {
            names: RunMetrics::line_names(&own),
            values,
            violations: vehicles.iter().map(|(_, m)| m.violations).sum(),
            status: vehicles
                .iter()
                .map(|(_, m)| m.status)
                .max_by_key(|s| s.severity())
                .unwrap_or_default(),
        }
    }

    /// The SI unit of the metric column `name` (`m`, `A`, `V`, `s`, `m/s`, `m/s^2`; `-` for a
    /// ratio or an index), or `None` for a name that is not a metric's.
    pub fn unit(name: &str) -> Option<&'static str> {
        let stem = name.split('.').next().unwrap_or_default();
        Some(match stem {
            "min_air_gap"
            | "max_air_gap"
            | "upper_stop_margin"
            | "lower_stop_margin"
            | "max_lateral_offset"
            | "peak_deviation"
            | "max_span_deflection"
            | "min_margin" => "m",
            "max_current_linkage" => "A",
            "max_voltage" => "V",
            "amplifier_limit_time" | "settling_time" => "s",
            "weighted_rms_vertical" | "weighted_rms_lateral" | "max_span_acceleration" => "m/s^2",
            "span_critical_speed" => "m/s",
            "sperling_vertical" | "sperling_lateral" | "span_amplification" => "-",
            _ => return None,
        })
    }

    /// The metrics as a JSON object, name to value (`null` where a metric does not apply).
    pub fn to_json(&self) -> serde_json::Value {
        let map = self
            .names
            .iter()
            .zip(&self.values)
            .map(|(n, &v)| {
                (
                    n.clone(),
                    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, Into::into),
                )
            })
            .collect();
        serde_json::Value::Object(map)
    }
}

/// The ride comfort's metrics, by name, in order.
type ComfortMetric = (&'static str, fn(&RideComfort) -> f64);
const COMFORT_METRICS: [ComfortMetric; 4] = [
    ("weighted_rms_vertical", |c| c.vertical_weighted_rms),
    ("weighted_rms_lateral", |c| c.lateral_weighted_rms),
    ("sperling_vertical", |c| c.vertical_sperling),
    ("sperling_lateral", |c| c.lateral_sperling),
];

/// The spans' metrics, by name, in order ([`span_metrics`]).
const SPAN_METRICS: [&str; 4] =
    ["max_span_deflection", "span_amplification", "max_span_acceleration", "span_critical_speed"];

/// The spans' metrics of a run, in the order of [`SPAN_METRICS`] (all NaN on rigid rails): the
/// deepest midspan deflection over the spans \[m\]; the dynamic amplification of that deepest
/// span (its peak over its quasi-static peak, the quantity a span is designed by: a lightly
/// touched span's ratio of two small numbers says little); the largest midspan acceleration
/// \[m/s^2\]; and the smallest critical speed 2 f_1 L of the spans \[m/s\], where a single
/// moving load would drive a span's first mode at resonance.
fn span_metrics(spans: &[SpanPeaks]) -> [f64; 4] {
    let deepest = spans.iter().max_by(|a, b| a.deflection.total_cmp(&b.deflection));
    let fold = |of: fn(&SpanPeaks) -> f64, pick: fn(f64, f64) -> f64| {
        spans.iter().map(of).fold(f64::NAN, pick)
    };
    [
        deepest.map_or(f64::NAN, |s| s.deflection),
        deepest.map_or(f64::NAN, SpanPeaks::dynamic_amplification),
        fold(|s| s.acceleration, f64::max),
        fold(|s| s.critical_speed, f64::min),
    ]
}

const HEAD_METRICS: [&str; 8] = [
    "min_air_gap",
    "max_air_gap",
    "upper_stop_margin",
    "lower_stop_margin",
    "max_current_linkage",
    "max_voltage",
    "amplifier_limit_time",
    "max_lateral_offset",
];

#[cfg(test)]
mod tests {
    use super::{RunMetrics, SPAN_METRICS};

    /// Every metric column has a unit (a metric added without one would draw unlabelled).
    #[test]
    fn every_metric_has_a_unit() {
        let names = RunMetrics::names(&["front".into(), "rear".into()], &["load_on", "load_on"]);
        let line =
            RunMetrics::line_names(&[("a".into(), names.clone()), ("b".into(), names.clone())]);
        for name in names.iter().chain(&line) {
            assert!(RunMetrics::unit(name).is_some(), "`{name}` has no unit");
        }
        assert_eq!(RunMetrics::unit("max_voltage.front.b"), Some("V"));
    }

    /// A line's columns and values: each vehicle's own under its name (vehicles of different
    /// heads and timelines), the spans' once from the line, the smallest margin, the worst
    /// status and the violations of all.
    #[test]
    fn a_lines_metrics_are_its_vehicles_by_name() {
        use crate::RunStatus;
        let metrics = |heads: &[&str], events: &[&str], status, violations| {
            let heads: Vec<String> = heads.iter().map(|h| h.to_string()).collect();
            let names = RunMetrics::names(&heads, events);
            // Each value says whose it is: a hash of the vehicle's first head and the column.
            let values = (0..names.len()).map(|k| (heads[0].len() * 1000 + k) as f64).collect();
            RunMetrics { names, values, violations, status }
        };
        let mut a = metrics(&["front", "rear"], &["load_on"], RunStatus::Completed, 0);
        let mut b = metrics(&["middle"], &["load_on", "load_off"], RunStatus::Violations, 2);
        let spans = SPAN_METRICS;
        for m in [&mut a, &mut b] {
            for (n, span) in spans.iter().enumerate() {
                let k = m.names.iter().position(|name| name == span).unwrap();
                m.values[k] = 0.5 + n as f64; // the line's spans, the same in every vehicle's
            }
        }
        let line = RunMetrics::of_line(&[("a".into(), a.clone()), ("b".into(), b.clone())]);
        assert_eq!(line.names.len(), line.values.len());
        assert_eq!(
            line.names,
            RunMetrics::line_names(&[("a".into(), a.names.clone()), ("b".into(), b.names.clone())])
        );
        let value = |name: &str| line.values[line.names.iter().position(|n| n == name).unwrap()];
        for (vehicle, own) in [("a", &a), ("b", &b)] {
            for (name, &v) in own.names.iter().zip(&own.values) {
                if spans.contains(&name.as_str()) {
                    assert!(!line.names.contains(&format!("{name}.{vehicle}")), "{name}");
                    continue;
                }
                assert_eq!(value(&format!("{name}.{vehicle}")), v, "{name}.{vehicle}");
            }
        }
        for (n, span) in spans.iter().enumerate() {
            assert_eq!(value(span), 0.5 + n as f64);
        }
        let margins = [a.values.last().unwrap(), b.values.last().unwrap()];
        assert_eq!(value("min_margin"), margins[0].min(*margins[1]));
        assert_eq!(line.names.last().unwrap(), "min_margin");
        assert_eq!((line.status, line.violations), (RunStatus::Violations, 2));
        assert!(line.names.contains(&"settling_time.load_off.b".to_string()));
        assert!(!line.names.contains(&"settling_time.load_off.a".to_string()));
        assert_eq!(RunMetrics::unit("max_voltage.front"), Some("V"));
        assert_eq!(RunMetrics::unit("settling_time.load_on_2"), Some("s"));
        assert_eq!(RunMetrics::unit("speed"), None);
    }
}
