//! Diagnostic: approximate-solve rates and timings of single-vertex placement per criterion.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{random_star, Rng};
use qcsmooth_core::criteria::*;
fn main() {
    let mut rng = Rng(41);
    let mut stars = Vec::new();
    for _ in 0..300 { stars.push(random_star(&mut rng)); }
    for c in Criterion::ALL {
        let (mut approx, mut unver, mut n) = (0, 0, 0);
        let t0 = std::time::Instant::now();
        for m in &stars {
            let s = Spec::parse(&[(c.name().to_string(), 1.0)], m).unwrap();
            let p = place_vertex(m, 0, &s, 1).unwrap();
            n += 1;
            approx += p.approximate as usize;
            unver += (!p.approximate && !p.verified) as usize;
        }
        println!("{:24} approx {approx}/{n} unverified-optimal {unver}  {:.1} us/solve", c.name(), t0.elapsed().as_secs_f64() * 1e6 / n as f64);
    }
}
