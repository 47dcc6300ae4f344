//! A direct solver for circle programs restricted to a line (the slide of a planar boundary
//! vertex along its segment, [`crate::criteria::planar::slide`]).
//!
//! On the line x = s u (u a unit vector, the frame origin on the line) a circle family
//! q(x) = (σ |x|² + p · x + c) / (g · x + e) becomes q(s) = (A s² + B s + C) / (G s + E) with
//! A = σ ≥ 0, B = p · u, C = c, G = g · u, E = e, and the halfspaces a s ≤ b give an interval
//! [lo, hi] of s on which every denominator is positive (each family's guard is one of them).
//! Each q is quasi-convex on the interval (its sublevel sets are the line's chords of disks or
//! halfplanes), so it decreases up to its minimiser and increases after it, and the program
//! min_s max_i q_i(s) is LP-type of combinatorial dimension 2: its optimum is the clipped
//! minimiser of one family (a root of the quadratic N'D − ND', in closed form) or the crossing
//! of a decreasing and an increasing family (a root of the cubic N_k D_l − N_l D_k, bracketed
//! between their minimisers). The driver pivots farthest first: the optimum of the basis
//! (at most two families) and the most violated family, a subproblem of at most three families
//! solved by enumerating its singles and pairs. The answer carries the certificate of
//! [`super::super::verify`] for the families on the line (multipliers of the one or two basis
//! families, and of the bound when the optimum sits on it). Anything numerically doubtful
//! returns `None`, and the caller uses the general solver.

use super::CircleFamily;
use crate::qcp::{Halfspace, Solution, Status};

/// One circle family on the line: q(s) = (a s² + b s + c) / (g s + e).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LineFamily {
    a: f64,
    b: f64,
    c: f64,
    g: f64,
    e: f64,
}

impl LineFamily {
    /// Family `f` on the line x = s u through the frame origin.
    pub fn new(f: &CircleFamily, u: [f64; 2]) -> Self {
        LineFamily {
            a: f.s * (u[0] * u[0] + u[1] * u[1]),
            b: f.p[0] * u[0] + f.p[1] * u[1],
            c: f.c,
            g: f.g[0] * u[0] + f.g[1] * u[1],
            e: f.e,
        }
    }
    #[inline]
    fn num(&self, s: f64) -> f64 {
        (self.a * s + self.b) * s + self.c
    }
    #[inline]
    fn den(&self, s: f64) -> f64 {
        self.g * s + self.e
    }
    /// The value q(s).
    #[inline]
    pub fn value(&self, s: f64) -> f64 {
        self.num(s) / self.den(s)
    }
    /// dq/ds.
    #[inline]
    fn slope(&self, s: f64) -> f64 {
        let d = self.den(s);
        self.stationarity(s) / (d * d)
    }
    /// N'D − ND' (the sign of dq/ds): A G s² + 2 A E s + (B E − C G).
    #[inline]
    fn stationarity(&self, s: f64) -> f64 {
        (self.a * self.g * s + 2.0 * self.a * self.e) * s + (self.b * self.e - self.c * self.g)
    }
    /// The minimiser of q on [lo, hi].
    fn argmin(&self, lo: f64, hi: f64) -> f64 {
        let (plo, phi) = (self.stationarity(lo), self.stationarity(hi));
        if plo >= 0.0 {
            return lo;
        }
        if phi <= 0.0 {
            return hi;
        }
        // One sign change, from − to +, inside (lo, hi): a root of the quadratic.
        let (qa, qb, qc) = (self.a * self.g, 2.0 * self.a * self.e, self.b * self.e - self.c * self.g);
        let mut r = f64::NAN;
        if qa == 0.0 {
            if qb != 0.0 {
                r = -qc / qb;
            }
        } else {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let q = -0.5 * (qb + qb.signum() * disc.sqrt());
                let (r1, r2) = (q / qa, if q != 0.0 { qc / q } else { f64::NAN });
                // The root where the derivative of the quadratic is positive.
                for x in [r1, r2] {
                    if x > lo && x < hi && 2.0 * qa * x + qb > 0.0 {
                        r = x;
                    }
                }
            }
        }
        if !(r > lo && r < hi) {
            r = bisect(|s| self.stationarity(s), lo, hi);
        }
        r
    }
}

/// A root of the continuous `f` with f(lo) < 0 < f(hi), to full precision, by bisection.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            break;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A root of the continuous `f` with f(lo) < 0 < f(hi), to a few ulps, by the Illinois
/// variant of regula falsi (bisection steps when an interpolation leaves the bracket).
fn illinois(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (f(a), f(b));
    let mut side = 0i8;
    for _ in 0..100 {
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
            if !(c > a && c < b) {
                break;
            }
        }
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if fc < 0.0 {
            (a, fa) = (c, fc);
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            (b, fb) = (c, fc);
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
        if b - a <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1.0) {
            break;
        }
    }
    0.5 * (a + b)
}

/// Buffers of [`solve_on_line`], reused between calls.
#[derive(Clone, Debug, Default)]
pub struct LineWorkspace {
    /// The families on the line.
    pub fams: Vec<LineFamily>,
}

/// A candidate optimum of a subproblem: point, level, and its support (one or two families).
#[derive(Clone, Copy, Debug)]
struct Cand {
    s: f64,
    t: f64,
    basis: [usize; 2],
    n: usize,
}

/// The optimum of max over `ids` on [lo, hi] (see the module docs).
fn solve_subset(fams: &[LineFamily], ids: &[usize], lo: f64, hi: f64) -> Option<Cand> {
    let level = |s: f64| ids.iter().map(|&i| fams[i].value(s)).fold(f64::NEG_INFINITY, f64::max);
    let mut best: Option<Cand> = None;
    let mut mins = [0.0; 3];
    for (k, &i) in ids.iter().enumerate() {
        let m = fams[i].argmin(lo, hi);
        mins[k] = m;
        let t = level(m);
        if best.is_none_or(|b| t < b.t) {
            best = Some(Cand { s: m, t, basis: [i, usize::MAX], n: 1 });
        }
    }
    for k in 0..ids.len() {
        for l in k + 1..ids.len() {
            let (mut i, mut j, mut mi, mut mj) = (ids[k], ids[l], mins[k], mins[l]);
            if mi > mj {
                std::mem::swap(&mut i, &mut j);
                std::mem::swap(&mut mi, &mut mj);
            }
            // On [mi, mj] q_i rises and q_j falls: h = N_i D_j − N_j D_i has q_i − q_j's sign.
            let (fi, fj) = (fams[i], fams[j]);
            let h = |s: f64| fi.num(s) * fj.den(s) - fj.num(s) * fi.den(s);
            if !(h(mi) < 0.0 && h(mj) > 0.0) {
                continue;
            }
            let s = illinois(h, mi, mj);
            let t = level(s);
            if best.is_none_or(|b| t < b.t) {
                let basis = if i < j { [i, j] } else { [j, i] };
                best = Some(Cand { s, t, basis, n: 2 });
            }
        }
    }
    best.filter(|b| b.t.is_finite() && b.s.is_finite())
}

/// Solves min t s.t. q_i(s u) ≤ t for the circle families `circles` and a s ≤ b for the
/// halfspaces `hs` on the line through the frame origin with unit direction `u`, into `out`
/// (a certificate for the families on the line in the sense of [`crate::qcp::verify`]).
/// `false` when the interval is empty or unbounded, a denominator is not positive on it, or
/// the driver cannot finish: the caller then uses the general solver.
pub fn solve_on_line(
    circles: &[CircleFamily],
    hs: &[Halfspace<1>],
    u: [f64; 2],
    ws: &mut LineWorkspace,
    out: &mut Solution<1>,
) -> bool {
    if circles.is_empty() {
        return false;
    }
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let (mut jlo, mut jhi) = (usize::MAX, usize::MAX);
    for (j, h) in hs.iter().enumerate() {
        let (a, b) = (h.a[0], h.b);
        if a > 0.0 {
            let r = b / a;
            if r < hi {
                (hi, jhi) = (r, j);
            }
        } else if a < 0.0 {
            let r = b / a;
            if r > lo {
                (lo, jlo) = (r, j);
            }
        } else if !(b >= 0.0) {
            return false;
        }
    }
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return false;
    }
    ws.fams.clear();
    ws.fams.extend(circles.iter().map(|f| LineFamily::new(f, u)));
    let fams = &ws.fams[..];
    if fams.iter().any(|f| !(f.den(lo) > 0.0 && f.den(hi) > 0.0)) {
        return false;
    }
    let worst = |s: f64| {
        let mut w = (f64::NEG_INFINITY, usize::MAX);
        for (i, f) in fams.iter().enumerate() {
            let q = f.value(s);
            if q > w.0 || q.is_nan() {
                w = (q, i);
            }
        }
        w
    };
    let (_, first) = worst(0.0f64.clamp(lo, hi));
    if first == usize::MAX {
        return false;
    }
    let mut ids = [first, usize::MAX, usize::MAX];
    let mut n = 1;
    let mut pivots = 0;
    let limit = 4 * fams.len() + 8;
    let cand = loop {
        let Some(c) = solve_subset(fams, &ids[..n], lo, hi) else { return false };
        let (qj, j) = worst(c.s);
        if qj.is_nan() {
            return false;
        }
        if qj <= c.t || ids[..n].contains(&j) {
            break c;
        }
        pivots += 1;
        if pivots > limit {
            return false;
        }
        ids[..c.n].copy_from_slice(&c.basis[..c.n]);
        ids[c.n] = j;
        n = c.n + 1;
    };
    // The certificate, from the families active at the final point (a family constant along
    // the line may set the level at a point some other support found): one family at its
    // minimum, one on a bound it falls toward, or a rising and a falling one.
    let s = cand.s;
    let (t, _) = worst(s);
    out.status = Status::Optimal;
    out.x = [s];
    out.t = t;
    out.basis.clear();
    out.lambda.clear();
    out.active_halfspaces.clear();
    out.mu.clear();
    out.pivots = pivots;
    out.basis_calls = pivots + 1;
    let tie = ACTIVE_TOL * (1.0 + t.abs());
    let mut flat = (f64::INFINITY, usize::MAX);
    let (mut rise, mut fall) = ((0.0, usize::MAX), (0.0, usize::MAX));
    for (i, f) in fams.iter().enumerate() {
        if !(f.value(s) >= t - tie) {
            continue;
        }
        let d = f.slope(s);
        if d.abs() < flat.0 {
            flat = (d.abs(), i);
        }
        if d > rise.0 {
            rise = (d, i);
        }
        if d < fall.0 {
            fall = (d, i);
        }
    }
    if flat.0 <= FLAT_TOL * (1.0 + t.abs()) {
        out.basis.push(flat.1);
        out.lambda.push(1.0);
    } else if s == hi && fall.1 != usize::MAX {
        out.basis.push(fall.1);
        out.lambda.push(1.0);
        out.active_halfspaces.push(jhi);
        out.mu.push(-fall.0 / hs[jhi].a[0]);
    } else if s == lo && rise.1 != usize::MAX {
        out.basis.push(rise.1);
        out.lambda.push(1.0);
        out.active_halfspaces.push(jlo);
        out.mu.push(-rise.0 / hs[jlo].a[0]);
    } else if rise.1 != usize::MAX && fall.1 != usize::MAX {
        let (dr, df) = (rise.0, fall.0);
        let (lr, lf) = (-df / (dr - df), dr / (dr - df));
        if rise.1 < fall.1 {
            out.basis.extend_from_slice(&[rise.1, fall.1]);
            out.lambda.extend_from_slice(&[lr, lf]);
        } else {
            out.basis.extend_from_slice(&[fall.1, rise.1]);
            out.lambda.extend_from_slice(&[lf, lr]);
        }
    } else {
        return false;
    }
    t.is_finite()
}

/// Families within this (relative) distance of the level count as active at the answer.
const ACTIVE_TOL: f64 = 1e-12;

/// An active family whose slope along the line is below this (relative to the level) is at
/// its minimum: alone, it certifies the answer.
const FLAT_TOL: f64 = 1e-11;
