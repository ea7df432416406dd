//! OPTW nodes from a thresholded heatcube (paper section V-A).
//!
//! A heatcube `H[j, n]` holds the expected information gain of sensing at cell `n` at time
//! `t_first + j`. The orienteering problem with time windows keeps the (cell, time) pairs with
//! `H[j, n] >= threshold * max H` (and `H[j, n] > 0`); each is a node whose value is
//! `H[j, n] / max H`, in `[threshold, 1]`. A cell's time window is its run of consecutive kept
//! times.

use super::PlannerError;
use crate::Point;

/// Default node threshold as a fraction of the cube's maximum (the reference experiments use
/// 0.8; the paper's figure shows 0.7).
pub const DEFAULT_THRESHOLD: f64 = 0.8;

/// One OPTW node: sense at `pos` at time `t` to collect `value`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    /// Cell index (column of the heatcube).
    pub cell: usize,
    /// Cell location, metres.
    pub pos: Point,
    /// Absolute time step.
    pub t: usize,
    /// Heatcube value normalised by the cube's maximum, in `[threshold, 1]`.
    pub value: f64,
}

/// A heatcube over the active sensing cells for the times `t_first .. t_first + n_times - 1`.
///
/// `values` is row-major of shape `(n_times, cells.len())`: `values[j * n_cells + n]` is the
/// gain at cell `n` and time `t_first + j`. Values are finite and `>= 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatcube {
    /// Time of the first row.
    pub t_first: usize,
    /// Number of rows (times).
    pub n_times: usize,
    /// Locations of the cells (columns), active cells only.
    pub cells: Vec<Point>,
    /// Row-major values, length `n_times * cells.len()`.
    pub values: Vec<f64>,
}

impl Heatcube {
    /// A validated heatcube (shape, finite cell locations, finite non-negative values).
    pub fn new(t_first: usize, n_times: usize, cells: Vec<Point>, values: Vec<f64>) -> Result<Self, PlannerError> {
        let cube = Heatcube {
            t_first,
            n_times,
            cells,
            values,
        };
        cube.validate()?;
        Ok(cube)
    }

    /// Check the invariants of [`Heatcube::new`] (fields are public, so a cube built as a struct
    /// literal is checked again before use).
    pub fn validate(&self) -> Result<(), PlannerError> {
        validate_cube(&self.values, self.n_times, &self.cells, self.t_first)
    }

    /// Number of cells (columns).
    pub fn n_cells(&self) -> usize {
        self.cells.len()
    }

    /// Value at absolute time `t` and cell `cell`, if inside the cube.
    pub fn value(&self, t: usize, cell: usize) -> Option<f64> {
        let row = t.checked_sub(self.t_first)?;
        if row >= self.n_times || cell >= self.cells.len() {
            return None;
        }
        self.values.get(row * self.cells.len() + cell).copied()
    }

    /// Largest value of the cube (0 for an empty cube).
    pub fn max(&self) -> f64 {
        self.values.iter().copied().fold(0.0, f64::max)
    }

    /// The OPTW nodes at `threshold` (fraction of the maximum), sorted by time then cell.
    /// See [`nodes_from_values`].
    pub fn nodes(&self, threshold: f64) -> Result<Vec<Node>, PlannerError> {
        nodes_from_values(&self.values, self.n_times, &self.cells, self.t_first, threshold)
    }
}

fn validate_cube(values: &[f64], n_times: usize, cells: &[Point], t_first: usize) -> Result<(), PlannerError> {
    let n_cells = cells.len();
    let expected = n_times.saturating_mul(n_cells);
    if values.len() != expected {
        return Err(PlannerError::HeatcubeShape {
            n_times,
            n_cells,
            len: values.len(),
            expected,
        });
    }
    if let Some((cell, p)) = cells
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(PlannerError::CellLocation { cell, pos: *p });
    }
    if let Some((k, &v)) = values.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
        let row = k / n_cells;
        return Err(PlannerError::HeatcubeValue {
            row,
            t: t_first + row,
            cell: k % n_cells,
            value: v,
        });
    }
    Ok(())
}

/// OPTW nodes of a gain heatcube ([`crate::gain::Heatcube`]): its `(cell, t)` pairs whose
/// value is at least `threshold` times the cube's maximum, as [`nodes_from_values`] gives them
/// for the cube's cell locations.
pub fn nodes_of(cube: &crate::gain::Heatcube, threshold: f64) -> Result<Vec<Node>, PlannerError> {
    nodes_from_values(&cube.values, cube.n_times, &cube.points, cube.t_first, threshold)
}

/// OPTW nodes of a heatcube given as a row-major buffer of shape `(n_times, cells.len())`
/// for the times `t_first ..`.
///
/// With `m = max H`, the node `(n, t)` is kept iff `H[t, n] > 0` and
/// `H[t, n] >= threshold * m`; its value is `H[t, n] / m`. Nodes come sorted by time, then by
/// cell. An all-zero cube has no nodes. Errors on a malformed cube or a threshold outside
/// `[0, 1]`.
pub fn nodes_from_values(
    values: &[f64],
    n_times: usize,
    cells: &[Point],
    t_first: usize,
    threshold: f64,
) -> Result<Vec<Node>, PlannerError> {
    if !(threshold.is_finite() && (0.0..=1.0).contains(&threshold)) {
        return Err(PlannerError::Threshold(threshold));
    }
    validate_cube(values, n_times, cells, t_first)?;
    let max = values.iter().copied().fold(0.0, f64::max);
    if max <= 0.0 {
        return Ok(Vec::new());
    }
    let cut = threshold * max;
    let n_cells = cells.len();
    let mut nodes = Vec::new();
    for (row, chunk) in values.chunks_exact(n_cells.max(1)).enumerate().take(n_times) {
        for (cell, &v) in chunk.iter().enumerate() {
            if v > 0.0 && v >= cut {
                nodes.push(Node {
                    cell,
                    pos: cells[cell],
                    t: t_first + row,
                    value: v / max,
                });
            }
        }
    }
    Ok(nodes)
}

/// A cell's time window: a run of consecutive times at which the cell is a node.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeWindow {
    /// Cell index.
    pub cell: usize,
    /// Cell location.
    pub pos: Point,
    /// First time of the run.
    pub open: usize,
    /// Last time of the run (inclusive).
    pub close: usize,
    /// Sum of the node values over the run.
    pub value: f64,
}

/// The time windows of a node set: for each cell, the maximal runs of consecutive times, sorted
/// by cell then opening time. Nodes may come in any order; duplicates of a (cell, t) pair count
/// once.
pub fn time_windows(nodes: &[Node]) -> Vec<TimeWindow> {
    let mut order: Vec<&Node> = nodes.iter().collect();
    order.sort_by_key(|n| (n.cell, n.t));
    order.dedup_by_key(|n| (n.cell, n.t));
    let mut out: Vec<TimeWindow> = Vec::new();
    for n in order {
        match out.last_mut() {
            Some(w) if w.cell == n.cell && w.close + 1 == n.t => {
                w.close = n.t;
                w.value += n.value;
            }
            _ => out.push(TimeWindow {
                cell: n.cell,
                pos: n.pos,
                open: n.t,
                close: n.t,
                value: n.value,
            }),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Heatcube {
        // 3 times x 2 cells, t_first = 5.
        Heatcube::new(5, 3, vec![[0.0, 0.0], [3.0, 4.0]], vec![1.0, 0.0, 0.9, 4.0, 3.5, 3.3]).unwrap()
    }

    #[test]
    fn thresholding_keeps_values_above_fraction_of_max() {
        let c = cube();
        assert_eq!(c.max(), 4.0);
        let nodes = c.nodes(0.8).unwrap();
        let got: Vec<(usize, usize, f64)> = nodes.iter().map(|n| (n.cell, n.t, n.value)).collect();
        assert_eq!(got, vec![(1, 6, 1.0), (0, 7, 3.5 / 4.0), (1, 7, 3.3 / 4.0)]);
        assert_eq!(nodes[0].pos, [3.0, 4.0]);
        // threshold 0 keeps every positive value, never zeros
        assert_eq!(c.nodes(0.0).unwrap().len(), 5);
        assert_eq!(c.value(7, 1), Some(3.3));
        assert_eq!(c.value(8, 1), None);
        assert_eq!(c.value(4, 0), None);
    }

    #[test]
    fn invalid_cubes_are_rejected() {
        assert!(matches!(
            Heatcube::new(0, 2, vec![[0.0, 0.0]], vec![1.0]),
            Err(PlannerError::HeatcubeShape { expected: 2, .. })
        ));
        assert!(matches!(
            Heatcube::new(3, 2, vec![[0.0, 0.0]], vec![1.0, f64::NAN]),
            Err(PlannerError::HeatcubeValue {
                row: 1,
                t: 4,
                cell: 0,
                ..
            })
        ));
        assert!(matches!(
            Heatcube::new(0, 1, vec![[0.0, 0.0]], vec![-1.0]),
            Err(PlannerError::HeatcubeValue { .. })
        ));
        assert!(matches!(
            Heatcube::new(0, 1, vec![[f64::INFINITY, 0.0]], vec![1.0]),
            Err(PlannerError::CellLocation { cell: 0, .. })
        ));
        assert!(matches!(cube().nodes(1.5), Err(PlannerError::Threshold(_))));
        assert!(matches!(cube().nodes(f64::NAN), Err(PlannerError::Threshold(_))));
    }

    #[test]
    fn zero_and_empty_cubes_have_no_nodes() {
        let z = Heatcube::new(0, 2, vec![[0.0, 0.0]], vec![0.0, 0.0]).unwrap();
        assert!(z.nodes(0.8).unwrap().is_empty());
        let e = Heatcube::new(0, 0, vec![], vec![]).unwrap();
        assert!(e.nodes(0.8).unwrap().is_empty());
        assert_eq!(e.max(), 0.0);
    }

    #[test]
    fn time_windows_are_runs_of_consecutive_times() {
        let mk = |cell, t| Node {
            cell,
            pos: [cell as f64, 0.0],
            t,
            value: 1.0,
        };
        let nodes = vec![mk(0, 3), mk(2, 4), mk(0, 4), mk(0, 6), mk(2, 5), mk(0, 5), mk(0, 9)];
        let w = time_windows(&nodes);
        let got: Vec<(usize, usize, usize)> = w.iter().map(|w| (w.cell, w.open, w.close)).collect();
        assert_eq!(got, vec![(0, 3, 6), (0, 9, 9), (2, 4, 5)]);
        assert_eq!(w[0].value, 4.0);
    }
}
