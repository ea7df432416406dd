//! OPTW planners against brute force and against each other.

mod common;

use common::optw::{atc_cells, atc_like_state, brute_force, check_path, random_instance};
use hig_env::planner::{
    exact, mcts, travel, Choice, MctsConfig, Motion, Node, Planner, RobotState, Successors, DEFAULT_THRESHOLD,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const TOL: f64 = 1e-9;

#[test]
fn mcts_finds_the_brute_force_optimum_on_small_instances() {
    let m = Motion::default();
    let mut inst_rng = ChaCha8Rng::seed_from_u64(11);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut paper_optimal = 0;
    let mut nontrivial = 0;
    let n_inst = 40;
    for k in 0..n_inst {
        let n = 6 + k % 3;
        let (root, nodes) = random_instance(&mut inst_rng, n, 8.0, 8);
        let best = brute_force(root, &nodes, &m);
        // a node-by-node sum would also pick up infeasible combinations on these instances
        if best + TOL < nodes.iter().map(|n| n.value).sum::<f64>() {
            nontrivial += 1;
        }
        let plan = Planner::default().plan(root, &nodes, &m, &mut rng).unwrap();
        match plan {
            None => assert_eq!(best, 0.0, "instance {k}: MCTS found nothing, optimum {best}"),
            Some(p) => {
                check_path(root, &p.path, p.value, &m);
                assert!(
                    (p.value - best).abs() < TOL,
                    "instance {k}: MCTS {} vs optimum {best}",
                    p.value
                );
                let paper = mcts::search(&MctsConfig::paper(), root, &nodes, &m, &mut rng)
                    .unwrap()
                    .unwrap();
                check_path(root, &paper.path, paper.value, &m);
                assert!(paper.value <= best + TOL);
                paper_optimal += usize::from((paper.value - best).abs() < TOL);
            }
        }
    }
    assert!(
        nontrivial >= n_inst / 2,
        "instances too easy: {nontrivial} of {n_inst} constrained"
    );
    println!("paper-variant MCTS optimal on {paper_optimal} of {n_inst} small instances");
}

#[test]
fn exact_matches_brute_force_on_small_instances() {
    let m = Motion::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for k in 0..300 {
        let n = 1 + k % 12;
        let (root, nodes) = random_instance(&mut rng, n, 6.0 + (k % 5) as f64, 3 + k % 10);
        let best = brute_force(root, &nodes, &m);
        match exact::solve(root, &nodes, &m).unwrap() {
            None => assert_eq!(best, 0.0),
            Some(p) => {
                check_path(root, &p.path, p.value, &m);
                assert_eq!(p.first, p.path[0]);
                assert!(
                    (p.value - best).abs() < TOL,
                    "instance {k}: exact {} vs brute force {best}",
                    p.value
                );
            }
        }
    }
}

#[test]
fn speed_and_step_length_change_reachability() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for k in 0..60 {
        let (root, nodes) = random_instance(&mut rng, 8, 10.0, 6);
        let m = Motion::new(0.5 + (k % 4) as f64 * 0.5, if k % 2 == 0 { 1.0 } else { 0.7 }).unwrap();
        let best = brute_force(root, &nodes, &m);
        let got = exact::solve(root, &nodes, &m).unwrap().map_or(0.0, |p| p.value);
        assert!((got - best).abs() < TOL);
    }
}

fn plan_value(p: Option<hig_env::planner::Plan>) -> f64 {
    p.map_or(0.0, |p| p.value)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// Exact >= MCTS (every variant) on random instances of up to 200 nodes; every returned path
    /// is feasible and sums to its value.
    #[test]
    fn exact_dominates_mcts(seed in any::<u64>(), n in 1usize..200, side in 5.0f64..40.0, t_max in 2usize..60) {
        let m = Motion::default();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (root, nodes) = random_instance(&mut rng, n, side, t_max);
        let ex = exact::solve(root, &nodes, &m).unwrap();
        if let Some(p) = &ex {
            check_path(root, &p.path, p.value, &m);
        }
        let opt = plan_value(ex.clone());
        for cfg in [MctsConfig { iterations: 1000, ..MctsConfig::default() },
                    MctsConfig { iterations: 1000, ..MctsConfig::paper() },
                    MctsConfig { iterations: 300, successors: Successors::All, choice: Choice::BestMean,
                                 ..MctsConfig::default() }] {
            let p = mcts::search(&cfg, root, &nodes, &m, &mut rng).unwrap();
            prop_assert_eq!(p.is_some(), ex.is_some());
            if let Some(p) = p {
                check_path(root, &p.path, p.value, &m);
                prop_assert!(p.value <= opt + TOL, "mcts {} > exact {}", p.value, opt);
            }
        }
    }

    /// Replaying the first node's travel lands on the node at its time, one step at a time.
    #[test]
    fn travel_replays_the_first_node(seed in any::<u64>(), n in 1usize..60) {
        let m = Motion::default();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (root, nodes) = random_instance(&mut rng, n, 20.0, 30);
        if let Some(p) = exact::solve(root, &nodes, &m).unwrap() {
            let steps = travel(root, &p.first, &m).unwrap();
            prop_assert_eq!(steps.len(), p.first.t - root.t);
            prop_assert_eq!(*steps.last().unwrap(), p.first.pos);
            let mut at = root.pos;
            for q in &steps {
                prop_assert!((q[0] - at[0]).hypot(q[1] - at[1]) <= m.step_length() + 1e-9);
                at = *q;
            }
        }
    }
}

/// MCTS(5000) / exact on random ATC-like heatcubes (96 cells, smooth moving blobs, threshold 0.8).
#[test]
fn mcts_is_close_to_exact_on_atc_like_heatcubes() {
    let cells = atc_cells();
    assert_eq!(cells.len(), 96);
    let m = Motion::default();
    let mut inst_rng = ChaCha8Rng::seed_from_u64(2024);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut ratios = Vec::new();
    let mut paper_ratios = Vec::new();
    let mut sizes = Vec::new();
    while ratios.len() < 100 {
        let (root, cube) = atc_like_state(&mut inst_rng, &cells);
        let nodes: Vec<Node> = cube.nodes(DEFAULT_THRESHOLD).unwrap();
        let Some(ex) = Planner::Exact.plan(root, &nodes, &m, &mut rng).unwrap() else {
            continue;
        };
        let p = Planner::default().plan(root, &nodes, &m, &mut rng).unwrap().unwrap();
        let q = Planner::Mcts(MctsConfig::paper())
            .plan(root, &nodes, &m, &mut rng)
            .unwrap()
            .unwrap();
        for plan in [&p, &q] {
            check_path(root, &plan.path, plan.value, &m);
            assert!(plan.value <= ex.value + TOL);
        }
        ratios.push(p.value / ex.value);
        paper_ratios.push(q.value / ex.value);
        sizes.push(nodes.len());
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let frac = |v: &[f64]| v.iter().filter(|&&r| r >= 0.95).count() as f64 / v.len() as f64;
    sizes.sort_unstable();
    println!(
        "ATC-like: {} cubes, nodes median {} max {}; MCTS/exact mean {:.4} (>= 0.95 in {:.0} %), \
         paper variant mean {:.4} (>= 0.95 in {:.0} %)",
        ratios.len(),
        sizes[sizes.len() / 2],
        sizes[sizes.len() - 1],
        mean(&ratios),
        100.0 * frac(&ratios),
        mean(&paper_ratios),
        100.0 * frac(&paper_ratios)
    );
    assert!(mean(&ratios) >= 0.98, "mean ratio {}", mean(&ratios));
    assert!(frac(&ratios) >= 0.95, "share >= 0.95: {}", frac(&ratios));
}

#[test]
fn planner_names_and_robot_validation() {
    assert_eq!(Planner::from_name("exact").unwrap(), Planner::Exact);
    assert_eq!(Planner::from_name("mcts").unwrap().name(), "mcts");
    assert!(Planner::from_name("greedy").is_err());
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let bad = RobotState {
        pos: [f64::NAN, 0.0],
        t: 0,
    };
    assert!(Planner::Exact.plan(bad, &[], &Motion::default(), &mut rng).is_err());
    let m = Motion { speed: -1.0, dt: 1.0 };
    let ok = RobotState { pos: [0.0, 0.0], t: 0 };
    assert!(Planner::default().plan(ok, &[], &m, &mut rng).is_err());
}
