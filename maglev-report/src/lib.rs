//! What a run leaves on disk: the time series as CSV, the run summary as JSON, and the
//! figures (the paper's Figs. 10-17 and more) as SVG and PNG, drawn with `plotters` and an
//! embedded font so that the same run gives byte-identical files on any machine.
//!
//! [`write_run`] writes all of it for a run kept in memory, [`RunWriter`] for a run whose rows
//! it receives as they are computed (`maglev_sim::Simulation::run`; the CSV row by row, the
//! summary's statistics and a bounded choice of rows for the figures, [`FigureRecord`], so that
//! memory does not grow with the run); [`csv()`], [`summary`] and the figure sets
//! ([`straight_ride_figures`], [`curve_ride_figures`], [`magnet_figures`]) are the parts.
//! [`Figure`] and [`FigureGrid`] draw any time series; [`scope`] draws chosen columns of
//! recorded runs read back from disk ([`TableFile`]: CSV or Parquet), for `maglev plot`.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod analysis;
mod figure_record;
mod json;
mod linear;
mod output;
mod plot;
mod scope;
mod study_figures;
mod tables;

pub use analysis::{design_json, linearisation_json};
pub use figure_record::{
    figure_memory_bound, figure_quantities, FigureRecord, EXACT_ROWS, MAX_FIGURE_VALUES,
    MIN_BUCKETS,
};
pub use json::pretty_json;
pub use linear::{bode_frequencies, linear_model_json, npz, write_linear_model};
pub use output::{csv, line_summary, summary, write_run, CsvWriter, RunWriter, SETTLING_BAND};
pub use plot::{
    curve_ride_figures, curve_ride_figures_with, default_closeups, downsample_min_max, format_tick,
    guideway_polylines, line_figure, line_figures, magnet_figures, multibody_figures, nice_axis,
    nice_range, nice_ticks, rail_deflection_figures, straight_ride_figures,
    straight_ride_figures_with, tick_step, Axis, Cell, CloseUp, Color, CurveRideOptions, Figure,
    FigureGrid, Focus, Legend, LineStyle, Polyline, RectMark, Series, Step, StraightRideOptions,
    Style,
};
pub use plot::{suspension_figures, MeasureError, RideMeasures};
pub use scope::{scope, Layout, ScopeError, ScopeFigure, ScopeRequest};
pub use study_figures::{figure_file_stem, study_figures, MetricFigure, StudyFigureSpec};
pub use tables::TableFile;
