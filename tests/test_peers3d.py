"""The tetrahedral peer comparison (bench/peers3d.py): its independent numpy measures, checked
on the regular tetrahedron, against a second formula and against VTK's vtkMeshQuality; and its
peers (numpy Laplacian, gmsh Relocate3D, mmg3d, the qcsmooth command line) run on a small
perturbed mesh with the fixed vertices held exactly. The gmsh and mmg parts are skipped when
gmsh or the mmg3d binary (pymmg) is missing."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import peers3d  # noqa: E402

REGULAR = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)


@pytest.fixture(scope="module")
def small_case():
    """A 10^3-cube Kuhn grid (6,000 tets, 1,331 vertices), interior perturbed by 30%."""
    return peers3d.make_case("grid", "grid", 10, amount=0.3, seed=3)


def test_regular_tetrahedron():
    # Any orientation, position and scale: the measures are of the shape.
    for tet in ([0, 1, 2, 3], [1, 0, 2, 3]):
        t = np.array([tet])
        pts = 2.5 * REGULAR + [3.0, -1.0, 7.0]
        np.testing.assert_allclose(peers3d.dihedral_angles(pts, t), np.degrees(np.arccos(1 / 3)), rtol=1e-12)
        np.testing.assert_allclose(peers3d.solid_angles(pts, t), np.arccos(23 / 27), rtol=1e-12)
        np.testing.assert_allclose(peers3d.radius_ratios(pts, t), 1.0, rtol=1e-12)
    v = peers3d.signed_volumes(REGULAR, np.array([[0, 1, 2, 3], [1, 0, 2, 3]]))
    np.testing.assert_allclose(v, [-8 / 3, 8 / 3])  # edge 2 sqrt 2: volume 8/3


def test_kuhn_tetrahedron_and_degenerate():
    # The Kuhn tet of the unit cube (0, e1, e1+e2, e1+e2+e3), faces in the planes x = 1,
    # z = 0, x = y and y = z: dihedrals 90 (three), 60 (at edge 0-3) and 45 (two); solid
    # angles pi/12 at the two ends of the path, pi/4 at its middle vertices.
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]], float)
    t = np.array([[0, 1, 2, 3]])
    assert sorted(np.round(peers3d.dihedral_angles(pts, t)[0], 9)) == [45, 45, 60, 90, 90, 90]
    assert sorted(np.round(peers3d.solid_angles(pts, t)[0] / np.pi, 12)) == [round(x, 12) for x in (1 / 12, 1 / 12, 1 / 4, 1 / 4)]
    # A flat tet counts as inverted and has radius ratio 0.
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    q = peers3d.quality(flat, t)
    assert q.inverted == 1 and q.min_radius_ratio == 0.0


def test_solid_angles_agree_with_girard(small_case):
    # The solid angle at a vertex is the sum of the dihedral angles at its three edges minus pi.
    pts, tets = small_case.points, small_case.tets
    d = np.radians(peers3d.dihedral_angles(pts, tets))
    omega = peers3d.solid_angles(pts, tets)
    for v in range(4):
        at_v = [k for k, e in enumerate(peers3d._EDGES) if v in e]
        np.testing.assert_allclose(omega[:, v], d[:, at_v].sum(1) - np.pi, rtol=1e-9, atol=1e-12)


def _random_tets(seed=7, n=2000):
    """Random tetrahedra of every shape: 4 random points each, some squeezed towards a plane
    or a line (slivers, caps, needles), a quarter near-regular (acute)."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 4, 3))
    good = rng.random(n) < 0.25
    p[good] = REGULAR + 0.25 * rng.normal(size=(good.sum(), 4, 3))
    squash = ~good & (rng.random(n) < 0.4)
    p[squash, :, 2] *= rng.uniform(1e-3, 0.1, (squash.sum(), 1))
    needle = ~good & ~squash & (rng.random(n) < 0.3)
    p[needle, :, 1:] *= rng.uniform(1e-3, 0.1, (needle.sum(), 1, 1))
    pts = p.reshape(-1, 3)
    tets = np.arange(4 * n).reshape(n, 4)
    return pts, peers3d.orient(pts, tets)


@pytest.mark.parametrize("which", ["random tets", "perturbed mesh"])
def test_measures_match_vtk(which, small_case):
    vtk = pytest.importorskip("vtk")
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray, vtk_to_numpy

    pts, tets = _random_tets() if which == "random tets" else (small_case.points, small_case.tets)

    def verdict(cells, measure):
        grid = vtk.vtkUnstructuredGrid()
        vp = vtk.vtkPoints()
        vp.SetData(numpy_to_vtk(pts, deep=True))
        grid.SetPoints(vp)
        arr = vtk.vtkCellArray()
        arr.SetData(numpy_to_vtkIdTypeArray(np.arange(0, 4 * len(cells) + 1, 4, dtype=np.int64), deep=True),
                    numpy_to_vtkIdTypeArray(cells.astype(np.int64).ravel(), deep=True))
        grid.SetCells(vtk.VTK_TETRA, arr)
        f = vtk.vtkMeshQuality()
        f.SetInputData(grid)
        getattr(f, f"SetTetQualityMeasureTo{measure}")()
        f.Update()
        return vtk_to_numpy(f.GetOutput().GetCellData().GetArray("Quality")).astype(float)

    # Verdict's radius ratio is R / (3 r), the inverse of ours.
    np.testing.assert_allclose(1.0 / verdict(tets, "RadiusRatio"), peers3d.radius_ratios(pts, tets), rtol=1e-8)
    # Verdict's tet "minimum angle" measures the supplement of the dihedral at two opposite
    # edges (fixed cross products, two face normals inwards): over the three relabellings
    # that put each pair of opposite edges there, its minimum is min(min dihedral, 180 - max).
    d = peers3d.dihedral_angles(pts, tets)
    vmin = np.minimum.reduce([verdict(tets[:, p], "MinAngle") for p in ([0, 1, 2, 3], [0, 2, 3, 1], [0, 3, 1, 2])])
    np.testing.assert_allclose(np.minimum(d.min(1), 180 - d.max(1)), vmin, rtol=1e-8, atol=1e-8)
    acute = d.max(1) < 90
    assert acute.sum() > 100
    np.testing.assert_allclose(d.min(1)[acute], vmin[acute], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(np.abs(peers3d.signed_volumes(pts, tets)), verdict(tets, "Volume"), rtol=1e-9)


def test_perturbation_keeps_every_tet_valid(small_case):
    c = small_case
    assert len(c.tets) == 6000 and c.fixed.sum() == 602  # 11^3 - 9^3 boundary vertices
    assert peers3d.quality(c.points, c.tets).inverted == 0
    start, _ = peers3d.grid_mesh(10)
    np.testing.assert_array_equal(c.points[c.fixed], start[c.fixed])
    assert np.abs(c.points[~c.fixed] - start[~c.fixed]).max() > 0.01


def test_generated_meshes():
    pytest.importorskip("gmsh")
    pytest.importorskip("tetgen")
    for name, kind, h in [("holed-block", "gmsh", 0.2), ("tetgen-box", "tetgen", 0.25)]:
        c = peers3d.make_case(name, kind, h)
        assert 200 < len(c.tets) < 20000
        assert peers3d.quality(c.points, c.tets).inverted == 0
        assert np.array_equal(c.fixed, peers3d.boundary_vertices(c.tets, len(c.points)))
        assert 0 < c.fixed.sum() < len(c.points)


def test_peers_hold_the_fixed_vertices(small_case):
    skip = []
    try:
        import gmsh  # noqa: F401
    except ImportError:
        skip.append("gmsh-Relocate3D")
    if peers3d.mmg3d_executable() is None:
        skip.append("mmg3d-optim")
    rows = peers3d.run_case(small_case, criteria=["min-mean-ratio"], skip=skip, repeats=1)
    by = {r["method"]: r for r in rows}
    for method in ("laplace-numpy", "laplace", "smart-laplace", "gmsh-Relocate3D", "mmg3d-optim"):
        if method in skip:
            continue
        r = by[method]
        assert r["error"] is None, f"{method}: {r['error']}"
        # mmg scales the mesh into the unit box and back: at most one ulp (none on this unit
        # cube); every other smoother leaves the fixed vertices bit for bit.
        tol = np.spacing(1.0) if method == "mmg3d-optim" else 0.0
        assert r["fixed_moved"] <= tol, f"{method} moved a fixed vertex by {r['fixed_moved']}"
    # Rows of methods this build may not have are n/a rows, never a crash; if they ran, they
    # held the fixed vertices and inverted nothing.
    for method in ("optimal min-mean-ratio", "combined min-mean-ratio"):
        r = by[method]
        if r["error"] is None:
            assert r["fixed_moved"] == 0.0 and r["inverted"] == 0
    # The validity-keeping smoothers invert nothing and improve the worst tet.
    q0 = by["input"]["min_dihedral"]
    for method in ("smart-laplace", "gmsh-Relocate3D", "mmg3d-optim"):
        if method not in skip:
            assert by[method]["inverted"] == 0 and by[method]["min_dihedral"] > q0, method
    table = peers3d.markdown(rows)
    assert any("laplace-numpy" in line for line in table)


def test_gmsh_moves_the_boundary_of_a_plain_volume():
    # Why the fixed nodes go on a surface entity: with every node on the volume entity,
    # Relocate3D moves boundary nodes too.
    pytest.importorskip("gmsh")
    c = peers3d.make_case("grid", "grid", 5, amount=0.3, seed=1)
    held, _ = peers3d.gmsh_relocate(c.points, c.tets, c.fixed, sweeps=5)
    loose, _ = peers3d.gmsh_relocate(c.points, c.tets, c.fixed, sweeps=5, fixed_on_volume=True)
    assert np.abs(held[c.fixed] - c.points[c.fixed]).max() == 0.0
    assert np.abs(loose[c.fixed] - c.points[c.fixed]).max() > 1e-3


def test_mmg_required_vertices_hold_interior_vertices(tmp_path, small_case):
    # Up to one ulp (mmg's scaling into the unit box and back), like its boundary.
    if peers3d.mmg3d_executable() is None:
        pytest.skip("no mmg3d binary (pymmg)")
    c = small_case
    rng = np.random.default_rng(0)
    fixed = c.fixed.copy()
    extra = rng.choice(np.flatnonzero(~fixed), 100, replace=False)
    fixed[extra] = True
    out, _ = peers3d.mmg_optim(c.points, c.tets, fixed, tmp_path)
    assert np.all(np.abs(out[fixed] - c.points[fixed]) <= np.spacing(np.abs(c.points[fixed])))
    assert np.abs(out[~fixed] - c.points[~fixed]).max() > 0


@pytest.mark.parametrize("name,kind,h", [("holed-block", "gmsh", 0.2), ("tetgen-box", "tetgen", 0.25)])
def test_optimal_placement_beats_every_peer_on_the_minimum_dihedral(name, kind, h):
    # The property the tetrahedral criteria are for: with the same input and the same fixed
    # vertices, qcsmooth's default tetrahedral criterion reaches a minimum dihedral angle at
    # least as high as gmsh's Relocate3D and mmg3d moving vertices only, inverting nothing
    # (all measured here with numpy).
    pytest.importorskip("gmsh")
    pytest.importorskip(kind)
    case = peers3d.make_case(name, kind, h)
    skip = [] if peers3d.mmg3d_executable() is not None else ["mmg3d-optim"]
    rows = peers3d.run_case(case, criteria=["min-mean-ratio"], skip=skip, repeats=1)
    by = {r["method"]: r for r in rows}
    ours = by["optimal min-mean-ratio"]
    assert ours["error"] is None, ours["error"]
    assert ours["inverted"] == 0 and ours["fixed_moved"] == 0.0
    for peer in ("gmsh-Relocate3D", "mmg3d-optim", "smart-laplace", "laplace-numpy"):
        if peer in by and by[peer]["error"] is None:
            assert ours["min_dihedral"] >= by[peer]["min_dihedral"], (peer, ours["min_dihedral"], by[peer]["min_dihedral"])
