//! The figures of a study's results: which figures each design gets, the heat map's cells and
//! outlines, and every marker and line inside its axes in the PNG.

mod common;

use std::path::Path;

use common::pixels_outside;
use maglev_report::{study_figures, StudyFigureSpec};

/// Writes a results.csv of `rows` (parameter values, margin in m or None, within the limits).
fn results(
    dir: &Path,
    names: &[&str],
    rows: &[(Vec<f64>, Option<f64>, bool)],
) -> std::path::PathBuf {
    let mut text = String::from("run");
    for n in names {
        text.push_str(&format!(",{n}"));
    }
    text.push_str(",min_margin,violations,status,within_limits\n");
    for (i, (values, margin, within)) in rows.iter().enumerate() {
        text.push_str(&i.to_string());
        for v in values {
            text.push_str(&format!(",{v}"));
        }
        let margin = margin.map_or(String::new(), |m| m.to_string());
        text.push_str(&format!(",{margin},0,completed,{within}\n"));
    }
    let path = dir.join("results.csv");
    std::fs::write(&path, text).unwrap();
    path
}

fn names(files: &[std::path::PathBuf]) -> Vec<String> {
    files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect()
}

#[test]
fn a_grid_over_one_parameter_draws_the_margin_against_it_inside_its_axes() {
    let dir = tempfile::tempdir().unwrap();
    let rows: Vec<_> = (0..21)
        .map(|i| {
            let mass = 5.0 * i as f64;
            let margin = 1e-3 - 1e-5 * mass;
            (vec![mass], Some(margin), margin >= 5e-4)
        })
        .collect();
    let csv = results(dir.path(), &["load_mass"], &rows);
    let spec = StudyFigureSpec {
        parameters: vec!["load_mass".into()],
        grid: true,
        min_gap_margin: Some(5e-4),
        metrics: Vec::new(),
    };
    let written = study_figures(&csv, dir.path(), &spec).unwrap();
    assert_eq!(names(&written), ["margin.svg", "margin.png"]);
    let png = std::fs::read(dir.path().join("margin.png")).unwrap();
    // The plot area of an 800 x 480 figure as the module draws it.
    let figure = maglev_report::Figure::new("t", "load_mass", "smallest margin [mm]")
        .with_size(800.0, 480.0);
    let area = figure.plot_area();
    for (what, colour) in
        [("green", maglev_report::Color::GREEN), ("red", maglev_report::Color::RED)]
    {
        let (outside, inside) = pixels_outside(&png, &[area], 4, common::is_colour(colour));
        assert!(outside.is_empty(), "{what}: {:?}", &outside[..outside.len().min(5)]);
        assert!(inside > 50, "{what}: {inside} pixels");
    }
}

#[test]
fn a_grid_over_two_parameters_is_a_heat_map_with_the_failures_outlined() {
    let dir = tempfile::tempdir().unwrap();
    let mut rows = Vec::new();
    for i in 0..5 {
        for j in 0..3 {
            let margin = if (i, j) == (4, 2) {
                None
            } else {
                Some(1e-3 - 2e-4 * i as f64 - 1e-4 * j as f64)
            };
            rows.push((
                vec![20.0 * i as f64, 0.1 * j as f64],
                margin,
                margin.is_some_and(|m| m >= 5e-4),
            ));
        }
    }
    let csv = results(dir.path(), &["mass", "x"], &rows);
    let spec = StudyFigureSpec {
        parameters: vec!["mass".into(), "x".into()],
        grid: true,
        min_gap_margin: Some(5e-4),
        metrics: Vec::new(),
    };
    study_figures(&csv, dir.path(), &spec).unwrap();
    let svg = std::fs::read_to_string(dir.path().join("margin.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let texts: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(str::trim)
        .collect();
    // Every cell labelled with its margin in mm, the invalid run with a dash.
    for label in ["1.00", "0.90", "0.50", "0.30", "-"] {
        assert!(texts.contains(&label), "no cell `{label}` in {texts:?}");
    }
    let outlined = doc
        .descendants()
        .filter(|n| {
            n.has_tag_name("rect")
                && n.attribute("stroke") == Some("#000000")
                && n.attribute("fill") == Some("none")
        })
        .count();
    let failures = rows.iter().filter(|r| !r.2).count();
    // The frame of the plot area is a black outline too.
    assert_eq!(outlined, failures + 1, "{failures} runs outside the limits");
}

#[test]
fn a_sampling_design_draws_the_margin_per_parameter_and_the_draws() {
    let dir = tempfile::tempdir().unwrap();
    let mut state = 7u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let rows: Vec<_> = (0..200)
        .map(|_| {
            let (mass, x) = (120.0 * next(), 0.6 * next() - 0.3);
            let margin = 1e-3 - 6e-6 * mass - 1e-3 * x.abs();
            (vec![mass, x], Some(margin), margin >= 5e-4)
        })
        .collect();
    let csv = results(dir.path(), &["load_mass", "load_x"], &rows);
    let spec = StudyFigureSpec {
        parameters: vec!["load_mass".into(), "load_x".into()],
        grid: false,
        min_gap_margin: Some(5e-4),
        metrics: Vec::new(),
    };
    let written = study_figures(&csv, dir.path(), &spec).unwrap();
    assert_eq!(names(&written), ["margin.svg", "margin.png", "draws.svg", "draws.png"]);
    let png = std::fs::read(dir.path().join("draws.png")).unwrap();
    let figure = maglev_report::Figure::new("t", "load_mass", "load_x").with_size(640.0, 560.0);
    let red = |p: &[u8]| p[0] > 190 && p[1] < 70 && p[2] < 70;
    let (outside, inside) = pixels_outside(&png, &[figure.plot_area()], 4, red);
    assert!(outside.is_empty(), "{:?}", &outside[..outside.len().min(5)]);
    assert!(inside > 100, "{inside}");
}

/// Writes a results.csv with a metric column and a marks column beside the margin.
fn results_with(dir: &Path, names: &[&str], extra: &[&str], rows: &[(Vec<f64>, Vec<f64>, bool)]) {
    let mut text = String::from("run");
    for n in names.iter().chain(extra) {
        text.push_str(&format!(",{n}"));
    }
    text.push_str(",min_margin,violations,status,within_limits\n");
    for (i, (values, metrics, within)) in rows.iter().enumerate() {
        text.push_str(&i.to_string());
        for v in values.iter().chain(metrics) {
            text.push_str(&format!(",{v}"));
        }
        text.push_str(&format!(",0.001,0,completed,{within}\n"));
    }
    std::fs::write(dir.join("results.csv"), text).unwrap();
}

#[test]
fn a_metric_is_drawn_against_the_first_parameter_a_line_per_value_of_the_second_with_its_marks() {
    let dir = tempfile::tempdir().unwrap();
    // Two girders: the soft one's critical speed (60) a little past the speeds run (0 to 50),
    // the stiff one's (500) far past them.
    let mut rows = Vec::new();
    for i in 0..6 {
        let speed = 10.0 * i as f64;
        for (stiffness, critical) in [(1.0, 60.0), (2.0, 500.0)] {
            let amplification = 1.0 + 0.5 * speed / critical;
            rows.push((vec![speed, stiffness], vec![amplification, critical], speed < 45.0));
        }
    }
    results_with(dir.path(), &["speed", "stiffness"], &["amplification", "critical"], &rows);
    let spec = StudyFigureSpec {
        parameters: vec!["speed".into(), "stiffness".into()],
        grid: true,
        min_gap_margin: None,
        metrics: vec![maglev_report::MetricFigure {
            metric: "amplification".into(),
            marks: Some("critical".into()),
        }],
    };
    let written = study_figures(&dir.path().join("results.csv"), dir.path(), &spec).unwrap();
    assert_eq!(
        names(&written),
        ["margin.svg", "margin.png", "amplification.svg", "amplification.png"]
    );
    let svg = std::fs::read_to_string(dir.path().join("amplification.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(|t| t.trim().to_string())
        .collect();
    let all = texts.join(" | ");
    // A legend entry per girder and for the mark on the axis; the one far off is in the title.
    for label in ["stiffness = 1", "stiffness = 2", "critical 60", "outside the limits"] {
        assert!(texts.iter().any(|t| t == label), "no `{label}` in {all}");
    }
    assert!(all.contains("beyond the axis: critical 500 (stiffness = 2)"), "{all}");
    // The runs outside the limits ringed: a black dot each, and one in the legend.
    let rings = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle") && n.attribute("fill") == Some("#000000"))
        .count();
    assert_eq!(rings, rows.iter().filter(|r| !r.2).count() + 1);
    // In the PNG: both lines inside the axes, and the soft girder's mark a dashed vertical in
    // its colour (blue) right of its runs, covering most of the plot's height.
    let png = std::fs::read(dir.path().join("amplification.png")).unwrap();
    let area = maglev_report::Figure::new("t", "speed", "amplification")
        .with_size(900.0, 520.0)
        .plot_area();
    let near = common::is_colour;
    for colour in [maglev_report::Color::BLUE, maglev_report::Color::GREEN] {
        let (outside, inside) = pixels_outside(&png, &[area], 4, near(colour));
        assert!(outside.is_empty(), "{colour:?}: {:?}", &outside[..outside.len().min(5)]);
        assert!(inside > 100, "{colour:?}: {inside} pixels");
    }
    let (w, h, img) = common::decode_png(&png);
    let blue = near(maglev_report::Color::BLUE);
    let column_count =
        |x: usize| (0..h).filter(|&y| blue(&img[(y * w + x) * 3..(y * w + x) * 3 + 3])).count();
    let (left, _, width, height) = area;
    let right_edge = (left + width) as usize;
    let tallest = (left as usize..right_edge).max_by_key(|&x| column_count(x)).unwrap();
    assert!(column_count(tallest) as f64 > 0.5 * height as f64, "{}", column_count(tallest));
    // 60 on an axis from about 0 to 60: the last few per cent of the plot's width.
    let at = (tallest - left as usize) as f64 / width as f64;
    assert!(at > 0.9, "the mark at {at} of the width");
}

/// A figure of a column named by a path stays in the results directory, and runs all at one
/// value of the parameter draw on an axis that has a width.
#[test]
fn a_metric_figure_of_a_path_named_column_or_of_one_value_is_drawn_in_the_directory() {
    let dir = tempfile::tempdir().unwrap();
    let rows = vec![(vec![5.0], vec![0.0, 4.8], true), (vec![5.0], vec![0.0, 4.8], false)];
    results_with(dir.path(), &["/start/speed"], &["/x", "critical"], &rows);
    let spec = StudyFigureSpec {
        parameters: vec!["/start/speed".into()],
        grid: false,
        min_gap_margin: None,
        metrics: vec![maglev_report::MetricFigure {
            metric: "/x".into(),
            marks: Some("critical".into()),
        }],
    };
    let written = study_figures(&dir.path().join("results.csv"), dir.path(), &spec).unwrap();
    assert!(written.iter().all(|p| p.starts_with(dir.path())), "{written:?}");
    assert!(dir.path().join("_x.svg").exists());
    let svg = std::fs::read_to_string(dir.path().join("_x.svg")).unwrap();
    // The mark at 4.8, 0.2 from the runs at 5: within half the width of 1 given to one value.
    assert!(svg.contains("critical 4.8") && !svg.contains("beyond the axis"), "{svg:.300}");
}
