//! The sensor: detection probability (paper eqs. 9-10) and measurement noise (eq. 2).
//!
//! * Detection of a target at `y` by a robot at `x`: `p_d = A exp(-|x - y|^2 / (2 r^2))`
//!   ([`DetectionModel::Gaussian`], the paper's model) or `A 1[|x - y| <= r]`
//!   ([`DetectionModel::HardDisc`], the authors' simulated sensor).
//! * Component-wise detection probability (eq. 10, the exact Gaussian integral of the
//!   Gaussian-kernel model against `y ~ N(mu, Sigma)`):
//!   `gamma(x) = A det(Sigma / r^2 + I)^(-1/2) exp(-1/2 (x - mu)^T (Sigma + r^2 I)^(-1) (x - mu))`.
//!   The belief uses this planning model in both detection modes, as the paper does.
//! * Measurement `z = y + v`, `v ~ N(0, R(d))`, `R(d) = (sigma0^2 + alpha d) I`, `d = |x - y|`.
//!   In the belief update `y` is unknown and `d` is taken as `|x - z|`.
//! * [`Measurement`]: one sensing action (time, robot position, detection or miss), the one
//!   measurement record of the belief, the env and the experiment.
//! * [`simulate_measurement`]: the simulated measurement of an episode at time `t`, a pure
//!   function of `(seed, t)` (docs/DESIGN.md section 6.4).

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::gaussian::Sym2;
use super::ModelError;
use crate::rng::{step_rng, Stream};
use crate::Point;

/// One sensing action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time index.
    pub t: usize,
    /// Robot position when measuring.
    pub robot: Point,
    /// The detection, or `None` for a miss.
    pub z: Option<Point>,
}

impl Measurement {
    /// True for a detection.
    pub fn detected(&self) -> bool {
        self.z.is_some()
    }
}

/// The simulated measurement of the episode with `seed` at time `t`, robot at `robot`, target
/// at `target` (paper eqs. 2 and 9): [`SensorParams::simulate`] with the generator
/// `step_rng(seed, t, Stream::Measurement)`, so every driver of an episode (env, batched env,
/// experiment runner) sees the same measurement at the same `(seed, t)`. `None` is a miss.
pub fn simulate_measurement(sensor: &SensorParams, seed: u64, t: usize, robot: Point, target: Point) -> Option<Point> {
    let mut rng = step_rng(seed, t, Stream::Measurement);
    sensor.simulate(robot, target, &mut rng)
}

/// Shape of the simulated detection probability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum DetectionModel {
    /// `A exp(-|x - y|^2 / (2 r^2))` (paper eq. 9).
    #[default]
    Gaussian,
    /// `A` inside the disc `|x - y| <= r`, 0 outside.
    HardDisc,
}

/// Sensor parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorParams {
    /// Peak detection probability `A`, in (0, 1].
    pub amplitude: f64,
    /// Sensing radius `r` (m), > 0.
    pub range: f64,
    /// Shape of the simulated detection probability.
    pub detection: DetectionModel,
    /// Noise floor `sigma0^2` (m^2), > 0.
    pub sigma0_sq: f64,
    /// Noise growth `alpha` (m^2 per m of distance), >= 0.
    pub alpha: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        SensorParams {
            amplitude: 1.0,
            range: 4.0,
            detection: DetectionModel::Gaussian,
            sigma0_sq: 1e-3,
            alpha: 0.01,
        }
    }
}

fn dist(a: Point, b: Point) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

impl SensorParams {
    /// Check the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |field: &'static str, value: f64, reason: &str| {
            Err(ModelError::InvalidConfig {
                field,
                value: value.to_string(),
                reason: reason.to_string(),
            })
        };
        if !(self.amplitude > 0.0 && self.amplitude <= 1.0) {
            return bad("sensor.amplitude", self.amplitude, "must be in (0, 1]");
        }
        if !(self.range.is_finite() && self.range > 0.0) {
            return bad("sensor.range", self.range, "must be finite and > 0");
        }
        if !(self.sigma0_sq.is_finite() && self.sigma0_sq > 0.0) {
            return bad("sensor.sigma0_sq", self.sigma0_sq, "must be finite and > 0");
        }
        if !(self.alpha.is_finite() && self.alpha >= 0.0) {
            return bad("sensor.alpha", self.alpha, "must be finite and >= 0");
        }
        Ok(())
    }

    /// Probability that a robot at `robot` detects a target at `target` (eq. 9 or hard disc).
    pub fn detection_prob(&self, robot: Point, target: Point) -> f64 {
        let d = dist(robot, target);
        match self.detection {
            DetectionModel::Gaussian => self.amplitude * (-d * d / (2.0 * self.range * self.range)).exp(),
            DetectionModel::HardDisc => {
                if d <= self.range {
                    self.amplitude
                } else {
                    0.0
                }
            }
        }
    }

    /// Noise variance per axis `sigma0^2 + alpha d` at distance `d`.
    pub fn noise_var(&self, d: f64) -> f64 {
        self.sigma0_sq + self.alpha * d
    }

    /// Noise variance of a measurement `z` taken from `robot` (`d = |robot - z|`).
    pub fn noise_var_at(&self, robot: Point, z: Point) -> f64 {
        self.noise_var(dist(robot, z))
    }

    /// `ln gamma(x)` of eq. 10 for a Gaussian target position `N(mean, cov)`, `cov` a
    /// symmetric positive semi-definite 2 x 2 matrix `[a, b, d]`.
    #[inline]
    pub fn log_gamma(&self, robot: Point, mean: [f64; 2], cov: Sym2) -> f64 {
        let r2 = self.range * self.range;
        let (a, b, d) = (cov[0] + r2, cov[1], cov[2] + r2);
        let det = a * d - b * b;
        let (ex, ey) = (robot[0] - mean[0], robot[1] - mean[1]);
        let quad = (d * ex * ex - 2.0 * b * ex * ey + a * ey * ey) / det;
        // det(Sigma / r^2 + I) = det(Sigma + r^2 I) / r^4.
        self.amplitude.ln() - 0.5 * (det / (r2 * r2)).ln() - 0.5 * quad
    }

    /// `gamma(x)` of eq. 10 (see [`SensorParams::log_gamma`]).
    pub fn gamma(&self, robot: Point, mean: [f64; 2], cov: Sym2) -> f64 {
        self.log_gamma(robot, mean, cov).exp()
    }

    /// Simulate one measurement of a target at `target` from `robot`: detected with
    /// [`SensorParams::detection_prob`], then `z = target + v`, `v ~ N(0, R(|robot - target|))`.
    /// `None` is a missed detection.
    pub fn simulate<R: Rng + ?Sized>(&self, robot: Point, target: Point, rng: &mut R) -> Option<Point> {
        let p = self.detection_prob(robot, target);
        if rng.random::<f64>() >= p {
            return None;
        }
        let sd = self.noise_var(dist(robot, target)).sqrt();
        let n0: f64 = StandardNormal.sample(rng);
        let n1: f64 = StandardNormal.sample(rng);
        Some([target[0] + sd * n0, target[1] + sd * n1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn measurements_are_a_function_of_seed_and_time() {
        let s = SensorParams::default();
        let a = simulate_measurement(&s, 7, 3, [0.0, 0.0], [1.0, 1.0]);
        let _ = simulate_measurement(&s, 7, 4, [0.0, 0.0], [1.0, 1.0]);
        let b = simulate_measurement(&s, 7, 3, [0.0, 0.0], [1.0, 1.0]);
        assert_eq!(a, b);
        assert!(a.is_some());
        // Different times give independent draws.
        let zs: Vec<_> = (0..20)
            .filter_map(|t| simulate_measurement(&s, 7, t, [0.0, 0.0], [1.0, 1.0]))
            .collect();
        assert!(zs.windows(2).all(|w| w[0] != w[1]));
    }

    #[test]
    fn simulated_detection_rate_matches_the_model() {
        let s = SensorParams::default();
        let n = 20_000;
        let hits = (0..n)
            .filter(|&seed| simulate_measurement(&s, seed, 5, [0.0, 0.0], [4.0, 0.0]).is_some())
            .count();
        let p = (-0.5f64).exp();
        assert!((hits as f64 / n as f64 - p).abs() < 0.015);
    }

    #[test]
    fn gamma_is_the_gaussian_integral() {
        let s = SensorParams::default();
        // Point mass: gamma equals the detection probability.
        let g = s.gamma([1.0, 2.0], [3.0, -1.0], [0.0, 0.0, 0.0]);
        assert!((g - s.detection_prob([1.0, 2.0], [3.0, -1.0])).abs() < 1e-15);
        // Monte Carlo of E[p_d(x, y)] for y ~ N(mu, Sigma).
        let (mu, cov) = ([2.0, 1.0], [3.0, 1.2, 2.0]);
        let l = crate::belief::gaussian::chol2(cov).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 200_000;
        let mut acc = 0.0;
        for _ in 0..n {
            let a: f64 = StandardNormal.sample(&mut rng);
            let b: f64 = StandardNormal.sample(&mut rng);
            let y = [mu[0] + l[0] * a, mu[1] + l[1] * a + l[2] * b];
            acc += s.detection_prob([0.0, 0.0], y);
        }
        let mc = acc / n as f64;
        let g = s.gamma([0.0, 0.0], mu, cov);
        assert!((mc - g).abs() < 3e-3, "mc {mc} gamma {g}");
    }

    #[test]
    fn noise_and_simulation() {
        let s = SensorParams::default();
        assert!((s.noise_var(4.0) - (1e-3 + 0.04)).abs() < 1e-15);
        let hard = SensorParams {
            detection: DetectionModel::HardDisc,
            ..s
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(hard.simulate([0.0, 0.0], [5.0, 0.0], &mut rng).is_none());
        let z = hard.simulate([0.0, 0.0], [3.0, 0.0], &mut rng).unwrap();
        assert!((z[0] - 3.0).abs() < 1.0 && z[1].abs() < 1.0);
        let mut hits = 0;
        for _ in 0..10_000 {
            hits += s.simulate([0.0, 0.0], [4.0, 0.0], &mut rng).is_some() as usize;
        }
        let p = (-0.5f64).exp();
        assert!((hits as f64 / 1e4 - p).abs() < 0.02);
        assert!(SensorParams { amplitude: 1.5, ..s }.validate().is_err());
        assert!(SensorParams { range: 0.0, ..s }.validate().is_err());
        assert!(s.validate().is_ok());
    }
}
