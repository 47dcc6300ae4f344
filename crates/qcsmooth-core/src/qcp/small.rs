//! Small dense LU factorisation with partial pivoting, in place on the caller's row-major
//! storage (stride `n`), with solves for the matrix and its transpose: the (d+1) x (d+1) vertex
//! systems and the (2d+2) x (2d+2) KKT systems of the basis computation.

/// Largest order.
pub(crate) const MAXM: usize = 2 * super::MAX_DIM + 2;

/// Row permutation of an in-place LU factorisation.
pub(crate) type Piv = [usize; MAXM];

/// Factorises the row-major n x n matrix `a` in place (P A = L U, unit L below the diagonal);
/// `false` when a pivot is below `1e-300` or not finite.
#[inline]
pub(crate) fn factor(a: &mut [f64], n: usize, piv: &mut Piv) -> bool {
    debug_assert!(n <= MAXM && a.len() >= n * n);
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > 1e-300 && best.is_finite()) {
            return false;
        }
        piv[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let inv = 1.0 / a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] * inv;
            a[i * n + k] = f;
            if f != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= f * a[k * n + j];
                }
            }
        }
    }
    true
}

/// Solves A x = b in place with the factors of [`factor`].
#[inline]
pub(crate) fn solve(a: &[f64], n: usize, piv: &Piv, b: &mut [f64]) -> bool {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 0..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
    b[..n].iter().all(|v| v.is_finite())
}

/// Solves A^T x = b in place with the factors of [`factor`].
#[inline]
pub(crate) fn solve_transposed(a: &[f64], n: usize, piv: &Piv, b: &mut [f64]) -> bool {
    // A^T = U^T L^T P: solve U^T y = b, L^T z = y, x = P^T z
    for i in 0..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[j * n + i] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[j * n + i] * b[j];
        }
        b[i] = s;
    }
    for k in (0..n).rev() {
        b.swap(k, piv[k]);
    }
    b[..n].iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_matrix_and_transpose() {
        let m = [0.0, 2.0, 1.0, 1.0, -1.0, 3.0, 4.0, 0.5, -2.0];
        let mut a = m;
        let mut piv = [0; MAXM];
        assert!(factor(&mut a, 3, &mut piv));
        let x = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        let mut bt = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                b[i] += m[i * 3 + j] * x[j];
                bt[i] += m[j * 3 + i] * x[j];
            }
        }
        assert!(solve(&a, 3, &piv, &mut b));
        assert!(solve_transposed(&a, 3, &piv, &mut bt));
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14 && (bt[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn lu_rejects_singular() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        let mut piv = [0; MAXM];
        assert!(!factor(&mut a, 2, &mut piv));
    }
}
