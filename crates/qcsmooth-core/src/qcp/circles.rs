//! A dedicated LP-type solver for planar programs whose sublevel sets are disks and halfplanes.
//!
//! Most planar triangle criteria of the paper's section 3 have level functions
//! q(x) = N(x) / D(x) with N = s |x|² + p · x + c (s ≥ 0) and D = g · x + e affine and positive
//! on the family's domain: the angle at the moving vertex (Fig. 2e, a disk through the fixed
//! edge), the angles at fixed vertices (Fig. 2c, d, halfplanes through a vertex), areas and the
//! altitude from the moving vertex (Fig. 2a, b, halfplanes parallel to the fixed edge), the
//! aspect ratio (Fig. 2f, disks tangent to the fixed edge) and Bank and Smith's ratio (disks
//! centred on the bisector); and the squares of the edge lengths from the moving vertex
//! (disks about the link vertices, with D = 1: a program of `max-edge` alone is solved on the
//! squares, whose maximum is the square of the maximum). For such a *circle family*, {q ≤ t} =
//! {N − t D ≤ 0} is, at every level t, a disk (s > 0) or a halfplane (s = 0) whose centre,
//! radius or offset are explicit functions of t. This module exploits that to make a basis
//! computation a handful of closed forms and one-dimensional root finds instead of a general
//! Newton/KKT solve.
//!
//! # The program
//!
//! Minimise t subject to q_i(x) ≤ t for the families, a_j · x ≤ b_j for the halfspaces (the
//! kernel of the star), and |x_k − x0_k| ≤ R (a box that contains the kernel; it keeps the
//! subproblems of a few constraints bounded and is never active at the answer). Each family
//! names a *guard*: a halfspace inside its domain (the kernel halfplane of its triangle, on
//! which D > 0). A family is always considered together with its guard, so that every
//! subproblem stays inside the domains of its families and has an attained optimum.
//!
//! # Driver
//!
//! Farthest-first pivoting like [`super::solve`], halfspaces first: at the basis optimum
//! (x_B, t_B) the most violated halfspace or box face, if any, else the most violated family,
//! joins the basis; the new basis is the support T (at most three constraints, at least one
//! family) of the optimum of B ∪ {j} with its guards and the box. It is found by enumerating the
//! supports that contain the violator j, smallest first, each solved for its *all-active point*:
//!
//! | support | all-active point |
//! |---|---|
//! | one disk | centre of the disk at the level where its radius vanishes (a quadratic in t) |
//! | disk + line | the tangency of the disk with the line (a quadratic in t) |
//! | family + two lines | their corner; t = q there |
//! | disk + disk, disk + halfplane | external tangency: a sign change of the gap in t |
//! | two families + line | the roots of a cubic along the line |
//! | three families | damped Newton on q_i(x) − t = 0 (each step a 2 × 2 solve once t is eliminated) |
//!
//! A support is accepted when its point lies in the domains of its families, its KKT
//! multipliers are nonnegative (0 in the convex hull of the active family gradients plus the
//! cone of the active normals) and every other constraint of the subproblem holds. For these
//! pseudo-convex families that makes it the subproblem's optimum (the certificate argument of
//! [`super::certificate`]). When no support of the first kind qualifies, the violator with one
//! previous family and a guard of either (the usual new support when the optimum reaches the
//! kernel's margin) comes next, and then all supports over the subproblem's constraints,
//! guards and box faces (those containing the violator first). Anything else (a failed root
//! find, too many pivots) makes [`solve_circles`] return `false`, and the caller uses the
//! general solver; a `true` result is an optimal certificate in the sense of
//! [`super::verify`].
//!
//! # Ties
//!
//! The two angles at one link vertex (one in each triangle sharing it) sum to a constant, so
//! when both are active the optimum is a whole segment of their bisector, and the driver would
//! stop at whichever end its pivots reach — a choice that depends on the start and that, sweep
//! after sweep, can hold Gauss–Seidel smoothing at a poorer configuration. The answer is then
//! moved along the segment to the optimal point nearest to the centre the caller names (for a
//! star, the centroid of its link), or to the start x0 when there is no centre strictly inside
//! the halfspaces, with the pair as its support (unless the support's third member rises along
//! the way: it then ends the segment at the answer). Among equally good placements that is
//! the most central, which leaves the neighbours the most room (the point nearest x0, the least
//! move, held plain sweeps at poorer fixed points: see [`crate::smooth::optimal`]). Inside the
//! driver, such a pair has no isolated all-active point for Newton to find: `Ctx::tie`
//! detects it (both pivot about the same point; their level lines coincide at one level) and
//! the supports containing it are solved on the tie line instead (the pair alone: the point
//! nearest the previous optimum; with a line: the crossing; with a third family: a quadratic
//! along the line). Families may name the point they pivot about ([`CircleFamily::pivot`], the
//! star builders' fixed vertex): pairs naming different points are never tested.
//!
//! # Start
//!
//! Any support whose all-active point is a KKT point of its own constraints (with their guards
//! and the box) is the optimum of its own subproblem, so it is a valid starting basis; the
//! closer its level to the answer, the fewer pivots follow. Cold ([`solve_circles`]): when
//! the caller asks for predictions ([`Start::predict`]), first the support that the program
//! linearised at the start point predicts from the first of the triples below (the same
//! prediction as a warm start's, from the planes of the families within `COLD_BAND` of that
//! triple's level and with no radius, then the pair within it); then the
//! triples among the five worst families at the start point whose gradients there surround
//! the origin, then pairs of the three worst, then the worst disk family among the five alone
//! (its subproblem with its guard is bounded; a halfplane family alone is bounded only by the
//! box, and walking back from a box corner costs more pivots), or the worst family if none is
//! a disk. The start point is x0, or a centre the caller names when it lies strictly inside
//! the halfspaces: for a star, the centroid of its link (the Laplacian position), where the
//! worst families are far more often the optimum's support than at a badly placed vertex
//! (random 6-triangle min-angle stars: 0.68 pivots and 3.00 support computations per solve
//! against 1.68 and 5.25 from x0, without the prediction; with it, on the stars of
//! `tests/qcp_circles.rs`, 0.61 pivots and 2.29 support computations per solve instead of
//! 0.89 and 3.04, and fewer of both for every circle criterion). Warm
//! ([`solve_circles_from`]): the support of a previous solve of the same program shape — a
//! sweep driver keeps each vertex's support and hands it back at the vertex's next visit; when
//! it is still valid (the usual case once a mesh settles) the solve is one support computation
//! from x0 and one scan of the constraints. Between two visits the neighbours have moved,
//! though, and the old support is often no longer the optimum's: a hint of two or three
//! families is first brought up to date by a prediction (`Ctx::predict`; when the caller asks
//! for it, [`Start::predict`]). The families near the hint's level at x0 are linearised there,
//! and the linear program of the largest of these planes (d, t ↦ max_i q_i(x0) + ∇q_i(x0) · d)
//! is solved by a few exact pivots from the hint's vertex (a dual simplex; a hint whose
//! gradients no longer surround the origin at x0 and that admits no pivot is first made dual
//! feasible, and a pair is first completed to a dual feasible triple by a third plane).
//! Its basis is tried first (Newton starting at its vertex). When x0 is where the hint's
//! solve put the vertex, the linearisation is accurate to the square of the neighbours'
//! moves. When the predicted triple fails all the same, the new optimum is often a pair of it
//! (a linear program cannot model a pair's optimum, which needs the families' curvature): the
//! pair left by dropping the member whose multiplier for the gradients at the predicted
//! vertex is negative (`Ctx::pair_within`) is tried next. The hint itself is tried only when
//! no prediction is made: after a failed prediction and its pair, a cold start (with its own
//! prediction, from the centre) costs fewer instructions than the hint and the pivots that
//! usually follow it. On the sweep benchmark (10^4 vertices, sweep 7 of 12) the
//! prediction more than halves the pivots per solve (0.98 to 0.43), the support computations
//! go from 2.68 to 1.98 per solve and the cold restarts from 12% to 7% of the solves; the
//! pair takes the pivots to 0.37 (1,009 of the 1,041 failed predictions have a member with a
//! negative multiplier, and 602 of those pairs are a valid start), and predictions from pairs
//! (11% of the solves; 538 made, 403 of them a valid start) to 0.27. The prediction is made
//! from a triple only when x0 is near the hint's linearised vertex (`PREDICT_RADIUS`), unless
//! the caller says that x0 is where the hint's solve put the point ([`Start::at_hint`]); with
//! the predicted vertex no longer held to that radius, 0.23 pivots and 1.65 support
//! computations per solve; with the cold starts' prediction and no hint after a failed
//! prediction, 0.17 and 1.54, 6.3% of the solves then starting cold. Any support it proposes
//! is checked as every starting support is.

use super::certificate::{Solution, Status};
use super::{Halfspace, VIOLATION_TOL};

/// A circle family: q(x) = (s |x|² + p · x + c) / (g · x + e), s ≥ 0, with a guard halfspace on
/// which g · x + e > 0 (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircleFamily {
    /// Quadratic coefficient of the numerator (≥ 0).
    pub s: f64,
    /// Linear part of the numerator.
    pub p: [f64; 2],
    /// Constant of the numerator.
    pub c: f64,
    /// Gradient of the denominator.
    pub g: [f64; 2],
    /// Constant of the denominator.
    pub e: f64,
    /// Index of the guard halfspace (a halfspace of the program inside this family's domain).
    pub guard: u32,
    /// Tie key of a halfplane family (s = 0) that pivots about a point, where its numerator
    /// and denominator both vanish (the fixed vertex, for the angle there): a nonzero key
    /// names that point, so two halfplane families with different nonzero keys pivot about
    /// different points and never tie (the solver then skips its numerical tie test). 0: not
    /// named (always tested).
    pub pivot: u32,
}

impl CircleFamily {
    /// The numerator N(x).
    #[inline]
    pub fn num(&self, x: &[f64; 2]) -> f64 {
        self.s * (x[0] * x[0] + x[1] * x[1]) + self.p[0] * x[0] + self.p[1] * x[1] + self.c
    }
    /// The denominator D(x).
    #[inline]
    pub fn den(&self, x: &[f64; 2]) -> f64 {
        self.g[0] * x[0] + self.g[1] * x[1] + self.e
    }
    /// q(x); +inf where D(x) ≤ 0 (outside the domain) or NaN.
    #[inline]
    pub fn value(&self, x: &[f64; 2]) -> f64 {
        let d = self.den(x);
        if d > 0.0 {
            self.num(x) / d
        } else {
            f64::INFINITY
        }
    }
    /// q(x) as [`CircleFamily::value`] computes it, or `None` when q(x) is certainly at most
    /// `low` (x in the domain and N(x) ≤ low D(x)): the scans pass such families without a
    /// division.
    #[inline]
    fn value_above(&self, x: &[f64; 2], low: f64) -> Option<f64> {
        let (n, d) = (self.num(x), self.den(x));
        if d > 0.0 && n <= low * d {
            None
        } else {
            // (A NaN numerator gives NaN, as `value`.)
            Some(if d > 0.0 { n / d } else { f64::INFINITY })
        }
    }
    /// Gradient of q at x (x in the domain).
    #[inline]
    pub fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        // (Outside the domain too, unlike `value_grad`.)
        let inv = 1.0 / self.den(x);
        self.grad_from(x, self.num(x) * inv, inv)
    }
    /// q(x) and its gradient from one division; `None` outside the domain (D(x) ≤ 0, or NaN).
    #[inline]
    fn value_grad(&self, x: &[f64; 2]) -> Option<(f64, [f64; 2])> {
        let d = self.den(x);
        if !(d > 0.0) {
            return None;
        }
        let inv = 1.0 / d;
        let q = self.num(x) * inv;
        Some((q, self.grad_from(x, q, inv)))
    }
    /// [`CircleFamily::value_grad`] at the origin, where N = c and D = e (the same values,
    /// without the products by zero).
    #[inline]
    fn value_grad_at_origin(&self) -> Option<(f64, [f64; 2])> {
        let d = self.e;
        if !(d > 0.0) {
            return None;
        }
        let inv = 1.0 / d;
        let q = self.c * inv;
        Some((q, [(self.p[0] - q * self.g[0]) * inv, (self.p[1] - q * self.g[1]) * inv]))
    }
    /// The gradient (∇N − q ∇D) / D at x from q = q(x) and 1 / D(x).
    #[inline]
    fn grad_from(&self, x: &[f64; 2], q: f64, inv_den: f64) -> [f64; 2] {
        [
            (2.0 * self.s * x[0] + self.p[0] - q * self.g[0]) * inv_den,
            (2.0 * self.s * x[1] + self.p[1] - q * self.g[1]) * inv_den,
        ]
    }
}

/// A circle family is a family of the general solvers too (its value and gradient as above),
/// so that [`super::verify`] checks the circle solver's certificates on the families it was
/// given.
impl super::Family<2> for CircleFamily {
    #[inline]
    fn value(&self, x: &[f64; 2]) -> f64 {
        CircleFamily::value(self, x)
    }
    #[inline]
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        CircleFamily::grad(self, x)
    }
    #[inline]
    fn exceeds(&self, x: &[f64; 2], level: f64) -> bool {
        let d = self.den(x);
        !(d > 0.0 && self.num(x) <= level * d)
    }
    #[inline]
    fn value_grad(&self, x: &[f64; 2]) -> (f64, [f64; 2]) {
        // One division inside the domain.
        match CircleFamily::value_grad(self, x) {
            Some(vg) => vg,
            None => (CircleFamily::value(self, x), CircleFamily::grad(self, x)),
        }
    }
}

/// Reusable storage of [`solve_circles`] (no heap allocation once warm).
#[derive(Clone, Debug, Default)]
pub struct CircleWorkspace {
    /// Unit normals and offsets of the halfspaces, then the four box faces.
    lines: Vec<([f64; 2], f64)>,
    /// The support to warm-start the next solve of the same program shape from (see
    /// [`CircleWorkspace::warm_support`]).
    warm: [usize; 3],
    warm_n: usize,
    /// A cold start's values at its start point: (q, 1 / D) of each family (NaN for 1 / D
    /// outside the family's domain), which its prediction reuses.
    at_start: Vec<(f64, f64)>,
}

impl CircleWorkspace {
    /// An empty workspace.
    pub fn new() -> Self {
        CircleWorkspace::default()
    }

    /// After a successful solve: the support to pass as the hint of the next solve of a
    /// program of the same shape (ids as in [`solve_circles_from`]). It is the certificate's
    /// support, except when the optimum was a segment and the answer slid along it (see the
    /// module docs): then the support at the end of the segment, which the next solve can
    /// compute directly.
    pub fn warm_support(&self) -> &[usize] {
        &self.warm[..self.warm_n]
    }
}

/// A centre given to [`solve_circles_from`] is used when it is this far inside every halfspace.
const CENTRE_CLEARANCE: f64 = 1e-9;
/// The bounding box's faces: the last lines of a solve, after the halfspaces.
const BOX_FACES: usize = 4;
/// The starting basis is sought among the families this high in the ranking at x0.
const START_RANK: usize = 5;
/// Most pivots before giving up (the general solver takes over).
const MAX_PIVOTS: usize = 64;
/// Multipliers above −KKT_SIGN_TOL count as nonnegative (relative to the largest one).
const KKT_SIGN_TOL: f64 = 1e-10;
/// Largest accepted stationarity residual of a support (relative to its terms).
const KKT_RESIDUAL_TOL: f64 = 1e-10;
/// A support member counts as active at its point when its residual (q − t relative to
/// 1 + |t|, or the distance to a line) is below this.
const ACTIVE_TOL: f64 = 1e-11;
/// Newton on the all-active equations has converged at this scaled residual.
const NEWTON_TOL: f64 = 1e-14;
/// Below this scaled residual, the last Newton step is taken without evaluating its point
/// (the next residual is of the order of its square).
const NEWTON_BLIND: f64 = 1e-8;
/// Iteration cap of the damped Newton on three all-active equations, and of its step halvings
/// (a start far from a solution fails fast; the driver then tries other supports).
const NEWTON_ITERS: usize = 20;
const NEWTON_HALVINGS: usize = 8;
/// Two regions touch when their gap (in the program's local units, of order 1) is below this:
/// a few roundings of their centres and radii. Newton on the gap reaches it in two or three
/// steps; iterating on would only bisect rounding noise.
const GAP_TOL: f64 = 1e-15;
/// The optimality scan divides out the value of a family only when it is above
/// t − SCAN_BELOW (1 + |t|) at the basis point (far more than the activity tolerance of
/// the support, which therefore always is).
const SCAN_BELOW: f64 = 1e-6;
/// Once Newton on three families is this close (scaled residual), multipliers below
/// −EARLY_SIGN (relative to the largest) at the current point end it: not a support. (The
/// multipliers still change by about the residual before the all-active point; a member
/// with a clearly negative one is almost never in the support. On the sweep benchmark,
/// 10^4 vertices and 12 sweeps, 0.05 cost 0.9% more instructions than 0.001, with the same
/// minimum angle there; 0, which ends on rounding-level negatives, 14% more.)
const NEWTON_EARLY: f64 = 1e-3;
const EARLY_SIGN: f64 = 0.001;
/// Programs of at most this many families are scanned in two passes (see
/// [`Ctx::for_each_above`]).
const SCAN_CHUNK: usize = 64;
/// A slide along a tie is blocked by the support's third member when the member's slope along
/// it is above this, relative to the size of its gradient (see [`Ctx::slide`]).
const SLIDE_BLOCKED: f64 = 1e-9;
/// Iteration cap of the root-finding loops.
const MAX_ITERS: usize = 60;
/// A pivot's triple whose linearised multipliers (the smallest over the largest) are below this
/// is tried after its pairs (see [`basis_of`]).
const LATE_SCORE: f64 = -0.05;
/// The prediction linearises the families above q − PREDICT_BAND (1 + |q|) at x0, q the
/// lowest of the hint's values there.
const PREDICT_BAND: f64 = 0.003;
/// At most this many (the hint's three included); with more, no prediction is made. (12 left
/// 3.5% of the solves at sweep 7 of the sweep benchmark without a prediction; 16 saves 0.8%
/// of a run's instructions over 12, 24 only 0.6%.)
const PREDICT_PLANES: usize = 16;
/// Most pivots of the linearised program in a prediction.
const PREDICT_PIVOTS: usize = 6;
/// A cold start's prediction linearises the families above q − COLD_BAND (1 + |q|) at its
/// start point, q the lowest value there of the triple it starts from. (Median / mean
/// instructions of a `place_vertex` call on 400 random 6-triangle `min-angle` stars of the
/// per-vertex benchmark, 14,057 / 14,848 without the prediction: 0.1: 12,594 / 14,486, one
/// star then falling back to the general solver; 0.2: 12,653 / 13,973; 0.35: 13,200 /
/// 14,426; 0.5 and more list more planes than [`PREDICT_PLANES`] and often predict nothing.
/// On the sweep benchmark, where few solves start cold, 0.2 saves 1.3% of the instructions.)
const COLD_BAND: f64 = 0.2;
/// A prediction from a triple is made only when the hint's linearised vertex lies within this
/// distance of x0 (in either coordinate, in the program's local units), unless the caller
/// says that x0 is where the hint's solve put the point ([`Start::at_hint`], as the sweeps do
/// for a vertex that moved to its last optimum). Without that word, a far hint vertex means
/// x0 is not near the hint's all-active point, and the hint itself is the better start when
/// it is still the optimum's support (as `tests/qcp_circles.rs` `warm_start_from_support`
/// checks, with hints from solves that left the vertex where it was: with no limit, 381 of
/// its 499 solves take no pivot instead of 452). With it, the sweeps' predictions are more
/// often right than their hints even far from x0: -1.5% instructions on the sweep benchmark
/// (10^4 and 10^5 vertices, 12 sweeps). The predicted vertex is never limited: limiting it
/// (and a pair's completion) to the same radius cost 3.0% more.
const PREDICT_RADIUS: f64 = 0.15;

/// A disk family's level sets in closed form: at level t, centre c(t) = t G − P and radius²
/// r²(t) = |c(t)|² − (C − t E), with G = g / 2s, P = p / 2s, C = c / s and E = e / s
/// (computed once per tangency search).
struct Disk {
    g2: [f64; 2],
    p2: [f64; 2],
    cs: f64,
    es: f64,
}

impl Disk {
    fn of(f: &CircleFamily) -> Disk {
        let inv2s = 0.5 / f.s;
        Disk {
            g2: [f.g[0] * inv2s, f.g[1] * inv2s],
            p2: [f.p[0] * inv2s, f.p[1] * inv2s],
            cs: 2.0 * f.c * inv2s,
            es: 2.0 * f.e * inv2s,
        }
    }

    /// Centre, its derivative in t, radius² and its derivative at level t.
    #[inline]
    fn at(&self, t: f64) -> ([f64; 2], [f64; 2], f64, f64) {
        let c = [t * self.g2[0] - self.p2[0], t * self.g2[1] - self.p2[1]];
        let r2 = dot(c, c) - (self.cs - t * self.es);
        let dr2 = 2.0 * dot(c, self.g2) + self.es;
        (c, self.g2, r2, dr2)
    }
}

/// Constraint ids: families `0..nf`, halfspaces `nf..nf+nh`, box faces after them.
struct Ctx<'a> {
    fams: &'a [CircleFamily],
    lines: &'a [([f64; 2], f64)],
    nf: usize,
    /// Whether the families come in consecutive triples with one denominator each (bit for
    /// bit), as the star builders make them for `min-angle` (the three angles of a triangle
    /// over its doubled area): the scans then evaluate each denominator once.
    triples: bool,
}

/// A support and its all-active point with multipliers (q units for families, sum 1). (The
/// searches write it in place rather than return it: its copies were a measurable cost.)
#[derive(Clone, Copy, Debug, Default)]
struct Cand {
    x: [f64; 2],
    t: f64,
    ids: [usize; 3],
    n: usize,
    w: [f64; 3],
    /// The members' gradients (a family's) or normals (a line's) at x.
    v: [[f64; 2]; 3],
    /// The members' values at x (a family's; −inf for a line).
    q: [f64; 3],
}

impl Cand {
    fn ids(&self) -> &[usize] {
        &self.ids[..self.n]
    }
}

/// Whether a family value q counts as active at level t (see [`ACTIVE_TOL`]).
#[inline]
fn level_active(q: f64, t: f64) -> bool {
    (q - t).abs() <= ACTIVE_TOL * (1.0 + t.abs())
}

/// Whether x lies on the line (a, b) (unit a) to within [`ACTIVE_TOL`].
#[inline]
fn line_active((a, b): ([f64; 2], f64), x: &[f64; 2]) -> bool {
    (dot(a, *x) - b).abs() <= ACTIVE_TOL
}

/// The larger of an accumulator that is never NaN and x: `acc.max(x)` there (a NaN x leaves
/// acc), without the NaN handling of `f64::max` (one instruction instead of several).
#[inline]
fn acc_max(acc: f64, x: f64) -> f64 {
    if x > acc {
        x
    } else {
        acc
    }
}

#[inline]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Larger root of a t² + b t + c = 0 (a ≥ 0), None when there is none.
fn larger_root(a: f64, b: f64, c: f64) -> Option<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    if a <= 1e-14 * scale {
        // Linear (the quadratic term vanishes: a constant denominator).
        if b.abs() <= 1e-14 * scale {
            return None;
        }
        return Some(-c / b);
    }
    let disc = b * b - 4.0 * a * c;
    if !(disc >= 0.0) {
        return None;
    }
    let sq = disc.sqrt();
    // Stable form of (−b + sq) / 2a.
    if b <= 0.0 {
        Some((-b + sq) / (2.0 * a))
    } else {
        let den = -b - sq;
        if den == 0.0 {
            return None;
        }
        Some(2.0 * c / den)
    }
}

impl<'a> Ctx<'a> {
    /// The context of a solve over `fams` (the first `nf` constraint ids) and `lines`;
    /// `triples` as [`shares_denominators`] finds it.
    fn new(fams: &'a [CircleFamily], lines: &'a [([f64; 2], f64)], nf: usize, triples: bool) -> Ctx<'a> {
        debug_assert!(!triples || shares_denominators(fams));
        Ctx { fams, lines, nf, triples }
    }

    #[inline]
    fn is_fam(&self, id: usize) -> bool {
        id < self.nf
    }
    #[inline]
    fn line(&self, id: usize) -> ([f64; 2], f64) {
        self.lines[id - self.nf]
    }
    /// Whether constraint `id` holds at (x, t) within the violation tolerance.
    #[inline]
    fn holds(&self, id: usize, x: &[f64; 2], t: f64) -> bool {
        if self.is_fam(id) {
            // q(x) ≤ lim, multiplied through by D(x) > 0 (outside the domain q = +inf).
            let f = &self.fams[id];
            let d = f.den(x);
            d > 0.0 && f.num(x) <= (t + VIOLATION_TOL * (1.0 + t.abs())) * d
        } else {
            let (a, b) = self.line(id);
            dot(a, *x) - b <= VIOLATION_TOL
        }
    }
    /// The halfspaces' lines, without the box faces.
    #[inline]
    fn halfspace_lines(&self) -> &[([f64; 2], f64)] {
        &self.lines[..self.lines.len() - BOX_FACES]
    }
    /// Whether x lies in the bounding box within the violation tolerance: [`Ctx::holds`] of
    /// each of its faces ([`BOX_FACES`], the last lines).
    #[inline]
    fn in_box(&self, x: &[f64; 2]) -> bool {
        let faces = &self.lines[self.lines.len() - BOX_FACES..];
        faces.iter().fold(true, |ok, &(a, b)| ok & (dot(a, *x) - b <= VIOLATION_TOL))
    }
    /// Whether constraint `id` is active at (x, t): |q − t| ≤ [`ACTIVE_TOL`] (1 + |t|) for a
    /// family, a distance to the line of at most [`ACTIVE_TOL`] for a line.
    #[inline]
    fn is_active(&self, id: usize, x: &[f64; 2], t: f64) -> bool {
        if self.is_fam(id) {
            level_active(self.fams[id].value(x), t)
        } else {
            line_active(self.line(id), x)
        }
    }

    /// One disk alone: the level where it shrinks to a point.
    fn one(&self, f: &CircleFamily) -> Option<([f64; 2], f64)> {
        if !(f.s > 0.0) {
            return None;
        }
        // Radius² ∝ |p − t g|² − 4 s (c − t e).
        let a = dot(f.g, f.g);
        let b = 4.0 * f.s * f.e - 2.0 * dot(f.p, f.g);
        let c = dot(f.p, f.p) - 4.0 * f.s * f.c;
        let t = larger_root(a, b, c)?;
        let x = [(t * f.g[0] - f.p[0]) / (2.0 * f.s), (t * f.g[1] - f.p[1]) / (2.0 * f.s)];
        Some((x, t))
    }

    /// A disk tangent to the line a · x = b (a unit).
    fn one_line(&self, f: &CircleFamily, a: [f64; 2], b: f64) -> Option<([f64; 2], f64)> {
        if !(f.s > 0.0) {
            return None;
        }
        let xh = [a[0] * b, a[1] * b];
        let tau = [-a[1], a[0]];
        // Along x = xh + u tau: N − tD = s u² + (β0 − t β1) u + (γ0 − t γ1).
        let b0 = dot(f.p, tau);
        let b1 = dot(f.g, tau);
        let g0 = f.s * b * b + dot(f.p, xh) + f.c;
        let g1 = dot(f.g, xh) + f.e;
        // Tangency: 4 s γ(t) = β(t)².
        let t = larger_root(b1 * b1, 4.0 * f.s * g1 - 2.0 * b0 * b1, b0 * b0 - 4.0 * f.s * g0)?;
        let u = -(b0 - t * b1) / (2.0 * f.s);
        Some(([xh[0] + u * tau[0], xh[1] + u * tau[1]], t))
    }

    /// A family at the corner of two lines.
    fn one_corner(
        &self,
        f: &CircleFamily,
        l1: ([f64; 2], f64),
        l2: ([f64; 2], f64),
    ) -> Option<([f64; 2], f64)> {
        let det = l1.0[0] * l2.0[1] - l1.0[1] * l2.0[0];
        if !(det.abs() > 1e-12) {
            return None;
        }
        let x = [(l1.1 * l2.0[1] - l2.1 * l1.0[1]) / det, (l1.0[0] * l2.1 - l2.0[0] * l1.1) / det];
        let t = f.value(&x);
        if !t.is_finite() {
            return None;
        }
        Some((x, t))
    }

    /// External tangency of a disk `f` and a disk or halfplane `h` at level t: the gap (> 0
    /// while the regions are disjoint, +inf while the disk is empty), its derivative in t and
    /// the point of the disk nearest to `h`; `df` and `dh` are their [`Disk`] forms (`dh`:
    /// `None` for a halfplane).
    fn gap(df: &Disk, h: &CircleFamily, dh: Option<&Disk>, t: f64) -> (f64, f64, [f64; 2]) {
        let (cf, dcf, rf2, drf2) = df.at(t);
        if !(rf2 >= 0.0) {
            return (f64::INFINITY, 0.0, cf);
        }
        let rf = rf2.sqrt();
        let drf = if rf > 0.0 { drf2 / (2.0 * rf) } else { f64::INFINITY };
        if let Some(dh) = dh {
            let (ch, dch, rh2, drh2) = dh.at(t);
            if !(rh2 >= 0.0) {
                return (f64::INFINITY, 0.0, cf);
            }
            let rh = rh2.sqrt();
            let drh = if rh > 0.0 { drh2 / (2.0 * rh) } else { f64::INFINITY };
            let d = [ch[0] - cf[0], ch[1] - cf[1]];
            let dd = [dch[0] - dcf[0], dch[1] - dcf[1]];
            let l = dot(d, d).sqrt();
            if !(l > 0.0) {
                return (-rf - rh, f64::NAN, cf);
            }
            let inv_l = 1.0 / l;
            let x = [cf[0] + rf * d[0] * inv_l, cf[1] + rf * d[1] * inv_l];
            (l - rf - rh, dot(d, dd) * inv_l - drf - drh, x)
        } else {
            // Halfplane n · x + o ≤ 0 with n = p − t g, o = c0 − t e.
            let n = [h.p[0] - t * h.g[0], h.p[1] - t * h.g[1]];
            let dn = [-h.g[0], -h.g[1]];
            let o = h.c - t * h.e;
            let ln = dot(n, n).sqrt();
            if !(ln > 0.0) {
                return (f64::NAN, f64::NAN, cf);
            }
            let inv_ln = 1.0 / ln;
            let num = dot(n, cf) + o;
            let dnum = dot(dn, cf) + dot(n, dcf) - h.e;
            let dln = dot(n, dn) * inv_ln;
            let dist = num * inv_ln;
            let ddist = (dnum * ln - num * dln) * (inv_ln * inv_ln);
            (dist - rf, ddist - drf, [cf[0] - rf * n[0] * inv_ln, cf[1] - rf * n[1] * inv_ln])
        }
    }

    /// [`Ctx::gap`] restricted to the domains: an overlap whose deepest point lies outside
    /// either family's domain belongs to the other branch of the conics (where D < 0) and does
    /// not count.
    fn domain_gap(
        f: &CircleFamily,
        df: &Disk,
        h: &CircleFamily,
        dh: Option<&Disk>,
        t: f64,
    ) -> (f64, f64, [f64; 2]) {
        let (g, dg, x) = Ctx::gap(df, h, dh, t);
        if g <= 0.0 && !(f.den(&x) > 0.0 && h.den(&x) > 0.0) {
            return (f64::INFINITY, 0.0, x);
        }
        (g, dg, x)
    }

    /// Two families touching (see [`Ctx::gap`]) at a level in [t_lo, ∞), bracketed from above
    /// by their level at `xh`: Newton on the gap, safeguarded by bisection of the bracket.
    fn two(&self, f: &CircleFamily, h: &CircleFamily, t_lo: f64, xh: &[f64; 2]) -> Option<([f64; 2], f64)> {
        let (f, h) = if f.s > 0.0 { (f, h) } else { (h, f) };
        if !(f.s > 0.0) {
            return None;
        }
        let df = Disk::of(f);
        let dh = (h.s > 0.0).then(|| Disk::of(h));
        let dh = dh.as_ref();
        let mut hi = f.value(xh).max(h.value(xh));
        if !hi.is_finite() {
            return None;
        }
        let (mut ghi, mut dhi, mut xhi) = Ctx::domain_gap(f, &df, h, dh, hi);
        if ghi.is_nan() {
            return None;
        }
        if ghi > 0.0 {
            // Rounding at a point where both are nearly active: nudge up.
            hi += 1e-12 * (1.0 + hi.abs());
            (ghi, dhi, xhi) = Ctx::domain_gap(f, &df, h, dh, hi);
            if !(ghi <= 0.0) {
                return None;
            }
        }
        let (mut lo, mut glo, mut dlo, mut xlo);
        if t_lo.is_finite() {
            lo = t_lo.min(hi);
            (glo, dlo, xlo) = Ctx::domain_gap(f, &df, h, dh, lo);
            if !(glo > 0.0) {
                // Already touching below t_lo: not a support of this subproblem.
                return None;
            }
        } else {
            let mut span = 1.0 + hi.abs();
            let mut k = 0;
            loop {
                lo = hi - span;
                (glo, dlo, xlo) = Ctx::domain_gap(f, &df, h, dh, lo);
                if glo > 0.0 {
                    break;
                }
                k += 1;
                if k > 40 || glo.is_nan() {
                    return None;
                }
                span *= 4.0;
            }
        }
        // Newton from the end with the smaller finite gap; bisection when a step leaves the
        // bracket.
        let (mut t, mut g, mut dg) =
            if glo.is_finite() && glo < -ghi { (lo, glo, dlo) } else { (hi, ghi, dhi) };
        for _ in 0..MAX_ITERS {
            let mut tn = if dg.is_finite() && dg != 0.0 { t - g / dg } else { f64::NAN };
            if !(tn > lo && tn < hi) {
                tn = 0.5 * (lo + hi);
            }
            let (gn, dgn, xn) = Ctx::domain_gap(f, &df, h, dh, tn);
            if gn.is_nan() {
                return None;
            }
            if gn <= 0.0 {
                hi = tn;
                ghi = gn;
                xhi = xn;
            } else {
                lo = tn;
                glo = gn;
                xlo = xn;
            }
            t = tn;
            g = gn;
            dg = dgn;
            if hi - lo <= 1e-15 * (1.0 + hi.abs()) || gn.abs() <= GAP_TOL {
                break;
            }
        }
        let _ = dlo;
        // The end nearer to touching.
        if glo.abs() < ghi.abs() {
            Some((xlo, lo))
        } else {
            Some((xhi, hi))
        }
    }

    /// Residuals q_k − t of three families at (x, t), their gradients and the largest
    /// residual's size; None outside a member's domain. (Always inlined: returned through
    /// memory, its 80-byte result was reloaded before its stores had landed, a
    /// store-forwarding stall on every Newton step.)
    #[inline(always)]
    fn residuals(&self, ids: &[usize], x: &[f64; 2], t: f64) -> Option<([f64; 3], [[f64; 2]; 3], f64)> {
        let mut g = [[0.0; 2]; 3];
        let mut r = [0.0; 3];
        let mut worst: f64 = 0.0;
        for k in 0..3 {
            // q − t and ∇q.
            let (q, gk) = self.fams[ids[k]].value_grad(x)?;
            r[k] = q - t;
            g[k] = gk;
            worst = acc_max(worst, r[k].abs());
        }
        if !(worst.is_finite() && t.is_finite()) {
            return None;
        }
        Some((r, g, worst))
    }

    /// The Newton step (δx, δt) of q_k(x) − t = 0, k = 0, 1, 2, from residuals `r` and gradients
    /// `g`: rows g_k · δx − δt = r_k, solved by eliminating δt (differences of the rows, a 2 × 2
    /// system), with the relative singularity test of [`weights3`] on the full matrix.
    #[inline]
    fn newton_step(r: &[f64; 3], g: &[[f64; 2]; 3]) -> Option<[f64; 3]> {
        let (u, v) = ([g[1][0] - g[0][0], g[1][1] - g[0][1]], [g[2][0] - g[0][0], g[2][1] - g[0][1]]);
        let det = u[0] * v[1] - u[1] * v[0];
        let row2 = |k: usize| g[k][0] * g[k][0] + g[k][1] * g[k][1] + 1.0;
        let col2 = |i: usize| g[0][i] * g[0][i] + g[1][i] * g[1][i] + g[2][i] * g[2][i];
        // det² > 1e-26 min(rows, columns), as two comparisons (the same for NaNs too, without
        // the NaN handling of `f64::min`).
        let d2 = det * det;
        if !(d2 > 1e-26 * (row2(0) * row2(1) * row2(2)) || d2 > 1e-26 * (col2(0) * col2(1) * 3.0)) {
            return None;
        }
        let (b0, b1) = (r[1] - r[0], r[2] - r[0]);
        let inv = 1.0 / det;
        let dx = [(b0 * v[1] - b1 * u[1]) * inv, (u[0] * b1 - v[0] * b0) * inv];
        Some([dx[0], dx[1], g[0][0] * dx[0] + g[0][1] * dx[1] - r[0]])
    }

    /// Damped Newton on the all-active equations of three families from x, at the level `t`
    /// raised to the first family's value there (by at most 1 + |t|), or at the largest of the
    /// three values for t = −inf: full steps while they reduce the largest residual relative
    /// to 1 + |t| (the merit; compared without dividing) and stay in the members' domains,
    /// halved otherwise.
    fn three(&self, ids: &[usize], mut x: [f64; 2], t: f64) -> Option<([f64; 2], f64)> {
        debug_assert!(ids.len() == 3 && ids.iter().all(|&i| self.is_fam(i)));
        // The values at x (residuals at level 0), then the start level.
        let (mut r, mut jac, _) = self.residuals(ids, &x, 0.0)?;
        let mut t = if t == f64::NEG_INFINITY {
            r[0].max(r[1]).max(r[2])
        } else {
            t.max(r[0].min(t + 1.0 + t.abs()))
        };
        let mut worst: f64 = 0.0;
        for rk in &mut r {
            *rk -= t;
            worst = acc_max(worst, rk.abs());
        }
        if !worst.is_finite() {
            return None;
        }
        let mut signs_checked = false;
        for _ in 0..NEWTON_ITERS {
            // The merit is worst / scale.
            let scale = 1.0 + t.abs();
            if worst <= NEWTON_TOL * scale {
                return Some((x, t));
            }
            if !signs_checked && worst <= NEWTON_EARLY * scale {
                // (Once: the multipliers change little over the remaining steps.)
                signs_checked = true;
                // Near the all-active point the multipliers are those of the gradients here:
                // clearly negative ones mean these three are not a support (the caller would
                // reject the point for them), so the remaining steps are not worth taking.
                if let Some(w) = weights3(&jac, [1.0; 3]) {
                    let wmax = w.iter().fold(0.0f64, |m, &a| acc_max(m, a.abs()));
                    if w.iter().any(|&a| a < -EARLY_SIGN * wmax) {
                        return None;
                    }
                }
            }
            let step = Self::newton_step(&r, &jac)?;
            if worst <= NEWTON_BLIND * scale {
                // Quadratic convergence: the full step lands at the rounding floor. It is not
                // evaluated here: the caller checks every member's activity at the point.
                return Some(([x[0] - step[0], x[1] - step[1]], t - step[2]));
            }
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..NEWTON_HALVINGS {
                let xn = [x[0] - alpha * step[0], x[1] - alpha * step[1]];
                let tn = t - alpha * step[2];
                if let Some((rn, jn, wn)) = self.residuals(ids, &xn, tn) {
                    // Merits compared by cross-multiplying: wn / scale_n < worst / scale.
                    let scale_n = 1.0 + tn.abs();
                    if wn * scale < worst * scale_n {
                        let stalled = wn * scale > 0.5 * worst * scale_n && worst < 1e-10 * scale;
                        x = xn;
                        t = tn;
                        r = rn;
                        jac = jn;
                        worst = wn;
                        accepted = true;
                        if stalled {
                            // Rounding floor: converged as far as it goes.
                            return Some((x, t));
                        }
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                return if worst < 1e-10 * (1.0 + t.abs()) { Some((x, t)) } else { None };
            }
        }
        None
    }

    /// Two families equal on the line a · x = b (a unit): along x = xh + u τ each q is a
    /// quadratic over an affine function of u, so q_f = q_h is a cubic in u. Returns its roots
    /// inside both domains as (x, t).
    fn two_line(
        &self,
        f: &CircleFamily,
        h: &CircleFamily,
        a: [f64; 2],
        b: f64,
    ) -> ([([f64; 2], f64); 3], usize) {
        let xh = [a[0] * b, a[1] * b];
        let tau = [-a[1], a[0]];
        let along = |f: &CircleFamily| {
            (f.s, dot(f.p, tau), f.s * b * b + dot(f.p, xh) + f.c, dot(f.g, tau), dot(f.g, xh) + f.e)
        };
        let (a2, a1, a0, e1, e0) = along(f);
        let (c2, c1, c0, d1, d0) = along(h);
        let poly = [
            a2 * d1 - c2 * e1,
            a2 * d0 + a1 * d1 - c2 * e0 - c1 * e1,
            a1 * d0 + a0 * d1 - c1 * e0 - c0 * e1,
            a0 * d0 - c0 * e0,
        ];
        let (roots, nr) = cubic_roots(poly);
        let mut out = [([0.0; 2], 0.0); 3];
        let mut n = 0;
        for &u0 in &roots[..nr] {
            // Polish on q_f − q_h itself (the polynomial form loses digits to cancellation).
            let mut u = u0;
            for _ in 0..3 {
                let x = [xh[0] + u * tau[0], xh[1] + u * tau[1]];
                let phi = f.value(&x) - h.value(&x);
                if !phi.is_finite() || phi == 0.0 {
                    break;
                }
                let (gf, gh) = (f.grad(&x), h.grad(&x));
                let dphi = dot([gf[0] - gh[0], gf[1] - gh[1]], tau);
                if !(dphi != 0.0) {
                    break;
                }
                let un = u - phi / dphi;
                if !un.is_finite() {
                    break;
                }
                u = un;
            }
            let x = [xh[0] + u * tau[0], xh[1] + u * tau[1]];
            let (qf, qh) = (f.value(&x), h.value(&x));
            if qf.is_finite() && qh.is_finite() {
                out[n] = (x, 0.5 * (qf + qh));
                n += 1;
            }
        }
        (out, n)
    }

    /// The all-active points of a support (families first in `ids`): up to three.
    fn points(&self, ids: &[usize], t_lo: f64, hint: &([f64; 2], f64)) -> ([([f64; 2], f64); 3], usize) {
        let nfam = ids.iter().filter(|&&i| self.is_fam(i)).count();
        let mut out = [([0.0; 2], 0.0); 3];
        let single = match (ids.len(), nfam) {
            (1, 1) => self.one(&self.fams[ids[0]]),
            (2, 1) => {
                let (a, b) = self.line(ids[1]);
                self.one_line(&self.fams[ids[0]], a, b)
            }
            (3, 1) => self.one_corner(&self.fams[ids[0]], self.line(ids[1]), self.line(ids[2])),
            (2, 2) => match self.tie(ids[0], ids[1]) {
                // A tied pair: every point of the tie line is all-active; the one nearest to
                // the hint (the least move from the previous optimum).
                Some((tt, a, u)) => {
                    let tau = dot([hint.0[0] - a[0], hint.0[1] - a[1]], u);
                    Some(([a[0] + tau * u[0], a[1] + tau * u[1]], tt))
                }
                None => self.two(&self.fams[ids[0]], &self.fams[ids[1]], t_lo, &hint.0),
            },
            (3, 2) => {
                let (a, b) = self.line(ids[2]);
                if let Some((tt, p, u)) = self.tie(ids[0], ids[1]) {
                    // The tie line meets the line.
                    let au = dot(a, u);
                    if au == 0.0 {
                        return (out, 0);
                    }
                    let tau = (b - dot(a, p)) / au;
                    out[0] = ([p[0] + tau * u[0], p[1] + tau * u[1]], tt);
                    return (out, 1);
                }
                return self.two_line(&self.fams[ids[0]], &self.fams[ids[1]], a, b);
            }
            (3, 3) => {
                for (i, k, j) in
                    [(ids[0], ids[1], ids[2]), (ids[0], ids[2], ids[1]), (ids[1], ids[2], ids[0])]
                {
                    if let Some((tt, p, u)) = self.tie(i, k) {
                        // The third family at the tie level along the tie line p + τ u:
                        // s τ² + B τ + C = 0 (u a unit vector).
                        let f = &self.fams[j];
                        let qb = 2.0 * f.s * dot(p, u) + dot(f.p, u) - tt * dot(f.g, u);
                        let qc = f.num(&p) - tt * f.den(&p);
                        let mut n = 0;
                        let mut push = |tau: f64| {
                            if tau.is_finite() && n < 3 {
                                out[n] = ([p[0] + tau * u[0], p[1] + tau * u[1]], tt);
                                n += 1;
                            }
                        };
                        if f.s > 0.0 {
                            if let Some(r) = larger_root(f.s, qb, qc) {
                                push(r);
                                if r != 0.0 {
                                    push(qc / (f.s * r));
                                }
                            }
                        } else if qb != 0.0 {
                            push(-qc / qb);
                        }
                        return (out, n);
                    }
                }
                let (x, t) = *hint;
                if t.is_nan() || t == f64::INFINITY {
                    return (out, 0);
                }
                self.three(ids, x, t)
            }
            _ => None,
        };
        match single {
            Some(p) => {
                out[0] = p;
                (out, 1)
            }
            None => (out, 0),
        }
    }

    /// Tie-break at an optimum (x, t) with support `ids`: when two halfplane families of the
    /// support have opposite gradients (two angles at one link vertex, whose sum does not
    /// depend on x: their lines coincide at level t, so every point of that line satisfying the
    /// other constraints is optimal too), the point of that optimal segment nearest to `r()`
    /// (the reference: the centre, see the module docs; called only for such a segment), with
    /// the pair as its support, and the largest family value there. `None` when the optimum is
    /// not such a segment, or the slide fails.
    fn slide(&self, c: &Cand, r: impl FnOnce() -> [f64; 2]) -> Option<(Cand, f64)> {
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

    /// Two halfplane families (s = 0) that pivot about one point A (where their numerator and
    /// denominator both vanish, as for the two angles at one link vertex) and whose level lines
    /// coincide, with opposite sides, at one level t: their tie. Returns (t, A, unit direction
    /// of the tie line); at level t both are active on the whole line.
    #[inline]
    fn tie(&self, i: usize, k: usize) -> Option<(f64, [f64; 2], [f64; 2])> {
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
    fn tie_of_halfplanes(f: &CircleFamily, h: &CircleFamily) -> Option<(f64, [f64; 2], [f64; 2])> {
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

    /// KKT multipliers of a support from its members' gradients (a family's) or normals (a
    /// line's) `v` at its point: nonnegative, families summing to 1, stationary.
    #[inline]
    fn multipliers(&self, ids: &[usize], v: &[[f64; 2]; 3]) -> Option<[f64; 3]> {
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

    /// Lists in `listed` the families (at most [`SCAN_CHUNK`]) not certainly at most `low` at
    /// x — outside their domain, or N(x) > low D(x) — and returns how many: without a division,
    /// and without branching on each family (a few of many pass, in no pattern a branch
    /// predictor learns).
    #[inline]
    fn list_above(&self, x: &[f64; 2], low: f64, listed: &mut [u8; SCAN_CHUNK]) -> usize {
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
    fn list_above_by(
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
    fn violator(&self, cur: &Cand) -> Option<(usize, f64)> {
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

    /// [`Ctx::try_support`] of a support (sorted, families first) against its own subproblem:
    /// the guards of its families and the box faces. A point that passes is that subproblem's
    /// optimum, a valid starting basis.
    fn try_on_its_own(&self, ids: &[usize], hint: &([f64; 2], f64), out: &mut Cand) -> bool {
        let mut others = [0usize; 3];
        let mut no = 0;
        for &id in ids.iter().filter(|&&id| self.is_fam(id)) {
            others[no] = self.nf + self.fams[id].guard as usize;
            no += 1;
        }
        self.try_support(ids, f64::NEG_INFINITY, hint, &others[..no], out)
    }

    /// Tries a prediction `pred` (its triple sorted), Newton starting at its linearised
    /// optimum, then the pair within it ([`Ctx::pair_within`]): often the new optimum is a
    /// pair of the predicted triple (a linear program cannot model a pair's optimum, which
    /// needs the families' curvature). Counts the support computations in `calls`.
    fn try_predicted(&self, pred: &Prediction, calls: &mut usize, out: &mut Cand) -> bool {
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
    fn predict(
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
    fn value_grad_at(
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
    fn pair_within(&self, p: &[usize; 3], x: &[f64; 2]) -> Option<[usize; 2]> {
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
    fn dual_feasible<const N: usize>(g: &[[f64; 2]; N], b: [usize; 3]) -> bool {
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

/// Whether `fams` come in consecutive triples whose denominators are equal bit for bit, as
/// the star builders make `min-angle`'s (the three angles of a triangle over its doubled
/// area): the scans then evaluate each denominator once.
pub fn shares_denominators(fams: &[CircleFamily]) -> bool {
    let same = |a: &CircleFamily, b: &CircleFamily| {
        a.g[0].to_bits() == b.g[0].to_bits()
            && a.g[1].to_bits() == b.g[1].to_bits()
            && a.e.to_bits() == b.e.to_bits()
    };
    fams.len() % 3 == 0 && fams.chunks_exact(3).all(|t| same(&t[0], &t[1]) && same(&t[0], &t[2]))
}

/// Real roots of p3 u³ + p2 u² + p1 u + p0 (up to three, each polished by Newton steps).
fn cubic_roots(p: [f64; 4]) -> ([f64; 3], usize) {
    let [p3, p2, p1, p0] = p;
    let scale = p3.abs().max(p2.abs()).max(p1.abs()).max(p0.abs());
    let mut out = [0.0; 3];
    let mut n = 0;
    if !(scale > 0.0) || !scale.is_finite() {
        return (out, 0);
    }
    let push = |u: f64, out: &mut [f64; 3], n: &mut usize| {
        if u.is_finite() && *n < 3 {
            out[*n] = u;
            *n += 1;
        }
    };
    if p3.abs() <= 1e-12 * scale {
        if p2.abs() <= 1e-12 * scale {
            if p1.abs() > 1e-12 * scale {
                push(-p0 / p1, &mut out, &mut n);
            }
        } else {
            let disc = p1 * p1 - 4.0 * p2 * p0;
            if disc >= 0.0 {
                let q = -0.5 * (p1 + p1.signum() * disc.sqrt());
                if q != 0.0 {
                    push(q / p2, &mut out, &mut n);
                    push(p0 / q, &mut out, &mut n);
                } else {
                    push(0.0, &mut out, &mut n);
                }
            }
        }
    } else {
        // Depressed cubic y³ + P y + Q with u = y − b/3.
        let (b, c, d) = (p2 / p3, p1 / p3, p0 / p3);
        let pp = c - b * b / 3.0;
        let qq = 2.0 * b * b * b / 27.0 - b * c / 3.0 + d;
        let disc = qq * qq / 4.0 + pp * pp * pp / 27.0;
        let shift = -b / 3.0;
        if disc > 0.0 {
            let sq = disc.sqrt();
            let y = (-qq / 2.0 + sq).cbrt() + (-qq / 2.0 - sq).cbrt();
            push(y + shift, &mut out, &mut n);
        } else if pp < 0.0 {
            let r = (-pp / 3.0).sqrt();
            let arg = (-qq / (2.0 * r * r * r)).clamp(-1.0, 1.0);
            let phi = arg.acos();
            for k in 0..3 {
                let y = 2.0 * r * ((phi + 2.0 * std::f64::consts::PI * k as f64) / 3.0).cos();
                push(y + shift, &mut out, &mut n);
            }
        } else {
            push(shift, &mut out, &mut n);
        }
    }
    // Newton polish on the original polynomial.
    for u in out[..n].iter_mut() {
        for _ in 0..3 {
            let f = ((p3 * *u + p2) * *u + p1) * *u + p0;
            let df = (3.0 * p3 * *u + 2.0 * p2) * *u + p1;
            if df == 0.0 {
                break;
            }
            let un = *u - f / df;
            if !un.is_finite() {
                break;
            }
            *u = un;
        }
    }
    (out, n)
}

/// The weights w of three support members with Σ w_k v_k = 0 and Σ f_k w_k = 1 (v_k: the
/// gradient of a family or the normal of a line; f_k: 1 for a family, 0 for a line): the 3 × 3
/// system with rows (v_kx), (v_ky), (f_k) and right-hand side (0, 0, 1). Its solution is the
/// third column of the inverse: the cofactors of the third row, (v_1 × v_2, v_2 × v_0,
/// v_0 × v_1), over the determinant Σ f_k (cofactor k). None when the matrix is singular to
/// working precision (|det| far below the Hadamard bounds of its rows and of its columns).
fn weights3(v: &[[f64; 2]; 3], f: [f64; 3]) -> Option<[f64; 3]> {
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    let c = [cross(v[1], v[2]), cross(v[2], v[0]), cross(v[0], v[1])];
    let det = f[0] * c[0] + f[1] * c[1] + f[2] * c[2];
    let row2 = |i: usize| v[0][i] * v[0][i] + v[1][i] * v[1][i] + v[2][i] * v[2][i];
    let col2 = |k: usize| v[k][0] * v[k][0] + v[k][1] * v[k][1] + f[k] * f[k];
    // det² > 1e-26 min(rows, columns), as in `Ctx::newton_step`.
    let d2 = det * det;
    if !(d2 > 1e-26 * (row2(0) * row2(1) * (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]))
        || d2 > 1e-26 * (col2(0) * col2(1) * col2(2)))
    {
        return None;
    }
    let inv = 1.0 / det;
    Some([c[0] * inv, c[1] * inv, c[2] * inv])
}

/// The first three ids of `ids` (at most three), 0 after its end: element by element, not
/// by a copy of a variable length (a call of `memcpy`).
#[inline]
fn first_three(ids: &[usize]) -> [usize; 3] {
    debug_assert!(ids.len() <= 3, "a support of more than three members");
    let at = |k: usize| ids.get(k).copied().unwrap_or(0);
    [at(0), at(1), at(2)]
}

/// Families first, then lines, each ascending (the order [`Ctx::point`] expects).
fn sorted(ids: &mut [usize], nf: usize) {
    let key = |i: usize| (i >= nf, i);
    // At most three ids (a support): compare and swap.
    let swap_if = |ids: &mut [usize], a: usize, b: usize| {
        if key(ids[b]) < key(ids[a]) {
            ids.swap(a, b);
        }
    };
    match ids.len() {
        0 | 1 => {}
        2 => swap_if(ids, 0, 1),
        3 => {
            swap_if(ids, 0, 1);
            swap_if(ids, 1, 2);
            swap_if(ids, 0, 1);
        }
        _ => ids.sort_by_key(|&i| key(i)),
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
fn basis_of(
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

/// Solves the program of circle families `fams` and halfspaces `hs` (which must contain x0
/// strictly, and each family's guard), inside the box |x − x0|_∞ ≤ `box_radius` (which must
/// contain the halfspaces' intersection). Returns `true` with an optimal certificate in `out`
/// (family ids into `fams`, halfspace ids into `hs`), or `false` when the dedicated method does
/// not apply (see the module docs); `out` is then unspecified.
pub fn solve_circles(
    fams: &[CircleFamily],
    hs: &[Halfspace<2>],
    x0: [f64; 2],
    box_radius: f64,
    ws: &mut CircleWorkspace,
    out: &mut Solution<2>,
) -> bool {
    solve_circles_from(fams, hs, x0, box_radius, &Start::default(), ws, out)
}

/// Where a solve of [`solve_circles_from`] begins (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Start<'a> {
    /// A guessed support (empty: none), e.g. that of the previous solve of the same program.
    pub hint: &'a [usize],
    /// A central point of the program (used when strictly inside every halfspace), e.g. the
    /// centroid of a star's link: where a cold start begins and what a tied segment of optima
    /// is resolved towards (see the module docs).
    pub centre: Option<[f64; 2]>,
    /// Whether a hint of two or three families is first updated by a prediction, and whether
    /// a cold start begins with one (see the module docs). The sweeps ask for it for every
    /// criterion but `max-edge` (on the squares
    /// of its pieces, disks about the link vertices), where it added 1.8% to a sweep's
    /// instructions; it saves 1% to 4% for the other circle criteria.
    pub predict: bool,
    /// Whether x0 is where the hint's solve put the point (a sweep's vertex that moved to its
    /// last optimum): the prediction from a triple hint is then made however far the hint's
    /// linearised vertex lies from x0 (see `PREDICT_RADIUS`).
    pub at_hint: bool,
}

/// [`solve_circles`] warm-started from a guessed support `start.hint`: constraint ids with families
/// `0..fams.len()` and halfspace k as `fams.len() + k` (e.g. the support of the previous
/// solve of the same program shape, `out.basis` and `out.active_halfspaces` offset so). When
/// the hint's all-active point is a valid KKT point of its own constraints it is the starting
/// basis (a still-optimal hint then costs one support computation and one scan); otherwise, or
/// for an empty hint, the usual start, at `start.centre` when it is given and strictly inside every
/// halfspace (see the module docs), else at x0. The answer does not depend on the hint
/// beyond rounding and, where the optimum is not unique, the choice among optimal points; a
/// tied segment is resolved towards that centre (else x0).
pub fn solve_circles_from(
    fams: &[CircleFamily],
    hs: &[Halfspace<2>],
    x0: [f64; 2],
    box_radius: f64,
    start: &Start<'_>,
    ws: &mut CircleWorkspace,
    out: &mut Solution<2>,
) -> bool {
    // A malformed family (a guard out of range, s < 0): the method does not apply.
    let valid = fams.iter().fold(true, |ok, f| ok & ((f.guard as usize) < hs.len()) & (f.s >= 0.0));
    if !valid {
        out.status = Status::Approximate;
        return false;
    }
    solve_valid_circles_from(fams, hs, x0, box_radius, start, shares_denominators(fams), ws, out)
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::planar::{triangle_pieces, Corner, Role};
    use crate::criteria::Criterion;
    use crate::geom::rng::SplitMix64;
    use crate::qcp::Family;

    /// Gaussian elimination with partial pivoting (the oracle of the closed forms).
    fn gauss3(mut m: [[f64; 3]; 3], mut r: [f64; 3]) -> [f64; 3] {
        for c in 0..3 {
            let p = (c..3).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs())).unwrap();
            m.swap(c, p);
            r.swap(c, p);
            for i in c + 1..3 {
                let f = m[i][c] / m[c][c];
                for k in c..3 {
                    m[i][k] -= f * m[c][k];
                }
                r[i] -= f * r[c];
            }
        }
        let mut y = [0.0; 3];
        for c in (0..3).rev() {
            y[c] = (r[c] - (c + 1..3).map(|k| m[c][k] * y[k]).sum::<f64>()) / m[c][c];
        }
        y
    }

    /// The prediction's dual feasibility test, which rejects by the cofactors' signs first, is
    /// the test on the weights themselves (nonsingular, none negative), on random triples of
    /// gradients (nearly parallel ones among them).
    #[test]
    fn dual_feasibility_by_signs_is_the_weights_test() {
        let mut rng = SplitMix64(29);
        let (mut yes, mut no) = (0, 0);
        for trial in 0..20_000 {
            let mut g = [[0.0; 2]; 3];
            for v in &mut g {
                *v = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            }
            if trial % 4 == 0 {
                // Nearly parallel members (singular or nearly so).
                g[2] = [g[0][0] * rng.uniform(-2.0, 2.0), g[0][1] * (1.0 + 1e-15)];
            }
            let want = weights3(&g, [1.0; 3]).is_some_and(|w| !w.iter().any(|&wk| wk < 0.0));
            assert_eq!(Ctx::dual_feasible(&g, [0, 1, 2]), want, "{g:?}");
            if want {
                yes += 1;
            } else {
                no += 1;
            }
        }
        assert!(yes > 2000 && no > 2000, "{yes} feasible, {no} not");
    }

    /// At the origin, where a warm solve starts, the scans take N = c and D = e: the same
    /// families listed as evaluating N and D there, and the same values and gradients, for
    /// families sharing denominators by triples and not.
    #[test]
    fn scans_at_the_origin_match_the_evaluated_ones() {
        let mut rng = SplitMix64(23);
        let lines = [([1.0, 0.0], 1.0)];
        let (mut listed_some, mut listed_not) = (0, 0);
        for trial in 0..400 {
            let triples = trial % 2 == 0;
            let mut fams = Vec::new();
            for _ in 0..6 {
                let (g, e) = ([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)], rng.uniform(-0.3, 1.0));
                for j in 0..3 {
                    let (g, e) =
                        if triples || j == 0 { (g, e) } else { ([rng.uniform(-1.0, 1.0), 0.5], 0.4) };
                    fams.push(CircleFamily {
                        s: if j == 0 { rng.uniform(0.0, 2.0) } else { 0.0 },
                        p: [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)],
                        c: rng.uniform(-2.0, 2.0),
                        g,
                        e,
                        guard: 0,
                        pivot: 0,
                    });
                }
            }
            let ctx = Ctx::new(&fams, &lines, fams.len(), triples);
            let o = [0.0, 0.0];
            let low = rng.uniform(-2.0, 2.0);
            let (mut fast, mut slow) = ([0u8; SCAN_CHUNK], [0u8; SCAN_CHUNK]);
            let n = ctx.list_above(&o, low, &mut fast);
            let m = ctx.list_above_by(low, &mut slow, |f| f.num(&o), |f| f.den(&o));
            assert_eq!(fast[..n], slow[..m]);
            (listed_some, listed_not) = (listed_some + n, listed_not + fams.len() - n);
            for (i, f) in fams.iter().enumerate() {
                assert_eq!(ctx.value_grad_at(i, &o, None), f.value_grad(&o), "family {i}: {f:?}");
            }
        }
        assert!(listed_some > 1000 && listed_not > 1000, "{listed_some} listed, {listed_not} not");
    }

    /// The certificate check's value and gradient of a circle family together
    /// ([`Family::value_grad`], one division) are its value and gradient (to rounding) inside
    /// the domain, and exactly the separate ones outside it (+inf and the gradient formula).
    #[test]
    fn value_grad_of_the_family_trait_is_value_and_grad() {
        use crate::qcp::Family;
        let mut rng = SplitMix64(17);
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..2000 {
            let f = CircleFamily {
                s: if rng.uniform(0.0, 1.0) < 0.5 { 0.0 } else { rng.uniform(0.0, 2.0) },
                p: [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)],
                c: rng.uniform(-2.0, 2.0),
                g: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
                e: rng.uniform(-0.5, 1.0),
                guard: 0,
                pivot: 0,
            };
            let x = [rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)];
            let (q, g) = Family::value_grad(&f, &x);
            let (qv, gv) = (f.value(&x), f.grad(&x));
            if f.den(&x) > 0.0 {
                inside += 1;
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
                assert!(close(q, qv) && close(g[0], gv[0]) && close(g[1], gv[1]), "{f:?} at {x:?}");
            } else {
                outside += 1;
                assert!(q == f64::INFINITY && qv == q, "{f:?} at {x:?}");
                assert!(g[0].to_bits() == gv[0].to_bits() && g[1].to_bits() == gv[1].to_bits());
            }
        }
        assert!(inside >= 500 && outside >= 200, "{inside} inside, {outside} outside");
    }

    /// A warm start's prediction is the basis of the linearised program: on affine families
    /// (q = p · x + c, which their linearisation is), from another triple, whose gradients
    /// surround the origin or not, it finds the optimum that enumerating every triple finds
    /// (each vertex by Gaussian elimination), with its point and level.
    #[test]
    fn prediction_is_the_basis_of_the_linearised_program() {
        // From hints whose gradients surround the origin (dual feasible bases), and from hints
        // with one negative weight, which the prediction first makes dual feasible.
        for feasible in [true, false] {
            let (made, trials, kept) = predictions_on_affine_programs(feasible, 3);
            assert!(trials >= 300 && made * 10 >= trials * 9, "{made} predictions in {trials} trials");
            // (From the hints with a negative weight, a few are kept as they are: 86 of 1089.)
            assert!((made - kept) * 10 >= trials * 8, "{kept} of {made} predictions kept the hint");
        }
        // From pairs, first completed to a dual feasible triple: 822 of 1089 give a
        // prediction. The other 267 have no completion: no third gradient lies in the cone
        // opposite to the pair's two (narrow when they point alike, as random pairs may; at
        // a pair's optimum they are opposite).
        let (made, trials, kept) = predictions_on_affine_programs(true, 2);
        assert!(
            trials >= 300 && made * 10 >= trials * 7 && kept == 0,
            "{made} predictions in {trials} trials"
        );
    }

    /// [`prediction_is_the_basis_of_the_linearised_program`] on 400 random programs of 8 affine
    /// families, from up to three hints each (triples, `n_hint` = 3, dual `feasible` ones or
    /// ones with exactly one negative weight; or pairs, `n_hint` = 2, not in the optimal
    /// basis): every prediction made is the optimal basis, with its vertex to 1e-12, or the
    /// hint itself when no plane lies above its vertex. Returns how many were made, how many
    /// tried, and how many kept the hint.
    fn predictions_on_affine_programs(feasible: bool, n_hint: usize) -> (usize, usize, usize) {
        let mut rng = SplitMix64(5);
        let (mut made, mut trials, mut kept) = (0, 0, 0);
        let nf = 8;
        let mut triples = vec![];
        for a in 0..nf {
            for b in a + 1..nf {
                for c in b + 1..nf {
                    triples.push([a, b, c]);
                }
            }
        }
        for _ in 0..400 {
            let fams: Vec<CircleFamily> = (0..nf)
                .map(|_| {
                    let (a, r) = (rng.uniform(0.0, std::f64::consts::TAU), rng.uniform(0.5, 2.0));
                    let p = [r * a.cos(), r * a.sin()];
                    CircleFamily {
                        s: 0.0,
                        p,
                        c: rng.uniform(0.0, 0.002),
                        g: [0.0; 2],
                        e: 1.0,
                        guard: 0,
                        pivot: 0,
                    }
                })
                .collect();
            let lines = [([1.0, 0.0], 1.0), ([-1.0, 0.0], 1.0), ([0.0, 1.0], 1.0), ([0.0, -1.0], 1.0)];
            let ctx = Ctx::new(&fams, &lines, nf, shares_denominators(&fams));
            let vertex =
                |t: [usize; 3]| gauss3(t.map(|i| [fams[i].p[0], fams[i].p[1], -1.0]), t.map(|i| -fams[i].c));
            let negatives = |t: [usize; 3]| {
                weights3(&t.map(|i| fams[i].p), [1.0; 3]).map(|w| w.iter().filter(|&&wk| wk < 0.0).count())
            };
            let surrounds = |t: [usize; 3]| negatives(t) == Some(0);
            let optimal = |t: [usize; 3]| {
                let v = vertex(t);
                surrounds(t) && fams.iter().all(|f| dot(f.p, [v[0], v[1]]) + f.c <= v[2] + 1e-12)
            };
            let Some(best) = triples.iter().copied().find(|&t| optimal(t)) else { continue };
            let start = |t: [usize; 3]| negatives(t) == Some(if feasible { 0 } else { 1 });
            // (Pairs: the first two of triples that share at most one member with the best.)
            let hints = triples.iter().filter(|&&t| {
                if n_hint == 3 {
                    t != best && start(t)
                } else {
                    t[2] == nf - 1 && !(best.contains(&t[0]) && best.contains(&t[1]))
                }
            });
            for &hint in hints.take(3) {
                trials += 1;
                let Some((mut p, (x, t))) =
                    ctx.predict(&hint[..n_hint], &[0.0, 0.0], PREDICT_BAND, true, None)
                else {
                    continue;
                };
                made += 1;
                p.sort();
                if !feasible && p == hint && n_hint == 3 {
                    // Kept as it is: no plane lies above its vertex (see `Ctx::predict`).
                    let v = vertex(hint);
                    assert!(fams.iter().all(|f| dot(f.p, [v[0], v[1]]) + f.c <= v[2] + 1e-9));
                    kept += 1;
                    continue;
                }
                assert_eq!(p, best, "predicted from {hint:?}");
                let v = vertex(best);
                assert!((x[0] - v[0]).abs() <= 1e-12 && (x[1] - v[1]).abs() <= 1e-12, "{x:?} vs {v:?}");
                assert!((t - v[2]).abs() <= 1e-12, "{t} vs {}", v[2]);
            }
        }
        (made, trials, kept)
    }

    /// `Ctx::pair_within` drops the member whose barycentric coordinate of the origin in the
    /// triangle of the three gradients is the most negative (each coordinate a ratio of signed
    /// areas), and returns nothing when the gradients surround the origin.
    #[test]
    fn pair_within_drops_the_most_negative_member() {
        let mut rng = SplitMix64(11);
        let nf = 5;
        let (mut pairs, mut none) = (0, 0);
        for _ in 0..2000 {
            let fams: Vec<CircleFamily> = (0..nf)
                .map(|_| CircleFamily {
                    s: 0.0,
                    p: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
                    c: 0.0,
                    g: [0.0; 2],
                    e: 1.0,
                    guard: 0,
                    pivot: 0,
                })
                .collect();
            let lines = [([1.0, 0.0], 1.0)];
            let ctx = Ctx::new(&fams, &lines, nf, false);
            let p = [0, 2, 4];
            let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
            let g = p.map(|i| fams[i].p);
            let total = cross([g[1][0] - g[0][0], g[1][1] - g[0][1]], [g[2][0] - g[0][0], g[2][1] - g[0][1]]);
            if total.abs() < 1e-3 {
                continue;
            }
            // The origin's barycentric coordinates: the area of the origin with the other two
            // gradients over the whole.
            let bary = [0, 1, 2].map(|k| cross(g[(k + 1) % 3], g[(k + 2) % 3]) / total);
            let got = ctx.pair_within(&p, &[0.3, -0.2]);
            let k = (0..3).min_by(|&a, &b| bary[a].total_cmp(&bary[b])).unwrap();
            if bary[k] >= -1e-9 {
                assert!(bary[k] < 1e-9 || got.is_none(), "{bary:?}: {got:?}");
                none += got.is_none() as usize;
                continue;
            }
            let mut want = [p[(k + 1) % 3], p[(k + 2) % 3]];
            want.sort();
            assert_eq!(got, Some(want), "{bary:?}");
            pairs += 1;
        }
        assert!(pairs > 500 && none > 100, "{pairs} pairs, {none} without");
    }

    /// `weights3` and `Ctx::newton_step` solve their 3 × 3 systems (checked against Gaussian
    /// elimination) and refuse singular ones.
    #[test]
    fn closed_form_small_solves_match_elimination() {
        let mut rng = SplitMix64(5);
        let mut u = || rng.uniform(-1.0, 1.0);
        for _ in 0..2000 {
            let v = [[u(), u()], [u(), u()], [u(), u()]];
            for f in [[1.0, 1.0, 1.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]] {
                let m = [[v[0][0], v[1][0], v[2][0]], [v[0][1], v[1][1], v[2][1]], f];
                let want = gauss3(m, [0.0, 0.0, 1.0]);
                let Some(w) = weights3(&v, f) else { continue };
                let scale = want.iter().fold(1.0f64, |a, &b| a.max(b.abs()));
                for k in 0..3 {
                    assert!((w[k] - want[k]).abs() <= 1e-9 * scale, "{w:?} vs {want:?}");
                }
            }
            let r = [u(), u(), u()];
            let jac = [[v[0][0], v[0][1], -1.0], [v[1][0], v[1][1], -1.0], [v[2][0], v[2][1], -1.0]];
            let want = gauss3(jac, r);
            let step = Ctx::newton_step(&r, &v).expect("a random matrix is regular");
            let scale = want.iter().fold(1.0f64, |a, &b| a.max(b.abs()));
            for k in 0..3 {
                assert!((step[k] - want[k]).abs() <= 1e-8 * scale, "{step:?} vs {want:?}");
            }
        }
        // Singular: two equal gradients, or gradients on a line through the origin.
        let g = [[1.0, 2.0], [1.0, 2.0], [0.5, -1.0]];
        assert!(Ctx::newton_step(&[1.0, 0.0, 0.0], &g).is_none());
        assert!(weights3(&[[1.0, 0.0], [2.0, 0.0], [-1.0, 0.0]], [1.0, 1.0, 1.0]).is_none());
    }

    /// The two angles at a link vertex A of triangles (x, P, A) and (x, A, Q) tie on their
    /// bisector at A: `tie` finds A, the level, and the line, on which both pieces equal it.
    /// The tie keys the star builders give halfplane families never hide a tie: on random
    /// stars, a pair of halfplane families ties numerically exactly when `Ctx::tie` (which
    /// skips pairs with different keys) finds it, for every angle criterion.
    #[test]
    fn tie_keys_never_hide_a_tie() {
        use crate::criteria::{star_circles_into, Spec, StarProgram};
        use crate::mesh::{BuildOptions, CellKind, Mesh};
        let mut rng = SplitMix64(17);
        let (mut ties, mut skipped) = (0, 0);
        let (mut prog, mut fams) = (StarProgram::default(), Vec::new());
        for round in 0..200 {
            let k = 4 + round % 8;
            let mut c = vec![rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
            for i in 0..k {
                let (a, r) = (
                    (i as f64 + rng.uniform(-0.3, 0.3)) * std::f64::consts::TAU / k as f64,
                    rng.uniform(0.6, 1.4),
                );
                c.extend_from_slice(&[r * a.cos(), r * a.sin()]);
            }
            let t: Vec<i64> = (0..k).flat_map(|i| [0, 1 + i as i64, 1 + ((i + 1) % k) as i64]).collect();
            let Ok((m, _)) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()) else {
                continue;
            };
            for name in ["min-angle", "max-external-angle"] {
                let spec = Spec::parse(&[(name.into(), 1.0)], &m).unwrap();
                assert!(star_circles_into(&m, 0, &spec, &mut prog, &mut fams).unwrap());
                let lines: Vec<([f64; 2], f64)> = prog.kernel.iter().map(|h| (h.a, h.b)).collect();
                let ctx = Ctx::new(&fams, &lines, fams.len(), shares_denominators(&fams));
                for i in 0..fams.len() {
                    for j in i + 1..fams.len() {
                        let (f, h) = (&fams[i], &fams[j]);
                        if f.s != 0.0 || h.s != 0.0 {
                            continue;
                        }
                        assert!(f.pivot != 0 && h.pivot != 0, "a fixed-vertex angle names its vertex");
                        let numeric = Ctx::tie_of_halfplanes(f, h).is_some();
                        assert_eq!(ctx.tie(i, j).is_some(), numeric, "{name}: families {i} and {j}");
                        ties += numeric as usize;
                        skipped += (f.pivot != h.pivot) as usize;
                    }
                }
            }
        }
        assert!(ties > 200 && skipped > 10 * ties, "{ties} ties, {skipped} pairs skipped");
    }

    #[test]
    fn tie_of_two_angles_at_one_link_vertex() {
        for (p, a, q) in [
            ([1.0, -0.2], [0.3, 0.9], [-0.8, 0.1]),
            ([0.9, 0.4], [-0.1, 1.2], [-1.1, 0.3]),
            ([1.3, 0.0], [0.6, 0.7], [-0.5, 0.9]),
        ] {
            let mut pieces = Vec::new();
            triangle_pieces(Criterion::MinAngle, p, a, 1.0, 1.0, 0, &mut pieces);
            let first = pieces.iter().find(|x| x.role == Role::Angle(Corner::B)).copied().unwrap();
            pieces.clear();
            triangle_pieces(Criterion::MinAngle, a, q, 1.0, 1.0, 1, &mut pieces);
            let second = pieces.iter().find(|x| x.role == Role::Angle(Corner::A)).copied().unwrap();
            let fams = [first.circle(0).unwrap(), second.circle(1).unwrap()];
            let lines = [([1.0, 0.0], 64.0)];
            let ctx = Ctx::new(&fams, &lines, 2, shares_denominators(&fams));
            let (t, pivot, u) = ctx.tie(0, 1).expect("a tie");
            assert!((pivot[0] - a[0]).abs() < 1e-12 && (pivot[1] - a[1]).abs() < 1e-12, "{pivot:?}");
            // Points of the tie line on the star's side of A (towards x = 0).
            let tau = -(dot(a, u)).signum() * 0.3;
            let y = [a[0] + tau * u[0], a[1] + tau * u[1]];
            for piece in [&first, &second] {
                assert!((piece.value(&y) - t).abs() < 1e-9 * (1.0 + t.abs()), "{} vs {t}", piece.value(&y));
            }
            // Off the line one of the two is worse than t.
            let off = [y[0] - 0.01 * u[1], y[1] + 0.01 * u[0]];
            assert!(first.value(&off).max(second.value(&off)) > t);
        }
        // Two angles at different link vertices do not tie.
        let mut pieces = Vec::new();
        triangle_pieces(Criterion::MinAngle, [1.0, -0.2], [0.3, 0.9], 1.0, 1.0, 0, &mut pieces);
        let fams: Vec<CircleFamily> = pieces.iter().skip(1).map(|x| x.circle(0).unwrap()).collect();
        let lines = [([1.0, 0.0], 64.0)];
        let ctx = Ctx::new(&fams, &lines, 2, shares_denominators(&fams));
        assert!(ctx.tie(0, 1).is_none());
    }
}
