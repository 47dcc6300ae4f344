//! Planar meshes given with three coordinates: find their plane, work in its 2D frame, map
//! results back.
//!
//! When one coordinate is constant (exactly), that axis is dropped and the others are kept as
//! they are (bit-exact round trip). Otherwise an orthonormal frame (origin, u, v) of the best
//! plane is used and every point must lie within `PLANARITY_TOL` (relative to the bounding-box
//! diagonal) of it, or within the rounding of single precision when every coordinate is a
//! single-precision value (`PLANARITY_TOL_F32`); the mesh is refused as non-planar otherwise.

use crate::error::{Error, Result};
use crate::geom::{cross3, dot, norm, point, scale, sub};

/// Relative distance to the plane (of the bounding-box diagonal) beyond which a surface mesh is
/// called non-planar.
pub const PLANARITY_TOL: f64 = 1e-9;

/// The same for coordinates that are all single-precision values (a file of `float`s): the
/// distance to the plane, relative to the largest coordinate's magnitude, that rounding each
/// coordinate to single precision (half an ulp, 2⁻²⁴ relative) can make, with room for the
/// fitted plane's own rounding; the larger of the two tolerances applies.
pub const PLANARITY_TOL_F32: f64 = 8.0 * f32::EPSILON as f64;

/// A map between 3D points of a planar mesh and 2D working coordinates.
#[derive(Clone, Debug, PartialEq)]
pub enum PlaneFrame {
    /// Coordinate `axis` is the constant `value`; the other two are kept in order.
    Axis {
        /// The dropped axis (0, 1 or 2).
        axis: usize,
        /// Its constant value.
        value: f64,
    },
    /// A general plane: p = origin + s u + t v.
    General {
        /// A point of the plane.
        origin: [f64; 3],
        /// First in-plane unit vector.
        u: [f64; 3],
        /// Second in-plane unit vector (u x v is the plane's unit normal).
        v: [f64; 3],
    },
}

impl PlaneFrame {
    /// Detects the plane of `points` (`n * 3`), or says how far from planar they are.
    pub fn detect(points: &[f64]) -> Result<PlaneFrame> {
        let n = points.len() / 3;
        if n == 0 {
            return Err(Error::Empty("no vertices".into()));
        }
        if let Some(i) = points.iter().position(|x| !x.is_finite()) {
            return Err(Error::NonFinite { vertex: i / 3 });
        }
        if let Some(i) = points.iter().position(|x| x.abs() > super::MAX_COORD) {
            return Err(super::beyond_max_coord(i / 3));
        }
        for axis in [2, 1, 0] {
            let value = points[axis];
            if (0..n).all(|i| points[3 * i + axis] == value) {
                return Ok(PlaneFrame::Axis { axis, value });
            }
        }
        let p = |i: usize| point::<3>(points, i);
        let mut lo = p(0);
        let mut hi = p(0);
        let mut c = [0.0; 3];
        for i in 0..n {
            let q = p(i);
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
                c[k] += q[k] / n as f64;
            }
        }
        let diag = norm(sub(hi, lo));
        // Newell-style normal: farthest point from the centroid, then the point farthest
        // from that line; refine with the covariance's least direction would be overkill.
        let a = (0..n).max_by(|&i, &j| norm(sub(p(i), c)).total_cmp(&norm(sub(p(j), c)))).unwrap();
        let ea = sub(p(a), c);
        let b = (0..n)
            .max_by(|&i, &j| norm(cross3(ea, sub(p(i), c))).total_cmp(&norm(cross3(ea, sub(p(j), c)))))
            .unwrap();
        let nrm = cross3(ea, sub(p(b), c));
        let ln = norm(nrm);
        if !(ln > 0.0) {
            return Err(Error::Unsupported("all vertices are collinear".into()));
        }
        let nrm = scale(nrm, 1.0 / ln);
        let worst = (0..n).map(|i| dot(sub(p(i), c), nrm).abs()).fold(0.0, f64::max);
        let mut tol = PLANARITY_TOL * diag;
        if points.iter().all(|&x| x as f32 as f64 == x) {
            // Single-precision input: planar up to its own rounding.
            tol = tol.max(PLANARITY_TOL_F32 * points.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        }
        if worst > tol {
            return Err(Error::NotPlanar(format!(
                "vertices lie up to {:.3e} from their best plane ({:.1e} of the mesh size); only planar triangle/quad meshes and tetrahedral meshes can be smoothed",
                worst,
                worst / diag
            )));
        }
        let u = scale(ea, 1.0 / norm(ea));
        let v = cross3(nrm, u);
        Ok(PlaneFrame::General { origin: c, u, v })
    }

    /// Maps `n * 3` points to `n * 2` plane coordinates.
    pub fn to_plane(&self, points: &[f64]) -> Vec<f64> {
        let n = points.len() / 3;
        let mut out = Vec::with_capacity(2 * n);
        for i in 0..n {
            let q = point::<3>(points, i);
            match self {
                PlaneFrame::Axis { axis, .. } => {
                    for k in 0..3 {
                        if k != *axis {
                            out.push(q[k]);
                        }
                    }
                }
                PlaneFrame::General { origin, u, v } => {
                    let d = sub(q, *origin);
                    out.push(dot(d, *u));
                    out.push(dot(d, *v));
                }
            }
        }
        out
    }

    /// Maps one point of plane coordinates to 3D.
    pub fn point_to_space(&self, p: [f64; 2]) -> [f64; 3] {
        match self {
            PlaneFrame::Axis { axis, value } => {
                let mut out = [0.0; 3];
                let mut it = p.iter();
                for (k, o) in out.iter_mut().enumerate() {
                    *o = if k == *axis { *value } else { *it.next().unwrap() };
                }
                out
            }
            PlaneFrame::General { origin, u, v } => {
                let mut out = [0.0; 3];
                for k in 0..3 {
                    out[k] = origin[k] + p[0] * u[k] + p[1] * v[k];
                }
                out
            }
        }
    }

    /// Maps plane coordinates back to 3D. Points whose plane coordinates equal those of
    /// `to_plane(original)` keep their original coordinates bit for bit.
    pub fn to_space(&self, plane: &[f64], original: &[f64]) -> Vec<f64> {
        let n = plane.len() / 2;
        let before = self.to_plane(original);
        let mut out = Vec::with_capacity(3 * n);
        for i in 0..n {
            let (s, t) = (plane[2 * i], plane[2 * i + 1]);
            if s == before[2 * i] && t == before[2 * i + 1] {
                out.extend_from_slice(&original[3 * i..3 * i + 3]);
                continue;
            }
            out.extend_from_slice(&self.point_to_space([s, t]));
        }
        out
    }
}
