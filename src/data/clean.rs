//! Cleaning and labelling of raw tracks (the ATC rules of the paper's code, parameterised per
//! scene).
//!
//! The rules, in order, per track (positions in metres); each is switched by a field of
//! [`CleaningConfig`]:
//!
//! 1. `ray_gap`: drop samples whose x is within `ray_gap` of a ray's x (the reference code drops
//!    samples whose x rounds, at 2 decimals, to a representative x; `ray_gap = 0.005` m is that
//!    rule without the rounding ambiguity). With half-open crossing tests this is not needed
//!    for correctness; it is kept to match the paper's data.
//! 2. `right_cut_x` (ATC: 13 m): let `i0`, `i1` be the first and last index with `x > cut`. If
//!    `i0 > 0` and `x[i0 - 3] < x[i0]` (index taken cyclically, as Python's negative indices:
//!    the track walks rightwards into the cut), keep `[0, i0)`; otherwise keep `[i1, end)`.
//! 3. `crop = [xmin, xmax, ymin, ymax]`: remove (not cut) samples outside the open box
//!    `xmin < x < xmax`, `ymin < y < ymax` (infinite bounds allowed).
//! 4. At least `min_raw_samples` samples remain.
//! 5. Resample to `t_len` points ([`super::resample`]); the rules below use the resampled track.
//! 6. `boundary_tolerance`: first and last point closer than this (strictly) to the scene
//!    boundary ([`Scene::distance_to_boundary`]).
//! 7. Net displacement `|p_{T-1} - p_0| > min_displacement`.
//! 8. Path length `sum |p_{i+1} - p_i| > min_length`.
//! 9. `monotone_forward`: with `d = p_{T-1} - p_0`, every step has `d . (p_{i+1} - p_i) > 0`.
//! 10. Label: the reduced h-signature ([`Scene::reduced_signature`]). The empty word is kept
//!     here; class selection drops it unless asked to keep it.

use serde::{Deserialize, Serialize};

use super::resample::{resample_index, resample_time, Resampling};
use super::{DataError, Track};
use crate::{Point, Scene, Word};

/// Parameters of the cleaning rules (see the module documentation for the order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CleaningConfig {
    /// Open crop box `[xmin, xmax, ymin, ymax]`; samples outside are removed. `None`: no crop.
    pub crop: Option<[f64; 4]>,
    /// The ATC right-side cut at this x, `None` to skip it.
    pub right_cut_x: Option<f64>,
    /// Drop samples within this distance in x of a ray (0: keep all).
    pub ray_gap: f64,
    /// Minimum number of raw samples after cropping.
    pub min_raw_samples: usize,
    /// Points per resampled trajectory (T).
    pub t_len: usize,
    /// Resampling rule.
    pub resampling: Resampling,
    /// Start and end must be closer than this to the scene boundary; `None`: no such rule.
    pub boundary_tolerance: Option<f64>,
    /// Net displacement must exceed this, metres.
    pub min_displacement: f64,
    /// Path length must exceed this, metres.
    pub min_length: f64,
    /// Every step must move forward along the start-to-end direction.
    pub monotone_forward: bool,
}

impl CleaningConfig {
    /// The paper's ATC rules: crop x > -38, -11 < y < 15, cut at x > 13, 2-decimal ray-x rule,
    /// at least 10 samples, T = 100 uniform in sample index, ends within 2 m of the boundary,
    /// displacement and length > 10 m, monotone forward.
    pub fn atc() -> CleaningConfig {
        CleaningConfig {
            crop: Some([-38.0, f64::INFINITY, -11.0, 15.0]),
            right_cut_x: Some(13.0),
            ray_gap: 0.005,
            min_raw_samples: 10,
            t_len: super::DEFAULT_T_LEN,
            resampling: Resampling::SampleIndex,
            boundary_tolerance: Some(2.0),
            min_displacement: 10.0,
            min_length: 10.0,
            monotone_forward: true,
        }
    }

    /// THÖR Experiment 3. The shared tracks are segments of longer walks (median about 20
    /// samples, 8 s, at 2.5 Hz), cut wherever the tracker lost a person, so most do not reach
    /// the room's edge and many are shorter than 10 m in a room about 12 m across. Rules: no
    /// crop, at least 10 samples, displacement and length > 4 m, monotone forward (a
    /// goal-to-goal piece, as the paper split its walks), no boundary rule.
    pub fn thor() -> CleaningConfig {
        CleaningConfig {
            min_displacement: 4.0,
            min_length: 4.0,
            monotone_forward: true,
            ..Self::sample_count_only()
        }
    }

    /// Simulated crossings (Implicit-Crowds, synthetic): boundary-to-boundary walkers in a
    /// square room 20 m wide. Ends within 2 m of the boundary (agents stop 1 m from their goal;
    /// agents stuck at the frame limit are dropped), displacement and length > 10 m, at least
    /// 10 samples. No monotone rule: simulated walkers side-step around obstacles and each
    /// other, which the ATC rule would reject.
    pub fn sim() -> CleaningConfig {
        CleaningConfig {
            boundary_tolerance: Some(2.0),
            min_displacement: 10.0,
            min_length: 10.0,
            ..Self::sample_count_only()
        }
    }

    /// Only rule 4 (at least 10 samples), then T = 100 uniform in sample index: no crop, cut,
    /// ray-x, boundary, displacement, length or monotone rule. The base of the THÖR and
    /// simulated rules.
    fn sample_count_only() -> CleaningConfig {
        CleaningConfig {
            crop: None,
            right_cut_x: None,
            ray_gap: 0.0,
            min_raw_samples: 10,
            t_len: super::DEFAULT_T_LEN,
            resampling: Resampling::SampleIndex,
            boundary_tolerance: None,
            min_displacement: 0.0,
            min_length: 0.0,
            monotone_forward: false,
        }
    }

    /// Defaults by scene name: `atc`, `thor`, anything else the simulated rules.
    pub fn for_scene(scene: &Scene) -> CleaningConfig {
        match scene.name.as_str() {
            "atc" => Self::atc(),
            "thor" => Self::thor(),
            _ => Self::sim(),
        }
    }

    /// Check the values.
    pub fn validate(&self) -> Result<(), DataError> {
        if self.t_len < 2 {
            return Err(DataError::config("t_len", self.t_len, "need at least 2 points"));
        }
        if self.t_len > super::MAX_T_LEN {
            return Err(DataError::config(
                "t_len",
                self.t_len,
                &format!(
                    "at most {} points (a model holds 2T x 2T covariances)",
                    super::MAX_T_LEN
                ),
            ));
        }
        if self.min_raw_samples < 1 {
            return Err(DataError::config("min_raw_samples", 0, "need at least 1"));
        }
        for (name, v) in [
            ("ray_gap", self.ray_gap),
            ("min_displacement", self.min_displacement),
            ("min_length", self.min_length),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(DataError::config(name, v, "must be finite and >= 0"));
            }
        }
        if let Some(b) = self.boundary_tolerance {
            if b.is_nan() || b <= 0.0 {
                return Err(DataError::config("boundary_tolerance", b, "must be > 0"));
            }
        }
        if let Some(c) = self.crop {
            if c.iter().any(|v| v.is_nan()) || !(c[0] < c[1] && c[2] < c[3]) {
                return Err(DataError::config(
                    "crop",
                    format!("{c:?}"),
                    "need xmin < xmax and ymin < ymax",
                ));
            }
        }
        if self.right_cut_x.is_some_and(|x| !x.is_finite()) {
            return Err(DataError::config(
                "right_cut_x",
                format!("{:?}", self.right_cut_x),
                "must be finite",
            ));
        }
        Ok(())
    }
}

/// Why a track was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Rejection {
    /// Fewer than `min_raw_samples` samples after cropping.
    TooFewSamples,
    /// Start or end too far from the boundary.
    FarFromBoundary,
    /// Net displacement too small.
    ShortDisplacement,
    /// Path length too small.
    ShortLength,
    /// A step goes backwards along the start-to-end direction.
    Backwards,
}

/// A cleaned, resampled and labelled track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelledTrack {
    /// Identifier of the raw track.
    pub id: String,
    /// The resampled trajectory (`t_len` points).
    pub points: Vec<Point>,
    /// Reduced h-signature.
    pub label: Word,
}

/// Rules 1-4: the raw samples that survive, as (times, points).
fn crop_samples(scene: &Scene, track: &Track, cfg: &CleaningConfig) -> (Vec<f64>, Vec<Point>) {
    let has_times = track.times.len() == track.points.len();
    let mut idx: Vec<usize> = (0..track.points.len())
        .filter(|&i| {
            cfg.ray_gap <= 0.0
                || !scene
                    .rays
                    .iter()
                    .any(|r| (track.points[i][0] - r.origin[0]).abs() < cfg.ray_gap)
        })
        .collect();
    if let Some(cut) = cfg.right_cut_x {
        let x = |k: usize| track.points[idx[k]][0];
        let n = idx.len();
        let over: Vec<usize> = (0..n).filter(|&k| x(k) > cut).collect();
        if let (Some(&i0), Some(&i1)) = (over.first(), over.last()) {
            if i0 != 0 && x((i0 + n - 3) % n) < x(i0) {
                idx.truncate(i0);
            } else {
                idx.drain(..i1);
            }
        }
    }
    if let Some([x0, x1, y0, y1]) = cfg.crop {
        idx.retain(|&i| {
            let p = track.points[i];
            p[0] > x0 && p[0] < x1 && p[1] > y0 && p[1] < y1
        });
    }
    let times = if has_times {
        idx.iter().map(|&i| track.times[i]).collect()
    } else {
        vec![]
    };
    (times, idx.iter().map(|&i| track.points[i]).collect())
}

fn dist(a: Point, b: Point) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Apply the rules to one track: the labelled trajectory, or why it was dropped.
///
/// Errors only on invalid input (a non-finite point, a time-uniform resampling without
/// time stamps), never for a track that merely fails a rule.
pub fn clean_track(
    scene: &Scene,
    track: &Track,
    cfg: &CleaningConfig,
) -> Result<Result<LabelledTrack, Rejection>, DataError> {
    if let Some((i, p)) = track
        .points
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(DataError::config(
            "track point",
            format!("{p:?}"),
            &format!("track {} sample {i} is not finite", track.id),
        ));
    }
    let (times, pts) = crop_samples(scene, track, cfg);
    if pts.len() < cfg.min_raw_samples || pts.is_empty() {
        return Ok(Err(Rejection::TooFewSamples));
    }
    let p = match cfg.resampling {
        Resampling::SampleIndex => resample_index(&pts, cfg.t_len)?,
        Resampling::Time => resample_time(&times, &pts, cfg.t_len)?,
    };
    let (first, last) = (p[0], p[p.len() - 1]);
    if let Some(tol) = cfg.boundary_tolerance {
        if !(scene.distance_to_boundary(first) < tol && scene.distance_to_boundary(last) < tol) {
            return Ok(Err(Rejection::FarFromBoundary));
        }
    }
    if dist(first, last) <= cfg.min_displacement {
        return Ok(Err(Rejection::ShortDisplacement));
    }
    let length: f64 = p.windows(2).map(|w| dist(w[0], w[1])).sum();
    if length <= cfg.min_length {
        return Ok(Err(Rejection::ShortLength));
    }
    if cfg.monotone_forward {
        let d = [last[0] - first[0], last[1] - first[1]];
        if p.windows(2)
            .any(|w| d[0] * (w[1][0] - w[0][0]) + d[1] * (w[1][1] - w[0][1]) <= 0.0)
        {
            return Ok(Err(Rejection::Backwards));
        }
    }
    let label = scene
        .reduced_signature(&p)
        .map_err(|e| DataError::config("track", &track.id, &e.to_string()))?;
    Ok(Ok(LabelledTrack {
        id: track.id.clone(),
        points: p,
        label,
    }))
}

/// The result of cleaning a set of tracks.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cleaned {
    /// Kept tracks, in input order.
    pub kept: Vec<LabelledTrack>,
    /// Number of tracks dropped by each rule.
    pub rejected: std::collections::BTreeMap<Rejection, usize>,
    /// What reading and cleaning did, rule by rule.
    pub report: CleaningReport,
}

/// What reading and cleaning did to a set of raw tracks: `tracks_read = tracks_kept +
/// sum(tracks_dropped)`; rows dropped or re-sorted while reading ([`super::ReadNotes`]) are
/// counted over all of them.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CleaningReport {
    /// Raw tracks read.
    pub tracks_read: usize,
    /// Rows dropped because they repeat the row before them exactly (the track is kept).
    pub duplicate_rows_dropped: usize,
    /// Tracks whose rows were out of time order and were sorted by time.
    pub tracks_resorted: usize,
    /// Tracks dropped by each rule.
    pub tracks_dropped: std::collections::BTreeMap<Rejection, usize>,
    /// Tracks kept.
    pub tracks_kept: usize,
}

/// Clean and label every track (see [`clean_track`]).
pub fn clean_tracks(scene: &Scene, tracks: &[Track], cfg: &CleaningConfig) -> Result<Cleaned, DataError> {
    cfg.validate()?;
    let mut out = Cleaned::default();
    for t in tracks {
        match clean_track(scene, t, cfg)? {
            Ok(l) => out.kept.push(l),
            Err(r) => *out.rejected.entry(r).or_insert(0) += 1,
        }
    }
    out.report = CleaningReport {
        tracks_read: tracks.len(),
        duplicate_rows_dropped: tracks.iter().map(|t| t.read.duplicate_rows).sum(),
        tracks_resorted: tracks.iter().filter(|t| t.read.resorted).count(),
        tracks_dropped: out.rejected.clone(),
        tracks_kept: out.kept.len(),
    };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(points: Vec<Point>) -> Track {
        Track {
            id: "t".into(),
            times: (0..points.len()).map(|i| i as f64).collect(),
            points,
            read: Default::default(),
        }
    }

    fn line(a: Point, b: Point, n: usize) -> Vec<Point> {
        (0..n)
            .map(|i| {
                let s = i as f64 / (n - 1) as f64;
                [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
            })
            .collect()
    }

    #[test]
    fn sim_crossing_labelled() {
        let s = Scene::builtin("sim3").unwrap(); // obstacles 1 (-3,1), 2 (0,-3), 3 (3,1)
        let t = track(line([-10.0, 5.0], [10.0, 5.0], 40));
        let l = clean_track(&s, &t, &CleaningConfig::sim()).unwrap().unwrap();
        assert_eq!(l.points.len(), 100);
        assert_eq!(l.label, Word(vec![1, 2, 3]));
        let below = track(line([-10.0, -8.0], [10.0, -8.0], 40));
        assert_eq!(
            clean_track(&s, &below, &CleaningConfig::sim()).unwrap().unwrap().label,
            Word::empty()
        );
    }

    #[test]
    fn each_rule_rejects() {
        let s = Scene::builtin("sim3").unwrap();
        let cfg = CleaningConfig::sim();
        let r = |pts: Vec<Point>, cfg: &CleaningConfig| clean_track(&s, &track(pts), cfg).unwrap().err();
        assert_eq!(
            r(line([-10.0, 5.0], [10.0, 5.0], 9), &cfg),
            Some(Rejection::TooFewSamples)
        );
        assert_eq!(
            r(line([-10.0, 5.0], [5.0, 5.0], 20), &cfg),
            Some(Rejection::FarFromBoundary)
        );
        let mut u = line([-10.0, 5.0], [-10.0, -5.0], 20);
        u[10] = [-9.0, 0.0];
        let mut c = cfg.clone();
        c.min_displacement = 12.0;
        assert_eq!(r(u.clone(), &c), Some(Rejection::ShortDisplacement));
        c.min_displacement = 5.0;
        c.min_length = 30.0;
        assert_eq!(r(u, &c), Some(Rejection::ShortLength));
        let mut back = line([-10.0, 5.0], [10.0, 5.0], 20);
        back[10][0] = back[8][0];
        assert_eq!(r(back.clone(), &cfg), None);
        let mut mono = cfg.clone();
        mono.monotone_forward = true;
        assert_eq!(r(back, &mono), Some(Rejection::Backwards));
        // A standing-still pair of samples is a zero step: rejected too (d . step <= 0).
        let mut still = line([-10.0, 5.0], [10.0, 5.0], 20);
        still[10] = still[9];
        assert_eq!(r(still, &mono), Some(Rejection::Backwards));
    }

    #[test]
    fn atc_crop_and_cut() {
        let s = Scene::builtin("atc").unwrap();
        let cfg = CleaningConfig::atc();
        // Walks rightwards past x = 13: cut before the first sample beyond it.
        let t = track(line([-20.0, -5.0], [20.0, -5.0], 41));
        let (_, p) = crop_samples(&s, &t, &cfg);
        assert_eq!(p.last().unwrap()[0], 13.0);
        // Walks leftwards from x > 13: keep from the last sample beyond it.
        let t = track(line([20.0, -5.0], [-20.0, -5.0], 41));
        let (_, p) = crop_samples(&s, &t, &cfg);
        assert_eq!(p[0][0], 14.0);
        // y outside (-11, 15) and x <= -38 removed; samples on a ray's x removed.
        let t = track(vec![
            [-39.0, 0.0],
            [-30.0, 16.0],
            [-30.0, -11.0],
            [-21.36, 0.0],
            [-21.0, 0.0],
        ]);
        let (times, p) = crop_samples(&s, &t, &cfg);
        assert_eq!(p, vec![[-21.0, 0.0]]);
        assert_eq!(times, vec![4.0]);
        // i0 = 1: the index i0 - 3 wraps to the end of the track, as in the reference code.
        let t = track(vec![[0.0, 0.0], [14.0, 0.0], [15.0, 1.0], [20.0, 1.0]]);
        let (_, p) = crop_samples(&s, &t, &cfg);
        assert_eq!(p, vec![[20.0, 1.0]]); // x[-2] = 15 is not < 14: keep from the last x > 13
        let t = track(vec![[0.0, 0.0], [14.0, 0.0], [0.0, 1.0], [10.0, 1.0]]);
        let (_, p) = crop_samples(&s, &t, &cfg);
        assert_eq!(p, vec![[0.0, 0.0]]); // x[-2] = 0 < 14: keep the part before
    }

    #[test]
    fn time_uniform_option() {
        let s = Scene::builtin("sim3").unwrap();
        let mut cfg = CleaningConfig::sim();
        cfg.resampling = Resampling::Time;
        cfg.t_len = 3;
        let mut t = track(line([-10.0, 5.0], [10.0, 5.0], 11));
        t.times = (0..11).map(|i| if i < 10 { i as f64 } else { 30.0 }).collect();
        let l = clean_track(&s, &t, &cfg).unwrap().unwrap();
        // t = 15 lies between samples 9 (t = 9, x = 8) and 10 (t = 30, x = 10).
        assert!(
            (l.points[1][0] - (8.0 + 2.0 * 6.0 / 21.0)).abs() < 1e-12,
            "{:?}",
            l.points[1]
        );
        cfg.t_len = 1;
        assert!(clean_tracks(&s, &[t], &cfg).is_err());
    }
}
