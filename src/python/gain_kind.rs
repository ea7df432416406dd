//! The gain-kind names as the core reads them.

use pyo3::prelude::*;

use super::errors::named;
use crate::gain::GainKind;

/// The canonical name of the gain kind `value` (`"hybrid:1"` reads as `"hybrid"`, the default
/// weight), or an `InvalidArgumentError` naming `field` and the value.
#[pyfunction]
#[pyo3(signature = (value, field = "gain"))]
pub fn parse_gain(py: Python<'_>, value: &str, field: &str) -> PyResult<String> {
    value
        .parse::<GainKind>()
        .map(|k| k.to_string())
        .map_err(|e| named(py, "InvalidArgumentError", format!("{field} = {value:?}: {e}")))
}
