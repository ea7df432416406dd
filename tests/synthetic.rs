//! The synthetic generator on every built-in scene: validity of every track, class counts of
//! the paper's table, determinism, and the disk cache.

use std::collections::BTreeMap;
use std::path::PathBuf;

use hig_env::data::synthetic::{
    cache, generate, generate_cached_in, generate_with_progress, CacheStatus, SyntheticConfig, SyntheticError,
};
use hig_env::data::Track;
use hig_env::{Scene, Word};

/// The paper's Table I: scene, number of non-empty classes H, tracks needed per class
/// (train + test: 48 + 12 for the simulated scenes and THÖR, 100 + 20 for ATC).
const PAPER: [(&str, usize, usize); 7] = [
    ("sim3", 4, 60),
    ("sim4", 6, 60),
    ("sim5", 7, 60),
    ("sim6", 11, 60),
    ("sim7", 12, 60),
    ("thor", 6, 60),
    ("atc", 13, 120),
];

/// Independent check of one track: every sample outside every obstacle and inside the domain,
/// both ends strictly within 2 m of the boundary, times increasing at the config's `dt`.
fn assert_valid(scene: &Scene, cfg: &SyntheticConfig, t: &Track) {
    assert!(t.points.len() >= 2 && t.points.len() == t.times.len(), "{}", t.id);
    for (i, &p) in t.points.iter().enumerate() {
        assert_eq!(scene.obstacle_at(p), None, "{} sample {i} {p:?} in an obstacle", t.id);
        assert!(scene.in_domain(p), "{} sample {i} {p:?} outside the domain", t.id);
    }
    for p in [t.points[0], t.points[t.points.len() - 1]] {
        let d = scene.distance_to_boundary(p);
        assert!(d < 2.0, "{}: end {p:?} is {d} m from the boundary", t.id);
    }
    for w in t.times.windows(2) {
        assert!((w[1] - w[0] - cfg.dt).abs() < 1e-6, "{}: step {}", t.id, w[1] - w[0]);
    }
}

fn class_sizes(scene: &Scene, tracks: &[Track]) -> BTreeMap<Word, usize> {
    let mut m = BTreeMap::new();
    for t in tracks {
        *m.entry(scene.reduced_signature(&t.points).unwrap()).or_insert(0) += 1;
    }
    m
}

#[test]
fn every_scene_is_valid_and_has_the_paper_classes() {
    for (name, h, per_class) in PAPER {
        let scene = Scene::builtin(name).unwrap();
        let cfg = SyntheticConfig::for_scene(name).unwrap();
        let (tracks, stats) = generate_with_progress(&scene, &cfg, 0, &|_, _| {}).unwrap();
        assert_eq!(stats.tracks, tracks.len());
        // Almost every walker makes it (a few may be dropped as stuck or failing a check).
        assert!(tracks.len() as f64 >= 0.99 * cfg.n_walkers as f64, "{name}: {stats:?}");
        for t in &tracks {
            assert_valid(&scene, &cfg, t);
        }
        let sizes = class_sizes(&scene, &tracks);
        let big = sizes.iter().filter(|(w, &n)| !w.is_empty() && n >= per_class).count();
        assert!(
            big >= h,
            "{name}: {big} non-empty classes with >= {per_class} tracks, need {h}: {sizes:?}"
        );
    }
}

#[test]
fn same_seed_same_tracks_other_seed_other_tracks() {
    for name in ["sim5", "thor"] {
        let scene = Scene::builtin(name).unwrap();
        let cfg = SyntheticConfig::for_scene(name).unwrap().with_walkers(150);
        let a = generate(&scene, &cfg, 7).unwrap();
        let b = generate(&scene, &cfg, 7).unwrap();
        assert_eq!(a, b, "{name}");
        // Sessions are seeded independently, so the thread count does not matter.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let one = pool.install(|| generate(&scene, &cfg, 7).unwrap());
        assert_eq!(a, one, "{name} on one thread");
        let c = generate(&scene, &cfg, 8).unwrap();
        assert_ne!(
            a.iter().map(|t| &t.points).collect::<Vec<_>>(),
            c.iter().map(|t| &t.points).collect::<Vec<_>>()
        );
    }
}

#[test]
fn progress_counts_sessions() {
    let scene = Scene::builtin("sim3").unwrap();
    let cfg = SyntheticConfig::for_scene("sim3").unwrap().with_walkers(250);
    let calls = std::sync::Mutex::new(Vec::new());
    generate_with_progress(&scene, &cfg, 1, &|done, total| {
        calls.lock().unwrap().push((done, total))
    })
    .unwrap();
    let mut calls = calls.into_inner().unwrap();
    calls.sort();
    let total = 250usize.div_ceil(cfg.chunk_walkers);
    assert_eq!(calls, (1..=total).map(|d| (d, total)).collect::<Vec<_>>());
}

#[test]
fn bad_configs_are_errors() {
    assert!(matches!(
        SyntheticConfig::for_scene("mars"),
        Err(SyntheticError::UnknownScene { .. })
    ));
    let scene = Scene::builtin("sim3").unwrap();
    let cfg = SyntheticConfig::for_scene("sim4").unwrap();
    assert!(matches!(
        generate(&scene, &cfg, 0),
        Err(SyntheticError::SceneMismatch { .. })
    ));
    let mut cfg = SyntheticConfig::for_scene("sim3").unwrap();
    cfg.dt = 0.3; // not a multiple of sim_dt = 0.2
    assert!(matches!(
        generate(&scene, &cfg, 0),
        Err(SyntheticError::InvalidConfig { .. })
    ));
    let mut cfg = SyntheticConfig::for_scene("sim3").unwrap();
    cfg.speed.min = f64::NAN;
    let err = generate(&scene, &cfg, 0).unwrap_err();
    assert!(err.to_string().contains("speed"), "{err}");
    let cfg = SyntheticConfig::for_scene("sim3").unwrap().with_walkers(0);
    assert!(matches!(
        generate(&scene, &cfg, 0),
        Err(SyntheticError::InvalidConfig { .. })
    ));
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hig-env-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn cache_hits_and_repairs_corrupt_files() {
    let dir = temp_dir("cache");
    let scene = Scene::builtin("sim3").unwrap();
    let cfg = SyntheticConfig::for_scene("sim3").unwrap().with_walkers(60);
    let none = &|_: usize, _: usize| {};
    let (a, status, stats) = generate_cached_in(Some(&dir), &scene, &cfg, 3, none).unwrap();
    let path = cache::cache_path_in(&dir, &cfg, 3);
    assert_eq!(status, CacheStatus::Stored(path.clone()));
    assert!(stats.is_some());
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.starts_with("sim3-g") && name.contains("-s3-") && name.ends_with(".bin"),
        "{name}"
    );

    let (b, status, stats) = generate_cached_in(Some(&dir), &scene, &cfg, 3, none).unwrap();
    assert_eq!(status, CacheStatus::Hit(path.clone()));
    assert!(stats.is_none());
    assert_eq!(a, b);

    // Corrupt the payload (one byte), then truncate: both are regenerated, never an error.
    let mut bytes = std::fs::read(&path).unwrap();
    let k = bytes.len() - 10;
    bytes[k] ^= 0x55;
    std::fs::write(&path, &bytes).unwrap();
    let (c, status, _) = generate_cached_in(Some(&dir), &scene, &cfg, 3, none).unwrap();
    assert!(matches!(status, CacheStatus::Replaced(..)), "{status:?}");
    assert_eq!(a, c);
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let (d, status, _) = generate_cached_in(Some(&dir), &scene, &cfg, 3, none).unwrap();
    assert!(matches!(status, CacheStatus::Replaced(..)), "{status:?}");
    assert_eq!(a, d);
    std::fs::write(&path, b"not a cache file").unwrap();
    let (e, status, _) = generate_cached_in(Some(&dir), &scene, &cfg, 3, none).unwrap();
    assert!(matches!(status, CacheStatus::Replaced(..)), "{status:?}");
    assert_eq!(a, e);
    assert!(cache::read_cache(&path, &cfg, 3).is_ok());

    // Another seed or config is another file; a file read under the wrong key is refused.
    assert_ne!(cache::cache_path_in(&dir, &cfg, 4), path);
    let other = cfg.clone().with_walkers(61);
    assert_ne!(cache::cache_path_in(&dir, &other, 3), path);
    assert!(cache::read_cache(&path, &other, 3).is_err());
    assert!(cache::read_cache(&path, &cfg, 4).is_err());

    // No cache folder: generated, not stored.
    let (f, status, _) = generate_cached_in(None, &scene, &cfg, 3, none).unwrap();
    assert!(matches!(status, CacheStatus::Uncached(_)));
    assert_eq!(a, f);
    let _ = std::fs::remove_dir_all(&dir);
}
