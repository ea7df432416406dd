//! # hig-env
//!
//! Homotopic information gain for sparse active target tracking, as a library.
//!
//! The pipeline, one module per stage:
//!
//! 1. [`scene`]: the domain, its obstacles and one upward ray per obstacle.
//! 2. [`homotopy`]: h-signature words of polylines (crossings of the rays), free-group
//!    reduction and prefix compatibility.
//! 3. [`planner`]: OPTW nodes from a heatcube, MCTS and the exact longest-path planner.
//! 3. [`data`]: trajectories and labelled datasets.
//! 4. [`belief`]: the VOMP class prior, the homotopic Gaussian mixture, the sensor model and
//!    the online posterior.
//! 5. [`experiment`]: the paper's tracking experiment on test trajectories, with its metrics.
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
pub mod planner;
pub mod rng;
pub mod scene;

#[cfg(feature = "python")]
mod python;

pub use homotopy::Word;
pub use scene::{Point, Scene, SceneError};
