//! Newton on the KKT system of one subset (the first stage of [`super`]): rows of the
//! families, the active-set iteration with its KKT steps and merit line search, the debiasing
//! and tie steps at convergence.

use super::*;

/// A family as a constraint g(x, t) <= 0, linearised at (x, t).
#[derive(Clone, Copy)]
pub(super) struct Row<const D: usize> {
    pub(super) g: f64,
    pub(super) gx: [f64; D],
    pub(super) gt: f64,
    pub(super) hxx: [[f64; D]; D],
    pub(super) hxt: [f64; D],
    /// g = den (q - t): 1 for the q-form, d for the fractional form.
    pub(super) den: f64,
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
pub(super) fn eval_row<const D: usize, F: Family<D>>(
    f: &F,
    x: &[f64; D],
    t: f64,
    hess: bool,
) -> Option<Row<D>> {
    let mut r = Row::ZERO;
    eval_row_into(f, x, t, hess, &mut r).then_some(r)
}

/// The linear constraint a . x + c t <= b of halfspace `id` (or the floor).
#[inline]
pub(super) fn lin<const D: usize, F>(p: &Problem<D, F>, id: usize) -> ([f64; D], f64, f64) {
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
/// Removes the `l`-th of the `nh` working halfspaces (ids `h`, multipliers `mu`), keeping the
/// others' order.
fn drop_halfspace(h: &mut [usize], mu: &mut [f64], nh: &mut usize, l: usize) {
    h.copy_within(l + 1..*nh, l);
    mu.copy_within(l + 1..*nh, l);
    *nh -= 1;
}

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
                drop_halfspace(&mut h, &mut s.mu, &mut nh, wl);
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
            drop_halfspace(&mut h, &mut s.mu, &mut nh, drop_lin);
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
                drop_halfspace(&mut h, &mut s.mu, &mut nh, wl);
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
