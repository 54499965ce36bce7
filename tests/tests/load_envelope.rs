//! The README's load envelope is what `studies/load-envelope.json` gives: the study is run
//! here and the README's table checked against it, so the README cannot go stale.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use maglev_study::{Options, Shard, Study};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

#[test]
fn the_readme_gives_the_load_envelope_the_study_finds() {
    let study = Study::read(&root().join("studies/load-envelope.json")).unwrap();
    let out = std::env::temp_dir().join(format!("maglev-load-envelope-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let options =
        Options { out: out.clone(), jobs: 2, shard: Shard::ALL, resume: false, keep_series: false };
    let outcome =
        maglev_study::run_study(&study, &options, &AtomicBool::new(false), &|_, _| {}).unwrap();
    assert_eq!((outcome.runs, outcome.done), (147, 147));
    let schema = maglev_study::schema(&study).unwrap();
    let rows = maglev_study::read_csv(&out.join("results.csv"), &schema).unwrap();
    let margin = schema.metrics.iter().position(|m| m == "min_margin").unwrap();
    // Rigid rails: the spans' metrics are there, and empty in every row.
    for name in ["max_span_deflection", "span_amplification", "span_critical_speed"] {
        let column = schema.metrics.iter().position(|m| m == name).unwrap();
        assert!(rows.iter().all(|r| r.metrics[column].is_nan()), "{name} on rigid rails");
    }
    // The README's table: offset, largest load, its margin in mm.
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let table: Vec<(f64, f64, f64)> = readme
        .lines()
        .skip_while(|l| !l.starts_with("| load offset along axis 1"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<f64> = l
                .split('|')
                .filter(|c| !c.trim().is_empty())
                .map(|c| c.trim().parse().unwrap())
                .collect();
            (cells[0], cells[1], cells[2])
        })
        .collect();
    assert_eq!(table.len(), 7, "the README's table has a row per offset");
    for (offset, load, margin_mm) in table {
        let at_offset: Vec<_> =
            rows.iter().filter(|r| (r.parameters[1] - offset).abs() < 1e-9).collect();
        let best = at_offset
            .iter()
            .filter(|r| r.within_limits)
            .max_by(|a, b| a.parameters[0].total_cmp(&b.parameters[0]))
            .unwrap();
        assert_eq!(best.parameters[0], load, "offset {offset}");
        assert!((best.metrics[margin] * 1e3 - margin_mm).abs() < 5e-4, "offset {offset}");
        // And the next heavier load fails: the envelope is the edge.
        let heavier = at_offset.iter().find(|r| r.parameters[0] == load + 5.0).unwrap();
        assert!(!heavier.within_limits, "offset {offset}: {} kg is within limits", load + 5.0);
    }
    std::fs::remove_dir_all(&out).unwrap();
}
