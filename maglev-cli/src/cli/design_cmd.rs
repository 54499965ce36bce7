//! `maglev design SCENARIO [--json]`: the levitation controller design of a scenario.

use std::path::Path;

use maglev_sim::controller_design;
use maglev_sim::Scenario;

use super::CliError;

fn poles(p: &[nalgebra::Complex<f64>]) -> String {
    p.iter()
        .map(
            |z| {
                if z.im == 0.0 {
                    format!("{:.3}", z.re)
                } else {
                    format!("{:.3}{:+.3}j", z.re, z.im)
                }
            },
        )
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn run(scenario_path: &Path, json: bool) -> Result<(), CliError> {
    let path = scenario_path.display();
    let scenario = Scenario::read(scenario_path)?;
    let d = controller_design(&scenario).map_err(|e| CliError(format!("{path}: {e}")))?;
    if json {
        return super::print_stdout(&maglev_report::pretty_json(&d.to_json()));
    }
    let op = &d.operating_point;
    let g = &d.gains;
    let text = format!(
        "levitation controller design for {path} ({})\n\
         plant: m = {:.3} kg per magnet, f_h = {:.0} N/m, g0 = {} m/s^2\n\
         operating point: air gap {:.3} mm, current linkage {:.2} A ({:.4} A), voltage {:.4} V, lift {:.2} N\n\
         open-loop poles [rad/s]:   {}\n\
         gains: k_s = [{:.6e} V/m, {:.6e} V s/m, {:.6e} V/A], k_r = {:.6e} V/m, k_w = {:.6e} V/m, u_ff = {:.4} V\n\
         closed-loop poles [rad/s]: {}",
        scenario.magnet.name(),
        d.plant.mass,
        d.plant.normal_force_slope,
        d.plant.gravity,
        op.air_gap * 1e3,
        op.current_linkage,
        op.current,
        op.voltage,
        op.lift_force,
        poles(&d.open_loop_poles),
        g.k_s[0],
        g.k_s[1],
        g.k_s[2],
        g.k_r,
        g.k_w,
        g.feed_forward,
        poles(&d.closed_loop_poles),
    );
    super::print_stdout(&text)
}
