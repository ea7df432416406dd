//! Covariance shrinkage toward the pooled within-class covariance (docs/DESIGN.md, "Model
//! selection", "Covariance shrinkage"), in the manner of regularised discriminant analysis.
//!
//! A class holds a few dozen tracks of `D = 2T` (about 200) coordinates, so its scatter `S_h`
//! has rank below `D` and its held-out tracks leave its span. Every class deviates from its
//! mean in much the same ways (walking faster or slower, keeping further left or right), so
//! the deviations pooled over all classes,
//!
//! `S_W = sum_h sum_{i in h} (Y_i - m_h)(Y_i - m_h)^T / (N - H)`,
//!
//! estimate those directions from every track of the training set. Each component's
//! covariance is
//!
//! `Sigma_hk = (1 - alpha) S_hk + alpha S_W + lambda_h I`,  `lambda_h = r s_h`,
//!
//! with `S_hk` the component's (responsibility-weighted) scatter, `s_h` the class's mean
//! per-coordinate variance and `r` the relative ridge. `alpha = 0` is the ridge-only model.
//! `(alpha, r)` is chosen for all classes at once by K-fold cross-validated held-out
//! log-likelihood with one component per class:
//!
//! `CV(alpha, r) = 1/N sum_f sum_h sum_{i in h, fold f} ln N(Y_i; m_h^{-f}, Sigma_h^{-f}(alpha, r))`
//! (a class with a single track is not scored: a fold holding it has no mean for it),
//!
//! where `m_h^{-f}`, `S_h^{-f}` and `S_W^{-f}` come from the tracks outside fold `f` only
//! (folds are drawn per class, seeded).
//!
//! Cost. In the eigenbasis `V` of `S_W^{-f}` (eigenvalues `l_j`) the target part
//! `alpha S_W + lambda_h I` is diagonal, `b_j = alpha l_j + lambda_h`, so with
//! `U = V^T (Y_train - m) / sqrt(n)` (`D x n`) the Woodbury identity gives every candidate
//! from an `n x n` Cholesky factor:
//!
//! `ln det Sigma = sum_j ln b_j + ln det(I_n + (1 - alpha) U^T B^-1 U)`,
//! `e^T Sigma^-1 e = e^T B^-1 e - (1 - alpha) |L^-1 U^T B^-1 e|^2`, `L L^T = I_n + (1 - alpha) U^T B^-1 U`.

use nalgebra::{Cholesky, DMatrix, SymmetricEigen};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::gaussian::{symmetrise, LN_2PI};
use super::ModelError;
use crate::rng::mix64;

/// The shrinkage weights `alpha` tried by the selection.
pub const ALPHAS: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];

/// How the covariances of the model are regularised.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Shrinkage {
    /// `(alpha, r)` chosen by cross-validation over [`ALPHAS`] and the ridge grid (the default
    /// with `reg_covar = "auto"`).
    #[default]
    Auto,
    /// This weight `alpha` in `[0, 1]` (0: no shrinkage, the ridge alone).
    Fixed(f64),
}

impl std::fmt::Display for Shrinkage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Shrinkage::Auto => write!(f, "auto"),
            Shrinkage::Fixed(a) => write!(f, "{a}"),
        }
    }
}

/// One evaluated `(alpha, r)` pair. Equality is bit-exact on the numbers.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShrinkageCandidate {
    /// Shrinkage weight `alpha`.
    pub alpha: f64,
    /// Ridge `r`, relative to each class's data scale (absolute when `reg_relative` is off).
    pub ridge: f64,
    /// Mean held-out log-likelihood per track, nats (NaN when some covariance was singular).
    pub cv_loglik: f64,
}

impl PartialEq for ShrinkageCandidate {
    fn eq(&self, other: &Self) -> bool {
        self.alpha.to_bits() == other.alpha.to_bits()
            && self.ridge.to_bits() == other.ridge.to_bits()
            && self.cv_loglik.to_bits() == other.cv_loglik.to_bits()
    }
}

/// The shrinkage of a fitted model, stored with it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShrinkageChoice {
    /// Whether `(alpha, r)` were chosen by cross-validation (else given).
    pub selected: bool,
    /// The weight `alpha` of the pooled covariance.
    pub alpha: f64,
    /// The relative ridge `r` (as configured).
    pub ridge: f64,
    /// Folds of the selection (0 when given).
    pub folds: usize,
    /// Every evaluated candidate, `alpha` ascending then ridge ascending.
    pub candidates: Vec<ShrinkageCandidate>,
}

impl ShrinkageChoice {
    /// Given (not selected): weight 0 and the relative ridge `ridge`.
    pub fn none(ridge: f64) -> ShrinkageChoice {
        ShrinkageChoice {
            selected: false,
            alpha: 0.0,
            ridge,
            folds: 0,
            candidates: Vec::new(),
        }
    }
}

/// Pooled within-class covariance `S_W` of the classes whose tracks are the columns of
/// `classes[h]` (`D x n_h`), using only the columns listed in `keep[h]`; `None` when fewer
/// than one degree of freedom is left (`N - H < 1`).
pub fn pooled_covariance(classes: &[DMatrix<f64>], keep: &[Vec<usize>]) -> Option<DMatrix<f64>> {
    let d = classes.first()?.nrows();
    let mut s = DMatrix::zeros(d, d);
    let mut dof = 0usize;
    for (xt, idx) in classes.iter().zip(keep) {
        if idx.is_empty() {
            continue;
        }
        let c = centred(xt, idx).0;
        s.gemm(1.0, &c, &c.transpose(), 1.0);
        dof += idx.len() - 1;
    }
    if dof == 0 {
        return None;
    }
    s /= dof as f64;
    symmetrise(&mut s);
    Some(s)
}

/// The columns `idx` of `xt` minus their mean, and the mean.
fn centred(xt: &DMatrix<f64>, idx: &[usize]) -> (DMatrix<f64>, nalgebra::DVector<f64>) {
    let d = xt.nrows();
    let mut mean = nalgebra::DVector::zeros(d);
    for &i in idx {
        mean += xt.column(i);
    }
    mean /= idx.len().max(1) as f64;
    let c = DMatrix::from_fn(d, idx.len(), |r, j| xt[(r, idx[j])] - mean[r]);
    (c, mean)
}

/// Held-out log densities of the columns of `e` (residuals in the eigenbasis) under
/// `B + (1 - alpha) U U^T`, `B = diag(b)`; `None` when some `b_j <= 0` or the capacitance
/// matrix is not positive definite.
fn woodbury_log_densities(u: &DMatrix<f64>, e: &DMatrix<f64>, b: &[f64], alpha: f64) -> Option<Vec<f64>> {
    let d = u.nrows();
    if b.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
        return None;
    }
    let log_det_b: f64 = b.iter().map(|v| v.ln()).sum();
    let keep = 1.0 - alpha;
    let mut quad: Vec<f64> = e
        .column_iter()
        .map(|col| col.iter().zip(b).map(|(x, bj)| x * x / bj).sum())
        .collect();
    let mut log_det = log_det_b;
    if keep > 0.0 && u.ncols() > 0 {
        // W = B^-1/2 U sqrt(1 - alpha); capacitance I + W^T W.
        let scale: Vec<f64> = b.iter().map(|bj| (keep / bj).sqrt()).collect();
        let w = DMatrix::from_fn(d, u.ncols(), |r, c| u[(r, c)] * scale[r]);
        let mut cap = w.transpose() * &w;
        for i in 0..cap.nrows() {
            cap[(i, i)] += 1.0;
        }
        symmetrise(&mut cap);
        let chol = Cholesky::new(cap)?;
        let l = chol.l_dirty();
        log_det += 2.0 * (0..l.nrows()).map(|i| l[(i, i)].ln()).sum::<f64>();
        // W^T B^-1/2 e for every column.
        let eb = DMatrix::from_fn(d, e.ncols(), |r, c| e[(r, c)] / b[r].sqrt());
        let mut proj = w.transpose() * eb;
        if !l.solve_lower_triangular_mut(&mut proj) {
            return None;
        }
        for (q, col) in quad.iter_mut().zip(proj.column_iter()) {
            *q -= col.norm_squared();
        }
    }
    let c = -0.5 * (d as f64 * LN_2PI + log_det);
    Some(quad.into_iter().map(|q| c - 0.5 * q).collect())
}

/// Choose `(alpha, r)` (see the module documentation) for the classes whose tracks are the
/// columns of `classes[h]`, with data scales `scales[h]` (the ridge of class `h` is
/// `r scales[h]`), `alphas` and `ridges` the grids, `folds` folds and `seed` the fold seed.
pub fn select_shrinkage(
    classes: &[DMatrix<f64>],
    scales: &[f64],
    alphas: &[f64],
    ridges: &[f64],
    folds: usize,
    seed: u64,
) -> Result<ShrinkageChoice, ModelError> {
    if classes.len() != scales.len() || classes.is_empty() || alphas.is_empty() || ridges.is_empty() {
        return Err(ModelError::InvalidConfig {
            field: "shrinkage",
            value: format!("{} classes, {} scales", classes.len(), scales.len()),
            reason: "needs one data scale per class and non-empty grids".into(),
        });
    }
    let d = classes[0].nrows();
    let mut n_scored = 0usize;
    // Fold of every track, drawn per class.
    let fold_of: Vec<Vec<usize>> = classes
        .iter()
        .enumerate()
        .map(|(h, xt)| {
            let n = xt.ncols();
            let mut order: Vec<usize> = (0..n).collect();
            order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix64(seed ^ mix64(h as u64 + 1))));
            let mut f = vec![0; n];
            for (pos, &i) in order.iter().enumerate() {
                f[i] = pos % folds;
            }
            f
        })
        .collect();
    let n_pairs = alphas.len() * ridges.len();
    let mut sums = vec![0.0f64; n_pairs];
    let mut bad = vec![false; n_pairs];
    for f in 0..folds {
        let train: Vec<Vec<usize>> = fold_of
            .iter()
            .map(|fo| (0..fo.len()).filter(|&i| fo[i] != f).collect())
            .collect();
        let Some(sw) = pooled_covariance(classes, &train) else {
            bad.iter_mut().for_each(|b| *b = true);
            continue;
        };
        let eig = SymmetricEigen::new(sw);
        let l: Vec<f64> = eig.eigenvalues.iter().map(|v| v.max(0.0)).collect();
        let vt = eig.eigenvectors.transpose();
        for (h, xt) in classes.iter().enumerate() {
            let test: Vec<usize> = (0..xt.ncols()).filter(|&i| fold_of[h][i] == f).collect();
            // A class with no training track in this fold has no mean to score against.
            if test.is_empty() || train[h].is_empty() {
                continue;
            }
            n_scored += test.len();
            let (c, mean) = centred(xt, &train[h]);
            let n_train = train[h].len().max(1) as f64;
            let u = (&vt * c) / n_train.sqrt();
            let resid = DMatrix::from_fn(d, test.len(), |r, j| xt[(r, test[j])] - mean[r]);
            let e = &vt * resid;
            for (ai, &alpha) in alphas.iter().enumerate() {
                for (ri, &r) in ridges.iter().enumerate() {
                    let k = ai * ridges.len() + ri;
                    if bad[k] {
                        continue;
                    }
                    let lam = r * scales[h];
                    let b: Vec<f64> = l.iter().map(|lj| alpha * lj + lam).collect();
                    match woodbury_log_densities(&u, &e, &b, alpha) {
                        Some(lp) if lp.iter().all(|v| v.is_finite()) => sums[k] += lp.iter().sum::<f64>(),
                        _ => bad[k] = true,
                    }
                }
            }
        }
    }
    let candidates: Vec<ShrinkageCandidate> = alphas
        .iter()
        .flat_map(|&alpha| ridges.iter().map(move |&ridge| (alpha, ridge)))
        .enumerate()
        .map(|(k, (alpha, ridge))| ShrinkageCandidate {
            alpha,
            ridge,
            cv_loglik: if bad[k] || n_scored == 0 {
                f64::NAN
            } else {
                sums[k] / n_scored as f64
            },
        })
        .collect();
    let best =
        candidates
            .iter()
            .filter(|c| c.cv_loglik.is_finite())
            .fold(None::<&ShrinkageCandidate>, |b, c| match b {
                Some(bc) if bc.cv_loglik >= c.cv_loglik => b,
                _ => Some(c),
            });
    let (alpha, ridge) = match best {
        Some(c) => (c.alpha, c.ridge),
        None => (0.0, ridges.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
    };
    Ok(ShrinkageChoice {
        selected: true,
        alpha,
        ridge,
        folds,
        candidates,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, StandardNormal};

    fn direct_log_density(y: &[f64], mean: &[f64], cov: &DMatrix<f64>) -> f64 {
        let d = y.len();
        let chol = Cholesky::new(cov.clone()).unwrap();
        let diff = nalgebra::DVector::from_fn(d, |i, _| y[i] - mean[i]);
        let z = chol.l().solve_lower_triangular(&diff).unwrap();
        let log_det: f64 = 2.0 * (0..d).map(|i| chol.l()[(i, i)].ln()).sum::<f64>();
        -0.5 * (d as f64 * LN_2PI + log_det + z.norm_squared())
    }

    /// Tracks of `h` classes in `d` dimensions sharing one deviation structure.
    fn classes(h: usize, n: usize, d: usize, seed: u64) -> Vec<DMatrix<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mix = DMatrix::from_fn(d, d, |i, j| if i >= j { 1.0 / (1.0 + (i - j) as f64) } else { 0.0 });
        (0..h)
            .map(|c| {
                let z = DMatrix::from_fn(d, n, |_, _| StandardNormal.sample(&mut rng));
                let mut x = &mix * z;
                for mut col in x.column_iter_mut() {
                    for (r, v) in col.iter_mut().enumerate() {
                        *v += 3.0 * c as f64 + 0.1 * r as f64;
                    }
                }
                x
            })
            .collect()
    }

    #[test]
    fn woodbury_matches_a_direct_density() {
        let xs = classes(2, 7, 12, 3);
        let keep: Vec<Vec<usize>> = xs.iter().map(|x| (0..x.ncols()).collect()).collect();
        let sw = pooled_covariance(&xs, &keep).unwrap();
        let eig = SymmetricEigen::new(sw.clone());
        let vt = eig.eigenvectors.transpose();
        let l: Vec<f64> = eig.eigenvalues.iter().map(|v| v.max(0.0)).collect();
        let (c, mean) = centred(&xs[0], &[0, 1, 2, 3, 4]);
        let u = (&vt * &c) / 5f64.sqrt();
        let scatter = (&c * c.transpose()) / 5.0;
        let test = [5usize, 6];
        let resid = DMatrix::from_fn(12, 2, |r, j| xs[0][(r, test[j])] - mean[r]);
        let e = &vt * resid;
        for &alpha in &[0.0, 0.3, 1.0] {
            let lam = 0.05;
            let b: Vec<f64> = l.iter().map(|lj| alpha * lj + lam).collect();
            let got = woodbury_log_densities(&u, &e, &b, alpha).unwrap();
            let cov = &scatter * (1.0 - alpha) + &sw * alpha + DMatrix::identity(12, 12) * lam;
            for (j, &i) in test.iter().enumerate() {
                let y: Vec<f64> = xs[0].column(i).iter().copied().collect();
                let m: Vec<f64> = mean.iter().copied().collect();
                let want = direct_log_density(&y, &m, &cov);
                assert!(
                    (got[j] - want).abs() < 1e-8 * want.abs().max(1.0),
                    "alpha {alpha}: {} vs {want}",
                    got[j]
                );
            }
        }
    }

    #[test]
    fn shared_structure_selects_shrinkage() {
        // Few tracks per class in many dimensions, one shared structure: pooling must win.
        let xs = classes(6, 8, 30, 11);
        let scales: Vec<f64> = vec![1.0; xs.len()];
        let choice = select_shrinkage(&xs, &scales, &ALPHAS, &[1e-4, 1e-3, 1e-2, 1e-1], 4, 0).unwrap();
        assert!(choice.alpha > 0.0, "{choice:?}");
        assert_eq!(choice.candidates.len(), ALPHAS.len() * 4);
        let at = |a: f64| {
            choice
                .candidates
                .iter()
                .filter(|c| c.alpha == a)
                .map(|c| c.cv_loglik)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        assert!(at(choice.alpha) > at(0.0) + 1.0, "{choice:?}");
    }

    #[test]
    fn seeded_selection_is_reproducible() {
        let xs = classes(3, 9, 10, 5);
        let scales = vec![1.0; 3];
        let a = select_shrinkage(&xs, &scales, &ALPHAS, &[1e-3, 1e-1], 3, 7).unwrap();
        let b = select_shrinkage(&xs, &scales, &ALPHAS, &[1e-3, 1e-1], 3, 7).unwrap();
        assert_eq!(a, b);
    }
}
