//! The production LP-type driver against independent oracles: closed forms (regular hexagon),
//! brute-force minimum enclosing balls, and a bisection + vertex-enumeration LP oracle for
//! linear-fractional programs; every certificate is checked by `verify`.

mod qcp_common;

use qcp_common::*;
use qcsmooth_core::qcp::*;

fn opts() -> SolveOptions {
    SolveOptions::default()
}

fn assert_certified<const D: usize, F: Family<D>>(f: &[F], h: &[Halfspace<D>], s: &Solution<D>) {
    assert_eq!(s.status, Status::Optimal, "not optimal: {s:?}");
    if let Err(e) = verify(f, h, s, CERTIFICATE_TOL) {
        panic!("{e}: {s:?}");
    }
}

fn hexagon() -> Vec<[f64; 2]> {
    (0..6)
        .map(|k| {
            let a = k as f64 * std::f64::consts::PI / 3.0;
            [a.cos(), a.sin()]
        })
        .collect()
}

#[test]
fn hexagon_min_angle_optimum_is_the_centre_with_cot_60() {
    let (f, h) = min_angle_star(&hexagon());
    let cot60 = 1.0 / 3f64.sqrt();
    for x0 in [[0.0, 0.0], [0.2, 0.1], [-0.3, 0.4], [0.6, -0.1], [0.05, -0.7]] {
        let s = solve(&f, &h, x0, &opts());
        assert_certified(&f, &h, &s);
        assert!((s.t - cot60).abs() < 1e-12, "t = {} from {x0:?}", s.t);
        assert!(s.x[0].abs() < 1e-9 && s.x[1].abs() < 1e-9, "x = {:?} from {x0:?}", s.x);
    }
}

#[test]
fn hexagon_from_the_centre_needs_no_move() {
    let (f, h) = min_angle_star(&hexagon());
    let s = solve(&f, &h, [0.0, 0.0], &opts());
    assert_certified(&f, &h, &s);
    assert!(s.x[0].abs() < 1e-12 && s.x[1].abs() < 1e-12, "x = {:?}", s.x);
}

fn meb_case<const D: usize>(seed: u64, n: usize) {
    let mut rng = Rng(seed);
    let pts: Vec<[f64; D]> = (0..n).map(|_| rng.point::<D>(1.0)).collect();
    let fams: Vec<Ball<D>> = pts.iter().map(|&c| Ball { c, w: 1.0 }).collect();
    let hs = boxed::<D>(4.0);
    let x0 = rng.point::<D>(0.5);
    let s = solve(&fams, &hs, x0, &opts());
    assert_certified(&fams, &hs, &s);
    let (r2, c) = meb_brute(&pts);
    assert!((s.t - r2).abs() <= 1e-11 * (1.0 + r2), "seed {seed}: t {} vs brute force {r2}", s.t);
    let d = dist2(&s.x, &c).sqrt();
    assert!(d < 1e-6, "seed {seed}: centre {:?} vs {c:?}", s.x);
    assert!(s.basis.len() <= D + 1);
}

#[test]
fn minimum_enclosing_ball_matches_brute_force_2d() {
    for seed in 0..40 {
        meb_case::<2>(seed, 3 + (seed as usize % 9));
    }
}

#[test]
fn minimum_enclosing_ball_matches_brute_force_3d() {
    for seed in 100..130 {
        meb_case::<3>(seed, 4 + (seed as usize % 8));
    }
}

#[test]
fn q_form_with_and_without_hessians_agrees_with_exact_hessians() {
    for seed in 200..220 {
        let mut rng = Rng(seed);
        let pts: Vec<[f64; 2]> = (0..7).map(|_| rng.point::<2>(1.0)).collect();
        let exact: Vec<Ball<2>> = pts.iter().map(|&c| Ball { c, w: rng.uni(0.5, 2.0) }).collect();
        let fd: Vec<QForm<Ball<2>>> = exact.iter().map(|&f| QForm { f, hess: false }).collect();
        let hs = boxed::<2>(4.0);
        let a = solve(&exact, &hs, [0.1, 0.0], &opts());
        let b = solve(&fd, &hs, [0.1, 0.0], &opts());
        assert_certified(&exact, &hs, &a);
        assert_certified(&fd, &hs, &b);
        assert!((a.t - b.t).abs() < 1e-10 * (1.0 + a.t), "seed {seed}: {} vs {}", a.t, b.t);
    }
}

/// Random linear-fractional families positive on the box |x_i| <= 1 (plus a few random cuts).
fn linfrac_case<const D: usize>(seed: u64, n: usize) -> (Vec<LinFrac<D>>, Vec<Halfspace<D>>) {
    let mut rng = Rng(seed);
    let mut fams = Vec::new();
    for _ in 0..n {
        fams.push(LinFrac {
            p: rng.point::<D>(1.0),
            p0: rng.uni(-1.0, 1.0),
            s: rng.point::<D>(0.3),
            s0: rng.uni(1.0, 2.0),
        });
    }
    let mut hs = boxed::<D>(1.0);
    for _ in 0..2 {
        let a = rng.point::<D>(1.0);
        hs.push(Halfspace { a, b: rng.uni(0.3, 1.0) });
    }
    (fams, hs)
}

fn linfrac_check<const D: usize>(seed: u64, n: usize) {
    let (fams, hs) = linfrac_case::<D>(seed, n);
    let x0 = [0.0; D];
    let s = solve(&fams, &hs, x0, &opts());
    assert_certified(&fams, &hs, &s);
    let t0 = level(&fams, &x0);
    let oracle = linfrac_oracle(&fams, &hs, -10.0, t0);
    assert!(
        (s.t - oracle).abs() <= 1e-9 * (1.0 + oracle.abs()),
        "seed {seed}: t {} vs LP oracle {oracle}",
        s.t
    );
}

#[test]
fn linear_fractional_programs_match_the_lp_oracle_2d() {
    for seed in 300..340 {
        linfrac_check::<2>(seed, 3 + (seed as usize % 6));
    }
}

#[test]
fn linear_fractional_programs_match_the_lp_oracle_3d() {
    for seed in 400..425 {
        linfrac_check::<3>(seed, 4 + (seed as usize % 5));
    }
}

#[test]
fn verify_rejects_tampered_certificates() {
    let (f, h) = min_angle_star(&[[1.0, 0.1], [0.2, 0.9], [-0.8, 0.5], [-0.6, -0.7], [0.5, -0.8]]);
    let s = solve(&f, &h, [0.1, -0.05], &opts());
    assert_certified(&f, &h, &s);
    let mut bad = s.clone();
    bad.t += 1e-6;
    assert!(verify(&f, &h, &bad, CERTIFICATE_TOL).is_err(), "wrong t accepted");
    let mut bad = s.clone();
    bad.x[0] += 1e-4;
    assert!(verify(&f, &h, &bad, CERTIFICATE_TOL).is_err(), "moved x accepted");
    let mut bad = s.clone();
    bad.lambda[0] += 0.1;
    assert!(verify(&f, &h, &bad, CERTIFICATE_TOL).is_err(), "lambda not summing to 1 accepted");
    let mut bad = s.clone();
    let n = bad.lambda.len();
    bad.lambda = vec![0.0; n];
    bad.lambda[0] = 1.0;
    assert!(verify(&f, &h, &bad, CERTIFICATE_TOL).is_err(), "non-stationary lambda accepted");
    let mut bad = s.clone();
    let inactive = (0..f.len()).find(|&i| f[i].value(&s.x) < s.t - 1e-3).unwrap();
    bad.basis[0] = inactive;
    assert!(verify(&f, &h, &bad, CERTIFICATE_TOL).is_err(), "inactive basis member accepted");
    // a point outside the kernel
    let mut bad = s.clone();
    bad.x = [2.0, 0.0];
    assert!(verify(&f, &h, &bad, CERTIFICATE_TOL).is_err(), "infeasible x accepted");
}

#[test]
fn deterministic() {
    let (f, h) = min_angle_star(&[[1.0, 0.1], [0.2, 0.9], [-0.8, 0.5], [-0.6, -0.7], [0.5, -0.8]]);
    let a = solve(&f, &h, [0.1, -0.05], &opts());
    let b = solve(&f, &h, [0.1, -0.05], &opts());
    assert_eq!(a, b);
    assert_eq!(a.t.to_bits(), b.t.to_bits());
    assert_eq!(a.x[0].to_bits(), b.x[0].to_bits());
}

#[test]
fn invalid_input_gives_approximate_at_x0() {
    let (f, h) = min_angle_star(&hexagon());
    // x0 outside the kernel
    let s = solve(&f, &h, [3.0, 0.0], &opts());
    assert_eq!(s.status, Status::Approximate);
    assert_eq!(s.x, [3.0, 0.0]);
    // no families
    let none: Vec<Angle> = Vec::new();
    let s = solve(&none, &h, [0.0, 0.0], &opts());
    assert_eq!(s.x, [0.0, 0.0]);
    assert!(verify(&none, &h, &s, CERTIFICATE_TOL).is_err());
}
