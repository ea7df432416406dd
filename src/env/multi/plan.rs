//! The team reference policy: one receding-horizon planner per robot on the joint heatcube,
//! with sequential allocation (docs/DESIGN.md, "Several robots").
//!
//! With `H_j[t, x]` target j's heatcube ([`fast::for_belief`], times `t_now + 1 .. T - 1`)
//! and robots planned in index order, robot k plans (the single planner, nodes above
//! `threshold` of the cube's maximum) on the gain left by the robots before it:
//!
//! `R_k[t, x] = sum_j H_j[t, x] prod_{i < k} prod_{n in plan_i} (1 - P_j(x_n, t_n))`
//!
//! where `P_j(x, t) = sum_c w_c gamma_c(x, t)` is the predictive probability (eq. 10 summed
//! over target j's mixture) that a measurement at `(x, t)` detects target j: a target that an
//! earlier robot's plan is likely to detect is worth correspondingly less to the later robots.
//! Robot k's nodes are the cells above `threshold * max(max R_k, f * max R_0)`: a later robot
//! senses only where at least the share `f` of the team's best gain is left.
//! Uncoordinated planning (the independent baseline) gives every robot `R_k = sum_j H_j`.
//!
//! [`plan_team_keep`] is the allocation that keeps every target: the targets' cubes of the
//! gain before its cost, `G_j`, are weighted by `u_j` (`unseen` for a target with no detection
//! since t = 0, 1 otherwise), the cost `c` of the gain is paid once per measurement (a
//! sensing robot measures every target), and each robot plans on the part of the cube it can
//! reach in time:
//!
//! `R_k[t, x] = net(sum_j u_j G_j[t, x] prod_{i before k} prod_{n in plan_i} (1 - P_j(x_n, t_n)))`
//! on the cells with `|x - p_k| <= v (t - t_now)`, 0 elsewhere,
//!
//! with `net(v) = max(0, v - c)` for the trajectory gain (the identity for the others). The
//! robots are allocated greedily: the next robot planned is the one whose reachable residual
//! has the largest maximum (ties to the lower index), and its nodes are the reachable cells
//! above `threshold * max(max R_k, f * max R_first)`.

use nalgebra::Vector2;

use super::MultiEnv;
use crate::belief::Belief;
use crate::env::{EnvError, PlanConfig};
use crate::gain::{fast, gamma, GainKind, MetricWeight, MixtureView, TrajectoryGain};
use crate::planner::{nodes_from_values, Motion, Node, RobotState};
use crate::rng::{step_rng, Stream};
use crate::scene::Point;

/// Default share `f` of the joint cube's maximum below which a later robot's residual cube has
/// no nodes (module docs; chosen on the ATC training split, docs/RESULTS.md "Several robots").
pub const LATER_ROBOT_FLOOR: f64 = 0.1;

/// Default floor `f` of [`plan_team_keep`]: 0, every robot's nodes relative to its own
/// reachable maximum (chosen on the ATC training splits, docs/RESULTS.md "Several robots").
pub const KEEP_FLOOR: f64 = 0.0;

/// Default weight `u` of a target not detected since t = 0 in [`plan_team_keep`] (chosen on
/// the ATC training split, docs/RESULTS.md "Several robots").
pub const UNSEEN_WEIGHT: f64 = 4.0;

/// `P(x, t) = sum_c w_c gamma_c(x, t)`: the probability that a measurement at `x`, time `t`,
/// detects the target of `belief`.
pub fn detection_probability(belief: &Belief, x: Point, t: usize) -> f64 {
    let sensor = belief.model().sensor();
    let x = Vector2::new(x[0], x[1]);
    (0..MixtureView::n_components(belief))
        .map(|c| {
            let w = MixtureView::weight(belief, c);
            if w <= 0.0 {
                return 0.0;
            }
            let (mu, s) = MixtureView::marginal(belief, c, t);
            w * gamma(sensor, x, mu, &s)
        })
        .sum::<f64>()
        .clamp(0.0, 1.0)
}

/// The next node of every robot (None: nothing reachable, or t = T - 1): sequential
/// allocation with the floor `floor` (`f` in `[0, 1]`, see the module docs) when
/// `coordinated`, every robot on the summed cube otherwise.
pub fn plan_team(
    env: &MultiEnv<Belief>,
    cfg: &PlanConfig,
    coordinated: bool,
    floor: f64,
) -> Result<Vec<Option<Node>>, EnvError> {
    if !(0.0..=1.0).contains(&floor) {
        return Err(EnvError::InvalidConfig {
            field: "floor",
            value: floor.to_string(),
            reason: "must be in [0, 1]".into(),
        });
    }
    let t = env.t();
    let base = &env.shared().base;
    let robots = env.robots()?;
    let n_targets = env.n_targets();
    if t + 1 >= base.t_len() {
        return Ok(vec![None; robots.len()]);
    }
    let perr = |e: crate::planner::PlannerError| EnvError::Planner {
        t,
        reason: e.to_string(),
    };
    let motion = Motion::new(base.config.robot_speed, 1.0).map_err(perr)?;
    let beliefs: Vec<&Belief> = (0..n_targets)
        .map(|j| env.target_belief(j).map(|tr| tr.belief()))
        .collect::<Option<_>>()
        .ok_or(EnvError::NotReset)?;
    let cubes: Vec<_> = beliefs.iter().map(|b| fast::for_belief(b, cfg.gain, t)).collect();
    let (t_first, n_times, points) = (cubes[0].t_first, cubes[0].n_times, &cubes[0].points);
    let mut keep = vec![1.0; n_targets];
    let mut values = vec![0.0; cubes[0].values.len()];
    let mut out = Vec::with_capacity(robots.len());
    let mut joint_max = None;
    for &pos in robots {
        values.fill(0.0);
        for (cube, &k) in cubes.iter().zip(&keep) {
            for (v, &h) in values.iter_mut().zip(&cube.values) {
                *v += k * h;
            }
        }
        let max = values.iter().copied().fold(0.0, f64::max);
        let joint = *joint_max.get_or_insert(max);
        // Nodes are the cells worth `threshold` of max(R_k max, FLOOR x the joint maximum): a
        // later robot only senses where enough of the team's best gain is left.
        let cut = max.max(floor * joint);
        let threshold = if max > 0.0 { cfg.threshold * cut / max } else { 1.0 };
        if threshold > 1.0 {
            out.push(None);
            continue;
        }
        let nodes = nodes_from_values(&values, n_times, points, t_first, threshold).map_err(perr)?;
        if nodes.is_empty() {
            out.push(None);
            continue;
        }
        let mut rng = step_rng(cfg.seed, t, Stream::Planner);
        let plan = cfg
            .planner
            .plan(RobotState { pos, t }, &nodes, &motion, &mut rng)
            .map_err(perr)?;
        if coordinated {
            if let Some(p) = &plan {
                for n in &p.path {
                    for (k, b) in keep.iter_mut().zip(&beliefs) {
                        *k *= 1.0 - detection_probability(b, n.pos, n.t);
                    }
                }
            }
        }
        out.push(plan.map(|p| p.first));
    }
    Ok(out)
}

/// The kind of `kind` without its cost per measurement (the trajectory gain's `c` = 0; the
/// other kinds have none) and that cost.
fn gross_kind(kind: GainKind) -> Result<(GainKind, f64), EnvError> {
    match kind {
        GainKind::Trajectory(p) => {
            let zero = MetricWeight::new(0.0).map_err(|e| EnvError::InvalidConfig {
                field: "gain",
                value: kind.to_string(),
                reason: e.to_string(),
            })?;
            Ok((GainKind::Trajectory(TrajectoryGain { cost: zero, ..p }), p.cost.get()))
        }
        k => Ok((k, 0.0)),
    }
}

/// Whether target `j` has been detected after t = 0.
fn seen_since_start(env: &MultiEnv<Belief>, j: usize) -> bool {
    env.measurements(j).iter().any(|m| m.t > 0 && m.z.is_some())
}

/// The next node of every robot (None: nothing worth sensing is reachable, or t = T - 1) by
/// the allocation that keeps every target (module docs): targets unseen since t = 0 weighted
/// `unseen` (`>= 1`), the gain's cost paid once per measurement, each robot on the residual it
/// can reach in time, robots allocated greedily, later robots' nodes above `keep_floor` (`f`
/// in `[0, 1]`) of the first robot's maximum. Without `coordinated` no plan discounts another's
/// targets (every `prod (1 - P_j)` is 1): each robot plans on the whole weighted cube it can
/// reach, the independent counterpart of the same valuation.
pub fn plan_team_keep(
    env: &MultiEnv<Belief>,
    cfg: &PlanConfig,
    keep_floor: f64,
    unseen: f64,
    coordinated: bool,
) -> Result<Vec<Option<Node>>, EnvError> {
    if !(0.0..=1.0).contains(&keep_floor) {
        return Err(EnvError::InvalidConfig {
            field: "keep_floor",
            value: keep_floor.to_string(),
            reason: "must be in [0, 1]".into(),
        });
    }
    if !(unseen.is_finite() && unseen >= 1.0) {
        return Err(EnvError::InvalidConfig {
            field: "unseen",
            value: unseen.to_string(),
            reason: "must be finite and >= 1".into(),
        });
    }
    let t = env.t();
    let base = &env.shared().base;
    let robots = env.robots()?;
    let n_targets = env.n_targets();
    if t + 1 >= base.t_len() {
        return Ok(vec![None; robots.len()]);
    }
    let perr = |e: crate::planner::PlannerError| EnvError::Planner {
        t,
        reason: e.to_string(),
    };
    let motion = Motion::new(base.config.robot_speed, 1.0).map_err(perr)?;
    let beliefs: Vec<&Belief> = (0..n_targets)
        .map(|j| env.target_belief(j).map(|tr| tr.belief()))
        .collect::<Option<_>>()
        .ok_or(EnvError::NotReset)?;
    let (gross, cost) = gross_kind(cfg.gain)?;
    let weight: Vec<f64> = (0..n_targets)
        .map(|j| if seen_since_start(env, j) { 1.0 } else { unseen })
        .collect();
    let cubes: Vec<_> = beliefs.iter().map(|b| fast::for_belief(b, gross, t)).collect();
    let (t_first, n_times, points) = (cubes[0].t_first, cubes[0].n_times, &cubes[0].points);
    let n_cells = points.len().max(1);
    let mut keep = vec![1.0; n_targets];
    let mut summed = vec![0.0; cubes[0].values.len()];
    let mut out = vec![None; robots.len()];
    let mut left: Vec<usize> = (0..robots.len()).collect();
    let mut first_max = None;
    // The residual of robot `k`: the weighted, kept sum net of the cost, on its reachable cells.
    let residual = |k: usize, summed: &[f64], values: &mut Vec<f64>| -> f64 {
        values.clear();
        values.extend(summed.iter().enumerate().map(|(i, &v)| {
            let (row, cell) = (i / n_cells, i % n_cells);
            if motion.can_reach(robots[k], t, points[cell], t_first + row) {
                (v - cost).max(0.0)
            } else {
                0.0
            }
        }));
        values.iter().copied().fold(0.0, f64::max)
    };
    let mut values = Vec::with_capacity(summed.len());
    let mut best_values = Vec::with_capacity(summed.len());
    while !left.is_empty() {
        summed.fill(0.0);
        for ((cube, &k), &u) in cubes.iter().zip(&keep).zip(&weight) {
            for (v, &h) in summed.iter_mut().zip(&cube.values) {
                *v += u * k * h;
            }
        }
        let mut best: Option<(usize, f64)> = None;
        for (pos, &k) in left.iter().enumerate() {
            let max = residual(k, &summed, &mut values);
            if best.map_or(true, |(_, m)| max > m) {
                best = Some((pos, max));
                std::mem::swap(&mut values, &mut best_values);
            }
        }
        let Some((pos, max)) = best else { break };
        let k = left.remove(pos);
        let first = *first_max.get_or_insert(max);
        let cut = max.max(keep_floor * first);
        if max <= 0.0 || cfg.threshold * cut > max {
            continue;
        }
        let threshold = cfg.threshold * cut / max;
        let nodes = nodes_from_values(&best_values, n_times, points, t_first, threshold).map_err(perr)?;
        if nodes.is_empty() {
            continue;
        }
        let mut rng = step_rng(cfg.seed, t, Stream::Planner);
        let plan = cfg
            .planner
            .plan(RobotState { pos: robots[k], t }, &nodes, &motion, &mut rng)
            .map_err(perr)?;
        if let (true, Some(p)) = (coordinated, &plan) {
            for n in &p.path {
                for (kp, b) in keep.iter_mut().zip(&beliefs) {
                    *kp *= 1.0 - detection_probability(b, n.pos, n.t);
                }
            }
        }
        out[k] = plan.map(|p| p.first);
    }
    Ok(out)
}
