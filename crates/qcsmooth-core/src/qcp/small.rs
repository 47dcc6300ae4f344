//! Small dense LU factorisation with partial pivoting, in place on the caller's row-major
//! storage (stride `n`), with solves for the matrix and its transpose: the (d+1) x (d+1) vertex
//! systems and the (2d+2) x (2d+2) KKT systems of the basis computation.

/// Largest order.
pub(crate) const MAXM: usize = 2 * super::MAX_DIM + 2;

/// Row permutation of an in-place LU factorisation.
pub(crate) type Piv = [usize; MAXM];

/// Calls `$f::<N>` for the order `$n` (0 to [`MAXM`]; `false` past it), so that each order
/// gets its own copy with constant loop bounds and strides: the same operations in the same
/// order, bit for bit, in about 15% fewer instructions per general-criterion placement (the
/// KKT solves of [`super::basis`]).
macro_rules! by_order {
    ($f:ident, $n:expr, $($arg:expr),*) => {
        match $n {
            0 => $f::<0>($($arg),*),
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            9 => $f::<9>($($arg),*),
            10 => $f::<10>($($arg),*),
            11 => $f::<11>($($arg),*),
            12 => $f::<12>($($arg),*),
            13 => $f::<13>($($arg),*),
            14 => $f::<14>($($arg),*),
            _ => false,
        }
    };
}
const _: () = assert!(MAXM == 14, "by_order covers the orders up to MAXM");

/// Factorises the row-major n x n matrix `a` in place (P A = L U, unit L below the diagonal);
/// `false` when a pivot is below `1e-300` or not finite.
#[inline]
pub(crate) fn factor(a: &mut [f64], n: usize, piv: &mut Piv) -> bool {
    debug_assert!(n <= MAXM && a.len() >= n * n);
    by_order!(factor_n, n, a, piv)
}

/// [`factor`] of order N.
#[inline]
fn factor_n<const N: usize>(a: &mut [f64], piv: &mut Piv) -> bool {
    let n = N;
    let a = &mut a[..N * N];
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
    by_order!(solve_n, n, a, piv, b)
}

/// [`solve`] of order N.
#[inline]
fn solve_n<const N: usize>(a: &[f64], piv: &Piv, b: &mut [f64]) -> bool {
    let n = N;
    let (a, b) = (&a[..N * N], &mut b[..N]);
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
    by_order!(solve_transposed_n, n, a, piv, b)
}

/// [`solve_transposed`] of order N.
#[inline]
fn solve_transposed_n<const N: usize>(a: &[f64], piv: &Piv, b: &mut [f64]) -> bool {
    let n = N;
    let (a, b) = (&a[..N * N], &mut b[..N]);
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

    /// The factorisation with the order as a runtime loop bound (the form before the copies
    /// per order): the oracle of [`orders_match_the_runtime_loops_bit_for_bit`].
    fn factor_dyn(a: &mut [f64], n: usize, piv: &mut Piv) -> bool {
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

    fn solve_dyn(a: &[f64], n: usize, piv: &Piv, b: &mut [f64]) {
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
    }

    fn solve_transposed_dyn(a: &[f64], n: usize, piv: &Piv, b: &mut [f64]) {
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
    }

    #[test]
    fn orders_match_the_runtime_loops_bit_for_bit() {
        let mut rng = crate::geom::SplitMix64(9);
        for n in 0..=MAXM {
            for round in 0..50 {
                // Random matrices, some with a zero column entry to exercise the pivoting.
                let mut m = [0.0; MAXM * MAXM];
                for v in &mut m[..n * n] {
                    *v = if round % 5 == 0 && rng.below(4) == 0 { 0.0 } else { rng.uniform(-2.0, 2.0) };
                }
                let (mut a, mut a_dyn) = (m, m);
                let (mut piv, mut piv_dyn) = ([0; MAXM], [0; MAXM]);
                let ok = factor(&mut a[..n * n], n, &mut piv);
                assert_eq!(ok, factor_dyn(&mut a_dyn[..n * n], n, &mut piv_dyn), "order {n}");
                assert_eq!(a.map(f64::to_bits), a_dyn.map(f64::to_bits), "order {n}");
                if !ok {
                    continue;
                }
                assert_eq!(piv[..n], piv_dyn[..n]);
                let mut b = [0.0; MAXM];
                for v in &mut b[..n] {
                    *v = rng.uniform(-1.0, 1.0);
                }
                for transposed in [false, true] {
                    let (mut x, mut x_dyn) = (b, b);
                    if transposed {
                        solve_transposed(&a[..n * n], n, &piv, &mut x[..n]);
                        solve_transposed_dyn(&a_dyn[..n * n], n, &piv_dyn, &mut x_dyn[..n]);
                    } else {
                        solve(&a[..n * n], n, &piv, &mut x[..n]);
                        solve_dyn(&a_dyn[..n * n], n, &piv_dyn, &mut x_dyn[..n]);
                    }
                    assert_eq!(x.map(f64::to_bits), x_dyn.map(f64::to_bits), "order {n}");
                }
            }
        }
    }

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
