//! Shared helpers of the spatial (tetrahedral) tests: random star-shaped polyhedra around one
//! free vertex, and the spatial criteria.
#![allow(dead_code)]

use qcsmooth_core::criteria::Criterion;
use qcsmooth_core::Mesh;

/// Small deterministic generator (splitmix64).
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn unif(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A star-shaped polyhedron around free vertex 0 (see `mesh::generate::icosahedral_star`).
pub fn star(rng: &mut Rng, fine: bool, thin: bool) -> Mesh {
    qcsmooth_core::mesh::generate::icosahedral_star(rng.next(), fine, thin)
}

/// The criteria of tetrahedral meshes.
pub fn spatial_criteria() -> Vec<Criterion> {
    Criterion::for_dim(3).collect()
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
