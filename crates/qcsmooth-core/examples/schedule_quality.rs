//! The mesh quality the coloured sweeps reach against serial Gauss–Seidel sweeps, over many
//! meshes (the table of `smooth::schedule`'s docs and of BENCHMARKS.md, Threads):
//!
//! `cargo run --release -p qcsmooth-core --example schedule_quality -- [SEEDS] [SWEEPS...]`
//!
//! For each mesh (perturbed unit squares of triangles and of quads and unit cubes of Kuhn
//! tetrahedra, two sizes each, `SEEDS` seeds, default 8) and each sweep count (default 4 and 12):
//! - `serial`: Gauss–Seidel sweeps of single-vertex placements (`place_vertex`,
//!   `place_quad_vertex`, `place_simplex_vertex`), each vertex moved as soon as placed, in the serial order of the
//!   schedule (the worst 5% of the stars first, worst first, then the others by id:
//!   `schedule::sweep_order_of`), the order of the serial driver that the colouring replaced;
//! - `coloured`: `smooth` with the optimal method on one thread (the output of any thread
//!   count), whose sweeps go colour by colour with a second pass over the worst stars.
//!
//! Both place every vertex at its star's certified optimum; they differ only in the order of
//! the visits. One JSON line per mesh and sweep count with both worst values (the minimum
//! angle in degrees on triangles, the smallest mean ratio on tetrahedra: higher is better).

use qcsmooth_core::criteria::planar::place::PlaceOptions;
use qcsmooth_core::criteria::quad::place::place_quad_vertex;
use qcsmooth_core::criteria::quad::program::star_badness as quad_star_badness;
use qcsmooth_core::criteria::spatial::place::{place_simplex_vertex, simplex_star_badness};
use qcsmooth_core::criteria::{cell_badness, place_vertex, star_badness, Spec};
use qcsmooth_core::mesh::generate::{perturbed_cube, perturbed_quad_square, perturbed_square};
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::schedule::sweep_order_of;
use qcsmooth_core::smooth::{smooth, SweepStats};
use qcsmooth_core::Mesh;

/// The mesh's worst value in the criterion's unit.
fn worst(m: &Mesh, s: &Spec) -> f64 {
    s.report((0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max))
}

/// `sweeps` serial Gauss–Seidel sweeps in the schedule's serial order.
fn serial(mut m: Mesh, s: &Spec, sweeps: usize) -> f64 {
    let free: Vec<usize> =
        (0..m.n_vertices()).filter(|&v| !m.is_fixed(v) && !m.cells_of(v).is_empty()).collect();
    let po = PlaceOptions::default();
    let quads = m.n_cells() > 0 && m.cell(0).len() == 4 && m.dim() == 2;
    for _ in 0..sweeps {
        let scored: Vec<(usize, f64)> = free
            .iter()
            .map(|&v| {
                let t = if quads {
                    quad_star_badness(&m, v, None, s)
                } else if m.dim() == 2 {
                    star_badness(&m, v, None, s)
                } else {
                    simplex_star_badness::<3>(&m, v, None, s)
                };
                (v, t)
            })
            .collect();
        for v in sweep_order_of(scored) {
            if quads {
                let p = place_quad_vertex(&m, v, s, &po).unwrap();
                if p.status.moved() {
                    m.set_point(v, p.x);
                }
            } else if m.dim() == 2 {
                let p = place_vertex(&m, v, s, 1).unwrap();
                if p.status.moved() {
                    m.set_point(v, p.x);
                }
            } else {
                let p = place_simplex_vertex::<3>(&m, v, s, &po).unwrap();
                if p.status.moved() {
                    m.set_point(v, p.x);
                }
            }
        }
    }
    worst(&m, s)
}

/// `sweeps` coloured sweeps (`smooth`, one thread).
fn coloured(mut m: Mesh, criterion: &str, s: &Spec, sweeps: usize) -> (f64, usize) {
    let opts = SmoothOptions {
        method: Method::Optimal,
        sweeps,
        tol: 0.0,
        criterion: vec![(criterion.to_string(), 1.0)],
        boundary: Boundary::Fixed,
        threads: 1,
        ..Default::default()
    };
    let rep = smooth(&mut m, &opts, &mut |_: &SweepStats| true).unwrap();
    (worst(&m, s), rep.sweeps.len())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seeds: u64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(8);
    let mut counts: Vec<usize> = args.iter().skip(1).filter_map(|s| s.parse().ok()).collect();
    if counts.is_empty() {
        counts = vec![4, 12];
    }
    for (kind, n, criterion) in [
        ("tri", 2_500, "min-angle"),
        ("tri", 10_000, "min-angle"),
        ("quad", 2_500, "min-angle"),
        ("quad", 10_000, "min-angle"),
        ("tet", 1_000, "min-mean-ratio"),
        ("tet", 4_000, "min-mean-ratio"),
    ] {
        for seed in 1..=seeds {
            let m = match kind {
                "tri" => perturbed_square(n, 0.35, seed),
                "quad" => perturbed_quad_square((n as f64).sqrt() as usize - 1, false, 0.3, seed),
                _ => perturbed_cube(n, 0.25, seed),
            };
            let s = Spec::parse(&[(criterion.to_string(), 1.0)], &m).unwrap();
            let input = worst(&m, &s);
            for &k in &counts {
                let a = serial(m.clone(), &s, k);
                let (b, done) = coloured(m.clone(), criterion, &s, k);
                println!(
                    "{{\"kind\":\"{kind}\",\"n_vertices\":{},\"seed\":{seed},\"criterion\":\"{criterion}\",\"sweeps\":{k},\"input\":{input:.6},\"serial\":{a:.6},\"coloured\":{b:.6},\"coloured_sweeps\":{done}}}",
                    m.n_vertices()
                );
            }
        }
    }
}
