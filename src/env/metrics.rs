//! An episode's evaluation metrics (paper section VI, docs/DESIGN.md section 12), the same for
//! every env: `DE(t) = |y_t - mu_{c*,t}|` and its mean the ADE, the weight KLD (eq. 15) against
//! the trajectory's ground-truth mixture, success and the measurement counts.

use super::{EnvShared, Posterior};
use crate::belief::Measurement;

/// Evaluation metrics of a finished (or running) episode (paper section VI, docs/DESIGN.md section 12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeMetrics {
    /// Mean over t of `DE(t) = |y_t - mu_{c*,t}|`, `c*` the highest-weight component now.
    pub ade: f64,
    /// Weight KLD (eq. 15) between the ground-truth mixture and the current weights.
    pub weight_kld: f64,
    /// At least one detection after t = 0.
    pub success: bool,
    /// Measurements taken (t = 0 included).
    pub n_measurements: usize,
    /// Detections among them.
    pub n_detections: usize,
}

/// `DE(t) = |y_t - mu_{c*, t}|` for t = 0 .. T-1 over trajectory `trajectory` of the split, `c*`
/// the highest-weight component of `belief` (the ADE is their mean).
pub fn episode_displacement_errors<B: Posterior>(shared: &EnvShared<B>, belief: &B, trajectory: usize) -> Vec<f64> {
    let truth = &shared.data.trajectories[trajectory];
    let best = crate::eval::argmax(belief.weights()).unwrap_or(0);
    crate::eval::displacement_errors(belief, best, truth)
}

/// Evaluation metrics (docs/DESIGN.md section 12) of an episode over trajectory `trajectory` of the split,
/// with `belief` the current posterior and `measurements` the measurements taken.
pub fn episode_metrics<B: Posterior>(
    shared: &EnvShared<B>,
    belief: &B,
    trajectory: usize,
    measurements: &[Measurement],
) -> EpisodeMetrics {
    let weights = belief.weights();
    let de = episode_displacement_errors(shared, belief, trajectory);
    let gt = shared.ground_truth_weights(trajectory);
    EpisodeMetrics {
        ade: crate::eval::mean(&de),
        weight_kld: crate::eval::weight_kld(gt, weights),
        success: measurements.iter().any(|m| m.t > 0 && m.z.is_some()),
        n_measurements: measurements.len(),
        n_detections: measurements.iter().filter(|m| m.z.is_some()).count(),
    }
}
