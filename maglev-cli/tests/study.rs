//! `maglev study` end to end: sharded and merged equals unsharded byte for byte, a study killed
//! midway and resumed equals an uninterrupted one, `show` + `run` repeats a run, and a grid
//! with an invalid run is refused before it starts.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{maglev, root, temp_dir};

/// A study of a shortened straight ride (to 2 s: lift-off and the load step): 3 masses x 3
/// offsets.
fn write_study(dir: &Path, design: &str) -> PathBuf {
    let scenario = dir.join("ride.json");
    let mut ride: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("scenarios/straight-ride.json")).unwrap(),
    )
    .unwrap();
    let absolute = |p: &str| root().join("scenarios").join(p).display().to_string();
    ride["geometry"] = absolute(ride["geometry"].as_str().unwrap()).into();
    ride["magnet"]["table"] = absolute(ride["magnet"]["table"].as_str().unwrap()).into();
    ride["duration"] = 2.0.into();
    ride["timeline"] = serde_json::json!([ride["timeline"][0], ride["timeline"][1]]);
    ride["figures"] = "none".into();
    std::fs::write(&scenario, ride.to_string()).unwrap();
    let study = dir.join("study.json");
    let grid = design.contains("grid");
    let mass = if grid { r#""values": [0, 40, 80]"# } else { r#""range": [0, 80]"# };
    let steps = if grid { r#", "steps": 3"# } else { "" };
    std::fs::write(
        &study,
        format!(
            r#"{{ "scenario": "ride.json",
                 "parameters": [ {{ "path": "/timeline/1/mass", {mass} }},
                                 {{ "path": "/timeline/1/position/0", "range": [-0.3, 0.3]{steps} }} ],
                 "design": {design}, "limits": {{ "min_gap_margin": 0.0005 }} }}"#
        ),
    )
    .unwrap();
    study
}

/// Replaces text in the study file `file` (its parameters, say).
fn edit_study(file: &Path, replacements: &[(&str, &str)]) {
    let mut text = std::fs::read_to_string(file).unwrap();
    for (from, to) in replacements {
        assert!(text.contains(from), "{from} not in {text}");
        text = text.replace(from, to);
    }
    std::fs::write(file, text).unwrap();
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `maglev study show OUT --run RUN --scenario-out FILE`.
fn show(out: &Path, run: u64, file: &Path) -> (i32, String, String) {
    let run = run.to_string();
    let (out, file) = (out.to_str().unwrap(), file.to_str().unwrap());
    study(&["show", out, "--run", &run, "--scenario-out", file])
}

fn study(args: &[&str]) -> (i32, String, String) {
    let mut all = vec!["study"];
    all.extend_from_slice(args);
    maglev(&all)
}

#[test]
fn shards_merged_equal_the_unsharded_study() {
    let dir = temp_dir("study-shards");
    let file = write_study(&dir, r#""grid""#);
    let f = file.to_str().unwrap();
    let whole = dir.join("whole");
    let (code, _, stderr) = study(&[f, "--out", whole.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(code, 0, "{stderr}");
    let mut shards = Vec::new();
    for k in 0..3 {
        let out = dir.join(format!("shard-{k}"));
        let (code, _, stderr) = study(&[
            f,
            "--out",
            out.to_str().unwrap(),
            "--shard",
            &format!("{k}/3"),
            "--jobs",
            "1",
        ]);
        assert_eq!(code, 0, "{stderr}");
        shards.push(out.to_str().unwrap().to_string());
    }
    // A shard holds only its own runs.
    let shard_1 = String::from_utf8(read(&dir.join("shard-1/results.csv"))).unwrap();
    let runs: Vec<&str> = shard_1.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(runs, ["1", "4", "7"]);
    let merged = dir.join("merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let (code, _, stderr) = study(&args);
    assert_eq!(code, 0, "{stderr}");
    for name in ["results.csv", "results.parquet", "study.json"] {
        assert!(read(&whole.join(name)) == read(&merged.join(name)), "{name} differs");
    }
    // The Slurm array index picks the same shard as --shard.
    let out = dir.join("slurm-1");
    let status = Command::new(env!("CARGO_BIN_EXE_maglev"))
        .args(["study", f, "--out", out.to_str().unwrap(), "--quiet"])
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .status()
        .unwrap();
    assert!(status.success());
    assert!(read(&out.join("results.csv")) == read(&dir.join("shard-1/results.csv")));
    // Shards of another study are not merged with these.
    let other = temp_dir("study-shards-other");
    let other_file = write_study(&other, r#"{ "monte_carlo": { "runs": 2, "seed": 1 } }"#);
    let other_out = other.join("out");
    let (code, _, _) =
        study(&[other_file.to_str().unwrap(), "--out", other_out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0);
    let mixed = dir.join("mixed");
    let (code, _, stderr) = study(&[
        "merge",
        &shards[0],
        other_out.to_str().unwrap(),
        "--out",
        mixed.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("shards of different studies"), "{stderr}");
    // Nor a shard given twice.
    let (code, _, stderr) =
        study(&["merge", &shards[0], &shards[0], "--out", mixed.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("in more than one shard"), "{stderr}");
    // Two of three shards are not the study: refused naming the missing runs; with --partial
    // merged, and study.json says so.
    let part = dir.join("part");
    let two = ["merge", &shards[0], &shards[1], "--out", part.to_str().unwrap()];
    let (code, _, stderr) = study(&two);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("6 of the study's 9 runs; missing: 2, 5, 8"), "{stderr}");
    assert!(!part.join("results.csv").exists());
    let (code, _, stderr) = study(&[&two[..], &["--partial"]].concat());
    assert_eq!(code, 0, "{stderr}");
    let record: serde_json::Value =
        serde_json::from_slice(&read(&part.join("study.json"))).unwrap();
    assert_eq!(record["partial"], true);
    assert_eq!(record["missing_runs"], serde_json::json!([[2, 2], [5, 5], [8, 8]]));
    // The merged folder of this study is not replaced by another study's merge.
    let (code, _, stderr) =
        study(&["merge", other_out.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("holds another study"), "{stderr}");
    // A journal row that is not the design's (a run beyond it) is refused.
    let foreign = dir.join("foreign");
    copy_dir(Path::new(&shards[2]), &foreign);
    let journal = foreign.join("journal.csv");
    let text = String::from_utf8(read(&journal)).unwrap();
    let last = text.lines().last().unwrap().to_string();
    let stranger = last.replacen(last.split(',').next().unwrap(), "999", 1);
    std::fs::write(&journal, format!("{text}{stranger}\n")).unwrap();
    let (code, _, stderr) = study(&[
        "merge",
        &shards[0],
        &shards[1],
        foreign.to_str().unwrap(),
        "--out",
        dir.join("with-stranger").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("run 999") && stderr.contains("runs 0 to 8"), "{stderr}");
}

/// Copies the files of a directory (not its subdirectories) into a new one.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        if path.is_file() {
            std::fs::copy(&path, to.join(path.file_name().unwrap())).unwrap();
        }
    }
}

#[test]
fn a_killed_study_resumes_to_the_same_results() {
    let dir = temp_dir("study-resume");
    let file = write_study(&dir, r#"{ "monte_carlo": { "runs": 9, "seed": 11 } }"#);
    let f = file.to_str().unwrap();
    let whole = dir.join("whole");
    let (code, _, stderr) = study(&[f, "--out", whole.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(code, 0, "{stderr}");
    // Kill -9 once a few runs are in the journal.
    let killed = dir.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_maglev"))
        .args(["study", f, "--out", killed.to_str().unwrap(), "--jobs", "1", "--quiet"])
        .spawn()
        .unwrap();
    let journal = killed.join("journal.csv");
    let started = Instant::now();
    loop {
        let lines = std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count());
        if lines >= 3 || started.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.join("results.csv").exists(), "killed before the end");
    // A row cut off in the middle, as a kill during a write leaves it.
    let mut text = std::fs::read_to_string(&journal).unwrap();
    text.push_str("7,12.5,0.0");
    std::fs::write(&journal, text).unwrap();
    // Without --resume the directory is not overwritten.
    let (code, _, stderr) = study(&[f, "--out", killed.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(stderr.contains("--resume"), "{stderr}");
    let (code, _, stderr) = study(&[f, "--out", killed.to_str().unwrap(), "--resume"]);
    assert_eq!(code, 0, "{stderr}");
    for name in ["results.csv", "results.parquet"] {
        assert!(read(&whole.join(name)) == read(&killed.join(name)), "{name} differs");
    }
    // And the same with another number of threads: the results do not depend on them.
    let one = dir.join("one-thread");
    let (code, _, _) = study(&[f, "--out", one.to_str().unwrap(), "--jobs", "1", "--quiet"]);
    assert_eq!(code, 0);
    assert!(read(&whole.join("results.csv")) == read(&one.join("results.csv")));
}

#[test]
fn show_writes_a_scenario_that_repeats_the_run() {
    let dir = temp_dir("study-show");
    let file = write_study(&dir, r#"{ "latin_hypercube": { "runs": 4, "seed": 5 } }"#);
    let out = dir.join("out");
    let (code, _, stderr) =
        study(&[file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{stderr}");
    let scenario = dir.join("run-2.json");
    let (code, _, stderr) = show(&out, 2, &scenario);
    assert_eq!(code, 0, "{stderr}");
    let run_dir = dir.join("run-2");
    let (code, _, stderr) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", run_dir.to_str().unwrap(), "--quiet"]);
    assert!(code == 0 || code == 3, "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .unwrap();
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = results.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = results.lines().nth(3).unwrap().split(',').collect();
    assert_eq!(row[0], "2");
    let metrics = &summary["metrics"];
    let mut compared = 0;
    for (name, value) in header.iter().zip(&row) {
        if let Some(m) = metrics.get(*name) {
            let expected: Option<f64> = value.parse().ok();
            assert_eq!(m.as_f64(), expected, "{name}: summary {m}, results {value}");
            compared += 1;
        }
    }
    assert_eq!(compared, header.len() - 6, "every metric is in summary.json");
    // Run 9 does not exist.
    let (code, _, stderr) = show(&out, 9, &scenario);
    assert_eq!(code, 1);
    assert!(stderr.contains("runs 0 to 3"), "{stderr}");
    // study.json records the base scenario: with the study's files gone (the results folder
    // moved to another machine, say), `show` writes the same scenario.
    std::fs::rename(dir.join("ride.json"), dir.join("ride-moved.json")).unwrap();
    std::fs::rename(&file, dir.join("study-moved.json")).unwrap();
    let again = dir.join("run-2-again.json");
    let (code, _, stderr) = show(&out, 2, &again);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(read(&again), read(&scenario));
}

#[test]
fn a_grid_with_an_invalid_run_is_refused_before_it_starts() {
    let dir = temp_dir("study-invalid");
    let file = write_study(&dir, r#""grid""#);
    let text = std::fs::read_to_string(&file).unwrap().replace("[0, 40, 80]", "[0, 40, -5]");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let (code, _, stderr) = study(&[file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    // Run 6 is the first with mass -5 (the offset varies fastest); the parameter is named.
    assert!(stderr.contains("run 6"), "{stderr}");
    assert!(stderr.contains("`/timeline/1/mass` = -5"), "{stderr}");
    assert!(!stderr.contains("position"), "only the guilty parameter: {stderr}");
    assert!(stderr.contains("must not be negative"), "{stderr}");
    // No line and column: they would be those of the run's edited copy of the scenario.
    assert!(stderr.contains("ride.json: field `timeline[1].mass`"), "{stderr}");
    assert!(!out.exists(), "nothing written before the check");
}

#[test]
fn keep_series_writes_each_runs_rows_as_maglev_run_does() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let dir = temp_dir("study-series");
    let file = write_study(&dir, r#"{ "monte_carlo": { "runs": 2, "seed": 3 } }"#);
    let out = dir.join("out");
    let (code, _, stderr) = study(&[
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--keep-series",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stderr}");
    // The same run by maglev run.
    let scenario = dir.join("run-1.json");
    let (code, _, _) = show(&out, 1, &scenario);
    assert_eq!(code, 0);
    let run_dir = dir.join("run-1");
    let (code, _, _) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", run_dir.to_str().unwrap(), "--quiet"]);
    assert!(code == 0 || code == 3);
    let csv = std::fs::read_to_string(run_dir.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let reader = SerializedFileReader::new(
        std::fs::File::open(out.join("series/run-000001.parquet")).unwrap(),
    )
    .unwrap();
    let names: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    assert_eq!(names[0], "run");
    assert_eq!(names[1..], header[..]);
    let mut count = 0;
    for (row, expected) in reader.get_row_iter(None).unwrap().zip(&rows) {
        let fields: Vec<Field> = row.unwrap().get_column_iter().map(|(_, f)| f.clone()).collect();
        assert_eq!(fields[0], Field::Long(1));
        for (f, &x) in fields[1..].iter().zip(expected) {
            assert_eq!(*f, Field::Double(x));
        }
        count += 1;
    }
    assert_eq!(count, rows.len());
    assert!(out.join("series/run-000000.parquet").exists());
}

/// Nothing is written over an input: a results folder that holds the study file itself is
/// refused before any file is written, and the study file is left as it was.
#[test]
fn a_results_folder_that_would_overwrite_the_study_file_is_refused() {
    let dir = temp_dir("study-out-over-input");
    let file = write_study(&dir, r#""grid""#);
    let before = read(&file);
    let (code, _, stderr) = study(&[file.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("study.json") && stderr.contains("over the study file"), "{stderr}");
    assert!(stderr.contains("choose another --out"), "{stderr}");
    assert_eq!(read(&file), before, "the study file was changed");
    for name in ["journal.csv", "results.csv", "timings.csv"] {
        assert!(!dir.join(name).exists(), "{name} was written");
    }
}

/// `--jobs` beyond what threads can use is refused with the reason, at once, instead of
/// starting 65 535 threads.
#[test]
fn more_jobs_than_a_study_can_use_are_refused() {
    let dir = temp_dir("study-jobs");
    let file = write_study(&dir, r#""grid""#);
    let out = dir.join("out");
    let started = Instant::now();
    let (code, _, stderr) =
        study(&[file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "65535"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("--jobs 65535") && stderr.contains("at most 256"), "{stderr}");
    assert!(!out.join("study.json").exists());
    // Refused before anything is simulated (the 9 runs take seconds).
    assert!(started.elapsed() < Duration::from_secs(60));
}

/// A journal that is not a regular file (a link to a device that never ends) is refused
/// naming it, instead of being read into one endless row.
#[cfg(unix)]
#[test]
fn a_journal_that_is_not_a_regular_file_is_refused() {
    let dir = temp_dir("study-journal-device");
    let file = write_study(&dir, r#""grid""#);
    let out = dir.join("out");
    let (code, _, stderr) = study(&[file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let journal = out.join("journal.csv");
    std::fs::remove_file(&journal).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &journal).unwrap();
    let started = Instant::now();
    let (code, _, stderr) =
        study(&[file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("journal.csv") && stderr.contains("not a regular file"), "{stderr}");
    assert!(started.elapsed() < Duration::from_secs(60));
}

/// Resume trusts nothing it cannot check: another shard's folder, a row given twice, a base
/// scenario or a geometry file changed since the study started are refused, naming what and
/// why, and the journal is left as it was.
#[test]
fn resume_refuses_another_shard_a_row_twice_and_changed_inputs() {
    let dir = temp_dir("study-resume-checks");
    let file = write_study(&dir, r#""grid""#);
    // The geometry beside the scenario, so that the test may change it.
    let ride = dir.join("ride.json");
    let mut scenario: serde_json::Value = serde_json::from_slice(&read(&ride)).unwrap();
    std::fs::copy(scenario["geometry"].as_str().unwrap(), dir.join("vehicle.json")).unwrap();
    scenario["geometry"] = "vehicle.json".into();
    std::fs::write(&ride, scenario.to_string()).unwrap();
    let f = file.to_str().unwrap();
    let out = dir.join("shard-0");
    let o = out.to_str().unwrap();
    let (code, _, stderr) = study(&[f, "--out", o, "--shard", "0/2", "--quiet"]);
    assert_eq!(code, 0, "{stderr}");
    let journal = out.join("journal.csv");
    let before = read(&journal);
    // Shard 0's folder resumed as shard 1.
    let (code, _, stderr) = study(&[f, "--out", o, "--shard", "1/2", "--resume"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("not a run of shard 1/2"), "{stderr}");
    assert_eq!(read(&journal), before, "the journal was changed");
    // A row given twice.
    let text = String::from_utf8(before.clone()).unwrap();
    let row = text.lines().nth(1).unwrap();
    let twice = format!("{text}{row}\n");
    std::fs::write(&journal, &twice).unwrap();
    let (code, _, stderr) = study(&[f, "--out", o, "--shard", "0/2", "--resume"]);
    assert_eq!(code, 1, "{stderr}");
    let run = row.split(',').next().unwrap();
    assert!(stderr.contains(&format!("journal.csv: run {run}: given twice")), "{stderr}");
    std::fs::write(&journal, &before).unwrap();
    // The geometry changed (one byte more).
    let geometry = dir.join("vehicle.json");
    let original = read(&geometry);
    std::fs::write(&geometry, [&original[..], b" "].concat()).unwrap();
    let (code, _, stderr) = study(&[f, "--out", o, "--shard", "0/2", "--resume"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("vehicle.json") && stderr.contains("`geometry`) changed"), "{stderr}");
    std::fs::write(&geometry, &original).unwrap();
    // The base scenario changed.
    scenario["description"] = "edited after the study started".into();
    std::fs::write(&ride, scenario.to_string()).unwrap();
    let (code, _, stderr) = study(&[f, "--out", o, "--shard", "0/2", "--resume"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("the base scenario changed"), "{stderr}");
    assert_eq!(read(&journal), before, "the journal was changed");
}

/// Waits (at most a minute) until `journal` holds `rows` rows.
fn wait_for_rows(journal: &Path, rows: usize) -> bool {
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(60) {
        let lines = std::fs::read_to_string(journal).map_or(0, |t| t.lines().count());
        if lines > rows {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn a_ten_million_run_design_starts_at_once_and_stops_on_ctrl_c() {
    let dir = temp_dir("study-huge");
    let file = write_study(&dir, r#""grid""#);
    // 10 000 masses x 1 000 offsets; run as one of two shards, 5 000 000 runs.
    edit_study(
        &file,
        &[
            (r#""values": [0, 40, 80]"#, r#""range": [0, 100], "steps": 10000"#),
            (r#""steps": 3"#, r#""steps": 1000"#),
        ],
    );
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_maglev"))
        .args(["study", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .args(["--shard", "1/2", "--jobs", "2"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Laid out run by run and every run checked first, this took hours before the first run.
    let started = wait_for_rows(&out.join("journal.csv"), 1);
    let sent = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(started, "no run finished within a minute: {stderr}");
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("interrupted") && stderr.contains("of 5000000 runs"), "{stderr}");
    // The record holds the design, not its runs.
    let record = read(&out.join("study.json"));
    assert!(record.len() < 20_000, "study.json of {} bytes", record.len());
    let record: serde_json::Value = serde_json::from_slice(&record).unwrap();
    assert_eq!(record["runs"], 10_000_000);
    // What was done is kept in the journal, each run of shard 1/2 (no results.csv: a script
    // that finds one must not take a part for the whole), and the last run of the design can
    // be shown without laying the design out.
    assert!(stderr.contains("journal.csv"), "{stderr}");
    assert!(!out.join("results.csv").exists() && !out.join("results.parquet").exists());
    let journal = std::fs::read_to_string(out.join("journal.csv")).unwrap();
    assert!(journal.lines().count() > 1);
    for line in journal.lines().skip(1) {
        let run: u64 = line.split(',').next().unwrap().parse().unwrap();
        assert_eq!(run % 2, 1, "{line}");
    }
    let last = dir.join("last.json");
    let (code, _, stderr) = show(&out, 9_999_999, &last);
    assert_eq!(code, 0, "{stderr}");
    let scenario: serde_json::Value = serde_json::from_slice(&read(&last)).unwrap();
    assert_eq!(scenario["timeline"][1]["mass"], 100.0);
    assert_eq!(scenario["timeline"][1]["position"][0], 0.3);
}

#[test]
fn a_distribution_that_can_draw_an_invalid_value_is_refused_at_the_start() {
    let dir = temp_dir("study-normal");
    let file = write_study(&dir, r#"{ "monte_carlo": { "runs": 1000000, "seed": 1 } }"#);
    // A normal mass of 25 kg, 5 kg wide: rarely, but possibly, negative (8.3 standard
    // deviations below the mean is as far as a draw reaches).
    let text = std::fs::read_to_string(&file).unwrap().replace(
        r#""range": [0, 80]"#,
        r#""distribution": { "normal": { "mean": 25, "std": 5 } }"#,
    );
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let (code, _, stderr) = study(&[file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("the design can draw (`/timeline/1/mass` = -16."), "{stderr}");
    assert!(stderr.contains("must not be negative") && stderr.contains("truncated_normal"));
    assert!(!out.exists(), "nothing written before the check");
}

#[test]
fn a_corrupted_journal_row_is_refused_with_its_line_and_a_cut_off_last_one_run_again() {
    let dir = temp_dir("study-corrupt");
    let file = write_study(&dir, r#"{ "monte_carlo": { "runs": 4, "seed": 2 } }"#);
    let f = file.to_str().unwrap();
    let whole = dir.join("whole");
    let (code, _, stderr) = study(&[f, "--out", whole.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{stderr}");
    let journal = std::fs::read_to_string(whole.join("journal.csv")).unwrap();
    let lines: Vec<&str> = journal.lines().collect();
    let killed = dir.join("killed");
    std::fs::create_dir_all(&killed).unwrap();
    std::fs::copy(whole.join("study.json"), killed.join("study.json")).unwrap();
    // A row of the middle damaged (a metric that is not a number): refused, naming line 3,
    // and nothing is written.
    let damaged =
        format!("{}\n{}\n{}\n{}\n", lines[0], lines[1], lines[2].replace(',', ",x"), lines[3]);
    std::fs::write(killed.join("journal.csv"), &damaged).unwrap();
    let (code, _, stderr) = study(&[f, "--out", killed.to_str().unwrap(), "--resume"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("journal.csv: line 3"), "{stderr}");
    assert_eq!(std::fs::read_to_string(killed.join("journal.csv")).unwrap(), damaged);
    // The same row as the last, complete line: refused too.
    let damaged_last = format!("{}\n{}\n{}\n", lines[0], lines[1], lines[2].replace(',', ",x"));
    std::fs::write(killed.join("journal.csv"), &damaged_last).unwrap();
    let (code, _, stderr) = study(&[f, "--out", killed.to_str().unwrap(), "--resume"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("journal.csv: line 3"), "{stderr}");
    // Cut off in the middle of its last row: that run runs again, and the results are the
    // uninterrupted study's.
    let cut = format!("{}\n{}\n{}", lines[0], lines[1], &lines[2][..lines[2].len() / 2]);
    std::fs::write(killed.join("journal.csv"), &cut).unwrap();
    let (code, _, stderr) = study(&[f, "--out", killed.to_str().unwrap(), "--resume", "--quiet"]);
    assert_eq!(code, 0, "{stderr}");
    for name in ["results.csv", "results.parquet"] {
        assert!(read(&whole.join(name)) == read(&killed.join(name)), "{name} differs");
    }
}

#[test]
fn runs_invalid_only_in_combination_are_rows_of_status_invalid_and_the_study_goes_on() {
    let dir = temp_dir("study-combination");
    let file = write_study(&dir, r#""grid""#);
    // The times of the first two events: each valid alone, but out of order where the second
    // comes first (run 4: 0.6 s, then 0.55 s). The extremes checked before the first run are
    // all in order.
    edit_study(
        &file,
        &[
            (
                r#""path": "/timeline/1/mass", "values": [0, 40, 80]"#,
                r#""path": "/timeline/0/time", "values": [0.5, 0.6]"#,
            ),
            (
                r#""path": "/timeline/1/position/0", "range": [-0.3, 0.3], "steps": 3"#,
                r#""path": "/timeline/1/time", "values": [1.0, 0.55, 1.5]"#,
            ),
        ],
    );
    let f = file.to_str().unwrap();
    let outs: Vec<PathBuf> = ["one", "two"].iter().map(|n| dir.join(n)).collect();
    for (out, jobs) in outs.iter().zip(["1", "2"]) {
        let (code, _, stderr) = study(&[f, "--out", out.to_str().unwrap(), "--jobs", jobs]);
        assert_eq!(code, 0, "{stderr}");
        // Run 4: the first event at 0.6 s, the second at 0.55 s.
        assert!(stderr.contains("warning: 1 of the runs could not be simulated"), "{stderr}");
        assert!(stderr.contains("run 4") && stderr.contains("0.55"), "{stderr}");
    }
    let results = std::fs::read_to_string(outs[0].join("results.csv")).unwrap();
    let statuses: Vec<&str> =
        results.lines().skip(1).map(|l| l.split(',').rev().nth(1).unwrap()).collect();
    assert_eq!(statuses.len(), 6);
    assert_eq!(statuses[4], "invalid", "{results}");
    assert!(statuses.iter().enumerate().all(|(i, s)| (i == 4) == (*s == "invalid")), "{results}");
    assert!(results.lines().nth(5).unwrap().ends_with(",0,invalid,false"), "{results}");
    // The same rows whatever the number of threads.
    for name in ["results.csv", "results.parquet"] {
        assert!(read(&outs[0].join(name)) == read(&outs[1].join(name)), "{name}");
    }
}
