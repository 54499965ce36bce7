//! Writes the look-up table of a hybrid magnet, computed by the magnetic equivalent circuit,
//! as a JSON table file (or a CSV grid if the output name ends in `.csv`).
//!
//!     cargo run --release -p maglev-sim --example magnet_table -- OUT.json [CIRCUIT.json]
//!
//! `CIRCUIT.json` holds circuit parameters (all optional, see `CircuitParameters::from_node`)
//! and may hold a `grid` object (see `TableGrid::from_node`); without it the defaults of
//! vehicle-defaults.md are used. The table's out-of-range policy is "clamp".

use std::path::Path;
use std::process::exit;

use codegen::input::Document;
use maglev_sim::magnet::{CircuitParameters, MagnetTable, OutOfRangePolicy, TableGrid};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() || args.len() > 2 {
        eprintln!("usage: magnet_table OUT.json|OUT.csv [CIRCUIT.json]");
        exit(2);
    }
    let (params, grid) = match args.get(1) {
        None => (CircuitParameters::default(), TableGrid::default()),
        Some(path) => {
            let parsed = Document::read(Path::new(path)).and_then(|doc| {
                let top = doc.top();
                let grid = match top.get_opt("grid")? {
                    Some(g) => TableGrid::from_node(&g)?,
                    None => TableGrid::default(),
                };
                // The grid is not a circuit parameter: read the rest without it.
                let mut rest = top.value().clone();
                if let Some(obj) = rest.as_object_mut() {
                    obj.remove("grid");
                }
                let doc2 = Document::parse(doc.file(), &rest.to_string())?;
                Ok((CircuitParameters::from_node(&doc2.top())?, grid))
            });
            parsed.unwrap_or_else(|e| {
                eprintln!("magnet_table: {e}");
                exit(1)
            })
        }
    };
    let table =
        MagnetTable::from_circuit(&params, &grid, OutOfRangePolicy::Clamp).unwrap_or_else(|e| {
            eprintln!("magnet_table: {e}");
            exit(1)
        });
    let out = Path::new(&args[0]);
    let written = if out.extension().is_some_and(|e| e == "csv") {
        table.write_csv(out)
    } else {
        table.write_json(out)
    };
    if let Err(e) = written {
        eprintln!("magnet_table: cannot write {}: {e}", out.display());
        exit(1);
    }
}
