//! `maglev linearize` and the whole vehicle's closed loop of `maglev design`, from the command
//! line: shapes, exit codes and messages.

mod common;

use common::{maglev, root, temp_dir};

/// `scenarios/sprung-straight-ride.json` with absolute paths, its geometry's joints edited by
/// `edit`, written into `dir`.
fn sprung_ride(dir: &std::path::Path, edit: impl Fn(&mut serde_json::Value)) -> std::path::PathBuf {
    let mut geometry: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("geometry/sprung-conveyor.json")).unwrap(),
    )
    .unwrap();
    for body in geometry["bodies"].as_array_mut().unwrap() {
        edit(&mut body["joint"]);
    }
    let geometry_path = dir.join("geometry.json");
    std::fs::write(&geometry_path, geometry.to_string()).unwrap();
    let mut s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("scenarios/sprung-straight-ride.json")).unwrap(),
    )
    .unwrap();
    s["geometry"] = serde_json::json!(geometry_path);
    s["magnet"]["table"] = serde_json::json!(root().join("geometry/hybrid-magnet.json"));
    let path = dir.join("scenario.json");
    std::fs::write(&path, s.to_string()).unwrap();
    path
}

#[test]
fn linearize_prints_the_matrices_of_the_whole_vehicle_as_json() {
    let scenario = root().join("scenarios/sprung-straight-ride.json");
    let (code, stdout, stderr) =
        maglev(&["linearize", scenario.to_str().unwrap(), "--at", "4.8", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["time"], 4.8);
    let states = v["states"].as_array().unwrap();
    assert_eq!(states.len(), 24);
    assert_eq!(v["inputs"].as_array().unwrap().len(), 4);
    assert_eq!(v["outputs"][0], "air_gap.magnet_front_left");
    let a = v["a"].as_array().unwrap();
    assert_eq!(a.len(), 24);
    assert!(a.iter().all(|row| row.as_array().unwrap().len() == 24));
    assert_eq!(v["b"].as_array().unwrap()[0].as_array().unwrap().len(), 4);
    assert_eq!(v["c"].as_array().unwrap().len(), 4);
    // The magnets are unstable without their controllers: eigenvalues with positive real part.
    let unstable = v["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|z| z[0].as_f64().unwrap() > 50.0)
        .count();
    assert_eq!(unstable, 4, "{}", v["eigenvalues"]);
    let (code, stdout, stderr) = maglev(&["linearize", scenario.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("24 states, 4 inputs"), "{stdout}");
}

#[test]
fn linearize_refuses_where_the_vehicle_does_not_levitate() {
    let scenario = root().join("scenarios/sprung-straight-ride.json");
    let name = scenario.to_str().unwrap();
    let (code, stdout, stderr) = maglev(&["linearize", name, "--at", "0.5"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.is_empty());
    for part in [name, "not levitating at t = 0.5 s", "controller of `magnet_front_left` is off"] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
    let (code, _, stderr) = maglev(&["linearize", name, "--at", "9"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("outside the scenario"), "{stderr}");
    let (code, _, stderr) = maglev(&["linearize", name, "--at", "soon"]);
    assert_eq!(code, 2, "{stderr}");
}

#[test]
fn design_reports_the_whole_vehicles_loop_for_the_rigid_and_the_sprung_conveyor() {
    let rigid = root().join("scenarios/straight-ride.json");
    let (code, stdout, stderr) = maglev(&["design", rigid.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    assert!(stdout.contains("closed loop of all 4 heads on the whole vehicle"), "{stdout}");
    assert!(stdout.contains("1 neutral eigenvalue(s)"), "{stdout}");
    let sprung = root().join("scenarios/sprung-straight-ride.json");
    let (code, stdout, stderr) = maglev(&["design", sprung.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    // Designed on each module's two-mass plant: no warning.
    assert!(stderr.is_empty(), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["suspension"]["module_mass"], 6.0, "{}", v["suspension"]);
    assert_eq!(v["suspension"]["carried_mass"], 14.0);
    // Six continuous poles: the four requested, exactly, and the carriage's bounce.
    let poles = v["closed_loop_poles"].as_array().unwrap();
    assert_eq!(poles.len(), 6);
    for requested in [-60.0, -120.0, -150.0, -250.0] {
        let hit = poles.iter().any(|p| {
            (p[0].as_f64().unwrap() - requested).abs() < 1e-6 * 250.0
                && p[1].as_f64().unwrap().abs() < 1e-6
        });
        assert!(hit, "{requested} in {poles:?}");
    }
    let whole = &v["whole_vehicle_loop"];
    assert_eq!(whole["stable"], true);
    assert_eq!(whole["neutral_eigenvalues"], 0);
    assert_eq!(whole["heads"], 4);
    // 18 plant states (z, alpha, beta, four joints, their rates, four coils), 4 per head.
    assert_eq!(whole["states"].as_array().unwrap().len(), 18 + 16);
    assert!(whole["spectral_radius"].as_f64().unwrap() < 1.0);
}

#[test]
fn design_refuses_a_suspension_the_per_head_design_cannot_hold() {
    // Modules of unlike stiffness: designed on a share of the mass, each head's loop is stable,
    // the whole vehicle's is not.
    let dir = temp_dir("unlike");
    let stiffness = std::cell::Cell::new(8000.0);
    let scenario = sprung_ride(&dir, |joint| {
        joint["damping"] = serde_json::json!(0.0);
        joint["stiffness"] = serde_json::json!(stiffness.get());
        stiffness.set(stiffness.get() + 500.0);
    });
    let name = scenario.to_str().unwrap();
    let (code, stdout, stderr) = maglev(&["design", name]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    for part in [
        name,
        "field `controller.poles`",
        "the closed loop of all heads on the whole vehicle is unstable",
        "|z| = 1.000",
    ] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
}

#[test]
fn design_refuses_an_undamped_suspension_per_head() {
    let dir = temp_dir("undamped");
    // No dampers: the carriage's modes on the springs grow under the sampled controllers.
    let scenario = sprung_ride(&dir, |joint| joint["damping"] = serde_json::json!(0.0));
    let name = scenario.to_str().unwrap();
    let (code, stdout, stderr) = maglev(&["design", name]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    // Each head's two-mass plant has the undamped bounce: refused per head already.
    for part in [
        name,
        "field `controller.poles`",
        "sampled loop unstable",
        "6 kg module on its spring-damper (8840 N/m, 0 N s/m) under 14 kg of the carriage",
    ] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
}

#[test]
fn a_magnet_that_would_tilt_beyond_its_range_is_refused() {
    let dir = temp_dir("tilt");
    // Each module on a soft revolute joint about body axis 1, the magnet 0.1 m off the axis.
    let mut geometry: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("geometry/sprung-conveyor.json")).unwrap(),
    )
    .unwrap();
    for body in geometry["bodies"].as_array_mut().unwrap() {
        body["joint"]["type"] = serde_json::json!("revolute");
        body["joint"]["axis"] = serde_json::json!([1.0, 0.0, 0.0]);
        body["joint"]["stiffness"] = serde_json::json!(50.0);
        body["joint"]["rest"] = serde_json::json!(0.0);
    }
    for point in geometry["points"].as_array_mut().unwrap() {
        if point["kind"] == "support_magnet" {
            point["position"] = serde_json::json!([0.0, 0.1, 0.0]);
        }
    }
    let geometry_path = dir.join("tilting.json");
    std::fs::write(&geometry_path, geometry.to_string()).unwrap();
    let mut s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("scenarios/sprung-straight-ride.json")).unwrap(),
    )
    .unwrap();
    s["geometry"] = serde_json::json!(geometry_path);
    s["magnet"]["table"] = serde_json::json!(root().join("geometry/hybrid-magnet.json"));
    let scenario = dir.join("scenario.json");
    std::fs::write(&scenario, s.to_string()).unwrap();
    let (code, _, stderr) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    for part in [
        scenario.to_str().unwrap(),
        "field `geometry`",
        geometry_path.to_str().unwrap(),
        "`bodies[0].joint`",
        "support magnet `magnet_front_left`",
        "tilt range of 0.125 rad",
    ] {
        assert!(stderr.contains(part), "{part}: {stderr}");
    }
    assert!(!dir.join("out").exists());
}

/// A negative time is a time outside the scenario, not a usage error of an unknown flag.
#[test]
fn linearize_at_a_negative_time_says_it_is_outside_the_scenario() {
    let scenario = root().join("scenarios/straight-ride.json");
    let (code, _, stderr) = maglev(&["linearize", scenario.to_str().unwrap(), "--at", "-1"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("`--at` -1 s is outside the scenario's 0 to 5 s"), "{stderr}");
    // -0 is the time 0, where no controller is on yet.
    let (code, _, stderr) = maglev(&["linearize", scenario.to_str().unwrap(), "--at", "-0"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("not levitating at t = 0 s"), "{stderr}");
}

/// One policy: modules on springs of no stiffness, which no static equilibrium holds, are
/// refused by `maglev design` as `maglev run` refuses them.
#[test]
fn design_refuses_what_run_refuses_modules_without_springs() {
    let dir = temp_dir("no-springs");
    let mut geometry: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("geometry/sprung-conveyor.json")).unwrap(),
    )
    .unwrap();
    for body in geometry["bodies"].as_array_mut().unwrap() {
        body["joint"]["stiffness"] = 0.0.into();
    }
    geometry["name"] = "sprung-without-springs".into();
    std::fs::write(dir.join("vehicle.json"), geometry.to_string()).unwrap();
    let mut scenario: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("scenarios/sprung-straight-ride.json")).unwrap(),
    )
    .unwrap();
    scenario["geometry"] = "vehicle.json".into();
    scenario["magnet"]["table"] =
        root().join("geometry/hybrid-magnet.json").display().to_string().into();
    let file = dir.join("ride.json");
    std::fs::write(&file, scenario.to_string()).unwrap();
    let f = file.to_str().unwrap();
    let (design, _, design_err) = maglev(&["design", f]);
    let (run, _, run_err) = maglev(&["run", f, "--out", dir.join("out").to_str().unwrap()]);
    assert_eq!((design, run), (1, 1), "design: {design_err}\nrun: {run_err}");
    for e in [&design_err, &run_err] {
        assert!(e.contains("no static equilibrium"), "{e}");
        assert_eq!(e.matches("ride.json").count(), 1, "the file named once: {e}");
    }
}

/// A vehicle with joints also gets its joint deflections and the carriage's vertical
/// acceleration as figures (they were only an example program's); a rigid one does not.
#[test]
fn a_multibody_run_draws_its_joint_deflections_and_vertical_acceleration() {
    let dir = temp_dir("multibody-figures");
    for (scenario, drawn) in [("sprung-straight-ride.json", true), ("straight-ride.json", false)] {
        let out = dir.join(scenario);
        let path = root().join("scenarios").join(scenario);
        let (code, _, stderr) =
            maglev(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
        assert_eq!(code, 0, "{scenario}: {stderr}");
        for stem in ["joint_deflections", "vertical_acceleration"] {
            for ext in ["svg", "png"] {
                let file = out.join(format!("{stem}.{ext}"));
                assert_eq!(file.exists(), drawn, "{}", file.display());
            }
        }
        if drawn {
            // One line per magnet module's joint, each named in the legend.
            let svg = std::fs::read_to_string(out.join("joint_deflections.svg")).unwrap();
            for module in ["front left", "front right", "rear left", "rear right"] {
                assert!(svg.contains(&format!("module {module}")), "{module}");
            }
            assert!(svg.matches("<polyline").count() >= 4);
        }
    }
}
