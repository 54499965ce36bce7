//! A rigid vehicle against a sprung one on the same ride, in the same axes: what a secondary
//! suspension between the magnet modules and the carriage buys and costs.

use std::io;
use std::path::{Path, PathBuf};

use super::{Color, Figure, Series, Style};
use maglev_sim::{Quantity, TimeSeries};

/// Writes the comparison figures of two runs of the same ride into `out_dir` (created if
/// missing) and returns the paths written (SVG, and PNG if `png`), in this order:
/// - `suspension_air_gap.svg`: the air gap \[mm\] of `magnet` over the whole ride, both runs;
/// - `suspension_vertical_acceleration.svg`: the carriage's vertical acceleration
///   (`vertical_acceleration`) \[m/s^2\], both runs;
/// - `suspension_module_deflections.svg`: every joint coordinate of the sprung run (`joint.NAME`)
///   \[mm\], relative to its value at the first row.
///
/// `rigid` and `sprung` are the legend labels of the two runs. Errors: a run without `time`, the
/// magnet's air gap or `vertical_acceleration`, a sprung run without joint columns
/// (`InvalidData`), or the file system.
pub fn suspension_figures(
    rigid: (&str, &TimeSeries),
    sprung: (&str, &TimeSeries),
    magnet: &str,
    out_dir: &Path,
    png: bool,
) -> io::Result<Vec<PathBuf>> {
    let missing = |what: String| io::Error::new(io::ErrorKind::InvalidData, what);
    let column = |(label, table): (&str, &TimeSeries), quantity, point: Option<&str>| {
        table.series(quantity, point).ok_or_else(|| {
            let name = point.map_or(quantity.name().to_string(), |p| format!("{quantity}.{p}"));
            missing(format!("the run `{label}` has no column `{name}`"))
        })
    };
    let runs = [(rigid, Style::solid(Color::BLUE)), (sprung, Style::solid(Color::RED))];
    std::fs::create_dir_all(out_dir)?;
    let mut written = Vec::new();
    let mut write = |stem: &str, figure: &Figure| -> io::Result<()> {
        let path = out_dir.join(format!("{stem}.svg"));
        figure.write_svg(&path)?;
        written.push(path);
        if png {
            let path = out_dir.join(format!("{stem}.png"));
            figure.write_png(&path)?;
            written.push(path);
        }
        Ok(())
    };

    let mut gap =
        Figure::new(format!("Air gap {magnet}: rigid and sprung"), "time [s]", "air gap [mm]");
    let mut acceleration = Figure::new(
        "Vertical acceleration of the carriage: rigid and sprung",
        "time [s]",
        "vertical acceleration [m/s^2]",
    );
    for ((label, table), style) in runs {
        let time = column((label, table), Quantity::Time, None)?;
        let g = column((label, table), Quantity::AirGap, Some(magnet))?;
        gap.push(Series::new(label, time.clone(), g.iter().map(|v| v * 1e3).collect(), style));
        let a = column((label, table), Quantity::VerticalAcceleration, None)?;
        acceleration.push(Series::new(label, time, a, style));
    }
    write("suspension_air_gap", &gap)?;
    write("suspension_vertical_acceleration", &acceleration)?;

    let (label, table) = sprung;
    let time = column(sprung, Quantity::Time, None)?;
    let modules = table.points_with(Quantity::JointCoordinate);
    if modules.is_empty() {
        return Err(missing(format!("the run `{label}` has no joint columns")));
    }
    let mut deflections = Figure::new(
        format!("Module deflections ({label})"),
        "time [s]",
        "joint coordinate - its start value [mm]",
    );
    for (i, module) in modules.iter().enumerate() {
        let q = column(sprung, Quantity::JointCoordinate, Some(module))?;
        let start = q.first().copied().unwrap_or(0.0);
        // Left and right modules move alike on a straight ride: every other one dashed, so
        // that the line underneath shows.
        let style = if i % 2 == 0 {
            Style::solid(Color::palette(i))
        } else {
            Style::dashed(Color::palette(i))
        };
        let mm = q.iter().map(|v| (v - start) * 1e3).collect();
        deflections.push(Series::new(module.as_str(), time.clone(), mm, style));
    }
    write("suspension_module_deflections", &deflections)?;
    Ok(written)
}

/// What a ride's record says about its load step and its levitation, for comparing
/// suspensions ([`RideMeasures::of`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RideMeasures {
    /// Largest |vertical acceleration| of the carriage in the load-step window \[m/s^2\].
    pub peak_acceleration: f64,
    /// RMS vertical acceleration of the carriage in the load-step window \[m/s^2\].
    pub rms_acceleration: f64,
    /// RMS vertical acceleration of the carriage in the quiet window (levitating, no event):
    /// what the controllers' response to the sensor noise passes to the carriage \[m/s^2\].
    pub quiet_rms_acceleration: f64,
    /// Largest |air gap - set point| of any magnet while levitating (from the end of the
    /// lift-off window on) \[m\].
    pub peak_gap_deviation: f64,
    /// When the largest gap deviation occurred \[s\].
    pub peak_gap_deviation_time: f64,
}

/// Why a run's [`RideMeasures`] cannot be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeasureError {
    /// The run has no column of this quantity (of this point).
    #[error("the run has no column `{quantity}` {point:?}")]
    MissingColumn {
        /// The quantity.
        quantity: Quantity,
        /// The point, for a per-point quantity.
        point: Option<String>,
    },
    /// No row falls in a window.
    #[error("no row between {from} s and {to} s")]
    EmptyWindow {
        /// Its start \[s\].
        from: f64,
        /// Its end \[s\].
        to: f64,
    },
}

impl RideMeasures {
    /// The measures of `table`: the load step in `load_step` = \[from, to) \[s\], the quiet
    /// window `quiet` = \[from, to) \[s\], the gaps against `set_point` \[m\] from `levitating`
    /// \[s\] on. Errors name a missing column (`time`, `vertical_acceleration`, an air gap) or
    /// an empty window.
    pub fn of(
        table: &TimeSeries,
        load_step: (f64, f64),
        quiet: (f64, f64),
        levitating: f64,
        set_point: f64,
    ) -> Result<RideMeasures, MeasureError> {
        let get = |quantity: Quantity, point: Option<&str>| {
            table.series(quantity, point).ok_or_else(|| MeasureError::MissingColumn {
                quantity,
                point: point.map(str::to_string),
            })
        };
        let time = get(Quantity::Time, None)?;
        let a = get(Quantity::VerticalAcceleration, None)?;
        let window = |v: &[f64], (from, to): (f64, f64)| -> Result<Vec<f64>, MeasureError> {
            let w: Vec<f64> =
                time.iter().zip(v).filter(|(&t, _)| t >= from && t < to).map(|(_, &x)| x).collect();
            if w.is_empty() {
                return Err(MeasureError::EmptyWindow { from, to });
            }
            Ok(w)
        };
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let step = window(&a, load_step)?;
        let (mut peak_gap_deviation, mut peak_gap_deviation_time) = (0.0f64, f64::NAN);
        let times = window(&time, (levitating, f64::INFINITY))?;
        for magnet in table.magnets() {
            let gap = get(Quantity::AirGap, Some(&magnet))?;
            for (g, t) in window(&gap, (levitating, f64::INFINITY))?.into_iter().zip(&times) {
                if (g - set_point).abs() > peak_gap_deviation {
                    peak_gap_deviation = (g - set_point).abs();
                    peak_gap_deviation_time = *t;
                }
            }
        }
        Ok(RideMeasures {
            peak_acceleration: step.iter().fold(0.0f64, |m, x| m.max(x.abs())),
            rms_acceleration: rms(&step),
            quiet_rms_acceleration: rms(&window(&a, quiet)?),
            peak_gap_deviation,
            peak_gap_deviation_time,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ride of 1 s at 1 kHz: the carriage swinging at 10 Hz with amplitude 2 m/s^2 from
    /// 0.2 s to 0.6 s and at 0.1 m/s^2 elsewhere, one magnet's gap 30 um above the set point
    /// at one instant.
    fn table() -> TimeSeries {
        let names = ["time", "vertical_acceleration", "air_gap.magnet_a", "joint.module_a"];
        let mut table = TimeSeries::new(names.iter().map(|s| s.to_string()).collect());
        for k in 0..=1000 {
            let t = k as f64 * 1e-3;
            let amplitude = if (0.2..0.6).contains(&t) { 2.0 } else { 0.1 };
            let a = amplitude * (2.0 * std::f64::consts::PI * 10.0 * t).sin();
            let gap = if k == 700 { 2.53e-3 } else { 2.5e-3 };
            table.push_row(&[t, a, gap, 1e-3 * t]);
        }
        table
    }

    #[test]
    fn measures_are_those_of_the_signal() {
        let m = RideMeasures::of(&table(), (0.2, 0.6), (0.7, 0.9), 0.1, 2.5e-3).unwrap();
        // A sine over whole periods: peak = amplitude, RMS = amplitude / sqrt(2).
        assert!((m.peak_acceleration - 2.0).abs() < 1e-3, "{m:?}");
        assert!((m.rms_acceleration - 2.0 / 2f64.sqrt()).abs() < 1e-9, "{m:?}");
        assert!((m.quiet_rms_acceleration - 0.1 / 2f64.sqrt()).abs() < 1e-9, "{m:?}");
        assert!((m.peak_gap_deviation - 30e-6).abs() < 1e-12, "{m:?}");
        assert!((m.peak_gap_deviation_time - 0.7).abs() < 1e-12, "{m:?}");
        // Before the levitating instant the deviation does not count.
        let late = RideMeasures::of(&table(), (0.2, 0.6), (0.7, 0.9), 0.8, 2.5e-3).unwrap();
        assert!(late.peak_gap_deviation < 1e-12);
        assert!(RideMeasures::of(&table(), (2.0, 3.0), (0.7, 0.9), 0.1, 2.5e-3).is_err());
    }

    #[test]
    fn figures_are_written_and_missing_columns_named() {
        let dir = std::env::temp_dir().join(format!("maglev-suspension-{}", std::process::id()));
        let t = table();
        let written = suspension_figures(("a", &t), ("b", &t), "magnet_a", &dir, false).unwrap();
        assert_eq!(written.len(), 3);
        assert!(written.iter().all(|p| p.exists()));
        let e = suspension_figures(("a", &t), ("b", &t), "magnet_z", &dir, false).unwrap_err();
        assert!(e.to_string().contains("air_gap.magnet_z"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
