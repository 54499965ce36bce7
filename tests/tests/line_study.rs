//! A design study of a line of vehicles: its results have every vehicle's metrics, named by
//! the vehicle, and on rigid rails (where the vehicles do not feel each other) each vehicle's
//! are those of a study of that vehicle alone.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use maglev_study::{Options, ResultRow, Schema, Shard, Study};
use serde_json::{json, Value};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The straight ride with its files named absolutely, so that it can be written anywhere.
fn straight_ride() -> Value {
    let scenarios = root().join("scenarios");
    let text = std::fs::read_to_string(scenarios.join("straight-ride.json")).unwrap();
    let mut s: Value = serde_json::from_str(&text).unwrap();
    for pointer in ["/geometry", "/magnet/table"] {
        let field = s.pointer_mut(pointer).unwrap();
        *field = scenarios.join(field.as_str().unwrap()).display().to_string().into();
    }
    s
}

/// Runs a study of `scenario` over the load's mass (10 and 25 kg) in `dir`; its schema and
/// rows in run order.
fn load_study(dir: &Path, scenario: &Value, keep_series: bool) -> (Schema, Vec<ResultRow>) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("scenario.json"), scenario.to_string()).unwrap();
    let study = json!({
        "scenario": "scenario.json",
        "parameters": [{ "path": "/timeline/1/mass", "name": "load", "values": [10.0, 25.0] }],
        "design": "grid",
        "figures": []
    });
    std::fs::write(dir.join("study.json"), study.to_string()).unwrap();
    let study = Study::read(&dir.join("study.json")).unwrap();
    let options =
        Options { out: dir.join("out"), jobs: 2, shard: Shard::ALL, resume: false, keep_series };
    let outcome =
        maglev_study::run_study(&study, &options, &AtomicBool::new(false), &|_, _| {}).unwrap();
    assert_eq!((outcome.runs, outcome.done), (2, 2));
    let schema = maglev_study::schema(&study).unwrap();
    let mut rows = maglev_study::read_csv(&dir.join("out/results.csv"), &schema).unwrap();
    rows.sort_by_key(|r| r.run);
    (schema, rows)
}

fn same(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

#[test]
fn a_line_studied_has_each_vehicles_metrics_which_on_rigid_rails_are_its_own_alone() {
    let dir = std::env::temp_dir().join(format!("maglev-line-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let alone = straight_ride();
    let mut line = alone.clone();
    // The one behind 2.5 m back. It takes the file's seed plus one, as the same vehicle
    // alone with seed 2 does: its sensor noise is not the lead's, so their metrics differ.
    line["vehicles"] = json!([
        { "name": "lead" },
        { "name": "trail", "start": { "position": [-8.5, 2.5] } }
    ]);
    let mut alone_seed_2 = alone.clone();
    alone_seed_2["seed"] = 2.into();
    let (alone_schema, alone_rows) = load_study(&dir.join("alone"), &alone, false);
    let (_, alone_seed_2_rows) = load_study(&dir.join("alone-seed-2"), &alone_seed_2, false);
    let (schema, rows) = load_study(&dir.join("line"), &line, true);

    let span_metrics = [
        "max_span_deflection",
        "span_amplification",
        "max_span_acceleration",
        "span_critical_speed",
    ];
    let own: Vec<&String> =
        alone_schema.metrics.iter().filter(|m| !span_metrics.contains(&m.as_str())).collect();
    assert_eq!(
        schema.metrics.len(),
        2 * own.len() + span_metrics.len() + 1,
        "{:?}",
        schema.metrics
    );
    assert!(
        schema.metrics.contains(&"min_air_gap.magnet_front_left.trail".to_string()),
        "{:?}",
        schema.metrics
    );
    let column = |name: &str| {
        schema.metrics.iter().position(|m| m == name).unwrap_or_else(|| panic!("no `{name}`"))
    };
    let mut trail_differs = false;
    for ((row, alone_row), trail_alone) in rows.iter().zip(&alone_rows).zip(&alone_seed_2_rows) {
        assert_eq!(row.parameters, alone_row.parameters);
        assert_eq!(row.status, "completed");
        assert!(row.within_limits, "run {}", row.run);
        let margins =
            [column("min_margin.lead"), column("min_margin.trail")].map(|c| row.metrics[c]);
        assert_eq!(row.metrics[column("min_margin")], margins[0].min(margins[1]));
        for (k, name) in alone_schema.metrics.iter().enumerate() {
            if span_metrics.contains(&name.as_str()) {
                assert!(row.metrics[column(name)].is_nan(), "{name} on rigid rails");
                continue;
            }
            // Each vehicle's metrics are its run's alone to the integration's accuracy: the
            // other's stop contacts (lift-off) split the steps of both (docs/formats.md).
            let close = |got: f64, alone: f64| {
                same(got, alone) || (got - alone).abs() <= 1e-6 * alone.abs().max(1e-3)
            };
            let [lead, trail] =
                [("lead", alone_row), ("trail", trail_alone)].map(|(vehicle, alone)| {
                    let got = row.metrics[column(&format!("{name}.{vehicle}"))];
                    let expected = alone.metrics[k];
                    assert!(
                        close(got, expected),
                        "run {}: {name}.{vehicle} = {got}, alone {expected}",
                        row.run
                    );
                    got
                });
            // The noise differs by more than the integration: a mix-up would show.
            trail_differs |= !close(trail, lead);
        }
    }
    assert!(trail_differs, "the trail's metrics are the lead's");
    // The columns are the runs': the heavier load dips the air gaps further.
    let dip = |row: &ResultRow| row.metrics[column("peak_deviation.load_on.trail")];
    assert!(
        dip(&rows[1]) > dip(&rows[0]),
        "25 kg against 10 kg: {} vs {}",
        dip(&rows[1]),
        dip(&rows[0])
    );
    // --keep-series: each vehicle's rows in a file of its own.
    for run in 0..2 {
        for name in ["lead", "trail"] {
            let file = dir.join(format!("line/out/series/{name}/run-{run:06}.parquet"));
            assert!(std::fs::metadata(&file).is_ok_and(|m| m.len() > 0), "{}", file.display());
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
