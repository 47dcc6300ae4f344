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

#[test]
#[ignore]
fn inspect_case() {
    let want: usize = std::env::var("CASE").unwrap().parse().unwrap();
    let mut rng = Rng(12345);
    for case in 0..=want {
        let m = 4 + (rng.next_u64() % 9) as usize;
        let link = random_star(&mut rng, m);
        let (f, h) = min_angle_star(&link);
        let mut x0 = [rng.uni(-0.3, 0.3), rng.uni(-0.3, 0.3)];
        if !inside(&h, &x0) { x0 = [0.0, 0.0]; }
        if case != want { continue; }
        let s = solve(&f, &h, x0, &SolveOptions::default());
        let d = solve_descent(&f, &h, x0, &DescentOptions::default());
        println!("link {link:?}\nx0 {x0:?}\nsolve {:?} t {} x {:?}\ndesc {:?} t {} x {:?} basis {:?} lam {:?} hs {:?} mu {:?} it {}", s.status, s.t, s.x, d.status, d.t, d.x, d.basis, d.lambda, d.active_halfspaces, d.mu, d.pivots);
        let x = d.x;
        let mut v: Vec<(f64, usize)> = f.iter().enumerate().map(|(i, g)| (g.value(&x), i)).collect();
        v.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
        for (q, i) in v.iter().take(6) { println!("  fam {i} q {q} grad {:?}", f[*i].grad(&x)); }
        for (j, hh) in h.iter().enumerate() { println!("  hs {j} slack {}", -hh.violation(&x)); }
    }
}

#[test]
#[ignore]
fn stats_6star() {
    use std::sync::atomic::Ordering;
    let mut rng = Rng(2024);
    let n: usize = std::env::var("NSOLVE").ok().and_then(|s| s.parse().ok()).unwrap_or(200);
    let mut probs = Vec::new();
    while probs.len() < n {
        let link: Vec<[f64; 2]> = (0..6).map(|k| { let a = (k as f64 + rng.uni(-0.25, 0.25)) * std::f64::consts::TAU / 6.0; let r = rng.uni(0.7, 1.3); [r * a.cos(), r * a.sin()] }).collect();
        let (f, h) = min_angle_star(&link);
        let x0 = [rng.uni(-0.3, 0.3), rng.uni(-0.3, 0.3)];
        if inside(&h, &x0) { probs.push((f, h, x0)); }
    }
    let t = std::time::Instant::now();
    let mut calls = 0; let mut piv = 0;
    for (f, h, x0) in &probs { let s = solve(f, h, *x0, &SolveOptions::default()); calls += s.basis_calls; piv += s.pivots; }
    let el = t.elapsed();
    let st = &qcsmooth_core::qcp::basis::STATS;
    println!("per solve: {:.2} us, calls {:.2}, pivots {:.2}, fallbacks {:.3}, newton {:.2}, iters {:.2}, phases {:.2}, fallback us {:.2}", el.as_secs_f64() * 1e6 / n as f64, calls as f64 / n as f64, piv as f64 / n as f64,
        st[0].load(Ordering::Relaxed) as f64 / n as f64, st[1].load(Ordering::Relaxed) as f64 / n as f64, st[2].load(Ordering::Relaxed) as f64 / n as f64, st[3].load(Ordering::Relaxed) as f64 / n as f64, st[4].load(Ordering::Relaxed) as f64 / n as f64 / 1000.0);
}
