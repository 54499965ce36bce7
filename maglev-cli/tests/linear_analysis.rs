//! `maglev linearize` as `linmod`: the closed sampled loop's eigenvalues are `maglev design`'s,
//! a set-point step of the linear model is a small step simulated by `maglev run` to first
//! order, an open-loop force input moves z'' as the equations of motion say, and the files of
//! `--out` hold what the JSON holds.

mod common;

use std::path::Path;

use common::{maglev, straight_ride_json, temp_dir};
use serde_json::{json, Value};

/// The conveyor levitating at rest from the start, without sensor noise, its set point raised
/// by `step` at 0.5 s.
fn at_rest_with_a_set_point_step(dir: &Path, step: f64) -> std::path::PathBuf {
    at_rest_on(dir, step, None)
}

/// [`at_rest_with_a_set_point_step`], on `spans` (the guideway's `spans`) if given: the
/// vehicle stands 4 m along the entry straight.
fn at_rest_on(dir: &Path, step: f64, spans: Option<Value>) -> std::path::PathBuf {
    let mut scenario = straight_ride_json();
    scenario["controller"] =
        json!({ "set_point": 0.0025, "gap_noise_rms": 0.0, "current_noise_rms": 0.0 });
    if let Some(spans) = spans {
        scenario["guideway"]["spans"] = spans;
    }
    scenario["start"] = json!({ "position": [-6.0, 2.5], "levitating": true });
    scenario["timeline"] = json!([{ "time": 0.5, "event": "set_point", "air_gap": 0.0025 + step }]);
    scenario["duration"] = json!(1.2);
    scenario["output_rate"] = json!(5000.0);
    let path = dir.join("at-rest.json");
    std::fs::write(&path, scenario.to_string()).unwrap();
    path
}

fn json_of(args: &[&std::ffi::OsStr]) -> Value {
    let (code, stdout, stderr) = maglev(args);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(&stdout).unwrap()
}

/// `maglev linearize SCENARIO ARGS...`: exit code, stdout, stderr.
fn linearize(scenario: &Path, args: &[&str]) -> (i32, String, String) {
    let mut all: Vec<&std::ffi::OsStr> = vec!["linearize".as_ref(), scenario.as_os_str()];
    all.extend(args.iter().map(std::ffi::OsStr::new));
    maglev(&all)
}

/// The JSON `maglev linearize SCENARIO ARGS...` prints (ARGS with `--json`).
fn linearize_json(scenario: &Path, args: &[&str]) -> Value {
    let (code, stdout, stderr) = linearize(scenario, args);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(&stdout).unwrap()
}

fn complex(v: &Value) -> (f64, f64) {
    (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
}

#[test]
fn the_closed_loops_eigenvalues_are_the_designs_sampled_loop_eigenvalues() {
    let dir = temp_dir("linear-eigenvalues");
    let scenario = at_rest_with_a_set_point_step(&dir, 0.0);
    let model = linearize_json(&scenario, &["--at", "0.45", "--loop", "closed", "--json"]);
    assert_eq!(model["loop"], "closed");
    assert_eq!(model["sample_period"], json!(2e-4));
    let design = json_of(&["design".as_ref(), scenario.as_os_str(), "--json".as_ref()]);
    let whole: Vec<(f64, f64)> = design["whole_vehicle_loop"]["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(complex)
        .filter(|z| z.1 >= 0.0)
        .collect();
    let modes: Vec<(f64, f64)> =
        model["modes"].as_array().unwrap().iter().map(|m| complex(&m["eigenvalue"])).collect();
    assert_eq!(modes.len(), whole.len(), "{modes:?}\n{whole:?}");
    let near = |a: (f64, f64), b: (f64, f64)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
    for z in &whole {
        let closest = modes.iter().map(|m| near(*m, *z)).fold(f64::MAX, f64::min);
        assert!(closest < 1e-6, "the design's z = {z:?} is {closest:e} from the nearest mode");
    }
    // Heave: the per-head sampled loop (a quarter of the mass on each head) is a mode of the
    // whole vehicle's loop, which the four alike heads lift together.
    for z in design["sampled_loop"]["eigenvalues"].as_array().unwrap().iter().map(complex) {
        let z = (z.0, z.1.abs());
        let closest = modes.iter().map(|m| near(*m, z)).fold(f64::MAX, f64::min);
        assert!(
            closest < 1e-6,
            "the per-head loop's z = {z:?} is {closest:e} from the nearest mode"
        );
    }
}

#[test]
fn a_set_point_step_of_the_linear_model_is_the_simulated_one_to_first_order() {
    let dir = temp_dir("linear-step");
    let step = 1e-5;
    let scenario = at_rest_with_a_set_point_step(&dir, step);
    set_point_step_is_simulated(&dir, &scenario, step);
}

/// The same on flexible spans (2 m girders of a fifth of the flexible guideway's stiffness,
/// EI = 4e5 N m², the heads over the second and third spans): the linear model holds the
/// spans' modes, and its step is the simulated one with the rails sagging under the heads
/// (leaving out the deflection's modal part of the gaps makes it differ by 1.6 times the
/// tolerance).
#[test]
fn on_flexible_spans_the_linear_models_step_is_the_simulated_one_to_first_order() {
    let dir = temp_dir("linear-step-spans");
    let step = 1e-5;
    let spans = json!({ "start": 0.0, "length": 2.0, "count": 6, "mass_per_length": 25.0,
                        "bending_stiffness": 4.0e5, "damping_ratio": 0.02, "modes": 4 });
    let scenario = at_rest_on(&dir, step, Some(spans));
    let model = linearize_json(&scenario, &["--at", "0.45", "--loop", "closed", "--json"]);
    let states: Vec<&str> =
        model["states"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    assert!(states.contains(&"span_mode_rate.outer.3.1"), "{states:?}");
    assert_eq!(model["method"], "exact");
    set_point_step_is_simulated(&dir, &scenario, step);
}

/// The linear model's closed-loop step of the set point by `step` \[m\] at 0.5 s against
/// `maglev run` of `scenario`: within 0.5 % of the step at every sample.
fn set_point_step_is_simulated(dir: &Path, scenario: &Path, step: f64) {
    let out = dir.join("linear");
    let (code, stdout, stderr) = linearize(
        scenario,
        &[
            "--at",
            "0.45",
            "--loop",
            "closed",
            "--inputs",
            "set_point",
            "--outputs",
            "air_gap.magnet_front_left,z",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("closed loop, sampled at 5000 Hz"), "{stdout}");
    let linear = maglev_sim::TimeSeries::read_csv(&out.join("step.csv")).unwrap();
    let response = linear.column("air_gap.magnet_front_left/set_point").unwrap();
    let times = linear.column("time").unwrap();
    // The gap settles at the new set point: a gain of one.
    assert!((response.last().unwrap() - 1.0).abs() < 1e-2, "{:?}", response.last());
    let run = dir.join("run");
    let (code, _, stderr) = maglev(&[
        "run".as_ref(),
        scenario.as_os_str(),
        "--out".as_ref(),
        run.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let simulated = maglev_sim::TimeSeries::read_csv(&run.join("timeseries.csv")).unwrap();
    let t = simulated.column("time").unwrap();
    let gap = simulated.column("air_gap.magnet_front_left").unwrap();
    let start = t.iter().position(|&t| t >= 0.5 - 1e-9).unwrap();
    let before = gap[start - 1];
    let mut worst: f64 = 0.0;
    for (k, (tl, y)) in times.iter().zip(&response).enumerate() {
        let Some(row) = t.get(start + k) else { break };
        assert!((row - 0.5 - tl).abs() < 1e-9, "row {row} s against the model's {tl} s");
        worst = worst.max((gap[start + k] - before - step * y).abs());
    }
    println!("{}: the simulated step differs by {worst:.2e} m", scenario.display());
    assert!(worst < 0.005 * step, "the simulated step differs by {worst:e} m of {step:e} m");
    // The figures and tables are there.
    for file in [
        "model.json",
        "a.csv",
        "b.csv",
        "c.csv",
        "d.csv",
        "modes.csv",
        "bode.csv",
        "bode.png",
        "step.svg",
    ] {
        assert!(out.join(file).is_file(), "{file}");
    }
}

#[test]
fn a_force_on_a_point_moves_the_vertical_acceleration_through_d() {
    let dir = temp_dir("linear-force");
    let scenario = at_rest_with_a_set_point_step(&dir, 0.0);
    let model = linearize_json(
        &scenario,
        &[
            "--at",
            "0.45",
            "--inputs",
            "force.magnet_front_left.z,voltage.magnet_front_left",
            "--outputs",
            "vertical_acceleration,air_gap.magnet_front_left",
            "--json",
        ],
    );
    assert_eq!(model["loop"], "open");
    assert_eq!(model["input_units"], json!(["N", "V"]));
    assert_eq!(model["output_units"], json!(["m/s^2", "m"]));
    // Upward along body z at rest: z'' = F / m (80 kg, no load), a gap's direct feedthrough 0.
    let d = &model["d"];
    assert!((d[0][0].as_f64().unwrap() - 1.0 / 80.0).abs() < 1e-9, "{d}");
    assert_eq!(d[1][0].as_f64().unwrap(), 0.0);
    // A voltage moves no acceleration at once (it changes the current first).
    assert!(d[0][1].as_f64().unwrap().abs() < 1e-12, "{d}");
    // Open loop: the levitation is unstable.
    let unstable =
        model["modes"].as_array().unwrap().iter().any(|m| m["s"][0].as_f64().unwrap() > 1.0);
    assert!(unstable);
    let (code, _, stderr) = linearize(&scenario, &["--inputs", "current.*"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("no input matches `current.*`")
            && stderr.contains("voltage.magnet_front_left"),
        "{stderr}"
    );
}

#[test]
fn the_continuous_closed_loop_has_the_designs_poles_and_the_modes_name_their_states() {
    let dir = temp_dir("linear-continuous");
    let scenario = at_rest_with_a_set_point_step(&dir, 0.0);
    let model =
        linearize_json(&scenario, &["--at", "0.45", "--loop", "closed-continuous", "--json"]);
    assert_eq!(model["loop"], "closed-continuous");
    assert_eq!(model["sample_period"], Value::Null);
    let design = json_of(&["design".as_ref(), scenario.as_os_str(), "--json".as_ref()]);
    let modes = model["modes"].as_array().unwrap();
    // The heave of four alike heads is the per-head design: its poles exactly, as placed.
    for pole in design["closed_loop_poles"].as_array().unwrap().iter().map(complex) {
        let pole = (pole.0, pole.1.abs());
        let closest = modes
            .iter()
            .map(|m| complex(&m["eigenvalue"]))
            .map(|s| ((s.0 - pole.0).powi(2) + (s.1 - pole.1).powi(2)).sqrt())
            .fold(f64::MAX, f64::min);
        assert!(
            closest < 1e-6 * pole.0.abs().max(1.0),
            "the design's pole {pole:?}: {closest:e} away"
        );
    }
    // The modes say who takes part: the heave modes z, the guidance mode (undamped by design,
    // the paper's Fig. 17) gamma.
    let first = |m: &Value| m["participation"][0][0].as_str().unwrap().to_string();
    let heave = modes.iter().find(|m| (complex(&m["eigenvalue"]).0 + 120.0).abs() < 1e-6).unwrap();
    assert!(first(heave).starts_with('z'), "{heave}");
    let guidance = modes.iter().find(|m| first(m).starts_with("gamma")).expect("a yaw mode");
    assert!(complex(&guidance["eigenvalue"]).0.abs() < 1e-3, "{guidance}");
    assert!(complex(&guidance["eigenvalue"]).1 > 1.0, "{guidance}");
}

/// On flexible spans the vehicle is not over (two girders ahead of it), the continuous closed
/// loop is the rigid rails' loop beside the spans' free modes: the design's poles exactly, and
/// each span's first mode at -zeta omega ± j omega sqrt(1 - zeta²), omega = (pi / L)² sqrt(EI /
/// mu) (the controllers' feedback of each head's own current, among the spans' states, found).
#[test]
fn spans_away_from_the_vehicle_leave_its_continuous_closed_loop_and_ring_freely() {
    let dir = temp_dir("linear-continuous-spans");
    let (length, ei, mu, zeta): (f64, f64, f64, f64) = (2.0, 1.83e6, 25.0, 0.02);
    let spans = json!({ "start": 6.0, "length": length, "count": 2, "mass_per_length": mu,
                        "bending_stiffness": ei, "damping_ratio": zeta, "modes": 4 });
    let scenario = at_rest_on(&dir, 0.0, Some(spans));
    let model =
        linearize_json(&scenario, &["--at", "0.45", "--loop", "closed-continuous", "--json"]);
    let states = model["states"].as_array().unwrap();
    assert!(states.iter().any(|s| s == "span_mode_rate.outer.2.1"), "{states:?}");
    let eigenvalues: Vec<(f64, f64)> =
        model["modes"].as_array().unwrap().iter().map(|m| complex(&m["eigenvalue"])).collect();
    let closest = |to: (f64, f64)| {
        eigenvalues
            .iter()
            .map(|s| ((s.0 - to.0).powi(2) + (s.1 - to.1).powi(2)).sqrt())
            .fold(f64::MAX, f64::min)
    };
    let design = json_of(&["design".as_ref(), scenario.as_os_str(), "--json".as_ref()]);
    for pole in design["closed_loop_poles"].as_array().unwrap().iter().map(complex) {
        let pole = (pole.0, pole.1.abs());
        let away = closest(pole);
        assert!(away < 1e-6 * pole.0.abs(), "the design's pole {pole:?}: {away:e} away");
    }
    let omega = (std::f64::consts::PI / length).powi(2) * (ei / mu).sqrt();
    let first = (-zeta * omega, omega * (1.0 - zeta * zeta).sqrt());
    assert!(closest(first) < 1e-9 * omega, "no mode at {first:?}: {eigenvalues:?}");
}

/// An asymmetric input through the sampled loop: a small load put on over the front-left
/// magnet is a force of -m g at that point in the linear model (its mass and inertia change the
/// loop only to second order); every head's gap, roll and pitch included, as simulated.
#[test]
fn a_force_at_one_head_through_the_sampled_loop_is_a_small_load_simulated_there() {
    let dir = temp_dir("linear-load");
    let mut scenario: Value = serde_json::from_str(
        &std::fs::read_to_string(at_rest_with_a_set_point_step(&dir, 0.0)).unwrap(),
    )
    .unwrap();
    let mass = 0.5;
    scenario["timeline"] =
        json!([{ "time": 0.5, "event": "load_on", "mass": mass, "position": [0.5, 0.5, -0.08] }]);
    let path = dir.join("load.json");
    std::fs::write(&path, scenario.to_string()).unwrap();
    let out = dir.join("linear");
    let (code, _, stderr) = linearize(
        &path,
        &[
            "--at",
            "0.45",
            "--loop",
            "closed",
            "--inputs",
            "force.magnet_front_left.z",
            "--outputs",
            "air_gap.*,voltage.magnet_front_left",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let model: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("model.json")).unwrap()).unwrap();
    // A force is felt through the plant, not at once in the voltage: D is zero.
    assert!(
        model["d"].as_array().unwrap().iter().all(|row| row[0].as_f64() == Some(0.0)),
        "{}",
        model["d"]
    );
    let linear = maglev_sim::TimeSeries::read_csv(&out.join("step.csv")).unwrap();
    let run = dir.join("run");
    let (code, _, stderr) = maglev(&[
        "run".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        run.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let simulated = maglev_sim::TimeSeries::read_csv(&run.join("timeseries.csv")).unwrap();
    let t = simulated.column("time").unwrap();
    let start = t.iter().position(|&t| t >= 0.5 - 1e-9).unwrap();
    let force = -mass * 9.81;
    for head in ["magnet_front_left", "magnet_front_right", "magnet_rear_left", "magnet_rear_right"]
    {
        let response = linear.column(&format!("air_gap.{head}/force.magnet_front_left.z")).unwrap();
        let gap = simulated.column(&format!("air_gap.{head}")).unwrap();
        let before = gap[start - 1];
        let largest = response.iter().fold(0.0f64, |m, y| m.max((force * y).abs()));
        let worst = response
            .iter()
            .enumerate()
            .filter_map(|(k, y)| Some((gap.get(start + k)? - before - force * y).abs()))
            .fold(0.0f64, f64::max);
        println!("{head}: largest {largest:e} m, worst difference {worst:e} m");
        assert!(largest > 1e-7, "{head}: the load moves it by {largest:e} m");
        assert!(
            worst < 0.03 * largest,
            "{head}: the simulated response differs by {worst:e} m of {largest:e} m"
        );
    }
}

/// The set points: every head's is the sum of each head's, and each head's enters its own
/// filter alone; the open loop has none, and says which loop has.
#[test]
fn each_heads_set_point_enters_its_own_filter_and_all_of_them_the_common_one() {
    let dir = temp_dir("linear-set-points");
    let scenario = at_rest_with_a_set_point_step(&dir, 0.0);
    let model = linearize_json(
        &scenario,
        &["--at", "0.45", "--loop", "closed", "--inputs", "set_point,set_point.*", "--json"],
    );
    let inputs: Vec<&str> =
        model["inputs"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(inputs.len(), 5, "{inputs:?}");
    let states: Vec<&str> =
        model["states"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let b = &model["b"];
    for (i, state) in states.iter().enumerate() {
        let row: Vec<f64> = (0..5).map(|j| b[i][j].as_f64().unwrap()).collect();
        assert!((row[0] - row[1..].iter().sum::<f64>()).abs() < 1e-15, "{state}: {row:?}");
        for (j, input) in inputs.iter().enumerate().skip(1) {
            let head = input.trim_start_matches("set_point.");
            let own = *state == format!("filtered_set_point.{head}");
            assert_eq!(row[j] != 0.0, own, "{state} by {input}: {}", row[j]);
        }
    }
    let (code, _, stderr) = linearize(&scenario, &["--inputs", "set_point"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("use `--loop closed`"), "{stderr}");
}

/// A gap sensor that reads 5 % high: the integral brings the measured gap, not the true one,
/// to the set point, so the true gap follows it by 1 / 1.05, in both closed loops.
#[test]
fn the_closed_loops_see_the_gap_sensors_gain() {
    let dir = temp_dir("linear-sensor");
    let mut scenario: Value = serde_json::from_str(
        &std::fs::read_to_string(at_rest_with_a_set_point_step(&dir, 0.0)).unwrap(),
    )
    .unwrap();
    scenario["controller"]["gap_sensor_gain"] = json!(1.05);
    scenario["controller"]["gap_sensor_offset"] = json!(-1.25e-4);
    let path = dir.join("sensor.json");
    std::fs::write(&path, scenario.to_string()).unwrap();
    for kind in ["closed", "closed-continuous"] {
        let model = json_of(&[
            "linearize".as_ref(),
            path.as_os_str(),
            "--at".as_ref(),
            "0.45".as_ref(),
            "--loop".as_ref(),
            kind.as_ref(),
            "--inputs".as_ref(),
            "set_point".as_ref(),
            "--outputs".as_ref(),
            "air_gap.magnet_front_left".as_ref(),
            "--json".as_ref(),
        ]);
        let out = dir.join(kind);
        let (code, _, stderr) = maglev(&[
            "linearize".as_ref(),
            path.as_os_str(),
            "--at".as_ref(),
            "0.45".as_ref(),
            "--loop".as_ref(),
            kind.as_ref(),
            "--inputs".as_ref(),
            "set_point".as_ref(),
            "--outputs".as_ref(),
            "air_gap.magnet_front_left".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        let bode = maglev_sim::TimeSeries::read_csv(&out.join("bode.csv")).unwrap();
        let gain_db = bode.column("air_gap.magnet_front_left/set_point.magnitude_db").unwrap()[0];
        let expected = 20.0 * (1.0f64 / 1.05).log10();
        // At 0.1 Hz the set-point filter (T_w = 0.1 s) takes 0.017 dB off the steady state;
        // a sensor that read true would give 0 dB, 0.42 dB off.
        assert!(
            (gain_db - expected).abs() < 0.05,
            "{kind}: {gain_db} dB at 0.1 Hz against {expected} dB"
        );
        assert_eq!(model["loop"], kind);
    }
}
