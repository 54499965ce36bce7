//! Generates the dynamics of `vehicle.json` into `$OUT_DIR/vehicle.rs` (included by
//! `src/lib.rs`); Cargo reruns this when the geometry file changes.
fn main() {
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("vehicle.rs");
    codegen::generate_vehicle("vehicle.json".as_ref(), "Carrier", &out)
        .unwrap_or_else(|e| panic!("{e}"));
}
