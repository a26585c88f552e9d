//! Python bindings of cmps: a thin pyo3 layer over `cmps-core` that converts types, maps errors
//! to a small exception tree and releases the GIL while the solver runs. No numerics live here.
//!
//! The native module is `cmps._cmps`; the `cmps` Python package (`python/cmps/`) re-exports it
//! and ships the type stubs.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;

mod case;
mod convert;
mod simulation;

pyo3::create_exception!(
    cmps,
    CmpsError,
    PyException,
    "Base class of every error raised by cmps."
);
pyo3::create_exception!(
    cmps,
    CaseError,
    CmpsError,
    "Bad input: a case that cannot be read or has an invalid value, a bad override, or an array \
     set from Python that the simulation rejects. `key` is the key path at fault (e.g. \
     'particles.spacing'), or None when the message names the line instead."
);
pyo3::create_exception!(
    cmps,
    SolverError,
    CmpsError,
    "A run that failed: the pressure solve did not converge, a value became non-finite, the \
     time step fell below time.dt_min, the run diverged (a bound of `[divergence]`), or no fluid is left. `step` and `time` say when."
);
pyo3::create_exception!(
    cmps,
    OutputError,
    CmpsError,
    "Writing or reading an output file failed (the message names the file)."
);

/// The Python exception of a `cmps-core` error: [`CaseError`] for the input's faults (with
/// `key`), [`OutputError`] for files, [`SolverError`] for the run's (with `step` and `time`).
pub(crate) fn to_py_err(py: Python<'_>, err: cmps_core::Error) -> PyErr {
    use cmps_core::Error;
    let message = err.to_string();
    // Setting an attribute on a fresh exception instance does not fail in practice; if it did,
    // the exception would still carry its message, so the result is ignored.
    let with = |e: PyErr, set: &dyn Fn(&Bound<'_, pyo3::exceptions::PyBaseException>) -> PyResult<()>| {
        let _ = set(e.value(py));
        e
    };
    match err {
        Error::Case { key, .. } => with(CaseError::new_err(message), &|v| v.setattr("key", key.as_str())),
        Error::Parse { .. } => with(CaseError::new_err(message), &|v| v.setattr("key", py.None())),
        Error::Output(_) | Error::Io { .. } => OutputError::new_err(message),
        Error::NonFinite { step, time, .. }
        | Error::PpeNotConverged { step, time, .. }
        | Error::TimeStepTooSmall { step, time, .. }
        | Error::Diverged { step, time, .. }
        | Error::NoFluidLeft { step, time } => with(SolverError::new_err(message), &|v| {
            v.setattr("step", step)?;
            v.setattr("time", time)
        }),
        // Variants added to the core later fall back on its own split.
        #[allow(unreachable_patterns)]
        other if other.is_input_error() => with(CaseError::new_err(message), &|v| v.setattr("key", py.None())),
        #[allow(unreachable_patterns)]
        _ => SolverError::new_err(message),
    }
}

/// A [`CaseError`] about `key` raised by the binding itself (argument conversion).
pub(crate) fn case_error(py: Python<'_>, key: &str, message: impl std::fmt::Display) -> PyErr {
    to_py_err(py, cmps_core::Error::Case { key: key.to_string(), message: message.to_string() })
}

/// A [`CaseError`] without a key path (the message says what is wrong, like a parse error's).
pub(crate) fn input_error(py: Python<'_>, message: impl std::fmt::Display) -> PyErr {
    to_py_err(py, cmps_core::Error::Parse { message: message.to_string() })
}

/// Runs core code, turning a panic (a bug in cmps) into a [`CmpsError`] rather than pyo3's
/// `PanicException`, which derives from `BaseException` and would escape `except Exception`.
pub(crate) fn guarded<T>(f: impl FnOnce() -> T) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        CmpsError::new_err(format!("internal error in cmps (please report it): {what}"))
    })
}

/// MPS and CMPS (Khayyer & Gotoh 2008) incompressible free-surface particle flow: the native
/// part of the `cmps` package. Import `cmps`, not this module.
#[pymodule(name = "_cmps")]
fn cmps_native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("CmpsError", py.get_type::<CmpsError>())?;
    m.add("CaseError", py.get_type::<CaseError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    use cmps_core::model::particles::Kind;
    m.add("KIND_FLUID", Kind::Fluid.code())?;
    m.add("KIND_WALL", Kind::Wall.code())?;
    m.add("KIND_DUMMY", Kind::Dummy.code())?;
    m.add_class::<case::PyCase>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_class::<simulation::StepReport>()?;
    Ok(())
}
