//! Small dense LU factorisation with partial pivoting on fixed-size storage (row-major, stride
//! `n`), with solves for the matrix and its transpose: the (d+1) x (d+1) vertex systems and
//! the (2d+2) x (2d+2) KKT systems of the basis computation.

/// Largest order.
pub(crate) const MAXM: usize = 2 * super::MAX_DIM + 2;

/// An LU factorisation P A = L U of an n x n matrix.
pub(crate) struct Lu {
    a: [f64; MAXM * MAXM],
    piv: [usize; MAXM],
    n: usize,
}

impl Lu {
    /// Factorises the row-major n x n matrix `m` (stride n); `None` when a pivot is below
    /// `1e-300` or not finite.
    #[inline]
    pub(crate) fn new(m: &[f64], n: usize) -> Option<Lu> {
        debug_assert!(n <= MAXM && m.len() >= n * n);
        let mut lu = Lu {
            a: [0.0; MAXM * MAXM],
            piv: [0; MAXM],
            n,
        };
        lu.a[..n * n].copy_from_slice(&m[..n * n]);
        let a = &mut lu.a;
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
                return None;
            }
            lu.piv[k] = p;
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
        Some(lu)
    }

    /// Solves A x = b in place.
    #[inline]
    pub(crate) fn solve(&self, b: &mut [f64]) -> bool {
        let (a, n) = (&self.a, self.n);
        for k in 0..n {
            b.swap(k, self.piv[k]);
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

    /// Solves A^T x = b in place.
    #[inline]
    pub(crate) fn solve_transposed(&self, b: &mut [f64]) -> bool {
        let (a, n) = (&self.a, self.n);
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
            b.swap(k, self.piv[k]);
        }
        b[..n].iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu_solves_matrix_and_transpose() {
        let m = [0.0, 2.0, 1.0, 1.0, -1.0, 3.0, 4.0, 0.5, -2.0];
        let lu = Lu::new(&m, 3).unwrap();
        let x = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        let mut bt = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                b[i] += m[i * 3 + j] * x[j];
                bt[i] += m[j * 3 + i] * x[j];
            }
        }
        assert!(lu.solve(&mut b));
        assert!(lu.solve_transposed(&mut bt));
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14 && (bt[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn lu_rejects_singular() {
        assert!(Lu::new(&[1.0, 2.0, 2.0, 4.0], 2).is_none());
    }
}
