//! Designs and result files, without simulating: the runs a design lays out, their
//! independence of everything but the study and the index, and the Parquet table read back.

use std::path::{Path, PathBuf};

use maglev_geometry::Document;
use maglev_study::{Design, Distribution, ResultRow, Schema, Study};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// A study of the straight ride with the given parameters and design (JSON text).
fn study(parameters: &str, design: &str) -> Study {
    let scenario = root().join("scenarios/straight-ride.json");
    let text = format!(
        r#"{{ "scenario": "{}", "parameters": {parameters}, "design": {design} }}"#,
        scenario.display()
    );
    Study::from_document(&Document::parse(Path::new("study.json"), &text).unwrap())
        .unwrap_or_else(|e| panic!("{e}"))
}

fn study_error(parameters: &str, design: &str) -> String {
    let scenario = root().join("scenarios/straight-ride.json");
    let text = format!(
        r#"{{ "scenario": "{}", "parameters": {parameters}, "design": {design} }}"#,
        scenario.display()
    );
    match Study::from_document(&Document::parse(Path::new("study.json"), &text).unwrap()) {
        Ok(_) => panic!("accepted: {parameters} {design}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_grid_takes_every_combination_the_last_parameter_fastest() {
    let s = study(
        r#"[ { "path": "/timeline/1/mass", "values": [0, 10, 20] },
             { "path": "/timeline/1/position/0", "range": [-0.3, 0.3], "steps": 4 } ]"#,
        r#""grid""#,
    );
    let d = Design::new(&s).unwrap();
    assert_eq!(d.len(), 12);
    let values: Vec<Vec<f64>> = (0..12).map(|i| d.run(i).values).collect();
    assert_eq!(values[0], [0.0, -0.3]);
    assert_eq!(values[1], [0.0, -0.1]);
    assert_eq!(values[2], [0.0, 0.1]);
    assert_eq!(values[3], [0.0, 0.3]);
    assert_eq!(values[4], [10.0, -0.3]);
    assert_eq!(values[11], [20.0, 0.3]);
    // Every combination once.
    let mut seen = values.clone();
    seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
    seen.dedup();
    assert_eq!(seen.len(), 12);
    // The base scenario's noise seed for every run (common random numbers).
    assert!((0..12).all(|i| d.run(i).seed == 1));
}

#[test]
fn sampled_runs_depend_on_the_seed_and_index_only() {
    let parameters = r#"[ { "path": "/timeline/1/mass", "range": [0, 50] },
        { "path": "/controller/set_point", "distribution": { "normal": { "mean": 0.0025, "std": 0.0001 } } } ]"#;
    let a = Design::new(&study(parameters, r#"{ "monte_carlo": { "runs": 500, "seed": 7 } }"#))
        .unwrap();
    let b = Design::new(&study(parameters, r#"{ "monte_carlo": { "runs": 900, "seed": 7 } }"#))
        .unwrap();
    let c = Design::new(&study(parameters, r#"{ "monte_carlo": { "runs": 500, "seed": 8 } }"#))
        .unwrap();
    // The same run of a longer design, asked for in any order, is the same run.
    for i in [499, 0, 250, 17] {
        assert_eq!(a.run(i), b.run(i));
        assert_ne!(a.run(i).values, c.run(i).values);
    }
    // The draws follow their distributions: the uniform's mean and the normal's spread.
    let runs: Vec<_> = (0..500).map(|i| a.run(i)).collect();
    let mean = |k: usize| runs.iter().map(|r| r.values[k]).sum::<f64>() / 500.0;
    assert!((mean(0) - 25.0).abs() < 2.0, "{}", mean(0));
    let m1 = mean(1);
    let std = (runs.iter().map(|r| (r.values[1] - m1).powi(2)).sum::<f64>() / 499.0).sqrt();
    assert!((std / 1e-4 - 1.0).abs() < 0.1, "{std}");
    assert!(runs.iter().all(|r| (0.0..=50.0).contains(&r.values[0])));
    // Distinct noise seeds per run.
    let mut seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), 500);
}

#[test]
fn a_latin_hypercube_uses_every_stratum_of_every_parameter_once() {
    let n = 64;
    let s = study(
        r#"[ { "path": "/timeline/1/mass", "range": [0, 64] },
             { "path": "/timeline/1/position/0", "distribution": { "truncated_normal": { "mean": 0, "std": 0.1, "min": -0.3, "max": 0.3 } } } ]"#,
        &format!(r#"{{ "latin_hypercube": {{ "runs": {n}, "seed": 3 }} }}"#),
    );
    let d = Design::new(&s).unwrap();
    let mut strata: Vec<u64> = (0..n).map(|i| d.run(i).values[0].floor() as u64).collect();
    strata.sort();
    assert_eq!(strata, (0..n).collect::<Vec<_>>());
    // The truncated normal stays in its bounds, and its strata are equally likely: as many
    // draws below the mean as above.
    let offsets: Vec<f64> = (0..n).map(|i| d.run(i).values[1]).collect();
    assert!(offsets.iter().all(|x| (-0.3..=0.3).contains(x)));
    assert_eq!(offsets.iter().filter(|&&x| x < 0.0).count(), (n / 2) as usize);
}

#[test]
fn bad_studies_are_refused_naming_the_field() {
    let cases = [
        (r#"[ { "path": "timeline/1/mass", "values": [1] } ]"#, r#""grid""#, "must start with `/`"),
        (
            r#"[ { "path": "/timeline/9/mass", "values": [1] } ]"#,
            r#""grid""#,
            "nothing at `/timeline/9`",
        ),
        (r#"[ { "path": "/geometry", "values": [1] } ]"#, r#""grid""#, "holds a string"),
        (r#"[ { "path": "/seed", "values": [] } ]"#, r#""grid""#, "at least one value"),
        (r#"[ { "path": "/seed", "range": [0, 1] } ]"#, r#""grid""#, "needs `steps`"),
        (r#"[ { "path": "/seed", "range": [0, 1], "steps": 1 } ]"#, r#""grid""#, "from 2 to"),
        (
            r#"[ { "path": "/seed", "values": [1], "range": [0, 1], "steps": 2 } ]"#,
            r#""grid""#,
            "not both",
        ),
        (
            r#"[ { "path": "/seed", "values": [1] }, { "path": "/seed", "values": [2] } ]"#,
            r#""grid""#,
            "varied twice",
        ),
        (
            r#"[ { "path": "/seed", "values": [1] } ]"#,
            r#"{ "monte_carlo": { "runs": 10, "seed": 1 } }"#,
            "draws its values",
        ),
        (
            r#"[ { "path": "/seed", "distribution": { "normal": { "mean": 1, "std": 0 } } } ]"#,
            r#"{ "monte_carlo": { "runs": 10, "seed": 1 } }"#,
            "std must be positive",
        ),
        (
            r#"[ { "path": "/seed", "range": [1, 1] } ]"#,
            r#"{ "latin_hypercube": { "runs": 10, "seed": 1 } }"#,
            "must be below",
        ),
        (
            r#"[ { "path": "/seed", "range": [0, 1] } ]"#,
            r#"{ "monte_carlo": { "runs": 0, "seed": 1 } }"#,
            "runs must be from 1",
        ),
        (
            r#"[ { "path": "/seed", "distribution": { "truncated_normal": { "mean": 0, "std": 1, "min": 50, "max": 51 } } } ]"#,
            r#"{ "monte_carlo": { "runs": 10, "seed": 1 } }"#,
            "too far in the tails",
        ),
        (r#"[]"#, r#""grid""#, "at least one parameter"),
        (
            r#"[ { "path": "/a", "values": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10] }, { "path": "/b", "range": [0, 1], "steps": 10000000 } ]"#,
            r#""grid""#,
            "more than 10000000 runs",
        ),
        (r#"[ { "path": "/seed", "valeus": [1] } ]"#, r#""grid""#, "did you mean `values`?"),
        (r#"[ { "path": "/seed", "values": [1] } ]"#, r#""gird""#, "did you mean `grid`?"),
    ];
    for (parameters, design, words) in cases {
        let e = study_error(parameters, design);
        assert!(e.contains(words), "{parameters} {design}: {e}");
        assert!(e.starts_with("study.json:"), "{e}");
    }
}

#[test]
fn quantiles_of_the_sampling_distributions() {
    // Through the design's draws: a uniform over [a, b] has every value in range.
    let s = study(
        r#"[ { "path": "/seed", "distribution": { "uniform": { "min": 5, "max": 6 } } } ]"#,
        r#"{ "monte_carlo": { "runs": 100, "seed": 1 } }"#,
    );
    assert!(matches!(
        s.parameters[0].values,
        maglev_study::Values::Sampled(Distribution::Uniform { .. })
    ));
    let d = Design::new(&s).unwrap();
    assert!((0..100).all(|i| (5.0..=6.0).contains(&d.run(i).values[0])));
}

#[test]
fn the_parquet_table_holds_the_csv_table() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let schema = Schema {
        parameters: vec!["/timeline/1/mass".into()],
        metrics: vec!["min_margin".into(), "settling_time.load_on".into()],
    };
    let rows = vec![
        ResultRow {
            run: 0,
            parameters: vec![10.0],
            metrics: vec![8.5e-4, f64::NAN],
            violations: 0,
            status: "completed".into(),
            within_limits: true,
        },
        ResultRow {
            run: 1,
            parameters: vec![20.5],
            metrics: vec![-1e-5, 0.25],
            violations: 2,
            status: "violations".into(),
            within_limits: false,
        },
    ];
    let dir = std::env::temp_dir().join(format!("maglev-study-parquet-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("results.parquet");
    maglev_study::write_parquet(&path, &schema, &rows).unwrap();
    let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    let names: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    assert_eq!(names, schema.header());
    let read: Vec<Vec<Field>> = reader
        .get_row_iter(None)
        .unwrap()
        .map(|r| r.unwrap().get_column_iter().map(|(_, f)| f.clone()).collect())
        .collect();
    assert_eq!(read.len(), 2);
    assert_eq!(read[0][0], Field::Long(0));
    assert_eq!(read[0][1], Field::Double(10.0));
    assert_eq!(read[0][2], Field::Double(8.5e-4));
    assert_eq!(read[0][3], Field::Null, "NaN is written as null");
    assert_eq!(read[1][3], Field::Double(0.25));
    assert_eq!(read[1][4], Field::Long(2));
    assert_eq!(read[1][5], Field::Str("violations".into()));
    assert_eq!(read[1][6], Field::Bool(false));
    // And the CSV of the same rows reads back to them.
    let csv = dir.join("results.csv");
    maglev_study::write_csv(&csv, &schema, &rows).unwrap();
    let back = maglev_study::read_csv(&csv, &schema).unwrap();
    assert_eq!(back[1], rows[1]);
    assert!(back[0].metrics[1].is_nan());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A grid over an empty range would give identical runs, and an array where an object belongs
/// would be read field by field in order: both refused naming the field.
#[test]
fn an_empty_grid_range_and_arrays_for_objects_are_refused() {
    let e = study_error(
        r#"[ { "path": "/timeline/1/mass", "range": [25, 25], "steps": 3 } ]"#,
        r#""grid""#,
    );
    assert!(e.contains("parameters[0].range") && e.contains("two different finite ends"), "{e}");
    let e = study_error(r#"[ [ "/timeline/1/mass", [1, 2] ] ]"#, r#""grid""#);
    assert!(e.contains("parameters[0]") && e.contains("found an array"), "{e}");
    let scenario = root().join("scenarios/straight-ride.json");
    let text = format!(
        r#"{{ "scenario": "{}", "parameters": [ {{ "path": "/seed", "values": [1] }} ],
             "design": "grid", "limits": [0.0005] }}"#,
        scenario.display()
    );
    let e = Study::from_document(&Document::parse(Path::new("study.json"), &text).unwrap())
        .expect_err("refused")
        .to_string();
    assert!(e.contains("limits") && e.contains("found an array"), "{e}");
    let e = study_error(
        r#"[ { "path": "/seed", "range": [1, 5] } ]"#,
        r#"{ "monte_carlo": { "runs": 2, "seed": 1 }, "latin_hypercube": { "runs": 2, "seed": 1 } }"#,
    );
    assert!(e.contains("give one design") && e.contains("`monte_carlo`, `latin_hypercube`"), "{e}");
}

/// The shard a scheduler gives: one scheduler at a time, and `--shard-count` only inside a
/// Kubernetes Indexed Job.
#[test]
fn the_environments_shard_is_refused_where_it_is_ambiguous_or_missing() {
    use maglev_study::Shard;
    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name: &str| vars.iter().find(|(n, _)| *n == name).map(|(_, v)| v.to_string())
    }
    let slurm = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4")];
    assert_eq!(
        Shard::from_environment(env(&slurm), None).unwrap(),
        Some(Shard { index: 3, count: 4 })
    );
    let k8s = [("JOB_COMPLETION_INDEX", "2")];
    assert_eq!(
        Shard::from_environment(env(&k8s), Some(5)).unwrap(),
        Some(Shard { index: 2, count: 5 })
    );
    assert_eq!(Shard::from_environment(env(&[]), None).unwrap(), None);
    let both = [
        ("SLURM_ARRAY_TASK_ID", "0"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
        ("JOB_COMPLETION_INDEX", "1"),
    ];
    let e = Shard::from_environment(env(&both), Some(2)).unwrap_err().to_string();
    assert!(e.contains("both") && e.contains("--shard K/N"), "{e}");
    let e = Shard::from_environment(env(&[]), Some(4)).unwrap_err().to_string();
    assert!(e.contains("--shard-count 4") && e.contains("JOB_COMPLETION_INDEX is not set"), "{e}");
}

#[test]
fn the_extremes_hold_every_parameters_smallest_and_largest_value() {
    use maglev_study::Extreme;
    let s = study(
        r#"[ { "path": "/timeline/1/mass", "values": [20, 0, 50, 10] },
             { "path": "/timeline/1/position/0", "range": [-0.3, 0.3], "steps": 5 },
             { "path": "/controller/set_point", "values": [0.003, 0.002, 0.0025] } ]"#,
        r#""grid""#,
    );
    let d = Design::new(&s).unwrap();
    let runs: Vec<Vec<f64>> = d
        .extremes()
        .into_iter()
        .map(|e| match e {
            Extreme::Run(i) => d.run(i).values,
            Extreme::Values(_) => panic!("a grid's extremes are runs"),
        })
        .collect();
    assert!(runs.len() <= 2 + 2 * 3, "a few runs, not the design: {}", runs.len());
    // All parameters at their lowest together, and at their highest.
    assert!(runs.contains(&vec![0.0, -0.3, 0.002]), "{runs:?}");
    assert!(runs.contains(&vec![50.0, 0.3, 0.003]), "{runs:?}");
    // Each alone at either end, the others at their first values.
    assert!(runs.contains(&vec![0.0, -0.3, 0.003]), "{runs:?}");
    assert!(runs.contains(&vec![20.0, 0.3, 0.003]), "{runs:?}");
    assert!(runs.contains(&vec![20.0, -0.3, 0.002]), "{runs:?}");

    // A sampling design: a uniform's ends, a truncated normal's bounds, a normal's farthest
    // draw (the quantile of 2^-54, 8.29 standard deviations out), others at their medians.
    let s = study(
        r#"[ { "path": "/timeline/1/mass", "range": [10, 30] },
             { "path": "/timeline/1/position/0", "distribution": { "truncated_normal": { "mean": 0, "std": 0.1, "min": -0.2, "max": 0.25 } } },
             { "path": "/controller/set_point", "distribution": { "normal": { "mean": 0.0025, "std": 0.0001 } } } ]"#,
        r#"{ "monte_carlo": { "runs": 100, "seed": 1 } }"#,
    );
    let d = Design::new(&s).unwrap();
    let values: Vec<Vec<f64>> = d
        .extremes()
        .into_iter()
        .map(|e| match e {
            Extreme::Values(v) => v,
            Extreme::Run(_) => panic!("a sampling design's extremes are values"),
        })
        .collect();
    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    // The normal's quantiles of 2^-54 and 1 - 2^-53 (Python's statistics.NormalDist).
    let (z_low, z_high) = (-8.292_361_075_813_595, 8.209_536_151_601_386);
    let low = [10.0, -0.2, 0.0025 + z_low * 0.0001];
    let high = [30.0, 0.25, 0.0025 + z_high * 0.0001];
    assert!(values.iter().any(|v| near(v, &low)), "{values:?}");
    assert!(values.iter().any(|v| near(v, &high)), "{values:?}");
    // Alone at an end, the others at their medians.
    let alone = |v: &Vec<f64>, mass: f64, set_point: f64| near(&[v[0], v[2]], &[mass, set_point]);
    assert!(values.iter().any(|v| alone(v, 10.0, 0.0025)), "{values:?}");
    assert!(values.iter().any(|v| alone(v, 20.0, 0.0025 + z_high * 0.0001)), "{values:?}");
    assert!(values.iter().all(|v| v.iter().all(|x| x.is_finite())), "{values:?}");
}

/// A number the base scenario leaves to its default can be varied: `/stops/lower_gap` of the
/// straight ride, which has no `stops`. A name the scenario does not know is refused before
/// the first run, by the scenario's own check.
#[test]
fn a_default_the_base_scenario_leaves_out_can_be_varied() {
    let s = study(r#"[ { "path": "/stops/lower_gap", "values": [0.0035, 0.0045] } ]"#, r#""grid""#);
    let d = Design::new(&s).unwrap();
    maglev_study::check_extremes(&s, &d).unwrap();
    let gaps: Vec<f64> = (0..2)
        .map(|i| {
            maglev_study::run_scenario(&s, &d.run(i)).unwrap().vehicle().unwrap().stops().lower_gap
        })
        .collect();
    assert_eq!(gaps, [0.0035, 0.0045]);
    let s = study(r#"[ { "path": "/stopz/lower_gap", "values": [0.0035] } ]"#, r#""grid""#);
    let e = maglev_study::check_extremes(&s, &Design::new(&s).unwrap()).unwrap_err().to_string();
    assert!(e.contains("stopz") && e.contains("stops"), "{e}");
}

/// A parameter's `name` is its column in the results (the path is the default); names the
/// results use themselves, or twice, are refused naming the field.
#[test]
fn a_parameter_named_is_a_column_of_that_name() {
    let s = study(
        r#"[ { "path": "/timeline/1/mass", "name": "load_mass", "values": [0, 10] },
             { "path": "/timeline/1/position/0", "values": [0] } ]"#,
        r#""grid""#,
    );
    let schema = maglev_study::schema(&s).unwrap();
    assert_eq!(schema.parameters, ["load_mass", "/timeline/1/position/0"]);
    assert_eq!(&schema.header()[..3], ["run", "load_mass", "/timeline/1/position/0"]);
    for (name, words) in [
        ("run", "is not free"),
        ("max_air_gap.magnet_front_left", "is not free"),
        ("", "printable"),
        ("/timeline/1/position/0", "named twice"),
    ] {
        let e = study_error(
            &format!(
                r#"[ {{ "path": "/timeline/1/mass", "name": "{name}", "values": [0] }},
                     {{ "path": "/timeline/1/position/0", "values": [0] }} ]"#
            ),
            r#""grid""#,
        );
        let at = if words == "named twice" { "parameters[1]" } else { "parameters[0].name" };
        assert!(e.contains(words) && e.contains(at), "{name}: {e}");
    }
}

/// The per-event metrics are named by the event, the same event again numbered from 2.
#[test]
fn per_event_metrics_are_named_by_their_events() {
    let names = maglev_study::RunMetrics::names(
        &["m".to_string()],
        &["levitation_on", "load_on", "load_off", "load_on"],
    );
    let settling: Vec<&str> =
        names.iter().filter(|n| n.starts_with("settling_time.")).map(String::as_str).collect();
    assert_eq!(
        settling,
        [
            "settling_time.levitation_on",
            "settling_time.load_on",
            "settling_time.load_off",
            "settling_time.load_on_2"
        ]
    );
    assert!(names.contains(&"peak_deviation.load_on_2".to_string()));
    assert_eq!(names.last().map(String::as_str), Some("min_margin"));
}

/// Whole-number parameters: a sampling design rounds its draws of `/seed` (integer by
/// default) or of a parameter marked `integer`, so that such a study runs at all (every draw
/// of `/seed` was refused as not an integer); a grid's values must be whole already.
#[test]
fn integer_parameters_are_drawn_as_whole_numbers() {
    let s = study(
        r#"[ { "path": "/seed", "range": [0, 100] },
             { "path": "/integrator/steps_per_sample", "range": [1, 4], "integer": true },
             { "path": "/timeline/1/mass", "range": [0, 10] } ]"#,
        r#"{ "monte_carlo": { "runs": 50, "seed": 3 } }"#,
    );
    let d = Design::new(&s).unwrap();
    maglev_study::check_extremes(&s, &d).unwrap();
    let runs: Vec<Vec<f64>> = (0..50).map(|i| d.run(i).values).collect();
    assert!(runs.iter().all(|v| v[0].fract() == 0.0 && (0.0..=100.0).contains(&v[0])));
    assert!(runs.iter().all(|v| v[1].fract() == 0.0 && (1.0..=4.0).contains(&v[1])));
    assert!(runs.iter().any(|v| v[2].fract() != 0.0), "others stay as drawn");
    let scenario = maglev_study::run_scenario(&s, &d.run(7)).unwrap();
    assert_eq!(scenario.vehicle().unwrap().seed(), runs[7][0] as u64);
    let e = study_error(
        r#"[ { "path": "/integrator/steps_per_sample", "values": [1, 2.5], "integer": true } ]"#,
        r#""grid""#,
    );
    assert!(e.contains("takes whole numbers") && e.contains("2.5"), "{e}");
}
