//! Pieces shared by every test and bench support file (included with `#[path]`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use nalgebra::DMatrix;

/// The shared real-data folder: `$HIG_ENV_SHARED_DATA`, else `shared/data` beside the
/// repository (or one of its parents).
pub fn shared_data() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("HIG_ENV_SHARED_DATA") {
        return Some(PathBuf::from(d)).filter(|p| p.is_dir());
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .skip(1)
        .map(|a| a.join("shared").join("data"))
        .find(|p| p.is_dir())
}

/// Environment variable under which a real-data test fails instead of skipping (CI sets it).
pub const REQUIRE_DATA_ENV: &str = "HIG_ENV_REQUIRE_DATA";

/// The shared data sub-folder (or file) `sub`. When it is absent: under
/// `HIG_ENV_REQUIRE_DATA=1` or `CI=true` a panic (the test fails), else a `SKIPPED: ...` line and `None`
/// (the caller returns; `cargo test` shows the line with `--nocapture` and in failures).
pub fn require_data(sub: &str) -> Option<PathBuf> {
    if let Some(p) = shared_data().map(|d| d.join(sub)).filter(|p| p.exists()) {
        return Some(p);
    }
    let why = format!("shared data {sub} not found (set HIG_ENV_SHARED_DATA)");
    let required = std::env::var(REQUIRE_DATA_ENV).is_ok_and(|v| v == "1")
        || std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
    if required {
        panic!("{why}; {REQUIRE_DATA_ENV}=1 (or CI) requires the real data");
    }
    println!("SKIPPED: {why}");
    eprintln!("SKIPPED: {why}");
    None
}

/// A `2T x 2T` trajectory covariance (coordinates interleaved `x_0, y_0, x_1, ...`): a
/// squared-exponential kernel `exp(-(t - s)^2 / (2 ell^2))` in time times the 2 x 2 spatial
/// covariance of standard deviations `sx`, `sy` and correlation `rho_xy`, plus a 1e-6 ridge.
pub fn se_trajectory_cov(t_len: usize, sx: f64, sy: f64, rho_xy: f64, ell: f64) -> DMatrix<f64> {
    let d = 2 * t_len;
    DMatrix::from_fn(d, d, |i, j| {
        let (ti, tj) = ((i / 2) as f64, (j / 2) as f64);
        let kt = (-(ti - tj) * (ti - tj) / (2.0 * ell * ell)).exp();
        let a = match (i % 2, j % 2) {
            (0, 0) => sx * sx,
            (1, 1) => sy * sy,
            _ => rho_xy * sx * sy,
        };
        a * kt + if i == j { 1e-6 } else { 0.0 }
    })
}
