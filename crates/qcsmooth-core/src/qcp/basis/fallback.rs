//! The basis computation's fallback (the second stage of [`super`]): the primal descent on the
//! subset, then bisection on t with a convex feasibility test, each polished by Newton.

use super::*;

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
pub(super) fn fallback<const D: usize, F: Family<D>>(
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
