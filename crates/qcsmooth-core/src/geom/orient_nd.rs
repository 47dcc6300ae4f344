//! Exact orientation of a simplex in any dimension: the sign of `det[p1-p0, ..., pD-p0]`.
//!
//! # Method
//!
//! [`orient_nd`] first runs a floating-point *filter* whose answer, when it gives one, is proved
//! right; when it cannot decide, an *exact* evaluation with big integers settles the sign.
//!
//! **Filter** (stack arrays only, no heap allocation). Let `A` be the exact difference matrix,
//! rows `A_i = p_i - p_0`, `u = 2^-53` the unit roundoff.
//!
//! 1. `Ã = fl(A)`: each subtraction is correctly rounded, `Ã_ij = A_ij (1 + δ_ij)`, `|δ| <= u`
//!    (a difference that would be subnormal is exact, so this holds without exception). A
//!    difference that overflows sends the input to the exact path. A row that is exactly zero
//!    (`fl(x - y) = 0` only when `x = y`) means `det A = 0`, returned at once.
//! 2. Each row is scaled by a power of two `2^k_i` so that its largest entry lies in `[1, 2)`:
//!    `Â = SÃ + F` with `S = diag(2^k_i) > 0` and `|F_ij| <= 2^-1074` (only downscaling can round,
//!    when an entry becomes subnormal). `det(SA)` has the sign of `det A`.
//! 3. Gaussian elimination with partial pivoting on `Â` gives `L̂Û = PÂ + H` with
//!    `|H| <= γ_D |L̂||Û|` plus underflow terms (Higham, *Accuracy and Stability of Numerical
//!    Algorithms*, 2nd ed., Thm. 9.3), `γ_D = Du/(1-Du)`. By the triangle inequality row `i` of
//!    `H` has 2-norm at most `h_i = γ_D Σ_{k<=i} |l̂_ik| ‖û_k‖ + τ`, where the constant
//!    `τ = 2^-980` bounds every underflow contribution (each below `2^-1030` per entry for
//!    `D <= 32`, as `|l̂_ik| <= 1` and pivots are at most `2^(D+1)`), and also the tiny terms of
//!    step 4.
//! 4. Hence `PSA = L̂Û - E`, `E = H + PF + PG` with `G = S(Ã - A)`, `|G_ij| <= 2u (|Â_ij| + 2^-1074)`.
//!    By multilinearity of the determinant in its rows and Hadamard's inequality (2-norms),
//!    `|det(M - E) - det M| <= Π(‖m_i‖ + ‖e_i‖) - Π‖m_i‖ = Π‖m_i‖ (Π(1 + ε_i) - 1)` with
//!    `ε_i = ‖e_i‖/‖m_i‖`, where any upper bounds may stand for the norms:
//!    `‖m_i‖ <= N_i + h_i` (`N_i` the 2-norm of row `i` of `PÂ`) and `‖e_i‖ <= h_i + 2u N_i + τ`.
//! 5. The bound `R` is computed with positive terms only (no cancellation: `Π(1+ε_i) - 1` by the
//!    recurrence `t <- t + ε (1 + t)`; norms with a power-of-two prescaling, so without
//!    harmful underflow), all in the normal range (every `N_i >= 1`), so its relative rounding
//!    error is `O(D^2 u)`, far below the factor 2 allowed for it; the product of the pivots is
//!    accumulated as mantissa and exponent (no underflow), with a further factor 2. If
//!    `|Π û_kk| > 4R`, then `det(PSA)` has the sign of `Π û_kk`, and
//!    `sign det A = sign(P) Π sign(û_kk)`.
//!
//! The filter is used for `D <= 32` (beyond, growth bounds could overflow it); the exact path
//! works in any dimension.
//!
//! **Exact path** (allocates). Every finite `f64` is `m 2^e` with integer `m`, `|m| < 2^53`.
//! Scaling coordinate axis `j` by `2^-e_j` (`e_j` the smallest exponent in that column) makes every
//! coordinate an integer and multiplies the determinant by a positive power of two. The
//! differences `p_i - p_0` are then formed exactly in big integers, and the determinant is
//! computed exactly by Bareiss's fraction-free elimination (every division is exact), so its
//! sign is the true one. Nothing here rounds, hence the result is exact for every finite input.

use num_bigint::{BigInt, Sign as BigSign};

use super::predicates::Sign;

/// Unit roundoff of `f64` (2^-53).
const U: f64 = f64::EPSILON / 2.0;
/// Largest dimension for which the filter's growth and error bounds stay in range.
const FILTER_MAX_DIM: usize = 32;

/// Exact sign of `det[p1-p0, p2-p0, ..., pD-p0]` for the `D + 1` points `pts = [p0, ..., pD]`.
///
/// Agrees with [`orient2d`](super::orient2d) for `D = 2` (positive when counter-clockwise) and
/// with [`orient3d`](super::orient3d) for `D = 3`; swapping two points flips the sign. For `D = 0`
/// the (empty) determinant is 1: [`Sign::Positive`]. Any non-finite coordinate gives
/// [`Sign::Zero`] (no orientation is defined). Well-conditioned inputs are decided by a
/// floating-point filter without heap allocation; the rest by exact big-integer arithmetic (see
/// the module documentation).
///
/// # Panics
///
/// If `pts.len() != D + 1`. Never on finite coordinates, however large, small or degenerate.
pub fn orient_nd<const D: usize>(pts: &[[f64; D]]) -> Sign {
    assert_eq!(pts.len(), D + 1, "orient_nd::<{D}> needs {} points, got {}", D + 1, pts.len());
    if D == 0 {
        return Sign::Positive;
    }
    if !pts.iter().all(|p| p.iter().all(|x| x.is_finite())) {
        return Sign::Zero;
    }
    match filter(pts) {
        Some(s) => s,
        None => exact(pts),
    }
}

/// `2^k` for `-1074 <= k <= 1023` (exact: every such power of two is an `f64`).
fn pow2(k: i32) -> f64 {
    debug_assert!((-1074..=1023).contains(&k));
    if k >= -1022 {
        f64::from_bits(((k + 1023) as u64) << 52)
    } else {
        f64::from_bits(1u64 << (k + 1074))
    }
}

/// `floor(log2 x)` for finite `x > 0` (exact, from the bits; subnormals included).
fn exponent(x: f64) -> i32 {
    let bits = x.to_bits();
    let field = ((bits >> 52) & 0x7ff) as i32;
    if field != 0 {
        field - 1023
    } else {
        let frac = bits & ((1u64 << 52) - 1);
        (63 - frac.leading_zeros() as i32) - 1074
    }
}

/// `x 2^k` for `-1074 <= k <= 1074`: exact unless the result is subnormal (then correctly
/// rounded, error at most 2^-1075); upscaling beyond 2^1023 goes in two exact steps.
fn scale2(x: f64, k: i32) -> f64 {
    if k > 1023 {
        x * pow2(k / 2) * pow2(k - k / 2)
    } else {
        x * pow2(k)
    }
}

/// Euclidean norm of a finite vector, prescaled by a power of two so that squares of entries
/// far below the largest one are the only ones that can underflow (relative error `O(len u)`).
fn norm2(x: &[f64]) -> f64 {
    let big = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if big == 0.0 {
        return 0.0;
    }
    let e = exponent(big);
    let s: f64 = x
        .iter()
        .map(|v| {
            let w = scale2(*v, -e);
            w * w
        })
        .sum();
    scale2(s.sqrt(), e)
}

/// The filter: `Some(sign)` when the floating-point evaluation provably has the right sign.
fn filter<const D: usize>(pts: &[[f64; D]]) -> Option<Sign> {
    if D > FILTER_MAX_DIM {
        return None;
    }
    let p0 = &pts[0];
    let mut a = [[0.0f64; D]; D];
    let mut norm = [0.0f64; D];
    for i in 0..D {
        let mut big = 0.0f64;
        for j in 0..D {
            let v = pts[i + 1][j] - p0[j];
            if !v.is_finite() {
                return None;
            }
            a[i][j] = v;
            big = big.max(v.abs());
        }
        if big == 0.0 {
            // The computed difference is zero only when p_{i+1} == p0 exactly.
            return Some(Sign::Zero);
        }
        let k = -exponent(big);
        for v in a[i].iter_mut() {
            *v = scale2(*v, k);
        }
        norm[i] = norm2(&a[i]);
    }

    // Gaussian elimination with partial pivoting; `perm[i]` is the input row now at row i.
    let mut perm = [0usize; D];
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    let mut negative = false;
    for k in 0..D {
        let mut p = k;
        let mut best = a[k][k].abs();
        for i in k + 1..D {
            if a[i][k].abs() > best {
                best = a[i][k].abs();
                p = i;
            }
        }
        if !(best > 0.0) {
            return None;
        }
        if p != k {
            a.swap(p, k);
            perm.swap(p, k);
            negative = !negative;
        }
        let (top, rest) = a.split_at_mut(k + 1);
        let pivot_row = &top[k];
        for row in rest.iter_mut() {
            let l = row[k] / pivot_row[k];
            row[k] = l;
            for j in k + 1..D {
                row[j] -= l * pivot_row[j];
            }
        }
    }

    // Error bound R on |det(PSA) - det(L̂Û)| (module docs, steps 3-5).
    let d = D as f64;
    let gamma = 2.0 * d * U; // >= γ_D = Du/(1-Du) since Du <= 1/2
    let tau = pow2(-980);
    let mut unorm = [0.0f64; D]; // ‖û_k‖
    let mut prod_m = 1.0;
    let mut t = 0.0; // Π(1 + ε_i) - 1
    for i in 0..D {
        unorm[i] = norm2(&a[i][i..]);
        let mut lu = unorm[i]; // Σ_{k<=i} |l̂_ik| ‖û_k‖, l̂_ii = 1
        for k in 0..i {
            lu += a[i][k].abs() * unorm[k];
        }
        let h = gamma * lu + tau;
        let n = norm[perm[i]];
        let m = n + h;
        let e = h + 2.0 * U * n + tau;
        t += (e / m) * (1.0 + t);
        prod_m *= m;
    }
    let r = 4.0 * prod_m * t;
    if !(r.is_finite() && r > 0.0) {
        return None;
    }

    // |Π û_kk| as mantissa in [1, 2) times 2^exp, with the sign apart.
    let (mut pm, mut pe) = (1.0f64, 0i32);
    for k in 0..D {
        let x = a[k][k];
        if x < 0.0 {
            negative = !negative;
        }
        let e = exponent(x.abs());
        pm *= scale2(x.abs(), -e);
        pe += e;
        if pm >= 2.0 {
            pm *= 0.5;
            pe += 1;
        }
    }
    let re = exponent(r);
    let rm = scale2(r, -re);
    let decided = match pe.cmp(&re) {
        std::cmp::Ordering::Greater => true, // pm 2^(pe-re) >= 2 > rm
        std::cmp::Ordering::Less => false,
        std::cmp::Ordering::Equal => pm > rm,
    };
    if !decided {
        return None;
    }
    Some(if negative { Sign::Negative } else { Sign::Positive })
}

/// `x = m 2^e` exactly, with `m` odd (or zero, then `e = 0`).
fn decompose(x: f64) -> (i64, i32) {
    let bits = x.to_bits();
    let field = ((bits >> 52) & 0x7ff) as i32;
    let frac = (bits & ((1u64 << 52) - 1)) as i64;
    let (mut m, mut e) = if field == 0 { (frac, -1074) } else { (frac | (1i64 << 52), field - 1075) };
    if m == 0 {
        return (0, 0);
    }
    let tz = m.trailing_zeros();
    m >>= tz;
    e += tz as i32;
    if bits >> 63 == 1 {
        m = -m;
    }
    (m, e)
}

/// The exact sign, by big integers and Bareiss elimination (finite coordinates only).
fn exact<const D: usize>(pts: &[[f64; D]]) -> Sign {
    // Smallest exponent per coordinate axis: scaling axis j by 2^-emin_j makes it integral.
    let mut emin = [i32::MAX; D];
    for p in pts {
        for j in 0..D {
            let (m, e) = decompose(p[j]);
            if m != 0 {
                emin[j] = emin[j].min(e);
            }
        }
    }
    let int = |x: f64, j: usize| -> BigInt {
        let (m, e) = decompose(x);
        if m == 0 {
            BigInt::from(0)
        } else {
            BigInt::from(m) << ((e - emin[j]) as usize)
        }
    };
    let origin: Vec<BigInt> = (0..D).map(|j| int(pts[0][j], j)).collect();
    let mut mat: Vec<BigInt> = Vec::with_capacity(D * D);
    for p in &pts[1..] {
        for j in 0..D {
            mat.push(int(p[j], j) - &origin[j]);
        }
    }
    match bareiss_sign(&mut mat, D) {
        BigSign::Plus => Sign::Positive,
        BigSign::Minus => Sign::Negative,
        BigSign::NoSign => Sign::Zero,
    }
}

/// Sign of the determinant of the `n x n` row-major integer matrix `m` (destroyed), by Bareiss's
/// fraction-free elimination: after step k, entry (i, j) is a (k+1)-minor of the input, so every
/// division by the previous pivot is exact and the last pivot is the determinant.
fn bareiss_sign(m: &mut [BigInt], n: usize) -> BigSign {
    let mut negative = false;
    let mut prev = BigInt::from(1);
    for k in 0..n {
        if m[k * n + k].sign() == BigSign::NoSign {
            let Some(p) = (k + 1..n).find(|&i| m[i * n + k].sign() != BigSign::NoSign) else {
                return BigSign::NoSign;
            };
            for j in 0..n {
                m.swap(k * n + j, p * n + j);
            }
            negative = !negative;
        }
        for i in k + 1..n {
            for j in k + 1..n {
                let v = (&m[i * n + j] * &m[k * n + k] - &m[i * n + k] * &m[k * n + j]) / &prev;
                m[i * n + j] = v;
            }
        }
        prev = m[k * n + k].clone();
    }
    match (prev.sign(), negative) {
        (BigSign::NoSign, _) => BigSign::NoSign,
        (s, false) => s,
        (BigSign::Plus, true) => BigSign::Minus,
        (BigSign::Minus, true) => BigSign::Plus,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{orient2d, orient3d, SplitMix64};
    use proptest::prelude::*;
    use std::collections::HashMap;

    fn random_pts<const D: usize>(rng: &mut SplitMix64, lo: f64, hi: f64) -> Vec<[f64; D]> {
        (0..=D).map(|_| std::array::from_fn(|_| rng.uniform(lo, hi))).collect()
    }

    /// `x` moved by `k` units in the last place.
    fn ulps(x: f64, k: i64) -> f64 {
        let mut y = x;
        for _ in 0..k.unsigned_abs() {
            y = if k > 0 { y.next_up() } else { y.next_down() };
        }
        y
    }

    fn flipped(s: Sign) -> Sign {
        match s {
            Sign::Positive => Sign::Negative,
            Sign::Negative => Sign::Positive,
            Sign::Zero => Sign::Zero,
        }
    }

    /// Independent reference: every finite f64 times 2^1074 is an integer; the determinant of
    /// the integer differences by cofactor expansion along the first row.
    fn reference_sign<const D: usize>(pts: &[[f64; D]]) -> Sign {
        let int = |x: f64| {
            let (m, e) = decompose(x);
            if m == 0 {
                BigInt::from(0)
            } else {
                BigInt::from(m) << ((e + 1074) as usize)
            }
        };
        let rows: Vec<Vec<BigInt>> =
            (1..=D).map(|i| (0..D).map(|j| int(pts[i][j]) - int(pts[0][j])).collect()).collect();
        /// The minor on the last `popcount(cols)` rows and the columns in the bitmask `cols`,
        /// by cofactor expansion along its first row (memoised on the column set).
        fn minor(rows: &[Vec<BigInt>], cols: u32, memo: &mut HashMap<u32, BigInt>) -> BigInt {
            if cols == 0 {
                return BigInt::from(1);
            }
            if let Some(v) = memo.get(&cols) {
                return v.clone();
            }
            let row = &rows[rows.len() - cols.count_ones() as usize];
            let mut total = BigInt::from(0);
            let mut c = 0;
            for col in 0..rows.len() {
                if cols & (1 << col) == 0 {
                    continue;
                }
                if row[col].sign() != BigSign::NoSign {
                    let term = &row[col] * minor(rows, cols & !(1 << col), memo);
                    if c % 2 == 0 {
                        total += term;
                    } else {
                        total -= term;
                    }
                }
                c += 1;
            }
            memo.insert(cols, total.clone());
            total
        }
        match minor(&rows, (1u32 << D) - 1, &mut HashMap::new()).sign() {
            BigSign::Plus => Sign::Positive,
            BigSign::Minus => Sign::Negative,
            BigSign::NoSign => Sign::Zero,
        }
    }

    #[test]
    fn orient_nd_matches_orient2d_and_orient3d_on_random_points() {
        let mut rng = SplitMix64(11);
        for _ in 0..2000 {
            let p = random_pts::<2>(&mut rng, -10.0, 10.0);
            assert_eq!(orient_nd(&p), orient2d(p[0], p[1], p[2]));
            let q = random_pts::<3>(&mut rng, -10.0, 10.0);
            assert_eq!(orient_nd(&q), orient3d(q[0], q[1], q[2], q[3]));
        }
    }

    #[test]
    fn orient_nd_matches_orient2d_near_and_at_degeneracy() {
        let mut rng = SplitMix64(12);
        for _ in 0..3000 {
            let a = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let b = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let t = rng.uniform(-3.0, 3.0);
            let mut c = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            let k = rng.below(7) as i64 - 3;
            c[rng.below(2)] = ulps(c[rng.below(2)], k);
            assert_eq!(orient_nd(&[a, b, c]), orient2d(a, b, c), "{a:?} {b:?} {c:?}");
            // Exactly collinear: small dyadic coordinates, an exact integer multiple.
            let a = [rng.below(2048) as f64 / 1024.0, rng.below(2048) as f64 / 1024.0];
            let b = [rng.below(2048) as f64 / 1024.0, rng.below(2048) as f64 / 1024.0];
            let m = rng.below(9) as f64 - 4.0;
            let c = [a[0] + m * (b[0] - a[0]), a[1] + m * (b[1] - a[1])];
            assert_eq!(orient_nd(&[a, b, c]), Sign::Zero);
            assert_eq!(orient2d(a, b, c), Sign::Zero);
        }
    }

    #[test]
    fn orient_nd_matches_orient3d_near_and_at_degeneracy() {
        let mut rng = SplitMix64(13);
        for _ in 0..3000 {
            let p = random_pts::<3>(&mut rng, -1.0, 1.0);
            let (s, t) = (rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
            let mut d: [f64; 3] =
                std::array::from_fn(|k| p[0][k] + s * (p[1][k] - p[0][k]) + t * (p[2][k] - p[0][k]));
            let k = rng.below(7) as i64 - 3;
            let axis = rng.below(3);
            d[axis] = ulps(d[axis], k);
            let q = [p[0], p[1], p[2], d];
            assert_eq!(orient_nd(&q), orient3d(q[0], q[1], q[2], q[3]), "{q:?}");
            // Exactly coplanar: dyadic coordinates and integer coefficients.
            let g = |rng: &mut SplitMix64| -> [f64; 3] {
                std::array::from_fn(|_| (rng.below(4096) as f64 - 2048.0) / 512.0)
            };
            let (a, b, c) = (g(&mut rng), g(&mut rng), g(&mut rng));
            let (m1, m2) = (rng.below(7) as f64 - 3.0, rng.below(7) as f64 - 3.0);
            let d: [f64; 3] = std::array::from_fn(|k| a[k] + m1 * (b[k] - a[k]) + m2 * (c[k] - a[k]));
            assert_eq!(orient_nd(&[a, b, c, d]), Sign::Zero);
            assert_eq!(orient3d(a, b, c, d), Sign::Zero);
        }
    }

    /// D points with dyadic coordinates and an extra point that is an exact dyadic affine
    /// combination of them (weights summing to 1), shuffled into a random position.
    fn degenerate<const D: usize>(rng: &mut SplitMix64) -> Vec<[f64; D]> {
        degenerate_at(rng).0
    }

    /// [`degenerate`] and the position of the extra point.
    fn degenerate_at<const D: usize>(rng: &mut SplitMix64) -> (Vec<[f64; D]>, usize) {
        let mut pts: Vec<[f64; D]> = (0..D)
            .map(|_| std::array::from_fn(|_| 3.0 + (rng.below(1 << 20) as f64 - (1 << 19) as f64) / 1024.0))
            .collect();
        let mut w: Vec<f64> = (0..D - 1).map(|_| (rng.below(64) as f64 - 32.0) / 16.0).collect();
        w.push(1.0 - w.iter().sum::<f64>());
        let extra: [f64; D] = std::array::from_fn(|k| (0..D).map(|i| w[i] * pts[i][k]).sum());
        let at = rng.below(D + 1);
        pts.insert(at, extra);
        (pts, at)
    }

    fn check_degenerate<const D: usize>(seed: u64) {
        let mut rng = SplitMix64(seed);
        for _ in 0..300 {
            let (pts, at) = degenerate_at::<D>(&mut rng);
            assert_eq!(orient_nd(&pts), Sign::Zero, "{pts:?}");
            assert_eq!(reference_sign(&pts), Sign::Zero);
            // The extra point one ulp off the hyperplane of the others: nonzero, exactly as the
            // reference says.
            let mut moved = pts.clone();
            let k = rng.below(D);
            moved[at][k] = ulps(moved[at][k], if rng.below(2) == 0 { 1 } else { -1 });
            let s = orient_nd(&moved);
            assert_eq!(s, reference_sign(&moved), "{moved:?}");
            assert_ne!(s, Sign::Zero);
        }
    }

    #[test]
    fn exactly_degenerate_simplices_give_zero_in_dimensions_4_to_6() {
        check_degenerate::<4>(41);
        check_degenerate::<5>(51);
        check_degenerate::<6>(61);
    }

    #[test]
    fn degenerate_simplices_in_dimensions_2_3_7_8() {
        check_degenerate::<2>(21);
        check_degenerate::<3>(31);
        check_degenerate::<7>(71);
        check_degenerate::<8>(81);
    }

    fn check_swaps<const D: usize>(seed: u64) {
        let mut rng = SplitMix64(seed);
        for trial in 0..300 {
            let pts =
                if trial % 3 == 0 { degenerate::<D>(&mut rng) } else { random_pts::<D>(&mut rng, -5.0, 5.0) };
            let mut pts = pts;
            if trial % 3 == 1 {
                // Near-degenerate: an ulp away from an exact degeneracy.
                pts = degenerate::<D>(&mut rng);
                let (i, k) = (rng.below(D + 1), rng.below(D));
                pts[i][k] = ulps(pts[i][k], 1);
            }
            let s = orient_nd(&pts);
            let i = rng.below(D + 1);
            let j = (i + 1 + rng.below(D)) % (D + 1);
            let mut swapped = pts.clone();
            swapped.swap(i, j);
            assert_eq!(orient_nd(&swapped), flipped(s), "{pts:?} swap {i} {j}");
        }
    }

    #[test]
    fn swapping_two_points_flips_the_sign() {
        check_swaps::<2>(2);
        check_swaps::<3>(3);
        check_swaps::<4>(4);
        check_swaps::<5>(5);
        check_swaps::<6>(6);
        check_swaps::<7>(7);
        check_swaps::<8>(8);
    }

    fn check_filter<const D: usize>(seed: u64) {
        let mut rng = SplitMix64(seed);
        let mut decided = 0;
        for trial in 0..200 {
            // Random simplices at many scales and offsets.
            let scale = pow2(rng.below(200) as i32 - 100);
            let offset = if trial % 2 == 0 { 0.0 } else { rng.uniform(-100.0, 100.0) * scale };
            let pts: Vec<[f64; D]> = random_pts::<D>(&mut rng, -1.0, 1.0)
                .into_iter()
                .map(|p| p.map(|x| offset + x * scale))
                .collect();
            let e = exact(&pts);
            if let Some(f) = filter(&pts) {
                decided += 1;
                assert_eq!(f, e, "{pts:?}");
            }
            assert_eq!(orient_nd(&pts), e);
        }
        assert!(decided >= 190, "filter decided only {decided} of 200 random simplices");
        if D <= 6 {
            for _ in 0..50 {
                let pts = random_pts::<D>(&mut rng, -1.0, 1.0);
                assert_eq!(exact(&pts), reference_sign(&pts));
            }
        }
    }

    /// Degenerate simplices pushed off their hyperplane by relative amounts from 2^-52 to
    /// 2^-10: around the filter's threshold, where a wrong bound would show.
    fn check_filter_threshold<const D: usize>(seed: u64) -> (usize, usize) {
        let mut rng = SplitMix64(seed);
        let (mut decided, mut total) = (0, 0);
        for _ in 0..400 {
            let (mut pts, at) = degenerate_at::<D>(&mut rng);
            let k = rng.below(D);
            let rel = pow2(-(10 + rng.below(43) as i32));
            pts[at][k] += pts[at][k] * rel * if rng.below(2) == 0 { 1.0 } else { -1.0 };
            let e = exact(&pts);
            total += 1;
            if let Some(f) = filter(&pts) {
                decided += 1;
                assert_eq!(f, e, "{pts:?}");
            }
        }
        (decided, total)
    }

    #[test]
    fn filter_is_right_near_its_threshold() {
        let runs = [
            check_filter_threshold::<2>(202),
            check_filter_threshold::<3>(203),
            check_filter_threshold::<4>(204),
            check_filter_threshold::<5>(205),
            check_filter_threshold::<6>(206),
            check_filter_threshold::<7>(207),
            check_filter_threshold::<8>(208),
        ];
        for (decided, total) in runs {
            // Offsets from about 2^-46 (D = 2) or 2^-31 (D = 8) relative up are decided; the
            // rest go to the exact path.
            assert!(decided > total / 4 && decided < total, "{decided} of {total}");
        }
    }

    #[test]
    fn filter_decides_random_simplices_and_agrees_with_exact() {
        check_filter::<2>(102);
        check_filter::<3>(103);
        check_filter::<4>(104);
        check_filter::<5>(105);
        check_filter::<6>(106);
        check_filter::<7>(107);
        check_filter::<8>(108);
    }

    #[test]
    fn extreme_finite_inputs_do_not_panic_and_are_exact() {
        let max = f64::MAX;
        let tiny = f64::from_bits(1);
        // Differences overflow: exact path.
        assert_eq!(orient_nd(&[[-max, -max], [max, -max], [-max, max]]), Sign::Positive);
        assert_eq!(orient_nd(&[[-max, -max], [-max, max], [max, -max]]), Sign::Negative);
        assert_eq!(orient_nd(&[[-max, -max], [0.0, 0.0], [max, max]]), Sign::Zero);
        // Subnormal simplices.
        assert_eq!(orient_nd(&[[0.0, 0.0], [tiny, 0.0], [0.0, tiny]]), Sign::Positive);
        assert_eq!(
            orient_nd(&[[0.0, 0.0, 0.0], [tiny, 0.0, 0.0], [0.0, tiny, 0.0], [0.0, 0.0, -tiny]]),
            Sign::Negative
        );
        // Mixed extreme magnitudes in one simplex.
        let pts = [[max, tiny, 0.0], [tiny, -max, 1.0], [1e-300, 1e300, -max], [0.5, -tiny, max]];
        assert_eq!(orient_nd(&pts), reference_sign(&pts));
        // Repeated points.
        assert_eq!(
            orient_nd(&[[1.0; 4], [2.0, 0.0, 0.0, 1.0], [1.0; 4], [0.0, 3.0, 1.0, 0.0], [5.0; 4]]),
            Sign::Zero
        );
        let mut rng = SplitMix64(99);
        for _ in 0..200 {
            let pick = |rng: &mut SplitMix64| -> f64 {
                let choices = [max, -max, tiny, -tiny, 0.0, 1.0, -1.0, 1e-300, 1e300, f64::MIN_POSITIVE];
                choices[rng.below(choices.len())] * if rng.below(2) == 0 { 1.0 } else { 0.75 }
            };
            let pts: Vec<[f64; 4]> = (0..5).map(|_| std::array::from_fn(|_| pick(&mut rng))).collect();
            assert_eq!(orient_nd(&pts), reference_sign(&pts), "{pts:?}");
        }
    }

    #[test]
    fn non_finite_coordinates_give_zero_and_dimension_zero_is_positive() {
        assert_eq!(orient_nd(&[[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]]), Sign::Zero);
        assert_eq!(orient_nd(&[[0.0, 0.0], [f64::INFINITY, 0.0], [0.0, 1.0]]), Sign::Zero);
        assert_eq!(orient_nd::<0>(&[[]]), Sign::Positive);
        assert_eq!(orient_nd(&[[1.0], [2.0]]), Sign::Positive);
        assert_eq!(orient_nd(&[[1.0], [-2.0]]), Sign::Negative);
        assert_eq!(orient_nd(&[[1.0], [1.0]]), Sign::Zero);
    }

    #[test]
    fn power_of_two_scaling_keeps_the_sign() {
        let mut rng = SplitMix64(7);
        for _ in 0..300 {
            let pts = if rng.below(2) == 0 {
                degenerate::<5>(&mut rng)
            } else {
                random_pts::<5>(&mut rng, -1.0, 1.0)
            };
            let s = orient_nd(&pts);
            for k in [-1000, -600, -30, 30, 600, 1000] {
                let scaled: Vec<[f64; 5]> = pts.iter().map(|p| p.map(|x| scale2(x, k))).collect();
                assert_eq!(orient_nd(&scaled), s);
            }
        }
    }

    #[test]
    fn helpers_are_exact() {
        for x in [1.0, 1.5, 3.0, 0.1, 1e-310, f64::from_bits(1), f64::MAX, f64::MIN_POSITIVE] {
            let e = exponent(x);
            let m = scale2(x, -e);
            assert!((1.0..2.0).contains(&m), "{x:e}: {m}");
            let (mi, me) = decompose(x);
            assert_eq!(mi % 2, 1);
            assert_eq!(scale2(mi as f64, me), x);
            assert_eq!(decompose(-x), (-mi, me));
        }
        assert_eq!(decompose(0.0), (0, 0));
        assert_eq!(decompose(-0.0), (0, 0));
    }

    /// A tiny exact rational, i128 numerator over positive denominator, always reduced.
    #[derive(Clone, Copy, Debug, PartialEq)]
    struct Q(i128, i128);

    impl Q {
        fn new(n: i128, d: i128) -> Q {
            fn gcd(a: i128, b: i128) -> i128 {
                if b == 0 {
                    a.abs()
                } else {
                    gcd(b, a % b)
                }
            }
            let g = gcd(n, d).max(1) * d.signum();
            Q(n / g, d / g)
        }
        fn sub(self, o: Q) -> Q {
            Q::new(self.0 * o.1 - o.0 * self.1, self.1 * o.1)
        }
        fn mul(self, o: Q) -> Q {
            Q::new(self.0 * o.0, self.1 * o.1)
        }
        fn div(self, o: Q) -> Q {
            Q::new(self.0 * o.1, self.1 * o.0)
        }
    }

    /// Sign of the determinant by Gaussian elimination over the rationals.
    fn rational_sign(mut m: Vec<Vec<Q>>) -> Sign {
        let n = m.len();
        let mut negative = false;
        for k in 0..n {
            let Some(p) = (k..n).find(|&i| m[i][k].0 != 0) else {
                return Sign::Zero;
            };
            if p != k {
                m.swap(p, k);
                negative = !negative;
            }
            if m[k][k].0 < 0 {
                negative = !negative;
            }
            for i in k + 1..n {
                let f = m[i][k].div(m[k][k]);
                for j in k..n {
                    m[i][j] = m[i][j].sub(f.mul(m[k][j]));
                }
            }
        }
        if negative {
            Sign::Negative
        } else {
            Sign::Positive
        }
    }

    fn check_rational<const D: usize>(
        vals: &[i64],
        shift: u32,
        offset: i64,
        combo: &[i64],
        degenerate: bool,
    ) {
        let den = 1i128 << shift;
        let mut num: Vec<[i128; D]> = (0..=D)
            .map(|i| std::array::from_fn(|k| (offset as i128) * den + vals[i * D + k] as i128))
            .collect();
        if degenerate {
            // Last point = p0 + Σ c_i (p_i - p0), small integer c_i: exactly on the hyperplane.
            num[D] = std::array::from_fn(|k| {
                num[0][k] + (1..D).map(|i| combo[i] as i128 * (num[i][k] - num[0][k])).sum::<i128>()
            });
        }
        let pts: Vec<[f64; D]> = num.iter().map(|p| p.map(|x| x as f64 / den as f64)).collect();
        // Every coordinate is exactly representable (at most 40 significant bits).
        for (p, q) in pts.iter().zip(&num) {
            for k in 0..D {
                assert_eq!((p[k] * den as f64) as i128, q[k]);
            }
        }
        let rows: Vec<Vec<Q>> = (1..=D)
            .map(|i| (0..D).map(|k| Q::new(num[i][k], den).sub(Q::new(num[0][k], den))).collect())
            .collect();
        let expected = rational_sign(rows);
        if degenerate {
            assert_eq!(expected, Sign::Zero);
        }
        assert_eq!(orient_nd(&pts), expected, "{pts:?}");
    }

    proptest! {
        #[test]
        fn orient_nd_agrees_with_rational_elimination(
            dim in 2usize..=6,
            vals in proptest::collection::vec(-12i64..=12, 49),
            shift in 0u32..=20,
            offset in -1000i64..=1000,
            combo in proptest::collection::vec(-3i64..=3, 7),
            degenerate in any::<bool>(),
        ) {
            match dim {
                2 => check_rational::<2>(&vals, shift, offset, &combo, degenerate),
                3 => check_rational::<3>(&vals, shift, offset, &combo, degenerate),
                4 => check_rational::<4>(&vals, shift, offset, &combo, degenerate),
                5 => check_rational::<5>(&vals, shift, offset, &combo, degenerate),
                _ => check_rational::<6>(&vals, shift, offset, &combo, degenerate),
            }
        }
    }
}
