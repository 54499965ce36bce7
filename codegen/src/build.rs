//! Entry point for build scripts: turn a geometry file into a Rust module implementing
//! `maglev_dynamics::VehicleDynamics`.
//!
//! In the `build.rs` of a crate with `maglev-codegen` as a build-dependency and
//! `maglev-dynamics` as a dependency:
//!
//! ```no_run
//! let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("vehicle.rs");
//! codegen::generate_vehicle("vehicle.json".as_ref(), "MyVehicle", &out).unwrap();
//! ```
//!
//! and in the crate: `include!(concat!(env!("OUT_DIR"), "/vehicle.rs"));`.

use std::path::Path;

use crate::emit::EmitOptions;
use crate::generate::{generate, Summary};
use maglev_geometry::Geometry;

/// Why a build-script generation failed; the message names the geometry file.
#[derive(Debug)]
pub struct BuildError(pub String);

impl std::fmt::Display for BuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BuildError {}

/// Generates the dynamics of the geometry file at `geometry` as type `type_name` into the
/// file `out`, and tells Cargo to rerun when the geometry file changes. The generated code
/// refers to `::maglev_dynamics`.
pub fn generate_vehicle(
    geometry: &Path,
    type_name: &str,
    out: &Path,
) -> Result<Summary, BuildError> {
    generate_vehicle_with(
        geometry,
        out,
        &EmitOptions { type_name: type_name.into(), ..EmitOptions::default() },
    )
}

/// As [`generate_vehicle`], with all emission options.
pub fn generate_vehicle_with(
    geometry: &Path,
    out: &Path,
    options: &EmitOptions,
) -> Result<Summary, BuildError> {
    println!("cargo:rerun-if-changed={}", geometry.display());
    let g = Geometry::read(geometry).map_err(|e| BuildError(e.to_string()))?;
    write_generated(&g, geometry, out, options)
}

/// As [`generate_vehicle_with`], for a geometry the build script makes itself (its JSON text,
/// named `geometry` in messages): no `rerun-if-changed`. A file written during the build and
/// marked so is newer than the build script's run, and Cargo would run it, and rebuild
/// everything after it, once more at the next build although nothing changed.
pub fn generate_vehicle_from_text(
    geometry: &Path,
    text: &str,
    out: &Path,
    options: &EmitOptions,
) -> Result<Summary, BuildError> {
    let g = Geometry::parse(geometry, text).map_err(|e| BuildError(e.to_string()))?;
    write_generated(&g, geometry, out, options)
}

fn write_generated(
    g: &Geometry,
    geometry: &Path,
    out: &Path,
    options: &EmitOptions,
) -> Result<Summary, BuildError> {
    let generated =
        generate(g, options).map_err(|e| BuildError(format!("{}: {e}", geometry.display())))?;
    // Write only on change, so that an unchanged geometry does not trigger a recompile.
    let unchanged = std::fs::read_to_string(out).is_ok_and(|old| old == generated.code);
    if !unchanged {
        std::fs::write(out, &generated.code)
            .map_err(|e| BuildError(format!("cannot write {}: {e}", out.display())))?;
    }
    Ok(generated.summary)
}
