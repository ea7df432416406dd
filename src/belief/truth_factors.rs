//! The trajectory-free part of the ground truth (see [`super::truth`], "Cost"): per component
//! the factor `L` of `Sigma + sigma0^2 I` with the coordinates in detection order, the
//! predictive covariances `P_t` of `y_t` given `y_0 .. y_{t-1}` and the factors of
//! `P_t + sigma0^2 I`, computed by the update's own operations ([`TruthFactors`], `O(K T^3)`),
//! and the model's lazy cache of them and of the all-times marginal pieces ([`TruthCache`]).

use std::sync::Arc;

use super::component::Component;
use super::conditioning::{full_pair, innovation_factor, marginal_pieces, pair_cov, MarginalPieces};
use super::gaussian::{PackedCholesky, Sym2};
use super::memo::Memo;
use super::sensor::SensorParams;

/// The trajectory-free part of one component's ground truth.
#[derive(Debug)]
pub(super) struct ComponentTruth {
    /// The factor of `Sigma + sigma0^2 I` with the coordinates in detection order (`2T` rows).
    pub(super) chol: PackedCholesky,
    /// `P_t`, the covariance of `y_t` given `y_0 .. y_{t-1}` (PSD-projected as in the update).
    pub(super) pred: Vec<Sym2>,
    /// The factor of `P_t + sigma0^2 I` the update uses.
    pub(super) innov: Vec<Sym2>,
}

/// The trajectory-free part of the ground truth of every component of a model.
#[derive(Debug)]
pub(super) struct TruthFactors {
    /// The noise variance of a detection taken at the target (`sigma0^2`).
    pub(super) noise: f64,
    pub(super) comps: Vec<ComponentTruth>,
}

impl TruthFactors {
    /// Compute them for `components` (trajectory length `t_len`) under `sensor` with the
    /// operations of [`super::Belief::update`].
    fn compute(components: &[Component], sensor: &SensorParams, t_len: usize) -> TruthFactors {
        let noise = sensor.noise_var(0.0);
        let d = 2 * t_len;
        let comps = components
            .iter()
            .map(|comp| {
                let cs = comp.cov.as_slice();
                let mut chol = PackedCholesky::new();
                chol.reserve_rows(d);
                let mut rows = Vec::with_capacity(d);
                let mut pred = Vec::with_capacity(t_len);
                let mut innov = Vec::with_capacity(t_len);
                for t in 0..t_len {
                    full_pair(&chol, cs, d, t, &mut rows);
                    let p = pair_cov(comp, d, t, &rows);
                    let l = innovation_factor(p, noise);
                    chol.push_rows2(&rows, l);
                    pred.push(p);
                    innov.push(l);
                }
                ComponentTruth { chol, pred, innov }
            })
            .collect();
        TruthFactors { noise, comps }
    }
}

/// The model's kept ground-truth factors (computed on first use; a clone of the model shares
/// them, a new sensor drops them). Not part of the model's value: it compares equal always and
/// is not saved.
#[derive(Default, Clone, PartialEq, Debug)]
pub(crate) struct TruthCache {
    factors: Memo<TruthFactors>,
    marginals: Memo<[MarginalPieces]>,
}

impl TruthCache {
    /// The factors of `components` (trajectory length `t_len`) under `sensor`, computed on
    /// first use.
    pub(super) fn factors(&self, components: &[Component], sensor: &SensorParams, t_len: usize) -> &TruthFactors {
        self.factors
            .get_or_init(|| Arc::new(TruthFactors::compute(components, sensor, t_len)))
    }

    /// The [`MarginalPieces`] of every component given all `2T` coordinates, computed on first
    /// use.
    pub(super) fn marginals(&self, components: &[Component], sensor: &SensorParams, t_len: usize) -> &[MarginalPieces] {
        self.marginals.get_or_init(|| {
            let f = self.factors(components, sensor, t_len);
            let obs: Vec<usize> = (0..2 * t_len).collect();
            components
                .iter()
                .zip(&f.comps)
                .map(|(comp, ct)| marginal_pieces(comp, &ct.chol, &obs, t_len))
                .collect()
        })
    }
}
