//! The build-script API from a user's crate: `examples/custom-vehicle`, copied out of the
//! repository, built with geometries that are not in the repository, and rebuilt after an edit
//! of its `vehicle.json`. Each time, `custom-vehicle --state` must print the tape engine's
//! dynamics of the geometry the file holds now.
//!
//! The copies are built with `cargo build --release --offline` into
//! `<target dir>/custom-vehicle-test` (one directory for all runs, so the dependencies are
//! compiled once; the first run takes about two minutes on two cores, later ones some
//! seconds per build of the example crate itself).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use maglev_dynamics::TapeDynamics;
use maglev_dynamics::{dynamics_json, StateFile};
use maglev_dynamics::{Geometry, InertialParameters};
use serde_json::{json, Value};

/// One cargo build at a time: they share a target directory (cargo would serialise them
/// anyway), and two builds in parallel only slow each other down.
static CARGO: Mutex<()> = Mutex::new(());

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().unwrap()
}

/// `<target dir>/custom-vehicle-test`, next to the `release` or `debug` directory this test
/// runs from (`<target dir>/<profile>/deps/custom_vehicle-HASH`).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let target = exe.ancestors().nth(3).expect("test binary in <target>/<profile>/deps");
    target.join("custom-vehicle-test")
}

/// A copy of `examples/custom-vehicle` (without its `target` and `tests`) in a fresh
/// temporary directory, with its path dependencies made absolute and the package renamed.
struct Copy {
    dir: PathBuf,
    /// Package (and binary) name.
    name: String,
}

impl Copy {
    fn new(label: &str) -> Copy {
        let dir = std::env::temp_dir()
            .join(format!("maglev-custom-vehicle-{}-{label}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("src")).unwrap();
        let example = workspace().join("examples/custom-vehicle");
        for file in ["Cargo.lock", "build.rs", "vehicle.json", "src/lib.rs", "src/main.rs"] {
            std::fs::copy(example.join(file), dir.join(file))
                .unwrap_or_else(|e| panic!("{file}: {e}"));
        }
        let manifest = std::fs::read_to_string(example.join("Cargo.toml")).unwrap();
        let mut rewritten = manifest.clone();
        for krate in ["codegen", "maglev-dynamics", "maglev-sim", "maglev-report"] {
            let relative = format!("path = \"../../{krate}\"");
            assert!(manifest.contains(&relative), "Cargo.toml has no `{relative}`");
            let absolute = workspace().join(krate);
            let absolute = format!("path = {}", json!(absolute.to_str().unwrap()));
            rewritten = rewritten.replace(&relative, &absolute);
        }
        // A package name of its own: copies that share the target directory must not share
        // build units (cargo identifies a root package by name and version, not by where it
        // is) or the binary's place in `release/`. The library keeps its name for `main.rs`.
        let name = format!("custom-vehicle-{label}");
        let package = "[package]\nname = \"custom-vehicle\"\n";
        assert!(
            rewritten.contains(package),
            "Cargo.toml does not start its [package] with the name"
        );
        rewritten = rewritten.replace(
            package,
            &format!("[lib]\nname = \"custom_vehicle\"\n\n[package]\nname = \"{name}\"\n"),
        );
        std::fs::write(dir.join("Cargo.toml"), rewritten).unwrap();
        Copy { dir, name }
    }

    fn write_geometry(&self, geometry: &Value) {
        std::fs::write(self.dir.join("vehicle.json"), geometry.to_string()).unwrap();
    }

    /// `cargo build --release --offline`; returns cargo's stderr (the `Compiling` lines).
    fn build(&self) -> String {
        let _one = CARGO.lock().unwrap_or_else(|e| e.into_inner());
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
        let started = std::time::Instant::now();
        let out = Command::new(cargo)
            .args(["build", "--release", "--offline"])
            .current_dir(&self.dir)
            .env("CARGO_TARGET_DIR", target_dir())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "cargo build in {} failed:\n{stderr}", self.dir.display());
        eprintln!(
            "cargo build of {} took {:.1} s",
            self.dir.display(),
            started.elapsed().as_secs_f64()
        );
        stderr
    }

    /// `custom-vehicle --state STATE` (the copy's binary) of the last build, parsed.
    fn dynamics(&self, state: &Path) -> Value {
        let exe = target_dir().join("release").join(format!(
            "{}{}",
            self.name,
            std::env::consts::EXE_SUFFIX
        ));
        let out = Command::new(&exe).arg("--state").arg(state).output().unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            exe.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    }
}

impl Drop for Copy {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// What `maglev dynamics --engine tape` prints for `geometry` and `state`, computed here.
fn tape(geometry: &Value, state: &Value) -> Value {
    let g = Geometry::parse(Path::new("vehicle.json"), &geometry.to_string()).unwrap();
    let engine = TapeDynamics::new(&g).unwrap();
    let input = StateFile::parse(Path::new("state.json"), &state.to_string(), g.points()).unwrap();
    dynamics_json(&engine, InertialParameters::of_geometry(&g), &input)
}

/// Same keys in the same order, same array lengths, numbers equal to 1e-10 relative.
fn assert_same_json(a: &Value, b: &Value, path: &str) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{path}");
            for (k, v) in x {
                assert_same_json(v, &y[k], &format!("{path}.{k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}");
            for (i, (v, w)) in x.iter().zip(y).enumerate() {
                assert_same_json(v, w, &format!("{path}[{i}]"));
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-10 * x.abs().max(y.abs()), "{path}: {x:e} vs {y:e}");
        }
        _ => assert_eq!(a, b, "{path}"),
    }
}

fn point(name: &str, kind: &str, position: [f64; 3]) -> Value {
    json!({ "name": name, "kind": kind, "position": position })
}

/// A state away from every symmetry, with a load and a force on every named point.
fn state_for(points: &[&str]) -> Value {
    let forces: serde_json::Map<String, Value> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let k = i as f64;
            (p.to_string(), json!([3.0 - k, 0.7 * k - 2.0, 180.0 + 11.0 * k]))
        })
        .collect();
    json!({
        "Y": [1.2, -0.4, 0.09, 0.03, -0.05, 0.7],
        "Yd": [0.6, 0.2, -0.01, 0.4, -0.3, 0.5],
        "load": { "mass": 22.0, "position": [0.15, -0.1, 0.2],
                  "inertia": [[0.5, 0.02, 0.0], [0.02, 0.9, 0.01], [0.0, 0.01, 1.1]] },
        "forces": forces,
        "g0": 9.80665
    })
}

fn names(geometry: &Value) -> Vec<String> {
    geometry["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect()
}

fn write_state(copy: &Copy, state: &Value) -> PathBuf {
    let path = copy.dir.join("state.json");
    std::fs::write(&path, state.to_string()).unwrap();
    path
}

#[test]
fn a_geometry_from_outside_the_repository_builds_and_matches_the_tape_engine() {
    // Five heads (three left, two right), four motors, a sensor; products of inertia.
    let geometry = json!({
        "name": "five-head-test-shuttle",
        "vehicle": { "mass": 97.5,
                     "inertia": [[11.2, 0.35, -0.2], [0.35, 17.9, 0.15], [-0.2, 0.15, 26.1]] },
        "points": [
            point("magnet_front_left", "support_magnet", [0.62, 0.48, -0.07]),
            point("magnet_middle_left", "support_magnet", [0.05, 0.48, -0.07]),
            point("magnet_rear_left", "support_magnet", [-0.58, 0.48, -0.07]),
            point("magnet_front_right", "support_magnet", [0.4, -0.52, -0.075]),
            point("magnet_rear_right", "support_magnet", [-0.4, -0.52, -0.075]),
            point("motor_front_left", "motor", [0.62, 0.48, -0.09]),
            point("motor_rear_left", "motor", [-0.58, 0.48, -0.09]),
            point("motor_front_right", "motor", [0.4, -0.52, -0.09]),
            point("motor_rear_right", "motor", [-0.4, -0.52, -0.09]),
            point("gap_sensor", "sensor", [0.0, 0.0, -0.12]),
        ]
    });
    let copy = Copy::new("new");
    copy.write_geometry(&geometry);
    copy.build();
    let names = names(&geometry);
    let state = state_for(&names.iter().map(String::as_str).collect::<Vec<_>>());
    let printed = copy.dynamics(&write_state(&copy, &state));
    assert_eq!(printed["points"].as_object().unwrap().keys().cloned().collect::<Vec<_>>(), names);
    assert_same_json(&printed, &tape(&geometry, &state), "");
}

/// A tree in `vehicle.json` (the sprung conveyor, renamed so that no code of the workspace was
/// generated for it): the example's code, which never says which kind of vehicle it holds,
/// builds it, prints the dynamics of the recursive tape engine, and runs a scenario on it.
#[test]
fn a_tree_of_bodies_in_vehicle_json_builds_prints_its_dynamics_and_runs() {
    let text = std::fs::read_to_string(workspace().join("geometry/sprung-conveyor.json")).unwrap();
    let mut geometry: Value = serde_json::from_str(&text).unwrap();
    geometry["name"] = json!("sprung-test-carrier");
    let copy = Copy::new("tree");
    copy.write_geometry(&geometry);
    copy.build();
    let names = names(&geometry);
    let mut state = state_for(&names.iter().map(String::as_str).collect::<Vec<_>>());
    // Ten coordinates: the vehicle's six, then the four modules' deflections [m].
    state["Y"] = json!([1.2, -0.4, 0.09, 0.03, -0.05, 0.7, 0.002, -0.001, 0.0015, -0.0005]);
    state["Yd"] = json!([0.6, 0.2, -0.01, 0.4, -0.3, 0.5, 0.01, -0.02, 0.03, 0.005]);
    let printed = copy.dynamics(&write_state(&copy, &state));
    let g = Geometry::parse(Path::new("vehicle.json"), &geometry.to_string()).unwrap();
    let input = StateFile::parse_for(Path::new("state.json"), &state.to_string(), &g).unwrap();
    let tape = maglev_dynamics::TreeTape::new(&g).unwrap();
    let expected =
        maglev_dynamics::tree_dynamics_json(&tape, InertialParameters::of_geometry(&g), &input);
    assert_eq!(printed["mass_matrix"].as_array().unwrap().len(), 10);
    assert_same_json(&printed, &expected, "");
    // A scenario on it: levitating from the start for 0.1 s, on the generated engine.
    let scenario = json!({
        "geometry": "vehicle.json",
        "guideway": { "entry_length": 10.0 },
        "start": { "position": [-6.0, 2.5], "levitating": true },
        "duration": 0.1,
        "figures": "none"
    });
    let file = copy.dir.join("scenario.json");
    std::fs::write(&file, scenario.to_string()).unwrap();
    let exe =
        target_dir().join("release").join(format!("{}{}", copy.name, std::env::consts::EXE_SUFFIX));
    let out = Command::new(&exe).arg("--scenario").arg(&file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["engine"], "custom");
    assert_eq!(summary["status"], "completed", "{summary}");
    assert_eq!(summary["heads"], 4);
    assert_eq!(summary["heads_at_set_point"], 4, "{summary}");
}

#[test]
fn editing_vehicle_json_and_rebuilding_regenerates_the_dynamics() {
    let copy = Copy::new("edit");
    let shipped: Value =
        serde_json::from_str(&std::fs::read_to_string(copy.dir.join("vehicle.json")).unwrap())
            .unwrap();
    let names = names(&shipped);
    let state = state_for(&names.iter().map(String::as_str).collect::<Vec<_>>());
    let state_file = write_state(&copy, &state);
    copy.build();
    let before = copy.dynamics(&state_file);
    assert_same_json(&before, &tape(&shipped, &state), "");

    // Move the front-left head (magnet and motor) 10 cm forward and rename the vehicle.
    let mut edited = shipped.clone();
    edited["name"] = json!("six-head-carrier-edited");
    for p in edited["points"].as_array_mut().unwrap() {
        if p["name"] == "magnet_front_left" || p["name"] == "motor_front_left" {
            p["position"][0] = json!(0.8);
        }
    }
    copy.write_geometry(&edited);
    let log = copy.build();
    assert!(
        log.contains(&format!("Compiling {}", copy.name)),
        "not rebuilt after the edit:\n{log}"
    );
    let after = copy.dynamics(&state_file);
    assert_same_json(&after, &tape(&edited, &state), "");
    let moved = |v: &Value| v["points"]["magnet_front_left"]["position"].clone();
    assert_ne!(moved(&before), moved(&after));
    assert_ne!(before["generalized_forces"], after["generalized_forces"]);

    // Nothing changed: nothing is rebuilt.
    let log = copy.build();
    assert!(!log.contains(&format!("Compiling {}", copy.name)), "rebuilt without a change:\n{log}");
}

/// `(name, version)` of every registry package in a lockfile.
fn locked(lockfile: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(lockfile).unwrap();
    let mut out = Vec::new();
    for block in text.split("[[package]]").skip(1) {
        let field = |key: &str| {
            block.lines().find_map(|l| l.strip_prefix(key)).map(|v| v.trim_matches('"').to_string())
        };
        if field("source = ").is_some() {
            out.push((field("name = ").unwrap(), field("version = ").unwrap()));
        }
    }
    out
}

#[test]
fn the_example_locks_the_workspaces_versions() {
    // Same versions: the example builds offline from what the workspace downloaded, and
    // shares the workspace's compiled dependencies when both use one target directory.
    let root = locked(&workspace().join("Cargo.lock"));
    let example = locked(&workspace().join("examples/custom-vehicle/Cargo.lock"));
    assert!(example.len() > 20, "{example:?}");
    for package in &example {
        assert!(root.contains(package), "{package:?} of the example is not in Cargo.lock");
    }
}
