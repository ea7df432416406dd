//! Class selection: which homotopy classes (reduced h-signatures) a dataset keeps.
//!
//! A class is kept when it has at least `min_class_count` training tracks; the empty word `()`
//! (paths that cross no ray) is left out unless `include_empty` (the paper's ablation, section
//! VI-C). Per-class caps bound the training and test tracks of each class (paper: ATC 100 / 20,
//! simulated 48 / 12).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::DataError;
use crate::{Scene, Word};

/// Parameters of class selection.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ClassConfig {
    /// Keep a class with at least this many training tracks.
    pub min_class_count: usize,
    /// At most this many training tracks per class (`None`: all).
    pub max_train_per_class: Option<usize>,
    /// At most this many test tracks per class (`None`: all).
    pub max_test_per_class: Option<usize>,
    /// Keep the empty-word class `()`.
    pub include_empty: bool,
}

impl ClassConfig {
    /// ATC: caps 100 train / 20 test per class as the paper. The paper kept classes with 100
    /// training tracks from two full raw days; the shared 1 Hz data is a subset of one day, so
    /// the default threshold is 8 training tracks (10 tracks in all at the 80/20 split).
    pub fn atc() -> ClassConfig {
        ClassConfig {
            min_class_count: 8,
            max_train_per_class: Some(100),
            max_test_per_class: Some(20),
            include_empty: false,
        }
    }

    /// THÖR: the shared run has about a hundred tracks, so classes need 5 training tracks;
    /// caps 100 / 20.
    pub fn thor() -> ClassConfig {
        ClassConfig {
            min_class_count: 5,
            max_train_per_class: Some(100),
            max_test_per_class: Some(20),
            include_empty: false,
        }
    }

    /// Simulated scenes: 48 train / 12 test per class, as the paper.
    pub fn sim() -> ClassConfig {
        ClassConfig {
            min_class_count: 48,
            max_train_per_class: Some(48),
            max_test_per_class: Some(12),
            include_empty: false,
        }
    }

    /// Defaults by scene name: `atc`, `thor`, anything else the simulated ones.
    pub fn for_scene(scene: &Scene) -> ClassConfig {
        match scene.name.as_str() {
            "atc" => Self::atc(),
            "thor" => Self::thor(),
            _ => Self::sim(),
        }
    }

    /// Defaults for the synthetic dataset of a scene: the paper's class sizes, which the
    /// generator supplies (ATC: 13 classes of 100 train / 20 test; THÖR: 6 classes; simulated
    /// scenes as [`ClassConfig::sim`]).
    pub fn synthetic_for_scene(scene: &Scene) -> ClassConfig {
        match scene.name.as_str() {
            "atc" => ClassConfig {
                min_class_count: 90,
                ..Self::atc()
            },
            "thor" => ClassConfig {
                min_class_count: 70,
                ..Self::thor()
            },
            _ => Self::sim(),
        }
    }

    /// Check the values.
    pub fn validate(&self) -> Result<(), DataError> {
        if self.min_class_count == 0 {
            return Err(DataError::config("min_class_count", 0, "must be at least 1"));
        }
        if self.max_train_per_class == Some(0) {
            return Err(DataError::config("max_train_per_class", 0, "must be at least 1"));
        }
        Ok(())
    }
}

/// Number of tracks per label.
pub fn class_counts<'a>(labels: impl IntoIterator<Item = &'a Word>) -> BTreeMap<Word, usize> {
    let mut m = BTreeMap::new();
    for w in labels {
        *m.entry(w.clone()).or_insert(0) += 1;
    }
    m
}

/// The classes kept, in word order, from the number of training tracks of each label.
pub fn select_classes(train_counts: &BTreeMap<Word, usize>, cfg: &ClassConfig) -> Vec<Word> {
    train_counts
        .iter()
        .filter(|(w, &n)| (cfg.include_empty || !w.is_empty()) && n >= cfg.min_class_count)
        .map(|(w, _)| w.clone())
        .collect()
}

/// `(+1)x7, ()x40`: counts by decreasing size, for messages.
pub fn summary(counts: &BTreeMap<Word, usize>) -> String {
    if counts.is_empty() {
        return "no track survived cleaning".into();
    }
    let mut v: Vec<(&Word, &usize)> = counts.iter().collect();
    v.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    v.iter().map(|(w, n)| format!("{w}x{n}")).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selection() {
        let labels: Vec<Word> = [vec![1], vec![1], vec![1], vec![], vec![], vec![], vec![2, -1]]
            .into_iter()
            .map(Word)
            .collect();
        let c = class_counts(&labels);
        assert_eq!(c[&Word(vec![1])], 3);
        let mut cfg = ClassConfig {
            min_class_count: 2,
            max_train_per_class: None,
            max_test_per_class: None,
            include_empty: false,
        };
        assert_eq!(select_classes(&c, &cfg), vec![Word(vec![1])]);
        cfg.include_empty = true;
        assert_eq!(select_classes(&c, &cfg), vec![Word::empty(), Word(vec![1])]);
        cfg.min_class_count = 1;
        assert_eq!(select_classes(&c, &cfg).len(), 3);
        assert_eq!(summary(&c), "()x3, (+1)x3, (+2,-1)x1");
        cfg.min_class_count = 0;
        assert!(cfg.validate().is_err());
    }
}
