//! Synthetic pedestrians for every built-in scene: the default data when no real data is
//! configured.
//!
//! [`generate`] simulates `n_walkers` pedestrians of a scene in independent sessions of
//! [`SyntheticConfig::chunk_walkers`] walkers (run in parallel; session `c` draws from
//! `ChaCha8Rng::seed_from_u64(seed)` on stream `c`, so the output depends only on the config
//! and the seed). In a session, walkers arrive as a Poisson process, each with
//!
//! * an entry point and an exit point on the scene's gates (boundary stretches), a little inside
//!   the domain;
//! * a homotopy class and a route of that class: the shortest path of the class in a
//!   visibility graph around the obstacles inflated by a clearance (module `nav`), chosen by a
//!   calibrated route table or a logit route-choice model ([`RouteChoice`]), then varied per
//!   walker (corners passed wider, long legs bent);
//! * a preferred speed from a truncated normal distribution;
//!
//! and the session is a crowd simulation (route following with Ornstein-Uhlenbeck heading and
//! pace noise, ORCA avoidance between simultaneous walkers; module `walk`). Positions are
//! sampled every `dt` seconds. Track ids read `<scene>-s<seed>-c<session>-w<walker>`; times
//! are seconds on the session's clock (walkers of one session share it), and tracks come in
//! order of session, then of arrival. Every output track is checked: all samples inside the domain
//! and outside every obstacle (`Scene::obstacle_at`), first and last sample within 2 m of the
//! boundary; a track that fails is dropped and counted in [`GenerationStats`].
//!
//! [`cache`] keeps generated datasets on disk.

pub mod cache;
mod calibration;
mod config;
mod geom;
mod nav;
mod routes;
mod walk;

use std::sync::atomic::{AtomicUsize, Ordering};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

pub use cache::{cache_dir, cache_path, generate_cached, generate_cached_in, CacheStatus};
pub use config::{Gate, Meander, OuNoise, Route, RouteChoice, SpeedModel, SyntheticConfig, GENERATOR_VERSION};
pub use routes::table_shares;

use super::Track;
use crate::scene::Scene;

/// Errors of the synthetic generator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SyntheticError {
    /// No generator config exists for this scene name.
    #[error("no synthetic generator for scene {name:?}; scenes with one: {known}")]
    UnknownScene {
        /// The name asked for.
        name: String,
        /// Names with a config, comma separated.
        known: String,
    },
    /// A config field has a bad value.
    #[error("invalid synthetic config: {field} = {value}")]
    InvalidConfig {
        /// The field, e.g. `speed` or `routes.routes[3]`.
        field: String,
        /// Its value, or what is wrong with it.
        value: String,
    },
    /// The config was made for another scene.
    #[error("the synthetic config is for scene {config:?}, not {scene:?}")]
    SceneMismatch {
        /// Scene named in the config.
        config: String,
        /// Scene given.
        scene: String,
    },
    /// Not a single walker could be routed.
    #[error("no walker could be routed in scene {scene:?}: {reason}")]
    NoRoutes {
        /// Scene name.
        scene: String,
        /// What failed.
        reason: String,
    },
}

/// Counts of one generation run.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct GenerationStats {
    /// Walkers asked for.
    pub walkers: usize,
    /// Walkers for which no route could be drawn (no free gate point, no route of the class).
    pub unrouted: usize,
    /// Walkers dropped for taking too long (stuck in a jam).
    pub stuck: usize,
    /// Tracks dropped by the final check (a sample outside the domain or inside an obstacle,
    /// or an end too far from the boundary).
    pub rejected: usize,
    /// Tracks returned.
    pub tracks: usize,
}

/// Generate the synthetic tracks of `scene` (see the module documentation).
pub fn generate(scene: &Scene, cfg: &SyntheticConfig, seed: u64) -> Result<Vec<Track>, SyntheticError> {
    generate_with_progress(scene, cfg, seed, &|_, _| {}).map(|(t, _)| t)
}

/// [`generate`], calling `progress(done, total)` after each finished session (from worker
/// threads, in any order), and returning the run's counts too.
pub fn generate_with_progress(
    scene: &Scene,
    cfg: &SyntheticConfig,
    seed: u64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<(Vec<Track>, GenerationStats), SyntheticError> {
    cfg.validate()?;
    if cfg.scene != scene.name {
        return Err(SyntheticError::SceneMismatch {
            config: cfg.scene.clone(),
            scene: scene.name.clone(),
        });
    }
    let nav = nav::Nav::new(scene, cfg.clearance, cfg.wall_clearance);
    let router = routes::Router::new(&nav, cfg)?;
    let n_chunks = cfg.n_walkers.div_ceil(cfg.chunk_walkers);
    let done = AtomicUsize::new(0);
    let sessions: Vec<(Vec<Track>, GenerationStats)> = (0..n_chunks)
        .into_par_iter()
        .map(|c| {
            let n = cfg.chunk_walkers.min(cfg.n_walkers - c * cfg.chunk_walkers);
            let out = session(scene, cfg, &nav, &router, seed, c, n);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, n_chunks);
            out
        })
        .collect();
    let mut tracks = Vec::new();
    let mut stats = GenerationStats {
        walkers: cfg.n_walkers,
        ..Default::default()
    };
    for (t, s) in sessions {
        tracks.extend(t);
        stats.unrouted += s.unrouted;
        stats.stuck += s.stuck;
        stats.rejected += s.rejected;
    }
    stats.tracks = tracks.len();
    if tracks.is_empty() {
        return Err(SyntheticError::NoRoutes {
            scene: scene.name.clone(),
            reason: format!(
                "{} walkers: {} without a route, {} stuck, {} failed the checks",
                stats.walkers, stats.unrouted, stats.stuck, stats.rejected
            ),
        });
    }
    Ok((tracks, stats))
}

/// One session: draw `n` walkers, simulate them, check and label the tracks.
fn session(
    scene: &Scene,
    cfg: &SyntheticConfig,
    nav: &nav::Nav,
    router: &routes::Router,
    seed: u64,
    chunk: usize,
    n: usize,
) -> (Vec<Track>, GenerationStats) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(chunk as u64);
    let mut stats = GenerationStats {
        walkers: n,
        ..Default::default()
    };
    let mut spawns = Vec::with_capacity(n);
    let mut t = 0.0;
    for _ in 0..n {
        // Exponential inter-arrival times: -ln(1 - u) / rate.
        let u: f64 = rng.random();
        t += -(1.0 - u).ln() / cfg.arrival_rate;
        let v0 = draw_speed(cfg, &mut rng);
        match router.draw(&mut rng) {
            Ok((plan, _)) => spawns.push(walk::Spawn {
                time: t,
                route: plan.points,
                v0,
            }),
            Err(_) => stats.unrouted += 1,
        }
    }
    let outcome = walk::simulate(nav, cfg, &spawns, &mut rng);
    stats.stuck = outcome.stuck;
    let mut tracks: Vec<(usize, Track)> = Vec::new();
    for (idx, times, points) in outcome.tracks {
        let track = Track {
            id: format!("{}-s{}-c{:04}-w{:04}", scene.name, seed, chunk, idx),
            times,
            points,
            read: Default::default(),
        };
        match check_track(scene, &track) {
            Ok(()) => tracks.push((idx, track)),
            Err(_) => stats.rejected += 1,
        }
    }
    // Output in spawn order, independent of arrival order.
    tracks.sort_by_key(|(i, _)| *i);
    (tracks.into_iter().map(|(_, t)| t).collect(), stats)
}

/// Preferred speed: normal `(mean, std)` truncated to `[min, max]` by rejection (falls back to
/// the clamped mean after 100 tries).
fn draw_speed(cfg: &SyntheticConfig, rng: &mut ChaCha8Rng) -> f64 {
    let s = &cfg.speed;
    for _ in 0..100 {
        let z: f64 = StandardNormal.sample(rng);
        let v = s.mean + s.std * z;
        if (s.min..=s.max).contains(&v) {
            return v;
        }
    }
    s.mean.clamp(s.min, s.max)
}

/// The check every generated track passes: at least two samples, increasing times, every
/// sample inside the domain and outside every obstacle, first and last sample strictly within
/// 2 m of the boundary. The error says which sample failed and why.
pub fn check_track(scene: &Scene, track: &Track) -> Result<(), String> {
    let pts = &track.points;
    if pts.len() < 2 || track.times.len() != pts.len() {
        return Err(format!("{} points, {} times", pts.len(), track.times.len()));
    }
    if let Some(i) = (1..track.times.len()).find(|&i| track.times[i] <= track.times[i - 1]) {
        return Err(format!("time {i} does not increase"));
    }
    for (i, &p) in pts.iter().enumerate() {
        if let Some(k) = scene.obstacle_at(p) {
            return Err(format!("sample {i} {p:?} is inside obstacle {k}"));
        }
        if !scene.in_domain(p) {
            return Err(format!("sample {i} {p:?} is outside the domain"));
        }
    }
    for (what, p) in [("first", pts[0]), ("last", pts[pts.len() - 1])] {
        let d = scene.distance_to_boundary(p);
        if d >= 2.0 {
            return Err(format!("{what} sample {p:?} is {d:.2} m from the boundary"));
        }
    }
    Ok(())
}
