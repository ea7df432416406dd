//! Metric information gain (the paper's baseline, eq. 14, in mutual-information form).
//!
//! `MIG(x, t) = sum_c w_c gamma_c(x, t) 1/2 ln det(I + R_c(x)^(-1) Sigma_c,t)`, the
//! detection-weighted mutual information between `y_t` and the measurement `z_t` under each
//! component, with `R_c(x) = (sigma0^2 + alpha |x - mu_c,t|) I`. It is >= 0.

use nalgebra::Matrix2;

/// `1/2 ln det(I + S / v)` for a 2x2 covariance `S` and scalar noise variance `v`:
/// `det(I + S / v) = 1 + tr(S) / v + det(S) / v^2`.
#[inline]
pub fn gaussian_mi(s: &Matrix2<f64>, v: f64) -> f64 {
    let tr = s[(0, 0)] + s[(1, 1)];
    let det = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    0.5 * (1.0 + tr / v + det / (v * v)).max(1.0).ln()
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
}
