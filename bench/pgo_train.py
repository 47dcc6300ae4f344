#!/usr/bin/env python3
"""The training workload of the Python package's profile-guided build (`bench/pgo.py package`,
`make pgo`): what the package's users run, through its public API, on meshes of its own.

Optimal smoothing with every criterion and with a mixture, the combined method, `only_below`
on a mostly good mesh, Laplacian and smart Laplacian smoothing of triangles, quads and
tetrahedra, and quality reports. Prints a digest of every result (the smoothed points, bit for
bit), which `bench/pgo.py` compares between the plain and the profile-guided build.
"""
from __future__ import annotations

import hashlib

import numpy as np

import qcsmooth


def grid(n: int, amount: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An n x n grid of the unit square, interior vertices jittered by `amount` of the
    spacing: points, its triangles and its quads."""
    rng = np.random.default_rng(seed)
    xs, ys = np.meshgrid(np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, n))
    pts = np.c_[xs.ravel(), ys.ravel()]
    inner = (pts > 0.0).all(axis=1) & (pts < 1.0).all(axis=1)
    pts[inner] += rng.uniform(-amount, amount, size=(int(inner.sum()), 2)) / (n - 1)
    j, i = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (j * n + i).ravel()
    b, c, d = a + 1, a + n, a + n + 1
    tris = np.r_[np.c_[a, b, d], np.c_[a, d, c]]
    quads = np.c_[a, b, d, c]
    return pts, tris, quads


def cube(n: int, amount: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """An n^3 grid of the unit cube cut into six tetrahedra per cell, interior vertices
    jittered by `amount` of the spacing."""
    rng = np.random.default_rng(seed)
    g = np.linspace(0.0, 1.0, n)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    inner = (pts > 0.0).all(axis=1) & (pts < 1.0).all(axis=1)
    pts[inner] += rng.uniform(-amount, amount, size=(int(inner.sum()), 3)) / (n - 1)
    idx = np.arange(n**3).reshape(n, n, n)
    corner = [idx[x : n - 1 + x, y : n - 1 + y, z : n - 1 + z].ravel() for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    # Corners by bits (x, y, z); the six tetrahedra around the diagonal 0-7, positively oriented.
    paths = [(1, 3), (3, 2), (2, 6), (6, 4), (4, 5), (5, 1)]
    tets = np.concatenate([np.c_[corner[0], corner[p], corner[q], corner[7]] for p, q in paths])
    return pts, tets


def main() -> int:
    h = hashlib.sha256()

    def run(points, cells, **kw):
        out, _ = qcsmooth.smooth(points, cells, **kw)
        h.update(np.ascontiguousarray(out, dtype=np.float64).tobytes())
        return out

    pts, tris, quads = grid(150, 0.22, 11)
    run(pts, tris, method="optimal", criterion="min-angle", sweeps=12)
    small, small_tris, small_quads = grid(50, 0.22, 13)
    for c in qcsmooth.criteria():
        if "triangle" in c["kinds"]:
            run(small, small_tris, method="optimal", criterion=c["name"], sweeps=4)
    run(small, small_tris, method="optimal", criterion=[("min-angle", 1.0), ("max-aspect-ratio", 0.5)], sweeps=4)
    run(small, small_tris, method="combined", criterion="min-angle", sweeps=6)
    good, good_tris, _ = grid(120, 0.05, 17)
    rng = np.random.default_rng(19)
    few = rng.choice(len(good), size=len(good) // 90, replace=False)
    inner = (good[few] > 0.0).all(axis=1) & (good[few] < 1.0).all(axis=1)
    good[few[inner]] += rng.uniform(-0.3, 0.3, size=(int(inner.sum()), 2)) / 119
    run(good, good_tris, method="optimal", criterion="min-angle", sweeps=4, only_below=30.0)
    for method in ("laplace", "smart-laplace"):
        run(pts, tris, method=method, sweeps=10)
        run(small, small_quads, method=method, sweeps=10)
    tpts, tets = cube(18, 0.15, 23)
    for method in ("laplace", "smart-laplace"):
        run(tpts, tets, method=method, sweeps=5)
    for points, cells in ((pts, tris), (small, small_quads), (tpts, tets)):
        qcsmooth.quality(points, cells)
    print("digest", h.hexdigest()[:16])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
