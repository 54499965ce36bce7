//! Running a study (or one shard of it), resuming it, merging shards, and writing out the
//! scenario of one run.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use maglev_geometry::{Document, PointKind};
use maglev_sim::{
    is_line, Discard, Line, LineScenario, RowSink, RunControl, RunMetrics, RunStatus, Scenario,
    Simulation,
};
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::design::{Design, Extreme, RunPlan};
use crate::error::StudyError;
use crate::pointer;
use crate::results::{self, Journal, ResultRow, Schema};
use crate::series::SeriesWriter;
use crate::study::{DesignFormat, Study};

/// Which of a study's runs one process takes: those with `index % count == index_of_shard`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, from 0.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// All runs.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `K/N` (0 <= K < N).
    pub fn parse(text: &str) -> Result<Shard, StudyError> {
        Shard::parse_text(text).map_err(StudyError::Design)
    }

    fn parse_text(text: &str) -> Result<Shard, String> {
        let bad = || format!("`{text}`: expected K/N with 0 <= K < N, e.g. 0/4");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard a batch scheduler gives this process, if any: Slurm job arrays
    /// (`SLURM_ARRAY_TASK_ID` counted from `SLURM_ARRAY_TASK_MIN`, of `SLURM_ARRAY_TASK_COUNT`)
    /// or a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`, of `count`, which the job must
    /// give: Kubernetes does not tell a pod the number of completions).
    pub fn from_environment(
        var: impl Fn(&str) -> Option<String>,
        count: Option<u64>,
    ) -> Result<Option<Shard>, StudyError> {
        Shard::from_variables(var, count).map_err(StudyError::Design)
    }

    fn from_variables(
        var: impl Fn(&str) -> Option<String>,
        count: Option<u64>,
    ) -> Result<Option<Shard>, String> {
        let number = |name: &str| -> Result<Option<u64>, String> {
            var(name)
                .map(|v| v.trim().parse().map_err(|_| format!("{name}={v} is not a whole number")))
                .transpose()
        };
        let slurm = number("SLURM_ARRAY_TASK_ID")?;
        let kubernetes = number("JOB_COMPLETION_INDEX")?;
        if slurm.is_some() && kubernetes.is_some() {
            return Err("both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set: this process \
                        cannot tell which scheduler's shard it is; give --shard K/N"
                .to_string());
        }
        if slurm.is_none() && kubernetes.is_none() {
            if let Some(count) = count {
                return Err(format!(
                    "--shard-count {count} is the number of shards of a Kubernetes Indexed Job, \
                     but JOB_COMPLETION_INDEX is not set: outside such a job give --shard K/N"
                ));
            }
        }
        if let Some(id) = slurm {
            let total = number("SLURM_ARRAY_TASK_COUNT")?.ok_or(
                "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".to_string(),
            )?;
            let first = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index =
                id.checked_sub(first).ok_or("SLURM_ARRAY_TASK_ID < SLURM_ARRAY_TASK_MIN")?;
            return Shard::parse_text(&format!("{index}/{total}")).map(Some);
        }
        if let Some(index) = kubernetes {
            let total = count.ok_or(
                "JOB_COMPLETION_INDEX is set: give the number of shards with --shard-count \
                 (the Job's completions)"
                    .to_string(),
            )?;
            return Shard::parse_text(&format!("{index}/{total}")).map(Some);
        }
        Ok(None)
    }

    fn takes(&self, run: u64) -> bool {
        run % self.count == self.index
    }

    /// How many of the runs `0..runs` this shard takes.
    pub fn runs_of(&self, runs: u64) -> u64 {
        if self.index < runs {
            (runs - self.index - 1) / self.count + 1
        } else {
            0
        }
    }
}

/// The most runs a study runs at a time (`Options::jobs`): each is a thread with a simulation
/// of its own, and far beyond the machine's cores more threads only wait (65 535 of them took
/// minutes to start before the first run).
pub const MAX_JOBS: usize = 256;

/// The status of a run whose scenario could not be simulated.
const INVALID: &str = "invalid";

/// The files a study writes into its results folder.
const WRITTEN: [&str; 5] =
    ["study.json", "journal.csv", "timings.csv", "results.csv", "results.parquet"];

/// Refuses a results folder in which the study would write over one of its own inputs (its
/// study file, its base scenario): `maglev study dir/study.json --out dir` would replace the
/// study file by the record of the study.
fn refuse_writing_over_inputs(out: &Path, study: &Study) -> Result<(), StudyError> {
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    for name in WRITTEN {
        let target = out.join(name);
        for (what, input) in
            [("the study file", &study.file), ("the base scenario", &study.scenario_file)]
        {
            if same(&target, input) {
                return Err(StudyError::Files(format!(
                    "{}: the results folder {} would get its {name} written over {what}; \
                     choose another --out",
                    input.display(),
                    out.display()
                )));
            }
        }
    }
    Ok(())
}

/// How to run a study.
#[derive(Debug, Clone)]
pub struct Options {
    /// The results directory.
    pub out: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    /// The runs this process takes.
    pub shard: Shard,
    /// Continue a study killed before it finished (its journal in `out`).
    pub resume: bool,
    /// Also write every run's time series, into `out/series/run-NNNNNN.parquet` (a line's
    /// vehicles' into `out/series/VEHICLE/run-NNNNNN.parquet`).
    pub keep_series: bool,
}

/// What a study run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Runs of this shard.
    pub runs: u64,
    /// Runs done (with a row in the results).
    pub done: u64,
    /// Runs taken from an earlier attempt (`--resume`).
    pub resumed: u64,
    /// Runs with violations, stopped or outside the limits.
    pub failed: u64,
    /// Runs whose scenario could not be simulated (status `invalid`), of `failed`.
    pub invalid: u64,
    /// Why the first of them (in run order) was invalid.
    pub first_invalid: Option<String>,
    /// True if the study was stopped (SIGINT) before every run was done; then `results.csv`
    /// and `results.parquet` are not written (the journal holds the runs done).
    pub interrupted: bool,
}

/// The scenario JSON of one run: the base with the run's values at their pointers, and for a
/// sampling design its noise seed.
pub fn scenario_json(study: &Study, plan: &RunPlan) -> Result<Value, StudyError> {
    let mut scenario = study.scenario.clone();
    for (p, &value) in study.parameters.iter().zip(&plan.values) {
        pointer::set(&mut scenario, &p.path, value)
            .map_err(|message| StudyError::Run { run: plan.index, message })?;
    }
    let seed_varied = study.parameters.iter().any(|p| p.path == "/seed");
    if study.design != DesignFormat::Grid && !seed_varied {
        scenario["seed"] = Value::from(plan.seed);
    }
    Ok(scenario)
}

/// What one run of a study simulates: one vehicle, or a line of vehicles (a base scenario
/// with `vehicles`).
#[derive(Debug, Clone)]
pub enum RunScenario {
    /// A vehicle alone.
    Vehicle(Box<Scenario>),
    /// A line of vehicles on one guideway.
    Line(LineScenario),
}

impl RunScenario {
    /// The vehicle's scenario, or `None` for a line.
    pub fn vehicle(&self) -> Option<&Scenario> {
        match self {
            RunScenario::Vehicle(s) => Some(s.as_ref()),
            RunScenario::Line(_) => None,
        }
    }

    /// The results' metric columns of a run of it: [`RunMetrics::names`] of the vehicle, or
    /// [`RunMetrics::line_names`] of the line's vehicles.
    pub fn metric_names(&self) -> Vec<String> {
        fn of(scenario: &Scenario) -> Vec<String> {
            let heads: Vec<String> = scenario
                .geometry()
                .points()
                .iter()
                .filter(|p| p.kind == PointKind::SupportMagnet)
                .map(|p| p.name.clone())
                .collect();
            let events: Vec<&str> = scenario.timeline().iter().map(|e| e.kind.name()).collect();
            RunMetrics::names(&heads, &events)
        }
        match self {
            RunScenario::Vehicle(s) => of(s),
            RunScenario::Line(line) => RunMetrics::line_names(
                &line
                    .vehicles()
                    .iter()
                    .map(|v| (v.name.clone(), of(&v.scenario)))
                    .collect::<Vec<_>>(),
            ),
        }
    }
}

/// The checked scenario of one run, read as if from the base scenario's file (its relative
/// paths stay relative to it); errors name the run and, where one is to blame, the parameter.
pub fn run_scenario(study: &Study, plan: &RunPlan) -> Result<RunScenario, StudyError> {
    checked_scenario(study, plan, &format!("run {}", plan.index), "")
}

/// The checked scenario of `plan`; an error reads "STUDY: WHAT (the values to blame): the
/// scenario's own message ADVICE".
fn checked_scenario(
    study: &Study,
    plan: &RunPlan,
    what: &str,
    advice: &str,
) -> Result<RunScenario, StudyError> {
    let blame = |reason: String, field: Option<&str>| {
        let values: Vec<String> = study
            .parameters
            .iter()
            .zip(&plan.values)
            .filter(|(p, _)| field.is_none_or(|f| jq_to_pointer(f).starts_with(&p.path)))
            .map(|(p, v)| format!("`{}` = {v}", p.path))
            .collect();
        let message =
            format!("{}: {what} ({}): {reason}{advice}", study.file.display(), values.join(", "));
        StudyError::Run { run: plan.index, message }
    };
    let json = scenario_json(study, plan).map_err(|e| blame(e.to_string(), None))?;
    let doc = Document::parse(&study.scenario_file, &json.to_string())
        .map_err(|e| blame(e.to_string(), None))?;
    let checked = if is_line(&doc) {
        LineScenario::from_document(&doc).map(RunScenario::Line)
    } else {
        Scenario::from_document(&doc).map(|s| RunScenario::Vehicle(Box::new(s)))
    };
    checked.map_err(|mut e| {
        // A place in the base scenario's file would be one in the run's edited copy of it, a
        // line of JSON that is nowhere on disk; the field names the spot.
        if e.file == study.scenario_file {
            (e.line, e.column) = (None, None);
        }
        let blamed = study.parameters.iter().any(|p| jq_to_pointer(&e.field).starts_with(&p.path));
        blame(e.to_string(), blamed.then_some(e.field.as_str()))
    })
}

/// Checks the design's extremes ([`Design::extremes`]) before the first run: what is out of
/// range anywhere in the design is refused at once, however many runs it has, and the runs
/// themselves are checked as they start.
pub fn check_extremes(study: &Study, design: &Design) -> Result<(), StudyError> {
    for extreme in design.extremes() {
        match extreme {
            Extreme::Run(index) => {
                run_scenario(study, &design.run(index))?;
            }
            Extreme::Values(values) => {
                let plan = RunPlan { index: 0, seed: design.run(0).seed, values };
                checked_scenario(
                    study,
                    &plan,
                    "the design can draw",
                    "; bound the distribution (a `truncated_normal`, or a `range`) to values the \
                     scenario takes",
                )?;
            }
        }
    }
    Ok(())
}

/// `timeline[1].mass` as a JSON Pointer, `/timeline/1/mass`.
fn jq_to_pointer(path: &str) -> String {
    let mut pointer = String::new();
    for part in path.replace('[', ".").replace(']', "").split('.').filter(|p| !p.is_empty()) {
        pointer.push('/');
        pointer.push_str(&part.replace('~', "~0").replace('/', "~1"));
    }
    pointer
}

/// The results' columns for a study.
pub fn schema(study: &Study) -> Result<Schema, StudyError> {
    let design = Design::new(study)?;
    let base = run_scenario(study, &design.run(0))?;
    Ok(Schema {
        parameters: study.parameters.iter().map(|p| p.column.clone()).collect(),
        metrics: base.metric_names(),
    })
}

/// Every column the study's `figures` name is one of the results' metrics or parameters.
fn check_figures(study: &Study, schema: &Schema) -> Result<(), StudyError> {
    let known =
        |name: &str| schema.metrics.iter().chain(&schema.parameters).any(|column| column == name);
    for (i, figure) in study.format.figures.iter().enumerate() {
        if study.format.figures[..i].iter().any(|f| f.metric == figure.metric) {
            return Err(StudyError::Design(format!(
                "{}: field `figures[{i}].metric`: `{}` is drawn already (one figure a metric)",
                study.file.display(),
                figure.metric
            )));
        }
        let columns = [("metric", Some(&figure.metric)), ("marks", figure.marks.as_ref())];
        for (field, name) in columns {
            let Some(name) = name.filter(|name| !known(name)) else { continue };
            let near: Vec<&str> = schema
                .metrics
                .iter()
                .chain(&schema.parameters)
                .filter(|column| {
                    let stem = |c: &str| c.split('.').next().unwrap_or_default().to_string();
                    stem(column).contains(&stem(name)) || stem(name).contains(&stem(column))
                })
                .map(String::as_str)
                .take(6)
                .collect();
            let hint = if near.is_empty() {
                String::new()
            } else {
                format!(" (near: {})", near.join(", "))
            };
            return Err(StudyError::Design(format!(
                "{}: field `figures[{i}].{field}`: the results have no column `{name}`{hint}; \
                 docs/studies.md lists the metrics",
                study.file.display()
            )));
        }
    }
    Ok(())
}

/// The files the base scenario reads (its `geometry`, its magnet's `table`, its rails' measured
/// `profile`), by the field that names them, with the SHA-256 of their bytes (`null` for a
/// file that cannot be read): what a resumed study checks has not changed since the study
/// started.
pub fn input_digests(study: &Study) -> Value {
    use sha2::Digest;
    let base = study.scenario_file.parent().unwrap_or(Path::new("."));
    let mut digests = serde_json::Map::new();
    for (field, pointer) in crate::study::files_read(&study.scenario) {
        let Some(path) = study.scenario.pointer(&pointer).and_then(|p| p.as_str()) else {
            continue;
        };
        let digest = std::fs::read(base.join(path)).ok().map(|bytes| {
            sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect::<String>()
        });
        digests.insert(field.to_string(), json!({ "file": path, "sha256": digest }));
    }
    Value::Object(digests)
}

/// The record `study.json`: the study as written (its design, not its runs: they follow from
/// it, and a design of ten million runs stays a few lines), the number of runs, the tool's
/// version, the base scenario and the digests of the files it reads.
pub fn study_record(study: &Study, design: &Design) -> Value {
    json!({
        "tool": format!("maglev {}", env!("CARGO_PKG_VERSION")),
        "study": study.format,
        "study_file": study.file.display().to_string(),
        "scenario_file": study.scenario_file.display().to_string(),
        "base_scenario": study.scenario,
        "inputs": input_digests(study),
        "runs": design.len(),
    })
}

/// Simulates one run and measures it; with `series`, a dataset directory, its time series is
/// written there too. A run whose scenario is invalid or cannot be set up is
/// [`StudyError::InvalidRun`].
pub fn measure(
    study: &Study,
    plan: &RunPlan,
    series: Option<&Path>,
) -> Result<ResultRow, StudyError> {
    let scenario = run_scenario(study, plan).map_err(|e| match e {
        StudyError::Run { run, message } => StudyError::InvalidRun { run, message },
        other => other,
    })?;
    // The run gathers its metrics as it goes; the rows go to the series file, if any, and are
    // not kept.
    let message =
        |e: &dyn std::fmt::Display| format!("{}: run {}: {e}", study.file.display(), plan.index);
    // A run that could not be set up is invalid; one that failed on the way is a failed run.
    let invalid =
        |e: &dyn std::fmt::Display| StudyError::InvalidRun { run: plan.index, message: message(e) };
    let failed =
        |e: &dyn std::fmt::Display| StudyError::Run { run: plan.index, message: message(e) };
    let control = RunControl::new();
    let m = match &scenario {
        RunScenario::Vehicle(scenario) => {
            let mut sim = Simulation::new(scenario).map_err(|e| invalid(&e))?;
            let output = match series {
                None => sim.run(&mut Discard, &control),
                Some(dir) => {
                    let mut writer = SeriesWriter::new(dir, plan.index);
                    let output = sim.run(&mut writer, &control);
                    writer.finish().map_err(|e| failed(&e))?;
                    output
                }
            }
            .map_err(|e| failed(&e))?;
            output.metrics
        }
        RunScenario::Line(line) => {
            let mut run = Line::new(line).map_err(|e| invalid(&e))?;
            let count = line.vehicles().len();
            let output = match series {
                None => {
                    let mut discards: Vec<Discard> = (0..count).map(|_| Discard).collect();
                    let mut sinks: Vec<&mut dyn RowSink> =
                        discards.iter_mut().map(|d| d as _).collect();
                    run.run(&mut sinks, &control)
                }
                Some(dir) => {
                    let mut writers: Vec<SeriesWriter> = line
                        .vehicles()
                        .iter()
                        .map(|v| SeriesWriter::of_vehicle(dir, plan.index, &v.name))
                        .collect();
                    let mut sinks: Vec<&mut dyn RowSink> =
                        writers.iter_mut().map(|w| w as _).collect();
                    let output = run.run(&mut sinks, &control);
                    for writer in writers {
                        writer.finish().map_err(|e| failed(&e))?;
                    }
                    output
                }
            }
            .map_err(|e| failed(&e))?;
            let vehicles: Vec<(String, RunMetrics)> =
                output.vehicles.into_iter().map(|(name, o)| (name, o.metrics)).collect();
            RunMetrics::of_line(&vehicles)
        }
    };
    let min_margin = *m.values.last().expect("min_margin is last");
    let margin_kept = study.limits.min_gap_margin.is_none_or(|limit| min_margin >= limit);
    Ok(ResultRow {
        run: plan.index,
        parameters: plan.values.clone(),
        within_limits: m.violations == 0 && m.status == RunStatus::Completed && margin_kept,
        metrics: m.values,
        violations: m.violations as u64,
        status: m.status.name().to_string(),
    })
}

/// Runs a study (this process's shard of it) into `options.out`: `study.json`, `journal.csv`
/// (appended run by run), `timings.csv`, and at the end `results.csv` and `results.parquet`
/// sorted by run. The design's extremes are checked before the first run starts
/// ([`check_extremes`]) and every run as it starts; the design is never laid out run by run,
/// so a study of millions of runs starts at once. `stop` ends the study early, at any moment
/// (the runs done are kept; `--resume` continues).
pub fn run_study(
    study: &Study,
    options: &Options,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Outcome, StudyError> {
    if options.jobs > MAX_JOBS {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        return Err(StudyError::Design(format!(
            "--jobs {}: at most {MAX_JOBS} runs at a time (each is a thread; this machine has \
             {cores} cores, and more threads than cores only wait for them)",
            options.jobs
        )));
    }
    refuse_writing_over_inputs(&options.out, study)?;
    let design = Design::new(study)?;
    check_extremes(study, &design)?;
    let shard = options.shard;
    let total = shard.runs_of(design.len());
    let schema = schema(study)?;
    check_figures(study, &schema)?;
    let out = &options.out;
    let io = |what: &Path, e: std::io::Error| {
        StudyError::Files(format!("cannot write {}: {e}", what.display()))
    };
    let unreadable = |what: &Path, e: &dyn std::fmt::Display| {
        StudyError::Files(format!("{}: {e}", what.display()))
    };
    let journal_path = out.join("journal.csv");
    let kept = if options.resume && journal_path.exists() {
        let record = std::fs::read_to_string(out.join("study.json"))
            .map_err(|e| unreadable(&out.join("study.json"), &e))?;
        let record: Value =
            serde_json::from_str(&record).map_err(|e| unreadable(&out.join("study.json"), &e))?;
        let now = study_record(study, &design);
        if record["runs"] != now["runs"] || record["study"] != now["study"] {
            return Err(StudyError::Files(format!(
                "{} holds another study: resume it with its own study file, or choose another --out",
                out.display()
            )));
        }
        if record["tool"] != now["tool"] {
            return Err(StudyError::Files(format!(
                "{}: the study was started by {} and this is {}; a run's results may differ \
                 between versions: finish it with the version that started it, or start afresh \
                 with another --out",
                out.join("study.json").display(),
                record["tool"].as_str().unwrap_or("another version"),
                now["tool"].as_str().unwrap_or_default()
            )));
        }
        if record["base_scenario"] != now["base_scenario"] {
            return Err(StudyError::Files(format!(
                "{}: the base scenario changed since the study in {} started; its results would \
                 mix the two: start afresh with another --out, or put the scenario back",
                study.scenario_file.display(),
                out.display()
            )));
        }
        for (field, digest) in now["inputs"].as_object().into_iter().flatten() {
            if record["inputs"][field] != *digest {
                return Err(StudyError::Files(format!(
                    "{}: the file {} (the base scenario's `{field}`) changed since the study in {} \
                     started; its results would mix the two: start afresh with another --out, or \
                     put the file back",
                    study.scenario_file.display(),
                    digest["file"].as_str().unwrap_or("?"),
                    out.display()
                )));
            }
        }
        let rows = results::read_csv(&journal_path, &schema)?;
        check_journal(&rows, &design, options.shard, &journal_path.display())?;
        rows
    } else {
        if options.resume && out.join("results.csv").exists() {
            return Err(StudyError::Files(format!(
                "{} holds the results of a study but no journal.csv: there is nothing to \
                 resume; choose another --out, or remove the folder to run the study again",
                out.display()
            )));
        }
        if journal_path.exists() || out.join("results.csv").exists() {
            return Err(StudyError::Files(format!(
                "{} already holds a study: add --resume to continue it, or choose another --out",
                out.display()
            )));
        }
        Vec::new()
    };
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    // Results of an earlier attempt would no longer be those of the journal.
    for name in ["results.csv", "results.parquet"] {
        match std::fs::remove_file(out.join(name)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(io(&out.join(name), e))
            }
            _ => {}
        }
    }
    let record = crate::pretty(&study_record(study, &design));
    std::fs::write(out.join("study.json"), record).map_err(|e| io(&out.join("study.json"), e))?;
    let kept: Vec<ResultRow> = kept;
    let done: std::collections::HashSet<u64> = kept.iter().map(|r| r.run).collect();
    let journal = Mutex::new(
        Journal::create(&journal_path, &schema, &kept).map_err(|e| io(&journal_path, e))?,
    );
    let timings_path = out.join("timings.csv");
    let timings =
        Mutex::new(timings_file(&timings_path, options.resume).map_err(|e| io(&timings_path, e))?);
    let series = options.keep_series.then(|| out.join("series"));
    if let Some(dir) = &series {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    }
    let finished = std::sync::atomic::AtomicU64::new(done.len() as u64);
    let pool =
        rayon::ThreadPoolBuilder::new().num_threads(options.jobs.max(1)).build().map_err(|e| {
            StudyError::Design(format!("cannot start {} worker threads: {e}", options.jobs))
        })?;
    let todo = (0..total)
        .into_par_iter()
        .map(|k| shard.index + k * shard.count)
        .filter(|i| !done.contains(i));
    pool.install(|| {
        todo.try_for_each(|i| -> Result<(), StudyError> {
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let started = Instant::now();
            let plan = design.run(i);
            let row = match measure(study, &plan, series.as_deref()) {
                Ok(row) => row,
                Err(StudyError::InvalidRun { .. }) => ResultRow {
                    run: i,
                    parameters: plan.values,
                    metrics: vec![f64::NAN; schema.metrics.len()],
                    violations: 0,
                    status: INVALID.to_string(),
                    within_limits: false,
                },
                Err(e) => return Err(e),
            };
            let seconds = started.elapsed().as_secs_f64();
            journal.lock().expect("journal lock").append(&row).map_err(|e| io(&journal_path, e))?;
            use std::io::Write;
            writeln!(timings.lock().expect("timings lock"), "{i},{seconds}")
                .map_err(|e| io(&timings_path, e))?;
            progress(finished.fetch_add(1, Ordering::Relaxed) + 1, total);
            Ok(())
        })
    })?;
    drop(journal);
    let mut rows = results::read_csv(&journal_path, &schema)?;
    rows.sort_by_key(|r| r.run);
    let interrupted = (rows.len() as u64) < total;
    // Results files are those of a finished study: a script that finds results.csv must not
    // take a part for the whole.
    if !interrupted {
        write_results(out, &schema, &rows)?;
    }
    let invalid: Vec<&ResultRow> = rows.iter().filter(|r| r.status == INVALID).collect();
    let first_invalid = match invalid.first() {
        Some(row) => match measure(study, &design.run(row.run), None) {
            Err(StudyError::InvalidRun { message, .. }) => Some(message),
            _ => None,
        },
        None => None,
    };
    Ok(Outcome {
        runs: total,
        done: rows.len() as u64,
        resumed: done.len() as u64,
        failed: rows.iter().filter(|r| !r.within_limits).count() as u64,
        invalid: invalid.len() as u64,
        first_invalid,
        interrupted,
    })
}

/// Refuses a journal whose rows are not exactly some of this shard's runs of the design, each
/// once, with the design's parameter values: a row given twice, a run beyond the design or of
/// another shard (the folder of shard 0/2 resumed as 1/2), values that are not the run's.
fn check_journal(
    rows: &[ResultRow],
    design: &Design,
    shard: Shard,
    journal: &dyn std::fmt::Display,
) -> Result<(), StudyError> {
    let refuse = |row: &ResultRow, why: String| {
        StudyError::Files(format!("{journal}: run {}: {why}", row.run))
    };
    let mut seen = std::collections::HashSet::new();
    for row in rows {
        if row.run >= design.len() {
            let why = format!("the study's design has runs 0 to {}", design.len() - 1);
            return Err(refuse(row, why));
        }
        if !shard.takes(row.run) {
            return Err(refuse(
                row,
                format!(
                    "not a run of shard {}/{}: this folder holds another shard's runs; resume \
                     it with its own --shard",
                    shard.index, shard.count
                ),
            ));
        }
        if !seen.insert(row.run) {
            return Err(refuse(row, "given twice".to_string()));
        }
        let plan = design.run(row.run);
        let same = |a: &f64, b: &f64| a.to_bits() == b.to_bits() || a == b;
        if row.parameters.len() != plan.values.len()
            || !row.parameters.iter().zip(&plan.values).all(|(a, b)| same(a, b))
        {
            let why = format!(
                "parameters {:?}, but the design's run has {:?}",
                row.parameters, plan.values
            );
            return Err(refuse(row, why));
        }
    }
    Ok(())
}

fn timings_file(path: &Path, append: bool) -> std::io::Result<std::fs::File> {
    use std::io::Write;
    let exists = path.exists();
    let mut file =
        std::fs::OpenOptions::new().create(true).append(true).truncate(false).open(path)?;
    if !(append && exists) {
        file.set_len(0)?;
        writeln!(file, "run,wall_time_s")?;
    }
    Ok(file)
}

/// Writes `results.csv` and `results.parquet` (rows sorted by run).
fn write_results(out: &Path, schema: &Schema, rows: &[ResultRow]) -> Result<(), StudyError> {
    let csv_path = out.join("results.csv");
    results::write_csv(&csv_path, schema, rows)
        .map_err(|e| StudyError::Files(format!("cannot write {}: {e}", csv_path.display())))?;
    results::write_parquet(&out.join("results.parquet"), schema, rows)
}

/// Joins the results of shards (each a study's `--out` directory) into `out`: the same
/// `results.csv`, `results.parquet` and `study.json` as one unsharded run of the study, and the
/// shards' timings. Refuses shards of different studies, runs given twice, rows that are not
/// the design's (a run beyond it, parameter values not the run's), an `out` that holds another
/// study, and, unless `partial`, shards that do not hold every run of the design once (naming
/// the missing runs). A partial merge says so in its `study.json` (`"partial"`, the missing
/// runs as ranges `[first, last]`).
pub fn merge(shards: &[PathBuf], out: &Path, partial: bool) -> Result<u64, StudyError> {
    let files = |e: String| StudyError::Files(e);
    let mut study_json: Option<(PathBuf, String)> = None;
    let mut rows: Vec<ResultRow> = Vec::new();
    let mut timings = String::from("run,wall_time_s\n");
    let mut schema: Option<Schema> = None;
    for dir in shards {
        let path = dir.join("study.json");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| files(format!("{}: {e}", path.display())))?;
        match &study_json {
            Some((first, t)) if *t != text => {
                return Err(files(format!(
                    "{} and {} are shards of different studies",
                    first.display(),
                    path.display()
                )))
            }
            Some(_) => {}
            None => {
                let record: Value = serde_json::from_str(&text)
                    .map_err(|e| files(format!("{}: {e}", path.display())))?;
                schema = Some(schema_from_record(&record, &path)?);
                study_json = Some((path.clone(), text));
            }
        }
        let schema = schema.as_ref().expect("set with the first shard");
        let journal = dir.join("journal.csv");
        rows.extend(results::read_csv(&journal, schema)?);
        if let Ok(t) = std::fs::read_to_string(dir.join("timings.csv")) {
            timings.extend(t.lines().skip(1).map(|l| format!("{l}\n")));
        }
    }
    let (Some((_, text)), Some(schema)) = (study_json, schema) else {
        return Err(StudyError::Design("give at least one shard directory".into()));
    };
    rows.sort_by_key(|r| r.run);
    if let Some(w) = rows.windows(2).find(|w| w[0].run == w[1].run) {
        return Err(files(format!("run {} is in more than one shard", w[0].run)));
    }
    let record: Value =
        serde_json::from_str(&text).map_err(|e| files(format!("study.json: {e}")))?;
    let study = study_from_record(&record, &shards[0].join("study.json"))?;
    let design = Design::new(&study)?;
    check_journal(&rows, &design, Shard::ALL, &"a shard's journal")?;
    let missing: Vec<u64> = {
        let mut held = rows.iter().map(|r| r.run).peekable();
        (0..design.len())
            .filter(|&i| {
                if held.peek() == Some(&i) {
                    held.next();
                    false
                } else {
                    true
                }
            })
            .collect()
    };
    if !missing.is_empty() && !partial {
        let shown: Vec<String> = missing.iter().take(20).map(u64::to_string).collect();
        let more = if missing.len() > 20 {
            format!(" and {} more", missing.len() - 20)
        } else {
            String::new()
        };
        return Err(files(format!(
            "the shards hold {} of the study's {} runs; missing: {}{more}. Merge every shard once \
             it has finished, or give --partial to merge what there is",
            rows.len(),
            design.len(),
            shown.join(", ")
        )));
    }
    // Another study's folder is not replaced.
    if let Ok(existing) = std::fs::read_to_string(out.join("study.json")) {
        let same_study = serde_json::from_str::<Value>(&existing)
            .is_ok_and(|e| e["study"] == record["study"] && e["runs"] == record["runs"]);
        if !same_study {
            return Err(files(format!(
                "{} holds another study: choose another --out",
                out.display()
            )));
        }
    }
    let text = if missing.is_empty() {
        text
    } else {
        let mut record = record.clone();
        record["partial"] = json!(true);
        // As ranges `[first, last]`: a few lines however large the design.
        let mut ranges: Vec<[u64; 2]> = Vec::new();
        for &run in &missing {
            match ranges.last_mut() {
                Some(last) if last[1] + 1 == run => last[1] = run,
                _ => ranges.push([run, run]),
            }
        }
        record["missing_runs"] = json!(ranges);
        crate::pretty(&record)
    };
    std::fs::create_dir_all(out)
        .map_err(|e| files(format!("cannot create {}: {e}", out.display())))?;
    let write = |name: &str, contents: &str| {
        std::fs::write(out.join(name), contents)
            .map_err(|e| files(format!("cannot write {}: {e}", out.join(name).display())))
    };
    write("study.json", &text)?;
    write("timings.csv", &timings)?;
    let journal = out.join("journal.csv");
    results::write_csv(&journal, &schema, &rows)
        .map_err(|e| files(format!("cannot write {}: {e}", journal.display())))?;
    write_results(out, &schema, &rows)?;
    Ok(rows.len() as u64)
}

/// The results' columns from a `study.json` record (the study is read again from it).
fn schema_from_record(record: &Value, path: &Path) -> Result<Schema, StudyError> {
    let study = study_from_record(record, path)?;
    schema(&study)
}

/// The study a `study.json` record was made from.
pub fn study_from_record(record: &Value, path: &Path) -> Result<Study, StudyError> {
    let files = |e: &dyn std::fmt::Display| StudyError::Files(format!("{}: {e}", path.display()));
    let text = serde_json::to_string(&record["study"]).map_err(|e| files(&e))?;
    let study_file = PathBuf::from(record["study_file"].as_str().unwrap_or_default());
    let doc = Document::parse(&study_file, &text).map_err(|e| files(&e))?;
    // The base scenario as it was when the study ran, not as the file is now (or whether it
    // is there at all).
    Study::with_base_scenario(&doc, record["base_scenario"].clone()).map_err(|e| files(&e))
}

/// Writes the scenario of run `index` of the study in `dir` to `file`, with the paths it names
/// made absolute, so that `maglev run FILE` repeats the run.
pub fn show(dir: &Path, index: u64, file: &Path) -> Result<(), StudyError> {
    let path = dir.join("study.json");
    let files = |e: &dyn std::fmt::Display| StudyError::Files(format!("{}: {e}", path.display()));
    let text = std::fs::read_to_string(&path).map_err(|e| files(&e))?;
    let record: Value = serde_json::from_str(&text).map_err(|e| files(&e))?;
    let study = study_from_record(&record, &path)?;
    let design = Design::new(&study)?;
    if index >= design.len() {
        return Err(StudyError::Design(format!(
            "the study has runs 0 to {}, no run {index}",
            design.len() - 1
        )));
    }
    let mut scenario = scenario_json(&study, &design.run(index))?;
    let base = study.scenario_file.parent().unwrap_or(Path::new("."));
    let absolute = |v: &mut Value| {
        if let Some(p) = v.as_str() {
            let joined = base.join(p);
            *v =
                Value::from(std::fs::canonicalize(&joined).unwrap_or(joined).display().to_string());
        }
    };
    for (_, pointer) in crate::study::files_read(&scenario) {
        if let Some(field) = scenario.pointer_mut(&pointer) {
            absolute(field);
        }
    }
    std::fs::write(file, crate::pretty(&scenario))
        .map_err(|e| StudyError::Files(format!("cannot write {}: {e}", file.display())))
}
