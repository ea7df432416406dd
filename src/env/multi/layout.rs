//! The per-robot observation of the multi env: the single env's fields, per target where they
//! describe a target, plus the other robots' positions.
//!
//! | key | length | content |
//! |---|---|---|
//! | `class_belief`, `homotopic_belief` | J H | the single env's field of each target, target-major |
//! | `detected` | J | a robot's measurement of the target in the last sensing step was a detection |
//! | `gain_map` | ny nx | the sum over targets of the single env's unnormalised gain maps, divided by its maximum |
//! | `n_measurements` | J | measurements of the target so far / (R T) |
//! | `others` | 2 (R - 1) | the other robots' positions in robot order, normalised like `robot` (absent for R = 1) |
//! | `pred_cov`, `pred_mean`, `weights` | J x the single length | the single env's field of each target |
//! | `robot` | 3 | this robot's position and the time, as in the single env |
//!
//! With one robot and one target the layout and every value are the single env's.

use super::super::obs::{ObsField, ObsLayout};

/// Where a field of the multi layout comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Source {
    /// The single field at this offset and length, once per target.
    PerTarget { offset: usize, len: usize },
    /// The single field at this offset, written once (the gain map).
    Shared { offset: usize, len: usize },
    /// The observing robot's own `robot` field.
    Robot,
    /// The other robots' positions.
    Others,
    /// Measurements per target over `R T`.
    Measurements,
}

/// The multi layout and where each of its fields comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiLayout {
    /// The fields, in sorted key order, and the row length.
    pub obs: ObsLayout,
    pub(crate) sources: Vec<Source>,
}

impl MultiLayout {
    /// The layout for `n_robots` robots and `n_targets` targets over the single `layout`.
    pub fn new(single: &ObsLayout, n_robots: usize, n_targets: usize) -> MultiLayout {
        let mut parts: Vec<(&'static str, Vec<f32>, Vec<f32>, Source)> = Vec::new();
        for f in &single.fields {
            let (offset, len) = (f.offset, f.len);
            let src = match f.name {
                "gain_map" => Source::Shared { offset, len },
                "robot" => Source::Robot,
                "n_measurements" => Source::Measurements,
                _ => Source::PerTarget { offset, len },
            };
            let (lo, hi) = match src {
                Source::Shared { .. } | Source::Robot => (f.low.clone(), f.high.clone()),
                _ => (f.low.repeat(n_targets), f.high.repeat(n_targets)),
            };
            parts.push((f.name, lo, hi, src));
        }
        if n_robots > 1 {
            let n = 2 * (n_robots - 1);
            parts.push(("others", vec![-1.0; n], vec![1.0; n], Source::Others));
        }
        parts.sort_by_key(|p| p.0);
        let mut fields = Vec::with_capacity(parts.len());
        let mut sources = Vec::with_capacity(parts.len());
        let mut offset = 0;
        for (name, low, high, src) in parts {
            let len = low.len();
            fields.push(ObsField {
                name,
                offset,
                len,
                low,
                high,
            });
            sources.push(src);
            offset += len;
        }
        MultiLayout {
            obs: ObsLayout { fields, len: offset },
            sources,
        }
    }

    /// Row length.
    pub fn len(&self) -> usize {
        self.obs.len
    }

    /// Never empty (the robot field is always there).
    pub fn is_empty(&self) -> bool {
        self.obs.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::obs::ClassView;

    #[test]
    fn one_robot_one_target_is_the_single_layout() {
        let single = ObsLayout::new(4, 7, 30, 0, ClassView::Index);
        assert_eq!(MultiLayout::new(&single, 1, 1).obs, single);
    }

    #[test]
    fn fields_are_sorted_contiguous_and_sized() {
        let single = ObsLayout::new(4, 7, 30, 0, ClassView::Index);
        let m = MultiLayout::new(&single, 3, 2);
        let names: Vec<_> = m.obs.fields.iter().map(|f| f.name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        assert!(names.contains(&"others"));
        let mut off = 0;
        for f in &m.obs.fields {
            assert_eq!(f.offset, off);
            off += f.len;
        }
        assert_eq!(off, m.len());
        assert_eq!(m.obs.field("others").unwrap().len, 4);
        assert_eq!(m.obs.field("class_belief").unwrap().len, 8);
        assert_eq!(m.obs.field("gain_map").unwrap().len, 30);
        assert_eq!(m.obs.field("robot").unwrap().len, 3);
        assert_eq!(m.obs.field("weights").unwrap().len, 14);
    }
}
