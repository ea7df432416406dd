//! `hig_env.plan_heatcube` and `hig_env.heatcube_nodes`: the OPTW planners over a heatcube.

use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::convert::points_from_array;
use super::errors::{guard, named, to_py_err};
use crate::planner::{Heatcube, MctsConfig, Motion, Node, Plan, Planner, PlannerError, RobotState, Rollout};

/// Read a `(n_times, n_cells)` heatcube and its `(n_cells, 2)` cell locations.
fn read_cube(
    py: Python<'_>,
    values: &PyReadonlyArray2<'_, f64>,
    cells: &PyReadonlyArray2<'_, f64>,
    t_first: usize,
) -> PyResult<Heatcube> {
    let pts = points_from_array(py, "cells", cells)?;
    let v = values.as_array();
    if v.ncols() != pts.len() {
        return Err(named(
            py,
            "InvalidArgumentError",
            format!(
                "values must have shape (n_times, n_cells) with n_cells = {} (rows of cells), got {:?}",
                pts.len(),
                v.shape()
            ),
        ));
    }
    let flat: Vec<f64> = v.iter().copied().collect();
    Heatcube::new(t_first, v.nrows(), pts, flat).map_err(to_py_err)
}

fn node_tuple(n: &Node) -> (f64, f64, usize) {
    (n.pos[0], n.pos[1], n.t)
}

/// The planner named by `planner` / `variant` with the given settings.
pub(crate) fn make_planner(
    planner: &str,
    variant: &str,
    iterations: usize,
    kappa: f64,
    epsilon: Option<f64>,
) -> Result<Planner, PlannerError> {
    let base = match variant {
        "tuned" => MctsConfig::default(),
        "paper" => MctsConfig::paper(),
        other => {
            return Err(PlannerError::InvalidConfig {
                field: "variant",
                value: other.to_string(),
                reason: "must be \"tuned\" or \"paper\"",
            })
        }
    };
    let rollout = match epsilon {
        Some(epsilon) => Rollout::Greedy { epsilon },
        None => base.rollout,
    };
    let cfg = MctsConfig {
        iterations,
        kappa,
        rollout,
        ..base
    };
    match Planner::from_name(planner)? {
        Planner::Mcts(_) => {
            cfg.validate()?;
            Ok(Planner::Mcts(cfg))
        }
        Planner::Exact => Ok(Planner::Exact),
    }
}

/// Plan over a heatcube.
///
/// `values` has shape (n_times, n_cells) for the times t_first .. t_first + n_times - 1 and
/// `cells` shape (n_cells, 2). Nodes are the (cell, t) with value >= threshold * max; the robot
/// at `robot` at time `t_now` moves at `speed` m per step. `planner` is "mcts" or "exact";
/// `variant` ("tuned" or "paper") and `rollout_epsilon` select the MCTS search. Returns
/// dict(first=(x, y, t), path=[(x, y, t), ...], value, first_cell, path_cells, iterations),
/// or None when no node is reachable.
#[pyfunction]
#[pyo3(signature = (
    values, cells, t_first, robot, t_now, planner = "mcts", iterations = crate::planner::DEFAULT_ITERATIONS, threshold = crate::planner::DEFAULT_THRESHOLD,
    kappa = 1.0, speed = 1.0, seed = 0, variant = "tuned", rollout_epsilon = None
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan_heatcube<'py>(
    py: Python<'py>,
    values: PyReadonlyArray2<'py, f64>,
    cells: PyReadonlyArray2<'py, f64>,
    t_first: usize,
    robot: (f64, f64),
    t_now: usize,
    planner: &str,
    iterations: usize,
    threshold: f64,
    kappa: f64,
    speed: f64,
    seed: u64,
    variant: &str,
    rollout_epsilon: Option<f64>,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    guard(|| {
        let cube = read_cube(py, &values, &cells, t_first)?;
        let planner = make_planner(planner, variant, iterations, kappa, rollout_epsilon).map_err(to_py_err)?;
        let motion = Motion::new(speed, 1.0).map_err(to_py_err)?;
        let root = RobotState {
            pos: [robot.0, robot.1],
            t: t_now,
        };
        let plan: Option<Plan> = py
            .detach(|| -> Result<Option<Plan>, PlannerError> {
                let nodes = cube.nodes(threshold)?;
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                planner.plan(root, &nodes, &motion, &mut rng)
            })
            .map_err(to_py_err)?;
        let Some(plan) = plan else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("first", node_tuple(&plan.first))?;
        d.set_item("path", plan.path.iter().map(node_tuple).collect::<Vec<_>>())?;
        d.set_item("value", plan.value)?;
        d.set_item("first_cell", plan.first.cell)?;
        d.set_item("path_cells", plan.path.iter().map(|n| n.cell).collect::<Vec<_>>())?;
        d.set_item("iterations", plan.iterations)?;
        Ok(Some(d))
    })
}

/// The OPTW nodes of a heatcube: dict of equal-length arrays cell, x, y, t and value
/// (normalised by the cube's maximum), sorted by time then cell.
#[pyfunction]
#[pyo3(signature = (values, cells, t_first, threshold = crate::planner::DEFAULT_THRESHOLD))]
pub(crate) fn heatcube_nodes<'py>(
    py: Python<'py>,
    values: PyReadonlyArray2<'py, f64>,
    cells: PyReadonlyArray2<'py, f64>,
    t_first: usize,
    threshold: f64,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let cube = read_cube(py, &values, &cells, t_first)?;
        let nodes = cube.nodes(threshold).map_err(to_py_err)?;
        let d = PyDict::new(py);
        d.set_item(
            "cell",
            nodes.iter().map(|n| n.cell as i64).collect::<Vec<_>>().into_pyarray(py),
        )?;
        d.set_item("x", nodes.iter().map(|n| n.pos[0]).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item("y", nodes.iter().map(|n| n.pos[1]).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item(
            "t",
            nodes.iter().map(|n| n.t as i64).collect::<Vec<_>>().into_pyarray(py),
        )?;
        d.set_item(
            "value",
            nodes.iter().map(|n| n.value).collect::<Vec<_>>().into_pyarray(py),
        )?;
        Ok(d)
    })
}
