//! The command line as a user meets it: help with an example for every command, `--version`,
//! suggestions for typos, `--out=DIR`, exit codes (0 success, 1 failure, 2 usage), paths that
//! are not UTF-8, and `magnet-table` on standard output.

mod common;

use std::ffi::OsStr;
use std::path::PathBuf;
use std::process::Command;

use common::{maglev, root, straight_ride_json, temp_dir};

#[test]
fn every_command_has_help_with_an_example_and_exits_0() {
    let commands =
        ["run", "dynamics", "codegen", "equations", "plot", "design", "linearize", "magnet-table"];
    for command in commands {
        for flag in ["--help", "-h"] {
            let (code, stdout, stderr) = maglev(&[command, flag]);
            assert_eq!(code, 0, "{command} {flag}: {stderr}");
            assert!(stdout.contains("Usage: maglev"), "{command}: {stdout}");
            assert!(
                stdout.contains(&format!("Example:\n  maglev {command} "))
                    || stdout.contains(&format!("Examples:\n  maglev {command} ")),
                "{command}: {stdout}"
            );
        }
    }
    let (code, stdout, _) = maglev(&["--help"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("Exit codes:") && stdout.contains("2  usage"), "{stdout}");
    let (code, stdout, _) = maglev(&["help", "run"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("<SCENARIO>"), "{stdout}");
}

#[test]
fn version_is_the_packages() {
    for args in [&["--version"][..], &["-V"], &["run", "--version"]] {
        let (code, stdout, stderr) = maglev(args);
        assert_eq!(code, 0, "{args:?}: {stderr}");
        // `maglev 0.1.0`, or `maglev-run 0.1.0` after a command.
        let (name, version) = stdout.trim().split_once(' ').unwrap();
        assert!(name.starts_with("maglev"), "{args:?}: {stdout}");
        assert_eq!(version, env!("CARGO_PKG_VERSION"), "{args:?}");
    }
}

#[test]
fn usage_errors_exit_2_and_say_what_is_wrong() {
    let cases: [(&[&str], &str); 7] = [
        (&[], "Usage: maglev <COMMAND>"),
        (&["rnn"], "unrecognized subcommand 'rnn'"),
        (&["runn", "x.json"], "a similar subcommand exists: 'run'"),
        (&["desing", "x.json"], "a similar subcommand exists: 'design'"),
        (&["run"], "<SCENARIO>"),
        (&["run", "x.json", "--outt", "d"], "similar argument exists: '--out'"),
        (
            &["dynamics", "--geometry", "g.json", "--state", "s.json", "--engine", "fast"],
            "possible values: generated, tape, compiled, reference",
        ),
    ];
    for (args, says) in cases {
        let (code, stdout, stderr) = maglev(args);
        assert_eq!(code, 2, "{args:?}: {stdout}{stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    // An unknown flag at the end is an unknown flag, not a flag that "needs a value".
    let (code, _, stderr) = maglev(&["design", "x.json", "--bogus"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("unexpected argument '--bogus'"), "{stderr}");
}

/// A 10 ms scenario of the conveyor with the analytic electromagnet, written into `dir`.
fn short_scenario(dir: &std::path::Path, figures: &str) -> PathBuf {
    let scenario = dir.join("short.json");
    let geometry = root().join("geometry/conveyor.json");
    std::fs::write(
        &scenario,
        format!(
            r#"{{ "geometry": {}, "magnet": {{ "model": "electromagnet" }},
                 "guideway": {{ "entry_length": 10.0 }},
                 "start": {{ "position": [-5.0, 2.5], "levitating": true }}, "duration": 0.01,
                 "figures": "{figures}" }}"#,
            serde_json::json!(geometry.to_str().unwrap())
        ),
    )
    .unwrap();
    scenario
}

#[test]
fn out_takes_an_equals_sign_and_results_land_there() {
    let dir = temp_dir("equals");
    let scenario = short_scenario(&dir, "none");
    let out = dir.join("results");
    let arg = format!("--out={}", out.display());
    let (code, _, stderr) = maglev(&["run", scenario.to_str().unwrap(), &arg, "--quiet"]);
    assert_eq!(code, 0, "{stderr}");
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(csv.starts_with("time,x,y,z,"), "{csv}");
    assert!(out.join("summary.json").is_file());
}

#[test]
fn an_out_that_cannot_be_written_fails_before_the_simulation_and_names_it() {
    let dir = temp_dir("blocked");
    let scenario = short_scenario(&dir, "none");
    let file = dir.join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    for out in [file.join("results"), file.clone()] {
        let (code, stdout, stderr) =
            maglev(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(code, 1, "{}: {stderr}", out.display());
        assert!(stderr.contains(&file.display().to_string()), "{stderr}");
        assert!(!stdout.contains("simulated"), "{stdout}");
    }
}

#[test]
fn a_second_run_replaces_the_first_whole_and_never_mixes_with_a_running_one() {
    let dir = temp_dir("replace");
    let out = dir.join("results");
    let figures = short_scenario(&dir, "straight_ride");
    let (code, _, stderr) =
        maglev(&["run", figures.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(out.join("air_gaps.svg").is_file());
    assert!(!out.join("rail_deflection.svg").exists(), "rigid rails do not deflect");
    // The same DIR again, now without figures: the first run's figures are gone.
    let plain = short_scenario(&dir, "none");
    let (code, _, stderr) =
        maglev(&["run", plain.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{stderr}");
    let mut left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["summary.json", "timeseries.csv"]);
    // Nothing of the staging or the lock is left beside it.
    let beside: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert_eq!(beside, Vec::<String>::new());
    // A run holding the lock: a second one refuses and leaves the results alone.
    let lock = dir.join(".results.lock");
    std::fs::write(&lock, "").unwrap();
    let (code, _, stderr) =
        maglev(&["run", figures.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("another run") && stderr.contains(".results.lock"), "{stderr}");
    assert!(!out.join("air_gaps.svg").exists());
    std::fs::remove_file(&lock).unwrap();
}

#[cfg(unix)]
#[test]
fn sigint_stops_a_run_and_keeps_complete_rows_and_an_interrupted_summary() {
    let dir = temp_dir("sigint");
    // A long ride (some seconds of computing), recorded at 100 Hz.
    let mut s = straight_ride_json();
    s["duration"] = serde_json::json!(3000.0);
    s["output_rate"] = serde_json::json!(100.0);
    s["figures"] = serde_json::json!("none");
    let long = dir.join("long.json");
    std::fs::write(&long, s.to_string()).unwrap();
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_maglev"))
        .args(["run", long.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("interrupted at t = "), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let reached = summary["interrupted_at"].as_f64().unwrap();
    assert!(reached > 0.0 && reached < 3000.0, "{reached}");
    // Every row complete: as many fields as the header, all numbers; the last at the time
    // reached.
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let width = lines.next().unwrap().split(',').count();
    let mut last = f64::NAN;
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), width, "{line}");
        assert!(fields.iter().all(|f| f.parse::<f64>().is_ok()), "{line}");
        last = fields[0].parse().unwrap();
    }
    assert_eq!(last, reached);
}

#[cfg(unix)]
#[test]
fn a_path_that_is_not_utf8_is_a_failure_not_a_panic() {
    use std::os::unix::ffi::OsStrExt;
    let dir = temp_dir("not-utf8");
    let name = dir.join(OsStr::from_bytes(b"sc\xffenario.json"));
    for args in [
        vec![OsStr::new("run"), name.as_os_str()],
        vec![OsStr::new("design"), name.as_os_str()],
        vec![
            OsStr::new("dynamics"),
            OsStr::new("--geometry"),
            name.as_os_str(),
            OsStr::new("--state"),
            name.as_os_str(),
        ],
    ] {
        let (code, _, stderr) = maglev(&args);
        assert_eq!(code, 1, "{args:?}: {stderr}");
        assert!(stderr.contains("enario.json") && stderr.contains("cannot read"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn magnet_table_without_out_prints_the_json_it_would_write() {
    let (code, stdout, stderr) = maglev(&["magnet-table"]);
    assert_eq!(code, 0, "{stderr}");
    let printed: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(printed["format"], "maglev-magnet-table");
    // The same table as --out writes, and nothing written into the working directory.
    let dir = temp_dir("table");
    let file = dir.join("t.json");
    let (code, _, stderr) = maglev(&["magnet-table", "--out", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(printed, written);
}

/// A CSV table carries its coil: `magnet-table --out t.csv` writes turns and resistance into it
/// and a scenario using it simulates that coil, not the default one; a CSV grid without them is
/// refused unless the scenario gives them.
#[test]
fn a_csv_table_carries_its_coils_turns_and_resistance() {
    let dir = temp_dir("csv-coil");
    let circuit = dir.join("circuit.json");
    std::fs::write(&circuit, r#"{ "turns": 500, "resistance": 5.0 }"#).unwrap();
    let table = dir.join("t.csv");
    let (code, _, stderr) = maglev(&[
        "magnet-table",
        "--circuit",
        circuit.to_str().unwrap(),
        "--out",
        table.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let scenario_with = |magnet: serde_json::Value| {
        let mut s = straight_ride_json();
        s["magnet"] = magnet;
        let file = dir.join("scenario.json");
        std::fs::write(&file, s.to_string()).unwrap();
        file
    };
    // The design's operating point: current linkage = N i, so N is their ratio.
    let turns_used = |scenario: &PathBuf| {
        let (code, stdout, stderr) = maglev(&["design", scenario.to_str().unwrap(), "--json"]);
        assert_eq!(code, 0, "{stderr}");
        let d: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        let op = &d["operating_point"];
        op["current_linkage"].as_f64().unwrap() / op["current"].as_f64().unwrap()
    };
    let csv = serde_json::json!({ "model": "hybrid", "table": table });
    assert!((turns_used(&scenario_with(csv.clone())) - 500.0).abs() < 1e-9);
    // The scenario's value wins over the file's.
    let mut overridden = csv.clone();
    overridden["turns"] = serde_json::json!(450.0);
    assert!((turns_used(&scenario_with(overridden)) - 450.0).abs() < 1e-9);
    // Without the comment lines and without the scenario's values: refused, naming the file.
    let bare = dir.join("bare.csv");
    let text = std::fs::read_to_string(&table).unwrap();
    let grid: String =
        text.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    std::fs::write(&bare, grid).unwrap();
    let scenario = scenario_with(serde_json::json!({ "model": "hybrid", "table": bare }));
    let (code, _, stderr) = maglev(&["design", scenario.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("`magnet.table`") && stderr.contains("turns and resistance"),
        "{stderr}"
    );
    assert!(stderr.contains("bare.csv"), "{stderr}");
    let given =
        serde_json::json!({ "model": "hybrid", "table": bare, "turns": 500, "resistance": 5.0 });
    assert!((turns_used(&scenario_with(given)) - 500.0).abs() < 1e-9);
    // Coil fields next to a JSON table are an error: that table carries its own.
    let json_table = root().join("geometry/hybrid-magnet.json");
    let scenario =
        scenario_with(serde_json::json!({ "model": "hybrid", "table": json_table, "turns": 500 }));
    let (code, _, stderr) = maglev(&["design", scenario.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("`magnet.turns`") && stderr.contains("only for a CSV table"),
        "{stderr}"
    );
}

/// Which engine ran, and why, on the terminal and in summary.json: a geometry the program has
/// no code for is compiled to machine code when the run starts, and says so.
#[test]
fn a_run_says_which_engine_ran_and_why() {
    let dir = temp_dir("engine-said");
    let scenario = short_scenario(&dir, "none");
    let out = dir.join("conveyor");
    let (code, stdout, stderr) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("on the generated engine: code generated for the geometry `conveyor`"));
    // The same vehicle under a name of its own: no code for it in this program.
    let mut geometry: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("geometry/conveyor.json")).unwrap(),
    )
    .unwrap();
    geometry["name"] = "my-vehicle".into();
    let own = dir.join("my-vehicle.json");
    std::fs::write(&own, geometry.to_string()).unwrap();
    let mut s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scenario).unwrap()).unwrap();
    s["geometry"] = own.to_str().unwrap().into();
    std::fs::write(&scenario, s.to_string()).unwrap();
    let out = dir.join("own");
    let (code, stdout, stderr) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("on the compiled engine: no code was generated"), "{stdout}");
    assert!(stdout.contains("`my-vehicle`"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["engine"], "compiled");
    let reason = summary["engine_reason"].as_str().unwrap();
    assert!(
        reason.contains("no code was generated") && reason.contains("machine code"),
        "{reason}"
    );
    // Compiled at run time from the same derivation, the vehicle rides exactly as the code
    // generated at build time makes it ride.
    let series = |run: &str| std::fs::read_to_string(dir.join(run).join("timeseries.csv")).unwrap();
    assert_eq!(series("own"), series("conveyor"), "the compiled run differs from the generated");
    // Asked for, the tape engine still interprets.
    s["engine"] = "tape".into();
    std::fs::write(&scenario, s.to_string()).unwrap();
    let out = dir.join("tape");
    let (code, stdout, stderr) =
        maglev(&["run", scenario.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("on the tape engine: the scenario's `engine` asks for it"), "{stdout}");
}
