//! The `.fmu` archive: the model description, the binary, and the scenario with the files it
//! names in `resources/`.

use std::io::Write;
use std::path::{Path, PathBuf};

use maglev_sim::Scenario;
use zip::write::SimpleFileOptions;

use crate::description::{Description, MODEL_IDENTIFIER};
use crate::model::{FmiVersion, Interface, Model};
use crate::plant::{PlantFmu, SCENARIO_FILE};
use crate::FmuError;

/// What an FMU holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// The vehicle with its magnets, stops, drive and guideway; the controllers are the
    /// importer's ([`PlantFmu`]; Model Exchange and Co-Simulation).
    Plant,
    /// The whole scenario with its controllers and timeline ([`crate::ClosedLoopFmu`];
    /// Co-Simulation).
    ClosedLoop,
}

impl ModelKind {
    /// `plant` or `closed-loop`.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Plant => "plant",
            ModelKind::ClosedLoop => "closed-loop",
        }
    }
}

/// What [`export`] writes.
#[derive(Debug, Clone)]
pub struct ExportOptions {
    /// The version of the standard.
    pub fmi: FmiVersion,
    /// What the FMU holds.
    pub model: ModelKind,
    /// The binary built from `maglev-fmu-abi` (`libmaglev_fmu_abi.so`, which has the
    /// functions of both versions), copied into the archive as `binaries/linux64/maglev.so`
    /// (FMI 2) or `binaries/x86_64-linux/maglev.so` (FMI 3).
    pub binary: PathBuf,
}

/// What [`export`] made.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The GUID of the model description.
    pub guid: String,
    /// Number of variables.
    pub variables: usize,
    /// Number of continuous states.
    pub states: usize,
    /// Number of event indicators.
    pub event_indicators: usize,
}

/// The file in `resources/` that tells the binary which model it is.
pub const MODEL_FILE: &str = "maglev-fmu.json";

/// FNV-1a, 64 bits: the GUID is a digest of the model description, so the same model gives
/// the same GUID (a cryptographic hash is not needed: the GUID only ties a binary's
/// resources to its description).
fn fnv1a(bytes: &[u8], seed: u64) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325 ^ seed, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    })
}

fn guid_of(text: &str) -> String {
    let (a, b) = (fnv1a(text.as_bytes(), 0), fnv1a(text.as_bytes(), 0x9e37_79b9_7f4a_7c15));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// Writes an FMU of the scenario `scenario_file` to `out`. The plant ([`ModelKind::Plant`]):
/// the vehicle with its magnets' voltage equations, stops, drive and guideway; states Y, Yd
/// and the coils' current linkages; inputs the coil voltages and the drive's force; outputs
/// the air gaps, lateral offsets, currents, speed and pose; the load and the scenario's
/// numbers as parameters. The closed loop ([`ModelKind::ClosedLoop`]): the whole scenario,
/// its record's columns as outputs. The archive is written beside `out` and renamed onto it,
/// so a failed export leaves no partial file.
pub fn export(
    scenario_file: &Path,
    options: &ExportOptions,
    out: &Path,
) -> Result<Exported, FmuError> {
    let scenario = Scenario::read(scenario_file).map_err(|e| FmuError::error(e.to_string()))?;
    if options.model == ModelKind::Plant
        && scenario.irregularity().is_some_and(|r| r.joints().is_some())
    {
        return Err(FmuError::error(format!(
            "{}: field `guideway.irregularity.joints`: the plant FMU takes rails without joints \
             only so far (its exact Jacobian has no derivatives of their steps and gaps); export \
             the closed loop (`--model closed-loop`), which runs them",
            scenario_file.display()
        )));
    }
    let binary = std::fs::read(&options.binary).map_err(|e| {
        FmuError::error(format!(
            "{}: cannot read the FMU binary: {e} (build it with `cargo build --release -p \
             maglev-fmu-abi`)",
            options.binary.display()
        ))
    })?;
    // The scenario in resources/, naming its geometry, table and measured rail profile by
    // their names there.
    let mut json = scenario.to_value().clone();
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    let geometry = scenario.geometry_file().to_path_buf();
    let mut carry = |json: &mut serde_json::Value, pointer: &str, path: &Path, stem: &str| {
        let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("json");
        let name = format!("{stem}.{extension}");
        let bytes = std::fs::read(path)
            .map_err(|e| FmuError::error(format!("{}: cannot read it: {e}", path.display())))?;
        files.push((name.clone(), bytes));
        if let Some(slot) = json.pointer_mut(pointer) {
            *slot = serde_json::Value::String(name);
        }
        Ok::<(), FmuError>(())
    };
    carry(&mut json, "/geometry", &geometry, "geometry")?;
    let base = scenario_file.parent().unwrap_or(Path::new("."));
    for (pointer, stem) in
        [("/magnet/table", "magnet-table"), ("/guideway/irregularity/profile", "rail-profile")]
    {
        if let Some(file) = json.pointer(pointer).and_then(|v| v.as_str()) {
            let path = base.join(file);
            carry(&mut json, pointer, &path, stem)?;
        }
    }
    let scenario_text = serde_json::to_string_pretty(&json).expect("JSON serialises");
    // The model as the binary will see it: read from a folder like the archive's resources.
    let staging = tempfile_dir(out)?;
    let result = (|| {
        let resources = staging.join("resources");
        std::fs::create_dir_all(&resources).map_err(|e| io_error(&resources, e))?;
        for (name, bytes) in &files {
            let path = resources.join(name);
            std::fs::write(&path, bytes).map_err(|e| io_error(&path, e))?;
        }
        let path = resources.join(SCENARIO_FILE);
        std::fs::write(&path, &scenario_text).map_err(|e| io_error(&path, e))?;
        let mut plant;
        let closed_loop;
        let (instance, dependencies, step_size): (&dyn Model, _, _) = match options.model {
            ModelKind::Plant => {
                plant =
                    PlantFmu::from_resources(&resources, Interface::ModelExchange, options.fmi)?;
                let dependencies = plant.dependencies();
                let step = plant.max_step();
                (&plant, dependencies, step)
            }
            ModelKind::ClosedLoop => {
                closed_loop = crate::ClosedLoopFmu::from_resources(&resources, options.fmi)?;
                // Outputs at communication points depend on no input (there are none).
                let dependencies = closed_loop
                    .variables()
                    .list
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| matches!(v.role, crate::Role::Column(_)))
                    .map(|(r, _)| (r as u32, Vec::new()))
                    .collect();
                let step = closed_loop.sample_period();
                (&closed_loop, dependencies, step)
            }
        };
        let model_name = scenario_file.file_stem().and_then(|s| s.to_str()).unwrap_or("maglev");
        let description_text = scenario.to_value()["description"].as_str().unwrap_or("");
        let description = Description {
            model_name,
            description: description_text,
            guid: "",
            stop_time: scenario.duration(),
            step_size,
            event_indicators: instance.event_indicator_count(),
            dependencies: &dependencies,
            model_exchange: options.model == ModelKind::Plant,
        };
        let variables = instance.variables();
        let write = match options.fmi {
            FmiVersion::Two => crate::description::fmi2,
            FmiVersion::Three => crate::description::fmi3,
        };
        let guid = guid_of(&write(variables, &description).map_err(xml_error)?);
        let text =
            write(variables, &Description { guid: &guid, ..description }).map_err(xml_error)?;
        let model = serde_json::json!({
            "guid": guid,
            "model": options.model.name(),
            "fmi": options.fmi.name(),
        });
        let partial = staging.join("model.fmu");
        let platform = match options.fmi {
            FmiVersion::Two => "linux64",
            FmiVersion::Three => "x86_64-linux",
        };
        let archive = Archive { description: &text, binary: &binary, platform, files: &files };
        write_zip(&partial, &archive, &scenario_text, &model.to_string())?;
        std::fs::rename(&partial, out).map_err(|e| io_error(out, e))?;
        Ok(Exported {
            guid,
            variables: variables.list.len(),
            states: instance.state_count(),
            event_indicators: instance.event_indicator_count(),
        })
    })();
    let _ = std::fs::remove_dir_all(&staging);
    result
}

fn io_error(path: &Path, e: std::io::Error) -> FmuError {
    FmuError::error(format!("{}: {e}", path.display()))
}

fn xml_error(e: std::io::Error) -> FmuError {
    FmuError::error(format!("writing the model description: {e}"))
}

/// A fresh folder beside `out` (so that the finished archive is renamed, not copied, onto it).
fn tempfile_dir(out: &Path) -> Result<PathBuf, FmuError> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = out.file_name().and_then(|n| n.to_str()).unwrap_or("fmu");
    let dir = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, e))?;
    Ok(dir)
}

/// What goes into the archive besides the scenario.
struct Archive<'a> {
    description: &'a str,
    binary: &'a [u8],
    /// The binaries' folder: `linux64` (FMI 2) or `x86_64-linux` (FMI 3).
    platform: &'a str,
    files: &'a [(String, Vec<u8>)],
}

fn write_zip(path: &Path, archive: &Archive, scenario: &str, model: &str) -> Result<(), FmuError> {
    let file = std::fs::File::create(path).map_err(|e| io_error(path, e))?;
    let mut zip = zip::ZipWriter::new(std::io::BufWriter::new(file));
    // Fixed times: the same model gives the same archive.
    let options = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    let zip_error = |e: zip::result::ZipError| FmuError::error(format!("{}: {e}", path.display()));
    let mut add = |name: &str, bytes: &[u8], mode: u32| -> Result<(), FmuError> {
        zip.start_file(name, options.unix_permissions(mode)).map_err(zip_error)?;
        zip.write_all(bytes).map_err(|e| io_error(path, e))
    };
    add("modelDescription.xml", archive.description.as_bytes(), 0o644)?;
    let binary = format!("binaries/{}/{MODEL_IDENTIFIER}.so", archive.platform);
    add(&binary, archive.binary, 0o755)?;
    add(&format!("resources/{SCENARIO_FILE}"), scenario.as_bytes(), 0o644)?;
    add(&format!("resources/{MODEL_FILE}"), model.as_bytes(), 0o644)?;
    for (name, bytes) in archive.files {
        add(&format!("resources/{name}"), bytes, 0o644)?;
    }
    let writer = zip.finish().map_err(zip_error)?;
    let file = writer.into_inner().map_err(|e| io_error(path, e.into_error()))?;
    file.sync_all().map_err(|e| io_error(path, e))
}
