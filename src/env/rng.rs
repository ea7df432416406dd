//! Stateless randomness of an episode (see [`crate::rng`]).
//!
//! Every random draw of an episode is a pure function of the episode seed, the time step and
//! what it is for: the trajectory choice uses `step_rng(seed, 0, Stream::Episode)`, the
//! measurement at time `t` uses `step_rng(seed, t, Stream::Measurement)`. Nothing depends on
//! how many draws came before, so a policy stepping the env, a batched env and an experiment
//! runner that only senses at chosen times all see the same measurement at the same
//! `(seed, t)`.

use rand::RngExt;

use crate::belief::SensorParams;
use crate::rng::{step_rng, Stream};
use crate::scene::Point;

/// Trajectory index of an episode over a split of `n > 0` trajectories.
pub fn trajectory_index(seed: u64, n: usize) -> usize {
    step_rng(seed, 0, Stream::Episode).random_range(0..n)
}

/// The simulated measurement of the episode with `seed` at time `t`, robot at `robot`, target
/// at `target` (paper eqs. 2 and 9): [`SensorParams::simulate`] with the generator
/// `step_rng(seed, t, Stream::Measurement)`. `None` is a miss.
pub fn simulate_measurement(sensor: &SensorParams, seed: u64, t: usize, robot: Point, target: Point) -> Option<Point> {
    let mut rng = step_rng(seed, t, Stream::Measurement);
    sensor.simulate(robot, target, &mut rng)
}
#[cfg(test)]
mod tests {
    use super::*;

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
    fn detection_rate_matches_the_model() {
        let s = SensorParams::default();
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
