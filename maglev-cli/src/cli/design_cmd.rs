//! `maglev design SCENARIO [--json]`: the levitation controller design of a scenario, with the
//! check of its sampled closed loop (refused if unstable, a warning if it decays far slower
//! than the poles asked for).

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

/// `re±imj` for a complex pair, `re` for a real number, with `digits` decimals.
fn pair(z: nalgebra::Complex<f64>, digits: usize) -> String {
    if z.im == 0.0 {
        format!("{:.*}", digits, z.re)
    } else {
        format!("{:.*}±{:.*}j", digits, z.re, digits, z.im.abs())
    }
}

/// The sampled closed loop's lines of the text output: one per real eigenvalue or conjugate
/// pair, with |z| and ln z / T_s, then the spectral radius.
fn sampled_lines(l: &maglev_plant::SampledLoop) -> String {
    let mut lines = vec![format!(
        "sampled closed loop at {} Hz with one sample of delay, DT1 T_d = {} s, P-T1 T_w = {} s \
         (eigenvalues z, |z|, ln z / T_s [rad/s]):",
        l.sample_frequency, l.derivative_time, l.filter_time
    )];
    for (z, s) in l.eigenvalues.iter().zip(l.s_plane()) {
        if z.im < 0.0 {
            continue; // its conjugate is listed
        }
        let s = if s.re.is_finite() { pair(s, 1) } else { "-inf".to_string() };
        lines.push(format!("  z = {:<22} |z| = {:.5}   s = {s}", pair(*z, 5), z.norm()));
    }
    lines.push(format!(
        "spectral radius {:.5} ({}), slowest decay {:.1} rad/s; set-point filter pole {:.5} \
         (outside the loop)",
        l.spectral_radius,
        if l.is_stable() { "< 1: stable" } else { ">= 1: unstable" },
        l.decay_rate(),
        l.set_point_filter_pole()
    ));
    lines.join("\n")
}

pub fn run(scenario_path: &Path, json: bool) -> Result<(), CliError> {
    let path = scenario_path.display();
    let scenario = Scenario::read(scenario_path)?;
    let d = controller_design(&scenario).map_err(|e| CliError(format!("{path}: {e}")))?;
    if let Some(w) = d.sampled_loop_warning() {
        eprintln!("maglev: warning: {path}: field `controller.poles`: {w}");
    }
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
         closed-loop poles [rad/s]: {}\n\
         {}",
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
        d.sampled_loop.as_ref().map_or_else(String::new, sampled_lines),
    );
    super::print_stdout(&text)
}
