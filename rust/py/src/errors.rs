//! Core errors as Python exceptions.

use pyo3::exceptions::PyValueError;
use pyo3::PyErr;
use wheelleg_core::Error;

/// A core error as a `ValueError` whose message names the bad value.
pub fn to_py(err: Error) -> PyErr {
    PyValueError::new_err(err.to_string())
}

/// A core error at element `index` of a vectorised call.
pub fn to_py_at(err: Error, index: usize) -> PyErr {
    PyValueError::new_err(format!("at index {index}: {err}"))
}
