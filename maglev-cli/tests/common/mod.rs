//! What the command-line tests share: the binary, the repository, a scratch directory per
//! test, and the paper's straight ride with paths that work from anywhere.
#![allow(dead_code)] // each test file uses a part

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Runs `maglev ARGS`: exit code (-1 for a signal), stdout, stderr.
pub fn maglev<S: AsRef<OsStr>>(args: &[S]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_maglev")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// An empty scratch directory of this test, named after `name`, removed when the returned
/// value is dropped: when the test passes. A failing test keeps its files and says where.
pub fn temp_dir(name: &str) -> Scratch {
    let prefix = format!("maglev-{}-{name}-", env!("CARGO_CRATE_NAME"));
    Scratch(Some(tempfile::Builder::new().prefix(&prefix).tempdir().unwrap()))
}

/// A test's scratch directory (see [`temp_dir`]); reads as the [`Path`] it is.
pub struct Scratch(Option<tempfile::TempDir>);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.as_ref().expect("a scratch directory until dropped").path()
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        self
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            if let Some(dir) = self.0.take() {
                eprintln!("the failed test's files are kept in {}", dir.keep().display());
            }
        }
    }
}

/// `scenarios/straight-ride.json` with absolute paths to its geometry and magnet table, so
/// that an edited copy may be written anywhere.
pub fn straight_ride_json() -> serde_json::Value {
    let path = root().join("scenarios/straight-ride.json");
    let mut s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    s["geometry"] = serde_json::json!(root().join("geometry/conveyor.json"));
    s["magnet"]["table"] = serde_json::json!(root().join("geometry/hybrid-magnet.json"));
    s
}
