//! NumPy arguments and results: every array argument is checked for its type, layout and
//! shape, and a wrong one is refused with the argument's name and the shape it wanted.

use numpy::{
    IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods, ToPyArray,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::errors::argument_error;

/// The values of a float64 array argument (row-major) and its shape.
pub struct Floats<'py> {
    pub shape: Vec<usize>,
    pub values: Values<'py>,
}

/// An argument's numbers: a small array's copied (cheaper than NumPy's borrow tracking), a
/// large one's read in place (a copy of a large batch would cost as much as its evaluation).
pub enum Values<'py> {
    Copied(Vec<f64>),
    Borrowed(PyReadonlyArrayDyn<'py, f64>),
}

/// The most numbers of an argument that are copied rather than borrowed.
const COPIED: usize = 1024;

impl std::ops::Deref for Values<'_> {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        match self {
            Values::Copied(values) => values,
            // Only C-contiguous arrays are borrowed (`contiguous`), whose slice always exists.
            Values::Borrowed(array) => array.as_slice().expect("a C-contiguous array"),
        }
    }
}

/// Reads the array argument `name`. A NumPy array must be float64 and C-contiguous (an
/// integer array or a strided view is refused rather than converted behind the caller's
/// back: a copy of a large batch is the caller's to make); a list or tuple of numbers is
/// converted as `numpy.asarray(value, dtype=float)` would.
pub fn floats<'py>(
    py: Python<'py>,
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Floats<'py>> {
    // The common case first, with one type check: a float64 array.
    if let Ok(array) = value.cast::<PyArrayDyn<f64>>() {
        return contiguous(py, array, name);
    }
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        let dtype = array.dtype();
        return Err(PyTypeError::new_err(format!(
            "{name}: expected a float64 array, got dtype {} (convert it with \
             numpy.asarray({name}, dtype=float))",
            dtype.str().map(|s| s.to_string()).unwrap_or_else(|_| "?".into())
        )));
    }
    let numpy = py.import("numpy")?;
    let converted = numpy.call_method1("asarray", (value, "float64")).map_err(|e| {
        PyTypeError::new_err(format!(
            "{name}: expected a float64 NumPy array or a list of numbers, got {} ({e})",
            type_name(value)
        ))
    })?;
    let array = converted.cast::<PyArrayDyn<f64>>().map_err(|_| {
        PyTypeError::new_err(format!("{name}: numpy.asarray did not give an array"))
    })?;
    contiguous(py, array, name)
}

/// The values of a C-contiguous float64 array, copied.
fn contiguous<'py>(
    py: Python<'py>,
    array: &Bound<'py, PyArrayDyn<f64>>,
    name: &str,
) -> PyResult<Floats<'py>> {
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
    let shape = array.shape().to_vec();
    let values = if array.len() <= COPIED {
        Values::Copied(array.to_vec()?)
    } else {
        Values::Borrowed(array.try_readonly()?)
    };
    Ok(Floats { shape, values })
}

/// Reads states of `width` numbers each: shape (width,) for one state (`None`) or (N, width)
/// for N states (`Some(N)`). `what` says what the numbers are, for the error.
pub fn states<'py>(
    py: Python<'py>,
    value: &Bound<'py, PyAny>,
    name: &str,
    width: usize,
    what: impl Fn() -> String,
) -> PyResult<(Values<'py>, Option<usize>)> {
    let array = floats(py, value, name)?;
    match array.shape.as_slice() {
        [n] if *n == width => Ok((array.values, None)),
        [count, n] if *n == width => Ok((array.values, Some(*count))),
        shape => Err(argument_error(
            py,
            name,
            &format!(
                "expected shape ({width},) or (N, {width}) for {}, got {}",
                what(),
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
    Ok(array.values.to_vec())
}

/// `(6,)`, `(100, 6)`: a shape as NumPy prints it.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// The most numbers a result copies into an array NumPy allocates (faster for a few numbers
/// than handing NumPy a Rust vector to own).
const SMALL: usize = 256;

/// A NumPy array of `shape` holding `values` (row-major): copied into NumPy's memory if
/// small, else handed over without a copy.
pub fn array<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let shape_error = |e: numpy::ndarray::ShapeError| {
        pyo3::exceptions::PyValueError::new_err(format!("shape {shape:?}: {e}"))
    };
    if values.len() <= SMALL {
        let view = numpy::ndarray::ArrayViewD::from_shape(shape, &values).map_err(shape_error)?;
        return Ok(view.to_pyarray(py));
    }
    let values = numpy::ndarray::ArrayD::from_shape_vec(shape, values).map_err(shape_error)?;
    Ok(values.into_pyarray(py))
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "an object".into())
}
