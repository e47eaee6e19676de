//! `slicc._core`: the Rust half of the `slicc` Python package. The Python half
//! (`python/slicc/`) wraps it in the PettingZoo API, numpy conveniences and the Ray sweep.
//!
//! - [`env::TransportEnv`]: the cooperative-transport task (kinematic or physics simulator),
//!   stepped from Python with one joint action at a time;
//! - [`policy::Policy`]: a trained run's greedy policy and its Stackelberg decisions;
//! - [`task`]: a Python (PettingZoo) environment as a task the Rust trainer drives;
//! - [`runs`]: training a run (of the transport task or a Python environment), running one index of a sweep, and a sweep's report, with the
//!   GIL released while Rust works.

mod env;
mod policy;
mod runs;
mod task;

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    slicc,
    ConfigError,
    PyValueError,
    "A config file, a `--set`-style override or an argument that slicc refuses; the message names the field and the allowed range."
);
create_exception!(
    slicc,
    SliccError,
    PyRuntimeError,
    "A run that could not be created, loaded, trained or written; the message names the file."
);

/// A Rust error as the Python exception a user catches.
pub(crate) fn config_error(e: impl std::fmt::Display) -> PyErr {
    ConfigError::new_err(e.to_string())
}

/// A Rust error as [`SliccError`].
pub(crate) fn slicc_error(e: impl std::fmt::Display) -> PyErr {
    SliccError::new_err(e.to_string())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // A bad SLICC_KERNELS is refused at import, as the CLI refuses it at start.
    slicc::nn::kernel_path::select_from_env().map_err(config_error)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("SliccError", m.py().get_type::<SliccError>())?;
    m.add_class::<env::TransportEnv>()?;
    m.add_class::<policy::Policy>()?;
    m.add_function(wrap_pyfunction!(env::native_random_steps, m)?)?;
    m.add_function(wrap_pyfunction!(runs::train, m)?)?;
    m.add_function(wrap_pyfunction!(runs::train_env, m)?)?;
    m.add_function(wrap_pyfunction!(runs::evaluate_env, m)?)?;
    m.add_function(wrap_pyfunction!(runs::learners, m)?)?;
    m.add_function(wrap_pyfunction!(task::task_random_steps, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep_runs, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(runs::run_complete, m)?)?;
    m.add_function(wrap_pyfunction!(runs::write_report, m)?)?;
    m.add_function(wrap_pyfunction!(runs::resolve_config, m)?)?;
    Ok(())
}
