//! `maglev run` of a line of vehicles: a directory per vehicle with what a run of it alone
//! writes, the line's summary, a second run replacing the first whole, and a line that cannot
//! run refused by file and field.

mod common;

use common::{maglev, root, temp_dir};

/// `scenarios/vehicle-line.json` shortened to `duration` and its first `vehicles`, written into
/// `dir` with absolute paths.
fn shortened(dir: &std::path::Path, duration: f64, vehicles: usize) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/vehicle-line.json")).unwrap();
    let mut line: serde_json::Value = serde_json::from_str(&text).unwrap();
    line["geometry"] = root().join("geometry/conveyor.json").to_string_lossy().into();
    line["magnet"]["table"] = root().join("geometry/hybrid-magnet.json").to_string_lossy().into();
    line["duration"] = duration.into();
    line["figures"] = "none".into();
    let keep = |events: &mut serde_json::Value| {
        events.as_array_mut().unwrap().retain(|e| e["time"].as_f64().unwrap() < duration)
    };
    keep(&mut line["timeline"]);
    let entries = line["vehicles"].as_array_mut().unwrap();
    entries.truncate(vehicles);
    for entry in entries.iter_mut() {
        if entry.get("timeline").is_some() {
            keep(&mut entry["timeline"]);
        }
    }
    let file = dir.join("line.json");
    std::fs::write(&file, serde_json::to_string_pretty(&line).unwrap()).unwrap();
    file
}

#[test]
fn a_line_writes_a_directory_per_vehicle_and_its_summary() {
    let dir = temp_dir("line");
    let file = shortened(&dir, 1.6, 2);
    let out = dir.join("out");
    let args = ["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let (code, stdout, stderr) = maglev(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("a line of 2 vehicles"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    let names: Vec<&str> = summary["vehicles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["first", "second"]);
    assert!(summary["spans"]["peak_deflection"]["value"].as_f64().unwrap() > 1e-6);
    assert!(!out.join("line.svg").exists(), "no figures asked for, none drawn");
    for name in names {
        // What a run of the vehicle alone writes: its columns, its summary.
        let csv = std::fs::read_to_string(out.join(name).join("timeseries.csv")).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(
            header.starts_with("time,x,y,z") && header.contains("rail_deflection."),
            "{header}"
        );
        assert_eq!(csv.lines().count(), 1 + 1601, "{name}: rows at 1 kHz and the end");
        let own: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(name).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(own["status"], "completed");
        assert_eq!(own["spans"], summary["spans"], "{name}: the spans are the line's");
    }
    // A second run replaces the first whole (a line's vehicle directories are results).
    let (code, _, stderr) = maglev(&args);
    assert_eq!(code, 0, "{stderr}");
    std::fs::write(out.join("first").join("notes.txt"), "mine").unwrap();
    let (code, _, stderr) = maglev(&args);
    assert_eq!(code, 1);
    assert!(stderr.contains("holds `first`") && stderr.contains("refusing"), "{stderr}");
}

/// With figures, the line's own figure beside the vehicles' directories, naming every vehicle,
/// and in each vehicle's the rails' deflection under its magnets.
#[test]
fn a_line_with_figures_draws_the_line_and_the_rails_under_each_vehicle() {
    let dir = temp_dir("line-figures");
    let file = shortened(&dir, 1.6, 2);
    let mut line: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    line["figures"] = "straight_ride".into();
    std::fs::write(&file, serde_json::to_string_pretty(&line).unwrap()).unwrap();
    let out = dir.join("out");
    let (code, stdout, stderr) =
        maglev(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains(&format!("wrote {}", out.join("line.png").display())), "{stdout}");
    assert!(out.join("line.png").is_file());
    let svg = std::fs::read_to_string(out.join("line.svg")).unwrap();
    for text in ["track position [m]", "air gap [mm]", "rail deflection [µm]", "first", "second"] {
        assert!(svg.contains(text), "line.svg lacks {text:?}");
    }
    for name in ["first", "second"] {
        let svg = std::fs::read_to_string(out.join(name).join("rail_deflection.svg")).unwrap();
        assert!(svg.contains("front left") && svg.contains("rear right"), "{name}");
    }
}

#[test]
fn a_line_whose_vehicles_overlap_is_refused_before_it_runs() {
    let dir = temp_dir("line-overlap");
    let file = shortened(&dir, 0.5, 2);
    let mut line: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    line["vehicles"][1]["start"]["position"] = serde_json::json!([-6.5, 2.5]);
    std::fs::write(&file, serde_json::to_string_pretty(&line).unwrap()).unwrap();
    let out = dir.join("out");
    let (code, _, stderr) =
        maglev(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("line.json:")
            && stderr.contains("field `vehicles[1].start.position`")
            && stderr.contains("starts on top of vehicle `first`"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing is written");
}
