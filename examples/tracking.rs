//! The tracking experiment on a scene's test split, from Rust.
//!
//! `cargo run --release --example tracking -- [data_dir] [gain] [planner] [episodes] [threads]`
//! with `gain` `homotopic` | `metric`, `planner` `mcts` | `mcts-paper` | `exact`. Prints one line
//! per episode and the summary; every replanning also runs the exact planner and both MCTS
//! variants to report their returns relative to the optimum.

use std::path::PathBuf;
use std::sync::Arc;

use hig_env::belief::{HomotopicModel, ModelConfig};
use hig_env::data::{load_dataset, LoadRequest};
use hig_env::experiment::{run_batch_indices, summarize, ExperimentConfig};
use hig_env::planner::{MctsConfig, Planner};
use hig_env::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let data_dir = args.first().map(PathBuf::from);
    let gain = args.get(1).map_or("homotopic", |s| s.as_str()).parse()?;
    let planner = match args.get(2).map_or("mcts", |s| s.as_str()) {
        "mcts-paper" => Planner::Mcts(MctsConfig::paper()),
        other => Planner::from_name(other)?,
    };
    let scene = Scene::builtin("atc")?;
    let mut req = LoadRequest::for_scene(&scene);
    req.data_dir = data_dir;
    let (train, test) = load_dataset(&scene, &req)?;
    let n: usize = args
        .get(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(test.len())
        .min(test.len());
    if let Some(threads) = args.get(4).and_then(|s| s.parse().ok()) {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build_global()?;
    }
    let model = Arc::new(HomotopicModel::fit(&train, &ModelConfig::default())?);
    let cfg = ExperimentConfig {
        gain,
        planner,
        compare: vec![
            Planner::Exact,
            Planner::Mcts(MctsConfig::default()),
            Planner::Mcts(MctsConfig::paper()),
        ],
        ..ExperimentConfig::default()
    };
    let idx: Vec<usize> = (0..n).collect();
    let t = std::time::Instant::now();
    let res = run_batch_indices(&model, &test.trajectories, &idx, &cfg)?;
    let total = t.elapsed().as_secs_f64();
    let mut ratios = [Vec::new(), Vec::new()];
    for (i, r) in res.iter().enumerate() {
        println!(
            "{i:3} ok={} meas={:2} det={:2} replans={:2} stop={:11} ade={:6.2} true={} map={} wall={:.3}s eval={:.3}s",
            r.success as u8,
            r.n_measurements,
            r.n_detections,
            r.n_replans,
            r.stop.name(),
            r.ade,
            r.true_signature,
            r.map_signature,
            r.wall_time,
            r.eval_time
        );
        if std::env::var_os("VERBOSE").is_some() {
            for m in &r.measurements {
                let top = hig_env::eval::argmax(&m.class_belief).unwrap_or(0);
                println!(
                    "    meas t={:2} robot=({:6.2},{:6.2}) truth=({:6.2},{:6.2}) z={:?} rho={} top={} p={:.3} kl={:.3}",
                    m.measurement.t,
                    m.measurement.robot[0],
                    m.measurement.robot[1],
                    test.trajectories[i][m.measurement.t][0],
                    test.trajectories[i][m.measurement.t][1],
                    m.measurement
                        .z
                        .map(|z| [(z[0] * 100.0).round() / 100.0, (z[1] * 100.0).round() / 100.0]),
                    m.rho,
                    model.classes()[top],
                    m.class_belief[top],
                    m.kl_reward
                );
            }
            for p in &r.replans {
                println!(
                    "    plan t={:2} nodes={:3} max={:.3e} -> ({:6.2},{:6.2}) t={} value={:.2} len={}",
                    p.t, p.n_nodes, p.cube_max, p.target.pos[0], p.target.pos[1], p.target.t, p.value, p.path_len
                );
            }
        }
        for p in &r.replans {
            if p.compared[0] > 0.0 {
                ratios[0].push(p.compared[1] / p.compared[0]);
                ratios[1].push(p.compared[2] / p.compared[0]);
            }
        }
    }
    let s = summarize(&res);
    println!("{s:?}\ntotal {total:.2}s");
    for (name, r) in ["tuned", "paper"].iter().zip(&ratios) {
        let mean = r.iter().sum::<f64>() / r.len() as f64;
        let share = r.iter().filter(|&&x| x >= 0.95 - 1e-12).count() as f64 / r.len() as f64;
        let min = r.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "MCTS {name}/exact over {} replannings: mean {mean:.4}, min {min:.3}, >= 0.95 {:.1} %",
            r.len(),
            100.0 * share
        );
    }
    Ok(())
}
