"""`min-total-edge-length`: the kernel-constrained Weber problem of one vertex.

Oracles independent of the core: the star's shrunk kernel rebuilt here in numpy (each cell's
fixed facet moved inside by min(1e-3 h_v, its current clearance), h_v the vertex's mean
incident edge length), scipy's SLSQP with those halfspaces as linear constraints, the KKT
condition -sum u_i = sum mu_j a_j checked by scipy's NNLS on the active halfspaces, and total
edge lengths and signed measures from numpy.
"""

import meshio
import numpy as np
import pytest

import qcsmooth
from qcsmooth import _core
from qcsmooth._api import optimal_available
from conftest import grid_tri, signed_areas, tet_cube, write_mesh_file

scipy_opt = pytest.importorskip("scipy.optimize")
pytestmark = pytest.mark.skipif(
    not (optimal_available() and "min-total-edge-length" in [c["name"] for c in qcsmooth.criteria()]),
    reason="min-total-edge-length not available in this build",
)

CRIT = [("min-total-edge-length", 1.0)]


def _edges(cells):
    k = cells.shape[1]
    e = np.concatenate([cells[:, [i, j]] for i in range(k) for j in range(i + 1, k)])
    return np.unique(np.sort(e, axis=1), axis=0)


def _total_length(pts, cells):
    e = _edges(cells)
    return float(np.linalg.norm(pts[e[:, 0]] - pts[e[:, 1]], axis=1).sum())


def _star(pts, cells, v):
    """Link vertices and the shrunk kernel {y: A y <= b} of vertex v (rows: unit normals)."""
    star = cells[(cells == v).any(axis=1)]
    nb = np.unique(star[star != v])
    h = float(np.linalg.norm(pts[nb] - pts[v], axis=1).mean())
    A, b = [], []
    for c in star:
        f = pts[c[c != v]]
        if pts.shape[1] == 2:
            d = f[1] - f[0]
            n = np.array([-d[1], d[0]])
        else:
            n = np.cross(f[1] - f[0], f[2] - f[0])
        n = n / np.linalg.norm(n)
        if n @ (pts[v] - f[0]) < 0:
            n = -n
        clearance = float(n @ (pts[v] - f[0]))
        delta = min(1e-3 * h, clearance)
        # n.(y - f0) >= delta  <=>  -n.y <= -n.f0 - delta
        A.append(-n)
        b.append(-(n @ f[0]) - delta)
    return pts[nb], np.array(A), np.array(b), h


def _scipy_optimum(links, A, b, x0):
    f = lambda y: np.linalg.norm(links - y, axis=1).sum()  # noqa: E731
    g = lambda y: ((y - links) / np.linalg.norm(links - y, axis=1)[:, None]).sum(axis=0)  # noqa: E731
    cons = [{"type": "ineq", "fun": lambda y: b - A @ y, "jac": lambda y: -A}]
    best = None
    for start in (x0, links.mean(axis=0)):
        if np.any(A @ start > b):
            continue
        r = scipy_opt.minimize(f, start, jac=g, constraints=cons, method="SLSQP",
                               options={"ftol": 1e-15, "maxiter": 1000})
        if np.all(A @ r.x <= b + 1e-12) and (best is None or r.fun < best.fun):
            best = r
    return best


def _check_stars(pts, cells, kind):
    m = _core.Mesh(pts, [(kind, cells)])
    interior = [v for v in range(len(pts)) if not m.fixed()[v]]
    n_boundary = 0
    for v in interior:
        links, A, b, h = _star(pts, cells, v)
        r = dict(m.place_vertex(v, CRIT))
        assert r["verified"], v
        x = np.array(r["x_opt"])
        ours = np.linalg.norm(links - x, axis=1).sum()
        ref = _scipy_optimum(links, A, b, pts[v])
        assert ref is not None
        # Global optimum of a convex program: scipy's answer cannot be better, and ours agrees.
        assert ours <= ref.fun * (1 + 1e-7), (v, ours, ref.fun)
        assert abs(ours - ref.fun) <= 1e-7 * ref.fun, (v, ours, ref.fun)
        assert np.all(A @ x <= b + 1e-12 * h)
        # The certificate: -sum u_i = sum mu_j a_j, mu >= 0 on the active halfspaces.
        u = (x - links) / np.linalg.norm(x - links, axis=1)[:, None]
        active = np.flatnonzero(b - A @ x < 1e-7 * h)
        assert len(active) == len(r["active_halfspaces"]), v
        if len(active):
            n_boundary += 1
            mu, res = scipy_opt.nnls(A[active].T, -u.sum(axis=0))
            assert res < 1e-6 and np.all(mu > 0), (v, mu, res)
        else:
            assert np.linalg.norm(u.sum(axis=0)) < 1e-6, v
        assert r["lower_bound"] <= ours + 1e-12 and r["lower_bound"] >= ours - 1e-8 * ours
        # Acceptance: moved iff the sum drops (the candidate is valid here).
        assert r["moved"] == (r["t"] < r["t_before"])
    return n_boundary


def test_planar_optimum_matches_scipy_and_certificate():
    pts, tri = grid_tri(7, 0.35, seed=5)
    _check_stars(pts, tri, "triangle")


def test_tetrahedral_optimum_matches_scipy_and_certificate():
    pts, tets = tet_cube(3, 0.3, seed=7)
    _check_stars(pts, tets, "tetra")


def _notched_fan(seed):
    """A fan about the origin whose link has a notch at (0.15, 0) and no vertex behind the
    origin: the unit vectors to the link sum to about +1 along x at the origin, so the Weber
    point is pulled towards the notch, past the kernel's boundary there."""
    rng = np.random.default_rng(seed)
    ang = np.radians([0.0, 60.0, 120.0, 240.0, 300.0]) + (rng.random(5) - 0.5) * 0.2
    r = np.array([0.15, 1.0, 1.0, 1.0, 1.0]) * (1 + (rng.random(5) - 0.5) * 0.2)
    pts = np.vstack([[0.0, 0.0], np.column_stack([r * np.cos(ang), r * np.sin(ang)])])
    tri = np.array([[0, 1 + k, 1 + (k + 1) % 5] for k in range(5)])
    return pts, tri


def test_kernel_boundary_optima_are_certified():
    n_boundary = 0
    for seed in range(8):
        pts, tri = _notched_fan(seed)
        assert np.all(signed_areas(pts, tri) > 0)
        n_boundary += _check_stars(pts, tri, "triangle")
    # Non-vacuous: the optima sit on the shrunk kernel's boundary, with positive multipliers.
    assert n_boundary >= 6, n_boundary


@pytest.mark.parametrize("kind", ["triangle", "tetra"])
def test_smoothing_lowers_total_edge_length_validly_and_deterministically(kind):
    pts, cells = grid_tri(8, 0.35, seed=9) if kind == "triangle" else tet_cube(3, 0.3, seed=2)
    last = _total_length(pts, cells)
    cur = pts
    for _ in range(3):
        cur, rep = qcsmooth.smooth(cur, cells, method="optimal", criterion="min-total-edge-length", sweeps=1)
        t = _total_length(cur, cells)
        assert t <= last
        last = t
    assert last < _total_length(pts, cells)
    if kind == "triangle":
        assert np.all(signed_areas(cur, cells) > 0)
    else:
        a, b, c, d = (cur[cells[:, i]] for i in range(4))
        assert np.all(np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) > 0)
    a1, r1 = qcsmooth.smooth(pts, cells, criterion="min-total-edge-length", sweeps=4)
    a2, r2 = qcsmooth.smooth(pts, cells, criterion="min-total-edge-length", sweeps=4)
    assert np.array_equal(a1, a2)
    assert r1.worst_before == 1.0
    assert abs(r1.worst_after - _total_length(a1, cells) / _total_length(pts, cells)) < 1e-12


def test_cli_smooth_and_mixing_refused(tmp_path, run_cli):
    pts, tri = grid_tri(6, 0.35, seed=4)
    src = write_mesh_file(tmp_path / "in.vtk", pts, [("triangle", tri)])
    out = tmp_path / "out.vtk"
    rc, _, err = run_cli("smooth", src, out, "-c", "min-total-edge-length", "-q")
    assert rc == 0, err
    new = np.asarray(meshio.read(str(out)).points)[:, :2]
    assert _total_length(new, tri) < _total_length(pts, tri)
    assert np.all(signed_areas(new, tri) > 0)
    rc, _, err = run_cli("smooth", src, tmp_path / "o2.vtk", "-c", "min-total-edge-length,min-angle:0.5")
    assert rc != 0 and "cannot be mixed" in err and "Traceback" not in err
    rc, out_txt, _ = run_cli("criteria")
    assert rc == 0 and "min-total-edge-length" in out_txt
