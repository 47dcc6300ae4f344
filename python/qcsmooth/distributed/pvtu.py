"""Partitioned meshes: a ``.pvtu`` file naming one ``.vtu`` piece per rank, read and written in
parallel, each rank its own piece.

A piece holds some of the cells (each cell of the mesh in exactly one piece) and the vertices
of its cells; point data ``GlobalIds`` gives each vertex's global id (its index in the whole
mesh: whole numbers 0 to N-1 for a mesh of N vertices, each point of a piece a different
vertex, a vertex held by several pieces at the same coordinates in each), cell data
``GlobalCellIds`` each cell's global index (optional: pieces in rank order otherwise). Ids
that break these rules are refused (:class:`~qcsmooth.MeshFileError`), by a run and by
:func:`merge` alike. :func:`split` cuts a mesh into such a set (METIS), :func:`merge` puts one
back together (both for tests and for users who start from one file); both carry the point
and cell data.

A distributed run over a set (:func:`smooth_pvtu`) needs no whole mesh anywhere: a directory
spread over the ranks (global id modulo the number of ranks) gives each vertex's owner (the
lowest rank holding it); each rank sends to the owners of its cells' vertices the cells they
need as ghosts, and learns which ranks hold copies of its vertices; the colouring is computed
in parallel (Jones--Plassmann with the core's keys), the same as the whole mesh's. The output
set has the input's pieces, cells and data, with the new points; every piece is written to a
temporary file first, and only when every rank has written its piece are they moved into
place and the ``.pvtu`` written, last.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import meshio
import numpy as np

from .. import _api, errors
from .._cells import meshio_cell_array, region_columns, regions_of_keys, split_blocks
from .._reports import SmoothReport
from ..errors import MeshFileError
from .colouring import cell_csr, jones_plassmann, vertex_graph
from .partition import Piece, Plan, _runs, metis_parts

GLOBAL_IDS = "GlobalIds"
GLOBAL_CELL_IDS = "GlobalCellIds"

_VTK_TYPES = {"int8": "Int8", "uint8": "UInt8", "int16": "Int16", "uint16": "UInt16", "int32": "Int32",
              "uint32": "UInt32", "int64": "Int64", "uint64": "UInt64", "float32": "Float32", "float64": "Float64"}


# --- the .pvtu file itself ------------------------------------------------------------------

def piece_paths(path: str) -> List[Path]:
    """The pieces a ``.pvtu`` names, in order (paths relative to the ``.pvtu``'s folder)."""
    p = Path(path)
    if not p.exists():
        raise MeshFileError(f"no such file: '{p}'")
    try:
        root = ET.parse(p).getroot()
    except (ET.ParseError, OSError) as exc:
        raise MeshFileError(f"cannot read '{p}': {' '.join(str(exc).split())}") from None
    grid = root.find("PUnstructuredGrid")
    if root.get("type") != "PUnstructuredGrid" or grid is None:
        raise MeshFileError(f"'{p}' is not a parallel unstructured grid (.pvtu) file")
    out = [p.parent / pc.get("Source", "") for pc in grid.findall("Piece")]
    if not out or any(not s.name for s in out):
        raise MeshFileError(f"'{p}' names no pieces")
    return out


def _vtk_type(a: np.ndarray) -> str:
    return _VTK_TYPES.get(np.asarray(a).dtype.name, "Float64")


def pvtu_text(sources: Sequence[str], point_data: Dict[str, np.ndarray], cell_data: Dict[str, np.ndarray]) -> str:
    """The XML of a ``.pvtu`` naming ``sources``, declaring the pieces' data arrays."""
    def arrays(tag: str, data: Dict[str, np.ndarray]) -> str:
        rows = []
        for name, a in data.items():
            a = np.asarray(a)
            comps = 1 if a.ndim == 1 else int(np.prod(a.shape[1:]))
            rows.append(f'      <PDataArray type="{_vtk_type(a)}" Name="{name}" NumberOfComponents="{comps}"/>')
        return f"    <{tag}>\n" + "\n".join(rows) + (f"\n    </{tag}>\n" if rows else f"    </{tag}>\n")

    pieces = "\n".join(f'    <Piece Source="{s}"/>' for s in sources)
    return ('<?xml version="1.0"?>\n'
            '<VTKFile type="PUnstructuredGrid" version="0.1" byte_order="LittleEndian">\n'
            '  <PUnstructuredGrid GhostLevel="0">\n'
            + arrays("PPointData", point_data) + arrays("PCellData", cell_data)
            + '    <PPoints>\n      <PDataArray type="Float64" NumberOfComponents="3"/>\n    </PPoints>\n'
            + pieces + "\n  </PUnstructuredGrid>\n</VTKFile>\n")


def _piece_name(path: Path, rank: int) -> str:
    return f"{path.stem}_{rank}.vtu"


def _cell_data_of(mesh: meshio.Mesh) -> Dict[str, np.ndarray]:
    return {k: np.concatenate([np.asarray(b) for b in v]) for k, v in mesh.cell_data.items()}


def split(mesh: meshio.Mesh, path: str, n_pieces: int) -> List[Path]:
    """Writes ``mesh`` as a ``.pvtu`` set of ``n_pieces`` pieces (METIS on the smoothed cells,
    which must be all the cells); returns the files written (the ``.pvtu`` last)."""
    from ..io import write_mesh

    p = Path(path)
    sb = split_blocks(mesh.cells)
    if not sum(len(d) for _, d in sb.blocks):
        raise errors.EmptyMeshError("empty mesh: no triangle, quad or tetra cells")
    if sb.carried:
        raise errors.UnsupportedCellError("a .pvtu set holds the smoothed cells only (no vertex or line cells)")
    blocks = sb.blocks
    pts = np.asarray(mesh.points, dtype=np.float64)
    if pts.shape[1] == 2:  # VTK points have three coordinates
        pts = np.column_stack([pts, np.zeros(len(pts))])
    n = len(pts)
    parts = metis_parts(n, blocks, n_pieces)
    offsets, nodes = cell_csr(blocks)
    kinds_all = [k for k, _ in blocks]
    names = list(dict.fromkeys(kinds_all))
    kind_of = np.repeat([names.index(k) for k in kinds_all], [len(d) for _, d in blocks]).astype(np.int64)
    cdata = _cell_data_of(mesh)
    written = []
    sources = []
    for r in range(n_pieces):
        cells = np.flatnonzero(parts == r)
        verts = np.unique(nodes[np.concatenate([np.arange(offsets[c], offsets[c + 1]) for c in cells])]) \
            if len(cells) else np.zeros(0, dtype=np.int64)
        local_of = np.full(n, -1, dtype=np.int64)
        local_of[verts] = np.arange(len(verts))
        lblocks = _runs(kind_of, names, offsets, nodes, cells, local_of)
        sizes = [len(d) for _, d in lblocks]
        cuts = np.cumsum(sizes)[:-1]
        cd = {k: list(np.split(v[cells], cuts)) for k, v in cdata.items()}
        cd[GLOBAL_CELL_IDS] = list(np.split(cells.astype(np.int64), cuts))
        pd = {k: np.asarray(v)[verts] for k, v in mesh.point_data.items()}
        pd[GLOBAL_IDS] = verts.astype(np.int64)
        name = _piece_name(p, r)
        written += write_mesh(p.parent / name, meshio.Mesh(pts[verts], lblocks, point_data=pd, cell_data=cd),
                              file_format="vtu")
        sources.append(name)
    pd0 = {k: np.asarray(v)[:1] for k, v in mesh.point_data.items()}
    pd0[GLOBAL_IDS] = np.zeros(1, dtype=np.int64)
    cd0 = {k: v[:1] for k, v in cdata.items()}
    cd0[GLOBAL_CELL_IDS] = np.zeros(1, dtype=np.int64)
    _write_text(p, pvtu_text(sources, pd0, cd0))
    return written + [p]


def _write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=".qcsmooth-tmp-", suffix=".pvtu", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


_IDS_RULE = "GlobalIds are each vertex's index in the whole mesh, 0 to N-1"


def global_ids(values: Any, n_points: int, where: str) -> np.ndarray:
    """A piece's ``GlobalIds`` as int64, or a one-line :class:`~qcsmooth.MeshFileError`: one
    whole number >= 0 per point, no two points of the piece with the same id (``where``
    names the piece)."""
    a = np.asarray(values)
    if a.ndim == 2 and a.shape[1] == 1:
        a = a[:, 0]
    if a.ndim != 1 or len(a) != n_points:
        raise MeshFileError(f"{where} has '{GLOBAL_IDS}' of shape {a.shape} for {n_points} points: one id per point "
                            f"({_IDS_RULE})")
    if a.dtype.kind not in "biuf":
        raise MeshFileError(f"{where} has '{GLOBAL_IDS}' of type {a.dtype}: they must be whole numbers ({_IDS_RULE})")
    if a.dtype.kind == "f":
        bad = ~np.isfinite(a)
        bad[~bad] = (a[~bad] != np.floor(a[~bad])) | (np.abs(a[~bad]) >= 2.0 ** 63)
        if bad.any():
            i = int(np.argmax(bad))
            raise MeshFileError(f"{where} has '{GLOBAL_IDS}' that are not whole numbers (point {i}: {float(a[i])!r}); "
                                f"{_IDS_RULE}")
    elif a.dtype.kind == "u" and len(a) and int(a.max()) > np.iinfo(np.int64).max:
        i = int(np.argmax(a))
        raise MeshFileError(f"{where} has a '{GLOBAL_IDS}' value too large (point {i}: {int(a[i])}); {_IDS_RULE}")
    g = a.astype(np.int64)
    if len(g) and g.min() < 0:
        i = int(np.argmax(g < 0))
        raise MeshFileError(f"{where} has a negative '{GLOBAL_IDS}' value (point {i}: {int(g[i])}); {_IDS_RULE}")
    order = np.argsort(g, kind="stable")
    same = np.flatnonzero(g[order][1:] == g[order][:-1])
    if len(same):
        i, j = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        raise MeshFileError(f"{where} gives '{GLOBAL_IDS}' {int(g[i])} to two of its points ({i} and {j}); each point "
                            f"of a piece must be a different vertex of the mesh")
    return g


def _coordinates_differ(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows of ``a`` and ``b`` that are not the same point (NaN equal to NaN: non-finite
    coordinates are refused later, with their own message)."""
    return np.any((a != b) & ~(np.isnan(a) & np.isnan(b)), axis=1)


def _different_coordinates(gid: int, first: str, second: str, a: np.ndarray, b: np.ndarray) -> MeshFileError:
    return MeshFileError(
        f"vertex {gid} ('{GLOBAL_IDS}') has different coordinates in pieces '{first}' ({_xyz(a)}) and "
        f"'{second}' ({_xyz(b)}); a vertex held by several pieces must have the same coordinates in each")


def _xyz(p: np.ndarray) -> str:
    return ", ".join(repr(float(x)) for x in p)


def _not_contiguous(path: Any, n: int, largest: int) -> MeshFileError:
    return MeshFileError(
        f"the '{GLOBAL_IDS}' of '{path}' are not 0 to {n - 1}: the set has {n} vertices but its largest id is "
        f"{largest}; {_IDS_RULE} (renumber them)")


def merge(path: str) -> meshio.Mesh:
    """The whole mesh of a ``.pvtu`` set: points by ``GlobalIds``, cells by ``GlobalCellIds``
    (in runs of one kind), the point data and cell data of the pieces (``GlobalIds`` and
    ``GlobalCellIds`` themselves left out: they are the merged mesh's indices; an array that
    some pieces lack is zero on their points or cells). The ids must follow the rules of the
    module's docstring (:func:`global_ids`; 0 to N-1 over the set; a vertex at the same
    coordinates in every piece that holds it), else :class:`~qcsmooth.MeshFileError`."""
    from ..io import read_mesh

    sources = piece_paths(path)
    pieces = [read_mesh(s) for s in sources]
    ids = []
    for src, m in zip(sources, pieces):
        if GLOBAL_IDS not in m.point_data:
            raise MeshFileError(f"piece '{src}' has no point data '{GLOBAL_IDS}' (global vertex ids)")
        ids.append(global_ids(m.point_data[GLOBAL_IDS], len(m.points), f"piece '{src}'"))
    dims = sorted({m.points.shape[1] for m in pieces})
    if len(dims) > 1:
        raise MeshFileError(f"the pieces of '{path}' have points of {' and '.join(map(str, dims))} coordinates")
    uniq = np.unique(np.concatenate(ids)) if ids else np.zeros(0, dtype=np.int64)
    n = len(uniq)
    if n and int(uniq[-1]) != n - 1:
        raise _not_contiguous(path, n, int(uniq[-1]))
    pts = np.full((n, dims[0]), np.nan)
    first = np.full(n, -1, dtype=np.int64)  # the first piece holding each vertex
    pdata: Dict[str, np.ndarray] = {}
    for q, (m, g) in enumerate(zip(pieces, ids)):
        p = np.asarray(m.points, dtype=np.float64)
        held = first[g] >= 0
        clash = held & _coordinates_differ(pts[g], p)
        if clash.any():
            i = int(np.argmax(clash))
            raise _different_coordinates(int(g[i]), str(sources[first[g[i]]]), str(sources[q]), pts[g[i]], p[i])
        pts[g] = p
        first[g[~held]] = q
        for k, v in m.point_data.items():
            if k == GLOBAL_IDS:
                continue
            v = np.asarray(v)
            if k not in pdata:
                pdata[k] = np.zeros((n,) + v.shape[1:], dtype=v.dtype)
            pdata[k][g] = v
    # Cells (and their data) in global order.
    kinds: List[str] = []
    conn: List[np.ndarray] = []
    gcs: List[np.ndarray] = []
    cdata: Dict[str, List[Tuple[int, np.ndarray]]] = {}  # per array: (index in conn, the block's values)
    offset = 0
    for m, g in zip(pieces, ids):
        listed = m.cell_data.get(GLOBAL_CELL_IDS)
        for i, b in enumerate(m.cells):
            gc = np.arange(offset, offset + len(b.data)) if listed is None else np.asarray(listed[i], dtype=np.int64)
            offset += len(b.data)
            for k, v in m.cell_data.items():
                if k != GLOBAL_CELL_IDS:
                    cdata.setdefault(k, []).append((len(conn), np.asarray(v[i])))
            kinds.append(b.type)
            conn.append(g[np.asarray(b.data, dtype=np.int64)])
            gcs.append(gc.ravel())
    sizes = [len(c) for c in conn]
    cell_kind = np.repeat(np.arange(len(kinds)), sizes)  # the block each cell came from
    order = np.argsort(np.concatenate(gcs) if gcs else np.zeros(0, dtype=np.int64), kind="stable")
    starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    runs: List[Tuple[str, List[int]]] = []  # (kind, cells in global order, as indices in the concatenation)
    for c in order:
        kind = kinds[int(cell_kind[c])]
        if not runs or runs[-1][0] != kind:
            runs.append((kind, []))
        runs[-1][1].append(int(c))
    blocks = []
    for kind, cells in runs:
        rows = [conn[int(cell_kind[c])][c - starts[int(cell_kind[c])]] for c in cells]
        blocks.append((kind, np.array(rows, dtype=np.int64)))
    cell_data: Dict[str, List[np.ndarray]] = {}
    for k, parts in cdata.items():
        tail, dtype = parts[0][1].shape[1:], np.result_type(*[v.dtype for _, v in parts])
        per_block = [np.zeros((s,) + tail, dtype=dtype) for s in sizes]
        for j, v in parts:
            per_block[j] = v
        flat = np.concatenate(per_block) if per_block else np.zeros((0,) + tail, dtype=dtype)
        cuts = np.cumsum([len(c) for _, c in runs])[:-1]
        cell_data[k] = list(np.split(flat[np.concatenate([c for _, c in runs])], cuts)) if runs else []
    return meshio.Mesh(pts, blocks, point_data=pdata, cell_data=cell_data)


# --- the distributed run ------------------------------------------------------------------

def _alltoall(comm: Any, per_rank: List[Any]) -> List[Any]:
    return comm.alltoall(per_rank)


def _owners(comm: Any, gids: np.ndarray, pts: Optional[np.ndarray] = None, sources: Optional[List[Path]] = None,
            path: Any = None) -> np.ndarray:
    """Owner (lowest rank holding it) of each of this rank's global ids (collective). With
    ``pts`` (this rank's coordinates of them), the directory also checks, alike on every rank,
    that a vertex held by several pieces has the same coordinates in each and that the ids
    are 0 to N-1 (:class:`~qcsmooth.MeshFileError` otherwise)."""
    size = comm.Get_size()
    home = (gids % size).astype(np.int64)
    if pts is None:
        got = _alltoall(comm, [gids[home == q] for q in range(size)])
    else:
        got_p = _alltoall(comm, [(gids[home == q], pts[home == q]) for q in range(size)])
        got = [a for a, _ in got_p]
    # Directory: for each gid it is home for, the lowest rank that sent it (ranks in order).
    allg = np.concatenate(got) if got else np.zeros(0, dtype=np.int64)
    src = np.concatenate([np.full(len(a), q, dtype=np.int64) for q, a in enumerate(got)]) if got else allg
    order = np.lexsort((src, allg))
    allg_s, src_s = allg[order], src[order]
    first = np.ones(len(allg_s), dtype=bool)
    first[1:] = allg_s[1:] != allg_s[:-1]
    uniq, low = allg_s[first], src_s[first]
    if pts is not None:
        assert sources is not None
        allp = np.concatenate([b for _, b in got_p])[order]
        head = np.cumsum(first) - 1  # each entry's group (its gid's first entry: the lowest rank's)
        at = np.flatnonzero(first)[head]
        clash = _coordinates_differ(allp, allp[at])
        mine = None
        if clash.any():
            i = int(np.argmax(clash))  # the smallest gid with a clash here
            mine = (int(allg_s[i]), int(src_s[at[i]]), int(src_s[i]), allp[at[i]], allp[i])
        found = [c for c in comm.allgather(mine) if c is not None]
        if found:
            g, a, b, pa, pb = min(found, key=lambda c: c[0])
            raise _different_coordinates(g, str(sources[a]), str(sources[b]), pa, pb)
        n = comm.allreduce(int(len(uniq)))
        largest = comm.allreduce(int(uniq[-1]) if len(uniq) else -1, op=_max_op())
        if largest != n - 1:
            raise _not_contiguous(path, n, largest)
    replies = [low[np.searchsorted(uniq, a)] for a in got]
    back = _alltoall(comm, replies)
    owner = np.empty(len(gids), dtype=np.int64)
    for q in range(size):
        owner[home == q] = back[q]
    return owner


def read_piece(comm: Any, path: str) -> Tuple[Piece, Dict[str, Any]]:
    """This rank's piece of a ``.pvtu`` set, with its ghost layer, the exchange plans and the
    global colouring (collective)."""
    from .run import collective

    size, rank = comm.Get_size(), comm.Get_rank()
    with collective(comm):  # what one rank finds wrong with its file, every rank raises
        sources, mesh, sb = _read_local(path, rank, size)
    return _assemble(comm, sources, mesh, sb, path)


def _read_local(path: str, rank: int, size: int) -> Tuple[List[Path], meshio.Mesh, Any]:
    from ..io import read_mesh

    sources = piece_paths(path)
    if len(sources) != size:
        raise errors.InvalidOptionError(
            f"'{path}' has {len(sources)} pieces: run it on {len(sources)} ranks (mpirun -n {len(sources)})")
    mesh = read_mesh(sources[rank])
    if GLOBAL_IDS not in mesh.point_data:
        raise MeshFileError(f"piece '{sources[rank]}' has no point data '{GLOBAL_IDS}' (global vertex ids)")
    global_ids(mesh.point_data[GLOBAL_IDS], len(mesh.points), f"piece '{sources[rank]}'")  # (one line if wrong)
    sb = split_blocks(mesh.cells)
    if not sum(len(d) for _, d in sb.blocks):
        raise errors.EmptyMeshError(f"piece '{sources[rank]}' has no cells")
    if sb.carried:
        raise errors.UnsupportedCellError(f"piece '{sources[rank]}' has vertex or line cells; a .pvtu set holds the smoothed cells only")
    return sources, mesh, sb


def _coincident(comm: Any, gids: np.ndarray, pts: np.ndarray, mine: np.ndarray) -> np.ndarray:
    """The global ids (sorted, on every rank) of the vertices that lie at the same point as
    another, each rank giving its vertices ``mine`` (each vertex by one rank): every point goes
    to the rank its coordinates' bits hash to, which compares the points it gets."""
    size = comm.Get_size()
    g, p = gids[mine], np.ascontiguousarray(pts[mine] + 0.0)  # (-0.0 and 0.0 are the same point)
    bits = p.view(np.uint64).reshape(len(p), -1)
    h = np.zeros(len(p), dtype=np.uint64)
    with np.errstate(over="ignore"):
        for k in range(bits.shape[1]):
            h = (h ^ bits[:, k]) * np.uint64(0x9E3779B97F4A7C15)
    dest = (h % np.uint64(size)).astype(np.int64)
    got = _alltoall(comm, [(g[dest == q], p[dest == q]) for q in range(size)])
    got = [x for x in got if x is not None]
    dup = np.zeros(0, dtype=gids.dtype)
    if got:
        G = np.concatenate([x[0] for x in got])
        P = np.concatenate([x[1] for x in got]).reshape(len(G), -1)
        if len(G) > 1:
            order = np.lexsort(P.T[::-1])
            same = np.all(P[order][1:] == P[order][:-1], axis=1)
            on = np.zeros(len(G), dtype=bool)
            on[1:] |= same
            on[:-1] |= same
            dup = G[order][on]
    return np.unique(np.concatenate([np.asarray(d, dtype=np.int64) for d in comm.allgather(dup)]))


def _assemble(comm: Any, sources: List[Path], mesh: meshio.Mesh, sb: Any,
              path: Any = None) -> Tuple[Piece, Dict[str, Any]]:
    size, rank = comm.Get_size(), comm.Get_rank()
    gid_file = np.asarray(mesh.point_data[GLOBAL_IDS], dtype=np.int64).ravel()
    pts_file = np.asarray(mesh.points, dtype=np.float64)
    fixed_file = np.zeros(len(gid_file), dtype=bool)
    if "fixed" in mesh.point_data:
        fixed_file = np.any(np.asarray(mesh.point_data["fixed"]).reshape(len(gid_file), -1) != 0, axis=1)
    blocks = sb.blocks
    offsets, nodes = cell_csr(blocks)
    m_file = len(offsets) - 1
    tag_names, tag_file = region_columns(sb, lambda name: meshio_cell_array(mesh, name))
    gcid = None
    if GLOBAL_CELL_IDS in mesh.cell_data:
        gcid = np.concatenate([np.asarray(mesh.cell_data[GLOBAL_CELL_IDS][i], dtype=np.int64).ravel()
                               for i, _, _ in sb.smoothed])
    counts = comm.allgather((m_file, gcid is not None, [k for k, d in blocks if len(d)], pts_file.shape[1], tag_names))
    if any(c[4] != tag_names for c in counts):  # decided alike on every rank
        odd = next(q for q, c in enumerate(counts) if c[4] != counts[0][4])
        raise MeshFileError(f"piece '{sources[odd]}' has other region arrays ({', '.join(counts[odd][4]) or 'none'}) "
                            f"than piece '{sources[0]}' ({', '.join(counts[0][4]) or 'none'})")
    if any(c[1] for c in counts) and not all(c[1] for c in counts):  # decided alike on every rank
        lacking = next(q for q, c in enumerate(counts) if not c[1])
        raise MeshFileError(f"piece '{sources[lacking]}' has no cell data '{GLOBAL_CELL_IDS}' while others do")
    dims = sorted({c[3] for c in counts})
    if len(dims) > 1:
        raise MeshFileError(f"the pieces of '{path}' have points of {' and '.join(map(str, dims))} coordinates")
    if gcid is None:
        gcid = sum(c[0] for c in counts[:rank]) + np.arange(m_file, dtype=np.int64)
    kinds = {k for c in counts for k in c[2]}
    tetra = "tetra" in kinds
    if tetra and kinds - {"tetra"}:
        raise errors.UnsupportedCellError("a mesh cannot mix tetrahedra with triangles or quads")
    # The working coordinates: a planar set given in 3D must have one constant axis throughout.
    dim_in = pts_file.shape[1]
    axis, value = None, 0.0
    if dim_in == 3 and not tetra:
        const = [(bool(np.all(pts_file[:, k] == pts_file[0, k])) if len(pts_file) else True,
                  float(pts_file[0, k]) if len(pts_file) else None) for k in range(3)]
        allc = comm.allgather(const)
        for k in (2, 1, 0):
            vals = {c[k][1] for c in allc if c[k][1] is not None}
            if all(c[k][0] for c in allc) and len(vals) <= 1:
                axis, value = k, (vals.pop() if vals else 0.0)
                break
        if axis is None:
            raise errors.NotPlanarError(
                "a planar .pvtu set must lie in a coordinate plane (one constant coordinate); "
                "tilted planes need the one-file input")
    work_file = pts_file if axis is None else np.ascontiguousarray(np.delete(pts_file, axis, axis=1))
    # Owners, then ghost cells to the owners of each cell's vertices.
    owner_file = _owners(comm, gid_file, pts_file, sources, path)
    # Vertices at the same point as another (the two sides of a crack, nodes split on an
    # interface) stay together, as in a one-process run: held, wherever their copies are.
    used_file = np.zeros(len(gid_file), dtype=bool)
    used_file[nodes] = True
    fixed_file = fixed_file | np.isin(gid_file, _coincident(comm, gid_file, pts_file, used_file & (owner_file == rank)))
    cell_of = np.repeat(np.arange(m_file), np.diff(offsets))
    names = list(dict.fromkeys([k for k, _ in blocks]))
    kinds_arr = np.repeat([names.index(k) for k, _ in blocks], [len(d) for _, d in blocks]).astype(np.int64)
    outgoing: List[Any] = []
    pair = np.unique(cell_of * size + owner_file[nodes]) if m_file else np.zeros(0, dtype=np.int64)
    p_cell, p_rank = pair // size, pair % size
    for q in range(size):
        if q == rank:
            outgoing.append(None)
            continue
        cells = p_cell[p_rank == q]
        if not len(cells):
            outgoing.append(None)
            continue
        idx = [np.arange(offsets[c], offsets[c + 1]) for c in cells]
        vloc = np.unique(nodes[np.concatenate(idx)])
        outgoing.append(dict(
            kinds=[names[int(kinds_arr[c])] for c in cells], conn=[gid_file[nodes[i]] for i in idx],
            gcid=gcid[cells], tags=[t[cells] for t in tag_file], gids=gid_file[vloc], pts=work_file[vloc],
            fixed=fixed_file[vloc],
            owner=owner_file[vloc]))
    incoming = _alltoall(comm, outgoing)
    # The local mesh: own cells and ghosts, in global order.
    cell_kind = [names[int(k)] for k in kinds_arr]
    cell_conn = [gid_file[nodes[offsets[c]:offsets[c + 1]]] for c in range(m_file)]
    cell_g = list(gcid)
    cell_t = [[t] for t in tag_file]  # per region array, its parts
    own_cell = [True] * m_file
    vg, vp, vf, vo = [gid_file], [work_file], [fixed_file], [owner_file]
    for msg in incoming:
        if msg is None:
            continue
        cell_kind += msg["kinds"]
        cell_conn += list(msg["conn"])
        cell_g += list(msg["gcid"])
        for parts, t in zip(cell_t, msg["tags"]):
            parts.append(t)
        own_cell += [False] * len(msg["gcid"])
        vg.append(msg["gids"]); vp.append(msg["pts"]); vf.append(msg["fixed"]); vo.append(msg["owner"])
    allg = np.concatenate(vg)
    gids, first = np.unique(allg, return_index=True)
    pts = np.ascontiguousarray(np.concatenate(vp)[first])
    fixed = np.concatenate(vf)[first]
    owner = np.concatenate(vo)[first]
    order = np.argsort(np.asarray(cell_g, dtype=np.int64), kind="stable")
    cell_g_arr = np.asarray(cell_g, dtype=np.int64)[order]
    all_names = list(dict.fromkeys(cell_kind)) if cell_kind else []
    kind_ids = np.asarray([all_names.index(cell_kind[i]) for i in order], dtype=np.int64)
    conn_sorted = [np.searchsorted(gids, cell_conn[i]) for i in order]
    sizes = np.asarray([len(c) for c in conn_sorted], dtype=np.int64)
    loff = np.zeros(len(sizes) + 1, dtype=np.int64)
    np.cumsum(sizes, out=loff[1:])
    lnodes = np.concatenate(conn_sorted) if conn_sorted else np.zeros(0, dtype=np.int64)
    lblocks = _runs(kind_ids, all_names, loff, lnodes, np.arange(len(order)), np.arange(len(gids)))
    owned = owner == rank
    # Who holds copies of my vertices: every rank tells the owners which of their vertices it holds.
    copies = [gids[(owner == q) & ~owned] for q in range(size)]
    held = _alltoall(comm, copies)
    all_send_g = np.unique(np.concatenate([h for h in held if h is not None and len(h)] or [np.zeros(0, np.int64)]))
    all_plan = Plan()
    for q, h in enumerate(held):
        if q != rank and len(h):
            all_plan.send[q] = np.searchsorted(all_send_g, np.sort(h)).astype(np.int64)
    cop = np.flatnonzero(~owned)
    cop = cop[np.lexsort((gids[cop], owner[cop]))]
    for p in np.unique(owner[cop]):
        lo, hi = np.searchsorted(owner[cop], [p, p + 1])
        all_plan.recv[int(p)] = (int(lo), int(hi - lo))
    all_send = np.searchsorted(gids, all_send_g).astype(np.uint32)
    all_recv = cop.astype(np.uint32)
    piece = Piece(rank=rank, n_ranks=size, global_ids=gids.astype(np.uint64), points=pts, blocks=lblocks,
                  cell_ids=cell_g_arr, fixed=fixed, owned=owned, owned_cells=np.asarray(own_cell)[order],
                  colours=np.zeros(len(gids), dtype=np.uint32), n_colours=0, owner=owner.astype(np.int32),
                  send=[], recv=[], plans=[], all_send=all_send, all_recv=all_recv, all_plan=all_plan)
    piece.regions = regions_of_keys([np.concatenate(parts)[order] for parts in cell_t])
    colour_piece(comm, piece)
    info = dict(mesh=mesh, sources=sources, gid_file=gid_file, axis=axis, value=value, dim_in=dim_in,
                pts_file=pts_file, n_file_cells=m_file)
    return piece, info


def colour_piece(comm: Any, piece: Piece) -> None:
    """The global colouring of a piece's vertices (distributed Jones--Plassmann) and the
    per-colour send / recv lists and plans."""
    from .comm import MpiComm

    pc = MpiComm(comm, [], piece.all_plan)
    off, nb = vertex_graph(piece.n_local, piece.blocks)
    col = jones_plassmann(off, nb, piece.global_ids, piece.owned,
                          exchange=lambda c: pc.exchange_all(c, piece.all_send, piece.all_recv),
                          any_left=lambda n: comm.allreduce(int(n)) > 0)
    n_colours = comm.allreduce(int(col.max()) + 1 if len(col) else 0, op=_max_op())
    piece.colours = col.astype(np.uint32)
    piece.n_colours = n_colours
    send_g = piece.all_send
    plans, send, recv = [], [], []
    for c in range(n_colours):
        s_mask = piece.colours[send_g] == c
        send.append(send_g[s_mask].astype(np.uint32))
        position = np.cumsum(s_mask) - 1  # index in the colour's send list
        plan = Plan()
        for q, rows in piece.all_plan.send.items():
            keep = rows[s_mask[rows]]
            if len(keep):
                plan.send[q] = position[keep].astype(np.int64)
        r_all = piece.all_recv
        r_mask = piece.colours[r_all] == c
        recv.append(r_all[r_mask].astype(np.uint32))
        start = 0
        for p, (lo, cnt) in sorted(piece.all_plan.recv.items()):
            k = int(np.count_nonzero(r_mask[lo:lo + cnt]))
            if k:
                plan.recv[p] = (start, k)
            start += k
        plans.append(plan)
    piece.send, piece.recv, piece.plans = send, recv, plans


def _max_op() -> Any:
    from mpi4py import MPI

    return MPI.MAX


def smooth_pvtu(input: str, output: str, *, method: Optional[str] = None, measure: Optional[str] = None,
                criterion: Any = None, sweeps: int = _api.DEFAULT_SWEEPS, tol: float = _api.DEFAULT_TOL,
                only_below: Optional[float] = None, allow_inverted: bool = False, seed: Optional[int] = None,
                boundary: str = "slide", surface_tolerance: Optional[float] = None, progress: Any = None,
                threads: Optional[int] = 1, comm: Any = None, joint: Optional[int] = None) -> Any:
    """:func:`qcsmooth.distributed.smooth_file` for ``.pvtu`` sets (collective)."""
    from ..io import write_mesh
    from .comm import MpiComm
    from .run import DistributedResult, _Interrupt, check_options, collective, local_mesh, piece_options, run_piece

    rank, size = comm.Get_rank(), comm.Get_size()
    t0 = time.perf_counter()
    out_path = Path(output)
    with _Interrupt() as stop:
        with collective(comm):
            if not str(input).lower().endswith(".pvtu") or not str(output).lower().endswith(".pvtu"):
                raise errors.InvalidOptionError("a .pvtu set is smoothed into a .pvtu set: give both INPUT and OUTPUT as .pvtu")
            if not out_path.parent.is_dir():
                raise MeshFileError(f"cannot write '{output}': directory '{out_path.parent}' does not exist")
            if Path(input).resolve() == out_path.resolve():
                raise errors.InvalidOptionError(f"OUTPUT '{output}' would overwrite the input; choose another file name")
            piece, info = read_piece(comm, input)
        kinds = sorted({k for k, d in piece.blocks if len(d)})
        with collective(comm):
            allk = sorted({k for ks in comm.allgather(kinds) for k in ks})
            m, crit, st = check_options(method, measure, criterion, sweeps, tol, only_below, boundary,
                                        surface_tolerance, allk)
            lmesh = local_mesh(piece, allow_inverted)
        # Orientation is decided per component by a vote: a piece decides on its part of a
        # component alone, which agrees with the whole's vote unless cells disagree.
        n_inv = comm.allreduce(len(dict(getattr(lmesh, "diagnostics", {})).get("inverted", [])))
        with collective(comm):
            if n_inv:
                raise errors.InvertedElementsError(
                    f"{n_inv} cell(s) of the set are inverted relative to their neighbours; with inverted cells, "
                    "smooth the mesh as one file (the pieces could orient their parts differently)")
        pycomm = MpiComm(comm, piece.plans, piece.all_plan)
        if joint is None:
            joint = _api.default_joint(m, allk, only_below)
        kw = piece_options(m, measure, crit, sweeps, tol, only_below, boundary, st, threads, seed, joint)
        t1 = time.perf_counter()
        with collective(comm):
            raw = run_piece(comm, piece, lmesh, pycomm, stop, progress, **kw)
        t_run = time.perf_counter() - t1
        new = np.asarray(lmesh.points(), dtype=np.float64)
        # Copies as their owners left them (the core's last exchange already did; cheap to be sure).
        new = np.column_stack([pycomm.exchange_all(new[:, k].copy(), piece.all_send, piece.all_recv)
                               for k in range(new.shape[1])])
        # This piece's file points, new positions.
        at = np.searchsorted(piece.global_ids.astype(np.int64), info["gid_file"])
        work = new[at]
        pts_file = info["pts_file"]
        if info["axis"] is not None:
            out_pts = pts_file.copy()
            keep = [k for k in range(3) if k != info["axis"]]
            out_pts[:, keep] = work
        else:
            out_pts = work
        moved = np.any(out_pts != pts_file, axis=1)
        own_file = piece.owned[at]
        disp = np.sqrt(((out_pts - pts_file) ** 2).sum(axis=1))
        stats = comm.allreduce(np.array([float(np.count_nonzero(moved & own_file)), float(own_file.sum()),
                                         float(info["n_file_cells"]), float(np.count_nonzero(piece.fixed & piece.owned))]))
        dmax = comm.allreduce(float(disp.max()) if len(disp) else 0.0, op=_max_op())
        margin = comm.gather([int(piece.global_ids[int(v)]) for v in raw.get("on_margin", [])], root=0)
        result = DistributedResult(rank=rank, size=size, bytes_sent=dict(pycomm.bytes_sent), calls=dict(pycomm.calls),
                                   n_local=piece.n_local, n_owned=int(piece.owned.sum()), seconds_setup=t1 - t0,
                                   seconds_run=t_run, sweep_log=list(getattr(pycomm, "sweep_log", [])),
                                   n_colours=piece.n_colours)
        tmpdir = comm.bcast(tempfile.mkdtemp(prefix=".qcsmooth-tmp-", dir=out_path.parent) if rank == 0 else None)
        try:
            with collective(comm):
                mesh = info["mesh"]
                piece_out = meshio.Mesh(out_pts, mesh.cells, point_data=dict(mesh.point_data),
                                        cell_data={k: list(v) for k, v in mesh.cell_data.items()},
                                        field_data=dict(mesh.field_data))
                write_mesh(Path(tmpdir) / _piece_name(out_path, rank), piece_out, file_format="vtu")
                if stop.hit:
                    raise stop.stop()
            with collective(comm):
                os.replace(Path(tmpdir) / _piece_name(out_path, rank), out_path.parent / _piece_name(out_path, rank))
            with collective(comm):
                if rank == 0:
                    pd = {k: np.asarray(v)[:1] for k, v in mesh.point_data.items()}
                    cd = {k: np.concatenate([np.asarray(b) for b in v])[:1] for k, v in mesh.cell_data.items()}
                    _write_text(out_path, pvtu_text([_piece_name(out_path, r) for r in range(size)], pd, cd))
        finally:
            comm.Barrier()
            if rank == 0:
                shutil.rmtree(tmpdir, ignore_errors=True)
        if rank == 0:
            sweeps_out = [dict(s) for s in raw.get("sweeps", [])]
            wb = float(raw.get("worst_before", float("nan")))
            result.report = SmoothReport(
                method=m, judged_by=str(raw.get("judged_by", "")), stop=str(raw.get("stop", "")), sweeps=sweeps_out,
                worst_before=wb, worst_after=float(sweeps_out[-1]["worst"]) if sweeps_out else wb,
                on_margin=sorted(v for mg in margin for v in mg), approximate=int(raw.get("approximate", 0)),
                domain=dict(raw["domain"]) if raw.get("domain") is not None else None, local=int(raw.get("local", 0)),
                joint=int(raw.get("joint", 0)), moved=int(stats[0]), max_displacement=float(dmax), n_vertices=int(stats[1]), n_cells=int(stats[2]),
                n_fixed=int(stats[3]), diagnostics={}, seconds=time.perf_counter() - t0,
                criterion=[list(c) for c in crit] if crit else None, measure=measure)
    return result


__all__ = ["split", "merge", "global_ids", "piece_paths", "pvtu_text", "read_piece", "colour_piece", "smooth_pvtu",
           "GLOBAL_IDS", "GLOBAL_CELL_IDS"]
