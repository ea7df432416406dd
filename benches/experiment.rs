//! One full ATC tracking episode (docs/BENCHMARKS.md target: <= 0.5 s on one core; the paper's reference
//! code takes about a minute): heatcubes, OPTW nodes, MCTS with 5000 iterations per replanning,
//! travel, simulated sensing and belief updates, until the episode ends. The evaluation
//! (ground-truth mixture and metrics) is not part of the episode and is benched separately.
//!
//! The model is fitted (N_C = 3) on the real ATC training split when the shared data is present,
//! else it is the synthetic stand-in of `tests/common/atc.rs`; the bench prints which.

#[path = "../tests/common/mod.rs"]
mod common;

use common::atc;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use hig_env::belief::ground_truth_belief;
use hig_env::experiment::{run_episode, ExperimentConfig};
use hig_env::gain::GainKind;
use hig_env::planner::{MctsConfig, Planner};

fn bench(c: &mut Criterion) {
    let (model, tests, real) = atc::atc_model_and_tests();
    eprintln!(
        "episode bench on the {} ATC model ({} components)",
        if real { "real-data" } else { "synthetic stand-in" },
        model.n_components()
    );
    let truth = &tests[0];
    for (gname, gain) in [("hig", GainKind::Homotopic), ("mig", GainKind::Metric)] {
        for (pname, planner) in [
            ("mcts", Planner::Mcts(MctsConfig::default())),
            ("mcts_paper", Planner::Mcts(MctsConfig::paper())),
        ] {
            let cfg = ExperimentConfig {
                gain,
                planner,
                seed: 3,
                ground_truth: false,
                ..ExperimentConfig::default()
            };
            let r = run_episode(&model, truth, &cfg).unwrap();
            eprintln!(
                "{gname} {pname}: {} measurements, {} replannings, stop {}",
                r.n_measurements,
                r.n_replans,
                r.stop.name()
            );
            c.bench_function(&format!("episode_atc_{gname}_{pname}_5000it"), |bch| {
                bch.iter(|| black_box(run_episode(&model, truth, &cfg).unwrap()))
            });
        }
    }
    c.bench_function("ground_truth_atc_39c_T100", |bch| {
        bch.iter(|| {
            let gt = ground_truth_belief(&model, truth).unwrap();
            gt.prepare_marginals();
            black_box(gt)
        })
    });
    // What the env pays once per trajectory: the weights only.
    c.bench_function("ground_truth_weights_atc_39c_T100", |bch| {
        bch.iter(|| black_box(ground_truth_belief(&model, truth).unwrap()))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
