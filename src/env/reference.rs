//! The paper's experiment protocol run directly on the belief (docs/DESIGN.md sections 9.4 and 10.3), as the
//! reference that a policy acting through the env must reproduce.
//!
//! From the robot's state: build the heatcube of the remaining times from the belief
//! ([`crate::gain::fast::for_belief`]), threshold it to OPTW nodes, plan, travel in a
//! straight line to the plan's first node ([`crate::planner::travel()`]), measure there at its
//! time, update the belief and plan again, until no node is reachable or t = T - 1. The loop is
//! the experiment runner's ([`crate::experiment::run_protocol`]); this module gives it the
//! env's state and settings. The measurement at `(seed, t)` is
//! [`crate::belief::simulate_measurement`], the planner's generator at time t is
//! `step_rng(plan_seed, t, Stream::Planner)`.

use crate::belief::Belief;
use crate::experiment::{replan, run_protocol, EpisodeSeeds, ExperimentConfig};
use crate::gain::GainKind;
use crate::planner::{MctsConfig, Motion, Node, Planner, RobotState};
use crate::scene::Point;

use super::{episode_metrics, EnvError, EnvShared, EpisodeMetrics};
use crate::belief::Measurement;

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
    /// `gain` (`"homotopic"`/`"metric"`), `planner` (`"mcts"` tuned, `"mcts-paper"` or `"exact"`,
    /// see [`Planner::from_name`]), MCTS iterations.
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
/// reachable (or t = T - 1): [`crate::experiment::replan`] with the env's straight-line motion.
pub fn plan_next(
    belief: &Belief,
    robot: Point,
    t: usize,
    speed: f64,
    cfg: &PlanConfig,
) -> Result<Option<Node>, EnvError> {
    let perr = |e: crate::planner::PlannerError| EnvError::Planner {
        t,
        reason: e.to_string(),
    };
    let motion = Motion::new(speed, 1.0).map_err(perr)?;
    let r = replan(
        belief,
        RobotState { pos: robot, t },
        cfg.gain,
        cfg.threshold,
        &cfg.planner,
        &motion,
        cfg.seed,
    )
    .map_err(perr)?;
    Ok(r.plan.map(|p| p.first))
}

/// One reference episode: its measurements and metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceEpisode {
    /// Measurements in time order (t = 0 first).
    pub measurements: Vec<Measurement>,
    /// The nodes visited, in order.
    pub nodes: Vec<Node>,
    /// Metrics at the end (docs/DESIGN.md section 12).
    pub metrics: EpisodeMetrics,
}

/// Run the protocol on trajectory `trajectory` of the split with measurement seed `seed`: the
/// experiment runner's loop ([`run_protocol`]) from the env's prior, with the env's start
/// (`y_0 + start_offset`, clamped to the workspace), sensor and robot speed, and the env's
/// metrics.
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
    let off = shared.config.start_offset;
    let start = shared.workspace.clamp([truth[0][0] + off[0], truth[0][1] + off[1]]);
    let motion = Motion::new(shared.config.robot_speed, 1.0).map_err(|e| EnvError::Planner {
        t: 0,
        reason: e.to_string(),
    })?;
    let protocol = ExperimentConfig {
        gain: cfg.gain,
        planner: cfg.planner,
        threshold: cfg.threshold,
        motion,
        ..ExperimentConfig::default()
    };
    let seeds = EpisodeSeeds {
        measurement: seed,
        planner: cfg.seed,
    };
    let run = run_protocol(
        shared.prior.clone(),
        &shared.config.sensor,
        truth,
        start,
        &protocol,
        seeds,
    )?;
    let measurements: Vec<Measurement> = run.measurements.iter().map(|m| m.measurement).collect();
    let metrics = episode_metrics(shared, &run.belief, trajectory, &measurements);
    Ok(ReferenceEpisode {
        measurements,
        nodes: run.replans.iter().map(|r| r.target).collect(),
        metrics,
    })
}
