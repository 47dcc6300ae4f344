//! Python bindings of qcsmooth-core: conversion only, no algorithms.
use pyo3::prelude::*;

#[pymodule]
fn _core(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
