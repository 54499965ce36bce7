//! Build-script entry point (placeholder until the generator lands).
use std::path::Path;

/// Generates Rust for the geometry at `geometry` into `out`, as type `type_name`.
pub fn generate_vehicle(geometry: &Path, type_name: &str, out: &Path) -> Result<(), String> {
    println!("cargo:rerun-if-changed={}", geometry.display());
    let g = crate::geometry::Geometry::read(geometry).map_err(|e| e.to_string())?;
    let code =
        format!("/// Placeholder.\npub struct {type_name};\nconst _NAME: &str = {:?};\n", g.name);
    std::fs::write(out, code).map_err(|e| e.to_string())
}
