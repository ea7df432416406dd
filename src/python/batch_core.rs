//! `hig_env._core.BatchCore`: N tracking envs over one shared model, stepped in parallel with
//! the GIL released. Observations, rewards and flags are written into caller-provided NumPy
//! buffers (C-contiguous, one row per env).

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::env::PyEnvModel;
use super::errors::{guard, named, to_py_err};
use super::tracking_core::{metrics_dict, status};
use crate::belief::Belief;
use crate::env::{Autoreset, BatchEnv, BatchOut, TrackingEnv};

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
