//! Signature words and their free-group algebra.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// An h-signature word: letters `+k` (ray k crossed left to right) and `-k` (right to left).
///
/// Words print as the paper writes them, `(+1,+2,-2)`; the empty word prints `()`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
pub struct Word(pub Vec<i32>);

/// Error parsing a word from text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("cannot parse signature word {text:?}: {reason}")]
pub struct WordParseError {
    /// The text given.
    pub text: String,
    /// What is wrong with it.
    pub reason: String,
}

impl Word {
    /// The empty word `()`.
    pub fn empty() -> Word {
        Word(Vec::new())
    }

    /// A word from letters; every letter must be non-zero.
    pub fn new(letters: Vec<i32>) -> Result<Word, WordParseError> {
        if letters.contains(&0) {
            return Err(WordParseError {
                text: format!("{letters:?}"),
                reason: "letter 0 is not allowed".into(),
            });
        }
        Ok(Word(letters))
    }

    /// The letters.
    pub fn letters(&self) -> &[i32] {
        &self.0
    }

    /// Number of letters.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// True for the empty word.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Last letter, if any.
    pub fn last(&self) -> Option<i32> {
        self.0.last().copied()
    }

    /// Append `letter` with free-group cancellation: if the word ends in `-letter`, that letter
    /// is removed instead. On a reduced word this keeps the word reduced.
    pub fn push_reduced(&mut self, letter: i32) {
        if self.0.last() == Some(&-letter) {
            self.0.pop();
        } else {
            self.0.push(letter);
        }
    }

    /// Free-group reduction: cancel adjacent pairs `(a, -a)` until none is left (stack method).
    pub fn reduced(&self) -> Word {
        let mut out = Word(Vec::with_capacity(self.0.len()));
        for &a in &self.0 {
            out.push_reduced(a);
        }
        out
    }

    /// True when no adjacent pair `(a, -a)` remains.
    pub fn is_reduced(&self) -> bool {
        self.0.windows(2).all(|w| w[0] != -w[1])
    }

    /// The inverse word: letters reversed and negated (the signature of the reversed path).
    pub fn inverse(&self) -> Word {
        Word(self.0.iter().rev().map(|&a| -a).collect())
    }

    /// Concatenation `self · other` (unreduced).
    pub fn concat(&self, other: &Word) -> Word {
        let mut v = self.0.clone();
        v.extend_from_slice(&other.0);
        Word(v)
    }

    /// Prefix test: `self` is a prefix of `other` (the paper's compatibility of a partial
    /// signature `rho = self` with a class word `h = other`; both should be reduced).
    pub fn is_prefix_of(&self, other: &Word) -> bool {
        other.0.starts_with(&self.0)
    }

    /// Largest obstacle number used in the word (0 for the empty word).
    pub fn max_obstacle(&self) -> u32 {
        self.0.iter().map(|a| a.unsigned_abs()).max().unwrap_or(0)
    }
}

impl fmt::Display for Word {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("(")?;
        for (i, a) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{a:+}")?;
        }
        f.write_str(")")
    }
}

impl FromStr for Word {
    type Err = WordParseError;

    /// Parse `(+1,-2,+10)` (spaces allowed, `+` optional) or `()`.
    fn from_str(s: &str) -> Result<Word, WordParseError> {
        let err = |reason: &str| WordParseError {
            text: s.to_string(),
            reason: reason.to_string(),
        };
        let t = s.trim();
        let inner = t
            .strip_prefix('(')
            .and_then(|r| r.strip_suffix(')'))
            .ok_or_else(|| err("expected parentheses, e.g. (+1,-2)"))?;
        if inner.trim().is_empty() {
            return Ok(Word::empty());
        }
        let mut letters = Vec::new();
        for part in inner.split(',') {
            let p = part.trim();
            let v: i32 = p.parse().map_err(|_| err(&format!("letter {p:?} is not an integer")))?;
            if v == 0 {
                return Err(err("letter 0 is not allowed"));
            }
            letters.push(v);
        }
        Ok(Word(letters))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduce_and_print() {
        let w = Word(vec![1, 2, -2, 3, -3, -1, 4]);
        assert_eq!(w.reduced(), Word(vec![4]));
        assert_eq!(Word(vec![1, 2, -2]).to_string(), "(+1,+2,-2)");
        assert_eq!(Word::empty().to_string(), "()");
        assert_eq!("(+1, -12,3)".parse::<Word>().unwrap(), Word(vec![1, -12, 3]));
        assert_eq!("()".parse::<Word>().unwrap(), Word::empty());
        assert!("(+1,0)".parse::<Word>().is_err());
        assert!("1,2".parse::<Word>().is_err());
        assert!("(a)".parse::<Word>().is_err());
    }

    #[test]
    fn prefix_inverse() {
        let h = Word(vec![1, -2, 3]);
        assert!(Word::empty().is_prefix_of(&h));
        assert!(Word(vec![1, -2]).is_prefix_of(&h));
        assert!(!Word(vec![-2]).is_prefix_of(&h));
        assert_eq!(h.inverse(), Word(vec![-3, 2, -1]));
        assert_eq!(h.concat(&h.inverse()).reduced(), Word::empty());
    }
}
