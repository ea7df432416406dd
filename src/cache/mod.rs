//! The on-disk cache: its folder, its one environment variable, keyed entries with checked
//! headers, and the file primitives every file hig-env writes goes through.
//!
//! * Folder: `$HIG_ENV_CACHE_DIR` when set and not empty, else the user's cache directory +
//!   `hig-env` ([`default_dir`]). The old variable `HIG_ENV_CACHE` is refused with an error
//!   naming the one to use ([`CacheError::RemovedVariable`]).
//! * Entries: `<folder>/<kind>/<name>-v<kind version>-<CRC-32 of the key, 8 hex digits>-<key
//!   length, hex>.bin` ([`entry_path`]; characters of `name` other than ASCII letters, digits,
//!   `-` and `_` become `_`), each a [`frame`] whose payload
//!   is `key length (u64 LE) | key | data`; the full key is stored and compared, so two keys
//!   with one digest never mix. Users: datasets (`datasets/`), synthetic tracks
//!   (`synthetic/`) and fitted models (`models/`, [`crate::belief::cache`]).
//! * [`cached`] is the one policy: read and check an entry, else build and write it. An entry
//!   that is corrupt (checksum, truncation, undecodable or invalid data such as NaN) is rebuilt
//!   and reported by one warning naming the file in [`Outcome::warnings`]; an entry of another
//!   version or key is rebuilt quietly; a cache that cannot be written only costs a rebuild
//!   next time ([`Outcome::write_error`]).
//! * [`atomic`]: unique temporary names per writer, clean-up on failure, regular files only.

pub mod atomic;
pub mod frame;

use std::path::{Path, PathBuf};

pub use atomic::{check_regular, read_regular, write_atomic};

/// Environment variable naming the cache folder.
pub const CACHE_ENV: &str = "HIG_ENV_CACHE_DIR";
/// The former second variable, now refused.
pub const REMOVED_CACHE_ENV: &str = "HIG_ENV_CACHE";

/// A cache setting that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CacheError {
    /// `HIG_ENV_CACHE` is set.
    #[error("{REMOVED_CACHE_ENV} = {value:?} is no longer read: set {CACHE_ENV} instead (one variable names the cache folder)")]
    RemovedVariable {
        /// Its value.
        value: String,
    },
}

/// The cache folder: `$HIG_ENV_CACHE_DIR`, else `dirs::cache_dir()/hig-env` (`None` when the
/// platform has no cache directory). An error when the removed `HIG_ENV_CACHE` is set.
pub fn default_dir() -> Result<Option<PathBuf>, CacheError> {
    if let Some(v) = std::env::var_os(REMOVED_CACHE_ENV).filter(|v| !v.is_empty()) {
        return Err(CacheError::RemovedVariable {
            value: v.to_string_lossy().into_owned(),
        });
    }
    Ok(match std::env::var_os(CACHE_ENV) {
        Some(d) if !d.is_empty() => Some(PathBuf::from(d)),
        _ => dirs::cache_dir().map(|d| d.join("hig-env")),
    })
}

/// Where a cache user keeps its entries.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum CachePolicy {
    /// No cache: always build.
    Off,
    /// [`default_dir`].
    #[default]
    Default,
    /// This folder.
    Dir(PathBuf),
}

impl CachePolicy {
    /// The cache folder, if caching is on and a folder is known.
    pub fn dir(&self) -> Result<Option<PathBuf>, CacheError> {
        match self {
            CachePolicy::Off => Ok(None),
            CachePolicy::Dir(d) => Ok(Some(d.clone())),
            CachePolicy::Default => default_dir(),
        }
    }
}

/// One kind of entry: its folder, magic and format version.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EntryKind {
    /// Sub-folder of the cache folder.
    pub folder: &'static str,
    /// Magic bytes of its files.
    pub magic: &'static [u8; 8],
    /// Format version; bump it when what an entry holds changes for the same key.
    pub version: u32,
}

fn safe_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The file of entry `key` of `kind` under the cache folder `dir`:
/// `dir/<kind.folder>/<name>-v<kind.version>-<CRC-32 of key, 8 hex digits>-<key.len(), hex>.bin`.
pub fn entry_path(dir: &Path, kind: &EntryKind, name: &str, key: &[u8]) -> PathBuf {
    dir.join(kind.folder).join(format!(
        "{}-v{}-{:08x}-{:x}.bin",
        safe_name(name),
        kind.version,
        frame::checksum(key),
        key.len()
    ))
}

/// What reading an entry found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Lookup {
    /// The entry's data.
    Hit(Vec<u8>),
    /// No file.
    Missing,
    /// A sound file of another key (rebuilt quietly; another version has another file name,
    /// so a version field that does not match the name is [`Lookup::Corrupt`]).
    Stale,
    /// A damaged file (the reason).
    Corrupt(String),
}

/// Read the entry `key` of `kind` at `path`.
pub fn read_entry(path: &Path, kind: &EntryKind, key: &[u8]) -> Lookup {
    let bytes = match read_regular(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Lookup::Missing,
        Err(e) => return Lookup::Corrupt(format!("cannot be read: {e}")),
    };
    let payload = match frame::decode(&bytes, kind.magic, kind.version) {
        Ok(p) => p,
        // The file name carries the version: another one in the header is damage.
        Err(frame::FrameError::Version { found, supported }) => {
            return Lookup::Corrupt(format!("its version field says {found}, its name version {supported}"))
        }
        Err(e) => return Lookup::Corrupt(e.to_string()),
    };
    let Some((len, rest)) = payload.split_first_chunk::<8>() else {
        return Lookup::Corrupt("no key".into());
    };
    let len = u64::from_le_bytes(*len);
    match usize::try_from(len).ok().filter(|&n| n <= rest.len()) {
        None => Lookup::Corrupt(format!("key length {len} beyond the payload")),
        Some(n) if &rest[..n] != key => Lookup::Stale,
        Some(n) => Lookup::Hit(rest[n..].to_vec()),
    }
}

/// Write the entry `key` of `kind` with `data` to `path` (atomically).
pub fn write_entry(path: &Path, kind: &EntryKind, key: &[u8], data: &[u8]) -> std::io::Result<()> {
    let mut payload = Vec::with_capacity(8 + key.len() + data.len());
    payload.extend_from_slice(&(key.len() as u64).to_le_bytes());
    payload.extend_from_slice(key);
    payload.extend_from_slice(data);
    write_atomic(path, &frame::encode(kind.magic, kind.version, &payload))
}

/// How [`cached`] got its value.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Outcome {
    /// The entry file, when caching was on.
    pub path: Option<PathBuf>,
    /// Read from the file.
    pub hit: bool,
    /// Messages for the user, each naming the file: a damaged entry that was rebuilt.
    pub warnings: Vec<String>,
    /// Why the entry could not be written (the value was built all the same).
    pub write_error: Option<String>,
}

/// The value of `key`: decoded from its entry under `dir` when present and sound, else built,
/// encoded and written there (see the module doc for the policy). `decode` rejects invalid data
/// (for example a NaN) with a reason; `dir = None` always builds.
pub fn cached<T, E>(
    dir: Option<&Path>,
    kind: &EntryKind,
    name: &str,
    key: &[u8],
    decode: impl FnOnce(&[u8]) -> Result<T, String>,
    build: impl FnOnce() -> Result<T, E>,
    encode: impl FnOnce(&T) -> Result<Vec<u8>, String>,
) -> Result<(T, Outcome), E> {
    let mut out = Outcome {
        path: dir.map(|d| entry_path(d, kind, name, key)),
        ..Outcome::default()
    };
    if let (Some(d), Some(p)) = (dir, out.path.clone()) {
        if let Some((cause, why)) = unusable_entry(d, &p) {
            // Not a file a rebuild could replace: built without the cache, one warning per
            // cause (the folder, for every entry under a folder that is not one).
            if first_warning_for(&cause) {
                out.warnings.push(if cause == p {
                    format!(
                        "hig_env: cache entry {} {why}; skipped (built, not cached)",
                        p.display()
                    )
                } else {
                    format!("hig_env: cache folder {why}; entries are built, not cached")
                });
            }
            out.path = None;
            return Ok((build()?, out));
        }
    }
    let mut damaged = None;
    if let Some(p) = &out.path {
        damaged = match read_entry(p, kind, key) {
            Lookup::Hit(data) => match decode(&data) {
                Ok(v) => {
                    out.hit = true;
                    return Ok((v, out));
                }
                Err(r) => Some(r),
            },
            Lookup::Corrupt(r) => Some(r),
            Lookup::Missing | Lookup::Stale => None,
        };
    }
    let value = build()?;
    if let Some(p) = &out.path {
        out.write_error = match encode(&value) {
            Ok(bytes) => write_entry(p, kind, key, &bytes)
                .err()
                .map(|e| format!("cannot write {}: {e}", p.display())),
            Err(e) => Some(e),
        };
        if let Some(r) = damaged {
            out.warnings.push(match &out.write_error {
                None => format!(
                    "hig_env: cache file {} is damaged ({r}); rebuilt and replaced",
                    p.display()
                ),
                Some(e) => format!(
                    "hig_env: cache file {} is damaged ({r}); rebuilt, but not replaced ({e})",
                    p.display()
                ),
            });
        }
    }
    Ok((value, out))
}

/// Why the entry file `path` under the cache folder `dir` cannot hold an entry, if so, with
/// the path at fault: the folder (or the entry's sub-folder) is not a folder, or the entry is
/// not a regular file (a FIFO, a folder, a link to a device). Only looks (`stat`), never opens.
fn unusable_entry(dir: &Path, path: &Path) -> Option<(PathBuf, String)> {
    for folder in [Some(dir), path.parent()].into_iter().flatten() {
        if let Ok(m) = std::fs::metadata(folder) {
            if !m.is_dir() {
                return Some((
                    folder.to_path_buf(),
                    format!("{} is not a folder (check {CACHE_ENV})", folder.display()),
                ));
            }
        }
    }
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Some((path.to_path_buf(), format!("is {}, not a regular file", file_kind(&m)))),
        _ => None,
    }
}

fn file_kind(m: &std::fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = m.file_type();
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if m.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// True the first time it is called for `path` in this process (one warning per unusable
/// entry or folder, however many times and for however many entries it is looked up).
fn first_warning_for(path: &Path) -> bool {
    use std::collections::HashSet;
    use std::sync::{Mutex, OnceLock};
    static WARNED: OnceLock<Mutex<HashSet<PathBuf>>> = OnceLock::new();
    let set = WARNED.get_or_init(|| Mutex::new(HashSet::new()));
    match set.lock() {
        Ok(mut s) => s.insert(path.to_path_buf()),
        Err(_) => true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: EntryKind = EntryKind {
        folder: "test",
        magic: b"HIGTEST!",
        version: 1,
    };

    fn get(dir: &Path, key: &[u8], builds: &mut usize) -> (Vec<f64>, Outcome) {
        let r: Result<_, ()> = cached(
            Some(dir),
            &K,
            "x",
            key,
            |b| {
                let v: Vec<f64> = postcard::from_bytes(b).map_err(|e| e.to_string())?;
                match v.iter().position(|x| !x.is_finite()) {
                    Some(i) => Err(format!("value {i} is not finite")),
                    None => Ok(v),
                }
            },
            || {
                *builds += 1;
                Ok(vec![1.0, 2.0, 3.0])
            },
            |v| postcard::to_allocvec(v).map_err(|e| e.to_string()),
        );
        r.unwrap()
    }

    #[test]
    fn entry_file_names_follow_the_documented_pattern() {
        let p = entry_path(Path::new("/c"), &K, "a b/c", b"key");
        let expected = format!("a_b_c-v1-{:08x}-3.bin", frame::checksum(b"key"));
        assert_eq!(p, Path::new("/c/test").join(expected));
    }

    #[test]
    fn hit_miss_stale_and_corrupt() {
        let dir = tempfile::tempdir().unwrap();
        let mut builds = 0;
        let (v, o) = get(dir.path(), b"k1", &mut builds);
        assert!(!o.hit && o.warnings.is_empty() && o.write_error.is_none());
        let (w, o) = get(dir.path(), b"k1", &mut builds);
        assert!(o.hit && v == w && builds == 1);
        let p = o.path.unwrap();
        // Flipped bits anywhere: detected, rebuilt, one warning naming the file.
        let good = std::fs::read(&p).unwrap();
        for i in 0..good.len() {
            let mut bad = good.clone();
            bad[i] ^= 0x10;
            std::fs::write(&p, &bad).unwrap();
            let (w, o) = get(dir.path(), b"k1", &mut builds);
            assert_eq!(w, v);
            // The version field too: another version would have another file name.
            assert_eq!(o.warnings.len(), 1, "byte {i}");
            assert!(o.warnings[0].contains("rebuilt and replaced"), "{}", o.warnings[0]);
            assert!(o.warnings[0].contains(&p.display().to_string()));
            assert_eq!(std::fs::read(&p).unwrap(), good, "byte {i}: rewritten");
        }
    }

    #[cfg(unix)]
    #[test]
    fn an_entry_that_cannot_be_replaced_is_skipped_with_one_true_warning() {
        let dir = tempfile::tempdir().unwrap();
        let mut builds = 0;
        // A FIFO, a folder and a link to a device where the entry's file would be.
        for (i, make) in [
            (|p: &Path| assert!(std::process::Command::new("mkfifo").arg(p).status().unwrap().success())) as fn(&Path),
            |p: &Path| std::fs::create_dir(p).unwrap(),
            |p: &Path| std::os::unix::fs::symlink("/dev/null", p).unwrap(),
        ]
        .into_iter()
        .enumerate()
        {
            let key = format!("key{i}").into_bytes();
            let p = entry_path(dir.path(), &K, "x", &key);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            make(&p);
            let (_, o) = get(dir.path(), &key, &mut builds);
            assert_eq!(o.warnings.len(), 1, "{:?}", o.warnings);
            assert!(
                o.warnings[0].contains("not a regular file; skipped (built, not cached)"),
                "{}",
                o.warnings[0]
            );
            assert!(!o.warnings[0].contains("replaced"));
            // Looked up again: built again, no second warning.
            let (_, o) = get(dir.path(), &key, &mut builds);
            assert!(o.warnings.is_empty() && !o.hit);
            assert!(std::fs::symlink_metadata(&p).is_ok(), "left as it was");
        }
        // The cache folder itself a file.
        let file = dir.path().join("a-file");
        std::fs::write(&file, b"x").unwrap();
        let (_, o) = get(&file, b"k", &mut builds);
        assert_eq!(o.warnings.len(), 1, "{:?}", o.warnings);
        assert!(o.warnings[0].contains("is not a folder"), "{}", o.warnings[0]);
        assert_eq!(std::fs::read(&file).unwrap(), b"x");
    }

    #[test]
    fn removed_variable_is_an_error() {
        // Only reads the environment of this process; the variable is unset by default.
        if std::env::var_os(REMOVED_CACHE_ENV).is_none() {
            assert!(default_dir().is_ok());
        }
        let e = CacheError::RemovedVariable { value: "/c".into() };
        assert!(e.to_string().contains(CACHE_ENV));
    }
}
