//! Fuzz harnesses, shared by the cargo-fuzz targets (`fuzz/fuzz_targets/*.rs`) and by the
//! corpus replay test of the library (`tests/reliability_fuzz_corpus.rs`).
//!
//! Each harness feeds arbitrary bytes to one reader and checks, besides "no panic", what the
//! reader promises: tracks with as many time stamps as points, all finite and sorted by time;
//! errors that name the file and a line inside it; words that print and parse back to
//! themselves; model files that load into a model the online belief can use, without NaN.
#![allow(dead_code)]

use std::path::Path;
use std::sync::Arc;

use hig_env::belief::{file, Belief};
use hig_env::data::clean::{clean_tracks, CleaningConfig};
use hig_env::data::loaders::{atc, eth_ucy, implicit_crowds, thor};
use hig_env::data::{DataError, Track};
use hig_env::{Scene, Word};

/// The file name every harness reports in errors.
pub const FILE: &str = "fuzz-input";

/// Names of the harnesses, as the folders of `fuzz/corpus/`.
pub const TARGETS: [&str; 8] = [
    "atc_raw",
    "atc_1hz",
    "thor",
    "eth_ucy",
    "ic_scenario",
    "ic_output",
    "word",
    "model_file",
];

/// Run harness `name` on `data` (panics on an unknown name).
pub fn run(name: &str, data: &[u8]) {
    match name {
        "atc_raw" => atc_raw(data),
        "atc_1hz" => atc_1hz(data),
        "thor" => thor(data),
        "eth_ucy" => eth_ucy(data),
        "ic_scenario" => ic_scenario(data),
        "ic_output" => ic_output(data),
        "word" => word(data),
        "model_file" => model_file(data),
        other => panic!("no fuzz harness {other:?}"),
    }
}

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// The error names the input file and, when it has a line, one inside the text.
fn check_error(e: &DataError, text: &str) {
    let msg = e.to_string();
    assert!(!msg.is_empty());
    if let Some(f) = e.file() {
        assert_eq!(f, FILE, "{msg}");
    }
    if let Some(line) = e.line() {
        let n_lines = text.lines().count().max(1);
        assert!(line >= 1 && line <= n_lines + 1, "line {line} of {n_lines}: {msg}");
    }
}

fn check_tracks(tracks: &[Track]) {
    for t in tracks {
        assert_eq!(t.times.len(), t.points.len(), "track {}", t.id);
        assert!(!t.points.is_empty(), "track {} is empty", t.id);
        for p in &t.points {
            assert!(p[0].is_finite() && p[1].is_finite(), "track {}: {p:?}", t.id);
        }
        for w in t.times.windows(2) {
            assert!(
                w[0].is_finite() && w[1].is_finite() && w[0] <= w[1],
                "track {}: {w:?}",
                t.id
            );
        }
    }
}

/// Parse, check, then clean and label the tracks in `scene` (resampling, cropping and the
/// h-signature run on whatever the parser let through).
fn tracks_then_clean(text: &str, parsed: Result<Vec<Track>, DataError>, scene: &str) {
    match parsed {
        Ok(tracks) => {
            check_tracks(&tracks);
            let scene = Scene::builtin(scene).expect("built-in scene");
            let mut cfg = CleaningConfig::for_scene(&scene);
            cfg.t_len = 8;
            if let Ok(c) = clean_tracks(&scene, &tracks, &cfg) {
                for k in &c.kept {
                    assert_eq!(k.points.len(), 8);
                    assert!(k.points.iter().all(|p| p[0].is_finite() && p[1].is_finite()));
                }
            }
        }
        Err(e) => check_error(&e, text),
    }
}

/// ATC raw day CSV.
pub fn atc_raw(data: &[u8]) {
    if let Some(t) = text(data) {
        tracks_then_clean(t, atc::parse_raw(FILE, t), "atc");
    }
}

/// ATC 1 Hz CSV.
pub fn atc_1hz(data: &[u8]) {
    if let Some(t) = text(data) {
        tracks_then_clean(t, atc::parse_1hz(FILE, t), "atc");
    }
}

/// THÖR CSV.
pub fn thor(data: &[u8]) {
    if let Some(t) = text(data) {
        tracks_then_clean(t, thor::parse(FILE, t), "thor");
    }
}

/// ETH/UCY text (cleaned in sim3, a scene the coordinates may or may not fall in).
pub fn eth_ucy(data: &[u8]) {
    if let Some(t) = text(data) {
        tracks_then_clean(t, eth_ucy::parse(FILE, t), "sim3");
    }
}

/// Implicit-Crowds scenario, then the scene built from it and a signature in that scene.
pub fn ic_scenario(data: &[u8]) {
    let Some(t) = text(data) else { return };
    match implicit_crowds::parse_scenario(FILE, t) {
        Ok(sc) => {
            assert!(sc.x_bounds[0] < sc.x_bounds[1] && sc.y_bounds[0] < sc.y_bounds[1]);
            if let Ok(scene) = sc.to_scene("fuzz") {
                let [x0, x1] = sc.x_bounds;
                let [y0, y1] = sc.y_bounds;
                let path = [[x0, (y0 + y1) / 2.0], [(x0 + x1) / 2.0, y0], [x1, (y0 + y1) / 2.0]];
                let _ = scene.reduced_signature(&path);
                let _ = scene.is_free([(x0 + x1) / 2.0, (y0 + y1) / 2.0]);
            }
        }
        Err(e) => check_error(&e, t),
    }
}

/// Implicit-Crowds output file.
pub fn ic_output(data: &[u8]) {
    if let Some(t) = text(data) {
        tracks_then_clean(t, implicit_crowds::parse_output(FILE, t, implicit_crowds::DT), "sim3");
    }
}

/// Word parser: a parsed word has no letter 0 and prints to text that parses back to it.
pub fn word(data: &[u8]) {
    let Some(t) = text(data) else { return };
    if let Ok(w) = t.parse::<Word>() {
        assert!(!w.letters().contains(&0));
        let again: Word = w.to_string().parse().expect("a printed word parses");
        assert_eq!(again, w);
        let _ = w.reduced();
    }
}

/// Model-file reader. The first byte picks the mode: odd, the bytes are a whole file; even,
/// they are a payload wrapped in a valid header and checksum, so the fuzzer reaches the
/// decoder and the model's own validation. A model that loads must round-trip and give a
/// belief whose weights stay finite through a detection and a miss.
pub fn model_file(data: &[u8]) {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let bytes = if mode % 2 == 1 {
        rest.to_vec()
    } else {
        wrap_payload(rest)
    };
    let path = Path::new(FILE);
    let Ok(model) = file::from_bytes(&bytes, path) else {
        return;
    };
    let again = file::to_bytes(&model).expect("a loaded model serialises");
    assert!(file::from_bytes(&again, path).is_ok());
    let t_len = model.t_len();
    let mean: Vec<[f64; 2]> = (0..t_len)
        .map(|t| {
            let c = &model.components()[0];
            [c.mean[2 * t], c.mean[2 * t + 1]]
        })
        .collect();
    let mut b = Belief::new(Arc::new(model));
    let robot = mean[0];
    if b.update(robot, 0, Some(mean[0])).is_ok() {
        assert!(b.weights().iter().all(|w| w.is_finite()), "{:?}", b.weights());
    }
    if b.update(robot, t_len - 1, None).is_ok() {
        assert!(b.weights().iter().all(|w| w.is_finite()), "{:?}", b.weights());
    }
}

/// `payload` behind a correct model-file header (magic, version, length, checksum).
pub fn wrap_payload(payload: &[u8]) -> Vec<u8> {
    hig_env::cache::frame::encode(&file::MAGIC, file::FORMAT_VERSION, payload)
}
