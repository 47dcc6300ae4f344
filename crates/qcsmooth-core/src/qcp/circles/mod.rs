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
//!
//! # Files
//!
//! - `mod.rs` (this file): the public types ([`CircleFamily`], [`CircleWorkspace`], [`Start`]),
//!   the entry points ([`solve_circles`], [`solve_circles_from`], [`shares_denominators`]) and the
//!   solver's tolerances and tuning constants.
//! - `driver.rs`: the solve itself (`solve_valid_circles_from`): the lines and the box, the warm
//!   start from a hint, the cold start from the worst families at the centre, the pivoting loop,
//!   the slide along a tie at the optimum and the certificate it writes.
//! - `context.rs`: `Ctx`, the constraints of a solve by id (families, then halfspaces, then the
//!   box faces) and whether one holds or is active at a point; `Cand`, a support with its
//!   all-active point and multipliers; small helpers shared by the other files.
//! - `scan.rs`: the optimality scan at a basis point (`Ctx::violator`) and the division-free
//!   listing of the families above a level that it and the prediction use.
//! - `basis.rs`: a pivot's basis computation (`basis_of`): which supports are tried and in which
//!   order, and the test that accepts one (`Ctx::try_support`: activity, KKT multipliers, the
//!   other constraints of the subproblem).
//! - `points.rs`: the all-active points of a support (`Ctx::points`): the closed forms and
//!   one-dimensional root finds of the table under Driver.
//! - `newton.rs`: three families: damped Newton on their all-active equations, and the closed
//!   3 × 3 solves (its step; the support weights, `weights3`).
//! - `ties.rs`: ties of two halfplane families (`Ctx::tie`) and the slide of an optimal segment
//!   towards the centre (`Ctx::slide`).
//! - `predict.rs`: the prediction of a starting support from the linearised program
//!   (`Ctx::predict`, `Ctx::pair_within`).
//! - `tests.rs`: unit tests of these internals.

mod basis;
mod context;
mod driver;
pub mod line;
mod newton;
mod points;
mod predict;
mod scan;
#[cfg(test)]
mod tests;
mod ties;

use super::certificate::{Solution, Status};
use super::{Halfspace, VIOLATION_TOL};
// (The files below share this scope: each begins with `use super::*`.)
use basis::basis_of;
use context::{acc_max, dot, first_three, level_active, line_active, sorted, Cand, Ctx};
pub(crate) use driver::solve_valid_circles_from;
use newton::weights3;
use points::larger_root;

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
