"""Shared fixtures: small synthetic meshes (deterministic), CLI runner, test-data paths."""

from __future__ import annotations

import itertools
import os
import shutil
from pathlib import Path

import meshio
import numpy as np
import pytest

DATA = Path(__file__).with_name("data")
SHARED = Path(os.environ.get("QCSMOOTH_SHARED_MESHES", "/work/shared/meshes"))


def grid_tri(n: int = 6, perturb: float = 0.25, seed: int = 1):
    """(points (N, 2), triangles (M, 3)) of the unit square, interior vertices perturbed by
    ``perturb`` times the spacing (< 0.5 keeps every triangle valid); counter-clockwise."""
    xs = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="xy")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    rng = np.random.default_rng(seed)
    interior = (pts[:, 0] > 0) & (pts[:, 0] < 1) & (pts[:, 1] > 0) & (pts[:, 1] < 1)
    h = 1.0 / n
    pts[interior] += (rng.random((interior.sum(), 2)) - 0.5) * 2 * perturb * h
    tris = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            b, c, d = a + 1, a + n + 2, a + n + 1
            if (i + j) % 2:
                tris += [(a, b, c), (a, c, d)]
            else:
                tris += [(a, b, d), (b, c, d)]
    return pts, np.array(tris, dtype=np.int64)


def grid_quad(n: int = 5, perturb: float = 0.2, seed: int = 2):
    """(points (N, 2), quads (M, 4)) of the unit square, interior perturbed; counter-clockwise."""
    pts, _ = grid_tri(n, perturb, seed)
    quads = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            quads.append((a, a + 1, a + n + 2, a + n + 1))
    return pts, np.array(quads, dtype=np.int64)


def tet_cube(n: int = 3, perturb: float = 0.15, seed: int = 3):
    """(points (N, 3), tets (M, 4)) of the unit cube: n^3 cubes, 6 tetrahedra each (Kuhn
    subdivision, conforming), interior vertices perturbed, every tet positively oriented."""
    xs = np.linspace(0.0, 1.0, n + 1)
    pts = np.array(list(itertools.product(xs, xs, xs)))[:, ::-1].copy()  # x fastest

    def vid(i, j, k):
        return (k * (n + 1) + j) * (n + 1) + i

    tets = []
    for k in range(n):
        for j in range(n):
            for i in range(n):
                for perm in itertools.permutations(range(3)):
                    cur = [i, j, k]
                    chain = [vid(*cur)]
                    for ax in perm:
                        cur[ax] += 1
                        chain.append(vid(*cur))
                    tets.append(chain)
    tets = np.array(tets, dtype=np.int64)
    rng = np.random.default_rng(seed)
    interior = np.all((pts > 0) & (pts < 1), axis=1)
    pts[interior] += (rng.random((interior.sum(), 3)) - 0.5) * 2 * perturb / n
    a, b, c, d = (pts[tets[:, i]] for i in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)
    assert np.all(np.abs(vol) > 0)
    neg = vol < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    return pts, tets


#: Orthonormal basis of the plane z = x + y.
TILT_U = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
TILT_V = np.array([-1.0, 2.0, 1.0]) / np.sqrt(6.0)


def tilt(points2: np.ndarray, origin=(0.3, -0.2, 0.1)) -> np.ndarray:
    """Places 2D points isometrically into the plane z = x + y + (origin_z - origin_x - origin_y)."""
    p = np.asarray(points2, dtype=np.float64)
    return np.asarray(origin) + p[:, :1] * TILT_U + p[:, 1:2] * TILT_V


def untilt(points3: np.ndarray, origin=(0.3, -0.2, 0.1)) -> np.ndarray:
    """Inverse of :func:`tilt` for points of that plane."""
    d = np.asarray(points3) - np.asarray(origin)
    return np.column_stack([d @ TILT_U, d @ TILT_V])


def signed_areas(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def boundary_mask_square(points: np.ndarray) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    return (x == 0) | (x == 1) | (y == 0) | (y == 1)


def write_mesh_file(path: Path, points, cells, point_data=None, cell_data=None) -> Path:
    """Writes a mesh with meshio (format from the extension); returns the path."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    meshio.write(str(path), meshio.Mesh(pts, cells, point_data=point_data or {}, cell_data=cell_data or {}))
    return Path(path)


@pytest.fixture
def tri_file(tmp_path):
    """A perturbed triangle mesh in tmp_path/tri.vtk with point and cell data."""
    pts, tri = grid_tri(6, 0.3, seed=11)
    return write_mesh_file(
        tmp_path / "tri.vtk",
        pts,
        [("triangle", tri)],
        point_data={"temperature": np.arange(len(pts), dtype=np.float64)},
        cell_data={"material": [np.arange(len(tri), dtype=np.int32) % 3]},
    )


@pytest.fixture
def run_cli(capsys):
    """run_cli(*argv) -> (exit status, stdout, stderr) of qcsmooth.cli.main."""
    from qcsmooth.cli import main

    def run(*argv):
        rc = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return rc, out, err

    return run


@pytest.fixture
def shared_mesh():
    """shared_mesh(name) -> path of a mesh in /work/shared/meshes, or skip when absent."""

    def get(name: str) -> Path:
        p = SHARED / name
        if not p.is_file():
            pytest.skip(f"shared mesh {name} not available")
        return p

    return get


@pytest.fixture
def data_file(tmp_path):
    """data_file(name) -> a writable copy of tests/data/name in tmp_path."""

    def get(name: str) -> Path:
        dst = tmp_path / name
        shutil.copyfile(DATA / name, dst)
        return dst

    return get
