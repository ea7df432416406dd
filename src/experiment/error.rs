//! Errors of the experiment runner.

use crate::belief::{BeliefError, ModelError};
use crate::planner::PlannerError;

/// Errors raised while configuring or running a tracking experiment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A configuration field has a value outside its domain.
    #[error("invalid experiment setting {field} = {value}: {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A test trajectory does not fit the model (length) or has a non-finite point.
    #[error("test trajectory {index}: {reason}")]
    Trajectory {
        /// Index of the trajectory in the batch (0 for a single episode).
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The model could not be prepared (for example an invalid sensor override).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A belief update failed.
    #[error("belief update at t = {t}: {source}")]
    Belief {
        /// Time of the measurement.
        t: usize,
        /// The belief's error.
        source: BeliefError,
    },
    /// Planning or travelling failed.
    #[error("planning at t = {t}: {source}")]
    Planner {
        /// Time of the replanning.
        t: usize,
        /// The planner's error.
        source: PlannerError,
    },
}
