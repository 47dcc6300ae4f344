//! Python bindings of qcsmooth-core (`qcsmooth._core`): conversion only, no algorithms.
//!
//! - `convert`: numpy arrays <-> the core's flat slices;
//! - `error`: the exception hierarchy and the mapping from `qcsmooth_core::Error`;
//! - `api`: the `Mesh` class and module functions. Heavy work runs with the GIL released
//!   (`Python::detach`); Ctrl-C is checked between sweeps.

use pyo3::prelude::*;

mod api;
mod convert;
mod error;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    error::register(m)?;
    api::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
