//! Per-vertex optimal placement time on tetrahedral and 4-simplex stars, as JSON lines (run by
//! `bench/run.py`):
//!
//! `cargo run --release --example bench_place_tet -- [REPEATS] [CRITERION...]`
//!
//! Without criterion names, the quasi-convex criteria are timed; with names, only those (e.g. `min-dihedral min-sine-dihedral`, the
//! local criteria, whose lines say `"local":true`: the multi-start descent of
//! `criteria::spatial::local`, surrogate solve included).
//!
//! For every criterion of tetrahedra: the median time of one placement as a sweep makes it
//! (`place_simplex_vertex_in` with a reused workspace, certificates not re-verified) over
//! random star-shaped polyhedra of 20 tets (a perturbed icosahedron around a free vertex) and
//! 80 tets (its subdivision), and over the interior vertices of a perturbed cube grid (24
//! tets each); with the mean accepted pivots and basis computations per solve. Then the same
//! for the criteria of 4-simplices on the interior vertices of a perturbed Kuhn triangulation
//! of a 4-cube grid (120 simplices each).

use std::time::Instant;

use qcsmooth_core::criteria::planar::place::{PlaceOptions, Solver};
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, SpatialWorkspace};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::mesh::generate::{
    grid_boundary, icosahedral_star, kuhn_grid, perturb_points, perturbed_cube,
};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::{CellKind, Mesh};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// (median seconds per placement, mean pivots, mean basis computations, mean cells per star)
/// over the free vertices of `meshes` (of dimension D).
fn time_stars<const D: usize>(meshes: &[Mesh], crit: Criterion, repeats: usize) -> (f64, f64, f64, f64) {
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let mut ws = SpatialWorkspace::<D>::default().without_certificate_checks();
    let (mut per, mut pivots, mut n, mut tets) = (Vec::new(), 0usize, 0usize, 0usize);
    let mut calls = 0usize;
    for m in meshes {
        let s = Spec::parse(&[(crit.name().to_string(), 1.0)], m).unwrap();
        for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
            let tb = simplex_star_badness::<D>(m, v, None, &s);
            let t = Instant::now();
            for _ in 0..repeats {
                let p = place_simplex_vertex_in::<D>(m, v, &s, &opts, &mut ws, tb).unwrap();
                std::hint::black_box(&p);
            }
            per.push(t.elapsed().as_secs_f64() / repeats as f64);
            let p = place_simplex_vertex_in::<D>(m, v, &s, &opts, &mut ws, tb).unwrap();
            pivots += p.pivots;
            calls += ws.solution().basis_calls;
            n += 1;
            tets += m.cells_of(v).len();
        }
    }
    (median(per), pivots as f64 / n as f64, calls as f64 / n as f64, tets as f64 / n as f64)
}

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let ico: Vec<Mesh> = (0..60).map(|s| icosahedral_star(1000 + s, false, s % 5 == 0)).collect();
    let fine: Vec<Mesh> = (0..20).map(|s| icosahedral_star(2000 + s, true, s % 5 == 0)).collect();
    let cube = vec![perturbed_cube(512, 0.3, 7)];
    let print = |crit: Criterion, name: &str, (t, piv, calls, cells): (f64, f64, f64, f64)| {
        println!(
            "{{\"bench\":\"place_tet\",\"criterion\":\"{}\",\"stars\":\"{}\",\"cells\":{:.1},\"median_us\":{:.3},\"pivots\":{:.2},\"basis_calls\":{:.2},\"local\":{}}}",
            crit.name(),
            name,
            cells,
            t * 1e6,
            piv,
            calls,
            !crit.quasi_convex()
        );
    };
    let only: Vec<String> = std::env::args().skip(2).collect();
    // Without names: the quasi-convex criteria (the local ones are timed when named).
    // (`min-total-edge-length` is no max-type program: `place_weber_vertex` places it, timed by
    // `examples/bench_weber.rs`.)
    let chosen = |c: &Criterion| {
        if *c == Criterion::MinTotalEdgeLength {
            false
        } else if only.is_empty() {
            c.quasi_convex()
        } else {
            only.iter().any(|n| n == c.name())
        }
    };
    for crit in Criterion::for_dim(3).filter(chosen) {
        for (name, set) in [("icosahedral-20", &ico), ("icosahedral-80", &fine), ("cube-24", &cube)] {
            print(crit, name, time_stars::<3>(set, crit, repeats));
        }
    }
    let (mut c4, t4) = kuhn_grid(4, 4);
    perturb_points(&mut c4, 4, &t4, &grid_boundary(4, 4), 0.3, 5);
    let k4 = vec![Mesh::build(4, c4, &[(CellKind::Simplex4, &t4)], &BuildOptions::default()).unwrap().0];
    for crit in Criterion::for_dim(4).filter(chosen) {
        print(crit, "kuhn4-120", time_stars::<4>(&k4, crit, repeats.div_ceil(2)));
    }
}
