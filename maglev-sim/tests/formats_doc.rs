//! `docs/formats.md` documents every column of the time series with the unit the schema
//! gives it, so the user's description cannot drift from what `maglev run` writes.

use maglev_sim::Quantity;

#[test]
fn every_column_is_documented_with_its_unit() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/formats.md");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let section = text
        .split("## Time series")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("docs/formats.md has a section on the time series");
    for quantity in Quantity::ALL {
        let name = if quantity.per_point() {
            format!("`{}.NAME`", quantity.name())
        } else {
            format!("`{}`", quantity.name())
        };
        let unit = quantity.unit();
        // The unit is the first thing in parentheses or in a table cell after the name:
        // "`air_gap.NAME` (m)", "| `x`, `y`, `z` | m |".
        let documented = section.lines().any(|line| {
            line.match_indices(&name).any(|(at, _)| {
                let rest = &line[at + name.len()..];
                let Some(open) = rest.find(['(', '|']) else { return false };
                let cell = rest[open + 1..].trim_start();
                cell.strip_prefix(unit)
                    .and_then(|after| after.chars().next())
                    .is_some_and(|c| matches!(c, ' ' | ',' | ')' | '|'))
            })
        });
        assert!(documented, "docs/formats.md does not document {name} with its unit {unit}");
    }
}
