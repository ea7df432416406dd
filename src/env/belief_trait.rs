//! What the environment needs from the online belief.

use crate::gain::MixtureView;
use crate::scene::Point;
use crate::Word;

/// The online posterior over the pedestrian's trajectory, as the environment drives it.
///
/// Implemented by `crate::belief::Belief` (the homotopic Gaussian mixture of docs/DESIGN.md
/// section 5, updated as in section 7). A fresh value is the prior; the environment keeps one prior
/// and resets an episode's belief with `clone_from`, so an implementation whose buffers keep
/// their capacity avoids allocation after the first episode.
pub trait Posterior: MixtureView + Clone + Send + Sync {
    /// Class words in class-index order (the order of [`Posterior::homotopic_belief`]).
    fn classes(&self) -> &[Word];
    /// Condition on the measurement taken at time `t` from `robot`: `Some(z)` a detection at
    /// `z`, `None` a miss. Measurements arrive in time order.
    fn update(&mut self, robot: Point, t: usize, z: Option<Point>) -> Result<(), String>;
    /// Normalised component weights (length `n_components`).
    fn weights(&self) -> &[f64];
    /// The homotopic belief `p(h | rho_t)` over the classes (docs/DESIGN.md section 5.1): the `b_rho` of
    /// the information gain and of the homotopic reward.
    fn homotopic_belief(&self) -> &[f64];
    /// Posterior class probabilities `sum_{c in h} w_c` (the mixture's class marginal), written
    /// into `out` (length `classes().len()`).
    fn class_belief_into(&self, out: &mut [f64]);
    /// The reduced partial signature of the detections so far.
    fn rho(&self) -> &Word;
    /// True when the last update found no class compatible with `rho` (the belief was kept).
    fn ood(&self) -> bool;
    /// Component weights of the ground-truth mixture: the model conditioned on the whole
    /// `trajectory` (the reference of the weight KLD, paper eq. 15; for the online belief,
    /// [`crate::belief::ground_truth_belief`]).
    fn ground_truth_weights(&self, trajectory: &[Point]) -> Vec<f64>;
    /// Get ready to be read at times `t` and `t + 1` (the step window): the env calls this
    /// before reading marginals and joints of those times, so an implementation can compute
    /// just them, for every component (`all_components`) or only for those of positive
    /// weight. Reads of other components and times must still work. Default: nothing to do.
    fn prepare(&mut self, _t: usize, _all_components: bool) {}
    /// Set the capacity of the per-episode buffers to what `detections` detections and
    /// `measurements` measurements need (shrinking what a longer episode grew); the env calls
    /// it after every reset so the memory it keeps between episodes is fixed. Default: nothing.
    fn set_capacity(&mut self, _detections: usize, _measurements: usize) {}
    /// Heap memory held by this belief, in bytes (for the memory budget of batched envs).
    fn heap_bytes(&self) -> usize {
        0
    }
}
