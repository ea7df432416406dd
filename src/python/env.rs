//! `hig_env._core.EnvModel`, `TrackingCore` and `BatchCore`: the environment state machine
//! behind `hig_env.envs`. Observations are written into caller-provided NumPy buffers; the
//! GIL is released around every reset and step.

use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray1,
    PyReadwriteArray2,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{cache_policy, points_to_array};
use super::errors::{guard, named, to_py_err, warn_cache};
use super::scene::PyScene;
use crate::belief::{Belief, ModelConfig, ModelError};
use crate::data::{DataSource, Dataset};
use crate::env::{
    plan_next, run_reference, ActionMode, Autoreset, BatchEnv, BatchOut, EnvConfig, EnvShared, PlanConfig, TrackingEnv,
};
use crate::gain::MixtureView;
use crate::Word;

/// `(name, offset, length, low, high)` of one observation field.
pub(crate) type PyField<'py> = (
    &'static str,
    usize,
    usize,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
);

/// The observation fields of a layout as Python sees them (the single and the multi env).
pub(crate) fn py_obs_fields<'py>(py: Python<'py>, fields: &[crate::env::ObsField]) -> Vec<PyField<'py>> {
    fields
        .iter()
        .map(|f| {
            (
                f.name,
                f.offset,
                f.len,
                PyArray1::from_slice(py, &f.low),
                PyArray1::from_slice(py, &f.high),
            )
        })
        .collect()
}

/// A measurement as Python sees it: `(t, (x, y) of the robot, (zx, zy) or None)`.
pub(super) type PyMeasurement = (usize, (f64, f64), Option<(f64, f64)>);

pub(super) fn py_measurements(ms: &[crate::belief::Measurement]) -> Vec<PyMeasurement> {
    ms.iter()
        .map(|m| (m.t, (m.robot[0], m.robot[1]), m.z.map(|z| (z[0], z[1]))))
        .collect()
}

fn model_err(e: ModelError) -> PyErr {
    to_py_err(e)
}

fn dataset_from(
    py: Python<'_>,
    what: &str,
    scene: &str,
    trajectories: &PyReadonlyArray3<'_, f64>,
    class_index: &PyReadonlyArray1<'_, i64>,
    classes: &[Word],
    source: DataSource,
) -> PyResult<Dataset> {
    let a = trajectories.as_array();
    let (n, t_len, two) = a.dim();
    if two != 2 {
        return Err(named(
            py,
            "InvalidArgumentError",
            format!("{what} trajectories must have shape (N, T, 2), got {:?}", a.shape()),
        ));
    }
    let idx = class_index.as_array();
    if idx.len() != n {
        return Err(named(
            py,
            "InvalidArgumentError",
            format!("{what}: {} class indices for {n} trajectories", idx.len()),
        ));
    }
    let mut class_of = Vec::with_capacity(n);
    for (i, &k) in idx.iter().enumerate() {
        if k < 0 || k as usize >= classes.len() {
            return Err(named(
                py,
                "InvalidArgumentError",
                format!("{what}: class index {k} of trajectory {i} is out of range"),
            ));
        }
        class_of.push(k as usize);
    }
    let trajectories = (0..n)
        .map(|i| (0..t_len).map(|t| [a[[i, t, 0]], a[[i, t, 1]]]).collect())
        .collect();
    Ok(Dataset {
        scene: scene.to_string(),
        t_len,
        trajectories,
        class_of,
        classes: classes.to_vec(),
        source,
        cleaning: Default::default(),
    })
}

/// The shared state of tracking envs: fitted model, prior belief, the split's trajectories
/// and the configuration.
#[pyclass(module = "hig_env._core", name = "EnvModel", frozen)]
pub struct PyEnvModel {
    pub(super) shared: Arc<EnvShared<Belief>>,
    from_cache: bool,
    cache_path: Option<String>,
}

#[pymethods]
impl PyEnvModel {
    /// Fit (or read from the model cache, see `hig_env::belief::cache`) the model on the
    /// training split and set up envs over the `split` trajectories. `cache`: True for the
    /// cache folder (`$HIG_ENV_CACHE_DIR`), False or None for none, or a folder. A damaged
    /// cache file is refitted and replaced with a `CacheWarning` naming it.
    #[staticmethod]
    #[pyo3(signature = (
        scene, classes, train_trajectories, train_class_index, split_trajectories, split_class_index,
        source, *, cache = None, reward_mode = "homotopic", measurement_cost = 0.0,
        action_mode = "discrete", gain_map = true, n_components = None, reg_covar = None, model_seed = 0,
        node_map = false
    ))]
    #[allow(clippy::too_many_arguments)]
    fn build(
        py: Python<'_>,
        scene: PyRef<'_, PyScene>,
        classes: Vec<Vec<i32>>,
        train_trajectories: PyReadonlyArray3<'_, f64>,
        train_class_index: PyReadonlyArray1<'_, i64>,
        split_trajectories: PyReadonlyArray3<'_, f64>,
        split_class_index: PyReadonlyArray1<'_, i64>,
        source: Option<String>,
        cache: Option<&Bound<'_, PyAny>>,
        reward_mode: &str,
        measurement_cost: f64,
        action_mode: &str,
        gain_map: bool,
        n_components: Option<Bound<'_, PyAny>>,
        reg_covar: Option<Bound<'_, PyAny>>,
        model_seed: u64,
        node_map: bool,
    ) -> PyResult<Self> {
        let scene = scene.inner.clone();
        let classes = classes
            .into_iter()
            .map(Word::new)
            .collect::<Result<Vec<_>, _>>()
            .map_err(to_py_err)?;
        let src = match source {
            Some(p) => DataSource::Real(p),
            None => DataSource::Synthetic,
        };
        let train = dataset_from(
            py,
            "train",
            &scene.name,
            &train_trajectories,
            &train_class_index,
            &classes,
            src.clone(),
        )?;
        let split = dataset_from(
            py,
            "split",
            &scene.name,
            &split_trajectories,
            &split_class_index,
            &classes,
            src,
        )?;
        let config = EnvConfig {
            reward_mode: crate::env::parse_reward_mode(reward_mode).map_err(to_py_err)?,
            measurement_cost,
            action_mode: action_mode.parse().map_err(to_py_err)?,
            gain_map,
            node_map,
            ..EnvConfig::default()
        };
        config.validate().map_err(to_py_err)?;
        let n_components = n_components
            .map(|v| super::belief::component_count(py, &v))
            .transpose()?
            .unwrap_or_default();
        let reg_covar = reg_covar
            .map(|v| super::belief::ridge_choice(py, &v))
            .transpose()?
            .unwrap_or_default();
        let cfg = ModelConfig {
            n_components,
            reg_covar,
            seed: model_seed,
            ..ModelConfig::default()
        };
        let dir = match cache {
            Some(c) => cache_policy(py, c)?.dir().map_err(to_py_err)?,
            None => None,
        };
        let (model, outcome) = guard(|| {
            py.detach(|| crate::belief::cache::load_or_fit(dir.as_deref(), &train, &scene, &cfg))
                .map_err(model_err)
        })?;
        warn_cache(py, &outcome)?;
        let from_cache = outcome.hit;
        let cache_path = outcome.path.as_ref().map(|p| p.display().to_string());
        let shared = guard(|| EnvShared::from_model(config, Arc::new(model), Arc::new(split)).map_err(to_py_err))?;
        Ok(PyEnvModel {
            shared: Arc::new(shared),
            from_cache,
            cache_path,
        })
    }

    /// The fitted homotopic model behind the env (shared, not copied).
    #[getter]
    fn homotopic_model(&self) -> super::belief::PyHomotopicModel {
        super::belief::PyHomotopicModel {
            inner: Arc::clone(self.shared.prior.model()),
        }
    }

    /// The model's cache file (None without a cache).
    #[getter]
    fn cache_path(&self) -> Option<String> {
        self.cache_path.clone()
    }

    /// True when the model was read from the cache instead of fitted.
    #[getter]
    fn model_cached(&self) -> bool {
        self.from_cache
    }

    /// Length of the flat observation.
    #[getter]
    fn obs_len(&self) -> usize {
        self.shared.layout.len
    }

    /// Fields of the flat observation: `(name, offset, length, low, high)`.
    fn obs_fields<'py>(&self, py: Python<'py>) -> Vec<PyField<'py>> {
        py_obs_fields(py, &self.shared.layout.fields)
    }

    /// Trajectory length T.
    #[getter]
    fn t_len(&self) -> usize {
        self.shared.t_len()
    }

    /// Number of trajectories in the split.
    #[getter]
    fn n_trajectories(&self) -> usize {
        self.shared.data.len()
    }

    /// Number of mixture components K.
    #[getter]
    fn n_components(&self) -> usize {
        self.shared.prior.n_components()
    }

    /// Class words as the paper prints them.
    #[getter]
    fn class_names(&self) -> Vec<String> {
        self.shared.class_names.clone()
    }

    /// Class of each component.
    #[getter]
    fn component_classes(&self) -> Vec<usize> {
        (0..self.shared.prior.n_components())
            .map(|c| self.shared.prior.class_of(c))
            .collect()
    }

    /// Calibration metrics of an episode on trajectory `trajectory` of the split with the
    /// `measurements` `(t, (x, y) of the robot, (zx, zy) or None)` it took (as
    /// `TrackingCore.measurements()`): a dict with `coverage_pairs`, `coverage_map_inside`,
    /// `coverage_mix_inside` (the nominal 95 % regions after each measurement; `seed` seeds the
    /// mixture region's Monte Carlo), `prior_loglik` (nats) and `prior_loglik_per_point`.
    #[pyo3(signature = (trajectory, measurements, seed = 0))]
    fn calibration<'py>(
        &self,
        py: Python<'py>,
        trajectory: usize,
        measurements: Vec<PyMeasurement>,
        seed: u64,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let data = &self.shared.data;
        let Some(truth) = data.trajectories.get(trajectory) else {
            return Err(named(
                py,
                "InvalidArgumentError",
                format!("trajectory {trajectory} is out of range: the split has {}", data.len()),
            ));
        };
        let model = std::sync::Arc::clone(self.shared.prior.model());
        let records: Vec<crate::belief::Measurement> = measurements
            .iter()
            .map(|&(t, r, z)| crate::belief::Measurement {
                t,
                robot: [r.0, r.1],
                z: z.map(|z| [z.0, z.1]),
            })
            .collect();
        let (cov, ll) = guard(|| {
            py.detach(|| -> Result<_, crate::experiment::ExperimentError> {
                let cov = crate::experiment::calibration::coverage(&model, truth, &records, seed)
                    .map_err(|(t, source)| crate::experiment::ExperimentError::Belief { t, source })?;
                let ll = model.log_likelihoods(&[truth.as_slice()])?[0];
                Ok((cov, ll))
            })
            .map_err(to_py_err)
        })?;
        let d = pyo3::types::PyDict::new(py);
        d.set_item("coverage_pairs", cov.pairs)?;
        d.set_item("coverage_map_inside", cov.map_inside)?;
        d.set_item("coverage_mix_inside", cov.mix_inside)?;
        d.set_item("prior_loglik", ll)?;
        d.set_item("prior_loglik_per_point", ll / model.t_len() as f64)?;
        Ok(d)
    }

    /// The scene.
    #[getter]
    fn scene(&self) -> PyScene {
        PyScene {
            inner: (*self.shared.scene).clone(),
        }
    }

    /// `"discrete"` or `"continuous"`.
    #[getter]
    fn action_mode(&self) -> &'static str {
        match self.shared.config.action_mode {
            ActionMode::Discrete => "discrete",
            ActionMode::Continuous => "continuous",
        }
    }

    /// A gain kind name (`hig_env.GAINS`), with its weight when not the default
    /// (`"hybrid:0.3"`).
    #[getter]
    fn reward_mode(&self) -> String {
        self.shared.config.reward_mode.to_string()
    }

    /// Robot speed, metres per step.
    #[getter]
    fn robot_speed(&self) -> f64 {
        self.shared.config.robot_speed
    }

    /// The box the robot moves in, `(xmin, xmax, ymin, ymax)`: the bounding box of the domain
    /// and the sensing grid; observations normalise positions by it.
    #[getter]
    fn workspace(&self) -> (f64, f64, f64, f64) {
        let b = self.shared.workspace.bounds();
        (b[0], b[1], b[2], b[3])
    }

    /// Sensor detection length scale r (m).
    #[getter]
    fn sensor_range(&self) -> f64 {
        self.shared.config.sensor.range
    }

    /// Compute the evaluation's ground-truth mixture weights of every trajectory of the split
    /// now, in parallel with the GIL released (otherwise each is computed, then cached, at the
    /// end of the first episode on its trajectory).
    fn prepare_ground_truth(&self, py: Python<'_>) {
        let shared = &self.shared;
        py.detach(|| shared.prepare_ground_truth());
    }

    /// The split's trajectories, `(N, T, 2)`.
    fn trajectories<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let d = &self.shared.data;
        let flat: Vec<f64> = d.trajectories.iter().flatten().flat_map(|p| [p[0], p[1]]).collect();
        let a = numpy::ndarray::Array3::from_shape_vec((d.len(), d.t_len, 2), flat)
            .map_err(|e| named(py, "InternalError", e.to_string()))?;
        Ok(a.into_pyarray(py))
    }
}

fn status(env: &TrackingEnv<Belief>) -> (usize, bool, usize, bool, usize) {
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
fn metrics_dict<'py>(py: Python<'py>, env: &TrackingEnv<Belief>) -> PyResult<Bound<'py, PyDict>> {
    let m = guard(|| py.detach(|| env.metrics()).map_err(to_py_err))?;
    episode_metrics_dict(py, &m)
}

/// The metrics as a dict: `ade`, `weight_kld`, `success`, `n_measurements`, `n_detections`.
pub(super) fn episode_metrics_dict<'py>(
    py: Python<'py>,
    m: &crate::env::EpisodeMetrics,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("ade", m.ade)?;
    d.set_item("weight_kld", m.weight_kld)?;
    d.set_item("success", m.success)?;
    d.set_item("n_measurements", m.n_measurements)?;
    d.set_item("n_detections", m.n_detections)?;
    Ok(d)
}

/// One tracking env.
#[pyclass(module = "hig_env._core", name = "TrackingCore")]
pub struct PyTrackingCore {
    env: TrackingEnv<Belief>,
}

type StepTuple = (f64, bool, usize, bool, usize, bool, usize);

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
    ) -> PyResult<Option<(f64, f64, usize, f64)>> {
        let cfg = guard(|| PlanConfig::new(gain, planner, iterations, threshold, seed).map_err(to_py_err))?;
        let env = &self.env;
        let robot = env.robot().map_err(to_py_err)?;
        let speed = env.shared().config.robot_speed;
        let node = guard(|| {
            py.detach(|| plan_next(env.belief(), robot, env.t(), speed, &cfg))
                .map_err(to_py_err)
        })?;
        Ok(node.map(|n| (n.pos[0], n.pos[1], n.t, n.value)))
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
    ) -> PyResult<Option<(f64, f64, usize, f64)>> {
        let cfg = guard(|| PlanConfig::new(gain, planner, iterations, threshold, seed).map_err(to_py_err))?;
        let env = &self.env;
        let node = guard(|| py.detach(|| env.plan_on_view(&cfg)).map_err(to_py_err))?;
        Ok(node.map(|n| (n.pos[0], n.pos[1], n.t, n.value)))
    }

    /// Posterior means of component `c` at every time, `(T, 2)`.
    fn component_means<'py>(&self, py: Python<'py>, c: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let env = &self.env;
        let m = guard(|| env.belief().posterior_means(c).map_err(to_py_err))?;
        Ok(points_to_array(py, m))
    }
}

/// The paper's protocol (plan, travel straight to the first node, sense at its time, repeat)
/// run directly on the belief for trajectory `trajectory` with measurement seed `seed`.
/// Returns `{"measurements": [(t, (x, y), (zx, zy) or None)], "nodes": [(x, y, t, value)],
/// "metrics": {...}}`.
#[pyfunction]
#[pyo3(signature = (model, seed, trajectory, gain = "homotopic", planner = "mcts", iterations = crate::planner::DEFAULT_ITERATIONS, plan_seed = 0, threshold = crate::planner::DEFAULT_THRESHOLD))]
#[allow(clippy::too_many_arguments)]
pub fn reference_episode<'py>(
    py: Python<'py>,
    model: PyRef<'_, PyEnvModel>,
    seed: u64,
    trajectory: usize,
    gain: &str,
    planner: &str,
    iterations: usize,
    plan_seed: u64,
    threshold: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = guard(|| PlanConfig::new(gain, planner, iterations, threshold, plan_seed).map_err(to_py_err))?;
    let shared = model.shared.clone();
    let ep = guard(|| {
        py.detach(|| run_reference(&shared, seed, trajectory, &cfg))
            .map_err(to_py_err)
    })?;
    let d = PyDict::new(py);
    d.set_item("measurements", py_measurements(&ep.measurements))?;
    let nodes: Vec<(f64, f64, usize, f64)> = ep.nodes.iter().map(|n| (n.pos[0], n.pos[1], n.t, n.value)).collect();
    d.set_item("nodes", nodes)?;
    let m = PyDict::new(py);
    m.set_item("ade", ep.metrics.ade)?;
    m.set_item("weight_kld", ep.metrics.weight_kld)?;
    m.set_item("success", ep.metrics.success)?;
    m.set_item("n_measurements", ep.metrics.n_measurements)?;
    m.set_item("n_detections", ep.metrics.n_detections)?;
    d.set_item("metrics", m)?;
    Ok(d)
}

/// N tracking envs over one shared model, stepped in parallel.
#[pyclass(module = "hig_env._core", name = "BatchCore")]
pub struct PyBatchCore {
    batch: BatchEnv<Belief>,
}

fn bad(py: Python<'_>, e: impl std::fmt::Display) -> PyErr {
    named(py, "InvalidArgumentError", e.to_string())
}

/// Refuse a 2-D buffer that is not C-contiguous: its flat slice would not be in row order
/// (a Fortran-ordered array is contiguous too, but column by column).
fn c_order<T: numpy::Element, D: numpy::ndarray::Dimension>(
    py: Python<'_>,
    what: &str,
    a: &numpy::PyReadonlyArray<'_, T, D>,
) -> PyResult<()> {
    if a.as_array().is_standard_layout() {
        Ok(())
    } else {
        Err(bad(py, format!("{what} must be a C-contiguous array")))
    }
}

impl PyBatchCore {
    /// Env `i`, or an `InvalidArgumentError` naming the index.
    fn env_at(&self, py: Python<'_>, i: usize) -> PyResult<&TrackingEnv<Belief>> {
        self.batch
            .env(i)
            .ok_or_else(|| bad(py, format!("env index {i} out of range")))
    }
}

#[pymethods]
impl PyBatchCore {
    /// `num_envs` envs; `autoreset` is `"next_step"` (Gymnasium) or `"same_step"`
    /// (stable-baselines3); `max_episode_steps` truncates (None: never).
    #[new]
    #[pyo3(
        signature = (model, num_envs, autoreset = None, max_episode_steps = None),
        text_signature = "(model, num_envs, autoreset='next_step', max_episode_steps=None)"
    )]
    fn new(
        py: Python<'_>,
        model: &Bound<'_, PyAny>,
        num_envs: &Bound<'_, PyAny>,
        autoreset: Option<&Bound<'_, PyAny>>,
        max_episode_steps: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        use super::convert::arg;
        let model: PyRef<'_, PyEnvModel> = arg(model, "model")?;
        let num_envs: usize = arg(num_envs, "num_envs")?;
        let autoreset: String = autoreset.map_or(Ok("next_step".into()), |a| arg(a, "autoreset"))?;
        let autoreset = autoreset.as_str();
        let max_episode_steps: Option<usize> = max_episode_steps.map(|m| arg(m, "max_episode_steps")).transpose()?;
        let mode = match autoreset {
            "next_step" => Autoreset::NextStep,
            "same_step" => Autoreset::SameStep,
            other => {
                return Err(bad(
                    py,
                    format!("autoreset must be \"next_step\" or \"same_step\", got {other:?}"),
                ))
            }
        };
        let batch =
            guard(|| BatchEnv::new(model.shared.clone(), num_envs, mode, max_episode_steps).map_err(to_py_err))?;
        Ok(PyBatchCore { batch })
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.len()
    }

    /// Reset the envs where `mask` (all if None) with `seeds` (uint64, N) and optional
    /// trajectory indices (a list of int or None); writes their rows of `obs` (N, D).
    #[pyo3(signature = (seeds, obs, trajectories = None, mask = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut obs: PyReadwriteArray2<'_, f32>,
        trajectories: Option<Vec<Option<usize>>>,
        mask: Option<PyReadonlyArray1<'_, bool>>,
    ) -> PyResult<()> {
        let seeds = seeds.as_slice().map_err(|e| bad(py, e))?;
        let mask = match &mask {
            Some(m) => Some(m.as_slice().map_err(|e| bad(py, e))?),
            None => None,
        };
        c_order(py, "obs", &obs)?;
        let obs = obs.as_slice_mut().map_err(|e| bad(py, e))?;
        let batch = &mut self.batch;
        guard(|| {
            py.detach(|| batch.reset(seeds, trajectories.as_deref(), mask, obs))
                .map_err(to_py_err)
        })
    }

    /// Step every env with `actions` (int64 (N,) or float32 (N, 3)); `seeds` (uint64, N) are
    /// used by envs reset in this step. Writes `obs` (N, D), `rewards` (float64), the flags
    /// (bool) and, in same-step mode, `final_obs` (N, D).
    #[pyo3(signature = (actions, seeds, obs, rewards, terminated, truncated, reset, final_obs = None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut reset: PyReadwriteArray1<'_, bool>,
        final_obs: Option<PyReadwriteArray2<'_, f32>>,
    ) -> PyResult<()> {
        let cont_arr: Option<PyReadonlyArray2<'_, f32>> = actions.extract().ok();
        let disc_arr: Option<PyReadonlyArray1<'_, i64>> = if cont_arr.is_none() {
            actions.extract().ok()
        } else {
            None
        };
        let continuous: &[f32] = match &cont_arr {
            Some(a) => {
                c_order(py, "actions", a)?;
                a.as_slice().map_err(|e| bad(py, e))?
            }
            None => &[],
        };
        let discrete: &[i64] = match &disc_arr {
            Some(a) => a.as_slice().map_err(|e| bad(py, e))?,
            None => &[],
        };
        if cont_arr.is_none() && disc_arr.is_none() {
            return Err(named(
                py,
                "InvalidActionError",
                "actions must be an int64 array of shape (N,) or a float32 array of shape (N, 3)".into(),
            ));
        }
        let seeds = seeds.as_slice().map_err(|e| bad(py, e))?;
        let mut final_obs = final_obs;
        let fin: &mut [f32] = match final_obs.as_mut() {
            Some(f) => {
                c_order(py, "final_obs", f)?;
                f.as_slice_mut().map_err(|e| bad(py, e))?
            }
            None => &mut [],
        };
        c_order(py, "obs", &obs)?;
        let out = BatchOut {
            obs: obs.as_slice_mut().map_err(|e| bad(py, e))?,
            rewards: rewards.as_slice_mut().map_err(|e| bad(py, e))?,
            terminated: terminated.as_slice_mut().map_err(|e| bad(py, e))?,
            truncated: truncated.as_slice_mut().map_err(|e| bad(py, e))?,
            reset: reset.as_slice_mut().map_err(|e| bad(py, e))?,
            final_obs: fin,
        };
        let batch = &mut self.batch;
        guard(|| {
            py.detach(|| batch.step(discrete, continuous, seeds, out))
                .map_err(to_py_err)
        })
    }

    /// Per-env `(t, detected, n_measurements, ood, map_class)` as five arrays.
    #[allow(clippy::type_complexity)]
    fn status<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<i64>>,
    ) {
        let n = self.batch.len();
        let (mut t, mut d, mut m, mut o, mut c) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for i in 0..n {
            if let Some(e) = self.batch.env(i) {
                let s = status(e);
                t.push(s.0 as i64);
                d.push(s.1);
                m.push(s.2 as i64);
                o.push(s.3);
                c.push(s.4 as i64);
            }
        }
        (
            PyArray1::from_vec(py, t),
            PyArray1::from_vec(py, d),
            PyArray1::from_vec(py, m),
            PyArray1::from_vec(py, o),
            PyArray1::from_vec(py, c),
        )
    }

    /// The true class word of env `i`'s trajectory.
    fn true_signature(&self, py: Python<'_>, i: usize) -> PyResult<String> {
        self.env_at(py, i)?.true_signature().map_err(to_py_err)
    }

    /// Index of env `i`'s trajectory in the split.
    fn trajectory_index(&self, py: Python<'_>, i: usize) -> PyResult<usize> {
        self.env_at(py, i)?.trajectory_index().map_err(to_py_err)
    }

    /// Episode seed of env `i`.
    fn episode_seed(&self, py: Python<'_>, i: usize) -> PyResult<u64> {
        self.env_at(py, i)?.seed().map_err(to_py_err)
    }

    /// Evaluation metrics of env `i`'s episode (see `TrackingCore.metrics`).
    fn metrics<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, self.env_at(py, i)?)
    }

    /// Discrete action masks, `(N, 18)` bool.
    fn action_masks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let n = self.batch.len();
        let mut m = vec![true; n * crate::env::action::N_DISCRETE];
        guard(|| self.batch.action_masks(&mut m).map_err(to_py_err))?;
        let a = Array2::from_shape_vec((n, crate::env::action::N_DISCRETE), m).map_err(|e| bad(py, e))?;
        Ok(a.into_pyarray(py))
    }

    /// Mean heap bytes per env beyond the shared model.
    #[getter]
    fn heap_bytes_per_env(&self) -> usize {
        self.batch.heap_bytes_per_env()
    }

    /// Evaluation metrics of the envs where `mask` (bool, N), computed in parallel with the
    /// GIL released: `(ade, weight_kld, success, n_detections)` as four (N,) arrays, zero
    /// where the mask is False.
    #[allow(clippy::type_complexity)]
    fn metrics_batch<'py>(
        &self,
        py: Python<'py>,
        mask: PyReadonlyArray1<'_, bool>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<i64>>,
    )> {
        let mask = mask.as_slice().map_err(|e| bad(py, e))?;
        let batch = &self.batch;
        let ms = guard(|| py.detach(|| batch.metrics_where(mask)).map_err(to_py_err))?;
        let n = ms.len();
        let (mut ade, mut kld, mut ok, mut det) = (vec![0.0; n], vec![0.0; n], vec![false; n], vec![0i64; n]);
        for (i, m) in ms.iter().enumerate() {
            if let Some(m) = m {
                ade[i] = m.ade;
                kld[i] = m.weight_kld;
                ok[i] = m.success;
                det[i] = m.n_detections as i64;
            }
        }
        Ok((
            PyArray1::from_vec(py, ade),
            PyArray1::from_vec(py, kld),
            PyArray1::from_vec(py, ok),
            PyArray1::from_vec(py, det),
        ))
    }
}
