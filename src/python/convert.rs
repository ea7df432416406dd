//! Conversions between NumPy arrays and core types, with argument checks.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use super::errors::named;
use crate::Point;

/// The cache policy of a Python `cache` argument: `True` (the default folder,
/// `$HIG_ENV_CACHE_DIR`), `False` or `None` (no cache), or a folder (`str` / path).
pub(crate) fn cache_policy(py: Python<'_>, cache: &Bound<'_, PyAny>) -> PyResult<crate::cache::CachePolicy> {
    use crate::cache::CachePolicy;
    if cache.is_none() {
        return Ok(CachePolicy::Off);
    }
    if let Ok(b) = cache.cast::<pyo3::types::PyBool>() {
        return Ok(if b.is_true() {
            CachePolicy::Default
        } else {
            CachePolicy::Off
        });
    }
    match cache.extract::<std::path::PathBuf>() {
        Ok(p) => Ok(CachePolicy::Dir(p)),
        Err(_) => Err(named(
            py,
            "InvalidArgumentError",
            format!("cache must be True, False, None or a folder, got {}", shown(cache)),
        )),
    }
}

/// Convert the argument `name` of a constructor, raising `InvalidArgumentError` naming the
/// argument and its value instead of PyO3's `TypeError` / `OverflowError` (the functions and
/// methods get the same mapping from `hig_env/_core_arguments.py`).
pub(crate) fn arg<'a, 'py, T>(obj: &'a Bound<'py, PyAny>, name: &str) -> PyResult<T>
where
    T: FromPyObject<'a, 'py>,
    T::Error: Into<PyErr>,
{
    obj.extract::<T>().map_err(|e| {
        let py = obj.py();
        let e: PyErr = e.into();
        let value = shown(obj);
        named(
            py,
            "InvalidArgumentError",
            format!("argument '{name}' = {value}: {}", e.value(py)),
        )
    })
}

/// A short repr of `v` for a message (at most 80 characters however `v` is built:
/// `hig_env.errors.short_repr`, which shows containers to a bounded depth and length and cuts
/// long strings, instead of `repr`, which a nested list of shared references makes gigabytes
/// long). Without that function (the package not importable), the type's name.
pub(crate) fn shown(v: &Bound<'_, PyAny>) -> String {
    let py = v.py();
    let text = py
        .import("hig_env.errors")
        .and_then(|m| m.getattr("short_repr"))
        .and_then(|f| f.call1((v,)))
        .and_then(|r| r.extract::<String>());
    match text {
        Ok(t) if t.chars().count() <= 80 => t,
        Ok(t) => t.chars().take(77).collect::<String>() + "...",
        Err(_) => format!(
            "<{}>",
            v.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into())
        ),
    }
}

/// `v` is a bool (Python's or NumPy's), which is not read as a number.
fn is_bool(v: &Bound<'_, PyAny>) -> bool {
    v.is_instance_of::<pyo3::types::PyBool>() || v.get_type().name().map(|n| n == "bool").unwrap_or(false)
}

/// One real number (a Python or NumPy int or float; not a bool, a string or bytes) as `f64`;
/// anything else raises `InvalidArgumentError` naming the argument.
pub(crate) fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    use pyo3::types::{PyByteArray, PyBytes, PyString};
    let text =
        obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() || obj.is_instance_of::<PyByteArray>();
    match (text || is_bool(obj), obj.extract::<f64>()) {
        (false, Ok(v)) => Ok(v),
        _ => Err(named(
            obj.py(),
            "InvalidArgumentError",
            format!("{name} must be a real number, got {}", shown(obj)),
        )),
    }
}

/// A sequence of real numbers (each as [`real`]); a string, bytes or another element raises
/// `InvalidArgumentError` naming the argument.
pub(crate) fn reals(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    use pyo3::types::{PyByteArray, PyBytes, PyString};
    let bad = || {
        named(
            obj.py(),
            "InvalidArgumentError",
            format!("{name} must be a sequence of real numbers, got {}", shown(obj)),
        )
    };
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() || obj.is_instance_of::<PyByteArray>() {
        return Err(bad());
    }
    let items = obj.try_iter().map_err(|_| bad())?;
    items
        .map(|v| v.and_then(|v| real(&v, name)).map_err(|_| bad()))
        .collect()
}

/// Read an `(N, 2)` float array of points, rejecting other shapes and non-finite values.
pub(crate) fn points_from_array(py: Python<'_>, what: &str, arr: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Point>> {
    let a = arr.as_array();
    if a.ncols() != 2 {
        return Err(named(
            py,
            "InvalidArgumentError",
            format!("{what} must have shape (N, 2), got {:?}", a.shape()),
        ));
    }
    let mut out = Vec::with_capacity(a.nrows());
    for (i, row) in a.rows().into_iter().enumerate() {
        let p = [row[0], row[1]];
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(named(
                py,
                "InvalidArgumentError",
                format!("{what}[{i}] is not finite: {p:?}"),
            ));
        }
        out.push(p);
    }
    Ok(out)
}

/// An `(N, 2)` array from points.
pub(crate) fn points_to_array<'py>(py: Python<'py>, pts: &[Point]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    Array2::from_shape_vec((pts.len(), 2), flat)
        .expect("shape matches length")
        .into_pyarray(py)
}
