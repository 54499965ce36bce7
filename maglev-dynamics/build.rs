//! Generates the dynamics of `geometry/conveyor.json` into `$OUT_DIR/conveyor.rs`.
fn main() {
    let manifest = std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let geometry = manifest.join("../geometry/conveyor.json");
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("conveyor.rs");
    if let Err(e) = codegen::build::generate_vehicle(&geometry, "Conveyor", &out) {
        panic!("{e}");
    }
}
