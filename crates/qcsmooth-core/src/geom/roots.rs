//! A cube root for the hot paths: the mean ratio of a tetrahedron is (its volume-length ratio)
//! to the power 2/3, evaluated for every cell of a star at each placement's acceptance test
//! and in the solvers' pieces, where the library's correctly rounded `f64::cbrt` costs about
//! five times this.

/// Bias of the first estimate: dividing the bits of x by 3 divides its exponent by 3 (and
/// roughly its mantissa's logarithm); this constant restores the exponent bias, leaving the
/// estimate within 3.3% of the cube root for every normal x.
const CBRT_BIAS: u64 = 0x2A9F_7893_782D_A1CE;

/// The cube root of `x`, within one unit in the last place of `f64::cbrt` for every normal
/// positive x (four Newton steps from a bit-level estimate: 3.3% → 1e-3 → 1e-6 → 1e-12, the
/// last one as a correction added to the estimate); zero, negative, subnormal, infinite and NaN arguments go to `f64::cbrt`.
#[inline]
pub fn cbrt(x: f64) -> f64 {
    if !(f64::MIN_POSITIVE..=f64::MAX).contains(&x) {
        return x.cbrt();
    }
    let mut y = f64::from_bits(x.to_bits() / 3 + CBRT_BIAS);
    for _ in 0..3 {
        y = (2.0 * y + x / (y * y)) * (1.0 / 3.0);
    }
    // The last step as a small correction added to y (its rounding error is the correction's,
    // not y's).
    y + (x / (y * y) - y) * (1.0 / 3.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::SplitMix64;

    /// Within one ulp of the library's cube root over the whole normal range (random
    /// exponents and mantissas, powers of two, perfect cubes, the ends of the range), and the
    /// library's own answer elsewhere.
    #[test]
    fn cbrt_is_within_an_ulp_of_the_library() {
        let mut rng = SplitMix64(9);
        let mut xs: Vec<f64> = (0..200_000)
            .map(|_| {
                let e = (rng.next_u64() % 2045) as i64 - 1022;
                let m = 1.0 + (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                m * 2f64.powi(e as i32)
            })
            .collect();
        xs.extend((-1022..1024).map(|e| 2f64.powi(e)));
        xs.extend((1..2000).map(|k| (k as f64).powi(3)));
        xs.extend([f64::MIN_POSITIVE, f64::MAX, 1.0, 8.0, 0.125, 1e-300, 1e300]);
        let mut worst = 0u64;
        for &x in xs.iter().filter(|x| x.is_finite() && **x > 0.0) {
            let (a, b) = (cbrt(x).to_bits(), x.cbrt().to_bits());
            worst = worst.max(a.abs_diff(b));
        }
        assert!(worst <= 1, "{worst} ulps");
        for x in [0.0, -0.0, -8.0, 1e-310, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(cbrt(x).to_bits(), x.cbrt().to_bits());
        }
        assert!(cbrt(f64::NAN).is_nan());
    }
}
