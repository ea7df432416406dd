//! Parameters of the synthetic generator, one [`SyntheticConfig`] per scene.

use serde::{Deserialize, Serialize};

use super::SyntheticError;
use crate::{Point, Word};

/// Version of the generator's algorithm. Bump it whenever the output for a given config and
/// seed changes; it is part of the cache key, so old cache files are not reused.
pub const GENERATOR_VERSION: u32 = 1;

/// An entrance: the stretch of the scene boundary between the boundary points nearest to `a`
/// and to `b` (the shorter way round). Entry and exit points are drawn uniformly along the
/// stretch, then moved into the domain by a depth drawn from [`SyntheticConfig::gate_depth`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gate {
    /// One end of the stretch.
    pub a: Point,
    /// The other end.
    pub b: Point,
}

/// One row of a route table: walkers of class `word` from gate `from` to gate `to`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    /// Reduced h-signature the route realises.
    pub word: Word,
    /// Entry gate (index into [`SyntheticConfig::gates`]).
    pub from: usize,
    /// Exit gate.
    pub to: usize,
    /// Relative frequency of the row within its class (e.g. a count of real tracks).
    pub weight: f64,
}

/// How a walker chooses its entry, exit and homotopy class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RouteChoice {
    /// Entry and exit gates are drawn independently by weight. The walker then chooses among
    /// the homotopy classes whose shortest path is at most `slack` metres longer than the
    /// shortest path overall, class `h` with probability
    /// `P(h) ∝ w_h exp(-(L_h - L_min) / temperature)` (a logit route-choice model; `w_h` is
    /// the weight listed in `class_weights`, 1 when not listed).
    Logit {
        /// `(gate, weight)` of the entries.
        entries: Vec<(usize, f64)>,
        /// `(gate, weight)` of the exits.
        exits: Vec<(usize, f64)>,
        /// Temperature of the logit, metres of detour.
        temperature: f64,
        /// Classes whose shortest path is longer than the shortest by more than this are
        /// not considered, metres.
        slack: f64,
        /// Multipliers `w_h` of chosen classes.
        class_weights: Vec<(Word, f64)>,
    },
    /// A route table. The class of a walker is drawn with shares proportional to
    /// `class_weights` (classes without a row are left out; when empty, the sums of the rows'
    /// weights), where each of the `floor_classes` most frequent non-empty classes is raised
    /// to a share of at least `floor` and the others scaled down to make room; then a row of
    /// that class is drawn by weight.
    Table {
        /// The rows.
        routes: Vec<Route>,
        /// Class frequencies (e.g. real tracks per class).
        class_weights: Vec<(Word, f64)>,
        /// Minimum share of each of the `floor_classes` most frequent non-empty classes.
        floor: f64,
        /// How many classes the floor applies to.
        floor_classes: usize,
    },
}

/// Preferred walking speed of a walker: a normal distribution truncated to `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedModel {
    /// Mean before truncation, m/s.
    pub mean: f64,
    /// Standard deviation before truncation, m/s.
    pub std: f64,
    /// Lower truncation, m/s.
    pub min: f64,
    /// Upper truncation, m/s.
    pub max: f64,
}

/// Ornstein-Uhlenbeck perturbation `x` of a walker's heading (radians) or relative speed:
/// `dx = -x / tau dt + sigma sqrt(2 / tau) dW`, stationary standard deviation `sigma`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OuNoise {
    /// Stationary standard deviation.
    pub sigma: f64,
    /// Correlation time, seconds.
    pub tau: f64,
}

/// Smooth lateral meandering of a route: the route, resampled every metre of arc length `s`,
/// is shifted along its normal by
/// `e(s) = w(s) sum_{k=1..3} a_k sin(2 pi s / lambda_k + phi_k)`, with `lambda_k` uniform in
/// `wavelength`, `phi_k` uniform, `a_k ~ N(0, 2 A^2 / 3)` (so that `E[e^2] = A^2` away from the
/// ends), a per-walker amplitude `A = amplitude exp(spread z - spread^2 / 2)` (`z` standard
/// normal, so `E[A] = amplitude`), and the taper `w(s) = min(1, s / 3, (L - s) / 3)`. A shifted
/// route that loses clearance or changes class is retried at half the amplitude (twice), else
/// the planned route is kept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Meander {
    /// Mean amplitude `amplitude` (standard deviation of the offset), metres.
    pub amplitude: f64,
    /// Log-normal spread of the per-walker amplitude.
    pub spread: f64,
    /// Range of the wavelengths, metres.
    pub wavelength: [f64; 2],
}

/// All parameters of one scene's generator. The serialised config is hashed into the cache key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SyntheticConfig {
    /// Scene name the config is for.
    pub scene: String,
    /// Number of walkers to simulate (tracks that fail a check are dropped, so the output may
    /// hold slightly fewer).
    pub n_walkers: usize,
    /// Interval of the output samples, seconds.
    pub dt: f64,
    /// Integration step of the crowd simulation, seconds; `dt` must be a multiple of it.
    pub sim_dt: f64,
    /// Entrances.
    pub gates: Vec<Gate>,
    /// Distance range `[min, max]` of entry and exit points from the boundary, metres.
    pub gate_depth: [f64; 2],
    /// Route choice.
    pub routes: RouteChoice,
    /// Preferred speeds.
    pub speed: SpeedModel,
    /// Heading perturbation (radians).
    pub heading: OuNoise,
    /// Relative speed perturbation (fraction of the preferred speed).
    pub pace: OuNoise,
    /// Clearance from obstacles kept by planned routes (obstacles inflated by this), metres.
    pub clearance: f64,
    /// Clearance from the domain boundary kept by planned routes, metres.
    pub wall_clearance: f64,
    /// Each walker passes each obstacle corner of its route at an extra distance drawn
    /// uniformly from `[0, spread]`, metres.
    pub spread: f64,
    /// Meandering of routes around their planned line.
    pub meander: Meander,
    /// Routes with straightness (end-to-end distance / length) below this are redrawn.
    pub min_straightness: f64,
    /// Routes longer than `1 + max_detour` times the shortest route between their end points
    /// (of any class) are redrawn (no walker circles an obstacle to fit a class).
    pub max_detour: f64,
    /// Poisson arrival rate of walkers, per second.
    pub arrival_rate: f64,
    /// Body radius used by the collision avoidance, metres.
    pub radius: f64,
    /// Walkers per independently simulated session (sessions run in parallel).
    pub chunk_walkers: usize,
}

/// The error of a bad config field.
fn bad(field: &str, value: String) -> Result<(), SyntheticError> {
    Err(SyntheticError::InvalidConfig {
        field: field.to_string(),
        value,
    })
}

/// Finite and positive.
fn pos(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Finite and non-negative.
fn nonneg(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

/// Most walkers one generator run may simulate (a bound on its time and memory).
pub const MAX_WALKERS: usize = 1_000_000;

impl SyntheticConfig {
    /// The same config with another number of walkers.
    pub fn with_walkers(mut self, n_walkers: usize) -> SyntheticConfig {
        self.n_walkers = n_walkers;
        self
    }

    /// Output samples per simulation step ratio `dt / sim_dt`, checked to be a whole number.
    pub(crate) fn steps_per_sample(&self) -> usize {
        (self.dt / self.sim_dt).round() as usize
    }

    /// Check every field; the error names the first bad one and its value.
    pub fn validate(&self) -> Result<(), SyntheticError> {
        if self.n_walkers == 0 || self.n_walkers > MAX_WALKERS {
            return bad("n_walkers", format!("{} (must be 1 ..= {MAX_WALKERS})", self.n_walkers));
        }
        if !pos(self.dt) {
            return bad("dt", self.dt.to_string());
        }
        if !pos(self.sim_dt) || self.sim_dt > self.dt {
            return bad("sim_dt", self.sim_dt.to_string());
        }
        let ratio = self.dt / self.sim_dt;
        if (ratio - ratio.round()).abs() > 1e-9 {
            return bad("dt", format!("{} is not a multiple of sim_dt {}", self.dt, self.sim_dt));
        }
        self.validate_gates()?;
        self.validate_routes()?;
        self.validate_walking()?;
        self.validate_shape()
    }

    /// The gates and the depth range of their points.
    fn validate_gates(&self) -> Result<(), SyntheticError> {
        if self.gates.is_empty() {
            return bad("gates", "empty".into());
        }
        for (i, g) in self.gates.iter().enumerate() {
            if !(g.a.iter().chain(g.b.iter()).all(|v| v.is_finite())) {
                return bad(&format!("gates[{i}]"), format!("{g:?}"));
            }
        }
        let [d0, d1] = self.gate_depth;
        if !(pos(d0) && d1.is_finite() && d1 >= d0) {
            return bad("gate_depth", format!("{:?}", self.gate_depth));
        }
        Ok(())
    }

    /// The route choice: gate indices in range, weights non-negative, its own parameters.
    fn validate_routes(&self) -> Result<(), SyntheticError> {
        let ngates = self.gates.len();
        let check_gate_list = |field: &str, list: &[(usize, f64)]| -> Result<(), SyntheticError> {
            if list.is_empty() || list.iter().all(|&(_, w)| w <= 0.0) {
                return bad(field, "no gate with positive weight".into());
            }
            for &(g, w) in list {
                if g >= ngates || !nonneg(w) {
                    return bad(field, format!("({g}, {w})"));
                }
            }
            Ok(())
        };
        match &self.routes {
            RouteChoice::Logit {
                entries,
                exits,
                temperature,
                slack,
                class_weights,
            } => {
                check_gate_list("routes.entries", entries)?;
                check_gate_list("routes.exits", exits)?;
                if !pos(*temperature) {
                    return bad("routes.temperature", temperature.to_string());
                }
                if !nonneg(*slack) {
                    return bad("routes.slack", slack.to_string());
                }
                if let Some((w, x)) = class_weights.iter().find(|(_, x)| !nonneg(*x)) {
                    return bad("routes.class_weights", format!("{w}: {x}"));
                }
            }
            RouteChoice::Table {
                routes,
                class_weights,
                floor,
                floor_classes,
            } => {
                if routes.is_empty() {
                    return bad("routes.routes", "empty".into());
                }
                for (i, r) in routes.iter().enumerate() {
                    if r.from >= ngates || r.to >= ngates || !nonneg(r.weight) || !r.word.is_reduced() {
                        return bad(&format!("routes.routes[{i}]"), format!("{r:?}"));
                    }
                }
                if !(nonneg(*floor) && *floor * (*floor_classes as f64) < 1.0) {
                    return bad("routes.floor", format!("{floor} for {floor_classes} classes"));
                }
                if let Some((w, x)) = class_weights.iter().find(|(_, x)| !nonneg(*x)) {
                    return bad("routes.class_weights", format!("{w}: {x}"));
                }
            }
        }
        Ok(())
    }

    /// How walkers walk: speed, heading and pace noise, clearances, body radius, arrivals.
    fn validate_walking(&self) -> Result<(), SyntheticError> {
        let s = &self.speed;
        if !(pos(s.mean) && nonneg(s.std) && pos(s.min) && s.max.is_finite() && s.max >= s.min) {
            return bad("speed", format!("{s:?}"));
        }
        for (field, n) in [("heading", self.heading), ("pace", self.pace)] {
            if !(nonneg(n.sigma) && pos(n.tau)) {
                return bad(field, format!("{n:?}"));
            }
        }
        for (field, v) in [
            ("clearance", self.clearance),
            ("wall_clearance", self.wall_clearance),
            ("radius", self.radius),
            ("arrival_rate", self.arrival_rate),
        ] {
            if !pos(v) {
                return bad(field, v.to_string());
            }
        }
        Ok(())
    }

    /// The shape of the routes (spread, meander, straightness, detour) and the session size.
    fn validate_shape(&self) -> Result<(), SyntheticError> {
        if !nonneg(self.spread) {
            return bad("spread", self.spread.to_string());
        }
        let m = &self.meander;
        let [l0, l1] = m.wavelength;
        if !(nonneg(m.amplitude) && nonneg(m.spread) && pos(l0) && l1.is_finite() && l1 >= l0) {
            return bad("meander", format!("{m:?}"));
        }
        if !(nonneg(self.min_straightness) && self.min_straightness < 1.0) {
            return bad("min_straightness", self.min_straightness.to_string());
        }
        if !nonneg(self.max_detour) {
            return bad("max_detour", self.max_detour.to_string());
        }
        if self.chunk_walkers == 0 {
            return bad("chunk_walkers", "0".into());
        }
        Ok(())
    }

    /// CRC-32 ([`crate::cache::frame::checksum`]) of the postcard serialisation of the
    /// config (stable across runs and platforms; names the cache file, whose key holds the
    /// whole serialised config).
    pub fn hash(&self) -> u64 {
        u64::from(crate::cache::frame::checksum(&self.key_bytes()))
    }

    /// The postcard serialisation of the config (part of the cache key).
    pub fn key_bytes(&self) -> Vec<u8> {
        postcard::to_allocvec(self).unwrap_or_default()
    }
}
