//! Per-vertex time of `min-total-edge-length` (`criteria::weber::place_weber_vertex`, the
//! kernel-constrained Weber problem) against the optimal placement of `min-angle` (triangle
//! stars) or `min-mean-ratio` (tetrahedral stars) on the same stars, measured in the same run,
//! as JSON lines (run by `bench/local3d.py --only weber`):
//!
//! `cargo run --release --example bench_weber -- [REPEATS]`
//!
//! Stars: random star-shaped polygons of 6 and 12 triangles around one free vertex (the link
//! fixed; the generator of `examples/bench_place.rs`), and the 20-tet perturbed icosahedral
//! stars of `examples/bench_place_tet.rs`. For each set and each criterion: the median over the
//! stars of one placement (each timed over REPEATS calls), the baseline as a sweep makes it
//! (`place_vertex_in` / `place_simplex_vertex_in`, a reused workspace without certificate
//! checks), and `ratio`, the Weber median over the baseline's.

use std::time::Instant;

use qcsmooth_core::criteria::planar::place::{place_vertex_in, PlaceOptions, PlaceWorkspace, Solver};
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::{place_simplex_vertex_in, SpatialWorkspace};
use qcsmooth_core::criteria::weber::place_weber_vertex;
use qcsmooth_core::criteria::{star_badness, Spec};
use qcsmooth_core::mesh::generate::{icosahedral_star, SplitMix64};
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

/// Median seconds of `f(mesh, v)` over the free vertices of `meshes`, each timed over
/// `repeats` calls.
fn time_free(meshes: &[Mesh], repeats: usize, mut f: impl FnMut(&Mesh, usize)) -> f64 {
    let mut per = Vec::new();
    for m in meshes {
        for v in (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)) {
            let t = Instant::now();
            for _ in 0..repeats {
                f(m, v);
            }
            per.push(t.elapsed().as_secs_f64() / repeats as f64);
        }
    }
    median(per)
}

fn spec(name: &str, m: &Mesh) -> Spec {
    Spec::parse(&[(name.to_string(), 1.0)], m).unwrap()
}

fn print(stars: &str, cells: usize, crit: &str, t: f64, base_crit: &str, base: f64) {
    println!(
        "{{\"bench\":\"weber\",\"stars\":\"{stars}\",\"cells\":{cells},\"criterion\":\"{crit}\",\"median_us\":{:.3},\"baseline\":\"{base_crit}\",\"baseline_us\":{:.3},\"ratio\":{:.3}}}",
        t * 1e6,
        base * 1e6,
        t / base
    );
}

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    for k in [6usize, 12] {
        let mut rng = SplitMix64(600 + k as u64);
        let stars: Vec<Mesh> = (0..200).map(|_| star(k, &mut rng)).collect();
        let mut ws = PlaceWorkspace::new().without_certificate_checks();
        let base = time_free(&stars, repeats, |m, v| {
            let s = spec("min-angle", m);
            let tb = star_badness(m, v, None, &s);
            std::hint::black_box(place_vertex_in(m, v, &s, &opts, &mut ws, tb).unwrap());
        });
        let weber = time_free(&stars, repeats, |m, v| {
            let s = spec("min-total-edge-length", m);
            std::hint::black_box(place_weber_vertex(m, v, &s).unwrap());
        });
        print(&format!("triangles-{k}"), k, "min-total-edge-length", weber, "min-angle", base);
    }
    let ico: Vec<Mesh> = (0..60).map(|s| icosahedral_star(1000 + s, false, s % 5 == 0)).collect();
    let mut ws = SpatialWorkspace::<3>::default().without_certificate_checks();
    let base = time_free(&ico, repeats, |m, v| {
        let s = spec("min-mean-ratio", m);
        let tb = simplex_star_badness::<3>(m, v, None, &s);
        std::hint::black_box(place_simplex_vertex_in::<3>(m, v, &s, &opts, &mut ws, tb).unwrap());
    });
    let weber = time_free(&ico, repeats, |m, v| {
        let s = spec("min-total-edge-length", m);
        std::hint::black_box(place_weber_vertex(m, v, &s).unwrap());
    });
    print("icosahedral-20", 20, "min-total-edge-length", weber, "min-mean-ratio", base);
}
