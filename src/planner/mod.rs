//! The orienteering planner of the paper (section V): OPTW nodes from a thresholded heatcube,
//! Monte Carlo tree search over them (Algorithm 1, eq. 13), an exact longest-path planner over
//! the same nodes, and the robot's straight-line travel for receding-horizon execution.
//!
//! * [`nodes`]: [`Heatcube`], [`Node`], thresholding and time windows.
//! * [`mcts`]: UCT search with random rollouts ([`MctsConfig`]).
//! * [`exact`]: the optimal path as a longest path in the time-ordered node DAG.
//! * [`mod@travel`]: [`Motion`], reachability and per-step positions.
//!
//! Receding horizon: plan from the robot state, travel to the plan's first node
//! ([`travel::travel`]), sense at its time, rebuild the heatcube and plan again.

mod error;
pub mod exact;
pub mod graph;
pub mod mcts;
pub mod nodes;
pub mod travel;

use rand::Rng;

pub use error::PlannerError;
pub use graph::Successors;
pub use mcts::{Choice, Expansion, MctsConfig, Rollout, DEFAULT_ITERATIONS};
pub use nodes::{nodes_from_values, nodes_of, time_windows, Heatcube, Node, TimeWindow, DEFAULT_THRESHOLD};
pub use travel::{reachable, travel, Motion};

use crate::Point;

/// The robot's state: position and time step (the root of the search).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Position, metres.
    pub pos: Point,
    /// Time step.
    pub t: usize,
}

impl RobotState {
    /// Check that the position is finite.
    pub fn validate(&self) -> Result<(), PlannerError> {
        if self.pos[0].is_finite() && self.pos[1].is_finite() {
            Ok(())
        } else {
            Err(PlannerError::RobotState(self.pos))
        }
    }
}

/// A plan: the next node to visit and a complete path through it.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The node to execute next (`path[0]`).
    pub first: Node,
    /// A feasible path from the robot, in time order, starting with `first`.
    pub path: Vec<Node>,
    /// Return of `path`: the sum of its node values.
    pub value: f64,
    /// MCTS iterations run (0 for the exact planner).
    pub iterations: usize,
}

/// A planner over OPTW nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Planner {
    /// Monte Carlo tree search (the paper's planner).
    Mcts(MctsConfig),
    /// The exact longest-path planner.
    Exact,
}

impl Default for Planner {
    fn default() -> Self {
        Planner::Mcts(MctsConfig::default())
    }
}

impl Planner {
    /// `"mcts"` (or `"mcts-tuned"`: the tuned default [`MctsConfig::default`]),
    /// `"mcts-paper"` (the paper's Algorithm 1, [`MctsConfig::paper`]) or `"exact"`.
    pub fn from_name(name: &str) -> Result<Self, PlannerError> {
        match name {
            "mcts" | "mcts-tuned" => Ok(Planner::Mcts(MctsConfig::default())),
            "mcts-paper" => Ok(Planner::Mcts(MctsConfig::paper())),
            "exact" => Ok(Planner::Exact),
            other => Err(PlannerError::UnknownPlanner(other.to_string())),
        }
    }

    /// Name of the planner kind (`"mcts"` or `"exact"`).
    pub fn name(&self) -> &'static str {
        match self {
            Planner::Mcts(_) => "mcts",
            Planner::Exact => "exact",
        }
    }

    /// Plan from `root` over `nodes` (sorted by time, as [`Heatcube::nodes`] returns them).
    /// Only nodes reachable from the robot count. `None` when no node is reachable. The exact
    /// planner and the default (deterministic) MCTS settings draw nothing from `rng`.
    pub fn plan<R: Rng + ?Sized>(
        &self,
        root: RobotState,
        nodes: &[Node],
        motion: &Motion,
        rng: &mut R,
    ) -> Result<Option<Plan>, PlannerError> {
        match self {
            Planner::Mcts(cfg) => mcts::search(cfg, root, nodes, motion, rng),
            Planner::Exact => exact::solve(root, nodes, motion),
        }
    }
}

/// Small OPTW instances shared by the planners' unit tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::Node;

    /// A node on the x axis.
    pub(crate) fn node(cell: usize, x: f64, t: usize, value: f64) -> Node {
        Node {
            cell,
            pos: [x, 0.0],
            t,
            value,
        }
    }

    /// Two blobs seen from the origin at t = 0 (1 m per step): a near one (value 1 at x = 1,
    /// t = 2, 3, and 0.5 at t = 5) and a far one (value 3 at x = 3, t = 4) that cannot follow
    /// the near one at t = 3. The best path is (t2) -> (t4), worth 4.
    pub(crate) fn two_blobs() -> Vec<Node> {
        vec![
            node(0, 1.0, 2, 1.0),
            node(0, 1.0, 3, 1.0),
            node(1, 3.0, 4, 3.0),
            node(0, 1.0, 5, 0.5),
        ]
    }
}

#[cfg(test)]
mod name_tests {
    use super::*;

    #[test]
    fn names_select_the_tuned_and_the_paper_search() {
        assert_eq!(
            Planner::from_name("mcts").unwrap(),
            Planner::Mcts(MctsConfig::default())
        );
        assert_eq!(
            Planner::from_name("mcts-tuned").unwrap(),
            Planner::Mcts(MctsConfig::default())
        );
        assert_eq!(
            Planner::from_name("mcts-paper").unwrap(),
            Planner::Mcts(MctsConfig::paper())
        );
        assert_ne!(MctsConfig::default(), MctsConfig::paper());
        assert_eq!(Planner::from_name("exact").unwrap(), Planner::Exact);
        assert!(matches!(
            Planner::from_name("astar"),
            Err(PlannerError::UnknownPlanner(_))
        ));
    }
}
