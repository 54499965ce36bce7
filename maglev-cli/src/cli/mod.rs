//! The `maglev` command line, parsed by clap: one subcommand per module, each a function from
//! its parsed arguments to a result. Errors are values ([`CliError`]) that `main` prints, so no
//! subcommand panics on bad input. Paths stay `OsString`s (`PathBuf`), so any path the system
//! accepts works, UTF-8 or not.

#[cfg(feature = "codegen")]
mod codegen_cmd;
mod design_cmd;
mod dynamics_cmd;
mod fmu_cmd;
mod linearize_cmd;
mod magnet_table_cmd;
mod plot_cmd;
mod run_cmd;
mod study_cmd;

use std::ffi::OsString;
use std::fmt;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Exit codes, as `maglev --help` lists them.
const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  failure: a bad input file, a run that stopped early (its state diverged, say) or was
     interrupted, an output that cannot be written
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
    /// Draw chosen columns of one or several runs (run directories, timeseries.csv or a study's
    /// Parquet series) as SVG or PNG, like a scope: a min/max envelope per pixel column.
    #[command(after_help = "Examples:\n  \
        maglev plot out/straight --y 'air_gap.*' --out gaps.png\n  \
        maglev plot out/straight out/curve --y 'voltage.magnet_front_left' --panels --out v.svg\n  \
        maglev plot out/curve --x cm_x --y cm_y --out path.svg\n  \
        maglev plot results/series/run-000003.parquet --y speed,propulsion_force --from 2 --to 4 --out s.png")]
    Plot {
        /// Run directories (their timeseries.csv), CSV files or Parquet files.
        #[arg(required = true, value_name = "RUN")]
        inputs: Vec<PathBuf>,
        /// The columns: names or patterns with `*`, separated by commas.
        #[arg(long, required = true, value_name = "COLUMNS", value_delimiter = ',')]
        y: Vec<String>,
        /// The column on the x axis.
        #[arg(long, value_name = "COLUMN", default_value = "time")]
        x: String,
        /// One panel per column [default: one per unit].
        #[arg(long, conflicts_with = "overlay")]
        panels: bool,
        /// Every column in one panel, whatever its unit.
        #[arg(long)]
        overlay: bool,
        /// Only rows with x from this value on [unit of x, SI].
        #[arg(long, value_name = "X", allow_negative_numbers = true)]
        from: Option<f64>,
        /// Only rows with x up to this value [unit of x, SI].
        #[arg(long, value_name = "X", allow_negative_numbers = true)]
        to: Option<f64>,
        /// The figure's title [default: the runs' names].
        #[arg(long, value_name = "TEXT")]
        title: Option<String>,
        /// The file to write: .svg or .png.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Write the derived equations of motion M(Y), k(Y, Yd) and g as LaTeX, SymPy or
    /// MATLAB/Octave, with the shared intermediates named.
    #[command(after_help = "Examples:\n  \
        maglev equations --geometry geometry/conveyor.json --format sympy --out conveyor.py\n  \
        maglev equations --geometry geometry/sprung-conveyor.json --format latex --out sprung.tex\n  \
        maglev equations --geometry geometry/conveyor.json --format matlab --out conveyor_equations.m")]
    Equations {
        /// The geometry file (JSON).
        #[arg(long, value_name = "FILE")]
        geometry: PathBuf,
        /// The language of the formulas.
        #[arg(long, value_enum)]
        format: FormulaChoice,
        /// Where to write them [default: standard output].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Design the levitation controller: operating point, open-loop poles, gains, closed-loop
    /// poles, and the eigenvalues of the sampled closed loop.
    ///
    /// The gains are designed on the continuous model; the controller runs at its sample rate
    /// with one sample of delay, a DT1 velocity estimate and a P-T1 set-point filter. The
    /// eigenvalues z of that sampled loop (with the linearised plant, discretised with
    /// zero-order hold) are printed with |z| and ln z / T_s. If one has |z| >= 1 the poles are
    /// refused (exit code 1), naming them and the slower poles that would do; `maglev run`
    /// refuses such a scenario too. A stable loop that decays at less than half the rate of
    /// the slowest requested pole gets a warning.
    #[command(after_help = "Example:\n  maglev design scenarios/straight-ride.json --json")]
    Design {
        /// The scenario file (JSON).
        scenario: PathBuf,
        /// Print the design as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Linearise the whole vehicle (every body, every magnet's voltage equation) where the
    /// scenario has taken it; print A, B, C and the eigenvalues of A.
    ///
    /// The state is Y (the coordinates, the joint coordinates of a multibody vehicle), Yd and
    /// the coils' current linkages; the inputs are the coil voltages, the outputs the air gaps.
    /// A, B and C are the plant's exact Jacobian: the CAS's derivatives of M, k and g chained
    /// with those of the magnets, stops, drive and guideway.
    /// Refused if at that time a head's controller is off or a stop is touched.
    ///
    /// With `--loop`, `--inputs`, `--outputs` or `--out`, a linear model of the inputs and
    /// outputs chosen (`linmod` style): its modes with damping, frequency and the states that
    /// take part; with `--out DIR` also its matrices as CSV, Bode and step responses as CSV and
    /// figures.
    #[command(after_help = "Examples:\n  \
        maglev linearize scenarios/sprung-straight-ride.json --at 4.8 --json\n  \
        maglev linearize scenarios/straight-ride.json --at 1.9 --loop closed --inputs set_point \\\n      \
        --outputs 'air_gap.*,voltage.magnet_front_left' --out lin\n  \
        maglev linearize scenarios/straight-ride.json --at 1.9 --inputs force.magnet_front_left.z \\\n      \
        --outputs z,vertical_acceleration")]
    Linearize {
        /// The scenario file (JSON).
        scenario: PathBuf,
        /// The time of the operating point in seconds (the scenario is simulated up to it;
        /// default: the scenario's end).
        #[arg(long, value_name = "TIME", allow_negative_numbers = true)]
        at: Option<f64>,
        /// Print the matrices as JSON.
        #[arg(long)]
        json: bool,
        /// Open loop (the plant, continuous time), closed with every head's sampled controller
        /// (discrete time, at the controllers' sample rate), or the closed loop's continuous
        /// approximation.
        #[arg(long = "loop", value_enum, value_name = "LOOP")]
        loop_kind: Option<LoopChoice>,
        /// The inputs, by name or pattern, separated by commas: voltage.HEAD, force.POINT.x|y|z,
        /// propulsion_force; closed loop also set_point, set_point.HEAD [default: voltage.*].
        #[arg(long, value_name = "INPUTS", value_delimiter = ',')]
        inputs: Vec<String>,
        /// The outputs: any state, air_gap.HEAD, lateral_offset.HEAD, speed,
        /// vertical_acceleration; closed loop also voltage.HEAD [default: air_gap.*].
        #[arg(long, value_name = "OUTPUTS", value_delimiter = ',')]
        outputs: Vec<String>,
        /// Write the model, its modes, Bode and step responses (CSV, JSON, figures) into DIR.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// The step responses' length in seconds [default: five time constants of the slowest
        /// decaying mode, or three of the fastest growing one, within 10 ms to 10 s].
        #[arg(long, value_name = "SECONDS", requires = "out")]
        step_time: Option<f64>,
    },
    /// Export a scenario as a Functional Mock-up Unit (FMI 2.0 or 3.0) for Simulink, Modelica
    /// tools or FMPy.
    ///
    /// `--model plant` (Model Exchange and Co-Simulation): the vehicle of the scenario's
    /// geometry with its magnets' voltage equations, stops, drive and guideway. States: Y, Yd
    /// and the coils' current linkages. Inputs: every coil voltage and the drive's total force.
    /// Outputs: air gaps, lateral offsets, coil currents, speed, position and attitude.
    /// Parameters: the load and every number of the scenario file. A stop reached or left is a
    /// state event; directional derivatives are exact. `--model closed-loop`
    /// (Co-Simulation): the whole scenario with its controllers and timeline, stepped in
    /// multiples of the controller's sample; its outputs are the columns `maglev run` records.
    #[command(
        after_help = "Example:\n  maglev fmu scenarios/straight-ride.json --out plant.fmu\n\nThe \
                      FMU's binary is built with `cargo build --release -p maglev-fmu-abi`."
    )]
    Fmu {
        /// The scenario file (JSON).
        scenario: PathBuf,
        /// Where to write the FMU.
        #[arg(long, value_name = "FILE.fmu")]
        out: PathBuf,
        /// The version of the standard: 2 or 3.
        #[arg(long, default_value = "2")]
        fmi: String,
        /// What the FMU holds: `plant` (the controllers are the importer's) or `closed-loop`.
        #[arg(long, default_value = "plant")]
        model: String,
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
    /// Run a design study: a scenario many times over a grid or random draws of its numbers;
    /// one row of metrics per run in results.csv and results.parquet.
    #[command(after_help = STUDY_HELP)]
    Study(StudyArgs),
}

const STUDY_HELP: &str = "\
Examples:
  maglev study studies/load-envelope.json --out out/load-envelope --jobs 2
  maglev study studies/load-envelope.json --out out/shard-0 --shard 0/4
  maglev study merge out/shard-0 out/shard-1 out/shard-2 out/shard-3 --out out/merged
  maglev study show out/load-envelope --run 17 --scenario-out run-17.json

Without --shard, a Slurm job array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT) or a
Kubernetes Indexed Job (JOB_COMPLETION_INDEX, with --shard-count) chooses the shard.
The study file format: docs/studies.md.";

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct StudyArgs {
    #[command(subcommand)]
    action: Option<StudyAction>,
    /// The study file (JSON).
    #[arg(required = true)]
    study: Option<PathBuf>,
    /// Directory for the results.
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// Runs at a time [default: the number of CPUs].
    #[arg(long, value_name = "J", value_parser = clap::value_parser!(u16).range(1..))]
    jobs: Option<u16>,
    /// Take only the runs with index mod N = K.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// The number of shards of a Kubernetes Indexed Job (its completions).
    #[arg(long, value_name = "N")]
    shard_count: Option<u64>,
    /// Continue a study that was stopped, keeping the runs it finished.
    #[arg(long)]
    resume: bool,
    /// Also write every run's time series: DIR/series/run-NNNNNN.parquet, one Parquet dataset
    /// with a `run` column (a line's: DIR/series/VEHICLE/run-NNNNNN.parquet, one per vehicle).
    #[arg(long)]
    keep_series: bool,
    /// No progress bar and no closing line.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum StudyAction {
    /// Join the results directories of a study's shards into one, equal to an unsharded run.
    Merge {
        /// The shards' results directories.
        #[arg(required = true, value_name = "DIR")]
        shards: Vec<PathBuf>,
        /// Directory for the merged results.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Merge what the shards hold even if runs of the design are missing (study.json then
        /// says `"partial": true` and lists them).
        #[arg(long)]
        partial: bool,
    },
    /// Write out the scenario of one run of a study, to repeat it with `maglev run`.
    Show {
        /// The study's results directory.
        dir: PathBuf,
        /// The run's index.
        #[arg(long, value_name = "I")]
        run: u64,
        /// Where to write the scenario.
        #[arg(long, value_name = "FILE")]
        scenario_out: PathBuf,
    },
}

/// The loops of `maglev linearize --loop`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum LoopChoice {
    /// The plant alone, continuous time.
    Open,
    /// The plant with every head's sampled controller, discrete time.
    Closed,
    /// The closed loop's continuous approximation: the controllers' law without sampling,
    /// delay or velocity filter.
    ClosedContinuous,
}

/// The languages of `maglev equations`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FormulaChoice {
    /// A LaTeX document (amsmath).
    Latex,
    /// A Python module of SymPy expressions, with `evaluate(values)`.
    Sympy,
    /// A MATLAB/Octave function file `[M, k, g] = NAME_equations(Y, Yd, p, F)`.
    Matlab,
}

/// The dynamics engines of `maglev dynamics`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum EngineChoice {
    /// Code generated at build time (only for the geometry it was generated from).
    Generated,
    /// The same derivation evaluated at run time, for any geometry.
    Tape,
    /// The same derivation compiled to machine code at run time, for any geometry.
    Compiled,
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
        Command::Plot { inputs, y, x, panels, overlay, from, to, title, out } => {
            let layout = match (panels, overlay) {
                (true, _) => maglev_report::Layout::PerColumn,
                (_, true) => maglev_report::Layout::Overlay,
                _ => maglev_report::Layout::ByUnit,
            };
            let request = maglev_report::ScopeRequest {
                inputs,
                columns: y,
                x,
                layout,
                from: None,
                to: None,
                title,
            };
            fine(plot_cmd::run(request, from, to, &out))
        }
        #[cfg(feature = "codegen")]
        Command::Equations { geometry, format, out } => {
            fine(codegen_cmd::equations(&geometry, format, out.as_deref()))
        }
        #[cfg(not(feature = "codegen"))]
        Command::Equations { .. } => Err(CliError(
            "this maglev was built without the `codegen` feature; rebuild it with that feature \
             to write the equations"
                .into(),
        )),
        Command::Design { scenario, json } => fine(design_cmd::run(&scenario, json)),
        Command::Linearize { scenario, at, json, loop_kind, inputs, outputs, out, step_time } => {
            if loop_kind.is_none() && inputs.is_empty() && outputs.is_empty() && out.is_none() {
                fine(linearize_cmd::run(&scenario, at, json))
            } else {
                let mut request = maglev_sim::LinearModelRequest {
                    kind: match loop_kind {
                        Some(LoopChoice::Closed) => maglev_sim::LoopKind::Closed,
                        Some(LoopChoice::ClosedContinuous) => {
                            maglev_sim::LoopKind::ClosedContinuous
                        }
                        _ => maglev_sim::LoopKind::Open,
                    },
                    ..Default::default()
                };
                if !inputs.is_empty() {
                    request.inputs = inputs;
                }
                if !outputs.is_empty() {
                    request.outputs = outputs;
                }
                fine(linearize_cmd::model(&scenario, at, &request, json, out.as_deref(), step_time))
            }
        }
        Command::Fmu { scenario, out, fmi, model } => {
            fine(fmu_cmd::run(&scenario, &out, &fmi, &model))
        }
        Command::MagnetTable { circuit, out } => {
            fine(magnet_table_cmd::run(circuit.as_deref(), out.as_deref()))
        }
        Command::Study(args) => match args.action {
            Some(StudyAction::Merge { shards, out, partial }) => {
                study_cmd::merge(&shards, &out, partial)
            }
            Some(StudyAction::Show { dir, run, scenario_out }) => {
                study_cmd::show(&dir, run, &scenario_out)
            }
            None => study_cmd::run(args),
        },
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
pub fn write_file(path: &std::path::Path, contents: impl AsRef<[u8]>) -> Result<(), CliError> {
    let contents = contents.as_ref();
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
        .and_then(|mut f| f.write_all(contents))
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

/// How a command that writes results answers SIGINT and SIGTERM. Until it begins to write
/// ([`Interrupt::writing`]), a signal ends the process at once with `message` (nothing was
/// written; and a read blocked on a pipe that no one writes, a FIFO given as an input, would
/// never look at a flag). From then on a signal only raises [`Interrupt::stop`], which the
/// command polls, so that what it computed is kept and its staging is cleaned up.
pub struct Interrupt {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    writing: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Interrupt {
    /// Installs the handler. Only the first handler of a process can be set: a second command
    /// in one process (tests do not do that) would not be interruptible.
    pub fn install(message: String) -> Interrupt {
        use std::sync::atomic::{AtomicBool, Ordering};
        use std::sync::Arc;
        let stop = Arc::new(AtomicBool::new(false));
        let writing = Arc::new(AtomicBool::new(false));
        let (flag, begun) = (Arc::clone(&stop), Arc::clone(&writing));
        let _ = ctrlc::set_handler(move || {
            if begun.load(Ordering::SeqCst) {
                flag.store(true, Ordering::SeqCst);
            } else {
                eprint_line(&format!("maglev: {message}"));
                std::process::exit(1);
            }
        });
        Interrupt { stop, writing }
    }

    /// From now on a signal stops the command rather than the process.
    pub fn writing(&self) {
        self.writing.store(true, std::sync::atomic::Ordering::SeqCst);
    }

    /// The flag a signal raises once the command writes.
    pub fn stop(&self) -> &std::sync::atomic::AtomicBool {
        &self.stop
    }
}
