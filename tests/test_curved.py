"""Curved boundaries under a surface tolerance, on gmsh meshes of a ball and a disk: no boundary
vertex ends farther than EPS times its local edge length from the input boundary surface (the
distance to every input boundary triangle or segment computed here with numpy), nothing
inverts, the worst never drops, runs are deterministic, the report's domain change matches
one computed here; bad option values are refused with one line; the CLI prints the change."""
import json

import numpy as np
import pytest

import qcsmooth

gmsh = pytest.importorskip("gmsh")


def _gmsh_mesh(dim: int, size: float):
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        if dim == 3:
            gmsh.model.occ.addSphere(0, 0, 0, 1)
        else:
            gmsh.model.occ.addDisk(0, 0, 0, 1, 1)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.model.mesh.generate(dim)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, nodes = gmsh.model.mesh.getElementsByType(4 if dim == 3 else 2)
    finally:
        gmsh.finalize()
    pts = coords.reshape(-1, 3)
    idx = np.full(int(tags.max()) + 1, -1)
    idx[tags.astype(int)] = np.arange(len(tags))
    cells = idx[nodes.astype(int)].reshape(-1, dim + 1)
    used = np.unique(cells)
    remap = np.full(len(pts), -1)
    remap[used] = np.arange(len(used))
    pts = pts[used][:, :dim].copy()
    return pts, remap[cells]


def _boundary_facets(cells: np.ndarray) -> np.ndarray:
    k = cells.shape[1]
    faces = np.concatenate([np.delete(cells, i, axis=1) for i in range(k)])
    key = np.sort(faces, axis=1)
    uniq, count = np.unique(key, axis=0, return_counts=True)
    return uniq[count == 1]


def _dist_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point of p (n, d) to the nearest segment ab (m, d): (n,)."""
    e = b - a
    w = p[:, None, :] - a[None]
    t = np.clip((w * e[None]).sum(-1) / (e * e).sum(-1)[None], 0.0, 1.0)
    return np.linalg.norm(w - t[..., None] * e[None], axis=-1).min(axis=1)


def _dist_triangles(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from each point of p (n, 3) to the nearest triangle (m, 3, 3): (n,)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    w = p[:, None, :] - a[None]
    h = (w * n[None]).sum(-1)
    q = p[:, None, :] - h[..., None] * n[None]
    # Inside test by the signs of the sub-triangle normals.
    inside = np.ones(h.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(v - u, q - u[None]) * n[None]).sum(-1) >= 0
    d_plane = np.where(inside, np.abs(h), np.inf).min(axis=1)
    d_edges = np.min([_dist_segments(p, u, v) for u, v in ((a, b), (b, c), (c, a))], axis=0)
    return np.minimum(d_plane, d_edges)


def _signed_measure(pts: np.ndarray, cells: np.ndarray) -> np.ndarray:
    p = pts[cells]
    m = np.stack([p[:, i] - p[:, 0] for i in range(1, cells.shape[1])], axis=1)
    fact = 2.0 if cells.shape[1] == 3 else 6.0
    return np.linalg.det(m) / fact


def _edge_scale(pts: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Mean incident edge length of every vertex."""
    k = cells.shape[1]
    e = np.sort(np.concatenate([cells[:, [i, j]] for i in range(k) for j in range(i + 1, k)]), axis=1)
    e = np.unique(e, axis=0)
    length = np.linalg.norm(pts[e[:, 0]] - pts[e[:, 1]], axis=1)
    s = np.zeros(len(pts))
    cnt = np.zeros(len(pts))
    np.add.at(s, e[:, 0], length)
    np.add.at(s, e[:, 1], length)
    np.add.at(cnt, e.ravel(), 1)
    return s / cnt


@pytest.mark.parametrize("dim,size,eps", [(3, 0.35, 0.05), (3, 0.35, 0.2), (2, 0.15, 0.1)])
def test_vertices_stay_within_the_tolerance(dim, size, eps):
    pts, cells = _gmsh_mesh(dim, size)
    kind = "tetra" if dim == 3 else "triangle"
    crit = "min-mean-ratio" if dim == 3 else "min-angle"
    worst = []
    new, rep = qcsmooth.smooth(pts, {kind: cells}, method="optimal", criterion=crit, sweeps=6,
                               surface_tolerance=eps, progress=lambda s: worst.append(s["worst"]))
    # The worst never drops; nothing inverts (the input's orientation kept, cell by cell).
    assert worst[0] >= rep.worst_before and all(b >= a for a, b in zip(worst, worst[1:]))
    assert rep.worst_after > rep.worst_before
    s0, s1 = _signed_measure(pts, cells), _signed_measure(new, cells)
    assert np.all(np.sign(s0) == np.sign(s1)) and np.all(s1 != 0)
    # Within eps h of the input boundary surface.
    facets = _boundary_facets(cells)
    bverts = np.unique(facets)
    if dim == 3:
        d = _dist_triangles(new[bverts], pts[facets])
    else:
        d = _dist_segments(new[bverts], pts[facets[:, 0]], pts[facets[:, 1]])
    h = _edge_scale(pts, cells)[bverts]
    assert np.all(d <= eps * h * (1 + 1e-9)), float((d / h).max())
    moved_off = int(np.count_nonzero(d > 1e-9 * h))
    assert moved_off > 0
    # The report: curved vertices, the largest distance (an upper bound of ours), the measure.
    dom = rep.domain
    assert dom["curved_vertices"] >= moved_off
    assert dom["max_surface_distance_rel"] <= eps * (1 + 1e-12)
    assert dom["max_surface_distance"] >= d.max() * (1 - 1e-9)
    assert dom["measure_before"] == pytest.approx(np.abs(s0).sum(), rel=1e-12)
    assert dom["measure_after"] == pytest.approx(np.abs(s1).sum(), rel=1e-12)
    # Deterministic.
    again, _ = qcsmooth.smooth(pts, {kind: cells}, method="optimal", criterion=crit, sweeps=6,
                               surface_tolerance=eps)
    assert np.array_equal(again, new)


def test_slide_and_fixed_keep_the_curved_boundary():
    pts, cells = _gmsh_mesh(3, 0.35)
    facets = np.unique(_boundary_facets(cells))
    for boundary in ("slide", "fixed"):
        new, rep = qcsmooth.smooth(pts, {"tetra": cells}, method="optimal", sweeps=4, boundary=boundary)
        # A sphere's boundary vertices are all corners: neither mode moves them.
        assert np.array_equal(new[facets], pts[facets])
        assert rep.domain["curved_vertices"] == 0 and rep.domain["max_surface_distance"] == 0


@pytest.mark.parametrize("kw,msg", [
    (dict(surface_tolerance=0.0), "surface_tolerance"),
    (dict(surface_tolerance=0.9), "surface_tolerance"),
    (dict(surface_tolerance=float("nan")), "surface_tolerance"),
    (dict(surface_tolerance="0.1"), "surface_tolerance"),
    (dict(surface_tolerance=0.1, boundary="fixed"), "boundary='slide'"),
])
def test_bad_tolerances_are_refused(kw, msg):
    pts, cells = _gmsh_mesh(2, 0.3)
    with pytest.raises(qcsmooth.InvalidOptionError, match=msg):
        qcsmooth.smooth(pts, {"triangle": cells}, method="optimal", **kw)


def test_cli_reports_the_domain_change(tmp_path, run_cli):
    import meshio

    pts, cells = _gmsh_mesh(3, 0.4)
    src = tmp_path / "ball.vtk"
    meshio.write(src, meshio.Mesh(pts, [("tetra", cells)]))
    rc, out, err = run_cli("smooth", src, tmp_path / "out.vtk", "-m", "optimal", "-s", "3",
                           "--surface-tolerance", "0.1")
    assert rc == 0, err
    assert "largest distance from the input surface" in out
    rc, out, err = run_cli("smooth", src, tmp_path / "out.vtk", "-m", "optimal", "-s", "3",
                           "--surface-tolerance", "0.1", "--json")
    assert rc == 0, err
    dom = json.loads(out)["domain"]
    assert dom["curved_vertices"] > 0 and 0 < dom["max_surface_distance_rel"] <= 0.1
    for bad in (["--surface-tolerance", "2"], ["--surface-tolerance", "x"],
                ["--surface-tolerance", "0.1", "--boundary", "fixed"],
                ["--surface-tolerance", "0.1", "-m", "smart-laplace"]):
        argv = ["smooth", src, tmp_path / "o.vtk"] + (["-m", "optimal"] if "-m" not in bad else []) + bad
        rc, out, err = run_cli(*argv)
        assert rc == 2 and "Traceback" not in err and err.strip(), (bad, err)
