//! Model selection per class (docs/DESIGN.md, "Model selection"): the number of Gaussian
//! components `N_C` and the covariance ridge `lambda` of one class are chosen by K-fold
//! cross-validated held-out predictive log-likelihood of the class's tracks,
//!
//! `CV(N_C, lambda) = 1/n sum_f sum_{i in fold f} ln p(Y_i | theta_{-f}(N_C, lambda))`,
//!
//! with `theta_{-f}` the mixture fitted by EM on the other folds (seeded fold assignment), and
//! the one-standard-error rule: the smallest `N_C` whose best `CV` is within one paired
//! standard error of the overall best is taken (ties go to the simpler model).
//!
//! Calibration. The likelihood of whole tracks prefers small ridges, with which the per-time
//! predictions of a held-out track given its first point are too narrow (a 200-dimensional
//! covariance from about 100 tracks extrapolates its correlations). When one component is
//! chosen and the ridge is free, the ridge is therefore the one whose held-out coverage of the
//! nominal 95 % per-time ellipse given the track's first point (the initial detection of the
//! protocol), pooled over the folds and times `s >= 1`, is closest to 95 %
//! ([`Candidate::cv_coverage`]).
//!
//! Cost. All tracks of a class lie in the affine span of its `n` tracks, of dimension
//! `r <= min(n - 1, 2T)`. A mixture fitted by EM with covariances `S_c + lambda I` on points of
//! that span has its means in the span and `S_c` supported on it, so in an orthonormal basis
//! `P` of the span (from the eigenvectors of the class's Gram matrix) the `2T`-dimensional
//! density of any track of the class is exactly
//!
//! `ln N_{2T}(Y; mu, S + lambda I) = ln N_r(P^T (Y - m); P^T (mu - m), P^T S P + lambda I_r)
//!                                   - (2T - r) / 2 ln(2 pi lambda)`,
//!
//! so every fold-wise fit and evaluation runs in `r` dimensions (about 80 instead of 200 for a
//! class of 100 tracks at T = 100). `N_C = 1` is fitted in closed form once per fold and
//! evaluated at every ridge of the grid; `N_C` grows from 1 and stops at the first `N_C` whose
//! best `CV` is below the previous one's; for `N_C >= 2` EM runs once per fold at the ridge
//! chosen for `N_C = 1` (at most [`SelectionConfig::max_iter`] iterations), and the ridge
//! grid is then profiled at the converged responsibilities (means and weights do not depend on
//! the ridge; the covariance of ridge `lambda` is the M-step scatter plus `lambda I`).

use std::str::FromStr;

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::em::{fit_gmm, log_densities, weighted_log_prob, EmConfig};
use super::gaussian::LN_2PI;
use super::ModelError;
use crate::rng::mix64;

/// How many components a class gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ComponentCount {
    /// Chosen per class by cross-validation (the default).
    #[default]
    Auto,
    /// The paper's fixed count for the scene (ATC 3, THÖR 4, sim 1).
    Paper,
    /// This many components in every class.
    Fixed(usize),
}

impl FromStr for ComponentCount {
    type Err = ModelError;

    /// `"auto"`, `"paper"` or a positive integer.
    fn from_str(s: &str) -> Result<Self, ModelError> {
        match s {
            "auto" => Ok(ComponentCount::Auto),
            "paper" => Ok(ComponentCount::Paper),
            _ => match s.parse::<usize>() {
                Ok(k) if k >= 1 => Ok(ComponentCount::Fixed(k)),
                _ => Err(ModelError::InvalidConfig {
                    field: "n_components",
                    value: format!("{s:?}"),
                    reason: "must be a positive integer, \"auto\" or \"paper\"".into(),
                }),
            },
        }
    }
}

impl std::fmt::Display for ComponentCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ComponentCount::Auto => write!(f, "auto"),
            ComponentCount::Paper => write!(f, "paper"),
            ComponentCount::Fixed(k) => write!(f, "{k}"),
        }
    }
}

/// The covariance ridge of every class.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Ridge {
    /// Chosen per class by cross-validation from [`SelectionConfig::ridges`] (the default).
    #[default]
    Auto,
    /// This ridge (relative to the class's data scale when `reg_relative`).
    Fixed(f64),
}

impl std::fmt::Display for Ridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ridge::Auto => write!(f, "auto"),
            Ridge::Fixed(v) => write!(f, "{v:e}"),
        }
    }
}

/// Settings of the cross-validated selection.
#[derive(Debug, Clone, PartialEq)]
pub struct SelectionConfig {
    /// Largest `N_C` tried.
    pub max_components: usize,
    /// Number of folds `K` (fewer for a class with fewer tracks: leave-one-out).
    pub folds: usize,
    /// The ridge grid (relative to the data scale when `reg_relative`).
    pub ridges: Vec<f64>,
    /// `N_C` is only tried when the smallest training part of a fold has at least this many
    /// tracks per component.
    pub min_tracks_per_component: usize,
    /// EM iteration limit of the fold-wise fits.
    pub max_iter: usize,
}

impl Default for SelectionConfig {
    fn default() -> Self {
        SelectionConfig {
            max_components: 4,
            folds: 5,
            ridges: vec![1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1],
            min_tracks_per_component: 10,
            max_iter: 30,
        }
    }
}

impl SelectionConfig {
    /// Check every field.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |field: &'static str, value: String, reason: &str| {
            Err(ModelError::InvalidConfig {
                field,
                value,
                reason: reason.into(),
            })
        };
        if self.max_components == 0 {
            return bad("selection.max_components", "0".into(), "must be >= 1");
        }
        if self.folds < 2 {
            return bad("selection.folds", self.folds.to_string(), "must be >= 2");
        }
        if self.ridges.is_empty() {
            return bad("selection.ridges", "[]".into(), "needs at least one ridge");
        }
        if let Some(r) = self.ridges.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
            return bad("selection.ridges", r.to_string(), "every ridge must be finite and > 0");
        }
        if self.min_tracks_per_component == 0 {
            return bad("selection.min_tracks_per_component", "0".into(), "must be >= 1");
        }
        if self.max_iter == 0 {
            return bad("selection.max_iter", "0".into(), "must be >= 1");
        }
        Ok(())
    }
}

/// How a class's `N_C` and ridge were set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SelectionMethod {
    /// Both were given.
    Fixed,
    /// Chosen by cross-validation.
    CrossValidation,
    /// The class has too few tracks to cross-validate what was asked: one component (or the
    /// given count) and the largest ridge of the grid (or the given ridge).
    TooSmall,
}

impl SelectionMethod {
    /// `"fixed"`, `"cv"` or `"too_small"`.
    pub fn name(&self) -> &'static str {
        match self {
            SelectionMethod::Fixed => "fixed",
            SelectionMethod::CrossValidation => "cv",
            SelectionMethod::TooSmall => "too_small",
        }
    }
}

/// One evaluated `(N_C, ridge)` pair. Equality is bit-exact on the numbers, so a candidate
/// with a NaN score equals its saved and loaded copy.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Candidate {
    /// Components.
    pub n_components: usize,
    /// Ridge, as configured (relative when `reg_relative`).
    pub ridge: f64,
    /// Mean held-out log-likelihood per track, nats (NaN when a fold's fit failed).
    pub cv_loglik: f64,
    /// Held-out coverage of the nominal 95 % per-time region given the track's first point
    /// (`N_C = 1` candidates; NaN for the others).
    pub cv_coverage: f64,
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.n_components == other.n_components
            && self.ridge.to_bits() == other.ridge.to_bits()
            && self.cv_loglik.to_bits() == other.cv_loglik.to_bits()
            && self.cv_coverage.to_bits() == other.cv_coverage.to_bits()
    }
}

/// The selection of one class, stored with the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassSelection {
    /// How the values were set.
    pub method: SelectionMethod,
    /// The chosen `N_C`.
    pub n_components: usize,
    /// The chosen ridge, as configured (relative when `reg_relative`).
    pub ridge: f64,
    /// The ridge added to the covariance diagonals (m^2).
    pub ridge_abs: f64,
    /// Folds used (0 when nothing was cross-validated).
    pub folds: usize,
    /// Every evaluated candidate, `N_C` ascending then ridge ascending.
    pub candidates: Vec<Candidate>,
}

/// What to select for one class.
#[derive(Debug, Clone, Copy)]
pub struct ClassRequest<'a> {
    /// `Some(k)`: fixed `N_C`; `None`: choose.
    pub n_components: Option<usize>,
    /// `Some(r)`: fixed ridge (as configured); `None`: choose from the grid.
    pub ridge: Option<f64>,
    /// Multiplier from a configured ridge to the absolute ridge (the data scale, or 1).
    pub ridge_scale: f64,
    /// Selection settings.
    pub config: &'a SelectionConfig,
    /// EM tolerance.
    pub tol: f64,
    /// Seed of the fold assignment and of the fold-wise k-means++.
    pub seed: u64,
}

/// Nominal level of the calibration check of the ridge.
pub const COVERAGE_LEVEL: f64 = 0.95;

/// The entries of a one-component fit that the per-time prediction given the first point
/// needs: the mean, the covariance's first two rows (`S_{0s}`, 2 x 2 per time) and its
/// diagonal 2 x 2 blocks (`S_{ss}`), from the training tracks (columns of `xt` listed in
/// `train`), without the ridge.
struct FirstPointBlocks {
    mean: Vec<f64>,
    /// `[S_{s0}]` per time `s`: `(x_s, x_0), (x_s, y_0), (y_s, x_0), (y_s, y_0)`.
    cross: Vec<[f64; 4]>,
    /// `[S_{ss}]` per time: `xx, xy, yy`.
    diag: Vec<[f64; 3]>,
}

impl FirstPointBlocks {
    fn new(xt: &DMatrix<f64>, train: &[usize]) -> FirstPointBlocks {
        let d = xt.nrows();
        let t_len = d / 2;
        let n = train.len() as f64;
        let mut mean = vec![0.0; d];
        for &i in train {
            for (r, m) in mean.iter_mut().enumerate() {
                *m += xt[(r, i)] / n;
            }
        }
        let mut cross = vec![[0.0; 4]; t_len];
        let mut diag = vec![[0.0; 3]; t_len];
        for &i in train {
            let (x0, y0) = (xt[(0, i)] - mean[0], xt[(1, i)] - mean[1]);
            for s in 0..t_len {
                let (xs, ys) = (xt[(2 * s, i)] - mean[2 * s], xt[(2 * s + 1, i)] - mean[2 * s + 1]);
                let c = &mut cross[s];
                c[0] += xs * x0 / n;
                c[1] += xs * y0 / n;
                c[2] += ys * x0 / n;
                c[3] += ys * y0 / n;
                let g = &mut diag[s];
                g[0] += xs * xs / n;
                g[1] += xs * ys / n;
                g[2] += ys * ys / n;
            }
        }
        FirstPointBlocks { mean, cross, diag }
    }

    /// (inside, tested): for each track of `test` and time `s >= 1`, whether `y_s` lies in the
    /// 95 % ellipse of `N(y_s | y_0)` of the fit with ridge `lam`:
    /// mean `mu_s + S_{s0} A^{-1} (y_0 - mu_0)`, covariance `S_{ss} + lam I - S_{s0} A^{-1} S_{0s}`,
    /// `A = S_{00} + lam I`.
    fn coverage(&self, xt: &DMatrix<f64>, test: &[usize], lam: f64) -> (usize, usize) {
        let t_len = self.diag.len();
        let q = super::gaussian::chi2_2_quantile(COVERAGE_LEVEL);
        let g0 = self.diag[0];
        let (a, b, c) = (g0[0] + lam, g0[1], g0[2] + lam);
        let det = a * c - b * b;
        if det.is_nan() || det <= 0.0 {
            return (0, 0);
        }
        let inv = [c / det, -b / det, a / det]; // A^{-1}: xx, xy, yy
        let mut inside = 0;
        let mut tested = 0;
        for s in 1..t_len {
            let k = self.cross[s];
            // K = S_{s0} A^{-1} (2 x 2, row-major).
            let k00 = k[0] * inv[0] + k[1] * inv[1];
            let k01 = k[0] * inv[1] + k[1] * inv[2];
            let k10 = k[2] * inv[0] + k[3] * inv[1];
            let k11 = k[2] * inv[1] + k[3] * inv[2];
            let g = self.diag[s];
            let cxx = g[0] + lam - (k00 * k[0] + k01 * k[1]);
            let cxy = g[1] - (k00 * k[2] + k01 * k[3]);
            let cyy = g[2] + lam - (k10 * k[2] + k11 * k[3]);
            let cov = nalgebra::Matrix2::new(cxx, cxy, cxy, cyy);
            for &i in test {
                let (dx0, dy0) = (xt[(0, i)] - self.mean[0], xt[(1, i)] - self.mean[1]);
                let mu = nalgebra::Vector2::new(
                    self.mean[2 * s] + k00 * dx0 + k01 * dy0,
                    self.mean[2 * s + 1] + k10 * dx0 + k11 * dy0,
                );
                let y = [xt[(2 * s, i)], xt[(2 * s + 1, i)]];
                inside += usize::from(super::gaussian::mahalanobis2(y, &mu, &cov) <= q);
                tested += 1;
            }
        }
        (inside, tested)
    }
}

/// Coordinates of the centred tracks (columns of `xt`) in an orthonormal basis of their span:
/// `r x n` with `r <= min(n - 1, D)` (`xt` centred itself when `n > D`).
fn span_coordinates(xt: &DMatrix<f64>) -> DMatrix<f64> {
    let (d, n) = xt.shape();
    let mean = xt.column_mean();
    let mut xc = xt.clone();
    for mut col in xc.column_iter_mut() {
        col -= &mean;
    }
    if n > d {
        return xc;
    }
    let gram = xc.transpose() * &xc;
    let eig = SymmetricEigen::new(gram);
    let top = eig.eigenvalues.amax();
    let keep: Vec<usize> = (0..n).filter(|&i| eig.eigenvalues[i] > top * 1e-12).collect();
    // Z = Lambda^{1/2} A^T: row j is sqrt(e_j) times eigenvector j.
    DMatrix::from_fn(keep.len(), n, |j, i| {
        let e = eig.eigenvalues[keep[j]];
        e.sqrt() * eig.eigenvectors[(i, keep[j])]
    })
}

fn columns(z: &DMatrix<f64>, idx: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(z.nrows(), idx.len(), |r, c| z[(r, idx[c])])
}

/// Held-out log-likelihoods per track of one candidate, filled fold by fold.
struct Scores {
    n_components: usize,
    ridge: f64,
    per_track: Vec<f64>,
    /// Held-out (inside, tested) counts of the 95 % region given the first point.
    coverage: (usize, usize),
}

impl Scores {
    fn mean(&self) -> f64 {
        self.per_track.iter().sum::<f64>() / self.per_track.len() as f64
    }

    /// Held-out log densities `lp` of the tracks `test` plus `off` (NaN without `lp` or finite `off`).
    fn store(&mut self, test: &[usize], lp: Option<Vec<f64>>, off: f64) {
        match lp {
            Some(lp) if off.is_finite() => {
                for (&i, v) in test.iter().zip(lp) {
                    self.per_track[i] = v + off;
                }
            }
            _ => {
                for &i in test {
                    self.per_track[i] = f64::NAN;
                }
            }
        }
    }
}

/// Select `N_C` and the ridge for the class whose tracks are the columns of `xt` (`2T x n`).
pub fn select_class(xt: &DMatrix<f64>, req: &ClassRequest<'_>) -> Result<ClassSelection, ModelError> {
    let cfg = req.config;
    let n = xt.ncols();
    let largest = cfg.ridges.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if let Some(r) = req.ridge.filter(|r| !(r * req.ridge_scale).is_finite()) {
        // reg_covar is relative to the data's scale: name the value given, not the product.
        return Err(ModelError::InvalidConfig {
            field: "reg_covar",
            value: format!("{r:e}"),
            reason: format!(
                "too large: it is relative to the data's variance ({:e}), and the product overflows",
                req.ridge_scale
            ),
        });
    }
    if let (Some(k), Some(r)) = (req.n_components, req.ridge) {
        return Ok(unselected(req, SelectionMethod::Fixed, k, r));
    }
    let folds = cfg.folds.min(n);
    let n_train_min = n - n.div_ceil(folds.max(1));
    if folds < 2 || req.n_components.is_some_and(|k| n_train_min < k) {
        let (k, r) = (req.n_components.unwrap_or(1), req.ridge.unwrap_or(largest));
        return Ok(unselected(req, SelectionMethod::TooSmall, k, r));
    }
    let ridges: Vec<f64> = match req.ridge {
        Some(r) => vec![r],
        None => cfg.ridges.clone(),
    };
    let ks: Vec<usize> = match req.n_components {
        Some(k) => vec![k],
        None => (1..=cfg.max_components)
            .filter(|&k| k == 1 || n_train_min >= cfg.min_tracks_per_component * k)
            .collect(),
    };
    let all = CrossValidation::new(xt, req, folds, ridges).search(&ks, largest);
    Ok(choose(req, &all, n, folds, largest))
}

/// `k` components and ridge `r` set by `method` without cross-validation.
fn unselected(req: &ClassRequest<'_>, method: SelectionMethod, k: usize, r: f64) -> ClassSelection {
    ClassSelection {
        method,
        n_components: k,
        ridge: r,
        ridge_abs: r * req.ridge_scale,
        folds: 0,
        candidates: Vec::new(),
    }
}

/// K-fold cross-validation of a class: tracks in span coordinates `z`, seeded folds, ridges.
struct CrossValidation<'a> {
    xt: &'a DMatrix<f64>,
    req: &'a ClassRequest<'a>,
    z: DMatrix<f64>,
    folds: usize,
    fold_of: Vec<usize>,
    ridges: Vec<f64>,
}

impl<'a> CrossValidation<'a> {
    fn new(xt: &'a DMatrix<f64>, req: &'a ClassRequest<'a>, folds: usize, ridges: Vec<f64>) -> Self {
        let n = xt.ncols();
        let z = span_coordinates(xt);
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix64(req.seed)));
        let mut fold_of = vec![0; n];
        for (pos, &i) in order.iter().enumerate() {
            fold_of[i] = pos % folds;
        }
        CrossValidation {
            xt,
            req,
            z,
            folds,
            fold_of,
            ridges,
        }
    }

    /// Density of the (D - r) directions outside the span, per track, for ridge `lam` (m^2).
    fn outside(&self, lam: f64) -> f64 {
        let (d, r_dim) = (self.xt.nrows(), self.z.nrows());
        if r_dim == d {
            0.0
        } else if lam > 0.0 {
            -0.5 * (d - r_dim) as f64 * (LN_2PI + lam.ln())
        } else {
            f64::NEG_INFINITY
        }
    }

    /// (train, test) tracks of fold `f`.
    fn split(&self, f: usize) -> (Vec<usize>, Vec<usize>) {
        (0..self.fold_of.len()).partition(|&i| self.fold_of[i] != f)
    }

    /// Empty scores of `k` components at every ridge of the grid.
    fn new_scores(&self, k: usize) -> Vec<Scores> {
        self.ridges
            .iter()
            .map(|&ridge| Scores {
                n_components: k,
                ridge,
                per_track: vec![f64::NAN; self.fold_of.len()],
                coverage: (0, 0),
            })
            .collect()
    }

    /// The scores of every `N_C` of `ks` in turn, stopping after the first whose best score
    /// is below the previous one's (the forward search).
    fn search(&self, ks: &[usize], largest: f64) -> Vec<Vec<Scores>> {
        let mut one = self.one_component();
        let base_ridge = best_of(&one).map_or(largest, |j| one[j].ridge);
        let mut all: Vec<Vec<Scores>> = Vec::new();
        for &k in ks {
            if k == 1 {
                all.push(std::mem::take(&mut one));
                continue;
            }
            // EM at the ridge chosen for N_C = 1 (or the fixed ridge), then the grid profiled.
            let em_ridge = self.req.ridge.unwrap_or(base_ridge);
            let list = self.em_components(k, em_ridge * self.req.ridge_scale);
            // Forward search: stop at the first N_C whose best score is below the previous one's.
            let score = |l: &[Scores]| best_of(l).map_or(f64::NEG_INFINITY, |j| l[j].mean());
            let worse = all.last().is_some_and(|prev| score(&list) < score(prev));
            all.push(list);
            if worse {
                break;
            }
        }
        all
    }

    /// `N_C = 1` in closed form, every ridge: held-out scores and first-point coverage.
    fn one_component(&self) -> Vec<Scores> {
        let req = self.req;
        let mut one = self.new_scores(1);
        for f in 0..self.folds {
            let (train, test) = self.split(f);
            let zt = columns(&self.z, &train);
            let zh = columns(&self.z, &test);
            let mean: DVector<f64> = zt.column_mean();
            let mut c = zt.clone();
            for mut col in c.column_iter_mut() {
                col -= &mean;
            }
            let scatter = (&c * c.transpose()) / train.len() as f64;
            let given_first = FirstPointBlocks::new(self.xt, &train);
            for s in one.iter_mut() {
                let lam = s.ridge * req.ridge_scale;
                let (inside, tested) = given_first.coverage(self.xt, &test, lam);
                s.coverage.0 += inside;
                s.coverage.1 += tested;
            }
            for s in one.iter_mut() {
                let lam = s.ridge * req.ridge_scale;
                let mut cov = scatter.clone();
                for j in 0..self.z.nrows() {
                    cov[(j, j)] += lam;
                }
                let off = self.outside(lam);
                s.store(&test, log_densities(&zh, &mean, &cov), off);
            }
        }
        one
    }

    /// `N_C = k` by EM once per fold at the absolute ridge `em_lam`, the ridge grid profiled
    /// at the converged responsibilities.
    fn em_components(&self, k: usize, em_lam: f64) -> Vec<Scores> {
        let req = self.req;
        let mut list = self.new_scores(k);
        for f in 0..self.folds {
            let (train, test) = self.split(f);
            let zt = columns(&self.z, &train);
            let zh = columns(&self.z, &test);
            let em = EmConfig {
                n_components: k,
                ridge: em_lam,
                tol: req.tol,
                max_iter: req.config.max_iter,
            };
            let mut rng = ChaCha8Rng::seed_from_u64(mix64(req.seed ^ mix64(((f as u64) << 16) | k as u64)));
            let fit = fit_gmm(&zt, &em, &mut rng, "fold");
            for s in list.iter_mut() {
                let lam = s.ridge * req.ridge_scale;
                let off = self.outside(lam);
                let lp = fit.as_ref().ok().and_then(|fit| {
                    let mut p = fit.params.clone();
                    for cov in &mut p.covariances {
                        for j in 0..self.z.nrows() {
                            cov[(j, j)] += lam - em_lam;
                        }
                    }
                    weighted_log_prob(&zh, &p).map(|(norm, _)| norm)
                });
                s.store(&test, lp, off);
            }
        }
        list
    }
}

/// The index of the best finite mean score of `list` (the first on ties).
fn best_of(list: &[Scores]) -> Option<usize> {
    (0..list.len())
        .filter(|&j| list[j].mean().is_finite())
        .fold(None, |b: Option<usize>, j| match b {
            Some(bj) if list[bj].mean() >= list[j].mean() => b,
            _ => Some(j),
        })
}

/// Every evaluated candidate of `all`, `N_C` ascending then ridge ascending.
fn candidates_of(all: &[Vec<Scores>]) -> Vec<Candidate> {
    all.iter()
        .flatten()
        .map(|s| Candidate {
            n_components: s.n_components,
            ridge: s.ridge,
            cv_loglik: s.mean(),
            cv_coverage: if s.coverage.1 > 0 {
                s.coverage.0 as f64 / s.coverage.1 as f64
            } else {
                f64::NAN
            },
        })
        .collect()
}

/// The choice among the scores `all` of `n` tracks in `folds` folds: the best candidate, then
/// the one-standard-error rule over `N_C`, then the coverage calibration of the ridge.
fn choose(req: &ClassRequest<'_>, all: &[Vec<Scores>], n: usize, folds: usize, largest: f64) -> ClassSelection {
    let bests: Vec<Option<usize>> = all.iter().map(|l| best_of(l)).collect();
    let overall = (0..all.len()).filter_map(|g| bests[g].map(|j| (g, j))).fold(
        None,
        |b: Option<(usize, usize)>, (g, j)| match b {
            Some((bg, bj)) if all[bg][bj].mean() >= all[g][j].mean() => b,
            _ => Some((g, j)),
        },
    );
    let candidates = candidates_of(all);
    let Some((bg, bj)) = overall else {
        // No candidate could be evaluated (every fold fit failed).
        let (k, r) = (req.n_components.unwrap_or(1), req.ridge.unwrap_or(largest));
        let mut sel = unselected(req, SelectionMethod::TooSmall, k, r);
        sel.candidates = candidates;
        sel.folds = folds;
        return sel;
    };
    let mut chosen = one_standard_error(all, &bests, (bg, bj), n);
    // Calibration: with one component and the ridge to choose, the ridge whose held-out
    // coverage of the 95 % region given the first point is closest to 95 % (ties: smaller).
    if all[chosen.0][chosen.1].n_components == 1 && req.ridge.is_none() {
        if let Some(j) = calibrated(&all[chosen.0]) {
            chosen.1 = j;
        }
    }
    let s = &all[chosen.0][chosen.1];
    ClassSelection {
        method: SelectionMethod::CrossValidation,
        n_components: s.n_components,
        ridge: s.ridge,
        ridge_abs: s.ridge * req.ridge_scale,
        folds,
        candidates,
    }
}

/// The one-standard-error rule: the best candidate of the smallest `N_C` (index `g` of `all`,
/// its best `bests[g]`) whose paired mean difference to the overall `best` over the `n` tracks
/// is within one standard error; `best` itself when none is.
fn one_standard_error(all: &[Vec<Scores>], bests: &[Option<usize>], best: (usize, usize), n: usize) -> (usize, usize) {
    let (bg, bj) = best;
    for g in 0..bg {
        let Some(j) = bests[g] else { continue };
        let diff: Vec<f64> = all[bg][bj]
            .per_track
            .iter()
            .zip(&all[g][j].per_track)
            .map(|(a, b)| a - b)
            .collect();
        let m = diff.iter().sum::<f64>() / n as f64;
        let var = diff.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1).max(1) as f64;
        if m <= (var / n as f64).sqrt() {
            return (g, j);
        }
    }
    (bg, bj)
}

/// The ridge of `list` (finite score, some test) with coverage closest to [`COVERAGE_LEVEL`].
fn calibrated(list: &[Scores]) -> Option<usize> {
    let gap = |s: &Scores| {
        if s.coverage.1 == 0 || !s.mean().is_finite() {
            f64::INFINITY
        } else {
            (s.coverage.0 as f64 / s.coverage.1 as f64 - COVERAGE_LEVEL).abs()
        }
    };
    (0..list.len())
        .filter(|&j| gap(&list[j]).is_finite())
        .fold(None, |b: Option<usize>, j| match b {
            Some(bj) if gap(&list[bj]) <= gap(&list[j]) => b,
            _ => Some(j),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, StandardNormal};

    /// `n` points in `d` dimensions from `centres.len()` well-separated isotropic clusters.
    fn clusters(n: usize, d: usize, centres: &[f64], seed: u64) -> DMatrix<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        DMatrix::from_fn(d, n, |i, j| {
            let c = centres[j % centres.len()];
            let z: f64 = StandardNormal.sample(&mut rng);
            c * (1.0 + 0.2 * i as f64) + z
        })
    }

    fn request(cfg: &SelectionConfig) -> ClassRequest<'_> {
        ClassRequest {
            n_components: None,
            ridge: None,
            ridge_scale: 1.0,
            config: cfg,
            tol: 1e-3,
            seed: 11,
        }
    }

    #[test]
    fn picks_the_true_number_of_clusters() {
        let cfg = SelectionConfig::default();
        let one = select_class(&clusters(240, 6, &[0.0], 1), &request(&cfg)).unwrap();
        assert_eq!(one.method, SelectionMethod::CrossValidation);
        assert_eq!(one.n_components, 1, "{one:?}");
        // One Gaussian: the held-out coverage of the 95 % region given the first point is
        // about 95 % (2 later times x 240 tracks), and the chosen ridge is the closest one.
        let chosen = one
            .candidates
            .iter()
            .find(|c| c.n_components == 1 && c.ridge == one.ridge)
            .unwrap();
        assert!((chosen.cv_coverage - 0.95).abs() < 0.04, "{chosen:?}");
        for c in one.candidates.iter().filter(|c| c.n_components == 1) {
            assert!((c.cv_coverage - 0.95).abs() >= (chosen.cv_coverage - 0.95).abs());
        }
        assert!(one
            .candidates
            .iter()
            .filter(|c| c.n_components > 1)
            .all(|c| c.cv_coverage.is_nan()));
        let three = select_class(&clusters(240, 6, &[-12.0, 0.0, 12.0], 2), &request(&cfg)).unwrap();
        assert_eq!(three.n_components, 3, "{three:?}");
        assert_eq!(three.candidates.len(), 4 * cfg.ridges.len());
        // The forward search stops at N_C = 2 for one cluster (its score is below N_C = 1's).
        assert_eq!(one.candidates.len(), 2 * cfg.ridges.len());
        // Deterministic for a seed.
        let again = select_class(&clusters(240, 6, &[-12.0, 0.0, 12.0], 2), &request(&cfg)).unwrap();
        assert_eq!(three, again);
    }

    #[test]
    fn span_coordinates_keep_distances() {
        // 5 tracks in 12 dimensions: 4-dimensional span, pairwise distances preserved.
        let x = clusters(5, 12, &[0.0, 3.0], 4);
        let z = span_coordinates(&x);
        assert_eq!(z.shape(), (4, 5));
        for a in 0..5 {
            for b in 0..5 {
                let dx = (x.column(a) - x.column(b)).norm();
                let dz = (z.column(a) - z.column(b)).norm();
                assert!((dx - dz).abs() < 1e-9 * (1.0 + dx), "{dx} vs {dz}");
            }
        }
    }

    #[test]
    fn small_classes_and_fixed_values() {
        let cfg = SelectionConfig::default();
        let x = clusters(1, 4, &[0.0], 5);
        let s = select_class(&x, &request(&cfg)).unwrap();
        assert_eq!(
            (s.method, s.n_components, s.ridge),
            (SelectionMethod::TooSmall, 1, 1e-1)
        );
        // 30 tracks: 24 per training part, N_C = 2 needs 20, N_C = 3 needs 30.
        let x = clusters(30, 4, &[0.0], 6);
        let s = select_class(&x, &request(&cfg)).unwrap();
        let ks: Vec<usize> = s.candidates.iter().map(|c| c.n_components).collect();
        assert_eq!(*ks.iter().max().unwrap(), 2);
        let mut fixed = request(&cfg);
        fixed.n_components = Some(2);
        fixed.ridge = Some(1e-3);
        let s = select_class(&x, &fixed).unwrap();
        assert_eq!(
            (s.method, s.n_components, s.ridge, s.folds),
            (SelectionMethod::Fixed, 2, 1e-3, 0)
        );
        assert!("autox"
            .parse::<ComponentCount>()
            .unwrap_err()
            .to_string()
            .contains("n_components"));
        assert!("0".parse::<ComponentCount>().is_err());
        assert_eq!("3".parse::<ComponentCount>().unwrap(), ComponentCount::Fixed(3));
    }
}
