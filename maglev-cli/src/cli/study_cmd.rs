//! `maglev study`: run a design study (or one shard of it), merge shards, write out the
//! scenario of one run.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use maglev_study::{Options, Shard, Study};

use super::{CliError, Finished, Interrupt};

/// `maglev study STUDY.json --out DIR ...`.
pub fn run(args: super::StudyArgs) -> Result<Finished, CliError> {
    let study_file = args.study.expect("clap requires the study file");
    let out = args.out.expect("clap requires --out");
    let (quiet, resume, keep_series) = (args.quiet, args.resume, args.keep_series);
    let interrupt = Interrupt::install(format!(
        "{}: interrupted while reading the inputs; nothing was written",
        study_file.display()
    ));
    let study = Study::read(&study_file)?;
    let shard = match args.shard {
        Some(text) => Shard::parse(&text).map_err(|e| CliError(format!("--shard {e}")))?,
        None => Shard::from_environment(|name| std::env::var(name).ok(), args.shard_count)?
            .unwrap_or(Shard::ALL),
    };
    let jobs = args
        .jobs
        .map(usize::from)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    interrupt.writing();
    let bar = if quiet || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0).with_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} runs, {eta} left")
                .expect("a valid template"),
        )
    };
    let options = Options { out: out.clone(), jobs, shard, resume, keep_series };
    let outcome = maglev_study::run_study(&study, &options, interrupt.stop(), &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    if outcome.interrupted {
        return Err(CliError(format!(
            "interrupted: {} of {} runs done, kept in {} (no results.csv until every run is \
             done); continue with --resume",
            outcome.done,
            outcome.runs,
            out.join("journal.csv").display()
        )));
    }
    if let Some(first) = &outcome.first_invalid {
        super::eprint_line(&format!(
            "maglev: warning: {} of the runs could not be simulated (status `invalid` in \
             results.csv; `maglev study show` writes one out), the first: {first}",
            outcome.invalid
        ));
    }
    let figures = draw_results(&study.format, &out);
    if !quiet {
        eprintln!(
            "{}: {} runs ({} from an earlier attempt), {} outside the limits; results in {}{figures}",
            study_file.display(),
            outcome.runs,
            outcome.resumed,
            outcome.failed,
            out.join("results.csv").display()
        );
    }
    Ok(Finished::Fine)
}

/// Draws the figures of the results in `out` (`maglev_report::study_figures`): the words that
/// say so for the closing line.
fn draw_results(study: &maglev_study::StudyFormat, out: &Path) -> String {
    let spec = maglev_report::StudyFigureSpec {
        parameters: study
            .parameters
            .iter()
            .map(|p| p.name.clone().unwrap_or_else(|| p.path.clone()))
            .collect(),
        grid: matches!(study.design, maglev_study::DesignFormat::Grid),
        min_gap_margin: study.limits.min_gap_margin,
        metrics: study
            .figures
            .iter()
            .map(|f| maglev_report::MetricFigure {
                metric: f.metric.clone(),
                marks: f.marks.clone(),
            })
            .collect(),
    };
    // The results are written already: a figure that cannot be drawn is a warning, not a
    // failed study.
    let written = match maglev_report::study_figures(&out.join("results.csv"), out, &spec) {
        Ok(written) => written,
        Err(e) => {
            super::eprint_line(&format!(
                "maglev: warning: the study's figures were not drawn: {e}"
            ));
            return String::new();
        }
    };
    let svgs: Vec<String> = written
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    if svgs.is_empty() {
        String::new()
    } else {
        format!(", figures {}", svgs.join(", "))
    }
}

/// `maglev study merge DIR... --out DIR`.
pub fn merge(shards: &[PathBuf], out: &Path, partial: bool) -> Result<Finished, CliError> {
    let rows = maglev_study::merge(shards, out, partial)?;
    // The merged study.json holds the study as written: its parameters, design and limits.
    let record = std::fs::read_to_string(out.join("study.json"))
        .map_err(|e| CliError(format!("{}: {e}", out.join("study.json").display())))?;
    let figures = match serde_json::from_str::<serde_json::Value>(&record)
        .and_then(|v| serde_json::from_value::<maglev_study::StudyFormat>(v["study"].clone()))
    {
        Ok(study) => draw_results(&study, out),
        Err(e) => {
            let file = out.join("study.json");
            super::eprint_line(&format!(
                "maglev: warning: the study's figures were not drawn: {}: field `study`: {e}",
                file.display()
            ));
            String::new()
        }
    };
    eprintln!("merged {rows} runs from {} shards into {}{figures}", shards.len(), out.display());
    Ok(Finished::Fine)
}

/// `maglev study show DIR --run I --scenario-out FILE`.
pub fn show(dir: &Path, run: u64, scenario_out: &Path) -> Result<Finished, CliError> {
    maglev_study::show(dir, run, scenario_out)?;
    eprintln!("wrote the scenario of run {run} to {}", scenario_out.display());
    Ok(Finished::Fine)
}
