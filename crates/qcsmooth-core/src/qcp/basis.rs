//! Basis computation of the LP-type drivers (paper, section 2: "finding the solution of a
//! subproblem of constant size").
//!
//! Given the current basis B (at most d+1 families, optimum (x_B, t_B)) and a violated family
//! j, find a basis of C = B + {j}: the optimum of
//! `min t + (PROX_WEIGHT/2)|x - x0|^2  s.t.  g_i(x, t) <= 0 (i in C), a . x <= b, t >= floor`.
//!
//! 1. **Newton on KKT systems over subsets** S of C containing j, warm-started at x_B: first
//!    the working set predicted by a dual simplex step of the linearisation at x_B (B + {j}
//!    when there is room, else B + {j} minus the member leaving by the ratio test), then all
//!    subsets smallest first. All members of S are treated as active (equalities); the
//!    halfspaces (and the floor, a halfspace of (x, t)-space) are handled by a primal active
//!    set: a Newton step blocked by a halfspace stops on it and adds it (one in, one out when
//!    the working set is full), a halfspace whose multiplier turns negative leaves. When
//!    |S| + #halfspaces = d+1 the point is a vertex: the step comes from the constraints alone
//!    (a (d+1) x (d+1) solve) and the multipliers from the transposed system; otherwise the
//!    Lagrangian Hessian enters (from the fractional form, `Family::hess`, or central
//!    differences of the gradient): exact close to convergence, before that a convex model
//!    without the t-x cross terms of the fractional forms (a Dinkelbach-type step), and a
//!    plain metric when both fail. Steps are globalised by a line search on an exact-penalty
//!    merit with t reset to the level of the new x (as Dinkelbach's method does), which keeps
//!    Newton from climbing from poor starts. A subset is accepted only if Newton converged,
//!    every multiplier is nonnegative, t did not fall below t_B, and every family of C holds
//!    at the new point; by the KKT sufficiency of quasi-convex programs (see
//!    [`super::certificate`]) such a point is the optimum of C.
//! 2. **Fallback**: first the primal method of [`super::descent`] on C alone (it ends at the
//!    optimum of C up to ~1e-9 with its support: the eps-active families and walls), polished
//!    by Newton on that support, then on the near-active subsets. Should that fail: bracket t
//!    between t_B (a lower bound: B is a subset of C) and the level of x_B for C, bisect with a
//!    convex feasibility test (minimise max_i (n_i - t d_i) / d_i(x_B), resp. max_i q_i - t,
//!    over the halfspaces by the nonsmooth descent; feasible as soon as the max is <= 0), then
//!    polish with Newton on the near-active subsets of the last feasible point. If that fails
//!    too the pivot is refused: nothing unverified is ever accepted.

use super::descent::{descend, DescWs, Pieces};
use super::small;
use super::{
    Family, Halfspace, LEVEL_TOL, MAX_DIM, MULTIPLIER_TOL, NEWTON_STALL_TOL, NEWTON_TOL, PROX_WEIGHT,
    VIOLATION_TOL,
};
use crate::geom::{dot, norm, solve_dense};

/// Largest working set: d+1 constraints.
pub(crate) const MAXB: usize = MAX_DIM + 1;
/// Largest KKT system: x, t, and d+1 multipliers.
const MAXN: usize = 2 * MAX_DIM + 2;
/// Id of the floor t >= floor among the halfspace ids of a working set.
pub(crate) const FLOOR: usize = usize::MAX - 1;
/// Newton iterations (including working-set changes) per subset.
const NEWTON_MAX_ITERS: usize = 40;
/// Bisection of the fallback stops when the bracket is narrower than BISECT_TOL (1 + |t|).
const BISECT_TOL: f64 = 1e-8;
/// Families within POLISH_BAND (1 + |t|) of the fallback's level (halfspaces within
/// POLISH_BAND as a distance; wide: near a tangency the values differ like the square root of
/// the bisection's bracket) are candidates for the Newton polish.
const POLISH_BAND: f64 = 1e-3;
/// Scaled KKT residual below which Newton uses the exact Hessian of the Lagrangian (before:
/// the convex model without the t-x cross terms, a Dinkelbach-type step that decreases t).
const EXACT_SWITCH: f64 = 1e-3;
/// Relative curvature of the Lagrangian below which a direction of the optimal set counts as
/// flat (a tie) in [`tie_step`].
const TIE_CURVATURE: f64 = 1e-9;
/// Relative rounding noise of the merit function (changes below it are not progress).
const MERIT_NOISE: f64 = 1e-14;
/// Levenberg-Marquardt damping (relative to the Hessian's diagonal) of [`debias`].
const DEBIAS_DAMPING: f64 = 1e-10;
/// Iteration cap of the primal method in the fallback's first stage.
const FALLBACK_DESCENT_ITERS: usize = 400;
/// Iteration cap of one feasibility test of the fallback.
const FEAS_MAX_ITERS: usize = 100;

/// Reusable scratch space of the solvers (no allocation once warm).
#[derive(Debug, Default)]
pub struct Workspace<const D: usize> {
    /// Move-to-front order of the reference driver.
    pub(crate) order: Vec<usize>,
    /// The caller's halfspaces followed by the faces of the bounding box.
    pub(crate) hs: Vec<Halfspace<D>>,
    /// Scratch of the nonsmooth descent.
    pub(crate) desc: DescWs<D>,
}

impl<const D: usize> Workspace<D> {
    /// An empty workspace.
    pub fn new() -> Self {
        Workspace { order: Vec::new(), hs: Vec::new(), desc: DescWs::default() }
    }
}

/// One program: families, halfspaces (the caller's, then the bounding box's faces), the
/// reference point of the tie-break and the floor.
pub(crate) struct Problem<'a, const D: usize, F> {
    pub fams: &'a [F],
    pub hs: &'a [Halfspace<D>],
    pub x0: [f64; D],
    pub floor: f64,
}

/// A verified basis: families with multipliers, tight halfspaces (maybe the floor) and the
/// subproblem's optimum.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cand<const D: usize> {
    pub f: [usize; MAXB],
    pub nf: usize,
    /// Multipliers in units of q (lambda_g times the denominator).
    pub lq: [f64; MAXB],
    pub h: [usize; MAXB],
    pub nh: usize,
    pub mu: [f64; MAXB],
    pub x: [f64; D],
    pub t: f64,
}

impl<const D: usize> Cand<D> {
    pub fn fams(&self) -> &[usize] {
        &self.f[..self.nf]
    }
    pub fn lins(&self) -> &[usize] {
        &self.h[..self.nh]
    }
    pub fn has_floor(&self) -> bool {
        self.lins().contains(&FLOOR)
    }
}

/// A family as a constraint g(x, t) <= 0, linearised at (x, t).
#[derive(Clone, Copy)]
struct Row<const D: usize> {
    g: f64,
    gx: [f64; D],
    gt: f64,
    hxx: [[f64; D]; D],
    hxt: [f64; D],
    /// g = den (q - t): 1 for the q-form, d for the fractional form.
    den: f64,
}

impl<const D: usize> Row<D> {
    const ZERO: Row<D> = Row { g: 0.0, gx: [0.0; D], gt: 0.0, hxx: [[0.0; D]; D], hxt: [0.0; D], den: 1.0 };
}

/// Central-difference Hessian of q from its gradient (families without `hess`/`fractional`).
fn fd_hess<const D: usize, F: Family<D>>(f: &F, x: &[f64; D]) -> [[f64; D]; D] {
    let mut m = [[0.0; D]; D];
    let mut xm: f64 = 1.0;
    for v in x {
        xm = xm.max(v.abs());
    }
    let h = 1e-6 * xm;
    for c in 0..D {
        let mut xp = *x;
        let mut xn = *x;
        xp[c] += h;
        xn[c] -= h;
        let gp = f.grad(&xp);
        let gn = f.grad(&xn);
        for r in 0..D {
            m[r][c] = (gp[r] - gn[r]) / (2.0 * h);
        }
    }
    for r in 0..D {
        for c in r + 1..D {
            let s = 0.5 * (m[r][c] + m[c][r]);
            m[r][c] = s;
            m[c][r] = s;
        }
    }
    m
}

/// Evaluates family `f` as a row at (x, t) into `r` (every field written); `false` outside its
/// domain.
#[inline]
fn eval_row_into<const D: usize, F: Family<D>>(
    f: &F,
    x: &[f64; D],
    t: f64,
    hess: bool,
    r: &mut Row<D>,
) -> bool {
    if let Some(fr) = f.fractional(x) {
        if !(fr.d > 0.0) || !fr.n.is_finite() || !fr.d.is_finite() {
            return false;
        }
        r.g = fr.n - t * fr.d;
        r.gt = -fr.d;
        r.den = fr.d;
        for a in 0..D {
            r.gx[a] = fr.gn[a] - t * fr.gd[a];
            r.hxt[a] = -fr.gd[a];
        }
        for a in 0..D {
            for b in 0..D {
                r.hxx[a][b] = if hess { fr.hn[a][b] - t * fr.hd[a][b] } else { 0.0 };
            }
        }
        true
    } else {
        let q = f.value(x);
        if !q.is_finite() {
            return false;
        }
        let gx = f.grad(x);
        if !gx.iter().all(|v| v.is_finite()) {
            return false;
        }
        r.g = q - t;
        r.gx = gx;
        r.gt = -1.0;
        r.den = 1.0;
        r.hxt = [0.0; D];
        r.hxx = if hess { f.hess(x).unwrap_or_else(|| fd_hess(f, x)) } else { [[0.0; D]; D] };
        true
    }
}

#[inline]
fn eval_row<const D: usize, F: Family<D>>(f: &F, x: &[f64; D], t: f64, hess: bool) -> Option<Row<D>> {
    let mut r = Row::ZERO;
    eval_row_into(f, x, t, hess, &mut r).then_some(r)
}

/// The linear constraint a . x + c t <= b of halfspace `id` (or the floor).
#[inline]
fn lin<const D: usize, F>(p: &Problem<D, F>, id: usize) -> ([f64; D], f64, f64) {
    if id == FLOOR {
        ([0.0; D], -1.0, -p.floor)
    } else {
        let h = &p.hs[id];
        (h.a, 0.0, h.b)
    }
}

/// Model of the Lagrangian Hessian in a Newton step.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Model {
    /// Exact second derivatives (with the t-x cross terms of fractional forms).
    Exact,
    /// Curvature of the families with positive multipliers, no cross terms.
    Convex,
    /// A multiple of the identity.
    Metric,
}

/// Newton state of one working set.
struct State<const D: usize> {
    x: [f64; D],
    t: f64,
    lg: [f64; MAXB],
    mu: [f64; MAXB],
    rows: [Row<D>; MAXB],
}

impl<const D: usize> State<D> {
    /// Takes the point, multipliers and the first `nf` rows of `o` (the others are never read).
    #[inline]
    fn copy_from(&mut self, o: &State<D>, nf: usize) {
        self.x = o.x;
        self.t = o.t;
        self.lg = o.lg;
        self.mu = o.mu;
        self.rows[..nf].copy_from_slice(&o.rows[..nf]);
    }
}

/// Scaled KKT residual: max norm of the scaled rows.
fn residual<const D: usize, F>(p: &Problem<D, F>, s: &State<D>, nf: usize, h: &[usize], rho: f64) -> f64 {
    let mut fx = [0.0; D];
    let mut scale = 1.0;
    for r in 0..D {
        fx[r] = rho * (s.x[r] - p.x0[r]);
        scale += fx[r].abs();
    }
    let mut ft = 1.0;
    for k in 0..nf {
        let row = &s.rows[k];
        for r in 0..D {
            fx[r] += s.lg[k] * row.gx[r];
        }
        ft += s.lg[k] * row.gt;
        scale += s.lg[k].abs() * (norm(row.gx) + row.gt.abs());
    }
    for (l, &id) in h.iter().enumerate() {
        let (a, c, _) = lin(p, id);
        for r in 0..D {
            fx[r] += s.mu[l] * a[r];
        }
        ft += s.mu[l] * c;
        scale += s.mu[l].abs() * (norm(a) + c.abs());
    }
    let mut mx: f64 = 0.0;
    let mut acc = |v: f64| {
        mx = mx.max(v.abs());
    };
    for r in 0..D {
        acc(fx[r] / scale);
    }
    acc(ft / scale);
    let tt = 1.0 + s.t.abs();
    for k in 0..nf {
        acc(s.rows[k].g / (s.rows[k].den * tt));
    }
    for &id in h {
        let (a, c, b) = lin(p, id);
        let v = dot(a, s.x) + c * s.t - b;
        acc(if id == FLOOR { v / tt } else { v / norm(a).max(f64::MIN_POSITIVE) });
    }
    if !mx.is_finite() {
        return f64::INFINITY;
    }
    mx
}

fn eval_rows<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    fams: &[usize],
    x: &[f64; D],
    t: f64,
    hess: bool,
    out: &mut [Row<D>; MAXB],
) -> bool {
    for (k, &i) in fams.iter().enumerate() {
        if !eval_row_into(&p.fams[i], x, t, hess, &mut out[k]) {
            return false;
        }
    }
    true
}

/// Newton on the KKT system of working set (fams as equalities, halfspaces by a primal active
/// set starting from `h_init`), from (x, t). Returns the converged, sign-checked KKT point.
pub(crate) fn newton<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    fams: &[usize],
    h_init: &[usize],
    x: [f64; D],
    t: f64,
) -> Option<Cand<D>> {
    let nf = fams.len();
    if nf == 0 || nf > D + 1 || D > MAX_DIM {
        return None;
    }
    let mut h = [0usize; MAXB];
    let mut nh = 0;
    for &id in h_init {
        if nf + nh < D + 1 && (id == FLOOR || id < p.hs.len()) && !h[..nh].contains(&id) {
            h[nh] = id;
            nh += 1;
        }
    }
    // the floor alone decides when x0 itself is below it: the optimum is (x0, floor)
    if p.floor.is_finite() && level_of(p, fams, &p.x0) <= p.floor {
        let mut c = Cand {
            f: [0; MAXB],
            nf,
            lq: [0.0; MAXB],
            h: [0; MAXB],
            nh: 1,
            mu: [0.0; MAXB],
            x: p.x0,
            t: p.floor,
        };
        c.f[..nf].copy_from_slice(fams);
        c.h[0] = FLOOR;
        c.mu[0] = 1.0;
        return Some(c);
    }
    let mut s = State { x, t, lg: [0.0; MAXB], mu: [0.0; MAXB], rows: [Row::ZERO; MAXB] };
    // the line search's trial point (its rows are written before they are read)
    let mut trial = State { x, t, lg: [0.0; MAXB], mu: [0.0; MAXB], rows: [Row::ZERO; MAXB] };
    let mut kk = [0.0; MAXN * MAXN];
    if s.t < p.floor && !h[..nh].contains(&FLOOR) {
        // start on the floor: the level of x is below it
        s.t = p.floor;
        if nf + nh > D {
            return None;
        }
        h[nh] = FLOOR;
        nh += 1;
    }
    if !eval_rows(p, fams, &s.x, s.t, nf + nh < D + 1, &mut s.rows) {
        return None;
    }
    for k in 0..nf {
        s.lg[k] = 1.0 / (nf as f64 * s.rows[k].den);
    }
    let mut prev = f64::INFINITY;
    let mut stall = 0;
    let mut drops = 0;
    let mut swaps = 0;
    let mut forced = false;
    let mut just_dropped = usize::MAX;
    let mut sticky = [0usize; MAXB];
    let mut nsticky = 0;
    for _it in 0..NEWTON_MAX_ITERS {
        let res = residual(p, &s, nf, &h[..nh], PROX_WEIGHT);
        if res > 0.5 * prev {
            stall += 1;
        } else {
            stall = 0;
        }
        prev = res;
        if res <= NEWTON_TOL || (stall >= 2 && res <= NEWTON_STALL_TOL) || forced {
            forced = false;
            // drop the halfspace with the most negative multiplier
            let mut worst = -MULTIPLIER_TOL;
            let mut wl = usize::MAX;
            for l in 0..nh {
                let (a, c, _) = lin(p, h[l]);
                let m = s.mu[l] * (norm(a) + c.abs());
                if m < worst {
                    worst = m;
                    wl = l;
                }
            }
            if wl != usize::MAX {
                if drops >= 2 * MAXB {
                    return None;
                }
                for l in wl..nh - 1 {
                    h[l] = h[l + 1];
                    s.mu[l] = s.mu[l + 1];
                }
                nh -= 1;
                drops += 1;
                if !eval_rows(p, fams, &s.x, s.t, nf + nh < D + 1, &mut s.rows) {
                    return None;
                }
                prev = f64::INFINITY;
                stall = 0;
                continue;
            }
            debias(p, fams, &mut s, &h[..nh]);
            tie_step(p, fams, &mut s, &h[..nh]);
            return finish(p, fams, &s, &h[..nh]);
        }
        let hess = nf + nh < D + 1;
        // models of the Lagrangian Hessian: exact close to convergence, the convex
        // (Dinkelbach-type) model before, and a plain metric (a projected gradient step) when
        // both fail
        let first = if !hess || res <= EXACT_SWITCH { Model::Exact } else { Model::Convex };
        let models = [first, if first == Model::Exact { Model::Convex } else { Model::Exact }, Model::Metric];
        let nmodels = if hess { 3 } else { 1 };
        let mut step = None;
        let mut drop_lin = usize::MAX;
        let mut dzf = [0.0; MAXN];
        for &model in &models[..nmodels] {
            let exact = model == Model::Exact;
            if let Some(dz) = kkt_step(p, &s, nf, &h[..nh], hess, model, PROX_WEIGHT, 0.0, &mut kk) {
                // a halfspace whose multiplier at the linearised solution is negative leaves
                // the working set before any step is taken (unless it came straight back)
                let mut worst = -MULTIPLIER_TOL;
                let mut wl = usize::MAX;
                for l in 0..nh {
                    if sticky[..nsticky].contains(&h[l]) {
                        continue;
                    }
                    let (a, c, _) = lin(p, h[l]);
                    let m = (s.mu[l] + dz[D + 1 + nf + l]) * (norm(a) + c.abs());
                    if m < worst {
                        worst = m;
                        wl = l;
                    }
                }
                if wl != usize::MAX && drops < 2 * MAXB {
                    drop_lin = wl;
                    break;
                }
                if let Some(st) =
                    line_search(p, fams, &s, &mut trial, &h[..nh], &dz, res, exact, just_dropped)
                {
                    step = Some(st);
                    dzf = dz;
                    break;
                }
            }
        }
        if drop_lin == usize::MAX && step.is_none() && just_dropped != usize::MAX && nf + nh < D + 1 {
            // every model runs straight into the halfspace just dropped: it stays
            h[nh] = just_dropped;
            s.mu[nh] = 0.0;
            nh += 1;
            if nsticky < MAXB {
                sticky[nsticky] = just_dropped;
                nsticky += 1;
            }
            just_dropped = usize::MAX;
            if !eval_rows(p, fams, &s.x, s.t, nf + nh < D + 1, &mut s.rows) {
                return None;
            }
            prev = f64::INFINITY;
            continue;
        }
        just_dropped = usize::MAX;
        if drop_lin == usize::MAX && step.is_none() && !hess && nh > 0 && drops < 2 * MAXB {
            // a vertex whose equations Newton cannot reach from here: free the halfspace
            // with the smallest multiplier and continue on the remaining working set
            let mut wl = 0;
            let mut wm = f64::INFINITY;
            for l in 0..nh {
                if s.mu[l] < wm {
                    wm = s.mu[l];
                    wl = l;
                }
            }
            drop_lin = wl;
        }
        if drop_lin != usize::MAX {
            just_dropped = h[drop_lin];
            for l in drop_lin..nh - 1 {
                h[l] = h[l + 1];
                s.mu[l] = s.mu[l + 1];
            }
            nh -= 1;
            drops += 1;
            if !eval_rows(p, fams, &s.x, s.t, nf + nh < D + 1, &mut s.rows) {
                return None;
            }
            prev = f64::INFINITY;
            continue;
        }
        let Some(block) = step else {
            // no acceptable step: at the rounding floor (or creeping along a tie set) accept
            if res <= NEWTON_STALL_TOL {
                forced = true;
                continue;
            }
            return None;
        };
        let mu_before = s.mu;
        if block != usize::MAX && nh == 0 && nf > D {
            // a vertex of families only, whose Newton step runs into a wall: the wall cannot
            // enter; go half way towards it and let Newton continue (when already on the wall
            // this working set is not the answer)
            if (0..D).all(|r| (trial.x[r] - s.x[r]).abs() <= 1e-15 * (1.0 + s.x[r].abs())) {
                return None;
            }
            let mut half = State { x: s.x, t: s.t, lg: s.lg, mu: s.mu, rows: s.rows };
            for r in 0..D {
                half.x[r] = 0.5 * (s.x[r] + trial.x[r]);
            }
            half.t = 0.5 * (s.t + trial.t);
            for k in 0..nf {
                half.lg[k] = 0.5 * (s.lg[k] + trial.lg[k]);
            }
            if swaps >= 4 * MAXB || !eval_rows(p, fams, &half.x, half.t, false, &mut half.rows) {
                return None;
            }
            swaps += 1;
            s = half;
            prev = f64::INFINITY;
            continue;
        }
        s.copy_from(&trial, nf);
        if block != usize::MAX {
            if nf + nh > D {
                // full working set blocked: swap out the halfspace whose multiplier at the
                // linearised solution is smallest (one in, one out)
                let mut worst = f64::INFINITY;
                let mut wl = usize::MAX;
                for l in 0..nh {
                    let (a, c, _) = lin(p, h[l]);
                    let full = (mu_before[l] + dzf[D + 1 + nf + l]) * (norm(a) + c.abs());
                    if full < worst {
                        worst = full;
                        wl = l;
                    }
                }
                if wl == usize::MAX || swaps >= 2 * MAXB {
                    return None;
                }
                swaps += 1;
                for l in wl..nh - 1 {
                    h[l] = h[l + 1];
                    s.mu[l] = s.mu[l + 1];
                }
                nh -= 1;
            }
            h[nh] = block;
            s.mu[nh] = 0.0;
            nh += 1;
            prev = f64::INFINITY;
        }
    }
    None
}

/// Removes the proximal term's O(PROX_WEIGHT) shift of a converged point: a few damped Newton
/// steps on the KKT system without the proximal term (the damping keeps the point still along
/// a tie set, where that system is singular). Steps that do not lower the residual or leave a
/// halfspace are refused.
fn debias<const D: usize, F: Family<D>>(p: &Problem<D, F>, fams: &[usize], s: &mut State<D>, h: &[usize]) {
    let nf = fams.len();
    let hess = nf + h.len() < D + 1;
    let mut kk = [0.0; MAXN * MAXN];
    if !hess {
        // a vertex does not depend on the proximal term; only the multipliers do
        if let Some(dz) = kkt_step(p, s, nf, h, false, Model::Exact, 0.0, 0.0, &mut kk) {
            for k in 0..nf {
                s.lg[k] += dz[D + 1 + k];
            }
            for l in 0..h.len() {
                s.mu[l] += dz[D + 1 + nf + l];
            }
        }
        return;
    }
    for _ in 0..3 {
        let r0 = residual(p, s, nf, h, 0.0);
        if r0 <= 0.1 * NEWTON_TOL {
            return;
        }
        let mut wmax: f64 = 0.0;
        for k in 0..nf {
            for r in 0..D {
                wmax = wmax.max((s.lg[k] * s.rows[k].hxx[r][r]).abs());
            }
        }
        let damp = DEBIAS_DAMPING * (1.0 + wmax);
        let Some(dz) = kkt_step(p, s, nf, h, true, Model::Exact, 0.0, damp, &mut kk) else {
            return;
        };
        let mut trial = State { x: s.x, t: s.t, lg: s.lg, mu: s.mu, rows: s.rows };
        for r in 0..D {
            trial.x[r] += dz[r];
        }
        trial.t += dz[D];
        for k in 0..nf {
            trial.lg[k] += dz[D + 1 + k];
        }
        for l in 0..h.len() {
            trial.mu[l] += dz[D + 1 + nf + l];
        }
        if !inside(p.hs, &trial.x) || !eval_rows(p, fams, &trial.x, trial.t, true, &mut trial.rows) {
            return;
        }
        if residual(p, &trial, nf, h, 0.0) < r0 {
            *s = trial;
        } else {
            return;
        }
    }
}

/// Exact lexicographic tie-break: when the optimal set of the working set is flat through the
/// converged point (directions orthogonal to every active gradient along which the Lagrangian
/// has no curvature and the constraints stay exactly active, e.g. linear-fractional families
/// pivoting about a line), move along it to the point closest to x0 (stopping at a wall). The
/// proximal term alone locates that point only to about 1e-6.
fn tie_step<const D: usize, F: Family<D>>(p: &Problem<D, F>, fams: &[usize], s: &mut State<D>, h: &[usize]) {
    let nf = fams.len();
    if nf + h.len() > D {
        return;
    }
    // orthonormal basis of the span of the active x-gradients
    let mut q = [[0.0; D]; MAXB];
    let mut nq = 0;
    let push = |v: [f64; D], q: &mut [[f64; D]; MAXB], nq: &mut usize| {
        let n0 = norm(v);
        if !(n0 > 0.0) {
            return;
        }
        let mut w = v;
        for k in 0..*nq {
            let c = dot(w, q[k]);
            for r in 0..D {
                w[r] -= c * q[k][r];
            }
        }
        let nw = norm(w);
        if nw > 1e-9 * n0 && *nq < MAXB {
            for r in 0..D {
                w[r] /= nw;
            }
            q[*nq] = w;
            *nq += 1;
        }
    };
    for k in 0..nf {
        push(s.rows[k].gx, &mut q, &mut nq);
    }
    for &id in h {
        let (a, _, _) = lin(p, id);
        push(a, &mut q, &mut nq);
    }
    if nq >= D {
        return;
    }
    let mut d = [0.0; D];
    for r in 0..D {
        d[r] = p.x0[r] - s.x[r];
    }
    for k in 0..nq {
        let c = dot(d, q[k]);
        for r in 0..D {
            d[r] -= c * q[k][r];
        }
    }
    let dd = dot(d, d);
    if !(dd > 1e-30) {
        return;
    }
    // no curvature along d
    let mut curv = 0.0;
    let mut mag = 0.0;
    for k in 0..nf {
        let hx = &s.rows[k].hxx;
        for a in 0..D {
            for b in 0..D {
                curv += s.lg[k] * d[a] * hx[a][b] * d[b];
                mag += (s.lg[k] * hx[a][b]).abs() * dd;
            }
        }
    }
    if curv.abs() > TIE_CURVATURE * (dd + mag) {
        return;
    }
    // stop at the first wall outside the working set
    let mut alpha: f64 = 1.0;
    for (j, hs) in p.hs.iter().enumerate() {
        if h.contains(&j) {
            continue;
        }
        let rate = dot(hs.a, d);
        if rate > 0.0 {
            alpha = alpha.min((-hs.violation(&s.x)).max(0.0) / rate);
        }
    }
    let mut xn = s.x;
    for r in 0..D {
        xn[r] += alpha * d[r];
    }
    let mut rows = s.rows;
    if !eval_rows(p, fams, &xn, s.t, true, &mut rows) {
        return;
    }
    // the constraints must stay active (a flat set, not a curved one)
    let tt = 1.0 + s.t.abs();
    for k in 0..nf {
        if (rows[k].g / rows[k].den).abs() > 10.0 * NEWTON_TOL * tt + (s.rows[k].g / s.rows[k].den).abs() {
            return;
        }
    }
    s.x = xn;
    s.rows = rows;
}

/// The KKT point as a candidate, with sign and feasibility checks.
fn finish<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    fams: &[usize],
    s: &State<D>,
    h: &[usize],
) -> Option<Cand<D>> {
    let nf = fams.len();
    let mut c = Cand {
        f: [0; MAXB],
        nf,
        lq: [0.0; MAXB],
        h: [0; MAXB],
        nh: h.len(),
        mu: [0.0; MAXB],
        x: s.x,
        t: s.t,
    };
    for k in 0..nf {
        c.f[k] = fams[k];
        c.lq[k] = s.lg[k] * s.rows[k].den;
        if !(c.lq[k] >= -MULTIPLIER_TOL) {
            return None;
        }
    }
    c.h[..h.len()].copy_from_slice(h);
    c.mu[..h.len()].copy_from_slice(&s.mu[..h.len()]);
    // t-stationarity: sum lambda = 1 - mu_floor; remove the residual left by a stalled Newton
    let target = 1.0 - h.iter().zip(&s.mu).filter(|(&id, _)| id == FLOOR).map(|(_, m)| m).sum::<f64>();
    let sum: f64 = c.lq[..nf].iter().sum();
    if sum > 0.0 && target > 0.0 {
        let k = target / sum;
        for v in &mut c.lq[..nf] {
            *v *= k;
        }
        for v in &mut c.mu[..h.len()] {
            *v *= k;
        }
    }
    for hs in p.hs {
        let v = hs.violation(&c.x);
        if v > 0.0 && v > VIOLATION_TOL * norm(hs.a) {
            return None;
        }
    }
    if c.t < p.floor - VIOLATION_TOL * (1.0 + p.floor.abs()) {
        return None;
    }
    Some(c)
}

/// Penalty weight of the merit: above twice every multiplier (in q units / per distance).
fn sigma_of<const D: usize, F>(p: &Problem<D, F>, s: &State<D>, nf: usize, h: &[usize]) -> f64 {
    let mut sigma: f64 = 1.0;
    for k in 0..nf {
        sigma = sigma.max(2.0 * (s.lg[k] * s.rows[k].den).abs());
    }
    for (l, &id) in h.iter().enumerate() {
        let (a, c, _) = lin(p, id);
        sigma = sigma.max(2.0 * (s.mu[l] * (norm(a) + c.abs())).abs());
    }
    sigma
}

/// Exact-penalty merit: t + prox + sigma * (constraint residuals in q units / distances).
/// Returns (merit, total violation).
fn merit<const D: usize, F>(
    p: &Problem<D, F>,
    s: &State<D>,
    nf: usize,
    h: &[usize],
    sigma: f64,
) -> (f64, f64) {
    let mut viol = 0.0;
    for k in 0..nf {
        viol += (s.rows[k].g / s.rows[k].den).abs();
    }
    for &id in h {
        let (a, c, b) = lin(p, id);
        viol += (dot(a, s.x) + c * s.t - b).abs() / (norm(a) + c.abs());
    }
    let mut prox = 0.0;
    for r in 0..D {
        prox += (s.x[r] - p.x0[r]).powi(2);
    }
    (s.t + 0.5 * PROX_WEIGHT * prox + sigma * viol, viol)
}

/// Solves the (exact or convexified) KKT system for the step (dx, dt, dlambda, dmu).
#[allow(clippy::too_many_arguments)]
fn kkt_step<const D: usize, F>(
    p: &Problem<D, F>,
    s: &State<D>,
    nf: usize,
    h: &[usize],
    hess: bool,
    model: Model,
    rho: f64,
    damp: f64,
    kk: &mut [f64; MAXN * MAXN],
) -> Option<[f64; MAXN]> {
    let exact = model == Model::Exact;
    let nh = h.len();
    let n = D + 1 + nf + nh;
    for v in &mut kk[..n * n] {
        *v = 0.0;
    }
    let mut rhs = [0.0; MAXN];
    for r in 0..D {
        kk[r * n + r] = rho + damp;
        rhs[r] = -rho * (s.x[r] - p.x0[r]);
    }
    rhs[D] = -1.0;
    for k in 0..nf {
        let w = s.lg[k];
        let row = &s.rows[k];
        if hess && model != Model::Metric {
            // the convex model keeps the curvature of the families with a positive multiplier
            let wh = if exact { w } else { w.max(0.0) };
            for r in 0..D {
                for c in 0..D {
                    kk[r * n + c] += wh * row.hxx[r][c];
                }
            }
        }
        let col = D + 1 + k;
        for r in 0..D {
            if hess && exact {
                kk[r * n + D] += w * row.hxt[r];
                kk[D * n + r] += w * row.hxt[r];
            }
            kk[r * n + col] = row.gx[r];
            kk[col * n + r] = row.gx[r];
            rhs[r] -= w * row.gx[r];
        }
        kk[D * n + col] = row.gt;
        kk[col * n + D] = row.gt;
        rhs[D] -= w * row.gt;
        rhs[col] = -row.g;
    }
    for (l, &id) in h.iter().enumerate() {
        let (a, c, b) = lin(p, id);
        let col = D + 1 + nf + l;
        for r in 0..D {
            kk[r * n + col] = a[r];
            kk[col * n + r] = a[r];
            rhs[r] -= s.mu[l] * a[r];
        }
        kk[D * n + col] = c;
        kk[col * n + D] = c;
        rhs[D] -= s.mu[l] * c;
        rhs[col] = -(dot(a, s.x) + c * s.t - b);
    }
    if hess && model == Model::Convex {
        // convex model: make the x-block positive definite enough to move
        let mut dmax: f64 = 0.0;
        for r in 0..D {
            dmax = dmax.max(kk[r * n + r].abs());
        }
        let shift = 1e-8 * dmax.max(1e-300);
        for r in 0..D {
            kk[r * n + r] += shift;
        }
    }
    if hess && model == Model::Metric {
        // unit metric scaled like the constraint gradients: a projected gradient step
        let mut g: f64 = 0.0;
        for k in 0..nf {
            g = g.max(s.lg[k].abs() * norm(s.rows[k].gx));
        }
        for r in 0..D {
            kk[r * n + r] += g.max(1e-12);
        }
    }
    if !hess {
        // vertex: the constraints alone fix (x, t) and the step; the multipliers follow from
        // the transposed system. Block elimination of [[H, J^T], [J, 0]] with J square.
        let m = D + 1;
        let mut jm = [0.0; MAXB * MAXB];
        for i in 0..m {
            for c in 0..m {
                jm[i * m + c] = kk[(m + i) * n + c];
            }
        }
        let mut piv = [0usize; small::MAXM];
        if !small::factor(&mut jm[..m * m], m, &mut piv) {
            return None;
        }
        let mut dz = [0.0; MAXB];
        dz[..m].copy_from_slice(&rhs[m..n]);
        if !small::solve(&jm[..m * m], m, &piv, &mut dz[..m]) {
            return None;
        }
        // J^T nu_new = rhs_stat - H dz (rhs holds -F_stat, so this gives the update)
        let mut nu = [0.0; MAXB];
        for r in 0..m {
            let mut v = rhs[r];
            for c in 0..m {
                v -= kk[r * n + c] * dz[c];
            }
            nu[r] = v;
        }
        if !small::solve_transposed(&jm[..m * m], m, &piv, &mut nu[..m]) {
            return None;
        }
        let mut out = [0.0; MAXN];
        out[..m].copy_from_slice(&dz[..m]);
        out[m..n].copy_from_slice(&nu[..m]);
        return Some(out);
    }
    let mut piv = [0usize; small::MAXM];
    if !small::factor(&mut kk[..n * n], n, &mut piv) || !small::solve(&kk[..n * n], n, &piv, &mut rhs[..n]) {
        return None;
    }
    Some(rhs)
}

/// Ratio test against the halfspaces (and floor) outside the working set, then backtracking
/// on the merit (or, for exact steps, on the KKT residual). Returns the new state and the
/// blocking halfspace (usize::MAX if none).
#[allow(clippy::too_many_arguments)]
fn line_search<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    fams: &[usize],
    s: &State<D>,
    trial: &mut State<D>,
    h: &[usize],
    dz: &[f64; MAXN],
    res0: f64,
    exact: bool,
    forbid: usize,
) -> Option<usize> {
    let nf = fams.len();
    let nh = h.len();
    let mut dx = [0.0; D];
    dx.copy_from_slice(&dz[..D]);
    let dt = dz[D];
    let sigma = sigma_of(p, s, nf, h);
    let (phi0, viol0) = merit(p, s, nf, h, sigma);
    // predicted decrease of the merit along the full step (linearised constraints hold)
    let mut slope = dt;
    for r in 0..D {
        slope += PROX_WEIGHT * (s.x[r] - p.x0[r]) * dx[r];
    }
    let pred = (sigma * viol0 - slope).max(0.0);
    let mut alpha: f64 = 1.0;
    let mut block = usize::MAX;
    // (the halfspaces have no t term: `lin` of a halfspace is (a, 0, b))
    for (id, hs) in p.hs.iter().enumerate() {
        let rate = dot(hs.a, dx) + 0.0 * dt;
        if rate > 0.0 && !h.contains(&id) {
            let slack = (hs.b - dot(hs.a, s.x) - 0.0 * s.t).max(0.0);
            let al = slack / rate;
            if al < alpha {
                alpha = al;
                block = id;
            }
        }
    }
    if block == forbid && alpha <= 1e-12 {
        // straight back into the halfspace just dropped: let another model try
        return None;
    }
    // with the floor outside the working set t is reset to the level of x (below), and the
    // floor is met by that level rather than by the linearised t
    let reset = !h.contains(&FLOOR);
    let hess_next = nf + nh < D + 1;
    trial.x = s.x;
    trial.t = s.t;
    trial.lg = s.lg;
    trial.mu = s.mu;
    for _ in 0..30 {
        for r in 0..D {
            trial.x[r] = s.x[r] + alpha * dx[r];
        }
        trial.t = s.t + alpha * dt;
        let mut hit_floor = false;
        if reset {
            // primal level update (as in Dinkelbach's method): t = max over S of q(x)
            let lvl = level_of(p, fams, &trial.x);
            if !lvl.is_finite() {
                alpha *= 0.5;
                block = usize::MAX;
                continue;
            }
            if lvl < p.floor {
                // cut the step where the level meets the floor (the families may fall without
                // bound towards a wall: never step onto it)
                let (mut lo, mut hi) = (0.0, alpha);
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    let mut xm = s.x;
                    for r in 0..D {
                        xm[r] += mid * dx[r];
                    }
                    let lm = level_of(p, fams, &xm);
                    if lm.is_finite() && lm < p.floor {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                alpha = lo;
                for r in 0..D {
                    trial.x[r] = s.x[r] + alpha * dx[r];
                }
                block = usize::MAX;
                hit_floor = true;
                trial.t = p.floor;
            } else {
                trial.t = lvl;
            }
        }
        for k in 0..nf {
            trial.lg[k] = s.lg[k] + alpha * dz[D + 1 + k];
        }
        for l in 0..nh {
            trial.mu[l] = s.mu[l] + alpha * dz[D + 1 + nf + l];
        }
        if !eval_rows(p, fams, &trial.x, trial.t, hess_next, &mut trial.rows) {
            alpha *= 0.5;
            block = usize::MAX;
            continue;
        }
        if hit_floor {
            return Some(FLOOR);
        }
        let (phi, _) = merit(p, trial, nf, h, sigma);
        if block != usize::MAX {
            // the step to a wall is taken when it does not increase the merit (a wall may be
            // the edge of a family's domain, where its values are meaningless)
            if phi <= phi0 + 1e-12 * (1.0 + phi0.abs()) || alpha == 0.0 {
                return Some(block);
            }
            block = usize::MAX;
            alpha *= 0.5;
            continue;
        }
        // a decrease of the merit counts when it stands out of its rounding noise; near a
        // solution (and along tie sets, where only the tiny proximal term moves the merit) the
        // KKT residual decides
        let noise = MERIT_NOISE * (1.0 + phi0.abs());
        if phi < phi0 - 1e-4 * alpha * pred && phi < phi0 - noise {
            return Some(usize::MAX);
        }
        if (exact || res0 <= EXACT_SWITCH) && residual(p, trial, nf, h, PROX_WEIGHT) <= 0.5 * res0 {
            return Some(usize::MAX);
        }
        alpha *= 0.5;
    }
    None
}

/// Values of the families of `set` at x (NaN-free: +inf outside the domain).
fn level_of<const D: usize, F: Family<D>>(p: &Problem<D, F>, set: &[usize], x: &[f64; D]) -> f64 {
    let mut m = f64::NEG_INFINITY;
    for &i in set {
        let q = p.fams[i].value(x);
        let q = if q.is_nan() { f64::INFINITY } else { q };
        m = m.max(q);
    }
    m
}

/// Does the candidate satisfy every family of `cset` (and is its t not below `t_min`)?
fn accepts<const D: usize, F: Family<D>>(p: &Problem<D, F>, cset: &[usize], c: &Cand<D>, t_min: f64) -> bool {
    if c.t < t_min - LEVEL_TOL * (1.0 + t_min.abs()) {
        return false;
    }
    let lim = c.t + VIOLATION_TOL * (1.0 + c.t.abs());
    for &i in cset {
        if c.fams().contains(&i) {
            continue;
        }
        let q = p.fams[i].value(&c.x);
        if !(q <= lim) {
            return false;
        }
    }
    true
}

/// The working set a dual simplex pivot on the linearisation at the basis optimum predicts for
/// B + {j}: all of them when there is room (fewer than d+1 constraints), otherwise the member
/// leaving by the ratio test. Returns (families, count, halfspaces, count).
#[allow(clippy::type_complexity)]
fn dual_guess<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    b: &Cand<D>,
    j: usize,
    lins: &[usize],
) -> Option<([usize; MAXB], usize, [usize; MAXB], usize)> {
    let mut sub = [0usize; MAXB];
    let mut hl = [0usize; MAXB];
    let nf = b.nf;
    let nl = lins.len();
    if nf + nl < D + 1 {
        sub[..nf].copy_from_slice(b.fams());
        sub[nf] = j;
        hl[..nl].copy_from_slice(lins);
        return Some((sub, nf + 1, hl, nl));
    }
    if nf + nl != D + 1 {
        return None;
    }
    // rows r_i = (grad_x g_i, dg_i/dt) of the basis and the violator at (x_B, t_B)
    let n = D + 1;
    let mut a = [0.0; MAXB * MAXB];
    let mut nu = [0.0; MAXB];
    for k in 0..nf {
        let r = eval_row(&p.fams[b.f[k]], &b.x, b.t, false)?;
        for c in 0..D {
            a[c * n + k] = r.gx[c];
        }
        a[D * n + k] = r.gt;
        nu[k] = b.lq[k] / r.den;
    }
    for (l, &id) in lins.iter().enumerate() {
        let (av, cv, _) = lin(p, id);
        let k = nf + l;
        for c in 0..D {
            a[c * n + k] = av[c];
        }
        a[D * n + k] = cv;
        nu[k] = b.lins().iter().position(|&h| h == id).map_or(0.0, |q| b.mu[q]);
    }
    // A^T beta = r_j with A's rows the basis rows: the columns of `a` are the rows
    let rj = eval_row(&p.fams[j], &b.x, b.t, false)?;
    let mut beta = [0.0; MAXB];
    beta[..D].copy_from_slice(&rj.gx);
    beta[D] = rj.gt;
    solve_dense(&mut a[..n * n], &mut beta[..n], n)?;
    let mut leave = usize::MAX;
    let mut best = f64::INFINITY;
    for k in 0..n {
        if beta[k] > 1e-14 {
            let ratio = nu[k].max(0.0) / beta[k];
            if ratio < best {
                best = ratio;
                leave = k;
            }
        }
    }
    if leave == usize::MAX {
        return None;
    }
    let mut ns = 0;
    for k in 0..nf {
        if k != leave {
            sub[ns] = b.f[k];
            ns += 1;
        }
    }
    sub[ns] = j;
    ns += 1;
    let mut nh = 0;
    for (l, &id) in lins.iter().enumerate() {
        if nf + l != leave {
            hl[nh] = id;
            nh += 1;
        }
    }
    Some((sub, ns, hl, nh))
}

/// Tries the subsets of `pool` (containing `must` if given) but `skip` (a mask of pool
/// positions: a working set already tried), in mask order: smallest first, or largest first
/// when `largest_first` (a pivot's basis usually keeps most of the previous one).
#[allow(clippy::too_many_arguments)]
fn enumerate<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    pool: &[usize],
    must: Option<usize>,
    skip: u32,
    largest_first: bool,
    cset: &[usize],
    lins: &[usize],
    x: [f64; D],
    t_min: f64,
    calls: &mut usize,
) -> Option<Cand<D>> {
    let m = pool.len();
    if m == 0 || m > 2 * MAXB {
        return None;
    }
    let must_bit = must.and_then(|j| pool.iter().position(|&i| i == j)).map(|k| 1u32 << k);
    let mut sub = [0usize; MAXB];
    let top = m.min(D + 1);
    for step in 0..top {
        let size = if largest_first { top - step } else { step + 1 };
        for mask in 1u32..(1u32 << m) {
            if mask.count_ones() as usize != size || (skip != 0 && mask == skip) {
                continue;
            }
            if let Some(b) = must_bit {
                if mask & b == 0 {
                    continue;
                }
            }
            let mut ns = 0;
            for (k, &i) in pool.iter().enumerate() {
                if mask & (1 << k) != 0 {
                    sub[ns] = i;
                    ns += 1;
                }
            }
            let t0 = level_of(p, &sub[..ns], &x);
            if !t0.is_finite() {
                continue;
            }
            *calls += 1;
            if let Some(c) = newton(p, &sub[..ns], lins, x, t0) {
                if accepts(p, cset, &c, t_min) {
                    return Some(c);
                }
            }
        }
    }
    None
}

/// Computes a basis of `cset` (which contains `must`, the violator, if given): the optimum of
/// the subproblem over `cset`, verified. `prior` is the previous basis (warm start and lower
/// bound of t), `keep` the halfspaces to start a re-solve with (no prior), `x_warm` a point
/// inside every halfspace. On failure returns the best verified
/// feasible point of the fallback, if any.
#[allow(clippy::too_many_arguments)]
pub(crate) fn compute_basis<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    desc: &mut DescWs<D>,
    cset: &[usize],
    must: Option<usize>,
    prior: Option<&Cand<D>>,
    keep: &[usize],
    x_warm: [f64; D],
    calls: &mut usize,
) -> Result<Cand<D>, Option<[f64; D]>> {
    let t_min = prior.map_or(f64::NEG_INFINITY, |c| c.t);
    // warm working set: the prior's tight halfspaces (the floor re-enters only when met)
    let mut lins = [0usize; MAXB];
    let mut nl = 0;
    if let Some(c) = prior {
        for &id in c.lins() {
            if id != FLOOR {
                lins[nl] = id;
                nl += 1;
            }
        }
    }
    // a warm start on a wall may lie outside the domain of the newcomer: pull it towards x0
    let mut x_warm = x_warm;
    let mut theta = 1e-9;
    while !level_of(p, cset, &x_warm).is_finite() && theta <= 1.0 {
        for r in 0..D {
            x_warm[r] += theta * (p.x0[r] - x_warm[r]);
        }
        theta *= 10.0;
    }
    // re-solve of a basis (after the box or the floor moved): the same working set first
    if prior.is_none() && must.is_none() && cset.len() <= D + 1 {
        let t0 = level_of(p, cset, &x_warm);
        if t0.is_finite() {
            *calls += 1;
            if let Some(c) = newton(p, cset, keep, x_warm, t0) {
                if accepts(p, cset, &c, t_min) {
                    return Ok(c);
                }
            }
        }
    }
    // first guess: the dual simplex step of the linearised problem at the prior optimum
    let mut tried = 0u32;
    if let (Some(b), Some(j)) = (prior, must) {
        if let Some((sub, ns, hl, nhl)) = dual_guess(p, b, j, &lins[..nl]) {
            if nhl == nl {
                // the same halfspaces as the enumeration's: it need not try this set again
                for &i in &sub[..ns] {
                    if let Some(k) = cset.iter().position(|&c| c == i) {
                        tried |= 1 << k;
                    }
                }
            }
            let t0 = level_of(p, &sub[..ns], &x_warm);
            if t0.is_finite() {
                *calls += 1;
                if let Some(c) = newton(p, &sub[..ns], &hl[..nhl], x_warm, t0) {
                    if accepts(p, cset, &c, t_min) {
                        return Ok(c);
                    }
                }
            }
        }
    }
    if let Some(c) = enumerate(p, cset, must, tried, prior.is_some(), cset, &lins[..nl], x_warm, t_min, calls)
    {
        return Ok(c);
    }
    fallback(p, desc, cset, t_min, x_warm, calls)
}

/// The functions of the fallback's feasibility test at level t.
struct Feas<'a, 'b, const D: usize, F> {
    p: &'a Problem<'b, D, F>,
    set: &'a [usize],
    t: f64,
    /// Normalising denominators d_i(x_ref) of the fractional forms (1 for q-forms).
    norm: [f64; 2 * MAXB],
    frac: [bool; 2 * MAXB],
}

impl<const D: usize, F: Family<D>> Pieces<D> for Feas<'_, '_, D, F> {
    fn count(&self) -> usize {
        self.set.len()
    }
    fn eval(&self, k: usize, x: &[f64; D]) -> Option<(f64, [f64; D])> {
        let f = &self.p.fams[self.set[k]];
        if self.frac[k] {
            let fr = f.fractional(x)?;
            if !(fr.d > 0.0) {
                return None;
            }
            let s = 1.0 / self.norm[k];
            let mut g = [0.0; D];
            for r in 0..D {
                g[r] = (fr.gn[r] - self.t * fr.gd[r]) * s;
            }
            let v = (fr.n - self.t * fr.d) * s;
            v.is_finite().then_some((v, g))
        } else {
            let q = f.value(x);
            if !q.is_finite() {
                return None;
            }
            Some((q - self.t, f.grad(x)))
        }
    }
}

/// Bracket-and-bisect fallback with a Newton polish.
fn fallback<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    desc: &mut DescWs<D>,
    cset: &[usize],
    t_min: f64,
    x_warm: [f64; D],
    calls: &mut usize,
) -> Result<Cand<D>, Option<[f64; D]>> {
    if cset.len() > 2 * MAXB {
        return Err(None);
    }
    let mut hi = level_of(p, cset, &x_warm);
    if !hi.is_finite() {
        return Err(None);
    }
    // stage 1: the primal method on C, polished by Newton on its final support
    let sub = SubPieces { p, set: cset };
    let out = descend(desc, &sub, p.hs, x_warm, p.floor, FALLBACK_DESCENT_ITERS, 1e-10);
    let lvl = level_of(p, cset, &out.x);
    if lvl.is_finite() && inside(p.hs, &out.x) {
        let mut fs = [0usize; MAXB];
        let mut nfs = 0;
        let mut ls = [0usize; MAXB];
        let mut nls = 0;
        for k in 0..out.nsupport {
            let (hull, id, _) = out.support[k];
            if hull && nfs < MAXB {
                fs[nfs] = cset[id];
                nfs += 1;
            } else if !hull && nls < MAXB {
                ls[nls] = id;
                nls += 1;
            }
        }
        if lvl <= p.floor + POLISH_BAND * (1.0 + p.floor.abs()) && nls < MAXB {
            ls[nls] = FLOOR;
            nls += 1;
        }
        if nfs > 0 && nfs + nls <= D + 1 {
            *calls += 1;
            if let Some(c) = newton(p, &fs[..nfs], &ls[..nls], out.x, lvl.max(p.floor)) {
                if accepts(p, cset, &c, t_min) {
                    return Ok(c);
                }
            }
        }
        if let Some(c) = polish(p, cset, t_min, out.x, lvl.max(p.floor), calls) {
            return Ok(c);
        }
        if lvl < hi {
            hi = lvl;
        }
    }
    let mut xh = if lvl < level_of(p, cset, &x_warm) && inside(p.hs, &out.x) { out.x } else { x_warm };
    let mut lo = if t_min.is_finite() { t_min.max(p.floor) } else { p.floor };
    if !lo.is_finite() || lo > hi {
        lo = hi - 1.0 - hi.abs();
    }
    let mut feas = Feas { p, set: cset, t: hi, norm: [1.0; 2 * MAXB], frac: [false; 2 * MAXB] };
    for (k, &i) in cset.iter().enumerate() {
        if let Some(fr) = p.fams[i].fractional(&x_warm) {
            if fr.d > 0.0 && fr.d.is_finite() {
                feas.frac[k] = true;
                feas.norm[k] = fr.d;
            }
        }
    }
    for _ in 0..200 {
        if hi - lo <= BISECT_TOL * (1.0 + hi.abs()) {
            break;
        }
        let mid = 0.5 * (lo + hi);
        feas.t = mid;
        *calls += 1;
        let out = descend(desc, &feas, p.hs, xh, 0.0, FEAS_MAX_ITERS, 1e-13);
        let lvl = level_of(p, cset, &out.x);
        if out.val <= 0.0 && lvl <= mid && inside(p.hs, &out.x) {
            hi = lvl.max(lo);
            xh = out.x;
        } else {
            lo = mid;
        }
    }
    if let Some(c) = polish(p, cset, t_min, xh, hi, calls) {
        return Ok(c);
    }
    Err(Some(xh))
}

/// Newton on the near-active subsets (most active first) of a point at level `hi` for `cset`.
fn polish<const D: usize, F: Family<D>>(
    p: &Problem<D, F>,
    cset: &[usize],
    t_min: f64,
    xh: [f64; D],
    hi: f64,
    calls: &mut usize,
) -> Option<Cand<D>> {
    let band = POLISH_BAND * (1.0 + hi.abs());
    let mut pool = [0usize; 2 * MAXB];
    let mut vals = [0.0; 2 * MAXB];
    let mut np = 0;
    for &i in cset {
        let q = p.fams[i].value(&xh);
        if q >= hi - band {
            pool[np] = i;
            vals[np] = q;
            np += 1;
        }
    }
    // most active first (the enumeration tries low positions first)
    for a in 1..np {
        let mut b = a;
        while b > 0 && vals[b] > vals[b - 1] {
            vals.swap(b, b - 1);
            pool.swap(b, b - 1);
            b -= 1;
        }
    }
    let mut lins = [0usize; MAXB];
    let mut nl = 0;
    for (j, h) in p.hs.iter().enumerate() {
        if nl < D && -h.violation(&xh) <= POLISH_BAND * norm(h.a) {
            lins[nl] = j;
            nl += 1;
        }
    }
    if nl < D && hi - p.floor <= band {
        lins[nl] = FLOOR;
        nl += 1;
    }
    enumerate(p, &pool[..np], None, 0, false, cset, &lins[..nl], xh, t_min, calls)
}

/// The families of a subset as pieces of the max (q-form).
struct SubPieces<'a, 'b, const D: usize, F> {
    p: &'a Problem<'b, D, F>,
    set: &'a [usize],
}

impl<const D: usize, F: Family<D>> Pieces<D> for SubPieces<'_, '_, D, F> {
    fn count(&self) -> usize {
        self.set.len()
    }
    fn eval(&self, k: usize, x: &[f64; D]) -> Option<(f64, [f64; D])> {
        let f = &self.p.fams[self.set[k]];
        let q = f.value(x);
        q.is_finite().then(|| (q, f.grad(x)))
    }
}

/// Is x inside every halfspace (within the violation tolerance)?
pub(crate) fn inside<const D: usize>(hs: &[Halfspace<D>], x: &[f64; D]) -> bool {
    // (the norm only where the point is outside: the same test, without most square roots)
    x.iter().all(|v| v.is_finite())
        && hs.iter().all(|h| {
            let v = h.violation(x);
            v <= 0.0 || v <= VIOLATION_TOL * norm(h.a)
        })
}
