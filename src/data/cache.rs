//! On-disk cache of built datasets, in the user's cache directory.
//!
//! One file per (scene, source, parameters, seed): `<dir>/datasets/<scene>-<kind>-<hash>.bin`,
//! where `hash` is the 64-bit FNV-1a hash of the key (the postcard bytes of the scene geometry,
//! the source description and the [`DatasetConfig`](super::DatasetConfig)). The file is
//!
//! ```text
//! b"HIGENVDS" | format version (u32 LE) | key length (u64 LE) | key bytes | postcard (train, test)
//! ```
//!
//! A file whose magic, version or key differs, or that fails to decode, is ignored and rebuilt:
//! a corrupt cache never stops a load. Files are written to a temporary name and renamed, so a
//! reader never sees half a file.

use std::path::{Path, PathBuf};

use super::Dataset;

const MAGIC: &[u8; 8] = b"HIGENVDS";
/// Version of the cache file layout and of everything that shapes a cached dataset; bump it
/// when cleaning, labelling or splitting changes.
pub const CACHE_VERSION: u32 = 1;

/// Environment variable that overrides the cache directory.
pub const CACHE_ENV: &str = "HIG_ENV_CACHE_DIR";

/// Where datasets are cached.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum CachePolicy {
    /// No cache: always build.
    Off,
    /// `$HIG_ENV_CACHE_DIR`, else the user's cache directory + `hig-env`.
    #[default]
    Default,
    /// This directory.
    Dir(PathBuf),
}

impl CachePolicy {
    /// The cache directory, if caching is on and a directory is known.
    pub fn dir(&self) -> Option<PathBuf> {
        match self {
            CachePolicy::Off => None,
            CachePolicy::Dir(d) => Some(d.clone()),
            CachePolicy::Default => default_cache_dir(),
        }
    }
}

/// `$HIG_ENV_CACHE_DIR` if set, else `dirs::cache_dir()/hig-env`.
pub fn default_cache_dir() -> Option<PathBuf> {
    match std::env::var_os(CACHE_ENV) {
        Some(d) if !d.is_empty() => Some(PathBuf::from(d)),
        _ => dirs::cache_dir().map(|d| d.join("hig-env")),
    }
}

/// 64-bit FNV-1a hash.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The cache file for `key` under `dir`.
pub fn cache_path(dir: &Path, scene: &str, kind: &str, key: &[u8]) -> PathBuf {
    let safe: String = scene
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    dir.join("datasets")
        .join(format!("{safe}-{kind}-{:016x}.bin", fnv1a(key)))
}

/// Read a cached (train, test) pair; `None` when absent, of another key or version, or corrupt.
pub fn read(path: &Path, key: &[u8]) -> Option<(Dataset, Dataset)> {
    let bytes = std::fs::read(path).ok()?;
    let rest = bytes.strip_prefix(MAGIC.as_slice())?;
    let (ver, rest) = rest.split_at_checked(4)?;
    if u32::from_le_bytes(ver.try_into().ok()?) != CACHE_VERSION {
        return None;
    }
    let (len, rest) = rest.split_at_checked(8)?;
    let len = usize::try_from(u64::from_le_bytes(len.try_into().ok()?)).ok()?;
    let (stored_key, payload) = rest.split_at_checked(len)?;
    if stored_key != key {
        return None;
    }
    postcard::from_bytes(payload).ok()
}

/// Write a (train, test) pair; errors are returned for the caller to ignore or report.
pub fn write(path: &Path, key: &[u8], data: &(Dataset, Dataset)) -> std::io::Result<()> {
    let payload = postcard::to_allocvec(data).map_err(std::io::Error::other)?;
    let mut bytes = Vec::with_capacity(MAGIC.len() + 12 + key.len() + payload.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&CACHE_VERSION.to_le_bytes());
    bytes.extend_from_slice(&(key.len() as u64).to_le_bytes());
    bytes.extend_from_slice(key);
    bytes.extend_from_slice(&payload);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, &bytes)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::DataSource;
    use crate::Word;

    fn ds(n: usize) -> Dataset {
        Dataset {
            scene: "sim3".into(),
            t_len: 2,
            trajectories: vec![vec![[0.0, 1.0], [2.0, 3.0]]; n],
            class_of: vec![0; n],
            classes: vec![Word(vec![1, -2])],
            source: DataSource::Real("/x".into()),
        }
    }

    #[test]
    fn round_trip_and_corruption() {
        let dir = tempfile::tempdir().unwrap();
        let key = b"key-1".to_vec();
        let p = cache_path(dir.path(), "sim3", "real", &key);
        assert!(read(&p, &key).is_none());
        let data = (ds(3), ds(1));
        write(&p, &key, &data).unwrap();
        assert_eq!(read(&p, &key), Some(data.clone()));
        assert!(read(&p, b"key-2").is_none());
        // Truncated, garbage and wrong-version files read as absent.
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 3]).unwrap();
        assert!(read(&p, &key).is_none());
        std::fs::write(&p, b"not a cache").unwrap();
        assert!(read(&p, &key).is_none());
        let mut v = bytes.clone();
        v[8] ^= 0xff;
        std::fs::write(&p, &v).unwrap();
        assert!(read(&p, &key).is_none());
        let mut v = bytes.clone();
        let n = v.len();
        v[n - 5] ^= 0xff;
        std::fs::write(&p, &v).unwrap();
        let _ = read(&p, &key); // must not panic, whatever the bytes decode to
    }

    #[test]
    fn hash_is_stable() {
        assert_eq!(fnv1a(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
    }
}
