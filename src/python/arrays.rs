//! The NumPy arrays and the argument checks shared by the model, belief and mixture bindings.

use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArray4};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::errors::named;
use crate::{Point, Word};

/// `InvalidArgumentError` with `msg`.
pub(super) fn invalid(py: Python<'_>, msg: String) -> PyErr {
    named(py, "InvalidArgumentError", msg)
}

/// A 1-D array of `v`.
pub(super) fn arr1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

/// The 2-D array of `shape` holding `v` in row-major order.
pub(super) fn arr2<'py>(py: Python<'py>, shape: (usize, usize), v: Vec<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec(shape, v)
        .expect("shape matches length")
        .into_pyarray(py)
}

/// The 3-D array of `shape` holding `v` in row-major order.
pub(super) fn arr3<'py>(py: Python<'py>, shape: (usize, usize, usize), v: Vec<f64>) -> Bound<'py, PyArray3<f64>> {
    Array3::from_shape_vec(shape, v)
        .expect("shape matches length")
        .into_pyarray(py)
}

/// The 4-D array of `shape` holding `v` in row-major order.
pub(super) fn arr4<'py>(
    py: Python<'py>,
    shape: (usize, usize, usize, usize),
    v: Vec<f64>,
) -> Bound<'py, PyArray4<f64>> {
    Array4::from_shape_vec(shape, v)
        .expect("shape matches length")
        .into_pyarray(py)
}

/// The letters of `w` as a tuple.
pub(super) fn word_tuple<'py>(py: Python<'py>, w: &Word) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, w.letters())
}

/// The two numbers of a point argument, or `InvalidArgumentError` naming the count.
pub(super) fn pair(py: Python<'_>, what: &str, v: &[f64]) -> PyResult<[f64; 2]> {
    match v {
        [a, b] => Ok([*a, *b]),
        _ => Err(invalid(
            py,
            format!(
                "{what} must be a point (x, y), got {} number{}",
                v.len(),
                if v.len() == 1 { "" } else { "s" }
            ),
        )),
    }
}

/// `p`, or `InvalidArgumentError` naming `what` when a coordinate is not finite.
pub(super) fn finite_point(py: Python<'_>, what: &str, p: [f64; 2]) -> PyResult<Point> {
    if p[0].is_finite() && p[1].is_finite() {
        Ok(p)
    } else {
        Err(invalid(py, format!("{what} is not finite: {p:?}")))
    }
}
