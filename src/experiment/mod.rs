//! The tracking experiment of the paper (section VI): one test trajectory through the whole
//! protocol (initial measurement, heatcube, OPTW nodes, plan, travel, sense, update, replan)
//! and its evaluation metrics (docs/DESIGN.md sections 11-12), and batches of episodes in parallel.
//!
//! * [`ExperimentConfig`] (module [`mod@config`]).
//! * [`run_episode`], [`EpisodeResult`] and its per-measurement and per-replanning records;
//!   the protocol loop itself ([`run_protocol`]) and one replanning ([`replan`]), which the
//!   env's reference policy shares (module [`mod@episode`]).
//! * Calibration metrics: coverage of the posterior-predictive regions and the prior
//!   predictive log-likelihood (module [`mod@calibration`]).
//! * [`run_batch`] (rayon), [`episode_seed`] (module [`mod@batch`]).
//! * The one summary of a set of episodes: [`Summary`], its [`COLUMNS`], [`summarize`] and
//!   [`format_table`] (module [`mod@summary`]).

pub mod batch;
pub mod calibration;
pub mod config;
pub mod episode;
mod error;
pub mod summary;

pub use batch::{episode_seed, run_batch, run_batch_indices};
pub use calibration::Coverage;
pub use config::ExperimentConfig;
pub use episode::{
    replan, run_episode, run_protocol, EpisodeResult, EpisodeSeeds, MeasurementRecord, ProtocolRun, ReplanRecord,
    Replanning, StopReason,
};
pub use error::ExperimentError;
pub use summary::{format_rows, format_table, median, summarize, Column, EpisodeOutcome, Summary, TableStyle, COLUMNS};
