//! A small stand-in belief for the env's unit tests: per-time independent Gaussians around
//! straight class prototypes, weights recomputed from all measurements.

use std::sync::Arc;

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::{EnvConfig, EnvShared, Posterior};
use crate::data::{DataSource, Dataset};
use crate::gain::{MixtureView, SensorModel};
use crate::homotopy::PartialSignature;
use crate::scene::{Point, Scene};
use crate::Word;

#[derive(Debug, Clone)]
struct Comp {
    class: usize,
    prior: f64,
    mean: Vec<Point>,
    var: Vec<f64>,
}

/// The stand-in belief.
#[derive(Debug, Clone)]
pub struct StubBelief {
    scene: Arc<Scene>,
    sensor: SensorModel,
    classes: Vec<Word>,
    comps: Vec<Comp>,
    post_var: Vec<Vec<f64>>,
    post_mean: Vec<Vec<Point>>,
    logw: Vec<f64>,
    weights: Vec<f64>,
    class_belief: Vec<f64>,
    homotopic: Vec<f64>,
    sig: PartialSignature,
}

fn line(y: f64, t_len: usize) -> Vec<Point> {
    (0..t_len)
        .map(|t| {
            [
                -9.5 + 19.0 * t as f64 / (t_len - 1) as f64,
                y + 0.3 * (t as f64 * 0.2).sin(),
            ]
        })
        .collect()
}

impl StubBelief {
    fn recompute(&mut self) {
        let m = self.logw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let s: f64 = self.logw.iter().map(|l| (l - m).exp()).sum();
        for (w, l) in self.weights.iter_mut().zip(&self.logw) {
            *w = (l - m).exp() / s;
        }
        self.class_belief.fill(0.0);
        for (c, w) in self.comps.iter().zip(&self.weights) {
            self.class_belief[c.class] += w;
        }
        let rho = self.sig.word();
        let n = self.classes.iter().filter(|h| rho.is_prefix_of(h)).count();
        if n > 0 {
            for (b, h) in self.homotopic.iter_mut().zip(&self.classes) {
                *b = if rho.is_prefix_of(h) { 1.0 / n as f64 } else { 0.0 };
            }
        }
    }
}

impl MixtureView for StubBelief {
    fn n_components(&self) -> usize {
        self.comps.len()
    }
    fn t_len(&self) -> usize {
        self.comps[0].mean.len()
    }
    fn weight(&self, c: usize) -> f64 {
        self.weights[c]
    }
    fn class_of(&self, c: usize) -> usize {
        self.comps[c].class
    }
    fn marginal(&self, c: usize, t: usize) -> (Vector2<f64>, Matrix2<f64>) {
        let m = self.post_mean[c][t];
        let v = self.post_var[c][t];
        (Vector2::new(m[0], m[1]), Matrix2::new(v, 0.1 * v, 0.1 * v, v))
    }
    fn joint(&self, c: usize, t: usize) -> (Vector4<f64>, Matrix4<f64>) {
        let (a, b) = (self.post_mean[c][t], self.post_mean[c][t + 1]);
        let (u, v) = (self.post_var[c][t], self.post_var[c][t + 1]);
        let k = 0.8 * (u * v).sqrt();
        let s = Matrix4::new(u, 0.0, k, 0.0, 0.0, u, 0.0, k, k, 0.0, v, 0.0, 0.0, k, 0.0, v);
        (Vector4::new(a[0], a[1], b[0], b[1]), s)
    }
    fn mse_block(&self, c: usize, t: usize) -> Matrix2<f64> {
        // Banded like `joint`: the marginal block squared plus 0.64 u v I per neighbour.
        let (_, s) = self.marginal(c, t);
        let var = &self.post_var[c];
        let u = var[t];
        let mut m = s * s;
        for n in [t.checked_sub(1), Some(t + 1).filter(|&n| n < var.len())]
            .into_iter()
            .flatten()
        {
            m += Matrix2::identity() * (0.64 * u * var[n]);
        }
        m
    }
}

impl Posterior for StubBelief {
    fn classes(&self) -> &[Word] {
        &self.classes
    }
    fn update(&mut self, robot: Point, t: usize, z: Option<Point>) -> Result<(), String> {
        for c in 0..self.comps.len() {
            let (mu, s) = self.marginal(c, t);
            let g =
                crate::gain::gamma(&self.sensor, Vector2::new(robot[0], robot[1]), mu, &s).clamp(1e-300, 1.0 - 1e-12);
            match z {
                None => self.logw[c] += (1.0 - g).ln(),
                Some(z) => {
                    let r = self
                        .sensor
                        .noise_var(((robot[0] - z[0]).powi(2) + (robot[1] - z[1]).powi(2)).sqrt());
                    let v = self.post_var[c][t] + r;
                    let e2 = (z[0] - mu[0]).powi(2) + (z[1] - mu[1]).powi(2);
                    self.logw[c] += g.ln() - e2 / (2.0 * v) - v.ln();
                    let k = self.post_var[c][t] / v;
                    let m = &mut self.post_mean[c][t];
                    m[0] += k * (z[0] - m[0]);
                    m[1] += k * (z[1] - m[1]);
                    self.post_var[c][t] *= 1.0 - k;
                }
            }
        }
        if let Some(z) = z {
            self.sig.push(&self.scene, z);
        }
        self.recompute();
        Ok(())
    }
    fn weights(&self) -> &[f64] {
        &self.weights
    }
    fn homotopic_belief(&self) -> &[f64] {
        &self.homotopic
    }
    fn class_belief_into(&self, out: &mut [f64]) {
        out.copy_from_slice(&self.class_belief);
    }
    fn rho(&self) -> &Word {
        self.sig.word()
    }
    fn ood(&self) -> bool {
        false
    }
    fn ground_truth_weights(&self, trajectory: &[Point]) -> Vec<f64> {
        let mut b = self.clone();
        for (t, y) in trajectory.iter().enumerate() {
            b.update(*y, t, Some(*y)).ok();
        }
        b.weights
    }
}

/// Shared state of a sim3 env over `n_per_class` trajectories per class of length `t_len`.
pub fn shared(config: EnvConfig, t_len: usize, n_per_class: usize) -> Arc<EnvShared<StubBelief>> {
    let scene = Arc::new(Scene::builtin("sim3").expect("sim3"));
    let ys = [-6.0, -1.0, 5.0];
    let classes: Vec<Word> = ys
        .iter()
        .map(|&y| scene.reduced_signature(&line(y, t_len)).expect("signature"))
        .collect();
    let mut comps = Vec::new();
    for (k, &y) in ys.iter().enumerate() {
        for j in 0..2 {
            comps.push(Comp {
                class: k,
                prior: 1.0 / 6.0,
                mean: line(y + 0.5 * j as f64, t_len),
                var: (0..t_len).map(|t| 4.0 + 0.2 * t as f64).collect(),
            });
        }
    }
    let k = comps.len();
    let mut prior = StubBelief {
        scene: scene.clone(),
        sensor: config.sensor,
        post_var: comps.iter().map(|c| c.var.clone()).collect(),
        post_mean: comps.iter().map(|c| c.mean.clone()).collect(),
        logw: comps.iter().map(|c| c.prior.ln()).collect(),
        weights: vec![0.0; k],
        class_belief: vec![0.0; classes.len()],
        homotopic: vec![0.0; classes.len()],
        classes: classes.clone(),
        comps,
        sig: PartialSignature::new(),
    };
    prior.recompute();
    let mut trajectories = Vec::new();
    let mut class_of = Vec::new();
    for (k, &y) in ys.iter().enumerate() {
        for j in 0..n_per_class {
            trajectories.push(line(y + 0.2 * j as f64, t_len));
            class_of.push(k);
        }
    }
    let data = Dataset {
        scene: "sim3".into(),
        t_len,
        trajectories,
        class_of,
        classes,
        source: DataSource::Synthetic,
        cleaning: Default::default(),
    };
    Arc::new(EnvShared::new(config, scene, prior, Arc::new(data)).expect("valid stub env"))
}
