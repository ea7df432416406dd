//! Calibration metrics of an episode (docs/DESIGN.md, "Calibration").
//!
//! * Posterior-predictive coverage. After each measurement `k` (at time `t_k`, the initial one
//!   included), for every remaining time `s = t_k + 1 .. T - 1`, the true position `y_s` is
//!   tested against the nominal [`LEVEL`] region of (a) the MAP component's posterior 2-D
//!   marginal `N(mu_{c*, s}, S_{c*, s})`, `c* = argmax_c w_c` after the update (the chi-square
//!   ellipse), and (b) the posterior mixture's 2-D marginal `sum_c w_c N(mu_{c, s}, S_{c, s})`
//!   (its highest-density region, [`crate::eval::in_mixture_hpd`] with [`HPD_SAMPLES`] draws
//!   from `step_rng(seed, k * T + s, Stream::Evaluation)`; components of weight below
//!   [`WEIGHT_FLOOR`] times the largest are left out). The coverage is the share of such
//!   `(k, s)` pairs that are inside; a calibrated belief covers about `LEVEL` of them.
//! * The predictive log-likelihood of the test track under the prior model,
//!   [`HomotopicModel::log_likelihoods`] (nats per track, and per 2-D point: divided by `T`).
//!
//! The posteriors are rebuilt by replaying the recorded measurements on a fresh belief, so the
//! metrics cost evaluation time only. The mixture test draws only the samples its answer needs
//! ([`crate::eval::in_mixture_hpd_early`]: the same answer as all [`HPD_SAMPLES`] draws, since
//! each pair has its own generator).

use std::sync::Arc;

use crate::belief::{Belief, BeliefError, HomotopicModel, Measurement};
use crate::eval::{argmax, chi2_2_quantile, in_mixture_hpd_early, mahalanobis2, Mixture2};
use crate::rng::{step_rng, Stream};
use crate::Point;

use super::{ExperimentConfig, ExperimentError};

/// Nominal level of the coverage regions.
pub const LEVEL: f64 = 0.95;
/// Monte Carlo draws per highest-density-region test.
pub const HPD_SAMPLES: usize = 1000;
/// Components lighter than this fraction of the heaviest are left out of the mixture region.
pub const WEIGHT_FLOOR: f64 = 1e-9;

/// Counts of the coverage test of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Coverage {
    /// `(measurement, remaining time)` pairs tested.
    pub pairs: usize,
    /// Pairs whose true position lies in the MAP component's region.
    pub map_inside: usize,
    /// Pairs whose true position lies in the mixture's highest-density region.
    pub mix_inside: usize,
}

impl Coverage {
    /// `map_inside / pairs` (NaN without pairs).
    pub fn map_share(&self) -> f64 {
        self.map_inside as f64 / self.pairs as f64
    }

    /// `mix_inside / pairs` (NaN without pairs).
    pub fn mix_share(&self) -> f64 {
        self.mix_inside as f64 / self.pairs as f64
    }
}

/// Coverage of the posteriors after each of `measurements` (replayed on `model`'s prior) for
/// the true trajectory `truth`; `seed` seeds the Monte Carlo of the mixture regions.
pub fn coverage(
    model: &Arc<HomotopicModel>,
    truth: &[Point],
    measurements: &[Measurement],
    seed: u64,
) -> Result<Coverage, (usize, BeliefError)> {
    let t_len = model.t_len();
    let mut belief = Belief::new(Arc::clone(model));
    let mut out = Coverage::default();
    // The MAP test is `in_gaussian_region(y, mu, S, LEVEL)` with its quantile computed once.
    let chi2 = chi2_2_quantile(LEVEL);
    let mut mix: Mixture2 = (Vec::new(), Vec::new(), Vec::new());
    let mut kept: Vec<usize> = Vec::new();
    for (k, m) in measurements.iter().enumerate() {
        belief.update(m.robot, m.t, m.z).map_err(|e| (m.t, e))?;
        let w = belief.weights();
        let Some(map) = argmax(w) else { continue };
        let floor = w[map] * WEIGHT_FLOOR;
        kept.clear();
        kept.extend((0..w.len()).filter(|&c| w[c] > floor));
        for (s, &y) in truth.iter().enumerate().take(t_len).skip(m.t + 1) {
            let (mu, cov) = belief.marginal(map, s).map_err(|e| (s, e))?;
            out.pairs += 1;
            out.map_inside += usize::from(mahalanobis2(y, &mu, &cov) <= chi2);
            mix.0.clear();
            mix.1.clear();
            mix.2.clear();
            for &c in &kept {
                let (mu, cov) = belief.marginal(c, s).map_err(|e| (s, e))?;
                mix.0.push(w[c]);
                mix.1.push(mu);
                mix.2.push(cov);
            }
            let mut rng = step_rng(seed, k * t_len + s, Stream::Evaluation);
            out.mix_inside += usize::from(in_mixture_hpd_early(y, &mix, LEVEL, HPD_SAMPLES, &mut rng));
        }
    }
    Ok(out)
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
