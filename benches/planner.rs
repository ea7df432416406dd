//! Planner benchmarks on ATC-sized heatcubes (96 cells x 98 times, threshold 0.8).
//!
//! `cargo bench --bench planner`

#[path = "../tests/common/optw.rs"]
mod optw;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use hig_env::planner::{travel, MctsConfig, Motion, Planner, RobotState, DEFAULT_THRESHOLD};
use optw::{atc_like_with_nodes, slice_from};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn planning(c: &mut Criterion) {
    let m = Motion::default();
    let mut g = c.benchmark_group("plan");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    for (label, sizes) in [("typical", 40..=60), ("large", 150..=400)] {
        let (root, cube, nodes, seed) = atc_like_with_nodes(100, sizes);
        let reachable = nodes
            .iter()
            .filter(|n| m.can_reach(root.pos, root.t, n.pos, n.t))
            .count();
        eprintln!("{label}: seed {seed}, {} nodes, {reachable} reachable", nodes.len());
        g.bench_function(format!("nodes_threshold/{label}"), |b| {
            b.iter(|| cube.nodes(DEFAULT_THRESHOLD).expect("valid"))
        });
        for (name, planner) in [
            ("mcts_default_5000", Planner::default()),
            ("mcts_paper_5000", Planner::Mcts(MctsConfig::paper())),
            ("exact", Planner::Exact),
        ] {
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            g.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| planner.plan(root, &nodes, &m, &mut rng).expect("valid"))
            });
        }
    }
    g.finish();
}

/// One receding-horizon episode on a fixed gain field: plan from t_now + 1, travel to the first
/// node, sense, replan on the rest of the cube, until nothing is reachable.
fn episode(planner: &Planner, root: RobotState, cube: &hig_env::planner::Heatcube, m: &Motion) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut at = root;
    let mut plans = 0;
    while at.t + 1 < cube.t_first + cube.n_times {
        let rest = slice_from(cube, at.t + 1);
        let nodes = rest.nodes(DEFAULT_THRESHOLD).expect("valid");
        let Some(plan) = planner.plan(at, &nodes, m, &mut rng).expect("valid") else {
            break;
        };
        plans += 1;
        let steps = travel(at, &plan.first, m).expect("reachable");
        at = RobotState {
            pos: *steps.last().expect("at least one step"),
            t: plan.first.t,
        };
    }
    plans
}

fn episodes(c: &mut Criterion) {
    let m = Motion::default();
    let mut g = c.benchmark_group("episode");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    let (root, cube, _, seed) = atc_like_with_nodes(100, 40..=60);
    for (name, planner) in [
        ("mcts_default_5000", Planner::default()),
        ("mcts_paper_5000", Planner::Mcts(MctsConfig::paper())),
        ("exact", Planner::Exact),
    ] {
        eprintln!(
            "episode {name} (seed {seed}): {} replannings",
            episode(&planner, root, &cube, &m)
        );
        g.bench_function(name, |b| b.iter(|| episode(&planner, root, &cube, &m)));
    }
    g.finish();
}

criterion_group!(benches, planning, episodes);
criterion_main!(benches);
