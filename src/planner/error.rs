//! Errors of the planner area.

/// Errors raised while building OPTW nodes or planning over them.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlannerError {
    /// The heatcube's value buffer does not have `n_times * n_cells` entries.
    #[error("heatcube has {len} values but shape (n_times = {n_times}, n_cells = {n_cells}) needs {expected}")]
    HeatcubeShape {
        /// Number of times (rows).
        n_times: usize,
        /// Number of cells (columns).
        n_cells: usize,
        /// Length of the value buffer given.
        len: usize,
        /// `n_times * n_cells`.
        expected: usize,
    },
    /// A heatcube value is NaN, infinite or negative.
    #[error("heatcube value at time {t} (row {row}), cell {cell} is {value}; values must be finite and >= 0")]
    HeatcubeValue {
        /// Row in the cube.
        row: usize,
        /// Absolute time of that row (`t_first + row`).
        t: usize,
        /// Cell (column).
        cell: usize,
        /// The offending value.
        value: f64,
    },
    /// A cell location is not finite.
    #[error("cell {cell} has a non-finite location {pos:?}")]
    CellLocation {
        /// Cell index.
        cell: usize,
        /// Its location.
        pos: [f64; 2],
    },
    /// The threshold is not a finite number in [0, 1].
    #[error("threshold must be a finite number in [0, 1], got {0}")]
    Threshold(f64),
    /// A node given to a planner is malformed (non-finite position, negative or non-finite value).
    #[error("node {index} is invalid: {reason}")]
    InvalidNode {
        /// Index in the node list.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// Nodes given to a planner are not sorted by time.
    #[error("nodes must be sorted by time: node {index} has t = {t} after t = {prev_t}")]
    NodesNotSorted {
        /// Index of the first node out of order.
        index: usize,
        /// Its time.
        t: usize,
        /// Time of the node before it.
        prev_t: usize,
    },
    /// A configuration field has a value outside its domain.
    #[error("invalid planner setting {field} = {value}: {reason}")]
    InvalidConfig {
        /// Field name.
        field: &'static str,
        /// The value given, formatted.
        value: String,
        /// The allowed domain.
        reason: &'static str,
    },
    /// The robot state is malformed (non-finite position).
    #[error("robot position {0:?} is not finite")]
    RobotState([f64; 2]),
    /// A travel target cannot be reached in time.
    #[error(
        "node at {to:?}, t = {t_to} is not reachable from {from:?}, t = {t_from}: \
         distance {distance} m, at most {max} m possible"
    )]
    Unreachable {
        /// Start position.
        from: [f64; 2],
        /// Start time.
        t_from: usize,
        /// Target position.
        to: [f64; 2],
        /// Target time.
        t_to: usize,
        /// Straight-line distance.
        distance: f64,
        /// Largest distance coverable in the time available.
        max: f64,
    },
    /// A planner name that is not known.
    #[error("unknown planner {0:?}; known planners are \"mcts\", \"mcts-paper\" and \"exact\"")]
    UnknownPlanner(String),
}
