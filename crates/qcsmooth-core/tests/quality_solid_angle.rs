//! Solid angles of simplicial cones in dimensions 3 to 6 (`quality::solid_angle`): checked
//! against identities that do not use the method (the 2^d cones of ± the same vectors
//! partition space; the 3D closed form), against Monte Carlo, against a fixed rule of high order, and the gradient against finite differences.

use qcsmooth_core::geom::rng::SplitMix64;
use qcsmooth_core::quality::simplex::solid_angle_3;
use qcsmooth_core::quality::solid_angle::{
    apex_fraction_grad, cone_fraction, orthant_probability, orthant_probability_order, regular_fraction,
    simplex_vertex_fraction, MAX_N,
};

fn gauss(rng: &mut SplitMix64) -> f64 {
    // Box–Muller.
    let u = rng.next_f64().max(1e-300);
    let v = rng.next_f64();
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

/// Random vectors whose cone is reasonably open: unit vectors near the corners of a regular
/// simplex's vertex cone, perturbed.
fn random_cone<const D: usize>(rng: &mut SplitMix64, spread: f64) -> [[f64; D]; D] {
    let mut e = [[0.0; D]; D];
    for (i, ei) in e.iter_mut().enumerate() {
        for (k, c) in ei.iter_mut().enumerate() {
            *c = if i == k { 1.0 } else { 0.0 } + spread * gauss(rng);
        }
    }
    e
}

fn partition_sum<const D: usize>(e: &[[f64; D]; D]) -> f64 {
    let mut sum = 0.0;
    for mask in 0..(1u32 << D) {
        let mut s = *e;
        for (i, si) in s.iter_mut().enumerate() {
            if mask >> i & 1 == 1 {
                for c in si.iter_mut() {
                    *c = -*c;
                }
            }
        }
        sum += cone_fraction(&s).unwrap();
    }
    sum
}

fn check_partition<const D: usize>(seed: u64, cones: usize, tol: f64) {
    let mut rng = SplitMix64(seed);
    for _ in 0..cones {
        let e = random_cone::<D>(&mut rng, 0.6);
        let s = partition_sum(&e);
        assert!((s - 1.0).abs() < tol, "d = {D}: the 2^d cones sum to {s}");
    }
}

#[test]
fn cones_of_signed_vectors_partition_space() {
    check_partition::<3>(1, 20, 1e-14);
    check_partition::<4>(2, 20, 1e-12);
    check_partition::<5>(3, 10, 1e-12);
    // 6D cones cost milliseconds each (nested integrals): one set of 64.
    check_partition::<6>(4, 1, 1e-11);
}

#[test]
fn three_dimensional_cones_match_the_closed_form() {
    let mut rng = SplitMix64(5);
    for _ in 0..50 {
        let p: [[f64; 3]; 4] = std::array::from_fn(|_| std::array::from_fn(|_| rng.uniform(-1.0, 1.0)));
        let vol = qcsmooth_core::quality::simplex::signed_volume(&p);
        if vol.abs() < 1e-3 {
            continue;
        }
        for i in 0..4 {
            let got = simplex_vertex_fraction(&p, i);
            let want = solid_angle_3(&p, i) / (4.0 * std::f64::consts::PI);
            assert!((got - want).abs() < 1e-14, "vertex {i}: {got} vs {want}");
        }
    }
}

#[test]
fn orthants_and_regular_simplices() {
    // Independent coordinates: 2^-d.
    let mut r = [[0.0; MAX_N]; MAX_N];
    for (i, ri) in r.iter_mut().enumerate() {
        ri[i] = 1.0;
    }
    for d in 0..=MAX_N {
        assert!((orthant_probability(d, &r) - 0.5f64.powi(d as i32)).abs() < 1e-16);
    }
    // Equicorrelated 1/2: P_d = 1/(d+1) (the probability that one of d+1 exchangeable
    // Gaussians is the largest, a classical identity).
    for (i, ri) in r.iter_mut().enumerate() {
        for (j, c) in ri.iter_mut().enumerate() {
            *c = if i == j { 1.0 } else { 0.5 };
        }
    }
    for d in 1..=MAX_N {
        let got = orthant_probability(d, &r);
        assert!((got - 1.0 / (d as f64 + 1.0)).abs() < 1e-13, "d = {d}: {got}");
    }
    // The regular simplex: a vertex's cone and the (d+1) cones of its centroid's star tile
    // nothing simple, but the value is decreasing in d and the 3D one is arccos(23/27)/4π.
    for d in 4..=MAX_N {
        assert!(regular_fraction(d) < regular_fraction(d - 1));
    }
}

#[test]
fn adaptive_quadrature_reaches_its_tolerance() {
    let mut rng = SplitMix64(6);
    for d in 4..=MAX_N {
        for _ in 0..5 {
            let mut r = [[0.0; MAX_N]; MAX_N];
            // Correlations of a random open cone.
            let e: [[f64; MAX_N]; MAX_N] = random_cone::<MAX_N>(&mut rng, 0.5);
            let mut n = [[0.0; MAX_N]; MAX_N];
            for i in 0..d {
                for k in 0..d {
                    n[i][k] = e[i][k];
                }
            }
            for i in 0..d {
                for j in 0..d {
                    let dot: f64 = (0..d).map(|k| n[i][k] * n[j][k]).sum();
                    let ni: f64 = (0..d).map(|k| n[i][k] * n[i][k]).sum::<f64>().sqrt();
                    let nj: f64 = (0..d).map(|k| n[j][k] * n[j][k]).sum::<f64>().sqrt();
                    r[i][j] = dot / (ni * nj);
                }
            }
            let p = orthant_probability(d, &r);
            // A fixed rule of order 120 (converged to rounding on these cones) as reference.
            let fine = orthant_probability_order(d, &r, 120);
            assert!(
                (p - fine).abs() < 1e-10 * fine,
                "d = {d}: {p} vs {fine}, relative error {}",
                (p - fine).abs() / fine
            );
        }
    }
}

fn monte_carlo<const D: usize>(seed: u64) {
    let mut rng = SplitMix64(seed);
    let e = random_cone::<D>(&mut rng, 0.4);
    let p = cone_fraction(&e).unwrap();
    // Z in the cone iff V^-1 Z >= 0: solve by the cone's own vectors (Cramer-free: least
    // squares via the normal equations would reuse the method; test the sign pattern with a
    // direct Gaussian elimination instead).
    let samples = 400_000;
    let mut hits = 0usize;
    for _ in 0..samples {
        let z: [f64; D] = std::array::from_fn(|_| gauss(&mut rng));
        // Solve V lam = z, V's columns e_i.
        let mut a = [[0.0; D]; D];
        let mut b = z;
        for i in 0..D {
            for j in 0..D {
                a[i][j] = e[j][i];
            }
        }
        for c in 0..D {
            let piv = (c..D).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs())).unwrap();
            a.swap(c, piv);
            b.swap(c, piv);
            for r in c + 1..D {
                let f = a[r][c] / a[c][c];
                for k in c..D {
                    a[r][k] -= f * a[c][k];
                }
                b[r] -= f * b[c];
            }
        }
        let mut lam = [0.0; D];
        for r in (0..D).rev() {
            let s: f64 = (r + 1..D).map(|k| a[r][k] * lam[k]).sum();
            lam[r] = (b[r] - s) / a[r][r];
        }
        if lam.iter().all(|&l| l >= 0.0) {
            hits += 1;
        }
    }
    let est = hits as f64 / samples as f64;
    let sd = (p * (1.0 - p) / samples as f64).sqrt();
    assert!((est - p).abs() < 5.0 * sd, "d = {D}: Monte Carlo {est} vs {p} (sd {sd})");
}

#[test]
fn agrees_with_monte_carlo() {
    monte_carlo::<4>(7);
    monte_carlo::<5>(8);
    monte_carlo::<6>(9);
}

fn check_gradient<const D: usize>(seed: u64) {
    let mut rng = SplitMix64(seed);
    for _ in 0..5 {
        let f = random_cone::<D>(&mut rng, 0.3);
        let x: [f64; D] = std::array::from_fn(|_| 0.1 * gauss(&mut rng));
        let (p, g) = apex_fraction_grad(&f, &x).unwrap();
        let mut e = [[0.0; D]; D];
        for i in 0..D {
            for k in 0..D {
                e[i][k] = f[i][k] - x[k];
            }
        }
        assert!((p - cone_fraction(&e).unwrap()).abs() < 1e-15);
        let h = 1e-6;
        for k in 0..D {
            let mut xp = x;
            let mut xm = x;
            xp[k] += h;
            xm[k] -= h;
            let fd =
                (apex_fraction_grad(&f, &xp).unwrap().0 - apex_fraction_grad(&f, &xm).unwrap().0) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-7 * (1.0 + g[k].abs()), "d = {D}, k = {k}: fd {fd} vs {}", g[k]);
        }
    }
}

#[test]
fn apex_gradient_matches_finite_differences() {
    check_gradient::<3>(10);
    check_gradient::<4>(11);
    check_gradient::<5>(12);
    check_gradient::<6>(13);
}
