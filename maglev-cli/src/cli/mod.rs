//! The `maglev` command line, parsed by clap: one subcommand per module, each a function from
//! its parsed arguments to a result. Errors are values ([`CliError`]) that `main` prints, so no
//! subcommand panics on bad input. Paths stay `OsString`s (`PathBuf`), so any path the system
//! accepts works, UTF-8 or not.

#[cfg(feature = "codegen")]
mod codegen_cmd;
mod design_cmd;
mod dynamics_cmd;
mod magnet_table_cmd;
mod run_cmd;

use std::ffi::OsString;
use std::fmt;
use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

/// Exit codes, as `maglev --help` lists them.
const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  failure: a bad input file, a run that stopped early or was interrupted, an output that
     cannot be written
  2  usage: unknown command or option, missing or malformed argument
  3  the run finished, but the vehicle broke a physical limit (summary.json lists them)";

/// Simulates the magnetic levitation conveyor vehicle of Van Goethem, Schober and Henneberger and
/// derives the equations of motion of any vehicle geometry.
#[derive(Debug, Parser)]
#[command(name = "maglev", version, after_help = EXIT_CODES, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate a scenario; write timeseries.csv, summary.json and figures into a directory.
    #[command(
        after_help = "Example:\n  maglev run scenarios/straight-ride.json --out out/straight-ride"
    )]
    Run {
        /// The scenario file (JSON).
        scenario: PathBuf,
        /// Directory for the results [default: out/NAME, NAME the scenario file name without
        /// its extension].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// No progress bar and no list of the files written.
        #[arg(long)]
        quiet: bool,
    },
    /// Evaluate M, k, g (paper eq. 2) and the point kinematics at one state; print JSON.
    #[command(
        after_help = "Example:\n  maglev dynamics --geometry geometry/conveyor.json --state state.json --engine tape"
    )]
    Dynamics {
        /// The geometry file (JSON).
        #[arg(long, value_name = "FILE")]
        geometry: PathBuf,
        /// The state file (JSON): Y, Yd, optional load, forces and g0.
        #[arg(long, value_name = "FILE")]
        state: PathBuf,
        /// The engine [default: generated where code was generated for the geometry, else tape].
        #[arg(long, value_enum)]
        engine: Option<EngineChoice>,
    },
    /// Generate the Rust dynamics of a geometry; print a summary of operation counts.
    #[command(
        after_help = "Example:\n  maglev codegen --geometry geometry/conveyor.json --out conveyor.rs"
    )]
    Codegen {
        /// The geometry file (JSON).
        #[arg(long, value_name = "FILE")]
        geometry: PathBuf,
        /// Where to write the code [default: standard output, the summary on standard error].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Name of the generated type.
        #[arg(long, value_name = "NAME", default_value = "Vehicle")]
        type_name: String,
    },
    /// Design the levitation controller: operating point, open-loop poles, gains, closed-loop
    /// poles.
    #[command(after_help = "Example:\n  maglev design scenarios/straight-ride.json --json")]
    Design {
        /// The scenario file (JSON).
        scenario: PathBuf,
        /// Print the design as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Tabulate the hybrid magnet from its magnetic equivalent circuit.
    #[command(
        after_help = "Example:\n  maglev magnet-table --circuit circuit.json --out my-magnet.json"
    )]
    MagnetTable {
        /// Circuit parameters (JSON; every field optional, and an optional `grid`) [default:
        /// the default design].
        #[arg(long, value_name = "FILE")]
        circuit: Option<PathBuf>,
        /// Where to write the table: JSON, or a CSV grid if the name ends in `.csv` [default:
        /// JSON on standard output].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
}

/// The dynamics engines of `maglev dynamics`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum EngineChoice {
    /// Code generated at build time (only for the geometry it was generated from).
    Generated,
    /// The same derivation evaluated at run time, for any geometry.
    Tape,
    /// The hand-written engine.
    Reference,
}

/// A failure of a command that ran (exit code 1): a bad input file, a failed run, an output
/// that cannot be written. Usage errors are clap's (exit code 2).
#[derive(Debug)]
pub struct CliError(pub String);

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl<E: std::error::Error> From<E> for CliError {
    fn from(e: E) -> Self {
        CliError(e.to_string())
    }
}

/// How a command that did not fail ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Finished {
    /// Everything as it should be (exit code 0).
    Fine,
    /// A run finished, but the vehicle broke a physical limit (exit code 3).
    Violations,
}

/// Runs the command line `args` (with the program name first) and returns the process's exit
/// code; help, version and usage errors are printed by clap.
pub fn run(args: impl IntoIterator<Item = OsString>) -> i32 {
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = e.exit_code();
            // Help and --version go to stdout, usage errors to stderr. Help that cannot be
            // written (stdout full) is a failure, not a success that printed nothing.
            return match e.print() {
                Err(io) if code == 0 && io.kind() != std::io::ErrorKind::BrokenPipe => {
                    eprint_line(&format!("maglev: cannot write to stdout: {io}"));
                    1
                }
                _ => code,
            };
        }
    };
    let fine = |result: Result<(), CliError>| result.map(|()| Finished::Fine);
    let result = match cli.command {
        Command::Run { scenario, out, quiet } => run_cmd::run(&scenario, out, quiet),
        Command::Dynamics { geometry, state, engine } => {
            fine(dynamics_cmd::run(&geometry, &state, engine))
        }
        #[cfg(feature = "codegen")]
        Command::Codegen { geometry, out, type_name } => {
            fine(codegen_cmd::run(&geometry, out.as_deref(), &type_name))
        }
        #[cfg(not(feature = "codegen"))]
        Command::Codegen { .. } => Err(CliError(
            "this maglev was built without the `codegen` feature; rebuild it with that feature \
             to generate code"
                .into(),
        )),
        Command::Design { scenario, json } => fine(design_cmd::run(&scenario, json)),
        Command::MagnetTable { circuit, out } => {
            fine(magnet_table_cmd::run(circuit.as_deref(), out.as_deref()))
        }
    };
    match result {
        Ok(Finished::Fine) => 0,
        Ok(Finished::Violations) => 3,
        Err(e) => {
            eprint_line(&format!("maglev: {e}"));
            1
        }
    }
}

/// Writes `text` and a newline to stderr, as one line: a control character in it (a line break
/// in a file name or a JSON key, say) is written escaped. A stderr that cannot be written (closed,
/// or `2>/dev/full`) is ignored: `eprintln!` would panic there.
pub fn eprint_line(text: &str) {
    use std::io::Write;
    let line: String = text
        .chars()
        .map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() })
        .collect();
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// Writes `contents` to the file `path` whole or not at all: into a temporary file beside it,
/// renamed over it when complete, so that a write that fails (a full disk) leaves an earlier
/// file as it was, and a reader never sees half of one. A path that is not a regular file (a
/// symbolic link, `/dev/stdout`, a pipe) is written directly.
pub fn write_file(path: &std::path::Path, contents: &str) -> Result<(), CliError> {
    use std::io::Write;
    let cannot = |e: std::io::Error| CliError(format!("cannot write {}: {e}", path.display()));
    let regular = match std::fs::symlink_metadata(path) {
        Ok(m) => m.file_type().is_file(),
        Err(_) => true,
    };
    let Some(name) = path.file_name().filter(|_| regular) else {
        return std::fs::write(path, contents).map_err(cannot);
    };
    let mut partial = OsString::from(".");
    partial.push(name);
    partial.push(format!(".partial-{}", std::process::id()));
    let partial = path.with_file_name(partial);
    let written = std::fs::File::create(&partial)
        .and_then(|mut f| f.write_all(contents.as_bytes()))
        .and_then(|()| std::fs::rename(&partial, path));
    written.map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        cannot(e)
    })
}

/// Writes `text` and a newline to stdout; a closed pipe (`maglev ... | head`) is not an error.
pub fn print_stdout(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError(format!("cannot write to stdout: {e}")))
        }
        _ => Ok(()),
    }
}
