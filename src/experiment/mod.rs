//! The tracking experiment of the paper (section VI): one test trajectory through the whole
//! protocol (initial measurement, heatcube, OPTW nodes, plan, travel, sense, update, replan)
//! and its evaluation metrics (SPEC section 8), and batches of episodes in parallel.
//!
//! * [`ExperimentConfig`] (module [`mod@config`]).
//! * [`run_episode`], [`EpisodeResult`] and its per-measurement and per-replanning records;
//!   the protocol loop itself ([`run_protocol`]) and one replanning ([`replan`]), which the
//!   env's reference policy shares (module [`mod@episode`]).
//! * The ground-truth mixture of the metrics (module [`mod@truth`]).
//! * Calibration metrics: coverage of the posterior-predictive regions and the prior
//!   predictive log-likelihood (module [`mod@calibration`]).
//! * [`run_batch`] (rayon), [`episode_seed`], [`summarize`] (module [`mod@batch`]).

pub mod batch;
pub mod calibration;
pub mod config;
pub mod episode;
mod error;
pub mod truth;

pub use calibration::Coverage;
pub use batch::{episode_seed, median, run_batch, run_batch_indices, summarize, Summary};
pub use config::ExperimentConfig;
pub use episode::{
    replan, run_episode, run_protocol, EpisodeResult, EpisodeSeeds, MeasurementRecord, ProtocolRun, ReplanRecord,
    Replanning, StopReason,
};
pub use error::ExperimentError;
pub use truth::ground_truth_belief;
