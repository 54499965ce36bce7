//! `maglev fmu SCENARIO --out FILE.fmu [--model plant|closed-loop]`: a scenario as an FMI 2.0
//! Functional Mock-up Unit, by `maglev_fmu::export`.

use std::path::{Path, PathBuf};

use maglev_fmu::{export, ExportOptions, FmiVersion, ModelKind};

use super::CliError;

/// The file name of the FMU binary that `cargo build --release -p maglev-fmu-abi` makes.
const BINARY: &str = "libmaglev_fmu_abi.so";

/// The FMU binary: `MAGLEV_FMU_BINARY`, else the one beside this executable (both are built
/// into the same target folder). Whether it is there is `export`'s to say, after the scenario
/// was read: a bad scenario is the first thing to hear of.
fn binary() -> Result<PathBuf, CliError> {
    if let Some(path) = std::env::var_os("MAGLEV_FMU_BINARY") {
        return Ok(PathBuf::from(path));
    }
    let exe = std::env::current_exe()
        .map_err(|e| CliError(format!("cannot find this executable's folder: {e}")))?;
    Ok(exe.parent().map_or_else(|| PathBuf::from(BINARY), |dir| dir.join(BINARY)))
}

pub fn run(scenario: &Path, out: &Path, fmi: &str, model: &str) -> Result<(), CliError> {
    let fmi = match fmi {
        "2" | "2.0" => FmiVersion::Two,
        "3" | "3.0" => FmiVersion::Three,
        other => return Err(CliError(format!("`--fmi {other}`: give 2 or 3"))),
    };
    let model = match model {
        "plant" => ModelKind::Plant,
        "closed-loop" => ModelKind::ClosedLoop,
        other => return Err(CliError(format!("`--model {other}`: give `plant` or `closed-loop`"))),
    };
    let options = ExportOptions { fmi, model, binary: binary()? };
    let made = export(scenario, &options, out)?;
    super::print_stdout(&format!(
        "wrote {}: the {} as FMI {} {}, {} variables, {} states, {} event indicators, GUID {}",
        out.display(),
        model.name(),
        fmi.name(),
        if model == ModelKind::Plant {
            "Model Exchange and Co-Simulation"
        } else {
            "Co-Simulation"
        },
        made.variables,
        made.states,
        made.event_indicators,
        made.guid
    ))
}
