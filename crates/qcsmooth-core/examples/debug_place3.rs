//! Diagnostic: gap between the descent method and the certified LP-type optimum.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{random_star, Rng};
use qcsmooth_core::criteria::*;
fn main() {
    let mut rng = Rng(45);
    let mut stars = Vec::new();
    for _ in 0..300 { stars.push(random_star(&mut rng)); }
    for c in Criterion::ALL {
        let (mut worst, mut over, mut below, mut n) = (0.0f64, 0, 0, 0);
        for m in &stars {
            let s = Spec::parse(&[(c.name().to_string(), 1.0)], m).unwrap();
            let lp = place_vertex(m, 0, &s, 1).unwrap();
            if !lp.verified { continue; }
            n += 1;
            let de = place_vertex_with(m, 0, &s, &PlaceOptions { solver: Solver::Descent, seed: 1 }).unwrap();
            let g = (de.t_opt - lp.t_opt) / (1.0 + lp.t_opt.abs());
            worst = worst.max(g);
            over += (g > 1e-6) as usize;
            below += (g < -1e-9) as usize;
        }
        println!("{:24} n {n} max gap {worst:.2e} gaps>1e-6: {over} descent below: {below}", c.name());
    }
}
