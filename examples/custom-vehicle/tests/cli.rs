//! `custom-vehicle --state` prints what `maglev dynamics --engine tape` prints for the same
//! geometry and state files.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

const MANIFEST_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// The output of `maglev ARGS`: the binary named by `$MAGLEV` if set, else `cargo run` of the
/// workspace's `maglev` (target directory: `$CARGO_TARGET_DIR` if set, else the workspace's).
fn maglev(args: &[&str]) -> String {
    let out = match std::env::var_os("MAGLEV") {
        Some(bin) => Command::new(bin).args(args).output().unwrap(),
        None => {
            let workspace = Path::new(MANIFEST_DIR).join("../../Cargo.toml");
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            Command::new(cargo)
                .args(["run", "--quiet", "--release", "-p", "maglev-cli", "--bin", "maglev"])
                .arg("--manifest-path")
                .arg(&workspace)
                .arg("--")
                .args(args)
                .output()
                .unwrap()
        }
    };
    assert!(out.status.success(), "maglev {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn custom_vehicle(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_custom-vehicle")).args(args).output().unwrap()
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

fn file(name: &str) -> PathBuf {
    Path::new(MANIFEST_DIR).join(name)
}

#[test]
fn state_output_equals_maglev_dynamics_with_the_tape_engine() {
    let (geometry, state) = (file("vehicle.json"), file("state.json"));
    let ours = custom_vehicle(&["--state", state.to_str().unwrap()]);
    assert!(ours.status.success(), "{}", String::from_utf8_lossy(&ours.stderr));
    let ours = String::from_utf8(ours.stdout).unwrap();
    let theirs = maglev(&[
        "dynamics",
        "--geometry",
        geometry.to_str().unwrap(),
        "--state",
        state.to_str().unwrap(),
        "--engine",
        "tape",
    ]);
    let (a, b): (Value, Value) =
        (serde_json::from_str(&ours).unwrap(), serde_json::from_str(&theirs).unwrap());
    assert_same_json(&a, &b, "");
    assert_eq!(a["points"].as_object().unwrap().len(), 16);
    // The same formatting, too.
    assert_eq!(ours.lines().count(), theirs.lines().count());
}

#[test]
fn bad_arguments_and_files_are_errors() {
    let usage = custom_vehicle(&[]);
    assert_eq!(usage.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&usage.stderr).contains("usage"));
    let both = custom_vehicle(&["--state", "a", "--scenario", "b"]);
    assert_eq!(both.status.code(), Some(2));
    let missing = custom_vehicle(&["--state", "no-such-state.json"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no-such-state.json"));
    let dir = std::env::temp_dir().join(format!("custom-vehicle-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("state.json");
    std::fs::write(
        &bad,
        r#"{ "Y": [0, 0, 0, 0, 0, 0], "Yd": [0, 0, 0, 0, 0, 0],
        "forces": { "magnet_centre": [0, 0, 1] } }"#,
    )
    .unwrap();
    let unknown = custom_vehicle(&["--state", bad.to_str().unwrap()]);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(unknown.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("magnet_centre"));
}
