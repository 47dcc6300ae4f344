"""Peer comparison on quad and mixed meshes: qcsmooth's methods against gmsh's optimisers.

Quad meshes are made with gmsh's recombination (every cell a quad: `Mesh.RecombineAll` with
the subdivision that splits the leftover triangles), their interior vertices randomly
perturbed keeping every quad strictly convex, then smoothed with the same fixed boundary by:
Laplacian, smart Laplacian, qcsmooth optimal and combined (`min-angle`, and `optimal` with
`min-scaled-jacobian`), and gmsh's `optimize("Laplace2D")` and `optimize("Relocate2D")`. The
minimum angle, the minimum scaled Jacobian (Verdict's: the smallest sine of a corner) and the
number of non-convex quads of every result are computed here, independently of qcsmooth, with
numpy. The real meshes of ../shared/meshes (Mesquite's, LGPL) are smoothed by qcsmooth alone
(gmsh cannot take their fixed flags).

Used by bench/run.py (BENCHMARKS.md); `python bench/peers_quad.py` prints the tables.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

SWEEPS = 20


def quad_measures(points: np.ndarray, quads: np.ndarray) -> tuple[float, float, int]:
    """(minimum corner angle in degrees, minimum scaled Jacobian, number of quads with a
    corner whose cross product is not positive) over the quads."""
    p = points[:, :2]
    q = p[quads]  # (m, 4, 2)
    nxt = np.roll(q, -1, axis=1) - q
    prv = np.roll(q, 1, axis=1) - q
    cross = nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]
    dot = (nxt * prv).sum(-1)
    ln = np.linalg.norm(nxt, axis=-1) * np.linalg.norm(prv, axis=-1)
    ang = np.degrees(np.arctan2(cross, dot))
    bad = int(np.count_nonzero((cross <= 0).any(axis=1)))
    return float(ang.min()), float((cross / ln).min()), bad


def _perturb(points, quads, free, amount, seed):
    """Moves free vertices by up to `amount` times the local edge length, keeping every quad
    strictly convex (float check with a margin)."""
    rng = np.random.default_rng(seed)
    p = points.copy()
    adj = [[] for _ in range(len(p))]
    for c, cell in enumerate(quads):
        for v in cell:
            adj[v].append(c)
    for v in np.flatnonzero(free):
        qs = quads[adj[v]]
        nb = np.unique(np.concatenate([qs[:, [1, 3]][qs[:, 0] == v], qs[:, [0, 2]][qs[:, 1] == v],
                                       qs[:, [1, 3]][qs[:, 2] == v], qs[:, [0, 2]][qs[:, 3] == v]]))
        h = np.linalg.norm(p[nb] - p[v], axis=1).mean()
        off = np.zeros(p.shape[1])
        off[:2] = rng.uniform(-amount, amount, 2) * h
        for _ in range(8):
            r = p.copy()
            r[v] = p[v] + off
            _, _, nonconvex = quad_measures(r, qs)
            qq = r[qs][..., :2]
            nxt = np.roll(qq, -1, axis=1) - qq
            prv = np.roll(qq, 1, axis=1) - qq
            cr = nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]
            if nonconvex == 0 and np.all(cr > 1e-9 * h * h):
                p[v] = r[v]
                break
            off *= 0.5
    return p


def _domain(gmsh, name: str, h: float) -> None:
    occ = gmsh.model.occ
    if name == "holed-plate":
        r = occ.addRectangle(0, 0, 0, 2, 1)
        d = occ.addDisk(0.7, 0.5, 0, 0.25, 0.25)
        occ.cut([(2, r)], [(2, d)])
    elif name == "l-shape":
        a = occ.addRectangle(0, 0, 0, 1, 1)
        b = occ.addRectangle(0.5, 0.5, 0, 0.5, 0.5)
        occ.cut([(2, a)], [(2, b)])
    elif name == "disk":
        occ.addDisk(0, 0, 0, 1, 1)
    else:
        raise ValueError(name)
    occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    gmsh.option.setNumber("Mesh.MeshSizeMin", h)


# Methods in table order: (column, qcsmooth method, criterion) or a gmsh algorithm.
#: How many joint steps the `--joint` columns allow (`joint=`).
JOINT = 5
#: (column, method, criterion, joint steps).
QC = [
    ("laplace", "laplace", None, 0),
    ("smart-laplace", "smart-laplace", None, 0),
    ("optimal --joint 0", "optimal", "min-angle", 0),
    ("combined", "combined", "min-angle", 0),
    (f"optimal (default: --joint {JOINT})", "optimal", "min-angle", JOINT),
    (f"combined --joint {JOINT}", "combined", "min-angle", JOINT),
    ("optimal (min-scaled-jacobian)", "optimal", "min-scaled-jacobian", JOINT),
    ("combined (min-scaled-jacobian)", "combined", "min-scaled-jacobian", 0),
]
GMSH = ["Laplace2D", "Relocate2D"]


def run_case(name: str, h: float, amount: float = 0.35, seed: int = 1) -> dict:
    import gmsh

    import qcsmooth._core as core

    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add(name)
        _domain(gmsh, name, h)
        gmsh.option.setNumber("Mesh.RecombineAll", 1)
        gmsh.option.setNumber("Mesh.Algorithm", 8)
        gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 1)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        order = np.argsort(tags)
        tags = tags[order]
        pts = coords.reshape(-1, 3)[order]
        index = {int(t): i for i, t in enumerate(tags)}
        types, _, enodes = gmsh.model.mesh.getElements(2)
        quads = np.array([index[int(t)] for t in enodes[list(types).index(3)]], dtype=np.int64).reshape(-1, 4)
        _, _, before_bad = quad_measures(pts, quads)
        # Counter-clockwise.
        q = pts[quads][..., :2]
        area = ((q[:, 2] - q[:, 0])[:, 0] * (q[:, 3] - q[:, 1])[:, 1] - (q[:, 2] - q[:, 0])[:, 1] * (q[:, 3] - q[:, 1])[:, 0])
        quads[area < 0] = quads[area < 0][:, ::-1]
        inner_tags, _, _ = gmsh.model.mesh.getNodes(2, -1, includeBoundary=False)
        free = np.zeros(len(tags), bool)
        free[[index[int(t)] for t in inner_tags]] = True
        start = _perturb(pts, quads, free, amount, seed)
        res = {"case": name, "vertices": len(pts), "quads": len(quads), "input": quad_measures(start, quads),
               "mesh_nonconvex": before_bad}
        for col, method, crit, joint in QC:
            m = core.Mesh(start[:, :2].copy(), [("quad", quads)], fixed=~free)
            t0 = time.perf_counter()
            m.smooth(method=method, sweeps=SWEEPS, criterion=[(crit, 1.0)] if crit else None, boundary="fixed",
                     joint=joint)
            res[col + "_s"] = time.perf_counter() - t0
            res[col] = quad_measures(m.points(), quads)
        for algo in GMSH:
            for t, p in zip(tags, start):
                gmsh.model.mesh.setNode(int(t), [float(p[0]), float(p[1]), 0.0], [])
            t0 = time.perf_counter()
            gmsh.model.mesh.optimize(algo, niter=SWEEPS)
            res["gmsh-" + algo + "_s"] = time.perf_counter() - t0
            t2, c2, _ = gmsh.model.mesh.getNodes()
            p2 = c2.reshape(-1, 3)[np.argsort(t2)]
            res["gmsh-" + algo] = quad_measures(p2, quads)
            res["gmsh-" + algo + "_boundary_move"] = float(np.abs(p2[~free] - start[~free]).max())
        return res
    finally:
        gmsh.finalize()


CASES = [("holed-plate", 0.08), ("l-shape", 0.05), ("disk", 0.1)]
COLUMNS = [c for c, _, _, _ in QC] + ["gmsh-" + a for a in GMSH]


def _cell(m: tuple[float, float, int]) -> str:
    ang, sj, bad = m
    return f"{ang:.2f} / {sj:.3f}" + (f" ({bad} nc)" if bad else "")


def table(cases=CASES) -> list[str]:
    lines = [
        "## Quad meshes against peers",
        "",
        f"gmsh quad meshes (recombined, every cell a quad) with interior vertices randomly perturbed "
        f"(35% of the local edge length, every quad kept convex), boundary fixed, {SWEEPS} "
        "sweeps/iterations each. Each cell: minimum angle in degrees / minimum scaled Jacobian, "
        "computed independently with numpy; `nc` counts non-convex or inverted quads in the result.",
        "",
        "| mesh | quads | input | " + " | ".join(COLUMNS) + " |",
        "|---|---:|---:|" + "---:|" * len(COLUMNS),
    ]
    times = []
    for name, h in cases:
        r = run_case(name, h)
        lines.append(f"| {name} | {r['quads']:,} | {_cell(r['input'])} | " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |")
        times.append(f"{name}: " + ", ".join(f"{r[c + '_s']:.2f}" for c in COLUMNS))
    lines += ["", "Seconds per run, in the columns' order: " + "; ".join(times) + "."]
    return lines


SHARED = ["square_quad_10_rand.vtk", "hole_scheme.vtk", "horse20x10_2_4.vtk", "halfCirc.vtk", "hybrid_3quad_1tri.vtk"]


def shared_table() -> list[str]:
    import qcsmooth

    root = Path(__file__).resolve().parent.parent
    dirs = [root.parent / "shared" / "meshes", root / "tests" / "data"]
    lines = [
        "### Real quad and mixed meshes",
        "",
        f"Mesquite's test meshes (LGPL), boundary and `fixed` vertices held, {SWEEPS} sweeps; minimum "
        "quad angle in degrees / minimum scaled Jacobian of the quads (numpy; `nc`: non-convex quads).",
        "",
        "| mesh | cells | input | " + " | ".join(c for c, _, _, _ in QC) + " |",
        "|---|---:|---:|" + "---:|" * len(QC),
    ]
    for name in SHARED:
        path = next((d / name for d in dirs if (d / name).exists()), None)
        if path is None:
            continue
        mesh = qcsmooth.read_mesh(path)
        quads = np.concatenate([c.data for c in mesh.cells if c.type == "quad"])
        ncells = sum(len(c.data) for c in mesh.cells if c.type in ("quad", "triangle"))

        def meas(p):
            p = np.asarray(p, float)
            q = p - p.mean(0)
            _, _, vt = np.linalg.svd(q, full_matrices=False)
            p2 = q @ vt[:2].T
            m = quad_measures(p2, quads)
            # (The projection may mirror the plane: then every corner turns the other way.)
            if m[2] == len(quads):
                p2[:, 1] *= -1
                m = quad_measures(p2, quads)
            return m

        row = [name, f"{ncells:,}", _cell(meas(mesh.points))]
        for _, method, crit, joint in QC:
            kw = {"criterion": [(crit, 1.0)]} if crit else {}
            kw["joint"] = joint
            try:
                out, _ = qcsmooth.smooth_mesh(mesh, method=method, sweeps=SWEEPS, boundary="fixed", **kw)
                row.append(_cell(meas(out.points)))
            except qcsmooth.QcsmoothError as e:  # e.g. a quad-only criterion on a mixed mesh
                row.append("n/a (" + str(e).split(";")[0] + ")")
        lines.append("| " + " | ".join(row) + " |")
    return lines


if __name__ == "__main__":
    print("\n".join(table() + [""] + shared_table()))
