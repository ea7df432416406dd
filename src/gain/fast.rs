//! The heatcube of an online belief, evaluated fast with a certified error bound.
//!
//! The values are those of the reference evaluation [`super::heatcube::build`] (the same
//! formulas, in the same order) except that terms too small to matter are left out, and the
//! sum of every left-out term is bounded: each value differs from the reference by at most
//! `ROW_EPS = 1e-15` times the cube's maximum (a few units in the last place of the maximum),
//! so the OPTW nodes are the same. A time row whose bound is not met is recomputed by the
//! reference evaluation.
//!
//! Each heatcube entry is `net(sum_c gamma_c(x, t) (alpha_c(t) + beta_c(t) MI_c(x, t) +
//! delta_c(t) D_c(x, t)))` ([`super::kind`]; `net` is applied last and is 1-Lipschitz, so the
//! bound below holds for it too) with `0 <= gamma_c <= s_c(t)`, `s_c = A det(Sigma_c,t / r^2 + I)^(-1/2)`
//! (eq. 10), so a (component, time) pair contributes at most
//! `B_c(t) = s_c(t) (alpha_c + beta_c max_x MI_c + delta_c max_x D_c)` at any cell ([`ComponentTerm::bound`]).
//! Left out are:
//!
//! * The homotopic term, ray crossings that are negligible before any bivariate normal is evaluated: with
//!   `u = (a - mu_x,t) / sd_x,t` and `v = (a - mu_x,t+1) / sd_x,t+1`, a crossing of the ray at
//!   `x = a` in either direction needs `x_t` and `x_{t+1}` on opposite sides, so both
//!   probabilities are at most `Phi(-Z0)` when `u, v > Z0` or `u, v < -Z0` (`Z0 = 10`,
//!   `Phi(-10) < 7.7e-24`); the bound `w_c s_c (KL_+k + KL_-k) Phi(-Z0)` is charged to the row.
//! * The homotopic term of pairs whose weight makes it negligible: `w_c s_c sum_i KL_i < 1e-20`
//!   of the largest such bound of the cube (charged to the row).
//! * Every kind, pairs with `B_c(t) < tau` and single cells where
//!   `s_c e^{-q/2} (alpha_c + beta_c max MI_c) < tau` (`q` the quadratic form of `gamma`), with
//!   `tau = 1e-17 M_lb` and `M_lb <= max H` the largest single-pair contribution of the three
//!   pairs of largest `B` (each entry is a sum of non-negative terms, so any one term is a lower
//!   bound of the maximum). Each pair charges at most `tau` per row.
//!
//! Marginals are read from [`ComponentMarginals`] directly; the 4 x 4 joint of `(y_t, y_{t+1})`
//! is used as is when a hand-written Cholesky factorisation shows it clearly positive definite
//! (every pivot above `1e-12` of the largest diagonal entry) and otherwise taken from
//! [`Belief::joint`], which projects it to the nearest PSD matrix, as the reference does.

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::bvn::norm_cdf;
use super::crossing::{crossing_probs, x_sds};
use super::heatcube::{active_cells, build, fill_row, Heatcube};
use super::kind::{ComponentTerm, GainKind};
use super::{GammaTerm, SensorModel};
use crate::belief::{Belief, ComponentMarginals};
use crate::scene::Scene;

/// Standard scores beyond which a crossing is negligible.
const Z0: f64 = 10.0;
/// Relative bound of the left-out terms per row (fraction of the cube's maximum).
const ROW_EPS: f64 = 1e-15;
/// Pair and cell threshold, as a fraction of the lower bound of the maximum.
const TAU_REL: f64 = 1e-17;
/// Homotopic terms left out for their weight, as a fraction of the largest weight bound.
const WEIGHT_REL: f64 = 1e-20;

/// `gamma` of a component at one time, with its 2 x 2 covariance.
type GammaAt = (GammaTerm, Matrix2<f64>);

/// Is the symmetric 4 x 4 matrix clearly positive definite (every Cholesky pivot above
/// `1e-12` of the largest diagonal entry)?
fn clearly_pd(s: &Matrix4<f64>) -> bool {
    let scale = (0..4).map(|i| s[(i, i)]).fold(0.0, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return false;
    }
    let floor = 1e-12 * scale;
    let mut l = [[0.0f64; 4]; 4];
    for j in 0..4 {
        let mut d = s[(j, j)];
        for lk in &l[j][..j] {
            d -= lk * lk;
        }
        if d.is_nan() || d <= floor {
            return false;
        }
        let dj = d.sqrt();
        l[j][j] = dj;
        for i in j + 1..4 {
            let mut v = s[(i, j)];
            for (a, b) in l[i][..j].iter().zip(&l[j][..j]) {
                v -= a * b;
            }
            l[i][j] = v / dj;
        }
    }
    true
}

/// Mean and covariance of `(x_t, y_t, x_{t+1}, y_{t+1})`, as [`Belief::joint`] gives them.
fn joint(belief: &Belief, m: &ComponentMarginals, c: usize, t: usize) -> Option<(Vector4<f64>, Matrix4<f64>)> {
    let (mean, cov) = m.joint(t);
    if clearly_pd(&cov) {
        Some((mean, cov))
    } else {
        belief.joint(c, t).ok()
    }
}

/// `G_c(t) = sum_i P_c(i; t -> t+1) KL_i` as [`super::homotopic::expected_kl`], leaving out rays
/// that cannot be crossed (see the module documentation); returns `G` and the bound of what was
/// left out (before the factor `w_c s_c`).
fn expected_kl_bounded(m: &Vector4<f64>, s: &Matrix4<f64>, scene: &Scene, kls: &[(i32, f64)]) -> (f64, f64) {
    let (s1, s2) = x_sds(s);
    let tail = norm_cdf(-Z0);
    let mut g = 0.0;
    let mut left_out = 0.0;
    let mut last_ray = usize::MAX;
    let mut probs = (0.0, 0.0);
    let mut skip = false;
    for &(letter, kl) in kls {
        let k = letter.unsigned_abs() as usize - 1;
        if k != last_ray {
            let a = scene.rays[k].origin[0];
            let (u, v) = ((a - m[0]) / s1, (a - m[2]) / s2);
            skip = (u > Z0 && v > Z0) || (u < -Z0 && v < -Z0);
            if !skip {
                probs = crossing_probs(m, s, &scene.rays[k]);
            }
            last_ray = k;
        }
        if skip {
            left_out += kl * tail;
        } else {
            g += kl * if letter > 0 { probs.0 } else { probs.1 };
        }
    }
    (g, left_out)
}

/// The heatcube of an online belief for every time after `t_now` (`t_now + 1 .. T - 1`):
/// letter informations from the belief's class belief and partial signature, then the cube as
/// [`super::heatcube::build`] gives it, evaluated by [`build_for_belief`] (equal within `1e-15` of
/// the cube's maximum).
pub fn for_belief(belief: &crate::belief::Belief, kind: GainKind, t_now: usize) -> Heatcube {
    let model = belief.model();
    let scene = model.scene();
    let mut kls = Vec::new();
    if kind.uses_letters() {
        super::homotopic::letter_kls(
            model.classes(),
            belief.homotopic_belief(),
            belief.rho(),
            scene.n_obstacles(),
            &mut kls,
        );
    }
    let t_end = model.t_len();
    let t_first = (t_now + 1).min(t_end);
    belief.prepare_marginals();
    build_for_belief(belief, scene, model.sensor(), kind, &kls, t_first..t_end)
}

/// The heatcube of `belief` over `times` (each `t >= 1`, `t < T`), equal to
/// [`super::heatcube::build`] on the belief within `1e-15` of the cube's maximum (see the
/// module documentation). `kls` are the letter informations (unused by kinds without a
/// homotopic term).
pub fn build_for_belief(
    belief: &Belief,
    scene: &Scene,
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    times: std::ops::Range<usize>,
) -> Heatcube {
    let (cells, points, xs) = active_cells(scene);
    let n_cells = cells.len();
    let t_first = times.start;
    let n_times = times.len();
    let k = belief.model().n_components();
    let margs: Vec<&ComponentMarginals> = (0..k).filter_map(|c| belief.component_marginals(c).ok()).collect();
    if n_cells == 0 || margs.len() != k || (!kind.uses_metric() && !kind.uses_mse() && kls.is_empty()) {
        return build(belief, scene, sensor, kind, kls, times);
    }
    let mut values = vec![0.0; n_times * n_cells];

    // Pass 1: the term of every (component, time) pair and what is left out per row.
    let (pairs, mut left_out) = pair_terms(belief, &margs, scene, sensor, kind, kls, times.clone());

    // Every pair's bound, once.
    let bounds: Vec<Vec<f64>> = pairs
        .iter()
        .map(|row| row.iter().map(|p| p.bound(sensor)).collect())
        .collect();
    let tau = TAU_REL * max_lower_bound(&pairs, &bounds, sensor, &xs);

    // Pass 2: the entries, in the reference order, without the negligible terms.
    for (((row, row_pairs), row_bounds), lo) in values.chunks_mut(n_cells).zip(&pairs).zip(&bounds).zip(&mut left_out) {
        add_row_terms(row, row_pairs, row_bounds, tau, sensor, &xs, lo);
    }

    // Rows whose left-out terms are not negligible are recomputed by the reference evaluation.
    let max = values.iter().copied().fold(0.0, f64::max);
    for ((r, row), t) in values.chunks_mut(n_cells).enumerate().zip(times) {
        if left_out[r] > ROW_EPS * max {
            row.fill(0.0);
            fill_row(belief, scene, sensor, kind, kls, &xs, row, t);
        }
    }
    kind.net_all(&mut values);
    Heatcube {
        kind,
        t_first,
        n_times,
        cells,
        points,
        values,
    }
}

/// Pass 1 of [`build_for_belief`]: the [`ComponentTerm`] of every (component, time) pair over
/// `times` that has weight and a usable joint, one list per time row, and per row the bound of
/// the homotopic terms left out (crossings beyond `Z0` standard scores, pairs whose weight
/// bound `w_c s_c sum_i KL_i` is below `WEIGHT_REL` of the largest).
fn pair_terms(
    belief: &Belief,
    margs: &[&ComponentMarginals],
    scene: &Scene,
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    times: std::ops::Range<usize>,
) -> (Vec<Vec<ComponentTerm>>, Vec<f64>) {
    let k = margs.len();
    let n_times = times.len();
    let weights = belief.weights();
    let sum_kl: f64 = kls.iter().map(|(_, kl)| kl).sum();
    let letters = kind.uses_letters() && !kls.is_empty();
    let open = super::kind::class_open(kls);
    let gammas: Vec<Vec<Option<GammaAt>>> = times
        .clone()
        .map(|t| {
            (0..k)
                .map(|c| {
                    if weights[c] <= 0.0 {
                        return None;
                    }
                    let (mu, s) = (margs[c].mean(t), margs[c].cov(t));
                    let s = Matrix2::new(s[0], s[1], s[1], s[2]);
                    Some((GammaTerm::new(sensor, Vector2::new(mu[0], mu[1]), &s), s))
                })
                .collect()
        })
        .collect();
    let weight_cut = if letters {
        let ub = gammas
            .iter()
            .flatten()
            .enumerate()
            .filter_map(|(i, g)| g.as_ref().map(|(g, _)| weights[i % k] * g.scale * sum_kl))
            .fold(0.0, f64::max);
        WEIGHT_REL * ub
    } else {
        0.0
    };
    let t_len = belief.model().t_len() as f64;
    let mut left_out = vec![0.0f64; n_times];
    let mut pairs: Vec<Vec<ComponentTerm>> = Vec::with_capacity(n_times);
    for ((r, t), row_g) in times.enumerate().zip(&gammas) {
        let mut row = Vec::new();
        for (c, entry) in row_g.iter().enumerate() {
            let Some((g, s)) = entry else { continue };
            let w = weights[c];
            let mut usable = true;
            let coef = kind.coefficients(w, open, || {
                if !letters {
                    return 0.0;
                }
                let ub = w * g.scale * sum_kl;
                if ub < weight_cut {
                    left_out[r] += ub;
                    return 0.0;
                }
                let Some((m, s4)) = joint(belief, margs[c], c, t - 1) else {
                    usable = false;
                    return 0.0;
                };
                let (gk, lo) = expected_kl_bounded(&m, &s4, scene, kls);
                left_out[r] += w * g.scale * lo;
                gk
            });
            if !usable {
                continue;
            }
            let mse = || belief.mse_block(c, t).map_or_else(|_| Matrix2::zeros(), |m| m / t_len);
            if let Some(term) = ComponentTerm::new(sensor, coef, g.mu, *s, mse) {
                row.push(term);
            }
        }
        pairs.push(row);
    }
    (pairs, left_out)
}

/// A lower bound of the cube's maximum: the largest single-pair term at any cell `xs` of the
/// three pairs of largest bound (largest bound first, ties in pair order, as a stable sort by
/// decreasing bound gives).
fn max_lower_bound(
    pairs: &[Vec<ComponentTerm>],
    bounds: &[Vec<f64>],
    sensor: &SensorModel,
    xs: &[Vector2<f64>],
) -> f64 {
    let mut top: Vec<(f64, usize, usize)> = Vec::with_capacity(4);
    for (r, row) in bounds.iter().enumerate() {
        for (i, &b) in row.iter().enumerate() {
            let pos = top.iter().position(|x| x.0.total_cmp(&b).is_lt()).unwrap_or(top.len());
            if pos < 3 {
                top.insert(pos, (b, r, i));
                top.truncate(3);
            }
        }
    }
    let mut m_lb = 0.0f64;
    for &(_, r, i) in &top {
        let p = &pairs[r][i];
        for x in xs {
            m_lb = m_lb.max(p.at(sensor, x));
        }
    }
    m_lb
}

/// Pass 2 of [`build_for_belief`] for one time row: add each pair's term at every cell `xs` to
/// `row`, in the reference order, leaving out pairs with bound below `tau` and cells where the
/// term is below `tau`; what is left out is added to the row's bound `left_out`.
fn add_row_terms(
    row: &mut [f64],
    row_pairs: &[ComponentTerm],
    row_bounds: &[f64],
    tau: f64,
    sensor: &SensorModel,
    xs: &[Vector2<f64>],
    left_out: &mut f64,
) {
    for (p, &b) in row_pairs.iter().zip(row_bounds) {
        if b < tau {
            *left_out += b;
            continue;
        }
        let q_cut = if tau > 0.0 { 2.0 * (b / tau).ln() } else { f64::INFINITY };
        let inv = p.g.inv;
        let mut cut = false;
        // `with_gamma`'s own test for a term with neither a metric nor a trajectory part.
        let homotopic_only = (p.delta <= 0.0 || p.delta.is_nan()) && p.beta == 0.0;
        for (v, x) in row.iter_mut().zip(xs) {
            let (dx, dy) = (x[0] - p.g.mu[0], x[1] - p.g.mu[1]);
            let q = inv[0] * dx * dx + 2.0 * inv[1] * dx * dy + inv[2] * dy * dy;
            if q > q_cut {
                cut = true;
                continue;
            }
            let gam = p.g.scale * (-0.5 * q).exp();
            // `with_gamma` of a term with only the homotopic part, written out.
            *v += if homotopic_only {
                p.alpha * gam
            } else {
                p.with_gamma(sensor, x, gam)
            };
        }
        if cut {
            *left_out += tau;
        }
    }
}
