//! The PyO3 binding: type conversion, GIL release and error mapping only.
//!
//! One file per Python-visible area; this file only declares the `hig_env._core` module.

mod convert;
mod errors;
mod scene;
mod synthetic;

use pyo3::prelude::*;

/// The compiled core of `hig_env`.
#[pymodule]
mod _core {
    #[pymodule_export]
    use super::scene::{format_word, parse_word, PyScene};
    #[pymodule_export]
    use super::synthetic::{generate_synthetic, synthetic_cache_path, synthetic_cache_status, synthetic_config};

    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        Ok(())
    }
}

#[allow(dead_code)]
fn _assert_send_sync() {
    fn is<T: Send + Sync>() {}
    is::<crate::Scene>();
}
