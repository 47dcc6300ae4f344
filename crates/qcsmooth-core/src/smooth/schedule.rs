//! Visiting orders of the sweep drivers.
//!
//! Optimal placement is Gauss-Seidel: each vertex sees its neighbours' latest positions. The
//! drivers visit the worst stars first: the vertices that decide the mesh's worst quality move
//! while their neighbours can still follow, and the combined method and `only_below` select by
//! the same ranking.
//!
//! Only the head of a sweep is strictly worst first ([`sweep_order`]): the worst
//! [`WORST_FIRST_HEAD`] of the visited vertices, in ranking order, then the rest of the visited
//! vertices in increasing id. Past the head the order hardly matters for the mesh's worst
//! quality, but a ranking order visits the mesh in random memory order, and on large meshes
//! every placement then waits on cache misses. Measured with `bench_sweeps optimal tri N S`
//! (min-angle, the benchmark's perturbed grids; 10^4 / 10^5 / 10^6 vertices; plain release
//! build):
//!
//! | order | after 1 sweep | after 12 sweeps | median sweep at 10^6 (x Laplace) |
//! |---|---|---|---|
//! | 5% head, then by id | 14.38 / 13.04 / 12.14 | 40.49 / 39.10 / 38.38 | 1.27, 1.62 s (52.8x, 61.5x) |
//! | fully worst first | 18.10 / 15.28 / 14.74 | 39.41 / 38.61 / 38.03 | 2.82, 2.65 s (108.5x, 109.4x) |
//! | by id (after the single worst) | 14.38 / 10.96 / 9.96 | 40.84 / 39.03 / 38.39 | 1.36, 1.41 s (53.0x, 56.6x) |
//!
//! (minimum angles in degrees; two runs at 10^6, in turn, with their paired Laplacian ratios).
//! No order dominates. Fully worst first is best after one sweep but last after 12 and
//! twice as slow on large meshes. The head gains about two degrees on the first sweep of the
//! large meshes over plain id order (which matters to short runs and to `combined`) at no
//! measurable cost in time, while after 12 sweeps id order is ahead by 0.35 degrees at 10^4
//! and the two are level at 10^5 and 10^6. On 10 x 10 jittered grids
//! (`examples/schedule_order.rs`, four seeds, 20 sweeps, every vertex placed by
//! `place_vertex`) the minimum angle reached is 44.29, 43.55, 43.77, 43.34 degrees with the
//! sweep order, 43.37, 43.36, 43.22, 41.44 fully worst first and 43.35, 43.93, 43.56, 43.22 by
//! id; for aspect ratio, Bank–Smith and edge length no order dominates.
//!
//! Both parts are deterministic: the head by decreasing star badness, ties broken by
//! increasing vertex id; the rest by vertex id.
//!
//! (The table above measured the serial Gauss–Seidel driver.) The sweeps now go colour by
//! colour, [`super::colour`]: the head's colours first, each colour's vertices at once, the
//! colours by their worst star, then the rest's colours; then [`WORST_PASSES`] short passes
//! over the worst [`WORST_PASS_FRACTION`] of the visited stars, each ranked anew
//! (`super::Ctx::sweep_steps`): a colour step moves the worst vertices of one colour before
//! their neighbours of later colours, and the passes let those answer. Against serial
//! Gauss–Seidel sweeps in the order above (`examples/schedule_quality.rs`: ten seeds each of
//! perturbed squares of 2,500 and 10,000 vertices, `min-angle`, and perturbed cubes of 1,000
//! and 4,096 vertices, `min-mean-ratio`; the mean difference of the worst, coloured less
//! serial, and the meshes where the coloured sweeps are ahead):
//!
//! | passes after each sweep | tri 2,500, 4 / 12 sweeps | tri 10,000, 4 / 12 | tet, 4 / 12 (both sizes) |
//! |---|---|---|---|
//! | none | −0.44° (1/6), −0.91° (1/6) | +0.70° (6/6), −1.13° (0/6) | +0.05 to +0.06, +0.01 to +0.04 (all) |
//! | one over the worst 5% | +0.91° (8/10), −0.52° (1/10) | +1.62° (10/10), −0.04° (4/10) | +0.08, +0.01 to +0.04 (all) |
//! | three over the worst 2% | +1.57° (10/10), −0.02° (6/10) | +2.33° (10/10), +0.40° (6/10) | +0.08 to +0.09, +0.01 to +0.04 (all) |
//! | two over the worst 20% | +2.26° (6/6), +0.50° (4/6) | +2.62° (6/6), +0.47° (4/6) | +0.10, +0.02 to +0.04 (all) |
//!
//! (the first and last rows over six seeds; on perturbed quad squares the coloured sweeps are
//! ahead in every row, by 0.5° to 2.6° with one pass and 0.7° to 3.2° with three). Three passes of 2% visit 6% more stars per sweep,
//! against 5% for the single pass they replace, and bring the coloured sweeps level with or
//! ahead of serial Gauss–Seidel on every size; two passes of 20% are better still but cost 40%
//! more visits. The mean ratio is dimensionless (1 for the regular tetrahedron).

use std::cmp::Ordering;

use crate::criteria::{star_badness, Spec};
use crate::mesh::Mesh;

/// Fraction of a sweep's visits (at least one) made strictly worst star first; see the
/// module docs.
pub const WORST_FIRST_HEAD: f64 = 0.05;

/// Passes over the worst stars after each coloured sweep, each ranked anew; see the module
/// docs.
pub const WORST_PASSES: usize = 3;

/// Fraction of a sweep's visits (at least one) that each of the [`WORST_PASSES`] revisits.
pub const WORST_PASS_FRACTION: f64 = 0.02;

/// Star badness of each candidate vertex, paired with the vertex.
pub fn star_worsts(mesh: &Mesh, spec: &Spec, candidates: &[usize]) -> Vec<(usize, f64)> {
    candidates.iter().map(|&v| (v, star_badness(mesh, v, None, spec))).collect()
}

/// The ranking: worse stars first, ties by increasing vertex id.
fn ranking(a: &(usize, f64), b: &(usize, f64)) -> Ordering {
    b.1.total_cmp(&a.1).then(a.0.cmp(&b.0))
}

/// Puts a sweep's visiting order in the first `n_visit` entries of `scored` (`(vertex,
/// badness)` pairs, `n_visit` at most their number): the `n_visit` worst stars, of which the
/// worst [`WORST_FIRST_HEAD`] (at least one) come first in ranking order and the others
/// follow by increasing vertex id (see the module docs). The entries past `n_visit` are left
/// in some order.
///
/// Linear time when `scored` is already in increasing vertex id (as the drivers build it):
/// the two cuts are found by selection and the tail keeps the input's order; any other input
/// is first sorted by id.
pub fn sweep_order(scored: &mut [(usize, f64)], n_visit: usize) {
    let n_visit = n_visit.min(scored.len());
    if n_visit == 0 {
        return;
    }
    if !scored.windows(2).all(|w| w[0].0 < w[1].0) {
        scored.sort_unstable_by_key(|e| e.0);
    }
    let head_n = fraction_count(n_visit, WORST_FIRST_HEAD);
    // The last visited entry and the last entry of the head, in ranking order.
    let mut ranked = scored.to_vec();
    let visit_cut = if n_visit < ranked.len() {
        *ranked.select_nth_unstable_by(n_visit - 1, ranking).1
    } else {
        (usize::MAX, f64::NEG_INFINITY)
    };
    let head = &mut ranked[..n_visit];
    if head_n < n_visit {
        head.select_nth_unstable_by(head_n - 1, ranking);
    }
    let head = &mut head[..head_n];
    head.sort_unstable_by(ranking);
    let head_cut = head[head_n - 1];
    // The head, then the other visited entries in the input's (id) order, then the rest.
    let visited = |e: &(usize, f64)| n_visit == scored.len() || ranking(e, &visit_cut) != Ordering::Greater;
    let past_head = |e: &(usize, f64)| ranking(e, &head_cut) == Ordering::Greater;
    let mut order = Vec::with_capacity(scored.len());
    order.extend_from_slice(head);
    order.extend(scored.iter().filter(|e| past_head(e) && visited(e)));
    debug_assert_eq!(order.len(), n_visit);
    order.extend(scored.iter().filter(|e| !visited(e)));
    scored.copy_from_slice(&order);
}

/// The vertices of `scored` in a sweep's visiting order ([`sweep_order`] over all of them).
pub fn sweep_order_of(mut scored: Vec<(usize, f64)>) -> Vec<usize> {
    let n = scored.len();
    sweep_order(&mut scored, n);
    scored.into_iter().map(|(v, _)| v).collect()
}

/// How many of `n` candidates a `fraction` of them keeps: ⌈n · fraction⌉,
/// at least one (when n > 0) and at most n.
pub fn fraction_count(n: usize, fraction: f64) -> usize {
    ((n as f64 * fraction).ceil() as usize).clamp(n.min(1), n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_order_is_the_worst_head_ranked_then_the_rest_by_id() {
        // Badness decreasing with a pseudo-random permutation of the ids, with ties.
        let n = 200;
        let scored: Vec<(usize, f64)> = (0..n).map(|v| (v, ((v * 37) % 101) as f64)).collect();
        for n_visit in [0, 1, 7, 20, 41, 150, 200] {
            let mut s = scored.clone();
            sweep_order(&mut s, n_visit);
            let mut by_rank = scored.clone();
            by_rank.sort_by(ranking);
            let visit = &s[..n_visit];
            // The visited set is the n_visit worst.
            let mut set: Vec<usize> = visit.iter().map(|e| e.0).collect();
            set.sort_unstable();
            let mut want: Vec<usize> = by_rank[..n_visit].iter().map(|e| e.0).collect();
            want.sort_unstable();
            assert_eq!(set, want, "n_visit {n_visit}");
            if n_visit == 0 {
                continue;
            }
            let head = fraction_count(n_visit, WORST_FIRST_HEAD);
            assert!(head >= 1 && head <= n_visit);
            assert_eq!(&visit[..head], &by_rank[..head], "head of {n_visit}");
            assert!(visit[head..].windows(2).all(|w| w[0].0 < w[1].0), "tail of {n_visit} not by id");
        }
        assert_eq!(sweep_order_of(scored.clone()).len(), n);
        // Input in another order: the same visiting order.
        let mut shuffled: Vec<(usize, f64)> = (0..n).map(|k| scored[(k * 73) % n]).collect();
        assert_ne!(shuffled, scored);
        let mut s = scored.clone();
        sweep_order(&mut s, 41);
        sweep_order(&mut shuffled, 41);
        assert_eq!(&s[..41], &shuffled[..41]);
    }
}
