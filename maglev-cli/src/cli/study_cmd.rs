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
    if !quiet {
        eprintln!(
            "{}: {} runs ({} from an earlier attempt), {} outside the limits; results in {}",
            study_file.display(),
            outcome.runs,
            outcome.resumed,
            outcome.failed,
            out.join("results.csv").display()
        );
    }
    Ok(Finished::Fine)
}

/// `maglev study merge DIR... --out DIR`.
pub fn merge(shards: &[PathBuf], out: &Path, partial: bool) -> Result<Finished, CliError> {
    let rows = maglev_study::merge(shards, out, partial)?;
    eprintln!("merged {rows} runs from {} shards into {}", shards.len(), out.display());
    Ok(Finished::Fine)
}

/// `maglev study show DIR --run I --scenario-out FILE`.
pub fn show(dir: &Path, run: u64, scenario_out: &Path) -> Result<Finished, CliError> {
    maglev_study::show(dir, run, scenario_out)?;
    eprintln!("wrote the scenario of run {run} to {}", scenario_out.display());
    Ok(Finished::Fine)
}
