//! The coloured sweeps give the same output, bit for bit, for any number of threads: random
//! meshes of every kind, every method, run with 1, 2, 3 and 8 threads; plus the serial
//! drivers' guarantees on the parallel runs (nothing inverts, the worst never drops).

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use qcsmooth_core::criteria::Spec;
use qcsmooth_core::mesh::generate::{
    bulged_cube, bulged_square, grid_boundary, kuhn_grid, perturb_points, perturbed_cube,
    perturbed_quad_square, perturbed_square,
};
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::colour::colour_vertices;
use qcsmooth_core::smooth::optimal::mesh_worst;
use qcsmooth_core::smooth::{smooth, SmoothReport, SweepStats};
use qcsmooth_core::{CellKind, Mesh};

fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// The mesh kinds of the test.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Triangles,
    Quads,
    Mixed,
    Tetrahedra,
    Simplex4,
}

fn mesh_of(kind: Kind, seed: u64, amount: f64) -> Mesh {
    match kind {
        Kind::Triangles => perturbed_square(150, amount, seed),
        Kind::Quads | Kind::Mixed => perturbed_quad_square(9, matches!(kind, Kind::Mixed), amount, seed),
        Kind::Tetrahedra => perturbed_cube(180, amount, seed),
        Kind::Simplex4 => {
            let (mut c, t) = kuhn_grid(4, 3);
            perturb_points(&mut c, 4, &t, &grid_boundary(4, 3), amount, seed);
            Mesh::build(4, c, &[(CellKind::Simplex4, &t)], &BuildOptions::default()).unwrap().0
        }
    }
}

fn run(mesh: &Mesh, opts: &SmoothOptions, threads: usize) -> (Mesh, SmoothReport) {
    let mut m = mesh.clone();
    let o = SmoothOptions { threads, ..opts.clone() };
    let rep = smooth(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    (m, rep)
}

fn bits(m: &Mesh) -> Vec<u64> {
    m.coords().iter().map(|x| x.to_bits()).collect()
}

/// Runs `opts` with 1, 2, 3 and 8 threads and checks that the outputs are the same bytes and
/// the reports the same; returns the one-thread run.
fn same_for_every_thread_count(mesh: &Mesh, opts: &SmoothOptions) -> (Mesh, SmoothReport) {
    let (m1, r1) = run(mesh, opts, 1);
    for t in [2, 3, 8] {
        let (mt, rt) = run(mesh, opts, t);
        assert_eq!(
            bits(&m1),
            bits(&mt),
            "{:?} / {:?}: {t} threads move vertices elsewhere",
            opts.method,
            opts.criterion
        );
        assert_eq!(r1, rt, "{t} threads: another report");
    }
    (m1, r1)
}

fn methods() -> [Method; 4] {
    [Method::Laplace, Method::SmartLaplace, Method::Optimal, Method::Combined]
}

fn kinds() -> impl Strategy<Value = Kind> {
    prop_oneof![
        Just(Kind::Triangles),
        Just(Kind::Quads),
        Just(Kind::Mixed),
        Just(Kind::Tetrahedra),
        Just(Kind::Simplex4)
    ]
}

proptest! {
    #![proptest_config(config(10, 0x7472_6561_6473))]
    #[test]
    fn every_thread_count_gives_the_same_bytes(kind in kinds(), seed in 0u64..1000, amount in 0.1f64..0.4, slide in any::<bool>()) {
        let mesh = mesh_of(kind, seed, amount);
        for method in methods() {
            let boundary = if slide { Boundary::Slide } else { Boundary::Fixed };
            let opts = SmoothOptions { method, sweeps: 3, tol: 0.0, boundary, ..Default::default() };
            let (out, rep) = same_for_every_thread_count(&mesh, &opts);
            if matches!(method, Method::Optimal | Method::Combined) {
                // The serial drivers' guarantees: every cell valid, the worst never drops.
                prop_assert!((0..out.n_cells()).all(|c| cell_validity(&out, c) == Validity::Valid), "{kind:?} {method:?}: a cell inverted");
                let spec = Spec::parse(&[], &mesh).unwrap();
                let (before, after) = (mesh_worst(&mesh, &spec), mesh_worst(&out, &spec));
                let better = if spec.higher_is_better() { after >= before } else { after <= before };
                prop_assert!(better, "{kind:?} {method:?}: worst {before} -> {after}");
                prop_assert!(!rep.sweeps.is_empty());
            }
        }
    }
}

#[test]
fn other_criteria_and_options_are_thread_independent_too() {
    let tets = perturbed_cube(200, 0.3, 5);
    let tris = perturbed_square(200, 0.3, 6);
    let crit = |names: &[(&str, f64)]| names.iter().map(|(n, w)| (n.to_string(), *w)).collect::<Vec<_>>();
    let cases = [
        (&tets, crit(&[("min-dihedral", 1.0)]), None),
        (&tets, crit(&[("min-total-edge-length", 1.0)]), None),
        (&tets, crit(&[("min-mean-ratio", 1.0), ("max-edge", 0.5)]), Some(0.3)),
        (&tris, crit(&[("max-angle", 1.0)]), None),
        (&tris, crit(&[("min-angle", 1.0)]), Some(35.0)),
        (&tris, crit(&[("min-total-edge-length", 1.0)]), None),
    ];
    for (mesh, criterion, only_below) in cases {
        for method in [Method::Optimal, Method::Combined] {
            let opts = SmoothOptions {
                method,
                criterion: criterion.clone(),
                sweeps: 2,
                only_below,
                boundary: Boundary::Slide,
                ..Default::default()
            };
            same_for_every_thread_count(mesh, &opts);
        }
    }
}

/// Meshes of several blocks of the parallel waves (2048 vertex ids each; the meshes above fit
/// in one), where a wave holds the vertices of several steps, each in its own block.
#[test]
fn meshes_of_several_wave_blocks_are_thread_independent_too() {
    let tris = perturbed_square(7000, 0.35, 3);
    let tets = perturbed_cube(4500, 0.3, 4);
    for (mesh, method, sweeps, boundary) in [
        (&tris, Method::Optimal, 3, Boundary::Slide),
        (&tris, Method::Combined, 3, Boundary::Fixed),
        (&tets, Method::Optimal, 2, Boundary::Slide),
    ] {
        let opts = SmoothOptions { method, sweeps, tol: 0.0, boundary, ..Default::default() };
        let (_, rep) = same_for_every_thread_count(mesh, &opts);
        assert!(rep.sweeps.iter().all(|s| s.moved > 0), "{method:?}: a sweep moved nothing");
    }
}

/// Curved boundary vertices under a surface tolerance (their placements warm-started from
/// their last bounded solve in tetrahedra) give the same bytes on any number of threads.
#[test]
fn curved_boundaries_are_thread_independent_too() {
    let tets = bulged_cube(6, 0.12, 5);
    let tris = bulged_square(16, 0.2, 5);
    for mesh in [&tets, &tris] {
        let opts = SmoothOptions {
            method: Method::Optimal,
            sweeps: 3,
            tol: 0.0,
            boundary: Boundary::Slide,
            surface_tolerance: Some(0.1),
            ..Default::default()
        };
        let (out, rep) = same_for_every_thread_count(mesh, &opts);
        let d = rep.domain.expect("a surface tolerance reports the domain");
        assert!(d.curved_vertices > 0 && d.max_surface_distance > 0.0, "no curved vertex moved");
        assert!((0..out.n_cells()).all(|c| cell_validity(&out, c) == Validity::Valid));
    }
}

#[test]
fn the_default_colouring_is_proper_on_every_kind() {
    for kind in [Kind::Triangles, Kind::Quads, Kind::Mixed, Kind::Tetrahedra, Kind::Simplex4] {
        let m = mesh_of(kind, 3, 0.2);
        let c = colour_vertices(&m, None);
        assert!(c.is_proper(&m), "{kind:?}");
        // Far fewer colours than vertices: the steps have work to share.
        assert!(
            c.n_colours * 4 < m.n_vertices(),
            "{kind:?}: {} colours for {} vertices",
            c.n_colours,
            m.n_vertices()
        );
    }
}

/// A thread count above `MAX_THREADS` is refused with an option error before any thread is
/// started (a run on a tiny mesh once spent minutes starting 100,000 threads), by every
/// method, and the mesh is left as it was.
#[test]
fn absurd_thread_counts_are_refused() {
    use qcsmooth_core::options::MAX_THREADS;
    let mesh = perturbed_square(40, 0.3, 5);
    for method in [Method::Laplace, Method::SmartLaplace, Method::Optimal, Method::Combined] {
        for threads in [MAX_THREADS + 1, 100_000, usize::MAX] {
            let mut m = mesh.clone();
            let opts = SmoothOptions { method, threads, ..SmoothOptions::default() };
            let err = smooth(&mut m, &opts, &mut |_: &SweepStats| true).unwrap_err();
            assert!(
                matches!(err, qcsmooth_core::Error::InvalidOption(ref s) if s.contains("threads")),
                "{method:?} {threads}: {err}"
            );
            assert_eq!(m.coords(), mesh.coords());
        }
    }
    let mut m = mesh.clone();
    let opts =
        SmoothOptions { method: Method::Optimal, threads: MAX_THREADS.min(4), ..SmoothOptions::default() };
    smooth(&mut m, &opts, &mut |_: &SweepStats| true).unwrap();
}
