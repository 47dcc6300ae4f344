//! Diagnostic: time per optimal-placement sweep on a jittered grid, per criterion.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{jittered_grid, Rng};
use qcsmooth_core::criteria::Criterion;
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::SweepStats;
fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(40);
    for c in Criterion::for_dim(2) {
        let mut rng = Rng(9);
        let mut m = jittered_grid(&mut rng, n, 0.35);
        let o = SmoothOptions {
            method: Method::Optimal,
            criterion: vec![(c.name().into(), 1.0)],
            sweeps: 3,
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let rep = optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
        let visits: usize = rep.sweeps.iter().map(|s| s.visited).sum();
        let dt = t0.elapsed().as_secs_f64();
        println!(
            "{:24} {} visits in {:.3} s: {:.1} us/vertex, approximate {}, worst {:.4} -> {:.4} {}",
            c.name(),
            visits,
            dt,
            dt * 1e6 / visits as f64,
            rep.approximate,
            rep.worst_before,
            rep.sweeps.last().unwrap().worst,
            c.unit()
        );
    }
}
