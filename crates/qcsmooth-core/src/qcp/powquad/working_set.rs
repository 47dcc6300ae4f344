//! Changing the working set: which member leaves (ratio test, negative multipliers), which
//! violated family enters and where its Newton starts, and the shedding and settling of a
//! working set before the next pivot.

use super::*;

/// For a full working set whose last member has just entered: the member (not that one) whose
/// multiplier is the most negative at the vertex of the linearisation at the current point
/// (the vertex's multipliers solve Σ m_k (g_k, gt_k) = −e_t), which should leave before
/// Newton; `None` when every one is nonnegative or the system is singular.
pub(super) fn predicted_leaving<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &State<D>,
) -> Option<usize> {
    let n = D + 1;
    if st.n != n {
        return None;
    }
    let mut jac = [0.0; MAXM * MAXM];
    let mut w = [0.0; MAXW];
    for k in 0..n {
        let (g, gt, _, _) = vertex_row(fams, hs, st.members[k], &st.x, st.t);
        jac[k * n..k * n + D].copy_from_slice(&g);
        jac[k * n + D] = gt;
        w[k] = match st.members[k] {
            Member::Family(i) => fams[i as usize].lin_at(&st.x),
            Member::Wall(j) => hs.norm(j, &st.x),
        };
    }
    let mut piv: Piv = [0; MAXM];
    let mut m = [0.0; MAXM];
    m[D] = -1.0;
    if !small::factor(&mut jac[..n * n], n, &mut piv)
        || !small::solve_transposed(&jac[..n * n], n, &piv, &mut m[..n])
    {
        return None;
    }
    let mut worst: Option<(f64, usize)> = None;
    for k in 0..n - 1 {
        let s = m[k] * w[k];
        if s < -MULTIPLIER_TOL && worst.is_none_or(|(b, _)| s < b) {
            worst = Some((s, k));
        }
    }
    worst.map(|w| w.1)
}

/// Multipliers of the working set that best satisfy stationarity at its current point (least
/// squares: min |Σ m_k (g_k, gt_k) + e_t|), as a start for Newton; they replace the state's
/// when all are nonnegative.
pub(super) fn least_squares_multipliers<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &mut State<D>,
) {
    let m = st.n;
    let mut cols = [[0.0; MAXM]; MAXW];
    for k in 0..m {
        let (g, gt, _, _) = vertex_row(fams, hs, st.members[k], &st.x, st.t);
        cols[k][..D].copy_from_slice(&g);
        cols[k][D] = gt;
    }
    let mut a = [0.0; MAXM * MAXM];
    let mut b = [0.0; MAXM];
    for i in 0..m {
        for j in 0..m {
            a[i * m + j] = (0..=D).map(|c| cols[i][c] * cols[j][c]).sum();
        }
        b[i] = -cols[i][D];
    }
    let mut piv: Piv = [0; MAXM];
    if small::factor(&mut a[..m * m], m, &mut piv)
        && small::solve(&a[..m * m], m, &piv, &mut b[..m])
        && b[..m].iter().all(|&v| v >= 0.0)
    {
        st.mult[..m].copy_from_slice(&b[..m]);
    }
}

/// The working set of `st` started at x0 (t the largest of its families there, multipliers
/// 1 / (n L) on its n families, none on its halfspaces); `None` when x0 is outside a family's
/// domain or the set has no family.
pub(super) fn at_start<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    st: &State<D>,
    x0: &[f64; D],
) -> Option<State<D>> {
    let mut s = *st;
    s.x = *x0;
    s.t = f64::NEG_INFINITY;
    let mut n_fam = 0;
    for k in 0..s.n {
        if let Member::Family(i) = s.members[k] {
            let f = &fams[i as usize];
            if !(f.lin_at(x0) > 0.0) {
                return None;
            }
            s.t = s.t.max(f.value(x0));
            n_fam += 1;
        }
    }
    if n_fam == 0 || !s.t.is_finite() {
        return None;
    }
    for k in 0..s.n {
        s.mult[k] = match s.members[k] {
            Member::Family(i) => 1.0 / (n_fam as f64 * fams[i as usize].lin_at(x0)),
            Member::Wall(_) => 0.0,
        };
    }
    Some(s)
}

/// Removes member `k` from the working set.
pub(super) fn remove<const D: usize>(st: &mut State<D>, k: usize) {
    for i in k..st.n - 1 {
        st.members[i] = st.members[i + 1];
        st.mult[i] = st.mult[i + 1];
    }
    st.n -= 1;
}

/// The member leaving a full working set when `e` enters (the ratio test of a dual simplex
/// step on the linearisation at the current point): with G the constraint gradients of the
/// working set in (x, t) space and G c the gradient of `e`, the member minimising ν_k / c_k
/// over c_k > 0.
pub(super) fn leaving<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &State<D>,
    e: Member,
) -> Option<usize> {
    let n = st.n;
    debug_assert_eq!(n, D + 1);
    let mut a = [0.0; MAXM * MAXM];
    for k in 0..n {
        let rw = row(fams, hs, st.members[k], &st.x, st.t);
        // column k of G
        for i in 0..D {
            a[i * n + k] = rw.g[i];
        }
        a[D * n + k] = rw.gt;
    }
    let re = row(fams, hs, e, &st.x, st.t);
    let mut c = [0.0; MAXM];
    c[..D].copy_from_slice(&re.g);
    c[D] = re.gt;
    let mut piv: Piv = [0; MAXM];
    if !small::factor(&mut a[..n * n], n, &mut piv) || !small::solve(&a[..n * n], n, &piv, &mut c[..n]) {
        return None;
    }
    let mut best: Option<(f64, usize)> = None;
    for k in 0..n {
        if c[k] > 1e-14 {
            let r = st.mult[k].max(0.0) / c[k];
            if best.is_none_or(|(b, _)| r < b) {
                best = Some((r, k));
            }
        }
    }
    best.map(|b| b.1)
}

/// The scaled multiplier of working-set member k (ν L for a family: its λ in q units; μ |a|
/// for a halfspace).
pub(super) fn scaled_mult<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &State<D>,
    k: usize,
) -> f64 {
    match st.members[k] {
        Member::Family(i) => st.mult[k] * fams[i as usize].lin_at(&st.x),
        Member::Wall(j) => st.mult[k] * hs.norm(j, &st.x),
    }
}

/// Whether member `m` is violated at (x, t) beyond `vtol` (relative for a family, a distance
/// for a halfspace).
pub(super) fn violated<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    m: Member,
    st: &State<D>,
    vtol: f64,
) -> bool {
    match m {
        Member::Family(i) => fams[i as usize].exceeds(&st.x, st.t + vtol * (1.0 + st.t.abs())),
        Member::Wall(j) => hs.violated(j, &st.x, vtol),
    }
}

/// Whether `st` (Newton converged on its working set) is the optimum of the members of `pool`:
/// nonnegative multipliers and every member of the pool held.
pub(super) fn settles<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &State<D>,
    pool: &State<D>,
    vtol: f64,
) -> bool {
    (0..st.n).all(|k| scaled_mult(fams, hs, st, k) >= -MULTIPLIER_TOL)
        && pool.members[..pool.n]
            .iter()
            .all(|&m| st.members[..st.n].contains(&m) || !violated(fams, hs, m, st, vtol))
}

/// Newton on the working set, members with negative multipliers leaving one at a time.
pub(super) fn shed<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &mut State<D>,
    tol: f64,
    stats: &mut PowQuadStats,
) -> bool {
    let entering = st.members[st.n - 1];
    let start = *st;
    loop {
        let converged = newton(fams, hs, st, tol, stats);
        // The member with the most negative multiplier (at the converged point, or where
        // Newton stalled: a member that should not be active pulls the wrong way) leaves.
        let mut worst: Option<(f64, usize)> = None;
        for k in 0..st.n {
            let s = scaled_mult(fams, hs, st, k);
            if s < -MULTIPLIER_TOL
                && (converged || st.members[k] != entering)
                && worst.is_none_or(|(w, _)| s < w)
            {
                worst = Some((s, k));
            }
        }
        match worst {
            None => return converged,
            Some(_) if st.n == 1 => return false,
            Some((_, k)) => {
                let m = st.members[k];
                if converged {
                    remove(st, k);
                } else {
                    // Restart from the entry point without that member (and those gone).
                    let mut fresh = start;
                    fresh.n = 0;
                    for j in 0..start.n {
                        if st.members[..st.n].contains(&start.members[j]) && start.members[j] != m {
                            fresh.members[fresh.n] = start.members[j];
                            fresh.mult[fresh.n] = start.mult[j];
                            fresh.n += 1;
                        }
                    }
                    *st = fresh;
                }
            }
        }
    }
}

/// The optimum of the members of `pool` (its last member just entered, violated at the
/// optimum of the others): first the working set `guess` refined by [`shed`], else the
/// subsets of the pool containing the entering member, largest first (the basis computation
/// of an LP-type pivot), each solved by Newton from the pool's point; `Err` when none settles.
#[allow(clippy::too_many_arguments)]
pub(super) fn settle<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    x0: &[f64; D],
    pool: &State<D>,
    mut guess: State<D>,
    tol: f64,
    vtol: f64,
    stats: &mut PowQuadStats,
) -> Result<State<D>, u8> {
    if guess.n <= D {
        least_squares_multipliers(fams, hs, &mut guess);
    }
    let first = guess;
    if shed(fams, hs, &mut guess, tol, stats) && settles(fams, hs, &guess, pool, vtol) {
        return Ok(guess);
    }
    if let Some(mut g) = at_start(fams, &first, x0) {
        if shed(fams, hs, &mut g, tol, stats) && settles(fams, hs, &g, pool, vtol) {
            return Ok(g);
        }
    }
    let others = pool.n - 1;
    for size in (0..=others.min(D)).rev() {
        for mask in 0u32..(1 << others) {
            if mask.count_ones() as usize != size {
                continue;
            }
            let mut s = *pool;
            s.n = 0;
            for j in 0..others {
                if mask & (1 << j) != 0 {
                    s.members[s.n] = pool.members[j];
                    s.mult[s.n] = pool.mult[j];
                    s.n += 1;
                }
            }
            s.members[s.n] = pool.members[others];
            s.mult[s.n] = pool.mult[others];
            s.n += 1;
            let start = s;
            if newton(fams, hs, &mut s, tol, stats) && settles(fams, hs, &s, pool, vtol) {
                return Ok(s);
            }
            // From the pool's point (on the walls of the last working set, where an entering
            // family may be steep) Newton can fail; from x0, strictly inside, it seldom does.
            if let Some(mut s) = at_start(fams, &start, x0) {
                if newton(fams, hs, &mut s, tol, stats) && settles(fams, hs, &s, pool, vtol) {
                    return Ok(s);
                }
            }
        }
    }
    Err(decline::NEWTON)
}

/// Where Newton on a working set W + {b} starts (W's optimum at x_W, b violated there).
pub(super) enum EntryStart<const D: usize> {
    /// b's minimiser (and its level) holds W: the optimum of W + {b}, b alone.
    Alone([f64; D], f64),
    /// About where the level of W and q_b cross on the segment from x_W to b's minimiser,
    /// and the level there.
    Cross([f64; D], f64),
    /// Neither (a domain left on the segment): Newton from x_W.
    None,
}

/// Largest working set whose entering family starts Newton from [`entry_start`].
pub(super) const CROSS_MEMBERS: usize = 1;
/// Evaluations of the crossing search of [`entry_start`].
pub(super) const CROSS_EVALS: usize = 8;

/// The start of Newton when family b enters the working set `st` (its optimum; families
/// only, fewer than d+1 of them), where Newton from st's point would take several more
/// iterations: b's minimiser xb if every member holds there, else the point of the segment
/// [x_W, xb] where max_W q = q_b (regula falsi with the Illinois modification, to about 1e-3
/// relative: only a start), which bounds the level of W + {b} from above and is near its
/// optimum for these nearly round families.
pub(super) fn entry_start<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    st: &State<D>,
    b: &F,
) -> EntryStart<D> {
    let mut w = [0usize; MAXW];
    for k in 0..st.n {
        match st.members[k] {
            Member::Family(i) => w[k] = i as usize,
            Member::Wall(_) => return EntryStart::None,
        }
    }
    let w = &w[..st.n];
    let xa = st.x;
    let level = |x: &[f64; D]| w.iter().fold(f64::NEG_INFINITY, |m, &i| m.max(fams[i].value(x)));
    let Some(xb) = b.minimiser() else {
        return EntryStart::None;
    };
    let tb = b.value(&xb);
    let ta_b = level(&xb);
    if !tb.is_finite() {
        return EntryStart::None;
    }
    if ta_b <= tb {
        return EntryStart::Alone(xb, tb);
    }
    let at = |s: f64| {
        let mut x = xa;
        for i in 0..D {
            x[i] += s * (xb[i] - xa[i]);
        }
        x
    };
    // φ(s) = max_W q − q_b: negative at 0 (b violated at x_W), positive at 1.
    let phi = |s: f64| {
        let x = at(s);
        let (u, v) = (level(&x), b.value(&x));
        (u - v, u.max(v))
    };
    let (mut s0, mut f0) = (0.0, level(&xa) - b.value(&xa));
    let (mut s1, mut f1) = (1.0, ta_b - tb);
    if !(f0 < 0.0) || !(f1 > 0.0) || !f1.is_finite() {
        return EntryStart::None;
    }
    let mut side = 0i8;
    let mut best = None;
    for _ in 0..CROSS_EVALS {
        // Regula falsi where both ends are finite, else bisection.
        let s = if f0.is_finite() { (s0 * f1 - s1 * f0) / (f1 - f0) } else { 0.5 * (s0 + s1) };
        let (f, t) = phi(s);
        if !t.is_finite() {
            return EntryStart::None;
        }
        best = Some((s, t));
        if f.abs() <= 1e-3 * t.abs() {
            break;
        }
        if f < 0.0 {
            s0 = s;
            f0 = f;
            if side == -1 {
                f1 *= 0.5;
            }
            side = -1;
        } else {
            s1 = s;
            f1 = f;
            if side == 1 && f0.is_finite() {
                f0 *= 0.5;
            }
            side = 1;
        }
    }
    match best {
        Some((s, t)) => EntryStart::Cross(at(s), t),
        None => EntryStart::None,
    }
}

/// The most violated constraint at (x, t), members of the working set skipped: when x is
/// outside some families' domains, the family farthest outside (as a distance: it enters as a
/// family, its Newton then started from x0, rather than through its cell's kernel wall, which
/// would be inactive once the family is: the family grows without bound towards it); else
/// the family of largest q − t; else the most violated halfspace (as a distance).
pub(super) fn most_violated<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    st: &State<D>,
    vtol: f64,
) -> Option<Member> {
    let inw = |m: Member| st.members[..st.n].contains(&m);
    let tol = st.t + vtol * (1.0 + st.t.abs());
    let mut best: Option<(f64, u32)> = None;
    let mut outside: Option<(f64, u32)> = None;
    for (i, f) in fams.iter().enumerate() {
        let (l, n) = f.lin_num(&st.x);
        if !(l > 0.0) {
            if !f.grows_at_own_wall() {
                // (its cell's kernel wall enters instead, in the scan of the halfspaces)
                continue;
            }
            let k = f.lin_grad();
            let d = -l / dot(k, k).sqrt();
            if outside.is_none_or(|(b, _)| d > b) && !inw(Member::Family(i as u32)) {
                outside = Some((d, i as u32));
            }
            continue;
        }
        if outside.is_some() {
            continue;
        }
        // (A filter before the division: q ≤ tol whenever n ≤ (1 − 1e-9) tol l, tol > 0.)
        if tol > 0.0 && n <= (1.0 - 1e-9) * tol * l {
            continue;
        }
        let q = n / l;
        if q > tol && best.is_none_or(|(b, _)| q > b) && !inw(Member::Family(i as u32)) {
            best = Some((q, i as u32));
        }
    }
    if let Some((_, i)) = outside.or(best) {
        return Some(Member::Family(i));
    }
    let mut wall: Option<(f64, u32)> = None;
    for (j, h) in hs.hs.iter().enumerate() {
        let v = h.violation(&st.x);
        if v > 0.0 {
            let d = v / dot(h.a, h.a).sqrt();
            if d > vtol && wall.is_none_or(|(b, _)| d > b) && !inw(Member::Wall(j as u32)) {
                wall = Some((d, j as u32));
            }
        }
    }
    if let Some(q) = hs.quad {
        // (its violation as a distance to first order, q / |∇q|)
        let j = hs.hs.len() as u32;
        let v = q.value(&st.x);
        if v > 0.0 {
            let d = v / hs.norm(j, &st.x);
            if d > vtol && wall.is_none_or(|(b, _)| d > b) && !inw(Member::Wall(j)) {
                wall = Some((d, j));
            }
        }
    }
    wall.map(|(_, j)| Member::Wall(j))
}
