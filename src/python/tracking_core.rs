//! `hig_env._core.TrackingCore`: one tracking env behind `hig_env.envs`. Observations are
//! written into caller-provided NumPy buffers; the GIL is released around every reset, step
//! and plan.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadwriteArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::points_to_array;
use super::env::{episode_metrics_dict, py_measurements, PyEnvModel, PyMeasurement};
use super::errors::{guard, named, to_py_err};
use crate::belief::Belief;
use crate::env::{plan_next, EnvError, PlanConfig, TrackingEnv};
use crate::planner::Node;

/// `(t, detected, n_measurements, ood, map_class)` of `env`'s episode.
pub(super) fn status(env: &TrackingEnv<Belief>) -> (usize, bool, usize, bool, usize) {
    (
        env.t(),
        env.detected(),
        env.measurements().len(),
        env.ood(),
        env.map_class(),
    )
}

/// Evaluation metrics of `env`'s episode so far, computed with the GIL released: `ade`,
/// `weight_kld`, `success`, `n_measurements`, `n_detections`.
pub(super) fn metrics_dict<'py>(py: Python<'py>, env: &TrackingEnv<Belief>) -> PyResult<Bound<'py, PyDict>> {
    let m = guard(|| py.detach(|| env.metrics()).map_err(to_py_err))?;
    episode_metrics_dict(py, &m)
}

/// One tracking env.
#[pyclass(module = "hig_env._core", name = "TrackingCore")]
pub struct PyTrackingCore {
    env: TrackingEnv<Belief>,
}

type StepTuple = (f64, bool, usize, bool, usize, bool, usize);

/// A planner node as Python sees it: `(x, y, t, value)`.
type PyNode = (f64, f64, usize, f64);

impl PyTrackingCore {
    /// The planning arguments checked into a [`PlanConfig`], then `plan` run on the env with the
    /// GIL released; the first node of the plan, or None when no node is reachable.
    #[allow(clippy::too_many_arguments)]
    fn plan_with(
        &self,
        py: Python<'_>,
        gain: &str,
        planner: &str,
        iterations: usize,
        seed: u64,
        threshold: f64,
        plan: impl FnOnce(&TrackingEnv<Belief>, &PlanConfig) -> Result<Option<Node>, EnvError> + Send,
    ) -> PyResult<Option<PyNode>> {
        let cfg = guard(|| PlanConfig::new(gain, planner, iterations, threshold, seed).map_err(to_py_err))?;
        let env = &self.env;
        let node = guard(|| py.detach(|| plan(env, &cfg)).map_err(to_py_err))?;
        Ok(node.map(|n| (n.pos[0], n.pos[1], n.t, n.value)))
    }
}

#[pymethods]
impl PyTrackingCore {
    #[new]
    fn new(model: &Bound<'_, PyAny>) -> PyResult<Self> {
        let model: PyRef<'_, PyEnvModel> = super::convert::arg(model, "model")?;
        Ok(PyTrackingCore {
            env: TrackingEnv::new(model.shared.clone()),
        })
    }

    /// Start an episode with `seed` (and trajectory index, or None for a seeded choice);
    /// writes the first observation into `out` (float32, length `obs_len`). Returns
    /// `(t, detected, n_measurements, ood, map_class)`.
    #[pyo3(signature = (seed, trajectory, out))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        trajectory: Option<usize>,
        mut out: PyReadwriteArray1<'_, f32>,
    ) -> PyResult<(usize, bool, usize, bool, usize)> {
        let buf = out
            .as_slice_mut()
            .map_err(|e| named(py, "InvalidArgumentError", e.to_string()))?;
        let env = &mut self.env;
        guard(|| py.detach(|| env.reset(seed, trajectory, buf)).map_err(to_py_err))?;
        Ok(status(&self.env))
    }

    /// Whether the steps write the observation (default True; see `set_observe`).
    #[getter]
    fn observe(&self) -> bool {
        self.env.observes()
    }

    /// Whether the steps write the observation (a reset always does). False leaves a step's
    /// `out` as it is and skips the expected-gain map, for a policy that never reads the observation; rewards,
    /// metrics, info and the random draws are the same either way.
    fn set_observe(&mut self, on: bool) {
        self.env.set_observe(on);
    }

    /// Step with discrete action `a`; writes the observation into `out`. Returns
    /// `(reward, terminated, t, detected, n_measurements, ood, map_class)`.
    fn step_discrete(&mut self, py: Python<'_>, a: i64, mut out: PyReadwriteArray1<'_, f32>) -> PyResult<StepTuple> {
        let buf = out
            .as_slice_mut()
            .map_err(|e| named(py, "InvalidArgumentError", e.to_string()))?;
        let env = &mut self.env;
        let o = guard(|| py.detach(|| env.step_discrete(a, buf)).map_err(to_py_err))?;
        let (t, d, n, ood, m) = status(&self.env);
        Ok((o.reward, o.terminated, t, d, n, ood, m))
    }

    /// Step with continuous action `a` (float32, shape (3,)); as `step_discrete`.
    fn step_continuous(
        &mut self,
        py: Python<'_>,
        a: PyReadonlyArray1<'_, f32>,
        mut out: PyReadwriteArray1<'_, f32>,
    ) -> PyResult<StepTuple> {
        let act = a
            .as_slice()
            .map_err(|e| named(py, "InvalidArgumentError", e.to_string()))?;
        let buf = out
            .as_slice_mut()
            .map_err(|e| named(py, "InvalidArgumentError", e.to_string()))?;
        let env = &mut self.env;
        let o = guard(|| py.detach(|| env.step_continuous(act, buf)).map_err(to_py_err))?;
        let (t, d, n, ood, m) = status(&self.env);
        Ok((o.reward, o.terminated, t, d, n, ood, m))
    }

    /// `(t, detected, n_measurements, ood, map_class)`.
    fn status(&self) -> (usize, bool, usize, bool, usize) {
        status(&self.env)
    }

    /// The episode seed.
    #[getter]
    fn episode_seed(&self) -> PyResult<u64> {
        self.env.seed().map_err(to_py_err)
    }

    /// Index of the episode's trajectory in the split.
    #[getter]
    fn trajectory_index(&self) -> PyResult<usize> {
        self.env.trajectory_index().map_err(to_py_err)
    }

    /// The true class word of the episode's trajectory.
    #[getter]
    fn true_signature(&self) -> PyResult<String> {
        self.env.true_signature().map_err(to_py_err)
    }

    /// Current time index.
    #[getter]
    fn t(&self) -> usize {
        self.env.t()
    }

    /// Robot position `(x, y)`.
    #[getter]
    fn robot(&self) -> PyResult<(f64, f64)> {
        self.env.robot().map(|p| (p[0], p[1])).map_err(to_py_err)
    }

    /// The episode's true trajectory, `(T, 2)`.
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let tr = self.env.trajectory().map_err(to_py_err)?;
        Ok(points_to_array(py, tr))
    }

    /// Measurements so far: `(t, (x, y) of the robot, (zx, zy) or None)`.
    fn measurements(&self) -> Vec<PyMeasurement> {
        py_measurements(self.env.measurements())
    }

    /// Evaluation metrics of the episode so far: `ade`, `weight_kld`, `success`,
    /// `n_measurements`, `n_detections`.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, &self.env)
    }

    /// `DE(t) = |y_t - mu_{c*, t}|` for t = 0 .. T-1, `c*` the highest-weight component now
    /// (the `ade` metric is their mean), computed with the GIL released.
    fn displacement_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let env = &self.env;
        let de = guard(|| py.detach(|| env.displacement_errors()).map_err(to_py_err))?;
        Ok(PyArray1::from_vec(py, de))
    }

    /// The Discrete(18) action mask (True = valid).
    fn action_mask<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let mut m = [true; crate::env::action::N_DISCRETE];
        guard(|| self.env.action_mask(&mut m).map_err(to_py_err))?;
        Ok(PyArray1::from_slice(py, &m))
    }

    /// Unnormalised expected gain of sensing at each grid cell at t + 1, `(ny, nx)`.
    fn gain_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let g = &self.env.shared().scene.grid;
        let v = self.env.gain_map();
        let v = if v.is_empty() { vec![0.0; g.len()] } else { v.to_vec() };
        let a = Array2::from_shape_vec((g.ny(), g.nx()), v).map_err(|e| named(py, "InternalError", e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// Component weights.
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.env.belief().weights())
    }

    /// The mixture's class marginal.
    fn class_belief<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.env.class_belief())
    }

    /// The homotopic belief `p(h | rho_t)`.
    fn homotopic_belief<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.env.belief().homotopic_belief())
    }

    /// The partial signature of the detections, as the paper prints it.
    #[getter]
    fn rho(&self) -> String {
        self.env.belief().rho().to_string()
    }

    /// Plan from the current belief and robot state: build the heatcube of the remaining
    /// times (`gain`: "homotopic" or "metric"), threshold it to nodes, and run the planner
    /// (`planner`: "mcts" or "exact"; the generator at time t is `step_rng(seed, t, Planner)`).
    /// Returns the first node `(x, y, t, value)`, or None when no node is reachable.
    #[pyo3(signature = (gain = "homotopic", planner = "mcts", iterations = crate::planner::DEFAULT_ITERATIONS, seed = 0, threshold = crate::planner::DEFAULT_THRESHOLD))]
    fn plan(
        &self,
        py: Python<'_>,
        gain: &str,
        planner: &str,
        iterations: usize,
        seed: u64,
        threshold: f64,
    ) -> PyResult<Option<PyNode>> {
        self.plan_with(py, gain, planner, iterations, seed, threshold, |env, cfg| {
            let robot = env.robot()?;
            plan_next(env.belief(), robot, env.t(), env.shared().config.robot_speed, cfg)
        })
    }

    /// As `plan`, on the heatcube of the env's node view (`node_map=True`): the cube of the last
    /// measurement, so that planning again at every step costs the search alone. `gain` must be
    /// the env's reward kind. Returns the first node `(x, y, t, value)`, or None.
    #[pyo3(signature = (gain = "homotopic", planner = "mcts", iterations = crate::planner::DEFAULT_ITERATIONS, seed = 0, threshold = crate::planner::DEFAULT_THRESHOLD))]
    fn plan_on_view(
        &self,
        py: Python<'_>,
        gain: &str,
        planner: &str,
        iterations: usize,
        seed: u64,
        threshold: f64,
    ) -> PyResult<Option<PyNode>> {
        self.plan_with(py, gain, planner, iterations, seed, threshold, |env, cfg| {
            env.plan_on_view(cfg)
        })
    }

    /// Posterior means of component `c` at every time, `(T, 2)`.
    fn component_means<'py>(&self, py: Python<'py>, c: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let env = &self.env;
        let m = guard(|| env.belief().posterior_means(c).map_err(to_py_err))?;
        Ok(points_to_array(py, m))
    }
}
