//! Long stress runs with statistics (ignored by default; run with
//! `cargo test --release --test qcp_stress -- --ignored --nocapture`, NCASE=... for more cases).
#![allow(clippy::needless_range_loop)]
mod qcp_common;
use qcp_common::*;
use qcsmooth_core::qcp::*;

fn random_star(rng: &mut Rng, m: usize) -> Vec<[f64; 2]> {
    let mut link = Vec::new();
    for k in 0..m {
        let a = (k as f64 + rng.uni(-0.3, 0.3)) * std::f64::consts::TAU / m as f64;
        let r = rng.uni(0.6, 1.4);
        link.push([r * a.cos(), r * a.sin()]);
    }
    link
}

#[test]
#[ignore]
fn stress_min_angle() {
    let mut rng = Rng(12345);
    let (mut ok, mut bad, mut approx, mut calls, mut piv) = (0, 0, 0, 0, 0);
    let ncase = std::env::var("NCASE").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let reference = std::env::var("REF").is_ok();
    for case in 0..ncase {
        let m = 4 + (rng.next_u64() % 9) as usize;
        let link = random_star(&mut rng, m);
        let (f, h) = min_angle_star(&link);
        let mut x0 = [rng.uni(-0.3, 0.3), rng.uni(-0.3, 0.3)];
        if !inside(&h, &x0) {
            x0 = [0.0, 0.0];
        }
        if !inside(&h, &x0) {
            continue;
        }
        if let Ok(c) = std::env::var("CASE") {
            if c.parse::<usize>().unwrap() != case {
                continue;
            }
        }
        let s = if reference {
            solve_reference(&f, &h, x0, &SolveOptions::default())
        } else {
            solve(&f, &h, x0, &SolveOptions::default())
        };
        let d = solve_descent(&f, &h, x0, &DescentOptions::default());
        calls += s.basis_calls;
        piv += s.pivots;
        let v = verify(&f, &h, &s, CERTIFICATE_TOL);
        if s.status != Status::Optimal {
            approx += 1;
            println!("case {case} m {m}: approx t {} desc {} ({:?})", s.t, d.t, d.status);
            continue;
        }
        if v.is_err() || s.t > d.t + 1e-9 * (1.0 + d.t.abs()) || d.t < s.t - 1e-7 {
            bad += 1;
            println!("case {case} m {m}: t {} desc {} {:?} {v:?}", s.t, d.t, d.status);
        } else {
            ok += 1;
        }
    }
    println!(
        "ok {ok} bad {bad} approx {approx} mean calls {} mean pivots {}",
        calls as f64 / ncase as f64,
        piv as f64 / ncase as f64
    );
    assert_eq!(bad + approx, 0);
}

#[test]
#[ignore]
fn stats_6star() {
    let mut rng = Rng(2024);
    let n: usize = std::env::var("NSOLVE").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let mut probs = Vec::new();
    while probs.len() < n {
        let link: Vec<[f64; 2]> = (0..6)
            .map(|k| {
                let a = (k as f64 + rng.uni(-0.25, 0.25)) * std::f64::consts::TAU / 6.0;
                let r = rng.uni(0.7, 1.3);
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let (f, h) = min_angle_star(&link);
        let x0 = [rng.uni(-0.3, 0.3), rng.uni(-0.3, 0.3)];
        if inside(&h, &x0) {
            probs.push((f, h, x0));
        }
    }
    let t = std::time::Instant::now();
    let mut calls = 0;
    let mut piv = 0;
    let mut bad = 0;
    let only: Option<usize> = std::env::var("STAR").ok().and_then(|s| s.parse().ok());
    for (k, (f, h, x0)) in probs.iter().enumerate() {
        if only.is_some_and(|o| o != k) {
            continue;
        }
        let s = solve(f, h, *x0, &SolveOptions::default());
        if s.status != Status::Optimal {
            bad += 1;
            println!("star {k} approximate");
        }
        calls += s.basis_calls;
        piv += s.pivots;
    }
    let el = t.elapsed();
    println!(
        "per solve: {:.2} us, basis computations {:.2}, pivots {:.2}",
        el.as_secs_f64() * 1e6 / n as f64,
        calls as f64 / n as f64,
        piv as f64 / n as f64
    );
    println!("approximate: {bad} of {n}");
    // the measured rate on 20 000 stars is 0.045 %
    assert!(bad * 1000 <= n, "{bad} approximate solves of {n}");
}

#[test]
#[ignore]
fn descent_quality() {
    let mut rng = Rng(12345);
    let ncase = std::env::var("NCASE").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let (mut ok, mut worst, mut iters, mut nonstat) = (0, 0.0f64, 0usize, 0);
    let mut vt = [0usize; 4];
    let t = std::time::Instant::now();
    for case in 0..ncase {
        let m = 4 + (rng.next_u64() % 9) as usize;
        let link = random_star(&mut rng, m);
        let (f, h) = min_angle_star(&link);
        let mut x0 = [rng.uni(-0.3, 0.3), rng.uni(-0.3, 0.3)];
        if !inside(&h, &x0) {
            x0 = [0.0, 0.0];
        }
        let s = solve(&f, &h, x0, &SolveOptions::default());
        let d = solve_descent(&f, &h, x0, &DescentOptions::default());
        iters += d.pivots;
        if d.status != Status::Optimal {
            nonstat += 1;
        }
        for tol in [1e-9, 1e-8, 1e-7, 1e-6] {
            if verify(&f, &h, &d, tol).is_ok() {
                vt[(tol.log10() + 9.0) as usize] += 1;
                break;
            }
        }
        let rel = (d.t - s.t) / (1.0 + s.t.abs());
        worst = worst.max(rel);
        if std::env::var("SHOWIT").is_ok() && d.pivots > 1000 {
            println!("case {case}: iters {} {:?} rel {rel:e}", d.pivots, d.status);
        }
        if (-1e-9..=1e-7).contains(&rel) {
            ok += 1;
        } else if std::env::var("SHOW").is_ok() {
            println!("case {case}: rel {rel:e} iters {} {:?}", d.pivots, d.status);
        }
    }
    println!("verify passes at 1e-9/1e-8/1e-7/1e-6: {vt:?}");
    assert_eq!(ok, ncase);
    println!("descent: ok {ok}/{ncase}, worst rel {worst:e}, mean iters {}, non-stationary {nonstat}, {:.1} us/solve", iters as f64 / ncase as f64, t.elapsed().as_secs_f64() * 1e6 / ncase as f64);
}
