//! Output of a run: the CSV of docs/formats.md, a summary JSON and the figures.
//!
//! A CSV row at time t_k (every 1 / `output_rate`, on a controller sample) is taken right
//! after the controllers sampled at t_k: the state and forces are those at t_k, the
//! `voltage.NAME` columns the voltage held from t_k to the next sample (a zero-order hold is
//! right-continuous; it was computed one sample earlier, paper Fig. 7's delay), the encoder
//! columns the counts of the sample at t_k. The last row, at the end time, follows no sample
//! and shows the voltage still held.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so the same scenario and
//! seed give byte-identical files.

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::figure_record::FigureRecord;
use crate::plot;
use maglev_sim::{Column, Quantity, RecordedPoint, RowSink, TimeSeries};
use maglev_sim::{EventKind, Figures, Metrics, RecordedRun, RunOutput, Scenario};

/// Half-width of the band around the set point used for settling times \[m\].
pub const SETTLING_BAND: f64 = 10e-6;

/// The CSV text of a record (what [`CsvWriter`] writes row by row).
pub fn csv(record: &TimeSeries) -> String {
    let mut s = record.names().join(",");
    s.push('\n');
    for row in record.rows() {
        format_row(&mut s, row);
    }
    s
}

/// Appends a CSV row: the values with Rust's shortest round-trip formatting, a newline.
fn format_row(s: &mut String, row: &[f64]) {
    for (k, v) in row.iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        let _ = write!(s, "{v}");
    }
    s.push('\n');
}

/// An IO error that names the file it concerns.
fn naming(path: &Path) -> impl Fn(io::Error) -> io::Error {
    let shown = path.display().to_string();
    move |e: io::Error| io::Error::new(e.kind(), format!("{shown}: {e}"))
}

/// Bytes of formatted rows gathered before they are written.
const CSV_CHUNK: usize = 1 << 16;

/// Writes a CSV file row by row, the same text as [`csv`]: the rows are formatted into a buffer
/// that goes to the file whole, about 64 kB at a time, so that the file holds complete rows
/// only, whenever the run stops. [`CsvWriter::finish`] writes the rest (and so does dropping
/// the writer, ignoring errors). Errors name the file.
#[derive(Debug)]
pub struct CsvWriter {
    file: std::fs::File,
    path: PathBuf,
    buffer: String,
    rows: u64,
}

impl CsvWriter {
    /// Creates (or truncates) `path` and starts it with the header of these column names.
    pub fn create(path: &Path, names: &[String]) -> io::Result<CsvWriter> {
        let file = std::fs::File::create(path).map_err(naming(path))?;
        let mut buffer = String::with_capacity(CSV_CHUNK + 4096);
        buffer.push_str(&names.join(","));
        buffer.push('\n');
        Ok(CsvWriter { file, path: path.to_path_buf(), buffer, rows: 0 })
    }

    /// Appends a row.
    pub fn push(&mut self, row: &[f64]) -> io::Result<()> {
        format_row(&mut self.buffer, row);
        self.rows += 1;
        if self.buffer.len() >= CSV_CHUNK {
            self.write_buffer()?;
        }
        Ok(())
    }

    fn write_buffer(&mut self) -> io::Result<()> {
        use std::io::Write;
        let result = self.file.write_all(self.buffer.as_bytes()).map_err(naming(&self.path));
        self.buffer.clear();
        result
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Writes what is left; returns the file's path.
    pub fn finish(mut self) -> io::Result<PathBuf> {
        self.write_buffer()?;
        Ok(std::mem::take(&mut self.path))
    }
}

impl Drop for CsvWriter {
    fn drop(&mut self) {
        if !self.buffer.is_empty() {
            let _ = self.write_buffer();
        }
    }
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

    fn json(&self) -> (Value, Value) {
        if self.any {
            (json!(self.min), json!(self.max))
        } else {
            (Value::Null, Value::Null)
        }
    }
}

/// What the summary needs of one head's air gap.
#[derive(Debug, Clone, Default)]
struct HeadStats {
    /// Over the run, from lift-off on, from lift-off to the next event.
    all: Extremes,
    levitating: Extremes,
    lift_off: Extremes,
    /// Per settling window: the last row out of the settling band and the last row in it.
    settling: Vec<(Option<f64>, Option<f64>)>,
}

/// What [`summary`] needs of a run's rows, gathered row by row, so that the rows need not be
/// kept: per head the extreme air gaps and, per timeline event from lift-off on, the last row
/// outside the settling band; and the time of the last row.
#[derive(Debug, Clone)]
pub struct SummaryStats {
    time: Option<usize>,
    set_point: f64,
    lift_off: Option<f64>,
    /// The first event after lift-off \[s\] (infinity if none).
    after_lift_off: f64,
    /// The events that get a settling time: their index in the timeline, the window from
    /// them to the next event \[s\].
    settling_windows: Vec<(usize, f64, f64)>,
    /// Per point with an air-gap column: its name, that column, its statistics.
    heads: Vec<(String, usize, HeadStats)>,
    end_time: Option<f64>,
    /// The run's metrics (as a design study records them).
    metrics: Metrics,
}

impl SummaryStats {
    /// Statistics of `scenario`'s rows with these columns (of these points).
    pub fn new(scenario: &Scenario, columns: &[Column], points: &[RecordedPoint]) -> SummaryStats {
        let lift_off = scenario
            .timeline()
            .iter()
            .find(|e| e.kind == EventKind::LevitationOn)
            .map(|e| e.time)
            .or(if scenario.start().levitating { Some(0.0) } else { None });
        let after_lift_off = lift_off
            .and_then(|t_on| scenario.timeline().iter().map(|e| e.time).find(|&t| t > t_on))
            .unwrap_or(f64::INFINITY);
        let mut settling_windows = Vec::new();
        for (k, e) in scenario.timeline().iter().enumerate() {
            if lift_off.is_none_or(|t_on| e.time < t_on) {
                continue;
            }
            let end = scenario.timeline().get(k + 1).map_or(f64::INFINITY, |n| n.time);
            settling_windows.push((k, e.time, end));
        }
        let mut heads: Vec<(String, usize, HeadStats)> = Vec::new();
        for (j, c) in columns.iter().enumerate() {
            if let Column::Point { quantity: Quantity::AirGap, point } = c {
                let name = &points[*point].name;
                if !heads.iter().any(|(n, _, _)| n == name) {
                    let stats = HeadStats {
                        settling: vec![(None, None); settling_windows.len()],
                        ..HeadStats::default()
                    };
                    heads.push((name.clone(), j, stats));
                }
            }
        }
        let mut metrics = Metrics::new(scenario);
        metrics.start(columns, points);
        SummaryStats {
            metrics,
            time: columns.iter().position(|c| *c == Column::Vehicle(Quantity::Time)),
            set_point: scenario.controller().set_point,
            lift_off,
            after_lift_off,
            settling_windows,
            heads,
            end_time: None,
        }
    }

    /// Statistics of every row of `record`.
    pub fn of_record(scenario: &Scenario, record: &TimeSeries) -> SummaryStats {
        let mut stats = SummaryStats::new(scenario, record.columns(), record.points());
        for row in record.rows() {
            stats.observe(row);
        }
        stats
    }

    /// Takes the next row (one value per column of [`SummaryStats::new`], in time order).
    pub fn observe(&mut self, row: &[f64]) {
        self.metrics.observe(row);
        let Some(time) = self.time else { return };
        let t = row[time];
        self.end_time = Some(t);
        for (_, j, h) in &mut self.heads {
            let g = row[*j];
            h.all.add(g);
            if let Some(t_on) = self.lift_off {
                if t >= t_on {
                    h.levitating.add(g);
                }
                if t >= t_on && t < self.after_lift_off {
                    h.lift_off.add(g);
                }
            }
            for (w, &(_, from, to)) in self.settling_windows.iter().enumerate() {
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

    /// The time of the last row \[s\].
    pub fn end_time(&self) -> Option<f64> {
        self.end_time
    }
}

fn event_name(e: &EventKind) -> &'static str {
    match e {
        EventKind::LevitationOn => "levitation_on",
        EventKind::LevitationOff => "levitation_off",
        EventKind::LoadOn(_) => "load_on",
        EventKind::LoadOff => "load_off",
        EventKind::Propel { acceleration, .. } if *acceleration >= 0.0 => "accelerate",
        EventKind::Propel { .. } => "decelerate",
        EventKind::SpeedControl(_) => "speed_control",
        EventKind::PropulsionOff => "propulsion_off",
        EventKind::SetPoint(_) => "set_point",
    }
}

/// The summary of a run (per magnet: extreme gaps, overshoot after lift-off, settling time
/// after every event, peak voltage and current; warnings; where it stopped), of a run kept in
/// memory.
pub fn summary(scenario: &Scenario, run: &RecordedRun) -> Value {
    summary_with(scenario, &run.output, &SummaryStats::of_record(scenario, &run.record))
}

/// [`summary`] with the statistics of the rows gathered as they were computed (for a run that
/// streamed its rows, [`maglev_sim::Simulation::run`]).
pub fn summary_with(scenario: &Scenario, out: &RunOutput, stats: &SummaryStats) -> Value {
    let set_point = scenario.controller().set_point;
    let mut magnets = serde_json::Map::new();
    let mut warnings: Vec<String> = Vec::new();
    let none = HeadStats {
        settling: vec![(None, None); stats.settling_windows.len()],
        ..HeadStats::default()
    };
    warnings.extend(out.design.sampled_loop_warning());
    for (i, name) in out.heads.iter().enumerate() {
        let head = stats.heads.iter().find(|(n, _, _)| n == name).map_or(&none, |(_, _, h)| h);
        let (min_all, max_all) = head.all.json();
        let mut entry = json!({
            "min_air_gap": min_all,
            "max_air_gap": max_all,
            "peak_voltage": out.peaks[i].peak_voltage,
            "peak_current": out.peaks[i].peak_current,
            "voltage_limited_samples": out.peaks[i].limited_samples,
        });
        if stats.lift_off.is_some() {
            let (min_lev, max_lev) = head.levitating.json();
            entry["levitating_min_air_gap"] = min_lev;
            entry["levitating_max_air_gap"] = max_lev;
            let (min_lift, _) = head.lift_off.json();
            entry["lift_off_overshoot"] = match min_lift.as_f64() {
                Some(m) => json!((set_point - m).max(0.0)),
                None => Value::Null,
            };
        }
        let mut settling = Vec::new();
        for (&(k, from, _), &(last_out, last)) in stats.settling_windows.iter().zip(&head.settling)
        {
            let e = &scenario.timeline()[k];
            let settled = match (last_out, last) {
                (None, Some(_)) => json!(0.0),
                (Some(t), Some(t_end)) if t < t_end => json!(t - from),
                _ => Value::Null,
            };
            settling.push(
                json!({ "event": event_name(&e.kind), "time": e.time, "settling_time": settled }),
            );
        }
        entry["settling_times"] = Value::Array(settling);
        if out.peaks[i].limited_samples > 0 {
            warnings.push(format!(
                "{name}: amplifier limit active in {} controller samples",
                out.peaks[i].limited_samples
            ));
        }
        magnets.insert(name.clone(), entry);
    }
    if out.clamped_evaluations > 0 {
        warnings.push(format!(
            "{} magnet evaluations were outside the model's range and clamped",
            out.clamped_evaluations
        ));
    }
    if let Some(e) = out.error() {
        warnings.push(e.to_string());
    }
    warnings.extend(out.violations.iter().map(|v| v.to_string()));
    let violations: Vec<Value> = out
        .violations
        .iter()
        .map(|v| {
            json!({
                "kind": v.kind.name(),
                "point": v.point,
                "first_time": v.first_time,
                "worst_value": v.worst_value,
                "limit": v.limit,
            })
        })
        .collect();
    json!({
        "scenario": scenario.file().display().to_string(),
        "description": scenario.description(),
        "geometry": scenario.geometry().name,
        "engine": out.engine.name(),
        "magnet": scenario.magnet().name(),
        "completed": out.error().is_none() && out.interrupted().is_none(),
        "status": out.status().name(),
        "interrupted_at": out.interrupted(),
        "violations": violations,
        "stopped": out.error().map(|e| json!({ "time": e.time, "cause": e.cause })),
        "end_time": stats.end_time,
        "settling_band": SETTLING_BAND,
        "metrics": stats.metrics.finish(out, scenario.controller().sample_frequency).to_json(),
        "design": out.design.to_json(),
        "magnets": magnets,
        "clamped_evaluations": out.clamped_evaluations,
        "state_events": out.state_events,
        "warnings": warnings,
    })
}

/// Writes `timeseries.csv`, `summary.json` and the scenario's figures (SVG and PNG) of a run
/// kept in memory into `dir` (created if needed); returns the paths written. The same files as
/// a [`RunWriter`] fed the run's rows as they were computed: the figures follow the scenario's
/// `figures` setting (see [`RunWriter::finish`]).
pub fn write_run(
    dir: &Path,
    scenario: &Scenario,
    run: &RecordedRun,
) -> std::io::Result<Vec<PathBuf>> {
    let mut writer = RunWriter::new(dir, scenario)?;
    writer.begin(run.record.columns(), run.record.points())?;
    for row in run.record.rows() {
        writer.push(row)?;
    }
    writer.finish(&run.output)
}

/// Writes a run's results into a directory as its rows are computed: the [`RowSink`] that
/// `maglev run` hands [`maglev_sim::Simulation::run`]. Each row goes to `timeseries.csv` ([`CsvWriter`]), to the
/// summary's statistics ([`SummaryStats`]) and to a bounded choice of rows for the figures
/// ([`FigureRecord`]: every row of a run of up to [`EXACT_ROWS`](crate::EXACT_ROWS) rows;
/// beyond, the rows that keep every figure's peaks: the first, last, lowest and highest of
/// each drawn column in each of 512 to 1024 stretches of time, and the straight ride's zoom
/// window on its own). What it keeps does not grow with the
/// run's length; [`RunWriter::finish`] writes the rest.
#[derive(Debug)]
pub struct RunWriter<'a> {
    scenario: &'a Scenario,
    dir: PathBuf,
    csv: Option<CsvWriter>,
    stats: Option<SummaryStats>,
    figures: Option<FigureRecord>,
}

impl<'a> RunWriter<'a> {
    /// A writer into `dir` (created if needed) for a run of `scenario`; `timeseries.csv` is
    /// created when the run begins ([`RowSink::begin`]).
    pub fn new(dir: &Path, scenario: &'a Scenario) -> io::Result<RunWriter<'a>> {
        std::fs::create_dir_all(dir).map_err(naming(dir))?;
        Ok(RunWriter { scenario, dir: dir.to_path_buf(), csv: None, stats: None, figures: None })
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.csv.as_ref().map_or(0, CsvWriter::rows)
    }

    /// The time of the last row written \[s\].
    pub fn end_time(&self) -> Option<f64> {
        self.stats.as_ref().and_then(SummaryStats::end_time)
    }

    /// Rows held for the figures now (a row may count twice): never more than
    /// [`RunWriter::max_figure_rows`], whatever the run's length.
    pub fn figure_rows(&self) -> usize {
        self.figures.as_ref().map_or(0, FigureRecord::len)
    }

    /// The most rows the writer holds for the figures ([`FigureRecord::max_len`]), a bound set
    /// by the number of drawn columns alone (0 before the run begins).
    pub fn max_figure_rows(&self) -> usize {
        self.figures.as_ref().map_or(0, FigureRecord::max_len)
    }

    /// Writes what is left of `timeseries.csv`, then `summary.json` (with `out`, the run's
    /// output) and the figures; returns the paths written: the CSV, the summary, the figures.
    /// The straight ride gets Figs. 10-15 and the per-magnet figures
    /// ([`plot::straight_ride_figures_with`]); the curve ride gets Figs. 16-17, yaw, lateral
    /// offsets and air gaps ([`plot::curve_ride_figures_with`]) and the per-magnet figures
    /// ([`plot::magnet_figures`]), but none of the straight ride's zooms.
    pub fn finish(mut self, out: &RunOutput) -> io::Result<Vec<PathBuf>> {
        if self.csv.is_none() {
            self.begin(&out.columns, &out.points)?;
        }
        let not_begun = || io::Error::other("the run's rows were never begun");
        let csv = self.csv.take().ok_or_else(not_begun)?;
        let stats = self.stats.take().ok_or_else(not_begun)?;
        let csv_path = csv.finish()?;
        let summary_path = self.dir.join("summary.json");
        let text = serde_json::to_string_pretty(&summary_with(self.scenario, out, &stats))
            .expect("summary is valid JSON");
        std::fs::write(&summary_path, text + "\n").map_err(naming(&summary_path))?;
        let mut written = vec![csv_path, summary_path];
        let dir = &self.dir;
        let record = self.figures.take().map(FigureRecord::into_table).unwrap_or_default();
        let scenario = self.scenario;
        match scenario.figures() {
            Figures::None => {}
            Figures::StraightRide => {
                let options = plot::StraightRideOptions { png: true, ..Default::default() };
                written.extend(plot::straight_ride_figures_with(&record, dir, &options)?);
            }
            Figures::CurveRide => {
                let lines = plot::guideway_polylines(scenario.guideway(), 0.02);
                let options = plot::CurveRideOptions {
                    closeups: plot::default_closeups(scenario.guideway()),
                    png: true,
                };
                written.extend(plot::curve_ride_figures_with(&record, &lines, dir, &options)?);
                // Not the straight ride's Figs. 10-15: their zoom windows and numbers belong to
                // the straight ride's timeline. The curve set has the air gaps; add the magnets'
                // inputs.
                written.extend(plot::magnet_figures(&record, dir, true)?);
            }
        }
        Ok(written)
    }
}

impl RowSink for RunWriter<'_> {
    /// Creates `timeseries.csv` with its header and sets up the summary's statistics and the
    /// figures' rows for these columns.
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> io::Result<()> {
        let names: Vec<String> = columns.iter().map(|c| c.name(points)).collect();
        self.csv = Some(CsvWriter::create(&self.dir.join("timeseries.csv"), &names)?);
        self.stats = Some(SummaryStats::new(self.scenario, columns, points));
        self.figures = Some(FigureRecord::new(self.scenario.figures(), columns, points));
        Ok(())
    }

    fn push(&mut self, row: &[f64]) -> io::Result<()> {
        let (Some(csv), Some(stats), Some(figures)) =
            (&mut self.csv, &mut self.stats, &mut self.figures)
        else {
            return Err(io::Error::other("a row before the run began"));
        };
        csv.push(row)?;
        stats.observe(row);
        figures.push(row);
        Ok(())
    }
}
