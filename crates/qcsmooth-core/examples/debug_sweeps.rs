//! Diagnostic: per-sweep progress of optimal placement on a jittered grid.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{jittered_grid, Rng};
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::SweepStats;
fn main() {
    let crit = std::env::args().nth(1).unwrap_or("min-angle".into());
    if std::env::var("ID_ORDER").is_ok() { id_order(&crit, 8, 60); return; }
    let n: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(8);
    let mut rng = Rng(5);
    let mut m = jittered_grid(&mut rng, n, 0.35);
    let o = SmoothOptions { method: Method::Optimal, criterion: vec![(crit, 1.0)], sweeps: 60, ..Default::default() };
    let t0 = std::time::Instant::now();
    let rep = optimal(&mut m, &o, &mut |s: &SweepStats| { println!("sweep {:2} moved {:3}/{:3} max_move {:.2e} worst {:.9}", s.sweep, s.moved, s.visited, s.max_move, s.worst); true }).unwrap();
    println!("before {:.6} stop {:?} approx {} margin {} in {:.2?}", rep.worst_before, rep.stop, rep.approximate, rep.on_margin.len(), t0.elapsed());
}

/// Same run with plain increasing-id Gauss-Seidel order (for comparison with worst-first).
#[allow(dead_code)]
pub fn id_order(crit: &str, n: usize, sweeps: usize) {
    use qcsmooth_core::criteria::{place_vertex, Spec, cell_badness};
    let mut rng = Rng(5);
    let mut m = jittered_grid(&mut rng, n, 0.35);
    let spec = Spec::parse(&[(crit.to_string(), 1.0)], &m).unwrap();
    for k in 1..=sweeps {
        for v in 0..m.n_vertices() {
            if m.is_fixed(v) { continue; }
            let p = place_vertex(&m, v, &spec, 1).unwrap();
            if p.status.moved() { m.set_point(v, [p.x[0], p.x[1]]); }
        }
        let w = (0..m.n_cells()).map(|c| cell_badness(&m, c, &spec)).fold(f64::NEG_INFINITY, f64::max);
        if k % 5 == 0 { println!("id-order sweep {k} worst {:.6}", spec.report(w)); }
    }
}
