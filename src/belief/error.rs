//! Errors of the belief area: fitting and model files ([`ModelError`]) and the online
//! posterior ([`BeliefError`]).

use std::path::PathBuf;

/// Errors raised while fitting, validating, saving or loading a [`super::HomotopicModel`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The dataset has no trajectory, or no trajectory in some class.
    #[error("cannot fit a model: {reason}")]
    EmptyData {
        /// What is empty.
        reason: String,
    },
    /// The dataset is internally inconsistent (lengths, class indices).
    #[error("inconsistent dataset: {reason}")]
    InconsistentData {
        /// What does not match.
        reason: String,
    },
    /// A coordinate of a training trajectory is NaN or infinite.
    #[error("trajectory {trajectory} has a non-finite coordinate at sample {sample}: {value:?}")]
    NonFinite {
        /// Trajectory index in the dataset.
        trajectory: usize,
        /// Sample index within the trajectory.
        sample: usize,
        /// The offending point.
        value: [f64; 2],
    },
    /// A class word is not reduced or uses a letter outside `±1..±n_obstacles`.
    #[error("invalid class word {word}: {reason}")]
    InvalidWord {
        /// The word, as the paper writes it.
        word: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A class has fewer training trajectories than mixture components.
    #[error("class {class} has {n_samples} trajectories, fewer than its {n_components} components")]
    TooFewSamples {
        /// The class word.
        class: String,
        /// Number of trajectories of the class.
        n_samples: usize,
        /// Components asked for.
        n_components: usize,
    },
    /// A fitted covariance is not positive definite even with the ridge.
    #[error(
        "covariance of component {component} of class {class} is not positive definite at EM iteration \
         {iteration} (ridge {ridge:e}); increase reg_covar"
    )]
    NotPositiveDefinite {
        /// The class word.
        class: String,
        /// Component index within the class.
        component: usize,
        /// EM iteration (0 = initialisation).
        iteration: usize,
        /// The ridge that was added to the diagonal.
        ridge: f64,
    },
    /// A configuration value is out of range.
    #[error("invalid configuration {field} = {value}: {reason}")]
    InvalidConfig {
        /// Field name.
        field: &'static str,
        /// The value given.
        value: String,
        /// The allowed range.
        reason: String,
    },
    /// The dataset's scene is not a built-in scene (use `fit_with_scene`).
    #[error(transparent)]
    Scene(#[from] crate::SceneError),
    /// Model parts given to `from_parts` (or read from a file) are inconsistent.
    #[error("invalid model: {reason}")]
    InvalidModel {
        /// What is inconsistent.
        reason: String,
    },
    /// Reading or writing a model file failed.
    #[error("model file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The file does not start with the model-file magic bytes.
    #[error("{path} is not a hig-env model file (bad magic header)")]
    NotAModelFile {
        /// The file.
        path: PathBuf,
    },
    /// The file was written in another format version.
    #[error("model file {path} has format version {found}; this build reads version {supported}")]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this build reads and writes.
        supported: u32,
    },
    /// The file is shorter than its header says.
    #[error("model file {path} is truncated: {found} payload bytes, header says {expected}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Payload length recorded in the header.
        expected: u64,
        /// Payload bytes present.
        found: u64,
    },
    /// The file is damaged (checksum mismatch, undecodable payload, trailing bytes).
    #[error("model file {path} is corrupt: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
}

impl ModelError {
    /// True for the errors about a model file's content (magic, version, truncation,
    /// corruption, invalid stored model), as opposed to I/O or fitting errors.
    pub fn is_file_format(&self) -> bool {
        matches!(
            self,
            ModelError::NotAModelFile { .. }
                | ModelError::UnsupportedVersion { .. }
                | ModelError::Truncated { .. }
                | ModelError::Corrupt { .. }
        )
    }
}

/// Errors raised by the online posterior [`super::Belief`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BeliefError {
    /// A time index at or beyond the trajectory length.
    #[error("time {t} is out of range: the model has T = {t_len} samples (0..{t_len})")]
    TimeOutOfRange {
        /// The time asked for.
        t: usize,
        /// T.
        t_len: usize,
    },
    /// `joint` needs `t + 1 < T`.
    #[error("time {t} has no successor: joint blocks need t + 1 < T = {t_len}")]
    NoNextTime {
        /// The time asked for.
        t: usize,
        /// T.
        t_len: usize,
    },
    /// A measurement earlier than the previous one.
    #[error("measurement at time {t} arrives after one at time {last}; measurements must come in non-decreasing time")]
    TimeOrder {
        /// Time of the new measurement.
        t: usize,
        /// Time of the previous measurement.
        last: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("{what} is not finite: {value:?}")]
    NonFinite {
        /// `robot` or `measurement`.
        what: &'static str,
        /// The value given.
        value: [f64; 2],
    },
    /// A coordinate beyond `±MAX_COORD` (1e150 m), where the update's products overflow.
    #[error("{what} {value:?} is out of range: coordinates must lie within ±1e150 m")]
    TooLarge {
        /// `robot` or `measurement`.
        what: &'static str,
        /// The value given.
        value: [f64; 2],
    },
    /// A component index out of range.
    #[error("component {c} is out of range: the model has {n} components")]
    ComponentOutOfRange {
        /// The index asked for.
        c: usize,
        /// Number of components.
        n: usize,
    },
}
