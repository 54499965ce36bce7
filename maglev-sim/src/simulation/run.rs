//! The run door: [`Simulation::run`] steps the plant from controller sample to controller
//! sample, applies the timeline, records rows into a [`RowSink`], and says how it ended
//! ([`RunOutput`], [`StopReason`]).

use std::sync::atomic::{AtomicBool, Ordering};

use maglev_dynamics::{EngineKind, Vector3, Vector6};
use maglev_plant::control::ControllerDesign;

use super::error::{RunError, SimError};
use super::Simulation;
use crate::columns::{Column, RecordedPoint};
use crate::metrics::RunMetrics;
use crate::scenario::Scenario;
use crate::summary::AirGapSummary;
use crate::timeseries::{RowSink, TimeSeries};
use crate::violations::Violation;

/// Extremes per head, tracked at every controller sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HeadPeaks {
    /// Largest |u| applied \[V\].
    pub peak_voltage: f64,
    /// Largest |i| = |theta| / N \[A\].
    pub peak_current: f64,
    /// Samples at which the amplifier limited the voltage.
    pub limited_samples: u64,
}

/// How a call of [`Simulation::run`] is driven: when it pauses, whether something outside may
/// interrupt it, and whom it tells how far it got. The default runs to the scenario's end.
///
/// ```
/// # use std::sync::atomic::AtomicBool;
/// # use maglev_sim::RunControl;
/// let stop = AtomicBool::new(false); // set by a signal handler, say
/// let control = RunControl::new().interrupt_on(&stop).until(1.5);
/// # let _ = control;
/// ```
#[derive(Clone, Copy, Default)]
pub struct RunControl<'a> {
    pub(super) stop: Option<&'a AtomicBool>,
    pub(super) until: Option<f64>,
    pub(super) progress: Option<&'a dyn Fn(f64)>,
}

impl<'a> RunControl<'a> {
    /// Run to the scenario's end, uninterrupted, telling no one.
    pub fn new() -> RunControl<'a> {
        RunControl::default()
    }

    /// Stop at the next controller sample once `stop` is set (by a signal handler, say): the
    /// rows up to then are kept, a last one is taken at that sample, and the run ends with
    /// [`StopReason::Interrupted`].
    pub fn interrupt_on(self, stop: &'a AtomicBool) -> RunControl<'a> {
        RunControl { stop: Some(stop), ..self }
    }

    /// Pause at the controller sample nearest `time` \[s\] once it has been taken (the
    /// events due then applied, the controllers sampled, its row recorded if one is due), with
    /// [`StopReason::Paused`]; a later [`Simulation::run`] goes on from there, and the rows
    /// of the pieces together are the rows of one whole run. A time at or beyond the
    /// scenario's end runs to the end.
    pub fn until(self, time: f64) -> RunControl<'a> {
        RunControl { until: Some(time), ..self }
    }

    /// Call `report(fraction)` now and then with the fraction of the scenario's samples done
    /// (for a progress bar), and with 1 when the run ends.
    pub fn progress(self, report: &'a dyn Fn(f64)) -> RunControl<'a> {
        RunControl { progress: Some(report), ..self }
    }
}

impl std::fmt::Debug for RunControl<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunControl")
            .field("stop", &self.stop)
            .field("until", &self.until)
            .field("progress", &self.progress.map(|_| "callback"))
            .finish()
    }
}

/// Why a call of [`Simulation::run`] returned.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// The scenario's end was reached.
    Completed,
    /// The time of [`RunControl::until`] was reached; running again goes on.
    Paused {
        /// The sample at which the run paused \[s\].
        at: f64,
    },
    /// The flag of [`RunControl::interrupt_on`] was set.
    Interrupted {
        /// The sample at which the run stopped \[s\].
        at: f64,
    },
    /// The run could not go on: the state diverged, a magnet left its model, a row could not
    /// be recorded. What was computed up to then was recorded.
    Failed(SimError),
}

/// How a run ended, as `summary.json` and a study's results say it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum RunStatus {
    /// It finished and the vehicle broke no physical limit.
    #[default]
    Completed,
    /// It finished, but the vehicle broke a physical limit ([`RunOutput::violations`]).
    Violations,
    /// It was interrupted.
    Interrupted,
    /// It paused at [`RunControl::until`] (only a piece of a run).
    Paused,
    /// An error or a divergence ended it early.
    Stopped,
}

impl RunStatus {
    /// `completed`, `violations`, `interrupted`, `paused` or `stopped`.
    pub fn name(self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Violations => "violations",
            RunStatus::Interrupted => "interrupted",
            RunStatus::Paused => "paused",
            RunStatus::Stopped => "stopped",
        }
    }

    /// How badly a run fared, for the status of several (a line's is its worst vehicle's):
    /// completed 0, violations 1, paused 2, interrupted 3, stopped 4.
    pub fn severity(self) -> u8 {
        match self {
            RunStatus::Completed => 0,
            RunStatus::Violations => 1,
            RunStatus::Paused => 2,
            RunStatus::Interrupted => 3,
            RunStatus::Stopped => 4,
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a run said, also when it stopped early: why it returned, the limits the vehicle
/// broke, and the figures gathered sample by sample. The rows went to the sink.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Why the run returned.
    pub stop: StopReason,
    /// The columns of every row, and the points per-point columns refer to.
    pub columns: Vec<Column>,
    /// The points of per-point columns.
    pub points: Vec<RecordedPoint>,
    /// Names of the support magnets, in column order.
    pub heads: Vec<String>,
    /// Peaks per head.
    pub peaks: Vec<HeadPeaks>,
    /// The controller design.
    pub design: ControllerDesign,
    /// Clamped magnet evaluations (out-of-range policy "clamp"), one per head and plant
    /// evaluation (RK4 stage or recorded row).
    pub clamped_evaluations: u64,
    /// Located state events.
    pub state_events: usize,
    /// The physical limits the run broke so far (empty for a vehicle that did its job), in the
    /// order of [`ViolationMonitor`](crate::ViolationMonitor); a state that diverged
    /// ([`SimError::violation`]) last.
    pub violations: Vec<Violation>,
    /// How the dynamics engine computed.
    pub engine: EngineKind,
    /// The air gaps summarised for `summary.json`.
    pub air_gaps: AirGapSummary,
    /// The metrics a design study tabulates (and `summary.json` carries).
    pub metrics: RunMetrics,
    /// On flexible rails, every span's peaks at midspan over the rows, inner rail's spans
    /// first (empty on rigid rails).
    pub spans: Vec<super::SpanPeaks>,
    /// The carriage's ride comfort over the rows (ISO 2631-1, Sperling).
    pub comfort: super::RideComfort,
}

impl RunOutput {
    /// How the run ended ([`RunStatus`]).
    pub fn status(&self) -> RunStatus {
        match (&self.stop, self.violations.is_empty()) {
            (StopReason::Failed(_), _) => RunStatus::Stopped,
            (StopReason::Interrupted { .. }, _) => RunStatus::Interrupted,
            (StopReason::Paused { .. }, _) => RunStatus::Paused,
            (StopReason::Completed, true) => RunStatus::Completed,
            (StopReason::Completed, false) => RunStatus::Violations,
        }
    }

    /// Why the run stopped early, if it failed.
    pub fn error(&self) -> Option<&SimError> {
        match &self.stop {
            StopReason::Failed(e) => Some(e),
            _ => None,
        }
    }

    /// The simulated time at which the run was interrupted, if it was \[s\].
    pub fn interrupted(&self) -> Option<f64> {
        match self.stop {
            StopReason::Interrupted { at } => Some(at),
            _ => None,
        }
    }
}

/// A sink that keeps no row: for a run whose end state alone matters (a linearisation's
/// operating point, say).
#[derive(Debug, Clone, Copy, Default)]
pub struct Discard;

impl RowSink for Discard {
    fn begin(&mut self, _: &[Column], _: &[RecordedPoint]) -> std::io::Result<()> {
        Ok(())
    }

    fn push(&mut self, _: &[f64]) -> std::io::Result<()> {
        Ok(())
    }
}

/// The most rows [`run`] keeps in memory: about 0.5 kB a row for the conveyor, at 1 kHz about
/// 33 minutes. [`Simulation::run`] keeps none (a scenario's limit is
/// [`MAX_ROWS`](crate::MAX_ROWS)).
pub const MAX_ROWS_IN_MEMORY: usize = 2_000_000;

/// A whole run kept in memory: every row, and what the run said.
#[derive(Debug, Clone)]
pub struct RecordedRun {
    /// The rows.
    pub record: TimeSeries,
    /// How the run ended, the limits broken, the peaks.
    pub output: RunOutput,
}

/// Runs a scenario from start to end on the engine it asks for and keeps every row:
/// [`Simulation::new`], then [`Simulation::run_in_memory`]. For tests, examples and short runs
/// from code; refused if the scenario cannot be set up (a controller design that fails, or
/// whose sampled closed loop is unstable: [`controller_design`](crate::controller_design)).
pub fn run(scenario: &Scenario) -> Result<RecordedRun, RunError> {
    Simulation::new(scenario)?.run_in_memory()
}

/// Controller samples of a run and samples per recorded row.
pub(super) fn samples_and_every(scenario: &Scenario, sample_period: f64) -> (u64, u64) {
    let samples = (scenario.duration / sample_period).round() as u64;
    let every = ((1.0 / scenario.output_rate) / sample_period).round().max(1.0) as u64;
    (samples, every)
}

/// Where a run has got to, kept between calls of [`Simulation::run`].
#[derive(Debug, Default)]
pub(crate) struct Progress {
    /// The next controller sample to take (or, with `sampled`, the one taken last).
    sample: u64,
    /// True once the sample `sample` has been taken (its events, controllers and row).
    pub(super) sampled: bool,
    /// The first timeline event not yet applied.
    pub(super) next_event: usize,
    /// Peaks per head.
    peaks: Vec<HeadPeaks>,
    /// How the run ended, once it has (completed, interrupted or failed: it does not go on).
    ended: Option<StopReason>,
    /// True once a sink has been handed the columns ([`RowSink::begin`]).
    begun: bool,
}

impl Progress {
    pub(super) fn new(heads: usize) -> Progress {
        Progress { peaks: vec![HeadPeaks::default(); heads], ..Progress::default() }
    }
}

/// Why the run loop ended early.
pub(super) enum Halt {
    Sim(SimError),
    Sink(std::io::Error),
}

impl From<SimError> for Halt {
    fn from(e: SimError) -> Halt {
        Halt::Sim(e)
    }
}

impl Simulation {
    /// Runs the scenario from where it is (its start, or where an earlier call paused) to its
    /// end, or to what `control` asks ([`RunControl`]). Every row goes to `sink` as soon as it
    /// is computed and none is kept, so the memory a run takes does not grow with its duration
    /// ([`TimeSeries`] is a sink that keeps them). The first call hands its sink
    /// [`RowSink::begin`] with the columns ([`Simulation::columns`]); every call then hands it
    /// [`RowSink::push`] with each row in time order, and [`RowSink::finish`] with the output
    /// when it returns. A call that goes on after a pause continues the rows of the earlier
    /// ones and does not begin its sink again: give it the same sink (or one begun with these
    /// columns), and the rows of all the calls are those of one run in one go. The physical
    /// limits are watched row by row and the peaks sample by sample.
    ///
    /// A run that fails (the state diverges, a magnet leaves its model) is no `Err`: it
    /// returns what it computed, with [`StopReason::Failed`] saying when and why. The `Err`
    /// is a sink that failed ([`RunError::Sink`], a full disk say): the run stopped at that
    /// row, and ends there (a later call returns a failed output). A run that has completed,
    /// was interrupted or failed does not go on: running it again returns the same output and
    /// no rows. A time of [`RunControl::until`] at or before the current one returns at once,
    /// paused where the simulation is.
    pub fn run(
        &mut self,
        sink: &mut dyn RowSink,
        control: &RunControl,
    ) -> Result<RunOutput, RunError> {
        let stop = self.run_to_stop(sink, control)?;
        let output = self.output(stop);
        sink.finish(&output).map_err(RunError::Sink)?;
        Ok(output)
    }

    /// As [`Simulation::run`], returning only why it stopped: neither the [`RunOutput`] (its
    /// peaks, metrics and violations gathered, the design copied) is made nor the sink
    /// finished. For a caller that pauses thousands of times, a co-simulation stepping the run
    /// at each communication point; a last [`Simulation::run`] gives the whole output.
    pub fn run_to_stop(
        &mut self,
        sink: &mut dyn RowSink,
        control: &RunControl,
    ) -> Result<StopReason, RunError> {
        if !self.progress.begun {
            sink.begin(&self.columns, &self.points).map_err(RunError::Sink)?;
            self.progress.begun = true;
        }
        let stop = match &self.progress.ended {
            Some(stop) => stop.clone(),
            None => {
                let stop = match self.run_loop(sink, control) {
                    Ok(stop) => stop,
                    Err(Halt::Sim(e)) => StopReason::Failed(e),
                    Err(Halt::Sink(e)) => {
                        let cause = format!("the rows could not be written: {e}");
                        let failed = StopReason::Failed(SimError::new(self.time, cause));
                        self.progress.ended = Some(failed);
                        return Err(RunError::Sink(e));
                    }
                };
                if !matches!(stop, StopReason::Paused { .. }) {
                    self.progress.ended = Some(stop.clone());
                    if let Some(report) = control.progress {
                        report(1.0);
                    }
                }
                stop
            }
        };
        Ok(stop)
    }

    /// Runs from where the simulation is to its end into a [`TimeSeries`] with room for every
    /// row ([`Simulation::run`]). Refused before it simulates if the whole run would keep more
    /// than [`MAX_ROWS_IN_MEMORY`] rows or [`MAX_VALUES`](crate::MAX_VALUES) numbers.
    pub fn run_in_memory(mut self) -> Result<RecordedRun, RunError> {
        let rows = self.rows();
        let columns = self.columns.len();
        if rows > MAX_ROWS_IN_MEMORY as u64 || rows as f64 * columns as f64 > crate::MAX_VALUES {
            return Err(RunError::TooManyRows {
                file: self.scenario_file.clone(),
                duration: self.samples as f64 * self.sample_period,
                output_rate: 1.0 / (self.every as f64 * self.sample_period),
                rows,
                columns,
                limit: MAX_ROWS_IN_MEMORY,
            });
        }
        // The table is begun here, with room for every row.
        let mut record =
            TimeSeries::with_schema(self.columns.clone(), self.points.clone(), rows as usize);
        self.progress.begun = true;
        let output = self.run(&mut record, &RunControl::new())?;
        Ok(RecordedRun { record, output })
    }

    /// The number of rows a whole run records: every `output_rate`-th sample and the end.
    pub fn rows(&self) -> u64 {
        self.samples.div_ceil(self.every) + 1
    }

    /// The output of a run that returned for `stop`.
    pub(super) fn output(&self, stop: StopReason) -> RunOutput {
        let mut violations = self.observer.violations();
        if let StopReason::Failed(e) = &stop {
            violations.extend(e.violation.clone());
        }
        let mut output = RunOutput {
            stop,
            columns: self.columns.clone(),
            points: self.points.clone(),
            heads: self.head_names.clone(),
            peaks: self.progress.peaks.clone(),
            design: self.design.clone(),
            clamped_evaluations: self.plant.clamped_evaluations,
            state_events: self.state_events,
            violations,
            engine: self.engine_kind,
            air_gaps: self.observer.air_gaps(),
            metrics: RunMetrics::default(),
            spans: self.span_watch.as_ref().map_or(Vec::new(), |w| w.peaks().to_vec()),
            comfort: self.comfort_watch.comfort(),
        };
        output.metrics = self.observer.metrics(&output);
        output
    }

    /// A row of the current time and state, to the monitor and the sink.
    pub(super) fn record(&mut self, sink: &mut dyn RowSink) -> Result<(), Halt> {
        self.record_row()?;
        // The statistics count the rows the sink took.
        sink.push(&self.row_buffer).map_err(Halt::Sink)?;
        self.observer.observe(&self.row_buffer);
        // The row's evaluation left Yd' (O's inertial acceleration first) at this state.
        let nc = self.plant.model.coordinates;
        let acceleration = Vector3::from_column_slice(&self.plant.work.observe_dx[nc..nc + 3]);
        self.comfort_watch.observe(&Vector6::from_column_slice(&self.x[..6]), &acceleration);
        if let (Some(watch), Some(spans)) = (&mut self.span_watch, &self.plant.model.spans) {
            // The row's evaluation left the spans' rates and modal forces at this state.
            let m = spans.count();
            let work = &self.plant.work;
            let qdd = &work.observe_dx[spans.first + m..spans.first + 2 * m];
            let q = &self.x[spans.first..spans.first + m];
            watch.observe(&spans.rails, self.time, q, qdd, &work.modal_forces);
        }
        Ok(())
    }

    /// Applies the timeline events due at `t` (up to rounding) not yet applied.
    fn apply_events_until(&mut self, t: f64) {
        while let Some(event) = self.timeline.get(self.progress.next_event) {
            if event.time > t + 1e-12 {
                break;
            }
            let kind = event.kind.clone();
            self.apply(&kind);
            self.progress.next_event += 1;
        }
    }

    /// Takes the controller sample at the current time if it has not been taken: the events
    /// due now applied, every controller's sample, the peaks (what a run does at each sample
    /// before it records a row).
    pub(crate) fn take_sample(&mut self) {
        if self.progress.sampled {
            return;
        }
        self.apply_events_until(self.time);
        self.sample_controllers();
        let (theta, turns) = (self.plant.theta(), self.plant.model.magnet.turns());
        for (i, c) in self.controllers.iter().enumerate() {
            let p = &mut self.progress.peaks[i];
            p.peak_voltage = p.peak_voltage.max(self.plant.held.voltages[i].abs());
            p.peak_current = p.peak_current.max((self.x[theta + i] / turns).abs());
            if c.state().limit != maglev_plant::control::Limit::None {
                p.limited_samples += 1;
            }
        }
        self.progress.sampled = true;
    }

    fn run_loop(
        &mut self,
        sink: &mut dyn RowSink,
        control: &RunControl,
    ) -> Result<StopReason, Halt> {
        let (ts, samples, every) = (self.sample_period, self.samples, self.every);
        let pause = control.until.map(|t| (t / ts).round().max(0.0) as u64);
        let report = (samples / 100).max(1);
        while self.progress.sample < samples {
            let k = self.progress.sample;
            let t_k = k as f64 * ts;
            if !self.progress.sampled {
                self.time = t_k;
                if control.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    // As at the end: a last row, at this sample, before it is taken.
                    self.record(sink)?;
                    return Ok(StopReason::Interrupted { at: t_k });
                }
                self.take_sample();
                // After the sample: a row shows the voltage held from t_k on (a zero-order
                // hold is right-continuous) and the encoder as sampled at t_k, and its
                // evaluation of the plant at (t_k, x_k) is the first stage of the next step.
                if k.is_multiple_of(every) {
                    self.record(sink)?;
                }
            }
            if pause.is_some_and(|p| k >= p) {
                return Ok(StopReason::Paused { at: t_k });
            }
            // Events strictly inside this sample interval get their own step boundary.
            let t_next = (k + 1) as f64 * ts;
            while let Some(event) = self.timeline.get(self.progress.next_event) {
                if event.time >= t_next - 1e-12 {
                    break;
                }
                let (time, kind) = (event.time, event.kind.clone());
                self.advance(time)?;
                self.apply(&kind);
                self.progress.next_event += 1;
            }
            self.advance(t_next)?;
            self.progress.sample = k + 1;
            self.progress.sampled = false;
            if k.is_multiple_of(report) {
                if let Some(report) = control.progress {
                    report(k as f64 / samples as f64);
                }
            }
        }
        self.time = samples as f64 * ts;
        self.record(sink)?;
        Ok(StopReason::Completed)
    }
}
