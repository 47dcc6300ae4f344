//! Planar triangle criteria as constraint families (paper, section 3 and Fig. 2).
//!
//! Every criterion of a triangle Δ(x) = (x, a, b), with moving vertex x and fixed vertices a, b
//! (counter-clockwise, so that twice the signed area 2A(x) = cross(b − a, x − a) is positive on
//! the valid side), is split into *pieces*: one smooth level function per angle, altitude or
//! edge, so that the element's badness is the maximum of its pieces and each piece is a nested
//! convex family (a quasi-convex function of x). The solver minimises the maximum over all the
//! pieces of the star.
//!
//! # Level functions (badness: smaller is better) and their feasible regions
//!
//! Notation: L = |b − a|, m = (a + b)/2, ℓ_a = |x − a|, ℓ_b = |x − b|, 2A = 2A(x) (affine in x),
//! h = the cell's reference length (see [`crate::criteria::Spec`]) in the frame's units. Shape criteria are
//! normalised to 1 on the equilateral triangle, size criteria to 1 on the equilateral triangle of
//! side h. All fractional pieces have the form q = N/D with N convex and D affine and positive on
//! the valid side, so they are pseudo-convex there and {q ≤ t} = {N − tD ≤ 0} is convex.
//!
//! | criterion | piece | q | region {q ≤ t} (Fig. 2) |
//! |---|---|---|---|
//! | min-angle | angle at x | √3 (a−x)·(b−x) / 2A = √3 cot θ_x | disk with chord ab (2e) |
//! | min-angle | angle at a (b) | √3 (b−a)·(x−a) / 2A | halfplane through a (2d) |
//! | max-external-angle | angle at a (b) | 2 − √3 cot θ_a | halfplane through a (2c) |
//! | min-area | area | A_h / A, A_h = (√3/4) h² | halfplane parallel to ab (2b) |
//! | max-area | area | A / A_h | halfplane parallel to ab (2a) |
//! | min-altitude | from x | α_h L / 2A, α_h = (√3/2) h | halfplane parallel to ab (2b) |
//! | min-altitude | from a (b) | α_h ℓ_b / 2A | halfplane through b (2d) |
//! | max-external-altitude | from x | 2A / (α_h L) | halfplane parallel to ab (2a) |
//! | max-edge | xa (xb) | ℓ_a / h | disk about a; both: the lune (2h) |
//! | max-edge | ab | L / h | constant |
//! | max-aspect-ratio | xa (xb) | (√3/2) ℓ_a² / 2A | disk tangent to ab at a (2f) |
//! | max-aspect-ratio | ab | (√3/2) L² / 2A | halfplane parallel to ab (2b) |
//! | max-perimeter | triangle | (L + ℓ_a + ℓ_b) / 3h | ellipse with foci a, b (2g) |
//! | max-containing-radius | triangle | R_c / (h/√3) | three arcs (2i), see below |
//! | min-inradius | triangle | ρ_h (L + ℓ_a + ℓ_b) / 2A, ρ_h = h/(2√3) | convex (paper's f'' argument) |
//! | min-area-length-ratio | triangle | (L² + ℓ_a² + ℓ_b²) / (2√3 · 2A) | disk centred on the bisector of ab |
//! | max-angle | angle at x | 2 − √3 cot θ_x | complement of a disk: **not convex** |
//! | max-angle | angle at a (b) | 2 − √3 cot θ_a | halfplane through a (2c) |
//! | max-circumradius | triangle | R / (h/√3), R = L ℓ_a ℓ_b / (2 · 2A) | disk minus disk: **not convex** |
//!
//! The min-angle piece at x is the paper's Fig. 2e: the locus {θ_x ≥ θ} is the union (acute θ)
//! of two disks with chord ab; with the kernel constraint only the disk on the valid side
//! remains, which is exactly the convex set {N − tD ≤ 0} intersected with {2A > 0}. The angle
//! pieces at a fixed vertex are linear-fractional, their level sets halfplanes through that
//! vertex (Fig. 2c, d). For max-external-angle the transform 2 − √3 cot θ mirrors min-angle's
//! √3 cot θ about the equilateral value 1; it is negative when the angle is below 30°, which
//! only ever ranks such an angle as harmless.
//!
//! The smallest containing circle (Fig. 2i) has radius ℓ_max/2 when some angle is at least
//! 90° and the circumradius R = L ℓ_a ℓ_b / (2 · 2A) otherwise. Inside the disk with diameter
//! ab (angle at x ≥ 90°) it is the constant L/2, so the element's value is split into the
//! constant piece L/2 and a continuously shrinking piece equal to R_c outside that disk and to
//! |x − m| inside it (concentric disks, all inside the diameter disk); their maximum is R_c, and
//! the shrinking piece gives the solver a unique optimum (the point above the edge's midpoint)
//! where the constant one would give a whole region.
//!
//! The paper's minimum-inradius argument (section 3, "Inradius") shows the regions are convex;
//! here the same follows from the fractional form: {ρ_h P ≤ t · 2A} is a second-order cone
//! condition (sum of norms below an affine function).
//!
//! `max-angle` and `max-circumradius` are the criteria here that are not quasi-convex (paper,
//! section 3 "Angle": the region where the angle at the moving vertex is at most θ is the
//! complement of a disk; "Circumradius": {R ≤ ρ} is a disk minus a disk, both through a and
//! b). Their pieces report [`FamilyKind::NotQuasiConvex`] (the angle's numerator is concave; the
//! circumradius piece is the radius L ℓ_a ℓ_b / (2 · 2A) itself, with its x-independent floor
//! L/2 as a constant piece). Their regions, like the circle criteria's and `max-edge`'s, are
//! halfplanes, disks and complements of disks at every level ([`PlanarPiece::lifted`]), so a
//! program of such pieces is solved exactly by the lifting of [`crate::qcp::lifting`]
//! (Theorem 5); mixed with any other criterion, by local descent.

//!
//! Pieces that do not depend on x (the fixed edge of max-edge, the L/2 floor of the containing
//! circle) are [`Form::Constant`]: they count in an element's badness but are left out of the
//! program (they bound the optimum from below and never move the vertex).

pub mod place;
pub mod program;
pub mod slide;

use crate::criteria::Criterion;
use crate::qcp::{CircleFamily, Family, FamilyKind, Frac, Level, LiftedFamily};

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// A corner of the triangle (x, a, b).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Corner {
    /// The moving vertex x.
    Moving,
    /// The first fixed vertex a.
    A,
    /// The second fixed vertex b.
    B,
}

/// A side of the triangle (x, a, b).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// The moving edge xa.
    XA,
    /// The moving edge xb.
    XB,
    /// The fixed edge ab.
    AB,
}

/// Which part of an element a piece measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// The angle at a corner.
    Angle(Corner),
    /// The area.
    Area,
    /// The altitude from a corner onto the opposite side.
    Altitude(Corner),
    /// The length of a side.
    Edge(Side),
    /// A side over the altitude onto it.
    Aspect(Side),
    /// The perimeter.
    Perimeter,
    /// The smallest containing circle (`Edge(Side::AB)`-like floor or the shrinking part).
    ContainingCircle,
    /// The inradius.
    Inradius,
    /// Bank and Smith's area over the sum of squared edge lengths.
    AreaLengthRatio,
    /// The circumcircle (`max-circumradius`: the radius, or its x-independent floor L/2).
    Circumcircle,
}

/// An affine function c + g · x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    /// Constant term.
    pub c: f64,
    /// Gradient.
    pub g: [f64; 2],
}

impl Affine {
    /// Value at x.
    #[inline]
    pub fn at(&self, x: &[f64; 2]) -> f64 {
        self.c + self.g[0] * x[0] + self.g[1] * x[1]
    }
    fn scaled(self, s: f64) -> Affine {
        Affine { c: self.c * s, g: [self.g[0] * s, self.g[1] * s] }
    }
    fn plus(self, o: Affine) -> Affine {
        Affine { c: self.c + o.c, g: [self.g[0] + o.g[0], self.g[1] + o.g[1]] }
    }
    /// Twice the signed area of (x, a, b): cross(b − a, x − a).
    pub fn twice_area(a: [f64; 2], b: [f64; 2]) -> Affine {
        let e = [b[0] - a[0], b[1] - a[1]];
        Affine { c: a[0] * e[1] - a[1] * e[0], g: [-e[1], e[0]] }
    }
    /// (u) · (x − p).
    pub fn dot_from(u: [f64; 2], p: [f64; 2]) -> Affine {
        Affine { c: -(u[0] * p[0] + u[1] * p[1]), g: u }
    }
    /// A constant.
    pub fn constant(c: f64) -> Affine {
        Affine { c, g: [0.0, 0.0] }
    }
}

/// q = N/D with N = affine + Σ c_i |x − p_i| + s |x − m|² (convex when c_i, s ≥ 0) and D affine,
/// evaluated on the domain {2A(x) > 0, D(x) > 0}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FracForm {
    /// Affine part of N.
    pub lin: Affine,
    /// Norm terms c |x − p| of N (c = 0 for unused slots).
    pub norms: [(f64, [f64; 2]); 2],
    /// Quadratic term s |x − m|² of N.
    pub quad: (f64, [f64; 2]),
    /// Denominator D (affine).
    pub den: Affine,
    /// Twice the element's signed area (the domain is where it is positive).
    pub area2: Affine,
}

/// A fractional form without norm terms, expanded: N = s |x|² + p · x + c, D = g · x + e.
#[derive(Clone, Copy, Debug)]
pub struct Expanded {
    /// See the type docs.
    pub s: f64,
    /// See the type docs.
    pub p: [f64; 2],
    /// See the type docs.
    pub c: f64,
    /// See the type docs.
    pub g: [f64; 2],
    /// See the type docs.
    pub e: f64,
}

impl FracForm {
    /// N and D expanded (`None` when N has a norm term).
    #[inline]
    pub fn expanded(&self) -> Option<Expanded> {
        if self.norms.iter().any(|n| n.0 != 0.0) {
            return None;
        }
        // s |x − m|² + lin = s |x|² + (lin.g − 2 s m) · x + (s |m|² + lin.c).
        let (s, m) = self.quad;
        Some(Expanded {
            s,
            p: [self.lin.g[0] - 2.0 * s * m[0], self.lin.g[1] - 2.0 * s * m[1]],
            c: s * dot2(m, m) + self.lin.c,
            g: self.den.g,
            e: self.den.c,
        })
    }

    /// The form as a circle family with guard halfspace `guard` and no pivot (`None` when it
    /// has a norm term or a negative quadratic one): see [`PlanarPiece::circle_with_keys`].
    #[inline]
    pub fn circle(&self, guard: usize) -> Option<CircleFamily> {
        if !(self.quad.0 >= 0.0) {
            return None;
        }
        let Expanded { s, p, c, g, e } = self.expanded()?;
        Some(CircleFamily { s, p, c, g, e, guard: u32::try_from(guard).ok()?, pivot: 0 })
    }
}

/// The containing-circle piece (see the module docs), scaled by `scale` (weight over the
/// reference radius).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContainingForm {
    /// First fixed vertex.
    pub a: [f64; 2],
    /// Second fixed vertex.
    pub b: [f64; 2],
    /// Factor applied to the radius.
    pub scale: f64,
}

/// The level function of a piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Form {
    /// A fractional form N/D.
    Frac(FracForm),
    /// The containing circle's shrinking part.
    Containing(ContainingForm),
    /// The circumradius (`max-circumradius`; not quasi-convex, see the module docs).
    Circumradius(ContainingForm),
    /// A constant (independent of x): never passed to the solver.
    Constant(f64),
}

/// One smooth piece of one criterion on one triangle of a star: a [`Family<2>`] whose value
/// is already weighted, in the program's common unit of t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarPiece {
    /// Mesh cell the piece belongs to (or `u32::MAX` when built outside a mesh).
    pub cell: u32,
    /// Criterion the piece belongs to.
    pub criterion: Criterion,
    /// What it measures.
    pub role: Role,
    /// Its level function.
    pub form: Form,
}

#[inline]
fn sub2(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
/// |a|: the square root of the sum of squares while that is a normal number (no overflow or
/// underflow: within a few ulps of the exact norm, several times cheaper than `hypot`),
/// `hypot` otherwise.
#[inline]
fn norm2(a: [f64; 2]) -> f64 {
    let s = a[0] * a[0] + a[1] * a[1];
    if s.is_normal() && s < 1e300 {
        s.sqrt()
    } else {
        a[0].hypot(a[1])
    }
}
#[inline]
fn dot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl FracForm {
    /// N(x) alone (the same sums, in the same order, as [`Self::numerator`]).
    #[inline]
    fn numerator_value(&self, x: &[f64; 2]) -> f64 {
        let mut n = self.lin.at(x);
        for &(c, p) in &self.norms {
            if c != 0.0 {
                n += c * norm2(sub2(*x, p));
            }
        }
        let (s, m) = self.quad;
        if s != 0.0 {
            let d = sub2(*x, m);
            n += s * dot2(d, d);
        }
        n
    }
    /// N(x) and ∇N(x) (as [`Self::numerator`], without the Hessian).
    #[inline]
    fn numerator_grad(&self, x: &[f64; 2]) -> (f64, [f64; 2]) {
        let mut n = self.lin.at(x);
        let mut g = self.lin.g;
        for &(c, p) in &self.norms {
            if c == 0.0 {
                continue;
            }
            let d = sub2(*x, p);
            let l = norm2(d);
            n += c * l;
            if l > 0.0 {
                g[0] += c * (d[0] / l);
                g[1] += c * (d[1] / l);
            }
        }
        let (s, m) = self.quad;
        if s != 0.0 {
            let d = sub2(*x, m);
            n += s * dot2(d, d);
            g[0] += 2.0 * s * d[0];
            g[1] += 2.0 * s * d[1];
        }
        (n, g)
    }
    /// N(x), ∇N(x) and ∇²N(x).
    fn numerator(&self, x: &[f64; 2]) -> (f64, [f64; 2], [[f64; 2]; 2]) {
        let mut n = self.lin.at(x);
        let mut g = self.lin.g;
        let mut h = [[0.0; 2]; 2];
        for &(c, p) in &self.norms {
            if c == 0.0 {
                continue;
            }
            let d = sub2(*x, p);
            let l = norm2(d);
            n += c * l;
            if l > 0.0 {
                let u = [d[0] / l, d[1] / l];
                g[0] += c * u[0];
                g[1] += c * u[1];
                for i in 0..2 {
                    for j in 0..2 {
                        let id = if i == j { 1.0 } else { 0.0 };
                        h[i][j] += c * (id - u[i] * u[j]) / l;
                    }
                }
            }
        }
        let (s, m) = self.quad;
        if s != 0.0 {
            let d = sub2(*x, m);
            n += s * dot2(d, d);
            g[0] += 2.0 * s * d[0];
            g[1] += 2.0 * s * d[1];
            h[0][0] += 2.0 * s;
            h[1][1] += 2.0 * s;
        }
        (n, g, h)
    }
    #[inline]
    fn in_domain(&self, x: &[f64; 2]) -> Option<f64> {
        let d = self.den.at(x);
        if self.area2.at(x) > 0.0 && d > 0.0 {
            Some(d)
        } else {
            None
        }
    }
    #[inline]
    fn value(&self, x: &[f64; 2]) -> f64 {
        match self.in_domain(x) {
            Some(d) => self.numerator_value(x) / d,
            None => f64::INFINITY,
        }
    }
    #[inline]
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        let d = self.den.at(x);
        let (n, gn) = self.numerator_grad(x);
        let q = n / d;
        [(gn[0] - q * self.den.g[0]) / d, (gn[1] - q * self.den.g[1]) / d]
    }
    fn hess(&self, x: &[f64; 2]) -> [[f64; 2]; 2] {
        // q = N/D with D affine: D ∇²q = ∇²N − ∇q ∇Dᵀ − ∇D ∇qᵀ.
        let d = self.den.at(x);
        let (n, gn, hn) = self.numerator(x);
        let q = n / d;
        let gd = self.den.g;
        let gq = [(gn[0] - q * gd[0]) / d, (gn[1] - q * gd[1]) / d];
        let mut h = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                h[i][j] = (hn[i][j] - gq[i] * gd[j] - gd[i] * gq[j]) / d;
            }
        }
        h
    }
    fn frac(&self, x: &[f64; 2]) -> Frac<2> {
        let (n, gn, hn) = self.numerator(x);
        Frac { n, gn, hn, d: self.den.at(x), gd: self.den.g, hd: [[0.0; 2]; 2] }
    }
}

/// Which regime of the containing circle applies at x.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Regime {
    /// Angle at x ≥ 90°: the shrinking part is |x − m|.
    Inside,
    /// Angle at a ≥ 90°: ℓ_b / 2.
    ObtuseA,
    /// Angle at b ≥ 90°: ℓ_a / 2.
    ObtuseB,
    /// Acute: the circumradius.
    Acute,
}

impl ContainingForm {
    fn regime(&self, x: &[f64; 2]) -> Regime {
        let (a, b) = (self.a, self.b);
        if dot2(sub2(a, *x), sub2(b, *x)) <= 0.0 {
            Regime::Inside
        } else if dot2(sub2(b, a), sub2(*x, a)) <= 0.0 {
            Regime::ObtuseA
        } else if dot2(sub2(a, b), sub2(*x, b)) <= 0.0 {
            Regime::ObtuseB
        } else {
            Regime::Acute
        }
    }
    /// Unscaled value of the shrinking part (2A > 0 assumed): as [`Self::eval`], without
    /// the derivatives.
    fn radius(&self, x: &[f64; 2]) -> f64 {
        let (a, b) = (self.a, self.b);
        match self.regime(x) {
            Regime::Inside => norm2(sub2(*x, [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0])),
            Regime::ObtuseA => 0.5 * norm2(sub2(*x, b)),
            Regime::ObtuseB => 0.5 * norm2(sub2(*x, a)),
            Regime::Acute => {
                let d2 = Affine::twice_area(a, b).at(x);
                let (la, lb) = (norm2(sub2(*x, a)), norm2(sub2(*x, b)));
                norm2(sub2(b, a)) * la * lb / (2.0 * d2)
            }
        }
    }
    /// Unscaled value and gradient of the shrinking part (2A > 0 assumed): as
    /// [`Self::eval`], without the Hessian.
    fn radius_grad(&self, x: &[f64; 2]) -> (f64, [f64; 2]) {
        let (a, b) = (self.a, self.b);
        let half_norm = |p: [f64; 2], c: f64| {
            let d = sub2(*x, p);
            let l = norm2(d);
            let u = if l > 0.0 { [d[0] / l, d[1] / l] } else { [0.0, 0.0] };
            (c * l, [c * u[0], c * u[1]])
        };
        match self.regime(x) {
            Regime::Inside => half_norm([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0], 1.0),
            Regime::ObtuseA => half_norm(b, 0.5),
            Regime::ObtuseB => half_norm(a, 0.5),
            Regime::Acute => {
                let area2 = Affine::twice_area(a, b);
                let d2 = area2.at(x);
                let (da, db) = (sub2(*x, a), sub2(*x, b));
                let (la, lb) = (norm2(da), norm2(db));
                let r = norm2(sub2(b, a)) * la * lb / (2.0 * d2);
                let g = area2.g;
                let glog = [
                    da[0] / la / la + db[0] / lb / lb - g[0] / d2,
                    da[1] / la / la + db[1] / lb / lb - g[1] / d2,
                ];
                (r, [r * glog[0], r * glog[1]])
            }
        }
    }
    /// Unscaled value, gradient and Hessian of the shrinking part (2A > 0 assumed).
    fn eval(&self, x: &[f64; 2]) -> (f64, [f64; 2], [[f64; 2]; 2]) {
        let (a, b) = (self.a, self.b);
        let half_norm = |p: [f64; 2], c: f64| {
            let d = sub2(*x, p);
            let l = norm2(d);
            let u = if l > 0.0 { [d[0] / l, d[1] / l] } else { [0.0, 0.0] };
            let mut h = [[0.0; 2]; 2];
            if l > 0.0 {
                for i in 0..2 {
                    for j in 0..2 {
                        let id = if i == j { 1.0 } else { 0.0 };
                        h[i][j] = c * (id - u[i] * u[j]) / l;
                    }
                }
            }
            (c * l, [c * u[0], c * u[1]], h)
        };
        match self.regime(x) {
            Regime::Inside => half_norm([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0], 1.0),
            Regime::ObtuseA => half_norm(b, 0.5),
            Regime::ObtuseB => half_norm(a, 0.5),
            Regime::Acute => self.circumradius(x),
        }
    }
    /// Unscaled circumradius L ℓ_a ℓ_b / (2 · 2A), its gradient and Hessian (2A > 0 assumed):
    /// the acute regime of the containing circle, and the `max-circumradius` piece everywhere.
    fn circumradius(&self, x: &[f64; 2]) -> (f64, [f64; 2], [[f64; 2]; 2]) {
        let (a, b) = (self.a, self.b);
        let area2 = Affine::twice_area(a, b);
        let d2 = area2.at(x);
        let (da, db) = (sub2(*x, a), sub2(*x, b));
        let (la, lb) = (norm2(da), norm2(db));
        let l = norm2(sub2(b, a));
        let r = l * la * lb / (2.0 * d2);
        let ua = [da[0] / la, da[1] / la];
        let ub = [db[0] / lb, db[1] / lb];
        let g = area2.g;
        let glog = [ua[0] / la + ub[0] / lb - g[0] / d2, ua[1] / la + ub[1] / lb - g[1] / d2];
        let mut h = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                let id = if i == j { 1.0 } else { 0.0 };
                let hlog = (id - 2.0 * ua[i] * ua[j]) / (la * la)
                    + (id - 2.0 * ub[i] * ub[j]) / (lb * lb)
                    + g[i] * g[j] / (d2 * d2);
                h[i][j] = r * (hlog + glog[i] * glog[j]);
            }
        }
        (r, [r * glog[0], r * glog[1]], h)
    }
    fn valid(&self, x: &[f64; 2]) -> bool {
        Affine::twice_area(self.a, self.b).at(x) > 0.0
    }
}

impl PlanarPiece {
    /// Whether the piece does not depend on x (left out of the program).
    pub fn is_constant(&self) -> bool {
        matches!(self.form, Form::Constant(_))
    }
}

impl PlanarPiece {
    /// The piece as a circle family (sublevel sets disks or halfplanes, see
    /// [`crate::qcp::circles`]) with guard halfspace `guard`, when its form allows: a fractional
    /// form without norm terms and with a nonnegative quadratic term (and a guard index that
    /// fits in 32 bits).
    pub fn circle(&self, guard: usize) -> Option<CircleFamily> {
        self.circle_with_keys(guard, [0, 0])
    }

    /// [`PlanarPiece::circle`] with the tie keys of the fixed vertices a and b (see
    /// [`CircleFamily::pivot`]): the angle at a fixed vertex pivots about it.
    pub fn circle_with_keys(&self, guard: usize, keys: [u32; 2]) -> Option<CircleFamily> {
        let Form::Frac(f) = &self.form else { return None };
        let mut c = f.circle(guard)?;
        c.pivot = match self.role {
            Role::Angle(Corner::A) if c.s == 0.0 => keys[0],
            Role::Angle(Corner::B) if c.s == 0.0 => keys[1],
            _ => 0,
        };
        Some(c)
    }

    /// The square of the piece as a circle family with guard halfspace `guard`, when the piece
    /// is a weighted distance w |x − p| / h (the `max-edge` pieces: a fractional form with one
    /// norm term, no other term of x and a positive constant denominator): (w / h)² |x − p|²,
    /// whose sublevel sets are the disks about p. The maximum of such pieces is the square
    /// root of the maximum of their squares, so a program of them alone is solved on the
    /// squares (see [`crate::criteria::Spec::squared_circles`]).
    pub fn squared_circle(&self, guard: usize) -> Option<CircleFamily> {
        let Form::Frac(f) = &self.form else { return None };
        let [(w, p), (0.0, _)] = f.norms else { return None };
        let plain = f.lin.g == [0.0, 0.0] && f.lin.c == 0.0 && f.quad.0 == 0.0 && f.den.g == [0.0, 0.0];
        if !(plain && w > 0.0 && f.den.c > 0.0) {
            return None;
        }
        let k = w / f.den.c;
        let s = k * k;
        Some(CircleFamily {
            s,
            p: [-2.0 * s * p[0], -2.0 * s * p[1]],
            c: s * dot2(p, p),
            g: [0.0, 0.0],
            e: 1.0,
            guard: u32::try_from(guard).ok()?,
            pivot: 0,
        })
    }
}

impl PlanarPiece {
    /// The piece as families of the lifted program of [`crate::qcp::lifting`] (regions
    /// halfplanes, disks or complements of disks at every level), handed to `out` with guard
    /// halfspace `guard`: a fractional form without norm terms (any sign of its quadratic term:
    /// the angle at the moving vertex of `max-angle` is a complement), the square of a weighted
    /// distance ([`PlanarPiece::squared_circle`], level map t ↦ t²), or the circumradius as two
    /// families in the signed distance d of the circumcentre from the midpoint m of ab,
    /// d = L (|x − m|² − L²/4) / (2 · 2A): R = √(d² + L²/4) ≤ ρ ⟺ −√(ρ² − L²/4) ≤ d ≤
    /// √(ρ² − L²/4), a disk (the upper bound) and the complement of one (the lower). Constant
    /// pieces hand nothing (they are the program's floor). `false` when the piece has none of
    /// these forms.
    pub fn lifted(&self, guard: usize, out: &mut impl FnMut(LiftedFamily)) -> bool {
        let Ok(guard) = u32::try_from(guard) else { return false };
        match &self.form {
            Form::Constant(_) => true,
            Form::Frac(f) if f.norms.iter().all(|n| n.0 == 0.0) => {
                let Some(Expanded { s, p, c, g, e }) = f.expanded() else { return false };
                out(LiftedFamily { s, p, c, g, e, guard, level: Level::Linear });
                true
            }
            Form::Frac(_) => match self.squared_circle(guard as usize) {
                Some(c) => {
                    out(LiftedFamily { s: c.s, p: c.p, c: c.c, g: c.g, e: c.e, guard, level: Level::Square });
                    true
                }
                None => false,
            },
            Form::Circumradius(cf) => {
                let (a, b) = (cf.a, cf.b);
                let l = norm2(sub2(b, a));
                let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                let area2 = Affine::twice_area(a, b);
                let q = l * l / 4.0;
                let level = Level::Circum { k: 1.0 / cf.scale, q };
                for sign in [1.0, -1.0] {
                    let s = sign * l / 2.0;
                    out(LiftedFamily {
                        s,
                        p: [-2.0 * s * m[0], -2.0 * s * m[1]],
                        c: s * (dot2(m, m) - q),
                        g: area2.g,
                        e: area2.c,
                        guard,
                        level,
                    });
                }
                true
            }
            Form::Containing(_) => false,
        }
    }
}

impl Family<2> for PlanarPiece {
    #[inline]
    fn value(&self, x: &[f64; 2]) -> f64 {
        match &self.form {
            Form::Frac(f) => f.value(x),
            Form::Containing(c) => {
                if c.valid(x) {
                    c.scale * c.radius(x)
                } else {
                    f64::INFINITY
                }
            }
            Form::Circumradius(c) => {
                if c.valid(x) {
                    c.scale * c.circumradius(x).0
                } else {
                    f64::INFINITY
                }
            }
            Form::Constant(v) => *v,
        }
    }
    #[inline]
    fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
        match &self.form {
            Form::Frac(f) => f.grad(x),
            Form::Containing(c) => {
                let g = c.radius_grad(x).1;
                [c.scale * g[0], c.scale * g[1]]
            }
            Form::Circumradius(c) => {
                let g = c.circumradius(x).1;
                [c.scale * g[0], c.scale * g[1]]
            }
            Form::Constant(_) => [0.0, 0.0],
        }
    }
    fn hess(&self, x: &[f64; 2]) -> Option<[[f64; 2]; 2]> {
        match &self.form {
            Form::Frac(f) => Some(f.hess(x)),
            Form::Containing(c) => {
                let h = c.eval(x).2;
                Some([[c.scale * h[0][0], c.scale * h[0][1]], [c.scale * h[1][0], c.scale * h[1][1]]])
            }
            Form::Circumradius(c) => {
                let h = c.circumradius(x).2;
                Some([[c.scale * h[0][0], c.scale * h[0][1]], [c.scale * h[1][0], c.scale * h[1][1]]])
            }
            Form::Constant(_) => Some([[0.0; 2]; 2]),
        }
    }
    fn fractional(&self, x: &[f64; 2]) -> Option<Frac<2>> {
        match &self.form {
            Form::Frac(f) => Some(f.frac(x)),
            _ => None,
        }
    }
    fn kind(&self) -> FamilyKind {
        match &self.form {
            Form::Frac(f) if f.quad.0 < 0.0 || f.norms.iter().any(|n| n.0 < 0.0) => {
                FamilyKind::NotQuasiConvex
            }
            Form::Frac(_) => FamilyKind::PseudoConvex,
            Form::Circumradius(_) => FamilyKind::NotQuasiConvex,
            _ => FamilyKind::QuasiConvex,
        }
    }
}

/// Reference sizes of the equilateral triangle of side 1 (multiply by h or h²).
pub mod reference {
    /// Area √3/4.
    pub const AREA: f64 = 0.433_012_701_892_219_3;
    /// Altitude √3/2.
    pub const ALTITUDE: f64 = 0.866_025_403_784_438_6;
    /// Circumradius (= smallest containing radius) 1/√3.
    pub const CIRCUMRADIUS: f64 = 0.577_350_269_189_625_8;
    /// Inradius 1/(2√3).
    pub const INRADIUS: f64 = 0.288_675_134_594_812_9;
}

/// Appends the pieces of `criterion` on the triangle (x, a, b) (counter-clockwise when valid),
/// weighted by `weight`, with reference length `h` (same units as a and b; used by the size
/// criteria only). `cell` tags the pieces.
pub fn triangle_pieces(
    criterion: Criterion,
    a: [f64; 2],
    b: [f64; 2],
    h: f64,
    weight: f64,
    cell: u32,
    out: &mut Vec<PlanarPiece>,
) {
    for_each_piece(criterion, a, b, h, weight, cell, &mut |p| out.push(p));
}

/// |b − a| as the planar pieces compute it: the square root of the sum of squares (`hypot`
/// when that would over- or underflow).
#[inline]
pub fn edge_length(a: [f64; 2], b: [f64; 2]) -> f64 {
    norm2(sub2(b, a))
}

/// The three `min-angle` circle families of the triangle (x, a, b), weighted by `weight`,
/// with guard `guard` and the tie keys `keys` of a and b, given l =
/// [`edge_length`]`(a, b)`: [`PlanarPiece::circle_with_keys`] of the pieces
/// [`for_each_piece`] makes, bit for bit and in the same order (the angle at x, at a, at b),
/// computed without the pieces. `None` when the weight is not ≥ 0 (the pieces are then not
/// circle families) or the guard does not fit a family's index.
#[inline]
pub fn min_angle_circles(
    a: [f64; 2],
    b: [f64; 2],
    l: f64,
    weight: f64,
    guard: usize,
    keys: [u32; 2],
) -> Option<[CircleFamily; 3]> {
    // Each expression is the one of the general path (the piece, then its conversion), so
    // that the rounding is the same; l is its edge length too.
    debug_assert_eq!(l.to_bits(), edge_length(a, b).to_bits());
    let area2 = Affine::twice_area(a, b);
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let k = weight * SQRT3;
    let guard = u32::try_from(guard).ok()?;
    if !(k >= 0.0) {
        return None;
    }
    let moving = CircleFamily {
        s: k,
        p: [0.0 - 2.0 * k * mid[0], 0.0 - 2.0 * k * mid[1]],
        c: k * dot2(mid, mid) + -weight * SQRT3 * l * l / 4.0,
        g: area2.g,
        e: area2.c,
        guard,
        pivot: 0,
    };
    // A halfplane family through its pivot: quad (0, 0), so p = lin.g − 0 and c = 0 + lin.c.
    let half = |lin: Affine, pivot: u32| CircleFamily {
        s: 0.0,
        p: [lin.g[0] - 2.0 * 0.0 * 0.0, lin.g[1] - 2.0 * 0.0 * 0.0],
        c: 0.0 * 0.0 + lin.c,
        g: area2.g,
        e: area2.c,
        guard,
        pivot,
    };
    Some([
        moving,
        half(Affine::dot_from(sub2(b, a), a).scaled(k), keys[0]),
        half(Affine::dot_from(sub2(a, b), b).scaled(k), keys[1]),
    ])
}

/// Calls `f` on each piece of `criterion` on the triangle (x, a, b) (see [`triangle_pieces`]),
/// without allocating.
pub fn for_each_piece(
    criterion: Criterion,
    a: [f64; 2],
    b: [f64; 2],
    h: f64,
    weight: f64,
    cell: u32,
    out: &mut impl FnMut(PlanarPiece),
) {
    use Criterion as C;
    let area2 = Affine::twice_area(a, b);
    let l = norm2(sub2(b, a));
    let zero = (0.0, [0.0, 0.0]);
    let w = weight;
    let frac = |role: Role, lin: Affine, norms: [(f64, [f64; 2]); 2], quad: (f64, [f64; 2]), den: Affine| {
        PlanarPiece { cell, criterion, role, form: Form::Frac(FracForm { lin, norms, quad, den, area2 }) }
    };
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    match criterion {
        C::MinAngle => {
            // (a − x)·(b − x) = |x − m|² − L²/4.
            out(frac(
                Role::Angle(Corner::Moving),
                Affine::constant(-w * SQRT3 * l * l / 4.0),
                [zero, zero],
                (w * SQRT3, mid),
                area2,
            ));
            out(frac(
                Role::Angle(Corner::A),
                Affine::dot_from(sub2(b, a), a).scaled(w * SQRT3),
                [zero, zero],
                zero,
                area2,
            ));
            out(frac(
                Role::Angle(Corner::B),
                Affine::dot_from(sub2(a, b), b).scaled(w * SQRT3),
                [zero, zero],
                zero,
                area2,
            ));
        }
        C::MaxExternalAngle | C::MaxAngle => {
            if criterion == C::MaxAngle {
                // 2 - √3 cot θ_x = (2·2A − √3 (|x − m|² − L²/4)) / 2A: a concave numerator.
                out(frac(
                    Role::Angle(Corner::Moving),
                    area2.scaled(2.0 * w).plus(Affine::constant(w * SQRT3 * l * l / 4.0)),
                    [zero, zero],
                    (-w * SQRT3, mid),
                    area2,
                ));
            }
            for (corner, p, o) in [(Corner::A, a, b), (Corner::B, b, a)] {
                let lin = area2.scaled(2.0 * w).plus(Affine::dot_from(sub2(o, p), p).scaled(-w * SQRT3));
                out(frac(Role::Angle(corner), lin, [zero, zero], zero, area2));
            }
        }
        C::MinArea => {
            let ah2 = 2.0 * reference::AREA * h * h;
            out(frac(Role::Area, Affine::constant(w * ah2), [zero, zero], zero, area2));
        }
        C::MaxArea => {
            let ah2 = 2.0 * reference::AREA * h * h;
            out(frac(Role::Area, area2.scaled(w), [zero, zero], zero, Affine::constant(ah2)));
        }
        C::MinAltitude => {
            let al = reference::ALTITUDE * h;
            out(frac(
                Role::Altitude(Corner::Moving),
                Affine::constant(w * al * l),
                [zero, zero],
                zero,
                area2,
            ));
            // Altitude from a lands on xb: 2A / ℓ_b; from b on xa: 2A / ℓ_a.
            out(frac(Role::Altitude(Corner::A), Affine::constant(0.0), [(w * al, b), zero], zero, area2));
            out(frac(Role::Altitude(Corner::B), Affine::constant(0.0), [(w * al, a), zero], zero, area2));
        }
        C::MaxExternalAltitude => {
            let al = reference::ALTITUDE * h;
            out(frac(
                Role::Altitude(Corner::Moving),
                area2.scaled(w),
                [zero, zero],
                zero,
                Affine::constant(al * l),
            ));
        }
        C::MaxEdge => {
            out(frac(Role::Edge(Side::XA), Affine::constant(0.0), [(w, a), zero], zero, Affine::constant(h)));
            out(frac(Role::Edge(Side::XB), Affine::constant(0.0), [(w, b), zero], zero, Affine::constant(h)));
            out(PlanarPiece { cell, criterion, role: Role::Edge(Side::AB), form: Form::Constant(w * l / h) });
        }
        C::MaxAspectRatio => {
            let k = w * SQRT3 / 2.0;
            out(frac(Role::Aspect(Side::XA), Affine::constant(0.0), [zero, zero], (k, a), area2));
            out(frac(Role::Aspect(Side::XB), Affine::constant(0.0), [zero, zero], (k, b), area2));
            out(frac(Role::Aspect(Side::AB), Affine::constant(k * l * l), [zero, zero], zero, area2));
        }
        // `min-total-edge-length` per cell has the perimeter's value (its placement is by the
        // vertex's sum, [`crate::criteria::weber`], not by these pieces).
        C::MaxPerimeter | C::MinTotalEdgeLength => {
            let s = w / (3.0 * h);
            out(frac(
                Role::Perimeter,
                Affine::constant(s * l),
                [(s, a), (s, b)],
                zero,
                Affine::constant(1.0),
            ));
        }
        C::MaxContainingRadius => {
            let s = w / (reference::CIRCUMRADIUS * h);
            out(PlanarPiece {
                cell,
                criterion,
                role: Role::ContainingCircle,
                form: Form::Containing(ContainingForm { a, b, scale: s }),
            });
            out(PlanarPiece {
                cell,
                criterion,
                role: Role::ContainingCircle,
                form: Form::Constant(s * l / 2.0),
            });
        }
        C::MaxCircumradius => {
            let s = w / (reference::CIRCUMRADIUS * h);
            out(PlanarPiece {
                cell,
                criterion,
                role: Role::Circumcircle,
                form: Form::Circumradius(ContainingForm { a, b, scale: s }),
            });
            out(PlanarPiece { cell, criterion, role: Role::Circumcircle, form: Form::Constant(s * l / 2.0) });
        }
        C::MinInradius => {
            let s = w * reference::INRADIUS * h;
            out(frac(Role::Inradius, Affine::constant(s * l), [(s, a), (s, b)], zero, area2));
        }
        C::MinAreaLengthRatio => {
            // L² + ℓ_a² + ℓ_b² = 2|x − m|² + 3L²/2, over 4√3 A = 2√3 · 2A.
            out(frac(
                Role::AreaLengthRatio,
                Affine::constant(w * 1.5 * l * l),
                [zero, zero],
                (2.0 * w, mid),
                area2.scaled(2.0 * SQRT3),
            ));
        }
        // Simplex criteria never reach a triangle mesh (`Spec::parse` refuses them).
        _ => {}
    }
}

/// The unweighted badness of `criterion` on the triangle (x, a, b): the maximum of its pieces;
/// +inf when the triangle is not positively oriented (floating-point test; the mesh-level
/// functions decide validity with exact predicates).
pub fn triangle_badness(criterion: Criterion, x: [f64; 2], a: [f64; 2], b: [f64; 2], h: f64) -> f64 {
    let area2 = Affine::twice_area(a, b).at(&x);
    if area2.is_nan() || area2 <= 0.0 {
        return f64::INFINITY;
    }
    let mut worst = f64::NEG_INFINITY;
    for_each_piece(criterion, a, b, h, 1.0, u32::MAX, &mut |p| worst = worst.max(p.value(&x)));
    worst
}
