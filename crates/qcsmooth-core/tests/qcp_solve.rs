//! The production LP-type driver against independent oracles: closed forms (regular hexagon),
//! brute-force minimum enclosing balls, and a bisection + vertex-enumeration LP oracle for
//! linear-fractional programs; every certificate is checked by `verify`.
#![allow(clippy::needless_range_loop)]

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

fn lin2(p: [f64; 2], p0: f64) -> LinFrac<2> {
    LinFrac { p, p0, s: [0.0, 0.0], s0: 1.0 }
}

#[test]
fn parallel_halfplanes_tie_breaks_to_the_point_closest_to_x0() {
    // max(x, -x) is 0 along the whole line x = 0: the optimum closest to x0 is its projection
    let f = vec![lin2([1.0, 0.0], 0.0), lin2([-1.0, 0.0], 0.0)];
    let h = boxed::<2>(1.0);
    for x0 in [[0.3, 0.4], [-0.6, -0.2], [0.05, 0.9]] {
        for s in [solve(&f, &h, x0, &opts()), solve_reference(&f, &h, x0, &opts())] {
            assert_certified(&f, &h, &s);
            assert!(s.t.abs() < 1e-12, "t = {}", s.t);
            assert!(s.x[0].abs() < 1e-9 && (s.x[1] - x0[1]).abs() < 1e-9, "x = {:?} from {x0:?}", s.x);
        }
    }
}

#[test]
fn parallel_planes_tie_breaks_to_the_projection_3d() {
    let l = |p: [f64; 3]| LinFrac { p, p0: 0.0, s: [0.0; 3], s0: 1.0 };
    let f = vec![l([0.0, 0.0, 1.0]), l([0.0, 0.0, -1.0])];
    let h = boxed::<3>(1.0);
    let x0 = [0.2, -0.5, 0.3];
    let s = solve(&f, &h, x0, &opts());
    assert_certified(&f, &h, &s);
    assert!(s.t.abs() < 1e-12);
    assert!((s.x[0] - 0.2).abs() < 1e-9 && (s.x[1] + 0.5).abs() < 1e-9 && s.x[2].abs() < 1e-9, "{:?}", s.x);
}

#[test]
fn angles_pivoting_about_a_sharp_vertex_tie_on_the_bisector() {
    // The two angles at v = 0 between the rays to (1, 0) and (0, 1) sum to 90 degrees: the
    // best is 45 degrees each, anywhere on the bisector; the tie-break picks the point of the
    // bisector closest to x0 (notes, section D: the prototype's failure case).
    let v = [0.0, 0.0];
    let f = vec![
        Angle::Fixed(FixedCot { a: v, b: [1.0, 0.0], ccw: true }),
        Angle::Fixed(FixedCot { a: v, b: [0.0, 1.0], ccw: false }),
    ];
    let h = vec![
        Halfspace { a: [0.0, -1.0], b: 0.0 },
        Halfspace { a: [-1.0, 0.0], b: 0.0 },
        Halfspace { a: [1.0, 1.0], b: 2.0 },
    ];
    for x0 in [[0.7, 0.2], [0.1, 0.5], [0.9, 0.95]] {
        for s in [solve(&f, &h, x0, &opts()), solve_reference(&f, &h, x0, &opts())] {
            assert_certified(&f, &h, &s);
            assert!((s.t - 1.0).abs() < 1e-12, "t = {}", s.t);
            let m = 0.5 * (x0[0] + x0[1]);
            assert!(
                (s.x[0] - m).abs() < 1e-9 && (s.x[1] - m).abs() < 1e-9,
                "x = {:?}, expected ({m}, {m})",
                s.x
            );
        }
    }
}

/// max_i |x - c_i|^2 restricted to the line p + s u (convex in s), by ternary search.
fn meb_on_line(c: &[[f64; 2]], p: [f64; 2], u: [f64; 2], lo: f64, hi: f64) -> f64 {
    let f = |s: f64| {
        c.iter()
            .map(|q| (p[0] + s * u[0] - q[0]).powi(2) + (p[1] + s * u[1] - q[1]).powi(2))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (mut a, mut b) = (lo, hi);
    for _ in 0..300 {
        let m1 = a + (b - a) / 3.0;
        let m2 = b - (b - a) / 3.0;
        if f(m1) < f(m2) {
            b = m2;
        } else {
            a = m1;
        }
    }
    f(0.5 * (a + b))
}

#[test]
fn kernel_halfspace_active_at_the_optimum_matches_a_line_search_oracle() {
    for seed in 500..530 {
        let mut rng = Rng(seed);
        let pts: Vec<[f64; 2]> = (0..6).map(|_| rng.point::<2>(1.0)).collect();
        let f: Vec<Ball<2>> = pts.iter().map(|&c| Ball { c, w: 1.0 }).collect();
        let (_, c) = meb_brute(&pts);
        // a cut with unit normal n whose boundary passes 0.3 short of the free centre
        let ang = rng.uni(0.0, std::f64::consts::TAU);
        let n = [ang.cos(), ang.sin()];
        let b = n[0] * c[0] + n[1] * c[1] - 0.3;
        let mut h = boxed::<2>(3.0);
        h.push(Halfspace { a: n, b });
        let x0 = [c[0] - 0.6 * n[0], c[1] - 0.6 * n[1]];
        let s = solve(&f, &h, x0, &opts());
        assert_certified(&f, &h, &s);
        assert!(s.active_halfspaces.contains(&4), "seed {seed}: the cut is not active: {s:?}");
        let p = [b * n[0], b * n[1]];
        let oracle = meb_on_line(&pts, p, [-n[1], n[0]], -6.0, 6.0);
        assert!((s.t - oracle).abs() <= 1e-10 * (1.0 + oracle), "seed {seed}: {} vs {oracle}", s.t);
    }
}

#[test]
fn nearly_degenerate_kernel_a_thin_slab() {
    // the kernel is the slab |y| <= 1e-5 of the box; the optimum (minimum enclosing ball
    // centre restricted to it) lies in the slab, practically on the line y = 0
    for seed in 600..620 {
        let mut rng = Rng(seed);
        let pts: Vec<[f64; 2]> = (0..5).map(|_| rng.point::<2>(1.0)).collect();
        let f: Vec<Ball<2>> = pts.iter().map(|&c| Ball { c, w: 1.0 }).collect();
        let w = 1e-5;
        let h = vec![
            Halfspace { a: [1.0, 0.0], b: 2.0 },
            Halfspace { a: [-1.0, 0.0], b: 2.0 },
            Halfspace { a: [0.0, 1.0], b: w },
            Halfspace { a: [0.0, -1.0], b: w },
        ];
        let s = solve(&f, &h, [0.0, 0.0], &opts());
        assert_certified(&f, &h, &s);
        assert!(s.x[1].abs() <= w * (1.0 + 1e-9));
        // on the line y = 0 the optimum is within |grad| * w of the slab's
        let on_line = meb_on_line(&pts, [0.0, 0.0], [1.0, 0.0], -2.0, 2.0);
        assert!(s.t <= on_line + 1e-12 && s.t >= on_line - 10.0 * w, "seed {seed}: {} vs {on_line}", s.t);
        let d = solve_descent(&f, &h, [0.0, 0.0], &DescentOptions::default());
        assert!((d.t - s.t).abs() <= qcsmooth_core::qcp::descent::DESCENT_AGREEMENT * (1.0 + s.t));
    }
}

#[test]
fn user_floor_that_binds_is_lowered() {
    // a floor above the optimum (a wrong bound) costs time, not correctness
    let (f, h) = min_angle_star(&hexagon());
    let o = SolveOptions { t_floor: 0.9, ..SolveOptions::default() };
    let s = solve(&f, &h, [0.2, 0.1], &o);
    assert_certified(&f, &h, &s);
    assert!((s.t - 1.0 / 3f64.sqrt()).abs() < 1e-12);
    // and a correct floor gives the same answer
    let o = SolveOptions { t_floor: 0.0, ..SolveOptions::default() };
    let s2 = solve(&f, &h, [0.2, 0.1], &o);
    assert_certified(&f, &h, &s2);
    assert!((s2.t - s.t).abs() < 1e-12);
}

#[test]
fn workspace_reuse_gives_identical_results() {
    let mut ws = Workspace::new();
    let mut out = Solution::empty([0.0; 2]);
    for seed in 700..720 {
        let mut rng = Rng(seed);
        let pts: Vec<[f64; 2]> = (0..8).map(|_| rng.point::<2>(1.0)).collect();
        let f: Vec<Ball<2>> = pts.iter().map(|&c| Ball { c, w: 1.0 }).collect();
        let h = boxed::<2>(3.0);
        solve_into(&mut ws, &f, &h, [0.1, 0.1], &opts(), &mut out);
        let fresh = solve(&f, &h, [0.1, 0.1], &opts());
        assert_eq!(out, fresh);
    }
}
