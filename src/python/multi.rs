//! `hig_env._core.MultiCore` and `MultiBatchCore`: several robots tracking several pedestrians
//! (`hig_env::env::multi`) behind `hig_env.multi`. Observations are written into
//! caller-provided NumPy buffers (one row per robot); the GIL is released around every reset,
//! step and plan.

use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray1,
    PyReadwriteArray2, PyReadwriteArray3,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::env::{episode_metrics_dict, py_measurements, py_obs_fields, PyEnvModel, PyField, PyMeasurement};
use super::errors::{guard, named, to_py_err};
use crate::belief::Belief;
use crate::env::multi::batch::MultiBatchOut;
use crate::env::multi::{plan_team, plan_team_keep, MultiBatch, MultiConfig, MultiEnv, MultiShared, RewardSharing};
use crate::env::PlanConfig;

fn build_shared(
    model: &PyEnvModel,
    n_robots: usize,
    n_targets: usize,
    reward: &str,
) -> PyResult<Arc<MultiShared<Belief>>> {
    let reward: RewardSharing = reward.parse().map_err(to_py_err)?;
    let cfg = MultiConfig {
        n_robots,
        n_targets,
        reward,
    };
    Ok(Arc::new(
        MultiShared::new(Arc::clone(&model.shared), cfg).map_err(to_py_err)?,
    ))
}

fn slice_mut<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    py: Python<'_>,
    what: &str,
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut()
        .map_err(|e| named(py, "InvalidArgumentError", format!("{what}: {e}")))
}

fn slice<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    py: Python<'_>,
    what: &str,
    a: &'a numpy::PyReadonlyArray<'_, T, D>,
) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|e| named(py, "InvalidArgumentError", format!("{what}: {e}")))
}

/// One batched step with discrete or continuous actions (the other slice empty), the outputs
/// checked and wrapped once, the GIL released around the step.
#[allow(clippy::too_many_arguments)]
fn step_batch(
    py: Python<'_>,
    batch: &mut MultiBatch<Belief>,
    discrete: &[i64],
    continuous: &[f32],
    seeds: &PyReadonlyArray1<'_, u64>,
    out: &mut PyReadwriteArray3<'_, f32>,
    rewards: &mut PyReadwriteArray2<'_, f64>,
    terminated: &mut PyReadwriteArray1<'_, bool>,
    final_obs: &mut PyReadwriteArray3<'_, f32>,
) -> PyResult<()> {
    let s = slice(py, "seeds", seeds)?;
    let out = MultiBatchOut {
        obs: slice_mut(py, "out", out)?,
        rewards: slice_mut(py, "rewards", rewards)?,
        terminated: slice_mut(py, "terminated", terminated)?,
        final_obs: slice_mut(py, "final_obs", final_obs)?,
    };
    guard(|| {
        py.detach(|| batch.step(discrete, continuous, s, out))
            .map_err(to_py_err)
    })
}

/// A plan node as Python sees it: `(x, y, t, value)`.
type PyNode = (f64, f64, usize, f64);

/// One multi-robot, multi-target env.
#[pyclass(module = "hig_env._core", name = "MultiCore")]
pub struct PyMultiCore {
    env: MultiEnv<Belief>,
}

#[pymethods]
impl PyMultiCore {
    /// `n_robots` robots tracking `n_targets` pedestrians of `model`'s split; `reward`:
    /// `"team"` (every robot gets the team reward) or `"agent"` (its own).
    #[new]
    #[pyo3(
        signature = (model, n_robots, n_targets, reward = None),
        text_signature = "(model, n_robots, n_targets, reward='team')"
    )]
    fn new(
        model: &Bound<'_, PyAny>,
        n_robots: &Bound<'_, PyAny>,
        n_targets: &Bound<'_, PyAny>,
        reward: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        use super::convert::arg;
        let model: PyRef<'_, PyEnvModel> = arg(model, "model")?;
        let n_robots: usize = arg(n_robots, "n_robots")?;
        let n_targets: usize = arg(n_targets, "n_targets")?;
        let reward: String = reward.map_or(Ok("team".into()), |r| arg(r, "reward"))?;
        let shared = build_shared(&model, n_robots, n_targets, &reward)?;
        Ok(PyMultiCore {
            env: MultiEnv::new(shared),
        })
    }

    /// Start an episode with `seed` over `targets` (trajectory indices, or None for the
    /// seed's choice); writes the robots' first observations into `out` (float32,
    /// `(n_robots, obs_len)`).
    #[pyo3(signature = (seed, targets, out))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        targets: Option<&Bound<'_, PyAny>>,
        mut out: PyReadwriteArray2<'_, f32>,
    ) -> PyResult<()> {
        let targets = targets
            .map(|t| super::convert::arg::<Vec<usize>>(t, "targets"))
            .transpose()?;
        let buf = slice_mut(py, "out", &mut out)?;
        let env = &mut self.env;
        guard(|| {
            py.detach(|| env.reset(seed, targets.as_deref(), buf))
                .map_err(to_py_err)
        })
    }

    /// Step with one discrete action per robot (int64, `(n_robots,)`); writes the
    /// observations into `out` and the rewards into `rewards` (float64, `(n_robots,)`).
    /// Returns `terminated`.
    fn step_discrete(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray1<'_, i64>,
        mut out: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<bool> {
        let a = slice(py, "actions", &actions)?;
        let buf = slice_mut(py, "out", &mut out)?;
        let rw = slice_mut(py, "rewards", &mut rewards)?;
        let env = &mut self.env;
        guard(|| py.detach(|| env.step(a, &[], rw, buf)).map_err(to_py_err))
    }

    /// Step with one continuous action per robot (float32, `(n_robots, 3)`); as
    /// `step_discrete`.
    fn step_continuous(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        mut out: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<bool> {
        let a = slice(py, "actions", &actions)?;
        let buf = slice_mut(py, "out", &mut out)?;
        let rw = slice_mut(py, "rewards", &mut rewards)?;
        let env = &mut self.env;
        guard(|| py.detach(|| env.step(&[], a, rw, buf)).map_err(to_py_err))
    }

    /// Length of one robot's observation.
    #[getter]
    fn obs_len(&self) -> usize {
        self.env.obs_len()
    }

    /// Fields of a robot's flat observation: `(name, offset, length, low, high)`.
    fn obs_fields<'py>(&self, py: Python<'py>) -> Vec<PyField<'py>> {
        py_obs_fields(py, &self.env.shared().layout.obs.fields)
    }

    /// Number of robots.
    #[getter]
    fn n_robots(&self) -> usize {
        self.env.n_robots()
    }

    /// Number of targets.
    #[getter]
    fn n_targets(&self) -> usize {
        self.env.n_targets()
    }

    /// Current time index.
    #[getter]
    fn t(&self) -> usize {
        self.env.t()
    }

    /// The episode seed.
    #[getter]
    fn episode_seed(&self) -> PyResult<u64> {
        self.env.seed().map_err(to_py_err)
    }

    /// Robot positions `[(x, y)]`.
    #[getter]
    fn robots(&self) -> PyResult<Vec<(f64, f64)>> {
        Ok(self
            .env
            .robots()
            .map_err(to_py_err)?
            .iter()
            .map(|p| (p[0], p[1]))
            .collect())
    }

    /// Trajectory index of each target in the split.
    #[getter]
    fn targets(&self) -> PyResult<Vec<usize>> {
        Ok(self.env.targets().map_err(to_py_err)?.to_vec())
    }

    /// The robots' own rewards of the last step (before team sharing).
    fn own_rewards<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.env.own_rewards())
    }

    /// Measurements of target `j` (every robot's): `(t, (x, y) of the robot, (zx, zy) or None)`.
    fn measurements(&self, j: usize) -> Vec<PyMeasurement> {
        py_measurements(self.env.measurements(j))
    }

    /// Evaluation metrics of target `j` so far (as `TrackingCore.metrics`).
    fn metrics<'py>(&self, py: Python<'py>, j: usize) -> PyResult<Bound<'py, PyDict>> {
        let env = &self.env;
        let m = guard(|| py.detach(|| env.metrics(j)).map_err(to_py_err))?;
        episode_metrics_dict(py, &m)
    }

    /// The mixture's class marginal of target `j`.
    fn class_belief<'py>(&self, py: Python<'py>, j: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match self.env.target_belief(j) {
            Some(tr) => Ok(PyArray1::from_slice(py, tr.class_belief())),
            None => Err(named(
                py,
                "InvalidArgumentError",
                format!("target = {j}: the env has {} targets", self.env.n_targets()),
            )),
        }
    }

    /// The summed unnormalised expected gain of sensing at each grid cell at t + 1, `(ny, nx)`.
    fn gain_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let g = &self.env.shared().base.scene.grid;
        let v = self.env.gain_map();
        let v = if v.is_empty() { vec![0.0; g.len()] } else { v.to_vec() };
        let a = Array2::from_shape_vec((g.ny(), g.nx()), v).map_err(|e| named(py, "InternalError", e.to_string()))?;
        Ok(a.into_pyarray(py))
    }

    /// The team plan from the current beliefs and robots: each robot's next node
    /// `(x, y, t, value)` or None. `coordinated`: sequential allocation on the joint heatcube;
    /// otherwise every robot plans on the summed heatcube alone (docs/DESIGN.md). `floor`: the
    /// share of the joint maximum a later robot's nodes need (`f`, default 0.1).
    #[pyo3(signature = (gain = "homotopic", planner = "mcts", iterations = crate::planner::DEFAULT_ITERATIONS, seed = 0, threshold = crate::planner::DEFAULT_THRESHOLD, coordinated = true, floor = crate::env::multi::plan::LATER_ROBOT_FLOOR))]
    #[allow(clippy::too_many_arguments)]
    fn plan(
        &self,
        py: Python<'_>,
        gain: &str,
        planner: &str,
        iterations: usize,
        seed: u64,
        threshold: f64,
        coordinated: bool,
        floor: f64,
    ) -> PyResult<Vec<Option<PyNode>>> {
        let cfg = guard(|| PlanConfig::new(gain, planner, iterations, threshold, seed).map_err(to_py_err))?;
        let env = &self.env;
        let nodes = guard(|| {
            py.detach(|| plan_team(env, &cfg, coordinated, floor))
                .map_err(to_py_err)
        })?;
        Ok(nodes
            .into_iter()
            .map(|n| n.map(|n| (n.pos[0], n.pos[1], n.t, n.value)))
            .collect())
    }

    /// The plan of the allocation that keeps every target (docs/DESIGN.md, "Several robots"):
    /// each robot's next node `(x, y, t, value)` or None. Targets with no detection since
    /// t = 0 weigh `unseen` (>= 1), the gain's cost is paid once per measurement, each robot
    /// plans on what it can reach in time, later robots' nodes need the share `keep_floor`
    /// (default 0) of the first robot's maximum. `coordinated=False`: no robot's plan discounts the targets of
    /// another's (the independent counterpart).
    #[pyo3(signature = (gain = "homotopic", planner = "mcts", iterations = crate::planner::DEFAULT_ITERATIONS, seed = 0, threshold = crate::planner::DEFAULT_THRESHOLD, keep_floor = crate::env::multi::plan::KEEP_FLOOR, unseen = crate::env::multi::plan::UNSEEN_WEIGHT, coordinated = true))]
    #[allow(clippy::too_many_arguments)]
    fn plan_keep(
        &self,
        py: Python<'_>,
        gain: &str,
        planner: &str,
        iterations: usize,
        seed: u64,
        threshold: f64,
        keep_floor: f64,
        unseen: f64,
        coordinated: bool,
    ) -> PyResult<Vec<Option<PyNode>>> {
        let cfg = guard(|| PlanConfig::new(gain, planner, iterations, threshold, seed).map_err(to_py_err))?;
        let env = &self.env;
        let nodes = guard(|| {
            py.detach(|| plan_team_keep(env, &cfg, keep_floor, unseen, coordinated))
                .map_err(to_py_err)
        })?;
        Ok(nodes
            .into_iter()
            .map(|n| n.map(|n| (n.pos[0], n.pos[1], n.t, n.value)))
            .collect())
    }
}

/// `num_envs` multi envs stepped in parallel (rayon), same-step autoreset.
#[pyclass(module = "hig_env._core", name = "MultiBatchCore")]
pub struct PyMultiBatchCore {
    batch: MultiBatch<Belief>,
}

#[pymethods]
impl PyMultiBatchCore {
    /// `num_envs` envs of `n_robots` robots and `n_targets` targets over `model`.
    #[new]
    #[pyo3(
        signature = (model, n_robots, n_targets, num_envs, reward = None),
        text_signature = "(model, n_robots, n_targets, num_envs, reward='team')"
    )]
    fn new(
        model: &Bound<'_, PyAny>,
        n_robots: &Bound<'_, PyAny>,
        n_targets: &Bound<'_, PyAny>,
        num_envs: &Bound<'_, PyAny>,
        reward: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        use super::convert::arg;
        let model: PyRef<'_, PyEnvModel> = arg(model, "model")?;
        let n_robots: usize = arg(n_robots, "n_robots")?;
        let n_targets: usize = arg(n_targets, "n_targets")?;
        let num_envs: usize = arg(num_envs, "num_envs")?;
        let reward: String = reward.map_or(Ok("team".into()), |r| arg(r, "reward"))?;
        let shared = build_shared(&model, n_robots, n_targets, &reward)?;
        Ok(PyMultiBatchCore {
            batch: MultiBatch::new(shared, num_envs).map_err(to_py_err)?,
        })
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.len()
    }

    /// Reset env i with `seeds[i]`; observations into `out` (float32, `(N, R, D)`).
    fn reset(
        &mut self,
        py: Python<'_>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut out: PyReadwriteArray3<'_, f32>,
    ) -> PyResult<()> {
        let s = slice(py, "seeds", &seeds)?;
        let buf = slice_mut(py, "out", &mut out)?;
        let b = &mut self.batch;
        guard(|| py.detach(|| b.reset(s, buf)).map_err(to_py_err))
    }

    /// Step with discrete actions (int64, `(N, R)`); an env that ends is reset with
    /// `seeds[i]`, its last observations in `final_obs`. Writes `out` (N, R, D), `rewards`
    /// (N, R), `terminated` (N,).
    #[allow(clippy::too_many_arguments)]
    fn step_discrete(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, i64>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut out: PyReadwriteArray3<'_, f32>,
        mut rewards: PyReadwriteArray2<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut final_obs: PyReadwriteArray3<'_, f32>,
    ) -> PyResult<()> {
        let a = slice(py, "actions", &actions)?;
        let (o, r, t, f) = (&mut out, &mut rewards, &mut terminated, &mut final_obs);
        step_batch(py, &mut self.batch, a, &[], &seeds, o, r, t, f)
    }

    /// Step with continuous actions (float32, `(N, R, 3)`); as `step_discrete`.
    #[allow(clippy::too_many_arguments)]
    fn step_continuous(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray3<'_, f32>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut out: PyReadwriteArray3<'_, f32>,
        mut rewards: PyReadwriteArray2<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut final_obs: PyReadwriteArray3<'_, f32>,
    ) -> PyResult<()> {
        let a = slice(py, "actions", &actions)?;
        let (o, r, t, f) = (&mut out, &mut rewards, &mut terminated, &mut final_obs);
        step_batch(py, &mut self.batch, &[], a, &seeds, o, r, t, f)
    }

    /// Evaluation metrics of target `j` of env `i`'s current episode so far.
    fn metrics<'py>(&self, py: Python<'py>, i: usize, j: usize) -> PyResult<Bound<'py, PyDict>> {
        let Some(env) = self.batch.env(i) else {
            return Err(named(
                py,
                "InvalidArgumentError",
                format!("env = {i}: the batch has {} envs", self.batch.len()),
            ));
        };
        let m = guard(|| py.detach(|| env.metrics(j)).map_err(to_py_err))?;
        episode_metrics_dict(py, &m)
    }

    /// Per-target metrics of env `i`'s last finished episode (taken before its same-step
    /// reset; empty before its first end).
    fn finished_metrics<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let Some(ms) = self.batch.finished_metrics(i) else {
            return Err(named(
                py,
                "InvalidArgumentError",
                format!("env = {i}: the batch has {} envs", self.batch.len()),
            ));
        };
        ms.iter().map(|m| episode_metrics_dict(py, m)).collect()
    }
}
