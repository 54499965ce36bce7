//! Linear analysis as `linmod` does it: the vehicle at an operating point with chosen inputs and
//! outputs, open loop (continuous time) or closed with every head's sampled controller (the
//! discrete-time loop the vehicle really has), its modes, frequency response and step response.
//!
//! Open loop, x' = A x + B u, y = C x + D u: x = \[Y, Yd, theta\] (and on flexible spans
//! their modal coordinates and rates) and A the plant's exact
//! Jacobian ([`crate::Linearisation`]); the inputs are columns of the same Jacobian: a coil's
//! voltage (`voltage.NAME`, V), a force at a point in its body's axes (`force.POINT.x`, `.y`,
//! `.z`, N) or the drive's thrust (`propulsion_force`, N).
//!
//! Closed loop, x_k+1 = A x_k + B u_k, y_k = C x_k + D u_k at the controllers' sample period
//! T_s: the transition matrix of [`crate::closed_loop`] (the plant's vertical subsystem held
//! over each sample, and per head the previous gap, the DT1 velocity estimate, the integral
//! and the voltage applied one sample late), the inputs held over each sample. A force or a
//! voltage (added to the amplifier's) enters through the plant's zero-order hold; a set point
//! (`set_point`, every head's; `set_point.NAME`, one head's; m) through each head's P-T1
//! set-point filter, whose states are added for it (`filtered_set_point.NAME`).
//!
//! `LoopKind::ClosedContinuous` is the closed loop's continuous approximation: the controllers'
//! law as designed, u = -k1 delta - k2 delta' - k3 theta + k_r x_I with the gap rate exact,
//! without the sampling, the delay or the velocity filter, on every state of the plant.
//!
//! Outputs, any loop: any state by its name; `air_gap.NAME`, `lateral_offset.NAME` (m),
//! `speed` (m/s) and `vertical_acceleration` (z'', m/s^2, with its direct feedthrough D) by
//! the same exact Jacobian; closed loop also `voltage.NAME`, the voltage applied (V).
//!
//! [`LinearModel::modes`] gives each eigenvalue with its damping ratio, natural frequency and
//! the states that take part in it (participation factors |v_k w_k|, the right and left
//! eigenvectors' products: dimensionless, so metres, radians and ampere-turns compare).

use maglev_dynamics::{DMatrix, DVector};
use nalgebra::Complex;

use crate::linearize::{eigenvalues, exact_jacobian, operating_simulation, LinearisationError};
use crate::{closed_loop, controller_design, PlantJacobian, Scenario};

/// Which loop [`linear_model`] linearises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoopKind {
    /// The plant alone, continuous time.
    #[default]
    Open,
    /// The plant with every head's sampled controller, discrete time.
    Closed,
    /// The continuous approximation of the closed loop: the controllers' law without sampling,
    /// delay or velocity filter (the gap rate exact), as their gains were designed.
    ClosedContinuous,
}

/// A linear model of the vehicle at an operating point (module documentation).
#[derive(Debug, Clone)]
pub struct LinearModel {
    /// The operating point's time \[s\].
    pub time: f64,
    /// Which loop it is.
    pub kind: LoopKind,
    /// `None` for the continuous x' = A x + B u; `Some(T_s)` \[s\] for the discrete
    /// x_k+1 = A x_k + B u_k.
    pub sample_period: Option<f64>,
    /// State names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
    /// The inputs' units.
    pub input_units: Vec<&'static str>,
    /// The outputs' units.
    pub output_units: Vec<&'static str>,
    /// A (n x n).
    pub a: DMatrix<f64>,
    /// B (n x inputs).
    pub b: DMatrix<f64>,
    /// C (outputs x n).
    pub c: DMatrix<f64>,
    /// D (outputs x inputs).
    pub d: DMatrix<f64>,
    /// How the plant's Jacobian was computed ([`crate::Linearisation::method`]).
    pub method: &'static str,
    /// The sampled closed loop only: how strongly the states it leaves out (x, y, gamma and
    /// their rates, and the spans' sideways modes: [`crate::left_out_states`]) couple into the ones it keeps ([`crate::ClosedLoop::coupling`]), or the
    /// inputs and outputs chosen lean on them (their share, at most 1 %), whichever is larger.
    pub coupling: Option<f64>,
}

/// One eigenvalue of a [`LinearModel`] with what it means.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// The eigenvalue of A: s \[1/s\] (continuous) or z (discrete).
    pub eigenvalue: Complex<f64>,
    /// Its continuous-time equivalent s = ln z / T_s for a discrete model \[1/s\]; real part
    /// -inf for z = 0.
    pub s: Complex<f64>,
    /// Damping ratio -Re s / |s| (1 for a real stable pole, negative if unstable; NaN at s = 0).
    pub damping_ratio: f64,
    /// Natural frequency |s| / 2 pi \[Hz\].
    pub natural_frequency: f64,
    /// The states that take part most, with their participation factors (summing to 1 over
    /// all states), largest first: those of at least 5 %, at most five.
    pub participation: Vec<(String, f64)>,
}

/// What [`linear_model`] builds: which loop, and the inputs and outputs by name or pattern
/// (`*` matches any text).
#[derive(Debug, Clone)]
pub struct LinearModelRequest {
    /// Open or closed loop.
    pub kind: LoopKind,
    /// Input names or patterns (default: `voltage.*`).
    pub inputs: Vec<String>,
    /// Output names or patterns (default: `air_gap.*`).
    pub outputs: Vec<String>,
}

impl Default for LinearModelRequest {
    fn default() -> LinearModelRequest {
        LinearModelRequest {
            kind: LoopKind::Open,
            inputs: vec!["voltage.*".to_string()],
            outputs: vec!["air_gap.*".to_string()],
        }
    }
}

/// True if `name` matches `pattern`, where `*` matches any text (and nothing else is special):
/// how the command line chooses columns, inputs and outputs (`air_gap.*`).
pub fn name_matches(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !name.starts_with(first) || name.len() < first.len() + last.len() || !name.ends_with(last) {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    for part in &parts[1..parts.len() - 1] {
        match rest.find(part) {
            Some(at) => rest = &rest[at + part.len()..],
            None => return false,
        }
    }
    true
}

/// The names of `available` that the patterns choose, in the patterns' order; an error naming
/// a pattern that chooses none.
fn choose(
    patterns: &[String],
    available: &[String],
    what: &str,
) -> Result<Vec<usize>, LinearisationError> {
    let mut chosen = Vec::new();
    for pattern in patterns {
        let found: Vec<usize> =
            (0..available.len()).filter(|&i| name_matches(pattern, &available[i])).collect();
        if found.is_empty() {
            let shown: Vec<&str> = available.iter().take(40).map(String::as_str).collect();
            let more = if available.len() > shown.len() { ", ..." } else { "" };
            return Err(LinearisationError::failed(format!(
                "no {what} matches `{pattern}`; the {what}s are: {}{more}",
                shown.join(", ")
            )));
        }
        for i in found {
            if !chosen.contains(&i) {
                chosen.push(i);
            }
        }
    }
    Ok(chosen)
}

/// The unit of a state, input or output by its name.
fn unit_of(name: &str) -> &'static str {
    let (quantity, _) = name.split_once('.').unwrap_or((name, ""));
    match quantity {
        "x" | "y" | "z" | "air_gap" | "lateral_offset" | "previous_gap" | "set_point"
        | "filtered_set_point" | "integral" => "m",
        "alpha" | "beta" | "gamma" => "rad",
        "x'" | "y'" | "z'" | "speed" | "velocity_estimate" => "m/s",
        "alpha'" | "beta'" | "gamma'" => "rad/s",
        "current_linkage" => "A",
        // A simply supported span's modal coordinates are deflections per unit sine, and their
        // rates (a girder's modes are at unit modal mass: m kg^(1/2), left "-").
        "span_mode" | "lateral_span_mode" => "m",
        "span_mode_rate" | "lateral_span_mode_rate" => "m/s",
        "voltage" | "applied_voltage" => "V",
        "force" | "propulsion_force" => "N",
        "vertical_acceleration" => "m/s^2",
        // A joint's coordinate is in m or rad by its kind, which its name does not say.
        _ => "-",
    }
}

/// A column of the plant's inputs (n entries: x' per unit of the input) and, for the direct
/// feedthrough of `vertical_acceleration`, z'' per unit.
fn plant_input_columns(
    jacobian: &PlantJacobian,
    geometry: &maglev_geometry::Geometry,
    heads: &[String],
    coordinates: usize,
) -> (Vec<String>, Vec<DVector<f64>>) {
    let n = jacobian.a.nrows();
    let mut names = Vec::new();
    let mut columns = Vec::new();
    for (h, head) in heads.iter().enumerate() {
        names.push(format!("voltage.{head}"));
        columns.push(jacobian.b.column(h).clone_owned());
    }
    names.push("propulsion_force".to_string());
    columns.push(jacobian.thrust.column(0).clone_owned());
    for (p, point) in geometry.points().iter().enumerate() {
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            let column = 3 * p + k;
            if column >= jacobian.accelerations_by_point_forces.ncols() {
                continue;
            }
            let mut x = DVector::zeros(n);
            for i in 0..coordinates {
                x[coordinates + i] = jacobian.accelerations_by_point_forces[(i, column)];
            }
            names.push(format!("force.{}.{axis}", point.name));
            columns.push(x);
        }
    }
    (names, columns)
}

/// The output rows of the plant's state x (n entries each) by name, with their direct
/// feedthrough from x' (`vertical_acceleration` is a row of x' itself: `Some(row)`).
fn plant_output_rows(
    jacobian: &PlantJacobian,
    states: &[String],
    heads: &[String],
) -> Vec<(String, DVector<f64>, Option<usize>)> {
    let n = states.len();
    let mut rows = Vec::new();
    for (i, name) in states.iter().enumerate() {
        let mut e = DVector::zeros(n);
        e[i] = 1.0;
        rows.push((name.clone(), e, None));
    }
    for (h, head) in heads.iter().enumerate() {
        rows.push((format!("air_gap.{head}"), jacobian.c.row(h).transpose(), None));
    }
    for (h, head) in heads.iter().enumerate() {
        rows.push((
            format!("lateral_offset.{head}"),
            jacobian.lateral_offsets.row(h).transpose(),
            None,
        ));
    }
    rows.push(("speed".to_string(), jacobian.speed.row(0).transpose(), None));
    if let Some(z_rate) = states.iter().position(|s| s == "z'") {
        rows.push((
            "vertical_acceleration".to_string(),
            jacobian.a.row(z_rate).transpose(),
            Some(z_rate),
        ));
    }
    rows
}

/// The scenario simulated to `at` (default: its end) and linearised there with the inputs and
/// outputs of `request` (module documentation). Refused where [`crate::linearise_scenario`]
/// refuses, and for an input or output no name matches (the error lists the names).
pub fn linear_model(
    scenario: &Scenario,
    at: Option<f64>,
    request: &LinearModelRequest,
) -> Result<LinearModel, LinearisationError> {
    if request.kind != LoopKind::Open && scenario.controller.zero_power.enabled {
        return Err(LinearisationError::failed(format!(
            "{}: field `controller.zero_power`: the zero-power outer loop, which moves the set \
             point, is not in the closed loop's linear model; linearise with it off, or the open \
             loop",
            scenario.file.display()
        )));
    }
    if scenario.irregularity().is_some_and(|r| r.joints().is_some()) {
        return Err(LinearisationError::failed(format!(
            "{}: field `guideway.irregularity.joints`: the linear model of chosen inputs and \
             outputs or loop (`maglev linearize --loop/--inputs/--outputs/--out`) is of a \
             vehicle on rails without joints only so far (its exact Jacobian has no derivatives \
             of their steps and gaps); `maglev linearize` without them and `maglev design` take \
             them",
            scenario.file.display()
        )));
    }
    let mut sim = operating_simulation(scenario, at)?;
    let (jacobian, method) = exact_jacobian(scenario, &mut sim)?;
    let lin = sim
        .linearisation_from((jacobian.a.clone(), jacobian.b.clone(), jacobian.c.clone()), method)
        .map_err(|e| e.in_file(scenario))?;
    let heads: Vec<String> = sim.plant().heads().iter().map(|h| h.name.clone()).collect();
    let coordinates = sim.plant().coordinate_count();
    let (input_names, input_columns) =
        plant_input_columns(&jacobian, &scenario.geometry, &heads, coordinates);
    let rows = plant_output_rows(&jacobian, &lin.states, &heads);
    let parts = PlantParts {
        scenario,
        lin: &lin,
        gap_rates: &jacobian.gap_rates,
        heads: &heads,
        input_names: &input_names,
        input_columns: &input_columns,
        rows: &rows,
    };
    let model = match request.kind {
        LoopKind::Open => {
            if let Some(set_point) = request.inputs.iter().find(|i| i.starts_with("set_point")) {
                return Err(LinearisationError::failed(format!(
                    "the input `{set_point}` is the controllers', which the open loop has not: \
                     use `--loop closed` or `closed-continuous`"
                )));
            }
            let inputs = choose(&request.inputs, &input_names, "input")?;
            let names: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
            let outputs = choose(&request.outputs, &names, "output")?;
            let n = lin.states.len();
            let b = DMatrix::from_fn(n, inputs.len(), |i, j| input_columns[inputs[j]][i]);
            let c = DMatrix::from_fn(outputs.len(), n, |i, j| rows[outputs[i]].1[j]);
            let d =
                DMatrix::from_fn(outputs.len(), inputs.len(), |i, j| match rows[outputs[i]].2 {
                    Some(row) => input_columns[inputs[j]][row],
                    None => 0.0,
                });
            LinearModel {
                time: lin.time,
                kind: LoopKind::Open,
                sample_period: None,
                states: lin.states.clone(),
                inputs: inputs.iter().map(|&i| input_names[i].clone()).collect(),
                outputs: outputs.iter().map(|&i| rows[i].0.clone()).collect(),
                input_units: Vec::new(),
                output_units: Vec::new(),
                a: lin.a.clone(),
                b,
                c,
                d,
                method,
                coupling: None,
            }
        }
        LoopKind::Closed => closed_model(&parts, request)?,
        LoopKind::ClosedContinuous => continuous_closed_model(&parts, request)?,
    };
    let input_units = model.inputs.iter().map(|n| unit_of(n)).collect();
    let output_units = model.outputs.iter().map(|n| unit_of(n)).collect();
    Ok(LinearModel { input_units, output_units, ..model })
}

/// What both closed loops are built from: the plant's linearisation, its heads, its inputs'
/// columns and its outputs' rows.
struct PlantParts<'a> {
    scenario: &'a Scenario,
    lin: &'a crate::Linearisation,
    /// ∂(air gaps' rates)/∂x ([`crate::PlantJacobian::gap_rates`]).
    gap_rates: &'a DMatrix<f64>,
    heads: &'a [String],
    input_names: &'a [String],
    input_columns: &'a [DVector<f64>],
    rows: &'a [(String, DVector<f64>, Option<usize>)],
}

impl PlantParts<'_> {
    /// The inputs a closed loop takes, the plant's then the set points (every head's, each
    /// head's), and those `request` chooses.
    fn loop_inputs(
        &self,
        request: &LinearModelRequest,
    ) -> Result<(Vec<String>, Vec<usize>), LinearisationError> {
        let mut names: Vec<String> = self.input_names.to_vec();
        names.push("set_point".to_string());
        names.extend(self.heads.iter().map(|h| format!("set_point.{h}")));
        let inputs = choose(&request.inputs, &names, "input")?;
        Ok((names, inputs))
    }
}

/// An output row per state of a loop of `size` states: each state itself.
fn state_rows(size: usize) -> Vec<(DVector<f64>, Option<usize>)> {
    (0..size)
        .map(|i| {
            let mut e = DVector::zeros(size);
            e[i] = 1.0;
            (e, None)
        })
        .collect()
}

/// The largest share of an input's column or an output's row on the states the sampled
/// closed loop leaves out that it accepts (relative to the column's or row's largest entry).
const MOST_LEFT_OUT: f64 = 1e-2;

/// The closed loop's model (module documentation).
fn closed_model(
    parts: &PlantParts<'_>,
    request: &LinearModelRequest,
) -> Result<LinearModel, LinearisationError> {
    let PlantParts { scenario, lin, heads, input_names, input_columns, rows, .. } = *parts;
    let design = controller_design(scenario)?;
    let settings = &scenario.controller;
    let cl = closed_loop(lin, &design, settings).map_err(|e| e.in_file(scenario))?;
    let h_count = heads.len();
    let kept_count = cl.states.len() - 4 * h_count;
    let kept: Vec<usize> = cl.states[..kept_count]
        .iter()
        .map(|s| lin.states.iter().position(|t| t == s).unwrap_or(0))
        .collect();
    let ts = cl.sample_period;
    let (names, inputs) = parts.loop_inputs(request)?;
    let plant_inputs = input_names.len();
    let set_points = inputs.iter().any(|&i| i >= plant_inputs);
    let base = cl.states.len();
    let size = base + if set_points { h_count } else { 0 };
    let mut a = DMatrix::zeros(size, size);
    a.view_mut((0, 0), (base, base)).copy_from(&cl.transition_matrix);
    let mut states = cl.states.clone();
    let filter_pole = (-ts / settings.filter_time).exp();
    if set_points {
        let gains = &design.gains;
        for (h, head) in heads.iter().enumerate() {
            let filtered = base + h;
            let (integral, voltage) = (kept_count + 4 * h + 2, kept_count + 4 * h + 3);
            states.push(format!("filtered_set_point.{head}"));
            a[(filtered, filtered)] = filter_pole;
            a[(integral, filtered)] = ts / gains.integral_time;
            a[(voltage, filtered)] = gains.k_w;
        }
    }
    // An input or output that acts on the states the sampled loop leaves out (x, y, gamma and
    // their rates, and the spans' sideways modes) would be cut there: refused, naming the loops that have them.
    let dropped: Vec<usize> = (0..lin.states.len()).filter(|i| !kept.contains(i)).collect();
    // How much of a column or row lies on them, relative to its largest entry: up to 1 % is
    // the approximation's, like the coupling of A it reports; more is refused.
    let weight_on_dropped = |v: &DVector<f64>| {
        let largest = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let on_dropped = dropped.iter().fold(0.0f64, |m, &i| m.max(v[i].abs()));
        if largest > 0.0 {
            on_dropped / largest
        } else {
            0.0
        }
    };
    let mut coupling = cl.coupling;
    let mut leans_on_dropped = |v: &DVector<f64>| {
        let weight = weight_on_dropped(v);
        coupling = coupling.max(weight.min(MOST_LEFT_OUT));
        weight > MOST_LEFT_OUT
    };
    let refuse = |what: &str, name: &str, weight: f64| {
        LinearisationError::failed(format!(
            "the {what} `{name}` acts on x, y, gamma or the spans' sideways modes ({:.0} % of \
             its largest entry, more than the {:.0} % allowed), which the sampled closed loop \
             leaves out (it is taken on the vertical subsystem: z, alpha, beta, the joints, the \
             current linkages, the spans' vertical modes); use `--loop closed-continuous` or \
             `open`",
            100.0 * weight,
            100.0 * MOST_LEFT_OUT
        ))
    };
    for &input in inputs.iter().filter(|&&i| i < plant_inputs) {
        if leans_on_dropped(&input_columns[input]) {
            return Err(refuse("input", &names[input], weight_on_dropped(&input_columns[input])));
        }
    }
    let a_kept = DMatrix::from_fn(kept_count, kept_count, |i, j| lin.a[(kept[i], kept[j])]);
    let mut b = DMatrix::zeros(size, inputs.len());
    for (j, &input) in inputs.iter().enumerate() {
        if input < plant_inputs {
            let column = DVector::from_fn(kept_count, |i, _| input_columns[input][kept[i]]);
            let (_, held) = maglev_plant::control::zero_order_hold(&a_kept, &column, ts)
                .map_err(|e| LinearisationError::failed(e.to_string()))?;
            b.view_mut((0, j), (kept_count, 1)).copy_from(&held);
        } else if input == plant_inputs {
            for h in 0..h_count {
                b[(base + h, j)] = 1.0 - filter_pole;
            }
        } else {
            b[(base + input - plant_inputs - 1, j)] = 1.0 - filter_pole;
        }
    }
    // Outputs: the closed loop's states, the plant's outputs on the kept states, the voltages.
    let mut out_names: Vec<String> = states.clone();
    let mut out_rows = state_rows(size);
    let mut leaning: Vec<(&str, f64)> = Vec::new();
    for (name, row, feedthrough) in rows.iter().skip(lin.states.len()) {
        leaning.push((name, weight_on_dropped(row)));
        let mut r = DVector::zeros(size);
        for (i, &k) in kept.iter().enumerate() {
            r[i] = row[k];
        }
        if let Some(x_rate) = *feedthrough {
            // z'' also depends on the voltage applied now, a state of the loop.
            for h in 0..h_count {
                r[kept_count + 4 * h + 3] = lin.b[(x_rate, h)];
            }
        }
        out_names.push(name.clone());
        out_rows.push((r, *feedthrough));
    }
    for (h, head) in heads.iter().enumerate() {
        let mut r = DVector::zeros(size);
        r[kept_count + 4 * h + 3] = 1.0;
        out_names.push(format!("voltage.{head}"));
        out_rows.push((r, None));
    }
    let outputs = choose(&request.outputs, &out_names, "output")?;
    for name in outputs.iter().map(|&i| out_names[i].as_str()) {
        if let Some(&(_, weight)) = leaning.iter().find(|(n, _)| *n == name) {
            if weight > MOST_LEFT_OUT {
                return Err(refuse("output", name, weight));
            }
            coupling = coupling.max(weight);
        }
    }
    let c = DMatrix::from_fn(outputs.len(), size, |i, j| out_rows[outputs[i]].0[j]);
    let d = DMatrix::from_fn(outputs.len(), inputs.len(), |i, j| {
        let name = &out_names[outputs[i]];
        let input = inputs[j];
        match out_rows[outputs[i]].1 {
            Some(x_rate) if input < plant_inputs => input_columns[input][x_rate],
            _ if input < plant_inputs && *name == names[input] => 1.0,
            _ => 0.0,
        }
    });
    Ok(LinearModel {
        coupling: Some(coupling),
        time: lin.time,
        kind: LoopKind::Closed,
        sample_period: Some(ts),
        states,
        inputs: inputs.iter().map(|&i| names[i].clone()).collect(),
        outputs: outputs.iter().map(|&i| out_names[i].clone()).collect(),
        input_units: Vec::new(),
        output_units: Vec::new(),
        a,
        b,
        c,
        d,
        method: lin.method,
    })
}

/// The continuous approximation of the closed loop (module documentation): per head
/// u = -k1 delta - k2 delta' - k3 theta + k_r x_I (+ k_w w_f), x_I' = (w_f - delta) / T_i and,
/// for a set-point input, the filter w_f' = (w - w_f) / T_w; delta' the gap rate's exact row
/// ([`crate::PlantJacobian::gap_rates`]: C A at rest, but a moving head's rate also changes
/// with its place). Every state of the plant is kept.
fn continuous_closed_model(
    parts: &PlantParts<'_>,
    request: &LinearModelRequest,
) -> Result<LinearModel, LinearisationError> {
    let PlantParts { scenario, lin, heads, input_names, input_columns, rows, .. } = *parts;
    let design = controller_design(scenario)?;
    let gains = &design.gains;
    let [k1, k2, k3] = gains.k_s;
    let (h_count, n) = (heads.len(), lin.states.len());
    let (names, inputs) = parts.loop_inputs(request)?;
    let plant_inputs = input_names.len();
    let set_points = inputs.iter().any(|&i| i >= plant_inputs);
    let size = n + h_count + if set_points { h_count } else { 0 };
    // The current linkages follow Y and Yd (the spans' states, if any, come after them).
    let first_theta = 2 * scenario.geometry().coordinate_count();
    let theta = |h: usize| first_theta + h;
    debug_assert!(lin.states[theta(0)].starts_with("current_linkage."), "{:?}", lin.states);
    // The voltage of head h as a row over the loop's state.
    // What the controller measures: the sensor's gain times the gap.
    let sensed = &lin.c * scenario.controller.gap_sensor_gain;
    let gap_rate = parts.gap_rates * scenario.controller.gap_sensor_gain;
    let voltage_row = |h: usize| {
        let mut r = DVector::zeros(size);
        for j in 0..n {
            r[j] = -k1 * sensed[(h, j)] - k2 * gap_rate[(h, j)];
        }
        r[theta(h)] -= k3;
        r[n + h] = gains.k_r;
        if set_points {
            r[n + h_count + h] = gains.k_w;
        }
        r
    };
    let mut a = DMatrix::zeros(size, size);
    a.view_mut((0, 0), (n, n)).copy_from(&lin.a);
    let mut states = lin.states.clone();
    for (h, head) in heads.iter().enumerate() {
        let row = voltage_row(h);
        for i in 0..n {
            for j in 0..size {
                a[(i, j)] += lin.b[(i, h)] * row[j];
            }
        }
        for j in 0..n {
            a[(n + h, j)] = -sensed[(h, j)] / gains.integral_time;
        }
        states.push(format!("integral.{head}"));
    }
    if set_points {
        let filter_time = scenario.controller.filter_time;
        for (h, head) in heads.iter().enumerate() {
            let filtered = n + h_count + h;
            a[(n + h, filtered)] = 1.0 / gains.integral_time;
            a[(filtered, filtered)] = -1.0 / filter_time;
            states.push(format!("filtered_set_point.{head}"));
        }
    }
    let mut b = DMatrix::zeros(size, inputs.len());
    for (j, &input) in inputs.iter().enumerate() {
        if input < plant_inputs {
            b.view_mut((0, j), (n, 1)).copy_from(&input_columns[input]);
        } else {
            let filter_time = scenario.controller.filter_time;
            for h in 0..h_count {
                if input == plant_inputs || input - plant_inputs - 1 == h {
                    b[(n + h_count + h, j)] = 1.0 / filter_time;
                }
            }
        }
    }
    // Outputs: the loop's states, the plant's outputs (their x' rows with the loop closed),
    // the voltages.
    let mut out_names: Vec<String> = states.clone();
    let mut out_rows = state_rows(size);
    for (name, row, feedthrough) in rows.iter().skip(n) {
        let r = match *feedthrough {
            Some(x_rate) => a.row(x_rate).transpose(),
            None => {
                let mut r = DVector::zeros(size);
                r.rows_mut(0, n).copy_from(row);
                r
            }
        };
        out_names.push(name.clone());
        out_rows.push((r, *feedthrough));
    }
    for (h, head) in heads.iter().enumerate() {
        out_names.push(format!("voltage.{head}"));
        out_rows.push((voltage_row(h), None));
    }
    let outputs = choose(&request.outputs, &out_names, "output")?;
    let c = DMatrix::from_fn(outputs.len(), size, |i, j| out_rows[outputs[i]].0[j]);
    let d = DMatrix::from_fn(outputs.len(), inputs.len(), |i, j| {
        let input = inputs[j];
        match out_rows[outputs[i]].1 {
            Some(x_rate) => b[(x_rate, j)],
            _ if input < plant_inputs && out_names[outputs[i]] == names[input] => 1.0,
            _ => 0.0,
        }
    });
    Ok(LinearModel {
        time: lin.time,
        kind: LoopKind::ClosedContinuous,
        sample_period: None,
        states,
        inputs: inputs.iter().map(|&i| names[i].clone()).collect(),
        outputs: outputs.iter().map(|&i| out_names[i].clone()).collect(),
        input_units: Vec::new(),
        output_units: Vec::new(),
        a,
        b,
        c,
        d,
        method: lin.method,
        coupling: None,
    })
}

impl LoopKind {
    /// Its name on the command line and in the JSON: `open`, `closed`, `closed-continuous`.
    pub fn name(self) -> &'static str {
        match self {
            LoopKind::Open => "open",
            LoopKind::Closed => "closed",
            LoopKind::ClosedContinuous => "closed-continuous",
        }
    }

    /// In words: `open loop`, `closed loop, sampled`, `closed loop, continuous approximation`.
    pub fn description(self) -> &'static str {
        match self {
            LoopKind::Open => "open loop",
            LoopKind::Closed => "closed loop, sampled",
            LoopKind::ClosedContinuous => "closed loop, continuous approximation",
        }
    }
}

impl LinearModel {
    /// The modes: every eigenvalue of A with its damping, frequency and participation, the
    /// least stable first (by the real part of s), each complex pair once (positive imaginary
    /// part).
    pub fn modes(&self) -> Result<Vec<Mode>, LinearisationError> {
        let values = eigenvalues(&self.a).ok_or_else(|| {
            LinearisationError::failed("the eigenvalues of the linear model were not found")
        })?;
        let a = self.a.map(|v| Complex::new(v, 0.0));
        let mut modes: Vec<Mode> = values
            .into_iter()
            .filter(|z| z.im >= 0.0)
            .map(|z| {
                let s = match self.sample_period {
                    None => z,
                    // A neutral mode (an integrator the vehicle cannot tell from another) is at
                    // s = 0, not at the rounding error's side of it.
                    Some(_) if crate::is_neutral(&z) => Complex::new(0.0, 0.0),
                    Some(_) if z.norm() <= 1e-12 => Complex::new(f64::NEG_INFINITY, 0.0),
                    Some(ts) => Complex::new(z.norm().ln(), z.im.atan2(z.re)) / ts,
                };
                // A rigid-body mode at rounding error's distance from s = 0 is at 0.
                let s = if s.norm() < 1e-9 { Complex::new(0.0, 0.0) } else { s };
                let magnitude = s.norm();
                let damping_ratio = if magnitude > 0.0 && magnitude.is_finite() {
                    -s.re / magnitude
                } else {
                    f64::NAN
                };
                Mode {
                    eigenvalue: z,
                    s,
                    damping_ratio,
                    natural_frequency: magnitude / std::f64::consts::TAU,
                    participation: participation(&a, z, &self.states),
                }
            })
            .collect();
        modes.sort_by(|x, y| y.s.re.total_cmp(&x.s.re).then(x.s.im.total_cmp(&y.s.im)));
        Ok(modes)
    }

    /// G at each frequency \[Hz\]: outputs x inputs, G = C (s I - A)^-1 B + D with s = j 2 pi f,
    /// or z = e^(j 2 pi f T_s) for a discrete model. `None` where s (or z) is an eigenvalue.
    pub fn frequency_response(&self, frequencies: &[f64]) -> Vec<Option<DMatrix<Complex<f64>>>> {
        let n = self.a.nrows();
        let a = self.a.map(|v| Complex::new(v, 0.0));
        let b = self.b.map(|v| Complex::new(v, 0.0));
        let c = self.c.map(|v| Complex::new(v, 0.0));
        let d = self.d.map(|v| Complex::new(v, 0.0));
        frequencies
            .iter()
            .map(|&f| {
                let w = std::f64::consts::TAU * f;
                let point = match self.sample_period {
                    None => Complex::new(0.0, w),
                    Some(ts) => Complex::new(0.0, w * ts).exp(),
                };
                let m = DMatrix::from_diagonal_element(n, n, point) - &a;
                let x = m.lu().solve(&b)?;
                Some(&c * x + &d)
            })
            .collect()
    }

    /// The response of every output to a unit step of input `input` at t = 0 from the
    /// operating point: `(times [s], outputs x times)`, at `samples` + 1 instants over
    /// `duration` (a discrete model at its own samples, `duration` rounded to them).
    pub fn step_response(
        &self,
        input: usize,
        duration: f64,
        samples: usize,
    ) -> Result<(Vec<f64>, DMatrix<f64>), LinearisationError> {
        let (step, phi, gamma, count) = match self.sample_period {
            Some(ts) => {
                let count = ((duration / ts).round() as usize).max(1);
                (ts, self.a.clone(), self.b.column(input).clone_owned(), count)
            }
            None => {
                let dt = duration / samples.max(1) as f64;
                let (phi, gamma) = held_over(&self.a, &self.b.column(input).clone_owned(), dt)?;
                (dt, phi, gamma, samples.max(1))
            }
        };
        let mut x = DVector::zeros(self.a.nrows());
        let mut y = DMatrix::zeros(self.outputs.len(), count + 1);
        let feedthrough = self.d.column(input).clone_owned();
        let times = (0..=count).map(|k| k as f64 * step).collect();
        for k in 0..=count {
            y.set_column(k, &(&self.c * &x + &feedthrough));
            x = &phi * &x + &gamma;
        }
        Ok((times, y))
    }

    /// A step response's length that shows the model: five time constants of its slowest
    /// decaying mode, or three of its fastest growing one if it is unstable, within 10 ms to
    /// 10 s (1 s if no mode sets one).
    pub fn step_duration(&self, modes: &[Mode]) -> f64 {
        let growing = modes.iter().map(|m| m.s.re).filter(|&r| r > 1e-9).fold(0.0, f64::max);
        if growing > 0.0 {
            return (3.0 / growing).clamp(0.01, 10.0);
        }
        let slowest = modes
            .iter()
            .map(|m| -m.s.re)
            .filter(|&r| r > 1e-6 && r.is_finite())
            .fold(f64::INFINITY, f64::min);
        if slowest.is_finite() {
            (5.0 / slowest).clamp(0.01, 10.0)
        } else {
            1.0
        }
    }
}

/// The zero-order hold of x' = A x + b u over `dt`: e^(A dt) and its integral times b. A stiff
/// loop (a closed loop's current modes, 1e4 1/s and more) over a step of the response's
/// length is computed over `dt / 2^k`, where the exponential is accurate, and doubled `k`
/// times: Phi(2h) = Phi(h)^2, Gamma(2h) = Phi(h) Gamma(h) + Gamma(h).
fn held_over(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DVector<f64>), LinearisationError> {
    let largest = a.amax().max(b.amax());
    let mut halvings = 0;
    while largest * dt / 2f64.powi(halvings) > 1e3 && halvings < 60 {
        halvings += 1;
    }
    let (mut phi, mut gamma) =
        maglev_plant::control::zero_order_hold(a, b, dt / 2f64.powi(halvings))
            .map_err(|e| LinearisationError::failed(e.to_string()))?;
    for _ in 0..halvings {
        gamma = &phi * &gamma + &gamma;
        phi = &phi * &phi;
    }
    Ok((phi, gamma))
}

/// The participation of each state in the mode of eigenvalue `z` of `a`: |v_k w_k| over the
/// sum, v and w the right and left eigenvectors (by inverse iteration), the largest five of at
/// least 5 %.
fn participation(
    a: &DMatrix<Complex<f64>>,
    z: Complex<f64>,
    states: &[String],
) -> Vec<(String, f64)> {
    let n = a.nrows();
    // The products v_k w_k do not change under a diagonal similarity D^-1 A D (v becomes
    // D^-1 v, w becomes D w), so the iteration runs on the balanced matrix, whose entries
    // (gains of 1e8 V/m beside 1e-3 m) no longer swamp each other in the solves.
    let a = &balanced(a);
    let right = eigenvector(a, z);
    let left = eigenvector(&a.transpose(), z);
    let (Some(v), Some(w)) = (right, left) else { return Vec::new() };
    let products: Vec<f64> = (0..n).map(|k| (v[k] * w[k]).norm()).collect();
    let total: f64 = products.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return Vec::new();
    }
    let mut shares: Vec<(String, f64)> =
        states.iter().cloned().zip(products.iter().map(|p| p / total)).collect();
    shares.sort_by(|x, y| y.1.total_cmp(&x.1));
    shares.into_iter().filter(|(_, p)| *p >= 0.05).take(5).collect()
}

/// `a` balanced by a diagonal similarity of powers of two (after Parlett and Reinsch): each
/// state's row and column brought to about the same size.
fn balanced(a: &DMatrix<Complex<f64>>) -> DMatrix<Complex<f64>> {
    let n = a.nrows();
    let mut b = a.clone();
    for _ in 0..20 {
        let mut changed = false;
        for i in 0..n {
            let column: f64 = (0..n).filter(|&k| k != i).map(|k| b[(k, i)].norm()).sum();
            let row: f64 = (0..n).filter(|&k| k != i).map(|k| b[(i, k)].norm()).sum();
            if !(column > 0.0 && row > 0.0 && column.is_finite() && row.is_finite()) {
                continue;
            }
            let mut f = 1.0;
            let (mut c, mut r) = (column, row);
            while c < r / 2.0 {
                c *= 2.0;
                r /= 2.0;
                f *= 2.0;
            }
            while c > r * 2.0 {
                c /= 2.0;
                r *= 2.0;
                f /= 2.0;
            }
            if f != 1.0 && c + r < 0.95 * (column + row) {
                changed = true;
                for k in 0..n {
                    b[(i, k)] /= Complex::new(f, 0.0);
                    b[(k, i)] *= Complex::new(f, 0.0);
                }
            }
        }
        if !changed {
            break;
        }
    }
    b
}

/// An eigenvector of `a` for the eigenvalue `z`, by three steps of inverse iteration with a
/// shift a hair off `z` (so that the matrix is not singular).
fn eigenvector(a: &DMatrix<Complex<f64>>, z: Complex<f64>) -> Option<DVector<Complex<f64>>> {
    let n = a.nrows();
    let scale = a.iter().map(|v| v.norm()).fold(0.0, f64::max).max(1e-300);
    let shift = z + Complex::new(scale * 1e-10, scale * 1e-10);
    let lu = (a - DMatrix::from_diagonal_element(n, n, shift)).lu();
    // A start with a part in every direction.
    let mut v = DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.05 * i as f64));
    for _ in 0..3 {
        v = lu.solve(&v)?;
        let norm = v.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        v /= Complex::new(norm, 0.0);
    }
    Some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_damped_oscillator_has_its_damping_frequency_and_response() {
        // x'' + 2 zeta w x' + w^2 x = u: zeta 0.1, w = 2 pi 5 rad/s.
        let (zeta, w) = (0.1, std::f64::consts::TAU * 5.0);
        let model = LinearModel {
            time: 0.0,
            kind: LoopKind::Open,
            sample_period: None,
            states: vec!["x".into(), "x'".into()],
            inputs: vec!["force".into()],
            outputs: vec!["x".into()],
            input_units: vec!["N"],
            output_units: vec!["m"],
            a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * zeta * w]),
            b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
            c: DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            d: DMatrix::zeros(1, 1),
            method: "exact",
            coupling: None,
        };
        let modes = model.modes().unwrap();
        assert_eq!(modes.len(), 1);
        assert!((modes[0].damping_ratio - zeta).abs() < 1e-12, "{:?}", modes[0]);
        assert!((modes[0].natural_frequency - 5.0).abs() < 1e-12);
        let shares: f64 = modes[0].participation.iter().map(|p| p.1).sum();
        assert!((shares - 1.0).abs() < 1e-9, "{:?}", modes[0].participation);
        // |G(j w_n)| = 1 / (2 zeta w^2); at 0 Hz, 1 / w^2.
        let g = model.frequency_response(&[0.0, 5.0]);
        let at = |k: usize| g[k].as_ref().unwrap()[(0, 0)];
        assert!((at(0).re - 1.0 / (w * w)).abs() < 1e-15);
        assert!((at(1).norm() - 1.0 / (2.0 * zeta * w * w)).abs() < 1e-12 * at(1).norm());
        assert!((at(1).arg() + std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        // The step settles at 1 / w^2, overshooting by exp(-pi zeta / sqrt(1 - zeta^2)).
        let (_, y) = model.step_response(0, model.step_duration(&modes) * 3.0, 20_000).unwrap();
        let last = y[(0, y.ncols() - 1)];
        let peak = y.row(0).iter().fold(f64::MIN, |m, v| m.max(*v));
        assert!((last * w * w - 1.0).abs() < 1e-3, "{last}");
        let overshoot = (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((peak * w * w - 1.0 - overshoot).abs() < 1e-3, "{peak}");
    }

    #[test]
    fn patterns_choose_names_and_a_pattern_that_chooses_none_is_refused() {
        let names: Vec<String> = ["voltage.a", "voltage.b", "force.p.z"].map(String::from).to_vec();
        assert_eq!(choose(&["voltage.*".into()], &names, "input").unwrap(), vec![0, 1]);
        assert_eq!(
            choose(&["force.p.z".into(), "voltage.b".into()], &names, "input").unwrap(),
            vec![2, 1]
        );
        let e = choose(&["current.*".into()], &names, "input").unwrap_err().to_string();
        assert!(e.contains("current.*") && e.contains("voltage.a"), "{e}");
    }
}
