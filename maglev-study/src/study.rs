//! The study file: a base scenario, the parameters that vary, how their values are chosen.

use std::path::{Path, PathBuf};

use maglev_geometry::{Document, InputError};
use serde_json::Value;

use crate::pointer;

/// The most runs a study may have (its design is laid out before the first run).
pub const MAX_RUNS: u64 = 10_000_000;

/// A study file as written (docs/studies.md).
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFormat {
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The base scenario, relative to the study file.
    pub scenario: String,
    /// What varies.
    pub parameters: Vec<ParameterFormat>,
    /// How the runs' values are chosen (default `grid`).
    #[serde(default)]
    pub design: DesignFormat,
    /// Pass/fail limits of every run.
    #[serde(default)]
    pub limits: LimitsFormat,
    /// Metrics to draw against the first parameter, beside the margin's figure.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub figures: Vec<FigureFormat>,
}

/// A figure of one metric against the study's first parameter (`METRIC.svg` and `.png`).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FigureFormat {
    /// The metric's column in the results, e.g. `span_amplification`.
    pub metric: String,
    /// A column of the results (a metric or a parameter) whose values are marked on the x axis
    /// by a dashed vertical per line, e.g. `span_critical_speed` against the speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub marks: Option<String>,
}

/// One parameter: a number of the scenario, by JSON Pointer, and its values.
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterFormat {
    /// JSON Pointer (RFC 6901) into the scenario, e.g. `/timeline/1/mass`.
    pub path: String,
    /// The parameter's column in the results (default: its `path`), e.g. `load_mass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Whole numbers only (default: true for `/seed`, else false): a sampling design rounds
    /// its draws to the nearest, a grid's values must be whole.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integer: Option<bool>,
    /// Grid: the values, in order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
    /// Grid: `[from, to]` in `steps` equal steps; sampling: uniform on `[from, to]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[f64; 2]>,
    /// Grid: the number of values over `range` (at least 2; the ends included).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Sampling: the distribution the values are drawn from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distribution: Option<Distribution>,
}

/// A distribution of a sampled parameter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Normal with mean and standard deviation.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        std: f64,
    },
    /// Normal, restricted to `[min, max]`.
    TruncatedNormal {
        /// Mean of the untruncated normal.
        mean: f64,
        /// Standard deviation of the untruncated normal (> 0).
        std: f64,
        /// Lower end.
        min: f64,
        /// Upper end (> min).
        max: f64,
    },
    /// Uniform on `[min, max]`.
    Uniform {
        /// Lower end.
        min: f64,
        /// Upper end (> min).
        max: f64,
    },
}

/// How the runs' values are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum DesignFormat {
    /// Every combination of the parameters' values (the last parameter varies fastest).
    #[default]
    Grid,
    /// `runs` independent random draws.
    MonteCarlo {
        /// Number of runs.
        runs: u64,
        /// Seed of the draws.
        seed: u64,
    },
    /// `runs` draws stratified in every parameter (each parameter's range cut into `runs`
    /// equally likely strata, each stratum used once).
    LatinHypercube {
        /// Number of runs.
        runs: u64,
        /// Seed of the draws.
        seed: u64,
    },
}

/// Limits every run is checked against (columns `within_limits` of the results).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsFormat {
    /// The smallest margin to either stop that a levitating head must keep \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_gap_margin: Option<f64>,
}

/// How a checked parameter takes its values.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Grid values, in order.
    List(Vec<f64>),
    /// Sampled from a distribution.
    Sampled(Distribution),
}

/// A checked parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// JSON Pointer into the scenario.
    pub path: String,
    /// Its column in the results: the study file's `name`, else the path.
    pub column: String,
    /// Whole numbers only (`integer`; by default for `/seed` and every path ending in `/seed`).
    pub integer: bool,
    /// Its values.
    pub values: Values,
}

/// A checked study: the base scenario as JSON, the parameters and the design.
#[derive(Debug, Clone)]
pub struct Study {
    /// The study file.
    pub file: PathBuf,
    /// The study as written (recorded in `study.json`).
    pub format: StudyFormat,
    /// The base scenario's file.
    pub scenario_file: PathBuf,
    /// The base scenario's JSON.
    pub scenario: Value,
    /// The parameters, in file order.
    pub parameters: Vec<Parameter>,
    /// The design.
    pub design: DesignFormat,
    /// The limits.
    pub limits: LimitsFormat,
}

impl Study {
    /// Reads and checks a study file and reads its base scenario's JSON (the scenario of every
    /// run is checked by [`crate::run_study`] before the first run starts).
    pub fn read(path: &Path) -> Result<Study, InputError> {
        Study::from_document(&Document::read(path)?)
    }

    /// Checks a parsed study file (and reads the base scenario it names).
    pub fn from_document(doc: &Document) -> Result<Study, InputError> {
        Study::checked(doc, None)
    }

    /// Checks a parsed study file with the base scenario given as its JSON instead of read from
    /// the file the study names (the scenario a `study.json` record keeps, so that a results
    /// folder moved to another machine can still show its runs).
    pub fn with_base_scenario(
        doc: &Document,
        scenario: serde_json::Value,
    ) -> Result<Study, InputError> {
        Study::checked(doc, Some(scenario))
    }

    fn checked(doc: &Document, scenario: Option<serde_json::Value>) -> Result<Study, InputError> {
        refuse_arrays_for_objects(doc)?;
        let format: StudyFormat = doc.deserialize()?;
        let top = doc.top();
        let scenario_file = maglev_geometry::relative_to(doc.file(), &format.scenario);
        let scenario = match scenario {
            Some(scenario) => scenario,
            None => {
                let scenario = Document::read(&scenario_file)?.value()?;
                refuse_files_read_once(&scenario_file, &scenario)?;
                scenario
            }
        };
        let sampling = format.design != DesignFormat::Grid;
        if let DesignFormat::MonteCarlo { runs, .. } | DesignFormat::LatinHypercube { runs, .. } =
            format.design
        {
            if !(1..=MAX_RUNS).contains(&runs) {
                return Err(top
                    .child("design")
                    .error(format!("runs must be from 1 to {MAX_RUNS}, found {runs}")));
            }
        }
        if format.parameters.is_empty() {
            return Err(top.child("parameters").error("a study needs at least one parameter"));
        }
        let mut parameters = Vec::with_capacity(format.parameters.len());
        for (i, p) in format.parameters.iter().enumerate() {
            let at = top.child("parameters").item(i);
            pointer::tokens(&p.path).map_err(|e| at.child("path").error(e))?;
            if parameters.iter().any(|q: &Parameter| q.path == p.path) {
                return Err(at.child("path").error(format!("`{}` is varied twice", p.path)));
            }
            // The pointer must lead somewhere in the base scenario (its last step may add an
            // optional field); the values themselves are checked run by run.
            let mut probe = scenario.clone();
            pointer::set(&mut probe, &p.path, 0.0).map_err(|e| at.child("path").error(e))?;
            let values = if sampling { sampled(p, &at)? } else { grid_values(p, &at)? };
            let column = match &p.name {
                Some(name) => {
                    let field = at.child("name");
                    let reserved = ["run", "violations", "status", "within_limits"];
                    if name.trim().is_empty() || name.chars().any(char::is_control) {
                        return Err(field.error("a column name needs a printable character"));
                    }
                    if reserved.contains(&name.as_str()) || name.contains('.') {
                        return Err(field.error(format!(
                            "`{name}` is not free: `run`, `violations`, `status`, \
                             `within_limits` and names with a `.` (the metrics') are the \
                             results' own"
                        )));
                    }
                    name.clone()
                }
                None => p.path.clone(),
            };
            if parameters.iter().any(|q: &Parameter| q.column == column) {
                return Err(at
                    .child("name")
                    .error(format!("the column `{column}` is named twice")));
            }
            // `/seed`, and a line's vehicle's own (`/vehicles/1/seed`).
            let integer = p.integer.unwrap_or(p.path.ends_with("/seed"));
            if let (true, Values::List(list)) = (integer, &values) {
                if let Some(x) = list.iter().find(|x| x.fract() != 0.0) {
                    return Err(at.error(format!(
                        "`{}` takes whole numbers (`integer`), and its values include {x}",
                        p.path
                    )));
                }
            }
            parameters.push(Parameter { path: p.path.clone(), column, integer, values });
        }
        if !sampling {
            let runs = parameters.iter().try_fold(1u64, |n, p| match &p.values {
                Values::List(v) => n.checked_mul(v.len() as u64),
                Values::Sampled(_) => Some(n),
            });
            if runs.is_none_or(|n| n > MAX_RUNS) {
                return Err(top.child("parameters").error(format!(
                    "the grid has more than {MAX_RUNS} runs (the product of the parameters' \
                     value counts)"
                )));
            }
        }
        if let Some(margin) = format.limits.min_gap_margin {
            top.child("limits").child("min_gap_margin").non_negative(margin)?;
        }
        Ok(Study {
            file: doc.file().to_path_buf(),
            scenario_file,
            scenario,
            parameters,
            design: format.design,
            limits: format.limits,
            format,
        })
    }

    /// Number of runs of the design.
    pub fn runs(&self) -> u64 {
        match self.design {
            DesignFormat::Grid => self
                .parameters
                .iter()
                .map(|p| match &p.values {
                    Values::List(v) => v.len() as u64,
                    Values::Sampled(_) => 1,
                })
                .product(),
            DesignFormat::MonteCarlo { runs, .. } | DesignFormat::LatinHypercube { runs, .. } => {
                runs
            }
        }
    }
}

/// The files a scenario reads besides itself, by the field that names them (relative to the
/// scenario file, unless absolute): its `geometry`, its magnet's `table` and its rails'
/// measured profile; a line's vehicles' own `geometry` and `magnet.table` too
/// (`vehicles[1].geometry`). Each with its JSON Pointer, for editing.
pub(crate) fn files_read(scenario: &serde_json::Value) -> Vec<(String, String)> {
    let mut fields: Vec<(String, String)> = [
        ("geometry", "/geometry"),
        ("magnet.table", "/magnet/table"),
        ("guideway.irregularity.profile", "/guideway/irregularity/profile"),
    ]
    .map(|(name, pointer)| (name.to_string(), pointer.to_string()))
    .into();
    let vehicles = scenario.get("vehicles").and_then(serde_json::Value::as_array);
    for i in 0..vehicles.map_or(0, Vec::len) {
        fields.push((format!("vehicles[{i}].geometry"), format!("/vehicles/{i}/geometry")));
        fields.push((format!("vehicles[{i}].magnet.table"), format!("/vehicles/{i}/magnet/table")));
    }
    fields.retain(|(_, pointer)| scenario.pointer(pointer).is_some());
    fields
}

/// Refuses a base scenario whose geometry, magnet table or rail profile is not a regular file: every run
/// reads them again (and the study takes their digest), which a pipe (a FIFO, `<(...)`) does
/// not allow, and a read blocked on one ignores Ctrl-C.
fn refuse_files_read_once(
    scenario_file: &Path,
    scenario: &serde_json::Value,
) -> Result<(), InputError> {
    let base = scenario_file.parent().unwrap_or(Path::new("."));
    for (field, pointer) in files_read(scenario) {
        let Some(path) = scenario.pointer(&pointer).and_then(|p| p.as_str()) else { continue };
        if let Ok(metadata) = std::fs::metadata(base.join(path)) {
            if !metadata.is_file() {
                return Err(InputError::new(
                    scenario_file,
                    field,
                    format!(
                        "{path} is not a regular file (a pipe, a device or a directory): a study \
                         reads it again for every run"
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn grid_values(p: &ParameterFormat, at: &maglev_geometry::Field<'_>) -> Result<Values, InputError> {
    if p.distribution.is_some() {
        return Err(at.child("distribution").error(
            "a grid takes `values` or `range` and `steps`; distributions are for sampling designs",
        ));
    }
    match (&p.values, p.range, p.steps) {
        (Some(values), None, None) => {
            if values.is_empty() {
                return Err(at.child("values").error("needs at least one value"));
            }
            if values.len() as u64 > MAX_RUNS {
                return Err(at.child("values").error(format!("more than {MAX_RUNS} values")));
            }
            Ok(Values::List(values.clone()))
        }
        (None, Some([from, to]), Some(steps)) => {
            if !(from.is_finite() && to.is_finite() && from != to) {
                return Err(at.child("range").error(format!(
                    "a grid's range needs two different finite ends, found [{from}, {to}] (for \
                     one value give `values`)"
                )));
            }
            if !(2..=MAX_RUNS).contains(&steps) {
                return Err(at
                    .child("steps")
                    .error(format!("must be from 2 to {MAX_RUNS}, found {steps}")));
            }
            let n = (steps - 1) as f64;
            // The ends are exact; the values between are rounded to 13 significant digits, so
            // that 0 to 100 in 21 steps gives 55 and not 55.00000000000001 (as the magnet
            // table's grid nodes are).
            let values = (0..steps)
                .map(|i| match i {
                    0 => from,
                    i if i == steps - 1 => to,
                    i => round_13(from + (to - from) * i as f64 / n),
                })
                .collect();
            Ok(Values::List(values))
        }
        (None, Some(_), None) => Err(at.child("steps").error("a grid `range` needs `steps`")),
        (None, None, Some(_)) => Err(at.child("range").error("`steps` needs a `range`")),
        (None, None, None) => Err(at.error("give `values`, or `range` and `steps`")),
        _ => Err(at.error("give either `values` or `range` and `steps`, not both")),
    }
}

/// Refuses an array where the study format has an object: serde would read the array's items
/// into the object's fields in order (`"limits": [0.0005]` as a `min_gap_margin`).
fn refuse_arrays_for_objects(doc: &Document) -> Result<(), InputError> {
    let value = doc.value()?;
    let top = doc.top();
    let object = |v: &serde_json::Value, at: maglev_geometry::Field<'_>| {
        if v.is_array() {
            Err(at.error("expected an object, found an array"))
        } else {
            Ok(())
        }
    };
    object(&value, top.clone())?;
    object(&value["limits"], top.child("limits"))?;
    object(&value["design"], top.child("design"))?;
    // An externally tagged design of two kinds reads as "expected value" in serde's words.
    if let Some(kinds) = value["design"].as_object().filter(|d| d.len() != 1) {
        let names: Vec<String> = kinds.keys().map(|k| format!("`{k}`")).collect();
        return Err(top.child("design").error(format!(
            "give one design (`grid`, `monte_carlo` or `latin_hypercube`), found {}: {}",
            kinds.len(),
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        )));
    }
    for (i, p) in value["parameters"].as_array().into_iter().flatten().enumerate() {
        let at = top.child("parameters").item(i);
        object(p, at.clone())?;
        object(&p["distribution"], at.child("distribution"))?;
    }
    Ok(())
}

fn round_13(x: f64) -> f64 {
    format!("{x:.12e}").parse().unwrap_or(x)
}

fn sampled(p: &ParameterFormat, at: &maglev_geometry::Field<'_>) -> Result<Values, InputError> {
    if p.values.is_some() || p.steps.is_some() {
        let key = if p.values.is_some() { "values" } else { "steps" };
        return Err(at.child(key).error(
            "a sampling design draws its values: give `range` (uniform) or `distribution`",
        ));
    }
    let distribution = match (p.range, p.distribution) {
        (Some([min, max]), None) => Distribution::Uniform { min, max },
        (None, Some(d)) => d,
        (Some(_), Some(_)) => {
            return Err(at.error("give either `range` or `distribution`, not both"))
        }
        (None, None) => return Err(at.error("give `range` (uniform) or `distribution`")),
    };
    let field = if p.range.is_some() { at.child("range") } else { at.child("distribution") };
    match distribution {
        Distribution::Normal { std, .. } if !(std > 0.0) => {
            Err(field.error(format!("std must be positive, found {std}")))
        }
        Distribution::TruncatedNormal { std, .. } if !(std > 0.0) => {
            Err(field.error(format!("std must be positive, found {std}")))
        }
        Distribution::TruncatedNormal { min, max, .. } | Distribution::Uniform { min, max }
            if !(min < max) =>
        {
            Err(field.error(format!("min ({min}) must be below max ({max})")))
        }
        Distribution::TruncatedNormal { mean, std, min, max }
            if truncated_mass(mean, std, min, max) < 1e-12 =>
        {
            Err(field.error(format!(
                "[{min}, {max}] lies too far in the tails of the normal ({mean}, {std}) to draw from"
            )))
        }
        d => Ok(Values::Sampled(d)),
    }
}

/// The probability of `[min, max]` under the normal (mean, std).
pub(crate) fn truncated_mass(mean: f64, std: f64, min: f64, max: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    let normal = Normal::new(mean, std).expect("std checked positive");
    normal.cdf(max) - normal.cdf(min)
}
