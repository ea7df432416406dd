//! The online [`Belief`] as the environment's [`Posterior`], and the shared state of an env
//! built from a fitted [`HomotopicModel`].

use std::sync::Arc;

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::{EnvConfig, EnvError, EnvShared, Posterior};
use crate::belief::{Belief, DetectionModel, HomotopicModel, SensorParams};
use crate::data::Dataset;
use crate::gain::{MixtureView, SensorModel};
use crate::scene::Point;
use crate::Word;

/// Noise variance (m^2) of the ground-truth conditioning (the reference's `0.1 I`).
pub const GROUND_TRUTH_NOISE: f64 = 0.1;

impl MixtureView for Belief {
    fn n_components(&self) -> usize {
        self.model().n_components()
    }
    fn t_len(&self) -> usize {
        self.model().t_len()
    }
    fn weight(&self, c: usize) -> f64 {
        self.weights().get(c).copied().unwrap_or(0.0)
    }
    fn class_of(&self, c: usize) -> usize {
        self.model().components().get(c).map_or(0, |k| k.class)
    }
    fn marginal(&self, c: usize, t: usize) -> (Vector2<f64>, Matrix2<f64>) {
        Belief::marginal(self, c, t).unwrap_or_else(|_| (Vector2::zeros(), Matrix2::identity()))
    }
    fn joint(&self, c: usize, t: usize) -> (Vector4<f64>, Matrix4<f64>) {
        Belief::joint(self, c, t).unwrap_or_else(|_| (Vector4::zeros(), Matrix4::identity()))
    }
}

impl Posterior for Belief {
    fn classes(&self) -> &[Word] {
        self.model().classes()
    }
    fn update(&mut self, robot: Point, t: usize, z: Option<Point>) -> Result<(), String> {
        Belief::update(self, robot, t, z).map(|_| ()).map_err(|e| e.to_string())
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
    /// The model conditioned on every point of `trajectory` as a detection with noise
    /// `0.1 I` (the reference's ground-truth mixture), taken from the point itself.
    fn ground_truth_weights(&self, trajectory: &[Point]) -> Vec<f64> {
        let mut model = (**self.model()).clone();
        let sensor = SensorParams {
            sigma0_sq: GROUND_TRUTH_NOISE,
            alpha: 0.0,
            ..*model.sensor()
        };
        if model.set_sensor(sensor).is_err() {
            return Belief::weights(self).to_vec();
        }
        let mut b = Belief::new(Arc::new(model));
        for (t, y) in trajectory.iter().enumerate() {
            if b.update(*y, t, Some(*y)).is_err() {
                break;
            }
        }
        Belief::weights(&b).to_vec()
    }
    fn heap_bytes(&self) -> usize {
        Belief::heap_bytes(self)
    }
}

/// The gain module's view of the model's sensor (Gaussian detection, eqs. 2, 9, 10).
pub fn sensor_model(p: &SensorParams) -> SensorModel {
    SensorModel {
        peak: p.amplitude,
        range: p.range,
        alpha: p.alpha,
        sigma0_sq: p.sigma0_sq,
    }
}

impl EnvShared<Belief> {
    /// Shared state of envs over `data` (a split) with the fitted `model`. The simulated sensor
    /// of `config` is replaced by the model's, so the measurements and the belief agree; the
    /// model's detection must be the Gaussian one (eq. 9).
    pub fn from_model(mut config: EnvConfig, model: Arc<HomotopicModel>, data: Arc<Dataset>) -> Result<Self, EnvError> {
        let p = model.sensor();
        if p.detection != DetectionModel::Gaussian {
            return Err(EnvError::InvalidConfig {
                field: "sensor.detection",
                value: format!("{:?}", p.detection),
                reason: "the env simulates the Gaussian detection model (eq. 9)".into(),
            });
        }
        config.sensor = sensor_model(p);
        let scene = Arc::new(model.scene().clone());
        let prior = Belief::new(model);
        EnvShared::new(config, scene, prior, data)
    }
}
