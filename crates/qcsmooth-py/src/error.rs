//! Exceptions of `qcsmooth._core`, one per kind of bad input, all subclasses of
//! `QcsmoothError` (itself a `ValueError`), each carrying the core's one-line message.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use qcsmooth_core::Error;

create_exception!(_core, QcsmoothError, PyValueError, "Base class of qcsmooth errors.");
create_exception!(_core, EmptyMeshError, QcsmoothError, "The mesh has no vertices or no cells.");
create_exception!(
    _core,
    NonFiniteError,
    QcsmoothError,
    "A coordinate is NaN or infinite, or the coordinates are out of range (too large, or a mesh too small)."
);
create_exception!(_core, IndexRangeError, QcsmoothError, "A cell refers to a missing vertex.");
create_exception!(_core, UnsupportedCellError, QcsmoothError, "Cells that cannot be smoothed.");
create_exception!(_core, NotPlanarError, QcsmoothError, "A surface mesh that is not planar.");
create_exception!(_core, NonManifoldError, QcsmoothError, "Edges or faces shared by more than two cells.");
create_exception!(_core, InvertedElementsError, QcsmoothError, "Inverted elements in the input.");
create_exception!(_core, InvalidOptionError, QcsmoothError, "An invalid option value.");
create_exception!(
    _core,
    StoppedError,
    QcsmoothError,
    "The progress callback asked to stop; coordinates were restored."
);

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("QcsmoothError", py.get_type::<QcsmoothError>())?;
    m.add("EmptyMeshError", py.get_type::<EmptyMeshError>())?;
    m.add("NonFiniteError", py.get_type::<NonFiniteError>())?;
    m.add("IndexRangeError", py.get_type::<IndexRangeError>())?;
    m.add("UnsupportedCellError", py.get_type::<UnsupportedCellError>())?;
    m.add("NotPlanarError", py.get_type::<NotPlanarError>())?;
    m.add("NonManifoldError", py.get_type::<NonManifoldError>())?;
    m.add("InvertedElementsError", py.get_type::<InvertedElementsError>())?;
    m.add("InvalidOptionError", py.get_type::<InvalidOptionError>())?;
    m.add("StoppedError", py.get_type::<StoppedError>())?;
    Ok(())
}

/// Maps a core error to its Python exception.
pub(crate) fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Empty(_) => EmptyMeshError::new_err(msg),
        Error::NonFinite { .. } | Error::CoordinateRange(_) => NonFiniteError::new_err(msg),
        Error::IndexOutOfRange { .. } => IndexRangeError::new_err(msg),
        Error::Unsupported(_) => UnsupportedCellError::new_err(msg),
        Error::NotPlanar(_) => NotPlanarError::new_err(msg),
        Error::NonManifold(_) => NonManifoldError::new_err(msg),
        Error::Inverted(_) => InvertedElementsError::new_err(msg),
        Error::InvalidOption(_) => InvalidOptionError::new_err(msg),
        Error::Collective(_) => QcsmoothError::new_err(msg),
        // Ctrl-C arrives as the KeyboardInterrupt raised by check_signals (kept by the caller);
        // an Interrupted without it means the progress callback returned False.
        Error::Interrupted => {
            StoppedError::new_err("stopped by the progress callback; the mesh is unchanged")
        }
    }
}
