//! Which local method places the non-quasi-convex criteria best and fastest
//! (`criteria::spatial::local`): the steepest descent on the max ([`qcp::solve_descent`])
//! against sequential linear programming in a trust region ([`qcp::solve_slp`]), from the
//! same starts, on random 20- and 80-tet stars and the interior vertices of a perturbed cube
//! grid. Per (criterion, stars, method): the median time of the solve (program built
//! beforehand; the surrogate solve timed as its own method), the mean final objective, and the
//! share of stars where the method reached the best objective of all methods within 1e-6
//! relative (a reference of many long descents included).
//!
//! `cargo run --release --example local_methods -- [STARS]`
//!
//! Methods: `surrogate` (the `min-mean-ratio` surrogate by the LP-type driver) and
//! `surrogate-slp` (by sequential LP), alone; `descent-2` and `slp-2` from the two best starts
//! with the LP-type surrogate, `slp-sslp-2` with the SLP surrogate (what
//! `criteria::spatial::local` runs), `slp-nosurrogate-2` without it, and `reference` (the long
//! descent polished by SLP from all six starts).
//!
//! Measured with `-- 60` (60 icosahedral-20 stars, 30 icosahedral-80, 60 cube vertices; load
//! average 2.7 on 2 cores): mean objectives of `slp-sslp-2` equal to `descent-2`'s to six
//! digits on the icosahedral stars for all four criteria, and within 0.4% on the cube (higher
//! for `min-dihedral`, `min-sine-dihedral` and `min-radius-ratio`, lower for `max-dihedral`),
//! with the same share of best results (0.92 to 1.00; the radius ratio 0.98 against 0.92).
//! Median us, `descent-2` → `slp-sslp-2` (icosahedral-20 / -80 / cube-24): min-dihedral
//! 121 / 754 / 309 → 84 / 290 / 127; min-sine-dihedral 203 / 1468 / 543 → 130 / 531 / 219;
//! max-dihedral 227 / 1100 / 471 → 109 / 405 / 181; min-radius-ratio 202 / 681 / 497 → 85 /
//! 200 / 164. The surrogate by SLP 25 / 42 / 33 us against 35 / 85 / 56 by the LP-type
//! driver, at the same objective. Without the surrogate start the cube's share drops to 0.90
//! (min-dihedral, min-sine-dihedral).

use std::time::Instant;

use qcsmooth_core::criteria::spatial::local::{local_starts, surrogate_terms};
use qcsmooth_core::criteria::spatial::program::simplex_star_program_terms_into;
use qcsmooth_core::criteria::spatial::{simplex_star_program, SimplexProgram};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::mesh::generate::{icosahedral_star, perturbed_cube};
use qcsmooth_core::qcp;
use qcsmooth_core::Mesh;

/// A local solver from a start to its end point.
type Solver<'a> = &'a dyn Fn(&[f64; 3]) -> [f64; 3];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `solve` from the `k` best of `starts`, the lowest objective winning.
fn best_of(prog: &SimplexProgram<3>, starts: &[[f64; 3]], k: usize, solve: Solver) -> f64 {
    let mut order: Vec<(f64, usize)> =
        starts.iter().enumerate().map(|(i, y)| (prog.objective(y), i)).collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    order.iter().take(k).map(|&(_, i)| prog.objective(&solve(&starts[i]))).fold(f64::INFINITY, f64::min)
}

fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(40);
    use Criterion as C;
    let sets: Vec<(&str, Vec<(Mesh, usize)>)> = vec![
        ("icosahedral-20", (0..n).map(|s| (icosahedral_star(1000 + s, false, s % 5 == 0), 0)).collect()),
        ("icosahedral-80", (0..n / 2).map(|s| (icosahedral_star(2000 + s, true, s % 5 == 0), 0)).collect()),
        ("cube-24", {
            let m = perturbed_cube(512, 0.3, 7);
            let free: Vec<usize> = (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)).take(n as usize).collect();
            free.into_iter().map(|v| (m.clone(), v)).collect()
        }),
    ];
    let names =
        ["surrogate", "surrogate-slp", "descent-2", "slp-2", "slp-sslp-2", "slp-nosurrogate-2", "reference"];
    for crit in [C::MinDihedral, C::MinSineDihedral, C::MaxDihedral, C::MinRadiusRatio] {
        for (set, stars) in &sets {
            let mut times = vec![Vec::new(); names.len()];
            let mut sums = vec![0.0; names.len()];
            let mut best = vec![0usize; names.len()];
            for (m, v) in stars {
                let spec = Spec::parse(&[(crit.name().to_string(), 1.0)], m).unwrap();
                let prog: SimplexProgram<3> = simplex_star_program(m, *v, &spec);
                let mut terms = Vec::new();
                surrogate_terms(spec.terms(), 3, &mut terms);
                let mut sur = SimplexProgram::default();
                simplex_star_program_terms_into(m, *v, &spec, &terms, &mut sur);
                let t0 = Instant::now();
                let ys = qcp::solve(&sur.pieces, &sur.kernel, [0.0; 3], &Default::default()).x;
                times[0].push(t0.elapsed().as_secs_f64());
                let t0 = Instant::now();
                let ys2 = qcp::solve_slp(&sur.pieces, &sur.kernel, [0.0; 3], &Default::default()).x;
                times[1].push(t0.elapsed().as_secs_f64());
                let starts = local_starts(&prog, Some(ys));
                let starts2 = local_starts(&prog, Some(ys2));
                let starts_ns = local_starts(&prog, None);
                let dopts = qcp::DescentOptions { max_iters: 40, eps_min: 1e-7 };
                let descent = |y: &[f64; 3]| qcp::solve_descent(&prog.pieces, &prog.kernel, *y, &dopts).x;
                let slp =
                    |y: &[f64; 3]| qcp::solve_slp(&prog.pieces, &prog.kernel, *y, &Default::default()).x;
                let long = |y: &[f64; 3]| {
                    let x = qcp::solve_descent(&prog.pieces, &prog.kernel, *y, &Default::default()).x;
                    qcp::solve_slp(&prog.pieces, &prog.kernel, x, &Default::default()).x
                };
                let mut vals = vec![0.0; names.len()];
                vals[0] = prog.objective(&ys);
                vals[1] = prog.objective(&ys2);
                let runs: [(usize, &[[f64; 3]], usize, Solver); 5] = [
                    (2, &starts, 2, &descent),
                    (3, &starts, 2, &slp),
                    (4, &starts2, 2, &slp),
                    (5, &starts_ns, 2, &slp),
                    (6, &starts, 6, &long),
                ];
                for (i, st, k, f) in runs {
                    let t0 = Instant::now();
                    vals[i] = best_of(&prog, st, k, f);
                    times[i].push(t0.elapsed().as_secs_f64());
                }
                let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
                for i in 0..names.len() {
                    sums[i] += vals[i];
                    if vals[i] <= lo + 1e-6 * lo.abs() {
                        best[i] += 1;
                    }
                }
            }
            for (i, name) in names.iter().enumerate() {
                println!(
                    "{{\"criterion\":\"{}\",\"stars\":\"{set}\",\"method\":\"{name}\",\"median_us\":{:.1},\"mean\":{:.6},\"share_best\":{:.3}}}",
                    crit.name(),
                    median(times[i].clone()) * 1e6,
                    sums[i] / stars.len() as f64,
                    best[i] as f64 / stars.len() as f64
                );
            }
        }
    }
}
