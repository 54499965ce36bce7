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

/// An empty scratch directory of this test binary and process, named `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "maglev-{}-{}-{name}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
