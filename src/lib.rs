//! # hig-env
//!
//! Homotopic information gain for sparse active target tracking, as a library.
//!
//! The modules by layer, each using only modules of lower layers (docs/DESIGN.md section 2.1,
//! the same numbers; `tests/python/test_layers.py` checks the rule):
//!
//! 0. [`rng`]: stateless per-(seed, time, stream) generators. [`scene`]: the domain, its
//!    obstacles, one upward ray per obstacle, the sensing grid. [`cache`]: the on-disk cache
//!    (folder, checked entries, atomic writes). [`memory`]: size arguments checked against the
//!    available memory.
//! 1. [`homotopy`]: h-signature words of polylines (crossings of the rays), free-group
//!    reduction and prefix compatibility.
//! 2. [`data`]: trajectories and labelled datasets (loaders, cleaning, splits, synthetic data).
//! 3. [`belief`]: the VOMP class prior, the homotopic Gaussian mixture, the sensor model and
//!    simulated measurements, the online posterior and the ground-truth mixture.
//! 4. [`gain`]: homotopic and metric information gain and the heatcube; [`eval`]: DE/ADE,
//!    weight KLD and variational divergence.
//! 5. [`planner`]: OPTW nodes from a heatcube, MCTS (tuned and the paper's) and the exact
//!    longest-path planner, straight-line travel.
//! 6. [`experiment`]: the paper's tracking protocol on test trajectories, batches and the
//!    episode summary.
//! 7. [`mod@env`]: the tracking environment (single, batched and multi-robot) and its
//!    reference policy, which runs the experiment's protocol.
//! 8. [`params`]: the table of every user-facing parameter (name, type, default, check, doc),
//!    its defaults read from the configurations above.
//! 9. `python` (feature `python`): the PyO3 binding.
//!
//! The PyO3 binding (`python`, feature `python`) only converts types, releases the GIL and
//! maps errors.
//!
//! Every public function validates its input and returns a `Result`; nothing here panics on
//! user data.

pub mod belief;
pub mod cache;
pub mod data;
pub mod env;
pub mod eval;
pub mod experiment;
pub mod gain;
pub mod homotopy;
pub mod memory;
pub mod params;
pub mod planner;
pub mod rng;
pub mod scene;

#[cfg(feature = "python")]
mod python;

pub use homotopy::Word;
pub use scene::{Point, Scene, SceneError};
