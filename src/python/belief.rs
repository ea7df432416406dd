//! `hig_env.HomotopicModel`, `hig_env.Belief` and the EM diagnostic `fit_gaussian_mixture`.

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::DMatrix;
use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArray4, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyString, PyTuple};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::convert::cache_policy;
use super::errors::{guard, named, to_py_err, warn_cache};
use crate::belief::em::{fit_gmm, EmConfig, GmmParams};
use crate::belief::{Belief, ComponentCount, HomotopicModel, ModelConfig, Ridge, Shrinkage, UpdateInfo};
use crate::data::{DataSource, Dataset};
use crate::{Point, Word};

/// Per-component means and covariances returned to Python.
type Blocks<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>);

fn invalid(py: Python<'_>, msg: String) -> PyErr {
    named(py, "InvalidArgumentError", msg)
}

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
            .ok_or_else(|| bad(format!("{s:?}")));
    }
    if v.is_instance_of::<PyBool>() {
        return Err(bad(v.repr()?.to_string()));
    }
    match v.extract::<i64>() {
        Ok(k) if k >= 1 => Ok(ComponentCount::Fixed(k as usize)),
        _ => Err(bad(v.repr()?.to_string())),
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
            Err(bad(format!("{s:?}")))
        };
    }
    if v.is_instance_of::<PyBool>() {
        return Err(bad(v.repr()?.to_string()));
    }
    match v.extract::<f64>() {
        Ok(a) if a.is_finite() && (0.0..=1.0).contains(&a) => Ok(Shrinkage::Fixed(a)),
        _ => Err(bad(v.repr()?.to_string())),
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
            Err(bad(format!("{s:?}")))
        };
    }
    if v.is_instance_of::<PyBool>() {
        return Err(bad(v.repr()?.to_string()));
    }
    match v.extract::<f64>() {
        Ok(r) if r.is_finite() && r >= 0.0 => Ok(Ridge::Fixed(r)),
        _ => Err(bad(v.repr()?.to_string())),
    }
}

fn arr1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

fn arr2<'py>(py: Python<'py>, shape: (usize, usize), v: Vec<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec(shape, v)
        .expect("shape matches length")
        .into_pyarray(py)
}

fn arr3<'py>(py: Python<'py>, shape: (usize, usize, usize), v: Vec<f64>) -> Bound<'py, PyArray3<f64>> {
    Array3::from_shape_vec(shape, v)
        .expect("shape matches length")
        .into_pyarray(py)
}

fn arr4<'py>(py: Python<'py>, shape: (usize, usize, usize, usize), v: Vec<f64>) -> Bound<'py, PyArray4<f64>> {
    Array4::from_shape_vec(shape, v)
        .expect("shape matches length")
        .into_pyarray(py)
}

fn word_tuple<'py>(py: Python<'py>, w: &Word) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, w.letters())
}

/// The two numbers of a point argument, or `InvalidArgumentError` naming the count.
fn pair(py: Python<'_>, what: &str, v: &[f64]) -> PyResult<[f64; 2]> {
    match v {
        [a, b] => Ok([*a, *b]),
        _ => Err(invalid(
            py,
            format!(
                "{what} must be a point (x, y), got {} number{}",
                v.len(),
                if v.len() == 1 { "" } else { "s" }
            ),
        )),
    }
}

fn finite_point(py: Python<'_>, what: &str, p: [f64; 2]) -> PyResult<Point> {
    if p[0].is_finite() && p[1].is_finite() {
        Ok(p)
    } else {
        Err(invalid(py, format!("{what} is not finite: {p:?}")))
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

    /// Total number of components K.
    #[getter]
    fn n_components(&self) -> usize {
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
        let cube = guard(|| Ok(py.detach(|| crate::gain::heatcube::for_belief(b, kind, t_now))))?;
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

fn params_dict<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, prefix: &str, p: &GmmParams) -> PyResult<()> {
    let k = p.weights.len();
    let dim = p.means.first().map_or(0, |m| m.len());
    d.set_item(format!("{prefix}weights"), arr1(py, p.weights.clone()))?;
    d.set_item(
        format!("{prefix}means"),
        arr2(py, (k, dim), p.means.iter().flat_map(|m| m.iter().copied()).collect()),
    )?;
    d.set_item(
        format!("{prefix}covariances"),
        arr3(
            py,
            (k, dim, dim),
            p.covariances.iter().flat_map(|c| c.iter().copied()).collect(),
        ),
    )?;
    Ok(())
}

/// EM for a full-covariance Gaussian mixture on the rows of `x` (N, D) with an absolute ridge
/// `ridge` added to every covariance's diagonal (the model's `reg_covar` is relative, another
/// quantity): the per-class fit of `HomotopicModel.fit`, exposed for diagnostics. Returns a
/// dict with weights, means, covariances, the k-means initialisation (init_weights,
/// init_means, init_covariances), n_iter, converged and lower_bound.
#[pyfunction]
#[pyo3(signature = (x, n_components, ridge = 1e-6, seed = 0, tol = 1e-3, max_iter = 100))]
pub fn fit_gaussian_mixture<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'_, f64>,
    n_components: usize,
    ridge: f64,
    seed: u64,
    tol: f64,
    max_iter: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let a = x.as_array();
    let (n, dim) = a.dim();
    if let Some(((i, j), v)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(invalid(py, format!("x[{i}, {j}] is not finite: {v}")));
    }
    if !(tol.is_finite() && tol > 0.0) || max_iter == 0 {
        return Err(invalid(
            py,
            format!("tol = {tol} and max_iter = {max_iter} must be positive"),
        ));
    }
    let xt = DMatrix::from_fn(dim, n, |r, c| a[[c, r]]);
    let cfg = EmConfig {
        n_components,
        ridge,
        tol,
        max_iter,
    };
    let fit = guard(|| {
        py.detach(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            fit_gmm(&xt, &cfg, &mut rng, "data")
        })
        .map_err(to_py_err)
    })?;
    let d = PyDict::new(py);
    params_dict(py, &d, "", &fit.params)?;
    params_dict(py, &d, "init_", &fit.init)?;
    d.set_item("n_iter", fit.n_iter)?;
    d.set_item("converged", fit.converged)?;
    d.set_item("lower_bound", fit.lower_bound)?;
    Ok(d)
}
