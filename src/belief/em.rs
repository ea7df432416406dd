//! Expectation-maximisation for a full-covariance Gaussian mixture (the per-class fit of the
//! homotopic GMM, paper eq. 3), with the same iteration as scikit-learn's `GaussianMixture`:
//!
//! * initialisation: k-means++ seeding (seeded `ChaCha8Rng`), Lloyd iterations to a fixed
//!   assignment, then one M-step on the hard assignment;
//! * E-step: `ln r_nk = ln w_k + ln N(x_n; mu_k, Sigma_k) - ln sum_j w_j N(x_n; mu_j, Sigma_j)`;
//!   the lower bound is the mean log-likelihood `1/N sum_n ln sum_k w_k N(x_n; mu_k, Sigma_k)`;
//! * M-step: `N_k = sum_n r_nk + 10 eps`, `w_k = N_k / sum_j N_j`, `mu_k = sum_n r_nk x_n / N_k`,
//!   `Sigma_k = sum_n r_nk (x_n - mu_k)(x_n - mu_k)^T / N_k + ridge I`, or with a shrinkage
//!   target `T` of weight `alpha` ([`CovarianceTarget`], docs/DESIGN.md "Covariance
//!   shrinkage") `Sigma_k = (1 - alpha) sum_n r_nk (x_n - mu_k)(x_n - mu_k)^T / N_k + alpha T + ridge I`;
//! * stop when the lower bound changes by less than `tol` between iterations, or after
//!   `max_iter` iterations.
//!
//! Densities use the Cholesky factor of each covariance (`nalgebra::Cholesky`); a covariance
//! that is not positive definite even with the ridge is an error, not a silent fix.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::gaussian::LN_2PI;
use super::ModelError;

/// Settings of one EM fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmConfig {
    /// Number of components.
    pub n_components: usize,
    /// Absolute ridge added to every covariance diagonal.
    pub ridge: f64,
    /// Convergence tolerance on the change of the mean log-likelihood.
    pub tol: f64,
    /// Maximum number of EM iterations.
    pub max_iter: usize,
}

/// A shrinkage target of the M-step covariances: `Sigma_k = (1 - alpha) S_k + alpha T +
/// ridge I` ([`super::shrink`]).
#[derive(Debug, Clone, Copy)]
pub struct CovarianceTarget<'a> {
    /// The target `T` (`D x D`, symmetric positive semi-definite).
    pub matrix: &'a DMatrix<f64>,
    /// Its weight `alpha` in `[0, 1]`.
    pub alpha: f64,
}

/// Mixture parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct GmmParams {
    /// Weights, summing to 1.
    pub weights: Vec<f64>,
    /// Means.
    pub means: Vec<DVector<f64>>,
    /// Covariances (ridge included).
    pub covariances: Vec<DMatrix<f64>>,
}

/// Result of [`fit_gmm`].
#[derive(Debug, Clone, PartialEq)]
pub struct GmmFit {
    /// Fitted parameters.
    pub params: GmmParams,
    /// The initial parameters EM started from (k-means result).
    pub init: GmmParams,
    /// EM iterations run.
    pub n_iter: usize,
    /// True when the tolerance was reached before `max_iter`.
    pub converged: bool,
    /// Mean log-likelihood of the training data at the last E-step.
    pub lower_bound: f64,
}

/// Per-sample log densities `ln N(x_n; mu, Sigma)` for samples stored as the columns of `xt`
/// (`D x N`); `None` when `Sigma` is not positive definite.
pub fn log_densities(xt: &DMatrix<f64>, mean: &DVector<f64>, cov: &DMatrix<f64>) -> Option<Vec<f64>> {
    DensityFactor::new(cov)?.log_densities(xt, mean)
}

/// A covariance `Sigma = L L^T` factored once for many [`DensityFactor::log_densities`]:
/// `L` (its upper triangle unread) and `ln det Sigma = 2 sum_i ln L_ii`.
#[derive(Debug, Clone)]
pub struct DensityFactor {
    l: DMatrix<f64>,
    log_det: f64,
}

impl DensityFactor {
    /// The factor of `cov`; `None` when it is not positive definite.
    pub fn new(cov: &DMatrix<f64>) -> Option<DensityFactor> {
        let l = Cholesky::new(cov.clone())?.unpack_dirty();
        let log_det: f64 = (0..l.nrows()).map(|i| l[(i, i)].ln()).sum::<f64>() * 2.0;
        Some(DensityFactor { l, log_det })
    }

    /// `ln N(x_n; mu, Sigma) = -1/2 (D ln 2 pi + ln det Sigma) - 1/2 |L^-1 (x_n - mu)|^2` of
    /// the columns `x_n` of `xt`; `None` when the triangular solve fails.
    pub fn log_densities(&self, xt: &DMatrix<f64>, mean: &DVector<f64>) -> Option<Vec<f64>> {
        let d = xt.nrows();
        let mut diff = xt.clone();
        for mut col in diff.column_iter_mut() {
            col -= mean;
        }
        if !self.l.solve_lower_triangular_mut(&mut diff) {
            return None;
        }
        let c = -0.5 * (d as f64 * LN_2PI + self.log_det);
        Some(diff.column_iter().map(|y| c - 0.5 * y.norm_squared()).collect())
    }
}

/// Mean over samples (columns of `xt`) of `ln sum_k w_k N(x; mu_k, Sigma_k)`.
pub fn mean_log_likelihood(xt: &DMatrix<f64>, params: &GmmParams) -> Option<f64> {
    let (lp, _) = weighted_log_prob(xt, params)?;
    Some(lp.iter().sum::<f64>() / lp.len().max(1) as f64)
}

/// Per-sample `ln sum_k w_k N_k` and the per-component weighted log densities (`K` rows).
pub(crate) fn weighted_log_prob(xt: &DMatrix<f64>, params: &GmmParams) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
    let mut rows = Vec::with_capacity(params.weights.len());
    for ((w, m), c) in params.weights.iter().zip(&params.means).zip(&params.covariances) {
        let mut lp = log_densities(xt, m, c)?;
        let lw = w.ln();
        for v in &mut lp {
            *v += lw;
        }
        rows.push(lp);
    }
    let n = xt.ncols();
    let norm = (0..n)
        .map(|i| {
            let m = rows.iter().map(|r| r[i]).fold(f64::NEG_INFINITY, f64::max);
            if m.is_finite() {
                m + rows.iter().map(|r| (r[i] - m).exp()).sum::<f64>().ln()
            } else {
                m
            }
        })
        .collect();
    Some((norm, rows))
}

/// M-step from responsibilities `resp` (`K` rows of length `N`).
fn m_step(xt: &DMatrix<f64>, resp: &[Vec<f64>], ridge: f64, target: Option<CovarianceTarget<'_>>) -> GmmParams {
    let (d, n) = xt.shape();
    let mut weights = Vec::with_capacity(resp.len());
    let mut means = Vec::with_capacity(resp.len());
    let mut covariances = Vec::with_capacity(resp.len());
    for r in resp {
        let nk = r.iter().sum::<f64>() + 10.0 * f64::EPSILON;
        let mean = (xt * DVector::from_column_slice(r)) / nk;
        let mut centred = xt.clone();
        for (i, mut col) in centred.column_iter_mut().enumerate() {
            col -= &mean;
            col *= r[i].max(0.0).sqrt();
        }
        let mut cov = DMatrix::zeros(d, d);
        match target {
            Some(t) if t.alpha > 0.0 => {
                cov.copy_from(t.matrix);
                cov.gemm((1.0 - t.alpha) / nk, &centred, &centred.transpose(), t.alpha);
            }
            _ => cov.gemm(1.0 / nk, &centred, &centred.transpose(), 0.0),
        }
        // Exact symmetry (the product is symmetric up to rounding), then the ridge.
        super::gaussian::symmetrise(&mut cov);
        for j in 0..d {
            cov[(j, j)] += ridge;
        }
        weights.push(nk);
        means.push(mean);
        covariances.push(cov);
    }
    let total: f64 = weights.iter().sum();
    for w in &mut weights {
        *w /= total;
    }
    debug_assert_eq!(n, resp.first().map_or(n, |r| r.len()));
    GmmParams {
        weights,
        means,
        covariances,
    }
}

fn sq_dist(xt: &DMatrix<f64>, i: usize, c: &DVector<f64>) -> f64 {
    xt.column(i).iter().zip(c.iter()).map(|(a, b)| (a - b) * (a - b)).sum()
}

/// k-means++ seeding followed by Lloyd iterations; returns the hard labels.
pub fn kmeans_labels(xt: &DMatrix<f64>, k: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let n = xt.ncols();
    let mut centres: Vec<DVector<f64>> = Vec::with_capacity(k);
    centres.push(xt.column(rng.random_range(0..n)).into_owned());
    let mut d2: Vec<f64> = (0..n).map(|i| sq_dist(xt, i, &centres[0])).collect();
    while centres.len() < k {
        let total: f64 = d2.iter().sum();
        let pick = if total > 0.0 {
            let u = rng.random::<f64>() * total;
            let mut acc = 0.0;
            let mut idx = n - 1;
            for (i, &v) in d2.iter().enumerate() {
                acc += v;
                if acc > u {
                    idx = i;
                    break;
                }
            }
            idx
        } else {
            rng.random_range(0..n)
        };
        let c = xt.column(pick).into_owned();
        for (i, v) in d2.iter_mut().enumerate() {
            *v = v.min(sq_dist(xt, i, &c));
        }
        centres.push(c);
    }
    let mut labels = vec![usize::MAX; n];
    for _ in 0..300 {
        let mut changed = false;
        for (i, label) in labels.iter_mut().enumerate() {
            let best = (0..k)
                .map(|j| (j, sq_dist(xt, i, &centres[j])))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
                .0;
            if *label != best {
                *label = best;
                changed = true;
            }
        }
        // Refill empty clusters with the point farthest from its centre.
        for j in 0..k {
            if !labels.contains(&j) {
                let far = (0..n)
                    .map(|i| (i, sq_dist(xt, i, &centres[labels[i]])))
                    .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
                    .0;
                labels[far] = j;
                changed = true;
            }
        }
        for (j, c) in centres.iter_mut().enumerate() {
            let members: Vec<usize> = (0..n).filter(|&i| labels[i] == j).collect();
            if !members.is_empty() {
                let mut s = DVector::zeros(xt.nrows());
                for &i in &members {
                    s += xt.column(i);
                }
                *c = s / members.len() as f64;
            }
        }
        if !changed {
            break;
        }
    }
    labels
}

/// Fit a `cfg.n_components`-component full-covariance mixture to the samples stored as the
/// columns of `xt` (`D x N`). `label` names the data in errors.
pub fn fit_gmm(xt: &DMatrix<f64>, cfg: &EmConfig, rng: &mut ChaCha8Rng, label: &str) -> Result<GmmFit, ModelError> {
    fit_gmm_with_target(xt, cfg, None, rng, label)
}

/// [`fit_gmm`] with the M-step covariances shrunk toward `target` (none: the ridge alone).
pub fn fit_gmm_with_target(
    xt: &DMatrix<f64>,
    cfg: &EmConfig,
    target: Option<CovarianceTarget<'_>>,
    rng: &mut ChaCha8Rng,
    label: &str,
) -> Result<GmmFit, ModelError> {
    let n = xt.ncols();
    let k = cfg.n_components;
    if k == 0 {
        return Err(ModelError::InvalidConfig {
            field: "n_components",
            value: "0".into(),
            reason: "at least one component per class".into(),
        });
    }
    if n < k {
        return Err(ModelError::TooFewSamples {
            class: label.to_string(),
            n_samples: n,
            n_components: k,
        });
    }
    if !(cfg.ridge.is_finite() && cfg.ridge >= 0.0) {
        return Err(ModelError::InvalidConfig {
            field: "reg_covar",
            value: cfg.ridge.to_string(),
            reason: "must be finite and >= 0".into(),
        });
    }
    let not_pd = |component: usize, iteration: usize| ModelError::NotPositiveDefinite {
        class: label.to_string(),
        component,
        iteration,
        ridge: cfg.ridge,
    };
    let labels = kmeans_labels(xt, k, rng);
    let resp: Vec<Vec<f64>> = (0..k)
        .map(|j| labels.iter().map(|&l| if l == j { 1.0 } else { 0.0 }).collect())
        .collect();
    let init = m_step(xt, &resp, cfg.ridge, target);
    let mut params = init.clone();
    let mut lower_bound = f64::NEG_INFINITY;
    let mut converged = false;
    let mut n_iter = 0;
    for it in 1..=cfg.max_iter {
        n_iter = it;
        let prev = lower_bound;
        let (norm, rows) = weighted_log_prob(xt, &params).ok_or_else(|| {
            let bad = params
                .covariances
                .iter()
                .position(|c| Cholesky::<f64, Dyn>::new(c.clone()).is_none())
                .unwrap_or(0);
            not_pd(bad, it - 1)
        })?;
        lower_bound = norm.iter().sum::<f64>() / n as f64;
        let resp: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| r.iter().zip(&norm).map(|(a, b)| (a - b).exp()).collect())
            .collect();
        params = m_step(xt, &resp, cfg.ridge, target);
        if (lower_bound - prev).abs() < cfg.tol {
            converged = true;
            break;
        }
    }
    // The returned parameters must be usable: check positive definiteness once more.
    if let Some(bad) = params
        .covariances
        .iter()
        .position(|c| Cholesky::<f64, Dyn>::new(c.clone()).is_none())
    {
        return Err(not_pd(bad, n_iter));
    }
    Ok(GmmFit {
        params,
        init,
        n_iter,
        converged,
        lower_bound,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    fn blobs(n_per: usize, d: usize, seed: u64) -> DMatrix<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let centres = [-4.0, 0.0, 5.0];
        DMatrix::from_fn(d, 3 * n_per, |i, j| {
            let c = centres[j / n_per];
            let z: f64 = StandardNormal.sample(&mut rng);
            c * (1.0 + i as f64 * 0.1) + z * (0.5 + 0.1 * (j / n_per) as f64)
        })
    }

    #[test]
    fn recovers_separated_blobs() {
        let xt = blobs(60, 4, 1);
        let cfg = EmConfig {
            n_components: 3,
            ridge: 1e-6,
            tol: 1e-3,
            max_iter: 100,
        };
        let fit = fit_gmm(&xt, &cfg, &mut ChaCha8Rng::seed_from_u64(7), "test").unwrap();
        assert!(fit.converged);
        let mut w = fit.params.weights.clone();
        w.sort_by(f64::total_cmp);
        for v in w {
            assert!((v - 1.0 / 3.0).abs() < 0.02, "{v}");
        }
        assert!((fit.params.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Means near the blob centres (first coordinate).
        let mut m0: Vec<f64> = fit.params.means.iter().map(|m| m[0]).collect();
        m0.sort_by(f64::total_cmp);
        for (a, b) in m0.iter().zip([-4.0, 0.0, 5.0]) {
            assert!((a - b).abs() < 0.3, "{a} vs {b}");
        }
        // Same seed, same fit.
        let again = fit_gmm(&xt, &cfg, &mut ChaCha8Rng::seed_from_u64(7), "test").unwrap();
        assert_eq!(fit, again);
        // EM does not decrease the likelihood from the initialisation.
        let l0 = mean_log_likelihood(&xt, &fit.init).unwrap();
        let l1 = mean_log_likelihood(&xt, &fit.params).unwrap();
        assert!(l1 >= l0 - 1e-9, "{l0} -> {l1}");
    }

    #[test]
    fn singular_data_needs_the_ridge() {
        // Rank-one data in 5 dimensions: PD only with a ridge.
        let xt = DMatrix::from_fn(5, 20, |i, j| (j as f64) * (i as f64 + 1.0));
        let mut cfg = EmConfig {
            n_components: 1,
            ridge: 0.0,
            tol: 1e-3,
            max_iter: 10,
        };
        let e = fit_gmm(&xt, &cfg, &mut ChaCha8Rng::seed_from_u64(0), "(+1)").unwrap_err();
        assert!(matches!(e, ModelError::NotPositiveDefinite { .. }), "{e}");
        cfg.ridge = 1e-6;
        let fit = fit_gmm(&xt, &cfg, &mut ChaCha8Rng::seed_from_u64(0), "(+1)").unwrap();
        assert!(Cholesky::new(fit.params.covariances[0].clone()).is_some());
        cfg.n_components = 30;
        assert!(matches!(
            fit_gmm(&xt, &cfg, &mut ChaCha8Rng::seed_from_u64(0), "(+1)"),
            Err(ModelError::TooFewSamples { .. })
        ));
    }

    #[test]
    fn duplicate_points_do_not_break_kmeans() {
        let xt = DMatrix::from_fn(3, 10, |i, j| if j < 9 { i as f64 } else { 5.0 });
        let labels = kmeans_labels(&xt, 3, &mut ChaCha8Rng::seed_from_u64(3));
        for j in 0..3 {
            assert!(labels.contains(&j));
        }
    }
}
