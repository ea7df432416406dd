//! The ATC env of the env benches and of `examples/env_profile.rs`: the model fitted on the
//! real ATC training split of the shared data folder when present (else on the synthetic ATC
//! data), the env replaying the training split as `HomotopicTracking-ATC-v0` does by default.
//! The fitted model is kept in `target/bench-models/` so repeated runs do not refit it.
#![allow(dead_code)]

use std::path::Path;
use std::sync::Arc;

use hig_env::belief::Belief;
use hig_env::belief::{HomotopicModel, ModelConfig};
use hig_env::data::{load_dataset, Dataset, LoadRequest};
use hig_env::env::{EnvConfig, EnvShared};
use hig_env::Scene;

#[path = "../../tests/common/support.rs"]
mod support;
pub use support::shared_data;

/// The (train, test) datasets of `scene` (real when the shared folder holds the scene) and
/// whether they are real.
pub fn datasets(scene: &str) -> (Dataset, Dataset, bool) {
    let sc = Scene::builtin(scene).expect("built-in scene");
    let mut req = LoadRequest::for_scene(&sc);
    let dir = shared_data().filter(|d| d.join(scene).is_dir());
    let real = dir.is_some();
    req.data_dir = dir;
    let (train, test) = load_dataset(&sc, &req).expect("dataset");
    (train, test, real)
}

/// The model of `scene` fitted on `train` (default settings), cached under `target/`.
pub fn model(scene: &str, train: &Dataset, real: bool) -> Arc<HomotopicModel> {
    model_with(scene, train, real, None)
}

/// [`model`] with `n_c` components per class and the paper's ridge (None: the default, chosen per class).
pub fn model_with(scene: &str, train: &Dataset, real: bool, n_c: Option<usize>) -> Arc<HomotopicModel> {
    let nc = n_c.map_or(String::new(), |k| format!("-nc{k}"));
    let cfg = n_c.map_or_else(ModelConfig::default, ModelConfig::fixed);
    cached_model(scene, train, real, &nc, &cfg)
}

/// The model of `scene` that `HIG_ENV_BENCH_MODEL` names: `default` (or unset) the default
/// settings ([`model`]), `gaussian` Gaussian components (`n_components` chosen per class, the
/// paper's fixed ridge 1e-6, no shrinkage and no tails: `reg_covar=1e-6` in Python).
pub fn chosen_model(scene: &str, train: &Dataset, real: bool) -> Arc<HomotopicModel> {
    match std::env::var("HIG_ENV_BENCH_MODEL").as_deref() {
        Ok("gaussian") => gaussian_model(scene, train, real),
        Ok("default") | Err(_) => model(scene, train, real),
        Ok(other) => panic!("HIG_ENV_BENCH_MODEL={other:?}: expected default or gaussian"),
    }
}

/// The model of `scene` with Gaussian components: `n_components` chosen per class, the fixed
/// relative ridge 1e-6 (so no shrinkage and no heavy tails), cached under `target/`.
pub fn gaussian_model(scene: &str, train: &Dataset, real: bool) -> Arc<HomotopicModel> {
    let cfg = ModelConfig {
        reg_covar: hig_env::belief::Ridge::Fixed(hig_env::belief::PAPER_RIDGE),
        ..ModelConfig::default()
    };
    cached_model(scene, train, real, "-gaussian", &cfg)
}

/// The model of `scene` fitted on `train` with `cfg`, cached under `target/bench-models/` with
/// `tag` in its name.
fn cached_model(scene: &str, train: &Dataset, real: bool, tag: &str, cfg: &ModelConfig) -> Arc<HomotopicModel> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("bench-models");
    let kind = if real { "real" } else { "synthetic" };
    let path = dir.join(format!("{scene}-{kind}-{}{tag}.model", train.len()));
    if let Ok(m) = HomotopicModel::load(&path) {
        if m.classes() == train.classes.as_slice() && m.t_len() == train.t_len {
            return Arc::new(m);
        }
    }
    let m = HomotopicModel::fit(train, cfg).expect("model fit");
    let _ = std::fs::create_dir_all(&dir);
    let _ = m.save(&path);
    Arc::new(m)
}

/// Shared state of envs of `scene` over its training split with `config` and the model of
/// [`chosen_model`]; prints what it is.
pub fn shared(scene: &str, config: EnvConfig) -> Arc<EnvShared<Belief>> {
    let (train, _test, real) = datasets(scene);
    let m = chosen_model(scene, &train, real);
    eprintln!(
        "{scene} env on {} data: {} trajectories, {} classes, {} components, T = {}",
        if real { "real" } else { "synthetic" },
        train.len(),
        m.classes().len(),
        m.n_components(),
        m.t_len()
    );
    Arc::new(EnvShared::from_model(config, m, Arc::new(train)).expect("env shared state"))
}
