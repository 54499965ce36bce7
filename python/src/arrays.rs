//! NumPy arguments and results: every array argument is checked for its type, layout and
//! shape, and a wrong one is refused with the argument's name and the shape it wanted.

use numpy::{
    PyArray1, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::errors::argument_error;

/// The values of a float64 array argument (copied, row-major) and its shape.
pub struct Floats {
    pub shape: Vec<usize>,
    pub values: Vec<f64>,
}

/// Reads the array argument `name`. A NumPy array must be float64 and C-contiguous (an
/// integer array or a strided view is refused rather than converted behind the caller's
/// back: a copy of a large batch is the caller's to make); a list or tuple of numbers is
/// converted as `numpy.asarray(value, dtype=float)` would.
pub fn floats(py: Python<'_>, value: &Bound<'_, PyAny>, name: &str) -> PyResult<Floats> {
    let array = match value.cast::<PyUntypedArray>() {
        Ok(array) => array.clone(),
        Err(_) => {
            let numpy = py.import("numpy")?;
            let converted = numpy.call_method1("asarray", (value, "float64")).map_err(|e| {
                PyTypeError::new_err(format!(
                    "{name}: expected a float64 NumPy array or a list of numbers, got {} ({e})",
                    type_name(value)
                ))
            })?;
            converted.cast_into::<PyUntypedArray>().map_err(|_| {
                PyTypeError::new_err(format!("{name}: numpy.asarray did not give an array"))
            })?
        }
    };
    let dtype = array.dtype();
    if !dtype.is_equiv_to(&numpy::dtype::<f64>(py)) {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a float64 array, got dtype {} (convert it with \
             numpy.asarray({name}, dtype=float))",
            dtype.str().map(|s| s.to_string()).unwrap_or_else(|_| "?".into())
        )));
    }
    if !array.is_c_contiguous() {
        return Err(argument_error(
            py,
            name,
            &format!(
                "the array of shape {} is not C-contiguous (a strided slice or a transpose); \
                 pass numpy.ascontiguousarray({name})",
                shape_text(array.shape())
            ),
        ));
    }
    let typed = array.cast::<PyArrayDyn<f64>>()?;
    let shape = array.shape().to_vec();
    let values = typed.readonly().as_slice()?.to_vec();
    Ok(Floats { shape, values })
}

/// Reads states of `width` numbers each: shape (width,) for one state (`None`) or (N, width)
/// for N states (`Some(N)`). `what` says what the numbers are, for the error.
pub fn states(
    py: Python<'_>,
    value: &Bound<'_, PyAny>,
    name: &str,
    width: usize,
    what: &str,
) -> PyResult<(Vec<f64>, Option<usize>)> {
    let array = floats(py, value, name)?;
    match array.shape.as_slice() {
        [n] if *n == width => Ok((array.values, None)),
        [count, n] if *n == width => Ok((array.values, Some(*count))),
        shape => Err(argument_error(
            py,
            name,
            &format!(
                "expected shape ({width},) or (N, {width}) for {what}, got {}",
                shape_text(shape)
            ),
        )),
    }
}

/// Reads an array of exactly `shape`.
pub fn exactly(
    py: Python<'_>,
    value: &Bound<'_, PyAny>,
    name: &str,
    shape: &[usize],
    what: &str,
) -> PyResult<Vec<f64>> {
    let array = floats(py, value, name)?;
    if array.shape != shape {
        return Err(argument_error(
            py,
            name,
            &format!(
                "expected shape {} for {what}, got {}",
                shape_text(shape),
                shape_text(&array.shape)
            ),
        ));
    }
    Ok(array.values)
}

/// `(6,)`, `(100, 6)`: a shape as NumPy prints it.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// A NumPy array of `shape` holding `values` (row-major), without a copy.
pub fn array<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, values).reshape(shape.to_vec())
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "an object".into())
}
