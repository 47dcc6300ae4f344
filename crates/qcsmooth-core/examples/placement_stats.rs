//! Diagnostic: approximate-solve rates and timings of single-vertex placement per criterion.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{random_star, Rng};
use qcsmooth_core::criteria::*;
fn main() {
    let mut rng = Rng(41);
    let mut stars = Vec::new();
    for _ in 0..300 {
        stars.push(random_star(&mut rng));
    }
    let mut specs: Vec<Vec<(String, f64)>> =
        Criterion::for_dim(2).map(|c| vec![(c.name().to_string(), 1.0)]).collect();
    specs.push(vec![("min-angle".into(), 1.0), ("max-edge".into(), 0.7), ("min-area".into(), 0.3)]);
    specs.push(vec![("min-angle".into(), 1.0), ("max-angle".into(), 1.0)]);
    for items in specs {
        let (mut approx, mut unver, mut n) = (0, 0, 0);
        let t0 = std::time::Instant::now();
        let mut name = String::new();
        for m in &stars {
            let s = Spec::parse(&items, m).unwrap();
            name = s.name();
            let p = place_vertex(m, 0, &s, 1).unwrap();
            n += 1;
            approx += p.approximate as usize;
            unver += (!p.approximate && !p.local && !p.verified) as usize;
        }
        println!(
            "{:40} approx {approx}/{n} unverified-optimal {unver}  {:.1} us/solve",
            name,
            t0.elapsed().as_secs_f64() * 1e6 / n as f64
        );
    }
}
