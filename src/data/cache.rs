//! Dataset entries of the on-disk cache ([`crate::cache`], which owns the folder, the file
//! header and the rebuild policy).
//!
//! One entry per (scene, source, parameters, seed) in `<cache folder>/datasets/`, keyed by the
//! postcard bytes of the scene geometry, the source description and the
//! [`DatasetConfig`](super::DatasetConfig) ([`super::source::cache_key`]); the data is the
//! postcard `(train, test)` pair. A decoded pair is checked ([`check`]: finite points, class
//! indices in range, one length per trajectory), so a NaN written into a cache file is caught
//! like a flipped bit: the file is rebuilt with a warning naming it.

use crate::cache::EntryKind;
pub use crate::cache::{CachePolicy, CACHE_ENV};

use super::Dataset;

/// Version of what a cached dataset holds; bump it when cleaning, labelling or splitting
/// changes.
pub const CACHE_VERSION: u32 = 3;

/// The dataset entries.
pub const KIND: EntryKind = EntryKind {
    folder: "datasets",
    magic: b"HIGENVDS",
    version: CACHE_VERSION,
};

/// Why a decoded dataset cannot be used, or `Ok`.
pub fn check(d: &Dataset) -> Result<(), String> {
    if d.class_of.len() != d.trajectories.len() {
        return Err(format!(
            "{} class indices for {} trajectories",
            d.class_of.len(),
            d.trajectories.len()
        ));
    }
    for (i, tr) in d.trajectories.iter().enumerate() {
        if tr.len() != d.t_len {
            return Err(format!("trajectory {i} has {} points, T = {}", tr.len(), d.t_len));
        }
        if let Some(t) = tr.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(format!("trajectory {i} point {t} is not finite: {:?}", tr[t]));
        }
        if d.class_of[i] >= d.classes.len() {
            return Err(format!(
                "trajectory {i} has class index {} of {}",
                d.class_of[i],
                d.classes.len()
            ));
        }
    }
    Ok(())
}

/// Decode and [`check`] a cached (train, test) pair.
pub fn decode(bytes: &[u8]) -> Result<(Dataset, Dataset), String> {
    let pair: (Dataset, Dataset) = postcard::from_bytes(bytes).map_err(|e| format!("cannot decode: {e}"))?;
    check(&pair.0).map_err(|e| format!("train: {e}"))?;
    check(&pair.1).map_err(|e| format!("test: {e}"))?;
    Ok(pair)
}

/// Encode a (train, test) pair.
pub fn encode(pair: &(Dataset, Dataset)) -> Result<Vec<u8>, String> {
    postcard::to_allocvec(pair).map_err(|e| e.to_string())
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
            cleaning: Default::default(),
        }
    }

    #[test]
    fn round_trip_and_invalid_data() {
        let pair = (ds(3), ds(1));
        assert_eq!(decode(&encode(&pair).unwrap()).unwrap(), pair);
        let mut bad = pair.clone();
        bad.0.trajectories[1][0][1] = f64::NAN;
        assert!(decode(&encode(&bad).unwrap()).unwrap_err().contains("not finite"));
        let mut bad = pair.clone();
        bad.1.class_of[0] = 5;
        assert!(decode(&encode(&bad).unwrap()).unwrap_err().contains("class index"));
        assert!(decode(b"garbage").is_err());
    }
}
