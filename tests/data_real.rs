//! Real pedestrian data, read at run time from the shared data folder
//! (`$HIG_ENV_SHARED_DATA`, else `shared/data` beside the repository or one of its parents).
//! Each test skips, saying why, when the data is absent, and fails instead under
//! `HIG_ENV_REQUIRE_DATA=1` (set by CI).

use hig_env::data::classes::{class_counts, summary};
use hig_env::data::clean::clean_tracks;
use hig_env::data::loaders::{load_path, Format};
use hig_env::data::source::{load_from_source, load_implicit_crowds, resolve_source_with};
use hig_env::data::{cache::CachePolicy, CleaningConfig, DataSource, DatasetConfig, TrackSource};
use hig_env::Scene;

#[path = "common/support.rs"]
mod support;

#[test]
fn atc_paper_cleaning_gives_ten_classes() {
    let Some(dir) = support::require_data("atc") else {
        return;
    };
    let scene = Scene::builtin("atc").unwrap();
    let tracks = load_path(&dir, &[Format::Atc1Hz, Format::AtcRaw]).unwrap();
    assert_eq!(tracks.len(), 2315, "persons summed over the eight hour files");
    let cleaned = clean_tracks(&scene, &tracks, &CleaningConfig::atc()).unwrap();
    let counts = class_counts(cleaned.kept.iter().map(|t| &t.label));
    println!(
        "ATC cleaned: {} of {} tracks; rejected {:?}",
        cleaned.kept.len(),
        tracks.len(),
        cleaned.rejected
    );
    println!("ATC classes: {}", summary(&counts));
    let big = counts.iter().filter(|(w, &n)| !w.is_empty() && n >= 10).count();
    assert!(big >= 10, "{big} classes with >= 10 tracks");

    // The same through the source resolution: the shared folder holds atc/.
    let root = dir.parent().unwrap();
    let src = resolve_source_with("atc", Some(root), None, None, 0).unwrap();
    let cfg = DatasetConfig::for_scene(&scene);
    let (tr, te) = load_from_source(&scene, &src, &cfg, &CachePolicy::Off).unwrap();
    assert!(tr.classes.len() >= 10, "{} classes", tr.classes.len());
    assert!(matches!(tr.source, DataSource::Real(_)));
    println!(
        "ATC dataset: {} classes, train {:?}, test {:?}",
        tr.classes.len(),
        tr.class_counts(),
        te.class_counts()
    );
    assert!(tr.class_counts().iter().all(|&n| n >= cfg.classes.min_class_count));
}

#[test]
fn atc_split_by_files() {
    let Some(dir) = support::require_data("atc/online-mod_1hz_20121024") else {
        return;
    };
    let scene = Scene::builtin("atc").unwrap();
    let train = dir.join("atc-1024-10_train.csv");
    let test = dir.join("atc-1024-12_test.csv");
    let src = resolve_source_with("atc", Some(&train), Some(&test), None, 0).unwrap();
    assert!(matches!(&src, TrackSource::Real { test: Some(t), .. } if t.len() == 1));
    let mut cfg = DatasetConfig::for_scene(&scene);
    cfg.classes.min_class_count = 5;
    let (tr, te) = load_from_source(&scene, &src, &cfg, &CachePolicy::Off).unwrap();
    println!(
        "ATC hour 10 train / hour 12 test: {:?} / {:?}",
        tr.class_counts(),
        te.class_counts()
    );
    assert!(!tr.is_empty() && !te.is_empty());
    assert_eq!(tr.classes, te.classes);
}

#[test]
fn thor_loads_and_labels() {
    let Some(dir) = support::require_data("thor") else {
        return;
    };
    let scene = Scene::builtin("thor").unwrap();
    let src = resolve_source_with("thor", Some(&dir), None, None, 0).unwrap();
    let TrackSource::Real { train, .. } = &src else {
        panic!("{src:?}")
    };
    assert_eq!(train.len(), 1, "only the Experiment-3 file: {train:?}");
    let tracks = load_path(&train[0], &[Format::Thor]).unwrap();
    assert_eq!(tracks.len(), 126);
    let cleaned = clean_tracks(&scene, &tracks, &CleaningConfig::thor()).unwrap();
    let counts = class_counts(cleaned.kept.iter().map(|t| &t.label));
    println!(
        "THOR cleaned: {} of {}; rejected {:?}",
        cleaned.kept.len(),
        tracks.len(),
        cleaned.rejected
    );
    println!("THOR classes: {}", summary(&counts));
    assert!(counts.keys().filter(|w| !w.is_empty()).count() >= 2);
    let (tr, te) = load_from_source(&scene, &src, &DatasetConfig::for_scene(&scene), &CachePolicy::Off).unwrap();
    println!(
        "THOR dataset: {:?} train {:?} test {:?}",
        tr.classes,
        tr.class_counts(),
        te.class_counts()
    );
    assert!(!tr.classes.is_empty());
}

#[test]
fn implicit_crowds_outputs_load_and_label() {
    let Some(dir) = support::require_data("implicit-crowds/snapshot_650182e") else {
        return;
    };
    for name in ["singleObs", "twoObs", "exits", "grid4", "grid9", "maze"] {
        let scenario = dir.join(format!("{name}.csv"));
        let output = dir.join(format!("{name}Output.csv"));
        // The paper's 48 / 12 per class where the file is big enough; smaller thresholds for the
        // 160-track exits runs and the single-run files (10 tracks: every class, no test part).
        let (sc, _) = hig_env::data::loaders::implicit_crowds::load_pair(&scenario, &output).unwrap();
        let mut c = DatasetConfig::for_scene(&sc.to_scene(name).unwrap());
        match name {
            "exits" => c.classes.min_class_count = 10,
            "grid4" | "grid9" | "maze" => {
                c.classes.min_class_count = 1;
                c.classes.include_empty = true;
                c.test_fraction = 0.0;
            }
            _ => {}
        }
        let cfg = Some(&c);
        let (scene, tr, te) = load_implicit_crowds(&scenario, &output, cfg).unwrap();
        let (_, tracks) = hig_env::data::loaders::implicit_crowds::load_pair(&scenario, &output).unwrap();
        let cleaned = clean_tracks(&scene, &tracks, &CleaningConfig::sim()).unwrap();
        let counts = class_counts(cleaned.kept.iter().map(|t| &t.label));
        println!(
            "{name}: {} obstacles, {} tracks, {} cleaned, rejected {:?}; classes {}; dataset train {:?} test {:?}",
            scene.n_obstacles(),
            tracks.len(),
            cleaned.kept.len(),
            cleaned.rejected,
            summary(&counts),
            tr.class_counts(),
            te.class_counts()
        );
        assert!(!tr.is_empty());
    }
}
