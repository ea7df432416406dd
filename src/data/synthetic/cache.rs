//! Generated datasets in the on-disk cache ([`crate::cache`], which owns the folder, the file
//! header with its checksum, atomic writes and the rebuild policy).
//!
//! One entry per (scene, generator version, config, seed) in `<cache folder>/synthetic/`; the
//! key is the generator version, the scene name, the serialised config and the seed, the data
//! the postcard tracks. A file that cannot be read, is damaged (checksum, truncation,
//! undecodable, a non-finite point) or holds another key is regenerated and replaced, never an
//! error; a damaged one is reported ([`CacheStatus::Replaced`], with the reason).

use std::path::{Path, PathBuf};

use super::{generate_with_progress, GenerationStats, SyntheticConfig, SyntheticError, GENERATOR_VERSION};
use crate::cache::{self as store, EntryKind, Lookup};
use crate::data::Track;
use crate::scene::Scene;

/// Synthetic-track entries.
pub const KIND: EntryKind = EntryKind {
    folder: "synthetic",
    magic: b"HIGSYNTH",
    version: 3,
};

/// How [`generate_cached`] obtained its tracks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheStatus {
    /// Read from the cache file.
    Hit(PathBuf),
    /// Generated and written to the cache file.
    Stored(PathBuf),
    /// The cache file was damaged (the warning names it and says why); regenerated and
    /// replaced.
    Replaced(PathBuf, String),
    /// Generated, but not cached (no cache folder, or writing failed; reason given).
    Uncached(String),
}

/// The cache folder ([`crate::cache::default_dir`]).
pub fn cache_dir() -> Result<Option<PathBuf>, SyntheticError> {
    store::default_dir().map_err(|e| SyntheticError::InvalidConfig {
        field: store::REMOVED_CACHE_ENV.into(),
        value: e.to_string(),
    })
}

/// The cache key of a dataset.
pub fn cache_key(cfg: &SyntheticConfig, seed: u64) -> Vec<u8> {
    postcard::to_allocvec(&(GENERATOR_VERSION, cfg.scene.as_str(), cfg.key_bytes(), seed)).unwrap_or_default()
}

fn entry_name(cfg: &SyntheticConfig, seed: u64) -> String {
    format!("{}-g{}-s{seed}", cfg.scene, GENERATOR_VERSION)
}

/// Full path of a dataset's cache file, if there is a cache folder.
pub fn cache_path(cfg: &SyntheticConfig, seed: u64) -> Result<Option<PathBuf>, SyntheticError> {
    Ok(cache_dir()?.map(|d| cache_path_in(&d, cfg, seed)))
}

/// Path of a dataset's cache file under the cache folder `dir`.
pub fn cache_path_in(dir: &Path, cfg: &SyntheticConfig, seed: u64) -> PathBuf {
    store::entry_path(dir, &KIND, &entry_name(cfg, seed), &cache_key(cfg, seed))
}

/// Decode cached tracks, refusing non-finite values.
pub fn decode(bytes: &[u8]) -> Result<Vec<Track>, String> {
    let tracks: Vec<Track> = postcard::from_bytes(bytes).map_err(|e| format!("cannot decode: {e}"))?;
    for t in &tracks {
        if t.times.len() != t.points.len() {
            return Err(format!(
                "track {}: {} times, {} points",
                t.id,
                t.times.len(),
                t.points.len()
            ));
        }
        let bad_point = t.points.iter().position(|p| !(p[0].is_finite() && p[1].is_finite()));
        if let Some(i) = t.times.iter().position(|x| !x.is_finite()).or(bad_point) {
            return Err(format!("track {} sample {i} is not finite", t.id));
        }
    }
    Ok(tracks)
}

/// Read a cache file; the error says why it is not usable.
pub fn read_cache(path: &Path, cfg: &SyntheticConfig, seed: u64) -> Result<Vec<Track>, String> {
    match store::read_entry(path, &KIND, &cache_key(cfg, seed)) {
        Lookup::Hit(data) => decode(&data),
        Lookup::Missing => Err("no such file".into()),
        Lookup::Stale => Err("written for another key or version".into()),
        Lookup::Corrupt(reason) => Err(reason),
    }
}

/// State of a dataset's cache file: `"disabled"` (no cache folder), `"missing"`, `"valid"`, or
/// `"invalid: <reason>"`.
pub fn probe(cfg: &SyntheticConfig, seed: u64) -> Result<String, SyntheticError> {
    Ok(match cache_path(cfg, seed)? {
        None => "disabled".into(),
        Some(p) if !p.exists() => "missing".into(),
        Some(p) => match read_cache(&p, cfg, seed) {
            Ok(_) => "valid".into(),
            Err(e) => format!("invalid: {e}"),
        },
    })
}

/// Tracks, how they were obtained, and the generation counts (only when generated).
pub type CachedTracks = (Vec<Track>, CacheStatus, Option<GenerationStats>);

/// The dataset of `(scene, cfg, seed)` from the cache folder [`cache_dir`], or generated (with
/// `progress`, see [`generate_with_progress`]) and stored there.
pub fn generate_cached(
    scene: &Scene,
    cfg: &SyntheticConfig,
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<CachedTracks, SyntheticError> {
    generate_cached_in(cache_dir()?.as_deref(), scene, cfg, seed, progress)
}

/// [`generate_cached`] with an explicit cache folder (`None`: no caching).
pub fn generate_cached_in(
    dir: Option<&Path>,
    scene: &Scene,
    cfg: &SyntheticConfig,
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<CachedTracks, SyntheticError> {
    cfg.validate()?;
    let mut stats = None;
    let ((tracks, _), outcome) = store::cached(
        dir,
        &KIND,
        &entry_name(cfg, seed),
        &cache_key(cfg, seed),
        |b| decode(b).map(|t| (t, ())),
        || {
            let (t, s) = generate_with_progress(scene, cfg, seed, progress)?;
            stats = Some(s);
            Ok::<_, SyntheticError>((t, ()))
        },
        |(t, _)| postcard::to_allocvec(t).map_err(|e| e.to_string()),
    )?;
    let status = match (outcome.path, outcome.hit) {
        (None, _) => CacheStatus::Uncached(format!("no cache folder (set {})", store::CACHE_ENV)),
        (Some(p), true) => CacheStatus::Hit(p),
        (Some(p), false) => match (outcome.write_error, outcome.warnings.into_iter().next()) {
            (Some(e), _) => CacheStatus::Uncached(e),
            (None, Some(w)) => CacheStatus::Replaced(p, w),
            (None, None) => CacheStatus::Stored(p),
        },
    };
    Ok((tracks, status, stats))
}
