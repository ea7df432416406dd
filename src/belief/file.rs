//! The model file format.
//!
//! ```text
//! offset  size  content
//! 0       8     magic  b"HIGMODEL"
//! 8       4     format version, u32 little endian (FORMAT_VERSION)
//! 12      8     payload length in bytes, u64 little endian
//! 20      8     FNV-1a 64 checksum of the payload, u64 little endian
//! 28      n     payload: the HomotopicModel serialised with serde + postcard
//! ```
//!
//! Floats are stored bit-exactly, so a saved and loaded model equals the original. Loading
//! distinguishes a file that is not a model file, another format version, a truncated file
//! and a corrupt one (checksum, trailing bytes, undecodable or inconsistent payload).

use std::path::Path;

use super::{HomotopicModel, ModelError};

/// Magic bytes at the start of every model file.
pub const MAGIC: [u8; 8] = *b"HIGMODEL";
/// Format version written and read by this build.
pub const FORMAT_VERSION: u32 = 2;
/// Header length in bytes.
pub const HEADER_LEN: usize = 28;

/// FNV-1a, 64 bit.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Serialise a model to the bytes of a model file.
pub fn to_bytes(model: &HomotopicModel) -> Result<Vec<u8>, ModelError> {
    let payload = postcard::to_stdvec(model).map_err(|e| ModelError::InvalidModel {
        reason: format!("cannot serialise the model: {e}"),
    })?;
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Parse the bytes of a model file; `path` names the file in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<HomotopicModel, ModelError> {
    let path_buf = || path.to_path_buf();
    let truncated = |expected: usize| ModelError::Truncated {
        path: path_buf(),
        expected: expected as u64,
        found: bytes.len() as u64,
    };
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(ModelError::NotAModelFile { path: path_buf() });
    }
    if bytes.len() < 12 {
        return Err(truncated(HEADER_LEN));
    }
    let u32_at = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let u64_at = |o: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[o..o + 8]);
        u64::from_le_bytes(b)
    };
    let version = u32_at(8);
    if version != FORMAT_VERSION {
        return Err(ModelError::UnsupportedVersion {
            path: path_buf(),
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(truncated(HEADER_LEN));
    }
    let len = u64_at(12);
    let sum = u64_at(20);
    let payload = &bytes[HEADER_LEN..];
    if (payload.len() as u64) < len {
        return Err(ModelError::Truncated {
            path: path_buf(),
            expected: (HEADER_LEN as u64).saturating_add(len),
            found: bytes.len() as u64,
        });
    }
    if payload.len() as u64 > len {
        return Err(ModelError::Corrupt {
            path: path_buf(),
            reason: format!("{} bytes after the payload", payload.len() as u64 - len),
        });
    }
    if fnv1a64(payload) != sum {
        return Err(ModelError::Corrupt {
            path: path_buf(),
            reason: "checksum mismatch".into(),
        });
    }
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

/// Write `model` to `path` (through a temporary file in the same folder, then renamed).
pub fn save(model: &HomotopicModel, path: &Path) -> Result<(), ModelError> {
    let bytes = to_bytes(model)?;
    let io = |source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp{}", std::process::id()));
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, &bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

/// Read a model file.
pub fn load(path: &Path) -> Result<HomotopicModel, ModelError> {
    let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    from_bytes(&bytes, path)
}
