//! `ftw._ftw`, the compiled half of the `ftw` Python package (PyO3): the
//! estimator, the embedded designer and the farm client of the Rust crates,
//! with Python types at the edges and nothing re-implemented.
//!
//! - [`robot`]: `ftw.Robot`, a robot file / dict / DH table loaded by
//!   `ftw-spec` exactly as `ftw evaluate` loads it; its table's own forward
//!   kinematics.
//! - [`evaluate`]: `ftw.evaluate`, the sizes of `ftw evaluate --json` bit for
//!   bit, with the task points and plottable grids as numpy arrays
//!   ([`grids`]).
//! - [`design`]: `ftw.design`, the embedded designer with the same seeder,
//!   evaluator and renderer as `ftw design` (byte-identical result.json).
//! - [`client`]: `ftw.Client`, ftw-farm's client behind blocking calls.
//! - [`errors`]: `ftw.SpecError` (field path and the CLI's message) and
//!   `ftw.FarmError` (gRPC status name).
//!
//! The key decision: every long call runs off the calling thread with the
//! GIL released, and the calling thread wakes every 50 ms to run Python
//! callbacks and check for Ctrl-C ([`interrupt`]); a stop flag reaches the
//! estimator's per-point loop, so an interrupt lands within a second even
//! inside a 6D evaluation.

mod client;
mod design;
mod errors;
mod evaluate;
mod grids;
mod interrupt;
mod progress;
mod robot;

use pyo3::prelude::*;

/// The compiled module; `ftw/__init__.py` re-exports it.
#[pymodule]
fn _ftw(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SpecError", py.get_type::<errors::SpecError>())?;
    m.add("FarmError", py.get_type::<errors::FarmError>())?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<evaluate::Estimate>()?;
    m.add_class::<evaluate::WorkspaceGrid>()?;
    m.add_class::<evaluate::Points>()?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate, m)?)?;
    m.add_class::<design::Design>()?;
    m.add_function(wrap_pyfunction!(design::design, m)?)?;
    m.add_function(wrap_pyfunction!(design::load_job, m)?)?;
    m.add_class::<client::Client>()?;
    m.add_class::<client::Watch>()?;
    Ok(())
}
