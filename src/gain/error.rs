//! Errors of the gain area.

/// Errors raised while choosing or computing an information gain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GainError {
    /// A gain kind that is not known.
    #[error("unknown gain kind {value:?}; expected one of \"homotopic\", \"metric\", \"hybrid[:<weight>]\", \"gated[:<weight>]\", \"trajectory[:<mu>[:<cost>]]\"")]
    UnknownKind {
        /// The name given.
        value: String,
    },
    /// A hybrid, gated or trajectory gain weight outside `[0, MetricWeight::MAX]`.
    #[error("gain weight must be a number in [0, 1e12], got {value}")]
    BadWeight {
        /// The weight given.
        value: f64,
    },
    /// An argument of the crossing probability (a joint mean or covariance entry, or the
    /// ray) that is not usable.
    #[error("{field} = {value}: {reason}")]
    BadCrossingArgument {
        /// The argument, with its index (`cov[0][2]`).
        field: String,
        /// Its value.
        value: f64,
        /// What is wrong with it.
        reason: String,
    },
}
