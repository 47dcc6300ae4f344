//! Ties (see the module docs): two halfplane families that pivot about one point and whose level
//! lines coincide at one level ([`Ctx::tie`]), and the slide of an optimum along such a tie to
//! the optimal point nearest to the centre ([`Ctx::slide`]).

use super::*;

impl Ctx<'_> {
    /// Two halfplane families (s = 0) that pivot about one point A (where their numerator and
    /// denominator both vanish, as for the two angles at one link vertex) and whose level lines
    /// coincide, with opposite sides, at one level t: their tie. Returns (t, A, unit direction
    /// of the tie line); at level t both are active on the whole line.
    #[inline]
    pub(super) fn tie(&self, i: usize, k: usize) -> Option<(f64, [f64; 2], [f64; 2])> {
        let (f, h) = (&self.fams[i], &self.fams[k]);
        // (Most pairs have a disk, or name different pivots: inlined, these tests cost no
        // call.)
        if f.s != 0.0 || h.s != 0.0 || (f.pivot != h.pivot && f.pivot != 0 && h.pivot != 0) {
            return None;
        }
        Ctx::tie_of_halfplanes(f, h)
    }

    /// [`Ctx::tie`] of two halfplane families.
    #[inline(never)]
    pub(super) fn tie_of_halfplanes(f: &CircleFamily, h: &CircleFamily) -> Option<(f64, [f64; 2], [f64; 2])> {
        let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
        // p · A = −c and g · A = −e.
        // (Squared sizes: no square roots on this path, which most pairs leave here.)
        // The pivot as a numerator over a determinant.
        let pivot = |f: &CircleFamily| {
            let det = cross(f.p, f.g);
            if !(det * det > 1e-24 * dot(f.p, f.p) * dot(f.g, f.g)) {
                return None;
            }
            Some(([-f.c * f.g[1] + f.e * f.p[1], f.c * f.g[0] - f.e * f.p[0]], det))
        };
        let ((na, da), (nb, db)) = (pivot(f)?, pivot(h)?);
        // |a − b| ≤ 1e-9 (1 + |a|), to within a factor √2, for a = na / da and b = nb / db:
        // multiplied through by (da db)², without dividing (most pairs fail it).
        let dn = [na[0] * db - nb[0] * da, na[1] * db - nb[1] * da];
        let dd = da * db;
        if !(dot(dn, dn) <= 1e-18 * (dd * dd + dot(na, na) * db * db)) {
            return None;
        }
        let inv = 1.0 / da;
        let a = [na[0] * inv, na[1] * inv];
        // Normals p − t g parallel: cross(p_f − t g_f, p_h − t g_h) = 0, a quadratic in t.
        let (mut c2, mut c1, mut c0) =
            (cross(f.g, h.g), -(cross(f.p, h.g) + cross(f.g, h.p)), cross(f.p, h.p));
        if c2 < 0.0 {
            (c2, c1, c0) = (-c2, -c1, -c0);
        }
        let scale = c2.max(c1.abs()).max(c0.abs());
        let mut roots = [f64::NAN; 2];
        if c2 > 1e-12 * scale {
            if let Some(r) = larger_root(c2, c1, c0) {
                // The other root from the product of the roots (stable).
                roots = [r, if r != 0.0 { c0 / (c2 * r) } else { -c1 / c2 }];
            }
        } else if c1 != 0.0 {
            roots[0] = -c0 / c1;
        }
        for t in roots {
            if !t.is_finite() {
                continue;
            }
            let (nf, nh) =
                ([f.p[0] - t * f.g[0], f.p[1] - t * f.g[1]], [h.p[0] - t * h.g[0], h.p[1] - t * h.g[1]]);
            let l = dot(nf, nf).sqrt();
            if dot(nf, nh) < 0.0 && l > 0.0 {
                return Some((t, a, [-nf[1] / l, nf[0] / l]));
            }
        }
        None
    }

    /// Tie-break at an optimum (x, t) with support `ids`: when two halfplane families of the
    /// support have opposite gradients (two angles at one link vertex, whose sum does not
    /// depend on x: their lines coincide at level t, so every point of that line satisfying the
    /// other constraints is optimal too), the point of that optimal segment nearest to `r()`
    /// (the reference: the centre, see the module docs; called only for such a segment), with
    /// the pair as its support, and the largest family value there. `None` when the optimum is
    /// not such a segment, or the slide fails.
    pub(super) fn slide(&self, c: &Cand, r: impl FnOnce() -> [f64; 2]) -> Option<(Cand, f64)> {
        let ids = c.ids();
        let (x, t) = (c.x, c.t);
        let mut pair = None;
        'find: for a in 0..ids.len() {
            for b in a + 1..ids.len() {
                let (i, k) = (ids[a], ids[b]);
                if !(self.is_fam(i) && self.is_fam(k)) || self.fams[i].s != 0.0 || self.fams[k].s != 0.0 {
                    continue;
                }
                let (gi, gk) = (c.v[a], c.v[b]);
                let (ni2, nk2) = (dot(gi, gi), dot(gk, gk));
                let cross = gi[0] * gk[1] - gi[1] * gk[0];
                // Opposite and parallel: |cross| ≤ 1e-9 |gi| |gk|, on squares.
                if ni2 > 0.0 && nk2 > 0.0 && dot(gi, gk) < 0.0 && cross * cross <= 1e-18 * ni2 * nk2 {
                    let ni = ni2.sqrt();
                    // (The support's third member, if any: the one that is neither.)
                    pair = Some((i, k, [-gi[1] / ni, gi[0] / ni], 3 - a - b));
                    break 'find;
                }
            }
        }
        let (i, k, d, third) = pair?;
        let r = r();
        // The point of the tie line nearest to r; when it is not on the optimal segment, the
        // nearest end of the segment.
        let tau = dot([r[0] - x[0], r[1] - x[1]], d);
        if tau.abs() <= 1e-12 {
            return None;
        }
        if ids.len() == 3 {
            // The third member rising along the way to r blocks the slide from its start: a
            // family is quasi-convex along the tie line, so once its slope is positive it rises
            // all the way (a line, exactly), and the optimum stays where it is. Tested on its
            // gradient (or normal) at x, without the scans below.
            let g = c.v[third];
            if tau * dot(g, d) > SLIDE_BLOCKED * tau.abs() * (g[0].abs() + g[1].abs()) {
                return None;
            }
        }
        let (y, tmax) = match self.slid_to(c, i, k, tau, d) {
            Some(r) => r,
            None => {
                let (lo, hi) = self.segment(x, t, d, i, k)?;
                let tau = tau.clamp(lo, hi);
                if tau.abs() <= 1e-12 {
                    return None;
                }
                self.slid_to(c, i, k, tau, d)?
            }
        };
        let mut two = [i, k];
        sorted(&mut two, self.nf);
        let (mut v, mut q) = ([[0.0; 2]; 3], [f64::NEG_INFINITY; 3]);
        for m in 0..2 {
            (q[m], v[m]) = self.fams[two[m]].value_grad(&y)?;
        }
        let w = self.multipliers(&two, &v)?;
        Some((Cand { x: y, t, ids: [two[0], two[1], 0], n: 2, w, v, q }, tmax))
    }

    /// The optimal segment x + τ d, τ in [lo, hi], of a tied pair (i, k) at level t: every
    /// other constraint holds at level t. `None` when x is not on it.
    fn segment(&self, x: [f64; 2], t: f64, d: [f64; 2], i: usize, k: usize) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for &(a, b) in self.lines {
            let (ad, slack) = (dot(a, d), (b - dot(a, x)).max(0.0));
            if ad > 0.0 {
                hi = hi.min(slack / ad);
            } else if ad < 0.0 {
                lo = lo.max(slack / ad);
            }
        }
        for (j, f) in self.fams.iter().enumerate() {
            if j == i || j == k {
                continue;
            }
            // N − t D along the line: A τ² + B τ + C ≤ 0 with C ≤ 0 at τ = 0.
            let qa = f.s;
            let qb = 2.0 * f.s * dot(x, d) + dot(f.p, d) - t * dot(f.g, d);
            let qc = (f.num(&x) - t * f.den(&x)).min(0.0);
            if qa > 0.0 {
                let disc = (qb * qb - 4.0 * qa * qc).max(0.0).sqrt();
                // Roots of a τ² + b τ + c with c ≤ 0: one ≤ 0 ≤ the other (stable forms).
                let q = -0.5 * (qb + qb.signum() * disc);
                let (r1, r2) = if q != 0.0 { (q / qa, qc / q) } else { (0.0, 0.0) };
                lo = lo.max(r1.min(r2));
                hi = hi.min(r1.max(r2));
            } else if qb > 0.0 {
                hi = hi.min(-qc / qb);
            } else if qb < 0.0 {
                lo = lo.max(-qc / qb);
            }
        }
        (lo <= 0.0 && 0.0 <= hi).then_some((lo, hi))
    }

    /// The optimum `c` moved to x + τ d along the tie line of its pair (i, k): the new point
    /// and the largest family value there, when it is still optimal (every family at most
    /// c.t, every line holds, the pair active).
    fn slid_to(&self, c: &Cand, i: usize, k: usize, tau: f64, d: [f64; 2]) -> Option<([f64; 2], f64)> {
        let (x, t) = (c.x, c.t);
        let y = [x[0] + tau * d[0], x[1] + tau * d[1]];
        let lim = t + VIOLATION_TOL * (1.0 + t.abs());
        // As in the optimality scan: families well below t need no division (the pair is
        // active at t, or the slide fails below).
        let low = t - SCAN_BELOW * (1.0 + t.abs());
        let mut tmax = f64::NEG_INFINITY;
        for f in self.fams {
            let Some(q) = f.value_above(&y, low) else { continue };
            if !(q <= lim) {
                return None;
            }
            tmax = acc_max(tmax, q);
        }
        if self.lines.iter().any(|&(a, b)| dot(a, y) - b > VIOLATION_TOL) {
            return None;
        }
        for id in [i, k] {
            if !self.is_active(id, &y, t) {
                return None;
            }
        }
        Some((y, tmax))
    }
}
