//! One tracked target: its belief and the realised gain of a measurement of it.
//!
//! The single env holds one [`TargetBelief`], the multi-target env one per target; both pay the same
//! reward for a measurement (docs/DESIGN.md section 10.2), computed here only:
//!
//! * homotopic: `KL(b_new || b_old) = sum_h b_new(h) ln(b_new(h) / max(b_old(h), 1e-12))`
//!   of the class belief (the realised counterpart of eqs. 6-8);
//! * metric: the growth of `I = sum_c w_c I_c`, where a detection at time t from x adds
//!   `1/2 ln det(I + P_c,t / r)` to `I_c` (eq. 14, matrix determinant lemma);
//! * trajectory: the homotopic reward plus `mu` times the growth of `D = sum_c w_c D_c`,
//!   `D_c` the reduction of the trajectory's mean squared error `1/T tr P_c` that the
//!   detections brought under component c: a detection at time t adds
//!   `1/T tr((P_c,t + r I)^-1 M_c,t)` ([`crate::gain::metric::mse_reduction`]). The gain's
//!   cost per measurement is the planner's; in the env `measurement_cost` plays its part;
//! * hybrid and gated: the kind's coefficients ([`crate::gain::GainKind::coefficients`]).

use super::{EnvError, EnvShared, Posterior};
use crate::belief::gaussian::set_capacity;
use crate::gain::homotopic::letter_kls;
use crate::gain::kind::gain_slice_into;
use crate::gain::metric::{gaussian_mi, mse_reduction};
use crate::scene::Point;

/// Floor of the old class probability inside the homotopic reward's logarithm.
const KL_FLOOR: f64 = 1e-12;

/// Detections a belief keeps room for across a reset. After every reset its buffers hold
/// exactly this room (and one measurement per step), whatever earlier episodes needed, so the
/// memory of a long run does not creep up with the longest episode seen: episodes with at
/// most this many detections allocate nothing, longer ones grow the buffers while they run and
/// give the excess back at the next reset. The paper's policies take 4-14 measurements an
/// episode; 20 covers them (about 320 KiB per env with the 39 components of ATC).
pub const RETAINED_DETECTIONS: usize = 20;

/// A target's belief and the scratch of its reward and gain map.
#[derive(Debug, Clone)]
pub struct TargetBelief<B: Posterior> {
    belief: B,
    info: Vec<f64>,
    mse_info: Vec<f64>,
    kls: Vec<(i32, f64)>,
    /// The homotopic belief and partial signature `kls` was computed from (it depends on
    /// nothing else, and both change only when a detection changes `rho`).
    kls_of: (Vec<f64>, Vec<i32>),
    old_class: Vec<f64>,
    class_belief: Vec<f64>,
}

impl<B: Posterior> TargetBelief<B> {
    /// A track at the prior of `shared`.
    pub fn new(shared: &EnvShared<B>) -> Self {
        let k = shared.prior.n_components();
        let h = shared.prior.classes().len();
        TargetBelief {
            belief: shared.prior.clone(),
            info: vec![0.0; k],
            mse_info: vec![0.0; k],
            kls: Vec::with_capacity(2 * shared.scene.n_obstacles()),
            kls_of: (Vec::with_capacity(h), Vec::new()),
            old_class: vec![0.0; h],
            class_belief: vec![0.0; h],
        }
    }

    /// Back to the prior for episodes of `t_len` steps, the buffers set to the fixed room of
    /// [`RETAINED_DETECTIONS`] detections.
    pub fn reset(&mut self, prior: &B, t_len: usize) {
        self.belief.clone_from(prior);
        let room = RETAINED_DETECTIONS.min(t_len);
        self.belief.set_capacity(room, t_len);
        // The letters of the last `rho` (grown to the longest word so far): forgotten, so the
        // letter informations are recomputed for the new belief and the room is fixed too.
        self.kls_of.0.clear();
        self.kls_of.1.clear();
        set_capacity(&mut self.kls_of.1, room);
        self.info.fill(0.0);
        self.mse_info.fill(0.0);
    }

    /// The belief.
    pub fn belief(&self) -> &B {
        &self.belief
    }

    /// The class marginal as of the last [`TargetBelief::prepare_obs`].
    pub fn class_belief(&self) -> &[f64] {
        &self.class_belief
    }

    /// Condition on the measurement `z` taken at `t` from `robot` and return its realised
    /// (uncosted) gain (see the module docs).
    pub fn update(&mut self, shared: &EnvShared<B>, robot: Point, t: usize, z: Option<Point>) -> Result<f64, EnvError> {
        let sensor = &shared.config.sensor;
        let kind = shared.gain_kind();
        let (metric, homotopic, mse) = (kind.uses_metric(), kind.uses_letters(), kind.uses_mse());
        let mut old_total = 0.0;
        let mut old_mse = 0.0;
        if metric || mse {
            self.belief.prepare(t, true);
            old_total = weighted_sum(self.belief.weights(), &self.info);
            old_mse = weighted_sum(self.belief.weights(), &self.mse_info);
            if let Some(z) = z {
                let r = sensor.noise_var(((robot[0] - z[0]).powi(2) + (robot[1] - z[1]).powi(2)).sqrt());
                let t_len = shared.t_len() as f64;
                for c in 0..self.info.len() {
                    let (_, p) = self.belief.marginal(c, t);
                    if metric {
                        self.info[c] += gaussian_mi(&p, r);
                    }
                    if mse {
                        self.mse_info[c] += mse_reduction(&p, &self.belief.mse_block(c, t), r) / t_len;
                    }
                }
            }
        }
        let mut open = true;
        if homotopic {
            self.old_class.copy_from_slice(self.belief.homotopic_belief());
            self.refresh_kls(shared);
            open = crate::gain::kind::class_open(&self.kls);
        }
        self.belief
            .update(robot, t, z)
            .map_err(|reason| EnvError::Belief { t, reason })?;
        let growth = if metric {
            weighted_sum(self.belief.weights(), &self.info) - old_total
        } else {
            0.0
        };
        let mse_growth = if mse {
            weighted_sum(self.belief.weights(), &self.mse_info) - old_mse
        } else {
            0.0
        };
        // The realised gain has the kind's coefficients: `alpha = KL`, `beta` the metric weight,
        // `delta` the trajectory weight.
        let coef = kind.coefficients(1.0, open, || {
            self.belief
                .homotopic_belief()
                .iter()
                .zip(&self.old_class)
                .filter(|(&p, _)| p > 0.0)
                .map(|(&p, &q)| p * (p / q.max(KL_FLOOR)).ln())
                .sum::<f64>()
                .max(0.0)
        });
        let mut reward = coef.alpha;
        if metric {
            reward += coef.beta * growth;
        }
        if mse {
            reward += coef.delta * mse_growth;
        }
        Ok(reward)
    }

    /// Bring the letter informations `kls` up to date with the belief (recomputed only when
    /// the homotopic belief or `rho` changed).
    fn refresh_kls(&mut self, shared: &EnvShared<B>) {
        let (hom, rho) = (self.belief.homotopic_belief(), self.belief.rho().letters());
        if self.kls_of.0 != hom || self.kls_of.1 != rho || self.kls_of.0.is_empty() {
            letter_kls(
                shared.prior.classes(),
                hom,
                self.belief.rho(),
                shared.scene.n_obstacles(),
                &mut self.kls,
            );
            self.kls_of.0.clear();
            self.kls_of.0.extend_from_slice(hom);
            self.kls_of.1.clear();
            self.kls_of.1.extend_from_slice(rho);
        }
    }

    /// Get ready to be observed at time `t`: the class marginal, and, when `gain` is given
    /// (length of the grid), the unnormalised expected-gain map of sensing at `t + 1` on the
    /// full grid written into it (all 0 at t = T - 1).
    pub fn prepare_obs(&mut self, shared: &EnvShared<B>, t: usize, gain: Option<&mut [f64]>) {
        self.belief.prepare(t, false);
        if let Some(gain) = gain {
            if t + 1 < shared.t_len() {
                if shared.gain_kind().uses_letters() {
                    self.refresh_kls(shared);
                }
                gain_slice_into(
                    &self.belief,
                    &shared.scene.rays,
                    &shared.config.sensor,
                    shared.gain_kind(),
                    &self.kls,
                    t + 1,
                    &shared.cells,
                    &shared.points,
                    gain,
                );
            } else {
                gain.fill(0.0);
            }
        }
        self.belief.class_belief_into(&mut self.class_belief);
    }

    /// The unnormalised expected-gain heatcube of the times `t + 1 .. T - 1` on the full grid,
    /// written into `cube` (`cube[tau * n + c]`, `n` the grid's size; the other times are left
    /// as they are): one [`gain_slice_into`] per time, so slice `t + 1` is the gain map of
    /// [`TargetBelief::prepare_obs`] at `t`.
    pub fn gain_cube_into(&mut self, shared: &EnvShared<B>, t: usize, cube: &mut [f64]) {
        let kind = shared.gain_kind();
        if kind.uses_letters() {
            self.refresh_kls(shared);
        }
        let n = shared.scene.grid.len();
        for tau in t + 1..shared.t_len() {
            self.belief.prepare(tau - 1, false);
            gain_slice_into(
                &self.belief,
                &shared.scene.rays,
                &shared.config.sensor,
                kind,
                &self.kls,
                tau,
                &shared.cells,
                &shared.points,
                &mut cube[tau * n..(tau + 1) * n],
            );
        }
    }

    /// Heap bytes held by this track.
    pub fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        self.belief.heap_bytes()
            + (self.old_class.capacity()
                + self.class_belief.capacity()
                + self.info.capacity()
                + self.mse_info.capacity())
                * f
            + self.kls.capacity() * std::mem::size_of::<(i32, f64)>()
            + self.kls_of.0.capacity() * f
            + self.kls_of.1.capacity() * std::mem::size_of::<i32>()
    }
}

/// `sum_c w_c v_c`: a per-component quantity (information, MSE reduction) averaged under the
/// component weights `w`.
fn weighted_sum(w: &[f64], v: &[f64]) -> f64 {
    w.iter().zip(v).map(|(w, v)| w * v).sum()
}
