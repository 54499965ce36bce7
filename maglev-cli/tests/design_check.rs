//! `maglev design` checks the sampled closed loop: it prints the loop's eigenvalues, refuses
//! poles that make it unstable (and `maglev run` refuses them before it simulates), warns about
//! a loop that decays far slower than asked, and refuses absurd settings without hanging.

mod common;

use common::{maglev, root, straight_ride_json, temp_dir};

/// The straight ride with the default poles times `factor`, written into `dir`.
fn scaled_ride(dir: &std::path::Path, factor: f64) -> std::path::PathBuf {
    let mut s = straight_ride_json();
    let poles: Vec<f64> = [-60.0, -120.0, -150.0, -250.0].iter().map(|p| p * factor).collect();
    s["controller"]["poles"] = serde_json::json!(poles);
    s["figures"] = serde_json::json!("none");
    let path = dir.join(format!("x{factor}.json"));
    std::fs::write(&path, s.to_string()).unwrap();
    path
}

#[test]
fn the_default_design_prints_a_stable_sampled_loop() {
    let scenario = root().join("scenarios/straight-ride.json");
    let (code, stdout, stderr) = maglev(&["design", scenario.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    assert!(stdout.contains("sampled closed loop at 5000 Hz with one sample of delay"), "{stdout}");
    assert!(stdout.contains("(< 1: stable)"), "{stdout}");
    let (code, stdout, stderr) = maglev(&["design", scenario.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let d: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let l = &d["sampled_loop"];
    assert_eq!(l["sample_frequency"], 5000.0);
    assert_eq!(l["delay_samples"], 1);
    assert_eq!(l["stable"], true);
    let magnitudes: Vec<f64> =
        l["magnitudes"].as_array().unwrap().iter().map(|m| m.as_f64().unwrap()).collect();
    assert_eq!(magnitudes.len(), 7);
    assert_eq!(l["eigenvalues"].as_array().unwrap().len(), 7);
    assert_eq!(l["s_plane"].as_array().unwrap().len(), 7);
    let radius = l["spectral_radius"].as_f64().unwrap();
    assert_eq!(radius, magnitudes.iter().copied().fold(0.0, f64::max));
    assert!(radius < 0.99, "{radius}");
    // The slowest eigenvalue's s-plane equivalent: ln |z| / T_s, the decay rate.
    let decay = l["decay_rate"].as_f64().unwrap();
    assert!((decay + radius.ln() * 5000.0).abs() < 1e-9 * decay, "{decay}");
    assert!(decay > 55.0, "{decay}");
}

#[test]
fn poles_that_make_the_sampled_loop_unstable_are_refused_by_design_and_run() {
    let dir = temp_dir("unstable");
    let scenario = scaled_ride(&dir, 12.0);
    let name = scenario.to_str().unwrap();
    let (code, stdout, stderr) = maglev(&["design", name]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    for part in [
        name,
        "field `controller.poles`",
        "sampled loop unstable: |z| = 1.0580 >= 1 at 5000 Hz with one sample of delay",
        "ln z / T_s = 281.7±5152.2j rad/s",
        "too fast for the sample rate",
        "slow them below about",
    ] {
        assert!(stderr.contains(part), "missing {part:?}: {stderr}");
    }
    let out = dir.join("out");
    let (code, _, run_stderr) = maglev(&["run", name, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{run_stderr}");
    assert_eq!(run_stderr, stderr, "run and design refuse in the same words");
    assert!(!out.exists(), "a refused run wrote {}", out.display());
}

/// Ten times the default poles: each head's sampled loop is stable but decays far slower than
/// asked, and on the whole vehicle the loop is unstable (roll and pitch, whose inertia is not
/// that of point masses at the heads, ringing at about 2 900 rad/s): `design` refuses it in
/// one line (a simulation of eight times the poles hits both stops). The per-head warning is
/// still what `run` reports in `summary.json` (tests of maglev-plant).
#[test]
fn a_loop_that_decays_far_slower_than_asked_is_refused_on_the_whole_vehicle() {
    let dir = temp_dir("slow");
    let scenario = scaled_ride(&dir, 10.0);
    let (code, stdout, stderr) = maglev(&["design", scenario.to_str().unwrap(), "--json"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    for part in [
        "field `controller.poles`",
        "the closed loop of all heads on the whole vehicle is unstable although each head's \
         sampled loop is stable",
        "|z| = 1.08",
    ] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
    // `run` simulates it (what an unstable loop does is worth seeing) but says the same first.
    let mut short: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scenario).unwrap()).unwrap();
    short["duration"] = 1.2.into();
    short["timeline"] = serde_json::json!([short["timeline"][0]]);
    short["figures"] = "none".into();
    std::fs::write(&scenario, short.to_string()).unwrap();
    let out = dir.join("out");
    let (_, _, run_stderr) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    let warning = run_stderr.lines().next().unwrap_or_default();
    assert!(warning.starts_with("maglev: warning: "), "{run_stderr}");
    assert!(warning.contains("on the whole vehicle is unstable") && warning.contains("|z| = 1.08"));
    assert!(warning.contains("`maglev design` refuses these poles"), "{run_stderr}");
    assert!(out.join("summary.json").exists(), "{run_stderr}");
    // Six times the poles: stable on the whole vehicle, with a warning that it decays slowly.
    let scenario = scaled_ride(&dir, 6.0);
    let (code, stdout, stderr) = maglev(&["design", scenario.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.starts_with("maglev: warning: "), "{stderr}");
    assert!(stderr.contains("the closed loop of all heads on the whole vehicle decays at"));
    let d: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(d["sampled_loop"]["stable"], true);
    assert_eq!(d["whole_vehicle_loop"]["stable"], true);
}

#[test]
fn absurd_poles_and_sample_rates_are_refused_without_hanging() {
    let dir = temp_dir("absurd");
    let g = root().join("geometry/conveyor.json");
    let g = g.display();
    let cases = [
        // The existing limit |p| < pi f_s.
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1, "controller": {{"poles": [-60, -120, -150, -1e300]}}}}"#
            ),
            "`controller.poles[3]`",
            "sampled at 5000 Hz",
        ),
        // Within that limit at 1e300 Hz (allowed by a duration of 1e-295 s): the design's
        // scaling overflows; this hung in nalgebra's SVD before.
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1e-295, "output_rate": 1e300, "controller": {{"sample_frequency": 1e300, "poles": [-1e299, -1e299, -1e299, -1e299]}}}}"#
            ),
            "controller design",
            "out of all proportion",
        ),
        // 1e300 Hz with the default poles: no velocity feedback left, refused.
        (
            format!(
                r#"{{"geometry": "{g}", "duration": 1e-295, "output_rate": 1e300, "controller": {{"sample_frequency": 1e300}}}}"#
            ),
            "`controller.poles`",
            "sampled loop unstable",
        ),
    ];
    for (n, (content, field, reason)) in cases.iter().enumerate() {
        let path = dir.join(format!("absurd-{n}.json"));
        std::fs::write(&path, content).unwrap();
        let (code, _, stderr) = maglev(&["design", path.to_str().unwrap()]);
        assert_eq!(code, 1, "case {n}: {stderr}");
        assert!(stderr.contains(field) && stderr.contains(reason), "case {n}: {stderr}");
        assert!(!stderr.contains("panicked"), "case {n}: {stderr}");
    }
}
