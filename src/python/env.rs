//! `hig_env._core.EnvModel`: the state the tracking envs share (fitted model, prior belief,
//! the split's trajectories, configuration) and `reference_episode` run on it; and the env
//! values as Python sees them (observation fields, measurements, episode metrics), shared by
//! `TrackingCore` (`tracking_core`), `BatchCore` (`batch_core`) and the multi env (`multi`).

use std::sync::Arc;

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::cache_policy;
use super::errors::{guard, named, to_py_err, warn_cache};
use super::scene::PyScene;
use crate::belief::{Belief, ModelConfig, ModelError};
use crate::data::{DataSource, Dataset};
use crate::env::{run_reference, ActionMode, EnvConfig, EnvShared, PlanConfig};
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
        node_map = false, class_view = "index"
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
        class_view: &str,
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
            class_view: class_view
                .parse()
                .map_err(|e: String| named(py, "InvalidArgumentError", e))?,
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

    /// K, every component of the mixture (a class's tail halves included); the
    /// `n_components` argument is the number per class.
    #[getter]
    fn total_components(&self) -> usize {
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
    /// mixture region's Monte Carlo), `prior_loglik` (nats) and `pred_loglik`.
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
        d.set_item("pred_loglik", ll / model.t_len() as f64)?;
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
    d.set_item("metrics", episode_metrics_dict(py, &ep.metrics)?)?;
    Ok(d)
}
