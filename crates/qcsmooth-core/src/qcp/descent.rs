//! The primal method (paper, end of section 2; Freitag, Jones and Plassmann): steepest descent
//! on F(x) = max_i q_i(x) inside the halfspaces.
//!
//! Each iteration takes the epsilon-active set A = {i : q_i(x) >= F(x) - eps} and the nearly
//! tight walls W = {j : slack_j / |a_j| <= eps_w}, and moves along -v, where v is the
//! minimum-norm element of conv{grad q_i : i in A} + cone{a_j / |a_j| : j in W}: every active
//! function decreases at rate >= |v|^2 and no nearly tight wall is approached. The first trial
//! step is the predicted crossing of the linearised active max with the nearest inactive
//! function (capped just short of the nearest wall along the direction, so x stays strictly
//! inside), then halving until an Armijo decrease. When |v| is negligible the point is
//! eps-stationary and eps shrinks; when no step decreases F, eps grows (a nearly active function
//! was left out). The method stops eps-stationary at the smallest eps: then 0 is (almost) in the
//! hull of the active gradients plus the wall cone, the KKT certificate of
//! [`super::certificate`], and for quasi-convex families (paper, Lemma 2 and section 2) the point
//! is the global optimum. It is slower than the LP-type drivers and serves as their oracle:
//! on the test problems it agrees with [`super::solve`] to [`DESCENT_AGREEMENT`].

use super::certificate::Solution;
use super::minnorm::{min_norm, MinNorm};
use super::{Family, Halfspace};
use crate::geom::{dot, norm};

/// Documented agreement of [`solve_descent`] with the LP-type drivers on the level t, relative
/// to 1 + |t| (the descent stops at an eps-stationary point, slightly above the optimum).
pub const DESCENT_AGREEMENT: f64 = 1e-7;

/// Initial activity threshold, relative to 1 + |F|.
const EPS_START: f64 = 1e-3;
/// Largest activity threshold, relative to 1 + |F|.
const EPS_MAX: f64 = 1e-1;
/// |v| below STAT_TOL times the largest active gradient counts as stationary.
const STAT_TOL: f64 = 1e-12;
/// A failed line search ends the method (stationary) once the point was eps-stationary for an
/// eps at most STALL_EPS times the smallest one.
const STALL_EPS: f64 = 1e4;
/// Steps stop at this fraction of the distance to the nearest wall along the direction (x
/// stays strictly inside; close to 1 so that an optimum on a wall is approached quickly).
const WALL_FRACTION: f64 = 1.0 - 1e-6;
/// Longest trial step, as a distance in the local frame.
const STEP_MAX: f64 = 1.0;

/// Options of [`solve_descent`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DescentOptions {
    /// Iteration cap.
    pub max_iters: usize,
    /// Smallest activity threshold (relative to 1 + |F|) and wall distance: the method stops
    /// when stationary at this threshold.
    pub eps_min: f64,
}

impl Default for DescentOptions {
    fn default() -> Self {
        DescentOptions { max_iters: 20_000, eps_min: 1e-10 }
    }
}

/// Smooth pieces of a max function: values and gradients, `None` outside the domain.
pub(crate) trait Pieces<const D: usize> {
    fn count(&self) -> usize;
    fn eval(&self, k: usize, x: &[f64; D]) -> Option<(f64, [f64; D])>;
    /// The value alone (`None` where [`Pieces::eval`] gives `None`), for the line search's
    /// trial points; a piece may skip its gradient here.
    fn value(&self, k: usize, x: &[f64; D]) -> Option<f64> {
        self.eval(k, x).filter(|(_, g)| g.iter().all(|c| c.is_finite())).map(|e| e.0)
    }
}

/// Reusable scratch of [`descend`].
#[derive(Clone, Debug, Default)]
pub(crate) struct DescWs<const D: usize> {
    vals: Vec<f64>,
    grads: Vec<[f64; D]>,
    gens: Vec<[f64; D]>,
    /// Generator -> piece id (hull) or wall id (cone).
    gid: Vec<usize>,
}

/// Result of [`descend`].
pub(crate) struct DescOut<const D: usize> {
    pub x: [f64; D],
    pub val: f64,
    pub iters: usize,
    pub qps: usize,
    pub stationary: bool,
    /// Final support: (piece id, weight) for hull members, (wall id, weight on a/|a|) for walls.
    pub support: [(bool, usize, f64); super::MAX_DIM + 1],
    pub nsupport: usize,
}

/// Every piece's value and gradient at x into `vals`, `grads`; their max, `None` when one is
/// outside its domain or not finite.
pub(crate) fn eval_all<const D: usize, P: Pieces<D>>(
    p: &P,
    x: &[f64; D],
    vals: &mut Vec<f64>,
    grads: &mut Vec<[f64; D]>,
) -> Option<f64> {
    vals.clear();
    grads.clear();
    let mut m = f64::NEG_INFINITY;
    for k in 0..p.count() {
        let (v, g) = p.eval(k, x)?;
        if !v.is_finite() || !g.iter().all(|c| c.is_finite()) {
            return None;
        }
        m = m.max(v);
        vals.push(v);
        grads.push(g);
    }
    Some(m)
}

/// The max of the pieces at x when it is below `below` (`None` otherwise, or outside the
/// domain), trying the pieces of `first` (the active set at the current point, the likeliest
/// to reject a trial) before the others: a rejected trial usually costs a few values, and no
/// gradient is computed.
fn max_below<const D: usize, P: Pieces<D>>(p: &P, x: &[f64; D], below: f64, first: &[usize]) -> Option<f64> {
    let mut m = f64::NEG_INFINITY;
    for &k in first {
        let v = p.value(k, x)?;
        if !(v < below) {
            return None;
        }
        m = m.max(v);
    }
    for k in 0..p.count() {
        if first.contains(&k) {
            continue;
        }
        let v = p.value(k, x)?;
        if !(v < below) {
            return None;
        }
        m = m.max(v);
    }
    Some(m)
}

/// Minimises max_k piece_k over the halfspaces from x (inside), stopping early once the max is
/// below `stop_below`.
pub(crate) fn descend<const D: usize, P: Pieces<D>>(
    ws: &mut DescWs<D>,
    pieces: &P,
    hs: &[Halfspace<D>],
    x: [f64; D],
    stop_below: f64,
    max_iters: usize,
    eps_min: f64,
) -> DescOut<D> {
    let mut out = DescOut {
        x,
        val: f64::INFINITY,
        iters: 0,
        qps: 0,
        stationary: false,
        support: [(true, 0, 0.0); super::MAX_DIM + 1],
        nsupport: 0,
    };
    if pieces.count() == 0 {
        return out;
    }
    let DescWs { vals, grads, gens, gid } = ws;
    let Some(mut fm) = eval_all(pieces, &x, vals, grads) else {
        return out;
    };
    out.val = fm;
    let mut x = x;
    let mut eps = EPS_START * (1.0 + fm.abs());
    let mut weps = EPS_START;
    let eps_floor = |f: f64| eps_min * (1.0 + f.abs());
    // smallest eps for which the current point was found eps-stationary
    let mut stat_eps = f64::INFINITY;
    while out.iters < max_iters {
        out.iters += 1;
        if fm < stop_below {
            break;
        }
        gens.clear();
        gid.clear();
        let mut gscale: f64 = 0.0;
        for k in 0..vals.len() {
            if vals[k] >= fm - eps {
                gens.push(grads[k]);
                gid.push(k);
                gscale = gscale.max(norm(grads[k]));
            }
        }
        let np = gens.len();
        for (j, h) in hs.iter().enumerate() {
            let na = norm(h.a);
            if na > 0.0 && -h.violation(&x) <= weps * na {
                let mut u = h.a;
                for c in u.iter_mut() {
                    *c /= na;
                }
                gens.push(u);
                gid.push(j);
            }
        }
        out.qps += 1;
        let mn: MinNorm<D> = min_norm(gens, np);
        let vn = norm(mn.v);
        // eps-stationary: 0 lies within |v| of the eps-subdifferential, so F(x) - F* is at
        // most eps + |v| diam (diam ~ 1 in the local frame); below STAT_TOL the hull holds 0
        let small = vn <= eps.max(STAT_TOL * gscale.max(1e-300));
        let stationary_final = vn <= (eps_floor(fm)).max(STAT_TOL * gscale.max(1e-300));
        // record support
        out.nsupport = mn.len;
        for k in 0..mn.len {
            let g = mn.idx[k];
            out.support[k] = (g < np, gid[g], mn.w[k]);
        }
        if small {
            stat_eps = stat_eps.min(eps);
            if eps <= eps_floor(fm) && weps <= eps_min && stationary_final {
                out.stationary = true;
                break;
            }
            eps = (eps * 0.1).max(eps_floor(fm));
            weps = (weps * 0.1).max(eps_min);
            continue;
        }
        let mut dir = mn.v;
        for c in dir.iter_mut() {
            *c = -*c;
        }
        let mut aw = f64::INFINITY;
        let dn = norm(dir);
        for h in hs {
            let rate = dot(h.a, dir);
            // walls in the cone are not approached (up to rounding in the direction)
            if rate > 1e-12 * dn * norm(h.a) {
                aw = aw.min((-h.violation(&x)).max(0.0) / rate);
            }
        }
        let vv = vn * vn;
        let mut ac = f64::INFINITY;
        for k in 0..vals.len() {
            if vals[k] < fm - eps {
                let den = dot(grads[k], dir) + vv;
                if den > 0.0 {
                    ac = ac.min((fm - vals[k]) / den);
                }
            }
        }
        let amax = WALL_FRACTION * aw;
        let mut alpha = ac.min(amax).min(STEP_MAX / vn);
        let mut accepted = false;
        let mut best_alpha = 0.0;
        for _ in 0..60 {
            let mut xt = x;
            for r in 0..D {
                xt[r] += alpha * dir[r];
            }
            // (an accepted trial's max is the full max of the pieces: the decisions are those
            // of evaluating every piece with its gradient)
            if let Some(mt) = max_below(pieces, &xt, fm - 1e-4 * alpha * vv, &gid[..np]) {
                {
                    accepted = true;
                    best_alpha = alpha;
                    // try longer steps while they keep improving
                    let mut cur = mt;
                    for _ in 0..4 {
                        let a2 = 2.0 * best_alpha;
                        if a2 > amax || a2 * vn > STEP_MAX {
                            break;
                        }
                        let mut x2 = x;
                        for r in 0..D {
                            x2[r] += a2 * dir[r];
                        }
                        match max_below(pieces, &x2, cur, &gid[..np]) {
                            Some(m2) => {
                                cur = m2;
                                best_alpha = a2;
                            }
                            _ => break,
                        }
                    }
                    break;
                }
            }
            alpha *= 0.5;
        }
        if !accepted {
            // no decrease along the eps-steepest direction: at an eps-stationary point found
            // with a small enough eps this is the optimum up to rounding
            if stat_eps <= STALL_EPS * eps_floor(fm) {
                out.stationary = true;
                break;
            }
            if eps < EPS_MAX * (1.0 + fm.abs()) {
                // (the wall threshold only shrinks: growing it again could trap the method
                // between two thresholds next to a wall)
                eps *= 10.0;
                // (the probes computed values only: the current point's are intact)
                continue;
            }
            break;
        }
        let mut xn = x;
        for r in 0..D {
            xn[r] += best_alpha * dir[r];
        }
        stat_eps = f64::INFINITY;
        match eval_all(pieces, &xn, vals, grads) {
            Some(m) => {
                fm = m;
                x = xn;
            }
            None => {
                // (a gradient failed where the values passed: stay at the last good point)
                let _ = eval_all(pieces, &x, vals, grads);
                break;
            }
        }
    }
    out.x = x;
    out.val = fm;
    out
}

/// The families as pieces of the max.
pub(crate) struct FamPieces<'a, F>(pub(crate) &'a [F]);

impl<const D: usize, F: Family<D>> Pieces<D> for FamPieces<'_, F> {
    fn count(&self) -> usize {
        self.0.len()
    }
    fn eval(&self, k: usize, x: &[f64; D]) -> Option<(f64, [f64; D])> {
        let (v, g) = self.0[k].value_grad(x);
        if !v.is_finite() {
            return None;
        }
        Some((v, g))
    }
    fn value(&self, k: usize, x: &[f64; D]) -> Option<f64> {
        let v = self.0[k].value(x);
        v.is_finite().then_some(v)
    }
}

/// Solves `min t s.t. q_i(x) <= t, a_j . x <= b_j` by steepest descent on the max from x0
/// (strictly inside the halfspaces). `pivots` counts iterations, `basis_calls` the
/// direction-finding subproblems. The certificate is the final min-norm combination: Optimal
/// when the method ended eps-stationary at `opts.eps_min`, Approximate otherwise.
pub fn solve_descent<const D: usize, F: Family<D>>(
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &DescentOptions,
) -> Solution<D> {
    let mut ws = super::Workspace::new();
    let mut sol = Solution::empty(x0);
    solve_descent_into(&mut ws, families, halfspaces, x0, opts, &mut sol);
    sol
}

/// [`solve_descent`] with a reusable workspace and output (no heap allocation once both are
/// warm).
pub fn solve_descent_into<const D: usize, F: Family<D>>(
    ws: &mut super::Workspace<D>,
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &DescentOptions,
    sol: &mut Solution<D>,
) {
    sol.reset(x0);
    let inside = x0.iter().all(|v| v.is_finite()) && halfspaces.iter().all(|h| h.violation(&x0) <= 0.0);
    if families.is_empty() || !inside {
        sol.t = families.iter().map(|f| f.value(&x0)).fold(f64::NEG_INFINITY, f64::max);
        return;
    }
    let out = descend(
        &mut ws.desc,
        &FamPieces(families),
        halfspaces,
        x0,
        f64::NEG_INFINITY,
        opts.max_iters,
        opts.eps_min,
    );
    sol.x = out.x;
    sol.t = out.val;
    sol.pivots = out.iters;
    sol.basis_calls = out.qps;
    let mut fam = [(0usize, 0.0f64); super::MAX_DIM + 1];
    let mut wal = [(0usize, 0.0f64); super::MAX_DIM + 1];
    let (mut nf, mut nw) = (0, 0);
    for k in 0..out.nsupport {
        let (hull, id, w) = out.support[k];
        if hull {
            fam[nf] = (id, w);
            nf += 1;
        } else {
            wal[nw] = (id, w / norm(halfspaces[id].a));
            nw += 1;
        }
    }
    sol.set_support(&mut fam[..nf], &mut wal[..nw], out.stationary);
}
