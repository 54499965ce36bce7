//! The Python package (`python/`): its wheel built with maturin and installed into a virtual
//! environment that this test makes, then its pytest suite (python/tests: the dynamics
//! against the reference data, `maglev.run` against `maglev run`'s files, the linearisation,
//! design and a study against the command line, the Gymnasium environment, bad inputs) and
//! the walk-through of docs/python.md.
//!
//! The environment is `MAGLEV_PYTHON` (a Python with python/tests/requirements.txt) or,
//! without it, `target/python-package-venv`, made and filled from the package registry on
//! first use.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::root;

/// Builds the package's wheel (always: maturin and cargo rebuild only what changed) and
/// installs it into `python`'s environment.
fn install_package(python: &std::path::Path) {
    let wheels = root().join("target/wheels");
    let _ = std::fs::remove_dir_all(&wheels);
    let bin = python.parent().unwrap();
    let path = std::env::join_paths(
        std::iter::once(bin.to_path_buf())
            .chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
    )
    .unwrap();
    let built = Command::new(python)
        .args(["-m", "maturin", "build", "--release", "--quiet", "--interpreter"])
        .arg(python)
        .arg("--out")
        .arg(&wheels)
        .current_dir(root().join("python"))
        .env("PATH", path)
        .status()
        .unwrap();
    assert!(built.success(), "maturin build of python/ failed");
    let wheel: PathBuf = std::fs::read_dir(&wheels)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "whl"))
        .expect("maturin wrote a wheel");
    let installed = Command::new(python)
        .args(["-m", "pip", "install", "--quiet", "--force-reinstall", "--no-deps"])
        .arg(&wheel)
        .status()
        .unwrap();
    assert!(installed.success(), "pip install {} failed", wheel.display());
}

#[test]
fn the_python_package_passes_its_tests() {
    let python = common::python_venv("target/python-package-venv", "python/tests/requirements.txt");
    install_package(&python);
    let root = root();
    common::pytest(
        &python,
        "python/tests",
        &[("MAGLEV", env!("CARGO_BIN_EXE_maglev").as_ref()), ("MAGLEV_ROOT", root.as_os_str())],
    );
}
