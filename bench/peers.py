"""Peer comparison on planar triangle meshes: qcsmooth's methods against gmsh's optimisers.

Meshes are made with gmsh (graded, non-convex and holed domains), their interior vertices
randomly perturbed without inverting anything, then smoothed with the same fixed boundary by:
Laplacian, smart Laplacian, qcsmooth optimal and combined (min-angle), and gmsh's
`optimize("Laplace2D")` and `optimize("Relocate2D")`. The minimum angle and the validity of
every result are computed here, independently of qcsmooth, with numpy.

Used by bench/run.py (BENCHMARKS.md) and by tests/test_peers_gmsh.py.
"""
from __future__ import annotations

import time

import numpy as np


def min_angle_deg(points: np.ndarray, tris: np.ndarray) -> tuple[float, int]:
    """(minimum angle in degrees over all triangles, number of non-positive triangles)."""
    p = points[:, :2]
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    bad = int(np.count_nonzero(cross <= 0))

    def ang(u, v, w):
        x, y = v - u, w - u
        return np.degrees(np.arctan2(np.abs(x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]), (x * y).sum(1)))

    angles = np.stack([ang(a, b, c), ang(b, c, a), ang(c, a, b)], 1)
    return float(angles.min()), bad


def _domain(gmsh, name: str, h: float) -> None:
    occ = gmsh.model.occ
    if name == "holed-plate":
        r = occ.addRectangle(0, 0, 0, 2, 1)
        d1 = occ.addDisk(0.6, 0.5, 0, 0.2, 0.2)
        d2 = occ.addDisk(1.4, 0.5, 0, 0.12, 0.12)
        occ.cut([(2, r)], [(2, d1), (2, d2)])
    elif name == "l-shape":
        a = occ.addRectangle(0, 0, 0, 1, 1)
        b = occ.addRectangle(0.5, 0.5, 0, 0.5, 0.5)
        occ.cut([(2, a)], [(2, b)])
    elif name == "graded-disk":
        occ.addDisk(0, 0, 0, 1, 1)
    else:
        raise ValueError(name)
    occ.synchronize()
    # Grading: small elements near the origin / the first hole, large far away.
    f = gmsh.model.mesh.field
    f.add("MathEval", 1)
    if name == "graded-disk":
        f.setString(1, "F", f"{h} * (0.25 + 2 * sqrt(x*x + y*y))")
    elif name == "holed-plate":
        f.setString(1, "F", f"{h} * (0.3 + 1.5 * sqrt((x-0.6)^2 + (y-0.5)^2))")
    else:
        f.setString(1, "F", f"{h} * (0.3 + 1.5 * sqrt((x-0.5)^2 + (y-0.5)^2))")
    f.setAsBackgroundMesh(1)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)


def _perturb(points, tris, free, amount, seed):
    """Moves free vertices by up to `amount` times the local edge length, keeping every
    triangle positively oriented (float check with a margin)."""
    rng = np.random.default_rng(seed)
    p = points.copy()
    n = len(p)
    adj = [[] for _ in range(n)]
    for t, (a, b, c) in enumerate(tris):
        adj[a].append(t)
        adj[b].append(t)
        adj[c].append(t)
    for v in np.flatnonzero(free):
        ts = tris[adj[v]]
        others = ts[ts != v]
        h = np.linalg.norm(p[others] - p[v], axis=1).mean()
        off = np.zeros(p.shape[1])
        off[:2] = rng.uniform(-amount, amount, 2) * h
        for _ in range(8):
            q = p.copy()
            q[v] = p[v] + off
            a, b, c = q[ts[:, 0]], q[ts[:, 1]], q[ts[:, 2]]
            cr = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
            if np.all(cr > 1e-12 * h * h):
                p[v] = q[v]
                break
            off *= 0.5
    return p


def run_case(name: str, h: float, amount: float = 0.35, seed: int = 1, sweeps: int = 20) -> dict:
    """Builds one perturbed gmsh mesh and smooths it with every method; returns the figures."""
    import gmsh

    import qcsmooth
    import qcsmooth._core as core

    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add(name)
        _domain(gmsh, name, h)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        order = np.argsort(tags)
        tags = tags[order]
        pts = coords.reshape(-1, 3)[order]
        index = {int(t): i for i, t in enumerate(tags)}
        _, _, enodes = gmsh.model.mesh.getElements(2)
        tris = np.array([index[int(t)] for t in enodes[0]], dtype=np.int64).reshape(-1, 3)
        a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
        cr = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        flip = cr < 0
        tris[flip] = tris[flip][:, [0, 2, 1]]
        inner_tags, _, _ = gmsh.model.mesh.getNodes(2, -1, includeBoundary=False)
        free = np.zeros(len(tags), bool)
        free[[index[int(t)] for t in inner_tags]] = True
        start = _perturb(pts, tris, free, amount, seed)
        result = {"case": name, "vertices": len(pts), "triangles": len(tris), "free": int(free.sum())}
        result["input"] = min_angle_deg(start, tris)

        for method in ("laplace", "smart-laplace", "optimal", "combined", "optimal-slide", "combined-slide"):
            # The slide rows let the core find the boundary (and slide its straight sides);
            # the others hold gmsh's boundary nodes, as the peers do.
            slide = method.endswith("-slide")
            base = method.removesuffix("-slide")
            m = core.Mesh(start[:, :2].copy(), [("triangle", tris)], fixed=None if slide else ~free)
            t0 = time.perf_counter()
            try:
                # (joint: the package's default, as `qcsmooth smooth -m optimal` takes.)
                m.smooth(method=base, sweeps=sweeps, criterion=[("min-angle", 1.0)] if base in ("optimal", "combined") else None,
                         boundary="slide" if slide else "fixed", joint=qcsmooth.default_joint(base, ["triangle"]))
            except core.QcsmoothError as e:
                result[method] = (float("nan"), -1)
                result[method + "_error"] = str(e)
                continue
            result[method + "_s"] = time.perf_counter() - t0
            result[method] = min_angle_deg(m.points(), tris)
            if slide:
                # The domain change: the total area before and after (equal to rounding).
                def area(p):
                    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
                    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])).sum()

                result[method + "_area_change"] = abs(area(m.points()) - area(start[:, :2])) / area(start[:, :2])

        for algo in ("Laplace2D", "Relocate2D"):
            for t, p in zip(tags, start):
                gmsh.model.mesh.setNode(int(t), [float(p[0]), float(p[1]), 0.0], [])
            t0 = time.perf_counter()
            gmsh.model.mesh.optimize(algo, niter=sweeps)
            result["gmsh-" + algo + "_s"] = time.perf_counter() - t0
            t2, c2, _ = gmsh.model.mesh.getNodes()
            o2 = np.argsort(t2)
            p2 = c2.reshape(-1, 3)[o2]
            moved_boundary = np.abs(p2[~free] - start[~free]).max()
            result["gmsh-" + algo] = min_angle_deg(p2, tris)
            result["gmsh-" + algo + "_boundary_move"] = float(moved_boundary)
        return result
    finally:
        gmsh.finalize()


METHODS = ["laplace", "smart-laplace", "optimal", "combined", "optimal-slide", "combined-slide", "gmsh-Laplace2D",
           "gmsh-Relocate2D"]
CASES = [("holed-plate", 0.05), ("l-shape", 0.04), ("graded-disk", 0.08)]


def table(cases=CASES, **kw) -> list[str]:
    lines = [
        "## Minimum angle against peers (planar triangles)",
        "",
        "gmsh meshes (graded, non-convex, holed) with interior vertices randomly perturbed "
        "(35% of the local edge length, no inversion), boundary fixed, 20 sweeps/iterations each. "
        "Minimum angle in degrees over the whole mesh, computed independently with numpy; "
        "`inv` counts inverted or degenerate triangles in the result. The `-slide` columns let "
        "the boundary vertices on straight sides slide along them (`--boundary slide`; the "
        "relative change of the total area is in the last column: rounding only); the others "
        "hold every boundary vertex.",
        "",
        "| mesh | vertices | input | " + " | ".join(METHODS) + " | area change (slide) |",
        "|---|---:|---:|" + "---:|" * len(METHODS) + "---:|",
    ]
    for name, h in cases:
        r = run_case(name, h, **kw)
        cells = []
        for m in METHODS:
            ang, bad = r[m]
            cells.append(f"{ang:.2f}" + (f" ({bad} inv)" if bad else ""))
        change = max(r.get("optimal-slide_area_change", float("nan")), r.get("combined-slide_area_change", float("nan")))
        lines.append(f"| {name} | {r['vertices']:,} | {r['input'][0]:.2f} | " + " | ".join(cells) + f" | {change:.1e} |")
    return lines


SHARED = ["equil_tri2.vtk", "bad_circle_tri.vtk", "tri_5_xz.vtk"]


def shared_table() -> list[str]:
    """Minimum angle on the real triangle meshes of ../shared/meshes (Mesquite's collection),
    boundary and `fixed` vertices held, for every qcsmooth method (gmsh cannot take these
    meshes' fixed flags, so it is not in this table)."""
    from pathlib import Path

    import qcsmooth

    root = Path(__file__).resolve().parent.parent
    dirs = [root.parent / "shared" / "meshes", root / "tests" / "data"]
    lines = [
        "### Real meshes",
        "",
        "Mesquite's test meshes (LGPL), boundary and `fixed` vertices held, 20 sweeps; minimum "
        "angle in degrees (numpy).",
        "",
        "| mesh | triangles | input | laplace | smart-laplace | optimal | combined |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name in SHARED:
        path = next((d / name for d in dirs if (d / name).exists()), None)
        if path is None:
            continue
        mesh = qcsmooth.read_mesh(path)
        tris = np.concatenate([c.data for c in mesh.cells if c.type == "triangle"])
        row = [name, f"{len(tris):,}"]
        pts = np.asarray(mesh.points, float)

        def angle(p):
            # Project to the mesh's plane for the angle check (angles are frame-independent).
            q = p - p.mean(0)
            _, _, vt = np.linalg.svd(q, full_matrices=False)
            return min_angle_deg(q @ vt[:2].T, tris)[0] if p.shape[1] == 3 else min_angle_deg(p, tris)[0]

        a0 = angle(pts)
        row.append(f"{a0:.2f}")
        for method in ("laplace", "smart-laplace", "optimal", "combined"):
            out, _ = qcsmooth.smooth_mesh(mesh, method=method, sweeps=20)
            row.append(f"{angle(np.asarray(out.points, float)):.2f}")
        lines.append("| " + " | ".join(row) + " |")
    return lines
