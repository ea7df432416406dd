//! The crowd simulation of one session: walkers follow their routes, perturbed by
//! Ornstein-Uhlenbeck heading and pace noise, and avoid each other and the obstacles with
//! ORCA (optimal reciprocal collision avoidance, the `dodgy_2d` crate).
//!
//! Per integration step `h` (`sim_dt`) and walker, in index order on the state at the start
//! of the step:
//!
//! 1. progress `s` along the route: the projection of the position onto the route near the
//!    current progress (never decreasing); carrot = route point at `s + lookahead`;
//! 2. desired velocity `v_d = v0 (1 + u) R(theta) (carrot - x) / |carrot - x|`, with the heading
//!    perturbation `theta` and the pace perturbation `u` (both OU processes, updated exactly:
//!    `x <- x e^{-h/tau} + sigma sqrt(1 - e^{-2h/tau}) xi`);
//! 3. preferred velocity relaxes towards it: `v_p = v + (v_d - v) min(1, h / 0.5 s)`;
//! 4. ORCA turns `v_p` into a velocity that avoids the neighbours (within 5 m) and the obstacle
//!    hulls over the next seconds;
//! 5. guard: the step `x + v h` is taken only if it stays inside the domain and at least 0.1 m
//!    from every obstacle hull (or does not get closer to the boundary than it is); otherwise
//!    `v_p` is tried, then standing still.
//!
//! Positions are recorded every `dt` from the spawn time. A walker leaves at the first output
//! time when it is within `v0 dt / 2 + 0.05` m of its goal; one that needs more than
//! `2.5 L / v0 + 30 s` for its route of length `L` is dropped (it got stuck).

use std::borrow::Cow;

use dodgy_2d::{Agent, AvoidanceOptions, Obstacle, Vec2};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::config::SyntheticConfig;
use super::geom::{dist, inside_convex, ring_distance, rotate, sub, unit};
use super::nav::Nav;
use crate::scene::geometry::contains;
use crate::Point;

/// A walker to simulate: spawn time, route and preferred speed.
#[derive(Debug, Clone)]
pub(crate) struct Spawn {
    pub time: f64,
    pub route: Vec<Point>,
    pub v0: f64,
}

/// What came out of a session.
#[derive(Debug, Default, Clone)]
pub(crate) struct Outcome {
    /// `(spawn index, times, positions)` of the walkers that arrived, in order of arrival.
    pub tracks: Vec<(usize, Vec<f64>, Vec<Point>)>,
    /// Walkers dropped because they took too long.
    pub stuck: usize,
}

const LOOKAHEAD: f64 = 1.0;
const RELAX: f64 = 0.5;
const NEIGHBOUR_DIST: f64 = 5.0;
const GUARD: f64 = 0.1;

struct Walker {
    idx: usize,
    route: Vec<Point>,
    cum: Vec<f64>,
    v0: f64,
    pos: Point,
    vel: Point,
    s: f64,
    theta: f64,
    pace: f64,
    born: u64,
    deadline: u64,
    /// Lower bounds of the distances to the boundary and to the obstacles.
    clear: (f64, f64),
    times: Vec<f64>,
    pts: Vec<Point>,
}

impl Walker {
    fn goal(&self) -> Point {
        self.route[self.route.len() - 1]
    }

    fn length(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    fn point_at(&self, s: f64) -> Point {
        let s = s.clamp(0.0, self.length());
        let i = self
            .cum
            .partition_point(|&c| c <= s)
            .saturating_sub(1)
            .min(self.route.len() - 2);
        let (a, b) = (self.route[i], self.route[i + 1]);
        let l = (self.cum[i + 1] - self.cum[i]).max(1e-12);
        let t = ((s - self.cum[i]) / l).clamp(0.0, 1.0);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// Progress: projection of the position onto the route within `[s - 0.5, s + 4]`.
    fn update_progress(&mut self) {
        let (lo, hi) = (self.s - 0.5, self.s + 4.0);
        let mut best = (f64::INFINITY, self.s);
        for i in 0..self.route.len() - 1 {
            let (c0, c1) = (self.cum[i], self.cum[i + 1]);
            if c1 < lo || c0 > hi {
                continue;
            }
            let (a, b) = (self.route[i], self.route[i + 1]);
            let d = sub(b, a);
            let l2 = (d[0] * d[0] + d[1] * d[1]).max(1e-12);
            let t = (((self.pos[0] - a[0]) * d[0] + (self.pos[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0);
            let s = (c0 + t * (c1 - c0)).clamp(lo, hi);
            let e = dist(self.pos, self.point_at(s));
            if e < best.0 {
                best = (e, s);
            }
        }
        self.s = self.s.max(best.1);
    }
}

fn to_vec2(p: Point) -> Vec2 {
    Vec2::new(p[0] as f32, p[1] as f32)
}

fn ou_step(x: f64, sigma: f64, tau: f64, h: f64, rng: &mut ChaCha8Rng) -> f64 {
    let a = (-h / tau).exp();
    let z: f64 = StandardNormal.sample(rng);
    x * a + sigma * (1.0 - a * a).max(0.0).sqrt() * z
}

/// The static surroundings of a session: the obstacle hulls as ORCA sees them, their bounding
/// circles, and the clearance tests against the hulls and the simplified boundary.
struct World<'a> {
    nav: &'a Nav<'a>,
    obstacles: Vec<Obstacle>,
    /// Bounding circles of the obstacle hulls, to hand ORCA only the nearby obstacles.
    circles: Vec<(Point, f64)>,
    options: AvoidanceOptions,
}

impl<'a> World<'a> {
    fn new(nav: &'a Nav<'a>, cfg: &SyntheticConfig) -> World<'a> {
        let obstacles: Vec<Obstacle> = nav
            .hulls
            .iter()
            .map(|hull| Obstacle::Closed {
                vertices: hull.iter().map(|&p| to_vec2(p)).collect(),
            })
            .collect();
        let options = AvoidanceOptions {
            obstacle_margin: cfg.radius as f32,
            time_horizon: 3.0,
            obstacle_time_horizon: 1.0,
        };
        let circles: Vec<(Point, f64)> = nav
            .hulls
            .iter()
            .map(|hull| {
                let c = crate::scene::geometry::centroid(hull);
                (c, hull.iter().map(|&v| dist(v, c)).fold(0.0, f64::max))
            })
            .collect();
        World {
            nav,
            obstacles,
            circles,
            options,
        }
    }

    /// Clearance of a point: distance to the simplified boundary (negative outside it) and to
    /// the nearest obstacle hull (negative inside one).
    fn clearance(&self, p: Point) -> (f64, f64) {
        let nav = self.nav;
        let wall = nav.wall_distance(p) * if contains(&nav.walls, p) { 1.0 } else { -1.0 };
        let obst = nav
            .hulls
            .iter()
            .map(|hull| ring_distance(hull, p) * if inside_convex(p, hull) { -1.0 } else { 1.0 })
            .fold(f64::INFINITY, f64::min);
        (wall, obst)
    }

    /// A step from a point with clearance `c` is allowed when its end keeps at least GUARD
    /// from obstacles and from the boundary (or, near the boundary, does not get closer).
    /// Clearances change by at most the step length, so they are only recomputed when the
    /// walker's margin is used up. Returns the clearance at the end of an allowed step.
    fn guard_ok(&self, c: (f64, f64), to: Point, step: f64) -> Option<(f64, f64)> {
        if c.0 - step >= GUARD && c.1 - step >= GUARD {
            return Some((c.0 - step, c.1 - step));
        }
        let n = self.clearance(to);
        let wall_ok = n.0 >= GUARD || (n.0 > 0.0 && n.0 >= c.0);
        (wall_ok && n.1 >= GUARD && self.nav.scene.obstacle_at(to).is_none()).then_some(n)
    }

    /// The obstacles whose bounding circle is within `reach` of `pos`.
    fn near(&self, pos: Point, reach: f32) -> Vec<Cow<'_, Obstacle>> {
        self.circles
            .iter()
            .zip(&self.obstacles)
            .filter(|((c, r), _)| dist(*c, pos) < *r + reach as f64)
            .map(|(_, o)| Cow::Borrowed(o))
            .collect()
    }
}

/// Simulate one session. `spawns` must be sorted by time.
pub(crate) fn simulate(nav: &Nav, cfg: &SyntheticConfig, spawns: &[Spawn], rng: &mut ChaCha8Rng) -> Outcome {
    let h = cfg.sim_dt;
    let every = cfg.steps_per_sample() as u64;
    let world = World::new(nav, cfg);
    let mut out = Outcome::default();
    let mut active: Vec<Walker> = Vec::new();
    let mut next = 0;
    let last_spawn = spawns.last().map_or(0.0, |s| s.time);
    let max_steps = ((last_spawn + 3600.0) / h) as u64;
    let mut step: u64 = 0;
    while (next < spawns.len() || !active.is_empty()) && step < max_steps {
        let t = step as f64 * h;
        // Spawn in order; a walker waits while someone stands on its entry point.
        while next < spawns.len() && spawns[next].time <= t + 1e-9 {
            let start = spawns[next].route[0];
            if active.iter().any(|w| dist(w.pos, start) < 2.5 * cfg.radius) {
                break;
            }
            active.push(spawn(&world, cfg, &spawns[next], next, step, rng));
            next += 1;
        }
        record_and_leave(&mut active, &mut out, cfg, step, t, every);
        // New velocities from the state at the start of the step.
        let agents: Vec<Agent> = active
            .iter()
            .map(|w| Agent {
                position: to_vec2(w.pos),
                velocity: to_vec2(w.vel),
                radius: cfg.radius as f32,
                avoidance_responsibility: 1.0,
            })
            .collect();
        let moves: Vec<(Point, Point, (f64, f64))> = active
            .iter_mut()
            .enumerate()
            .map(|(k, w)| next_move(&world, cfg, w, &agents, k))
            .collect();
        for (w, (p, v, c)) in active.iter_mut().zip(moves) {
            w.pos = p;
            w.vel = v;
            w.clear = c;
            w.theta = ou_step(w.theta, cfg.heading.sigma, cfg.heading.tau, h, rng);
            w.pace = ou_step(w.pace, cfg.pace.sigma, cfg.pace.tau, h, rng);
        }
        step += 1;
    }
    out.stuck += active.len();
    out
}

/// The walker of spawn `idx` entering at step `step`: at the route's start, moving along its
/// first leg at `v0`, with heading and pace perturbations drawn from their stationary laws.
fn spawn(world: &World<'_>, cfg: &SyntheticConfig, sp: &Spawn, idx: usize, step: u64, rng: &mut ChaCha8Rng) -> Walker {
    let h = cfg.sim_dt;
    let start = sp.route[0];
    let mut cum = vec![0.0];
    for p in sp.route.windows(2) {
        cum.push(cum[cum.len() - 1] + dist(p[0], p[1]));
    }
    let len = cum[cum.len() - 1];
    let dir = unit(sub(sp.route[1], start)).unwrap_or([1.0, 0.0]);
    let (z1, z2): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
    let (theta, pace) = (cfg.heading.sigma * z1, cfg.pace.sigma * z2);
    Walker {
        idx,
        route: sp.route.clone(),
        cum,
        v0: sp.v0,
        pos: start,
        vel: [dir[0] * sp.v0, dir[1] * sp.v0],
        s: 0.0,
        theta,
        pace,
        born: step,
        clear: world.clearance(start),
        deadline: step + ((2.5 * len / sp.v0 + 30.0) / h) as u64,
        times: vec![],
        pts: vec![],
    }
}

/// Record the positions due at step `step` (time `t`, every `every` steps from each walker's
/// spawn); walkers at their goal leave into `out.tracks`, walkers past their deadline are
/// dropped and counted as stuck.
fn record_and_leave(active: &mut Vec<Walker>, out: &mut Outcome, cfg: &SyntheticConfig, step: u64, t: f64, every: u64) {
    let mut i = 0;
    while i < active.len() {
        let w = &mut active[i];
        if (step - w.born) % every == 0 {
            w.times.push(t);
            w.pts.push(w.pos);
            if w.pts.len() >= 2 && dist(w.pos, w.goal()) <= 0.5 * w.v0 * cfg.dt + 0.05 {
                let w = active.remove(i);
                out.tracks.push((w.idx, w.times, w.pts));
                continue;
            }
        }
        if step >= w.deadline {
            active.remove(i);
            out.stuck += 1;
            continue;
        }
        i += 1;
    }
}

/// Walker `w`'s (the `k`-th of `agents`) move over the step: the end position, the velocity
/// and the clearance there (steps 1-5 of the module documentation).
fn next_move(
    world: &World<'_>,
    cfg: &SyntheticConfig,
    w: &mut Walker,
    agents: &[Agent],
    k: usize,
) -> (Point, Point, (f64, f64)) {
    let h = cfg.sim_dt;
    w.update_progress();
    let goal = w.goal();
    let to_goal = dist(w.pos, goal);
    let speed = w.v0 * (1.0 + w.pace).max(0.3);
    let v_d = if to_goal <= LOOKAHEAD || w.s + LOOKAHEAD >= w.length() {
        // Final approach: straight to the goal, arriving without overshoot.
        let d = unit(sub(goal, w.pos)).unwrap_or([0.0, 0.0]);
        let sp = speed.min(to_goal / h);
        let d = rotate(d, w.theta * (to_goal / LOOKAHEAD).min(1.0));
        [d[0] * sp, d[1] * sp]
    } else {
        let carrot = w.point_at(w.s + LOOKAHEAD);
        let d = rotate(unit(sub(carrot, w.pos)).unwrap_or([0.0, 0.0]), w.theta);
        [d[0] * speed, d[1] * speed]
    };
    let a = (h / RELAX).min(1.0);
    let v_p = [w.vel[0] + (v_d[0] - w.vel[0]) * a, w.vel[1] + (v_d[1] - w.vel[1]) * a];
    let me = &agents[k];
    let reach = (1.4 * speed * world.options.obstacle_time_horizon as f64 + cfg.radius + 1.0) as f32;
    let near = world.near(w.pos, reach);
    let neighbours: Vec<Cow<'_, Agent>> = agents
        .iter()
        .enumerate()
        .filter(|&(j, o)| {
            let d = o.position.distance(me.position);
            // Coincident agents would make ORCA pick a random direction: skip them.
            j != k && d < NEIGHBOUR_DIST as f32 && d > 1e-4
        })
        .map(|(_, o)| Cow::Borrowed(o))
        .collect();
    let v = me.compute_avoiding_velocity(
        &neighbours,
        &near,
        to_vec2(v_p),
        (1.4 * speed) as f32,
        h as f32,
        &world.options,
    );
    let v = [v.x as f64, v.y as f64];
    let v = if v[0].is_finite() && v[1].is_finite() { v } else { v_p };
    let step_to = |v: Point| [w.pos[0] + v[0] * h, w.pos[1] + v[1] * h];
    let speed_of = |v: Point| v[0].hypot(v[1]) * h;
    if let Some(c) = world.guard_ok(w.clear, step_to(v), speed_of(v)) {
        (step_to(v), v, c)
    } else if let Some(c) = world.guard_ok(w.clear, step_to(v_p), speed_of(v_p)) {
        (step_to(v_p), v_p, c)
    } else {
        (w.pos, [0.0, 0.0], w.clear)
    }
}
