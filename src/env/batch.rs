//! Many tracking envs stepped in one call (EnvPool-style), in parallel with rayon.
//!
//! The envs share one [`EnvShared`] (model, prior, trajectories, scene); each holds only its
//! belief and episode. Observations go to one contiguous `(N, D)` buffer.
//!
//! Autoreset modes (Gymnasium's `AutoresetMode`):
//! * [`Autoreset::NextStep`]: the step after an env's episode ended resets it with the seed
//!   given for it, ignores its action and reports reward 0, `terminated = truncated = false`.
//! * [`Autoreset::SameStep`] (stable-baselines3's `VecEnv`): an env whose episode ends in this
//!   step writes its last observation to the `final_obs` buffer and is reset at once with the
//!   seed given for it; the returned row is the new episode's first observation.
//!
//! `max_episode_steps` truncates an episode after that many steps (Gymnasium's `TimeLimit`);
//! `None` leaves termination at t = T - 1 alone.

use std::sync::Arc;

use rayon::prelude::*;

use super::{EnvError, EnvShared, Posterior, TrackingEnv};

/// When finished envs are reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// On the step after the episode ended (Gymnasium's default).
    NextStep,
    /// Within the ending step (stable-baselines3).
    SameStep,
}

/// Output buffers of one batched step (all with N rows).
pub struct BatchOut<'a> {
    /// Observations, `N * D`.
    pub obs: &'a mut [f32],
    /// Rewards.
    pub rewards: &'a mut [f64],
    /// Terminated flags.
    pub terminated: &'a mut [bool],
    /// Truncated flags.
    pub truncated: &'a mut [bool],
    /// Rows reset by this step (NextStep: the env was reset instead of stepped; SameStep: the
    /// episode ended and the row holds the new episode's first observation).
    pub reset: &'a mut [bool],
    /// SameStep only: last observation of the episodes that ended (`N * D`; other rows
    /// untouched). May be empty in NextStep mode.
    pub final_obs: &'a mut [f32],
}

/// Owned output buffers of a batch, for Rust code that steps a [`BatchEnv`] (the Python
/// binding writes into NumPy arrays instead).
#[derive(Debug, Clone, PartialEq)]
pub struct BatchBuffers {
    /// Observations, `N * D`.
    pub obs: Vec<f32>,
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// Rows reset by the last step.
    pub reset: Vec<bool>,
    /// Last observations of the episodes that ended (SameStep batches only, else empty).
    pub final_obs: Vec<f32>,
}

impl BatchBuffers {
    /// Zeroed buffers for `batch`.
    pub fn for_batch<B: Posterior>(batch: &BatchEnv<B>) -> Self {
        let (n, d) = (batch.len(), batch.obs_len());
        BatchBuffers {
            obs: vec![0.0; n * d],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            reset: vec![false; n],
            final_obs: if batch.mode == Autoreset::SameStep {
                vec![0.0; n * d]
            } else {
                Vec::new()
            },
        }
    }

    /// The buffers as the output of one [`BatchEnv::step`].
    pub fn out(&mut self) -> BatchOut<'_> {
        BatchOut {
            obs: &mut self.obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            reset: &mut self.reset,
            final_obs: &mut self.final_obs,
        }
    }
}

#[derive(Debug, Clone)]
struct Slot<B: Posterior> {
    env: TrackingEnv<B>,
    needs_reset: bool,
    /// Reset at least once by [`BatchEnv::reset`]; stepping a batch with a slot never reset is
    /// [`EnvError::NotReset`], like the single env.
    started: bool,
    elapsed: usize,
}

/// N envs over one shared state.
#[derive(Debug, Clone)]
pub struct BatchEnv<B: Posterior> {
    shared: Arc<EnvShared<B>>,
    slots: Vec<Slot<B>>,
    mode: Autoreset,
    max_episode_steps: Option<usize>,
}

impl<B: Posterior> BatchEnv<B> {
    /// `n >= 1` envs.
    pub fn new(
        shared: Arc<EnvShared<B>>,
        n: usize,
        mode: Autoreset,
        max_episode_steps: Option<usize>,
    ) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::InvalidConfig {
                field: "num_envs",
                value: "0".into(),
                reason: "need at least one env".into(),
            });
        }
        if max_episode_steps == Some(0) {
            return Err(EnvError::InvalidConfig {
                field: "max_episode_steps",
                value: "0".into(),
                reason: "must be >= 1".into(),
            });
        }
        Self::check_memory(&shared, n)?;
        let slots = (0..n)
            .map(|_| Slot {
                env: TrackingEnv::new(shared.clone()),
                needs_reset: true,
                started: false,
                elapsed: 0,
            })
            .collect();
        Ok(BatchEnv {
            shared,
            slots,
            mode,
            max_episode_steps,
        })
    }

    /// The memory `n` envs take, from the footprint of one env after a reset (its heap, its
    /// slot and its rows of the observation buffers); an [`EnvError::InvalidConfig`] naming
    /// `num_envs` when it exceeds the available memory ([`crate::memory::check`]).
    pub fn check_memory(shared: &Arc<EnvShared<B>>, n: usize) -> Result<(), EnvError> {
        let mut probe = TrackingEnv::new(shared.clone());
        let mut row = vec![0.0f32; shared.layout.len];
        probe.reset(0, None, &mut row)?;
        // Obs, final obs, masks and the scalar outputs, in the core and in the caller.
        let rows = 4 * (row.len() * std::mem::size_of::<f32>() + 18 + 32);
        let per_env = probe.heap_bytes() + std::mem::size_of::<Slot<B>>() + rows;
        crate::memory::check(n as u128, per_env as u128, 0, "env").map_err(|reason| EnvError::InvalidConfig {
            field: "num_envs",
            value: n.to_string(),
            reason,
        })
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Always false (a batch has at least one env).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Shared state.
    pub fn shared(&self) -> &Arc<EnvShared<B>> {
        &self.shared
    }

    /// Flat observation length D.
    pub fn obs_len(&self) -> usize {
        self.shared.layout.len
    }

    /// Env `i`.
    pub fn env(&self, i: usize) -> Option<&TrackingEnv<B>> {
        self.slots.get(i).map(|s| &s.env)
    }

    fn check(&self, what: &'static str, got: usize, expected: usize) -> Result<(), EnvError> {
        if got != expected {
            return Err(EnvError::BufferSize { what, expected, got });
        }
        Ok(())
    }

    /// Reset the envs where `mask[i]` (all when `mask` is `None`) with `seeds[i]` and optional
    /// trajectory indices; writes their rows of `obs`.
    pub fn reset(
        &mut self,
        seeds: &[u64],
        trajectories: Option<&[Option<usize>]>,
        mask: Option<&[bool]>,
        obs: &mut [f32],
    ) -> Result<(), EnvError> {
        let (n, d) = (self.len(), self.obs_len());
        self.check("seeds", seeds.len(), n)?;
        self.check("observations", obs.len(), n * d)?;
        if let Some(m) = mask {
            self.check("reset_mask", m.len(), n)?;
        }
        if let Some(tr) = trajectories {
            self.check("trajectories", tr.len(), n)?;
            let len = self.shared.data.len();
            if let Some(&Some(i)) = tr.iter().find(|t| t.is_some_and(|i| i >= len)) {
                return Err(EnvError::TrajectoryOutOfRange { index: i, len });
            }
        }
        self.slots
            .par_iter_mut()
            .zip(obs.par_chunks_mut(d))
            .enumerate()
            .try_for_each(|(i, (slot, row))| {
                if mask.is_some_and(|m| !m[i]) {
                    return Ok(());
                }
                slot.needs_reset = false;
                slot.started = true;
                slot.elapsed = 0;
                slot.env.reset(seeds[i], trajectories.and_then(|t| t[i]), row)
            })
    }

    /// Step every env. Discrete mode reads `discrete` (length N), continuous mode reads
    /// `continuous` (`N * 3`). `seeds[i]` is used when env `i` is reset by this step. Every
    /// action is validated before any env moves.
    pub fn step(
        &mut self,
        discrete: &[i64],
        continuous: &[f32],
        seeds: &[u64],
        out: BatchOut<'_>,
    ) -> Result<(), EnvError> {
        let (n, d) = (self.len(), self.obs_len());
        if self.slots.iter().any(|s| !s.started) {
            return Err(EnvError::NotReset);
        }
        let cont = self.shared.config.action_mode == super::ActionMode::Continuous;
        if cont {
            self.check("actions", continuous.len(), n * 3)?;
        } else {
            self.check("actions", discrete.len(), n)?;
        }
        self.check("seeds", seeds.len(), n)?;
        self.check("observations", out.obs.len(), n * d)?;
        self.check("rewards", out.rewards.len(), n)?;
        self.check("terminated", out.terminated.len(), n)?;
        self.check("truncated", out.truncated.len(), n)?;
        self.check("reset", out.reset.len(), n)?;
        let same = self.mode == Autoreset::SameStep;
        if same {
            self.check("final_obs", out.final_obs.len(), n * d)?;
        }
        // Validate every action first, so a bad action leaves the batch untouched.
        let decode = |i: usize, s: &Slot<B>| {
            s.env
                .decode(
                    discrete.get(i).copied().unwrap_or(0),
                    continuous.get(3 * i..3 * i + 3).unwrap_or(&[]),
                )
                .map_err(|e| match e {
                    EnvError::InvalidAction { value, reason } => EnvError::InvalidAction {
                        value: format!("{value} (env {i})"),
                        reason,
                    },
                    other => other,
                })
        };
        for (i, s) in self.slots.iter().enumerate() {
            if !s.needs_reset || same {
                decode(i, s)?;
            }
        }
        let max_steps = self.max_episode_steps;
        let final_iter: Vec<Option<&mut [f32]>> = if same {
            out.final_obs.chunks_mut(d).map(Some).collect()
        } else {
            (0..n).map(|_| None).collect()
        };
        self.slots
            .par_iter_mut()
            .zip(out.obs.par_chunks_mut(d))
            .zip(out.rewards.par_iter_mut())
            .zip(out.terminated.par_iter_mut())
            .zip(out.truncated.par_iter_mut())
            .zip(out.reset.par_iter_mut())
            .zip(final_iter.into_par_iter())
            .enumerate()
            .try_for_each(|(i, ((((((slot, row), rew), term), trunc), reset), fin))| {
                *rew = 0.0;
                *term = false;
                *trunc = false;
                *reset = false;
                if slot.needs_reset {
                    // NextStep (or a SameStep batch never reset): reset instead of stepping.
                    slot.needs_reset = false;
                    slot.elapsed = 0;
                    *reset = true;
                    return slot.env.reset(seeds[i], None, row);
                }
                let a = decode(i, slot)?;
                let o = slot.env.step_decoded(a, row)?;
                slot.elapsed += 1;
                *rew = o.reward;
                *term = o.terminated;
                *trunc = !o.terminated && max_steps.is_some_and(|m| slot.elapsed >= m);
                if *term || *trunc {
                    if let Some(fin) = fin {
                        fin.copy_from_slice(row);
                        slot.elapsed = 0;
                        *reset = true;
                        slot.env.reset(seeds[i], None, row)?;
                    } else {
                        slot.needs_reset = true;
                    }
                }
                Ok(())
            })
    }

    /// Discrete action masks of every env, `N * 18` (all true for an env awaiting reset).
    pub fn action_masks(&self, out: &mut [bool]) -> Result<(), EnvError> {
        let m = super::action::N_DISCRETE;
        self.check("masks", out.len(), self.len() * m)?;
        for (s, row) in self.slots.iter().zip(out.chunks_mut(m)) {
            if s.needs_reset {
                row.fill(true);
            } else {
                s.env.action_mask(row)?;
            }
        }
        Ok(())
    }

    /// Evaluation metrics of the envs where `mask[i]` (None elsewhere, and for envs never
    /// reset), computed in parallel.
    pub fn metrics_where(&self, mask: &[bool]) -> Result<Vec<Option<super::EpisodeMetrics>>, EnvError> {
        self.check("metrics_mask", mask.len(), self.len())?;
        self.slots
            .par_iter()
            .zip(mask.par_iter())
            .map(|(s, &m)| if m { s.env.metrics().map(Some) } else { Ok(None) })
            .collect()
    }

    /// Heap bytes held by the envs beyond the shared state (mean per env).
    pub fn heap_bytes_per_env(&self) -> usize {
        self.slots.iter().map(|s| s.env.heap_bytes()).sum::<usize>() / self.len()
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::shared;
    use super::super::EnvConfig;
    use super::*;

    #[test]
    fn batch_matches_single_envs_with_next_step_autoreset() {
        let sh = shared(EnvConfig::default(), 8, 2);
        let n = 5;
        let d = sh.layout.len;
        let mut batch = BatchEnv::new(sh.clone(), n, Autoreset::NextStep, None).unwrap();
        let seeds: Vec<u64> = (0..n as u64).map(|i| 100 + i).collect();
        let mut b = BatchBuffers::for_batch(&batch);
        batch.reset(&seeds, None, None, &mut b.obs).unwrap();
        let mut singles: Vec<TrackingEnv<_>> = (0..n).map(|_| TrackingEnv::new(sh.clone())).collect();
        let mut so = vec![vec![0.0; d]; n];
        for i in 0..n {
            singles[i].reset(seeds[i], None, &mut so[i]).unwrap();
            assert_eq!(&b.obs[i * d..(i + 1) * d], &so[i][..]);
        }
        let next: Vec<u64> = (0..n as u64).map(|i| 200 + i).collect();
        let mut single_done = vec![false; n];
        for step in 0..20 {
            let acts: Vec<i64> = (0..n).map(|i| ((step * 3 + i * 5) % 18) as i64).collect();
            batch.step(&acts, &[], &next, b.out()).unwrap();
            for i in 0..n {
                if single_done[i] {
                    singles[i].reset(next[i], None, &mut so[i]).unwrap();
                    single_done[i] = false;
                    assert!(b.reset[i] && b.rewards[i] == 0.0 && !b.terminated[i]);
                } else {
                    let r = singles[i].step(acts[i], &[], &mut so[i]).unwrap();
                    assert_eq!(r.reward, b.rewards[i]);
                    assert_eq!(r.terminated, b.terminated[i]);
                    single_done[i] = r.terminated;
                }
                assert_eq!(&b.obs[i * d..(i + 1) * d], &so[i][..], "env {i} step {step}");
            }
        }
        assert!(batch.heap_bytes_per_env() < 1 << 20);
    }

    #[test]
    fn same_step_autoreset_and_truncation() {
        let sh = shared(EnvConfig::default(), 6, 1);
        let (n, d) = (3, sh.layout.len);
        let mut batch = BatchEnv::new(sh.clone(), n, Autoreset::SameStep, Some(3)).unwrap();
        let mut b = BatchBuffers::for_batch(&batch);
        batch.reset(&[1, 2, 3], None, None, &mut b.obs).unwrap();
        let mut single = TrackingEnv::new(sh.clone());
        let mut so = vec![0.0; d];
        single.reset(1, None, &mut so).unwrap();
        for step in 1..=3 {
            batch.step(&[4, 4, 4], &[], &[7, 8, 9], b.out()).unwrap();
            single.step(4, &[], &mut so).unwrap();
            if step < 3 {
                assert!(!b.truncated[0] && !b.reset[0]);
                assert_eq!(&b.obs[..d], &so[..]);
            } else {
                assert!(b.truncated[0] && !b.terminated[0] && b.reset[0]);
                assert_eq!(&b.final_obs[..d], &so[..]);
                single.reset(7, None, &mut so).unwrap();
                assert_eq!(&b.obs[..d], &so[..]);
            }
        }
        // A bad action anywhere leaves every env untouched.
        let t_before: Vec<usize> = (0..n).map(|i| batch.env(i).unwrap().t()).collect();
        let err = batch.step(&[1, 30, 1], &[], &[0, 0, 0], b.out()).unwrap_err();
        assert!(err.to_string().contains("30 (env 1)"), "{err}");
        let t_after: Vec<usize> = (0..n).map(|i| batch.env(i).unwrap().t()).collect();
        assert_eq!(t_before, t_after);
        let mut masks = vec![false; n * 18];
        batch.action_masks(&mut masks).unwrap();
        assert!(masks[0] && masks[9]);
    }

    #[test]
    fn step_before_reset_is_refused() {
        let sh = shared(EnvConfig::default(), 6, 1);
        let mut batch = BatchEnv::new(sh.clone(), 3, Autoreset::NextStep, None).unwrap();
        let mut b = BatchBuffers::for_batch(&batch);
        let e = batch.step(&[4, 4, 4], &[], &[0, 0, 0], b.out()).unwrap_err();
        assert!(matches!(e, EnvError::NotReset), "{e}");
        assert!(
            (0..3).all(|i| batch.env(i).unwrap().seed().is_err()),
            "no env was reset"
        );
        // A partial reset leaves an env that was never reset: still refused.
        batch
            .reset(&[1, 2, 3], None, Some(&[true, false, true]), &mut b.obs)
            .unwrap();
        assert!(matches!(
            batch.step(&[4, 4, 4], &[], &[0, 0, 0], b.out()),
            Err(EnvError::NotReset)
        ));
        batch.reset(&[1, 2, 3], None, None, &mut b.obs).unwrap();
        batch.step(&[4, 4, 4], &[], &[0, 0, 0], b.out()).unwrap();
    }

    #[test]
    fn too_many_envs_is_an_error_before_allocating() {
        let sh = shared(EnvConfig::default(), 6, 1);
        for n in [1usize << 40, 10_000_000_000] {
            let e = BatchEnv::new(sh.clone(), n, Autoreset::NextStep, None).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("num_envs") && msg.contains("per env") && msg.contains("available"),
                "{msg}"
            );
        }
    }
}
