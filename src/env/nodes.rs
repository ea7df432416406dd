//! The planner's view as an observation: the OPTW nodes of the expected-gain heatcube that the
//! robot can still reach (the opt-in `node_value` and `node_wait` fields, docs/DESIGN.md
//! section 10.5).
//!
//! The planner (docs/DESIGN.md section 9) sees the whole heatcube of the remaining times
//! `G(c, tau)`, `tau = t + 1 .. T - 1`, thresholded at `theta` times its maximum
//! `M = max G` (`theta` = [`DEFAULT_THRESHOLD`]): the nodes. A node `(c, tau)` is reachable
//! from the robot at `x` at time `t` when `|x - p_c| <= v (tau - t)` ([`Motion::can_reach`]).
//! For every grid cell c the view holds
//!
//! * `node_value[c] = max { G(c, tau) / M : (c, tau) a reachable node }`, 0 if none;
//! * `node_wait[c] = (min { tau : (c, tau) a reachable node } - t) / (T - 1)`, 1 if none.
//!
//! The belief changes only at a measurement, so the cube is evaluated once per measurement
//! (one [`crate::gain::kind::gain_slice_into`] per remaining time, the gain map's own
//! function) and every later step reads its remaining slices.

use nalgebra::Vector2;

use crate::planner::{Motion, DEFAULT_THRESHOLD};
use crate::scene::Point;

/// The cached heatcube of the last measurement and the node maps read from it.
#[derive(Debug, Clone, Default)]
pub struct NodeView {
    /// `cube[tau * n + c]`, valid for `tau >= from` (`n` grid cells).
    cube: Vec<f64>,
    /// First time the cube holds, or None when it must be evaluated again.
    from: Option<usize>,
    /// `node_value` on the full grid.
    pub value: Vec<f32>,
    /// `node_wait` on the full grid.
    pub wait: Vec<f32>,
}

impl NodeView {
    /// A view of a grid of `n_cells` cells over `t_len` times (empty when `n_cells` is 0).
    pub fn new(n_cells: usize, t_len: usize) -> NodeView {
        NodeView {
            cube: vec![0.0; n_cells * t_len],
            from: None,
            value: vec![0.0; n_cells],
            wait: vec![1.0; n_cells],
        }
    }

    /// Whether the view is on (a grid of at least one cell).
    pub fn is_on(&self) -> bool {
        !self.value.is_empty()
    }

    /// Forget the cube (after a measurement changed the belief).
    pub fn invalidate(&mut self) {
        self.from = None;
    }

    /// Whether the cube must be evaluated for the times after `t`.
    pub fn needs_cube(&self, t: usize) -> bool {
        match self.from {
            Some(f) => f > t + 1,
            None => true,
        }
    }

    /// The cube's storage, to be filled for the times `t + 1 ..` (then [`NodeView::filled`]).
    pub fn cube_mut(&mut self) -> &mut [f64] {
        &mut self.cube
    }

    /// The cube's slices of the times `from .. to` (row `tau - from` is time `tau` on the full
    /// grid); valid once [`NodeView::filled`] for a time before `from`.
    pub fn cube(&self, from: usize, to: usize) -> &[f64] {
        let n = self.value.len();
        &self.cube[from * n..to * n]
    }

    /// Mark the cube as holding the times after `t`.
    pub fn filled(&mut self, t: usize) {
        self.from = Some(t + 1);
    }

    /// Compute the node maps at time `t` for the robot at `robot` (see the module docs);
    /// `cells` are the active grid cells and `points` their locations.
    pub fn update(
        &mut self,
        t: usize,
        t_len: usize,
        robot: Point,
        motion: &Motion,
        cells: &[usize],
        points: &[Vector2<f64>],
    ) {
        self.value.fill(0.0);
        self.wait.fill(1.0);
        let n = self.value.len();
        if n == 0 || t + 1 >= t_len {
            return;
        }
        let slices = &self.cube[(t + 1) * n..t_len * n];
        let max = slices.iter().copied().fold(0.0, f64::max);
        if !(max > 0.0 && max.is_finite()) {
            return;
        }
        let floor = DEFAULT_THRESHOLD * max;
        let span = (t_len - 1).max(1) as f64;
        for (&c, p) in cells.iter().zip(points) {
            let mut best = 0.0f64;
            let mut first: Option<usize> = None;
            for tau in t + 1..t_len {
                let g = self.cube[tau * n + c];
                if g >= floor && motion.can_reach(robot, t, [p[0], p[1]], tau) {
                    best = best.max(g / max);
                    first.get_or_insert(tau);
                }
            }
            self.value[c] = best.clamp(0.0, 1.0) as f32;
            if let Some(tau) = first {
                self.wait[c] = ((tau - t) as f64 / span).clamp(0.0, 1.0) as f32;
            }
        }
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.cube.capacity() * std::mem::size_of::<f64>() + (self.value.capacity() + self.wait.capacity()) * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_are_the_reachable_cells_above_the_threshold() {
        // Three cells on a line at x = 0, 1, 5; four times.
        let (n, t_len) = (3, 4);
        let mut v = NodeView::new(n, t_len);
        assert!(v.needs_cube(0));
        let cube = v.cube_mut();
        // tau = 1: cell 0 at 1.0; tau = 2: cell 1 at 0.9, cell 2 at 0.85; tau = 3: cell 1 at 0.5.
        cube[n] = 1.0;
        cube[2 * n + 1] = 0.9;
        cube[2 * n + 2] = 0.85;
        cube[3 * n + 1] = 0.5;
        v.filled(0);
        assert!(!v.needs_cube(0) && !v.needs_cube(2));
        let motion = Motion::new(1.0, 1.0).unwrap();
        let points = [Vector2::new(0.0, 0.0), Vector2::new(1.0, 0.0), Vector2::new(5.0, 0.0)];
        v.update(0, t_len, [0.0, 0.0], &motion, &[0, 1, 2], &points);
        assert_eq!(v.value, vec![1.0, 0.9, 0.0]); // cell 2 is 5 m away: out of reach by tau = 3
        assert_eq!(v.wait, vec![1.0 / 3.0, 2.0 / 3.0, 1.0]);
        // At t = 1 the maximum of the remaining slices is 0.9: cell 2 (0.85 >= 0.72) is a node
        // but still out of reach, cell 1's slice at tau = 3 (0.5) is not a node.
        v.update(1, t_len, [0.0, 0.0], &motion, &[0, 1, 2], &points);
        assert_eq!(v.value, vec![0.0, 1.0, 0.0]);
        assert_eq!(v.wait, vec![1.0, 1.0 / 3.0, 1.0]);
        v.invalidate();
        assert!(v.needs_cube(1));
    }
}
