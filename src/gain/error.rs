//! Errors of the gain area.

/// Errors raised while choosing or computing an information gain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GainError {
    /// A gain kind that is not known.
    #[error("unknown gain kind {value:?}; expected \"homotopic\" or \"metric\"")]
    UnknownKind {
        /// The name given.
        value: String,
    },
}
