//! Figures of a guideway that moves: the rails' deflection under each magnet on flexible
//! spans, and a line of vehicles side by side.

use std::io;
use std::path::{Path, PathBuf};

use maglev_sim::{Quantity, TimeSeries};

use super::paper::{pretty, time_column, Out};
use super::{Color, Figure, FigureGrid, LineStyle, Series, Style};
use crate::scope::{largest, prefix};

/// Writes `rail_deflection.svg` (and `.png` if `png`) into `out_dir`: the rail's deflection
/// under every support magnet's working point against time, downward
/// (`rail_deflection.NAME`) and, where the spans bend sideways, toward the vehicle's left
/// (`rail_lateral_deflection.NAME`), one panel each, all magnets in each, in the SI prefix of
/// metres that reads 1 to 999. Returns the paths written.
///
/// A table without these columns (a run on rigid rails) gets no figure, and nothing is
/// written. Errors: the columns but no `time` (`InvalidData`), or the file system.
pub fn rail_deflection_figures(
    table: &TimeSeries,
    out_dir: &Path,
    png: bool,
) -> io::Result<Vec<PathBuf>> {
    let magnets = table.points_with(Quantity::RailDeflection);
    if magnets.is_empty() {
        return Ok(Vec::new());
    }
    let time = time_column(table)?;
    let mut grid = FigureGrid::new("Rail deflection under the magnets", 1);
    for (quantity, direction) in
        [(Quantity::RailDeflection, "downward"), (Quantity::RailLateralDeflection, "sideways")]
    {
        let series: Vec<PanelSeries> = table
            .points_with(quantity)
            .iter()
            .enumerate()
            .filter_map(|(i, m)| {
                Some((i, pretty(m), time.clone(), table.series(quantity, Some(m))?))
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        grid.push(panel(direction, quantity, series));
    }
    std::fs::create_dir_all(out_dir)?;
    let mut out = Out { dir: out_dir, png, written: Vec::new() };
    out.grid("rail_deflection", &grid)?;
    Ok(out.written)
}

/// The figure of a line of vehicles (`line.svg`, [`line_figures`]), or `None` if no vehicle
/// has rows with a `time` column (every vehicle's `figures` is `none`). `vehicles` are each
/// vehicle's name and figure rows ([`crate::RunWriter::finish_with_figure_rows`]), in the
/// line's order; one colour per vehicle, the same in every panel:
/// - the track position (`track_position`) of each vehicle \[m\];
/// - the smallest of each vehicle's air gaps, row by row (`air_gap.NAME`);
/// - on flexible spans, the largest of the rail's downward deflections under each vehicle's
///   magnets (`rail_deflection.NAME`).
///
/// A row where one of the vehicle's values is not a number is not a number: the line breaks.
pub fn line_figure(vehicles: &[(&str, &TimeSeries)]) -> Option<FigureGrid> {
    let drawn: Vec<(usize, &str, &TimeSeries, Vec<f64>)> = vehicles
        .iter()
        .enumerate()
        .filter_map(|(i, (name, t))| Some((i, *name, *t, t.series(Quantity::Time, None)?)))
        .collect();
    if drawn.is_empty() {
        return None;
    }
    let mut grid = FigureGrid::new("The line of vehicles", 1);
    let panels = [
        (Quantity::TrackPosition, "track position", Extreme::Only),
        (Quantity::AirGap, "smallest air gap", Extreme::Smallest),
        (Quantity::RailDeflection, "largest rail deflection under the vehicle", Extreme::Largest),
    ];
    for (quantity, title, extreme) in panels {
        let mut series = Vec::new();
        for (i, name, table, time) in &drawn {
            if let Some(values) = extreme.of(table, quantity) {
                series.push((*i, name.to_string(), time.clone(), values));
            }
        }
        if series.is_empty() {
            continue;
        }
        grid.push(panel(title, quantity, series));
    }
    Some(grid)
}

/// Writes [`line_figure`] as `line.svg` (and `line.png` if `png`) into `out_dir`; returns the
/// paths written (none if no vehicle has figure rows). Errors: the file system.
pub fn line_figures(
    vehicles: &[(&str, &TimeSeries)],
    out_dir: &Path,
    png: bool,
) -> io::Result<Vec<PathBuf>> {
    let Some(grid) = line_figure(vehicles) else { return Ok(Vec::new()) };
    std::fs::create_dir_all(out_dir)?;
    let mut out = Out { dir: out_dir, png, written: Vec::new() };
    out.grid("line", &grid)?;
    Ok(out.written)
}

/// Vehicle `i`'s line: the palette's colours, then the same dashed, then dotted, so that a
/// line of more vehicles than colours still tells them apart.
fn vehicle_style(i: usize) -> Style {
    let line = match i / Color::PALETTE.len() {
        0 => LineStyle::Solid,
        1 => LineStyle::Dashed,
        _ => LineStyle::Dotted,
    };
    Style { color: Color::palette(i), line, ..Style::default() }
}

/// How one value per row is drawn from a quantity's columns.
#[derive(Debug, Clone, Copy)]
enum Extreme {
    /// The vehicle's one column of it.
    Only,
    /// The smallest of its points' columns.
    Smallest,
    /// The largest of its points' columns.
    Largest,
}

impl Extreme {
    /// One value per row of `table`, or `None` if it has no column of `quantity`.
    fn of(self, table: &TimeSeries, quantity: Quantity) -> Option<Vec<f64>> {
        let columns: Vec<Vec<f64>> = match self {
            Extreme::Only => vec![table.series(quantity, None)?],
            Extreme::Smallest | Extreme::Largest => table
                .points_with(quantity)
                .iter()
                .filter_map(|point| table.series(quantity, Some(point)))
                .collect(),
        };
        let (first, rest) = columns.split_first()?;
        let mut out = first.clone();
        for column in rest {
            for (o, &v) in out.iter_mut().zip(column) {
                *o = match self {
                    _ if o.is_nan() || v.is_nan() => f64::NAN,
                    Extreme::Largest => o.max(v),
                    _ => o.min(v),
                };
            }
        }
        Some(out)
    }
}

/// One line of a panel: its place for its style ([`vehicle_style`]), its label, its times
/// \[s\] and its values \[m\].
type PanelSeries = (usize, String, Vec<f64>, Vec<f64>);

/// A panel of lengths \[m\] of `quantity` against time, in the prefix that reads 1 to 999.
fn panel(title: &str, quantity: Quantity, series: Vec<PanelSeries>) -> Figure {
    let (k, si) = prefix(largest(series.iter().flat_map(|s| s.3.iter().copied())), Some("m"));
    let mut figure = Figure::new(title, "time [s]", format!("{} [{si}m]", quantity.label()));
    for (i, name, time, values) in series {
        let values = values.iter().map(|v| v / k).collect();
        figure.push(Series::new(name, time, values, vehicle_style(i)));
    }
    figure
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vehicle's rows: time, track position, and two heads' air gaps and rail deflections.
    fn vehicle(offset: f64, gaps: [[f64; 2]; 3], deflections: Option<[[f64; 2]; 3]>) -> TimeSeries {
        let mut names: Vec<String> =
            ["time", "track_position", "air_gap.front", "air_gap.rear"].map(String::from).into();
        if deflections.is_some() {
            names.extend(["rail_deflection.front", "rail_deflection.rear"].map(String::from));
        }
        let mut table = TimeSeries::new(names);
        for (i, gap) in gaps.iter().enumerate() {
            let t = i as f64 * 0.5;
            let mut row = vec![t, offset + t, gap[0], gap[1]];
            if let Some(d) = deflections {
                row.extend(d[i]);
            }
            table.push_row(&row);
        }
        table
    }

    #[test]
    fn a_lines_figure_draws_each_vehicles_position_smallest_gap_and_largest_deflection() {
        let lead = vehicle(
            2.0,
            [[2.5e-3, 2.6e-3], [2.7e-3, 2.4e-3], [f64::NAN, 2.5e-3]],
            Some([[1e-5, 3e-5], [4e-5, 2e-5], [0.0, -1e-6]]),
        );
        let trail = vehicle(0.0, [[3e-3, 2.9e-3], [2.8e-3, 2.8e-3], [2.6e-3, 2.7e-3]], None);
        let none = TimeSeries::new(vec!["air_gap.front".to_string()]);
        let grid = line_figure(&[("lead", &lead), ("idle", &none), ("trail", &trail)]).unwrap();
        let titles: Vec<&str> = grid.panels.iter().map(|p| p.title.as_str()).collect();
        assert_eq!(
            titles,
            ["track position", "smallest air gap", "largest rail deflection under the vehicle"]
        );
        // In the panel's unit, to 1e-9 of it (the values are divided by the prefix's factor).
        let values = |panel: usize, series: usize| -> Vec<f64> {
            let y = &grid.panels[panel].series[series].y;
            y.iter().map(|v| (v * 1e9).round() / 1e9).collect()
        };
        let labels: Vec<&str> = grid.panels[1].series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["lead", "trail"], "a vehicle without rows is left out");
        assert_eq!(grid.panels[0].y_label, "track position [m]");
        assert_eq!(values(0, 0), [2.0, 2.5, 3.0]);
        assert_eq!(grid.panels[1].y_label, "air gap [mm]");
        let smallest = values(1, 0);
        assert_eq!(&smallest[..2], &[2.5, 2.4]);
        assert!(smallest[2].is_nan(), "a gap that is not a number breaks the line");
        assert_eq!(values(1, 1), [2.9, 2.8, 2.6]);
        // Only the lead has spans' columns; the trail has no series there.
        assert_eq!(grid.panels[2].series.len(), 1);
        assert_eq!(grid.panels[2].y_label, "rail deflection [µm]");
        assert_eq!(values(2, 0), [30.0, 40.0, 0.0]);
        // The vehicles keep their colours from panel to panel, and their place in the line.
        let colour = |panel: usize, series: usize| grid.panels[panel].series[series].style.color;
        assert_eq!(colour(1, 1), Color::palette(2));
        assert_eq!(colour(0, 0), colour(2, 0));
        assert!(line_figure(&[("idle", &none)]).is_none());
    }

    #[test]
    fn more_vehicles_than_colours_differ_by_line_style() {
        let n = Color::PALETTE.len();
        assert_eq!(vehicle_style(0).line, LineStyle::Solid);
        assert_eq!(vehicle_style(n).line, LineStyle::Dashed);
        assert_eq!(vehicle_style(n).color, vehicle_style(0).color);
        assert_eq!(vehicle_style(2 * n + 1).line, LineStyle::Dotted);
    }

    #[test]
    fn rails_that_do_not_move_get_no_deflection_figure() {
        let dir = std::env::temp_dir().join(format!("maglev-rail-figures-{}", std::process::id()));
        let rigid = vehicle(0.0, [[2.5e-3; 2]; 3], None);
        assert!(rail_deflection_figures(&rigid, &dir, false).unwrap().is_empty());
        let flexible = vehicle(0.0, [[2.5e-3; 2]; 3], Some([[1e-4, 2e-4]; 3]));
        let written = rail_deflection_figures(&flexible, &dir, false).unwrap();
        assert_eq!(written, [dir.join("rail_deflection.svg")]);
        let svg = std::fs::read_to_string(&written[0]).unwrap();
        assert!(svg.contains("rail deflection [µm]") && svg.contains("front"), "{svg}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
