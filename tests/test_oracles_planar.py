"""Oracles for optimal placement of one vertex with every planar criterion.

The badness of every criterion is re-implemented here from its definition (numpy, no code
shared with the core) with the documented normalisation:

- shape criteria equal 1 on the equilateral triangle: min-angle sqrt3*cot(angle) (max over the
  three angles), max-external-angle 2 - sqrt3*cot(angle) (the two angles at fixed vertices),
  max-aspect-ratio (sqrt3/2) l_max^2 / (2A), min-area-length-ratio sum(l^2) / (4 sqrt3 A);
- size criteria equal 1 on the equilateral triangle of side h_c, the cell's reference length
  (mean over its vertices of their mean incident edge length).

The star's objective is the max over its cells; the feasible set is the kernel shrunk by
delta_i = min(1e-3 h0, clearance_i) per fixed edge (h0 the centre's mean edge length,
clearance_i its current distance to the edge's line).

Oracles:
1. t* is never worse than dense sampling of the shrunk kernel refined by scipy's Nelder-Mead;
2. for min-angle, max-aspect-ratio, min-area-length-ratio, max-edge, min-area and max-area,
   t* agrees within 1e-7 (relative) with bisection on t over the convex feasibility problem
   min s s.t. N_i(x) - t D_i(x) <= s (all pieces), x in the shrunk kernel, solved by cvxpy with
   Clarabel;
3. the LP-type driver and the primal descent method agree.
"""

from __future__ import annotations

import numpy as np
import pytest

_core = pytest.importorskip("qcsmooth._core")
if not hasattr(_core, "Mesh") or not hasattr(_core.Mesh, "place_vertex"):
    pytest.skip("the bindings do not expose Mesh.place_vertex", allow_module_level=True)

SQ3 = np.sqrt(3.0)
AREA_EQ = SQ3 / 4.0
ALT_EQ = SQ3 / 2.0
CIRC_EQ = 1.0 / SQ3
INR_EQ = 1.0 / (2.0 * SQ3)
MARGIN = 1e-3

CRITERIA = [
    "min-angle",
    "max-external-angle",
    "min-area",
    "max-area",
    "min-altitude",
    "max-external-altitude",
    "max-edge",
    "max-aspect-ratio",
    "max-perimeter",
    "max-containing-radius",
    "min-inradius",
    "min-area-length-ratio",
]

# ----------------------------------------------------------------------------- stars


def random_star(rng: np.random.Generator):
    """A star-shaped polygon with 4 to 12 link vertices around a free centre (vertex 0); one
    star in four has a nearly degenerate kernel."""
    while True:
        k = int(rng.integers(4, 13))
        thin = rng.random() < 0.25
        spread, rmin, rmax = (0.95, 0.05, 2.0) if thin else (0.8, 0.4, 1.6)
        step = 2 * np.pi / k
        th = rng.uniform(0, 2 * np.pi) + step * (np.arange(k) + spread * rng.uniform(-0.45, 0.45, k))
        r = rng.uniform(rmin, rmax, k)
        link = np.column_stack([r * np.cos(th), r * np.sin(th)])
        centre = rng.uniform(-0.5, 0.5, 2) * rmin
        pts = np.vstack([centre, link])
        tris = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)], dtype=np.int64)
        a, b = pts[tris[:, 1]], pts[tris[:, 2]]
        if np.all(cross(b - a, centre - a) > 0):
            return pts, tris


def cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


class Star:
    """The star of vertex 0: fixed edges (a_i, b_i), reference lengths h_i, shrunk kernel."""

    def __init__(self, pts, tris):
        self.pts, self.tris = pts, tris
        n = len(pts)
        nbrs = [set() for _ in range(n)]
        for t in tris:
            for i in range(3):
                nbrs[t[i]].update(int(u) for u in t if u != t[i])
        hv = np.array([np.mean([np.linalg.norm(pts[v] - pts[u]) for u in nbrs[v]]) for v in range(n)])
        self.hc = hv[tris].mean(axis=1)
        self.a, self.b = pts[tris[:, 1]], pts[tris[:, 2]]
        e = self.b - self.a
        self.L = np.linalg.norm(e, axis=1)
        self.n = np.column_stack([-e[:, 1], e[:, 0]]) / self.L[:, None]
        self.h0 = hv[0]
        clearance = np.einsum("ij,ij->i", self.n, pts[0] - self.a)
        self.delta = np.minimum(MARGIN * self.h0, clearance)

    def slack(self, X):
        """(N,) smallest distance to the shrunk kernel's lines (>= 0 inside)."""
        X = np.atleast_2d(X)
        s = np.einsum("kj,nkj->nk", self.n, X[:, None, :] - self.a[None]) - self.delta
        return s.min(axis=1)

    def badness(self, crit, X):
        """(N,) star objective: max over cells of the criterion's badness (inf if invalid)."""
        X = np.atleast_2d(X)
        return tri_badness(crit, X, self.a, self.b, self.L, self.hc).max(axis=1)


def tri_badness(crit, X, a, b, L, h):
    """(N, K) badness of the triangles (x, a_k, b_k) (reference lengths h_k) for each row x of
    X, straight from the definitions; inf where the triangle is not positively oriented."""
    X = X[:, None, :]
    xa, xb, ba = X - a, X - b, b - a

    def dot(u, v):
        return (u * v).sum(axis=-1)

    A2 = cross(ba, xa)
    la = np.linalg.norm(xa, axis=-1)
    lb = np.linalg.norm(xb, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cot_x = dot(xa, xb) / A2
        cot_a = dot(xa, ba) / A2
        cot_b = dot(xb, -ba) / A2
        lmax = np.maximum(L, np.maximum(la, lb))
        P = L + la + lb
        if crit == "min-angle":
            v = SQ3 * np.maximum(cot_x, np.maximum(cot_a, cot_b))
        elif crit == "max-external-angle":
            v = np.maximum(2 - SQ3 * cot_a, 2 - SQ3 * cot_b)
        elif crit == "min-area":
            v = AREA_EQ * h * h / (A2 / 2)
        elif crit == "max-area":
            v = (A2 / 2) / (AREA_EQ * h * h)
        elif crit == "min-altitude":
            v = ALT_EQ * h / (A2 / lmax)
        elif crit == "max-external-altitude":
            v = (A2 / L) / (ALT_EQ * h)
        elif crit == "max-edge":
            v = lmax / h
        elif crit == "max-aspect-ratio":
            v = (SQ3 / 2) * lmax**2 / A2
        elif crit == "max-perimeter":
            v = P / (3 * h)
        elif crit == "max-containing-radius":
            obtuse = (cot_x <= 0) | (cot_a <= 0) | (cot_b <= 0)
            R = np.where(obtuse, lmax / 2, L * la * lb / (2 * A2))
            v = R / (CIRC_EQ * h)
        elif crit == "min-inradius":
            v = INR_EQ * h / (A2 / P)
        elif crit == "min-area-length-ratio":
            v = (L * L + la * la + lb * lb) / (2 * SQ3 * A2)
        elif crit == "max-angle":
            v = 2 - SQ3 * np.minimum(cot_x, np.minimum(cot_a, cot_b))
        elif crit == "max-circumradius":
            v = (L * la * lb / (2 * A2)) / (CIRC_EQ * h)
        else:
            raise ValueError(crit)
    return np.where(A2 > 0, v, np.inf)


def place(pts, tris, crit, **kw):
    m = _core.Mesh(pts, [("triangle", tris)])
    return m.place_vertex(0, criterion=[(crit, 1.0)], **kw)


# ----------------------------------------------------------------------------- oracle 1


def sampling_oracle(star: Star, crit: str, rng: np.random.Generator):
    """Best value of dense sampling of the shrunk kernel, refined by Nelder-Mead."""
    from scipy.optimize import minimize

    lo, hi = star.pts[1:].min(axis=0), star.pts[1:].max(axis=0)
    X = np.vstack(
        [
            rng.uniform(lo, hi, (3000, 2)),
            star.pts[0] + rng.normal(0, 0.2 * star.h0, (1000, 2)),
            star.pts[0] + rng.normal(0, 0.02 * star.h0, (300, 2)),
        ]
    )
    X = X[star.slack(X) >= 0]
    X = np.vstack([X, star.pts[0]])
    f = star.badness(crit, X)
    best = float(f.min())

    def obj(x):
        if star.slack(x)[0] < 0:
            return np.inf
        return float(star.badness(crit, x)[0])

    for i in np.argsort(f)[:2]:
        r = minimize(obj, X[i], method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 400})
        if np.isfinite(r.fun):
            best = min(best, float(r.fun))
    return best


N_STARS = 300


@pytest.mark.parametrize("crit", CRITERIA)
def test_optimum_beats_sampling(crit):
    rng = np.random.default_rng(1000 + CRITERIA.index(crit))
    n = N_STARS // len(CRITERIA) + 1
    for _ in range(n):
        pts, tris = random_star(rng)
        star = Star(pts, tris)
        p = place(pts, tris, crit)
        t = p["t"]
        x = np.asarray(p["x"])
        # The reported t is the star's badness at the returned point (independent evaluation).
        fx = float(star.badness(crit, x)[0])
        assert abs(fx - t) <= 1e-9 * max(1.0, abs(t)), (crit, fx, t)
        assert star.slack(x)[0] >= -1e-12 * star.h0
        t_before = float(star.badness(crit, pts[0])[0])
        assert abs(p["t_before"] - t_before) <= 1e-9 * max(1.0, abs(t_before))
        assert t <= p["t_before"]
        best = sampling_oracle(star, crit, rng)
        assert t <= best + 1e-9 * max(1.0, abs(best)), (crit, t, best, p["status"])


# ----------------------------------------------------------------------------- oracle 2

CVX_CRITERIA = ["min-angle", "max-aspect-ratio", "min-area-length-ratio", "max-edge", "min-area", "max-area"]


def feasibility_problem(star: Star, crit: str):
    """cvxpy problem (DPP in t): min s s.t. every piece's (N - t D)/scale <= s, shrunk kernel."""
    import cvxpy as cp

    x = cp.Variable(2)
    s = cp.Variable()
    t = cp.Parameter()
    cons = []
    for a, b, L, h, nrm in zip(star.a, star.b, star.L, star.hc, star.n):
        e = b - a
        A2 = e[0] * (x[1] - a[1]) - e[1] * (x[0] - a[0])
        m = (a + b) / 2
        if crit == "min-angle":
            sc = L * L
            cons += [
                SQ3 * (cp.sum_squares(x - m) - L * L / 4) - t * A2 <= s * sc,
                SQ3 * ((b - a) @ (x - a)) - t * A2 <= s * sc,
                SQ3 * ((a - b) @ (x - b)) - t * A2 <= s * sc,
            ]
        elif crit == "max-aspect-ratio":
            sc = L * L
            cons += [
                (SQ3 / 2) * cp.sum_squares(x - a) - t * A2 <= s * sc,
                (SQ3 / 2) * cp.sum_squares(x - b) - t * A2 <= s * sc,
                (SQ3 / 2) * L * L - t * A2 <= s * sc,
            ]
        elif crit == "min-area-length-ratio":
            sc = L * L
            cons += [2 * cp.sum_squares(x - m) + 1.5 * L * L - t * 2 * SQ3 * A2 <= s * sc]
        elif crit == "max-edge":
            cons += [cp.norm(x - a) - t * h <= s * h, cp.norm(x - b) - t * h <= s * h, L - t * h <= s * h]
        elif crit == "min-area":
            cons += [2 * AREA_EQ * h * h - t * A2 <= s * h * h]
        elif crit == "max-area":
            cons += [A2 - t * 2 * AREA_EQ * h * h <= s * h * h]
    for a, nrm, d in zip(star.a, star.n, star.delta):
        cons.append(nrm @ (x - a) >= d)
    prob = cp.Problem(cp.Minimize(s), cons)
    assert prob.is_dpp()
    return prob, t, s


def feasible(prob, t_par, s_var, t):
    import cvxpy as cp

    t_par.value = t
    prob.solve(
        solver=cp.CLARABEL,
        tol_gap_abs=1e-10,
        tol_gap_rel=1e-10,
        tol_feas=1e-10,
        max_iter=200,
    )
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


N_CVX = 24


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@pytest.mark.parametrize("crit", CVX_CRITERIA)
def test_optimum_matches_convex_bisection(crit):
    rng = np.random.default_rng(2000 + CVX_CRITERIA.index(crit))
    for _ in range(N_CVX):
        pts, tris = random_star(rng)
        star = Star(pts, tris)
        p = place(pts, tris, crit)
        t_star = p["t_opt"] if "t_opt" in p else p["t"]
        prob, t_par, s_var = feasibility_problem(star, crit)
        # Bracket around t* (verified by the oracle itself, widened if needed), then bisect.
        w = 1e-4
        lo, hi = t_star - w * max(1.0, abs(t_star)), t_star + w * max(1.0, abs(t_star))
        while feasible(prob, t_par, s_var, lo):
            lo -= 10 * (hi - lo)
        while not feasible(prob, t_par, s_var, hi):
            hi += 10 * (hi - lo)
        t_cvx = bisect(prob, t_par, s_var, lo, hi, 1e-10)
        assert abs(t_star - t_cvx) <= 1e-7 * max(1.0, abs(t_cvx)), (crit, t_star, t_cvx)


# ----------------------------------------------------------------------------- oracle 3


def _has_solver_choice():
    pts, tris = random_star(np.random.default_rng(0))
    try:
        place(pts, tris, "min-angle", solver="descent")
    except TypeError:
        return False
    return True


@pytest.mark.parametrize("crit", CRITERIA)
def test_lp_type_and_descent_agree(crit):
    if not _has_solver_choice():
        pytest.skip("the bindings do not expose place_vertex(solver=...)")
    rng = np.random.default_rng(3000 + CRITERIA.index(crit))
    for _ in range(25):
        pts, tris = random_star(rng)
        lp = place(pts, tris, crit, solver="lp-type")
        de = place(pts, tris, crit, solver="descent")
        if not lp.get("verified", True):
            continue
        t_lp, t_de = lp["t_opt"], de["t_opt"]
        scale = max(1.0, abs(t_lp))
        # A certified optimum is global: the primal descent never beats it, and it usually
        # reaches it (it may stall at kinks of the max of curved pieces).
        assert t_lp <= t_de + 1e-9 * scale, (crit, t_lp, t_de)
        assert t_de - t_lp <= 1e-2 * scale, (crit, t_lp, t_de)


# ----------------------------------------------------------------------------- not quasi-convex


LIFTED = [
    [("max-angle", 1.0)],
    [("max-circumradius", 1.0)],
    [("min-angle", 1.0), ("max-angle", 1.0)],
    [("max-angle", 1.0), ("max-edge", 0.6)],
]


@pytest.mark.parametrize("items", LIFTED + [[("max-angle", 1.0), ("min-inradius", 1.0)]])
def test_non_quasi_convex_criteria(items):
    """max-angle and max-circumradius are not quasi-convex. Alone or mixed with circle criteria
    they are solved exactly by the lifting: certified, and never worse than dense sampling of
    the shrunk kernel refined by Nelder-Mead (computed here from the definitions). Mixed with
    min-inradius they are placed by the local method, which must still only improve."""
    from scipy.optimize import minimize

    exact = items in LIFTED
    rng = np.random.default_rng(4000 + (LIFTED.index(items) if exact else 99))
    improved = 0
    for _ in range(40):
        pts, tris = random_star(rng)
        star = Star(pts, tris)
        m = _core.Mesh(pts, [("triangle", tris)])
        p = m.place_vertex(0, criterion=items)
        x = np.asarray(p["x"])

        def f(X):
            return np.max([w * star.badness(c, X) for c, w in items], axis=0)

        assert abs(float(f(x)[0]) - p["t"]) <= 1e-9 * max(1.0, abs(p["t"]))
        assert p["t"] <= p["t_before"]
        assert star.slack(x)[0] >= -1e-12 * star.h0
        improved += p["t"] < p["t_before"]
        assert p["local"] is (not exact)
        if not exact:
            assert not p["verified"]
            continue
        assert p["verified"]
        lo, hi = star.pts[1:].min(axis=0), star.pts[1:].max(axis=0)
        X = np.vstack([rng.uniform(lo, hi, (3000, 2)), star.pts[0] + rng.normal(0, 0.2 * star.h0, (1000, 2))])
        X = np.vstack([X[star.slack(X) >= 0], star.pts[0]])
        fx = f(X)
        best = float(fx.min())

        def obj(y):
            return np.inf if star.slack(y)[0] < 0 else float(f(y)[0])

        for i in np.argsort(fx)[:3]:
            r = minimize(obj, X[i], method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 400})
            if np.isfinite(r.fun):
                best = min(best, float(r.fun))
        assert p["t_opt"] <= best + 1e-9 * max(1.0, abs(best)), (items, p["t_opt"], best)
    assert improved > 20
