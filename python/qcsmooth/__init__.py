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

import importlib as _importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names as type checkers and editors see them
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

    __version__: str

# The public names, imported on first use (PEP 562): `import qcsmooth.cli` stays light, so the
# command line can set up its signal handling before numpy, meshio and the core load.
_LAZY = {
    **{n: "._api" for n in ("DEFAULT_METHOD", "DEFAULT_SWEEPS", "DEFAULT_TOL", "METHODS", "criteria", "default_joint",
                            "default_method", "measures", "quality", "quality_mesh", "smooth", "smooth_mesh")},
    "parse_criterion": "._cells",
    **{n: "._reports" for n in ("MeasureStats", "QualityReport", "SmoothReport")},
    **{n: ".errors" for n in ("EmptyMeshError", "IndexRangeError", "InvalidOptionError", "InvertedElementsError",
                              "MeshFileError", "NonFiniteError", "NonManifoldError", "NotPlanarError", "QcsmoothError",
                              "QcsmoothWarning", "StoppedError", "UnknownFormatError", "UnsupportedCellError")},
    "read_mesh": ".io",
    "write_mesh": ".io",
}


def _version() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("qcsmooth")
        except PackageNotFoundError:  # running from a source tree
            return "0.1.0"
    except ImportError:  # pragma: no cover
        return "0.1.0"


def __getattr__(name):
    if name == "__version__":
        globals()[name] = v = _version()
        return v
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(mod, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | {"__version__"})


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
