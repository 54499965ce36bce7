//! `docs/formats.md` documents every column of the time series with the unit the schema
//! gives it, in the order a run writes them, so the user's description cannot drift from what
//! `maglev run` writes.

use maglev_geometry::Document;
use maglev_sim::{Column, Quantity, Scenario};

/// The section of docs/formats.md on the time series.
fn time_series_section() -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/formats.md");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.split("## Time series")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("docs/formats.md has a section on the time series")
        .to_string()
}

#[test]
fn the_documented_columns_are_the_recorded_ones_in_their_order() {
    // The columns in the order the documentation's tables list them (`x`, `y`, `z` in a row).
    let section = time_series_section();
    let mut documented: Vec<String> = Vec::new();
    for line in section.lines().filter(|l| l.starts_with("| `")) {
        let cell = line.split('|').nth(1).unwrap();
        documented.extend(cell.split('`').skip(1).step_by(2).map(str::to_string));
    }
    // A short run of the sprung conveyor, which has heads and light barriers and bodies: its
    // columns with each point's name written as NAME, each pattern once, in order of first
    // appearance. The rigid conveyor's are the same up to the multibody ones; on flexible
    // rails the rail deflection under each head comes last, and where they bend sideways the
    // sideways deflection after it.
    let sprung = column_patterns("sprung-conveyor.json", "");
    let multibody = ["vertical_acceleration", "joint.NAME", "joint_rate.NAME"];
    let rigid: Vec<String> =
        sprung.iter().filter(|p| !multibody.contains(&p.as_str())).cloned().collect();
    assert_eq!(column_patterns("conveyor.json", ""), rigid, "conveyor.json");
    let spans = r#", "guideway": { "spans": { "start": -6.0, "length": 2.0, "count": 4,
        "mass_per_length": 25.0, "bending_stiffness": 1.83e6, "damping_ratio": 0.02,
        "modes": 2 } }"#;
    let deflection = "rail_deflection.NAME".to_string();
    let flexible: Vec<String> = rigid.iter().cloned().chain([deflection.clone()]).collect();
    assert_eq!(column_patterns("conveyor.json", spans), flexible, "conveyor.json on spans");
    let sideways =
        spans.replace(r#""modes": 2"#, r#""modes": 2, "lateral_bending_stiffness": 1e6"#);
    let lateral = "rail_lateral_deflection.NAME".to_string();
    let bending: Vec<String> = flexible.iter().cloned().chain([lateral.clone()]).collect();
    assert_eq!(column_patterns("conveyor.json", &sideways), bending, "on spans bending sideways");
    let all: Vec<String> = sprung.into_iter().chain([deflection, lateral]).collect();
    assert_eq!(documented, all);
}

/// The column patterns (each point's name written as NAME, each pattern once, in order of first
/// appearance) of a short levitating run of a shipped geometry, with `extra` fields in the
/// scenario.
fn column_patterns(file: &str, extra: &str) -> Vec<String> {
    let geometry = format!("{}/../geometry/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = format!(
        r#"{{ "geometry": "{geometry}", "magnet": {{ "model": "electromagnet" }},
             "start": {{ "position": [-5.0, 2.5], "levitating": true }}, "duration": 0.01
             {extra} }}"#
    );
    let scenario = Scenario::from_document(&Document::parse("doc.json".as_ref(), &text).unwrap())
        .unwrap_or_else(|e| panic!("{e}"));
    let record = maglev_sim::run(&scenario).unwrap().record;
    // The width the scenario's memory limit counts with.
    assert_eq!(record.width(), scenario.recorded_columns());
    if scenario.spans().is_none() {
        assert_eq!(record.width(), maglev_sim::recorded_columns(scenario.geometry()));
    }
    let mut patterns: Vec<String> = Vec::new();
    for column in record.columns() {
        let pattern = match column {
            Column::Vehicle(q) => q.name().to_string(),
            Column::Point { quantity, .. } => format!("{}.NAME", quantity.name()),
            Column::Other(text) => panic!("a run recorded a column outside the schema: {text}"),
        };
        if !patterns.contains(&pattern) {
            patterns.push(pattern);
        }
    }
    patterns
}

#[test]
fn every_column_is_documented_with_its_unit() {
    let section = time_series_section();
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
