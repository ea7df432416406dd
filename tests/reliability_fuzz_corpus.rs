//! Replays the fuzz corpus (`fuzz/corpus/<target>/*`) and the inputs the fuzzers found
//! crashes with (`tests/fuzz_regressions/<target>/*`) through the same harnesses the
//! cargo-fuzz targets run, so `cargo test` keeps every reader panic-free on them.

#[path = "../fuzz/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};

fn inputs(dir: &Path) -> Vec<PathBuf> {
    let rd = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()));
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

fn replay(root: &str) -> usize {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join(root);
    let mut n = 0;
    for target in harness::TARGETS {
        let dir = base.join(target);
        if !dir.exists() {
            continue; // not every target has found a crash
        }
        for f in inputs(&dir) {
            let data = std::fs::read(&f).unwrap();
            let r = std::panic::catch_unwind(|| harness::run(target, &data));
            assert!(r.is_ok(), "harness {target} panicked on {}", f.display());
            n += 1;
        }
    }
    n
}

#[test]
fn fuzz_corpus_replays_without_a_panic() {
    let n = replay("fuzz/corpus");
    // Every target has at least its hand-written seeds.
    assert!(n >= harness::TARGETS.len(), "only {n} corpus inputs");
}

#[test]
fn fuzz_regressions_replay_without_a_panic() {
    // The saved crash inputs must be there: an empty or missing folder replays nothing.
    let n = replay("tests/fuzz_regressions");
    let saved = inputs(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions/model_file")).len();
    assert!(
        saved >= 2 && n >= saved,
        "replayed {n} regression inputs, {saved} saved for model_file"
    );
}

#[test]
fn every_target_has_a_corpus() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    for target in harness::TARGETS {
        assert!(!inputs(&base.join(target)).is_empty(), "no corpus for {target}");
    }
}

#[test]
fn the_model_seed_loads_in_both_modes() {
    // The seeds must reach the decoder: a valid file (mode byte odd) and its payload (even).
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/model_file");
    let file = std::fs::read(base.join("seed_file")).unwrap();
    let payload = std::fs::read(base.join("seed_payload")).unwrap();
    let p = Path::new("seed");
    assert!(hig_env::belief::file::from_bytes(&file[1..], p).is_ok());
    assert!(hig_env::belief::file::from_bytes(&harness::wrap_payload(&payload[1..]), p).is_ok());
}
