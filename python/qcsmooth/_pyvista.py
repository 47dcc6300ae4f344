"""pyvista meshes (``UnstructuredGrid`` and ``PolyData``) for :func:`qcsmooth.smooth_mesh` and
:func:`qcsmooth.quality_mesh`.

pyvista is optional: a mesh is recognised by the names of its classes, so neither pyvista nor
VTK is imported here (whoever passes a pyvista mesh has imported them already).

The conventions are those of meshio meshes (:func:`qcsmooth._cells.split_blocks`): the
triangles and quads, or the tetrahedra if there are any, are smoothed; vertex and line cells
(also poly-vertex and poly-line cells) and, next to tetrahedra, triangle and quad cells are
carried through unchanged and their vertices fixed; any other cell type is refused with
:class:`~qcsmooth.UnsupportedCellError`. Cell ids are pyvista's (VTK's) cell ids.
"""

from __future__ import annotations

from typing import Any, Dict, List

import numpy as np

from ._cells import CARRIED_WITH_PLANAR, CARRIED_WITH_TETRA, NODES_PER_KIND, PLANAR_KINDS, SplitBlocks, _as_connectivity
from .errors import InvalidOptionError, UnsupportedCellError

#: The pyvista classes accepted.
SUPPORTED = ("UnstructuredGrid", "PolyData")

#: VTK cell type ids of the kinds qcsmooth smooths or carries (fixed node counts).
VTK_KIND = {1: "vertex", 3: "line", 5: "triangle", 9: "quad", 10: "tetra"}
#: VTK cell types of any node count whose vertices are carried (fixed) like vertex / line cells.
VTK_POLY_CARRIED = {2: "vertex", 4: "line"}
#: Names of VTK cell types meshio has no name for.
_EXTRA_NAMES = {2: "poly_vertex", 4: "poly_line", 6: "triangle_strip", 11: "voxel"}


def _pyvista_classes(obj: Any) -> List[str]:
    return [c.__name__ for c in type(obj).__mro__ if (c.__module__ or "").split(".")[0] == "pyvista"]


def is_pyvista(obj: Any) -> bool:
    """Whether ``obj`` is a pyvista object (without importing pyvista)."""
    return bool(_pyvista_classes(obj))


def check(obj: Any) -> str:
    """The supported pyvista class ``obj`` is an instance of; raises otherwise."""
    names = _pyvista_classes(obj)
    for name in SUPPORTED:
        if name in names:
            return name
    raise InvalidOptionError(
        f"pyvista {type(obj).__name__} is not supported: pass a pyvista UnstructuredGrid or PolyData "
        "(e.g. mesh.cast_to_unstructured_grid()) or a meshio mesh"
    )


def _type_name(t: int) -> str:
    if t in _EXTRA_NAMES:
        return _EXTRA_NAMES[t]
    try:
        from meshio._vtk_common import vtk_to_meshio_type

        name = vtk_to_meshio_type.get(int(t))
    except ImportError:  # pragma: no cover - meshio is a dependency
        name = None
    return str(name) if name else f"VTK cell type {int(t)}"


def _grid(mesh: Any) -> Any:
    """``mesh`` as an UnstructuredGrid (PolyData are cast: cell order verts, lines, polys, strips)."""
    if check(mesh) == "UnstructuredGrid":
        return mesh
    return mesh.cast_to_unstructured_grid()


def _offsets(grid: Any) -> np.ndarray:
    off = getattr(grid, "cell_offsets", None)  # pyvista >= 0.47
    if off is None:
        off = grid.offset
    return np.asarray(off, dtype=np.int64)


def points(mesh: Any) -> np.ndarray:
    """The points of a pyvista mesh (n, 3)."""
    return np.asarray(mesh.points)


def split(mesh: Any) -> SplitBlocks:
    """The cells of a pyvista mesh split into smoothed blocks and carried cells (as
    :func:`qcsmooth._cells.split_blocks` does for meshio blocks); ``cell_ids`` are pyvista's."""
    grid = _grid(mesh)
    types = np.asarray(grid.celltypes, dtype=np.int64)
    n_cells = len(types)
    if n_cells == 0:
        return SplitBlocks([], [], np.zeros(0, dtype=np.int64))
    off = _offsets(grid)
    conn = np.asarray(grid.cell_connectivity, dtype=np.int64)
    if len(off) != n_cells + 1:  # pragma: no cover - VTK keeps n_cells + 1 offsets
        raise InvalidOptionError(f"pyvista mesh has {len(off)} cell offsets for {n_cells} cells")
    sizes = np.diff(off)
    present = [int(t) for t in np.unique(types)]
    has_tetra = 10 in present
    smooth_kinds = ("tetra",) if has_tetra else PLANAR_KINDS
    carried_kinds = CARRIED_WITH_TETRA if has_tetra else CARRIED_WITH_PLANAR
    for t in present:
        kind = VTK_KIND.get(t) or VTK_POLY_CARRIED.get(t)
        if kind in smooth_kinds or kind in carried_kinds:
            continue
        n = int(np.count_nonzero(types == t))
        what = "tetrahedral" if has_tetra else "planar"
        hint = "; mesh.triangulate() turns them into triangles" if t in (6, 7, 8) else ""
        raise UnsupportedCellError(
            f"unsupported cell type '{_type_name(t)}' ({n} cells{hint}): qcsmooth smooths triangle/quad or tetra "
            f"meshes and carries {', '.join(carried_kinds)} cells of a {what} mesh through"
        )
    smoothed: List[Any] = []
    carried: List[Any] = []
    ids: List[np.ndarray] = []
    for t in present:
        sel = np.flatnonzero(types == t)
        kind = VTK_KIND.get(t) or VTK_POLY_CARRIED[t]
        if kind in smooth_kinds:
            k = NODES_PER_KIND[kind]
            bad = sel[sizes[sel] != k]
            if bad.size:
                raise InvalidOptionError(f"{kind} cell {int(bad[0])} has {int(sizes[bad[0]])} points, not {k}")
            data = conn[off[sel][:, None] + np.arange(k)]
            smoothed.append((len(smoothed), kind, _as_connectivity(kind, data)))
            ids.append(sel)
        else:
            # Any node count (poly-vertex and poly-line cells too): only their vertices matter.
            starts, ends = off[sel], off[sel + 1]
            mask = np.zeros(len(conn) + 1, dtype=np.int64)
            np.add.at(mask, starts, 1)
            np.add.at(mask, ends, -1)
            flat = conn[np.cumsum(mask[:-1]) > 0]
            carried.append((len(smoothed) + len(carried), kind, flat))
    cell_ids = np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
    return SplitBlocks(smoothed, carried, cell_ids)


class PointDataView:
    """``.points`` and ``.point_data`` (a plain dict of arrays) of a pyvista mesh, which is what
    :func:`qcsmooth.io.fixed_vertices` reads."""

    def __init__(self, mesh: Any):
        self.points = points(mesh)
        self.point_data: Dict[str, np.ndarray] = {str(k): np.asarray(mesh.point_data[k]) for k in mesh.point_data.keys()}


def cell_array_of(mesh: Any) -> Any:
    """``name -> the pyvista mesh's cell-data array name`` (one value per cell, or ``None``):
    the region tags :func:`qcsmooth._cells.cell_regions` reads."""
    def get(name: str) -> Any:
        if name not in mesh.cell_data.keys():
            return None
        a = np.asarray(mesh.cell_data[name])
        return a if a.ndim == 1 and len(a) == mesh.n_cells else None
    return get


def with_points(mesh: Any, new_points: np.ndarray) -> Any:
    """A deep copy of ``mesh`` (same class, cells, point, cell and field data) with new points."""
    out = mesh.copy(deep=True)
    out.points = np.ascontiguousarray(new_points, dtype=np.float64)
    return out
