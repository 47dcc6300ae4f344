"""The demo input: a square plate with a circular hole, triangulated, interior vertices
randomly perturbed (seeded) so that the elements are poor but none is inverted.

:func:`perturbed_plate` builds it deterministically; the package also ships the result as
``qcsmooth/data/perturbed_plate.vtk`` (the same mesh as ``examples/perturbed_plate.vtk`` in the
source tree), which :func:`demo_mesh` loads.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Seed of the perturbation.
SEED = 20_190_401
#: File name of the shipped demo mesh.
DEMO_FILE = "perturbed_plate.vtk"


def _square_point(theta: np.ndarray) -> np.ndarray:
    """Where the ray at angle ``theta`` from the origin meets the square max(|x|, |y|) = 1."""
    d = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    s = np.max(np.abs(d), axis=1)
    return d / s[:, None]


def _signed_areas(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def perturbed_plate(n_theta: int = 48, n_rings: int = 10, hole: float = 0.35, amplitude: float = 0.42,
                    seed: int = SEED):
    """The demo mesh as a :class:`meshio.Mesh`.

    Parameters
    ----------
    n_theta : int
        Vertices around the hole (a multiple of 8 puts vertices on the square's corners).
    n_rings : int
        Layers of triangles between the hole and the outer square.
    hole : float
        Radius of the hole in the square [-1, 1]^2.
    amplitude : float
        Perturbation of each interior vertex, relative to the local spacing.
    seed : int
        Seed of the perturbation.

    Returns
    -------
    meshio.Mesh
        Points (n, 3) with z = 0, one ``triangle`` block, point data ``ring`` (the layer of
        each vertex, 0 on the hole) and cell data ``layer``.
    """
    import meshio

    theta = 2.0 * np.pi * np.arange(n_theta) / n_theta
    inner = hole * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    outer = _square_point(theta)
    t = (np.arange(n_rings + 1) / n_rings) ** 1.3  # finer near the hole
    pts = (inner[None, :, :] * (1.0 - t)[:, None, None] + outer[None, :, :] * t[:, None, None]).reshape(-1, 2)
    ring = np.repeat(np.arange(n_rings + 1), n_theta)

    def vid(j, i):
        return j * n_theta + (i % n_theta)

    # Alternate the diagonals, in the phase that leaves each corner of the square in two
    # triangles (45 degrees each) rather than four.
    shift = (n_theta // 8 + n_rings - 1) % 2
    tris, layer = [], []
    for j in range(n_rings):
        for i in range(n_theta):
            a, b, c, d = vid(j, i), vid(j, i + 1), vid(j + 1, i + 1), vid(j + 1, i)
            if (i + j + shift) % 2 == 0:
                tris += [(a, c, b), (a, d, c)]
            else:
                tris += [(a, d, b), (b, d, c)]
            layer += [j, j]
    tri = np.array(tris, dtype=np.int64)
    # Local spacing: the shortest edge at each vertex.
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    length = np.linalg.norm(pts[e[:, 0]] - pts[e[:, 1]], axis=1)
    h = np.full(len(pts), np.inf)
    np.minimum.at(h, e[:, 0], length)
    np.minimum.at(h, e[:, 1], length)

    rng = np.random.default_rng(seed)
    interior = (ring > 0) & (ring < n_rings)
    r = amplitude * np.sqrt(rng.random(len(pts)))
    phi = 2.0 * np.pi * rng.random(len(pts))
    delta = (r * h)[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    delta[~interior] = 0.0
    scale = np.ones(len(pts))
    # Shrink the perturbation of vertices of inverted or nearly flat triangles until none is left.
    for _ in range(60):
        p = pts + scale[:, None] * delta
        area = _signed_areas(p, tri)
        ref = _signed_areas(pts, tri)
        bad = area < 0.02 * ref
        if not bad.any():
            break
        scale[np.unique(tri[bad])] *= 0.7
    p = pts + scale[:, None] * delta
    points = np.column_stack([p, np.zeros(len(p))])
    return meshio.Mesh(
        points,
        [("triangle", tri)],
        point_data={"ring": ring.astype(np.int32)},
        cell_data={"layer": [np.array(layer, dtype=np.int32)]},
    )


def data_path() -> Path:
    """Path of the shipped demo mesh inside the installed package."""
    return Path(__file__).with_name("data") / DEMO_FILE


def demo_mesh():
    """The demo mesh: the shipped file if present, else built by :func:`perturbed_plate`."""
    p = data_path()
    if p.is_file():
        from .io import read_mesh

        return read_mesh(p)
    return perturbed_plate()
