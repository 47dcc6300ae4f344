//! Quadrilateral criteria as constraint families (paper, section 4), and the programs of quad
//! and mixed triangle/quad stars.
//!
//! A quad of the star of the moving vertex x is (x, a, c, b) in counter-clockwise order: a
//! follows x, c is opposite, b precedes x. Three triangles carry every piece:
//!
//! - T_x = (x, a, b), 2A_x = cross(b − a, x − a): the corner at x and the diagonal ab;
//! - T_a = (x, a, c), 2A_a = cross(c − a, x − a): the corner at a and the edge ac;
//! - T_b = (x, c, b), 2A_b = cross(b − c, x − c): the corner at b and the edge cb.
//!
//! The quad is strictly convex exactly when 2A_x, 2A_a and 2A_b are positive (the corner at c
//! does not depend on x): the far side of the diagonal ab and the inner sides of the lines ac
//! and cb, the star's kernel halfplanes of the quad plus its convexity halfplane. Each is
//! shrunk by the strict margin of the triangles ([`crate::criteria::KERNEL_MARGIN`], see
//! [`program`]); every piece's denominator is positive on one of them (its *guard*).
//!
//! # Normalisation
//!
//! Shape criteria equal 1 on the square, size criteria on the square of side h (the cell's
//! frozen reference length, as for triangles): a quad of badness 1 is as good as the local
//! ideal element, as a triangle of badness 1 is. On a mixed mesh each cell is judged by its
//! own kind's meaning of the criterion: the planar criteria's on triangles, and for three
//! quad criteria a triangle meaning normalised on the equilateral triangle
//! ([`has_triangle_meaning`]): `min-width` is a triangle's smallest altitude, `max-diameter`
//! its longest edge, `min-scaled-jacobian` Verdict's triangle scaled Jacobian (the smallest
//! sine of a corner over sin 60°). `max-cross-ratio` and `max-opposite-angle-sum` have none (a
//! triangle has no opposite sides or angles) and are refused on mixed meshes.
//!
//! # Level functions (badness) and regions {q ≤ t}
//!
//! | criterion | piece | q | region |
//! |---|---|---|---|
//! | min-angle | corner x | 1 + cot θ_x = (2A_x + (a−x)·(b−x)) / 2A_x | disk with chord ab |
//! | min-angle | corner a (b) | 1 + cot θ_a = (2A_a + (c−a)·(x−a)) / 2A_a | halfplane through a |
//! | min-area | quad | h² / A, A = (2A_x + 2A(a, c, b)) / 2 | halfplane parallel to ab |
//! | max-area | quad | A / h² | halfplane parallel to ab |
//! | max-edge | xa (xb) | ℓ_a / h | disk about a |
//! | max-perimeter | quad | (ℓ_a + ℓ_b + |ac| + |cb|) / 4h | ellipse, foci a and b |
//! | min-width | x to ac (cb) | h |ac| / 2A_a | halfplane parallel to ac |
//! | min-width | a to bx, b to xa | h ℓ_b / 2A_x, h ℓ_a / 2A_x | halfplane through b (a) |
//! | min-width | c to xa (bx) | h ℓ_a / 2A_a, h ℓ_b / 2A_b | halfplane through a (b) |
//! | max-containing-radius | T_x, T_a, T_b | R_c(T) / (h/√2) | the triangle regions (three arcs) |
//! | max-diameter | xa, xb, xc | ℓ / (√2 h) | disks about a, b and c |
//! | min-inradius | quad | (h/2) / r, r the largest inscribed circle | see below |
//! | max-angle | corner x | 1 − cot θ_x | complement of a disk: **not convex** |
//! | max-angle | corner a (b) | 1 − cot θ_a | halfplane through a |
//! | min-scaled-jacobian | corner x | ℓ_a ℓ_b / 2A_x = 1 / sin θ_x | **not convex** (θ_x ≤ π − θ₀ is a disk's complement) |
//! | min-scaled-jacobian | corner a (b) | |ac| ℓ_a / 2A_a = 1 / sin θ_a | wedge at a (convex) |
//! | max-cross-ratio | sides | ρ = ℓ_a |cb| / (|ac| ℓ_b) and 1/ρ | Apollonius circles: a disk about a, or the complement of one about b: **not convex** |
//! | max-opposite-angle-sum | pair x, c | 1 − cot((θ_x + θ_c)/2) | θ_x ≤ β: complement of a disk through a, b: **not convex** |
//! | max-opposite-angle-sum | pair a, b | 1 − cot((θ_a + θ_b)/2) = 1 + cot((θ_x + θ_c)/2) | θ_x ≥ α: disk through a, b |
//!
//! Corners, edges and vertex–edge pairs made of fixed vertices only are x-independent floors.
//! Width is measured to an edge's supporting line (the paper's halfplanes; as
//! [`crate::quality::quad::width`]). The smallest containing circle of four points is the
//! largest of those of its four triples (paper, section 4), so the quad's is the maximum of the
//! three triangle pieces of [`crate::criteria::planar`] on T_x, T_a, T_b and the fixed triple's
//! constant. Every fractional piece has the form N/D with N convex and D affine and positive on
//! its guard, so it is pseudo-convex there.
//!
//! # Inradius: the paper's conjecture
//!
//! The radius r(x) of the largest circle inside the convex quad is the value of a linear
//! program in the centre y and r (each edge line at distance ≥ r from y); it is attained where
//! three of the four edge lines touch the circle, and its gradient in x follows from that
//! triple by implicit differentiation ([`inradius`]). The paper conjectures the regions
//! {r ≥ r₀} convex. `tests/criteria_quad.rs` (`inradius_conjecture_sampled`) tests it on 4000
//! random convex quads with 40 random chords each (a region is convex when the badness at
//! every chord's midpoint is at most the larger badness at its ends); it found no
//! counterexample (every midpoint within 1e-12 relative). The placement treats the piece as
//! quasi-convex; the function is not smooth where the touching triple changes, which is where
//! its optimum tends to sit (a tangential quad), and there the general LP-type driver's smooth
//! basis computations stall (up to a second per solve, often uncertified), so its programs are
//! solved by the primal descent method, whose KKT certificate single placements verify
//! ([`crate::qcp::verify`]; see [`place::INRADIUS_DESCENT_ITERS`]). In sweeps the exact
//! acceptance test judges every move as for any criterion, so a wrong conjecture could cost
//! optimality, never safety.
//!
//! # The cross ratio and the sums of opposite angles
//!
//! `max-cross-ratio` judges a quad p0 p1 p2 p3 by max(ρ, 1/ρ), ρ = |p0p1| |p2p3| / (|p1p2|
//! |p3p0|), the modulus of the complex cross ratio (p1 − p0)(p3 − p2) / ((p1 − p2)(p3 − p0)):
//! the products of its opposite sides compared, 1 when they agree. For x it is ℓ_a |cb| /
//! (|ac| ℓ_b) and its inverse: {ρ ≤ t} is {ℓ_a ≤ k ℓ_b}, bounded by an Apollonius circle of a
//! and b, a disk about a when k < 1 and the complement of a disk about b when k > 1.
//!
//! `max-opposite-angle-sum` judges it by the larger sum S of two opposite angles, in [180°,
//! 360°) and 180° exactly on cyclic quads (how far from cyclic the quad is), as the badness
//! 1 − cot(S/2) (1 on every cyclic quad, the square included; the `max-angle` badness of the
//! pair's mean angle). The angle at c is fixed, so both pieces depend on the angle at x alone:
//! the pair (x, c) bounds it from above (a disk's complement), the pair (a, b) from below (a
//! disk through a and b).
//!
//! # Not quasi-convex: `min-scaled-jacobian`, `max-cross-ratio`, `max-opposite-angle-sum`
//!
//! Their non-convex pieces report [`FamilyKind::NotQuasiConvex`]; programs containing them are
//! solved by the local descent from the current position (labelled `local`, never certified
//! globally optimal). `max-angle` is not quasi-convex either, but each of its regions is a
//! halfplane or a disk's complement, as the triangles', so its programs (alone or with the
//! circle criteria, `max-edge` and `max-diameter`) are solved exactly by the lifting
//! ([`crate::qcp::lifting`], see [`place`]). The others are not: the Jacobian's region at x,
//! {ℓ_a ℓ_b ≤ t 2A_x}, is bounded by a quartic; the cross ratio's Apollonius circle has a
//! curvature that changes with the level (|x − a|² − k² |x − b|² ≤ 0: the lifted families'
//! quadratic coefficient is fixed); the opposite-angle pieces are circles through a and b with
//! a level map that the lifting's [`crate::qcp::Level`] does not have (a new level map,
//! u(t) = cot of the angle bound, would make them exact).

pub mod place;
pub mod program;
pub mod slide;

use crate::criteria::planar::{self, Affine, ContainingForm, Corner, Form, FracForm, PlanarPiece, Role};
use crate::criteria::Criterion;
use crate::error::{Error, Result};
use crate::mesh::{CellKind, Mesh};
use crate::qcp::{Family, FamilyKind, Frac};

const SQRT2: f64 = std::f64::consts::SQRT_2;
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// Which planar cell kinds a mesh holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cells {
    /// Triangles only, or simplices of dimension 3 and more.
    Simplices,
    /// Quads only.
    Quads,
    /// Triangles and quads.
    Mixed,
}

impl Cells {
    /// The kinds of `mesh`.
    pub fn of(mesh: &Mesh) -> Cells {
        let k = mesh.kinds_present();
        match (k.contains(&CellKind::Quad), k.contains(&CellKind::Triangle)) {
            (true, true) => Cells::Mixed,
            (true, false) => Cells::Quads,
            _ => Cells::Simplices,
        }
    }
}

/// Whether `c` has a quad meaning (see the module docs).
pub const fn applies(c: Criterion) -> bool {
    use Criterion as C;
    matches!(
        c,
        C::MinAngle
            | C::MinArea
            | C::MaxArea
            | C::MaxEdge
            | C::MaxPerimeter
            | C::MinWidth
            | C::MaxContainingRadius
            | C::MaxDiameter
            | C::MinInradius
            | C::MaxAngle
            | C::MinScaledJacobian
            | C::MaxCrossRatio
            | C::MaxOppositeAngleSum
    )
}

/// Whether `c` has a triangle meaning on the triangles of a mixed mesh: every planar
/// triangle criterion, and `min-width` (a triangle's smallest altitude), `max-diameter` (its
/// longest edge) and `min-scaled-jacobian` (Verdict's triangle scaled Jacobian, the smallest
/// sine of a corner over sin 60°), each normalised on the equilateral triangle.
pub const fn has_triangle_meaning(c: Criterion) -> bool {
    c.applies_to_dim(2)
        || matches!(c, Criterion::MinWidth | Criterion::MaxDiameter | Criterion::MinScaledJacobian)
}

/// Refuses the terms that do not apply to a mesh of quads (`Cells::Quads`) or of triangles
/// and quads (`Cells::Mixed`: each term needs both meanings).
pub fn check_terms(terms: &[(Criterion, f64)], cells: Cells) -> Result<()> {
    for &(c, _) in terms {
        if !c.applies_to_quads() {
            let quads: Vec<&str> =
                Criterion::ALL.iter().filter(|k| k.applies_to_quads()).map(|k| k.name()).collect();
            return Err(Error::Unsupported(format!(
                "criterion '{}' does not apply to quad cells; the mesh has quad cells (quad criteria: {})",
                c.name(),
                quads.join(", ")
            )));
        }
        if cells == Cells::Mixed && !has_triangle_meaning(c) {
            return Err(Error::Unsupported(format!(
                "criterion '{}' applies to quad cells only (it has no triangle meaning); the mesh has triangle and quad cells",
                c.name()
            )));
        }
    }
    Ok(())
}

/// Whether the quad and triangle meanings of `c` report differently (the angles: the ideal
/// is 90 degrees on a quad, 60 on a triangle).
pub const fn kind_dependent_report(c: Criterion) -> bool {
    matches!(c, Criterion::MinAngle | Criterion::MaxAngle)
}

/// The reported value of an unweighted quad badness `t` (the quad meaning of
/// [`Criterion::report`]): degrees for the angles, the relative size or ratio otherwise.
pub fn report(c: Criterion, t: f64) -> f64 {
    match c {
        // t = 1 + cot θ and t = 1 − cot θ.
        Criterion::MinAngle => 1f64.atan2(t - 1.0) * DEG,
        Criterion::MaxAngle => 1f64.atan2(1.0 - t) * DEG,
        _ => c.report(t),
    }
}

/// Inverse of [`report`].
pub fn badness_of(c: Criterion, v: f64) -> f64 {
    match c {
        Criterion::MinAngle => 1.0 + 1.0 / (v / DEG).tan(),
        Criterion::MaxAngle => 1.0 - 1.0 / (v / DEG).tan(),
        _ => c.badness_of(v),
    }
}

/// The quantity in mesh units of a quad with unweighted badness `t` and reference length `h`.
pub fn absolute(c: Criterion, t: f64, h: f64) -> f64 {
    use Criterion as C;
    match c {
        C::MinArea => h * h / t,
        C::MaxArea => t * h * h,
        C::MaxEdge => t * h,
        C::MaxPerimeter => 4.0 * t * h,
        C::MinWidth => h / t,
        C::MaxContainingRadius => t * h / SQRT2,
        C::MaxDiameter => t * SQRT2 * h,
        C::MinInradius => h / (2.0 * t),
        _ => report(c, t),
    }
}

/// A corner, side or vertex–edge pair of the quad (x, a, c, b).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QuadRole {
    /// The angle at x.
    AngleX,
    /// The angle at a.
    AngleA,
    /// The angle at b.
    AngleB,
    /// The area.
    Area,
    /// The edge xa.
    EdgeXA,
    /// The edge xb.
    EdgeXB,
    /// The diagonal xc.
    DiagonalXC,
    /// The perimeter.
    Perimeter,
    /// Distance from x to the line ac.
    WidthXtoAC,
    /// Distance from x to the line cb.
    WidthXtoCB,
    /// Distance from a to the line bx.
    WidthAtoBX,
    /// Distance from b to the line xa.
    WidthBtoXA,
    /// Distance from c to the line xa.
    WidthCtoXA,
    /// Distance from c to the line bx.
    WidthCtoBX,
    /// The smallest containing circle of T_x (0), T_a (1) or T_b (2).
    Containing(u8),
    /// The largest inscribed circle.
    Inradius,
    /// The scaled Jacobian (sine) at x.
    JacobianX,
    /// The scaled Jacobian at a.
    JacobianA,
    /// The scaled Jacobian at b.
    JacobianB,
    /// The cross ratio ℓ_a |cb| / (|ac| ℓ_b).
    CrossRatioA,
    /// Its inverse ℓ_b |ac| / (|cb| ℓ_a).
    CrossRatioB,
    /// The sum of the angles at x and c (its piece 1 − cot(S/2)).
    OppositeXC,
    /// The sum of the angles at a and b (1 − cot(S/2) = 1 + cot of the half sum at x and c).
    OppositeAB,
}

/// What a piece of a mixed star measures: a triangle's part or a quad's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PieceRole {
    /// A piece of a triangle cell ([`crate::criteria::planar`]).
    Triangle(Role),
    /// A piece of a quad cell.
    Quad(QuadRole),
}

/// The inradius piece of the quad (x, a, c, b): `scale` / r(x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InradiusForm {
    /// The fixed vertices a, c, b.
    pub a: [f64; 2],
    /// (See `a`.)
    pub c: [f64; 2],
    /// (See `a`.)
    pub b: [f64; 2],
    /// Weighted reference inradius.
    pub scale: f64,
}

/// The scaled-Jacobian piece at the moving corner: `scale` ℓ_a ℓ_b / 2A_x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JacobianForm {
    /// The neighbours a and b.
    pub a: [f64; 2],
    /// (See `a`.)
    pub b: [f64; 2],
    /// The weight.
    pub scale: f64,
}

/// A cross-ratio piece: `scale` |x − p| / |x − q| (p, q the neighbours a and b, one way
/// round or the other).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossRatioForm {
    /// The neighbour whose side is in the numerator.
    pub p: [f64; 2],
    /// The neighbour whose side is in the denominator.
    pub q: [f64; 2],
    /// The weight times the ratio of the fixed sides.
    pub scale: f64,
}

/// An opposite-angle piece: `scale` (1 − `sign` cot((θ_x + θ_c)/2)), θ_x the angle at x of
/// the quad (x, a, c, b), θ_c its fixed angle at c.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OppositeForm {
    /// The neighbours a and b.
    pub a: [f64; 2],
    /// (See `a`.)
    pub b: [f64; 2],
    /// The angle at c (radians).
    pub theta_c: f64,
    /// +1: the pair (x, c); −1: the pair (a, b).
    pub sign: f64,
    /// The weight.
    pub scale: f64,
}

/// Level function of a star piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StarForm {
    /// A form of the planar pieces (fractional, containing circle, constant).
    Planar(Form),
    /// The quad's inradius.
    Inradius(InradiusForm),
    /// The scaled Jacobian at the moving corner.
    Jacobian(JacobianForm),
    /// A side ratio of the cross ratio.
    CrossRatio(CrossRatioForm),
    /// A sum of opposite angles.
    Opposite(OppositeForm),
}

/// One piece of one criterion on one cell (triangle or quad) of a star: a [`Family<2>`]
/// whose value is weighted, in the program's unit of t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StarPiece {
    /// Mesh cell (`u32::MAX` outside a mesh).
    pub cell: u32,
    /// Criterion.
    pub criterion: Criterion,
    /// What it measures.
    pub role: PieceRole,
    /// Index, among the cell's halfplanes (0 for a triangle; 0: T_x, 1: T_a, 2: T_b for a
    /// quad), of the one on which the piece's denominator is positive.
    pub guard: u8,
    /// Its level function.
    pub form: StarForm,
}

impl StarPiece {
    /// Whether the piece does not depend on x.
    pub fn is_constant(&self) -> bool {
        matches!(self.form, StarForm::Planar(Form::Constant(_)))
    }

    /// The planar piece of a planar form (its role is not used by the level function).
    #[inline]
    pub fn planar(&self) -> Option<PlanarPiece> {
        match self.form {
            StarForm::Planar(form) => Some(PlanarPiece {
                cell: self.cell,
                criterion: self.criterion,
                role: match self.role {
                    PieceRole::Triangle(r) => r,
                    PieceRole::Quad(_) => Role::Area,
                },
                form,
            }),
            _ => None,
        }
    }

    /// The piece as a circle family ([`PlanarPiece::circle`]) with guard halfspace `guard`
    /// and pivot key `key` for a halfplane through a fixed vertex; `None` when it is not one.
    pub fn circle(&self, guard: usize, keys: [u32; 2]) -> Option<crate::qcp::CircleFamily> {
        // (From the form in place: the planar piece's copy cost as much as the conversion.)
        let StarForm::Planar(Form::Frac(form)) = &self.form else { return None };
        let mut f = form.circle(guard)?;
        f.pivot = match self.role {
            PieceRole::Quad(QuadRole::AngleA) | PieceRole::Triangle(Role::Angle(Corner::A)) if f.s == 0.0 => {
                keys[0]
            }
            PieceRole::Quad(QuadRole::AngleB) | PieceRole::Triangle(Role::Angle(Corner::B)) if f.s == 0.0 => {
                keys[1]
            }
            _ => 0,
        };
        Some(f)
    }

    /// The square of a distance piece as a circle family ([`PlanarPiece::squared_circle`]).
    pub fn squared_circle(&self, guard: usize) -> Option<crate::qcp::CircleFamily> {
        self.planar()?.squared_circle(guard)
    }
}

impl Family<2> for StarPiece {
    #[inline]
    fn value(&self, x: &[f64; 2]) -> f64 {
        match &self.form {
            StarForm::Inradius(f) => f.value(x),
            StarForm::Jacobian(f) => f.value(x),
            StarForm::CrossRatio(f) => f.value_grad(x).0,
            StarForm::Opposite(f) => f.value_grad(x).0,
            StarForm::Planar(_) => self.planar().map_or(f64::NAN, |p| p.value(x)),
        }
    }
    #[inline]
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        match &self.form {
            StarForm::Inradius(f) => f.value_grad(x).1,
            StarForm::Jacobian(f) => f.value_grad(x).1,
            StarForm::CrossRatio(f) => f.value_grad(x).1,
            StarForm::Opposite(f) => f.value_grad(x).1,
            StarForm::Planar(_) => self.planar().map_or([f64::NAN; 2], |p| p.grad(x)),
        }
    }
    fn hess(&self, x: &[f64; 2]) -> Option<[[f64; 2]; 2]> {
        self.planar().and_then(|p| p.hess(x))
    }
    fn fractional(&self, x: &[f64; 2]) -> Option<Frac<2>> {
        self.planar().and_then(|p| p.fractional(x))
    }
    fn kind(&self) -> FamilyKind {
        match &self.form {
            StarForm::Inradius(_) => FamilyKind::QuasiConvex,
            StarForm::Jacobian(_) | StarForm::CrossRatio(_) => FamilyKind::NotQuasiConvex,
            // 1 − cot of the half sum at x and c rises with θ_x: {θ_x ≤ β}, a disk's
            // complement; the other piece's regions {θ_x ≥ α} are disks through a and b.
            StarForm::Opposite(f) if f.sign > 0.0 => FamilyKind::NotQuasiConvex,
            StarForm::Opposite(_) => FamilyKind::QuasiConvex,
            StarForm::Planar(_) => self.planar().map_or(FamilyKind::QuasiConvex, |p| p.kind()),
        }
    }
}

#[inline]
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
/// |a|: the square root of the sum of squares while that is a normal number (several times
/// cheaper than `hypot`, within a few ulps), `hypot` otherwise.
#[inline]
fn norm(a: [f64; 2]) -> f64 {
    let s = a[0] * a[0] + a[1] * a[1];
    if s.is_normal() && s < 1e300 {
        s.sqrt()
    } else {
        a[0].hypot(a[1])
    }
}

impl JacobianForm {
    fn value(&self, x: &[f64; 2]) -> f64 {
        let d2 = Affine::twice_area(self.a, self.b).at(x);
        if !(d2 > 0.0) {
            return f64::INFINITY;
        }
        self.scale * norm(sub(*x, self.a)) * norm(sub(*x, self.b)) / d2
    }
    fn value_grad(&self, x: &[f64; 2]) -> (f64, [f64; 2]) {
        let area = Affine::twice_area(self.a, self.b);
        let d2 = area.at(x);
        let (da, db) = (sub(*x, self.a), sub(*x, self.b));
        let (la, lb) = (norm(da), norm(db));
        let q = self.scale * la * lb / d2;
        // ∇ log q = (x − a)/ℓ_a² + (x − b)/ℓ_b² − ∇2A / 2A.
        let g = [0, 1].map(|i| q * (da[i] / (la * la) + db[i] / (lb * lb) - area.g[i] / d2));
        (q, g)
    }
}

impl CrossRatioForm {
    fn value_grad(&self, x: &[f64; 2]) -> (f64, [f64; 2]) {
        let (dp, dq) = (sub(*x, self.p), sub(*x, self.q));
        let (lp, lq) = (norm(dp), norm(dq));
        if !(lq > 0.0) {
            return (f64::INFINITY, [f64::NAN; 2]);
        }
        let r = self.scale * lp / lq;
        if !(lp > 0.0) {
            return (r, [f64::NAN; 2]);
        }
        // ∇ log r = (x − p)/ℓ_p² − (x − q)/ℓ_q².
        (r, [0, 1].map(|i| r * (dp[i] / (lp * lp) - dq[i] / (lq * lq))))
    }
}

impl OppositeForm {
    /// Value and gradient: θ_x = atan2(2A_x, (a − x)·(b − x)), φ = (θ_x + θ_c)/2, q = scale
    /// (1 − sign cot φ), ∇q = scale sign / (2 sin² φ) ∇θ_x with ∇θ_x = (C ∇S − S ∇C) / (S² +
    /// C²), S = 2A_x, C = (a − x)·(b − x), ∇C = 2x − a − b. +inf where 2A_x ≤ 0.
    fn value_grad(&self, x: &[f64; 2]) -> (f64, [f64; 2]) {
        let area = Affine::twice_area(self.a, self.b);
        let s = area.at(x);
        if !(s > 0.0) {
            return (f64::INFINITY, [f64::NAN; 2]);
        }
        let c = dot(sub(self.a, *x), sub(self.b, *x));
        let phi = 0.5 * (s.atan2(c) + self.theta_c);
        let (sn, cs) = phi.sin_cos();
        let q = self.scale * (1.0 - self.sign * cs / sn);
        let r2 = s * s + c * c;
        let gc = [2.0 * x[0] - self.a[0] - self.b[0], 2.0 * x[1] - self.a[1] - self.b[1]];
        let k = self.scale * self.sign / (2.0 * sn * sn * r2);
        (q, [0, 1].map(|i| k * (c * area.g[i] - s * gc[i])))
    }
}

/// The largest circle inside the convex polygon p (counter-clockwise, four vertices): its
/// radius, centre, and the three edges it touches (the edge i runs from `p[i]` to `p[i + 1]`).
///
/// The linear program "maximise r with every edge line at signed distance ≥ r from y" has an
/// optimal vertex where three edge lines are tight: for each triple of edges the point
/// equidistant from their lines gives a radius r_T and centre y_T, and min(r_T, distance of
/// y_T to the fourth line) is the radius of a circle inside the quad, the largest of which is
/// the inradius (it is attained by the optimal triple).
pub fn inradius(p: &[[f64; 2]; 4]) -> Option<(f64, [f64; 2], [usize; 3])> {
    let mut lines = [([0.0; 2], 0.0); 4];
    for i in 0..4 {
        let e = sub(p[(i + 1) % 4], p[i]);
        let l = norm(e);
        if !(l > 0.0) {
            return None;
        }
        let n = [-e[1] / l, e[0] / l];
        lines[i] = (n, -dot(n, p[i]));
    }
    let mut best: Option<(f64, [f64; 2], [usize; 3])> = None;
    for skip in 0..4 {
        // The three sides other than `skip`, in order.
        let t: [usize; 3] = std::array::from_fn(|k| if k < skip { k } else { k + 1 });
        // n_i · y − r = −o_i for i in t.
        let m = t.map(|i| [lines[i].0[0], lines[i].0[1], -1.0]);
        let rhs = t.map(|i| -lines[i].1);
        let Some(z) = solve3(&m, &rhs) else { continue };
        let y = [z[0], z[1]];
        let r = z[2].min(dot(lines[skip].0, y) + lines[skip].1);
        if best.is_none_or(|(rb, _, _)| r > rb) {
            best = Some((r, y, t));
        }
    }
    best.filter(|b| b.0 > 0.0)
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// The inverse of a 3×3 matrix (None when singular).
fn inv3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let d = det3(m);
    if !(d.abs() > 1e-300) || !d.is_finite() {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let (r0, r1) = ((j + 1) % 3, (j + 2) % 3);
            let (c0, c1) = ((i + 1) % 3, (i + 2) % 3);
            inv[i][j] = (m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]) / d;
        }
    }
    Some(inv)
}

fn solve3(m: &[[f64; 3]; 3], b: &[f64; 3]) -> Option<[f64; 3]> {
    let inv = inv3(m)?;
    Some([0, 1, 2].map(|i| inv[i][0] * b[0] + inv[i][1] * b[1] + inv[i][2] * b[2]))
}

/// Gradients of the signed distance cross(q − p, y − p) / |q − p| from y to the line p→q with
/// respect to p and to q (y fixed).
fn line_distance_grads(p: [f64; 2], q: [f64; 2], y: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let (e, w) = (sub(q, p), sub(y, p));
    let l = norm(e);
    let c = cross(e, w);
    let l3 = l * l * l;
    let dq = [w[1] / l - c * e[0] / l3, -w[0] / l - c * e[1] / l3];
    let dp = [(-w[1] + e[1]) / l + c * e[0] / l3, (w[0] - e[0]) / l + c * e[1] / l3];
    (dp, dq)
}

impl InradiusForm {
    fn quad(&self, x: &[f64; 2]) -> [[f64; 2]; 4] {
        [*x, self.a, self.c, self.b]
    }
    fn convex(&self, x: &[f64; 2]) -> bool {
        Affine::twice_area(self.a, self.b).at(x) > 0.0
            && Affine::twice_area(self.a, self.c).at(x) > 0.0
            && Affine::twice_area(self.c, self.b).at(x) > 0.0
    }
    fn value(&self, x: &[f64; 2]) -> f64 {
        if !self.convex(x) {
            return f64::INFINITY;
        }
        match inradius(&self.quad(x)) {
            Some((r, _, _)) => self.scale / r,
            None => f64::INFINITY,
        }
    }
    /// Value and gradient: r from the optimal triple of tight edge lines, its gradient by
    /// implicit differentiation of that triple's equations M z = −o(x) (z = (y, r)):
    /// ∂r/∂x = −Σ_i (M⁻¹)_{r,i} ∂d_i/∂x, d_i the distance of the centre to line i.
    fn value_grad(&self, x: &[f64; 2]) -> (f64, [f64; 2]) {
        let p = self.quad(x);
        let Some((r, y, t)) = inradius(&p) else { return (f64::INFINITY, [f64::NAN; 2]) };
        let m = t.map(|i| {
            let e = sub(p[(i + 1) % 4], p[i]);
            let l = norm(e);
            [-e[1] / l, e[0] / l, -1.0]
        });
        let Some(inv) = inv3(&m) else { return (self.scale / r, [f64::NAN; 2]) };
        let mut gr = [0.0; 2];
        for (k, &i) in t.iter().enumerate() {
            // Edge 0 is x→a (x is its start), edge 3 is b→x (x its end); edges 1, 2 are fixed.
            let g = match i {
                0 => line_distance_grads(p[0], p[1], y).0,
                3 => line_distance_grads(p[3], p[0], y).1,
                _ => continue,
            };
            gr[0] -= inv[2][k] * g[0];
            gr[1] -= inv[2][k] * g[1];
        }
        let q = self.scale / r;
        (q, [-q / r * gr[0], -q / r * gr[1]])
    }
}

/// Reference sizes of the square of side 1.
pub mod reference {
    /// Smallest containing radius 1/√2.
    pub const CIRCUMRADIUS: f64 = std::f64::consts::FRAC_1_SQRT_2;
    /// Diameter √2.
    pub const DIAMETER: f64 = std::f64::consts::SQRT_2;
    /// Inradius 1/2.
    pub const INRADIUS: f64 = 0.5;
}

/// An affine function with every coefficient scaled.
#[inline]
fn scaled(f: Affine, s: f64) -> Affine {
    Affine { c: f.c * s, g: [f.g[0] * s, f.g[1] * s] }
}
#[inline]
fn plus(f: Affine, o: Affine) -> Affine {
    Affine { c: f.c + o.c, g: [f.g[0] + o.g[0], f.g[1] + o.g[1]] }
}

/// Calls `out` on each piece of `criterion` (weight `weight`, reference length `h`) on the
/// quad (x, a, c, b) of cell `cell` (see the module docs), constants included.
#[allow(clippy::too_many_arguments)]
pub fn for_each_quad_piece(
    criterion: Criterion,
    a: [f64; 2],
    c: [f64; 2],
    b: [f64; 2],
    h: f64,
    weight: f64,
    cell: u32,
    out: &mut impl FnMut(StarPiece),
) {
    use Criterion as C;
    let w = weight;
    let ax = Affine::twice_area(a, b);
    let aa = Affine::twice_area(a, c);
    let ab = Affine::twice_area(c, b);
    let zero = (0.0, [0.0, 0.0]);
    let area2 = [ax, aa, ab];
    let frac = |role: QuadRole,
                guard: u8,
                lin: Affine,
                norms: [(f64, [f64; 2]); 2],
                quad: (f64, [f64; 2]),
                den: Affine| StarPiece {
        cell,
        criterion,
        role: PieceRole::Quad(role),
        guard,
        form: StarForm::Planar(Form::Frac(FracForm { lin, norms, quad, den, area2: area2[guard as usize] })),
    };
    let constant = |role: QuadRole, v: f64| StarPiece {
        cell,
        criterion,
        role: PieceRole::Quad(role),
        guard: 0,
        form: StarForm::Planar(Form::Constant(v)),
    };
    let (lab, lac, lcb) = (norm(sub(b, a)), norm(sub(c, a)), norm(sub(b, c)));
    let mab = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    // Twice the area of the fixed triangle (a, c, b), and its corner at c.
    let k_acb = cross(sub(c, a), sub(b, a));
    let dot_c = dot(sub(a, c), sub(b, c));
    match criterion {
        C::MinAngle | C::MaxAngle => {
            // s = +1: 1 + cot θ; s = −1: 1 − cot θ. (a − x)·(b − x) = |x − m|² − L²/4.
            let s = if criterion == C::MinAngle { 1.0 } else { -1.0 };
            out(frac(
                QuadRole::AngleX,
                0,
                plus(scaled(ax, w), Affine::constant(-s * w * lab * lab / 4.0)),
                [zero, zero],
                (s * w, mab),
                ax,
            ));
            out(frac(
                QuadRole::AngleA,
                1,
                plus(scaled(aa, w), scaled(Affine::dot_from(sub(c, a), a), s * w)),
                [zero, zero],
                zero,
                aa,
            ));
            out(frac(
                QuadRole::AngleB,
                2,
                plus(scaled(ab, w), scaled(Affine::dot_from(sub(c, b), b), s * w)),
                [zero, zero],
                zero,
                ab,
            ));
            out(constant(QuadRole::AngleX, w * (1.0 + s * dot_c / k_acb)));
        }
        C::MinArea => {
            // A = (2A_x + k_acb) / 2.
            let den = scaled(plus(ax, Affine::constant(k_acb)), 0.5);
            out(frac(QuadRole::Area, 0, Affine::constant(w * h * h), [zero, zero], zero, den));
        }
        C::MaxArea => {
            let num = scaled(plus(ax, Affine::constant(k_acb)), 0.5 * w);
            out(frac(QuadRole::Area, 0, num, [zero, zero], zero, Affine::constant(h * h)));
        }
        C::MaxEdge => {
            out(frac(QuadRole::EdgeXA, 0, Affine::constant(0.0), [(w, a), zero], zero, Affine::constant(h)));
            out(frac(QuadRole::EdgeXB, 0, Affine::constant(0.0), [(w, b), zero], zero, Affine::constant(h)));
            out(constant(QuadRole::EdgeXA, w * lac.max(lcb) / h));
        }
        C::MaxDiameter => {
            let hd = reference::DIAMETER * h;
            out(frac(QuadRole::EdgeXA, 0, Affine::constant(0.0), [(w, a), zero], zero, Affine::constant(hd)));
            out(frac(QuadRole::EdgeXB, 0, Affine::constant(0.0), [(w, b), zero], zero, Affine::constant(hd)));
            out(frac(
                QuadRole::DiagonalXC,
                0,
                Affine::constant(0.0),
                [(w, c), zero],
                zero,
                Affine::constant(hd),
            ));
            out(constant(QuadRole::DiagonalXC, w * lac.max(lcb).max(lab) / hd));
        }
        C::MaxPerimeter => {
            let s = w / (4.0 * h);
            out(frac(
                QuadRole::Perimeter,
                0,
                Affine::constant(s * (lac + lcb)),
                [(s, a), (s, b)],
                zero,
                Affine::constant(1.0),
            ));
        }
        C::MinWidth => {
            let s = w * h;
            let o = Affine::constant(0.0);
            out(frac(QuadRole::WidthXtoAC, 1, Affine::constant(s * lac), [zero, zero], zero, aa));
            out(frac(QuadRole::WidthXtoCB, 2, Affine::constant(s * lcb), [zero, zero], zero, ab));
            out(frac(QuadRole::WidthAtoBX, 0, o, [(s, b), zero], zero, ax));
            out(frac(QuadRole::WidthBtoXA, 0, o, [(s, a), zero], zero, ax));
            out(frac(QuadRole::WidthCtoXA, 1, o, [(s, a), zero], zero, aa));
            out(frac(QuadRole::WidthCtoBX, 2, o, [(s, b), zero], zero, ab));
            // a to the line cb and b to the line ac: 2A(a, c, b) over the edge.
            out(constant(QuadRole::WidthXtoAC, s * lcb.max(lac) / k_acb));
        }
        C::MaxContainingRadius => {
            let s = w / (reference::CIRCUMRADIUS * h);
            for (k, (p, q)) in [(a, b), (a, c), (c, b)].into_iter().enumerate() {
                out(StarPiece {
                    cell,
                    criterion,
                    role: PieceRole::Quad(QuadRole::Containing(k as u8)),
                    guard: k as u8,
                    form: StarForm::Planar(Form::Containing(ContainingForm { a: p, b: q, scale: s })),
                });
                out(constant(QuadRole::Containing(k as u8), s * norm(sub(q, p)) / 2.0));
            }
            let fixed = crate::quality::triangle::containing_radius(&[a, c, b]);
            out(constant(QuadRole::Containing(0), s * fixed));
        }
        C::MinInradius => {
            out(StarPiece {
                cell,
                criterion,
                role: PieceRole::Quad(QuadRole::Inradius),
                guard: 0,
                form: StarForm::Inradius(InradiusForm { a, c, b, scale: w * reference::INRADIUS * h }),
            });
        }
        C::MinScaledJacobian => {
            out(StarPiece {
                cell,
                criterion,
                role: PieceRole::Quad(QuadRole::JacobianX),
                guard: 0,
                form: StarForm::Jacobian(JacobianForm { a, b, scale: w }),
            });
            let o = Affine::constant(0.0);
            out(frac(QuadRole::JacobianA, 1, o, [(w * lac, a), zero], zero, aa));
            out(frac(QuadRole::JacobianB, 2, o, [(w * lcb, b), zero], zero, ab));
            out(constant(QuadRole::JacobianX, w * lac * lcb / k_acb));
        }
        C::MaxCrossRatio => {
            // ρ = ℓ_a |cb| / (|ac| ℓ_b): the sides xa and cb are opposite, and ac and bx.
            let mut side = |role, p, q, scale| {
                out(StarPiece {
                    cell,
                    criterion,
                    role: PieceRole::Quad(role),
                    guard: 0,
                    form: StarForm::CrossRatio(CrossRatioForm { p, q, scale }),
                })
            };
            side(QuadRole::CrossRatioA, a, b, w * lcb / lac);
            side(QuadRole::CrossRatioB, b, a, w * lac / lcb);
        }
        C::MaxOppositeAngleSum => {
            let theta_c = k_acb.atan2(dot_c);
            for (role, sign) in [(QuadRole::OppositeXC, 1.0), (QuadRole::OppositeAB, -1.0)] {
                out(StarPiece {
                    cell,
                    criterion,
                    role: PieceRole::Quad(role),
                    guard: 0,
                    form: StarForm::Opposite(OppositeForm { a, b, theta_c, sign, scale: w }),
                });
            }
        }
        _ => {}
    }
}

/// Calls `out` on each piece of `criterion` on the triangle (x, a, b) (the planar pieces of
/// [`planar::for_each_piece`], as star pieces; for the quad criteria with a triangle meaning,
/// see [`has_triangle_meaning`]: `min-width` has the pieces of `min-altitude`, `max-diameter`
/// those of `max-edge`, and `min-scaled-jacobian` (√3/2) ℓ_a ℓ_b / 2A at x — not
/// quasi-convex, as the quad's — and (√3/2) |ab| ℓ_a / 2A, (√3/2) |ab| ℓ_b / 2A at a and b,
/// wedges).
pub fn for_each_triangle_piece(
    criterion: Criterion,
    a: [f64; 2],
    b: [f64; 2],
    h: f64,
    weight: f64,
    cell: u32,
    out: &mut impl FnMut(StarPiece),
) {
    let meaning = match criterion {
        Criterion::MinWidth => Criterion::MinAltitude,
        Criterion::MaxDiameter => Criterion::MaxEdge,
        Criterion::MinScaledJacobian => {
            use planar::Corner;
            let s = weight * planar::reference::ALTITUDE;
            let area = Affine::twice_area(a, b);
            let lab = norm(sub(b, a));
            let zero = (0.0, [0.0, 0.0]);
            out(StarPiece {
                cell,
                criterion,
                role: PieceRole::Triangle(Role::Angle(Corner::Moving)),
                guard: 0,
                form: StarForm::Jacobian(JacobianForm { a, b, scale: s }),
            });
            for (corner, p) in [(Corner::A, a), (Corner::B, b)] {
                let f = FracForm {
                    lin: Affine::constant(0.0),
                    norms: [(s * lab, p), zero],
                    quad: zero,
                    den: area,
                    area2: area,
                };
                out(StarPiece {
                    cell,
                    criterion,
                    role: PieceRole::Triangle(Role::Angle(corner)),
                    guard: 0,
                    form: StarForm::Planar(Form::Frac(f)),
                });
            }
            return;
        }
        c => c,
    };
    planar::for_each_piece(meaning, a, b, h, weight, cell, &mut |p| {
        out(StarPiece {
            cell,
            criterion,
            role: PieceRole::Triangle(p.role),
            guard: 0,
            form: StarForm::Planar(p.form),
        })
    });
}

/// The pieces of `criterion` on the quad (x, a, c, b) (see [`for_each_quad_piece`]).
pub fn quad_pieces(
    criterion: Criterion,
    a: [f64; 2],
    c: [f64; 2],
    b: [f64; 2],
    h: f64,
    weight: f64,
) -> Vec<StarPiece> {
    let mut out = Vec::new();
    for_each_quad_piece(criterion, a, c, b, h, weight, u32::MAX, &mut |p| out.push(p));
    out
}

/// The unweighted badness of `criterion` on the quad (x, a, c, b) as the maximum of its
/// pieces (+inf when not strictly convex, floating point). The mesh-level badness
/// ([`program::quad_badness`]) is written independently; the tests compare the two.
pub fn quad_piece_badness(
    criterion: Criterion,
    x: [f64; 2],
    a: [f64; 2],
    c: [f64; 2],
    b: [f64; 2],
    h: f64,
) -> f64 {
    let convex = [Affine::twice_area(a, b), Affine::twice_area(a, c), Affine::twice_area(c, b)]
        .iter()
        .all(|f| f.at(&x) > 0.0);
    if !convex {
        return f64::INFINITY;
    }
    let mut worst = f64::NEG_INFINITY;
    for p in quad_pieces(criterion, a, c, b, h, 1.0) {
        worst = worst.max(p.value(&x));
    }
    worst
}
