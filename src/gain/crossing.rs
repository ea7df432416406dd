//! Probability that the pedestrian crosses a ray between two consecutive times (paper eq. 8).
//!
//! Under one Gaussian component, `(x_t, y_t, x_{t+1}, y_{t+1})` is jointly normal. Ray k is
//! the vertical segment `x = a`, `y0 <= y <= top`. A left-to-right crossing (`+k`) needs
//! `x_t < a <= x_{t+1}`; its probability is a bivariate normal rectangle:
//! `P(+k) = P(x_t < a) - P(x_t < a, x_{t+1} < a)` and `P(-k) = P(x_{t+1} < a) - P(x_t < a, x_{t+1} < a)`.
//! The crossing must also happen on the ray, above its origin: with `s` the fraction of the step
//! at which the means reach `x = a`, the height there `y_c = (1 - s) y_t + s y_{t+1}` is normal,
//! and `P(y0 <= y_c <= top)` multiplies both directions.

use nalgebra::{Matrix4, Vector4};

use super::bvn::{bvn_lower, norm_cdf};
use super::GainError;
use crate::scene::Ray;

/// Smallest standard deviation used (m); below it a coordinate is treated as known.
pub(crate) const SD_FLOOR: f64 = 1e-9;

/// Standard scores beyond which an event is treated as impossible: `Phi(-Z_NEGLIGIBLE) < 7.7e-24`.
pub const Z_NEGLIGIBLE: f64 = 10.0;

/// Probabilities of crossing `ray` rightwards (`+k`) and leftwards (`-k`) between t and t+1,
/// for a component with joint mean `m` and covariance `s` over `(x_t, y_t, x_{t+1}, y_{t+1})`.
///
/// Cheap bounds come before the bivariate normal: with `u = (a - mu_x,t) / sd_x,t` and
/// `v = (a - mu_x,t+1) / sd_x,t+1`, a crossing in either direction needs `x_t` and `x_{t+1}` on
/// opposite sides of `a`, so both probabilities are below `Phi(-Z_NEGLIGIBLE)` when `u` and
/// `v` are both beyond `±Z_NEGLIGIBLE` on the same side; likewise when the crossing height is
/// more than `Z_NEGLIGIBLE` standard deviations off the ray. Both are then returned as 0
/// (the full evaluation would give 0 up to rounding: `1 - Phi(10)` is far below the `1e-16`
/// resolution of the distribution functions near 1).
pub fn crossing_probs(m: &Vector4<f64>, s: &Matrix4<f64>, ray: &Ray) -> (f64, f64) {
    let a = ray.origin[0];
    let (s1, s2) = x_sds(s);
    let u = (a - m[0]) / s1;
    let v = (a - m[2]) / s2;
    if (u > Z_NEGLIGIBLE && v > Z_NEGLIGIBLE) || (u < -Z_NEGLIGIBLE && v < -Z_NEGLIGIBLE) {
        return (0.0, 0.0);
    }
    let (mean_y, sd_y) = crossing_height(m, s, a);
    let (lo, hi) = ((ray.origin[1] - mean_y) / sd_y, (ray.top - mean_y) / sd_y);
    if lo > Z_NEGLIGIBLE || hi < -Z_NEGLIGIBLE {
        return (0.0, 0.0);
    }
    let on_ray = (norm_cdf(hi) - norm_cdf(lo)).max(0.0);
    if on_ray <= 0.0 {
        return (0.0, 0.0);
    }
    let (right, left) = sides(s, (s1, s2), (u, v));
    (right * on_ray, left * on_ray)
}

/// Relative tolerance of the symmetry check of [`check_crossing_args`].
const SYMMETRY_TOL: f64 = 1e-9;

/// Check the arguments of [`crossing_probs`] given from outside the core: every entry of the
/// mean `m`, the covariance `s` and the ray finite (the ray's top may be `+inf`, not below
/// its origin); `s` symmetric (to a relative `1e-9`), with positive variances and positive
/// semi-definite (smallest eigenvalue at least `-1e-12` times the trace). The error names the
/// entry and its value.
pub fn check_crossing_args(m: &Vector4<f64>, s: &Matrix4<f64>, ray: &Ray) -> Result<(), GainError> {
    let bad = |field: String, value: f64, reason: &str| GainError::BadCrossingArgument {
        field,
        value,
        reason: reason.to_string(),
    };
    if let Some(i) = (0..4).find(|&i| !m[i].is_finite()) {
        return Err(bad(format!("mean[{i}]"), m[i], "not finite"));
    }
    for i in 0..4 {
        for j in 0..4 {
            if !s[(i, j)].is_finite() {
                return Err(bad(format!("cov[{i}][{j}]"), s[(i, j)], "not finite"));
            }
        }
    }
    for (field, v) in [("x", ray.origin[0]), ("y0", ray.origin[1])] {
        if !v.is_finite() {
            return Err(bad(field.into(), v, "not finite"));
        }
    }
    if ray.top.is_nan() || ray.top < ray.origin[1] {
        return Err(bad(
            "top".into(),
            ray.top,
            &format!("must be at least y0 = {}", ray.origin[1]),
        ));
    }
    for i in 0..4 {
        if s[(i, i)] <= 0.0 {
            return Err(bad(format!("cov[{i}][{i}]"), s[(i, i)], "a variance must be > 0"));
        }
    }
    for i in 0..4 {
        for j in i + 1..4 {
            let (a, b) = (s[(i, j)], s[(j, i)]);
            if (a - b).abs() > SYMMETRY_TOL * a.abs().max(b.abs()) {
                return Err(bad(
                    format!("cov[{i}][{j}]"),
                    a,
                    &format!("cov is not symmetric: cov[{j}][{i}] = {b}"),
                ));
            }
        }
    }
    let smallest = s.symmetric_eigenvalues().min();
    if smallest < -1e-12 * s.trace() {
        return Err(bad(
            "smallest eigenvalue of cov".into(),
            smallest,
            "cov is not positive semi-definite",
        ));
    }
    Ok(())
}

/// Standard deviations of `x_t` and `x_{t+1}`, floored at [`SD_FLOOR`].
pub(crate) fn x_sds(s: &Matrix4<f64>) -> (f64, f64) {
    (
        s[(0, 0)].max(0.0).sqrt().max(SD_FLOOR),
        s[(2, 2)].max(0.0).sqrt().max(SD_FLOOR),
    )
}

/// Mean and standard deviation of the crossing height `y_c = (1 - s) y_t + s y_{t+1}`, with
/// `s = (a - mu_x,t) / (mu_x,t+1 - mu_x,t)` clamped to `[0, 1]` (`s = 1/2` when the means do
/// not move in x).
fn crossing_height(m: &Vector4<f64>, s: &Matrix4<f64>, a: f64) -> (f64, f64) {
    let dx = m[2] - m[0];
    let frac = if dx.abs() > 1e-12 {
        ((a - m[0]) / dx).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let (w0, w1) = (1.0 - frac, frac);
    let mean_y = w0 * m[1] + w1 * m[3];
    let var_y = w0 * w0 * s[(1, 1)] + w1 * w1 * s[(3, 3)] + 2.0 * w0 * w1 * s[(1, 3)];
    (mean_y, var_y.max(0.0).sqrt().max(SD_FLOOR))
}

/// `(P(x_t < a <= x_{t+1}), P(x_{t+1} < a <= x_t))` from the standard deviations `(s1, s2)` of
/// `(x_t, x_{t+1})` and the standard scores `(u, v)` of `a`:
/// `P(+k) = Phi(u) - Phi2(u, v; rho)`, `P(-k) = Phi(v) - Phi2(u, v; rho)`.
fn sides(s: &Matrix4<f64>, (s1, s2): (f64, f64), (u, v): (f64, f64)) -> (f64, f64) {
    let rho = (s[(0, 2)] / (s1 * s2)).clamp(-1.0, 1.0);
    let both_left = bvn_lower(u, v, rho);
    let right = (norm_cdf(u) - both_left).max(0.0);
    let left = (norm_cdf(v) - both_left).max(0.0);
    (right, left)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// Monte-Carlo estimate with the same event definition, from samples of the joint.
    fn monte_carlo(m: &Vector4<f64>, s: &Matrix4<f64>, ray: &Ray, n: usize) -> (f64, f64) {
        let l = s.cholesky().unwrap().l();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut r, mut lft) = (0usize, 0usize);
        let a = ray.origin[0];
        let dx = m[2] - m[0];
        let frac = ((a - m[0]) / dx).clamp(0.0, 1.0);
        for _ in 0..n {
            let e = Vector4::from_fn(|_, _| StandardNormal.sample(&mut rng));
            let p = m + l * e;
            let y = (1.0 - frac) * p[1] + frac * p[3];
            if y < ray.origin[1] || y > ray.top {
                continue;
            }
            if p[0] < a && p[2] >= a {
                r += 1;
            } else if p[0] >= a && p[2] < a {
                lft += 1;
            }
        }
        (r as f64 / n as f64, lft as f64 / n as f64)
    }

    #[test]
    fn bad_arguments_are_refused_naming_the_entry() {
        let ray = Ray {
            obstacle: 1,
            origin: [0.0, 0.0],
            top: f64::INFINITY,
        };
        let m = Vector4::zeros();
        let eye = Matrix4::identity();
        assert!(check_crossing_args(&m, &eye, &ray).is_ok());
        let msg = |m: &Vector4<f64>, s: &Matrix4<f64>, r: &Ray| check_crossing_args(m, s, r).unwrap_err().to_string();
        assert_eq!(
            msg(&m, &Matrix4::zeros(), &ray),
            "cov[0][0] = 0: a variance must be > 0"
        );
        let mut neg = eye;
        neg[(2, 2)] = -1.0;
        assert_eq!(msg(&m, &neg, &ray), "cov[2][2] = -1: a variance must be > 0");
        let mut asym = eye;
        asym[(0, 2)] = 0.5;
        assert_eq!(
            msg(&m, &asym, &ray),
            "cov[0][2] = 0.5: cov is not symmetric: cov[2][0] = 0"
        );
        let mut indef = eye;
        for (i, j) in [(0, 2), (2, 0)] {
            indef[(i, j)] = 2.0;
        }
        assert!(msg(&m, &indef, &ray).starts_with("smallest eigenvalue of cov = -1"));
        let mut nan = eye;
        nan[(1, 3)] = f64::NAN;
        assert_eq!(msg(&m, &nan, &ray), "cov[1][3] = NaN: not finite");
        let mut mi = m;
        mi[3] = f64::INFINITY;
        assert_eq!(msg(&mi, &eye, &ray), "mean[3] = inf: not finite");
        let low = Ray { top: -1.0, ..ray };
        assert_eq!(msg(&m, &eye, &low), "top = -1: must be at least y0 = 0");
    }

    #[test]
    fn agrees_with_monte_carlo() {
        let ray = Ray {
            obstacle: 1,
            origin: [0.0, 0.0],
            top: 10.0,
        };
        let cases = [
            (Vector4::new(-0.5, 1.0, 0.6, 1.2), 0.3, 0.8),
            (Vector4::new(0.4, 0.3, -0.3, 0.2), 0.2, 0.5),
            (Vector4::new(-0.2, -0.5, 0.3, 0.1), 0.5, 0.9),
        ];
        for (m, sd, corr) in cases {
            let mut s = Matrix4::identity() * sd * sd;
            s[(0, 2)] = corr * sd * sd;
            s[(2, 0)] = corr * sd * sd;
            s[(1, 3)] = 0.5 * sd * sd;
            s[(3, 1)] = 0.5 * sd * sd;
            let (pr, pl) = crossing_probs(&m, &s, &ray);
            let n = 100_000;
            let (mr, ml) = monte_carlo(&m, &s, &ray, n);
            for (p, q) in [(pr, mr), (pl, ml)] {
                let se = (q * (1.0 - q) / n as f64).sqrt().max(1e-4);
                assert!((p - q).abs() <= 3.0 * se + 2e-3, "analytic {p} vs MC {q}");
            }
        }
    }

    /// The evaluation without the cheap bounds.
    fn unbounded(m: &Vector4<f64>, s: &Matrix4<f64>, ray: &Ray) -> (f64, f64) {
        let a = ray.origin[0];
        let (s1, s2) = x_sds(s);
        let (u, v) = ((a - m[0]) / s1, (a - m[2]) / s2);
        let (right, left) = sides(s, (s1, s2), (u, v));
        let (mean_y, sd_y) = crossing_height(m, s, a);
        let on_ray = (norm_cdf((ray.top - mean_y) / sd_y) - norm_cdf((ray.origin[1] - mean_y) / sd_y)).max(0.0);
        (right * on_ray, left * on_ray)
    }

    #[test]
    fn cheap_bounds_change_nothing_above_rounding() {
        let ray = Ray {
            obstacle: 1,
            origin: [0.0, 0.0],
            top: 10.0,
        };
        let mut skipped = 0;
        let mut s = Matrix4::identity() * 0.25;
        for (i, j, c) in [(0, 2, 0.24), (1, 3, 0.2), (0, 1, 0.05), (2, 3, 0.05)] {
            s[(i, j)] = c;
            s[(j, i)] = c;
        }
        for kx in -60..=60 {
            for ky in -30..=30 {
                let x0 = kx as f64 * 0.1;
                let y = ky as f64 * 0.2;
                for dx in [-0.9, -0.3, 0.0, 0.4, 1.0] {
                    let m = Vector4::new(x0, y, x0 + dx, y + 0.1);
                    let (a, b) = crossing_probs(&m, &s, &ray);
                    let (fa, fb) = unbounded(&m, &s, &ray);
                    assert!(
                        (a - fa).abs() <= 1e-15 && (b - fb).abs() <= 1e-15,
                        "{m:?}: {a} {b} vs {fa} {fb}"
                    );
                    if a == 0.0 && b == 0.0 && fa + fb > 0.0 {
                        skipped += 1;
                    }
                    if fa + fb > 1e-12 {
                        assert_eq!((a, b), (fa, fb), "{m:?}");
                    }
                }
            }
        }
        assert!(skipped > 0);
    }

    #[test]
    fn far_from_the_ray_is_zero() {
        let ray = Ray {
            obstacle: 1,
            origin: [0.0, 0.0],
            top: 10.0,
        };
        let s = Matrix4::identity() * 0.01;
        let (r, l) = crossing_probs(&Vector4::new(-5.0, 1.0, -4.0, 1.0), &s, &ray);
        assert_relative_eq!(r + l, 0.0, epsilon = 1e-12);
        // Crossing the line below the ray origin does not count.
        let (r, _) = crossing_probs(&Vector4::new(-0.5, -3.0, 0.5, -3.0), &s, &ray);
        assert!(r < 1e-12);
        let (r, _) = crossing_probs(&Vector4::new(-0.5, 3.0, 0.5, 3.0), &s, &ray);
        assert!(r > 0.99);
    }
}
