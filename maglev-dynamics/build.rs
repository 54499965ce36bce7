//! Generates the dynamics of the shipped geometries into `$OUT_DIR`, which `src/generated.rs`
//! includes: `geometry/conveyor.json` as `Conveyor` (the paper's vehicle) and
//! `geometry/test-vehicle.json` as `TestVehicle` (the reference-data vehicle).
fn main() {
    let manifest = std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let out_dir = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap());
    for (file, type_name) in [("conveyor", "Conveyor"), ("test-vehicle", "TestVehicle")] {
        let geometry = manifest.join(format!("../geometry/{file}.json"));
        let out = out_dir.join(format!("{file}.rs"));
        let options = codegen::EmitOptions {
            type_name: type_name.into(),
            dynamics_crate: "crate".into(),
        };
        if let Err(e) = codegen::generate_vehicle_with(&geometry, &out, &options) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
