//! Reports of a run: the CSV time series, the summary, the figures.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod json;
pub mod output;
pub mod plot;

pub use json::pretty_json;
