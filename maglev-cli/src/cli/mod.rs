//! The `maglev` command line: argument parsing and the subcommands.
//!
//! Each subcommand is a function from parsed arguments to a result; errors are values
//! ([`CliError`]) that `main` prints, so no subcommand panics on bad input.

#[cfg(feature = "codegen")]
mod codegen_cmd;
mod design_cmd;
mod dynamics_cmd;
mod magnet_table_cmd;
mod run_cmd;

use std::fmt;

/// An error of the command line: a usage error (exit code 2) or a failure (exit code 1).
#[derive(Debug)]
pub enum CliError {
    /// Wrong arguments.
    Usage(String),
    /// The command ran and failed (bad input file, failed run, ...).
    Failed(String),
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m) => write!(f, "{m}\n\n{USAGE}"),
            CliError::Failed(m) => f.write_str(m),
        }
    }
}

impl CliError {
    /// Process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl<E: std::error::Error> From<E> for CliError {
    fn from(e: E) -> Self {
        CliError::Failed(e.to_string())
    }
}

/// Usage text.
pub const USAGE: &str = "\
usage: maglev <command> [options]

commands:
  dynamics --geometry G --state S [--engine generated|tape|reference]
      evaluate M, k, g (paper eq. 2) and the point kinematics at one state; prints JSON
  codegen --geometry G [--out FILE] [--type-name NAME]
      generate the Rust dynamics of a geometry; prints a summary
  run SCENARIO [--out DIR] [--quiet]
      simulate a scenario; writes timeseries.csv, summary.json and figures into DIR
      (default out/<scenario name>)
  design SCENARIO [--json]
      levitation controller design: operating point, open-loop poles, gains, closed-loop poles
  magnet-table [--circuit CIRCUIT.json] [--out FILE]
      look-up table of the hybrid magnet from the magnetic circuit
      (default geometry/hybrid-magnet.json)";

/// Parsed `--flag value` options and positional arguments.
pub struct Args {
    command: String,
    positional: Vec<String>,
    options: Vec<(String, Option<String>)>,
}

impl Args {
    /// Splits raw arguments (without the program name). Flags named in `switches` take no
    /// value.
    pub fn parse(raw: &[String], switches: &[&str]) -> Result<Args, CliError> {
        let mut it = raw.iter();
        let command = it.next().ok_or_else(|| CliError::Usage("no command given".into()))?.clone();
        let mut positional = Vec::new();
        let mut options = Vec::new();
        while let Some(a) = it.next() {
            if let Some(name) = a.strip_prefix("--") {
                if switches.contains(&name) {
                    options.push((name.to_string(), None));
                } else {
                    let v = it
                        .next()
                        .ok_or_else(|| CliError::Usage(format!("option --{name} needs a value")))?;
                    options.push((name.to_string(), Some(v.clone())));
                }
            } else {
                positional.push(a.clone());
            }
        }
        Ok(Args { command, positional, options })
    }

    /// Value of `--name`, if given.
    pub fn value(&self, name: &str) -> Option<&str> {
        self.options.iter().rev().find(|(n, _)| n == name).and_then(|(_, v)| v.as_deref())
    }

    /// Value of a required `--name`.
    pub fn required(&self, name: &str) -> Result<&str, CliError> {
        self.value(name).ok_or_else(|| CliError::Usage(format!("{} needs --{name}", self.command)))
    }

    /// True if switch `--name` was given.
    pub fn flag(&self, name: &str) -> bool {
        self.options.iter().any(|(n, _)| n == name)
    }

    /// Positional arguments after the command.
    pub fn positional(&self) -> &[String] {
        &self.positional
    }

    /// Fails on options not in `known`.
    pub fn only(&self, known: &[&str]) -> Result<(), CliError> {
        for (n, _) in &self.options {
            if !known.contains(&n.as_str()) {
                return Err(CliError::Usage(format!("{}: unknown option --{n}", self.command)));
            }
        }
        Ok(())
    }
}

/// Runs the command line `raw` (without the program name); output goes to stdout.
pub fn run(raw: &[String]) -> Result<(), CliError> {
    let switches = ["json", "quiet", "help"];
    let args = Args::parse(raw, &switches)?;
    match args.command.as_str() {
        "dynamics" => dynamics_cmd::run(&args),
        #[cfg(feature = "codegen")]
        "codegen" => codegen_cmd::run(&args),
        #[cfg(not(feature = "codegen"))]
        "codegen" => Err(CliError::Failed(
            "this maglev was built without the `codegen` feature; rebuild it with that feature \
             to generate code"
                .into(),
        )),
        "run" => run_cmd::run(&args),
        "design" => design_cmd::run(&args),
        "magnet-table" => magnet_table_cmd::run(&args),
        "help" | "--help" | "-h" => {
            println!("{USAGE}");
            Ok(())
        }
        other => Err(CliError::Usage(format!("unknown command `{other}`"))),
    }
}

/// Writes `text` and a newline to stdout; a closed pipe (`maglev ... | head`) is not an error.
pub fn print_stdout(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::Failed(format!("cannot write to stdout: {e}")))
        }
        _ => Ok(()),
    }
}
