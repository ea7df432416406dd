//! The update of the belief by one measurement (see the module documentation of
//! [`super`]): per component the predictive marginal of `y_t`, `gamma_c`, the likelihood term
//! and the grown factor, then `rho`, the homotopic belief and the weights recomputed from all
//! evidence, normalised with log-sum-exp (paper eqs. 4-5, 10-12).

use super::{Belief, UpdateInfo, MAX_COORD};
use crate::belief::conditioning::{extend_pair, innovation_factor, pair_marginal, pair_mean};
use crate::belief::gaussian::log_normal2;
use crate::belief::sensor::Measurement;
use crate::belief::truth_factors::TruthFactors;
use crate::belief::vomp::homotopic_belief_into;
use crate::belief::{BeliefError, HomotopicModel};
use crate::Point;

/// Normalise log weights with log-sum-exp into `out`; false (and `out` unspecified) when no
/// entry is finite.
pub(super) fn normalise_into(lw: &[f64], out: &mut Vec<f64>) -> bool {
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
    /// Log weights from the stored sums plus `extra` per component (0 when `None`; NaN
    /// treated as `-inf`), written into `out`.
    pub(super) fn terms_sum_into(&self, extra: Option<&[f64]>, out: &mut Vec<f64>) {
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
        let (mut terms, mut gammas) = self.scratch.take_zeroed(k_comp);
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
            self.clear_marginals();
        }
        UpdateFlags {
            ood: self.ood,
            degenerate,
            rho_changed,
        }
    }

    /// A detection `z_t = y` taken from `y` itself (noise `truth.noise`) after detections at
    /// `0 .. t - 1` of the same kind: [`Belief::update`] with the components' trajectory-free
    /// terms (the rows of the factor, the predictive covariances and the innovation factors)
    /// read from `truth`, so only the means, `gamma_c` and the likelihood are computed. The
    /// numbers are those of the update, which builds the same factor by the same operations.
    /// The components' factors are left empty: [`Belief::install_truth_factor`] sets them.
    pub(in crate::belief) fn detect_on_truth(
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
        let (mut terms, mut gammas) = self.scratch.take_zeroed(k_comp);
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
    pub(in crate::belief) fn install_truth_factor(&mut self, truth: &TruthFactors, n: usize) {
        for (st, f) in self.comps.iter_mut().zip(&truth.comps) {
            st.chol = f.chol.prefix(2 * n);
        }
    }
}
