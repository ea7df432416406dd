//! Seeded, stratified train/test splits and the assembly of [`Dataset`]s.
//!
//! Random split (the paper's `reclean_retrain.py`, seeded): for each class with n tracks,
//! `n_train = floor((1 - test_fraction) n)` tracks are drawn for the training part and the rest
//! form the test part; a class is kept when `n_train >= min_class_count`, and then at most
//! `max_train_per_class` tracks of the training part and `max_test_per_class` of the test part
//! are drawn. Separate split: training and test tracks come from different files (other hours
//! or days); classes are chosen from the training tracks and the test tracks of other classes
//! are left out. All draws use one `ChaCha8Rng` seeded with `seed`, classes in word order; the
//! test list is shuffled, the training list is grouped by class.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::classes::{class_counts, select_classes, summary, ClassConfig};
use super::clean::{clean_tracks, CleaningConfig, CleaningReport, LabelledTrack};
use super::{DataError, DataSource, Dataset, Track};
use crate::{Scene, Word};

/// A split of labelled tracks: kept classes and the indices of the training and test tracks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Split {
    /// Kept classes, in word order.
    pub classes: Vec<Word>,
    /// Indices of the training tracks (into the training labels), grouped by class.
    pub train: Vec<usize>,
    /// Indices of the test tracks (into the labels the test part was drawn from), shuffled.
    pub test: Vec<usize>,
}

fn check_fraction(test_fraction: f64) -> Result<(), DataError> {
    if !(0.0..1.0).contains(&test_fraction) {
        return Err(DataError::config("test_fraction", test_fraction, "must be in [0, 1)"));
    }
    Ok(())
}

fn indices_by_class(labels: &[Word], classes: &[Word]) -> Vec<Vec<usize>> {
    let mut by = vec![Vec::new(); classes.len()];
    for (i, w) in labels.iter().enumerate() {
        if let Ok(k) = classes.binary_search(w) {
            by[k].push(i);
        }
    }
    by
}

fn cap(n: usize, max: Option<usize>) -> usize {
    max.map_or(n, |m| n.min(m))
}

/// Stratified random split of one set of labelled tracks.
pub fn stratified_split(labels: &[Word], cfg: &ClassConfig, test_fraction: f64, seed: u64) -> Result<Split, DataError> {
    cfg.validate()?;
    check_fraction(test_fraction)?;
    let n_train = |n: usize| ((1.0 - test_fraction) * n as f64 + 1e-9).floor() as usize;
    let counts = class_counts(labels);
    let train_counts = counts.iter().map(|(w, &n)| (w.clone(), n_train(n))).collect();
    let classes = select_classes(&train_counts, cfg);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for mut idx in indices_by_class(labels, &classes) {
        idx.shuffle(&mut rng);
        let k = n_train(idx.len());
        let (tr, te) = idx.split_at(k);
        train.extend_from_slice(&tr[..cap(tr.len(), cfg.max_train_per_class)]);
        test.extend_from_slice(&te[..cap(te.len(), cfg.max_test_per_class)]);
    }
    test.shuffle(&mut rng);
    Ok(Split { classes, train, test })
}

/// Split with training and test tracks from different sources: classes from the training
/// labels, caps applied to each side; `test` indexes `test_labels`.
pub fn separate_split(
    train_labels: &[Word],
    test_labels: &[Word],
    cfg: &ClassConfig,
    seed: u64,
) -> Result<Split, DataError> {
    cfg.validate()?;
    let classes = select_classes(&class_counts(train_labels), cfg);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut train = Vec::new();
    for mut idx in indices_by_class(train_labels, &classes) {
        idx.shuffle(&mut rng);
        train.extend_from_slice(&idx[..cap(idx.len(), cfg.max_train_per_class)]);
    }
    let mut test = Vec::new();
    for mut idx in indices_by_class(test_labels, &classes) {
        idx.shuffle(&mut rng);
        test.extend_from_slice(&idx[..cap(idx.len(), cfg.max_test_per_class)]);
    }
    test.shuffle(&mut rng);
    Ok(Split { classes, train, test })
}

/// The default fraction of each class held out for testing.
pub const DEFAULT_TEST_FRACTION: f64 = 0.2;

/// Everything that defines a dataset built from raw tracks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetConfig {
    /// Cleaning rules.
    pub cleaning: CleaningConfig,
    /// Class selection.
    pub classes: ClassConfig,
    /// Fraction of each class held out for testing (random split only).
    pub test_fraction: f64,
    /// Seed of the split.
    pub seed: u64,
}

impl DatasetConfig {
    /// The defaults of a scene ([`CleaningConfig::for_scene`], [`ClassConfig::for_scene`]),
    /// test fraction [`DEFAULT_TEST_FRACTION`], seed 0.
    pub fn for_scene(scene: &Scene) -> DatasetConfig {
        DatasetConfig {
            cleaning: CleaningConfig::for_scene(scene),
            classes: ClassConfig::for_scene(scene),
            test_fraction: DEFAULT_TEST_FRACTION,
            seed: 0,
        }
    }

    /// Check every value.
    pub fn validate(&self) -> Result<(), DataError> {
        self.cleaning.validate()?;
        self.classes.validate()?;
        check_fraction(self.test_fraction)
    }
}

fn assemble(
    scene: &Scene,
    t_len: usize,
    tracks: &[LabelledTrack],
    idx: &[usize],
    classes: &[Word],
    source: &DataSource,
) -> Dataset {
    Dataset {
        scene: scene.name.clone(),
        t_len,
        trajectories: idx.iter().map(|&i| tracks[i].points.clone()).collect(),
        class_of: idx
            .iter()
            .map(|&i| classes.binary_search(&tracks[i].label).unwrap_or(0))
            .collect(),
        classes: classes.to_vec(),
        source: source.clone(),
        cleaning: CleaningReport::default(),
    }
}

/// Clean, label and split raw tracks into (train, test), the datasets marked
/// [`DataSource::Synthetic`] (the entry point for generated tracks; real data goes through
/// [`build_dataset_from`]).
pub fn build_dataset(scene: &Scene, tracks: Vec<Track>, cfg: &DatasetConfig) -> Result<(Dataset, Dataset), DataError> {
    build_dataset_from(scene, tracks, None, cfg, DataSource::Synthetic)
}

/// Clean, label and split into (train, test). With `test_tracks`, training and test tracks come
/// from those two sets ([`separate_split`]); otherwise `tracks` is split at random
/// ([`stratified_split`]). Fails with [`DataError::NoClasses`] when no class is kept.
pub fn build_dataset_from(
    scene: &Scene,
    tracks: Vec<Track>,
    test_tracks: Option<Vec<Track>>,
    cfg: &DatasetConfig,
    source: DataSource,
) -> Result<(Dataset, Dataset), DataError> {
    cfg.validate()?;
    let t_len = cfg.cleaning.t_len;
    let cleaned = clean_tracks(scene, &tracks, &cfg.cleaning)?;
    let (train, train_report) = (cleaned.kept, cleaned.report);
    let labels: Vec<Word> = train.iter().map(|t| t.label.clone()).collect();
    let mut test_report = None;
    let (split, test) = match test_tracks {
        None => (
            stratified_split(&labels, &cfg.classes, cfg.test_fraction, cfg.seed)?,
            None,
        ),
        Some(tt) => {
            let cleaned = clean_tracks(scene, &tt, &cfg.cleaning)?;
            test_report = Some(cleaned.report);
            let test = cleaned.kept;
            let test_labels: Vec<Word> = test.iter().map(|t| t.label.clone()).collect();
            (
                separate_split(&labels, &test_labels, &cfg.classes, cfg.seed)?,
                Some(test),
            )
        }
    };
    if split.classes.is_empty() {
        return Err(DataError::NoClasses {
            scene: scene.name.clone(),
            min_class_count: cfg.classes.min_class_count,
            summary: summary(&class_counts(&labels)),
        });
    }
    let test_pool = test.as_deref().unwrap_or(&train);
    let mut train_ds = assemble(scene, t_len, &train, &split.train, &split.classes, &source);
    let mut test_ds = assemble(scene, t_len, test_pool, &split.test, &split.classes, &source);
    test_ds.cleaning = test_report.unwrap_or_else(|| train_report.clone());
    train_ds.cleaning = train_report;
    Ok((train_ds, test_ds))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels() -> Vec<Word> {
        let mut v = Vec::new();
        for (w, n) in [(vec![1], 50), (vec![-1, 2], 30), (vec![], 40), (vec![3], 4)] {
            v.extend(std::iter::repeat_n(Word(w), n));
        }
        v
    }

    fn cfg() -> ClassConfig {
        ClassConfig {
            min_class_count: 10,
            max_train_per_class: Some(20),
            max_test_per_class: Some(5),
            include_empty: false,
        }
    }

    #[test]
    fn stratified_counts_and_caps() {
        let l = labels();
        let s = stratified_split(&l, &cfg(), 0.2, 7).unwrap();
        assert_eq!(s.classes, vec![Word(vec![-1, 2]), Word(vec![1])]);
        let count = |idx: &[usize], w: &[i32]| idx.iter().filter(|&&i| l[i].0 == w).count();
        assert_eq!(count(&s.train, &[1]), 20);
        assert_eq!(count(&s.test, &[1]), 5);
        assert_eq!(count(&s.train, &[-1, 2]), 20);
        assert_eq!(count(&s.test, &[-1, 2]), 5);
        // Train and test are disjoint.
        assert!(s.train.iter().all(|i| !s.test.contains(i)));
        // Without caps every track of a kept class is used: floor(0.8 * 30) = 24 / 6.
        let mut c = cfg();
        c.max_train_per_class = None;
        c.max_test_per_class = None;
        c.include_empty = true;
        let s = stratified_split(&l, &c, 0.2, 7).unwrap();
        assert_eq!(s.classes.len(), 3);
        assert_eq!(count(&s.train, &[-1, 2]), 24);
        assert_eq!(count(&s.test, &[-1, 2]), 6);
        assert_eq!(s.train.len() + s.test.len(), 120);
        assert!(stratified_split(&l, &c, 1.0, 7).is_err());
    }

    #[test]
    fn seeds() {
        let l = labels();
        let a = stratified_split(&l, &cfg(), 0.2, 1).unwrap();
        assert_eq!(a, stratified_split(&l, &cfg(), 0.2, 1).unwrap());
        let b = stratified_split(&l, &cfg(), 0.2, 2).unwrap();
        assert_ne!(a.train, b.train);
        assert_ne!(a.test, b.test);
    }

    #[test]
    fn separate_sources() {
        let l = labels();
        let t: Vec<Word> = [vec![1], vec![3], vec![1], vec![-1, 2], vec![]]
            .into_iter()
            .map(Word)
            .collect();
        let s = separate_split(&l, &t, &cfg(), 0).unwrap();
        assert_eq!(s.classes, vec![Word(vec![-1, 2]), Word(vec![1])]);
        assert_eq!(s.train.len(), 40);
        let mut test = s.test.clone();
        test.sort();
        assert_eq!(test, vec![0, 2, 3]);
    }

    #[test]
    fn build_from_tracks() {
        let scene = Scene::builtin("sim3").unwrap();
        let mut tracks = Vec::new();
        for i in 0..30 {
            let y = if i % 2 == 0 { 5.0 } else { -8.0 } + i as f64 * 0.01;
            let pts: Vec<_> = (0..25).map(|k| [-10.0 + 20.0 * k as f64 / 24.0, y]).collect();
            tracks.push(Track {
                id: i.to_string(),
                times: (0..25).map(|k| k as f64).collect(),
                points: pts,
                read: Default::default(),
            });
        }
        let mut cfg = DatasetConfig::for_scene(&scene);
        cfg.classes.min_class_count = 5;
        let (tr, te) = build_dataset(&scene, tracks.clone(), &cfg).unwrap();
        assert_eq!(tr.classes, vec![Word(vec![1, 2, 3])]);
        assert_eq!((tr.len(), te.len()), (12, 3));
        assert_eq!(tr.trajectories[0].len(), 100);
        assert_eq!(tr.source, DataSource::Synthetic);
        cfg.classes.include_empty = true;
        let (tr, _) = build_dataset(&scene, tracks.clone(), &cfg).unwrap();
        assert_eq!(tr.class_counts(), vec![12, 12]);
        cfg.classes.min_class_count = 100;
        let e = build_dataset(&scene, tracks, &cfg).unwrap_err();
        assert!(matches!(e, DataError::NoClasses { .. }), "{e}");
        assert!(e.to_string().contains("(+1,+2,+3)x15"), "{e}");
    }
}
