//! Exact orientation predicates (Shewchuk's adaptive arithmetic through the `robust` crate).

/// Sign of an exact predicate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    /// Strictly negative (clockwise / negatively oriented).
    Negative,
    /// Exactly zero (degenerate: collinear or coplanar).
    Zero,
    /// Strictly positive (counter-clockwise / positively oriented).
    Positive,
}

impl Sign {
    fn of(v: f64) -> Sign {
        if v > 0.0 {
            Sign::Positive
        } else if v < 0.0 {
            Sign::Negative
        } else {
            Sign::Zero
        }
    }
}

/// Exact sign of twice the signed area of triangle (a, b, c): positive when counter-clockwise.
#[inline]
pub fn orient2d(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Sign {
    let r = robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    );
    Sign::of(r)
}

/// Exact sign of six times the signed volume of tetrahedron (a, b, c, d): positive when
/// det(b-a, c-a, d-a) > 0 (d lies on the side of the plane abc that the right-hand rule
/// assigns to the normal (b-a)x(c-a)).
#[inline]
pub fn orient3d(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> Sign {
    // robust::orient3d returns a positive value when d lies *below* the plane through a, b, c
    // (seen counter-clockwise from above), i.e. the opposite of det(b-a, c-a, d-a).
    let r = robust::orient3d(
        robust::Coord3D { x: a[0], y: a[1], z: a[2] },
        robust::Coord3D { x: b[0], y: b[1], z: b[2] },
        robust::Coord3D { x: c[0], y: c[1], z: c[2] },
        robust::Coord3D { x: d[0], y: d[1], z: d[2] },
    );
    Sign::of(-r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orient2d_sign_matches_ccw() {
        assert_eq!(orient2d([0.0, 0.0], [1.0, 0.0], [0.0, 1.0]), Sign::Positive);
        assert_eq!(orient2d([0.0, 0.0], [0.0, 1.0], [1.0, 0.0]), Sign::Negative);
        assert_eq!(orient2d([0.0, 0.0], [1.0, 1.0], [2.0, 2.0]), Sign::Zero);
    }

    #[test]
    fn orient3d_sign_matches_determinant() {
        let o = [0.0, 0.0, 0.0];
        let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        assert_eq!(orient3d(o, x, y, z), Sign::Positive);
        assert_eq!(orient3d(o, y, x, z), Sign::Negative);
        assert_eq!(orient3d(o, x, y, [0.5, 0.5, 0.0]), Sign::Zero);
    }

    #[test]
    fn orient2d_is_exact_near_degeneracy() {
        // Points almost collinear; floating-point evaluation of the determinant can get the
        // sign wrong, the exact predicate must agree with the exact rational answer (zero).
        let a = [0.5, 0.5];
        let b = [12.0, 12.0];
        let c = [24.0, 24.0];
        assert_eq!(orient2d(a, b, c), Sign::Zero);
        let c2 = [24.0, 24.0 + 24.0 * f64::EPSILON];
        assert_eq!(orient2d(a, b, c2), Sign::Positive);
    }
}
