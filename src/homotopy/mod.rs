//! Homotopy classes of paths in the punctured plane, as h-signature words.
//!
//! * [`Word`]: a word over the letters `±1..±n` (obstacle numbers with a crossing direction),
//!   its free-group reduction and prefix compatibility.
//! * [`mod@signature`]: the h-signature of a polyline in a [`crate::Scene`] (paper section III-A),
//!   with half-open crossing tests so the word does not depend on where samples fall.

pub mod signature;
mod word;

pub use signature::{segment_crossings, signature, PartialSignature};
pub use word::{Word, WordParseError};
