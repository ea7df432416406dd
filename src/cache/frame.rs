//! The header every file hig-env writes for itself starts with (model files and cache files).
//!
//! ```text
//! offset  size  content
//! 0       8     magic, names the kind of file (b"HIGMODEL", b"HIGENVDS", b"HIGSYNTH", ...)
//! 8       4     format version of that kind, u32 little endian
//! 12      8     payload length in bytes, u64 little endian
//! 20      4     CRC-32 (IEEE 802.3, the zlib / PNG polynomial) of the payload, u32 little endian
//! 24      n     payload
//! ```
//!
//! [`decode`] tells apart a file of another kind, another version, a truncated file, trailing
//! bytes and a checksum mismatch, so every reader can name what is wrong with a file.

/// Length of the header in bytes.
pub const HEADER_LEN: usize = 24;

/// What is wrong with a framed file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// The magic bytes differ: not a file of this kind.
    #[error("not a {expected} file (its first bytes differ)")]
    OtherKind {
        /// The expected magic, as text.
        expected: String,
    },
    /// Another format version.
    #[error("format version {found}, this build reads version {supported}")]
    Version {
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// Fewer bytes than the header announces.
    #[error("truncated: {found} bytes, the header announces {expected}")]
    Truncated {
        /// Bytes the header (or the header itself) needs.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// More bytes than the header announces.
    #[error("{0} bytes after the payload")]
    TrailingBytes(u64),
    /// The payload does not match its checksum.
    #[error("checksum mismatch (stored CRC-32 {stored:08x}, payload has {computed:08x})")]
    Checksum {
        /// CRC-32 in the header.
        stored: u32,
        /// CRC-32 of the payload.
        computed: u32,
    },
}

/// CRC-32 of `bytes` (the one checksum of every file hig-env writes).
pub fn checksum(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// The header and `payload` of a file of kind `magic`, version `version`.
pub fn encode(magic: &[u8; 8], version: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&checksum(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// The payload of `bytes`, checked against the header: kind, version, length and checksum.
pub fn decode<'a>(bytes: &'a [u8], magic: &[u8; 8], version: u32) -> Result<&'a [u8], FrameError> {
    let magic_len = bytes.len().min(magic.len());
    if bytes[..magic_len] != magic[..magic_len] {
        return Err(FrameError::OtherKind {
            expected: String::from_utf8_lossy(magic).into_owned(),
        });
    }
    let truncated = |expected: u64| FrameError::Truncated {
        expected,
        found: bytes.len() as u64,
    };
    if bytes.len() < 12 {
        return Err(truncated(HEADER_LEN as u64));
    }
    let found = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if found != version {
        return Err(FrameError::Version {
            found,
            supported: version,
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(truncated(HEADER_LEN as u64));
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[12..20]);
    let len = u64::from_le_bytes(len);
    let stored = u32::from_le_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    let payload = &bytes[HEADER_LEN..];
    let have = payload.len() as u64;
    if have < len {
        return Err(truncated((HEADER_LEN as u64).saturating_add(len)));
    }
    if have > len {
        return Err(FrameError::TrailingBytes(have - len));
    }
    let computed = checksum(payload);
    if computed != stored {
        return Err(FrameError::Checksum { stored, computed });
    }
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksum_is_the_standard_crc32() {
        // The CRC-32 check value of the ASCII digits 1..9.
        assert_eq!(checksum(b"123456789"), 0xcbf4_3926);
        assert_eq!(checksum(b""), 0);
    }

    #[test]
    fn round_trip_and_every_failure() {
        let m = b"HIGTEST!";
        let f = encode(m, 3, b"payload");
        assert_eq!(f.len(), HEADER_LEN + 7);
        assert_eq!(decode(&f, m, 3).unwrap(), b"payload");
        assert!(matches!(decode(&f, b"HIGOTHER", 3), Err(FrameError::OtherKind { .. })));
        assert!(matches!(decode(b"", m, 3), Err(FrameError::Truncated { .. })));
        assert_eq!(decode(&f, m, 4), Err(FrameError::Version { found: 3, supported: 4 }));
        assert!(matches!(
            decode(&f[..f.len() - 1], m, 3),
            Err(FrameError::Truncated { .. })
        ));
        assert!(matches!(decode(&f[..10], m, 3), Err(FrameError::Truncated { .. })));
        let mut long = f.clone();
        long.push(0);
        assert_eq!(decode(&long, m, 3), Err(FrameError::TrailingBytes(1)));
        for bit in 0..7 * 8 {
            let mut g = f.clone();
            g[HEADER_LEN + bit / 8] ^= 1 << (bit % 8);
            assert!(
                matches!(decode(&g, m, 3), Err(FrameError::Checksum { .. })),
                "bit {bit}"
            );
        }
    }
}
