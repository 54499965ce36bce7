//! `maglev run SCENARIO [--out DIR]`: simulate, write CSV, summary and figures.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use maglev_report::write_run;
use maglev_sim::run as simulate;
use maglev_sim::Scenario;

use super::{CliError, Finished};

pub fn run(scenario_file: &Path, out: Option<PathBuf>, quiet: bool) -> Result<Finished, CliError> {
    let scenario_path = scenario_file.display();
    let scenario = Scenario::read(scenario_file)?;
    let out_dir = out.unwrap_or_else(|| {
        let stem = scenario_file.file_stem().map_or("run".into(), |s| s.to_os_string());
        PathBuf::from("out").join(stem)
    });
    let show = !quiet && std::io::stderr().is_terminal();
    let mut last = -1i64;
    let mut progress = |f: f64| {
        let pct = (f * 100.0) as i64;
        if show && pct != last {
            last = pct;
            let bar = "#".repeat((pct / 4) as usize);
            eprint!("\r[{bar:<25}] {pct:3}%");
            if pct >= 100 {
                eprintln!();
            }
        }
    };
    let started = std::time::Instant::now();
    let output = simulate(&scenario, &mut progress)
        .map_err(|e| CliError(format!("{scenario_path}: {e}")))?;
    let elapsed = started.elapsed();
    let written = write_run(&out_dir, &scenario, &output)
        .map_err(|e| CliError(format!("cannot write the results: {e}")))?;
    let mut lines = vec![format!(
        "{}: simulated {:.3} s in {:.3} s ({} rows)",
        scenario_path,
        output.record.last_row().map_or(0.0, |r| r[0]),
        elapsed.as_secs_f64(),
        output.record.len()
    )];
    for p in &written {
        lines.push(format!("wrote {}", p.display()));
    }
    super::print_stdout(&lines.join("\n"))?;
    match output.error {
        Some(e) => Err(CliError(format!(
            "{scenario_path}: {e} (what was computed up to then is in {})",
            out_dir.display()
        ))),
        None if output.violations.is_empty() => Ok(Finished::Fine),
        None => {
            for v in &output.violations {
                eprintln!("maglev: warning: {scenario_path}: {v}");
            }
            eprintln!(
                "maglev: {scenario_path}: the run finished, but the vehicle broke {} limit(s); \
                 see {}",
                output.violations.len(),
                out_dir.join("summary.json").display()
            );
            Ok(Finished::Violations)
        }
    }
}
