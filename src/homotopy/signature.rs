//! h-signatures of polylines (paper section III-A, Fig. 2b).
//!
//! Segment `[a, b]` crosses ray k (vertical, at `x = o_k.x`, from `o_k.y` up to `top_k`) when
//! `o_k.x` lies in the half-open interval `(min(a.x, b.x), max(a.x, b.x)]` and the segment's
//! height at `x = o_k.x` lies in `[o_k.y, top_k]`. A point with `x = o_k.x` therefore counts
//! as lying right of the ray, so a sample exactly on a ray is counted once, never twice.
//! A rightward crossing appends `+k`, a leftward one `-k`, in the order met along the segment.

use super::Word;
use crate::scene::{Point, Scene, SceneError};

/// Append the letters of the rays crossed by the segment `a -> b`, in order along it.
pub fn segment_crossings(scene: &Scene, a: Point, b: Point, out: &mut Vec<i32>) {
    if a[0] == b[0] {
        return;
    }
    let (lo, hi) = if a[0] < b[0] { (a[0], b[0]) } else { (b[0], a[0]) };
    let rays = &scene.rays;
    // Rays are sorted by x: first ray with x > lo, then all with x <= hi.
    let start = rays.partition_point(|r| r.origin[0] <= lo);
    let end = rays.partition_point(|r| r.origin[0] <= hi);
    let hit = |r: &crate::scene::Ray| {
        let s = (r.origin[0] - a[0]) / (b[0] - a[0]);
        let y = a[1] + s * (b[1] - a[1]);
        y >= r.origin[1] && y <= r.top
    };
    if a[0] < b[0] {
        for r in &rays[start..end] {
            if hit(r) {
                out.push(r.obstacle as i32);
            }
        }
    } else {
        for r in rays[start..end].iter().rev() {
            if hit(r) {
                out.push(-(r.obstacle as i32));
            }
        }
    }
}

fn check_path(path: &[Point]) -> Result<(), SceneError> {
    if path.is_empty() {
        return Err(SceneError::InvalidPath("the path is empty".into()));
    }
    if let Some((i, p)) = path
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(SceneError::InvalidPath(format!("point {i} is not finite: {p:?}")));
    }
    Ok(())
}

/// Unreduced h-signature of the polyline `path` (at least one point, all finite).
pub fn signature(scene: &Scene, path: &[Point]) -> Result<Word, SceneError> {
    check_path(path)?;
    let mut out = Vec::new();
    for w in path.windows(2) {
        segment_crossings(scene, w[0], w[1], &mut out);
    }
    Ok(Word(out))
}

impl Scene {
    /// Unreduced h-signature of `path` (see [`signature`]).
    pub fn signature(&self, path: &[Point]) -> Result<Word, SceneError> {
        signature(self, path)
    }

    /// Reduced h-signature of `path`: the label of its homotopy class.
    pub fn reduced_signature(&self, path: &[Point]) -> Result<Word, SceneError> {
        Ok(signature(self, path)?.reduced())
    }
}

/// The partial signature `rho_t` of a growing polyline, kept reduced as points arrive
/// (the paper's rough path through the measurements, joined in time order).
#[derive(Debug, Default, PartialEq)]
pub struct PartialSignature {
    last: Option<Point>,
    word: Word,
    scratch: Vec<i32>,
}

impl Clone for PartialSignature {
    fn clone(&self) -> Self {
        PartialSignature {
            last: self.last,
            word: self.word.clone(),
            scratch: self.scratch.clone(),
        }
    }

    /// Reuses the buffers of `self`.
    fn clone_from(&mut self, src: &Self) {
        self.last = src.last;
        self.word.0.clone_from(&src.word.0);
        self.scratch.clone_from(&src.scratch);
    }
}

impl PartialSignature {
    /// An empty partial signature (no point yet).
    pub fn new() -> Self {
        Self::default()
    }

    /// Add the next point of the polyline; returns the letters the new segment crossed.
    pub fn push(&mut self, scene: &Scene, p: Point) -> &[i32] {
        self.scratch.clear();
        if let Some(last) = self.last {
            segment_crossings(scene, last, p, &mut self.scratch);
            for &a in &self.scratch {
                self.word.push_reduced(a);
            }
        }
        self.last = Some(p);
        &self.scratch
    }

    /// The reduced word so far.
    pub fn word(&self) -> &Word {
        &self.word
    }

    /// The last point added.
    pub fn last_point(&self) -> Option<Point> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_above_and_below() {
        let s = Scene::builtin("sim3").unwrap(); // obstacles 1 (-3,1), 2 (0,-3), 3 (3,1)
        let above = [[-10.0, 5.0], [10.0, 5.0]];
        assert_eq!(s.signature(&above).unwrap(), Word(vec![1, 2, 3]));
        let below = [[-10.0, -8.0], [10.0, -8.0]];
        assert_eq!(s.signature(&below).unwrap(), Word(vec![]));
        let mid = [[-10.0, 0.0], [10.0, 0.0]];
        assert_eq!(s.signature(&mid).unwrap(), Word(vec![2]));
        let back = [[10.0, 0.0], [-10.0, 0.0]];
        assert_eq!(s.signature(&back).unwrap(), Word(vec![-2]));
    }

    #[test]
    fn on_ray_counts_once() {
        let s = Scene::builtin("sim3").unwrap();
        let path = [[-1.0, 2.0], [0.0, 2.0], [1.0, 2.0]];
        assert_eq!(s.signature(&path).unwrap(), Word(vec![2]));
        let touch = [[-1.0, 2.0], [0.0, 2.0], [-1.0, 2.5]];
        assert_eq!(s.signature(&touch).unwrap(), Word(vec![2, -2]));
        assert!(s.signature(&[]).is_err());
        assert!(s.signature(&[[f64::NAN, 0.0]]).is_err());
    }

    #[test]
    fn partial_matches_batch() {
        let s = Scene::builtin("sim3").unwrap();
        let path = [[-10.0, 5.0], [-1.0, 5.0], [-1.0, -1.0], [-5.0, -1.0], [10.0, 2.0]];
        let mut ps = PartialSignature::new();
        for &p in &path {
            ps.push(&s, p);
        }
        assert_eq!(ps.word(), &s.reduced_signature(&path).unwrap());
    }
}
