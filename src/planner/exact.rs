//! The exact OPTW planner: a longest path in the time-ordered node DAG.
//!
//! Every node carries a time and a child is always later than its parent, so the nodes in time
//! order are a topological order. With `V(i)` the best return of a path starting at node `i`,
//!
//! `V(i) = v_i + max(0, max_{j child of i} V(j))`,
//!
//! computed from the last node backwards, and the optimum is `max_{j child of the robot} V(j)`.
//! Cost `O(N^2)` reachability tests and additions for `N` nodes.

use super::graph::{Dag, Successors, NONE};
use super::{Motion, Node, Plan, PlannerError, RobotState};

/// The optimal OPTW path from `root` over `nodes` (sorted by time), or `None` when no node is
/// reachable. Ties go to the earliest node in the given order.
pub fn solve(root: RobotState, nodes: &[Node], motion: &Motion) -> Result<Option<Plan>, PlannerError> {
    let dag = Dag::build(root, nodes, motion, Successors::All)?;
    Ok(solve_dag(&dag).map(|(value, path)| {
        let path: Vec<Node> = path.iter().map(|&i| nodes[dag.orig[i as usize]]).collect();
        Plan {
            first: path[0],
            path,
            value,
            iterations: 0,
        }
    }))
}

/// Longest path over a built DAG: the optimal value and the kept-node indices of the path.
pub(crate) fn solve_dag(dag: &Dag) -> Option<(f64, Vec<u32>)> {
    let n = dag.len();
    let mut best = vec![0.0f64; n];
    let mut next = vec![NONE; n];
    for i in (0..n).rev() {
        let mut tail = 0.0;
        let mut arg = NONE;
        for &j in dag.children(i as u32) {
            if best[j as usize] > tail || (arg == NONE && best[j as usize] >= tail) {
                tail = best[j as usize];
                arg = j;
            }
        }
        best[i] = dag.value[i] + tail;
        next[i] = arg;
    }
    let mut start = NONE;
    let mut value = f64::NEG_INFINITY;
    for &j in &dag.root_succ {
        if best[j as usize] > value {
            value = best[j as usize];
            start = j;
        }
    }
    if start == NONE {
        return None;
    }
    let mut path = vec![start];
    while next[*path.last()? as usize] != NONE {
        path.push(next[*path.last()? as usize]);
    }
    Some((value, path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::fixtures::{node, two_blobs};

    #[test]
    fn immediate_successors_keep_the_optimum() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let m = Motion::default();
        for _ in 0..200 {
            let n = rng.random_range(1..80);
            let mut nodes: Vec<Node> = (0..n)
                .map(|cell| Node {
                    cell,
                    pos: [rng.random_range(0.0..15.0), rng.random_range(0.0..15.0)],
                    t: rng.random_range(1..30),
                    value: rng.random_range(0.0..1.0),
                })
                .collect();
            nodes.sort_by_key(|n| n.t);
            let root = RobotState { pos: [7.0, 7.0], t: 0 };
            let all = Dag::build(root, &nodes, &m, Successors::All).unwrap();
            let imm = Dag::build(root, &nodes, &m, Successors::Immediate).unwrap();
            assert!(imm.succ.len() <= all.succ.len());
            // every immediate edge is an edge
            for i in 0..imm.len() as u32 {
                assert!(imm.children(i).iter().all(|j| all.children(i).contains(j)));
            }
            let a = solve_dag(&all).map(|r| r.0);
            let b = solve_dag(&imm).map(|r| r.0);
            match (a, b) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9, "{a} vs {b}"),
                (a, b) => assert_eq!(a, b),
            }
        }
    }

    #[test]
    fn picks_the_longest_path() {
        // Two blobs: one near (value 1 at t = 2, 3) and one far (value 3 at t = 4) that can't be
        // combined with the near one at t = 3.
        let nodes = two_blobs();
        let root = RobotState { pos: [0.0, 0.0], t: 0 };
        let p = solve(root, &nodes, &Motion::default()).unwrap().unwrap();
        // (t2) -> (t4) = 4 (2 m in 2 steps), then 2 m back in 1 step is too far;
        // (t2) -> (t3) -> (t5) = 2.5; (t3) -> (t4) is too far.
        assert_eq!(p.value, 4.0);
        let ts: Vec<usize> = p.path.iter().map(|n| n.t).collect();
        assert_eq!(ts, vec![2, 4]);
        assert_eq!(p.first, nodes[0]);
    }

    #[test]
    fn nothing_reachable_gives_none() {
        let nodes = vec![node(0, 10.0, 2, 1.0)];
        let root = RobotState { pos: [0.0, 0.0], t: 0 };
        assert!(solve(root, &nodes, &Motion::default()).unwrap().is_none());
        assert!(solve(root, &[], &Motion::default()).unwrap().is_none());
        // nodes at or before the robot's time are never children
        let root = RobotState { pos: [10.0, 0.0], t: 2 };
        assert!(solve(root, &nodes, &Motion::default()).unwrap().is_none());
    }
}
