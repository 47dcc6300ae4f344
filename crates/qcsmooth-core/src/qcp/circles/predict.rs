//! Warm and cold starts' prediction (see the module docs, Start): the support that the program
//! linearised at the start point predicts from a hint ([`Ctx::predict`], a few exact pivots of
//! the linear program of the families' planes), and the pair within a predicted triple that is
//! tried when the triple fails ([`Ctx::pair_within`], [`Ctx::try_predicted`]).

use super::*;

impl Ctx<'_> {
    /// Tries a prediction `pred` (its triple sorted), Newton starting at its linearised
    /// optimum, then the pair within it ([`Ctx::pair_within`]): often the new optimum is a
    /// pair of the predicted triple (a linear program cannot model a pair's optimum, which
    /// needs the families' curvature). Counts the support computations in `calls`.
    pub(super) fn try_predicted(&self, pred: &Prediction, calls: &mut usize, out: &mut Cand) -> bool {
        let (p, start) = pred;
        *calls += 1;
        if self.try_on_its_own(p, start, out) {
            return true;
        }
        let Some(pair) = self.pair_within(p, &start.0) else { return false };
        *calls += 1;
        self.try_on_its_own(&pair, start, out)
    }

    /// The support that the program linearised at x0 predicts from a previous support `hint`
    /// (two or three families): each family q_i within `band` of the hint's level becomes the
    /// plane q_i(x0) + ∇q_i(x0) · d ([`PREDICT_BAND`] for a warm start, [`COLD_BAND`] for a
    /// cold one), and the basis of the largest of these
    /// planes over d — a linear program in (d, t) — is found by pivoting from the hint's
    /// vertex: the most violated plane enters the triple whose gradients still surround the
    /// origin and whose vertex the leaving plane does not violate (when there is no such
    /// triple at the first pivot, the hint is first made dual feasible,
    /// [`Ctx::refeasible`]); a pair is first completed to such a triple, the one with the
    /// highest vertex ([`Ctx::completion`]). `None` when no prediction is made: a family
    /// outside its domain at x0, a singular vertex, too many planes, no such triple or
    /// completion, no optimum within [`PREDICT_PIVOTS`] pivots, or, with `near_only` (x0 not
    /// known to be near the hint's point: a warm start without [`Start::at_hint`]), a triple
    /// hint's vertex off by more than [`PREDICT_RADIUS`] or an optimum outside a halfspace. The
    /// answer is only a guess: the caller tries it as any starting support, and Newton starts
    /// at the predicted all-active point (x, t) returned with it. `known`: each family's value
    /// and 1 / D at x0 when the caller has them ([`CircleWorkspace::at_start`], a cold start's),
    /// which the planes are then made from instead of evaluating the families again.
    pub(super) fn predict(
        &self,
        hint: &[usize],
        x0: &[f64; 2],
        band: f64,
        near_only: bool,
        known: Option<&[(f64, f64)]>,
    ) -> Option<Prediction> {
        const N: usize = PREDICT_PLANES;
        let nh = hint.len();
        // The planes (value and gradient at x0, family id): the hint's first.
        let (mut a, mut g, mut id) = ([0.0; N], [[0.0; 2]; N], [0usize; N]);
        let mut qmin = f64::INFINITY;
        for k in 0..nh {
            (a[k], g[k]) = self.value_grad_at(hint[k], x0, known)?;
            id[k] = hint[k];
            qmin = qmin.min(a[k]);
        }
        let low = qmin - band * (1.0 + qmin.abs());
        // The hint's own vertex first: farther than the radius, the linearisation at x0 is not
        // to be trusted (x0 is not near the hint's all-active point).
        let (mut d, mut t) = ([0.0; 2], 0.0);
        if nh == 3 {
            (d, t) = Self::plane_vertex(&a, &g, [0, 1, 2])?;
            if near_only && !(d[0].abs() <= PREDICT_RADIUS && d[1].abs() <= PREDICT_RADIUS) {
                return None;
            }
        }
        // The other families not certainly at most `low` (no division for the others).
        if self.fams.len() > SCAN_CHUNK {
            return None;
        }
        let mut listed = [0u8; SCAN_CHUNK];
        let m = match known {
            // (The known values compared: the same families but for rounding.)
            Some(kv) => {
                let mut n = 0;
                for (i, &(q, _)) in kv.iter().enumerate() {
                    listed[n] = i as u8;
                    n += !(q <= low) as usize;
                }
                n
            }
            None => self.list_above(x0, low, &mut listed),
        };
        let mut np = nh;
        for &i in &listed[..m] {
            let i = i as usize;
            if hint.contains(&i) {
                continue;
            }
            if np == N {
                return None;
            }
            (a[np], g[np]) = self.value_grad_at(i, x0, known)?;
            id[np] = i;
            np += 1;
        }
        // How far plane k lies above level t at d.
        let above = |k: usize, d: [f64; 2], t: f64| a[k] + dot(g[k], d) - t;
        let mut b = [0, 1, 2];
        let mut optimal = false;
        let mut first = 0;
        if nh == 2 {
            // A pair: completed by the plane that makes the triple dual feasible with the
            // highest vertex.
            (b, d, t) = Self::completion(&a, &g, np, [0, 1, usize::MAX], 2)?;
            first = 1;
        }
        for pivot in first..=PREDICT_PIVOTS {
            // The most violated plane not in the basis, the first of equals. (The basis's
            // planes pass through its vertex, so they lie below the threshold unless rounding
            // at huge values lifts one above it: only then is the scan repeated without them.
            // Either way the same plane as a scan that skips them.)
            let lim = 1e-9 * (1.0 + t.abs());
            let (mut jv, mut worst) = (usize::MAX, lim);
            for k in 0..np {
                let v = above(k, d, t);
                if v > worst {
                    (jv, worst) = (k, v);
                }
            }
            if b.contains(&jv) {
                (jv, worst) = (usize::MAX, lim);
                for k in 0..np {
                    let v = above(k, d, t);
                    if v > worst && !b.contains(&k) {
                        (jv, worst) = (k, v);
                    }
                }
            }
            if jv == usize::MAX {
                // (Also the hint when no plane lies above its vertex, whatever its weights at
                // x0: those are of the gradients at x0, not at its all-active point, and the
                // hint, tried as is, costs fewer instructions on the sweep benchmark than a
                // re-solve of the linearised program from a dual feasible basis.)
                optimal = true;
                break;
            }
            let mut next = None;
            for leave in 0..3 {
                let mut tri = b;
                tri[leave] = jv;
                if !Self::dual_feasible(&g, tri) {
                    continue;
                }
                let Some((dn, tn)) = Self::plane_vertex(&a, &g, tri) else { continue };
                if above(b[leave], dn, tn) <= 1e-9 * (1.0 + tn.abs()) {
                    next = Some((tri, dn, tn));
                    break;
                }
            }
            if next.is_none() && pivot == 0 {
                // No dual pivot from the hint: it is not dual feasible at x0 (its gradients no
                // longer surround the origin). The member with a negative weight is replaced
                // by the plane that makes the triple dual feasible with the highest vertex
                // level (a dual pivot keeps that feasibility).
                next = Self::refeasible(&a, &g, np, b);
            }
            (b, d, t) = next?;
        }
        let x = [x0[0] + d[0], x0[1] + d[1]];
        // A vertex outside a halfspace (which the linear program leaves out) is refused only
        // with `near_only`: x0 not known to be near the hint's point, where the hint
        // itself is the better start. Otherwise Newton may still find the triple's all-active
        // point inside, and a violated halfspace is then the next pivot: refusing such
        // predictions too cost 0.8% more instructions on the sweep benchmark. (The box
        // contains the halfspaces' intersection: its faces are not tested.)
        if !optimal || (near_only && self.halfspace_lines().iter().any(|&(n, o)| dot(n, x) - o > 0.0)) {
            return None;
        }
        Some(([id[b[0]], id[b[1]], id[b[2]]], (x, t)))
    }

    /// Family `i`'s value and gradient at x0 (`None` outside its domain), from its value and
    /// 1 / D there (NaN outside the domain) in `known` when given.
    #[inline(always)]
    pub(super) fn value_grad_at(
        &self,
        i: usize,
        x0: &[f64; 2],
        known: Option<&[(f64, f64)]>,
    ) -> Option<(f64, [f64; 2])> {
        match known {
            Some(kv) => {
                let (q, inv) = kv[i];
                if inv > 0.0 {
                    Some((q, self.fams[i].grad_from(x0, q, inv)))
                } else {
                    None
                }
            }
            // (At the origin, where a warm solve starts, N = c and D = e.)
            None if x0[0] == 0.0 && x0[1] == 0.0 => self.fams[i].value_grad_at_origin(),
            None => self.fams[i].value_grad(x0),
        }
    }

    /// The pair (sorted) of a triple of families `p` left when the member with the most
    /// negative multiplier for their gradients at `x` is dropped: the likely support when the
    /// triple's all-active point is not a KKT point. `None` when no multiplier is negative.
    #[inline(never)]
    pub(super) fn pair_within(&self, p: &[usize; 3], x: &[f64; 2]) -> Option<[usize; 2]> {
        let w = weights3(&p.map(|i| self.fams[i].grad(x)), [1.0; 3])?;
        let k = if w[0] <= w[1] && w[0] <= w[2] {
            0
        } else if w[1] <= w[2] {
            1
        } else {
            2
        };
        (w[k] < 0.0).then(|| {
            let mut pair = [p[(k + 1) % 3], p[(k + 2) % 3]];
            sorted(&mut pair, self.nf);
            pair
        })
    }

    /// A dual feasible triple for [`Ctx::predict`] from a basis `b` that is not: its member
    /// with a negative weight (exactly one) replaced by the plane (of the first `np`) for
    /// which the triple's weights are nonnegative and its vertex highest. `None` when there is
    /// no such member or plane. (Out of line: a rare path, 6% of the predictions on the sweep
    /// benchmark.)
    #[inline(never)]
    fn refeasible<const N: usize>(
        a: &[f64; N],
        g: &[[f64; 2]; N],
        np: usize,
        b: [usize; 3],
    ) -> Option<([usize; 3], [f64; 2], f64)> {
        let w = weights3(&[g[b[0]], g[b[1]], g[b[2]]], [1.0; 3])?;
        let mut neg = usize::MAX;
        for (k, &wk) in w.iter().enumerate() {
            if wk < 0.0 {
                if neg != usize::MAX {
                    return None;
                }
                neg = k;
            }
        }
        if neg == usize::MAX {
            return None;
        }
        Self::completion(a, g, np, b, neg)
    }

    /// The triple `b` with its member in `slot` replaced by the plane (of the first `np`, not
    /// in `b`) for which the triple's weights are nonnegative and its vertex highest (the
    /// largest lower bound on the linear program's optimum that such a triple gives). `None`
    /// when there is no such plane. (Its member in `slot` may be a placeholder.)
    fn completion<const N: usize>(
        a: &[f64; N],
        g: &[[f64; 2]; N],
        np: usize,
        b: [usize; 3],
        slot: usize,
    ) -> Option<([usize; 3], [f64; 2], f64)> {
        let mut best: Option<([usize; 3], [f64; 2], f64)> = None;
        for p in 0..np {
            if b.contains(&p) {
                continue;
            }
            let mut tri = b;
            tri[slot] = p;
            if !Self::dual_feasible(g, tri) {
                continue;
            }
            let Some((dn, tn)) = Self::plane_vertex(a, g, tri) else { continue };
            if best.is_none_or(|(_, _, tb)| tn > tb) {
                best = Some((tri, dn, tn));
            }
        }
        best
    }

    /// The vertex (d, t) of the planes `b` of [`Ctx::predict`], g_k · d − t = −a_k: the Newton
    /// step's system (rows g_k · δx − δt = r_k) with r_k = −a_k.
    #[inline]
    fn plane_vertex<const N: usize>(
        a: &[f64; N],
        g: &[[f64; 2]; N],
        b: [usize; 3],
    ) -> Option<([f64; 2], f64)> {
        let s = Self::newton_step(&b.map(|k| -a[k]), &b.map(|k| g[k]))?;
        Some(([s[0], s[1]], s[2]))
    }

    /// Whether the planes `b` make a dual feasible basis: no negative weight (gradients that
    /// surround the origin; `false` when singular).
    ///
    /// (The weights are the cofactors over their sum: a cofactor of the opposite sign to the
    /// sum rejects the triple before the singularity test of [`weights3`] and its division,
    /// as most candidates are rejected.)
    #[inline]
    pub(super) fn dual_feasible<const N: usize>(g: &[[f64; 2]; N], b: [usize; 3]) -> bool {
        let v = [g[b[0]], g[b[1]], g[b[2]]];
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        let c = [cross(v[1], v[2]), cross(v[2], v[0]), cross(v[0], v[1])];
        let det = c[0] + c[1] + c[2];
        if c.iter().any(|&ck| ck * det < 0.0) {
            return false;
        }
        weights3(&v, [1.0; 3]).is_some_and(|w| !w.iter().any(|&wk| wk < 0.0))
    }
}

/// A predicted support ([`Ctx::predict`]) and its linearised all-active point (x, t).
type Prediction = ([usize; 3], ([f64; 2], f64));
