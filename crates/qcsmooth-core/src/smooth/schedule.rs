//! Visiting orders of the sweep drivers.
//!
//! Optimal placement is Gauss-Seidel: each vertex sees its neighbours' latest positions. The
//! drivers visit the worst stars first: the vertices that decide the mesh's worst quality move
//! while their neighbours can still follow, and the combined method and `only_below` select by
//! the same ranking. Measured on 10 x 10 jittered grids (`examples/schedule_order.rs`): for
//! `min-angle` worst-first reaches a higher minimum angle after 3 sweeps on 3 of 4 meshes
//! (36.7, 33.4, 35.4, 36.3 degrees against 32.8, 34.8, 33.4, 33.0 in increasing id order) and
//! ends level after 20 sweeps (within 1 degree either way); for aspect ratio, Bank–Smith and
//! edge length neither order dominates. The order is deterministic: by decreasing star badness,
//! ties broken by increasing vertex id.

use crate::criteria::{star_badness, Spec};
use crate::mesh::Mesh;

/// Star badness of each candidate vertex, paired with the vertex.
pub fn star_worsts(mesh: &Mesh, spec: &Spec, candidates: &[usize]) -> Vec<(usize, f64)> {
    candidates.iter().map(|&v| (v, star_badness(mesh, v, None, spec))).collect()
}

/// Sorts `(vertex, badness)` pairs worst first, ties by vertex id, in place.
pub fn sort_worst_first(scored: &mut [(usize, f64)]) {
    scored.sort_unstable_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
}

/// Sorts `(vertex, badness)` pairs worst first (ties by vertex id) and returns the vertices.
pub fn worst_first(mut scored: Vec<(usize, f64)>) -> Vec<usize> {
    sort_worst_first(&mut scored);
    scored.into_iter().map(|(v, _)| v).collect()
}

/// How many of `n` candidates [`worst_fraction`] keeps for `fraction`: ⌈n · fraction⌉,
/// at least one (when n > 0) and at most n.
pub fn fraction_count(n: usize, fraction: f64) -> usize {
    ((n as f64 * fraction).ceil() as usize).clamp(n.min(1), n)
}

/// The `fraction` (at least one) of `scored` with the largest badness, worst first.
pub fn worst_fraction(scored: Vec<(usize, f64)>, fraction: f64) -> Vec<usize> {
    let keep = fraction_count(scored.len(), fraction);
    let mut order = worst_first(scored);
    order.truncate(keep);
    order
}
