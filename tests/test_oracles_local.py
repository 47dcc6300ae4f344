"""Oracles for the local (not quasi-convex) tetrahedral criteria: min-dihedral,
min-sine-dihedral, max-dihedral, min-radius-ratio.

Their badness is re-implemented here from the definitions (numpy, nothing shared with the
core), for the tetrahedron (x, a, b, c) with x the free vertex:

- min-dihedral: max over the six edges of cot(dihedral) / cot(arccos 1/3);
- max-dihedral: 2 - min over the edges of cot(dihedral) / cot(arccos 1/3);
- min-sine-dihedral: max over the edges of sin(arccos 1/3) / sin(dihedral);
- min-radius-ratio: R / (3 r), circumradius over three times the inradius;

each dihedral as atan2(|n_k x n_l|, -n_k . n_l) from the outward face normals. The star's
objective is the max over its tetrahedra; the feasible set is the kernel shrunk by the
margin (as in test_oracles_spatial.py, whose random stars and kernel are reused).

The oracle is a dense multi-start search: a few thousand samples of the shrunk kernel, then
scipy's Nelder-Mead from the best five. qcsmooth's placement must be valid (every tet of the
star positively oriented at its point), never worse than the input, and its reported worst
must be the oracle's objective there; the share of stars where it reaches the oracle's best
within 1e-6 relative is recorded (printed with -s, and the bench's table) and must stay above
a floor set well below the measured share.
"""

from __future__ import annotations

import numpy as np
import pytest

_core = pytest.importorskip("qcsmooth._core")
pytest.importorskip("scipy")
if not hasattr(_core, "Mesh") or not hasattr(_core.Mesh, "place_vertex"):
    pytest.skip("the bindings do not expose Mesh.place_vertex", allow_module_level=True)
if "min-dihedral" not in [c["name"] for c in _core.criteria()]:
    pytest.skip("this build has no local criteria", allow_module_level=True)

from test_oracles_spatial import KINDS, Star, random_star  # noqa: E402  (same stars, same kernel)

LOCAL = ["min-dihedral", "min-sine-dihedral", "max-dihedral", "min-radius-ratio"]
COT_REG = 1.0 / (2.0 * np.sqrt(2.0))
SIN_REG = 2.0 * np.sqrt(2.0) / 3.0
# Edges (i, j) of the tet (x, a, b, c) with the two other vertices (k, l).
PAIRS = [((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2)), ((1, 2), (0, 3)), ((1, 3), (0, 2)), ((2, 3), (0, 1))]


def local_badness(crit, X, a, b, c):
    """(N, K) badness of the tets (X_n, a_k, b_k, c_k); inf where not positively oriented."""
    X = np.atleast_2d(X)
    P = [np.broadcast_to(X[:, None, :], (len(X), len(a), 3)), a[None], b[None], c[None]]
    P = [np.broadcast_to(p, P[0].shape) for p in P]
    v6 = np.einsum("nkj,nkj->nk", P[1] - P[0], np.cross(P[2] - P[0], P[3] - P[0]))
    # Outward normal of the face opposite vertex i (length twice the face's area).
    faces = [(1, 2, 3), (0, 3, 2), (0, 1, 3), (0, 2, 1)]
    N = [np.cross(P[q] - P[p], P[r] - P[p]) for p, q, r in faces]
    with np.errstate(all="ignore"):
        if crit == "min-radius-ratio":
            u, v, w = P[1] - P[0], P[2] - P[0], P[3] - P[0]
            num = (np.einsum("nkj,nkj->nk", u, u)[..., None] * np.cross(v, w)
                   + np.einsum("nkj,nkj->nk", v, v)[..., None] * np.cross(w, u)
                   + np.einsum("nkj,nkj->nk", w, w)[..., None] * np.cross(u, v))
            R = np.linalg.norm(num, axis=-1) / (2.0 * v6)
            area = sum(np.linalg.norm(n, axis=-1) for n in N) / 2.0
            r = (v6 / 2.0) / area
            out = R / (3.0 * r)
        else:
            cots, sins = [], []
            for _, (k, l) in PAIRS:
                cr = np.linalg.norm(np.cross(N[k], N[l]), axis=-1)
                ang = np.arctan2(cr, -np.einsum("nkj,nkj->nk", N[k], N[l]))
                cots.append(1.0 / np.tan(ang))
                sins.append(np.sin(ang))
            cots, sins = np.stack(cots), np.stack(sins)
            if crit == "min-dihedral":
                out = cots.max(axis=0) / COT_REG
            elif crit == "max-dihedral":
                out = 2.0 - cots.min(axis=0) / COT_REG
            else:
                out = (SIN_REG / sins).max(axis=0)
    return np.where(v6 > 0, out, np.inf)


def star_objective(star, crit, X):
    """(N,) the star's worst badness at the points X."""
    return local_badness(crit, X, star.a, star.b, star.c).max(axis=1)


def oracle(star, crit, rng, samples=3000, refine=5, maxiter=1500):
    """Best value of dense kernel sampling refined by Nelder-Mead from the best `refine`."""
    from scipy.optimize import minimize

    x0 = star.pts[0]
    d = rng.normal(size=(samples, 3))
    d *= (star.radius * rng.random(samples) ** (1 / 3) / np.linalg.norm(d, axis=1))[:, None]
    X = np.vstack([x0 + d, x0 + rng.normal(0, 0.2 * star.h0, (samples // 3, 3)), x0])
    X = X[star.slack(X) >= 0]
    f = star_objective(star, crit, X)
    best = float(f.min())

    def obj(x):
        if star.slack(x)[0] < 0:
            return np.inf
        return float(star_objective(star, crit, x[None])[0])

    for i in np.argsort(f)[:refine]:
        step = max(1e-3 * star.h0, min(0.05 * star.h0, float(star.slack(X[i])[0])))
        simplex = X[i] + np.vstack([np.zeros(3), step * np.eye(3)])
        r = minimize(obj, X[i], method="Nelder-Mead",
                     options={"xatol": 1e-11, "fatol": 1e-13, "maxiter": maxiter, "initial_simplex": simplex})
        if np.isfinite(r.fun):
            best = min(best, float(r.fun))
    return best


def compare(crit, k, **oracle_opts):
    """(t_before, t, oracle best, valid) of qcsmooth's placement of star k for `crit`
    (`oracle_opts`: samples, refine, maxiter of :func:`oracle`)."""
    rng = np.random.default_rng([9100 + LOCAL.index(crit), k])
    pts, tets = random_star(rng, KINDS[k % len(KINDS)])
    star = Star(pts, tets)
    m = _core.Mesh(pts, [("tetra", tets)])
    p = m.place_vertex(0, [(crit, 1.0)], "lp-type", 7)
    x = np.asarray(p["x"])
    t_before = float(star_objective(star, crit, pts[0][None])[0])
    t = float(star_objective(star, crit, x[None])[0])
    assert p["local"] and not p["verified"], p
    assert abs(p["t"] - t) <= 1e-9 * (1 + abs(t)), (crit, k, p["t"], t)
    assert abs(p["t_before"] - t_before) <= 1e-9 * (1 + abs(t_before)), (crit, k, p["t_before"], t_before)
    return t_before, t, oracle(star, crit, rng, **oracle_opts), bool(np.isfinite(t))


#: A lighter oracle than the bench's (bench/local3d.py: 20 stars, 3,000 samples, five
#: refinements of 1,500 iterations), to keep the test short.
N_STARS = 6
ORACLE = {"samples": 1500, "refine": 3, "maxiter": 600}
#: Measured shares reaching the oracle's best within 1e-6 (see the bench's table: 60-90%);
#: the floor is well below them.
SHARE_FLOOR = 0.3


@pytest.mark.parametrize("crit", LOCAL)
def test_local_placement_is_valid_never_worse_and_mostly_reaches_the_oracle(crit):
    reached = 0
    for k in range(N_STARS):
        t_before, t, best, valid = compare(crit, k, **ORACLE)
        assert valid, (crit, k)
        assert t <= t_before, (crit, k, t, t_before)
        if t <= best + 1e-6 * abs(best):
            reached += 1
    share = reached / N_STARS
    print(f"{crit}: {reached} of {N_STARS} stars reach the oracle's best within 1e-6")
    assert share >= SHARE_FLOOR, (crit, share)
