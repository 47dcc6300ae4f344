"""Optimal placement on quad and mixed meshes through the API and the CLI, checked with numpy."""

import json

import numpy as np
import pytest

import qcsmooth
from qcsmooth._api import optimal_available

pytestmark = pytest.mark.skipif(not optimal_available(), reason="optimal placement not built")


def quad_grid(n=6, amount=0.3, seed=0):
    """An n x n grid of unit-square quads with interior vertices perturbed (every quad stays
    convex: a perturbation below half the spacing keeps each corner turning the same way)."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(0.0, 1.0, n + 1)
    pts = np.array([[x, y] for y in xs for x in xs])
    interior = (pts[:, 0] > 0) & (pts[:, 0] < 1) & (pts[:, 1] > 0) & (pts[:, 1] < 1)
    pts[interior] += rng.uniform(-amount, amount, (interior.sum(), 2)) / n
    idx = lambda i, j: j * (n + 1) + i  # noqa: E731
    quads = np.array([[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)] for j in range(n) for i in range(n)])
    return pts, quads


def corners(pts, quads):
    """(min angle in degrees, min scaled Jacobian, number of quads with a non-positive corner)."""
    q = pts[quads]
    nxt = np.roll(q, -1, axis=1) - q
    prv = np.roll(q, 1, axis=1) - q
    cross = nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]
    dot = (nxt * prv).sum(-1)
    sj = cross / (np.linalg.norm(nxt, axis=-1) * np.linalg.norm(prv, axis=-1))
    return float(np.degrees(np.arctan2(cross, dot)).min()), float(sj.min()), int((cross <= 0).any(1).sum())


@pytest.mark.parametrize("method", ["optimal", "combined"])
@pytest.mark.parametrize("crit", ["min-angle", "min-scaled-jacobian", "max-edge", "min-width,min-angle:0.5"])
def test_quads_stay_convex_and_improve(method, crit):
    pts, quads = quad_grid()
    a0, sj0, bad0 = corners(pts, quads)
    assert bad0 == 0
    new, rep = qcsmooth.smooth(pts, {"quad": quads}, method=method, criterion=crit, sweeps=8)
    a1, sj1, bad1 = corners(new, quads)
    assert bad1 == 0, f"{crit}: {bad1} non-convex quads"
    if crit == "min-angle":
        assert a1 >= a0 - 1e-9 and a1 > a0 + 5, (a0, a1)
    if crit == "min-scaled-jacobian":
        assert sj1 >= sj0 - 1e-12, (sj0, sj1)
    # Deterministic, bit for bit.
    again, _ = qcsmooth.smooth(pts, {"quad": quads}, method=method, criterion=crit, sweeps=8)
    assert np.array_equal(new, again)


def test_mixed_mesh_uses_each_kind_meaning():
    pts, quads = quad_grid(5)
    tris = np.concatenate([quads[::3][:, [0, 1, 2]], quads[::3][:, [0, 2, 3]]])
    keep = np.ones(len(quads), bool)
    keep[::3] = False
    cells = {"triangle": tris, "quad": quads[keep]}
    new, rep = qcsmooth.smooth(pts, cells, method="optimal", criterion="min-angle", sweeps=6)
    assert corners(new, quads[keep])[2] == 0
    t = new[tris]
    cr = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    assert (cr > 0).all()
    # Angle criteria on a mixed mesh report their badness (1 on the ideal element of each kind).
    assert rep.worst_after <= rep.worst_before


@pytest.mark.parametrize("crit", ["min-width", "max-diameter", "min-scaled-jacobian"])
def test_mixed_mesh_takes_quad_criteria_with_a_triangle_meaning(crit):
    pts, quads = quad_grid(5, 0.3, 1)
    tris = np.concatenate([quads[::3][:, [0, 1, 2]], quads[::3][:, [0, 2, 3]]])
    keep = np.ones(len(quads), bool)
    keep[::3] = False
    cells = {"triangle": tris, "quad": quads[keep]}
    new, rep = qcsmooth.smooth(pts, cells, method="optimal", criterion=crit, sweeps=6)
    assert corners(new, quads[keep])[2] == 0
    t = new[tris]
    cr = (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0])
    assert (cr > 0).all()
    # Reported relative to each kind's ideal (higher is better for the min- criteria).
    worse = rep.worst_after < rep.worst_before if crit.startswith("min") else rep.worst_after > rep.worst_before
    assert not worse, rep


def test_mixed_mesh_refuses_quad_only_criteria(run_cli, tmp_path):
    import meshio

    pts, quads = quad_grid(4)
    tris = np.concatenate([quads[:1][:, [0, 1, 2]], quads[:1][:, [0, 2, 3]]])
    src = tmp_path / "m.vtk"
    meshio.write(src, meshio.Mesh(np.c_[pts, np.zeros(len(pts))], [("triangle", tris), ("quad", quads[1:])]))
    rc, _, err = run_cli("smooth", str(src), str(tmp_path / "o.vtk"), "-m", "optimal", "-c", "max-cross-ratio", "-q")
    assert rc == 1 and "max-cross-ratio" in err and "triangle" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_criteria_list_shows_quad_kinds(run_cli):
    rc, out, _ = run_cli("criteria", "--json")
    assert rc == 0
    by_name = {c["name"]: c for c in json.loads(out)}
    assert "quad" in by_name["min-angle"]["kinds"] and "triangle" in by_name["min-angle"]["kinds"]
    assert by_name["min-width"]["kinds"] == ["quad"]
    assert by_name["min-scaled-jacobian"]["quasi_convex"] is False
    assert "quad" not in by_name["max-aspect-ratio"]["kinds"]
    # Local (neither quasi-convex nor liftable), quads only.
    for name in ("max-cross-ratio", "max-opposite-angle-sum"):
        c = by_name[name]
        assert c["kinds"] == ["quad"] and c["quasi_convex"] is False and c["liftable"] is False, c
    # Exact by the lifting on quads as on triangles.
    assert by_name["max-angle"]["liftable"] is True and by_name["max-diameter"]["liftable"] is True
    rc, out, _ = run_cli("criteria")
    assert rc == 0 and "max-cross-ratio" in out and "max-opposite-angle-sum" in out


def opposite_and_cross(pts, quads):
    """(largest sum of two opposite angles in degrees, largest max(rho, 1/rho)) over the quads,
    rho = |p0p1||p2p3| / (|p1p2||p3p0|)."""
    q = pts[quads]
    nxt = np.roll(q, -1, axis=1) - q
    prv = np.roll(q, 1, axis=1) - q
    cross = nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]
    ang = np.degrees(np.arctan2(cross, (nxt * prv).sum(-1)))
    s = np.maximum(ang[:, 0] + ang[:, 2], ang[:, 1] + ang[:, 3])
    side = np.linalg.norm(nxt, axis=-1)
    rho = side[:, 0] * side[:, 2] / (side[:, 1] * side[:, 3])
    return float(s.max()), float(np.maximum(rho, 1 / rho).max())


@pytest.mark.parametrize("crit", ["max-opposite-angle-sum", "max-cross-ratio"])
def test_local_quad_criteria_improve_their_measure(crit):
    pts, quads = quad_grid(6, 0.35, 3)
    s0, r0 = opposite_and_cross(pts, quads)
    new, rep = qcsmooth.smooth(pts, {"quad": quads}, method="optimal", criterion=crit, sweeps=8)
    s1, r1 = opposite_and_cross(new, quads)
    assert corners(new, quads)[2] == 0
    if crit == "max-opposite-angle-sum":
        assert s1 < s0 - 1 and rep.worst_before == pytest.approx(s0) and rep.worst_after == pytest.approx(s1), (s0, s1, rep)
    else:
        assert r1 < r0 and rep.worst_after == pytest.approx(r1), (r0, r1, rep)


def test_quad_cli_optimal_and_clear_refusal(run_cli, tmp_path):
    import meshio

    pts, quads = quad_grid(4)
    src = tmp_path / "q.vtk"
    meshio.write(src, meshio.Mesh(np.c_[pts, np.zeros(len(pts))], [("quad", quads)]))
    out = tmp_path / "o.vtk"
    rc, _, err = run_cli("smooth", str(src), str(out), "-m", "optimal", "-c", "min-angle", "-q")
    assert rc == 0, err
    rc, _, err = run_cli("smooth", str(src), str(out), "-m", "optimal", "-c", "max-aspect-ratio", "-q")
    assert rc == 2 and "max-aspect-ratio" in err and "quad" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("name", ["square_quad_10_rand.vtk", "hybrid_3quad_1tri.vtk"])
def test_real_quad_meshes(name):
    from conftest import DATA

    mesh = qcsmooth.read_mesh(DATA / name)
    quads = np.concatenate([c.data for c in mesh.cells if c.type == "quad"])
    pts = np.asarray(mesh.points, float)[:, :2]
    a0, sj0, bad0 = corners(pts, quads)
    assert bad0 == 0
    out, rep = qcsmooth.smooth_mesh(mesh, method="combined", criterion="min-angle", sweeps=10, boundary="fixed")
    a1, sj1, bad1 = corners(np.asarray(out.points, float)[:, :2], quads)
    assert bad1 == 0 and a1 >= a0 - 1e-9, (a0, a1)
    if name.startswith("square"):
        # Mesquite's perturbed 10 x 10 grid: from 42 degrees to nearly square.
        assert a1 > 85, a1


def _width_over_reference(pts, quads, hc):
    """Each quad's width (smallest distance from a corner to the line of an edge not incident
    to it) over its reference length ``hc``."""
    w = np.full(len(quads), np.inf)
    for j in range(4):
        a, b = pts[quads[:, j]], pts[quads[:, (j + 1) % 4]]
        e = b - a
        length = np.linalg.norm(e, axis=1)
        for k in (2, 3):
            c = pts[quads[:, (j + k) % 4]] - a
            w = np.minimum(w, np.abs(e[:, 0] * c[:, 1] - e[:, 1] * c[:, 0]) / length)
    return w / hc


@pytest.mark.parametrize("boundary", ["fixed", "slide"])
def test_combined_keeps_its_criterions_worst_on_a_real_quad_mesh(boundary):
    """`combined` judges its smart-Laplacian phase by the measure (smallest angle); its moves
    must not lower the worst of the criterion either. On Mesquite's half disk the Laplacian
    phase once took the smallest relative width from 0.4685 to 0.4540 and the optimal phase,
    which visits the worst stars only, ended at 0.4555."""
    from conftest import DATA

    mesh = qcsmooth.read_mesh(DATA / "halfCirc.vtk")
    quads = np.concatenate([c.data for c in mesh.cells if c.type == "quad"])
    pts = np.asarray(mesh.points, float)[:, :2]
    # Reference length of each quad (frozen on the input): the mean over its corners of each
    # corner's mean incident edge length.
    edges = np.unique(np.sort(np.concatenate([quads[:, [k, (k + 1) % 4]] for k in range(4)]), axis=1), axis=0)
    lengths = np.linalg.norm(pts[edges[:, 0]] - pts[edges[:, 1]], axis=1)
    total = np.bincount(edges.ravel(), np.repeat(lengths, 2), len(pts))
    count = np.bincount(edges.ravel(), minlength=len(pts))
    hc = (total / np.maximum(count, 1))[quads].mean(axis=1)
    before = _width_over_reference(pts, quads, hc).min()
    out, rep = qcsmooth.smooth_mesh(mesh, method="combined", criterion="min-width", boundary=boundary)
    after = _width_over_reference(np.asarray(out.points, float)[:, :2], quads, hc).min()
    assert rep.worst_before == pytest.approx(before, rel=1e-12)
    assert after >= before, (before, after)
    assert rep.worst_after == pytest.approx(after, rel=1e-12)
    _, _, bad = corners(np.asarray(out.points, float)[:, :2], quads)
    assert bad == 0


@pytest.mark.parametrize("crit", ["max-angle", "min-angle"])
@pytest.mark.parametrize("k", [4, 5, 6])
def test_a_vertex_whose_worst_corner_is_the_fixed_opposite_one_still_improves_the_others(crit, k):
    # One free vertex inside a ring of k quads whose corners opposite it (not depending on it)
    # are the star's worst: the vertex still moves, lowering the largest corner it changes,
    # and the star's worst stays what it was.
    ang = np.linspace(0, 2 * np.pi, 2 * k, endpoint=False)
    pts = np.vstack([[0.3, -0.15], np.c_[np.cos(ang), np.sin(ang)]])
    quads = np.array([[0, 1 + (2 * i) % (2 * k), 1 + (2 * i + 1) % (2 * k), 1 + (2 * i + 2) % (2 * k)]
                      for i in range(k)])

    def corners(p, which):
        out = []
        for q in quads:
            for i in which:
                a, b, c = p[q[i - 1]], p[q[i]], p[q[(i + 1) % 4]]
                u, w = a - b, c - b
                out.append(np.degrees(np.arctan2(abs(u[0] * w[1] - u[1] * w[0]), u @ w)))
        return max(out)

    new, rep = qcsmooth.smooth(pts, {"quad": quads}, method="optimal", criterion=crit)
    assert rep.moved == 1
    assert corners(new, (0, 1, 3)) < corners(pts, (0, 1, 3)) - 1.0
    assert corners(new, range(4)) == pytest.approx(corners(pts, range(4)), abs=1e-9)
    assert corners(pts, (2,)) > corners(pts, (0, 1, 3))  # the fixed corner was the worst
