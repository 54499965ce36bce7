//! Deterministic plotting: line figures written as SVG files and, from the same layout, as PNG
//! files, for the paper's result figures (section IV, Figs. 10-17) and any other time series of
//! a run.
//!
//! The drawing is done by [plotters](https://docs.rs/plotters) (its SVG backend, and its bitmap
//! backend whose pixels the `image` crate encodes as PNG). All texts use DejaVu Sans, embedded
//! in the crate and registered with plotters at first use; no system font is looked up. No time
//! stamps or random ids are written and maps are never iterated, so the same input gives
//! byte-identical files on every run.
//!
//! # Building a figure
//! ```
//! use maglev_report::{Figure, Series, Style, Color};
//! let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.05).collect();
//! let gap: Vec<f64> = t.iter().map(|t| 2.5 + 0.1 * (3.0 * t).sin()).collect();
//! let fig = Figure::new("Air gap, front left", "time [s]", "air gap [mm]")
//!     .with_series(Series::new("front left", t, gap, Style::solid(Color::BLUE)))
//!     .with_x_range(1.0, 4.0); // y range: automatic, from the data inside 1 s .. 4 s
//! let svg = fig.to_svg();
//! assert!(svg.starts_with("<svg"));
//! ```
//! [`Figure::write_svg`] writes the file. A [`FigureGrid`] puts several figures (panels) into
//! one file, e.g. the four air gaps as a 2x2 panel.
//!
//! # What a figure does with its data
//! - Ranges: a fixed range ([`Figure::x_range`], [`Figure::y_range`]) is used as given; an
//!   automatic one covers the finite data of the series with [`Series::autoscale`] set (if the
//!   other axis is fixed, only the points inside that range count), widened to whole multiples of
//!   a 1-2-5 tick step ([`nice_range`]). A constant series gets a range of +-10 % around its
//!   value (+-1 around 0); no data at all gives (0, 1).
//! - Equal aspect ([`Figure::equal_aspect`], for paths in the x-y plane): one data unit has the
//!   same length on both axes; the axis with the smaller scale is widened about its centre.
//! - Ticks: 1, 2 or 5 times a power of ten ([`nice_ticks`]), about one per 80 px in x and
//!   one per 50 px in y, labelled with as many decimals as the step needs ([`format_tick`]).
//! - Lines: a non-finite x or y (NaN, infinity) breaks a series' line; the pieces are clipped to
//!   the plot area, and pieces whose x never decreases (time series) are thinned to at most four
//!   points per pixel column, the first, lowest, highest and last ([`downsample_min_max`]), so
//!   that peaks survive; other pieces (paths) drop points closer than half a pixel to the last
//!   kept one. A solid piece is one SVG `polyline`; dashed, dash-dotted and dotted lines are
//!   split into their dashes.
//! - Legend ([`Legend`]): by default shown when two or more series have labels, in the corner of
//!   the plot area that hides the fewest points.
//!
//! # The paper's figures
//! [`TimeSeries`](maglev_sim::TimeSeries) holds a run's time series with
//! typed columns (docs/formats.md); [`straight_ride_figures`] writes Figs. 10-15
//! (acceleration, velocity, the four air gaps and the zooms of the front-left and rear-left
//! gaps) plus [`magnet_figures`] (current linkage, voltage and lift force per magnet);
//! [`curve_ride_figures`] writes Figs. 16-17 (path of the mass centre and of the front-left
//! working point between the guideway limits, close-ups) plus yaw, lateral offsets and air gaps.
//! [`guideway_polylines`] and [`default_closeups`] give their guideway inputs.
use std::io;
use std::path::Path;

mod draw;
mod guideway;
mod paper;
mod suspension;

pub use guideway::{line_figure, line_figures, rail_deflection_figures};
pub use paper::{
    curve_ride_figures, curve_ride_figures_with, default_closeups, guideway_polylines,
    magnet_figures, multibody_figures, straight_ride_figures, straight_ride_figures_with, CloseUp,
    CurveRideOptions, Focus, Polyline, StraightRideOptions,
};
pub use suspension::{suspension_figures, MeasureError, RideMeasures};

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Color {
    /// Red, 0-255.
    pub r: u8,
    /// Green, 0-255.
    pub g: u8,
    /// Blue, 0-255.
    pub b: u8,
}

impl Color {
    /// A colour from its components.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color { r, g, b }
    }
    /// Black.
    pub const BLACK: Color = Color::rgb(0, 0, 0);
    /// White.
    pub const WHITE: Color = Color::rgb(255, 255, 255);
    /// Mid grey (frames of legends, close-up rectangles).
    pub const GREY: Color = Color::rgb(128, 128, 128);
    /// Light grey (grid lines).
    pub const LIGHT_GREY: Color = Color::rgb(221, 221, 221);
    /// Blue.
    pub const BLUE: Color = Color::rgb(31, 119, 180);
    /// Red.
    pub const RED: Color = Color::rgb(214, 39, 40);
    /// Green.
    pub const GREEN: Color = Color::rgb(44, 160, 44);
    /// Orange.
    pub const ORANGE: Color = Color::rgb(255, 127, 14);
    /// Purple.
    pub const PURPLE: Color = Color::rgb(148, 103, 189);
    /// Brown.
    pub const BROWN: Color = Color::rgb(140, 86, 75);
    /// The default colour cycle: blue, red, green, orange, purple, brown.
    pub const PALETTE: [Color; 6] =
        [Color::BLUE, Color::RED, Color::GREEN, Color::ORANGE, Color::PURPLE, Color::BROWN];

    /// Colour `i` of [`Color::PALETTE`], cycling.
    pub fn palette(i: usize) -> Color {
        Color::PALETTE[i % Color::PALETTE.len()]
    }

    /// `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.r, self.g, self.b)
    }
}

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum LineStyle {
    /// A continuous line.
    #[default]
    Solid,
    /// Dashes (6 px on, 4 px off, scaled with the line width).
    Dashed,
    /// Dash-dot (the paper's centre line).
    DashDotted,
    /// Dots.
    Dotted,
    /// No line: a filled circle at each point, of twice the width in diameter (a scatter
    /// plot). Points closer than a pixel to one drawn already are not drawn again.
    Markers,
}

impl LineStyle {
    /// The on/off pattern in units of the line width (empty for solid lines).
    fn pattern(self) -> &'static [f64] {
        match self {
            LineStyle::Solid => &[],
            LineStyle::Dashed => &[4.0, 2.5],
            LineStyle::DashDotted => &[6.0, 2.0, 1.0, 2.0],
            LineStyle::Dotted => &[1.0, 1.5],
            LineStyle::Markers => &[],
        }
    }

    /// The dash pattern in pixels for a line of width `width`.
    fn dashes(self, width: f64) -> Vec<f64> {
        let w = width.max(1.0);
        self.pattern().iter().map(|p| p * w).collect()
    }
}

/// Colour, dash pattern and width of a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Line colour.
    pub color: Color,
    /// Dash pattern.
    pub line: LineStyle,
    /// Line width in pixels.
    pub width: f64,
}

impl Default for Style {
    /// A solid black line, 1.5 px wide.
    fn default() -> Style {
        Style { color: Color::BLACK, line: LineStyle::Solid, width: 1.5 }
    }
}

impl Style {
    /// A solid line, 1.5 px wide.
    pub fn solid(color: Color) -> Style {
        Style { color, ..Style::default() }
    }
    /// A dashed line, 1.5 px wide.
    pub fn dashed(color: Color) -> Style {
        Style { color, line: LineStyle::Dashed, ..Style::default() }
    }
    /// A dash-dotted line, 1.5 px wide.
    pub fn dash_dotted(color: Color) -> Style {
        Style { color, line: LineStyle::DashDotted, ..Style::default() }
    }
    /// A dotted line, 1.5 px wide.
    pub fn dotted(color: Color) -> Style {
        Style { color, line: LineStyle::Dotted, ..Style::default() }
    }
    /// The same style with another width \[px\].
    pub fn with_width(self, width: f64) -> Style {
        Style { width, ..self }
    }
}

/// One line of a figure: points (x\[i\], y\[i\]) joined in order. Extra values of the longer of
/// `x` and `y` are ignored; a non-finite x or y breaks the line.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text (an empty label keeps the series out of the legend).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// How the line is drawn.
    pub style: Style,
    /// Whether the series counts for automatic ranges (default true).
    pub autoscale: bool,
}

impl Series {
    /// A series from two columns.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, style: Style) -> Series {
        Series { label: label.into(), x, y, style, autoscale: true }
    }

    /// A series from points (x, y).
    pub fn from_points(label: impl Into<String>, points: &[(f64, f64)], style: Style) -> Series {
        let (x, y) = points.iter().copied().unzip();
        Series::new(label, x, y, style)
    }

    /// The same series, counting (`true`) or not counting for automatic ranges.
    pub fn with_autoscale(self, autoscale: bool) -> Series {
        Series { autoscale, ..self }
    }

    /// The points (x, y), as many as the shorter column has.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x.iter().copied().zip(self.y.iter().copied())
    }
}

/// A rectangle drawn in data coordinates, e.g. the outline of a close-up (paper Fig. 16).
#[derive(Debug, Clone, PartialEq)]
pub struct RectMark {
    /// Text written at its upper left corner (may be empty).
    pub label: String,
    /// Its extent in x.
    pub x_range: (f64, f64),
    /// Its extent in y.
    pub y_range: (f64, f64),
    /// Its outline.
    pub style: Style,
}

/// A filled rectangle in data coordinates with a text at its centre (drawn where it fits): a
/// cell of a heat map.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Its extent in x.
    pub x_range: (f64, f64),
    /// Its extent in y.
    pub y_range: (f64, f64),
    /// Its fill.
    pub color: Color,
    /// The text at its centre (may be empty).
    pub label: String,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legend {
    /// Shown if two or more series have labels, in the corner of the plot area that hides the
    /// fewest points (ties: top right, top left, bottom right, bottom left).
    #[default]
    Auto,
    /// Not shown.
    Hidden,
    /// Upper right corner of the plot area.
    TopRight,
    /// Upper left corner.
    TopLeft,
    /// Lower right corner.
    BottomRight,
    /// Lower left corner.
    BottomLeft,
}

/// A single plot: axes with ticks and labels, a title, lines, rectangles and a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title above the plot (may be empty).
    pub title: String,
    /// Label of the x axis, with units, e.g. `time [s]`.
    pub x_label: String,
    /// Label of the y axis, with units, e.g. `air gap [mm]`.
    pub y_label: String,
    /// The lines, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Fixed x range, or `None` for an automatic one (see the module documentation).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range, or `None` for an automatic one.
    pub y_range: Option<(f64, f64)>,
    /// One data unit is equally long on both axes (for paths in the x-y plane).
    pub equal_aspect: bool,
    /// Rectangles drawn over the lines.
    pub rects: Vec<RectMark>,
    /// Filled rectangles drawn under the lines (a heat map's cells).
    pub cells: Vec<Cell>,
    /// Where the legend goes.
    pub legend: Legend,
    /// Width of the image \[px\] when the figure is drawn alone (default 640).
    pub width: f64,
    /// Height of the image \[px\] when drawn alone (default 420).
    pub height: f64,
    /// The x values are common logarithms (log10) of the quantity on the axis (a Bode plot's
    /// frequency): the ticks are at whole decades, labelled with the quantity (0.1, 1, 10).
    pub log_x: bool,
}

impl Figure {
    /// An empty figure, 640 x 420 px, automatic ranges.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Figure {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            x_range: None,
            y_range: None,
            equal_aspect: false,
            rects: Vec::new(),
            cells: Vec::new(),
            legend: Legend::Auto,
            width: 640.0,
            height: 420.0,
            log_x: false,
        }
    }

    /// Adds a heat map's cell ([`Cell`]).
    pub fn with_cell(mut self, cell: Cell) -> Figure {
        self.cells.push(cell);
        self
    }

    /// x values as log10 of the quantity, ticks at decades ([`Figure::log_x`]).
    pub fn with_log_x(self, log_x: bool) -> Figure {
        Figure { log_x, ..self }
    }

    /// Adds a series.
    pub fn with_series(mut self, series: Series) -> Figure {
        self.series.push(series);
        self
    }

    /// Adds a series.
    pub fn push(&mut self, series: Series) {
        self.series.push(series);
    }

    /// Fixes the x range.
    pub fn with_x_range(self, lo: f64, hi: f64) -> Figure {
        Figure { x_range: Some((lo, hi)), ..self }
    }

    /// Fixes the y range.
    pub fn with_y_range(self, lo: f64, hi: f64) -> Figure {
        Figure { y_range: Some((lo, hi)), ..self }
    }

    /// Sets equal aspect (see [`Figure::equal_aspect`]).
    pub fn with_equal_aspect(self, equal_aspect: bool) -> Figure {
        Figure { equal_aspect, ..self }
    }

    /// Adds a rectangle.
    pub fn with_rect(mut self, rect: RectMark) -> Figure {
        self.rects.push(rect);
        self
    }

    /// Sets the legend position.
    pub fn with_legend(self, legend: Legend) -> Figure {
        Figure { legend, ..self }
    }

    /// Sets the image size \[px\] (at least 120 x 100).
    pub fn with_size(self, width: f64, height: f64) -> Figure {
        Figure { width, height, ..self }
    }

    /// The x and y ranges the figure is drawn with when drawn alone (after automatic ranging and
    /// equal aspect).
    pub fn resolved_ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (w, h) = draw::image_size(self.width, self.height);
        let layout = draw::layout(self, w, h);
        (layout.xr, layout.yr)
    }

    /// The plot area (left, top, width, height) \[px\] inside the image when drawn alone.
    pub fn plot_area(&self) -> (u32, u32, u32, u32) {
        let (w, h) = draw::image_size(self.width, self.height);
        draw::layout(self, w, h).plot
    }

    /// The figure as an SVG document.
    pub fn to_svg(&self) -> String {
        draw::svg(draw::image_size(self.width, self.height), draw::Drawing::Figure(self))
    }

    /// Writes [`Figure::to_svg`] to `path`.
    pub fn write_svg(&self, path: &Path) -> io::Result<()> {
        std::fs::write(path, self.to_svg())
    }

    /// The figure as a PNG image (8-bit RGB; the same layout as the SVG, texts in the embedded
    /// DejaVu Sans).
    pub fn to_png(&self) -> Vec<u8> {
        draw::png(draw::image_size(self.width, self.height), draw::Drawing::Figure(self))
    }

    /// Writes [`Figure::to_png`] to `path`.
    pub fn write_png(&self, path: &Path) -> io::Result<()> {
        std::fs::write(path, self.to_png())
    }
}

/// Several figures (panels) in one image, in rows of [`FigureGrid::columns`], filled row by row,
/// with a common title. The panels' own sizes are ignored: every panel is
/// [`FigureGrid::panel_width`] x [`FigureGrid::panel_height`].
#[derive(Debug, Clone, PartialEq)]
pub struct FigureGrid {
    /// Title above all panels (may be empty).
    pub title: String,
    /// Panels per row (0 counts as 1).
    pub columns: usize,
    /// The panels.
    pub panels: Vec<Figure>,
    /// Width of one panel \[px\] (default 480).
    pub panel_width: f64,
    /// Height of one panel \[px\] (default 320).
    pub panel_height: f64,
}

impl FigureGrid {
    /// An empty grid with `columns` panels per row, 480 x 320 px per panel.
    pub fn new(title: impl Into<String>, columns: usize) -> FigureGrid {
        FigureGrid {
            title: title.into(),
            columns,
            panels: Vec::new(),
            panel_width: 480.0,
            panel_height: 320.0,
        }
    }

    /// Adds a panel.
    pub fn with_panel(mut self, panel: Figure) -> FigureGrid {
        self.panels.push(panel);
        self
    }

    /// Adds a panel.
    pub fn push(&mut self, panel: Figure) {
        self.panels.push(panel);
    }

    /// The size of the image \[px\].
    pub fn size(&self) -> (u32, u32) {
        let cols = self.columns.max(1);
        let rows = self.panels.len().div_ceil(cols).max(1);
        let (pw, ph) = draw::image_size(self.panel_width, self.panel_height);
        let title_h = if self.title.is_empty() { 0 } else { draw::GRID_TITLE_H };
        (pw * cols as u32, title_h + ph * rows as u32)
    }

    /// The grid as an SVG document.
    pub fn to_svg(&self) -> String {
        draw::svg(self.size(), draw::Drawing::Grid(self))
    }

    /// Writes [`FigureGrid::to_svg`] to `path`.
    pub fn write_svg(&self, path: &Path) -> io::Result<()> {
        std::fs::write(path, self.to_svg())
    }

    /// The grid as a PNG image (see [`Figure::to_png`]).
    pub fn to_png(&self) -> Vec<u8> {
        draw::png(self.size(), draw::Drawing::Grid(self))
    }

    /// Writes [`FigureGrid::to_png`] to `path`.
    pub fn write_png(&self, path: &Path) -> io::Result<()> {
        std::fs::write(path, self.to_png())
    }
}

// ---------------------------------------------------------------------------------------------
// Ticks and ranges

/// A 1-2-5 step: `mantissa * 10^exponent` with mantissa 1, 2 or 5.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    /// 1, 2 or 5.
    pub mantissa: u8,
    /// Power of ten.
    pub exponent: i32,
}

impl Step {
    /// The smallest 1-2-5 step not below `raw` (> 0, finite; anything else gives 1).
    pub fn at_least(raw: f64) -> Step {
        if !(raw > 0.0 && raw.is_finite()) {
            return Step { mantissa: 1, exponent: 0 };
        }
        let mut exponent = raw.log10().floor() as i32;
        // Guard against log10 rounding: make 10^exponent <= raw < 10^(exponent+1).
        if pow10(exponent) > raw {
            exponent -= 1;
        } else if pow10(exponent + 1) <= raw {
            exponent += 1;
        }
        let f = raw / pow10(exponent);
        let mantissa = if f <= 1.0 + 1e-9 {
            1
        } else if f <= 2.0 + 1e-9 {
            2
        } else if f <= 5.0 + 1e-9 {
            5
        } else {
            exponent += 1;
            1
        };
        Step { mantissa, exponent }
    }

    /// The step's value.
    pub fn value(self) -> f64 {
        self.multiple(1)
    }

    /// `k` times the step, computed as the integer k * mantissa scaled by a power of ten (so that
    /// tick values are the doubles nearest to their decimal values).
    pub fn multiple(self, k: i64) -> f64 {
        let n = (k * self.mantissa as i64) as f64;
        if self.exponent >= 0 {
            n * pow10(self.exponent)
        } else {
            n / pow10(-self.exponent)
        }
    }
}

/// 10^e by exact multiplications (10^e is exact for 0 <= e <= 22) and one correctly rounded
/// division for e < 0: the same double on every platform (unlike `powi`, whose rounding is left
/// to the target).
fn pow10(e: i32) -> f64 {
    let mut p = 1.0f64;
    for _ in 0..e.unsigned_abs().min(400) {
        p *= 10.0;
    }
    if e < 0 {
        1.0 / p
    } else {
        p
    }
}

/// Euclidean length by `sqrt` (correctly rounded everywhere, unlike `hypot`).
pub(crate) fn dist(dx: f64, dy: f64) -> f64 {
    (dx * dx + dy * dy).sqrt()
}

/// The tick step for a span shown with about `target` ticks (at least 1).
pub fn tick_step(span: f64, target: usize) -> Step {
    Step::at_least(span / target.max(1) as f64)
}

/// Ticks at whole multiples of a 1-2-5 step inside \[lo, hi\] (a tolerance of 1e-9 steps
/// keeps ticks on the ends), about `target` of them. Empty for a non-finite or empty range.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    ticks_with_step(lo, hi, target).1
}

fn ticks_with_step(lo: f64, hi: f64, target: usize) -> (Step, Vec<f64>) {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let step = tick_step(hi - lo, target);
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return (step, Vec::new());
    }
    let s = step.value();
    let k0 = (lo / s - 1e-9).ceil();
    let k1 = (hi / s + 1e-9).floor();
    if !(k0.is_finite() && k1.is_finite()) || k1 - k0 > 1000.0 || k0.abs() > 1e15 {
        return (step, Vec::new());
    }
    let ticks = (k0 as i64..=k1 as i64).map(|k| step.multiple(k)).collect();
    (step, ticks)
}

/// An automatic axis: a range widened to whole multiples of a 1-2-5 step, and its ticks (the
/// first and the last tick are the ends of the range).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The widened range.
    pub range: (f64, f64),
    /// The tick step.
    pub step: Step,
    /// The ticks, `range.0` to `range.1` in steps of `step`.
    pub ticks: Vec<f64>,
}

/// The automatic axis for data in \[lo, hi\] with about `target` ticks: the range widened to
/// whole multiples of the 1-2-5 step for its span ([`tick_step`]); if the widened span calls
/// for a larger step, it is widened again with that one (the step never shrinks, so this ends).
/// Degenerate ranges are widened first: a constant value v to v +- 10 % (+-1 for 0); a
/// non-finite range gives (0, 1).
pub fn nice_axis(lo: f64, hi: f64, target: usize) -> Axis {
    let (lo, hi) = sane_range(lo, hi);
    let mut step = tick_step(hi - lo, target);
    let mut range = (lo, hi);
    for _ in 0..16 {
        let s = step.value();
        let k0 = (lo / s + 1e-9).floor();
        let k1 = (hi / s - 1e-9).ceil();
        if !(k0.is_finite() && k1.is_finite()) || k0.abs() > 1e15 || k1.abs() > 1e15 {
            let ticks = ticks_with_step(lo, hi, target).1;
            return Axis { range: (lo, hi), step, ticks };
        }
        range = (step.multiple(k0 as i64), step.multiple(k1 as i64));
        let next = tick_step(range.1 - range.0, target);
        if next.value() <= s {
            break;
        }
        step = next;
    }
    let s = step.value();
    let k0 = (range.0 / s).round() as i64;
    let k1 = (range.1 / s).round() as i64;
    let ticks = (k0..=k1).map(|k| step.multiple(k)).collect();
    Axis { range, step, ticks }
}

/// The range of [`nice_axis`].
pub fn nice_range(lo: f64, hi: f64, target: usize) -> (f64, f64) {
    nice_axis(lo, hi, target).range
}

/// Orders a range and widens degenerate ones (see [`nice_range`]).
fn sane_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let mid = 0.5 * (lo + hi);
    if hi - lo <= mid.abs() * 1e-12 || hi - lo < 1e-300 {
        let d = if mid == 0.0 { 1.0 } else { mid.abs() * 0.1 };
        return (mid - d, mid + d);
    }
    if !(hi - lo).is_finite() {
        // The span overflows: shrink to a representable one.
        return (lo.max(-f64::MAX / 4.0), hi.min(f64::MAX / 4.0));
    }
    (lo, hi)
}

/// A tick label for value `v` on a grid of step `step`: fixed-point with the step's decimals
/// (`0.25`, `2.5`, `100`), or `1.5e-6` style for steps below 1e-4 or above 1e6. Never `-0`.
pub fn format_tick(v: f64, step: Step) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let s = step.value();
    let k = (v / s).round();
    if step.exponent < -4 || step.exponent > 6 || k.abs() > 1e15 {
        let mut n = (k as i64) * step.mantissa as i64;
        let mut e = step.exponent;
        if n == 0 {
            return "0".to_string();
        }
        while n % 10 == 0 {
            n /= 10;
            e += 1;
        }
        let digits = n.unsigned_abs().to_string();
        let exp = e + digits.len() as i32 - 1;
        let sign = if n < 0 { "-" } else { "" };
        let (head, tail) = digits.split_at(1);
        return if tail.is_empty() {
            format!("{sign}{head}e{exp}")
        } else {
            format!("{sign}{head}.{tail}e{exp}")
        };
    }
    let decimals = (-step.exponent).max(0) as usize;
    let text = format!("{:.*}", decimals, step.multiple(k as i64));
    if text.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        text.trim_start_matches('-').to_string()
    } else {
        text
    }
}

// ---------------------------------------------------------------------------------------------
// Downsampling and clipping

/// Thins a polyline whose x never decreases to at most four points per column: the columns
/// split \[x_lo, x_hi\] into `columns` equal parts (points outside go to the end columns); of
/// each run of consecutive points in one column the first, the lowest, the highest and the
/// last are kept, in their original order. The global minimum and maximum of y therefore
/// survive, and so does every peak wider than nothing. Points with decreasing x, non-finite
/// values, `columns == 0` or an empty x range return the input unchanged.
pub fn downsample_min_max(
    points: &[(f64, f64)],
    x_lo: f64,
    x_hi: f64,
    columns: usize,
) -> Vec<(f64, f64)> {
    let monotone = points.windows(2).all(|w| w[1].0 >= w[0].0);
    let finite = points.iter().all(|p| p.0.is_finite() && p.1.is_finite());
    if columns == 0
        || x_hi.is_nan()
        || x_lo.is_nan()
        || x_hi <= x_lo
        || !monotone
        || !finite
        || points.len() <= 4 * columns
        || !(x_hi - x_lo).is_finite()
    {
        return points.to_vec();
    }
    let scale = columns as f64 / (x_hi - x_lo);
    let column = |x: f64| ((x - x_lo) * scale).floor().clamp(0.0, columns as f64 - 1.0) as usize;
    let mut out = Vec::with_capacity(4 * columns);
    let mut i = 0;
    while i < points.len() {
        let c = column(points[i].0);
        let mut j = i;
        let (mut imin, mut imax) = (i, i);
        while j + 1 < points.len() && column(points[j + 1].0) == c {
            j += 1;
            if points[j].1 < points[imin].1 {
                imin = j;
            }
            if points[j].1 > points[imax].1 {
                imax = j;
            }
        }
        let mut keep = [i, imin, imax, j];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(points[k]);
                last = k;
            }
        }
        i = j + 1;
    }
    out
}

/// Drops points closer than `min_dist` to the last kept point, distances measured with `scale`
/// (pixels per data unit in x and y); the first and last points are always kept.
fn thin_by_distance(points: &[(f64, f64)], scale: (f64, f64), min_dist: f64) -> Vec<(f64, f64)> {
    let dist = |dx: f64, dy: f64| dist(dx * scale.0, dy * scale.1);
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for (i, &p) in points.iter().enumerate() {
        match out.last() {
            Some(&q) if i + 1 < points.len() => {
                if dist(p.0 - q.0, p.1 - q.1) >= min_dist {
                    out.push(p);
                }
            }
            _ => out.push(p),
        }
    }
    // The last point replaces a kept point that is too close to it.
    if out.len() >= 3 {
        let n = out.len();
        let (p, q) = (out[n - 1], out[n - 2]);
        if dist(p.0 - q.0, p.1 - q.1) < min_dist {
            out.remove(n - 2);
        }
    }
    out
}

/// An axis-parallel rectangle \[x0, x1\] x \[y0, y1\].
#[derive(Debug, Clone, Copy)]
struct Bounds {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

/// Liang-Barsky: the parameter interval of segment a-b inside `r`, if any.
fn clip_segment(a: (f64, f64), b: (f64, f64), r: Bounds) -> Option<(f64, f64)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0 - r.x0), (dx, r.x1 - a.0), (-dy, a.1 - r.y0), (dy, r.y1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    Some((t0, t1))
}

/// Splits a series into finite pieces and clips them to `r`; every returned polyline has at
/// least one point.
fn clip_series(points: impl Iterator<Item = (f64, f64)>, r: Bounds) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: (f64, f64)| p.0 >= r.x0 && p.0 <= r.x1 && p.1 >= r.y0 && p.1 <= r.y1;
    let lerp = |a: (f64, f64), b: (f64, f64), t: f64| {
        if t <= 0.0 {
            a
        } else if t >= 1.0 {
            b
        } else {
            (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
        }
    };
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for p in points {
        if !(p.0.is_finite() && p.1.is_finite()) {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            prev = None;
            continue;
        }
        match prev {
            None => {
                if inside(p) {
                    cur.push(p);
                }
            }
            Some(a) => match clip_segment(a, p, r) {
                None => {
                    if !cur.is_empty() {
                        out.push(std::mem::take(&mut cur));
                    }
                }
                Some((t0, t1)) => {
                    if t0 > 0.0 || cur.is_empty() {
                        if !cur.is_empty() {
                            out.push(std::mem::take(&mut cur));
                        }
                        cur.push(lerp(a, p, t0));
                    }
                    cur.push(lerp(a, p, t1));
                    if t1 < 1.0 {
                        out.push(std::mem::take(&mut cur));
                    }
                }
            },
        }
        prev = Some(p);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_one_two_five() {
        assert_eq!(Step::at_least(0.3), Step { mantissa: 5, exponent: -1 });
        assert_eq!(Step::at_least(1.0), Step { mantissa: 1, exponent: 0 });
        assert_eq!(Step::at_least(1.01), Step { mantissa: 2, exponent: 0 });
        assert_eq!(Step::at_least(7.0), Step { mantissa: 1, exponent: 1 });
        assert_eq!(Step::at_least(0.001), Step { mantissa: 1, exponent: -3 });
        assert_eq!(Step::at_least(f64::NAN), Step { mantissa: 1, exponent: 0 });
    }

    #[test]
    fn tick_labels() {
        let s = Step { mantissa: 5, exponent: -1 };
        assert_eq!(format_tick(2.5, s), "2.5");
        assert_eq!(format_tick(-0.0, s), "0.0");
        assert_eq!(format_tick(-1e-17, s), "0.0");
        assert_eq!(format_tick(-0.0, Step { mantissa: 1, exponent: 0 }), "0");
        assert_eq!(format_tick(3.0, Step { mantissa: 1, exponent: 0 }), "3");
        assert_eq!(format_tick(0.3, Step { mantissa: 1, exponent: -1 }), "0.3");
        assert_eq!(format_tick(1.5e-6, Step { mantissa: 5, exponent: -7 }), "1.5e-6");
        assert_eq!(format_tick(2e8, Step { mantissa: 1, exponent: 8 }), "2e8");
    }

    #[test]
    fn clipping_keeps_crossing_segments() {
        let r = Bounds { x0: 0.0, x1: 1.0, y0: 0.0, y1: 1.0 };
        // A line crossing the box with both ends outside survives.
        let pieces = clip_series([(-1.0, 0.5), (2.0, 0.5)].into_iter(), r);
        assert_eq!(pieces, vec![vec![(0.0, 0.5), (1.0, 0.5)]]);
        // Leaving and re-entering gives two pieces.
        let pieces = clip_series([(0.5, 0.5), (0.5, 2.0), (0.6, 2.0), (0.6, 0.5)].into_iter(), r);
        assert_eq!(pieces.len(), 2);
        // NaN breaks.
        let pieces = clip_series([(0.1, 0.1), (f64::NAN, 0.2), (0.3, 0.3)].into_iter(), r);
        assert_eq!(pieces, vec![vec![(0.1, 0.1)], vec![(0.3, 0.3)]]);
    }

    #[test]
    fn distance_thinning_keeps_ends() {
        let pts: Vec<(f64, f64)> = (0..=100).map(|i| (i as f64 * 0.01, 0.0)).collect();
        let t = thin_by_distance(&pts, (1.0, 1.0), 0.1);
        assert_eq!(t.first(), Some(&(0.0, 0.0)));
        assert_eq!(t.last(), Some(&(1.0, 0.0)));
        assert!(t.len() <= 12, "{}", t.len());
    }
}
