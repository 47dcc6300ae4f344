//! Exact planar programs whose regions are halfplanes, disks and complements of disks, by the
//! lifting of the paper's Theorem 5 (section 7).
//!
//! # The program
//!
//! Minimise t subject to, for every family i, N_i(x) − u_i(t) D_i(x) ≤ 0, with
//! N_i = s_i |x|² + p_i · x + c_i, D_i = g_i · x + e_i positive on the family's guard (a
//! halfspace of the program), u_i a nondecreasing *level map* ([`Level`]), and x in the
//! halfspaces (the star's kernel) and a box. At a fixed level each constraint is a halfplane
//! (s = 0), a disk (s > 0) or the complement of an open disk (s < 0): the angle at the moving
//! vertex of `max-angle` is the last kind, which is why that program is not quasi-convex and
//! has no LP-type structure. Since every region grows with t inside the halfspaces, the
//! feasible set F(t) grows with t and the optimum t* = min {t : F(t) ≠ ∅} is found by a
//! search on t with an exact test of F(t) ≠ ∅.
//!
//! # The lifting and why the test is exact
//!
//! Divided by s, a circle constraint reads π(x) = |x|² + P · x + C ≤ 0 (disk) or ≥ 0
//! (complement): π is the *power* of x with respect to the circle. Lift x to (x, z) with
//! z = |x|²: π(x) = z − ℓ(x) with ℓ affine, so each region becomes a halfspace of R³ (below the
//! plane z = ℓ(x) for a disk, above it for a complement, vertical for a halfplane), and
//! F(t) ≠ ∅ exactly when the polyhedron P(t) of these halfspaces meets the paraboloid
//! z = |x|². P is convex, so it meets the paraboloid iff it has a point on or below it and a
//! point on or above it (the segment between two such points crosses it). Above: the
//! polyhedron's top is bounded by the disks' planes only. Below: the function |x|² − z is
//! convex, so its maximum over P is at a vertex of P. P's lowest points over x are
//! z = max_j ℓ_j(x) over the complements j (the *lower envelope*), whose projection to the
//! plane is the power diagram of those circles: |x|² − max_j ℓ_j(x) = min_j π_j(x), and a
//! point is outside every forbidden disk exactly when that minimum is ≥ 0. So, with Q the
//! polygon of the halfplanes and Π_j the power cell of circle j clipped to Q (Q cut by the
//! radical lines π_j ≤ π_k):
//!
//! - without disks, F(t) ≠ ∅ ⟺ some vertex v of some Π_j has π_j(v) ≥ 0 (the maximum of a
//!   convex quadratic over a polygon is at a vertex);
//! - with disks, the cells are cut further by the disks, and the maximum of π_j over the
//!   convex set Π_j ∩ disks is at one of its extreme points: a vertex of Π_j inside the disks,
//!   a crossing of an edge of Π_j with a circle, a crossing of two circles, or the point of a
//!   circle farthest from the centre of circle j;
//! - with no complement at all, F(t) ≠ ∅ ⟺ one of the points of the last kinds (or a
//!   vertex of Q, or a disk's centre) lies in Q and every disk.
//!
//! The candidate sets are complete, so the test is exact in its combinatorics; it is evaluated
//! in floating point in the program's local frame (coordinates O(1)). The margin of a test is
//! max over the candidates of min_j π_j (in squared local units); the test says feasible when
//! it is ≥ 0. Membership of a candidate in a disk or in Π_j, which the candidate's own rounding
//! decides, is tested with [`MEMBER_TOL`] (1e-12 squared local units), far below any gap the
//! search resolves; the answer's level is then evaluated at its point, not taken from the
//! search.
//!
//! # Search on t and certificate
//!
//! The upper end starts at the level of the start point x0 (feasible by construction), the
//! lower end at the program's floor or below the upper end by a span doubled until the test
//! fails. The bracket [lo, hi] (lo infeasible, hi feasible) is then narrowed by regula falsi
//! on the margin with the Illinois modification, falling back to bisection where the margin is
//! not finite (an empty polygon) or the step does not shrink the bracket. At a bracket of
//! 1e-5 (1 + |hi|) the witness is polished onto the optimum of its support (Newton on the
//! first-order system of the families and halfspaces nearly active there) and the level just
//! below the polished one, [`LEVEL_GAP`] (1 + |t|) under it, is tested: when it is empty the
//! search is over (on random `max-angle` stars, 24 tests per solve instead of 37 for the
//! plain search); otherwise the search goes on until hi − lo ≤ [`LEVEL_GAP`] (1 + |hi|). The
//! answer is the witness of the last feasible test (polished again): a point x* at level hi. Its certificate ([`LiftedCertificate`]) is the point, its
//! level t = max_i q_i(x*), the active families and halfspaces with the multipliers of the
//! first-order condition (the min-norm point of the active gradients and normals; a global
//! optimum is also a local one, so these hold as a necessary condition), and the lower level
//! lo at which the test found F empty. [`verify_lifted`] checks all of it independently: the
//! first-order part with [`super::verify`], and F(lo) = ∅ by a different exhaustive test —
//! every crossing of two boundary curves (lines and circles) at level lo and one point of every
//! circle, none of which may satisfy all the constraints — so that t* ∈ [lo, t] is proved
//! without trusting the power cells.

use super::certificate::{Solution, Status};
use super::minnorm::min_norm;
use super::{Family, FamilyKind, Halfspace};
use smallvec::SmallVec;

/// Tolerance (squared local units) of the membership tests of a candidate point in a disk or
/// in a power cell (the candidate's own rounding decides them; see the module docs).
pub const MEMBER_TOL: f64 = 1e-12;

/// The search on t stops when hi − lo ≤ LEVEL_GAP (1 + |hi|).
pub const LEVEL_GAP: f64 = 1e-11;

/// The bracket at which the search polishes its witness and tries to close the bracket just
/// below the polished level (see [`solve_lifted`]).
const COARSE_GAP: f64 = 1e-5;

/// Tolerance of the exhaustive test of [`crossing_point_at`]: a constraint holds at a
/// candidate when its value is at most CROSSING_TOL times the sum of the magnitudes of its
/// terms there (halfspaces: as a distance). A candidate lies on two curves, where the
/// constraints' values are rounding noise of a few ulps of their terms (~1e-15); a level
/// LEVEL_GAP below the optimum moves the curves by about LEVEL_GAP relative, 500 times more.
pub const CROSSING_TOL: f64 = 4e-15;

/// A family's level t, mapped to the level u(t) of its circle form (nondecreasing in t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Level {
    /// u = t (a fractional form q = N / D).
    Linear,
    /// u = t |t| (the square of a distance: q = √(N / D)).
    Square,
    /// u = √((k t)² − q) when k t ≥ √q, else −1 (no point): the signed distance of a
    /// circumcentre from the midpoint of the fixed edge, u ≤ d, for a circumradius R = √(d² +
    /// q) bounded by k t (q = L²/4, k = the reference radius over the weight).
    Circum {
        /// Scale of t.
        k: f64,
        /// L² / 4.
        q: f64,
    },
}

impl Level {
    /// u(t).
    #[inline]
    pub fn u(&self, t: f64) -> f64 {
        match *self {
            Level::Linear => t,
            Level::Square => t * t.abs(),
            Level::Circum { k, q } => {
                let r = k * t;
                let v = r * r - q;
                if r >= 0.0 && v >= 0.0 {
                    v.sqrt()
                } else {
                    -1.0
                }
            }
        }
    }
    /// The level t of a point whose circle form has ratio N / D = r: the least t with u(t) ≥ r.
    #[inline]
    pub fn t_of(&self, r: f64) -> f64 {
        match *self {
            Level::Linear => r,
            Level::Square => r.signum() * r.abs().sqrt(),
            Level::Circum { k, q } => {
                let d = r.max(0.0);
                (d * d + q).sqrt() / k
            }
        }
    }
    /// dt/dr at ratio r (for gradients).
    #[inline]
    fn dt_dr(&self, r: f64) -> f64 {
        match *self {
            Level::Linear => 1.0,
            Level::Square => {
                let s = r.abs().sqrt();
                if s > 0.0 {
                    0.5 / s
                } else {
                    0.0
                }
            }
            Level::Circum { k, q } => {
                if r > 0.0 {
                    r / ((r * r + q).sqrt() * k)
                } else {
                    0.0
                }
            }
        }
    }
}

/// A family of the lifted program: {x : N(x) − u(t) D(x) ≤ 0} at level t (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftedFamily {
    /// Quadratic coefficient of N (any sign: > 0 disk, 0 halfplane, < 0 complement of a disk).
    pub s: f64,
    /// Linear part of N.
    pub p: [f64; 2],
    /// Constant of N.
    pub c: f64,
    /// Gradient of D.
    pub g: [f64; 2],
    /// Constant of D.
    pub e: f64,
    /// Index of the guard halfspace (inside the family's domain D > 0).
    pub guard: u32,
    /// The level map.
    pub level: Level,
}

impl LiftedFamily {
    #[inline]
    fn num(&self, x: &[f64; 2]) -> f64 {
        self.s * (x[0] * x[0] + x[1] * x[1]) + self.p[0] * x[0] + self.p[1] * x[1] + self.c
    }
    #[inline]
    fn den(&self, x: &[f64; 2]) -> f64 {
        self.g[0] * x[0] + self.g[1] * x[1] + self.e
    }
    /// The constraint at level t as s |x|² + P · x + C ≤ 0.
    #[inline]
    fn at(&self, t: f64) -> (f64, [f64; 2], f64) {
        let u = self.level.u(t);
        (self.s, [self.p[0] - u * self.g[0], self.p[1] - u * self.g[1]], self.c - u * self.e)
    }
    /// N(x) − u(t) D(x): the constraint's value at level t (≤ 0 when it holds).
    #[inline]
    pub fn slack_at(&self, x: &[f64; 2], t: f64) -> f64 {
        self.num(x) - self.level.u(t) * self.den(x)
    }
    /// The sum of the magnitudes of the terms of [`Self::slack_at`] (its rounding scale).
    fn slack_scale(&self, x: &[f64; 2], t: f64) -> f64 {
        let (s, p, c) = self.at(t);
        s.abs() * (x[0] * x[0] + x[1] * x[1])
            + (p[0] * x[0]).abs()
            + (p[1] * x[1]).abs()
            + c.abs()
            + (self.p[0] * x[0]).abs()
            + (self.p[1] * x[1]).abs()
            + self.c.abs()
    }
}

impl Family<2> for LiftedFamily {
    fn value(&self, x: &[f64; 2]) -> f64 {
        let d = self.den(x);
        if d > 0.0 {
            self.level.t_of(self.num(x) / d)
        } else {
            f64::INFINITY
        }
    }
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        let d = self.den(x);
        let r = self.num(x) / d;
        let gn = [2.0 * self.s * x[0] + self.p[0], 2.0 * self.s * x[1] + self.p[1]];
        let k = self.level.dt_dr(r) / d;
        [k * (gn[0] - r * self.g[0]), k * (gn[1] - r * self.g[1])]
    }
    fn kind(&self) -> FamilyKind {
        if self.s < 0.0 {
            FamilyKind::NotQuasiConvex
        } else {
            FamilyKind::QuasiConvex
        }
    }
}

/// The lower level of a solve, beside its [`Solution`]: the level at which the exhaustive test
/// found the feasible set empty (see the module docs), and the number of tests made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftedCertificate {
    /// A level with no feasible point: t* ∈ [t_lower, t].
    pub t_lower: f64,
    /// Feasibility tests made by the search.
    pub tests: usize,
}

/// Reusable buffers of [`solve_lifted`].
#[derive(Clone, Debug, Default)]
pub struct LiftWorkspace {
    q: Vec<[f64; 2]>,
    tmp: Vec<[f64; 2]>,
    cell: Vec<[f64; 2]>,
    /// Complements at the current level: (P, C) of π = |x|² + P·x + C, and r².
    anti: Vec<([f64; 2], f64)>,
    /// Disks at the current level, as the complements.
    disks: Vec<([f64; 2], f64)>,
}

impl LiftWorkspace {
    /// Empty buffers.
    pub fn new() -> LiftWorkspace {
        LiftWorkspace::default()
    }
}

/// Outcome of one feasibility test.
#[derive(Clone, Copy, Debug)]
struct Test {
    /// max over the candidates of min_j π_j (−inf: no candidate; +inf: nothing forbidden).
    margin: f64,
    /// The best candidate.
    witness: [f64; 2],
}

impl Test {
    fn feasible(&self) -> bool {
        self.margin >= 0.0
    }
}

/// Keeps the part of the convex polygon `poly` where a · x + b ≤ 0, into `out`.
fn clip(poly: &[[f64; 2]], a: [f64; 2], b: f64, out: &mut Vec<[f64; 2]>) {
    out.clear();
    let n = poly.len();
    if n == 0 {
        return;
    }
    let f = |v: &[f64; 2]| a[0] * v[0] + a[1] * v[1] + b;
    let mut prev = poly[n - 1];
    let mut fp = f(&prev);
    for &cur in poly {
        let fc = f(&cur);
        if fc <= 0.0 {
            if fp > 0.0 {
                let w = fp / (fp - fc);
                out.push([prev[0] + w * (cur[0] - prev[0]), prev[1] + w * (cur[1] - prev[1])]);
            }
            out.push(cur);
        } else if fp <= 0.0 {
            let w = fp / (fp - fc);
            out.push([prev[0] + w * (cur[0] - prev[0]), prev[1] + w * (cur[1] - prev[1])]);
        }
        prev = cur;
        fp = fc;
    }
}

#[inline]
fn power(x: &[f64; 2], (p, c): &([f64; 2], f64)) -> f64 {
    x[0] * x[0] + x[1] * x[1] + p[0] * x[0] + p[1] * x[1] + c
}

#[inline]
fn centre_of((p, _): &([f64; 2], f64)) -> [f64; 2] {
    [-0.5 * p[0], -0.5 * p[1]]
}

#[inline]
fn radius2((p, c): &([f64; 2], f64)) -> f64 {
    0.25 * (p[0] * p[0] + p[1] * p[1]) - c
}

/// The points where the line through `u` and `v` meets the circle (P, C) within the segment.
fn segment_circle(u: [f64; 2], v: [f64; 2], circ: &([f64; 2], f64), out: &mut impl FnMut([f64; 2])) {
    // π(u + s (v − u)) = |d|² s² + (2 u·d + P·d) s + π(u).
    let d = [v[0] - u[0], v[1] - u[1]];
    let a = d[0] * d[0] + d[1] * d[1];
    if !(a > 0.0) {
        return;
    }
    let (p, _) = circ;
    let b = 2.0 * (u[0] * d[0] + u[1] * d[1]) + p[0] * d[0] + p[1] * d[1];
    let c = power(&u, circ);
    let disc = b * b - 4.0 * a * c;
    if !(disc >= 0.0) {
        return;
    }
    let sq = disc.sqrt();
    // (The stable pair of roots.)
    let q = -0.5 * (b + b.signum() * sq);
    let roots = if q != 0.0 { [q / a, c / q] } else { [0.0, 0.0] };
    for s in roots {
        if (-1e-12..=1.0 + 1e-12).contains(&s) {
            out([u[0] + s * d[0], u[1] + s * d[1]]);
        }
    }
}

/// The crossings of two circles.
fn circle_circle(c1: &([f64; 2], f64), c2: &([f64; 2], f64), out: &mut impl FnMut([f64; 2])) {
    let (o1, o2) = (centre_of(c1), centre_of(c2));
    let (r1, r2) = (radius2(c1), radius2(c2));
    if !(r1 > 0.0 && r2 > 0.0) {
        return;
    }
    let d = [o2[0] - o1[0], o2[1] - o1[1]];
    let dd = d[0] * d[0] + d[1] * d[1];
    if !(dd > 0.0) {
        return;
    }
    // Along the line of centres, the radical line sits at a from o1.
    let a = (dd + r1 - r2) / (2.0 * dd);
    let h2 = r1 / dd - a * a;
    if !(h2 >= -1e-14) {
        return;
    }
    let h = h2.max(0.0).sqrt();
    let m = [o1[0] + a * d[0], o1[1] + a * d[1]];
    out([m[0] - h * d[1], m[1] + h * d[0]]);
    out([m[0] + h * d[1], m[1] - h * d[0]]);
}

/// The box [−r, r]² as a counter-clockwise polygon.
fn box_polygon(r: f64, out: &mut Vec<[f64; 2]>) {
    out.clear();
    out.extend_from_slice(&[[-r, -r], [r, -r], [r, r], [-r, r]]);
}

/// The exact feasibility test of level t (see the module docs).
fn test_level(
    fams: &[LiftedFamily],
    halfspaces: &[Halfspace<2>],
    box_r: f64,
    t: f64,
    ws: &mut LiftWorkspace,
) -> Test {
    const NONE: Test = Test { margin: f64::NEG_INFINITY, witness: [f64::NAN, f64::NAN] };
    box_polygon(box_r, &mut ws.q);
    ws.anti.clear();
    ws.disks.clear();
    for h in halfspaces {
        clip(&ws.q, h.a, -h.b, &mut ws.tmp);
        std::mem::swap(&mut ws.q, &mut ws.tmp);
        if ws.q.is_empty() {
            return NONE;
        }
    }
    for f in fams {
        let (s, p, c) = f.at(t);
        if s == 0.0 {
            clip(&ws.q, p, c, &mut ws.tmp);
            std::mem::swap(&mut ws.q, &mut ws.tmp);
            if ws.q.is_empty() {
                return NONE;
            }
        } else {
            let circ = ([p[0] / s, p[1] / s], c / s);
            let r2 = radius2(&circ);
            if s > 0.0 {
                if !(r2 >= 0.0) {
                    return NONE;
                }
                ws.disks.push(circ);
            } else if r2 > 0.0 {
                ws.anti.push(circ);
            }
        }
    }
    // Complements that miss the polygon constrain nothing in it.
    let q = &ws.q;
    ws.anti.retain(|circ| min_power_on(q, circ) < 0.0);
    if ws.anti.is_empty() {
        return disks_meet(ws);
    }
    let mut best = NONE;
    let LiftWorkspace { q, tmp, cell, anti, disks } = ws;
    for j in 0..anti.len() {
        cell.clear();
        cell.extend_from_slice(q);
        let (pj, cj) = anti[j];
        for k in 0..anti.len() {
            if k == j {
                continue;
            }
            let (pk, ck) = anti[k];
            // π_j − π_k ≤ 0.
            clip(cell, [pj[0] - pk[0], pj[1] - pk[1]], cj - ck, tmp);
            std::mem::swap(cell, tmp);
            if cell.is_empty() {
                break;
            }
        }
        if cell.is_empty() {
            continue;
        }
        let mut consider = |v: [f64; 2]| {
            if disks.iter().any(|d| power(&v, d) > MEMBER_TOL) {
                return;
            }
            let m = anti.iter().map(|a| power(&v, a)).fold(f64::INFINITY, f64::min);
            if m > best.margin {
                best = Test { margin: m, witness: v };
            }
        };
        if disks.is_empty() {
            for &v in cell.iter() {
                consider(v);
            }
            continue;
        }
        // With disks: the extreme points of the cell cut by the disks (module docs).
        let in_cell = |v: &[f64; 2]| {
            let (pj, cj) = anti[j];
            anti.iter()
                .all(|&(pk, ck)| (pj[0] - pk[0]) * v[0] + (pj[1] - pk[1]) * v[1] + (cj - ck) <= MEMBER_TOL)
                && q_contains(q, v)
        };
        for &v in cell.iter() {
            consider(v);
        }
        let n = cell.len();
        for e in 0..n {
            let (u, v) = (cell[e], cell[(e + 1) % n]);
            for d in disks.iter() {
                segment_circle(u, v, d, &mut consider);
            }
        }
        let oj = centre_of(&anti[j]);
        for (a, d) in disks.iter().enumerate() {
            for d2 in &disks[a + 1..] {
                circle_circle(d, d2, &mut |v| {
                    if in_cell(&v) {
                        consider(v)
                    }
                });
            }
            let (o, r) = (centre_of(d), radius2(d).sqrt());
            let w = [o[0] - oj[0], o[1] - oj[1]];
            let l = (w[0] * w[0] + w[1] * w[1]).sqrt();
            let far = if l > 0.0 { [o[0] + r * w[0] / l, o[1] + r * w[1] / l] } else { [o[0] + r, o[1]] };
            if in_cell(&far) {
                consider(far);
            }
        }
    }
    best
}

/// Whether the convex polygon `q` (counter-clockwise) contains v, within [`MEMBER_TOL`].
fn q_contains(q: &[[f64; 2]], v: &[f64; 2]) -> bool {
    let n = q.len();
    (0..n).all(|e| {
        let (a, b) = (q[e], q[(e + 1) % n]);
        let cross = (b[0] - a[0]) * (v[1] - a[1]) - (b[1] - a[1]) * (v[0] - a[0]);
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        cross >= -MEMBER_TOL * l
    })
}

/// The least power of a point of the convex polygon `q` with respect to the circle: |x − o|²
/// − r² at the point of q nearest the centre o.
fn min_power_on(q: &[[f64; 2]], circ: &([f64; 2], f64)) -> f64 {
    let o = centre_of(circ);
    let r2 = radius2(circ);
    if q_contains(q, &o) {
        return -r2;
    }
    let n = q.len();
    let mut best = f64::INFINITY;
    for e in 0..n {
        let (a, b) = (q[e], q[(e + 1) % n]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let dd = d[0] * d[0] + d[1] * d[1];
        let s =
            if dd > 0.0 { (((o[0] - a[0]) * d[0] + (o[1] - a[1]) * d[1]) / dd).clamp(0.0, 1.0) } else { 0.0 };
        let p = [a[0] + s * d[0] - o[0], a[1] + s * d[1] - o[1]];
        best = best.min(p[0] * p[0] + p[1] * p[1]);
    }
    best - r2
}

/// The test without complements: whether the polygon and every disk share a point.
fn disks_meet(ws: &LiftWorkspace) -> Test {
    let (q, disks) = (&ws.q, &ws.disks);
    let mut found = None;
    let mut consider = |v: [f64; 2]| {
        if found.is_none() && q_contains(q, &v) && disks.iter().all(|d| power(&v, d) <= MEMBER_TOL) {
            found = Some(v);
        }
    };
    for &v in q {
        consider(v);
    }
    let n = q.len();
    for e in 0..n {
        for d in disks {
            segment_circle(q[e], q[(e + 1) % n], d, &mut consider);
        }
    }
    for (a, d) in disks.iter().enumerate() {
        consider(centre_of(d));
        for d2 in &disks[a + 1..] {
            circle_circle(d, d2, &mut consider);
        }
    }
    match found {
        Some(v) => Test { margin: f64::INFINITY, witness: v },
        None => Test { margin: f64::NEG_INFINITY, witness: [f64::NAN, f64::NAN] },
    }
}

/// The largest level of the families at x (−inf without families).
fn level_at(fams: &[LiftedFamily], x: &[f64; 2]) -> f64 {
    fams.iter().map(|f| f.value(x)).fold(f64::NEG_INFINITY, f64::max)
}

/// Solves the lifted program (see the module docs) from the start point `x0`, which must lie
/// in the halfspaces: its optimum into `out` (status [`Status::Optimal`], the first-order
/// certificate of the active families and halfspaces) with the lower level of the
/// certificate, or `None` when the search cannot decide (a level that is not finite, a start
/// whose level the test does not confirm, no infeasible level below it). `floor` is a known
/// lower bound of t (−inf when none); `box_r` the half-width of a box around the origin that
/// contains the halfspaces' polygon.
pub fn solve_lifted(
    fams: &[LiftedFamily],
    halfspaces: &[Halfspace<2>],
    x0: [f64; 2],
    floor: f64,
    box_r: f64,
    ws: &mut LiftWorkspace,
    out: &mut Solution<2>,
) -> Option<LiftedCertificate> {
    let t0 = level_at(fams, &x0).max(floor);
    if !t0.is_finite() || fams.is_empty() {
        return None;
    }
    let mut tests = 0;
    let mut test = |t: f64, ws: &mut LiftWorkspace| {
        tests += 1;
        test_level(fams, halfspaces, box_r, t, ws)
    };
    // The upper end: x0 itself is feasible at t0.
    let (mut hi, mut w_hi) = (t0, x0);
    let first = test(hi, ws);
    let mut f_hi = if first.feasible() && first.margin.is_finite() { first.margin } else { 0.0 };
    // The lower end.
    let (mut lo, mut f_lo);
    if floor.is_finite() && floor < hi {
        let r = test(floor, ws);
        if r.feasible() {
            return finish(fams, halfspaces, r.witness, floor, tests, out);
        }
        (lo, f_lo) = (floor, r.margin);
    } else if floor.is_finite() {
        return finish(fams, halfspaces, x0, hi, tests, out);
    } else {
        let mut span = 1.0 + hi.abs();
        loop {
            let t = hi - span;
            let r = test(t, ws);
            if !r.feasible() {
                (lo, f_lo) = (t, r.margin);
                break;
            }
            (hi, w_hi, f_hi) = (t, r.witness, r.margin.min(f64::MAX));
            span *= 2.0;
            if !(span < 1e6 * (1.0 + t0.abs())) {
                return None;
            }
        }
    }
    // Regula falsi (Illinois) on the margin, bisection where it is not finite or slow: first
    // to COARSE_GAP, where the witness is polished onto its support and one test just below
    // the polished level usually closes the bracket; else on to LEVEL_GAP.
    let mut side = 0i8;
    let mut coarse = true;
    for _ in 0..200 {
        let width = hi - lo;
        if coarse && !(width > COARSE_GAP * (1.0 + hi.abs())) {
            coarse = false;
            let t_w = level_at(fams, &w_hi);
            let (xp, tp) = polish(fams, halfspaces, w_hi, t_w, COARSE_GUESS_TOL);
            let below = tp - LEVEL_GAP * (1.0 + tp.abs());
            if tp <= hi && below > lo {
                let r = test(below, ws);
                if !r.feasible() {
                    return finish(fams, halfspaces, xp, below, tests, out);
                }
                (hi, w_hi, f_hi) = (below, r.witness, r.margin.min(f64::MAX));
            }
            continue;
        }
        if !(width > LEVEL_GAP * (1.0 + hi.abs())) {
            break;
        }
        let mut t = if f_lo.is_finite() && f_hi.is_finite() && f_hi > f_lo {
            hi - f_hi * width / (f_hi - f_lo)
        } else {
            0.5 * (lo + hi)
        };
        // Keep every step well inside the bracket.
        let guard = 1e-3 * width;
        if !(t > lo + guard && t < hi - guard) {
            t = 0.5 * (lo + hi);
        }
        let r = test(t, ws);
        if r.feasible() {
            (hi, w_hi) = (t, r.witness);
            f_hi = r.margin.min(f64::MAX);
            if side == 1 {
                f_lo *= 0.5;
            }
            side = 1;
        } else {
            lo = t;
            f_lo = r.margin;
            if side == -1 {
                f_hi *= 0.5;
            }
            side = -1;
        }
    }
    if !(hi - lo <= LEVEL_GAP * (1.0 + hi.abs())) {
        return None;
    }
    finish(fams, halfspaces, w_hi, lo, tests, out)
}

/// Writes the answer at witness x with lower level `lo` (a level with no feasible point, or
/// the program's floor).
fn finish(
    fams: &[LiftedFamily],
    halfspaces: &[Halfspace<2>],
    x: [f64; 2],
    lo: f64,
    tests: usize,
    out: &mut Solution<2>,
) -> Option<LiftedCertificate> {
    if !(x[0].is_finite() && x[1].is_finite()) {
        return None;
    }
    let t = level_at(fams, &x);
    if !t.is_finite() {
        return None;
    }
    let (x, t) = polish(fams, halfspaces, x, t, GUESS_TOL);
    first_order(fams, halfspaces, x, t, out);
    out.pivots = tests;
    out.basis_calls = tests;
    // (The feasible sets grow with t, so any level below an empty one is empty too: the
    // lower level is kept at least LEVEL_GAP below the answer's, where the exhaustive check
    // of the certificate is not decided by rounding.)
    Some(LiftedCertificate { t_lower: lo.min(t - LEVEL_GAP * (1.0 + t.abs())), tests })
}

/// Activity tolerance of the certificate (relative, like the solvers').
const ACTIVE_TOL: f64 = 1e-9;

/// Activity tolerance of the support guessed at a witness before it is polished: where the
/// optimum is a tangency, the witness at a level LEVEL_GAP above it is about √LEVEL_GAP away.
const GUESS_TOL: f64 = 1e-5;

/// The same for the witness at [`COARSE_GAP`], farther from the optimum.
const COARSE_GUESS_TOL: f64 = 1e-3;

/// The witness x (level t) moved onto the optimum of its support: the support is the min-norm
/// point's of the gradients of the families and the normals of the halfspaces within
/// [`GUESS_TOL`] of active there, and Newton solves its first-order system (the families at
/// one level, the halfspaces tight, the multipliers' combination of gradients and normals
/// zero, the family multipliers summing to 1; Hessians by central differences of the
/// gradients). The polished point replaces the witness only when it lies in the halfspaces and
/// its level is not above the witness's; where the witness is a crossing of three curves it is
/// already on the optimum up to the level gap, and where the optimum is a tangency it is
/// √LEVEL_GAP away from it, which the certificate's stationarity would not forgive.
fn polish(
    fams: &[LiftedFamily],
    halfspaces: &[Halfspace<2>],
    x: [f64; 2],
    t: f64,
    guess: f64,
) -> ([f64; 2], f64) {
    let mut gens: SmallVec<[[f64; 2]; 8]> = SmallVec::new();
    let mut ids: SmallVec<[(bool, usize); 8]> = SmallVec::new();
    for (i, f) in fams.iter().enumerate() {
        if (f.value(&x) - t).abs() <= guess * (1.0 + t.abs()) {
            gens.push(f.grad(&x));
            ids.push((true, i));
        }
    }
    let np = gens.len();
    for (j, h) in halfspaces.iter().enumerate() {
        let na = (h.a[0] * h.a[0] + h.a[1] * h.a[1]).sqrt();
        if h.violation(&x).abs() <= guess * na {
            gens.push(h.a);
            ids.push((false, j));
        }
    }
    if np == 0 {
        return (x, t);
    }
    let mn = min_norm::<2>(&gens, np);
    let (mut fs, mut hs): (SmallVec<[usize; 4]>, SmallVec<[usize; 4]>) = (SmallVec::new(), SmallVec::new());
    let (mut lam, mut mu): (SmallVec<[f64; 4]>, SmallVec<[f64; 4]>) = (SmallVec::new(), SmallVec::new());
    for k in 0..mn.len {
        match ids[mn.idx[k]] {
            (true, i) => {
                fs.push(i);
                lam.push(mn.w[k]);
            }
            (false, j) => {
                hs.push(j);
                mu.push(mn.w[k]);
            }
        }
    }
    let (m, h) = (fs.len(), hs.len());
    let n = 3 + m + h;
    let (mut y, mut tt) = (x, t);
    let hess = |f: &LiftedFamily, y: &[f64; 2]| {
        let e = 1e-6;
        let mut hm = [[0.0; 2]; 2];
        for d in 0..2 {
            let (mut p, mut q) = (*y, *y);
            p[d] += e;
            q[d] -= e;
            let (gp, gq) = (f.grad(&p), f.grad(&q));
            hm[0][d] = (gp[0] - gq[0]) / (2.0 * e);
            hm[1][d] = (gp[1] - gq[1]) / (2.0 * e);
        }
        hm
    };
    let mut a: SmallVec<[f64; 128]> = smallvec::smallvec![0.0; n * n];
    let mut r: SmallVec<[f64; 16]> = smallvec::smallvec![0.0; n];
    for _ in 0..30 {
        a.iter_mut().for_each(|v| *v = 0.0);
        // Rows: m activities, h tight halfspaces, 2 stationarity, 1 sum of multipliers.
        // Columns: x (2), t, lambda (m), mu (h).
        let mut st = [0.0; 2];
        let mut hsum = [[0.0; 2]; 2];
        let mut worst: f64 = 0.0;
        for (k, &i) in fs.iter().enumerate() {
            let f = &fams[i];
            let (q, g) = (f.value(&y), f.grad(&y));
            r[k] = -(q - tt);
            worst = worst.max((q - tt).abs());
            a[k * n] = g[0];
            a[k * n + 1] = g[1];
            a[k * n + 2] = -1.0;
            let hm = hess(f, &y);
            for u in 0..2 {
                st[u] += lam[k] * g[u];
                for v in 0..2 {
                    hsum[u][v] += lam[k] * hm[u][v];
                }
                // d stationarity / d lambda_k
                a[(m + h + u) * n + 3 + k] = g[u];
            }
            a[(m + h + 2) * n + 3 + k] = 1.0;
        }
        for (k, &j) in hs.iter().enumerate() {
            let hp = &halfspaces[j];
            let v = hp.violation(&y);
            r[m + k] = -v;
            worst = worst.max(v.abs());
            a[(m + k) * n] = hp.a[0];
            a[(m + k) * n + 1] = hp.a[1];
            for u in 0..2 {
                st[u] += mu[k] * hp.a[u];
                a[(m + h + u) * n + 3 + m + k] = hp.a[u];
            }
        }
        for u in 0..2 {
            r[m + h + u] = -st[u];
            worst = worst.max(st[u].abs());
            for v in 0..2 {
                a[(m + h + u) * n + v] = hsum[u][v];
            }
        }
        let ls: f64 = lam.iter().sum();
        r[m + h + 2] = -(ls - 1.0);
        worst = worst.max((ls - 1.0).abs());
        if worst <= 1e-15 {
            break;
        }
        if crate::geom::solve_dense(&mut a, &mut r, n).is_none() {
            return (x, t);
        }
        y = [y[0] + r[0], y[1] + r[1]];
        tt += r[2];
        for k in 0..m {
            lam[k] += r[3 + k];
        }
        for k in 0..h {
            mu[k] += r[3 + m + k];
        }
        if !(y[0].is_finite() && y[1].is_finite() && tt.is_finite()) {
            return (x, t);
        }
    }
    let inside = halfspaces.iter().all(|hp| {
        let na = (hp.a[0] * hp.a[0] + hp.a[1] * hp.a[1]).sqrt();
        hp.violation(&y) <= 1e-13 * na
    });
    let ty = level_at(fams, &y);
    if inside && ty <= t && (y[0] - x[0]).abs().max((y[1] - x[1]).abs()) <= 1e-2 {
        (y, ty)
    } else {
        (x, t)
    }
}

/// The certificate at (x, t): the active families and halfspaces, and the multipliers of the
/// min-norm point of the active gradients (hull) and normals (cone), its support as basis.
fn first_order(
    fams: &[LiftedFamily],
    halfspaces: &[Halfspace<2>],
    x: [f64; 2],
    t: f64,
    out: &mut Solution<2>,
) {
    out.status = Status::Optimal;
    out.x = x;
    out.t = t;
    out.basis.clear();
    out.lambda.clear();
    out.active_halfspaces.clear();
    out.mu.clear();
    let mut gens: SmallVec<[[f64; 2]; 8]> = SmallVec::new();
    let mut ids: SmallVec<[(bool, usize); 8]> = SmallVec::new();
    for (i, f) in fams.iter().enumerate() {
        if (f.value(&x) - t).abs() <= ACTIVE_TOL * (1.0 + t.abs()) {
            gens.push(f.grad(&x));
            ids.push((true, i));
        }
    }
    let np = gens.len();
    for (j, h) in halfspaces.iter().enumerate() {
        let na = (h.a[0] * h.a[0] + h.a[1] * h.a[1]).sqrt();
        if h.violation(&x).abs() <= ACTIVE_TOL * na.max(f64::MIN_POSITIVE) {
            gens.push(h.a);
            ids.push((false, j));
        }
    }
    if np == 0 {
        return;
    }
    let mn = min_norm::<2>(&gens, np);
    let mut fam: SmallVec<[(usize, f64); 4]> = SmallVec::new();
    let mut hs: SmallVec<[(usize, f64); 4]> = SmallVec::new();
    for k in 0..mn.len {
        let (is_fam, i) = ids[mn.idx[k]];
        if is_fam {
            fam.push((i, mn.w[k]));
        } else {
            hs.push((i, mn.w[k]));
        }
    }
    fam.sort_by_key(|p| p.0);
    hs.sort_by_key(|p| p.0);
    let sum: f64 = fam.iter().map(|p| p.1).sum();
    for (i, w) in fam {
        out.basis.push(i);
        out.lambda.push(if sum > 0.0 { w / sum } else { w });
    }
    for (j, w) in hs {
        out.active_halfspaces.push(j);
        out.mu.push(if sum > 0.0 { w / sum } else { w });
    }
}

/// Checks a solution of [`solve_lifted`] independently (see the module docs): the first-order
/// certificate by [`super::verify`] (point in the halfspaces, no family above t, basis active,
/// stationarity), the bracket `t_lower ≤ t` within `tol` (1 + |t|) (t within 1e-9 of the
/// optimum with the default [`super::CERTIFICATE_TOL`]), and that no point satisfies every
/// constraint at level `t_lower`: every crossing of two of the boundary curves there (the
/// halfspaces' lines, the box's sides, the families' lines and circles) and one point of every
/// circle violates some constraint.
pub fn verify_lifted(
    fams: &[LiftedFamily],
    halfspaces: &[Halfspace<2>],
    box_r: f64,
    sol: &Solution<2>,
    cert: &LiftedCertificate,
    tol: f64,
) -> Result<(), String> {
    super::verify(fams, halfspaces, sol, tol)?;
    let (t, lo) = (sol.t, cert.t_lower);
    if !(lo <= t && t - lo <= tol * (1.0 + t.abs())) {
        return Err(format!("lifted certificate: lower level {lo} does not bracket t = {t}"));
    }
    match crossing_point_at(fams, halfspaces, box_r, lo) {
        Some(x) => {
            Err(format!("lifted certificate: ({}, {}) is feasible at the lower level {lo}", x[0], x[1]))
        }
        None => Ok(()),
    }
}

/// A point satisfying every constraint at level `lo` among the crossings of two boundary
/// curves (the halfspaces' lines, the box's sides, the families' lines and circles) and one
/// point of each circle, or `None`: the exhaustive test of [`verify_lifted`], independent of
/// the power cells of the search (a nonempty feasible set, closed, bounded and bounded by these
/// curves, has a boundary point that is a crossing of two of them, or a whole circle of its
/// boundary). A candidate lies on the curves it is made from, where their constraints' values
/// are rounding noise: those hold by construction, and every other constraint is checked
/// exactly as computed (a third curve through a crossing at every level, as the angle lines
/// through one link vertex, is left to the other constraints: such points are outside the
/// kernel).
pub fn crossing_point_at(
    fams: &[LiftedFamily],
    halfspaces: &[Halfspace<2>],
    box_r: f64,
    lo: f64,
) -> Option<[f64; 2]> {
    // Owners: halfspace k is k, the box's sides are nh..nh+4, family f is nh + 4 + f.
    let nh = halfspaces.len();
    let mut lines: Vec<([f64; 2], f64, usize)> =
        halfspaces.iter().enumerate().map(|(k, h)| (h.a, -h.b, k)).collect();
    for (k, (a, b)) in
        [([1.0, 0.0], -box_r), ([-1.0, 0.0], -box_r), ([0.0, 1.0], -box_r), ([0.0, -1.0], -box_r)]
            .into_iter()
            .enumerate()
    {
        lines.push((a, b, nh + k));
    }
    let mut circles: Vec<(([f64; 2], f64), usize)> = Vec::new();
    for (i, f) in fams.iter().enumerate() {
        let (s, p, c) = f.at(lo);
        if s == 0.0 {
            lines.push((p, c, nh + 4 + i));
        } else {
            let circ = ([p[0] / s, p[1] / s], c / s);
            let r2 = radius2(&circ);
            if s > 0.0 && r2 < 0.0 {
                // An empty disk: nothing is feasible at this level.
                return None;
            }
            if r2 > 0.0 {
                circles.push((circ, nh + 4 + i));
            }
        }
    }
    // A constraint value v with terms of magnitude `scale` holds: at most 0, or for the curves
    // the candidate is made from, at most their rounding noise.
    let holds = |v: f64, scale: f64, own: bool| v <= if own { CROSSING_TOL * scale } else { 0.0 };
    let satisfies = |x: &[f64; 2], on: [usize; 2]| {
        let line = |a: [f64; 2], b: f64| {
            (a[0] * x[0] + a[1] * x[1] + b, (a[0] * x[0]).abs() + (a[1] * x[1]).abs() + b.abs())
        };
        (0..4).all(|k| {
            let (a, b, _) = lines[nh + k];
            let (v, sc) = line(a, b);
            holds(v, sc, on.contains(&(nh + k)))
        }) && halfspaces.iter().enumerate().all(|(k, h)| {
            let (v, sc) = line(h.a, -h.b);
            holds(v, sc, on.contains(&k))
        }) && fams
            .iter()
            .enumerate()
            .all(|(i, f)| holds(f.slack_at(x, lo), f.slack_scale(x, lo), on.contains(&(nh + 4 + i))))
    };
    let mut bad: Option<[f64; 2]> = None;
    let mut check = |x: [f64; 2], on: [usize; 2]| {
        if bad.is_none() && x[0].is_finite() && x[1].is_finite() && satisfies(&x, on) {
            bad = Some(x);
        }
    };
    for (i, &(a1, b1, o1)) in lines.iter().enumerate() {
        for &(a2, b2, o2) in &lines[i + 1..] {
            let det = a1[0] * a2[1] - a1[1] * a2[0];
            if det != 0.0 {
                check([(-b1 * a2[1] + b2 * a1[1]) / det, (-a1[0] * b2 + a2[0] * b1) / det], [o1, o2]);
            }
        }
        // A line meets a circle at ±√(r² − δ²) from the foot of the centre on the line (δ
        // the centre's distance): accurate even where they are nearly tangent.
        let n = (a1[0] * a1[0] + a1[1] * a1[1]).sqrt();
        if n > 0.0 {
            let (u, c0) = ([a1[0] / n, a1[1] / n], b1 / n);
            for (circ, oc) in &circles {
                let o = centre_of(circ);
                let dist = u[0] * o[0] + u[1] * o[1] + c0;
                let h2 = radius2(circ) - dist * dist;
                if !(h2 >= 0.0) {
                    continue;
                }
                let foot = [o[0] - dist * u[0], o[1] - dist * u[1]];
                let h = h2.sqrt();
                for sgn in [-1.0, 1.0] {
                    check([foot[0] - sgn * h * u[1], foot[1] + sgn * h * u[0]], [o1, *oc]);
                }
            }
        }
    }
    for (i, (c1, o1)) in circles.iter().enumerate() {
        let o = centre_of(c1);
        check([o[0] + radius2(c1).sqrt(), o[1]], [*o1, *o1]);
        for (c2, o2) in &circles[i + 1..] {
            circle_circle(c1, c2, &mut |x| check(x, [*o1, *o2]));
        }
    }
    bad
}
