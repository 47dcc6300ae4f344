//! Property tests (proptest, fixed seeds) of the three drivers on random synthetic programs in
//! d = 2 and d = 3: min-angle stars (cotangent families, kernel halfspaces), minimum enclosing
//! balls, linear-fractional programs, and mixtures with finite-difference Hessians and kernel
//! cuts that are active at the optimum.
//!
//! Properties: `certificate_verifies` (the production driver ends Optimal and `verify` accepts
//! its certificate), `drivers_agree` (reference driver to 1e-9, descent to DESCENT_AGREEMENT,
//! sequential linear programming to SLP_AGREEMENT, never better than the certified optimum), `optimum_beats_sampling` (no dense random sample
//! of the feasible region is better than t*), `deterministic` (bit-identical repeats).
#![allow(clippy::needless_range_loop)]

mod qcp_common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use qcp_common::*;
use qcsmooth_core::qcp::descent::DESCENT_AGREEMENT;
use qcsmooth_core::qcp::slp::SLP_AGREEMENT;
use qcsmooth_core::qcp::*;

fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// A program: families, halfspaces, start, and the box |x_i| <= r that contains the kernel
/// (for sampling).
struct Prog<const D: usize, F> {
    f: Vec<F>,
    h: Vec<Halfspace<D>>,
    x0: [f64; D],
    r: f64,
}

fn star(seed: u64) -> Prog<2, Angle> {
    let mut rng = Rng(seed);
    loop {
        let m = 4 + (rng.next_u64() % 7) as usize;
        let link: Vec<[f64; 2]> = (0..m)
            .map(|k| {
                let a = (k as f64 + rng.uni(-0.3, 0.3)) * std::f64::consts::TAU / m as f64;
                let r = rng.uni(0.6, 1.4);
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let (f, h) = min_angle_star(&link);
        let x0 = [rng.uni(-0.3, 0.3), rng.uni(-0.3, 0.3)];
        if inside(&h, &x0) {
            return Prog { f, h, x0, r: 1.5 };
        }
    }
}

fn meb<const D: usize>(seed: u64) -> Prog<D, Ball<D>> {
    let mut rng = Rng(seed);
    let n = 3 + (rng.next_u64() % 10) as usize;
    let f = (0..n).map(|_| Ball { c: rng.point::<D>(1.0), w: 1.0 }).collect();
    Prog { f, h: boxed::<D>(2.0), x0: rng.point::<D>(0.5), r: 2.0 }
}

fn linfrac<const D: usize>(seed: u64) -> Prog<D, LinFrac<D>> {
    let mut rng = Rng(seed);
    let n = 2 + (rng.next_u64() % 8) as usize;
    let f = (0..n)
        .map(|_| LinFrac {
            p: rng.point::<D>(1.0),
            p0: rng.uni(-1.0, 1.0),
            s: rng.point::<D>(0.3),
            s0: rng.uni(1.0, 2.0),
        })
        .collect();
    let mut h = boxed::<D>(1.0);
    h.push(Halfspace { a: rng.point::<D>(1.0), b: rng.uni(0.2, 0.8) });
    Prog { f, h, x0: [0.0; D], r: 1.0 }
}

/// Weighted balls (exact and finite-difference Hessians) and linear-fractional families, with
/// a kernel cut through the region of the unconstrained optimum.
fn mix<const D: usize>(seed: u64) -> Prog<D, Mix<D>> {
    let mut rng = Rng(seed);
    let mut f = Vec::new();
    for k in 0..(3 + rng.next_u64() % 5) {
        let b = Ball { c: rng.point::<D>(1.0), w: rng.uni(0.5, 2.0) };
        f.push(if k % 2 == 0 { Mix::Ball(b) } else { Mix::QBall(QForm { f: b, hess: false }) });
    }
    for k in 0..(1 + rng.next_u64() % 3) {
        let l = LinFrac {
            p: rng.point::<D>(0.5),
            p0: rng.uni(0.0, 1.0),
            s: rng.point::<D>(0.3),
            s0: rng.uni(1.0, 2.0),
        };
        f.push(if k % 2 == 0 { Mix::Lf(l) } else { Mix::QLf(QForm { f: l, hess: true }) });
    }
    let mut h = boxed::<D>(1.5);
    // a unit normal; the cut passes near the origin (the centroid of the centres) and the
    // start lies on its feasible side
    let mut a = rng.point::<D>(1.0);
    let na = a.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-3);
    for v in a.iter_mut() {
        *v /= na;
    }
    let mut x0 = [0.0; D];
    for r in 0..D {
        x0[r] = -0.3 * a[r];
    }
    h.push(Halfspace { a, b: rng.uni(-0.05, 0.1) });
    Prog { f, h, x0, r: 1.5 }
}

fn check_certificate<const D: usize, F: Family<D>>(p: &Prog<D, F>) -> Result<(), TestCaseError> {
    let s = solve(&p.f, &p.h, p.x0, &SolveOptions::default());
    prop_assert_eq!(s.status, Status::Optimal, "{:?}", s);
    prop_assert!(
        verify(&p.f, &p.h, &s, CERTIFICATE_TOL).is_ok(),
        "{:?}",
        verify(&p.f, &p.h, &s, CERTIFICATE_TOL)
    );
    prop_assert!(s.basis.len() + s.active_halfspaces.len() <= D + 1 || s.basis.len() <= D + 1);
    Ok(())
}

fn check_agree<const D: usize, F: Family<D>>(p: &Prog<D, F>, seed: u64) -> Result<(), TestCaseError> {
    let s = solve(&p.f, &p.h, p.x0, &SolveOptions::default());
    let r = solve_reference(&p.f, &p.h, p.x0, &SolveOptions { seed, ..SolveOptions::default() });
    let d = solve_descent(&p.f, &p.h, p.x0, &DescentOptions::default());
    prop_assert_eq!(r.status, Status::Optimal);
    prop_assert!(verify(&p.f, &p.h, &r, CERTIFICATE_TOL).is_ok());
    let sc = 1.0 + s.t.abs();
    prop_assert!((s.t - r.t).abs() <= 1e-9 * sc, "solve {} vs reference {}", s.t, r.t);
    prop_assert_eq!(d.status, Status::Optimal);
    prop_assert!(
        verify(&p.f, &p.h, &d, DESCENT_AGREEMENT).is_ok(),
        "{:?}",
        verify(&p.f, &p.h, &d, DESCENT_AGREEMENT)
    );
    prop_assert!(d.t - s.t <= DESCENT_AGREEMENT * sc, "descent {} vs solve {}", d.t, s.t);
    prop_assert!(d.t >= s.t - 1e-9 * sc, "descent {} beats the certified optimum {}", d.t, s.t);
    // sequential linear programming: a local method, so at the global optimum here
    let l = solve_slp(&p.f, &p.h, p.x0, &SlpOptions::default());
    prop_assert!(p.h.iter().all(|h| h.violation(&l.x) <= 0.0), "slp left the halfspaces");
    prop_assert!(l.t - s.t <= SLP_AGREEMENT * sc, "slp {} vs solve {}", l.t, s.t);
    prop_assert!(l.t >= s.t - 1e-9 * sc, "slp {} beats the certified optimum {}", l.t, s.t);
    Ok(())
}

fn check_sampling<const D: usize, F: Family<D>>(p: &Prog<D, F>, seed: u64) -> Result<(), TestCaseError> {
    let s = solve(&p.f, &p.h, p.x0, &SolveOptions::default());
    let mut rng = Rng(seed ^ 0xabcdef);
    let best = sample_best(&p.f, &p.h, p.r, 3000, &mut rng).min(level(&p.f, &p.x0));
    prop_assert!(s.t <= best + 1e-12 * (1.0 + best.abs()), "t* {} worse than a sample {}", s.t, best);
    Ok(())
}

fn check_deterministic<const D: usize, F: Family<D>>(p: &Prog<D, F>) -> Result<(), TestCaseError> {
    let a = solve(&p.f, &p.h, p.x0, &SolveOptions::default());
    let b = solve(&p.f, &p.h, p.x0, &SolveOptions::default());
    prop_assert_eq!(&a, &b);
    prop_assert_eq!(a.t.to_bits(), b.t.to_bits());
    for r in 0..D {
        prop_assert_eq!(a.x[r].to_bits(), b.x[r].to_bits());
    }
    let ra = solve_reference(&p.f, &p.h, p.x0, &SolveOptions::default());
    let rb = solve_reference(&p.f, &p.h, p.x0, &SolveOptions::default());
    prop_assert_eq!(&ra, &rb);
    Ok(())
}

macro_rules! properties {
    ($modname:ident, $gen:expr, $seed:expr) => {
        mod $modname {
            use super::*;
            proptest! {
                #![proptest_config(config(40, $seed))]
                #[test]
                fn certificate_verifies(seed in any::<u64>()) { check_certificate(&$gen(seed))?; }
                #[test]
                fn drivers_agree(seed in any::<u64>()) { check_agree(&$gen(seed), seed)?; }
                #[test]
                fn optimum_beats_sampling(seed in any::<u64>()) { check_sampling(&$gen(seed), seed)?; }
                #[test]
                fn deterministic(seed in any::<u64>()) { check_deterministic(&$gen(seed))?; }
            }
        }
    };
}

properties!(min_angle_2d, star, 1);
properties!(meb_2d, meb::<2>, 2);
properties!(meb_3d, meb::<3>, 3);
properties!(linfrac_2d, linfrac::<2>, 4);
properties!(linfrac_3d, linfrac::<3>, 5);
properties!(mixture_2d, mix::<2>, 6);
properties!(mixture_3d, mix::<3>, 7);
