"""Distributed runs (qcsmooth.distributed) on input they must refuse or stop on: a progress
callback that raises, the GlobalIds of a .pvtu set that are not each vertex's index in the
whole mesh, errors found before MPI starts; and the cell data a .pvtu set carries through
split and merge."""

from __future__ import annotations

import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

from conftest import grid_tri
from test_distributed import HERE, mixed_grid, mpirun, needs_engine, needs_mpi, tri_file
from qcsmooth.errors import MeshFileError

pytest.importorskip("pymetis")


def _set(tmp_path, name, n=6, pieces=2):
    """A perturbed triangle grid as the .pvtu set NAME.pvtu of PIECES pieces."""
    from qcsmooth.distributed import pvtu

    pts, t = grid_tri(n, 0.25, 3)
    pvtu.split(meshio.Mesh(pts, [("triangle", t)]), str(tmp_path / f"{name}.pvtu"), pieces)
    return tmp_path / f"{name}.pvtu"


def _edit_piece(path, rank, edit):
    """Rewrites piece RANK of the set PATH with ``edit(mesh)`` applied (in place)."""
    f = path.parent / f"{path.stem}_{rank}.vtu"
    m = meshio.read(f)
    edit(m)
    meshio.write(f, m, file_format="vtu")


def _shared_vertex(path):
    """A global id held by both pieces of a two-piece set, with its point index in piece 1."""
    g0 = meshio.read(path.parent / f"{path.stem}_0.vtu").point_data["GlobalIds"]
    g1 = meshio.read(path.parent / f"{path.stem}_1.vtu").point_data["GlobalIds"]
    shared = np.intersect1d(g0, g1)
    assert len(shared)
    return int(shared[0]), int(np.flatnonzero(g1 == shared[0])[0])


def _ids(m, new):
    m.point_data["GlobalIds"] = new(np.asarray(m.point_data["GlobalIds"]))


def _bad_sets(tmp_path):
    """Sets whose GlobalIds break the format's rules, each with the words its message has."""
    def negative(m):
        _ids(m, lambda g: np.r_[-5, g[1:]])

    def fractional(m):
        _ids(m, lambda g: g + 0.5)

    def repeated(m):
        _ids(m, lambda g: np.r_[g[0], g[0], g[2:]])

    def shifted(m):
        _ids(m, lambda g: g + 1000)

    out = []
    for name, edits, words in (("negative", {0: negative}, "negative 'GlobalIds' value (point 0: -5)"),
                               ("fractional", {0: fractional, 1: fractional}, "not whole numbers (point 0: 0.5)"),
                               ("repeated", {1: repeated}, "to two of its points (0 and 1)"),
                               ("gap", {0: shifted, 1: shifted}, "are not 0 to 48: the set has 49 vertices but its "
                                                                 "largest id is 1048")):
        p = _set(tmp_path, name)
        for rank, edit in edits.items():
            _edit_piece(p, rank, edit)
        out.append((p, words))
    p = _set(tmp_path, "moved")
    gid, at = _shared_vertex(p)

    def move(m):
        m.points[at, 0] += 0.01

    _edit_piece(p, 1, move)
    out.append((p, f"vertex {gid} ('GlobalIds') has different coordinates in pieces '{p.parent / 'moved_0.vtu'}'"))
    return out


def test_merge_refuses_global_ids_that_are_not_the_vertices_indices(tmp_path):
    from qcsmooth.distributed import pvtu

    for path, words in _bad_sets(tmp_path):
        with pytest.raises(MeshFileError) as info:
            pvtu.merge(str(path))
        assert words in str(info.value) and "\n" not in str(info.value), (path.name, str(info.value))


def test_global_ids_are_whole_numbers_of_any_type(tmp_path):
    from qcsmooth.distributed import pvtu

    g = pvtu.global_ids(np.array([[2.0], [0.0], [1.0]]), 3, "piece 'p'")
    assert g.dtype == np.int64 and g.tolist() == [2, 0, 1]
    assert pvtu.global_ids(np.array([3, 1], dtype=np.uint32), 2, "p").tolist() == [3, 1]
    for bad, words in ((np.array([0.0, np.nan]), "not whole numbers"), (np.array([1, 2]), "shape (2,) for 3 points"),
                       (np.array(["a", "b", "c"]), "of type <U1"),
                       (np.array([0, 2**63], dtype=np.uint64), "too large")):
        with pytest.raises(MeshFileError, match="GlobalIds"):
            pvtu.global_ids(bad, 3 if "3 points" in words or "type" in words else 2, "p")
    # A set whose ids are stored as (whole) floats merges as the integer one does.
    p = _set(tmp_path, "floats")
    for r in (0, 1):
        _edit_piece(p, r, lambda m: _ids(m, lambda g: g.astype(np.float64)))
    pts, t = grid_tri(6, 0.25, 3)
    back = pvtu.merge(str(p))
    assert np.array_equal(back.points[:, :2], pts) and np.array_equal(back.cells[0].data, t)


@needs_mpi
def test_a_run_refuses_bad_global_ids_on_every_rank(tmp_path):
    """Each rank reads its piece; whichever piece is wrong (or however two pieces disagree),
    every rank raises the same one-line MeshFileError and none hangs. A set of whole float ids
    is read."""
    sets = _bad_sets(tmp_path)
    good = _set(tmp_path, "floats")
    for r in (0, 1):
        _edit_piece(good, r, lambda m: _ids(m, lambda g: g.astype(np.float64)))
    r = mpirun(2, [sys.executable, str(HERE / "_mpi_read_sets.py"), *[str(p) for p, _ in sets], str(good)],
               timeout=180)
    assert r.returncode == 0, r.stderr[-3000:]
    got = {}
    for ln in r.stdout.splitlines():
        name, rank, rest = ln.split(" ", 2)
        got[(name, int(rank))] = rest
    for path, words in sets:
        lines = [got[(path.stem, q)] for q in (0, 1)]
        assert lines[0] == lines[1], lines
        assert lines[0].startswith("MeshFileError ") and words in lines[0], (path.stem, lines[0])
    assert got[("floats", 0)] == got[("floats", 1)] == "ok"


@needs_mpi
def test_cli_refuses_negative_global_ids_in_one_line(tmp_path):
    path, words = _bad_sets(tmp_path)[0]
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(path), str(tmp_path / "o.pvtu"), "--distributed"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 1 and len(lines) == 1 and words in lines[0], r.stderr
    assert not (tmp_path / "o.pvtu").exists() and not list(tmp_path.glob("o_*.vtu"))


# --- a progress callback that raises -----------------------------------------------------------

@needs_mpi
@needs_engine
def test_a_progress_callback_that_raises_stops_every_rank(tmp_path):
    """The callback's exception on rank 0, a CallbackError naming it on the others, nothing
    written; returning False still stops every rank with StoppedError."""
    pts, t = grid_tri(6, 0.3, 2)
    meshio.write(tmp_path / "m.vtu", meshio.Mesh(pts, [("triangle", t)]))
    src_set = _set(tmp_path, "s")
    r = mpirun(2, [sys.executable, str(HERE / "_mpi_progress.py"), str(tmp_path / "m.vtu"), str(tmp_path / "o.vtu"),
                   str(src_set), str(tmp_path / "o.pvtu")], timeout=180)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    got = {tuple(ln.split(" ", 2)[:2]): ln.split(" ", 2)[2] for ln in r.stdout.splitlines()}
    for kind in ("file", "pvtu"):
        assert got[(f"raise-{kind}", "0")] == "RuntimeError boom in sweep 1", got
        assert got[(f"raise-{kind}", "1")] == ("CallbackError stopped: the progress callback on rank 0 raised "
                                               "RuntimeError: boom in sweep 1; nothing was written"), got
        assert got[(f"stop-{kind}", "0")].startswith("StoppedError"), got
        assert got[(f"stop-{kind}", "1")].startswith("StoppedError"), got
    assert not (tmp_path / "o.vtu").exists() and not (tmp_path / "o.pvtu").exists()
    assert not list(tmp_path.glob("o_*.vtu")) and not list(tmp_path.glob(".qcsmooth-tmp-*"))


# --- errors found before MPI starts --------------------------------------------------------------

def test_quiet_rank_follows_the_launchers_rank_before_mpi_starts(monkeypatch):
    from qcsmooth.distributed import cli

    for name in cli.RANK_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setitem(sys.modules, "mpi4py.MPI", None)
    assert cli.launcher_rank() is None and not cli.quiet_rank()
    monkeypatch.setenv("OMPI_COMM_WORLD_RANK", "0")
    assert cli.launcher_rank() == 0 and not cli.quiet_rank()
    monkeypatch.setenv("PMI_RANK", "3")
    assert cli.launcher_rank() == 3 and cli.quiet_rank()


@needs_mpi
def test_an_error_before_mpi_starts_is_printed_once(tmp_path):
    pts, t = grid_tri(4, 0.2, 1)
    meshio.write(tmp_path / "m.vtu", meshio.Mesh(pts, [("triangle", t)]))
    out = tmp_path / "o.vtu"
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / "m.vtu"), str(out), "--distributed",
                   "-r", str(out)])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "--report" in lines[0], r.stderr
    assert not out.exists()


@needs_mpi
def test_a_parse_error_under_mpiexec_is_printed_once(tmp_path):
    pts, t = grid_tri(4, 0.2, 1)
    meshio.write(tmp_path / "m.vtu", meshio.Mesh(pts, [("triangle", t)]))
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / "m.vtu"), str(tmp_path / "o.vtu"),
                   "--distributed", "--threads", "0"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "--threads" in lines[0], r.stderr


# --- cell data through split and merge -----------------------------------------------------------

def test_split_and_merge_carry_cell_data(tmp_path):
    from qcsmooth.distributed import pvtu

    pts, blocks = mixed_grid(6)
    sizes = [len(d) for _, d in blocks]
    cid = [np.arange(s, dtype=np.int32) + 100 * i for i, s in enumerate(sizes)]
    vec = [np.column_stack([c * 0.5, -c * 1.0]) for c in cid]
    mesh = meshio.Mesh(pts, blocks, cell_data={"cid": cid, "vec": vec})
    pvtu.split(mesh, str(tmp_path / "set.pvtu"), 3)
    piece = meshio.read(tmp_path / "set_1.vtu")
    assert "cid" in piece.cell_data and "GlobalCellIds" in piece.cell_data
    back = pvtu.merge(str(tmp_path / "set.pvtu"))
    assert [(b.type, b.data.tolist()) for b in back.cells] == [(k, d.tolist()) for k, d in blocks]
    assert sorted(back.cell_data) == ["cid", "vec"]
    for k, want in (("cid", cid), ("vec", vec)):
        assert len(back.cell_data[k]) == len(blocks)
        for a, b in zip(back.cell_data[k], want):
            assert a.dtype == b.dtype and np.array_equal(a, b), k


# --- outputs that would replace the input, options the single-process CLI refuses -------------

@needs_mpi
@needs_engine
def test_a_pvtu_output_never_replaces_the_input_sets_pieces(tmp_path):
    # The input set's pieces named as the output set's would be (res_0.vtu, res_1.vtu): the
    # run is refused before anything is written, and the pieces stay as they were.
    path = _set(tmp_path, "in")
    for r in range(2):
        (tmp_path / f"in_{r}.vtu").rename(tmp_path / f"res_{r}.vtu")
    path.write_text(path.read_text().replace('Source="in_', 'Source="res_'))
    before = {r: (tmp_path / f"res_{r}.vtu").read_bytes() for r in range(2)}
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(path), str(tmp_path / "res.pvtu"), "--distributed"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "would overwrite the input's piece" in lines[0], r.stderr
    assert all((tmp_path / f"res_{k}.vtu").read_bytes() == before[k] for k in range(2))
    assert not (tmp_path / "res.pvtu").exists()


@needs_mpi
@needs_engine
@pytest.mark.parametrize("method", ["laplace", "smart-laplace"])
def test_a_surface_tolerance_with_a_laplacian_method_is_refused(tmp_path, method):
    src = tri_file(tmp_path, 5, 0.2, 4)
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(src), str(tmp_path / "o.vtu"), "--distributed",
                   "-m", method, "--surface-tolerance", "0.1"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and f"not by -m {method}" in lines[0], r.stderr
    assert not (tmp_path / "o.vtu").exists()


def test_signals_end_the_process_while_mpi_starts(monkeypatch):
    # MPI's start waits for every rank holding the interpreter's lock: a Python handler could
    # not run there, so Ctrl-C and SIGTERM are at their default action (the process ends)
    # while it runs, and the run's handlers are back afterwards.
    import importlib.abc
    import importlib.machinery
    import signal
    import types

    from qcsmooth.distributed import run

    seen = {}

    class FakeMpi(importlib.abc.MetaPathFinder, importlib.abc.Loader):
        def find_spec(self, name, path=None, target=None):
            if name in ("mpi4py", "mpi4py.MPI"):
                return importlib.machinery.ModuleSpec(name, self, is_package=name == "mpi4py")
            return None

        def create_module(self, spec):
            return types.ModuleType(spec.name)

        def exec_module(self, module):
            if module.__name__ == "mpi4py.MPI":
                seen.update({sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)})
                module.COMM_WORLD = "world"

    for name in ("mpi4py", "mpi4py.MPI"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.setattr(sys, "meta_path", [FakeMpi(), *sys.meta_path])
    mine = lambda signum, frame: None  # noqa: E731
    previous = signal.signal(signal.SIGINT, mine)
    try:
        assert run.mpi_comm() == "world"
        assert seen == {signal.SIGINT: signal.SIG_DFL, signal.SIGTERM: signal.SIG_DFL}
        assert signal.getsignal(signal.SIGINT) is mine
    finally:
        signal.signal(signal.SIGINT, previous)
        for name in ("mpi4py", "mpi4py.MPI"):
            sys.modules.pop(name, None)
