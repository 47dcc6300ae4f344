//! Diagnostic: the circle solver on random min-angle stars (time per solve, fallbacks).
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{random_star, Rng};
use qcsmooth_core::criteria::planar::place::solve_star_circles;
use qcsmooth_core::criteria::{star_program, Spec};
fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let reps: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(20);
    let mut rng = Rng(11);
    let progs: Vec<_> = (0..n)
        .map(|_| {
            let m = random_star(&mut rng);
            let spec = Spec::parse(&[("min-angle".into(), 1.0)], &m).unwrap();
            star_program(&m, 0, &spec).unwrap()
        })
        .collect();
    let mut fails = 0;
    let (mut pivots, mut calls) = (0, 0);
    let t = std::time::Instant::now();
    for _ in 0..reps {
        for p in &progs {
            match solve_star_circles(p) {
                Some(s) => {
                    pivots += s.pivots;
                    calls += s.basis_calls;
                }
                None => fails += 1,
            }
        }
    }
    let dt = t.elapsed().as_secs_f64() / (n * reps) as f64;
    let ok = (n * reps - fails).max(1) as f64;
    println!(
        "{:.3} us/solve, fallback {:.2}%, pivots {:.2}, attempts {:.2}",
        dt * 1e6,
        100.0 * fails as f64 / (n * reps) as f64,
        pivots as f64 / ok,
        calls as f64 / ok
    );
}
