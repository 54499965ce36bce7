//! `maglev fmu`: the FMU it writes, loaded by an independent importer, FMPy, in a Python
//! virtual environment that this test makes (maglev-fmu/tests/python: the model description
//! against the standard's schema, Model Exchange under FMPy's CVode against Co-Simulation,
//! directional derivatives against differences, saved states, two instances, bad input).
//!
//! The environment is `MAGLEV_PYTHON` (a Python with the packages of
//! maglev-fmu/tests/python/requirements.txt) or, without it, `target/python-venv`, made and
//! filled from the package registry on first use.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{maglev, root};

/// The target folder of this build: where the `maglev` binary is.
fn target_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_maglev")).parent().unwrap().to_path_buf()
}

/// A Python with FMPy, pytest and NumPy.
fn python() -> PathBuf {
    common::python_venv("target/python-venv", "maglev-fmu/tests/python/requirements.txt")
}

/// The FMU binary beside the `maglev` binary, built if it is not there (a workspace test
/// run builds the cdylib's dependencies but not always the cdylib itself).
fn fmu_binary() -> PathBuf {
    let binary = target_dir().join("libmaglev_fmu_abi.so");
    if !binary.is_file() {
        let release = target_dir().ends_with("release");
        let mut cargo = Command::new(env!("CARGO"));
        cargo.current_dir(root()).args(["build", "-p", "maglev-fmu-abi"]);
        if release {
            cargo.arg("--release");
        }
        let status = cargo.status().unwrap();
        assert!(status.success(), "cargo build -p maglev-fmu-abi failed");
    }
    binary
}

#[test]
fn fmpy_loads_and_simulates_the_plant_fmu() {
    let binary = fmu_binary();
    common::pytest(
        &python(),
        "maglev-fmu/tests/python",
        &[
            ("MAGLEV", env!("CARGO_BIN_EXE_maglev").as_ref()),
            ("MAGLEV_FMU_BINARY", binary.as_ref()),
        ],
    );
}

#[test]
fn fmu_refuses_unknown_choices_and_names_a_missing_binary() {
    let scenario = root().join("scenarios/straight-ride.json");
    let scenario = scenario.to_str().unwrap();
    let dir = common::temp_dir("fmu");
    let out = dir.join("plant.fmu");
    let out = out.to_str().unwrap();
    let (code, _, stderr) = maglev(&["fmu", scenario, "--out", out, "--model", "open"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("closed-loop") && stderr.contains("plant"), "{stderr}");
    let (code, _, stderr) = maglev(&["fmu", scenario, "--out", out, "--fmi", "1"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("`--fmi 1`") && stderr.contains("2 or 3"), "{stderr}");
    let output = Command::new(env!("CARGO_BIN_EXE_maglev"))
        .args(["fmu", scenario, "--out", out])
        .env("MAGLEV_FMU_BINARY", dir.join("no-such.so"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1));
    assert!(stderr.contains("no-such.so") && stderr.contains("maglev-fmu-abi"), "{stderr}");
    assert!(!Path::new(out).exists(), "a failed export left a file");
    // A bad scenario is what one hears of first, binary or not.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"geometry": "nowhere.json"}"#).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_maglev"))
        .args(["fmu", bad.to_str().unwrap(), "--out", out])
        .env("MAGLEV_FMU_BINARY", dir.join("no-such.so"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1));
    assert!(stderr.contains("bad.json") && !stderr.contains("no-such.so"), "{stderr}");
}
