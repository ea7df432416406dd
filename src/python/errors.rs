//! Map core errors to the named exceptions of `hig_env.errors`, and keep panics out of Python.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// Build an instance of the exception class `name` from `hig_env.errors`.
pub(crate) fn named(py: Python<'_>, name: &str, msg: String) -> PyErr {
    match py.import("hig_env.errors").and_then(|m| m.getattr(name)) {
        Ok(cls) => match cls.call1((msg.clone(),)) {
            Ok(inst) => PyErr::from_value(inst),
            Err(e) => e,
        },
        Err(_) => PyRuntimeError::new_err(msg),
    }
}

/// Conversion of a core error into the Python exception that names its kind.
pub(crate) trait ToPyErr {
    /// The `hig_env.errors` class name for this error.
    fn class(&self) -> &'static str;
}

impl ToPyErr for crate::SceneError {
    fn class(&self) -> &'static str {
        match self {
            crate::SceneError::UnknownScene { .. } => "UnknownSceneError",
            _ => "InvalidArgumentError",
        }
    }
}

impl ToPyErr for crate::homotopy::WordParseError {
    fn class(&self) -> &'static str {
        "InvalidArgumentError"
    }
}

impl ToPyErr for crate::data::DataError {
    fn class(&self) -> &'static str {
        use crate::data::DataError as E;
        match self {
            E::NotFound { .. } | E::NoData { .. } => "DataNotFoundError",
            E::Io { .. } => "FileAccessError",
            E::InvalidConfig { .. } | E::NoClasses { .. } | E::Synthetic { .. } => "InvalidArgumentError",
            _ => "DataFormatError",
        }
    }
}

impl ToPyErr for crate::belief::ModelError {
    fn class(&self) -> &'static str {
        use crate::belief::ModelError as E;
        match self {
            E::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => "DataNotFoundError",
            E::Io { .. } => "FileAccessError",
            E::Scene(e) => e.class(),
            e if e.is_file_format() => "ModelFileError",
            _ => "InvalidArgumentError",
        }
    }
}

impl ToPyErr for crate::env::EnvError {
    fn class(&self) -> &'static str {
        use crate::env::EnvError as E;
        match self {
            E::InvalidAction { .. } => "InvalidActionError",
            E::NotReset | E::EpisodeOver { .. } => "ResetNeededError",
            E::Belief { .. } => "InternalError",
            _ => "InvalidArgumentError",
        }
    }
}

impl ToPyErr for crate::gain::GainError {
    fn class(&self) -> &'static str {
        "InvalidArgumentError"
    }
}

impl ToPyErr for crate::planner::PlannerError {
    fn class(&self) -> &'static str {
        "InvalidArgumentError"
    }
}

impl ToPyErr for crate::belief::BeliefError {
    fn class(&self) -> &'static str {
        "InvalidArgumentError"
    }
}

impl ToPyErr for crate::experiment::ExperimentError {
    fn class(&self) -> &'static str {
        match self {
            crate::experiment::ExperimentError::Model(e) => e.class(),
            _ => "InvalidArgumentError",
        }
    }
}

impl ToPyErr for crate::data::synthetic::SyntheticError {
    fn class(&self) -> &'static str {
        use crate::data::synthetic::SyntheticError as E;
        match self {
            E::UnknownScene { .. } => "UnknownSceneError",
            E::NoRoutes { .. } => "InternalError",
            _ => "InvalidArgumentError",
        }
    }
}

impl ToPyErr for crate::cache::CacheError {
    fn class(&self) -> &'static str {
        "InvalidArgumentError"
    }
}

/// The environment variable listing the CacheWarnings already issued in this run (CRC-32s of
/// their messages, comma separated): worker processes inherit it, so a cause that every worker
/// meets again is warned about once.
const WARNED_ENV: &str = "HIG_ENV_CACHE_WARNED";

/// Issue one `hig_env.errors.CacheWarning` per warning of a cache lookup (each names the file
/// or folder), each message once per run: not again in this process nor in the processes it
/// starts after it ([`WARNED_ENV`]).
pub(crate) fn warn_cache(py: Python<'_>, outcome: &crate::cache::Outcome) -> PyResult<()> {
    if outcome.warnings.is_empty() {
        return Ok(());
    }
    let cls = py.import("hig_env.errors")?.getattr("CacheWarning")?;
    let environ = py.import("os")?.getattr("environ")?;
    for w in &outcome.warnings {
        let key = format!("{:08x}", crc32fast::hash(w.as_bytes()));
        let seen: String = environ.call_method1("get", (WARNED_ENV, ""))?.extract()?;
        if seen.split(',').any(|k| k == key) {
            continue;
        }
        let all = if seen.is_empty() { key } else { format!("{seen},{key}") };
        environ.set_item(WARNED_ENV, all)?;
        let msg = std::ffi::CString::new(w.replace('\0', " ")).unwrap_or_default();
        PyErr::warn(py, &cls, &msg, 2)?;
    }
    Ok(())
}

/// Convert any core error to its named Python exception.
pub(crate) fn to_py_err<E: ToPyErr + std::fmt::Display>(e: E) -> PyErr {
    Python::attach(|py| named(py, e.class(), e.to_string()))
}

/// Run `f`, turning a panic into `hig_env.errors.InternalError` instead of letting it unwind
/// into Python.
pub(crate) fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(Python::attach(|py| {
                named(py, "InternalError", format!("internal error in hig_env core: {msg}"))
            }))
        }
    }
}

/// Self-test of the panic guard: panics inside a guarded call, so Python sees
/// `hig_env.errors.InternalError` (never `PanicException`). Exposed as
/// `hig_env._core._force_internal_error` for the test suite only.
#[pyfunction]
#[pyo3(name = "_force_internal_error")]
pub fn force_internal_error(py: Python<'_>) -> PyResult<()> {
    guard(|| py.detach(|| -> PyResult<()> { panic!("forced internal error (self-test of the panic guard)") }))
}
