//! The parameter table (`hig_env::params`) for Python: its rows, and the check of one argument.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use super::convert::shown;
use super::errors::named;
use crate::params::{check, parameters, Input, ParamError, Value};

fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::None => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Int(i) => PyInt::new(py, *i).into_any(),
        Value::UInt(u) => PyInt::new(py, *u).into_any(),
        Value::Float(f) => PyFloat::new(py, *f).into_any(),
        Value::Str(s) => PyString::new(py, s).into_any(),
    })
}

/// The rows of the table: dicts with `name`, `type`, `default`, `check` (what it accepts, as
/// `must be ...`), `choices` (the strings of a choice, else None), `scopes` (the calls that take it) and `doc`.
#[pyfunction]
pub fn parameters_table(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    parameters()
        .iter()
        .map(|p| {
            let d = PyDict::new(py);
            d.set_item("name", p.name)?;
            d.set_item("type", p.check.type_name())?;
            d.set_item("default", value_to_py(py, &p.default)?)?;
            d.set_item("check", p.check.wanted())?;
            d.set_item("choices", p.check.choices().map(|c| c.to_vec()))?;
            d.set_item("scopes", p.scopes.iter().map(|s| s.name()).collect::<Vec<_>>())?;
            d.set_item("doc", p.doc)?;
            Ok(d)
        })
        .collect()
}

/// The checked value of the argument `value` of the parameter `name` (a bool, int, float, str
/// or None; the scene name in lower case, an int as a float for a float parameter). A value it
/// refuses raises `InvalidArgumentError` "`<name> must be ..., got <value>`"; an unknown name
/// raises `KeyError`. `argument` names another argument checked by the rule of `name`'s row
/// (the message then names `argument`).
#[pyfunction]
#[pyo3(signature = (name, value, argument = None))]
pub fn check_parameter<'py>(
    name: &str,
    value: &Bound<'py, PyAny>,
    argument: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let py = value.py();
    let text;
    let input = if value.is_none() {
        Input::None
    } else if value.is_instance_of::<PyBool>() {
        Input::Bool(value.extract::<bool>()?)
    } else if value.is_instance_of::<PyInt>() {
        match (value.extract::<i64>(), value.extract::<u64>()) {
            (Ok(i), _) => Input::Int(i),
            (_, Ok(u)) => Input::UInt(u),
            _ => Input::BigInt(value.extract::<f64>().ok().filter(|f| f.is_finite())),
        }
    } else if value.is_instance_of::<PyFloat>() {
        Input::Float(value.extract::<f64>()?)
    } else if value.is_instance_of::<PyString>() {
        text = value.extract::<String>()?;
        Input::Str(&text)
    } else {
        Input::Other
    };
    match check(name, &input) {
        Ok(v) => value_to_py(py, &v),
        Err(ParamError::Unknown { name }) => Err(pyo3::exceptions::PyKeyError::new_err(name)),
        Err(ParamError::Invalid { name, wanted, detail }) => Err(named(
            py,
            "InvalidArgumentError",
            format!("{} {wanted}, got {}{detail}", argument.unwrap_or(name), shown(value)),
        )),
    }
}
