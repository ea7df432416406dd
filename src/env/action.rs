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
//! The robot cannot leave the domain: a move whose segment would cross the boundary stops
//! just inside it (1e-6 m before the first crossing). Obstacles do not block the robot (it
//! senses from above, as in the paper's holonomic model).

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
    let a = a as usize;
    let d = move_direction(a % N_MOVES);
    Ok(Decoded {
        delta: [d[0] * speed, d[1] * speed],
        sense: a >= N_MOVES,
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

/// Parameter `s` in `(0, 1]` of the first crossing of segment `p -> q` with an edge of the
/// closed polygon, if any.
fn first_crossing(poly: &[Point], p: Point, q: Point) -> Option<f64> {
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let n = poly.len();
    let mut best: Option<f64> = None;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let den = dx * ey - dy * ex;
        if den == 0.0 {
            continue;
        }
        let (wx, wy) = (a[0] - p[0], a[1] - p[1]);
        let s = (wx * ey - wy * ex) / den;
        let u = (wx * dy - wy * dx) / den;
        if s > 0.0 && s <= 1.0 && (0.0..=1.0).contains(&u) && best.map_or(true, |b| s < b) {
            best = Some(s);
        }
    }
    best
}

/// Where the robot ends when it tries to move from `p` by `delta` (see the module docs).
/// From a point outside the domain (only possible at the start) the move is taken as is.
pub fn clip_move(scene: &Scene, p: Point, delta: Point) -> Point {
    let q = [p[0] + delta[0], p[1] + delta[1]];
    if delta == [0.0, 0.0] || !scene.in_domain(p) {
        return q;
    }
    match first_crossing(&scene.boundary, p, q) {
        None => q,
        Some(s) => {
            let len = (delta[0] * delta[0] + delta[1] * delta[1]).sqrt();
            let s = (s - 1e-6 / len).max(0.0);
            let r = [p[0] + s * delta[0], p[1] + s * delta[1]];
            if scene.in_domain(r) {
                r
            } else {
                p
            }
        }
    }
}

/// True when the full move from `p` by `delta` stays inside the domain (no boundary crossing).
pub fn move_is_free(scene: &Scene, p: Point, delta: Point) -> bool {
    if delta == [0.0, 0.0] {
        return true;
    }
    let q = [p[0] + delta[0], p[1] + delta[1]];
    first_crossing(&scene.boundary, p, q).is_none() && scene.in_domain(q)
}

/// The Discrete(18) action mask at `p`: entry `a` is true unless move `a % 9` would leave the
/// domain. Stay (and stay-and-sense) is always valid.
pub fn action_mask(scene: &Scene, p: Point, speed: f64, out: &mut [bool]) {
    for m in 0..N_MOVES {
        let d = move_direction(m);
        let ok = move_is_free(scene, p, [d[0] * speed, d[1] * speed]) || m == 0;
        if m < out.len() {
            out[m] = ok;
        }
        if m + N_MOVES < out.len() {
            out[m + N_MOVES] = ok;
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
    fn moves_stay_in_the_domain() {
        let s = Scene::builtin("sim3").unwrap();
        // Domain is [-10, 10]^2.
        let p = [9.5, 0.0];
        let q = clip_move(&s, p, [1.0, 0.0]);
        assert!(s.in_domain(q) && q[0] > 9.99 && q[0] < 10.0, "{q:?}");
        assert!(!move_is_free(&s, p, [1.0, 0.0]));
        assert!(move_is_free(&s, p, [-1.0, 0.0]));
        let mut mask = [false; 18];
        action_mask(&s, [9.5, 9.5], 1.0, &mut mask);
        // Every move with a +x or +y part is blocked, and so are their sense twins.
        assert_eq!(&mask[..9], &[true, false, false, false, false, true, true, true, false]);
        assert_eq!(&mask[..9], &mask[9..]);
        assert!(crate::scene::geometry::contains(&s.boundary, q));
        // ATC: random walks never leave.
        let atc = Scene::builtin("atc").unwrap();
        let mut p = [-10.0, 0.0];
        assert!(atc.in_domain(p));
        for k in 0..2000 {
            let d = move_direction(1 + (k * 7 + k / 13) % 8);
            p = clip_move(&atc, p, d);
            assert!(atc.in_domain(p), "left the domain at {p:?}");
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
