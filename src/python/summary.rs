//! `hig_env._core.summarize`, `summary_columns` and `format_summary`: the core's one summary of
//! a set of episodes (`crate::experiment::summary`), converted to and from Python values.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::named;
use crate::experiment::{format_rows, EpisodeOutcome, Summary, TableStyle, COLUMNS};

/// The summary of a set of episodes, from one sequence per field (all of one length): a dict
/// with one float per column of `summary_columns()`. `weight_kld` and `ret` may be omitted
/// (or hold NaN) for episodes without them.
#[pyfunction]
#[pyo3(signature = (*, success, n_measurements, n_detections, ade, wall_time, class_correct, weight_kld = None, ret = None,
                    coverage_pairs = None, coverage_map_inside = None, coverage_mix_inside = None, pred_loglik = None))]
#[allow(clippy::too_many_arguments)]
pub fn summarize<'py>(
    py: Python<'py>,
    success: Vec<bool>,
    n_measurements: Vec<usize>,
    n_detections: Vec<usize>,
    ade: Vec<f64>,
    wall_time: Vec<f64>,
    class_correct: Vec<bool>,
    weight_kld: Option<Vec<f64>>,
    ret: Option<Vec<f64>>,
    coverage_pairs: Option<Vec<usize>>,
    coverage_map_inside: Option<Vec<usize>>,
    coverage_mix_inside: Option<Vec<usize>>,
    pred_loglik: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = success.len();
    let lens = [
        ("n_measurements", n_measurements.len()),
        ("n_detections", n_detections.len()),
        ("ade", ade.len()),
        ("wall_time", wall_time.len()),
        ("class_correct", class_correct.len()),
        ("weight_kld", weight_kld.as_ref().map_or(n, Vec::len)),
        ("ret", ret.as_ref().map_or(n, Vec::len)),
        ("coverage_pairs", coverage_pairs.as_ref().map_or(n, Vec::len)),
        ("coverage_map_inside", coverage_map_inside.as_ref().map_or(n, Vec::len)),
        ("coverage_mix_inside", coverage_mix_inside.as_ref().map_or(n, Vec::len)),
        ("pred_loglik", pred_loglik.as_ref().map_or(n, Vec::len)),
    ];
    if let Some((field, len)) = lens.iter().find(|(_, len)| *len != n) {
        return Err(named(
            py,
            "InvalidArgumentError",
            format!("{field} has {len} values but success has {n}: every field needs one value per episode"),
        ));
    }
    let outcomes: Vec<EpisodeOutcome> = (0..n)
        .map(|i| EpisodeOutcome {
            success: success[i],
            n_measurements: n_measurements[i],
            n_detections: n_detections[i],
            ade: ade[i],
            weight_kld: weight_kld.as_ref().map_or(f64::NAN, |v| v[i]),
            wall_time: wall_time[i],
            class_correct: class_correct[i],
            ret: ret.as_ref().map_or(f64::NAN, |v| v[i]),
            coverage_pairs: coverage_pairs.as_ref().map_or(0, |v| v[i]),
            coverage_map_inside: coverage_map_inside.as_ref().map_or(0, |v| v[i]),
            coverage_mix_inside: coverage_mix_inside.as_ref().map_or(0, |v| v[i]),
            pred_loglik: pred_loglik.as_ref().map_or(f64::NAN, |v| v[i]),
        })
        .collect();
    let d = PyDict::new(py);
    for (key, value) in Summary::of(&outcomes).values() {
        d.set_item(key, value)?;
    }
    Ok(d)
}

/// The summary's columns in table order: dicts with `key`, `header`, `meaning`, `scale`
/// (stored value to displayed) and `decimals`.
#[pyfunction]
pub fn summary_columns(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    COLUMNS
        .iter()
        .map(|c| {
            let d = PyDict::new(py);
            d.set_item("key", c.key)?;
            d.set_item("header", c.header)?;
            d.set_item("meaning", c.meaning)?;
            d.set_item("scale", c.scale)?;
            d.set_item("decimals", c.decimals)?;
            Ok(d)
        })
        .collect()
}

/// A text (or Markdown) table of `(label, summary dict)` rows, with the columns of
/// `summary_columns()` that have a finite value in some row; a key missing from a row is shown
/// as `-`. `label` heads the first column.
#[pyfunction]
#[pyo3(signature = (rows, label = "method", markdown = false))]
pub fn format_summary(rows: Vec<(String, Bound<'_, PyDict>)>, label: &str, markdown: bool) -> PyResult<String> {
    let rows = rows
        .into_iter()
        .map(|(name, d)| {
            let values = COLUMNS
                .iter()
                .map(|c| match d.get_item(c.key)? {
                    Some(v) if !v.is_none() => Ok(Some(v.extract::<f64>()?)),
                    _ => Ok(None),
                })
                .collect::<PyResult<Vec<_>>>()?;
            Ok((name, values))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let style = if markdown {
        TableStyle::Markdown
    } else {
        TableStyle::Text
    };
    Ok(format_rows(label, &rows, style))
}
