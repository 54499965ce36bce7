//! The program's boundary (issue 11): hostile input for every input file, the command line,
//! signals and concurrent runs, run against the real binary.
//!
//! Every case runs `maglev` with a timeout (a hang is a failure) and checks: the exit code as
//! documented (0 success, 1 failure, 2 usage, 3 limit violated); no "panicked",
//! "RUST_BACKTRACE", "overflow" or "NaN" in anything it prints; a failure reported on one line
//! of stderr that names the file and, for a JSON input, `FILE:LINE:COL: field `PATH``; and for
//! `maglev run` the results directory: complete (a header and whole rows of finite numbers,
//! a summary) where a run wrote one, absent after a refusal (nothing beside it either: no
//! staging directory, no lock), an earlier one untouched.
//!
//! The cases are tables, one per kind of input; each table runs on a few threads and reports
//! every failing case at once.

mod common;

use std::ffi::{OsStr, OsString};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use common::{root, temp_dir};

/// A case that has not ended after this long hangs.
const TIMEOUT: Duration = Duration::from_secs(20);

/// Words that must never appear in anything the program prints.
const FORBIDDEN: [&str; 4] = ["panicked", "RUST_BACKTRACE", "overflow", "NaN"];

// ---------------------------------------------------------------------------------------------
// Running the binary

/// What a process left: exit code (None if a signal ended it), stdout, stderr.
struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn maglev_command<S: AsRef<OsStr>>(args: &[S]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_maglev"));
    command.args(args).stdin(Stdio::null());
    command
}

/// Waits for `child` (its stdout and stderr piped, if at all) for at most [`TIMEOUT`]; a child
/// that is still running then is killed and reported as a hang.
fn finish(mut child: Child) -> Result<Outcome, String> {
    let drain = |pipe: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut pipe) = pipe {
                let _ = pipe.read_to_end(&mut bytes);
            }
            String::from_utf8_lossy(&bytes).into_owned()
        })
    };
    let stdout = drain(child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let stderr = drain(child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let started = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if started.elapsed() < TIMEOUT => std::thread::sleep(Duration::from_millis(5)),
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("no answer within {} s (a hang)", TIMEOUT.as_secs()));
            }
            Err(e) => return Err(format!("cannot wait for the process: {e}")),
        }
    };
    Ok(Outcome {
        code: status.code(),
        stdout: stdout.join().unwrap_or_default(),
        stderr: stderr.join().unwrap_or_default(),
    })
}

/// Runs `maglev ARGS` with a timeout.
fn run_maglev<S: AsRef<OsStr>>(args: &[S]) -> Result<Outcome, String> {
    let child = maglev_command(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start maglev: {e}"))?;
    finish(child)
}

// ---------------------------------------------------------------------------------------------
// Cases

/// The documented exit codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Exit {
    Success = 0,
    Failure = 1,
    Usage = 2,
    Violations = 3,
}

/// What a case's `--out` directory must look like afterwards.
#[derive(Debug, Clone)]
enum OutDir {
    /// Not checked (the command writes none).
    None,
    /// Complete results if the run wrote any (exit 0, 3, or 1 with `results`), else absent.
    Expected(PathBuf),
    /// An earlier directory that the case must leave as it was: (path, its files).
    Unchanged(PathBuf, Vec<(String, Vec<u8>)>),
}

/// Where a file's stdout or stderr goes instead of the test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sink {
    Piped,
    DevFull,
}

#[derive(Debug, Clone)]
struct Case {
    name: String,
    args: Vec<OsString>,
    exit: Exit,
    /// Words stderr must contain.
    says: Vec<String>,
    /// `(file, field)`: stderr places the error as `FILE:LINE:COL: field `FIELD`` (field
    /// `None`: `FILE:LINE:COL: ` without one).
    at: Option<(String, Option<String>)>,
    out: OutDir,
    /// A run that fails after simulating (it stopped early): its results are written.
    results: bool,
    /// Stdout must be a JSON document.
    json_stdout: bool,
    /// Any documented outcome will do (0, 1 or 3), with the checks that go with it: for
    /// extreme values whose fate is not the point, only that it is met properly.
    any_outcome: bool,
    stdout: Sink,
    stderr: Sink,
}

impl Case {
    fn new<S: AsRef<OsStr>>(name: impl Into<String>, args: &[S]) -> Case {
        Case {
            name: name.into(),
            args: args.iter().map(|a| a.as_ref().to_os_string()).collect(),
            exit: Exit::Success,
            says: Vec::new(),
            at: None,
            out: OutDir::None,
            results: false,
            json_stdout: false,
            any_outcome: false,
            stdout: Sink::Piped,
            stderr: Sink::Piped,
        }
    }

    fn ok(mut self) -> Case {
        self.exit = Exit::Success;
        self
    }

    /// Exit 1, stderr containing every one of `words`.
    fn fails(mut self, words: &[&str]) -> Case {
        self.exit = Exit::Failure;
        self.says.extend(words.iter().map(|w| w.to_string()));
        self
    }

    fn usage(mut self, words: &[&str]) -> Case {
        self.exit = Exit::Usage;
        self.says.extend(words.iter().map(|w| w.to_string()));
        self
    }

    fn violations(mut self, words: &[&str]) -> Case {
        self.exit = Exit::Violations;
        self.says.extend(words.iter().map(|w| w.to_string()));
        self
    }

    /// The error is placed at `field` of `file` (line and column).
    fn at(mut self, file: &Path, field: &str) -> Case {
        self.at = Some((file.display().to_string(), Some(field.to_string())));
        self
    }

    /// The error is placed at a line and column of `file`, without a field.
    fn at_line(mut self, file: &Path) -> Case {
        self.at = Some((file.display().to_string(), None));
        self
    }

    fn out(mut self, dir: &Path) -> Case {
        self.out = OutDir::Expected(dir.to_path_buf());
        self
    }

    fn results(mut self) -> Case {
        self.results = true;
        self
    }

    fn any_outcome(mut self) -> Case {
        self.any_outcome = true;
        self
    }

    fn json(mut self) -> Case {
        self.json_stdout = true;
        self
    }
}

/// The sorted files of a directory with their contents.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    (name, std::fs::read(e.path()).unwrap_or_default())
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// `FILE:LINE:COL: ` (and `field `FIELD``) somewhere in `text`.
fn placed(text: &str, file: &str, field: Option<&str>) -> bool {
    let number = |s: &str| -> Option<usize> {
        let n = s.chars().take_while(char::is_ascii_digit).count();
        (n > 0).then_some(n)
    };
    text.match_indices(&format!("{file}:")).any(|(i, m)| {
        let rest = &text[i + m.len()..];
        let Some(n) = number(rest) else { return false };
        let Some(rest) = rest[n..].strip_prefix(':') else { return false };
        let Some(n) = number(rest) else { return false };
        let Some(rest) = rest[n..].strip_prefix(": ") else { return false };
        match field {
            Some(field) => rest.starts_with(&format!("field `{field}`: ")),
            None => true,
        }
    })
}

/// The entries beside `dir` that a run leaves only while it runs (`.NAME.lock`,
/// `.NAME.partial-PID`, `.NAME.old-PID`).
fn leftovers(dir: &Path) -> Vec<String> {
    let Some(name) = dir.file_name() else { return Vec::new() };
    let prefix = format!(".{}.", name.to_string_lossy());
    let parent = dir.parent().unwrap_or(Path::new("."));
    std::fs::read_dir(parent)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// Problems with a results directory that should be complete.
fn incomplete(dir: &Path) -> Option<String> {
    let summary = std::fs::read_to_string(dir.join("summary.json"));
    let Ok(summary) = summary else { return Some("no summary.json".into()) };
    let summary: Value = match serde_json::from_str(&summary) {
        Ok(v) => v,
        Err(e) => return Some(format!("summary.json is not JSON: {e}")),
    };
    if !summary["status"].is_string() {
        return Some("summary.json has no status".into());
    }
    let Ok(csv) = std::fs::read_to_string(dir.join("timeseries.csv")) else {
        return Some("no timeseries.csv".into());
    };
    let mut lines = csv.lines();
    let Some(header) = lines.next() else { return Some("timeseries.csv is empty".into()) };
    let width = header.split(',').count();
    if !header.starts_with("time,") {
        return Some(format!("timeseries.csv header: {header:.80}"));
    }
    for (k, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != width {
            return Some(format!("row {k} has {} fields, the header {width}", fields.len()));
        }
        if let Some(f) = fields.iter().find(|f| !f.parse::<f64>().is_ok_and(f64::is_finite)) {
            return Some(format!("row {k} holds `{f}`, not a finite number"));
        }
    }
    None
}

/// Runs a case and lists what is wrong with its outcome.
fn check(case: &Case) -> Vec<String> {
    let mut problems = Vec::new();
    if let OutDir::Unchanged(dir, before) = &case.out {
        // Taken just before the run, in case an earlier case of the table changed it.
        if &snapshot(dir) != before {
            problems.push("the earlier results changed before the case ran".into());
        }
    }
    let sink = |s: Sink| match s {
        Sink::Piped => Ok(Stdio::piped()),
        Sink::DevFull => std::fs::OpenOptions::new().write(true).open("/dev/full").map(Stdio::from),
    };
    let (Ok(stdout), Ok(stderr)) = (sink(case.stdout), sink(case.stderr)) else {
        return vec!["cannot open /dev/full".into()];
    };
    let spawned = maglev_command(&case.args).stdout(stdout).stderr(stderr).spawn();
    let outcome = match spawned.map_err(|e| e.to_string()).and_then(finish) {
        Ok(o) => o,
        Err(e) => return vec![e],
    };
    let Outcome { code, stdout, stderr } = &outcome;
    let mut case = case.clone();
    if case.any_outcome {
        match code {
            Some(0) => case.exit = Exit::Success,
            Some(3) => case.exit = Exit::Violations,
            // A run that stopped early wrote its results; a refused one wrote none.
            _ => {
                case.exit = Exit::Failure;
                case.results = matches!(&case.out, OutDir::Expected(d) if d.exists());
            }
        }
    }
    let case = &case;
    if *code != Some(case.exit as i32) {
        problems.push(format!("exit code {code:?}, expected {}", case.exit as i32));
    }
    for word in FORBIDDEN {
        if stdout.contains(word) || stderr.contains(word) {
            problems.push(format!("printed `{word}`"));
        }
    }
    for word in &case.says {
        if !stderr.contains(word.as_str()) {
            problems.push(format!("stderr does not say `{word}`"));
        }
    }
    let lines: Vec<&str> = stderr.lines().collect();
    if case.stderr == Sink::Piped {
        match case.exit {
            Exit::Failure if lines.len() != 1 || !lines[0].starts_with("maglev: ") => {
                problems.push("a failure is not one line `maglev: ...` on stderr".into())
            }
            Exit::Violations if lines.iter().any(|l| !l.starts_with("maglev: ")) => {
                problems.push("stderr has lines not starting with `maglev: `".into())
            }
            // clap's: `error: ...`, or the usage itself for `maglev` alone.
            Exit::Usage if !(stderr.starts_with("error: ") || stderr.contains("Usage: maglev")) => {
                problems.push("a usage error says neither `error: ` nor the usage".into())
            }
            _ => {}
        }
    }
    if let Some((file, field)) = &case.at {
        if !placed(stderr, file, field.as_deref()) {
            let field = field.as_deref().map_or(String::new(), |f| format!(" field `{f}`"));
            problems.push(format!("stderr does not place the error at `{file}:LINE:COL:`{field}"));
        }
    }
    if case.json_stdout && serde_json::from_str::<Value>(stdout).is_err() {
        problems.push("stdout is not JSON".into());
    }
    match &case.out {
        OutDir::None => {}
        OutDir::Expected(dir) => {
            let wrote = matches!(case.exit, Exit::Success | Exit::Violations) || case.results;
            if wrote {
                if let Some(why) = incomplete(dir) {
                    problems.push(format!("results in {}: {why}", dir.display()));
                }
            } else if dir.exists() {
                problems.push(format!("a refused run left {}", dir.display()));
            }
            let left = leftovers(dir);
            if !left.is_empty() {
                problems.push(format!("left beside the results: {left:?}"));
            }
        }
        OutDir::Unchanged(dir, before) => {
            if &snapshot(dir) != before {
                problems.push(format!("{} was changed", dir.display()));
            }
            let left = leftovers(dir);
            if !left.is_empty() {
                problems.push(format!("left beside the results: {left:?}"));
            }
        }
    }
    if !problems.is_empty() {
        let show = |s: &str| s.chars().take(600).collect::<String>();
        problems.push(format!("stderr: {}", show(stderr)));
        if !stdout.is_empty() && case.exit != Exit::Success {
            problems.push(format!("stdout: {}", show(stdout)));
        }
    }
    problems
}

/// Runs every case on a few threads; fails with every failing case and what is wrong with it.
fn run_all(table: &str, cases: Vec<Case>, at_least: usize) {
    assert!(cases.len() >= at_least, "{table}: only {} cases", cases.len());
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..3 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(case) = cases.get(i) else { break };
                let problems = check(case);
                if !problems.is_empty() {
                    let args: Vec<String> =
                        case.args.iter().map(|a| a.to_string_lossy().into_owned()).collect();
                    failures.lock().unwrap().push(format!(
                        "case `{}` (maglev {}):\n    {}",
                        case.name,
                        args.join(" "),
                        problems.join("\n    ")
                    ));
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{table}: {} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    println!("{table}: {} cases", cases.len());
}

// ---------------------------------------------------------------------------------------------
// Input files

fn write(path: &Path, bytes: impl AsRef<[u8]>) -> PathBuf {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(path, bytes).unwrap();
    path.to_path_buf()
}

fn conveyor() -> PathBuf {
    root().join("geometry/conveyor.json")
}

/// A 10 ms run of the conveyor with the analytic electromagnet, levitating from the start,
/// no figures: the base that each scenario case breaks in one place.
fn short_scenario() -> Value {
    json!({
        "geometry": conveyor(),
        "magnet": { "model": "electromagnet" },
        "guideway": { "entry_length": 10.0 },
        "start": { "position": [-5.0, 2.5], "levitating": true },
        "duration": 0.01,
        "figures": "none"
    })
}

/// A directory of scenario cases: each case gets `NAME/s.json` and runs into `NAME/out`.
struct Scenarios {
    dir: common::Scratch,
    cases: Vec<Case>,
}

impl Scenarios {
    fn new(name: &str) -> Scenarios {
        Scenarios { dir: temp_dir(name), cases: Vec::new() }
    }

    /// The scenario file of case `name` with `text`, and the case running it.
    fn text(&self, name: &str, text: impl AsRef<[u8]>) -> (PathBuf, Case) {
        let scenario = write(&self.dir.join(name).join("s.json"), text);
        let out = self.dir.join(name).join("out");
        let args = [OsStr::new("run"), scenario.as_os_str(), OsStr::new("--out"), out.as_os_str()];
        let mut args: Vec<&OsStr> = args.to_vec();
        args.push(OsStr::new("--quiet"));
        (scenario.clone(), Case::new(name, &args).out(&out))
    }

    /// The short scenario edited by `edit`.
    fn edited(&self, name: &str, edit: impl FnOnce(&mut Value)) -> (PathBuf, Case) {
        let mut s = short_scenario();
        edit(&mut s);
        self.text(name, serde_json::to_string_pretty(&s).unwrap())
    }

    /// A case refused at `field` of the scenario, with `words` in the message.
    fn refused(&mut self, name: &str, field: &str, words: &[&str], edit: impl FnOnce(&mut Value)) {
        let (file, case) = self.edited(name, edit);
        self.cases.push(case.fails(words).at(&file, field));
    }

    /// A case that fails without a field to blame (the design, a stopped run).
    fn failing(&mut self, name: &str, words: &[&str], edit: impl FnOnce(&mut Value)) {
        let (_, case) = self.edited(name, edit);
        self.cases.push(case.fails(words));
    }

    /// A case whose run stops early: exit 1, results written.
    fn stopped(&mut self, name: &str, words: &[&str], edit: impl FnOnce(&mut Value)) {
        let (_, case) = self.edited(name, edit);
        self.cases.push(case.fails(words).results());
    }

    fn fine(&mut self, name: &str, edit: impl FnOnce(&mut Value)) {
        let (_, case) = self.edited(name, edit);
        self.cases.push(case.ok());
    }
}

#[test]
fn hostile_scenarios() {
    let mut t = Scenarios::new("scenarios");
    let table = root().join("geometry/hybrid-magnet.json");
    t.fine("base", |_| {});
    // Top-level fields.
    t.refused("duration-zero", "duration", &["must be positive, found 0"], |s| {
        s["duration"] = json!(0)
    });
    t.refused("duration-negative", "duration", &["must be positive"], |s| {
        s["duration"] = json!(-1)
    });
    t.refused("duration-huge", "duration", &["limit of 1e9"], |s| s["duration"] = json!(1e300));
    t.refused("duration-rows", "duration", &["lower `output_rate`"], |s| {
        s["duration"] = json!(100800)
    });
    t.refused("duration-string", "duration", &["expected a number, found a string"], |s| {
        s["duration"] = json!("1")
    });
    t.refused("duration-missing", "duration", &["missing required field"], |s| {
        s.as_object_mut().unwrap().remove("duration");
    });
    t.refused("geometry-missing", "geometry", &["missing required field"], |s| {
        s.as_object_mut().unwrap().remove("geometry");
    });
    t.refused("output-rate-zero", "output_rate", &["must be positive"], |s| {
        s["output_rate"] = json!(0)
    });
    t.refused("output-rate-3000", "output_rate", &["does not divide"], |s| {
        s["output_rate"] = json!(3000)
    });
    t.refused("seed-negative", "seed", &["non-negative integer"], |s| s["seed"] = json!(-1));
    t.refused("seed-fraction", "seed", &["non-negative integer"], |s| s["seed"] = json!(1.5));
    t.refused("gravity-zero", "gravity", &["must be positive"], |s| s["gravity"] = json!(0));
    t.failing("gravity-huge", &["controller design", "no operating point"], |s| {
        s["gravity"] = json!(1e300)
    });
    t.refused("engine-unknown", "engine", &["unknown value `fast`"], |s| {
        s["engine"] = json!("fast")
    });
    t.fine("engine-tape", |s| s["engine"] = json!("tape"));
    t.fine("engine-reference", |s| s["engine"] = json!("reference"));
    t.refused("figures-unknown", "figures", &["unknown value `all`"], |s| {
        s["figures"] = json!("all")
    });
    t.fine("figures-straight-ride", |s| s["figures"] = json!("straight_ride"));
    t.fine("figures-curve-ride", |s| s["figures"] = json!("curve_ride"));
    t.refused("unknown-field", "durration", &["did you mean `duration`?"], |s| {
        s["durration"] = json!(2)
    });
    t.fine("description-a-megabyte", |s| s["description"] = json!("x".repeat(1 << 20)));
    t.refused("description-number", "description", &["expected a string"], |s| {
        s["description"] = json!(5)
    });
    let (file, case) = t.edited("long-unknown-key", |s| s["k".repeat(100_000)] = json!(1));
    t.cases.push(case.fails(&["unknown field", "(100000 characters)"]).at_line(&file));
    // The geometry file it names.
    t.refused("geometry-empty-path", "geometry", &["must name a file"], |s| {
        s["geometry"] = json!("")
    });
    t.refused("geometry-directory", "geometry", &["directory"], |s| {
        s["geometry"] = json!(root().join("geometry"))
    });
    t.refused("geometry-device", "geometry", &["not a regular file"], |s| {
        s["geometry"] = json!("/dev/zero")
    });
    t.refused("geometry-missing-file", "geometry", &["No such file"], |s| {
        s["geometry"] = json!("nope.json")
    });
    t.refused("geometry-number", "geometry", &["expected a string"], |s| s["geometry"] = json!(5));
    // The magnet.
    t.refused("magnet-model", "magnet.model", &["unknown value `superconductor`"], |s| {
        s["magnet"] = json!({ "model": "superconductor" })
    });
    t.refused("electromagnet-pole-width", "magnet.pole_width", &["must be positive"], |s| {
        s["magnet"] = json!({ "model": "electromagnet", "pole_width": 0 })
    });
    t.failing("electromagnet-turns-tiny", &["controller design", "not finite numbers"], |s| {
        s["magnet"] = json!({ "model": "electromagnet", "turns": 1e-300 })
    });
    t.failing("electromagnet-resistance-huge", &["controller design"], |s| {
        s["magnet"] = json!({ "model": "electromagnet", "resistance": 1e300 })
    });
    t.refused("electromagnet-table", "magnet.table", &["unknown field `table`"], |s| {
        s["magnet"] = json!({ "model": "electromagnet", "table": "x.json" })
    });
    t.refused("electromagnet-turns-string", "magnet.turns", &["expected a number"], |s| {
        s["magnet"] = json!({ "model": "electromagnet", "turns": "600" })
    });
    t.fine("hybrid-default", |s| s["magnet"] = json!({ "model": "hybrid" }));
    t.fine("hybrid-table", |s| s["magnet"] = json!({ "model": "hybrid", "table": table }));
    t.fine("hybrid-circuit-grid", |s| {
        s["magnet"] = json!({ "model": "hybrid", "circuit": { "turns": 600 }, "grid": {
            "theta_min": -4000, "theta_max": 6000, "theta_step": 500,
            "delta_min": 0.0005, "delta_max": 0.006, "delta_step": 0.0005 } })
    });
    t.refused("grid-step-tiny", "magnet.grid", &["more than a grid"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "grid": { "theta_step": 1e-300 } })
    });
    t.refused("grid-span-beyond-doubles", "magnet.grid", &["too many intervals"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "grid": {
            "theta_min": -1e308, "theta_max": 1e308, "theta_step": 1e307 } })
    });
    t.refused("grid-step-negative", "magnet.grid", &["step > 0"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "grid": { "theta_step": -100 } })
    });
    t.refused("grid-million-nodes", "magnet.grid", &["more than"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "grid": {
            "delta_min": 0.0005, "delta_max": 0.006, "delta_step": 1e-9 } })
    });
    t.refused("circuit-remanence-huge", "magnet", &["not finite"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "circuit": { "remanence": 1e300 } })
    });
    t.refused("circuit-turns-zero", "magnet.circuit.turns", &["must be positive"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "circuit": { "turns": 0 } })
    });
    t.refused(
        "circuit-permeability",
        "magnet.circuit.initial_permeability",
        &["greater than 1"],
        |s| s["magnet"] = json!({ "model": "hybrid", "circuit": { "initial_permeability": 1 } }),
    );
    t.refused("circuit-typo", "magnet.circuit.remanance", &["did you mean `remanence`?"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "circuit": { "remanance": 1.2 } })
    });
    t.refused("table-and-circuit", "magnet", &["not both"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "table": table, "circuit": {} })
    });
    t.refused("table-missing", "magnet.table", &["cannot read", "No such file"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "table": "nope.json" })
    });
    t.refused("coil-beside-json-table", "magnet.turns", &["only for a CSV table"], |s| {
        s["magnet"] = json!({ "model": "hybrid", "table": table, "turns": 500 })
    });
    // The controller.
    t.refused("set-point-beyond-stops", "controller.set_point", &["between the stops"], |s| {
        s["controller"] = json!({ "set_point": 0.01 })
    });
    t.refused("set-point-zero", "controller.set_point", &["must be positive"], |s| {
        s["controller"] = json!({ "set_point": 0 })
    });
    t.refused("poles-none", "controller.poles", &["expected 4 poles", "found 0"], |s| {
        s["controller"] = json!({ "poles": [] })
    });
    t.refused("poles-five", "controller.poles", &["expected 4 poles", "found 5"], |s| {
        s["controller"] = json!({ "poles": [-1, -2, -3, -4, -5] })
    });
    t.refused("pole-right-half-plane", "controller.poles[3]", &["left half-plane"], |s| {
        s["controller"] = json!({ "poles": [-60, -120, -150, 250] })
    });
    t.refused("pole-without-conjugate", "controller.poles", &["no conjugate partner"], |s| {
        s["controller"] = json!({ "poles": [-60, -120, [-150, 10], [-150, 11]] })
    });
    t.refused("pole-too-fast", "controller.poles[3]", &["sampled at 5000 Hz"], |s| {
        s["controller"] = json!({ "poles": [-60, -120, -150, -1e300] })
    });
    t.refused("pole-three-numbers", "controller.poles[2]", &["[re, im]"], |s| {
        s["controller"] = json!({ "poles": [-60, -120, [-150, 10, 3], -4] })
    });
    t.failing("pole-tiny", &["controller design", "not controllable"], |s| {
        s["controller"] = json!({ "poles": [-1e-300, -120, -150, -250] })
    });
    // The integrator's pole at 1e-300 rad/s: the sampled loop cannot be made stable.
    t.failing("integral-time-huge", &["sampled loop unstable"], |s| {
        s["controller"] = json!({ "integral_time": 1e300 })
    });
    t.refused("integral-time-zero", "controller.integral_time", &["must be positive"], |s| {
        s["controller"] = json!({ "integral_time": 0 })
    });
    t.refused("sample-rate-tiny", "controller.poles[0]", &["sampled at 1e-300 Hz"], |s| {
        s["controller"] = json!({ "sample_frequency": 1e-300 })
    });
    t.refused("sample-rate-huge", "duration", &["limit of 1e9"], |s| {
        s["controller"] = json!({ "sample_frequency": 1e12 })
    });
    t.refused("voltage-limit", "controller.voltage_limit", &["must be positive"], |s| {
        s["controller"] = json!({ "voltage_limit": -48 })
    });
    t.refused("gap-noise", "controller.gap_noise_rms", &["must not be negative"], |s| {
        s["controller"] = json!({ "gap_noise_rms": -1 })
    });
    t.refused("anti-windup-number", "controller.anti_windup", &["true or false"], |s| {
        s["controller"] = json!({ "anti_windup": 1 })
    });
    t.refused(
        "zero-power-band-below-stop",
        "controller.zero_power.min_set_point",
        &["between the stops"],
        |s| s["controller"] = json!({ "zero_power": { "enabled": true, "min_set_point": 1e-4 } }),
    );
    t.refused("zero-power-band-empty", "controller.zero_power", &["must be below"], |s| {
        s["controller"] =
            json!({ "zero_power": { "min_set_point": 0.003, "max_set_point": 0.002 } })
    });
    t.refused("zero-power-rate", "controller.zero_power.rate", &["must be positive"], |s| {
        s["controller"] = json!({ "zero_power": { "enabled": true, "rate": 0 } })
    });
    t.refused("zero-power-typo", "controller.zero_power.rat", &["did you mean `rate`?"], |s| {
        s["controller"] = json!({ "zero_power": { "rat": 1 } })
    });
    t.fine("zero-power-on", |s| s["controller"] = json!({ "zero_power": { "enabled": true } }));
    // The linear motor's normal force.
    t.refused("normal-force-law", "normal_force.law", &["unknown value `magic`"], |s| {
        s["normal_force"] = json!({ "law": "magic" })
    });
    t.refused("normal-force-slope", "normal_force.slope", &["must not be negative"], |s| {
        s["normal_force"] = json!({ "law": "linear", "slope": -1 })
    });
    t.refused("normal-force-gap", "normal_force.reference_gap", &["must be positive"], |s| {
        s["normal_force"] = json!({ "law": "inverse_square", "reference_gap": 0 })
    });
    t.failing("normal-force-slope-huge", &["controller design"], |s| {
        s["normal_force"] = json!({ "law": "linear", "slope": 1e300 })
    });
    t.fine("normal-force-off", |s| s["normal_force"] = json!({ "law": "off" }));
    // The stops.
    t.refused("stops-crossed", "stops", &["must be smaller than lower_gap"], |s| {
        s["stops"] = json!({ "upper_gap": 0.004, "lower_gap": 0.0015 })
    });
    t.refused("stops-upper-zero", "stops.upper_gap", &["must be positive"], |s| {
        s["stops"] = json!({ "upper_gap": 0 })
    });
    t.refused("stops-stiffness", "stops.stiffness", &["must be positive"], |s| {
        s["stops"] = json!({ "stiffness": -1 })
    });
    t.refused("stops-damping", "stops.damping", &["must not be negative"], |s| {
        s["stops"] = json!({ "damping": -1 })
    });
    t.refused("stops-typo", "stops.uper_gap", &["did you mean `upper_gap`?"], |s| {
        s["stops"] = json!({ "uper_gap": 0.001 })
    });
    // The guideway.
    t.refused("entry-negative", "guideway.entry_length", &["must not be negative"], |s| {
        s["guideway"] = json!({ "entry_length": -1 })
    });
    t.refused("entry-huge", "encoder.pitch", &["limit of 1e9"], |s| {
        s["guideway"] = json!({ "entry_length": 1e300 })
    });
    t.refused("radii-huge", "encoder.pitch", &["limit of 1e9"], |s| {
        s["guideway"] = json!({ "inner_radius": 1e300, "outer_radius": 2e300 })
    });
    t.refused("bend-angle", "guideway.bend_angle", &["[0, pi]"], |s| {
        s["guideway"] = json!({ "bend_angle": 4 })
    });
    t.refused("bend-angle-deg-huge", "guideway.bend_angle_deg", &["e298 rad"], |s| {
        s["guideway"] = json!({ "bend_angle_deg": 1e300 })
    });
    t.refused("bend-angle-twice", "guideway.bend_angle_deg", &["not both"], |s| {
        s["guideway"] = json!({ "bend_angle": 1, "bend_angle_deg": 90 })
    });
    t.refused("radii-crossed", "guideway.outer_radius", &["larger than inner_radius"], |s| {
        s["guideway"] = json!({ "entry_length": 10, "inner_radius": 3, "outer_radius": 2 })
    });
    let (_, case) = t.edited("no-entry", |s| s["guideway"] = json!({ "entry_length": 0 }));
    t.cases.push(case.violations(&["off_guideway", "broke 1 limit"]));
    // The encoder.
    t.refused("pitch-zero", "encoder.pitch", &["must be positive"], |s| {
        s["encoder"] = json!({ "pitch": 0 })
    });
    t.refused("pitch-tiny", "encoder.pitch", &["limit of 1e9"], |s| {
        s["encoder"] = json!({ "pitch": 1e-300, "piece_length": 5e-301 })
    });
    t.refused("piece-as-long-as-pitch", "encoder.piece_length", &["strictly between"], |s| {
        s["encoder"] = json!({ "pitch": 0.02, "piece_length": 0.02 })
    });
    t.refused("start-offset", "encoder.start_offset", &["found -1e300"], |s| {
        s["encoder"] = json!({ "start_offset": -1e300 })
    });
    // The start.
    t.refused("start-empty", "start.position", &["missing required field"], |s| {
        s["start"] = json!({})
    });
    t.refused("start-one-coordinate", "start.position", &["expected 2 elements"], |s| {
        s["start"] = json!({ "position": [-5] })
    });
    t.refused("start-three-coordinates", "start.position", &["too many elements"], |s| {
        s["start"] = json!({ "position": [-5, 2.5, 0] })
    });
    // A start that does not put the magnets over their rails has nothing to simulate.
    t.failing(
        "start-far-away",
        &["does not start over its rails", "farther from its rail than a 64-bit float holds"],
        |s| s["start"] = json!({ "position": [1e300, 2.5], "levitating": true }),
    );
    t.stopped("start-speed-huge", &["the state diverged"], |s| {
        s["start"] = json!({ "position": [-5, 2.5], "speed": 1e300, "levitating": true })
    });
    // Before the guideway the rails run on straight: a violation, not a refusal.
    let (_, case) = t.edited("start-off-guideway", |s| {
        s["start"] = json!({ "position": [-500, 2.5], "levitating": true })
    });
    t.cases.push(case.violations(&["off_guideway"]));
    t.failing("start-beside-the-rails", &["is 1 m beside its rail"], |s| {
        s["start"] = json!({ "position": [-5, 3.5], "levitating": true })
    });
    t.failing("start-turned", &["`start.yaw` 0.5", "beside its rail"], |s| {
        s["start"] = json!({ "position": [-5, 2.5], "yaw": 0.5 })
    });
    t.refused("start-levitating-string", "start.levitating", &["true or false"], |s| {
        s["start"]["levitating"] = json!("yes")
    });
    t.refused("start-load-negative", "start.load.mass", &["must not be negative"], |s| {
        s["start"]["load"] = json!({ "mass": -1, "position": [0, 0, 0] })
    });
    t.refused("start-load-inertia", "start.load.inertia", &["triangle inequality"], |s| {
        s["start"]["load"] = json!({ "mass": 1, "position": [0, 0, 0],
                                     "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 5]] })
    });
    t.failing("start-load-huge", &["controller design", "no operating point"], |s| {
        s["start"]["load"] = json!({ "mass": 1e300, "position": [0, 0, 0] })
    });
    // The timeline.
    let event = |e: Value| move |s: &mut Value| s["timeline"] = json!([e]);
    t.refused(
        "event-unknown",
        "timeline[0].event",
        &["unknown value `jump`"],
        event(json!({ "time": 0.005, "event": "jump" })),
    );
    t.refused(
        "event-typo",
        "timeline[0].event",
        &["did you mean `levitation_on`?"],
        event(json!({ "time": 0.005, "event": "levitaton_on" })),
    );
    t.refused("events-out-of-order", "timeline[1].time", &["time order"], |s| {
        s["timeline"] = json!([{ "time": 0.005, "event": "load_off" },
                               { "time": 0.002, "event": "load_off" }])
    });
    t.refused(
        "event-negative-time",
        "timeline[0].time",
        &["must not be negative"],
        event(json!({ "time": -1, "event": "levitation_on" })),
    );
    t.refused(
        "event-after-the-end",
        "timeline[0].time",
        &["after the end of the run"],
        event(json!({ "time": 0.02, "event": "levitation_on" })),
    );
    t.refused(
        "load-on-without-mass",
        "timeline[0].mass",
        &["missing required field"],
        event(json!({ "time": 0.005, "event": "load_on", "position": [0, 0, 0] })),
    );
    t.refused(
        "load-on-typo",
        "timeline[0].mas",
        &["did you mean `mass`?"],
        event(json!({ "time": 0.005, "event": "load_on", "mas": 1, "position": [0, 0, 0] })),
    );
    t.refused(
        "accelerate-zero",
        "timeline[0].acceleration",
        &["must be positive"],
        event(json!({ "time": 0.005, "event": "accelerate", "acceleration": 0, "until_speed": 1 })),
    );
    t.refused(
        "accelerate-without-speed",
        "timeline[0].until_speed",
        &["missing required field"],
        event(json!({ "time": 0.005, "event": "accelerate", "acceleration": 1 })),
    );
    t.refused(
        "speed-control-gain",
        "timeline[0].gain",
        &["must be positive"],
        event(json!({ "time": 0.005, "event": "speed_control", "speed": 1, "gain": -1 })),
    );
    t.refused(
        "set-point-event",
        "timeline[0].air_gap",
        &["between the stops"],
        event(json!({ "time": 0.005, "event": "set_point", "air_gap": 0.01 })),
    );
    t.refused(
        "propulsion-off-with-speed",
        "timeline[0].speed",
        &["unknown field `speed`"],
        event(json!({ "time": 0.005, "event": "propulsion_off", "speed": 1 })),
    );
    t.refused(
        "event-number",
        "timeline[0].event",
        &["expected a name"],
        event(json!({ "time": 0.005, "event": 5 })),
    );
    t.refused("timeline-object", "timeline", &["expected an array"], |s| {
        s["timeline"] = json!({ "time": 0.005 })
    });
    t.fine("every-event", |s| {
        s["timeline"] = json!([
            { "time": 0.001, "event": "levitation_off" },
            { "time": 0.002, "event": "levitation_on" },
            { "time": 0.003, "event": "load_on", "mass": 5, "position": [0, 0, 0.2] },
            { "time": 0.004, "event": "accelerate", "acceleration": 1, "until_speed": 0.5 },
            { "time": 0.005, "event": "decelerate", "acceleration": 1 },
            { "time": 0.006, "event": "speed_control", "speed": 0.1 },
            { "time": 0.007, "event": "propulsion_off" },
            { "time": 0.008, "event": "set_point", "air_gap": 0.003 },
            { "time": 0.009, "event": "load_off" }
        ])
    });
    t.fine("hundred-thousand-events", |s| {
        let events: Vec<Value> = (0..100_000)
            .map(|k| json!({ "time": 1e-7 * k as f64, "event": "propulsion_off" }))
            .collect();
        s["timeline"] = Value::Array(events);
    });
    t.stopped(
        "accelerate-huge",
        &["simulation stopped", "not finite"],
        event(json!({ "time": 0.005, "event": "accelerate", "acceleration": 1e300, "until_speed": 1 })),
    );
    // The integrator and the monitor.
    t.refused("integrator-method", "integrator.method", &["unknown value `euler`"], |s| {
        s["integrator"] = json!({ "method": "euler" })
    });
    t.refused("steps-zero", "integrator.steps_per_sample", &["from 1 to 1000"], |s| {
        s["integrator"] = json!({ "method": "rk4", "steps_per_sample": 0 })
    });
    t.refused("steps-billion", "integrator.steps_per_sample", &["from 1 to 1000"], |s| {
        s["integrator"] = json!({ "steps_per_sample": 1_000_000_000 })
    });
    t.refused(
        "rk4-tolerance",
        "integrator.relative_tolerance",
        &["not a setting of the rk4"],
        |s| s["integrator"] = json!({ "method": "rk4", "relative_tolerance": 1e-6 }),
    );
    t.refused("tolerance-zero", "integrator.relative_tolerance", &["must be positive"], |s| {
        s["integrator"] = json!({ "method": "dormand_prince", "relative_tolerance": 0 })
    });
    t.stopped("tolerance-tiny", &["step size fell below its minimum"], |s| {
        s["integrator"] = json!({ "method": "dormand_prince", "relative_tolerance": 1e-300,
                                  "absolute_tolerance": 1e-300 })
    });
    t.fine("dormand-prince", |s| s["integrator"] = json!({ "method": "dormand_prince" }));
    t.refused("amplifier-time", "monitor.amplifier_limit_time", &["must not be negative"], |s| {
        s["monitor"] = json!({ "amplifier_limit_time": -1 })
    });
    t.refused(
        "monitor-typo",
        "monitor.amplifyer_limit_time",
        &["did you mean `amplifier_limit_time`?"],
        |s| s["monitor"] = json!({ "amplifyer_limit_time": 1 }),
    );
    // Arrays where objects belong: serde would read them field by field.
    for (name, field, value) in [
        ("stops-array", "stops", json!([0.0015, 0.004])),
        ("controller-array", "controller", json!([0.003])),
        ("magnet-array", "magnet", json!(["electromagnet"])),
        ("circuit-array", "magnet.circuit", json!({ "model": "hybrid", "circuit": [0.02, 0.06] })),
        ("event-array", "timeline[0]", json!([[0.005, "load_off"]])),
        ("load-array", "start.load", json!({ "position": [-5, 2.5], "load": [25, [0, 0, 0.25]] })),
    ] {
        let key = field.split(['.', '[']).next().unwrap().to_string();
        t.refused(name, field, &["expected an object, found an array"], |s| s[key] = value);
    }
    run_all("scenario files", t.cases, 130);
}

/// The conveyor's geometry as JSON.
fn conveyor_json() -> Value {
    serde_json::from_str(&std::fs::read_to_string(conveyor()).unwrap()).unwrap()
}

/// A state of the conveyor on the entry straight.
fn state_json() -> Value {
    json!({ "Y": [0.0, 2.5, 0.1, 0.0, 0.0, 0.0], "Yd": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0] })
}

#[test]
fn hostile_geometries_and_states() {
    let dir = temp_dir("geometries");
    let valid_state = write(&dir.join("state.json"), state_json().to_string());
    let mut cases = Vec::new();
    // `maglev dynamics` with the conveyor edited by `edit`; refused at `field` with `words`.
    let mut geometry =
        |name: &str, field: Option<&str>, words: &[&str], edit: &dyn Fn(&mut Value)| {
            let mut g = conveyor_json();
            edit(&mut g);
            let file =
                write(&dir.join(format!("{name}.json")), serde_json::to_string_pretty(&g).unwrap());
            let args = [OsStr::new("dynamics"), OsStr::new("--geometry"), file.as_os_str()];
            let mut args = args.to_vec();
            args.extend([OsStr::new("--state"), valid_state.as_os_str()]);
            let case = Case::new(format!("geometry {name}"), &args);
            cases.push(match field {
                None if words.is_empty() => case.ok().json(),
                None => case.fails(words),
                Some(field) => case.fails(words).at(&file, field),
            });
        };
    geometry("valid", None, &[], &|_| {});
    geometry("mass-zero", Some("vehicle.mass"), &["must be positive"], &|g| {
        g["vehicle"]["mass"] = json!(0)
    });
    geometry("mass-negative", Some("vehicle.mass"), &["must be positive"], &|g| {
        g["vehicle"]["mass"] = json!(-80)
    });
    geometry("mass-string", Some("vehicle.mass"), &["expected a number"], &|g| {
        g["vehicle"]["mass"] = json!("80")
    });
    geometry("mass-huge", None, &["beyond the range of 64-bit floats"], &|g| {
        g["vehicle"]["mass"] = json!(1e308)
    });
    geometry("inertia-indefinite", Some("vehicle.inertia"), &["not positive definite"], &|g| {
        g["vehicle"]["inertia"] = json!([[1, 2, 3], [2, 1, 0], [3, 0, 1]])
    });
    geometry("inertia-zero", Some("vehicle.inertia"), &["not positive definite"], &|g| {
        g["vehicle"]["inertia"] = json!([[0, 0, 0], [0, 0, 0], [0, 0, 0]])
    });
    geometry("inertia-triangle", Some("vehicle.inertia"), &["triangle inequality"], &|g| {
        g["vehicle"]["inertia"] = json!([[1, 0, 0], [0, 1, 0], [0, 0, 3]])
    });
    geometry("inertia-asymmetric", Some("vehicle.inertia"), &["not symmetric"], &|g| {
        g["vehicle"]["inertia"] = json!([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    });
    geometry("inertia-two-rows", Some("vehicle.inertia"), &["expected 3 elements"], &|g| {
        g["vehicle"]["inertia"] = json!([[1, 0, 0], [0, 1, 0]])
    });
    geometry("inertia-short-row", Some("vehicle.inertia[2]"), &["found 2"], &|g| {
        g["vehicle"]["inertia"] = json!([[1, 0, 0], [0, 1, 0], [0, 0]])
    });
    geometry("no-points", None, &[], &|g| g["points"] = json!([]));
    geometry("kind-unknown", Some("points[0].kind"), &["unknown value `magnet`"], &|g| {
        g["points"][0]["kind"] = json!("magnet")
    });
    geometry("name-empty", Some("points[0].name"), &["letters, digits"], &|g| {
        g["points"][0]["name"] = json!("")
    });
    geometry("name-comma", Some("points[0].name"), &["`a,b`"], &|g| {
        g["points"][0]["name"] = json!("a,b")
    });
    geometry("name-line-break", Some("points[0].name"), &["`a\\nb`"], &|g| {
        g["points"][0]["name"] = json!("a\nb")
    });
    geometry("name-twice", Some("points[1].name"), &["duplicate point name"], &|g| {
        g["points"][1]["name"] = g["points"][0]["name"].clone()
    });
    geometry("position-two", Some("points[0].position"), &["expected 3 elements"], &|g| {
        g["points"][0]["position"] = json!([0.5, 0.5])
    });
    geometry("position-far", None, &[], &|g| g["points"][0]["position"] = json!([1e300, 0, 0]));
    geometry("position-subnormal", None, &[], &|g| {
        g["points"][0]["position"] = json!([5e-324, 0.5, -0.08])
    });
    geometry("vehicle-name-empty", Some("name"), &["must not be empty"], &|g| {
        g["name"] = json!("")
    });
    geometry("vehicle-name-line-break", Some("name"), &["control characters"], &|g| {
        g["name"] = json!("con\nveyor")
    });
    geometry("unknown-field", Some("extra"), &["unknown field `extra`"], &|g| {
        g["extra"] = json!(1)
    });
    geometry("options-typo", Some("options.smal_angle"), &["did you mean `small_angle`?"], &|g| {
        g["options"] = json!({ "smal_angle": true })
    });
    geometry("vehicle-missing", Some("vehicle"), &["missing required field"], &|g| {
        g.as_object_mut().unwrap().remove("vehicle");
    });
    geometry("vehicle-array", Some("vehicle"), &["expected an object, found an array"], &|g| {
        g["vehicle"] = json!([80, [[13.91, 0, 0], [0, 14.06, 0], [0, 0, 26.49]]])
    });
    geometry("point-array", Some("points[0]"), &["expected an object, found an array"], &|g| {
        g["points"][0] = json!(["magnet_front_left", "support_magnet", [0.5, 0.5, -0.08]])
    });
    geometry("too-many-points", Some("points"), &["at most 65535"], &|g| {
        let p = g["points"][0].clone();
        let points: Vec<Value> = (0..65_536)
            .map(|k| {
                let mut p = p.clone();
                p["name"] = json!(format!("p{k}"));
                p
            })
            .collect();
        g["points"] = Value::Array(points);
    });
    // `maglev dynamics` with the state edited.
    let conveyor = conveyor();
    let mut state = |name: &str, field: Option<&str>, words: &[&str], edit: &dyn Fn(&mut Value)| {
        let mut s = state_json();
        edit(&mut s);
        let file = write(
            &dir.join(format!("state-{name}.json")),
            serde_json::to_string_pretty(&s).unwrap(),
        );
        let args = [OsStr::new("dynamics"), OsStr::new("--geometry"), conveyor.as_os_str()];
        let mut args = args.to_vec();
        args.extend([OsStr::new("--state"), file.as_os_str()]);
        let case = Case::new(format!("state {name}"), &args);
        cases.push(match field {
            None if words.is_empty() => case.ok().json(),
            None => case.fails(words),
            Some(field) => case.fails(words).at(&file, field),
        });
    };
    state("valid", None, &[], &|_| {});
    state("full", None, &[], &|s| {
        s["load"] = json!({ "mass": 25, "position": [0, 0, 0.25],
                            "inertia": [[0.5, 0, 0], [0, 1.1, 0], [0, 0, 1.4]] });
        s["forces"] = json!({ "magnet_front_left": [0, 0, 260] });
        s["g0"] = json!(9.81);
    });
    state("y-five", Some("Y"), &["expected 6 elements, found 5"], &|s| {
        s["Y"] = json!([0, 0, 0, 0, 0])
    });
    state("yd-string", Some("Yd"), &["expected an array, found a string"], &|s| {
        s["Yd"] = json!("fast")
    });
    state("yd-huge", None, &["beyond the range of 64-bit floats"], &|s| {
        s["Yd"] = json!([1e300, 1e300, 1e300, 1e300, 1e300, 1e300])
    });
    state("y-huge", None, &[], &|s| s["Y"] = json!([1e300, 1e300, 1e300, 1e300, 1e300, 1e300]));
    state("g0-negative", Some("g0"), &["must not be negative"], &|s| s["g0"] = json!(-9.81));
    state("load-negative", Some("load.mass"), &["must not be negative"], &|s| {
        s["load"] = json!({ "mass": -1, "position": [0, 0, 0] })
    });
    state("load-huge", None, &["beyond the range"], &|s| {
        s["load"] = json!({ "mass": 1e308, "position": [1e308, 0, 0] });
        s["g0"] = json!(1e308);
    });
    state("load-inertia", Some("load.inertia"), &["not positive definite"], &|s| {
        s["load"] = json!({ "mass": 1, "position": [0, 0, 0],
                            "inertia": [[1, 0, 0], [0, -1, 0], [0, 0, 1]] })
    });
    state("force-unknown-point", Some("forces.nonexistent"), &["does not have"], &|s| {
        s["forces"] = json!({ "nonexistent": [0, 0, 1] })
    });
    state("force-two", Some("forces.magnet_front_left"), &["expected 3 elements"], &|s| {
        s["forces"] = json!({ "magnet_front_left": [0, 0] })
    });
    state("force-huge", None, &["beyond the range"], &|s| {
        s["forces"] = json!({ "magnet_front_left": [0, 0, 1.5e308],
                              "magnet_front_right": [0, 0, 1.5e308] })
    });
    state("load-array", Some("load"), &["expected an object, found an array"], &|s| {
        s["load"] = json!([25, [0, 0, 0.25]])
    });
    state("y-missing", Some("Y"), &["missing required field"], &|s| {
        s.as_object_mut().unwrap().remove("Y");
    });
    state("unknown-field", Some("gravity"), &["unknown field `gravity`"], &|s| {
        s["gravity"] = json!(9.81)
    });
    // The engines, and codegen, on a geometry that is not the conveyor's.
    let puck = write(
        &dir.join("puck.json"),
        r#"{ "name": "puck", "vehicle": { "mass": 2.0,
             "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.2]] },
             "points": [ { "name": "pad", "kind": "support_magnet", "position": [0, 0, -0.1] } ] }"#,
    );
    let dynamics = |engine: &str| {
        let mut args = vec![OsString::from("dynamics"), "--geometry".into(), puck.clone().into()];
        args.extend([
            "--state".into(),
            valid_state.clone().into(),
            "--engine".into(),
            engine.into(),
        ]);
        args
    };
    cases.push(Case::new("puck tape", &dynamics("tape")).ok().json());
    cases.push(Case::new("puck reference", &dynamics("reference")).ok().json());
    cases.push(Case::new("puck generated", &dynamics("generated")).fails(&["--engine tape"]));
    let codegen =
        |geometry: &Path| [OsString::from("codegen"), "--geometry".into(), geometry.into()];
    cases.push(Case::new("codegen puck", &codegen(&puck)).ok());
    let bad = write(
        &dir.join("bad-mass.json"),
        r#"{"name": "x", "vehicle": {"mass": -1,
        "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "points": []}"#,
    );
    cases.push(
        Case::new("codegen bad mass", &codegen(&bad))
            .fails(&["must be positive"])
            .at(&bad, "vehicle.mass"),
    );
    // Runs of edited geometries.
    let runs = Scenarios::new("geometry-runs");
    let with_geometry = |name: &str, edit: &dyn Fn(&mut Value)| {
        let mut g = conveyor_json();
        edit(&mut g);
        let file = write(&runs.dir.join(format!("{name}.json")), g.to_string());
        runs.edited(name, |s| s["geometry"] = json!(file))
    };
    let (s, case) = with_geometry("no-heads", &|g| {
        let points = g["points"].as_array().unwrap().clone();
        g["points"] =
            json!(points.into_iter().filter(|p| p["kind"] != "support_magnet").collect::<Vec<_>>());
    });
    cases.push(case.fails(&["no support_magnet points"]).at(&s, "geometry"));
    let (_, case) = with_geometry("two-thousand-heads", &|g| {
        let points: Vec<Value> = (0..2000)
            .map(|i| {
                json!({ "name": format!("m{i}"), "kind": "support_magnet",
                             "position": [0.001 * i as f64, 0.5, -0.08] })
            })
            .collect();
        g["points"] = Value::Array(points);
    });
    // 2000 heads share the vehicle's mass: each so light that the sampled loop of the
    // default poles is unstable, which the design check refuses before the run.
    cases.push(case.fails(&["sampled loop unstable"]));
    // Thousands of heads for a second with figures: 1001 rows of 160 014 columns, beyond what
    // the figures keep in memory (the reservation aborted the process). The rows themselves
    // stream.
    let (s, case) = with_geometry("many-heads-long", &|g| {
        let points: Vec<Value> = (0..20_000)
            .map(|i| {
                json!({ "name": format!("m{i}"), "kind": "support_magnet",
                             "position": [1e-5 * i as f64, 0.5, -0.08] })
            })
            .collect();
        g["points"] = Value::Array(points);
    });
    let mut long = serde_json::from_str::<Value>(&std::fs::read_to_string(&s).unwrap()).unwrap();
    long["duration"] = json!(1.0);
    long["figures"] = json!("straight_ride");
    write(&s, long.to_string());
    cases.push(case.fails(&["field `figures`", "1001 rows of 20000 support magnets", "\"none\""]));
    let (_, case) = with_geometry("mass-subnormal", &|g| g["vehicle"]["mass"] = json!(5e-324));
    cases.push(case.fails(&["controller design"]));
    let (_, case) =
        with_geometry("heads-high", &|g| g["points"][0]["position"] = json!([0.5, 0.5, 5.0]));
    cases.push(case.fails(&["touches the rail"]).results());
    run_all("geometry and state files", cases, 50);
}

/// A small grid (11 x 12 nodes) as a circuit file's `grid`.
fn small_grid() -> Value {
    json!({ "theta_min": -4000, "theta_max": 6000, "theta_step": 1000,
            "delta_min": 0.0005, "delta_max": 0.006, "delta_step": 0.0005 })
}

#[test]
fn hostile_circuits_and_tables() {
    let dir = temp_dir("tables");
    let mut cases = Vec::new();
    // `maglev magnet-table --circuit C`.
    let mut circuit = |name: &str, field: Option<&str>, words: &[&str], c: Value| {
        let file = write(
            &dir.join(format!("circuit-{name}.json")),
            serde_json::to_string_pretty(&c).unwrap(),
        );
        let case = Case::new(
            format!("circuit {name}"),
            &[OsStr::new("magnet-table"), OsStr::new("--circuit"), file.as_os_str()],
        );
        cases.push(match field {
            None if words.is_empty() => case.ok().json(),
            None => case.fails(words),
            Some(field) => case.fails(words).at(&file, field),
        });
    };
    circuit("empty", None, &[], json!({}));
    circuit("small-grid", None, &[], json!({ "grid": small_grid() }));
    circuit(
        "remanence-negative",
        Some("remanence"),
        &["must not be negative"],
        json!({ "remanence": -1 }),
    );
    circuit("turns-zero", Some("turns"), &["must be positive"], json!({ "turns": 0 }));
    circuit(
        "permeability-one",
        Some("initial_permeability"),
        &["greater than 1"],
        json!({ "initial_permeability": 1 }),
    );
    circuit(
        "leakage-negative",
        Some("leakage_factor"),
        &["must not be negative"],
        json!({ "leakage_factor": -1 }),
    );
    circuit(
        "flag-string",
        Some("permanent_magnet"),
        &["true or false"],
        json!({ "permanent_magnet": "yes" }),
    );
    circuit("typo", Some("remanance"), &["did you mean `remanence`?"], json!({ "remanance": 1.2 }));
    circuit(
        "grid-typo",
        Some("grid.theta_stepp"),
        &["did you mean `theta_step`?"],
        json!({ "grid": { "theta_stepp": 100 } }),
    );
    circuit(
        "grid-step-tiny",
        Some("grid"),
        &["more than a grid"],
        json!({ "grid": { "theta_step": 1e-300 } }),
    );
    circuit(
        "grid-million-and-one",
        Some("grid"),
        &["more than the limit of 1000000"],
        json!({ "grid": {
        "theta_min": -4000, "theta_max": 6000, "theta_step": 10,
        "delta_min": 0.0005, "delta_max": 0.0055, "delta_step": 0.000005 } }),
    );
    circuit(
        "grid-gap-zero",
        None,
        &["magnet table", "air_gap"],
        json!({ "grid": { "delta_min": 0 } }),
    );
    circuit("remanence-huge", None, &["not finite"], json!({ "remanence": 1e300 }));
    circuit(
        "grid-array",
        Some("grid"),
        &["expected an object, found an array"],
        json!({ "grid": [-4000, 6000] }),
    );
    circuit("grid-number", Some("grid"), &["expected an object"], json!({ "grid": 5 }));
    // --out of magnet-table.
    let circuit_file =
        write(&dir.join("small-circuit.json"), json!({ "grid": small_grid() }).to_string());
    let table_json = dir.join("small.json");
    let table_csv = dir.join("small.csv");
    let made = |out: &Path| {
        run_maglev(&[
            OsStr::new("magnet-table"),
            OsStr::new("--circuit"),
            circuit_file.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ])
        .unwrap()
    };
    for table in [&table_json, &table_csv] {
        let made = made(table);
        assert_eq!(made.code, Some(0), "{}", made.stderr);
    }
    let magnet_table_out = |name: &str, out: &Path| {
        Case::new(
            name,
            &[
                OsStr::new("magnet-table"),
                OsStr::new("--circuit"),
                circuit_file.as_os_str(),
                OsStr::new("--out"),
                out.as_os_str(),
            ],
        )
    };
    cases.push(magnet_table_out("table to a file", &dir.join("again.json")).ok());
    cases.push(
        magnet_table_out("table to /dev/full", Path::new("/dev/full"))
            .fails(&["cannot write /dev/full", "No space left"]),
    );
    cases
        .push(magnet_table_out("table to a directory", &dir).fails(&["cannot write", "directory"]));
    cases.push(
        magnet_table_out("table under a missing directory", &dir.join("no/such/t.json"))
            .fails(&["cannot write", "No such file"]),
    );
    // Tables used by a scenario (the controller design reads them whole).
    let table: Value =
        serde_json::from_str(&std::fs::read_to_string(&table_json).unwrap()).unwrap();
    let csv = std::fs::read_to_string(&table_csv).unwrap();
    let mut runs = Scenarios::new("table-runs");
    let mut json_table =
        |name: &str, field: Option<&str>, words: &[&str], edit: &dyn Fn(&mut Value)| {
            let mut t = table.clone();
            edit(&mut t);
            let file = write(
                &runs.dir.join(format!("{name}.table.json")),
                serde_json::to_string_pretty(&t).unwrap(),
            );
            let (_, case) =
                runs.edited(name, |s| s["magnet"] = json!({ "model": "hybrid", "table": file }));
            runs.cases.push(match field {
                None if words.is_empty() => case.ok(),
                None => case.fails(words),
                Some(field) => case.fails(words).at(&file, field),
            });
        };
    json_table("table-valid", None, &[], &|_| {});
    json_table("table-format", Some("format"), &["maglev-magnet-table"], &|t| {
        t["format"] = json!("other")
    });
    json_table("table-version", Some("version"), &["unsupported version"], &|t| {
        t["version"] = json!(2)
    });
    json_table("table-turns", Some("turns"), &["must be positive"], &|t| t["turns"] = json!(0));
    json_table("table-policy", Some("out_of_range"), &["unknown value `wrap`"], &|t| {
        t["out_of_range"] = json!("wrap")
    });
    json_table("table-three-nodes", Some("theta"), &["at least 4 nodes"], &|t| {
        for key in ["theta", "F", "psi"] {
            let v: Vec<Value> = t[key].as_array().unwrap()[..3].to_vec();
            t[key] = Value::Array(v);
        }
    });
    json_table("table-not-increasing", Some("theta[1]"), &["strictly increasing"], &|t| {
        t["theta"][1] = t["theta"][0].clone()
    });
    json_table("table-gap-zero", Some("delta[0]"), &["must be positive"], &|t| {
        t["delta"][0] = json!(0)
    });
    json_table("table-short-row", Some("F[0]"), &["one per delta node"], &|t| {
        t["F"][0].as_array_mut().unwrap().pop();
    });
    json_table("table-missing-row", Some("F"), &["one per theta node"], &|t| {
        t["F"].as_array_mut().unwrap().pop();
    });
    json_table("table-value-huge", Some("F"), &["beyond the range of 64-bit floats"], &|t| {
        t["F"][3][3] = json!(1e308)
    });
    json_table("table-flux-huge", Some("psi"), &["beyond the range of 64-bit floats"], &|t| {
        t["psi"][3][3] = json!(-1e308)
    });
    json_table("table-value-string", Some("F[3][3]"), &["expected a number"], &|t| {
        t["F"][3][3] = json!("x")
    });
    json_table("table-nodes-close", Some("F"), &["nodes too close"], &|t| {
        let theta: Vec<f64> =
            t["theta"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() * 1e-300).collect();
        t["theta"] = json!(theta);
    });
    json_table("table-no-forces", Some("F"), &["missing required field"], &|t| {
        t.as_object_mut().unwrap().remove("F");
    });
    json_table("table-csv-and-arrays", Some("theta"), &["not both"], &|t| {
        t["csv"] = json!("small.csv")
    });
    json_table("table-flat-flux", None, &["dpsi/dtheta"], &|t| {
        let rows = t["psi"].as_array().unwrap().len();
        let cols = t["psi"][0].as_array().unwrap().len();
        t["psi"] = json!(vec![vec![0.0; cols]; rows]);
    });
    json_table("table-repelling", None, &["no operating point"], &|t| {
        let f: Vec<Vec<f64>> = t["F"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(|x| -x.as_f64().unwrap()).collect())
            .collect();
        t["F"] = json!(f);
    });
    json_table("table-typo", Some("resitance"), &["did you mean `resistance`?"], &|t| {
        t["resitance"] = json!(1)
    });
    // CSV grids (the scenario gives no coil, the file's comment lines do).
    let mut csv_table = |name: &str, words: &[&str], text: String| {
        let file = write(&runs.dir.join(format!("{name}.csv")), text);
        let (_, case) =
            runs.edited(name, |s| s["magnet"] = json!({ "model": "hybrid", "table": file }));
        runs.cases.push(if words.is_empty() { case.ok() } else { case.fails(words) });
    };
    let rows: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    let comments: String =
        csv.lines().filter(|l| l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    csv_table("csv-valid", &[], csv.clone());
    csv_table("csv-byte-order-mark", &[], format!("\u{feff}{csv}"));
    csv_table("csv-crlf", &[], csv.replace('\n', "\r\n"));
    csv_table(
        "csv-no-psi",
        &["lacks the column `psi`"],
        csv.replace("theta,delta,F,psi", "theta,delta,F"),
    );
    csv_table(
        "csv-unknown-column",
        &["unknown column `flux`"],
        csv.replace("theta,delta,F,psi", "theta,delta,F,flux"),
    );
    csv_table(
        "csv-semicolons",
        &["unknown column"],
        csv.replace("theta,delta,F,psi", "theta;delta;F;psi"),
    );
    csv_table(
        "csv-duplicate-node",
        &["duplicate grid node"],
        format!("{csv}{}\n", rows[rows.len() - 1]),
    );
    csv_table(
        "csv-missing-node",
        &["not a regular grid"],
        format!("{comments}{}\n", rows[..rows.len() - 1].join("\n")),
    );
    csv_table(
        "csv-word",
        &["not a number: \"abc\""],
        csv.replacen("-4000.0,0.0005,", "-4000.0,abc,", 1),
    );
    csv_table(
        "csv-nan",
        &["not a finite number"],
        csv.replacen("-4000.0,0.0005,", "-4000.0,NaN,", 1),
    );
    csv_table(
        "csv-inf",
        &["not a finite number"],
        csv.replacen("-4000.0,0.0005,", "inf,0.0005,", 1),
    );
    csv_table("csv-header-only", &["at least 4"], format!("{comments}theta,delta,F,psi\n"));
    csv_table("csv-turns-twice", &["given twice"], format!("# turns = 500\n{csv}"));
    csv_table(
        "csv-turns-negative",
        &["must be positive, found -1"],
        csv.replace("# turns = 600.0", "# turns = -1"),
    );
    // 2000 distinct values of each: the node limit is met before the grid's regularity.
    csv_table("csv-scattered", &["more than the limit of 1000000"], {
        let mut text = String::from("# turns = 600\n# resistance = 6.5\ntheta,delta,F,psi\n");
        for k in 0..2000 {
            text += &format!("{},{},1,1\n", k, 0.001 + 1e-6 * k as f64);
        }
        text
    });
    // Files that cannot hold the coil: the scenario gives it.
    for (name, bytes, words) in [
        ("csv-empty", &b""[..], "empty file"),
        ("csv-binary", &b"theta,\xff\xfe\x00\x01"[..], "not UTF-8 text (byte 0xFF)"),
    ] {
        let file = write(&runs.dir.join(format!("{name}.csv")), bytes);
        let (_, case) = runs.edited(name, |s| {
            s["magnet"] =
                json!({ "model": "hybrid", "table": file, "turns": 600, "resistance": 6.5 })
        });
        runs.cases.push(case.fails(&[words]));
    }
    // A CSV grid without coil lines: the scenario must give the coil.
    let bare = write(&runs.dir.join("bare.csv"), format!("{}\n", rows.join("\n")));
    let (file, case) =
        runs.edited("csv-no-coil", |s| s["magnet"] = json!({ "model": "hybrid", "table": bare }));
    runs.cases.push(case.fails(&["turns and resistance"]).at(&file, "magnet.table"));
    let (file, case) = runs.edited("csv-scenario-turns-zero", |s| {
        s["magnet"] = json!({ "model": "hybrid", "table": bare, "turns": 0, "resistance": 6.5 })
    });
    runs.cases.push(case.fails(&["must be positive"]).at(&file, "magnet.turns"));
    let (_, case) = runs.edited("csv-scenario-coil", |s| {
        s["magnet"] = json!({ "model": "hybrid", "table": bare, "turns": 600, "resistance": 6.5 })
    });
    runs.cases.push(case.ok());
    // A JSON table naming a CSV grid.
    let referring = |name: &str, csv: &str| {
        let t = json!({ "turns": 600, "resistance": 6.5, "pole_width": 0.02,
                        "out_of_range": "clamp", "csv": csv });
        write(&runs.dir.join(format!("{name}.json")), t.to_string())
    };
    let good = referring("refers", table_csv.to_str().unwrap());
    let (_, case) = runs.edited("json-refers-to-csv", |s| {
        s["magnet"] = json!({ "model": "hybrid", "table": good })
    });
    runs.cases.push(case.ok());
    let missing = referring("refers-missing", "nope.csv");
    let (_, case) = runs.edited("json-refers-to-missing-csv", |s| {
        s["magnet"] = json!({ "model": "hybrid", "table": missing })
    });
    runs.cases.push(case.fails(&["nope.csv", "cannot read"]));
    cases.append(&mut runs.cases);
    run_all("circuit and table files", cases, 60);
}

#[test]
fn hostile_file_contents() {
    let dir = temp_dir("contents");
    let scenario = write(&dir.join("valid-scenario.json"), short_scenario().to_string());
    let state = write(&dir.join("valid-state.json"), state_json().to_string());
    let table = root().join("geometry/hybrid-magnet.json");
    // The files, each given `content` where it is read: (kind, the command line for a file).
    let conveyor = conveyor();
    type Command = Box<dyn Fn(&Path, &Path) -> Vec<OsString>>;
    let kinds: Vec<(&str, Command)> = vec![
        (
            "scenario",
            Box::new(|f: &Path, out: &Path| {
                vec!["run".into(), f.into(), "--out".into(), out.into(), "--quiet".into()]
            }),
        ),
        (
            "geometry",
            Box::new(move |f: &Path, _: &Path| {
                vec![
                    "dynamics".into(),
                    "--geometry".into(),
                    f.into(),
                    "--state".into(),
                    state.clone().into(),
                ]
            }),
        ),
        (
            "state",
            Box::new(move |f: &Path, _: &Path| {
                vec![
                    "dynamics".into(),
                    "--geometry".into(),
                    conveyor.clone().into(),
                    "--state".into(),
                    f.into(),
                ]
            }),
        ),
        (
            "circuit",
            Box::new(|f: &Path, _: &Path| {
                vec!["magnet-table".into(), "--circuit".into(), f.into()]
            }),
        ),
        (
            "codegen",
            Box::new(|f: &Path, _: &Path| vec!["codegen".into(), "--geometry".into(), f.into()]),
        ),
    ];
    let deep_arrays = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let deep_objects = format!("{}1{}", "{\"a\":".repeat(100_000), "}".repeat(100_000));
    let contents: Vec<(&str, Vec<u8>, &[&str])> = vec![
        ("empty", b"".to_vec(), &["not valid JSON", "EOF"]),
        ("blank", b"  \n\t\n".to_vec(), &["not valid JSON"]),
        ("binary", vec![0x7f, 0x45, 0x4c, 0x46, 0x02, 0xff, 0x00, 0x9c], &["not UTF-8 text"]),
        ("latin-1", b"{\"name\": \"caf\xe9\"}".to_vec(), &["not UTF-8 text (byte 0xE9)"]),
        ("deep-arrays", deep_arrays.into_bytes(), &["recursion limit"]),
        ("deep-objects", deep_objects.into_bytes(), &["recursion limit"]),
        ("top-level-array", b"[1, 2, 3]".to_vec(), &["expected an object, found an array"]),
        ("top-level-string", b"\"geometry\"".to_vec(), &["expected an object, found a string"]),
        ("duplicate-key", b"{\"a\": 1,\n \"a\": 2}".to_vec(), &["duplicate key `a`"]),
        ("trailing", b"{} {}".to_vec(), &["not valid JSON", "trailing characters"]),
        ("truncated", b"{\"duration\": 1.0, \"geo".to_vec(), &["not valid JSON"]),
        ("number-too-large", b"{\"x\": 1e999}".to_vec(), &["finite 64-bit floats"]),
        ("nan-literal", b"{\"x\": NaN}".to_vec(), &["not valid JSON"]),
        ("comment", b"// a comment\n{}".to_vec(), &["not valid JSON"]),
        ("lone-surrogate", b"{\"x\": \"\\ud800\"}".to_vec(), &["not valid JSON"]),
        ("bad-escape", b"{\"x\": \"\\q\"}".to_vec(), &["not valid JSON"]),
        ("two-byte-order-marks", "\u{feff}\u{feff}{}".as_bytes().to_vec(), &["not valid JSON"]),
        ("unknown-key", b"{\"\xc3\xa9\": 1}".to_vec(), &["unknown field `\u{e9}`"]),
    ];
    let mut cases = Vec::new();
    for (kind, command) in &kinds {
        for (name, content, words) in &contents {
            let file = write(&dir.join(kind).join(format!("{name}.json")), content);
            let out = dir.join(kind).join(format!("{name}-out"));
            let mut case = Case::new(format!("{kind} {name}"), &command(&file, &out))
                .fails(words)
                .at_line(&file);
            if *kind == "scenario" {
                case = case.out(&out);
            }
            cases.push(case);
        }
        // Not files of text.
        let out = dir.join(kind).join("out");
        let not_files: [(&str, &Path, &str); 4] = [
            ("directory", &dir, "it is a directory"),
            ("device", Path::new("/dev/zero"), "not a regular file"),
            ("missing", &dir.join("nope.json"), "No such file"),
            ("null-device", Path::new("/dev/null"), "not a regular file"),
        ];
        for (name, path, says) in not_files {
            cases.push(Case::new(format!("{kind} {name}"), &command(path, &out)).fails(&[says]));
        }
    }
    // A byte-order mark before valid files is accepted.
    let bom = |name: &str, from: &Path| {
        let text = std::fs::read_to_string(from).unwrap();
        write(&dir.join(format!("bom-{name}")), format!("\u{feff}{text}"))
    };
    let bom_scenario = bom("scenario.json", &scenario);
    let out = dir.join("bom-out");
    cases.push(
        Case::new(
            "scenario with a byte-order mark",
            &[OsStr::new("run"), bom_scenario.as_os_str(), OsStr::new("--out"), out.as_os_str()],
        )
        .ok()
        .out(&out),
    );
    let bom_geometry = bom("geometry.json", &root().join("geometry/conveyor.json"));
    let bom_state = bom("state.json", &dir.join("valid-state.json"));
    cases.push(
        Case::new(
            "geometry and state with byte-order marks",
            &[
                OsStr::new("dynamics"),
                OsStr::new("--geometry"),
                bom_geometry.as_os_str(),
                OsStr::new("--state"),
                bom_state.as_os_str(),
            ],
        )
        .ok()
        .json(),
    );
    let bom_table = bom("table.json", &table);
    let runs = Scenarios::new("bom-table");
    let (_, case) = runs
        .edited("bom-table", |s| s["magnet"] = json!({ "model": "hybrid", "table": bom_table }));
    cases.push(case.ok());
    run_all("file contents", cases, 110);
}

/// Whether this process may create files in a directory it has made read-only (root may).
fn permissions_bite(dir: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    let probe = dir.join("read-only-probe");
    std::fs::create_dir_all(&probe).unwrap();
    std::fs::set_permissions(&probe, std::fs::Permissions::from_mode(0o555)).unwrap();
    let bites = std::fs::write(probe.join("x"), "").is_err();
    std::fs::set_permissions(&probe, std::fs::Permissions::from_mode(0o755)).unwrap();
    bites
}

#[test]
fn hostile_command_lines() {
    use std::os::unix::ffi::OsStrExt;
    let dir = temp_dir("command-line");
    let scenario = write(&dir.join("short.json"), short_scenario().to_string());
    let s = scenario.to_str().unwrap();
    let geometry = conveyor();
    let g = geometry.to_str().unwrap();
    let state = write(&dir.join("state.json"), state_json().to_string());
    let st = state.to_str().unwrap();
    let mut cases = Vec::new();
    let usage = |name: &str, args: &[&str], words: &[&str]| Case::new(name, args).usage(words);
    cases.push(usage("no command", &[], &["Usage: maglev <COMMAND>"]));
    cases.push(usage("unknown command", &["rnn"], &["unrecognized subcommand 'rnn'"]));
    cases.push(usage("misspelt command", &["runn", s], &["similar subcommand exists: 'run'"]));
    cases.push(usage("unknown flag", &["run", s, "--bogus"], &["unexpected argument '--bogus'"]));
    cases.push(usage(
        "misspelt flag",
        &["run", s, "--outt", "d"],
        &["similar argument exists: '--out'"],
    ));
    cases.push(usage("flag without its value", &["run", s, "--out"], &["a value is required"]));
    cases.push(usage("empty --out=", &["run", s, "--out="], &["a value is required"]));
    cases.push(usage("empty --out", &["run", s, "--out", ""], &["a value is required"]));
    cases.push(usage("no scenario", &["run"], &["<SCENARIO>"]));
    cases.push(usage("two scenarios", &["run", s, s], &["unexpected argument"]));
    cases.push(usage(
        "flag twice",
        &["run", s, "--quiet", "--quiet"],
        &["cannot be used multiple times"],
    ));
    cases.push(usage(
        "engine unknown",
        &["dynamics", "--geometry", g, "--state", st, "--engine", "fast"],
        &["possible values: generated, tape, compiled, reference"],
    ));
    cases.push(usage(
        "dynamics without state",
        &["dynamics", "--geometry", g],
        &["--state <FILE>"],
    ));
    cases.push(usage("codegen without geometry", &["codegen"], &["--geometry <FILE>"]));
    cases.push(usage(
        "circuit without its file",
        &["magnet-table", "--circuit"],
        &["a value is required"],
    ));
    cases.push(usage("flag after --", &["run", s, "--", "--out"], &["unexpected argument"]));
    cases.push(usage(
        "help of an unknown command",
        &["help", "bogus"],
        &["unrecognized subcommand"],
    ));
    for command in ["run", "dynamics", "codegen", "design", "magnet-table"] {
        cases.push(Case::new(format!("{command} --help"), &[command, "--help"]).ok());
        cases.push(Case::new(format!("{command} --version"), &[command, "--version"]).ok());
    }
    cases.push(Case::new("help", &["help", "run"]).ok());
    cases.push(Case::new("--version", &["--version"]).ok());
    cases.push(Case::new("design", &["design", s]).ok());
    cases.push(Case::new("design --json", &["design", s, "--json"]).ok().json());
    cases.push(
        Case::new("codegen type name", &["codegen", "--geometry", g, "--type-name", "a b"])
            .fails(&["type name `a b`"]),
    );
    cases.push(
        Case::new("codegen to /dev/full", &["codegen", "--geometry", g, "--out", "/dev/full"])
            .fails(&["No space left"]),
    );
    cases.push(
        Case::new(
            "dynamics generated",
            &["dynamics", "--geometry", g, "--state", st, "--engine", "generated"],
        )
        .ok()
        .json(),
    );
    // Arguments that are not UTF-8.
    let raw = |bytes: &[u8]| OsStr::from_bytes(bytes).to_os_string();
    let odd_dir = dir.join(raw(b"r\xe9sultats"));
    std::fs::create_dir_all(&odd_dir).unwrap();
    let odd_scenario = write(&odd_dir.join(raw(b"sc\xe9nario.json")), short_scenario().to_string());
    let odd_out = odd_dir.join(raw(b"out\xff"));
    cases.push(
        Case::new(
            "paths that are not UTF-8",
            &[
                OsStr::new("run"),
                odd_scenario.as_os_str(),
                OsStr::new("--out"),
                odd_out.as_os_str(),
                OsStr::new("--quiet"),
            ],
        )
        .ok()
        .out(&odd_out),
    );
    cases.push(
        Case::new(
            "missing path that is not UTF-8",
            &[OsString::from("design"), odd_dir.join(raw(b"\xff.json")).into_os_string()],
        )
        .fails(&["cannot read"]),
    );
    cases.push(
        Case::new(
            "flag that is not UTF-8",
            &[OsString::from("run"), scenario.clone().into(), raw(b"--\xff")],
        )
        .usage(&["error:"]),
    );
    cases.push(
        Case::new(
            "engine that is not UTF-8",
            &[
                OsString::from("dynamics"),
                "--geometry".into(),
                g.into(),
                "--state".into(),
                st.into(),
                "--engine".into(),
                raw(b"t\xffpe"),
            ],
        )
        .usage(&["error:"]),
    );
    cases.push(
        Case::new(
            "type name that is not UTF-8",
            &[
                OsString::from("codegen"),
                "--geometry".into(),
                g.into(),
                "--type-name".into(),
                raw(b"V\xff"),
            ],
        )
        .usage(&["invalid UTF-8"]),
    );
    cases.push(Case::new("command that is not UTF-8", &[raw(b"r\xffn")]).usage(&["error:"]));
    // Where the results go.
    let out = dir.join("equals");
    cases.push(
        Case::new("--out=DIR", &["run", s, &format!("--out={}", out.display()), "--quiet"])
            .ok()
            .out(&out),
    );
    let file = write(&dir.join("a-file"), "not a directory");
    let f = file.to_str().unwrap();
    cases.push(
        Case::new("--out a file", &["run", s, "--out", f])
            .fails(&["exists and is not a directory"]),
    );
    cases.push(
        Case::new("--out under a file", &["run", s, "--out", &format!("{f}/results")])
            .fails(&["a-file"]),
    );
    cases.push(
        Case::new("--out /dev/full", &["run", s, "--out", "/dev/full"]).fails(&["not a directory"]),
    );
    cases.push(Case::new("--out /", &["run", s, "--out", "/"]).fails(&["not a directory name"]));
    cases.push(Case::new("--out ..", &["run", s, "--out", ".."]).fails(&["not a directory name"]));
    cases.push(
        Case::new("--out under /proc", &["run", s, "--out", "/proc/maglev-results"])
            .fails(&["cannot"]),
    );
    let dotted = dir.join("dotted");
    cases.push(
        Case::new(
            "--out DIR/.",
            &["run", s, "--out", &format!("{}/.", dotted.display()), "--quiet"],
        )
        .ok()
        .out(&dotted),
    );
    // A directory of other files is not replaced; earlier results are, whole.
    let foreign = dir.join("foreign");
    write(&foreign.join("notes.txt"), "mine");
    cases.push(
        Case::new(
            "--out a directory of other files",
            &["run", s, "--out", foreign.to_str().unwrap()],
        )
        .fails(&["`notes.txt`", "refusing to replace it"]),
    );
    let mut keep = cases.pop().unwrap();
    keep.out = OutDir::Unchanged(foreign.clone(), snapshot(&foreign));
    cases.push(keep);
    let earlier = dir.join("earlier");
    let first = run_maglev(&["run", s, "--out", earlier.to_str().unwrap(), "--quiet"]).unwrap();
    assert_eq!(first.code, Some(0), "{}", first.stderr);
    let broken = write(&dir.join("broken.json"), "{\"duration\": 1}");
    let mut refused = Case::new(
        "a refused run keeps earlier results",
        &["run", broken.to_str().unwrap(), "--out", earlier.to_str().unwrap()],
    )
    .fails(&["missing required field"]);
    refused.out = OutDir::Unchanged(earlier.clone(), snapshot(&earlier));
    cases.push(refused);
    let again = dir.join("again");
    let first = run_maglev(&["run", s, "--out", again.to_str().unwrap(), "--quiet"]).unwrap();
    assert_eq!(first.code, Some(0), "{}", first.stderr);
    cases.push(
        Case::new(
            "a second run replaces the first",
            &["run", s, "--out", again.to_str().unwrap(), "--quiet"],
        )
        .ok()
        .out(&again),
    );
    if permissions_bite(&dir) {
        use std::os::unix::fs::PermissionsExt;
        let locked = dir.join("locked");
        std::fs::create_dir_all(&locked).unwrap();
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
        let under = locked.join("results");
        cases.push(
            Case::new(
                "--out under a read-only directory",
                &["run", s, "--out", under.to_str().unwrap()],
            )
            .fails(&["cannot write into", "Permission denied"])
            .out(&under),
        );
        cases.push(
            Case::new(
                "table under a read-only directory",
                &["magnet-table", "--out", locked.join("t.json").to_str().unwrap()],
            )
            .fails(&["Permission denied"]),
        );
    } else {
        println!(
            "skipped: --out under a read-only directory (this process may write there: root?)"
        );
    }
    // Standard output and error that cannot be written.
    let mut full = Case::new("table to a full stdout", &["magnet-table"])
        .fails(&["cannot write to stdout", "No space left"]);
    full.stdout = Sink::DevFull;
    cases.push(full);
    let mut full =
        Case::new("help to a full stdout", &["--help"]).fails(&["cannot write to stdout"]);
    full.stdout = Sink::DevFull;
    cases.push(full);
    let mut full =
        Case::new("dynamics to a full stdout", &["dynamics", "--geometry", g, "--state", st])
            .fails(&["cannot write to stdout"]);
    full.stdout = Sink::DevFull;
    cases.push(full);
    let mut full = Case::new("an error to a full stderr", &["run", "/nonexistent.json"]).fails(&[]);
    full.stderr = Sink::DevFull;
    cases.push(full);
    let mut full = Case::new("a usage error to a full stderr", &["bogus"]).usage(&[]);
    full.stderr = Sink::DevFull;
    cases.push(full);
    let out = dir.join("full-stdout");
    let mut full = Case::new("run with a full stdout", &["run", s, "--out", out.to_str().unwrap()])
        .fails(&["cannot write to stdout"])
        .results()
        .out(&out);
    full.stdout = Sink::DevFull;
    cases.push(full);
    run_all("command lines", cases, 55);
}

// ---------------------------------------------------------------------------------------------
// Signals and concurrent runs

/// Sends `signal` (`INT`, `TERM`) to `child`.
fn signal(child: &Child, signal: &str) {
    let sent = Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status();
    assert!(sent.is_ok_and(|s| s.success()), "kill -{signal} failed");
}

/// Waits until `path` exists (a run's lock file: it has read its inputs and begun).
fn wait_for(path: &Path) {
    let started = Instant::now();
    while !path.exists() {
        assert!(started.elapsed() < TIMEOUT, "{} never appeared", path.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn spawn_run(scenario: &Path, out: &Path) -> Child {
    maglev_command(&[
        OsStr::new("run"),
        scenario.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
        OsStr::new("--quiet"),
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap()
}

fn spawn_study(study: &Path, out: &Path) -> Child {
    maglev_command(&[OsStr::new("study"), study.as_os_str(), OsStr::new("--out"), out.as_os_str()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A run of the conveyor that takes minutes to compute (50 min simulated, 100 rows a second).
fn long_scenario(dir: &Path) -> PathBuf {
    let mut s = short_scenario();
    s["duration"] = json!(3000.0);
    s["output_rate"] = json!(100.0);
    write(&dir.join("long.json"), s.to_string())
}

/// The lock file of a run into `out`.
fn lock_of(out: &Path) -> PathBuf {
    out.with_file_name(format!(".{}.lock", out.file_name().unwrap().to_string_lossy()))
}

/// Checks an interrupted run's results: status, the time reached, every row complete up to it.
fn assert_interrupted(done: &Outcome, out: &Path) {
    assert_eq!(done.code, Some(1), "{}", done.stderr);
    assert!(done.stderr.contains("interrupted at t = "), "{}", done.stderr);
    assert_eq!(done.stderr.lines().count(), 1, "{}", done.stderr);
    assert_eq!(incomplete(out), None);
    assert_eq!(leftovers(out), Vec::<String>::new());
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let reached = summary["interrupted_at"].as_f64().unwrap();
    assert!((0.0..3000.0).contains(&reached), "{reached}");
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let last: f64 = csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert_eq!(last, reached);
}

#[test]
fn sigterm_stops_a_run_with_complete_rows_and_an_interrupted_summary() {
    let dir = temp_dir("sigterm");
    let long = long_scenario(&dir);
    let out = dir.join("out");
    let child = spawn_run(&long, &out);
    wait_for(&lock_of(&out));
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, "TERM");
    let done = finish(child).unwrap();
    assert_interrupted(&done, &out);
}

/// A circuit table of a million nodes takes seconds to compute while the scenario is read: a
/// signal then ends the run before anything is written.
#[test]
fn a_signal_while_the_inputs_are_read_leaves_nothing() {
    let dir = temp_dir("startup");
    let mut s = short_scenario();
    s["magnet"] = json!({ "model": "hybrid", "grid": {
        "theta_min": -4000, "theta_max": 5990, "theta_step": 10,
        "delta_min": 0.0005, "delta_max": 0.005495, "delta_step": 0.000005 } });
    let slow = write(&dir.join("slow.json"), s.to_string());
    let runs: Vec<(&str, PathBuf, Child)> = ["INT", "TERM"]
        .into_iter()
        .map(|sig| {
            let out = dir.join(format!("out-{sig}"));
            let child = spawn_run(&slow, &out);
            (sig, out, child)
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    for (sig, _, child) in &runs {
        signal(child, sig);
    }
    for (sig, out, child) in runs {
        let done = finish(child).unwrap();
        assert_eq!(done.code, Some(1), "SIG{sig}: {}", done.stderr);
        assert!(
            done.stderr.contains("interrupted while reading the inputs; nothing was written"),
            "SIG{sig}: {}",
            done.stderr
        );
        assert!(!out.exists(), "SIG{sig}: {} was written", out.display());
        assert_eq!(leftovers(&out), Vec::<String>::new(), "SIG{sig}");
    }
}

#[test]
fn a_signal_ends_a_read_blocked_on_a_fifo_that_no_one_writes() {
    let dir = temp_dir("fifo");
    let fifo = dir.join("geometry.json");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let mut s = short_scenario();
    s["geometry"] = json!(fifo.to_str().unwrap());
    let scenario = write(&dir.join("fifo.json"), s.to_string());
    let study = write(
        &dir.join("study.json"),
        r#"{ "scenario": "geometry.json", "parameters": [ { "path": "/seed", "values": [1, 2] } ] }"#,
    );
    // Opening the FIFO blocks until a writer comes (none does); a signal must still end it.
    let out = dir.join("out");
    let runs = [("run", spawn_run(&scenario, &out)), ("study", spawn_study(&study, &out))];
    // A study of a scenario whose geometry is a pipe is refused at once: every run reads it.
    let of_fifo = write(
        &dir.join("study-of-fifo.json"),
        r#"{ "scenario": "fifo.json", "parameters": [ { "path": "/seed", "values": [1, 2] } ] }"#,
    );
    let refused = finish(spawn_study(&of_fifo, &out)).unwrap();
    assert_eq!(refused.code, Some(1), "{}", refused.stderr);
    assert!(refused.stderr.contains("field `geometry`"), "{}", refused.stderr);
    assert!(refused.stderr.contains("not a regular file"), "{}", refused.stderr);
    std::thread::sleep(Duration::from_millis(300));
    for (command, child) in runs {
        signal(&child, "TERM");
        let done = finish(child).unwrap();
        assert_eq!(done.code, Some(1), "{command}: {}", done.stderr);
        assert!(
            done.stderr.contains("interrupted while reading the inputs; nothing was written"),
            "{command}: {}",
            done.stderr
        );
        assert!(!out.exists(), "{command}");
    }
}

/// An hour at 1 kHz with the paper's figures: 3.6 M rows of 59 columns, 2.1e8 numbers, was
/// refused for the memory a run in memory keeps, though the rows stream and the figures keep
/// a bounded number of them. It runs (interrupted here after some minutes of simulated time,
/// as the whole would write 3.6 GB), and its figures are drawn.
#[test]
fn an_hour_at_one_kilohertz_with_figures_streams() {
    let dir = temp_dir("hour");
    let mut s = short_scenario();
    s["duration"] = json!(3600.0);
    s["output_rate"] = json!(1000.0);
    s["figures"] = json!("straight_ride");
    let scenario = write(&dir.join("hour.json"), s.to_string());
    let out = dir.join("out");
    let child = spawn_run(&scenario, &out);
    wait_for(&lock_of(&out));
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "INT");
    let done = finish(child).unwrap();
    assert_interrupted(&done, &out);
    assert!(out.join("fig10_acceleration.svg").exists(), "{}", done.stderr);
}

#[test]
fn a_second_run_into_a_busy_directory_refuses_and_mixes_nothing() {
    let dir = temp_dir("busy");
    let long = long_scenario(&dir);
    let short = write(&dir.join("short.json"), short_scenario().to_string());
    let out = dir.join("out");
    let first = spawn_run(&long, &out);
    wait_for(&lock_of(&out));
    // While the first one runs, others refuse at once and leave everything alone.
    for _ in 0..3 {
        let second = finish(spawn_run(&short, &out)).unwrap();
        assert_eq!(second.code, Some(1), "{}", second.stderr);
        assert!(second.stderr.contains("another run is writing into"), "{}", second.stderr);
        assert!(!out.exists());
    }
    signal(&first, "INT");
    let done = finish(first).unwrap();
    assert_interrupted(&done, &out);
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("long.json"), "the first run's results: {summary:.200}");
    // Once it is done, a run replaces its results whole.
    let third = finish(spawn_run(&short, &out)).unwrap();
    assert_eq!(third.code, Some(0), "{}", third.stderr);
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("short.json"), "{summary:.200}");
    assert_eq!(incomplete(&out), None);
    assert_eq!(leftovers(&out), Vec::<String>::new());
}

#[test]
fn runs_at_once_into_one_directory_or_several_never_mix() {
    let dir = temp_dir("at-once");
    let mut s = short_scenario();
    s["figures"] = json!("straight_ride");
    let scenario = write(&dir.join("figures.json"), s.to_string());
    let reference = dir.join("reference");
    let done = finish(spawn_run(&scenario, &reference)).unwrap();
    assert_eq!(done.code, Some(0), "{}", done.stderr);
    let expected = snapshot(&reference);
    // Into one directory: each run writes it whole or refuses.
    let shared = dir.join("shared");
    let children: Vec<Child> = (0..6).map(|_| spawn_run(&scenario, &shared)).collect();
    let mut wrote = 0;
    for child in children {
        let done = finish(child).unwrap();
        match done.code {
            Some(0) => wrote += 1,
            Some(1) => assert!(done.stderr.contains("another run is writing"), "{}", done.stderr),
            other => panic!("exit {other:?}: {}", done.stderr),
        }
    }
    assert!(wrote >= 1);
    assert_eq!(snapshot(&shared), expected, "the shared directory is not one run's results");
    assert_eq!(leftovers(&shared), Vec::<String>::new());
    // Into directories side by side: all complete, all the same.
    let outs: Vec<PathBuf> = (0..4).map(|k| dir.join(format!("side-{k}"))).collect();
    let children: Vec<Child> = outs.iter().map(|o| spawn_run(&scenario, o)).collect();
    for (child, out) in children.into_iter().zip(&outs) {
        let done = finish(child).unwrap();
        assert_eq!(done.code, Some(0), "{}", done.stderr);
        assert_eq!(snapshot(out), expected, "{}", out.display());
        assert_eq!(leftovers(out), Vec::<String>::new());
    }
}

/// Extreme numbers in every numeric field of every input: whatever the program makes of them,
/// it must not hang, panic, print NaN or leave half a result.
#[test]
fn hostile_extreme_numbers() {
    const EXTREMES: [f64; 8] = [5e-324, 1e-300, 1e-8, 1e8, 1e300, 1.7e308, -1e300, -0.0];
    let mut t = Scenarios::new("extremes");
    let small_grid = small_grid();
    let fields: [(&str, &[&str]); 10] = [
        ("electromagnet", &["pole_width", "length", "turns", "resistance"]),
        (
            "circuit",
            &[
                "pole_width",
                "length",
                "remanence",
                "recoil_permeability",
                "magnet_thickness",
                "turns",
                "resistance",
                "core_length",
                "rail_length",
                "saturation_polarisation",
                "initial_permeability",
                "leakage_factor",
            ],
        ),
        (
            "controller",
            &[
                "set_point",
                "integral_time",
                "filter_time",
                "derivative_time",
                "sample_frequency",
                "voltage_limit",
                "current_limit",
                "current_limit_time",
                "gap_noise_rms",
                "current_noise_rms",
            ],
        ),
        ("zero_power", &["gain", "rate", "delay", "min_set_point", "max_set_point"]),
        ("normal_force", &["slope", "reference_gap"]),
        ("stops", &["upper_gap", "lower_gap", "stiffness", "damping"]),
        (
            "guideway",
            &[
                "entry_length",
                "exit_length",
                "bend_angle",
                "inner_radius",
                "outer_radius",
                "rail_height",
            ],
        ),
        ("encoder", &["pitch", "piece_length", "start_offset"]),
        ("start", &["yaw", "speed"]),
        ("", &["gravity", "duration", "output_rate"]),
    ];
    for (section, keys) in fields {
        for key in keys {
            for (k, value) in EXTREMES.into_iter().enumerate() {
                let name = format!("{section}.{key}-{k}");
                let (_, case) = t.edited(&name, |s| match section {
                    "electromagnet" => {
                        s["magnet"] = json!({ "model": "electromagnet", *key: value })
                    }
                    "circuit" => {
                        s["magnet"] = json!({ "model": "hybrid", "circuit": { *key: value },
                                                       "grid": small_grid.clone() })
                    }
                    "zero_power" => {
                        s["controller"] = json!({ "zero_power": { "enabled": true, *key: value } })
                    }
                    "start" => s["start"][*key] = json!(value),
                    "" => s[*key] = json!(value),
                    "guideway" => s["guideway"] = json!({ "entry_length": 10.0, *key: value }),
                    _ => s[section] = json!({ *key: value }),
                });
                t.cases.push(case.any_outcome());
            }
        }
    }
    // Events and loads.
    for (k, value) in EXTREMES.into_iter().enumerate() {
        for (kind, event) in [
            (
                "load",
                json!({ "time": 0.005, "event": "load_on", "mass": value, "position": [0, 0, value] }),
            ),
            (
                "accelerate",
                json!({ "time": 0.005, "event": "accelerate", "acceleration": value, "until_speed": value }),
            ),
            (
                "speed",
                json!({ "time": 0.005, "event": "speed_control", "speed": value, "gain": value,
                             "integral_time": value, "force_limit": value }),
            ),
            ("set-point", json!({ "time": 0.005, "event": "set_point", "air_gap": value })),
            ("time", json!({ "time": value, "event": "levitation_off" })),
        ] {
            let (_, case) =
                t.edited(&format!("event-{kind}-{k}"), |s| s["timeline"] = json!([event]));
            t.cases.push(case.any_outcome());
        }
        let (_, case) = t.edited(&format!("start-load-{k}"), |s| {
            s["start"]["load"] = json!({ "mass": value, "position": [value, 0, 0],
                                         "inertia": [[value, 0, 0], [0, value, 0], [0, 0, value]] })
        });
        t.cases.push(case.any_outcome());
        let (_, case) = t.edited(&format!("poles-{k}"), |s| {
            s["controller"] = json!({ "poles": [-60, -120, [-150, value], [-150, -value]] })
        });
        t.cases.push(case.any_outcome());
    }
    // The geometry and the state, through `maglev dynamics`.
    let state = write(&t.dir.join("state.json"), state_json().to_string());
    let conveyor = conveyor();
    for (k, value) in EXTREMES.into_iter().enumerate() {
        type Edit = Box<dyn Fn(&mut Value)>;
        let edits: [(&str, Edit); 4] = [
            ("mass", Box::new(move |g: &mut Value| g["vehicle"]["mass"] = json!(value))),
            (
                "inertia",
                Box::new(move |g: &mut Value| {
                    g["vehicle"]["inertia"] = json!([[value, 0, 0], [0, value, 0], [0, 0, value]])
                }),
            ),
            (
                "position",
                Box::new(move |g: &mut Value| {
                    g["points"][0]["position"] = json!([value, value, value])
                }),
            ),
            (
                "product",
                Box::new(move |g: &mut Value| {
                    g["vehicle"]["inertia"] =
                        json!([[13.91, value, 0], [value, 14.06, 0], [0, 0, 26.49]])
                }),
            ),
        ];
        for (what, edit) in edits {
            let mut g = conveyor_json();
            edit(&mut g);
            let file = write(&t.dir.join(format!("geometry-{what}-{k}.json")), g.to_string());
            let args = [
                OsStr::new("dynamics"),
                OsStr::new("--geometry"),
                file.as_os_str(),
                OsStr::new("--state"),
                state.as_os_str(),
            ];
            t.cases.push(Case::new(format!("geometry {what} {k}"), &args).any_outcome());
        }
        let states = [
            json!({ "Y": [value, value, value, value, value, value], "Yd": [0, 0, 0, 0, 0, 0] }),
            json!({ "Y": [0, 2.5, 0.1, 0, 0, 0], "Yd": [value, value, value, value, value, value] }),
            json!({ "Y": [0, 2.5, 0.1, 0, 0, 0], "Yd": [1, 0, 0, 0, 0, 0], "g0": value,
                    "load": { "mass": value, "position": [value, 0, 0] },
                    "forces": { "magnet_front_left": [value, value, value] } }),
        ];
        for (j, s) in states.into_iter().enumerate() {
            let file = write(&t.dir.join(format!("state-{j}-{k}.json")), s.to_string());
            let args = [
                OsStr::new("dynamics"),
                OsStr::new("--geometry"),
                conveyor.as_os_str(),
                OsStr::new("--state"),
                file.as_os_str(),
            ];
            t.cases.push(Case::new(format!("state {j} {k}"), &args).any_outcome());
        }
    }
    run_all("extreme numbers", t.cases, 500);
}
