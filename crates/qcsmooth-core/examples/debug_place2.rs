//! Diagnostic: details of approximate or unverified placements.
#[path = "../tests/criteria_common/mod.rs"]
mod criteria_common;
use criteria_common::{random_star, Rng};
use qcsmooth_core::criteria::*;
use qcsmooth_core::criteria::place::solve_star;
use qcsmooth_core::qcp;
fn main() {
    let mut rng = Rng(41);
    let mut stars = Vec::new();
    for _ in 0..300 { stars.push(random_star(&mut rng)); }
    for c in [Criterion::MinAngle, Criterion::MinAltitude] {
        for (i, m) in stars.iter().enumerate() {
            let s = Spec::parse(&[(c.name().to_string(), 1.0)], m).unwrap();
            let prog = star_program(m, 0, &s).unwrap();
            let sol = solve_star(&prog, &PlaceOptions::default());
            let ver = qcp::verify(&prog.pieces, &prog.kernel, &sol, qcp::CERTIFICATE_TOL);
            if sol.status != qcp::Status::Optimal || ver.is_err() {
                let de = solve_star(&prog, &PlaceOptions { solver: Solver::Descent, seed: 1 });
                let rf = solve_star(&prog, &PlaceOptions { solver: Solver::Reference, seed: 1 });
                let hmin = m.neighbors(0).iter().map(|&u| { let p: [f64;2] = m.point(u as usize); p[0].hypot(p[1]) }).fold(f64::INFINITY, f64::min);
                println!("{} star {i} k {} rmin {:.3} margin {:.2e}: {:?} t {:.12} pivots {} | descent {:.12} | ref {:?} {:.12} | verify {:?}",
                    c.name(), m.cells_of(0).len(), hmin, prog.margin, sol.status, sol.t, sol.pivots, de.t, rf.status, rf.t, ver.err());
            }
        }
    }
}
