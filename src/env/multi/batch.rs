//! Many multi envs over one [`MultiShared`], stepped in parallel with rayon (the single-target
//! batch's path, [`crate::env::BatchEnv`]). Rows of the buffers are env-major, robot-minor:
//! observations `(N, R, D)`, rewards `(N, R)`, discrete actions `(N, R)`, continuous
//! `(N, R, 3)`.
//!
//! An env whose episode ends in a step writes its last observations to `final_obs` and is
//! reset at once with the seed given for it (stable-baselines3's same-step autoreset); its
//! returned rows are the new episode's first observations.

use std::sync::Arc;

use rayon::prelude::*;

use super::{MultiEnv, MultiShared};
use crate::env::{ActionMode, EnvError, EpisodeMetrics, Posterior};

/// Output buffers of one batched step.
pub struct MultiBatchOut<'a> {
    /// Observations, `N R D`.
    pub obs: &'a mut [f32],
    /// Rewards, `N R`.
    pub rewards: &'a mut [f64],
    /// Terminated flags, `N`.
    pub terminated: &'a mut [bool],
    /// Last observations of the episodes that ended, `N R D` (other rows untouched).
    pub final_obs: &'a mut [f32],
}

/// N multi envs.
#[derive(Debug, Clone)]
pub struct MultiBatch<B: Posterior> {
    shared: Arc<MultiShared<B>>,
    envs: Vec<MultiEnv<B>>,
    /// Per env, the per-target metrics of its last finished episode.
    finished: Vec<Vec<EpisodeMetrics>>,
}

impl<B: Posterior> MultiBatch<B> {
    /// `n >= 1` envs over `shared`.
    pub fn new(shared: Arc<MultiShared<B>>, n: usize) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::InvalidConfig {
                field: "num_envs",
                value: "0".into(),
                reason: "must be >= 1".into(),
            });
        }
        Self::check_memory(&shared, n)?;
        let envs = (0..n).map(|_| MultiEnv::new(Arc::clone(&shared))).collect();
        Ok(MultiBatch {
            shared,
            envs,
            finished: vec![Vec::new(); n],
        })
    }

    /// The memory `n` envs take, from the footprint of one env after a reset (its heap and its
    /// rows of the buffers); an [`EnvError::InvalidConfig`] naming `num_envs` when it exceeds
    /// the available memory ([`crate::memory::check`]).
    pub fn check_memory(shared: &Arc<MultiShared<B>>, n: usize) -> Result<(), EnvError> {
        let mut probe = MultiEnv::new(Arc::clone(shared));
        let r = shared.config.n_robots;
        let mut rows = vec![0.0f32; r * shared.obs_len()];
        probe.reset(0, None, &mut rows)?;
        // Obs and final obs, in the core and in the caller, and the rewards.
        let buffers = 4 * rows.len() * std::mem::size_of::<f32>() + 2 * r * 8 + 2;
        let per_env = probe.heap_bytes() + std::mem::size_of::<MultiEnv<B>>() + buffers;
        crate::memory::check(n as u128, per_env as u128, 0, "env").map_err(|reason| EnvError::InvalidConfig {
            field: "num_envs",
            value: n.to_string(),
            reason,
        })
    }

    /// Number of envs N.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Env `i`.
    pub fn env(&self, i: usize) -> Option<&MultiEnv<B>> {
        self.envs.get(i)
    }

    /// Per-target metrics of env `i`'s last finished episode (empty before its first end):
    /// taken before the same-step reset.
    pub fn finished_metrics(&self, i: usize) -> Option<&[EpisodeMetrics]> {
        self.finished.get(i).map(Vec::as_slice)
    }

    fn row(&self) -> usize {
        self.shared.config.n_robots * self.shared.obs_len()
    }

    fn check(&self, what: &'static str, got: usize, per_env: usize) -> Result<(), EnvError> {
        let expected = self.len() * per_env;
        if got != expected {
            return Err(EnvError::BufferSize { what, expected, got });
        }
        Ok(())
    }

    /// Reset every env with its seed (targets chosen by the seed).
    pub fn reset(&mut self, seeds: &[u64], obs: &mut [f32]) -> Result<(), EnvError> {
        let row = self.row();
        self.check("seeds", seeds.len(), 1)?;
        self.check("observation", obs.len(), row)?;
        self.envs
            .par_iter_mut()
            .zip(obs.par_chunks_mut(row))
            .zip(seeds.par_iter())
            .try_for_each(|((env, o), &s)| env.reset(s, None, o))
    }

    /// Step every env (actions in the configured mode; the other slice may be empty); envs
    /// that end are reset with `seeds[i]` (see the module docs).
    pub fn step(
        &mut self,
        discrete: &[i64],
        continuous: &[f32],
        seeds: &[u64],
        out: MultiBatchOut<'_>,
    ) -> Result<(), EnvError> {
        let r = self.shared.config.n_robots;
        let row = self.row();
        self.check("seeds", seeds.len(), 1)?;
        self.check("observation", out.obs.len(), row)?;
        self.check("final_obs", out.final_obs.len(), row)?;
        self.check("rewards", out.rewards.len(), r)?;
        self.check("terminated", out.terminated.len(), 1)?;
        let (da, ca) = match self.shared.base.config.action_mode {
            ActionMode::Discrete => {
                self.check("actions", discrete.len(), r)?;
                (r, 0)
            }
            ActionMode::Continuous => {
                self.check("actions", continuous.len(), 3 * r)?;
                (0, 3 * r)
            }
        };
        let n = self.len();
        let disc: Vec<&[i64]> = (0..n).map(|i| &discrete[i * da..(i + 1) * da]).collect();
        let cont: Vec<&[f32]> = (0..n).map(|i| &continuous[i * ca..(i + 1) * ca]).collect();
        self.envs
            .par_iter_mut()
            .zip(out.obs.par_chunks_mut(row))
            .zip(out.final_obs.par_chunks_mut(row))
            .zip(out.rewards.par_chunks_mut(r))
            .zip(out.terminated.par_iter_mut())
            .zip(disc.into_par_iter().zip(cont.into_par_iter()))
            .zip(seeds.par_iter().zip(self.finished.par_iter_mut()))
            .try_for_each(|((((((env, o), fo), rw), term), (d, c)), (&s, fin))| {
                let done = env.step(d, c, rw, o)?;
                *term = done;
                if done {
                    fo.copy_from_slice(o);
                    fin.clear();
                    for j in 0..env.n_targets() {
                        fin.push(env.metrics(j)?);
                    }
                    env.reset(s, None, o)?;
                }
                Ok(())
            })
    }
}
