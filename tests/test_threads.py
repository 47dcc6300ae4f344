"""Threads: the output is the same bytes for any number of threads (API and CLI), the
single-piece partitioned run equals the plain run, and bad values are refused."""

import subprocess
import sys

import meshio
import numpy as np
import pytest
from scipy.spatial import Delaunay

import qcsmooth
from qcsmooth import _core


def _perturbed_square(n, seed, amount=0.3):
    g = np.linspace(0.0, 1.0, n)
    x, y = np.meshgrid(g, g)
    pts = np.column_stack([x.ravel(), y.ravel()])
    rng = np.random.default_rng(seed)
    inner = (pts[:, 0] > 0) & (pts[:, 0] < 1) & (pts[:, 1] > 0) & (pts[:, 1] < 1)
    pts[inner] += rng.uniform(-amount, amount, (inner.sum(), 2)) / (n - 1)
    return pts, Delaunay(pts).simplices


def _cube(n, seed):
    g = np.linspace(0.0, 1.0, n)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    inner = np.all((pts > 0) & (pts < 1), axis=1)
    pts[inner] += rng.uniform(-0.25, 0.25, (inner.sum(), 3)) / (n - 1)
    tets = Delaunay(pts).simplices.copy()
    a, b, c, d = (pts[tets[:, i]] for i in range(4))
    neg = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) < 0
    tets[neg, 0], tets[neg, 1] = tets[neg, 1], tets[neg, 0].copy()
    return pts, tets


@pytest.mark.parametrize("method", ["laplace", "smart-laplace", "optimal", "combined"])
@pytest.mark.parametrize("kind", ["triangle", "tetra"])
def test_any_thread_count_gives_the_same_bytes(kind, method):
    pts, cells = _perturbed_square(14, 3) if kind == "triangle" else _cube(6, 4)
    outs = []
    for t in (1, 2, 3, 8):
        new, rep = qcsmooth.smooth(pts, cells, method=method, sweeps=4, threads=t)
        # (a sweep's worst is NaN once a Laplacian sweep has inverted a cell: compared as bytes)
        outs.append((new.tobytes(), np.array([s["worst"] for s in rep.sweeps]).tobytes()))
    assert all(o == outs[0] for o in outs[1:])
    # And it is a real smoothing: something moved.
    assert outs[0][0] != pts.tobytes()


def test_cli_threads_give_the_same_file(tmp_path):
    pts, tri = _perturbed_square(16, 5)
    src = tmp_path / "in.vtk"
    meshio.write(src, meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)]))
    data = []
    for t in ("1", "2", "5"):
        out = tmp_path / f"out{t}.vtk"
        r = subprocess.run([sys.executable, "-m", "qcsmooth", "smooth", str(src), str(out), "--threads", t, "-q"],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        data.append(meshio.read(out).points.tobytes())
    assert data[0] == data[1] == data[2]
    r = subprocess.run([sys.executable, "-m", "qcsmooth", "smooth", str(src), str(tmp_path / "x.vtk"), "--threads", "0"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "Traceback" not in r.stderr and "--threads" in r.stderr
    assert not (tmp_path / "x.vtk").exists()


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "2", 1025, 10**30])
def test_bad_thread_counts_are_refused(bad):
    pts, tri = _perturbed_square(6, 1)
    with pytest.raises(qcsmooth.InvalidOptionError, match="threads"):
        qcsmooth.smooth(pts, tri, threads=bad)


class _OneProcess:
    """The collective of a run with one process, written out: reductions return their input,
    and there is nothing to exchange."""

    def __init__(self):
        self.calls = 0

    def allreduce_max(self, a):
        self.calls += 1
        return a.copy()

    def allreduce_sum(self, a):
        self.calls += 1
        return a.copy()

    def allreduce_sum_f64(self, a):
        self.calls += 1
        return a.copy()

    def allgather_u64(self, a):
        self.calls += 1
        return a.copy()

    def exchange(self, colour, rows):
        assert rows.shape[0] == 0
        return np.zeros((0, rows.shape[1]))


@pytest.mark.parametrize("method,joint", [("smart-laplace", 0), ("optimal", 0), ("combined", 0), ("optimal", 3)])
def test_one_piece_partition_equals_the_plain_run(method, joint):
    pts, tri = _perturbed_square(12, 9)
    plain = _core.Mesh(pts, [("triangle", tri)])
    rep = plain.smooth(method=method, criterion=[("min-angle", 1.0)], sweeps=3, boundary="slide", joint=joint)
    piece = _core.Mesh(pts, [("triangle", tri)])
    colours, k = _core.colour_vertices(len(pts), [("triangle", tri)])
    empty = [np.zeros(0, dtype=np.uint32) for _ in range(k)]
    comm = _OneProcess()
    got = piece.smooth_partition(comm, np.arange(len(pts), dtype=np.uint64), np.ones(len(pts), bool),
                                 np.ones(len(tri), bool), np.arange(len(tri), dtype=np.uint64), colours, empty,
                                 empty, method=method, criterion=[("min-angle", 1.0)], sweeps=3, boundary="slide",
                                 joint=joint)
    assert comm.calls > 0
    assert got["joint"] == rep["joint"]
    assert joint == 0 or got["joint"] > 0, "the case should take joint steps"
    assert piece.points().tobytes() == plain.points().tobytes()


def test_a_malformed_partition_is_a_clear_error():
    pts, tri = _perturbed_square(6, 2)
    m = _core.Mesh(pts, [("triangle", tri)])
    colours, k = _core.colour_vertices(len(pts), [("triangle", tri)])
    empty = [np.zeros(0, dtype=np.uint32) for _ in range(k)]
    owned = np.ones(len(pts), bool)
    owned[0] = False  # a copy that no recv list holds
    with pytest.raises(qcsmooth.QcsmoothError, match="recv"):
        m.smooth_partition(_OneProcess(), np.arange(len(pts), dtype=np.uint64), owned, np.ones(len(tri), bool),
                           np.arange(len(tri), dtype=np.uint64), colours, empty, empty, method="optimal")
    same = np.zeros(len(pts), dtype=np.uint32)  # not a proper colouring
    with pytest.raises(qcsmooth.QcsmoothError, match="colour"):
        m.smooth_partition(_OneProcess(), np.arange(len(pts), dtype=np.uint64), np.ones(len(pts), bool),
                           np.ones(len(tri), bool), np.arange(len(tri), dtype=np.uint64), same,
                           [np.zeros(0, np.uint32)], [np.zeros(0, np.uint32)])
    backwards = np.arange(len(tri), dtype=np.uint64)[::-1].copy()  # cells out of the whole mesh's order
    with pytest.raises(qcsmooth.QcsmoothError, match="cell_ids must increase"):
        m.smooth_partition(_OneProcess(), np.arange(len(pts), dtype=np.uint64), np.ones(len(pts), bool),
                           np.ones(len(tri), bool), backwards, colours, empty, empty, method="optimal")
