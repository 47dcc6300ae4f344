//! Stress statistics (ignored by default; run with --ignored --nocapture).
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
        if !inside(&h, &x0) { x0 = [0.0, 0.0]; }
        if !inside(&h, &x0) { continue; }
        if let Ok(c) = std::env::var("CASE") { if c.parse::<usize>().unwrap() != case { continue; } }
        let s = if reference { solve_reference(&f, &h, x0, &SolveOptions::default()) } else { solve(&f, &h, x0, &SolveOptions::default()) };
        let d = solve_descent(&f, &h, x0, &DescentOptions::default());
        calls += s.basis_calls; piv += s.pivots;
        let v = verify(&f, &h, &s, CERTIFICATE_TOL);
        if s.status != Status::Optimal { approx += 1; println!("case {case} m {m}: approx t {} desc {} ({:?})", s.t, d.t, d.status); continue; }
        if v.is_err() || s.t > d.t + 1e-9 * (1.0 + d.t.abs()) || d.t < s.t - 1e-7 {
            bad += 1; println!("case {case} m {m}: t {} desc {} {:?} {v:?}", s.t, d.t, d.status);
        } else { ok += 1; }
    }
    println!("ok {ok} bad {bad} approx {approx} mean calls {} mean pivots {}", calls as f64 / ncase as f64, piv as f64 / ncase as f64);
}
