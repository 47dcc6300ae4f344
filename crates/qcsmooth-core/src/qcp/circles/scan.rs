//! The optimality scan at a basis point ([`Ctx::violator`]), and the listing of the families not
//! certainly below a level without a division ([`Ctx::list_above`], [`Ctx::for_each_above`]),
//! which the prediction uses too.

use super::*;

impl Ctx<'_> {
    /// Lists in `listed` the families (at most [`SCAN_CHUNK`]) not certainly at most `low` at
    /// x — outside their domain, or N(x) > low D(x) — and returns how many: without a division,
    /// and without branching on each family (a few of many pass, in no pattern a branch
    /// predictor learns).
    #[inline]
    pub(super) fn list_above(&self, x: &[f64; 2], low: f64, listed: &mut [u8; SCAN_CHUNK]) -> usize {
        debug_assert!(self.fams.len() <= SCAN_CHUNK);
        if x[0] == 0.0 && x[1] == 0.0 {
            // At the origin (where a warm solve starts: the vertex in its program's frame), N
            // and D are the constants c and e, bit for bit.
            return self.list_above_by(low, listed, |f| f.c, |f| f.e);
        }
        self.list_above_by(low, listed, |f| f.num(x), |f| f.den(x))
    }

    /// [`Ctx::list_above`] with the numerators and denominators at x given by `num`, `den`.
    #[inline(always)]
    pub(super) fn list_above_by(
        &self,
        low: f64,
        listed: &mut [u8; SCAN_CHUNK],
        num: impl Fn(&CircleFamily) -> f64,
        den: impl Fn(&CircleFamily) -> f64,
    ) -> usize {
        let mut n = 0;
        if self.triples {
            for (k, tri) in self.fams.chunks_exact(3).enumerate() {
                let d = den(&tri[0]);
                for (j, f) in tri.iter().enumerate() {
                    listed[n] = (3 * k + j) as u8;
                    n += !(d > 0.0 && num(f) <= low * d) as usize;
                }
            }
            return n;
        }
        for (i, f) in self.fams.iter().enumerate() {
            let (nu, d) = (num(f), den(f));
            listed[n] = i as u8;
            n += !(d > 0.0 && nu <= low * d) as usize;
        }
        n
    }

    /// Calls `visit(i, q_i(x))` (as [`CircleFamily::value`] computes it) for each family not
    /// certainly at most `low` at x and not `skip`ped, until it returns `false` (then
    /// `false`). The others are passed without a division. Up to [`SCAN_CHUNK`] families, in
    /// two passes: the ones to visit are listed ([`Ctx::list_above`]), then visited.
    #[inline]
    fn for_each_above(
        &self,
        x: &[f64; 2],
        low: f64,
        skip: impl Fn(usize) -> bool,
        mut visit: impl FnMut(usize, f64) -> bool,
    ) -> bool {
        if self.fams.len() > SCAN_CHUNK {
            for (i, f) in self.fams.iter().enumerate() {
                if let Some(q) = f.value_above(x, low) {
                    if !skip(i) && !visit(i, q) {
                        return false;
                    }
                }
            }
            return true;
        }
        let mut listed = [0u8; SCAN_CHUNK];
        let n = self.list_above(x, low, &mut listed);
        for &i in &listed[..n] {
            let i = i as usize;
            if !skip(i) && !visit(i, self.fams[i].value(x)) {
                return false;
            }
        }
        true
    }

    /// The optimality scan at a basis point: the most violated halfspace or box face, if any,
    /// else the most violated family (`usize::MAX`: none), with the largest family value at
    /// the point when no line is violated (−inf otherwise). `None` when a family's value is
    /// NaN there.
    #[inline]
    pub(super) fn violator(&self, cur: &Cand) -> Option<(usize, f64)> {
        let nf = self.nf;
        // Halfspaces and box faces first: families are only evaluated inside the kernel.
        let mut jv = usize::MAX;
        let mut worst = VIOLATION_TOL;
        for (k, &(a, b)) in self.lines.iter().enumerate() {
            let v = dot(a, cur.x) - b;
            if v > worst && !cur.ids().contains(&(nf + k)) {
                worst = v;
                jv = nf + k;
            }
        }
        let mut tmax = f64::NEG_INFINITY;
        if jv == usize::MAX {
            let lim = cur.t + VIOLATION_TOL * (1.0 + cur.t.abs());
            // A family well below the level (q < low) is neither violated nor the largest
            // value (a support family is active at cur.t): it is passed without a division.
            // The support's own values are known.
            let low = cur.t - SCAN_BELOW * (1.0 + cur.t.abs());
            tmax = cur.q.iter().fold(tmax, |m, &q| acc_max(m, q));
            let mut wq = lim;
            let ok = self.for_each_above(
                &cur.x,
                low,
                |i| cur.ids().contains(&i),
                |i, q| {
                    if q.is_nan() {
                        return false;
                    }
                    tmax = acc_max(tmax, q);
                    if q > wq {
                        wq = q;
                        jv = i;
                    }
                    true
                },
            );
            if !ok {
                return None;
            }
        }
        Some((jv, tmax))
    }
}
