//! Per-vertex optimal placement time, as JSON lines (run by `bench/run.py`):
//!
//! `cargo run --release --example bench_place -- [REPEATS]`
//!
//! For every criterion, and for `min-angle` on stars of 4 to 12 triangles: random star-shaped
//! polygons around one free vertex (the link fixed), the median time of one `place_vertex`
//! call over many stars; and the LP-type driver against the primal descent method (median
//! time, accepted pivots and basis computations per solve); and, for `min-angle` on
//! 6-triangle stars, the parts of one placement (`"bench":"parts"`): `place_vertex`, the
//! sweep driver's entry `place_vertex_in` (given the star's current worst, reusing a
//! workspace), the same without the certificate check (`place_vertex_in_unchecked`, a
//! workspace made `without_certificate_checks`, as the sweeps use), `solve_star` alone (on
//! the general program), `around_solve` (`place_vertex_solved_by`, the general program's
//! path, with the solve replaced by a copy of its precomputed solution: program, certificate
//! check, exact acceptance) and `solution_copy` (that copy alone, to be subtracted).

use std::time::Instant;

use qcsmooth_core::criteria::planar::place::{
    place_vertex, place_vertex_in, place_vertex_solved_by, solve_star, PlaceOptions, PlaceWorkspace, Solver,
};
use qcsmooth_core::criteria::{catalogue, star_badness, star_program, Spec};
use qcsmooth_core::mesh::generate::SplitMix64;
use qcsmooth_core::mesh::{BuildOptions, CellKind, Mesh};

/// A star of `k` triangles: link vertices at sorted random angles and random radii, the
/// free vertex 0 perturbed off the centre, kept valid.
fn star(k: usize, rng: &mut SplitMix64) -> Mesh {
    loop {
        let mut angles: Vec<f64> = (0..k)
            .map(|i| (i as f64 + rng.uniform(-0.35, 0.35)) * std::f64::consts::TAU / k as f64)
            .collect();
        angles.sort_by(f64::total_cmp);
        let mut c = vec![rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
        for a in &angles {
            let r = rng.uniform(0.6, 1.4);
            c.extend_from_slice(&[r * a.cos(), r * a.sin()]);
        }
        let mut t = Vec::new();
        for i in 0..k {
            t.extend_from_slice(&[0, 1 + i as i64, 1 + ((i + 1) % k) as i64]);
        }
        if let Ok((m, _)) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()) {
            return m;
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median seconds of one call of `f(k, star)` on each star `k` (each timed over `inner` calls).
fn time_per_star(stars: &[Mesh], inner: usize, mut f: impl FnMut(usize, &Mesh)) -> f64 {
    let mut per = Vec::with_capacity(stars.len());
    for (k, m) in stars.iter().enumerate() {
        let t = Instant::now();
        for _ in 0..inner {
            f(k, m);
        }
        per.push(t.elapsed().as_secs_f64() / inner as f64);
    }
    median(per)
}

fn main() {
    let n_stars: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(400);
    let inner = 20;
    let mut rng = SplitMix64(42);
    // min-angle by star size.
    for k in 4..=12 {
        let stars: Vec<Mesh> = (0..n_stars).map(|_| star(k, &mut rng)).collect();
        let specs: Vec<Spec> =
            stars.iter().map(|m| Spec::parse(&[("min-angle".into(), 1.0)], m).unwrap()).collect();
        let s = time_per_star(&stars, inner, |j, m| {
            std::hint::black_box(place_vertex(m, 0, &specs[j], 1).unwrap());
        });
        println!(
            "{{\"bench\":\"star-size\",\"criterion\":\"min-angle\",\"triangles\":{k},\"median_us\":{:.4}}}",
            s * 1e6
        );
    }
    // Every criterion on 6-triangle stars.
    let stars: Vec<Mesh> = (0..n_stars).map(|_| star(6, &mut rng)).collect();
    for info in catalogue().into_iter().filter(|i| i.dims.contains(&2)) {
        let specs: Vec<Spec> =
            stars.iter().map(|m| Spec::parse(&[(info.name.to_string(), 1.0)], m).unwrap()).collect();
        let s = time_per_star(&stars, inner, |k, m| {
            std::hint::black_box(place_vertex(m, 0, &specs[k], 1).unwrap());
        });
        println!(
            "{{\"bench\":\"criterion\",\"criterion\":\"{}\",\"triangles\":6,\"median_us\":{:.4}}}",
            info.name,
            s * 1e6
        );
    }
    parts(&stars, inner);
    lifting(n_stars, inner, &mut rng);
    // LP-type driver against primal descent, on the raw star programs.
    for name in ["min-angle", "max-aspect-ratio", "min-area-length-ratio"] {
        for solver in [Solver::LpType, Solver::Descent] {
            let progs: Vec<_> = stars
                .iter()
                .map(|m| star_program(m, 0, &Spec::parse(&[(name.to_string(), 1.0)], m).unwrap()).unwrap())
                .collect();
            let opts = PlaceOptions { solver, seed: 1 };
            let (mut pivots, mut calls) = (Vec::new(), Vec::new());
            for p in &progs {
                let sol = solve_star(p, &opts);
                pivots.push(sol.pivots as f64);
                calls.push(sol.basis_calls as f64);
            }
            let s = time_per_star(&stars, inner, |k, _| {
                std::hint::black_box(solve_star(&progs[k], &opts));
            });
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            println!(
                "{{\"bench\":\"solver\",\"criterion\":\"{name}\",\"solver\":\"{}\",\"median_us\":{:.4},\"mean_pivots\":{:.2},\"mean_basis_calls\":{:.2}}}",
                if solver == Solver::LpType { "lp-type" } else { "descent" },
                s * 1e6,
                mean(&pivots),
                mean(&calls)
            );
        }
    }
}

/// The exact placement by the lifting (`max-angle`, and mixed with `min-angle`) on stars of
/// 6 and 12 triangles (`"bench":"lifting"`): the sweep driver's entry without the certificate
/// check (as the sweeps run it), with it, and the local descent it replaces
/// (`Solver::Descent`, certificate unchecked), with the mean number of feasibility tests of the
/// lifting's search on t.
fn lifting(n_stars: usize, inner: usize, rng: &mut SplitMix64) {
    for k in [6, 12] {
        let stars: Vec<Mesh> = (0..n_stars).map(|_| star(k, rng)).collect();
        for items in [vec![("max-angle", 1.0)], vec![("max-angle", 1.0), ("min-angle", 1.0)]] {
            let name = items.iter().map(|(n, _)| *n).collect::<Vec<_>>().join("+");
            let items: Vec<(String, f64)> = items.iter().map(|(n, w)| (n.to_string(), *w)).collect();
            let specs: Vec<Spec> = stars.iter().map(|m| Spec::parse(&items, m).unwrap()).collect();
            let t_before: Vec<f64> =
                stars.iter().zip(&specs).map(|(m, s)| star_badness(m, 0, None, s)).collect();
            let mut tests = Vec::new();
            let mut ws = PlaceWorkspace::new();
            for (j, m) in stars.iter().enumerate() {
                let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
                place_vertex_in(m, 0, &specs[j], &opts, &mut ws, t_before[j]).unwrap();
                tests.push(ws.lifted().map_or(f64::NAN, |l| l.3.tests as f64));
            }
            let mean_tests = tests.iter().sum::<f64>() / tests.len() as f64;
            for (method, solver, checked) in [
                ("exact", Solver::LpType, false),
                ("exact_checked", Solver::LpType, true),
                ("local", Solver::Descent, false),
            ] {
                let opts = PlaceOptions { solver, seed: 1 };
                let mut ws = if checked {
                    PlaceWorkspace::new()
                } else {
                    PlaceWorkspace::new().without_certificate_checks()
                };
                let s = time_per_star(&stars, inner, |j, m| {
                    std::hint::black_box(
                        place_vertex_in(m, 0, &specs[j], &opts, &mut ws, t_before[j]).unwrap(),
                    );
                });
                println!(
                    "{{\"bench\":\"lifting\",\"criterion\":\"{name}\",\"triangles\":{k},\"method\":\"{method}\",\"median_us\":{:.4},\"mean_tests\":{mean_tests:.2}}}",
                    s * 1e6
                );
            }
        }
    }
}

/// The parts of one `min-angle` placement on the given stars (see the module docs).
fn parts(stars: &[Mesh], inner: usize) {
    let specs: Vec<Spec> =
        stars.iter().map(|m| Spec::parse(&[("min-angle".into(), 1.0)], m).unwrap()).collect();
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let t_before: Vec<f64> = stars.iter().zip(&specs).map(|(m, s)| star_badness(m, 0, None, s)).collect();
    let progs: Vec<_> = stars.iter().zip(&specs).map(|(m, s)| star_program(m, 0, s).unwrap()).collect();
    let sols: Vec<_> = progs.iter().map(|p| solve_star(p, &opts)).collect();
    let mut ws = PlaceWorkspace::new();
    let print = |part: &str, s: f64| {
        println!(
            "{{\"bench\":\"parts\",\"criterion\":\"min-angle\",\"triangles\":6,\"part\":\"{part}\",\"median_us\":{:.4}}}",
            s * 1e6
        );
    };
    let s = time_per_star(stars, inner, |k, m| {
        std::hint::black_box(place_vertex(m, 0, &specs[k], 1).unwrap());
    });
    print("place_vertex", s);
    let s = time_per_star(stars, inner, |k, m| {
        std::hint::black_box(place_vertex_in(m, 0, &specs[k], &opts, &mut ws, t_before[k]).unwrap());
    });
    print("place_vertex_in", s);
    let mut unchecked = PlaceWorkspace::new().without_certificate_checks();
    let s = time_per_star(stars, inner, |k, m| {
        std::hint::black_box(place_vertex_in(m, 0, &specs[k], &opts, &mut unchecked, t_before[k]).unwrap());
    });
    print("place_vertex_in_unchecked", s);
    let s = time_per_star(stars, inner, |k, _| {
        std::hint::black_box(solve_star(&progs[k], &opts));
    });
    print("solve_star", s);
    let s = time_per_star(stars, inner, |k, m| {
        let sol = &sols[k];
        std::hint::black_box(
            place_vertex_solved_by(m, 0, &specs[k], &mut ws, t_before[k], |_, _, out| out.clone_from(sol))
                .unwrap(),
        );
    });
    print("around_solve", s);
    let s = time_per_star(stars, inner, |k, _| {
        std::hint::black_box(sols[k].clone());
    });
    print("solution_copy", s);
}
