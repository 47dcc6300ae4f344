//! The constraints of a program besides its families: halfspaces, and at most one convex
//! quadratic bound (an ellipsoid, or a degenerate one: a slab, an elliptic cylinder), member
//! `Wall(hs.len())` of a working set. In Newton's KKT system the bound is one more equality
//! φ = 0 whose row is ∇φ, with ∇²φ times its multiplier added to the Lagrangian's Hessian; in
//! the scans its violation is φ / |∇φ| (a distance to first order).

use super::*;

/// A quadratic bound Q(x) ≤ `level`, Q(x) = xᵀ A x − 2 bᵀ x + c a nonnegative quadratic (A
/// symmetric positive semi-definite, Q ≥ 0 everywhere, as a sum of squared distances to
/// planes is). The solver's constraint function is φ(x) = √Q(x) − √level: the same set, and
/// φ, a norm of an affine map of x plus a constant (√(|R x − s|² + e)), is convex with a
/// gradient of bounded size, where ∇Q vanishes at Q's minimum and Newton on Q = level then
/// drifts towards it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadBound<const D: usize> {
    /// A (symmetric, positive semi-definite).
    pub a: [[f64; D]; D],
    /// b.
    pub b: [f64; D],
    /// c.
    pub c: f64,
    /// The bound on Q (positive).
    pub level: f64,
}

impl<const D: usize> QuadBound<D> {
    /// Q(x).
    #[inline]
    pub fn quadric(&self, x: &[f64; D]) -> f64 {
        let mut s = self.c;
        for i in 0..D {
            let mut ax = 0.0;
            for j in 0..D {
                ax += self.a[i][j] * x[j];
            }
            s += x[i] * ax - 2.0 * self.b[i] * x[i];
        }
        s
    }

    /// ∇Q(x) = 2 (A x − b).
    #[inline]
    fn quadric_grad(&self, x: &[f64; D]) -> [f64; D] {
        std::array::from_fn(|i| {
            let mut ax = 0.0;
            for j in 0..D {
                ax += self.a[i][j] * x[j];
            }
            2.0 * (ax - self.b[i])
        })
    }

    /// φ(x) = √Q(x) − √level (positive: violated).
    #[inline]
    pub fn value(&self, x: &[f64; D]) -> f64 {
        self.quadric(x).max(0.0).sqrt() - self.level.sqrt()
    }

    /// ∇φ(x) = ∇Q / (2 √Q) (zero where Q vanishes).
    #[inline]
    pub fn grad(&self, x: &[f64; D]) -> [f64; D] {
        self.parts(x).1
    }

    /// φ(x) and ∇φ(x) from one evaluation of Q.
    #[inline]
    fn parts(&self, x: &[f64; D]) -> (f64, [f64; D]) {
        let r = self.quadric(x).max(0.0).sqrt();
        let g = self.quadric_grad(x);
        let grad = if r > 0.0 { g.map(|v| v / (2.0 * r)) } else { [0.0; D] };
        (r - self.level.sqrt(), grad)
    }

    /// ∇²φ(x) = A / √Q − ∇Q ∇Qᵀ / (4 Q^{3/2}) (positive semi-definite; zero where Q
    /// vanishes).
    #[inline]
    pub fn hess(&self, x: &[f64; D]) -> [[f64; D]; D] {
        let q = self.quadric(x).max(0.0);
        let r = q.sqrt();
        if !(r > 0.0) {
            return [[0.0; D]; D];
        }
        let g = self.quadric_grad(x);
        std::array::from_fn(|i| std::array::from_fn(|j| self.a[i][j] / r - g[i] * g[j] / (4.0 * q * r)))
    }
}

/// The halfspaces of a solve and its quadratic bound, if any (index `hs.len()`).
#[derive(Clone, Copy)]
pub(super) struct Walls<'a, const D: usize> {
    pub(super) hs: &'a [Halfspace<D>],
    pub(super) quad: Option<&'a QuadBound<D>>,
}

impl<const D: usize> Walls<'_, D> {
    /// Number of constraints.
    #[inline]
    pub(super) fn len(&self) -> usize {
        self.hs.len() + self.quad.is_some() as usize
    }

    /// The bound, when constraint j is it.
    #[inline]
    pub(super) fn quad_at(&self, j: u32) -> Option<&QuadBound<D>> {
        if j as usize == self.hs.len() {
            self.quad
        } else {
            None
        }
    }

    /// Constraint j's gradient at x, its value (positive: violated) and the norm of its
    /// gradient.
    #[inline]
    pub(super) fn at(&self, j: u32, x: &[f64; D]) -> ([f64; D], f64, f64) {
        match self.quad_at(j) {
            Some(q) => {
                let (v, g) = q.parts(x);
                (g, v, dot(g, g).sqrt())
            }
            None => {
                let h = &self.hs[j as usize];
                (h.a, h.violation(x), dot(h.a, h.a).sqrt())
            }
        }
    }

    /// The norm of constraint j's gradient at x.
    #[inline]
    pub(super) fn norm(&self, j: u32, x: &[f64; D]) -> f64 {
        match self.quad_at(j) {
            Some(q) => {
                let g = q.grad(x);
                dot(g, g).sqrt()
            }
            None => {
                let h = &self.hs[j as usize];
                dot(h.a, h.a).sqrt()
            }
        }
    }

    /// Whether constraint j is violated at x beyond the distance `vtol` (to first order for
    /// the bound).
    #[inline]
    pub(super) fn violated(&self, j: u32, x: &[f64; D], vtol: f64) -> bool {
        match self.quad_at(j) {
            Some(q) => {
                let v = q.value(x);
                v > 0.0 && v > vtol * self.norm(j, x)
            }
            None => {
                let h = &self.hs[j as usize];
                h.violation(x) > vtol * dot(h.a, h.a).sqrt()
            }
        }
    }
}
