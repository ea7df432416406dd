//! Robot motion: reachability of a node and the per-step positions of a straight-line travel.
//!
//! The robot is holonomic, ignores obstacles (as in the paper) and moves at most
//! `speed * dt` metres per time step. A node `n` is reachable from the state `(x, t)` iff
//! `n.t > t` and `|n.pos - x| / speed <= (n.t - t) * dt`.

use super::{Node, PlannerError, RobotState};
use crate::Point;

/// Absolute slack (metres) of the reachability test, so that a distance equal to the budget up
/// to rounding counts as reachable.
pub const REACH_EPS: f64 = 1e-9;

/// Robot speed and the length of a time step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Speed in metres per time unit (1 m per step by default).
    pub speed: f64,
    /// Length of one time step in time units (1 by default).
    pub dt: f64,
}

impl Default for Motion {
    fn default() -> Self {
        Motion { speed: 1.0, dt: 1.0 }
    }
}

impl Motion {
    /// A validated motion model (`speed` and `dt` finite and `> 0`).
    pub fn new(speed: f64, dt: f64) -> Result<Self, PlannerError> {
        let m = Motion { speed, dt };
        m.validate()?;
        Ok(m)
    }

    /// Check that `speed` and `dt` are finite and positive.
    pub fn validate(&self) -> Result<(), PlannerError> {
        for (field, v) in [("speed", self.speed), ("dt", self.dt)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PlannerError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be finite and > 0",
                });
            }
        }
        Ok(())
    }

    /// Metres covered in one time step, `speed * dt`.
    pub fn step_length(&self) -> f64 {
        self.speed * self.dt
    }

    /// Whether `(to, t_to)` is reachable from `(from, t_from)`:
    /// `t_to > t_from` and `|to - from| <= speed * dt * (t_to - t_from)` (plus [`REACH_EPS`]).
    #[inline]
    pub fn can_reach(&self, from: Point, t_from: usize, to: Point, t_to: usize) -> bool {
        if t_to <= t_from {
            return false;
        }
        let budget = self.step_length() * (t_to - t_from) as f64;
        distance(from, to) <= budget + REACH_EPS
    }
}

/// Euclidean distance.
#[inline]
pub fn distance(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Whether `node` is reachable from the robot state `from` (see [`Motion::can_reach`]).
pub fn reachable(from: RobotState, node: &Node, motion: &Motion) -> bool {
    motion.can_reach(from.pos, from.t, node.pos, node.t)
}

/// Per-step positions of travelling from `from` to `node`: a straight line at full speed, then
/// waiting at the node until its time.
///
/// Element `k` (0-based) is the position at time `from.t + k + 1`,
/// `from.pos + min(1, (k + 1) * speed * dt / d) * (node.pos - from.pos)` with
/// `d = |node.pos - from.pos|`, so the vector has `node.t - from.t` entries and the last one is
/// exactly `node.pos`. Errors if the node is not reachable in time or the input is not finite.
pub fn travel(from: RobotState, node: &Node, motion: &Motion) -> Result<Vec<Point>, PlannerError> {
    motion.validate()?;
    from.validate()?;
    if !(node.pos[0].is_finite() && node.pos[1].is_finite()) {
        return Err(PlannerError::InvalidNode {
            index: 0,
            reason: format!("position {:?} is not finite", node.pos),
        });
    }
    let d = distance(from.pos, node.pos);
    let steps = node.t.saturating_sub(from.t);
    if !reachable(from, node, motion) {
        return Err(PlannerError::Unreachable {
            from: from.pos,
            t_from: from.t,
            to: node.pos,
            t_to: node.t,
            distance: d,
            max: motion.step_length() * steps as f64,
        });
    }
    let step = motion.step_length();
    let out = (1..=steps)
        .map(|k| {
            let covered = k as f64 * step;
            if covered >= d {
                node.pos
            } else {
                let f = covered / d;
                [
                    from.pos[0] + f * (node.pos[0] - from.pos[0]),
                    from.pos[1] + f * (node.pos[1] - from.pos[1]),
                ]
            }
        })
        .collect();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(pos: Point, t: usize) -> Node {
        Node {
            cell: 0,
            pos,
            t,
            value: 1.0,
        }
    }

    #[test]
    fn reachability_is_distance_over_speed_within_elapsed_time() {
        let m = Motion::default();
        let s = RobotState { pos: [0.0, 0.0], t: 2 };
        assert!(reachable(s, &node([3.0, 4.0], 7), &m)); // exactly 5 m in 5 steps
        assert!(!reachable(s, &node([3.0, 4.0], 6), &m));
        assert!(!reachable(s, &node([0.0, 0.0], 2), &m)); // same time
        assert!(!reachable(s, &node([0.0, 0.0], 1), &m)); // past
        let fast = Motion::new(2.0, 0.5).unwrap();
        assert!(reachable(s, &node([3.0, 4.0], 7), &fast));
        assert!(!reachable(s, &node([3.0, 4.1], 7), &fast));
        assert!(Motion::new(0.0, 1.0).is_err());
        assert!(Motion::new(1.0, f64::NAN).is_err());
    }

    #[test]
    fn travel_moves_straight_then_waits() {
        let m = Motion::default();
        let s = RobotState { pos: [0.0, 0.0], t: 0 };
        let p = travel(s, &node([3.0, 4.0], 8), &m).unwrap();
        assert_eq!(p.len(), 8);
        for (k, q) in p.iter().enumerate().take(5) {
            let f = (k + 1) as f64 / 5.0;
            assert!((q[0] - 3.0 * f).abs() < 1e-12 && (q[1] - 4.0 * f).abs() < 1e-12);
        }
        assert!(p[4..].iter().all(|q| *q == [3.0, 4.0]));
        // each step at most speed * dt
        let mut prev = s.pos;
        for q in &p {
            assert!(distance(prev, *q) <= 1.0 + 1e-12);
            prev = *q;
        }
        assert!(matches!(
            travel(s, &node([30.0, 0.0], 8), &m),
            Err(PlannerError::Unreachable { .. })
        ));
        // waiting in place
        assert_eq!(
            travel(s, &node([0.0, 0.0], 2), &m).unwrap(),
            vec![[0.0, 0.0], [0.0, 0.0]]
        );
    }
}
