//! `hig_env._core` action table (the discrete action encoding of `crate::env::action`) and the
//! conversion and check of the actions the Python envs are given.

use pyo3::prelude::*;

use super::convert::shown;
use super::errors::named;
use crate::env::action::{
    decode_continuous, decode_discrete, encode_discrete, move_heading_deg, nearest_move, split_discrete, N_DISCRETE,
    N_MOVES,
};
use crate::env::EnvError;

/// `(action, move, sense, heading in degrees or None)` for every discrete action `0..18`,
/// `action = move + 9 * sense`; move 0 stays, move `k = 1..8` heads `(k - 1) * 45` degrees
/// counter-clockwise from +x.
#[pyfunction]
pub fn action_table() -> Vec<(usize, usize, bool, Option<f64>)> {
    (0..N_DISCRETE)
        .map(|a| {
            let (m, s) = split_discrete(a);
            (a, m, s, move_heading_deg(m))
        })
        .collect()
}

/// The discrete action of `move` (`0..9`) with or without sensing: `move + 9 * sense`.
#[pyfunction]
#[pyo3(signature = (r#move, sense))]
pub fn encode_action(py: Python<'_>, r#move: usize, sense: bool) -> PyResult<usize> {
    if r#move >= N_MOVES {
        return Err(named(
            py,
            "InvalidArgumentError",
            format!("move must be in 0..{}, got {}", N_MOVES - 1, r#move),
        ));
    }
    Ok(encode_discrete(r#move, sense))
}

/// The move (1..8) whose heading is nearest to the displacement `(dx, dy)`; 0 (stay) when the
/// displacement is shorter than `min_len`.
#[pyfunction]
#[pyo3(signature = (dx, dy, min_len = 0.0))]
pub fn nearest_heading(dx: f64, dy: f64, min_len: f64) -> usize {
    nearest_move([dx, dy], min_len)
}

/// What is wrong with an action, as the core's decoder says it.
fn reason(e: EnvError) -> String {
    match e {
        EnvError::InvalidAction { reason, .. } => reason,
        other => other.to_string(),
    }
}

/// The core's reason for a discrete action out of range.
fn discrete_range() -> String {
    decode_discrete(-1, 1.0).err().map(reason).unwrap_or_default()
}

/// `np.asarray(obj)` and its dtype kind and shape; `InvalidActionError` naming `obj` when
/// NumPy cannot read it.
fn as_array<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>) -> PyResult<(Bound<'py, PyAny>, char, Vec<usize>)> {
    if list_depth(obj, 2) > 2 {
        // Refused before NumPy, which would build every element of a nest of shared lists.
        return Err(named(
            py,
            "InvalidActionError",
            format!(
                "invalid action {}: lists nested deeper than an action's (at most 2 levels)",
                shown(obj)
            ),
        ));
    }
    let arr = py
        .import("numpy")?
        .call_method1("asarray", (obj,))
        .map_err(|e| named(py, "InvalidActionError", format!("invalid action {}: {e}", shown(obj))))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    Ok((arr, kind.chars().next().unwrap_or('O'), shape))
}

/// How deep `obj` nests lists and tuples, following first items (at most `cap + 1`).
fn list_depth(obj: &Bound<'_, PyAny>, cap: usize) -> usize {
    use pyo3::types::{PyList, PyTuple};
    let mut depth = 0;
    let mut cur = obj.clone();
    while depth <= cap {
        let first = if let Ok(l) = cur.cast::<PyList>() {
            l.get_item(0).ok()
        } else if let Ok(t) = cur.cast::<PyTuple>() {
            t.get_item(0).ok()
        } else {
            break;
        };
        depth += 1;
        match first {
            Some(f) => cur = f,
            None => break,
        }
    }
    depth
}

fn dtype_and_shape(arr: &Bound<'_, PyAny>) -> String {
    let dtype = arr.getattr("dtype").map(|d| d.to_string()).unwrap_or_default();
    let shape = arr.getattr("shape").map(|s| s.to_string()).unwrap_or_default();
    format!("dtype {dtype} and shape {shape}")
}

/// One discrete action: a Python or NumPy integer (not a bool) in `0..18`.
fn discrete_value(py: Python<'_>, obj: &Bound<'_, PyAny>, of: &str) -> PyResult<i64> {
    let out_of_range = |v: String| {
        named(
            py,
            "InvalidActionError",
            format!("invalid action {v}{of}: {}", discrete_range()),
        )
    };
    if obj.is_exact_instance_of::<pyo3::types::PyInt>() {
        // A Python int of any size (NumPy would make an object array of a huge one).
        return match obj.extract::<i64>() {
            Ok(a) if decode_discrete(a, 1.0).is_ok() => Ok(a),
            _ => Err(out_of_range(obj.to_string())),
        };
    }
    let (arr, kind, shape) = as_array(py, obj)?;
    let expected = || {
        named(
            py,
            "InvalidActionError",
            format!(
                "invalid action {}{of}: expected an integer in 0..{} (Discrete({N_DISCRETE}))",
                shown(obj),
                N_DISCRETE - 1
            ),
        )
    };
    if !shape.is_empty() || !matches!(kind, 'i' | 'u') {
        return Err(expected());
    }
    let v: i128 = arr.call_method0("item")?.extract().map_err(|_| expected())?;
    match i64::try_from(v) {
        Ok(a) if decode_discrete(a, 1.0).is_ok() => Ok(a),
        _ => Err(out_of_range(v.to_string())),
    }
}

/// One continuous action: floats of shape (3,), each finite and in `[-1, 1]`, as float32.
fn continuous_value<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>, of: &str) -> PyResult<Bound<'py, PyAny>> {
    let (arr, kind, shape) = as_array(py, obj)?;
    if shape != [3] || kind != 'f' {
        return Err(named(
            py,
            "InvalidActionError",
            format!(
                "invalid action {}{of}: expected a float array of shape (3,), got {}",
                shown(obj),
                dtype_and_shape(&arr)
            ),
        ));
    }
    let arr = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (arr, "float32"))?
        .call_method0("copy")?;
    let v: Vec<f32> = arr.call_method0("tolist")?.extract()?;
    if let Err(e) = decode_continuous(&v, 1.0) {
        return Err(named(
            py,
            "InvalidActionError",
            format!("invalid action {}{of}: {}", shown(obj), reason(e)),
        ));
    }
    Ok(arr)
}

/// The action of a single env (or of `agent` of the multi-robot env) as the core steps with
/// it: an int for the discrete action space, a float32 array of shape (3,) for the continuous
/// one. `InvalidActionError` names the value (and the agent) for anything outside the space:
/// a bool, a float or a string for a discrete action, another shape or dtype, a value out of
/// range (`crate::env::action::decode_discrete`, `decode_continuous`).
#[pyfunction]
#[pyo3(signature = (action, continuous, agent = None))]
pub fn check_action<'py>(
    py: Python<'py>,
    action: &Bound<'py, PyAny>,
    continuous: bool,
    agent: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let of = agent.map(|a| format!(" of {a}")).unwrap_or_default();
    if continuous {
        continuous_value(py, action, &of)
    } else {
        Ok(discrete_value(py, action, &of)?.into_pyobject(py)?.into_any())
    }
}

/// The actions of a batch of `n` envs as the batched core steps with them: int64 of shape
/// `(n,)` (discrete) or float32 of shape `(n, 3)` (continuous), C-contiguous.
/// `InvalidActionError` names the first bad env's action and the env.
#[pyfunction]
#[pyo3(signature = (actions, n, continuous))]
pub fn check_actions<'py>(
    py: Python<'py>,
    actions: &Bound<'py, PyAny>,
    n: usize,
    continuous: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let (arr, kind, shape) = as_array(py, actions)?;
    let bad = |msg: String| named(py, "InvalidActionError", msg);
    if continuous {
        if shape != [n, 3] || kind != 'f' {
            return Err(bad(format!(
                "invalid actions: expected floats of shape ({n}, 3), got {}",
                dtype_and_shape(&arr)
            )));
        }
        let arr = np.call_method1("ascontiguousarray", (arr, "float32"))?;
        let rows: Vec<Vec<f32>> = arr.call_method0("tolist")?.extract()?;
        for (i, row) in rows.iter().enumerate() {
            if let Err(e) = decode_continuous(row, 1.0) {
                return Err(bad(format!("invalid action {row:?} (env {i}): {}", reason(e))));
            }
        }
        return Ok(arr);
    }
    if shape != [n] || !matches!(kind, 'i' | 'u') {
        return Err(bad(format!(
            "invalid actions {}: expected integers of shape ({n},), got {}",
            shown(actions),
            dtype_and_shape(&arr)
        )));
    }
    let values: Vec<i128> = arr.call_method0("tolist")?.extract()?;
    for (i, &v) in values.iter().enumerate() {
        let ok = i64::try_from(v).ok().filter(|&a| decode_discrete(a, 1.0).is_ok());
        if ok.is_none() {
            return Err(bad(format!("invalid action {v} (env {i}): {}", discrete_range())));
        }
    }
    np.call_method1("ascontiguousarray", (arr, "int64"))
}
