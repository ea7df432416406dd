//! The EM diagnostic `fit_gaussian_mixture`.

use nalgebra::DMatrix;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::arrays::{arr1, arr2, arr3, invalid};
use super::errors::{guard, to_py_err};
use crate::belief::em::{fit_gmm, EmConfig, GmmParams};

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
