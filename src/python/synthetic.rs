//! `hig_env._core.generate_synthetic` and helpers: the synthetic generator with its disk cache.

use std::sync::Mutex;

use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

use super::convert::points_to_array;
use super::errors::{guard, to_py_err, warn_cache};
use crate::data::synthetic::{self, SyntheticConfig};
use crate::Scene;

type PyTrack<'py> = (String, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

fn config(scene_name: &str, n_walkers: Option<usize>) -> PyResult<(Scene, SyntheticConfig)> {
    guard(|| {
        let scene = Scene::builtin(scene_name).map_err(to_py_err)?;
        let mut cfg = SyntheticConfig::for_scene(scene_name).map_err(to_py_err)?;
        if let Some(n) = n_walkers {
            cfg = cfg.with_walkers(n);
        }
        cfg.validate().map_err(to_py_err)?;
        Ok((scene, cfg))
    })
}

/// Synthetic tracks of a built-in scene as a list of `(id, times (N,), points (N, 2))`.
///
/// Read from the cache (folder `$HIG_ENV_CACHE_DIR`, else the user cache dir) when present and
/// `cache` is true, else generated (without the GIL) and stored. `progress(done, total)` is
/// called after each generated session (from worker threads, holding the GIL).
#[pyfunction]
#[pyo3(signature = (scene_name, seed, n_walkers = None, progress = None, cache = true))]
pub fn generate_synthetic<'py>(
    py: Python<'py>,
    scene_name: &str,
    seed: u64,
    n_walkers: Option<usize>,
    progress: Option<Py<PyAny>>,
    cache: bool,
) -> PyResult<Vec<PyTrack<'py>>> {
    let (scene, cfg) = config(scene_name, n_walkers)?;
    let failure: Mutex<Option<PyErr>> = Mutex::new(None);
    let report = |done: usize, total: usize| {
        if let Some(cb) = &progress {
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (done, total)) {
                    if let Ok(mut f) = failure.lock() {
                        f.get_or_insert(e);
                    }
                }
            });
        }
    };
    let (result, replaced) = guard(|| {
        py.detach(|| {
            if cache {
                synthetic::generate_cached(&scene, &cfg, seed, &report).map(|(t, status, _)| match status {
                    synthetic::CacheStatus::Replaced(_, warning) => (t, Some(warning)),
                    _ => (t, None),
                })
            } else {
                synthetic::generate_with_progress(&scene, &cfg, seed, &report).map(|(t, _)| (t, None))
            }
        })
        .map_err(to_py_err)
    })?;
    if let Some(w) = replaced {
        let outcome = crate::cache::Outcome {
            warnings: vec![w],
            ..Default::default()
        };
        warn_cache(py, &outcome)?;
    }
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    Ok(result
        .into_iter()
        .map(|t| (t.id, t.times.into_pyarray(py), points_to_array(py, &t.points)))
        .collect())
}

/// State of the cache file of `(scene_name, seed, n_walkers)`: `"disabled"`, `"missing"`,
/// `"valid"` or `"invalid: <reason>"` (an invalid file is regenerated on the next call).
#[pyfunction]
#[pyo3(signature = (scene_name, seed, n_walkers = None))]
pub fn synthetic_cache_status(scene_name: &str, seed: u64, n_walkers: Option<usize>) -> PyResult<String> {
    let (_, cfg) = config(scene_name, n_walkers)?;
    guard(|| synthetic::cache::probe(&cfg, seed).map_err(to_py_err))
}

/// Path of the cache file of `(scene_name, seed, n_walkers)`, or None without a cache folder.
#[pyfunction]
#[pyo3(signature = (scene_name, seed, n_walkers = None))]
pub fn synthetic_cache_path(scene_name: &str, seed: u64, n_walkers: Option<usize>) -> PyResult<Option<String>> {
    let (_, cfg) = config(scene_name, n_walkers)?;
    Ok(synthetic::cache_path(&cfg, seed)
        .map_err(to_py_err)?
        .map(|p| p.to_string_lossy().into_owned()))
}

/// Summary of a scene's generator config: `dt`, `n_walkers`, `sessions`, `generator_version`,
/// `config_hash`.
#[pyfunction]
#[pyo3(signature = (scene_name, n_walkers = None))]
pub fn synthetic_config(scene_name: &str, n_walkers: Option<usize>) -> PyResult<(f64, usize, usize, u32, String)> {
    let (_, cfg) = config(scene_name, n_walkers)?;
    Ok((
        cfg.dt,
        cfg.n_walkers,
        cfg.n_walkers.div_ceil(cfg.chunk_walkers),
        synthetic::GENERATOR_VERSION,
        format!("{:016x}", cfg.hash()),
    ))
}
