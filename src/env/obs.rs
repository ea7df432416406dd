//! The observation: a flat `f32` vector made of named fields, with exact bounds.
//!
//! Fields, in this (alphabetical, as `gymnasium.spaces.Dict` sorts them) order:
//!
//! | key | length | bounds | content |
//! |---|---|---|---|
//! | `class_belief` | H | [0, 1] | posterior probability of each class (the mixture's class marginal) |
//! | `detected` | 1 | {0, 1} | the last measurement was a detection |
//! | `gain_map` | ny * nx | [0, 1] | expected gain of sensing at each grid cell at t + 1, divided by its maximum (masked cells 0; all 0 at t = T - 1); only when the gain map is on |
//! | `homotopic_belief` | H | [0, 1] | `p(h \| rho_t)`, the class belief of the partial signature alone |
//! | `n_measurements` | 1 | [0, 1] | measurements taken so far (t = 0 included) / T |
//! | `node_value` | ny * nx | [0, 1] | best reachable planner node of each cell, over its maximum ([`super::nodes`]); only with the node view on |
//! | `node_wait` | ny * nx | [0, 1] | steps to the cell's earliest reachable node / (T - 1), 1 if none; only with the node view on |
//! | `pred_cov` | 6 | [0, 1] x2, [-1, 1] | MAP component's covariance at t then t + 1: `sd_x / (sd_x + hx)`, `sd_y / (sd_y + hy)`, correlation |
//! | `pred_mean` | 4 | [-1, 1] | MAP component's mean at t then t + 1, normalised like the robot, clipped |
//! | `robot` | 3 | [-1, 1] x2, [0, 1] | robot x, y normalised by the scene box (`(x - cx) / hx`), time `t / (T - 1)` |
//! | `weights` | K | [0, 1] | component weights |
//!
//! `(cx, cy)` is the centre of the robot's workspace box (the bounding box of the domain and
//! the sensing grid, see [`super::action::Workspace`]) and `(hx, hy)` its half-widths. The
//! MAP component is the one with the largest weight; at `t = T - 1` "t + 1" means `t`.
//!
//! ## Class views
//!
//! The three class-indexed fields above (`class_belief`, `homotopic_belief`, `weights`) are
//! the index view ([`ClassView::Index`], the default): slot `h` is the `h`-th class of the
//! fitted model, so their meaning and length follow one dataset's class list and component
//! count. The ranked view ([`ClassView::Ranked`]) replaces them with fields of fixed length
//! [`RANKED_SLOTS`] whose meaning is the same on every dataset of a scene:
//!
//! | key | length | bounds | content |
//! |---|---|---|---|
//! | `class_rank` | R | [0, 1] | the R largest class probabilities, largest first (0 past the class count) |
//! | `homotopic_rank` | R | [0, 1] | `p(h \| rho_t)` of those same R classes, in that order |
//! | `weight_rank` | R | [0, 1] | the R largest component weights, largest first |
//!
//! Ties are broken by the lower index, so the order is a function of the belief alone. With
//! the spatial fields (`gain_map`, `node_value`, `node_wait`, `pred_mean`, `pred_cov`,
//! `robot`), nothing a ranked observation holds depends on how a dataset orders or counts its
//! classes, and a policy trained on one dataset of a scene (synthetic ATC) reads another's
//! (real ATC hours) with the same meaning.

use std::str::FromStr;

use nalgebra::Matrix2;

use super::Posterior;

/// Entries of each ranked class field ([`ClassView::Ranked`]).
pub const RANKED_SLOTS: usize = 4;

/// How the class-indexed fields are laid out (module docs, "Class views").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
pub enum ClassView {
    /// One slot per class and per component of the fitted model, in the model's order.
    #[default]
    Index,
    /// The [`RANKED_SLOTS`] largest class probabilities and component weights, largest first.
    Ranked,
}

impl ClassView {
    /// The names of the views, in the order of the variants: `"index"`, `"ranked"`.
    pub const NAMES: [&'static str; 2] = ["index", "ranked"];

    /// The view's name (one of [`ClassView::NAMES`]).
    pub fn name(self) -> &'static str {
        match self {
            ClassView::Index => Self::NAMES[0],
            ClassView::Ranked => Self::NAMES[1],
        }
    }
}

impl FromStr for ClassView {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [ClassView::Index, ClassView::Ranked]
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| format!("class_view must be one of {:?}, got {s:?}", Self::NAMES))
    }
}

/// One named field of the flat observation.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsField {
    /// Key of the field in the Dict observation.
    pub name: &'static str,
    /// Offset in the flat vector.
    pub offset: usize,
    /// Number of entries.
    pub len: usize,
    /// Lower bound of each entry.
    pub low: Vec<f32>,
    /// Upper bound of each entry.
    pub high: Vec<f32>,
}

/// The fields of the flat observation and its total length.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsLayout {
    /// Fields in flat order.
    pub fields: Vec<ObsField>,
    /// Total length.
    pub len: usize,
}

impl ObsLayout {
    /// Layout for `n_classes` classes, `n_components` components, a gain map of
    /// `gain_cells` cells (0: no gain map) and node maps of `node_cells` cells (0: none), the
    /// class fields in the `view`'s form.
    pub fn new(
        n_classes: usize,
        n_components: usize,
        gain_cells: usize,
        node_cells: usize,
        view: ClassView,
    ) -> ObsLayout {
        let mut fields = Vec::new();
        let mut offset = 0;
        let mut push = |name: &'static str, low: Vec<f32>, high: Vec<f32>| {
            let len = low.len();
            fields.push(ObsField {
                name,
                offset,
                len,
                low,
                high,
            });
            offset += len;
        };
        let r = RANKED_SLOTS;
        let ranked = view == ClassView::Ranked;
        if ranked {
            push("class_rank", vec![0.0; r], vec![1.0; r]);
        } else {
            push("class_belief", vec![0.0; n_classes], vec![1.0; n_classes]);
        }
        push("detected", vec![0.0], vec![1.0]);
        if gain_cells > 0 {
            push("gain_map", vec![0.0; gain_cells], vec![1.0; gain_cells]);
        }
        if ranked {
            push("homotopic_rank", vec![0.0; r], vec![1.0; r]);
        } else {
            push("homotopic_belief", vec![0.0; n_classes], vec![1.0; n_classes]);
        }
        push("n_measurements", vec![0.0], vec![1.0]);
        if node_cells > 0 {
            push("node_value", vec![0.0; node_cells], vec![1.0; node_cells]);
            push("node_wait", vec![0.0; node_cells], vec![1.0; node_cells]);
        }
        let cov_lo = vec![0.0, 0.0, -1.0, 0.0, 0.0, -1.0];
        push("pred_cov", cov_lo, vec![1.0; 6]);
        push("pred_mean", vec![-1.0; 4], vec![1.0; 4]);
        push("robot", vec![-1.0, -1.0, 0.0], vec![1.0; 3]);
        if ranked {
            push("weight_rank", vec![0.0; r], vec![1.0; r]);
        } else {
            push("weights", vec![0.0; n_components], vec![1.0; n_components]);
        }
        ObsLayout { fields, len: offset }
    }

    /// The field named `name`.
    pub fn field(&self, name: &str) -> Option<&ObsField> {
        self.fields.iter().find(|f| f.name == name)
    }
}

/// Affine map of the domain's bounding box onto `[-1, 1]^2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normaliser {
    /// Centre of the box.
    pub centre: [f64; 2],
    /// Half-widths of the box (> 0).
    pub half: [f64; 2],
}

impl Normaliser {
    /// From `[xmin, xmax, ymin, ymax]`.
    pub fn from_bounds(b: [f64; 4]) -> Normaliser {
        Normaliser {
            centre: [(b[0] + b[1]) / 2.0, (b[2] + b[3]) / 2.0],
            half: [((b[1] - b[0]) / 2.0).max(1e-9), ((b[3] - b[2]) / 2.0).max(1e-9)],
        }
    }

    /// Coordinate `i` of `v` normalised and clipped to `[-1, 1]` (NaN maps to 0).
    #[inline]
    pub fn pos(&self, i: usize, v: f64) -> f32 {
        let u = (v - self.centre[i]) / self.half[i];
        if u.is_nan() {
            0.0
        } else {
            u.clamp(-1.0, 1.0) as f32
        }
    }

    /// `sd / (sd + half_i)` in `[0, 1]` for a variance along axis `i`.
    #[inline]
    pub fn spread(&self, i: usize, var: f64) -> f32 {
        let sd = var.max(0.0).sqrt();
        if sd.is_finite() {
            (sd / (sd + self.half[i])).clamp(0.0, 1.0) as f32
        } else {
            1.0
        }
    }
}

/// Clamp to `[0, 1]` (NaN maps to 0).
#[inline]
pub fn unit(v: f64) -> f32 {
    if v.is_nan() {
        0.0
    } else {
        v.clamp(0.0, 1.0) as f32
    }
}

fn correlation(s: &Matrix2<f64>) -> f32 {
    let d = s[(0, 0)] * s[(1, 1)];
    if d > 0.0 && d.is_finite() {
        let r = s[(0, 1)] / d.sqrt();
        if r.is_nan() {
            0.0
        } else {
            r.clamp(-1.0, 1.0) as f32
        }
    } else {
        0.0
    }
}

/// The `robot` field: `(x - cx) / hx`, `(y - cy) / hy` (clipped to `[-1, 1]`) and
/// `t / (T - 1)`, written into `o` (length 3).
#[inline]
pub fn robot_field(norm: &Normaliser, robot: [f64; 2], t: usize, t_len: usize, o: &mut [f32]) {
    o[0] = norm.pos(0, robot[0]);
    o[1] = norm.pos(1, robot[1]);
    o[2] = unit(t as f64 / (t_len - 1).max(1) as f64);
}

/// The indices of the `k` largest entries of `v`, largest first, ties to the lower index (NaN
/// ranks last).
fn top_indices(v: &[f64], k: usize) -> Vec<usize> {
    let key = |i: usize| if v[i].is_nan() { f64::NEG_INFINITY } else { v[i] };
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| key(b).total_cmp(&key(a)).then(a.cmp(&b)));
    idx.truncate(k);
    idx
}

/// `o[j] = unit(v[idx[j]])`, 0 past `idx`.
fn write_ranked(o: &mut [f32], v: &[f64], idx: &[usize]) {
    o.fill(0.0);
    for (dst, &i) in o.iter_mut().zip(idx) {
        *dst = unit(v[i]);
    }
}

/// Everything the observation is made of at one time.
pub struct ObsInput<'a, B: Posterior> {
    /// The belief.
    pub belief: &'a B,
    /// Its class marginal.
    pub class_belief: &'a [f64],
    /// Robot position.
    pub robot: [f64; 2],
    /// Time index.
    pub t: usize,
    /// Trajectory length T.
    pub t_len: usize,
    /// The last measurement was a detection.
    pub detected: bool,
    /// Measurements taken so far.
    pub n_measurements: usize,
    /// Unnormalised gain map on the full grid (empty when off).
    pub gain: &'a [f64],
    /// The planner's node maps (None when off).
    pub nodes: Option<&'a super::nodes::NodeView>,
}

/// Write the observation into `out` (length `layout.len`). The values of every field are
/// inside the field's bounds by construction (each is clamped or a ratio in range).
pub fn write<B: Posterior>(layout: &ObsLayout, norm: &Normaliser, inp: &ObsInput<'_, B>, out: &mut [f32]) {
    let b = inp.belief;
    let weights = b.weights();
    let map = crate::eval::argmax(weights).unwrap_or(0);
    let t1 = (inp.t + 1).min(inp.t_len - 1);
    for f in &layout.fields {
        let o = &mut out[f.offset..f.offset + f.len];
        match f.name {
            "class_belief" => {
                for (dst, &v) in o.iter_mut().zip(inp.class_belief) {
                    *dst = unit(v);
                }
            }
            "class_rank" => write_ranked(o, inp.class_belief, &top_indices(inp.class_belief, f.len)),
            "homotopic_rank" => write_ranked(o, b.homotopic_belief(), &top_indices(inp.class_belief, f.len)),
            "weight_rank" => write_ranked(o, weights, &top_indices(weights, f.len)),
            "detected" => o[0] = inp.detected as u8 as f32,
            "gain_map" => {
                let m = inp.gain.iter().copied().fold(0.0, f64::max);
                if m > 0.0 && m.is_finite() {
                    for (dst, &v) in o.iter_mut().zip(inp.gain) {
                        *dst = unit(v / m);
                    }
                } else {
                    o.fill(0.0);
                }
            }
            "homotopic_belief" => {
                for (dst, &v) in o.iter_mut().zip(b.homotopic_belief()) {
                    *dst = unit(v);
                }
            }
            "n_measurements" => o[0] = unit(inp.n_measurements as f64 / inp.t_len as f64),
            "node_value" | "node_wait" => match inp.nodes {
                Some(v) => o.copy_from_slice(if f.name == "node_value" { &v.value } else { &v.wait }),
                None => o.fill(0.0),
            },
            "pred_cov" => {
                for (k, t) in [inp.t, t1].into_iter().enumerate() {
                    let (_, s) = b.marginal(map, t);
                    o[3 * k] = norm.spread(0, s[(0, 0)]);
                    o[3 * k + 1] = norm.spread(1, s[(1, 1)]);
                    o[3 * k + 2] = correlation(&s);
                }
            }
            "pred_mean" => {
                for (k, t) in [inp.t, t1].into_iter().enumerate() {
                    let (m, _) = b.marginal(map, t);
                    o[2 * k] = norm.pos(0, m[0]);
                    o[2 * k + 1] = norm.pos(1, m[1]);
                }
            }
            "robot" => robot_field(norm, inp.robot, inp.t, inp.t_len, o),
            "weights" => {
                for (dst, &v) in o.iter_mut().zip(weights) {
                    *dst = unit(v);
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_sorted_and_contiguous() {
        let l = ObsLayout::new(13, 39, 144, 0, ClassView::Index);
        let names: Vec<_> = l.fields.iter().map(|f| f.name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        let mut off = 0;
        for f in &l.fields {
            assert_eq!(f.offset, off);
            assert_eq!(f.low.len(), f.len);
            assert_eq!(f.high.len(), f.len);
            off += f.len;
        }
        assert_eq!(off, l.len);
        assert_eq!(l.len, 13 + 1 + 144 + 13 + 1 + 6 + 4 + 3 + 39);
        assert!(ObsLayout::new(2, 2, 0, 0, ClassView::Index).field("gain_map").is_none());
        let l = ObsLayout::new(2, 2, 5, 5, ClassView::Index);
        let names: Vec<_> = l.fields.iter().map(|f| f.name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        assert_eq!(l.field("node_wait").unwrap().len, 5);
        assert_eq!(l.len, 2 + 1 + 5 + 2 + 1 + 10 + 6 + 4 + 3 + 2);
    }

    #[test]
    fn the_ranked_view_has_fixed_lengths_in_sorted_order() {
        for (h, k) in [(2, 3), (13, 39), (40, 120)] {
            let l = ObsLayout::new(h, k, 144, 144, ClassView::Ranked);
            let names: Vec<_> = l.fields.iter().map(|f| f.name).collect();
            let mut sorted = names.clone();
            sorted.sort();
            assert_eq!(names, sorted);
            assert!(l.field("class_belief").is_none() && l.field("weights").is_none());
            for name in ["class_rank", "homotopic_rank", "weight_rank"] {
                assert_eq!(l.field(name).unwrap().len, RANKED_SLOTS);
            }
            assert_eq!(l.len, 3 * RANKED_SLOTS + 1 + 144 + 1 + 2 * 144 + 6 + 4 + 3);
        }
    }

    #[test]
    fn top_indices_rank_largest_first_ties_to_the_lower_index() {
        assert_eq!(top_indices(&[0.1, 0.5, 0.5, 0.2], 3), vec![1, 2, 3]);
        assert_eq!(top_indices(&[f64::NAN, 0.3], 2), vec![1, 0]);
        assert_eq!(top_indices(&[0.7], 4), vec![0]);
        let mut o = [9.0_f32; 4];
        write_ranked(&mut o, &[0.7, 0.3], &top_indices(&[0.7, 0.3], 4));
        assert_eq!(o, [0.7, 0.3, 0.0, 0.0]);
        assert_eq!(ClassView::from_str("ranked"), Ok(ClassView::Ranked));
        assert!(ClassView::from_str("rank").unwrap_err().contains("\"rank\""));
    }

    #[test]
    fn normaliser_bounds() {
        let n = Normaliser::from_bounds([-10.0, 10.0, -5.0, 5.0]);
        assert_eq!(n.pos(0, 10.0), 1.0);
        assert_eq!(n.pos(1, -100.0), -1.0);
        assert_eq!(n.pos(0, f64::NAN), 0.0);
        assert!(n.spread(0, 1e30) <= 1.0);
        assert_eq!(n.spread(0, 0.0), 0.0);
        assert_eq!(n.spread(0, f64::INFINITY), 1.0);
    }
}
