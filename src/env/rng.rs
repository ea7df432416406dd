//! Stateless randomness of an episode (see [`crate::rng`]).
//!
//! Every random draw of an episode is a pure function of the episode seed, the time step and
//! what it is for: the trajectory choice uses `step_rng(seed, 0, Stream::Episode)`, the
//! measurement at time `t` uses `step_rng(seed, t, Stream::Measurement)`. Nothing depends on
//! how many draws came before, so a policy stepping the env, a batched env and an experiment
//! runner that only senses at chosen times all see the same measurement at the same
//! `(seed, t)`; the measurement itself is [`crate::belief::simulate_measurement`].

use rand::RngExt;

use crate::rng::{step_rng, Stream};

/// Trajectory index of an episode over a split of `n > 0` trajectories.
pub fn trajectory_index(seed: u64, n: usize) -> usize {
    step_rng(seed, 0, Stream::Episode).random_range(0..n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64's finaliser written out again from its published constants, independent of
    /// `crate::rng::mix64`.
    fn splitmix64(z: u64) -> u64 {
        let mut z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn trajectory_choice_is_the_documented_draw() {
        use rand::SeedableRng;
        // The documented derivation: the episode stream at t = 0, its key through
        // SplitMix64, a ChaCha8 generator seeded with it, one uniform draw in 0..n.
        for (seed, n) in [(0u64, 10usize), (3, 10), (12_345, 7), (u64::MAX, 389), (42, 1)] {
            let key = splitmix64(splitmix64(seed) ^ splitmix64(Stream::Episode as u64));
            let want = rand_chacha::ChaCha8Rng::seed_from_u64(key).random_range(0..n);
            assert_eq!(trajectory_index(seed, n), want, "seed {seed}, n {n}");
        }
    }

    #[test]
    fn trajectory_choice_is_uniform_over_seeds() {
        // 10,000 seeds over 10 trajectories: every count within 5 standard deviations of
        // 1,000 (sd = sqrt(10,000 * 0.1 * 0.9) = 30), and the chi-square statistic (9 degrees
        // of freedom) below 27.9, its 0.1 % quantile.
        let mut counts = [0usize; 10];
        for s in 0..10_000u64 {
            counts[trajectory_index(s, 10)] += 1;
        }
        assert!(counts.iter().all(|&c| c.abs_diff(1000) < 150), "{counts:?}");
        let chi2: f64 = counts.iter().map(|&c| (c as f64 - 1000.0).powi(2) / 1000.0).sum();
        assert!(chi2 < 27.9, "chi2 {chi2}, {counts:?}");
    }
}
