//! Visiting orders of the sweep drivers.
//!
//! Optimal placement is Gauss-Seidel: each vertex sees its neighbours' latest positions. Visiting
//! the worst stars first lets the vertices that decide the mesh's worst quality move while their
//! neighbours are still free to follow, which in practice raises the worst quality in fewer
//! sweeps than increasing id order (GRUMMP and Freitag–Ollivier-Gooch likewise concentrate the
//! optimisation on the worst elements). The order is deterministic: by decreasing star badness,
//! ties broken by increasing vertex id.

use crate::criteria::{star_badness, Spec};
use crate::mesh::Mesh;

/// Star badness of each candidate vertex, paired with the vertex.
pub fn star_worsts(mesh: &Mesh, spec: &Spec, candidates: &[usize]) -> Vec<(usize, f64)> {
    candidates.iter().map(|&v| (v, star_badness(mesh, v, None, spec))).collect()
}

/// Sorts `(vertex, badness)` pairs worst first (ties by vertex id) and returns the vertices.
pub fn worst_first(mut scored: Vec<(usize, f64)>) -> Vec<usize> {
    scored.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    scored.into_iter().map(|(v, _)| v).collect()
}

/// The `fraction` (at least one) of `scored` with the largest badness, worst first.
pub fn worst_fraction(scored: Vec<(usize, f64)>, fraction: f64) -> Vec<usize> {
    let n = scored.len();
    let keep = ((n as f64 * fraction).ceil() as usize).clamp(n.min(1), n);
    let mut order = worst_first(scored);
    order.truncate(keep);
    order
}
