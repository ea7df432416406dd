//! Which data a dataset is built from, and loading it (with the cache).
//!
//! Real data is used when the caller points at it: an explicit `data_dir`, or else the
//! `HIG_ENV_DATA` environment variable. Either may name
//!
//! * a folder holding one sub-folder per data set (`atc/`, `thor/`, `implicit-crowds/`, as in
//!   the shared data folder): the scene's sub-folder is used;
//! * the scene's own folder (for example `.../atc`), used as is when it has no such sub-folder;
//! * a single file.
//!
//! In a folder, files are found recursively and recognised by their first line: for `atc` the
//! ATC raw and 1 Hz CSVs; for `thor` the THÖR CSVs of Experiment 3 (file names containing
//! `thor3` or `exp-3`; all THÖR files if none is so named); for a simulated scene the
//! Implicit-Crowds output of its scenario (`sim3` -> `threeObsExitsVarySizeOutput.csv`,
//! `sim4`..`sim7` -> `rand{Four..Seven}ObsExitsOutput.csv`, any other scene `<name>Output.csv`).
//!
//! An explicit `data_dir` without data for the scene is an error. `HIG_ENV_DATA` is global,
//! so a scene it has no data for falls back to the synthetic generator, as does a call with
//! neither.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::cache::{self, CachePolicy};
use super::classes::ClassConfig;
use super::loaders::implicit_crowds;
use super::loaders::{drop_copies, load_file, load_path, scan_files_reporting, sniff, Format, Unread};
use super::split::{build_dataset_from, DatasetConfig};
use super::{DataError, DataSource, Dataset, Track};
use crate::cache::Outcome;
use crate::Scene;

/// Environment variable naming the real-data folder.
pub const DATA_ENV: &str = "HIG_ENV_DATA";

/// Where the tracks of a dataset come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrackSource {
    /// Real data files.
    Real {
        /// What the user pointed at (reported as the data source).
        root: PathBuf,
        /// Files of the training tracks (all tracks for a random split).
        train: Vec<PathBuf>,
        /// Files of the test tracks, for a split by files.
        test: Option<Vec<PathBuf>>,
        /// The other files of the folders, not read, and why.
        unread: Vec<Unread>,
    },
    /// The built-in synthetic generator, with this seed.
    Synthetic {
        /// Generator seed.
        seed: u64,
    },
}

impl TrackSource {
    /// The [`DataSource`] recorded in datasets built from this source.
    pub fn data_source(&self) -> DataSource {
        match self {
            TrackSource::Real { root, .. } => DataSource::Real(root.display().to_string()),
            TrackSource::Synthetic { .. } => DataSource::Synthetic,
        }
    }
}

/// Raw tracks of a source: training (or all) and, for a split by files, test.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceTracks {
    /// Training tracks (all tracks for a random split).
    pub train: Vec<Track>,
    /// Test tracks, for a split by files.
    pub test: Option<Vec<Track>>,
}

/// The data-set folder name of a scene (`atc`, `thor`, `implicit-crowds`).
pub fn scene_folder(scene: &str) -> &str {
    match scene {
        "atc" => "atc",
        "thor" => "thor",
        _ => "implicit-crowds",
    }
}

/// The file formats a scene's real data may come in.
pub fn scene_formats(scene: &str) -> &'static [Format] {
    match scene {
        "atc" => &[Format::Atc1Hz, Format::AtcRaw],
        "thor" => &[Format::Thor],
        _ => &[Format::ImplicitOutput],
    }
}

/// The Implicit-Crowds scenario behind a simulated scene (`sim3` -> `threeObsExitsVarySize`).
pub fn sim_scenario(scene: &str) -> &str {
    match scene {
        "sim3" => "threeObsExitsVarySize",
        "sim4" => "randFourObsExits",
        "sim5" => "randFiveObsExits",
        "sim6" => "randSixObsExits",
        "sim7" => "randSevenObsExits",
        other => other,
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The data files of `scene` at `path` (a file, the scene's folder, or a folder holding it);
/// empty when there is none.
pub fn scene_files(scene: &str, path: &Path) -> Result<Vec<PathBuf>, DataError> {
    Ok(scene_files_reporting(scene, path)?.0)
}

/// [`scene_files`] with every other file of the folder and why it is not read: the files
/// [`scan_files_reporting`] passes over, the copies among the files read, and the data files of other THÖR experiments or other
/// simulated scenarios (not suspicious: other scenes read them).
pub fn scene_files_reporting(scene: &str, path: &Path) -> Result<(Vec<PathBuf>, Vec<Unread>), DataError> {
    if !path.exists() {
        return Err(DataError::NotFound {
            path: path.display().to_string(),
        });
    }
    if path.is_file() {
        return Ok((vec![path.to_path_buf()], Vec::new()));
    }
    let sub = path.join(scene_folder(scene));
    let dir = if sub.is_dir() { sub } else { path.to_path_buf() };
    let (found, mut unread) = scan_files_reporting(&dir, scene_formats(scene))?;
    let files: Vec<PathBuf> = found.into_iter().map(|(p, _)| p).collect();
    let (keep, other): (Vec<PathBuf>, Vec<PathBuf>) = match scene {
        "atc" => (files, Vec::new()),
        "thor" => {
            let is_exp3 = |p: &PathBuf| {
                let n = file_name(p).to_ascii_lowercase();
                n.contains("thor3") || n.contains("exp-3")
            };
            if files.iter().any(is_exp3) {
                files.into_iter().partition(is_exp3)
            } else {
                (files, Vec::new())
            }
        }
        _ => {
            let want = format!("{}Output.csv", sim_scenario(scene));
            // Other scenarios' files are theirs: not suspicious here.
            for u in &mut unread {
                if file_name(&u.path) != want {
                    u.suspicious = false;
                }
            }
            files.into_iter().partition(|p| file_name(p) == want)
        }
    };
    let reason = match scene {
        "thor" => "a THÖR run of another experiment (the exp-3 runs are read)".to_string(),
        _ => format!(
            "another scenario's file (this scene reads {}Output.csv)",
            sim_scenario(scene)
        ),
    };
    unread.extend(other.into_iter().map(|p| Unread {
        path: p,
        reason: reason.clone(),
        suspicious: false,
    }));
    // Copies are looked for among the files the scene reads only.
    let keep = drop_copies(keep.into_iter().map(|p| (p, ())).collect(), &mut unread)?;
    unread.sort_by(|a, b| a.path.cmp(&b.path));
    Ok((keep.into_iter().map(|(p, _)| p).collect(), unread))
}

/// What `scene` reads, for messages: the formats, and for a simulated scene the one file name.
fn scene_data_description(scene: &str) -> String {
    let formats = scene_formats(scene)
        .iter()
        .map(|f| f.name())
        .collect::<Vec<_>>()
        .join(" or ");
    match scene {
        "atc" | "thor" => format!("file of the expected format ({formats})"),
        _ => format!("{}Output.csv ({formats})", sim_scenario(scene)),
    }
}

/// "no data" naming where it looked and every file it found there and why it was not read.
fn no_data(scene: &str, path: &Path, unread: &[Unread]) -> DataError {
    let files = if unread.is_empty() {
        "; it holds no file".to_string()
    } else {
        let shown: Vec<String> = unread
            .iter()
            .take(10)
            .map(|u| format!("{} ({})", u.path.display(), u.reason))
            .collect();
        let more = unread.len().saturating_sub(10);
        format!(
            "; not read: {}{}",
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )
    };
    DataError::NoData {
        scene: scene.to_string(),
        reason: format!(
            "no {} under {} (looked in {}/{} and in the folder itself){files}",
            scene_data_description(scene),
            path.display(),
            path.display(),
            scene_folder(scene)
        ),
    }
}

/// Decide the source from an explicit `data_dir` / `test_data_dir`, else `env_dir` (the value
/// of `HIG_ENV_DATA`), else the synthetic generator seeded with `seed`.
pub fn resolve_source_with(
    scene: &str,
    data_dir: Option<&Path>,
    test_data_dir: Option<&Path>,
    env_dir: Option<&Path>,
    seed: u64,
) -> Result<TrackSource, DataError> {
    if let Some(dir) = data_dir {
        let (train, mut unread) = scene_files_reporting(scene, dir)?;
        if train.is_empty() {
            return Err(no_data(scene, dir, &unread));
        }
        let test = match test_data_dir {
            Some(t) => {
                let (f, mut more) = scene_files_reporting(scene, t)?;
                if f.is_empty() {
                    return Err(no_data(scene, t, &more));
                }
                // A test file with the same bytes as a training file would put the training
                // tracks among the test ones: it is left out (and warned about).
                let both = train
                    .iter()
                    .map(|p| (p.clone(), false))
                    .chain(f.into_iter().map(|p| (p, true)));
                let f: Vec<PathBuf> = drop_copies(both.collect(), &mut more)?
                    .into_iter()
                    .filter_map(|(p, is_test)| is_test.then_some(p))
                    .collect();
                if f.is_empty() {
                    return Err(no_data(scene, t, &more));
                }
                unread.extend(more);
                Some(f)
            }
            None => None,
        };
        return Ok(TrackSource::Real {
            root: dir.to_path_buf(),
            train,
            test,
            unread,
        });
    }
    if let Some(t) = test_data_dir {
        return Err(DataError::config(
            "test_data_dir",
            t.display(),
            "needs data_dir for the training tracks",
        ));
    }
    if let Some(dir) = env_dir {
        if !dir.exists() {
            return Err(DataError::NoData {
                scene: scene.to_string(),
                reason: format!("{DATA_ENV} = {} does not exist", dir.display()),
            });
        }
        let (train, unread) = scene_files_reporting(scene, dir)?;
        if !train.is_empty() {
            return Ok(TrackSource::Real {
                root: dir.to_path_buf(),
                train,
                test: None,
                unread,
            });
        }
    }
    Ok(TrackSource::Synthetic { seed })
}

/// The value of `HIG_ENV_DATA`, if set and not empty.
pub fn env_data_dir() -> Option<PathBuf> {
    std::env::var_os(DATA_ENV).filter(|v| !v.is_empty()).map(PathBuf::from)
}

/// [`resolve_source_with`] reading `HIG_ENV_DATA` from the environment.
pub fn resolve_source(
    scene: &str,
    data_dir: Option<&Path>,
    test_data_dir: Option<&Path>,
    seed: u64,
) -> Result<TrackSource, DataError> {
    resolve_source_with(scene, data_dir, test_data_dir, env_data_dir().as_deref(), seed)
}

fn load_files(scene: &Scene, files: &[PathBuf]) -> Result<Vec<Track>, DataError> {
    let formats = scene_formats(&scene.name);
    let mut out = Vec::new();
    for f in files {
        match sniff(f)? {
            Some(fmt) if formats.contains(&fmt) => out.extend(load_file(f, fmt)?),
            _ => out.extend(load_path(f, formats)?),
        }
    }
    Ok(out)
}

/// The raw tracks of a source.
pub fn tracks_for(scene: &Scene, source: &TrackSource) -> Result<SourceTracks, DataError> {
    match source {
        TrackSource::Real { train, test, .. } => Ok(SourceTracks {
            train: load_files(scene, train)?,
            test: test.as_deref().map(|t| load_files(scene, t)).transpose()?,
        }),
        TrackSource::Synthetic { seed } => Ok(SourceTracks {
            train: synthetic_tracks(scene, *seed)?,
            test: None,
        }),
    }
}

/// The synthetic generator's tracks for `scene`. Not available in this build: reports
/// [`DataError::NoData`] naming `HIG_ENV_DATA`.
fn synthetic_tracks(scene: &Scene, seed: u64) -> Result<Vec<Track>, DataError> {
    super::synthetic::SyntheticConfig::for_scene(&scene.name)
        .and_then(|cfg| super::synthetic::generate(scene, &cfg, seed))
        .map_err(|e| DataError::Synthetic {
            scene: scene.name.clone(),
            message: e.to_string(),
        })
}

/// A request for a dataset: where from, how built, and the cache.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadRequest {
    /// Real data (file or folder); `None`: `HIG_ENV_DATA`, else synthetic.
    pub data_dir: Option<PathBuf>,
    /// Real test data for a split by files (needs `data_dir`).
    pub test_data_dir: Option<PathBuf>,
    /// How the dataset is built.
    pub config: DatasetConfig,
    /// Cache location.
    pub cache: CachePolicy,
}

impl LoadRequest {
    /// The scene's default configuration, data from `HIG_ENV_DATA` or synthetic, default cache.
    pub fn for_scene(scene: &Scene) -> LoadRequest {
        LoadRequest {
            data_dir: None,
            test_data_dir: None,
            config: DatasetConfig::for_scene(scene),
            cache: CachePolicy::Default,
        }
    }
}

#[derive(Serialize)]
enum SourceKey {
    Real {
        train: Vec<(String, u64, u128)>,
        test: Option<Vec<(String, u64, u128)>>,
    },
    Synthetic {
        generator: u32,
    },
}

fn file_stamps(files: &[PathBuf]) -> Vec<(String, u64, u128)> {
    files
        .iter()
        .map(|f| {
            let meta = std::fs::metadata(f).ok();
            let size = meta.as_ref().map_or(0, |m| m.len());
            let mtime = meta
                .and_then(|m| m.modified().ok())
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_nanos());
            let path = std::fs::canonicalize(f).unwrap_or_else(|_| f.clone());
            (path.display().to_string(), size, mtime)
        })
        .collect()
}

/// The cache key of a dataset: scene geometry, source (files with size and modification time,
/// or the generator version) and configuration, seed included.
pub fn cache_key(scene: &Scene, source: &TrackSource, cfg: &DatasetConfig) -> Vec<u8> {
    let src = match source {
        TrackSource::Real { train, test, .. } => SourceKey::Real {
            train: file_stamps(train),
            test: test.as_deref().map(file_stamps),
        },
        TrackSource::Synthetic { .. } => SourceKey::Synthetic {
            // The synthetic generator's version is part of a synthetic dataset's cache key.
            generator: super::synthetic::GENERATOR_VERSION,
        },
    };
    postcard::to_allocvec(&(cache::CACHE_VERSION, scene, src, cfg)).unwrap_or_default()
}

/// Build (or read from the cache) the (train, test) datasets of `scene` for `req`. Warnings
/// (a damaged cache file that was rebuilt) go to standard error; see [`load_dataset_reporting`].
pub fn load_dataset(scene: &Scene, req: &LoadRequest) -> Result<(Dataset, Dataset), DataError> {
    let (pair, outcome) = load_dataset_reporting(scene, req)?;
    report(&outcome);
    Ok(pair)
}

fn report(outcome: &Outcome) {
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
}

/// [`load_dataset`] returning how the cache was used (its warnings name the file) instead of
/// printing them.
pub fn load_dataset_reporting(scene: &Scene, req: &LoadRequest) -> Result<((Dataset, Dataset), Outcome), DataError> {
    load_dataset_unread(scene, req).map(|(pair, outcome, _)| (pair, outcome))
}

/// [`load_dataset_reporting`] with the files of the data folders that were not read, and why.
#[allow(clippy::type_complexity)]
pub fn load_dataset_unread(
    scene: &Scene,
    req: &LoadRequest,
) -> Result<((Dataset, Dataset), Outcome, Vec<Unread>), DataError> {
    req.config.validate()?;
    let source = resolve_source(
        &scene.name,
        req.data_dir.as_deref(),
        req.test_data_dir.as_deref(),
        req.config.seed,
    )?;
    // Synthetic data is plentiful: unless the caller chose class sizes, use the paper's.
    let defaults = ClassConfig::for_scene(scene);
    let cfg = match source {
        TrackSource::Synthetic { .. }
            if req.config.classes
                == ClassConfig {
                    include_empty: req.config.classes.include_empty,
                    ..defaults
                } =>
        {
            let mut cfg = req.config.clone();
            cfg.classes = ClassConfig {
                include_empty: req.config.classes.include_empty,
                ..ClassConfig::synthetic_for_scene(scene)
            };
            cfg
        }
        _ => req.config.clone(),
    };
    let unread = match &source {
        TrackSource::Real { unread, .. } => unread.clone(),
        TrackSource::Synthetic { .. } => Vec::new(),
    };
    let (pair, outcome) = load_from_source_reporting(scene, &source, &cfg, &req.cache)?;
    Ok((pair, outcome, unread))
}

/// Build (or read from the cache) the datasets of an already resolved source (warnings to
/// standard error).
pub fn load_from_source(
    scene: &Scene,
    source: &TrackSource,
    cfg: &DatasetConfig,
    cache_policy: &CachePolicy,
) -> Result<(Dataset, Dataset), DataError> {
    let (pair, outcome) = load_from_source_reporting(scene, source, cfg, cache_policy)?;
    report(&outcome);
    Ok(pair)
}

/// [`load_from_source`] returning how the cache was used.
pub fn load_from_source_reporting(
    scene: &Scene,
    source: &TrackSource,
    cfg: &DatasetConfig,
    cache_policy: &CachePolicy,
) -> Result<((Dataset, Dataset), Outcome), DataError> {
    let dir = cache_policy
        .dir()
        .map_err(|e| DataError::config(crate::cache::REMOVED_CACHE_ENV, "set", &e.to_string()))?;
    let key = cache_key(scene, source, cfg);
    let name = format!("{}-{}", scene.name, source.data_source().kind());
    crate::cache::cached(
        dir.as_deref(),
        &cache::KIND,
        &name,
        &key,
        cache::decode,
        || {
            let tracks = tracks_for(scene, source)?;
            build_dataset_from(scene, tracks.train, tracks.test, cfg, source.data_source())
        },
        cache::encode,
    )
}

/// Build datasets from an Implicit-Crowds (scenario, output) pair, in the scene of the scenario
/// (named after the scenario file, e.g. `twoObs`). `cfg = None` uses that scene's defaults
/// (the simulated rules). Returns (scene, train, test).
pub fn load_implicit_crowds(
    scenario: &Path,
    output: &Path,
    cfg: Option<&DatasetConfig>,
) -> Result<(Scene, Dataset, Dataset), DataError> {
    let (sc, tracks) = implicit_crowds::load_pair(scenario, output)?;
    let name = scenario
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    let scene = sc.to_scene(&name).map_err(|source| DataError::Scene {
        file: scenario.display().to_string(),
        source,
    })?;
    let default_cfg;
    let cfg = match cfg {
        Some(c) => c,
        None => {
            default_cfg = DatasetConfig::for_scene(&scene);
            &default_cfg
        }
    };
    let src = DataSource::Real(output.display().to_string());
    let (train, test) = build_dataset_from(&scene, tracks, None, cfg, src)?;
    Ok((scene, train, test))
}

#[cfg(test)]
mod tests {
    use super::super::loaders::test_util::Fixture;
    use super::*;

    const THOR: &str = "0.0,32001,0,0,0,0\n0.4,32001,1,0,0,0\n";

    #[test]
    fn resolution() {
        let fx = Fixture::new();
        let root = fx.dir.path();
        std::fs::create_dir_all(root.join("thor")).unwrap();
        std::fs::write(root.join("thor/thor3_a.csv"), THOR).unwrap();
        std::fs::write(root.join("thor/thor1_a.csv"), THOR).unwrap();
        // A folder holding thor/ and the thor folder itself give the Experiment-3 file.
        for dir in [root.to_path_buf(), root.join("thor")] {
            match resolve_source_with("thor", Some(&dir), None, None, 0).unwrap() {
                TrackSource::Real { train, .. } => {
                    assert_eq!(train.len(), 1);
                    assert!(train[0].ends_with("thor3_a.csv"));
                }
                s => panic!("{s:?}"),
            }
        }
        // Explicit folder without ATC data: an error; env folder without it: synthetic.
        let e = resolve_source_with("atc", Some(root), None, None, 0).unwrap_err();
        assert!(matches!(e, DataError::NoData { .. }), "{e}");
        let s = resolve_source_with("atc", None, None, Some(root), 3).unwrap();
        assert_eq!(s, TrackSource::Synthetic { seed: 3 });
        assert!(matches!(
            resolve_source_with("atc", Some(&root.join("none")), None, None, 0),
            Err(DataError::NotFound { .. })
        ));
        assert!(resolve_source_with("atc", None, None, Some(&root.join("none")), 0).is_err());
        assert!(resolve_source_with("atc", None, Some(root), None, 0).is_err());
        assert_eq!(
            resolve_source_with("sim3", None, None, None, 9).unwrap(),
            TrackSource::Synthetic { seed: 9 }
        );
        // Synthetic tracks come from the built-in generator, deterministically.
        let scene = Scene::builtin("sim3").unwrap();
        let a = tracks_for(&scene, &TrackSource::Synthetic { seed: 0 }).unwrap();
        let b = tracks_for(&scene, &TrackSource::Synthetic { seed: 0 }).unwrap();
        assert!(!a.train.is_empty());
        assert_eq!(a.train, b.train);
    }

    #[test]
    fn a_folder_without_the_scenes_file_names_the_file_it_reads() {
        let fx = Fixture::new();
        let root = fx.dir.path();
        std::fs::create_dir_all(root.join("implicit-crowds")).unwrap();
        // Implicit-Crowds output of another scenario: the right format, not sim3's file.
        std::fs::write(root.join("implicit-crowds/twoObsOutput.csv"), sim_output(3)).unwrap();
        let e = resolve_source_with("sim3", Some(root), None, None, 0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no threeObsExitsVarySizeOutput.csv (an Implicit-Crowds output"),
            "{e}"
        );
        let e = resolve_source_with("thor", Some(root), None, None, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no file of the expected format (a THÖR CSV"), "{e}");
    }

    fn sim_output(n: usize) -> String {
        let mut s = String::new();
        for i in 0..n {
            let y = if i % 3 == 0 { 5.0 } else { -8.0 } + 0.01 * i as f64;
            for k in 0..30 {
                s.push_str(&format!("{},{y},", -10.0 + 20.0 * k as f64 / 29.0));
            }
            s.push('\n');
        }
        s
    }

    #[test]
    fn load_with_cache() {
        let fx = Fixture::new();
        let data = fx.dir.path().join("data/implicit-crowds");
        std::fs::create_dir_all(&data).unwrap();
        std::fs::write(data.join("threeObsExitsVarySizeOutput.csv"), sim_output(90)).unwrap();
        std::fs::write(data.join("twoObsOutput.csv"), sim_output(3)).unwrap();
        let scene = Scene::builtin("sim3").unwrap();
        let cache_dir = fx.dir.path().join("cache");
        let mut req = LoadRequest::for_scene(&scene);
        req.data_dir = Some(fx.dir.path().join("data"));
        req.cache = CachePolicy::Dir(cache_dir.clone());
        req.config.classes.min_class_count = 20;
        let (tr, te) = load_dataset(&scene, &req).unwrap();
        assert_eq!(tr.classes.len(), 1);
        assert_eq!((tr.len(), te.len()), (24, 6));
        assert!(matches!(&tr.source, DataSource::Real(_)));
        let files: Vec<_> = std::fs::read_dir(cache_dir.join("datasets"))
            .unwrap()
            .flatten()
            .collect();
        assert_eq!(files.len(), 1);
        let cached = files[0].path();
        // A hit returns the same; a corrupt file is rebuilt, never an error.
        let (pair, o) = load_dataset_reporting(&scene, &req).unwrap();
        assert!(o.hit && o.warnings.is_empty());
        assert_eq!(pair, (tr.clone(), te.clone()));
        std::fs::write(&cached, b"HIGENVDS garbage").unwrap();
        assert_eq!(load_dataset(&scene, &req).unwrap(), (tr.clone(), te.clone()));
        assert!(load_dataset_reporting(&scene, &req).unwrap().1.hit);
        // Another seed is another cache entry and another split.
        req.config.seed = 1;
        let (tr1, _) = load_dataset(&scene, &req).unwrap();
        assert_ne!(tr1.trajectories, tr.trajectories);
        assert_eq!(std::fs::read_dir(cache_dir.join("datasets")).unwrap().count(), 2);
    }

    /// Flipped bits anywhere in a dataset cache file, and a NaN written into it with a valid
    /// checksum: each detected, the dataset rebuilt identical, one warning naming the file.
    #[test]
    fn damaged_dataset_cache_is_rebuilt_with_one_warning() {
        use rand::{RngExt, SeedableRng};
        let fx = Fixture::new();
        let data = fx.dir.path().join("data/implicit-crowds");
        std::fs::create_dir_all(&data).unwrap();
        std::fs::write(data.join("threeObsExitsVarySizeOutput.csv"), sim_output(90)).unwrap();
        let scene = Scene::builtin("sim3").unwrap();
        let mut req = LoadRequest::for_scene(&scene);
        req.data_dir = Some(fx.dir.path().join("data"));
        req.cache = CachePolicy::Dir(fx.dir.path().join("cache"));
        req.config.classes.min_class_count = 20;
        let (want, o) = load_dataset_reporting(&scene, &req).unwrap();
        let path = o.path.unwrap();
        let good = std::fs::read(&path).unwrap();
        let check = |what: &str| {
            let (got, o) = load_dataset_reporting(&scene, &req).unwrap();
            assert_eq!(got, want, "{what}: rebuilt data differs");
            assert!(!o.hit, "{what}: a damaged file was used");
            assert_eq!(o.warnings.len(), 1, "{what}: {:?}", o.warnings);
            assert!(o.warnings[0].contains(&path.display().to_string()), "{}", o.warnings[0]);
            assert_eq!(std::fs::read(&path).unwrap(), good, "{what}: file not replaced");
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..40 {
            let mut bad = good.clone();
            // Outside the version field (bytes 8..12: another version is rebuilt quietly).
            let i = loop {
                let i = rng.random_range(0..bad.len());
                if !(8..12).contains(&i) {
                    break i;
                }
            };
            bad[i] ^= 1 << rng.random_range(0..8);
            std::fs::write(&path, &bad).unwrap();
            check(&format!("bit flip in byte {i}"));
        }
        // A NaN in place of the first point, the checksum made valid again.
        let payload = crate::cache::frame::decode(&good, KIND_DS.magic, KIND_DS.version).unwrap();
        let x0 = want.0.trajectories[0][0][0].to_le_bytes();
        // The data follows the key length and the key.
        let key_len = u64::from_le_bytes(payload[..8].try_into().unwrap()) as usize;
        let data_at = 8 + key_len;
        let at = data_at
            + payload[data_at..]
                .windows(8)
                .position(|w| w == x0)
                .expect("point bytes in the data");
        let mut p = payload.to_vec();
        p[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        std::fs::write(&path, crate::cache::frame::encode(KIND_DS.magic, KIND_DS.version, &p)).unwrap();
        check("NaN with a valid checksum");
    }

    const KIND_DS: crate::cache::EntryKind = cache::KIND;
}
