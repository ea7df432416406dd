//! Errors of the data layer: every variant names the file and, where there is one, the line.

use crate::SceneError;

/// An error reading, cleaning or splitting pedestrian data.
///
/// Line numbers are 1-based, as an editor shows them; columns are 1-based too.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// A file or folder does not exist.
    #[error("{path}: no such file or folder")]
    NotFound {
        /// The path asked for.
        path: String,
    },
    /// The operating system refused to read a file.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// The file.
        file: String,
        /// The system's message.
        message: String,
    },
    /// The file holds no data row at all.
    #[error("{file}: line 1: the file is empty (no data rows)")]
    EmptyFile {
        /// The file.
        file: String,
    },
    /// The first line is a header (no number in it) and the data follows it: the readers take
    /// files without headers, and a folder walk used to skip such a file without a word.
    #[error("{file}: line {line}: a header line ({text:?}) before the data ({format}); remove it")]
    HeaderLine {
        /// The file.
        file: String,
        /// Line number of the header.
        line: usize,
        /// The header's text (at most 80 characters).
        text: String,
        /// The format of the data that follows.
        format: &'static str,
    },
    /// The last line of the file stops part-way (fewer fields than the format has, no final
    /// line break): the file was cut off while being written or copied.
    #[error("{file}: line {line}: truncated line ({detail}), and the file ends without a line break")]
    TruncatedLine {
        /// The file.
        file: String,
        /// Line number.
        line: usize,
        /// What is missing, e.g. `5 of 6 fields`.
        detail: String,
    },
    /// A row has another number of columns than the format.
    #[error("{file}: line {line}: {found} columns, expected {expected} ({format})")]
    WrongColumnCount {
        /// The file.
        file: String,
        /// Line number.
        line: usize,
        /// Columns the format has.
        expected: usize,
        /// Columns found.
        found: usize,
        /// The format being read.
        format: &'static str,
    },
    /// A field that must be a finite number is not one.
    #[error("{file}: line {line}: column {column} ({field}): {value:?} is not a finite number")]
    BadNumber {
        /// The file.
        file: String,
        /// Line number.
        line: usize,
        /// Column number.
        column: usize,
        /// Name of the field.
        field: &'static str,
        /// The text found.
        value: String,
    },
    /// A field parses but its value is not allowed (a negative count, an odd number of
    /// coordinates, ...).
    #[error("{file}: line {line}: {field} = {value:?}: {reason}")]
    BadValue {
        /// The file.
        file: String,
        /// Line number.
        line: usize,
        /// Name of the field.
        field: &'static str,
        /// The text found.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// The file is of another known format than the one asked for.
    #[error("{file}: line {line}: this looks like {found}, not {expected}")]
    OtherFormat {
        /// The file.
        file: String,
        /// Line number where the format was recognised.
        line: usize,
        /// The format asked for.
        expected: &'static str,
        /// The format it looks like (or a description of what was seen).
        found: String,
    },
    /// A file declares more rows than it has (Implicit-Crowds scenario counts).
    #[error("{file}: line {line}: file ends early: {what}")]
    MissingRows {
        /// The file.
        file: String,
        /// Line number of the end of the file.
        line: usize,
        /// What was still expected.
        what: String,
    },
    /// A scene built from a data file is invalid.
    #[error("{file}: {source}")]
    Scene {
        /// The file the scene came from.
        file: String,
        /// The scene error.
        source: SceneError,
    },
    /// A configuration value is out of range.
    #[error("invalid data configuration: {field} = {value}: {reason}")]
    InvalidConfig {
        /// The parameter.
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// No class survives class selection.
    #[error("scene {scene}: no class has at least {min_class_count} training tracks ({summary})")]
    NoClasses {
        /// Scene name.
        scene: String,
        /// The threshold used.
        min_class_count: usize,
        /// Counts per class of the cleaned tracks, e.g. `(+1)x7, ()x40`.
        summary: String,
    },
    /// The synthetic generator failed for a scene.
    #[error("synthetic data for scene {scene}: {message}")]
    Synthetic {
        /// Scene name.
        scene: String,
        /// The generator's message.
        message: String,
    },
    /// Neither real data nor the synthetic generator is available for a scene.
    #[error("no data for scene {scene}: {reason}")]
    NoData {
        /// Scene name.
        scene: String,
        /// What was looked for.
        reason: String,
    },
}

impl DataError {
    /// The file the error is about, if any.
    pub fn file(&self) -> Option<&str> {
        match self {
            DataError::NotFound { path } => Some(path),
            DataError::Io { file, .. }
            | DataError::EmptyFile { file }
            | DataError::HeaderLine { file, .. }
            | DataError::TruncatedLine { file, .. }
            | DataError::WrongColumnCount { file, .. }
            | DataError::BadNumber { file, .. }
            | DataError::BadValue { file, .. }
            | DataError::OtherFormat { file, .. }
            | DataError::MissingRows { file, .. }
            | DataError::Scene { file, .. } => Some(file),
            _ => None,
        }
    }

    /// The 1-based line the error is about, if any (1 for an empty file).
    pub fn line(&self) -> Option<usize> {
        match self {
            DataError::EmptyFile { .. } => Some(1),
            DataError::TruncatedLine { line, .. }
            | DataError::HeaderLine { line, .. }
            | DataError::WrongColumnCount { line, .. }
            | DataError::BadNumber { line, .. }
            | DataError::BadValue { line, .. }
            | DataError::OtherFormat { line, .. }
            | DataError::MissingRows { line, .. } => Some(*line),
            _ => None,
        }
    }

    pub(crate) fn config(field: &'static str, value: impl std::fmt::Display, reason: &str) -> DataError {
        DataError::InvalidConfig {
            field,
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}
