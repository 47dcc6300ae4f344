//! Where one tetrahedral placement's time goes:
//!
//! `cargo run --release --example bench_place_tet_parts -- [REPEATS] [CRITERION...]`
//!
//! On the icosahedral-20 and cube-24 stars of `bench_place_tet` (default criteria:
//! `min-mean-ratio` and `min-solid-angle`), the median time of building the star's program
//! (`simplex_star_program_into`), of solving it with the LP-type driver (`qcp::solve_into`, a
//! reused workspace) and of the whole sweep placement (`place_simplex_vertex_in`, certificates
//! not re-verified); per solve, the basis computations, accepted pivots and the calls of each
//! `Family` method (counted through a wrapper, in a separate solve); and how many solves were
//! not certified (`qcp::verify` on the program solved).

use std::cell::Cell;
use std::time::Instant;

use qcsmooth_core::criteria::planar::place::{PlaceOptions, Solver};
use qcsmooth_core::criteria::spatial::pieces::as_powquad_into;
use qcsmooth_core::criteria::spatial::place::{simplex_star_badness, solve_options};
use qcsmooth_core::criteria::spatial::program::{simplex_star_program_into, SimplexProgram};
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, SpatialPiece, SpatialWorkspace};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::mesh::generate::{icosahedral_star, perturbed_cube};
use qcsmooth_core::qcp::{self, Family};
use qcsmooth_core::Mesh;

thread_local! {
    /// Calls of value (and exceeds), grad (and value_grad), fractional, hess.
    static CALLS: Cell<[usize; 4]> = const { Cell::new([0; 4]) };
}

fn count(i: usize) {
    CALLS.with(|c| {
        let mut a = c.get();
        a[i] += 1;
        c.set(a);
    });
}

/// A piece whose method calls are counted.
struct Counted<'a>(&'a SpatialPiece<3>);

impl Family<3> for Counted<'_> {
    fn value(&self, x: &[f64; 3]) -> f64 {
        count(0);
        self.0.value(x)
    }
    fn grad(&self, x: &[f64; 3]) -> [f64; 3] {
        count(1);
        self.0.grad(x)
    }
    fn value_grad(&self, x: &[f64; 3]) -> (f64, [f64; 3]) {
        count(1);
        self.0.value_grad(x)
    }
    fn fractional(&self, x: &[f64; 3]) -> Option<qcp::Frac<3>> {
        count(2);
        self.0.fractional(x)
    }
    fn hess(&self, x: &[f64; 3]) -> Option<[[f64; 3]; 3]> {
        count(3);
        self.0.hess(x)
    }
    fn exceeds(&self, x: &[f64; 3], level: f64) -> bool {
        count(0);
        self.0.exceeds(x, level)
    }
    fn kind(&self) -> qcp::FamilyKind {
        self.0.kind()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let mut names: Vec<String> = std::env::args().skip(2).collect();
    if names.is_empty() {
        names = vec!["min-mean-ratio".into(), "min-solid-angle".into()];
    }
    let ico: Vec<Mesh> = (0..60).map(|s| icosahedral_star(1000 + s, false, s % 5 == 0)).collect();
    let cube = vec![perturbed_cube(512, 0.3, 7)];
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    for name in &names {
        let Some(crit) = Criterion::from_name(name) else {
            eprintln!("unknown criterion {name}");
            std::process::exit(2);
        };
        for (stars, set) in [("icosahedral-20", &ico), ("cube-24", &cube)] {
            let (mut build, mut solve, mut place) = (Vec::new(), Vec::new(), Vec::new());
            let (mut calls, mut pivots, mut n, mut uncertified) = (0usize, 0usize, 0usize, 0usize);
            let mut fam_calls = [0usize; 4];
            let mut prog = SimplexProgram::<3>::default();
            let mut qws = qcp::Workspace::new();
            let mut sol = qcp::Solution::empty([0.0; 3]);
            let mut ws = SpatialWorkspace::<3>::default().without_certificate_checks();
            let (mut dedicated, mut pq_pivots, mut pq_newton, mut declined) =
                (Vec::new(), 0usize, 0usize, 0usize);
            let mut pq = Vec::new();
            let mut pq_ws = qcp::powquad::PowQuadWorkspace::default();
            for m in set.iter() {
                let spec = Spec::parse(&[(crit.name().to_string(), 1.0)], m).unwrap();
                for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
                    let t = Instant::now();
                    for _ in 0..repeats {
                        simplex_star_program_into(m, v, &spec, &mut prog);
                    }
                    build.push(t.elapsed().as_secs_f64() / repeats as f64);
                    let so = solve_options(&prog, opts.seed);
                    let t = Instant::now();
                    for _ in 0..repeats {
                        qcp::solve_into(&mut qws, &prog.pieces, &prog.kernel, [0.0; 3], &so, &mut sol);
                    }
                    solve.push(t.elapsed().as_secs_f64() / repeats as f64);
                    calls += sol.basis_calls;
                    pivots += sol.pivots;
                    n += 1;
                    if sol.status != qcp::Status::Optimal
                        || qcp::verify(&prog.pieces, &prog.kernel, &sol, qcp::CERTIFICATE_TOL).is_err()
                    {
                        uncertified += 1;
                    }
                    if as_powquad_into(&prog.pieces, &mut pq) {
                        let t = Instant::now();
                        let mut ok = true;
                        for _ in 0..repeats {
                            ok = qcp::powquad::solve_powquad_into(
                                &mut pq_ws,
                                &pq,
                                &prog.kernel,
                                [0.0; 3],
                                &[],
                                &mut sol,
                            );
                        }
                        dedicated.push(t.elapsed().as_secs_f64() / repeats as f64);
                        pq_pivots += pq_ws.stats.pivots;
                        pq_newton += pq_ws.stats.newton;
                        declined += !ok as usize;
                    }
                    CALLS.with(|c| c.set([0; 4]));
                    let counted: Vec<Counted> = prog.pieces.iter().map(Counted).collect();
                    let mut csol = qcp::Solution::empty([0.0; 3]);
                    qcp::solve_into(&mut qws, &counted, &prog.kernel, [0.0; 3], &so, &mut csol);
                    let c = CALLS.with(|c| c.get());
                    for i in 0..4 {
                        fam_calls[i] += c[i];
                    }
                    let before = simplex_star_badness::<3>(m, v, None, &spec);
                    let t = Instant::now();
                    for _ in 0..repeats {
                        let p = place_simplex_vertex_in::<3>(m, v, &spec, &opts, &mut ws, before).unwrap();
                        std::hint::black_box(&p);
                    }
                    place.push(t.elapsed().as_secs_f64() / repeats as f64);
                }
            }
            let per = |k: usize| k as f64 / n as f64;
            println!(
                "{name} {stars}: build {:.2} us, solve {:.2} us, placement {:.2} us; per solve {:.2} basis computations, {:.2} pivots, calls value {:.0} grad {:.0} fractional {:.0} hess {:.0}; uncertified {uncertified}/{n}",
                median(build) * 1e6,
                median(solve) * 1e6,
                median(place) * 1e6,
                per(calls),
                per(pivots),
                per(fam_calls[0]),
                per(fam_calls[1]),
                per(fam_calls[2]),
                per(fam_calls[3]),
            );
            if !dedicated.is_empty() {
                let k = dedicated.len();
                println!(
                    "  dedicated solver (qcp::powquad): {:.2} us, {:.2} pivots, {:.2} Newton iterations per solve; declined {declined}/{k}",
                    median(dedicated) * 1e6,
                    pq_pivots as f64 / k as f64,
                    pq_newton as f64 / k as f64,
                );
            }
        }
    }
}
