//! Many episodes in parallel (rayon), reproducible whatever the thread count: episode `i`
//! depends only on its trajectory and its seed [`episode_seed`]`(cfg.seed, i)`.

use std::sync::Arc;

use rayon::prelude::*;

use crate::belief::HomotopicModel;
use crate::rng::mix64;
use crate::Point;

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

/// The prior predictive log-likelihood of `trajectories[indices]` (NaN for all without
/// [`ExperimentConfig::calibration`] or for a trajectory of the wrong length, which its episode
/// reports).
pub(crate) fn prior_logliks(
    model: &HomotopicModel,
    trajectories: &[Vec<Point>],
    indices: &[usize],
    cfg: &ExperimentConfig,
) -> Result<Vec<f64>, ExperimentError> {
    let t_len = model.t_len();
    let ok: Vec<&[Point]> = indices
        .iter()
        .map(|&i| trajectories[i].as_slice())
        .filter(|t| t.len() == t_len && t.iter().all(|p| p[0].is_finite() && p[1].is_finite()))
        .collect();
    if !cfg.calibration || ok.is_empty() {
        return Ok(vec![f64::NAN; indices.len()]);
    }
    let mut values = model.log_likelihoods(&ok)?.into_iter();
    Ok(indices
        .iter()
        .map(|&i| {
            let t = &trajectories[i];
            if t.len() == t_len && t.iter().all(|p| p[0].is_finite() && p[1].is_finite()) {
                values.next().unwrap_or(f64::NAN)
            } else {
                f64::NAN
            }
        })
        .collect())
}

/// Summary statistics of a batch (the columns of the paper's comparison).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Episodes.
    pub episodes: usize,
    /// Share of successful episodes, in percent.
    pub success_pct: f64,
    /// Median number of measurements (all episodes).
    pub median_measurements: f64,
    /// Mean ADE over the successful episodes (as the reference evaluation, which drops
    /// failures); NaN if none succeeded.
    pub mean_ade: f64,
    /// Mean ADE over all episodes.
    pub mean_ade_all: f64,
    /// Median wall time per episode, seconds.
    pub median_wall_time: f64,
    /// Share of episodes whose final MAP class is the true class, in percent.
    pub class_accuracy_pct: f64,
}

/// Median of `v` (mean of the two middle values for an even count; NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => s[n / 2],
        _ => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// Summarise a batch.
pub fn summarize(results: &[EpisodeResult]) -> Summary {
    let n = results.len();
    let pct = |k: usize| if n == 0 { f64::NAN } else { 100.0 * k as f64 / n as f64 };
    let ok: Vec<f64> = results.iter().filter(|r| r.success).map(|r| r.ade).collect();
    let all: Vec<f64> = results.iter().map(|r| r.ade).collect();
    let meas: Vec<f64> = results.iter().map(|r| r.n_measurements as f64).collect();
    let wall: Vec<f64> = results.iter().map(|r| r.wall_time).collect();
    Summary {
        episodes: n,
        success_pct: pct(results.iter().filter(|r| r.success).count()),
        median_measurements: median(&meas),
        mean_ade: crate::eval::mean(&ok),
        mean_ade_all: crate::eval::mean(&all),
        median_wall_time: median(&wall),
        class_accuracy_pct: pct(results.iter().filter(|r| r.map_signature == r.true_signature).count()),
    }
}
