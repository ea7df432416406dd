//! The bivariate normal distribution function, by Genz's method (Drezner-Wesolowsky with
//! Gauss-Legendre quadrature, accurate to about 1e-15).
//!
//! `bvn_upper(h, k, r) = P(X > h, Y > k)` for standard normal `X, Y` with correlation `r`.
//!
//! ## References
//! A. Genz, "Numerical computation of rectangular bivariate and trivariate normal and t
//! probabilities", Statistics and Computing 14 (2004) 251-260.

use std::f64::consts::PI;
use std::sync::OnceLock;

use statrs::function::erf::erfc;

/// Standard normal distribution function `Phi(x)`.
#[inline]
pub fn norm_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// Gauss-Legendre nodes and weights on [-1, 1], positive half (n even), by Newton's method on
/// the Legendre polynomial.
fn gauss_legendre_half(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n / 2);
    for i in 0..n / 2 {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

fn table(n: usize) -> &'static [(f64, f64)] {
    static T6: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    static T12: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    static T20: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    match n {
        6 => T6.get_or_init(|| gauss_legendre_half(6)),
        12 => T12.get_or_init(|| gauss_legendre_half(12)),
        _ => T20.get_or_init(|| gauss_legendre_half(20)),
    }
}

/// `P(X > h, Y > k)` for a standard bivariate normal with correlation `r` in [-1, 1].
pub fn bvn_upper(h: f64, k: f64, r: f64) -> f64 {
    let r = r.clamp(-1.0, 1.0);
    let ar = r.abs();
    let gl = table(if ar < 0.3 {
        6
    } else if ar < 0.75 {
        12
    } else {
        20
    });
    let mut hk = h * k;
    let mut bvn = 0.0;
    if ar < 0.925 {
        let hs = (h * h + k * k) / 2.0;
        let asr = r.asin();
        for &(x, w) in gl {
            for s in [-1.0, 1.0] {
                let sn = (asr * (s * x + 1.0) / 2.0).sin();
                bvn += w * ((sn * hk - hs) / (1.0 - sn * sn)).exp();
            }
        }
        // The table's weights integrate over [-1, 1]; the sum covers both halves.
        bvn = bvn * asr / (4.0 * PI) + norm_cdf(-h) * norm_cdf(-k);
    } else {
        let mut k = k;
        if r < 0.0 {
            k = -k;
            hk = -hk;
        }
        if ar < 1.0 {
            let as_ = (1.0 - r) * (1.0 + r);
            let mut a = as_.sqrt();
            let bs = (h - k) * (h - k);
            let c = (4.0 - hk) / 8.0;
            let d = (12.0 - hk) / 16.0;
            let asr = -(bs / as_ + hk) / 2.0;
            if asr > -100.0 {
                bvn = a * asr.exp() * (1.0 - c * (bs - as_) * (1.0 - d * bs / 5.0) / 3.0 + c * d * as_ * as_ / 5.0);
            }
            if -hk < 100.0 {
                let b = bs.sqrt();
                bvn -= (-hk / 2.0).exp()
                    * (2.0 * PI).sqrt()
                    * norm_cdf(-b / a)
                    * b
                    * (1.0 - c * bs * (1.0 - d * bs / 5.0) / 3.0);
            }
            a /= 2.0;
            for &(x, w) in gl {
                for s in [-1.0, 1.0] {
                    let xs = (a * (s * x + 1.0)).powi(2);
                    let rs = (1.0 - xs).sqrt();
                    let asr = -(bs / xs + hk) / 2.0;
                    if asr > -100.0 {
                        bvn += a
                            * w
                            * asr.exp()
                            * ((-hk * (1.0 - rs) / (2.0 * (1.0 + rs))).exp() / rs - (1.0 + c * xs * (1.0 + d * xs)));
                    }
                }
            }
            bvn = -bvn / (2.0 * PI);
        }
        if r > 0.0 {
            bvn += norm_cdf(-h.max(k));
        } else {
            bvn = -bvn;
            if k > h {
                bvn += norm_cdf(k) - norm_cdf(h);
            }
        }
    }
    bvn.clamp(0.0, 1.0)
}

/// `P(X <= a, Y <= b)` for a standard bivariate normal with correlation `r`.
#[inline]
pub fn bvn_lower(a: f64, b: f64, r: f64) -> f64 {
    bvn_upper(-a, -b, r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn legendre_weights_sum_to_two() {
        for n in [6, 12, 20] {
            let s: f64 = table(n).iter().map(|&(_, w)| 2.0 * w).sum();
            assert_relative_eq!(s, 2.0, epsilon = 1e-13);
        }
    }

    #[test]
    fn special_cases() {
        for &(h, k) in &[(0.0, 0.0), (0.5, -1.0), (-2.0, 1.3), (1.5, 1.5)] {
            // r = 0: independence.
            assert_relative_eq!(bvn_upper(h, k, 0.0), norm_cdf(-h) * norm_cdf(-k), epsilon = 1e-15);
            // r = 1: X = Y.
            assert_relative_eq!(bvn_upper(h, k, 1.0), norm_cdf(-f64::max(h, k)), epsilon = 1e-15);
            // r = -1: X = -Y.
            assert_relative_eq!(
                bvn_upper(h, k, -1.0),
                (norm_cdf(-h) - norm_cdf(k)).max(0.0),
                epsilon = 1e-15
            );
        }
        // P(X > 0, Y > 0) = 1/4 + asin(r) / (2 pi).
        for r in [-0.99, -0.95, -0.5, -0.1, 0.2, 0.6, 0.8, 0.93, 0.999] {
            assert_relative_eq!(
                bvn_upper(0.0, 0.0, r),
                0.25 + f64::asin(r) / (2.0 * PI),
                epsilon = 1e-14
            );
        }
    }

    #[test]
    fn symmetric_and_consistent() {
        for &(h, k, r) in &[(0.3, -0.7, 0.5), (-1.0, 2.0, -0.95), (1.2, 0.1, 0.97)] {
            assert_relative_eq!(bvn_upper(h, k, r), bvn_upper(k, h, r), epsilon = 1e-14);
            // P(X > h) = P(X > h, Y > k) + P(X > h, Y <= k) = bvn(h, k, r) + bvn(h, -k, -r).
            assert_relative_eq!(bvn_upper(h, k, r) + bvn_upper(h, -k, -r), norm_cdf(-h), epsilon = 1e-14);
        }
    }
}
