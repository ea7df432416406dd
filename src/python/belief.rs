//! `hig_env.Belief`, the online posterior.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2, PyArray3, PyArray4};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use super::arrays::{arr1, arr2, arr3, arr4, finite_point, invalid, pair, word_tuple};
use super::errors::{guard, to_py_err};
use crate::belief::{Belief, UpdateInfo};

/// Re-exported for the env and experiment bindings, which name them by this module.
pub(crate) use super::model::{component_count, ridge_choice, PyHomotopicModel};

/// Per-component means and covariances returned to Python.
type Blocks<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>);

/// The online posterior over one pedestrian's trajectory given the robot's measurements.
#[pyclass(module = "hig_env._core", name = "Belief")]
#[derive(Clone)]
pub struct PyBelief {
    inner: Belief,
}

fn info_dict<'py>(py: Python<'py>, info: &UpdateInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("detected", info.detected)?;
    d.set_item("ood", info.ood)?;
    d.set_item("degenerate", info.degenerate)?;
    d.set_item("rho", word_tuple(py, &info.rho)?)?;
    d.set_item("rho_changed", info.rho_changed)?;
    Ok(d)
}

impl PyBelief {
    fn time(&self, py: Python<'_>, t: i64) -> PyResult<usize> {
        let t_len = self.inner.model().t_len();
        if t < 0 || t as u64 >= t_len as u64 {
            return Err(invalid(py, format!("t = {t} is out of range 0..{t_len}")));
        }
        Ok(t as usize)
    }
}

#[pymethods]
impl PyBelief {
    /// The prior belief of a model.
    #[new]
    fn new(model: &Bound<'_, PyAny>) -> PyResult<Self> {
        let model: PyRef<'_, PyHomotopicModel> = super::convert::arg(model, "model")?;
        Ok(PyBelief {
            inner: Belief::new(Arc::clone(&model.inner)),
        })
    }

    /// Add a measurement taken from robot position `x` at time `t`: a detection `z` or None
    /// for a miss. Returns a dict with detected, ood, degenerate, rho, rho_changed.
    #[pyo3(signature = (x, t, z = None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        t: i64,
        z: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let t = self.time(py, t)?;
        let x = super::convert::reals(x, "x")?;
        let z = z.map(|z| super::convert::reals(z, "z")).transpose()?;
        let x = finite_point(py, "x", pair(py, "x", &x)?)?;
        let z = z.map(|z| finite_point(py, "z", pair(py, "z", &z)?)).transpose()?;
        let info = guard(|| self.inner.update(x, t, z).map_err(to_py_err))?;
        info_dict(py, &info)
    }

    /// Forget every measurement.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// An independent copy (the model stays shared).
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    /// Normalised component weights, shape (K,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.weights().to_vec())
    }

    /// Unnormalised log weights, shape (K,).
    #[getter]
    fn log_weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.log_weights().to_vec())
    }

    /// The terms of the log weights: dict of arrays (K,) log_weight_in_class, log_homotopic,
    /// log_likelihood, log_detection.
    #[getter]
    fn weight_terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let w = self.inner.weight_terms();
        let d = PyDict::new(py);
        d.set_item("log_weight_in_class", arr1(py, w.log_weight_in_class))?;
        d.set_item("log_homotopic", arr1(py, w.log_homotopic))?;
        d.set_item("log_likelihood", arr1(py, w.log_likelihood))?;
        d.set_item("log_detection", arr1(py, w.log_detection))?;
        Ok(d)
    }

    /// Homotopic belief p(h | rho) over the classes, shape (H,).
    #[getter]
    fn homotopic_belief<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.homotopic_belief().to_vec())
    }

    /// Posterior class probabilities (sum of component weights per class), shape (H,).
    #[getter]
    fn class_belief<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.class_belief())
    }

    /// The partial signature of the detections, as a tuple of letters.
    #[getter]
    fn rho<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        word_tuple(py, self.inner.rho())
    }

    /// True when no class is compatible with rho.
    #[getter]
    fn ood(&self) -> bool {
        self.inner.is_ood()
    }

    /// Number of measurements (detections and misses).
    #[getter]
    fn n_measurements(&self) -> usize {
        self.inner.measurements().len()
    }

    /// Number of detections.
    #[getter]
    fn n_detections(&self) -> usize {
        self.inner.n_detections()
    }

    /// Detections as a list of (t, (x, y)).
    #[getter]
    fn detections(&self) -> Vec<(usize, (f64, f64))> {
        self.inner
            .detections()
            .into_iter()
            .map(|(t, z)| (t, (z[0], z[1])))
            .collect()
    }

    /// gamma_c of every component stored when measurement k arrived, shape (K,).
    fn gammas<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = self.inner.gammas(k).ok_or_else(|| {
            invalid(
                py,
                format!(
                    "measurement {k} does not exist ({} so far)",
                    self.inner.measurements().len()
                ),
            )
        })?;
        Ok(arr1(py, g.to_vec()))
    }

    /// Expected-gain heatcube for the times after `t_now` (default: the last measurement's time,
    /// or 0): an array of shape (T - 1 - t_now, ny, nx) on the scene's sensing grid, NaN at
    /// masked cells, and the first time it covers. `kind` is "homotopic" (eqs. 6-8) or
    /// "metric" (eq. 14).
    #[pyo3(signature = (kind = "homotopic", t_now = None))]
    fn heatcube<'py>(
        &self,
        py: Python<'py>,
        kind: &str,
        t_now: Option<i64>,
    ) -> PyResult<(Bound<'py, PyArray3<f64>>, usize)> {
        let kind: crate::gain::GainKind = kind.parse().map_err(to_py_err)?;
        let t_now = match t_now {
            Some(t) => self.time(py, t)?,
            None => self.inner.measurements().last().map(|m| m.t).unwrap_or(0),
        };
        let b = &self.inner;
        let cube = guard(|| Ok(py.detach(|| crate::gain::fast::for_belief(b, kind, t_now))))?;
        let grid = &b.model().scene().grid;
        let mut v = vec![f64::NAN; cube.n_times * grid.len()];
        for t in 0..cube.n_times {
            for (j, &cell) in cube.cells.iter().enumerate() {
                v[t * grid.len() + cell] = cube.values[t * cube.cells.len() + j];
            }
        }
        Ok((arr3(py, (cube.n_times, grid.ny(), grid.nx()), v), cube.t_first))
    }

    /// Posterior means (K, 2) and covariances (K, 2, 2) of every component at time t.
    fn marginal<'py>(&self, py: Python<'py>, t: i64) -> PyResult<Blocks<'py>> {
        let t = self.time(py, t)?;
        let b = &self.inner;
        let k = b.model().n_components();
        let ms = guard(|| {
            py.detach(|| b.prepare_marginals());
            b.marginals_at(t).map_err(to_py_err)
        })?;
        let means = ms.iter().flat_map(|(m, _)| *m).collect();
        let covs = ms.iter().flat_map(|(_, s)| [s[0], s[1], s[1], s[2]]).collect();
        Ok((arr2(py, (k, 2), means), arr3(py, (k, 2, 2), covs)))
    }

    /// Posterior means (K, 4) and covariances (K, 4, 4) of (x_t, y_t, x_{t+1}, y_{t+1}).
    fn joint<'py>(&self, py: Python<'py>, t: i64) -> PyResult<Blocks<'py>> {
        let t = self.time(py, t)?;
        let b = &self.inner;
        let k = b.model().n_components();
        let mut means = Vec::with_capacity(4 * k);
        let mut covs = Vec::with_capacity(16 * k);
        guard(|| {
            py.detach(|| b.prepare_marginals());
            for c in 0..k {
                let (m, s) = b.joint(c, t).map_err(to_py_err)?;
                means.extend(m.iter());
                covs.extend(s.transpose().iter());
            }
            Ok(())
        })?;
        Ok((arr2(py, (k, 4), means), arr3(py, (k, 4, 4), covs)))
    }

    /// Posterior means of every component at every time, shape (K, T, 2).
    fn posterior_means<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let b = &self.inner;
        let (k, t_len) = (b.model().n_components(), b.model().t_len());
        let mut v = Vec::with_capacity(k * t_len * 2);
        guard(|| {
            py.detach(|| b.prepare_marginals());
            for c in 0..k {
                v.extend(b.posterior_means(c).map_err(to_py_err)?.iter().flatten());
            }
            Ok(())
        })?;
        Ok(arr3(py, (k, t_len, 2), v))
    }

    /// Posterior 2 x 2 covariances of every component at every time, shape (K, T, 2, 2).
    fn posterior_covariances<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray4<f64>>> {
        let b = &self.inner;
        let (k, t_len) = (b.model().n_components(), b.model().t_len());
        let mut v = Vec::with_capacity(k * t_len * 4);
        guard(|| {
            py.detach(|| b.prepare_marginals());
            for c in 0..k {
                let m = b.component_marginals(c).map_err(to_py_err)?;
                for t in 0..t_len {
                    let s = m.cov(t);
                    v.extend([s[0], s[1], s[1], s[2]]);
                }
            }
            Ok(())
        })?;
        Ok(arr4(py, (k, t_len, 2, 2), v))
    }

    fn __repr__(&self) -> String {
        format!(
            "Belief(components={}, measurements={}, detections={}, rho={}, ood={})",
            self.inner.model().n_components(),
            self.inner.measurements().len(),
            self.inner.n_detections(),
            self.inner.rho(),
            self.inner.is_ood()
        )
    }
}
