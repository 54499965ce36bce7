//! `maglev linearize SCENARIO [--at TIME] [--json]`: the whole vehicle linearised where the
//! scenario has taken it at TIME (default: its end): x' = A x + B u, y = C x with the state
//! Y, Yd and the coils' current linkages, the coil voltages as inputs and the air gaps as
//! outputs, and the eigenvalues of A, from the plant's exact Jacobian
//! (`maglev_sim::Simulation::plant_jacobian`).

use std::path::Path;

use maglev_sim::{linear_model, linearise_scenario, LinearModelRequest, Scenario};

use super::CliError;

pub fn run(scenario_path: &Path, at: Option<f64>, json: bool) -> Result<(), CliError> {
    let scenario = Scenario::read(scenario_path)?;
    // `--at -0` is the time 0 (and is printed so: -0 + 0 is +0).
    let lin = linearise_scenario(&scenario, at.map(|t| t + 0.0))?;
    if json {
        return super::print_stdout(&maglev_report::pretty_json(
            &maglev_report::linearisation_json(scenario_path, &lin),
        ));
    }
    let mut lines = vec![
        format!(
            "linearisation of {} at t = {} s: {} states, {} inputs (coil voltages), {} outputs \
             (air gaps); derivatives: {}",
            scenario_path.display(),
            maglev_geometry::Seconds(lin.time),
            lin.states.len(),
            lin.inputs.len(),
            lin.outputs.len(),
            lin.method
        ),
        format!("states: {}", lin.states.join(", ")),
        "eigenvalues of A [1/s]:".to_string(),
    ];
    for z in lin.eigenvalues.iter().filter(|z| z.im >= 0.0) {
        lines.push(if z.im == 0.0 {
            format!("  {:.3}", z.re)
        } else {
            format!("  {:.3}±{:.3}j", z.re, z.im)
        });
    }
    super::print_stdout(&lines.join("\n"))
}

/// `maglev linearize` with chosen inputs and outputs or loop: the model's modes on the
/// terminal (or its JSON), and with `out` its files.
pub fn model(
    scenario_path: &Path,
    at: Option<f64>,
    request: &LinearModelRequest,
    json: bool,
    out: Option<&Path>,
    step_time: Option<f64>,
) -> Result<(), CliError> {
    if let Some(t) = step_time.filter(|t| !(t.is_finite() && *t > 0.0 && *t <= 3600.0)) {
        return Err(CliError(format!(
            "--step-time {t}: a step's length in seconds, above 0 and at most 3600"
        )));
    }
    let scenario = Scenario::read(scenario_path)?;
    let model = linear_model(&scenario, at.map(|t| t + 0.0), request)?;
    let modes = model.modes()?;
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)
            .map_err(|e| CliError(format!("cannot make {}: {e}", dir.display())))?;
        let duration = step_time.unwrap_or_else(|| model.step_duration(&modes));
        maglev_report::write_linear_model(dir, scenario_path, &model, &modes, duration)
            .map_err(|e| CliError(format!("cannot write into {}: {e}", dir.display())))?;
    }
    if json {
        return super::print_stdout(&maglev_report::pretty_json(
            &maglev_report::linear_model_json(scenario_path, &model, &modes),
        ));
    }
    let kind = match model.sample_period {
        Some(ts) => {
            format!("{} at {} Hz", model.kind.description(), maglev_geometry::Num(1.0 / ts))
        }
        None => model.kind.description().to_string(),
    };
    let mut lines = vec![
        format!(
            "linear model of {} at t = {} s ({kind}): {} states; inputs {}; outputs {}; derivatives: {}",
            scenario_path.display(),
            maglev_geometry::Seconds(model.time),
            model.states.len(),
            model.inputs.join(", "),
            model.outputs.join(", "),
            model.method
        ),
        format!(
            "{:>22}  {:>9}  {:>10}  states taking part",
            if model.sample_period.is_some() { "s = ln z / Ts [1/s]" } else { "eigenvalue [1/s]" },
            "damping",
            "freq [Hz]"
        ),
    ];
    for m in &modes {
        let s = if !m.s.re.is_finite() {
            "z = 0".to_string()
        } else if m.s.im == 0.0 {
            format!("{:.3}", m.s.re)
        } else {
            format!("{:.3}±{:.3}j", m.s.re, m.s.im)
        };
        let damping = if m.damping_ratio.is_finite() {
            format!("{:.3}", m.damping_ratio)
        } else {
            "-".into()
        };
        let who: Vec<String> =
            m.participation.iter().map(|(s, p)| format!("{s} {:.0}%", 100.0 * p)).collect();
        let frequency = if m.natural_frequency.is_finite() {
            format!("{:.3}", m.natural_frequency)
        } else {
            "-".to_string()
        };
        lines.push(format!("{s:>22}  {damping:>9}  {frequency:>10}  {}", who.join(", ")));
    }
    if let Some(coupling) = model.coupling {
        lines.push(format!(
            "{} are left out of the sampled loop; their coupling into it: {coupling:.1e} \
             of the largest entry (0: none)",
            maglev_sim::left_out_states(scenario.spans())
        ));
    }
    if let Some(dir) = out {
        lines.push(format!(
            "wrote {}: model.json, model.npz, a.csv, b.csv, c.csv, d.csv, modes.csv, bode.csv, step.csv, \
             bode.svg/png, step.svg/png",
            dir.display()
        ));
    }
    super::print_stdout(&lines.join("\n"))
}
