//! A line of vehicles on one guideway ([`Line`]): every vehicle a [`Simulation`] of its own
//! scenario, their states and the spans' modes integrated together, coupled through the spans.
//!
//! The line's state is every vehicle's state without the spans' modes, in the file's order,
//! then the spans' modes q and their rates q' once. An evaluation hands each vehicle its own
//! part and the spans' modes as two slices of the line's state (`Plant::evaluate_parts`: what
//! a vehicle alone evaluates, without copying the spans' states into a state of its own),
//! sums the modal forces of every vehicle and gives the spans' accelerations from that sum. The controllers of every vehicle sample on the
//! line's one clock; every vehicle's events and state events are step boundaries of the whole
//! line. A line of one vehicle is that vehicle's run, value for value.

use std::sync::atomic::Ordering;

use maglev_dynamics::Vector3;
use maglev_plant::track::FlexibleRails;

use super::error::{RunError, SetupError, SimError};
use maglev_geometry::Num;

use super::plant::{all_finite, beyond_bounds, Plant};
use super::run::Halt;
use super::span_peaks::{SpanPeaks, SpanWatch};
use super::start::mean_head_drop;
use super::{RunControl, RunOutput, Simulation, Stepper, StopReason, Switched};
use crate::integrator::{Rk4Workspace, System};
use crate::line::LineScenario;
use crate::scenario::Integration;
use crate::timeseries::RowSink;

/// A line of vehicles set up to run ([`Line::new`]), driven by [`Line::run`]: each vehicle's
/// rows go to a sink of its own, in the columns of a run of that vehicle alone.
pub struct Line {
    coupled: Coupled,
    /// The line's x' at a recorded row, the first stage of the next step (a buffer).
    first_stage: Vec<f64>,
    /// The line's continuous state (module documentation).
    x: Vec<f64>,
    x0: Vec<f64>,
    workspace: Rk4Workspace,
    time: f64,
    state_events: usize,
    /// The spans' peaks over the rows, under every vehicle.
    span_watch: Option<SpanWatch>,
    /// The next controller sample, and whether it has been taken.
    sample: u64,
    sampled: bool,
    ended: Option<StopReason>,
    begun: bool,
}

/// What a run of a line said: why it returned, each vehicle's [`RunOutput`] (the spans in each
/// are the line's, under every vehicle), and the spans' peaks.
#[derive(Debug, Clone)]
pub struct LineOutput {
    /// Why the run returned (a failure names the vehicle).
    pub stop: StopReason,
    /// Each vehicle's name and output, in the file's order.
    pub vehicles: Vec<(String, RunOutput)>,
    /// The spans' peaks at midspan over the rows, inner rail's spans first (empty on rigid
    /// rails).
    pub spans: Vec<SpanPeaks>,
}

/// The vehicles' plants as one system x' = f(t, x) (module documentation).
struct Coupled {
    vehicles: Vec<Simulation>,
    /// Their names.
    names: Vec<String>,
    /// Where each vehicle's part of the line's state starts, and its length.
    parts: Vec<(usize, usize)>,
    /// Index of the first modal coordinate in the line's state.
    span_first: usize,
    /// Each vehicle's state (its part, then the spans' modes) as scratch, for what is not
    /// evaluated from the two parts in place (set-up, the names of what diverged).
    states: Vec<Vec<f64>>,
    /// The spans, and the sum of every vehicle's modal forces \[N\] (empty on rigid rails).
    rails: Option<FlexibleRails>,
    modal_forces: Vec<f64>,
    /// The vehicle whose evaluation failed last, if one did.
    failed: Option<usize>,
}

impl Coupled {
    /// Copies vehicle `i`'s part of the line's state `x`, and the spans' modes, into its
    /// scratch state.
    fn load(&mut self, i: usize, x: &[f64]) {
        let (start, len) = self.parts[i];
        let state = &mut self.states[i];
        state[..len].copy_from_slice(&x[start..start + len]);
        state[len..].copy_from_slice(&x[self.span_first..]);
    }

    /// Copies the line's state into every vehicle's own (`Simulation::x`), at `time`.
    fn hand_down(&mut self, x: &[f64], time: f64) {
        for i in 0..self.vehicles.len() {
            self.load(i, x);
            let v = &mut self.vehicles[i];
            v.x.clone_from(&self.states[i]);
            v.time = time;
        }
    }

    /// Copies vehicle `i`'s own state back into its part of the line's (an event may change
    /// it: the speed controller's integral starts at zero).
    fn take_up(&self, i: usize, x: &mut [f64]) {
        let (start, len) = self.parts[i];
        x[start..start + len].copy_from_slice(&self.vehicles[i].x[..len]);
    }

    /// A vehicle's error, named for the line.
    fn named(&mut self, i: usize, e: SimError) -> SimError {
        self.failed = Some(i);
        SimError { cause: format!("vehicle `{}`: {}", self.names[i], e.cause), ..e }
    }

    /// The spans' rates q' and q'' at the line's state `x` into `out` (the span part of x'),
    /// from the modal forces the vehicles' plants left at their last evaluation, which it adds
    /// up into `modal_forces`. Nothing on rigid rails.
    fn span_rates(&mut self, x: &[f64], out: &mut [f64]) {
        let Some(rails) = &self.rails else { return };
        self.modal_forces.fill(0.0);
        for v in &self.vehicles {
            for (total, f) in self.modal_forces.iter_mut().zip(&v.plant.work.modal_forces) {
                *total += f;
            }
        }
        let m = rails.modal_coordinates();
        let (q, q_rate) = x[self.span_first..].split_at(m);
        let (rates, accelerations) = out.split_at_mut(m);
        rates.copy_from_slice(q_rate);
        rails.accelerations(q, q_rate, &self.modal_forces, accelerations);
    }
}

impl System for Coupled {
    type Error = SimError;
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        let spans = &x[self.span_first..];
        for i in 0..self.vehicles.len() {
            let (start, len) = self.parts[i];
            // The vehicle's own rates straight into the line's x' (its plant leaves the spans'
            // to the line).
            let plant = &mut self.vehicles[i].plant;
            let own = &x[start..start + len];
            if let Err(e) = plant.evaluate_parts(t, own, spans, &mut dx[start..start + len], None) {
                return Err(self.named(i, e));
            }
        }
        if self.rails.is_some() {
            self.span_rates(x, &mut dx[self.span_first..]);
            // The vehicles' plants checked their own rates; the spans' are the line's.
            let span_rates = &dx[self.span_first..];
            if !all_finite(span_rates) {
                if let Some(j) = span_rates.iter().position(|v| !v.is_finite()) {
                    // Named as the first vehicle's state names the spans' modes after its own.
                    let name = self.vehicles[0].plant.state_name(self.parts[0].1 + j);
                    let what =
                        format!("the rate of `{name}` is {} (not finite)", Num(span_rates[j]));
                    // The spans', no vehicle's.
                    self.failed = None;
                    return Err(SimError::diverged(t, what, None, span_rates[j], f64::MAX));
                }
            }
        }
        Ok(())
    }
}

impl Switched for Coupled {
    fn needs_switch(&mut self, x: &[f64]) -> bool {
        let spans = &x[self.span_first..];
        self.vehicles
            .iter_mut()
            .zip(&self.parts)
            .any(|(v, &(start, len))| v.plant.needs_switch_parts(&x[start..start + len], spans))
    }

    fn switch(&mut self, x: &[f64]) {
        let spans = &x[self.span_first..];
        for (v, &(start, len)) in self.vehicles.iter_mut().zip(&self.parts) {
            v.plant.switch_parts(&x[start..start + len], spans);
        }
    }

    fn diverged(&mut self, t: f64, x: &[f64]) -> Option<SimError> {
        // After every step: one sum tells that every component is finite (the common case),
        // then each vehicle's bounds, read from its part in place.
        if !all_finite(x) {
            if let Some(e) = self.not_finite(t, x) {
                return Some(e);
            }
        }
        for (i, &(start, len)) in self.parts.iter().enumerate() {
            let plant = &self.vehicles[i].plant;
            let own = &x[start..start + len];
            let (coordinates, limits) = (plant.model.coordinates, &plant.model.divergence_limits);
            if let Some(e) = beyond_bounds(t, own, coordinates, limits) {
                return Some(self.named(i, e));
            }
        }
        None
    }
}

impl Coupled {
    /// The error of a line's state with a component that is not finite: a vehicle's own
    /// (named), or the spans' (no vehicle's); none if every one is (a sum that overflowed).
    #[cold]
    fn not_finite(&mut self, t: f64, x: &[f64]) -> Option<SimError> {
        for (i, &(start, len)) in self.parts.iter().enumerate() {
            if x[start..start + len].iter().any(|v| !v.is_finite()) {
                self.load(i, x);
                let e = Plant::diverged(&self.vehicles[i].plant, t, &self.states[i])?;
                return Some(self.named(i, e));
            }
        }
        let spans = &x[self.span_first..];
        let j = spans.iter().position(|v| !v.is_finite())?;
        let name = self.vehicles[0].plant.state_name(self.parts[0].1 + j);
        self.failed = None;
        let what = format!("`{name}` is {} (not finite)", Num(spans[j]));
        Some(SimError::diverged(t, what, None, spans[j], f64::MAX))
    }
}

impl Line {
    /// Sets up every vehicle of a line ([`Simulation::new`] of its scenario) and the line's
    /// initial state: every vehicle's own, and the spans at their static deflection under all
    /// of them (the sum of each one's: the spans are linear), each vehicle lowered by what the
    /// others add to the sag under its heads.
    pub fn new(line: &LineScenario) -> Result<Line, SetupError> {
        let mut vehicles = Vec::with_capacity(line.vehicles().len());
        for v in line.vehicles() {
            let mut sim = Simulation::new(&v.scenario)
                .map_err(|e| SetupError::Vehicle { name: v.name.clone(), source: Box::new(e) })?;
            sim.plant.model.shares_spans = true;
            sim.span_watch = None;
            vehicles.push(sim);
        }
        let names: Vec<String> = line.vehicles().iter().map(|v| v.name.clone()).collect();
        let rails = vehicles[0].plant.spans().cloned();
        let m = rails.as_ref().map_or(0, FlexibleRails::modal_coordinates);
        let mut parts = Vec::with_capacity(vehicles.len());
        let mut x = Vec::new();
        for v in &vehicles {
            let len = v.plant.dimension() - 2 * m;
            parts.push((x.len(), len));
            x.extend_from_slice(&v.x[..len]);
        }
        let span_first = x.len();
        let mut spans = vec![0.0; 2 * m];
        for v in &vehicles {
            let own = &v.x[v.x.len() - 2 * m..];
            spans.iter_mut().zip(own).for_each(|(s, o)| *s += o);
        }
        x.extend_from_slice(&spans);
        let states: Vec<Vec<f64>> = vehicles.iter().map(|v| vec![0.0; v.x.len()]).collect();
        let span_watch = rails.as_ref().map(SpanWatch::new);
        let mut coupled = Coupled {
            vehicles,
            names,
            parts,
            span_first,
            states,
            rails,
            modal_forces: vec![0.0; m],
            failed: None,
        };
        if m > 0 {
            // Each vehicle sags with what the others add to the spans under its heads.
            for i in 0..coupled.vehicles.len() {
                coupled.load(i, &x);
                let alone = coupled.vehicles[i].x.clone();
                let plant = &mut coupled.vehicles[i].plant;
                let extra =
                    mean_head_drop(plant, &coupled.states[i]) - mean_head_drop(plant, &alone);
                plant.forget_sampled_state();
                x[coupled.parts[i].0 + 2] -= extra;
            }
        }
        coupled.hand_down(&x, 0.0);
        Ok(Line {
            coupled,
            first_stage: Vec::new(),
            x,
            x0: Vec::new(),
            workspace: Rk4Workspace::default(),
            time: 0.0,
            state_events: 0,
            span_watch,
            sample: 0,
            sampled: false,
            ended: None,
            begun: false,
        })
    }

    /// The vehicles' names, in the file's order.
    pub fn names(&self) -> &[String] {
        &self.coupled.names
    }

    /// The vehicles, each a [`Simulation`] whose state is its part of the line's at the last
    /// controller sample.
    pub fn vehicles(&self) -> &[Simulation] {
        &self.coupled.vehicles
    }

    /// The line's continuous state now (module documentation).
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Runs the line from where it is to its end, or to what `control` asks, each vehicle's
    /// rows into its sink (`sinks[i]` for vehicle i, as [`Simulation::run`] hands them): the
    /// same columns and rows as a run of that vehicle alone would have, the spans under it
    /// deflected by all. A vehicle that fails stops the whole line, named in the cause. As
    /// with [`Simulation::run`], a line that paused goes on from there when run again (with the
    /// same sinks), and one that ended returns the same output again.
    ///
    /// Panics if `sinks` has not one sink per vehicle.
    pub fn run(
        &mut self,
        sinks: &mut [&mut dyn RowSink],
        control: &RunControl,
    ) -> Result<LineOutput, RunError> {
        assert_eq!(sinks.len(), self.coupled.names.len(), "one sink per vehicle");
        if !self.begun {
            for (v, sink) in self.coupled.vehicles.iter().zip(sinks.iter_mut()) {
                sink.begin(&v.columns, &v.points).map_err(RunError::Sink)?;
            }
            self.begun = true;
        }
        let stop = match &self.ended {
            Some(stop) => stop.clone(),
            None => {
                let stop = match self.run_loop(sinks, control) {
                    Ok(stop) => stop,
                    Err(Halt::Sim(e)) => StopReason::Failed(e),
                    Err(Halt::Sink(e)) => {
                        let cause = format!("the rows could not be written: {e}");
                        self.ended = Some(StopReason::Failed(SimError::new(self.time, cause)));
                        return Err(RunError::Sink(e));
                    }
                };
                if !matches!(stop, StopReason::Paused { .. }) {
                    self.ended = Some(stop.clone());
                    if let Some(report) = control.progress {
                        report(1.0);
                    }
                }
                stop
            }
        };
        let spans = self.span_watch.as_ref().map_or(Vec::new(), |w| w.peaks().to_vec());
        let mut vehicles = Vec::with_capacity(self.coupled.names.len());
        for (i, v) in self.coupled.vehicles.iter().enumerate() {
            // The diverged state's violation is the failed vehicle's (every vehicle's if the
            // spans diverged).
            let own_stop = match &stop {
                StopReason::Failed(e) if self.coupled.failed.is_some_and(|f| f != i) => {
                    StopReason::Failed(SimError { violation: None, ..e.clone() })
                }
                s => s.clone(),
            };
            let mut output = v.output(own_stop);
            // The line's: every vehicle's contacts and drive ends split the steps of all.
            output.state_events = self.state_events;
            output.spans = spans.clone();
            output.metrics = v.observer.metrics(&output);
            sinks[i].finish(&output).map_err(RunError::Sink)?;
            vehicles.push((self.coupled.names[i].clone(), output));
        }
        Ok(LineOutput { stop, vehicles, spans })
    }

    /// A row of every vehicle at the current time, each to its sink; the spans' peaks under
    /// all of them (each vehicle's row evaluated its plant at this state and left its modal
    /// forces there).
    fn record(&mut self, sinks: &mut [&mut dyn RowSink]) -> Result<(), Halt> {
        for i in 0..self.coupled.vehicles.len() {
            match self.coupled.vehicles[i].record(&mut *sinks[i]) {
                Err(Halt::Sim(e)) => return Err(Halt::Sim(self.coupled.named(i, e))),
                other => other?,
            }
        }
        let span_first = self.coupled.span_first;
        let first = &mut self.first_stage;
        first.resize(self.x.len(), 0.0);
        self.coupled.span_rates(&self.x, &mut first[span_first..]);
        if let (Some(watch), Some(rails)) = (&mut self.span_watch, &self.coupled.rails) {
            let m = rails.modal_coordinates();
            let (q, accelerations) =
                (&self.x[span_first..span_first + m], &first[span_first + m..]);
            watch.observe(rails, self.time, q, accelerations, &self.coupled.modal_forces);
        }
        // Each row's evaluation of every plant at this state is the first stage of the next
        // step, as a vehicle alone's is (the spans' rates checked here, as the line's
        // evaluation checks them: else that evaluation finds what is wrong).
        for (v, &(start, len)) in self.coupled.vehicles.iter().zip(&self.coupled.parts) {
            first[start..start + len].copy_from_slice(&v.plant.work.observe_dx[..len]);
        }
        let rk4 = matches!(self.coupled.vehicles[0].integration, Integration::Rk4 { .. });
        if rk4 && all_finite(&first[span_first..]) {
            self.workspace.provide_first_stage(first);
        }
        Ok(())
    }

    fn run_loop(
        &mut self,
        sinks: &mut [&mut dyn RowSink],
        control: &RunControl,
    ) -> Result<StopReason, Halt> {
        let first = &self.coupled.vehicles[0];
        let (ts, samples, every) = (first.sample_period, first.samples, first.every);
        let integration = first.integration;
        let pause = control.until.map(|t| (t / ts).round().max(0.0) as u64);
        let report = (samples / 100).max(1);
        while self.sample < samples {
            let k = self.sample;
            let t_k = k as f64 * ts;
            if !self.sampled {
                self.time = t_k;
                self.coupled.hand_down(&self.x, t_k);
                if control.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    self.record(sinks)?;
                    return Ok(StopReason::Interrupted { at: t_k });
                }
                for i in 0..self.coupled.vehicles.len() {
                    let v = &mut self.coupled.vehicles[i];
                    v.progress.sampled = false;
                    v.take_sample();
                    self.coupled.take_up(i, &mut self.x);
                }
                self.workspace.forget_first_stage();
                if k.is_multiple_of(every) {
                    // At every row: two vehicles that overlap have run into each other; the
                    // row shows it, then the line stops.
                    let collision = self.collision(t_k);
                    self.record(sinks)?;
                    if let Some(e) = collision {
                        return Err(Halt::Sim(e));
                    }
                }
                self.sampled = true;
            }
            if pause.is_some_and(|p| k >= p) {
                return Ok(StopReason::Paused { at: t_k });
            }
            // Every vehicle's events strictly inside this interval, in time order, get their
            // own step boundary.
            let t_next = (k + 1) as f64 * ts;
            while let Some((i, time)) = self.next_event_before(t_next - 1e-12) {
                self.advance(integration, ts, time)?;
                self.coupled.hand_down(&self.x, self.time);
                let v = &mut self.coupled.vehicles[i];
                let kind = v.timeline[v.progress.next_event].kind.clone();
                v.apply(&kind);
                v.progress.next_event += 1;
                self.coupled.take_up(i, &mut self.x);
                self.workspace.forget_first_stage();
            }
            self.advance(integration, ts, t_next)?;
            self.sample = k + 1;
            self.sampled = false;
            if k.is_multiple_of(report) {
                if let Some(report) = control.progress {
                    report(k as f64 / samples as f64);
                }
            }
        }
        self.time = samples as f64 * ts;
        self.coupled.hand_down(&self.x, self.time);
        self.record(sinks)?;
        Ok(StopReason::Completed)
    }

    /// Two vehicles that have run into each other at the row just taken at `t` \[s\]: their
    /// extents along the guideway overlap (each its points' arc lengths on the centre line and
    /// its origin O's, as the start's check takes them). The one behind is the one that failed.
    fn collision(&mut self, t: f64) -> Option<SimError> {
        let vehicles = &self.coupled.vehicles;
        if vehicles.len() < 2 {
            return None;
        }
        let extents: Vec<(f64, f64)> = vehicles
            .iter()
            .map(|v| {
                let guideway = &v.plant.model.guideway;
                let o = guideway.centre_line_arc_length(&Vector3::new(v.x[0], v.x[1], v.x[2]));
                let points = v.plant.work.sampled_kinematics.iter();
                points
                    .map(|k| guideway.centre_line_arc_length(&k.position))
                    .fold((o, o), |(rear, front), a| (rear.min(a), front.max(a)))
            })
            .collect();
        for (j, &(rear, front)) in extents.iter().enumerate() {
            for (i, &(other_rear, other_front)) in extents.iter().enumerate().take(j) {
                if rear < other_front && other_rear < front {
                    let (behind, ahead) = if rear < other_rear { (j, i) } else { (i, j) };
                    let (names, ex) = (&self.coupled.names, &extents);
                    let cause = format!(
                        "vehicle `{}` ran into vehicle `{}`: along the guideway it takes {} m \
                         to {} m, `{}` {} m to {} m",
                        names[behind],
                        names[ahead],
                        Num(ex[behind].0),
                        Num(ex[behind].1),
                        names[ahead],
                        Num(ex[ahead].0),
                        Num(ex[ahead].1)
                    );
                    self.coupled.failed = Some(behind);
                    return Some(SimError::new(t, cause));
                }
            }
        }
        None
    }

    /// The vehicle with the earliest event not yet applied before `limit`, and its time.
    fn next_event_before(&self, limit: f64) -> Option<(usize, f64)> {
        let mut first: Option<(usize, f64)> = None;
        for (i, v) in self.coupled.vehicles.iter().enumerate() {
            if let Some(e) = v.timeline.get(v.progress.next_event) {
                if e.time < limit && first.is_none_or(|(_, t)| e.time < t) {
                    first = Some((i, e.time));
                }
            }
        }
        first
    }

    /// Integrates the line to `t_end` ([`Stepper::advance`]).
    fn advance(
        &mut self,
        integration: Integration,
        sample_period: f64,
        t_end: f64,
    ) -> Result<(), SimError> {
        let mut stepper = Stepper {
            integration,
            sample_period,
            time: &mut self.time,
            x: &mut self.x,
            x0: &mut self.x0,
            workspace: &mut self.workspace,
            state_events: &mut self.state_events,
        };
        stepper.advance(&mut self.coupled, t_end)
    }
}
