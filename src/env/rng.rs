//! Stateless randomness of an episode.
//!
//! Every random draw of an episode is a pure function of the episode seed and what it is for:
//! the trajectory choice uses stream [`STREAM_TRAJECTORY`], the measurement at time `t` uses
//! stream `STREAM_MEASUREMENT + t`, each a ChaCha8 generator keyed by the episode seed
//! (`ChaCha8Rng::seed_from_u64(seed)` with `set_stream(stream)`). Nothing depends on how many
//! draws came before, so a policy stepping the env, a batched env and an experiment runner
//! that only senses at chosen times all see the same measurement at the same `(seed, t)`.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::gain::SensorModel;
use crate::scene::Point;

/// Stream of the trajectory choice at reset.
pub const STREAM_TRAJECTORY: u64 = 1;
/// First stream of the measurements; time `t` uses `STREAM_MEASUREMENT + t`.
pub const STREAM_MEASUREMENT: u64 = 1 << 32;

/// The generator of `stream` in the episode with `seed`.
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Trajectory index of an episode over a split of `n > 0` trajectories.
pub fn trajectory_index(seed: u64, n: usize) -> usize {
    stream_rng(seed, STREAM_TRAJECTORY).random_range(0..n)
}

/// The simulated measurement of the episode with `seed` at time `t`, robot at `robot`, target
/// at `target` (paper eqs. 2 and 9): detected when `u < A exp(-d^2 / (2 r^2))` for
/// `u ~ U[0, 1)`, and then `z = target + sqrt(sigma0^2 + alpha d) (n0, n1)` with standard
/// normal `n0, n1`, `d = |robot - target|`. `None` is a miss.
pub fn simulate_measurement(sensor: &SensorModel, seed: u64, t: usize, robot: Point, target: Point) -> Option<Point> {
    let mut rng = stream_rng(seed, STREAM_MEASUREMENT + t as u64);
    let d = ((robot[0] - target[0]).powi(2) + (robot[1] - target[1]).powi(2)).sqrt();
    let u: f64 = rng.random();
    if u >= sensor.detect_prob(d) {
        return None;
    }
    let sd = sensor.noise_var(d).sqrt();
    let n0: f64 = StandardNormal.sample(&mut rng);
    let n1: f64 = StandardNormal.sample(&mut rng);
    Some([target[0] + sd * n0, target[1] + sd * n1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurements_are_a_function_of_seed_and_time() {
        let s = SensorModel::default();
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
    fn detection_rate_matches_the_model() {
        let s = SensorModel::default();
        let n = 20_000;
        let hits = (0..n)
            .filter(|&seed| simulate_measurement(&s, seed, 5, [0.0, 0.0], [4.0, 0.0]).is_some())
            .count();
        let p = (-0.5f64).exp();
        assert!((hits as f64 / n as f64 - p).abs() < 0.015);
        assert_eq!(trajectory_index(3, 10), trajectory_index(3, 10));
        assert!((0..50)
            .map(|s| trajectory_index(s, 10))
            .any(|i| i != trajectory_index(0, 10)));
    }
}
