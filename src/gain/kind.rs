//! The gain kinds and the one definition of their expected-gain map (docs/DESIGN.md section 8.4).
//!
//! Every kind factors over the components of the belief as
//!
//! `gain(x, t) = net(sum_c gamma_c(x, t) (alpha_c(t) + beta_c(t) MI_c(x, t) + delta_c(t) D_c(x, t)))`
//!
//! with `gamma_c` the detection probability of eq. 10, `MI_c(x, t) = 1/2 ln det(I + R(x)^-1
//! Sigma_c,t)` the information of a detection about `y_t` under component c (eq. 14),
//! `D_c(x, t) = 1/T tr((Sigma_c,t + R(x))^-1 M_c,t)` the reduction of the mean squared error of
//! the whole trajectory that a detection of `y_t` brings under component c (`M_c,t = sum_s
//! Cov(y_t, y_s) Cov(y_s, y_t)`, the `t`-th diagonal block of the squared posterior
//! covariance; [`super::MixtureView::mse_block`]), three per-component coefficients
//! ([`GainKind::coefficients`]) and `net` the identity except for `trajectory`:
//!
//! | kind | `alpha_c(t)` | `beta_c(t)` | `delta_c(t)` | `net(v)` |
//! |---|---|---|---|---|
//! | homotopic (eqs. 6-8) | `w_c G_c(t - 1)` | 0 | 0 | `v` |
//! | metric (eq. 14) | 0 | `w_c` | 0 | `v` |
//! | hybrid(lambda) | `w_c G_c(t - 1)` | `lambda w_c` | 0 | `v` |
//! | gated(lambda) | `w_c G_c(t - 1)` | `lambda w_c` while the class is open ([`class_open`]), else 0 | 0 | `v` |
//! | trajectory(mu, c) | `w_c G_c(t - 1)` | 0 | `mu w_c` | `max(0, v - c)` |
//!
//! `trajectory` values a measurement by the class information it is expected to bring plus
//! `mu` nats per m^2 of expected reduction of the trajectory's mean squared error (what the
//! ADE measures), net of a cost of `c` nats per measurement: a measurement whose expected
//! value is below its cost is not worth taking, so the cube empties, and the protocol stops,
//! once neither the class nor the trajectory has much left to learn (docs/DESIGN.md 8.6).
//!
//! `G_c(t) = sum_i P_c(i; t -> t+1) KL_i` is the expected letter information of
//! [`super::homotopic::expected_kl`]. A component with `alpha_c = beta_c = 0` costs nothing.
//! The reference heatcube ([`super::heatcube::build`]), its fast evaluation
//! ([`super::fast::build_for_belief`]) and the env's next-step gain map
//! ([`gain_slice_into`]) all evaluate [`ComponentTerm`]; adding a kind means adding its row
//! to [`GainKind::coefficients`] (and its name to [`GainKind::NAMES`]).

use std::hash::{Hash, Hasher};

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use super::homotopic::expected_kl;
use super::metric::{gaussian_mi, mse_reduction};
use super::{GainError, GammaTerm, MixtureView, SensorModel};
use crate::scene::Ray;

/// Weight `lambda` of the metric term in [`GainKind::Hybrid`], in nats of class information
/// per nat of position information: `0 <= lambda <= MetricWeight::MAX` (also the gate weight
/// of [`GainKind::Gated`] and the `mu` and cost of [`GainKind::Trajectory`]).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct MetricWeight(f64);

impl MetricWeight {
    /// The weight chosen by cross-validation within the training hours of the ATC validation
    /// protocol (docs/RESULTS.md, "Gain validation").
    pub const DEFAULT: MetricWeight = MetricWeight(1.0);

    /// The largest weight, `1e12`: far beyond any useful trade-off (the default is 1), and
    /// small enough that a gain times it stays finite (a weight near `f64::MAX` turned every
    /// return into `inf`).
    pub const MAX: f64 = 1e12;

    /// A weight; an error names the value unless `0 <= value <= MAX`.
    pub fn new(value: f64) -> Result<MetricWeight, GainError> {
        if (0.0..=Self::MAX).contains(&value) {
            Ok(MetricWeight(value + 0.0))
        } else {
            Err(GainError::BadWeight { value })
        }
    }

    /// The value.
    pub fn get(self) -> f64 {
        self.0
    }
}

impl PartialEq for MetricWeight {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_bits() == other.0.to_bits()
    }
}

impl Eq for MetricWeight {}

impl Hash for MetricWeight {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.0.to_bits().hash(state);
    }
}

/// Parameters of [`GainKind::Trajectory`]: the weight `mu` of the trajectory term (nats per
/// m^2 of mean squared error) and the cost `c` of a measurement (nats).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TrajectoryGain {
    /// `mu`, nats per m^2.
    pub weight: MetricWeight,
    /// `c`, nats per measurement.
    pub cost: MetricWeight,
}

impl TrajectoryGain {
    /// The weight and cost chosen by cross-validation within the training hours of the ATC
    /// validation protocol (docs/RESULTS.md, "Gain validation").
    pub const DEFAULT: TrajectoryGain = TrajectoryGain {
        weight: MetricWeight(TRAJECTORY_WEIGHT),
        cost: MetricWeight(TRAJECTORY_COST),
    };
}

/// Default `mu` of [`TrajectoryGain`].
pub const TRAJECTORY_WEIGHT: f64 = 1.0;
/// Default `c` of [`TrajectoryGain`].
pub const TRAJECTORY_COST: f64 = 0.1;

/// The three per-component coefficients of a kind (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// `alpha_c`: the homotopic term.
    pub alpha: f64,
    /// `beta_c`: the mutual-information term.
    pub beta: f64,
    /// `delta_c`: the mean-squared-error term.
    pub delta: f64,
}

impl Coefficients {
    /// Does the component contribute anything?
    #[inline]
    pub fn any(&self) -> bool {
        self.alpha > 0.0 || self.beta > 0.0 || self.delta > 0.0
    }
}

/// Which expected gain a heatcube or gain map holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum GainKind {
    /// Homotopic information gain (eqs. 6-8).
    Homotopic,
    /// Metric information gain (eq. 14, mutual-information form).
    Metric,
    /// `HIG + lambda MIG`: the homotopic gain plus a weighted metric term that keeps sensing
    /// where the target is once no crossing is left to observe.
    Hybrid(MetricWeight),
    /// `HIG + lambda 1[class open] MIG`: the hybrid gain while some crossing can still change
    /// the class belief (a letter with `KL_i > 0`), nothing once the class is settled.
    Gated(MetricWeight),
    /// `max(0, HIG + mu D - c)`: class information plus the expected reduction of the
    /// trajectory's mean squared error, net of a cost per measurement.
    Trajectory(TrajectoryGain),
}

impl GainKind {
    /// The name of every kind, as [`std::str::FromStr`] reads it (`"hybrid"` takes
    /// [`MetricWeight::DEFAULT`]; `"hybrid:0.3"` sets the weight; `"trajectory:mu:c"` sets
    /// the weight and the cost).
    pub const NAMES: [&'static str; 5] = ["homotopic", "metric", "hybrid", "gated", "trajectory"];

    /// The kind's name (without a weight).
    pub fn name(self) -> &'static str {
        match self {
            GainKind::Homotopic => "homotopic",
            GainKind::Metric => "metric",
            GainKind::Hybrid(_) => "hybrid",
            GainKind::Gated(_) => "gated",
            GainKind::Trajectory(_) => "trajectory",
        }
    }

    /// Does the kind read the letter informations `KL_i` (the homotopic term)?
    pub fn uses_letters(self) -> bool {
        self.coefficients(1.0, true, || 1.0).alpha > 0.0
    }

    /// Does the kind have a metric (mutual-information) term?
    pub fn uses_metric(self) -> bool {
        self.coefficients(1.0, true, || 0.0).beta > 0.0
    }

    /// Does the kind have a mean-squared-error term?
    pub fn uses_mse(self) -> bool {
        self.coefficients(1.0, true, || 0.0).delta > 0.0
    }

    /// The coefficients of a component of weight `w` whose expected letter information is
    /// `g()` (evaluated only when the kind needs it); `open` says whether some letter can
    /// still change the class belief (the letter informations are not all 0).
    #[inline]
    pub fn coefficients(self, w: f64, open: bool, g: impl FnOnce() -> f64) -> Coefficients {
        let (alpha, beta, delta) = match self {
            GainKind::Homotopic => (w * g(), 0.0, 0.0),
            GainKind::Metric => (0.0, w, 0.0),
            GainKind::Hybrid(lambda) => (w * g(), lambda.get() * w, 0.0),
            GainKind::Gated(lambda) => (w * g(), if open { lambda.get() * w } else { 0.0 }, 0.0),
            GainKind::Trajectory(p) => (w * g(), 0.0, p.weight.get() * w),
        };
        Coefficients { alpha, beta, delta }
    }

    /// The value of a cell from the sum `v` of its component terms: `max(0, v - c)` for
    /// [`GainKind::Trajectory`], `v` for the others.
    #[inline]
    pub fn net(self, v: f64) -> f64 {
        match self {
            GainKind::Trajectory(p) => (v - p.cost.get()).max(0.0),
            _ => v,
        }
    }

    /// [`GainKind::net`] over every value.
    pub fn net_all(self, values: &mut [f64]) {
        if let GainKind::Trajectory(_) = self {
            for v in values {
                *v = self.net(*v);
            }
        }
    }
}

impl std::fmt::Display for GainKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GainKind::Hybrid(w) | GainKind::Gated(w) if *w != MetricWeight::DEFAULT => {
                write!(f, "{}:{}", self.name(), w.get())
            }
            GainKind::Trajectory(p) if *p != TrajectoryGain::DEFAULT => {
                write!(f, "trajectory:{}:{}", p.weight.get(), p.cost.get())
            }
            k => f.write_str(k.name()),
        }
    }
}

impl std::str::FromStr for GainKind {
    type Err = GainError;
    fn from_str(s: &str) -> Result<Self, GainError> {
        match s {
            "homotopic" => Ok(GainKind::Homotopic),
            "metric" => Ok(GainKind::Metric),
            "hybrid" => Ok(GainKind::Hybrid(MetricWeight::DEFAULT)),
            "gated" => Ok(GainKind::Gated(MetricWeight::DEFAULT)),
            "trajectory" => Ok(GainKind::Trajectory(TrajectoryGain::DEFAULT)),
            other => {
                let unknown = || GainError::UnknownKind {
                    value: other.to_string(),
                };
                let (name, rest) = other.split_once(':').ok_or_else(unknown)?;
                // No whitespace anywhere, as in the bare names (" homotopic" is unknown too).
                let number = |w: &str| {
                    if w.is_empty() || w.contains(char::is_whitespace) {
                        return Err(unknown());
                    }
                    w.parse::<f64>().map_err(|_| unknown())
                };
                match name {
                    "hybrid" => Ok(GainKind::Hybrid(MetricWeight::new(number(rest)?)?)),
                    "gated" => Ok(GainKind::Gated(MetricWeight::new(number(rest)?)?)),
                    "trajectory" => {
                        let (w, c) = match rest.split_once(':') {
                            Some((w, c)) => (number(w)?, number(c)?),
                            None => (number(rest)?, TRAJECTORY_COST),
                        };
                        Ok(GainKind::Trajectory(TrajectoryGain {
                            weight: MetricWeight::new(w)?,
                            cost: MetricWeight::new(c)?,
                        }))
                    }
                    _ => Err(unknown()),
                }
            }
        }
    }
}

/// Is the class still open: can some crossing still change the class belief (a letter with
/// `KL_i > 0`; [`super::homotopic::letter_kls`] keeps only those)?
#[inline]
pub fn class_open(kls: &[(i32, f64)]) -> bool {
    !kls.is_empty()
}

/// The contribution of one component at one time to every cell:
/// `gamma_c(x) (alpha + beta MI_c(x) + delta D_c(x))`.
#[derive(Debug, Clone, Copy)]
pub struct ComponentTerm {
    /// `gamma_c` at this time.
    pub g: GammaTerm,
    /// `alpha_c(t)`.
    pub alpha: f64,
    /// `beta_c(t)`.
    pub beta: f64,
    /// `delta_c(t)`.
    pub delta: f64,
    /// Covariance of `y_t` under the component (for `MI_c` and `D_c`).
    pub s: Matrix2<f64>,
    /// `M_c,t / T` (for `D_c`; zero unless `delta > 0`).
    pub m: Matrix2<f64>,
}

impl ComponentTerm {
    /// The term of a component with coefficients `coef`, marginal `N(mu, s)` and
    /// mean-squared-error block `m = M_c,t / T` (read only when `coef.delta > 0`), or `None`
    /// when it contributes nothing (every coefficient 0).
    #[inline]
    pub fn new(
        sensor: &SensorModel,
        coef: Coefficients,
        mu: Vector2<f64>,
        s: Matrix2<f64>,
        m: impl FnOnce() -> Matrix2<f64>,
    ) -> Option<ComponentTerm> {
        if !coef.any() {
            return None;
        }
        Some(ComponentTerm {
            g: GammaTerm::new(sensor, mu, &s),
            alpha: coef.alpha,
            beta: coef.beta,
            delta: coef.delta,
            s,
            m: if coef.delta > 0.0 { m() } else { Matrix2::zeros() },
        })
    }

    /// The term at `x` given `gam = gamma_c(x)`.
    #[inline]
    pub fn with_gamma(&self, sensor: &SensorModel, x: &Vector2<f64>, gam: f64) -> f64 {
        if self.delta > 0.0 {
            if gam <= 0.0 {
                return 0.0;
            }
            let v = sensor.noise_var((x - self.g.mu).norm());
            let mut val = self.alpha + self.delta * mse_reduction(&self.s, &self.m, v);
            if self.beta > 0.0 {
                val += self.beta * gaussian_mi(&self.s, v);
            }
            return gam * val;
        }
        if self.beta == 0.0 {
            return self.alpha * gam;
        }
        if gam <= 0.0 {
            return 0.0;
        }
        let mi = gaussian_mi(&self.s, sensor.noise_var((x - self.g.mu).norm()));
        if self.alpha == 0.0 {
            self.beta * gam * mi
        } else {
            gam * (self.alpha + self.beta * mi)
        }
    }

    /// The term at `x`.
    #[inline]
    pub fn at(&self, sensor: &SensorModel, x: &Vector2<f64>) -> f64 {
        self.with_gamma(sensor, x, self.g.eval(*x))
    }

    /// Its largest value over the plane: `s_c (alpha + beta MI_c(sigma0^2))`, with `s_c` the
    /// largest `gamma_c` and the noise at its floor.
    pub fn bound(&self, sensor: &SensorModel) -> f64 {
        let mi = if self.beta > 0.0 {
            gaussian_mi(&self.s, sensor.sigma0_sq)
        } else {
            0.0
        };
        let d = if self.delta > 0.0 {
            mse_reduction(&self.s, &self.m, sensor.sigma0_sq)
        } else {
            0.0
        };
        self.g.scale * (self.alpha + self.beta * mi + self.delta * d)
    }
}

/// The term of component `c` of `view` at time `t >= 1` (`None` when it contributes nothing):
/// the one evaluation of the coefficients that the reference cube and the env's gain map use.
pub fn component_term<M: MixtureView + ?Sized>(
    view: &M,
    rays: &[Ray],
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    c: usize,
    t: usize,
) -> Option<ComponentTerm> {
    let w = view.weight(c);
    if w <= 0.0 {
        return None;
    }
    let coef = kind.coefficients(w, class_open(kls), || expected_kl(view, c, t - 1, rays, kls));
    if !coef.any() {
        return None;
    }
    let (mu, s) = view.marginal(c, t);
    ComponentTerm::new(sensor, coef, mu, s, || view.mse_block(c, t) / view.t_len() as f64)
}

/// `1 / ln 2`.
const INV_LN_2: f64 = std::f64::consts::LOG2_E;
/// Smallest biased binary exponent (`e + 1023`) of a partial sum next to which a term is
/// tested for being lost to rounding: `e >= -900`, far above the subnormal range, so every
/// rounding error of the term and of its bound is relative.
const NOOP_MIN_BIASED_EXP: f64 = 123.0;
/// Largest biased binary exponent of a finite number.
const MAX_BIASED_EXP: f64 = 2046.0;
/// Smallest exponent `-q/2` of `gamma`'s Gaussian at which a term is tested (`e^{-700}` is a
/// normal number, so `gamma` carries only relative rounding errors).
const NOOP_MIN_LOG_GAMMA: f64 = -700.0;

/// The threshold of [`lost_to_rounding`] for a term bound `B e^{lg}`: `log2 B + 55 + 1023`.
#[inline]
fn loss_offset(bound: f64) -> f64 {
    bound.ln() * INV_LN_2 + 55.0 + 1023.0
}

/// Would adding a non-negative term `T <= B e^{lg}` to the partial sum `s` leave `s` unchanged
/// (`fl(s + T) = s`)? `offset` is [`loss_offset`] of `B`. In round-to-nearest `fl(s + T) = s`
/// when `T < ulp(s) / 2 = 2^(e - 53)`, `e` the binary exponent of `s`; the test asks for
/// `T < 2^(e - 55)` (a factor 4 below), which covers the rounding of the bound and of the
/// term's own evaluation: `log2 B + lg / ln 2 + 55 + 1023 < e + 1023`. Only for a positive
/// normal `s` with `e >= -900` (the sign bit makes a negative `s` fail the range test, as
/// 0, subnormals, infinities and NaN do); a NaN bound fails the comparison.
#[inline]
fn lost_to_rounding(s: f64, offset: f64, lg: f64) -> bool {
    let biased = (s.to_bits() >> 52) as f64;
    lg > NOOP_MIN_LOG_GAMMA
        && (NOOP_MIN_BIASED_EXP..=MAX_BIASED_EXP).contains(&biased)
        && offset + lg * INV_LN_2 < biased
}

/// Add the gain of every component at time `t >= 1` to `out`: `out[cell] += gain(x, t)` for
/// each `(cell, x)` of `cells` and `points`. The one evaluation of [`GainKind`]'s expected
/// gain (the reference heatcube row and the env's gain map).
///
/// The components are added in order, one term per cell,
/// `T_c(x) = gamma_c(x) (alpha_c + beta_c MI_c(x) + delta_c D_c(x))`,
/// and a term is skipped where adding it cannot change the sum:
/// `T_c(x) <= B_c e^{-q_c(x)/2}` with `B_c` its bound ([`ComponentTerm::bound`]) and `q_c` the
/// quadratic form of `gamma_c`, so when `ln B_c - q_c(x)/2` is below `ln(ulp(s)/8)` of the
/// partial sum `s` at the cell, `fl(s + T_c(x)) = s` (`lost_to_rounding`) and the term is
/// never evaluated (no exponential). A component whose terms are lost at every cell even with
/// the largest expected letter information `G_c <= sum_i KL_i` (every crossing probability at
/// most 1) is skipped before its crossing probabilities are computed. Both skips leave every
/// value bit for bit as the plain sum of every term in component order.
#[allow(clippy::too_many_arguments)]
pub fn add_gain<M: MixtureView + ?Sized>(
    view: &M,
    rays: &[Ray],
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    t: usize,
    cells: impl Iterator<Item = usize> + Clone,
    points: &[Vector2<f64>],
    out: &mut [f64],
) {
    let open = class_open(kls);
    let sum_kl: f64 = kls.iter().map(|(_, kl)| kl).sum();
    let t_len = view.t_len() as f64;
    for c in 0..view.n_components() {
        let w = view.weight(c);
        if w <= 0.0 {
            continue;
        }
        let largest = kind.coefficients(w, open, || sum_kl);
        if !largest.any() {
            continue;
        }
        let (mu, s) = view.marginal(c, t);
        let mse = || view.mse_block(c, t) / t_len;
        let Some(upper) = ComponentTerm::new(sensor, largest, mu, s, mse) else {
            continue;
        };
        let upper_offset = loss_offset(upper.bound(sensor));
        let lost = |x: &Vector2<f64>, cell: usize| lost_to_rounding(out[cell], upper_offset, -0.5 * upper.g.quad(*x));
        if cells.clone().zip(points).all(|(cell, x)| lost(x, cell)) {
            continue;
        }
        let Some(term) = component_term(view, rays, sensor, kind, kls, c, t) else {
            continue;
        };
        let offset = loss_offset(term.bound(sensor));
        for (cell, x) in cells.clone().zip(points) {
            let q = term.g.quad(*x);
            if lost_to_rounding(out[cell], offset, -0.5 * q) {
                continue;
            }
            out[cell] += term.with_gamma(sensor, x, term.g.from_quad(q));
        }
    }
}

/// [`add_gain`] without the skips: every term of every component evaluated and added in
/// order (the oracle of the tests).
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_gain_every_term<M: MixtureView + ?Sized>(
    view: &M,
    rays: &[Ray],
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    t: usize,
    cells: impl Iterator<Item = usize> + Clone,
    points: &[Vector2<f64>],
    out: &mut [f64],
) {
    for c in 0..view.n_components() {
        let Some(term) = component_term(view, rays, sensor, kind, kls, c, t) else {
            continue;
        };
        for (cell, x) in cells.clone().zip(points) {
            out[cell] += term.at(sensor, x);
        }
    }
}

/// Expected gain at time `t_next` at each of `points`, scattered to `cells` of `out` (`out` is
/// zeroed first; its other entries stay 0; all 0 unless `1 <= t_next < T`): one time slice of
/// [`super::heatcube::build`], without allocating.
#[allow(clippy::too_many_arguments)]
pub fn gain_slice_into<M: MixtureView + ?Sized>(
    view: &M,
    rays: &[Ray],
    sensor: &SensorModel,
    kind: GainKind,
    kls: &[(i32, f64)],
    t_next: usize,
    cells: &[usize],
    points: &[Vector2<f64>],
    out: &mut [f64],
) {
    out.fill(0.0);
    if t_next == 0 || t_next >= view.t_len() {
        return;
    }
    add_gain(
        view,
        rays,
        sensor,
        kind,
        kls,
        t_next,
        cells.iter().copied(),
        points,
        out,
    );
    for &cell in cells {
        out[cell] = kind.net(out[cell]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{Belief, Component, HomotopicModel, SensorParams, Vomp, VompConfig};
    use crate::gain::homotopic::letter_kls;
    use crate::scene::{Point, Scene};
    use crate::Word;
    use nalgebra::{DMatrix, DVector};
    use std::sync::Arc;

    /// Three straight-line classes in sim3, every component the contaminated normal
    /// `(1 - eps) N(mu, S) + eps N(mu, kappa S)` stored as two components (as the fitted
    /// default model stores it), `kappa = 16`.
    fn tailed_model(t_len: usize) -> HomotopicModel {
        let scene = Scene::builtin("sim3").unwrap();
        let line = |y0: f64, y1: f64| -> Vec<Point> {
            (0..t_len)
                .map(|t| {
                    let f = t as f64 / (t_len - 1) as f64;
                    [-9.0 + 18.0 * f, y0 + (y1 - y0) * f]
                })
                .collect()
        };
        let tracks = [line(-6.0, -6.0), line(-1.0, -1.5), line(5.0, 4.0)];
        let classes: Vec<Word> = tracks.iter().map(|p| scene.reduced_signature(p).unwrap()).collect();
        let vomp = Vomp::fit(&classes, scene.n_obstacles(), VompConfig::default()).unwrap();
        let d = 2 * t_len;
        let cov = |s: f64| {
            DMatrix::from_fn(d, d, |i, j| {
                let (ti, tj) = ((i / 2) as f64, (j / 2) as f64);
                if i % 2 == j % 2 {
                    s * (-(ti - tj).powi(2) / 30.0).exp() + if i == j { 0.02 } else { 0.0 }
                } else {
                    0.0
                }
            })
        };
        let (eps, kappa) = (0.3, 16.0);
        let mut comps = Vec::new();
        for (k, p) in tracks.iter().enumerate() {
            for (w, dy, s) in [(0.7, 0.0, 0.5), (0.3, 0.6, 1.0)] {
                let mean = DVector::from_iterator(d, p.iter().flat_map(|q| [q[0], q[1] + dy]));
                comps.push(Component {
                    class: k,
                    weight_in_class: w * (1.0 - eps),
                    mean: mean.clone(),
                    cov: cov(s),
                });
                comps.push(Component {
                    class: k,
                    weight_in_class: w * eps,
                    mean,
                    cov: cov(s) * kappa,
                });
            }
        }
        HomotopicModel::from_parts(scene, t_len, classes, vomp, comps, SensorParams::default()).unwrap()
    }

    /// The gain map with the skips equals the sum of every term bit for bit, for every kind,
    /// along an episode of detections and misses in which most components fall to tiny
    /// weights (so that terms are lost to rounding and skipped).
    #[test]
    fn skipped_terms_leave_the_gain_map_bit_for_bit() {
        let t_len = 30;
        let model = Arc::new(tailed_model(t_len));
        let scene = model.scene().clone();
        let sensor = *model.sensor();
        let cells = scene.grid.active();
        let points: Vec<Vector2<f64>> = cells
            .iter()
            .map(|&i| {
                let p = scene.grid.point(i);
                Vector2::new(p[0], p[1])
            })
            .collect();
        let kinds = [
            GainKind::Homotopic,
            GainKind::Metric,
            GainKind::Hybrid(MetricWeight::DEFAULT),
            GainKind::Gated(MetricWeight::new(0.5).unwrap()),
            GainKind::Trajectory(TrajectoryGain::DEFAULT),
        ];
        let mut belief = Belief::new(Arc::clone(&model));
        let mut kls = Vec::new();
        let (mut lost, mut compared) = (0usize, 0usize);
        for t in 0..t_len - 1 {
            // The target walks the middle class a little off its mean; every third step senses
            // from next to it, the others miss from afar.
            let f = t as f64 / (t_len - 1) as f64;
            let y = [-9.0 + 18.0 * f, -1.0 - 0.5 * f + 0.3 * (t as f64).sin()];
            if t % 3 == 0 {
                belief
                    .update([y[0] + 0.5, y[1]], t, Some([y[0] + 0.05, y[1] - 0.02]))
                    .unwrap();
            } else {
                belief.update([y[0] + 6.0, y[1] + 3.0], t, None).unwrap();
            }
            belief.prepare_window(t, false);
            letter_kls(
                model.classes(),
                belief.homotopic_belief(),
                belief.rho(),
                scene.n_obstacles(),
                &mut kls,
            );
            for kind in kinds {
                let mut got = vec![0.0; scene.grid.len()];
                let mut want = vec![0.0; scene.grid.len()];
                add_gain(
                    &belief,
                    &scene.rays,
                    &sensor,
                    kind,
                    &kls,
                    t + 1,
                    cells.iter().copied(),
                    &points,
                    &mut got,
                );
                add_gain_every_term(
                    &belief,
                    &scene.rays,
                    &sensor,
                    kind,
                    &kls,
                    t + 1,
                    cells.iter().copied(),
                    &points,
                    &mut want,
                );
                for (a, b) in got.iter().zip(&want) {
                    assert_eq!(a.to_bits(), b.to_bits(), "{kind} at t = {}: {a} vs {b}", t + 1);
                }
                compared += 1;
                // Count the terms the plain sum adds without effect: the skips had work to do.
                let mut acc = vec![0.0; scene.grid.len()];
                for c in 0..belief.n_components() {
                    let Some(term) = component_term(&belief, &scene.rays, &sensor, kind, &kls, c, t + 1) else {
                        continue;
                    };
                    for (&cell, x) in cells.iter().zip(&points) {
                        let v = term.at(&sensor, x);
                        lost += usize::from(acc[cell] > 0.0 && acc[cell] + v == acc[cell] && v > 0.0);
                        acc[cell] += v;
                    }
                }
            }
        }
        assert_eq!(compared, kinds.len() * (t_len - 1));
        assert!(
            lost > 1000,
            "only {lost} terms lost to rounding: the skips were not exercised"
        );
    }

    #[test]
    fn lost_to_rounding_claims_only_terms_below_an_eighth_of_an_ulp() {
        // ulp(1) / 2 = 2^-53: a term bound below 2^-55 is claimed lost; 2^-54 is not.
        let at = |b: f64, s: f64| lost_to_rounding(s, loss_offset(b), 0.0);
        assert!(at(2f64.powi(-56), 1.0));
        assert!(1.0 + 2f64.powi(-56) == 1.0);
        assert!(!at(2f64.powi(-54), 1.0));
        assert!(!at(2f64.powi(-54), 1.5));
        assert!(at(2f64.powi(-56), 1.99));
        assert!(!at(1e-300, 0.0));
        assert!(!at(1e-300, -1.0));
        assert!(!at(1e-300, 2f64.powi(-950)));
        assert!(!at(f64::NAN, 1.0));
        assert!(!at(1e-300, f64::INFINITY));
        assert!(!at(1e-300, f64::NAN));
        assert!(at(3.0e10 * 2f64.powi(-57), 3.0e10));
        // The exponent of gamma enters as e^{lg}; below e^{-700} nothing is claimed.
        assert!(lost_to_rounding(1.0, loss_offset(1.0), -60.0));
        assert!(!lost_to_rounding(1.0, loss_offset(1.0), -30.0));
        assert!(!lost_to_rounding(1.0, loss_offset(1.0), -701.0));
    }

    #[test]
    fn names_parse_and_print_back() {
        for name in GainKind::NAMES {
            let k: GainKind = name.parse().unwrap();
            assert_eq!(k.name(), name);
            assert_eq!(k.to_string(), name);
        }
        let k: GainKind = "hybrid:0.25".parse().unwrap();
        assert_eq!(k, GainKind::Hybrid(MetricWeight::new(0.25).unwrap()));
        assert_eq!(k.to_string(), "hybrid:0.25");
        assert_eq!(k.to_string().parse::<GainKind>().unwrap(), k);
        for bad in [
            "hybrid:-1",
            "hybrid:nan",
            "hybrid:x",
            "kl",
            "Hybrid",
            "hybrid:1e308",
            "hybrid:1e13",
            "gated: 1",
            "gated:1 ",
            "trajectory:1: 2",
            " homotopic",
            "hybrid:",
        ] {
            assert!(bad.parse::<GainKind>().is_err(), "{bad}");
        }
        assert!(GainKind::Homotopic.uses_letters() && !GainKind::Homotopic.uses_metric());
        assert!(!GainKind::Metric.uses_letters() && GainKind::Metric.uses_metric());
        assert!(k.uses_letters() && k.uses_metric());
        assert!(!GainKind::Hybrid(MetricWeight::new(0.0).unwrap()).uses_metric());
        let k: GainKind = "trajectory:0.5:0.02".parse().unwrap();
        let want = TrajectoryGain {
            weight: MetricWeight::new(0.5).unwrap(),
            cost: MetricWeight::new(0.02).unwrap(),
        };
        assert_eq!(k, GainKind::Trajectory(want));
        assert_eq!(k.to_string(), "trajectory:0.5:0.02");
        assert_eq!(k.to_string().parse::<GainKind>().unwrap(), k);
        let k: GainKind = "trajectory:2".parse().unwrap();
        assert_eq!(k.to_string().parse::<GainKind>().unwrap(), k);
        assert!(k.uses_letters() && k.uses_mse() && !k.uses_metric());
        for bad in [
            "trajectory:-1",
            "trajectory:1:-0.1",
            "trajectory:1:x",
            "trajectory:1:2:3",
        ] {
            assert!(bad.parse::<GainKind>().is_err(), "{bad}");
        }
        assert_eq!(k.net(0.05), 0.0);
        assert!((k.net(0.35) - (0.35 - TRAJECTORY_COST)).abs() < 1e-15);
        assert_eq!(GainKind::Metric.net(0.05), 0.05);
    }
}
