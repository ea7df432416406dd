//! Drive the ATC env for profiling and quick throughput numbers (core only, no Python).
//!
//! ```text
//! cargo run --release --example env_profile -- [single|batch|sense|move|always] [STEPS] [NUM_ENVS]
//! ```
//!
//! * `single`: one env, uniformly random Discrete(18) actions (half of them sense), resets
//!   included, the default;
//! * `batch`: `NUM_ENVS` envs (default 64) stepped together by [`BatchEnv`] (rayon threads,
//!   `RAYON_NUM_THREADS` sets how many), `STEPS` counts sub-env steps; with `CURRENT_THREAD`
//!   set, every step runs inside a pool that the calling thread belongs to (one thread fewer to
//!   wake per call);
//! * `round`: `NUM_ENVS` envs stepped in turn on the calling thread without rayon (what a
//!   batch's memory footprint alone costs per step);
//! * `sense` / `move`: one env that always senses / never senses (random headings);
//! * `always`: one env that follows the pedestrian and senses at every step (the detection-heavy
//!   worst case of the belief's memory).
//!
//! `HIG_ENV_BENCH_MODEL=gaussian` runs the env on Gaussian components (the fixed ridge 1e-6,
//! `n_components` chosen per class) instead of the default model (`atc_env::chosen_model`).
//!
//! Prints steps per second and the heap held per env; with `COUNT_W` set, the single-env
//! modes also print how many components have a weight above 0, above 1e-12 and above a
//! fraction of the largest weight, on average over the steps. Under `valgrind --tool=callgrind` use a
//! small `STEPS` (a few thousand).

#[path = "../benches/common/atc_env.rs"]
mod atc_env;

use std::time::Instant;

use hig_env::env::{Autoreset, BatchBuffers, BatchEnv, EnvConfig, TrackingEnv};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("single", |s| s.as_str()).to_string();
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let n_envs: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(64);
    let sh = atc_env::shared("atc", EnvConfig::default());
    let d = sh.layout.len;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    if mode == "batch" {
        let mut batch = BatchEnv::new(sh.clone(), n_envs, Autoreset::NextStep, None).unwrap();
        // Every reset takes a fresh seed (as the vector env does), so the batch sees the same
        // mix of trajectories and episodes as one env run for as many steps.
        let mut seeds: Vec<u64> = (0..n_envs as u64).collect();
        let mut buf = BatchBuffers::for_batch(&batch);
        batch.reset(&seeds, None, None, &mut buf.obs).unwrap();
        let calls = steps.div_ceil(n_envs);
        let acts: Vec<Vec<i64>> = (0..64)
            .map(|_| (0..n_envs).map(|_| rng.random_range(0..18)).collect())
            .collect();
        let pool = std::env::var_os("CURRENT_THREAD")
            .map(|_| rayon::ThreadPoolBuilder::new().use_current_thread().build().unwrap());
        let t0 = Instant::now();
        for k in 0..calls {
            let out = buf.out();
            match &pool {
                Some(p) => p.install(|| batch.step(&acts[k % 64], &[], &seeds, out)).unwrap(),
                None => batch.step(&acts[k % 64], &[], &seeds, out).unwrap(),
            }
            for (s, &r) in seeds.iter_mut().zip(&buf.reset) {
                if r {
                    *s += n_envs as u64;
                }
            }
        }
        let dt = t0.elapsed().as_secs_f64();
        println!(
            "batch {n_envs} envs, {} threads: {:.0} sub-env steps/s ({} steps in {dt:.3} s), heap/env {} KiB",
            rayon::current_num_threads(),
            (calls * n_envs) as f64 / dt,
            calls * n_envs,
            batch.heap_bytes_per_env() / 1024
        );
        return;
    }
    if mode == "round" {
        // NUM_ENVS envs stepped in turn on this thread, without rayon: what a batch costs per
        // sub-env step from its memory footprint alone.
        let mut envs: Vec<TrackingEnv<_>> = (0..n_envs).map(|_| TrackingEnv::new(sh.clone())).collect();
        let mut obs = vec![0.0f32; n_envs * d];
        for (i, (e, row)) in envs.iter_mut().zip(obs.chunks_mut(d)).enumerate() {
            e.reset(i as u64, None, row).unwrap();
        }
        let mut next_seed = n_envs as u64;
        let t0 = Instant::now();
        for k in 0..steps {
            let i = k % n_envs;
            let row = &mut obs[i * d..(i + 1) * d];
            if envs[i].step(rng.random_range(0..18), &[], row).unwrap().terminated {
                envs[i].reset(next_seed, None, row).unwrap();
                next_seed += 1;
            }
        }
        let dt = t0.elapsed().as_secs_f64();
        println!(
            "round {n_envs} envs: {:.0} sub-env steps/s ({steps} steps in {dt:.3} s)",
            steps as f64 / dt
        );
        return;
    }
    let mut env = TrackingEnv::new(sh.clone());
    let mut o = vec![0.0f32; d];
    let mut seed = 0u64;
    env.reset(seed, None, &mut o).unwrap();
    let mut peak = env.heap_bytes();
    let (mut nz, mut nz_big, mut nd, mut dead) = (0usize, 0usize, 0usize, 0usize);
    let mut rel = [0usize; 4];
    let t0 = Instant::now();
    for _ in 0..steps {
        let a: i64 = match mode.as_str() {
            "sense" => rng.random_range(9..18),
            "move" => rng.random_range(0..9),
            "always" => {
                // Head towards the pedestrian's next position and sense.
                let y = env.trajectory().unwrap()[(env.t() + 1).min(sh.t_len() - 1)];
                let p = env.robot().unwrap();
                let (dx, dy) = (y[0] - p[0], y[1] - p[1]);
                if dx.hypot(dy) < 0.5 {
                    9
                } else {
                    let k = ((dy.atan2(dx) / std::f64::consts::FRAC_PI_4).round() as i64).rem_euclid(8);
                    10 + k
                }
            }
            _ => rng.random_range(0..18),
        };
        let r = env.step(a, &[], &mut o).unwrap();
        if std::env::var_os("COUNT_W").is_some() {
            let w = env.belief().weights();
            nz += w.iter().filter(|&&x| x > 0.0).count();
            nz_big += w.iter().filter(|&&x| x > 1e-12).count();
            let wm = w.iter().copied().fold(0.0, f64::max);
            for (k, e) in [1e-10, 1e-20, 1e-30, 1e-50].iter().enumerate() {
                rel[k] += w.iter().filter(|&&x| x > e * wm).count();
            }
            nd += env.belief().n_detections();
            let hb = env.belief().homotopic_belief();
            dead += env
                .belief()
                .model()
                .components()
                .iter()
                .filter(|c| hb[c.class] <= 0.0)
                .count();
        }
        if r.terminated {
            peak = peak.max(env.heap_bytes());
            seed += 1;
            env.reset(seed, None, &mut o).unwrap();
        }
    }
    let dt = t0.elapsed().as_secs_f64();
    if std::env::var_os("COUNT_W").is_some() {
        println!(
            "mean components with w > 0: {:.1}, w > 1e-12: {:.1}, mean detections {:.1}, ruled out by rho {:.1}",
            nz as f64 / steps as f64,
            nz_big as f64 / steps as f64,
            nd as f64 / steps as f64,
            dead as f64 / steps as f64
        );
        println!(
            "above 1e-10, 1e-20, 1e-30, 1e-50 of the largest weight: {:?}",
            rel.map(|r| (r as f64 / steps as f64 * 10.0).round() / 10.0)
        );
    }
    peak = peak.max(env.heap_bytes());
    println!(
        "{mode}: {:.0} steps/s ({steps} steps in {dt:.3} s, {} episodes), peak heap/env {} KiB",
        steps as f64 / dt,
        seed + 1,
        peak / 1024
    );
}
