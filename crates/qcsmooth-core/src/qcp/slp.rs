//! Sequential linear programming in a trust region (the minimax method of Madsen): a local
//! method for F(x) = max_i q_i(x) inside the halfspaces, for families that are not
//! quasi-convex (the local criteria) and as a fast local polish.
//!
//! Each iteration linearises every piece at the current point x and solves the small linear
//! program
//!
//! `min τ  s.t.  q_i(x) + ∇q_i(x)·d ≤ F(x) + τ,  a_j·(x + d) ≤ b_j,  |d|_∞ ≤ Δ`
//!
//! in the D + 1 unknowns (d, τ) (`lp_min_last`, an active-set method on the projected
//! objective). The LP predicts the decrease −τ; the step is taken when the true max falls by
//! at least a hundredth of it, and the trust radius Δ grows after a good prediction and shrinks
//! after a poor one. Where D + 1 pieces are active at the optimum with independent gradients
//! (the usual case for the max of many pieces) the iteration converges quadratically. Where
//! fewer are, curvature decides the optimum and the LP's step runs into the box: there the
//! Newton step on the LP's active set (`newton_step`, the second-order stage of the
//! Hald–Madsen method) is tried first. The method stops when the predicted decrease is below
//! the tolerance (then the LP's multipliers are a KKT certificate of a stationary point: 0 in
//! the hull of the active gradients plus the cone of the tight walls), when Δ has collapsed, or
//! at the iteration cap; on request (`SlpOptions::finish`, `near`) also after a step whose
//! predicted decrease is nearly that small, judged by the values alone, or on reaching a given
//! point's neighbourhood without being below its level.
//!
//! Each LP is solved by rounds: over the largest pieces and the box first, then again with
//! every piece and wall that solution violates, until none is. That is the optimum of the LP
//! over all of them, each round over a dozen rows even on stars of hundreds of pieces.
//! Steps that leave a wall by rounding (along a tight wall) are projected back inside.

use super::certificate::Solution;
use super::{Family, Halfspace, MAX_DIM};
use smallvec::SmallVec;

/// Documented agreement of [`solve_slp`] (default options) with the LP-type drivers on the
/// level t of quasi-convex programs, relative to 1 + |t| (where fewer than d + 1 pieces are
/// active the method ends at the iteration cap or the collapsed radius, slightly above).
pub const SLP_AGREEMENT: f64 = 1e-6;

/// Largest LP dimension (d and τ).
const NM: usize = MAX_DIM + 1;

/// Options of [`solve_slp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlpOptions {
    /// Iteration cap (LP solves).
    pub max_iters: usize,
    /// The method stops when the predicted decrease is at most `tol` (1 + |F|).
    pub tol: f64,
    /// First trust radius (∞-norm, local frame).
    pub radius: f64,
    /// Largest trust radius.
    pub radius_max: f64,
    /// When an LP predicts a decrease below `finish` times the stopping threshold and its
    /// step stays inside the box, the step's point is judged by the values alone and, when
    /// taken, ends the method (the next LP would almost always find it stationary: its
    /// gradients are not computed); 0 never.
    pub finish: f64,
    /// (p, r, t): the method also ends at an accepted point within r of p (∞-norm, the
    /// first D coordinates) whose max is at least t: a run from another start that reaches
    /// an earlier run's result p of level t is in its basin and will not end below it.
    pub near: Option<([f64; MAX_DIM], f64, f64)>,
    /// The last iteration's LP (the `max_iters`-th) is solved for its support alone: its step
    /// is neither evaluated nor taken (a caller that only wants an active set to start
    /// another solver from).
    pub support_only_last: bool,
}

impl SlpOptions {
    /// Whether `near` ends the method at x, of max `fm`.
    #[inline]
    fn ends_near<const D: usize>(&self, x: &[f64; D], fm: f64) -> bool {
        match &self.near {
            Some((p, r, t)) => fm >= *t && (0..D).all(|c| (x[c] - p[c]).abs() <= *r),
            None => false,
        }
    }
}

impl Default for SlpOptions {
    fn default() -> Self {
        SlpOptions {
            max_iters: 60,
            tol: 1e-12,
            radius: 0.25,
            radius_max: 1.0,
            finish: 0.0,
            near: None,
            support_only_last: false,
        }
    }
}

/// What an LP row stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tag {
    Piece(usize),
    Wall(usize),
    Bound,
}

/// Reusable storage of [`solve_slp_in`].
#[derive(Clone, Debug, Default)]
pub struct SlpWorkspace<const D: usize> {
    vals: Vec<f64>,
    grads: Vec<[f64; D]>,
    rows: Vec<[f64; NM]>,
    rhs: Vec<f64>,
    tags: Vec<Tag>,
    scale: Vec<f64>,
    /// Values and gradients at the trial point.
    tvals: Vec<f64>,
    tgrads: Vec<[f64; D]>,
    /// A spare solution for callers that run several solves and keep the best (its vectors'
    /// storage reused from call to call).
    pub spare: Option<Solution<D>>,
}

/// The result of [`lp_min_last`]: the working set at the end (row ids) and its multipliers.
struct LpOut {
    set: [usize; NM],
    lam: [f64; NM],
    k: usize,
    optimal: bool,
}

/// Cholesky solve of the k × k SPD system `g` y = b in place (`false` when not positive).
fn chol_solve(g: &mut [[f64; NM]; NM], b: &mut [f64; NM], k: usize) -> bool {
    for j in 0..k {
        let mut s = g[j][j];
        for p in 0..j {
            s -= g[j][p] * g[j][p];
        }
        // (unit rows: a pivot this small means a nearly dependent working set)
        if !(s > 1e-12) {
            return false;
        }
        let l = s.sqrt();
        g[j][j] = l;
        for i in j + 1..k {
            let mut s = g[i][j];
            for p in 0..j {
                s -= g[i][p] * g[j][p];
            }
            g[i][j] = s / l;
        }
    }
    for i in 0..k {
        let mut s = b[i];
        for p in 0..i {
            s -= g[i][p] * b[p];
        }
        b[i] = s / g[i][i];
    }
    for i in (0..k).rev() {
        let mut s = b[i];
        for p in i + 1..k {
            s -= g[p][i] * b[p];
        }
        b[i] = s / g[i][i];
    }
    true
}

#[inline]
fn dotn(a: &[f64; NM], b: &[f64; NM], n: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        s += a[i] * b[i];
    }
    s
}

/// Minimises z_{n−1} subject to rows·z ≤ rhs (rows of unit length) from the feasible z, row
/// `start` tight there: each step moves along the objective's negative gradient
/// projected on the working set's null space to the first blocking row, which joins the set;
/// when the projection vanishes, the set's multipliers decide (all nonnegative: optimal; else
/// the most negative row leaves). z stays feasible throughout; `optimal` is false at the
/// iteration cap or on a numerical failure (z is then a feasible improvement).
fn lp_min_last<const D: usize>(rows: &[[f64; NM]], rhs: &[f64], z: &mut [f64; NM], start: usize) -> LpOut {
    let n = D + 1;
    let mut out = LpOut { set: [0; NM], lam: [0.0; NM], k: 1, optimal: false };
    out.set[0] = start;
    for _ in 0..(6 * n + 12) {
        let k = out.k;
        // λ minimises |c + A_Wᵀ λ| (c = e_{n−1}): (A_W A_Wᵀ) λ = −A_W c.
        let mut g = [[0.0; NM]; NM];
        let mut lam = [0.0; NM];
        for i in 0..k {
            for j in 0..=i {
                g[i][j] = dotn(&rows[out.set[i]], &rows[out.set[j]], n);
                g[j][i] = g[i][j];
            }
            lam[i] = -rows[out.set[i]][n - 1];
        }
        if !chol_solve(&mut g, &mut lam, k) {
            return out;
        }
        let mut p = [0.0; NM];
        p[n - 1] = -1.0;
        for i in 0..k {
            let r = &rows[out.set[i]];
            for c in 0..n {
                p[c] -= lam[i] * r[c];
            }
        }
        let pn = dotn(&p, &p, n).sqrt();
        if pn <= 1e-11 {
            out.lam = lam;
            let (mut imin, mut lmin) = (0, f64::INFINITY);
            for i in 0..k {
                if lam[i] < lmin {
                    lmin = lam[i];
                    imin = i;
                }
            }
            if lmin >= -1e-12 {
                out.optimal = true;
                return out;
            }
            for i in imin..k - 1 {
                out.set[i] = out.set[i + 1];
            }
            out.k -= 1;
            if out.k == 0 {
                return out;
            }
            continue;
        }
        if k == n {
            // (a full set leaves no direction: rounding)
            return out;
        }
        let mut alpha = f64::INFINITY;
        let mut block = usize::MAX;
        for (i, r) in rows.iter().enumerate() {
            let rate = dotn(r, &p, n);
            if rate > 1e-9 * pn && !out.set[..k].contains(&i) {
                let s = (rhs[i] - dotn(r, z, n)).max(0.0) / rate;
                if s < alpha {
                    alpha = s;
                    block = i;
                }
            }
        }
        if block == usize::MAX {
            return out;
        }
        for c in 0..n {
            z[c] += alpha * p[c];
        }
        out.set[k] = block;
        out.k += 1;
    }
    out
}

/// How many saddles of the max one run steps off (`negative_curvature`).
const MAX_ESCAPES: usize = 3;

/// The steps tried along a direction of negative curvature, each both ways: the first trust
/// radius, then an eighth of the last.
const ESCAPE_STEPS: usize = 3;

/// The max of the families at x when it is below `cap` (`None` otherwise or outside a
/// domain), the active pieces of `act` tried first: a probe that fails usually costs a few
/// values.
fn max_below<const D: usize, F: Family<D>>(
    fams: &[F],
    x: &[f64; D],
    cap: f64,
    act: &[(Tag, f64)],
) -> Option<f64> {
    for &(tag, _) in act {
        if let Tag::Piece(i) = tag {
            if !(fams[i].value(x) < cap) {
                return None;
            }
        }
    }
    let mut m = f64::NEG_INFINITY;
    for f in fams {
        let v = f.value(x);
        if !(v < cap) {
            return None;
        }
        m = m.max(v);
    }
    Some(m)
}

/// How many pieces, beyond the largest, the first LP round of an iteration takes (the
/// largest values).
const FIRST_ROWS: usize = 6;

/// The Newton step on an active set of pieces and walls (`act`: tag and multiplier, pieces in
/// units of q): d, τ and new multipliers solving
///
/// `H d + Σ λ_i ∇q_i + Σ μ_j a_j = 0,  Σ λ_i = 1,  q_i + ∇q_i·d = F + τ,  a_j·d = b_j − a_j·x`
///
/// with H = Σ λ_i ∇²q_i (the families' Hessians, else central differences of their
/// gradients): the step that makes the active pieces equal and stationary to second order.
/// `None` when the system is singular, a multiplier is negative (the set is not the optimum's)
/// or the step is longer than `radius`.
#[allow(clippy::too_many_arguments)]
fn newton_step<const D: usize, F: Family<D>>(
    fams: &[F],
    hs: &[Halfspace<D>],
    x: &[f64; D],
    fm: f64,
    vals: &[f64],
    grads: &[[f64; D]],
    act: &[(Tag, f64)],
    radius: f64,
) -> Option<[f64; D]> {
    let k = act.len();
    let m = D + 1 + k;
    if k == 0 || m > super::small::MAXM || !act.iter().any(|a| matches!(a.0, Tag::Piece(_))) {
        return None;
    }
    let h = lagrangian_hessian(fams, x, act)?;
    let mut a = [0.0; super::small::MAXM * super::small::MAXM];
    let mut b = [0.0; super::small::MAXM];
    for r in 0..D {
        for c in 0..D {
            a[r * m + c] = h[r][c];
        }
    }
    for (i, &(tag, _)) in act.iter().enumerate() {
        let col = D + 1 + i;
        let row = D + 1 + i;
        let (g, rhs, piece) = match tag {
            Tag::Piece(p) => (grads[p], fm - vals[p], true),
            Tag::Wall(j) => (hs[j].a, (-hs[j].violation(x)).max(0.0), false),
            Tag::Bound => return None,
        };
        for r in 0..D {
            a[r * m + col] = g[r];
            a[row * m + r] = g[r];
        }
        if piece {
            a[D * m + col] = 1.0;
            a[row * m + D] = -1.0;
        }
        b[row] = rhs;
    }
    b[D] = 1.0;
    let mut piv = [0usize; super::small::MAXM];
    if !super::small::factor(&mut a[..m * m], m, &mut piv)
        || !super::small::solve(&a[..m * m], m, &piv, &mut b)
    {
        return None;
    }
    if b[D + 1..m].iter().any(|&l| !(l >= -1e-12)) {
        return None;
    }
    let mut d = [0.0; D];
    d.copy_from_slice(&b[..D]);
    (d.iter().all(|c| c.abs() <= radius)).then_some(d)
}

/// H = Σ λ_i ∇²q_i over the pieces of `act` (the families' Hessians, else central
/// differences of their gradients); `None` where a difference leaves a domain.
fn lagrangian_hessian<const D: usize, F: Family<D>>(
    fams: &[F],
    x: &[f64; D],
    act: &[(Tag, f64)],
) -> Option<[[f64; D]; D]> {
    let mut h = [[0.0; D]; D];
    for &(tag, lam) in act {
        let Tag::Piece(i) = tag else { continue };
        if !(lam > 0.0) {
            continue;
        }
        let hi = match fams[i].hess(x) {
            Some(hi) => hi,
            None => {
                let mut hi = [[0.0; D]; D];
                let step = 1e-5;
                for c in 0..D {
                    let (mut xp, mut xm) = (*x, *x);
                    xp[c] += step;
                    xm[c] -= step;
                    let (vp, gp) = fams[i].value_grad(&xp);
                    let (vm, gm) = fams[i].value_grad(&xm);
                    if !(vp.is_finite() && vm.is_finite()) {
                        return None;
                    }
                    for r in 0..D {
                        hi[r][c] = (gp[r] - gm[r]) / (2.0 * step);
                    }
                }
                for r in 0..D {
                    for c in 0..r {
                        let a = 0.5 * (hi[r][c] + hi[c][r]);
                        hi[r][c] = a;
                        hi[c][r] = a;
                    }
                }
                hi
            }
        };
        for r in 0..D {
            for c in 0..D {
                h[r][c] += lam * hi[r][c];
            }
        }
    }
    Some(h)
}

/// At a stationary point whose active set (`act`) fixes fewer than D directions, the max is
/// flat to first order along the others (the active pieces change alike, the tight walls not
/// at all); where the pieces are not convex it may fall along one of them to second order (a
/// saddle of the max, which no first-order method leaves). Returns the direction of most
/// negative curvature of H = Σ λ_i ∇²q_i in that subspace among its basis vectors and their
/// pairwise sums and differences (unit length), when that curvature is negative.
fn negative_curvature<const D: usize, F: Family<D>>(
    fams: &[F],
    hs: &[Halfspace<D>],
    x: &[f64; D],
    grads: &[[f64; D]],
    act: &[(Tag, f64)],
) -> Option<[f64; D]> {
    // the directions the active set fixes: differences of active gradients, tight walls
    let mut fixed: SmallVec<[[f64; D]; NM]> = SmallVec::new();
    let mut g0: Option<[f64; D]> = None;
    for &(tag, _) in act {
        match tag {
            Tag::Piece(i) => match g0 {
                None => g0 = Some(grads[i]),
                Some(g) => fixed.push(std::array::from_fn(|c| grads[i][c] - g[c])),
            },
            Tag::Wall(j) => fixed.push(hs[j].a),
            Tag::Bound => {}
        }
    }
    // orthonormal basis of the fixed directions, then of the rest (Gram–Schmidt)
    let mut basis: SmallVec<[[f64; D]; NM]> = SmallVec::new();
    let mut free: SmallVec<[[f64; D]; NM]> = SmallVec::new();
    let unit = |k: usize| -> [f64; D] { std::array::from_fn(|c| if c == k { 1.0 } else { 0.0 }) };
    for (n, v) in fixed.iter().copied().chain((0..D).map(unit)).enumerate() {
        let mut u = v;
        for b in &basis {
            let p = crate::geom::dot(u, *b);
            for c in 0..D {
                u[c] -= p * b[c];
            }
        }
        let nu = crate::geom::norm(u);
        let scale = crate::geom::norm(v);
        if nu > 1e-8 * scale.max(1e-300) {
            let u = u.map(|c| c / nu);
            basis.push(u);
            if n >= fixed.len() {
                free.push(u);
            }
        }
    }
    if free.is_empty() {
        return None;
    }
    let h = lagrangian_hessian(fams, x, act)?;
    let curv = |u: &[f64; D]| {
        let mut s = 0.0;
        for r in 0..D {
            for c in 0..D {
                s += u[r] * h[r][c] * u[c];
            }
        }
        s
    };
    let mut best: Option<(f64, [f64; D])> = None;
    let mut consider = |u: [f64; D]| {
        let nu = crate::geom::norm(u);
        if nu > 0.0 {
            let u = u.map(|c| c / nu);
            let k = curv(&u);
            if best.is_none_or(|b| k < b.0) {
                best = Some((k, u));
            }
        }
    };
    for i in 0..free.len() {
        consider(free[i]);
        for j in i + 1..free.len() {
            consider(std::array::from_fn(|c| free[i][c] + free[j][c]));
            consider(std::array::from_fn(|c| free[i][c] - free[j][c]));
        }
    }
    best.filter(|b| b.0 < 0.0).map(|b| b.1)
}

/// Moves x back inside the halfspaces it leaves by rounding (a step along a tight wall):
/// each violated one projects x onto its inner side, a few times; `false` when x is still
/// outside (then more than rounding is wrong).
fn pull_inside<const D: usize>(hs: &[Halfspace<D>], x: &mut [f64; D]) -> bool {
    for _ in 0..4 {
        let mut clean = true;
        for h in hs {
            let v = h.violation(x);
            if v > 0.0 {
                clean = false;
                let aa = crate::geom::dot(h.a, h.a);
                if !(aa > 0.0) || v > 1e-9 * aa.sqrt() {
                    return false;
                }
                let f = (v / aa) * (1.0 + 1e-6) + f64::EPSILON / aa.sqrt();
                for c in 0..D {
                    x[c] -= f * h.a[c];
                }
            }
        }
        if clean {
            return true;
        }
    }
    hs.iter().all(|h| h.violation(x) <= 0.0)
}

/// Every family's value and gradient at x (`None` when one is outside its domain).
fn eval_all<const D: usize, F: Family<D>>(
    fams: &[F],
    x: &[f64; D],
    vals: &mut Vec<f64>,
    grads: &mut Vec<[f64; D]>,
) -> Option<f64> {
    F::value_grad_all(fams, x, vals, grads)
}

/// [`solve_slp_in`] with a fresh workspace.
pub fn solve_slp<const D: usize, F: Family<D>>(
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &SlpOptions,
) -> Solution<D> {
    let mut ws = SlpWorkspace::default();
    let mut sol = Solution::empty(x0);
    solve_slp_in(&mut ws, families, halfspaces, x0, opts, &mut sol);
    sol
}

/// Minimises max_i q_i over the halfspaces from x0 (inside them) by sequential linear
/// programming in a trust region (module docs), into `sol`: the point, its max, the last LP's
/// support as basis and multipliers (`pivots`: accepted steps; `basis_calls`: LP solves).
/// `Optimal` when the method ended stationary (the support is then a KKT certificate, of a
/// global optimum for quasi-convex families), `Approximate` otherwise. Deterministic.
pub fn solve_slp_in<const D: usize, F: Family<D>>(
    ws: &mut SlpWorkspace<D>,
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &SlpOptions,
    sol: &mut Solution<D>,
) {
    sol.reset(x0);
    let inside = x0.iter().all(|v| v.is_finite()) && halfspaces.iter().all(|h| h.violation(&x0) <= 0.0);
    let SlpWorkspace { vals, grads, rows, rhs, tags, scale, tvals, tgrads, .. } = ws;
    let fm = if inside { eval_all(families, &x0, vals, grads) } else { None };
    let Some(mut fm) = fm.filter(|_| !families.is_empty()) else {
        sol.t = families.iter().map(|f| f.value(&x0)).fold(f64::NEG_INFINITY, f64::max);
        return;
    };
    let n = D + 1;
    let mut x = x0;
    let mut delta = opts.radius;
    let mut support = LpOut { set: [0; NM], lam: [0.0; NM], k: 0, optimal: false };
    let mut support_tags = [Tag::Bound; NM];
    let mut stationary = false;
    let mut escapes = 0;
    while sol.basis_calls < opts.max_iters {
        sol.basis_calls += 1;
        // The LP by rounds: first over the start piece (a largest one), the FIRST_ROWS pieces
        // nearest the max and the box, then again with every piece and wall the solution
        // violates, until none is: the optimum of the full LP, each round over a few rows.
        rows.clear();
        rhs.clear();
        tags.clear();
        scale.clear();
        let start = (0..vals.len()).find(|&i| vals[i] == fm).unwrap_or(0);
        // (the FIRST_ROWS largest values but the start's, by insertion: ties to the lower id)
        let mut top = [usize::MAX; FIRST_ROWS];
        let mut ntop = 0;
        for i in 0..vals.len() {
            if i == start || (ntop == FIRST_ROWS && !(vals[i] > vals[top[ntop - 1]])) {
                continue;
            }
            let mut k = ntop.min(FIRST_ROWS - 1);
            while k > 0 && vals[i] > vals[top[k - 1]] {
                top[k] = top[k - 1];
                k -= 1;
            }
            top[k] = i;
            ntop = (ntop + 1).min(FIRST_ROWS);
        }
        for c in 0..D {
            for sgn in [1.0, -1.0] {
                let mut r = [0.0; NM];
                r[c] = sgn;
                rows.push(r);
                rhs.push(delta);
                tags.push(Tag::Bound);
                scale.push(1.0);
            }
        }
        let first = rows.len();
        let push_piece = |i: usize,
                          rows: &mut Vec<[f64; NM]>,
                          rhs: &mut Vec<f64>,
                          tags: &mut Vec<Tag>,
                          scale: &mut Vec<f64>| {
            let mut r = [0.0; NM];
            r[..D].copy_from_slice(&grads[i]);
            r[D] = -1.0;
            let s = dotn(&r, &r, n).sqrt();
            for c in r.iter_mut().take(n) {
                *c /= s;
            }
            rows.push(r);
            rhs.push((fm - vals[i]) / s);
            tags.push(Tag::Piece(i));
            scale.push(s);
        };
        push_piece(start, rows, rhs, tags, scale);
        for &i in &top[..ntop] {
            push_piece(i, rows, rhs, tags, scale);
        }
        let mut lp;
        let mut z;
        loop {
            z = [0.0; NM];
            lp = lp_min_last::<D>(rows, rhs, &mut z, first);
            if !lp.optimal {
                break;
            }
            let m0 = rows.len();
            let d: &[f64] = &z[..D];
            for i in 0..vals.len() {
                let mut v = vals[i] - fm - z[D];
                for c in 0..D {
                    v += grads[i][c] * d[c];
                }
                if v > 1e-13 * (1.0 + fm.abs()) && !tags.contains(&Tag::Piece(i)) {
                    push_piece(i, rows, rhs, tags, scale);
                }
            }
            for (j, h) in halfspaces.iter().enumerate() {
                let mut v = h.violation(&x);
                for c in 0..D {
                    v += h.a[c] * d[c];
                }
                // (v > 1e-13 |a| needs v > 0: the norm only then)
                if !(v > 0.0) {
                    continue;
                }
                let na = crate::geom::norm(h.a);
                if v > 1e-13 * na && !tags.contains(&Tag::Wall(j)) {
                    let mut r = [0.0; NM];
                    for c in 0..D {
                        r[c] = h.a[c] / na;
                    }
                    rows.push(r);
                    rhs.push((-h.violation(&x)).max(0.0) / na);
                    tags.push(Tag::Wall(j));
                    scale.push(na);
                }
            }
            if rows.len() == m0 {
                break;
            }
        }
        let pred = -z[D];
        support.k = lp.k;
        support.set = lp.set;
        support.lam = lp.lam;
        support.optimal = lp.optimal;
        for i in 0..lp.k {
            support_tags[i] = tags[lp.set[i]];
        }
        for i in 0..lp.k {
            support.lam[i] /= scale[lp.set[i]];
        }
        if opts.support_only_last && sol.basis_calls == opts.max_iters && pred >= 0.0 {
            // (the caller wants this LP's support, not its step)
            break;
        }
        if !(pred >= 0.0) {
            // (the LP went wrong by rounding: a smaller box is a better-conditioned LP)
            delta *= 0.25;
            if !(delta > 1e-13) {
                break;
            }
            continue;
        }
        if pred <= opts.tol * (1.0 + fm.abs()) {
            // Stationary. Where the active set leaves directions free and the max curves
            // down along one (a saddle), step along it, both ways, and go on from the
            // better point when it is lower.
            if lp.optimal && escapes < MAX_ESCAPES {
                let act: SmallVec<[(Tag, f64); NM]> = (0..lp.k)
                    .map(|i| (support_tags[i], support.lam[i]))
                    .filter(|a| a.0 != Tag::Bound)
                    .collect();
                if let Some(u) = negative_curvature(families, halfspaces, &x, grads, &act) {
                    escapes += 1;
                    let mut found = None;
                    let mut h = opts.radius;
                    let below = fm - opts.tol * (1.0 + fm.abs());
                    for _ in 0..ESCAPE_STEPS {
                        for sgn in [1.0, -1.0] {
                            let mut xe = x;
                            for c in 0..D {
                                xe[c] += sgn * h * u[c];
                            }
                            let cap = found.as_ref().map_or(below, |f: &(f64, [f64; D])| f.0);
                            if pull_inside(halfspaces, &mut xe) {
                                if let Some(m) = max_below(families, &xe, cap, &act) {
                                    found = Some((m, xe));
                                }
                            }
                        }
                        if found.is_some() {
                            break;
                        }
                        h *= 0.125;
                    }
                    if let Some((_, xe)) = found {
                        if let Some(m) = eval_all(families, &xe, vals, grads).filter(|&m| m < fm) {
                            x = xe;
                            fm = m;
                            sol.pivots += 1;
                            delta = delta.max(h * 4.0).min(opts.radius_max);
                            continue;
                        }
                        let _ = eval_all(families, &x, vals, grads);
                    }
                }
            }
            stationary = lp.optimal;
            break;
        }
        // Where the box binds, curvature limits the step: first try the Newton step on the
        // LP's active set, taken when it lowers the max.
        let bound_binds = (0..lp.k).any(|i| tags[lp.set[i]] == Tag::Bound);
        if bound_binds && lp.optimal {
            let act: SmallVec<[(Tag, f64); NM]> =
                (0..lp.k).map(|i| (support_tags[i], support.lam[i])).filter(|a| a.0 != Tag::Bound).collect();
            if let Some(dn) = newton_step(families, halfspaces, &x, fm, vals, grads, &act, opts.radius_max) {
                let mut xn = x;
                for c in 0..D {
                    xn[c] += dn[c];
                }
                // (the active pieces first: a rejected Newton step usually ends there)
                let below = |xn: &[f64; D]| {
                    act.iter().all(|a| match a.0 {
                        Tag::Piece(p) => families[p].value(xn) < fm,
                        _ => true,
                    })
                };
                if pull_inside(halfspaces, &mut xn) && below(&xn) {
                    if let Some(m) = eval_all(families, &xn, tvals, tgrads).filter(|&m| m < fm) {
                        std::mem::swap(vals, tvals);
                        std::mem::swap(grads, tgrads);
                        x = xn;
                        fm = m;
                        sol.pivots += 1;
                        if opts.ends_near(&x, fm) {
                            break;
                        }
                        delta = delta.max(dn.iter().fold(0.0f64, |m, c| m.max(c.abs()))).min(opts.radius_max);
                        continue;
                    }
                }
            }
        }
        let mut d = [0.0; D];
        d.copy_from_slice(&z[..D]);
        let mut xt = x;
        for c in 0..D {
            xt[c] += d[c];
        }
        let ok = pull_inside(halfspaces, &mut xt);
        let dn = d.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let mut fnew = f64::NEG_INFINITY;
        if ok {
            // the pieces the LP found active first: a rejected trial usually ends there
            for i in 0..lp.k {
                if let Tag::Piece(p) = tags[lp.set[i]] {
                    let v = families[p].value(&xt);
                    fnew = fnew.max(if v.is_finite() { v } else { f64::INFINITY });
                }
            }
            if fnew < fm && !bound_binds && pred <= opts.finish * opts.tol * (1.0 + fm.abs()) {
                // a last step: its values only, and the method ends when it is taken
                let m = F::max_value(families, &xt, f64::NEG_INFINITY);
                if m < fm && (fm - m) / pred > 1e-2 {
                    x = xt;
                    fm = m;
                    sol.pivots += 1;
                    break;
                }
                fnew = if m < fm { m } else { f64::INFINITY };
            } else if fnew < fm {
                // then every piece with its gradient (kept when the step is taken)
                fnew = match eval_all(families, &xt, tvals, tgrads) {
                    Some(m) if m < fm => m,
                    _ => f64::INFINITY,
                };
            }
        }
        let rho = if ok { (fm - fnew) / pred } else { f64::NEG_INFINITY };
        if rho > 1e-2 {
            std::mem::swap(vals, tvals);
            std::mem::swap(grads, tgrads);
            x = xt;
            fm = fnew;
            sol.pivots += 1;
            if opts.ends_near(&x, fm) {
                break;
            }
        }
        if rho < 0.25 {
            delta = (0.25 * dn).min(delta);
        } else if rho > 0.75 {
            delta = (2.0 * dn).max(delta).min(opts.radius_max);
        }
        if !(delta > 1e-13) {
            break;
        }
    }
    sol.x = x;
    sol.t = fm;
    let (mut fam, mut wal) = ([(0, 0.0); NM], [(0, 0.0); NM]);
    let (mut nf, mut nw) = (0, 0);
    for i in 0..support.k {
        match support_tags[i] {
            Tag::Piece(p) => {
                fam[nf] = (p, support.lam[i]);
                nf += 1;
            }
            Tag::Wall(j) => {
                wal[nw] = (j, support.lam[i]);
                nw += 1;
            }
            Tag::Bound => {}
        }
    }
    sol.set_support(&mut fam[..nf], &mut wal[..nw], stationary);
}
