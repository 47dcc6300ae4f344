"""Mesh files through meshio: reading with one-line errors, atomic writing, fixed vertices.

* :func:`read_mesh` reads every format meshio reads; the format comes from the extension
  (an MSH 4.1 file in which only some entities are in physical groups, as gmsh saves with
  ``Mesh.SaveAll=1``, gets the physical tag 0, "none", on the cells of the others).
* :func:`write_mesh` writes every format meshio writes, chosen by the extension, atomically
  (refusing a mesh with cells the format cannot hold, e.g. STL, OFF and WKT for cells other
  than triangles, which their writers would drop; a ``.msh`` that meshio's MSH 4.1 writer cannot
  take -- several cell blocks without gmsh's node entities, or entities in no physical group --
  is written as MSH 2.2): the files are written into a temporary directory next to the target
  and then moved into place with :func:`os.replace` (each file of a multi-file format such as
  ``.node``/``.ele``), so a crash or Ctrl-C never leaves a partial output and never touches the
  input. An existing output keeps its permission bits, a symbolic link is written through (its
  target replaced, atomically), and a read-only existing output is refused.
* :func:`fixed_vertices` gathers the vertices that must not move: a point-data array named
  ``fixed`` (nonzero = fixed), a user-given file of vertex indices or point-data array, and the
  vertices of carried lower-dimensional cells.
"""

from __future__ import annotations

import codecs
import contextlib
import importlib.util
import io as _stdio
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
import warnings
from pathlib import Path
from typing import Iterator, Optional, Union

import meshio
import numpy as np

from .errors import IndexRangeError, MeshFileError, QcsmoothWarning, UnknownFormatError

PathLike = Union[str, "os.PathLike[str]"]

#: Name of the point-data array that marks fixed vertices (nonzero = fixed).
FIXED_ARRAY = "fixed"


def _ext_table() -> dict:
    return dict(getattr(meshio, "extension_to_filetypes", {}))


def _writers() -> dict:
    from meshio import _helpers  # the writer table is not exported

    return dict(getattr(_helpers, "_writer_map", {}))


def _readers() -> dict:
    from meshio import _helpers

    return dict(getattr(_helpers, "reader_map", {}))


def _formats_for(path: Path) -> list[str]:
    """meshio formats matching the extension(s) of ``path`` (longest compound suffix first)."""
    table = _ext_table()
    out: list[str] = []
    ext = ""
    for suffix in reversed(path.suffixes):
        ext = (suffix + ext).lower()
        for fmt in table.get(ext, []):
            if fmt not in out:
                out.insert(0, fmt)
    return out


def known_extensions(kind: str = "write") -> list[str]:
    """Sorted file extensions meshio can ``"read"`` or ``"write"``."""
    table = _ext_table()
    avail = _writers() if kind == "write" else _readers()
    return sorted(ext for ext, fmts in table.items() if any(f in avail for f in fmts))


def _unknown_format(path: Path, kind: str) -> UnknownFormatError:
    exts = known_extensions(kind)
    suffix = "".join(path.suffixes) or "(none)"
    if path.suffix.lower() == ".pvtu":
        return UnknownFormatError(
            f"'{path}' is a set of pieces (.pvtu), which distributed runs read and write: "
            "mpirun -n P qcsmooth smooth IN.pvtu OUT.pvtu --distributed")
    return UnknownFormatError(
        f"cannot tell the mesh format of '{path}' from its extension {suffix}; "
        f"known extensions: {' '.join(exts)}"
    )


def output_format(path: PathLike) -> str:
    """The meshio writer format for ``path``'s extension (raises :class:`UnknownFormatError`)."""
    p = Path(path)
    writers = _writers()
    for fmt in _formats_for(p):
        if fmt in writers:
            return fmt
    raise _unknown_format(p, "write")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    name = type(exc).__name__
    if not text:
        return name
    if len(text) > 300:
        text = text[:297] + "..."
    return text


_MARKUP = re.compile(r"\[/?[a-z ]+\]")
_MESSAGE_START = re.compile(r"^(Warning|Error|Info)\b")


@contextlib.contextmanager
def _meshio_chatter() -> Iterator[None]:
    """Captures what meshio prints or warns; re-issues it as :class:`QcsmoothWarning` if the
    block succeeds (when it fails, the exception says what matters)."""
    err, out = _stdio.StringIO(), _stdio.StringIO()
    caught: list = []
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            try:
                yield
            finally:
                caught.extend(rec)
    lines: list = []
    for ln in (err.getvalue() + out.getvalue()).splitlines():
        ln = ln.strip()
        if not ln:
            continue
        if lines and not _MESSAGE_START.match(_MARKUP.sub("", ln)):
            lines[-1] += " " + ln  # meshio's console wraps long messages
        else:
            lines.append(ln)
    # numpy's RuntimeWarnings inside readers are noise; keep what meshio means to say.
    lines += [" ".join(str(w.message).split()) for w in caught
              if not issubclass(w.category, (RuntimeWarning, DeprecationWarning, ResourceWarning))]
    for ln in lines:
        ln = re.sub(r"^(Warning|Error):\s*", "", _MARKUP.sub("", ln))
        warnings.warn(f"meshio: {ln}", QcsmoothWarning, stacklevel=3)


def _significant_lines(path: Path, limit: int = 2) -> list:
    """The first ``limit`` lines of a text file that are neither blank nor ``#`` comments."""
    out = []
    with open(path, "rb") as f:
        for raw in f:
            line = raw.strip()
            if line and not line.startswith(b"#"):
                out.append(line)
                if len(out) >= limit:
                    break
    return out


def _contains(path: Path, needle: bytes, chunk: int = 1 << 20) -> bool:
    """Whether the bytes of ``needle`` occur in the file (read chunk by chunk)."""
    tail = b""
    with open(path, "rb") as f:
        while True:
            block = f.read(chunk)
            if not block:
                return False
            if needle in tail + block:
                return True
            tail = block[-len(needle):]


def _cut_short(path: Path, fmt: str) -> Optional[str]:
    """Why a file of ``fmt`` ends before the part its meshio reader looks for without
    stopping at the end of the file (the OFF, PLY, TetGen and MDPA readers then read empty
    lines forever), or None. Only these cut-short headers are checked; the readers report
    the rest."""
    if fmt == "tetgen":
        for part in (path.with_suffix(".node"), path.with_suffix(".ele")):
            if part.exists() and not _significant_lines(part, 1):
                return f"'{part}' has no header line"
    elif fmt == "off":
        lines = _significant_lines(path, 2)
        if lines and lines[0].upper().endswith(b"OFF") and len(lines) < 2:
            return "the file ends after its first line (no vertex and face counts)"
    elif fmt == "ply":
        if not _contains(path, b"end_header"):
            return "the file ends inside its header (no end_header line)"
    elif fmt == "mdpa":
        for block in (b"Nodes", b"Elements", b"Conditions"):
            if _contains(path, b"Begin " + block) and not _contains(path, b"End " + block):
                return f"the file ends inside a 'Begin {block.decode()}' block"
    return None


def read_mesh(path: PathLike) -> meshio.Mesh:
    """Reads a mesh file with meshio (format from the extension).

    Raises :class:`~qcsmooth.MeshFileError` with a one-line message when the file is missing,
    unreadable or malformed, :class:`~qcsmooth.UnknownFormatError` for an unknown extension.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise MeshFileError(f"expected a file name, got {type(path).__name__}")
    p = Path(path)
    if not p.exists():
        raise MeshFileError(f"no such file: '{p}'")
    if p.is_dir():
        raise MeshFileError(f"'{p}' is a directory, not a mesh file")
    if not os.access(p, os.R_OK):
        raise MeshFileError(f"cannot read '{p}': permission denied")
    readers = _readers()
    formats = [f for f in _formats_for(p) if f in readers]
    if not formats:
        raise _unknown_format(p, "read")
    if "tetgen" in formats:
        partner = p.with_suffix(".ele" if p.suffix.lower() == ".node" else ".node")
        if not partner.exists():
            raise MeshFileError(f"'{p}' needs its companion file '{partner}'")
    if p.stat().st_size == 0:
        raise MeshFileError(f"cannot read '{p}': the file is empty")
    for fmt in formats:
        cut = _cut_short(p, fmt)
        if cut:
            raise MeshFileError(f"cannot read '{p}' ({fmt}: {cut})")
    problems = []
    for fmt in formats:
        try:
            with _meshio_chatter():
                return meshio.read(str(p), file_format=fmt)
        except (KeyboardInterrupt, MemoryError):
            raise
        except SystemExit:
            problems.append(f"{fmt}: unreadable")
        except ModuleNotFoundError as exc:
            problems.append(f"{fmt}: {_needs_module(exc)}")
        except BaseException as exc:  # meshio raises anything from KeyError to struct.error
            if fmt == "gmsh" and _PARTIAL_PHYSICAL in str(exc):
                return _read_gmsh_partial_physicals(p)
            problems.append(f"{fmt}: {_one_line(exc)}")
    raise MeshFileError(f"cannot read '{p}' ({'; '.join(problems)})")


def _needs_module(exc: ModuleNotFoundError) -> str:
    """What a format needs when meshio's reader or writer failed to import a module."""
    name = (exc.name or "").split(".")[0] or _one_line(exc)
    return f"the format needs the Python package {name} (pip install {name})"


#: What meshio says when an MSH 4.1 file has physical groups on only some of its entities.
_PARTIAL_PHYSICAL = "Incompatible cell data 'gmsh:physical'"
_GMSH41_LOCK = threading.Lock()


def _read_gmsh_partial_physicals(p: Path) -> meshio.Mesh:
    """Reads an MSH 4.1 file in which only some entities are in physical groups (gmsh's
    ``Mesh.SaveAll=1``): meshio's reader gives ``gmsh:physical`` to those entities' cell blocks
    only, which its Mesh refuses. The entities in no physical group get the tag 0 (MSH 2.2's
    "no physical group"), so that every block has one."""
    try:
        from meshio.gmsh import _gmsh41
        original = _gmsh41._read_entities
    except (ImportError, AttributeError):
        original = None

    def read_entities(*args, **kwargs):
        physical_tags, bounding = original(*args, **kwargs)
        for by_tag in physical_tags:
            for tag, tags in list(by_tag.items()):
                if len(tags) == 0:
                    by_tag[tag] = [0]
        return physical_tags, bounding

    mesh = None
    if original is not None:
        with _GMSH41_LOCK:
            _gmsh41._read_entities = read_entities
            try:
                with _meshio_chatter():
                    mesh = meshio.read(str(p), file_format="gmsh")
            except (KeyboardInterrupt, MemoryError):
                raise
            except BaseException:
                mesh = None
            finally:
                _gmsh41._read_entities = original
    if mesh is None:
        raise MeshFileError(f"cannot read '{p}' (gmsh: only some of its entities are in physical groups, as gmsh "
                            "saves with Mesh.SaveAll=1, and meshio cannot read that; save it again without "
                            "Mesh.SaveAll, or with every entity in a physical group)")
    return mesh


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Delays Ctrl-C and SIGTERM until the block is done (only in the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    hit = []

    def handler(signum, frame):  # noqa: ARG001
        hit.append(signum)

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except (ValueError, OSError):
        yield
        return
    previous_term = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
        if signal.SIGTERM in hit:
            if callable(previous_term):
                previous_term(signal.SIGTERM, None)  # the CLI's handler raises
            else:
                signal.raise_signal(signal.SIGTERM)
        if hit:
            raise KeyboardInterrupt


def _writable(mesh: meshio.Mesh, fmt: Optional[str] = None) -> meshio.Mesh:
    """A new :class:`meshio.Mesh` with ``mesh``'s arrays, as ``fmt``'s writer can take them
    (meshio's VTK and VTU writers turn the cell sets of the mesh they are given into cell data:
    ``mesh`` is never handed to them):

    * boolean data arrays as uint8 (meshio reads VTK 'bit' arrays as bool but no writer takes
      them back);
    * gmsh's ``gmsh:bounding_entities`` (entity tags, not cell indices) only for MSH 4.1, whose
      writer reads them (the VTK and VTU writers' conversion of cell sets to cell data failed on
      them or wrote nonsense);
    * for MSH 2.2, physical and geometrical tags 0 (its "none") where the mesh has none;
    * for Medit, without integer arrays of several columns (its writer takes the first integer
      array as the one reference it writes and fails on rows, e.g. on the gmsh:dim_tags of every
      mesh read from MSH 4.1; a warning names them);
    * for TetGen, whole-number float cell data as integers (its .ele attributes are read as
      integers);
    * for legacy VTK, point data of two columns with a third column of zeros (what its writer
      appends anyway, with a warning for every gmsh:dim_tags of a mesh read from MSH 4.1);
    * every array in the machine's byte order (legacy VTK files are big-endian)."""

    def fix(a):
        a = native(a)
        return a.astype(np.uint8) if a.dtype == bool else a

    def native(a):
        # (legacy VTK files are big-endian: several writers look dtypes up in tables of
        # native ones, e.g. PLY's and Medit's)
        a = np.asarray(a)
        return a.astype(a.dtype.newbyteorder("=")) if not a.dtype.isnative else a

    def multi_int(blocks):
        return any(np.asarray(b).dtype.kind in "iub" and np.asarray(b).ndim > 1 for b in blocks)

    drop_points, drop_cells = set(), set()
    cast_cells = set()
    if fmt == "tetgen":
        # Cell attributes are read back as integers (check_writable refused fractional ones).
        cast_cells = {k for k, v in mesh.cell_data.items() if any(np.asarray(b).dtype.kind == "f" for b in v)}
    if fmt == "medit":
        drop_points = {k for k, v in mesh.point_data.items() if multi_int([v])}
        drop_cells = {k for k, v in mesh.cell_data.items() if multi_int(v)}
        for k in sorted(drop_points) + sorted(drop_cells):
            warnings.warn(f"Medit holds one integer reference per vertex and cell: the array '{k}' of several "
                          "columns is not written", QcsmoothWarning, stacklevel=4)
    cell_data = {k: [fix(b).astype(np.int64) if k in cast_cells else fix(b) for b in v]
                 for k, v in mesh.cell_data.items() if k not in drop_cells}
    cell_sets = dict(getattr(mesh, "cell_sets", None) or {})
    if fmt != "gmsh" or len(cell_sets.get(_BOUNDING, ())) != len(mesh.cells):
        cell_sets.pop(_BOUNDING, None)
    if fmt == "gmsh22":
        for tag in ("gmsh:physical", "gmsh:geometrical"):
            if tag not in cell_data:
                cell_data[tag] = [np.zeros(len(b.data), dtype=np.int32) for b in mesh.cells]
    def pad(a):
        if fmt == "vtk" and a.ndim == 2 and a.shape[1] == 2:
            return np.column_stack([a, np.zeros(len(a), dtype=a.dtype)])
        return a

    def block(b):
        d = native(b.data)
        if fmt == "ply" and d.dtype.kind in "iu" and d.dtype.itemsize > 4 and (d.size == 0 or d.max() < 2**31):
            d = d.astype(np.int32)  # (what its writer casts to, with a warning)
        return b if d is b.data else meshio.CellBlock(b.type, d, tags=b.tags)

    cells = [block(b) for b in mesh.cells]
    return meshio.Mesh(
        native(mesh.points),
        cells,
        point_data={k: pad(fix(v)) for k, v in mesh.point_data.items() if k not in drop_points},
        cell_data=cell_data,
        field_data=mesh.field_data,
        point_sets=dict(getattr(mesh, "point_sets", None) or {}),
        cell_sets=cell_sets,
        gmsh_periodic=getattr(mesh, "gmsh_periodic", None),
    )


#: The cell set of meshio's MSH 4.1 reader that holds each block's bounding entities.
_BOUNDING = "gmsh:bounding_entities"


def _gmsh41_can_write(mesh: meshio.Mesh) -> bool:
    """Whether meshio's MSH 4.1 writer writes ``mesh`` as it is: one cell block, or gmsh's node
    entities (gmsh:dim_tags, what meshio reads from MSH 4.1) with a nonzero physical tag and a
    geometrical tag for every block and one block per entity (its writer needs a physical group
    on every entity it writes, and would turn the tag 0 into a physical group 0)."""
    if "gmsh:dim_tags" not in mesh.point_data:
        return len(mesh.cells) <= 1
    phys, geom = mesh.cell_data.get("gmsh:physical"), mesh.cell_data.get("gmsh:geometrical")
    if phys is None or geom is None or len(phys) != len(mesh.cells) or len(geom) != len(mesh.cells):
        return False
    seen = set()
    for block, ph, ge in zip(mesh.cells, phys, geom):
        ph, ge = np.asarray(ph).ravel(), np.asarray(ge).ravel()
        if not len(block.data) or len(ph) != len(block.data) or np.any(ph == 0) or len(np.unique(ge)) != 1:
            return False
        key = (block.dim, int(ge[0]))
        if key in seen:
            return False
        seen.add(key)
    return True


_SOLIDS = ("tetra", "hexahedron", "wedge", "pyramid")

#: meshio formats whose writers keep only some cell kinds and drop the others with at most a
#: warning, or fail on them (a tetrahedral mesh written as STL, OFF, PLY or WKT has no cells at
#: all, a triangle mesh written as TetGen's .node/.ele neither, PLY writes vertex and line cells
#: as faces of one and two vertices): the cell kinds each keeps. A mesh with other cells, also
#: the vertex and line cells a gmsh file carries, is refused.
KEPT_CELLS = {
    "stl": ("triangle",),
    "off": ("triangle",),
    "wkt": ("triangle",),
    "ply": ("triangle", "quad"),
    "obj": ("triangle", "quad"),
    "tetgen": ("tetra",),
    "flac3d": _SOLIDS,
    "dolfin-xml": ("triangle", "tetra"),  # one of them
}

#: meshio formats whose writers drop (or fail on) these cell kinds and keep the others.
LACKED_CELLS = {
    "medit": ("vertex",),
    "abaqus": ("vertex",),
    "ugrid": ("vertex", "line"),
    "tecplot": ("vertex",),
}

#: meshio formats whose writers drop point data, and those that drop cell data (measured by
#: writing and reading back; each keeps its own tags, such as ``su2:tag``; Medit's one
#: reference per vertex and cell is dealt with where its data are prepared).
DROPS_POINT_DATA = frozenset({"obj", "abaqus", "stl", "off", "su2", "flac3d", "nastran", "mdpa", "wkt"})
DROPS_CELL_DATA = frozenset({"obj", "abaqus", "stl", "off", "su2", "flac3d", "nastran", "mdpa", "wkt", "ply",
                             "avsucd"})


def _warn_dropped_data(path: PathLike, mesh: meshio.Mesh, fmt: str) -> None:
    """Warns when ``fmt`` holds no point (cell) data and ``mesh`` has some: meshio drops
    them without a word."""
    own = (f"{fmt}:", "gmsh:", "medit:", "obj:", "su2:", "avsucd:")
    for what, drops, names in (("point", DROPS_POINT_DATA, getattr(mesh, "point_data", None) or {}),
                               ("cell", DROPS_CELL_DATA, getattr(mesh, "cell_data", None) or {})):
        lost = sorted(str(k) for k in names if not str(k).startswith(own))
        if fmt in drops and lost:
            why = (" (its vertices would move if the file were smoothed again)" if what == "point" and "fixed" in lost
                   else "")
            warnings.warn(f"'{path}': the {fmt} format holds no {what} data; not written: {', '.join(lost)}{why}",
                          QcsmoothWarning, stacklevel=3)


#: Formats whose readers and writers need a Python package meshio does not install.
NEEDED_MODULES = {"xdmf": "h5py", "h5m": "h5py", "med": "h5py", "hmf": "h5py", "cgns": "h5py",
                  "exodus": "netCDF4"}

_OTHER_FORMATS = "choose another format (.vtk, .vtu, .msh, ...)"


def _counts(kinds: dict) -> str:
    items = [f"{n} {k}" for k, n in kinds.items()]
    return (", ".join(items[:-1]) + " and " + items[-1] if len(items) > 1 else items[0]) + " cells"


def _check_cells(path: PathLike, mesh: meshio.Mesh, fmt: str) -> None:
    """Raises :class:`MeshFileError` when ``fmt``'s writer would drop, or fail on, some of
    ``mesh``'s cells."""
    present: dict = {}
    for block in mesh.cells:
        if len(block.data):
            present[block.type] = present.get(block.type, 0) + len(block.data)
    kept, holds, note = KEPT_CELLS.get(fmt), "the format holds", ""
    if fmt == "su2":
        # meshio's SU2 writer takes the solids (3D points) or triangles and quads (2D points) as
        # the mesh and fails on the boundary cells it would write next to them.
        planar = np.ndim(mesh.points) == 2 and np.shape(mesh.points)[1] == 2
        kept = ("triangle", "quad") if planar else _SOLIDS
        holds = "meshio's SU2 writer takes"
        note = (" (of a mesh with 2D points)" if planar
                else " (of a mesh with 3D points; triangle and quad cells with 2D points)")
    if kept is not None:
        lost = {k: n for k, n in present.items() if k not in kept}
        if lost:
            kinds = " and ".join([", ".join(kept[:-1]), kept[-1]] if len(kept) > 1 else kept)
            raise MeshFileError(f"cannot write '{path}' as {fmt}: {holds} {kinds} cells only{note}, and the mesh has "
                                f"{_counts(lost)}; {_OTHER_FORMATS}")
    lacked = LACKED_CELLS.get(fmt, ())
    lost = {k: n for k, n in present.items() if k in lacked}
    if lost:
        raise MeshFileError(f"cannot write '{path}' as {fmt}: the format, as meshio writes it, holds no "
                            f"{' or '.join(lacked)} cells, and the mesh has {_counts(lost)}; {_OTHER_FORMATS}")
    if fmt == "dolfin-xml" and len(present) > 1:
        raise MeshFileError(f"cannot write '{path}' as {fmt}: the format holds one kind of cells, and the mesh has "
                            f"{_counts(present)}; {_OTHER_FORMATS}")
    if fmt == "tecplot":
        dims = {getattr(b, "dim", None) for b in mesh.cells if len(b.data)}
        if len(dims) > 1:
            raise MeshFileError(f"cannot write '{path}' as {fmt}: the format, as meshio writes it, holds cells of one "
                                f"dimension only, and the mesh has {_counts(present)}; {_OTHER_FORMATS}")


def _check_tetgen_data(path: PathLike, mesh: meshio.Mesh) -> None:
    """TetGen files hold one number per vertex or cell and attribute, and meshio reads the cell
    attributes back as integers: arrays of several columns, or cell data with fractional
    values, are refused (meshio's writer failed on the first and wrote an .ele it could not
    read back for the second)."""
    for what, data in (("point", {k: [v] for k, v in mesh.point_data.items()}), ("cell", mesh.cell_data)):
        for k, v in data.items():
            if any(np.asarray(b).ndim > 1 for b in v):
                raise MeshFileError(f"cannot write '{path}' as tetgen: {what} data '{k}' has several columns, and "
                                    ".node/.ele hold one number per attribute; choose another format (.vtu, .vtk, ...)")
    for k, v in mesh.cell_data.items():
        blocks = [np.asarray(b) for b in v]
        if any(b.dtype.kind == "f" for b in blocks) and not all(
                np.all(np.isfinite(b)) and np.all(b == np.round(b)) for b in blocks if b.dtype.kind == "f"):
            raise MeshFileError(f"cannot write '{path}' as tetgen: cell data '{k}' has fractional values, and .ele "
                                "attributes are read as integers; choose another format (.vtu, .vtk, ...)")


def _real(path: Path) -> Path:
    """``path`` with its symbolic links resolved (a dangling link: the file it names)."""
    return Path(os.path.realpath(path))


def _check_targets(path: PathLike) -> None:
    """Raises :class:`MeshFileError` when a file a write to ``path`` would replace exists and is
    read-only (no write permission bit, or none for this user), as ``cp`` or a shell
    redirection would fail (and as root too: the file says it must not change)."""
    for t in companion_files(path):
        real = _real(t)
        try:
            st = os.stat(real)
        except OSError:
            continue
        if not stat.S_ISREG(st.st_mode):
            continue
        if not os.access(real, os.W_OK) or not st.st_mode & 0o222:
            raise MeshFileError(f"cannot write '{t}': permission denied (the existing file is read-only; make it "
                                "writable or choose another file name)")


def check_writable(path: PathLike, mesh: meshio.Mesh, file_format: Optional[str] = None) -> None:
    """Raises :class:`MeshFileError` when ``mesh`` cannot be written to ``path``: when the
    format cannot hold ``mesh``'s cells (a quad or tetrahedral mesh written as STL, OFF or WKT,
    vertex or line cells in any of them or in PLY, a triangle or quad mesh, or the triangles
    next to tetrahedra, as TetGen's .node/.ele, ... would lose them: meshio only warns, or says
    nothing; see :data:`KEPT_CELLS` and :data:`LACKED_CELLS`), when the format needs a Python
    package that is not installed (:data:`NEEDED_MODULES`), or when an existing output file is
    read-only."""
    fmt = file_format or output_format(path)
    module = NEEDED_MODULES.get(fmt)
    if module and importlib.util.find_spec(module) is None:
        raise MeshFileError(f"cannot write '{path}' as {fmt}: the format needs the Python package {module} "
                            f"(pip install {module})")
    if fmt == "tetgen":
        _check_tetgen_data(path, mesh)
    _check_cells(path, mesh, fmt)
    _check_targets(path)


def write_mesh(path: PathLike, mesh: meshio.Mesh, file_format: Optional[str] = None) -> list[Path]:
    """Writes ``mesh`` to ``path`` atomically; returns the files written.

    The format comes from the extension unless ``file_format`` (a meshio format name) is given.
    Boolean point or cell data are written as uint8.
    Everything is first written into a temporary directory inside the target directory; the
    files are then moved into place with :func:`os.replace`. If writing fails or is
    interrupted, the temporary directory is removed and no target file is created or changed.
    A file that is replaced keeps its permission bits; a symbolic link is written through (the
    file it points to is replaced, atomically, and the link stays); a read-only existing file is
    refused (:class:`MeshFileError`).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise MeshFileError(f"expected a file name, got {type(path).__name__}")
    if not (hasattr(mesh, "points") and hasattr(mesh, "cells")):
        raise MeshFileError(f"cannot write '{path}': expected a meshio.Mesh, got {type(mesh).__name__}")
    p = Path(path)
    fmt = file_format or output_format(p)
    check_writable(p, mesh, fmt)
    if fmt == "gmsh" and not _gmsh41_can_write(mesh):
        # meshio's MSH 4.1 writer needs the nodes' entities (what it reads from MSH 4.1 files)
        # for more than one cell block, and a physical group on every entity; MSH 2.2 holds
        # every block, tag and data array without.
        fmt = "gmsh22"
        check_back = True
    else:
        # meshio's TetGen reader takes the cell attributes for integers (a float written by
        # its writer made the .ele unreadable), and its UGRID writer puts numpy 2's reprs of
        # the counts into the header: read the files back before they replace anything.
        check_back = fmt in ("tetgen", "ugrid")
    parent = p.parent if str(p.parent) else Path(".")
    real_parent = _real(p).parent
    if not parent.is_dir():
        raise MeshFileError(f"cannot write '{p}': directory '{parent}' does not exist")
    if not real_parent.is_dir():
        raise MeshFileError(f"cannot write '{p}': it is a symbolic link into a missing directory '{real_parent}'")
    if p.is_dir():
        raise MeshFileError(f"cannot write '{p}': it is a directory")
    _warn_dropped_data(p, mesh, fmt)
    writable = _writable(mesh, fmt)
    try:
        tmpdir = Path(tempfile.mkdtemp(prefix=".qcsmooth-tmp-", dir=real_parent))
    except OSError as exc:
        raise MeshFileError(f"cannot write into '{real_parent}': {exc.strerror or _one_line(exc)}") from None
    try:
        try:
            with _meshio_chatter():
                meshio.write(str(tmpdir / p.name), writable, file_format=fmt)
        except (KeyboardInterrupt, MemoryError):
            raise
        except ModuleNotFoundError as exc:
            raise MeshFileError(f"cannot write '{p}' as {fmt}: {_needs_module(exc)}") from None
        except OSError as exc:
            raise MeshFileError(f"cannot write '{p}': {exc.strerror or _one_line(exc)}") from None
        except meshio.WriteError as exc:  # meshio's own words
            raise MeshFileError(f"cannot write '{p}' as {fmt}: {_one_line(exc)}") from None
        except BaseException as exc:
            name, text = type(exc).__name__, _one_line(exc)
            detail = name if text == name else f"{name}: {text}"
            raise MeshFileError(f"cannot write '{p}' as {fmt}: meshio's writer failed on this mesh ({detail}); "
                                f"{_OTHER_FORMATS}") from None
        produced = sorted(tmpdir.iterdir())
        if not produced:
            raise MeshFileError(f"cannot write '{p}' as {fmt}: the writer produced no file")
        if fmt in _STAMPED:
            _drop_stamp(tmpdir / p.name)
        if check_back:
            _reads_back(p, tmpdir / p.name, mesh, fmt)
        targets = [parent / f.name for f in produced]
        reals = [_real(t) for t in targets]
        for t, r in zip(targets, reals):
            if r.is_dir():
                raise MeshFileError(f"cannot write '{t}': it is a directory")
        moves, copies = [], []
        try:
            for f, r in zip(produced, reals):
                if r.parent != tmpdir.parent:  # a link into another directory: stage a copy there
                    fd, name = tempfile.mkstemp(prefix=".qcsmooth-tmp-", dir=r.parent)
                    os.close(fd)
                    copies.append(Path(name))
                    shutil.copyfile(f, name)
                    f = Path(name)
                _set_mode(f, r)
                moves.append((f, r))
            with _sigint_deferred():
                for f, r in moves:
                    os.replace(f, r)
        finally:
            for c in copies:
                with contextlib.suppress(OSError):
                    c.unlink()
        return targets
    except OSError as exc:
        raise MeshFileError(f"cannot write '{p}': {exc.strerror or _one_line(exc)}") from None
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def _set_mode(f: Path, target: Path) -> None:
    """Gives the new file ``f`` the permission bits (and, where allowed, the owner and group)
    of the file ``target`` it replaces, or the default mode of a new file."""
    try:
        st = os.stat(target)
    except OSError:
        st = None
    with contextlib.suppress(OSError):
        if st is not None and stat.S_ISREG(st.st_mode):
            if hasattr(os, "chown"):
                with contextlib.suppress(OSError):
                    os.chown(f, st.st_uid, st.st_gid)
            os.chmod(f, stat.S_IMODE(st.st_mode) & 0o777)
        else:
            os.chmod(f, _default_mode())


#: Formats whose meshio writers put the time of writing into a comment line of the header
#: (PLY's ``comment Created by meshio vX, <time>``, OBJ's ``# Created by meshio vX, <time>``).
_STAMPED = ("ply", "obj")


def _drop_stamp(path: Path) -> None:
    """Removes the time from the "Created by meshio" comment of a PLY or OBJ header, so that the
    same mesh gives the same bytes (a binary PLY's header is text too, up to ``end_header``)."""
    data = path.read_bytes()
    head = data[:4096]
    fixed = re.sub(rb"^((?:comment|#) Created by meshio[^,\r\n]*), [^\r\n]*", rb"\1", head, count=1, flags=re.M)
    if fixed != head:
        path.write_bytes(fixed + data[4096:])


def _reads_back(p: Path, written: Path, mesh: meshio.Mesh, fmt: str) -> None:
    """Raises :class:`MeshFileError` unless ``written`` reads back with ``mesh``'s cells
    (meshio's MSH 2.2 reader fails on cell data of blocks in some orders, its TetGen reader on
    cell attributes that are not integers)."""
    read_fmt = "gmsh" if fmt == "gmsh22" else fmt
    try:
        if _cut_short(written, read_fmt):
            raise MeshFileError("cut short")  # its reader would not return
        with warnings.catch_warnings(), contextlib.redirect_stderr(_stdio.StringIO()), \
                contextlib.redirect_stdout(_stdio.StringIO()):
            warnings.simplefilter("ignore")
            back = meshio.read(str(written), file_format=read_fmt)
        ok = sum(len(b.data) for b in back.cells) == sum(len(b.data) for b in mesh.cells)
    except (KeyboardInterrupt, MemoryError):
        raise
    except BaseException:
        ok = False
    if not ok:
        raise MeshFileError(f"cannot write '{p}' as {fmt}: meshio cannot write these cell blocks and their data "
                            "so that they read back; choose another format (.vtu, .vtk, ...)")


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def companion_files(path: PathLike) -> list[Path]:
    """The files a write to ``path`` creates or replaces (both files for .node/.ele)."""
    p = Path(path)
    try:
        fmt = output_format(p)
    except UnknownFormatError:
        return [p]
    if fmt == "tetgen":
        return [p.with_suffix(".node"), p.with_suffix(".ele")]
    return [p]


def _flags_from_array(values: np.ndarray, n: int, name: str) -> np.ndarray:
    a = np.asarray(values)
    if a.shape[0] != n:
        raise MeshFileError(f"point-data array '{name}' has {a.shape[0]} entries for {n} vertices")
    a = a.reshape(n, -1)
    if a.dtype.kind not in "biuf":
        raise MeshFileError(f"point-data array '{name}' is not numeric (dtype {a.dtype})")
    return np.any(a != 0, axis=1)


def read_index_file(path: PathLike, n_vertices: int) -> np.ndarray:
    """Vertex indices from a text file: integers separated by blanks, commas or newlines,
    ``#`` starts a comment. Returns a bool mask of length ``n_vertices``."""
    p = Path(path)
    try:
        raw = p.read_bytes()
        # A byte-order mark (a UTF-8 file saved by Notepad, UTF-16 from PowerShell's '>')
        # tells the encoding; otherwise UTF-8.
        utf16 = raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE))
        text = raw.decode("utf-16" if utf16 else "utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise MeshFileError(f"cannot read fixed-vertex file '{p}': {getattr(exc, 'strerror', None) or _one_line(exc)}") from None
    ids = []
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0]
        for tok in re.split(r"[\s,;]+", line.strip()):
            if not tok:
                continue
            try:
                ids.append(int(tok))
            except ValueError:
                raise MeshFileError(f"{p}:{lineno}: '{tok}' is not a vertex index") from None
    flags = np.zeros(n_vertices, dtype=bool)
    for i in ids:
        if i < 0 or i >= n_vertices:
            raise IndexRangeError(f"fixed vertex {i} in '{p}' is out of range (the mesh has {n_vertices} vertices)")
        flags[i] = True
    return flags


def fixed_vertices(mesh: meshio.Mesh, spec: Optional[PathLike] = None) -> np.ndarray:
    """Bool mask (n,) of vertices the user asked to keep fixed.

    The union of: the point-data array named ``fixed`` if present (nonzero = fixed), and
    ``spec`` if given -- a text file of vertex indices (:func:`read_index_file`) or the name of
    another point-data array. The boundary, and vertices of carried lower-dimensional cells,
    are fixed by :func:`qcsmooth.smooth_mesh` in any case.
    """
    n = len(mesh.points)
    flags = np.zeros(n, dtype=bool)
    if FIXED_ARRAY in mesh.point_data:
        flags |= _flags_from_array(mesh.point_data[FIXED_ARRAY], n, FIXED_ARRAY)
    if spec is not None:
        s = str(spec)
        if os.path.isfile(s):
            flags |= read_index_file(s, n)
        elif s in mesh.point_data:
            flags |= _flags_from_array(mesh.point_data[s], n, s)
        else:
            arrays = ", ".join(sorted(mesh.point_data)) or "none"
            raise MeshFileError(
                f"--fixed '{s}': no such file, and the mesh has no point-data array of that name (arrays: {arrays})"
            )
    return flags
