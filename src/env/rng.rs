//! Stateless randomness of an episode (see [`crate::rng`]).
//!
//! Every random draw of an episode is a pure function of the episode seed, the time step and
//! what it is for: the trajectory choice uses `step_rng(seed, 0, Stream::Episode)`, the
//! measurement at time `t` uses `step_rng(seed, t, Stream::Measurement)`. Nothing depends on
//! how many draws came before, so a policy stepping the env, a batched env and an experiment
//! runner that only senses at chosen times all see the same measurement at the same
//! `(seed, t)`; the measurement itself is [`crate::belief::simulate_measurement`].

use rand::RngExt;

use crate::rng::{mix64, step_rng, Stream};

/// Trajectory index of an episode over a split of `n > 0` trajectories.
pub fn trajectory_index(seed: u64, n: usize) -> usize {
    step_rng(seed, 0, Stream::Episode).random_range(0..n)
}

/// `k` distinct trajectory indices (`1 <= k <= n`) of a multi-target episode: uniform draws
/// from the same generator as [`trajectory_index`], repeats skipped, so the first is
/// [`trajectory_index`]`(seed, n)`.
pub fn trajectory_indices(seed: u64, n: usize, k: usize) -> Vec<usize> {
    assert!(k >= 1 && k <= n, "need 1 <= k <= n, got k = {k}, n = {n}");
    let mut rng = step_rng(seed, 0, Stream::Episode);
    let mut out = Vec::with_capacity(k);
    while out.len() < k {
        let i = rng.random_range(0..n);
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}

/// Measurement seed of robot `robot` sensing target `target` in the episode seeded `seed`:
/// `seed` itself for (0, 0), so one robot tracking one target draws the single env's
/// measurements, and a SplitMix64 mix of the three otherwise (independent detections per
/// robot and target).
pub fn sensing_seed(seed: u64, robot: usize, target: usize) -> u64 {
    if robot == 0 && target == 0 {
        return seed;
    }
    mix64(seed ^ mix64(((robot as u64) << 32) | target as u64))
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

    #[test]
    fn multi_target_choice_is_distinct_and_starts_with_the_single_choice() {
        for seed in 0..20 {
            let v = trajectory_indices(seed, 5, 3);
            assert_eq!(v[0], trajectory_index(seed, 5));
            let mut u = v.clone();
            u.sort();
            u.dedup();
            assert_eq!(u.len(), 3);
            assert_eq!(trajectory_indices(seed, 4, 4).len(), 4);
        }
        assert_eq!(sensing_seed(9, 0, 0), 9);
        let s: Vec<u64> = (0..3)
            .flat_map(|r| (0..3).map(move |j| sensing_seed(9, r, j)))
            .collect();
        let mut u = s.clone();
        u.sort();
        u.dedup();
        assert_eq!(u.len(), 9);
    }
}
