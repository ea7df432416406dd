//! Monte Carlo tree search over the OPTW (paper Algorithm 1, UCT of eq. 13).
//!
//! The root is the robot state; the children of a state are OPTW nodes reachable from it
//! (all of them, or only the immediate ones: [`Successors`]). One iteration:
//!
//! 1. *Selection*: from the root, while every child of the current tree node is in the tree,
//!    descend to the child maximising `UCT = R / N' + kappa * sqrt(2 ln N / N')` (`R` the
//!    child's cumulative return, `N'` its visits, `N` the parent's visits).
//! 2. *Expansion*: add one child not yet in the tree ([`Expansion`]: uniformly at random, or
//!    the next by decreasing value per time step).
//! 3. *Rollout*: from the new node, step to a child ([`Rollout`]: uniformly at random, or
//!    epsilon-greedy by value per time step) until a node without children is reached.
//! 4. *Backpropagation*: the iteration's return, the sum of the node values along the whole
//!    path (tree part and rollout), is added to `R` and `N` is incremented on every tree node of
//!    the path (standard UCT; not the reference code's sum of ancestors' means).
//!
//! The action is a root child ([`Choice`]: largest mean return `R / N'`, or the first node of the
//! best complete path found); the plan's path is the best complete path found through it.
//!
//! The tree lives in an arena (`Vec` with index links); each tree node's untried children are a
//! slice of one shared pool, permuted in place as children are drawn, so an iteration allocates
//! nothing except when a new best path is recorded.

use rand::{Rng, RngExt};

use super::graph::{Dag, Successors, NONE};
use super::{Motion, Node, Plan, PlannerError, RobotState};

/// Default number of MCTS iterations per planning call (the paper's 5000).
pub const DEFAULT_ITERATIONS: usize = 5000;

/// How a tree node's next child is picked for expansion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Expansion {
    /// Uniformly at random among the children not yet in the tree (the paper).
    Random,
    /// The untried child with the largest value per time step `v_j / (t_j - t)` (ties: the
    /// earliest), so good children enter the tree first.
    #[default]
    Ordered,
}

/// The rollout policy: how the next node is chosen after the tree's leaf.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rollout {
    /// Uniformly random feasible child (the paper).
    Uniform,
    /// With probability `1 - epsilon` the child with the largest value per time step
    /// `v_j / (t_j - t)`, otherwise a uniformly random child. `epsilon = 1` is [`Rollout::Uniform`];
    /// `epsilon = 0` is a deterministic greedy completion.
    Greedy {
        /// Probability of a uniformly random step, in `[0, 1]`.
        epsilon: f64,
    },
}

impl Default for Rollout {
    /// `Greedy { epsilon: DEFAULT_EPSILON }`.
    fn default() -> Self {
        Rollout::Greedy {
            epsilon: DEFAULT_EPSILON,
        }
    }
}

impl Rollout {
    /// Probability of a uniformly random step.
    fn epsilon(&self) -> f64 {
        match *self {
            Rollout::Uniform => 1.0,
            Rollout::Greedy { epsilon } => epsilon,
        }
    }
}

/// Random-step probability of the default rollout (0: deterministic greedy completion, the
/// best of the values tried on ATC-like heatcubes, see `docs/RESULTS.md`, "MCTS against the exact
/// planner on synthetic ATC-like heatcubes").
pub const DEFAULT_EPSILON: f64 = 0.0;

/// Which root child is returned as the action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Choice {
    /// The root child with the largest mean return `R / N'` (the paper).
    BestMean,
    /// The first node of the best complete path seen in any iteration.
    #[default]
    BestPath,
}

/// Settings of the MCTS planner.
///
/// [`MctsConfig::default`] is the tuned search (immediate successors, ordered expansion, greedy
/// rollouts with `epsilon = 0`, best-path choice; UCT with `kappa = 1` and 5000 iterations as in
/// the paper), which draws no random numbers; [`MctsConfig::paper`] is the search exactly as
/// published (random, seeded by the caller's generator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MctsConfig {
    /// Iterations per planning call (`>= 1`).
    pub iterations: usize,
    /// Exploration constant `kappa` of eq. 13 (finite, `>= 0`; the paper's 1).
    pub kappa: f64,
    /// The children of a state, in the tree and in rollouts.
    pub successors: Successors,
    /// Expansion order.
    pub expansion: Expansion,
    /// Rollout policy.
    pub rollout: Rollout,
    /// The returned root child.
    pub choice: Choice,
}

impl Default for MctsConfig {
    fn default() -> Self {
        MctsConfig {
            iterations: DEFAULT_ITERATIONS,
            kappa: 1.0,
            successors: Successors::Immediate,
            expansion: Expansion::Ordered,
            rollout: Rollout::default(),
            choice: Choice::BestPath,
        }
    }
}

impl MctsConfig {
    /// The paper's search as published (Algorithm 1): every reachable node is a child, random
    /// expansion, uniformly random rollouts, best-mean root child, `kappa = 1`, 5000 iterations.
    pub fn paper() -> Self {
        MctsConfig {
            iterations: DEFAULT_ITERATIONS,
            kappa: 1.0,
            successors: Successors::All,
            expansion: Expansion::Random,
            rollout: Rollout::Uniform,
            choice: Choice::BestMean,
        }
    }

    /// Check `iterations >= 1`, `kappa` finite and `>= 0`, rollout `epsilon` in `[0, 1]`.
    pub fn validate(&self) -> Result<(), PlannerError> {
        if self.iterations == 0 || self.iterations >= NONE as usize {
            return Err(PlannerError::InvalidConfig {
                field: "iterations",
                value: self.iterations.to_string(),
                reason: "must be in 1 .. 2^32 - 1",
            });
        }
        if !(self.kappa.is_finite() && self.kappa >= 0.0) {
            return Err(PlannerError::InvalidConfig {
                field: "kappa",
                value: self.kappa.to_string(),
                reason: "must be finite and >= 0",
            });
        }
        let eps = self.rollout.epsilon();
        if !(0.0..=1.0).contains(&eps) {
            return Err(PlannerError::InvalidConfig {
                field: "rollout.epsilon",
                value: eps.to_string(),
                reason: "must be in [0, 1]",
            });
        }
        Ok(())
    }
}

/// One tree node in the arena.
#[derive(Debug, Clone, Copy)]
struct TreeNode {
    /// Kept-node index in the DAG (`NONE` for the root).
    opt: u32,
    /// Parent tree index (`NONE` for the root).
    parent: u32,
    /// Index of this node in its parent's child slice of the pools (`NONE` for the root).
    slot: u32,
    /// Start of this node's child slice in the pools (`NONE` until first expanded).
    block: u32,
    /// Number of children already in the tree (the first `expanded` slots of the block).
    expanded: u32,
    /// Number of children in the DAG.
    degree: u32,
    /// Visit count `N`.
    visits: u32,
    /// Cumulative return `R`.
    total: f64,
    /// Sum of node values from the root down to this node.
    path_value: f64,
}

/// Run MCTS from `root` over `nodes` (sorted by time). `None` when no node is reachable.
pub fn search<R: Rng + ?Sized>(
    config: &MctsConfig,
    root: RobotState,
    nodes: &[Node],
    motion: &Motion,
    rng: &mut R,
) -> Result<Option<Plan>, PlannerError> {
    config.validate()?;
    let mut dag = Dag::build(root, nodes, motion, config.successors)?;
    if config.expansion == Expansion::Ordered || config.rollout.epsilon() < 1.0 {
        dag.sort_children_by_rate();
    }
    Ok(search_dag(config, &dag, rng).map(|(value, path)| {
        let path: Vec<Node> = path.iter().map(|&i| nodes[dag.orig[i as usize]]).collect();
        Plan {
            first: path[0],
            path,
            value,
            iterations: config.iterations,
        }
    }))
}

/// MCTS over a built DAG (child lists sorted by rate when the config uses the order): the value
/// and kept-node indices of the best path found through the chosen root child.
pub(crate) fn search_dag<R: Rng + ?Sized>(config: &MctsConfig, dag: &Dag, rng: &mut R) -> Option<(f64, Vec<u32>)> {
    if dag.root_succ.is_empty() {
        return None;
    }
    let epsilon = config.rollout.epsilon();
    let mut tree = Tree::new(dag, config.iterations);
    let mut rollout: Vec<u32> = Vec::new();
    let mut branch: Vec<u32> = Vec::new();
    // Best return and path seen per first node (indexed by kept-node index).
    let mut best_by_first = vec![f64::NEG_INFINITY; dag.len()];
    let mut best_path: Vec<Vec<u32>> = vec![Vec::new(); dag.len()];

    for _ in 0..config.iterations {
        let leaf = tree.select_and_expand(config, dag, rng);
        let ret = roll_out(
            dag,
            tree.nodes[leaf].path_value,
            tree.nodes[leaf].opt,
            epsilon,
            rng,
            &mut rollout,
        );
        let first = tree.backpropagate(leaf, ret);
        if first != NONE && ret > best_by_first[first as usize] {
            best_by_first[first as usize] = ret;
            tree.branch_into(leaf, &mut branch);
            let p = &mut best_path[first as usize];
            p.clear();
            p.extend(branch.iter().rev());
            p.extend_from_slice(&rollout);
        }
    }

    let chosen = tree.chosen_root_child(config.choice, &best_by_first);
    if chosen == NONE {
        return None;
    }
    let i = chosen as usize;
    Some((best_by_first[i], std::mem::take(&mut best_path[i])))
}

/// The search tree: the arena of tree nodes and, per child slot of an expanded node, the
/// child's kept-node index, tree index, mean return `R / N'` and `1 / sqrt(N')`.
struct Tree {
    nodes: Vec<TreeNode>,
    pool_opt: Vec<u32>,
    pool_child: Vec<u32>,
    pool_mean: Vec<f64>,
    pool_isq: Vec<f64>,
    table: &'static ExploreTable,
}

impl Tree {
    /// The root alone (the robot state, whose children are the DAG's root successors), with
    /// room for `iterations` more nodes.
    fn new(dag: &Dag, iterations: usize) -> Tree {
        let mut nodes: Vec<TreeNode> = Vec::with_capacity(iterations + 1);
        nodes.push(TreeNode {
            opt: NONE,
            parent: NONE,
            slot: NONE,
            block: NONE,
            expanded: 0,
            degree: dag.root_succ.len() as u32,
            visits: 0,
            total: 0.0,
            path_value: 0.0,
        });
        Tree {
            nodes,
            pool_opt: Vec::new(),
            pool_child: Vec::new(),
            pool_mean: Vec::new(),
            pool_isq: Vec::new(),
            table: explore_table(),
        }
    }

    /// Selection and expansion: from the root, descend by UCT while every child is in the
    /// tree, then add one untried child; returns its tree index (or that of a node without
    /// children).
    fn select_and_expand<R: Rng + ?Sized>(&mut self, config: &MctsConfig, dag: &Dag, rng: &mut R) -> usize {
        let random_expansion = config.expansion == Expansion::Random;
        let mut cur = 0usize;
        loop {
            let nd = self.nodes[cur];
            if nd.degree == 0 {
                return cur;
            }
            let block = self.block_of(cur, dag);
            if nd.expanded < nd.degree {
                let k = block + nd.expanded as usize;
                if random_expansion {
                    let r = block + rng.random_range(nd.expanded..nd.degree) as usize;
                    self.pool_opt.swap(k, r);
                }
                return self.add_child(cur, k, dag);
            }
            // Every child has been visited at least once (when it was added).
            if nd.degree == 1 {
                cur = self.pool_child[block] as usize;
                continue;
            }
            let c = config.kappa * self.table.sqrt_2ln(nd.visits);
            let end = block + nd.degree as usize;
            let mut best = block;
            let mut best_uct = f64::NEG_INFINITY;
            for (k, (m, q)) in self.pool_mean[block..end]
                .iter()
                .zip(&self.pool_isq[block..end])
                .enumerate()
            {
                let uct = m + c * q;
                if uct > best_uct {
                    best_uct = uct;
                    best = block + k;
                }
            }
            cur = self.pool_child[best] as usize;
        }
    }

    /// Start of the child slice of tree node `cur` in the pools, made on its first visit.
    fn block_of(&mut self, cur: usize, dag: &Dag) -> usize {
        let nd = self.nodes[cur];
        if nd.block != NONE {
            return nd.block as usize;
        }
        let b = self.pool_opt.len();
        self.pool_opt.extend_from_slice(dag.children_of(nd.opt));
        self.pool_child.resize(self.pool_opt.len(), NONE);
        self.pool_mean.resize(self.pool_opt.len(), 0.0);
        self.pool_isq.resize(self.pool_opt.len(), 0.0);
        self.nodes[cur].block = b as u32;
        b
    }

    /// Add the child in pool slot `k` of tree node `cur` to the tree; returns its tree index.
    fn add_child(&mut self, cur: usize, k: usize, dag: &Dag) -> usize {
        let nd = self.nodes[cur];
        let opt = self.pool_opt[k];
        let child = self.nodes.len();
        self.nodes.push(TreeNode {
            opt,
            parent: cur as u32,
            slot: k as u32,
            block: NONE,
            expanded: 0,
            degree: dag.children(opt).len() as u32,
            visits: 0,
            total: 0.0,
            path_value: nd.path_value + dag.value[opt as usize],
        });
        self.pool_child[k] = child as u32;
        self.nodes[cur].expanded += 1;
        child
    }

    /// Backpropagation: add the return `ret` to `R` and one to `N` of every tree node from
    /// `leaf` up to the root; returns the first node of the path (the root child's kept-node
    /// index, `NONE` when `leaf` is the root).
    fn backpropagate(&mut self, leaf: usize, ret: f64) -> u32 {
        let mut node = leaf as u32;
        let mut first = NONE;
        while node != NONE {
            let nd = &mut self.nodes[node as usize];
            nd.visits += 1;
            nd.total += ret;
            if nd.slot != NONE {
                let k = nd.slot as usize;
                self.pool_mean[k] = nd.total / f64::from(nd.visits);
                self.pool_isq[k] = self.table.inv_sqrt(nd.visits);
            }
            if nd.parent == 0 {
                first = nd.opt;
            }
            node = nd.parent;
        }
        first
    }

    /// The kept-node indices of the tree path from `leaf` up to the root's child, leaf first,
    /// into `branch`.
    fn branch_into(&self, leaf: usize, branch: &mut Vec<u32>) {
        branch.clear();
        let mut node = leaf as u32;
        while node != 0 {
            branch.push(self.nodes[node as usize].opt);
            node = self.nodes[node as usize].parent;
        }
    }

    /// The kept-node index of the root child that `choice` picks (`NONE` when the root has no
    /// child in the tree).
    fn chosen_root_child(&self, choice: Choice, best_by_first: &[f64]) -> u32 {
        let root = self.nodes[0];
        let block = root.block as usize;
        let mut chosen = NONE;
        let mut best_score = f64::NEG_INFINITY;
        for &ch in &self.pool_child[block..block + root.expanded as usize] {
            let cn = &self.nodes[ch as usize];
            let score = match choice {
                Choice::BestMean => cn.total / f64::from(cn.visits),
                Choice::BestPath => best_by_first[cn.opt as usize],
            };
            if score > best_score {
                best_score = score;
                chosen = cn.opt;
            }
        }
        chosen
    }
}

/// Rollout from kept node `at` (or the root, `NONE`) until a node without children: each step
/// goes to the first child (greedy, by rate) with probability `1 - epsilon`, else to a uniformly
/// random one. The visited nodes go into `rollout`; returns `ret` plus their values, added in
/// path order.
fn roll_out<R: Rng + ?Sized>(
    dag: &Dag,
    mut ret: f64,
    mut at: u32,
    epsilon: f64,
    rng: &mut R,
    rollout: &mut Vec<u32>,
) -> f64 {
    rollout.clear();
    loop {
        let ch = dag.children_of(at);
        if ch.is_empty() {
            return ret;
        }
        let greedy = epsilon < 1.0 && (epsilon == 0.0 || rng.random::<f64>() >= epsilon);
        let j = if greedy {
            ch[0]
        } else {
            ch[rng.random_range(0..ch.len())]
        };
        ret += dag.value[j as usize];
        rollout.push(j);
        at = j;
    }
}

/// Cached `sqrt(2 ln n)` and `1 / sqrt(n)` for small visit counts.
struct ExploreTable {
    sqrt_2ln: Vec<f64>,
    inv_sqrt: Vec<f64>,
}

/// Visit counts below this are looked up, larger ones computed.
const TABLE_LEN: usize = 1 << 13;

impl ExploreTable {
    #[inline]
    fn sqrt_2ln(&self, n: u32) -> f64 {
        match self.sqrt_2ln.get(n as usize) {
            Some(&v) => v,
            None => (2.0 * f64::from(n).ln()).sqrt(),
        }
    }

    #[inline]
    fn inv_sqrt(&self, n: u32) -> f64 {
        match self.inv_sqrt.get(n as usize) {
            Some(&v) => v,
            None => 1.0 / f64::from(n).sqrt(),
        }
    }
}

fn explore_table() -> &'static ExploreTable {
    static TABLE: std::sync::OnceLock<ExploreTable> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| ExploreTable {
        sqrt_2ln: (0..TABLE_LEN).map(|n| (2.0 * (n.max(1) as f64).ln()).sqrt()).collect(),
        inv_sqrt: (0..TABLE_LEN).map(|n| 1.0 / (n.max(1) as f64).sqrt()).collect(),
    })
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::planner::fixtures::{node, two_blobs};

    #[test]
    fn finds_the_obvious_best_path_and_is_seeded() {
        let nodes = two_blobs();
        let root = RobotState { pos: [0.0, 0.0], t: 0 };
        for cfg in [MctsConfig::default(), MctsConfig::paper()] {
            let cfg = MctsConfig { iterations: 200, ..cfg };
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let p = search(&cfg, root, &nodes, &Motion::default(), &mut rng)
                .unwrap()
                .unwrap();
            assert_eq!(p.value, 4.0);
            assert_eq!(p.path.iter().map(|n| n.t).collect::<Vec<_>>(), vec![2, 4]);
            assert_eq!(p.first, p.path[0]);
            assert_eq!(p.iterations, 200);
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            assert_eq!(
                search(&cfg, root, &nodes, &Motion::default(), &mut rng)
                    .unwrap()
                    .unwrap(),
                p
            );
        }
    }

    #[test]
    fn single_iteration_and_no_reachable_node() {
        let root = RobotState { pos: [0.0, 0.0], t: 0 };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let cfg = MctsConfig {
            iterations: 1,
            ..MctsConfig::default()
        };
        let nodes = vec![node(0, 1.0, 2, 0.5), node(0, 1.0, 3, 0.25)];
        let p = search(&cfg, root, &nodes, &Motion::default(), &mut rng)
            .unwrap()
            .unwrap();
        assert_eq!(p.value, 0.75);
        let far = vec![node(0, 50.0, 2, 1.0)];
        assert!(search(&cfg, root, &far, &Motion::default(), &mut rng)
            .unwrap()
            .is_none());
        for bad in [
            MctsConfig {
                iterations: 0,
                ..MctsConfig::default()
            },
            MctsConfig {
                kappa: f64::NAN,
                ..MctsConfig::default()
            },
            MctsConfig {
                rollout: Rollout::Greedy { epsilon: 1.5 },
                ..MctsConfig::default()
            },
        ] {
            assert!(matches!(
                search(&bad, root, &nodes, &Motion::default(), &mut rng),
                Err(PlannerError::InvalidConfig { .. })
            ));
        }
    }

    #[test]
    fn greedy_rollouts_follow_the_best_rate() {
        // Waiting at x = 0 collects 0.5 per step; the far node is worth 1 but costs 4 steps.
        let nodes = vec![
            node(0, 0.0, 1, 0.5),
            node(0, 0.0, 2, 0.5),
            node(0, 0.0, 3, 0.5),
            node(1, 4.0, 4, 1.0),
        ];
        let root = RobotState { pos: [0.0, 0.0], t: 0 };
        let mut dag = Dag::build(root, &nodes, &Motion::default(), Successors::All).unwrap();
        dag.sort_children_by_rate();
        assert_eq!(dag.root_succ, vec![0, 1, 3, 2]); // rates 0.5, 0.25, 0.167, 0.25, stable
        assert_eq!(dag.children(0), &[1, 2]);
    }
}
