"""qcsmooth: mesh smoothing by optimal point placement.

Moves the free vertices of a triangle, quad or tetrahedral mesh so that the worst element of
each vertex's star gets as good as possible -- the global optimum of a quasi-convex program
(Amenta, Bern & Eppstein, "Optimal point placement for mesh smoothing", J. Algorithms 1999) --
or, more cheaply, by (smart) Laplacian smoothing. The domain never changes (boundary vertices
only slide within flat sides, facets and straight feature edges; ``boundary="fixed"`` holds
them) and no element is ever inverted.

>>> import numpy as np, qcsmooth
>>> pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.8, 0.7]], float)
>>> tri = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
>>> new, report = qcsmooth.smooth(pts, tri, method="smart-laplace")
>>> q = qcsmooth.quality(new, tri)
>>> q.stats["min-angle"].min  # doctest: +SKIP

Main entry points: :func:`smooth`, :func:`quality`, :func:`smooth_mesh`, :func:`quality_mesh`
(meshio meshes, pyvista ``UnstructuredGrid`` / ``PolyData``), :func:`read_mesh` / :func:`write_mesh` (files), :func:`measures`,
:func:`criteria`; the command line is ``qcsmooth --help``.
"""

from __future__ import annotations

from ._api import (
    DEFAULT_METHOD,
    DEFAULT_SWEEPS,
    DEFAULT_TOL,
    METHODS,
    criteria,
    default_joint,
    default_method,
    measures,
    quality,
    quality_mesh,
    smooth,
    smooth_mesh,
)
from ._cells import parse_criterion
from ._reports import MeasureStats, QualityReport, SmoothReport
from .errors import (
    EmptyMeshError,
    IndexRangeError,
    InvalidOptionError,
    InvertedElementsError,
    MeshFileError,
    NonFiniteError,
    NonManifoldError,
    NotPlanarError,
    QcsmoothError,
    QcsmoothWarning,
    StoppedError,
    UnknownFormatError,
    UnsupportedCellError,
)
from .io import read_mesh, write_mesh

try:
    from importlib.metadata import PackageNotFoundError, version

    try:
        __version__ = version("qcsmooth")
    except PackageNotFoundError:  # running from a source tree
        __version__ = "0.1.0"
except ImportError:  # pragma: no cover
    __version__ = "0.1.0"

__all__ = [
    "smooth",
    "quality",
    "smooth_mesh",
    "quality_mesh",
    "read_mesh",
    "write_mesh",
    "measures",
    "criteria",
    "default_joint",
    "default_method",
    "parse_criterion",
    "QualityReport",
    "MeasureStats",
    "SmoothReport",
    "METHODS",
    "DEFAULT_METHOD",
    "DEFAULT_SWEEPS",
    "DEFAULT_TOL",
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
    "__version__",
]
