//! On-disk cache of generated datasets.
//!
//! A dataset is stored in `<dir>/synthetic/<scene>-g<generator version>-<config hash>-s<seed>.postcard`,
//! where `<dir>` is `$HIG_ENV_CACHE` when set, else `dirs::cache_dir()/hig-env`, and the
//! config hash is [`SyntheticConfig::hash`] (FNV-1a of the serialised config). The file is a
//! postcard-encoded [`Header`] followed by the postcard-encoded tracks; the header repeats the
//! key and holds the payload length and its FNV-1a hash. A file that cannot be read, has another
//! format or key, or fails the hash is regenerated and replaced, never an error. Files are
//! written to a temporary name and renamed into place.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::config::fnv1a;
use super::{generate_with_progress, GenerationStats, SyntheticConfig, SyntheticError, GENERATOR_VERSION};
use crate::data::Track;
use crate::scene::Scene;

const MAGIC: [u8; 8] = *b"HIGSYNTH";
const FORMAT: u32 = 1;

/// Environment variable naming the cache folder.
pub const CACHE_ENV: &str = "HIG_ENV_CACHE";

/// The versioned header of a cache file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// `HIGSYNTH`.
    pub magic: [u8; 8],
    /// Layout version of the file.
    pub format: u32,
    /// [`GENERATOR_VERSION`] of the writer.
    pub generator: u32,
    /// Scene name.
    pub scene: String,
    /// [`SyntheticConfig::hash`] of the config.
    pub config_hash: u64,
    /// Seed.
    pub seed: u64,
    /// Number of tracks.
    pub n_tracks: u64,
    /// Length of the payload in bytes.
    pub payload_len: u64,
    /// FNV-1a hash of the payload.
    pub payload_hash: u64,
}

/// How [`generate_cached`] obtained its tracks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CacheStatus {
    /// Read from the cache file.
    Hit(PathBuf),
    /// Generated and written to the cache file.
    Stored(PathBuf),
    /// The cache file was unreadable or corrupt (reason given); regenerated and replaced.
    Replaced(PathBuf, String),
    /// Generated, but not cached (no cache folder, or writing failed; reason given).
    Uncached(String),
}

/// The cache folder: `$HIG_ENV_CACHE` if set and non-empty, else `dirs::cache_dir()/hig-env`.
pub fn cache_dir() -> Option<PathBuf> {
    match std::env::var_os(CACHE_ENV) {
        Some(d) if !d.is_empty() => Some(PathBuf::from(d)),
        _ => dirs::cache_dir().map(|d| d.join("hig-env")),
    }
}

/// File name of a dataset in the cache.
pub fn cache_file_name(cfg: &SyntheticConfig, seed: u64) -> String {
    format!(
        "{}-g{}-{:016x}-s{}.postcard",
        cfg.scene,
        GENERATOR_VERSION,
        cfg.hash(),
        seed
    )
}

/// Full path of a dataset's cache file, if there is a cache folder.
pub fn cache_path(cfg: &SyntheticConfig, seed: u64) -> Option<PathBuf> {
    cache_dir().map(|d| cache_path_in(&d, cfg, seed))
}

/// Path of a dataset's cache file under the cache folder `dir`.
pub fn cache_path_in(dir: &Path, cfg: &SyntheticConfig, seed: u64) -> PathBuf {
    dir.join("synthetic").join(cache_file_name(cfg, seed))
}

fn expected_header(cfg: &SyntheticConfig, seed: u64) -> Header {
    Header {
        magic: MAGIC,
        format: FORMAT,
        generator: GENERATOR_VERSION,
        scene: cfg.scene.clone(),
        config_hash: cfg.hash(),
        seed,
        n_tracks: 0,
        payload_len: 0,
        payload_hash: 0,
    }
}

/// Read a cache file; the error says why it is not usable.
pub fn read_cache(path: &Path, cfg: &SyntheticConfig, seed: u64) -> Result<Vec<Track>, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let (header, payload): (Header, &[u8]) =
        postcard::take_from_bytes(&bytes).map_err(|e| format!("bad header: {e}"))?;
    let want = expected_header(cfg, seed);
    if header.magic != MAGIC || header.format != FORMAT {
        return Err(format!("not a format-{FORMAT} cache file"));
    }
    if header.generator != want.generator
        || header.scene != want.scene
        || header.config_hash != want.config_hash
        || header.seed != seed
    {
        return Err("key does not match".into());
    }
    if header.payload_len != payload.len() as u64 || header.payload_hash != fnv1a(payload) {
        return Err(format!(
            "payload of {} bytes does not match its header ({} bytes)",
            payload.len(),
            header.payload_len
        ));
    }
    let tracks: Vec<Track> = postcard::from_bytes(payload).map_err(|e| format!("bad payload: {e}"))?;
    if tracks.len() as u64 != header.n_tracks {
        return Err("track count does not match".into());
    }
    Ok(tracks)
}

/// Write a cache file atomically (temporary file, then rename).
pub fn write_cache(path: &Path, cfg: &SyntheticConfig, seed: u64, tracks: &[Track]) -> Result<(), String> {
    let payload = postcard::to_allocvec(tracks).map_err(|e| e.to_string())?;
    let header = Header {
        n_tracks: tracks.len() as u64,
        payload_len: payload.len() as u64,
        payload_hash: fnv1a(&payload),
        ..expected_header(cfg, seed)
    };
    let mut bytes = postcard::to_allocvec(&header).map_err(|e| e.to_string())?;
    bytes.extend_from_slice(&payload);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, &bytes).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot rename into {}: {e}", path.display())
    })
}

/// State of a dataset's cache file: `"disabled"` (no cache folder), `"missing"`, `"valid"`, or
/// `"invalid: <reason>"`.
pub fn probe(cfg: &SyntheticConfig, seed: u64) -> String {
    match cache_path(cfg, seed) {
        None => "disabled".into(),
        Some(p) if !p.exists() => "missing".into(),
        Some(p) => match read_cache(&p, cfg, seed) {
            Ok(_) => "valid".into(),
            Err(e) => format!("invalid: {e}"),
        },
    }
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
    generate_cached_in(cache_dir().as_deref(), scene, cfg, seed, progress)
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
    let path = dir.map(|d| cache_path_in(d, cfg, seed));
    let mut stale = None;
    if let Some(p) = &path {
        if p.exists() {
            match read_cache(p, cfg, seed) {
                Ok(t) => return Ok((t, CacheStatus::Hit(p.clone()), None)),
                Err(reason) => stale = Some(reason),
            }
        }
    }
    let (tracks, stats) = generate_with_progress(scene, cfg, seed, progress)?;
    let status = match path {
        None => CacheStatus::Uncached("no cache folder (set HIG_ENV_CACHE)".into()),
        Some(p) => match write_cache(&p, cfg, seed, &tracks) {
            Err(e) => CacheStatus::Uncached(e),
            Ok(()) => match stale {
                Some(reason) => CacheStatus::Replaced(p, reason),
                None => CacheStatus::Stored(p),
            },
        },
    };
    Ok((tracks, status, Some(stats)))
}
