//! What the solver needs of a family ([`QuotFamily`]), and the volume-length family
//! w (α |x − m|² + β)^p / (k·x + k0): its value, gradient, Hessian and fractional form, and
//! its restriction to an affine subspace.

use super::*;

/// ∇²N of a family at a point, as the solver reads it (entry (i, j)).
pub trait NumHess<const D: usize>: Copy {
    /// The zero matrix (a halfspace's row).
    const ZERO: Self;
    /// Entry (i, j).
    fn entry(&self, i: usize, j: usize) -> f64;
}

/// ∇²N = c1 I + c2 y yᵀ, kept as its factors ([`PowQuad`]'s numerator).
#[derive(Clone, Copy, Debug)]
pub struct RadialHess<const D: usize> {
    c1: f64,
    c2: f64,
    y: [f64; D],
}

impl<const D: usize> NumHess<D> for RadialHess<D> {
    const ZERO: Self = RadialHess { c1: 0.0, c2: 0.0, y: [0.0; D] };
    #[inline(always)]
    fn entry(&self, i: usize, j: usize) -> f64 {
        let v = self.c2 * self.y[i] * self.y[j];
        if i == j {
            v + self.c1
        } else {
            v
        }
    }
}

impl<const D: usize> NumHess<D> for [[f64; D]; D] {
    const ZERO: Self = [[0.0; D]; D];
    #[inline(always)]
    fn entry(&self, i: usize, j: usize) -> f64 {
        self[i][j]
    }
}

/// A family of the solver's class: q = N / L with L(x) = k·x + k0 affine, positive on the
/// family's domain, and every sublevel set {N − t L ≤ 0} convex there (N itself convex for
/// [`PowQuad`]; for the cotangent of the half solid angle at a moving apex only its sublevel
/// sets are, Theorem 4 of the paper). The solver evaluates N, ∇N and ∇²N; a cold solve starts
/// from the worst family's own minimiser, so a program with a family that has none is solved
/// only from a hint.
pub trait QuotFamily<const D: usize>: Family<D> {
    /// ∇²N's representation.
    type Hess: NumHess<D>;
    /// Whether the family is in the class (finite parameters, k ≠ 0).
    fn in_class(&self) -> bool;
    /// L(x).
    fn lin_at(&self, x: &[f64; D]) -> f64;
    /// k = ∇L.
    fn lin_grad(&self) -> [f64; D];
    /// N(x).
    fn num_at(&self, x: &[f64; D]) -> f64;
    /// (L(x), N(x)) together (N unspecified where L ≤ 0).
    #[inline]
    fn lin_num(&self, x: &[f64; D]) -> (f64, f64) {
        (self.lin_at(x), self.num_at(x))
    }
    /// (L, N, ∇N − t k) at x.
    fn parts(&self, x: &[f64; D], t: f64) -> (f64, f64, [f64; D]);
    /// [`QuotFamily::parts`] and ∇²N at x.
    fn parts_hess(&self, x: &[f64; D], t: f64) -> (f64, f64, [f64; D], Self::Hess);
    /// The minimiser of q alone, when it is finite and known in closed form.
    fn minimiser(&self) -> Option<[f64; D]>;
    /// Whether q grows without bound towards L = 0 on the whole wall (so that a halfspace
    /// parallel to that wall is inactive once the family is); false where q may fall there
    /// (the apex's solid angle towards the interior of its opposite face).
    fn grows_at_own_wall(&self) -> bool {
        true
    }
}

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
pub(super) fn pow3(s: f64, p: f64) -> (f64, f64, f64) {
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
    pub(super) fn quad(&self, x: &[f64; D]) -> (f64, [f64; D]) {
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
    pub(super) fn num(&self, x: &[f64; D]) -> f64 {
        let (s, _) = self.quad(x);
        self.w * pow3(s, self.p).0
    }

    /// (N, ∇N, ∇²N) at x.
    #[inline]
    pub(super) fn num_derivs(&self, x: &[f64; D]) -> (f64, [f64; D], [[f64; D]; D]) {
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

impl<const D: usize> QuotFamily<D> for PowQuad<D> {
    type Hess = RadialHess<D>;
    fn in_class(&self) -> bool {
        self.is_valid()
    }
    #[inline]
    fn lin_at(&self, x: &[f64; D]) -> f64 {
        self.lin(x)
    }
    #[inline]
    fn lin_grad(&self) -> [f64; D] {
        self.k
    }
    #[inline]
    fn num_at(&self, x: &[f64; D]) -> f64 {
        self.num(x)
    }
    #[inline]
    fn parts(&self, x: &[f64; D], t: f64) -> (f64, f64, [f64; D]) {
        let (l, _, v, _, _, g) = self.power_parts(x, t);
        (l, self.w * v, g)
    }
    #[inline]
    fn parts_hess(&self, x: &[f64; D], t: f64) -> (f64, f64, [f64; D], RadialHess<D>) {
        let (l, y, v, d2, c1, g) = self.power_parts(x, t);
        let a = 2.0 * self.alpha;
        let c2 = if d2 != 0.0 { self.w * d2 * a * a } else { 0.0 };
        (l, self.w * v, g, RadialHess { c1, c2, y })
    }
    fn minimiser(&self) -> Option<[f64; D]> {
        Some(self.min_point())
    }
}

impl<const D: usize> PowQuad<D> {
    /// What N's value, gradient and Hessian share at (x, t): L(x), the quadratic's gradient
    /// direction y, the power's value v and second derivative, c1 = w (the power)′ 2α and
    /// the gradient of N − t L.
    #[inline]
    fn power_parts(&self, x: &[f64; D], t: f64) -> (f64, [f64; D], f64, f64, f64, [f64; D]) {
        let l = self.lin(x);
        let (s, y) = self.quad(x);
        let (v, d1, d2) = pow3(s, self.p);
        let c1 = self.w * d1 * (2.0 * self.alpha);
        let mut g = [0.0; D];
        for c in 0..D {
            g[c] = c1 * y[c] - t * self.k[c];
        }
        (l, y, v, d2, c1, g)
    }
}
