//! The JSON Schemas in docs/schemas/ are those of the typed structs the program reads its files
//! into, and every file the repository ships passes them.
//!
//! The schemas are derived (schemars) from the same structs serde reads, so they cannot drift
//! from the reader; this test keeps the published copies equal to the derived ones. After a
//! change to an input format, `MAGLEV_UPDATE_SCHEMAS=1 cargo test --release -p maglev-tests
//! --test schemas` rewrites them.

use std::path::{Path, PathBuf};

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The descriptions come from doc comments: drop rustdoc's escapes and link brackets.
fn plain_text(value: &mut Value) {
    match value {
        Value::String(s) => {
            *s = s.replace("\\[", "[").replace("\\]", "]").replace("[`", "`").replace("`]", "`")
        }
        Value::Array(items) => items.iter_mut().for_each(plain_text),
        Value::Object(map) => map.values_mut().for_each(plain_text),
        _ => {}
    }
}

/// The schema of `T` under `title`, with its `$id` the file name in docs/schemas/.
fn schema_of<T: schemars::JsonSchema>(file: &str, description: &str) -> Value {
    let mut schema = serde_json::to_value(schemars::schema_for!(T)).unwrap();
    plain_text(&mut schema);
    let object = schema.as_object_mut().unwrap();
    object.insert("$id".into(), Value::from(file));
    object.insert("description".into(), Value::from(description));
    schema
}

/// Every input format: (file in docs/schemas/, schema).
fn schemas() -> Vec<(&'static str, Value)> {
    let mut circuit = schema_of::<maglev_plant::magnet::CircuitParameters>(
        "circuit.schema.json",
        "Magnetic-circuit parameters of `maglev magnet-table --circuit` (docs/formats.md); every \
         field is optional.",
    );
    // The circuit file may also give the grid of the table it is turned into.
    let mut grid =
        serde_json::to_value(schemars::schema_for!(maglev_plant::magnet::TableGrid)).unwrap();
    plain_text(&mut grid);
    let mut grid = grid.as_object().unwrap().clone();
    grid.remove("$schema");
    circuit["properties"]["grid"] = Value::Object(grid);
    vec![
        (
            "geometry.schema.json",
            schema_of::<maglev_geometry::GeometryFile>(
                "geometry.schema.json",
                "A vehicle geometry: mass, inertia and the points where forces act \
                 (docs/formats.md).",
            ),
        ),
        (
            "state.schema.json",
            schema_of::<maglev_dynamics::StateFileFormat>(
                "state.schema.json",
                "A state of the vehicle for `maglev dynamics --state` (docs/formats.md).",
            ),
        ),
        (
            "scenario.schema.json",
            schema_of::<maglev_sim::ScenarioFormat>(
                "scenario.schema.json",
                "A scenario for `maglev run`: vehicle, magnets, controllers, guideway, timeline \
                 (docs/formats.md).",
            ),
        ),
        ("circuit.schema.json", circuit),
        (
            "magnet-table.schema.json",
            schema_of::<maglev_plant::magnet::MagnetTableFormat>(
                "magnet-table.schema.json",
                "A look-up table of the hybrid magnet, F and psi over theta and delta \
                 (docs/formats.md).",
            ),
        ),
    ]
}

fn schema_dir() -> PathBuf {
    root().join("docs/schemas")
}

#[test]
fn published_schemas_are_those_of_the_readers() {
    let update = std::env::var_os("MAGLEV_UPDATE_SCHEMAS").is_some();
    for (file, schema) in schemas() {
        let path = schema_dir().join(file);
        let text = format!("{}\n", serde_json::to_string_pretty(&schema).unwrap());
        if update {
            std::fs::create_dir_all(schema_dir()).unwrap();
            std::fs::write(&path, &text).unwrap();
            continue;
        }
        let published = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            published == text,
            "{} is not the schema of the current reader; run \
             `MAGLEV_UPDATE_SCHEMAS=1 cargo test --release -p maglev-tests --test schemas`",
            path.display()
        );
    }
}

fn validator(file: &str) -> jsonschema::Validator {
    let schema = schemas().into_iter().find(|(f, _)| *f == file).unwrap().1;
    jsonschema::validator_for(&schema).unwrap_or_else(|e| panic!("{file}: {e}"))
}

fn read(relative: &str) -> Value {
    let text = std::fs::read_to_string(root().join(relative)).unwrap();
    serde_json::from_str(text.trim_start_matches('\u{feff}')).unwrap()
}

fn assert_valid(schema: &str, relative: &str) {
    let validator = validator(schema);
    let errors: Vec<String> = validator
        .iter_errors(&read(relative))
        .map(|e| format!("{}: {e}", e.instance_path))
        .collect();
    assert!(errors.is_empty(), "{relative} against {schema}: {errors:#?}");
}

#[test]
fn every_shipped_file_passes_its_schema() {
    let shipped = [
        ("geometry.schema.json", "geometry/conveyor.json"),
        ("geometry.schema.json", "geometry/test-vehicle.json"),
        ("geometry.schema.json", "geometry/sprung-conveyor.json"),
        ("geometry.schema.json", "examples/custom-vehicle/vehicle.json"),
        ("magnet-table.schema.json", "geometry/hybrid-magnet.json"),
        ("scenario.schema.json", "scenarios/straight-ride.json"),
        ("scenario.schema.json", "scenarios/curve-ride.json"),
        ("scenario.schema.json", "scenarios/sprung-straight-ride.json"),
        ("scenario.schema.json", "scenarios/flexible-guideway.json"),
        ("scenario.schema.json", "scenarios/span-crossing.json"),
        ("scenario.schema.json", "scenarios/vehicle-line.json"),
        ("scenario.schema.json", "examples/custom-vehicle/scenario.json"),
        ("state.schema.json", "examples/custom-vehicle/state.json"),
    ];
    for (schema, file) in shipped {
        assert_valid(schema, file);
    }
    // No JSON input of the repository is left out of the list above.
    let listed: Vec<&str> = shipped.iter().map(|(_, f)| *f).collect();
    for dir in ["geometry", "scenarios", "examples/custom-vehicle"] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            if name.ends_with(".json") {
                let relative = format!("{dir}/{name}");
                assert!(listed.contains(&relative.as_str()), "{relative} has no schema check");
            }
        }
    }
}

#[test]
fn the_schemas_refuse_what_the_readers_refuse() {
    // Each edit breaks a shipped file in a way the reader refuses; the schema must too, or
    // the check above proves nothing.
    type Edit = fn(&mut Value);
    let cases: [(&str, &str, Edit); 7] = [
        ("scenario.schema.json", "scenarios/straight-ride.json", |v| {
            v["durration"] = Value::from(5.0)
        }),
        ("scenario.schema.json", "scenarios/straight-ride.json", |v| {
            v["timeline"][0]["event"] = Value::from("jump")
        }),
        ("scenario.schema.json", "scenarios/straight-ride.json", |v| {
            v["timeline"][1]["mas"] = Value::from(25.0)
        }),
        ("scenario.schema.json", "scenarios/straight-ride.json", |v| {
            v["magnet"]["model"] = Value::from("superconductor")
        }),
        ("geometry.schema.json", "geometry/conveyor.json", |v| {
            v["points"][0]["position"] = serde_json::json!([0.0, 0.0])
        }),
        ("geometry.schema.json", "geometry/conveyor.json", |v| {
            v["points"][0]["kind"] = Value::from("thruster")
        }),
        ("magnet-table.schema.json", "geometry/hybrid-magnet.json", |v| {
            v["out_of_range"] = Value::from("wrap")
        }),
    ];
    for (schema, file, edit) in cases {
        let mut value = read(file);
        edit(&mut value);
        assert!(!validator(schema).is_valid(&value), "{schema} accepts a broken {file}");
        // And the reader does refuse it.
        let text = serde_json::to_string(&value).unwrap();
        let path = root().join(file);
        let refused = match schema {
            "scenario.schema.json" => {
                maglev_sim::Scenario::from_document(&doc(&path, &text)).is_err()
            }
            "geometry.schema.json" => maglev_geometry::Geometry::parse(&path, &text).is_err(),
            _ => maglev_plant::magnet::MagnetTable::from_json_str(&path, &text).is_err(),
        };
        assert!(refused, "the reader accepts the broken {file}");
    }
}

fn doc(path: &Path, text: &str) -> maglev_geometry::Document {
    maglev_geometry::Document::parse(path, text).unwrap()
}

/// Every property name of a schema, its definitions' included.
fn property_names(schema: &Value, out: &mut Vec<String>) {
    match schema {
        Value::Object(map) => {
            if let Some(Value::Object(properties)) = map.get("properties") {
                out.extend(properties.keys().cloned());
            }
            map.values().for_each(|v| property_names(v, out));
        }
        Value::Array(items) => items.iter().for_each(|v| property_names(v, out)),
        _ => {}
    }
}

#[test]
fn formats_md_documents_every_field_of_every_input() {
    let doc = std::fs::read_to_string(root().join("docs/formats.md")).unwrap();
    let mut missing = Vec::new();
    for (file, schema) in schemas() {
        let mut names = Vec::new();
        property_names(&schema, &mut names);
        for name in names {
            let named = [format!("`{name}`"), format!(".{name}`"), format!("\"{name}\"")];
            if !named.iter().any(|n| doc.contains(n.as_str())) {
                missing.push(format!("{file}: {name}"));
            }
        }
    }
    missing.dedup();
    assert!(missing.is_empty(), "docs/formats.md does not mention: {missing:#?}");
}
