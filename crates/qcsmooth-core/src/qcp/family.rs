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
    /// The max of `init` and every family's [`Family::value`] at x (the same fold; families
    /// that share work between neighbours override it, with the same result bit for bit).
    fn max_value(fams: &[Self], x: &[f64; D], init: f64) -> f64
    where
        Self: Sized,
    {
        fams.iter().map(|f| f.value(x)).fold(init, f64::max)
    }
    /// Every family's [`Family::value_grad`] at x into `vals` and `grads` (cleared first),
    /// returning their max; `None` when one is outside its domain or not finite (the buffers
    /// are then unspecified). Families that share work between neighbours in a slice (the
    /// dihedral pieces of one simplex, its facet normals) override it, with the same values
    /// bit for bit.
    fn value_grad_all(
        fams: &[Self],
        x: &[f64; D],
        vals: &mut Vec<f64>,
        grads: &mut Vec<[f64; D]>,
    ) -> Option<f64>
    where
        Self: Sized,
    {
        vals.clear();
        grads.clear();
        let mut m = f64::NEG_INFINITY;
        for f in fams {
            let (v, g) = f.value_grad(x);
            if !v.is_finite() || !g.iter().all(|c| c.is_finite()) {
                return None;
            }
            m = m.max(v);
            vals.push(v);
            grads.push(g);
        }
        Some(m)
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
    /// The halfspace on the affine subspace x = p0 + B s (the columns of B are `basis`, as
    /// in [`OnAffine`]): (Bᵀa)·s ≤ b − a·p0; `None` when it does not depend on s (a ⟂ B).
    pub fn on_affine<const K: usize>(&self, p0: &[f64; D], basis: &[[f64; D]; K]) -> Option<Halfspace<K>> {
        let mut a = [0.0; K];
        for (k, col) in basis.iter().enumerate() {
            for i in 0..D {
                a[k] += self.a[i] * col[i];
            }
        }
        let mut b = self.b;
        for i in 0..D {
            b -= self.a[i] * p0[i];
        }
        a.iter().any(|&c| c != 0.0).then_some(Halfspace { a, b })
    }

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

/// A family restricted to an affine subspace: q(p0 + B s) for s in R^K, with B the D×K matrix
/// whose columns are `basis` (for instance a boundary vertex sliding along its straight
/// segment, K = 1, or within its flat facet, K = 2). The restriction of a quasi-convex family
/// to an affine subspace is quasi-convex, and its fractional form restricts likewise, so the
/// restricted program is LP-type of dimension K+1 with the same solvers and certificates.
#[derive(Clone, Copy, Debug)]
pub struct OnAffine<'a, F, const D: usize, const K: usize> {
    /// The family in the full space.
    pub family: &'a F,
    /// A point of the subspace.
    pub p0: [f64; D],
    /// Directions of the subspace (the columns of B).
    pub basis: [[f64; D]; K],
}

/// Storage for the restrictions of a program's families ([`OnAffine`]), kept from one
/// placement to the next: the families are borrowed for one placement only, so the buffer is
/// stored with the `'static` type and retyped for each use ([`RestrictBuf::take`], then
/// [`RestrictBuf::put`]), keeping its allocation.
#[derive(Debug)]
pub struct RestrictBuf<F: 'static, const D: usize, const K: usize>(Vec<OnAffine<'static, F, D, K>>);

impl<F, const D: usize, const K: usize> Default for RestrictBuf<F, D, K> {
    fn default() -> Self {
        RestrictBuf(Vec::new())
    }
}

/// (A clone is an empty buffer: it holds storage, never families.)
impl<F, const D: usize, const K: usize> Clone for RestrictBuf<F, D, K> {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl<F, const D: usize, const K: usize> RestrictBuf<F, D, K> {
    /// `fams` restricted to p0 + span(`basis`), in the buffer's storage (hand it back with
    /// [`Self::put`]).
    pub fn take<'a>(
        &mut self,
        fams: &'a [F],
        p0: [f64; D],
        basis: [[f64; D]; K],
    ) -> Vec<OnAffine<'a, F, D, K>> {
        let mut v = retype(std::mem::take(&mut self.0));
        v.extend(fams.iter().map(|family| OnAffine { family, p0, basis }));
        v
    }

    /// Keeps the storage of `v` for the next [`Self::take`].
    pub fn put(&mut self, v: Vec<OnAffine<'_, F, D, K>>) {
        self.0 = retype(v);
    }
}

/// `v` emptied, as a vector of `U`: the same allocation when `T` and `U` have one layout (as
/// two lifetimes of one type do: the standard library collects a vector's own iterator in
/// place).
fn retype<T, U>(mut v: Vec<T>) -> Vec<U> {
    v.clear();
    v.into_iter().map(|_| unreachable!("the vector is empty")).collect()
}

impl<F, const D: usize, const K: usize> OnAffine<'_, F, D, K> {
    /// The point p0 + B s of the full space.
    #[inline]
    pub fn lift(&self, s: &[f64; K]) -> [f64; D] {
        let mut x = self.p0;
        for k in 0..K {
            for i in 0..D {
                x[i] += self.basis[k][i] * s[k];
            }
        }
        x
    }
    #[inline]
    fn project(&self, g: &[f64; D]) -> [f64; K] {
        let mut r = [0.0; K];
        for k in 0..K {
            for i in 0..D {
                r[k] += self.basis[k][i] * g[i];
            }
        }
        r
    }
    #[inline]
    fn project2(&self, h: &[[f64; D]; D]) -> [[f64; K]; K] {
        let mut r = [[0.0; K]; K];
        for a in 0..K {
            for b in 0..K {
                let mut s = 0.0;
                for i in 0..D {
                    for j in 0..D {
                        s += self.basis[a][i] * h[i][j] * self.basis[b][j];
                    }
                }
                r[a][b] = s;
            }
        }
        r
    }
}

impl<F: Family<D>, const D: usize, const K: usize> Family<K> for OnAffine<'_, F, D, K> {
    fn value(&self, s: &[f64; K]) -> f64 {
        self.family.value(&self.lift(s))
    }
    fn grad(&self, s: &[f64; K]) -> [f64; K] {
        self.project(&self.family.grad(&self.lift(s)))
    }
    fn hess(&self, s: &[f64; K]) -> Option<[[f64; K]; K]> {
        self.family.hess(&self.lift(s)).map(|h| self.project2(&h))
    }
    fn fractional(&self, s: &[f64; K]) -> Option<Frac<K>> {
        self.family.fractional(&self.lift(s)).map(|f| Frac {
            n: f.n,
            gn: self.project(&f.gn),
            hn: self.project2(&f.hn),
            d: f.d,
            gd: self.project(&f.gd),
            hd: self.project2(&f.hd),
        })
    }
    fn kind(&self) -> FamilyKind {
        self.family.kind()
    }
    fn exceeds(&self, s: &[f64; K], level: f64) -> bool {
        self.family.exceeds(&self.lift(s), level)
    }
    fn value_grad(&self, s: &[f64; K]) -> (f64, [f64; K]) {
        let (v, g) = self.family.value_grad(&self.lift(s));
        (v, self.project(&g))
    }
}
