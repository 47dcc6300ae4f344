//! numpy <-> core conversions. Inputs are read through read-only array views (no copy when
//! the array is already C-contiguous float64 / int64); outputs are new numpy arrays.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::error::InvalidOptionError;

/// Copies an (n, k) float64 array into a flat row-major Vec.
pub(crate) fn points_flat(a: &PyReadonlyArray2<'_, f64>) -> PyResult<(Vec<f64>, usize)> {
    let shape = a.shape();
    let k = shape[1];
    let max = qcsmooth_core::mesh::MAX_MESH_DIM;
    if !(2..=max).contains(&k) {
        return Err(InvalidOptionError::new_err(format!(
            "points must have 2 to {max} columns, got shape ({}, {k})",
            shape[0]
        )));
    }
    let flat = match a.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    };
    Ok((flat, k))
}

/// Reads an (m, k) integer connectivity array as a flat i64 Vec (any integer dtype).
pub(crate) fn conn_flat(obj: &Bound<'_, PyAny>, k: usize, kind: &str) -> PyResult<Vec<i64>> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("ascontiguousarray", (obj,))?;
    let dtype_kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if dtype_kind != "i" && dtype_kind != "u" {
        return Err(InvalidOptionError::new_err(format!(
            "{kind} connectivity must be an integer array, got dtype kind '{dtype_kind}'"
        )));
    }
    let arr = arr.call_method1("astype", ("int64",))?;
    let arr = if arr.getattr("ndim")?.extract::<usize>()? == 1 && arr.len()? == 0 {
        arr.call_method1("reshape", ((0usize, k),))?
    } else {
        arr
    };
    let a: PyReadonlyArray2<'_, i64> = arr.extract().map_err(|_| {
        InvalidOptionError::new_err(format!("{kind} connectivity must be a 2-dimensional (m, {k}) array"))
    })?;
    if a.shape()[1] != k {
        return Err(InvalidOptionError::new_err(format!(
            "{kind} connectivity must have {k} columns, got {}",
            a.shape()[1]
        )));
    }
    Ok(a.as_slice().map(|s| s.to_vec()).unwrap_or_else(|_| a.as_array().iter().copied().collect()))
}

/// Reads an optional boolean mask of length n.
pub(crate) fn bool_mask(a: Option<PyReadonlyArray1<'_, bool>>, n: usize) -> PyResult<Vec<usize>> {
    let Some(a) = a else { return Ok(Vec::new()) };
    if a.len() != n {
        return Err(InvalidOptionError::new_err(format!(
            "fixed mask has length {}, the mesh has {n} vertices",
            a.len()
        )));
    }
    Ok(a.as_array().iter().enumerate().filter(|(_, &f)| f).map(|(i, _)| i).collect())
}

/// A flat row-major Vec as an (n, k) float64 array.
pub(crate) fn to_points<'py>(py: Python<'py>, flat: &[f64], k: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = flat.len() / k;
    let a = PyArray1::from_slice(py, flat);
    a.reshape([n, k])
}
