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

use super::gaussian::{chol2, log_normal2, psd2, PackedCholesky, Sym2};
use super::vomp::homotopic_belief;
use super::{BeliefError, HomotopicModel};
use crate::homotopy::PartialSignature;
use crate::{Point, Word};

/// One measurement as recorded by the belief.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Robot position when measuring.
    pub robot: Point,
    /// Time index.
    pub t: usize,
    /// The detection, or `None` for a miss.
    pub z: Option<Point>,
    /// Noise variance per axis of a detection (0 for a miss).
    pub noise_var: f64,
    /// False when the measurement's detection term was left out of the weights (degenerate).
    pub in_weights: bool,
}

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
}

#[derive(Debug, Clone, Default)]
struct ComponentState {
    chol: PackedCholesky,
    alpha: Vec<f64>,
    log_lik: f64,
    log_detect: f64,
}

/// The online posterior over a pedestrian's trajectory (see the module documentation).
#[derive(Clone)]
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

/// Normalise log weights with log-sum-exp; `None` when no entry is finite.
fn normalise(lw: &[f64]) -> Option<Vec<f64>> {
    let m = lw
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return None;
    }
    let e: Vec<f64> = lw
        .iter()
        .map(|&v| if v.is_finite() { (v - m).exp() } else { 0.0 })
        .collect();
    let s: f64 = e.iter().sum();
    Some(e.into_iter().map(|v| v / s).collect())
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
        };
        b.reset();
        b
    }

    /// Forget every measurement and return to the prior.
    pub fn reset(&mut self) {
        let model = Arc::clone(&self.model);
        self.measurements.clear();
        self.gammas.clear();
        self.obs.clear();
        for s in &mut self.comps {
            *s = ComponentState::default();
        }
        self.rho = PartialSignature::new();
        self.ood = false;
        // The class prior is a validated distribution, so the empty word is always compatible.
        self.homotopic = homotopic_belief(model.class_prior(), model.classes(), &Word::empty())
            .unwrap_or_else(|| model.class_prior().to_vec());
        self.log_weights = self.terms_sum(&vec![0.0; model.n_components()]);
        self.weights = normalise(&self.log_weights).unwrap_or_else(|| model.prior_weights());
        for c in &mut self.cache {
            c.take();
        }
    }

    /// Pre-allocate room for `detections` more detections (the per-component factors grow
    /// by two rows per detection; growth is amortised anyway, this only avoids reallocation
    /// in a time-critical step).
    pub fn reserve(&mut self, detections: usize) {
        for st in &mut self.comps {
            st.chol.reserve_rows(2 * detections);
            st.alpha.reserve(2 * detections);
        }
        self.obs.reserve(2 * detections);
        let k = self.model.n_components();
        self.gammas.reserve(k * detections);
        self.measurements.reserve(detections);
    }

    /// Log weights from the stored sums plus `extra` per component (NaN treated as `-inf`).
    fn terms_sum(&self, extra: &[f64]) -> Vec<f64> {
        self.model
            .components()
            .iter()
            .zip(&self.comps)
            .zip(extra)
            .map(|((comp, st), e)| {
                let v = comp.weight_in_class.ln() + self.homotopic[comp.class].ln() + st.log_lik + st.log_detect + e;
                if v.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    v
                }
            })
            .collect()
    }

    /// Add the measurement taken by a robot at `robot` at time `t`: a detection `Some(z)` or a
    /// miss `None`. Conditions every component on a detection, recomputes the weights from all
    /// evidence and updates `rho` (see the module documentation).
    pub fn update(&mut self, robot: Point, t: usize, z: Option<Point>) -> Result<UpdateInfo, BeliefError> {
        let model = Arc::clone(&self.model);
        let t_len = model.t_len();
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
        let sensor = *model.sensor();
        let noise = z.map_or(0.0, |z| sensor.noise_var_at(robot, z));
        let d = model.dim();
        let tx = 2 * t;
        let n = self.obs.len();
        let k_comp = model.n_components();
        let mut terms = vec![0.0; k_comp];
        let mut gammas = vec![0.0; k_comp];
        let mut v = vec![[0.0f64; 2]; n];
        for (c, comp) in model.components().iter().enumerate() {
            let st = &mut self.comps[c];
            let cs = comp.cov.as_slice();
            let (c0, c1) = (&cs[tx * d..(tx + 1) * d], &cs[(tx + 1) * d..(tx + 2) * d]);
            for (vi, &o) in v.iter_mut().zip(&self.obs) {
                *vi = [c0[o], c1[o]];
            }
            st.chol.forward_solve2(&mut v);
            let mut m = [comp.mean[tx], comp.mean[tx + 1]];
            let mut p = [c0[tx], c1[tx], c1[tx + 1]];
            for (vi, &a) in v.iter().zip(&st.alpha) {
                m[0] += vi[0] * a;
                m[1] += vi[1] * a;
                p[0] -= vi[0] * vi[0];
                p[1] -= vi[0] * vi[1];
                p[2] -= vi[1] * vi[1];
            }
            let p = psd2(p);
            let lg = sensor.log_gamma(robot, m, p);
            let g = lg.exp();
            gammas[c] = g;
            terms[c] = if z.is_some() { lg } else { (-g).ln_1p() };
            if let Some(z) = z {
                let s = [p[0] + noise, p[1], p[2] + noise];
                let sd = noise.sqrt();
                let l = chol2(s).unwrap_or([sd, 0.0, sd]);
                let (ll, a) = log_normal2([z[0] - m[0], z[1] - m[1]], l);
                st.log_lik += ll;
                st.chol.push_rows2(&v, l);
                st.alpha.extend_from_slice(&a);
            }
        }
        let before = self.rho.word().clone();
        if let Some(zp) = z {
            self.obs.push(tx);
            self.obs.push(tx + 1);
            self.rho.push(model.scene(), zp);
        }
        let rho_changed = *self.rho.word() != before;
        match homotopic_belief(model.class_prior(), model.classes(), self.rho.word()) {
            Some(b) => {
                self.homotopic = b;
                self.ood = false;
            }
            None => self.ood = true,
        }
        let mut in_weights = true;
        let mut degenerate = false;
        let lw = self.terms_sum(&terms);
        if let Some(w) = normalise(&lw) {
            for (st, tm) in self.comps.iter_mut().zip(&terms) {
                st.log_detect += tm;
            }
            self.log_weights = lw;
            self.weights = w;
        } else {
            degenerate = true;
            in_weights = false;
            let lw = self.terms_sum(&vec![0.0; k_comp]);
            if let Some(w) = normalise(&lw) {
                self.log_weights = lw;
                self.weights = w;
            }
        }
        self.measurements.push(Measurement {
            robot,
            t,
            z,
            noise_var: noise,
            in_weights,
        });
        self.gammas.extend_from_slice(&gammas);
        // A miss changes only the weights: the components' posteriors, and so the cached
        // marginals, depend on the detections alone.
        if z.is_some() {
            for c in &mut self.cache {
                c.take();
            }
        }
        Ok(UpdateInfo {
            detected: z.is_some(),
            ood: self.ood,
            degenerate,
            rho: self.rho.word().clone(),
            rho_changed,
        })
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

    /// Compute the marginals of component `c` at every time (`O(k^2 T)`).
    fn compute_marginals(&self, c: usize) -> ComponentMarginals {
        let comp = &self.model.components()[c];
        let st = &self.comps[c];
        let d = self.model.dim();
        let t_len = self.model.t_len();
        let cs = comp.cov.as_slice();
        let n = self.obs.len();
        // W = L^{-1} Sigma_O: (row-major n x D); row i starts as column obs[i] of Sigma.
        let mut w = vec![0.0; n * d];
        for (i, &o) in self.obs.iter().enumerate() {
            w[i * d..(i + 1) * d].copy_from_slice(&cs[o * d..(o + 1) * d]);
        }
        st.chol.forward_solve_rows(&mut w, d);
        let mut mean: Vec<f64> = comp.mean.iter().copied().collect();
        for (i, &a) in st.alpha.iter().enumerate() {
            for (m, &wv) in mean.iter_mut().zip(&w[i * d..(i + 1) * d]) {
                *m += a * wv;
            }
        }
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
        ComponentMarginals {
            means: (0..t_len).map(|t| [mean[2 * t], mean[2 * t + 1]]).collect(),
            blocks,
            cross,
        }
    }

    /// Posterior marginals of component `c` at every time (computed on first use after an
    /// update, then cached).
    pub fn component_marginals(&self, c: usize) -> Result<&ComponentMarginals, BeliefError> {
        self.check_c(c)?;
        Ok(self.cache[c].get_or_init(|| self.compute_marginals(c)))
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
        let m = self.component_marginals(c)?;
        let (mu, s) = (m.mean(t), m.cov(t));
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
        let m = self.component_marginals(c)?;
        let (a, b, x) = (m.cov(t), m.cov(t + 1), m.cross(t));
        let (m0, m1) = (m.mean(t), m.mean(t + 1));
        #[rustfmt::skip]
        let cov = Matrix4::new(
            a[0], a[1], x[0], x[1],
            a[1], a[2], x[2], x[3],
            x[0], x[2], b[0], b[1],
            x[1], x[3], b[1], b[2],
        );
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
        Ok((Vector4::new(m0[0], m0[1], m1[0], m1[1]), cov))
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
        for (comp, w) in self.model.components().iter().zip(&self.weights) {
            out[comp.class] += w;
        }
        out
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
            .map(|s| s.chol.heap_bytes() + s.alpha.capacity() * f)
            .sum();
        let cache: usize = self
            .cache
            .iter()
            .filter_map(|c| c.get())
            .map(|m| m.means.capacity() * 2 * f + m.blocks.capacity() * 3 * f + m.cross.capacity() * 4 * f)
            .sum();
        per_comp
            + cache
            + self.measurements.capacity() * std::mem::size_of::<Measurement>()
            + (self.gammas.capacity() + self.homotopic.capacity() + 2 * self.weights.capacity()) * f
            + self.obs.capacity() * std::mem::size_of::<usize>()
            + self.cache.capacity() * std::mem::size_of::<OnceLock<ComponentMarginals>>()
            + self.comps.capacity() * std::mem::size_of::<ComponentState>()
    }
}
