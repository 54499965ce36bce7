//! `maglev linearize SCENARIO [--at TIME] [--json]`: the whole vehicle linearised where the
//! scenario has taken it at TIME (default: its end): x' = A x + B u, y = C x with the state
//! Y, Yd and the coils' current linkages, the coil voltages as inputs and the air gaps as
//! outputs, and the eigenvalues of A, from the plant's exact Jacobian
//! (`maglev_sim::Simulation::plant_jacobian`).

use std::path::Path;

use maglev_sim::{linearise_scenario, Scenario};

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
