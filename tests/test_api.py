"""The public Python API: smooth / quality / smooth_mesh / quality_mesh.

Oracles are independent of the core: corner and dihedral angles from plain vector geometry
(qcsmooth.report, itself checked against closed forms in test_report.py), signed areas and
volumes from numpy, numpy percentiles, and closed-form optima (equilateral triangles).
"""

import math

import meshio
import numpy as np
import pytest

import qcsmooth
from qcsmooth._api import optimal_available
from conftest import DATA, boundary_mask_square, grid_quad, grid_tri, signed_areas, tet_cube, tilt, untilt
from qcsmooth.report import corner_angles, dihedral_angles


def _has_criterion(name):
    return optimal_available() and name in [c["name"] for c in qcsmooth.criteria()]


def _tet_volumes(p, t):
    a, b, c, d = (p[t[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


# ---------------------------------------------------------------- catalogues


def test_measures_and_criteria_catalogues():
    ms = qcsmooth.measures()
    names = [m["name"] for m in ms]
    assert len(names) == len(set(names)) and "min-angle" in names
    for m in ms:
        assert set(m) >= {"name", "kinds", "higher_is_better", "unit", "description"}
        assert set(m["kinds"]) <= {"triangle", "quad", "tetra", "simplex4", "simplex5", "simplex6"} and m["kinds"]
        assert isinstance(m["higher_is_better"], bool)
    for c in qcsmooth.criteria():
        assert set(c) >= {"name", "kinds", "dims", "quasi_convex", "description"}
        assert c["dims"] and all(d >= 2 for d in c["dims"])
        # Each kind matches a dimension it lists: triangles and quads 2, tetrahedra 3,
        # d-simplices d.
        assert ("triangle" in c["kinds"] or "quad" in c["kinds"]) == (2 in c["dims"])
        assert ("tetra" in c["kinds"]) == (3 in c["dims"])
        for d in (4, 5, 6):
            assert (f"simplex{d}" in c["kinds"]) == (d in c["dims"])


# ---------------------------------------------------------------- smooth


@pytest.mark.parametrize("boundary", ["fixed", "slide"])
@pytest.mark.parametrize("method", ["laplace", "smart-laplace", "optimal", "combined"])
def test_smooth_keeps_boundary_and_validity(method, boundary):
    if method in ("optimal", "combined") and not optimal_available():
        pytest.skip("optimal placement not available in this build")
    pts, tri = grid_tri(6, 0.35, seed=21)
    new, rep = qcsmooth.smooth(pts, tri, method=method, sweeps=10, boundary=boundary)
    assert new.shape == pts.shape and new.dtype == np.float64
    b = boundary_mask_square(pts)
    if boundary == "fixed" or method in ("laplace", "smart-laplace"):
        assert np.array_equal(new[b], pts[b])  # bit-identical
    else:
        # Sliding: every side vertex keeps its side's coordinate bit for bit, inside the side;
        # the corners stay.
        on_x = np.isin(pts[:, 1], (0.0, 1.0))
        on_y = np.isin(pts[:, 0], (0.0, 1.0))
        assert np.array_equal(new[on_x, 1], pts[on_x, 1]) and np.array_equal(new[on_y, 0], pts[on_y, 0])
        assert np.array_equal(new[on_x & on_y], pts[on_x & on_y])
        assert np.all((new[b] >= 0.0) & (new[b] <= 1.0))
    assert np.all(signed_areas(new, tri) > 0)
    assert rep.method == method and rep.n_vertices == len(pts) and rep.n_cells == len(tri)
    assert rep.moved == int(np.any(new != pts, axis=1).sum()) > 0
    # combined runs up to 10 smart-Laplacian sweeps and then up to 10 optimal ones; each batch
    # of joint steps (optimal's default on planar meshes) is followed by up to 5 more
    assert 1 <= len(rep.sweeps) <= (20 if method == "combined" else 10) + 5 * rep.joint
    for s in rep.sweeps:
        assert set(s) >= {"sweep", "moved", "visited", "max_move", "worst"}


@pytest.mark.parametrize("method", ["smart-laplace", "optimal"])
def test_smooth_never_lowers_the_worst_angle(method):
    if method == "optimal" and not _has_criterion("min-angle"):
        pytest.skip("min-angle criterion not available")
    pts, tri = grid_tri(7, 0.4, seed=22)
    kw = {"criterion": "min-angle"} if method == "optimal" else {"measure": "min-angle"}
    new, rep = qcsmooth.smooth(pts, tri, method=method, **kw)
    before = corner_angles(pts, tri).min()
    after = corner_angles(new, tri).min()
    assert after >= before - 1e-9
    assert after > before + 1.0  # and it really improves this mesh
    assert rep.worst_before == pytest.approx(before, abs=1e-6)
    assert rep.worst_after == pytest.approx(after, abs=1e-6)
    assert rep.judged_by == "min-angle"


def test_fixed_vertices_do_not_move():
    pts, tri = grid_tri(6, 0.35, seed=23)
    interior = np.flatnonzero(~boundary_mask_square(pts))
    pick = interior[::3]
    new, rep = qcsmooth.smooth(pts, tri, method="laplace", fixed=pick)
    assert np.array_equal(new[pick], pts[pick])
    mask = np.zeros(len(pts), bool)
    mask[pick] = True
    new2, _ = qcsmooth.smooth(pts, tri, method="laplace", fixed=mask)
    assert np.array_equal(new, new2)
    free = np.setdiff1d(interior, pick)
    assert np.any(new[free] != pts[free])


def test_cell_forms_are_equivalent():
    pts, tri = grid_tri(5, 0.3, seed=24)
    a, _ = qcsmooth.smooth(pts, tri, method="smart-laplace")
    b, _ = qcsmooth.smooth(pts, {"triangle": tri}, method="smart-laplace")
    c, _ = qcsmooth.smooth(pts, [("triangle", tri.astype(np.int32))], method="smart-laplace")
    d, _ = qcsmooth.smooth(pts.tolist(), tri.tolist(), method="smart-laplace")
    for x in (b, c, d):
        assert np.array_equal(a, x)


def test_quads_as_single_array_in_2d():
    pts, quad = grid_quad(5, 0.25, seed=25)
    new, rep = qcsmooth.smooth(pts, quad, method="smart-laplace")
    assert rep.n_cells == len(quad)
    # Quads stay convex: every corner angle below 180 degrees, and the area is preserved.
    ang = corner_angles(new, quad)
    assert np.all(ang < 180.0) and np.allclose(ang.sum(axis=1), 360.0)


def test_deterministic():
    pts, tri = grid_tri(6, 0.35, seed=26)
    for method in ["smart-laplace"] + (["optimal"] if _has_criterion("min-angle") else []):
        a, ra = qcsmooth.smooth(pts, tri, method=method)
        b, rb = qcsmooth.smooth(pts.copy(), tri.copy(), method=method)
        assert a.tobytes() == b.tobytes()
        assert ra.sweeps == rb.sweeps


def test_tilted_plane_is_smoothed_in_its_plane():
    pts2, tri = grid_tri(6, 0.35, seed=27)
    pts3 = tilt(pts2)
    new3, rep3 = qcsmooth.smooth(pts3, tri, method="smart-laplace")
    new2, rep2 = qcsmooth.smooth(pts2, tri, method="smart-laplace")
    assert new3.shape == (len(pts2), 3)
    scale = np.abs(pts3).max()
    np.testing.assert_allclose(new3[:, 2], new3[:, 0] + new3[:, 1], rtol=0, atol=1e-12 * scale)
    # The same motion as in the plane's own coordinates (smoothing is invariant under rigid motions).
    np.testing.assert_allclose(untilt(new3), new2, rtol=0, atol=1e-9)
    b = boundary_mask_square(pts2)
    assert np.array_equal(new3[b], pts3[b])
    assert rep3.moved == rep2.moved


def test_axis_plane_keeps_the_constant_coordinate_exactly():
    pts, tri = grid_tri(5, 0.3, seed=28)
    xz = np.column_stack([pts[:, 0], np.full(len(pts), -2.5), pts[:, 1]])
    new, _ = qcsmooth.smooth(xz, tri, method="smart-laplace")
    assert np.all(new[:, 1] == -2.5)


def test_tetra_smoothing():
    p, t = tet_cube(3, 0.25, seed=29)
    new, rep = qcsmooth.smooth(p, t, method="smart-laplace")
    assert np.all(_tet_volumes(new, t) > 0)
    outer = np.any((p == 0) | (p == 1), axis=1)
    assert np.array_equal(new[outer], p[outer])
    assert dihedral_angles(new, t).min() >= dihedral_angles(p, t).min() - 1e-9


def test_progress_callback_sees_every_sweep_and_can_stop():
    pts, tri = grid_tri(6, 0.35, seed=30)
    seen = []
    _, rep = qcsmooth.smooth(pts, tri, method="laplace", sweeps=5, tol=0.0, progress=lambda s: seen.append(dict(s)))
    assert [s["sweep"] for s in seen] == list(range(1, len(rep.sweeps) + 1))
    assert seen == rep.sweeps
    calls = []

    def stop(s):
        calls.append(s)
        return False

    with pytest.raises(qcsmooth.StoppedError):
        qcsmooth.smooth(pts, tri, method="laplace", sweeps=5, tol=0.0, progress=stop)
    assert len(calls) == 1


def test_equilateral_optimum(data_file):
    """equil_tri2: optimal placement of the two free vertices makes all ten triangles equilateral."""
    if not _has_criterion("min-angle"):
        pytest.skip("min-angle criterion not available")
    mesh = meshio.read(DATA / "equil_tri2.vtk")
    out, rep = qcsmooth.smooth_mesh(mesh, method="optimal", criterion="min-angle", sweeps=50, tol=1e-12)
    ang = corner_angles(out.points, out.cells[0].data)
    np.testing.assert_allclose(ang, 60.0, atol=1e-5)


def test_options_are_validated():
    pts, tri = grid_tri(3)
    with pytest.raises(qcsmooth.InvalidOptionError, match="method"):
        qcsmooth.smooth(pts, tri, method="fast")
    with pytest.raises(qcsmooth.InvalidOptionError, match="did you mean 'min-angle'"):
        qcsmooth.smooth(pts, tri, measure="min-angel")
    with pytest.raises(qcsmooth.InvalidOptionError, match="criterion"):
        qcsmooth.smooth(pts, tri, method="optimal", criterion="no-such-criterion")
    with pytest.raises(qcsmooth.InvalidOptionError):
        qcsmooth.smooth(pts, tri, sweeps=-1)
    with pytest.raises(qcsmooth.InvalidOptionError):
        qcsmooth.smooth(pts, tri, tol=float("nan"))
    with pytest.raises(qcsmooth.InvalidOptionError):
        qcsmooth.smooth(pts, tri, fixed=np.zeros(3, bool))
    with pytest.raises(qcsmooth.IndexRangeError):
        qcsmooth.smooth(pts, tri, fixed=[len(pts)])
    with pytest.raises(qcsmooth.InvalidOptionError):
        qcsmooth.smooth(np.zeros((4, 4)), tri)


def test_a_0_1_integer_fixed_array_is_not_taken_for_indices():
    """A 'fixed' point-data array read as integers (VTK bit arrays come back as uint8) passed as
    ``fixed=``: taken for vertex indices it fixed vertices 0 and 1 and left the marked ones
    free. It is refused with a message; as bool it fixes the marked vertices."""
    pts, tri = grid_tri(4, 0.3)
    mask = np.zeros(len(pts), dtype=np.uint8)
    mask[[7, 8, 12]] = 1
    with pytest.raises(qcsmooth.InvalidOptionError, match="0s and 1s.*bool"):
        qcsmooth.smooth(pts, tri, method="laplace", fixed=mask)
    new, _ = qcsmooth.smooth(pts, tri, method="laplace", fixed=mask.astype(bool))
    np.testing.assert_array_equal(new[[7, 8, 12]], pts[[7, 8, 12]])
    assert not np.array_equal(new, pts)
    new, _ = qcsmooth.smooth(pts, tri, method="laplace", fixed=[7, 8, 12])  # indices still work
    np.testing.assert_array_equal(new[[7, 8, 12]], pts[[7, 8, 12]])


@pytest.mark.parametrize("crit", ["min-angle", "max-angle", "min-total-edge-length", "min-mean-ratio"])
@pytest.mark.parametrize("v", [-1, -(2**70), 10**6, 2**70])
def test_placing_a_vertex_that_is_not_there(crit, v):
    """place_vertex with a negative or too large vertex: a one-line InvalidOptionError, the same
    for every criterion (a negative vertex raised OverflowError, the Weber placement said 'out
    of range' and the others 'does not exist')."""
    from qcsmooth import _core

    if crit == "min-mean-ratio":
        p, cells = tet_cube(2)
        mesh = _core.Mesh(p, [("tetra", cells)])
    else:
        p, cells = grid_tri(3)
        mesh = _core.Mesh(p, [("triangle", cells)])
    with pytest.raises(qcsmooth.InvalidOptionError, match=rf"vertex {v} does not exist \(the mesh has {len(p)} vertices\)"):
        mesh.place_vertex(v, [(crit, 1.0)])
    with pytest.raises(qcsmooth.InvalidOptionError, match="vertex must be an integer, got 1.5"):
        mesh.place_vertex(1.5, [(crit, 1.0)])
    assert "x" in mesh.place_vertex(np.int64(4), [(crit, 1.0)])


@pytest.mark.parametrize("option, value", [
    ("tol", "1e-3"), ("tol", None), ("tol", True), ("only_below", "30"), ("only_below", [30.0]),
    ("seed", -1), ("seed", 2**64), ("seed", "7"), ("seed", 1.5),
])
def test_option_values_of_the_wrong_type_are_invalid_options(option, value):
    """A string, None, a negative or too large seed: a one-line InvalidOptionError naming the
    option (they raised numpy's TypeError about 'isfinite', or OverflowError, before)."""
    pts, tri = grid_tri(3)
    with pytest.raises(qcsmooth.InvalidOptionError, match=option):
        qcsmooth.smooth(pts, tri, method="laplace", sweeps=1, **{option: value})
    for seed in (0, 2**64 - 1, np.uint64(5)):
        qcsmooth.smooth(pts, tri, method="laplace", sweeps=1, seed=seed)


# ---------------------------------------------------------------- quality


def test_quality_angles_match_geometry():
    pts, tri = grid_tri(6, 0.35, seed=31)
    q = qcsmooth.quality(pts, tri)
    ang = corner_angles(pts, tri)
    np.testing.assert_allclose(q["min-angle"], ang.min(axis=1), rtol=1e-9, atol=1e-9)
    if "max-angle" in q:
        np.testing.assert_allclose(q["max-angle"], ang.max(axis=1), rtol=1e-9, atol=1e-9)
    s = q.stats["min-angle"]
    v = ang.min(axis=1)
    assert s.count == len(tri)
    assert s.min == pytest.approx(v.min()) and s.max == pytest.approx(v.max()) and s.mean == pytest.approx(v.mean())
    np.testing.assert_allclose([s.p5, s.p50, s.p95], np.percentile(q["min-angle"], [5, 50, 95]))
    assert s.worst == np.argsort(q["min-angle"], kind="stable")[:5].tolist()
    assert q.n_inverted == 0 and q.n_degenerate == 0 and q.kinds == ["triangle"]
    d = q.to_dict()
    assert d["measures"]["min-angle"]["min"] == pytest.approx(v.min())


def test_quality_of_tets_matches_geometry():
    p, t = tet_cube(2, 0.2, seed=32)
    q = qcsmooth.quality(p, t)
    assert q.kinds == ["tetra"] and q.dim == 3
    if "min-dihedral" in q:
        np.testing.assert_allclose(q["min-dihedral"], dihedral_angles(p, t).min(axis=1), rtol=1e-9, atol=1e-9)
    if "volume" in q:
        np.testing.assert_allclose(q["volume"], _tet_volumes(p, t), rtol=1e-9, atol=1e-15)


def test_quality_reports_inverted_cells_instead_of_refusing():
    pts, tri = grid_tri(4, 0.0)
    tri = tri.copy()
    tri[5] = tri[5][[0, 2, 1]]  # one cell turned over
    q = qcsmooth.quality(pts, tri)
    assert q.inverted == [5] and q.n_inverted == 1
    assert q.validity.tolist() == [2 if i == 5 else 0 for i in range(len(tri))]
    assert math.isnan(q["min-angle"][5]) and np.all(np.isfinite(np.delete(q["min-angle"], 5)))


def test_quality_of_mixed_mesh(data_file):
    mesh = meshio.read(DATA / "hybrid_3quad_1tri.vtk")
    q = qcsmooth.quality_mesh(mesh)
    assert set(q.kinds) == {"triangle", "quad"} and q.n_cells == 4
    assert q.kind_counts == {"triangle": 1, "quad": 3}


# ---------------------------------------------------------------- meshio meshes


def _mesh_with_features():
    pts, tri = grid_tri(6, 0.35, seed=33)
    n = len(pts)
    pts3 = np.column_stack([pts, np.zeros(n)])
    interior = np.flatnonzero(~boundary_mask_square(pts))
    line = np.array([[interior[0], interior[1]], [interior[1], interior[2]]])
    fixed = np.zeros(n)
    fixed[interior[10]] = 1
    return meshio.Mesh(
        pts3,
        [("line", line), ("triangle", tri), ("vertex", np.array([[interior[5]]]))],
        point_data={"fixed": fixed, "T": np.arange(n, dtype=float)},
        cell_data={"tag": [np.array([7, 8]), np.arange(len(tri)), np.array([9])]},
        field_data={"wall": np.array([1, 1])},
    ), interior


def test_smooth_mesh_carries_data_and_fixes_features():
    mesh, interior = _mesh_with_features()
    out, rep = qcsmooth.smooth_mesh(mesh, method="laplace")
    assert [c.type for c in out.cells] == ["line", "triangle", "vertex"]
    for a, b in zip(out.cells, mesh.cells):
        assert np.array_equal(a.data, b.data)
    assert set(out.point_data) == {"fixed", "T"} and set(out.cell_data) == {"tag"}
    assert np.array_equal(out.cell_data["tag"][1], mesh.cell_data["tag"][1])
    assert "wall" in out.field_data
    keep = [interior[0], interior[1], interior[2], interior[5], interior[10]]
    assert np.array_equal(out.points[keep], mesh.points[keep])
    others = np.setdiff1d(interior, keep)
    assert np.any(out.points[others] != mesh.points[others])
    assert mesh.points is not out.points  # the input mesh is not modified
    assert rep.n_cells == len(mesh.cells[1].data)


def test_quality_mesh_counts_cell_ids_over_all_blocks():
    mesh, _ = _mesh_with_features()
    tri = mesh.cells[1].data.copy()
    tri[4] = tri[4][[0, 2, 1]]
    bad = meshio.Mesh(mesh.points, [mesh.cells[0], ("triangle", tri)])
    q = qcsmooth.quality_mesh(bad)
    assert q.inverted == [2 + 4]  # two line cells come first in the file
    assert q.cell_ids[0] == 2


def test_smooth_mesh_with_allow_inverted_leaves_inverted_cells_alone():
    pts, tri = grid_tri(6, 0.3, seed=34)
    tri = tri.copy()
    tri[20] = tri[20][[0, 2, 1]]
    mesh = meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)])
    with pytest.raises(qcsmooth.InvertedElementsError):
        qcsmooth.smooth_mesh(mesh)
    with pytest.warns(qcsmooth.QcsmoothWarning, match="1 inverted cell"):
        out, rep = qcsmooth.smooth_mesh(mesh, allow_inverted=True)
    assert np.array_equal(out.points[tri[20]], mesh.points[tri[20]])
    assert rep.diagnostics["inverted"] == [20]
    ok = np.delete(np.arange(len(tri)), 20)
    assert np.all(signed_areas(out.points[:, :2], tri[ok]) > 0)


def test_unused_vertices_stay_put():
    pts, tri = grid_tri(5, 0.3, seed=35)
    extra = np.vstack([pts, [[0.5, 0.5], [3.0, 3.0]]])  # two vertices no cell uses
    new, rep = qcsmooth.smooth(extra, tri, method="smart-laplace")
    assert np.array_equal(new[-2:], extra[-2:])
    ref, _ = qcsmooth.smooth(pts, tri, method="smart-laplace")
    assert np.array_equal(new[:-2], ref)


@pytest.mark.parametrize("tilted", [False, True])
def test_an_unused_vertex_off_the_plane_does_not_make_a_planar_mesh_non_planar(tilted):
    """The plane of a planar mesh given with three coordinates is its cells' plane: a stray
    vertex no cell uses (once refused as 'not planar') stays where it is, bit for bit, and the
    cells are smoothed as without it."""
    pts, tri = grid_tri(5, 0.3, seed=38)
    p3 = np.column_stack([pts, np.zeros(len(pts))])
    if tilted:
        rot = np.linalg.qr(np.random.default_rng(4).normal(size=(3, 3)))[0]
        p3 = p3 @ rot.T + [1.0, -2.0, 0.5]
    extra = np.vstack([p3, [[0.5, 0.5, 7.0]]])
    new, rep = qcsmooth.smooth(extra, tri, method="combined")
    assert np.array_equal(new[-1], extra[-1])
    ref, _ = qcsmooth.smooth(p3, tri, method="combined")
    assert np.array_equal(new[:-1], ref)
    assert rep.moved > 0
    # A non-finite coordinate is still refused, named by its id in the input (vertex 7 of
    # the grid, 8 once an unused vertex is inserted before it).
    bad = extra.copy()
    bad[7, 1] = np.nan
    with pytest.raises(qcsmooth.NonFiniteError, match="vertex 8$"):
        qcsmooth.smooth(np.vstack([bad[:3], [[0.0, 0.0, 9.0]], bad[3:]]), np.where(tri >= 3, tri + 1, tri))


def test_smooth_mesh_with_two_coordinates():
    pts, tri = grid_tri(5, 0.3, seed=36)
    out, _ = qcsmooth.smooth_mesh(meshio.Mesh(pts, [("triangle", tri)]), method="smart-laplace")
    assert out.points.shape == pts.shape
    ref, _ = qcsmooth.smooth(pts, tri, method="smart-laplace")
    assert np.array_equal(out.points, ref)


def test_duplicate_cells_warn_in_the_api():
    pts, tri = grid_tri(4, 0.2, seed=37)
    with pytest.warns(qcsmooth.QcsmoothWarning, match="1 duplicate cell"):
        new, rep = qcsmooth.smooth(pts, np.vstack([tri, tri[3:4]]))
    assert rep.diagnostics["duplicates"] == [len(tri)]
    assert np.array_equal(new[tri[3]], pts[tri[3]])


def test_smooth_mesh_output_shares_no_array_with_its_input():
    """The smoothed meshio.Mesh owns its cells, data and sets: changing them leaves the input
    as it was (they were the input's own arrays)."""
    import meshio

    p, t = grid_tri(5, 0.3)
    mesh = meshio.Mesh(np.c_[p, np.zeros(len(p))], [("triangle", t)],
                       point_data={"w": np.arange(len(p), dtype=float)},
                       cell_data={"region": [np.ones(len(t), dtype=np.int64)]},
                       field_data={"wall": np.array([1, 2])},
                       point_sets={"corner": np.array([0])}, cell_sets={"all": [np.arange(len(t))]})
    before = (mesh.cells[0].data.copy(), mesh.point_data["w"].copy(), mesh.cell_data["region"][0].copy(),
              mesh.field_data["wall"].copy(), mesh.point_sets["corner"].copy(), mesh.cell_sets["all"][0].copy())
    out, _ = qcsmooth.smooth_mesh(mesh, sweeps=2)
    out.cells[0].data[0, 0] = 99
    out.point_data["w"][:] = -1.0
    out.cell_data["region"][0][:] = 7
    out.field_data["wall"][0] = 5
    out.point_sets["corner"][0] = 3
    out.cell_sets["all"][0][0] = 4
    after = (mesh.cells[0].data, mesh.point_data["w"], mesh.cell_data["region"][0], mesh.field_data["wall"],
             mesh.point_sets["corner"], mesh.cell_sets["all"][0])
    assert all(np.array_equal(a, b) for a, b in zip(before, after))


def _two_regions(points, cells, kind, split_x):
    """The cells split into region 1 (centroid x below split_x) and 2, as a gmsh file tags them."""
    tag = np.where(points[cells].mean(axis=1)[:, 0] < split_x, 1, 2)
    return meshio.Mesh(points, [(kind, cells)], cell_data={"gmsh:physical": [tag]}), tag


@pytest.mark.parametrize("kind", ["triangle", "quad", "tetra"])
@pytest.mark.parametrize("name", ["gmsh:physical", "medit:ref"])
def test_region_interfaces_keep_every_region(kind, name):
    # Two regions meeting along the plane (line) x = 1/2, a grid plane: its vertices are moved
    # within it, the others perturbed. Where the regions meet, vertices slide within the
    # interface (x stays 1/2 exactly) or, with boundary="fixed", stay; so each region's area or
    # volume is the same. Without the tags the same vertices leave the plane.
    if kind == "tetra":
        pts, cells = tet_cube(4, perturb=0.0)
    elif kind == "quad":
        pts, cells = grid_quad(8, perturb=0.0)
    else:
        pts, cells = grid_tri(8, perturb=0.0)
    rng = np.random.default_rng(5)
    d = pts.shape[1]
    inner = np.all((pts > 1e-9) & (pts < 1 - 1e-9), axis=1)
    on = np.abs(pts[:, 0] - 0.5) < 1e-9
    pts = pts.copy()
    pts[:, 0][on] = 0.5
    amount = 0.08 if kind == "tetra" else 0.04  # a third of the spacing
    move = rng.uniform(-amount, amount, size=(len(pts), d))
    move[on, 0] = 0.0
    pts[inner] += move[inner]
    mesh, tag = _two_regions(pts, cells, kind, 0.5)
    mesh.cell_data = {name: mesh.cell_data["gmsh:physical"]}
    assert on.sum() > 4

    def measure(p):
        if kind == "tetra":
            a, b, c, e = (p[cells[:, i]] for i in range(4))
            return np.einsum("ij,ij->i", np.cross(b - a, c - a), e - a) / 6
        x, y = p[cells][..., 0], p[cells][..., 1]
        return 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)

    for boundary in ("slide", "fixed"):
        out, _ = qcsmooth.smooth_mesh(mesh, method="optimal", sweeps=3, boundary=boundary)
        assert np.all(out.points[on, 0] == 0.5)
        if boundary == "fixed":
            assert np.array_equal(out.points[on], pts[on])
        else:
            assert np.count_nonzero(np.any(out.points[on] != pts[on], axis=1)) >= 2
        assert np.all(measure(out.points) > 0)
        for region in (1, 2):
            before, after = measure(pts)[tag == region].sum(), measure(out.points)[tag == region].sum()
            assert after == pytest.approx(before, rel=1e-12, abs=1e-15)
    untagged, _ = qcsmooth.smooth_mesh(meshio.Mesh(pts, [(kind, cells)]), method="optimal", sweeps=3)
    assert np.any(untagged.points[on & inner, 0] != 0.5)
    # `quality` counts the interface's vertices among the boundary features, as the run does.
    kinds = qcsmooth.quality_mesh(mesh).diagnostics["vertex_kinds"]
    plain = qcsmooth.quality_mesh(meshio.Mesh(pts, [(kind, cells)])).diagnostics["vertex_kinds"]
    assert plain["interior"] - kinds["interior"] == np.count_nonzero(on & inner)


def _cube_cut_at_half(seed):
    """A Kuhn cube of tetrahedra, the vertices off its faces and off the plane x = 1/2
    perturbed (the interface of its two halves stays flat)."""
    pts, cells = tet_cube(4, perturb=0.0)
    rng = np.random.default_rng(seed)
    inner = np.all((pts > 1e-9) & (pts < 1 - 1e-9), axis=1) & (np.abs(pts[:, 0] - 0.5) > 1e-9)
    pts = pts.copy()
    pts[inner] += rng.uniform(-0.08, 0.08, size=(int(inner.sum()), 3))
    return pts, cells


@pytest.mark.parametrize("tags", [(1, 2), (2**53, 2**53 + 1), (2**64 - 2, 2**64 - 1)])
def test_region_tags_compare_exactly(tags):
    # Integer tags that a float64 cannot tell apart are two regions all the same: the
    # interface x = 1/2 stays flat and each region keeps its volume.
    pts, cells = _cube_cut_at_half(2)
    dtype = np.uint64 if tags[1] >= 2**63 else np.int64
    tag = np.where(pts[cells].mean(axis=1)[:, 0] < 0.5, tags[0], tags[1]).astype(dtype)
    out, _ = qcsmooth.smooth_mesh(meshio.Mesh(pts, [("tetra", cells)], cell_data={"gmsh:physical": [tag]}),
                                  method="optimal", sweeps=3)
    on = np.abs(pts[:, 0] - 0.5) < 1e-12
    assert np.all(out.points[on, 0] == 0.5)


@pytest.mark.parametrize("kind", ["names", "booleans", "objects"])
def test_region_tags_of_names_and_booleans_are_regions(kind):
    # Tags that are names ("steel", "air") or booleans give regions as numbers do; values with
    # no order (Python objects) are passed over with a warning, and the interface then moves.
    pts, cells = _cube_cut_at_half(4)
    low = pts[cells].mean(axis=1)[:, 0] < 0.5
    tag = {"names": np.where(low, "steel", "air"), "booleans": low,
           "objects": np.array([object() for _ in low], dtype=object)}[kind]
    mesh = meshio.Mesh(pts, [("tetra", cells)], cell_data={"gmsh:physical": [tag]})
    on = np.abs(pts[:, 0] - 0.5) < 1e-12
    if kind == "objects":
        with pytest.warns(qcsmooth.QcsmoothWarning, match="'gmsh:physical' holds object values"):
            out, _ = qcsmooth.smooth_mesh(mesh, method="optimal", sweeps=3)
        assert np.any(out.points[on, 0] != 0.5)
    else:
        out, _ = qcsmooth.smooth_mesh(mesh, method="optimal", sweeps=3)
        assert np.all(out.points[on, 0] == 0.5)

