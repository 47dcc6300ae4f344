//! The dedicated volume-length solver (`qcp::powquad`) against the general LP-type driver on
//! the programs of `min-mean-ratio` stars:
//!
//! `cargo run --release --example bench_powquad -- [REPEATS] [general]`
//!
//! On the icosahedral-20, icosahedral-80 and cube-24 stars of `bench_place_tet`: the median time of one cold
//! solve (no hint), of one solve hinted with its own support (the warm start a sweep gives),
//! pivots and Newton iterations per solve, and how many solves declined; with `general`, the
//! general driver's median on the same programs too.

use std::time::Instant;

use qcsmooth_core::criteria::spatial::pieces::as_powquad_into;
use qcsmooth_core::criteria::spatial::place::solve_options;
use qcsmooth_core::criteria::spatial::program::{simplex_star_program_into, SimplexProgram};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::mesh::generate::{icosahedral_star, perturbed_cube};
use qcsmooth_core::qcp::powquad::{solve_powquad_into, Member, PowQuadWorkspace};
use qcsmooth_core::qcp::{self};
use qcsmooth_core::Mesh;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let general = std::env::args().any(|a| a == "general");
    let ico: Vec<Mesh> = (0..60).map(|s| icosahedral_star(1000 + s, false, s % 5 == 0)).collect();
    let ico80: Vec<Mesh> = (0..20).map(|s| icosahedral_star(2000 + s, true, s % 5 == 0)).collect();
    let cube = vec![perturbed_cube(512, 0.3, 7)];
    let crit = Criterion::MinMeanRatio;
    for (stars, set) in [("icosahedral-20", &ico), ("icosahedral-80", &ico80), ("cube-24", &cube)] {
        let (mut cold, mut warm, mut gen) = (Vec::new(), Vec::new(), Vec::new());
        let (mut pivots, mut newton, mut declined, mut warm_newton, mut n) = (0, 0, 0, 0, 0);
        let mut reasons = [0usize; 8];
        let mut prog = SimplexProgram::<3>::default();
        let mut pq = Vec::new();
        let mut ws = PowQuadWorkspace::default();
        let mut sol = qcp::Solution::empty([0.0; 3]);
        let mut qws = qcp::Workspace::new();
        for m in set.iter() {
            let spec = Spec::parse(&[(crit.name().to_string(), 1.0)], m).unwrap();
            for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
                simplex_star_program_into(m, v, &spec, &mut prog);
                if !as_powquad_into(&prog.pieces, &mut pq) {
                    continue;
                }
                n += 1;
                let t = Instant::now();
                let mut ok = true;
                for _ in 0..repeats {
                    ok = solve_powquad_into(&mut ws, &pq, &prog.kernel, [0.0; 3], &[], &mut sol);
                }
                cold.push(t.elapsed().as_secs_f64() / repeats as f64);
                pivots += ws.stats.pivots;
                newton += ws.stats.newton;
                if !ok {
                    declined += 1;
                    reasons[ws.stats.declined as usize] += 1;
                    continue;
                }
                let mut hint: Vec<Member> = sol.basis.iter().map(|&i| Member::Family(i as u32)).collect();
                hint.extend(sol.active_halfspaces.iter().map(|&j| Member::Wall(j as u32)));
                let t = Instant::now();
                for _ in 0..repeats {
                    solve_powquad_into(&mut ws, &pq, &prog.kernel, [0.0; 3], &hint, &mut sol);
                }
                warm.push(t.elapsed().as_secs_f64() / repeats as f64);
                warm_newton += ws.stats.newton;
                if general {
                    let so = solve_options(&prog, 1);
                    let t = Instant::now();
                    for _ in 0..repeats {
                        qcp::solve_into(&mut qws, &prog.pieces, &prog.kernel, [0.0; 3], &so, &mut sol);
                    }
                    gen.push(t.elapsed().as_secs_f64() / repeats as f64);
                }
            }
        }
        let k = n as f64;
        print!(
            "{stars}: cold {:.2} us ({:.2} pivots, {:.2} Newton), hinted {:.2} us ({:.2} Newton); declined {declined}/{n} (by reason {reasons:?})",
            median(cold) * 1e6,
            pivots as f64 / k,
            newton as f64 / k,
            median(warm) * 1e6,
            warm_newton as f64 / (n - declined) as f64,
        );
        if general {
            print!("; general driver {:.2} us", median(gen) * 1e6);
        }
        println!();
    }
}
