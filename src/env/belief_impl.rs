//! The online [`Belief`] as the environment's [`Posterior`], and the shared state of an env
//! built from a fitted [`HomotopicModel`].

use std::sync::Arc;

use super::{EnvConfig, EnvError, EnvShared, Posterior};
use crate::belief::{ground_truth_belief, Belief, HomotopicModel};
use crate::data::Dataset;
use crate::scene::Point;
use crate::Word;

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
        Belief::class_belief_into(self, out);
    }
    fn rho(&self) -> &Word {
        Belief::rho(self)
    }
    fn ood(&self) -> bool {
        self.is_ood()
    }
    /// The ground truth of [`crate::belief::ground_truth_belief`] (the model conditioned on
    /// every point of the trajectory, docs/DESIGN.md section "Metrics"), the same as the
    /// experiment's. Falls back to the prior's weights if the conditioning fails, which a
    /// trajectory the env accepted (finite, of length T) does not make it do.
    fn ground_truth_weights(&self, trajectory: &[Point]) -> Vec<f64> {
        match ground_truth_belief(self.model(), trajectory) {
            Ok(b) => Belief::weights(&b).to_vec(),
            Err(_) => self.model().prior_weights(),
        }
    }

    fn set_capacity(&mut self, detections: usize, measurements: usize) {
        Belief::set_capacity(self, detections, measurements);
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
    use nalgebra::{DMatrix, DVector};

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
    fn ground_truth_weights_are_those_of_the_experiment() {
        let t_len = 6;
        let m = Arc::new(model(t_len));
        let b = Belief::new(m.clone());
        let traj: Vec<Point> = (0..t_len)
            .map(|t| {
                [
                    -9.0 + 18.0 * t as f64 / (t_len - 1) as f64,
                    -5.7 + 0.1 * (t as f64).sin(),
                ]
            })
            .collect();
        let got = b.ground_truth_weights(&traj);
        let want = ground_truth_belief(&m, &traj).unwrap();
        assert_eq!(got, Belief::weights(&want));
        // The trajectory is of class 0: class 1 (compatible with the trajectory's signature as a
        // prefix, so not ruled out) gets almost nothing, and the closer component of class 0
        // wins.
        assert!(got[2] < 1e-6, "{got:?}");
        assert!(got[0] > got[1]);
        assert!((got.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
}
