//! One tracking episode at a time: the environment state machine.
//!
//! * `reset(seed, trajectory)`: pick a trajectory of the split (`trajectory` or
//!   [`super::rng::trajectory_index`] of the seed), put the robot at the pedestrian's first
//!   position plus `start_offset` (clamped to the workspace), reset the belief to the prior and
//!   take the initial measurement at t = 0 (the paper's protocol).
//! * `step(action)`: move (clipped to the workspace, see [`super::action`]), advance t by one,
//!   measure if the action senses, update the belief and pay the reward; terminated at
//!   t = T - 1.
//!
//! Rewards (docs/DESIGN.md section 10.2), minus `measurement_cost` per sensing action:
//!
//! * homotopic: `KL(b_new || b_old) = sum_h b_new(h) ln(b_new(h) / max(b_old(h), 1e-12))`
//!   of the class belief (the realised counterpart of eqs. 6-8; the floor keeps the reward
//!   finite when a class the old belief had ruled out comes back);
//! * metric: the growth of `I = sum_c w_c I_c`, `I_c = 1/2 ln det(Sigma_c,OO + R_O) / det(R_O)`
//!   the information of the detections about the trajectory under component c (eq. 14 summed
//!   over the measurement set). By the matrix determinant lemma a detection at time t from x
//!   adds `1/2 ln det(I + P_c,t / r)` to `I_c`, with `P_c,t` the component's posterior
//!   covariance of `y_t` before the detection and `r = sigma0^2 + alpha |x - z|`;
//! * trajectory: the homotopic reward plus `mu` times the growth of `D = sum_c w_c D_c`,
//!   `D_c` the reduction of the trajectory's mean squared error `1/T tr P_c` that the
//!   detections brought under component c: a detection at time t adds
//!   `1/T tr((P_c,t + r I)^-1 M_c,t)` ([`crate::gain::metric::mse_reduction`]). The gain's
//!   cost per measurement is the planner's; in the env `measurement_cost` plays its part.

use std::sync::Arc;

use super::action::{action_mask, clip_move, decode_continuous, decode_discrete, Decoded};
use super::metrics::{episode_displacement_errors, episode_metrics};
use super::nodes::NodeView;
use super::obs::{self, ObsInput};
use super::rng::trajectory_index;
use super::target_belief::TargetBelief;
use super::{ActionMode, EnvError, EnvShared, EpisodeMetrics, Posterior};
use crate::belief::{simulate_measurement, Measurement};
use crate::planner::Motion;
use crate::scene::Point;

/// What one step returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Reward of the step.
    pub reward: f64,
    /// The episode reached t = T - 1.
    pub terminated: bool,
    /// The step took a measurement.
    pub sensed: bool,
}

#[derive(Debug, Clone)]
struct Episode {
    seed: u64,
    trajectory: usize,
    t: usize,
    robot: Point,
    detected: bool,
    done: bool,
    measurements: Vec<Measurement>,
}

/// The single-environment state machine (see the module docs).
#[derive(Debug, Clone)]
pub struct TrackingEnv<B: Posterior> {
    shared: Arc<EnvShared<B>>,
    target_belief: TargetBelief<B>,
    ep: Option<Episode>,
    gain: Vec<f64>,
    nodes: NodeView,
    /// Whether the steps write the observation (see [`TrackingEnv::set_observe`]).
    observe: bool,
}

impl<B: Posterior> TrackingEnv<B> {
    /// Whether the steps write the observation (a reset always does); off, a step leaves the
    /// output buffer as it is and skips the expected-gain map, for a policy that reads the
    /// env's state through its planner and never the observation. Nothing else changes:
    /// rewards, metrics, info and the random draws are the same either way.
    pub fn set_observe(&mut self, on: bool) {
        self.observe = on;
    }

    /// Whether the steps write the observation.
    pub fn observes(&self) -> bool {
        self.observe
    }

    /// A new env over shared state (no episode yet: call [`TrackingEnv::reset`]).
    pub fn new(shared: Arc<EnvShared<B>>) -> Self {
        let g = if shared.config.gain_map {
            shared.scene.grid.len()
        } else {
            0
        };
        let nodes = if shared.config.node_map {
            NodeView::new(shared.scene.grid.len(), shared.t_len())
        } else {
            NodeView::default()
        };
        TrackingEnv {
            target_belief: TargetBelief::new(&shared),
            ep: None,
            gain: vec![0.0; g],
            nodes,
            observe: true,
            shared,
        }
    }

    /// The shared state.
    pub fn shared(&self) -> &Arc<EnvShared<B>> {
        &self.shared
    }

    /// Length of the flat observation.
    pub fn obs_len(&self) -> usize {
        self.shared.layout.len
    }

    fn check_out(&self, out: &[f32]) -> Result<(), EnvError> {
        if out.len() != self.obs_len() {
            return Err(EnvError::BufferSize {
                what: "observation",
                expected: self.obs_len(),
                got: out.len(),
            });
        }
        Ok(())
    }

    /// Start an episode; writes the first observation into `out`.
    pub fn reset(&mut self, seed: u64, trajectory: Option<usize>, out: &mut [f32]) -> Result<(), EnvError> {
        self.check_out(out)?;
        let n = self.shared.data.len();
        let trajectory = match trajectory {
            Some(i) if i >= n => return Err(EnvError::TrajectoryOutOfRange { index: i, len: n }),
            Some(i) => i,
            None => trajectory_index(seed, n),
        };
        let y0 = self.shared.data.trajectories[trajectory][0];
        let off = self.shared.config.start_offset;
        let start = [y0[0] + off[0], y0[1] + off[1]];
        let robot = self.shared.workspace.clamp(start);
        self.target_belief.reset(&self.shared.prior, self.shared.t_len());
        let mut measurements = self.ep.take().map(|e| e.measurements).unwrap_or_default();
        measurements.clear();
        measurements.reserve(self.shared.t_len());
        self.ep = Some(Episode {
            seed,
            trajectory,
            t: 0,
            robot,
            detected: false,
            done: false,
            measurements,
        });
        self.measure()?;
        // A reset always writes its observation: a step that does not write one leaves the
        // last (an element of the observation space) in place.
        self.write_obs(out, true);
        Ok(())
    }

    /// Decode an action of the configured mode: `discrete` for Discrete, `continuous` (3
    /// values) for Continuous.
    pub fn decode(&self, discrete: i64, continuous: &[f32]) -> Result<Decoded, EnvError> {
        let speed = self.shared.config.robot_speed;
        match self.shared.config.action_mode {
            ActionMode::Discrete => decode_discrete(discrete, speed),
            ActionMode::Continuous => decode_continuous(continuous, speed),
        }
    }

    /// Step with a decoded action; writes the next observation into `out`.
    pub fn step_decoded(&mut self, action: Decoded, out: &mut [f32]) -> Result<StepOutcome, EnvError> {
        self.check_out(out)?;
        let t_last = self.shared.t_len() - 1;
        let ws = &self.shared.workspace;
        let ep = self.ep.as_mut().ok_or(EnvError::NotReset)?;
        if ep.done {
            return Err(EnvError::EpisodeOver { t: ep.t });
        }
        ep.robot = clip_move(ws, ep.robot, action.delta);
        ep.t += 1;
        let terminated = ep.t >= t_last;
        ep.done = terminated;
        let mut reward = 0.0;
        if action.sense {
            reward = self.measure()? - self.shared.config.measurement_cost;
        }
        self.write_obs(out, self.observe);
        Ok(StepOutcome {
            reward,
            terminated,
            sensed: action.sense,
        })
    }

    /// Step with a discrete action index; an [`EnvError::InvalidAction`] in Continuous mode.
    pub fn step_discrete(&mut self, a: i64, out: &mut [f32]) -> Result<StepOutcome, EnvError> {
        self.require_mode(ActionMode::Discrete, || a.to_string())?;
        self.step(a, &[], out)
    }

    /// Step with a continuous action `[dx, dy, sense]`; an [`EnvError::InvalidAction`] in
    /// Discrete mode (never read as action 0).
    pub fn step_continuous(&mut self, a: &[f32], out: &mut [f32]) -> Result<StepOutcome, EnvError> {
        self.require_mode(ActionMode::Continuous, || format!("{a:?}"))?;
        self.step(0, a, out)
    }

    fn require_mode(&self, want: ActionMode, value: impl FnOnce() -> String) -> Result<(), EnvError> {
        let have = self.shared.config.action_mode;
        if have == want {
            return Ok(());
        }
        let (given, mode) = match want {
            ActionMode::Discrete => ("a discrete action", "continuous"),
            ActionMode::Continuous => ("a continuous action", "discrete"),
        };
        Err(EnvError::InvalidAction {
            value: value(),
            reason: format!("{given} given to an env with action_mode = {mode:?}"),
        })
    }

    /// Step with a discrete action index (Discrete mode) or a continuous action (Continuous
    /// mode; `discrete` is ignored).
    pub fn step(&mut self, discrete: i64, continuous: &[f32], out: &mut [f32]) -> Result<StepOutcome, EnvError> {
        let a = self.decode(discrete, continuous)?;
        self.step_decoded(a, out)
    }

    /// Measure at the current (t, robot), update the belief, return the (uncosted) reward.
    fn measure(&mut self) -> Result<f64, EnvError> {
        let sh = &self.shared;
        let ep = self.ep.as_mut().ok_or(EnvError::NotReset)?;
        let target = sh.data.trajectories[ep.trajectory][ep.t];
        let z = simulate_measurement(&sh.config.sensor, ep.seed, ep.t, ep.robot, target);
        ep.detected = z.is_some();
        ep.measurements.push(Measurement {
            t: ep.t,
            robot: ep.robot,
            z,
        });
        self.nodes.invalidate();
        self.target_belief.update(sh, ep.robot, ep.t, z)
    }

    /// Get ready to be observed; with `observe`, write the observation (and the gain map) into
    /// `out`.
    fn write_obs(&mut self, out: &mut [f32], observe: bool) {
        let Some(ep) = self.ep.as_ref() else { return };
        let sh = &self.shared;
        if self.nodes.is_on() {
            if self.nodes.needs_cube(ep.t) {
                self.target_belief.gain_cube_into(sh, ep.t, self.nodes.cube_mut());
                self.nodes.filled(ep.t);
            }
            // The speed was checked with the config, so the motion is valid.
            if let Ok(motion) = Motion::new(sh.config.robot_speed, 1.0) {
                self.nodes
                    .update(ep.t, sh.t_len(), ep.robot, &motion, &sh.cells, &sh.points);
            }
        }
        let gain = (observe && sh.config.gain_map).then_some(self.gain.as_mut_slice());
        self.target_belief.prepare_obs(sh, ep.t, gain);
        if !observe {
            return;
        }
        let inp = ObsInput {
            belief: self.target_belief.belief(),
            class_belief: self.target_belief.class_belief(),
            robot: ep.robot,
            t: ep.t,
            t_len: sh.t_len(),
            detected: ep.detected,
            n_measurements: ep.measurements.len(),
            gain: &self.gain,
            nodes: self.nodes.is_on().then_some(&self.nodes),
        };
        obs::write(&sh.layout, &sh.norm, &inp, out);
    }
}

impl<B: Posterior> TrackingEnv<B> {
    fn episode(&self) -> Result<&Episode, EnvError> {
        self.ep.as_ref().ok_or(EnvError::NotReset)
    }

    /// Current time index (0 before the first reset).
    pub fn t(&self) -> usize {
        self.ep.as_ref().map_or(0, |e| e.t)
    }

    /// Robot position.
    pub fn robot(&self) -> Result<Point, EnvError> {
        Ok(self.episode()?.robot)
    }

    /// Episode seed.
    pub fn seed(&self) -> Result<u64, EnvError> {
        Ok(self.episode()?.seed)
    }

    /// Index of the episode's trajectory in the split.
    pub fn trajectory_index(&self) -> Result<usize, EnvError> {
        Ok(self.episode()?.trajectory)
    }

    /// The episode's true trajectory.
    pub fn trajectory(&self) -> Result<&[Point], EnvError> {
        Ok(&self.shared.data.trajectories[self.episode()?.trajectory])
    }

    /// The last measurement was a detection.
    pub fn detected(&self) -> bool {
        self.ep.as_ref().is_some_and(|e| e.detected)
    }

    /// The episode has terminated.
    pub fn done(&self) -> bool {
        self.ep.as_ref().is_some_and(|e| e.done)
    }

    /// Measurements so far, in time order.
    pub fn measurements(&self) -> &[Measurement] {
        self.ep.as_ref().map_or(&[], |e| &e.measurements)
    }

    /// The current belief.
    pub fn belief(&self) -> &B {
        self.target_belief.belief()
    }

    /// The belief is out of distribution (no class compatible with its partial signature).
    pub fn ood(&self) -> bool {
        self.target_belief.belief().ood()
    }

    /// Index of the most probable class (by the mixture's class marginal, as of the last
    /// observation).
    pub fn map_class(&self) -> usize {
        crate::eval::argmax(self.target_belief.class_belief()).unwrap_or(0)
    }

    /// The mixture's class marginal as of the last observation.
    pub fn class_belief(&self) -> &[f64] {
        self.target_belief.class_belief()
    }

    /// The true class word of the episode's trajectory, as the paper prints it.
    pub fn true_signature(&self) -> Result<String, EnvError> {
        Ok(self.shared.data.label(self.episode()?.trajectory).to_string())
    }

    /// The unnormalised expected-gain map of the next step on the full grid (empty when off).
    pub fn gain_map(&self) -> &[f64] {
        &self.gain
    }

    /// Discrete action mask at the robot's position (see [`super::action::action_mask`]).
    pub fn action_mask(&self, out: &mut [bool]) -> Result<(), EnvError> {
        let p = self.episode()?.robot;
        action_mask(&self.shared.workspace, p, self.shared.config.robot_speed, out);
        Ok(())
    }

    /// Evaluation metrics of the episode so far (docs/DESIGN.md section 12).
    pub fn metrics(&self) -> Result<EpisodeMetrics, EnvError> {
        let ep = self.episode()?;
        Ok(episode_metrics(
            &self.shared,
            self.target_belief.belief(),
            ep.trajectory,
            &ep.measurements,
        ))
    }

    /// `DE(t)` of the episode so far for every t (see [`episode_displacement_errors`]).
    pub fn displacement_errors(&self) -> Result<Vec<f64>, EnvError> {
        let ep = self.episode()?;
        Ok(episode_displacement_errors(
            &self.shared,
            self.target_belief.belief(),
            ep.trajectory,
        ))
    }

    /// The planner's next node from the robot's state, planned on the heatcube the node view
    /// holds ([`super::nodes`]): the cube of the last measurement, so that planning at every
    /// step costs the search alone. It is the cube the gain map's slices are made of
    /// ([`TargetBelief::gain_cube_into`]), of the reward's gain kind; `cfg.gain` must be that kind.
    /// None when no node is reachable (or t = T - 1). An error when the node view is off.
    pub fn plan_on_view(&self, cfg: &super::PlanConfig) -> Result<Option<crate::planner::Node>, EnvError> {
        let sh = &self.shared;
        let ep = self.episode()?;
        let bad = |field: &'static str, value: String, reason: &str| EnvError::InvalidConfig {
            field,
            value,
            reason: reason.into(),
        };
        if !self.nodes.is_on() {
            return Err(bad(
                "node_map",
                "false".into(),
                "planning on the env's heatcube needs the node view",
            ));
        }
        if cfg.gain != sh.gain_kind() {
            return Err(bad(
                "gain",
                cfg.gain.to_string(),
                "must be the env's reward kind, the kind of its heatcube",
            ));
        }
        let t_len = sh.t_len();
        if ep.t + 1 >= t_len || self.nodes.needs_cube(ep.t) {
            return Ok(None);
        }
        let n = sh.scene.grid.len();
        let n_times = t_len - ep.t - 1;
        let cube = self.nodes.cube(ep.t + 1, t_len);
        let mut values = Vec::with_capacity(n_times * sh.cells.len());
        for row in cube.chunks_exact(n) {
            values.extend(sh.cells.iter().map(|&c| row[c]));
        }
        let points: Vec<Point> = sh.points.iter().map(|p| [p[0], p[1]]).collect();
        let perr = |e: crate::planner::PlannerError| EnvError::Planner {
            t: ep.t,
            reason: e.to_string(),
        };
        let nodes =
            crate::planner::nodes_from_values(&values, n_times, &points, ep.t + 1, cfg.threshold).map_err(perr)?;
        if nodes.is_empty() {
            return Ok(None);
        }
        let motion = Motion::new(sh.config.robot_speed, 1.0).map_err(perr)?;
        let mut rng = crate::rng::step_rng(cfg.seed, ep.t, crate::rng::Stream::Planner);
        let root = crate::planner::RobotState { pos: ep.robot, t: ep.t };
        let plan = cfg.planner.plan(root, &nodes, &motion, &mut rng).map_err(perr)?;
        Ok(plan.map(|p| p.first))
    }

    /// Heap bytes held by this env beyond the shared state.
    pub fn heap_bytes(&self) -> usize {
        self.target_belief.heap_bytes()
            + self.nodes.heap_bytes()
            + self.gain.capacity() * std::mem::size_of::<f64>()
            + self
                .ep
                .as_ref()
                .map_or(0, |e| e.measurements.capacity() * std::mem::size_of::<Measurement>())
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{shared, StubBelief};
    use super::super::{EnvConfig, ObsLayout, RewardMode};
    use super::*;
    use crate::gain::heatcube;
    use crate::gain::homotopic::letter_kls;
    use crate::gain::metric::mse_reduction;
    use crate::gain::MixtureView;

    fn in_bounds(layout: &ObsLayout, o: &[f32]) {
        for f in &layout.fields {
            for k in 0..f.len {
                let v = o[f.offset + k];
                assert!(v >= f.low[k] && v <= f.high[k], "{}[{k}] = {v}", f.name);
            }
        }
    }

    fn run(env: &mut TrackingEnv<StubBelief>, seed: u64, actions: &[i64]) -> (Vec<Vec<f32>>, Vec<f64>) {
        let mut o = vec![0.0; env.obs_len()];
        env.reset(seed, None, &mut o).unwrap();
        let mut obs = vec![o.clone()];
        let mut rewards = vec![];
        for &a in actions {
            let r = env.step(a, &[], &mut o).unwrap();
            obs.push(o.clone());
            rewards.push(r.reward);
            if r.terminated {
                break;
            }
        }
        (obs, rewards)
    }

    #[test]
    fn a_step_of_the_other_action_mode_is_an_error() {
        let sh = shared(EnvConfig::default(), 8, 2);
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0; env.obs_len()];
        env.reset(3, None, &mut o).unwrap();
        for a in [[f32::NAN, 0.0, 0.0], [0.0, 0.0, 1.0]] {
            let e = env.step_continuous(&a, &mut o).unwrap_err();
            assert!(matches!(e, EnvError::InvalidAction { .. }), "{e}");
            assert!(e.to_string().contains("action_mode = \"discrete\""), "{e}");
        }
        assert_eq!(env.t(), 0, "nothing was stepped");
        env.step_discrete(9, &mut o).unwrap();
        let cont = EnvConfig {
            action_mode: ActionMode::Continuous,
            ..EnvConfig::default()
        };
        let sh = shared(cont, 8, 2);
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0; env.obs_len()];
        env.reset(3, None, &mut o).unwrap();
        assert!(matches!(
            env.step_discrete(9, &mut o),
            Err(EnvError::InvalidAction { .. })
        ));
        assert!(matches!(
            env.step_continuous(&[f32::NAN, 0.0, 0.0], &mut o),
            Err(EnvError::InvalidAction { .. })
        ));
        env.step_continuous(&[0.5, 0.0, 1.0], &mut o).unwrap();
    }

    #[test]
    fn episodes_terminate_at_t_minus_one_and_stay_in_bounds() {
        let sh = shared(EnvConfig::default(), 12, 2);
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0; env.obs_len()];
        assert!(matches!(env.step(0, &[], &mut o), Err(EnvError::NotReset)));
        env.reset(3, None, &mut o).unwrap();
        in_bounds(&sh.layout, &o);
        assert_eq!(env.measurements().len(), 1);
        let mut steps = 0;
        loop {
            let r = env.step((steps * 5 % 18) as i64, &[], &mut o).unwrap();
            in_bounds(&sh.layout, &o);
            steps += 1;
            if r.terminated {
                break;
            }
        }
        assert_eq!(steps, 11);
        assert_eq!(env.t(), 11);
        assert!(matches!(env.step(0, &[], &mut o), Err(EnvError::EpisodeOver { t: 11 })));
        let g = sh.layout.field("gain_map").unwrap();
        assert!(o[g.offset..g.offset + g.len].iter().all(|&v| v == 0.0));
        let m = env.metrics().unwrap();
        assert!(m.ade.is_finite() && m.weight_kld.is_finite());
        assert_eq!(m.n_measurements, env.measurements().len());
        assert!(matches!(
            env.reset(0, Some(99), &mut o),
            Err(EnvError::TrajectoryOutOfRange { index: 99, len: 6 })
        ));
        let mut short = vec![0.0; 3];
        assert!(matches!(
            env.reset(0, None, &mut short),
            Err(EnvError::BufferSize { .. })
        ));
    }

    #[test]
    fn same_seed_same_episode_and_measurements_follow_seed_and_time() {
        let sh = shared(EnvConfig::default(), 15, 2);
        let actions: Vec<i64> = (0..20).map(|k| (k * 7 % 18) as i64).collect();
        let mut a = TrackingEnv::new(sh.clone());
        let mut b = TrackingEnv::new(sh.clone());
        let ra = run(&mut a, 11, &actions);
        let _ = run(&mut b, 12, &actions);
        let rb = run(&mut b, 11, &actions);
        assert_eq!(ra, rb);
        for m in a.measurements() {
            let y = a.trajectory().unwrap()[m.t];
            assert_eq!(m.z, simulate_measurement(&sh.config.sensor, 11, m.t, m.robot, y));
        }
        let rc = run(&mut b, 13, &actions);
        assert_ne!(ra.0, rc.0);
    }

    #[test]
    fn homotopic_reward_is_the_homotopic_belief_kl() {
        let sh = shared(EnvConfig::default(), 30, 2);
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0; env.obs_len()];
        let mut positive = 0;
        for seed in 0..6 {
            env.reset(seed, Some(seed as usize % 6), &mut o).unwrap();
            // Follow the target closely so detections happen, always sensing.
            for _ in 0..29 {
                let before = env.belief().homotopic_belief().to_vec();
                let r = env.step(9 + 1, &[], &mut o).unwrap();
                let after = env.belief().homotopic_belief();
                let kl: f64 = after
                    .iter()
                    .zip(&before)
                    .filter(|(p, _)| **p > 0.0)
                    .map(|(p, q)| p * (p / q.max(1e-12)).ln())
                    .sum::<f64>()
                    .max(0.0);
                assert!((r.reward - kl).abs() < 1e-12, "{} vs {kl}", r.reward);
                positive += (r.reward > 1e-9) as usize;
                if r.terminated {
                    break;
                }
            }
        }
        assert!(positive > 0);
    }

    #[test]
    fn metric_reward_is_the_growth_of_mixture_information() {
        let cfg = EnvConfig {
            reward_mode: RewardMode::Metric,
            measurement_cost: 0.25,
            ..EnvConfig::default()
        };
        let sh = shared(cfg, 20, 1);
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0; env.obs_len()];
        env.reset(5, Some(1), &mut o).unwrap();
        let k = sh.prior.n_components();
        // Oracle: I_c accumulated from the marginals before each detection.
        let mut info = vec![0.0; k];
        let m0 = env.measurements()[0];
        if let Some(z) = m0.z {
            let r = sh
                .config
                .sensor
                .noise_var(((m0.robot[0] - z[0]).powi(2) + (m0.robot[1] - z[1]).powi(2)).sqrt());
            for (c, i) in info.iter_mut().enumerate() {
                let (_, p) = sh.prior.marginal(c, 0);
                *i += 0.5 * ((p[(0, 0)] + r) * (p[(1, 1)] + r) - p[(0, 1)] * p[(1, 0)]).ln() - r.ln();
            }
        }
        for step in 0..19 {
            let sense = step % 2 == 0;
            let before = env.belief().clone();
            let old: f64 = before.weights().iter().zip(&info).map(|(w, i)| w * i).sum();
            let r = env.step(if sense { 9 + 1 } else { 1 }, &[], &mut o).unwrap();
            if !sense {
                assert_eq!(r.reward, 0.0);
                continue;
            }
            let m = *env.measurements().last().unwrap();
            if let Some(z) = m.z {
                let rv = sh
                    .config
                    .sensor
                    .noise_var(((m.robot[0] - z[0]).powi(2) + (m.robot[1] - z[1]).powi(2)).sqrt());
                for (c, i) in info.iter_mut().enumerate() {
                    let (_, p) = before.marginal(c, m.t);
                    let det = (p[(0, 0)] + rv) * (p[(1, 1)] + rv) - p[(0, 1)] * p[(1, 0)];
                    *i += 0.5 * det.ln() - rv.ln();
                }
            }
            let new: f64 = env.belief().weights().iter().zip(&info).map(|(w, i)| w * i).sum();
            assert!(
                (r.reward - (new - old - 0.25)).abs() < 1e-9,
                "{} vs {}",
                r.reward,
                new - old - 0.25
            );
        }
    }

    /// Rewards of one episode (reset seed 5, trajectory 1, T = 20) that senses at every other
    /// step (action 10) and otherwise moves (action 1), under reward `mode`.
    fn alternating_rewards(mode: RewardMode) -> Vec<f64> {
        let cfg = EnvConfig {
            reward_mode: mode,
            ..EnvConfig::default()
        };
        let mut env = TrackingEnv::new(shared(cfg, 20, 1));
        let mut o = vec![0.0; env.obs_len()];
        env.reset(5, Some(1), &mut o).unwrap();
        (0..19)
            .map(|step| {
                env.step(if step % 2 == 0 { 9 + 1 } else { 1 }, &[], &mut o)
                    .unwrap()
                    .reward
            })
            .collect()
    }

    #[test]
    fn trajectory_reward_is_homotopic_plus_weighted_mse_growth() {
        let mu = 2.5;
        let traj = RewardMode::Trajectory(crate::gain::TrajectoryGain {
            weight: crate::gain::MetricWeight::new(mu).unwrap(),
            cost: crate::gain::MetricWeight::new(0.3).unwrap(),
        });
        let cfg = |mode| EnvConfig {
            reward_mode: mode,
            ..EnvConfig::default()
        };
        let homotopic = alternating_rewards(RewardMode::Homotopic);
        let sh = shared(cfg(traj), 20, 1);
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0; env.obs_len()];
        env.reset(5, Some(1), &mut o).unwrap();
        let k = sh.prior.n_components();
        let t_len = sh.t_len() as f64;
        // Oracle: D_c accumulated from the marginals and mse blocks before each detection.
        let mut d = vec![0.0; k];
        let add = |d: &mut Vec<f64>, before: &StubBelief, m: Measurement| {
            if let Some(z) = m.z {
                let rv = sh
                    .config
                    .sensor
                    .noise_var(((m.robot[0] - z[0]).powi(2) + (m.robot[1] - z[1]).powi(2)).sqrt());
                for (c, dc) in d.iter_mut().enumerate() {
                    let (_, p) = before.marginal(c, m.t);
                    *dc += mse_reduction(&p, &before.mse_block(c, m.t), rv) / t_len;
                }
            }
        };
        add(&mut d, &sh.prior, env.measurements()[0]);
        let mut grew = 0;
        for (step, h) in homotopic.iter().enumerate() {
            let sense = step % 2 == 0;
            let before = env.belief().clone();
            let old: f64 = before.weights().iter().zip(&d).map(|(w, i)| w * i).sum();
            let r = env.step(if sense { 9 + 1 } else { 1 }, &[], &mut o).unwrap();
            if sense {
                add(&mut d, &before, *env.measurements().last().unwrap());
            }
            let new: f64 = env.belief().weights().iter().zip(&d).map(|(w, i)| w * i).sum();
            let want = h + mu * (new - old);
            assert!(
                (r.reward - want).abs() <= 1e-12 * (1.0 + want.abs()),
                "{} vs {want}",
                r.reward
            );
            grew += usize::from(new - old > 1e-9);
        }
        assert!(grew > 0);
    }

    #[test]
    fn hybrid_reward_is_homotopic_plus_weighted_metric() {
        let lambda = 0.7;
        let hybrid = RewardMode::Hybrid(crate::gain::MetricWeight::new(lambda).unwrap());
        let (h, m, y) = (
            alternating_rewards(RewardMode::Homotopic),
            alternating_rewards(RewardMode::Metric),
            alternating_rewards(hybrid),
        );
        assert!(h.iter().any(|&r| r > 0.0) && m.iter().any(|&r| r > 0.0));
        for ((h, m), y) in h.iter().zip(&m).zip(&y) {
            assert!(
                (y - (h + lambda * m)).abs() <= 1e-12 * (1.0 + y.abs()),
                "{y} vs {h} + {lambda} {m}"
            );
        }
        // Weight 0 is the homotopic reward exactly.
        assert_eq!(
            alternating_rewards(RewardMode::Hybrid(crate::gain::MetricWeight::new(0.0).unwrap())),
            h
        );
    }

    #[test]
    fn gain_map_is_the_planner_heatcube_slice() {
        for mode in [
            RewardMode::Homotopic,
            RewardMode::Metric,
            RewardMode::Hybrid(crate::gain::MetricWeight::DEFAULT),
        ] {
            let cfg = EnvConfig {
                reward_mode: mode,
                ..EnvConfig::default()
            };
            let sh = shared(cfg, 20, 1);
            let mut env = TrackingEnv::new(sh.clone());
            let mut o = vec![0.0; env.obs_len()];
            env.reset(1, Some(1), &mut o).unwrap();
            for _ in 0..3 {
                env.step(10, &[], &mut o).unwrap();
            }
            let b = env.belief();
            let mut kls = Vec::new();
            letter_kls(
                b.classes(),
                b.homotopic_belief(),
                b.rho(),
                sh.scene.n_obstacles(),
                &mut kls,
            );
            let t = env.t();
            let cube = heatcube::build(b, &sh.scene, &sh.config.sensor, sh.gain_kind(), &kls, t + 1..t + 2);
            let want = cube.grid_slice(t + 1, sh.scene.grid.len());
            let got = env.gain_map();
            assert!(want.iter().any(|&v| v > 0.0), "{mode:?} gain map is all zero");
            for (a, b) in got.iter().zip(&want) {
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-300), "{a} vs {b}");
            }
            let f = sh.layout.field("gain_map").unwrap();
            let mx = want.iter().copied().fold(0.0, f64::max);
            for (k, &w) in want.iter().enumerate() {
                assert!((o[f.offset + k] as f64 - w / mx).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn node_maps_are_the_planners_reachable_nodes() {
        // The view against the planner's own node set: the cube of the remaining times built by
        // `heatcube::build`, thresholded by `nodes_from_values`, reachability by `Motion`.
        let on = EnvConfig {
            node_map: true,
            ..EnvConfig::default()
        };
        let sh = shared(on, 20, 1);
        let sh_off = shared(EnvConfig::default(), 20, 1);
        let mut env = TrackingEnv::new(sh.clone());
        let mut off = TrackingEnv::new(sh_off.clone());
        let (mut o, mut o_off) = (vec![0.0; env.obs_len()], vec![0.0; off.obs_len()]);
        env.reset(1, Some(1), &mut o).unwrap();
        off.reset(1, Some(1), &mut o_off).unwrap();
        let motion = Motion::new(sh.config.robot_speed, 1.0).unwrap();
        let n = sh.scene.grid.len();
        let (fv, fw) = (
            sh.layout.field("node_value").unwrap(),
            sh.layout.field("node_wait").unwrap(),
        );
        let mut checked = 0;
        for a in [3_i64, 12, 0, 9, 5, 14, 1, 10, 0, 0] {
            env.step(a, &[], &mut o).unwrap();
            off.step(a, &[], &mut o_off).unwrap();
            // Every other field is unchanged by the view.
            for f in &sh_off.layout.fields {
                let g = sh.layout.field(f.name).unwrap();
                assert_eq!(
                    &o[g.offset..g.offset + g.len],
                    &o_off[f.offset..f.offset + f.len],
                    "{}",
                    f.name
                );
            }
            let b = env.belief();
            let mut kls = Vec::new();
            letter_kls(
                b.classes(),
                b.homotopic_belief(),
                b.rho(),
                sh.scene.n_obstacles(),
                &mut kls,
            );
            let t = env.t();
            let cube = heatcube::build(b, &sh.scene, &sh.config.sensor, sh.gain_kind(), &kls, t + 1..sh.t_len());
            let nodes = crate::planner::nodes_from_values(
                &cube.values,
                cube.n_times,
                &cube.points,
                cube.t_first,
                crate::planner::DEFAULT_THRESHOLD,
            )
            .unwrap();
            let robot = env.robot().unwrap();
            let mut value = vec![0.0f64; n];
            let mut first = vec![usize::MAX; n];
            for node in nodes.iter().filter(|nd| motion.can_reach(robot, t, nd.pos, nd.t)) {
                let c = cube.cells[node.cell];
                value[c] = value[c].max(node.value);
                first[c] = first[c].min(node.t);
            }
            for c in 0..n {
                assert!((o[fv.offset + c] as f64 - value[c]).abs() < 1e-6, "t {t} cell {c}");
                let wait = if first[c] == usize::MAX {
                    1.0
                } else {
                    (first[c] - t) as f64 / (sh.t_len() - 1) as f64
                };
                assert!((o[fw.offset + c] as f64 - wait).abs() < 1e-6, "t {t} cell {c}");
            }
            checked += value.iter().filter(|&&v| v > 0.0).count();
        }
        assert!(checked > 0, "no reachable node in the whole test");
    }

    #[test]
    fn continuous_actions_and_robot_motion() {
        let cfg = EnvConfig {
            action_mode: ActionMode::Continuous,
            gain_map: false,
            ..EnvConfig::default()
        };
        let sh = shared(cfg, 10, 1);
        assert!(sh.layout.field("gain_map").is_none());
        let mut env = TrackingEnv::new(sh.clone());
        let mut o = vec![0.0; env.obs_len()];
        env.reset(0, Some(0), &mut o).unwrap();
        let p0 = env.robot().unwrap();
        let y0 = env.trajectory().unwrap()[0];
        assert!((p0[0] - y0[0] - 0.01).abs() < 1e-12 && (p0[1] - y0[1] - 0.01).abs() < 1e-12);
        let r = env.step(0, &[0.6, 0.8, -1.0], &mut o).unwrap();
        assert!(!r.sensed);
        let p1 = env.robot().unwrap();
        assert!((p1[0] - p0[0] - 0.6).abs() < 1e-6 && (p1[1] - p0[1] - 0.8).abs() < 1e-6);
        assert!(matches!(
            env.step(0, &[f32::NAN, 0.0, 0.0], &mut o),
            Err(EnvError::InvalidAction { .. })
        ));
        assert_eq!(env.t(), 1);
        assert_eq!(env.measurements().len(), 1);
        assert!(env.step(0, &[0.0, 0.0, 1.0], &mut o).unwrap().sensed);
        assert_eq!(env.measurements().len(), 2);
    }
}
