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
    Family, Halfspace, Solution, LEVEL_TOL, MAX_DIM, MULTIPLIER_TOL, NEWTON_STALL_TOL, NEWTON_TOL,
    PROX_WEIGHT, VIOLATION_TOL,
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
#[derive(Clone, Debug, Default)]
pub struct Workspace<const D: usize> {
    /// Move-to-front order of the reference driver.
    pub(crate) order: Vec<usize>,
    /// The caller's halfspaces followed by the faces of the bounding box.
    pub(crate) hs: Vec<Halfspace<D>>,
    /// Scratch of the nonsmooth descent.
    pub(crate) desc: DescWs<D>,
    /// A second solution's storage, for callers that try several solvers and keep the best
    /// ([`Workspace::take_spare`]).
    spare: Option<Solution<D>>,
}

impl<const D: usize> Workspace<D> {
    /// An empty workspace.
    pub fn new() -> Self {
        Workspace { order: Vec::new(), hs: Vec::new(), desc: DescWs::default(), spare: None }
    }

    /// A solution whose storage is kept in the workspace (hand it back with
    /// [`Workspace::put_spare`]).
    pub fn take_spare(&mut self) -> Solution<D> {
        self.spare.take().unwrap_or_else(|| Solution::empty([0.0; D]))
    }

    /// Keeps `s`'s storage for the next [`Workspace::take_spare`].
    pub fn put_spare(&mut self, s: Solution<D>) {
        self.spare = Some(s);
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

mod fallback;
mod newton;

use fallback::fallback;
use newton::*;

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

/// Is x inside every halfspace (within the violation tolerance)?
pub(crate) fn inside<const D: usize>(hs: &[Halfspace<D>], x: &[f64; D]) -> bool {
    // (the norm only where the point is outside: the same test, without most square roots)
    x.iter().all(|v| v.is_finite())
        && hs.iter().all(|h| {
            let v = h.violation(x);
            v <= 0.0 || v <= VIOLATION_TOL * norm(h.a)
        })
}
