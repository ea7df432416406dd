//! Many episodes in parallel (rayon), reproducible whatever the thread count: episode `i`
//! depends only on its trajectory and its seed [`episode_seed`]`(cfg.seed, i)`.

use std::sync::Arc;

use rayon::prelude::*;

use crate::belief::HomotopicModel;
use crate::rng::mix64;
use crate::Point;

use super::calibration::prior_logliks;
use super::episode::{prepare_model, run_prepared};
use super::{EpisodeResult, ExperimentConfig, ExperimentError};

/// Seed of episode `index` of an experiment seeded `seed`: `mix64(mix64(seed) ^ index)`.
pub fn episode_seed(seed: u64, index: usize) -> u64 {
    mix64(mix64(seed) ^ index as u64)
}

/// Run one episode per trajectory (episode `i` on `trajectories[i]` with seed
/// [`episode_seed`]`(cfg.seed, i)`); results in trajectory order.
pub fn run_batch(
    model: &Arc<HomotopicModel>,
    trajectories: &[Vec<Point>],
    cfg: &ExperimentConfig,
) -> Result<Vec<EpisodeResult>, ExperimentError> {
    let all: Vec<usize> = (0..trajectories.len()).collect();
    run_batch_indices(model, trajectories, &all, cfg)
}

/// Run the episodes of the trajectories `indices` of `trajectories` (episode `i` with seed
/// [`episode_seed`]`(cfg.seed, i)`, so a trajectory gets the same episode whichever subset it
/// is run in); results in the order of `indices`.
pub fn run_batch_indices(
    model: &Arc<HomotopicModel>,
    trajectories: &[Vec<Point>],
    indices: &[usize],
    cfg: &ExperimentConfig,
) -> Result<Vec<EpisodeResult>, ExperimentError> {
    cfg.validate()?;
    if let Some(&i) = indices.iter().find(|&&i| i >= trajectories.len()) {
        return Err(ExperimentError::InvalidConfig {
            field: "indices",
            value: i.to_string(),
            reason: format!("only {} trajectories", trajectories.len()),
        });
    }
    let model = prepare_model(model, cfg.sensor)?;
    let prior_loglik = prior_logliks(&model, trajectories, indices, cfg)?;
    indices
        .par_iter()
        .zip(prior_loglik)
        .map(|(&i, ll)| run_prepared(&model, &trajectories[i], cfg, episode_seed(cfg.seed, i), i, ll))
        .collect()
}
