//! `maglev dynamics` and `maglev codegen` as a user runs them: output format of
//! docs/formats.md, agreement with the reference data for every engine, clear errors.

mod common;

use std::path::Path;

use common::{maglev, root};

use serde_json::Value;

/// A file `name` holding `content`, in a directory of its own that is removed when the
/// returned value is dropped.
fn temp_file(name: &str, content: &str) -> TempFile {
    let dir = tempfile::Builder::new().prefix("maglev-cli-test-").tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, content).unwrap();
    TempFile { path, _dir: dir }
}

/// See [`temp_file`]; reads as the file's [`Path`].
struct TempFile {
    path: std::path::PathBuf,
    _dir: tempfile::TempDir,
}

impl std::ops::Deref for TempFile {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for TempFile {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

/// `maglev dynamics` of `engine` at the state file `state`: the printed JSON, after checking
/// that the command succeeded.
fn dynamics(geometry: &Path, state: &Path, engine: &str) -> Value {
    let (code, stdout, stderr) = maglev(&[
        "dynamics",
        "--geometry",
        geometry.to_str().unwrap(),
        "--state",
        state.to_str().unwrap(),
        "--engine",
        engine,
    ]);
    assert_eq!(code, 0, "{engine}, {}: {stderr}", state.display());
    serde_json::from_str(&stdout).unwrap()
}

fn flatten(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.push(n.as_f64().unwrap()),
        Value::Array(a) => a.iter().for_each(|x| flatten(x, out)),
        _ => panic!("expected numbers, found {v}"),
    }
}

/// The run-time engines against the reference data of the test vehicle (the generated engine
/// of this binary is the conveyor's: it is compared with them below).
#[test]
fn every_engine_prints_the_reference_values() {
    let data = root().join("tests/reference-data");
    let geometry = data.join("test-vehicle.json");
    let cases: Value = serde_json::from_str(
        &std::fs::read_to_string(data.join("test-vehicle-cases.json")).unwrap(),
    )
    .unwrap();
    for engine in ["tape", "reference"] {
        for (n, case) in cases["cases"].as_array().unwrap().iter().enumerate() {
            let state = temp_file(&format!("state-{engine}-{n}.json"), &case["state"].to_string());
            let got = dynamics(&geometry, &state, engine);
            let want = &case["expected"];
            let mut keys: Vec<&String> = got.as_object().unwrap().keys().collect();
            keys.sort();
            assert_eq!(keys, ["generalized_forces", "gyroscopic", "mass_matrix", "points"]);
            let mut outputs: Vec<(String, &Value, &Value)> =
                ["mass_matrix", "gyroscopic", "generalized_forces"]
                    .iter()
                    .map(|k| (k.to_string(), &got[*k], &want[*k]))
                    .collect();
            for (name, p) in want["points"].as_object().unwrap() {
                for q in ["position", "velocity"] {
                    outputs.push((format!("{name}.{q}"), &got["points"][name][q], &p[q]));
                }
            }
            for (what, g, w) in outputs {
                let (mut gv, mut wv) = (Vec::new(), Vec::new());
                flatten(g, &mut gv);
                flatten(w, &mut wv);
                assert_eq!(gv.len(), wv.len(), "{engine} case {n} {what}");
                let scale = wv.iter().fold(1.0f64, |a, x| a.max(x.abs()));
                for (a, b) in gv.iter().zip(&wv) {
                    assert!((a - b).abs() <= 1e-9 * scale, "{engine} case {n} {what}: {a} vs {b}");
                }
            }
        }
    }
}

/// The conveyor's generated engine prints what the hand-written reference engine prints, at the
/// reference cases' states (their loads and point forces dropped: the points differ).
#[test]
fn generated_engine_prints_what_the_reference_engine_prints() {
    let cases: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("tests/reference-data/test-vehicle-cases.json"))
            .unwrap(),
    )
    .unwrap();
    let geometry = root().join("geometry/conveyor.json");
    for (n, case) in cases["cases"].as_array().unwrap().iter().enumerate() {
        let mut state = case["state"].clone();
        let object = state.as_object_mut().unwrap();
        object.retain(|key, _| ["Y", "Yd", "g0"].contains(&key.as_str()));
        let state = temp_file(&format!("conveyor-state-{n}.json"), &state.to_string());
        let print = |engine: &str| {
            let v = dynamics(&geometry, &state, engine);
            let mut numbers = Vec::new();
            for key in ["mass_matrix", "gyroscopic", "generalized_forces"] {
                flatten(&v[key], &mut numbers);
            }
            for point in v["points"].as_object().unwrap().values() {
                flatten(&point["position"], &mut numbers);
                flatten(&point["velocity"], &mut numbers);
            }
            numbers
        };
        let (generated, reference) = (print("generated"), print("reference"));
        assert_eq!(generated.len(), reference.len());
        let scale = reference.iter().fold(1.0f64, |a, x| a.max(x.abs()));
        for (a, b) in generated.iter().zip(&reference) {
            assert!((a - b).abs() <= 1e-9 * scale, "case {n}: {a} vs {b}");
        }
    }
}

#[test]
fn a_geometry_without_generated_code_falls_back_to_the_tape_engine_unless_generated_is_asked() {
    let mut g: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("geometry/conveyor.json")).unwrap(),
    )
    .unwrap();
    g["points"][0]["position"][0] = serde_json::json!(0.51);
    let geometry = temp_file("moved.json", &g.to_string());
    let state = temp_file("zero.json", r#"{"Y":[0,0,0,0,0,0],"Yd":[0,0,0,0,0,0]}"#);
    let args =
        ["dynamics", "--geometry", geometry.to_str().unwrap(), "--state", state.to_str().unwrap()];
    // No engine named: the tape engine, said on stderr, and the same numbers as --engine tape.
    let (code, fallback, stderr) = maglev(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("moved.json") && stderr.contains("tape engine"), "{stderr}");
    let (code, tape, stderr) = maglev(&[&args[..], &["--engine", "tape"]].concat());
    assert_eq!(code, 0, "{stderr}");
    assert!(tape.contains("mass_matrix"));
    assert_eq!(fallback, tape);
    // The generated engine asked for by name: refused, naming the file and the engine.
    let (code, _, stderr) = maglev(&[&args[..], &["--engine", "generated"]].concat());
    assert_eq!(code, 1);
    assert!(stderr.contains("moved.json") && stderr.contains("generated engine"), "{stderr}");
}

#[test]
fn bad_state_files_name_file_field_and_reason() {
    let geometry = root().join("geometry/conveyor.json");
    let cases = [
        (r#"{"Y":[0,0,0,0,0],"Yd":[0,0,0,0,0,0]}"#, "`Y`", "expected 6 elements, found 5"),
        (r#"{"Y":[0,0,0,0,0,0]}"#, "`Yd`", "missing"),
        (r#"{"Y":[0,0,0,0,0,0],"Yd":[0,0,0,0,0,"a"]}"#, "`Yd[5]`", "expected a number"),
        (
            r#"{"Y":[0,0,0,0,0,0],"Yd":[0,0,0,0,0,0],"forces":{"wheel":[1,2,3]}}"#,
            "`forces.wheel`",
            "does not have",
        ),
        (
            r#"{"Y":[0,0,0,0,0,0],"Yd":[0,0,0,0,0,0],"load":{"mass":-1,"position":[0,0,0]}}"#,
            "`load.mass`",
            "negative",
        ),
        (r#"{"Y":[0,0,0,0,0,0],"Yd":[0,0,0,0,0,0],"g0":1e999}"#, "", "JSON"),
        ("{not json", "", "not valid JSON"),
    ];
    for (n, (content, field, reason)) in cases.iter().enumerate() {
        let state = temp_file(&format!("bad-{n}.json"), content);
        let (code, stdout, stderr) = maglev(&[
            "dynamics",
            "--geometry",
            geometry.to_str().unwrap(),
            "--state",
            state.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "case {n}: {stdout}");
        assert!(stderr.contains(&format!("bad-{n}.json")), "case {n}: {stderr}");
        assert!(stderr.contains(field), "case {n}: {stderr}");
        assert!(stderr.contains(reason), "case {n}: {stderr}");
        assert!(!stderr.contains("panicked"), "case {n}: {stderr}");
    }
}

#[test]
fn codegen_writes_parsable_rust_and_a_summary() {
    let out = temp_file("generated.rs", "");
    let geometry = root().join("geometry/conveyor.json");
    let (code, stdout, stderr) = maglev(&[
        "codegen",
        "--geometry",
        geometry.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--type-name",
        "MyConveyor",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("operations") && stdout.contains("sin/cos") && stdout.contains(" ms"));
    let code = std::fs::read_to_string(&out).unwrap();
    assert!(code.contains("pub struct MyConveyor"));
    assert!(code.contains("impl dynamics::VehicleDynamics for MyConveyor"));
    let (code, _, stderr) = maglev(&["codegen", "--geometry", "/nonexistent/g.json"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("/nonexistent/g.json") && stderr.contains("cannot read"), "{stderr}");
    let (code, _, stderr) = maglev(&["codegen"]);
    assert_eq!(code, 2, "{stderr}");
}

/// A multibody geometry: the reference engine prints M of size 7 and the MuJoCo values of
/// the reference data (a case without a load, which the state reader takes as written); the
/// other engines and a state of the wrong size are refused with clear messages.
#[test]
fn a_tree_runs_on_the_reference_engine_only() {
    let data = root().join("tests/reference-data");
    let geometry = data.join("two-body.json");
    let cases: Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("two-body-cases.json")).unwrap())
            .unwrap();
    for n in [0, 2, 4] {
        let case = &cases["cases"][n];
        let state = temp_file(&format!("tree-state-{n}.json"), &case["state"].to_string());
        for engine in ["reference", "tape"] {
            let got = dynamics(&geometry, &state, engine);
            assert_eq!(got["mass_matrix"].as_array().unwrap().len(), 7);
            for key in ["mass_matrix", "gyroscopic", "generalized_forces", "points"] {
                let (mut a, mut b) = (Vec::new(), Vec::new());
                if key == "points" {
                    for name in ["magnet_front_left", "tray_edge_left", "tray_edge_right"] {
                        for q in ["position", "velocity"] {
                            flatten(&got[key][name][q], &mut a);
                            flatten(&case["expected"][key][name][q], &mut b);
                        }
                    }
                } else {
                    flatten(&got[key], &mut a);
                    flatten(&case["expected"][key], &mut b);
                }
                let scale = b.iter().fold(1.0f64, |s, x| s.max(x.abs()));
                assert_eq!(a.len(), b.len(), "{key}");
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() <= 1e-9 * scale, "{engine}, case {n} {key}: {x} vs {y}");
                }
            }
        }
    }
    let state = temp_file("tree-state.json", &cases["cases"][0]["state"].to_string());
    {
        let engine = "generated";
        let (code, stdout, stderr) = maglev(&[
            "dynamics",
            "--geometry",
            geometry.to_str().unwrap(),
            "--state",
            state.to_str().unwrap(),
            "--engine",
            engine,
        ]);
        assert_eq!(code, 1, "{engine}: {stderr}");
        assert!(stdout.is_empty());
        assert!(
            stderr.contains("two-body.json")
                && stderr.contains(&format!("the {engine} engine"))
                && stderr.contains("sprung-conveyor"),
            "{stderr}"
        );
    }
    // Without --engine: the tape engine, with a note.
    let (code, stdout, stderr) = maglev(&[
        "dynamics",
        "--geometry",
        geometry.to_str().unwrap(),
        "--state",
        state.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("using the tape engine"), "{stderr}");
    assert!(stdout.contains("mass_matrix"));
    // Six coordinates for a tree of seven: the file and the field are named.
    for (text, field, reason) in [
        (r#"{"Y":[0,0,0,0,0,0],"Yd":[0,0,0,0,0,0,0]}"#, "`Y`", "expected 7 elements"),
        (r#"{"Y":[0,0,0,0,0,0,0],"Yd":[0,0,0,0,0,0,0,0]}"#, "`Yd`", "too many elements (found 8"),
    ] {
        let bad = temp_file("tree-bad-state.json", text);
        let (code, _, stderr) = maglev(&[
            "dynamics",
            "--geometry",
            geometry.to_str().unwrap(),
            "--state",
            bad.to_str().unwrap(),
            "--engine",
            "reference",
        ]);
        assert_eq!(code, 1, "{stderr}");
        assert!(
            stderr.contains("tree-bad-state.json")
                && stderr.contains(field)
                && stderr.contains(reason),
            "{stderr}"
        );
        assert!(stderr.contains("6 for the vehicle and 1 joint coordinates"), "{stderr}");
    }
}

/// The conveyor with `extra` sensor points spread over the body, and their positions.
fn conveyor_with_sensors(extra: usize) -> (Value, Vec<[f64; 3]>) {
    let mut geometry: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("geometry/conveyor.json")).unwrap(),
    )
    .unwrap();
    let positions: Vec<[f64; 3]> = (0..extra)
        .map(|i| {
            let f = i as f64 / extra as f64;
            [f - 0.5, 0.5 - (7.0 * f).fract(), 0.1 * (13.0 * f).fract() - 0.05]
        })
        .collect();
    let points = geometry["points"].as_array_mut().unwrap();
    for (i, p) in positions.iter().enumerate() {
        points.push(
            serde_json::json!({ "name": format!("sensor_{i}"), "kind": "sensor", "position": p }),
        );
    }
    (geometry, positions)
}

/// The most points a geometry file may have, on the engine that takes any number: it answers
/// (it took minutes, first from a CSE quadratic in the force points' distinct coefficients,
/// then from searches through the points' arms and checked kinematics), and each
/// point is where the body's pose puts it (upright, at O = (0, 2.5, 0.1): O + p).
#[test]
fn the_tape_engine_evaluates_a_geometry_of_the_most_points_a_file_may_have() {
    let (geometry, positions) = conveyor_with_sensors(65_535 - 12);
    let geometry = temp_file("most-points.json", &geometry.to_string());
    let state = temp_file(
        "most-points-state.json",
        r#"{ "Y": [0, 2.5, 0.1, 0, 0, 0], "Yd": [1, 0, 0, 0, 0, 0] }"#,
    );
    let out = dynamics(&geometry, &state, "tape");
    let points = out["points"].as_object().unwrap();
    assert_eq!(points.len(), 65_535);
    for (i, p) in positions.iter().enumerate().step_by(997) {
        let position = &points[&format!("sensor_{i}")]["position"];
        let expected = [p[0], 2.5 + p[1], 0.1 + p[2]];
        for k in 0..3 {
            let got = position[k].as_f64().unwrap();
            assert!((got - expected[k]).abs() < 1e-12, "sensor_{i}: {position} vs {expected:?}");
        }
    }
    // Sensors carry no mass: M is the conveyor's.
    let conveyor = dynamics(&root().join("geometry/conveyor.json"), &state, "tape");
    assert_eq!(out["mass_matrix"], conveyor["mass_matrix"]);
}

#[test]
fn code_is_generated_for_at_most_1024_points_and_the_refusal_says_what_to_use() {
    let (geometry, _) = conveyor_with_sensors(1025 - 12);
    let geometry = temp_file("too-many-points.json", &geometry.to_string());
    let (code, _, stderr) = maglev(&["codegen", "--geometry", geometry.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("1025 points: code is generated for at most 1024"), "{stderr}");
    assert!(stderr.contains("tape engine"), "{stderr}");
}

/// A chain of the most bodies a geometry file may have (1 024), too large for a run, is
/// evaluated by the recursive engine: the mass matrix is symmetric and its translational
/// block is the total mass (the conveyor's 80 kg and 1 024 links of 10 g).
#[test]
fn the_recursive_engine_evaluates_a_chain_of_the_most_bodies_a_file_may_have() {
    let mut geometry: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("geometry/conveyor.json")).unwrap(),
    )
    .unwrap();
    let links = 1024;
    let bodies: Vec<Value> = (0..links)
        .map(|i| {
            let parent = if i == 0 { "vehicle".to_string() } else { format!("link_{}", i - 1) };
            serde_json::json!({
                "name": format!("link_{i}"), "parent": parent, "mass": 0.01,
                "center_of_mass": [0.0, 0.0, 0.0],
                "inertia": [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]],
                "joint": { "type": "revolute", "axis": [0.0, 0.0, 1.0], "position": [0.01, 0.0, 0.0] }
            })
        })
        .collect();
    geometry["name"] = "long-chain".into();
    geometry["bodies"] = bodies.into();
    let geometry = temp_file("chain-1024.json", &geometry.to_string());
    let n = 6 + links;
    let mut y = vec![0.0; n];
    y[1] = 2.5;
    for (k, q) in y.iter_mut().enumerate().skip(6) {
        *q = 0.001 * k as f64;
    }
    let state = serde_json::json!({ "Y": y, "Yd": vec![0.1; n] });
    let state = temp_file("chain-1024-state.json", &state.to_string());
    let out = dynamics(&geometry, &state, "reference");
    let m = out["mass_matrix"].as_array().unwrap();
    assert_eq!(m.len(), n);
    let entry = |i: usize, j: usize| m[i][j].as_f64().unwrap();
    for axis in 0..3 {
        assert!((entry(axis, axis) - (80.0 + 0.01 * links as f64)).abs() < 1e-9);
    }
    for i in (0..n).step_by(37) {
        for j in (0..n).step_by(41) {
            assert!((entry(i, j) - entry(j, i)).abs() < 1e-12 * (1.0 + entry(i, j).abs()));
        }
    }
}
