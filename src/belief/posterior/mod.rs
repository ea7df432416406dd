//! The online belief: the homotopic mixture conditioned on every measurement so far
//! (paper eqs. 4-5 and 11-12, applied online without compounding).
//!
//! The prior model is shared ([`Arc<HomotopicModel>`]) and never modified; a belief keeps the
//! measurement list and, per component `c`, the incremental Cholesky factor `L_c` of
//! `S_c = Sigma_c,OO + R_O` over the `2k` observed coordinates `O` of the `k` detections, the
//! whitened innovation `alpha_c = L_c^{-1} (z_O - mu_c,O)` and running sums of the weight terms.
//!
//! # Conditioning
//!
//! Posterior of component `c` given the detections (Schur complement):
//! `mu_c|O = mu_c + Sigma_c,:O S_c^{-1} (z_O - mu_c,O)`,
//! `Sigma_c|O = Sigma_c - Sigma_c,:O S_c^{-1} Sigma_c,O:`.
//! Nothing of size `2T x 2T` is ever updated: with `W_c = L_c^{-1} Sigma_c,O:` (`2k x 2T`) the
//! posterior mean is `mu_c + W_c^T alpha_c` and each 2 x 2 block is `Sigma_c,tt - W_c,t^T W_c,t`.
//! Appending a detection at time `t` costs one `2k x 2k` triangular solve with two right-hand
//! sides per component (`v = L_c^{-1} Sigma_c,O t`), which also gives the predictive marginal
//! `N(m, P)` of `y_t` used for `gamma_c`; the factor grows by the two rows `[v^T, chol(P + R)]`.
//! Marginals of all times are computed lazily per component on first use after an update
//! (`O(k^2 T)`) and cached until the next update.
//!
//! # Weights
//!
//! Recomputed from all evidence at every update (never compounded):
//!
//! `ln w_c = ln w_{c|h_c} + ln p(h_c | rho_t) + ln N(z_O; mu_c,O, Sigma_c,OO + R_O)
//!          + sum_{detections k} ln gamma_c,k + sum_{misses k} ln(1 - gamma_c,k) + const`,
//!
//! normalised with log-sum-exp. `w_{c|h}` is the within-class weight; the VOMP class prior
//! `P(h)` enters through `p(h | rho_t) = P(h) / sum_{h' compatible} P(h')`, so with no
//! measurement the weights are the prior mixture weights `pi_c = P(h_c) w_{c|h_c}`
//! ([`HomotopicModel::prior_weights`]); multiplying `pi_c` by `p(h_c | rho_t)` as well would
//! count the prior twice. The likelihood term is accumulated by the chain rule
//! `ln N(z_O; ...) = sum_k ln N(z_k; m_c,k, P_c,k + R_k)` over the detections in arrival order,
//! which is exact. `gamma_c,k = gamma_c(x_k, t_k)` (eq. 10) is evaluated when measurement `k`
//! arrives, from component `c`'s posterior given the detections before it, and stored.
//! `rho_t` is the reduced signature of the polyline through the detections in time order.
//!
//! # Measurements and edge cases
//!
//! * Measurements must come in non-decreasing time. Several measurements at the same `t` are
//!   allowed: they are independent noisy observations of the same position `y_t`.
//! * The noise of a detection `z` taken from `x` is `R = (sigma0^2 + alpha |x - z|) I`.
//! * Out of distribution: when no class is compatible with `rho_t`, the last in-distribution
//!   homotopic belief is kept and [`UpdateInfo::ood`] is set; the belief returns to normal when a
//!   later detection makes `rho_t` compatible again.
//! * Degenerate evidence: if a measurement would give every component weight zero (e.g. a miss
//!   with `gamma_c = 1` for all `c`), its detection term is left out of the weights, the previous
//!   weights stay, and [`UpdateInfo::degenerate`] is set. Weights and marginals are never NaN;
//!   numerically indefinite 2 x 2 posterior blocks are projected to the nearest PSD matrix.
//!
//! The type and its records are here; the update by a measurement is in `update.rs`, the
//! posterior marginals and their lazy caches (all times, MSE blocks, step window) in
//! `marginals.rs`, the conditioning maths of one component in `conditioning.rs`.

use std::sync::{Arc, OnceLock};

use super::conditioning::{ColumnPair, NO_TIME};
use super::gaussian::{clone_with_room, set_capacity, PackedCholesky, Sym2};
use super::sensor::Measurement;
use super::vomp::homotopic_belief;
use super::{BeliefError, HomotopicModel};
use crate::homotopy::PartialSignature;
use crate::{Point, Word};

mod marginals;
mod update;

pub use marginals::ComponentMarginals;
use marginals::WindowMarginals;
use update::normalise_into;

/// Largest coordinate magnitude (m) a measurement or robot position may have: beyond it the
/// squares and products of the update could overflow to infinity and then NaN.
pub const MAX_COORD: f64 = 1e150;

/// What an update did.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateInfo {
    /// True for a detection.
    pub detected: bool,
    /// True when no class is compatible with `rho` (the previous homotopic belief is kept).
    pub ood: bool,
    /// True when the measurement would have ruled out every component (see module docs).
    pub degenerate: bool,
    /// The partial signature after the update.
    pub rho: Word,
    /// True when the update changed `rho`.
    pub rho_changed: bool,
}

/// The terms of the log weights, per component (their sum is the unnormalised log weight).
#[derive(Debug, Clone, PartialEq)]
pub struct WeightTerms {
    /// `ln w_{c|h_c}`.
    pub log_weight_in_class: Vec<f64>,
    /// `ln p(h_c | rho_t)` (the belief in use; `-inf` for incompatible classes).
    pub log_homotopic: Vec<f64>,
    /// `ln N(z_O; mu_c,O, Sigma_c,OO + R_O)` (0 with no detection).
    pub log_likelihood: Vec<f64>,
    /// `sum ln gamma_c,k` over detections plus `sum ln(1 - gamma_c,k)` over misses.
    pub log_detection: Vec<f64>,
}

#[derive(Debug, Default)]
struct ComponentState {
    chol: PackedCholesky,
    alpha: Vec<f64>,
    log_lik: f64,
    log_detect: f64,
    /// Column pairs of two consecutive times (slot `t mod 2`).
    pairs: [ColumnPair; 2],
}

impl Clone for ComponentState {
    fn clone(&self) -> Self {
        ComponentState {
            chol: self.chol.clone(),
            alpha: clone_with_room(&self.alpha, 2),
            log_lik: self.log_lik,
            log_detect: self.log_detect,
            pairs: self.pairs.clone(),
        }
    }

    fn clone_from(&mut self, src: &Self) {
        self.chol.clone_from(&src.chol);
        self.alpha.clone_from(&src.alpha);
        self.log_lik = src.log_lik;
        self.log_detect = src.log_detect;
        self.pairs[0].clone_from(&src.pairs[0]);
        self.pairs[1].clone_from(&src.pairs[1]);
    }
}

/// Scratch buffers of an update (kept to avoid allocating in the step loop).
#[derive(Debug, Default)]
struct Scratch {
    terms: Vec<f64>,
    gammas: Vec<f64>,
    log_weights: Vec<f64>,
    weights: Vec<f64>,
    homotopic: Vec<f64>,
    rho_before: Vec<i32>,
}

impl Scratch {
    /// The per-component term and responsibility buffers, taken out of the scratch and set to
    /// `k` zeros (the update gives them back when it ends).
    fn take_zeroed(&mut self, k: usize) -> (Vec<f64>, Vec<f64>) {
        let mut terms = std::mem::take(&mut self.terms);
        let mut gammas = std::mem::take(&mut self.gammas);
        terms.clear();
        terms.resize(k, 0.0);
        gammas.clear();
        gammas.resize(k, 0.0);
        (terms, gammas)
    }
}

impl Clone for Scratch {
    /// Empty buffers of the same capacities (a clone's first update does not allocate).
    fn clone(&self) -> Self {
        Scratch {
            terms: Vec::with_capacity(self.terms.capacity()),
            gammas: Vec::with_capacity(self.gammas.capacity()),
            log_weights: Vec::with_capacity(self.log_weights.capacity()),
            weights: Vec::with_capacity(self.weights.capacity()),
            homotopic: Vec::with_capacity(self.homotopic.capacity()),
            rho_before: Vec::with_capacity(self.rho_before.capacity()),
        }
    }
}

/// One component's MSE blocks `M_t` ([`Belief::mse_block`]) since the last detection: the
/// whitened rows of the detected coordinates, computed on first use, and the blocks of the
/// times asked for.
#[derive(Debug, Clone, Default)]
struct MseCache {
    rows: OnceLock<Vec<f64>>,
    blocks: OnceLock<Vec<OnceLock<Sym2>>>,
}

impl MseCache {
    /// The per-time cells (`t_len` of them, made on first use).
    fn blocks(&self, t_len: usize) -> &[OnceLock<Sym2>] {
        self.blocks
            .get_or_init(|| (0..t_len).map(|_| OnceLock::new()).collect())
    }

    /// Forget the rows and the blocks (keeping the cells' buffer).
    fn clear(&mut self) {
        self.rows.take();
        if let Some(b) = self.blocks.get_mut() {
            for cell in b {
                cell.take();
            }
        }
    }

    fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        self.rows.get().map_or(0, |r| r.capacity() * f)
            + self
                .blocks
                .get()
                .map_or(0, |b| b.capacity() * std::mem::size_of::<OnceLock<Sym2>>())
    }
}

/// The online posterior over a pedestrian's trajectory (see the module documentation).
pub struct Belief {
    model: Arc<HomotopicModel>,
    measurements: Vec<Measurement>,
    gammas: Vec<f64>,
    obs: Vec<usize>,
    comps: Vec<ComponentState>,
    rho: PartialSignature,
    homotopic: Vec<f64>,
    ood: bool,
    log_weights: Vec<f64>,
    weights: Vec<f64>,
    cache: Vec<OnceLock<ComponentMarginals>>,
    /// Per component, `M_t = sum_s P_ts P_st` of the times asked for (see [`Belief::mse_block`]).
    mse: Vec<MseCache>,
    /// Per component, the marginals of the step window (see [`Belief::prepare_window`]).
    window: Vec<WindowMarginals>,
    scratch: Scratch,
}

impl Clone for Belief {
    fn clone(&self) -> Self {
        let k = self.comps.len();
        Belief {
            model: Arc::clone(&self.model),
            measurements: clone_with_room(&self.measurements, 1),
            gammas: clone_with_room(&self.gammas, k),
            obs: clone_with_room(&self.obs, 2),
            comps: self.comps.clone(),
            rho: self.rho.clone(),
            homotopic: self.homotopic.clone(),
            ood: self.ood,
            log_weights: self.log_weights.clone(),
            weights: self.weights.clone(),
            cache: self.cache.clone(),
            mse: self.mse.clone(),
            window: self.window.clone(),
            scratch: self.scratch.clone(),
        }
    }

    /// Copies `src` into `self`, reusing the buffers of `self` (an env resetting its belief
    /// to the prior every episode allocates nothing once its buffers have grown).
    fn clone_from(&mut self, src: &Self) {
        if !Arc::ptr_eq(&self.model, &src.model) {
            self.model = Arc::clone(&src.model);
        }
        self.measurements.clone_from(&src.measurements);
        self.gammas.clone_from(&src.gammas);
        self.obs.clone_from(&src.obs);
        self.comps.clone_from(&src.comps);
        self.rho.clone_from(&src.rho);
        self.homotopic.clone_from(&src.homotopic);
        self.ood = src.ood;
        self.log_weights.clone_from(&src.log_weights);
        self.weights.clone_from(&src.weights);
        self.cache.resize_with(src.cache.len(), OnceLock::new);
        for (dst, s) in self.cache.iter_mut().zip(&src.cache) {
            match s.get() {
                Some(m) => *dst = OnceLock::from(m.clone()),
                None => {
                    dst.take();
                }
            }
        }
        self.mse.clone_from(&src.mse);
        self.window.clone_from(&src.window);
    }
}

impl std::fmt::Debug for Belief {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Belief")
            .field("scene", &self.model.scene_name())
            .field("components", &self.model.n_components())
            .field("measurements", &self.measurements.len())
            .field("detections", &(self.obs.len() / 2))
            .field("rho", self.rho.word())
            .field("ood", &self.ood)
            .finish()
    }
}

impl Belief {
    /// The prior belief of `model`: no measurement, weights `pi_c`, `rho = ()`.
    pub fn new(model: Arc<HomotopicModel>) -> Belief {
        let k = model.n_components();
        let mut b = Belief {
            model,
            measurements: Vec::new(),
            gammas: Vec::new(),
            obs: Vec::new(),
            comps: vec![ComponentState::default(); k],
            rho: PartialSignature::new(),
            homotopic: Vec::new(),
            ood: false,
            log_weights: Vec::new(),
            weights: Vec::new(),
            cache: (0..k).map(|_| OnceLock::new()).collect(),
            mse: vec![MseCache::default(); k],
            window: vec![WindowMarginals::default(); k],
            scratch: Scratch::default(),
        };
        b.reset();
        b
    }

    /// Set the capacity of every per-episode buffer to what `detections` detections and
    /// `measurements` measurements need, shrinking buffers a longer episode grew and growing
    /// the others: called after each reset, it makes the memory a belief keeps between
    /// episodes a function of these two counts only, not of the longest episode seen. Per
    /// component with `k` detections: the packed factor `2k (2k + 1) / 2`, `alpha` and the two
    /// column pairs `2k` entries each; `gammas` holds one value per component and measurement.
    pub fn set_capacity(&mut self, detections: usize, measurements: usize) {
        let rows = 2 * detections;
        set_capacity(&mut self.measurements, measurements);
        set_capacity(&mut self.gammas, measurements * self.comps.len());
        set_capacity(&mut self.obs, rows);
        // The partial signature's copy: one letter per ray crossed, room for one per detection.
        self.scratch.rho_before.clear();
        set_capacity(&mut self.scratch.rho_before, detections);
        // Buffers an update swaps with its scratch copies: all of exactly their length.
        let (n, h) = (self.comps.len(), self.homotopic.len());
        for v in [
            &mut self.weights,
            &mut self.log_weights,
            &mut self.scratch.terms,
            &mut self.scratch.gammas,
            &mut self.scratch.log_weights,
            &mut self.scratch.weights,
        ] {
            set_capacity(v, n);
        }
        set_capacity(&mut self.homotopic, h);
        set_capacity(&mut self.scratch.homotopic, h);
        for s in &mut self.comps {
            s.chol.set_capacity_rows(rows);
            set_capacity(&mut s.alpha, rows);
            for p in &mut s.pairs {
                set_capacity(&mut p.rows, rows);
            }
        }
    }

    /// Forget every measurement and return to the prior (keeping the buffers).
    pub fn reset(&mut self) {
        let model = Arc::clone(&self.model);
        self.measurements.clear();
        self.gammas.clear();
        self.obs.clear();
        for s in &mut self.comps {
            s.chol.clear();
            s.alpha.clear();
            s.log_lik = 0.0;
            s.log_detect = 0.0;
            for p in &mut s.pairs {
                p.t = NO_TIME;
                p.rows.clear();
            }
        }
        self.rho.clone_from(&PartialSignature::new());
        self.ood = false;
        // The class prior is a validated distribution, so the empty word is always compatible.
        self.homotopic = homotopic_belief(model.class_prior(), model.classes(), &Word::empty())
            .unwrap_or_else(|| model.class_prior().to_vec());
        let mut lw = std::mem::take(&mut self.log_weights);
        self.terms_sum_into(None, &mut lw);
        self.log_weights = lw;
        let mut w = std::mem::take(&mut self.weights);
        if !normalise_into(&self.log_weights, &mut w) {
            w = model.prior_weights();
        }
        self.weights = w;
        self.clear_marginals();
    }

    /// Pre-allocate room for `detections` more detections (the per-component factors grow
    /// by two rows per detection; growth is amortised anyway, this only avoids reallocation
    /// in a time-critical step).
    pub fn reserve(&mut self, detections: usize) {
        for st in &mut self.comps {
            st.chol.reserve_rows(2 * detections);
            st.alpha.reserve(2 * detections);
            for p in &mut st.pairs {
                p.rows.reserve(2 * detections);
            }
        }
        self.obs.reserve(2 * detections);
        let k = self.model.n_components();
        self.gammas.reserve(k * detections);
        self.measurements.reserve(detections);
    }

    fn check_c(&self, c: usize) -> Result<(), BeliefError> {
        let n = self.model.n_components();
        if c >= n {
            return Err(BeliefError::ComponentOutOfRange { c, n });
        }
        Ok(())
    }

    fn check_t(&self, t: usize) -> Result<(), BeliefError> {
        let t_len = self.model.t_len();
        if t >= t_len {
            return Err(BeliefError::TimeOutOfRange { t, t_len });
        }
        Ok(())
    }

    /// The shared prior model.
    pub fn model(&self) -> &Arc<HomotopicModel> {
        &self.model
    }

    /// Normalised component weights (sum to 1, never NaN).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Unnormalised log weights (the sum of [`Belief::weight_terms`]); `-inf` for ruled-out
    /// components.
    pub fn log_weights(&self) -> &[f64] {
        &self.log_weights
    }

    /// The terms of the log weights.
    pub fn weight_terms(&self) -> WeightTerms {
        let comps = self.model.components();
        WeightTerms {
            log_weight_in_class: comps.iter().map(|c| c.weight_in_class.ln()).collect(),
            log_homotopic: comps.iter().map(|c| self.homotopic[c.class].ln()).collect(),
            log_likelihood: self.comps.iter().map(|s| s.log_lik).collect(),
            log_detection: self.comps.iter().map(|s| s.log_detect).collect(),
        }
    }

    /// The homotopic belief `p(h | rho_t)` over the classes (the last in-distribution one when
    /// `rho_t` is out of distribution). This is `b_rho` of the information gain.
    pub fn homotopic_belief(&self) -> &[f64] {
        &self.homotopic
    }

    /// Posterior class probabilities `sum_{c in h} w_c` (the class marginal of the mixture,
    /// which also weighs the trajectory evidence).
    pub fn class_belief(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.model.classes().len()];
        self.class_belief_into(&mut out);
        out
    }

    /// [`Belief::class_belief`] written into `out` (length: the number of classes; a longer
    /// `out` keeps zeros after them).
    pub fn class_belief_into(&self, out: &mut [f64]) {
        out.fill(0.0);
        for (comp, w) in self.model.components().iter().zip(&self.weights) {
            if let Some(o) = out.get_mut(comp.class) {
                *o += w;
            }
        }
    }

    /// The partial signature `rho_t` of the detections (reduced).
    pub fn rho(&self) -> &Word {
        self.rho.word()
    }

    /// The partial-signature tracker (last detection point and word).
    pub fn partial_signature(&self) -> &PartialSignature {
        &self.rho
    }

    /// True when `rho_t` is out of distribution (no class compatible).
    pub fn is_ood(&self) -> bool {
        self.ood
    }

    /// All measurements in arrival order.
    pub fn measurements(&self) -> &[Measurement] {
        &self.measurements
    }

    /// The detections `(t, z)` in arrival order.
    pub fn detections(&self) -> Vec<(usize, Point)> {
        self.measurements.iter().filter_map(|m| m.z.map(|z| (m.t, z))).collect()
    }

    /// Number of detections.
    pub fn n_detections(&self) -> usize {
        self.obs.len() / 2
    }

    /// `gamma_c` of every component stored when measurement `k` arrived.
    pub fn gammas(&self, k: usize) -> Option<&[f64]> {
        let n = self.model.n_components();
        self.gammas.get(k * n..(k + 1) * n)
    }

    /// Approximate heap bytes held by this belief (the shared model excluded).
    pub fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let per_comp: usize = self
            .comps
            .iter()
            .map(|s| {
                s.chol.heap_bytes()
                    + s.alpha.capacity() * f
                    + s.pairs.iter().map(|p| p.rows.capacity() * 2 * f).sum::<usize>()
            })
            .sum();
        let scratch = (self.scratch.terms.capacity()
            + self.scratch.gammas.capacity()
            + self.scratch.log_weights.capacity()
            + self.scratch.weights.capacity()
            + self.scratch.homotopic.capacity())
            * f
            + self.scratch.rho_before.capacity() * std::mem::size_of::<i32>();
        let cache: usize = self
            .cache
            .iter()
            .filter_map(|c| c.get())
            .map(ComponentMarginals::heap_bytes)
            .sum();
        per_comp
            + scratch
            + self.window.capacity() * std::mem::size_of::<WindowMarginals>()
            + cache
            + self.measurements.capacity() * std::mem::size_of::<Measurement>()
            + (self.gammas.capacity() + self.homotopic.capacity() + 2 * self.weights.capacity()) * f
            + self.obs.capacity() * std::mem::size_of::<usize>()
            + self.cache.capacity() * std::mem::size_of::<OnceLock<ComponentMarginals>>()
            + self.mse.iter().map(MseCache::heap_bytes).sum::<usize>()
            + self.mse.capacity() * std::mem::size_of::<MseCache>()
            + self.comps.capacity() * std::mem::size_of::<ComponentState>()
    }
}
