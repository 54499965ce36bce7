//! `custom-vehicle`: the six-head carrier of `vehicle.json` on its build-time generated
//! dynamics.
//!
//! - `custom-vehicle --state STATE.json` prints exactly what
//!   `maglev dynamics --geometry vehicle.json --state STATE.json` prints;
//! - `custom-vehicle --scenario SCENARIO.json [--out DIR]` runs the scenario on the generated
//!   engine and prints a summary (per magnet: final air gap and current, extremes, settling
//!   times); with `--out`, also writes the time series, `summary.json` and figures into DIR as
//!   `maglev run` does.
#![forbid(unsafe_code)]

use std::path::Path;
use std::process::ExitCode;

use maglev_report::pretty_json;

const USAGE: &str = "\
usage: custom-vehicle --state STATE.json
       custom-vehicle --scenario SCENARIO.json [--out DIR]";

enum Command<'a> {
    State(&'a str),
    Scenario { file: &'a str, out: Option<&'a str> },
}

fn parse(args: &[String]) -> Result<Command<'_>, String> {
    let mut state = None;
    let mut scenario = None;
    let mut out = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let slot = match a.as_str() {
            "--state" => &mut state,
            "--scenario" => &mut scenario,
            "--out" => &mut out,
            other => return Err(format!("unknown argument `{other}`")),
        };
        *slot = Some(it.next().ok_or_else(|| format!("{a} needs a value"))?.as_str());
    }
    match (state, scenario, out) {
        (Some(s), None, None) => Ok(Command::State(s)),
        (None, Some(file), out) => Ok(Command::Scenario { file, out }),
        (Some(_), Some(_), _) => Err("give either --state or --scenario, not both".into()),
        (Some(_), None, Some(_)) => Err("--out goes with --scenario".into()),
        (None, None, _) => Err("nothing to do".into()),
    }
}

fn run(command: Command<'_>) -> Result<(), String> {
    match command {
        Command::State(file) => {
            let json = custom_vehicle::dynamics(Path::new(file))?;
            print_stdout(&pretty_json(&json))
        }
        Command::Scenario { file, out } => {
            let (scenario, output) = custom_vehicle::simulate(Path::new(file))?;
            if let Some(dir) = out {
                maglev_report::write_run(Path::new(dir), &scenario, &output)
                    .map_err(|e| format!("cannot write to {dir}: {e}"))?;
            }
            print_stdout(&pretty_json(&custom_vehicle::summary(&scenario, &output)))?;
            match output.output.error() {
                Some(e) => Err(format!("{file}: {e}")),
                None => Ok(()),
            }
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let command = match parse(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}\n\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    match run(command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Writes `text` and a newline to stdout; a closed pipe (`custom-vehicle ... | head`) is not an
/// error.
fn print_stdout(text: &str) -> Result<(), String> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(format!("cannot write to stdout: {e}"))
        }
        _ => Ok(()),
    }
}
