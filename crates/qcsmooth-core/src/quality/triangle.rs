//! Measures of a planar triangle (paper, section 3: the planar criteria of Fig. 2).
//!
//! Conventions, for a triangle `p = [p0, p1, p2]` (counter-clockwise when valid):
//! - angle `i` is the interior angle at vertex `i`, in radians;
//! - edge `i` is the edge *opposite* vertex `i`, from `p[i+1]` to `p[i+2]` (indices mod 3), so
//!   that by the law of sines the smallest angle faces the shortest edge;
//! - altitude `i` is the distance from vertex `i` to the line of edge `i`, so `h_i l_i = 2A`.
//!
//! The free functions are floating-point constructions on coordinates and do not check
//! validity; [`measures`] and [`measure`] first decide validity with the exact orientation
//! predicate and report an inverted or degenerate triangle as such.
//!
//! Definitions (A area, l edge lengths, P perimeter):
//! - circumradius R = l0 l1 l2 / (4A); inradius r = 2A / P; radius ratio 2r/R (1 when
//!   equilateral, 0 when degenerate);
//! - smallest containing circle (paper, Fig. 2i): the circle on the longest edge as diameter when
//!   some angle is >= 90 degrees, the circumcircle otherwise;
//! - aspect ratio: longest edge over shortest altitude, l_max / h_min = l_max^2 / (2A)
//!   (2/sqrt(3) when equilateral);
//! - Bank-Smith quality 4 sqrt(3) A / (l0^2 + l1^2 + l2^2) (1 when equilateral).

use super::{InvalidElement, Measure};
use crate::geom::{cross2, dot, sub};
use crate::mesh::validity::triangle_validity;

/// A planar triangle: three vertices, counter-clockwise when valid.
pub type Tri = [[f64; 2]; 3];

/// All measures of a valid triangle (angles in radians); see the module docs for conventions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleMeasures {
    /// Interior angle at each vertex, radians.
    pub angles: [f64; 3],
    /// Area (positive).
    pub area: f64,
    /// Length of the edge opposite each vertex.
    pub edges: [f64; 3],
    /// Altitude from each vertex onto the line of its opposite edge.
    pub altitudes: [f64; 3],
    /// Sum of the edge lengths.
    pub perimeter: f64,
    /// Radius of the circumscribed circle.
    pub circumradius: f64,
    /// Radius of the smallest circle containing the triangle.
    pub containing_radius: f64,
    /// Radius of the inscribed circle.
    pub inradius: f64,
    /// 2 r / R, in (0, 1], 1 for the equilateral triangle.
    pub radius_ratio: f64,
    /// 4 sqrt(3) A / sum of squared edges, in (0, 1], 1 for the equilateral triangle.
    pub bank_smith: f64,
    /// Longest edge over shortest altitude.
    pub aspect_ratio: f64,
}

impl TriangleMeasures {
    /// Smallest interior angle, radians.
    pub fn min_angle(&self) -> f64 {
        min3(self.angles)
    }
    /// Largest interior angle, radians.
    pub fn max_angle(&self) -> f64 {
        max3(self.angles)
    }
    /// Shortest edge.
    pub fn min_edge(&self) -> f64 {
        min3(self.edges)
    }
    /// Longest edge.
    pub fn max_edge(&self) -> f64 {
        max3(self.edges)
    }
    /// Shortest altitude.
    pub fn min_altitude(&self) -> f64 {
        min3(self.altitudes)
    }
}

#[inline]
pub(crate) fn min3(a: [f64; 3]) -> f64 {
    a[0].min(a[1]).min(a[2])
}

#[inline]
pub(crate) fn max3(a: [f64; 3]) -> f64 {
    a[0].max(a[1]).max(a[2])
}

#[inline]
fn argmin3(a: [f64; 3]) -> usize {
    let mut k = 0;
    if a[1] < a[k] {
        k = 1;
    }
    if a[2] < a[k] {
        k = 2;
    }
    k
}

#[inline]
fn argmax3(a: [f64; 3]) -> usize {
    let mut k = 0;
    if a[1] > a[k] {
        k = 1;
    }
    if a[2] > a[k] {
        k = 2;
    }
    k
}

/// Twice the signed area: cross(p1 - p0, p2 - p0), positive when counter-clockwise.
#[inline]
pub fn double_signed_area(p: &Tri) -> f64 {
    cross2(sub(p[1], p[0]), sub(p[2], p[0]))
}

/// Signed area, positive when counter-clockwise.
#[inline]
pub fn signed_area(p: &Tri) -> f64 {
    0.5 * double_signed_area(p)
}

/// Squared length of the edge opposite each vertex.
#[inline]
pub fn squared_edge_lengths(p: &Tri) -> [f64; 3] {
    let e = |i: usize| {
        let d = sub(p[(i + 2) % 3], p[(i + 1) % 3]);
        dot(d, d)
    };
    [e(0), e(1), e(2)]
}

/// Length of the edge opposite each vertex.
#[inline]
pub fn edge_lengths(p: &Tri) -> [f64; 3] {
    let s = squared_edge_lengths(p);
    [s[0].sqrt(), s[1].sqrt(), s[2].sqrt()]
}

/// Interior angle at vertex `i`, radians: atan2(cross, dot) of the two edges leaving `p[i]`
/// (negative for a clockwise triangle).
#[inline]
pub fn angle_at(p: &Tri, i: usize) -> f64 {
    let u = sub(p[(i + 1) % 3], p[i]);
    let w = sub(p[(i + 2) % 3], p[i]);
    cross2(u, w).atan2(dot(u, w))
}

/// The three interior angles, radians (they sum to pi).
#[inline]
pub fn angles(p: &Tri) -> [f64; 3] {
    [angle_at(p, 0), angle_at(p, 1), angle_at(p, 2)]
}

/// Smallest interior angle, radians, with a single `atan2`: the angle opposite the shortest edge.
#[inline]
pub fn min_angle(p: &Tri) -> f64 {
    angle_at(p, argmin3(squared_edge_lengths(p)))
}

/// Largest interior angle, radians, with a single `atan2`: the angle opposite the longest edge.
#[inline]
pub fn max_angle(p: &Tri) -> f64 {
    angle_at(p, argmax3(squared_edge_lengths(p)))
}

/// Altitude from each vertex onto the line of its opposite edge: 2|A| / l_i.
#[inline]
pub fn altitudes(p: &Tri) -> [f64; 3] {
    let a2 = double_signed_area(p).abs();
    let l = edge_lengths(p);
    [a2 / l[0], a2 / l[1], a2 / l[2]]
}

/// Perimeter.
#[inline]
pub fn perimeter(p: &Tri) -> f64 {
    let l = edge_lengths(p);
    l[0] + l[1] + l[2]
}

/// Circumradius l0 l1 l2 / (4|A|) (infinite for collinear vertices).
#[inline]
pub fn circumradius(p: &Tri) -> f64 {
    let l = edge_lengths(p);
    l[0] * l[1] * l[2] / (2.0 * double_signed_area(p).abs())
}

/// Inradius 2|A| / P.
#[inline]
pub fn inradius(p: &Tri) -> f64 {
    double_signed_area(p).abs() / perimeter(p)
}

/// Radius of the smallest circle containing three points given by their squared edge lengths
/// `l2` (edge `i` opposite point `i`), the dot products `d` of the two edge vectors leaving each
/// point, and twice the (unsigned) area: half the longest edge when some angle is >= 90 degrees
/// (some `d[i] <= 0`, which includes every collinear or coincident triple), else the circumradius.
#[inline]
pub(crate) fn containing_radius_parts(l2: [f64; 3], d: [f64; 3], double_area: f64) -> f64 {
    if d[0] <= 0.0 || d[1] <= 0.0 || d[2] <= 0.0 {
        0.5 * max3(l2).sqrt()
    } else {
        (l2[0] * l2[1] * l2[2]).sqrt() / (2.0 * double_area)
    }
}

#[inline]
fn vertex_dots(p: &Tri) -> [f64; 3] {
    let d = |i: usize| dot(sub(p[(i + 1) % 3], p[i]), sub(p[(i + 2) % 3], p[i]));
    [d(0), d(1), d(2)]
}

/// Radius of the smallest circle containing the three points (any three points, collinear or
/// coincident included): half the longest edge if some angle is >= 90 degrees, else the
/// circumradius (paper, Fig. 2i).
#[inline]
pub fn containing_radius(p: &Tri) -> f64 {
    containing_radius_parts(squared_edge_lengths(p), vertex_dots(p), double_signed_area(p).abs())
}

/// Circumcentre of a non-degenerate triangle (non-finite for collinear vertices).
pub fn circumcenter(p: &Tri) -> [f64; 2] {
    let u = sub(p[1], p[0]);
    let w = sub(p[2], p[0]);
    let (uu, ww) = (dot(u, u), dot(w, w));
    let d = 2.0 * cross2(u, w);
    [p[0][0] + (w[1] * uu - u[1] * ww) / d, p[0][1] + (u[0] * ww - w[0] * uu) / d]
}

/// Smallest circle containing the three points, as (centre, radius): the midpoint of the longest
/// edge when some angle is >= 90 degrees, else the circumcircle.
pub fn containing_circle(p: &Tri) -> ([f64; 2], f64) {
    let d = vertex_dots(p);
    if d.iter().any(|&x| x <= 0.0) {
        let k = argmax3(squared_edge_lengths(p));
        let (a, b) = (p[(k + 1) % 3], p[(k + 2) % 3]);
        ([(a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5], 0.5 * crate::geom::dist(a, b))
    } else {
        (circumcenter(p), circumradius(p))
    }
}

/// Radius ratio 2r/R = 16 A^2 / (P l0 l1 l2).
#[inline]
pub fn radius_ratio(p: &Tri) -> f64 {
    let a2 = double_signed_area(p).abs();
    let l = edge_lengths(p);
    4.0 * a2 * a2 / ((l[0] + l[1] + l[2]) * l[0] * l[1] * l[2])
}

/// Bank-Smith quality 4 sqrt(3) A / (l0^2 + l1^2 + l2^2).
#[inline]
pub fn bank_smith(p: &Tri) -> f64 {
    let l2 = squared_edge_lengths(p);
    2.0 * 3f64.sqrt() * double_signed_area(p).abs() / (l2[0] + l2[1] + l2[2])
}

/// Aspect ratio: longest edge over shortest altitude, l_max^2 / (2|A|).
#[inline]
pub fn aspect_ratio(p: &Tri) -> f64 {
    max3(squared_edge_lengths(p)) / double_signed_area(p).abs()
}

/// Every measure of `p`, or why the triangle has none (decided by the exact predicate).
pub fn measures(p: &Tri) -> Result<TriangleMeasures, InvalidElement> {
    InvalidElement::check(triangle_validity(p[0], p[1], p[2]))?;
    let a2 = double_signed_area(p).max(0.0);
    let area = 0.5 * a2;
    let l2 = squared_edge_lengths(p);
    let edges = [l2[0].sqrt(), l2[1].sqrt(), l2[2].sqrt()];
    let perimeter = edges[0] + edges[1] + edges[2];
    let altitudes = [a2 / edges[0], a2 / edges[1], a2 / edges[2]];
    let lll = edges[0] * edges[1] * edges[2];
    let circumradius = lll / (2.0 * a2);
    let inradius = a2 / perimeter;
    let angles = [0, 1, 2].map(|i| angle_at(p, i).max(0.0));
    Ok(TriangleMeasures {
        angles,
        area,
        edges,
        altitudes,
        perimeter,
        circumradius,
        containing_radius: containing_radius_parts(l2, vertex_dots(p), a2),
        inradius,
        radius_ratio: 4.0 * a2 * a2 / (perimeter * lll),
        bank_smith: 2.0 * 3f64.sqrt() * a2 / (l2[0] + l2[1] + l2[2]),
        aspect_ratio: max3(l2) / a2,
    })
}

/// One named measure of `p` in user units (degrees for angles): `None` when `m` does not apply
/// to triangles, `Some(NaN)` when the triangle is inverted or degenerate (exact predicate).
pub fn measure(p: &Tri, m: Measure) -> Option<f64> {
    use Measure::*;
    if !m.applies_to(crate::mesh::CellKind::Triangle) {
        return None;
    }
    if triangle_validity(p[0], p[1], p[2]) != crate::mesh::Validity::Valid {
        return Some(f64::NAN);
    }
    let a2 = || double_signed_area(p).max(0.0);
    let v = match m {
        MinAngle => min_angle(p).max(0.0).to_degrees(),
        MaxAngle => max_angle(p).to_degrees(),
        Area => 0.5 * a2(),
        MinEdge => min3(squared_edge_lengths(p)).sqrt(),
        MaxEdge => max3(squared_edge_lengths(p)).sqrt(),
        EdgeRatio => {
            let l2 = squared_edge_lengths(p);
            (max3(l2) / min3(l2)).sqrt()
        }
        MinAltitude => a2() / max3(squared_edge_lengths(p)).sqrt(),
        AspectRatio => max3(squared_edge_lengths(p)) / a2(),
        Perimeter => perimeter(p),
        Circumradius => {
            let l2 = squared_edge_lengths(p);
            (l2[0] * l2[1] * l2[2]).sqrt() / (2.0 * a2())
        }
        ContainingRadius => containing_radius_parts(squared_edge_lengths(p), vertex_dots(p), a2()),
        Inradius => a2() / perimeter(p),
        RadiusRatio => {
            let a2 = a2();
            let l = edge_lengths(p);
            4.0 * a2 * a2 / ((l[0] + l[1] + l[2]) * l[0] * l[1] * l[2])
        }
        BankSmith => {
            let l2 = squared_edge_lengths(p);
            2.0 * 3f64.sqrt() * a2() / (l2[0] + l2[1] + l2[2])
        }
        _ => unreachable!("applies_to(Triangle) lists exactly the measures handled here"),
    };
    Some(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_4, FRAC_PI_6, PI};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    #[test]
    fn equilateral_closed_forms() {
        let s = 2.0;
        let p: Tri = [[0.0, 0.0], [s, 0.0], [s / 2.0, s * 3f64.sqrt() / 2.0]];
        let m = measures(&p).unwrap();
        for a in m.angles {
            assert!(close(a, FRAC_PI_3, 1e-14));
        }
        let area = 3f64.sqrt() / 4.0 * s * s;
        assert!(close(m.area, area, 1e-14));
        let h = s * 3f64.sqrt() / 2.0;
        for i in 0..3 {
            assert!(close(m.edges[i], s, 1e-14));
            assert!(close(m.altitudes[i], h, 1e-14));
        }
        assert!(close(m.perimeter, 3.0 * s, 1e-14));
        assert!(close(m.circumradius, s / 3f64.sqrt(), 1e-14));
        assert!(close(m.containing_radius, s / 3f64.sqrt(), 1e-14));
        assert!(close(m.inradius, s / (2.0 * 3f64.sqrt()), 1e-14));
        assert!(close(m.radius_ratio, 1.0, 1e-14));
        assert!(close(m.bank_smith, 1.0, 1e-14));
        assert!(close(m.aspect_ratio, 2.0 / 3f64.sqrt(), 1e-14));
    }

    #[test]
    fn right_isoceles_closed_forms() {
        let p: Tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let m = measures(&p).unwrap();
        assert!(close(m.angles[0], FRAC_PI_2, 1e-15));
        assert!(close(m.angles[1], FRAC_PI_4, 1e-15));
        assert!(close(m.angles[2], FRAC_PI_4, 1e-15));
        assert!(close(m.area, 0.5, 1e-15));
        let r2 = 2f64.sqrt();
        assert!(close(m.edges[0], r2, 1e-15));
        assert!(close(m.altitudes[0], 1.0 / r2, 1e-15));
        assert!(close(m.altitudes[1], 1.0, 1e-15));
        assert!(close(m.perimeter, 2.0 + r2, 1e-15));
        // Right angle: circumcircle = circle on the hypotenuse.
        assert!(close(m.circumradius, r2 / 2.0, 1e-15));
        assert!(close(m.containing_radius, r2 / 2.0, 1e-15));
        assert!(close(m.inradius, (2.0 - r2) / 2.0, 1e-15));
        assert!(close(m.radius_ratio, 2.0 * (2.0 - r2) / 2.0 / (r2 / 2.0), 1e-14));
        assert!(close(m.bank_smith, 4.0 * 3f64.sqrt() * 0.5 / 4.0, 1e-15));
        assert!(close(m.aspect_ratio, 2.0, 1e-15));
        let (c, r) = containing_circle(&p);
        assert!(close(c[0], 0.5, 1e-15) && close(c[1], 0.5, 1e-15) && close(r, r2 / 2.0, 1e-15));
    }

    #[test]
    fn thirty_sixty_ninety_closed_forms() {
        // Short leg 1 along x, long leg sqrt(3) along y, hypotenuse 2.
        let p: Tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 3f64.sqrt()]];
        let m = measures(&p).unwrap();
        assert!(close(m.angles[0], FRAC_PI_2, 1e-15));
        assert!(close(m.angles[1], FRAC_PI_3, 1e-15));
        assert!(close(m.angles[2], FRAC_PI_6, 1e-15));
        assert!(close(m.min_angle(), FRAC_PI_6, 1e-15));
        assert!(close(min_angle(&p), FRAC_PI_6, 1e-15));
        assert!(close(max_angle(&p), FRAC_PI_2, 1e-15));
        assert!(close(m.edges[0], 2.0, 1e-15));
        assert!(close(m.circumradius, 1.0, 1e-15));
        assert!(close(m.containing_radius, 1.0, 1e-15));
        assert!(close(m.inradius, (1.0 + 3f64.sqrt() - 2.0) / 2.0, 1e-15));
        assert!(close(m.min_altitude(), 3f64.sqrt() / 2.0, 1e-15));
        assert!(close(m.aspect_ratio, 2.0 / (3f64.sqrt() / 2.0), 1e-15));
    }

    #[test]
    fn obtuse_triangle_is_contained_in_the_circle_on_its_longest_edge() {
        let p: Tri = [[0.0, 0.0], [4.0, 0.0], [2.0, 0.5]];
        let m = measures(&p).unwrap();
        assert!(close(m.containing_radius, 2.0, 1e-15));
        assert!(m.circumradius > 2.0);
        assert!(close(m.angles.iter().sum::<f64>(), PI, 1e-15));
        let (c, r) = containing_circle(&p);
        assert_eq!(c, [2.0, 0.0]);
        assert_eq!(r, 2.0);
    }

    #[test]
    fn inverted_and_degenerate_triangles_have_no_measures() {
        let cw: Tri = [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]];
        assert_eq!(measures(&cw), Err(InvalidElement::Inverted));
        let flat: Tri = [[0.0, 0.0], [1.0, 1.0], [3.0, 3.0]];
        assert_eq!(measures(&flat), Err(InvalidElement::Degenerate));
        let pinched: Tri = [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]];
        assert_eq!(measures(&pinched), Err(InvalidElement::Degenerate));
        for m in Measure::all() {
            match measure(&cw, *m) {
                None => assert!(!m.applies_to(crate::mesh::CellKind::Triangle)),
                Some(v) => assert!(v.is_nan(), "{m:?} of an inverted triangle is {v}"),
            }
            if let Some(v) = measure(&flat, *m) {
                assert!(v.is_nan(), "{m:?} of a degenerate triangle is {v}");
            }
        }
    }

    #[test]
    fn nearly_flat_but_valid_triangle_is_measured_not_rejected() {
        // Exactly positive orientation, far below float resolution of the coordinates.
        let p: Tri = [[0.5, 0.5], [12.0, 12.0], [24.0, 24.0 + 24.0 * f64::EPSILON]];
        let m = measures(&p).unwrap();
        assert!(m.area > 0.0 && m.min_angle() >= 0.0);
        assert!(measure(&p, Measure::MinAngle).unwrap() >= 0.0);
    }

    #[test]
    fn containing_radius_handles_collinear_and_coincident_points() {
        assert_eq!(containing_radius(&[[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]]), 1.5);
        assert_eq!(containing_radius(&[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]), 0.0);
        assert_eq!(containing_radius(&[[0.0, 0.0], [2.0, 0.0], [2.0, 0.0]]), 1.0);
    }
}
