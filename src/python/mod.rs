//! The PyO3 binding: type conversion, GIL release and error mapping only.
//!
//! One file per Python-visible area; this file only declares the `hig_env._core` module.

mod action;
mod arrays;
mod batch_core;
mod belief;
mod convert;
mod data;
mod env;
mod errors;
mod experiment;
mod gain;
mod gmm;
mod model;
mod multi;
mod params;
mod planner;
mod scene;
mod summary;
mod synthetic;
mod tracking_core;

use pyo3::prelude::*;

/// The extension's allocator (feature `mimalloc`, on in the Python build): glibc's malloc lets
/// the free space between the envs' per-episode buffers grow without bound over long runs,
/// mimalloc keeps it flat (docs/RELIABILITY.md, "Soak").
#[cfg(feature = "mimalloc")]
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The compiled core of `hig_env`.
#[pymodule]
mod _core {
    #[pymodule_export]
    use super::action::{action_table, check_action, check_actions, encode_action, nearest_heading};
    #[pymodule_export]
    use super::scene::{format_word, parse_word, PyScene};
    #[pymodule_export]
    use super::synthetic::{generate_synthetic, synthetic_cache_path, synthetic_cache_status, synthetic_config};

    #[pymodule_export]
    use super::belief::PyBelief;
    #[pymodule_export]
    use super::data::{cache_dir, load_dataset, load_implicit_crowds};
    #[pymodule_export]
    use super::experiment::{episode_seed, in_predictive_region, run_episodes};
    #[pymodule_export]
    use super::gain::crossing_probabilities;
    #[pymodule_export]
    use super::gmm::fit_gaussian_mixture;
    #[pymodule_export]
    use super::model::PyHomotopicModel;
    #[pymodule_export]
    use super::params::{check_parameter, parameters_table};
    #[pymodule_export]
    use super::planner::{heatcube_nodes, plan_heatcube};
    #[pymodule_export]
    use super::summary::{format_summary, summarize, summary_columns};

    #[pymodule_export]
    use super::errors::force_internal_error;

    #[pymodule_export]
    use super::batch_core::PyBatchCore;
    #[pymodule_export]
    use super::env::{reference_episode, PyEnvModel};
    #[pymodule_export]
    use super::multi::{PyMultiBatchCore, PyMultiCore};
    #[pymodule_export]
    use super::tracking_core::PyTrackingCore;

    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("GAINS", crate::gain::GainKind::NAMES.to_vec())?;
        m.add("HYBRID_WEIGHT", crate::gain::MetricWeight::DEFAULT.get())?;
        m.add("TRAJECTORY_WEIGHT", crate::gain::kind::TRAJECTORY_WEIGHT)?;
        m.add("TRAJECTORY_COST", crate::gain::kind::TRAJECTORY_COST)?;
        m.add("N_ACTIONS", crate::env::action::N_DISCRETE)?;
        m.add("N_MOVES", crate::env::action::N_MOVES)?;
        Ok(())
    }
}

#[allow(dead_code)]
fn _assert_send_sync() {
    fn is<T: Send + Sync>() {}
    is::<crate::Scene>();
    is::<crate::env::TrackingEnv<crate::belief::Belief>>();
    is::<crate::env::BatchEnv<crate::belief::Belief>>();
    is::<crate::env::multi::MultiBatch<crate::belief::Belief>>();
    is::<crate::belief::Belief>();
    is::<crate::belief::HomotopicModel>();
}
