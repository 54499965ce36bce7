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
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::plot;
use maglev_sim::RunOutput;
use maglev_sim::{EventKind, Figures, Scenario};
use maglev_sim::{Quantity, TimeSeries};

/// Half-width of the band around the set point used for settling times \[m\].
pub const SETTLING_BAND: f64 = 10e-6;

/// The CSV text of a record.
pub fn csv(record: &TimeSeries) -> String {
    let mut s = record.names().join(",");
    s.push('\n');
    for row in record.rows() {
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            let _ = write!(s, "{v}");
        }
        s.push('\n');
    }
    s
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
/// after every event, peak voltage and current; warnings; where it stopped).
pub fn summary(scenario: &Scenario, out: &RunOutput) -> Value {
    let time = out.record.series(Quantity::Time, None).unwrap_or_default();
    let set_point = scenario.controller.set_point;
    let lift_off = scenario
        .timeline
        .iter()
        .find(|e| e.kind == EventKind::LevitationOn)
        .map(|e| e.time)
        .or(if scenario.start.levitating { Some(0.0) } else { None });
    let mut magnets = serde_json::Map::new();
    let mut warnings: Vec<String> = Vec::new();
    warnings.extend(out.design.sampled_loop_warning());
    for (i, name) in out.heads.iter().enumerate() {
        let gap = out.record.series(Quantity::AirGap, Some(name)).unwrap_or_default();
        let fold = |pred: &dyn Fn(f64) -> bool| {
            let vals: Vec<f64> =
                gap.iter().zip(&time).filter(|(_, &t)| pred(t)).map(|(&g, _)| g).collect();
            let min = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let max = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if vals.is_empty() {
                (Value::Null, Value::Null)
            } else {
                (json!(min), json!(max))
            }
        };
        let (min_all, max_all) = fold(&|_| true);
        let mut entry = json!({
            "min_air_gap": min_all,
            "max_air_gap": max_all,
            "peak_voltage": out.peaks[i].peak_voltage,
            "peak_current": out.peaks[i].peak_current,
            "voltage_limited_samples": out.peaks[i].limited_samples,
        });
        if let Some(t_on) = lift_off {
            let (min_lev, max_lev) = fold(&|t| t >= t_on);
            entry["levitating_min_air_gap"] = min_lev;
            entry["levitating_max_air_gap"] = max_lev;
            let next = scenario
                .timeline
                .iter()
                .map(|e| e.time)
                .find(|&t| t > t_on)
                .unwrap_or(f64::INFINITY);
            let (min_lift, _) = fold(&|t| t >= t_on && t < next);
            entry["lift_off_overshoot"] = match min_lift.as_f64() {
                Some(m) => json!((set_point - m).max(0.0)),
                None => Value::Null,
            };
        }
        let mut settling = Vec::new();
        for (k, e) in scenario.timeline.iter().enumerate() {
            if lift_off.is_none_or(|t_on| e.time < t_on) {
                continue;
            }
            let end = scenario.timeline.get(k + 1).map_or(f64::INFINITY, |n| n.time);
            let window: Vec<(f64, f64)> = time
                .iter()
                .zip(&gap)
                .filter(|(&t, _)| t >= e.time && t < end)
                .map(|(&t, &g)| (t, g))
                .collect();
            let last_out = window.iter().rev().find(|(_, g)| (g - set_point).abs() > SETTLING_BAND);
            let settled = match (last_out, window.last()) {
                (None, Some(_)) => json!(0.0),
                (Some(&(t, _)), Some(&(t_end, _))) if t < t_end => json!(t - e.time),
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
    if let Some(e) = &out.error {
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
        "scenario": scenario.file.display().to_string(),
        "description": scenario.description,
        "geometry": scenario.geometry.name,
        "engine": out.engine,
        "magnet": scenario.magnet.name(),
        "completed": out.error.is_none() && out.interrupted.is_none(),
        "status": match (&out.error, out.interrupted, out.violations.is_empty()) {
            (Some(_), _, _) => "stopped",
            (None, Some(_), _) => "interrupted",
            (None, None, true) => "completed",
            (None, None, false) => "violations",
        },
        "interrupted_at": out.interrupted,
        "violations": violations,
        "stopped": out.error.as_ref().map(|e| json!({ "time": e.time, "cause": e.cause })),
        "end_time": time.last().copied(),
        "settling_band": SETTLING_BAND,
        "design": out.design.to_json(),
        "magnets": magnets,
        "clamped_evaluations": out.clamped_evaluations,
        "state_events": out.state_events,
        "warnings": warnings,
    })
}

/// Writes `timeseries.csv`, `summary.json` and the scenario's figures (SVG and PNG) into
/// `dir` (created if needed); returns the paths written. The figures follow the scenario's
/// `figures` setting: the straight ride gets Figs. 10-15 and the per-magnet figures
/// ([`plot::straight_ride_figures_with`]); the curve ride gets Figs. 16-17, yaw, lateral
/// offsets and air gaps ([`plot::curve_ride_figures_with`]) and the per-magnet figures
/// ([`plot::magnet_figures`]), but none of the straight ride's zooms.
pub fn write_run(
    dir: &Path,
    scenario: &Scenario,
    out: &RunOutput,
) -> std::io::Result<Vec<PathBuf>> {
    // Every error names the file it concerns.
    let naming = |path: &Path| {
        let shown = path.display().to_string();
        move |e: std::io::Error| std::io::Error::new(e.kind(), format!("{shown}: {e}"))
    };
    std::fs::create_dir_all(dir).map_err(naming(dir))?;
    let csv_path = dir.join("timeseries.csv");
    std::fs::write(&csv_path, csv(&out.record)).map_err(naming(&csv_path))?;
    let summary_path = dir.join("summary.json");
    let text =
        serde_json::to_string_pretty(&summary(scenario, out)).expect("summary is valid JSON");
    std::fs::write(&summary_path, text + "\n").map_err(naming(&summary_path))?;
    let mut written = vec![csv_path, summary_path];
    let record = &out.record;
    match scenario.figures {
        Figures::None => {}
        Figures::StraightRide => {
            let options = plot::StraightRideOptions { png: true, ..Default::default() };
            written.extend(plot::straight_ride_figures_with(record, dir, &options)?);
        }
        Figures::CurveRide => {
            let lines = plot::guideway_polylines(&scenario.guideway, 0.02);
            let options = plot::CurveRideOptions {
                closeups: plot::default_closeups(&scenario.guideway),
                png: true,
            };
            written.extend(plot::curve_ride_figures_with(record, &lines, dir, &options)?);
            // Not the straight ride's Figs. 10-15: their zoom windows and numbers belong to the
            // straight ride's timeline. The curve set has the air gaps; add the magnets' inputs.
            written.extend(plot::magnet_figures(record, dir, true)?);
        }
    }
    Ok(written)
}
