//! The paper's result figures (section IV) from a run's time series.

use std::io;
use std::path::{Path, PathBuf};

use super::{Color, Figure, FigureGrid, Legend, LineStyle, RectMark, Series, Style};
use maglev_plant::{track::Guideway, track::Rail};

use maglev_sim::{Quantity, TimeSeries};

/// A guideway line for the path plots: (legend label, points (x, y) \[m\], style).
pub type Polyline = (String, Vec<(f64, f64)>, Style);

/// The guideway as polylines: the two rails (the limits of the guideway, solid black) and the
/// centre line (dash-dotted black), sampled every `step` metres of arc length (paper Fig. 16).
pub fn guideway_polylines(guideway: &Guideway, step: f64) -> Vec<Polyline> {
    let xy = |line: maglev_plant::track::TrackLine| -> Vec<(f64, f64)> {
        line.sample(step).into_iter().map(|(_, p)| (p.x, p.y)).collect()
    };
    vec![
        ("inner rail".to_string(), xy(guideway.rail(Rail::Inner)), Style::solid(Color::BLACK)),
        ("outer rail".to_string(), xy(guideway.rail(Rail::Outer)), Style::solid(Color::BLACK)),
        ("centre line".to_string(), xy(guideway.centre_line()), Style::dash_dotted(Color::BLACK)),
    ]
}

/// Which path a close-up is fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Focus {
    /// The path of the mass centre.
    MassCentre,
    /// The path of the front-left working point.
    WorkingPoint,
}

/// A close-up of the path plot (paper Fig. 17): a rectangle of the x-y plane. A range left
/// `None` is fitted to the focus path inside the other range, together with the guideway line
/// nearest to that path.
#[derive(Debug, Clone, PartialEq)]
pub struct CloseUp {
    /// Title of the close-up panel.
    pub title: String,
    /// x range \[m\].
    pub x_range: Option<(f64, f64)>,
    /// y range \[m\].
    pub y_range: Option<(f64, f64)>,
    /// The path that automatic ranges are fitted to.
    pub focus: Focus,
}

/// Half-length \[m\] of the along-track window of the default close-ups.
const CLOSEUP_HALF_LENGTH: f64 = 0.5;

/// The two close-ups of the paper's Fig. 17 for a guideway: A, the entry of the bend (x = 0), on
/// the front-left working point and the outer rail; B, the exit of the bend, on the mass centre
/// and the centre line. Each fixes a window of +-0.5 m along the track and fits the range across
/// it to the data.
pub fn default_closeups(guideway: &Guideway) -> Vec<CloseUp> {
    closeups_at(guideway.params().bend_angle, guideway.centre_radius())
}

fn closeups_at(bend_angle: f64, centre_radius: f64) -> Vec<CloseUp> {
    let h = CLOSEUP_HALF_LENGTH;
    let entry = CloseUp {
        title: "A: bend entry, front-left working point".to_string(),
        x_range: Some((-h, h)),
        y_range: None,
        focus: Focus::WorkingPoint,
    };
    let (s, c) = bend_angle.sin_cos();
    let (ex, ey) = (centre_radius * s, centre_radius * c);
    // Along-track direction at the exit: (cos, -sin); fix the axis it mostly runs along.
    let (x_range, y_range) = if c.abs() >= s.abs() {
        (Some((ex - h, ex + h)), None)
    } else {
        (None, Some((ey - h, ey + h)))
    };
    let exit = CloseUp {
        title: "B: bend exit, mass centre".to_string(),
        x_range,
        y_range,
        focus: Focus::MassCentre,
    };
    vec![entry, exit]
}

/// Options of [`straight_ride_figures_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct StraightRideOptions {
    /// Time window \[s\] of the zoomed front-left and rear-left air gaps (Figs. 11, 12); default
    /// 2 s to 4.5 s, the acceleration and deceleration phase.
    pub zoom_window: (f64, f64),
    /// Also write a PNG next to each SVG.
    pub png: bool,
}

impl Default for StraightRideOptions {
    fn default() -> StraightRideOptions {
        StraightRideOptions { zoom_window: (2.0, 4.5), png: false }
    }
}

/// Options of [`curve_ride_figures_with`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CurveRideOptions {
    /// The close-ups (Fig. 17); empty: two close-ups at the entry (x = 0, docs/formats.md) and the
    /// exit of the bend, whose angle is estimated from the yaw change of the run and whose
    /// radius from the centre-line polyline's start (see [`default_closeups`]).
    pub closeups: Vec<CloseUp>,
    /// Also write a PNG next to each SVG.
    pub png: bool,
}

/// Straight ride (paper Figs. 10-15) with the default options; see
/// [`straight_ride_figures_with`].
pub fn straight_ride_figures(table: &TimeSeries, out_dir: &Path) -> io::Result<Vec<PathBuf>> {
    straight_ride_figures_with(table, out_dir, &StraightRideOptions::default())
}

/// Writes the straight-ride figures into `out_dir` (created if missing) and returns the paths
/// written, in this order; a figure whose columns are missing is skipped:
/// - `fig10_acceleration.svg`: `acceleration` \[m/s²\] vs `time`;
/// - `fig13_velocity.svg`: `speed` \[m/s\] vs time;
/// - `air_gaps.svg`: the air gaps \[mm\], one panel per magnet, two per row (for the paper's
///   four: front left, front right / rear left, rear right; six heads give three rows);
/// - `fig11_air_gap_front_left_zoom.svg`, `fig12_air_gap_rear_left_zoom.svg`: the front-left and
///   rear-left gaps in the zoom window, y range fitted to the data inside it;
/// - `fig14_air_gap_front_right.svg`, `fig15_air_gap_rear_right.svg`: the front-right and
///   rear-right gaps over the whole run (the four only for the default magnet names);
/// - `current_linkage.svg` \[A\], `voltage.svg` \[V\], `lift_force.svg` \[N\]: per magnet, two
///   panels per row.
///
/// Errors: no `time` column (`InvalidData`), or the file system.
pub fn straight_ride_figures_with(
    table: &TimeSeries,
    out_dir: &Path,
    options: &StraightRideOptions,
) -> io::Result<Vec<PathBuf>> {
    let time = time_column(table)?;
    std::fs::create_dir_all(out_dir)?;
    let mut out = Out { dir: out_dir, png: options.png, written: Vec::new() };
    let t_label = "time [s]";

    if let Some(a) = table.series(Quantity::Acceleration, None) {
        let fig = Figure::new("Fig. 10: Acceleration", t_label, "acceleration [m/s²]")
            .with_series(Series::new("acceleration", time.clone(), a, Style::solid(Color::BLUE)));
        out.figure("fig10_acceleration", &fig)?;
    }
    if let Some(v) = table.series(Quantity::Speed, None) {
        let fig = Figure::new("Fig. 13: Velocity", t_label, "velocity [m/s]")
            .with_series(Series::new("velocity", time.clone(), v, Style::solid(Color::BLUE)));
        out.figure("fig13_velocity", &fig)?;
    }

    let magnets = table.magnets();
    let gap = |name: &str| table.series(Quantity::AirGap, Some(name)).map(|v| scaled(v, 1e3));
    out.air_gaps(table, &time, &magnets)?;
    let (z0, z1) = options.zoom_window;
    // The paper's four numbered gaps, of the heads at the corners (by body position).
    let numbered = [
        (
            (true, true),
            "fig11_air_gap_front_left_zoom",
            "Fig. 11: Air gap, front left (zoom)",
            true,
        ),
        ((false, true), "fig12_air_gap_rear_left_zoom", "Fig. 12: Air gap, rear left (zoom)", true),
        ((true, false), "fig14_air_gap_front_right", "Fig. 14: Air gap, front right", false),
        ((false, false), "fig15_air_gap_rear_right", "Fig. 15: Air gap, rear right", false),
    ]
    .map(|((front, left), file, title, zoom)| (corner_head(table, front, left), file, title, zoom));
    for (name, file, title, zoom) in numbered {
        let Some(name) = name else { continue };
        let Some(g) = gap(&name) else { continue };
        let mut fig = Figure::new(title, t_label, "air gap [mm]").with_series(Series::new(
            pretty(&name),
            time.clone(),
            g,
            Style::solid(Color::BLUE),
        ));
        if zoom {
            fig = fig.with_x_range(z0, z1);
        }
        out.figure(file, &fig)?;
    }

    out.magnets(table, &time, &magnets)?;
    Ok(out.written)
}

/// Writes the per-magnet figures of any ride into `out_dir` (created if missing) and returns
/// the paths written, in this order, each with one panel per magnet, two per row, and skipped if
/// no magnet has its column: `current_linkage.svg` \[A\], `voltage.svg` \[V\],
/// `lift_force.svg` \[N\] (with a PNG next to each if `png`). [`straight_ride_figures`]
/// writes them too.
///
/// Errors: no `time` column (`InvalidData`), or the file system.
pub fn magnet_figures(table: &TimeSeries, out_dir: &Path, png: bool) -> io::Result<Vec<PathBuf>> {
    let time = time_column(table)?;
    std::fs::create_dir_all(out_dir)?;
    let mut out = Out { dir: out_dir, png, written: Vec::new() };
    out.magnets(table, &time, &table.magnets())?;
    Ok(out.written)
}

/// The figures of a vehicle with joints (a tree: the sprung conveyor's magnet modules), from
/// the columns it records, written into `out_dir` (SVG, and PNG if `png`):
/// - `joint_deflections.svg`: every joint coordinate (`joint.NAME`) relative to its value at
///   the first row \[m for a prismatic joint, rad for a revolute one\], one line each;
/// - `vertical_acceleration.svg`: the carriage's vertical acceleration
///   (`vertical_acceleration`) \[m/s^2\].
///
/// A table without joint columns (a single rigid body) gets neither, and nothing is written.
/// Errors: joint columns but no `time` column (`InvalidData`), or the file system.
pub fn multibody_figures(
    table: &TimeSeries,
    out_dir: &Path,
    png: bool,
) -> io::Result<Vec<PathBuf>> {
    let joints = table.points_with(Quantity::JointCoordinate);
    if joints.is_empty() {
        return Ok(Vec::new());
    }
    let time = time_column(table)?;
    std::fs::create_dir_all(out_dir)?;
    let mut out = Out { dir: out_dir, png, written: Vec::new() };
    let mut deflections =
        Figure::new("Joint deflections", "time [s]", "joint coordinate - its first value [m, rad]");
    for (i, joint) in joints.iter().enumerate() {
        let Some(q) = table.series(Quantity::JointCoordinate, Some(joint)) else { continue };
        let first = q.first().copied().unwrap_or(0.0);
        let relative = q.iter().map(|v| v - first).collect();
        deflections.push(Series::new(
            pretty(joint),
            time.clone(),
            relative,
            // Symmetric joints move alike (the left and right modules): every second line
            // dashed, so that the one beneath shows through.
            if i % 2 == 0 {
                Style::solid(Color::palette(i))
            } else {
                Style::dashed(Color::palette(i))
            },
        ));
    }
    out.figure("joint_deflections", &deflections)?;
    if let Some(a) = table.series(Quantity::VerticalAcceleration, None) {
        let figure = Figure::new(
            "Vertical acceleration of the carriage",
            "time [s]",
            "acceleration [m/s^2]",
        )
        .with_series(Series::new("carriage", time, a, Style::solid(Color::BLUE)));
        out.figure("vertical_acceleration", &figure)?;
    }
    Ok(out.written)
}

/// Curve ride (paper Figs. 16-17) with the default options; see [`curve_ride_figures_with`].
pub fn curve_ride_figures(
    table: &TimeSeries,
    guideway: &[Polyline],
    out_dir: &Path,
) -> io::Result<Vec<PathBuf>> {
    curve_ride_figures_with(table, guideway, out_dir, &CurveRideOptions::default())
}

/// Writes the curve-ride figures into `out_dir` (created if missing) and returns the paths
/// written, in this order:
/// - `fig16_path.svg`: the x-y plane, equal aspect: the guideway polylines as given (paper:
///   limits solid, centre line dash-dotted), the path of the mass centre (`cm_x`, `cm_y` if
///   present, else `x`, `y`; blue) and of the front-left working point
///   (`point_x.NAME`, `point_y.NAME` of the head most forward and to the left, if present;
///   red), and the
///   outlines of the close-ups;
/// - `fig17_closeups.svg`: the close-ups side by side;
/// - `yaw.svg`: `gamma` \[deg\] vs time;
/// - `lateral_offsets.svg`: `lateral_offset.NAME` \[mm\] of every magnet vs time;
/// - `air_gaps.svg`: the air gaps \[mm\], one panel per magnet, two per row, if present.
///
/// Errors: no `time` column or no path columns (`InvalidData`), or the file system.
pub fn curve_ride_figures_with(
    table: &TimeSeries,
    guideway: &[Polyline],
    out_dir: &Path,
    options: &CurveRideOptions,
) -> io::Result<Vec<PathBuf>> {
    let time = time_column(table)?;
    let (cx, cy) = match (
        table.series(Quantity::MassCentreX, None),
        table.series(Quantity::MassCentreY, None),
    ) {
        (Some(x), Some(y)) => (Some(x), Some(y)),
        _ => (table.series(Quantity::X, None), table.series(Quantity::Y, None)),
    };
    let (Some(cx), Some(cy)) = (cx, cy) else {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            "curve ride figures need the columns cm_x, cm_y or x, y",
        ));
    };
    std::fs::create_dir_all(out_dir)?;
    let mut out = Out { dir: out_dir, png: options.png, written: Vec::new() };

    let cm = Series::new("mass centre", cx, cy, Style::solid(Color::BLUE));
    let front_left = corner_head(table, true, true);
    let wp = match (
        front_left.as_deref().and_then(|m| table.series(Quantity::PointX, Some(m))),
        front_left.as_deref().and_then(|m| table.series(Quantity::PointY, Some(m))),
    ) {
        (Some(x), Some(y)) => {
            Some(Series::new("front-left working point", x, y, Style::solid(Color::RED)))
        }
        _ => None,
    };
    let lines: Vec<Series> = guideway
        .iter()
        .map(|(label, pts, style)| Series::from_points(label.clone(), pts, *style))
        .collect();

    let closeups = if options.closeups.is_empty() {
        closeups_at(estimated_bend_angle(table), estimated_centre_radius(guideway))
    } else {
        options.closeups.clone()
    };

    // Close-ups first: the overview shows their resolved rectangles.
    let mut grid = FigureGrid::new("Fig. 17: Close-ups of Fig. 16", closeups.len().max(1));
    grid.panel_width = 520.0;
    grid.panel_height = 400.0;
    let mut rects = Vec::new();
    for cu in &closeups {
        let focus = match cu.focus {
            Focus::WorkingPoint => wp.as_ref().unwrap_or(&cm),
            Focus::MassCentre => &cm,
        };
        let window = |p: (f64, f64)| {
            cu.x_range.is_none_or(|(a, b)| p.0 >= a.min(b) && p.0 <= a.max(b))
                && cu.y_range.is_none_or(|(a, b)| p.1 >= a.min(b) && p.1 <= a.max(b))
        };
        let nearest = nearest_line(focus, &lines, &window);
        let mut fig = Figure::new(cu.title.clone(), "x [m]", "y [m]");
        for (i, l) in lines.iter().enumerate() {
            fig.push(l.clone().with_autoscale(nearest == Some(i)));
        }
        fig.push(cm.clone().with_autoscale(std::ptr::eq(focus, &cm)));
        if let Some(wp) = &wp {
            fig.push(wp.clone().with_autoscale(!std::ptr::eq(focus, &cm)));
        }
        fig.x_range = cu.x_range;
        fig.y_range = cu.y_range;
        fig.legend = Legend::Hidden;
        let (xr, yr) = Figure { width: grid.panel_width, height: grid.panel_height, ..fig.clone() }
            .resolved_ranges();
        fig.x_range = Some(xr);
        fig.y_range = Some(yr);
        let label = cu.title.split(':').next().unwrap_or("").to_string();
        rects.push(RectMark {
            label,
            x_range: xr,
            y_range: yr,
            style: Style::solid(Color::GREY).with_width(1.0),
        });
        grid.push(fig);
    }

    let mut path = Figure::new("Fig. 16: Conveyor vehicle in a curve", "x [m]", "y [m]")
        .with_equal_aspect(true)
        .with_size(720.0, 720.0);
    for l in &lines {
        path.push(l.clone());
    }
    path.push(cm.clone());
    if let Some(wp) = &wp {
        path.push(wp.clone());
    }
    path.rects = rects;
    out.figure("fig16_path", &path)?;
    out.grid("fig17_closeups", &grid)?;

    if let Some(g) = table.series(Quantity::Gamma, None) {
        let fig = Figure::new("Yaw", "time [s]", "yaw gamma [deg]").with_series(Series::new(
            "gamma",
            time.clone(),
            scaled(g, 180.0 / std::f64::consts::PI),
            Style::solid(Color::BLUE),
        ));
        out.figure("yaw", &fig)?;
    }
    let magnets = table.magnets();
    let mut lat = Figure::new("Lateral offsets", "time [s]", "lateral offset [mm]");
    let mut extra = table
        .points_with(Quantity::LateralOffset)
        .into_iter()
        .filter(|n| !magnets.contains(n))
        .collect::<Vec<_>>();
    let mut names = magnets.clone();
    names.append(&mut extra);
    for (i, m) in names.iter().enumerate() {
        if let Some(v) = table.series(Quantity::LateralOffset, Some(m)) {
            lat.push(Series::new(
                pretty(m),
                time.clone(),
                scaled(v, 1e3),
                Style::solid(Color::palette(i)),
            ));
        }
    }
    if !lat.series.is_empty() {
        out.figure("lateral_offsets", &lat)?;
    }
    out.air_gaps(table, &time, &magnets)?;
    Ok(out.written)
}

/// The guideway line nearest to the focus path's points inside the window.
fn nearest_line(
    focus: &Series,
    lines: &[Series],
    window: &dyn Fn((f64, f64)) -> bool,
) -> Option<usize> {
    let pts: Vec<(f64, f64)> =
        focus.points().filter(|p| p.0.is_finite() && p.1.is_finite() && window(*p)).collect();
    if pts.is_empty() {
        return None;
    }
    let stride = pts.len().div_ceil(200);
    let mut best: Option<(f64, usize)> = None;
    for (i, l) in lines.iter().enumerate() {
        let lp: Vec<(f64, f64)> = l.points().collect();
        let mut d = f64::INFINITY;
        for p in pts.iter().step_by(stride) {
            for w in lp.windows(2) {
                d = d.min(segment_distance(*p, w[0], w[1]));
            }
            if lp.len() == 1 {
                d = d.min(super::dist(p.0 - lp[0].0, p.1 - lp[0].1));
            }
        }
        if d.is_finite() && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, i));
        }
    }
    best.map(|(_, i)| i)
}

fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    super::dist(p.0 - a.0 - t * dx, p.1 - a.1 - t * dy)
}

/// Bend angle from the run: the yaw lost between the first and the last finite `gamma`
/// (the bend is right-handed, so gamma falls); 90 degrees without usable data.
fn estimated_bend_angle(table: &TimeSeries) -> f64 {
    let g: Vec<f64> = table
        .series(Quantity::Gamma, None)
        .unwrap_or_default()
        .into_iter()
        .filter(|v| v.is_finite())
        .collect();
    match (g.first(), g.last()) {
        (Some(a), Some(b)) if (a - b).abs() > 1e-3 => (a - b).abs(),
        _ => std::f64::consts::FRAC_PI_2,
    }
}

/// Centre-line radius from the polylines: the y of the first point of the dash-dotted one (the
/// entry straight runs along y = R, docs/formats.md); 2.5 m otherwise.
fn estimated_centre_radius(lines: &[Polyline]) -> f64 {
    lines
        .iter()
        .find(|l| l.2.line == LineStyle::DashDotted)
        .and_then(|l| l.1.first())
        .map(|p| p.1)
        .filter(|r| r.is_finite() && *r > 0.0)
        .unwrap_or(2.5)
}

pub(super) fn time_column(table: &TimeSeries) -> io::Result<Vec<f64>> {
    table.series(Quantity::Time, None).ok_or_else(|| {
        io::Error::new(io::ErrorKind::InvalidData, "the table has no column \"time\"")
    })
}

fn scaled(v: Vec<f64>, k: f64) -> Vec<f64> {
    v.into_iter().map(|x| x * k).collect()
}

/// The head at a corner of the vehicle: the most forward (or rearward) support magnet, and of
/// those the leftmost (or rightmost), by body position; none if a position is unknown (a
/// table read back from CSV).
fn corner_head(table: &TimeSeries, front: bool, left: bool) -> Option<String> {
    let magnets = table.magnets();
    let position =
        |name: &str| table.points().iter().find(|p| p.name == name).map(|p| p.body_position);
    let positions: Vec<[f64; 3]> = magnets.iter().map(|m| position(m)).collect::<Option<_>>()?;
    if positions.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    let sign = |forward: bool| if forward { 1.0 } else { -1.0 };
    let key = |p: &[f64; 3]| (sign(front) * p[0], sign(left) * p[1]);
    let best = positions
        .iter()
        .enumerate()
        .max_by(|(_, a), (_, b)| key(a).partial_cmp(&key(b)).expect("finite"))?
        .0;
    Some(magnets[best].clone())
}

/// A panel's label from a point name: `magnet_front_left` -> `front left`.
pub(super) fn pretty(name: &str) -> String {
    name.strip_prefix("magnet_").unwrap_or(name).replace('_', " ")
}

/// An IO error that names the file it concerns.
fn named(path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

pub(super) struct Out<'a> {
    pub(super) dir: &'a Path,
    pub(super) png: bool,
    pub(super) written: Vec<PathBuf>,
}

impl Out<'_> {
    fn figure(&mut self, stem: &str, fig: &Figure) -> io::Result<()> {
        let path = self.dir.join(format!("{stem}.svg"));
        fig.write_svg(&path).map_err(|e| named(&path, e))?;
        self.written.push(path);
        if self.png {
            let path = self.dir.join(format!("{stem}.png"));
            fig.write_png(&path).map_err(|e| named(&path, e))?;
            self.written.push(path);
        }
        Ok(())
    }

    pub(super) fn grid(&mut self, stem: &str, grid: &FigureGrid) -> io::Result<()> {
        let path = self.dir.join(format!("{stem}.svg"));
        grid.write_svg(&path).map_err(|e| named(&path, e))?;
        self.written.push(path);
        if self.png {
            let path = self.dir.join(format!("{stem}.png"));
            grid.write_png(&path).map_err(|e| named(&path, e))?;
            self.written.push(path);
        }
        Ok(())
    }

    /// The air gaps in mm, one panel per magnet (`air_gaps`), if there are magnets.
    fn air_gaps(&mut self, table: &TimeSeries, time: &[f64], magnets: &[String]) -> io::Result<()> {
        if magnets.is_empty() {
            return Ok(());
        }
        let (quantity, k) = (Quantity::AirGap, 1e3);
        self.per_magnet(table, time, magnets, "air_gaps", "Air gaps", quantity, k, "air gap [mm]")
    }

    /// Current linkage, voltage and lift force, one panel per magnet.
    fn magnets(&mut self, table: &TimeSeries, time: &[f64], magnets: &[String]) -> io::Result<()> {
        for (quantity, title) in [
            (Quantity::CurrentLinkage, "Current linkage"),
            (Quantity::Voltage, "Voltage"),
            (Quantity::LiftForce, "Lift force"),
        ] {
            if magnets.iter().any(|m| table.points_with(quantity).contains(m)) {
                // In SI units, as recorded: the axis says the schema's unit.
                let label = format!("{} [{}]", quantity.label(), quantity.unit());
                self.per_magnet(
                    table,
                    time,
                    magnets,
                    quantity.name(),
                    title,
                    quantity,
                    1.0,
                    &label,
                )?;
            }
        }
        Ok(())
    }

    /// One panel per magnet (2 per row) of `quantity` times `k`.
    #[allow(clippy::too_many_arguments)]
    fn per_magnet(
        &mut self,
        table: &TimeSeries,
        time: &[f64],
        magnets: &[String],
        stem: &str,
        title: &str,
        quantity: Quantity,
        k: f64,
        unit: &str,
    ) -> io::Result<()> {
        let mut grid = FigureGrid::new(title, 2);
        for m in magnets {
            let Some(v) = table.series(quantity, Some(m)) else { continue };
            grid.push(Figure::new(pretty(m), "time [s]", unit).with_series(Series::new(
                pretty(m),
                time.to_vec(),
                scaled(v, k),
                Style::solid(Color::BLUE),
            )));
        }
        self.grid(stem, &grid)
    }
}
