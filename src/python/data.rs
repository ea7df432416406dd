//! Datasets: `hig_env._core.load_dataset` and `load_implicit_crowds` (wrapped by
//! `hig_env.datasets`).

use std::path::PathBuf;

use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::warn_cache;
use super::errors::{guard, named, to_py_err};
use super::scene::PyScene;
use crate::data::{
    source, CleaningReport, DataError, DataSource, Dataset, DatasetConfig, LoadRequest, Rejection, Resampling,
};
use crate::Scene;

/// A `DataError` as its `hig_env.errors` exception, with `file` and `line` attributes.
fn data_err(e: DataError) -> PyErr {
    let (file, line) = (e.file().map(str::to_string), e.line());
    let err = to_py_err(e);
    Python::attach(|py| {
        let v = err.value(py);
        // Attributes are a convenience; the message already names file and line.
        let _ = v.setattr("file", file);
        let _ = v.setattr("line", line);
    });
    err
}

fn scene_arg(py: Python<'_>, scene: &Bound<'_, PyAny>) -> PyResult<Scene> {
    if let Ok(s) = scene.cast::<PyScene>() {
        return Ok(s.get().inner.clone());
    }
    match scene.extract::<String>() {
        Ok(name) => Scene::builtin(&name).map_err(to_py_err),
        Err(_) => Err(named(
            py,
            "InvalidArgumentError",
            format!(
                "scene must be a scene name or a hig_env.Scene, got {}",
                scene.get_type()
            ),
        )),
    }
}

/// Overrides of the scene's default dataset configuration; `None` keeps the default. A cap
/// below 0 means "no cap".
#[derive(Default)]
struct Overrides {
    seed: u64,
    t_len: Option<usize>,
    include_empty: bool,
    min_class_count: Option<usize>,
    max_train_per_class: Option<i64>,
    max_test_per_class: Option<i64>,
    test_fraction: Option<f64>,
    resampling: Option<String>,
}

fn configure(py: Python<'_>, scene: &Scene, o: Overrides) -> PyResult<DatasetConfig> {
    let mut cfg = DatasetConfig::for_scene(scene);
    cfg.seed = o.seed;
    cfg.classes.include_empty = o.include_empty;
    if let Some(t) = o.t_len {
        cfg.cleaning.t_len = t;
    }
    if let Some(m) = o.min_class_count {
        cfg.classes.min_class_count = m;
    }
    let cap = |v: i64| usize::try_from(v).ok();
    if let Some(m) = o.max_train_per_class {
        cfg.classes.max_train_per_class = cap(m);
    }
    if let Some(m) = o.max_test_per_class {
        cfg.classes.max_test_per_class = cap(m);
    }
    if let Some(f) = o.test_fraction {
        cfg.test_fraction = f;
    }
    if let Some(r) = o.resampling {
        cfg.cleaning.resampling = Resampling::from_name(&r).ok_or_else(|| {
            named(
                py,
                "InvalidArgumentError",
                format!("resampling must be one of {:?}, got {r:?}", Resampling::NAMES),
            )
        })?;
    }
    cfg.validate().map_err(data_err)?;
    Ok(cfg)
}

/// A dataset as a dict of NumPy arrays and lists.
fn to_dict<'py>(py: Python<'py>, ds: &Dataset, scene: &Scene) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let flat: Vec<f64> = ds.trajectories.iter().flatten().flat_map(|p| [p[0], p[1]]).collect();
    let arr = Array3::from_shape_vec((ds.len(), ds.t_len, 2), flat)
        .map_err(|e| named(py, "InternalError", format!("dataset shape: {e}")))?;
    d.set_item("trajectories", arr.into_pyarray(py))?;
    let idx: Vec<i64> = ds.class_of.iter().map(|&k| k as i64).collect();
    d.set_item("class_index", PyArray1::from_vec(py, idx))?;
    let classes: Vec<Vec<i32>> = ds.classes.iter().map(|w| w.0.clone()).collect();
    d.set_item("classes", classes)?;
    d.set_item("source", ds.source.kind())?;
    d.set_item(
        "data_path",
        match &ds.source {
            DataSource::Real(p) => Some(p.clone()),
            DataSource::Synthetic => None,
        },
    )?;
    d.set_item("scene", PyScene { inner: scene.clone() })?;
    d.set_item("cleaning", cleaning_dict(py, &ds.cleaning)?)?;
    Ok(d)
}

/// The cleaning report as a dict: counts, and `tracks_dropped` by rule name.
fn cleaning_dict<'py>(py: Python<'py>, r: &CleaningReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("tracks_read", r.tracks_read)?;
    d.set_item("duplicate_rows_dropped", r.duplicate_rows_dropped)?;
    d.set_item("tracks_resorted", r.tracks_resorted)?;
    let dropped = PyDict::new(py);
    for (rule, n) in &r.tracks_dropped {
        let name = match rule {
            Rejection::TooFewSamples => "too_few_samples",
            Rejection::FarFromBoundary => "far_from_boundary",
            Rejection::ShortDisplacement => "short_displacement",
            Rejection::ShortLength => "short_length",
            Rejection::Backwards => "backwards",
        };
        dropped.set_item(name, *n)?;
    }
    d.set_item("tracks_dropped", dropped)?;
    d.set_item("tracks_kept", r.tracks_kept)?;
    Ok(d)
}

/// The cache folder (`$HIG_ENV_CACHE_DIR`, else the user cache directory), or None.
#[pyfunction]
pub fn cache_dir() -> PyResult<Option<String>> {
    crate::cache::default_dir()
        .map(|d| d.map(|p| p.display().to_string()))
        .map_err(to_py_err)
}

/// Build (or read from the cache) the train and test datasets of a scene.
///
/// `cache`: True for the default cache folder, False or None (the default) for none, else a
/// folder (as every `cache` argument of the module).
#[pyfunction]
#[pyo3(signature = (
    scene, *, data_dir = None, test_data_dir = None, seed = 0, t_len = None, include_empty = false,
    min_class_count = None, max_train_per_class = None, max_test_per_class = None,
    test_fraction = None, resampling = None, cache = None
))]
#[allow(clippy::too_many_arguments)]
pub fn load_dataset<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    data_dir: Option<PathBuf>,
    test_data_dir: Option<PathBuf>,
    seed: u64,
    t_len: Option<usize>,
    include_empty: bool,
    min_class_count: Option<usize>,
    max_train_per_class: Option<i64>,
    max_test_per_class: Option<i64>,
    test_fraction: Option<f64>,
    resampling: Option<String>,
    cache: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let scene = scene_arg(py, scene)?;
    let o = Overrides {
        seed,
        t_len,
        include_empty,
        min_class_count,
        max_train_per_class,
        max_test_per_class,
        test_fraction,
        resampling,
    };
    let config = guard(|| configure(py, &scene, o))?;
    let cache = match cache {
        Some(c) => super::convert::cache_policy(py, c)?,
        None => crate::data::cache::CachePolicy::Off,
    };
    let req = LoadRequest {
        data_dir,
        test_data_dir,
        config,
        cache,
    };
    let ((train, test), outcome, unread) = guard(|| {
        py.detach(|| source::load_dataset_unread(&scene, &req))
            .map_err(data_err)
    })?;
    warn_cache(py, &outcome)?;
    let unread: Vec<(String, String, bool)> = unread
        .into_iter()
        .map(|u| (u.path.display().to_string(), u.reason, u.suspicious))
        .collect();
    let (train, test) = (to_dict(py, &train, &scene)?, to_dict(py, &test, &scene)?);
    train.set_item("unread_files", unread.clone())?;
    test.set_item("unread_files", unread)?;
    Ok((train, test))
}

/// Build train and test datasets from an Implicit-Crowds scenario and its output file, in the
/// scene of the scenario.
#[pyfunction]
#[pyo3(signature = (
    scenario, output, *, seed = 0, t_len = None, include_empty = false, min_class_count = None,
    max_train_per_class = None, max_test_per_class = None, test_fraction = None, resampling = None
))]
#[allow(clippy::too_many_arguments)]
pub fn load_implicit_crowds<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    output: PathBuf,
    seed: u64,
    t_len: Option<usize>,
    include_empty: bool,
    min_class_count: Option<usize>,
    max_train_per_class: Option<i64>,
    max_test_per_class: Option<i64>,
    test_fraction: Option<f64>,
    resampling: Option<String>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let name = scenario
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    let scene = guard(|| {
        let sc = crate::data::loaders::implicit_crowds::load_scenario(&scenario).map_err(data_err)?;
        sc.to_scene(&name).map_err(|source| {
            data_err(DataError::Scene {
                file: scenario.display().to_string(),
                source,
            })
        })
    })?;
    let o = Overrides {
        seed,
        t_len,
        include_empty,
        min_class_count,
        max_train_per_class,
        max_test_per_class,
        test_fraction,
        resampling,
    };
    let config = guard(|| configure(py, &scene, o))?;
    let (scene, train, test) = guard(|| {
        py.detach(|| source::load_implicit_crowds(&scenario, &output, Some(&config)))
            .map_err(data_err)
    })?;
    Ok((to_dict(py, &train, &scene)?, to_dict(py, &test, &scene)?))
}
