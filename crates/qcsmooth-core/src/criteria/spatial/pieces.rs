//! The pieces of one simplex of a star, as families of the quasi-convex program (see the
//! table in [`super`]).
//!
//! Most pieces have one fractional form q = N / D: a numerator
//! N(x) = c0 + g·x + q_s (α |x − m|² + β)^p + Σ_j w_j |P_j (x − p_j)| — affine, plus a power
//! of a convex quadratic (edge sums), plus weighted distances to points or affine subspaces
//! (P_j the orthogonal projector onto the complement of the subspace's directions) — convex
//! whenever p ≥ 1 (or p = 1), and a denominator D(x) = (k·x + k0)^r, a power 0 < r ≤ 1 of an
//! affine function (d! V, or V^(2/d) for the mean ratio): concave and positive on the
//! domain. So N − t D is convex for t ≥ 0 and its sublevel set {q ≤ t} convex. Two pieces have
//! no such form and give value and gradient only: the radius of the smallest containing ball
//! (its gradient in x is λ_x (x − o) / R, o the centre and λ_x the barycentric weight of x in
//! the support: the envelope theorem) and the solid angle at the moving vertex (Theorem 4).

use super::super::Criterion;
use crate::geom::{dot, sub};
use crate::qcp::{Family, FamilyKind, Frac};
use crate::quality::simplex as sx;

/// Which part of its simplex a piece measures (for naming certificates).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpatialRole {
    /// The whole simplex (volume, mean ratio, totals, containing radius).
    Cell,
    /// A vertex: 0 the moving one, j + 1 the fixed vertex j (altitudes, solid angles).
    Corner(u8),
    /// The edge from the moving vertex to fixed vertex j.
    Edge(u8),
    /// The facet through the moving vertex opposite fixed vertex j.
    Facet(u8),
    /// The ridge of the fixed facet that misses fixed vertex j (external dihedrals).
    Ridge(u8),
}

/// A weighted distance w |P (x − p)| to a point (P = I) or an affine subspace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormTerm<const D: usize> {
    /// Weight.
    pub w: f64,
    /// A point of the subspace.
    pub p: [f64; D],
    /// Projector onto the orthogonal complement of its directions (`None`: the identity).
    pub proj: Option<[[f64; D]; D]>,
}

/// A fractional piece N / D (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FracPiece<const D: usize> {
    /// Constant of N.
    pub c0: f64,
    /// Linear part of N.
    pub g: [f64; D],
    /// q_s, α, m, β, p of the quadratic term q_s (α |x − m|² + β)^p (q_s = 0: none).
    pub quad: (f64, f64, [f64; D], f64, f64),
    /// The distance terms; only the first `n_norms` are used.
    pub norms: [NormTerm<D>; D],
    /// Number of distance terms.
    pub n_norms: usize,
    /// k, k0, r of the denominator (k·x + k0)^r.
    pub den: ([f64; D], f64, f64),
}

/// The shape of a piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape<const D: usize> {
    /// A fractional piece.
    Frac(FracPiece<D>),
    /// w R(x), R the radius of the smallest ball containing x and the fixed vertices.
    Ball {
        /// Weight (over the reference radius).
        w: f64,
        /// The fixed vertices.
        fixed: [[f64; D]; D],
    },
    /// w / Ω, Ω the fraction of the sphere of the solid angle at x of the simplex
    /// (x, f_0, .., f_(D−1)) of dimension D = 4 or 5 (by quadrature,
    /// [`crate::quality::solid_angle`]); +inf unless k·x + k0 > 0 (the simplex valid).
    SolidAtMovingNd {
        /// Weight (times the regular simplex's fraction).
        w: f64,
        /// The fixed vertices.
        fixed: [[f64; D]; D],
        /// The affine function k·x + k0 = d! V of the simplex.
        k: [f64; D],
        /// Its constant.
        k0: f64,
    },
    /// w cot(Ω/2), Ω the solid angle at x of the tetrahedron (x, f0, f1, f2) with
    /// det[f0 − x, f1 − x, f2 − x] > 0 (3D only).
    SolidAtMoving {
        /// Weight (times tan of the regular half solid angle).
        w: f64,
        /// The fixed vertices, positively ordered.
        fixed: [[f64; 3]; 3],
    },
    /// A dihedral angle at one ridge (not quasi-convex; [`super::local`]).
    Dihedral(super::local::DihedralPiece<D>),
    /// The inverse radius ratio of the simplex (not quasi-convex; [`super::local`]).
    Radius(super::local::RadiusPiece<D>),
}

/// One piece of one simplex of a star program (local frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialPiece<const D: usize> {
    /// Mesh cell.
    pub cell: u32,
    /// Criterion.
    pub criterion: Criterion,
    /// What it measures.
    pub role: SpatialRole,
    /// Its level function.
    pub shape: Shape<D>,
}

const TINY: f64 = 1e-300;

/// (s^p, p s^(p−1), p (p−1) s^(p−2)) for s > 0, with the powers of the tetrahedral criteria
/// (2/3 for the mean ratio's V^(2/3), 3/2 for the volume-length's (Σl²)^(3/2)) by cube and
/// square roots instead of `powf`.
#[inline]
fn pow_parts(s: f64, p: f64) -> (f64, f64, f64) {
    if p == 2.0 / 3.0 {
        let c = crate::geom::cbrt(s);
        let v = c * c;
        (v, (2.0 / 3.0) * v / s, -(2.0 / 9.0) * v / (s * s))
    } else if p == 1.5 {
        let r = s.sqrt();
        (s * r, 1.5 * r, 0.75 / r)
    } else if p == 0.5 {
        let r = s.sqrt();
        (r, 0.5 / r, -0.25 / (r * s))
    } else if p == 2.0 {
        (s * s, 2.0 * s, 2.0)
    } else {
        let v = s.powf(p);
        (v, p * v / s, p * (p - 1.0) * v / (s * s))
    }
}

/// The value and first derivative of [`pow_parts`] (the same operations).
#[inline]
fn pow_parts1(s: f64, p: f64) -> (f64, f64) {
    if p == 2.0 / 3.0 {
        let c = crate::geom::cbrt(s);
        let v = c * c;
        (v, (2.0 / 3.0) * v / s)
    } else if p == 1.5 {
        let r = s.sqrt();
        (s * r, 1.5 * r)
    } else if p == 0.5 {
        let r = s.sqrt();
        (r, 0.5 / r)
    } else if p == 2.0 {
        (s * s, 2.0 * s)
    } else {
        let v = s.powf(p);
        (v, p * v / s)
    }
}

fn apply<const D: usize>(p: &[[f64; D]; D], y: [f64; D]) -> [f64; D] {
    let mut z = [0.0; D];
    for i in 0..D {
        z[i] = dot(p[i], y);
    }
    z
}

impl<const D: usize> FracPiece<D> {
    /// The denominator's affine part k·x + k0.
    #[inline]
    pub(super) fn lin(&self, x: &[f64; D]) -> f64 {
        dot(self.den.0, *x) + self.den.1
    }

    /// (N, D) at x, or `None` outside the domain.
    #[inline]
    pub(super) fn nd(&self, x: &[f64; D]) -> Option<(f64, f64)> {
        let l = self.lin(x);
        if !(l > 0.0) {
            return None;
        }
        let d = if self.den.2 == 1.0 { l } else { pow_parts(l, self.den.2).0 };
        let mut n = self.c0 + dot(self.g, *x);
        let (qs, al, m, be, pw) = self.quad;
        if qs != 0.0 {
            let y = sub(*x, m);
            let s = al * dot(y, y) + be;
            n += qs * if pw == 1.0 { s } else { pow_parts(s.max(0.0), pw).0 };
        }
        for t in &self.norms[..self.n_norms] {
            let y = sub(*x, t.p);
            let z = match &t.proj {
                Some(p) => apply(p, y),
                None => y,
            };
            n += t.w * dot(z, z).sqrt();
        }
        Some((n, d))
    }

    /// The value N / D and its gradient without the Hessians of [`Self::frac`] (bit for bit
    /// what the quotient of `frac`'s form gives: the same operations in the same order).
    #[inline]
    fn value_grad(&self, x: &[f64; D]) -> Option<(f64, [f64; D])> {
        let l = self.lin(x);
        if !(l > 0.0) {
            return None;
        }
        let (k, _, r) = self.den;
        let (d, gd) = if r == 1.0 {
            (l, k)
        } else {
            let (v, g1) = pow_parts1(l, r);
            (v, k.map(|c| g1 * c))
        };
        let (n, gn) = self.num_grad(x);
        let q = n / d;
        let mut g = [0.0; D];
        for i in 0..D {
            g[i] = (gn[i] - q * gd[i]) / d;
        }
        Some((q, g))
    }

    /// The numerator N and its gradient at x (the operations of [`Self::value_grad`], which
    /// uses it).
    #[inline]
    pub(super) fn num_grad(&self, x: &[f64; D]) -> (f64, [f64; D]) {
        let mut n = self.c0 + dot(self.g, *x);
        let mut gn = self.g;
        let (qs, al, m, be, pw) = self.quad;
        if qs != 0.0 {
            let y = sub(*x, m);
            let s = (al * dot(y, y) + be).max(0.0);
            let (v, g1) = if pw == 1.0 { (s, 1.0) } else { pow_parts1(s, pw) };
            n += qs * v;
            for i in 0..D {
                gn[i] += qs * g1 * 2.0 * al * y[i];
            }
        }
        for t in &self.norms[..self.n_norms] {
            let y = sub(*x, t.p);
            let z = match &t.proj {
                Some(p) => apply(p, y),
                None => y,
            };
            let rr = dot(z, z).sqrt();
            n += t.w * rr;
            if rr > TINY {
                for i in 0..D {
                    gn[i] += t.w * z[i] / rr;
                }
            }
        }
        (n, gn)
    }

    /// Whether the piece is (c0 + g·x) / (k·x + k0): no quadratic or distance terms, the
    /// denominator to the power 1.
    #[inline]
    fn is_linear_fractional(&self) -> bool {
        self.n_norms == 0 && self.quad.0 == 0.0 && self.den.2 == 1.0
    }

    /// The value n / d of [`Self::nd`] for a linear-fractional piece (the same operations).
    #[inline]
    fn linear_value(&self, x: &[f64; D]) -> f64 {
        let l = self.lin(x);
        if !(l > 0.0) {
            return f64::INFINITY;
        }
        (self.c0 + dot(self.g, *x)) / l
    }

    /// [`Self::value_grad`] of a linear-fractional piece (the same operations; +inf and a
    /// zero gradient outside the domain, as [`Family::value_grad`] gives).
    #[inline]
    fn linear_value_grad(&self, x: &[f64; D]) -> (f64, [f64; D]) {
        let l = self.lin(x);
        let mut g = [0.0; D];
        if !(l > 0.0) {
            return (f64::INFINITY, g);
        }
        let q = (self.c0 + dot(self.g, *x)) / l;
        for i in 0..D {
            g[i] = (self.g[i] - q * self.den.0[i]) / l;
        }
        (q, g)
    }

    /// The full fractional form.
    pub(super) fn frac(&self, x: &[f64; D]) -> Option<Frac<D>> {
        let l = self.lin(x);
        if !(l > 0.0) {
            return None;
        }
        let (k, _, r) = self.den;
        let mut f = Frac {
            n: self.c0 + dot(self.g, *x),
            gn: self.g,
            hn: [[0.0; D]; D],
            d: 0.0,
            gd: [0.0; D],
            hd: [[0.0; D]; D],
        };
        // Denominator L^r.
        if r == 1.0 {
            f.d = l;
            f.gd = k;
        } else {
            let (v, d1, d2) = pow_parts(l, r);
            f.d = v;
            let (g1, h1) = (d1, d2);
            for i in 0..D {
                f.gd[i] = g1 * k[i];
                for j in 0..D {
                    f.hd[i][j] = h1 * k[i] * k[j];
                }
            }
        }
        let (qs, al, m, be, pw) = self.quad;
        if qs != 0.0 {
            let y = sub(*x, m);
            let s = (al * dot(y, y) + be).max(0.0);
            let (v, g1, h1) = if pw == 1.0 { (s, 1.0, 0.0) } else { pow_parts(s, pw) };
            f.n += qs * v;
            for i in 0..D {
                f.gn[i] += qs * g1 * 2.0 * al * y[i];
                f.hn[i][i] += qs * g1 * 2.0 * al;
                if h1 != 0.0 {
                    for j in 0..D {
                        f.hn[i][j] += qs * h1 * 4.0 * al * al * y[i] * y[j];
                    }
                }
            }
        }
        for t in &self.norms[..self.n_norms] {
            let y = sub(*x, t.p);
            let z = match &t.proj {
                Some(p) => apply(p, y),
                None => y,
            };
            let rr = dot(z, z).sqrt();
            f.n += t.w * rr;
            if rr > TINY {
                for i in 0..D {
                    f.gn[i] += t.w * z[i] / rr;
                    for j in 0..D {
                        let pij = match &t.proj {
                            Some(p) => p[i][j],
                            None => (i == j) as u8 as f64,
                        };
                        f.hn[i][j] += t.w * (pij - z[i] * z[j] / (rr * rr)) / rr;
                    }
                }
            }
        }
        Some(f)
    }
}

/// The pieces as families of `qcp::powquad` (w (α|x − m|² + β)^p / (k·x + k0): the
/// volume-length pieces) into `out`; `false` when some piece is not of that class.
pub fn as_powquad_into<const D: usize>(
    pieces: &[SpatialPiece<D>],
    out: &mut Vec<crate::qcp::powquad::PowQuad<D>>,
) -> bool {
    out.clear();
    for p in pieces {
        let Shape::Frac(f) = &p.shape else {
            return false;
        };
        let (qs, alpha, m, beta, pw) = f.quad;
        if f.c0 != 0.0 || f.g.iter().any(|&c| c != 0.0) || f.n_norms != 0 || f.den.2 != 1.0 || !(pw >= 1.0) {
            return false;
        }
        let q = crate::qcp::powquad::PowQuad { w: qs, alpha, m, beta, p: pw, k: f.den.0, k0: f.den.1 };
        if !q.is_valid() {
            return false;
        }
        out.push(q);
    }
    !out.is_empty()
}

/// The centroid m of the fixed facet's vertices and the constant β of the volume-length
/// numerator: Σ_i |f_i − m|² + Σ_(i<j) |f_i − f_j|² (the edge lengths' sum of squares with
/// the moving vertex at x is D |x − m|² + β).
fn centroid_and_spread<const D: usize>(f: &[[f64; D]]) -> ([f64; D], f64) {
    let mut m = [0.0; D];
    for q in f {
        for i in 0..D {
            m[i] += q[i] / D as f64;
        }
    }
    let mut beta = 0.0;
    for q in f {
        let y = sub(*q, m);
        beta += dot(y, y);
    }
    for i in 0..D {
        for j in i + 1..D {
            let y = sub(f[i], f[j]);
            beta += dot(y, y);
        }
    }
    (m, beta)
}

/// The `min-volume-length` family of one simplex with weight `w` and fixed facet `f` (the
/// moving vertex first, in orientation), pushed directly as a family of the dedicated solver:
/// bit for bit what [`push_pieces`] and then [`as_powquad_into`] give (the same operations),
/// without the piece layout. `false` (nothing pushed) when that family would not be of the
/// solver's class. `(nrm, f0)`: the facet's normal N (the `cross_nd` of f_k − f_0) and N·f_0,
/// which the kernel's wall of the cell shares.
pub fn push_volume_length_family<const D: usize>(
    w: f64,
    f: &[[f64; D]],
    (nrm, f0): ([f64; D], f64),
    out: &mut Vec<crate::qcp::powquad::PowQuad<D>>,
) -> bool {
    use super::reference as r;
    debug_assert_eq!(f.len(), D);
    let fact = sx::factorial(D);
    let (k_lin, k0) = (nrm.map(|c| -c), f0);
    let e = (D * (D + 1) / 2) as f64;
    let (m, beta) = centroid_and_spread(f);
    let q = crate::qcp::powquad::PowQuad {
        w: w * r::volume(D) * e.powf(-(D as f64) / 2.0),
        alpha: D as f64,
        m,
        beta,
        p: D as f64 / 2.0,
        k: k_lin.map(|c| c / fact),
        k0: k0 / fact,
    };
    if !(q.p >= 1.0 && q.is_valid()) {
        return false;
    }
    out.push(q);
    true
}

impl<const D: usize> SpatialPiece<D> {
    fn ball(w: f64, fixed: &[[f64; D]; D], x: &[f64; D]) -> (f64, [f64; D]) {
        let mut q = [[0.0; D]; 8];
        q[0] = *x;
        q[1..=D].copy_from_slice(fixed);
        let (o, r, lam) = sx::containing_ball(&q[..D + 1]);
        let mut g = [0.0; D];
        if r > TINY && lam[0] != 0.0 {
            for i in 0..D {
                g[i] = w * lam[0] * (x[i] - o[i]) / r;
            }
        }
        (w * r, g)
    }

    fn solid(w: f64, f: &[[f64; 3]; 3], x: &[f64; D], want_grad: bool) -> (f64, [f64; D]) {
        let mut g = [0.0; D];
        let Some((num, den, grads)) = solid_parts(f, &[x[0], x[1], x[2]], want_grad) else {
            return (f64::INFINITY, g);
        };
        let q = den / num;
        if let Some((gden, gnum)) = grads {
            for i in 0..3 {
                g[i] = w * (gden[i] - q * gnum[i]) / num;
            }
        }
        (w * q, g)
    }
}

/// The determinant num = det[f0 − x, f1 − x, f2 − x] (> 0, else `None`) and
/// den = L_0 L_1 L_2 + P_01 L_2 + P_02 L_1 + P_12 L_0 of cot(Ω/2) = den / num at x
/// ([`solid_hess`]'s notation), with their gradients when `want_grad`.
#[allow(clippy::type_complexity)]
#[inline]
pub(super) fn solid_parts(
    f: &[[f64; 3]; 3],
    xs: &[f64; 3],
    want_grad: bool,
) -> Option<(f64, f64, Option<([f64; 3], [f64; 3])>)> {
    let (a, b, c) = (sub(f[0], *xs), sub(f[1], *xs), sub(f[2], *xs));
    let bc = cross(b, c);
    let num = dot(a, bc);
    if !(num > 0.0) {
        return None;
    }
    let (la, lb, lc) = (dot(a, a).sqrt(), dot(b, b).sqrt(), dot(c, c).sqrt());
    let (ab, ac, bcd) = (dot(a, b), dot(a, c), dot(b, c));
    let den = la * lb * lc + ab * lc + ac * lb + bcd * la;
    if !want_grad {
        return Some((num, den, None));
    }
    // Both are functions of a = f0 − x etc.: d/dx = −(d/da + d/db + d/dc).
    let (ua, ub, uc) = (scale(a, 1.0 / la), scale(b, 1.0 / lb), scale(c, 1.0 / lc));
    let mut gden = [0.0; 3];
    let mut gnum = [0.0; 3];
    let ca = cross(c, a);
    let abx = cross(a, b);
    for i in 0..3 {
        gden[i] = -(ua[i] * lb * lc
            + la * ub[i] * lc
            + la * lb * uc[i]
            + (a[i] + b[i]) * lc
            + ab * uc[i]
            + (a[i] + c[i]) * lb
            + ac * ub[i]
            + (b[i] + c[i]) * la
            + bcd * ua[i]);
        gnum[i] = -(bc[i] + ca[i] + abx[i]);
    }
    Some((num, den, Some((gden, gnum))))
}

/// The Hessian of w cot(Ω/2) = w den / num at x ([`SpatialPiece::solid`]'s notation): with
/// u_i = f_i − x, L_i = |u_i| and P_ij = u_i·u_j, den = L_0 L_1 L_2 + P_01 L_2 + P_02 L_1 + P_12 L_0
/// and num = det[u_0, u_1, u_2] (affine in x). ∇_x L_i = −u_i / L_i, ∇²L_i = (I − n_i n_iᵀ) / L_i,
/// ∇P_ij = −(u_i + u_j), ∇²P_ij = 2I; and since num is affine,
/// ∇²q = (∇²den − ∇q ∇numᵀ − ∇num ∇qᵀ) / num.
fn solid_hess(w: f64, f: &[[f64; 3]; 3], x: &[f64; 3]) -> Option<[[f64; 3]; 3]> {
    let (num, gnum, den, gden, hden) = solid_den_derivs(f, x)?;
    let q = den / num;
    let gq: [f64; 3] = std::array::from_fn(|r| (gden[r] - q * gnum[r]) / num);
    let h: [[f64; 3]; 3] = std::array::from_fn(|r| {
        std::array::from_fn(|c| w * (hden[r][c] - gq[r] * gnum[c] - gnum[r] * gq[c]) / num)
    });
    h.iter().flatten().all(|v| v.is_finite()).then_some(h)
}

/// num, ∇num, den, ∇den and ∇²den at x ([`solid_hess`]'s notation); `None` unless num > 0
/// and x is apart from the fixed vertices.
#[allow(clippy::type_complexity)]
pub(super) fn solid_den_derivs(
    f: &[[f64; 3]; 3],
    x: &[f64; 3],
) -> Option<(f64, [f64; 3], f64, [f64; 3], [[f64; 3]; 3])> {
    let u = [sub(f[0], *x), sub(f[1], *x), sub(f[2], *x)];
    let num = dot(u[0], cross(u[1], u[2]));
    if !(num > 0.0) {
        return None;
    }
    let l = [dot(u[0], u[0]).sqrt(), dot(u[1], u[1]).sqrt(), dot(u[2], u[2]).sqrt()];
    if !(l[0] > TINY && l[1] > TINY && l[2] > TINY) {
        return None;
    }
    // gradients and Hessians of the lengths
    let gl: [[f64; 3]; 3] = std::array::from_fn(|i| scale(u[i], -1.0 / l[i]));
    let hl: [[[f64; 3]; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|r| std::array::from_fn(|c| ((r == c) as u8 as f64 - gl[i][r] * gl[i][c]) / l[i]))
    });
    let pair = |i: usize, j: usize| dot(u[i], u[j]);
    let gpair = |i: usize, j: usize| -> [f64; 3] { std::array::from_fn(|r| -(u[i][r] + u[j][r])) };
    let mut gden = [0.0; 3];
    let mut hden = [[0.0; 3]; 3];
    // L_0 L_1 L_2
    for r in 0..3 {
        gden[r] += gl[0][r] * l[1] * l[2] + l[0] * gl[1][r] * l[2] + l[0] * l[1] * gl[2][r];
        for c in 0..3 {
            hden[r][c] += l[1] * l[2] * hl[0][r][c]
                + l[0] * l[2] * hl[1][r][c]
                + l[0] * l[1] * hl[2][r][c]
                + l[0] * (gl[1][r] * gl[2][c] + gl[2][r] * gl[1][c])
                + l[1] * (gl[0][r] * gl[2][c] + gl[2][r] * gl[0][c])
                + l[2] * (gl[0][r] * gl[1][c] + gl[1][r] * gl[0][c]);
        }
    }
    // P_ij L_k for (i, j, k) = (0, 1, 2), (0, 2, 1), (1, 2, 0)
    for (i, j, k) in [(0, 1, 2), (0, 2, 1), (1, 2, 0)] {
        let (pv, gp) = (pair(i, j), gpair(i, j));
        for r in 0..3 {
            gden[r] += gp[r] * l[k] + pv * gl[k][r];
            for c in 0..3 {
                hden[r][c] += 2.0 * (r == c) as u8 as f64 * l[k]
                    + pv * hl[k][r][c]
                    + gp[r] * gl[k][c]
                    + gl[k][r] * gp[c];
            }
        }
    }
    let den = l[0] * l[1] * l[2] + pair(0, 1) * l[2] + pair(0, 2) * l[1] + pair(1, 2) * l[0];
    let gnum: [f64; 3] = {
        let (bc, ca, ab) = (cross(u[1], u[2]), cross(u[2], u[0]), cross(u[0], u[1]));
        std::array::from_fn(|r| -(bc[r] + ca[r] + ab[r]))
    };
    Some((num, gnum, den, gden, hden))
}

pub(super) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

impl<const D: usize> SpatialPiece<D> {
    /// [`Family::max_value`], stopping as soon as the max reaches `cap` (then some value
    /// ≥ `cap` is returned; below it, the max bit for bit).
    pub fn max_value_capped(fams: &[Self], x: &[f64; D], init: f64, cap: f64) -> f64 {
        Self::max_value_capped_from(fams, x, init, cap, 0).0
    }

    /// [`Self::max_value_capped`] over the pieces from `from` on, then those before it (the
    /// max does not depend on the order: a piece that reaches the cap at one point often does
    /// at the next); also returns where the run of pieces that raised the max most recently
    /// begins (`from` when none did), for the next call. `from` must be 0 or such a value
    /// (in 3D, the start of a run of `super::local::tet_run`); beyond 3D it is ignored.
    pub fn max_value_capped_from(
        fams: &[Self],
        x: &[f64; D],
        init: f64,
        cap: f64,
        from: usize,
    ) -> (f64, usize) {
        let mut m = init;
        if fams.is_empty() {
            return (m, 0);
        }
        if D == 3 {
            let mut buf = [0.0; 6];
            let from = if from < fams.len() { from } else { 0 };
            let mut arg = from;
            let mut i = from;
            while !(m >= cap) {
                let (v, n) = match super::local::tet_run(&fams[i..]) {
                    Some(run) => (run.eval::<false>(x, &mut buf, &mut []), run.len()),
                    None => {
                        let v = match &fams[i].shape {
                            Shape::Frac(fp) if fp.is_linear_fractional() => fp.linear_value(x),
                            _ => fams[i].value(x),
                        };
                        (v, 1)
                    }
                };
                if v > m {
                    arg = i;
                }
                m = m.max(v);
                i += n;
                if i == fams.len() {
                    i = 0;
                }
                if i == from {
                    break;
                }
            }
            return (m, arg);
        }
        let mut normals = super::local::NormalCache::new();
        for f in fams {
            let v = match &f.shape {
                Shape::Dihedral(p) => normals.value(f.cell, f.criterion, p, x),
                _ => f.value(x),
            };
            m = m.max(v);
            if m >= cap {
                break;
            }
        }
        (m, 0)
    }
}

impl<const D: usize> Family<D> for SpatialPiece<D> {
    fn value(&self, x: &[f64; D]) -> f64 {
        match &self.shape {
            Shape::Frac(f) => match f.nd(x) {
                Some((n, d)) => n / d,
                None => f64::INFINITY,
            },
            Shape::Ball { w, fixed } => Self::ball(*w, fixed, x).0,
            Shape::SolidAtMoving { w, fixed } => Self::solid(*w, fixed, x, false).0,
            Shape::SolidAtMovingNd { .. } => self.value_grad(x).0,
            Shape::Dihedral(p) => p.eval(x, false).0,
            Shape::Radius(p) => p.eval(x, false).0,
        }
    }

    fn grad(&self, x: &[f64; D]) -> [f64; D] {
        self.value_grad(x).1
    }

    fn value_grad(&self, x: &[f64; D]) -> (f64, [f64; D]) {
        match &self.shape {
            Shape::Frac(f) => f.value_grad(x).unwrap_or((f64::INFINITY, [0.0; D])),
            Shape::Ball { w, fixed } => Self::ball(*w, fixed, x),
            Shape::SolidAtMoving { w, fixed } => Self::solid(*w, fixed, x, true),
            Shape::SolidAtMovingNd { w, fixed, k, k0 } => {
                if !(dot(*k, *x) + k0 > 0.0) {
                    return (f64::INFINITY, [0.0; D]);
                }
                match crate::quality::solid_angle::apex_fraction_grad(fixed, x) {
                    Some((om, g)) if om > 0.0 => (w / om, g.map(|c| -w * c / (om * om))),
                    _ => (f64::INFINITY, [0.0; D]),
                }
            }
            Shape::Dihedral(p) => p.eval(x, true),
            Shape::Radius(p) => p.eval(x, true),
        }
    }

    fn max_value(fams: &[Self], x: &[f64; D], init: f64) -> f64 {
        Self::max_value_capped(fams, x, init, f64::INFINITY)
    }

    fn value_grad_all(
        fams: &[Self],
        x: &[f64; D],
        vals: &mut Vec<f64>,
        grads: &mut Vec<[f64; D]>,
    ) -> Option<f64> {
        // (sized once and written in place: no capacity check per piece)
        vals.resize(fams.len(), 0.0);
        grads.resize(fams.len(), [0.0; D]);
        let mut m = f64::NEG_INFINITY;
        if D == 3 {
            // (the dihedral pieces of one tetrahedron together: `local::tet_run`)
            let mut i = 0;
            while i < fams.len() {
                let (v, g, n) = match super::local::tet_run(&fams[i..]) {
                    Some(run) => {
                        let n = run.len();
                        let (vs, gs) = (&mut vals[i..i + n], &mut grads[i..i + n]);
                        let t = run.eval::<true>(x, vs, gs);
                        // (one non-finite value or gradient component makes the sum NaN)
                        let mut z = 0.0;
                        for (v, g) in vs.iter().zip(gs.iter()) {
                            z += v * 0.0 + g[0] * 0.0 + g[1] * 0.0 + g[2] * 0.0;
                        }
                        (t, z, n)
                    }
                    None => {
                        let (v, g) = match &fams[i].shape {
                            Shape::Frac(fp) if fp.is_linear_fractional() => fp.linear_value_grad(x),
                            _ => fams[i].value_grad(x),
                        };
                        vals[i] = v;
                        grads[i] = g;
                        let mut z = v * 0.0;
                        for c in g {
                            z += c * 0.0;
                        }
                        (v, z, 1)
                    }
                };
                if g != 0.0 {
                    return None;
                }
                m = m.max(v);
                i += n;
            }
            return Some(m);
        }
        let mut normals = super::local::NormalCache::new();
        for ((f, vo), go) in fams.iter().zip(vals.iter_mut()).zip(grads.iter_mut()) {
            let (v, g) = match &f.shape {
                Shape::Dihedral(p) => normals.eval(f.cell, f.criterion, p, x),
                _ => f.value_grad(x),
            };
            // (all finite exactly when this sum of zeros is 0: inf · 0 and NaN give NaN)
            let mut z = v * 0.0;
            for c in g {
                z += c * 0.0;
            }
            if z != 0.0 {
                return None;
            }
            m = m.max(v);
            *vo = v;
            *go = g;
        }
        Some(m)
    }

    fn fractional(&self, x: &[f64; D]) -> Option<Frac<D>> {
        match &self.shape {
            Shape::Frac(f) => f.frac(x),
            _ => None,
        }
    }

    fn hess(&self, x: &[f64; D]) -> Option<[[f64; D]; D]> {
        match &self.shape {
            Shape::SolidAtMoving { w, fixed } if D == 3 => {
                let h3 = solid_hess(*w, fixed, &[x[0], x[1], x[2]])?;
                let mut h = [[0.0; D]; D];
                for r in 0..3 {
                    h[r][..3].copy_from_slice(&h3[r]);
                }
                Some(h)
            }
            _ => None,
        }
    }

    fn exceeds(&self, x: &[f64; D], level: f64) -> bool {
        match &self.shape {
            Shape::Frac(f) => match f.nd(x) {
                Some((n, d)) => !(n <= level * d),
                None => true,
            },
            _ => !(self.value(x) <= level),
        }
    }

    fn kind(&self) -> FamilyKind {
        match self.shape {
            Shape::Dihedral(_) | Shape::Radius(_) => FamilyKind::NotQuasiConvex,
            _ => FamilyKind::QuasiConvex,
        }
    }
}

/// The orthogonal projector onto the complement of the span of `dirs` (modified Gram–Schmidt,
/// twice); directions that are dependent to rounding are dropped.
pub fn complement_projector<const D: usize>(dirs: &[[f64; D]]) -> [[f64; D]; D] {
    let mut basis: [[f64; D]; 8] = [[0.0; D]; 8];
    let mut k = 0;
    for v in dirs {
        let scale = dot(*v, *v).sqrt();
        let mut u = *v;
        for _ in 0..2 {
            for b in &basis[..k] {
                let c = dot(u, *b);
                for i in 0..D {
                    u[i] -= c * b[i];
                }
            }
        }
        let n = dot(u, u).sqrt();
        if n > 1e-12 * scale && n > 0.0 {
            basis[k] = u.map(|c| c / n);
            k += 1;
        }
    }
    let mut p = [[0.0; D]; D];
    for i in 0..D {
        p[i][i] = 1.0;
        for b in &basis[..k] {
            for j in 0..D {
                p[i][j] -= b[i] * b[j];
            }
        }
    }
    p
}

/// The fixed points `f` but `f[j]` (in order, their count) and the projector onto the
/// orthogonal complement of their affine hull's directions.
fn all_but<const D: usize>(f: &[[f64; D]], j: usize) -> ([[f64; D]; 8], usize, [[f64; D]; D]) {
    let mut pts = [[0.0; D]; 8];
    let mut m = 0;
    for (i, q) in f.iter().enumerate() {
        if i != j {
            pts[m] = *q;
            m += 1;
        }
    }
    let mut ds = [[0.0; D]; 8];
    for i in 1..m {
        ds[i - 1] = sub(pts[i], pts[0]);
    }
    (pts, m, complement_projector(&ds[..m - 1]))
}

/// Builds the pieces of criterion `crit` (weight `w`) for the simplex of cell `cell` with the
/// moving vertex and the fixed vertices `f` (local frame, ordered so that
/// F(x) = det[f_1 − x, …, f_d − x] > 0 on the valid side), reference length `hc` (local
/// units). x-independent parts (fixed edges and facets) raise `floor`.
pub fn push_pieces<const D: usize>(
    crit: Criterion,
    w: f64,
    f: &[[f64; D]],
    hc: f64,
    cell: u32,
    out: &mut Vec<SpatialPiece<D>>,
    floor: &mut f64,
) {
    use super::reference as r;
    use Criterion as C;
    debug_assert_eq!(f.len(), D);
    let d = D as i32;
    let fact = sx::factorial(D);
    // F(x) = N·(f_1 − x): gradient −N, constant N·f_1.
    let mut dirs = [[0.0; D]; 8];
    for k in 1..D {
        dirs[k - 1] = sub(f[k], f[0]);
    }
    let nrm = sx::cross_nd::<D>(&dirs[..D - 1]);
    let (k_lin, k0) = (nrm.map(|c| -c), dot(nrm, f[0]));
    let vol_den = (k_lin, k0, 1.0);
    let zero_norm = NormTerm { w: 0.0, p: [0.0; D], proj: None };
    let frac = |c0: f64, g: [f64; D], den: ([f64; D], f64, f64)| FracPiece {
        c0,
        g,
        quad: (0.0, 0.0, [0.0; D], 0.0, 1.0),
        norms: [zero_norm; D],
        n_norms: 0,
        den,
    };
    let constant_den = ([0.0; D], 1.0, 1.0);
    let piece = |role: SpatialRole, fp: FracPiece<D>| SpatialPiece {
        cell,
        criterion: crit,
        role,
        shape: Shape::Frac(fp),
    };
    // The facet through x opposite fixed vertex j: its fixed points are f but f_j; its measure
    // is meas_{d−2}(those) dist(x, their hull) / (d − 1).
    let facet_term = |j: usize, weight: f64| -> NormTerm<D> {
        let (pts, m, proj) = all_but(f, j);
        let base = sx::measure_of(&pts[..m]);
        NormTerm { w: weight * base / (D - 1) as f64, p: pts[0], proj: Some(proj) }
    };
    let fixed_facet = sx::measure_of(f);
    let a_h = r::volume(D - 1) * hc.powi(d - 1);
    match crit {
        C::MinVolume => {
            out.push(piece(SpatialRole::Cell, frac(w * r::volume(D) * hc.powi(d) * fact, [0.0; D], vol_den)));
        }
        C::MaxVolume => {
            let s = w / (fact * r::volume(D) * hc.powi(d));
            out.push(piece(SpatialRole::Cell, frac(s * k0, k_lin.map(|c| s * c), constant_den)));
        }
        C::MinAltitude => {
            let hh = r::altitude(D) * hc;
            // At x: H_h |fixed facet| (d−1)! / F(x).
            out.push(piece(
                SpatialRole::Corner(0),
                frac(w * hh * fixed_facet * sx::factorial(D - 1), [0.0; D], vol_den),
            ));
            // At f_j: H_h |facet_j(x)| (d−1)! / F(x).
            for j in 0..D {
                let mut fp = frac(0.0, [0.0; D], vol_den);
                fp.norms[0] = facet_term(j, w * hh * sx::factorial(D - 1));
                fp.n_norms = 1;
                out.push(piece(SpatialRole::Corner(j as u8 + 1), fp));
            }
        }
        C::MaxExternalAltitude => {
            // d V / |fixed facet| / H_h = F(x) / ((d−1)! |fixed facet| H_h).
            let s = w / (sx::factorial(D - 1) * fixed_facet * r::altitude(D) * hc);
            out.push(piece(SpatialRole::Corner(0), frac(s * k0, k_lin.map(|c| s * c), constant_den)));
        }
        C::MaxEdge => {
            for (j, q) in f.iter().enumerate() {
                let mut fp = frac(0.0, [0.0; D], constant_den);
                fp.norms[0] = NormTerm { w: w / hc, p: *q, proj: None };
                fp.n_norms = 1;
                out.push(piece(SpatialRole::Edge(j as u8), fp));
            }
            for i in 0..D {
                for j in i + 1..D {
                    *floor = floor.max(w * crate::geom::dist(f[i], f[j]) / hc);
                }
            }
        }
        C::MaxFaceArea => {
            for j in 0..D {
                let mut fp = frac(0.0, [0.0; D], constant_den);
                fp.norms[0] = facet_term(j, w / a_h);
                fp.n_norms = 1;
                out.push(piece(SpatialRole::Facet(j as u8), fp));
            }
            *floor = floor.max(w * fixed_facet / a_h);
        }
        // `min-total-edge-length` per cell (placed by [`crate::criteria::weber`] instead).
        C::MaxTotalEdgeLength | C::MinTotalEdgeLength => {
            let s = w / ((D * (D + 1) / 2) as f64 * hc);
            let mut fixed_sum = 0.0;
            for i in 0..D {
                for j in i + 1..D {
                    fixed_sum += crate::geom::dist(f[i], f[j]);
                }
            }
            let mut fp = frac(s * fixed_sum, [0.0; D], constant_den);
            for (j, q) in f.iter().enumerate() {
                fp.norms[j] = NormTerm { w: s, p: *q, proj: None };
            }
            fp.n_norms = D;
            out.push(piece(SpatialRole::Cell, fp));
        }
        C::MaxTotalFaceArea => {
            let s = w / ((D + 1) as f64 * a_h);
            let mut fp = frac(s * fixed_facet, [0.0; D], constant_den);
            for j in 0..D {
                fp.norms[j] = facet_term(j, s);
            }
            fp.n_norms = D;
            out.push(piece(SpatialRole::Cell, fp));
        }
        C::MaxContainingRadius => {
            let mut fixed = [[0.0; D]; D];
            fixed.copy_from_slice(f);
            let w = w / (r::circumradius(D) * hc);
            out.push(SpatialPiece {
                cell,
                criterion: crit,
                role: SpatialRole::Cell,
                shape: Shape::Ball { w, fixed },
            });
        }
        C::MinExternalDihedral | C::MaxExternalDihedral => {
            // The ridge of the fixed facet missing f_j; u = the component of f_j − a0
            // orthogonal to the ridge: cot θ = u·(x − a0) (d−2)! |ridge| / F(x).
            for j in 0..D {
                // a0, u and the ridge's measure.
                let (a0, u, ridge) = if D == 3 {
                    // Closed form: the ridge is the edge a0 b, u = d − (d·e / e·e) e with
                    // e = b − a0, d = f_j − a0 (as the projector's, to rounding).
                    let (a, b) = match j {
                        0 => (f[1], f[2]),
                        1 => (f[0], f[2]),
                        _ => (f[0], f[1]),
                    };
                    let e = sub(b, a);
                    let mut u = sub(f[j], a);
                    let ee = dot(e, e);
                    if ee > 0.0 {
                        let c = dot(u, e) / ee;
                        for i in 0..D {
                            u[i] -= c * e[i];
                        }
                    }
                    (a, u, ee.sqrt())
                } else {
                    let (pts, m, pr) = all_but(f, j);
                    (pts[0], apply(&pr, sub(f[j], pts[0])), sx::measure_of(&pts[..m]))
                };
                let kk = sx::factorial(D - 2) * ridge / r::cot_dihedral(D);
                let fp = if crit == C::MinExternalDihedral {
                    frac(-w * kk * dot(u, a0), u.map(|c| w * kk * c), vol_den)
                } else {
                    // 2 − cot/cot_reg = (2 F(x) − kk u·(x − a0)) / F(x).
                    let mut g = [0.0; D];
                    for i in 0..D {
                        g[i] = w * (2.0 * k_lin[i] - kk * u[i]);
                    }
                    frac(w * (2.0 * k0 + kk * dot(u, a0)), g, vol_den)
                };
                out.push(piece(SpatialRole::Ridge(j as u8), fp));
            }
        }
        C::MinInteriorSolidAngle if D > 3 => {
            let mut fixed = [[0.0; D]; D];
            fixed.copy_from_slice(f);
            out.push(SpatialPiece {
                cell,
                criterion: crit,
                role: SpatialRole::Corner(0),
                shape: Shape::SolidAtMovingNd {
                    w: w * crate::quality::solid_angle::regular_fraction(D),
                    fixed,
                    k: k_lin,
                    k0,
                },
            });
        }
        C::MinSolidAngle | C::MinInteriorSolidAngle => {
            // 3D (`Criterion::applies_to_dim`).
            let tw = w * r::TAN_HALF_SOLID_3;
            let f3 = |q: [f64; D]| [q[0], q[1], q[2]];
            out.push(SpatialPiece {
                cell,
                criterion: crit,
                role: SpatialRole::Corner(0),
                shape: Shape::SolidAtMoving { w: tw, fixed: [f3(f[0]), f3(f[1]), f3(f[2])] },
            });
            if crit == C::MinSolidAngle {
                for j in 0..3 {
                    let (a, b) = (sub(f[(j + 1) % 3], f[j]), sub(f[(j + 2) % 3], f[j]));
                    let (la, lb) = (dot(a, a).sqrt(), dot(b, b).sqrt());
                    let kappa = la * lb + dot(a, b);
                    let mut pv = [0.0; D];
                    for i in 0..D {
                        pv[i] = lb * a[i] + la * b[i];
                    }
                    let mut fp = frac(-tw * dot(pv, f[j]), pv.map(|c| tw * c), vol_den);
                    fp.norms[0] = NormTerm { w: tw * kappa, p: f[j], proj: None };
                    fp.n_norms = 1;
                    out.push(piece(SpatialRole::Corner(j as u8 + 1), fp));
                }
            }
        }
        C::MinMeanRatio | C::MinVolumeLength => {
            let e = (D * (D + 1) / 2) as f64;
            let (m, beta) = centroid_and_spread(f);
            let kv = (k_lin.map(|c| c / fact), k0 / fact);
            let fp = if crit == C::MinMeanRatio {
                let mut fp = frac(0.0, [0.0; D], (kv.0, kv.1, 2.0 / D as f64));
                fp.quad = (w * r::volume(D).powf(2.0 / D as f64) / e, D as f64, m, beta, 1.0);
                fp
            } else {
                let mut fp = frac(0.0, [0.0; D], (kv.0, kv.1, 1.0));
                fp.quad = (w * r::volume(D) * e.powf(-(D as f64) / 2.0), D as f64, m, beta, D as f64 / 2.0);
                fp
            };
            out.push(piece(SpatialRole::Cell, fp));
        }
        // Local spatial criteria (not quasi-convex).
        C::MinDihedral | C::MinSineDihedral | C::MaxDihedral | C::MinRadiusRatio => {
            super::local::push_local_pieces(crit, w, f, hc, cell, out, floor)
        }
        // Planar criteria never reach a simplex mesh (`Spec::parse` refuses them).
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::SplitMix64;

    /// The analytic Hessian of the solid-angle piece at the moving vertex against central
    /// differences of its analytic gradient, on random valid tetrahedra.
    #[test]
    fn solid_hessian_matches_differences_of_the_gradient() {
        let mut rng = SplitMix64(17);
        let mut checked = 0;
        while checked < 200 {
            let f: [[f64; 3]; 3] = std::array::from_fn(|_| std::array::from_fn(|_| rng.uniform(-1.0, 1.0)));
            let x: [f64; 3] = std::array::from_fn(|_| rng.uniform(-0.5, 0.5));
            let u = [sub(f[0], x), sub(f[1], x), sub(f[2], x)];
            let num = dot(u[0], cross(u[1], u[2]));
            if num < 0.05 {
                continue;
            }
            let p = SpatialPiece::<3> {
                cell: 0,
                criterion: Criterion::MinSolidAngle,
                role: SpatialRole::Corner(0),
                shape: Shape::SolidAtMoving { w: 0.7, fixed: f },
            };
            let h = p.hess(&x).expect("valid tetrahedron");
            let e = 1e-6;
            let mut scale: f64 = 1.0;
            let mut err: f64 = 0.0;
            for c in 0..3 {
                let (mut xp, mut xn) = (x, x);
                xp[c] += e;
                xn[c] -= e;
                let (gp, gn) = (p.grad(&xp), p.grad(&xn));
                for r in 0..3 {
                    let fd = (gp[r] - gn[r]) / (2.0 * e);
                    scale = scale.max(fd.abs());
                    err = err.max((fd - h[r][c]).abs());
                }
            }
            assert!(err <= 1e-5 * scale, "Hessian off by {err} (scale {scale})");
            // symmetric
            for r in 0..3 {
                for c in 0..3 {
                    assert!((h[r][c] - h[c][r]).abs() <= 1e-12 * scale);
                }
            }
            checked += 1;
        }
    }
}
