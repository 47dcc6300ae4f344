//! The driver ([`solve_valid_circles_from`]): the program's lines and box, the warm start from a
//! hint (with its prediction), the cold start from the worst families at the centre, the
//! farthest-first pivoting loop, and the certificate it writes (after a slide along a tie).

use super::*;

/// [`solve_circles_from`] for families known to be well formed (each guard indexes `hs`,
/// each s ≥ 0), as the star programs' builders make them: without checking them; `shared`
/// is [`shares_denominators`]`(fams)`, which the builder knows without the test (a solve
/// costs 1% fewer instructions without it on the sweep benchmark). (One argument more than
/// the lint's default: the public [`solve_circles_from`] has the usual seven.)
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_valid_circles_from(
    fams: &[CircleFamily],
    hs: &[Halfspace<2>],
    x0: [f64; 2],
    box_radius: f64,
    start: &Start<'_>,
    shared: bool,
    ws: &mut CircleWorkspace,
    out: &mut Solution<2>,
) -> bool {
    debug_assert!(
        fams.iter().all(|f| (f.guard as usize) < hs.len() && f.s >= 0.0),
        "malformed circle family"
    );
    let Start { hint, centre, predict, at_hint } = *start;
    out.status = Status::Approximate;
    out.basis.clear();
    out.lambda.clear();
    out.active_halfspaces.clear();
    out.mu.clear();
    out.pivots = 0;
    out.basis_calls = 0;
    out.x = x0;
    let nf = fams.len();
    let nh = hs.len();
    if nf == 0 || !(box_radius > 0.0) {
        return false;
    }
    ws.lines.clear();
    for h in hs {
        let l2 = dot(h.a, h.a);
        if !(l2 > 0.0) {
            return false;
        }
        if (l2 - 1.0).abs() <= 4.0 * f64::EPSILON {
            // Already a unit normal (to rounding), as the star programs build them.
            ws.lines.push((h.a, h.b));
        } else {
            let l = l2.sqrt();
            ws.lines.push(([h.a[0] / l, h.a[1] / l], h.b / l));
        }
    }
    // The box's BOX_FACES faces, last.
    for (a, b) in [
        ([1.0, 0.0], x0[0] + box_radius),
        ([-1.0, 0.0], box_radius - x0[0]),
        ([0.0, 1.0], x0[1] + box_radius),
        ([0.0, -1.0], box_radius - x0[1]),
    ] {
        ws.lines.push((a, b));
    }
    // The centre, when it is strictly inside every halfspace and the box, else x0: where a
    // cold search starts and what a tied segment of optima is resolved towards. (Tested only
    // when needed: most warm solves neither start cold nor slide.)
    let lines = &ws.lines;
    let reference = || match centre {
        Some(c) if lines.iter().all(|&(a, b)| dot(a, c) - b < -CENTRE_CLEARANCE) => c,
        _ => x0,
    };
    let ctx = Ctx::new(fams, &ws.lines, nf, shared);
    // The reference, once a cold start has tested it.
    let mut start_ref = None;
    let mut calls = 0;
    let mut cur = Cand::default();
    let mut found = false;
    // Warm start: the hint's all-active point, if it is a KKT point of its own constraints
    // (its guards and the box), is the optimum of its own subproblem — a valid starting basis.
    // Newton starts from x0 at the hint families' worst level there.
    if (1..=3).contains(&hint.len()) && hint.iter().all(|&i| i < nf + nh) && hint.iter().any(|&i| i < nf) {
        let mut ids = [0usize; 3];
        let n = hint.len();
        ids[..n].copy_from_slice(hint);
        sorted(&mut ids[..n], nf);
        let distinct = (1..n).all(|k| ids[k] != ids[k - 1]);
        if distinct {
            // A hint of two or three families: first the support that the program linearised
            // at x0 predicts (the program has changed since the hint was found: on the sweep
            // benchmark this saves about half of the pivots that would follow), then the pair
            // within it; the hint itself only when no prediction is made. (When both fail,
            // the hint too is usually no longer a support, or one that the pivots must leave:
            // a cold start from the centre costs fewer instructions.)
            let mut predicted = false;
            if predict && n >= 2 && ids[n - 1] < nf {
                if let Some(mut pred) = ctx.predict(&ids[..n], &x0, PREDICT_BAND, !at_hint, None) {
                    sorted(&mut pred.0, nf);
                    predicted = true;
                    // (Newton starts at the linearised optimum, also when the prediction is
                    // the hint itself.)
                    found = ctx.try_predicted(&pred, &mut calls, &mut cur);
                }
            }
            if !found && !predicted {
                // (Newton, for three families, starts at their largest value at x0.)
                calls += 1;
                found = ctx.try_on_its_own(&ids[..n], &(x0, f64::NEG_INFINITY), &mut cur);
            }
        }
    }
    // Cold start: the worst families at the start point (the centre, or x0). Any support
    // whose all-active point satisfies its own guards and the box with valid multipliers is
    // the optimum of its own subproblem, so it is a valid starting basis; the highest such
    // level among these few is usually close to the answer (few pivots). Otherwise: the
    // worst family alone.
    if !found {
        // The search starts at the centre when it is strictly inside every halfspace and the
        // box (so inside every family's domain).
        let x0 = reference();
        // (Kept for a slide at the end: the test is not repeated.)
        start_ref = Some(x0);
        // The values and ids of the worst families, largest first (an insertion that shifts
        // the smaller ones down; in two arrays, so that no shift reloads a value stored half
        // by half).
        let mut top_q = [f64::NEG_INFINITY; START_RANK];
        let mut top = [usize::MAX; START_RANK];
        let mut rank = |i: usize, q: f64| {
            if q > top_q[START_RANK - 1] {
                let mut k = START_RANK - 1;
                while k > 0 && q > top_q[k - 1] {
                    top_q[k] = top_q[k - 1];
                    top[k] = top[k - 1];
                    k -= 1;
                }
                top_q[k] = q;
                top[k] = i;
            }
        };
        // (Each family's value and 1 / D kept for the prediction below.)
        let known = &mut ws.at_start;
        // (Every entry is written below before it is read.)
        known.resize(nf, (0.0, 0.0));
        // Families sharing a denominator by triples: one division per triple, its inverse
        // then multiplies each numerator (the ranking needs no more precision); otherwise one
        // per family.
        let group = if ctx.triples { 3 } else { 1 };
        for ((k, fs), kept) in fams.chunks_exact(group).enumerate().zip(known.chunks_exact_mut(group)) {
            let d = fs[0].den(&x0);
            let inv = 1.0 / d;
            let inv_kept = if d > 0.0 { inv } else { f64::NAN };
            for (j, (f, kept)) in fs.iter().zip(kept).enumerate() {
                let q = if d > 0.0 { f.num(&x0) * inv } else { f64::INFINITY };
                if q.is_nan() {
                    return false;
                }
                *kept = (q, inv_kept);
                rank(group * k + j, q);
            }
        }
        let known = &known[..];
        let (t0, j0) = (top_q[0], top[0]);
        if !t0.is_finite() {
            return false;
        }
        let ranked = top.iter().take_while(|&&i| i != usize::MAX).count();
        let try_start = |ids: &mut [usize], calls: &mut usize, cur: &mut Cand| {
            sorted(ids, nf);
            *calls += 1;
            ctx.try_on_its_own(ids, &(x0, t0), cur)
        };
        // Only the triples whose gradients at x0 surround the origin (their all-active point
        // is then likely a KKT point): trying the others too costs more Newton solves than the
        // pivots they save.
        let mut grads = [[0.0; 2]; START_RANK];
        for k in 0..ranked {
            let (q, inv) = known[top[k]];
            grads[k] = if inv > 0.0 { fams[top[k]].grad_from(&x0, q, inv) } else { fams[top[k]].grad(&x0) };
        }
        let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
        let surrounds = |a: usize, b: usize, c: usize| {
            let (s1, s2, s3) =
                (cross(grads[a], grads[b]), cross(grads[b], grads[c]), cross(grads[c], grads[a]));
            (s1 >= 0.0 && s2 >= 0.0 && s3 >= 0.0) || (s1 <= 0.0 && s2 <= 0.0 && s3 <= 0.0)
        };
        // Before the first of these triples, the support that the program linearised at x0
        // predicts from it (from the planes of the families within COLD_BAND of its level,
        // and at any distance: a cold start may be far from the optimum).
        let mut to_predict = predict;
        'search: for c in 2..ranked {
            for b in 1..c {
                for a in 0..b {
                    if !surrounds(a, b, c) {
                        continue;
                    }
                    let mut tri = [top[a], top[b], top[c]];
                    if to_predict {
                        to_predict = false;
                        sorted(&mut tri, nf);
                        if let Some(mut pred) = ctx.predict(&tri, &x0, COLD_BAND, false, Some(known)) {
                            sorted(&mut pred.0, nf);
                            if ctx.try_predicted(&pred, &mut calls, &mut cur) {
                                found = true;
                                break 'search;
                            }
                        }
                    }
                    if try_start(&mut tri, &mut calls, &mut cur) {
                        found = true;
                        break 'search;
                    }
                }
            }
        }
        if !found {
            'pairs: for b in 1..ranked.min(3) {
                for a in 0..b {
                    if try_start(&mut [top[a], top[b]], &mut calls, &mut cur) {
                        found = true;
                        break 'pairs;
                    }
                }
            }
        }
        if !found {
            // The worst disk family alone (with its guard, a bounded subproblem), else the
            // worst family: a halfplane family alone is bounded only by the box, and the
            // pivots back from the box corner cost more than a start at a lower level.
            let jd = top[..ranked].iter().copied().find(|&i| fams[i].s > 0.0).unwrap_or(j0);
            found =
                basis_of(&ctx, &[], &[[0.0; 2]; 3], jd, f64::NEG_INFINITY, &(x0, t0), &mut calls, &mut cur);
        }
    }
    if !found {
        out.basis_calls = calls;
        return false;
    }
    let mut pivots = 0;
    loop {
        let Some((jv, mut tmax)) = ctx.violator(&cur) else { return false };
        if jv == usize::MAX {
            // Optimal; box faces must not be part of the answer.
            if cur.ids().iter().any(|&id| id >= nf + nh) {
                return false;
            }
            ws.warm = cur.ids;
            ws.warm_n = cur.n;
            if let Some((c, t)) = ctx.slide(&cur, || start_ref.unwrap_or_else(reference)) {
                (cur, tmax) = (c, t);
            }
            out.status = Status::Optimal;
            out.x = cur.x;
            out.t = tmax;
            let ids = cur.ids;
            let mut ord = [0usize, 1, 2];
            ord[..cur.n].sort_by_key(|&k| ids[k]);
            for &k in &ord[..cur.n] {
                let id = ids[k];
                if id < nf {
                    out.basis.push(id);
                    out.lambda.push(cur.w[k]);
                } else {
                    out.active_halfspaces.push(id - nf);
                    out.mu.push(cur.w[k]);
                }
            }
            out.pivots = pivots;
            out.basis_calls = calls;
            return true;
        }
        pivots += 1;
        if pivots > MAX_PIVOTS {
            out.basis_calls = calls;
            return false;
        }
        // (The previous basis, copied: the search writes the new one in its place.)
        let (hint, prev, np, prev_v) = ((cur.x, cur.t), cur.ids, cur.n, cur.v);
        if !basis_of(&ctx, &prev[..np], &prev_v, jv, hint.1, &hint, &mut calls, &mut cur) {
            out.basis_calls = calls;
            return false;
        }
    }
}
