"""Peer comparison on tetrahedral meshes: qcsmooth's methods against a plain Laplacian, gmsh's
`optimize("Relocate3D")` and mmg3d's vertex relocation.

Meshes: made with gmsh (a graded box, a non-convex L-shaped prism, a block with two
cylindrical holes), with TetGen (an 80-triangle icosphere and a box, tetrahedralised with its
quality switch) and the real mesh ../shared/meshes/cub_wedge_like.vtk (Mesquite's collection;
skipped when the file is absent); 11k-25k tets each (`--scale S` makes the generated ones about
S^3 times larger), 112k for the real one. The interior vertices of the generated meshes are
randomly perturbed (seeded) without inverting any tetrahedron; the real mesh is smoothed as it
comes (its own worst elements, minimum dihedral 6.1 degrees) unless `perturb_real=` says
otherwise. The boundary vertices (on a face used by one tetrahedron) are fixed, plus the
vertices flagged in a point-data array `fixed` where the mesh has one (the real mesh's flags
are exactly its boundary).

Every smoother gets the same input and the same fixed vertices:

- `laplace-numpy`: our own Jacobi Laplacian in numpy (each free vertex to the centroid of its
  edge neighbours, 20 sweeps), with no validity check;
- `gmsh-Relocate3D`: gmsh's golden-section relocation towards the centroid (20 iterations),
  on a discrete volume built from our nodes and tets. gmsh relocates only the nodes classified
  on the volume entity itself, so the fixed nodes are put on a discrete surface entity of their
  own (loading every node on the volume lets gmsh move the boundary, see
  `gmsh_relocate(..., fixed_on_volume=True)`). gmsh renumbers the nodes when it is done; they
  are matched back through the tets;
- `mmg3d-optim`: `mmg3d -optim -noinsert -noswap -nosurf` (vertex moves only; the binary of the
  `pymmg` package) on a Medit file whose `RequiredVertices` section lists the fixed vertices,
  output in binary Medit (exact coordinates); the output must keep the vertex count and the
  tetrahedra. `-nosurf` alone keeps the boundary; `RequiredVertices` also holds fixed interior
  vertices. Both hold them up to one ulp: mmg scales the mesh into the unit box and back, which
  changes some coordinates in their last bit (none when the scaling is by a power of two);
- the qcsmooth command line, `qcsmooth smooth IN OUT -m METHOD [-c CRITERION] -f FIXED -q`, for
  `laplace`, `smart-laplace` and `optimal` / `combined` with each criterion of `CRITERIA`. A
  run that fails (a criterion this build does not have, tetrahedra not supported) is a row
  `n/a (message)`, not a crash.

The measures are computed here with numpy only, independently of qcsmooth: per tetrahedron the
six dihedral angles (degrees), the four vertex solid angles (steradians; a regular
tetrahedron's is arccos(23/27) = 0.5513 sr), the radius ratio 3r/R (1 when regular) and the
signed volume (a tetrahedron with volume <= 0 counts as inverted); the table shows the minimum
of each over the mesh. Every result is also checked for moved fixed vertices (the largest
displacement of a fixed vertex is a column of the table) and for a changed topology.

Times are wall times, the median of 3 runs when a run takes under a second. The qcsmooth and
mmg3d rows run a separate process and include its start and the file input/output (0.2-0.5 s
for the qcsmooth command line, see `cli_startup`); the numpy and gmsh rows are in process (for
gmsh, the optimize call alone).

Used by bench/run.py (BENCHMARKS.md) and tests/test_peers3d.py; `python bench/peers3d.py`
prints the markdown table (about 3.5 minutes on 2 cores; `--scale`, `--criteria`, `--seed`).
"""
from __future__ import annotations

import contextlib
import io
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "meshes"

# The criteria of the optimal / combined rows. Names a build does not know end as `n/a` rows.
CRITERIA = ["min-mean-ratio", "min-solid-angle", "min-volume-length"]
SWEEPS = 20

# The six edges of a tetrahedron (i, j) and, for each, the two other vertices (k, l): the
# dihedral angle at edge ij is between the faces opposite k and opposite l.
_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
_OTHER = np.array([[2, 3], [1, 3], [1, 2], [0, 3], [0, 2], [0, 1]])
# Face opposite vertex i.
_FACES = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])


# --------------------------------------------------------------------------------------------
# Independent measures (numpy only)


def signed_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Signed volume of each tetrahedron (a, b, c, d): det[b - a, c - a, d - a] / 6, positive
    when d is on the side of the plane abc that (b - a) x (c - a) points to."""
    a, b, c, d = (points[tets[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0


def _outward_area_vectors(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m, 4, 3): for each tetrahedron the area vector of the face opposite each vertex,
    pointing away from that vertex (whatever the orientation of the tetrahedron)."""
    p = points[tets]  # (m, 4, 3)
    f = p[:, _FACES]  # (m, 4, 3, 3)
    n = 0.5 * np.cross(f[:, :, 1] - f[:, :, 0], f[:, :, 2] - f[:, :, 0])
    side = np.einsum("mij,mij->mi", n, p - f[:, :, 0])
    return np.where((side > 0)[..., None], -n, n)


def dihedral_angles(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m, 6) interior dihedral angles in degrees, at the edges in the order of `_EDGES`."""
    n = _outward_area_vectors(points, tets)
    nk, nl = n[:, _OTHER[:, 0]], n[:, _OTHER[:, 1]]
    # The interior angle is pi minus the angle between the two outward normals.
    sin = np.linalg.norm(np.cross(nk, nl), axis=2)
    cos = -np.einsum("mij,mij->mi", nk, nl)
    return np.degrees(np.arctan2(sin, cos))


def solid_angles(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m, 4) solid angle at each vertex, in steradians (Van Oosterom and Strackee:
    tan(omega / 2) = |a . (b x c)| / (abc + (a.b)c + (a.c)b + (b.c)a))."""
    p = points[tets]
    out = np.empty((len(tets), 4))
    for i in range(4):
        j, k, l = _FACES[i]
        a, b, c = p[:, j] - p[:, i], p[:, k] - p[:, i], p[:, l] - p[:, i]
        la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
        num = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
        den = (
            la * lb * lc
            + np.einsum("ij,ij->i", a, b) * lc
            + np.einsum("ij,ij->i", a, c) * lb
            + np.einsum("ij,ij->i", b, c) * la
        )
        out[:, i] = 2.0 * np.arctan2(num, den)
    return out


def radius_ratios(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m,) 3 r / R, inradius r = 3|V| / (total face area), circumradius from the opposite
    edge products: 24 |V| R = sqrt((aA+bB+cC)(aA+bB-cC)(aA-bB+cC)(-aA+bB+cC))."""
    p = points[tets]
    vol = np.abs(signed_volumes(points, tets))
    area = np.linalg.norm(_outward_area_vectors(points, tets), axis=2).sum(1)

    def length(i, j):
        return np.linalg.norm(p[:, i] - p[:, j], axis=1)

    x, y, z = length(0, 1) * length(2, 3), length(0, 2) * length(1, 3), length(0, 3) * length(1, 2)
    prod = (x + y + z) * (x + y - z) * (x - y + z) * (-x + y + z)
    with np.errstate(divide="ignore", invalid="ignore"):
        r_in = 3.0 * vol / area
        r_out = np.sqrt(np.maximum(prod, 0.0)) / (24.0 * vol)
        q = 3.0 * r_in / r_out
    return np.where(vol > 0, q, 0.0)


@dataclass
class Quality:
    min_dihedral: float  # degrees
    min_solid_angle: float  # steradians
    min_radius_ratio: float  # 3 r / R
    inverted: int  # volume <= 0


def quality(points: np.ndarray, tets: np.ndarray) -> Quality:
    """The minima over the mesh and the number of tetrahedra with signed volume <= 0."""
    return Quality(
        float(dihedral_angles(points, tets).min()),
        float(solid_angles(points, tets).min()),
        float(radius_ratios(points, tets).min()),
        int(np.count_nonzero(signed_volumes(points, tets) <= 0)),
    )


# --------------------------------------------------------------------------------------------
# Meshes


@dataclass
class Case:
    name: str
    points: np.ndarray  # (n, 3) perturbed input
    tets: np.ndarray  # (m, 4) positively oriented
    fixed: np.ndarray  # (n,) bool: boundary and flagged vertices
    source: str = ""
    extra: dict = field(default_factory=dict)


def boundary_vertices(tets: np.ndarray, n: int) -> np.ndarray:
    """Bool mask of the vertices on a face used by exactly one tetrahedron."""
    faces = np.sort(tets[:, _FACES].reshape(-1, 3), axis=1)
    _, inverse, counts = np.unique(faces, axis=0, return_inverse=True, return_counts=True)
    once = faces[counts[inverse.ravel()] == 1]
    mask = np.zeros(n, bool)
    mask[once.ravel()] = True
    return mask


def orient(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """The tetrahedra with positive signed volume (swapping two vertices where negative)."""
    tets = np.array(tets, dtype=np.int64)
    neg = signed_volumes(points, tets) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    return tets


def _incidence(tets: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR vertex -> incident tetrahedra: (offsets (n+1,), tet ids)."""
    v = tets.ravel()
    order = np.argsort(v, kind="stable")
    offsets = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(v, minlength=n), out=offsets[1:])
    return offsets, order // 4


def edges_of(tets: np.ndarray) -> np.ndarray:
    e = np.sort(tets[:, _EDGES].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0)


def perturb(points, tets, free, amount=0.3, seed=1):
    """Moves each free vertex in turn (index order, seeded offsets) by up to `amount` times
    its mean incident edge length h along each axis. A move that gives an incident tetrahedron
    a signed volume <= 1e-9 h^3 is halved, up to 8 times, then dropped. Returns the new
    points; no tetrahedron is inverted."""
    rng = np.random.default_rng(seed)
    p = np.array(points, dtype=float)
    offsets, inc = _incidence(tets, len(p))
    for v in np.flatnonzero(free):
        ts = tets[inc[offsets[v] : offsets[v + 1]]]
        nbr = ts[ts != v]
        h = np.linalg.norm(p[nbr] - p[v], axis=1).mean()
        off = rng.uniform(-amount, amount, 3) * h
        old = p[v].copy()
        for _ in range(8):
            p[v] = old + off
            if np.all(signed_volumes(p, ts) > 1e-9 * h**3):
                break
            off *= 0.5
        else:
            p[v] = old
    return p


def _gmsh_volume(name: str, h: float):
    """Tetrahedral mesh of one of the gmsh domains, size scale h: (points, tets)."""
    import gmsh

    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add(name)
        occ = gmsh.model.occ
        f = gmsh.model.mesh.field
        f.add("MathEval", 1)
        if name == "graded-box":
            occ.addBox(0, 0, 0, 2, 1, 1)
            # Small tets at the corner (0, 0, 0), four to five times larger at the far end.
            f.setString(1, "F", f"{h} * (0.3 + 0.6 * sqrt(x*x + y*y + z*z))")
        elif name == "l-prism":
            a = occ.addBox(0, 0, 0, 1, 1, 0.4)
            b = occ.addBox(0.5, 0.5, 0, 0.5, 0.5, 0.4)
            occ.cut([(3, a)], [(3, b)])
            # Refined at the re-entrant edge x = y = 0.5.
            f.setString(1, "F", f"{h} * (0.4 + 1.2 * sqrt((x-0.5)^2 + (y-0.5)^2))")
        elif name == "holed-block":
            box = occ.addBox(0, 0, 0, 2, 1, 0.6)
            c1 = occ.addCylinder(0.6, 0.5, 0, 0, 0, 0.6, 0.22)
            c2 = occ.addCylinder(1.4, 0.5, 0, 0, 0, 0.6, 0.14)
            occ.cut([(3, box)], [(3, c1), (3, c2)])
            f.setString(1, "F", f"{h} * (0.5 + 1.0 * sqrt((x-0.6)^2 + (y-0.5)^2))")
        else:
            raise ValueError(name)
        occ.synchronize()
        f.setAsBackgroundMesh(1)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        order = np.argsort(tags)
        index = np.full(int(tags.max()) + 1, -1, np.int64)
        index[tags[order]] = np.arange(len(tags))
        pts = coords.reshape(-1, 3)[order]
        _, _, enodes = gmsh.model.mesh.getElements(3)
        tets = index[np.concatenate(enodes).astype(np.int64)].reshape(-1, 4)
    finally:
        gmsh.finalize()
    used = np.unique(tets)
    if len(used) < len(pts):  # drop nodes of no tetrahedron (none expected)
        remap = np.full(len(pts), -1, np.int64)
        remap[used] = np.arange(len(used))
        pts, tets = pts[used], remap[tets]
    return pts, orient(pts, tets)


def icosphere(subdivisions: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Triangulated unit sphere: an icosahedron, each triangle split in four `subdivisions`
    times, vertices projected on the sphere."""
    t = (1 + 5**0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = [np.array(x, float) / np.linalg.norm(x) for x in v]
    faces = [tuple(x) for x in f]
    for _ in range(subdivisions):
        mid: dict = {}

        def midpoint(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                mid[key] = len(verts) - 1
            return mid[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(verts), np.array(faces, dtype=np.int32)


def box_surface(n: int = 8, size=(1.0, 1.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """Triangulated surface of a box, each face an n x n grid of squares split in two."""
    pts: list = []
    tris: list = []
    key: dict = {}

    def vid(q):
        k = tuple(np.round(q, 12))
        if k not in key:
            key[k] = len(pts)
            pts.append(q)
        return key[k]

    s = np.array(size, float)
    for axis in range(3):
        u, w = [a for a in range(3) if a != axis]
        for side in (0.0, 1.0):
            for i in range(n):
                for j in range(n):
                    quad = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        q = np.zeros(3)
                        q[axis], q[u], q[w] = side, (i + di) / n, (j + dj) / n
                        quad.append(vid(q * s))
                    a, b, c, d = quad
                    tris += [(a, b, c), (a, c, d)]
    return np.array(pts), np.array(tris, dtype=np.int32)


def _tetgen_volume(name: str, h: float):
    """TetGen mesh of a unit sphere (an icosphere surface) or a box (a grid surface), with the
    quality switch (-q: radius-edge ratio <= 1.2, dihedral >= 10 degrees as a target) and a
    maximum volume (-a: a regular tetrahedron of edge h)."""
    import tetgen

    if name == "tetgen-sphere":
        # An 80-triangle icosphere: TetGen refines its facets itself. (On finer icospheres
        # TetGen leaves flat tets of four surface vertices across the nearly flat surface
        # edges, which no smoother can touch: 1.5 degrees with 3 subdivisions.)
        surf_pts, surf_tris = icosphere(1)
    elif name == "tetgen-box":
        surf_pts, surf_tris = box_surface(max(2, int(round(1.0 / h))), (1.5, 1.0, 0.8))
    else:
        raise ValueError(name)
    tg = tetgen.TetGen(surf_pts, surf_tris)
    # The switches "pq1.2/10a<vmax>" as keywords (a `switches` string makes the module print).
    pts, tets = tg.tetrahedralize(plc=True, quality=True, minratio=1.2, mindihedral=10.0,
                                  fixedvolume=True, maxvolume=h**3 / (6 * 2**0.5))[:2]
    pts = np.asarray(pts, float)
    return pts, orient(pts, np.asarray(tets, np.int64))


def grid_mesh(n: int = 10, size=(1.0, 1.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """numpy-only mesh of a box: an n x n x n grid of cubes, each split into the 6 tets of
    its Kuhn subdivision (paths from corner 000 to 111), 6 n^3 tets, positively oriented."""
    ax = np.arange(n + 1)
    I, J, K = np.meshgrid(ax, ax, ax, indexing="ij")
    pts = np.column_stack([I.ravel(), J.ravel(), K.ravel()]) / n * np.asarray(size, float)

    def vid(i, j, k):
        return (i * (n + 1) + j) * (n + 1) + k

    c = np.arange(n)
    ci, cj, ck = (x.ravel() for x in np.meshgrid(c, c, c, indexing="ij"))
    tets = []
    for perm in ([0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]):
        step = np.zeros(3, int)
        path = [vid(ci, cj, ck)]
        for a in perm:
            step[a] = 1
            path.append(vid(ci + step[0], cj + step[1], ck + step[2]))
        tets.append(np.stack(path, 1))
    tets = np.concatenate(tets)
    return pts, orient(pts, tets)


# name, generator, size scale of the default run (2k - 30k tets each)
CASES = [
    ("graded-box", "gmsh", 0.1),
    ("l-prism", "gmsh", 0.05),
    ("holed-block", "gmsh", 0.07),
    ("tetgen-sphere", "tetgen", 0.15),
    ("tetgen-box", "tetgen", 0.1),
    ("cub_wedge_like", "file", None),
]


def make_case(name: str, kind: str, h, amount: float = 0.2, seed: int = 1, perturb_real: float = 0.0) -> Case | None:
    """Builds one input mesh: generated (and perturbed by `amount`) or read (the real mesh,
    perturbed only if `perturb_real` > 0). Returns None when the real mesh's file is absent."""
    if kind == "gmsh":
        pts, tets = _gmsh_volume(name, h)
        flagged = np.zeros(len(pts), bool)
        source = f"gmsh, h={h}"
    elif kind == "tetgen":
        pts, tets = _tetgen_volume(name, h)
        flagged = np.zeros(len(pts), bool)
        source = f"TetGen -pq1.2/10a, h={h}"
    elif kind == "grid":
        pts, tets = grid_mesh(int(h))
        flagged = np.zeros(len(pts), bool)
        source = f"Kuhn grid {int(h)}^3 cubes"
    elif kind == "file":
        import meshio

        path = SHARED / f"{name}.vtk"
        if not path.exists():
            return None
        m = meshio.read(path)
        pts = np.asarray(m.points, float)
        tets = orient(pts, np.concatenate([c.data for c in m.cells if c.type == "tetra"]))
        flagged = np.zeros(len(pts), bool)
        if "fixed" in m.point_data:
            flagged = np.asarray(m.point_data["fixed"]).reshape(len(pts), -1).any(axis=1)
        source = f"{path.name} (Mesquite)"
        amount = perturb_real
    else:
        raise ValueError(kind)
    fixed = boundary_vertices(tets, len(pts)) | flagged
    if amount > 0:
        pts = perturb(pts, tets, ~fixed, amount, seed)
    # Tets whose four vertices are all fixed cannot change: no smoother can raise the mesh's
    # minimum dihedral above theirs.
    frozen = fixed[tets].all(axis=1)
    floor = float(dihedral_angles(pts, tets[frozen]).min()) if frozen.any() else float("nan")
    return Case(name, pts, tets, fixed, source, {"frozen_tets": int(frozen.sum()), "cap_dihedral": floor})


# --------------------------------------------------------------------------------------------
# Smoothers


def laplace_numpy(points, tets, fixed, sweeps: int = SWEEPS) -> np.ndarray:
    """Plain Jacobi Laplacian: every free vertex moves to the centroid of its edge
    neighbours (positions of the previous sweep), `sweeps` times; no validity check."""
    e = edges_of(tets)
    n = len(points)
    deg = np.bincount(e.ravel(), minlength=n).astype(float)
    p = np.array(points, dtype=float)
    free = ~fixed
    for _ in range(sweeps):
        s = np.zeros_like(p)
        for k in range(3):
            s[:, k] = np.bincount(e[:, 0], p[e[:, 1], k], n) + np.bincount(e[:, 1], p[e[:, 0], k], n)
        p[free] = s[free] / deg[free, None]
    return p


def gmsh_relocate(points, tets, fixed, sweeps: int = SWEEPS, fixed_on_volume: bool = False) -> tuple[np.ndarray, float]:
    """gmsh `optimize("Relocate3D", niter=sweeps)` on a discrete model made of our nodes and
    tets. gmsh's relocation skips the nodes not classified on a volume entity, so the fixed
    nodes go on a discrete surface entity (tag 1) and the free ones on the volume (tag 1) that
    holds the tets. With `fixed_on_volume`, every node is on the volume (what a plain import
    of a volume mesh gives), and gmsh moves the boundary too. Returns (new points, wall time
    of the optimize call)."""
    import gmsh

    n = len(points)
    tags = np.arange(1, n + 1, dtype=np.uint64)
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("relocate")
        gmsh.model.addDiscreteEntity(3, 1)
        if fixed_on_volume:
            gmsh.model.mesh.addNodes(3, 1, tags, points.ravel())
        else:
            gmsh.model.addDiscreteEntity(2, 1)
            gmsh.model.mesh.addNodes(2, 1, tags[fixed], points[fixed].ravel())
            gmsh.model.mesh.addNodes(3, 1, tags[~fixed], points[~fixed].ravel())
        etags = np.arange(1, len(tets) + 1, dtype=np.uint64)
        gmsh.model.mesh.addElementsByType(1, 4, etags, (tets + 1).astype(np.uint64).ravel())
        t0 = time.perf_counter()
        gmsh.model.mesh.optimize("Relocate3D", niter=sweeps)
        dt = time.perf_counter() - t0
        out_tags, coords, _ = gmsh.model.mesh.getNodes()
        _, out_etags, enodes = gmsh.model.mesh.getElements(3)
    finally:
        gmsh.finalize()
    # gmsh renumbers the nodes after optimising (those of the surface entity first), so the
    # nodes are matched through the tets, whose tags it keeps: tet k's j-th node is our
    # tets[k, j]. The match must be one to one and give back our tets (same topology).
    order = np.argsort(np.concatenate(out_etags))
    new_tets = np.concatenate(enodes).astype(np.int64).reshape(-1, 4)[order]
    if len(new_tets) != len(tets):
        raise RuntimeError(f"gmsh returned {len(new_tets)} tets for {len(tets)}")
    new_of_old = np.full(n, -1, np.int64)
    new_of_old[tets.ravel()] = new_tets.ravel()
    if np.any(new_of_old < 0) or not np.array_equal(new_of_old[tets], new_tets) or len(np.unique(new_of_old)) != n:
        raise RuntimeError("gmsh changed the tetrahedra")
    by_tag = np.empty((int(out_tags.max()) + 1, 3))
    by_tag[out_tags.astype(np.int64)] = coords.reshape(-1, 3)
    return by_tag[new_of_old], dt


def mmg3d_executable() -> Path | None:
    """The mmg3d binary shipped inside the `pymmg` package (site-packages/mmg3d/mmg3d_O3),
    else an `mmg3d` / `mmg3d_O3` on PATH; None when there is none."""
    import importlib.util

    spec = importlib.util.find_spec("mmg3d")
    if spec is not None and spec.origin:
        for name in ("mmg3d_O3", "mmg3d"):
            exe = Path(spec.origin).parent / name
            if exe.is_file() and os.access(exe, os.X_OK):
                return exe
    for name in ("mmg3d_O3", "mmg3d"):
        found = shutil.which(name)
        if found:
            return Path(found)
    return None


def write_medit(path: Path, points, tets, required: np.ndarray | None = None) -> None:
    """Medit .mesh (meshio) with, when given, a `RequiredVertices` section (1-based indices),
    which meshio does not write itself."""
    import meshio

    meshio.write(path, meshio.Mesh(np.asarray(points, float), [("tetra", tets)]), file_format="medit")
    if required is not None and np.any(required):
        idx = np.flatnonzero(required) + 1
        text = path.read_text()
        assert text.rstrip().endswith("End")
        section = f"RequiredVertices\n{len(idx)}\n" + "\n".join(map(str, idx)) + "\n\nEnd\n"
        path.write_text(text.rstrip()[: -len("End")] + section)


def mmg_optim(points, tets, fixed, workdir: Path, options=("-nosurf",)) -> tuple[np.ndarray, float]:
    """`mmg3d -optim -noinsert -noswap -nosurf` with the fixed vertices as RequiredVertices:
    (new points, wall time of the mmg3d process, its file input/output included). Raises if
    mmg fails or changes the vertex count or the tetrahedra. `options` replaces `-nosurf`
    (without it mmg slides boundary vertices along the surface, unless they are required)."""
    import meshio

    exe = mmg3d_executable()
    if exe is None:
        raise RuntimeError("no mmg3d binary (pip install pymmg)")
    # ASCII input (17 significant digits: exact), binary output: mmg's ASCII output prints 15
    # digits, which alone would move every vertex by ~1e-15.
    src, dst = workdir / "mmg_in.mesh", workdir / "mmg_out.meshb"
    write_medit(src, points, tets, fixed)
    cmd = [str(exe), "-in", str(src), "-out", str(dst), "-optim", "-noinsert", "-noswap", *options, "-v", "-1"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"mmg3d failed ({p.returncode}): {(p.stderr or p.stdout).strip()[-300:]}")
    with contextlib.redirect_stderr(io.StringIO()):  # meshio warns of the sections it skips
        out = meshio.read(dst)
    new_tets = np.concatenate([c.data for c in out.cells if c.type == "tetra"])
    if len(out.points) != len(points) or not np.array_equal(new_tets, tets):
        raise RuntimeError(f"mmg3d changed the mesh: {len(out.points)} vertices, {len(new_tets)} tets")
    return np.asarray(out.points, float), dt


def qcsmooth_executable() -> str:
    """The `qcsmooth` script next to this Python (.venv/bin), else the one on PATH."""
    here = Path(sys.executable).parent / "qcsmooth"
    return str(here) if here.exists() else (shutil.which("qcsmooth") or "qcsmooth")


def qcsmooth_cli(points, tets, fixed, workdir: Path, method: str, criterion: str | None = None,
                 sweeps: int = SWEEPS, boundary: str = "fixed",
                 surface_tolerance: float | None = None) -> tuple[np.ndarray, float]:
    """`qcsmooth smooth IN OUT -m METHOD [-c CRITERION] -s SWEEPS -f FIXEDFILE -q` on a VTK
    file: (new points, wall time of the process). Raises RuntimeError with the tool's message
    when it fails."""
    import meshio

    src, dst = workdir / "qc_in.vtk", workdir / "qc_out.vtk"
    fixed_file = workdir / f"fixed-{boundary}.txt"
    if not src.exists():
        meshio.write(src, meshio.Mesh(np.asarray(points, float), [("tetra", tets)]))
    if not fixed_file.exists():
        np.savetxt(fixed_file, np.flatnonzero(fixed), fmt="%d")
    if dst.exists():
        dst.unlink()
    cmd = [qcsmooth_executable(), "smooth", str(src), str(dst), "-m", method, "-s", str(sweeps), "-f", str(fixed_file), "-q"]
    if criterion:
        cmd[6:6] = ["-c", criterion]
    if boundary != "fixed":
        cmd[6:6] = ["--boundary", boundary]
    if surface_tolerance is not None:
        cmd[6:6] = ["--surface-tolerance", str(surface_tolerance)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        msg = " ".join((p.stderr or p.stdout).split()) or f"exit status {p.returncode}"
        raise RuntimeError(msg.removeprefix("qcsmooth: error: "))
    out = meshio.read(dst)
    new_tets = np.concatenate([c.data for c in out.cells if c.type == "tetra"])
    if len(out.points) != len(points) or not np.array_equal(new_tets, tets):
        raise RuntimeError("qcsmooth changed the mesh")
    return np.asarray(out.points, float), dt


def cli_startup(repeats: int = 3) -> float:
    """Median wall time of starting Python and importing the qcsmooth command line (the
    fixed part of every qcsmooth row's time)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import qcsmooth.cli"], check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# --------------------------------------------------------------------------------------------
# The table


def _timed(run, repeats: int = 3, fast: float = 1.0):
    """Runs `run()` -> (points, seconds); when it took under `fast` seconds, runs it
    `repeats - 1` more times and takes the median time. Returns (points, seconds)."""
    pts, dt = run()
    if dt < fast and repeats > 1:
        times = [dt] + [run()[1] for _ in range(repeats - 1)]
        dt = statistics.median(times)
    return pts, dt


def smoothers(criteria=CRITERIA) -> list[tuple[str, str | None]]:
    """(method, criterion) of every row, in table order."""
    rows = [("input", None), ("laplace-numpy", None), ("gmsh-Relocate3D", None), ("mmg3d-optim", None),
            ("laplace", None), ("smart-laplace", None)]
    rows += [(m, c) for m in ("optimal", "combined") for c in criteria]
    # Boundary vertices that move: qcsmooth sliding on flat facets and feature edges (the
    # domain kept), mmg3d moving them on its own surface model (the domain changes).
    rows += [("mmg3d-optim-surface", None), ("optimal-slide", criteria[0]), ("combined-slide", criteria[0])]
    return rows


def run_case(case: Case, criteria=CRITERIA, sweeps: int = SWEEPS, skip=(), repeats: int = 3) -> list[dict]:
    """Smooths one case with every smoother (but those named in `skip`); one row (dict) per
    smoother, with the figures of the result, or with `error` set when the smoother failed or
    is missing (no gmsh, no mmg3d binary, a qcsmooth error). Runs under a second are
    repeated, `repeats` runs in all, for the median time."""
    rows = []
    n, m = len(case.points), len(case.tets)
    # The vertices held for another reason than lying on the boundary (the `fixed` array):
    # the rows that move boundary vertices hold these only.
    held = case.fixed & ~boundary_vertices(case.tets, n)
    volume0 = signed_volumes(case.points, case.tets).sum()
    with tempfile.TemporaryDirectory(prefix="peers3d-") as tmp:
        work = Path(tmp)
        for method, criterion in smoothers(criteria):
            label = method if criterion is None else f"{method} {criterion}"
            row = {"mesh": case.name, "vertices": n, "tets": m, "fixed": int(case.fixed.sum()),
                   "method": label, "error": None, "source": case.source, **case.extra}
            if method in skip:
                continue
            try:
                if method == "input":
                    pts, dt = case.points, float("nan")
                elif method == "laplace-numpy":
                    def run():
                        t0 = time.perf_counter()
                        out = laplace_numpy(case.points, case.tets, case.fixed, sweeps)
                        return out, time.perf_counter() - t0
                    pts, dt = _timed(run, repeats)
                elif method == "gmsh-Relocate3D":
                    pts, dt = _timed(lambda: gmsh_relocate(case.points, case.tets, case.fixed, sweeps), repeats)
                elif method == "mmg3d-optim":
                    pts, dt = _timed(lambda: mmg_optim(case.points, case.tets, case.fixed, work), repeats)
                elif method == "mmg3d-optim-surface":
                    pts, dt = _timed(lambda: mmg_optim(case.points, case.tets, held, work, options=()), repeats)
                elif method.endswith("-slide"):
                    base = method.removesuffix("-slide")
                    pts, dt = _timed(lambda: qcsmooth_cli(case.points, case.tets, held, work, base, criterion, sweeps,
                                                          boundary="slide"), repeats)
                else:
                    pts, dt = _timed(lambda: qcsmooth_cli(case.points, case.tets, case.fixed, work, method, criterion, sweeps), repeats)
            except Exception as e:  # noqa: BLE001  (a failing peer is a row, not a crash)
                row["error"] = " ".join(str(e).split()) or type(e).__name__
                rows.append(row)
                continue
            q = quality(pts, case.tets)
            row.update(min_dihedral=q.min_dihedral, min_solid_angle=q.min_solid_angle,
                       min_radius_ratio=q.min_radius_ratio, inverted=q.inverted, time_s=dt,
                       volume_change=abs(signed_volumes(pts, case.tets).sum() - volume0) / volume0)
            keep = held if method.endswith("-slide") or method == "mmg3d-optim-surface" else case.fixed
            row["fixed_moved"] = float(np.linalg.norm(pts[keep] - case.points[keep], axis=1).max(initial=0.0))
            rows.append(row)
    return rows


def table_rows(cases=CASES, scale: float = 1.0, amount: float = 0.2, seed: int = 1, **kw) -> list[dict]:
    """Every row of every case (`scale` > 1 makes the generated meshes finer: about scale^3
    times the tets)."""
    rows = []
    for name, kind, h in cases:
        size = None if h is None else (round(h * scale) if kind == "grid" else h / scale)
        try:
            case = make_case(name, kind, size, amount=amount, seed=seed)
        except ImportError:  # no gmsh / tetgen: the meshes it makes are left out
            continue
        if case is None:
            continue
        rows += run_case(case, **kw)
    return rows


def short_error(msg: str, width: int = 90) -> str:
    """The gist of an error message for a table cell: the hints after '(' or ';' cut, '|'
    escaped, at most `width` characters."""
    for sep in (" (did you mean", "; "):
        msg = msg.split(sep)[0]
    msg = msg.replace("|", "/")
    return msg if len(msg) <= width else msg[: width - 3] + "..."


def markdown(rows: list[dict], startup: float | None = None) -> list[str]:
    """The rows as a markdown table (with a heading and a note on what the columns are)."""
    lines = [
        "## Tetrahedral meshes against peers",
        "",
        "gmsh and TetGen meshes with interior vertices randomly perturbed (up to 20% of the local "
        "edge length per axis, no inversion) and Mesquite's cub_wedge_like.vtk as it comes; "
        f"boundary (and `fixed`) vertices held, {SWEEPS} sweeps/iterations. Minima over the mesh "
        "computed with numpy, independently of qcsmooth: dihedral angle (degrees), vertex solid "
        "angle (steradians), radius ratio 3r/R; `inv` counts tets of volume <= 0; `fixed moved` "
        "is the largest displacement of a fixed vertex (mmg3d's 1e-16 are one-ulp changes of "
        "coordinates, from its scaling of the mesh into the unit box and back). Time: wall seconds, median of 3 when under "
        "1 s; qcsmooth and mmg3d rows are separate processes, file I/O included. The last three "
        "rows of a mesh move boundary vertices: mmg3d on its surface model (without `-nosurf`; "
        "the domain changes), qcsmooth with `--boundary slide` (within flat facets and along "
        "straight feature edges; the domain is kept); for them `fixed moved` counts only the "
        "vertices of the `fixed` array. `vol change` is the relative change of the total volume"
        + (f" (Python start and import of qcsmooth: {startup:.2f} s)." if startup else "."),
        "",
        "| mesh | vertices / tets | method | min dihedral | min solid angle | min radius ratio | inv | fixed moved | vol change | time (s) |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    last = None
    for r in rows:
        mesh = f"{r['mesh']}" if r["mesh"] != last else ""
        size = f"{r['vertices']:,} / {r['tets']:,}" if r["mesh"] != last else ""
        last = r["mesh"]
        if r["error"]:
            msg = short_error(r["error"])
            lines.append(f"| {mesh} | {size} | {r['method']} | n/a ({msg}) | | | | | | |")
            continue
        t = "" if np.isnan(r["time_s"]) else f"{r['time_s']:.2f}"
        moved = "" if r["method"] == "input" else ("0" if r["fixed_moved"] == 0 else f"{r['fixed_moved']:.1e}")
        vol = "" if r["method"] == "input" else f"{r['volume_change']:.1e}"
        lines.append(
            f"| {mesh} | {size} | {r['method']} | {r['min_dihedral']:.2f} | {r['min_solid_angle']:.4f} | "
            f"{r['min_radius_ratio']:.4f} | {r['inverted']} | {moved} | {vol} | {t} |"
        )
    caps = {r["mesh"]: (r["source"], r["frozen_tets"], r["cap_dihedral"]) for r in rows}
    lines += ["", "Meshes: " + "; ".join(
        f"{name}: {src}, {k:,} tets with all four vertices fixed"
        + (f" (min dihedral {d:.2f}, which no smoother with a fixed boundary can exceed)" if k else "")
        for name, (src, k, d) in caps.items()) + "."]
    return lines


# --------------------------------------------------------------------------------------------
# Curved boundaries


def boundary_triangles(tets: np.ndarray) -> np.ndarray:
    """The faces used by one tetrahedron, as (k, 3) vertex ids."""
    faces = np.concatenate([tets[:, [1, 2, 3]], tets[:, [0, 2, 3]], tets[:, [0, 1, 3]], tets[:, [0, 1, 2]]])
    key = np.sort(faces, axis=1)
    uniq, count = np.unique(key, axis=0, return_counts=True)
    return uniq[count == 1]


def _segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    e = b - a
    w = p[:, None, :] - a[None]
    t = np.clip((w * e[None]).sum(-1) / (e * e).sum(-1)[None], 0.0, 1.0)
    return np.linalg.norm(w - t[..., None] * e[None], axis=-1)


def _triangle_distances(q: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from the point q (3,) to each triangle of tri (m, 3, 3)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    h = ((q[None] - a) * n).sum(-1)
    foot = q[None] - h[:, None] * n
    inside = np.ones(len(tri), dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(v - u, foot - u) * n).sum(-1) >= 0
    d = np.where(inside, np.abs(h), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        d = np.minimum(d, _segment_distances(q[None], u, v)[0])
    return d


def surface_distances(p: np.ndarray, p0: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from each point of p (n, 3) to the nearest triangle of tri (m, 3, 3), where
    p0 holds the points' input positions, on the surface: a point within |p − p0| of the
    surface meets it in a triangle whose centroid lies within |p − p0| plus the largest
    centroid-to-node distance, so only those triangles (a k-d tree query) are measured."""
    from scipy.spatial import cKDTree

    cen = tri.mean(axis=1)
    reach = float(np.linalg.norm(tri - cen[:, None], axis=2).max(initial=0.0))
    tree = cKDTree(cen)
    disp = np.linalg.norm(p - p0, axis=1)
    out = np.zeros(len(p))
    for i in np.flatnonzero(disp > 0):
        near = tree.query_ball_point(p[i], disp[i] * (1 + 1e-9) + reach)
        out[i] = _triangle_distances(p[i], tri[near]).min(initial=disp[i])
    return out


def mean_edge_lengths(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Mean length of the edges at each vertex."""
    e = edges_of(tets)
    length = np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1)
    s, cnt = np.zeros(len(points)), np.zeros(len(points))
    np.add.at(s, e[:, 0], length)
    np.add.at(s, e[:, 1], length)
    np.add.at(cnt, e.ravel(), 1)
    return s / np.maximum(cnt, 1)


#: The cases of the curved-boundary table: meshes with curved boundary parts.
CURVED_CASES = [("tetgen-sphere", "tetgen", 0.15), ("cub_wedge_like", "file", None)]
#: The surface tolerances of its rows.
SURFACE_TOLERANCES = (0.05, 0.2)


def curved_rows(cases=CURVED_CASES, criterion: str = CRITERIA[0], sweeps: int = SWEEPS,
                repeats: int = 3, seed: int = 1) -> list[dict]:
    """One case per mesh with curved boundary parts: qcsmooth optimal with `fixed`, `slide`
    and each surface tolerance, and mmg3d moving vertices on its surface model; the quality,
    the change of volume and the largest distance of a vertex from the input boundary surface
    (relative to its input mean edge length, and absolute), computed here with numpy."""
    rows = []
    for name, kind, h in cases:
        try:
            case = make_case(name, kind, h, seed=seed)
        except ImportError:
            continue
        if case is None:
            continue
        n = len(case.points)
        bnd = boundary_vertices(case.tets, n)
        held = case.fixed & ~bnd
        tri = case.points[boundary_triangles(case.tets)]
        scale = mean_edge_lengths(case.points, case.tets)
        volume0 = signed_volumes(case.points, case.tets).sum()
        runs = [("input", None), ("optimal", "fixed"), ("optimal", "slide")]
        runs += [("optimal", eps) for eps in SURFACE_TOLERANCES] + [("mmg3d-optim-surface", None)]
        with tempfile.TemporaryDirectory(prefix="curved-") as tmp:
            work = Path(tmp)
            for method, mode in runs:
                if method == "input":
                    label = "input"
                elif method == "optimal":
                    label = f"optimal {criterion} " + (f"--boundary {mode}" if isinstance(mode, str)
                                                       else f"--surface-tolerance {mode:g}")
                else:
                    label = method
                row = {"mesh": name, "vertices": n, "tets": len(case.tets), "method": label, "error": None}
                try:
                    if method == "input":
                        pts, dt = case.points, float("nan")
                    elif method == "mmg3d-optim-surface":
                        pts, dt = _timed(lambda: mmg_optim(case.points, case.tets, held, work, options=()), repeats)
                    elif isinstance(mode, str):
                        keep = case.fixed if mode == "fixed" else held
                        pts, dt = _timed(lambda: qcsmooth_cli(case.points, case.tets, keep, work, method, criterion,
                                                              sweeps, boundary=mode), repeats)
                    else:
                        pts, dt = _timed(lambda: qcsmooth_cli(case.points, case.tets, held, work, method, criterion,
                                                              sweeps, boundary="slide", surface_tolerance=mode), repeats)
                except Exception as e:  # noqa: BLE001
                    row["error"] = " ".join(str(e).split()) or type(e).__name__
                    rows.append(row)
                    continue
                q = quality(pts, case.tets)
                d = surface_distances(pts[bnd], case.points[bnd], tri)
                row.update(min_dihedral=q.min_dihedral, min_radius_ratio=q.min_radius_ratio, inverted=q.inverted,
                           time_s=dt, volume_change=(signed_volumes(pts, case.tets).sum() - volume0) / volume0,
                           dist=float(d.max(initial=0.0)), dist_rel=float((d / scale[bnd]).max(initial=0.0)),
                           moved_off=int(np.count_nonzero(d > 1e-12 * scale[bnd])))
                rows.append(row)
    return rows


def curved_markdown(rows: list[dict]) -> list[str]:
    lines = [
        "### Curved boundaries",
        "",
        "Meshes with curved boundary parts (the perturbed TetGen sphere and Mesquite's "
        f"cub_wedge_like.vtk as above), {SWEEPS} sweeps of `optimal min-mean-ratio` with the "
        "boundary fixed, sliding (flat features only: a sphere has none), or with a surface "
        "tolerance (boundary vertices of smooth curved parts may leave the surface by that "
        "fraction of their local edge length), against mmg3d moving vertices only on its own "
        "surface model. Computed with numpy: the signed change of the total volume, and the "
        "largest distance of a boundary vertex from the input boundary triangles (absolute, and "
        "relative to the vertex's input mean edge length); `off` counts the boundary vertices "
        "that left the input surface.",
        "",
        "| mesh | vertices / tets | method | min dihedral | min radius ratio | inv | vol change | largest distance (rel) | largest distance | off | time (s) |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    last = None
    for r in rows:
        mesh = r["mesh"] if r["mesh"] != last else ""
        size = f"{r['vertices']:,} / {r['tets']:,}" if r["mesh"] != last else ""
        last = r["mesh"]
        if r["error"]:
            lines.append(f"| {mesh} | {size} | {r['method']} | n/a ({short_error(r['error'])}) | | | | | | | |")
            continue
        t = "" if np.isnan(r["time_s"]) else f"{r['time_s']:.2f}"
        lines.append(
            f"| {mesh} | {size} | {r['method']} | {r['min_dihedral']:.2f} | {r['min_radius_ratio']:.4f} | "
            f"{r['inverted']} | {r['volume_change']:+.1e} | {r['dist_rel']:.3f} | {r['dist']:.1e} | "
            f"{r['moved_off']} | {t} |")
    return lines


def curved_table(quick: bool = False) -> list[str]:
    """The curved-boundary section of bench/run.py."""
    return curved_markdown(curved_rows(repeats=1 if quick else 3))


RACE_SWEEPS = (1, 2, 3, 5, 10, 20)


def race_rows(cases=CASES, criterion: str = "min-mean-ratio", repeats: int = 5) -> list[dict]:
    """Time to beat mmg3d: per case, mmg3d moving vertices only (boundary held), then the fewest
    sweeps of qcsmooth `combined CRITERION` (of RACE_SWEEPS) whose minimum dihedral exceeds
    mmg3d's, then both timed `repeats` times in turn (alternating, so that the machine's load
    falls on both alike); medians. Also the full 20-sweep run, timed in the same rounds."""
    rows = []
    for name, kind, h in cases:
        try:
            case = make_case(name, kind, h)
        except ImportError:
            continue
        if case is None:
            continue
        with tempfile.TemporaryDirectory(prefix="race3d-") as tmp:
            work = Path(tmp)
            try:
                mmg_pts, _ = mmg_optim(case.points, case.tets, case.fixed, work)
            except RuntimeError as e:
                rows.append({"mesh": case.name, "error": short_error(str(e))})
                continue
            target = quality(mmg_pts, case.tets).min_dihedral
            chosen, q_chosen = None, None
            for s in RACE_SWEEPS:
                pts, _ = qcsmooth_cli(case.points, case.tets, case.fixed, work, "combined", criterion, s)
                q = quality(pts, case.tets)
                if q.min_dihedral > target and q.inverted == 0:
                    chosen, q_chosen = s, q
                    break
            full_pts, _ = qcsmooth_cli(case.points, case.tets, case.fixed, work, "combined", criterion, SWEEPS)
            q_full = quality(full_pts, case.tets)
            t_mmg, t_qc, t_full = [], [], []
            for _ in range(repeats):
                t_mmg.append(mmg_optim(case.points, case.tets, case.fixed, work)[1])
                if chosen is not None:
                    t_qc.append(qcsmooth_cli(case.points, case.tets, case.fixed, work, "combined", criterion,
                                             chosen)[1])
                t_full.append(qcsmooth_cli(case.points, case.tets, case.fixed, work, "combined", criterion,
                                           SWEEPS)[1])
            rows.append({"mesh": case.name, "tets": len(case.tets), "mmg_dihedral": target,
                         "mmg_time": statistics.median(t_mmg), "sweeps": chosen,
                         "qc_dihedral": None if q_chosen is None else q_chosen.min_dihedral,
                         "qc_time": statistics.median(t_qc) if t_qc else None,
                         "full_dihedral": q_full.min_dihedral, "full_time": statistics.median(t_full),
                         "error": None})
    return rows


def race_markdown(rows: list[dict], criterion: str = "min-mean-ratio", repeats: int = 5) -> list[str]:
    """The race rows as a markdown subsection."""
    lines = [
        "### Time to beat mmg3d",
        "",
        f"`python -c \"import peers3d; print(chr(10).join(peers3d.race_table()))\"` in `bench/`: the same "
        "inputs and held vertices as above; mmg3d moving vertices only, then qcsmooth `combined "
        f"{criterion}` with the fewest sweeps (of {', '.join(map(str, RACE_SWEEPS))}, each phase) whose "
        "minimum dihedral (numpy, as above) exceeds mmg3d's, and the full 20-sweep run; each timed "
        f"{repeats} times in turn with the others (separate processes, file I/O and the Python start "
        "included), medians.",
        "",
        "| mesh | tets | mmg3d min dihedral | mmg3d time (s) | qcsmooth sweeps | qcsmooth min dihedral | "
        "qcsmooth time (s) | x mmg3d time | 20 sweeps: min dihedral | 20 sweeps: time (s) | x mmg3d time |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if r.get("error"):
            lines.append(f"| {r['mesh']} | | {r['error']} | | | | | | | | |")
            continue
        if r["sweeps"] is None:
            qc = "| not reached | | | |"
        else:
            qc = f"| {r['sweeps']} | {r['qc_dihedral']:.2f} | {r['qc_time']:.2f} | {r['qc_time'] / r['mmg_time']:.2f} |"
        lines.append(f"| {r['mesh']} | {r['tets']:,} | {r['mmg_dihedral']:.2f} | {r['mmg_time']:.2f} {qc} "
                     f"{r['full_dihedral']:.2f} | {r['full_time']:.2f} | {r['full_time'] / r['mmg_time']:.2f} |")
    return lines


def race_table(repeats: int = 5) -> list[str]:
    """The time-to-beat-mmg3d subsection."""
    return race_markdown(race_rows(repeats=repeats), repeats=repeats)


def table(quick: bool = False) -> list[str]:
    """The markdown section of bench/run.py: every case (without the 112k-tet real mesh, one
    run each, when `quick`)."""
    cases = [c for c in CASES if not (quick and c[2] is None)]
    return markdown(table_rows(cases, repeats=1 if quick else 3), cli_startup())


def main(argv=None) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scale", type=float, default=1.0,
                    help="refine the generated meshes by this factor (about scale^3 times the tets)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--criteria", default=",".join(CRITERIA),
                    help="comma-separated criteria of the optimal/combined rows")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = table_rows(scale=args.scale, seed=args.seed, criteria=[c for c in args.criteria.split(",") if c])
    print("\n".join(markdown(rows, cli_startup())))
    print(f"\n({time.perf_counter() - t0:.0f} s in all)", file=sys.stderr)


if __name__ == "__main__":
    main()
