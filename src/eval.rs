//! Evaluation metrics of the tracking experiment (paper section VI).
//!
//! * `DE(t) = |y_t - mu_{c*, t}|` with `c*` the highest-weight component of the final
//!   posterior, and `ADE` its mean over t.
//! * Weight KLD (eq. 15): `sum_k w*_k ln(w*_k / w_k)` between the weights of the ground-truth
//!   mixture (the model conditioned on the whole test trajectory) and a posterior's weights;
//!   both are floored at `1e-20` inside the logarithms so a zero weight gives a large finite value.
//! * Hershey-Olsen variational divergence (eq. 16) between two Gaussian mixtures, on the 2-D
//!   marginals of each time, averaged over time:
//!   `D_var(f || g) = sum_a pi_a ln( sum_a' pi_a' e^{-KL(f_a || f_a')} / sum_b w_b e^{-KL(f_a || g_b)} )`,
//!   with both sums taken in log space (no floor).
//! * Calibration (docs/DESIGN.md, "Calibration"): whether a true position lies in the
//!   nominal `level` region of a planar Gaussian, `(y - mu)^T S^{-1} (y - mu) <= chi2_2(level)
//!   = -2 ln(1 - level)` ([`in_gaussian_region`]), or in the highest-density region of a
//!   planar mixture, `{x : p(x) >= c}` with `c` the `1 - level` quantile of `p(X)` for
//!   `X ~ p` estimated from seeded samples ([`in_mixture_hpd`]).

use nalgebra::{Matrix2, Vector2};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

pub use crate::belief::gaussian::{chi2_2_quantile, log_sum_exp, mahalanobis2};
use crate::belief::gaussian::{Precision2, LN_2PI};
use crate::belief::MixtureView;
use crate::Point;

const LOG_FLOOR: f64 = 1e-20;

/// Index of the largest weight (the first on ties); `None` for an empty slice.
pub fn argmax(weights: &[f64]) -> Option<usize> {
    weights
        .iter()
        .enumerate()
        .fold(None, |best: Option<(usize, f64)>, (i, &w)| match best {
            Some((_, bw)) if bw >= w => best,
            _ => Some((i, w)),
        })
        .map(|(i, _)| i)
}

/// `DE(t)` for every t: distance between the true trajectory and the mean of component `c`.
pub fn displacement_errors<M: MixtureView + ?Sized>(view: &M, c: usize, truth: &[Point]) -> Vec<f64> {
    truth
        .iter()
        .enumerate()
        .map(|(t, y)| {
            let (mu, _) = view.marginal(c, t);
            ((y[0] - mu[0]).powi(2) + (y[1] - mu[1]).powi(2)).sqrt()
        })
        .collect()
}

/// Mean of a slice (NaN when empty).
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Weight KLD (eq. 15): `sum_k p_k [ln(p_k + 1e-20) - ln(q_k + 1e-20)]`.
pub fn weight_kld(truth: &[f64], posterior: &[f64]) -> f64 {
    truth
        .iter()
        .zip(posterior)
        .map(|(&p, &q)| p * ((p + LOG_FLOOR).ln() - (q + LOG_FLOOR).ln()))
        .sum()
}

/// KL divergence between two bivariate normals, `KL(N(m1, s1) || N(m2, s2))`.
pub fn kl_gauss2(m1: &Vector2<f64>, s1: &Matrix2<f64>, m2: &Vector2<f64>, s2: &Matrix2<f64>) -> f64 {
    let det1 = s1.determinant();
    let det2 = s2.determinant();
    let inv2 = s2.try_inverse().unwrap_or_else(|| Matrix2::identity() * 1e12);
    let d = m2 - m1;
    0.5 * ((inv2 * s1).trace() + (d.transpose() * inv2 * d)[(0, 0)] - 2.0 + (det2 / det1).ln())
}

/// A Gaussian mixture in the plane: weights, means and covariances.
pub type Mixture2 = (Vec<f64>, Vec<Vector2<f64>>, Vec<Matrix2<f64>>);

/// The 2-D marginal mixture of `view` at time `t`, keeping components of non-zero weight.
pub fn marginal_mixture<M: MixtureView + ?Sized>(view: &M, t: usize) -> Mixture2 {
    let mut out: Mixture2 = (vec![], vec![], vec![]);
    for c in 0..view.n_components() {
        let w = view.weight(c);
        if w > 0.0 {
            let (m, s) = view.marginal(c, t);
            out.0.push(w);
            out.1.push(m);
            out.2.push(s);
        }
    }
    out
}

/// Hershey-Olsen variational approximation of `KL(f || g)` between two planar mixtures.
pub fn variational_divergence(f: &Mixture2, g: &Mixture2) -> f64 {
    let (fw, fm, fs) = f;
    let (gw, gm, gs) = g;
    let fsum: f64 = fw.iter().sum();
    let gsum: f64 = gw.iter().sum();
    let mut total = 0.0;
    for a in 0..fw.len() {
        let num = log_sum_exp((0..fw.len()).map(|b| (fw[b] / fsum).ln() - kl_gauss2(&fm[a], &fs[a], &fm[b], &fs[b])));
        let den = log_sum_exp((0..gw.len()).map(|b| (gw[b] / gsum).ln() - kl_gauss2(&fm[a], &fs[a], &gm[b], &gs[b])));
        total += fw[a] / fsum * (num - den);
    }
    total
}

/// `D_var` between two trajectory mixtures, on per-time marginals, averaged over `0..T`.
pub fn trajectory_variational_divergence<F: MixtureView + ?Sized, G: MixtureView + ?Sized>(f: &F, g: &G) -> f64 {
    let t_len = f.t_len().min(g.t_len());
    let sum: f64 = (0..t_len)
        .map(|t| variational_divergence(&marginal_mixture(f, t), &marginal_mixture(g, t)))
        .sum();
    sum / t_len as f64
}

/// Whether `y` lies in the `level` ellipse of `N(mu, S)`.
pub fn in_gaussian_region(y: Point, mu: &Vector2<f64>, s: &Matrix2<f64>, level: f64) -> bool {
    mahalanobis2(y, mu, s) <= chi2_2_quantile(level)
}

/// `ln p(x)` of a planar mixture (weights need not be normalised).
pub fn mixture_log_density(mix: &Mixture2, x: Point) -> f64 {
    MixtureDensity::new(mix).log_density(x, &mut Vec::new())
}

/// A planar mixture prepared for many evaluations of its log density: the logarithms of the
/// weight shares and of the determinants once per component. Every value is the one of
/// [`mixture_log_density`] to the bit (the same operations in the same order:
/// `ln(w_i / sum w) - 1/2 (x - mu_i)^T S_i^{-1} (x - mu_i) - 1/2 ln det S_i - ln 2 pi`, then
/// log-sum-exp).
pub struct MixtureDensity<'a> {
    mix: &'a Mixture2,
    /// `ln(w_i / sum w)`.
    log_share: Vec<f64>,
    /// `1/2 ln det S_i`.
    half_log_det: Vec<f64>,
    /// The `S_i` parts of the Mahalanobis distances.
    precision: Vec<Precision2>,
}

impl<'a> MixtureDensity<'a> {
    /// Prepare `mix`.
    pub fn new(mix: &'a Mixture2) -> Self {
        let (w, _, s) = mix;
        let total: f64 = w.iter().sum();
        MixtureDensity {
            mix,
            log_share: w.iter().map(|wi| (wi / total).ln()).collect(),
            half_log_det: s.iter().map(|si| 0.5 * si.determinant().ln()).collect(),
            precision: s.iter().map(Precision2::new).collect(),
        }
    }

    /// `ln p(x)`; `terms` is scratch space (its content is replaced).
    #[inline]
    pub fn log_density(&self, x: Point, terms: &mut Vec<f64>) -> f64 {
        self.terms_into(x, terms);
        log_sum_exp(terms.iter().copied())
    }

    /// The log-sum-exp's terms `ln(w_i / sum w) - 1/2 d_i^2(x) - 1/2 ln det S_i - ln 2 pi` of
    /// `ln p(x)` written into `terms`, and their largest (NaN when one is NaN).
    #[inline]
    fn terms_into(&self, x: Point, terms: &mut Vec<f64>) -> f64 {
        let m = &self.mix.1;
        terms.resize(m.len(), 0.0);
        let (mut top, mut nan) = (f64::NEG_INFINITY, false);
        let parts = self
            .log_share
            .iter()
            .zip(&self.precision)
            .zip(&self.half_log_det)
            .zip(m);
        for (t, (((share, p), half), mu)) in terms.iter_mut().zip(parts) {
            let a = share - 0.5 * p.mahalanobis2(x, mu) - half - LN_2PI;
            nan |= a.is_nan();
            top = top.max(a);
            *t = a;
        }
        if nan {
            f64::NAN
        } else {
            top
        }
    }

    /// Whether `ln p(x) <= ly` (`ly` not NaN), as `log_density(x) <= ly` decides it, or None
    /// when `ln p(x)` is NaN. The log-sum-exp `m + ln S` of the terms (largest `m`, `S` a sum
    /// of `n` values in `[0, 1]`, one of them exactly 1) lies in `[m, m + ln n]` in floating
    /// point too, so the exponentials are evaluated only when `ly` falls in that interval
    /// (widened by `1e-9` for the rounding of `ln`).
    #[inline]
    fn at_most(&self, x: Point, ly: f64, terms: &mut Vec<f64>, ln_n: f64) -> Option<bool> {
        let top = self.terms_into(x, terms);
        if top.is_nan() {
            return None;
        }
        if !top.is_finite() || top > ly {
            return Some(top <= ly);
        }
        if top + (ln_n + 1e-9) <= ly {
            return Some(true);
        }
        let d = log_sum_exp(terms.iter().copied());
        if d.is_nan() {
            None
        } else {
            Some(d <= ly)
        }
    }
}

/// Draw one point of `mix` (`total` its weight sum, `chols` the factors of
/// [`mixture_factors`]): the component by inversion of one uniform, then two standard normals.
#[inline]
fn draw(mix: &Mixture2, total: f64, chols: &[[f64; 3]], rng: &mut ChaCha8Rng) -> Point {
    let (w, m, _) = mix;
    let u = rng.random::<f64>() * total;
    let mut acc = 0.0;
    let mut k = w.len() - 1;
    for (i, wi) in w.iter().enumerate() {
        acc += wi;
        if u < acc {
            k = i;
            break;
        }
    }
    let (a, b): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
    let l = chols[k];
    [m[k][0] + l[0] * a, m[k][1] + l[1] * a + l[2] * b]
}

/// Cholesky factors `[l00, l10, l11]` of the covariances of `mix` (pivots clamped at 0).
fn mixture_factors(mix: &Mixture2) -> Vec<[f64; 3]> {
    mix.2
        .iter()
        .map(|c| {
            let l00 = c[(0, 0)].max(0.0).sqrt();
            let l10 = if l00 > 0.0 { c[(1, 0)] / l00 } else { 0.0 };
            let l11 = (c[(1, 1)] - l10 * l10).max(0.0).sqrt();
            [l00, l10, l11]
        })
        .collect()
}

/// Position of the threshold sample of the `level` region among `samples` sorted densities.
fn quantile_index(level: f64, samples: usize) -> usize {
    let q = ((1.0 - level) * samples as f64).floor() as usize;
    q.min(samples.saturating_sub(1))
}

/// Whether `y` lies in the `level` highest-density region of the planar mixture `mix`: `y` is
/// inside when `p(y)` is at least the `1 - level` quantile of `p(X)` over `samples` draws
/// `X ~ mix` from `rng` (exactly the ellipse test for a single component).
pub fn in_mixture_hpd(y: Point, mix: &Mixture2, level: f64, samples: usize, rng: &mut ChaCha8Rng) -> bool {
    let (w, m, s) = mix;
    if w.len() == 1 {
        return in_gaussian_region(y, &m[0], &s[0], level);
    }
    let total: f64 = w.iter().sum();
    let chols = mixture_factors(mix);
    let density = MixtureDensity::new(mix);
    let mut terms = Vec::with_capacity(w.len());
    let mut dens: Vec<f64> = (0..samples)
        .map(|_| density.log_density(draw(mix, total, &chols, rng), &mut terms))
        .collect();
    dens.sort_by(f64::total_cmp);
    let threshold = dens[quantile_index(level, samples)];
    density.log_density(y, &mut terms) >= threshold
}

/// [`in_mixture_hpd`] with the same answer for the same state of `rng`, drawing only as many
/// samples as the answer needs (the rest of the draws cannot change it), so `rng` is left in
/// an unspecified state: for callers that seed a fresh generator per test.
///
/// With `ln p(y)` not NaN and `j` the threshold's position among the sorted sample densities,
/// `ln p(y) >= d_(j)` exactly when at least `j + 1` of the densities are `<= ln p(y)`: the
/// draws stop once `j + 1` are (inside) or once too few draws are left for that (outside).
/// A NaN density (which reorders the sorted samples) sends the test to [`in_mixture_hpd`]
/// from the generator's initial state.
pub fn in_mixture_hpd_early(y: Point, mix: &Mixture2, level: f64, samples: usize, rng: &mut ChaCha8Rng) -> bool {
    let (w, m, s) = mix;
    if w.len() == 1 {
        return in_gaussian_region(y, &m[0], &s[0], level);
    }
    if samples == 0 {
        return in_mixture_hpd(y, mix, level, samples, rng);
    }
    let start = rng.clone();
    let total: f64 = w.iter().sum();
    let chols = mixture_factors(mix);
    let density = MixtureDensity::new(mix);
    let mut terms = Vec::with_capacity(w.len());
    let ly = density.log_density(y, &mut terms);
    if ly.is_nan() {
        return false;
    }
    let need = quantile_index(level, samples) + 1;
    let ln_n = (w.len() as f64).ln();
    let mut below = 0usize;
    for n in 1..=samples {
        let Some(at_most) = density.at_most(draw(mix, total, &chols, rng), ly, &mut terms, ln_n) else {
            let mut again = start;
            return in_mixture_hpd(y, mix, level, samples, &mut again);
        };
        below += usize::from(at_most);
        if below >= need {
            return true;
        }
        if below + (samples - n) < need {
            return false;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn kl_and_variational_basics() {
        let m = Vector2::new(1.0, 2.0);
        let s = Matrix2::new(1.0, 0.2, 0.2, 0.5);
        assert_relative_eq!(kl_gauss2(&m, &s, &m, &s), 0.0, epsilon = 1e-12);
        let m2 = Vector2::new(2.0, 2.0);
        let s2 = Matrix2::identity();
        // Closed form in one direction checked against the definition's pieces.
        let inv: Matrix2<f64> = s2.try_inverse().unwrap();
        let d = m2 - m;
        let want = 0.5 * ((inv * s).trace() + d.dot(&(inv * d)) - 2.0 + (s2.determinant() / s.determinant()).ln());
        assert_relative_eq!(kl_gauss2(&m, &s, &m2, &s2), want);
        let f: Mixture2 = (vec![0.3, 0.7], vec![m, m2], vec![s, s2]);
        assert_relative_eq!(variational_divergence(&f, &f), 0.0, epsilon = 1e-12);
        // Moving one mixture away makes the divergence grow like the squared distance / 2.
        let far: Mixture2 = (vec![1.0], vec![m2 + Vector2::new(10.0, 0.0)], vec![s2]);
        let near: Mixture2 = (vec![1.0], vec![m2], vec![s2]);
        let g: Mixture2 = (vec![1.0], vec![m2 + Vector2::new(10.0, 0.0)], vec![s2]);
        assert_relative_eq!(variational_divergence(&near, &g), 50.0, epsilon = 1e-9);
        assert!(variational_divergence(&f, &far) > variational_divergence(&f, &near));
        assert_eq!(argmax(&[0.1, 0.5, 0.5]), Some(1));
        assert_eq!(argmax(&[]), None);
        assert_relative_eq!(weight_kld(&[0.5, 0.5], &[0.5, 0.5]), 0.0);
    }

    #[test]
    fn regions() {
        use rand::SeedableRng;
        assert_relative_eq!(chi2_2_quantile(0.95), 5.991_464_547_107_979, epsilon = 1e-12);
        let mu = Vector2::new(1.0, -1.0);
        let s = Matrix2::new(4.0, 1.0, 1.0, 2.0);
        let inv = s.try_inverse().unwrap();
        let y = [2.5, 0.3];
        let d = Vector2::new(y[0] - mu[0], y[1] - mu[1]);
        assert_relative_eq!(mahalanobis2(y, &mu, &s), d.dot(&(inv * d)), epsilon = 1e-12);
        // Two far-apart equal components: the HPD region is the union of the two ellipses.
        let mix: Mixture2 = (vec![0.5, 0.5], vec![mu, mu + Vector2::new(100.0, 0.0)], vec![s, s]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(in_mixture_hpd([101.0, -1.0], &mix, 0.95, 2000, &mut rng));
        assert!(!in_mixture_hpd([50.0, -1.0], &mix, 0.95, 2000, &mut rng));
        assert!(!in_mixture_hpd([1.0, 6.0], &mix, 0.95, 2000, &mut rng));
        assert!(in_mixture_hpd([1.0, 1.0], &mix, 0.95, 2000, &mut rng));
    }

    /// `ln p(x)` as first written: the terms computed in the log-sum-exp itself.
    fn mixture_log_density_oracle(mix: &Mixture2, x: Point) -> f64 {
        let (w, m, s) = mix;
        let total: f64 = w.iter().sum();
        log_sum_exp((0..w.len()).map(|i| {
            let det = s[i].determinant();
            (w[i] / total).ln() - 0.5 * mahalanobis2(x, &m[i], &s[i]) - 0.5 * det.ln() - LN_2PI
        }))
    }

    /// A random planar mixture of `k` components (some nearly singular when `thin`).
    fn random_mixture(rng: &mut ChaCha8Rng, k: usize, thin: bool) -> Mixture2 {
        let mut mix: Mixture2 = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..k {
            mix.0.push(rng.random_range(1e-6..1.0));
            mix.1
                .push(Vector2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)));
            let (a, d): (f64, f64) = (rng.random_range(0.01..3.0), rng.random_range(0.01..3.0));
            let r: f64 = if thin { 0.999_999 } else { rng.random_range(-0.9..0.9) };
            let b = r * (a * d).sqrt();
            mix.2.push(Matrix2::new(a, b, b, d));
        }
        mix
    }

    #[test]
    fn prepared_density_and_early_test_equal_the_full_ones() {
        use rand::SeedableRng;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut tested = 0;
        let mut inside = 0;
        for case in 0..300 {
            let k = 1 + case % 5;
            let mix = random_mixture(&mut rng, k, case % 7 == 0);
            let dens = MixtureDensity::new(&mix);
            let mut terms = Vec::new();
            for j in 0..20 {
                // Half the points near a component's mean, half anywhere.
                let c = mix.1[j % k];
                let y = if j % 2 == 0 {
                    [c[0] + rng.random_range(-2.0..2.0), c[1] + rng.random_range(-2.0..2.0)]
                } else {
                    [rng.random_range(-9.0..9.0), rng.random_range(-9.0..9.0)]
                };
                let (a, b) = (dens.log_density(y, &mut terms), mixture_log_density_oracle(&mix, y));
                assert_eq!(a.to_bits(), b.to_bits(), "density at {y:?}");
                assert_eq!(mixture_log_density(&mix, y).to_bits(), b.to_bits());
                let seed = rng.random::<u64>();
                let samples = [1, 2, 19, 20, 21, 200, 1000][case % 7];
                let level = [0.95, 0.5, 0.99, 0.0, 1.0][case % 5];
                let full = in_mixture_hpd(y, &mix, level, samples, &mut ChaCha8Rng::seed_from_u64(seed));
                let early = in_mixture_hpd_early(y, &mix, level, samples, &mut ChaCha8Rng::seed_from_u64(seed));
                assert_eq!(full, early, "case {case}, y {y:?}, {samples} samples, level {level}");
                tested += 1;
                inside += usize::from(full);
            }
            // A point on a sample itself: the threshold's own density, the tie case.
            let mut r = ChaCha8Rng::seed_from_u64(case as u64);
            let chols = mixture_factors(&mix);
            let total: f64 = mix.0.iter().sum();
            for _ in 0..50 {
                let x = draw(&mix, total, &chols, &mut r);
                let full = in_mixture_hpd(x, &mix, 0.95, 100, &mut ChaCha8Rng::seed_from_u64(case as u64));
                let early = in_mixture_hpd_early(x, &mix, 0.95, 100, &mut ChaCha8Rng::seed_from_u64(case as u64));
                assert_eq!(full, early, "case {case}, sample point {x:?}");
            }
        }
        assert!(
            inside > tested / 10 && inside < tested * 9 / 10,
            "{inside} of {tested} inside"
        );
        // The bounded comparison against thresholds at, next to and a bound's width away
        // from the density itself: the answer of the full log-sum-exp every time.
        for case in 0..200 {
            let k = 1 + case % 6;
            let mix = random_mixture(&mut rng, k, case % 5 == 0);
            let dens = MixtureDensity::new(&mix);
            let (mut terms, ln_n) = (Vec::new(), (k as f64).ln());
            let y = [rng.random_range(-9.0..9.0), rng.random_range(-9.0..9.0)];
            let d = dens.log_density(y, &mut terms);
            for ly in [
                d,
                d.next_up(),
                d.next_down(),
                d - ln_n,
                d - ln_n - 1e-9,
                d - 2.0 * ln_n,
                d + 1.0,
            ] {
                assert_eq!(
                    dens.at_most(y, ly, &mut terms, ln_n),
                    Some(d <= ly),
                    "case {case}, ly {ly}"
                );
            }
        }
        // A singular component (NaN densities) gives the full test's answer.
        let s0 = Matrix2::new(1.0, 1.0, 1.0, 1.0);
        let mix: Mixture2 = (
            vec![0.5, 0.5],
            vec![Vector2::zeros(), Vector2::new(1.0, 0.0)],
            vec![s0, s0],
        );
        for y in [[0.0, 0.0], [0.5, 0.5], [3.0, -1.0]] {
            let full = in_mixture_hpd(y, &mix, 0.95, 100, &mut ChaCha8Rng::seed_from_u64(1));
            let early = in_mixture_hpd_early(y, &mix, 0.95, 100, &mut ChaCha8Rng::seed_from_u64(1));
            assert_eq!(full, early, "singular mixture at {y:?}");
        }
    }
}
