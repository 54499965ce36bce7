//! Design studies: one scenario run many times with some of its numbers varied, in parallel
//! and sharded across machines, each run reduced to a row of metrics.
//!
//! A study file (docs/studies.md) names a base scenario and its parameters, each a number of
//! the scenario addressed by JSON Pointer (RFC 6901): `/timeline/1/mass`,
//! `/controller/poles/0`, `/seed`. A grid takes every combination of the parameters' values;
//! Monte Carlo and Latin hypercube designs draw them. Every run's values and noise seed are a
//! function of the study and the run's index alone ([`Design::run`]), so results do not depend
//! on threads, shards or the order runs finish in, and merged shards equal one unsharded study
//! byte for byte.
//!
//! Entry points: [`Study::read`], [`run_study`], [`merge`], [`show`].
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod design;
mod error;
mod execute;
mod pointer;
mod results;
mod series;
mod study;

pub use design::{Design, Extreme, RunPlan, MAX_LATIN_HYPERCUBE_RUNS};
pub use error::StudyError;
pub use execute::{
    check_extremes, measure, merge, run_scenario, run_study, scenario_json, schema, show,
    study_from_record, study_record, Options, Outcome, RunScenario, Shard, MAX_JOBS,
};
pub use maglev_sim::RunMetrics;
pub use pointer::set_value as set_pointer;
pub use results::{read_csv, write_csv, write_parquet, ResultRow, Schema};
pub use series::SeriesWriter;
pub use study::{
    DesignFormat, Distribution, FigureFormat, LimitsFormat, Parameter, ParameterFormat, Study,
    StudyFormat, Values, MAX_RUNS,
};

/// JSON as the project writes it: two-space indentation, a final newline.
fn pretty(value: &serde_json::Value) -> String {
    let mut text = serde_json::to_string_pretty(value).expect("a JSON value always serialises");
    text.push('\n');
    text
}
