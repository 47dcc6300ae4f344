//! Measures of a planar quadrilateral (paper, section 4, "Quadrilateral mesh smoothing").
//!
//! Conventions, for a quad `p = [p0, p1, p2, p3]` in cyclic order (counter-clockwise and strictly
//! convex when valid, as decided exactly by [`crate::mesh::validity::quad_validity`]):
//! - angle `i` is the interior angle at vertex `i`, between the edges to `p[i+1]` and `p[i-1]`;
//! - edge `i` runs from `p[i]` to `p[i+1]` (indices mod 4); diagonal 0 is p0-p2, diagonal 1 p1-p3;
//! - **width** (section 4): the smallest distance from a vertex to the line of one of the two
//!   edges not incident to it, over all eight such vertex-edge pairs. The paper's feasible region
//!   for it is an intersection of halfspaces, so the distance is to the edge's supporting line;
//! - **diameter**: the largest distance between two vertices, i.e. the longest edge or diagonal;
//! - **smallest containing circle**: the largest of the smallest containing circles of the four
//!   vertex triples (section 4). This holds for any four points: the smallest enclosing circle of
//!   a point set is fixed by at most three of them, and a subset never needs a larger circle.
//!   The tests check it against a brute-force enclosing circle.

use super::triangle::containing_radius_parts;
use super::{InvalidElement, Measure};
use crate::geom::{cross2, dot, sub};
use crate::mesh::validity::quad_validity;
use crate::mesh::{CellKind, Validity};

/// A planar quadrilateral: four vertices in cyclic order.
pub type Quad = [[f64; 2]; 4];

/// All measures of a valid quad (angles in radians); see the module docs for conventions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadMeasures {
    /// Interior angle at each vertex, radians (they sum to 2 pi).
    pub angles: [f64; 4],
    /// Area (positive).
    pub area: f64,
    /// Edge lengths, edge `i` from vertex `i` to vertex `i+1`.
    pub edges: [f64; 4],
    /// Diagonal lengths, p0-p2 and p1-p3.
    pub diagonals: [f64; 2],
    /// Sum of the edge lengths.
    pub perimeter: f64,
    /// Smallest vertex to non-incident edge-line distance.
    pub width: f64,
    /// Longest edge or diagonal.
    pub diameter: f64,
    /// Radius of the smallest circle containing the quad.
    pub containing_radius: f64,
}

impl QuadMeasures {
    /// Smallest interior angle, radians.
    pub fn min_angle(&self) -> f64 {
        self.angles.iter().copied().fold(f64::INFINITY, f64::min)
    }
    /// Largest interior angle, radians.
    pub fn max_angle(&self) -> f64 {
        self.angles.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
    /// Shortest edge.
    pub fn min_edge(&self) -> f64 {
        self.edges.iter().copied().fold(f64::INFINITY, f64::min)
    }
    /// Longest edge.
    pub fn max_edge(&self) -> f64 {
        self.edges.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Edge vectors, edge `i` = p[i+1] - p[i].
#[inline]
fn edge_vectors(p: &Quad) -> [[f64; 2]; 4] {
    [sub(p[1], p[0]), sub(p[2], p[1]), sub(p[3], p[2]), sub(p[0], p[3])]
}

/// (cross, dot) of the two edges leaving vertex `i` (towards i+1, then towards i-1): the angle is
/// atan2 of the pair.
#[inline]
fn corner(e: &[[f64; 2]; 4], i: usize) -> (f64, f64) {
    let u = e[i];
    let w = e[(i + 3) % 4];
    let w = [-w[0], -w[1]];
    (cross2(u, w), dot(u, w))
}

/// Twice the signed area, cross(p2 - p0, p3 - p1) (positive when counter-clockwise).
#[inline]
pub fn double_signed_area(p: &Quad) -> f64 {
    cross2(sub(p[2], p[0]), sub(p[3], p[1]))
}

/// Signed area (shoelace), positive when counter-clockwise.
#[inline]
pub fn signed_area(p: &Quad) -> f64 {
    0.5 * double_signed_area(p)
}

/// The four interior angles, radians (negative at a reflex or clockwise corner).
#[inline]
pub fn angles(p: &Quad) -> [f64; 4] {
    let e = edge_vectors(p);
    [0, 1, 2, 3].map(|i| {
        let (s, c) = corner(&e, i);
        s.atan2(c)
    })
}

/// (sin-like, cos-like) pair of the smallest (`want_min`) or largest corner angle of a strictly
/// convex quad, found without trigonometry: angles in (0, pi) are ordered inversely to their
/// cotangents c/s (s > 0), compared by cross-multiplication.
#[inline]
fn extreme_corner(e: &[[f64; 2]; 4], want_min: bool) -> (f64, f64) {
    let (s0, c0) = corner(e, 0);
    let mut best = (s0.max(0.0), c0);
    for i in 1..4 {
        let (s, c) = corner(e, i);
        let s = s.max(0.0);
        // cot_i - cot_best has the sign of c * s_best - c_best * s.
        let diff = c * best.0 - best.1 * s;
        if (want_min && diff > 0.0) || (!want_min && diff < 0.0) {
            best = (s, c);
        }
    }
    best
}

/// Edge lengths, edge `i` from vertex `i` to vertex `i+1`.
#[inline]
pub fn edge_lengths(p: &Quad) -> [f64; 4] {
    edge_vectors(p).map(|d| dot(d, d).sqrt())
}

/// Diagonal lengths, p0-p2 and p1-p3.
#[inline]
pub fn diagonals(p: &Quad) -> [f64; 2] {
    let a = sub(p[2], p[0]);
    let b = sub(p[3], p[1]);
    [dot(a, a).sqrt(), dot(b, b).sqrt()]
}

/// Perimeter.
#[inline]
pub fn perimeter(p: &Quad) -> f64 {
    edge_lengths(p).iter().sum()
}

/// Width (section 4): the smallest distance from a vertex to the supporting line of an edge not
/// incident to it, over the eight vertex-edge pairs.
#[inline]
pub fn width(p: &Quad) -> f64 {
    let e = edge_vectors(p);
    let mut w = f64::INFINITY;
    for j in 0..4 {
        let l = dot(e[j], e[j]).sqrt();
        for k in [2, 3] {
            let q = p[(j + k) % 4];
            let h = cross2(e[j], sub(q, p[j])).abs() / l;
            w = w.min(h);
        }
    }
    w
}

/// Diameter: the longest edge or diagonal.
#[inline]
pub fn diameter(p: &Quad) -> f64 {
    let e = edge_lengths(p);
    let d = diagonals(p);
    e.iter().chain(d.iter()).copied().fold(0.0, f64::max)
}

/// Radius of the smallest circle containing the four points: the largest smallest containing
/// circle of the four vertex triples (section 4). Valid for any four points.
pub fn containing_radius(p: &Quad) -> f64 {
    let mut r: f64 = 0.0;
    for skip in 0..4 {
        let t = [p[(skip + 1) % 4], p[(skip + 2) % 4], p[(skip + 3) % 4]];
        r = r.max(super::triangle::containing_radius(&t));
    }
    r
}

/// Every measure of `p`, or why the quad has none (decided by the exact predicates: strictly
/// convex and counter-clockwise).
pub fn measures(p: &Quad) -> Result<QuadMeasures, InvalidElement> {
    InvalidElement::check(quad_validity(*p))?;
    let e = edge_vectors(p);
    let angles = [0, 1, 2, 3].map(|i| {
        let (s, c) = corner(&e, i);
        s.max(0.0).atan2(c)
    });
    let edges = e.map(|d| dot(d, d).sqrt());
    let diagonals = diagonals(p);
    let diameter = edges.iter().chain(diagonals.iter()).copied().fold(0.0, f64::max);
    Ok(QuadMeasures {
        angles,
        area: signed_area(p).max(0.0),
        edges,
        diagonals,
        perimeter: edges.iter().sum(),
        width: width(p),
        diameter,
        containing_radius: containing_radius(p),
    })
}

/// One named measure of `p` in user units (degrees for angles): `None` when `m` does not apply
/// to quads, `Some(NaN)` when the quad is not strictly convex and counter-clockwise (exact).
pub fn measure(p: &Quad, m: Measure) -> Option<f64> {
    use Measure::*;
    if !m.applies_to(CellKind::Quad) {
        return None;
    }
    if quad_validity(*p) != Validity::Valid {
        return Some(f64::NAN);
    }
    let v = match m {
        MinAngle => {
            let (s, c) = extreme_corner(&edge_vectors(p), true);
            s.atan2(c).to_degrees()
        }
        MaxAngle => {
            let (s, c) = extreme_corner(&edge_vectors(p), false);
            s.atan2(c).to_degrees()
        }
        Area => signed_area(p).max(0.0),
        MinEdge | MaxEdge | EdgeRatio => {
            let e = edge_vectors(p).map(|d| dot(d, d));
            let lo = e[0].min(e[1]).min(e[2]).min(e[3]);
            let hi = e[0].max(e[1]).max(e[2]).max(e[3]);
            match m {
                MinEdge => lo.sqrt(),
                MaxEdge => hi.sqrt(),
                _ => (hi / lo).sqrt(),
            }
        }
        Perimeter => perimeter(p),
        ContainingRadius => containing_radius_fast(p),
        Width => width(p),
        Diameter => diameter(p),
        _ => unreachable!("applies_to(Quad) lists exactly the measures handled here"),
    };
    Some(v)
}

/// [`containing_radius`] sharing the squared lengths and corner dot products among the triples.
fn containing_radius_fast(p: &Quad) -> f64 {
    // Squared distances between all pairs.
    let d2 = |i: usize, j: usize| {
        let d = sub(p[i], p[j]);
        dot(d, d)
    };
    let mut r: f64 = 0.0;
    for skip in 0..4 {
        let (a, b, c) = ((skip + 1) % 4, (skip + 2) % 4, (skip + 3) % 4);
        let l2 = [d2(b, c), d2(a, c), d2(a, b)];
        let da = dot(sub(p[b], p[a]), sub(p[c], p[a]));
        let db = dot(sub(p[c], p[b]), sub(p[a], p[b]));
        let dc = dot(sub(p[a], p[c]), sub(p[b], p[c]));
        let a2 = cross2(sub(p[b], p[a]), sub(p[c], p[a])).abs();
        r = r.max(containing_radius_parts(l2, [da, db, dc], a2));
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, PI};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    #[test]
    fn unit_square_closed_forms() {
        let p: Quad = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let m = measures(&p).unwrap();
        for a in m.angles {
            assert!(close(a, FRAC_PI_2, 1e-15));
        }
        assert_eq!(m.area, 1.0);
        assert_eq!(m.edges, [1.0; 4]);
        assert!(close(m.diagonals[0], 2f64.sqrt(), 1e-15));
        assert_eq!(m.perimeter, 4.0);
        assert_eq!(m.width, 1.0);
        assert!(close(m.diameter, 2f64.sqrt(), 1e-15));
        assert!(close(m.containing_radius, 2f64.sqrt() / 2.0, 1e-15));
    }

    #[test]
    fn rectangle_closed_forms() {
        let (a, b) = (3.0, 0.5);
        let p: Quad = [[1.0, 2.0], [1.0 + a, 2.0], [1.0 + a, 2.0 + b], [1.0, 2.0 + b]];
        let m = measures(&p).unwrap();
        assert!(close(m.area, a * b, 1e-15));
        assert!(close(m.width, b, 1e-15));
        let d = (a * a + b * b).sqrt();
        assert!(close(m.diameter, d, 1e-15));
        assert!(close(m.containing_radius, d / 2.0, 1e-15));
        assert!(close(m.perimeter, 2.0 * (a + b), 1e-15));
        assert!(close(m.min_angle(), FRAC_PI_2, 1e-15) && close(m.max_angle(), FRAC_PI_2, 1e-15));
    }

    #[test]
    fn rhombus_closed_forms() {
        // Side 1, acute angle 60 degrees at p0 and p2.
        let s = 3f64.sqrt() / 2.0;
        let p: Quad = [[0.0, 0.0], [1.0, 0.0], [1.5, s], [0.5, s]];
        let m = measures(&p).unwrap();
        assert!(close(m.angles[0], FRAC_PI_3, 1e-15));
        assert!(close(m.angles[1], 2.0 * FRAC_PI_3, 1e-15));
        assert!(close(m.angles[2], FRAC_PI_3, 1e-15));
        assert!(close(m.angles[3], 2.0 * FRAC_PI_3, 1e-15));
        assert!(close(m.area, s, 1e-15));
        // Width: distance between opposite sides = sin 60.
        assert!(close(m.width, s, 1e-15));
        // Long diagonal sqrt(3), short diagonal 1.
        assert!(close(m.diagonals[0], 3f64.sqrt(), 1e-15));
        assert!(close(m.diagonals[1], 1.0, 1e-15));
        assert!(close(m.diameter, 3f64.sqrt(), 1e-15));
        // The triples are 30-30-120 (obtuse, circle on the long diagonal) and equilateral
        // triangles (circumradius 1/sqrt(3)); the long diagonal wins.
        assert!(close(m.containing_radius, 3f64.sqrt() / 2.0, 1e-15));
        assert!(close(measure(&p, Measure::MinAngle).unwrap(), 60.0, 1e-14));
        assert!(close(measure(&p, Measure::MaxAngle).unwrap(), 120.0, 1e-14));
    }

    #[test]
    fn kite_width_uses_edge_lines() {
        // A kite where the foot of a vertex on a non-incident edge line falls outside the edge.
        let p: Quad = [[0.0, 0.0], [4.0, 0.0], [4.2, 0.3], [0.0, 1.0]];
        let m = measures(&p).unwrap();
        // Distance from p0 to the line through p1, p2.
        let e = sub(p[2], p[1]);
        let h0 = cross2(e, sub(p[0], p[1])).abs() / dot(e, e).sqrt();
        assert!(m.width <= h0 + 1e-15);
        let mut brute = f64::INFINITY;
        for j in 0..4 {
            let (a, b) = (p[j], p[(j + 1) % 4]);
            for k in [2, 3] {
                let q = p[(j + k) % 4];
                // Distance to the line by projection.
                let ab = sub(b, a);
                let t = dot(sub(q, a), ab) / dot(ab, ab);
                let f = [a[0] + t * ab[0], a[1] + t * ab[1]];
                brute = brute.min(crate::geom::dist(q, f));
            }
        }
        assert!(close(m.width, brute, 1e-13), "{} vs {brute}", m.width);
        assert!(close(m.angles.iter().sum::<f64>(), 2.0 * PI, 1e-14));
    }

    #[test]
    fn nonconvex_clockwise_and_flat_quads_have_no_measures() {
        let dart: Quad = [[0.0, 0.0], [2.0, 0.0], [0.5, 0.5], [0.0, 2.0]];
        assert_eq!(measures(&dart), Err(InvalidElement::Inverted));
        let cw: Quad = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
        assert_eq!(measures(&cw), Err(InvalidElement::Inverted));
        let bowtie: Quad = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(measures(&bowtie), Err(InvalidElement::Inverted));
        let straight: Quad = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]];
        assert_eq!(measures(&straight), Err(InvalidElement::Degenerate));
        for q in [dart, cw, bowtie, straight] {
            for m in Measure::all() {
                if let Some(v) = measure(&q, *m) {
                    assert!(v.is_nan(), "{m:?} of an invalid quad is {v}");
                }
            }
        }
    }
}
