"""Cell-block handling: normalising the ``cells`` argument and splitting meshio blocks.

qcsmooth smooths one family of cells per mesh:

* planar meshes: ``triangle`` and ``quad`` cells (mixed meshes are fine);
* solid meshes: ``tetra`` cells;
* d-simplex meshes, 4 <= d <= 6 (through the API only: files hold triangles and tetrahedra):
  points of shape (n, d) and cells of shape (m, d + 1), kind ``simplex4``, ``simplex5`` or
  ``simplex6``.

Lower-dimensional cells of a file (``vertex`` and ``line`` cells of a planar mesh; ``vertex``,
``line``, ``triangle`` and ``quad`` cells of a tetrahedral mesh) mark features such as boundary
curves, corners or interfaces: they are carried through unchanged and their vertices are fixed.
Every other cell type is refused with :class:`~qcsmooth.UnsupportedCellError`.

Cells tagged with regions (the cell-data arrays of :data:`REGION_ARRAYS`: gmsh's physical
groups and elementary entities, medit's references, VTK's ``CellEntityIds``) keep their
regions' shapes: the facets where smoothed cells of two regions meet are kept like the
boundary, their vertices sliding only within flat parts of them (:func:`cell_regions`, which
the core takes).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Callable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from .errors import EmptyMeshError, InvalidOptionError, QcsmoothWarning, UnsupportedCellError

#: Cell kinds the smoother works on, with their node counts.
NODES_PER_KIND = {"triangle": 3, "quad": 4, "tetra": 4, "simplex4": 5, "simplex5": 6, "simplex6": 7}
#: Largest simplex dimension.
MAX_DIM = 6
#: Cell kinds of planar meshes.
PLANAR_KINDS = ("triangle", "quad")
#: Cell kinds carried through (vertices fixed) next to planar cells.
CARRIED_WITH_PLANAR = ("vertex", "line")
#: Cell kinds carried through (vertices fixed) next to tetrahedra.
CARRIED_WITH_TETRA = ("vertex", "line", "triangle", "quad")
#: meshio's names of volume cells that are not smoothed (a mesh with them is a solid one).
SOLID_KINDS = frozenset({"tetra10", "tetra20", "hexahedron", "hexahedron20", "hexahedron27", "wedge", "wedge15",
                         "wedge18", "pyramid", "pyramid13", "pyramid14"})
#: meshio's names of second-order (and higher) cells.
SECOND_ORDER_KINDS = frozenset({"line3", "triangle6", "triangle7", "quad8", "quad9", "tetra10", "tetra20",
                                "hexahedron20", "hexahedron27", "wedge15", "wedge18", "pyramid13", "pyramid14"})

Blocks = List[Tuple[str, np.ndarray]]

#: Cell-data arrays that give each cell its region; see :func:`cell_regions`.
REGION_ARRAYS = ("gmsh:physical", "gmsh:geometrical", "medit:ref", "CellEntityIds")


def _is_planar(points: np.ndarray) -> bool:
    """Whether 3-coordinate points lie in one plane (relative tolerance 1e-9)."""
    if points.shape[1] < 3 or len(points) < 4:
        return True
    centred = points - points.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return bool(s[0] == 0.0 or s[-1] <= 1e-9 * s[0])


def as_points(points: Any) -> np.ndarray:
    """``points`` as a C-contiguous float64 array of shape (n, d), 2 <= d <= 6."""
    try:
        arr = np.ascontiguousarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidOptionError(f"points must be an (n, d) array of numbers, 2 <= d <= {MAX_DIM} ({exc})") from None
    if arr.size == 0:
        # No vertices at all (what meshio returns for a file without any, of shape (0,)).
        raise EmptyMeshError("empty mesh: no vertices")
    if arr.ndim != 2 or not 2 <= arr.shape[1] <= MAX_DIM:
        raise InvalidOptionError(f"points must have shape (n, d) with 2 <= d <= {MAX_DIM}, got {arr.shape}")
    return arr


def _as_connectivity(kind: str, data: Any) -> np.ndarray:
    try:
        arr = np.asarray(data)
    except (TypeError, ValueError) as exc:
        raise InvalidOptionError(f"{kind} cells must be an integer array ({exc})") from None
    if arr.size == 0:
        arr = arr.reshape(0, NODES_PER_KIND.get(kind, arr.shape[-1] if arr.ndim == 2 else 0))
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise InvalidOptionError(f"{kind} cells must hold integer vertex indices")
        arr = arr.astype(np.int64)
    elif arr.dtype.kind not in "iu":
        raise InvalidOptionError(f"{kind} cells must hold integer vertex indices, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise InvalidOptionError(f"{kind} cells must be a 2-d array (m, k), got shape {arr.shape}")
    want = NODES_PER_KIND.get(kind)
    if want is not None and arr.shape[1] != want:
        raise InvalidOptionError(f"{kind} cells need {want} vertex indices each, got shape {arr.shape}")
    if arr.dtype.kind == "u" and arr.size and arr.max() > np.iinfo(np.int64).max:
        raise InvalidOptionError(f"{kind} cells hold indices too large for int64")
    return np.ascontiguousarray(arr, dtype=np.int64)


def normalize_cells(cells: Any, points: np.ndarray) -> Blocks:
    """The ``cells`` argument as a list of ``(kind, int64 (m, k) array)`` blocks.

    Accepts a dict ``{kind: array}``, a list of ``(kind, array)`` pairs (or meshio
    ``CellBlock`` objects), or a single array: (m, 3) means triangles; (m, 4) means quads when
    the points are planar (two coordinates, or three coordinates in one plane) and tetrahedra
    otherwise; with points of shape (n, d), d >= 4, (m, d + 1) means d-simplices. Kinds other
    than triangle, quad, tetra and simplex4..6 raise :class:`~qcsmooth.UnsupportedCellError`.
    """
    blocks: list[tuple[str, Any]]

    def is_block(item: Any) -> bool:
        return (hasattr(item, "type") and hasattr(item, "data")) or (
            isinstance(item, (tuple, list)) and len(item) == 2 and isinstance(item[0], str)
        )

    if isinstance(cells, Mapping):
        blocks = list(cells.items())
    elif isinstance(cells, Sequence) and not isinstance(cells, str) and len(cells) and all(is_block(b) for b in cells):
        blocks = [(b.type, b.data) if hasattr(b, "type") else (b[0], b[1]) for b in cells]
    elif isinstance(cells, (np.ndarray, Sequence)) and not isinstance(cells, str):
        try:
            arr = np.asarray(cells)
        except (TypeError, ValueError):
            arr = None
        d = points.shape[1]
        if d >= 4 and arr is not None and arr.dtype != object and arr.ndim == 2 and arr.shape[1] == d + 1:
            blocks = [(f"simplex{d}", arr)]
        elif arr is None or arr.dtype == object or arr.ndim != 2 or arr.shape[1] not in (3, 4) or d >= 4:
            shape = getattr(arr, "shape", None)
            want = f"one (m, {d + 1}) array of {d}-simplices" if d >= 4 else (
                "one (m, 3) (triangles) or (m, 4) (quads or tetrahedra) array"
            )
            raise InvalidOptionError(
                "cells must be a dict {kind: array}, a list of (kind, array) pairs, or " + want
                + (f"; got shape {shape}" if shape else "")
            )
        elif arr.shape[1] == 3:
            blocks = [("triangle", arr)]
        else:
            kind = "quad" if points.shape[1] == 2 or _is_planar(points) else "tetra"
            blocks = [(kind, arr)]
    else:
        raise InvalidOptionError("cells must be a dict {kind: array}, a list of (kind, array) pairs or one array")
    out: Blocks = []
    for kind, data in blocks:
        if kind not in NODES_PER_KIND:
            raise UnsupportedCellError(
                f"unsupported cell type '{kind}': qcsmooth smooths triangle, quad, tetra and simplex4..6 cells"
            )
        if kind.startswith("simplex") and points.shape[1] != int(kind[7:]):
            # (3-coordinate points would otherwise be taken for a planar mesh's and the
            # message would speak of a 2-dimensional mesh)
            raise UnsupportedCellError(
                f"{kind} cells need points of {kind[7:]} coordinates, got points of shape {points.shape}"
            )
        out.append((kind, _as_connectivity(kind, data)))
    return out


@dataclass
class SplitBlocks:
    """A meshio mesh's cell blocks, split into the smoothed and the carried ones.

    ``smoothed`` and ``carried`` hold ``(block_index, kind, data)``; ``cell_ids`` maps each
    smoothed cell (in block order) to its index among all cells of the file (meshio's
    concatenated order, which is the cell id VTK and ParaView show).
    """

    smoothed: list
    carried: list
    cell_ids: np.ndarray

    @property
    def blocks(self) -> Blocks:
        """The smoothed blocks as ``(kind, data)`` pairs."""
        return [(k, d) for _, k, d in self.smoothed]

    def feature_vertices(self) -> np.ndarray:
        """Sorted ids of the vertices of carried cells (fixed: they mark features)."""
        if not self.carried:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate([np.asarray(d, dtype=np.int64).ravel() for _, _, d in self.carried]))


def split_blocks(cell_blocks: Sequence[Any]) -> SplitBlocks:
    """Splits meshio ``CellBlock`` objects (or ``(kind, data)`` pairs) into smoothed / carried.

    If any ``tetra`` block is present the tetrahedra are smoothed, otherwise the triangle and
    quad blocks are. Raises :class:`~qcsmooth.UnsupportedCellError` naming every cell type that
    is neither smoothed nor carried.
    """
    pairs = []
    for b in cell_blocks:
        if hasattr(b, "type"):
            pairs.append((b.type, np.asarray(b.data)))
        else:
            pairs.append((b[0], np.asarray(b[1])))
    has_tetra = any(k == "tetra" and len(d) for k, d in pairs)
    smooth_kinds = ("tetra",) if has_tetra else PLANAR_KINDS
    carried_kinds = CARRIED_WITH_TETRA if has_tetra else CARRIED_WITH_PLANAR
    smoothed, carried, ids = [], [], []
    unsupported: dict = {}
    offset = 0
    for i, (kind, data) in enumerate(pairs):
        n = len(data)
        if kind in smooth_kinds:
            smoothed.append((i, kind, _as_connectivity(kind, data)))
            ids.append(np.arange(offset, offset + n, dtype=np.int64))
        elif kind in carried_kinds:
            carried.append((i, kind, data))
        elif n:
            unsupported[kind] = unsupported.get(kind, 0) + n
        offset += n
    if unsupported:
        # Every kind refused, with what the mesh is taken for: a solid one when any of them is.
        solid = has_tetra or any(k in SOLID_KINDS for k in unsupported)
        what, kinds = ("tetrahedral", CARRIED_WITH_TETRA) if solid else ("planar", CARRIED_WITH_PLANAR)
        listed = ", ".join(f"'{k}' ({n} cell{'s' if n != 1 else ''})" for k, n in unsupported.items())
        hint = ""
        if any(k in SECOND_ORDER_KINDS for k in unsupported):
            hint = ("; second-order elements are not supported: save the mesh with first-order elements "
                    "(e.g. gmsh with -order 1)")
        raise UnsupportedCellError(
            f"unsupported cell type{'s' if len(unsupported) > 1 else ''} {listed}: qcsmooth smooths "
            f"triangle/quad or tetra meshes and carries {', '.join(kinds)} cells of a {what} mesh through{hint}"
        )
    cell_ids = np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
    return SplitBlocks(smoothed, carried, cell_ids)


def parse_criterion(spec: Any) -> list[tuple[str, float]] | None:
    """A criterion spec as a list of ``(name, weight)`` pairs (``None`` stays ``None``).

    Accepts ``"min-angle"``, ``"min-angle,max-aspect-ratio:0.5"`` (weight after a colon,
    default 1) or a list of names / ``(name, weight)`` pairs. Weights must be finite and > 0.
    """
    if spec is None:
        return None
    items: list[tuple[str, float]] = []
    if isinstance(spec, str):
        parts = [p.strip() for p in spec.split(",")]
        if not any(parts):
            raise InvalidOptionError("empty criterion")
        for part in parts:
            if not part:
                raise InvalidOptionError(f"empty entry in criterion '{spec}'")
            name, sep, w = part.partition(":")
            name = name.strip()
            if sep:
                try:
                    weight = float(w)
                except ValueError:
                    raise InvalidOptionError(f"criterion weight '{w.strip()}' of '{name}' is not a number") from None
            else:
                weight = 1.0
            items.append((name, weight))
    else:
        try:
            seq = list(spec)
        except TypeError:
            raise InvalidOptionError("criterion must be a string or a list of (name, weight) pairs") from None
        for entry in seq:
            if isinstance(entry, str):
                items.append((entry, 1.0))
            else:
                try:
                    name, weight = entry
                    items.append((str(name), float(weight)))
                except (TypeError, ValueError):
                    raise InvalidOptionError(f"criterion entry {entry!r} is not a (name, weight) pair") from None
    if not items:
        raise InvalidOptionError("empty criterion")
    for name, weight in items:
        if not name:
            raise InvalidOptionError("criterion entry with an empty name")
        if not np.isfinite(weight) or weight <= 0:
            raise InvalidOptionError(f"criterion weight of '{name}' must be a finite number > 0, got {weight}")
    return items


def cell_regions(split: SplitBlocks, tags_of: Callable[[str], Any]) -> Optional[np.ndarray]:
    """The region of each smoothed cell (in the core's cell order, ``split.smoothed``'s), from
    the tag columns of :func:`region_columns`: two cells are of one region when every such
    array gives them the same value. ``None`` when the cells are all of one region."""
    return regions_of_keys(region_columns(split, tags_of)[1])


def region_columns(split: SplitBlocks, tags_of: Callable[[str], Any]) -> Tuple[List[str], List[np.ndarray]]:
    """The names and the values on the smoothed cells (in the core's cell order) of every array
    of :data:`REGION_ARRAYS` that ``tags_of(name)`` gives (one value per cell id of the file,
    as ``split.cell_ids`` number them; ``None`` when the mesh has no such array, or not one
    value per cell): numbers, booleans or names, each in its own type; an array of other
    values is passed over with a warning."""
    names: List[str] = []
    columns: List[np.ndarray] = []
    last = int(split.cell_ids.max()) if len(split.cell_ids) else -1
    for name in REGION_ARRAYS:
        tags = tags_of(name)
        if tags is None:
            continue
        tags = np.asarray(tags)
        if tags.ndim != 1 or len(tags) <= last:
            continue
        if tags.dtype.kind not in "biufUS":
            # (objects and complex numbers have no order to number the regions by)
            warnings.warn(f"cell-data array '{name}' holds {tags.dtype} values, not numbers or names: "
                          "its regions are not kept", QcsmoothWarning, stacklevel=4)
            continue
        names.append(name)
        columns.append(tags[split.cell_ids])
    return names, columns


def regions_of_keys(columns: Optional[Sequence[np.ndarray]]) -> Optional[np.ndarray]:
    """Region ids (uint32) of cells given their tag columns (one 1-d numeric array per tag
    array, in its own type: integers beyond 2^53 stay distinct): cells with equal tags in every
    column are of one region; the ids follow the tags' lexicographic order, so that any subset
    of the cells numbered alone (a process's piece) orders its regions alike. ``None`` for no
    columns or a single region. (NaN tags are equal to each other here: one region of untagged
    cells.)"""
    if not columns or not len(columns[0]):
        return None
    # (each column's values by rank, which keeps their order and their equalities)
    ranks = [np.unique(np.asarray(c), return_inverse=True)[1].reshape(-1) for c in columns]
    _, region = np.unique(np.stack(ranks, axis=1), axis=0, return_inverse=True)
    region = np.asarray(region, dtype=np.uint32).reshape(-1)
    return region if region.max() > 0 else None


def meshio_cell_array(mesh: Any, name: str) -> Any:
    """A meshio mesh's cell-data array ``name`` over all its blocks (one value per cell id of
    the file), or ``None`` when it has none or not one 1-d array per block."""
    per_block = (getattr(mesh, "cell_data", None) or {}).get(name)
    if per_block is None or len(per_block) != len(mesh.cells):
        return None
    parts = []
    for block, arr in zip(mesh.cells, per_block):
        a = np.asarray(arr)
        if a.ndim != 1 or len(a) != len(block.data):
            return None
        parts.append(a)
    return np.concatenate(parts) if parts else None
