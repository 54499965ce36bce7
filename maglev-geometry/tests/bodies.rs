//! Geometries with `bodies`: what a valid tree reads into, that a file without bodies reads as
//! before, and every bad tree refused naming the file, the field and the reason.

use std::path::{Path, PathBuf};

use maglev_geometry::{Geometry, InputError, JointKind, MAX_BODIES};
use serde_json::{json, Value};

const FILE: &str = "dir/tree.json";

/// A vehicle with a tray on a revolute joint, an arm on the tray (prismatic) and a fixed
/// bracket on the vehicle; points on three of the bodies.
fn valid() -> Value {
    json!({
        "name": "tree",
        "vehicle": { "mass": 80.0, "inertia": [[13.91, 0, 0], [0, 14.06, 0], [0, 0, 26.49]] },
        "bodies": [
            { "name": "tray", "parent": "vehicle",
              "joint": { "type": "revolute", "axis": [1, 0, 0], "position": [0, 0, 0.18],
                         "stiffness": 900.0, "damping": 25.0, "rest": 0.1 },
              "mass": 6.0, "center_of_mass": [0.02, 0, 0.05],
              "inertia": [[0.40, 0, 0.01], [0, 0.30, 0], [0.01, 0, 0.62]] },
            { "name": "bracket", "parent": "vehicle",
              "joint": { "type": "fixed", "position": [0.3, 0, -0.1] },
              "mass": 1.0, "center_of_mass": [0, 0, 0],
              "inertia": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]] },
            { "name": "arm", "parent": "tray",
              "joint": { "type": "prismatic", "axis": [0, 0.6, 0.8], "position": [0.1, 0, 0.1] },
              "mass": 0.5, "center_of_mass": [0, 0.1, 0],
              "inertia": [[0.002, 0, 0], [0, 0.001, 0], [0, 0, 0.002]] }
        ],
        "points": [
            { "name": "magnet", "kind": "support_magnet", "position": [0.5, 0.5, -0.08] },
            { "name": "edge", "kind": "sensor", "body": "tray", "position": [0, 0.35, 0.04] },
            { "name": "tip", "kind": "sensor", "body": "arm", "position": [0, 0.2, 0] },
            { "name": "base", "kind": "sensor", "body": "vehicle", "position": [0, 0, 0] }
        ]
    })
}

fn parse_value(v: &Value) -> Result<Geometry, InputError> {
    Geometry::parse(Path::new(FILE), &serde_json::to_string_pretty(v).unwrap())
}

fn edited(edit: impl FnOnce(&mut Value)) -> Value {
    let mut v = valid();
    edit(&mut v);
    v
}

/// Asserts an error about `field` of `FILE` whose reason contains every one of `words`.
fn expect_error(v: &Value, field: &str, words: &[&str]) {
    let e = match parse_value(v) {
        Ok(g) => panic!("accepted, expected an error about `{field}` ({words:?}): {g:?}"),
        Err(e) => e,
    };
    assert_eq!(e.file, PathBuf::from(FILE), "wrong file in {e}");
    assert_eq!(e.field, field, "wrong field in {e}");
    for w in words {
        assert!(e.reason.contains(w), "reason of `{e}` should contain `{w}`");
    }
    assert!(e.line.is_some(), "no line in {e}");
}

#[test]
fn a_tree_reads_into_bodies_parents_joints_and_point_bodies() {
    let g = parse_value(&valid()).unwrap();
    assert!(g.is_multibody());
    assert_eq!(g.bodies().len(), 3);
    assert_eq!(g.coordinate_count(), 8, "6 + revolute + prismatic; the fixed joint has none");
    let tray = &g.bodies()[0];
    assert_eq!((tray.name.as_str(), tray.parent), ("tray", 0));
    assert_eq!(tray.joint.kind, JointKind::Revolute);
    assert_eq!(tray.joint.axis, [1.0, 0.0, 0.0]);
    assert_eq!(tray.joint.position, [0.0, 0.0, 0.18]);
    assert_eq!((tray.joint.stiffness, tray.joint.damping, tray.joint.rest), (900.0, 25.0, 0.1));
    assert_eq!((tray.mass, tray.center_of_mass), (6.0, [0.02, 0.0, 0.05]));
    assert_eq!(tray.inertia[0][2], 0.01);
    assert_eq!(g.bodies()[1].joint.kind, JointKind::Fixed);
    assert_eq!(g.bodies()[1].joint.axis, [0.0; 3]);
    // Stiffness, damping and rest default to zero.
    let arm = &g.bodies()[2];
    assert_eq!(
        (arm.parent, arm.joint.stiffness, arm.joint.damping, arm.joint.rest),
        (1, 0.0, 0.0, 0.0)
    );
    assert_eq!(g.body_index("vehicle"), Some(0));
    assert_eq!(g.body_index("arm"), Some(3));
    assert_eq!(g.body_index("nothing"), None);
    let bodies: Vec<usize> = (0..g.points().len()).map(|i| g.point_body(i)).collect();
    assert_eq!(bodies, [0, 1, 3, 0]);
    // Beyond the recorded list every point is on the vehicle.
    assert_eq!(g.point_body(17), 0);
}

#[test]
fn a_file_without_bodies_reads_as_a_single_body() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json"),
    )
    .unwrap();
    let g = Geometry::parse(Path::new("conveyor.json"), &text).unwrap();
    assert!(!g.is_multibody());
    assert!(g.bodies().is_empty() && (0..g.points().len()).all(|p| g.point_body(p) == 0));
    assert_eq!(g.coordinate_count(), 6);
    // An explicit empty list and points that name the vehicle give the same geometry.
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["bodies"] = json!([]);
    for p in v["points"].as_array_mut().unwrap() {
        p["body"] = json!("vehicle");
    }
    assert_eq!(Geometry::parse(Path::new("conveyor.json"), &v.to_string()).unwrap(), g);
}

#[test]
fn bad_parents_are_refused() {
    expect_error(
        &edited(|v| v["bodies"][0]["parent"] = json!("chassis")),
        "bodies[0].parent",
        &["unknown parent `chassis`"],
    );
    // A parent listed after its child.
    expect_error(
        &edited(|v| v["bodies"][0]["parent"] = json!("arm")),
        "bodies[0].parent",
        &["`arm` is listed later", "bodies[2]"],
    );
    expect_error(
        &edited(|v| v["bodies"][2]["parent"] = json!("arm")),
        "bodies[2].parent",
        &["cannot be its own parent"],
    );
}

#[test]
fn duplicate_and_bad_body_names_are_refused() {
    expect_error(
        &edited(|v| v["bodies"][2]["name"] = json!("tray")),
        "bodies[2].name",
        &["duplicate body name `tray`"],
    );
    expect_error(
        &edited(|v| v["bodies"][0]["name"] = json!("vehicle")),
        "bodies[0].name",
        &["duplicate body name `vehicle`"],
    );
    expect_error(
        &edited(|v| v["bodies"][1]["name"] = json!("a b")),
        "bodies[1].name",
        &["letters"],
    );
}

#[test]
fn bad_joints_are_refused() {
    expect_error(
        &edited(|v| v["bodies"][0]["joint"]["axis"] = json!([1.0, 1e-4, 0.0])),
        "bodies[0].joint.axis",
        &["unit vector"],
    );
    expect_error(
        &edited(|v| v["bodies"][2]["joint"]["axis"] = json!([0, 0, 0])),
        "bodies[2].joint.axis",
        &["unit vector", "length 0"],
    );
    // Within 1e-9 of unit length is accepted.
    let g = parse_value(&edited(|v| v["bodies"][0]["joint"]["axis"] = json!([1.0 + 5e-10, 0, 0])));
    assert!(g.is_ok(), "{g:?}");
    let mut v = valid();
    v["bodies"][0]["joint"].as_object_mut().unwrap().remove("axis");
    let e = parse_value(&v).unwrap_err();
    assert_eq!(e.field, "bodies[0].joint.axis", "{e}");
    expect_error(
        &edited(|v| v["bodies"][1]["joint"]["axis"] = json!([1, 0, 0])),
        "bodies[1].joint.axis",
        &["fixed joint has no axis"],
    );
    expect_error(
        &edited(|v| v["bodies"][1]["joint"]["stiffness"] = json!(10.0)),
        "bodies[1].joint.stiffness",
        &["fixed joint"],
    );
    expect_error(
        &edited(|v| v["bodies"][0]["joint"]["damping"] = json!(-1.0)),
        "bodies[0].joint.damping",
        &["must not be negative"],
    );
    expect_error(
        &edited(|v| v["bodies"][0]["joint"]["stiffness"] = json!(-900.0)),
        "bodies[0].joint.stiffness",
        &["must not be negative"],
    );
    let e =
        parse_value(&edited(|v| v["bodies"][0]["joint"]["type"] = json!("revolut"))).unwrap_err();
    assert_eq!(e.field, "bodies[0].joint.type", "{e}");
    assert!(e.reason.contains("did you mean `revolute`?"), "{e}");
}

#[test]
fn bad_masses_and_inertias_are_refused() {
    for mass in [0.0, -6.0] {
        expect_error(
            &edited(|v| v["bodies"][0]["mass"] = json!(mass)),
            "bodies[0].mass",
            &["must be positive"],
        );
    }
    expect_error(
        &edited(|v| v["bodies"][2]["inertia"] = json!([[1, 0, 0], [0, 1, 0], [0, 0, 3]])),
        "bodies[2].inertia",
        &["triangle inequality"],
    );
    expect_error(
        &edited(|v| v["bodies"][0]["inertia"] = json!([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])),
        "bodies[0].inertia",
        &["not symmetric"],
    );
    expect_error(
        &edited(|v| v["bodies"][1]["inertia"] = json!([[1, 0, 0], [0, -1, 0], [0, 0, 1]])),
        "bodies[1].inertia",
        &["not positive definite"],
    );
}

#[test]
fn points_on_unknown_bodies_and_too_many_bodies_are_refused() {
    expect_error(
        &edited(|v| v["points"][1]["body"] = json!("trey")),
        "points[1].body",
        &["unknown body `trey`"],
    );
    let e = parse_value(&edited(|v| v["bodies"][0]["colour"] = json!("red"))).unwrap_err();
    assert_eq!(e.field, "bodies[0].colour", "{e}");
    let body = valid()["bodies"][1].clone();
    let many: Vec<Value> = (0..=MAX_BODIES)
        .map(|i| {
            let mut b = body.clone();
            b["name"] = json!(format!("b{i}"));
            b
        })
        .collect();
    expect_error(&edited(|v| v["bodies"] = json!(many)), "bodies", &["at most 1024"]);
}
