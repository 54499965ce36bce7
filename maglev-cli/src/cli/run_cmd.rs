//! `maglev run SCENARIO [--out DIR]`: simulate, write CSV, summary and figures.
//!
//! The results are written into a fresh directory beside DIR and renamed into place whole at
//! the end, under a lock file: an existing DIR is replaced as a whole (no stale files of an
//! earlier run), two runs into one DIR never mix (the second refuses), and a run that cannot
//! write finds out before it simulates. The rows go to `timeseries.csv` in that directory as
//! they are computed (`maglev_sim::Simulation::run` into a `maglev_report::RunWriter`), so the
//! memory a run takes does not grow with its duration. SIGINT and SIGTERM stop the simulation
//! at the next controller sample; what was computed is written, with `"status":
//! "interrupted"`.

use std::ffi::OsString;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use maglev_report::RunWriter;
use maglev_sim::{RunControl, RunError, Scenario, Simulation};

use super::{CliError, Finished, Interrupt};

pub fn run(scenario_file: &Path, out: Option<PathBuf>, quiet: bool) -> Result<Finished, CliError> {
    let scenario_path = scenario_file.display();
    // The handler comes first: a signal that arrives once the staging directory and the lock
    // exist must reach the code that removes them (the default action would leave both).
    let interrupt = Interrupt::install(format!(
        "{scenario_path}: interrupted while reading the inputs; nothing was written"
    ));
    let document = maglev_geometry::Document::read(scenario_file)?;
    if maglev_sim::is_line(&document) {
        let line = maglev_sim::LineScenario::from_document(&document)?;
        return run_line(&line, out, quiet, interrupt);
    }
    let scenario = Scenario::from_document(&document)?;
    refuse_figures_beyond_memory(&scenario)?;
    warn_of_an_unstable_whole_loop(&scenario);
    let out_dir = out.unwrap_or_else(|| default_out(scenario_file));
    let (stop, staging) = begin_writing(&interrupt, &out_dir)?;
    let progress = ProgressBar::new(quiet);
    let progress = |f: f64| progress.show(f);
    let started = std::time::Instant::now();
    let named = |e: &dyn std::fmt::Display| named(&scenario_path.to_string(), e);
    let mut sim = Simulation::new(&scenario).map_err(|e| named(&e))?;
    let mut writer = RunWriter::new(staging.path(), &scenario).map_err(cannot_write)?;
    let control = RunControl::new().interrupt_on(stop).progress(&progress);
    let output = sim.run(&mut writer, &control).map_err(|e| match e {
        RunError::Sink(e) => cannot_write(e),
        e => named(&e),
    })?;
    let elapsed = started.elapsed();
    let (end_time, rows) = (output.air_gaps.end_time, writer.rows());
    let written = writer.finish(&output).map_err(cannot_write)?;
    staging.commit()?;
    let mut lines = vec![format!(
        "{}: simulated {:.3} s in {:.3} s ({} rows) on the {} engine: {}",
        scenario_path,
        end_time.unwrap_or(0.0),
        elapsed.as_secs_f64(),
        rows,
        output.engine.name(),
        maglev_sim::engine_reason(&scenario, output.engine)
    )];
    for p in &written {
        let name = p.file_name().unwrap_or_default();
        lines.push(format!("wrote {}", out_dir.join(name).display()));
    }
    if !quiet {
        super::print_stdout(&lines.join("\n"))?;
    }
    // Every broken limit of a run that finished (a run that stopped says why in its one line
    // of error; summary.json lists its violations).
    for v in output.violations.iter().filter(|_| output.error().is_none()) {
        super::eprint_line(&format!("maglev: warning: {scenario_path}: {v}"));
    }
    if let Some(w) = output.design.sampled_loop_warning() {
        super::eprint_line(&format!(
            "maglev: warning: {scenario_path}: field `controller.poles`: {w}"
        ));
    }
    if let Some(t) = output.interrupted() {
        return Err(CliError(format!(
            "{scenario_path}: interrupted at t = {} s; what was computed up to then is in {}",
            maglev_geometry::Seconds(t),
            out_dir.display()
        )));
    }
    match output.error() {
        Some(e) => Err(CliError(format!(
            "{scenario_path}: {e} (what was computed up to then is in {})",
            out_dir.display()
        ))),
        None if output.violations.is_empty() => Ok(Finished::Fine),
        None => {
            super::eprint_line(&format!(
                "maglev: {scenario_path}: the run finished, but the vehicle broke {} limit(s); \
                 see {}",
                output.violations.len(),
                out_dir.join("summary.json").display()
            ));
            Ok(Finished::Violations)
        }
    }
}

/// From here a signal stops the simulation rather than the process: the results directory is
/// staged under its lock, and the flag a signal sets is returned with it.
fn begin_writing<'a>(
    interrupt: &'a Interrupt,
    out_dir: &Path,
) -> Result<(&'a std::sync::atomic::AtomicBool, Staging), CliError> {
    interrupt.writing();
    Ok((interrupt.stop(), Staging::begin(out_dir)?))
}

fn cannot_write(e: std::io::Error) -> CliError {
    CliError(format!("cannot write the results: {e}"))
}

/// `out/STEM` for the scenario file `STEM.json`.
fn default_out(scenario_file: &Path) -> PathBuf {
    let stem = scenario_file.file_stem().map_or("run".into(), |s| s.to_os_string());
    PathBuf::from("out").join(stem)
}

/// A bar on the terminal with the fraction of a run done (nothing when quiet or not on a
/// terminal).
struct ProgressBar {
    show: bool,
    last: std::cell::Cell<i64>,
}

impl ProgressBar {
    fn new(quiet: bool) -> ProgressBar {
        ProgressBar { show: !quiet && std::io::stderr().is_terminal(), last: (-1).into() }
    }

    fn show(&self, fraction: f64) {
        let pct = (fraction * 100.0) as i64;
        if self.show && pct != self.last.get() {
            self.last.set(pct);
            let bar = "#".repeat((pct / 4) as usize);
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r[{bar:<25}] {pct:3}%");
            if pct >= 100 {
                let _ = writeln!(err);
            }
        }
    }
}

/// `maglev run` of a line of vehicles: each vehicle's results (its rows, summary and figures,
/// as a run of it alone writes them) in a directory of its name under DIR, and the line's
/// `summary.json` (every vehicle's status, the spans) and figure (`line.svg`, `line.png`:
/// every vehicle's track position, smallest air gap and rail deflection) in DIR.
fn run_line(
    line: &maglev_sim::LineScenario,
    out: Option<PathBuf>,
    quiet: bool,
    interrupt: Interrupt,
) -> Result<Finished, CliError> {
    let scenario_path = line.file().display().to_string();
    // Every vehicle's figures keep their rows until the line ends: the bound is the sum.
    let kept: f64 = line.vehicles().iter().map(|v| figure_memory(&v.scenario)).sum();
    if kept > maglev_report::MAX_FIGURE_VALUES {
        return Err(CliError(format!(
            "{scenario_path}: field `figures`: the figures of the line's {} vehicles would keep \
             up to {kept:.2e} numbers, more than {:.0e}: set \"figures\": \"none\" (the rows \
             stream to each vehicle's timeseries.csv all the same), or lower `output_rate`",
            line.vehicles().len(),
            maglev_report::MAX_FIGURE_VALUES
        )));
    }
    for v in line.vehicles() {
        warn_of_an_unstable_whole_loop(&v.scenario);
    }
    let out_dir = out.unwrap_or_else(|| default_out(line.file()));
    let (stop, staging) = begin_writing(&interrupt, &out_dir)?;
    let progress = ProgressBar::new(quiet);
    let progress = |f: f64| progress.show(f);
    let started = std::time::Instant::now();
    let mut run = maglev_sim::Line::new(line).map_err(|e| match e {
        // `PATH: vehicle `NAME`: reason`, the path once.
        maglev_sim::SetupError::Vehicle { name, source } => {
            let CliError(text) = named(&scenario_path, &source);
            let reason = text.strip_prefix(&format!("{scenario_path}: ")).unwrap_or(&text);
            CliError(format!("{scenario_path}: vehicle `{name}`: {reason}"))
        }
        e => named(&scenario_path, &e),
    })?;
    let mut writers = Vec::with_capacity(line.vehicles().len());
    for v in line.vehicles() {
        let dir = staging.path().join(&v.name);
        writers.push(RunWriter::new(&dir, &v.scenario).map_err(cannot_write)?);
    }
    let control = RunControl::new().interrupt_on(stop).progress(&progress);
    let output = {
        let mut sinks: Vec<&mut dyn maglev_sim::RowSink> =
            writers.iter_mut().map(|w| w as _).collect();
        run.run(&mut sinks, &control).map_err(|e| match e {
            RunError::Sink(e) => cannot_write(e),
            e => named(&scenario_path, &e),
        })?
    };
    let elapsed = started.elapsed();
    let rows: u64 = writers.iter().map(RunWriter::rows).sum();
    let mut written = Vec::new();
    let mut figure_rows = Vec::with_capacity(writers.len());
    for (writer, (name, o)) in writers.into_iter().zip(&output.vehicles) {
        let (files, rows) = writer.finish_with_figure_rows(o).map_err(cannot_write)?;
        written.extend(files);
        figure_rows.push((name.as_str(), rows));
    }
    let vehicles: Vec<(&str, &maglev_sim::TimeSeries)> =
        figure_rows.iter().map(|(name, rows)| (*name, rows)).collect();
    let line_figures =
        maglev_report::line_figures(&vehicles, staging.path(), true).map_err(cannot_write)?;
    let summary_path = staging.path().join("summary.json");
    let text = serde_json::to_string_pretty(&maglev_report::line_summary(line, &output))
        .map_err(|e| CliError(format!("cannot write the line's summary: {e}")))?;
    std::fs::write(&summary_path, text + "\n").map_err(cannot_write)?;
    staging.commit()?;
    let end_time = output.vehicles.first().and_then(|(_, o)| o.air_gaps.end_time);
    let mut lines = vec![format!(
        "{}: simulated a line of {} vehicles for {:.3} s in {:.3} s ({} rows)",
        scenario_path,
        output.vehicles.len(),
        end_time.unwrap_or(0.0),
        elapsed.as_secs_f64(),
        rows,
    )];
    lines.push(format!("wrote {}", out_dir.join("summary.json").display()));
    for file in line_figures.iter().filter_map(|p| p.file_name()) {
        lines.push(format!("wrote {}", out_dir.join(file).display()));
    }
    for (name, _) in &output.vehicles {
        let files =
            written.iter().filter(|p| p.parent().and_then(Path::file_name) == Some(name.as_ref()));
        lines.push(format!("wrote {} files into {}", files.count(), out_dir.join(name).display()));
    }
    if !quiet {
        super::print_stdout(&lines.join("\n"))?;
    }
    let mut broken = 0;
    for (name, o) in &output.vehicles {
        for v in o.violations.iter().filter(|_| o.error().is_none()) {
            super::eprint_line(&format!("maglev: warning: {scenario_path}: vehicle `{name}`: {v}"));
            broken += 1;
        }
    }
    match &output.stop {
        maglev_sim::StopReason::Interrupted { at } => Err(CliError(format!(
            "{scenario_path}: interrupted at t = {} s; what was computed up to then is in {}",
            maglev_geometry::Seconds(*at),
            out_dir.display()
        ))),
        maglev_sim::StopReason::Failed(e) => Err(CliError(format!(
            "{scenario_path}: {e} (what was computed up to then is in {})",
            out_dir.display()
        ))),
        _ if broken == 0 => Ok(Finished::Fine),
        _ => {
            super::eprint_line(&format!(
                "maglev: {scenario_path}: the run finished, but the vehicles broke {broken} \
                 limit(s); see {}",
                out_dir.join("summary.json").display()
            ));
            Ok(Finished::Violations)
        }
    }
}

/// An error of setting up or running `scenario_path`, named by it unless it names it itself
/// (the start of a tree, the engine).
fn named(scenario_path: &str, e: &dyn std::fmt::Display) -> CliError {
    let text = e.to_string();
    if text.starts_with(scenario_path) {
        CliError(text)
    } else {
        CliError(format!("{scenario_path}: {text}"))
    }
}

/// One policy with `maglev design`, which refuses poles whose closed loop on the whole vehicle
/// is unstable: a run of them is simulated (what such a loop does is worth seeing: it grows
/// into the stops), with the same finding as a warning first. Other refusals of the design are
/// the simulation's own, later.
fn warn_of_an_unstable_whole_loop(scenario: &Scenario) {
    let Ok(design) = maglev_sim::controller_design(scenario) else { return };
    use maglev_sim::LinearisationError::{UnstableOnSpans, UnstableWholeLoop};
    if let Err(e @ (UnstableWholeLoop { .. } | UnstableOnSpans { .. })) =
        maglev_sim::check_whole_loop(scenario, &design)
    {
        super::eprint_line(&format!(
            "maglev: warning: {e} (`maglev design` refuses these poles; simulated all the same)"
        ));
    }
}

/// The rows stream to `timeseries.csv`, but the figures keep some of them: bounded in the
/// run's length, not in its columns ([`maglev_report::figure_memory_bound`]).
fn refuse_figures_beyond_memory(scenario: &Scenario) -> Result<(), CliError> {
    let kept = figure_memory(scenario);
    if kept > maglev_report::MAX_FIGURE_VALUES {
        let rows = (scenario.duration() * scenario.output_rate()).floor() + 1.0;
        return Err(CliError(format!(
            "{}: field `figures`: the figures of {rows:.0} rows of {} support magnets would \
             keep up to {kept:.2e} numbers, more than {:.0e}: set \"figures\": \"none\" (the \
             rows stream to timeseries.csv all the same), or lower `output_rate`",
            scenario.file().display(),
            support_magnets(scenario),
            maglev_report::MAX_FIGURE_VALUES
        )));
    }
    Ok(())
}

/// The most numbers the figures of a run of `scenario` keep
/// ([`maglev_report::figure_memory_bound`]; none without figures).
fn figure_memory(scenario: &Scenario) -> f64 {
    if scenario.figures() == maglev_sim::Figures::None {
        return 0.0;
    }
    let rows = (scenario.duration() * scenario.output_rate()).floor() + 1.0;
    let joints = scenario.geometry().coordinate_count() - 6;
    maglev_report::figure_memory_bound(scenario.figures(), rows, support_magnets(scenario) + joints)
}

fn support_magnets(scenario: &Scenario) -> usize {
    let points = scenario.geometry().points().iter();
    points.filter(|p| p.kind == maglev_geometry::PointKind::SupportMagnet).count()
}

/// A results directory being written: a staging directory beside the target and a lock file
/// that keeps a second run out. Dropped without [`Staging::commit`], it removes both and
/// leaves the target as it was.
struct Staging {
    target: PathBuf,
    staging: PathBuf,
    lock: PathBuf,
}

/// A file or directory beside `target`, named after it: `.NAME.SUFFIX`.
fn beside(target: &Path, suffix: &str) -> PathBuf {
    let mut name = OsString::from(".");
    name.push(target.file_name().unwrap_or_default());
    name.push(suffix);
    target.with_file_name(name)
}

impl Staging {
    fn begin(target: &Path) -> Result<Staging, CliError> {
        // `DIR/.` is DIR (renaming `DIR/.` fails, after the simulation).
        let target: PathBuf = target.components().collect();
        let target = target.as_path();
        if target.file_name().is_none() {
            return Err(CliError(format!(
                "--out {}: not a directory name that results can be written under",
                target.display()
            )));
        }
        let parent =
            target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent)
            .map_err(|e| CliError(format!("cannot create {}: {e}", parent.display())))?;
        if target.exists() && !target.is_dir() {
            return Err(CliError(format!(
                "--out {}: exists and is not a directory",
                target.display()
            )));
        }
        let lock = beside(target, ".lock");
        let staged = Staging::lock(target, lock)?;
        // Under the lock: no other run changes DIR while it is looked at.
        if target.is_dir() {
            if let Some(stranger) = not_results(target)? {
                return Err(CliError(format!(
                    "--out {}: the directory exists and holds `{}`, which no run writes; \
                     refusing to replace it (remove it, or choose another directory)",
                    target.display(),
                    stranger.to_string_lossy()
                )));
            }
        }
        std::fs::create_dir(&staged.staging)
            .map_err(|e| CliError(format!("cannot create {}: {e}", staged.staging.display())))?;
        Ok(staged)
    }

    /// Takes the lock file `lock` of `target`; the staging directory is named, not made.
    fn lock(target: &Path, lock: PathBuf) -> Result<Staging, CliError> {
        let parent =
            target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::OpenOptions::new().write(true).create_new(true).open(&lock).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                CliError(format!(
                    "another run is writing into {} (lock file {}); if none is, remove that file",
                    target.display(),
                    lock.display()
                ))
            } else {
                CliError(format!("cannot write into {}: {e}", parent.display()))
            }
        })?;
        let staging = beside(target, &format!(".partial-{}", std::process::id()));
        let staged = Staging { target: target.to_path_buf(), staging, lock };
        let _ = std::fs::remove_dir_all(&staged.staging);
        Ok(staged)
    }

    fn path(&self) -> &Path {
        &self.staging
    }

    /// Puts the staged directory in the target's place (the old one, if any, is removed).
    fn commit(self) -> Result<(), CliError> {
        let old = beside(&self.target, &format!(".old-{}", std::process::id()));
        let replaced = self.target.exists();
        if replaced {
            std::fs::rename(&self.target, &old)
                .map_err(|e| CliError(format!("cannot replace {}: {e}", self.target.display())))?;
        }
        std::fs::rename(&self.staging, &self.target).map_err(|e| {
            CliError(format!(
                "cannot move the results from {} to {}: {e}",
                self.staging.display(),
                self.target.display()
            ))
        })?;
        if replaced {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        // After a commit the staging directory is gone already; after a failure it goes.
        let _ = std::fs::remove_dir_all(&self.staging);
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// The first entry of the directory `dir` that a run does not write (a results directory holds
/// `timeseries.csv`, `summary.json` and figures, `*.svg` and `*.png`), if there is one: a
/// directory of other files (`--out scenarios`, say) is not replaced whole.
fn not_results(dir: &Path) -> Result<Option<OsString>, CliError> {
    let cannot = |e: std::io::Error| CliError(format!("--out {}: {e}", dir.display()));
    let mut names: Vec<(OsString, bool)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(cannot)? {
        let entry = entry.map_err(cannot)?;
        let is_file = entry.file_type().map_err(cannot)?.is_file();
        names.push((entry.file_name(), is_file));
    }
    names.sort();
    let vehicles = line_directories(dir);
    for (name, is_file) in names {
        let results = if is_file {
            is_result_file(&name)
        } else {
            // A vehicle's directory of a line's results: named in the line's summary, and
            // holding result files alone.
            let inner = dir.join(&name);
            let named = name.to_str().is_some_and(|n| vehicles.iter().any(|v| v == n));
            named && inner.is_dir() && !inner.is_symlink() && all_results(&inner)?
        };
        if !results {
            return Ok(Some(name));
        }
    }
    Ok(None)
}

/// The vehicles' directories that the line's `summary.json` in `dir` names, if there is one.
fn line_directories(dir: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else { return Vec::new() };
    let Ok(summary) = serde_json::from_str::<serde_json::Value>(&text) else { return Vec::new() };
    let vehicles = summary.get("vehicles").and_then(|v| v.as_array());
    vehicles
        .into_iter()
        .flatten()
        .filter_map(|v| v.get("directory").and_then(|d| d.as_str()).map(str::to_string))
        .collect()
}

/// True if the directory `dir` holds result files alone.
fn all_results(dir: &Path) -> Result<bool, CliError> {
    let cannot = |e: std::io::Error| CliError(format!("--out {}: {e}", dir.display()));
    for entry in std::fs::read_dir(dir).map_err(cannot)? {
        let entry = entry.map_err(cannot)?;
        if !(entry.file_type().map_err(cannot)?.is_file() && is_result_file(&entry.file_name())) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Whether a run writes files of this name.
fn is_result_file(name: &std::ffi::OsStr) -> bool {
    let name = Path::new(name);
    name == Path::new("timeseries.csv")
        || name == Path::new("summary.json")
        || name.extension().is_some_and(|e| e == "svg" || e == "png")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_directory_of_results_is_replaced() {
        let dir = std::env::temp_dir().join(format!("maglev-not-results-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(not_results(&dir).unwrap(), None);
        for name in ["timeseries.csv", "summary.json", "air_gaps.svg", "air_gaps.png"] {
            std::fs::write(dir.join(name), "").unwrap();
        }
        assert_eq!(not_results(&dir).unwrap(), None);
        std::fs::write(dir.join("straight-ride.json"), "{}").unwrap();
        assert_eq!(not_results(&dir).unwrap(), Some("straight-ride.json".into()));
        std::fs::remove_file(dir.join("straight-ride.json")).unwrap();
        // A vehicle's directory of results is a line's, if the line's summary names it; one
        // with anything else is not.
        std::fs::create_dir(dir.join("first")).unwrap();
        std::fs::write(dir.join("first/timeseries.csv"), "").unwrap();
        assert_eq!(not_results(&dir).unwrap(), Some("first".into()));
        let summary = r#"{ "vehicles": [ { "name": "first", "directory": "first" } ] }"#;
        std::fs::write(dir.join("summary.json"), summary).unwrap();
        assert_eq!(not_results(&dir).unwrap(), None);
        std::fs::write(dir.join("first/notes.txt"), "").unwrap();
        assert_eq!(not_results(&dir).unwrap(), Some("first".into()));
        std::fs::remove_dir_all(dir.join("first")).unwrap();
        std::fs::create_dir(dir.join("more.svg")).unwrap();
        std::fs::write(dir.join("more.svg/notes.txt"), "").unwrap();
        assert_eq!(not_results(&dir).unwrap(), Some("more.svg".into()));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
