//! The paper's experiment protocol run directly on the belief (SPEC section 6), as the
//! reference that a policy acting through the env must reproduce.
//!
//! From the robot's state: build the heatcube of the remaining times from the belief
//! ([`crate::gain::heatcube::for_belief`]), threshold it to OPTW nodes, plan, travel in a
//! straight line to the plan's first node ([`crate::planner::travel()`]), measure there at its
//! time, update the belief and plan again, until no node is reachable or t = T - 1. The
//! measurement at `(seed, t)` is [`super::simulate_measurement`], the planner's generator at
//! time t is `step_rng(plan_seed, t, Stream::Planner)`.

use crate::belief::Belief;
use crate::gain::heatcube::for_belief;
use crate::gain::GainKind;
use crate::planner::{travel, MctsConfig, Motion, Node, Planner, RobotState};
use crate::rng::{step_rng, Stream};
use crate::scene::Point;

use super::single::episode_metrics;
use super::{simulate_measurement, EnvError, EnvShared, EpisodeMetrics, Measurement};

/// How the reference policy plans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanConfig {
    /// Gain of the heatcube.
    pub gain: GainKind,
    /// The planner.
    pub planner: Planner,
    /// Node threshold, relative to the cube's maximum.
    pub threshold: f64,
    /// Seed of the planner's per-time generators.
    pub seed: u64,
}

impl PlanConfig {
    /// `gain` (`"homotopic"`/`"metric"`), `planner` (`"mcts"`/`"exact"`), MCTS iterations.
    pub fn new(gain: &str, planner: &str, iterations: usize, threshold: f64, seed: u64) -> Result<Self, EnvError> {
        let bad = |field: &'static str, value: String, reason: String| EnvError::InvalidConfig { field, value, reason };
        let gain: GainKind = gain
            .parse()
            .map_err(|e: crate::gain::GainError| bad("gain", gain.to_string(), e.to_string()))?;
        let planner =
            match Planner::from_name(planner).map_err(|e| bad("planner", planner.to_string(), e.to_string()))? {
                Planner::Mcts(cfg) => {
                    if iterations == 0 {
                        return Err(bad("iterations", "0".into(), "must be >= 1".into()));
                    }
                    Planner::Mcts(MctsConfig { iterations, ..cfg })
                }
                p => p,
            };
        if !(threshold > 0.0 && threshold <= 1.0) {
            return Err(bad("threshold", threshold.to_string(), "must be in (0, 1]".into()));
        }
        Ok(PlanConfig {
            gain,
            planner,
            threshold,
            seed,
        })
    }
}

/// The next node to visit from `(robot, t)` under `belief`, or `None` when no node is
/// reachable (or t = T - 1).
pub fn plan_next(
    belief: &Belief,
    robot: Point,
    t: usize,
    speed: f64,
    cfg: &PlanConfig,
) -> Result<Option<Node>, EnvError> {
    let t_len = belief.model().t_len();
    if t + 1 >= t_len {
        return Ok(None);
    }
    let perr = |e: crate::planner::PlannerError| EnvError::Planner {
        t,
        reason: e.to_string(),
    };
    let cube = for_belief(belief, cfg.gain, t);
    if cube.max() <= 0.0 {
        return Ok(None);
    }
    let nodes = cube.nodes(cfg.threshold).map_err(perr)?;
    let motion = Motion::new(speed, 1.0).map_err(perr)?;
    let mut rng = step_rng(cfg.seed, t, Stream::Planner);
    let plan = cfg
        .planner
        .plan(RobotState { pos: robot, t }, &nodes, &motion, &mut rng)
        .map_err(perr)?;
    Ok(plan.map(|p| p.first))
}

/// One reference episode: its measurements and metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceEpisode {
    /// Measurements in time order (t = 0 first).
    pub measurements: Vec<Measurement>,
    /// The nodes visited, in order.
    pub nodes: Vec<Node>,
    /// Metrics at the end (SPEC section 8).
    pub metrics: EpisodeMetrics,
}

/// Run the protocol on trajectory `trajectory` of the split with measurement seed `seed`.
pub fn run_reference(
    shared: &EnvShared<Belief>,
    seed: u64,
    trajectory: usize,
    cfg: &PlanConfig,
) -> Result<ReferenceEpisode, EnvError> {
    let n = shared.data.len();
    if trajectory >= n {
        return Err(EnvError::TrajectoryOutOfRange {
            index: trajectory,
            len: n,
        });
    }
    let truth = &shared.data.trajectories[trajectory];
    let speed = shared.config.robot_speed;
    let off = shared.config.start_offset;
    let mut robot = shared.workspace.clamp([truth[0][0] + off[0], truth[0][1] + off[1]]);
    let mut t = 0;
    let mut belief = shared.prior.clone();
    let mut measurements = Vec::new();
    let mut nodes = Vec::new();
    let sensor = &shared.config.sensor;
    let mut measure = |belief: &mut Belief, robot: Point, t: usize| -> Result<(), EnvError> {
        let z = simulate_measurement(sensor, seed, t, robot, truth[t]);
        belief.update(robot, t, z).map_err(|e| EnvError::Belief {
            t,
            reason: e.to_string(),
        })?;
        measurements.push(Measurement { t, robot, z });
        Ok(())
    };
    measure(&mut belief, robot, t)?;
    while let Some(node) = plan_next(&belief, robot, t, speed, cfg)? {
        let motion = Motion::new(speed, 1.0).map_err(|e| EnvError::Planner {
            t,
            reason: e.to_string(),
        })?;
        let path = travel(RobotState { pos: robot, t }, &node, &motion).map_err(|e| EnvError::Planner {
            t,
            reason: e.to_string(),
        })?;
        robot = path.last().copied().unwrap_or(node.pos);
        t = node.t;
        nodes.push(node);
        measure(&mut belief, robot, t)?;
    }
    let metrics = episode_metrics(shared, &belief, trajectory, &measurements);
    Ok(ReferenceEpisode {
        measurements,
        nodes,
        metrics,
    })
}
