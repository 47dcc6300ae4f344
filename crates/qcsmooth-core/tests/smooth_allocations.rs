//! The sweeps make no heap allocation per vertex: a smoothing run on a mesh eight times larger
//! allocates about as often as on the small one (per-run and per-sweep buffers, the growth of a
//! few vectors, but nothing per placement), for every method on triangles and tetrahedra, the
//! optimal and combined methods on quad and mixed meshes, fixed and sliding boundaries, and
//! the circle, lifted (`max-angle`), dedicated volume-length, general and local criteria, and
//! the Weber placements of `min-total-edge-length`, and the curved boundary vertices under a
//! surface tolerance.
//! Counted by `stats_alloc`'s instrumented system allocator (this test binary only; every
//! thread's allocations count).

use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::sync::Mutex;

use qcsmooth_core::mesh::generate::{
    bulged_cube, bulged_square, perturbed_cube, perturbed_quad_square, perturbed_square,
};
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::{smooth, SweepStats};
use qcsmooth_core::Mesh;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// The counts are process-wide: one test at a time (the tests of this binary run on parallel
/// threads, and one's mesh building would count in another's runs).
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

#[derive(Clone, Copy, Debug)]
enum Kind {
    Triangles,
    Quads,
    Mixed,
    Tetrahedra,
    /// Triangles and tetrahedra with a curved (bulged) top side, smoothed under a surface
    /// tolerance.
    BulgedTriangles,
    BulgedTetrahedra,
}

/// A mesh of `kind` with about `n` vertices per unit of `scale` (the side grows with it).
fn mesh_of(kind: Kind, scale: usize) -> Mesh {
    match kind {
        Kind::Triangles => perturbed_square(400 * scale, 0.3, 3),
        Kind::Tetrahedra => perturbed_cube(200 * scale, 0.25, 3),
        // (Thin enough that the curved side's vertices are a good share of the visits.)
        Kind::BulgedTriangles => bulged_square((20.0 * (scale as f64).sqrt()) as usize, 0.1, 3),
        Kind::BulgedTetrahedra => bulged_cube((6.0 * (scale as f64).cbrt()) as usize, 0.1, 3),
        Kind::Quads | Kind::Mixed => {
            let n = (20.0 * (scale as f64).sqrt()) as usize;
            perturbed_quad_square(n, matches!(kind, Kind::Mixed), 0.3, 5)
        }
    }
}

/// Allocations of one run and the vertex visits it made (placements tried, every sweep).
fn count(mesh: &Mesh, opts: &SmoothOptions) -> (usize, usize) {
    let mut m = mesh.clone();
    let region = Region::new(GLOBAL);
    let rep = smooth(&mut m, opts, &mut |_: &SweepStats| true).unwrap();
    let c = region.change();
    let n = c.allocations + c.reallocations;
    let visits = rep.sweeps.iter().map(|s| s.visited).sum::<usize>();
    (n, visits)
}

/// The extra allocations of the large run over the small one, per extra vertex visit, are
/// far below one: a per-placement allocation would make them at least one, while the
/// per-sweep buffers, the growth of a few vectors and the per-wave bookkeeping of the coloured
/// sweeps (whose waves grow with the mesh's side) stay below a tenth.
fn check(kind: Kind, method: Method, criterion: &str, boundary: Boundary) {
    check_on(kind, method, criterion, boundary, false)
}

/// [`check`] with every interior vertex held: only boundary vertices move (they slide, or
/// leave a curved side under the surface tolerance), so each of their placements counts in
/// full rather than diluted among the interior ones.
fn check_boundary(kind: Kind, method: Method, criterion: &str) {
    check_on(kind, method, criterion, Boundary::Slide, true)
}

fn check_on(kind: Kind, method: Method, criterion: &str, boundary: Boundary, hold_interior: bool) {
    let opts = SmoothOptions {
        method,
        sweeps: 3,
        tol: 0.0,
        criterion: vec![(criterion.to_string(), 1.0)],
        boundary,
        surface_tolerance: matches!(kind, Kind::BulgedTriangles | Kind::BulgedTetrahedra).then_some(0.1),
        threads: 1,
        ..Default::default()
    };
    let mesh = |scale| {
        let mut m = mesh_of(kind, scale);
        if hold_interior {
            for v in 0..m.n_vertices() {
                if !m.is_boundary(v) {
                    m.fix_vertex(v);
                }
            }
        }
        m
    };
    // (The boundary grows more slowly than the mesh: a larger one for as many more visits.)
    let (a1, v1) = count(&mesh(1), &opts);
    let (a8, v8) = count(&mesh(if hold_interior { 27 } else { 8 }), &opts);
    let grows = 4;
    assert!(v8 > grows * v1, "{kind:?}: the large run visits {v8} vertices, the small one {v1}");
    let per_visit = a8.saturating_sub(a1) as f64 / (v8 - v1) as f64;
    // (With the interior held the runs visit few vertices, and the growth of the per-run
    // buffers comes to about a tenth of a visit: 0.04 to 0.11 measured.)
    let bound = if hold_interior { 0.25 } else { 0.1 };
    assert!(
        per_visit < bound,
        "{kind:?} {method:?} {criterion} {boundary:?} (interior held: {hold_interior}): {a1} \
         allocations for {v1} visits, {a8} for {v8}: {per_visit:.3} per extra visit"
    );
}

#[test]
fn planar_sweeps_do_not_allocate_per_vertex() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for method in [Method::Laplace, Method::SmartLaplace, Method::Optimal, Method::Combined] {
        check(Kind::Triangles, method, "min-angle", Boundary::Fixed);
    }
    // (min-altitude: the general driver.)
    for crit in ["min-area", "max-angle", "min-altitude"] {
        check(Kind::Triangles, Method::Optimal, crit, Boundary::Fixed);
    }
    check(Kind::Triangles, Method::Optimal, "min-angle", Boundary::Slide);
}

#[test]
fn quad_and_mixed_sweeps_do_not_allocate_per_vertex() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for kind in [Kind::Quads, Kind::Mixed] {
        check(kind, Method::Optimal, "min-angle", Boundary::Fixed);
        check(kind, Method::Combined, "min-angle", Boundary::Slide);
        // (The inradius's descent, the lifted max-angle.)
        check(kind, Method::Optimal, "min-inradius", Boundary::Fixed);
        check(kind, Method::Optimal, "max-angle", Boundary::Fixed);
    }
}

#[test]
fn tetrahedral_sweeps_do_not_allocate_per_vertex() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for method in [Method::SmartLaplace, Method::Optimal, Method::Combined] {
        check(Kind::Tetrahedra, method, "min-mean-ratio", Boundary::Fixed);
    }
    // (min-altitude: some solves take the fallbacks of an uncertified one.)
    for crit in ["min-solid-angle", "min-dihedral", "max-edge", "min-altitude"] {
        check(Kind::Tetrahedra, Method::Optimal, crit, Boundary::Fixed);
    }
    check(Kind::Tetrahedra, Method::Optimal, "min-mean-ratio", Boundary::Slide);
}

#[test]
fn total_edge_length_sweeps_do_not_allocate_per_vertex() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for kind in [Kind::Triangles, Kind::Tetrahedra] {
        check(kind, Method::Optimal, "min-total-edge-length", Boundary::Fixed);
    }
}

/// Sliding boundary vertices, every solver: the circle solver and the general driver on
/// triangles (`min-area`), the lifted one (`max-angle`), the dedicated volume-length solver on
/// tetrahedra, the general driver (`max-edge`, `min-solid-angle`), the local descent
/// (`min-dihedral`); on quads and mixed meshes the general driver, the exact search on the
/// line of the lifted `max-angle` and the inradius's descent.
#[test]
fn boundary_slides_do_not_allocate_per_vertex() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for crit in ["min-angle", "min-area", "max-angle"] {
        check_boundary(Kind::Triangles, Method::Optimal, crit);
    }
    for kind in [Kind::Quads, Kind::Mixed] {
        for crit in ["min-angle", "min-area", "max-edge", "max-angle", "min-inradius"] {
            check_boundary(kind, Method::Optimal, crit);
        }
    }
    for crit in ["min-mean-ratio", "max-edge", "min-solid-angle", "min-dihedral"] {
        check_boundary(Kind::Tetrahedra, Method::Optimal, crit);
    }
}

/// Curved boundary vertices under a surface tolerance (and the flat sides' slides): the
/// circle solver, the general driver and the lifted solver on triangles, the dedicated
/// volume-length solver, the general driver and a local criterion (whose uncertified solves
/// take the fallbacks) on tetrahedra.
#[test]
fn curved_boundary_sweeps_do_not_allocate_per_vertex() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    for crit in ["min-angle", "min-area", "max-angle"] {
        check_boundary(Kind::BulgedTriangles, Method::Optimal, crit);
    }
    for crit in ["min-mean-ratio", "max-edge", "min-solid-angle", "min-dihedral"] {
        check_boundary(Kind::BulgedTetrahedra, Method::Optimal, crit);
    }
}
