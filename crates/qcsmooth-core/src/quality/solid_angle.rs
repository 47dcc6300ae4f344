//! Solid angles of simplicial cones in any dimension d ≤ 6, and their gradient in the apex.
//!
//! The solid angle of the cone spanned by d independent vectors e_1..e_d, as a fraction of
//! the whole sphere S^(d−1), is the probability that a standard Gaussian vector Z falls in the
//! cone. Z = Σ λ_i e_i lies in the cone exactly when λ = V⁻¹ Z ≥ 0 (V the matrix of columns
//! e_i), and λ is Gaussian with covariance (VᵀV)⁻¹ = N Nᵀ, the rows n_i of N = V⁻¹ being the
//! inward normals of the cone's facets (n_i · e_j = δ_ij). So the fraction is the orthant
//! probability P_d(R) of a centred Gaussian with correlations ρ_ij = n_i·n_j / (|n_i| |n_j|)
//! (the negated cosines of the cone's dihedral angles).
//!
//! # Method
//!
//! P_0 = 1, P_1 = 1/2, P_2 = 1/4 + asin(ρ)/(2π) and P_3 = 1/8 + Σ asin(ρ_ij)/(4π) are closed
//! forms (the last one is the 3D solid angle). Beyond, Plackett's identity
//! ∂P_d/∂ρ_ij = φ_2(0, 0; ρ_ij) P_(d−2)(R | i, j), with φ_2(0, 0; ρ) = 1/(2π √(1 − ρ²)) and
//! R | i, j the correlations of the other coordinates given λ_i = λ_j = 0, integrated along the
//! path R(s) = I + s (R − I) from the independent case (P_d(I) = 2^−d), gives after the change
//! of variable s ρ_ij = sin θ
//!
//!   P_d(R) = 2^−d + (1/2π) Σ_{i<j} ∫_0^{asin ρ_ij} P_(d−2)(R(sin θ / ρ_ij) | i, j) dθ,
//!
//! one-dimensional integrals of bounded, smooth integrands (nested once more for d = 6),
//! computed by adaptive Gauss–Kronrod (7, 15) quadrature ([`integrate`]) to an absolute
//! tolerance set from a first estimate (an 8-point Gauss–Legendre pass) so that the result is
//! accurate to [`RELATIVE_TOLERANCE`]; nested integrals run 100 times tighter. The gradient
//! uses the identity itself at s = 1 (no quadrature of derivatives): ∂P/∂x =
//! Σ_{i<j} φ_2(0, 0; ρ_ij) P_(d−2)(R | i, j) ∂ρ_ij/∂x, closed-form for d ≤ 5.
//!
//! Accuracy (tests: the 2^d cones of ± the same vectors partition space, so their fractions
//! sum to 1; the 3D closed form; a fixed Gauss–Legendre rule of order 120; Monte Carlo):
//! 1e-10 relative or better for fractions above 1e-6 of the sphere (below, 1e-17 absolute);
//! the result is a difference of terms of size 2^−d, so rounding limits the relative accuracy
//! of very thin cones to about 1e-16 / fraction.
//!
//! The level functions of placement ([`apex_fraction_grad`]) use a fixed Gauss–Legendre rule
//! of order [`SMOOTH_NODES`] instead ([`orthant_smooth`]): adaptive decisions would make the
//! value jump by its tolerance from one point to the next, which the optimiser's Newton steps
//! on finite-difference Hessians cannot converge through; the mesh-level measure that accepts
//! or refuses a move is the adaptive one.
//!
//! Cost: tens of integrand evaluations per pair of facets, so some 10 µs per cone for d = 4
//! and 5; for d = 6 the nested integrals cost milliseconds (a measure for reports, too slow
//! for placement).

use std::f64::consts::PI;
use std::sync::OnceLock;

/// Largest cone dimension.
pub const MAX_N: usize = 6;

type Mat = [[f64; MAX_N]; MAX_N];

/// Gauss–Legendre nodes and weights on [0, 1] of order `n` (Newton on the Legendre
/// polynomial from the Chebyshev guesses; symmetric by construction).
pub fn gauss_legendre01(n: usize) -> Vec<(f64, f64)> {
    let mut out = vec![(0.0, 0.0); n];
    for k in 0..n.div_ceil(2) {
        let mut x = (PI * (k as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // P_n(x) and P_n'(x) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for m in 2..=n {
                let p2 = ((2 * m - 1) as f64 * x * p1 - (m - 1) as f64 * p0) / m as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 {
                1.0
            } else if n == 1 {
                x
            } else {
                p1
            };
            let pm = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (x * pn - pm) / (x * x - 1.0);
            let dx = pn / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        // Map [−1, 1] to [0, 1].
        out[k] = ((1.0 - x) / 2.0, w / 2.0);
        out[n - 1 - k] = ((1.0 + x) / 2.0, w / 2.0);
    }
    out
}

#[inline]
fn asin(r: f64) -> f64 {
    r.clamp(-1.0, 1.0).asin()
}

/// The correlations of the coordinates other than i and j of a Gaussian with correlations
/// s·r (off the diagonal), given coordinates i and j equal to 0, into `out` (size n − 2).
fn conditional(n: usize, r: &Mat, s: f64, i: usize, j: usize, out: &mut Mat) {
    let mut idx = [0usize; MAX_N];
    let mut m = 0;
    for k in 0..n {
        if k != i && k != j {
            idx[m] = k;
            m += 1;
        }
    }
    let c = s * r[i][j];
    let inv = 1.0 / (1.0 - c * c);
    let mut diag = [0.0; MAX_N];
    let mut ai = [0.0; MAX_N];
    let mut aj = [0.0; MAX_N];
    for a in 0..m {
        let k = idx[a];
        ai[a] = s * r[k][i];
        aj[a] = s * r[k][j];
        let v = 1.0 - inv * (ai[a] * ai[a] - 2.0 * c * ai[a] * aj[a] + aj[a] * aj[a]);
        diag[a] = 1.0 / v.max(f64::MIN_POSITIVE).sqrt();
    }
    for a in 0..m {
        out[a][a] = 1.0;
        for b in a + 1..m {
            let (k, l) = (idx[a], idx[b]);
            let cov =
                s * r[k][l] - inv * (ai[a] * ai[b] - c * ai[a] * aj[b] - c * aj[a] * ai[b] + aj[a] * aj[b]);
            let v = (cov * diag[a] * diag[b]).clamp(-1.0, 1.0);
            out[a][b] = v;
            out[b][a] = v;
        }
    }
}

/// The orthant probability P(X ≥ 0) of a centred Gaussian vector of dimension `n` ≤ 6 with
/// correlation matrix `r` (only its off-diagonal entries are read; see the module docs).
pub fn orthant_probability(n: usize, r: &Mat) -> f64 {
    if n < 4 {
        return orthant_with(n, r, &[], 0.0);
    }
    // A first estimate by a short fixed rule sets the adaptive rule's tolerance relative to
    // the result ([`RELATIVE_TOLERANCE`], shared among the integrals).
    static SHORT: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    let est = orthant_with(n, r, SHORT.get_or_init(|| gauss_legendre01(8)), 0.0);
    let pairs = (n * (n - 1) / 2) as f64;
    let tol = RELATIVE_TOLERANCE * est.max(FLOOR) * 2.0 * PI / pairs;
    orthant_with(n, r, &[], tol)
}

/// Order of the fixed rule of [`orthant_smooth`].
pub const SMOOTH_NODES: usize = 32;

/// The orthant probability by a fixed Gauss–Legendre rule of order [`SMOOTH_NODES`] per
/// integral: a smooth function of the correlations (no adaptive decisions), which is what the
/// optimiser needs of a level function; as accurate as [`orthant_probability`] on open cones,
/// less on very thin ones (module docs).
pub fn orthant_smooth(n: usize, r: &Mat) -> f64 {
    static RULE: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    orthant_with(n, r, RULE.get_or_init(|| gauss_legendre01(SMOOTH_NODES)), 0.0)
}

/// [`orthant_probability`] with a fixed Gauss–Legendre rule of order `nodes` instead of the
/// adaptive one (for checking the quadrature).
pub fn orthant_probability_order(n: usize, r: &Mat, nodes: usize) -> f64 {
    orthant_with(n, r, &gauss_legendre01(nodes), 0.0)
}

/// Gauss–Kronrod 15-point abscissae on [−1, 1] (non-negative half, descending), with the
/// Kronrod weights and the weights of the embedded 7-point Gauss rule (at the odd entries).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
const WG: [f64; 4] =
    [0.129_484_966_168_869_7, 0.279_705_391_489_276_7, 0.381_830_050_505_118_9, 0.417_959_183_673_469_4];

/// Target relative accuracy of [`orthant_probability`] (see the module docs).
pub const RELATIVE_TOLERANCE: f64 = 1e-11;
/// Fractions below this get the absolute accuracy RELATIVE_TOLERANCE × FLOOR.
const FLOOR: f64 = 1e-6;
/// Deepest bisection of an integral.
const MAX_DEPTH: u32 = 16;

/// ∫_a^b f by adaptive Gauss–Kronrod (7, 15): an interval whose error estimate exceeds its
/// share of `tol` is halved. The estimate is QUADPACK's: the two rules' difference, scaled by
/// the integrand's variation on the interval (|K − G| itself overstates the 15-point rule's
/// error by orders of magnitude on smooth integrands).
pub fn integrate(f: &mut dyn FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    fn rec(f: &mut dyn FnMut(f64) -> f64, a: f64, b: f64, tol: f64, depth: u32) -> f64 {
        let c = 0.5 * (a + b);
        let h = 0.5 * (b - a);
        let mut fv = [0.0; 15];
        fv[7] = f(c);
        for i in 0..7 {
            fv[i] = f(c - h * XGK[i]);
            fv[14 - i] = f(c + h * XGK[i]);
        }
        let mut k = WGK[7] * fv[7];
        let mut g = WG[3] * fv[7];
        for i in 0..7 {
            let s = fv[i] + fv[14 - i];
            k += WGK[i] * s;
            if i % 2 == 1 {
                g += WG[i / 2] * s;
            }
        }
        let mean = 0.5 * k;
        let mut asc = WGK[7] * (fv[7] - mean).abs();
        for i in 0..7 {
            asc += WGK[i] * ((fv[i] - mean).abs() + (fv[14 - i] - mean).abs());
        }
        let (k, g, asc) = (k * h, g * h, asc * h.abs());
        let diff = (k - g).abs();
        let err = if asc > 0.0 && diff > 0.0 { asc * (200.0 * diff / asc).powf(1.5).min(1.0) } else { diff };
        // The estimate cannot go below the rounding of the sum: stop there too.
        if err <= tol.max(50.0 * f64::EPSILON * asc) || depth >= MAX_DEPTH {
            k
        } else {
            rec(f, a, c, 0.5 * tol, depth + 1) + rec(f, c, b, 0.5 * tol, depth + 1)
        }
    }
    rec(f, a, b, tol, 0)
}

/// The recursion of the module docs, each integral by the fixed `rule` or, when it is empty,
/// adaptively to the absolute tolerance `tol`.
fn orthant_with(n: usize, r: &Mat, rule: &[(f64, f64)], tol: f64) -> f64 {
    match n {
        0 => 1.0,
        1 => 0.5,
        2 => 0.25 + asin(r[0][1]) / (2.0 * PI),
        3 => 0.125 + (asin(r[0][1]) + asin(r[0][2]) + asin(r[1][2])) / (4.0 * PI),
        _ => {
            let mut cond = [[0.0; MAX_N]; MAX_N];
            let mut sum = 0.0;
            for i in 0..n {
                for j in i + 1..n {
                    let rho = r[i][j];
                    if rho == 0.0 {
                        continue;
                    }
                    let a = asin(rho);
                    let mut integrand = |theta: f64| {
                        let s = (theta.sin() / rho).clamp(0.0, 1.0);
                        conditional(n, r, s, i, j, &mut cond);
                        // Nested integrals (d = 6) run 100 times tighter, so that their
                        // rounding does not look like roughness to the outer one.
                        orthant_with(n - 2, &cond, rule, 0.01 * tol)
                    };
                    sum += if rule.is_empty() {
                        integrate(&mut integrand, 0.0, a, tol)
                    } else {
                        a * rule.iter().map(|&(u, w)| w * integrand(a * u)).sum::<f64>()
                    };
                }
            }
            0.5f64.powi(n as i32) + sum / (2.0 * PI)
        }
    }
}

/// The inverse of the D×D matrix whose columns are `e` (Gauss–Jordan with partial pivoting),
/// returned by rows; `None` when singular.
fn inverse_of_columns<const D: usize>(e: &[[f64; D]; D]) -> Option<[[f64; D]; D]> {
    let mut a = [[0.0; D]; D];
    let mut inv = [[0.0; D]; D];
    for i in 0..D {
        for j in 0..D {
            a[i][j] = e[j][i];
        }
        inv[i][i] = 1.0;
    }
    for col in 0..D {
        let piv = (col..D).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if !(a[piv][col].abs() > 0.0) {
            return None;
        }
        a.swap(col, piv);
        inv.swap(col, piv);
        let d = 1.0 / a[col][col];
        for j in 0..D {
            a[col][j] *= d;
            inv[col][j] *= d;
        }
        for row in 0..D {
            if row != col {
                let f = a[row][col];
                if f != 0.0 {
                    for j in 0..D {
                        a[row][j] -= f * a[col][j];
                        inv[row][j] -= f * inv[col][j];
                    }
                }
            }
        }
    }
    inv.iter().all(|r| r.iter().all(|v| v.is_finite())).then_some(inv)
}

/// The normals N = V⁻¹ (rows), their Gram matrix Σ = N Nᵀ and the correlations.
type ConeParts<const D: usize> = ([[f64; D]; D], [[f64; D]; D], Mat);

/// [`ConeParts`] of the cone spanned by `e`.
fn cone_parts<const D: usize>(e: &[[f64; D]; D]) -> Option<ConeParts<D>> {
    let nrm = inverse_of_columns(e)?;
    let mut g = [[0.0; D]; D];
    for i in 0..D {
        for j in i..D {
            let s: f64 = (0..D).map(|k| nrm[i][k] * nrm[j][k]).sum();
            g[i][j] = s;
            g[j][i] = s;
        }
    }
    let mut r = [[0.0; MAX_N]; MAX_N];
    for i in 0..D {
        r[i][i] = 1.0;
        for j in i + 1..D {
            let v = (g[i][j] / (g[i][i] * g[j][j]).sqrt()).clamp(-1.0, 1.0);
            r[i][j] = v;
            r[j][i] = v;
        }
    }
    Some((nrm, g, r))
}

/// The solid angle of the cone spanned by the D ≤ 6 vectors `e`, as a fraction of the whole
/// sphere (1/8 for an orthant of R³); `None` when they are dependent.
pub fn cone_fraction<const D: usize>(e: &[[f64; D]; D]) -> Option<f64> {
    assert!(D <= MAX_N, "solid angles are computed up to dimension {MAX_N}");
    let (_, _, r) = cone_parts(e)?;
    Some(orthant_probability(D, &r))
}

/// The fraction of the sphere of the solid angle at the apex x of the cone spanned by
/// f_i − x, and its gradient in x (the fixed points `f` stay); `None` when the vectors are
/// dependent.
pub fn apex_fraction_grad<const D: usize>(f: &[[f64; D]; D], x: &[f64; D]) -> Option<(f64, [f64; D])> {
    assert!(D <= MAX_N, "solid angles are computed up to dimension {MAX_N}");
    let mut e = [[0.0; D]; D];
    for i in 0..D {
        for k in 0..D {
            e[i][k] = f[i][k] - x[k];
        }
    }
    let (nrm, g, r) = cone_parts(&e)?;
    let p = orthant_smooth(D, &r);
    // ∂N/∂x_k = N e_k (1ᵀ N), so ∂Σ_ij/∂x_k = N_ik w_j + w_i N_jk with w = Σ 1.
    let mut w = [0.0; D];
    for i in 0..D {
        w[i] = g[i].iter().sum();
    }
    let mut grad = [0.0; D];
    let mut cond = [[0.0; MAX_N]; MAX_N];
    for i in 0..D {
        for j in i + 1..D {
            let rho = r[i][j];
            conditional(D, &r, 1.0, i, j, &mut cond);
            let dp = orthant_probability(D - 2, &cond)
                / (2.0 * PI * (1.0 - rho * rho).max(f64::MIN_POSITIVE).sqrt());
            let sij = (g[i][i] * g[j][j]).sqrt();
            for k in 0..D {
                let d_ij = nrm[i][k] * w[j] + w[i] * nrm[j][k];
                let d_ii = 2.0 * nrm[i][k] * w[i];
                let d_jj = 2.0 * nrm[j][k] * w[j];
                let drho = d_ij / sij - 0.5 * rho * (d_ii / g[i][i] + d_jj / g[j][j]);
                grad[k] += dp * drho;
            }
        }
    }
    Some((p, grad))
}

/// The fraction of the sphere of the solid angle at vertex `i` of the simplex `p` (D + 1
/// points in R^D, D ≤ 6); 0 when degenerate.
pub fn simplex_vertex_fraction<const D: usize>(p: &[[f64; D]], i: usize) -> f64 {
    let mut e = [[0.0; D]; D];
    let mut m = 0;
    for (j, q) in p.iter().enumerate().take(D + 1) {
        if j != i {
            for k in 0..D {
                e[m][k] = q[k] - p[i][k];
            }
            m += 1;
        }
    }
    cone_fraction(&e).unwrap_or(0.0)
}

/// The measure of the unit sphere S^(d−1) of R^d (4π for d = 3): fractions times this are the
/// solid angles in (hyper)steradians.
pub fn sphere_measure(d: usize) -> f64 {
    // |S^(d−1)| = 2 π^(d/2) / Γ(d/2), by |S^(d+1)| = 2π/d |S^(d−1)|.
    let (mut m, mut k) = if d % 2 == 0 { (2.0 * PI, 2) } else { (2.0, 1) };
    while k < d {
        m *= 2.0 * PI / k as f64;
        k += 2;
    }
    m
}

/// The fraction of the sphere of the solid angle at a vertex of the regular d-simplex
/// (computed once per dimension by the method above: its normals' correlations are all −1/d).
pub fn regular_fraction(d: usize) -> f64 {
    static CACHE: OnceLock<[f64; MAX_N + 1]> = OnceLock::new();
    CACHE.get_or_init(|| {
        let mut out = [0.0; MAX_N + 1];
        for (n, o) in out.iter_mut().enumerate() {
            let mut r = [[0.0; MAX_N]; MAX_N];
            for i in 0..n {
                for j in 0..n {
                    r[i][j] = if i == j { 1.0 } else { -1.0 / n as f64 };
                }
            }
            *o = orthant_probability(n, &r);
        }
        out
    })[d]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [1, 2, 5, 20] {
            let r = gauss_legendre01(n);
            let sw: f64 = r.iter().map(|p| p.1).sum();
            assert!((sw - 1.0).abs() < 1e-14);
            for deg in 0..2 * n {
                let got: f64 = r.iter().map(|&(x, w)| w * x.powi(deg as i32)).sum();
                assert!((got - 1.0 / (deg as f64 + 1.0)).abs() < 1e-13, "n {n} deg {deg}");
            }
        }
    }

    #[test]
    fn sphere_measures() {
        assert!((sphere_measure(2) - 2.0 * PI).abs() < 1e-14);
        assert!((sphere_measure(3) - 4.0 * PI).abs() < 1e-14);
        assert!((sphere_measure(4) - 2.0 * PI * PI).abs() < 1e-13);
        assert!((sphere_measure(5) - 8.0 * PI * PI / 3.0).abs() < 1e-13);
        assert!((sphere_measure(6) - PI.powi(3)).abs() < 1e-12);
    }

    #[test]
    fn regular_tetrahedron_matches_closed_form() {
        // arccos(23/27) steradians.
        let want = (23.0f64 / 27.0).acos() / (4.0 * PI);
        assert!((regular_fraction(3) - want).abs() < 1e-15);
    }
}
