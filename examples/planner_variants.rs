//! MCTS variants against the exact planner on random ATC-like heatcubes.
//!
//! `cargo run --release --example planner_variants [instances] [variant|all] [seed]` prints, per variant, the ratio
//! of the MCTS path's return to the optimum (mean, quantiles, share >= 0.95, share optimal), the
//! same for the first action (its value plus the best continuation after it) and the time per
//! planning call.

#[path = "../tests/common/optw.rs"]
mod optw;

use hig_env::planner::{
    exact, mcts, Choice, Expansion, MctsConfig, Motion, Node, RobotState, Rollout, Successors, DEFAULT_THRESHOLD,
};
use optw::{atc_cells, atc_like_state};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() {
    let n_inst: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(300);
    let only: Option<String> = std::env::args().nth(2).filter(|v| v != "all");
    let seed: u64 = std::env::args().nth(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let cells = atc_cells();
    let m = Motion::default();
    let d = MctsConfig::default();
    let greedy = |epsilon| Rollout::Greedy { epsilon };
    let variants: Vec<(&str, MctsConfig)> = vec![
        ("paper", MctsConfig::paper()),
        (
            "paper, best path",
            MctsConfig {
                choice: Choice::BestPath,
                ..MctsConfig::paper()
            },
        ),
        (
            "paper, 20k iter",
            MctsConfig {
                iterations: 20_000,
                ..MctsConfig::paper()
            },
        ),
        ("default", d),
        ("default, 1k iter", MctsConfig { iterations: 1000, ..d }),
        (
            "default, 20k iter",
            MctsConfig {
                iterations: 20_000,
                ..d
            },
        ),
        (
            "eps 0.05",
            MctsConfig {
                rollout: greedy(0.05),
                ..d
            },
        ),
        (
            "eps 0.1",
            MctsConfig {
                rollout: greedy(0.1),
                ..d
            },
        ),
        (
            "eps 0.2",
            MctsConfig {
                rollout: greedy(0.2),
                ..d
            },
        ),
        (
            "uniform rollout",
            MctsConfig {
                rollout: Rollout::Uniform,
                ..d
            },
        ),
        (
            "best mean",
            MctsConfig {
                choice: Choice::BestMean,
                ..d
            },
        ),
        (
            "random expansion",
            MctsConfig {
                expansion: Expansion::Random,
                ..d
            },
        ),
        (
            "all successors",
            MctsConfig {
                successors: Successors::All,
                ..d
            },
        ),
    ];
    let mut states: Vec<(RobotState, Vec<Node>, f64)> = vec![];
    let mut inst_rng = ChaCha8Rng::seed_from_u64(seed);
    while states.len() < n_inst {
        let (root, cube) = atc_like_state(&mut inst_rng, &cells);
        let nodes = cube.nodes(DEFAULT_THRESHOLD).expect("valid cube");
        if let Some(ex) = exact::solve(root, &nodes, &m).expect("valid nodes") {
            states.push((root, nodes, ex.value));
        }
    }
    let mut sizes: Vec<usize> = states.iter().map(|s| s.1.len()).collect();
    sizes.sort_unstable();
    let k = sizes.len();
    println!(
        "{k} ATC-like heatcubes with a reachable node; nodes median {} p90 {} max {}",
        sizes[k / 2],
        sizes[k * 9 / 10],
        sizes[k - 1]
    );
    println!(
        "{:>18} | {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | {:>6} {:>6} {:>6} | {:>8}",
        "variant", "mean", "min", "p1", "p10", ">=.95", "opt", "first", "min", "p10", "ms/call"
    );
    for (name, cfg) in variants {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut path = vec![];
        let mut first = vec![];
        let mut secs = 0.0;
        for (root, nodes, opt) in &states {
            let t0 = std::time::Instant::now();
            let p = mcts::search(&cfg, *root, nodes, &m, &mut rng)
                .expect("valid")
                .expect("reachable");
            secs += t0.elapsed().as_secs_f64();
            let after = RobotState {
                pos: p.first.pos,
                t: p.first.t,
            };
            let rest = exact::solve(after, nodes, &m).expect("valid").map_or(0.0, |q| q.value);
            path.push(p.value / opt);
            first.push((p.first.value + rest) / opt);
        }
        path.sort_by(f64::total_cmp);
        first.sort_by(f64::total_cmp);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let share = |v: &[f64], x: f64| v.iter().filter(|&&r| r >= x).count() as f64 / v.len() as f64;
        println!(
            "{name:>18} | {:6.4} {:6.3} {:6.3} {:6.3} {:6.3} {:6.3} | {:6.4} {:6.3} {:6.3} | {:8.2}",
            mean(&path),
            path[0],
            path[k / 100],
            path[k / 10],
            share(&path, 0.95),
            share(&path, 1.0 - 1e-9),
            mean(&first),
            first[0],
            first[k / 10],
            secs / k as f64 * 1e3
        );
    }
}
