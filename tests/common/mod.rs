//! Synthetic data and models shared by the integration tests and the benches.
#![allow(dead_code)]

pub mod atc;
pub mod optw;
pub mod support;

use std::collections::BTreeMap;

use hig_env::belief::{Component, HomotopicModel, SensorParams, Vomp, VompConfig};
use hig_env::data::{DataSource, Dataset};
use hig_env::{Point, Scene, Word};
use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Noisy left-to-right walks across `sim3` (straight lines from x = -10 to x = 10 with a
/// smooth random bend and small jitter), labelled by their reduced signature. Classes with
/// fewer than `min_count` walks are dropped; classes are sorted by word.
pub fn sim3_walks(n: usize, t_len: usize, min_count: usize, seed: u64) -> Dataset {
    let scene = Scene::builtin("sim3").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut by_class: BTreeMap<Word, Vec<Vec<Point>>> = BTreeMap::new();
    for _ in 0..n {
        let y0 = rng.random_range(-8.0..8.0);
        let y1 = rng.random_range(-8.0..8.0);
        let amp = rng.random_range(-1.5..1.5);
        let phase = rng.random_range(0.0..std::f64::consts::TAU);
        let traj: Vec<Point> = (0..t_len)
            .map(|i| {
                let s = i as f64 / (t_len - 1) as f64;
                let jx: f64 = StandardNormal.sample(&mut rng);
                let jy: f64 = StandardNormal.sample(&mut rng);
                [
                    -10.0 + 20.0 * s + 0.03 * jx,
                    y0 + (y1 - y0) * s + amp * (std::f64::consts::PI * s).sin() * (phase.cos() + 1.0) + 0.03 * jy,
                ]
            })
            .collect();
        let h = scene.reduced_signature(&traj).unwrap();
        by_class.entry(h).or_default().push(traj);
    }
    let mut ds = Dataset {
        scene: "sim3".into(),
        t_len,
        trajectories: Vec::new(),
        class_of: Vec::new(),
        classes: Vec::new(),
        source: DataSource::Synthetic,
        cleaning: Default::default(),
    };
    for (h, trajs) in by_class {
        if trajs.len() < min_count {
            continue;
        }
        let k = ds.classes.len();
        ds.classes.push(h);
        for t in trajs {
            ds.trajectories.push(t);
            ds.class_of.push(k);
        }
    }
    ds
}

/// The 13 class words used by [`synthetic_model`].
pub fn thirteen_words() -> Vec<Word> {
    [
        vec![],
        vec![1],
        vec![2],
        vec![3],
        vec![1, 2],
        vec![2, 3],
        vec![1, 3],
        vec![1, 2, 3],
        vec![-1],
        vec![1, -2],
        vec![2, -3],
        vec![1, 2, -3],
        vec![-2, 3],
    ]
    .into_iter()
    .map(Word)
    .collect()
}

/// A `sim3` model with `n_classes` (<= 13) classes and `n_c` components each, built directly:
/// straight-line means and squared-exponential covariances (random scales and length scales
/// per component) with a 1e-6 ridge, so the 2T x 2T covariances are as ill-conditioned as
/// fitted ones.
pub fn synthetic_model(n_classes: usize, n_c: usize, t_len: usize, seed: u64) -> HomotopicModel {
    let scene = Scene::builtin("sim3").unwrap();
    let classes: Vec<Word> = thirteen_words().into_iter().take(n_classes).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut words = Vec::new();
    for (k, h) in classes.iter().enumerate() {
        for _ in 0..(10 + 5 * k) {
            words.push(h.clone());
        }
    }
    let vomp = Vomp::fit(&words, scene.n_obstacles(), VompConfig::default()).unwrap();
    let d = 2 * t_len;
    let mut components = Vec::new();
    for k in 0..classes.len() {
        let raw: Vec<f64> = (0..n_c).map(|_| rng.random_range(0.5..1.5)).collect();
        let total: f64 = raw.iter().sum();
        for w in raw {
            let y0 = rng.random_range(-8.0..8.0);
            let y1 = rng.random_range(-8.0..8.0);
            let mean = DVector::from_fn(d, |i, _| {
                let s = (i / 2) as f64 / (t_len - 1) as f64;
                if i % 2 == 0 {
                    -10.0 + 20.0 * s
                } else {
                    y0 + (y1 - y0) * s
                }
            });
            let (sx, sy) = (rng.random_range(0.2..1.0), rng.random_range(0.3..1.5));
            let rho_xy = rng.random_range(-0.5..0.5);
            let ell = rng.random_range(5.0..25.0);
            let cov = support::se_trajectory_cov(t_len, sx, sy, rho_xy, ell);
            components.push(Component {
                class: k,
                weight_in_class: w / total,
                mean,
                cov,
            });
        }
    }
    HomotopicModel::from_parts(scene, t_len, classes, vomp, components, SensorParams::default()).unwrap()
}
