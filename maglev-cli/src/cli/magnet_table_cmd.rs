//! `maglev magnet-table [--circuit CIRCUIT.json] [--out FILE]`: the look-up table of the hybrid
//! magnet computed by the magnetic equivalent circuit (the default design), as a JSON table
//! file (or a CSV grid if FILE ends in `.csv`); without `--out`, the JSON on standard output.
//!
//! `CIRCUIT.json` holds circuit parameters (all optional, `CircuitParameters::check`) and
//! may hold a `grid` object (`TableGrid::check`). The table's out-of-range policy is
//! "clamp" (the amplifier's +-8 A reach beyond the default grid's lower end).

use std::path::Path;

use maglev_geometry::Document;

use maglev_plant::{
    magnet::CircuitParameters, magnet::MagnetTable, magnet::OutOfRangePolicy, magnet::TableGrid,
};

use super::CliError;

pub fn run(circuit: Option<&Path>, out: Option<&Path>) -> Result<(), CliError> {
    let (params, grid) = match circuit {
        None => (CircuitParameters::default(), TableGrid::default()),
        Some(path) => {
            let doc = Document::read(path)?;
            doc.refuse_arrays_for_objects(CircuitParameters::SCHEMA)?;
            let top = doc.top();
            // The grid is not a circuit parameter: read the rest without it.
            let mut circuit = doc.value()?;
            let grid = match circuit.as_object_mut().and_then(|o| o.remove("grid")) {
                Some(g) => doc.deserialize_part::<TableGrid>(g, "grid")?,
                None => TableGrid::default(),
            };
            grid.check(&top.child("grid"))?;
            let params: CircuitParameters = doc.deserialize_part(circuit, "")?;
            params.check(&top)?;
            (params, grid)
        }
    };
    let started = std::time::Instant::now();
    let table = MagnetTable::from_circuit(&params, &grid, OutOfRangePolicy::Clamp)
        .map_err(|e| CliError(format!("magnet table: {e}")))?;
    let Some(out) = out else {
        return super::print_stdout(table.to_json_string().trim_end());
    };
    let text = if out.extension().is_some_and(|e| e == "csv") {
        table.to_csv_string()
    } else {
        table.to_json_string()
    };
    super::write_file(out, &text)?;
    super::print_stdout(&format!(
        "wrote {} ({} x {} nodes, {:.1} ms)",
        out.display(),
        table.theta().len(),
        table.delta().len(),
        started.elapsed().as_secs_f64() * 1e3
    ))
}
