"""Meshes of two regions (gmsh physical groups) meeting on a flat interface: the interface's
vertices held (as a `fixed` array would hold them) against sliding within the interface
(the default), and the boundary fixed, as a markdown table for BENCHMARKS.md:

    python bench/regions.py

A box of two volumes meeting on z = 1/2, tetrahedra by gmsh at two sizes, the vertices of each
region's inside and of the interface perturbed (the interface's within it) without inverting
anything. Measured with numpy: the worst minimum dihedral, each region's volume change, how
many interface vertices moved and whether they all kept z = 1/2 exactly. (The same code takes
a planar rectangle of two surfaces, dim 2.)
"""

from __future__ import annotations

import time

import gmsh
import meshio
import numpy as np

import qcsmooth


def _two_regions(dim: int, size: float, seed: int) -> meshio.Mesh:
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("two")
    if dim == 3:
        a = gmsh.model.occ.addBox(0, 0, 0, 1, 1, 0.5)
        b = gmsh.model.occ.addBox(0, 0, 0.5, 1, 1, 0.5)
    else:
        a = gmsh.model.occ.addRectangle(0, 0, 0, 0.5, 1)
        b = gmsh.model.occ.addRectangle(0.5, 0, 0, 0.5, 1)
    gmsh.model.occ.fragment([(dim, a)], [(dim, b)])
    gmsh.model.occ.synchronize()
    for i, (_, tag) in enumerate(gmsh.model.getEntities(dim)):
        gmsh.model.addPhysicalGroup(dim, [tag], i + 1)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.model.mesh.generate(dim)
    nodes, coords, _ = gmsh.model.mesh.getNodes()
    pts = np.zeros((int(nodes.max()) + 1, 3))
    pts[nodes.astype(np.int64)] = coords.reshape(-1, 3)
    kind, k = ("tetra", 4) if dim == 3 else ("triangle", 3)
    cells, tags = [], []
    for i, (_, tag) in enumerate(gmsh.model.getEntities(dim)):
        _, _, enodes = gmsh.model.mesh.getElements(dim, tag)
        conn = np.asarray(enodes[0], dtype=np.int64).reshape(-1, k)
        cells.append(conn)
        tags.append(np.full(len(conn), i + 1))
    gmsh.finalize()
    cells, tags = np.vstack(cells), np.concatenate(tags)
    used = np.unique(cells)
    remap = -np.ones(len(pts), dtype=np.int64)
    remap[used] = np.arange(len(used))
    pts, cells = pts[used][:, :dim], remap[cells]
    axis = 2 if dim == 3 else 0
    rng = np.random.default_rng(seed)
    inside = np.all((pts > 1e-9) & (pts < 1 - 1e-9), axis=1)
    on = np.abs(pts[:, axis] - 0.5) < 1e-12
    move = rng.uniform(-0.1, 0.1, size=pts.shape) * size
    move[on, axis] = 0.0
    new = pts + np.where(inside[:, None], move, 0.0)
    new[on, axis] = 0.5
    assert np.all(np.sign(_measure(new, cells)) == np.sign(_measure(pts, cells)))
    return meshio.Mesh(new, [(kind, cells)], cell_data={"gmsh:physical": [tags]})


def _measure(p: np.ndarray, c: np.ndarray) -> np.ndarray:
    if c.shape[1] == 4:
        a, b, d, e = (p[c[:, i]] for i in range(4))
        return np.einsum("ij,ij->i", np.cross(b - a, d - a), e - a) / 6
    a, b, d = (p[c[:, i]] for i in range(3))
    return 0.5 * ((b - a)[:, 0] * (d - a)[:, 1] - (b - a)[:, 1] * (d - a)[:, 0])


def rows(seed: int = 3) -> list:
    out = ["| mesh | vertices | cells | method | interface | worst | region change | interface vertices moved | time (s) |",
           "|---|---|---|---|---|---|---|---|---|"]
    # (A planar rectangle of two surfaces is left out: its worst triangles sit in the
    # rectangle's corners, at 45 degrees whatever moves.)
    for dim, size, name in ((3, 0.1, "box of two volumes, h 0.1"), (3, 0.07, "box of two volumes, h 0.07")):
        mesh = _two_regions(dim, size, seed)
        cells, tags = mesh.cells[0].data, mesh.cell_data["gmsh:physical"][0]
        axis = 2 if dim == 3 else 0
        on = np.abs(mesh.points[:, axis] - 0.5) < 1e-12
        measure = "min-dihedral" if dim == 3 else "min-angle"
        before = qcsmooth.quality_mesh(mesh).stats[measure].min
        out.append(f"| {name} | {len(mesh.points)} | {len(cells)} | input | | {before:.2f} | | | |")
        for method in ("optimal", "combined"):
            for mode in ("held", "slides", "boundary fixed"):
                kw = {"boundary": "fixed"} if mode == "boundary fixed" else {}
                fixed = on if mode == "held" else None
                t0 = time.perf_counter()
                res, _ = qcsmooth.smooth_mesh(mesh, method=method, fixed=fixed, **kw)
                dt = time.perf_counter() - t0
                worst = qcsmooth.quality_mesh(res).stats[measure].min
                change = max(abs(_measure(res.points, cells)[tags == r].sum() - _measure(mesh.points, cells)[tags == r].sum())
                             for r in (1, 2))
                moved = int(np.any(res.points[on] != mesh.points[on], axis=1).sum())
                kept = bool(np.all(res.points[on, axis] == 0.5))
                out.append(f"| | | | {method} | {mode} | {worst:.2f} | {change:.1e} | {moved} of {int(on.sum())}"
                           f"{'' if kept else ' (left it)'} | {dt:.2f} |")
    return out


if __name__ == "__main__":
    print("\n".join(rows()))
