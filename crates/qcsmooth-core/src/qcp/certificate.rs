//! The optimality certificate of a quasi-convex program and its independent check.
//!
//! At an optimum (x*, t*) of `min t s.t. q_i(x) <= t, a_j . x <= b_j` the KKT conditions read
//! `sum_i lambda_i grad q_i(x*) + sum_j mu_j a_j = 0` with `lambda >= 0`, `sum lambda = 1`,
//! `mu >= 0`, every basis member active (q_i(x*) = t*) and every active halfspace tight. For
//! quasi-convex families with nonzero gradients at x* these conditions imply global optimality
//! (if some feasible x' had max q_i(x') < t*, quasi-convexity would give
//! grad q_i(x*) . (x' - x*) < 0 for every active i, and a_j . (x' - x*) <= 0 for every tight j,
//! contradicting stationarity). [`verify`] checks all of this from scratch: it evaluates the
//! families itself and trusts nothing but the indices.

use super::{Family, Halfspace, CERTIFICATE_TOL};
use crate::geom::{dot, norm};

/// Outcome of a solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// A verified pivot sequence ended with no violated constraint: (x, t) is the optimum and
    /// the certificate holds.
    Optimal,
    /// The solver could not certify an optimum; `x` is the best verified feasible point met
    /// (inside every halfspace) and `t = max_i q_i(x)`; the multipliers are not a certificate.
    Approximate,
}

/// Result of a solve: the point, its level and the KKT certificate.
///
/// Invariants (checked by [`verify`] for `Optimal` results): `basis.len() == lambda.len()`,
/// `active_halfspaces.len() == mu.len()`, `t == max_i q_i(x)` up to rounding.
#[derive(Debug, PartialEq)]
pub struct Solution<const D: usize> {
    /// Optimal or approximate.
    pub status: Status,
    /// The optimal level: max_i q_i(x) at the returned point.
    pub t: f64,
    /// The optimal point.
    pub x: [f64; D],
    /// Family ids of the final basis (at most D+1), ascending.
    pub basis: Vec<usize>,
    /// Halfspace ids tight at x (part of the support), ascending.
    pub active_halfspaces: Vec<usize>,
    /// Multipliers of `basis` in units of q (sum 1, nonnegative).
    pub lambda: Vec<f64>,
    /// Multipliers of `active_halfspaces` (nonnegative).
    pub mu: Vec<f64>,
    /// Accepted pivots (for the descent method: iterations).
    pub pivots: usize,
    /// Basis computations (Newton solves on KKT systems of small subsets; for the descent
    /// method: direction-finding subproblems).
    pub basis_calls: usize,
}

impl<const D: usize> Clone for Solution<D> {
    fn clone(&self) -> Self {
        Solution {
            status: self.status,
            t: self.t,
            x: self.x,
            basis: self.basis.clone(),
            active_halfspaces: self.active_halfspaces.clone(),
            lambda: self.lambda.clone(),
            mu: self.mu.clone(),
            pivots: self.pivots,
            basis_calls: self.basis_calls,
        }
    }

    /// Field by field, the vectors' storage reused (no allocation once warm).
    fn clone_from(&mut self, o: &Self) {
        self.status = o.status;
        self.t = o.t;
        self.x = o.x;
        self.basis.clone_from(&o.basis);
        self.active_halfspaces.clone_from(&o.active_halfspaces);
        self.lambda.clone_from(&o.lambda);
        self.mu.clone_from(&o.mu);
        self.pivots = o.pivots;
        self.basis_calls = o.basis_calls;
    }
}

impl<const D: usize> Solution<D> {
    /// Sets the support of a local method's final point, (family id, multiplier) and (halfspace
    /// id, multiplier) in any order: sorted by id into `basis` / `lambda` and
    /// `active_halfspaces` / `mu`; `Optimal` when the method ended `stationary` with a
    /// nonempty basis, else `Approximate`.
    pub(crate) fn set_support(
        &mut self,
        fam: &mut [(usize, f64)],
        wal: &mut [(usize, f64)],
        stationary: bool,
    ) {
        fam.sort_by_key(|e| e.0);
        wal.sort_by_key(|e| e.0);
        self.basis.clear();
        self.lambda.clear();
        self.active_halfspaces.clear();
        self.mu.clear();
        self.basis.extend(fam.iter().map(|e| e.0));
        self.lambda.extend(fam.iter().map(|e| e.1));
        self.active_halfspaces.extend(wal.iter().map(|e| e.0));
        self.mu.extend(wal.iter().map(|e| e.1));
        self.status =
            if stationary && !self.basis.is_empty() { Status::Optimal } else { Status::Approximate };
    }

    /// [`Solution::empty`] in place, keeping the vectors' storage (no allocation once warm).
    pub fn reset(&mut self, x: [f64; D]) {
        self.status = Status::Approximate;
        self.t = f64::INFINITY;
        self.x = x;
        self.basis.clear();
        self.active_halfspaces.clear();
        self.lambda.clear();
        self.mu.clear();
        self.pivots = 0;
        self.basis_calls = 0;
    }

    /// An empty solution at x (status Approximate, t = +inf), ready to be filled.
    pub fn empty(x: [f64; D]) -> Self {
        Solution {
            status: Status::Approximate,
            t: f64::INFINITY,
            x,
            basis: Vec::new(),
            active_halfspaces: Vec::new(),
            lambda: Vec::new(),
            mu: Vec::new(),
            pivots: 0,
            basis_calls: 0,
        }
    }
}

/// Checks the certificate of `sol` against the families and halfspaces, with relative
/// tolerance `tol` (use [`CERTIFICATE_TOL`]):
///
/// 1. x is finite and every halfspace holds: (a . x - b) / |a| <= tol;
/// 2. every q_i(x) <= t + tol (1 + |t|) ([`Family::exceeds`]) and each basis member is active
///    within the same tolerance, so that t = max_i q_i(x) within it;
/// 3. lambda_i >= -tol, |sum lambda - 1| <= tol, mu_j >= -tol, each active halfspace tight
///    within tol (as a distance);
/// 4. the scaled stationarity residual
///    |sum lambda_i grad q_i(x) + sum mu_j a_j| / max(1, sum |lambda_i grad q_i| + sum |mu_j a_j|)
///    is at most tol.
///
/// Returns a one-line message naming the first failed condition.
pub fn verify<const D: usize, F: Family<D>>(
    families: &[F],
    halfspaces: &[Halfspace<D>],
    sol: &Solution<D>,
    tol: f64,
) -> Result<(), String> {
    let tol = if tol.is_finite() && tol > 0.0 { tol } else { CERTIFICATE_TOL };
    let x = &sol.x;
    if !x.iter().all(|v| v.is_finite()) {
        return Err("certificate: x is not finite".into());
    }
    if !sol.t.is_finite() {
        return Err(format!("certificate: t = {} is not finite", sol.t));
    }
    if sol.basis.len() != sol.lambda.len() {
        return Err(format!(
            "certificate: {} basis members but {} multipliers",
            sol.basis.len(),
            sol.lambda.len()
        ));
    }
    if sol.active_halfspaces.len() != sol.mu.len() {
        return Err(format!(
            "certificate: {} active halfspaces but {} multipliers",
            sol.active_halfspaces.len(),
            sol.mu.len()
        ));
    }
    if sol.basis.is_empty() {
        return Err("certificate: empty basis".into());
    }
    // 1. halfspaces
    for (j, h) in halfspaces.iter().enumerate() {
        let raw = h.violation(x);
        // (Inside: a distance of at most 0 whatever the normal's length.)
        if raw <= 0.0 {
            continue;
        }
        let v = raw / norm(h.a).max(f64::MIN_POSITIVE);
        if !(v <= tol) {
            return Err(format!("certificate: halfspace {j} violated by {v:.3e}"));
        }
    }
    // 2. level: no family above t (each tested by `Family::exceeds`, which for fractional
    // families needs no division); that the largest is not below t follows from the active
    // basis members checked next.
    let scale_t = 1.0 + sol.t.abs();
    let level = sol.t + tol * scale_t;
    for (i, f) in families.iter().enumerate() {
        if f.exceeds(x, level) {
            let q = f.value(x);
            if q.is_nan() {
                return Err(format!("certificate: family {i} is NaN at x"));
            }
            return Err(format!("certificate: family {i} has q = {q} at x, above t = {}", sol.t));
        }
    }
    let mut lsum = 0.0;
    let mut resid = [0.0; D];
    let mut mag = 0.0;
    for (k, &i) in sol.basis.iter().enumerate() {
        let f = families.get(i).ok_or_else(|| format!("certificate: basis member {i} out of range"))?;
        let (q, g) = f.value_grad(x);
        if !((q - sol.t).abs() <= tol * scale_t) {
            return Err(format!("certificate: basis member {i} inactive (q = {q}, t = {})", sol.t));
        }
        let l = sol.lambda[k];
        if !(l >= -tol) {
            return Err(format!("certificate: lambda of family {i} is negative ({l:.3e})"));
        }
        lsum += l;
        if !g.iter().all(|v| v.is_finite()) {
            return Err(format!("certificate: gradient of family {i} is not finite"));
        }
        for r in 0..D {
            resid[r] += l * g[r];
        }
        mag += l.abs() * norm(g);
    }
    if !((lsum - 1.0).abs() <= tol) {
        return Err(format!("certificate: sum of lambda is {lsum}, not 1"));
    }
    // 3. halfspace multipliers
    for (k, &j) in sol.active_halfspaces.iter().enumerate() {
        let h = halfspaces.get(j).ok_or_else(|| format!("certificate: active halfspace {j} out of range"))?;
        let m = sol.mu[k];
        let na = norm(h.a);
        if !(m * na >= -tol) {
            return Err(format!("certificate: mu of halfspace {j} is negative ({m:.3e})"));
        }
        let gap = h.violation(x).abs() / na.max(f64::MIN_POSITIVE);
        if !(gap <= tol) {
            return Err(format!("certificate: halfspace {j} listed active but slack {gap:.3e}"));
        }
        for r in 0..D {
            resid[r] += m * h.a[r];
        }
        mag += m.abs() * na;
    }
    // 4. stationarity (compared on squares; the root only for the message)
    let (r2, lim) = (dot(resid, resid), tol * mag.max(1.0));
    if !(r2 <= lim * lim) {
        let res = r2.sqrt() / mag.max(1.0);
        if !(res <= tol) {
            return Err(format!("certificate: stationarity residual {res:.3e} exceeds {tol:.1e}"));
        }
    }
    Ok(())
}
