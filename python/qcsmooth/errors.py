"""Exceptions and warnings of qcsmooth.

Every error carries a one-line message. :class:`QcsmoothError` (a ``ValueError``) is the base of
all of them; the mesh and option errors come from the compiled core, the file errors are raised
by :mod:`qcsmooth.io`.
"""

from __future__ import annotations

from ._core import (
    EmptyMeshError,
    IndexRangeError,
    InvalidOptionError,
    InvertedElementsError,
    NonFiniteError,
    NonManifoldError,
    NotPlanarError,
    QcsmoothError,
    StoppedError,
    UnsupportedCellError,
)


class MeshFileError(QcsmoothError):
    """A mesh file is missing, unreadable, of an unknown format, or cannot be written."""


class UnknownFormatError(MeshFileError):
    """A file name's extension names no format meshio reads or writes."""


class QcsmoothWarning(UserWarning):
    """Problems that do not stop a run (duplicate or degenerate cells, format limitations)."""


__all__ = [
    "QcsmoothError",
    "EmptyMeshError",
    "NonFiniteError",
    "IndexRangeError",
    "UnsupportedCellError",
    "NotPlanarError",
    "NonManifoldError",
    "InvertedElementsError",
    "InvalidOptionError",
    "StoppedError",
    "MeshFileError",
    "UnknownFormatError",
    "QcsmoothWarning",
]
