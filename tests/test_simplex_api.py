"""d-simplex meshes (d = 4, 5) through the Python API: points (n, d), cells (m, d + 1).

The oracle is independent of the core: the mean ratio (V / V_reg(l_rms))^(2/d) of every
simplex computed with numpy, and dense sampling of one vertex's star refined by scipy.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import qcsmooth
from qcsmooth import _core


def kuhn(d: int, n: int):
    """The Kuhn triangulation of the unit d-cube with n cells per side (positively oriented)."""
    g = np.linspace(0.0, 1.0, n + 1)
    pts = np.array(list(itertools.product(g, repeat=d)))[:, ::-1].copy()

    def idx(c):
        return sum(int(c[k]) * (n + 1) ** k for k in range(d))

    cells = []
    for base in itertools.product(range(n), repeat=d):
        for perm in itertools.permutations(range(d)):
            v = list(base)
            path = [idx(v)]
            for ax in perm:
                v[ax] += 1
                path.append(idx(v))
            if np.linalg.det(pts[path[1:]] - pts[path[0]]) < 0:
                path[1], path[2] = path[2], path[1]
            cells.append(path)
    return pts, np.array(cells, dtype=np.int64)


def perturbed(d: int, n: int, amount: float, seed: int):
    pts, cells = kuhn(d, n)
    rng = np.random.default_rng(seed)
    inner = np.all((pts > 1e-12) & (pts < 1 - 1e-12), axis=1)
    while True:
        p = pts.copy()
        p[inner] += rng.uniform(-amount, amount, (inner.sum(), d)) / n
        if volumes(p, cells).min() > 0:
            return p, cells, inner


def volumes(p, cells):
    d = p.shape[1]
    return np.linalg.det(p[cells[:, 1:]] - p[cells[:, :1]]) / math.factorial(d)


def mean_ratio(p, cells):
    d = p.shape[1]
    vreg1 = math.sqrt((d + 1) / 2**d) / math.factorial(d)
    e = [(i, j) for i in range(d + 1) for j in range(i + 1, d + 1)]
    l2 = sum(((p[cells[:, i]] - p[cells[:, j]]) ** 2).sum(1) for i, j in e) / len(e)
    v = volumes(p, cells)
    with np.errstate(invalid="ignore"):
        return np.where(v > 0, (np.maximum(v, 0) / (vreg1 * l2 ** (d / 2))) ** (2 / d), 0.0)


@pytest.mark.parametrize("d", [4, 5])
def test_smoothing_simplex_meshes_never_inverts_and_raises_the_worst_mean_ratio(d):
    p, cells, inner = perturbed(d, 3 if d == 4 else 2, 0.35, 2)
    before = mean_ratio(p, cells).min()
    out, rep = qcsmooth.smooth(p, cells, method="optimal", criterion="min-mean-ratio", sweeps=5)
    assert out.shape == p.shape
    assert volumes(out, cells).min() > 0
    after = mean_ratio(out, cells).min()
    assert after > before
    # The report's worst is the same quantity, computed by the core.
    assert rep.worst_after == pytest.approx(after, rel=1e-9)
    # Boundary points do not move.
    assert np.array_equal(out[~inner], p[~inner])
    q = qcsmooth.quality(out, cells)
    assert q.kinds == [f"simplex{d}"] and q.n_inverted == 0
    assert q.stats["mean-ratio"].min == pytest.approx(after, rel=1e-9)


def test_placement_in_4d_beats_sampling_of_the_star():
    optimize = pytest.importorskip("scipy.optimize")
    p, cells, inner = perturbed(4, 3, 0.35, 4)
    m = _core.Mesh(p, [("simplex4", cells)])
    rng = np.random.default_rng(9)
    for v in np.nonzero(inner)[0][::4]:
        r = m.place_vertex(int(v), [("min-mean-ratio", 1.0)], "lp-type", 1)
        assert r["verified"] and r["status"] in ("moved", "optimal")
        star = cells[np.any(cells == v, axis=1)]

        def worst(x):
            q = p.copy()
            q[v] = x
            return -mean_ratio(q, star).min()

        # The core's value at its point, by the oracle.
        assert -worst(np.array(r["x"])) == pytest.approx(1.0 / r["t"], rel=1e-9)
        h = 1.0 / 3
        samples = p[v] + rng.uniform(-0.5 * h, 0.5 * h, (3000, 4))
        vals = np.array([worst(x) for x in samples])
        best = samples[np.argsort(vals)[:3]]
        for x0 in best:
            res = optimize.minimize(worst, x0, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12})
            assert -res.fun <= 1.0 / r["t_opt"] * (1 + 1e-9)


def test_simplex_errors_are_one_line():
    p, cells, _ = perturbed(4, 2, 0.1, 1)
    with pytest.raises(qcsmooth.QcsmoothError, match="min-solid-angle.*does not apply"):
        qcsmooth.smooth(p, cells, method="optimal", criterion="min-solid-angle")
    with pytest.raises(qcsmooth.InvalidOptionError, match="4-simplices"):
        qcsmooth.smooth(p, cells[:, :4])
    with pytest.raises(qcsmooth.InvalidOptionError, match="2 <= d <= 6"):
        qcsmooth.smooth(np.zeros((10, 7)), cells)
    # simplex cells with points of another dimension: the message names the mismatch (3
    # coordinates were taken for a planar mesh's: "simplex4 cells in a 2-dimensional mesh")
    with pytest.raises(qcsmooth.UnsupportedCellError, match=r"simplex4 cells need points of 4 coordinates.*\(\d+, 3\)"):
        qcsmooth.smooth(p[:, :3], {"simplex4": cells})
    with pytest.raises(qcsmooth.UnsupportedCellError, match="simplex5 cells need points of 5 coordinates"):
        qcsmooth.quality(p, {"simplex5": np.zeros((1, 6), dtype=np.int64)})
    # a surface tolerance moves the boundary of triangle and tetrahedral meshes only
    with pytest.raises(qcsmooth.QcsmoothError, match="dimension 4 and more"):
        qcsmooth.smooth(p, cells, method="optimal", surface_tolerance=0.1)


@pytest.mark.parametrize("crit", ["max-edge", "min-volume"])
def test_placement_in_4d_matches_convex_bisection(crit):
    """In d = 4 the balls and halfspaces of max-edge and min-volume make each level set a
    second-order-cone feasibility problem: bisection on t with cvxpy/Clarabel over the star's
    shrunk kernel agrees with the core's optimum within 1e-7 (relative)."""
    cp = pytest.importorskip("cvxpy")
    p, cells, inner = perturbed(4, 3, 0.35, 12)
    m = _core.Mesh(p, [("simplex4", cells)])
    n = len(p)
    nbrs = [set() for _ in range(n)]
    for c in cells:
        for i in c:
            nbrs[i].update(int(j) for j in c if j != i)
    hv = np.array([np.mean([np.linalg.norm(p[v] - p[u]) for u in nbrs[v]]) for v in range(n)])
    vreg = math.sqrt(5 / 16) / math.factorial(4)
    for v in np.nonzero(inner)[0][::5]:
        r = m.place_vertex(int(v), [(crit, 1.0)], "lp-type", 1)
        assert r["verified"]
        star = cells[np.any(cells == v, axis=1)]
        x = cp.Variable(4)
        slack = cp.Variable()
        t = cp.Parameter(nonneg=True)
        cons = []
        for c in star:
            hc = hv[c].mean()
            fixed = [int(u) for u in c if u != v]
            # d! V(x) = sign * det[f - x]: affine in x, through the cofactors of the fixed facet.
            k = list(c).index(v)
            sign = (-1) ** k
            f = p[fixed]
            normal = np.array([np.linalg.det(np.vstack([np.eye(4)[i], f[1:] - f[0]])) for i in range(4)])
            vol = lambda y, f=f, normal=normal, sign=sign: sign * normal @ (f[0] - y) / 24.0
            clearance = vol(p[v]) * 24.0 / np.linalg.norm(normal)
            delta = min(1e-3 * hv[v], clearance)
            cons.append(vol(x) * 24.0 / np.linalg.norm(normal) >= delta)
            # Each level constraint relaxed by a common slack: the level t is feasible exactly
            # when the smallest slack is <= 0 (always a well-posed problem).
            if crit == "max-edge":
                cons += [cp.norm(x - p[u]) - t * hc <= slack for u in fixed]
            else:
                cons.append((vreg * hc**4 - t * vol(x)) / hc**4 <= slack)
        prob = cp.Problem(cp.Minimize(slack), cons)
        floor = 0.0
        if crit == "max-edge":
            floor = max(np.linalg.norm(p[a] - p[b]) / hv[c].mean() for c in star for a in c for b in c if v not in (a, b))
        lo, hi = 0.0, r["t_before"] * (1 + 1e-9) + 1e-12
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            t.value = mid
            prob.solve(solver=cp.CLARABEL)
            if prob.value <= 1e-12:
                hi = mid
            else:
                lo = mid
            if hi - lo <= 1e-9 * hi:
                break
        best = max(hi, floor)
        assert r["t_opt"] == pytest.approx(best, rel=1e-7), (int(v), r["t_opt"], best)


def cross_star(d: int, seed: int):
    """A perturbed cross-polytope star in R^d: free vertex 0 off centre, and the 2^d simplices
    (x, +-r_1 e_1, .., +-r_d e_d), positively oriented."""
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-0.05, 0.05, d)
    x0[0] += 0.3
    link = []
    for i in range(2 * d):
        q = rng.uniform(-0.2, 0.2, d)
        q[i // 2] += (1 if i % 2 == 0 else -1) * rng.uniform(0.7, 1.3)
        link.append(q)
    pts = np.vstack([x0, np.array(link)])
    cells = []
    for signs in itertools.product((0, 1), repeat=d):
        c = [0] + [1 + 2 * k + s for k, s in enumerate(signs)]
        if np.linalg.det(pts[c[1:]] - pts[c[0]]) < 0:
            c[1], c[2] = c[2], c[1]
        cells.append(c)
    return pts, np.array(cells, dtype=np.int64)


def cone_fraction_mvn(e):
    """The solid angle of the cone spanned by the rows of e, as a fraction of the sphere, by
    scipy's multivariate normal CDF (Genz): P(lambda >= 0), lambda ~ N(0, (V^T V)^-1)."""
    from scipy.stats import multivariate_normal

    v = e.T
    cov = np.linalg.inv(v.T @ v)
    return multivariate_normal(mean=np.zeros(len(e)), cov=cov, abseps=1e-7, releps=0, maxpts=10**6).cdf(np.zeros(len(e)))


def test_interior_solid_angle_beyond_3d_matches_scipy_and_beats_sampling():
    """min-interior-solid-angle in 4D (5D in the Rust tests): the core's optimum, judged by an independent
    solid angle (scipy's Gaussian orthant probability), is where the core says and no sampled
    point of the kernel does better."""
    pytest.importorskip("scipy.stats")
    d = 4
    p, cells = cross_star(d, 3)
    m = _core.Mesh(p, [(f"simplex{d}", cells)])
    r = m.place_vertex(0, [("min-interior-solid-angle", 1.0)], "lp-type", 1)
    assert r["verified"] and r["status"] == "moved"
    reg_corr = np.full((d, d), -1.0 / d) + (1 + 1.0 / d) * np.eye(d)
    from scipy.stats import multivariate_normal

    reg = multivariate_normal(mean=np.zeros(d), cov=reg_corr, abseps=1e-7, releps=0, maxpts=10**6).cdf(np.zeros(d))

    def badness(x):
        worst = 0.0
        for c in cells:
            e = p[c[1:]] - x
            if np.linalg.det(e) <= 0:
                return np.inf
            worst = max(worst, reg / cone_fraction_mvn(e))
        return worst

    start = badness(p[0])
    at_opt = badness(np.array(r["x_opt"]))
    # scipy's CDF is good to about 1e-7 absolute, 1e-4 relative on these fractions.
    assert at_opt == pytest.approx(r["t_opt"], rel=1e-3)
    assert at_opt < 0.9 * start
    rng = np.random.default_rng(5)
    x_opt = np.array(r["x_opt"])
    near = [x_opt + rng.uniform(-0.02, 0.02, d) for _ in range(3)]
    far = [p[0] + rng.uniform(-0.4, 0.4, d) for _ in range(3)]
    for x in near + far:
        assert badness(x) >= r["t_opt"] * (1 - 1e-3)
