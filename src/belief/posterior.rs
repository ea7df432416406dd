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

use std::sync::{Arc, OnceLock};

/// Largest coordinate magnitude (m) a measurement or robot position may have: beyond it the
/// squares and products of the update could overflow to infinity and then NaN.
pub const MAX_COORD: f64 = 1e150;

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::gaussian::{chol2, log_normal2, psd2, set_capacity, PackedCholesky, Sym2};
use super::sensor::Measurement;
use super::truth::TruthFactors;
use super::vomp::{homotopic_belief, homotopic_belief_into};
use super::{BeliefError, HomotopicModel};
use crate::homotopy::PartialSignature;
use crate::{Point, Word};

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

/// Posterior marginals of one component at every time.
#[derive(Debug, Clone, PartialEq)]
pub struct ComponentMarginals {
    means: Vec<Point>,
    blocks: Vec<Sym2>,
    cross: Vec<[f64; 4]>,
}

impl ComponentMarginals {
    /// Posterior means of all `T` positions.
    pub fn means(&self) -> &[Point] {
        &self.means
    }

    /// Posterior mean at `t` (panics if `t >= T`).
    #[inline]
    pub fn mean(&self, t: usize) -> Point {
        self.means[t]
    }

    /// Posterior 2 x 2 covariance at `t` as `[var_x, cov_xy, var_y]` (panics if `t >= T`).
    #[inline]
    pub fn cov(&self, t: usize) -> Sym2 {
        self.blocks[t]
    }

    /// Posterior cross-covariance of `y_t` and `y_{t+1}` as
    /// `[c(x_t, x_{t+1}), c(x_t, y_{t+1}), c(y_t, x_{t+1}), c(y_t, y_{t+1})]` (panics if `t + 1 >= T`).
    #[inline]
    pub fn cross(&self, t: usize) -> [f64; 4] {
        self.cross[t]
    }

    /// Mean and 4 x 4 covariance of `(x_t, y_t, x_{t+1}, y_{t+1})` as stored (not projected to
    /// PSD; [`Belief::joint`] does that), panics if `t + 1 >= T`.
    pub fn joint(&self, t: usize) -> (Vector4<f64>, Matrix4<f64>) {
        joint_of(
            (self.mean(t), self.mean(t + 1)),
            (self.cov(t), self.cov(t + 1), self.cross(t)),
        )
    }
}

/// The joint of two consecutive times from the means `(m_t, m_{t+1})` and the blocks
/// `(cov_t, cov_{t+1}, cross_t)` (layouts of [`ComponentMarginals::cov`] and
/// [`ComponentMarginals::cross`]).
fn joint_of((m0, m1): (Point, Point), (a, b, x): (Sym2, Sym2, [f64; 4])) -> (Vector4<f64>, Matrix4<f64>) {
    #[rustfmt::skip]
    let cov = Matrix4::new(
        a[0], a[1], x[0], x[1],
        a[1], a[2], x[2], x[3],
        x[0], x[2], b[0], b[1],
        x[1], x[3], b[1], b[2],
    );
    (Vector4::new(m0[0], m0[1], m1[0], m1[1]), cov)
}

/// No time (an empty column pair).
const NO_TIME: usize = usize::MAX;

/// The two whitened columns `W_c[:, 2t..2t+2] = L_c^{-1} Sigma_c,O (2t, 2t+1)` of one time `t`,
/// solved for the first `rows.len()` observed coordinates. The factor grows by rows, so a
/// detection only adds rows to solve (`O(k)`), never invalidates the solved ones.
#[derive(Debug, Default)]
struct ColumnPair {
    t: usize,
    rows: Vec<[f64; 2]>,
}

/// A copy of `v` with room for `extra` more entries.
fn clone_with_room<T: Clone>(v: &[T], extra: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len() + extra);
    out.extend_from_slice(v);
    out
}

impl Clone for ColumnPair {
    /// With room for one more detection (two rows), like every per-component buffer of a
    /// cloned belief.
    fn clone(&self) -> Self {
        ColumnPair {
            t: self.t,
            rows: clone_with_room(&self.rows, 2),
        }
    }

    fn clone_from(&mut self, src: &Self) {
        self.t = src.t;
        self.rows.clone_from(&src.rows);
    }
}

/// Posterior marginals of one component at the times `(t, t + 1)` of the step window.
#[derive(Debug, Clone, Copy)]
struct WindowMarginals {
    /// The window's first time (`NO_TIME`: none, or out of date).
    t: usize,
    means: [Point; 2],
    blocks: [Sym2; 2],
    cross: [f64; 4],
}

impl Default for WindowMarginals {
    fn default() -> Self {
        WindowMarginals {
            t: NO_TIME,
            means: [[0.0; 2]; 2],
            blocks: [[0.0; 3]; 2],
            cross: [0.0; 4],
        }
    }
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

/// Gather the prior covariances `Sigma (2t, o), Sigma (2t + 1, o)` of the observed coordinates
/// `obs[start..]` onto `rows` and finish the solve. The entries are read from columns `2t` and
/// `2t + 1` of the column-major `cs` (dimension `d`): two contiguous columns that the next
/// step's window reads again, where column `o` would cost one cache line per observation. The
/// model's covariances are exactly symmetric ([`super::HomotopicModel::make_symmetric`]), so
/// the values equal those of the all-times cache, which copies column `o`.
fn extend_pair(chol: &PackedCholesky, pair: &mut ColumnPair, cs: &[f64], d: usize, obs: &[usize], t: usize) {
    if pair.t != t {
        pair.t = t;
        pair.rows.clear();
    }
    let start = pair.rows.len();
    if start < obs.len() {
        pair.rows.extend(
            obs[start..]
                .iter()
                .map(|&o| [cs[2 * t * d + o], cs[(2 * t + 1) * d + o]]),
        );
        chol.forward_solve2_from(&mut pair.rows, start);
    }
}

/// Posterior mean and (PSD-projected) 2 x 2 covariance of `y_t` from its whitened columns:
/// `mu_t + W_t^T alpha` and `Sigma_tt - W_t^T W_t`, in one pass over the rows (the update's
/// hot loop), by the operations of [`pair_mean`] and [`pair_cov`] (each sum is its own chain,
/// so the numbers are theirs).
fn pair_marginal(comp: &super::Component, d: usize, t: usize, rows: &[[f64; 2]], alpha: &[f64]) -> (Point, Sym2) {
    let cs = comp.cov.as_slice();
    let tx = 2 * t;
    let mut m = [comp.mean[tx], comp.mean[tx + 1]];
    let mut p = [cs[tx * d + tx], cs[(tx + 1) * d + tx], cs[(tx + 1) * d + tx + 1]];
    for (vi, &a) in rows.iter().zip(alpha) {
        m[0] += vi[0] * a;
        m[1] += vi[1] * a;
        p[0] -= vi[0] * vi[0];
        p[1] -= vi[0] * vi[1];
        p[2] -= vi[1] * vi[1];
    }
    (m, psd2(p))
}

/// `mu_t + W_t^T alpha` from the whitened columns `(W_t[i, 0], W_t[i, 1])` of time `t`, summed
/// in row order.
#[inline]
pub(super) fn pair_mean(
    comp: &super::Component,
    t: usize,
    rows: impl Iterator<Item = (f64, f64)>,
    alpha: &[f64],
) -> Point {
    let tx = 2 * t;
    let mut m = [comp.mean[tx], comp.mean[tx + 1]];
    for ((vx, vy), &a) in rows.zip(alpha) {
        m[0] += vx * a;
        m[1] += vy * a;
    }
    m
}

/// `Sigma_tt - W_t^T W_t`, projected to PSD, from the whitened columns of time `t`.
#[inline]
pub(super) fn pair_cov(comp: &super::Component, d: usize, t: usize, rows: &[[f64; 2]]) -> Sym2 {
    let cs = comp.cov.as_slice();
    let tx = 2 * t;
    let mut p = [cs[tx * d + tx], cs[(tx + 1) * d + tx], cs[(tx + 1) * d + tx + 1]];
    for vi in rows {
        p[0] -= vi[0] * vi[0];
        p[1] -= vi[0] * vi[1];
        p[2] -= vi[1] * vi[1];
    }
    psd2(p)
}

/// The Cholesky factor of a detection's `P + R` (`R = noise I`): `chol2`, or `sqrt(noise) I`
/// when `P + R` is not numerically positive definite.
#[inline]
pub(super) fn innovation_factor(p: Sym2, noise: f64) -> Sym2 {
    let s = [p[0] + noise, p[1], p[2] + noise];
    let sd = noise.sqrt();
    chol2(s).unwrap_or([sd, 0.0, sd])
}

/// The whitened columns of time `t` of a factor built by detections at `0, 1, .., t - 1` in
/// order (observed coordinates `0 .. 2t`), solved from scratch as [`extend_pair`] solves them.
pub(super) fn full_pair(chol: &PackedCholesky, cs: &[f64], d: usize, t: usize, rows: &mut Vec<[f64; 2]>) {
    rows.clear();
    rows.extend((0..2 * t).map(|o| [cs[2 * t * d + o], cs[(2 * t + 1) * d + o]]));
    chol.forward_solve2_from(rows, 0);
}

/// Posterior cross-covariance of `y_t` and `y_{t+1}` from their whitened columns `a`, `b`.
fn pair_cross(comp: &super::Component, d: usize, t: usize, a: &[[f64; 2]], b: &[[f64; 2]]) -> [f64; 4] {
    let cs = comp.cov.as_slice();
    let at = |r: usize, col: usize| cs[col * d + r];
    let tx = 2 * t;
    let mut x4 = [at(tx, tx + 2), at(tx, tx + 3), at(tx + 1, tx + 2), at(tx + 1, tx + 3)];
    for (u, v) in a.iter().zip(b) {
        x4[0] -= u[0] * v[0];
        x4[1] -= u[0] * v[1];
        x4[2] -= u[1] * v[0];
        x4[3] -= u[1] * v[1];
    }
    x4
}

/// The parts of a component's all-times marginals that do not depend on the measured values,
/// given the factor `L` of its observed coordinates `obs`: `W = L^{-1} Sigma_O,:` (row-major,
/// `obs.len() x 2T`), the 2 x 2 blocks `Sigma_tt - W_t^T W_t` (PSD-projected) and the cross
/// blocks of consecutive times.
#[derive(Debug)]
pub(super) struct MarginalPieces {
    pub(super) w: Vec<f64>,
    pub(super) blocks: Vec<Sym2>,
    pub(super) cross: Vec<[f64; 4]>,
}

/// `W = L^{-1} Sigma_O` (row-major `|obs| x D`) of `comp` with the factor `chol` of the
/// coordinates `obs`: row `i` starts as column `obs[i]` of `Sigma` and is forward-solved.
fn whitened_rows(comp: &super::Component, chol: &PackedCholesky, obs: &[usize]) -> Vec<f64> {
    let cs = comp.cov.as_slice();
    let d = comp.cov.nrows();
    let mut w = vec![0.0; obs.len() * d];
    for (i, &o) in obs.iter().enumerate() {
        w[i * d..(i + 1) * d].copy_from_slice(&cs[o * d..(o + 1) * d]);
    }
    chol.forward_solve_rows(&mut w, d);
    w
}

/// [`MarginalPieces`] of `comp` with the factor `chol` of the coordinates `obs` (`O(k^2 T)`).
pub(super) fn marginal_pieces(
    comp: &super::Component,
    chol: &PackedCholesky,
    obs: &[usize],
    t_len: usize,
) -> MarginalPieces {
    let d = 2 * t_len;
    let cs = comp.cov.as_slice();
    let n = obs.len();
    let w = whitened_rows(comp, chol, obs);
    let at = |r: usize, col: usize| cs[col * d + r];
    let mut blocks: Vec<Sym2> = (0..t_len)
        .map(|t| [at(2 * t, 2 * t), at(2 * t, 2 * t + 1), at(2 * t + 1, 2 * t + 1)])
        .collect();
    let mut cross: Vec<[f64; 4]> = (0..t_len - 1)
        .map(|t| {
            [
                at(2 * t, 2 * t + 2),
                at(2 * t, 2 * t + 3),
                at(2 * t + 1, 2 * t + 2),
                at(2 * t + 1, 2 * t + 3),
            ]
        })
        .collect();
    for i in 0..n {
        let row = &w[i * d..(i + 1) * d];
        for (t, b) in blocks.iter_mut().enumerate() {
            let (x, y) = (row[2 * t], row[2 * t + 1]);
            b[0] -= x * x;
            b[1] -= x * y;
            b[2] -= y * y;
        }
        for (t, x4) in cross.iter_mut().enumerate() {
            let (x0, y0, x1, y1) = (row[2 * t], row[2 * t + 1], row[2 * t + 2], row[2 * t + 3]);
            x4[0] -= x0 * x1;
            x4[1] -= x0 * y1;
            x4[2] -= y0 * x1;
            x4[3] -= y0 * y1;
        }
    }
    for b in &mut blocks {
        *b = psd2(*b);
    }
    MarginalPieces { w, blocks, cross }
}

/// Posterior means `mu + W^T alpha` of every time (`W` of [`marginal_pieces`], summed in row
/// order).
fn posterior_means(comp: &super::Component, w: &[f64], alpha: &[f64]) -> Vec<Point> {
    let d = comp.mean.len();
    let mut mean: Vec<f64> = comp.mean.iter().copied().collect();
    for (i, &a) in alpha.iter().enumerate() {
        for (m, &wv) in mean.iter_mut().zip(&w[i * d..(i + 1) * d]) {
            *m += a * wv;
        }
    }
    (0..d / 2).map(|t| [mean[2 * t], mean[2 * t + 1]]).collect()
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
    /// Per component, `M_t = sum_s P_ts P_st` for every time (see [`Belief::mse_block`]).
    mse: Vec<OnceLock<Vec<Sym2>>>,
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
        self.mse.resize_with(src.mse.len(), OnceLock::new);
        for (dst, s) in self.mse.iter_mut().zip(&src.mse) {
            match s.get() {
                Some(m) => *dst = OnceLock::from(m.clone()),
                None => {
                    dst.take();
                }
            }
        }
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

/// Normalise log weights with log-sum-exp into `out`; false (and `out` unspecified) when no
/// entry is finite.
fn normalise_into(lw: &[f64], out: &mut Vec<f64>) -> bool {
    let m = lw
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return false;
    }
    out.clear();
    out.extend(lw.iter().map(|&v| if v.is_finite() { (v - m).exp() } else { 0.0 }));
    let s: f64 = out.iter().sum();
    for v in out.iter_mut() {
        *v /= s;
    }
    true
}

/// What an update did, without the partial signature (see [`UpdateInfo`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct UpdateFlags {
    pub ood: bool,
    pub degenerate: bool,
    pub rho_changed: bool,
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
            mse: (0..k).map(|_| OnceLock::new()).collect(),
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
        for c in &mut self.cache {
            c.take();
        }
        for c in &mut self.mse {
            c.take();
        }
        for w in &mut self.window {
            w.t = NO_TIME;
        }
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

    /// Log weights from the stored sums plus `extra` per component (0 when `None`; NaN
    /// treated as `-inf`), written into `out`.
    fn terms_sum_into(&self, extra: Option<&[f64]>, out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            self.model
                .components()
                .iter()
                .zip(&self.comps)
                .enumerate()
                .map(|(c, (comp, st))| {
                    let e = extra.map_or(0.0, |x| x[c]);
                    let v =
                        comp.weight_in_class.ln() + self.homotopic[comp.class].ln() + st.log_lik + st.log_detect + e;
                    if v.is_nan() {
                        f64::NEG_INFINITY
                    } else {
                        v
                    }
                }),
        );
    }

    /// Add the measurement taken by a robot at `robot` at time `t`: a detection `Some(z)` or a
    /// miss `None`. Conditions every component on a detection, recomputes the weights from all
    /// evidence and updates `rho` (see the module documentation).
    pub fn update(&mut self, robot: Point, t: usize, z: Option<Point>) -> Result<UpdateInfo, BeliefError> {
        let f = self.update_in_place(robot, t, z)?;
        Ok(UpdateInfo {
            detected: z.is_some(),
            ood: f.ood,
            degenerate: f.degenerate,
            rho: self.rho.word().clone(),
            rho_changed: f.rho_changed,
        })
    }

    /// [`Belief::update`] without building the [`UpdateInfo`] (no allocation once the buffers
    /// have grown).
    pub(crate) fn update_in_place(
        &mut self,
        robot: Point,
        t: usize,
        z: Option<Point>,
    ) -> Result<UpdateFlags, BeliefError> {
        self.check_measurement(robot, t, z)?;
        let model: &HomotopicModel = &self.model;
        let sensor = *model.sensor();
        let noise = z.map_or(0.0, |z| sensor.noise_var_at(robot, z));
        let d = model.dim();
        let k_comp = model.n_components();
        let mut terms = std::mem::take(&mut self.scratch.terms);
        let mut gammas = std::mem::take(&mut self.scratch.gammas);
        terms.clear();
        terms.resize(k_comp, 0.0);
        gammas.clear();
        gammas.resize(k_comp, 0.0);
        for (c, comp) in model.components().iter().enumerate() {
            let st = &mut self.comps[c];
            // v = L^{-1} Sigma_O,t: the whitened columns of time t (kept for the step window).
            extend_pair(&st.chol, &mut st.pairs[t & 1], comp.cov.as_slice(), d, &self.obs, t);
            let v = &st.pairs[t & 1].rows;
            let (m, p) = pair_marginal(comp, d, t, v, &st.alpha);
            let lg = sensor.log_gamma(robot, m, p);
            let g = lg.exp();
            gammas[c] = g;
            terms[c] = if z.is_some() { lg } else { (-g).ln_1p() };
            if let Some(z) = z {
                let l = innovation_factor(p, noise);
                let (ll, a) = log_normal2([z[0] - m[0], z[1] - m[1]], l);
                st.log_lik += ll;
                st.chol.push_rows2(v, l);
                st.alpha.extend_from_slice(&a);
            }
        }
        Ok(self.finish_update(robot, t, z, terms, gammas))
    }

    /// The checks of a measurement (time range and order, finite and bounded coordinates).
    fn check_measurement(&self, robot: Point, t: usize, z: Option<Point>) -> Result<(), BeliefError> {
        let t_len = self.model.t_len();
        if t >= t_len {
            return Err(BeliefError::TimeOutOfRange { t, t_len });
        }
        if !(robot[0].is_finite() && robot[1].is_finite()) {
            return Err(BeliefError::NonFinite {
                what: "robot",
                value: robot,
            });
        }
        if let Some(z) = z {
            if !(z[0].is_finite() && z[1].is_finite()) {
                return Err(BeliefError::NonFinite {
                    what: "measurement",
                    value: z,
                });
            }
        }
        for (what, p) in [("robot", Some(robot)), ("measurement", z)] {
            if let Some(value) = p.filter(|p| p[0].abs() > MAX_COORD || p[1].abs() > MAX_COORD) {
                return Err(BeliefError::TooLarge { what, value });
            }
        }
        if let Some(last) = self.measurements.last() {
            if t < last.t {
                return Err(BeliefError::TimeOrder { t, last: last.t });
            }
        }
        Ok(())
    }

    /// Everything of an update once the components' terms of the measurement (`terms`,
    /// `gammas`, one per component) are known: `rho`, the homotopic belief, the weights, the
    /// records and the caches.
    fn finish_update(
        &mut self,
        robot: Point,
        t: usize,
        z: Option<Point>,
        terms: Vec<f64>,
        gammas: Vec<f64>,
    ) -> UpdateFlags {
        let model: &HomotopicModel = &self.model;
        let tx = 2 * t;
        let mut rho_changed = false;
        if let Some(zp) = z {
            self.scratch.rho_before.clone_from(&self.rho.word().0);
            self.obs.push(tx);
            self.obs.push(tx + 1);
            self.rho.push(model.scene(), zp);
            rho_changed = self.rho.word().letters() != self.scratch.rho_before.as_slice();
        }
        // The homotopic belief depends on rho alone.
        if rho_changed {
            let mut b = std::mem::take(&mut self.scratch.homotopic);
            if homotopic_belief_into(model.class_prior(), model.classes(), self.rho.word(), &mut b) {
                std::mem::swap(&mut self.homotopic, &mut b);
                self.ood = false;
            } else {
                self.ood = true;
            }
            self.scratch.homotopic = b;
        }
        let mut degenerate = false;
        let mut lw = std::mem::take(&mut self.scratch.log_weights);
        let mut w = std::mem::take(&mut self.scratch.weights);
        self.terms_sum_into(Some(&terms), &mut lw);
        if normalise_into(&lw, &mut w) {
            for (st, tm) in self.comps.iter_mut().zip(&terms) {
                st.log_detect += tm;
            }
            std::mem::swap(&mut self.log_weights, &mut lw);
            std::mem::swap(&mut self.weights, &mut w);
        } else {
            degenerate = true;
            self.terms_sum_into(None, &mut lw);
            if normalise_into(&lw, &mut w) {
                std::mem::swap(&mut self.log_weights, &mut lw);
                std::mem::swap(&mut self.weights, &mut w);
            }
        }
        self.scratch.log_weights = lw;
        self.scratch.weights = w;
        self.measurements.push(Measurement { t, robot, z });
        self.gammas.extend_from_slice(&gammas);
        self.scratch.terms = terms;
        self.scratch.gammas = gammas;
        // A miss changes only the weights: the components' posteriors, and so the cached
        // marginals, depend on the detections alone.
        if z.is_some() {
            for c in &mut self.cache {
                c.take();
            }
            for c in &mut self.mse {
                c.take();
            }
            for w in &mut self.window {
                w.t = NO_TIME;
            }
        }
        UpdateFlags {
            ood: self.ood,
            degenerate,
            rho_changed,
        }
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

    /// Compute the marginals of component `c` at every time (`O(k^2 T)`): all of
    /// `W = L^{-1} Sigma_O,:` at once, in the arithmetic order of the update and the step window
    /// (so every path gives the same numbers).
    fn compute_marginals(&self, c: usize) -> ComponentMarginals {
        let comp = &self.model.components()[c];
        let st = &self.comps[c];
        let pieces = marginal_pieces(comp, &st.chol, &self.obs, self.model.t_len());
        ComponentMarginals {
            means: posterior_means(comp, &pieces.w, &st.alpha),
            blocks: pieces.blocks,
            cross: pieces.cross,
        }
    }

    /// A detection `z_t = y` taken from `y` itself (noise `truth.noise`) after detections at
    /// `0 .. t - 1` of the same kind: [`Belief::update`] with the components' trajectory-free
    /// terms (the rows of the factor, the predictive covariances and the innovation factors)
    /// read from `truth`, so only the means, `gamma_c` and the likelihood are computed. The
    /// numbers are those of the update, which builds the same factor by the same operations.
    /// The components' factors are left empty: [`Belief::install_truth_factor`] sets them.
    pub(super) fn detect_on_truth(
        &mut self,
        y: Point,
        t: usize,
        truth: &TruthFactors,
    ) -> Result<UpdateFlags, BeliefError> {
        self.check_measurement(y, t, Some(y))?;
        debug_assert_eq!(self.obs.len(), 2 * t);
        let model: &HomotopicModel = &self.model;
        let sensor = *model.sensor();
        debug_assert_eq!(sensor.noise_var_at(y, y).to_bits(), truth.noise.to_bits());
        let k_comp = model.n_components();
        let mut terms = std::mem::take(&mut self.scratch.terms);
        let mut gammas = std::mem::take(&mut self.scratch.gammas);
        terms.clear();
        terms.resize(k_comp, 0.0);
        gammas.clear();
        gammas.resize(k_comp, 0.0);
        let tx = 2 * t;
        for ((c, comp), f) in model.components().iter().enumerate().zip(&truth.comps) {
            let st = &mut self.comps[c];
            let (rx, ry) = (&f.chol.row(tx)[..tx], &f.chol.row(tx + 1)[..tx]);
            let m = pair_mean(comp, t, rx.iter().copied().zip(ry.iter().copied()), &st.alpha);
            let p = f.pred[t];
            let lg = sensor.log_gamma(y, m, p);
            gammas[c] = lg.exp();
            terms[c] = lg;
            let (ll, a) = log_normal2([y[0] - m[0], y[1] - m[1]], f.innov[t]);
            st.log_lik += ll;
            st.alpha.extend_from_slice(&a);
        }
        Ok(self.finish_update(y, t, Some(y), terms, gammas))
    }

    /// Set every component's factor to the first `2 n` rows of `truth`'s (after
    /// [`Belief::detect_on_truth`] at `0 .. n - 1`).
    pub(super) fn install_truth_factor(&mut self, truth: &TruthFactors, n: usize) {
        for (st, f) in self.comps.iter_mut().zip(&truth.comps) {
            st.chol = f.chol.prefix(2 * n);
        }
    }

    /// Fill the all-times marginal cache from the trajectory-free `pieces` of every component
    /// (those of [`marginal_pieces`] for this belief's factor and observed coordinates), as
    /// [`Belief::compute_marginals`] would compute them.
    pub(super) fn install_marginals(&self, pieces: &[MarginalPieces]) {
        for ((c, comp), p) in self.model.components().iter().enumerate().zip(pieces) {
            let m = ComponentMarginals {
                means: posterior_means(comp, &p.w, &self.comps[c].alpha),
                blocks: p.blocks.clone(),
                cross: p.cross.clone(),
            };
            let _ = self.cache[c].set(m);
        }
    }

    /// Compute the marginals at `t` and `t + 1` and their cross-covariance (the step window:
    /// what one env step reads) of every component, or only of those with a weight above 0
    /// when `weighted_only` (the others add nothing to a gain and are not the MAP component).
    /// Costs `O(k^2)` per component for a new time and `O(k)` for the rows a detection added.
    /// [`Belief::marginal`] and [`Belief::joint`] read the window until the next detection;
    /// other (component, time) pairs fall back to the all-times cache. Does nothing for
    /// `t >= T`.
    pub fn prepare_window(&mut self, t: usize, weighted_only: bool) {
        let model: &HomotopicModel = &self.model;
        let t_len = model.t_len();
        if t >= t_len {
            return;
        }
        let d = model.dim();
        let next = t + 1 < t_len;
        for (c, comp) in model.components().iter().enumerate() {
            if self.window[c].t == t || (weighted_only && self.weights[c] <= 0.0) {
                continue;
            }
            let st = &mut self.comps[c];
            let cs = comp.cov.as_slice();
            extend_pair(&st.chol, &mut st.pairs[t & 1], cs, d, &self.obs, t);
            if next {
                extend_pair(&st.chol, &mut st.pairs[(t + 1) & 1], cs, d, &self.obs, t + 1);
            }
            let w = &mut self.window[c];
            let a = &st.pairs[t & 1].rows;
            let (m0, b0) = pair_marginal(comp, d, t, a, &st.alpha);
            w.means[0] = m0;
            w.blocks[0] = b0;
            if next {
                let b = &st.pairs[(t + 1) & 1].rows;
                let (m1, b1) = pair_marginal(comp, d, t + 1, b, &st.alpha);
                w.means[1] = m1;
                w.blocks[1] = b1;
                w.cross = pair_cross(comp, d, t, a, b);
            }
            w.t = t;
        }
    }

    /// Mean and covariance of `y_t` under `c` from the step window, if it holds `t`.
    #[inline]
    fn window_marginal(&self, c: usize, t: usize) -> Option<(Point, Sym2)> {
        let w = &self.window[c];
        let w0 = w.t;
        if w0 == NO_TIME {
            None
        } else if t == w0 {
            Some((w.means[0], w.blocks[0]))
        } else if t == w0 + 1 && t < self.model.t_len() {
            Some((w.means[1], w.blocks[1]))
        } else {
            None
        }
    }

    /// Posterior marginals of component `c` at every time (computed on first use after an
    /// update, then cached).
    pub fn component_marginals(&self, c: usize) -> Result<&ComponentMarginals, BeliefError> {
        self.check_c(c)?;
        Ok(self.cache[c].get_or_init(|| self.compute_marginals(c)))
    }

    /// `M_t = sum_s Cov(y_t, y_s) Cov(y_s, y_t)` under component `c`'s posterior: the `t`-th
    /// 2 x 2 diagonal block of `P_c^2`, `P_c = Sigma_c - W^T W` the posterior covariance of the
    /// whole trajectory (`W = L^-1 Sigma_c,O` over the detected coordinates `O`). A detection
    /// of `y_t` with noise `v I` lowers `tr P_c` by `tr((P_c,tt + v I)^-1 M_t)`
    /// ([`crate::gain::metric::mse_reduction`]). Computed for every time on first use after a
    /// detection (`O(|O| D^2)`), then cached.
    pub fn mse_block(&self, c: usize, t: usize) -> Result<Matrix2<f64>, BeliefError> {
        self.check_t(t)?;
        self.check_c(c)?;
        let b = self.mse[c].get_or_init(|| self.compute_mse_blocks(c))[t];
        Ok(Matrix2::new(b[0], b[1], b[1], b[2]))
    }

    fn compute_mse_blocks(&self, c: usize) -> Vec<Sym2> {
        let comp = &self.model.components()[c];
        let st = &self.comps[c];
        let d = self.model.dim();
        let t_len = self.model.t_len();
        let cs = comp.cov.as_slice();
        let n = self.obs.len();
        let w = whitened_rows(comp, &st.chol, &self.obs);
        // P = Sigma - W^T W, column-major like Sigma (symmetric, so rows read the same).
        let mut p = cs.to_vec();
        for i in 0..n {
            let row = &w[i * d..(i + 1) * d];
            for (j, &wj) in row.iter().enumerate() {
                if wj == 0.0 {
                    continue;
                }
                let col = &mut p[j * d..(j + 1) * d];
                for (pk, &wk) in col.iter_mut().zip(row) {
                    *pk -= wj * wk;
                }
            }
        }
        (0..t_len)
            .map(|t| {
                let (x, y) = (&p[2 * t * d..(2 * t + 1) * d], &p[(2 * t + 1) * d..(2 * t + 2) * d]);
                let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
                [dot(x, x), dot(x, y), dot(y, y)]
            })
            .collect()
    }

    /// Compute and cache the marginals of every component now.
    pub fn prepare_marginals(&self) {
        for c in 0..self.model.n_components() {
            self.cache[c].get_or_init(|| self.compute_marginals(c));
        }
    }

    /// Posterior mean and 2 x 2 covariance of `y_t` under component `c`.
    pub fn marginal(&self, c: usize, t: usize) -> Result<(Vector2<f64>, Matrix2<f64>), BeliefError> {
        self.check_t(t)?;
        self.check_c(c)?;
        let (mu, s) = match self.window_marginal(c, t) {
            Some(v) => v,
            None => {
                let m = self.component_marginals(c)?;
                (m.mean(t), m.cov(t))
            }
        };
        Ok((Vector2::new(mu[0], mu[1]), Matrix2::new(s[0], s[1], s[1], s[2])))
    }

    /// Posterior mean and 4 x 4 covariance of `(x_t, y_t, x_{t+1}, y_{t+1})` under component `c`
    /// (needs `t + 1 < T`). Projected to the nearest PSD matrix if rounding made it indefinite.
    pub fn joint(&self, c: usize, t: usize) -> Result<(Vector4<f64>, Matrix4<f64>), BeliefError> {
        self.check_t(t)?;
        if t + 1 >= self.model.t_len() {
            return Err(BeliefError::NoNextTime {
                t,
                t_len: self.model.t_len(),
            });
        }
        self.check_c(c)?;
        let w = &self.window[c];
        let (mean, cov) = match w.t {
            w0 if w0 == t => joint_of((w.means[0], w.means[1]), (w.blocks[0], w.blocks[1], w.cross)),
            _ => self.component_marginals(c)?.joint(t),
        };
        let cov = if nalgebra::Cholesky::new(cov).is_some() {
            cov
        } else {
            let mut e = nalgebra::SymmetricEigen::new(cov);
            for l in e.eigenvalues.iter_mut() {
                *l = l.max(0.0);
            }
            let r = e.recompose();
            (r + r.transpose()) * 0.5
        };
        Ok((mean, cov))
    }

    /// Posterior means of component `c` at all `T` times.
    pub fn posterior_means(&self, c: usize) -> Result<&[Point], BeliefError> {
        Ok(self.component_marginals(c)?.means())
    }

    /// Posterior mean and covariance of every component at time `t`.
    pub fn marginals_at(&self, t: usize) -> Result<Vec<(Point, Sym2)>, BeliefError> {
        self.check_t(t)?;
        (0..self.model.n_components())
            .map(|c| {
                let m = self.component_marginals(c)?;
                Ok((m.mean(t), m.cov(t)))
            })
            .collect()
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
            .map(|m| m.means.capacity() * 2 * f + m.blocks.capacity() * 3 * f + m.cross.capacity() * 4 * f)
            .sum();
        per_comp
            + scratch
            + self.window.capacity() * std::mem::size_of::<WindowMarginals>()
            + cache
            + self.measurements.capacity() * std::mem::size_of::<Measurement>()
            + (self.gammas.capacity() + self.homotopic.capacity() + 2 * self.weights.capacity()) * f
            + self.obs.capacity() * std::mem::size_of::<usize>()
            + self.cache.capacity() * std::mem::size_of::<OnceLock<ComponentMarginals>>()
            + self
                .mse
                .iter()
                .filter_map(|m| m.get())
                .map(|m| m.capacity() * 3 * f)
                .sum::<usize>()
            + self.mse.capacity() * std::mem::size_of::<OnceLock<Vec<Sym2>>>()
            + self.comps.capacity() * std::mem::size_of::<ComponentState>()
    }
}
