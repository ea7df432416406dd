//! The tracking environment: a robot senses a pedestrian replayed from a dataset, its belief
//! is the homotopic Gaussian mixture, its reward the realised information gain.
//!
//! * [`config`]: [`EnvConfig`], [`RewardMode`], [`ActionMode`].
//! * [`action`]: action encodings, moving inside the domain, action masks.
//! * [`obs`]: the flat observation, its named fields and exact bounds.
//! * [`nodes`]: the planner's reachable nodes as an observation (opt-in).
//! * [`rng`]: stateless per-(seed, t) randomness, shared with the experiment runner.
//! * [`shared`]: [`EnvShared`], what the envs of a batch share (model, split, layout).
//! * [`metrics`]: [`EpisodeMetrics`] of an episode, the same for every env.
//! * [`single`]: [`TrackingEnv`], the single-episode state machine.
//! * [`batch`]: [`BatchEnv`], N envs over one shared model, stepped in parallel.
//! * [`target_belief`]: [`target_belief::TargetBelief`], one target's belief and the realised gain of
//!   measuring it (shared by both envs).
//! * [`multi`]: several robots tracking several pedestrians at once.
//! * [`mod@reference`]: the paper's plan-travel-sense protocol run directly on the belief.
//! * [`Posterior`] (`belief_trait.rs`): what the env needs from the online belief; `belief_impl.rs`
//!   implements it for [`crate::belief::Belief`].

pub mod action;
pub mod batch;
mod belief_impl;
mod belief_trait;
pub mod config;
mod error;
pub mod metrics;
pub mod multi;
pub mod nodes;
pub mod obs;
pub mod reference;
pub mod rng;
pub mod shared;
pub mod single;
pub mod target_belief;

pub use batch::{Autoreset, BatchBuffers, BatchEnv, BatchOut};
pub use belief_trait::Posterior;
pub use config::{parse_reward_mode, ActionMode, EnvConfig, RewardMode};
pub use error::EnvError;
pub use metrics::{episode_metrics, EpisodeMetrics};
pub use obs::{ClassView, ObsField, ObsLayout, RANKED_SLOTS};
pub use reference::{plan_next, run_reference, PlanConfig, ReferenceEpisode};
pub use shared::EnvShared;
pub use single::{StepOutcome, TrackingEnv};
pub use target_belief::RETAINED_DETECTIONS;

#[cfg(test)]
pub(crate) mod testing;
