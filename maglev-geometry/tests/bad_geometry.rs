//! Bad geometry files: every rejection names the file, the field and the reason, and nothing
//! panics. Each case starts from a valid geometry and breaks one thing, so a test fails both
//! when a bad input is accepted and when the error points at the wrong place.

use std::path::{Path, PathBuf};

use maglev_geometry::InputError;
use maglev_geometry::{symmetric_eigenvalues, Geometry, PointKind};
use serde_json::{json, Value};

const FILE: &str = "dir/bad-geometry.json";

/// A valid geometry with a full (non-diagonal) inertia tensor and two points.
fn valid() -> Value {
    json!({
        "name": "probe",
        "vehicle": {
            "mass": 80.0,
            "inertia": [[3.1, -0.12, 0.35], [-0.12, 7.3, -0.05], [0.35, -0.05, 9.1]]
        },
        "options": { "small_angle": false },
        "points": [
            { "name": "magnet_a", "kind": "support_magnet", "position": [0.5, 0.5, -0.08] },
            { "name": "motor_b", "kind": "motor", "position": [-0.5, 0.5, -0.08] }
        ]
    })
}

fn parse(text: &str) -> Result<Geometry, InputError> {
    Geometry::parse(Path::new(FILE), text)
}

fn parse_value(v: &Value) -> Result<Geometry, InputError> {
    parse(&serde_json::to_string_pretty(v).unwrap())
}

/// The valid geometry with `edit` applied.
fn edited(edit: impl FnOnce(&mut Value)) -> Value {
    let mut v = valid();
    edit(&mut v);
    v
}

/// Asserts that `result` is an error about `field` of `FILE` whose reason contains every one
/// of `words`, and returns it.
fn expect_error<T: std::fmt::Debug>(
    result: Result<T, InputError>,
    field: &str,
    words: &[&str],
) -> InputError {
    let e = match result {
        Ok(v) => panic!("accepted, expected an error about `{field}` ({words:?}): {v:?}"),
        Err(e) => e,
    };
    assert_eq!(e.file, PathBuf::from(FILE), "wrong file in {e}");
    assert_eq!(e.field, field, "wrong field in {e}");
    for w in words {
        assert!(e.reason.contains(w), "reason of `{e}` should contain `{w}`");
    }
    // The one-line message names file and field.
    let line = e.to_string();
    assert!(line.starts_with(FILE), "{line}");
    if !field.is_empty() {
        assert!(line.contains(&format!("`{field}`")), "{line}");
    }
    assert!(!line.contains('\n'), "message is one line: {line}");
    e
}

#[test]
fn the_valid_geometry_parses() {
    let g = parse_value(&valid()).unwrap();
    assert_eq!(g.name(), "probe");
    assert_eq!(g.mass(), 80.0);
    assert_eq!(g.points().len(), 2);
    assert_eq!(g.points()[1].kind, PointKind::Motor);
    assert_eq!(g.points()[0].position, [0.5, 0.5, -0.08]);
    assert!(!g.options().small_angle);
}

#[test]
fn malformed_json() {
    let e = expect_error(parse(r#"{"name": "probe", "vehicle": "#), "", &["not valid JSON"]);
    assert_eq!((e.line, e.column), (Some(1), Some(29)), "{e}");
    expect_error(parse(""), "", &["not valid JSON"]);
    expect_error(parse(r#"{"name": "probe",}"#), "", &["not valid JSON"]);
    // NaN and Infinity are not JSON.
    let text = serde_json::to_string(&valid()).unwrap().replace("80.0", "NaN");
    expect_error(parse(&text), "", &["not valid JSON"]);
    let text = serde_json::to_string(&valid()).unwrap().replace("80.0", "Infinity");
    expect_error(parse(&text), "", &["not valid JSON"]);
}

#[test]
fn missing_file() {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("no-such-dir/no-such-geometry.json");
    let e = Geometry::read(&path).unwrap_err();
    assert_eq!(e.file, path);
    assert_eq!(e.field, "");
    assert!(e.reason.contains("cannot read file"), "{e}");
}

#[test]
fn top_level_is_not_an_object() {
    expect_error(parse("[1, 2, 3]"), "", &["expected an object", "an array"]);
    expect_error(parse("42"), "", &["expected an object", "a number"]);
}

/// A change to the valid geometry.
type Edit = fn(&mut Value);

#[test]
fn missing_fields() {
    let cases: [(&str, Edit); 6] = [
        ("name", |v| drop(v.as_object_mut().unwrap().remove("name"))),
        ("vehicle", |v| drop(v.as_object_mut().unwrap().remove("vehicle"))),
        ("points", |v| drop(v.as_object_mut().unwrap().remove("points"))),
        ("vehicle.mass", |v| drop(v["vehicle"].as_object_mut().unwrap().remove("mass"))),
        ("vehicle.inertia", |v| drop(v["vehicle"].as_object_mut().unwrap().remove("inertia"))),
        ("points[1].kind", |v| drop(v["points"][1].as_object_mut().unwrap().remove("kind"))),
    ];
    for (field, edit) in cases {
        expect_error(parse_value(&edited(edit)), field, &["missing required field"]);
    }
    // null is a value of the wrong type, not an absent field.
    let v = edited(|v| v["points"][0]["position"] = Value::Null);
    expect_error(parse_value(&v), "points[0].position", &["expected an array", "found null"]);
}

#[test]
fn mistyped_fields() {
    let cases: [(&str, Edit, &str); 9] = [
        ("vehicle.mass", |v| v["vehicle"]["mass"] = json!("80"), "found a string"),
        ("name", |v| v["name"] = json!(5), "expected a string"),
        ("points", |v| v["points"] = json!({}), "expected an array"),
        ("points[0]", |v| v["points"][0] = json!("magnet"), "expected an object"),
        ("points[1].name", |v| v["points"][1]["name"] = json!(["x"]), "expected a string"),
        (
            "points[0].position",
            |v| v["points"][0]["position"] = json!("0,0,0"),
            "expected an array",
        ),
        ("points[0].position[2]", |v| v["points"][0]["position"][2] = json!(true), "a boolean"),
        ("vehicle.inertia[1][0]", |v| v["vehicle"]["inertia"][1][0] = json!(null), "found null"),
        ("options.small_angle", |v| v["options"]["small_angle"] = json!("yes"), "true or false"),
    ];
    for (field, edit, word) in cases {
        expect_error(parse_value(&edited(edit)), field, &[word]);
    }
}

#[test]
fn unknown_and_empty_fields() {
    // A misspelt field is reported, not ignored.
    let v = edited(|v| {
        v["vehicle"].as_object_mut().unwrap().insert("mas".into(), json!(80.0));
    });
    expect_error(parse_value(&v), "vehicle.mas", &["unknown field", "mass"]);
    let v = edited(|v| v["options"] = json!({ "small_angles": true }));
    expect_error(parse_value(&v), "options.small_angles", &["unknown field", "small_angle"]);
    let v = edited(|v| v["points"][0]["positon"] = json!([0, 0, 0]));
    expect_error(parse_value(&v), "points[0].positon", &["unknown field"]);
    expect_error(parse_value(&edited(|v| v["name"] = json!(""))), "name", &["must not be empty"]);
    // A line break in the name would split every message that names the vehicle.
    let v = edited(|v| v["name"] = json!("con\nveyor"));
    expect_error(parse_value(&v), "name", &["control characters", "\"con\\nveyor\""]);
    let v = edited(|v| v["points"][1]["name"] = json!("front left"));
    expect_error(parse_value(&v), "points[1].name", &["front left", "letters, digits"]);
}

#[test]
fn wrong_vector_lengths() {
    let v = edited(|v| v["points"][0]["position"] = json!([0.5, 0.5]));
    expect_error(parse_value(&v), "points[0].position", &["expected 3 elements, found 2"]);
    let v = edited(|v| v["points"][1]["position"] = json!([0.5, 0.5, 0.0, 1.0]));
    expect_error(parse_value(&v), "points[1].position", &["too many elements (found 4)"]);
    let v = edited(|v| v["vehicle"]["inertia"] = json!([[1, 0, 0], [0, 1, 0]]));
    expect_error(parse_value(&v), "vehicle.inertia", &["expected 3 elements, found 2"]);
    let v = edited(|v| v["vehicle"]["inertia"][1] = json!([0, 1, 0, 0]));
    expect_error(parse_value(&v), "vehicle.inertia[1]", &["too many elements (found 4)"]);
    let v = edited(|v| v["vehicle"]["inertia"] = json!([1, 1, 1]));
    expect_error(
        parse_value(&v),
        "vehicle.inertia[0]",
        &["expected an array", "found a number (1)"],
    );
}

#[test]
fn numbers_too_large_for_f64() {
    // JSON cannot hold NaN or infinities; the closest is a literal that overflows f64.
    // serde_json refuses it while parsing ("number out of range" with line and column), so the
    // error is about the whole file; the reason says where and what the limit is.
    let text = serde_json::to_string_pretty(&valid()).unwrap();
    assert!(text.contains("80.0"));
    for huge in ["1e999", "-1e999", "1.8e308"] {
        let e = expect_error(
            parse(&text.replace("80.0", huge)),
            "",
            &["not valid JSON", "number out of range", "finite"],
        );
        assert!(e.line == Some(4) && e.column.is_some(), "{e}");
    }
    // A literal that underflows is read as 0 (the nearest double), and the field's own check
    // then explains what is wrong with the value.
    expect_error(
        parse(&text.replace("80.0", "1e-999")),
        "vehicle.mass",
        &["must be positive", "found 0"],
    );
    // The largest finite doubles are numbers like any other.
    let v = edited(|v| v["points"][0]["position"][0] = json!(1.7e308));
    assert_eq!(parse_value(&v).unwrap().points()[0].position[0], 1.7e308);
}

#[test]
fn non_positive_mass() {
    for mass in [json!(0.0), json!(-80.0), json!(-0.0)] {
        let v = edited(|v| v["vehicle"]["mass"] = mass.clone());
        expect_error(parse_value(&v), "vehicle.mass", &["must be positive"]);
    }
}

#[test]
fn unknown_point_kind() {
    let v = edited(|v| v["points"][1]["kind"] = json!("thruster"));
    expect_error(
        parse_value(&v),
        "points[1].kind",
        &["unknown value `thruster`", "support_magnet", "motor", "light_barrier", "sensor"],
    );
    // Kinds are case-sensitive file names.
    let v = edited(|v| v["points"][0]["kind"] = json!("Motor"));
    expect_error(parse_value(&v), "points[0].kind", &["unknown value `Motor`", "`motor`?"]);
}

#[test]
fn duplicate_point_names() {
    let v = edited(|v| v["points"][1]["name"] = json!("magnet_a"));
    expect_error(parse_value(&v), "points[1].name", &["duplicate point name `magnet_a`"]);
}

fn with_inertia(inertia: Value) -> Result<Geometry, InputError> {
    parse_value(&edited(|v| v["vehicle"]["inertia"] = inertia))
}

#[test]
fn inertia_not_symmetric() {
    let e = expect_error(
        with_inertia(json!([[3.1, -0.12, 0.35], [-0.13, 7.3, -0.05], [0.35, -0.05, 9.1]])),
        "vehicle.inertia",
        &["not symmetric", "[1][0]", "-0.13", "-0.12"],
    );
    assert!(!e.reason.contains("positive"), "{e}");
}

#[test]
fn inertia_not_positive_definite() {
    // Negative and zero principal moments, with and without off-diagonal entries.
    for inertia in [
        json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]),
        json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]),
        json!([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        // Eigenvalues 3, -1, 1: every diagonal entry is positive, the tensor is not.
        json!([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        // Eigenvalues 2, 2, -1 with all entries positive.
        json!([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]),
    ] {
        expect_error(
            with_inertia(inertia),
            "vehicle.inertia",
            &["not positive definite", "principal moments"],
        );
    }
}

#[test]
fn inertia_checks_do_not_overflow_or_underflow() {
    // Regression: the closed-form eigenvalues squared the entries, so at extreme scales
    // they came out NaN (never <= 0, so accepted) or dropped the off-diagonal entries.
    // Eigenvalues (1e308 + 1, 1e308 - 1, -1e308): not positive definite.
    expect_error(
        with_inertia(json!([[1e308, 1.0, 0.0], [1.0, 1e308, 0.0], [0.0, 0.0, -1e308]])),
        "vehicle.inertia",
        &["not positive definite"],
    );
    // The [[1, 2], [2, 1]] case above at 1e-170: p1 = 4e-340 underflowed to 0.
    expect_error(
        with_inertia(json!([[1e-170, 2e-170, 0.0], [2e-170, 1e-170, 0.0], [0.0, 0.0, 1e-170]])),
        "vehicle.inertia",
        &["not positive definite", "-1.0"],
    );
    // Valid tensors at extreme scales are accepted (this one was rejected with moments
    // "-inf, NaN, inf").
    for inertia in [
        json!([[1e200, 1e199, 0.0], [1e199, 1e200, 0.0], [0.0, 0.0, 1e200]]),
        json!([[1e-200, 1e-201, 0.0], [1e-201, 1e-200, 0.0], [0.0, 0.0, 1e-200]]),
        json!([[1e308, 1.0, 0.0], [1.0, 1e308, 0.0], [0.0, 0.0, 1e308]]),
    ] {
        with_inertia(inertia.clone()).unwrap_or_else(|e| panic!("{inertia}: {e}"));
    }
    // And the eigenvalues themselves are right at any scale.
    for scale in [1e-300, 1e-170, 1.0, 1e170, 1e300] {
        let a = [[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]].map(|r| r.map(|x| x * scale));
        let l = symmetric_eigenvalues(&a);
        for (got, want) in l.iter().zip([1.0, 3.0, 5.0]) {
            assert!((got / scale - want).abs() < 1e-12, "scale {scale:e}: {l:?}");
        }
    }
}

#[test]
fn inertia_violates_triangle_inequality() {
    // Principal moments 1, 1, 3: no mass distribution has I_a + I_b < I_c.
    expect_error(
        with_inertia(json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]])),
        "vehicle.inertia",
        &["triangle inequality", "1.000000e0", "3.000000e0"],
    );
    // The same tensor rotated by 45 degrees about axis 1 (principal moments 1, 1, 3).
    expect_error(
        with_inertia(json!([[1.0, 0.0, 0.0], [0.0, 2.0, 1.0], [0.0, 1.0, 2.0]])),
        "vehicle.inertia",
        &["triangle inequality"],
    );
    // The limiting case, a flat plate (I_a + I_b = I_c), is possible and accepted.
    with_inertia(json!([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]])).unwrap();
}

#[test]
fn too_many_points() {
    let n = maglev_geometry::MAX_POINTS + 1;
    let v = edited(|v| {
        v["points"] = Value::Array(
            (0..n)
                .map(|i| json!({ "name": format!("p{i}"), "kind": "light_barrier", "position": [0.0, 0.0, 0.0] }))
                .collect(),
        )
    });
    expect_error(parse_value(&v), "points", &[&format!("{n} points; at most")]);
}

#[test]
fn a_key_given_twice_is_an_error_with_its_line_and_column() {
    // At the top, and deep inside; the first value would otherwise be dropped in silence.
    let top = r#"{ "name": "a",
  "name": "b", "vehicle": {}, "points": [] }"#;
    let e = parse(top).unwrap_err();
    assert!(e.reason.contains("duplicate key `name`") && e.line == Some(2), "{e}");
    let mut text = serde_json::to_string_pretty(&valid()).unwrap();
    text = text.replacen("\"position\": [", "\"position\": [0, 0, 0], \"position\": [", 1);
    let e = parse(&text).unwrap_err();
    assert!(e.reason.contains("duplicate key `position`"), "{e}");
    // The same key in two different objects is fine.
    assert!(parse(&serde_json::to_string(&valid()).unwrap()).is_ok());
}

#[test]
fn a_utf8_byte_order_mark_is_accepted() {
    let text = format!("\u{feff}{}", serde_json::to_string(&valid()).unwrap());
    let with_mark = parse(&text).unwrap();
    let without = parse(&serde_json::to_string(&valid()).unwrap()).unwrap();
    assert_eq!(with_mark.points().len(), without.points().len());
    assert_eq!(with_mark.name(), without.name());
}
