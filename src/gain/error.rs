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
    /// A hybrid or gated gain weight that is not finite and >= 0.
    #[error("gain weight must be finite and >= 0, got {value}")]
    BadWeight {
        /// The weight given.
        value: f64,
    },
}
