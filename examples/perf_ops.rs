//! Instruction counts of the operations of the docs/BENCHMARKS.md targets on the ATC env: one operation run `N`
//! times inside `measured`, for
//!
//! ```text
//! valgrind --tool=callgrind --toggle-collect='*measured*' \
//!     target/release/examples/perf_ops OP N
//! ```
//!
//! (instructions per operation = collected / N). `OP` is one of `heatcube_hig`, `heatcube_mig`
//! (the cube after the initial detection, marginal cache cold), `heatcube_hig_nc3`,
//! `heatcube_mig_nc3` (the cube of `benches/gain.rs`: the N_C = 3 model, test trajectory 0,
//! marginals cached), `update_detection`,
//! `update_miss` (belief with 10 detections; `update_detection_realloc`: on a plain clone,
//! without `Belief::reserve`), `all_marginals` (every component's marginals at
//! every time, the cache a heatcube reads, on that belief), `replan` (heatcube + nodes + MCTS 5000 at t = 0),
//! `episode` (the paper's protocol, MCTS 5000, trajectories 0, 1, ..), `env_single` (random
//! Discrete(18) steps, resets included), `env_batch64` (batched steps of 64 envs, one thread
//! under callgrind), `ground_truth` (the ground-truth belief of trajectories 0, 1, ..:
//! weights only, as the env's `info["weight_kld"]`), `ground_truth_marginals` (the same with
//! every marginal, as the experiment's eq. 16; both after the model's one-time factors are
//! computed), `calibration` (the calibration records of
//! recorded metric-MCTS episodes on trajectories 0, 1, .., 7 in turn). Without valgrind it
//! prints the wall time per operation.
//! `HIG_ENV_BENCH_MODEL=gaussian` uses Gaussian components (the fixed ridge 1e-6) instead of the
//! default model.

#[path = "../benches/common/atc_env.rs"]
mod atc_env;

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use hig_env::belief::{ground_truth_belief, ground_truth_belief_with_marginals, Belief, Measurement};
use hig_env::env::{
    plan_next, run_reference, Autoreset, BatchBuffers, BatchEnv, EnvConfig, EnvShared, PlanConfig, TrackingEnv,
};
use hig_env::experiment::calibration;
use hig_env::gain::fast::for_belief;
use hig_env::gain::GainKind;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Inputs {
    sh: Arc<EnvShared<Belief>>,
    beliefs: Vec<Belief>,
    acts: Vec<i64>,
    /// `(trajectory, measurements)` of recorded episodes (the `calibration` operation).
    records: Vec<(usize, Vec<Measurement>)>,
}

#[inline(never)]
fn measured(op: &str, n: usize, inp: &mut Inputs) {
    let sh = inp.sh.clone();
    let truth = &sh.data.trajectories[0];
    let cfg = PlanConfig::new("homotopic", "mcts", 5000, 0.8, 3).unwrap();
    match op {
        "heatcube_hig" | "heatcube_mig" | "heatcube_hig_nc3" | "heatcube_mig_nc3" => {
            let kind = if op.starts_with("heatcube_hig") {
                GainKind::Homotopic
            } else {
                GainKind::Metric
            };
            for b in &inp.beliefs {
                let cube = black_box(for_belief(b, kind, 0));
                if std::env::var_os("PERF_OPS_PRINT").is_some() {
                    let nz = cube.values.iter().filter(|&&v| v > 0.0).count();
                    let sum: f64 = cube.values.iter().sum();
                    println!("cube max {:e} sum {:e} nonzero {nz}", cube.max(), sum);
                    println!("weights {:?}", &b.weights()[..6]);
                }
            }
        }
        "all_marginals" => {
            for b in &inp.beliefs {
                b.prepare_marginals();
            }
        }
        "update_detection" | "update_miss" | "update_detection_realloc" => {
            let z = truth[50];
            let det = (op != "update_miss").then_some(z);
            for b in &mut inp.beliefs {
                black_box(b.update([z[0] + 1.5, z[1]], 50, det).unwrap());
            }
        }
        "update_miss_seq" => {
            // Each belief gets misses at t = 50 .. 99 (a new time every update, caches warm):
            // 50 updates per belief; the time printed is per belief.
            for b in &mut inp.beliefs {
                for (t, z) in truth.iter().enumerate().skip(50) {
                    black_box(b.update([z[0] + 1.5, z[1]], t, None).unwrap());
                }
            }
        }
        "replan" => {
            let robot = [truth[0][0] + 0.01, truth[0][1] + 0.01];
            for b in &inp.beliefs {
                black_box(plan_next(b, robot, 0, sh.config.robot_speed, &cfg).unwrap());
            }
        }
        "episode" => {
            for i in 0..n {
                black_box(run_reference(&sh, i as u64, i % sh.data.len(), &cfg).unwrap());
            }
        }
        "env_single" => {
            let mut env = TrackingEnv::new(sh.clone());
            let mut o = vec![0.0f32; sh.layout.len];
            let mut seed = 0;
            env.reset(seed, None, &mut o).unwrap();
            for k in 0..n {
                if env.step(inp.acts[k % inp.acts.len()], &[], &mut o).unwrap().terminated {
                    seed += 1;
                    env.reset(seed, None, &mut o).unwrap();
                }
            }
        }
        "env_batch64" => {
            let m = 64;
            let mut batch = BatchEnv::new(sh.clone(), m, Autoreset::NextStep, None).unwrap();
            let seeds: Vec<u64> = (0..m as u64).collect();
            let mut buf = BatchBuffers::for_batch(&batch);
            batch.reset(&seeds, None, None, &mut buf.obs).unwrap();
            for k in 0..n {
                let off = (k * m) % (inp.acts.len() - m);
                batch.step(&inp.acts[off..off + m], &[], &seeds, buf.out()).unwrap();
            }
        }
        "ground_truth" | "ground_truth_marginals" => {
            for i in 0..n {
                let tr = &sh.data.trajectories[i % sh.data.len()];
                let gt = if op == "ground_truth_marginals" {
                    ground_truth_belief_with_marginals(sh.prior.model(), tr).unwrap()
                } else {
                    ground_truth_belief(sh.prior.model(), tr).unwrap()
                };
                black_box(gt.weights());
            }
        }
        "calibration" => {
            for i in 0..n {
                let (tr, ms) = &inp.records[i % inp.records.len()];
                let truth = &sh.data.trajectories[*tr];
                black_box(calibration::coverage(sh.prior.model(), truth, ms, i as u64).unwrap());
            }
        }
        other => panic!("unknown operation {other:?}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let op = args.get(1).map_or("env_single", |s| s.as_str()).to_string();
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let sh = atc_env::shared("atc", EnvConfig::default());
    let truth = sh.data.trajectories[0].clone();
    let mut b0 = sh.prior.clone();
    b0.update([truth[0][0] + 0.01, truth[0][1] + 0.01], 0, Some(truth[0]))
        .unwrap();
    let beliefs = match op.as_str() {
        "heatcube_hig" | "heatcube_mig" | "replan" => vec![b0; n],
        "heatcube_hig_nc3" | "heatcube_mig_nc3" => {
            let (train, test, real) = atc_env::datasets("atc");
            let y = &test.trajectories[0];
            let mut b = Belief::new(atc_env::model_with("atc", &train, real, Some(3)));
            b.update([y[0][0] + 0.01, y[0][1] + 0.01], 0, Some(y[0])).unwrap();
            b.prepare_marginals();
            vec![b; n]
        }
        "update_detection" | "update_miss" | "all_marginals" | "update_miss_seq" | "update_detection_realloc" => {
            let mut b = sh.prior.clone();
            for t in (0..50).step_by(5) {
                b.update([truth[t][0] + 1.0, truth[t][1]], t, Some(truth[t])).unwrap();
            }
            {
                (0..n)
                    .map(|_| {
                        let mut c = b.clone();
                        if op != "update_detection_realloc" {
                            c.reserve(50);
                        }
                        c
                    })
                    .collect()
            }
        }
        _ => Vec::new(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let acts = (0..4096).map(|_| rng.random_range(0..18)).collect();
    if op.starts_with("ground_truth") {
        // The model's trajectory-free factors are computed once, on first use: not measured.
        let gt = hig_env::belief::ground_truth_belief_with_marginals(sh.prior.model(), &truth).unwrap();
        black_box(gt.weights());
    }
    let records = if op == "calibration" {
        let metric = PlanConfig::new("metric", "mcts", 5000, 0.8, 3).unwrap();
        (0..8)
            .map(|tr| (tr, run_reference(&sh, tr as u64, tr, &metric).unwrap().measurements))
            .collect()
    } else {
        Vec::new()
    };
    let mut inp = Inputs {
        sh,
        beliefs,
        acts,
        records,
    };
    let t0 = Instant::now();
    measured(&op, n, &mut inp);
    let dt = t0.elapsed().as_secs_f64();
    println!("{op}: {n} x in {dt:.3} s, {:.3} us each", dt / n as f64 * 1e6);
}
