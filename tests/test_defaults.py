"""The default method per element kind: combined where optimal placement places the vertices
(triangles, quads and mixed meshes, tetrahedra, d-simplices); the API and the
CLI resolve it the same way, and a run with the default is the run with that method named."""

import json

import meshio
import numpy as np
import pytest

import qcsmooth
from conftest import DATA, grid_quad, grid_tri, tet_cube, write_mesh_file
from qcsmooth._api import OPTIMAL_KINDS, optimal_available
from qcsmooth.report import corner_angles

needs_optimal = pytest.mark.skipif(not optimal_available(), reason="this build has no optimal placement")


def _simplex4_star():
    """A free vertex joined to the 16 facets of the 4D cross-polytope (16 4-simplices)."""
    import itertools

    points = np.vstack([[0.1, 0.05, -0.1, 0.08], np.eye(4), -np.eye(4)])
    cells = []
    for signs in itertools.product([1, -1], repeat=4):
        cell = [0] + [1 + i if s > 0 else 5 + i for i, s in enumerate(signs)]
        if np.linalg.det(points[cell[1:]] - points[cell[0]]) < 0:
            cell[1], cell[2] = cell[2], cell[1]
        cells.append(cell)
    return points, np.array(cells)


@needs_optimal
def test_default_method_per_kind():
    assert qcsmooth.default_method(["triangle"]) == "combined"
    assert qcsmooth.default_method(["tetra"]) == "combined"
    assert qcsmooth.default_method(["simplex4"]) == "combined"
    assert qcsmooth.default_method(["quad"]) == "combined"
    assert qcsmooth.default_method(["triangle", "quad"]) == "combined"
    assert qcsmooth.default_method([]) == "smart-laplace"
    # A criterion asks for optimal placement whatever the kinds.
    assert qcsmooth.default_method(["quad"], "min-angle") == "combined"


def test_optimal_kinds_match_what_the_core_places():
    """OPTIMAL_KINDS says which kinds optimal placement handles; this checks it against the
    core: every kind it names is placed by optimal placement."""
    if not optimal_available():
        pytest.skip("this build has no optimal placement")
    pts, tri = grid_tri(4, 0.3, seed=3)
    p, t = tet_cube(2, 0.2, seed=3)
    s4, c4 = _simplex4_star()
    for kind, (points, cells) in {"triangle": (pts, tri), "tetra": (p, t), "simplex4": (s4, c4)}.items():
        assert kind in OPTIMAL_KINDS
        _, rep = qcsmooth.smooth(points, {kind: cells}, method="optimal", sweeps=1)
        assert rep.method == "optimal"
    qp, quad = grid_quad(4, 0.2, seed=3)
    assert "quad" in OPTIMAL_KINDS
    _, rep = qcsmooth.smooth(qp, quad, method="optimal", sweeps=1)
    assert rep.method == "optimal"


@needs_optimal
@pytest.mark.parametrize("kind", ["triangle", "tetra", "simplex4"])
def test_api_default_is_combined(kind):
    if kind == "triangle":
        pts, cells = grid_tri(6, 0.3, seed=41)
    elif kind == "tetra":
        pts, cells = tet_cube(3, 0.3, seed=42)
    else:
        pts, cells = _simplex4_star()
    new, rep = qcsmooth.smooth(pts, {kind: cells})
    ref, ref_rep = qcsmooth.smooth(pts, {kind: cells}, method="combined")
    assert rep.method == "combined" and np.array_equal(new, ref)
    # Each kind's default criterion judges the run.
    assert rep.judged_by == {"triangle": "min-angle"}.get(kind, "min-mean-ratio")
    assert rep.judged_by == ref_rep.judged_by
    assert rep.worst_after > rep.worst_before


@needs_optimal
@pytest.mark.parametrize("which", ["quad", "mixed"])
def test_api_default_on_quads_is_combined(which):
    if which == "quad":
        pts, quad = grid_quad(5, 0.25, seed=25)
        new, rep = qcsmooth.smooth(pts, quad)
        ref, _ = qcsmooth.smooth(pts, quad, method="combined")
        assert np.array_equal(new, ref) and np.any(new != pts)
        assert corner_angles(new, quad).max() < 180
    else:
        mesh = meshio.read(DATA / "hybrid_3quad_1tri.vtk")
        out, rep = qcsmooth.smooth_mesh(mesh)
        ref, _ = qcsmooth.smooth_mesh(mesh, method="combined")
        assert np.array_equal(out.points, ref.points)
    assert rep.method == "combined"
    assert rep.worst_after >= rep.worst_before


@needs_optimal
def test_default_beats_smart_laplace_on_a_perturbed_square():
    """The reason for the default: a better worst element than smart Laplacian's (numpy angles)."""
    pts, tri = grid_tri(12, 0.3, seed=7)
    new, _ = qcsmooth.smooth(pts, tri)
    sl, _ = qcsmooth.smooth(pts, tri, method="smart-laplace")
    assert corner_angles(new, tri).min() > corner_angles(sl, tri).min() > corner_angles(pts, tri).min()


def _json(run_cli, src, dst, *args):
    rc, out, err = run_cli("smooth", src, dst, "--json", *args)
    assert rc == 0, err
    return json.loads(out)


@needs_optimal
@pytest.mark.parametrize("kind", ["triangle", "tetra"])
def test_cli_default_is_combined(run_cli, tmp_path, kind):
    pts, cells = grid_tri(6, 0.3, seed=41) if kind == "triangle" else tet_cube(3, 0.3, seed=42)
    src = write_mesh_file(tmp_path / "in.vtu", pts, [(kind, cells)])
    data = _json(run_cli, src, tmp_path / "a.vtu")
    assert data["method"] == "combined"
    assert data["judged_by"] == ("min-angle" if kind == "triangle" else "min-mean-ratio")
    _json(run_cli, src, tmp_path / "b.vtu", "-m", "combined")
    assert np.array_equal(meshio.read(tmp_path / "a.vtu").points, meshio.read(tmp_path / "b.vtu").points)


@needs_optimal
def test_cli_default_on_quads(run_cli, tmp_path):
    pts, quad = grid_quad(5, 0.25, seed=25)
    src = write_mesh_file(tmp_path / "q.vtu", pts, [("quad", quad)])
    data = _json(run_cli, src, tmp_path / "o.vtu")
    assert data["method"] == "combined" and data["judged_by"] == "min-angle"
    res = meshio.read(tmp_path / "o.vtu")
    assert np.any(res.points[:, :2] != pts) and corner_angles(res.points, quad).max() < 180
    _json(run_cli, src, tmp_path / "b.vtu", "-m", "combined")
    assert np.array_equal(res.points, meshio.read(tmp_path / "b.vtu").points)


def test_cli_help_names_the_default_and_why(run_cli):
    rc, out, _ = run_cli("smooth", "--help")
    assert rc == 0
    (line,) = [ln for ln in out.splitlines() if ln.startswith("Default:")]
    assert "combined" in line and "benchmark" in line
