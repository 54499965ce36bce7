//! Bad state files (`maglev dynamics --state`): every rejection names the file, the field and
//! the reason. Each case breaks one thing of a valid state file.

use std::path::{Path, PathBuf};

use maglev_dynamics::{Geometry, Matrix3, Vector3};
use maglev_dynamics::{StateFile, STANDARD_GRAVITY};
use maglev_geometry::InputError;
use serde_json::{json, Value};

const FILE: &str = "runs/bad-state.json";

fn geometry() -> Geometry {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometry/conveyor.json");
    Geometry::read(&path).unwrap()
}

fn valid() -> Value {
    json!({
        "Y": [0.1, 2.5, 0.0, 0.01, -0.02, 0.3],
        "Yd": [1.0, 0.0, 0.0, 0.0, 0.0, 0.1],
        "load": {
            "mass": 25.0,
            "position": [0.0, 0.0, 0.25],
            "inertia": [[1.0, 0.1, 0.0], [0.1, 1.2, 0.0], [0.0, 0.0, 1.5]]
        },
        "forces": { "magnet_front_left": [0.0, 0.0, 200.0], "motor_rear_right": [30.0, 0.0, 5.0] },
        "g0": 9.81
    })
}

fn parse(v: &Value) -> Result<StateFile, InputError> {
    StateFile::parse(Path::new(FILE), &serde_json::to_string(v).unwrap(), geometry().points())
}

fn edited(edit: impl FnOnce(&mut Value)) -> Value {
    let mut v = valid();
    edit(&mut v);
    v
}

fn expect_error(v: &Value, field: &str, words: &[&str]) {
    let e = match parse(v) {
        Ok(s) => panic!("accepted, expected an error about `{field}` ({words:?}): {s:?}"),
        Err(e) => e,
    };
    assert_eq!(e.file, PathBuf::from(FILE), "wrong file in {e}");
    assert_eq!(e.field, field, "wrong field in {e}");
    for w in words {
        assert!(e.reason.contains(w), "reason of `{e}` should contain `{w}`");
    }
}

#[test]
fn the_valid_state_parses() {
    let g = geometry();
    let s = parse(&valid()).unwrap();
    assert_eq!(s.state.coordinates[1], 2.5);
    assert_eq!(s.state.rates[5], 0.1);
    assert_eq!(s.g0, 9.81);
    let load = s.load.unwrap();
    assert_eq!(load.mass, 25.0);
    assert_eq!(load.inertia[(0, 1)], 0.1);
    assert_eq!(s.forces.len(), g.points().len());
    assert_eq!(
        s.forces[g.point_index("magnet_front_left").unwrap()],
        Vector3::new(0.0, 0.0, 200.0)
    );
    assert_eq!(s.forces[g.point_index("motor_rear_right").unwrap()], Vector3::new(30.0, 0.0, 5.0));
    assert_eq!(s.forces.iter().filter(|f| **f != Vector3::zeros()).count(), 2);
    // Optional parts: no load, no forces, default g0; a point-mass load has no inertia.
    let minimal = json!({ "Y": [0, 0, 0, 0, 0, 0], "Yd": [0, 0, 0, 0, 0, 0] });
    let s = parse(&minimal).unwrap();
    assert!(s.load.is_none());
    assert_eq!(s.g0, STANDARD_GRAVITY);
    assert!(s.forces.iter().all(|f| *f == Vector3::zeros()));
    let point_mass = edited(|v| drop(v["load"].as_object_mut().unwrap().remove("inertia")));
    assert_eq!(parse(&point_mass).unwrap().load.unwrap().inertia, Matrix3::zeros());
}

#[test]
fn wrong_lengths_of_y_and_yd() {
    expect_error(
        &edited(|v| v["Y"] = json!([0, 0, 0, 0, 0])),
        "Y",
        &["expected 6 elements, found 5"],
    );
    expect_error(
        &edited(|v| v["Y"] = json!([0, 0, 0, 0, 0, 0, 0])),
        "Y",
        &["too many elements (found 7)"],
    );
    expect_error(&edited(|v| v["Yd"] = json!([])), "Yd", &["expected 6 elements, found 0"]);
    expect_error(&edited(|v| v["Yd"][3] = json!("0.1")), "Yd[3]", &["expected a number"]);
    expect_error(
        &edited(|v| drop(v.as_object_mut().unwrap().remove("Y"))),
        "Y",
        &["missing required field"],
    );
}

#[test]
fn forces_for_a_point_the_geometry_lacks() {
    let v = edited(|v| v["forces"]["magnet_middle"] = json!([0.0, 0.0, 1.0]));
    expect_error(&v, "forces.magnet_middle", &["magnet_middle", "geometry does not have"]);
    let v = edited(|v| v["forces"]["magnet_front_left"] = json!([0.0, 1.0]));
    expect_error(&v, "forces.magnet_front_left", &["expected 3 elements, found 2"]);
    expect_error(&edited(|v| v["forces"] = json!([1, 2, 3])), "forces", &["expected an object"]);
}

#[test]
fn negative_load_mass() {
    let v = edited(|v| v["load"]["mass"] = json!(-25.0));
    expect_error(&v, "load.mass", &["must not be negative", "-25"]);
    // A zero load is allowed.
    assert_eq!(parse(&edited(|v| v["load"]["mass"] = json!(0.0))).unwrap().load.unwrap().mass, 0.0);
}

#[test]
fn bad_load_inertia() {
    let cases: [(&str, Value, &[&str]); 5] = [
        (
            "load.inertia",
            json!([[1.0, 0.1, 0.0], [0.2, 1.2, 0.0], [0.0, 0.0, 1.5]]),
            &["not symmetric"],
        ),
        (
            "load.inertia",
            json!([[1.0, 0.0, 0.0], [0.0, -1.2, 0.0], [0.0, 0.0, 1.5]]),
            &["not positive definite"],
        ),
        (
            "load.inertia",
            json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.5]]),
            &["triangle inequality"],
        ),
        (
            "load.inertia",
            json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
            &["expected 3 elements, found 2"],
        ),
        ("load.inertia[2]", json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0]]), &["found 2"]),
    ];
    for (field, inertia, words) in cases {
        expect_error(&edited(|v| v["load"]["inertia"] = inertia), field, words);
    }
    expect_error(
        &edited(|v| v["load"]["position"] = json!([0.0, 0.25])),
        "load.position",
        &["expected 3 elements"],
    );
    expect_error(
        &edited(|v| v["load"]["inertial"] = json!([[1, 0, 0], [0, 1, 0], [0, 0, 1]])),
        "load.inertial",
        &["unknown field"],
    );
}

#[test]
fn other_bad_fields() {
    expect_error(&edited(|v| v["g0"] = json!(-9.81)), "g0", &["must not be negative"]);
    expect_error(&edited(|v| v["gravity"] = json!(9.81)), "gravity", &["unknown field"]);
    let text = serde_json::to_string(&valid()).unwrap().replace("9.81", "1e999");
    let e = StateFile::parse(Path::new(FILE), &text, geometry().points()).unwrap_err();
    assert_eq!((e.file.to_str(), e.field.as_str()), (Some(FILE), ""));
    assert!(e.reason.contains("number out of range") && e.reason.contains("finite"), "{e}");
}
