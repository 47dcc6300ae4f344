//! A dedicated solver for programs whose families are all powers of a convex quadratic over an
//! affine function,
//!
//! `q(x) = w (α |x − m|² + β)^p / (k·x + k0)`, with w, α > 0, β ≥ 0, p ≥ 1,
//!
//! defined where k·x + k0 > 0: the volume-length ratio of a simplex with one moving vertex
//! (α = d, m the centroid of the fixed facet, p = d/2, k·x + k0 = d! V), hence the mean ratio's
//! programs (`min-mean-ratio` and `min-volume-length` in any dimension). The numerator is
//! strictly convex and the denominator affine, so every sublevel set {q ≤ t} = {N − t L ≤ 0}
//! is strictly convex, and q alone has one minimiser, in closed form: on the line through m
//! along k, where (2p − 1) α |k|² τ² + 2 α p L(m) τ − β = 0 (τ the position along k).
//!
//! The driver is the farthest-first LP-type pivot of [`super::lp_type`] without its general
//! machinery (no bounding box, no floor, no proximal tie-break: each subproblem's optimum is
//! unique, and every family alone has a finite one):
//!
//! 1. start from the worst family at x0 alone (its closed-form minimiser), or from a guessed
//!    working set (a hint: the support of the same star's last solve), Newton from x0;
//! 2. add the most violated halfspace (as a distance), else the most violated family; when the
//!    working set already has d+1 members the one leaving is chosen by the ratio test of a dual
//!    simplex step on the linearisation;
//! 3. Newton on the KKT system of the working set (every member an equality, the fractional form
//!    N − t L for families): for d+1 members root finding on the d+1 equations alone, for fewer
//!    a step by the range space of Σν ∇²N (a d × d Cholesky factorisation and the small Schur
//!    complement of the multipliers and the level; the whole KKT matrix by LU where Σν ∇²N is
//!    not safely positive definite). A family entering a one-family working set starts where
//!    the two cross on the segment to its own minimiser (or settles alone at that minimiser if
//!    it holds the other); a line search that has to cut a step below 2⁻⁹ while the residual
//!    is still large gives the working set up at once. A member whose multiplier is negative
//!    where Newton converged, or where it stalled (a member that should not be active pulls the
//!    wrong way), leaves, and a member that left and is violated again comes back through the
//!    scan;
//! 4. stop when nothing is violated. The pivots before the last are loose (Newton to
//!    [`LOOSE_TOL`], violations beyond [`LOOSE_VIOLATION`]): only the last working set needs
//!    the strict tolerances, to which it is then polished before a final strict scan.
//!
//! A working set whose Newton does not converge even without its negative members, a full
//! working set whose ratio test finds no member to leave, or more working-set changes than
//! constraints plus [`EXTRA_CHANGES`] are not handled: the solve **declines** (returns
//! `false`) and the caller runs the general driver. What it returns when it accepts is a
//! certificate in the sense of [`super::certificate`] (every family at most t, every halfspace
//! held, nonnegative multipliers summing to one, stationarity to [`super::NEWTON_TOL`]); by the
//! KKT sufficiency of quasi-convex programs it is the global optimum.
//!
//! A [`Hint`] (the support of the same star's last solve, two words per vertex in a sweep)
//! starts Newton from x0 on that working set instead; in a sweep this is the usual case, and
//! it settles in a few Newton iterations with no pivot.

use super::certificate::{Solution, Status};
use super::small::{self, Piv, MAXM};
use super::{Family, Frac, Halfspace, MAX_DIM, MULTIPLIER_TOL, NEWTON_STALL_TOL, NEWTON_TOL, VIOLATION_TOL};
use crate::geom::dot;

/// Largest working set: d+1 members, and one entering.
const MAXW: usize = MAX_DIM + 2;
/// Newton iterations per working set.
const MAX_NEWTON: usize = 30;
/// Newton iterations after which a full working set whose scaled residual is still above
/// [`VERTEX_HOPELESS`] is given up (its d+1 level surfaces most likely do not meet nearby).
const VERTEX_PATIENCE: usize = 8;
/// See [`VERTEX_PATIENCE`].
const VERTEX_HOPELESS: f64 = 1e-3;
/// Halvings of a Newton step's line search.
const MAX_HALVINGS: usize = 30;
/// Halvings of a Newton step's line search from a residual already below
/// [`NEWTON_STALL_TOL`]: there a full step that does not lower the merit has most likely met
/// the rounding floor, and the working set counts as converged either way.
const FLOOR_HALVINGS: usize = 3;
/// Halvings of a Newton step's line search from a residual above [`VERTEX_HOPELESS`]: a
/// direction that lowers the merit only for steps below 2⁻⁹ there has met a working set
/// whose Newton does not converge (a member that should leave), and further tiny steps only
/// delay the verdict (up to [`MAX_NEWTON`] iterations of [`MAX_HALVINGS`] evaluations).
const FAR_HALVINGS: usize = 10;
/// Newton tolerance (scaled KKT residual) of the pivots before the last working set.
const LOOSE_TOL: f64 = 1e-3;
/// Violation tolerance (relative, as [`VIOLATION_TOL`]) of the pivots before the polish.
const LOOSE_VIOLATION: f64 = 1e-3;
/// Working-set changes (pivots and leaves) per solve, beyond the number of constraints.
const EXTRA_CHANGES: usize = 16;

/// `w (α |x − m|² + β)^p / (k·x + k0)` (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowQuad<const D: usize> {
    /// Weight w > 0.
    pub w: f64,
    /// α > 0.
    pub alpha: f64,
    /// Centre m of the quadratic.
    pub m: [f64; D],
    /// β ≥ 0.
    pub beta: f64,
    /// Power p ≥ 1.
    pub p: f64,
    /// Gradient k of the denominator.
    pub k: [f64; D],
    /// Constant k0 of the denominator.
    pub k0: f64,
}

/// (s^p, p s^(p−1), p (p−1) s^(p−2)) for s ≥ 0, p ≥ 1, the usual powers without `powf`.
#[inline]
fn pow3(s: f64, p: f64) -> (f64, f64, f64) {
    if p == 1.5 {
        let r = s.sqrt();
        (s * r, 1.5 * r, if r > 0.0 { 0.75 / r } else { f64::INFINITY })
    } else if p == 2.0 {
        (s * s, 2.0 * s, 2.0)
    } else if p == 1.0 {
        (s, 1.0, 0.0)
    } else if p == 3.0 {
        (s * s * s, 3.0 * s * s, 6.0 * s)
    } else if p == 2.5 {
        let r = s.sqrt();
        (s * s * r, 2.5 * s * r, 3.75 * r)
    } else {
        let v = s.powf(p);
        (v, p * v / s, p * (p - 1.0) * v / (s * s))
    }
}

impl<const D: usize> PowQuad<D> {
    /// Whether the parameters are in the class the solver handles.
    pub fn is_valid(&self) -> bool {
        self.w > 0.0
            && self.alpha > 0.0
            && self.beta >= 0.0
            && self.p >= 1.0
            && self.w.is_finite()
            && self.alpha.is_finite()
            && self.beta.is_finite()
            && self.p.is_finite()
            && self.k0.is_finite()
            && self.m.iter().chain(self.k.iter()).all(|c| c.is_finite())
            && dot(self.k, self.k) > 0.0
    }

    /// The family restricted to the affine subspace x = p0 + B s, the columns of B (`basis`)
    /// orthonormal: again of the class, with m' = Bᵀ(m − p0), β' = β + α |(I − BBᵀ)(m − p0)|²,
    /// k' = Bᵀk and k0' = k0 + k·p0 (not [`PowQuad::is_valid`] when k' = 0: the family is then
    /// constant on the subspace).
    pub fn on_affine<const K: usize>(&self, p0: &[f64; D], basis: &[[f64; D]; K]) -> PowQuad<K> {
        let mut d = [0.0; D];
        for i in 0..D {
            d[i] = self.m[i] - p0[i];
        }
        let mut m = [0.0; K];
        let mut k = [0.0; K];
        let mut perp = d;
        for c in 0..K {
            m[c] = dot(basis[c], d);
            k[c] = dot(basis[c], self.k);
            for i in 0..D {
                perp[i] -= m[c] * basis[c][i];
            }
        }
        PowQuad {
            w: self.w,
            alpha: self.alpha,
            m,
            beta: self.beta + self.alpha * dot(perp, perp),
            p: self.p,
            k,
            k0: self.k0 + dot(self.k, *p0),
        }
    }

    /// The denominator k·x + k0.
    #[inline]
    pub fn lin(&self, x: &[f64; D]) -> f64 {
        dot(self.k, *x) + self.k0
    }

    /// α |x − m|² + β and x − m.
    #[inline]
    fn quad(&self, x: &[f64; D]) -> (f64, [f64; D]) {
        let mut y = [0.0; D];
        let mut s = 0.0;
        for i in 0..D {
            y[i] = x[i] - self.m[i];
            s += y[i] * y[i];
        }
        (self.alpha * s + self.beta, y)
    }

    /// The numerator N = w s^p.
    #[inline]
    fn num(&self, x: &[f64; D]) -> f64 {
        let (s, _) = self.quad(x);
        self.w * pow3(s, self.p).0
    }

    /// (N, ∇N, ∇²N) at x.
    #[inline]
    fn num_derivs(&self, x: &[f64; D]) -> (f64, [f64; D], [[f64; D]; D]) {
        let (s, y) = self.quad(x);
        let (v, d1, d2) = pow3(s, self.p);
        let a = 2.0 * self.alpha;
        let mut g = [0.0; D];
        let mut h = [[0.0; D]; D];
        let c1 = self.w * d1 * a;
        let c2 = if d2 != 0.0 { self.w * d2 * a * a } else { 0.0 };
        for i in 0..D {
            g[i] = c1 * y[i];
            for j in 0..D {
                h[i][j] = c2 * y[i] * y[j];
            }
            h[i][i] += c1;
        }
        (self.w * v, g, h)
    }

    /// The minimiser of q alone (closed form, see the module docs).
    pub fn min_point(&self) -> [f64; D] {
        let kk = dot(self.k, self.k);
        let l0 = self.lin(&self.m);
        let (a, b, c) = ((2.0 * self.p - 1.0) * self.alpha * kk, 2.0 * self.alpha * self.p * l0, -self.beta);
        // The root with k·x + k0 > 0, written to avoid cancellation.
        let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
        let tau = if a > 0.0 {
            if b >= 0.0 {
                if b + disc > 0.0 {
                    -2.0 * c / (b + disc)
                } else {
                    0.0
                }
            } else {
                (disc - b) / (2.0 * a)
            }
        } else {
            0.0
        };
        let mut x = self.m;
        for i in 0..D {
            x[i] += tau * self.k[i];
        }
        x
    }
}

impl<const D: usize> Family<D> for PowQuad<D> {
    fn value(&self, x: &[f64; D]) -> f64 {
        let l = self.lin(x);
        if !(l > 0.0) {
            return f64::INFINITY;
        }
        self.num(x) / l
    }
    fn grad(&self, x: &[f64; D]) -> [f64; D] {
        self.value_grad(x).1
    }
    fn value_grad(&self, x: &[f64; D]) -> (f64, [f64; D]) {
        let l = self.lin(x);
        if !(l > 0.0) {
            return (f64::INFINITY, [0.0; D]);
        }
        let (n, gn, _) = self.num_derivs(x);
        let q = n / l;
        let mut g = [0.0; D];
        for i in 0..D {
            g[i] = (gn[i] - q * self.k[i]) / l;
        }
        (q, g)
    }
    fn fractional(&self, x: &[f64; D]) -> Option<Frac<D>> {
        let l = self.lin(x);
        if !(l > 0.0) {
            return None;
        }
        let (n, gn, hn) = self.num_derivs(x);
        Some(Frac { n, gn, hn, d: l, gd: self.k, hd: [[0.0; D]; D] })
    }
    fn exceeds(&self, x: &[f64; D], level: f64) -> bool {
        let l = self.lin(x);
        !(l > 0.0 && self.num(x) <= level * l)
    }
}

/// A member of a working set: a family or a halfspace, by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Member {
    /// Family i.
    Family(u32),
    /// Halfspace j.
    Wall(u32),
}

/// A working set guessed from an earlier solve, packed in two words (for drivers that keep
/// one per vertex in atomics): eight 16-bit slots, 0 empty, else the index plus one with the
/// top bit set for a halfspace. All zero: no hint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Hint {
    members: [Member; MAXW],
    n: usize,
}

impl Hint {
    /// The hint of a solution's support (empty when it does not fit: more than d+1 members
    /// or an index of 2^15 − 1 or more).
    pub fn of_support(families: &[usize], halfspaces: &[usize]) -> Hint {
        let mut h = Hint::default();
        if families.len() + halfspaces.len() > MAXW
            || families.iter().chain(halfspaces).any(|&i| i >= Self::LIMIT)
        {
            return h;
        }
        for &i in families {
            h.members[h.n] = Member::Family(i as u32);
            h.n += 1;
        }
        for &j in halfspaces {
            h.members[h.n] = Member::Wall(j as u32);
            h.n += 1;
        }
        h
    }
    const LIMIT: usize = (1 << 15) - 1;
    /// The guessed working set.
    pub fn members(&self) -> &[Member] {
        &self.members[..self.n]
    }
    /// The hint as two words.
    pub fn to_words(&self) -> [u64; 2] {
        let mut w = [0u64; 2];
        for (k, m) in self.members().iter().enumerate() {
            let slot = match *m {
                Member::Family(i) => i as u64 + 1,
                Member::Wall(j) => (j as u64 + 1) | 0x8000,
            };
            w[k / 4] |= slot << (16 * (k % 4));
        }
        w
    }
    /// The hint of [`Hint::to_words`].
    pub fn from_words(w: [u64; 2]) -> Hint {
        let mut h = Hint::default();
        for k in 0..MAXW {
            let slot = (w[k / 4] >> (16 * (k % 4))) & 0xffff;
            if slot == 0 {
                break;
            }
            let i = ((slot & 0x7fff) - 1) as u32;
            h.members[h.n] = if slot & 0x8000 != 0 { Member::Wall(i) } else { Member::Family(i) };
            h.n += 1;
        }
        h
    }
}

impl Default for Member {
    fn default() -> Self {
        Member::Family(0)
    }
}

/// Counts of a solve, for benchmarks and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PowQuadStats {
    /// Members added (pivots).
    pub pivots: usize,
    /// Newton iterations in all.
    pub newton: usize,
    /// Why the last solve declined (0: it did not).
    pub declined: u8,
}

/// Reasons to decline (values of [`PowQuadStats::declined`]).
pub mod decline {
    /// A family is outside the solver's class, or the input is not finite.
    pub const INPUT: u8 = 1;
    /// Newton on a working set did not converge.
    pub const NEWTON: u8 = 2;
    /// The ratio test found no member to leave.
    pub const RATIO: u8 = 3;
    /// Too many working-set changes.
    pub const CHANGES: u8 = 4;
    /// The last working set could not be polished to the strict tolerance.
    pub const POLISH: u8 = 5;
}

/// The working set and its KKT point.
#[derive(Clone, Copy, Debug)]
struct State<const D: usize> {
    x: [f64; D],
    t: f64,
    n: usize,
    members: [Member; MAXW],
    /// Multipliers: ν of N − t L for families, μ for halfspaces.
    mult: [f64; MAXW],
}

/// Reusable storage of [`solve_powquad_into`] (none is needed between solves; the type keeps
/// the statistics of the last one).
#[derive(Clone, Debug, Default)]
pub struct PowQuadWorkspace {
    /// Counts of the last solve.
    pub stats: PowQuadStats,
}

/// The constraint gradient of a member in (x, t) space at (x, t) and its residual (N − t L, or
/// a·x − b); for a family also ∇²N.
#[derive(Clone, Copy)]
struct Row<const D: usize> {
    g: [f64; D],
    gt: f64,
    r: f64,
    /// The residual in level units ((q − t) for a family, the distance for a halfspace).
    scaled: f64,
    /// `scaled / r`.
    weight: f64,
    /// ∇²N = c1 I + c2 y yᵀ (y = x − m) for a family, kept as its factors.
    c1: f64,
    c2: f64,
    y: [f64; D],
    fam: bool,
    k: [f64; D],
}

impl<const D: usize> Row<D> {
    const ZERO: Row<D> = Row {
        g: [0.0; D],
        gt: 0.0,
        r: 0.0,
        scaled: 0.0,
        weight: 0.0,
        c1: 0.0,
        c2: 0.0,
        y: [0.0; D],
        fam: false,
        k: [0.0; D],
    };

    /// Entry (i, j) of ∇²N (as [`PowQuad`]'s `num_derivs` computes it).
    #[inline(always)]
    fn hess(&self, i: usize, j: usize) -> f64 {
        let v = self.c2 * self.y[i] * self.y[j];
        if i == j {
            v + self.c1
        } else {
            v
        }
    }
}

#[inline]
fn row<const D: usize>(fams: &[PowQuad<D>], hs: &[Halfspace<D>], m: Member, x: &[f64; D], t: f64) -> Row<D> {
    match m {
        Member::Family(i) => {
            let f = &fams[i as usize];
            let l = f.lin(x);
            let (s, y) = f.quad(x);
            let (v, d1, d2) = pow3(s, f.p);
            let a = 2.0 * f.alpha;
            let c1 = f.w * d1 * a;
            let c2 = if d2 != 0.0 { f.w * d2 * a * a } else { 0.0 };
            let mut g = [0.0; D];
            for c in 0..D {
                g[c] = c1 * y[c] - t * f.k[c];
            }
            let r = f.w * v - t * l;
            let weight = 1.0 / (l * (1.0 + t.abs()));
            Row { g, gt: -l, r, scaled: r * weight, weight, c1, c2, y, fam: true, k: f.k }
        }
        Member::Wall(j) => {
            let h = &hs[j as usize];
            let r = h.violation(x);
            let weight = 1.0 / dot(h.a, h.a).sqrt();
            Row {
                g: h.a,
                gt: 0.0,
                r,
                scaled: r * weight,
                weight,
                c1: 0.0,
                c2: 0.0,
                y: [0.0; D],
                fam: false,
                k: [0.0; D],
            }
        }
    }
}

/// The KKT residual of a working set at its state: the largest scaled residual (+inf outside
/// a member family's domain); the rows into `rows` and the Newton right-hand side into `rhs`.
fn residual<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    st: &State<D>,
    rows: &mut [Row<D>; MAXW],
    rhs: &mut [f64; MAXM],
    wts: &mut [f64; MAXM],
) -> f64 {
    let mut rx = [0.0; D];
    let mut scale = 1.0;
    let mut rt = 1.0;
    let mut worst = 0.0f64;
    for k in 0..st.n {
        let rw = row(fams, hs, st.members[k], &st.x, st.t);
        if rw.fam && !(rw.gt < 0.0) {
            return f64::INFINITY;
        }
        let mu = st.mult[k];
        for c in 0..D {
            let v = mu * rw.g[c];
            rx[c] += v;
            scale += v.abs();
        }
        rt += mu * rw.gt;
        worst = worst.max(rw.scaled.abs());
        rhs[D + 1 + k] = -rw.r;
        wts[D + 1 + k] = rw.weight;
        rows[k] = rw;
    }
    for c in 0..D {
        rhs[c] = -rx[c];
        wts[c] = 1.0 / scale;
        worst = worst.max(rx[c].abs() / scale);
    }
    rhs[D] = -rt;
    wts[D] = 1.0;
    worst = worst.max(rt.abs());
    if worst.is_finite() {
        worst
    } else {
        f64::INFINITY
    }
}

/// Halvings of the line search of a Newton step from scaled residual `res`.
#[inline]
fn halvings(res: f64) -> usize {
    if res <= NEWTON_STALL_TOL {
        FLOOR_HALVINGS
    } else if res > VERTEX_HOPELESS {
        FAR_HALVINGS
    } else {
        MAX_HALVINGS
    }
}

/// Newton on the KKT system of the working set from `st` to scaled residual `tol`; `true`
/// when it converged (or stalled below [`NEWTON_STALL_TOL`]).
fn newton<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    st: &mut State<D>,
    tol: f64,
    stats: &mut PowQuadStats,
) -> bool {
    if st.n == D + 1 {
        return newton_vertex(fams, hs, st, tol, stats);
    }
    let n = D + 1 + st.n;
    let mut rows = [Row::<D>::ZERO; MAXW];
    let mut rhs = [0.0; MAXM];
    let mut wts = [0.0; MAXM];
    let mut res = residual(fams, hs, st, &mut rows, &mut rhs, &mut wts);
    if !res.is_finite() {
        // A family of the working set is outside its domain here.
        return false;
    }
    // The line search's merit: the largest residual weighted as at the step's start (a fixed
    // weighting, for which the Newton direction is a descent direction).
    let merit = |rhs: &[f64; MAXM], w: &[f64; MAXM]| (0..n).fold(0.0f64, |m, i| m.max((rhs[i] * w[i]).abs()));
    for _ in 0..MAX_NEWTON {
        if res <= tol {
            return true;
        }
        stats.newton += 1;
        let mut dz = rhs;
        if !range_space_step(&rows, st, &mut dz) {
            // The symmetric KKT matrix [[Σν ∇²N, −Σν k, G], [−Σν kᵀ, 0, gt], [Gᵀ, gtᵀ, 0]],
            // factorised whole (Σν ∇²N not positive definite: a negative multiplier).
            let mut a = [0.0; MAXM * MAXM];
            let a = &mut a[..n * n];
            for k in 0..st.n {
                let rw = &rows[k];
                let mu = st.mult[k];
                let col = D + 1 + k;
                if rw.fam {
                    for i in 0..D {
                        for j in 0..D {
                            a[i * n + j] += mu * rw.hess(i, j);
                        }
                        a[i * n + D] -= mu * rw.k[i];
                        a[D * n + i] -= mu * rw.k[i];
                    }
                }
                for i in 0..D {
                    a[i * n + col] = rw.g[i];
                    a[col * n + i] = rw.g[i];
                }
                a[D * n + col] = rw.gt;
                a[col * n + D] = rw.gt;
            }
            let mut piv: Piv = [0; MAXM];
            dz = rhs;
            if !small::factor(a, n, &mut piv) || !small::solve(a, n, &piv, &mut dz[..n]) {
                return res <= NEWTON_STALL_TOL;
            }
        }
        let base = *st;
        let base_res = res;
        let w0 = wts;
        let m0 = merit(&rhs, &w0);
        let mut step = 1.0;
        let mut moved = false;
        for _ in 0..halvings(base_res) {
            for i in 0..D {
                st.x[i] = base.x[i] + step * dz[i];
            }
            st.t = base.t + step * dz[D];
            for k in 0..st.n {
                st.mult[k] = base.mult[k] + step * dz[D + 1 + k];
            }
            let r = residual(fams, hs, st, &mut rows, &mut rhs, &mut wts);
            if r <= tol || (r.is_finite() && merit(&rhs, &w0) < m0 * (1.0 - 1e-4 * step)) {
                res = r;
                moved = true;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            *st = base;
            return base_res <= NEWTON_STALL_TOL;
        }
    }
    res <= NEWTON_STALL_TOL
}

/// The Newton step of a working set with fewer than d+1 members by the range space of
/// H = Σν ∇²N (m ≤ d members): with C = [−Σν k, G] (the coupling of x to (t, ν)) and E = [[0, gtᵀ], [gt, 0]],
/// the KKT system [[H, C], [Cᵀ, E]] (dx, u) = (b1, b2) is H dx = b1 − C u with
/// (E − Cᵀ H⁻¹ C) u = b2 − Cᵀ H⁻¹ b1: a Cholesky factorisation of the d × d block H
/// (Σν (c1 I + c2 y yᵀ), c1 > 0: positive definite, and well conditioned, when the family
/// multipliers are positive) and an LU one of the (m+1) × (m+1) Schur complement, instead of
/// an LU one of the whole (d+1+m) × (d+1+m) matrix. `dz` holds the right-hand side and
/// receives the step; `false` (`dz` unspecified) when H is not safely positive definite or
/// the Schur complement is singular (the caller factorises the whole matrix).
fn range_space_step<const D: usize>(rows: &[Row<D>; MAXW], st: &State<D>, dz: &mut [f64; MAXM]) -> bool {
    let m = st.n;
    let nu = m + 1;
    let mut h = [[0.0; D]; D];
    let mut kap = [0.0; D];
    let mut big = 0.0f64;
    for k in 0..m {
        let rw = &rows[k];
        if rw.fam {
            let mu = st.mult[k];
            for i in 0..D {
                for j in 0..=i {
                    h[i][j] += mu * rw.hess(i, j);
                }
                kap[i] += mu * rw.k[i];
                // (The scale of the pivots below: Σ|ν| ∇²N's diagonal.)
                big = big.max(mu.abs() * rw.hess(i, i));
            }
        }
    }
    // H = L Lᵀ (lower triangle of h, in place; the reciprocals of L's diagonal in inv).
    let mut inv = [0.0; D];
    for j in 0..D {
        let mut d = h[j][j];
        for p in 0..j {
            d -= h[j][p] * h[j][p];
        }
        if !(d > 1e-10 * big) {
            return false;
        }
        let r = d.sqrt();
        h[j][j] = r;
        inv[j] = 1.0 / r;
        for i in j + 1..D {
            let mut s = h[i][j];
            for p in 0..j {
                s -= h[i][p] * h[j][p];
            }
            h[i][j] = s * inv[j];
        }
    }
    // v ← L⁻¹ v.
    let forward = |v: &mut [f64; D]| {
        for i in 0..D {
            let mut s = v[i];
            for p in 0..i {
                s -= h[i][p] * v[p];
            }
            v[i] = s * inv[i];
        }
    };
    // Columns of Z = L⁻¹ C, and zb = L⁻¹ b1: Cᵀ H⁻¹ C = Zᵀ Z, Cᵀ H⁻¹ b1 = Zᵀ zb.
    let mut z = [[0.0; D]; MAXW + 1];
    z[0] = kap.map(|v| -v);
    for k in 0..m {
        z[k + 1] = rows[k].g;
    }
    for col in z[..nu].iter_mut() {
        forward(col);
    }
    let mut zb = [0.0; D];
    zb.copy_from_slice(&dz[..D]);
    forward(&mut zb);
    // S = E − Zᵀ Z (symmetric), rhs b2 − Zᵀ zb.
    let mut s = [0.0; (MAX_DIM + 1) * (MAX_DIM + 1)];
    let mut u = [0.0; MAXM];
    for i in 0..nu {
        for j in 0..=i {
            let v = -dot(z[i], z[j]);
            s[i * nu + j] = v;
            s[j * nu + i] = v;
        }
        u[i] = dz[D + i] - dot(z[i], zb);
    }
    for k in 0..m {
        s[k + 1] += rows[k].gt;
        s[(k + 1) * nu] += rows[k].gt;
    }
    let mut piv: Piv = [0; MAXM];
    if !small::factor(&mut s[..nu * nu], nu, &mut piv) || !small::solve(&s[..nu * nu], nu, &piv, &mut u[..nu])
    {
        return false;
    }
    // dx = L⁻ᵀ (zb − Z u).
    let mut w = zb;
    for j in 0..nu {
        for i in 0..D {
            w[i] -= z[j][i] * u[j];
        }
    }
    for i in (0..D).rev() {
        let mut v = w[i];
        for p in i + 1..D {
            v -= h[p][i] * w[p];
        }
        w[i] = v * inv[i];
        if !w[i].is_finite() {
            return false;
        }
    }
    dz[..D].copy_from_slice(&w);
    dz[D..D + nu].copy_from_slice(&u[..nu]);
    true
}

/// The constraint residual and gradient of a member in (x, t) space without ∇²N: (g, gt, r,
/// weight) as in [`Row`].
#[inline]
fn vertex_row<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    m: Member,
    x: &[f64; D],
    t: f64,
) -> ([f64; D], f64, f64, f64) {
    match m {
        Member::Family(i) => {
            let f = &fams[i as usize];
            let l = f.lin(x);
            let (s, y) = f.quad(x);
            let (v, d1, _) = pow3(s, f.p);
            let c1 = f.w * d1 * 2.0 * f.alpha;
            let mut g = [0.0; D];
            for c in 0..D {
                g[c] = c1 * y[c] - t * f.k[c];
            }
            let w = if l > 0.0 { 1.0 / (l * (1.0 + t.abs())) } else { f64::INFINITY };
            (g, -l, f.w * v - t * l, w)
        }
        Member::Wall(j) => {
            let h = &hs[j as usize];
            (h.a, 0.0, h.violation(x), 1.0 / dot(h.a, h.a).sqrt())
        }
    }
}

/// Newton on a full working set (d+1 members: a vertex of the program, where the point and
/// the level are fixed by the constraints alone): root finding on the d+1 equations in
/// (x, t), a (d+1) × (d+1) solve per step; the multipliers at the end from the transposed
/// system (stationarity then holds by construction).
fn newton_vertex<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    st: &mut State<D>,
    tol: f64,
    stats: &mut PowQuadStats,
) -> bool {
    let n = D + 1;
    let mut jac = [0.0; MAXM * MAXM];
    let mut f = [0.0; MAXM];
    let mut w = [0.0; MAXM];
    let mut piv: Piv = [0; MAXM];
    // Rows of the system at st (jac row k = (g_k, gt_k)); the largest weighted residual.
    let eval =
        |st: &State<D>, jac: &mut [f64; MAXM * MAXM], f: &mut [f64; MAXM], w: &mut [f64; MAXM]| -> f64 {
            let mut worst = 0.0f64;
            for k in 0..n {
                let (g, gt, r, wk) = vertex_row(fams, hs, st.members[k], &st.x, st.t);
                if !(wk.is_finite()) {
                    return f64::INFINITY;
                }
                jac[k * n..k * n + D].copy_from_slice(&g);
                jac[k * n + D] = gt;
                f[k] = r;
                w[k] = wk;
                worst = worst.max((r * wk).abs());
            }
            if worst.is_finite() {
                worst
            } else {
                f64::INFINITY
            }
        };
    let mut res = eval(st, &mut jac, &mut f, &mut w);
    if !res.is_finite() {
        return false;
    }
    let mut converged = false;
    for iter in 0..MAX_NEWTON {
        if res <= tol {
            converged = true;
            break;
        }
        if iter >= VERTEX_PATIENCE && res > VERTEX_HOPELESS {
            // Far from converging where Newton converges quadratically: the d+1 level
            // surfaces most likely do not meet near here (one member should leave).
            break;
        }
        stats.newton += 1;
        let mut dz = [0.0; MAXM];
        for k in 0..n {
            dz[k] = -f[k];
        }
        if !small::factor(&mut jac[..n * n], n, &mut piv)
            || !small::solve(&jac[..n * n], n, &piv, &mut dz[..n])
        {
            break;
        }
        let base = *st;
        let (w0, res0) = (w, res);
        let mut step = 1.0;
        let mut moved = false;
        for _ in 0..halvings(res0) {
            for i in 0..D {
                st.x[i] = base.x[i] + step * dz[i];
            }
            st.t = base.t + step * dz[D];
            let r = eval(st, &mut jac, &mut f, &mut w);
            let m = (0..n).fold(0.0f64, |m, k| m.max((f[k] * w0[k]).abs()));
            if r <= tol || (r.is_finite() && m < res0 * (1.0 - 1e-4 * step)) {
                res = r;
                moved = true;
                break;
            }
            step *= 0.5;
        }
        if !moved {
            *st = base;
            res = eval(st, &mut jac, &mut f, &mut w);
            break;
        }
    }
    // Multipliers: Σ m_k (g_k, gt_k) = −(0, …, 0, 1), i.e. Jᵀ m = −e_t; where Newton
    // stalled too (their signs tell the caller which member pulls the wrong way).
    if !small::factor(&mut jac[..n * n], n, &mut piv) {
        return false;
    }
    let mut m = [0.0; MAXM];
    m[D] = -1.0;
    if !small::solve_transposed(&jac[..n * n], n, &piv, &mut m[..n]) {
        return false;
    }
    st.mult[..n].copy_from_slice(&m[..n]);
    converged || res <= NEWTON_STALL_TOL
}

/// For a full working set whose last member has just entered: the member (not that one) whose
/// multiplier is the most negative at the vertex of the linearisation at the current point
/// (the vertex's multipliers solve Σ m_k (g_k, gt_k) = −e_t), which should leave before
/// Newton; `None` when every one is nonnegative or the system is singular.
fn predicted_leaving<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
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
            Member::Family(i) => fams[i as usize].lin(&st.x),
            Member::Wall(j) => dot(hs[j as usize].a, hs[j as usize].a).sqrt(),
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
fn least_squares_multipliers<const D: usize>(fams: &[PowQuad<D>], hs: &[Halfspace<D>], st: &mut State<D>) {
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
fn at_start<const D: usize>(fams: &[PowQuad<D>], st: &State<D>, x0: &[f64; D]) -> Option<State<D>> {
    let mut s = *st;
    s.x = *x0;
    s.t = f64::NEG_INFINITY;
    let mut n_fam = 0;
    for k in 0..s.n {
        if let Member::Family(i) = s.members[k] {
            let f = &fams[i as usize];
            if !(f.lin(x0) > 0.0) {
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
            Member::Family(i) => 1.0 / (n_fam as f64 * fams[i as usize].lin(x0)),
            Member::Wall(_) => 0.0,
        };
    }
    Some(s)
}

/// Removes member `k` from the working set.
fn remove<const D: usize>(st: &mut State<D>, k: usize) {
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
fn leaving<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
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
fn scaled_mult<const D: usize>(fams: &[PowQuad<D>], hs: &[Halfspace<D>], st: &State<D>, k: usize) -> f64 {
    match st.members[k] {
        Member::Family(i) => st.mult[k] * fams[i as usize].lin(&st.x),
        Member::Wall(j) => {
            let h = &hs[j as usize];
            st.mult[k] * dot(h.a, h.a).sqrt()
        }
    }
}

/// Whether member `m` is violated at (x, t) beyond `vtol` (relative for a family, a distance
/// for a halfspace).
fn violated<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    m: Member,
    st: &State<D>,
    vtol: f64,
) -> bool {
    match m {
        Member::Family(i) => fams[i as usize].exceeds(&st.x, st.t + vtol * (1.0 + st.t.abs())),
        Member::Wall(j) => {
            let h = &hs[j as usize];
            h.violation(&st.x) > vtol * dot(h.a, h.a).sqrt()
        }
    }
}

/// Whether `st` (Newton converged on its working set) is the optimum of the members of `pool`:
/// nonnegative multipliers and every member of the pool held.
fn settles<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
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
fn shed<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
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
fn settle<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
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
enum EntryStart<const D: usize> {
    /// b's minimiser (and its level) holds W: the optimum of W + {b}, b alone.
    Alone([f64; D], f64),
    /// About where the level of W and q_b cross on the segment from x_W to b's minimiser,
    /// and the level there.
    Cross([f64; D], f64),
    /// Neither (a domain left on the segment): Newton from x_W.
    None,
}

/// Largest working set whose entering family starts Newton from [`entry_start`].
const CROSS_MEMBERS: usize = 1;
/// Evaluations of the crossing search of [`entry_start`].
const CROSS_EVALS: usize = 8;

/// The start of Newton when family b enters the working set `st` (its optimum; families
/// only, fewer than d+1 of them), where Newton from st's point would take several more
/// iterations: b's minimiser xb if every member holds there, else the point of the segment
/// [x_W, xb] where max_W q = q_b (regula falsi with the Illinois modification, to about 1e-3
/// relative: only a start), which bounds the level of W + {b} from above and is near its
/// optimum for these nearly round families.
fn entry_start<const D: usize>(fams: &[PowQuad<D>], st: &State<D>, b: &PowQuad<D>) -> EntryStart<D> {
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
    let xb = b.min_point();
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
fn most_violated<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    st: &State<D>,
    vtol: f64,
) -> Option<Member> {
    let inw = |m: Member| st.members[..st.n].contains(&m);
    let tol = st.t + vtol * (1.0 + st.t.abs());
    let mut best: Option<(f64, u32)> = None;
    let mut outside: Option<(f64, u32)> = None;
    for (i, f) in fams.iter().enumerate() {
        let l = f.lin(&st.x);
        if !(l > 0.0) {
            let d = -l / dot(f.k, f.k).sqrt();
            if outside.is_none_or(|(b, _)| d > b) && !inw(Member::Family(i as u32)) {
                outside = Some((d, i as u32));
            }
            continue;
        }
        if outside.is_some() {
            continue;
        }
        let n = f.num(&st.x);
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
    for (j, h) in hs.iter().enumerate() {
        let v = h.violation(&st.x);
        if v > 0.0 {
            let d = v / dot(h.a, h.a).sqrt();
            if d > vtol && wall.is_none_or(|(b, _)| d > b) && !inw(Member::Wall(j as u32)) {
                wall = Some((d, j as u32));
            }
        }
    }
    wall.map(|(_, j)| Member::Wall(j))
}

/// Solves `min t s.t. q_i(x) ≤ t, a_j·x ≤ b_j` for [`PowQuad`] families (see the module docs),
/// writing the optimum and its certificate into `out`; `false` (and `out` unspecified) when it
/// declines. `x0` must be strictly inside the halfspaces; `hint`, a guessed working set (the
/// support of an earlier solve of the same star), is tried first and ignored when it does not
/// settle.
pub fn solve_powquad_into<const D: usize>(
    ws: &mut PowQuadWorkspace,
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    x0: [f64; D],
    hint: &[Member],
    out: &mut Solution<D>,
) -> bool {
    ws.stats = PowQuadStats::default();
    let r = drive(fams, hs, x0, hint, &mut ws.stats, out);
    match r {
        Ok(()) => true,
        Err(r) => {
            ws.stats.declined = r;
            false
        }
    }
}

fn start_hinted<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    x0: [f64; D],
    hint: &[Member],
    stats: &mut PowQuadStats,
) -> Option<State<D>> {
    if hint.is_empty() || hint.len() > D + 1 {
        return None;
    }
    let mut st = State { x: x0, t: 0.0, n: 0, members: [Member::Wall(0); MAXW], mult: [0.0; MAXW] };
    for (k, &m) in hint.iter().enumerate() {
        let ok = match m {
            Member::Family(i) => (i as usize) < fams.len(),
            Member::Wall(j) => (j as usize) < hs.len(),
        };
        if !ok || hint[..k].contains(&m) {
            return None;
        }
        st.members[k] = m;
    }
    st.n = hint.len();
    let mut st = at_start(fams, &st, &x0)?;
    // The hint's members need not all be active any more: shed those that are not.
    if !shed(fams, hs, &mut st, LOOSE_TOL, stats) {
        return None;
    }
    Some(st)
}

fn drive<const D: usize>(
    fams: &[PowQuad<D>],
    hs: &[Halfspace<D>],
    x0: [f64; D],
    hint: &[Member],
    stats: &mut PowQuadStats,
    out: &mut Solution<D>,
) -> Result<(), u8> {
    if fams.is_empty()
        || D > MAX_DIM
        || !fams.iter().all(|f| f.is_valid())
        || !x0.iter().all(|c| c.is_finite())
    {
        return Err(decline::INPUT);
    }
    let mut st = match start_hinted(fams, hs, x0, hint, stats) {
        Some(st) => st,
        None => {
            // The worst family at x0 alone, at its minimiser.
            let mut worst = (f64::NEG_INFINITY, 0usize);
            for (i, f) in fams.iter().enumerate() {
                let q = f.value(&x0);
                if q > worst.0 {
                    worst = (q, i);
                }
            }
            let f = &fams[worst.1];
            let x = f.min_point();
            let l = f.lin(&x);
            if !(l > 0.0) {
                return Err(decline::INPUT);
            }
            let mut st =
                State { x, t: f.value(&x), n: 1, members: [Member::Wall(0); MAXW], mult: [0.0; MAXW] };
            st.members[0] = Member::Family(worst.1 as u32);
            st.mult[0] = 1.0 / l;
            st
        }
    };
    let max_changes = fams.len() + hs.len() + EXTRA_CHANGES;
    let mut changes = 0;
    // Loose pivots first (Newton to LOOSE_TOL, violations beyond LOOSE_VIOLATION), then the
    // working set polished to NEWTON_TOL and pivoting resumed at the strict tolerances.
    let mut strict = false;
    loop {
        let vtol = if strict { VIOLATION_TOL } else { LOOSE_VIOLATION };
        let Some(e) = most_violated(fams, hs, &st, vtol) else {
            if strict {
                break;
            }
            strict = true;
            // (A member whose multiplier turns negative at the strict tolerance leaves; the
            // strict scan then checks it holds.)
            if !shed(fams, hs, &mut st, NEWTON_TOL, stats) {
                return Err(decline::POLISH);
            }
            continue;
        };
        changes += 1;
        if changes > max_changes {
            return Err(decline::CHANGES);
        }
        stats.pivots += 1;
        // The pool W + {e}; the first guess of its optimum's working set drops the member
        // the ratio test names when W is full, the halfspaces parallel to an entering
        // family's denominator (its own cell's kernel wall: inactive once the family is, as
        // the family grows without bound towards it), and the member the vertex of the
        // linearisation gives a negative multiplier.
        let mut pool = st;
        pool.members[pool.n] = e;
        pool.mult[pool.n] = 0.0;
        pool.n += 1;
        let mut guess = st;
        if let (true, Member::Family(j)) = (st.n <= CROSS_MEMBERS.min(D), e) {
            match entry_start(fams, &st, &fams[j as usize]) {
                EntryStart::Alone(x, t) => {
                    // The entering family's minimiser holds the others: the pool's optimum.
                    st.x = x;
                    st.t = t;
                    st.n = 1;
                    st.members[0] = e;
                    st.mult[0] = 1.0 / fams[j as usize].lin(&x);
                    continue;
                }
                EntryStart::Cross(x, t) => {
                    guess.x = x;
                    guess.t = t;
                }
                EntryStart::None => {}
            }
        }
        if guess.n == D + 1 {
            let k = leaving(fams, hs, &guess, e).ok_or(decline::RATIO)?;
            remove(&mut guess, k);
        }
        if let Member::Family(i) = e {
            let k = fams[i as usize].k;
            let kk = dot(k, k);
            let mut j = 0;
            while j < guess.n {
                let par = match guess.members[j] {
                    Member::Wall(w) => {
                        let a = hs[w as usize].a;
                        let ak = dot(a, k);
                        ak < 0.0 && ak * ak >= (1.0 - 1e-12) * dot(a, a) * kk
                    }
                    Member::Family(_) => false,
                };
                if par {
                    remove(&mut guess, j);
                } else {
                    j += 1;
                }
            }
        }
        guess.members[guess.n] = e;
        guess.mult[guess.n] = 0.0;
        guess.n += 1;
        if let Some(k) = predicted_leaving(fams, hs, &guess) {
            remove(&mut guess, k);
        }
        let (tol, vtol) = if strict { (NEWTON_TOL, VIOLATION_TOL) } else { (LOOSE_TOL, LOOSE_VIOLATION) };
        st = settle(fams, hs, &x0, &pool, guess, tol, vtol, stats)?;
    }
    // The certificate: t the level at x, multipliers in q units.
    let mut t = f64::NEG_INFINITY;
    for f in fams {
        t = t.max(f.value(&st.x));
    }
    if !t.is_finite() {
        return Err(decline::NEWTON);
    }
    let mut fam: [(usize, f64); MAXW] = [(0, 0.0); MAXW];
    let mut wal: [(usize, f64); MAXW] = [(0, 0.0); MAXW];
    let (mut nf, mut nw) = (0, 0);
    for k in 0..st.n {
        match st.members[k] {
            Member::Family(i) => {
                fam[nf] = (i as usize, (st.mult[k] * fams[i as usize].lin(&st.x)).max(0.0));
                nf += 1;
            }
            Member::Wall(j) => {
                wal[nw] = (j as usize, st.mult[k].max(0.0));
                nw += 1;
            }
        }
    }
    out.x = st.x;
    out.t = t;
    out.pivots = stats.pivots;
    out.basis_calls = stats.pivots + 1;
    out.basis.clear();
    out.lambda.clear();
    out.active_halfspaces.clear();
    out.mu.clear();
    fam[..nf].sort_by_key(|e| e.0);
    wal[..nw].sort_by_key(|e| e.0);
    for &(i, l) in &fam[..nf] {
        out.basis.push(i);
        out.lambda.push(l);
    }
    for &(j, m) in &wal[..nw] {
        out.active_halfspaces.push(j);
        out.mu.push(m);
    }
    out.status = Status::Optimal;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::SplitMix64;
    use crate::qcp::{self, verify, CERTIFICATE_TOL};

    /// A random star of volume-length families about the origin: fixed facets of a perturbed
    /// icosahedron's faces, as the criteria build them (here with generic weights).
    fn random_program(rng: &mut SplitMix64, n: usize) -> (Vec<PowQuad<3>>, Vec<Halfspace<3>>) {
        let mut fams = Vec::new();
        let mut hs = Vec::new();
        while fams.len() < n {
            // a random facet whose plane passes at a positive distance below the origin
            let c = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let nc = dot(c, c).sqrt();
            if nc < 0.2 {
                continue;
            }
            let u = c.map(|v| v / nc);
            let d = rng.uniform(0.3, 1.0);
            // k·x + k0 > 0 on the origin's side: k = −u, k0 = d
            let k = u.map(|v| -v * rng.uniform(0.5, 2.0));
            let kn = dot(k, k).sqrt();
            let k0 = d * kn;
            let m = [u[0] * d, u[1] * d, u[2] * d];
            fams.push(PowQuad {
                w: rng.uniform(0.1, 1.0),
                alpha: 3.0,
                m,
                beta: rng.uniform(0.5, 3.0),
                p: 1.5,
                k,
                k0,
            });
            // kernel: k·x + k0 ≥ margin |k|  ⇔  −k·x ≤ k0 − margin |k|
            hs.push(Halfspace { a: k.map(|v| -v), b: k0 - 1e-3 * kn });
        }
        (fams, hs)
    }

    #[test]
    fn a_restriction_to_an_affine_subspace_is_the_family_on_it() {
        let mut rng = SplitMix64(5);
        for _ in 0..100 {
            let (fams, _) = random_program(&mut rng, 1);
            let f = &fams[0];
            // an orthonormal pair and a point
            let a = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let a = a.map(|v| v / dot(a, a).sqrt());
            let b0 = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let ab = dot(a, b0);
            let b = [b0[0] - ab * a[0], b0[1] - ab * a[1], b0[2] - ab * a[2]];
            let b = b.map(|v| v / dot(b, b).sqrt());
            let p0 = [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
            let r = f.on_affine(&p0, &[a, b]);
            for _ in 0..10 {
                let s = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)];
                let x = [0, 1, 2].map(|i| p0[i] + s[0] * a[i] + s[1] * b[i]);
                let (u, v) = (f.value(&x), r.value(&s));
                assert!(u == v || (u - v).abs() <= 1e-12 * (1.0 + u.abs()), "{u} against {v}");
            }
        }
    }

    #[test]
    fn the_closed_form_minimiser_is_stationary() {
        let mut rng = SplitMix64(7);
        for _ in 0..200 {
            let (fams, _) = random_program(&mut rng, 1);
            let f = &fams[0];
            let x = f.min_point();
            assert!(f.lin(&x) > 0.0);
            let (q, g) = f.value_grad(&x);
            let gn = dot(g, g).sqrt();
            assert!(gn <= 1e-9 * (1.0 + q), "gradient {gn} at the minimiser");
            // and no sampled point nearby is lower
            for _ in 0..20 {
                let y = [
                    x[0] + rng.uniform(-0.05, 0.05),
                    x[1] + rng.uniform(-0.05, 0.05),
                    x[2] + rng.uniform(-0.05, 0.05),
                ];
                assert!(f.value(&y) >= q - 1e-12);
            }
        }
    }

    #[test]
    fn accepted_solves_are_certified_and_match_the_general_driver() {
        let mut rng = SplitMix64(11);
        let mut ws = PowQuadWorkspace::default();
        let (mut accepted, mut total, mut hinted_at_once) = (0, 0, 0);
        let mut reasons = [0usize; 8];
        for trial in 0..300 {
            let (fams, hs) = random_program(&mut rng, 6 + trial % 30);
            let x0 = [0.0; 3];
            let mut out = Solution::empty(x0);
            total += 1;
            let general = qcp::solve(&fams, &hs, x0, &Default::default());
            let ok = solve_powquad_into(&mut ws, &fams, &hs, x0, &[], &mut out);
            reasons[ws.stats.declined as usize] += 1;
            if ok {
                accepted += 1;
                verify(&fams, &hs, &out, CERTIFICATE_TOL).unwrap();
                assert_eq!(general.status, Status::Optimal);
                assert!(
                    (out.t - general.t).abs() <= 1e-9 * (1.0 + general.t.abs()),
                    "{} vs {}",
                    out.t,
                    general.t
                );
                // the hint of the solve's own support settles at once
                let mut hint = Vec::new();
                hint.extend(out.basis.iter().map(|&i| Member::Family(i as u32)));
                hint.extend(out.active_halfspaces.iter().map(|&j| Member::Wall(j as u32)));
                let mut again = Solution::empty(x0);
                assert!(solve_powquad_into(&mut ws, &fams, &hs, x0, &hint, &mut again));
                hinted_at_once += (ws.stats.pivots == 0) as usize;
                assert!((again.t - out.t).abs() <= 1e-10 * (1.0 + out.t.abs()));
            }
        }
        eprintln!("accepted {accepted} of {total}, {hinted_at_once} settled by their hint at once; by reason {reasons:?}");
        assert!(accepted * 100 >= total * 95, "accepted {accepted} of {total}");
        assert!(
            hinted_at_once * 100 >= accepted * 95,
            "{hinted_at_once} of {accepted} settled by their hint"
        );
    }
}
