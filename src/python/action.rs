//! `hig_env._core` action table: the discrete action encoding of `crate::env::action`.

use pyo3::prelude::*;

use super::errors::named;
use crate::env::action::{encode_discrete, move_heading_deg, nearest_move, split_discrete, N_DISCRETE, N_MOVES};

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
