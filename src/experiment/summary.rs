//! The one summary of a set of tracking episodes: the columns of the paper's comparison
//! (docs/DESIGN.md, section "Metrics"), computed from per-episode [`EpisodeOutcome`]s, whatever
//! ran them (the experiment's protocol, the env with any policy, or the Python benchmark).
//!
//! [`COLUMNS`] is the one list of the summary's columns: key, table header, meaning and
//! display format. [`Summary::values`], [`format_table`] and the Python binding
//! (`hig_env._core.summarize`, `hig_env._core.summary_columns`, `hig_env._core.format_summary`)
//! all read it, so a new column is a field of [`EpisodeOutcome`] (if it needs per-episode
//! data), a field of [`Summary`] with its statistic in [`Summary::of`], and one entry here.

use super::EpisodeResult;

/// What the summary needs of one episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeOutcome {
    /// At least one detection after t = 0.
    pub success: bool,
    /// Measurements, the one at t = 0 included.
    pub n_measurements: usize,
    /// Detections, the one at t = 0 included.
    pub n_detections: usize,
    /// ADE: mean over t of `DE(t) = |y_t - mu_{c*,t}|`, `c*` the final MAP component.
    pub ade: f64,
    /// Weight KLD (eq. 15) of the final belief; NaN when not computed.
    pub weight_kld: f64,
    /// Wall time of the episode, seconds.
    pub wall_time: f64,
    /// The final MAP class is the true class.
    pub class_correct: bool,
    /// The episode's return (sum of rewards); NaN when the episode has none (the experiment).
    pub ret: f64,
    /// (measurement, later time) pairs of the coverage test (0 when not computed;
    /// [`super::calibration`]).
    pub coverage_pairs: usize,
    /// Pairs whose true position lies in the MAP component's nominal 95 % region.
    pub coverage_map_inside: usize,
    /// Pairs whose true position lies in the mixture's 95 % highest-density region.
    pub coverage_mix_inside: usize,
    /// Prior predictive log-likelihood of the true trajectory per 2-D point, nats (NaN when
    /// not computed).
    pub pred_loglik: f64,
}

impl From<&EpisodeResult> for EpisodeOutcome {
    fn from(r: &EpisodeResult) -> Self {
        EpisodeOutcome {
            success: r.success,
            n_measurements: r.n_measurements,
            n_detections: r.n_detections,
            ade: r.ade,
            weight_kld: r.weight_kld.last().copied().unwrap_or(f64::NAN),
            wall_time: r.wall_time,
            class_correct: r.map_signature == r.true_signature,
            ret: f64::NAN,
            coverage_pairs: r.coverage.pairs,
            coverage_map_inside: r.coverage.map_inside,
            coverage_mix_inside: r.coverage.mix_inside,
            pred_loglik: r.prior_loglik / r.de.len().max(1) as f64,
        }
    }
}

/// Summary statistics of a set of episodes; [`COLUMNS`] names and describes each field.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Episodes.
    pub episodes: usize,
    /// Share of successful episodes, percent (NaN for no episodes).
    pub success_pct: f64,
    /// Median number of measurements (all episodes).
    pub median_measurements: f64,
    /// Mean number of detections (all episodes).
    pub mean_detections: f64,
    /// Mean ADE over the successful episodes (as the reference evaluation, which drops
    /// failures); NaN if none succeeded.
    pub mean_ade: f64,
    /// Mean ADE over all episodes.
    pub mean_ade_all: f64,
    /// Mean final weight KLD over the episodes that have one (NaN if none has).
    pub mean_weight_kld: f64,
    /// Share of episodes whose final MAP class is the true class, percent.
    pub class_accuracy_pct: f64,
    /// Median wall time per episode, seconds.
    pub median_wall_time: f64,
    /// Mean return over the episodes that have one (NaN if none has).
    pub mean_return: f64,
    /// Coverage of the MAP component's nominal 95 % posterior-predictive region, percent,
    /// pooled over every (measurement, later time) pair of every episode (NaN without pairs).
    pub coverage_map_pct: f64,
    /// Coverage of the mixture's 95 % highest-density region, percent, pooled likewise.
    pub coverage_mix_pct: f64,
    /// Mean prior predictive log-likelihood per 2-D point of the true trajectories, nats,
    /// over the episodes that have one.
    pub pred_loglik: f64,
}

/// One column of the summary.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// Key: the field of [`Summary`], the key of the Python dict and of CSV/JSON output.
    pub key: &'static str,
    /// Table header (with the display unit).
    pub header: &'static str,
    /// What the column is.
    pub meaning: &'static str,
    /// Factor from the stored value to the displayed one (1000 for seconds shown as ms).
    pub scale: f64,
    /// Decimals shown.
    pub decimals: usize,
    /// The value in a [`Summary`].
    pub value: fn(&Summary) -> f64,
}

/// The summary's columns, in table order.
pub const COLUMNS: &[Column] = &[
    Column {
        key: "episodes",
        header: "episodes",
        meaning: "number of episodes",
        scale: 1.0,
        decimals: 0,
        value: |s| s.episodes as f64,
    },
    Column {
        key: "success_pct",
        header: "success %",
        meaning: "share of episodes with a detection after t = 0, percent",
        scale: 1.0,
        decimals: 1,
        value: |s| s.success_pct,
    },
    Column {
        key: "median_measurements",
        header: "median meas.",
        meaning: "median number of measurements per episode, the one at t = 0 included",
        scale: 1.0,
        decimals: 1,
        value: |s| s.median_measurements,
    },
    Column {
        key: "mean_detections",
        header: "mean det.",
        meaning: "mean number of detections per episode, the one at t = 0 included",
        scale: 1.0,
        decimals: 2,
        value: |s| s.mean_detections,
    },
    Column {
        key: "mean_ade",
        header: "mean_ade [m]",
        meaning: "mean ADE over the successful episodes (the reference evaluation drops failures), metres",
        scale: 1.0,
        decimals: 2,
        value: |s| s.mean_ade,
    },
    Column {
        key: "mean_ade_all",
        header: "mean_ade_all [m]",
        meaning: "mean ADE over all episodes, metres",
        scale: 1.0,
        decimals: 2,
        value: |s| s.mean_ade_all,
    },
    Column {
        key: "mean_weight_kld",
        header: "weight KLD",
        meaning: "mean weight KLD (eq. 15) of the final belief against the ground truth",
        scale: 1.0,
        decimals: 3,
        value: |s| s.mean_weight_kld,
    },
    Column {
        key: "class_accuracy_pct",
        header: "class acc. %",
        meaning: "share of episodes whose final MAP class is the true class, percent",
        scale: 1.0,
        decimals: 1,
        value: |s| s.class_accuracy_pct,
    },
    Column {
        key: "median_wall_time",
        header: "median wall [ms]",
        meaning: "median wall time per episode (stored in seconds, shown in milliseconds)",
        scale: 1000.0,
        decimals: 1,
        value: |s| s.median_wall_time,
    },
    Column {
        key: "mean_return",
        header: "mean return",
        meaning: "mean return (sum of the env's rewards) per episode",
        scale: 1.0,
        decimals: 3,
        value: |s| s.mean_return,
    },
    Column {
        key: "coverage_map_pct",
        header: "coverage_map %",
        meaning: "share of (measurement, later time) pairs whose true position lies in the nominal 95 % region of the MAP component's posterior-predictive 2-D marginal, percent",
        scale: 1.0,
        decimals: 1,
        value: |s| s.coverage_map_pct,
    },
    Column {
        key: "coverage_mix_pct",
        header: "coverage_mix %",
        meaning: "share of (measurement, later time) pairs whose true position lies in the 95 % highest-density region of the posterior-predictive mixture's 2-D marginal, percent",
        scale: 1.0,
        decimals: 1,
        value: |s| s.coverage_mix_pct,
    },
    Column {
        key: "pred_loglik",
        header: "pred. loglik",
        meaning: "mean prior predictive log-likelihood of the true trajectory per 2-D point, nats",
        scale: 1.0,
        decimals: 3,
        value: |s| s.pred_loglik,
    },
];

/// Median of `v` (mean of the two middle values for an even count; NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => s[n / 2],
        _ => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// Mean of the non-NaN values of `v` (NaN when there are none).
fn mean_known(v: impl Iterator<Item = f64>) -> f64 {
    let known: Vec<f64> = v.filter(|x| !x.is_nan()).collect();
    crate::eval::mean(&known)
}

impl Summary {
    /// Summarise a set of episodes.
    pub fn of(outcomes: &[EpisodeOutcome]) -> Summary {
        let n = outcomes.len();
        let pct = |k: usize| if n == 0 { f64::NAN } else { 100.0 * k as f64 / n as f64 };
        let ok: Vec<f64> = outcomes.iter().filter(|r| r.success).map(|r| r.ade).collect();
        let all: Vec<f64> = outcomes.iter().map(|r| r.ade).collect();
        let meas: Vec<f64> = outcomes.iter().map(|r| r.n_measurements as f64).collect();
        let det: Vec<f64> = outcomes.iter().map(|r| r.n_detections as f64).collect();
        let wall: Vec<f64> = outcomes.iter().map(|r| r.wall_time).collect();
        let pairs: usize = outcomes.iter().map(|r| r.coverage_pairs).sum();
        let cover = |inside: usize| {
            if pairs == 0 {
                f64::NAN
            } else {
                100.0 * inside as f64 / pairs as f64
            }
        };
        Summary {
            episodes: n,
            success_pct: pct(outcomes.iter().filter(|r| r.success).count()),
            median_measurements: median(&meas),
            mean_detections: crate::eval::mean(&det),
            mean_ade: crate::eval::mean(&ok),
            mean_ade_all: crate::eval::mean(&all),
            mean_weight_kld: mean_known(outcomes.iter().map(|r| r.weight_kld)),
            class_accuracy_pct: pct(outcomes.iter().filter(|r| r.class_correct).count()),
            median_wall_time: median(&wall),
            mean_return: mean_known(outcomes.iter().map(|r| r.ret)),
            coverage_map_pct: cover(outcomes.iter().map(|r| r.coverage_map_inside).sum()),
            coverage_mix_pct: cover(outcomes.iter().map(|r| r.coverage_mix_inside).sum()),
            pred_loglik: mean_known(outcomes.iter().map(|r| r.pred_loglik)),
        }
    }

    /// `(key, value)` of every column of [`COLUMNS`], in order.
    pub fn values(&self) -> Vec<(&'static str, f64)> {
        COLUMNS.iter().map(|c| (c.key, (c.value)(self))).collect()
    }
}

/// Summarise the results of [`super::run_batch`] (or any episodes of the experiment).
pub fn summarize(results: &[EpisodeResult]) -> Summary {
    let outcomes: Vec<EpisodeOutcome> = results.iter().map(EpisodeOutcome::from).collect();
    Summary::of(&outcomes)
}

/// Layout of [`format_table`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableStyle {
    /// Space-aligned text with a rule under the header.
    Text,
    /// A Markdown table.
    Markdown,
}

/// A table of labelled rows, each a value (or `None`) per column of [`COLUMNS`]; a column
/// without any finite value in any row is left out. `label` heads the first column.
pub fn format_rows(label: &str, rows: &[(String, Vec<Option<f64>>)], style: TableStyle) -> String {
    let shown: Vec<usize> = (0..COLUMNS.len())
        .filter(|&j| {
            rows.iter()
                .any(|(_, v)| v.get(j).copied().flatten().is_some_and(f64::is_finite))
        })
        .collect();
    let head: Vec<String> = std::iter::once(label.to_string())
        .chain(shown.iter().map(|&j| COLUMNS[j].header.to_string()))
        .collect();
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|(name, v)| {
            std::iter::once(name.clone())
                .chain(shown.iter().map(|&j| {
                    let c = &COLUMNS[j];
                    match v.get(j).copied().flatten() {
                        Some(x) if x.is_finite() => format!("{:.*}", c.decimals, c.scale * x),
                        Some(x) if x.is_nan() => "nan".to_string(),
                        Some(x) => format!("{x}"),
                        None => "-".to_string(),
                    }
                }))
                .collect()
        })
        .collect();
    match style {
        TableStyle::Markdown => {
            let line = |cells: &[String]| format!("| {} |", cells.join(" | "));
            let mut out = vec![line(&head), format!("|{}", "---|".repeat(head.len()))];
            out.extend(body.iter().map(|r| line(r)));
            out.join("\n")
        }
        TableStyle::Text => {
            let widths: Vec<usize> = (0..head.len())
                .map(|j| {
                    std::iter::once(&head)
                        .chain(&body)
                        .map(|r| r[j].chars().count())
                        .max()
                        .unwrap_or(0)
                })
                .collect();
            let line = |cells: &[String]| {
                cells
                    .iter()
                    .zip(&widths)
                    .enumerate()
                    .map(|(j, (c, &w))| if j == 0 { format!("{c:<w$}") } else { format!("{c:>w$}") })
                    .collect::<Vec<_>>()
                    .join("  ")
                    .trim_end()
                    .to_string()
            };
            let rule: Vec<String> = widths.iter().map(|&w| "-".repeat(w)).collect();
            let mut out = vec![line(&head), line(&rule)];
            out.extend(body.iter().map(|r| line(r)));
            out.join("\n")
        }
    }
}

/// [`format_rows`] of labelled summaries.
pub fn format_table(label: &str, rows: &[(String, Summary)], style: TableStyle) -> String {
    let rows: Vec<(String, Vec<Option<f64>>)> = rows
        .iter()
        .map(|(name, s)| (name.clone(), s.values().into_iter().map(|(_, v)| Some(v)).collect()))
        .collect();
    format_rows(label, &rows, style)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(success: bool, n: usize, ade: f64, ret: f64) -> EpisodeOutcome {
        EpisodeOutcome {
            success,
            n_measurements: n,
            n_detections: 1 + usize::from(success),
            ade,
            weight_kld: f64::NAN,
            wall_time: 0.01 * n as f64,
            class_correct: success,
            ret,
            coverage_pairs: 0,
            coverage_map_inside: 0,
            coverage_mix_inside: 0,
            pred_loglik: f64::NAN,
        }
    }

    #[test]
    fn ade_over_successes_and_over_all() {
        let o = [
            outcome(true, 3, 1.0, 1.0),
            outcome(false, 5, 4.0, 2.0),
            outcome(true, 4, 2.0, 3.0),
        ];
        let s = Summary::of(&o);
        assert_eq!(s.episodes, 3);
        assert!((s.mean_ade - 1.5).abs() < 1e-12);
        assert!((s.mean_ade_all - 7.0 / 3.0).abs() < 1e-12);
        assert!((s.success_pct - 200.0 / 3.0).abs() < 1e-12);
        assert_eq!(s.median_measurements, 4.0);
        assert!((s.mean_return - 2.0).abs() < 1e-12);
        assert!(s.mean_weight_kld.is_nan());
        assert!(s.coverage_map_pct.is_nan() && s.pred_loglik.is_nan());
        let mut c = o;
        c[0].coverage_pairs = 10;
        c[0].coverage_map_inside = 9;
        c[1].coverage_pairs = 30;
        c[1].coverage_map_inside = 27;
        c[1].coverage_mix_inside = 30;
        c[2].pred_loglik = -1.5;
        let s = Summary::of(&c);
        assert!((s.coverage_map_pct - 90.0).abs() < 1e-12);
        assert!((s.coverage_mix_pct - 75.0).abs() < 1e-12);
        assert!((s.pred_loglik + 1.5).abs() < 1e-12);
        let keys: Vec<_> = s.values().into_iter().map(|(k, _)| k).collect();
        assert_eq!(keys.len(), COLUMNS.len());
        assert!(keys.contains(&"mean_ade") && keys.contains(&"mean_ade_all"));
    }

    #[test]
    fn table_leaves_out_columns_without_values() {
        let s = Summary::of(&[outcome(true, 3, 1.0, f64::NAN)]);
        let t = format_table("method", &[("a".into(), s)], TableStyle::Text);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("method") && lines[0].contains("mean_ade_all [m]"));
        assert!(!lines[0].contains("mean return") && !lines[0].contains("weight KLD"));
        assert!(lines[2].contains("30.0"), "{t}"); // 0.03 s shown as 30.0 ms
        let md = format_table("method", &[("a".into(), Summary::of(&[]))], TableStyle::Markdown);
        assert!(md.starts_with("| method |") && md.lines().count() == 3);
    }
}
