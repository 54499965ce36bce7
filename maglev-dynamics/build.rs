//! Generates the dynamics of the shipped geometries into `$OUT_DIR`: `geometry/conveyor.json`
//! as `Conveyor` (the paper's vehicle, included by `src/generated.rs`) and
//! `geometry/test-vehicle.json` as `TestVehicle` (the reference-data vehicle, included by the
//! tests only, through the public API like any other crate's generated engine).
fn main() {
    let manifest = std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let out_dir = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let engines =
        [("conveyor", "Conveyor", "crate"), ("test-vehicle", "TestVehicle", "::maglev_dynamics")];
    for (file, type_name, dynamics_crate) in engines {
        let geometry = manifest.join(format!("../geometry/{file}.json"));
        let out = out_dir.join(format!("{file}.rs"));
        let options = codegen::EmitOptions {
            type_name: type_name.into(),
            dynamics_crate: dynamics_crate.into(),
        };
        if let Err(e) = codegen::generate_vehicle_with(&geometry, &out, &options) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
