//! Information gain of a measurement: homotopic (paper eqs. 6-8), metric (eq. 14) and their
//! weighted sum, defined once in [`kind`], and the heatcube of expected gain over the sensing
//! grid and the remaining times (section V-A).
//!
//! Everything here reads the belief through [`MixtureView`], the posterior Gaussian mixture
//! over trajectories: component weights, per-time marginals and the joint of two consecutive
//! times.

pub mod bvn;
pub mod crossing;
pub mod fast;
pub mod heatcube;
pub mod homotopic;
pub mod kind;
pub mod metric;

use nalgebra::{Matrix2, Vector2};

pub use error::GainError;
pub use heatcube::Heatcube;
pub use kind::{GainKind, MetricWeight, TrajectoryGain};

mod error;

/// The read access of the gains to a mixture over trajectories (defined with the belief).
pub use crate::belief::MixtureView;

/// The sensor model of the gains is the belief's (paper eqs. 2, 9, 10).
pub use crate::belief::SensorParams as SensorModel;

/// `gamma` of eq. 10 at `x` for the Gaussian `N(mu, S)`:
/// `A det(S / r^2 + I)^(-1/2) exp(-1/2 (x - mu)^T (S + r^2 I)^(-1) (x - mu))`.
pub fn gamma(sensor: &SensorModel, x: Vector2<f64>, mu: Vector2<f64>, s: &Matrix2<f64>) -> f64 {
    GammaTerm::new(sensor, mu, s).eval(x)
}

/// Precomputed pieces of `gamma` for one Gaussian: evaluating it at many `x` costs one
/// quadratic form and one exponential.
#[derive(Debug, Clone, Copy)]
pub struct GammaTerm {
    /// Mean.
    pub mu: Vector2<f64>,
    /// Entries (a, b, d) of the symmetric inverse `(S + r^2 I)^(-1) = [[a, b], [b, d]]`.
    pub inv: [f64; 3],
    /// `A det(S / r^2 + I)^(-1/2)`.
    pub scale: f64,
}

impl GammaTerm {
    /// Precompute for `N(mu, S)`.
    pub fn new(sensor: &SensorModel, mu: Vector2<f64>, s: &Matrix2<f64>) -> GammaTerm {
        let r2 = sensor.range * sensor.range;
        let (a, b, d) = (s[(0, 0)] + r2, 0.5 * (s[(0, 1)] + s[(1, 0)]), s[(1, 1)] + r2);
        let det = a * d - b * b;
        let inv = [d / det, -b / det, a / det];
        // det(S / r^2 + I) = det(S + r^2 I) / r^4
        let scale = sensor.amplitude / (det / (r2 * r2)).sqrt();
        GammaTerm { mu, inv, scale }
    }

    /// The quadratic form `q = (x - mu)^T (S + r^2 I)^(-1) (x - mu)` of `gamma` at `x`.
    #[inline]
    pub fn quad(&self, x: Vector2<f64>) -> f64 {
        let (dx, dy) = (x[0] - self.mu[0], x[1] - self.mu[1]);
        self.inv[0] * dx * dx + 2.0 * self.inv[1] * dx * dy + self.inv[2] * dy * dy
    }

    /// `gamma` from its quadratic form `q` ([`GammaTerm::quad`]): `scale e^{-q/2}`.
    #[inline]
    pub fn from_quad(&self, q: f64) -> f64 {
        self.scale * (-0.5 * q).exp()
    }

    /// `gamma` at sensing location `x`.
    #[inline]
    pub fn eval(&self, x: Vector2<f64>) -> f64 {
        self.from_quad(self.quad(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn gamma_is_the_gaussian_integral_of_the_detection_model() {
        let sensor = SensorModel::default();
        let mu = Vector2::new(1.0, -2.0);
        let s = Matrix2::new(2.0, 0.7, 0.7, 1.0);
        let x = Vector2::new(3.0, 0.5);
        let chol = s.cholesky().unwrap().l();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let n = 200_000;
        let mc: f64 = (0..n)
            .map(|_| {
                let e = Vector2::new(StandardNormal.sample(&mut rng), StandardNormal.sample(&mut rng));
                let y = mu + chol * e;
                sensor.detection_prob([x[0], x[1]], [y[0], y[1]])
            })
            .sum::<f64>()
            / n as f64;
        let g = gamma(&sensor, x, mu, &s);
        assert_relative_eq!(g, mc, max_relative = 0.01);
        // The belief's own evaluation agrees.
        let own = sensor.gamma([x[0], x[1]], [mu[0], mu[1]], [s[(0, 0)], s[(0, 1)], s[(1, 1)]]);
        assert_relative_eq!(g, own, max_relative = 1e-12);
        let _: f64 = rng.random();
    }
}
