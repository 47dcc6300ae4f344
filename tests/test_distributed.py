"""Distributed smoothing (qcsmooth.distributed): the cut into pieces, the colouring, the plane
frame, the exchanges under mpiexec, and end to end: ``mpiexec -n P qcsmooth smooth --distributed``
against the one-process run, byte for byte."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import meshio
import numpy as np
import pytest

from conftest import grid_quad, grid_tri, tet_cube
from qcsmooth import _core
from qcsmooth.distributed import colouring as C
from qcsmooth.distributed import frame as F
from qcsmooth.distributed import partition as P

pymetis = pytest.importorskip("pymetis")
HERE = Path(__file__).parent
BIN = Path(sys.executable).parent
MPIEXEC = shutil.which("mpiexec", path=str(BIN)) or shutil.which("mpiexec")
try:
    import mpi4py
    HAVE_MPI = MPIEXEC is not None and mpi4py is not None
except ImportError:
    HAVE_MPI = False
needs_mpi = pytest.mark.skipif(not HAVE_MPI, reason="mpi4py / mpiexec not installed")
needs_engine = pytest.mark.skipif(not hasattr(_core.Mesh, "smooth_partition"),
                                  reason="this build has no distributed sweeps")


def mixed_grid(n=6, seed=4):
    pts, quads = grid_quad(n, 0.2, seed)
    tri = [(a, b, c) for a, b, c, d in quads[::2]] + [(a, c, d) for a, b, c, d in quads[::2]]
    return pts, [("triangle", np.array(tri, dtype=np.int64)), ("quad", quads[1::2])]


def mixed_interior(n=8, seed=6):
    """A perturbed quad grid with every other interior quad split into two triangles (no cell
    with all its vertices on the boundary is a triangle, so joint steps can lift the worst)."""
    pts, quads = grid_quad(n, 0.3, seed)
    on_boundary = np.any((pts <= 1e-12) | (pts >= 1 - 1e-12), axis=1)
    split = ~on_boundary[quads].any(axis=1) & (np.arange(len(quads)) % 2 == 0)
    tri = np.r_[quads[split][:, [0, 1, 2]], quads[split][:, [0, 2, 3]]]
    return pts, [("triangle", tri), ("quad", quads[~split])]


def meshes():
    p, t = grid_tri(9, 0.3, 1)
    yield "triangle", p, [("triangle", t)]
    p, q = grid_quad(7, 0.2, 2)
    yield "quad", p, [("quad", q)]
    p, b = mixed_grid(7)
    yield "mixed", p, b
    p, t = tet_cube(3, 0.15, 3)
    yield "tetra", p, [("tetra", t)]


MESHES = list(meshes())


# --- colouring --------------------------------------------------------------------------

@pytest.mark.parametrize("name,pts,blocks", MESHES, ids=[m[0] for m in MESHES])
def test_jones_plassmann_is_the_sequential_greedy_colouring(name, pts, blocks):
    n = len(pts)
    gids = np.arange(n, dtype=np.uint64)
    c, k = C.reference_colouring(n, blocks, gids)
    assert np.array_equal(c, C.sequential_greedy(n, blocks, gids))
    off, nb = C.vertex_graph(n, blocks)
    src = np.repeat(np.arange(n), np.diff(off))
    assert not np.any(c[src] == c[nb]), "two vertices of one cell share a colour"
    assert k == c.max() + 1


@pytest.mark.skipif(not hasattr(_core, "colour_vertices"), reason="this build has no core colouring")
@pytest.mark.parametrize("name,pts,blocks", MESHES, ids=[m[0] for m in MESHES])
def test_core_colouring_matches_the_definition(name, pts, blocks):
    n = len(pts)
    gids = np.arange(n, dtype=np.uint64)
    assert np.array_equal(np.asarray(_core.colour_key(gids), dtype=np.uint64), C.splitmix64(gids))
    c, k = _core.colour_vertices(n, blocks, gids)
    assert np.array_equal(np.asarray(c, dtype=np.int64), C.sequential_greedy(n, blocks, gids))


# --- the cut ----------------------------------------------------------------------------

@pytest.mark.parametrize("n_ranks", [1, 2, 3, 4])
@pytest.mark.parametrize("name,pts,blocks", MESHES, ids=[m[0] for m in MESHES])
def test_pieces_are_complete_and_consistent(name, pts, blocks, n_ranks):
    n = len(pts)
    c, k = C.reference_colouring(n, blocks, np.arange(n, dtype=np.uint64))
    parts = P.metis_parts(n, blocks, n_ranks)
    assert np.array_equal(parts, P.metis_parts(n, blocks, n_ranks)), "METIS is not deterministic"
    pieces = P.partition(pts, blocks, np.zeros(n, bool), c, k, parts, n_ranks)
    assert P.check_pieces(pieces, n, blocks) is None
    if n_ranks > 1:
        assert all(pc.owned.sum() > 0 for pc in pieces)
        assert any(len(s) for pc in pieces for s in pc.send)
    for pc in pieces:  # local order = global order
        assert np.all(np.diff(pc.global_ids.astype(np.int64)) > 0)
        assert np.all(np.diff(pc.cell_ids) > 0)


def test_check_pieces_catches_a_missing_ghost_cell_and_a_wrong_recv_order():
    pts, t = grid_tri(6, 0.2, 1)
    blocks = [("triangle", t)]
    n = len(pts)
    c, k = C.reference_colouring(n, blocks, np.arange(n, dtype=np.uint64))
    pieces = P.partition(pts, blocks, np.zeros(n, bool), c, k, P.metis_parts(n, blocks, 2), 2)
    pc = pieces[1]
    col = next(i for i in range(k) if len(pc.recv[i]) > 1)
    pc.recv[col] = pc.recv[col][::-1].copy()
    assert "rows from rank" in (P.check_pieces(pieces, n, blocks) or "")
    pieces = P.partition(pts, blocks, np.zeros(n, bool), c, k, P.metis_parts(n, blocks, 2), 2)
    pc = pieces[0]
    pc.cell_ids = pc.cell_ids[1:]
    pc.owned_cells = pc.owned_cells[1:]
    pc.blocks = [("triangle", pc.blocks[0][1][1:])]
    assert P.check_pieces(pieces, n, blocks) is not None


# --- the plane frame ----------------------------------------------------------------------

def tilted_grid(seed):
    p2, t = grid_tri(8, 0.3, 5)
    rot = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))[0]
    return np.c_[p2, np.zeros(len(p2))] @ rot.T + np.array([0.3, -1.2, 2.0]), t


def assert_frame_reproduces_the_core(p3, t, used=None):
    """The core smooths the 3D mesh; the frame's plane coordinates, smoothed as a 2D mesh and
    mapped back, give the same bits."""
    work, fr = F.working_points(p3, tetra=False, used=used)
    assert fr is not None and fr.axis is None
    whole = _core.Mesh(p3, [("triangle", t)])
    whole.smooth(method="optimal", sweeps=3)
    flat = _core.Mesh(work, [("triangle", t)])
    flat.smooth(method="optimal", sweeps=3)
    a, b = whole.points(), fr.to_space(flat.points(), p3)
    assert (a != p3).any(axis=1).sum() > 10
    assert np.array_equal(a, b)


def test_frame_of_a_tilted_plane_reproduces_the_core_bit_for_bit():
    assert_frame_reproduces_the_core(*tilted_grid(7))


def test_frame_of_a_plane_with_a_vertex_no_cell_uses_is_the_cells_plane():
    """A stray vertex off the plane of the cells does not tilt the frame: the pieces get the
    plane coordinates the core works in, and the result maps back to the core's bits."""
    p3, t = tilted_grid(9)
    extra = np.vstack([p3, [[0.5, 0.5, 7.0]]])
    used = np.ones(len(extra), dtype=bool)
    used[-1] = False
    assert_frame_reproduces_the_core(extra, t, used)


def test_frame_of_an_axis_plane_drops_the_constant_axis():
    p2, t = grid_tri(5, 0.3, 5)
    p3 = np.c_[p2[:, 0], np.full(len(p2), 0.25), p2[:, 1]]
    work, fr = F.working_points(p3, tetra=False)
    assert fr.axis == 1 and np.array_equal(work, p2)
    back = fr.to_space(work + 0.0, p3)
    assert np.array_equal(back, p3)


# --- under mpiexec --------------------------------------------------------------------------

def tri_file(tmp_path, n, perturb, seed):
    """A perturbed n x n grid of triangles written as tmp_path / "m.vtu"; its path."""
    pts, t = grid_tri(n, perturb, seed)
    src = tmp_path / "m.vtu"
    meshio.write(src, meshio.Mesh(pts, [("triangle", t)]))
    return src


def mpirun(n, args, timeout=120, **kw):
    cmd = [MPIEXEC, "-n", str(n), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


@needs_mpi
@pytest.mark.parametrize("n_ranks", [2, 3])
def test_exchanges_and_distributed_colouring_under_mpiexec(tmp_path, n_ranks):
    pts, blocks = mixed_grid(8)
    f = tmp_path / "m.vtu"
    meshio.write(f, meshio.Mesh(pts, blocks))
    r = mpirun(n_ranks, [sys.executable, str(HERE / "_mpi_exchange.py"), str(f)])
    assert r.returncode == 0, r.stderr[-2000:]
    oks = [ln for ln in r.stdout.splitlines() if ln.startswith("ok")]
    assert len(oks) == n_ranks
    assert all(int(ln.split()[2]) > 0 for ln in oks)


@needs_mpi
def test_distributed_without_engine_or_with_bad_input_is_one_line(tmp_path):
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / "missing.vtk"),
                   str(tmp_path / "o.vtk"), "--distributed"])
    assert r.returncode == 1
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("qcsmooth: error:"), r.stderr
    assert not (tmp_path / "o.vtk").exists()


# --- partitioned files ----------------------------------------------------------------------

def test_split_and_merge_round_trip_and_vtk_reads_the_set(tmp_path):
    from qcsmooth.distributed import pvtu

    pts, blocks = mixed_grid(6)
    mesh = meshio.Mesh(pts, blocks, point_data={"fixed": (np.arange(len(pts)) % 7 == 0).astype(np.uint8)})
    files = pvtu.split(mesh, str(tmp_path / "set.pvtu"), 3)
    assert files[-1].name == "set.pvtu" and len(files) == 4
    back = pvtu.merge(str(tmp_path / "set.pvtu"))
    assert np.array_equal(back.points[:, :2], pts)
    assert [(b.type, b.data.tolist()) for b in back.cells] == [(k, d.tolist()) for k, d in blocks]
    assert np.array_equal(back.point_data["fixed"], mesh.point_data["fixed"])
    vtk = pytest.importorskip("vtk")
    r = vtk.vtkXMLPUnstructuredGridReader()
    r.SetFileName(str(tmp_path / "set.pvtu"))
    r.Update()
    grid = r.GetOutput()
    assert grid.GetNumberOfCells() == sum(len(d) for _, d in blocks)
    ids = grid.GetPointData().GetArray("GlobalIds")
    assert ids is not None and len({int(ids.GetValue(i)) for i in range(ids.GetNumberOfTuples())}) == len(pts)


@needs_mpi
@pytest.mark.parametrize("name,n_ranks", [("mixed", 3), ("tetra", 2), ("triangle", 4)])
def test_pvtu_pieces_ghosts_and_parallel_colouring_under_mpiexec(tmp_path, name, n_ranks):
    from qcsmooth.distributed import pvtu

    _, pts, blocks = next(m for m in MESHES if m[0] == name)
    mesh = meshio.Mesh(pts, blocks)
    meshio.write(tmp_path / "whole.vtu", mesh)
    pvtu.split(mesh, str(tmp_path / "set.pvtu"), n_ranks)
    r = mpirun(n_ranks, [sys.executable, str(HERE / "_mpi_pvtu.py"), str(tmp_path / "set.pvtu"),
                         str(tmp_path / "whole.vtu")])
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.startswith("ok"), r.stdout


# --- end to end: bit-identical to one process ---------------------------------------------------

METHODS = ("laplace", "smart-laplace", "optimal", "combined")


def _write_cases(tmp_path):
    """The meshes as files, and the serial outputs (qcsmooth.smooth_mesh, as `qcsmooth smooth`)."""
    import qcsmooth
    from qcsmooth.io import write_mesh

    cases, expected = [], {}
    for name, pts, blocks in MESHES:
        src = tmp_path / f"{name}.vtu"
        meshio.write(src, meshio.Mesh(pts, blocks))
        mesh = meshio.read(src)
        for method in METHODS:
            ref, rep = qcsmooth.smooth_mesh(mesh, method=method, sweeps=4)
            out = tmp_path / f"{name}-{method}-serial.vtu"
            write_mesh(out, ref)
            expected[(name, method)] = (out, rep)
            cases.append(dict(input=str(src), output=str(tmp_path / f"{name}-{method}-P.vtu"), method=method,
                              sweeps=4))
    # A planar mesh in a tilted plane (the frame is the whole mesh's), and user-fixed vertices
    # with a criterion mixture and a seed.
    p2, t = grid_tri(8, 0.3, 6)
    rot = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))[0]
    extra = [("tilted", np.c_[p2, np.zeros(len(p2))] @ rot.T + 0.25, [("triangle", t)], dict(method="optimal")),
             ("trifixed", p2, [("triangle", t)], dict(method="combined", fixed=[3, 10, 11, 40], seed=7,
                                                      criterion="min-angle,max-aspect-ratio:0.5"))]
    # Joint steps: the cluster gathered on every rank (closed-form corner gradients on quads and
    # mixed meshes, differences of the badness for a mixture and for tetrahedra), and a grid
    # large enough that the cluster reaches its vertex bound.
    pq, q = grid_quad(10, 0.3, 5)
    pm, bm = mixed_interior(8, 6)
    pt, t2 = grid_tri(30, 0.3, 8)
    p3, t3 = tet_cube(4, 0.3, 2)
    pb, qb = grid_quad(48, 0.3, 7)
    extra += [("jointquad", pq, [("quad", q)], dict(method="optimal", joint=3)),
              ("jointmixed", pm, bm, dict(method="combined", joint=2)),
              ("jointtri", pt, [("triangle", t2)], dict(method="optimal", joint=2, criterion="min-angle,max-edge:0.5")),
              ("jointtet", p3, [("tetra", t3)], dict(method="optimal", joint=1, sweeps=3)),
              ("jointbig", pb, [("quad", qb)], dict(method="optimal", joint=2))]
    # Two regions (gmsh:physical) meeting on the grid plane (line) x = 1/2, whose vertices slide
    # within it: the interfaces and their vertices' kinds decided on each piece as on the whole.
    for name, (pr, cr), kind in (("regionstri", grid_tri(8, 0.0), "triangle"), ("regionstet", tet_cube(4, 0.0), "tetra")):
        rng = np.random.default_rng(9)
        inner = np.all((pr > 1e-9) & (pr < 1 - 1e-9), axis=1)
        move = rng.uniform(-0.25, 0.25, size=pr.shape) / (8 if kind == "triangle" else 4)
        move[np.abs(pr[:, 0] - 0.5) < 1e-9, 0] = 0.0
        pr = pr + np.where(inner[:, None], move, 0.0)
        tag = np.where(pr[cr].mean(axis=1)[:, 0] < 0.5, 1, 2)
        extra.append((name, pr, [(kind, cr)], dict(method="optimal", cell_data={"gmsh:physical": [tag]})))
    for name, pts, blocks, opts in extra:
        opts = dict(opts)
        sweeps = opts.pop("sweeps", 4)
        src = tmp_path / f"{name}.vtu"
        meshio.write(src, meshio.Mesh(pts, blocks, cell_data=opts.pop("cell_data", {})))
        ref, rep = qcsmooth.smooth_mesh(meshio.read(src), sweeps=sweeps, **opts)
        assert not opts.get("joint") or rep.joint > 0, f"{name}: the case should take joint steps"
        out = tmp_path / f"{name}-{opts['method']}-serial.vtu"
        write_mesh(out, ref)
        expected[(name, opts["method"])] = (out, rep)
        cases.append(dict(input=str(src), output=str(tmp_path / f"{name}-{opts['method']}-P.vtu"), sweeps=sweeps,
                          **opts))
    return cases, expected


@needs_mpi
@needs_engine
def test_distributed_output_is_bit_identical_to_one_process(tmp_path):
    import json

    from qcsmooth import quality_mesh

    cases, expected = _write_cases(tmp_path)
    for n_ranks in (1, 2, 3, 4):
        for c in cases:
            c["output"] = c["output"].rsplit("-", 1)[0] + f"-{n_ranks}.vtu"
        (tmp_path / "cases.json").write_text(json.dumps(cases))
        r = mpirun(n_ranks, [sys.executable, str(HERE / "_mpi_smooth_cases.py"), str(tmp_path / "cases.json")],
                   timeout=300)
        assert r.returncode == 0, r.stderr[-3000:]
        lines = [json.loads(ln) for ln in r.stdout.splitlines() if ln.startswith("{")]
        assert len(lines) == len(cases)
        for c, got in zip(cases, lines):
            name, method = Path(c["output"]).name.split("-", 1)[0], c["method"]
            ref, rep = expected[(name, method)]
            a, b = meshio.read(ref), meshio.read(c["output"])
            assert np.array_equal(a.points, b.points), (name, method, n_ranks)
            assert Path(ref).read_bytes() == Path(c["output"]).read_bytes(), (name, method, n_ranks)
            assert got["worst_before"] == rep.worst_before and got["worst_after"] == rep.worst_after
            assert got["joint"] == rep.joint, (name, method, n_ranks)
            q = quality_mesh(b)
            assert q.n_inverted == 0 and q.n_degenerate == 0
            if "mixed" in name and method in ("optimal", "combined"):
                # On mixed meshes the core reports the optimal sweeps' worst in another unit than
                # its start value (the one-process run too): judge by the measure instead.
                assert q.stats["min-angle"].min >= quality_mesh(meshio.read(c["input"])).stats["min-angle"].min
            else:
                # Combined reports its smart-Laplacian sweeps in the measure's unit, then its
                # optimal ones in the criterion's: compare its start and end, every sweep otherwise.
                higher = got["higher"]
                w = [got["worst_before"]] + (got["worsts"] if method != "combined" else [got["worst_after"]])
                assert all((y >= x) if higher else (y <= x) for x, y in zip(w, w[1:])), (name, method, w)
            if n_ranks > 1:
                assert all(s > 0 for s in got["sent"]), "every rank has interface vertices to send"


@needs_mpi
@needs_engine
def test_pvtu_set_smoothed_in_parallel_equals_one_process(tmp_path):
    import qcsmooth
    from qcsmooth.distributed import pvtu

    for name, n_ranks in (("triangle", 3), ("tetra", 2)):
        _, pts, blocks = next(m for m in MESHES if m[0] == name)
        mesh = meshio.Mesh(pts, blocks, point_data={"fixed": (np.arange(len(pts)) == 5).astype(np.uint8)})
        meshio.write(tmp_path / "whole.vtu", mesh)
        pvtu.split(mesh, str(tmp_path / f"{name}.pvtu"), n_ranks)
        r = mpirun(n_ranks, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / f"{name}.pvtu"),
                             str(tmp_path / f"{name}-out.pvtu"), "--distributed", "-m", "optimal", "-s", "4", "-q"])
        assert r.returncode == 0, r.stderr[-3000:]
        ref, _ = qcsmooth.smooth_mesh(meshio.read(tmp_path / "whole.vtu"), method="optimal", sweeps=4)
        got = pvtu.merge(str(tmp_path / f"{name}-out.pvtu"))
        assert np.array_equal(got.points, ref.points), name
        assert not np.array_equal(got.points, meshio.read(tmp_path / "whole.vtu").points)
        assert not list(tmp_path.glob(".qcsmooth-tmp-*"))


def _split_regions(n=4, seed=11):
    """A Kuhn cube cut at z = 1/2 into two regions whose interface nodes are duplicated for
    the upper one (coincident copies, as a mesh with split nodes has them), interior perturbed."""
    pts, tets = tet_cube(n, 0.0)
    on = np.abs(pts[:, 2] - 0.5) < 1e-12
    upper = pts[tets].mean(axis=1)[:, 2] > 0.5
    copy = -np.ones(len(pts), dtype=np.int64)
    copy[on] = len(pts) + np.arange(int(on.sum()))
    tets = tets.copy()
    tets[upper] = np.where(on[tets[upper]], copy[tets[upper]], tets[upper])
    rng = np.random.default_rng(seed)
    inner = np.all((pts > 1e-9) & (pts < 1 - 1e-9), axis=1) & ~on
    pts = pts.copy()
    pts[inner] += rng.uniform(-0.06, 0.06, size=(int(inner.sum()), 3))
    pts = np.vstack([pts, pts[on]])
    tag = np.where(upper, 2, 1)
    return meshio.Mesh(pts, [("tetra", tets)], cell_data={"gmsh:physical": [tag]}), np.flatnonzero(on), copy[on]


@needs_mpi
@needs_engine
def test_coincident_vertices_stay_together_on_every_rank(tmp_path):
    # The two copies of a split node may be owned by different ranks, which see one each: they
    # stay together (held) as in a one-process run, from one file and from a .pvtu set.
    import qcsmooth
    from qcsmooth.distributed import pvtu

    mesh, a, b = _split_regions()
    meshio.write(tmp_path / "whole.vtu", mesh)
    ref, _ = qcsmooth.smooth_mesh(mesh, method="optimal", sweeps=4)
    assert np.array_equal(ref.points[a], ref.points[b]) and not np.array_equal(ref.points, mesh.points)
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / "whole.vtu"), str(tmp_path / "d.vtu"),
                   "--distributed", "-m", "optimal", "-s", "4", "-q"])
    assert r.returncode == 0, r.stderr[-3000:]
    assert np.array_equal(meshio.read(tmp_path / "d.vtu").points, ref.points)
    pvtu.split(mesh, str(tmp_path / "set.pvtu"), 2)
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / "set.pvtu"), str(tmp_path / "out.pvtu"),
                   "--distributed", "-m", "optimal", "-s", "4", "-q"])
    assert r.returncode == 0, r.stderr[-3000:]
    assert np.array_equal(pvtu.merge(str(tmp_path / "out.pvtu")).points, ref.points)


# --- failures -------------------------------------------------------------------------------

def _descendants(pid):
    kids = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for k in kids.get(p, []):
            out.append(k)
            todo.append(k)
    return out


def _python_ranks(pid):
    ranks = []
    for p in _descendants(pid):
        try:
            cmd = (Path("/proc") / str(p) / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"python" in cmd[0] and any(b"qcsmooth" in c or b"_mpi_fake_engine" in c for c in cmd):
            ranks.append(p)
    return sorted(ranks)


def _long_run(tmp_path, n_ranks=3):
    """A run of a minute or more: Laplacian sweeps (no stall rule ends them early; with
    `--tol 0` only an exact fixed point would) of the core when the build has the
    distributed sweeps, of the stand-in engine (tests/_mpi_fake_engine.py) otherwise."""
    real = hasattr(_core.Mesh, "smooth_partition")
    pts, t = grid_tri(120 if real else 40, 0.2, 9)
    src = tmp_path / "big.vtu"
    meshio.write(src, meshio.Mesh(pts, [("triangle", t)]))
    out = tmp_path / "big-out.vtu"
    head = ["-m", "qcsmooth"] if real else [str(HERE / "_mpi_fake_engine.py"), "--cli"]
    cmd = [MPIEXEC, "-n", str(n_ranks), sys.executable, *head, "smooth", str(src), str(out),
           "--distributed", "-m", "laplace", "-s", "100000", "--tol", "0", "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, out


@needs_mpi
def test_a_killed_rank_stops_every_rank_and_leaves_no_output(tmp_path):
    proc, out = _long_run(tmp_path)
    try:
        time.sleep(4.0)
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        ranks = _python_ranks(proc.pid)
        assert len(ranks) == 3, ranks
        os.kill(ranks[1], signal.SIGKILL)
        t0 = time.monotonic()
        outs, err = proc.communicate(timeout=30)
        assert time.monotonic() - t0 < 10.0
        err = outs + err  # mpiexec reports the killed process on stdout
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert "KILLED" in err.upper() or "killed" in err or "signal 9" in err, err[-2000:]
    assert not out.exists()
    assert not list(tmp_path.glob(".qcsmooth-tmp-*"))
    time.sleep(0.5)
    assert not _python_ranks(proc.pid)


@needs_mpi
@pytest.mark.parametrize("sig, status, word", [(signal.SIGINT, 130, "interrupted"),
                                              (signal.SIGTERM, 143, "terminated")])
def test_ctrl_c_and_sigterm_stop_every_rank_cleanly(tmp_path, sig, status, word):
    """Ctrl-C, or SIGTERM (a batch scheduler's stop, ``kill``), to mpiexec, which forwards it to
    every rank: the ranks stop together after the sweep they are in, with the CLI's status and
    one message, leaving no output and no temporary files."""
    proc, out = _long_run(tmp_path)
    try:
        time.sleep(4.0)
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err[-2000:]
    assert err.count(f"qcsmooth: {word}; nothing was written") == 1, err
    assert not out.exists()
    assert not list(tmp_path.glob(".qcsmooth-tmp-*"))


def test_distributed_without_mpi4py_is_a_one_line_error(tmp_path):
    pts, t = grid_tri(4, 0.2, 1)
    src = tmp_path / "m.vtu"
    meshio.write(src, meshio.Mesh(pts, [("triangle", t)]))
    code = ("import sys; sys.modules['mpi4py'] = None; from qcsmooth.cli import main; "
            f"sys.exit(main(['smooth', {str(src)!r}, {str(tmp_path / 'o.vtu')!r}, '--distributed']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    assert r.stderr.strip().splitlines() == [
        "qcsmooth: error: --distributed needs mpi4py and an MPI library: pip install 'qcsmooth[mpi]' "
        "(mpi4py, mpich, pymetis)"]
    assert not (tmp_path / "o.vtu").exists()


@needs_mpi
def test_pvtu_on_the_wrong_number_of_ranks_is_a_one_line_error(tmp_path):
    from qcsmooth.distributed import pvtu

    pts, t = grid_tri(6, 0.2, 1)
    pvtu.split(meshio.Mesh(pts, [("triangle", t)]), str(tmp_path / "s.pvtu"), 3)
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / "s.pvtu"), str(tmp_path / "o.pvtu"),
                   "--distributed"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert lines == [f"qcsmooth: error: '{tmp_path / 's.pvtu'}' has 3 pieces: run it on 3 ranks (mpirun -n 3)"]
    assert not (tmp_path / "o.pvtu").exists()


@needs_mpi
def test_a_criterion_no_cell_takes_is_a_usage_error_on_every_rank(tmp_path):
    # As in the single-process CLI: exit 2 and one line (rank 0's), no output.
    src = tri_file(tmp_path, 6, 0.2, 1)
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(src), str(tmp_path / "o.vtu"), "--distributed",
                   "-m", "optimal", "-c", "min-solid-angle"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and "criterion 'min-solid-angle' does not apply to triangle cells" in lines[0], r.stderr
    assert not (tmp_path / "o.vtu").exists()


@needs_mpi
@pytest.mark.parametrize("tilted", [False, True])
def test_driver_with_a_stand_in_engine_matches_the_whole_mesh_sweeps(tmp_path, tilted):
    sys.path.insert(0, str(HERE))
    try:
        import _mpi_fake_engine as fake
    finally:
        sys.path.remove(str(HERE))
    pts, blocks = mixed_grid(7)
    fixed = (np.arange(len(pts)) % 11 == 3).astype(np.uint8)
    p3 = np.c_[pts, np.zeros(len(pts))]
    if tilted:
        rot = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))[0]
        p3 = p3 @ rot.T + 0.5
    src = tmp_path / "in.vtu"
    meshio.write(src, meshio.Mesh(p3, blocks, point_data={"fixed": fixed}))
    mesh = meshio.read(src)
    work, fr = F.working_points(np.asarray(mesh.points), tetra=False)
    bl = [(k, np.asarray(d, dtype=np.int64)) for k, d in blocks]
    colours, k = C.colour_vertices(len(work), bl)
    ref = serial = fake.serial_laplace(work, bl, fixed.astype(bool), colours, k, 3)
    ref = fr.to_space(serial, np.asarray(mesh.points))
    for n_ranks in (1, 3):
        out = tmp_path / f"out{n_ranks}.vtu"
        r = mpirun(n_ranks, [sys.executable, str(HERE / "_mpi_fake_engine.py"), str(src), str(out), "3"])
        assert r.returncode == 0, r.stderr[-3000:]
        got = meshio.read(out)
        assert np.array_equal(got.points, ref), n_ranks
        assert np.array_equal(got.point_data["fixed"], fixed)
        assert int(r.stdout.split()[1]) == int(np.any(ref != np.asarray(mesh.points), axis=1).sum()) > 0


@needs_mpi
@pytest.mark.parametrize("n_ranks", [2, 4])
def test_pvtu_driver_with_a_stand_in_engine_matches_the_whole_mesh_sweeps(tmp_path, n_ranks):
    from qcsmooth.distributed import pvtu

    sys.path.insert(0, str(HERE))
    try:
        import _mpi_fake_engine as fake
    finally:
        sys.path.remove(str(HERE))
    pts, blocks = mixed_grid(8)
    fixed = (np.arange(len(pts)) % 13 == 5).astype(np.uint8)
    cid = [np.arange(len(d), dtype=np.int32) + 1000 * i for i, (_, d) in enumerate(blocks)]
    mesh = meshio.Mesh(pts, blocks, point_data={"fixed": fixed}, cell_data={"cid": cid})
    pvtu.split(mesh, str(tmp_path / "in.pvtu"), n_ranks)
    bl = [(k, np.asarray(d, dtype=np.int64)) for k, d in blocks]
    colours, k = C.colour_vertices(len(pts), bl)
    ref = fake.serial_laplace(pts, bl, fixed.astype(bool), colours, k, 3)
    r = mpirun(n_ranks, [sys.executable, str(HERE / "_mpi_fake_engine.py"), str(tmp_path / "in.pvtu"),
                         str(tmp_path / "out.pvtu"), "3"])
    assert r.returncode == 0, r.stderr[-3000:]
    got = pvtu.merge(str(tmp_path / "out.pvtu"))
    assert np.array_equal(got.points[:, :2], ref) and not np.array_equal(ref, pts)
    assert np.all(got.points[:, 2] == 0.0)
    assert np.array_equal(got.point_data["fixed"], fixed)
    assert all(np.array_equal(a, b) for a, b in zip(got.cell_data["cid"], cid)) and len(got.cell_data["cid"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"in_{i}.vtu" for i in range(n_ranks)] + [f"out_{i}.vtu" for i in range(n_ranks)] + ["in.pvtu", "out.pvtu"])


@needs_mpi
@needs_engine
def test_cli_progress_is_a_line_per_sweep_from_rank_0(tmp_path):
    # Under an MPI launcher rank 0's output is a pipe: the progress is one line per sweep on
    # stderr (the global worst, as the report's sweeps give it), once, and none with -q.
    src = tri_file(tmp_path, 8, 0.3, 4)
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(src), str(tmp_path / "d.vtu"), "--distributed",
                   "-m", "optimal", "-s", "3", "--joint", "0"])
    assert r.returncode == 0, r.stderr[-2000:]
    lines = [ln for ln in r.stderr.splitlines() if "sweep" in ln]
    assert [ln.split(":")[2].split("(")[0].strip() for ln in lines] == [f"sweep {k}" for k in range(1, len(lines) + 1)]
    assert 1 <= len(lines) <= 3 and all("worst" in ln for ln in lines), r.stderr
    from qcsmooth import smooth_mesh

    _, rep = smooth_mesh(meshio.read(src), method="optimal", sweeps=3, joint=0)
    assert [float(ln.split("worst ")[1].split(",")[0]) for ln in lines] == pytest.approx(
        [s["worst"] for s in rep.sweeps], rel=1e-3)
    q = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(src), str(tmp_path / "e.vtu"), "--distributed",
                   "-m", "optimal", "-s", "3", "-q"])
    assert q.returncode == 0 and q.stderr.strip() == "", q.stderr


@needs_mpi
@needs_engine
def test_cli_json_summary_is_printed_once_and_matches_one_process(tmp_path):
    import json

    from qcsmooth.cli import main

    pts, q = grid_quad(8, 0.3, 3)
    src = tmp_path / "m.vtu"
    meshio.write(src, meshio.Mesh(np.c_[pts, np.zeros(len(pts))], [("quad", q)]))
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(src), str(tmp_path / "d.vtu"), "--distributed",
                   "-s", "3", "--joint", "2", "--json", "-r", str(tmp_path / "d.png")])
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout)
    assert got["ranks"] == 2 and (tmp_path / "d.png").stat().st_size > 0
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["smooth", str(src), str(tmp_path / "s.vtu"), "-s", "3", "--joint", "2", "--json"]) == 0
    ref = json.loads(buf.getvalue())
    assert ref["joint_steps"] > 0
    for key in ("method", "worst_before", "worst_after", "sweeps", "moved", "fixed", "vertices", "cells", "stop",
                "joint_steps"):
        assert got[key] == ref[key], key
    assert (tmp_path / "d.vtu").read_bytes() == (tmp_path / "s.vtu").read_bytes()


@needs_mpi
@needs_engine
def test_pvtu_set_with_inverted_cells_is_refused_in_one_line(tmp_path):
    from qcsmooth.distributed import pvtu

    pts, t = grid_tri(6, 0.2, 1)
    t = t.copy()
    t[7] = t[7][[0, 2, 1]]
    pvtu.split(meshio.Mesh(pts, [("triangle", t)]), str(tmp_path / "s.pvtu"), 2)
    r = mpirun(2, [sys.executable, "-m", "qcsmooth", "smooth", str(tmp_path / "s.pvtu"), str(tmp_path / "o.pvtu"),
                   "--distributed", "--allow-inverted"])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 1 and len(lines) == 1 and "inverted" in lines[0], r.stderr
    assert not (tmp_path / "o.pvtu").exists() and not list(tmp_path.glob("o_*.vtu"))
