//! The Python module `tacl._tacl`, re-exported by python/tacl/: height maps,
//! the map generators and traversability, `E_hard` and the RandST sampler,
//! segment descriptors, the TACL curriculum with its loop's verbs, the
//! known-answer capability model, the vectorised Go2 environment, and the
//! teacher's and the depth student's policies with their ONNX export.
//!
//! Every error of the Rust crates becomes a Python exception with the same
//! message: bad values `ValueError`, wrong array types `TypeError`, files
//! `OSError`.

use pyo3::prelude::*;

mod arrays;
mod config;
mod curriculum;
mod env;
mod errors;
mod policy;
mod student;
mod terrain;

/// Seeds libtorch's global generator (the CVAE's initialisation and noise).
/// With `torch` imported this is the generator `torch.manual_seed` sets: one
/// libtorch serves both.
#[pyfunction]
fn manual_seed(seed: u64) {
    tch::manual_seed((seed & i64::MAX as u64) as i64);
}

/// Sets libtorch's intra-op threads (the curriculum's refit).
#[pyfunction]
fn set_num_threads(threads: usize) -> PyResult<()> {
    if !(1..=1024).contains(&threads) {
        return Err(errors::value(format!(
            "threads: {threads} is outside [1, 1024]"
        )));
    }
    tch::set_num_threads(threads as i32);
    Ok(())
}

/// The version of the torch wheel whose libtorch this module was built
/// against (`torch.__version__` must match it).
#[pyfunction]
fn libtorch_version() -> String {
    tacl_learn::LIBTORCH_VERSION.to_string()
}

#[pymodule]
fn _tacl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(manual_seed, m)?)?;
    m.add_function(wrap_pyfunction!(set_num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(libtorch_version, m)?)?;
    m.add_function(wrap_pyfunction!(config::default_config, m)?)?;
    terrain::register(m)?;
    curriculum::register(m)?;
    env::register(m)?;
    policy::register(m)?;
    student::register(m)?;
    Ok(())
}
