//! The env's step loop allocates nothing in steady state: once an env has run an episode,
//! stepping and resetting it again (same seeds and actions) make no heap allocation.
//!
//! The test installs its own counting allocator, so it is left out when the crate's
//! `mimalloc` feature installs one (only one global allocator per binary).
#![cfg(not(feature = "mimalloc"))]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use hig_env::belief::{HomotopicModel, ModelConfig};
use hig_env::data::cache::CachePolicy;
use hig_env::data::{load_dataset, LoadRequest};
use hig_env::env::{EnvConfig, EnvShared, RewardMode, TrackingEnv};
use hig_env::Scene;

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

// SAFETY: every method forwards to `System`, which implements `GlobalAlloc` soundly; the
// counting only touches a thread-local flag and an atomic.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwards the caller's layout contract to the system allocator unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` (through `alloc`/`realloc` above) with `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: `ptr` was allocated by `System` with `layout`; the caller upholds `new_size`'s
        // contract, which is forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = ALLOCS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, ALLOCS.load(Ordering::Relaxed) - before)
}

#[test]
fn steady_state_steps_and_resets_do_not_allocate() {
    let t_len = 25;
    let scene = Scene::builtin("sim3").unwrap();
    let mut req = LoadRequest::for_scene(&scene);
    req.config.cleaning.t_len = t_len;
    req.cache = CachePolicy::Off;
    req.data_dir = None;
    let (train, test) = load_dataset(&scene, &req).expect("synthetic sim3 data");
    let model = Arc::new(HomotopicModel::fit(&train, &ModelConfig::default()).unwrap());
    for mode in [RewardMode::Homotopic, RewardMode::Metric] {
        let cfg = EnvConfig {
            reward_mode: mode,
            ..EnvConfig::default()
        };
        let sh = Arc::new(EnvShared::from_model(cfg, model.clone(), Arc::new(test.clone())).unwrap());
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0f32; sh.layout.len];
        let episodes = |env: &mut TrackingEnv<_>, o: &mut [f32]| {
            let mut steps = 0;
            for seed in 0..3u64 {
                env.reset(seed, Some(seed as usize), o).unwrap();
                let mut k = 0;
                // Mostly sense while following the pedestrian loosely, so detections happen.
                while !env.step((9 + (k % 9) as i64) % 18, &[], o).unwrap().terminated {
                    k += 1;
                    steps += 1;
                }
            }
            steps
        };
        // The first episodes of a new env grow its buffers (and show that the counter counts).
        let (_, first) = counted(|| episodes(&mut env, &mut o));
        assert!(first > 0);
        let (steps, allocs) = counted(|| episodes(&mut env, &mut o));
        assert!(steps > 50);
        assert!(env.measurements().iter().any(|m| m.t > 0 && m.z.is_some()));
        assert_eq!(
            allocs, 0,
            "{mode:?}: {allocs} allocations in {steps} steps and 3 resets"
        );
    }
}
