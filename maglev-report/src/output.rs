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
use maglev_sim::{Column, RecordedPoint, RowSink, TimeSeries};
use maglev_sim::{Figures, RecordedRun, RunOutput, Scenario};

/// Half-width of the band around the set point used for `summary.json`'s settling times \[m\]
/// (the simulation's, which gathers them).
pub use maglev_sim::SETTLING_BAND;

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

/// Writes a CSV file row by row, the same text as [`csv()`]: the rows are formatted into a buffer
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

/// The summary of a run (per magnet: extreme gaps, overshoot after lift-off, settling time
/// after every event, peak voltage and current; warnings; where it stopped), from what the run
/// gathered row by row ([`RunOutput::air_gaps`], [`RunOutput::metrics`]): the same for a run
/// kept in memory and one streamed.
pub fn summary(scenario: &Scenario, out: &RunOutput) -> Value {
    let set_point = scenario.controller().set_point;
    let mut magnets = serde_json::Map::new();
    let mut warnings: Vec<String> = Vec::new();
    let gaps = &out.air_gaps;
    let pair = |extremes: Option<(f64, f64)>| match extremes {
        Some((min, max)) => (json!(min), json!(max)),
        None => (Value::Null, Value::Null),
    };
    warnings.extend(out.design.sampled_loop_warning());
    for (i, name) in out.heads.iter().enumerate() {
        let head = gaps.heads.iter().find(|h| &h.name == name);
        let (min_all, max_all) = pair(head.and_then(|h| h.air_gap));
        let mut entry = json!({
            "min_air_gap": min_all,
            "max_air_gap": max_all,
            "peak_voltage": out.peaks[i].peak_voltage,
            "peak_current": out.peaks[i].peak_current,
            "voltage_limited_samples": out.peaks[i].limited_samples,
        });
        if gaps.lift_off.is_some() {
            let (min_lev, max_lev) = pair(head.and_then(|h| h.levitating_air_gap));
            entry["levitating_min_air_gap"] = min_lev;
            entry["levitating_max_air_gap"] = max_lev;
            entry["lift_off_overshoot"] = match head.and_then(|h| h.lift_off_min_air_gap) {
                Some(m) => json!((set_point - m).max(0.0)),
                None => Value::Null,
            };
        }
        let mut settling = Vec::new();
        for (w, &k) in gaps.events.iter().enumerate() {
            let e = &scenario.timeline()[k];
            let settled = head.and_then(|h| h.settling_times[w]);
            settling
                .push(json!({ "event": e.kind.name(), "time": e.time, "settling_time": settled }));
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
        "geometry": scenario.geometry().name(),
        "engine": out.engine.name(),
        "engine_reason": maglev_sim::engine_reason(scenario, out.engine),
        "magnet": scenario.magnet().name(),
        "completed": out.stop == maglev_sim::StopReason::Completed,
        "status": out.status().name(),
        "interrupted_at": out.interrupted(),
        "violations": violations,
        "stopped": out.error().map(|e| json!({ "time": e.time, "cause": e.cause })),
        "end_time": gaps.end_time,
        "settling_band": SETTLING_BAND,
        "metrics": out.metrics.to_json(),
        "design": out.design.to_json(),
        "magnets": magnets,
        "clamped_evaluations": out.clamped_evaluations,
        "state_events": out.state_events,
        "comfort": comfort_json(&out.comfort),
        "spans": spans_json(&out.spans),
        "warnings": warnings,
    })
}

/// The ride comfort's part of `summary.json` (`null` for a value a run had too few rows for).
fn comfort_json(c: &maglev_sim::RideComfort) -> Value {
    let number = |v: f64| serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number);
    json!({
        "weighted_rms_vertical": number(c.vertical_weighted_rms),
        "weighted_rms_lateral": number(c.lateral_weighted_rms),
        "sperling_vertical": number(c.vertical_sperling),
        "sperling_lateral": number(c.lateral_sperling),
        "sperling_stretch": maglev_sim::SPERLING_STRETCH,
    })
}

/// The spans' part of `summary.json` (`null` on rigid rails): the span with the largest
/// midspan deflection, the largest dynamic amplification and midspan acceleration (and, on
/// rails that bend sideways, the largest sideways deflection and acceleration), and every
/// span's peaks.
fn spans_json(spans: &[maglev_sim::SpanPeaks]) -> Value {
    let number = |v: f64| serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number);
    let largest = |key: &dyn Fn(&maglev_sim::SpanPeaks) -> f64| {
        spans
            .iter()
            .filter(|s| key(s).is_finite())
            .max_by(|a, b| key(a).total_cmp(&key(b)))
            .map_or(Value::Null, |s| json!({ "span": s.name, "value": number(key(s)) }))
    };
    // The same over the sideways peaks, null on rails that do not bend sideways.
    let lateral = |key: &dyn Fn(&maglev_sim::LateralPeaks) -> f64| {
        let sideways = |s: &maglev_sim::SpanPeaks| s.lateral.as_ref().map_or(f64::NAN, key);
        if spans.iter().any(|s| s.lateral.is_some()) {
            largest(&sideways)
        } else {
            Value::Null
        }
    };
    if spans.is_empty() {
        return Value::Null;
    }
    let deepest = spans.iter().max_by(|a, b| a.deflection.total_cmp(&b.deflection));
    json!({
        "peak_deflection": deepest.map(|s| json!({
            "span": s.name,
            "value": number(s.deflection),
            "time": number(s.time),
            "static_deflection": number(s.static_deflection),
            "dynamic_amplification": number(s.dynamic_amplification()),
        })),
        "dynamic_amplification": largest(&|s| s.dynamic_amplification()),
        "peak_acceleration": largest(&|s| s.acceleration),
        "peak_lateral_deflection": lateral(&|l| l.deflection),
        "peak_lateral_acceleration": lateral(&|l| l.acceleration),
        "per_span": spans.iter().map(|s| json!({
            "span": s.name,
            "peak_deflection": number(s.deflection),
            "time": number(s.time),
            "static_deflection": number(s.static_deflection),
            "dynamic_amplification": number(s.dynamic_amplification()),
            "peak_acceleration": number(s.acceleration),
            "critical_speed": number(s.critical_speed),
            "lateral": s.lateral.map(|l| json!({
                "peak_deflection": number(l.deflection),
                "time": number(l.time),
                "peak_acceleration": number(l.acceleration),
            })),
        })).collect::<Vec<_>>(),
    })
}

/// The summary of a line of vehicles, its `summary.json`: how the line ended, each vehicle's
/// status, directory (where its own results are: `summary`'s of its run, its rows and
/// figures), ride comfort and broken limits, and the spans under all of them.
pub fn line_summary(line: &maglev_sim::LineScenario, out: &maglev_sim::LineOutput) -> Value {
    use maglev_sim::RunStatus;
    let statuses: Vec<RunStatus> = out.vehicles.iter().map(|(_, o)| o.status()).collect();
    // The line's status is its worst vehicle's.
    let status = statuses.iter().copied().max_by_key(|s| s.severity()).unwrap_or_default();
    let vehicles: Vec<Value> = out
        .vehicles
        .iter()
        .zip(line.vehicles())
        .map(|((name, o), v)| {
            json!({
                "name": name,
                "directory": name,
                "geometry": v.scenario.geometry().name(),
                "status": o.status().name(),
                "violations": o.violations.iter().map(|v| v.to_string()).collect::<Vec<_>>(),
                "end_time": o.air_gaps.end_time,
                "comfort": comfort_json(&o.comfort),
            })
        })
        .collect();
    let stopped = match &out.stop {
        maglev_sim::StopReason::Failed(e) => json!({ "time": e.time, "cause": e.cause }),
        _ => Value::Null,
    };
    json!({
        "scenario": line.file().display().to_string(),
        "status": status.name(),
        "stopped": stopped,
        "vehicles": vehicles,
        "spans": spans_json(&out.spans),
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
/// `maglev run` hands [`maglev_sim::Simulation::run`]. Each row goes to `timeseries.csv`
/// ([`CsvWriter`]) and to a bounded choice of rows for the figures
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
    figures: Option<FigureRecord>,
}

impl<'a> RunWriter<'a> {
    /// A writer into `dir` (created if needed) for a run of `scenario`; `timeseries.csv` is
    /// created when the run begins ([`RowSink::begin`]).
    pub fn new(dir: &Path, scenario: &'a Scenario) -> io::Result<RunWriter<'a>> {
        std::fs::create_dir_all(dir).map_err(naming(dir))?;
        Ok(RunWriter { scenario, dir: dir.to_path_buf(), csv: None, figures: None })
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.csv.as_ref().map_or(0, CsvWriter::rows)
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
    /// ([`plot::magnet_figures`]), but none of the straight ride's zooms. A vehicle with joints
    /// also gets its joint deflections and vertical acceleration ([`plot::multibody_figures`]),
    /// and a run on flexible spans the rails' deflection under its magnets
    /// ([`plot::rail_deflection_figures`]).
    pub fn finish(self, out: &RunOutput) -> io::Result<Vec<PathBuf>> {
        Ok(self.finish_with_figure_rows(out)?.0)
    }

    /// [`RunWriter::finish`], and the rows the figures were drawn from (empty with `figures`
    /// `none`): what a line's own figure ([`plot::line_figures`]) draws of this vehicle.
    pub fn finish_with_figure_rows(
        mut self,
        out: &RunOutput,
    ) -> io::Result<(Vec<PathBuf>, TimeSeries)> {
        if self.csv.is_none() {
            self.begin(&out.columns, &out.points)?;
        }
        let not_begun = || io::Error::other("the run's rows were never begun");
        let csv = self.csv.take().ok_or_else(not_begun)?;
        let csv_path = csv.finish()?;
        let summary_path = self.dir.join("summary.json");
        let text = serde_json::to_string_pretty(&summary(self.scenario, out))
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
        if scenario.figures() != Figures::None {
            written.extend(plot::multibody_figures(&record, dir, true)?);
            written.extend(plot::rail_deflection_figures(&record, dir, true)?);
        }
        Ok((written, record))
    }
}

impl RowSink for RunWriter<'_> {
    /// Creates `timeseries.csv` with its header and sets up the figures' rows for these
    /// columns.
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> io::Result<()> {
        let names: Vec<String> = columns.iter().map(|c| c.name(points)).collect();
        self.csv = Some(CsvWriter::create(&self.dir.join("timeseries.csv"), &names)?);
        self.figures = Some(FigureRecord::new(self.scenario.figures(), columns, points));
        Ok(())
    }

    fn push(&mut self, row: &[f64]) -> io::Result<()> {
        let (Some(csv), Some(figures)) = (&mut self.csv, &mut self.figures) else {
            return Err(io::Error::other("a row before the run began"));
        };
        csv.push(row)?;
        figures.push(row);
        Ok(())
    }
}
