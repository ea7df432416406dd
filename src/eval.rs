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

use crate::gain::MixtureView;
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

/// `ln sum_i exp(v_i)`, computed stably (negative infinity for no terms).
pub fn log_sum_exp(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = v.clone().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.map(|x| (x - m).exp()).sum::<f64>().ln()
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

/// `chi2_2(level) = -2 ln(1 - level)`, the `level` quantile of the chi-square law with two
/// degrees of freedom (5.991 for 0.95).
pub fn chi2_2_quantile(level: f64) -> f64 {
    -2.0 * (1.0 - level).ln()
}

/// Squared Mahalanobis distance `(y - mu)^T S^{-1} (y - mu)` of a planar point (infinite when
/// `S` is singular).
pub fn mahalanobis2(y: Point, mu: &Vector2<f64>, s: &Matrix2<f64>) -> f64 {
    let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    if det.is_nan() || det <= 0.0 {
        return f64::INFINITY;
    }
    let (dx, dy) = (y[0] - mu[0], y[1] - mu[1]);
    (s[(1, 1)] * dx * dx - (s[(0, 1)] + s[(1, 0)]) * dx * dy + s[(0, 0)] * dy * dy) / det
}

/// Whether `y` lies in the `level` ellipse of `N(mu, S)`.
pub fn in_gaussian_region(y: Point, mu: &Vector2<f64>, s: &Matrix2<f64>, level: f64) -> bool {
    mahalanobis2(y, mu, s) <= chi2_2_quantile(level)
}

/// `ln p(x)` of a planar mixture (weights need not be normalised).
pub fn mixture_log_density(mix: &Mixture2, x: Point) -> f64 {
    let (w, m, s) = mix;
    let total: f64 = w.iter().sum();
    log_sum_exp((0..w.len()).map(|i| {
        let det = s[i].determinant();
        (w[i] / total).ln() - 0.5 * mahalanobis2(x, &m[i], &s[i]) - 0.5 * det.ln() - crate::belief::gaussian::LN_2PI
    }))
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
    let chols: Vec<[f64; 3]> = s
        .iter()
        .map(|c| {
            let l00 = c[(0, 0)].max(0.0).sqrt();
            let l10 = if l00 > 0.0 { c[(1, 0)] / l00 } else { 0.0 };
            let l11 = (c[(1, 1)] - l10 * l10).max(0.0).sqrt();
            [l00, l10, l11]
        })
        .collect();
    let mut dens: Vec<f64> = (0..samples)
        .map(|_| {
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
            let x = [m[k][0] + l[0] * a, m[k][1] + l[1] * a + l[2] * b];
            mixture_log_density(mix, x)
        })
        .collect();
    dens.sort_by(f64::total_cmp);
    let q = ((1.0 - level) * samples as f64).floor() as usize;
    let threshold = dens[q.min(samples.saturating_sub(1))];
    mixture_log_density(mix, y) >= threshold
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
}
