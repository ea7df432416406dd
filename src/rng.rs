//! Reproducible randomness: every random draw of an episode comes from a generator derived
//! statelessly from `(episode seed, time, stream)`, so the same seed gives the same episode
//! however the steps are driven (single env, batched env, experiment runner, any thread count).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Named streams of an episode, so that different uses never share draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Detection and measurement noise of the simulated sensor.
    Measurement = 1,
    /// The planner's search (MCTS).
    Planner = 2,
    /// Choice of the episode's trajectory and start offset.
    Episode = 3,
    /// Policies' own randomness (random and greedy baselines).
    Policy = 4,
    /// Monte Carlo of the evaluation metrics (the mixture's highest-density region).
    Evaluation = 5,
}

/// SplitMix64 finaliser: a bijective 64-bit mix.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of `stream` at time `t` of the episode seeded `seed`.
pub fn step_rng(seed: u64, t: usize, stream: Stream) -> ChaCha8Rng {
    let key = mix64(mix64(seed) ^ mix64((t as u64) << 8 | stream as u64));
    ChaCha8Rng::seed_from_u64(key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = step_rng(7, 3, Stream::Measurement).random();
        let b: u64 = step_rng(7, 3, Stream::Measurement).random();
        let c: u64 = step_rng(7, 4, Stream::Measurement).random();
        let d: u64 = step_rng(7, 3, Stream::Planner).random();
        let e: u64 = step_rng(8, 3, Stream::Measurement).random();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e);
    }
}
