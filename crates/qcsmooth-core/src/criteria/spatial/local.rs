//! The simplex criteria that are not quasi-convex, placed by a local method: `min-dihedral`,
//! `min-sine-dihedral`, `max-dihedral` and `min-radius-ratio` (paper, section 7: "other
//! quality measures").
//!
//! # Geometry
//!
//! For the moving vertex x and fixed vertices f_1, …, f_d of one simplex, let N_k(x) be the
//! outward normal of the facet opposite vertex k, of length (d−1)! times its measure, and
//! F(x) = d! V(x) > 0 on the valid side. Every N_k is *affine* in x (a generalised cross
//! product of d−1 edge vectors, at most one of which involves x, after subtracting), and so
//! is F. The dihedral angle θ_rs at the ridge shared by facets r and s satisfies
//!
//! - cos θ_rs = −N_r·N_s / (|N_r| |N_s|),
//! - sin θ_rs = (d−2)! F R_rs / (|N_r| |N_s|), R_rs the (d−2)-measure of the ridge,
//! - so cot θ_rs = −N_r·N_s / ((d−2)! F R_rs).
//!
//! | criterion | pieces of one simplex | badness (1 on the regular simplex) |
//! |---|---|---|
//! | `min-dihedral` | every ridge (d(d+1)/2) | cot θ / cot θ_reg |
//! | `max-dihedral` | every ridge | 2 − cot θ / cot θ_reg |
//! | `min-sine-dihedral` | every ridge | sin θ_reg / sin θ |
//! | `min-radius-ratio` | the cell | R / (d r) = R Σ_k A_k / (d² V), R the circumradius |
//!
//! (θ_reg = arccos(1/d).) The ridges of the fixed facet (those that miss x) are the external
//! dihedrals of [`super::pieces`]: −N_0·N_j is then affine in x and R constant, so cot θ is
//! linear-fractional and those pieces of `min-dihedral` and `max-dihedral` reuse the
//! quasi-convex fractional forms. The other ridges pass through x.
//!
//! In 3D the normals are built in closed form, N_i(x) = n0 + e × x (M = `[e]×` exactly), and
//! the sequential LP evaluates a tetrahedron's dihedral pieces in one pass (`tet_run`: F and
//! each normal once, Mᵀ u = u × e), with the values and gradients of the per-piece evaluation
//! bit for bit; beyond 3D the normals come from sampling the facet normal (an affine map) and
//! a cache shares them between the pieces of one simplex.
//!
//! # Why they are not quasi-convex
//!
//! - At a ridge through x (in 3D the edge from x to a fixed vertex f, with the two other fixed
//!   vertices a and b), θ is the angle between the half-planes through the line xf towards a
//!   and towards b: it depends on the direction of x − f only, so {θ ≥ α} is a cone with apex
//!   f. Its cross-section (directions u) misses a band about the great circle of the plane
//!   fab, where a and b project onto u⊥ on the same side of the line (θ near 0), and such a
//!   cone is not convex. (At the ridges of the fixed facet the regions are halfspaces: the
//!   external dihedrals are quasi-convex.)
//! - The sine: {sin θ ≥ s} = {arcsin s ≤ θ ≤ π − arcsin s}. At the ridges of the fixed facet
//!   that is |cot θ| ≤ c, two halfspaces (convex); at the ridges through x the cones above
//!   return, from both sides.
//! - The circumradius of the simplex (x, a, b, c) (3D): x lies on exactly one sphere of the
//!   pencil through the circle abc, of radius √(r² + z²) with z the height of its centre on the
//!   circle's axis, so {R ≤ ρ} is swept by the spheres with |z| ≤ z_ρ: the symmetric
//!   difference of the two extreme balls, not convex; the radius ratio inherits that.
//!
//! The tests sample, for every criterion, two kernel points whose midpoint is worse than both.
//!
//! So these programs are not LP-type: their stars are placed by a local method on the max of
//! the pieces inside the shrunk kernel, sequential linear programming in a trust region
//! ([`crate::qcp::solve_slp`]), from several starts, the best result winning
//! ([`solve_local`]); no certificate of global optimality, and placements are
//! flagged `local`. The exact acceptance test (valid star, worst not rising, by the
//! mesh-level [`cell_badness`] written here from [`crate::quality`]'s closed forms) is the same
//! as for every placement.
//!
//! # Starts
//!
//! 1. The current position.
//! 2. The optimum of a quasi-convex surrogate program ([`surrogate`]: `min-mean-ratio`): the
//!    same star, each local criterion replaced by it with the same weight, solved to its
//!    global optimum by the LP-type driver. The choice was measured on random stars
//!    (`examples/local_surrogate.rs`, the numbers in its header).
//! 3. A few deterministic points inside the kernel: the centroid of the link (when inside)
//!    and the midpoints of the segments from the current position to the other starts.
//!
//! The method runs from the two best starts by the program's objective ([`LOCAL_DESCENTS`];
//! each start's objective is only evaluated until it reaches the worst start kept so far),
//! at most [`LOCAL_ITERS`] LP solves each, until the predicted decrease is below
//! [`LOCAL_EPS`] (a step predicted below [`LOCAL_FINISH`] times that is judged by its values
//! alone and ends the run, without the gradients of a last, confirming LP); the second run
//! ends where it comes within [`LOCAL_NEAR`] of the first's stationary result. On the stars
//! of `examples/local_methods.rs` it reaches the same mean objectives as the steepest descent
//! it replaced ([`crate::qcp::solve_descent`], from the same starts) at about half its cost,
//! and as a reference of long descents polished by it from all six starts at a sixth; the
//! figures are in that example's header.

use super::pieces::{NormTerm, Shape, SpatialPiece, SpatialRole};
use super::program::SimplexProgram;
use super::reference as r;
use crate::criteria::Criterion;
use crate::geom::{dot, sub};
use crate::qcp::{self, Status};
use crate::quality::simplex as sx;
use crate::quality::tetra;

/// The mesh-level badness of a local criterion on the positively oriented simplex `p`
/// (closed forms of [`crate::quality`]: [`tetra`] in 3D, [`sx`] beyond; independent of the
/// pieces).
pub fn cell_badness<const D: usize>(crit: Criterion, p: &[[f64; D]]) -> f64 {
    use Criterion as C;
    let n = D + 1;
    let cref = r::cot_dihedral(D);
    let sref = r::sin_dihedral(D);
    let mut angles = [0.0f64; 28];
    let mut m = 0;
    if D == 3 {
        let mut q: tetra::Tet = [[0.0; 3]; 4];
        for (i, qi) in q.iter_mut().enumerate() {
            qi.copy_from_slice(&p[i][..3]);
        }
        // (cotangents and sines without trigonometric functions)
        return match crit {
            C::MinRadiusRatio => 1.0 / tetra::radius_ratio(&q),
            C::MinDihedral => {
                tetra::dihedral_cotangents(&q).into_iter().fold(f64::NEG_INFINITY, f64::max) / cref
            }
            C::MaxDihedral => {
                2.0 - tetra::dihedral_cotangents(&q).into_iter().fold(f64::INFINITY, f64::min) / cref
            }
            C::MinSineDihedral => sref / tetra::dihedral_sines(&q).into_iter().fold(f64::INFINITY, f64::min),
            _ => f64::NAN,
        };
    } else {
        if crit == C::MinRadiusRatio {
            let inr = D as f64 * sx::signed_volume(p) / (0..n).map(|i| sx::facet_measure(p, i)).sum::<f64>();
            return circumradius(p) / (D as f64 * inr);
        }
        for i in 0..n {
            for j in i + 1..n {
                angles[m] = sx::dihedral_angle(p, i, j);
                m += 1;
            }
        }
    }
    let cot = |a: f64| a.cos() / a.sin();
    let a = &angles[..m];
    match crit {
        C::MinDihedral => a.iter().map(|&t| cot(t)).fold(f64::NEG_INFINITY, f64::max) / cref,
        C::MaxDihedral => 2.0 - a.iter().map(|&t| cot(t)).fold(f64::INFINITY, f64::min) / cref,
        C::MinSineDihedral => a.iter().map(|&t| sref / t.sin()).fold(f64::NEG_INFINITY, f64::max),
        _ => f64::NAN,
    }
}

/// Circumradius of the simplex `p` (D+1 points in R^D): the centre o = p_0 + Σ β_i e_i with
/// e_i = p_i − p_0 solves the Gram system G β = diag(G) / 2.
fn circumradius<const D: usize>(p: &[[f64; D]]) -> f64 {
    let mut e = [[0.0; D]; D];
    for i in 0..D {
        e[i] = sub(p[i + 1], p[0]);
    }
    let mut g = [[0.0; D]; D];
    let mut b = [0.0; D];
    for i in 0..D {
        for j in 0..D {
            g[i][j] = dot(e[i], e[j]);
        }
        b[i] = 0.5 * g[i][i];
    }
    match solve_dense(g, b) {
        Some(beta) => {
            let mut c = [0.0; D];
            for i in 0..D {
                for k in 0..D {
                    c[k] += beta[i] * e[i][k];
                }
            }
            dot(c, c).sqrt()
        }
        None => f64::INFINITY,
    }
}

/// Solves A y = b by Gaussian elimination with partial pivoting (`None` when singular).
fn solve_dense<const D: usize>(mut a: [[f64; D]; D], mut b: [f64; D]) -> Option<[f64; D]> {
    for col in 0..D {
        let piv = (col..D).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if !(a[piv][col].abs() > 0.0) {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..D {
            let f = a[row][col] / a[col][col];
            for k in col..D {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut y = [0.0; D];
    for i in (0..D).rev() {
        let mut s = b[i];
        for k in i + 1..D {
            s -= a[i][k] * y[k];
        }
        y[i] = s / a[i][i];
    }
    Some(y)
}

/// Which function of a dihedral angle a [`DihedralPiece`] measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DihedralForm {
    /// cot θ / cot θ_reg (`min-dihedral`).
    Cot,
    /// 2 − cot θ / cot θ_reg (`max-dihedral`).
    TwoMinusCot,
    /// sin θ_reg / sin θ (`min-sine-dihedral`).
    InvSine,
}

/// An affine vector function n0 + M x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AffineVec<const D: usize> {
    /// Value at 0.
    pub n0: [f64; D],
    /// Jacobian (rows: components).
    pub m: [[f64; D]; D],
}

impl<const D: usize> AffineVec<D> {
    #[inline]
    fn at(&self, x: &[f64; D]) -> [f64; D] {
        let mut v = self.n0;
        for i in 0..D {
            v[i] += dot(self.m[i], *x);
        }
        v
    }
    /// Mᵀ u.
    #[inline]
    fn t_apply(&self, u: &[f64; D]) -> [f64; D] {
        let mut g = [0.0; D];
        for i in 0..D {
            for j in 0..D {
                g[j] += self.m[i][j] * u[i];
            }
        }
        g
    }
}

/// The dihedral angle at one ridge of a simplex, as a function of the moving vertex x (local
/// frame; see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DihedralPiece<const D: usize> {
    /// Weight.
    pub w: f64,
    /// What the piece measures.
    pub form: DihedralForm,
    /// The outward normals N_r(x), N_s(x) of the two facets.
    pub nr: AffineVec<D>,
    /// See `nr`.
    pub ns: AffineVec<D>,
    /// F(x) = k·x + k0 (d! V).
    pub k: [f64; D],
    /// See `k`.
    pub k0: f64,
    /// The ridge's measure: `ridge_c` times |P (x − p)| (the ridge through x: base measure
    /// over d − 2 times the distance to the hull of its fixed points) when `ridge` is given,
    /// else the constant `ridge_c`.
    pub ridge: Option<NormTerm<D>>,
    /// See `ridge`.
    pub ridge_c: f64,
    /// (d − 2)!.
    pub sigma: f64,
    /// The indices r, s in the simplex (x, f_1, …, f_d) of the vertices opposite the two
    /// facets (`nr`, `ns`): the pieces of one simplex and criterion with the same index have
    /// the same normal, which `SpatialPiece::value_grad_all` computes once.
    pub facets: [u8; 2],
}

impl<const D: usize> DihedralPiece<D> {
    /// The piece's value and (when `want_grad`) its gradient; +inf off the domain.
    pub fn eval(&self, x: &[f64; D], want_grad: bool) -> (f64, [f64; D]) {
        self.eval_with(x, want_grad, &self.nr.at(x), &self.ns.at(x), None)
    }

    /// [`Self::eval`] given the normals a = N_r(x), b = N_s(x) and, for the sine form, maybe
    /// M_rᵀ a and M_sᵀ b (shared between the pieces of one simplex).
    #[inline(always)]
    fn eval_with(
        &self,
        x: &[f64; D],
        want_grad: bool,
        a: &[f64; D],
        b: &[f64; D],
        own: Option<(&[f64; D], &[f64; D])>,
    ) -> (f64, [f64; D]) {
        let (a, b) = (*a, *b);
        let mut g = [0.0; D];
        let f = dot(self.k, *x) + self.k0;
        let (rr, z, zn) = match &self.ridge {
            Some(t) => {
                let y = sub(*x, t.p);
                let z = match &t.proj {
                    Some(p) => {
                        let mut z = [0.0; D];
                        for i in 0..D {
                            z[i] = dot(p[i], y);
                        }
                        z
                    }
                    None => y,
                };
                let zn = dot(z, z).sqrt();
                (t.w * zn, z, zn)
            }
            None => (self.ridge_c, [0.0; D], 0.0),
        };
        let gg = self.sigma * f * rr;
        if !(f > 0.0 && gg > 0.0 && gg.is_finite()) {
            return (f64::INFINITY, g);
        }
        let cref = r::cot_dihedral(D);
        let (q, num_grad) = match self.form {
            DihedralForm::Cot | DihedralForm::TwoMinusCot => {
                let c = dot(a, b);
                let cot = -c / gg;
                let q = if self.form == DihedralForm::Cot { cot / cref } else { 2.0 - cot / cref };
                (self.w * q, (c, cot))
            }
            DihedralForm::InvSine => {
                let s = (dot(a, a) * dot(b, b)).sqrt();
                (self.w * r::sin_dihedral(D) * s / gg, (s, 0.0))
            }
        };
        if !want_grad {
            return (q, g);
        }
        // ∇g = σ (R k + F ∇R), ∇R = w P z / |z| (P z = z: P is a projector).
        let mut dg = [0.0; D];
        for i in 0..D {
            dg[i] = self.sigma * rr * self.k[i];
        }
        if let Some(t) = &self.ridge {
            if zn > 0.0 {
                let c = self.sigma * f * t.w / zn;
                for i in 0..D {
                    dg[i] += c * z[i];
                }
            }
        }
        match self.form {
            DihedralForm::Cot | DihedralForm::TwoMinusCot => {
                let (ga, gb) = (self.nr.t_apply(&b), self.ns.t_apply(&a));
                let cot = num_grad.1;
                let sgn = if self.form == DihedralForm::Cot { 1.0 } else { -1.0 };
                let c = sgn * self.w / (gg * cref);
                for i in 0..D {
                    // ∇c = M_rᵀ N_s + M_sᵀ N_r; ∇cot = (−∇c − cot ∇g) / g.
                    g[i] = c * (-(ga[i] + gb[i]) - cot * dg[i]);
                }
            }
            DihedralForm::InvSine => {
                let s = num_grad.0;
                let (aa, bb) = (dot(a, a), dot(b, b));
                let (gaa, gbb) = match own {
                    Some((u, v)) => (*u, *v),
                    None => (self.nr.t_apply(&a), self.ns.t_apply(&b)),
                };
                let k = self.w * r::sin_dihedral(D) / gg;
                let (inv_s, s_g) = (1.0 / s, s / gg);
                for i in 0..D {
                    // ∇s = (|b|² M_rᵀ a + |a|² M_sᵀ b) / s.
                    let ds = (bb * gaa[i] + aa * gbb[i]) * inv_s;
                    g[i] = k * (ds - s_g * dg[i]);
                }
            }
        }
        (q, g)
    }
}

/// The inverse radius ratio R Σ A_k / (d² V) of one simplex as a function of x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiusPiece<const D: usize> {
    /// Weight.
    pub w: f64,
    /// The fixed vertices (local frame).
    pub fixed: [[f64; D]; D],
    /// F(x) = k·x + k0 (d! V).
    pub k: [f64; D],
    /// See `k`.
    pub k0: f64,
    /// The measures of the facets through x (one distance term each).
    pub facets: [NormTerm<D>; D],
    /// The measure of the fixed facet.
    pub fixed_facet: f64,
}

impl<const D: usize> RadiusPiece<D> {
    /// The piece's value and (when `want_grad`) its gradient; +inf off the domain.
    pub fn eval(&self, x: &[f64; D], want_grad: bool) -> (f64, [f64; D]) {
        let mut g = [0.0; D];
        let f = dot(self.k, *x) + self.k0;
        if !(f > 0.0) {
            return (f64::INFINITY, g);
        }
        // Circumcentre o = x + c: 2 e_k·c = |e_k|², e_k = f_k − x.
        let mut e = [[0.0; D]; D];
        let mut rhs = [0.0; D];
        for k in 0..D {
            e[k] = sub(self.fixed[k], *x);
            rhs[k] = 0.5 * dot(e[k], e[k]);
        }
        let Some(c) = solve_dense(e, rhs) else {
            return (f64::INFINITY, g);
        };
        let rad = dot(c, c).sqrt();
        let mut s = self.fixed_facet;
        let mut ds = [0.0; D];
        for t in &self.facets {
            let y = sub(*x, t.p);
            let z = match &t.proj {
                Some(p) => {
                    let mut z = [0.0; D];
                    for i in 0..D {
                        z[i] = dot(p[i], y);
                    }
                    z
                }
                None => y,
            };
            let zn = dot(z, z).sqrt();
            s += t.w * zn;
            if want_grad && zn > 0.0 {
                for i in 0..D {
                    ds[i] += t.w * z[i] / zn;
                }
            }
        }
        let scale = sx::factorial(D) / (D * D) as f64;
        let q = self.w * scale * rad * s / f;
        if !(q.is_finite()) {
            return (f64::INFINITY, g);
        }
        if want_grad && rad > 0.0 {
            // ∇R = β_0 (x − o) / R = −β_0 c / R, β_0 = F(o) / F(x) the barycentric weight of x.
            let mut o = *x;
            for i in 0..D {
                o[i] += c[i];
            }
            let beta0 = (dot(self.k, o) + self.k0) / f;
            for i in 0..D {
                let dr = -beta0 * c[i] / rad;
                g[i] = q * (dr / rad + ds[i] / s - self.k[i] / f);
            }
        }
        (q, g)
    }
}

/// The affine function x ↦ `fun`(simplex (x, f_1, …, f_d)), sampled at 0 and the unit vectors
/// (exact for an affine `fun` up to rounding).
fn affine_of<const D: usize, const M: usize>(
    f: &[[f64; D]],
    fun: impl Fn(&[[f64; D]]) -> [f64; M],
) -> ([f64; M], [[f64; M]; D]) {
    let mut p = [[0.0; D]; 8];
    p[1..=D].copy_from_slice(f);
    let v0 = fun(&p[..D + 1]);
    let mut cols = [[0.0; M]; D];
    for (i, col) in cols.iter_mut().enumerate() {
        p[0] = [0.0; D];
        p[0][i] = 1.0;
        let v = fun(&p[..D + 1]);
        for k in 0..M {
            col[k] = v[k] - v0[k];
        }
    }
    (v0, cols)
}

/// The outward normal of facet `i` of (x, f) as an affine function of x.
fn normal_of<const D: usize>(f: &[[f64; D]], i: usize) -> AffineVec<D> {
    let (n0, cols) = affine_of::<D, D>(f, |p| sx::facet_normal(p, i));
    let mut m = [[0.0; D]; D];
    for (j, col) in cols.iter().enumerate() {
        for k in 0..D {
            m[k][j] = col[k];
        }
    }
    AffineVec { n0, m }
}

/// [`normal_of`] in closed form (D = 3): facet i ≥ 1 of (x, f_1, f_2, f_3) has the fixed
/// vertices a, b (in order) and N_i(x) = σ (a − x) × (b − x) = σ a × b + e × x with
/// e = σ (b − a), σ = (−1)^i; so M = `[e]×` (exactly skew), without the four evaluations of
/// `sx::facet_normal` of [`normal_of`]; facet 0 is constant. n0 is `sx::facet_normal` at
/// x = 0, bit for bit.
fn normal_of_3d<const D: usize>(f: &[[f64; D]], i: usize) -> AffineVec<D> {
    debug_assert_eq!(D, 3);
    let mut p = [[0.0; D]; 8];
    p[1..=D].copy_from_slice(f);
    let n0 = sx::facet_normal(&p[..D + 1], i);
    let mut m = [[0.0; D]; D];
    if i > 0 {
        let (a, b) = match i {
            1 => (f[1], f[2]),
            2 => (f[0], f[2]),
            _ => (f[0], f[1]),
        };
        let sg = if i % 2 == 0 { 1.0 } else { -1.0 };
        let e = sub(b, a).map(|c| sg * c);
        m[0][1] = -e[2];
        m[0][2] = e[1];
        m[1][0] = e[2];
        m[1][2] = -e[0];
        m[2][0] = -e[1];
        m[2][1] = e[0];
    }
    AffineVec { n0, m }
}

/// The fixed points of `f` but those of indices `skip`, with the projector onto the
/// orthogonal complement of their affine hull's directions.
fn hull_term<const D: usize>(f: &[[f64; D]], skip: &[usize], w: f64) -> NormTerm<D> {
    let mut pts = [[0.0; D]; 8];
    let mut m = 0;
    for (i, q) in f.iter().enumerate() {
        if !skip.contains(&i) {
            pts[m] = *q;
            m += 1;
        }
    }
    let mut ds = [[0.0; D]; 8];
    for i in 1..m {
        ds[i - 1] = sub(pts[i], pts[0]);
    }
    let base = sx::measure_of(&pts[..m]);
    let proj = if m > 1 { Some(super::pieces::complement_projector(&ds[..m - 1])) } else { None };
    NormTerm { w: w * base / (m as f64).max(1.0), p: pts[0], proj }
}

/// Pushes the pieces of local criterion `crit` (weight `w`) of the simplex (x, `f`) of cell
/// `cell` (see [`super::pieces::push_pieces`] for the frame and the orientation).
pub fn push_local_pieces<const D: usize>(
    crit: Criterion,
    w: f64,
    f: &[[f64; D]],
    hc: f64,
    cell: u32,
    out: &mut Vec<SpatialPiece<D>>,
    floor: &mut f64,
) {
    use Criterion as C;
    let (k, k0) = if D == 3 {
        // F(x) = N·(f_1 − x), N = (f_2 − f_1) × (f_3 − f_1): the kernel's and the fractional
        // pieces' form.
        let nrm = sx::cross_nd::<D>(&[sub(f[1], f[0]), sub(f[2], f[0])]);
        (nrm.map(|c| -c), dot(nrm, f[0]))
    } else {
        let (k0a, kcols) = affine_of::<D, 1>(f, |p| [sx::det_volume(p)]);
        (kcols.map(|c| c[0]), k0a[0])
    };
    match crit {
        C::MinRadiusRatio => {
            let mut fixed = [[0.0; D]; D];
            fixed.copy_from_slice(f);
            let mut facets = [NormTerm { w: 0.0, p: [0.0; D], proj: None }; D];
            for (j, t) in facets.iter_mut().enumerate() {
                // The facet through x opposite f_j: base × distance / (d − 1).
                *t = hull_term(f, &[j], 1.0);
            }
            out.push(SpatialPiece {
                cell,
                criterion: crit,
                role: SpatialRole::Cell,
                shape: Shape::Radius(RadiusPiece { w, fixed, k, k0, facets, fixed_facet: sx::measure_of(f) }),
            });
        }
        C::MinDihedral | C::MaxDihedral | C::MinSineDihedral => {
            let form = match crit {
                C::MinDihedral => DihedralForm::Cot,
                C::MaxDihedral => DihedralForm::TwoMinusCot,
                _ => DihedralForm::InvSine,
            };
            if form != DihedralForm::InvSine {
                // The ridges of the fixed facet: the external dihedrals' linear-fractional
                // pieces (the same badness), relabelled.
                let ext =
                    if form == DihedralForm::Cot { C::MinExternalDihedral } else { C::MaxExternalDihedral };
                let start = out.len();
                super::pieces::push_pieces(ext, w, f, hc, cell, out, floor);
                for p in &mut out[start..] {
                    p.criterion = crit;
                }
            }
            let first = if form == DihedralForm::InvSine { 0 } else { 1 };
            // The D + 1 facet normals, each shared by the D ridges of its facet.
            let mut normals = [AffineVec { n0: [0.0; D], m: [[0.0; D]; D] }; 8];
            for (i, n) in normals.iter_mut().enumerate().take(D + 1).skip(first) {
                *n = if D == 3 { normal_of_3d(f, i) } else { normal_of(f, i) };
            }
            for rr in first..=D {
                for s in rr + 1..=D {
                    let (ridge, ridge_c, role) = if rr == 0 {
                        let mut p = [[0.0; D]; 8];
                        p[1..=D].copy_from_slice(f);
                        (None, sx::ridge_measure(&p[..D + 1], 0, s), SpatialRole::Ridge((s - 1) as u8))
                    } else {
                        // (A (d−2)-simplex through x: its fixed points' measure times the
                        // distance to their hull over d − 2, as `hull_term` gives.)
                        (
                            Some(hull_term(f, &[rr - 1, s - 1], 1.0)),
                            1.0,
                            SpatialRole::Edge(edge_code(D, rr, s)),
                        )
                    };
                    out.push(SpatialPiece {
                        cell,
                        criterion: crit,
                        role,
                        shape: Shape::Dihedral(DihedralPiece {
                            w,
                            form,
                            nr: normals[rr],
                            ns: normals[s],
                            k,
                            k0,
                            ridge,
                            ridge_c,
                            sigma: sx::factorial(D - 2),
                            facets: [rr as u8, s as u8],
                        }),
                    });
                }
            }
        }
        _ => {}
    }
}

/// The role code of the ridge through x that misses fixed vertices r−1 and s−1: in 3D the
/// edge from x to the third fixed vertex; beyond, (r−1) d + (s−1).
fn edge_code(d: usize, r: usize, s: usize) -> u8 {
    if d == 3 {
        (3 - (r - 1) - (s - 1)) as u8
    } else {
        ((r - 1) * d + (s - 1)) as u8
    }
}

/// The quasi-convex criterion standing in for local criterion `crit` in the surrogate program
/// whose optimum is one of the starts (see the module docs); quasi-convex criteria stand for
/// themselves. `min-mean-ratio` in every dimension: on random stars every candidate gave the
/// same final objectives (`examples/local_surrogate.rs`), and it is the cheapest to solve
/// (as `min-volume-length`, no fractional powers) and the quasi-convex criterion with the
/// highest minimum dihedral on the comparison meshes (README).
pub fn surrogate(crit: Criterion, _dim: usize) -> Criterion {
    use Criterion as C;
    match crit {
        C::MinDihedral | C::MinSineDihedral | C::MaxDihedral | C::MinRadiusRatio => C::MinMeanRatio,
        c => c,
    }
}

/// The terms of the surrogate program of `terms` in dimension `dim` (each local criterion
/// replaced by its [`surrogate`], weights kept; a criterion met twice keeps its largest weight).
pub fn surrogate_terms(terms: &[(Criterion, f64)], dim: usize, out: &mut Vec<(Criterion, f64)>) {
    out.clear();
    for &(c, w) in terms {
        let s = surrogate(c, dim);
        match out.iter_mut().find(|(d, _)| *d == s) {
            Some(e) => e.1 = e.1.max(w),
            None => out.push((s, w)),
        }
    }
}

/// LP-solve cap of each local run (see [`solve_local`]); the runs on the stars of
/// `examples/local_methods.rs` take 4 to 20.
pub const LOCAL_ITERS: usize = 40;

/// Each local run stops when its LP predicts a decrease below this (relative to 1 + |t|, see
/// [`qcp::SlpOptions::tol`]): a local optimum to about this accuracy is all the acceptance
/// test needs.
pub const LOCAL_EPS: f64 = 1e-7;

/// A local run whose LP predicts a decrease below this many times [`LOCAL_EPS`] (its step
/// inside the trust region) takes that step and ends ([`qcp::SlpOptions::finish`]).
pub const LOCAL_FINISH: f64 = 30.0;

/// A later local run ends once it comes within this distance (∞-norm, local frame) of an
/// earlier run's stationary result without being below it ([`qcp::SlpOptions::near`]): it
/// is in that result's basin. (On `count_place_tet`'s stars the placements it changes end
/// at most 1.4e-7 relative higher: the later run would have ended at the same point, lower
/// by the stopping tolerance.)
pub const LOCAL_NEAR: f64 = 1e-2;

/// The starts of a local solve (inline: no allocation).
pub type Starts<const D: usize> = smallvec::SmallVec<[[f64; D]; 6]>;

/// The starts of [`solve_local`] (at most 6; the first is the current position x = 0): the
/// surrogate optimum `y_surrogate` when given, the link centroid, then the midpoints of 0 and
/// each of those; each only when inside the kernel and not already listed.
pub fn local_starts<const D: usize>(prog: &SimplexProgram<D>, y_surrogate: Option<[f64; D]>) -> Starts<D> {
    let inside =
        |y: &[f64; D]| y.iter().all(|c| c.is_finite()) && prog.kernel.iter().all(|h| h.violation(y) <= 0.0);
    let mut starts: Starts<D> = smallvec::smallvec![[0.0; D]];
    let push = |y: [f64; D], starts: &mut Starts<D>| {
        if starts.len() < 6 && inside(&y) && !starts.contains(&y) {
            starts.push(y);
        }
    };
    if let Some(y) = y_surrogate {
        push(y, &mut starts);
    }
    push(prog.centre, &mut starts);
    for i in 1..starts.len() {
        let mid = starts[i].map(|c| 0.5 * c);
        push(mid, &mut starts);
    }
    starts
}

/// Minimises the local program `prog` (non-quasi-convex pieces) by sequential linear
/// programming from [`local_starts`], keeping the lowest objective ([`solve_local_from`]).
/// Deterministic. The result is marked [`Status::Approximate`]: a local optimum, never
/// certified.
pub fn solve_local<const D: usize>(
    prog: &SimplexProgram<D>,
    y_surrogate: Option<[f64; D]>,
) -> qcp::Solution<D> {
    let mut out = qcp::Solution::empty([0.0; D]);
    solve_local_in(&mut qcp::SlpWorkspace::default(), prog, y_surrogate, &mut out);
    out
}

/// [`solve_local`] with reused storage, into `out`; returns the program's objective at the
/// current position (x = 0, the first start).
pub fn solve_local_in<const D: usize>(
    ws: &mut qcp::SlpWorkspace<D>,
    prog: &SimplexProgram<D>,
    y_surrogate: Option<[f64; D]>,
    out: &mut qcp::Solution<D>,
) -> f64 {
    solve_local_from_in(ws, prog, &local_starts(prog, y_surrogate), LOCAL_DESCENTS, out)
}

/// How many of the starts, the best first by the program's objective, [`solve_local`]
/// runs from.
pub const LOCAL_DESCENTS: usize = 2;

/// The local method from the `descents` best of `starts` (by the program's objective, ties
/// to the earlier start), the lowest result winning (ties to the earlier run).
pub fn solve_local_from<const D: usize>(
    prog: &SimplexProgram<D>,
    starts: &[[f64; D]],
    descents: usize,
) -> qcp::Solution<D> {
    let mut out = qcp::Solution::empty([0.0; D]);
    solve_local_from_in(&mut qcp::SlpWorkspace::default(), prog, starts, descents, &mut out);
    out
}

/// [`solve_local_from`] with reused storage, into `out`; returns the program's objective at
/// the first start.
pub fn solve_local_from_in<const D: usize>(
    ws: &mut qcp::SlpWorkspace<D>,
    prog: &SimplexProgram<D>,
    starts: &[[f64; D]],
    descents: usize,
    out: &mut qcp::Solution<D>,
) -> f64 {
    // The `descents` best starts, in order (a start's objective is only evaluated up to the
    // worst of those kept so far: from there it cannot be chosen, ties going to the earlier).
    let keep = descents.max(1);
    let mut order: smallvec::SmallVec<[(f64, usize); 8]> = smallvec::SmallVec::new();
    let mut first = f64::NAN;
    // (each start's objective from the run of pieces that raised the last one's max on)
    let mut from = 0;
    for (i, y) in starts.iter().enumerate() {
        let cap = if order.len() < keep { f64::INFINITY } else { order[keep - 1].0 };
        let t;
        (t, from) = SpatialPiece::max_value_capped_from(&prog.pieces, y, prog.floor, cap, from);
        if i == 0 {
            first = t;
        }
        if order.len() < keep || t < cap {
            let at = order.iter().position(|o| o.0.total_cmp(&t).is_gt()).unwrap_or(order.len());
            order.insert(at, (t, i));
            order.truncate(keep);
        }
    }
    let opts = qcp::SlpOptions {
        max_iters: LOCAL_ITERS,
        tol: LOCAL_EPS,
        finish: LOCAL_FINISH,
        ..Default::default()
    };
    let mut best_t = f64::INFINITY;
    let mut run = ws.spare.take().unwrap_or_else(|| qcp::Solution::empty([0.0; D]));
    out.reset([0.0; D]);
    for &(_, i) in &order {
        let mut opts = opts;
        if best_t.is_finite() && out.status == Status::Optimal {
            // (a later run that reaches a stationary earlier result ends there)
            let mut p = [0.0; qcp::MAX_DIM];
            p[..D].copy_from_slice(&out.x);
            opts.near = Some((p, LOCAL_NEAR, best_t));
        }
        qcp::solve_slp_in(ws, &prog.pieces, &prog.kernel, starts[i], &opts, &mut run);
        // (the run's max is the objective at its point: the same values, with the floor)
        let t = run.t.max(prog.floor);
        debug_assert_eq!(t.to_bits(), prog.objective(&run.x).to_bits());
        if t < best_t {
            best_t = t;
            std::mem::swap(out, &mut run);
        }
    }
    ws.spare = Some(run);
    out.t = best_t;
    out.status = Status::Approximate;
    first
}

/// The facet normals N_k(x) (and M_kᵀ N_k(x), for the sine form) of one simplex and criterion,
/// computed once for all its dihedral pieces ([`SpatialPiece::value_grad_all`]) beyond 3D (in
/// 3D [`tet_run`] evaluates a tetrahedron's pieces in one pass).
pub(super) struct NormalCache<const D: usize> {
    key: Option<(u32, Criterion)>,
    have: u8,
    have_t: u8,
    n: [[f64; D]; 8],
    mtn: [[f64; D]; 8],
}

impl<const D: usize> NormalCache<D> {
    pub(super) fn new() -> Self {
        NormalCache { key: None, have: 0, have_t: 0, n: [[0.0; D]; 8], mtn: [[0.0; D]; 8] }
    }

    /// The normals N_r(x), N_s(x) of piece `p`'s facets (indices r, s).
    #[inline(always)]
    fn normals(&mut self, cell: u32, crit: Criterion, p: &DihedralPiece<D>, x: &[f64; D]) -> (usize, usize) {
        if self.key != Some((cell, crit)) {
            self.key = Some((cell, crit));
            self.have = 0;
            self.have_t = 0;
        }
        let (r, s) = (usize::from(p.facets[0]) & 7, usize::from(p.facets[1]) & 7);
        if self.have & (1 << r) == 0 {
            self.n[r] = p.nr.at(x);
            self.have |= 1 << r;
        }
        if self.have & (1 << s) == 0 {
            self.n[s] = p.ns.at(x);
            self.have |= 1 << s;
        }
        debug_assert!(
            self.n[r].map(f64::to_bits) == p.nr.at(x).map(f64::to_bits)
                && self.n[s].map(f64::to_bits) == p.ns.at(x).map(f64::to_bits),
            "pieces of one simplex and criterion with different normals"
        );
        (r, s)
    }

    /// Piece `p`'s value at x ([`DihedralPiece::eval`] without the gradient).
    #[inline]
    pub(super) fn value(&mut self, cell: u32, crit: Criterion, p: &DihedralPiece<D>, x: &[f64; D]) -> f64 {
        let (r, s) = self.normals(cell, crit, p, x);
        p.eval_with(x, false, &self.n[r], &self.n[s], None).0
    }

    /// Piece `p` (a dihedral one, of `cell` and `crit`) at x with its gradient, the normals
    /// of its simplex computed at most once while consecutive pieces share the key.
    #[inline]
    pub(super) fn eval(
        &mut self,
        cell: u32,
        crit: Criterion,
        p: &DihedralPiece<D>,
        x: &[f64; D],
    ) -> (f64, [f64; D]) {
        let (r, s) = self.normals(cell, crit, p, x);
        if p.form == DihedralForm::InvSine {
            if self.have_t & (1 << r) == 0 {
                self.mtn[r] = p.nr.t_apply(&self.n[r]);
                self.have_t |= 1 << r;
            }
            if self.have_t & (1 << s) == 0 {
                self.mtn[s] = p.ns.t_apply(&self.n[s]);
                self.have_t |= 1 << s;
            }
            p.eval_with(x, true, &self.n[r], &self.n[s], Some((&self.mtn[r], &self.mtn[s])))
        } else {
            p.eval_with(x, true, &self.n[r], &self.n[s], None)
        }
    }
}

/// The dihedral pieces of one tetrahedron, when `fams` starts with them in the layout of
/// [`push_local_pieces`] (3D): the three ridges through x (facets (1,2), (1,3), (2,3)) of the
/// cotangent forms, or all six ridges (facets (0,1), …, (2,3)) of the sine form; `None`
/// otherwise (then the pieces are evaluated one by one).
#[inline]
pub(super) fn tet_run<const D: usize>(fams: &[SpatialPiece<D>]) -> Option<TetRun<'_, D>> {
    if D != 3 {
        return None;
    }
    let f0 = fams.first()?;
    let Shape::Dihedral(p0) = &f0.shape else { return None };
    let (n, lead) = if p0.form == DihedralForm::InvSine { (6, [0, 1]) } else { (3, [1, 2]) };
    if p0.facets != lead {
        return None;
    }
    let run = fams.get(..n)?;
    let mut ps: [&DihedralPiece<D>; 6] = [p0; 6];
    for (j, f) in run.iter().enumerate().skip(1) {
        match &f.shape {
            Shape::Dihedral(p) if f.cell == f0.cell && f.criterion == f0.criterion => ps[j] = p,
            _ => return None,
        }
    }
    // (the layout of `push_local_pieces`: the ridges in order, distances to points)
    debug_assert!(ps[..n].iter().enumerate().all(|(j, p)| {
        const ORDER: [[u8; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];
        p.facets == ORDER[j + 6 - n]
            && p.form == p0.form
            && (p.facets[0] > 0) == p.ridge.is_some()
            && p.ridge.is_none_or(|t| t.proj.is_none())
    }));
    Some(TetRun { ps, n })
}

/// A run of dihedral pieces found by [`tet_run`].
pub(super) struct TetRun<'a, const D: usize> {
    ps: [&'a DihedralPiece<D>; 6],
    n: usize,
}

/// u × e.
#[inline(always)]
fn cross3(u: &[f64; 3], e: &[f64; 3]) -> [f64; 3] {
    [u[1] * e[2] - u[2] * e[1], u[2] * e[0] - u[0] * e[2], u[0] * e[1] - u[1] * e[0]]
}

#[inline(always)]
fn dot3(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl<const D: usize> TetRun<'_, D> {
    /// How many pieces it covers.
    #[inline]
    pub(super) fn len(&self) -> usize {
        self.n
    }

    /// The pieces' values (and with `GRAD` their gradients) at x into `vals` (and `grads`),
    /// returning their max: the operations of [`DihedralPiece::eval`] on the same data (the
    /// 3D build's M = `[e]×` makes N(x) = n0 + e × x and Mᵀ u = u × e the same products and
    /// sums as the matrix forms), with F(x) and each facet normal computed once per
    /// tetrahedron and no per-piece lookups.
    #[inline]
    pub(super) fn eval<const GRAD: bool>(
        &self,
        x: &[f64; D],
        vals: &mut [f64],
        grads: &mut [[f64; D]],
    ) -> f64 {
        let x3 = [x[0], x[1], x[2]];
        let p0 = self.ps[0];
        let k = [p0.k[0], p0.k[1], p0.k[2]];
        // f = k·x + k0 (the fold of `geom::dot`, then k0)
        let f = ((0.0 + k[0] * x3[0]) + k[1] * x3[1]) + k[2] * x3[2] + p0.k0;
        let (w, form, sigma) = (p0.w, p0.form, p0.sigma);
        let cref = r::cot_dihedral(3);
        let sine = form == DihedralForm::InvSine;
        // facet normals 0..3 and the axes of their Jacobians
        let mut nn = [[0.0; 3]; 4];
        let mut ee = [[0.0; 3]; 4];
        let (first, src): (usize, [(usize, bool); 4]) = if sine {
            (0, [(0, false), (0, true), (1, true), (2, true)])
        } else {
            (1, [(0, false), (0, false), (0, true), (1, true)])
        };
        for kf in first..4 {
            let (j, second) = src[kf];
            let av = if second { &self.ps[j].ns } else { &self.ps[j].nr };
            let e = [av.m[2][1], av.m[0][2], av.m[1][0]];
            // n0[i] + dot(m[i], x) with one zero entry per row: n0 + e × x, bit for bit
            let ex = [e[1] * x3[2] - e[2] * x3[1], e[2] * x3[0] - e[0] * x3[2], e[0] * x3[1] - e[1] * x3[0]];
            nn[kf] = [av.n0[0] + ex[0], av.n0[1] + ex[1], av.n0[2] + ex[2]];
            ee[kf] = e;
        }
        let mut mtn = [[0.0; 3]; 4];
        let mut nsq = [0.0; 4];
        if sine {
            for kf in 0..4 {
                nsq[kf] = dot3(&nn[kf], &nn[kf]);
                if GRAD {
                    mtn[kf] = cross3(&nn[kf], &ee[kf]);
                }
            }
        }
        if !(f > 0.0) {
            // (every piece off its domain, as the per-piece test below gives)
            vals[..self.n].fill(f64::INFINITY);
            if GRAD {
                grads[..self.n].fill([0.0; D]);
            }
            return f64::INFINITY;
        }
        let sf = sigma * f;
        let mut m = f64::NEG_INFINITY;
        for j in 0..self.n {
            let p = self.ps[j];
            let (ri, si) = (usize::from(p.facets[0]), usize::from(p.facets[1]));
            let (a, b) = (&nn[ri], &nn[si]);
            let (rr, z, zn, tw) = match &p.ridge {
                Some(t) => {
                    let z = [x3[0] - t.p[0], x3[1] - t.p[1], x3[2] - t.p[2]];
                    let zn = (((0.0 + z[0] * z[0]) + z[1] * z[1]) + z[2] * z[2]).sqrt();
                    (t.w * zn, z, zn, t.w)
                }
                None => (p.ridge_c, [0.0; 3], 0.0, 0.0),
            };
            let gg = sf * rr;
            let mut g = [0.0; D];
            // (f > 0 here; for gg > 0, finite is below +inf)
            if !(gg > 0.0 && gg < f64::INFINITY) {
                vals[j] = f64::INFINITY;
                m = f64::INFINITY;
                if GRAD {
                    grads[j] = g;
                }
                continue;
            }
            // ∇(σ F r): σ r k, plus σ F w z / |z| for a ridge through the moving vertex.
            let grad_gg = || {
                let srr = sigma * rr;
                let mut dg = [srr * k[0], srr * k[1], srr * k[2]];
                if p.ridge.is_some() && zn > 0.0 {
                    let cz = sf * tw / zn;
                    for i in 0..3 {
                        dg[i] += cz * z[i];
                    }
                }
                dg
            };
            let q;
            if !sine {
                let c = ((0.0 + a[0] * b[0]) + a[1] * b[1]) + a[2] * b[2];
                let cot = -c / gg;
                q = w * if form == DihedralForm::Cot { cot / cref } else { 2.0 - cot / cref };
                if GRAD {
                    let dg = grad_gg();
                    let (ga, gb) = (cross3(b, &ee[ri]), cross3(a, &ee[si]));
                    let sgn = if form == DihedralForm::Cot { 1.0 } else { -1.0 };
                    let c = sgn * w / (gg * cref);
                    for i in 0..3 {
                        g[i] = c * (-(ga[i] + gb[i]) - cot * dg[i]);
                    }
                }
            } else {
                let (aa, bb) = (nsq[ri], nsq[si]);
                let s = (aa * bb).sqrt();
                q = w * r::sin_dihedral(3) * s / gg;
                if GRAD {
                    let dg = grad_gg();
                    let (gaa, gbb) = (&mtn[ri], &mtn[si]);
                    let kk = w * r::sin_dihedral(3) / gg;
                    let (inv_s, s_g) = (1.0 / s, s / gg);
                    for i in 0..3 {
                        let ds = (bb * gaa[i] + aa * gbb[i]) * inv_s;
                        g[i] = kk * (ds - s_g * dg[i]);
                    }
                }
            }
            vals[j] = q;
            m = m.max(q);
            if GRAD {
                grads[j] = g;
            }
        }
        m
    }
}

impl<const D: usize> SpatialPiece<D> {
    /// Whether the piece is one of the non-quasi-convex shapes of this module.
    pub fn is_local(&self) -> bool {
        matches!(self.shape, Shape::Dihedral(_) | Shape::Radius(_))
    }
}
