//! The training workload of a profile-guided build (`bench/pgo.py`, `make pgo`):
//!
//! `cargo run --release --example pgo_train`
//!
//! Exercises what the library's users and its benchmarks run, on inputs of its own (other
//! mesh sizes, perturbations and seeds than the benchmarks', and its own star generator), so
//! that the profile describes the library's work rather than one benchmark's inputs: optimal
//! smoothing with every criterion and with a mixture, the combined method, `only_below` on a
//! mostly good mesh, Laplacian and smart Laplacian sweeps in 2D and 3D (the benchmarks'
//! baselines, which must be as optimised as the rest), and single placements with both solvers
//! on stars of 4 to 12 triangles. Prints a digest of every result's bits (the smoothed meshes'
//! coordinates, each placement's point and level, each solve's level): `bench/pgo.py` checks
//! that the profile-guided build prints the plain build's.

use qcsmooth_core::criteria::planar::place::{place_vertex, solve_star, PlaceOptions, Solver};
use qcsmooth_core::criteria::{catalogue, star_program, Spec};
use qcsmooth_core::mesh::generate::{perturb_some, perturbed_cube, perturbed_square, SplitMix64};
use qcsmooth_core::mesh::{BuildOptions, CellKind, Mesh};
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::quality::Measure;
use qcsmooth_core::smooth::laplace::{laplace_sweep, smart_laplace_sweep};
use qcsmooth_core::smooth::smooth;

/// A fan of `k` triangles around a free vertex near the origin: link vertices on an ellipse-like
/// curve at jittered angles (rejected and redrawn until the star is valid).
fn fan(k: usize, rng: &mut SplitMix64) -> Mesh {
    loop {
        let step = std::f64::consts::TAU / k as f64;
        let (sx, sy) = (rng.uniform(0.7, 1.3), rng.uniform(0.7, 1.3));
        let mut coords = vec![rng.uniform(-0.25, 0.25), rng.uniform(-0.25, 0.25)];
        for i in 0..k {
            let a = step * (i as f64 + rng.uniform(-0.3, 0.3));
            let r = rng.uniform(0.5, 1.5);
            coords.extend_from_slice(&[sx * r * a.cos(), sy * r * a.sin()]);
        }
        let tris: Vec<i64> = (0..k).flat_map(|i| [0, 1 + i as i64, 1 + ((i + 1) % k) as i64]).collect();
        if let Ok((m, _)) = Mesh::build(2, coords, &[(CellKind::Triangle, &tris)], &BuildOptions::default()) {
            return m;
        }
    }
}

/// A running FNV-1a hash of f64 bit patterns.
struct Digest(u64);

impl Digest {
    fn add(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
}

fn optimal(criterion: Vec<(String, f64)>, sweeps: usize) -> SmoothOptions {
    SmoothOptions { method: Method::Optimal, sweeps, tol: 0.0, criterion, ..Default::default() }
}

fn main() {
    let mut digest = Digest(0xcbf2_9ce4_8422_2325);
    let run = |mesh: &mut Mesh, opts: &SmoothOptions, digest: &mut Digest| {
        smooth(mesh, opts, &mut |_| true).expect("training run");
        mesh.coords().iter().for_each(|&x| digest.add(x));
    };
    // Optimal smoothing: min-angle at length on a larger mesh, every criterion briefly, a
    // mixture, the combined method, and only_below on a mostly good mesh.
    run(&mut perturbed_square(30_000, 0.3, 101), &optimal(vec![("min-angle".into(), 1.0)], 12), &mut digest);
    for info in catalogue().into_iter().filter(|i| i.dims.contains(&2)) {
        run(
            &mut perturbed_square(3_000, 0.33, 103),
            &optimal(vec![(info.name.to_string(), 1.0)], 4),
            &mut digest,
        );
    }
    let mix = vec![("min-angle".into(), 1.0), ("max-aspect-ratio".into(), 0.5)];
    run(&mut perturbed_square(3_000, 0.33, 107), &optimal(mix, 4), &mut digest);
    let combined = SmoothOptions { method: Method::Combined, ..optimal(vec![("min-angle".into(), 1.0)], 6) };
    run(&mut perturbed_square(5_000, 0.3, 109), &combined, &mut digest);
    let mut good = perturbed_square(20_000, 0.05, 113);
    perturb_some(&mut good, 0.4, 127, 89);
    let below = SmoothOptions { only_below: Some(30.0), ..optimal(vec![("min-angle".into(), 1.0)], 4) };
    run(&mut good, &below, &mut digest);
    // The baselines: Laplacian and smart Laplacian sweeps, planar and tetrahedral.
    for mut mesh in [perturbed_square(30_000, 0.3, 131), perturbed_cube(20_000, 0.2, 137)] {
        let measure = Measure::default_for_dim(mesh.dim());
        let mut lap = mesh.clone();
        for _ in 0..40 {
            laplace_sweep(&mut lap);
        }
        for _ in 0..3 {
            smart_laplace_sweep(&mut mesh, measure, None);
        }
        lap.coords().iter().chain(mesh.coords()).for_each(|&x| digest.add(x));
    }
    // Single placements, both solvers, every criterion.
    let mut rng = SplitMix64(2027);
    for k in 4..=12 {
        for _ in 0..150 {
            let m = fan(k, &mut rng);
            let spec = Spec::parse(&[("min-angle".into(), 1.0)], &m).expect("spec");
            let p = place_vertex(&m, 0, &spec, 1).expect("placement");
            [p.x[0], p.x[1], p.t].into_iter().for_each(|x| digest.add(x));
        }
    }
    let fans: Vec<Mesh> = (0..150).map(|_| fan(6, &mut rng)).collect();
    for info in catalogue().into_iter().filter(|i| i.dims.contains(&2)) {
        for m in &fans {
            let spec = Spec::parse(&[(info.name.to_string(), 1.0)], m).expect("spec");
            let p = place_vertex(m, 0, &spec, 1).expect("placement");
            [p.x[0], p.x[1], p.t].into_iter().for_each(|x| digest.add(x));
            if info.quasi_convex {
                let prog = star_program(m, 0, &spec).expect("program");
                for solver in [Solver::LpType, Solver::Descent] {
                    digest.add(solve_star(&prog, &PlaceOptions { solver, seed: 1 }).t);
                }
            }
        }
    }
    println!("digest {:016x}", digest.0);
}
