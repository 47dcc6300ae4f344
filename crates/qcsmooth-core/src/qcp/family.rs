//! Constraint families of a quasi-convex program.

/// Convexity class of a family (what the solver may assume about its sublevel sets).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FamilyKind {
    /// Pseudo-convex: a KKT point is a global minimum.
    PseudoConvex,
    /// Quasi-convex: convex sublevel sets.
    QuasiConvex,
    /// Not quasi-convex: only local methods apply, never the LP-type driver.
    NotQuasiConvex,
}

/// Fractional form q = n / d of a family at a point, with d > 0 on the family's domain, and the
/// first and second derivatives of n and d. The sublevel set {q <= t} is then {n - t d <= 0}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frac<const D: usize> {
    /// Numerator.
    pub n: f64,
    /// Gradient of the numerator.
    pub gn: [f64; D],
    /// Hessian of the numerator.
    pub hn: [[f64; D]; D],
    /// Denominator (> 0 on the domain).
    pub d: f64,
    /// Gradient of the denominator.
    pub gd: [f64; D],
    /// Hessian of the denominator.
    pub hd: [[f64; D]; D],
}

/// A nested convex family kappa(t) = {x : q(x) <= t}, described by its level function q.
///
/// All families of one program report q in one common unit of t. Contract: this trait's
/// existing methods keep their signatures; new methods come with default implementations.
pub trait Family<const D: usize> {
    /// q(x); `f64::INFINITY` outside the family's domain.
    fn value(&self, x: &[f64; D]) -> f64;
    /// Gradient of q at x (x in the domain).
    fn grad(&self, x: &[f64; D]) -> [f64; D];
    /// Hessian of q at x, when cheap to give.
    fn hess(&self, _x: &[f64; D]) -> Option<[[f64; D]; D]> {
        None
    }
    /// Fractional form q = n/d with derivatives, when the family has one.
    fn fractional(&self, _x: &[f64; D]) -> Option<Frac<D>> {
        None
    }
    /// Convexity class.
    fn kind(&self) -> FamilyKind {
        FamilyKind::QuasiConvex
    }
    /// Whether q(x) ≤ `level` fails: `!(value(x) <= level)`, so true outside the domain and
    /// for NaN. A family with a fractional form q = n / d may answer without dividing, as
    /// `!(d > 0 && n <= level d)` (which can differ from the quotient's comparison only by
    /// its rounding).
    fn exceeds(&self, x: &[f64; D], level: f64) -> bool {
        !(self.value(x) <= level)
    }
    /// q(x) and its gradient together, `(value(x), grad(x))`; a family may share work
    /// between the two (a fractional one, its division), so that the value can differ from
    /// [`Family::value`]'s by its rounding.
    fn value_grad(&self, x: &[f64; D]) -> (f64, [f64; D]) {
        (self.value(x), self.grad(x))
    }
}

/// A constant halfspace constraint a . x <= b (kernel of the star, or any linear constraint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Halfspace<const D: usize> {
    /// Outward normal.
    pub a: [f64; D],
    /// Offset.
    pub b: f64,
}

impl<const D: usize> Halfspace<D> {
    /// a . x - b: positive when violated.
    #[inline]
    pub fn violation(&self, x: &[f64; D]) -> f64 {
        let mut s = -self.b;
        for i in 0..D {
            s += self.a[i] * x[i];
        }
        s
    }
}
