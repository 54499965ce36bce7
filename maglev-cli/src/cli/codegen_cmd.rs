//! `maglev codegen`: the generated Rust for any geometry, with a summary.

use std::path::Path;

use codegen::EmitOptions;
use codegen::generate;
use maglev_dynamics::Geometry;

use super::{Args, CliError};

pub fn run(args: &Args) -> Result<(), CliError> {
    args.only(&["geometry", "out", "type-name"])?;
    let geometry_path = Path::new(args.required("geometry")?);
    let geometry = Geometry::read(geometry_path)?;
    let options = EmitOptions {
        type_name: args.value("type-name").unwrap_or("Vehicle").to_string(),
        ..EmitOptions::default()
    };
    let generated = generate(&geometry, &options)
        .map_err(|e| CliError::Failed(format!("{}: {e}", geometry_path.display())))?;
    let s = &generated.summary;
    let summary = format!(
        "geometry `{}` ({} points{}): generated in {:.2} ms\n\
         M (upper triangle) + k: {} operations, {} sin/cos\n\
         M + k + g:              {} operations ({} additions, {} multiplications, {} negations), {} sin/cos\n\
         M + k + g + kinematics: {} operations, {} sin/cos",
        geometry.name,
        geometry.points.len(),
        if geometry.options.small_angle { ", small-angle approximation" } else { "" },
        s.elapsed.as_secs_f64() * 1e3,
        s.mass_and_gyroscopic.operations(),
        s.mass_and_gyroscopic.trig,
        s.equations.operations(),
        s.equations.additions,
        s.equations.multiplications,
        s.equations.negations,
        s.equations.trig,
        s.everything.operations(),
        s.everything.trig,
    );
    match args.value("out") {
        Some(out) => {
            std::fs::write(out, &generated.code)
                .map_err(|e| CliError::Failed(format!("cannot write {out}: {e}")))?;
            super::print_stdout(&format!("{summary}\nwrote {out}"))?;
        }
        None => {
            super::print_stdout(generated.code.trim_end())?;
            eprintln!("{summary}");
        }
    }
    Ok(())
}
