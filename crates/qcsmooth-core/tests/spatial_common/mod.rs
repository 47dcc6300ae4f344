//! Shared helpers of the spatial (tetrahedral) tests: random star-shaped polyhedra around one
//! free vertex, and the spatial criteria.
#![allow(dead_code)]

use qcsmooth_core::criteria::Criterion;
use qcsmooth_core::Mesh;

#[path = "../criteria_common/mod.rs"]
mod criteria_common;
/// The tests' small deterministic generator (splitmix64).
pub use criteria_common::Rng;

/// A star-shaped polyhedron around free vertex 0 (see `mesh::generate::icosahedral_star`).
pub fn star(rng: &mut Rng, fine: bool, thin: bool) -> Mesh {
    qcsmooth_core::mesh::generate::icosahedral_star(rng.next(), fine, thin)
}

/// The quasi-convex criteria of tetrahedral meshes (the local ones, `min-dihedral` and the
/// like, have their own tests: `criteria_local.rs`).
pub fn spatial_criteria() -> Vec<Criterion> {
    // (`min-total-edge-length` is convex but a sum, no max-type program: tests/criteria_weber.rs)
    Criterion::for_dim(3).filter(|&c| c.quasi_convex() && c != Criterion::MinTotalEdgeLength).collect()
}

/// The local (not quasi-convex) criteria of tetrahedral meshes.
pub fn local_criteria() -> Vec<Criterion> {
    Criterion::for_dim(3).filter(|c| !c.quasi_convex()).collect()
}

/// Whether the criterion's mesh-level badness takes every vertex / ridge while its pieces
/// take the moving vertex's (see `criteria::spatial`).
pub fn external(c: Criterion) -> bool {
    matches!(
        c,
        Criterion::MaxExternalAltitude
            | Criterion::MinExternalDihedral
            | Criterion::MaxExternalDihedral
            | Criterion::MinInteriorSolidAngle
    )
}
