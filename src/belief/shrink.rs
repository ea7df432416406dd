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
//! Heavy tails. Held-out tracks are much further from their class than a Gaussian allows (on
//! ATC hours 9-12 the median of `e^T Sigma^-1 e / D` is 0.5-1.0 but its 90 % quantile 3-4 and
//! its 99 % quantile 7-12, where a `D`-dimensional Gaussian keeps it within 1 +- 0.1), so a
//! Gaussian class likelihood decides between classes far more sharply than the data allow.
//! Every component may therefore be the contaminated normal
//!
//! `p(Y | c) = (1 - eps) N(Y; mu_c, Sigma_c) + eps N(Y; mu_c, kappa Sigma_c)`,
//!
//! stored as two components of the same mean (weights `(1 - eps) w_c` and `eps w_c`), so
//! every belief, gain and ground-truth computation is unchanged. `(eps, kappa)` is chosen
//! jointly with `(alpha, r)`: with `q = e^T Sigma^-1 e` and `ln det Sigma` of each held-out
//! track, the tail candidates cost a log-sum-exp per track,
//!
//! `ln p = -1/2 (D ln 2 pi + ln det Sigma) + ln((1 - eps) e^{-q/2} + eps kappa^{-D/2} e^{-q/(2 kappa)})`,
//!
//! over [`TAIL_WEIGHTS`] x [`TAIL_SCALES`] and `eps = 0` (no tail).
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

/// Tail weights `eps` tried by the selection (besides `eps = 0`).
pub const TAIL_WEIGHTS: [f64; 5] = [0.05, 0.1, 0.2, 0.3, 0.5];
/// Tail scales `kappa` tried by the selection.
pub const TAIL_SCALES: [f64; 4] = [2.0, 4.0, 8.0, 16.0];

/// The `(eps, kappa)` pairs of the selection: no tail first, then every weight and scale.
fn tail_grid() -> Vec<(f64, f64)> {
    let mut g = vec![(0.0, 1.0)];
    g.extend(
        TAIL_WEIGHTS
            .iter()
            .flat_map(|&e| TAIL_SCALES.iter().map(move |&k| (e, k))),
    );
    g
}

/// `ln((1 - eps) e^{-q/2} + eps kappa^{-d/2} e^{-q/(2 kappa)})`, the tail factor of a
/// contaminated normal's log density at squared Mahalanobis distance `q` in `d` dimensions.
pub fn tail_log_factor(q: f64, d: usize, eps: f64, kappa: f64) -> f64 {
    if eps <= 0.0 {
        return -0.5 * q;
    }
    let a = (1.0 - eps).ln() - 0.5 * q;
    let b = eps.ln() - 0.5 * d as f64 * kappa.ln() - 0.5 * q / kappa;
    let m = a.max(b);
    m + ((a - m).exp() + (b - m).exp()).ln()
}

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
    /// Tail weight `eps` (0: Gaussian components).
    pub tail_weight: f64,
    /// Tail scale `kappa` (1 without a tail).
    pub tail_scale: f64,
    /// Mean held-out log-likelihood per track, nats (NaN when some covariance was singular).
    pub cv_loglik: f64,
}

impl PartialEq for ShrinkageCandidate {
    fn eq(&self, other: &Self) -> bool {
        self.alpha.to_bits() == other.alpha.to_bits()
            && self.ridge.to_bits() == other.ridge.to_bits()
            && self.tail_weight.to_bits() == other.tail_weight.to_bits()
            && self.tail_scale.to_bits() == other.tail_scale.to_bits()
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
    /// The tail weight `eps` of every component (0: Gaussian components).
    pub tail_weight: f64,
    /// The tail scale `kappa` (1 without a tail).
    pub tail_scale: f64,
    /// Folds of the selection (0 when given).
    pub folds: usize,
    /// Every evaluated candidate, `alpha` ascending, then ridge ascending, then the tails (no
    /// tail first, then `eps` ascending, `kappa` ascending).
    pub candidates: Vec<ShrinkageCandidate>,
}

impl ShrinkageChoice {
    /// Given (not selected): weight 0 and the relative ridge `ridge`.
    pub fn none(ridge: f64) -> ShrinkageChoice {
        ShrinkageChoice {
            selected: false,
            alpha: 0.0,
            ridge,
            tail_weight: 0.0,
            tail_scale: 1.0,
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

/// `ln det Sigma` and the squared Mahalanobis distances `e_j^T Sigma^-1 e_j` of the columns of
/// `e` (residuals in the eigenbasis) under `Sigma = B + (1 - alpha) U U^T`, `B = diag(b)`;
/// `None` when some `b_j <= 0` or the capacitance matrix is not positive definite.
fn woodbury_quadratics(u: &DMatrix<f64>, e: &DMatrix<f64>, b: &[f64], alpha: f64) -> Option<(f64, Vec<f64>)> {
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
    Some((log_det, quad))
}

/// Held-out Gaussian log densities from [`woodbury_quadratics`].
#[cfg(test)]
fn woodbury_log_densities(u: &DMatrix<f64>, e: &DMatrix<f64>, b: &[f64], alpha: f64) -> Option<Vec<f64>> {
    let (log_det, quad) = woodbury_quadratics(u, e, b, alpha)?;
    let c = -0.5 * (u.nrows() as f64 * LN_2PI + log_det);
    Some(quad.into_iter().map(|q| c - 0.5 * q).collect())
}

/// Choose `(alpha, r)` and the tail `(eps, kappa)` (see the module documentation) for the
/// classes whose tracks are the columns of `classes[h]`, with data scales `scales[h]` (the ridge of class `h` is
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
    let fold_of = fold_assignment(classes, folds, seed);
    let tails = tail_grid();
    let n_pairs = alphas.len() * ridges.len() * tails.len();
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
                    let k0 = (ai * ridges.len() + ri) * tails.len();
                    if bad[k0..k0 + tails.len()].iter().all(|&b| b) {
                        continue;
                    }
                    let lam = r * scales[h];
                    let b: Vec<f64> = l.iter().map(|lj| alpha * lj + lam).collect();
                    let found = woodbury_quadratics(&u, &e, &b, alpha)
                        .filter(|(ld, q)| ld.is_finite() && q.iter().all(|v| v.is_finite()));
                    let Some((log_det, quad)) = found else {
                        bad[k0..k0 + tails.len()].iter_mut().for_each(|b| *b = true);
                        continue;
                    };
                    let c = -0.5 * (d as f64 * LN_2PI + log_det) * quad.len() as f64;
                    for (ti, &(eps, kappa)) in tails.iter().enumerate() {
                        let tail: f64 = quad.iter().map(|&q| tail_log_factor(q, d, eps, kappa)).sum();
                        sums[k0 + ti] += c + tail;
                    }
                }
            }
        }
    }
    let candidates = shrinkage_candidates(alphas, ridges, &tails, &sums, &bad, n_scored);
    Ok(best_shrinkage(candidates, ridges, folds))
}

/// The fold of every track, drawn per class: `fold_of[h][i]` for track `i` of class `h`.
fn fold_assignment(classes: &[DMatrix<f64>], folds: usize, seed: u64) -> Vec<Vec<usize>> {
    classes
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
        .collect()
}

/// Every `(alpha, ridge, eps, kappa)` of the grids (alpha, then ridge, then tail) with its mean
/// held-out log-likelihood per track, `sums[k] / n_scored` (NaN when a fold could not score it
/// or nothing was scored).
fn shrinkage_candidates(
    alphas: &[f64],
    ridges: &[f64],
    tails: &[(f64, f64)],
    sums: &[f64],
    bad: &[bool],
    n_scored: usize,
) -> Vec<ShrinkageCandidate> {
    alphas
        .iter()
        .flat_map(|&alpha| ridges.iter().map(move |&ridge| (alpha, ridge)))
        .flat_map(|(alpha, ridge)| tails.iter().map(move |&(eps, kappa)| (alpha, ridge, eps, kappa)))
        .enumerate()
        .map(|(k, (alpha, ridge, tail_weight, tail_scale))| ShrinkageCandidate {
            alpha,
            ridge,
            tail_weight,
            tail_scale,
            cv_loglik: if bad[k] || n_scored == 0 {
                f64::NAN
            } else {
                sums[k] / n_scored as f64
            },
        })
        .collect()
}

/// The choice with the best finite criterion among `candidates` (the first on ties); no
/// shrinkage, no tail and the largest ridge when none is finite.
fn best_shrinkage(candidates: Vec<ShrinkageCandidate>, ridges: &[f64], folds: usize) -> ShrinkageChoice {
    let best =
        candidates
            .iter()
            .filter(|c| c.cv_loglik.is_finite())
            .fold(None::<&ShrinkageCandidate>, |b, c| match b {
                Some(bc) if bc.cv_loglik >= c.cv_loglik => b,
                _ => Some(c),
            });
    let (alpha, ridge, tail_weight, tail_scale) = match best {
        Some(c) => (c.alpha, c.ridge, c.tail_weight, c.tail_scale),
        None => (0.0, ridges.iter().copied().fold(f64::NEG_INFINITY, f64::max), 0.0, 1.0),
    };
    ShrinkageChoice {
        selected: true,
        alpha,
        ridge,
        tail_weight,
        tail_scale,
        folds,
        candidates,
    }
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
        assert_eq!(choice.candidates.len(), ALPHAS.len() * 4 * tail_grid().len());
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
    fn tail_factor_is_the_contaminated_density() {
        let d = 7;
        for &(q, eps, kappa) in &[(0.5, 0.1, 4.0), (30.0, 0.3, 8.0), (3000.0, 0.05, 16.0), (2.0, 0.0, 4.0)] {
            let (q, eps, kappa): (f64, f64, f64) = (q, eps, kappa);
            let direct =
                ((1.0 - eps) * (-0.5 * q).exp() + eps * kappa.powf(-0.5 * d as f64) * (-0.5 * q / kappa).exp()).ln();
            let got = tail_log_factor(q, d, eps, kappa);
            if direct.is_finite() {
                assert!(
                    (got - direct).abs() < 1e-12 * direct.abs().max(1.0),
                    "{got} vs {direct}"
                );
            } else {
                // Far out the narrow part underflows; the broad part alone remains.
                let broad = eps.ln() - 0.5 * d as f64 * kappa.ln() - 0.5 * q / kappa;
                assert!((got - broad).abs() < 1e-9, "{got} vs {broad}");
            }
        }
    }

    /// Classes whose tracks share one deviation structure, each track's deviation scaled by
    /// `scale(i)` (a constant: Gaussian; a heavy-tailed draw: a scale mixture).
    fn scaled_classes(n: usize, d: usize, seed: u64, heavy: bool) -> Vec<DMatrix<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..3)
            .map(|c| {
                let mut x = DMatrix::zeros(d, n);
                for i in 0..n {
                    // One in four tracks is five times further out when heavy.
                    let s = if heavy && i % 4 == 0 { 5.0 } else { 1.0 };
                    for r in 0..d {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        x[(r, i)] = 3.0 * c as f64 + 0.1 * r as f64 + s * z;
                    }
                }
                x
            })
            .collect()
    }

    #[test]
    fn heavy_tails_are_selected_and_gaussian_data_keeps_none() {
        let ridges = [1e-3, 1e-2, 1e-1];
        let scales = vec![1.0; 3];
        let heavy = select_shrinkage(&scaled_classes(60, 8, 1, true), &scales, &ALPHAS, &ridges, 5, 0).unwrap();
        assert!(heavy.tail_weight > 0.0 && heavy.tail_scale > 1.0, "{heavy:?}");
        let no_tail = heavy
            .candidates
            .iter()
            .filter(|c| c.tail_weight == 0.0)
            .map(|c| c.cv_loglik)
            .fold(f64::NEG_INFINITY, f64::max);
        let best = heavy
            .candidates
            .iter()
            .map(|c| c.cv_loglik)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(best > no_tail + 0.5, "tail {best} vs none {no_tail}");
        let gauss = select_shrinkage(&scaled_classes(60, 8, 1, false), &scales, &ALPHAS, &ridges, 5, 0).unwrap();
        assert_eq!(gauss.tail_weight, 0.0, "{gauss:?}");
        assert_eq!(gauss.tail_scale, 1.0);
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
