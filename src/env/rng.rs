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

    #[test]
    fn trajectory_choice_is_a_function_of_the_seed() {
        assert_eq!(trajectory_index(3, 10), trajectory_index(3, 10));
        assert!((0..50)
            .map(|s| trajectory_index(s, 10))
            .any(|i| i != trajectory_index(0, 10)));
    }
}
