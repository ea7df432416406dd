//! `hig_env._core.run_episodes`: the tracking experiment on test trajectories (wrapped by
//! `hig_env.experiment.run_experiment`).

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::belief::PyHomotopicModel;
use super::convert::points_to_array;
use super::errors::{guard, named, to_py_err};
use crate::belief::DetectionModel;
use crate::experiment::{run_batch_indices, EpisodeResult, ExperimentConfig};
use crate::gain::GainKind;
use crate::planner::{MctsConfig, Planner};
use crate::{Point, Word};

fn invalid(py: Python<'_>, msg: String) -> PyErr {
    named(py, "InvalidArgumentError", msg)
}

/// A planner named `"exact"`, `"mcts"` (tuned) or `"mcts-paper"` (see
/// [`Planner::from_name`]), with `iterations` for MCTS.
fn named_planner(name: &str, iterations: usize) -> PyResult<Planner> {
    match Planner::from_name(name).map_err(to_py_err)? {
        Planner::Mcts(cfg) => {
            let cfg = MctsConfig { iterations, ..cfg };
            cfg.validate().map_err(to_py_err)?;
            Ok(Planner::Mcts(cfg))
        }
        p => Ok(p),
    }
}

fn word<'py>(py: Python<'py>, w: &Word) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, w.letters())
}

fn mat<'py>(py: Python<'py>, rows: usize, cols: usize, v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let a = Array2::from_shape_vec((rows, cols), v).map_err(|e| named(py, "InternalError", format!("shape: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// One episode's result as a dict of Python scalars, tuples and NumPy arrays.
fn result_dict<'py>(py: Python<'py>, index: usize, r: &EpisodeResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("index", index)?;
    d.set_item("seed", r.seed)?;
    d.set_item("success", r.success)?;
    d.set_item("n_measurements", r.n_measurements)?;
    d.set_item("n_detections", r.n_detections)?;
    d.set_item("n_replans", r.n_replans)?;
    d.set_item("stop", r.stop.name())?;
    d.set_item("ade", r.ade)?;
    d.set_item("de", Array1::from_vec(r.de.clone()).into_pyarray(py))?;
    d.set_item("map_component", r.map_component)?;
    d.set_item("true_signature", word(py, &r.true_signature)?)?;
    d.set_item("map_signature", word(py, &r.map_signature)?)?;
    d.set_item(
        "truth_map_signature",
        r.truth_map_signature.as_ref().map(|w| word(py, w)).transpose()?,
    )?;
    d.set_item("weight_kld", Array1::from_vec(r.weight_kld.clone()).into_pyarray(py))?;
    d.set_item("variational_divergence", r.variational_divergence)?;
    d.set_item("coverage_pairs", r.coverage.pairs)?;
    d.set_item("coverage_map_inside", r.coverage.map_inside)?;
    d.set_item("coverage_mix_inside", r.coverage.mix_inside)?;
    d.set_item("coverage_map", r.coverage.map_share())?;
    d.set_item("coverage_mix", r.coverage.mix_share())?;
    d.set_item("prior_loglik", r.prior_loglik)?;
    let t_len = r.de.len().max(1) as f64;
    d.set_item("pred_loglik", r.prior_loglik / t_len)?;
    d.set_item("wall_time", r.wall_time)?;
    d.set_item("eval_time", r.eval_time)?;
    d.set_item("robot_path", points_to_array(py, &r.robot_path))?;

    let ms = &r.measurements;
    let n = ms.len();
    d.set_item(
        "measurement_t",
        ms.iter()
            .map(|m| m.measurement.t as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    let robots: Vec<Point> = ms.iter().map(|m| m.measurement.robot).collect();
    d.set_item("measurement_robot", points_to_array(py, &robots))?;
    let zs: Vec<Point> = ms
        .iter()
        .map(|m| m.measurement.z.unwrap_or([f64::NAN, f64::NAN]))
        .collect();
    d.set_item("measurement_z", points_to_array(py, &zs))?;
    d.set_item(
        "detected",
        ms.iter()
            .map(|m| m.measurement.z.is_some())
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    let k = ms.first().map_or(0, |m| m.weights.len());
    d.set_item(
        "weights",
        mat(py, n, k, ms.iter().flat_map(|m| m.weights.clone()).collect())?,
    )?;
    let h = ms.first().map_or(0, |m| m.class_belief.len());
    d.set_item(
        "class_belief",
        mat(py, n, h, ms.iter().flat_map(|m| m.class_belief.clone()).collect())?,
    )?;
    d.set_item(
        "kl_reward",
        ms.iter().map(|m| m.kl_reward).collect::<Vec<_>>().into_pyarray(py),
    )?;
    d.set_item("ood", ms.iter().map(|m| m.ood).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item(
        "rho",
        ms.iter().map(|m| word(py, &m.rho)).collect::<PyResult<Vec<_>>>()?,
    )?;

    let ps = &r.replans;
    d.set_item(
        "replan_t",
        ps.iter().map(|p| p.t as i64).collect::<Vec<_>>().into_pyarray(py),
    )?;
    d.set_item(
        "replan_nodes",
        ps.iter().map(|p| p.n_nodes as i64).collect::<Vec<_>>().into_pyarray(py),
    )?;
    d.set_item(
        "replan_value",
        ps.iter().map(|p| p.value).collect::<Vec<_>>().into_pyarray(py),
    )?;
    d.set_item(
        "replan_cube_max",
        ps.iter().map(|p| p.cube_max).collect::<Vec<_>>().into_pyarray(py),
    )?;
    let nc = ps.first().map_or(0, |p| p.compared.len());
    d.set_item(
        "replan_compared",
        mat(py, ps.len(), nc, ps.iter().flat_map(|p| p.compared.clone()).collect())?,
    )?;
    d.set_item(
        "heatcube_seconds",
        ps.iter()
            .map(|p| p.heatcube_seconds)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "plan_seconds",
        ps.iter().map(|p| p.plan_seconds).collect::<Vec<_>>().into_pyarray(py),
    )?;
    Ok(d)
}

/// Run the tracking experiment of `model` on the test trajectories `trajectories[indices]`
/// (all when `indices` is None), one episode each with seed `episode_seed(seed, index)`, in
/// parallel with the GIL released. Returns one dict per episode, in the order of `indices`.
#[pyfunction]
#[pyo3(signature = (
    model, trajectories, indices = None, *, gain = "homotopic", planner = "mcts", iterations = crate::planner::DEFAULT_ITERATIONS,
    threshold = crate::planner::DEFAULT_THRESHOLD, seed = 0, compare = Vec::new(), ground_truth = true, calibration = true, detection = None,
    sensor_range = None, max_replans = None, speed = 1.0
))]
#[allow(clippy::too_many_arguments)]
pub fn run_episodes<'py>(
    py: Python<'py>,
    model: &PyHomotopicModel,
    trajectories: PyReadonlyArray3<'py, f64>,
    indices: Option<Vec<usize>>,
    gain: &str,
    planner: &str,
    iterations: usize,
    threshold: f64,
    seed: u64,
    compare: Vec<String>,
    ground_truth: bool,
    calibration: bool,
    detection: Option<&str>,
    sensor_range: Option<f64>,
    max_replans: Option<usize>,
    speed: f64,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    guard(|| {
        let gain: GainKind = gain.parse().map_err(to_py_err)?;
        let acting = named_planner(planner, iterations)?;
        let compare = compare
            .iter()
            .map(|p| named_planner(p, iterations))
            .collect::<PyResult<Vec<_>>>()?;
        let a = trajectories.as_array();
        let (n, t_len, two) = a.dim();
        if two != 2 {
            return Err(invalid(
                py,
                format!("trajectories must have shape (N, T, 2), got {:?}", a.shape()),
            ));
        }
        let trajs: Vec<Vec<Point>> = (0..n)
            .map(|i| (0..t_len).map(|t| [a[[i, t, 0]], a[[i, t, 1]]]).collect())
            .collect();
        let indices = indices.unwrap_or_else(|| (0..n).collect());
        let mut sensor = *model.inner.sensor();
        match detection {
            None => {}
            Some("gaussian") => sensor.detection = DetectionModel::Gaussian,
            Some("hard_disc") => sensor.detection = DetectionModel::HardDisc,
            Some(other) => {
                return Err(invalid(
                    py,
                    format!("detection must be \"gaussian\" or \"hard_disc\", got {other:?}"),
                ))
            }
        }
        if let Some(r) = sensor_range {
            sensor.range = r;
        }
        let motion = crate::planner::Motion::new(speed, 1.0).map_err(to_py_err)?;
        let cfg = ExperimentConfig {
            gain,
            planner: acting,
            threshold,
            motion,
            seed,
            sensor: Some(sensor),
            max_replans,
            compare,
            ground_truth,
            calibration,
            ..ExperimentConfig::default()
        };
        let m = &model.inner;
        let res = py
            .detach(|| run_batch_indices(m, &trajs, &indices, &cfg))
            .map_err(to_py_err)?;
        res.iter().zip(&indices).map(|(r, &i)| result_dict(py, i, r)).collect()
    })
}

/// Seed of episode `index` of an experiment seeded `seed` (as `run_episodes` uses it).
#[pyfunction]
pub fn episode_seed(seed: u64, index: usize) -> u64 {
    crate::experiment::episode_seed(seed, index)
}

/// Whether each of `points` (N, 2) lies in the nominal `level` region of the planar mixture
/// (`weights` (K,), `means` (K, 2), `covariances` (K, 2, 2)): its highest-density region,
/// estimated from `samples` seeded draws, or the chi-square ellipse for one component (the
/// test of the coverage metrics).
#[pyfunction]
#[pyo3(signature = (weights, means, covariances, points, level = 0.95, samples = 1000, seed = 0))]
#[allow(clippy::too_many_arguments)]
pub fn in_predictive_region<'py>(
    py: Python<'py>,
    weights: PyReadonlyArray1<'py, f64>,
    means: PyReadonlyArray2<'py, f64>,
    covariances: PyReadonlyArray3<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
    level: f64,
    samples: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let w = weights.as_array();
    let m = means.as_array();
    let c = covariances.as_array();
    let p = points.as_array();
    let k = w.len();
    if k == 0 || m.dim() != (k, 2) || c.dim() != (k, 2, 2) || p.dim().1 != 2 {
        return Err(invalid(
            py,
            format!(
                "need weights (K,), means (K, 2), covariances (K, 2, 2), points (N, 2); got {:?}, {:?}, {:?}, {:?}",
                w.shape(),
                m.shape(),
                c.shape(),
                p.shape()
            ),
        ));
    }
    if !(level > 0.0 && level < 1.0) {
        return Err(invalid(py, format!("level must be in (0, 1), got {level}")));
    }
    if samples == 0 {
        return Err(invalid(py, "samples must be >= 1, got 0".into()));
    }
    if !w.iter().all(|v| v.is_finite() && *v >= 0.0) || w.sum() <= 0.0 {
        return Err(invalid(
            py,
            format!("weights must be >= 0 with a positive sum, got {w}"),
        ));
    }
    let mix: crate::eval::Mixture2 = (
        w.to_vec(),
        (0..k).map(|i| nalgebra::Vector2::new(m[[i, 0]], m[[i, 1]])).collect(),
        (0..k)
            .map(|i| nalgebra::Matrix2::new(c[[i, 0, 0]], c[[i, 0, 1]], c[[i, 1, 0]], c[[i, 1, 1]]))
            .collect(),
    );
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    let inside: Vec<bool> = (0..p.dim().0)
        .map(|i| crate::eval::in_mixture_hpd([p[[i, 0]], p[[i, 1]]], &mix, level, samples, &mut rng))
        .collect();
    Ok(Array1::from_vec(inside).into_pyarray(py))
}
