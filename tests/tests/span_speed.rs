//! `studies/span-speed.json`, shortened to two speeds and two girders: its span metrics are the
//! spans' (the critical speed in closed form, an amplification that grows toward it), its
//! figures are drawn, and a figure of a metric the results do not have is refused by name.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use maglev_study::{Options, Shard, Study};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// The shipped study with `parameters` replaced, written into `dir` (its scenario by absolute
/// path), and read back.
fn shortened(dir: &Path, parameters: serde_json::Value) -> (PathBuf, serde_json::Value) {
    let mut study: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("studies/span-speed.json")).unwrap(),
    )
    .unwrap();
    study["scenario"] = root().join("scenarios/span-crossing.json").to_string_lossy().into();
    study["parameters"] = parameters;
    let file = dir.join("span-speed.json");
    std::fs::write(&file, serde_json::to_string_pretty(&study).unwrap()).unwrap();
    (file, study)
}

#[test]
fn the_span_speed_study_measures_the_spans_and_draws_its_figures() {
    let dir = tempfile::tempdir().unwrap();
    let (file, format) = shortened(
        dir.path(),
        serde_json::json!([
            { "path": "/start/speed", "name": "speed", "values": [5.0, 60.0] },
            { "path": "/guideway/spans/bending_stiffness", "name": "bending_stiffness",
              "values": [6.7e5, 1.83e6] }
        ]),
    );
    let study = Study::read(&file).unwrap();
    let out = dir.path().join("out");
    let options =
        Options { out: out.clone(), jobs: 2, shard: Shard::ALL, resume: false, keep_series: false };
    let outcome =
        maglev_study::run_study(&study, &options, &AtomicBool::new(false), &|_, _| {}).unwrap();
    assert_eq!(outcome.done, 4);
    let schema = maglev_study::schema(&study).unwrap();
    let rows = maglev_study::read_csv(&out.join("results.csv"), &schema).unwrap();
    let metric = |name: &str| schema.metrics.iter().position(|m| m == name).unwrap();
    let spans = &study.scenario["guideway"]["spans"];
    let (length, mass) =
        (spans["length"].as_f64().unwrap(), spans["mass_per_length"].as_f64().unwrap());
    for row in &rows {
        let (speed, stiffness) = (row.parameters[0], row.parameters[1]);
        // 2 f1 L with f1 = (pi / (2 L^2)) sqrt(EI / m'): pi / L sqrt(EI / m').
        let critical = std::f64::consts::PI / length * (stiffness / mass).sqrt();
        let found = row.metrics[metric("span_critical_speed")];
        assert!((found / critical - 1.0).abs() < 1e-12, "{speed} m/s, EI {stiffness}: {found}");
        // The deepest span's quasi-static peak (its peak over its amplification) is that of the
        // empty conveyor's weight on the heads, two to a rail 1 m apart, W/4 each: at midspan
        // P b (3 L^2 - 4 b^2) / (48 EI) from each at b = L/2 - 0.5 m from a pier (the forces
        // of the rows vary with the ride: 15 % allowed, at the slow speed only; at 60 m/s the
        // conveyor bounces off the soft girder's piers and its forces with it).
        let quasi_static =
            row.metrics[metric("max_span_deflection")] / row.metrics[metric("span_amplification")];
        let (load, b) = (80.0 * 9.81 / 4.0, 0.5 * length - 0.5);
        let closed_form =
            2.0 * load * b * (3.0 * length * length - 4.0 * b * b) / (48.0 * stiffness);
        assert!(
            speed > 10.0 || (quasi_static / closed_form - 1.0).abs() < 0.15,
            "{speed} m/s, EI {stiffness}: {quasi_static} m against {closed_form} m"
        );
    }
    let amplification = |speed: f64, stiffness: f64| {
        let row = rows.iter().find(|r| r.parameters == [speed, stiffness]).unwrap();
        row.metrics[metric("span_amplification")]
    };
    // The soft girder's critical speed is 86 m/s: at 60 m/s (speed parameter 0.7) a moving load
    // deflects it about half as much again as at rest; at 5 m/s (0.06) hardly more.
    assert!((0.95..1.1).contains(&amplification(5.0, 6.7e5)), "{}", amplification(5.0, 6.7e5));
    assert!(amplification(60.0, 6.7e5) > 1.25, "{}", amplification(60.0, 6.7e5));
    assert!(amplification(60.0, 6.7e5) > amplification(60.0, 1.83e6));
    // The figures `maglev study` draws from these results, one per entry of `figures`.
    let spec = maglev_report::StudyFigureSpec {
        parameters: schema.parameters.clone(),
        grid: true,
        min_gap_margin: study.limits.min_gap_margin,
        metrics: study
            .format
            .figures
            .iter()
            .map(|f| maglev_report::MetricFigure {
                metric: f.metric.clone(),
                marks: f.marks.clone(),
            })
            .collect(),
    };
    let written = maglev_report::study_figures(&out.join("results.csv"), &out, &spec).unwrap();
    for figure in format["figures"].as_array().unwrap() {
        let name = figure["metric"].as_str().unwrap();
        for extension in ["svg", "png"] {
            let path = out.join(format!("{name}.{extension}"));
            assert!(written.contains(&path), "{} not drawn", path.display());
        }
    }
    // The amplification's figure marks the soft girder's critical speed, 86 m/s, 26 past the
    // runs (within half their spread of 55: on the axis, in the legend), and names the stiff
    // one's, 142 m/s, in its title.
    let svg = std::fs::read_to_string(out.join("span_amplification.svg")).unwrap();
    assert!(svg.contains("span_critical_speed 85.72"), "no mark of 85.72 m/s");
    assert!(!svg.contains("span_critical_speed 85.72 ("), "85.72 m/s named as off the axis");
    assert!(
        svg.contains("beyond the axis: span_critical_speed 141.7"),
        "no 141.7 m/s in the title"
    );
}

#[test]
fn a_figure_of_a_column_the_results_lack_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let (file, mut format) = shortened(
        dir.path(),
        serde_json::json!([{ "path": "/start/speed", "name": "speed", "values": [10.0] }]),
    );
    format["figures"][1]["marks"] = "critical_speed".into();
    std::fs::write(&file, serde_json::to_string_pretty(&format).unwrap()).unwrap();
    let study = Study::read(&file).unwrap();
    let options = Options {
        out: dir.path().join("out"),
        jobs: 1,
        shard: Shard::ALL,
        resume: false,
        keep_series: false,
    };
    let err = maglev_study::run_study(&study, &options, &AtomicBool::new(false), &|_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("span-speed.json"), "{err}");
    assert!(err.contains("field `figures[1].marks`"), "{err}");
    assert!(err.contains("no column `critical_speed`"), "{err}");
    assert!(err.contains("span_critical_speed"), "the near names: {err}");
    // One figure a metric: a second one would write over the first.
    format["figures"][1] = format["figures"][0].clone();
    std::fs::write(&file, serde_json::to_string_pretty(&format).unwrap()).unwrap();
    let study = Study::read(&file).unwrap();
    let err = maglev_study::run_study(&study, &options, &AtomicBool::new(false), &|_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("field `figures[1].metric`") && err.contains("drawn already"), "{err}");
}
