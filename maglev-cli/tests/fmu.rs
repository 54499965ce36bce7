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
    if let Some(python) = std::env::var_os("MAGLEV_PYTHON") {
        return PathBuf::from(python);
    }
    let venv = root().join("target/python-venv");
    let python = venv.join("bin/python");
    let requirements = root().join("maglev-fmu/tests/python/requirements.txt");
    let stamp = venv.join("requirements.txt");
    let current = std::fs::read(&stamp).ok() == std::fs::read(&requirements).ok();
    if !(python.is_file() && current) {
        let made = Command::new("python3").args(["-m", "venv"]).arg(&venv).status();
        assert!(
            made.is_ok_and(|s| s.success()),
            "`python3 -m venv {}` failed: this test needs Python 3 with venv (or MAGLEV_PYTHON)",
            venv.display()
        );
        let installed = Command::new(&python)
            .args(["-m", "pip", "install", "--quiet", "-r"])
            .arg(&requirements)
            .status();
        assert!(
            installed.is_ok_and(|s| s.success()),
            "installing {} from the package registry failed (or give MAGLEV_PYTHON)",
            requirements.display()
        );
        std::fs::copy(&requirements, &stamp).unwrap();
    }
    python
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
    let output = Command::new(python())
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root().join("maglev-fmu/tests/python"))
        .env("MAGLEV", env!("CARGO_BIN_EXE_maglev"))
        .env("MAGLEV_FMU_BINARY", &binary)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&output.stdout).into_owned()
        + &String::from_utf8_lossy(&output.stderr);
    println!("{text}");
    assert!(output.status.success(), "pytest failed:\n{text}");
    assert!(text.contains("passed") && !text.contains("failed"), "{text}");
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
