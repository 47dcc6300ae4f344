//! Diagnostic: local descent (non-quasi-convex criteria) quality against its iteration cap.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{random_star, Rng};
use qcsmooth_core::criteria::*;
use qcsmooth_core::qcp;
fn main() {
    let mut rng = Rng(41);
    let stars: Vec<_> = (0..100).map(|_| random_star(&mut rng)).collect();
    for items in [
        vec![("max-angle".to_string(), 1.0)],
        vec![("min-angle".to_string(), 1.0), ("max-angle".to_string(), 1.0)],
    ] {
        for iters in [200, 500, 2000, 20000] {
            let t0 = std::time::Instant::now();
            let mut sum = 0.0;
            let mut its = 0;
            for m in &stars {
                let s = Spec::parse(&items, m).unwrap();
                let prog = star_program(m, 0, &s).unwrap();
                let sol = qcp::solve_descent(
                    &prog.pieces,
                    &prog.kernel,
                    [0.0, 0.0],
                    &qcp::DescentOptions { max_iters: iters, ..Default::default() },
                );
                sum += sol.t;
                its += sol.pivots;
            }
            println!(
                "{:?} iters {iters}: mean t {:.9} mean iterations {} {:.1} us/solve",
                items.iter().map(|i| i.0.as_str()).collect::<Vec<_>>(),
                sum / 100.0,
                its / 100,
                t0.elapsed().as_secs_f64() * 1e4
            );
        }
    }
}
