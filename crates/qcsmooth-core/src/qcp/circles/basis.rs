//! A pivot's basis computation ([`basis_of`]): the supports of the subproblem that contain the
//! violator, in the order they are tried, and the test that accepts one ([`Ctx::try_support`]:
//! its all-active point, activity, KKT multipliers ([`Ctx::multipliers`]) and the subproblem's
//! other constraints); a starting support is tried against its own subproblem
//! ([`Ctx::try_on_its_own`]).

use super::*;

impl Ctx<'_> {
    /// KKT multipliers of a support from its members' gradients (a family's) or normals (a
    /// line's) `v` at its point: nonnegative, families summing to 1, stationary.
    #[inline]
    pub(super) fn multipliers(&self, ids: &[usize], v: &[[f64; 2]; 3]) -> Option<[f64; 3]> {
        let fam = |k: usize| if self.is_fam(ids[k]) { 1.0 } else { 0.0 };
        let w = match ids.len() {
            1 => [1.0, 0.0, 0.0],
            2 => {
                if self.is_fam(ids[1]) {
                    let d = [v[1][0] - v[0][0], v[1][1] - v[0][1]];
                    let dd = dot(d, d);
                    if !(dd > 0.0) {
                        return None;
                    }
                    let l = dot(v[1], d) / dd;
                    [l, 1.0 - l, 0.0]
                } else {
                    [1.0, -dot(v[0], v[1]), 0.0]
                }
            }
            3 => weights3(&[v[0], v[1], v[2]], [fam(0), fam(1), fam(2)])?,
            _ => return None,
        };
        let wmax = w.iter().fold(0.0f64, |m, &a| acc_max(m, a.abs()));
        let mut res = [0.0; 2];
        // The size of the terms (1-norms: within √2 of the Euclidean sizes, without roots).
        let mut mag = 0.0;
        for k in 0..ids.len() {
            if !(w[k] >= -KKT_SIGN_TOL * wmax.max(1.0)) {
                return None;
            }
            res[0] += w[k] * v[k][0];
            res[1] += w[k] * v[k][1];
            mag += w[k].abs() * (v[k][0].abs() + v[k][1].abs());
        }
        let lim = KKT_RESIDUAL_TOL * mag.max(1.0);
        if !(dot(res, res) <= lim * lim) {
            return None;
        }
        Some(w)
    }

    /// Tries one support: its point, domains, activity, multipliers, then every constraint in
    /// `others` and the bounding box ([`Ctx::in_box`]: its faces need not be among `others`);
    /// on success writes it to `out` and returns `true`.
    fn try_support(
        &self,
        ids: &[usize],
        t_lo: f64,
        hint: &([f64; 2], f64),
        others: &[usize],
        out: &mut Cand,
    ) -> bool {
        let (pts, np) = self.points(ids, t_lo, hint);
        'point: for &(x, t) in &pts[..np] {
            if !(x[0].is_finite() && x[1].is_finite() && t.is_finite()) {
                continue;
            }
            if t_lo.is_finite() && t < t_lo - VIOLATION_TOL * (1.0 + t_lo.abs()) {
                continue;
            }
            // Each member in its domain and active, with its gradient (a family's value and
            // gradient from one division).
            let (mut v, mut qs) = ([[0.0; 2]; 3], [f64::NEG_INFINITY; 3]);
            for (k, &id) in ids.iter().enumerate() {
                if self.is_fam(id) {
                    let Some((q, g)) = self.fams[id].value_grad(&x) else { continue 'point };
                    if !level_active(q, t) {
                        continue 'point;
                    }
                    (qs[k], v[k]) = (q, g);
                } else {
                    let line = self.line(id);
                    if !line_active(line, &x) {
                        continue 'point;
                    }
                    v[k] = line.0;
                }
            }
            // (Members among `others` hold too: active within ACTIVE_TOL < VIOLATION_TOL.)
            const _: () = assert!(ACTIVE_TOL < VIOLATION_TOL);
            for &o in others {
                if !self.holds(o, &x, t) {
                    continue 'point;
                }
            }
            if !self.in_box(&x) {
                continue 'point;
            }
            let Some(w) = self.multipliers(ids, &v) else { continue };
            (out.x, out.t, out.n, out.w, out.v, out.q) = (x, t, ids.len(), w, v, qs);
            out.ids = first_three(ids);
            return true;
        }
        false
    }

    /// [`Ctx::try_support`] of a support (sorted, families first) against its own subproblem:
    /// the guards of its families and the box faces. A point that passes is that subproblem's
    /// optimum, a valid starting basis.
    pub(super) fn try_on_its_own(&self, ids: &[usize], hint: &([f64; 2], f64), out: &mut Cand) -> bool {
        let mut others = [0usize; 3];
        let mut no = 0;
        for &id in ids.iter().filter(|&&id| self.is_fam(id)) {
            others[no] = self.nf + self.fams[id].guard as usize;
            no += 1;
        }
        self.try_support(ids, f64::NEG_INFINITY, hint, &others[..no], out)
    }
}

/// The supports (sorted) a basis computation has tried, so that a later stage skips them.
/// (Ids as u32: a smaller array to clear per basis computation; an id that does not fit is
/// not recorded, and is then merely tried again.)
#[derive(Default)]
struct Tried {
    keys: [[u32; 3]; 16],
    n: usize,
}

impl Tried {
    fn key(ids: &[usize]) -> Option<[u32; 3]> {
        let mut key = [u32::MAX; 3];
        for (k, &id) in ids.iter().enumerate() {
            key[k] = u32::try_from(id).ok().filter(|&i| i != u32::MAX)?;
        }
        Some(key)
    }

    /// Records `ids` (at most three) while there is room.
    fn record(&mut self, ids: &[usize]) {
        if let (true, Some(key)) = (self.n < self.keys.len(), Tried::key(ids)) {
            self.keys[self.n] = key;
            self.n += 1;
        }
    }

    /// Whether `ids` is among the recorded supports.
    fn has(&self, ids: &[usize]) -> bool {
        Tried::key(ids).is_some_and(|key| self.keys[..self.n].contains(&key))
    }
}

/// The optimum of the subproblem over `members` (plus the guards of its families and the box),
/// whose support must contain `j`: first the supports made of j and previous basis members,
/// then every support over the whole subproblem. `prev_v`: the gradients (normals for lines)
/// of the previous members at `hint.0`, as [`Cand::v`] keeps them. Writes the support found to
/// `out` (`false`: none).
#[allow(clippy::too_many_arguments)]
pub(super) fn basis_of(
    ctx: &Ctx<'_>,
    prev: &[usize],
    prev_v: &[[f64; 2]; 3],
    j: usize,
    t_lo: f64,
    hint: &([f64; 2], f64),
    calls: &mut usize,
    out: &mut Cand,
) -> bool {
    // The subproblem's constraints: j, prev, guards of the families, box faces.
    let mut all = [0usize; 16];
    let mut na = 0;
    let push = |all: &mut [usize; 16], na: &mut usize, id: usize| {
        if !all[..*na].contains(&id) && *na < 16 {
            all[*na] = id;
            *na += 1;
        }
    };
    // (j is not in prev, which holds distinct ids: a basis.)
    debug_assert!(prev.len() <= 3 && !prev.contains(&j));
    all[0] = j;
    all[1..=prev.len()].copy_from_slice(prev);
    na += 1 + prev.len();
    // The guards of the members (the guards themselves have none).
    let members = na;
    for k in 0..members {
        let id = all[k];
        if ctx.is_fam(id) {
            push(&mut all, &mut na, ctx.nf + ctx.fams[id].guard as usize);
        }
    }
    // (What the support computations check besides the box, which they always check.)
    let checked = na;
    let box0 = ctx.nf + ctx.lines.len() - BOX_FACES;
    // (The guards are kernel lines: only j or a previous member can be a box face.)
    for b in box0..box0 + BOX_FACES {
        if b != j && !prev.contains(&b) {
            all[na] = b;
            na += 1;
        }
    }
    let (all, others) = (&all[..na], &all[..checked]);
    // Quick path: j with subsets of prev, smallest first.
    let np = prev.len();
    debug_assert!(np <= 3, "a basis has at most three members");
    let mut tried = Tried::default();
    // Order: triples (j and two of prev), most promising first — the one whose multipliers,
    // from the gradients at the old optimum, are most nearly nonnegative (the ratio test of a
    // dual simplex step on the linearised program) — then pairs (the most nearly opposite
    // gradients first), then j alone, then the other triples whose linearised multipliers are
    // clearly negative (below LATE_SCORE; on the sweep benchmark about 1 in 60 of them is the
    // support).
    let mut masks = [0u32; 7];
    let mut nm = 0;
    // The violator's gradient at the old optimum, for the rankings below (which rank only
    // a family's pairs and triples with at least two previous members).
    let gj = if np >= 2 && ctx.is_fam(j) { ctx.fams[j].grad(&hint.0) } else { [0.0; 2] };
    let (mut late, mut nl) = ([0u32; 3], 0);
    for size in (0..=np.min(2)).rev() {
        let first = nm;
        // The subsets of prev (at most three members) of this size, as bit masks.
        const BY_SIZE: [&[u32]; 3] = [&[0], &[1, 2, 4], &[3, 5, 6]];
        for &mask in BY_SIZE[size] {
            if mask < (1 << np) {
                masks[nm] = mask;
                nm += 1;
            }
        }
        if size == 2 && nm - first > 1 && ctx.is_fam(j) {
            let fam = |id: usize| if ctx.is_fam(id) { 1.0 } else { 0.0 };
            let gp = prev_v;
            let mut score = [f64::NEG_INFINITY; 3];
            for (slot, &mask) in masks[first..nm].iter().enumerate() {
                // The two previous members of the mask, in order (their gradients read
                // straight from `prev_v`: copied into a local array first, they were stored
                // and reloaded at an offset, a store-forwarding stall).
                let (k0, k1) =
                    (mask.trailing_zeros() as usize, (mask & (mask - 1)).trailing_zeros() as usize);
                if let Some(w) = weights3(&[gj, gp[k0], gp[k1]], [1.0, fam(prev[k0]), fam(prev[k1])]) {
                    let wmax = w.iter().fold(0.0f64, |a, &b| acc_max(a, b.abs()));
                    if wmax > 0.0 {
                        score[slot] = w.iter().fold(f64::INFINITY, |a, &b| a.min(b)) / wmax;
                    }
                }
            }
            let k = nm - first;
            // Highest score first (a stable sort of at most three).
            let mut order = [0usize, 1, 2];
            for a in 1..k {
                let mut b = a;
                while b > 0 && score[order[b]].total_cmp(&score[order[b - 1]]).is_gt() {
                    order.swap(b, b - 1);
                    b -= 1;
                }
            }
            let orig = [masks[first], masks[first + 1], masks[(first + 2).min(nm - 1)]];
            for (slot, &o) in order[..k].iter().enumerate() {
                masks[first + slot] = orig[o];
            }
            // (Sorted: the clearly negative ones are last.) The best one stays first.
            while nm - first > 1 && !(score[order[nm - first - 1]] >= LATE_SCORE) {
                nm -= 1;
                late[nl] = masks[nm];
                nl += 1;
            }
        }
        if size == 1 && nm - first > 1 && ctx.is_fam(j) {
            // Pairs: j with the previous member whose gradient (a line's normal) at the old
            // optimum is most nearly opposite to j's first — at a pair's all-active point the
            // two are opposite (on random 6-triangle stars, the first so ranked was the
            // support in 81 of 83 pivots to a pair). Key: cos² with the cosine's sign, times
            // |∇q_j|² (common to all).
            let key = |mask: u32| {
                let g = prev_v[mask.trailing_zeros() as usize];
                let d = dot(gj, g);
                d * d.abs() / dot(g, g)
            };
            let pairs = &mut masks[first..nm];
            let mut keys = [0.0; 3];
            for (k, &m) in pairs.iter().enumerate() {
                keys[k] = key(m);
            }
            for a in 1..pairs.len() {
                let mut b = a;
                while b > 0 && keys[b] < keys[b - 1] {
                    pairs.swap(b, b - 1);
                    keys.swap(b, b - 1);
                    b -= 1;
                }
            }
            // The best pair right after the best triple: when that triple fails, the support
            // is more often the pair than the next triple (there, 6 of 37 times).
            if first > 1 {
                masks[1..=first].rotate_right(1);
            }
        }
    }
    for k in (0..nl).rev() {
        masks[nm] = late[k];
        nm += 1;
    }
    for &mask in &masks[..nm] {
        {
            let mut ids = [j, 0, 0];
            let mut n = 1;
            for (k, &b) in prev.iter().enumerate() {
                if mask & (1 << k) != 0 {
                    ids[n] = b;
                    n += 1;
                }
            }
            sorted(&mut ids[..n], ctx.nf);
            // (These subsets are distinct: only recorded, for the stages below.)
            tried.record(&ids[..n]);
            *calls += 1;
            if ctx.try_support(&ids[..n], t_lo, hint, others, out) {
                return true;
            }
        }
    }
    // Then j with one previous family and a guard of j's or of that family's (a kernel line):
    // the usual new support when the optimum reaches the kernel's margin, found here in a
    // few tries instead of the tens of the enumeration below.
    let guard_of = |id: usize| if ctx.is_fam(id) { ctx.nf + ctx.fams[id].guard as usize } else { usize::MAX };
    for &b in prev {
        if !ctx.is_fam(b) {
            continue;
        }
        for g in [guard_of(j), guard_of(b)] {
            if g == usize::MAX || g == j || prev.contains(&g) {
                continue;
            }
            let mut ids = [j, b, g];
            sorted(&mut ids, ctx.nf);
            if tried.has(&ids) {
                continue;
            }
            tried.record(&ids);
            *calls += 1;
            if ctx.try_support(&ids, t_lo, hint, others, out) {
                return true;
            }
        }
    }
    // Every support over the subproblem, smallest first.
    let attempt = |ids: &mut [usize], calls: &mut usize, out: &mut Cand| -> bool {
        if !ids.iter().any(|&i| ctx.is_fam(i)) {
            return false;
        }
        sorted(ids, ctx.nf);
        if tried.has(ids) {
            return false;
        }
        *calls += 1;
        ctx.try_support(ids, t_lo, hint, others, out)
    };
    // The violator j (= all[0]) is active at the new optimum (the old optimum satisfies every
    // line of the subproblem and violates j), so the supports containing it come first; the
    // others only guard against rounding at degenerate optima.
    for first in [0..1, 1..na] {
        for a in first.clone() {
            if attempt(&mut [all[a]], calls, out) {
                return true;
            }
        }
        for a in first.clone() {
            for b in a + 1..na {
                if attempt(&mut [all[a], all[b]], calls, out) {
                    return true;
                }
            }
        }
        for a in first.clone() {
            for b in a + 1..na {
                for c in b + 1..na {
                    if attempt(&mut [all[a], all[b], all[c]], calls, out) {
                        return true;
                    }
                }
            }
        }
    }
    false
}
