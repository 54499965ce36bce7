//! Writes the paper's figures (Figs. 10-17) from synthetic time series, to try the plot module:
//! `cargo run -p maglev-report --example plot_demo -- OUT_DIR [--png]` (default `out/plot-demo`).

use std::path::PathBuf;

use maglev_plant::track::Guideway;
use maglev_report::{
    curve_ride_figures_with, default_closeups, guideway_polylines, straight_ride_figures_with,
    CurveRideOptions, StraightRideOptions,
};
use maglev_sim::TimeSeries;

const MAGNETS: [&str; 4] =
    ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"];

/// A straight ride shaped like the paper's: lift at 1 s, load at 1.5 s, accelerate from 2 s,
/// decelerate from 3 s, unload at 4.2 s.
fn straight_table() -> TimeSeries {
    let mut columns: Vec<String> =
        ["time", "x", "y", "z", "alpha", "beta", "gamma", "speed", "acceleration"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    for q in ["air_gap", "lateral_offset", "current_linkage", "voltage", "lift_force"] {
        for m in MAGNETS {
            columns.push(format!("{q}.{m}"));
        }
    }
    let mut table = TimeSeries::new(columns);
    for i in 0..=5000 {
        let t = i as f64 * 1e-3;
        let acc = if (2.0..3.0).contains(&t) {
            2.0 * (std::f64::consts::PI * (t - 2.0)).sin()
        } else if (3.0..4.0).contains(&t) {
            -2.0 * (std::f64::consts::PI * (t - 3.0)).sin()
        } else {
            0.0
        };
        let speed = if t < 2.0 {
            0.0
        } else if t < 3.0 {
            (1.0 - (std::f64::consts::PI * (t - 2.0)).cos()) / std::f64::consts::PI
        } else if t < 4.0 {
            2.0 / std::f64::consts::PI
                - (1.0 - (std::f64::consts::PI * (t - 3.0)).cos()) / std::f64::consts::PI
        } else {
            0.0
        };
        let lift = if t < 1.0 { 0.0 } else { 1.0 - (-(t - 1.0) / 0.05).exp() };
        let base = 5.0 - 2.5 * lift;
        let load =
            if (1.5..4.2).contains(&t) { 0.05 * (1.0 - (-(t - 1.5) / 0.03).exp()) } else { 0.0 };
        let mut row = vec![t, 0.0, 2.5, 0.0, 0.0, 0.0, 0.0, speed, acc];
        let mut gaps = Vec::new();
        for (k, _) in MAGNETS.iter().enumerate() {
            let front = if k < 2 { -1.0 } else { 1.0 };
            gaps.push((base + load + front * 0.04 * acc) * 1e-3);
        }
        row.extend(&gaps);
        row.extend([0.0; 4]);
        row.extend(gaps.iter().map(|g| 400.0 + 2e4 * (g - 2.5e-3)));
        row.extend(gaps.iter().map(|g| 12.0 + 800.0 * (g - 2.5e-3) + 0.3 * (37.0 * t).sin()));
        row.extend([260.0 + 60.0 * load; 4]);
        table.push_row(&row);
    }
    table
}

/// A curve ride at 0.25 m/s through the default bend, with a made-up yaw lag and offset.
fn curve_table(g: &Guideway) -> TimeSeries {
    let line = g.centre_line();
    let mut columns: Vec<String> =
        ["time", "x", "y", "z", "alpha", "beta", "gamma", "speed", "acceleration"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    columns.push("point_x.magnet_front_left".into());
    columns.push("point_y.magnet_front_left".into());
    for m in MAGNETS {
        columns.push(format!("lateral_offset.{m}"));
    }
    let mut table = TimeSeries::new(columns);
    let n = (line.length() / 0.25 / 0.01) as usize;
    for i in 0..=n {
        let t = i as f64 * 0.01;
        let s = 0.25 * t;
        let p = line.point(s);
        let heading = line.heading(s);
        let shrink = 0.02
            * (std::f64::consts::PI
                * ((s - line.bend_start()) / line.bend_length()).clamp(0.0, 1.0))
            .sin();
        let r = (p.position.x.powi(2) + p.position.y.powi(2)).sqrt();
        let (x, y) = if p.position.x > 0.0 && p.position.y > 0.0 {
            (p.position.x * (r - shrink) / r, p.position.y * (r - shrink) / r)
        } else {
            (p.position.x, p.position.y)
        };
        let gamma = heading - 0.01 * (s - line.bend_start()).clamp(0.0, 1.0);
        let (sg, cg) = gamma.sin_cos();
        let (fx, fy) = (x + 0.5 * cg - 0.5 * sg, y + 0.5 * sg + 0.5 * cg);
        let mut row = vec![t, x, y, 0.0, 0.0, 0.0, gamma, 0.25, 0.0, fx, fy];
        for k in 0..4 {
            row.push(shrink * 0.1 * (k as f64 - 1.5));
        }
        table.push_row(&row);
    }
    table
}

fn main() -> std::io::Result<()> {
    let out: PathBuf = std::env::args().nth(1).unwrap_or_else(|| "out/plot-demo".into()).into();
    let png = std::env::args().any(|a| a == "--png");
    let written = straight_ride_figures_with(
        &straight_table(),
        &out.join("straight"),
        &StraightRideOptions { png, ..Default::default() },
    )?;
    let g = Guideway::default();
    let options = CurveRideOptions { closeups: default_closeups(&g), png };
    let written2 = curve_ride_figures_with(
        &curve_table(&g),
        &guideway_polylines(&g, 0.02),
        &out.join("curve"),
        &options,
    )?;
    for p in written.iter().chain(&written2) {
        println!("{}", p.display());
    }
    Ok(())
}
