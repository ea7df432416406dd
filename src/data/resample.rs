//! Resampling a raw track to a fixed number of points T.
//!
//! * [`Resampling::SampleIndex`] (the paper's and its code's rule): the N raw samples sit at
//!   `u_j = j / (N - 1)`, the T output points at `u_i = i / (T - 1)`, and each coordinate is
//!   interpolated piecewise linearly in `u` (NumPy's `interp(linspace(0,1,T), linspace(0,1,N), x)`).
//!   One output step is then a fixed fraction of the raw samples, whatever their timing.
//! * [`Resampling::Time`]: the output points are uniform in time between the first and the last
//!   time stamp, `t_i = t_0 + i (t_{N-1} - t_0) / (T - 1)`, interpolated linearly in time.

use serde::{Deserialize, Serialize};

use super::{DataError, Track};
use crate::Point;

/// How a raw track is resampled to T points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum Resampling {
    /// Uniform in sample index (the paper).
    #[default]
    SampleIndex,
    /// Uniform in time.
    Time,
}

impl Resampling {
    /// The names of the rules, in the order of the variants: `"index"`, `"time"`.
    pub const NAMES: [&'static str; 2] = ["index", "time"];

    /// The rule's name (one of [`Resampling::NAMES`]).
    pub fn name(self) -> &'static str {
        match self {
            Resampling::SampleIndex => Self::NAMES[0],
            Resampling::Time => Self::NAMES[1],
        }
    }

    /// The rule named `name`, if it is one of [`Resampling::NAMES`].
    pub fn from_name(name: &str) -> Option<Resampling> {
        [Resampling::SampleIndex, Resampling::Time]
            .into_iter()
            .find(|r| r.name() == name)
    }
}

fn check_t_len(t_len: usize) -> Result<(), DataError> {
    if t_len < 2 {
        return Err(DataError::config(
            "t_len",
            t_len,
            "need at least 2 points per trajectory",
        ));
    }
    Ok(())
}

fn lerp(a: Point, b: Point, s: f64) -> Point {
    [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
}

/// Resample `points` to `t_len` points, piecewise linear and uniform in sample index.
///
/// Output point i is at fractional raw index `s = i (N - 1) / (T - 1)`:
/// `p(s) = p_k + (s - k) (p_{k+1} - p_k)` with `k = floor(s)`. A single raw point is repeated.
pub fn resample_index(points: &[Point], t_len: usize) -> Result<Vec<Point>, DataError> {
    check_t_len(t_len)?;
    let n = points.len();
    match n {
        0 => Err(DataError::config("points", 0, "cannot resample an empty track")),
        1 => Ok(vec![points[0]; t_len]),
        _ => Ok((0..t_len)
            .map(|i| {
                if i == t_len - 1 {
                    return points[n - 1];
                }
                let s = i as f64 * (n - 1) as f64 / (t_len - 1) as f64;
                let k = (s.floor() as usize).min(n - 2);
                lerp(points[k], points[k + 1], s - k as f64)
            })
            .collect()),
    }
}

/// Resample to `t_len` points uniform in time (`times` non-decreasing, same length as `points`).
///
/// Between equal time stamps the later sample wins; a track of zero duration repeats its first
/// point.
pub fn resample_time(times: &[f64], points: &[Point], t_len: usize) -> Result<Vec<Point>, DataError> {
    check_t_len(t_len)?;
    if times.len() != points.len() {
        return Err(DataError::config(
            "times",
            times.len(),
            &format!("need one time stamp per point ({} points)", points.len()),
        ));
    }
    if points.is_empty() {
        return Err(DataError::config("points", 0, "cannot resample an empty track"));
    }
    if let Some(w) = times
        .windows(2)
        .position(|w| !(w[0].is_finite() && w[1].is_finite()) || w[1] < w[0])
    {
        return Err(DataError::config(
            "times",
            format!("{} then {}", times[w], times[w + 1]),
            &format!("time stamps must be non-decreasing (sample {})", w + 1),
        ));
    }
    let (t0, t1) = (times[0], times[times.len() - 1]);
    if t1 <= t0 {
        return Ok(vec![points[0]; t_len]);
    }
    let mut k = 0;
    Ok((0..t_len)
        .map(|i| {
            let t = if i == t_len - 1 {
                t1
            } else {
                t0 + (t1 - t0) * i as f64 / (t_len - 1) as f64
            };
            while k + 1 < times.len() && times[k + 1] <= t {
                k += 1;
            }
            if k + 1 >= times.len() {
                return points[times.len() - 1];
            }
            let dt = times[k + 1] - times[k];
            lerp(points[k], points[k + 1], (t - times[k]) / dt)
        })
        .collect())
}

/// Resample a track with the chosen rule.
pub fn resample(track: &Track, t_len: usize, how: Resampling) -> Result<Vec<Point>, DataError> {
    match how {
        Resampling::SampleIndex => resample_index(&track.points, t_len),
        Resampling::Time => resample_time(&track.times, &track.points, t_len),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_matches_interp() {
        // Three points at u = 0, 0.5, 1; five outputs at u = 0, .25, .5, .75, 1.
        let p = [[0.0, 0.0], [2.0, 4.0], [3.0, 4.0]];
        let r = resample_index(&p, 5).unwrap();
        assert_eq!(r, vec![[0.0, 0.0], [1.0, 2.0], [2.0, 4.0], [2.5, 4.0], [3.0, 4.0]]);
        assert_eq!(resample_index(&p[..1], 3).unwrap(), vec![[0.0, 0.0]; 3]);
        assert!(resample_index(&[], 3).is_err());
        assert!(resample_index(&p, 1).is_err());
    }

    #[test]
    fn index_keeps_end_points_and_length() {
        let p: Vec<Point> = (0..37).map(|i| [i as f64 * 0.3, (i as f64).sin()]).collect();
        let r = resample_index(&p, 100).unwrap();
        assert_eq!(r.len(), 100);
        assert_eq!(r[0], p[0]);
        assert_eq!(r[99], p[36]);
        // Downsampling too.
        let r = resample_index(&p, 10).unwrap();
        assert_eq!(r[9], p[36]);
        assert!((r[3][0] - 0.3 * 12.0).abs() < 1e-12);
    }

    #[test]
    fn time_uniform() {
        // Samples at t = 0, 1, 3: uniform in time puts t = 1.5 between the last two.
        let t = [0.0, 1.0, 3.0];
        let p = [[0.0, 0.0], [1.0, 0.0], [3.0, 2.0]];
        let r = resample_time(&t, &p, 3).unwrap();
        assert_eq!(r, vec![[0.0, 0.0], [1.5, 0.5], [3.0, 2.0]]);
        // Index-uniform differs: the middle point is the middle sample.
        assert_eq!(resample_index(&p, 3).unwrap()[1], [1.0, 0.0]);
        assert!(resample_time(&[0.0, 2.0, 1.0], &p, 3).is_err());
        assert!(resample_time(&[0.0, 1.0], &p, 3).is_err());
        assert_eq!(resample_time(&[5.0, 5.0], &p[..2], 2).unwrap(), vec![[0.0, 0.0]; 2]);
    }
}
