//! Memory over many episodes is bounded: the belief's buffers grow only up to what an episode
//! with a detection at every step needs, and every reset brings them back to a fixed room
//! (`RETAINED_DETECTIONS` detections), so the memory kept between episodes is the same after
//! every reset, whatever the episodes before needed.

mod common;

use std::sync::Arc;

use hig_env::belief::{Belief, HomotopicModel, ModelConfig};
use hig_env::env::{EnvConfig, EnvShared, TrackingEnv};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const T: usize = 20;

#[test]
fn belief_memory_is_bounded_by_a_detection_at_every_step() {
    let model = Arc::new(common::synthetic_model(4, 2, T, 1));
    let mut b = Belief::new(model.clone());
    let mean = |c: usize, t: usize| {
        let m = &model.components()[c].mean;
        [m[2 * t], m[2 * t + 1]]
    };
    // The largest episode: T detections on component 0's mean.
    for t in 0..T {
        b.update(mean(0, t), t, Some(mean(0, t))).unwrap();
    }
    b.prepare_marginals();
    let full = b.heap_bytes();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut peak = 0;
    for ep in 0..500 {
        b.reset();
        for t in 0..T {
            let c = rng.random_range(0..model.n_components());
            match rng.random_range(0..3) {
                0 => {}
                1 => drop(b.update(mean(c, t), t, None).unwrap()),
                _ => drop(b.update(mean(c, t), t, Some(mean(c, t))).unwrap()),
            }
        }
        b.prepare_marginals();
        peak = peak.max(b.heap_bytes());
        assert!(
            b.heap_bytes() <= full,
            "episode {ep}: {} > {full} bytes",
            b.heap_bytes()
        );
    }
    assert!(peak > 0);
}

#[test]
fn env_memory_after_every_reset_is_the_same() {
    // Longer than the retained room, so an always-sensing episode outgrows it.
    let t_len = 2 * hig_env::env::RETAINED_DETECTIONS + 10;
    let ds = common::sim3_walks(120, t_len, 8, 4);
    let model = HomotopicModel::fit(&ds, &ModelConfig::default()).unwrap();
    let sh = Arc::new(EnvShared::from_model(EnvConfig::default(), Arc::new(model), Arc::new(ds)).unwrap());
    let mut env = TrackingEnv::new(sh.clone());
    let mut obs = vec![0.0f32; sh.layout.len];
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    env.reset(0, None, &mut obs).unwrap();
    let kept = env.heap_bytes();
    let mut peak = kept;
    for ep in 1..400u64 {
        loop {
            // Always sense: an episode can hold T detections, more than the retained room.
            let a = 9 + rng.random_range(0..9i64);
            let done = env.step(a, &[], &mut obs).unwrap().terminated;
            peak = peak.max(env.heap_bytes());
            if done {
                break;
            }
        }
        env.reset(ep, None, &mut obs).unwrap();
        // The kept memory is a function of T and RETAINED_DETECTIONS alone, not of the
        // longest episode so far: the same number of bytes after every reset.
        assert_eq!(env.heap_bytes(), kept, "after episode {ep}");
    }
    // The episodes did need more than the retained room (so the reset gave memory back).
    assert!(peak > kept, "peak {peak} <= kept {kept}");
}
