//! Rust errors as Python exceptions, messages unchanged.

use pyo3::PyErr;
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};

/// A value out of range, a bad configuration field, a bad map.
pub fn value(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// An argument of the wrong type (an array's dtype).
pub fn type_err(e: impl std::fmt::Display) -> PyErr {
    PyTypeError::new_err(e.to_string())
}

/// A file that cannot be read or written.
pub fn os(e: impl std::fmt::Display) -> PyErr {
    PyOSError::new_err(e.to_string())
}

/// A training-crate error: files as `OSError`, the rest as `ValueError`.
pub fn train(e: tacl_train::TrainError) -> PyErr {
    match e {
        tacl_train::TrainError::Io { .. } => os(e),
        tacl_train::TrainError::Terrain(e) => terrain(e),
        e => value(e),
    }
}

/// A terrain error: files as `OSError`, the rest as `ValueError`.
pub fn terrain(e: tacl_terrain::TerrainError) -> PyErr {
    match e {
        tacl_terrain::TerrainError::Io { .. } => os(e),
        e => value(e),
    }
}

/// Runs `f` with the GIL released. libtorch's autograd refuses to run under
/// the GIL once `torch` is imported (its Python engine checks), and a long
/// step or update should not block the user's other Python threads.
///
/// `f` runs on this thread; what it touches is Rust state of an object that
/// PyO3 keeps borrowed (and, for `unsendable` classes, on this thread) for
/// the whole call, so no other thread reaches it meanwhile.
pub fn without_gil<T, F: FnOnce() -> T>(py: pyo3::Python<'_>, f: F) -> T {
    struct OnThisThread<F>(F);
    // SAFETY: the closure and its result never leave this thread (`detach`
    // runs it here); the wrapper only lifts the `Send` bound that guards against holding
    // Python references without the GIL, and the closures given here hold
    // none.
    unsafe impl<F> Send for OnThisThread<F> {}
    let job = OnThisThread(f);
    py.detach(move || {
        let job = job;
        OnThisThread((job.0)())
    })
    .0
}
