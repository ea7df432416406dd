//! Fitted models in the on-disk cache: the one place that decides when a model is read from
//! the cache instead of fitted ([`load_or_fit`]) and what it is keyed by ([`model_cache_key`]).
//!
//! Entries live in `<cache folder>/models/` ([`crate::cache`]); the data of an entry is a
//! model file ([`super::file`]). The key is everything the fit depends on: the cache version,
//! the library version, the scene geometry, the fit settings ([`ModelConfig`], every field),
//! and the training data (T, class words, class indices and every point, bit-exact). A
//! damaged entry is refitted and replaced with a warning naming the file; a folder that
//! cannot be written only costs a refit next time.

use std::path::Path;

use super::{HomotopicModel, ModelConfig, ModelError};
use crate::cache::{self, EntryKind, Outcome};
use crate::data::Dataset;
use crate::Scene;

/// Model entries; bump `version` when the fitted model changes for the same key.
pub const KIND: EntryKind = EntryKind {
    folder: "models",
    magic: b"HIGMODEC",
    version: 3,
};

/// The cache key of the model fitted on `train` in `scene` with `cfg`.
pub fn model_cache_key(train: &Dataset, scene: &Scene, cfg: &ModelConfig) -> Vec<u8> {
    let mut key = Vec::new();
    key.extend_from_slice(format!("hig-env {} model\n", env!("CARGO_PKG_VERSION")).as_bytes());
    key.extend_from_slice(&postcard::to_allocvec(scene).unwrap_or_default());
    // Debug prints every field, floats exactly, so a new setting is part of the key at once.
    key.extend_from_slice(format!("\n{cfg:?}\nT={}\n", train.t_len).as_bytes());
    key.extend_from_slice(&postcard::to_allocvec(&(&train.classes, &train.class_of)).unwrap_or_default());
    for tr in &train.trajectories {
        for p in tr {
            key.extend_from_slice(&p[0].to_le_bytes());
            key.extend_from_slice(&p[1].to_le_bytes());
        }
    }
    key
}

/// The model of `(train, scene, cfg)`: read from the cache folder `dir` when an entry for the
/// same key is there and sound, else fitted and stored. `dir = None` always fits.
pub fn load_or_fit(
    dir: Option<&Path>,
    train: &Dataset,
    scene: &Scene,
    cfg: &ModelConfig,
) -> Result<(HomotopicModel, Outcome), ModelError> {
    let key = model_cache_key(train, scene, cfg);
    cache::cached(
        dir,
        &KIND,
        &scene.name,
        &key,
        |bytes| {
            let path = dir
                .map(|d| cache::entry_path(d, &KIND, &scene.name, &key))
                .unwrap_or_default();
            let m = super::file::from_bytes(bytes, &path).map_err(|e| e.to_string())?;
            if m.classes() != train.classes.as_slice() || m.t_len() != train.t_len || m.scene_name() != scene.name {
                return Err("the model does not match its key (classes, T or scene)".into());
            }
            Ok(m)
        },
        || HomotopicModel::fit_with_scene(train, scene.clone(), cfg),
        |m| super::file::to_bytes(m).map_err(|e| e.to_string()),
    )
}
