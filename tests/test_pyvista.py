"""pyvista meshes through smooth_mesh / quality_mesh: same type back, points as the numpy and
meshio paths move them, cells and data carried, features fixed, one-line errors."""

import subprocess
import sys

import meshio
import numpy as np
import pytest

import qcsmooth
from conftest import grid_quad, grid_tri, tet_cube
from qcsmooth._api import optimal_available

pv = pytest.importorskip("pyvista")

TRI, QUAD, TET, LINE, VERTEX, POLY_LINE, HEX = 5, 9, 10, 3, 1, 4, 12
NODES = {TRI: 3, QUAD: 4, TET: 4}
KIND = {TRI: "triangle", QUAD: "quad", TET: "tetra"}

needs_optimal = pytest.mark.skipif(not optimal_available(), reason="this build has no optimal placement")


def _xyz(p):
    return np.column_stack([p, np.zeros(len(p))]) if p.shape[1] == 2 else np.array(p, dtype=np.float64)


def _mixed():
    """A perturbed square of quads in which every third quad is split into two triangles, so
    that triangles and quads interleave in cell order: [(vtk type, connectivity), ...]."""
    pts, quads = grid_quad(5, 0.25, seed=21)
    cells = []
    for i, q in enumerate(quads):
        if i % 3 == 1:
            cells += [(TRI, q[[0, 1, 2]]), (TRI, q[[0, 2, 3]])]
        else:
            cells.append((QUAD, q))
    return pts, cells


def _case(name):
    """(points (n, 3), [(vtk type, connectivity)] in cell order) of a named test mesh."""
    if name == "tri":
        p, t = grid_tri(6, 0.3, seed=22)
        return _xyz(p), [(TRI, c) for c in t]
    if name == "quad":
        p, q = grid_quad(5, 0.25, seed=23)
        return _xyz(p), [(QUAD, c) for c in q]
    if name == "mixed":
        p, cells = _mixed()
        return _xyz(p), cells
    p, t = tet_cube(3, 0.25, seed=24)
    return p, [(TET, c) for c in t]


def _grid(points, cells):
    flat = np.concatenate([np.r_[len(c), c] for _, c in cells]).astype(np.int64)
    types = np.array([t for t, _ in cells], dtype=np.uint8)
    return pv.UnstructuredGrid(flat, types, points)


def _polydata(points, cells, lines=None, verts=None):
    faces = np.concatenate([np.r_[len(c), c] for _, c in cells]).astype(np.int64)
    kw = {}
    if lines:
        kw["lines"] = np.concatenate([np.r_[len(c), c] for c in lines]).astype(np.int64)
    if verts:
        kw["verts"] = np.concatenate([np.r_[len(c), c] for c in verts]).astype(np.int64)
    return pv.PolyData(points, faces=faces, **kw)


def _with_data(mesh):
    n, m = mesh.n_points, mesh.n_cells
    mesh.point_data["temperature"] = np.linspace(0.0, 1.0, n)
    mesh.point_data["velocity"] = np.arange(3 * n, dtype=np.float64).reshape(n, 3)
    mesh.cell_data["material"] = (np.arange(m) % 4).astype(np.int32)
    mesh.cell_data["stress"] = np.arange(2 * m, dtype=np.float64).reshape(m, 2) * 0.5
    mesh.field_data["run"] = np.array([7, 8])
    return mesh


def _blocks(cells):
    """The numpy API's blocks, grouped by kind in cell order (as smooth_mesh groups them)."""
    out = {}
    for t, c in cells:
        if t in KIND:
            out.setdefault(KIND[t], []).append(c)
    order = [k for k in ("triangle", "quad", "tetra") if k in out]
    return [(k, np.array(out[k], dtype=np.int64)) for k in order]


def _cells_of(mesh):
    g = mesh if isinstance(mesh, pv.UnstructuredGrid) else mesh.cast_to_unstructured_grid()
    return np.asarray(g.celltypes).copy(), np.asarray(g.cell_connectivity).copy()


def _snapshot(mesh):
    return {
        "points": np.array(mesh.points, copy=True),
        "cells": _cells_of(mesh),
        "point_data": {k: np.array(mesh.point_data[k], copy=True) for k in mesh.point_data.keys()},
        "cell_data": {k: np.array(mesh.cell_data[k], copy=True) for k in mesh.cell_data.keys()},
    }


def _assert_same(snap, mesh, points=True):
    if points:
        assert np.array_equal(np.asarray(mesh.points), snap["points"])
    t, c = _cells_of(mesh)
    assert np.array_equal(t, snap["cells"][0]) and np.array_equal(c, snap["cells"][1])
    assert set(mesh.point_data.keys()) == set(snap["point_data"])
    for k, v in snap["point_data"].items():
        assert np.array_equal(np.asarray(mesh.point_data[k]), v), k
    assert set(mesh.cell_data.keys()) == set(snap["cell_data"])
    for k, v in snap["cell_data"].items():
        assert np.array_equal(np.asarray(mesh.cell_data[k]), v), k


CASES = [
    ("tri", "PolyData", "smart-laplace", None),
    ("tri", "UnstructuredGrid", "laplace", None),
    pytest.param("tri", "PolyData", "optimal", "min-angle", marks=needs_optimal),
    ("quad", "PolyData", "smart-laplace", None),
    ("quad", "UnstructuredGrid", "smart-laplace", None),
    ("mixed", "UnstructuredGrid", "smart-laplace", None),
    ("mixed", "PolyData", "laplace", None),
    ("tet", "UnstructuredGrid", "smart-laplace", None),
    pytest.param("tet", "UnstructuredGrid", "combined", None, marks=needs_optimal),
]


@pytest.mark.parametrize("name, cls, method, criterion", CASES)
def test_round_trip(name, cls, method, criterion):
    points, cells = _case(name)
    mesh = _with_data(_grid(points, cells) if cls == "UnstructuredGrid" else _polydata(points, cells))
    assert type(mesh).__name__ == cls
    before = _snapshot(mesh)
    out, rep = qcsmooth.smooth_mesh(mesh, method=method, criterion=criterion, sweeps=8)

    assert type(out) is type(mesh) and out is not mesh
    _assert_same(before, mesh)  # the input is not modified
    _assert_same(before, out, points=False)  # cells, point and cell data carried, in order
    assert np.array_equal(np.asarray(out.field_data["run"]), [7, 8])

    # Points moved exactly as the numpy API moves them, and as the meshio path does.
    blocks = _blocks(cells)
    ref, ref_rep = qcsmooth.smooth(points, blocks, method=method, criterion=criterion, sweeps=8)
    assert np.array_equal(np.asarray(out.points), ref)
    assert rep.sweeps == ref_rep.sweeps and rep.moved == ref_rep.moved > 0
    via_meshio, _ = qcsmooth.smooth_mesh(meshio.Mesh(points, blocks), method=method, criterion=criterion, sweeps=8)
    assert np.array_equal(np.asarray(out.points), via_meshio.points)

    # quality_mesh: the same numbers, cell ids are pyvista's.
    q = qcsmooth.quality_mesh(out)
    qn = qcsmooth.quality(ref, blocks)
    order = np.concatenate([[i for i, (t, _) in enumerate(cells) if KIND[t] == k] for k, _ in blocks])
    assert np.array_equal(q.cell_ids, order)
    assert sorted(q.cell_ids.tolist()) == list(range(len(cells)))
    for m in q.measures:
        np.testing.assert_array_equal(q[m], qn[m])
        worst_np = qn.stats[m].worst
        assert q.stats[m].worst == [int(order[i]) for i in worst_np]


def test_mixed_cell_ids_follow_pyvista_order():
    points, cells = _mixed()
    grid = _grid(_xyz(points), cells)
    q = qcsmooth.quality_mesh(grid)
    ids = {int(c): j for j, c in enumerate(q.cell_ids)}
    for cid, (t, conn) in enumerate(cells):
        single = qcsmooth.quality(_xyz(points), [(KIND[t], conn[None, :])])
        assert q["min-angle"][ids[cid]] == single["min-angle"][0]


def test_fixed_point_data_array_and_fixed_argument():
    points, cells = _case("tri")
    mesh = _polydata(points, cells)
    interior = np.flatnonzero((points[:, 0] > 0) & (points[:, 0] < 1) & (points[:, 1] > 0) & (points[:, 1] < 1))
    flag = np.zeros(len(points), dtype=np.int32)
    flag[interior[:3]] = 1
    mesh.point_data["fixed"] = flag
    out, rep = qcsmooth.smooth_mesh(mesh, method="smart-laplace", fixed=[int(interior[5])])
    keep = np.r_[interior[:3], interior[5]]
    assert np.array_equal(np.asarray(out.points)[keep], points[keep])
    mask = np.zeros(len(points), dtype=bool)
    mask[keep] = True
    ref, _ = qcsmooth.smooth(points, _blocks(cells), method="smart-laplace", fixed=mask)
    assert np.array_equal(np.asarray(out.points), ref)
    assert np.array_equal(np.asarray(out.point_data["fixed"]), flag)


def test_polydata_lines_and_verts_fix_their_vertices():
    points, cells = _case("tri")
    interior = np.flatnonzero((points[:, 0] > 0) & (points[:, 0] < 1) & (points[:, 1] > 0) & (points[:, 1] < 1))
    lines = [interior[[0, 1]], interior[[4, 5, 6]]]  # a line and a poly-line
    verts = [interior[[10]], interior[[12, 13]]]  # a vertex and a poly-vertex
    mesh = _with_data(_polydata(points, cells, lines=lines, verts=verts))
    before = _snapshot(mesh)
    out, rep = qcsmooth.smooth_mesh(mesh, method="smart-laplace")
    _assert_same(before, mesh)
    _assert_same(before, out, points=False)
    assert out.n_lines == 2 and out.n_verts == 2
    keep = np.unique(np.concatenate(lines + verts))
    assert np.array_equal(np.asarray(out.points)[keep], points[keep])
    mask = np.zeros(len(points), dtype=bool)
    mask[keep] = True
    ref, _ = qcsmooth.smooth(points, _blocks(cells), method="smart-laplace", fixed=mask)
    assert np.array_equal(np.asarray(out.points), ref)
    # The same mesh through meshio moves the same points.
    mm = meshio.Mesh(points, [("line", np.array([lines[0]])), ("vertex", np.array([verts[0]])),
                              ("vertex", interior[[12, 13]].reshape(2, 1))] + _blocks(cells))
    via, _ = qcsmooth.smooth_mesh(mm, method="smart-laplace", fixed=interior[[4, 5, 6]])
    assert np.array_equal(np.asarray(out.points), via.points)
    # Report ids count all cells: verts, lines, then the triangles.
    q = qcsmooth.quality_mesh(out)
    assert q.cell_ids[0] == 4 and q.n_cells == len(cells)


def test_triangles_next_to_tets_are_carried_and_fixed():
    points, cells = _case("tet")
    interior = np.flatnonzero(np.all((points > 0) & (points < 1), axis=1))
    tri = interior[:3]
    grid = _with_data(_grid(points, cells + [(TRI, tri)]))
    out, rep = qcsmooth.smooth_mesh(grid, method="smart-laplace")
    assert np.array_equal(np.asarray(out.points)[tri], points[tri])
    mask = np.zeros(len(points), dtype=bool)
    mask[tri] = True
    ref, _ = qcsmooth.smooth(points, _blocks(cells), method="smart-laplace", fixed=mask)
    assert np.array_equal(np.asarray(out.points), ref)
    assert out.n_cells == len(cells) + 1 and rep.n_cells == len(cells)


def test_float32_points():
    points, cells = _case("tri")
    mesh = _polydata(points.astype(np.float32), cells)
    out, _ = qcsmooth.smooth_mesh(mesh, method="smart-laplace")
    ref, _ = qcsmooth.smooth(points.astype(np.float32).astype(np.float64), _blocks(cells), method="smart-laplace")
    np.testing.assert_allclose(np.asarray(out.points), ref, rtol=0, atol=1e-6)
    assert mesh.points.dtype == np.float32


def _one_line_error(exc_type, fn, *args, match):
    with pytest.raises(exc_type, match=match) as info:
        fn(*args)
    assert isinstance(info.value, qcsmooth.QcsmoothError)
    assert "\n" not in str(info.value)
    return str(info.value)


@pytest.mark.parametrize("fn", [qcsmooth.smooth_mesh, qcsmooth.quality_mesh])
def test_unsupported_cells_are_refused_in_one_line(fn):
    hexa = pv.ImageData(dimensions=(3, 3, 3)).cast_to_unstructured_grid()
    msg = _one_line_error(qcsmooth.UnsupportedCellError, fn, hexa, match="voxel")
    assert "8 cells" in msg
    points, cells = _case("tet")
    h = np.arange(8)
    mixed = _grid(points, cells + [(HEX, h)])
    _one_line_error(qcsmooth.UnsupportedCellError, fn, mixed, match="hexahedron")
    strips = pv.Plane(i_resolution=3, j_resolution=3).triangulate().strip()
    _one_line_error(qcsmooth.UnsupportedCellError, fn, strips, match="triangle_strip.*triangulate")
    poly = pv.PolyData(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0.5, 1.5, 0], [0, 1, 0]], float),
                       faces=[5, 0, 1, 2, 3, 4])
    _one_line_error(qcsmooth.UnsupportedCellError, fn, poly, match="polygon")
    _one_line_error(qcsmooth.InvalidOptionError, fn, pv.ImageData(dimensions=(3, 3, 1)), match="ImageData")


def test_empty_and_non_planar_pyvista_meshes():
    _one_line_error(qcsmooth.EmptyMeshError, qcsmooth.smooth_mesh, pv.PolyData(), match="empty")
    _one_line_error(qcsmooth.NotPlanarError, qcsmooth.smooth_mesh, pv.Sphere(theta_resolution=8, phi_resolution=8),
                    match="not planar")


def test_pyvista_is_not_imported_by_qcsmooth():
    code = ("import sys, meshio, numpy as np, qcsmooth, qcsmooth.cli.commands\n"
            "m = meshio.Mesh(np.array([[0,0,0],[1,0,0],[0,1,0]], float), [('triangle', np.array([[0,1,2]]))])\n"
            "qcsmooth.smooth_mesh(m); qcsmooth.quality_mesh(m)\n"
            "assert 'pyvista' not in sys.modules, 'pyvista imported'\n"
            "assert 'vtkmodules' not in sys.modules, 'vtk imported'\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
