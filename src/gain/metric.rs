//! Metric information gain (the paper's baseline, eq. 14, in mutual-information form).
//!
//! `MIG(x, t) = sum_c w_c gamma_c(x, t) 1/2 ln det(I + R_c(x)^(-1) Sigma_c,t)`, the
//! detection-weighted mutual information between `y_t` and the measurement `z_t` under each
//! component, with `R_c(x) = (sigma0^2 + alpha |x - mu_c,t|) I`. It is >= 0. Beside it,
//! [`mse_reduction`], the trajectory term of the `trajectory` gain.

use nalgebra::Matrix2;

/// `1/2 ln det(I + S / v)` for a 2x2 covariance `S` and scalar noise variance `v`:
/// `det(I + S / v) = 1 + tr(S) / v + det(S) / v^2`.
#[inline]
pub fn gaussian_mi(s: &Matrix2<f64>, v: f64) -> f64 {
    let tr = s[(0, 0)] + s[(1, 1)];
    let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    0.5 * (1.0 + tr / v + det / (v * v)).max(1.0).ln()
}

/// `tr((S + v I)^-1 M)` for 2x2 symmetric `S`, `M` and scalar noise variance `v`: the
/// reduction of `sum_s tr Cov(y_s)` that a detection `z = y_t + e`, `e ~ N(0, v I)`, brings
/// when `S = Cov(y_t)` and `M = sum_s Cov(y_t, y_s) Cov(y_s, y_t)` (Gaussian conditioning:
/// `Cov(y_s | z) = Cov(y_s) - Cov(y_s, y_t) (S + v I)^-1 Cov(y_t, y_s)`). It is >= 0.
#[inline]
pub fn mse_reduction(s: &Matrix2<f64>, m: &Matrix2<f64>, v: f64) -> f64 {
    let (a, b, d) = (s[(0, 0)] + v, 0.5 * (s[(0, 1)] + s[(1, 0)]), s[(1, 1)] + v);
    let det = a * d - b * b;
    if det.is_nan() || det <= 0.0 {
        return 0.0;
    }
    let mb = 0.5 * (m[(0, 1)] + m[(1, 0)]);
    ((d * m[(0, 0)] - 2.0 * b * mb + a * m[(1, 1)]) / det).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn mi_matches_log_det() {
        let s = Matrix2::new(0.5, 0.1, 0.1, 0.3);
        let v = 0.02;
        let m = Matrix2::identity() + s / v;
        assert_relative_eq!(gaussian_mi(&s, v), 0.5 * m.determinant().ln(), epsilon = 1e-12);
        assert_relative_eq!(gaussian_mi(&Matrix2::zeros(), v), 0.0);
    }

    #[test]
    fn mse_reduction_is_the_trace_drop_of_gaussian_conditioning() {
        // Three times, joint covariance P (6 x 6); observe y_1 with noise v.
        let l = nalgebra::DMatrix::from_fn(6, 6, |i, j| if i >= j { 0.3 + 0.1 * (i + 2 * j) as f64 } else { 0.0 });
        let p = &l * l.transpose();
        let v = 0.05;
        let h = [2usize, 3];
        let s = Matrix2::new(p[(2, 2)], p[(2, 3)], p[(3, 2)], p[(3, 3)]);
        let mut m = Matrix2::zeros();
        for r in 0..2 {
            for c in 0..2 {
                m[(r, c)] = (0..6).map(|k| p[(h[r], k)] * p[(k, h[c])]).sum();
            }
        }
        let ph = p.columns(2, 2).into_owned();
        let inv = (s + Matrix2::identity() * v).try_inverse().unwrap();
        let inv_d = nalgebra::DMatrix::from_fn(2, 2, |r, c| inv[(r, c)]);
        let post = &p - &ph * inv_d * ph.transpose();
        assert_relative_eq!(mse_reduction(&s, &m, v), p.trace() - post.trace(), epsilon = 1e-12);
        assert_eq!(mse_reduction(&s, &Matrix2::zeros(), v), 0.0);
    }
}
