//! Measures of a tetrahedron (paper, section 5, "Mesh smoothing in higher dimensions", and
//! section 6 for solid angles).
//!
//! Conventions, for a tetrahedron `p = [p0, p1, p2, p3]` (valid when det(p1-p0, p2-p0, p3-p0) is
//! positive, decided exactly by [`crate::mesh::validity::tetra_validity`]):
//! - edges follow [`EDGES`] (the order of [`crate::CellKind::edges`]); the dihedral angle at
//!   edge `ij` is the interior angle between the two faces that contain it;
//! - face `k` is the face *opposite* vertex `k`, with vertices [`FACES`]`[k]`, ordered so that
//!   its area vector N_k = (q - p) x (r - p) (length twice the face area) points outwards;
//!   altitude `k` is the distance from vertex `k` to the plane of face `k`, h_k = 3V / A_k;
//! - solid angles (steradians) at each vertex by Van Oosterom and Strackee's formula
//!   tan(Omega/2) = 6V / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|), evaluated as 2 atan2(6V, den) so
//!   that solid angles above pi (a negative denominator) come out right;
//! - dihedral at edge `ij` with the other two vertices `k`, `l`: theta = atan2(6V l_ij,
//!   -N_k . N_l), since |N_k x N_l| = 6V l_ij and the outward normals meet at pi - theta;
//! - circumradius R = |w| / (12 V) with w = |t|^2 (u x v) + |u|^2 (v x t) + |v|^2 (t x u) for
//!   the edge vectors t, u, v leaving p0 (the circumcentre is p0 + w / (12 V));
//!   inradius r = 3V / (sum of face areas); radius ratio 3r/R (1 for the regular tetrahedron);
//! - mean ratio 12 (3V)^(2/3) / (sum of squared edges), 1 for the regular tetrahedron;
//! - aspect ratio: longest edge over shortest altitude;
//! - smallest containing sphere (section 5, "Containing sphere"): its support is 2, 3 or 4
//!   vertices. It is the circumsphere when the circumcentre lies in the closed tetrahedron;
//!   otherwise the support lies in one face and the sphere is the largest of the four faces'
//!   smallest containing circles (a subset never needs a larger sphere).
//!
//! The free functions are floating-point constructions and do not check validity; [`measures`]
//! and [`measure`] decide validity first with the exact predicate.

use super::triangle::containing_radius_parts;
use super::{InvalidElement, Measure};
use crate::geom::{cross3, dot, norm, sub};
use crate::mesh::validity::tetra_validity;
use crate::mesh::{CellKind, Validity};

/// A tetrahedron: four vertices, positively oriented when valid.
pub type Tet = [[f64; 3]; 4];

/// Local edges (vertex pairs), in the order used by every per-edge array.
pub const EDGES: [[usize; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];

/// For each edge of [`EDGES`], the two vertices not on it (so the faces opposite them are the two
/// faces that contain the edge).
pub const EDGE_OTHERS: [[usize; 2]; 6] = [[2, 3], [1, 3], [1, 2], [0, 3], [0, 2], [0, 1]];

/// Face `k` (opposite vertex `k`), vertices ordered outwards for a positive tetrahedron.
pub const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// All measures of a valid tetrahedron (angles in radians, solid angles in steradians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TetraMeasures {
    /// Dihedral angle at each edge of [`EDGES`], radians.
    pub dihedral_angles: [f64; 6],
    /// Solid angle at each vertex, steradians.
    pub solid_angles: [f64; 4],
    /// Volume (positive).
    pub volume: f64,
    /// Edge lengths, in [`EDGES`] order.
    pub edges: [f64; 6],
    /// Area of the face opposite each vertex.
    pub face_areas: [f64; 4],
    /// Distance from each vertex to the plane of its opposite face.
    pub altitudes: [f64; 4],
    /// Radius of the circumscribed sphere.
    pub circumradius: f64,
    /// Radius of the inscribed sphere.
    pub inradius: f64,
    /// 3 r / R, in (0, 1], 1 for the regular tetrahedron.
    pub radius_ratio: f64,
    /// Radius of the smallest sphere containing the tetrahedron.
    pub containing_radius: f64,
    /// 12 (3V)^(2/3) / sum of squared edges, in (0, 1], 1 for the regular tetrahedron.
    pub mean_ratio: f64,
    /// Longest edge over shortest altitude.
    pub aspect_ratio: f64,
}

fn min_of(a: &[f64]) -> f64 {
    a.iter().copied().fold(f64::INFINITY, f64::min)
}
fn max_of(a: &[f64]) -> f64 {
    a.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

impl TetraMeasures {
    /// Smallest dihedral angle, radians.
    pub fn min_dihedral(&self) -> f64 {
        min_of(&self.dihedral_angles)
    }
    /// Largest dihedral angle, radians.
    pub fn max_dihedral(&self) -> f64 {
        max_of(&self.dihedral_angles)
    }
    /// Smallest solid angle, steradians.
    pub fn min_solid_angle(&self) -> f64 {
        min_of(&self.solid_angles)
    }
    /// Largest solid angle, steradians.
    pub fn max_solid_angle(&self) -> f64 {
        max_of(&self.solid_angles)
    }
    /// Shortest edge.
    pub fn min_edge(&self) -> f64 {
        min_of(&self.edges)
    }
    /// Longest edge.
    pub fn max_edge(&self) -> f64 {
        max_of(&self.edges)
    }
    /// Smallest face area.
    pub fn min_face_area(&self) -> f64 {
        min_of(&self.face_areas)
    }
    /// Largest face area.
    pub fn max_face_area(&self) -> f64 {
        max_of(&self.face_areas)
    }
    /// Shortest altitude.
    pub fn min_altitude(&self) -> f64 {
        min_of(&self.altitudes)
    }
}

/// Six times the signed volume, det(p1 - p0, p2 - p0, p3 - p0).
#[inline]
pub fn six_signed_volume(p: &Tet) -> f64 {
    crate::geom::det3(sub(p[1], p[0]), sub(p[2], p[0]), sub(p[3], p[0]))
}

/// Signed volume, positive for a valid tetrahedron.
#[inline]
pub fn signed_volume(p: &Tet) -> f64 {
    six_signed_volume(p) / 6.0
}

/// Edge vectors `p[j] - p[i]` for the edges `[i, j]` of [`EDGES`].
#[inline]
pub fn edge_vectors(p: &Tet) -> [[f64; 3]; 6] {
    EDGES.map(|[i, j]| sub(p[j], p[i]))
}

/// Squared edge lengths, in [`EDGES`] order.
#[inline]
pub fn squared_edge_lengths(p: &Tet) -> [f64; 6] {
    edge_vectors(p).map(|e| dot(e, e))
}

/// Edge lengths, in [`EDGES`] order.
#[inline]
pub fn edge_lengths(p: &Tet) -> [f64; 6] {
    edge_vectors(p).map(norm)
}

/// Area vectors N_k of the faces (length twice the face area; outward for a positive
/// tetrahedron). They sum to zero.
#[inline]
pub fn face_area_vectors(p: &Tet) -> [[f64; 3]; 4] {
    FACES.map(|[a, b, c]| cross3(sub(p[b], p[a]), sub(p[c], p[a])))
}

/// Area of the face opposite each vertex.
#[inline]
pub fn face_areas(p: &Tet) -> [f64; 4] {
    face_area_vectors(p).map(|n| 0.5 * norm(n))
}

/// Distance from each vertex to the plane of its opposite face, |6V| / |N_k|.
#[inline]
pub fn altitudes(p: &Tet) -> [f64; 4] {
    let v6 = six_signed_volume(p).abs();
    face_area_vectors(p).map(|n| v6 / norm(n))
}

#[inline]
fn dihedral_from(v6: f64, l: f64, nk: [f64; 3], nl: [f64; 3]) -> f64 {
    (v6 * l).atan2(-dot(nk, nl))
}

/// Dihedral angles at the edges of [`EDGES`], radians (for a valid tetrahedron).
pub fn dihedral_angles(p: &Tet) -> [f64; 6] {
    let v6 = six_signed_volume(p);
    let n = face_area_vectors(p);
    let l = edge_lengths(p);
    [0, 1, 2, 3, 4, 5].map(|e| {
        let [k, m] = EDGE_OTHERS[e];
        dihedral_from(v6, l[e], n[k], n[m])
    })
}

/// Cotangents of the dihedral angles at the edges of [`EDGES`]: −N_k·N_l / (6V l_ij) (for a
/// valid tetrahedron; no trigonometric function, see the module docs).
pub fn dihedral_cotangents(p: &Tet) -> [f64; 6] {
    let v6 = six_signed_volume(p);
    let n = face_area_vectors(p);
    let l = edge_lengths(p);
    [0, 1, 2, 3, 4, 5].map(|e| {
        let [k, m] = EDGE_OTHERS[e];
        -dot(n[k], n[m]) / (v6 * l[e])
    })
}

/// Sines of the dihedral angles at the edges of [`EDGES`]: 6V l_ij / |(6V l_ij, N_k·N_l)| (for
/// a valid tetrahedron).
pub fn dihedral_sines(p: &Tet) -> [f64; 6] {
    let v6 = six_signed_volume(p);
    let n = face_area_vectors(p);
    let l = edge_lengths(p);
    [0, 1, 2, 3, 4, 5].map(|e| {
        let [k, m] = EDGE_OTHERS[e];
        let y = v6 * l[e];
        y / y.hypot(dot(n[k], n[m]))
    })
}

/// Van Oosterom-Strackee denominator at vertex `i`: |a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|
/// for the three edge vectors a, b, c leaving `p[i]`.
#[inline]
fn solid_angle_denominator(p: &Tet, i: usize) -> f64 {
    let a = sub(p[(i + 1) % 4], p[i]);
    let b = sub(p[(i + 2) % 4], p[i]);
    let c = sub(p[(i + 3) % 4], p[i]);
    let (la, lb, lc) = (norm(a), norm(b), norm(c));
    la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la
}

/// Solid angle at each vertex, steradians: 2 atan2(6V, denominator) (for a valid tetrahedron).
pub fn solid_angles(p: &Tet) -> [f64; 4] {
    let v6 = six_signed_volume(p);
    [0, 1, 2, 3].map(|i| 2.0 * v6.atan2(solid_angle_denominator(p, i)))
}

/// The vector w = |t|^2 (u x v) + |u|^2 (v x t) + |v|^2 (t x u), with t, u, v = p1-p0, p2-p0,
/// p3-p0; the circumcentre is p0 + w / (2 det(t, u, v)).
#[inline]
fn circum_w(p: &Tet) -> [f64; 3] {
    let t = sub(p[1], p[0]);
    let u = sub(p[2], p[0]);
    let v = sub(p[3], p[0]);
    let (tt, uu, vv) = (dot(t, t), dot(u, u), dot(v, v));
    let a = cross3(u, v);
    let b = cross3(v, t);
    let c = cross3(t, u);
    [0, 1, 2].map(|k| tt * a[k] + uu * b[k] + vv * c[k])
}

/// Circumcentre (non-finite for a flat tetrahedron).
pub fn circumcenter(p: &Tet) -> [f64; 3] {
    let w = circum_w(p);
    let d = 2.0 * six_signed_volume(p);
    [0, 1, 2].map(|k| p[0][k] + w[k] / d)
}

/// Circumradius |w| / |12 V|.
pub fn circumradius(p: &Tet) -> f64 {
    norm(circum_w(p)) / (2.0 * six_signed_volume(p).abs())
}

/// Inradius 3|V| / (sum of face areas).
pub fn inradius(p: &Tet) -> f64 {
    let s: f64 = face_area_vectors(p).iter().map(|n| norm(*n)).sum();
    six_signed_volume(p).abs() / s
}

/// Radius ratio 3r/R.
pub fn radius_ratio(p: &Tet) -> f64 {
    3.0 * inradius(p) / circumradius(p)
}

/// Mean ratio 12 (3|V|)^(2/3) / (sum of squared edges).
pub fn mean_ratio(p: &Tet) -> f64 {
    let s: f64 = squared_edge_lengths(p).iter().sum();
    12.0 * crate::geom::cbrt(0.5 * six_signed_volume(p).abs()).powi(2) / s
}

/// Aspect ratio: longest edge over shortest altitude.
pub fn aspect_ratio(p: &Tet) -> f64 {
    max_of(&edge_lengths(p)) / min_of(&altitudes(p))
}

/// Smallest circle containing the triangle (a, b, c) in space, as (centre, radius): the midpoint
/// of the longest edge if some angle is >= 90 degrees, else the circumcircle.
pub fn triangle_containing_circle(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> ([f64; 3], f64) {
    let pts = [a, b, c];
    let d = |i: usize| dot(sub(pts[(i + 1) % 3], pts[i]), sub(pts[(i + 2) % 3], pts[i]));
    if d(0) <= 0.0 || d(1) <= 0.0 || d(2) <= 0.0 {
        let l2 = |i: usize| {
            let e = sub(pts[(i + 2) % 3], pts[(i + 1) % 3]);
            dot(e, e)
        };
        let k = (0..3).fold(0, |k, i| if l2(i) > l2(k) { i } else { k });
        let (x, y) = (pts[(k + 1) % 3], pts[(k + 2) % 3]);
        ([0, 1, 2].map(|i| 0.5 * (x[i] + y[i])), 0.5 * l2(k).sqrt())
    } else {
        let u = sub(b, a);
        let w = sub(c, a);
        let n = cross3(u, w);
        let nn = dot(n, n);
        let s = cross3(n, u); // (u x w) x u
        let q = cross3(w, n); // w x (u x w)
        let (uu, ww) = (dot(u, u), dot(w, w));
        let off = [0, 1, 2].map(|k| (ww * s[k] + uu * q[k]) / (2.0 * nn));
        ([0, 1, 2].map(|k| a[k] + off[k]), norm(off))
    }
}

/// Whether the circumcentre lies in the closed tetrahedron (floating point), from the area
/// vectors `n`, the circumcentre offset `w` (centre = p0 + w / (2 det)) and `det` = 6V > 0.
#[inline]
fn circumcenter_inside(n: &[[f64; 3]; 4], w: [f64; 3], det: f64, t: [f64; 3]) -> bool {
    // Faces 1..3 contain p0: the centre is inside face k's halfspace iff N_k . w <= 0. Face 0
    // contains p1 = p0 + t: N_0 . (w - 2 det t) <= 0.
    let w0 = [0, 1, 2].map(|k| w[k] - 2.0 * det * t[k]);
    dot(n[0], w0) <= 0.0 && dot(n[1], w) <= 0.0 && dot(n[2], w) <= 0.0 && dot(n[3], w) <= 0.0
}

/// Smallest sphere containing the tetrahedron's vertices, as (centre, radius) (for a valid
/// tetrahedron; see the module docs for the method).
pub fn containing_sphere(p: &Tet) -> ([f64; 3], f64) {
    let n = face_area_vectors(p);
    let det = six_signed_volume(p);
    let w = circum_w(p);
    if det > 0.0 && circumcenter_inside(&n, w, det, sub(p[1], p[0])) {
        let off = [0, 1, 2].map(|k| w[k] / (2.0 * det));
        return ([0, 1, 2].map(|k| p[0][k] + off[k]), norm(off));
    }
    let mut best = ([0.0; 3], f64::NEG_INFINITY);
    for [a, b, c] in FACES {
        let s = triangle_containing_circle(p[a], p[b], p[c]);
        if s.1 > best.1 {
            best = s;
        }
    }
    best
}

/// Radius of the smallest sphere containing the tetrahedron (for a valid tetrahedron).
pub fn containing_radius(p: &Tet) -> f64 {
    containing_sphere(p).1
}

/// Radius-only containing sphere from shared parts: `l2` squared edges, `n` area vectors,
/// `det` = 6V > 0.
fn containing_radius_fast(p: &Tet, l2: &[f64; 6], n: &[[f64; 3]; 4], det: f64) -> f64 {
    let w = circum_w(p);
    if circumcenter_inside(n, w, det, sub(p[1], p[0])) {
        return norm(w) / (2.0 * det);
    }
    let mut r: f64 = 0.0;
    for (k, face) in FACES.iter().enumerate() {
        // Squared edge opposite each face vertex, and the corner dot products by the law of
        // cosines (their signs only pick between two pieces that agree at right angles).
        let [a, b, c] = *face;
        let e = |i: usize, j: usize| l2[edge_index(i, j)];
        let fl2 = [e(b, c), e(a, c), e(a, b)];
        let d = [
            0.5 * (fl2[1] + fl2[2] - fl2[0]),
            0.5 * (fl2[0] + fl2[2] - fl2[1]),
            0.5 * (fl2[0] + fl2[1] - fl2[2]),
        ];
        r = r.max(containing_radius_parts(fl2, d, norm(n[k])));
    }
    r
}

/// Index in [`EDGES`] of the edge joining local vertices `i != j`.
#[inline]
pub fn edge_index(i: usize, j: usize) -> usize {
    let (a, b) = if i < j { (i, j) } else { (j, i) };
    match (a, b) {
        (0, 1) => 0,
        (0, 2) => 1,
        (0, 3) => 2,
        (1, 2) => 3,
        (1, 3) => 4,
        _ => 5,
    }
}

/// Every measure of `p`, or why the tetrahedron has none (decided by the exact predicate).
pub fn measures(p: &Tet) -> Result<TetraMeasures, InvalidElement> {
    InvalidElement::check(tetra_validity(p[0], p[1], p[2], p[3]))?;
    let det = six_signed_volume(p).max(0.0);
    let n = face_area_vectors(p);
    let nl = n.map(norm);
    let l2 = squared_edge_lengths(p);
    let edges = l2.map(f64::sqrt);
    let dihedral_angles = [0, 1, 2, 3, 4, 5].map(|e| {
        let [k, m] = EDGE_OTHERS[e];
        dihedral_from(det, edges[e], n[k], n[m])
    });
    let solid_angles = [0, 1, 2, 3].map(|i| 2.0 * det.atan2(solid_angle_denominator(p, i)));
    let area_sum = nl.iter().sum::<f64>();
    let circumradius = norm(circum_w(p)) / (2.0 * det);
    let inradius = det / area_sum;
    let altitudes = nl.map(|a| det / a);
    let l2_sum: f64 = l2.iter().sum();
    Ok(TetraMeasures {
        dihedral_angles,
        solid_angles,
        volume: det / 6.0,
        edges,
        face_areas: nl.map(|a| 0.5 * a),
        altitudes,
        circumradius,
        inradius,
        radius_ratio: 3.0 * inradius / circumradius,
        containing_radius: containing_radius_fast(p, &l2, &n, det),
        mean_ratio: 12.0 * crate::geom::cbrt(0.5 * det).powi(2) / l2_sum,
        aspect_ratio: max_of(&edges) / min_of(&altitudes),
    })
}

/// Index of the extreme dihedral angle (smallest if `want_min`) without trigonometry: for angles
/// in (0, pi) the order is the inverse of the cotangents -N_k.N_l / (6V l), and 6V is common.
#[inline]
fn extreme_dihedral(l: &[f64; 6], n: &[[f64; 3]; 4], want_min: bool) -> usize {
    let cot6v = |e: usize| {
        let [k, m] = EDGE_OTHERS[e];
        -dot(n[k], n[m]) / l[e]
    };
    let mut best = 0;
    let mut bv = cot6v(0);
    for e in 1..6 {
        let v = cot6v(e);
        if (want_min && v > bv) || (!want_min && v < bv) {
            best = e;
            bv = v;
        }
    }
    best
}

/// One named measure of `p` in user units (degrees for dihedral angles, steradians for solid
/// angles): `None` when `m` does not apply to tetrahedra, `Some(NaN)` when the tetrahedron is
/// inverted or flat (exact predicate).
pub fn measure(p: &Tet, m: Measure) -> Option<f64> {
    if !m.applies_to(CellKind::Tetra) {
        return None;
    }
    if tetra_validity(p[0], p[1], p[2], p[3]) != Validity::Valid {
        return Some(f64::NAN);
    }
    measure_of_valid(p, m)
}

/// [`measure`] of a tetrahedron the caller has found valid by [`tetra_validity`] (its
/// orientation is not decided again).
pub fn measure_of_valid(p: &Tet, m: Measure) -> Option<f64> {
    use Measure::*;
    if !m.applies_to(CellKind::Tetra) {
        return None;
    }
    let det = || six_signed_volume(p).max(0.0);
    let v = match m {
        Volume => det() / 6.0,
        MinEdge => min_of(&squared_edge_lengths(p)).sqrt(),
        MaxEdge => max_of(&squared_edge_lengths(p)).sqrt(),
        EdgeRatio => {
            let l2 = squared_edge_lengths(p);
            (max_of(&l2) / min_of(&l2)).sqrt()
        }
        MinAltitude => det() / max_of(&face_area_vectors(p).map(norm)),
        AspectRatio => {
            let lmax = max_of(&squared_edge_lengths(p)).sqrt();
            lmax * max_of(&face_area_vectors(p).map(norm)) / det()
        }
        Circumradius => norm(circum_w(p)) / (2.0 * det()),
        ContainingRadius => containing_radius_fast(p, &squared_edge_lengths(p), &face_area_vectors(p), det()),
        Inradius => det() / face_area_vectors(p).iter().map(|n| norm(*n)).sum::<f64>(),
        RadiusRatio => {
            // 3r/R = 6 det^2 / (sum |N_k| * |w|).
            let d = det();
            let s: f64 = face_area_vectors(p).iter().map(|n| norm(*n)).sum();
            6.0 * d * d / (s * norm(circum_w(p)))
        }
        MinDihedral | MaxDihedral => {
            let n = face_area_vectors(p);
            let l = edge_lengths(p);
            let e = extreme_dihedral(&l, &n, m == MinDihedral);
            let [k, q] = EDGE_OTHERS[e];
            dihedral_from(det(), l[e], n[k], n[q]).to_degrees()
        }
        MinSolidAngle | MaxSolidAngle => {
            // Omega_i = 2 atan2(6V, den_i) decreases with den_i.
            let dens = [0, 1, 2, 3].map(|i| solid_angle_denominator(p, i));
            let den = if m == MinSolidAngle { max_of(&dens) } else { min_of(&dens) };
            2.0 * det().atan2(den)
        }
        MinFaceArea => 0.5 * min_of(&face_area_vectors(p).map(norm)),
        MaxFaceArea => 0.5 * max_of(&face_area_vectors(p).map(norm)),
        MeanRatio => {
            let s: f64 = squared_edge_lengths(p).iter().sum();
            12.0 * crate::geom::cbrt(0.5 * det()).powi(2) / s
        }
        _ => unreachable!("applies_to(Tetra) lists exactly the measures handled here"),
    };
    Some(v)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    fn regular(a: f64) -> Tet {
        // Alternate corners of a cube of side a / sqrt(2), positively oriented.
        let s = a / 2f64.sqrt();
        let t = [[0.0, 0.0, 0.0], [s, s, 0.0], [s, 0.0, s], [0.0, s, s]];
        if six_signed_volume(&t) > 0.0 {
            t
        } else {
            [t[0], t[2], t[1], t[3]]
        }
    }

    #[test]
    fn face_area_vectors_point_outwards_and_sum_to_zero() {
        let p: Tet = [[0.1, -0.2, 0.3], [1.3, 0.1, -0.2], [0.2, 1.1, 0.4], [0.3, 0.2, 1.5]];
        assert!(six_signed_volume(&p) > 0.0);
        let n = face_area_vectors(&p);
        for k in 0..4 {
            let f = FACES[k][0];
            assert!(dot(n[k], sub(p[k], p[f])) < 0.0, "face {k} normal points inwards");
        }
        for c in 0..3 {
            assert!((n[0][c] + n[1][c] + n[2][c] + n[3][c]).abs() < 1e-14);
        }
        for (e, [i, j]) in EDGES.iter().enumerate() {
            assert_eq!(edge_index(*i, *j), e);
            assert_eq!(edge_index(*j, *i), e);
            let [k, l] = EDGE_OTHERS[e];
            let mut s = [*i, *j, k, l];
            s.sort();
            assert_eq!(s, [0, 1, 2, 3]);
        }
        assert_eq!(
            EDGES.map(|e| e.to_vec()).to_vec(),
            CellKind::Tetra.edges().iter().map(|e| e.to_vec()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn regular_tetrahedron_closed_forms() {
        let a = 1.7;
        let p = regular(a);
        let m = measures(&p).unwrap();
        let dih = (1.0f64 / 3.0).acos();
        for d in m.dihedral_angles {
            assert!(close(d, dih, 1e-14), "{d}");
        }
        let omega = (23.0f64 / 27.0).acos();
        for s in m.solid_angles {
            assert!(close(s, omega, 1e-14), "{s} vs {omega}");
        }
        assert!(close(m.volume, a.powi(3) / (6.0 * 2f64.sqrt()), 1e-14));
        for l in m.edges {
            assert!(close(l, a, 1e-14));
        }
        for f in m.face_areas {
            assert!(close(f, 3f64.sqrt() / 4.0 * a * a, 1e-14));
        }
        for h in m.altitudes {
            assert!(close(h, a * (2.0f64 / 3.0).sqrt(), 1e-14));
        }
        assert!(close(m.circumradius, a * 6f64.sqrt() / 4.0, 1e-14));
        assert!(close(m.inradius, a * 6f64.sqrt() / 12.0, 1e-14));
        assert!(close(m.radius_ratio, 1.0, 1e-14));
        assert!(close(m.mean_ratio, 1.0, 1e-14));
        assert!(close(m.containing_radius, m.circumradius, 1e-14));
        assert!(close(m.aspect_ratio, 1.5f64.sqrt(), 1e-14));
        let (c, r) = containing_sphere(&p);
        let cc = circumcenter(&p);
        assert!(close(r, m.circumradius, 1e-14));
        for k in 0..3 {
            assert!((c[k] - cc[k]).abs() < 1e-14);
        }
    }

    #[test]
    fn trirectangular_tetrahedron_closed_forms() {
        let o = [0.0, 0.0, 0.0];
        let p: Tet = [o, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let m = measures(&p).unwrap();
        let slant = (1.0 / 3f64.sqrt()).acos();
        // Edges at the right corner: 01, 02, 03.
        for e in 0..3 {
            assert!(close(m.dihedral_angles[e], FRAC_PI_2, 1e-15));
        }
        for e in 3..6 {
            assert!(close(m.dihedral_angles[e], slant, 1e-15));
        }
        assert!(close(m.solid_angles[0], FRAC_PI_2, 1e-15));
        for i in 1..4 {
            assert!(close(m.solid_angles[i], 2.0 * slant - FRAC_PI_2, 1e-14));
        }
        assert!(close(m.volume, 1.0 / 6.0, 1e-15));
        assert!(close(m.face_areas[0], 3f64.sqrt() / 2.0, 1e-15));
        for k in 1..4 {
            assert!(close(m.face_areas[k], 0.5, 1e-15));
            assert!(close(m.altitudes[k], 1.0, 1e-15));
        }
        assert!(close(m.altitudes[0], 1.0 / 3f64.sqrt(), 1e-15));
        assert!(close(m.circumradius, 3f64.sqrt() / 2.0, 1e-15));
        assert!(close(m.inradius, 1.0 / (3.0 + 3f64.sqrt()), 1e-15));
        // The circumcentre (1/2, 1/2, 1/2) is outside; the containing sphere is the circumcircle
        // of the equilateral face of side sqrt 2.
        assert!(close(m.containing_radius, (2.0f64 / 3.0).sqrt(), 1e-15));
        let (c, r) = containing_sphere(&p);
        assert!(close(r, (2.0f64 / 3.0).sqrt(), 1e-15));
        for k in 0..3 {
            assert!(close(c[k], 1.0 / 3.0, 1e-15));
        }
        assert!(close(m.mean_ratio, 12.0 * 0.5f64.powf(2.0 / 3.0) / 9.0, 1e-15));
        assert!(close(m.aspect_ratio, 2f64.sqrt() * 3f64.sqrt(), 1e-15));
    }

    #[test]
    fn cap_tetrahedron_has_a_large_solid_angle() {
        // Apex just above the centroid of a wide base: the apex solid angle approaches 2 pi
        // and the Van Oosterom-Strackee denominator goes negative.
        let p: Tet = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0 / 3.0, 1.0 / 3.0, 0.01]];
        let m = measures(&p).unwrap();
        assert!(m.solid_angles[3] > PI, "{}", m.solid_angles[3]);
        assert!(m.solid_angles[3] < 2.0 * PI);
        let s: f64 = m.solid_angles.iter().sum();
        let d: f64 = m.dihedral_angles.iter().sum();
        // Sum over vertices of (sum of incident dihedrals - pi): 2 * sum of dihedrals - 4 pi.
        assert!(close(s, 2.0 * d - 4.0 * PI, 1e-13));
    }

    #[test]
    fn inverted_and_flat_tetrahedra_have_no_measures() {
        let o = [0.0, 0.0, 0.0];
        let neg: Tet = [o, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(measures(&neg), Err(InvalidElement::Inverted));
        let flat: Tet = [o, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.3, 0.3, 0.0]];
        assert_eq!(measures(&flat), Err(InvalidElement::Degenerate));
        for t in [neg, flat] {
            for m in Measure::all() {
                if let Some(v) = measure(&t, *m) {
                    assert!(v.is_nan(), "{m:?} of an invalid tetrahedron is {v}");
                }
            }
        }
    }
}
