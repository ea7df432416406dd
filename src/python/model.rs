//! `hig_env.HomotopicModel` and the checks of its settings (`n_components`, `shrinkage`,
//! `reg_covar`).

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyArray3, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyString, PyTuple};

use super::arrays::{arr1, arr3, invalid, word_tuple};
use super::convert::{cache_policy, shown};
use super::errors::{guard, to_py_err, warn_cache};
use crate::belief::{ComponentCount, HomotopicModel, ModelConfig, Ridge, Shrinkage};
use crate::data::{DataSource, Dataset};
use crate::{Point, Word};

/// `n_components`: a positive integer, `"auto"` or `"paper"`.
pub(crate) fn component_count(py: Python<'_>, v: &Bound<'_, PyAny>) -> PyResult<ComponentCount> {
    let bad = |shown: String| {
        invalid(
            py,
            format!("n_components must be a positive integer, \"auto\" or \"paper\", got {shown}"),
        )
    };
    if let Ok(s) = v.cast::<PyString>() {
        let s = s.to_str()?;
        return s
            .parse::<ComponentCount>()
            .ok()
            .filter(|c| !matches!(c, ComponentCount::Fixed(_)))
            .ok_or_else(|| bad(shown(v)));
    }
    if v.is_instance_of::<PyBool>() {
        return Err(bad(shown(v)));
    }
    match v.extract::<i64>() {
        Ok(k) if k >= 1 => Ok(ComponentCount::Fixed(k as usize)),
        _ => Err(bad(shown(v))),
    }
}

/// `shrinkage`: a number in `[0, 1]` or `"auto"`.
pub(crate) fn shrinkage_choice(py: Python<'_>, v: &Bound<'_, PyAny>) -> PyResult<Shrinkage> {
    let bad = |shown: String| {
        invalid(
            py,
            format!("shrinkage must be a number in [0, 1] or \"auto\", got {shown}"),
        )
    };
    if let Ok(s) = v.cast::<PyString>() {
        let s = s.to_str()?;
        return if s == "auto" {
            Ok(Shrinkage::Auto)
        } else {
            Err(bad(shown(v)))
        };
    }
    if v.is_instance_of::<PyBool>() {
        return Err(bad(shown(v)));
    }
    match v.extract::<f64>() {
        Ok(a) if a.is_finite() && (0.0..=1.0).contains(&a) => Ok(Shrinkage::Fixed(a)),
        _ => Err(bad(shown(v))),
    }
}

/// `reg_covar`: a finite number >= 0 or `"auto"`.
pub(crate) fn ridge_choice(py: Python<'_>, v: &Bound<'_, PyAny>) -> PyResult<Ridge> {
    let bad = |shown: String| {
        invalid(
            py,
            format!("reg_covar must be a finite number >= 0 or \"auto\", got {shown}"),
        )
    };
    if let Ok(s) = v.cast::<PyString>() {
        let s = s.to_str()?;
        return if s == "auto" {
            Ok(Ridge::Auto)
        } else {
            Err(bad(shown(v)))
        };
    }
    if v.is_instance_of::<PyBool>() {
        return Err(bad(shown(v)));
    }
    match v.extract::<f64>() {
        Ok(r) if r.is_finite() && r >= 0.0 => Ok(Ridge::Fixed(r)),
        _ => Err(bad(shown(v))),
    }
}

/// The fitted homotopic prediction model: VOMP class prior and per-class Gaussian mixtures.
#[pyclass(module = "hig_env._core", name = "HomotopicModel", frozen)]
#[derive(Clone)]
pub struct PyHomotopicModel {
    pub(crate) inner: Arc<HomotopicModel>,
}

#[pymethods]
impl PyHomotopicModel {
    /// Fit on trajectories of shape (N, T, 2) with one class word per trajectory.
    ///
    /// `cache`: None or False to always fit, True for the model cache folder
    /// (`$HIG_ENV_CACHE_DIR`), or a folder; a cached model of the same data and settings is
    /// read instead of fitted (`hig_env::belief::cache`), a damaged one refitted with a
    /// `CacheWarning` naming the file.
    #[staticmethod]
    #[pyo3(signature = (trajectories, labels, scene, n_components = None, reg_covar = None, seed = 0,
                        reg_relative = true, tol = 1e-3, max_iter = 100, cache = None, shrinkage = None))]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        py: Python<'_>,
        trajectories: PyReadonlyArray3<'_, f64>,
        labels: Vec<Vec<i32>>,
        scene: &str,
        n_components: Option<Bound<'_, PyAny>>,
        reg_covar: Option<Bound<'_, PyAny>>,
        seed: u64,
        reg_relative: bool,
        tol: f64,
        max_iter: usize,
        cache: Option<&Bound<'_, PyAny>>,
        shrinkage: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let dir = match cache {
            Some(c) => cache_policy(py, c)?.dir().map_err(to_py_err)?,
            None => None,
        };
        let a = trajectories.as_array();
        let (n, t_len, two) = a.dim();
        if two != 2 {
            return Err(invalid(
                py,
                format!("trajectories must have shape (N, T, 2), got {:?}", a.shape()),
            ));
        }
        if labels.len() != n {
            return Err(invalid(py, format!("{n} trajectories but {} labels", labels.len())));
        }
        let words: Vec<Word> = labels
            .into_iter()
            .enumerate()
            .map(|(i, l)| {
                let w = Word::new(l).map_err(|e| invalid(py, format!("labels[{i}]: {e}")))?;
                if !w.is_reduced() {
                    return Err(invalid(py, format!("labels[{i}] = {w} is not a reduced word")));
                }
                Ok(w)
            })
            .collect::<PyResult<_>>()?;
        let mut classes = words.clone();
        classes.sort();
        classes.dedup();
        let class_of = words.iter().map(|w| classes.binary_search(w).unwrap_or(0)).collect();
        let trajs: Vec<Vec<Point>> = (0..n)
            .map(|i| (0..t_len).map(|t| [a[[i, t, 0]], a[[i, t, 1]]]).collect())
            .collect();
        let ds = Dataset {
            scene: scene.to_string(),
            t_len,
            trajectories: trajs,
            class_of,
            classes,
            source: DataSource::Synthetic,
            cleaning: Default::default(),
        };
        let n_components = n_components
            .map(|v| component_count(py, &v))
            .transpose()?
            .unwrap_or_default();
        let reg_covar = reg_covar.map(|v| ridge_choice(py, &v)).transpose()?.unwrap_or_default();
        let shrinkage = shrinkage
            .map(|v| shrinkage_choice(py, &v))
            .transpose()?
            .unwrap_or_default();
        let cfg = ModelConfig {
            n_components,
            reg_covar,
            shrinkage,
            reg_relative,
            tol,
            max_iter,
            seed,
            ..ModelConfig::default()
        };
        let model = match dir {
            None => guard(|| py.detach(|| HomotopicModel::fit(&ds, &cfg)).map_err(to_py_err))?,
            Some(d) => {
                let sc = crate::Scene::builtin(scene).map_err(to_py_err)?;
                let (m, outcome) = guard(|| {
                    py.detach(|| crate::belief::cache::load_or_fit(Some(&d), &ds, &sc, &cfg))
                        .map_err(to_py_err)
                })?;
                warn_cache(py, &outcome)?;
                m
            }
        };
        Ok(PyHomotopicModel { inner: Arc::new(model) })
    }

    /// Write the model to a file.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let m = Arc::clone(&self.inner);
        guard(|| py.detach(|| m.save(&path)).map_err(to_py_err))
    }

    /// Read a model file written by `save`.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let m = guard(|| py.detach(|| HomotopicModel::load(&path)).map_err(to_py_err))?;
        Ok(PyHomotopicModel { inner: Arc::new(m) })
    }

    /// Scene name.
    #[getter]
    fn scene(&self) -> &str {
        self.inner.scene_name()
    }

    /// Samples per trajectory T.
    #[getter]
    fn t_len(&self) -> usize {
        self.inner.t_len()
    }

    /// Class words, as tuples of letters.
    #[getter]
    fn classes<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyTuple>>> {
        self.inner.classes().iter().map(|w| word_tuple(py, w)).collect()
    }

    /// K, every component of the mixture (a class's tail halves included); the
    /// `n_components` argument is the number per class.
    #[getter]
    fn total_components(&self) -> usize {
        self.inner.n_components()
    }

    /// The model selection of every class: a list of dicts (class, n_tracks, method,
    /// n_components, ridge, ridge_abs, folds, candidates: a list of dicts n_components, ridge,
    /// cv_loglik, cv_coverage). Empty for a model built from parts.
    #[getter]
    fn selection<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        for (h, f) in self.inner.fits().iter().enumerate() {
            let s = &f.selection;
            let d = PyDict::new(py);
            d.set_item("class", word_tuple(py, &self.inner.classes()[h])?)?;
            d.set_item("n_tracks", f.n_samples)?;
            d.set_item("method", s.method.name())?;
            d.set_item("n_components", s.n_components)?;
            d.set_item("ridge", s.ridge)?;
            d.set_item("ridge_abs", s.ridge_abs)?;
            d.set_item("folds", s.folds)?;
            let cands = PyList::empty(py);
            for c in &s.candidates {
                let cd = PyDict::new(py);
                cd.set_item("n_components", c.n_components)?;
                cd.set_item("ridge", c.ridge)?;
                cd.set_item("cv_loglik", c.cv_loglik)?;
                cd.set_item("cv_coverage", c.cv_coverage)?;
                cands.append(cd)?;
            }
            d.set_item("candidates", cands)?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// The covariance shrinkage toward the pooled within-class covariance and the components'
    /// tail: a dict (selected, alpha, ridge, tail_weight, tail_scale, folds, candidates: a list
    /// of dicts alpha, ridge, tail_weight, tail_scale, cv_loglik).
    #[getter]
    fn shrinkage<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.shrinkage();
        let d = PyDict::new(py);
        d.set_item("selected", s.selected)?;
        d.set_item("alpha", s.alpha)?;
        d.set_item("ridge", s.ridge)?;
        d.set_item("tail_weight", s.tail_weight)?;
        d.set_item("tail_scale", s.tail_scale)?;
        d.set_item("folds", s.folds)?;
        let cands = PyList::empty(py);
        for c in &s.candidates {
            let cd = PyDict::new(py);
            cd.set_item("alpha", c.alpha)?;
            cd.set_item("ridge", c.ridge)?;
            cd.set_item("tail_weight", c.tail_weight)?;
            cd.set_item("tail_scale", c.tail_scale)?;
            cd.set_item("cv_loglik", c.cv_loglik)?;
            cands.append(cd)?;
        }
        d.set_item("candidates", cands)?;
        Ok(d)
    }

    /// Prior predictive log-likelihood ln p(Y) (nats) of each trajectory of shape (N, T, 2).
    fn log_likelihood<'py>(
        &self,
        py: Python<'py>,
        trajectories: PyReadonlyArray3<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = trajectories.as_array();
        let (n, t_len, two) = a.dim();
        if two != 2 || t_len != self.inner.t_len() {
            return Err(invalid(
                py,
                format!(
                    "trajectories must have shape (N, {}, 2), got {:?}",
                    self.inner.t_len(),
                    a.shape()
                ),
            ));
        }
        if let Some(((i, t, j), v)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(invalid(py, format!("trajectories[{i}, {t}, {j}] is not finite: {v}")));
        }
        let trajs: Vec<Vec<Point>> = (0..n)
            .map(|i| (0..t_len).map(|t| [a[[i, t, 0]], a[[i, t, 1]]]).collect())
            .collect();
        let m = Arc::clone(&self.inner);
        let v = guard(|| {
            py.detach(|| {
                let refs: Vec<&[Point]> = trajs.iter().map(|t| t.as_slice()).collect();
                m.log_likelihoods(&refs)
            })
            .map_err(to_py_err)
        })?;
        Ok(arr1(py, v))
    }

    /// Class index of every component, shape (K,).
    #[getter]
    fn component_class<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let v: Vec<i64> = self.inner.components().iter().map(|c| c.class as i64).collect();
        Array1::from_vec(v).into_pyarray(py)
    }

    /// Prior component weights pi_c = P(h_c) w_{c|h_c}, shape (K,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.prior_weights())
    }

    /// Within-class weights, shape (K,).
    #[getter]
    fn weights_in_class<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.components().iter().map(|c| c.weight_in_class).collect())
    }

    /// VOMP probabilities P(h) normalised over the classes, shape (H,).
    #[getter]
    fn class_prior<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.class_prior().to_vec())
    }

    /// Absolute covariance ridge of every class, shape (H,) (empty for hand-built models).
    #[getter]
    fn ridges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr1(py, self.inner.fits().iter().map(|f| f.ridge).collect())
    }

    /// Component means, shape (K, T, 2).
    #[getter]
    fn means<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let m = &self.inner;
        let v: Vec<f64> = m.components().iter().flat_map(|c| c.mean.iter().copied()).collect();
        arr3(py, (m.n_components(), m.t_len(), 2), v)
    }

    /// Full component covariances, shape (K, 2T, 2T) (interleaved x, y per time).
    fn covariances<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let m = &self.inner;
        let d = m.dim();
        // Row-major output; the matrices are symmetric, so column-major storage reads the same.
        let v: Vec<f64> = m.components().iter().flat_map(|c| c.cov.iter().copied()).collect();
        arr3(py, (m.n_components(), d, d), v)
    }

    /// P(h) of any word under the VOMP (end symbol included); 0 for a word that is not
    /// reduced or uses a letter outside the scene's alphabet.
    fn word_probability(&self, letters: Vec<i32>) -> PyResult<f64> {
        let w = Word::new(letters).map_err(to_py_err)?;
        guard(|| Ok(self.inner.vomp().prob(&w)))
    }

    /// Sensor parameters as a dict.
    #[getter]
    fn sensor<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.sensor();
        let d = PyDict::new(py);
        d.set_item("amplitude", s.amplitude)?;
        d.set_item("range", s.range)?;
        d.set_item(
            "detection",
            match s.detection {
                crate::belief::DetectionModel::Gaussian => "gaussian",
                crate::belief::DetectionModel::HardDisc => "hard_disc",
            },
        )?;
        d.set_item("sigma0_sq", s.sigma0_sq)?;
        d.set_item("alpha", s.alpha)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "HomotopicModel(scene={:?}, T={}, classes={}, components={})",
            self.inner.scene_name(),
            self.inner.t_len(),
            self.inner.classes().len(),
            self.inner.n_components()
        )
    }
}
