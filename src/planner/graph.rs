//! The OPTW as a time-ordered DAG: the nodes reachable from the robot and, per node, the list of
//! nodes reachable from it, built once per planning call.
//!
//! Reachability (see [`Motion::can_reach`]) is transitive: `|c - a| <= |c - b| + |b - a|`, so a
//! path's nodes are pairwise reachable and every node reachable from a reachable node is reachable
//! from the robot.

use super::{Motion, Node, PlannerError, RobotState};

/// Which successors of a node count as its children in the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Successors {
    /// Every node reachable from it (the paper's children set).
    #[default]
    All,
    /// Only the immediate successors: reachable nodes `j` with no node `k` such that
    /// `i -> k -> j` (the transitive reduction of the DAG). Since node values are `>= 0`, any
    /// path can be extended by inserting the skipped nodes, so the optimum is unchanged while the
    /// branching factor and the depth of random paths improve sharply.
    Immediate,
}

/// Sentinel for "no index".
pub(crate) const NONE: u32 = u32::MAX;

/// Compact adjacency (CSR) of the OPTW DAG restricted to the nodes reachable from the robot.
#[derive(Debug, Clone)]
pub(crate) struct Dag {
    /// Values of the kept nodes, in time order.
    pub value: Vec<f64>,
    /// Times of the kept nodes (non-decreasing).
    pub time: Vec<usize>,
    /// Time of the robot.
    pub root_t: usize,
    /// Index of each kept node in the caller's node slice.
    pub orig: Vec<usize>,
    /// Children of the robot (indices into the kept nodes).
    pub root_succ: Vec<u32>,
    /// `succ[offsets[i] .. offsets[i + 1]]` are the children of kept node `i`.
    pub offsets: Vec<u32>,
    /// Flat child lists.
    pub succ: Vec<u32>,
}

impl Dag {
    /// Children of kept node `i`.
    #[inline]
    pub fn children(&self, i: u32) -> &[u32] {
        let i = i as usize;
        &self.succ[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Children of the root (`i == NONE`) or of kept node `i`.
    #[inline]
    pub fn children_of(&self, i: u32) -> &[u32] {
        if i == NONE {
            &self.root_succ
        } else {
            self.children(i)
        }
    }

    /// Sort every child list (the root's too) by decreasing [`Dag::rate`], ties kept in time
    /// order, so that the first child of a node is its greedy successor.
    /// The rate of child `j` of a node at time `t` is `v_j / (t_j - t)`, the value collected per
    /// time step spent getting there.
    pub fn sort_children_by_rate(&mut self) {
        let by_rate = |dag_value: &[f64], dag_time: &[usize], t0: usize, list: &mut [u32]| {
            let rate = |j: &u32| dag_value[*j as usize] / (dag_time[*j as usize] - t0) as f64;
            list.sort_by(|a, b| rate(b).total_cmp(&rate(a)));
        };
        by_rate(&self.value, &self.time, self.root_t, &mut self.root_succ);
        for i in 0..self.len() {
            let (a, b) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
            by_rate(&self.value, &self.time, self.time[i], &mut self.succ[a..b]);
        }
    }

    /// Number of kept nodes.
    pub fn len(&self) -> usize {
        self.value.len()
    }

    /// Build the DAG of `nodes` (validated: sorted by time, finite positions, finite values
    /// `>= 0`) as seen from `root`.
    pub fn build(root: RobotState, nodes: &[Node], motion: &Motion, kind: Successors) -> Result<Dag, PlannerError> {
        motion.validate()?;
        root.validate()?;
        validate_nodes(nodes)?;
        if nodes.len() >= NONE as usize {
            return Err(PlannerError::InvalidConfig {
                field: "nodes",
                value: nodes.len().to_string(),
                reason: "at most 2^32 - 2 nodes",
            });
        }
        let kept: Vec<usize> = (0..nodes.len())
            .filter(|&i| motion.can_reach(root.pos, root.t, nodes[i].pos, nodes[i].t))
            .collect();
        let n = kept.len();
        let pos: Vec<_> = kept.iter().map(|&i| nodes[i].pos).collect();
        let t: Vec<usize> = kept.iter().map(|&i| nodes[i].t).collect();
        let value: Vec<f64> = kept.iter().map(|&i| nodes[i].value).collect();
        // first[i]: first kept index with a later time than node i (times are sorted)
        let later = |i: usize| t.partition_point(|&x| x <= t[i]);
        let mut offsets = Vec::with_capacity(n + 1);
        let mut succ = Vec::new();
        offsets.push(0u32);
        let root_succ = match kind {
            Successors::All => {
                for i in 0..n {
                    for j in later(i)..n {
                        if motion.can_reach(pos[i], t[i], pos[j], t[j]) {
                            succ.push(j as u32);
                        }
                    }
                    offsets.push(succ.len() as u32);
                }
                (0..n as u32).collect()
            }
            Successors::Immediate => {
                let words = n.div_ceil(64);
                let mut reach = vec![0u64; n * words];
                for i in 0..n {
                    let row = &mut reach[i * words..(i + 1) * words];
                    for j in later(i)..n {
                        if motion.can_reach(pos[i], t[i], pos[j], t[j]) {
                            row[j / 64] |= 1 << (j % 64);
                        }
                    }
                }
                let mut covered = vec![0u64; words];
                // The immediate successors of a source whose reachable set is `cand` (in time
                // order): j is immediate iff no earlier immediate successor reaches it.
                let mut immediate = |cand: &mut dyn Iterator<Item = usize>, out: &mut Vec<u32>| {
                    covered.iter_mut().for_each(|w| *w = 0);
                    for j in cand {
                        if covered[j / 64] >> (j % 64) & 1 == 0 {
                            out.push(j as u32);
                            let rj = &reach[j * words..(j + 1) * words];
                            covered.iter_mut().zip(rj).for_each(|(c, r)| *c |= r);
                        }
                    }
                };
                for i in 0..n {
                    let row = &reach[i * words..(i + 1) * words];
                    let mut it = (later(i)..n).filter(|&j| row[j / 64] >> (j % 64) & 1 == 1);
                    immediate(&mut it, &mut succ);
                    offsets.push(succ.len() as u32);
                }
                let mut root_succ = Vec::new();
                immediate(&mut (0..n), &mut root_succ);
                root_succ
            }
        };
        Ok(Dag {
            value,
            time: t,
            root_t: root.t,
            orig: kept,
            root_succ,
            offsets,
            succ,
        })
    }
}

/// Check that nodes are sorted by time and have finite positions and finite values `>= 0`.
pub fn validate_nodes(nodes: &[Node]) -> Result<(), PlannerError> {
    for (index, n) in nodes.iter().enumerate() {
        if !(n.pos[0].is_finite() && n.pos[1].is_finite()) {
            return Err(PlannerError::InvalidNode {
                index,
                reason: format!("position {:?} is not finite", n.pos),
            });
        }
        if !(n.value.is_finite() && n.value >= 0.0) {
            return Err(PlannerError::InvalidNode {
                index,
                reason: format!("value {} is not finite and >= 0", n.value),
            });
        }
        if index > 0 && nodes[index - 1].t > n.t {
            return Err(PlannerError::NodesNotSorted {
                index,
                t: n.t,
                prev_t: nodes[index - 1].t,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(x: f64, t: usize) -> Node {
        Node {
            cell: 0,
            pos: [x, 0.0],
            t,
            value: 1.0,
        }
    }

    #[test]
    fn children_are_reachable_later_nodes() {
        let nodes = vec![node(0.0, 1), node(5.0, 1), node(1.0, 2), node(9.0, 3), node(2.0, 4)];
        let root = RobotState { pos: [0.0, 0.0], t: 0 };
        let d = Dag::build(root, &nodes, &Motion::default(), Successors::All).unwrap();
        // reachable from the root: (0,1), (1,2), (2,4); (5,1) and (9,3) are too far
        assert_eq!(d.orig, vec![0, 2, 4]);
        assert_eq!(d.root_succ, vec![0, 1, 2]);
        assert_eq!(d.children(0), &[1, 2]);
        assert_eq!(d.children(1), &[2]);
        assert!(d.children(2).is_empty());
        let im = Dag::build(root, &nodes, &Motion::default(), Successors::Immediate).unwrap();
        assert_eq!(im.root_succ, vec![0]);
        assert_eq!(im.children(0), &[1]);
        assert_eq!(im.children(1), &[2]);
    }

    #[test]
    fn unsorted_or_bad_nodes_are_rejected() {
        let root = RobotState { pos: [0.0, 0.0], t: 0 };
        let m = Motion::default();
        let r = Dag::build(root, &[node(0.0, 3), node(0.0, 2)], &m, Successors::All);
        assert!(matches!(r, Err(PlannerError::NodesNotSorted { index: 1, .. })));
        let mut bad = node(0.0, 3);
        bad.value = -1.0;
        assert!(matches!(
            Dag::build(root, &[bad], &m, Successors::All),
            Err(PlannerError::InvalidNode { index: 0, .. })
        ));
    }
}
