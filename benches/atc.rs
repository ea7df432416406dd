//! The performance targets of docs/BENCHMARKS.md on the ATC model (fitted on the real training split when the
//! shared data folder is there, else on the synthetic ATC data; the bench prints which):
//!
//! * `heatcube/{hig,mig}_t0_cold`: the expected-gain cube of the belief after the initial
//!   detection, 96 cells x 99 times x all components (`gain::fast::for_belief`), from a
//!   fresh clone, so the all-times marginals are computed too, as in a replanning after an
//!   update (`benches/gain.rs` times the cube alone, on cached marginals);
//! * `belief_update/{detection,miss}_after10`: one update of the belief that holds 10
//!   detections of a test trajectory;
//! * `replan/mcts5000_t0`: one replanning at t = 0 (heatcube, nodes, MCTS with 5000 iterations);
//!   `replan/mcts5000_only` the MCTS search alone on those nodes;
//! * `env_step/{single,batch64}`: core env steps (no Python), uniformly random Discrete(18)
//!   actions, resets included; the batch is stepped by rayon (`RAYON_NUM_THREADS`), and its
//!   time per iteration is one step of all 64 envs.
//!
//! `cargo bench --bench atc` (filter with e.g. `cargo bench --bench atc -- heatcube`).

#[path = "common/atc_env.rs"]
mod atc_env;

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hig_env::env::{plan_next, Autoreset, BatchBuffers, BatchEnv, EnvConfig, PlanConfig, TrackingEnv};
use hig_env::gain::fast::for_belief;
use hig_env::gain::GainKind;
use hig_env::planner::{nodes_of, Motion, Planner, RobotState};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn bench(c: &mut Criterion) {
    let sh = atc_env::shared("atc", EnvConfig::default());
    let prior = &sh.prior;
    let truth = &sh.data.trajectories[0];

    // Heatcubes after the initial detection at t = 0.
    let mut b0 = prior.clone();
    b0.update([truth[0][0] + 0.01, truth[0][1] + 0.01], 0, Some(truth[0]))
        .unwrap();
    let mut g = c.benchmark_group("heatcube");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    for (name, kind) in [("hig_t0_cold", GainKind::Homotopic), ("mig_t0_cold", GainKind::Metric)] {
        let cube = for_belief(&b0, kind, 0);
        eprintln!(
            "heatcube {name}: {} times x {} cells x {} components",
            cube.n_times,
            cube.cells.len(),
            prior.model().n_components()
        );
        // A fresh clone per iteration, so the marginal cache is rebuilt as after an update.
        g.bench_function(name, |bch| {
            bch.iter_batched(
                || b0.clone(),
                |b| black_box(for_belief(&b, kind, 0)),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();

    // Belief updates after 10 detections along the trajectory.
    let mut b10 = prior.clone();
    for t in (0..50).step_by(5) {
        b10.update([truth[t][0] + 1.0, truth[t][1]], t, Some(truth[t])).unwrap();
    }
    // A clone per iteration with room for the new rows (clones do not keep spare capacity).
    let fresh = || {
        let mut b = b10.clone();
        b.reserve(1);
        b
    };
    let z = truth[50];
    let mut g = c.benchmark_group("belief_update");
    g.sample_size(50).measurement_time(Duration::from_secs(2));
    g.bench_function("detection_after10", |bch| {
        bch.iter_batched(
            fresh,
            |mut b| {
                black_box(b.update([z[0] + 1.5, z[1]], 50, Some(z)).unwrap());
                b
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("miss_after10", |bch| {
        bch.iter_batched(
            fresh,
            |mut b| {
                black_box(b.update([z[0] + 1.5, z[1]], 50, None).unwrap());
                b
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();

    // Replanning and a full episode.
    let cfg = PlanConfig::new("homotopic", "mcts", 5000, 0.8, 3).unwrap();
    let robot = [truth[0][0] + 0.01, truth[0][1] + 0.01];
    let speed = sh.config.robot_speed;
    let mut g = c.benchmark_group("replan");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    g.bench_function("mcts5000_t0", |bch| {
        bch.iter_batched(
            || b0.clone(),
            |b| black_box(plan_next(&b, robot, 0, speed, &cfg).unwrap()),
            BatchSize::SmallInput,
        )
    });
    let nodes = nodes_of(&for_belief(&b0, GainKind::Homotopic, 0), 0.8).unwrap();
    eprintln!("replan: {} nodes at t = 0", nodes.len());
    let motion = Motion::new(speed, 1.0).unwrap();
    let planner = Planner::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    g.bench_function("mcts5000_only", |bch| {
        bch.iter(|| {
            black_box(
                planner
                    .plan(RobotState { pos: robot, t: 0 }, &nodes, &motion, &mut rng)
                    .unwrap(),
            )
        })
    });
    g.finish();

    // Core env steps.
    let mut g = c.benchmark_group("env_step");
    g.sample_size(30).measurement_time(Duration::from_secs(3));
    let d = sh.layout.len;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let acts: Vec<i64> = (0..4096).map(|_| rng.random_range(0..18)).collect();
    let mut env = TrackingEnv::new(sh.clone());
    let mut o = vec![0.0f32; d];
    let mut seed = 0;
    env.reset(seed, None, &mut o).unwrap();
    let mut k = 0;
    g.bench_function("single", |bch| {
        bch.iter(|| {
            k = (k + 1) & 4095;
            if env.step(acts[k], &[], &mut o).unwrap().terminated {
                seed += 1;
                env.reset(seed, None, &mut o).unwrap();
            }
        })
    });
    let n = 64;
    let mut batch = BatchEnv::new(sh.clone(), n, Autoreset::NextStep, None).unwrap();
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut buf = BatchBuffers::for_batch(&batch);
    batch.reset(&seeds, None, None, &mut buf.obs).unwrap();
    let mut k = 0;
    g.bench_function("batch64", |bch| {
        bch.iter(|| {
            k = (k + n) % (4096 - n);
            batch.step(&acts[k..k + n], &[], &seeds, buf.out()).unwrap();
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
