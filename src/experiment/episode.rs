//! One tracking episode: the paper's protocol on one test trajectory.
//!
//! 1. The robot starts at `y_0 + start_offset` and measures at `t = 0`.
//! 2. From the current belief, the heatcube of expected gain over the sensing grid for the
//!    times `t + 1 .. T - 1` ([`crate::gain::fast::for_belief`]) is thresholded into OPTW
//!    nodes; the planner plans from the robot's state.
//! 3. The robot travels to the plan's first node (straight line at full speed, then waits;
//!    [`crate::planner::travel()`]), measures at the node's time, and the belief is updated.
//! 4. Back to 2, until no node is above the threshold, none is reachable, or `t = T - 1`.
//!
//! Randomness is stateless per step ([`crate::rng::step_rng`]) from the episode seed: the
//! measurement at time `t` draws from `step_rng(seed, t, Stream::Measurement)` through
//! [`SensorParams::simulate`] (detection with probability `A exp(-d^2 / (2 r^2))` from the
//! true position, noise `R(d)`), and the planner at a replanning at time `t` draws from
//! `step_rng(seed, t, Stream::Planner)`. Whoever drives the same protocol step by step gets the
//! same measurements.

use std::sync::Arc;
use std::time::Instant;

use crate::belief::{
    ground_truth_belief_with_marginals, simulate_measurement, Belief, HomotopicModel, Measurement, SensorParams,
};
use crate::eval;
use crate::gain::homotopic::kl_divergence;
use crate::gain::{fast, GainKind};
use crate::planner::{travel, Motion, Node, Plan, Planner, PlannerError, RobotState};
use crate::rng::{step_rng, Stream};
use crate::{Point, Word};

use super::{ExperimentConfig, ExperimentError};

/// One sensing action and the belief after it.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementRecord {
    /// The sensing action.
    pub measurement: Measurement,
    /// Posterior class probabilities `sum_{c in h} w_c` after the update.
    pub class_belief: Vec<f64>,
    /// Posterior component weights after the update.
    pub weights: Vec<f64>,
    /// Partial signature of the detections after the update.
    pub rho: Word,
    /// Whether `rho` was out of distribution (no class compatible).
    pub ood: bool,
    /// The realised homotopic reward `KL(b_new || b_old)` of the homotopic belief
    /// `p(h | rho)` (0 when `rho` did not change; infinite if the new belief has mass where the
    /// old had none).
    pub kl_reward: f64,
}

/// One replanning.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanRecord {
    /// Robot time when planning.
    pub t: usize,
    /// Robot position when planning.
    pub robot: Point,
    /// Number of OPTW nodes above the threshold.
    pub n_nodes: usize,
    /// Maximum of the heatcube (the nodes' values are normalised by it).
    pub cube_max: f64,
    /// The node executed next.
    pub target: Node,
    /// Return of the acting planner's path (sum of normalised node values).
    pub value: f64,
    /// Nodes on the acting planner's path.
    pub path_len: usize,
    /// Returns of the planners of [`ExperimentConfig::compare`] on the same nodes, in order.
    pub compared: Vec<f64>,
    /// Seconds spent building the heatcube and its nodes.
    pub heatcube_seconds: f64,
    /// Seconds spent by the acting planner.
    pub plan_seconds: f64,
}

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The robot reached `t = T - 1`.
    End,
    /// The heatcube had no positive value (nothing left to learn).
    NoNode,
    /// No node above the threshold was reachable.
    Unreachable,
    /// [`ExperimentConfig::max_replans`] was reached.
    MaxReplans,
}

impl StopReason {
    /// `"end"`, `"no_node"`, `"unreachable"` or `"max_replans"`.
    pub fn name(&self) -> &'static str {
        match self {
            StopReason::End => "end",
            StopReason::NoNode => "no_node",
            StopReason::Unreachable => "unreachable",
            StopReason::MaxReplans => "max_replans",
        }
    }
}

/// The outcome and metrics of one episode (paper section VI, docs/DESIGN.md section 12).
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeResult {
    /// The episode seed.
    pub seed: u64,
    /// At least one detection after the initial measurement.
    pub success: bool,
    /// Sensing actions, the initial one at `t = 0` included.
    pub n_measurements: usize,
    /// Detections among them.
    pub n_detections: usize,
    /// Replannings (planner calls that produced a plan).
    pub n_replans: usize,
    /// Why the episode ended.
    pub stop: StopReason,
    /// Every measurement in time order.
    pub measurements: Vec<MeasurementRecord>,
    /// Every replanning in time order.
    pub replans: Vec<ReplanRecord>,
    /// Robot position at every time from 0 to the last measurement.
    pub robot_path: Vec<Point>,
    /// The final MAP component `c* = argmax_c w_c`.
    pub map_component: usize,
    /// `DE(t) = |y_t - mu_{c*, t}|` of the final posterior, for every `t`.
    pub de: Vec<f64>,
    /// `ADE`, the mean of `de`.
    pub ade: f64,
    /// Reduced signature of the test trajectory.
    pub true_signature: Word,
    /// Class word of the final MAP component.
    pub map_signature: Word,
    /// Class word of the ground-truth mixture's heaviest component (empty without ground truth).
    pub truth_map_signature: Option<Word>,
    /// Weight KLD (eq. 15) between the ground-truth weights and the weights after each
    /// measurement (empty without ground truth).
    pub weight_kld: Vec<f64>,
    /// Hershey-Olsen variational divergence (eq. 16) of the ground truth from the final
    /// posterior, per-time marginals averaged over `t` (NaN without ground truth).
    pub variational_divergence: f64,
    /// Coverage of the nominal 95 % posterior-predictive regions after each measurement
    /// ([`super::calibration`]; no pairs without [`ExperimentConfig::calibration`]).
    pub coverage: super::Coverage,
    /// Prior predictive log-likelihood of the test trajectory, nats (NaN without
    /// [`ExperimentConfig::calibration`]); per 2-D point it is this divided by `T`.
    pub prior_loglik: f64,
    /// Seconds of the episode (measurements, belief updates, heatcubes, planning, travel; the
    /// planners of [`ExperimentConfig::compare`] excluded).
    pub wall_time: f64,
    /// Seconds of the evaluation (ground truth and metrics), not included in `wall_time`.
    pub eval_time: f64,
}

impl EpisodeResult {
    /// The result with its timing fields zeroed (for comparing runs).
    pub fn without_timing(&self) -> EpisodeResult {
        let mut r = self.clone();
        r.wall_time = 0.0;
        r.eval_time = 0.0;
        for p in &mut r.replans {
            p.heatcube_seconds = 0.0;
            p.plan_seconds = 0.0;
        }
        r
    }
}

fn check_truth(model: &HomotopicModel, truth: &[Point], index: usize) -> Result<(), ExperimentError> {
    if truth.len() != model.t_len() {
        return Err(ExperimentError::Trajectory {
            index,
            reason: format!("{} points, the model has T = {}", truth.len(), model.t_len()),
        });
    }
    if let Some((t, p)) = truth
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(ExperimentError::Trajectory {
            index,
            reason: format!("point {t} is not finite: {p:?}"),
        });
    }
    Ok(())
}

/// `model` with the sensor of `cfg` (shared as is when there is no override).
pub(crate) fn prepare_model(
    model: &Arc<HomotopicModel>,
    sensor: Option<SensorParams>,
) -> Result<Arc<HomotopicModel>, ExperimentError> {
    match sensor {
        Some(s) if s != *model.sensor() => {
            let mut m = (**model).clone();
            m.set_sensor(s)?;
            Ok(Arc::new(m))
        }
        _ => Ok(Arc::clone(model)),
    }
}

/// Run one episode on the test trajectory `truth` (length `T` of the model) with episode seed
/// `cfg.seed` (see the module documentation for the protocol and the random streams).
pub fn run_episode(
    model: &Arc<HomotopicModel>,
    truth: &[Point],
    cfg: &ExperimentConfig,
) -> Result<EpisodeResult, ExperimentError> {
    cfg.validate()?;
    let model = prepare_model(model, cfg.sensor)?;
    check_truth(&model, truth, 0)?;
    let ll = super::calibration::prior_logliks(&model, &[truth.to_vec()], &[0], cfg)?[0];
    run_prepared(&model, truth, cfg, cfg.seed, 0, ll)
}

fn measure(
    belief: &mut Belief,
    sensor: &SensorParams,
    truth: &[Point],
    robot: Point,
    t: usize,
    seed: u64,
) -> Result<MeasurementRecord, ExperimentError> {
    let z = simulate_measurement(sensor, seed, t, robot, truth[t]);
    let before = belief.homotopic_belief().to_vec();
    let info = belief
        .update(robot, t, z)
        .map_err(|source| ExperimentError::Belief { t, source })?;
    let kl_reward = if info.rho_changed {
        kl_divergence(belief.homotopic_belief(), &before)
    } else {
        0.0
    };
    Ok(MeasurementRecord {
        measurement: Measurement { t, robot, z },
        class_belief: belief.class_belief(),
        weights: belief.weights().to_vec(),
        rho: info.rho,
        ood: info.ood,
        kl_reward,
    })
}

/// One replanning (steps 2 and 3 of the protocol) from the robot's state: the heatcube of
/// `gain` for the times after `robot.t`, its OPTW nodes above `threshold` of the maximum, and
/// the planner's plan, drawn from `step_rng(plan_seed, robot.t, Stream::Planner)`.
#[derive(Debug, Clone)]
pub struct Replanning {
    /// The OPTW nodes (empty when the cube has no positive value or `robot.t = T - 1`).
    pub nodes: Vec<Node>,
    /// Maximum of the heatcube (0 when there are no times left).
    pub cube_max: f64,
    /// The plan, or `None` when no node is reachable (or there are none).
    pub plan: Option<Plan>,
    /// Seconds spent building the heatcube and its nodes.
    pub heatcube_seconds: f64,
    /// Seconds spent by the planner.
    pub plan_seconds: f64,
}

/// Plan from `robot` under `belief` (see [`Replanning`]). The env's reference policy and the
/// experiment runner both replan through this function.
pub fn replan(
    belief: &Belief,
    robot: RobotState,
    gain: GainKind,
    threshold: f64,
    planner: &Planner,
    motion: &Motion,
    plan_seed: u64,
) -> Result<Replanning, PlannerError> {
    let none = Replanning {
        nodes: Vec::new(),
        cube_max: 0.0,
        plan: None,
        heatcube_seconds: 0.0,
        plan_seconds: 0.0,
    };
    if robot.t + 1 >= belief.model().t_len() {
        return Ok(none);
    }
    let t0 = Instant::now();
    let cube = fast::for_belief(belief, gain, robot.t);
    let nodes = crate::planner::nodes_of(&cube, threshold)?;
    let heatcube_seconds = t0.elapsed().as_secs_f64();
    if nodes.is_empty() {
        return Ok(Replanning {
            cube_max: cube.max(),
            heatcube_seconds,
            ..none
        });
    }
    let t1 = Instant::now();
    let mut rng = step_rng(plan_seed, robot.t, Stream::Planner);
    let plan = planner.plan(robot, &nodes, motion, &mut rng)?;
    Ok(Replanning {
        nodes,
        cube_max: cube.max(),
        plan,
        heatcube_seconds,
        plan_seconds: t1.elapsed().as_secs_f64(),
    })
}

/// The random streams of one episode: measurements from `step_rng(measurement, t,
/// Stream::Measurement)`, plans from `step_rng(planner, t, Stream::Planner)`. The experiment
/// runner uses its episode seed for both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeSeeds {
    /// Seed of the simulated measurements.
    pub measurement: u64,
    /// Seed of the planner.
    pub planner: u64,
}

/// What the protocol loop produced, before the metrics.
#[derive(Debug, Clone)]
pub struct ProtocolRun {
    /// The belief after the last measurement.
    pub belief: Belief,
    /// Every measurement in time order.
    pub measurements: Vec<MeasurementRecord>,
    /// Every replanning in time order.
    pub replans: Vec<ReplanRecord>,
    /// Robot position at every time from 0 to the last measurement.
    pub robot_path: Vec<Point>,
    /// Why the episode ended.
    pub stop: StopReason,
    /// Seconds spent by the planners of [`ExperimentConfig::compare`].
    pub compare_seconds: f64,
}

/// The protocol loop (steps 1-4 of the module documentation) from the prior `belief`, with the
/// robot starting at `start`, measurements simulated with `sensor` along `truth` (length `T`
/// of the belief's model), and the heatcube, threshold, planner, motion, replanning limit and
/// compared planners of `cfg` (its seed, offset, sensor override and ground-truth flag are not
/// read here).
pub fn run_protocol(
    mut belief: Belief,
    sensor: &SensorParams,
    truth: &[Point],
    start: Point,
    cfg: &ExperimentConfig,
    seeds: EpisodeSeeds,
) -> Result<ProtocolRun, ExperimentError> {
    check_truth(belief.model(), truth, 0)?;
    let t_len = belief.model().t_len();
    let mut robot = RobotState { pos: start, t: 0 };
    let mut robot_path = vec![start];
    let mut measurements = vec![measure(&mut belief, sensor, truth, start, 0, seeds.measurement)?];
    let mut replans = Vec::new();
    let mut compare_seconds = 0.0;
    let stop = loop {
        if robot.t + 1 >= t_len {
            break StopReason::End;
        }
        if cfg.max_replans.is_some_and(|m| replans.len() >= m) {
            break StopReason::MaxReplans;
        }
        let planner_err = |source| ExperimentError::Planner { t: robot.t, source };
        let r = replan(
            &belief,
            robot,
            cfg.gain,
            cfg.threshold,
            &cfg.planner,
            &cfg.motion,
            seeds.planner,
        )
        .map_err(planner_err)?;
        if r.nodes.is_empty() {
            break StopReason::NoNode;
        }
        let Some(plan) = r.plan else {
            break StopReason::Unreachable;
        };
        let t2 = Instant::now();
        let compared = cfg
            .compare
            .iter()
            .map(|p| {
                let mut rng = step_rng(seeds.planner, robot.t, Stream::Planner);
                p.plan(robot, &r.nodes, &cfg.motion, &mut rng)
                    .map(|o| o.map_or(0.0, |q| q.value))
            })
            .collect::<Result<Vec<f64>, _>>()
            .map_err(planner_err)?;
        compare_seconds += t2.elapsed().as_secs_f64();
        let steps = travel(robot, &plan.first, &cfg.motion).map_err(planner_err)?;
        robot_path.extend(steps);
        replans.push(ReplanRecord {
            t: robot.t,
            robot: robot.pos,
            n_nodes: r.nodes.len(),
            cube_max: r.cube_max,
            target: plan.first,
            value: plan.value,
            path_len: plan.path.len(),
            compared,
            heatcube_seconds: r.heatcube_seconds,
            plan_seconds: r.plan_seconds,
        });
        robot = RobotState {
            pos: plan.first.pos,
            t: plan.first.t,
        };
        measurements.push(measure(
            &mut belief,
            sensor,
            truth,
            robot.pos,
            robot.t,
            seeds.measurement,
        )?);
    };
    Ok(ProtocolRun {
        belief,
        measurements,
        replans,
        robot_path,
        stop,
        compare_seconds,
    })
}

/// The episode loop and metrics on a model that already carries the experiment's sensor.
pub(crate) fn run_prepared(
    model: &Arc<HomotopicModel>,
    truth: &[Point],
    cfg: &ExperimentConfig,
    seed: u64,
    index: usize,
    prior_loglik: f64,
) -> Result<EpisodeResult, ExperimentError> {
    check_truth(model, truth, index)?;
    let clock = Instant::now();
    let start = [truth[0][0] + cfg.start_offset[0], truth[0][1] + cfg.start_offset[1]];
    let seeds = EpisodeSeeds {
        measurement: seed,
        planner: seed,
    };
    let ProtocolRun {
        belief,
        measurements,
        replans,
        robot_path,
        stop,
        compare_seconds,
    } = run_protocol(Belief::new(Arc::clone(model)), model.sensor(), truth, start, cfg, seeds)?;
    let wall_time = clock.elapsed().as_secs_f64() - compare_seconds;

    let clock = Instant::now();
    belief.prepare_marginals();
    let map_component = eval::argmax(belief.weights()).unwrap_or(0);
    let de = eval::displacement_errors(&belief, map_component, truth);
    let ade = eval::mean(&de);
    let class_word = |c: usize| model.classes()[model.components()[c].class].clone();
    let true_signature = model
        .scene()
        .reduced_signature(truth)
        .map_err(|e| ExperimentError::Trajectory {
            index,
            reason: e.to_string(),
        })?;
    let (weight_kld, variational_divergence, truth_map_signature) = if cfg.ground_truth {
        let gt = ground_truth_belief_with_marginals(model, truth)
            .map_err(|source| ExperimentError::Belief { t: 0, source })?;
        let kld = measurements
            .iter()
            .map(|m| eval::weight_kld(gt.weights(), &m.weights))
            .collect();
        let dvar = eval::trajectory_variational_divergence(&gt, &belief);
        let gt_map = eval::argmax(gt.weights()).map(class_word);
        (kld, dvar, gt_map)
    } else {
        (Vec::new(), f64::NAN, None)
    };
    let coverage = if cfg.calibration {
        let sensed: Vec<Measurement> = measurements.iter().map(|m| m.measurement).collect();
        super::calibration::coverage(model, truth, &sensed, seed)
            .map_err(|(t, source)| ExperimentError::Belief { t, source })?
    } else {
        super::Coverage::default()
    };
    let n_detections = measurements.iter().filter(|m| m.measurement.detected()).count();
    let success = measurements.iter().skip(1).any(|m| m.measurement.detected());
    Ok(EpisodeResult {
        seed,
        success,
        n_measurements: measurements.len(),
        n_detections,
        n_replans: replans.len(),
        stop,
        measurements,
        replans,
        robot_path,
        map_component,
        de,
        ade,
        true_signature,
        map_signature: class_word(map_component),
        truth_map_signature,
        weight_kld,
        variational_divergence,
        coverage,
        prior_loglik,
        wall_time,
        eval_time: clock.elapsed().as_secs_f64(),
    })
}
