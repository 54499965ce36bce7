//! What the sprung conveyor's secondary suspension buys and costs on the paper's straight ride:
//! runs `scenarios/sprung-straight-ride.json` twice, as it is and with every module's joint
//! locked (`fixed`: the same bodies, masses and points, a rigid vehicle of 80 kg), and the
//! paper's rigid conveyor (`scenarios/straight-ride.json`) for reference; prints the measures
//! of the README's table and writes the comparison figures.
//!
//! `cargo run --release -p maglev-report --example suspension -- [OUT_DIR]` (default
//! `out/suspension`; the README's figures are `docs/figures/`).

use std::path::{Path, PathBuf};

use maglev_report::{suspension_figures, RideMeasures};
use maglev_sim::{run, RecordedRun, RunOutput, Scenario};

/// The load step: from the load at 1.5 s to the drive at 2 s \[s\].
const LOAD_STEP: (f64, f64) = (1.5, 2.0);
/// Levitating at standstill with nothing happening: after the unloading has settled \[s\].
const QUIET: (f64, f64) = (4.6, 5.0);
/// From here on the vehicle levitates (lift-off is over) \[s\].
const LEVITATING: f64 = 1.45;

fn ride(scenario: &Scenario) -> Result<RecordedRun, Box<dyn std::error::Error>> {
    let ride = run(scenario)?;
    if let Some(e) = ride.output.error() {
        return Err(e.to_string().into());
    }
    Ok(ride)
}

fn peak_current(out: &RunOutput) -> f64 {
    out.peaks.iter().fold(0.0f64, |m, p| m.max(p.peak_current))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out_dir = std::env::args().nth(1).map_or(PathBuf::from("out/suspension"), PathBuf::from);
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let sprung = Scenario::read(&scenarios.join("sprung-straight-ride.json"))?;
    // Every module locked: its joint fixed where it was.
    let geometry = sprung.geometry().edited(|json| {
        for body in json["bodies"].as_array_mut().into_iter().flatten() {
            let position = body["joint"]["position"].clone();
            body["joint"] = serde_json::json!({ "type": "fixed", "position": position });
        }
    })?;
    let locked = sprung.with_geometry(geometry)?;
    let paper = Scenario::read(&scenarios.join("straight-ride.json"))?;
    let set_point = sprung.controller().set_point;

    let sprung_out = ride(&sprung)?;
    let locked_out = ride(&locked)?;
    let paper_out = ride(&paper)?;
    println!(
        "| vehicle | peak / RMS carriage acceleration, load step {}-{} s [m/s^2] | RMS \
         acceleration at rest, {}-{} s [m/s^2] | peak gap deviation from {LEVITATING} s [um] | \
         peak current [A] |",
        LOAD_STEP.0, LOAD_STEP.1, QUIET.0, QUIET.1
    );
    println!("|---|---|---|---|---|");
    for (label, out) in [("rigid (modules locked)", &locked_out), ("sprung", &sprung_out)] {
        let m = RideMeasures::of(&out.record, LOAD_STEP, QUIET, LEVITATING, set_point)?;
        println!(
            "| {label} | {:.2} / {:.3} | {:.4} | {:.1} (at {:.3} s) | {:.2} |",
            m.peak_acceleration,
            m.rms_acceleration,
            m.quiet_rms_acceleration,
            m.peak_gap_deviation * 1e6,
            m.peak_gap_deviation_time,
            peak_current(&out.output)
        );
    }
    // The paper's conveyor records no vertical acceleration (a single rigid body): its gaps and
    // currents only.
    let mut deviation = 0.0f64;
    let time = paper_out.record.column("time").ok_or("no time column")?;
    for magnet in paper_out.record.magnets() {
        let gap = paper_out.record.column(&format!("air_gap.{magnet}")).ok_or("no gap")?;
        for (t, g) in time.iter().zip(gap) {
            if *t >= LEVITATING {
                deviation = deviation.max((g - set_point).abs());
            }
        }
    }
    println!(
        "| the paper's conveyor (single body) | - | - | {:.1} | {:.2} |",
        deviation * 1e6,
        peak_current(&paper_out.output)
    );
    // How close the locked vehicle is to the paper's conveyor (the same masses and points, the
    // inertia of the modules' point masses instead of the file's).
    let mut closest = 0.0f64;
    for magnet in paper_out.record.magnets() {
        let name = format!("air_gap.{magnet}");
        let a = paper_out.record.column(&name).ok_or("no gap")?;
        let b = locked_out.record.column(&name).ok_or("no gap")?;
        closest = a.iter().zip(&b).fold(closest, |m, (x, y)| m.max((x - y).abs()));
    }
    println!(
        "largest air-gap difference, modules locked against the paper's conveyor: {:.2} um",
        closest * 1e6
    );
    let written = suspension_figures(
        ("rigid (modules locked)", &locked_out.record),
        ("sprung", &sprung_out.record),
        "magnet_front_left",
        &out_dir,
        true,
    )?;
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
