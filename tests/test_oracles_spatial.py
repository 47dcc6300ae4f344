"""Oracles for optimal placement of one vertex of a tetrahedral mesh with every 3D criterion.

The 3D counterpart of test_oracles_planar.py. The badness of every criterion is
re-implemented here from its definition (numpy, no code shared with the core), for the
tetrahedron (x, a, b, c) with x the free vertex and (a, b, c) its fixed face:

- shape criteria equal 1 on the regular tetrahedron: min-external-dihedral
  2 sqrt2 cot(dihedral) and max-external-dihedral 2 - 2 sqrt2 cot(dihedral) (the dihedrals
  at the three edges of the fixed face), min-solid-angle (sqrt2/5) cot(Omega/2) (every
  vertex; Van Oosterom-Strackee), min-interior-solid-angle (the same at x), min-mean-ratio
  sum(l^2) / (12 (3V)^(2/3)), min-volume-length (l_rms^3 / V) / (6 sqrt2);
- size criteria equal 1 on the regular tetrahedron of side h_c, the cell's reference length
  (mean over its vertices of their mean incident edge length over the whole mesh, frozen at
  the input): V_h / V, V / V_h, max over the vertices of H_h / altitude, the altitude from x
  over H_h, the longest edge over h_c, the largest face over A_h, the sum of the edges over
  6 h_c, the sum of the faces over 4 A_h, the radius of the smallest containing sphere over
  R_h.

The star's objective is the max over its tetrahedra (inf where one is not positively
oriented); the feasible set is the kernel shrunk by delta_i = min(1e-3 h0, clearance_i) per
fixed face (h0 the free vertex's mean edge length, clearance_i its current distance to the
face's plane). The "external" criteria are programs over x's pieces only, while the mesh-level
t / t_before judge every vertex or edge of each cell, so the oracles compare with t_opt, and
with t / t_before only for the other criteria.

Oracles:
1. t_opt is never worse than dense sampling of the shrunk kernel refined by scipy's
   Nelder-Mead, and x_opt is a feasible point where the oracle's objective is t_opt;
2. for the criteria whose regions are halfspaces, balls and second-order cones, t_opt agrees
   within 1e-7 (relative) with bisection on t over the convex feasibility problem
   min s s.t. (N_i(x) - t D_i(x)) / scale_i <= s (all pieces), x in the shrunk kernel,
   solved by cvxpy with Clarabel;
3. the LP-type driver agrees with the primal descent method and with the reference solver;
4. every criterion's per-tetrahedron badness is quasi-convex in x over the halfspace where
   the tetrahedron is valid (the definitions themselves, i.e. the paper's claims).

Oracles 1-3 run on the same stars (star_case(crit, k), one seed per star). FOUND lists stars
of longer runs of that generator on which the core fails an oracle; those cases are
xfail(strict=True) with the values found, so that a fix shows up as an unexpected pass.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

_core = pytest.importorskip("qcsmooth._core")
if not hasattr(_core, "Mesh") or not hasattr(_core.Mesh, "place_vertex"):
    pytest.skip("the bindings do not expose Mesh.place_vertex", allow_module_level=True)

SQ2 = np.sqrt(2.0)
SQ3 = np.sqrt(3.0)
SQ6 = np.sqrt(6.0)
VOL_REG = 1.0 / (6.0 * SQ2)  # regular tetrahedron of side 1
AREA_REG = SQ3 / 4.0
ALT_REG = np.sqrt(2.0 / 3.0)
CIRC_REG = SQ6 / 4.0
COT_DIHEDRAL_REG = 1.0 / (2.0 * SQ2)
TAN_HALF_SOLID_REG = SQ2 / 5.0
MARGIN = 1e-3

CRITERIA = [
    "min-volume",
    "max-volume",
    "min-altitude",
    "max-external-altitude",
    "max-edge",
    "max-face-area",
    "max-total-edge-length",
    "max-total-face-area",
    "max-containing-radius",
    "min-external-dihedral",
    "max-external-dihedral",
    "min-solid-angle",
    "min-interior-solid-angle",
    "min-mean-ratio",
    "min-volume-length",
]

#: Programs over the free vertex's pieces only; the mesh-level t judges every vertex / edge.
EXTERNAL = {"max-external-altitude", "min-external-dihedral", "max-external-dihedral", "min-interior-solid-angle"}

EDGES = list(itertools.combinations(range(4), 2))
#: Face opposite vertex i, as the indices of its three vertices.
FACES = [tuple(j for j in range(4) if j != i) for i in range(4)]
#: The edges of the fixed face (vertices 1, 2, 3) with the third fixed vertex: (p, q, r).
FIXED_EDGES = [(1, 2, 3), (2, 3, 1), (3, 1, 2)]


def close(a, b, rel):
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


# ----------------------------------------------------------------------------- definitions


def _dot(u, v):
    return (u * v).sum(axis=-1)


def _norm(u):
    return np.sqrt(_dot(u, u))


def _cross(u, v):
    """np.cross for (..., 3) arrays, without its per-call overhead."""
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0], axis=-1)


def smallest_sphere_radius(P):
    """(...,) radius of the smallest sphere containing the 4 points P (..., 4, 3): the
    smallest of the balls with 2, 3 or 4 of them on the boundary (centre in their affine
    hull) that contain all four."""
    best = np.full(P.shape[:-2], np.inf)
    cands = []
    for i, j in EDGES:
        cands.append((0.5 * (P[..., i, :] + P[..., j, :]), 0.5 * _norm(P[..., j, :] - P[..., i, :])))
    for i, j, k in itertools.combinations(range(4), 3):
        u, v = P[..., j, :] - P[..., i, :], P[..., k, :] - P[..., i, :]
        w = _cross(u, v)
        with np.errstate(divide="ignore", invalid="ignore"):
            off = _cross(_dot(u, u)[..., None] * v - _dot(v, v)[..., None] * u, w) / (2 * _dot(w, w))[..., None]
        cands.append((P[..., i, :] + off, _norm(off)))
    d1, d2, d3 = (P[..., j, :] - P[..., 0, :] for j in (1, 2, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        off = (
            _dot(d1, d1)[..., None] * _cross(d2, d3)
            + _dot(d2, d2)[..., None] * _cross(d3, d1)
            + _dot(d3, d3)[..., None] * _cross(d1, d2)
        ) / (2 * _dot(d1, _cross(d2, d3)))[..., None]
    cands.append((P[..., 0, :] + off, _norm(off)))
    for centre, r in cands:
        far = _norm(P - centre[..., None, :]).max(axis=-1)
        with np.errstate(invalid="ignore"):
            ok = far <= r * (1 + 1e-12)
        best = np.where(ok & (r < best), r, best)
    return best


def tet_badness(crit, X, a, b, c, h):
    """(N, K) badness of the tetrahedra (x, a_k, b_k, c_k) (reference lengths h_k) for each
    row x of X, straight from the definitions; inf where the tetrahedron is not positively
    oriented (orient3d(x, a, b, c) > 0)."""
    X = np.asarray(X, dtype=np.float64)
    N, K = len(X), len(a)
    P = np.empty((N, K, 4, 3))
    P[:, :, 0, :] = X[:, None, :]
    P[:, :, 1, :], P[:, :, 2, :], P[:, :, 3, :] = a[None], b[None], c[None]
    V6 = _dot(P[..., 1, :] - P[..., 0, :], _cross(P[..., 2, :] - P[..., 0, :], P[..., 3, :] - P[..., 0, :]))
    V = V6 / 6.0
    valid = V6 > 0

    def length(i, j):
        return _norm(P[..., j, :] - P[..., i, :])

    def area(i):  # face opposite vertex i
        p, q, r = FACES[i]
        return 0.5 * _norm(_cross(P[..., q, :] - P[..., p, :], P[..., r, :] - P[..., p, :]))

    def cot_dihedral(p, q, r):  # at the edge pq, between the faces pqr and pqx
        e = P[..., q, :] - P[..., p, :]
        num = _dot(_cross(e, P[..., r, :] - P[..., p, :]), _cross(e, P[..., 0, :] - P[..., p, :]))
        return num / (_norm(e) * V6)

    def cot_half_solid(i):  # at vertex i
        u, v, w = (P[..., j, :] - P[..., i, :] for j in FACES[i])
        lu, lv, lw = _norm(u), _norm(v), _norm(w)
        den = lu * lv * lw + _dot(u, v) * lw + _dot(u, w) * lv + _dot(v, w) * lu
        return den / V6

    hh = h[None, :]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if crit == "min-volume":
            f = VOL_REG * hh**3 / V
        elif crit == "max-volume":
            f = V / (VOL_REG * hh**3)
        elif crit == "min-altitude":
            f = np.max([ALT_REG * hh * area(i) / (3 * V) for i in range(4)], axis=0)
        elif crit == "max-external-altitude":
            f = (3 * V / area(0)) / (ALT_REG * hh)
        elif crit == "max-edge":
            f = np.max([length(i, j) for i, j in EDGES], axis=0) / hh
        elif crit == "max-face-area":
            f = np.max([area(i) for i in range(4)], axis=0) / (AREA_REG * hh**2)
        elif crit == "max-total-edge-length":
            f = np.sum([length(i, j) for i, j in EDGES], axis=0) / (6 * hh)
        elif crit == "max-total-face-area":
            f = np.sum([area(i) for i in range(4)], axis=0) / (4 * AREA_REG * hh**2)
        elif crit == "max-containing-radius":
            f = smallest_sphere_radius(P) / (CIRC_REG * hh)
        elif crit == "min-external-dihedral":
            f = np.max([cot_dihedral(*e) for e in FIXED_EDGES], axis=0) / COT_DIHEDRAL_REG
        elif crit == "max-external-dihedral":
            f = np.max([2 - cot_dihedral(*e) / COT_DIHEDRAL_REG for e in FIXED_EDGES], axis=0)
        elif crit == "min-solid-angle":
            f = TAN_HALF_SOLID_REG * np.max([cot_half_solid(i) for i in range(4)], axis=0)
        elif crit == "min-interior-solid-angle":
            f = TAN_HALF_SOLID_REG * cot_half_solid(0)
        elif crit == "min-mean-ratio":
            sq = np.sum([length(i, j) ** 2 for i, j in EDGES], axis=0)
            f = sq / (12 * np.cbrt(3 * V) ** 2)
        elif crit == "min-volume-length":
            sq = np.sum([length(i, j) ** 2 for i, j in EDGES], axis=0)
            f = np.sqrt(sq / 6) ** 3 / V / (6 * SQ2)
        else:
            raise ValueError(crit)
    return np.where(valid, f, np.inf)


# ----------------------------------------------------------------------------- stars


KINDS = ("sphere", "thin", "offset")


def random_star(rng: np.random.Generator, kind: str | None = None):
    """(points, tets) of a star-shaped polyhedron around a free vertex 0: the link is the
    boundary of the convex hull of points on a perturbed sphere, oriented outwards, and x is
    joined to each of its triangles. Kinds:

    - "sphere": 8 to 40 points, radii 0.5 to 1.5, x near the origin;
    - "thin": the same with one link vertex pushed far inwards (a reflex vertex: a thin,
      nearly degenerate kernel);
    - "offset": 24 to 40 evenly spread points, radii 0.85 to 1.15, x displaced by 0.2 to
      0.45 (its own edges and faces, not the link's, make the star's worst).

    Only stars whose every tetrahedron is valid (x strictly inside every fixed face)."""
    from scipy.spatial import ConvexHull

    if kind is None:
        kind = KINDS[int(rng.integers(len(KINDS)))]
    while True:
        if kind == "offset":  # evenly spread: a jittered Fibonacci sphere
            k = int(rng.integers(24, 41))
            z = (np.arange(k) + 0.5) / k * 2 - 1
            phi = np.arange(k) * np.pi * (3 - np.sqrt(5.0)) + rng.uniform(0, 2 * np.pi)
            d = np.column_stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z])
            d += rng.normal(0, 0.05, d.shape)
        else:
            k = int(rng.integers(8, 41))
            d = rng.normal(size=(k, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        P = d * (rng.uniform(0.85, 1.15, (k, 1)) if kind == "offset" else rng.uniform(0.5, 1.5, (k, 1)))
        hull = ConvexHull(P)
        used = np.unique(hull.simplices)
        remap = np.full(k, -1)
        remap[used] = np.arange(len(used))
        tris = remap[hull.simplices]
        P = P[used]
        a, b, c = P[tris[:, 0]], P[tris[:, 1]], P[tris[:, 2]]
        inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0
        tris[inward] = tris[inward][:, [0, 2, 1]]
        if kind == "thin":
            j = int(rng.integers(len(P)))
            P[j] *= rng.uniform(0.05, 0.45)
        if kind == "offset":
            u = rng.normal(size=3)
            x0 = u / np.linalg.norm(u) * rng.uniform(0.2, 0.45)
        else:
            x0 = rng.uniform(-0.15, 0.15, 3)
        pts = np.vstack([x0, P])
        tets = np.column_stack([np.zeros(len(tris), dtype=np.int64), tris + 1]).astype(np.int64)
        A, B, C = pts[tets[:, 1]], pts[tets[:, 2]], pts[tets[:, 3]]
        V6 = np.einsum("ij,ij->i", A - x0, np.cross(B - x0, C - x0))
        nrm = np.linalg.norm(np.cross(B - A, C - A), axis=1)
        if np.all(V6 / nrm > 1e-6):
            return pts, tets


class Star:
    """The star of vertex 0: fixed faces (a_k, b_k, c_k), reference lengths h_k, shrunk kernel."""

    def __init__(self, pts, tets):
        self.pts, self.tets = pts, tets
        n = len(pts)
        nbrs = [set() for _ in range(n)]
        for t in tets:
            for u, v in EDGES:
                nbrs[t[u]].add(int(t[v]))
                nbrs[t[v]].add(int(t[u]))
        hv = np.array([np.mean([np.linalg.norm(pts[v] - pts[u]) for u in nbrs[v]]) for v in range(n)])
        self.hc = hv[tets].mean(axis=1)
        self.a, self.b, self.c = pts[tets[:, 1]], pts[tets[:, 2]], pts[tets[:, 3]]
        nrm = -np.cross(self.b - self.a, self.c - self.a)  # points to the side of x
        self.area = 0.5 * np.linalg.norm(nrm, axis=1)
        self.n = nrm / (2 * self.area)[:, None]
        self.h0 = hv[0]
        clearance = np.einsum("ij,ij->i", self.n, pts[0] - self.a)
        self.delta = np.minimum(MARGIN * self.h0, clearance)
        self.radius = np.linalg.norm(pts[1:] - pts[0], axis=1).max()

    def slack(self, X):
        """(N,) smallest signed distance to the shrunk kernel's planes (>= 0 inside)."""
        X = np.atleast_2d(X)
        s = np.einsum("kj,nkj->nk", self.n, X[:, None, :] - self.a[None]) - self.delta
        return s.min(axis=1)

    def badness(self, crit, X, chunk=512):
        """(N,) star objective: max over cells of the criterion's badness (inf if invalid)."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        out = [
            tet_badness(crit, X[i : i + chunk], self.a, self.b, self.c, self.hc).max(axis=1)
            for i in range(0, len(X), chunk)
        ]
        return np.concatenate(out)

    def value(self, crit, x):
        return float(self.badness(crit, np.asarray(x)[None])[0])


def place(pts, tets, crit, solver="lp-type", seed=7):
    m = _core.Mesh(pts, [("tetra", tets)])
    return m.place_vertex(0, [(crit, 1.0)], solver, seed)


def test_regular_tetrahedron_scores_one():
    """Self-check of the definitions: every criterion is 1 on the regular tetrahedron of side h."""
    h = 0.7
    R = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=np.float64) * h / np.sqrt(8)
    x, a, b, c = R[0], R[1], R[2], R[3]
    if np.dot(a - x, np.cross(b - x, c - x)) < 0:
        b, c = c, b
    for crit in CRITERIA:
        f = tet_badness(crit, x[None], a[None], b[None], c[None], np.array([h]))[0, 0]
        assert abs(f - 1.0) <= 1e-12, (crit, f)


# ----------------------------------------------------------------------------- cases


def star_case(crit: str, k: int):
    """(points, tets, rng) of star k for a criterion: its own seed, kinds in turn."""
    pytest.importorskip("scipy")
    rng = np.random.default_rng([5000 + CRITERIA.index(crit), k])
    pts, tets = random_star(rng, KINDS[k % len(KINDS)])
    return pts, tets, rng


#: Stars found by longer runs of the same generator (star_case(crit, k), k >= N_SAMPLED) on
#: which the oracles fail; each maps to its reason, and the tests it fails are xfail(strict).
_APPROX = "lp-type and reference answer moved-approximate (uncertified) with a t_opt above the optimum"
FOUND: dict[tuple[str, int], dict[str, str]] = {
    # Stars on which the LP-type drivers alone end uncertified (a basis computation fails);
    # the placement then falls back to the reference driver and the primal descent, and keeps
    # the first certified answer (these cases check that fallback).
    ("min-altitude", 94): {},
    ("min-altitude", 460): {},
    ("min-altitude", 450): {},
    ("max-total-face-area", 963): {},
    ("max-total-face-area", 235): {},
    ("max-total-face-area", 85): {},
    ("max-containing-radius", 119): {},
    ("max-external-dihedral", 1180): {},
    ("min-interior-solid-angle", 1021): {},
    ("min-interior-solid-angle", 261): {},
    # No solver certifies this one: the answer (descent, on the margin) is 6e-9 above the
    # best sample.
    ("max-total-face-area", 49): {
        "sampling": "uncertified (moved-approximate): 0.9049023126475324 vs sampled 0.9049023063552425",
    },
}


def cases(test: str, n: int, criteria=CRITERIA):
    """pytest params (crit, k): stars 0..n-1 of each criterion, then its FOUND stars."""
    out = []
    for crit in criteria:
        ks = list(range(n)) + sorted(k for c, k in FOUND if c == crit and k >= n)
        for k in ks:
            reason = FOUND.get((crit, k), {}).get(test)
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            out.append(pytest.param(crit, k, marks=marks, id=f"{crit}-{k}"))
    return out


# ----------------------------------------------------------------------------- oracle 1


def sampling_oracle(star: Star, crit: str, rng: np.random.Generator):
    """Best value of dense sampling of the shrunk kernel (rejection in the ball of the link's
    radius about the current position, plus clouds about it), refined by Nelder-Mead."""
    from scipy.optimize import minimize

    x0 = star.pts[0]
    d = rng.normal(size=(2500, 3))
    d *= (star.radius * rng.random(2500) ** (1 / 3) / np.linalg.norm(d, axis=1))[:, None]
    X = np.vstack(
        [
            x0 + d,
            x0 + rng.normal(0, 0.2 * star.h0, (800, 3)),
            x0 + rng.normal(0, 0.02 * star.h0, (300, 3)),
        ]
    )
    X = X[star.slack(X) >= 0]
    X = np.vstack([X, x0])
    f = star.badness(crit, X)
    best = float(f.min())

    def obj(x):
        if star.slack(x)[0] < 0:
            return np.inf
        return star.value(crit, x)

    for i in np.argsort(f)[:2]:
        step = max(1e-3 * star.h0, min(0.05 * star.h0, float(star.slack(X[i])[0])))
        simplex = X[i] + np.vstack([np.zeros(3), step * np.eye(3)])
        r = minimize(
            obj,
            X[i],
            method="Nelder-Mead",
            options={"xatol": 1e-11, "fatol": 1e-13, "maxiter": 1000, "initial_simplex": simplex},
        )
        if np.isfinite(r.fun):
            best = min(best, float(r.fun))
    return best


N_SAMPLED = 12


@pytest.mark.parametrize("crit,k", cases("sampling", N_SAMPLED))
def test_optimum_beats_sampling(crit, k):
    pts, tets, rng = star_case(crit, k)
    star = Star(pts, tets)
    p = place(pts, tets, crit)
    where = (crit, k, p["status"])
    t_opt, x_opt = p["t_opt"], np.asarray(p["x_opt"])
    # x_opt is feasible and the oracle's objective there is the program's optimum.
    assert star.slack(x_opt)[0] >= -1e-9 * star.h0, where
    f_opt = star.value(crit, x_opt)
    assert close(f_opt, t_opt, 1e-7), (where, f_opt, t_opt)
    if p["status"] in ("moved", "optimal"):
        assert p["verified"], where
    x = np.asarray(p["x"])
    assert star.slack(x)[0] >= -1e-12 * star.h0, where
    if crit not in EXTERNAL:
        # The mesh-level worst before and after is the oracle's objective.
        f0, fx = star.value(crit, pts[0]), star.value(crit, x)
        assert close(f0, p["t_before"], 1e-9), (where, f0, p["t_before"])
        assert close(fx, p["t"], 1e-9), (where, fx, p["t"])
    best = sampling_oracle(star, crit, rng)
    assert t_opt <= best + 1e-9 * max(1.0, abs(best)), (where, t_opt, best)


# ----------------------------------------------------------------------------- oracle 2

CVX_CRITERIA = [
    "max-edge",
    "min-volume",
    "max-volume",
    "min-altitude",
    "max-external-altitude",
    "min-external-dihedral",
    "max-external-dihedral",
]


def _skew(u):
    """The matrix of v -> u x v."""
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def feasibility_problem(star: Star, crit: str):
    """cvxpy problem (DPP in t): min s s.t. every piece's (N - t D) / scale <= s, x in the
    shrunk kernel. D is 6V(x) (affine) or a constant, N affine, a norm or a constant."""
    import cvxpy as cp

    x = cp.Variable(3)
    s = cp.Variable()
    t = cp.Parameter()
    cons = []
    for a, b, c, h in zip(star.a, star.b, star.c, star.hc):
        # 6V(x) = (a - x) . ((b - a) x (c - a)), positive inside.
        w = np.cross(b - a, c - a)
        V6 = w @ a - w @ x
        Vh = VOL_REG * h**3
        if crit == "min-volume":
            cons += [6 * Vh - t * V6 <= s * 6 * Vh]
        elif crit == "max-volume":
            cons += [V6 - t * 6 * Vh <= s * 6 * Vh]
        elif crit == "max-edge":
            cons += [cp.norm(x - p) - t * h <= s * h for p in (a, b, c)]
            cons += [np.linalg.norm(q - p) - t * h <= s * h for p, q in ((a, b), (b, c), (c, a))]
        elif crit == "min-altitude":
            # H_h area_i <= t 3V: the face opposite x is fixed, the others are norms in x.
            Hh, sc = ALT_REG * h, h**3
            cons += [Hh * 0.5 * np.linalg.norm(w) - t * V6 / 2 <= s * sc]
            for p, q in ((b, c), (c, a), (a, b)):
                cons += [Hh * 0.5 * cp.norm(_skew(q - p) @ (x - p)) - t * V6 / 2 <= s * sc]
        elif crit == "max-external-altitude":
            Hh = ALT_REG * h
            cons += [V6 / np.linalg.norm(w) - t * Hh <= s * Hh]
        elif crit in ("min-external-dihedral", "max-external-dihedral"):
            P = {1: a, 2: b, 3: c}
            for i, j, k in FIXED_EDGES:
                p, q, r = P[i], P[j], P[k]
                e = q - p
                le = np.linalg.norm(e)
                g = np.cross(np.cross(e, r - p), e)  # (e x (r-p)) . (e x (x-p)) = g . (x - p)
                num = g @ x - g @ p
                sc = le * le * h * h
                if crit == "min-external-dihedral":
                    cons += [num / COT_DIHEDRAL_REG - t * le * V6 <= s * sc]
                else:
                    cons += [2 * le * V6 - num / COT_DIHEDRAL_REG - t * le * V6 <= s * sc]
        else:
            raise ValueError(crit)
    for a, nrm, d in zip(star.a, star.n, star.delta):
        cons.append(nrm @ x - nrm @ a >= d)
    prob = cp.Problem(cp.Minimize(s), cons)
    assert prob.is_dpp()
    return prob, t, s


def feasible(prob, t_par, s_var, t):
    import cvxpy as cp

    t_par.value = t
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, max_iter=200)
    assert s_var.value is not None, prob.status
    return s_var.value <= 0.0


def bisect(prob, t_par, s_var, lo, hi, rel):
    while hi - lo > rel * max(1.0, abs(hi)):
        mid = 0.5 * (lo + hi)
        if feasible(prob, t_par, s_var, mid):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


N_CVX = 6


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@pytest.mark.parametrize("crit,k", cases("cvx", N_CVX, CVX_CRITERIA))
def test_optimum_matches_convex_bisection(crit, k):
    cp = pytest.importorskip("cvxpy")
    if "CLARABEL" not in cp.installed_solvers():
        pytest.skip("cvxpy without Clarabel")
    pts, tets, _ = star_case(crit, k)
    star = Star(pts, tets)
    p = place(pts, tets, crit)
    t_star = p["t_opt"]
    prob, t_par, s_var = feasibility_problem(star, crit)
    # Bracket around t* (checked by the oracle itself, widened if needed), then bisect.
    w = 1e-5 * max(1.0, abs(t_star))
    lo, hi = t_star - w, t_star + w
    while feasible(prob, t_par, s_var, lo):
        lo -= 10 * (hi - lo)
    while not feasible(prob, t_par, s_var, hi):
        hi += 10 * (hi - lo)
    t_cvx = bisect(prob, t_par, s_var, lo, hi, 1e-10)
    assert close(t_star, t_cvx, 1e-7), ((crit, k, p["status"]), t_star, t_cvx)


# ----------------------------------------------------------------------------- oracle 3


N_SOLVERS = 10


@pytest.mark.parametrize("crit,k", cases("solvers", N_SOLVERS))
def test_lp_type_and_descent_agree(crit, k):
    """The same stars as oracle 1: the LP-type driver agrees with the reference solver (the
    same program, solved without the driver's shortcuts) and with the primal descent method."""
    pts, tets, _ = star_case(crit, k)
    lp = place(pts, tets, crit, solver="lp-type")
    ref = place(pts, tets, crit, solver="reference")
    de = place(pts, tets, crit, solver="descent")
    t_lp, t_ref, t_de = lp["t_opt"], ref["t_opt"], de["t_opt"]
    where = (crit, k, lp["status"], ref["status"], de["status"])
    # The production solve (LP-type, falling back to the reference driver and the descent when
    # it cannot certify) is never worse than either alone, and equal to each that certifies.
    assert t_lp <= t_ref + 1e-9 * max(1.0, abs(t_ref)), (where, t_lp, t_ref)
    assert t_lp <= t_de + 1e-9 * max(1.0, abs(t_de)), (where, t_lp, t_de)
    if not ref["approximate"]:
        assert close(t_lp, t_ref, 1e-9), (where, t_lp, t_ref)
    if not de["approximate"] and de["status"] in ("moved", "optimal"):
        assert close(t_lp, t_de, 1e-6), (where, t_lp, t_de)
    assert not lp["approximate"] or ref["approximate"], where


# ----------------------------------------------------------------------------- oracle 4


@pytest.mark.parametrize("crit", CRITERIA)
def test_level_functions_are_quasi_convex(crit):
    """Along random segments of the halfspace where (x, a, b, c) is valid, the badness never
    exceeds the larger of its values at the ends."""
    rng = np.random.default_rng(8000 + CRITERIA.index(crit))
    lam = np.linspace(0.0, 1.0, 129)
    for _ in range(40):
        F = rng.normal(size=(3, 3))
        a, b, c = F
        w = np.cross(b - a, c - a)
        if np.linalg.norm(w) < 0.2:
            continue
        n = -w / np.linalg.norm(w)  # x's side
        h = np.array([rng.uniform(0.5, 2.0)])
        centre = F.mean(axis=0)
        # End points in the valid halfspace, from very close to the plane to far away.
        E = centre + rng.normal(size=(400, 3)) * rng.choice([0.1, 1.0, 3.0], (400, 1))
        dist = (E - a) @ n
        E = E[dist > 1e-3]
        m = len(E) // 2
        X1, X2 = E[:m], E[m : 2 * m]
        S = X1[:, None, :] * (1 - lam)[None, :, None] + X2[:, None, :] * lam[None, :, None]
        f = tet_badness(crit, S.reshape(-1, 3), a[None], b[None], c[None], h)[:, 0].reshape(m, len(lam))
        assert np.all(np.isfinite(f))
        ends = np.maximum(f[:, 0], f[:, -1])
        excess = f.max(axis=1) - ends
        worst = int(np.argmax(excess / np.maximum(1.0, np.abs(ends))))
        assert excess[worst] <= 1e-9 * max(1.0, abs(ends[worst])), (crit, X1[worst], X2[worst], excess[worst])
