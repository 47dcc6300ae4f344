//! Quad placements and sweeps, as JSON lines (run by `bench/run.py`):
//!
//! `cargo run --release --example bench_quad -- [STARS] [GRID]`
//!
//! - `"bench":"quad-place"`: for every quad criterion, the median time of one placement of the
//!   free vertex of a random 4-quad star (the sweeps' entry, `place_quad_vertex_in`, with a
//!   workspace without certificate checks), and the solver that answered; the baseline
//!   `"triangles":6` line is the planar `min-angle` placement (`place_vertex_in`) on random
//!   6-triangle stars, measured in the same run (`ratio_to_tri6`).
//! - `"bench":"quad-sweep"`: one optimal `min-angle` sweep and one Laplacian sweep of a
//!   perturbed GRID × GRID quad grid (default 300: 9·10⁴ vertices), medians of 3 and 5 runs from
//!   the same start, seconds and their ratio.

use std::time::Instant;

use qcsmooth_core::criteria::planar::place::{place_vertex_in, PlaceOptions, PlaceWorkspace};
use qcsmooth_core::criteria::quad::place::{place_quad_vertex_in, QuadWorkspace};
use qcsmooth_core::criteria::quad::program::star_badness as quad_star_badness;
use qcsmooth_core::criteria::{star_badness, Criterion, Solver, Spec};
use qcsmooth_core::mesh::generate::{perturb, square_quads, SplitMix64};
use qcsmooth_core::mesh::{BuildOptions, CellKind, Mesh};
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::laplace::laplace_sweep;
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::SweepStats;

/// A star of 4 quads around vertex 0: neighbours on a jittered circle, opposite corners
/// farther out.
fn quad_star(k: usize, rng: &mut SplitMix64) -> Mesh {
    loop {
        let mut c = vec![rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
        let step = std::f64::consts::TAU / k as f64;
        for i in 0..k {
            let a = (i as f64 + rng.uniform(-0.2, 0.2)) * step;
            let r = rng.uniform(0.7, 1.3);
            c.extend_from_slice(&[r * a.cos(), r * a.sin()]);
        }
        let mut q = Vec::new();
        for i in 0..k {
            let a = (i as f64 + 0.5 + rng.uniform(-0.15, 0.15)) * step;
            let r = rng.uniform(1.2, 1.8);
            let id = (c.len() / 2) as i64;
            c.extend_from_slice(&[r * a.cos(), r * a.sin()]);
            q.extend_from_slice(&[0, 1 + i as i64, id, 1 + ((i + 1) % k) as i64]);
        }
        if let Ok((m, d)) = Mesh::build(2, c, &[(CellKind::Quad, &q)], &BuildOptions::default()) {
            if d.inverted.is_empty() && d.degenerate.is_empty() && !m.is_fixed(0) {
                return m;
            }
        }
    }
}

fn tri_star(k: usize, rng: &mut SplitMix64) -> Mesh {
    loop {
        let mut c = vec![rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
        for i in 0..k {
            let a = (i as f64 + rng.uniform(-0.35, 0.35)) * std::f64::consts::TAU / k as f64;
            let r = rng.uniform(0.6, 1.4);
            c.extend_from_slice(&[r * a.cos(), r * a.sin()]);
        }
        let t: Vec<i64> = (0..k).flat_map(|i| [0, 1 + i as i64, 1 + ((i + 1) % k) as i64]).collect();
        if let Ok((m, d)) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()) {
            if d.inverted.is_empty() && !m.is_fixed(0) {
                return m;
            }
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let n_stars: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(300);
    let grid: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let inner = 20;
    let mut rng = SplitMix64(28);
    let opts = PlaceOptions::default();
    // The triangle baseline.
    let tris: Vec<Mesh> = (0..n_stars).map(|_| tri_star(6, &mut rng)).collect();
    let mut ws = PlaceWorkspace::new().without_certificate_checks();
    let mut per = Vec::new();
    for m in &tris {
        let spec = Spec::parse(&[("min-angle".into(), 1.0)], m).unwrap();
        let tb = star_badness(m, 0, None, &spec);
        let t = Instant::now();
        for _ in 0..inner {
            std::hint::black_box(place_vertex_in(m, 0, &spec, &opts, &mut ws, tb).unwrap());
        }
        per.push(t.elapsed().as_secs_f64() / inner as f64);
    }
    let base = median(per);
    println!(
        "{{\"bench\":\"quad-place\",\"criterion\":\"min-angle\",\"triangles\":6,\"median_us\":{:.3}}}",
        base * 1e6
    );
    let quads: Vec<Mesh> = (0..n_stars).map(|_| quad_star(4, &mut rng)).collect();
    let mut qws = QuadWorkspace::default().without_certificate_checks();
    let only = std::env::args().nth(3);
    for crit in Criterion::ALL.into_iter().filter(|c| c.applies_to_quads()) {
        if only.as_deref().is_some_and(|o| o != crit.name()) {
            continue;
        }
        let mut per = Vec::new();
        let mut solver = None;
        for m in &quads {
            let spec = Spec::parse(&[(crit.name().into(), 1.0)], m).unwrap();
            let tb = quad_star_badness(m, 0, None, &spec);
            let t = Instant::now();
            for _ in 0..inner {
                let p = place_quad_vertex_in(m, 0, &spec, &opts, &mut qws, tb).unwrap();
                solver.get_or_insert(p.solver);
                std::hint::black_box(p);
            }
            let dt = t.elapsed().as_secs_f64() / inner as f64;
            if dt > 5e-3 {
                eprintln!("slow star: {} {:.3} s per placement", crit.name(), dt);
            }
            per.push(dt);
        }
        let s = median(per);
        println!(
            "{{\"bench\":\"quad-place\",\"criterion\":\"{}\",\"quads\":4,\"median_us\":{:.3},\"ratio_to_tri6\":{:.3},\"solver\":\"{:?}\"}}",
            crit.name(),
            s * 1e6,
            s / base,
            solver.unwrap()
        );
        if crit.liftable() && !crit.quasi_convex() {
            // The exact lifting against the local descent it replaced, on the same stars.
            let local = PlaceOptions { solver: Solver::Descent, ..opts };
            let mut per = Vec::new();
            for m in &quads {
                let spec = Spec::parse(&[(crit.name().into(), 1.0)], m).unwrap();
                let tb = quad_star_badness(m, 0, None, &spec);
                let t = Instant::now();
                for _ in 0..inner {
                    std::hint::black_box(place_quad_vertex_in(m, 0, &spec, &local, &mut qws, tb).unwrap());
                }
                per.push(t.elapsed().as_secs_f64() / inner as f64);
            }
            let l = median(per);
            println!(
                "{{\"bench\":\"quad-place\",\"criterion\":\"{}\",\"quads\":4,\"median_us\":{:.3},\"ratio_to_tri6\":{:.3},\"solver\":\"Local\",\"lifted_over_local\":{:.3}}}",
                crit.name(),
                l * 1e6,
                l / base,
                s / l
            );
        }
    }
    // Sweeps on a perturbed quad grid.
    let (c, q) = square_quads(grid, grid);
    let (mut m, _) = Mesh::build(2, c, &[(CellKind::Quad, &q)], &BuildOptions::default()).unwrap();
    perturb(&mut m, 0.35, 7);
    // Medians of 5 Laplacian sweeps and 3 optimal sweeps, each from the same start.
    let t_lap = median(
        (0..5)
            .map(|_| {
                let mut lap = m.clone();
                let t = Instant::now();
                laplace_sweep(&mut lap);
                t.elapsed().as_secs_f64()
            })
            .collect(),
    );
    let o = SmoothOptions {
        method: Method::Optimal,
        criterion: vec![("min-angle".into(), 1.0)],
        sweeps: 1,
        boundary: Boundary::Fixed,
        ..Default::default()
    };
    let mut rep = None;
    let t_opt = median(
        (0..3)
            .map(|_| {
                let mut mm = m.clone();
                let t = Instant::now();
                rep = Some(optimal(&mut mm, &o, &mut |_: &SweepStats| true).unwrap());
                t.elapsed().as_secs_f64()
            })
            .collect(),
    );
    let rep = rep.unwrap();
    println!(
        "{{\"bench\":\"quad-sweep\",\"vertices\":{},\"laplace_s\":{:.4},\"optimal_min_angle_s\":{:.4},\"ratio\":{:.1},\"worst_before_deg\":{:.3},\"worst_after_deg\":{:.3}}}",
        m.n_vertices(),
        t_lap,
        t_opt,
        t_opt / t_lap,
        rep.worst_before,
        rep.sweeps.last().map_or(f64::NAN, |s| s.worst)
    );
}
