//! The model file format: the common header of [`crate::cache::frame`] (magic `b"HIGMODEL"`,
//! format version, payload length, CRC-32 of the payload) followed by the payload, the
//! HomotopicModel serialised with serde + postcard.
//!
//! ```text
//! offset  size  content
//! 0       8     magic  b"HIGMODEL"
//! 8       4     format version, u32 little endian (FORMAT_VERSION)
//! 12      8     payload length in bytes, u64 little endian
//! 20      4     CRC-32 of the payload, u32 little endian
//! 24      n     payload
//! ```
//!
//! Floats are stored bit-exactly, so a saved and loaded model equals the original. Loading
//! distinguishes a file that is not a model file, another format version, a truncated file
//! and a corrupt one (checksum, trailing bytes, undecodable or inconsistent payload). Saving
//! goes through [`crate::cache::write_atomic`] (unique temporary name per writer, removed on
//! failure; read-only and non-regular targets refused); loading refuses a non-regular file
//! (a FIFO) before opening it.

use std::path::Path;

use super::{HomotopicModel, ModelError};
use crate::cache::frame::{self, FrameError};

/// Magic bytes at the start of every model file.
pub const MAGIC: [u8; 8] = *b"HIGMODEL";
/// Format version written and read by this build (1: FNV-1a checksum, 28-byte header; 2: no
/// covariance shrinkage record; 3: no tail record).
pub const FORMAT_VERSION: u32 = 4;
/// Header length in bytes.
pub const HEADER_LEN: usize = frame::HEADER_LEN;

impl HomotopicModel {
    /// Write the model to `path` (see [`super::file`] for the format).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        save(self, path.as_ref())
    }

    /// Read a model written by [`HomotopicModel::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<HomotopicModel, ModelError> {
        load(path.as_ref())
    }
}

/// Serialise a model to the bytes of a model file.
pub fn to_bytes(model: &HomotopicModel) -> Result<Vec<u8>, ModelError> {
    let payload = postcard::to_stdvec(model).map_err(|e| ModelError::InvalidModel {
        reason: format!("cannot serialise the model: {e}"),
    })?;
    Ok(frame::encode(&MAGIC, FORMAT_VERSION, &payload))
}

/// Parse the bytes of a model file; `path` names the file in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<HomotopicModel, ModelError> {
    let path_buf = || path.to_path_buf();
    let payload = frame::decode(bytes, &MAGIC, FORMAT_VERSION).map_err(|e| match e {
        FrameError::OtherKind { .. } => ModelError::NotAModelFile { path: path_buf() },
        FrameError::Version { found, supported } => ModelError::UnsupportedVersion {
            path: path_buf(),
            found,
            supported,
        },
        FrameError::Truncated { expected, found } => ModelError::Truncated {
            path: path_buf(),
            expected,
            found,
        },
        FrameError::TrailingBytes(n) => ModelError::Corrupt {
            path: path_buf(),
            reason: format!("{n} bytes after the payload"),
        },
        FrameError::Checksum { .. } => ModelError::Corrupt {
            path: path_buf(),
            reason: "checksum mismatch".into(),
        },
    })?;
    let (mut model, rest): (HomotopicModel, &[u8]) =
        postcard::take_from_bytes(payload).map_err(|e| ModelError::Corrupt {
            path: path_buf(),
            reason: format!("cannot decode the payload: {e}"),
        })?;
    if !rest.is_empty() {
        return Err(ModelError::Corrupt {
            path: path_buf(),
            reason: format!("{} undecoded payload bytes", rest.len()),
        });
    }
    model.validate().map_err(|e| ModelError::Corrupt {
        path: path_buf(),
        reason: e.to_string(),
    })?;
    model.make_symmetric();
    Ok(model)
}

/// Write `model` to `path` atomically ([`crate::cache::write_atomic`]).
pub fn save(model: &HomotopicModel, path: &Path) -> Result<(), ModelError> {
    let bytes = to_bytes(model)?;
    crate::cache::write_atomic(path, &bytes).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Read a model file (a non-regular file is refused before it is opened).
pub fn load(path: &Path) -> Result<HomotopicModel, ModelError> {
    let bytes = crate::cache::read_regular(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    from_bytes(&bytes, path)
}
