//! Measures of a d-simplex in R^d (tetrahedra are d = 3), for any dimension: signed volume,
//! edges, facet measures, altitudes, dihedral angles, the smallest containing ball, mean ratio
//! and volume-length ratio. Plain floating point on coordinates; validity is decided
//! elsewhere, by exact predicates.
//!
//! A simplex is given as a slice of its d+1 vertices `p`; it is positively oriented when
//! det[p1 − p0, …, pd − p0] > 0. Facet `i` is the facet opposite vertex `i`.
//!
//! Formulas (checked against [`super::tetra`] in 3D by the tests):
//! - volume V = det[p1 − p0, …, pd − p0] / d!;
//! - the k-measure of k+1 points: sqrt(det G) / k!, G the Gram matrix of their edge vectors
//!   from the first point;
//! - altitude at vertex i: d V / |facet i|;
//! - dihedral angle at the (d−2)-face shared by facets i and j: cos θ = −n_i·n_j (outward unit
//!   normals) and sin θ = d V |face_ij| / ((d−1) |facet i| |facet j|), so θ = atan2(sin, cos)
//!   is accurate at both ends;
//! - smallest containing ball: the ball of the support subset S (circumcentre of S in its
//!   affine hull) whose barycentric coordinates are nonnegative and which contains every
//!   vertex, the smallest such over all subsets (at most 2^(d+1) of them);
//! - mean ratio (V / V_reg(l_rms))^(2/d) and volume-length V / V_reg(l_rms), with l_rms the
//!   root mean square edge length and V_reg(l) the volume of the regular simplex of side l:
//!   both 1 on the regular simplex.

use super::Measure;
use crate::geom::{dot, sub};

/// Measure `m` of the simplex `p` (D+1 vertices, any dimension): `None` when the measure is
/// not defined for simplices here, `Some(NaN)` when exact predicates say the simplex is not
/// positively oriented. Angles in degrees.
pub fn measure<const D: usize>(p: &[[f64; D]], m: Measure) -> Option<f64> {
    if crate::geom::orient_nd(p) != crate::geom::Sign::Positive {
        return Some(f64::NAN);
    }
    let n = p.len();
    let pairs = || (0..n).flat_map(move |i| (i + 1..n).map(move |j| (i, j)));
    let edges = || pairs().map(|(i, j)| crate::geom::dist(p[i], p[j]));
    let facets = || (0..n).map(|i| facet_measure(p, i));
    let dihedrals = || pairs().map(|(i, j)| dihedral_angle(p, i, j).to_degrees());
    Some(match m {
        Measure::Volume => signed_volume(p),
        Measure::MinEdge => edges().fold(f64::INFINITY, f64::min),
        Measure::MaxEdge => edges().fold(0.0, f64::max),
        Measure::EdgeRatio => edges().fold(0.0, f64::max) / edges().fold(f64::INFINITY, f64::min),
        Measure::MinAltitude => D as f64 * signed_volume(p) / facets().fold(0.0, f64::max),
        Measure::ContainingRadius => containing_radius(p),
        Measure::MinDihedral => dihedrals().fold(f64::INFINITY, f64::min),
        Measure::MaxDihedral => dihedrals().fold(0.0, f64::max),
        Measure::MinFaceArea => facets().fold(f64::INFINITY, f64::min),
        Measure::MaxFaceArea => facets().fold(0.0, f64::max),
        Measure::MeanRatio => mean_ratio(p),
        _ => return None,
    })
}

/// d! as a float.
pub fn factorial(d: usize) -> f64 {
    (1..=d).map(|k| k as f64).product()
}

/// Volume of the regular d-simplex of unit side: sqrt((d+1) / 2^d) / d!.
pub fn regular_volume(d: usize) -> f64 {
    if d == 0 {
        return 1.0;
    }
    (((d + 1) as f64) / 2f64.powi(d as i32)).sqrt() / factorial(d)
}

/// Determinant of a D×D matrix (rows): the triple product r0 · (r1 × r2) in 3D, the cross
/// product in 2D, Gaussian elimination with partial pivoting beyond.
pub fn det<const D: usize>(mut m: [[f64; D]; D]) -> f64 {
    if D == 3 {
        let (a, b, c) = (m[0], m[1], m[2]);
        return a[0] * (b[1] * c[2] - b[2] * c[1])
            + a[1] * (b[2] * c[0] - b[0] * c[2])
            + a[2] * (b[0] * c[1] - b[1] * c[0]);
    }
    if D == 2 {
        return m[0][0] * m[1][1] - m[0][1] * m[1][0];
    }
    let mut det = 1.0;
    for k in 0..D {
        let mut p = k;
        for i in k + 1..D {
            if m[i][k].abs() > m[p][k].abs() {
                p = i;
            }
        }
        if m[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            m.swap(p, k);
            det = -det;
        }
        let piv = m[k][k];
        det *= piv;
        for i in k + 1..D {
            let f = m[i][k] / piv;
            if f != 0.0 {
                for j in k..D {
                    m[i][j] -= f * m[k][j];
                }
            }
        }
    }
    det
}

/// The generalised cross product N of D−1 vectors `v`: N·w = det[w, v_1, …, v_{D−1}] for every
/// w (rows of the determinant). In 3D, v_1 × v_2.
pub fn cross_nd<const D: usize>(v: &[[f64; D]]) -> [f64; D] {
    debug_assert_eq!(v.len() + 1, D);
    if D == 3 {
        let (a, b) = (v[0], v[1]);
        let mut n = [0.0; D];
        n[0] = a[1] * b[2] - a[2] * b[1];
        n[1] = a[2] * b[0] - a[0] * b[2];
        n[2] = a[0] * b[1] - a[1] * b[0];
        return n;
    }
    let mut n = [0.0; D];
    for (i, ni) in n.iter_mut().enumerate() {
        let mut m = [[0.0; D]; D];
        m[0][i] = 1.0;
        for (r, vr) in v.iter().enumerate() {
            m[r + 1] = *vr;
        }
        *ni = det(m);
    }
    n
}

/// det[p1 − p0, …, pD − p0] (d! times the signed volume) of `p` (D+1 points).
pub fn det_volume<const D: usize>(p: &[[f64; D]]) -> f64 {
    let mut m = [[0.0; D]; D];
    for i in 0..D {
        m[i] = sub(p[i + 1], p[0]);
    }
    det(m)
}

/// Signed volume of the simplex `p`.
pub fn signed_volume<const D: usize>(p: &[[f64; D]]) -> f64 {
    det_volume(p) / factorial(D)
}

/// The k-dimensional measure of the simplex spanned by the k+1 points `q` (any k ≤ D).
pub fn measure_of<const D: usize>(q: &[[f64; D]]) -> f64 {
    let k = q.len() - 1;
    if k == 0 {
        return 1.0;
    }
    if k == 1 {
        return crate::geom::dist(q[0], q[1]);
    }
    if D == 3 && k == 2 {
        let n = cross_nd::<D>(&[sub(q[1], q[0]), sub(q[2], q[0])]);
        return 0.5 * dot(n, n).sqrt();
    }
    // Gram determinant of the edge vectors, at most D×D (k ≤ D).
    let mut g = [[0.0; D]; D];
    for i in 0..D {
        g[i][i] = 1.0;
    }
    for i in 0..k {
        for j in 0..k {
            g[i][j] = dot(sub(q[i + 1], q[0]), sub(q[j + 1], q[0]));
        }
    }
    det(g).max(0.0).sqrt() / factorial(k)
}

/// The vertices of `p` but `i`, in order.
fn others<const D: usize>(p: &[[f64; D]], i: usize, out: &mut [[f64; D]]) {
    let mut k = 0;
    for (j, q) in p.iter().enumerate() {
        if j != i {
            out[k] = *q;
            k += 1;
        }
    }
}

/// Measure of facet `i` (opposite vertex `i`).
pub fn facet_measure<const D: usize>(p: &[[f64; D]], i: usize) -> f64 {
    let mut f = [[0.0; D]; 8];
    others(p, i, &mut f[..D]);
    measure_of(&f[..D])
}

/// Measure of the (d−2)-face shared by facets `i` and `j` (the vertices but i and j).
pub fn ridge_measure<const D: usize>(p: &[[f64; D]], i: usize, j: usize) -> f64 {
    let mut f = [[0.0; D]; 8];
    let mut k = 0;
    for (m, q) in p.iter().enumerate() {
        if m != i && m != j {
            f[k] = *q;
            k += 1;
        }
    }
    measure_of(&f[..k])
}

/// Outward normal of facet `i` of a positively oriented simplex, with length (D−1)! times the
/// facet's measure (the gradient of −d! V with respect to p_i).
pub fn facet_normal<const D: usize>(p: &[[f64; D]], i: usize) -> [f64; D] {
    let mut f = [[0.0; D]; 8];
    others(p, i, &mut f[..D]);
    let mut v = [[0.0; D]; 8];
    for k in 1..D {
        v[k - 1] = sub(f[k], f[0]);
    }
    // d!V = σ_i det[f1 − p_i, f2 − f1, …] = σ_i N·(f1 − p_i): the gradient in p_i is −σ_i N,
    // pointing into the simplex; σ_i = (−1)^i moves p_i to the front.
    let n = cross_nd::<D>(&v[..D - 1]);
    let s = if i % 2 == 0 { 1.0 } else { -1.0 };
    n.map(|c| s * c)
}

/// Every edge length, in the order (0,1), (0,2), …, (0,d), (1,2), ….
pub fn edge_lengths<const D: usize>(p: &[[f64; D]], out: &mut Vec<f64>) {
    out.clear();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            out.push(crate::geom::dist(p[i], p[j]));
        }
    }
}

/// Sum of squared edge lengths.
pub fn squared_edge_sum<const D: usize>(p: &[[f64; D]]) -> f64 {
    let mut s = 0.0;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let e = sub(p[i], p[j]);
            s += dot(e, e);
        }
    }
    s
}

/// (cos θ, sin θ) of the dihedral angle θ at the ridge shared by facets `i` and `j` of a
/// positively oriented simplex (see the module docs).
fn dihedral_cos_sin<const D: usize>(p: &[[f64; D]], i: usize, j: usize) -> (f64, f64) {
    let (ni, nj) = (facet_normal(p, i), facet_normal(p, j));
    let (li, lj) = (dot(ni, ni).sqrt(), dot(nj, nj).sqrt());
    let cos = -dot(ni, nj) / (li * lj);
    let d = D as f64;
    let fi = li / factorial(D - 1);
    let fj = lj / factorial(D - 1);
    let sin = d * signed_volume(p) * ridge_measure(p, i, j) / ((d - 1.0) * fi * fj);
    (cos, sin)
}

/// Cotangent of the dihedral angle at the ridge shared by facets `i` and `j` (positively
/// oriented simplex; see the module docs).
pub fn dihedral_cot<const D: usize>(p: &[[f64; D]], i: usize, j: usize) -> f64 {
    let (cos, sin) = dihedral_cos_sin(p, i, j);
    cos / sin
}

/// Dihedral angle (radians) at the ridge shared by facets `i` and `j`.
pub fn dihedral_angle<const D: usize>(p: &[[f64; D]], i: usize, j: usize) -> f64 {
    let (cos, sin) = dihedral_cos_sin(p, i, j);
    sin.atan2(cos)
}

/// The smallest ball containing the points `q` (at most 8, any dimension D ≥ their affine
/// dimension): (centre, radius, barycentric weights of the centre in the support, 0 for the
/// points outside it). See the module docs for the method.
pub fn containing_ball<const D: usize>(q: &[[f64; D]]) -> ([f64; D], f64, [f64; 8]) {
    let n = q.len();
    debug_assert!((1..=8).contains(&n));
    let mut best: ([f64; D], f64, [f64; 8]) = (q[0], f64::INFINITY, [0.0; 8]);
    if n == 1 {
        best.1 = 0.0;
        best.2[0] = 1.0;
        return best;
    }
    for mask in 1u32..(1 << n) {
        let k = mask.count_ones() as usize;
        if k < 2 {
            continue;
        }
        let mut idx = [0usize; 8];
        let mut m = 0;
        for (i, slot) in (0..n).filter(|i| mask & (1 << i) != 0).zip(0..) {
            idx[slot] = i;
            m += 1;
        }
        let Some((c, lam)) = circumcentre(q, &idx[..m]) else { continue };
        if lam[..m].iter().any(|&l| l < -1e-12) {
            continue;
        }
        let r2 = {
            let e = sub(q[idx[0]], c);
            dot(e, e)
        };
        if !(r2.sqrt() < best.1) {
            continue;
        }
        let encloses = (0..n).all(|i| {
            let e = sub(q[i], c);
            dot(e, e) <= r2 * (1.0 + 1e-12) + 1e-300
        });
        if encloses {
            let mut w = [0.0; 8];
            for s in 0..m {
                w[idx[s]] = lam[s];
            }
            best = (c, r2.sqrt(), w);
        }
    }
    best
}

/// Circumcentre of the points `q[idx]` within their affine hull, with its barycentric
/// coordinates; `None` when they are affinely dependent (to rounding).
fn circumcentre<const D: usize>(q: &[[f64; D]], idx: &[usize]) -> Option<([f64; D], [f64; 8])> {
    let m = idx.len() - 1;
    let o = q[idx[0]];
    let mut e = [[0.0; D]; 8];
    for s in 0..m {
        e[s] = sub(q[idx[s + 1]], o);
    }
    // (E^T E) mu = diag(E^T E) / 2.
    let mut a = [0.0; 64];
    let mut b = [0.0; 8];
    for i in 0..m {
        for j in 0..m {
            a[i * m + j] = dot(e[i], e[j]);
        }
        b[i] = 0.5 * dot(e[i], e[i]);
    }
    crate::geom::solve_dense(&mut a[..m * m], &mut b[..m], m)?;
    let mut c = o;
    let mut lam = [0.0; 8];
    let mut s = 0.0;
    for i in 0..m {
        for k in 0..D {
            c[k] += b[i] * e[i][k];
        }
        lam[i + 1] = b[i];
        s += b[i];
    }
    lam[0] = 1.0 - s;
    Some((c, lam))
}

/// Radius of the smallest containing ball of the simplex.
pub fn containing_radius<const D: usize>(p: &[[f64; D]]) -> f64 {
    containing_ball(p).1
}

/// Mean ratio (V / V_reg(l_rms))^(2/d): 1 on the regular simplex (positive volume assumed).
pub fn mean_ratio<const D: usize>(p: &[[f64; D]]) -> f64 {
    let v = volume_length(p);
    match D {
        2 => v,
        3 => {
            let c = crate::geom::cbrt(v);
            c * c
        }
        4 => v.sqrt(),
        _ => v.powf(2.0 / D as f64),
    }
}

/// Volume-length ratio V / V_reg(l_rms): 1 on the regular simplex.
pub fn volume_length<const D: usize>(p: &[[f64; D]]) -> f64 {
    let e = (D * (D + 1) / 2) as f64;
    let l_rms = (squared_edge_sum(p) / e).sqrt();
    signed_volume(p) / (regular_volume(D) * l_rms.powi(D as i32))
}

/// Solid angle (steradians) at vertex `i` of a tetrahedron, by Van Oosterom and Strackee's
/// formula (3D only).
pub fn solid_angle_3(p: &[[f64; 3]], i: usize) -> f64 {
    let (num, den) = solid_angle_parts_3(p, i);
    2.0 * num.atan2(den)
}

/// (6V, the Van Oosterom–Strackee denominator) at vertex `i` of a positively oriented
/// tetrahedron: tan(Ω/2) = 6V / den.
pub fn solid_angle_parts_3(p: &[[f64; 3]], i: usize) -> (f64, f64) {
    let mut f = [[0.0; 3]; 3];
    others(p, i, &mut f);
    let (a, b, c) = (sub(f[0], p[i]), sub(f[1], p[i]), sub(f[2], p[i]));
    let (la, lb, lc) = (dot(a, a).sqrt(), dot(b, b).sqrt(), dot(c, c).sqrt());
    let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    (det_volume(p).abs(), den)
}
