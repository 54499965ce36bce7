//! The package's exceptions and the conversion of the crates' errors into them.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    maglev,
    InputError,
    PyValueError,
    "A file, dictionary or argument that cannot be used: `file`, `field` and `reason` say \
     where and why (`field` is empty for the whole file; `file` names the argument where no \
     file is involved)."
);

pyo3::create_exception!(
    maglev,
    SimulationError,
    PyRuntimeError,
    "A run or a plant step that could not go on (the state diverged, a magnet left its model)."
);

/// `maglev.InputError` of one of the crates' input errors, with its parts as attributes.
pub fn input_error(py: Python<'_>, e: &maglev_geometry::InputError) -> PyErr {
    input_error_parts(py, &e.file.display().to_string(), &e.field, &e.reason, &e.to_string())
}

/// `maglev.InputError` with `file`, `field`, `reason` and the whole `message`.
pub fn input_error_parts(
    py: Python<'_>,
    file: &str,
    field: &str,
    reason: &str,
    message: &str,
) -> PyErr {
    let err = InputError::new_err(message.to_string());
    let value = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail but for memory.
    let _ = value.setattr("file", file);
    let _ = value.setattr("field", field);
    let _ = value.setattr("reason", reason);
    err
}

/// `maglev.InputError` of an argument that is not a file (`argument` names it).
pub fn argument_error(py: Python<'_>, argument: &str, reason: &str) -> PyErr {
    input_error_parts(py, argument, "", reason, &format!("{argument}: {reason}"))
}

/// The error of setting up a scenario's simulation: its input errors as `InputError`, the
/// rest (a tree too large to run, say) also as `InputError`, since it is the scenario that
/// asks for it.
pub fn setup_error(
    py: Python<'_>,
    scenario: &std::path::Path,
    e: &maglev_sim::SetupError,
) -> PyErr {
    scenario_error(py, scenario, "", &e.to_string())
}

/// `maglev.InputError` of a scenario's `text` (an error of the simulation crates, which may
/// or may not begin with the file's name): the message names the file once.
pub fn scenario_error(
    py: Python<'_>,
    scenario: &std::path::Path,
    field: &str,
    text: &str,
) -> PyErr {
    let file = scenario.display().to_string();
    let message =
        if text.starts_with(&file) { text.to_string() } else { format!("{file}: {text}") };
    input_error_parts(py, &file, field, text, &message)
}

/// `maglev.SimulationError` of a failed run or step.
pub fn simulation_error(message: String) -> PyErr {
    SimulationError::new_err(message)
}
