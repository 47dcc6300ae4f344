"""Joint steps (``joint=`` / ``--joint``): the free vertices around the worst cells move
together after the sweeps stall. Checked here through the public API and the command line:
they lift a trapped quad grid, keep every quad strictly convex (numpy), give the same bytes
for any thread count, and bad values or unsupported combinations fail with one line."""

from __future__ import annotations

import json
import subprocess
import sys

import meshio
import numpy as np
import pytest

import qcsmooth
from conftest import tet_cube
from qcsmooth.errors import InvalidOptionError


def quad_grid(n: int = 10, amount: float = 0.35, seed: int = 3):
    """An n x n grid of unit squares, interior vertices perturbed (every quad stays convex)."""
    rng = np.random.default_rng(seed)
    xs, ys = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="xy")
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    inner = (pts[:, 0] > 0) & (pts[:, 0] < n) & (pts[:, 1] > 0) & (pts[:, 1] < n)
    pts[inner] += rng.uniform(-amount, amount, (inner.sum(), 2)) * 0.5
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.column_stack([idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()])
    return pts, quads


def corner_angles(pts: np.ndarray, quads: np.ndarray) -> np.ndarray:
    q = pts[quads]
    nxt = np.roll(q, -1, axis=1) - q
    prv = np.roll(q, 1, axis=1) - q
    cross = nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]
    dot = (nxt * prv).sum(-1)
    return np.degrees(np.arctan2(cross, dot))


def test_joint_steps_lift_a_quad_grid_where_the_sweeps_stall():
    pts, quads = quad_grid()
    plain, r0 = qcsmooth.smooth(pts, {"quad": quads}, method="optimal", sweeps=200, boundary="fixed", joint=0)
    joint, r1 = qcsmooth.smooth(pts, {"quad": quads}, method="optimal", sweeps=200, boundary="fixed", joint=5)
    a0, a1 = corner_angles(plain, quads), corner_angles(joint, quads)
    assert r0.joint == 0 and r1.joint >= 1
    # Strictly convex (every corner turns left, below 180 degrees), and clearly better.
    assert (a1 > 0).all() and (a1 < 180).all()
    assert a1.min() > a0.min() + 0.5, (a0.min(), a1.min())
    # The boundary stayed, bit for bit.
    edge = (pts[:, 0] == 0) | (pts[:, 0] == 10) | (pts[:, 1] == 0) | (pts[:, 1] == 10)
    assert np.array_equal(joint[edge], pts[edge])


def test_joint_runs_do_not_depend_on_the_thread_count():
    pts, quads = quad_grid(8, seed=7)
    outs = [qcsmooth.smooth(pts, {"quad": quads}, method="optimal", sweeps=30, boundary="fixed", joint=3,
                            threads=t)[0] for t in (1, 2, 3)]
    assert all(np.array_equal(outs[0], o) for o in outs[1:])


def test_the_default_is_five_steps_for_optimal_on_planar_meshes_and_none_otherwise():
    pts, quads = quad_grid(8, seed=5)
    tri = np.r_[quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]
    mixed = {"quad": quads[1::2], "triangle": np.r_[quads[::2][:, [0, 1, 2]], quads[::2][:, [0, 2, 3]]]}
    for cells in ({"quad": quads}, {"triangle": tri}, mixed):
        default, r = qcsmooth.smooth(pts, cells, method="optimal", sweeps=30)
        five, r5 = qcsmooth.smooth(pts, cells, method="optimal", sweeps=30, joint=5)
        assert qcsmooth.default_joint("optimal", cells) == 5
        assert np.array_equal(default, five) and r.joint == r5.joint
    assert qcsmooth.smooth(pts, {"quad": quads}, method="optimal", sweeps=30)[1].joint >= 1
    # combined, only_below and tetrahedra: none unless asked for.
    assert qcsmooth.smooth(pts, {"quad": quads}, method="combined", sweeps=30)[1].joint == 0
    assert qcsmooth.default_joint("combined", ["quad"]) == 0
    assert qcsmooth.default_joint("optimal", ["quad"], only_below=30.0) == 0
    assert qcsmooth.default_joint("optimal", ["tetra"]) == 0
    assert qcsmooth.smooth(pts, {"quad": quads}, method="optimal", sweeps=30, only_below=80.0)[1].joint == 0
    p3, t3 = tet_cube(4, 0.3, 2)
    assert qcsmooth.smooth(p3, {"tetra": t3}, method="optimal", sweeps=3)[1].joint == 0
    assert qcsmooth.smooth(p3, {"tetra": t3}, method="optimal", sweeps=3, joint=1)[1].joint == 1


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2", 10**6])
def test_bad_joint_values_are_refused(bad):
    pts, quads = quad_grid(3)
    with pytest.raises(InvalidOptionError, match="joint"):
        qcsmooth.smooth(pts, {"quad": quads}, method="optimal", joint=bad)


@pytest.mark.parametrize("method", ["laplace", "smart-laplace"])
def test_joint_needs_an_optimal_method(method):
    pts, quads = quad_grid(3)
    with pytest.raises(InvalidOptionError, match="joint steps apply to the optimal and combined methods"):
        qcsmooth.smooth(pts, {"quad": quads}, method=method, joint=2)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "qcsmooth", *args], capture_output=True, text=True)


@pytest.fixture
def grid_file(tmp_path):
    pts, quads = quad_grid()
    path = tmp_path / "grid.vtk"
    meshio.write(path, meshio.Mesh(pts, [("quad", quads)]))
    return path


def test_cli_joint_reports_its_steps(grid_file, tmp_path):
    out = tmp_path / "out.vtk"
    p = run_cli("smooth", str(grid_file), str(out), "-m", "optimal", "--boundary", "fixed", "-s", "100",
                "--joint", "3", "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["joint_steps"] >= 1
    angles = corner_angles(meshio.read(out).points[:, :2], meshio.read(grid_file).cells_dict["quad"])
    assert np.isclose(angles.min(), s["worst_after"])
    p = run_cli("smooth", str(grid_file), str(out), "-m", "optimal", "--boundary", "fixed", "--joint", "2")
    assert p.returncode == 0 and "joint steps:" in p.stdout


@pytest.mark.parametrize("args, message", [
    (["--joint", "-1"], "must be >= 0"),
    (["--joint", "x"], "is not an integer"),
    (["--joint", "1", "-m", "laplace"], "joint steps apply to the optimal and combined methods"),
])
def test_cli_refuses_bad_joint_use_in_one_line(grid_file, tmp_path, args, message):
    out = tmp_path / "never.vtk"
    p = run_cli("smooth", str(grid_file), str(out), *args)
    assert p.returncode in (1, 2)
    assert message in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "Traceback" not in p.stderr
    assert not out.exists()
