//! Per-vertex optimal placement time on tetrahedral stars, as JSON lines (run by
//! `bench/run.py`):
//!
//! `cargo run --release --example bench_place_tet -- [REPEATS]`
//!
//! For every criterion of tetrahedra: the median time of one placement as a sweep makes it
//! (`place_simplex_vertex_in` with a reused workspace, certificates not re-verified) over
//! random star-shaped polyhedra of 20 tets (a perturbed icosahedron around a free vertex) and
//! 80 tets (its subdivision), and over the interior vertices of a perturbed cube grid (24
//! tets each); with the mean accepted pivots per solve.

use std::time::Instant;

use qcsmooth_core::criteria::place::{PlaceOptions, Solver};
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, SpatialWorkspace};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::mesh::generate::{icosahedral_star, perturbed_cube};
use qcsmooth_core::Mesh;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// (median seconds per placement, mean pivots, mean tets per star) over the free vertices of
/// `meshes`.
fn time_stars(meshes: &[Mesh], crit: Criterion, repeats: usize) -> (f64, f64, f64) {
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let mut ws = SpatialWorkspace::<3>::default().without_certificate_checks();
    let (mut per, mut pivots, mut n, mut tets) = (Vec::new(), 0usize, 0usize, 0usize);
    for m in meshes {
        let s = Spec::parse(&[(crit.name().to_string(), 1.0)], m).unwrap();
        for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
            let tb = simplex_star_badness::<3>(m, v, None, &s);
            let t = Instant::now();
            for _ in 0..repeats {
                let p = place_simplex_vertex_in::<3>(m, v, &s, &opts, &mut ws, tb).unwrap();
                std::hint::black_box(&p);
            }
            per.push(t.elapsed().as_secs_f64() / repeats as f64);
            let p = place_simplex_vertex_in::<3>(m, v, &s, &opts, &mut ws, tb).unwrap();
            pivots += p.pivots;
            n += 1;
            tets += m.cells_of(v).len();
        }
    }
    (median(per), pivots as f64 / n as f64, tets as f64 / n as f64)
}

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let ico: Vec<Mesh> = (0..60).map(|s| icosahedral_star(1000 + s, false, s % 5 == 0)).collect();
    let fine: Vec<Mesh> = (0..20).map(|s| icosahedral_star(2000 + s, true, s % 5 == 0)).collect();
    let cube = vec![perturbed_cube(512, 0.3, 7)];
    for crit in Criterion::for_dim(3) {
        for (name, set) in [("icosahedral-20", &ico), ("icosahedral-80", &fine), ("cube-24", &cube)] {
            let (t, piv, tets) = time_stars(set, crit, repeats);
            println!(
                "{{\"bench\":\"place_tet\",\"criterion\":\"{}\",\"stars\":\"{}\",\"tets\":{:.1},\"median_us\":{:.3},\"pivots\":{:.2}}}",
                crit.name(),
                name,
                tets,
                t * 1e6,
                piv
            );
        }
    }
}
