//! The ground-truth mixture of the evaluation: the model conditioned on the whole test
//! trajectory (paper section VI, "ground truth GMM"; docs/DESIGN.md section 12.2). It is
//! the one reference of the weight KLD (eq. 15) and of the variational divergence (eq. 16),
//! for the experiment and for the env's `info["weight_kld"]` alike.
//!
//! It is the online [`Belief`] after a detection `z_t = y_t` at every `t = 0 .. T-1`, each taken
//! by a robot standing on the pedestrian (`d = 0`, so the noise variance is the sensor's floor
//! `sigma0^2` per axis, 1e-3 m^2 by default). The weights are therefore the belief's usual
//! ones (paper eqs. 5, 11),
//!
//! `ln w*_c = ln w_{c|h_c} + ln p(h_c | rho) + ln N(Y; mu_c, Sigma_c + sigma0^2 I) + sum_t ln gamma_c(y_t, t) + const`,
//!
//! with `rho` the reduced signature of the whole trajectory, and every component is conditioned
//! exactly on all `2T` coordinates. The posterior it is compared with has the same likelihood,
//! noise model and detection terms, so the KLD measures only what the sparse measurements left
//! unknown. (The reference code uses noise `0.1 I` and leaves out the detection terms; with
//! 200 coordinates either way the weights are essentially one-hot on the component closest to
//! the trajectory.)
//!
//! # Cost
//!
//! Every detection has the same noise and the detections come at `t = 0, 1, ..` in order, so
//! everything of the conditioning that does not involve the measured values is the same for
//! every trajectory: per component the incremental Cholesky factor `L` of
//! `Sigma + sigma0^2 I` (its rows `2t, 2t + 1` are the whitened columns of time `t`), the
//! predictive covariances `P_t` of `y_t` given `y_0 .. y_{t-1}` and the factors of
//! `P_t + sigma0^2 I`. The model computes them once (`truth_factors.rs`, `O(K T^3)`, by the
//! update's own operations) and keeps them; a trajectory then costs the means
//! `mu_t + L[2t.., ..2t] alpha` and the weight terms, `O(K T^2)`. The same holds for the
//! all-times marginals of eq. 16: `W = L^{-1} Sigma` and the posterior blocks are kept
//! ([`ground_truth_belief_with_marginals`]), the means cost `O(K T^2)`. The numbers are those of
//! the online belief updated at every point (`tests/experiment.rs` checks them bit for bit).

use std::sync::Arc;

use super::{Belief, BeliefError, HomotopicModel};
use crate::Point;

/// The belief after detections at every point of `truth`, its factors installed.
fn conditioned(model: &Arc<HomotopicModel>, truth: &[Point]) -> Result<Belief, BeliefError> {
    let f = model.truth_factors();
    let mut b = Belief::new(Arc::clone(model));
    b.reserve(truth.len());
    for (t, &y) in truth.iter().enumerate() {
        b.detect_on_truth(y, t, f)?;
    }
    b.install_truth_factor(f, truth.len());
    Ok(b)
}

/// The model conditioned on every point of `truth` (see the module documentation). Its weights
/// are ready; its per-time marginals are computed on first use (or all at once by
/// [`Belief::prepare_marginals`]), so a caller that only needs the weights does not pay for them.
pub fn ground_truth_belief(model: &Arc<HomotopicModel>, truth: &[Point]) -> Result<Belief, BeliefError> {
    conditioned(model, truth)
}

/// [`ground_truth_belief`] with every marginal ready, from the model's kept `W = L^{-1} Sigma`
/// and posterior blocks (computed once per model on first use) when `truth` has length `T`.
pub fn ground_truth_belief_with_marginals(model: &Arc<HomotopicModel>, truth: &[Point]) -> Result<Belief, BeliefError> {
    let b = conditioned(model, truth)?;
    if truth.len() == model.t_len() {
        b.install_marginals(model.truth_marginals());
    } else {
        b.prepare_marginals();
    }
    Ok(b)
}
