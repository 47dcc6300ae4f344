//! The pieces as families of the dedicated solver [`crate::qcp::powquad`] beyond the
//! volume-length ones: every piece q = N / L whose denominator is affine (d! V) and whose
//! sublevel sets {N − t L ≤ 0} are convex. Two kinds today, the solid angles' (`min-solid-angle`
//! and `min-interior-solid-angle` in 3D):
//!
//! - a fractional piece with L to the power 1 and a convex numerator (affine, plus a power
//!   p ≥ 1 of a convex quadratic, plus weighted distances): the solid angle at a fixed vertex,
//!   N = w (p·(x − f) + κ |x − f|), and the volume-length ratio;
//! - the solid angle at the moving apex, cot(Ω/2) = den / det: det = L affine, den not convex
//!   but {den − t det ≤ 0} convex where det > 0 (Theorem 4). ∇²N is then indefinite in places;
//!   the solver factorises the whole KKT matrix there.
//!
//! None of these pieces has a finite minimiser of its own (the apex's angle grows towards its
//! opposite face, a fixed vertex's as the apex recedes), so the solver cannot start a solve by
//! itself: it starts from the support that [`SEED_SLP_ITERS`] iterations of the sequential LP
//! method reach from x0 ([`crate::qcp::powquad::solve_powquad_seeded_into`]), most often the
//! optimum's own (on the icosahedral stars of `count_place_tet`, 56 of 60 solves settle from
//! it, at 0.5 pivots and 6 Newton iterations); what it declines goes to the general driver.
//! Starting instead from the worst piece's cell, or from the support of the volume-length
//! optimum, declined or wandered on a third of the stars. Outside a piece's domain its parts
//! are NaN, L included, which the solver reads as outside.

use super::super::Criterion;
use super::pieces::{cross, solid_den_derivs, solid_parts, Shape, SpatialPiece};
use crate::geom::{dot, sub};
use crate::qcp::powquad::{PowQuad, QuotFamily};

/// Iterations (LP solves) of the sequential LP method whose support seeds a solve
/// ([`crate::qcp::powquad::solve_powquad_seeded_into`]): 2 settle 56 of the 60 icosahedral
/// stars (1: 34; 3: 56, 6: 57, each costing more).
pub const SEED_SLP_ITERS: usize = 2;

/// Whether the program's pieces are all of the solver's class and of the criteria it is used
/// for (the solid angles, with the volume-length ratio): see the module docs.
pub fn quotient_program<const D: usize>(pieces: &[SpatialPiece<D>]) -> bool {
    !pieces.is_empty()
        && pieces.iter().all(|p| {
            matches!(
                p.criterion,
                Criterion::MinSolidAngle | Criterion::MinInteriorSolidAngle | Criterion::MinVolumeLength
            ) && p.in_class()
        })
}

fn fixed3<const D: usize>(x: &[f64; D]) -> [f64; 3] {
    [x[0], x[1], x[2]]
}

/// k = ∇ det[f0 − x, f1 − x, f2 − x] = −(f1 − f0) × (f2 − f0).
fn apex_lin_grad<const D: usize>(f: &[[f64; 3]; 3]) -> [f64; D] {
    let c = cross(sub(f[1], f[0]), sub(f[2], f[0]));
    let mut k = [0.0; D];
    for i in 0..3 {
        k[i] = -c[i];
    }
    k
}

impl<const D: usize> QuotFamily<D> for SpatialPiece<D> {
    type Hess = [[f64; D]; D];

    fn in_class(&self) -> bool {
        match &self.shape {
            Shape::Frac(f) => {
                let (qs, al, m, be, pw) = f.quad;
                let quad_ok = qs == 0.0 || (qs > 0.0 && al > 0.0 && be >= 0.0 && pw >= 1.0 && pw.is_finite());
                let finite = f.c0.is_finite()
                    && f.den.1.is_finite()
                    && f.g.iter().chain(f.den.0.iter()).chain(m.iter()).all(|c| c.is_finite());
                f.den.2 == 1.0
                    && quad_ok
                    && finite
                    && f.norms[..f.n_norms].iter().all(|t| t.w >= 0.0 && t.w.is_finite())
                    && dot(f.den.0, f.den.0) > 0.0
            }
            Shape::SolidAtMoving { w, fixed } => {
                D == 3 && *w > 0.0 && w.is_finite() && fixed.iter().flatten().all(|c| c.is_finite())
            }
            _ => false,
        }
    }

    #[inline]
    fn lin_at(&self, x: &[f64; D]) -> f64 {
        match &self.shape {
            Shape::Frac(f) => f.lin(x),
            Shape::SolidAtMoving { fixed, .. } => {
                let xs = fixed3(x);
                let (a, b, c) = (sub(fixed[0], xs), sub(fixed[1], xs), sub(fixed[2], xs));
                dot(a, cross(b, c))
            }
            _ => f64::NAN,
        }
    }

    #[inline]
    fn lin_grad(&self) -> [f64; D] {
        match &self.shape {
            Shape::Frac(f) => f.den.0,
            Shape::SolidAtMoving { fixed, .. } => apex_lin_grad(fixed),
            _ => [0.0; D],
        }
    }

    #[inline]
    fn num_at(&self, x: &[f64; D]) -> f64 {
        match &self.shape {
            Shape::Frac(f) => f.nd(x).map_or(f64::NAN, |(n, _)| n),
            Shape::SolidAtMoving { w, fixed } => {
                solid_parts(fixed, &fixed3(x), false).map_or(f64::NAN, |(_, den, _)| w * den)
            }
            _ => f64::NAN,
        }
    }

    #[inline]
    fn lin_num(&self, x: &[f64; D]) -> (f64, f64) {
        match &self.shape {
            Shape::Frac(f) => match f.nd(x) {
                Some((n, d)) => (d, n),
                None => (f.lin(x), f64::NAN),
            },
            Shape::SolidAtMoving { w, fixed } => match solid_parts(fixed, &fixed3(x), false) {
                Some((num, den, _)) => (num, w * den),
                None => (self.lin_at(x), f64::NAN),
            },
            _ => (f64::NAN, f64::NAN),
        }
    }

    #[inline]
    fn parts(&self, x: &[f64; D], t: f64) -> (f64, f64, [f64; D]) {
        match &self.shape {
            Shape::SolidAtMoving { w, fixed } => {
                let k = apex_lin_grad::<D>(fixed);
                match solid_parts(fixed, &fixed3(x), true) {
                    Some((num, den, Some((gden, _)))) => {
                        let mut g = [0.0; D];
                        for i in 0..3 {
                            g[i] = w * gden[i] - t * k[i];
                        }
                        (num, w * den, g)
                    }
                    _ => (f64::NAN, f64::NAN, [f64::NAN; D]),
                }
            }
            Shape::Frac(f) => {
                let l = f.lin(x);
                if !(l > 0.0) {
                    return (f64::NAN, f64::NAN, [f64::NAN; D]);
                }
                let (n, mut g) = f.num_grad(x);
                for i in 0..D {
                    g[i] -= t * f.den.0[i];
                }
                (l, n, g)
            }
            _ => (f64::NAN, f64::NAN, [f64::NAN; D]),
        }
    }

    #[inline]
    fn parts_hess(&self, x: &[f64; D], t: f64) -> (f64, f64, [f64; D], [[f64; D]; D]) {
        let bad = (f64::NAN, f64::NAN, [f64::NAN; D], [[f64::NAN; D]; D]);
        match &self.shape {
            Shape::Frac(f) => match f.frac(x) {
                Some(fr) => {
                    let mut g = fr.gn;
                    for i in 0..D {
                        g[i] -= t * fr.gd[i];
                    }
                    (fr.d, fr.n, g, fr.hn)
                }
                None => bad,
            },
            Shape::SolidAtMoving { w, fixed } => {
                let k = apex_lin_grad::<D>(fixed);
                match solid_den_derivs(fixed, &fixed3(x)) {
                    Some((num, _, den, gden, hden)) => {
                        let mut g = [0.0; D];
                        let mut h = [[0.0; D]; D];
                        for i in 0..3 {
                            g[i] = w * gden[i] - t * k[i];
                            for j in 0..3 {
                                h[i][j] = w * hden[i][j];
                            }
                        }
                        (num, w * den, g, h)
                    }
                    None => bad,
                }
            }
            _ => bad,
        }
    }

    fn minimiser(&self) -> Option<[f64; D]> {
        match &self.shape {
            Shape::Frac(f)
                if f.c0 == 0.0 && f.g.iter().all(|&c| c == 0.0) && f.n_norms == 0 && f.quad.0 > 0.0 =>
            {
                let (w, alpha, m, beta, p) = f.quad;
                Some(PowQuad { w, alpha, m, beta, p, k: f.den.0, k0: f.den.1 }.min_point())
            }
            _ => None,
        }
    }

    fn grows_at_own_wall(&self) -> bool {
        !matches!(self.shape, Shape::SolidAtMoving { .. })
    }
}
