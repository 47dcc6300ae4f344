//! Newton's method on one working set: the KKT residual of its rows, the damped Newton
//! iteration (range-space step when the working set has at most d members, the full KKT
//! system otherwise) and the vertex iteration of a full working set.

use super::*;

/// The constraint gradient of a member in (x, t) space at (x, t) and its residual (N − t L, or
/// a·x − b); for a family also ∇²N.
#[derive(Clone, Copy)]
pub(super) struct Row<const D: usize, H> {
    pub(super) g: [f64; D],
    pub(super) gt: f64,
    pub(super) r: f64,
    /// The residual in level units ((q − t) for a family, the distance for a halfspace).
    pub(super) scaled: f64,
    /// `scaled / r`.
    pub(super) weight: f64,
    /// ∇²N for a family.
    h: H,
    pub(super) fam: bool,
    /// Whether the member is the quadratic bound (∇²q = 2A, from the walls).
    pub(super) quad: bool,
    pub(super) k: [f64; D],
}

impl<const D: usize, H: NumHess<D>> Row<D, H> {
    pub(super) const ZERO: Row<D, H> = Row {
        g: [0.0; D],
        gt: 0.0,
        r: 0.0,
        scaled: 0.0,
        weight: 0.0,
        h: H::ZERO,
        fam: false,
        quad: false,
        k: [0.0; D],
    };

    /// Entry (i, j) of ∇²N.
    #[inline(always)]
    pub(super) fn hess(&self, i: usize, j: usize) -> f64 {
        self.h.entry(i, j)
    }
}

#[inline]
pub(super) fn row<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    m: Member,
    x: &[f64; D],
    t: f64,
) -> Row<D, F::Hess> {
    match m {
        Member::Family(i) => {
            let f = &fams[i as usize];
            let (l, n, g, h) = f.parts_hess(x, t);
            let r = n - t * l;
            let weight = 1.0 / (l * (1.0 + t.abs()));
            Row { g, gt: -l, r, scaled: r * weight, weight, h, fam: true, quad: false, k: f.lin_grad() }
        }
        Member::Wall(j) => {
            let (g, r, norm) = hs.at(j, x);
            let quad = hs.quad_at(j).is_some();
            let weight = if norm > 0.0 { 1.0 / norm } else { 1.0 };
            Row { g, gt: 0.0, r, scaled: r * weight, weight, h: F::Hess::ZERO, fam: false, quad, k: [0.0; D] }
        }
    }
}

/// The KKT residual of a working set at its state: the largest scaled residual (+inf outside
/// a member family's domain); the rows into `rows` and the Newton right-hand side into `rhs`.
pub(super) fn residual<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &State<D>,
    rows: &mut [Row<D, F::Hess>; MAXW],
    rhs: &mut [f64; MAXM],
    wts: &mut [f64; MAXM],
) -> f64 {
    let mut rx = [0.0; D];
    let mut scale = 1.0;
    let mut rt = 1.0;
    let mut worst = 0.0f64;
    for k in 0..st.n {
        let rw = row(fams, hs, st.members[k], &st.x, st.t);
        if rw.fam && !(rw.gt < 0.0) {
            return f64::INFINITY;
        }
        let mu = st.mult[k];
        for c in 0..D {
            let v = mu * rw.g[c];
            rx[c] += v;
            scale += v.abs();
        }
        rt += mu * rw.gt;
        worst = worst.max(rw.scaled.abs());
        rhs[D + 1 + k] = -rw.r;
        wts[D + 1 + k] = rw.weight;
        rows[k] = rw;
    }
    for c in 0..D {
        rhs[c] = -rx[c];
        wts[c] = 1.0 / scale;
        worst = worst.max(rx[c].abs() / scale);
    }
    rhs[D] = -rt;
    wts[D] = 1.0;
    worst = worst.max(rt.abs());
    if worst.is_finite() {
        worst
    } else {
        f64::INFINITY
    }
}

/// Halvings of the line search of a Newton step from scaled residual `res`.
#[inline]
pub(super) fn halvings(res: f64) -> usize {
    if res <= NEWTON_STALL_TOL {
        FLOOR_HALVINGS
    } else if res > VERTEX_HOPELESS {
        FAR_HALVINGS
    } else {
        MAX_HALVINGS
    }
}

/// Newton on the KKT system of the working set from `st` to scaled residual `tol`; `true`
/// when it converged (or stalled below [`NEWTON_STALL_TOL`]).
pub(super) fn newton<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &mut State<D>,
    tol: f64,
    stats: &mut PowQuadStats,
) -> bool {
    if st.n == D + 1 {
        return newton_vertex(fams, hs, st, tol, stats);
    }
    let n = D + 1 + st.n;
    let mut rows = [Row::<D, F::Hess>::ZERO; MAXW];
    let mut rhs = [0.0; MAXM];
    let mut wts = [0.0; MAXM];
    let mut res = residual(fams, hs, st, &mut rows, &mut rhs, &mut wts);
    if !res.is_finite() {
        // A family of the working set is outside its domain here.
        return false;
    }
    // The line search's merit: the largest residual weighted as at the step's start (a fixed
    // weighting, for which the Newton direction is a descent direction).
    let merit = |rhs: &[f64; MAXM], w: &[f64; MAXM]| (0..n).fold(0.0f64, |m, i| m.max((rhs[i] * w[i]).abs()));
    for _ in 0..MAX_NEWTON {
        if res <= tol {
            return true;
        }
        stats.newton += 1;
        let mut dz = rhs;
        // (∇²φ of the bound at x, when it is a member)
        let qh = hs.quad.filter(|_| rows[..st.n].iter().any(|r| r.quad)).map(|q| q.hess(&st.x));
        if !range_space_step(&rows, st, qh.as_ref(), &mut dz) {
            // The symmetric KKT matrix [[Σν ∇²N, −Σν k, G], [−Σν kᵀ, 0, gt], [Gᵀ, gtᵀ, 0]],
            // factorised whole (Σν ∇²N not positive definite: a negative multiplier).
            let mut a = [0.0; MAXM * MAXM];
            let a = &mut a[..n * n];
            for k in 0..st.n {
                let rw = &rows[k];
                let mu = st.mult[k];
                let col = D + 1 + k;
                if rw.fam {
                    for i in 0..D {
                        for j in 0..D {
                            a[i * n + j] += mu * rw.hess(i, j);
                        }
                        a[i * n + D] -= mu * rw.k[i];
                        a[D * n + i] -= mu * rw.k[i];
                    }
                } else if let (true, Some(qh)) = (rw.quad, qh.as_ref()) {
                    for i in 0..D {
                        for j in 0..D {
                            a[i * n + j] += mu * qh[i][j];
                        }
                    }
                }
                for i in 0..D {
                    a[i * n + col] = rw.g[i];
                    a[col * n + i] = rw.g[i];
                }
                a[D * n + col] = rw.gt;
                a[col * n + D] = rw.gt;
            }
            let mut piv: Piv = [0; MAXM];
            dz = rhs;
            if !small::factor(a, n, &mut piv) || !small::solve(a, n, &piv, &mut dz[..n]) {
                return res <= NEWTON_STALL_TOL;
            }
        }
        let base = *st;
        let base_res = res;
        let w0 = wts;
        let m0 = merit(&rhs, &w0);
        let mut step = 1.0;
        let mut moved = false;
        for _ in 0..halvings(base_res) {
            for i in 0..D {
                st.x[i] = base.x[i] + step * dz[i];
            }
            st.t = base.t + step * dz[D];
            for k in 0..st.n {
                st.mult[k] = base.mult[k] + step * dz[D + 1 + k];
            }
            let r = residual(fams, hs, st, &mut rows, &mut rhs, &mut wts);
            if r <= tol || (r.is_finite() && merit(&rhs, &w0) < m0 * (1.0 - 1e-4 * step)) {
                res = r;
                moved = true;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            *st = base;
            return base_res <= NEWTON_STALL_TOL;
        }
    }
    res <= NEWTON_STALL_TOL
}

/// The Newton step of a working set with fewer than d+1 members by the range space of
/// H = Σν ∇²N (m ≤ d members): with C = [−Σν k, G] (the coupling of x to (t, ν)) and E = [[0, gtᵀ], [gt, 0]],
/// the KKT system [[H, C], [Cᵀ, E]] (dx, u) = (b1, b2) is H dx = b1 − C u with
/// (E − Cᵀ H⁻¹ C) u = b2 − Cᵀ H⁻¹ b1: a Cholesky factorisation of the d × d block H
/// (Σν (c1 I + c2 y yᵀ), c1 > 0: positive definite, and well conditioned, when the family
/// multipliers are positive) and an LU one of the (m+1) × (m+1) Schur complement, instead of
/// an LU one of the whole (d+1+m) × (d+1+m) matrix. `dz` holds the right-hand side and
/// receives the step; `false` (`dz` unspecified) when H is not safely positive definite or
/// the Schur complement is singular (the caller factorises the whole matrix).
pub(super) fn range_space_step<const D: usize, H: NumHess<D>>(
    rows: &[Row<D, H>; MAXW],
    st: &State<D>,
    quad_hess: Option<&[[f64; D]; D]>,
    dz: &mut [f64; MAXM],
) -> bool {
    let m = st.n;
    let nu = m + 1;
    let mut h = [[0.0; D]; D];
    let mut kap = [0.0; D];
    let mut big = 0.0f64;
    for k in 0..m {
        let rw = &rows[k];
        if rw.fam {
            let mu = st.mult[k];
            for i in 0..D {
                for j in 0..=i {
                    h[i][j] += mu * rw.hess(i, j);
                }
                kap[i] += mu * rw.k[i];
                // (The scale of the pivots below: Σ|ν| ∇²N's diagonal.)
                big = big.max(mu.abs() * rw.hess(i, i));
            }
        } else if let (true, Some(qh)) = (rw.quad, quad_hess) {
            // (μ ∇²φ: positive semi-definite for μ ≥ 0.)
            let mu = st.mult[k];
            for i in 0..D {
                for j in 0..=i {
                    h[i][j] += mu * qh[i][j];
                }
                big = big.max((mu * qh[i][i]).abs());
            }
        }
    }
    // H = L Lᵀ (lower triangle of h, in place; the reciprocals of L's diagonal in inv).
    let mut inv = [0.0; D];
    for j in 0..D {
        let mut d = h[j][j];
        for p in 0..j {
            d -= h[j][p] * h[j][p];
        }
        if !(d > 1e-10 * big) {
            return false;
        }
        let r = d.sqrt();
        h[j][j] = r;
        inv[j] = 1.0 / r;
        for i in j + 1..D {
            let mut s = h[i][j];
            for p in 0..j {
                s -= h[i][p] * h[j][p];
            }
            h[i][j] = s * inv[j];
        }
    }
    // v ← L⁻¹ v.
    let forward = |v: &mut [f64; D]| {
        for i in 0..D {
            let mut s = v[i];
            for p in 0..i {
                s -= h[i][p] * v[p];
            }
            v[i] = s * inv[i];
        }
    };
    // Columns of Z = L⁻¹ C, and zb = L⁻¹ b1: Cᵀ H⁻¹ C = Zᵀ Z, Cᵀ H⁻¹ b1 = Zᵀ zb.
    let mut z = [[0.0; D]; MAXW + 1];
    z[0] = kap.map(|v| -v);
    for k in 0..m {
        z[k + 1] = rows[k].g;
    }
    for col in z[..nu].iter_mut() {
        forward(col);
    }
    let mut zb = [0.0; D];
    zb.copy_from_slice(&dz[..D]);
    forward(&mut zb);
    // S = E − Zᵀ Z (symmetric), rhs b2 − Zᵀ zb.
    let mut s = [0.0; (MAX_DIM + 1) * (MAX_DIM + 1)];
    let mut u = [0.0; MAXM];
    for i in 0..nu {
        for j in 0..=i {
            let v = -dot(z[i], z[j]);
            s[i * nu + j] = v;
            s[j * nu + i] = v;
        }
        u[i] = dz[D + i] - dot(z[i], zb);
    }
    for k in 0..m {
        s[k + 1] += rows[k].gt;
        s[(k + 1) * nu] += rows[k].gt;
    }
    let mut piv: Piv = [0; MAXM];
    if !small::factor(&mut s[..nu * nu], nu, &mut piv) || !small::solve(&s[..nu * nu], nu, &piv, &mut u[..nu])
    {
        return false;
    }
    // dx = L⁻ᵀ (zb − Z u).
    let mut w = zb;
    for j in 0..nu {
        for i in 0..D {
            w[i] -= z[j][i] * u[j];
        }
    }
    for i in (0..D).rev() {
        let mut v = w[i];
        for p in i + 1..D {
            v -= h[p][i] * w[p];
        }
        w[i] = v * inv[i];
        if !w[i].is_finite() {
            return false;
        }
    }
    dz[..D].copy_from_slice(&w);
    dz[D..D + nu].copy_from_slice(&u[..nu]);
    true
}

/// The constraint residual and gradient of a member in (x, t) space without ∇²N: (g, gt, r,
/// weight) as in [`Row`].
#[inline]
pub(super) fn vertex_row<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    m: Member,
    x: &[f64; D],
    t: f64,
) -> ([f64; D], f64, f64, f64) {
    match m {
        Member::Family(i) => {
            let (l, n, g) = fams[i as usize].parts(x, t);
            let w = if l > 0.0 { 1.0 / (l * (1.0 + t.abs())) } else { f64::INFINITY };
            (g, -l, n - t * l, w)
        }
        Member::Wall(j) => {
            let (g, r, norm) = hs.at(j, x);
            (g, 0.0, r, if norm > 0.0 { 1.0 / norm } else { f64::INFINITY })
        }
    }
}

/// Newton on a full working set (d+1 members: a vertex of the program, where the point and
/// the level are fixed by the constraints alone): root finding on the d+1 equations in
/// (x, t), a (d+1) × (d+1) solve per step; the multipliers at the end from the transposed
/// system (stationarity then holds by construction).
pub(super) fn newton_vertex<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &mut State<D>,
    tol: f64,
    stats: &mut PowQuadStats,
) -> bool {
    let n = D + 1;
    let mut jac = [0.0; MAXM * MAXM];
    let mut f = [0.0; MAXM];
    let mut w = [0.0; MAXM];
    let mut piv: Piv = [0; MAXM];
    // Rows of the system at st (jac row k = (g_k, gt_k)); the largest weighted residual.
    let eval =
        |st: &State<D>, jac: &mut [f64; MAXM * MAXM], f: &mut [f64; MAXM], w: &mut [f64; MAXM]| -> f64 {
            let mut worst = 0.0f64;
            for k in 0..n {
                let (g, gt, r, wk) = vertex_row(fams, hs, st.members[k], &st.x, st.t);
                if !(wk.is_finite()) {
                    return f64::INFINITY;
                }
                jac[k * n..k * n + D].copy_from_slice(&g);
                jac[k * n + D] = gt;
                f[k] = r;
                w[k] = wk;
                worst = worst.max((r * wk).abs());
            }
            if worst.is_finite() {
                worst
            } else {
                f64::INFINITY
            }
        };
    let mut res = eval(st, &mut jac, &mut f, &mut w);
    if !res.is_finite() {
        return false;
    }
    let mut converged = false;
    for iter in 0..MAX_NEWTON {
        if res <= tol {
            converged = true;
            break;
        }
        if iter >= VERTEX_PATIENCE && res > VERTEX_HOPELESS {
            // Far from converging where Newton converges quadratically: the d+1 level
            // surfaces most likely do not meet near here (one member should leave).
            break;
        }
        stats.newton += 1;
        let mut dz = [0.0; MAXM];
        for k in 0..n {
            dz[k] = -f[k];
        }
        if !small::factor(&mut jac[..n * n], n, &mut piv)
            || !small::solve(&jac[..n * n], n, &piv, &mut dz[..n])
        {
            break;
        }
        let base = *st;
        let (w0, res0) = (w, res);
        let mut step = 1.0;
        let mut moved = false;
        for _ in 0..halvings(res0) {
            for i in 0..D {
                st.x[i] = base.x[i] + step * dz[i];
            }
            st.t = base.t + step * dz[D];
            let r = eval(st, &mut jac, &mut f, &mut w);
            let m = (0..n).fold(0.0f64, |m, k| m.max((f[k] * w0[k]).abs()));
            if r <= tol || (r.is_finite() && m < res0 * (1.0 - 1e-4 * step)) {
                res = r;
                moved = true;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            *st = base;
            res = eval(st, &mut jac, &mut f, &mut w);
            break;
        }
    }
    // Multipliers: Σ m_k (g_k, gt_k) = −(0, …, 0, 1), i.e. Jᵀ m = −e_t; where Newton
    // stalled too (their signs tell the caller which member pulls the wrong way).
    if !small::factor(&mut jac[..n * n], n, &mut piv) {
        return false;
    }
    let mut m = [0.0; MAXM];
    m[D] = -1.0;
    if !small::solve_transposed(&jac[..n * n], n, &piv, &mut m[..n]) {
        return false;
    }
    st.mult[..n].copy_from_slice(&m[..n]);
    converged || res <= NEWTON_STALL_TOL
}
