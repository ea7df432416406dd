//! Actions: decoding the discrete and continuous encodings, and moving the robot inside the
//! domain.
//!
//! * Discrete, `a` in `0..18`: move `m = a % 9`, sense when `a >= 9`. Move 0 stays; move
//!   `k = 1..8` goes one full step (`robot_speed` metres) at heading `(k - 1) * 45` degrees
//!   counter-clockwise from +x (1 = east, 3 = north, 5 = west, 7 = south).
//! * Continuous, `[vx, vy, s]` in `[-1, 1]^3`: displacement `robot_speed * v`, with `v`
//!   rescaled to norm 1 when its norm exceeds 1 (so the robot never exceeds its speed);
//!   sense when `s > 0`.
//!
//! The robot moves in the scene's [`Workspace`]: the axis-aligned box that covers the walkable
//! domain and the planner's sensing grid (the reference planner's sensing locations partly lie
//! outside the drawn ATC boundary, and its robot moves straight to them). Obstacles and the
//! walkable boundary do not block the robot (it senses from above, as in the paper's
//! holonomic model); a move that would leave the box stops on its edge.

use super::EnvError;
use crate::scene::{Point, Scene};

/// Number of discrete actions.
pub const N_DISCRETE: usize = 18;
/// Number of moves (stay plus 8 headings).
pub const N_MOVES: usize = 9;

/// A decoded action: a displacement in metres and whether to sense.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decoded {
    /// Displacement this step, metres (norm at most the robot speed).
    pub delta: Point,
    /// Take a measurement after moving.
    pub sense: bool,
}

/// The discrete action of move `m` (`0..9`) with or without sensing: `a = m + 9 s`.
pub fn encode_discrete(m: usize, sense: bool) -> usize {
    m + N_MOVES * usize::from(sense)
}

/// Move and sense flag of discrete action `a` (`a < 18`): the inverse of [`encode_discrete`].
pub fn split_discrete(a: usize) -> (usize, bool) {
    (a % N_MOVES, a >= N_MOVES)
}

/// Heading of move `m` in degrees counter-clockwise from +x: `(m - 1) * 45` for `m = 1..8`,
/// `None` for stay (and for `m >= 9`).
pub fn move_heading_deg(m: usize) -> Option<f64> {
    (1..N_MOVES).contains(&m).then(|| (m - 1) as f64 * 45.0)
}

/// Unit direction of discrete move `m` (`[0, 0]` for stay).
pub fn move_direction(m: usize) -> Point {
    if m == 0 || m >= N_MOVES {
        return [0.0, 0.0];
    }
    let a = (m - 1) as f64 * std::f64::consts::FRAC_PI_4;
    [a.cos(), a.sin()]
}

/// Decode discrete action `a` (an error for `a >= 18`).
pub fn decode_discrete(a: i64, speed: f64) -> Result<Decoded, EnvError> {
    if !(0..N_DISCRETE as i64).contains(&a) {
        return Err(EnvError::InvalidAction {
            value: a.to_string(),
            reason: format!("discrete actions are 0..{}", N_DISCRETE - 1),
        });
    }
    let (m, sense) = split_discrete(a as usize);
    let d = move_direction(m);
    Ok(Decoded {
        delta: [d[0] * speed, d[1] * speed],
        sense,
    })
}

/// Decode a continuous action `[vx, vy, s]` (finite, each in `[-1, 1]`).
pub fn decode_continuous(a: &[f32], speed: f64) -> Result<Decoded, EnvError> {
    if a.len() != 3 {
        return Err(EnvError::InvalidAction {
            value: format!("{a:?}"),
            reason: format!("continuous actions have shape (3,), got length {}", a.len()),
        });
    }
    if let Some(v) = a.iter().find(|v| !v.is_finite() || v.abs() > 1.0) {
        return Err(EnvError::InvalidAction {
            value: format!("{a:?}"),
            reason: format!("component {v} is not a finite value in [-1, 1]"),
        });
    }
    let (vx, vy) = (a[0] as f64, a[1] as f64);
    let n = (vx * vx + vy * vy).sqrt();
    let k = if n > 1.0 { speed / n } else { speed };
    Ok(Decoded {
        delta: [vx * k, vy * k],
        sense: a[2] > 0.0,
    })
}

/// The box the robot moves in: `[lo, hi]` per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Lower corner.
    pub lo: Point,
    /// Upper corner.
    pub hi: Point,
}

impl Workspace {
    /// The bounding box of the scene's domain and of its sensing grid.
    pub fn of_scene(scene: &Scene) -> Workspace {
        let b = scene.bounds();
        let (mut lo, mut hi) = ([b[0], b[2]], [b[1], b[3]]);
        let g = &scene.grid;
        for &x in &g.xs {
            lo[0] = lo[0].min(x);
            hi[0] = hi[0].max(x);
        }
        for &y in &g.ys {
            lo[1] = lo[1].min(y);
            hi[1] = hi[1].max(y);
        }
        Workspace { lo, hi }
    }

    /// `[xmin, xmax, ymin, ymax]`.
    pub fn bounds(&self) -> [f64; 4] {
        [self.lo[0], self.hi[0], self.lo[1], self.hi[1]]
    }

    /// True when `p` is inside the (closed) box.
    pub fn contains(&self, p: Point) -> bool {
        (0..2).all(|i| p[i] >= self.lo[i] && p[i] <= self.hi[i])
    }

    /// The largest `s` in `[0, 1]` with `p + s delta` inside the box (`p` inside).
    fn reach(&self, p: Point, delta: Point) -> f64 {
        let mut s: f64 = 1.0;
        for i in 0..2 {
            if delta[i] > 0.0 {
                s = s.min((self.hi[i] - p[i]) / delta[i]);
            } else if delta[i] < 0.0 {
                s = s.min((self.lo[i] - p[i]) / delta[i]);
            }
        }
        s.max(0.0)
    }

    /// Nearest point of the box.
    pub fn clamp(&self, p: Point) -> Point {
        [p[0].clamp(self.lo[0], self.hi[0]), p[1].clamp(self.lo[1], self.hi[1])]
    }
}

/// Where the robot ends when it tries to move from `p` by `delta`: the full move when it stays
/// in the box, else the point where the segment meets the box's edge.
pub fn clip_move(ws: &Workspace, p: Point, delta: Point) -> Point {
    let q = [p[0] + delta[0], p[1] + delta[1]];
    if ws.contains(q) {
        return q;
    }
    let p = ws.clamp(p);
    let s = ws.reach(p, delta);
    ws.clamp([p[0] + s * delta[0], p[1] + s * delta[1]])
}

/// True when the full move from `p` by `delta` stays in the box.
pub fn move_is_free(ws: &Workspace, p: Point, delta: Point) -> bool {
    ws.contains([p[0] + delta[0], p[1] + delta[1]])
}

/// The Discrete(18) action mask at `p`: entry `a` is true unless move `a % 9` would leave the
/// workspace. Stay (and stay-and-sense) is always valid.
pub fn action_mask(ws: &Workspace, p: Point, speed: f64, out: &mut [bool]) {
    for m in 0..N_MOVES {
        let d = move_direction(m);
        let ok = m == 0 || move_is_free(ws, p, [d[0] * speed, d[1] * speed]);
        for sense in [false, true] {
            if let Some(slot) = out.get_mut(encode_discrete(m, sense)) {
                *slot = ok;
            }
        }
    }
}

/// Nearest discrete heading to a displacement, as a move index (0 when `delta` is shorter than
/// `min_len`).
pub fn nearest_move(delta: Point, min_len: f64) -> usize {
    let n = (delta[0] * delta[0] + delta[1] * delta[1]).sqrt();
    if n < min_len || n == 0.0 {
        return 0;
    }
    let a = delta[1].atan2(delta[0]).rem_euclid(std::f64::consts::TAU);
    let k = (a / std::f64::consts::FRAC_PI_4).round() as usize % 8;
    k + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_decoding() {
        let d = decode_discrete(0, 1.0).unwrap();
        assert_eq!(d.delta, [0.0, 0.0]);
        assert!(!d.sense);
        let d = decode_discrete(12, 1.0).unwrap();
        assert!(d.sense);
        assert!(d.delta[0].abs() < 1e-12 && (d.delta[1] - 1.0).abs() < 1e-12);
        for a in 0..18 {
            let d = decode_discrete(a, 2.0).unwrap();
            let n = (d.delta[0].powi(2) + d.delta[1].powi(2)).sqrt();
            assert!(n < 1e-12 || (n - 2.0).abs() < 1e-12);
        }
        assert!(decode_discrete(18, 1.0).is_err());
        assert!(decode_discrete(-1, 1.0).is_err());
    }

    #[test]
    fn encoding_is_the_inverse_of_splitting() {
        for a in 0..N_DISCRETE {
            let (m, sense) = split_discrete(a);
            assert_eq!(encode_discrete(m, sense), a);
            let d = move_direction(m);
            match move_heading_deg(m) {
                None => assert_eq!((m, d), (0, [0.0, 0.0])),
                Some(h) => {
                    let r = h.to_radians();
                    assert!((d[0] - r.cos()).abs() < 1e-12 && (d[1] - r.sin()).abs() < 1e-12);
                }
            }
        }
        assert_eq!(encode_discrete(3, true), 12);
        assert_eq!(move_heading_deg(9), None);
    }

    #[test]
    fn continuous_decoding_caps_speed() {
        let d = decode_continuous(&[1.0, 1.0, 0.5], 1.0).unwrap();
        let n = (d.delta[0].powi(2) + d.delta[1].powi(2)).sqrt();
        assert!((n - 1.0).abs() < 1e-12 && d.sense);
        let d = decode_continuous(&[0.3, 0.0, -0.1], 1.0).unwrap();
        assert!((d.delta[0] - 0.3).abs() < 1e-7 && !d.sense);
        assert!(decode_continuous(&[f32::NAN, 0.0, 0.0], 1.0).is_err());
        assert!(decode_continuous(&[1.5, 0.0, 0.0], 1.0).is_err());
        assert!(decode_continuous(&[0.0, 0.0], 1.0).is_err());
    }

    #[test]
    fn moves_stay_in_the_workspace() {
        let s = Scene::builtin("sim3").unwrap();
        let ws = Workspace::of_scene(&s);
        assert_eq!(ws.bounds(), [-10.0, 10.0, -10.0, 10.0]);
        let p = [9.5, 0.0];
        let q = clip_move(&ws, p, [1.0, 0.0]);
        assert_eq!(q, [10.0, 0.0]);
        let q = clip_move(&ws, [9.5, 9.8], [0.6, 0.8]);
        assert!((q[0] - 9.65).abs() < 1e-12 && q[1] == 10.0, "{q:?}");
        assert!(!move_is_free(&ws, p, [1.0, 0.0]));
        assert!(move_is_free(&ws, p, [-1.0, 0.0]));
        let mut mask = [false; 18];
        action_mask(&ws, [9.5, 9.5], 1.0, &mut mask);
        // Every move with a +x or +y part is blocked, and so are their sense twins.
        assert_eq!(&mask[..9], &[true, false, false, false, false, true, true, true, false]);
        assert_eq!(&mask[..9], &mask[9..]);
        // ATC: the box covers the sensing grid beyond the drawn boundary.
        let atc = Scene::builtin("atc").unwrap();
        let ws = Workspace::of_scene(&atc);
        for i in atc.grid.active() {
            assert!(ws.contains(atc.grid.point(i)));
        }
        let mut p = [-10.0, 0.0];
        for k in 0..2000 {
            let d = move_direction(1 + (k * 7 + k / 13) % 8);
            p = clip_move(&ws, p, d);
            assert!(ws.contains(p), "left the workspace at {p:?}");
        }
    }

    #[test]
    fn nearest_heading() {
        assert_eq!(nearest_move([1.0, 0.1], 0.0), 1);
        assert_eq!(nearest_move([0.0, 1.0], 0.0), 3);
        assert_eq!(nearest_move([-1.0, -1.0], 0.0), 6);
        assert_eq!(nearest_move([0.5, -0.01], 0.0), 1);
        assert_eq!(nearest_move([0.0, 0.0], 0.0), 0);
        assert_eq!(nearest_move([0.1, 0.0], 0.5), 0);
    }
}
