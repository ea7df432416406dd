//! ATC models for the experiment tests and benches: fitted on the real data of the shared
//! folder when present, else a synthetic stand-in in the ATC scene.
#![allow(dead_code)]

use std::sync::Arc;

use hig_env::belief::{Component, HomotopicModel, ModelConfig, SensorParams, Vomp, VompConfig};
use hig_env::data::{load_dataset, Dataset, LoadRequest};
use hig_env::{Point, Scene, Word};
use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::support;

/// The real ATC train and test splits (default configuration, no cache); `None` only when the
/// data folder is absent (and then a failure under `HIG_ENV_REQUIRE_DATA=1`). A load error
/// is a test failure, never `None`.
pub fn atc_datasets() -> Option<(Dataset, Dataset)> {
    let dir = support::require_data("atc")?;
    let scene = Scene::builtin("atc").expect("the ATC scene");
    let mut req = LoadRequest::for_scene(&scene);
    req.data_dir = Some(dir);
    req.cache = hig_env::data::cache::CachePolicy::Off;
    Some(load_dataset(&scene, &req).unwrap_or_else(|e| panic!("the real ATC data does not load: {e}")))
}

/// The ATC model (N_C = 3, seed 0) fitted on the real training split and the real test
/// trajectories, if the data is there.
pub fn real_atc() -> Option<(Arc<HomotopicModel>, Vec<Vec<Point>>)> {
    let (train, test) = atc_datasets()?;
    let cfg = ModelConfig::fixed(3);
    let model = HomotopicModel::fit(&train, &cfg).unwrap_or_else(|e| panic!("the ATC model does not fit: {e}"));
    Some((Arc::new(model), test.trajectories))
}

/// Thirteen class words of the ATC scene.
pub fn atc_words() -> Vec<Word> {
    [
        vec![-5],
        vec![-5, -4],
        vec![-5, -4, -2],
        vec![-5, -4, -2, -1],
        vec![-2],
        vec![-2, -1],
        vec![1, 2],
        vec![1, 2, 3],
        vec![1, 2, 4, 5],
        vec![2, 3],
        vec![2, 4, 5],
        vec![4, 5],
        vec![5],
    ]
    .into_iter()
    .map(Word)
    .collect()
}

/// A synthetic stand-in for the fitted ATC model: 13 classes x 3 components in the ATC scene,
/// T = 100, means straight from one side of the mall to the other above the pillars (so they
/// cross the rays) and squared-exponential covariances with a 1e-6 ridge.
pub fn standin_atc_model(seed: u64) -> HomotopicModel {
    let scene = Scene::builtin("atc").unwrap();
    let classes = atc_words();
    let t_len = 100;
    let n_c = 3;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut words = Vec::new();
    for (k, h) in classes.iter().enumerate() {
        for _ in 0..(8 + 3 * k) {
            words.push(h.clone());
        }
    }
    let vomp = Vomp::fit(&words, scene.n_obstacles(), VompConfig::default()).unwrap();
    let d = 2 * t_len;
    let mut components = Vec::new();
    for (k, h) in classes.iter().enumerate() {
        let leftwards = h.0[0] < 0;
        let raw: Vec<f64> = (0..n_c).map(|_| rng.random_range(0.5..1.5)).collect();
        let total: f64 = raw.iter().sum();
        for w in raw {
            let (mut x0, mut x1) = (-34.0, 11.0);
            if leftwards {
                std::mem::swap(&mut x0, &mut x1);
            }
            let y0 = rng.random_range(-4.0..4.0);
            let y1 = rng.random_range(-4.0..4.0);
            let bump = rng.random_range(1.0..6.0);
            let mean = DVector::from_fn(d, |i, _| {
                let s = (i / 2) as f64 / (t_len - 1) as f64;
                if i % 2 == 0 {
                    x0 + (x1 - x0) * s
                } else {
                    y0 + (y1 - y0) * s + bump * (std::f64::consts::PI * s).sin()
                }
            });
            let (sx, sy) = (rng.random_range(0.5..3.0), rng.random_range(0.5..2.0));
            let rho_xy = rng.random_range(-0.5..0.5);
            let ell = rng.random_range(10.0..40.0);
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

/// Test trajectories for the stand-in model: the means of its first component of each class.
pub fn standin_trajectories(model: &HomotopicModel) -> Vec<Vec<Point>> {
    let mut out = Vec::new();
    for h in 0..model.classes().len() {
        if let Some(c) = model.components_of(h).next() {
            let m = &model.components()[c].mean;
            out.push((0..model.t_len()).map(|t| [m[2 * t], m[2 * t + 1]]).collect());
        }
    }
    out
}

/// The real ATC model and test trajectories, else the stand-in; the flag says which.
pub fn atc_model_and_tests() -> (Arc<HomotopicModel>, Vec<Vec<Point>>, bool) {
    match real_atc() {
        Some((m, t)) => (m, t, true),
        None => {
            let m = standin_atc_model(7);
            let t = standin_trajectories(&m);
            (Arc::new(m), t, false)
        }
    }
}
