//! The figures of a design study's results (`maglev study` writes them beside `results.csv`):
//! the smallest margin to the stops against the parameters, with the limit marked and every run
//! coloured by whether it kept the limits.
//!
//! - A grid over one parameter: `margin.svg` (and `.png`), the margin against it.
//! - A grid over two: `margin.svg`, a heat map over both, each cell labelled with its margin in
//!   mm and outlined in black where the run broke the limits (grey: no margin, the run was
//!   invalid or never levitated).
//! - Otherwise (a sampling design, a grid over three or more): `margin.svg`, the margin against
//!   each parameter in a panel of its own, and for two parameters or more `draws.svg`, a scatter
//!   of the first two parameters' draws.
//! - For every metric the study file's `figures` name: `METRIC.svg`, the metric against the
//!   first parameter, one line per combination of the other parameters' values (a grid; a
//!   sampling design's runs are dots), the runs outside the limits ringed in black, and, where
//!   the figure names a `marks` column, a dashed vertical at each line's value of it (a span's
//!   critical speed, say).

use std::io;
use std::path::{Path, PathBuf};

use crate::{Cell, Color, Figure, FigureGrid, Legend, LineStyle, RectMark, Series, Style};

/// What the figures need to know of the study.
#[derive(Debug, Clone)]
pub struct StudyFigureSpec {
    /// The parameters' columns in the results, in the study's order.
    pub parameters: Vec<String>,
    /// True for a grid design (every combination), false for a sampling one.
    pub grid: bool,
    /// The study's `limits.min_gap_margin` \[m\], if it has one.
    pub min_gap_margin: Option<f64>,
    /// The metrics to draw against the first parameter (a study file's `figures`).
    pub metrics: Vec<MetricFigure>,
}

/// A figure of one metric against a study's first parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricFigure {
    /// The metric's column in the results, e.g. `span_amplification`.
    pub metric: String,
    /// A column whose values are marked on the x axis, a dashed vertical per line in its
    /// colour, e.g. `span_critical_speed` against a speed.
    pub marks: Option<String>,
}

/// The rows of `results.csv` the figures draw: the parameters' values, the margin \[m\] (NaN
/// where empty) and whether the run kept the limits.
struct Rows {
    parameters: Vec<Vec<f64>>,
    margin: Vec<f64>,
    within: Vec<bool>,
    /// The columns the metric figures draw, by name.
    metrics: std::collections::HashMap<String, Vec<f64>>,
}

fn read_rows(results: &Path, spec: &StudyFigureSpec) -> io::Result<Rows> {
    let bad = |reason: String| {
        io::Error::new(io::ErrorKind::InvalidData, format!("{}: {reason}", results.display()))
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_path(results)
        .map_err(|e| bad(e.to_string()))?;
    let header = reader.headers().map_err(|e| bad(e.to_string()))?.clone();
    let index = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| bad(format!("no column `{name}`")))
    };
    let columns: Vec<usize> =
        spec.parameters.iter().map(|p| index(p)).collect::<io::Result<_>>()?;
    let (margin_at, within_at) = (index("min_margin")?, index("within_limits")?);
    let mut wanted: Vec<&str> = Vec::new();
    for figure in &spec.metrics {
        wanted.extend(std::iter::once(figure.metric.as_str()).chain(figure.marks.as_deref()));
    }
    wanted.sort_unstable();
    wanted.dedup();
    let metric_columns: Vec<(&str, usize)> =
        wanted.iter().map(|&name| index(name).map(|j| (name, j))).collect::<io::Result<_>>()?;
    let number = |text: &str| if text.is_empty() { Ok(f64::NAN) } else { text.parse::<f64>() };
    let mut rows = Rows {
        parameters: vec![Vec::new(); columns.len()],
        margin: Vec::new(),
        within: Vec::new(),
        metrics: metric_columns.iter().map(|(name, _)| (name.to_string(), Vec::new())).collect(),
    };
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(e.to_string()))?;
        let field = |j: usize| record.get(j).unwrap_or_default();
        for ((values, &j), name) in rows.parameters.iter_mut().zip(&columns).zip(&spec.parameters) {
            let value = number(field(j)).map_err(|_| {
                bad(format!("line {}: column `{name}`: not a number: {:?}", row + 2, field(j)))
            })?;
            values.push(value);
        }
        rows.margin.push(number(field(margin_at)).unwrap_or(f64::NAN));
        rows.within.push(field(within_at) == "true");
        for &(name, j) in &metric_columns {
            // An empty cell is a metric that does not apply to the run (NaN).
            let value = number(field(j)).map_err(|_| {
                bad(format!("line {}: column `{name}`: not a number: {:?}", row + 2, field(j)))
            })?;
            rows.metrics.get_mut(name).expect("each wanted column has a list").push(value);
        }
    }
    Ok(rows)
}

const PASS: Color = Color::GREEN;
/// The lines of a metric's figure: the palette without red, which would read as a failure.
const LINES: [Color; 5] = [Color::BLUE, Color::GREEN, Color::ORANGE, Color::PURPLE, Color::BROWN];
const FAIL: Color = Color::RED;

/// Writes the figures of `results` (a study's `results.csv`) into `out_dir`; returns the files.
pub fn study_figures(
    results: &Path,
    out_dir: &Path,
    spec: &StudyFigureSpec,
) -> io::Result<Vec<PathBuf>> {
    let rows = read_rows(results, spec)?;
    let mut written = Vec::new();
    let mut write = |name: &str, svg: String, png: Vec<u8>| -> io::Result<()> {
        for (file, bytes) in
            [(format!("{name}.svg"), svg.into_bytes()), (format!("{name}.png"), png)]
        {
            let path = out_dir.join(file);
            std::fs::write(&path, bytes)?;
            written.push(path);
        }
        Ok(())
    };
    if rows.margin.is_empty() || spec.parameters.is_empty() {
        return Ok(written);
    }
    match (spec.grid, spec.parameters.len()) {
        (true, 1) => {
            let figure = margin_against(&rows, spec, 0).with_size(800.0, 480.0);
            write("margin", figure.to_svg(), figure.to_png())?;
        }
        (true, 2) => {
            let figure = heat_map(&rows, spec);
            write("margin", figure.to_svg(), figure.to_png())?;
        }
        _ => {
            let mut grid = FigureGrid::new("Smallest margin to the stops, run by run", 1);
            grid.panel_width = 800.0;
            grid.panel_height = 300.0;
            for k in 0..spec.parameters.len() {
                grid.push(margin_against(&rows, spec, k));
            }
            write("margin", grid.to_svg(), grid.to_png())?;
            if spec.parameters.len() >= 2 {
                let figure = draws(&rows, spec).with_size(640.0, 560.0);
                write("draws", figure.to_svg(), figure.to_png())?;
            }
        }
    }
    for wanted in &spec.metrics {
        let figure = metric_against(&rows, spec, wanted).with_size(900.0, 520.0);
        write(&figure_file_stem(&wanted.metric), figure.to_svg(), figure.to_png())?;
    }
    Ok(written)
}

/// The margin \[mm\] against parameter `k`, the runs inside and outside the limits in two
/// colours, the limit dashed.
fn margin_against(rows: &Rows, spec: &StudyFigureSpec, k: usize) -> Figure {
    let x = &rows.parameters[k];
    let mm: Vec<f64> = rows.margin.iter().map(|m| m * 1e3).collect();
    let mut figure = Figure::new(
        format!("Smallest margin to the stops against {}", spec.parameters[k]),
        spec.parameters[k].clone(),
        "smallest margin [mm]",
    );
    if spec.grid && spec.parameters.len() == 1 {
        figure.push(Series::new(
            "",
            x.clone(),
            mm.clone(),
            Style::solid(Color::GREY).with_width(1.0),
        ));
    }
    let pick = |want: bool| -> (Vec<f64>, Vec<f64>) {
        x.iter()
            .zip(&mm)
            .zip(&rows.within)
            .filter(|(_, w)| **w == want)
            .map(|((x, y), _)| (*x, *y))
            .unzip()
    };
    let (px, py) = pick(true);
    let (fx, fy) = pick(false);
    let dots =
        |color: Color| Style { line: LineStyle::Markers, ..Style::solid(color).with_width(3.0) };
    figure.push(Series::new("within the limits", px, py, dots(PASS)));
    figure.push(Series::new("outside the limits", fx, fy, dots(FAIL)));
    if let Some(limit) = spec.min_gap_margin {
        let (lo, hi) = x
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        if lo <= hi {
            figure.push(Series::new(
                format!("limit {} mm", limit * 1e3),
                vec![lo, hi],
                vec![limit * 1e3; 2],
                Style::dashed(Color::BLACK),
            ));
        }
    }
    figure.legend = Legend::Auto;
    figure
}

/// The file name (without extension) of a metric's figure: the column's name with anything but
/// letters, digits, `_`, `-` and `.` made `_` (a parameter named by its path, `/start/speed`,
/// is `_start_speed`), so that it stays in the results directory.
pub fn figure_file_stem(column: &str) -> String {
    let stem: String = column
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') { c } else { '_' })
        .collect();
    if stem.starts_with('.') {
        format!("_{stem}")
    } else {
        stem
    }
}

/// A metric against the first parameter (module documentation).
fn metric_against(rows: &Rows, spec: &StudyFigureSpec, wanted: &MetricFigure) -> Figure {
    let x = &rows.parameters[0];
    let y = &rows.metrics[&wanted.metric];
    let marks = wanted.marks.as_ref().map(|m| &rows.metrics[m]);
    // The lines: the runs alike in every parameter but the first, in order of first
    // appearance (a sampling design's runs are alike in none: one set of dots).
    let mut lines: Vec<(Vec<u64>, Vec<usize>)> = Vec::new();
    for i in 0..x.len() {
        let key: Vec<u64> = if spec.grid {
            rows.parameters[1..].iter().map(|p| p[i].to_bits()).collect()
        } else {
            Vec::new()
        };
        match lines.iter_mut().find(|(k, _)| *k == key) {
            Some((_, runs)) => runs.push(i),
            None => lines.push((key, vec![i])),
        }
    }
    let finite = |v: &mut dyn Iterator<Item = f64>| {
        v.filter(|v| v.is_finite()).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)))
    };
    let (x_lo, x_hi) = finite(&mut x.iter().copied());
    let (y_lo, y_hi) = finite(&mut y.iter().copied());
    let mut title = format!("{} against {}", wanted.metric, spec.parameters[0]);
    // A metric's axis names its unit; a column that is not a metric (a parameter) has none.
    let y_label = match maglev_sim::RunMetrics::unit(&wanted.metric) {
        Some(unit) => format!("{} [{unit}]", wanted.metric),
        None => wanted.metric.clone(),
    };
    let mut figure = Figure::new(String::new(), spec.parameters[0].clone(), y_label);
    if x_lo > x_hi || y_lo > y_hi {
        figure.title = format!("{title}: no run has a value");
        return figure;
    }
    // A mark a little beyond the runs widens the axis to show it; one far beyond is named in
    // the title instead (it would squeeze the runs into a corner).
    // The runs' spread in x, or for runs all at one x a tenth of it (at least 1), so that
    // the axis and the marks' reach do not collapse to a point.
    let spread = if x_hi > x_lo { x_hi - x_lo } else { (0.1 * x_hi.abs()).max(1.0) };
    let reach = 0.5 * spread;
    let (mut axis_lo, mut axis_hi) = (x_lo, x_hi);
    let mut beyond: Vec<String> = Vec::new();
    // A twentieth of the values' spread about them; for values all alike, of their size (or 1
    // for zeros).
    let pad = if y_hi > y_lo {
        0.05 * (y_hi - y_lo)
    } else if y_hi != 0.0 {
        0.05 * y_hi.abs()
    } else {
        1.0
    };
    let (y_axis_lo, y_axis_hi) = (y_lo - pad, y_hi + pad);
    for (line, (key, runs)) in lines.iter().enumerate() {
        let color = LINES[line % LINES.len()];
        let label = spec.parameters[1..]
            .iter()
            .zip(key)
            .map(|(name, bits)| format!("{name} = {}", short(f64::from_bits(*bits))))
            .collect::<Vec<_>>()
            .join(", ");
        let mut points: Vec<(f64, f64)> = runs.iter().map(|&i| (x[i], y[i])).collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let dots = Style { line: LineStyle::Markers, ..Style::solid(color).with_width(3.0) };
        if spec.grid {
            figure.push(Series::from_points(label.clone(), &points, Style::solid(color)));
            figure.push(Series::from_points("", &points, dots));
        } else {
            figure.push(Series::from_points(label.clone(), &points, dots));
        }
        let Some(marks) = marks else { continue };
        let mut at: Vec<f64> = runs.iter().map(|&i| marks[i]).filter(|v| v.is_finite()).collect();
        at.sort_by(f64::total_cmp);
        at.dedup();
        for v in at {
            let name = wanted.marks.as_deref().unwrap_or_default();
            if v < x_lo - reach || v > x_hi + reach {
                let of = if label.is_empty() { String::new() } else { format!(" ({label})") };
                beyond.push(format!("{name} {}{of}", short(v)));
                continue;
            }
            (axis_lo, axis_hi) = (axis_lo.min(v), axis_hi.max(v));
            figure.push(
                Series::new(
                    format!("{name} {}", short(v)),
                    vec![v, v],
                    vec![y_axis_lo, y_axis_hi],
                    Style::dashed(color),
                )
                .with_autoscale(false),
            );
        }
    }
    let (fx, fy): (Vec<f64>, Vec<f64>) =
        (0..x.len()).filter(|&i| !rows.within[i]).map(|i| (x[i], y[i])).unzip();
    if !fx.is_empty() {
        // A larger black dot under the line's own: a black ring round the run.
        let ring = Style { line: LineStyle::Markers, ..Style::solid(Color::BLACK).with_width(5.5) };
        figure.series.insert(0, Series::new("outside the limits", fx, fy, ring));
    }
    if !beyond.is_empty() {
        title = format!("{title} (beyond the axis: {})", beyond.join("; "));
    }
    figure.title = title;
    let x_pad = 0.03 * (axis_hi - axis_lo).max(spread);
    figure.with_x_range(axis_lo - x_pad, axis_hi + x_pad).with_y_range(y_axis_lo, y_axis_hi)
}

/// A number as a legend or title shows it: four significant digits, in exponent form when large
/// or small, without trailing zeros (`4.6e5`, `141.4`, `0.0025`).
fn short(v: f64) -> String {
    let trim = |text: &str| -> String {
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            text.to_string()
        }
    };
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
        let text = format!("{v:.3e}");
        let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
        format!("{}e{exponent}", trim(mantissa))
    } else {
        let decimals = (3 - v.abs().max(1e-3).log10().floor() as i32).max(0) as usize;
        trim(&format!("{v:.decimals$}"))
    }
}

/// The first two parameters' draws, inside and outside the limits.
fn draws(rows: &Rows, spec: &StudyFigureSpec) -> Figure {
    let mut figure =
        Figure::new("The runs' draws", spec.parameters[0].clone(), spec.parameters[1].clone());
    for (want, label, color) in
        [(true, "within the limits", PASS), (false, "outside the limits", FAIL)]
    {
        let (x, y): (Vec<f64>, Vec<f64>) = (0..rows.margin.len())
            .filter(|&i| rows.within[i] == want)
            .map(|i| (rows.parameters[0][i], rows.parameters[1][i]))
            .unzip();
        let style = Style { line: LineStyle::Markers, ..Style::solid(color).with_width(2.0) };
        figure.push(Series::new(label, x, y, style));
    }
    figure
}

/// A grid's two parameters as a heat map of the margin (module documentation).
fn heat_map(rows: &Rows, spec: &StudyFigureSpec) -> Figure {
    let distinct = |values: &[f64]| {
        let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (xs, ys) = (distinct(&rows.parameters[0]), distinct(&rows.parameters[1]));
    // Each value's cell reaches halfway to its neighbours (a lone value: +-0.5).
    let edges = |v: &[f64], i: usize| {
        let half_left = if i > 0 {
            0.5 * (v[i] - v[i - 1])
        } else if v.len() > 1 {
            0.5 * (v[1] - v[0])
        } else {
            0.5
        };
        let half_right = if i + 1 < v.len() { 0.5 * (v[i + 1] - v[i]) } else { half_left };
        (v[i] - half_left, v[i] + half_right)
    };
    let finite: Vec<f64> = rows.margin.iter().copied().filter(|m| m.is_finite()).collect();
    let (lo, hi) = finite.iter().fold((f64::MAX, f64::MIN), |(a, b), &m| (a.min(m), b.max(m)));
    let title = if lo <= hi {
        format!(
            "Smallest margin to the stops [mm] (from {:.2}, dark, to {:.2}, light; outlined: outside the limits)",
            lo * 1e3,
            hi * 1e3
        )
    } else {
        "Smallest margin to the stops: no run has one (grey: invalid or never levitated)"
            .to_string()
    };
    let mut figure = Figure::new(title, spec.parameters[0].clone(), spec.parameters[1].clone())
        .with_size(900.0, 520.0);
    for i in 0..rows.margin.len() {
        let (x, y) = (rows.parameters[0][i], rows.parameters[1][i]);
        let (Some(ix), Some(iy)) =
            (xs.iter().position(|v| *v == x), ys.iter().position(|v| *v == y))
        else {
            continue;
        };
        let (x_range, y_range) = (edges(&xs, ix), edges(&ys, iy));
        let margin = rows.margin[i];
        let (color, label) = if margin.is_finite() {
            let t = if hi > lo { (margin - lo) / (hi - lo) } else { 0.5 };
            (sequential(t), format!("{:.2}", margin * 1e3))
        } else {
            (Color::LIGHT_GREY, "-".to_string())
        };
        figure.cells.push(Cell { x_range, y_range, color, label });
        if !rows.within[i] {
            figure.rects.push(RectMark {
                label: String::new(),
                x_range,
                y_range,
                style: Style::solid(Color::BLACK).with_width(2.0),
            });
        }
    }
    if let (Some(first), Some(last)) = (xs.first(), xs.last()) {
        figure =
            figure.with_x_range(edges(&xs, 0).0.min(*first), edges(&xs, xs.len() - 1).1.max(*last));
    }
    if let (Some(first), Some(last)) = (ys.first(), ys.last()) {
        figure =
            figure.with_y_range(edges(&ys, 0).0.min(*first), edges(&ys, ys.len() - 1).1.max(*last));
    }
    figure
}

/// A sequential colour map from dark blue-violet (t = 0) through teal to yellow (t = 1), after
/// viridis, so that a margin's colour reads by lightness alone.
fn sequential(t: f64) -> Color {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let scaled = t * (STOPS.len() - 1) as f64;
    let k = (scaled.floor() as usize).min(STOPS.len() - 2);
    let f = scaled - k as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round().clamp(0.0, 255.0) as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    Color::rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
