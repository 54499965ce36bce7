//! Generates the dynamics of the shipped geometries into `$OUT_DIR`:
//!
//! - `geometry/conveyor.json` as `Conveyor` and `geometry/sprung-conveyor.json` as
//!   `SprungConveyor` (included by `src/generated.rs`, public API);
//! - fixtures, included only by this crate's tests and benchmarks (through the public API like
//!   any other crate's generated engine), no public API: `geometry/test-vehicle.json` as
//!   `TestVehicle` and `tests/reference-data/two-body.json` as `TwoBody` (the reference-data
//!   vehicles), three random trees `RandomTree0..2` and the chains `Chain1`, `Chain2`,
//!   `Chain4`, `Chain8`, `Chain16` of `fixtures/trees.rs`, whose geometry files are written
//!   beside the code (`$OUT_DIR/random-tree-K.json`, `$OUT_DIR/chain-N.json`), and both
//!   conveyors with their temporaries in arrays, `ConveyorArrays` and `SprungConveyorArrays`.

#[allow(dead_code)]
#[path = "fixtures/trees.rs"]
mod trees;

use std::path::{Path, PathBuf};

fn generate(geometry: &Path, out: &Path, type_name: &str, dynamics_crate: &str) {
    let options = codegen::EmitOptions {
        type_name: type_name.into(),
        dynamics_crate: dynamics_crate.into(),
        ..codegen::EmitOptions::default()
    };
    if let Err(e) = codegen::generate_vehicle_with(geometry, out, &options) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

/// Generates a fixture geometry made here, `text`, beside its file `geometry` (which the tests
/// read): not marked for Cargo to watch, as it is an output of this script. `extras`: with
/// the partials and the lane code (the chains, for build time, have neither).
fn generate_fixture(geometry: &Path, text: &str, out: &Path, type_name: &str, extras: bool) {
    write_fixture(geometry, text);
    let options = codegen::EmitOptions {
        type_name: type_name.into(),
        dynamics_crate: "::maglev_dynamics".into(),
        partials: extras,
        batch: extras,
        ..codegen::EmitOptions::default()
    };
    if let Err(e) = codegen::generate_vehicle_from_text(geometry, text, out, &options) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

/// Writes `text` to `path` unless it already holds it (so that Cargo sees no change).
fn write_fixture(path: &Path, text: &str) {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return;
    }
    if let Err(e) = std::fs::write(path, text) {
        eprintln!("error: cannot write {}: {e}", path.display());
        std::process::exit(1);
    }
}

fn main() {
    println!("cargo:rerun-if-changed=fixtures/trees.rs");
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let shipped = [
        ("geometry/conveyor.json", "conveyor", "Conveyor", "crate"),
        ("geometry/sprung-conveyor.json", "sprung-conveyor", "SprungConveyor", "crate"),
        ("geometry/test-vehicle.json", "test-vehicle", "TestVehicle", "::maglev_dynamics"),
        ("tests/reference-data/two-body.json", "two-body", "TwoBody", "::maglev_dynamics"),
    ];
    for (file, name, type_name, dynamics_crate) in shipped {
        let geometry = manifest.join("..").join(file);
        generate(&geometry, &out_dir.join(format!("{name}.rs")), type_name, dynamics_crate);
    }
    // The conveyors once more with every temporary in an array (the form of large functions,
    // `EmitOptions::most_let_temporaries`), which tests/array_form.rs compares with the `let`
    // form bit for bit.
    for (file, name, type_name) in [
        ("geometry/conveyor.json", "conveyor-arrays", "ConveyorArrays"),
        ("geometry/sprung-conveyor.json", "sprung-conveyor-arrays", "SprungConveyorArrays"),
    ] {
        let options = codegen::EmitOptions {
            type_name: type_name.into(),
            dynamics_crate: "::maglev_dynamics".into(),
            most_let_temporaries: 0,
            ..codegen::EmitOptions::default()
        };
        let geometry = manifest.join("..").join(file);
        let out = out_dir.join(format!("{name}.rs"));
        if let Err(e) = codegen::generate_vehicle_with(&geometry, &out, &options) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
    let mut rng = trees::SplitMix(1789);
    for k in 0..3 {
        let name = format!("random-tree-{k}");
        let json = trees::random_tree_json(&mut rng, &name, 3 + 2 * k);
        let geometry = out_dir.join(format!("{name}.json"));
        let out = out_dir.join(format!("{name}.rs"));
        generate_fixture(&geometry, &json, &out, &format!("RandomTree{k}"), true);
    }
    for links in [1, 2, 4, 8, 16] {
        let geometry = out_dir.join(format!("chain-{links}.json"));
        let out = out_dir.join(format!("chain-{links}.rs"));
        // The chains are for speed against the recursive engine; their partials (n^3 entries
        // of dM/dY) would only lengthen every build.
        let (json, ty) = (trees::chain_json(links), format!("Chain{links}"));
        generate_fixture(&geometry, &json, &out, &ty, false);
    }
}
