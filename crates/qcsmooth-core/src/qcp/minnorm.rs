//! Minimum-norm point of conv(P) + cone(Q) in R^D (Wolfe's corral method extended with cone
//! generators): the steepest-descent direction of a max of smooth functions (P: gradients of
//! the epsilon-active functions) restricted by nearly tight walls (Q: their outward normals).

use super::MAX_DIM;
use crate::geom::{dot, solve_dense};

/// Largest corral: D+1 affinely independent generators.
const MAXS: usize = MAX_DIM + 1;
/// Size of the corral's KKT system (generators + the affine constraint).
const MAXA: usize = MAXS + 1;

/// The minimum-norm point v and its support (generator indices with weights; hull weights sum
/// to one, cone weights are nonnegative).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MinNorm<const D: usize> {
    pub v: [f64; D],
    pub idx: [usize; MAXS],
    pub w: [f64; MAXS],
    pub len: usize,
}

/// `gens[..np]` are hull points, `gens[np..]` cone directions. Requires np >= 1.
pub(crate) fn min_norm<const D: usize>(gens: &[[f64; D]], np: usize) -> MinNorm<D> {
    let mut scale: f64 = 0.0;
    for g in gens {
        scale = scale.max(dot(*g, *g));
    }
    let tol = 1e-14 * scale.max(f64::MIN_POSITIVE);
    let mut best = 0;
    let mut bn = f64::INFINITY;
    for (i, g) in gens[..np].iter().enumerate() {
        let n = dot(*g, *g);
        if n < bn {
            bn = n;
            best = i;
        }
    }
    let mut s = MinNorm { v: gens[best], idx: [0; MAXS], w: [0.0; MAXS], len: 1 };
    s.idx[0] = best;
    s.w[0] = 1.0;
    let cap = (D + 1).min(MAXS);
    for _major in 0..64 {
        let vv = dot(s.v, s.v);
        // most violated optimality condition
        let mut jbest = usize::MAX;
        let mut worst = -tol;
        for (j, g) in gens.iter().enumerate() {
            let gap = dot(*g, s.v) - if j < np { vv } else { 0.0 };
            if gap < worst && !s.idx[..s.len].contains(&j) {
                worst = gap;
                jbest = j;
            }
        }
        if jbest == usize::MAX || s.len >= cap {
            break;
        }
        s.idx[s.len] = jbest;
        s.w[s.len] = 0.0;
        s.len += 1;
        for _minor in 0..MAXS + 2 {
            let Some(y) = affine_min(gens, np, &s) else {
                // dependent corral (rounding): drop the newcomer and stop
                s.len -= 1;
                return finish(gens, s);
            };
            let mut ok = true;
            for k in 0..s.len {
                if y[k] <= 0.0 {
                    ok = false;
                }
            }
            if ok {
                s.w[..s.len].copy_from_slice(&y[..s.len]);
                s = finish(gens, s);
                break;
            }
            // move from w towards y until a weight hits zero
            let mut beta: f64 = 1.0;
            for k in 0..s.len {
                if y[k] <= 0.0 && s.w[k] > y[k] {
                    beta = beta.min(s.w[k] / (s.w[k] - y[k]));
                }
            }
            for k in 0..s.len {
                s.w[k] += beta * (y[k] - s.w[k]);
            }
            // remove vanished weights (keep at least one hull point)
            let mut m = 0;
            for k in 0..s.len {
                if s.w[k] > 1e-15 || (k == s.len - 1 && m == 0) {
                    s.idx[m] = s.idx[k];
                    s.w[m] = s.w[k].max(0.0);
                    m += 1;
                }
            }
            s.len = m;
            s = finish(gens, s);
            if !s.idx[..s.len].iter().any(|&i| i < np) {
                // numerical loss of all hull points: restart from the best one
                s.len = 1;
                s.idx[0] = best;
                s.w[0] = 1.0;
                return finish(gens, s);
            }
        }
    }
    s
}

/// Recomputes v from the support, renormalising the hull weights.
fn finish<const D: usize>(gens: &[[f64; D]], mut s: MinNorm<D>) -> MinNorm<D> {
    let mut v = [0.0; D];
    for k in 0..s.len {
        for r in 0..D {
            v[r] += s.w[k] * gens[s.idx[k]][r];
        }
    }
    s.v = v;
    s
}

/// Minimum-norm point of aff(hull members) + span(cone members): weights, or None if singular.
fn affine_min<const D: usize>(gens: &[[f64; D]], np: usize, s: &MinNorm<D>) -> Option<[f64; MAXS]> {
    let n = s.len;
    let hull = |k: usize| s.idx[k] < np;
    let m = n + 1;
    let mut a = [0.0; MAXA * MAXA];
    let mut b = [0.0; MAXA];
    for i in 0..n {
        for j in 0..n {
            a[i * m + j] = dot(gens[s.idx[i]], gens[s.idx[j]]);
        }
        a[i * m + n] = if hull(i) { 1.0 } else { 0.0 };
        a[n * m + i] = a[i * m + n];
    }
    a[n * m + n] = 0.0;
    b[n] = 1.0;
    solve_dense(&mut a[..m * m], &mut b[..m], m)?;
    let mut y = [0.0; MAXS];
    y[..n].copy_from_slice(&b[..n]);
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_norm_of_segment_is_foot_of_perpendicular() {
        let g = [[1.0, 1.0], [1.0, -1.0]];
        let m = min_norm(&g, 2);
        assert!((m.v[0] - 1.0).abs() < 1e-14 && m.v[1].abs() < 1e-14);
    }

    #[test]
    fn min_norm_is_zero_when_hull_contains_origin() {
        let g = [[1.0, 0.0], [-0.5, 0.8], [-0.5, -0.8]];
        let m = min_norm(&g, 3);
        assert!(dot(m.v, m.v).sqrt() < 1e-14);
        let s: f64 = m.w[..m.len].iter().sum();
        assert!((s - 1.0).abs() < 1e-14);
    }

    #[test]
    fn cone_generators_cancel_the_blocked_component() {
        // gradient (1, 1) against a wall with outward normal (-1, 0): min norm is (0, 1)
        let g = [[1.0, 1.0], [-1.0, 0.0]];
        let m = min_norm(&g, 1);
        assert!(m.v[0].abs() < 1e-14 && (m.v[1] - 1.0).abs() < 1e-14);
    }
}
