//! Information-gain helpers exposed for analysis and testing.

use nalgebra::{Matrix4, Vector4};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::errors::{guard, named, to_py_err};
use crate::gain::crossing::{check_crossing_args, crossing_probs};
use crate::scene::Ray;

/// Probabilities `(right, left)` that a pedestrian with joint Gaussian `(x_t, y_t, x_{t+1},
/// y_{t+1}) ~ N(mean, cov)` crosses the upward ray at `x` (from `y0` up to `top`) between t
/// and t+1, left to right and right to left (paper eq. 8).
#[pyfunction]
#[pyo3(signature = (mean, cov, x, y0, top = f64::INFINITY))]
pub fn crossing_probabilities(
    py: Python<'_>,
    mean: PyReadonlyArray1<'_, f64>,
    cov: PyReadonlyArray2<'_, f64>,
    x: f64,
    y0: f64,
    top: f64,
) -> PyResult<(f64, f64)> {
    let m = mean.as_array();
    let s = cov.as_array();
    if m.len() != 4 || s.shape() != [4, 4] {
        return Err(named(
            py,
            "InvalidArgumentError",
            format!(
                "mean must have shape (4,) and cov (4, 4), got {:?} and {:?}",
                m.shape(),
                s.shape()
            ),
        ));
    }
    let mv = Vector4::from_iterator(m.iter().copied());
    let sv = Matrix4::from_fn(|i, j| s[[i, j]]);
    let ray = Ray {
        obstacle: 1,
        origin: [x, y0],
        top,
    };
    check_crossing_args(&mv, &sv, &ray).map_err(to_py_err)?;
    guard(|| Ok(crossing_probs(&mv, &sv, &ray)))
}
