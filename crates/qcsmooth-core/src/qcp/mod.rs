//! Quasi-convex programming (paper, section 2): minimise t subject to q_i(x) <= t for nested
//! convex families q_i and a_j . x <= b_j for constant halfspaces. An LP-type problem of
//! combinatorial dimension at most d+1 (Lemma 2) for continuously shrinking families.
//!
//! # Drivers
//!
//! - [`solve`] / [`solve_into`]: the production driver, a deterministic farthest-first pivot
//!   (dual simplex in the GLP sense): keep a basis B (at most d+1 families) and its optimum
//!   (x_B, t_B); add the most violated family j; replace B by a basis of B + {j}
//!   ([`basis`]); stop when nothing is violated. Pivots are accepted only when t strictly
//!   rises (or stays level for a tie move, a capped number of times): termination under
//!   rounding. Details, including the bounding box that keeps subproblems bounded and local, in
//!   [`lp_type`].
//! - [`solve_reference`]: a seeded randomised incremental driver (random order, first violator,
//!   move-to-front) over the same basis computation; the tests compare it with [`solve`].
//! - [`solve_descent`]: the primal method mentioned at the end of the paper's section 2 and used
//!   by Freitag, Jones and Plassmann: steepest descent on the max of the epsilon-active
//!   functions. Slower, independent of the combinatorics, an oracle for the tests; it is also
//!   the first stage of the basis computation's fallback.
//! - [`solve_slp`]: sequential linear programming in a trust region, a local method for
//!   families that are not quasi-convex (the local criteria); on quasi-convex programs it
//!   reaches the global optimum to [`slp::SLP_AGREEMENT`], without the drivers' certificate
//!   guarantee.
//!
//! Every result carries a [`Solution`] certificate (x*, t*, basis, lambda, mu) that
//! [`verify`] checks without trusting the combinatorics.
//!
//! # Subproblem and tie-break
//!
//! Basis computations solve, for a small set S of families and all halfspaces (the caller's,
//! the bounding box's),
//! `min t + (PROX_WEIGHT/2) |x - x0|^2` subject to `g_i(x, t) <= 0` (i in S), `a . x <= b` and
//! `t >= floor`, by Newton on the KKT system ([`basis`]). The tiny proximal term breaks ties (a
//! whole segment of optimal points, e.g. two linear-fractional families pivoting about a line)
//! towards the current position x0: the vertex moves as little as possible. At convergence the
//! proximal term's O(PROX_WEIGHT) shift is removed (damped Newton without it), and along a flat
//! optimal set the point is moved exactly to the one closest to x0: ties are broken to the
//! lexicographic optimum (t*, distance to x0) up to rounding.
//!
//! A family giving a fractional form q = n/d enters as g = n - t d (better conditioned, convex
//! in x for convex n and affine d), otherwise as g = q - t (Hessians from `Family::hess`, else
//! central differences of the gradient). The floor (`SolveOptions::t_floor` or, when unknown,
//! `max_i q_i(x0) - FLOOR_SPAN (1 + |max_i q_i(x0)|)`, lowered again when it binds at the end)
//! keeps subproblems bounded below; the paper's families are defined for t >= 0 for the same
//! reason.
//!
//! # Numeric policy
//!
//! Callers work in a local frame centred on the vertex and scaled by its mean incident edge
//! length h, so x is O(1) and the kernel has diameter O(1); level values should be normalised
//! qualities (radians, cotangents, ratios), O(1) for decent elements. The halfspaces must keep
//! x inside every family's domain (e.g. the kernel shrunk by a small margin). Every tolerance
//! is named once below (module-private ones are documented where they are used); tolerances on
//! t are relative to (1 + |t|), tolerances on halfspaces are distances (the violation divided
//! by |a|), both in the local frame. Dimensions up to [`MAX_DIM`] are supported (all storage is
//! fixed-size; a solve performs no heap allocation apart from the returned [`Solution`], and
//! none at all through [`Workspace`] + [`solve_into`] once both are warm).

// Index loops over fixed-size coordinates read best in numeric code; NaN-aware negated
// comparisons (`!(v <= tol)`) are deliberate: a NaN must fail every check.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod basis;
pub mod certificate;
pub mod circles;
pub mod descent;
pub mod family;
pub mod lifting;
pub mod lp_type;
mod minnorm;
pub mod powquad;
pub mod slp;
mod small;

pub use basis::Workspace;
pub use certificate::{verify, Solution, Status};
pub use circles::{solve_circles, CircleFamily, CircleWorkspace};
pub use descent::{solve_descent, solve_descent_into, DescentOptions};
pub use family::{Family, FamilyKind, Frac, Halfspace, OnAffine, RestrictBuf};
pub use lifting::{
    crossing_point_at, solve_lifted, verify_lifted, Level, LiftWorkspace, LiftedCertificate, LiftedFamily,
};
pub use lp_type::{solve, solve_into, solve_reference, solve_reference_into, SolveOptions};
pub use slp::{solve_slp, solve_slp_in, SlpOptions, SlpWorkspace};

/// Largest supported dimension d (fixed-size storage: bases of at most d+1 members, KKT
/// systems of at most 2d+2 unknowns).
pub const MAX_DIM: usize = 6;

/// A family is violated at (x, t) when q(x) > t + VIOLATION_TOL (1 + |t|); a halfspace when
/// (a . x - b) / |a| > VIOLATION_TOL. Also the activity tolerance of the certificate's basis
/// members.
pub const VIOLATION_TOL: f64 = 1e-10;

/// A pivot strictly raises t when t' > t + PIVOT_TOL (1 + |t|).
pub const PIVOT_TOL: f64 = 1e-13;

/// A level pivot (tie move) may lower t by at most LEVEL_TOL (1 + |t|): the slack the proximal
/// tie-break and rounding need; see [`lp_type`].
pub const LEVEL_TOL: f64 = 1e-11;

/// Newton on a KKT system has converged when every scaled residual (constraint values in units
/// of t relative to 1 + |t|, halfspace residuals as distances, stationarity relative to the
/// magnitude of its terms) is below NEWTON_TOL.
pub const NEWTON_TOL: f64 = 1e-13;

/// When Newton stagnates (rounding floor) with every scaled residual below NEWTON_STALL_TOL the
/// point is accepted as converged.
pub const NEWTON_STALL_TOL: f64 = 1e-9;

/// Multipliers (lambda in q units, mu times |a|) above -MULTIPLIER_TOL count as nonnegative.
pub const MULTIPLIER_TOL: f64 = 1e-11;

/// Weight of the proximal tie-break term (PROX_WEIGHT/2) |x - x0|^2 in every subproblem
/// (removed again at convergence, see the module docs).
pub const PROX_WEIGHT: f64 = 1e-10;

/// Span of the automatic floor below max_i q_i(x0), relative to 1 + |max_i q_i(x0)|.
pub const FLOOR_SPAN: f64 = 1.0;

/// Default tolerance of [`verify`] (relative like the others): loose enough for the rounding of
/// gradients of nearly degenerate elements, tight enough to reject a wrong basis.
pub const CERTIFICATE_TOL: f64 = 1e-9;

/// Default seed of the reference driver's permutation.
pub const DEFAULT_SEED: u64 = 0x5eed_0001;
