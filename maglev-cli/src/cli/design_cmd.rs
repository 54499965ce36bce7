//! `maglev design SCENARIO [--json]`: the levitation controller design of a scenario, with the
//! check of its sampled closed loop (refused if unstable, a warning if it decays far slower
//! than the poles asked for), and the closed loop of every head's controller on the whole
//! vehicle (`maglev_sim::check_whole_loop`: every body, the vehicle linearised levitating at
//! rest at the set point), refused if one of its eigenvalues is outside the unit circle.

use std::path::Path;

use maglev_sim::Scenario;
use maglev_sim::{check_whole_loop, controller_design, is_neutral, ClosedLoop};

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
fn sampled_lines(l: &maglev_plant::control::SampledLoop) -> String {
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

/// The whole vehicle's loop's lines of the text output.
fn whole_lines(l: &ClosedLoop, heads: usize, plant_states: usize, left_out: &str) -> String {
    let spans =
        if l.states.iter().any(|s| s.starts_with("span_mode") || s.starts_with("girder_mode")) {
            ", the spans' modal coordinates and their rates"
        } else {
            ""
        };
    let mut lines = vec![format!(
        "closed loop of all {heads} heads on the whole vehicle ({plant_states} vertical states: \
         z, alpha, beta, joint coordinates, rates, current linkages{spans}; {left_out} left \
         out, coupling {:.1e}), linearised levitating at rest at the set point (ln z / T_s \
         [rad/s]):",
        l.coupling
    )];
    let mut shown = Vec::new();
    for (z, s) in l.eigenvalues.iter().zip(l.s_plane()) {
        if z.im < 0.0 || !s.re.is_finite() {
            continue;
        }
        let s = if is_neutral(z) { "0 (neutral)".to_string() } else { pair(s, 1) };
        shown.push(s);
    }
    lines.push(format!("  {}", shown.join(", ")));
    let neutral = l.neutral_count();
    let radius = l.radius_without_neutral();
    lines.push(format!(
        "spectral radius {radius:.5} ({}){}",
        if radius < 1.0 { "< 1: stable" } else { ">= 1: unstable" },
        if neutral > 0 {
            format!(
                "; {neutral} neutral eigenvalue(s) z = 1: the integrators of {heads} heads on \
                 fewer vertical degrees of freedom"
            )
        } else {
            String::new()
        }
    ));
    lines.join("\n")
}

pub fn run(scenario_path: &Path, json: bool) -> Result<(), CliError> {
    let path = scenario_path.display();
    let scenario = Scenario::read(scenario_path)?;
    let d = controller_design(&scenario).map_err(|e| CliError(format!("{path}: {e}")))?;
    // The whole loop first: a refusal is the one line a failure prints.
    let check = check_whole_loop(&scenario, &d)?;
    if let Some(w) = d.sampled_loop_warning() {
        eprintln!("maglev: warning: {path}: field `controller.poles`: {w}");
    }
    for w in &check.warnings {
        eprintln!("maglev: warning: {path}: {w}");
    }
    let whole = check.closed_loop;
    if json {
        let value = maglev_report::design_json(&scenario, &d, whole.as_ref());
        return super::print_stdout(&maglev_report::pretty_json(&value));
    }
    let op = &d.operating_point;
    let g = &d.gains;
    let text = format!(
        "levitation controller design for {path} ({})\n\
         plant: m = {:.3} kg per magnet, f_h = {:.0} N/m, g0 = {} m/s^2{}\n\
         operating point: air gap {:.3} mm, current linkage {:.2} A ({:.4} A), voltage {:.4} V, lift {:.2} N\n\
         open-loop poles [rad/s]:   {}\n\
         gains: k_s = [{:.6e} V/m, {:.6e} V s/m, {:.6e} V/A], k_r = {:.6e} V/m, k_w = {:.6e} V/m, u_ff = {:.4} V\n\
         closed-loop poles [rad/s]: {}\n\
         {}{}",
        scenario.magnet().name(),
        d.plant.mass,
        d.plant.normal_force_slope,
        d.plant.gravity,
        d.suspension.map_or_else(String::new, |s| format!(
            "\nsuspension: the magnet's {:.3} kg module on {:.0} N/m and {:.0} N s/m under {:.3} kg of \
             the carriage (two-mass design: the requested poles exact, the carriage's bounce \
             where the gains put it)",
            s.module_mass, s.stiffness, s.damping, s.carried_mass
        )),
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
        whole.as_ref().map_or_else(String::new, |(lin, l)| {
            let plant_states = l.states.len() - 4 * lin.inputs.len();
            let left_out = maglev_sim::left_out_states(scenario.spans());
            format!("\n{}", whole_lines(l, lin.inputs.len(), plant_states, left_out))
        }),
    );
    super::print_stdout(&text)
}
