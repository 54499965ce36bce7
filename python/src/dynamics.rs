//! `Geometry` and `Dynamics`: the equations of motion (paper eq. 2, M(Y) Ydd + k(Y, Yd) =
//! g(Y, Yd)) of a geometry from any engine, for one state or a batch of states.

use std::path::PathBuf;
use std::sync::Mutex;

use maglev_dynamics::{
    DynamicsEngine, EngineKind, EquationBatch, InertialParameters, Load, PointKinematics, State,
    StateFile, TreeState, Vector6,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{self, array, Values};
use crate::errors::{argument_error, input_error};

/// The fewest states whose evaluation releases the interpreter's lock.
const DETACH_FROM: usize = 32;

/// The geometries whose engines are generated into the package, by name, with their files'
/// text (so that `Geometry.builtin("conveyor")` works wherever the package is installed).
const BUILTIN: [(&str, &str); 2] = [
    ("conveyor", include_str!("../../geometry/conveyor.json")),
    ("sprung-conveyor", include_str!("../../geometry/sprung-conveyor.json")),
];

/// The names of the built-in geometries.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(name, _)| *name).collect()
}

/// A vehicle geometry, read and checked (docs/formats.md): the vehicle's mass and inertia,
/// its force points, and for a tree its bodies and joints.
#[pyclass(module = "maglev._native", frozen)]
pub struct Geometry {
    pub geometry: maglev_geometry::Geometry,
}

#[pymethods]
impl Geometry {
    /// Reads and checks a geometry file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Geometry> {
        let geometry = maglev_geometry::Geometry::read(&path).map_err(|e| input_error(py, &e))?;
        Ok(Geometry { geometry })
    }

    /// Checks a geometry given as JSON text; `file` names it in errors and resolves nothing
    /// (a geometry names no other file).
    #[staticmethod]
    #[pyo3(signature = (text, file = "<dict>"))]
    fn parse(py: Python<'_>, text: &str, file: &str) -> PyResult<Geometry> {
        let geometry = maglev_geometry::Geometry::parse(file.as_ref(), text)
            .map_err(|e| input_error(py, &e))?;
        Ok(Geometry { geometry })
    }

    /// A geometry built into the package by name (`BUILTIN_GEOMETRIES`): the conveyor of the
    /// paper and the sprung conveyor, whose generated engines the package holds.
    #[staticmethod]
    fn builtin(py: Python<'_>, name: &str) -> PyResult<Geometry> {
        let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name) else {
            return Err(argument_error(
                py,
                "name",
                &format!("no built-in geometry `{name}`; there are {:?}", builtin_names()),
            ));
        };
        Geometry::parse(py, text, &format!("<built-in {name}>"))
    }

    /// The geometry's `name`.
    #[getter]
    fn name(&self) -> &str {
        self.geometry.name()
    }

    /// Number of coordinates of Y: 6, plus one per joint of a tree.
    #[getter]
    fn coordinate_count(&self) -> usize {
        self.geometry.coordinate_count()
    }

    /// The vehicle body's mass \[kg\] (a tree's other bodies not included).
    #[getter]
    fn mass(&self) -> f64 {
        self.geometry.mass()
    }

    /// The force points' names, in the order of forces and kinematics.
    #[getter]
    fn point_names(&self) -> Vec<String> {
        self.geometry.points().iter().map(|p| p.name.clone()).collect()
    }

    /// True for a tree of bodies (joints beyond the vehicle's six coordinates).
    #[getter]
    fn is_multibody(&self) -> bool {
        self.geometry.is_multibody()
    }

    /// The equations of motion of this geometry on an engine: `generated` (code generated at
    /// build time, for the built-in geometries), `tape` (derived now by the CAS, any geometry),
    /// `compiled` (the tape compiled to machine code), `recursive` (the hand-written
    /// Newton-Euler / recursive engine; also `reference`). `None`: generated where there is
    /// such code, else tape.
    #[pyo3(signature = (engine = None))]
    fn dynamics(&self, py: Python<'_>, engine: Option<&str>) -> PyResult<Dynamics> {
        let geometry = &self.geometry;
        let generated = || DynamicsEngine::generated(geometry);
        let derivation = |e: String| argument_error(py, "engine", &e);
        let (engine, kind) = match engine {
            None => match generated() {
                Some(engine) => (engine, EngineKind::Generated),
                None => (
                    py.detach(|| DynamicsEngine::tape(geometry))
                        .map_err(|e| derivation(e.to_string()))?,
                    EngineKind::Tape,
                ),
            },
            Some("generated") => match generated() {
                Some(engine) => (engine, EngineKind::Generated),
                None => {
                    return Err(argument_error(
                        py,
                        "engine",
                        &format!(
                            "code was generated for the geometries {:?} only, not for `{}`; \
                             use engine=\"tape\" (any geometry) or generate code with `maglev \
                             codegen`",
                            maglev_dynamics::GENERATED_GEOMETRIES,
                            geometry.name()
                        ),
                    ))
                }
            },
            Some("tape") => (
                py.detach(|| DynamicsEngine::tape(geometry))
                    .map_err(|e| derivation(e.to_string()))?,
                EngineKind::Tape,
            ),
            Some("compiled") => (
                py.detach(|| DynamicsEngine::compiled(geometry))
                    .map_err(|e| derivation(e.to_string()))?,
                EngineKind::Compiled,
            ),
            Some("recursive" | "reference") => {
                (DynamicsEngine::reference(geometry), EngineKind::Reference)
            }
            Some(other) => {
                return Err(argument_error(
                    py,
                    "engine",
                    &format!(
                        "unknown engine `{other}`; expected \"generated\", \"tape\", \
                         \"compiled\" or \"recursive\""
                    ),
                ))
            }
        };
        Ok(Dynamics {
            coordinates: engine.coordinate_count(),
            points: engine.points().len(),
            engine: Mutex::new(engine),
            kind,
            geometry: geometry.clone(),
            vehicle: InertialParameters::of_geometry(geometry),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Geometry(name={:?}, coordinates={}, points={})",
            self.geometry.name(),
            self.geometry.coordinate_count(),
            self.geometry.points().len()
        )
    }
}

/// The equations of motion of one geometry on one engine. Every method takes one state (Y of
/// shape (n,)) or a batch (shape (N, n)) and returns one result or N of them; a batch is
/// computed in Rust with the interpreter's lock released, and each of its results equals the
/// single call's bit for bit.
#[pyclass(module = "maglev._native", frozen)]
pub struct Dynamics {
    /// One engine, used by one thread at a time (engines keep scratch space).
    engine: Mutex<DynamicsEngine>,
    kind: EngineKind,
    geometry: maglev_geometry::Geometry,
    /// The unloaded vehicle's mass, first moment and inertia about O.
    vehicle: InertialParameters,
    coordinates: usize,
    points: usize,
}

/// The states of a call: Y and Yd of each (row-major), and N for a batch.
struct States<'py> {
    coordinates: Values<'py>,
    rates: Values<'py>,
    batch: Option<usize>,
}

impl States<'_> {
    fn count(&self) -> usize {
        self.batch.unwrap_or(1)
    }

    /// The shape of a result of `per_state` numbers per state.
    fn shape(&self, per_state: &[usize]) -> Vec<usize> {
        self.batch.into_iter().chain(per_state.iter().copied()).collect()
    }
}

impl Dynamics {
    /// Reads Y (`q`) and Yd (`qd`, zeros if `None`), which must agree in shape and be finite.
    fn states<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<States<'py>> {
        let n = self.coordinates;
        let name = self.geometry.name();
        let what = || format!("the {n} coordinates of `{name}`");
        let (coordinates, batch) = arrays::states(py, q, "q", n, what)?;
        let rates = match qd {
            None => Values::Copied(vec![0.0; coordinates.len()]),
            Some(qd) => {
                let (rates, rate_batch) =
                    arrays::states(py, qd, "qd", n, || format!("the rates of {}", what()))?;
                if rate_batch != batch {
                    let shape = |b: Option<usize>| {
                        arrays::shape_text(&b.into_iter().chain([n]).collect::<Vec<_>>())
                    };
                    return Err(argument_error(
                        py,
                        "qd",
                        &format!(
                            "has shape {} but q has shape {}",
                            shape(rate_batch),
                            shape(batch)
                        ),
                    ));
                }
                rates
            }
        };
        for (name, values) in [("q", &*coordinates), ("qd", &*rates)] {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                let at = match batch {
                    Some(_) => format!("[{}, {}]", i / n, i % n),
                    None => format!("[{i}]"),
                };
                return Err(argument_error(
                    py,
                    name,
                    &format!("element {at} is {}, not a finite number", values[i]),
                ));
            }
        }
        Ok(States { coordinates, rates, batch })
    }

    /// Reads the point forces: an array (P, 3) (the same for every state) or (N, P, 3), or a
    /// dict from point name to 3 numbers; in each point's body axes \[N\].
    fn forces(
        &self,
        py: Python<'_>,
        forces: Option<&Bound<'_, PyAny>>,
        states: &States,
    ) -> PyResult<Option<Vec<f64>>> {
        let Some(forces) = forces else { return Ok(None) };
        let points = self.points;
        let names = self.geometry.points();
        let per_state = if let Ok(dict) = forces.cast::<PyDict>() {
            let mut flat = vec![0.0; 3 * points];
            for (key, value) in dict.iter() {
                let name: String = key.extract().map_err(|_| {
                    argument_error(py, "forces", "a dict of forces must be keyed by point name")
                })?;
                let index = names.iter().position(|p| p.name == name).ok_or_else(|| {
                    argument_error(
                        py,
                        "forces",
                        &format!("no point `{name}` in geometry `{}`", self.geometry.name()),
                    )
                })?;
                let force =
                    arrays::exactly(py, &value, &format!("forces[{name:?}]"), &[3], "a force")?;
                flat[3 * index..3 * index + 3].copy_from_slice(&force);
            }
            flat
        } else {
            let array = arrays::floats(py, forces, "forces")?;
            match (array.shape.as_slice(), states.batch) {
                ([p, 3], _) if *p == points => array.values.to_vec(),
                ([count, p, 3], Some(n)) if *p == points && *count == n => {
                    return checked_forces(py, array.values.to_vec())
                }
                (shape, batch) => {
                    let wanted = match batch {
                        Some(n) => format!("({points}, 3) or ({n}, {points}, 3)"),
                        None => format!("({points}, 3)"),
                    };
                    return Err(argument_error(
                        py,
                        "forces",
                        &format!(
                            "expected shape {wanted} (a force on each of the {points} points), \
                             or a dict by point name; got {}",
                            arrays::shape_text(shape)
                        ),
                    ));
                }
            }
        };
        let all: Vec<f64> = std::iter::repeat_n(per_state, states.count()).flatten().collect();
        checked_forces(py, all)
    }

    /// The inertial parameters with `load` on board (a dict: `mass` \[kg\], `position` \[m\],
    /// `inertia` \[kg m^2\] about its own mass centre, as in a state file), checked as a state
    /// file's load is.
    fn parameters(
        &self,
        py: Python<'_>,
        load: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<InertialParameters> {
        let Some(load) = load else { return Ok(self.vehicle) };
        Ok(self.vehicle.with_load(&load_of(py, load, &self.geometry)?))
    }

    /// The states and M and k of a call without point forces or gravity (g is then zero).
    fn without_forces<'py>(
        &self,
        py: Python<'py>,
        (q, qd): (&Bound<'py, PyAny>, Option<&Bound<'py, PyAny>>),
        load: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(States<'py>, EquationBatch)> {
        self.with_forces(py, (q, qd), None, load, 0.0)
    }

    /// The states and M, k and g of a call with point forces, a load and gravity.
    fn with_forces<'py>(
        &self,
        py: Python<'py>,
        (q, qd): (&Bound<'py, PyAny>, Option<&Bound<'py, PyAny>>),
        forces: Option<&Bound<'py, PyAny>>,
        load: Option<&Bound<'py, PyAny>>,
        g0: f64,
    ) -> PyResult<(States<'py>, EquationBatch)> {
        let states = self.states(py, q, qd)?;
        let forces = self.forces(py, forces, &states)?;
        let parameters = self.parameters(py, load)?;
        let out = self.evaluate(py, &states, forces.as_deref(), &parameters, g0)?;
        Ok((states, out))
    }

    /// M, k and g of every state, with the lock released.
    fn evaluate(
        &self,
        py: Python<'_>,
        states: &States,
        forces: Option<&[f64]>,
        parameters: &InertialParameters,
        g0: f64,
    ) -> PyResult<EquationBatch> {
        if !(g0.is_finite() && g0 >= 0.0) {
            return Err(argument_error(
                py,
                "g0",
                &format!("{g0} is not a gravity (finite, >= 0) [m/s^2]"),
            ));
        }
        let n = self.coordinates;
        let count = states.count();
        reserve(count.saturating_mul(n * n + 2 * n), "the results")?;
        let engine = &self.engine;
        let (coordinates, rates): (&[f64], &[f64]) = (&states.coordinates, &states.rates);
        let compute = || {
            let mut out = EquationBatch::zeros(n, count);
            let engine = engine.lock().unwrap_or_else(|e| e.into_inner());
            engine.equations_batch(parameters, (coordinates, rates), forces, g0, &mut out);
            out
        };
        // Releasing and taking back the interpreter's lock costs about as much as a few states.
        Ok(if count < DETACH_FROM { compute() } else { py.detach(compute) })
    }
}

/// Refuses (`MemoryError`) a result of `numbers` doubles that cannot be allocated, before
/// anything is computed: a failed allocation later would end the process.
fn reserve(numbers: usize, what: &str) -> PyResult<()> {
    if numbers < 1 << 24 {
        return Ok(()); // 128 MB: no need to ask first
    }
    let mut probe: Vec<f64> = Vec::new();
    probe.try_reserve_exact(numbers).map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "{what} of this batch are {numbers} numbers ({:.1} GB), more than can be allocated",
            numbers as f64 * 8e-9
        ))
    })
}

/// A load given as a dict (`mass` \[kg\], `position` \[m\], `inertia` \[kg m^2\] about its
/// own mass centre; NumPy numbers and arrays taken), checked as a state file's load is.
pub fn load_of(
    py: Python<'_>,
    load: &Bound<'_, PyAny>,
    geometry: &maglev_geometry::Geometry,
) -> PyResult<Load> {
    let json = py.import("json")?;
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("default", py.import("maglev")?.getattr("_json_value")?)?;
    kwargs.set_item("allow_nan", false)?;
    let text: String = json
        .call_method("dumps", (load,), Some(&kwargs))
        .and_then(|t| t.extract())
        .map_err(|e| argument_error(py, "load", &format!("not a dict of numbers: {e}")))?;
    let zeros = serde_json::json!(vec![0.0; geometry.coordinate_count()]);
    let state = format!("{{\"Y\": {zeros}, \"Yd\": {zeros}, \"load\": {text}}}");
    let file = StateFile::parse_for("<load argument>".as_ref(), &state, geometry)
        .map_err(|e| input_error(py, &e))?;
    file.load.ok_or_else(|| argument_error(py, "load", "null is not a load"))
}

/// Forces must be finite.
fn checked_forces(py: Python<'_>, forces: Vec<f64>) -> PyResult<Option<Vec<f64>>> {
    if let Some(i) = forces.iter().position(|f| !f.is_finite()) {
        return Err(argument_error(
            py,
            "forces",
            &format!("component {i} (flat) is {}, not a finite number", forces[i]),
        ));
    }
    Ok(Some(forces))
}

#[pymethods]
impl Dynamics {
    /// The engine: `generated`, `tape`, `compiled` or `reference` (the recursive one).
    #[getter]
    fn engine(&self) -> &'static str {
        self.kind.name()
    }

    /// Number of coordinates n of Y.
    #[getter]
    fn coordinate_count(&self) -> usize {
        self.coordinates
    }

    /// The force points' names, in the order of `forces` and of the kinematics.
    #[getter]
    fn point_names(&self) -> Vec<String> {
        self.geometry.points().iter().map(|p| p.name.clone()).collect()
    }

    /// M(Y), k(Y, Yd) and g(Y, Yd) of eq. 2 at once: M \[kg, kg m, kg m^2\] of shape (n, n) or
    /// (N, n, n), k and g \[N, N m\] of shape (n,) or (N, n). `forces`: a force on each point
    /// in its body's axes \[N\], (P, 3), (N, P, 3) or a dict by point name; `load`: a dict
    /// (`mass`, `position`, `inertia`); `g0` \[m/s^2\].
    #[pyo3(signature = (q, qd = None, forces = None, load = None, g0 = maglev_dynamics::STANDARD_GRAVITY))]
    #[allow(clippy::type_complexity)]
    fn equations<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: Option<&Bound<'py, PyAny>>,
        forces: Option<&Bound<'py, PyAny>>,
        load: Option<&Bound<'py, PyAny>>,
        g0: f64,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (states, out) = self.with_forces(py, (q, qd), forces, load, g0)?;
        let n = self.coordinates;
        Ok((
            array(py, out.mass_matrices, &states.shape(&[n, n]))?.into_any(),
            array(py, out.gyroscopic, &states.shape(&[n]))?.into_any(),
            array(py, out.generalized_forces, &states.shape(&[n]))?.into_any(),
        ))
    }

    /// M(Y) \[kg, kg m, kg m^2\]: (n, n) for q of shape (n,), (N, n, n) for (N, n).
    #[pyo3(signature = (q, load = None))]
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        load: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (states, out) = self.without_forces(py, (q, None), load)?;
        let n = self.coordinates;
        Ok(array(py, out.mass_matrices, &states.shape(&[n, n]))?.into_any())
    }

    /// k(Y, Yd), the generalised gyroscopic (velocity-dependent) forces of eq. 2 that M Ydd
    /// balances with g: M Ydd = g - k \[N, N m\]; (n,) or (N, n).
    #[pyo3(signature = (q, qd, load = None))]
    fn bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        load: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (states, out) = self.without_forces(py, (q, Some(qd)), load)?;
        Ok(array(py, out.gyroscopic, &states.shape(&[self.coordinates]))?.into_any())
    }

    /// g(Y, Yd), the generalised applied forces: gravity and the point forces (and a tree's
    /// joint springs and dampers) \[N, N m\]; (n,) or (N, n).
    #[pyo3(signature = (q, qd = None, forces = None, load = None, g0 = maglev_dynamics::STANDARD_GRAVITY))]
    fn generalized_forces<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: Option<&Bound<'py, PyAny>>,
        forces: Option<&Bound<'py, PyAny>>,
        load: Option<&Bound<'py, PyAny>>,
        g0: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (states, out) = self.with_forces(py, (q, qd), forces, load, g0)?;
        Ok(array(py, out.generalized_forces, &states.shape(&[self.coordinates]))?.into_any())
    }

    /// The inertial position \[m\] and velocity \[m/s\] of every point, p_I = r + R p (paper
    /// III.E): two arrays of shape (P, 3), or (N, P, 3) for a batch.
    #[pyo3(signature = (q, qd = None))]
    fn point_kinematics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let states = self.states(py, q, qd)?;
        let (n, points, count) = (self.coordinates, self.points, states.count());
        reserve(count.saturating_mul(6 * points), "the point kinematics")?;
        let engine = &self.engine;
        let (coordinates, rates): (&[f64], &[f64]) = (&states.coordinates, &states.rates);
        let (positions, velocities) = py.detach(|| {
            let engine = engine.lock().unwrap_or_else(|e| e.into_inner());
            let mut out = vec![PointKinematics::default(); points];
            let mut positions = Vec::with_capacity(count * points * 3);
            let mut velocities = Vec::with_capacity(count * points * 3);
            for i in 0..count {
                let (y, yd) = (&coordinates[i * n..][..n], &rates[i * n..][..n]);
                match &*engine {
                    DynamicsEngine::Rigid(e) => e.point_kinematics(
                        &State {
                            coordinates: Vector6::from_column_slice(y),
                            rates: Vector6::from_column_slice(yd),
                        },
                        &mut out,
                    ),
                    DynamicsEngine::Tree(e) => e.point_kinematics(
                        &TreeState { coordinates: y.to_vec().into(), rates: yd.to_vec().into() },
                        &mut out,
                    ),
                }
                for k in &out {
                    positions.extend(k.position.iter());
                    velocities.extend(k.velocity.iter());
                }
            }
            (positions, velocities)
        });
        let shape = states.shape(&[points, 3]);
        Ok((array(py, positions, &shape)?.into_any(), array(py, velocities, &shape)?.into_any()))
    }

    fn __repr__(&self) -> String {
        format!("Dynamics(geometry={:?}, engine={:?})", self.geometry.name(), self.kind.name())
    }
}
