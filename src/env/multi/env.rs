//! The multi-robot, multi-target state machine.
//!
//! * `reset(seed, targets)`: the `J` targets are `targets` or
//!   [`trajectory_indices`]`(seed, N, J)` of the split, replayed at once from t = 0. Robot `r`
//!   starts at target `r mod J`'s first position plus `start_offset` (clamped to the
//!   workspace). Every belief starts at the prior and every robot measures every target at
//!   t = 0.
//! * `step(actions)`: every robot moves (the single env's action decoding and clipping), t
//!   advances by one, and each robot that senses measures every target, robots in index order:
//!   the measurement of target `j` by robot `r` is [`simulate_measurement`] with the seed
//!   [`sensing_seed`]`(seed, r, j)`, so each target's detection is drawn independently (a
//!   target far from the robot is almost surely missed, and the miss is conditioned on like
//!   the single env's). Its reward is the realised gain of [`TargetBelief::update`].
//! * Rewards: robot `r`'s own reward is `sum_j g_rj - c 1[r sensed]`; with
//!   [`RewardSharing::Team`] every robot receives the sum of the robots' own rewards.
//!   Terminated for every robot at t = T - 1.

use std::sync::Arc;

use super::super::action::{clip_move, decode_continuous, decode_discrete, Decoded};
use super::super::obs::{self, unit, ObsInput};
use super::super::rng::{sensing_seed, trajectory_indices};
use super::super::target_belief::TargetBelief;
use super::super::{episode_metrics, ActionMode, EnvError, EnvShared, EpisodeMetrics, Posterior};
use super::config::{MultiConfig, RewardSharing};
use super::layout::{MultiLayout, Source};
use crate::belief::{simulate_measurement, Measurement};
use crate::scene::Point;

/// What the envs of a multi batch share: the single env's shared state, the counts and the
/// layout.
#[derive(Debug)]
pub struct MultiShared<B: Posterior> {
    /// Model, prior, split, scene and the single env's configuration.
    pub base: Arc<EnvShared<B>>,
    /// Counts and reward sharing.
    pub config: MultiConfig,
    /// The per-robot observation layout.
    pub layout: MultiLayout,
}

impl<B: Posterior> MultiShared<B> {
    /// Check the counts against the split and build the layout.
    pub fn new(base: Arc<EnvShared<B>>, config: MultiConfig) -> Result<Self, EnvError> {
        config.validate(base.data.len())?;
        let layout = MultiLayout::new(&base.layout, config.n_robots, config.n_targets);
        Ok(MultiShared { base, config, layout })
    }

    /// Row length of a robot's observation.
    pub fn obs_len(&self) -> usize {
        self.layout.len()
    }
}

#[derive(Debug, Clone)]
struct Episode {
    seed: u64,
    targets: Vec<usize>,
    t: usize,
    robots: Vec<Point>,
    detected: Vec<bool>,
    sensed: Vec<bool>,
    done: bool,
    measurements: Vec<Vec<Measurement>>,
}

/// Several robots tracking several pedestrians (see the module docs).
#[derive(Debug, Clone)]
pub struct MultiEnv<B: Posterior> {
    shared: Arc<MultiShared<B>>,
    beliefs: Vec<TargetBelief<B>>,
    gain: Vec<f64>,
    gain_one: Vec<f64>,
    own: Vec<f64>,
    scratch: Vec<f32>,
    ep: Option<Episode>,
}

impl<B: Posterior> MultiEnv<B> {
    /// A new env (no episode yet: call [`MultiEnv::reset`]).
    pub fn new(shared: Arc<MultiShared<B>>) -> Self {
        let base = &shared.base;
        let (r, j) = (shared.config.n_robots, shared.config.n_targets);
        let g = if base.config.gain_map { base.scene.grid.len() } else { 0 };
        MultiEnv {
            beliefs: (0..j).map(|_| TargetBelief::new(base)).collect(),
            gain: vec![0.0; g],
            gain_one: vec![0.0; g],
            own: vec![0.0; r],
            scratch: vec![0.0; j * base.layout.len],
            ep: None,
            shared,
        }
    }

    /// The shared state.
    pub fn shared(&self) -> &Arc<MultiShared<B>> {
        &self.shared
    }

    /// Row length of a robot's observation.
    pub fn obs_len(&self) -> usize {
        self.shared.obs_len()
    }

    /// Robots R.
    pub fn n_robots(&self) -> usize {
        self.shared.config.n_robots
    }

    /// Targets J.
    pub fn n_targets(&self) -> usize {
        self.shared.config.n_targets
    }

    fn check_buffers(&self, obs: &[f32], rewards: Option<&[f64]>) -> Result<(), EnvError> {
        let want = self.n_robots() * self.obs_len();
        if obs.len() != want {
            return Err(EnvError::BufferSize {
                what: "observation",
                expected: want,
                got: obs.len(),
            });
        }
        if let Some(r) = rewards {
            if r.len() != self.n_robots() {
                return Err(EnvError::BufferSize {
                    what: "rewards",
                    expected: self.n_robots(),
                    got: r.len(),
                });
            }
        }
        Ok(())
    }

    /// Start an episode over `targets` (J distinct trajectory indices of the split) or, with
    /// `None`, the seed's choice; writes every robot's first observation into `obs` (`R` rows).
    pub fn reset(&mut self, seed: u64, targets: Option<&[usize]>, obs: &mut [f32]) -> Result<(), EnvError> {
        self.check_buffers(obs, None)?;
        let base = Arc::clone(&self.shared.base);
        let (r, j) = (self.n_robots(), self.n_targets());
        let n = base.data.len();
        let targets = match targets {
            None => trajectory_indices(seed, n, j),
            Some(ts) => {
                if ts.len() != j {
                    return Err(EnvError::InvalidConfig {
                        field: "targets",
                        value: format!("{ts:?}"),
                        reason: format!("need {j} trajectory indices (n_targets), got {}", ts.len()),
                    });
                }
                for (k, &i) in ts.iter().enumerate() {
                    if i >= n {
                        return Err(EnvError::TrajectoryOutOfRange { index: i, len: n });
                    }
                    if ts[..k].contains(&i) {
                        return Err(EnvError::InvalidConfig {
                            field: "targets",
                            value: format!("{ts:?}"),
                            reason: format!("trajectory {i} is given twice"),
                        });
                    }
                }
                ts.to_vec()
            }
        };
        let off = base.config.start_offset;
        let robots = (0..r)
            .map(|k| {
                let y0 = base.data.trajectories[targets[k % j]][0];
                base.workspace.clamp([y0[0] + off[0], y0[1] + off[1]])
            })
            .collect();
        for tr in &mut self.beliefs {
            tr.reset(&base.prior, base.t_len());
        }
        let mut measurements = self.ep.take().map(|e| e.measurements).unwrap_or_default();
        measurements.resize_with(j, Vec::new);
        for m in &mut measurements {
            m.clear();
        }
        self.ep = Some(Episode {
            seed,
            targets,
            t: 0,
            robots,
            detected: vec![false; j],
            sensed: vec![true; r],
            done: false,
            measurements,
        });
        self.own.fill(0.0);
        self.measure_all()?;
        self.write_obs(obs);
        Ok(())
    }

    /// Decode robot `r`'s action: `discrete[r]` in Discrete mode, `continuous[3 r .. 3 r + 3]`
    /// in Continuous mode.
    pub fn decode(&self, discrete: &[i64], continuous: &[f32]) -> Result<Vec<Decoded>, EnvError> {
        let r = self.n_robots();
        let speed = self.shared.base.config.robot_speed;
        let bad = |got: usize, shape: &str| EnvError::InvalidAction {
            value: format!("{got} values"),
            reason: format!("{r} robots need actions of shape {shape}"),
        };
        match self.shared.base.config.action_mode {
            ActionMode::Discrete => {
                if discrete.len() != r {
                    return Err(bad(discrete.len(), &format!("({r},)")));
                }
                discrete.iter().map(|&a| decode_discrete(a, speed)).collect()
            }
            ActionMode::Continuous => {
                if continuous.len() != 3 * r {
                    return Err(bad(continuous.len(), &format!("({r}, 3)")));
                }
                continuous.chunks(3).map(|a| decode_continuous(a, speed)).collect()
            }
        }
    }

    /// Step every robot with its decoded action; writes the robots' rewards into `rewards`
    /// and their observations into `obs`. Returns `terminated` (the same for every robot).
    pub fn step_decoded(
        &mut self,
        actions: &[Decoded],
        rewards: &mut [f64],
        obs: &mut [f32],
    ) -> Result<bool, EnvError> {
        self.check_buffers(obs, Some(rewards))?;
        if actions.len() != self.n_robots() {
            return Err(EnvError::InvalidAction {
                value: format!("{} actions", actions.len()),
                reason: format!("expected one per robot ({})", self.n_robots()),
            });
        }
        let t_last = self.shared.base.t_len() - 1;
        let ws = &self.shared.base.workspace;
        let ep = self.ep.as_mut().ok_or(EnvError::NotReset)?;
        if ep.done {
            return Err(EnvError::EpisodeOver { t: ep.t });
        }
        for ((p, a), s) in ep.robots.iter_mut().zip(actions).zip(ep.sensed.iter_mut()) {
            *p = clip_move(ws, *p, a.delta);
            *s = a.sense;
        }
        ep.t += 1;
        let terminated = ep.t >= t_last;
        ep.done = terminated;
        self.own.fill(0.0);
        if actions.iter().any(|a| a.sense) {
            self.measure_all()?;
        }
        let cost = self.shared.base.config.measurement_cost;
        for (o, a) in self.own.iter_mut().zip(actions) {
            if a.sense {
                *o -= cost;
            }
        }
        match self.shared.config.reward {
            RewardSharing::PerAgent => rewards.copy_from_slice(&self.own),
            RewardSharing::Team => {
                let team: f64 = self.own.iter().sum();
                rewards.fill(team);
            }
        }
        self.write_obs(obs);
        Ok(terminated)
    }

    /// Decode and step (see [`MultiEnv::decode`] and [`MultiEnv::step_decoded`]).
    pub fn step(
        &mut self,
        discrete: &[i64],
        continuous: &[f32],
        rewards: &mut [f64],
        obs: &mut [f32],
    ) -> Result<bool, EnvError> {
        let a = self.decode(discrete, continuous)?;
        self.step_decoded(&a, rewards, obs)
    }

    /// Every robot that senses now measures every target (robot-major); the realised gains go
    /// to `own`.
    fn measure_all(&mut self) -> Result<(), EnvError> {
        let base = &self.shared.base;
        let Some(ep) = self.ep.as_mut() else {
            return Err(EnvError::NotReset);
        };
        let t = ep.t;
        ep.detected.fill(false);
        for (r, &robot) in ep.robots.iter().enumerate() {
            if !ep.sensed[r] {
                continue;
            }
            let mut gain = 0.0;
            for (j, tb) in self.beliefs.iter_mut().enumerate() {
                let y = base.data.trajectories[ep.targets[j]][t];
                let z = simulate_measurement(&base.config.sensor, sensing_seed(ep.seed, r, j), t, robot, y);
                ep.detected[j] |= z.is_some();
                ep.measurements[j].push(Measurement { t, robot, z });
                gain += tb.update(base, robot, t, z)?;
            }
            self.own[r] = gain;
        }
        Ok(())
    }

    fn write_obs(&mut self, out: &mut [f32]) {
        let Some(ep) = self.ep.as_ref() else { return };
        let base = &self.shared.base;
        let single_len = base.layout.len;
        let map = base.config.gain_map;
        if map {
            self.gain.fill(0.0);
        }
        for tb in self.beliefs.iter_mut() {
            if map {
                tb.prepare_obs(base, ep.t, Some(&mut self.gain_one));
                for (s, g) in self.gain.iter_mut().zip(&self.gain_one) {
                    *s += g;
                }
            } else {
                tb.prepare_obs(base, ep.t, None);
            }
        }
        for (j, tb) in self.beliefs.iter().enumerate() {
            let inp = ObsInput {
                belief: tb.belief(),
                class_belief: tb.class_belief(),
                robot: ep.robots[0],
                t: ep.t,
                t_len: base.t_len(),
                detected: ep.detected[j],
                n_measurements: ep.measurements[j].len(),
                gain: if j == 0 { &self.gain } else { &[] },
                nodes: None,
            };
            obs::write(
                &base.layout,
                &base.norm,
                &inp,
                &mut self.scratch[j * single_len..][..single_len],
            );
        }
        let layout = &self.shared.layout;
        let n_robots = self.shared.config.n_robots;
        let per_robot_measurements = (n_robots * base.t_len()) as f64;
        for (r, row) in out.chunks_mut(layout.len()).enumerate() {
            for (f, src) in layout.obs.fields.iter().zip(&layout.sources) {
                let o = &mut row[f.offset..f.offset + f.len];
                match *src {
                    Source::PerTarget { offset, len } => {
                        for (j, dst) in o.chunks_mut(len).enumerate() {
                            dst.copy_from_slice(&self.scratch[j * single_len + offset..][..len]);
                        }
                    }
                    Source::Shared { offset, len } => o.copy_from_slice(&self.scratch[offset..offset + len]),
                    Source::Robot => obs::robot_field(&base.norm, ep.robots[r], ep.t, base.t_len(), o),
                    Source::Measurements => {
                        for (dst, m) in o.iter_mut().zip(&ep.measurements) {
                            *dst = unit(m.len() as f64 / per_robot_measurements);
                        }
                    }
                    Source::Others => {
                        let others = ep.robots.iter().enumerate().filter(|&(k, _)| k != r);
                        for (dst, (_, p)) in o.chunks_mut(2).zip(others) {
                            dst[0] = base.norm.pos(0, p[0]);
                            dst[1] = base.norm.pos(1, p[1]);
                        }
                    }
                }
            }
        }
    }

    fn episode(&self) -> Result<&Episode, EnvError> {
        self.ep.as_ref().ok_or(EnvError::NotReset)
    }

    /// Current time index (0 before the first reset).
    pub fn t(&self) -> usize {
        self.ep.as_ref().map_or(0, |e| e.t)
    }

    /// The episode has terminated.
    pub fn done(&self) -> bool {
        self.ep.as_ref().is_some_and(|e| e.done)
    }

    /// Episode seed.
    pub fn seed(&self) -> Result<u64, EnvError> {
        Ok(self.episode()?.seed)
    }

    /// Robot positions.
    pub fn robots(&self) -> Result<&[Point], EnvError> {
        Ok(&self.episode()?.robots)
    }

    /// Trajectory index of each target in the split.
    pub fn targets(&self) -> Result<&[usize], EnvError> {
        Ok(&self.episode()?.targets)
    }

    /// Target `j`'s belief and class marginal.
    pub fn target_belief(&self, j: usize) -> Option<&TargetBelief<B>> {
        self.beliefs.get(j)
    }

    /// Measurements of target `j` so far (every robot's), in time order.
    pub fn measurements(&self, j: usize) -> &[Measurement] {
        self.ep.as_ref().and_then(|e| e.measurements.get(j)).map_or(&[], |m| m)
    }

    /// The summed unnormalised gain map of the next step on the full grid (empty when off).
    pub fn gain_map(&self) -> &[f64] {
        &self.gain
    }

    /// The robots' own rewards of the last step, before any sharing (uncosted at reset).
    pub fn own_rewards(&self) -> &[f64] {
        &self.own
    }

    fn target_index(&self, j: usize) -> Result<usize, EnvError> {
        let ep = self.episode()?;
        ep.targets.get(j).copied().ok_or_else(|| EnvError::InvalidConfig {
            field: "target",
            value: j.to_string(),
            reason: format!("the episode has {} targets", ep.targets.len()),
        })
    }

    /// Evaluation metrics of target `j` so far (the single env's, docs/DESIGN.md section 12).
    pub fn metrics(&self, j: usize) -> Result<EpisodeMetrics, EnvError> {
        let traj = self.target_index(j)?;
        Ok(episode_metrics(
            &self.shared.base,
            self.beliefs[j].belief(),
            traj,
            self.measurements(j),
        ))
    }

    /// Heap bytes held by this env beyond the shared state.
    pub fn heap_bytes(&self) -> usize {
        self.beliefs.iter().map(TargetBelief::heap_bytes).sum::<usize>()
            + (self.gain.capacity() + self.gain_one.capacity() + self.own.capacity()) * std::mem::size_of::<f64>()
            + self.scratch.capacity() * std::mem::size_of::<f32>()
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::testing::{shared, StubBelief};
    use super::super::super::{EnvConfig, RewardMode, TrackingEnv};
    use super::*;

    fn multi(base: Arc<EnvShared<StubBelief>>, r: usize, j: usize, reward: RewardSharing) -> MultiEnv<StubBelief> {
        let cfg = MultiConfig {
            n_robots: r,
            n_targets: j,
            reward,
        };
        MultiEnv::new(Arc::new(MultiShared::new(base, cfg).unwrap()))
    }

    #[test]
    fn one_robot_one_target_is_the_single_env_bitwise() {
        let traj = RewardMode::Trajectory(crate::gain::TrajectoryGain {
            weight: crate::gain::MetricWeight::new(2.5).unwrap(),
            cost: crate::gain::MetricWeight::new(0.3).unwrap(),
        });
        for mode in [RewardMode::Homotopic, RewardMode::Metric, traj] {
            let cfg = EnvConfig {
                reward_mode: mode,
                measurement_cost: 0.125,
                ..EnvConfig::default()
            };
            let base = shared(cfg, 20, 2);
            let mut single = TrackingEnv::new(base.clone());
            let mut m = multi(base.clone(), 1, 1, RewardSharing::Team);
            let (mut o1, mut o2, mut r) = (vec![0.0; single.obs_len()], vec![0.0; m.obs_len()], [0.0]);
            for seed in 0..4 {
                single.reset(seed, None, &mut o1).unwrap();
                m.reset(seed, None, &mut o2).unwrap();
                assert_eq!(o1, o2);
                let mut k = 0;
                loop {
                    let a = [(k * 7 + seed as i64) % 18];
                    let s = single.step(a[0], &[], &mut o1).unwrap();
                    let term = m.step(&a, &[], &mut r, &mut o2).unwrap();
                    assert_eq!(s.reward.to_bits(), r[0].to_bits(), "seed {seed} step {k}");
                    assert_eq!(o1, o2);
                    assert_eq!(s.terminated, term);
                    k += 1;
                    if term {
                        break;
                    }
                }
                assert_eq!(single.metrics().unwrap(), m.metrics(0).unwrap());
                assert_eq!(single.gain_map(), m.gain_map());
            }
        }
    }

    #[test]
    fn every_sensing_robot_measures_every_target_and_rewards_add_up() {
        let cfg = EnvConfig {
            reward_mode: RewardMode::Metric,
            ..EnvConfig::default()
        };
        let base = shared(cfg, 15, 2);
        let mut team = multi(base.clone(), 2, 3, RewardSharing::Team);
        let mut own = multi(base.clone(), 2, 3, RewardSharing::PerAgent);
        let n = team.n_robots() * team.obs_len();
        let (mut o, mut o2, mut r, mut r2) = (vec![0.0; n], vec![0.0; n], [0.0; 2], [0.0; 2]);
        team.reset(5, None, &mut o).unwrap();
        own.reset(5, None, &mut o2).unwrap();
        assert_eq!(o, o2);
        let ts = team.targets().unwrap().to_vec();
        assert_eq!(ts.len(), 3);
        for j in 0..3 {
            assert_eq!(team.measurements(j).len(), 2, "both robots measure at t = 0");
        }
        let mut positive = false;
        for k in 0..14 {
            let a = [10, if k % 3 == 0 { 9 } else { 0 }];
            let before: Vec<usize> = (0..3).map(|j| team.measurements(j).len()).collect();
            team.step(&a, &[], &mut r, &mut o).unwrap();
            own.step(&a, &[], &mut r2, &mut o2).unwrap();
            let sensing = a.iter().filter(|&&a| a >= 9).count();
            for (j, b) in before.iter().enumerate() {
                assert_eq!(team.measurements(j).len(), b + sensing);
                for m in &team.measurements(j)[*b..] {
                    assert_eq!(m.t, team.t());
                }
            }
            assert_eq!(r[0], r[1]);
            assert_eq!(r[0], r2[0] + r2[1]);
            if a[1] < 9 {
                assert_eq!(r2[1], 0.0);
            }
            positive |= r[0] > 0.0;
        }
        assert!(positive);
        // Each measurement is the simulated one of its (robot, target) seed.
        for (j, &traj) in ts.iter().enumerate() {
            let truth = &base.data.trajectories[traj];
            let ms = team.measurements(j);
            for m in ms {
                let z0 = simulate_measurement(&base.config.sensor, sensing_seed(5, 0, j), m.t, m.robot, truth[m.t]);
                let z1 = simulate_measurement(&base.config.sensor, sensing_seed(5, 1, j), m.t, m.robot, truth[m.t]);
                assert!(m.z == z0 || m.z == z1);
            }
        }
    }

    #[test]
    fn same_seed_same_episode_and_bad_arguments_are_named() {
        let base = shared(EnvConfig::default(), 12, 2);
        let mut a = multi(base.clone(), 2, 2, RewardSharing::Team);
        let mut b = multi(base.clone(), 2, 2, RewardSharing::Team);
        let n = 2 * a.obs_len();
        let run = |e: &mut MultiEnv<StubBelief>, seed: u64| {
            let mut o = vec![0.0; n];
            let mut r = [0.0; 2];
            e.reset(seed, None, &mut o).unwrap();
            let mut out = vec![o.clone()];
            let mut rs = vec![];
            for k in 0..11 {
                e.step(&[(k * 5) % 18, (k * 11) % 18], &[], &mut r, &mut o).unwrap();
                out.push(o.clone());
                rs.push(r);
            }
            (out, rs)
        };
        let x = run(&mut a, 3);
        let _ = run(&mut b, 4);
        assert_eq!(x, run(&mut b, 3));
        let mut o = vec![0.0; n];
        let e = a.reset(0, Some(&[1]), &mut o).unwrap_err().to_string();
        assert!(e.contains("targets"), "{e}");
        let e = a.reset(0, Some(&[1, 1]), &mut o).unwrap_err().to_string();
        assert!(e.contains("given twice"), "{e}");
        assert!(matches!(
            a.reset(0, Some(&[0, 99]), &mut o),
            Err(EnvError::TrajectoryOutOfRange { index: 99, .. })
        ));
        a.reset(0, Some(&[2, 0]), &mut o).unwrap();
        assert_eq!(a.targets().unwrap(), &[2, 0]);
        let mut r = [0.0; 2];
        let e = a.step(&[1], &[], &mut r, &mut o).unwrap_err().to_string();
        assert!(e.contains("2 robots") && e.contains("(2,)"), "{e}");
        assert!(matches!(
            a.step(&[1, 18], &[], &mut r, &mut o),
            Err(EnvError::InvalidAction { .. })
        ));
        assert!(matches!(
            a.step(&[1, 1], &[], &mut [0.0], &mut o),
            Err(EnvError::BufferSize { .. })
        ));
        let bad = MultiConfig {
            n_robots: 1,
            n_targets: 99,
            reward: RewardSharing::Team,
        };
        let e = MultiShared::new(base, bad).unwrap_err().to_string();
        assert!(e.contains("n_targets = 99"), "{e}");
    }

    #[test]
    fn others_field_holds_the_other_robots() {
        let base = shared(EnvConfig::default(), 10, 2);
        let mut m = multi(base.clone(), 3, 1, RewardSharing::Team);
        let d = m.obs_len();
        let mut o = vec![0.0; 3 * d];
        m.reset(1, None, &mut o).unwrap();
        let mut r = [0.0; 3];
        m.step(&[1, 3, 5], &[], &mut r, &mut o).unwrap();
        let f = m.shared().layout.obs.field("others").unwrap().clone();
        let rb = m.shared().layout.obs.field("robot").unwrap().clone();
        let norm = &base.norm;
        let ps = m.robots().unwrap().to_vec();
        for k in 0..3 {
            let row = &o[k * d..(k + 1) * d];
            assert_eq!(row[rb.offset], norm.pos(0, ps[k][0]));
            let others: Vec<f32> = (0..3)
                .filter(|&i| i != k)
                .flat_map(|i| [norm.pos(0, ps[i][0]), norm.pos(1, ps[i][1])])
                .collect();
            assert_eq!(&row[f.offset..f.offset + f.len], others.as_slice());
        }
    }
}
