//! The online [`Belief`] as the environment's [`Posterior`], and the shared state of an env
//! built from a fitted [`HomotopicModel`].

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use super::{EnvConfig, EnvError, EnvShared, Posterior};
use crate::belief::{homotopic_belief, Belief, HomotopicModel};
use crate::data::Dataset;
use crate::scene::Point;
use crate::Word;

/// Noise variance (m^2) of the ground-truth conditioning (the reference's `0.1 I`).
pub const GROUND_TRUTH_NOISE: f64 = 0.1;

/// Cholesky factors `L_c` of `Sigma_c + 0.1 I` and `ln det` of each component (`None` when
/// the factorisation fails), shared by the ground truths of all trajectories.
#[derive(Debug)]
pub struct GroundTruthFactors {
    factors: Vec<Option<(DMatrix<f64>, f64)>>,
}

impl GroundTruthFactors {
    fn new(model: &HomotopicModel) -> Self {
        let factors = model
            .components()
            .iter()
            .map(|comp| {
                let n = comp.cov.nrows();
                let s = &comp.cov + DMatrix::<f64>::identity(n, n) * GROUND_TRUTH_NOISE;
                s.cholesky().map(|c| {
                    let l = c.unpack();
                    let log_det = 2.0 * l.diagonal().iter().map(|d| d.ln()).sum::<f64>();
                    (l, log_det)
                })
            })
            .collect();
        GroundTruthFactors { factors }
    }
}

impl Posterior for Belief {
    fn classes(&self) -> &[Word] {
        self.model().classes()
    }
    fn update(&mut self, robot: Point, t: usize, z: Option<Point>) -> Result<(), String> {
        self.update_in_place(robot, t, z).map(|_| ()).map_err(|e| e.to_string())
    }
    fn prepare(&mut self, t: usize, all_components: bool) {
        self.prepare_window(t, !all_components);
    }
    fn weights(&self) -> &[f64] {
        Belief::weights(self)
    }
    fn homotopic_belief(&self) -> &[f64] {
        Belief::homotopic_belief(self)
    }
    fn class_belief_into(&self, out: &mut [f64]) {
        out.fill(0.0);
        for (comp, w) in self.model().components().iter().zip(Belief::weights(self)) {
            if let Some(o) = out.get_mut(comp.class) {
                *o += w;
            }
        }
    }
    fn rho(&self) -> &Word {
        Belief::rho(self)
    }
    fn ood(&self) -> bool {
        self.is_ood()
    }
    type GroundTruth = GroundTruthFactors;

    fn ground_truth_prepare(&self) -> GroundTruthFactors {
        GroundTruthFactors::new(self.model())
    }

    /// The reference's ground-truth mixture (SPEC section 8): every component conditioned on
    /// all `T` points of the trajectory with noise `0.1 I`, and the classes weighted by the
    /// homotopic belief of the trajectory's full (reduced) signature `h_full`:
    /// `ln w*_c = ln w_{c|h} + ln p(h_c | h_full) + ln N(y; mu_c, Sigma_c + 0.1 I)`, normalised.
    /// The trajectory is complete, so `p(h | h_full)` is 1 for the class equal to `h_full`;
    /// when no class equals it, the prefix rule of the online belief is used, and when no
    /// class is compatible either, the class prior.
    fn ground_truth_weights(&self, prepared: &GroundTruthFactors, trajectory: &[Point]) -> Vec<f64> {
        let model = self.model();
        let y = DVector::from_iterator(2 * trajectory.len(), trajectory.iter().flat_map(|p| [p[0], p[1]]));
        let h_full = model.scene().reduced_signature(trajectory).unwrap_or_default();
        let classes = model.classes();
        let hom: Vec<f64> = if classes.contains(&h_full) {
            classes.iter().map(|h| if *h == h_full { 1.0 } else { 0.0 }).collect()
        } else {
            homotopic_belief(model.class_prior(), classes, &h_full).unwrap_or_else(|| model.class_prior().to_vec())
        };
        let lw: Vec<f64> = model
            .components()
            .iter()
            .zip(&prepared.factors)
            .map(|(comp, f)| match f {
                Some((l, log_det)) if y.len() == comp.mean.len() => {
                    let e = &y - &comp.mean;
                    let v = l
                        .solve_lower_triangular(&e)
                        .unwrap_or_else(|| DVector::from_element(e.len(), f64::INFINITY));
                    let ll = -0.5 * v.norm_squared() - 0.5 * log_det;
                    let v = comp.weight_in_class.ln() + hom.get(comp.class).copied().unwrap_or(0.0).ln() + ll;
                    if v.is_nan() {
                        f64::NEG_INFINITY
                    } else {
                        v
                    }
                }
                _ => f64::NEG_INFINITY,
            })
            .collect();
        let m = lw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !m.is_finite() {
            return Belief::weights(self).to_vec();
        }
        let e: Vec<f64> = lw.iter().map(|v| (v - m).exp()).collect();
        let s: f64 = e.iter().sum();
        e.into_iter().map(|v| v / s).collect()
    }

    fn heap_bytes(&self) -> usize {
        Belief::heap_bytes(self)
    }
}

impl EnvShared<Belief> {
    /// Shared state of envs over `data` (a split) with the fitted `model`. The simulated sensor
    /// of `config` is replaced by the model's, so the measurements and the belief agree.
    pub fn from_model(mut config: EnvConfig, model: Arc<HomotopicModel>, data: Arc<Dataset>) -> Result<Self, EnvError> {
        config.sensor = *model.sensor();
        let scene = Arc::new(model.scene().clone());
        let prior = Belief::new(model);
        EnvShared::new(config, scene, prior, data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{Component, SensorParams, Vomp, VompConfig};
    use crate::scene::Scene;

    /// Two straight-line classes in sim3 (below all obstacles, and over obstacle 2 only).
    fn model(t_len: usize) -> HomotopicModel {
        let scene = Scene::builtin("sim3").unwrap();
        let line = |y: f64| -> Vec<Point> {
            (0..t_len)
                .map(|t| [-9.0 + 18.0 * t as f64 / (t_len - 1) as f64, y])
                .collect()
        };
        let (a, b) = (line(-6.0), line(-1.0));
        let classes = vec![
            scene.reduced_signature(&a).unwrap(),
            scene.reduced_signature(&b).unwrap(),
        ];
        let words = vec![classes[0].clone(), classes[0].clone(), classes[1].clone()];
        let vomp = Vomp::fit(&words, scene.n_obstacles(), VompConfig::default()).unwrap();
        let d = 2 * t_len;
        let cov = |s: f64| {
            DMatrix::from_fn(d, d, |i, j| {
                let (ti, tj) = ((i / 2) as f64, (j / 2) as f64);
                if i % 2 == j % 2 {
                    s * (-(ti - tj).powi(2) / 8.0).exp() + if i == j { 0.05 } else { 0.0 }
                } else {
                    0.0
                }
            })
        };
        let flat = |p: &[Point], dy: f64| DVector::from_iterator(d, p.iter().flat_map(|q| [q[0], q[1] + dy]));
        let comps = vec![
            Component {
                class: 0,
                weight_in_class: 0.6,
                mean: flat(&a, 0.0),
                cov: cov(1.0),
            },
            Component {
                class: 0,
                weight_in_class: 0.4,
                mean: flat(&a, 0.8),
                cov: cov(2.0),
            },
            Component {
                class: 1,
                weight_in_class: 1.0,
                mean: flat(&b, 0.0),
                cov: cov(1.5),
            },
        ];
        HomotopicModel::from_parts(scene, t_len, classes, vomp, comps, SensorParams::default()).unwrap()
    }

    #[test]
    fn ground_truth_weights_match_a_dense_oracle() {
        let t_len = 6;
        let m = Arc::new(model(t_len));
        let b = Belief::new(m.clone());
        let prep = b.ground_truth_prepare();
        let traj: Vec<Point> = (0..t_len)
            .map(|t| {
                [
                    -9.0 + 18.0 * t as f64 / (t_len - 1) as f64,
                    -5.7 + 0.1 * (t as f64).sin(),
                ]
            })
            .collect();
        let got = b.ground_truth_weights(&prep, &traj);
        // Oracle: dense inverse and determinant; the trajectory is of class 0, so class 1 gets
        // homotopic weight 0.
        let y = DVector::from_iterator(2 * t_len, traj.iter().flat_map(|p| [p[0], p[1]]));
        let lw: Vec<f64> = m
            .components()
            .iter()
            .map(|c| {
                let s = &c.cov + DMatrix::<f64>::identity(2 * t_len, 2 * t_len) * 0.1;
                let e = &y - &c.mean;
                let q = (e.transpose() * s.clone().try_inverse().unwrap() * &e)[(0, 0)];
                let hom = if c.class == 0 { 1.0f64 } else { 0.0 };
                c.weight_in_class.ln() + hom.ln() - 0.5 * q - 0.5 * s.determinant().ln()
            })
            .collect();
        let mx = lw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let z: f64 = lw.iter().map(|v| (v - mx).exp()).sum();
        for (g, l) in got.iter().zip(&lw) {
            assert!((g - (l - mx).exp() / z).abs() < 1e-10, "{got:?} vs {lw:?}");
        }
        assert_eq!(got[2], 0.0);
        assert!(got[0] > got[1]);
    }
}
