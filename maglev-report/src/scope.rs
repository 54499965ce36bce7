//! `maglev plot`: any columns of one or several recorded runs, drawn as a scope draws them.
//!
//! The inputs are run directories (their `timeseries.csv`), CSV files or a study's Parquet
//! series. Columns are chosen by name or by a pattern with `*` (`air_gap.*`); their labels and
//! units come from the column names (docs/formats.md, "Time series"), and each panel shows its
//! values with an SI prefix that makes them read as 1 to 999 (`air gap [mm]`). Columns of one
//! unit share a panel by default ([`Layout::ByUnit`]); a panel per column or everything in one
//! are the other layouts. Several runs are overlaid in each panel, told apart by colour (or by
//! line style where colour tells the columns apart).
//!
//! The drawing is the one the run's own figures use ([`Figure`], [`FigureGrid`]): a long
//! series keeps, of each pixel column, its first, lowest, highest and last point (the min/max
//! envelope of [`downsample_min_max`](crate::downsample_min_max)), so a spike of one sample
//! still shows and an hour at 1 kHz draws in a fraction of a second (BENCHMARKS.md).

use std::io;
use std::path::{Path, PathBuf};

use maglev_sim::{name_matches as matches, Column, RecordedPoint};

use crate::tables::TableFile;
use crate::{Color, Figure, FigureGrid, LineStyle, Series, Style};

/// How the chosen columns are put into panels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// One panel per unit: columns of the same unit overlaid.
    #[default]
    ByUnit,
    /// One panel per column.
    PerColumn,
    /// Every column in one panel (one y axis, whatever the units).
    Overlay,
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct ScopeRequest {
    /// Run directories, CSV files or Parquet files.
    pub inputs: Vec<PathBuf>,
    /// Column names or patterns (`*` matches any text).
    pub columns: Vec<String>,
    /// The column on the x axis (`time` by default).
    pub x: String,
    /// Panels.
    pub layout: Layout,
    /// Only the rows with x from this value on, the axis starting there \[unit of x\].
    pub from: Option<f64>,
    /// Only the rows with x up to this value, the axis ending there \[unit of x\].
    pub to: Option<f64>,
    /// The title; the inputs' names by default.
    pub title: Option<String>,
}

/// Why a scope figure could not be made.
#[derive(Debug)]
pub enum ScopeError {
    /// An input could not be read (the message names the file).
    Read(io::Error),
    /// A column or pattern matched no column of any input.
    NoColumn {
        /// The name or pattern.
        pattern: String,
        /// The first input's file.
        file: PathBuf,
        /// Its columns (all of them).
        available: Vec<String>,
    },
    /// An input has no x column.
    NoXColumn {
        /// The x column asked for.
        x: String,
        /// The input without it.
        file: PathBuf,
    },
    /// An x range that is not lo < hi, both finite.
    BadRange(f64, f64),
    /// Nothing to draw: no input, or no row (in the x range).
    Empty(String),
}

impl std::fmt::Display for ScopeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScopeError::Read(e) => e.fmt(f),
            ScopeError::NoColumn { pattern, file, available } => {
                let near = near_names(pattern, available);
                write!(f, "{}: no column matches `{pattern}`", file.display())?;
                if near.is_empty() {
                    write!(f, " (its columns: {})", summary(available))
                } else {
                    write!(f, "; did you mean {}?", near.join(", "))
                }
            }
            ScopeError::NoXColumn { x, file } => {
                write!(f, "{}: no column `{x}` for the x axis", file.display())
            }
            ScopeError::BadRange(lo, hi) => write!(
                f,
                "the x range {lo} .. {hi} is not a range: it needs finite numbers, the first \
                 below the second"
            ),
            ScopeError::Empty(why) => write!(f, "nothing to draw: {why}"),
        }
    }
}

impl std::error::Error for ScopeError {}

/// A scope figure: one panel, or a grid of them.
#[derive(Debug, Clone)]
pub enum ScopeFigure {
    /// One panel.
    One(Figure),
    /// Several panels, one above the other.
    Grid(FigureGrid),
}

impl ScopeFigure {
    /// The figure as an SVG document.
    pub fn to_svg(&self) -> String {
        match self {
            ScopeFigure::One(f) => f.to_svg(),
            ScopeFigure::Grid(g) => g.to_svg(),
        }
    }

    /// The figure as a PNG image.
    pub fn to_png(&self) -> Vec<u8> {
        match self {
            ScopeFigure::One(f) => f.to_png(),
            ScopeFigure::Grid(g) => g.to_png(),
        }
    }

    /// The panels.
    pub fn panels(&self) -> Vec<&Figure> {
        match self {
            ScopeFigure::One(f) => vec![f],
            ScopeFigure::Grid(g) => g.panels.iter().collect(),
        }
    }
}

/// One column of one input, read.
struct Trace {
    input: usize,
    name: String,
    x: Vec<f64>,
    y: Vec<f64>,
}

/// Reads the inputs and draws the chosen columns (see the module's documentation).
pub fn scope(request: &ScopeRequest) -> Result<ScopeFigure, ScopeError> {
    let (from, to) =
        (request.from.unwrap_or(f64::NEG_INFINITY), request.to.unwrap_or(f64::INFINITY));
    let finite = |v: Option<f64>| v.is_none_or(f64::is_finite);
    if !(finite(request.from) && finite(request.to) && from < to) {
        return Err(ScopeError::BadRange(from, to));
    }
    if request.inputs.is_empty() {
        return Err(ScopeError::Empty("no input (a run directory, CSV or Parquet file)".into()));
    }
    let files: Vec<TableFile> = request
        .inputs
        .iter()
        .map(|p| TableFile::find(p))
        .collect::<io::Result<_>>()
        .map_err(ScopeError::Read)?;
    let headers: Vec<Vec<String>> =
        files.iter().map(TableFile::names).collect::<io::Result<_>>().map_err(ScopeError::Read)?;
    // Every pattern must match somewhere; the columns in the order asked, then file order.
    let mut chosen: Vec<String> = Vec::new();
    for pattern in &request.columns {
        let mut matched = false;
        for names in &headers {
            for name in names.iter().filter(|n| matches(pattern, n) && **n != request.x) {
                matched = true;
                if !chosen.contains(name) {
                    chosen.push(name.clone());
                }
            }
        }
        if !matched {
            return Err(ScopeError::NoColumn {
                pattern: pattern.clone(),
                file: files[0].path.clone(),
                available: headers[0].clone(),
            });
        }
    }
    let mut traces = Vec::new();
    for (input, (file, names)) in files.iter().zip(&headers).enumerate() {
        let Some(x_index) = names.iter().position(|n| *n == request.x) else {
            return Err(ScopeError::NoXColumn { x: request.x.clone(), file: file.path.clone() });
        };
        let here: Vec<(usize, &String)> =
            chosen.iter().filter_map(|c| Some((names.iter().position(|n| n == c)?, c))).collect();
        let mut wanted = vec![x_index];
        wanted.extend(here.iter().map(|(j, _)| *j));
        let mut columns = file.read(&wanted).map_err(ScopeError::Read)?.into_iter();
        let x = columns.next().unwrap_or_default();
        for ((_, name), y) in here.iter().zip(columns) {
            let (x, y) = within(&x, y, (from, to));
            traces.push(Trace { input, name: (*name).clone(), x, y });
        }
    }
    if traces.iter().all(|t| t.x.is_empty()) {
        let range = match (request.from, request.to) {
            (None, None) => String::new(),
            _ => format!(" with {} from {from} to {to}", request.x),
        };
        return Err(ScopeError::Empty(format!(
            "{} holds no rows{range}",
            files.iter().map(|f| f.path.display().to_string()).collect::<Vec<_>>().join(", ")
        )));
    }
    let labels = input_labels(&request.inputs);
    Ok(draw(request, &labels, &traces))
}

/// The rows with x inside `lo ..= hi` (either end infinite where the range has none).
fn within(x: &[f64], y: Vec<f64>, (lo, hi): (f64, f64)) -> (Vec<f64>, Vec<f64>) {
    if lo == f64::NEG_INFINITY && hi == f64::INFINITY {
        return (x.to_vec(), y);
    }
    x.iter().zip(y).filter(|(x, _)| (lo..=hi).contains(*x)).map(|(x, y)| (*x, y)).unzip()
}

/// What a column holds, from its name: (label, unit), or the name itself and no unit.
fn describe(name: &str) -> (String, Option<&'static str>) {
    let mut points: Vec<RecordedPoint> = Vec::new();
    match Column::parse(name, &mut points) {
        Column::Vehicle(q) => (q.label().to_string(), Some(q.unit())),
        Column::Point { quantity, .. } => {
            // A revolute joint's coordinate is in rad; the name does not say which joint it is.
            let unit = match quantity {
                maglev_sim::Quantity::JointCoordinate | maglev_sim::Quantity::JointRate => None,
                q => Some(q.unit()),
            };
            (quantity.label().to_string(), unit)
        }
        Column::Other(_) => (name.to_string(), None),
    }
}

/// The SI prefix that shows values of magnitude up to `largest` as 1 .. 999: (factor, prefix).
pub(crate) fn prefix(largest: f64, unit: Option<&str>) -> (f64, &'static str) {
    if matches!(unit, None | Some("-")) || !(largest.is_finite() && largest > 0.0) {
        return (1.0, "");
    }
    const PREFIXES: [(f64, &str); 5] =
        [(1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ")];
    // A value a hair below a power of a thousand (0.99999 m/s) reads as 1 m/s, not 999.99 mm/s.
    let largest = largest * (1.0 + 1e-3);
    PREFIXES.iter().copied().find(|(factor, _)| largest >= *factor).unwrap_or((1e-6, "µ"))
}

/// The largest magnitude of the finite values (0 if none).
pub(crate) fn largest(values: impl Iterator<Item = f64>) -> f64 {
    values.filter(|v| v.is_finite()).fold(0.0, |m, v| m.max(v.abs()))
}

/// An axis label: `air gap [mm]`, or the text alone without a unit.
fn axis_label(text: &str, unit: Option<&str>, prefix: &str) -> String {
    match unit {
        Some(unit) if unit != "-" => format!("{text} [{prefix}{unit}]"),
        _ => text.to_string(),
    }
}

fn draw(request: &ScopeRequest, labels: &[String], traces: &[Trace]) -> ScopeFigure {
    // Panels: groups of trace indices, in the order the columns were chosen.
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, trace) in traces.iter().enumerate() {
        let (_, unit) = describe(&trace.name);
        let key = match request.layout {
            Layout::ByUnit => unit.map_or(trace.name.clone(), |u| format!("[{u}]")),
            Layout::PerColumn => trace.name.clone(),
            Layout::Overlay => String::new(),
        };
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, members)) => members.push(i),
            None => groups.push((key, vec![i])),
        }
    }
    let (x_label, x_unit) = describe(&request.x);
    let x_largest = largest(traces.iter().flat_map(|t| t.x.iter().copied()));
    // Time stays in seconds (a scope's time axis); other x columns get a prefix too.
    let (x_factor, x_prefix) =
        if request.x == "time" { (1.0, "") } else { prefix(x_largest, x_unit) };
    let several_inputs = labels.len() > 1;
    let mut panels = Vec::new();
    for (_, members) in &groups {
        let names: Vec<&str> = {
            let mut n: Vec<&str> = Vec::new();
            for &i in members {
                if !n.contains(&traces[i].name.as_str()) {
                    n.push(&traces[i].name);
                }
            }
            n
        };
        let descriptions: Vec<(String, Option<&str>)> = names.iter().map(|n| describe(n)).collect();
        let unit = descriptions[0].1.filter(|u| descriptions.iter().all(|d| d.1 == Some(u)));
        let (factor, prefix) =
            prefix(largest(members.iter().flat_map(|&i| traces[i].y.iter().copied())), unit);
        let same_label = descriptions.iter().all(|d| d.0 == descriptions[0].0);
        let (title, text) = match (names.len(), same_label) {
            (1, _) => (names[0].to_string(), descriptions[0].0.clone()),
            (_, true) => (descriptions[0].0.clone(), descriptions[0].0.clone()),
            _ => (names.join(", "), String::from("value")),
        };
        let title =
            if request.x == "time" { title } else { format!("{title} against {}", request.x) };
        let mut figure = Figure::new(
            title,
            axis_label(&x_label, x_unit, x_prefix),
            axis_label(&text, unit, prefix),
        );
        // An end given is the axis's end; the other is the data's.
        if request.from.is_some() || request.to.is_some() {
            let xs = || traces.iter().flat_map(|t| t.x.iter().copied()).filter(|v| v.is_finite());
            let lo = request.from.unwrap_or_else(|| xs().fold(f64::INFINITY, f64::min));
            let hi = request.to.unwrap_or_else(|| xs().fold(f64::NEG_INFINITY, f64::max));
            if lo.is_finite() && hi.is_finite() && lo < hi {
                figure = figure.with_x_range(lo / x_factor, hi / x_factor);
            }
        }
        for &i in members {
            let trace = &traces[i];
            let column = names.iter().position(|n| *n == trace.name).unwrap_or(0);
            // Colour tells the columns apart where there are several, else the inputs; line
            // style tells the inputs apart where colour is taken.
            let (color, line) = if names.len() > 1 {
                (Color::palette(column), LINE_STYLES[trace.input % LINE_STYLES.len()])
            } else {
                (Color::palette(trace.input), LineStyle::Solid)
            };
            let label = match (several_inputs, names.len() > 1) {
                (true, true) => format!("{}: {}", labels[trace.input], trace.name),
                (true, false) => labels[trace.input].clone(),
                (false, _) => trace.name.clone(),
            };
            let x = trace.x.iter().map(|v| v / x_factor).collect();
            let y = trace.y.iter().map(|v| v / factor).collect();
            figure.push(Series::new(label, x, y, Style { line, ..Style::solid(color) }));
        }
        panels.push(figure);
    }
    let title = request.title.clone().unwrap_or_else(|| labels.join(", "));
    if panels.len() == 1 {
        let mut figure = panels.pop().unwrap_or_else(|| Figure::new("", "", ""));
        if request.title.is_some() || several_inputs {
            figure.title = title;
        }
        return ScopeFigure::One(figure.with_size(800.0, 480.0));
    }
    let mut grid = FigureGrid::new(title, 1);
    grid.panel_width = 800.0;
    grid.panel_height = 300.0;
    for panel in panels {
        grid.push(panel);
    }
    ScopeFigure::Grid(grid)
}

const LINE_STYLES: [LineStyle; 4] =
    [LineStyle::Solid, LineStyle::Dashed, LineStyle::DashDotted, LineStyle::Dotted];

/// Short names of the inputs: the run directory's name (or the file's, without
/// `timeseries.csv`), made longer where two would be the same.
fn input_labels(inputs: &[PathBuf]) -> Vec<String> {
    let short = |p: &Path| {
        let p = if p.file_name().is_some_and(|n| n == "timeseries.csv") {
            p.parent().unwrap_or(p)
        } else {
            p
        };
        p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
    };
    let labels: Vec<String> = inputs.iter().map(|p| short(p)).collect();
    let distinct = labels.iter().enumerate().all(|(i, l)| !labels[..i].contains(l));
    if distinct {
        labels
    } else {
        inputs.iter().map(|p| p.display().to_string()).collect()
    }
}

/// Names close to `pattern` (for a misspelt column), at most five.
fn near_names(pattern: &str, available: &[String]) -> Vec<String> {
    let mut scored: Vec<(f64, &String)> = available
        .iter()
        .map(|n| (strsim::jaro_winkler(pattern, n), n))
        .filter(|(score, _)| *score > 0.85)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored.into_iter().take(5).map(|(_, n)| format!("`{n}`")).collect()
}

/// The first columns of a list, for a message.
fn summary(available: &[String]) -> String {
    let shown: Vec<&str> = available.iter().take(12).map(String::as_str).collect();
    if available.len() > shown.len() {
        format!("{}, ... ({} in all)", shown.join(", "), available.len())
    } else {
        shown.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_star_matches_any_text() {
        assert!(matches("air_gap.*", "air_gap.magnet_front_left"));
        assert!(matches("*.magnet_front_left", "voltage.magnet_front_left"));
        assert!(matches("*front*", "air_gap.magnet_front_left"));
        assert!(matches("time", "time"));
        assert!(!matches("air_gap.*", "lateral_offset.magnet_front_left"));
        assert!(!matches("a*a", "a"));
        assert!(!matches("time", "times"));
    }

    #[test]
    fn values_are_shown_with_the_prefix_that_reads_as_one_to_a_thousand() {
        assert_eq!(prefix(0.0042, Some("m")), (1e-3, "m"));
        assert_eq!(prefix(2400.0, Some("N")), (1e3, "k"));
        assert_eq!(prefix(12.0, Some("V")), (1.0, ""));
        assert_eq!(prefix(0.99999, Some("m/s")), (1.0, ""));
        assert_eq!(prefix(0.99, Some("m/s")), (1e-3, "m"));
        assert_eq!(prefix(3e-7, Some("m")), (1e-6, "µ"));
        assert_eq!(prefix(0.004, Some("-")), (1.0, ""));
        assert_eq!(prefix(0.004, None), (1.0, ""));
    }
}
