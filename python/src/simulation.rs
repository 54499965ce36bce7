//! `Scenario`, `Simulation` (the run door, driven piece by piece from Python) and `Plant`
//! (the open-loop plant of a scenario, stepped with coil voltages).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Mutex, TryLockError};

use maglev_sim::{Column, OpenLoopPlant, RecordedPoint, RowSink, RunControl, RunError, StopReason};
use pyo3::prelude::*;

use crate::arrays::{self, array};
use crate::dynamics::Geometry;
use crate::errors::{argument_error, input_error, setup_error, simulation_error};

/// A scenario (docs/formats.md), read and checked; its JSON can be read and changed by JSON
/// pointer, and every change is checked as a file of that content would be.
#[pyclass(module = "maglev._native")]
pub struct Scenario {
    pub scenario: maglev_sim::Scenario,
}

#[pymethods]
impl Scenario {
    /// Reads and checks a scenario file (relative paths in it are resolved against its folder).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Scenario> {
        let scenario = maglev_sim::Scenario::read(&path).map_err(|e| input_error(py, &e))?;
        Ok(Scenario { scenario })
    }

    /// Checks a scenario given as JSON text, as if read from `file` (relative paths are
    /// resolved against its folder; errors name it).
    #[staticmethod]
    fn parse(py: Python<'_>, text: &str, file: PathBuf) -> PyResult<Scenario> {
        let doc = maglev_geometry::Document::parse(&file, text).map_err(|e| input_error(py, &e))?;
        let scenario =
            maglev_sim::Scenario::from_document(&doc).map_err(|e| input_error(py, &e))?;
        Ok(Scenario { scenario })
    }

    /// The scenario's JSON as written (with the changes made since), as text.
    fn to_json(&self) -> String {
        self.scenario.to_value().to_string()
    }

    /// The JSON text of the value at a JSON pointer (`/timeline/1/mass`), or None where the scenario
    /// has nothing (a field left to its default).
    fn get(&self, py: Python<'_>, pointer: &str) -> PyResult<Option<String>> {
        if !(pointer.is_empty() || pointer.starts_with('/')) {
            return Err(argument_error(
                py,
                "pointer",
                &format!("`{pointer}` is not a JSON pointer (it starts with `/`: \"/load/mass\")"),
            ));
        }
        Ok(self.scenario.to_value().pointer(pointer).map(|v| v.to_string()))
    }

    /// Sets the value at a JSON pointer (JSON text) and checks the scenario again; on an
    /// error the scenario is left as it was.
    fn set(&mut self, py: Python<'_>, pointer: &str, value: &str) -> PyResult<()> {
        let value: serde_json::Value = serde_json::from_str(value)
            .map_err(|e| argument_error(py, "value", &format!("not JSON: {e}")))?;
        let mut edit_error = None;
        let edited = self.scenario.edited(|json| {
            edit_error = maglev_study::set_pointer(json, pointer, value).err();
        });
        if let Some(e) = edit_error {
            let file = self.scenario.file().display().to_string();
            return Err(crate::errors::input_error_parts(
                py,
                &file,
                pointer,
                &e,
                &format!("{file}: {e}"),
            ));
        }
        self.scenario = edited.map_err(|e| input_error(py, &e))?;
        Ok(())
    }

    /// The scenario file (or the name it was given).
    #[getter]
    fn file(&self) -> PathBuf {
        self.scenario.file().to_path_buf()
    }

    /// The simulated time \[s\].
    #[getter]
    fn duration(&self) -> f64 {
        self.scenario.duration()
    }

    /// The vehicle's geometry.
    #[getter]
    fn geometry(&self) -> Geometry {
        Geometry { geometry: self.scenario.geometry().clone() }
    }
}

/// The rows a piece of a run recorded, and the columns' names and units.
#[derive(Default)]
struct Rows {
    names: Vec<String>,
    units: Vec<String>,
    values: Vec<f64>,
}

impl Rows {
    /// Rows of these columns, `values` row after row, as an array (rows, columns).
    fn table<'py>(&self, py: Python<'py>, values: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        let width = self.names.len().max(1);
        let count = values.len() / width;
        Ok(array(py, values, &[count, width])?.into_any())
    }
}

impl RowSink for Rows {
    fn begin(&mut self, columns: &[Column], points: &[RecordedPoint]) -> std::io::Result<()> {
        self.names = columns.iter().map(|c| c.name(points)).collect();
        self.units =
            columns.iter().map(|c| c.quantity().map_or("", |q| q.unit()).to_string()).collect();
        Ok(())
    }

    fn push(&mut self, row: &[f64]) -> std::io::Result<()> {
        self.values.extend_from_slice(row);
        Ok(())
    }
}

/// A run of a scenario through the run door (`maglev_sim::Simulation::run`), driven in pieces:
/// each `advance` runs to a time with the interpreter's lock released and returns the rows
/// recorded on the way, so that Python sees a long run's rows as they come and a Ctrl-C
/// between pieces stops it cleanly (`interrupt`). The rows of all pieces are the rows of one
/// whole run, the same as `maglev run` writes.
///
/// One thread at a time: a call while another thread's call on the same run is going on is
/// refused (`RuntimeError`), as a generator that is already running is.
#[pyclass(module = "maglev._native", frozen)]
pub struct Simulation {
    run: Mutex<Run>,
}

/// What a `Simulation` holds.
struct Run {
    sim: maglev_sim::Simulation,
    scenario: maglev_sim::Scenario,
    rows: Rows,
    stop: Option<StopReason>,
}

impl Simulation {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Run>> {
        in_use(self.run.try_lock(), "run")
    }
}

impl Run {
    /// The rows kept from `first` on, as an array (k, columns).
    fn rows_array<'py>(&self, py: Python<'py>, first: usize) -> PyResult<Bound<'py, PyAny>> {
        let width = self.rows.names.len().max(1);
        let values = self.rows.values.get(first * width..).unwrap_or_default().to_vec();
        self.rows.table(py, values)
    }

    /// Why the run stopped, as (`completed` / `paused` / `interrupted` / `failed`, time).
    fn describe(&self, stop: &StopReason) -> (String, f64) {
        match stop {
            StopReason::Completed => ("completed".into(), self.sim.time()),
            StopReason::Paused { at } => ("paused".into(), *at),
            StopReason::Interrupted { at } => ("interrupted".into(), *at),
            StopReason::Failed(e) => ("failed".into(), e.time),
        }
    }

    fn run_error(&self, py: Python<'_>, e: RunError) -> PyErr {
        match e {
            RunError::Setup(e) => setup_error(py, self.scenario.file(), &e),
            e => simulation_error(format!("{}: {e}", self.scenario.file().display())),
        }
    }
}

#[pymethods]
impl Simulation {
    /// Sets up the run of `scenario` (its engine, plant, controllers and start).
    #[new]
    fn new(py: Python<'_>, scenario: &Scenario) -> PyResult<Simulation> {
        let scenario = scenario.scenario.clone();
        let sim = py
            .detach(|| maglev_sim::Simulation::new(&scenario))
            .map_err(|e| setup_error(py, scenario.file(), &e))?;
        Ok(Simulation { run: Mutex::new(Run { sim, scenario, rows: Rows::default(), stop: None }) })
    }

    /// The number of rows the whole run records.
    #[getter]
    fn row_count(&self) -> PyResult<u64> {
        Ok(self.lock()?.sim.rows())
    }

    /// The columns' names (those of `timeseries.csv`), known once the run has begun.
    #[getter]
    fn names(&self) -> PyResult<Vec<String>> {
        Ok(self.lock()?.rows.names.clone())
    }

    /// The columns' SI units (empty for a column without one).
    #[getter]
    fn units(&self) -> PyResult<Vec<String>> {
        Ok(self.lock()?.rows.units.clone())
    }

    /// The engine the run is on: `generated`, `tape`, `compiled`, `reference` or `custom`.
    #[getter]
    fn engine(&self) -> PyResult<&'static str> {
        Ok(self.lock()?.sim.engine_kind().name())
    }

    /// Runs to the controller sample nearest `until` \[s\] (or to the end), keeping the rows
    /// recorded on the way, and says why it stopped and when.
    fn advance(&self, py: Python<'_>, until: f64) -> PyResult<(String, f64)> {
        let mut this = self.lock()?;
        let this = &mut *this;
        if until.is_nan() {
            return Err(argument_error(py, "until", "NaN is not a time"));
        }
        let (sim, rows) = (&mut this.sim, &mut this.rows);
        let stop = py.detach(|| sim.run_to_stop(rows, &RunControl::new().until(until)));
        let stop = stop.map_err(|e| this.run_error(py, e))?;
        let described = this.describe(&stop);
        this.stop = Some(stop);
        Ok(described)
    }

    /// Stops the run at its next controller sample, as a signal would (a last row is taken
    /// there), and says when.
    fn interrupt(&self, py: Python<'_>) -> PyResult<(String, f64)> {
        let mut this = self.lock()?;
        let this = &mut *this;
        let (sim, rows) = (&mut this.sim, &mut this.rows);
        let stop = py.detach(|| {
            let now = AtomicBool::new(true);
            sim.run_to_stop(rows, &RunControl::new().interrupt_on(&now))
        });
        let stop = stop.map_err(|e| this.run_error(py, e))?;
        let described = this.describe(&stop);
        this.stop = Some(stop);
        Ok(described)
    }

    /// The number of rows kept.
    #[getter]
    fn kept_rows(&self) -> PyResult<usize> {
        let this = self.lock()?;
        Ok(this.rows.values.len() / this.rows.names.len().max(1))
    }

    /// The rows kept, from row `first` on (a copy, shape (k, columns)).
    #[pyo3(signature = (first = 0))]
    fn rows<'py>(&self, py: Python<'py>, first: usize) -> PyResult<Bound<'py, PyAny>> {
        self.lock()?.rows_array(py, first)
    }

    /// The rows kept, handed over (shape (k, columns)): they are kept no more.
    fn take_rows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut this = self.lock()?;
        let this = &mut *this;
        let values = std::mem::take(&mut this.rows.values);
        this.rows.table(py, values)
    }

    /// The run's summary (what `summary.json` holds), as JSON text: its status, violations,
    /// how it stopped, metrics, design and peaks. Runs to the end first if it has not ended.
    fn summary(&self, py: Python<'_>) -> PyResult<String> {
        let mut this = self.lock()?;
        let this = &mut *this;
        let (sim, rows) = (&mut this.sim, &mut this.rows);
        let output = py.detach(|| sim.run(rows, &RunControl::new()));
        let output = output.map_err(|e| this.run_error(py, e))?;
        let mut summary = maglev_report::summary(&this.scenario, &output);
        if let Some(object) = summary.as_object_mut() {
            object.insert(
                "engine_reason".into(),
                maglev_sim::engine_reason(&this.scenario, output.engine).into(),
            );
        }
        Ok(summary.to_string())
    }
}

/// The plant of a scenario driven from outside (`maglev_sim::OpenLoopPlant`): the vehicle, its
/// magnets and stops, with coil voltages held between steps; no controller. The body of the
/// Gymnasium environment.
///
/// One thread at a time, as `Simulation`.
#[pyclass(module = "maglev._native", frozen)]
pub struct Plant {
    inner: Mutex<Stepped>,
}

/// What a `Plant` holds: the plant, its state and time.
struct Stepped {
    plant: OpenLoopPlant,
    geometry: maglev_geometry::Geometry,
    file: PathBuf,
    state: Vec<f64>,
    time: f64,
}

impl Stepped {
    /// Back to the scenario's start state at t = 0, the start's voltages held.
    fn reset(&mut self) {
        self.state = self.plant.start_state().to_vec();
        self.time = 0.0;
        let voltages = self.plant.start_voltages().to_vec();
        self.plant.set_voltages(&voltages);
        self.plant.settle_contacts(&self.state);
    }
}

impl Plant {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Stepped>> {
        in_use(self.inner.try_lock(), "plant")
    }
}

#[pymethods]
impl Plant {
    /// The plant of `scenario`, at its start.
    #[new]
    fn new(py: Python<'_>, scenario: &Scenario) -> PyResult<Plant> {
        let s = &scenario.scenario;
        let plant = OpenLoopPlant::new(s).map_err(|e| setup_error(py, s.file(), &e))?;
        let mut stepped = Stepped {
            state: plant.start_state().to_vec(),
            plant,
            geometry: s.geometry().clone(),
            file: s.file().into(),
            time: 0.0,
        };
        stepped.reset();
        Ok(Plant { inner: Mutex::new(stepped) })
    }

    /// Back to the scenario's start state at t = 0, the start's voltages held.
    fn reset(&self) -> PyResult<()> {
        self.lock()?.reset();
        Ok(())
    }

    /// The heads' (support magnets') names, in the order of voltages and observations.
    #[getter]
    fn head_names(&self) -> PyResult<Vec<String>> {
        Ok(self.lock()?.plant.head_names())
    }

    /// The names of the state's components (Y, Yd, the current linkages; on flexible spans
    /// then the spans' modal coordinates and their rates).
    #[getter]
    fn state_names(&self) -> PyResult<Vec<String>> {
        Ok(self.lock()?.plant.state_names())
    }

    /// The state: Y \[m, rad\], Yd \[m/s, rad/s\], the current linkages \[A\]; on flexible spans
    /// then the spans' modal coordinates and their rates.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let this = self.lock()?;
        Ok(array(py, this.state.clone(), &[this.state.len()])?.into_any())
    }

    /// The plant's time \[s\].
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(self.lock()?.time)
    }

    /// Turns N of a coil (current = current linkage / N).
    #[getter]
    fn turns(&self) -> PyResult<f64> {
        Ok(self.lock()?.plant.turns())
    }

    /// The voltages held at the start \[V\].
    #[getter]
    fn start_voltages(&self) -> PyResult<Vec<f64>> {
        Ok(self.lock()?.plant.start_voltages().to_vec())
    }

    /// Carries `load` on the vehicle body from now on (a dict: `mass` \[kg\], `position` \[m\]
    /// and `inertia` \[kg m^2\] about its own mass centre, body axes), or none (`None`); a
    /// reset keeps it.
    #[pyo3(signature = (load = None))]
    fn set_load(&self, py: Python<'_>, load: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let mut this = self.lock()?;
        let load = load.map(|l| crate::dynamics::load_of(py, l, &this.geometry)).transpose()?;
        this.plant.set_load(load.as_ref());
        Ok(())
    }

    /// Holds `voltages` \[V\] on the coils, one per head.
    fn set_voltages(&self, py: Python<'_>, voltages: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut this = self.lock()?;
        let this = &mut *this;
        let heads = this.plant.head_names().len();
        let values = arrays::exactly(py, voltages, "voltages", &[heads], "a voltage per head")?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(argument_error(
                py,
                "voltages",
                &format!("element [{i}] is {}, not a finite voltage", values[i]),
            ));
        }
        this.plant.set_voltages(&values);
        Ok(())
    }

    /// Integrates the plant for `dt` \[s\] with the voltages held (the scenario's integration,
    /// every contact with a stop located).
    fn advance(&self, py: Python<'_>, dt: f64) -> PyResult<()> {
        let mut this = self.lock()?;
        let this = &mut *this;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(argument_error(py, "dt", &format!("{dt} is not a step (finite, > 0) [s]")));
        }
        let (plant, state, t) = (&mut this.plant, &mut this.state, this.time);
        py.detach(|| plant.advance(t, state, t + dt))
            .map_err(|e| simulation_error(format!("{}: {e}", this.file.display())))?;
        this.time = t + dt;
        Ok(())
    }

    /// What the heads measure now: air gaps \[m\] (as the gap sensors see them), their rates
    /// \[m/s\] (exact: the gaps' Jacobian times the state's derivative) and the coil currents
    /// \[A\]; three arrays of one value per head.
    #[allow(clippy::type_complexity)]
    fn observe<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let mut this = self.lock()?;
        let this = &mut *this;
        let fail =
            |e: maglev_sim::SimError| simulation_error(format!("{}: {e}", this.file.display()));
        let (t, x) = (this.time, &this.state);
        let outputs = this.plant.outputs(t, x).map_err(fail)?;
        let mut rates = vec![0.0; x.len()];
        this.plant.derivative(t, x, &mut rates).map_err(fail)?;
        let jacobian = this.plant.jacobian(t, x).map_err(fail)?;
        let gap_rates: Vec<f64> = (0..jacobian.c.nrows())
            .map(|i| (0..x.len()).map(|j| jacobian.c[(i, j)] * rates[j]).sum())
            .collect();
        let heads = outputs.air_gaps.len();
        Ok((
            array(py, outputs.air_gaps, &[heads])?.into_any(),
            array(py, gap_rates, &[heads])?.into_any(),
            array(py, outputs.currents, &[heads])?.into_any(),
        ))
    }
}

/// A lock of a run or plant, or the error of one that another thread is using.
fn in_use<'a, T>(
    lock: Result<std::sync::MutexGuard<'a, T>, TryLockError<std::sync::MutexGuard<'a, T>>>,
    what: &str,
) -> PyResult<std::sync::MutexGuard<'a, T>> {
    match lock {
        Ok(guard) => Ok(guard),
        // A panic caught while it was held leaves the state as the panic found it.
        Err(TryLockError::Poisoned(e)) => Ok(e.into_inner()),
        Err(TryLockError::WouldBlock) => Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
            "this {what} is being used by another thread; use it from one thread at a time"
        ))),
    }
}
