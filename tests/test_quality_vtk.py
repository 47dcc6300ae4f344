"""Cross-check of the element quality measures against VTK's vtkMeshQuality (the Verdict library).

Thousands of random valid triangles, quads and tetrahedra (fixed seeds) are measured by both
libraries, for every measure that Verdict also computes, directly or through a fixed formula:

- triangle: min/max angle, area, edge ratio; Verdict's radius ratio is R/(2r), the inverse of our
  2r/R (and its "normalized inradius" is 2r/R itself); its Frobenius aspect
  (sum of squared edges)/(4 sqrt(3) area) is the inverse of the Bank-Smith quality; its aspect
  ratio is l_max P / (4 sqrt(3) A);
- quad: min/max angle, area, edge ratio;
- tetrahedron: Verdict's "minimum angle" is meant as the minimum dihedral angle but measures the
  supplement at two of the six edges (see the test), so it is compared over three vertex
  relabellings with min(min-dihedral, 180 - max-dihedral); volume, inradius, edge ratio; its radius ratio is R/(3r), the inverse of our 3r/R; its mean ratio is the volume over
  that of the regular tetrahedron with the same RMS edge, which is our mean ratio
  12 (3V)^(2/3) / sum l^2 to the power 3/2; its aspect ratio is l_max / (2 sqrt(6) r).

Definitions of the Verdict metrics: the verdict.h header of sandialabs/verdict and the Verdict
manual (Knupp, Ernst, Thompson, Stimpson, Pebay, SAND2007-1751).
"""

import numpy as np
import pytest

vtk = pytest.importorskip("vtk")
from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray, vtk_to_numpy  # noqa: E402

import qcsmooth._core as core  # noqa: E402

N_ELEMENTS = 3000


def _vtk_grid(points, cells, vtk_type):
    pts = np.zeros((len(points), 3))
    pts[:, : points.shape[1]] = points
    grid = vtk.vtkUnstructuredGrid()
    vpts = vtk.vtkPoints()
    vpts.SetData(numpy_to_vtk(pts, deep=True))
    grid.SetPoints(vpts)
    k = cells.shape[1]
    offsets = np.arange(0, k * (len(cells) + 1), k, dtype=np.int64)
    arr = vtk.vtkCellArray()
    arr.SetData(
        numpy_to_vtkIdTypeArray(offsets, deep=True),
        numpy_to_vtkIdTypeArray(cells.astype(np.int64).ravel(), deep=True),
    )
    grid.SetCells(vtk_type, arr)
    return grid


def _verdict(grid, kind, measure):
    f = vtk.vtkMeshQuality()
    f.SetInputData(grid)
    getattr(f, f"Set{kind}QualityMeasureTo{measure}")()
    f.Update()
    return vtk_to_numpy(f.GetOutput().GetCellData().GetArray("Quality")).astype(float)


def _random_triangles(rng, n):
    out = []
    while len(out) < n:
        p = rng.uniform(-1.0, 1.0, (3, 2))
        p = p * 10.0 ** rng.uniform(-2, 2) + rng.uniform(-3, 3, 2)
        u, w = p[1] - p[0], p[2] - p[0]
        cross = u[0] * w[1] - u[1] * w[0]
        lmax2 = max(u @ u, w @ w, (p[2] - p[1]) @ (p[2] - p[1]))
        if abs(cross) < 1e-4 * lmax2:  # keep Verdict's acos-based angles well conditioned
            continue
        if cross < 0:
            p = p[[0, 2, 1]]
        out.append(p)
    return np.array(out)


def _random_quads(rng, n):
    out = []
    while len(out) < n:
        p = rng.uniform(-1.0, 1.0, (4, 2))
        p = p * 10.0 ** rng.uniform(-2, 2) + rng.uniform(-3, 3, 2)
        c = p.mean(axis=0)
        p = p[np.argsort(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]))]
        e = np.roll(p, -1, axis=0) - p  # e[i] = p[i+1] - p[i]
        ep = np.roll(e, 1, axis=0)  # ep[i] = p[i] - p[i-1]
        corners = ep[:, 0] * e[:, 1] - ep[:, 1] * e[:, 0]  # left turn at each vertex
        lmax2 = (e * e).sum(axis=1).max()
        if corners.min() < 1e-3 * lmax2:  # strictly convex, corners not nearly straight
            continue
        out.append(p)
    return np.array(out)


_REGULAR_TET = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]])


def _random_tets(rng, n):
    """Uniform random vertices, and (one in three) perturbed regular tetrahedra."""
    out = []
    while len(out) < n:
        if len(out) % 3 == 2:
            p = _REGULAR_TET + rng.normal(0.0, 0.2, (4, 3))
        else:
            p = rng.uniform(-1.0, 1.0, (4, 3))
        p = p * 10.0 ** rng.uniform(-2, 2) + rng.uniform(-3, 3, 3)
        det = np.linalg.det(np.array([p[1] - p[0], p[2] - p[0], p[3] - p[0]]))
        lmax = max(np.linalg.norm(p[i] - p[j]) for i in range(4) for j in range(i + 1, 4))
        if abs(det) < 1e-3 * lmax**3:
            continue
        if det < 0:
            p = p[[0, 2, 1, 3]]
        out.append(p)
    return np.array(out)


def _mesh_of(elements, kind):
    n, k, d = elements.shape
    points = np.ascontiguousarray(elements.reshape(n * k, d), dtype=np.float64)
    cells = np.arange(n * k, dtype=np.int64).reshape(n, k)
    return points, cells, core.Mesh(points, [(kind, cells)])


def _close(ours, theirs, rtol, atol=0.0):
    assert ours.shape == theirs.shape
    assert np.all(np.isfinite(ours)), "a valid element was reported invalid"
    bad = ~np.isclose(ours, theirs, rtol=rtol, atol=atol)
    assert not bad.any(), (
        f"{bad.sum()} of {len(ours)} differ; worst: ours {ours[bad][:3]} vs Verdict {theirs[bad][:3]}"
    )


def test_triangle_measures_match_verdict():
    tris = _random_triangles(np.random.default_rng(20240601), N_ELEMENTS)
    points, cells, mesh = _mesh_of(tris, "triangle")
    grid = _vtk_grid(points, cells, vtk.VTK_TRIANGLE)
    v = lambda name: _verdict(grid, "Triangle", name)  # noqa: E731
    q = mesh.quality

    _close(q("min-angle"), v("MinAngle"), rtol=1e-9, atol=1e-7)
    _close(q("max-angle"), v("MaxAngle"), rtol=1e-9, atol=1e-7)
    _close(q("area"), v("Area"), rtol=1e-9)
    _close(q("edge-ratio"), v("EdgeRatio"), rtol=1e-10)
    _close(1.0 / q("radius-ratio"), v("RadiusRatio"), rtol=1e-9)
    _close(q("radius-ratio"), v("NormalizedInradius"), rtol=1e-9)
    _close(1.0 / q("bank-smith"), v("AspectFrobenius"), rtol=1e-9)
    perimeter = q("perimeter")
    _close(q("max-edge") * perimeter / (4 * np.sqrt(3) * q("area")), v("AspectRatio"), rtol=1e-9)


def test_quad_measures_match_verdict():
    quads = _random_quads(np.random.default_rng(20240602), N_ELEMENTS)
    points, cells, mesh = _mesh_of(quads, "quad")
    grid = _vtk_grid(points, cells, vtk.VTK_QUAD)
    v = lambda name: _verdict(grid, "Quad", name)  # noqa: E731
    q = mesh.quality

    _close(q("min-angle"), v("MinAngle"), rtol=1e-9, atol=1e-7)
    _close(q("max-angle"), v("MaxAngle"), rtol=1e-9, atol=1e-7)
    _close(q("area"), v("Area"), rtol=1e-9)
    _close(q("edge-ratio"), v("EdgeRatio"), rtol=1e-10)


def test_tetra_measures_match_verdict():
    tets = _random_tets(np.random.default_rng(20240603), N_ELEMENTS)
    points, cells, mesh = _mesh_of(tets, "tetra")
    grid = _vtk_grid(points, cells, vtk.VTK_TETRA)
    v = lambda name: _verdict(grid, "Tet", name)  # noqa: E731
    q = mesh.quality

    # Verdict's tet "minimum angle" takes the angles between the normals of faces abc, abd, acd,
    # bcd as given by fixed cross products, two of which point inwards and two outwards: at edges
    # 0-2 and 1-3 it measures pi minus the dihedral. Over the three even relabellings that put
    # each pair of opposite edges in that position, its minimum is therefore
    # min(min dihedral, 180 - max dihedral), which we check exactly.
    relabelled = [
        _verdict(_vtk_grid(points, cells[:, perm], vtk.VTK_TETRA), "Tet", "MinAngle")
        for perm in ([0, 1, 2, 3], [0, 2, 3, 1], [0, 3, 1, 2])
    ]
    verdict_min = np.minimum.reduce(relabelled)
    ours = np.minimum(q("min-dihedral"), 180.0 - q("max-dihedral"))
    _close(ours, verdict_min, rtol=1e-9, atol=1e-7)
    # Where no dihedral is obtuse the supplements never win, and the true minimum is attained.
    acute = q("max-dihedral") < 90.0
    assert acute.sum() > 300
    _close(q("min-dihedral")[acute], verdict_min[acute], rtol=1e-9, atol=1e-7)
    _close(q("volume"), v("Volume"), rtol=1e-9)
    _close(q("inradius"), v("Inradius"), rtol=1e-9)
    _close(q("edge-ratio"), v("EdgeRatio"), rtol=1e-10)
    _close(1.0 / q("radius-ratio"), v("RadiusRatio"), rtol=1e-9)
    _close(q("mean-ratio") ** 1.5, v("MeanRatio"), rtol=1e-9)
    _close(q("max-edge") / (2 * np.sqrt(6) * q("inradius")), v("AspectRatio"), rtol=1e-9)


def test_inapplicable_measures_are_nan_and_unknown_names_raise():
    tris = _random_triangles(np.random.default_rng(5), 10)
    _, _, mesh = _mesh_of(tris, "triangle")
    assert np.all(np.isnan(mesh.quality("min-dihedral")))
    assert np.all(np.isnan(mesh.quality("volume")))
    assert np.all(np.isfinite(mesh.quality("min-angle")))
    with pytest.raises(ValueError, match="unknown measure"):
        mesh.quality("no-such-measure")
