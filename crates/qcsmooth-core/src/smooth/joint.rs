//! Joint steps: the free vertices around the worst cells move together.
//!
//! Optimal sweeps move one vertex at a time, each to its own star's optimum. They can stall
//! where every vertex sits at its star's optimum and the worst cells depend on several of
//! them: no single vertex can lift those cells, but a joint move can (on a perturbed structured
//! quad grid the sweeps stop near 88° while the grid of 90° corners is an optimum of every
//! star). A joint step takes the free vertices of the worst cells and of their neighbours
//! (the cluster), and minimises a smooth maximum of the pieces of every cell around them by
//! limited-memory BFGS:
//!
//! F_s(X) = m + ln(Σ_j exp(s (b_j(X) − m))) / s,  m = max_j b_j(X),
//!
//! which lies between the worst piece and the worst plus ln(n)/s. The pieces b_j are the
//! cell's corners for the planar corner criteria (`min-angle`, `max-angle`,
//! `min-scaled-jacobian`: each corner's term of the cell's badness, with its gradient in
//! closed form) and the cell's badness for every other criterion and element kind (gradient
//! by central differences). The sharpness s grows
//! over a few stages, each started where the previous one ended. The best configuration met
//! whose exact badness ([`crate::criteria::cell_badness`]: exact validity, strict convexity
//! of quads) has a lower worst over the cells it changes than before, every one of them
//! keeping a clearance (its smallest altitude; for quads, corner to edge and diagonal lines)
//! of at least [`KERNEL_MARGIN`] of its reference length, or its clearance before if smaller,
//! as a placement keeps its vertex inside its kernel, is kept; otherwise
//! nothing moves, and the step is tried again with `GROWTH` times as many seed cells, up to
//! every cell or `MAX_CLUSTER` vertices (`MAX_CLUSTER_DIFFERENCES` where gradients are
//! differences). So a joint step never inverts an element and never
//! lowers the mesh's worst quality, like a placement; unlike one, it may lower the worst of a
//! vertex's star while the cluster's worst rises.
//!
//! The seeds are the worst 10% of the judged cells (at least 32): a mesh's trapped cells are
//! spread over it, and a cluster that holds most of them lifts them together (on a perturbed
//! gmsh L-shape of 1,200 quads, five steps seeded by the worst 2% reach 87.7°, by the worst
//! 10% 89.0°, by all cells 90.0° in 2.5 times the time).

use std::collections::HashMap;

use super::partition::{kth_key, rank_key, Collective, Partition, SingleProcess};
use crate::criteria::{cell_badness, Criterion, Spec, KERNEL_MARGIN};
use crate::error::Result;
use crate::mesh::{CellKind, Mesh};

/// How many of the worst cells seed a cluster: this share of the judged cells, at least
/// [`SEED_CELLS_MIN`].
const SEED_CELLS_SHARE: f64 = 0.1;
/// At least this many worst cells seed a cluster.
const SEED_CELLS_MIN: usize = 32;
/// At most this many vertices move in one joint step (the seeds' free vertices first, then
/// their free neighbours).
const MAX_CLUSTER: usize = 2000;
/// The same bound where some piece's gradient is taken by central differences (every
/// criterion but the planar angle ones): each gradient then costs 2 D evaluations of a cell
/// per vertex of the cell.
const MAX_CLUSTER_DIFFERENCES: usize = 400;
/// A joint step that finds no better configuration is retried with this many times more seed
/// cells, until its cluster holds every movable vertex of the worst cells' neighbourhood or
/// [`MAX_CLUSTER`] of them.
const GROWTH: usize = 4;
/// The sharpness of the smooth maximum at each stage, in badness units (shape criteria are 1
/// on the ideal element, so a change of 1/s in a piece is one unit of the smooth maximum).
const STAGES: [f64; 4] = [4.0, 16.0, 64.0, 256.0];
/// L-BFGS iterations per stage.
const ITERATIONS: usize = 60;
/// L-BFGS memory.
const HISTORY: usize = 8;
/// Central-difference step, relative to the vertex's frozen length scale.
const FD_STEP: f64 = 1e-6;
/// The first step of a stage moves the fastest-moving vertex by this much, relative to its
/// length scale.
const FIRST_STEP: f64 = 0.05;

/// An accepted joint step.
#[derive(Clone, Debug)]
pub struct JointMove {
    /// The (local) vertices that moved (increasing ids).
    pub moved: Vec<usize>,
    /// The local cells around the cluster and their new badness (increasing ids).
    pub cells: Vec<(usize, f64)>,
    /// The worst badness of the cells around the cluster before and after (over every
    /// process).
    pub worst_before: f64,
    /// See `worst_before`.
    pub worst_after: f64,
}

/// One joint step on the whole of `mesh` (module docs): `bad(c)` is cell c's current
/// badness, `movable(v)` says whether v may take part (free interior vertices). Moves the
/// cluster's vertices and returns what changed, or leaves the mesh as it was and returns
/// `None`.
pub fn joint_step(
    mesh: &mut Mesh,
    spec: &Spec,
    bad: &dyn Fn(usize) -> f64,
    movable: &dyn Fn(usize) -> bool,
) -> Option<JointMove> {
    let part = Partition::whole(mesh);
    joint_step_in(mesh, spec, bad, movable, &part, &mut SingleProcess).expect("one process does not fail")
}

/// [`joint_step`] on one piece of a distributed mesh: every process calls it with its piece,
/// and `movable` must be the owners' verdict on every local vertex. The cluster is chosen and
/// its smooth maximum minimised as on the whole mesh: every process holds the cluster's
/// coordinates, evaluates the pieces of the cells it owns into a global layout (one slot per
/// piece, filled by one process: the global sum is exact), and runs the same L-BFGS on the
/// assembled values, so the step is that of the single-process run, bit for bit. Every
/// process moves its copies of the cluster's vertices.
pub(crate) fn joint_step_in(
    mesh: &mut Mesh,
    spec: &Spec,
    bad: &dyn Fn(usize) -> f64,
    movable: &dyn Fn(usize) -> bool,
    part: &Partition,
    coll: &mut dyn Collective,
) -> Result<Option<JointMove>> {
    // Joint steps lift the mesh's worst: when a piece at its level depends on no vertex that
    // may move (a cell whose vertices are all held, a corner between held vertices), no step
    // can (the sweeps' stall is then not a trap).
    let judged = |c: usize| part.owned_cells[c] && !mesh.is_frozen_cell(c);
    let worst =
        gmax(coll, (0..mesh.n_cells()).filter(|&c| judged(c)).map(bad).fold(f64::NEG_INFINITY, f64::max))?;
    if !worst.is_finite() {
        return Ok(None);
    }
    let here =
        (0..mesh.n_cells()).filter(|&c| judged(c)).any(|c| bad(c) == worst && pinned(mesh, spec, c, movable));
    if gmax(coll, here as u8 as f64)? > 0.0 {
        return Ok(None);
    }
    let mut size = 1;
    loop {
        let Some(cl) = cluster(mesh, spec, bad, movable, part, coll, size, None)? else { return Ok(None) };
        if let Some(j) = joint_on(mesh, spec, bad, &cl, coll)? {
            return Ok(Some(j));
        }
        if cl.full {
            return Ok(None);
        }
        size *= GROWTH;
    }
}

/// The global maximum of `x`.
fn gmax(coll: &mut dyn Collective, x: f64) -> Result<f64> {
    let mut a = [x];
    coll.max_f64(&mut a)?;
    Ok(a[0])
}

/// The global sum of `xs`, each entry filled by one process (the others' are 0, so the sum is
/// exact), with −0 made +0 as such a sum does.
fn assemble(coll: &mut dyn Collective, xs: &mut [f64]) -> Result<()> {
    coll.sum_f64(xs)?;
    xs.iter_mut().for_each(|x| *x += 0.0);
    Ok(())
}

/// Does cell `c` keep its badness whatever the movable vertices do: none of its vertices
/// moves, or it is planar, its spec has only angle criteria, and a corner at its badness (to
/// rounding) has its vertex and both neighbours held?
fn pinned(mesh: &Mesh, spec: &Spec, c: usize, movable: &dyn Fn(usize) -> bool) -> bool {
    let nodes = mesh.cell(c);
    if !nodes.iter().any(|&u| movable(u as usize)) {
        return true;
    }
    let corners_only = spec.terms().iter().all(|&(t, _)| corner_criterion(t));
    if !corners_only || !matches!(mesh.kind(c), CellKind::Triangle | CellKind::Quad) {
        return false;
    }
    let mut pieces = Vec::new();
    if !cell_pieces(mesh, c, spec, &mut pieces) {
        return false;
    }
    let top = pieces.iter().map(|p| p.value).fold(f64::NEG_INFINITY, f64::max);
    let n = nodes.len();
    pieces.iter().any(|p| match p.corner {
        Some((k, _, _)) if p.value >= top - 1e-12 * (1.0 + top.abs()) => {
            ![k + n - 1, k, k + 1].iter().any(|&i| movable(nodes[i % n] as usize))
        }
        _ => false,
    })
}

/// A cluster, the same on every process: its vertices and the judged cells around them (by
/// global id), and where each is on this process.
struct ClusterData {
    /// Global ids of the cluster's vertices, increasing.
    verts: Vec<u64>,
    /// Each cluster vertex's local id here, if it is local.
    local: Vec<Option<usize>>,
    /// Their coordinates (D per vertex) and frozen length scales.
    x0: Vec<f64>,
    scale: Vec<f64>,
    /// The judged cells around them, by increasing global id.
    cells: Vec<ClusterCell>,
    /// Whether the cluster holds every judged cell's movable vertices or the most a cluster
    /// may.
    full: bool,
}

struct ClusterCell {
    /// Its local id if this process owns it.
    owned_here: Option<usize>,
    /// Each node's index in the cluster's vertices (`None`: not a cluster vertex).
    slots: Vec<Option<usize>>,
    /// Where its pieces' values and gradients start in the assembled layouts.
    value_at: usize,
    grad_at: usize,
    n_pieces: usize,
}

/// Global id to local id of this piece's vertices.
struct LocalIds<'a> {
    gid: &'a [u64],
    /// `None` when the global ids increase with the local ones (binary search).
    map: Option<HashMap<u64, usize>>,
}

impl<'a> LocalIds<'a> {
    fn new(part: &'a Partition) -> Self {
        let gid = &part.global_ids[..];
        let increasing = gid.windows(2).all(|w| w[0] < w[1]);
        let map = (!increasing).then(|| gid.iter().enumerate().map(|(v, &g)| (g, v)).collect());
        LocalIds { gid, map }
    }
    fn get(&self, g: u64) -> Option<usize> {
        match &self.map {
            Some(m) => m.get(&g).copied(),
            None => self.gid.binary_search(&g).ok(),
        }
    }
}

/// Reads the words of every process's message, in process order: each message is
/// `[n_entries, entries...]` with entries read by `entry`.
fn each_entry<'w>(words: &'w [u64], mut entry: impl FnMut(&'w [u64]) -> usize) {
    let mut at = 0;
    while at < words.len() {
        let n = words[at] as usize;
        at += 1;
        for _ in 0..n {
            at += entry(&words[at..]);
        }
    }
}

/// The cluster of a joint step of `size` (1, then [`GROWTH`] times more at each retry), the
/// same on every process; `None` when no worst cell has a movable vertex. The seeds are the
/// worst judged cells (worst first, ties by global id); their movable vertices join in that
/// order, each cell's in its node order, then the movable vertices of the cells around each
/// of them (in the order they joined, each star's cells by increasing id), until the cluster
/// has the most vertices it may. The seeds are gathered in rounds of `chunk` per process
/// (default: the vertex bound).
#[allow(clippy::too_many_arguments)]
fn cluster(
    mesh: &Mesh,
    spec: &Spec,
    bad: &dyn Fn(usize) -> f64,
    movable: &dyn Fn(usize) -> bool,
    part: &Partition,
    coll: &mut dyn Collective,
    size: usize,
    chunk: Option<usize>,
) -> Result<Option<ClusterData>> {
    let judged: Vec<usize> =
        (0..mesh.n_cells()).filter(|&c| part.owned_cells[c] && !mesh.is_frozen_cell(c)).collect();
    let mut count = [judged.len() as u64];
    coll.sum_u64(&mut count)?;
    let n_judged = count[0] as usize;
    if n_judged == 0 {
        return Ok(None);
    }
    let k = ((n_judged as f64 * SEED_CELLS_SHARE).ceil() as usize).max(SEED_CELLS_MIN).saturating_mul(size);
    let whole = k >= n_judged;
    let k = k.min(n_judged);
    // Worst first, ties by global id (a total order).
    let key = |c: usize| rank_key(bad(c), part.cell_ids[c]);
    let keys: Vec<u128> = judged.iter().map(|&c| key(c)).collect();
    let kth = kth_key(&keys, k as u64, coll)?;
    let mut seeds: Vec<(u128, usize)> =
        judged.iter().zip(&keys).filter(|&(_, &x)| x <= kth).map(|(&c, &x)| (x, c)).collect();
    seeds.sort_unstable();
    let closed_form = mesh.dim() == 2 && spec.terms().iter().all(|&(c, _)| corner_criterion(c));
    let cap = if closed_form { MAX_CLUSTER } else { MAX_CLUSTER_DIFFERENCES };
    let gid = &part.global_ids;
    let ids = LocalIds::new(part);
    let mut verts: Vec<u64> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    // A cell as words: its node count, then (global id, movable) per node.
    let cell_words = |c: usize, out: &mut Vec<u64>| {
        let nodes = mesh.cell(c);
        out.push(nodes.len() as u64);
        for &u in nodes {
            out.push(gid[u as usize]);
            out.push(movable(u as usize) as u64);
        }
    };
    // The seeds' vertices, in the seeds' global order: rounds of at most `chunk` seeds per
    // process; of the gathered ones, those up to the smallest last key of a process that has
    // more are certainly the next in the global order.
    let chunk = chunk.unwrap_or(cap).max(1);
    let mut pos = 0;
    'seeds: loop {
        let mut msg = vec![0u64];
        let sent = (seeds.len() - pos).min(chunk);
        for (i, &(x, c)) in seeds[pos..pos + sent].iter().enumerate() {
            msg.push((x >> 64) as u64);
            msg.push(x as u64);
            // Set on the batch's last seed when this process has more.
            msg.push((i + 1 == sent && pos + sent < seeds.len()) as u64);
            cell_words(c, &mut msg);
        }
        msg[0] = sent as u64;
        let words = coll.allgather_u64(&msg)?;
        // (key, more after it on its process, node words)
        let mut got: Vec<(u128, bool, &[u64])> = Vec::new();
        each_entry(&words, |w| {
            let nn = w[3] as usize;
            got.push((((w[0] as u128) << 64) | w[1] as u128, w[2] == 1, &w[4..4 + 2 * nn]));
            4 + 2 * nn
        });
        let bound = got.iter().filter(|e| e.1).map(|e| e.0).min();
        got.sort_unstable_by_key(|e| e.0);
        for &(x, _, nodes) in &got {
            if bound.is_some_and(|b| x > b) {
                break;
            }
            for pair in nodes.chunks_exact(2) {
                if verts.len() < cap && pair[1] == 1 && seen.insert(pair[0]) {
                    verts.push(pair[0]);
                }
            }
            if verts.len() >= cap {
                break 'seeds;
            }
        }
        let Some(b) = bound else { break };
        pos += seeds[pos..pos + sent].iter().filter(|e| e.0 <= b).count();
    }
    if verts.is_empty() {
        return Ok(None);
    }
    // Their neighbours: each seed vertex's owner sends its star, cell by cell.
    if verts.len() < cap {
        let mut msg = vec![0u64];
        for (i, &g) in verts.iter().enumerate() {
            let Some(v) = ids.get(g).filter(|&v| part.owned[v]) else { continue };
            msg[0] += 1;
            msg.push(i as u64);
            msg.push(mesh.cells_of(v).len() as u64);
            for &c in mesh.cells_of(v) {
                cell_words(c as usize, &mut msg);
            }
        }
        let words = coll.allgather_u64(&msg)?;
        let mut stars: Vec<(usize, Vec<(u64, bool)>)> = Vec::new();
        each_entry(&words, |w| {
            let (i, n_cells) = (w[0] as usize, w[1] as usize);
            let mut at = 2;
            let mut nodes = Vec::new();
            for _ in 0..n_cells {
                let nn = w[at] as usize;
                nodes.extend(w[at + 1..at + 1 + 2 * nn].chunks_exact(2).map(|p| (p[0], p[1] == 1)));
                at += 1 + 2 * nn;
            }
            stars.push((i, nodes));
            at
        });
        stars.sort_unstable_by_key(|s| s.0);
        for (_, nodes) in &stars {
            for &(u, mov) in nodes {
                if verts.len() < cap && mov && seen.insert(u) {
                    verts.push(u);
                }
            }
        }
    }
    let full = whole || verts.len() >= cap;
    verts.sort_unstable();
    let local: Vec<Option<usize>> = verts.iter().map(|&g| ids.get(g)).collect();
    // The judged cells around the cluster (each sent by its owner) and the cluster's
    // coordinates and scales (each vertex by its owner).
    let dim = mesh.dim();
    let mut around: Vec<usize> = local
        .iter()
        .flatten()
        .flat_map(|&v| mesh.cells_of(v).iter().map(|&c| c as usize))
        .filter(|&c| part.owned_cells[c] && !mesh.is_frozen_cell(c))
        .collect();
    around.sort_unstable();
    around.dedup();
    let mut msg = vec![around.len() as u64];
    for &c in &around {
        msg.push(part.cell_ids[c]);
        let nodes = mesh.cell(c);
        msg.push(nodes.len() as u64);
        msg.extend(nodes.iter().map(|&u| gid[u as usize]));
    }
    let words = coll.allgather_u64(&msg)?;
    // (global id, local id if this process sent it, node global ids)
    let mut cells: Vec<(u64, Option<usize>, Vec<u64>)> = Vec::new();
    each_entry(&words, |w| {
        let nn = w[1] as usize;
        cells.push((w[0], None, w[2..2 + nn].to_vec()));
        2 + nn
    });
    // `around` increases in local id, so in global id too.
    for cell in &mut cells {
        cell.1 = around.binary_search_by_key(&cell.0, |&c| part.cell_ids[c]).ok().map(|i| around[i]);
    }
    cells.sort_unstable_by_key(|c| c.0);
    let mut msg = vec![0u64];
    for (i, l) in local.iter().enumerate() {
        let Some(v) = l.filter(|&v| part.owned[v]) else { continue };
        msg[0] += 1;
        msg.push(i as u64);
        msg.extend(mesh.coords()[v * dim..v * dim + dim].iter().map(|x| x.to_bits()));
        msg.push(spec.vertex_scale(v).to_bits());
    }
    let words = coll.allgather_u64(&msg)?;
    let mut x0 = vec![0.0; verts.len() * dim];
    let mut scale = vec![0.0; verts.len()];
    each_entry(&words, |w| {
        let i = w[0] as usize;
        for r in 0..dim {
            x0[i * dim + r] = f64::from_bits(w[1 + r]);
        }
        scale[i] = f64::from_bits(w[1 + dim]);
        2 + dim
    });
    let cells = layout(spec, dim, &verts, cells.into_iter().map(|(_, here, nodes)| (here, nodes)));
    Ok(Some(ClusterData { verts, local, x0, scale, cells, full }))
}

/// The cluster's cells (whether owned here, node global ids; in their global order) with
/// their places in the assembled layouts.
fn layout(
    spec: &Spec,
    dim: usize,
    verts: &[u64],
    cells: impl Iterator<Item = (Option<usize>, Vec<u64>)>,
) -> Vec<ClusterCell> {
    let (mut value_at, mut grad_at) = (0, 0);
    cells
        .map(|(owned_here, nodes)| {
            let nn = nodes.len();
            let n_pieces = n_pieces(spec, dim == 2, nn);
            let slots = nodes.iter().map(|g| verts.binary_search(g).ok()).collect();
            let cell = ClusterCell { owned_here, slots, value_at, grad_at, n_pieces };
            value_at += n_pieces;
            grad_at += n_pieces * nn * dim;
            cell
        })
        .collect()
}

/// How many pieces [`cell_pieces`] gives a cell of `nn` nodes.
fn n_pieces(spec: &Spec, planar: bool, nn: usize) -> usize {
    let angles = |c: Criterion| planar && corner_criterion(c);
    let n_angle = spec.terms().iter().filter(|&&(c, _)| angles(c)).count();
    let other = spec.terms().iter().any(|&(c, _)| !angles(c));
    n_angle * nn + other as usize
}

/// The joint step on the cluster `cl`.
fn joint_on(
    mesh: &mut Mesh,
    spec: &Spec,
    bad: &dyn Fn(usize) -> f64,
    cl: &ClusterData,
    coll: &mut dyn Collective,
) -> Result<Option<JointMove>> {
    let owned: Vec<usize> = cl.cells.iter().filter_map(|c| c.owned_here).collect();
    let worst_before = gmax(coll, owned.iter().map(|&c| bad(c)).fold(f64::NEG_INFINITY, f64::max))?;
    if !worst_before.is_finite() {
        return Ok(None);
    }
    let dim = mesh.dim();
    let mut prob = Cluster {
        spec,
        cl,
        dim,
        pieces: Vec::new(),
        at_values: Vec::new(),
        values: Vec::new(),
        grads: Vec::new(),
    };
    // The clearance every cell keeps: a placement keeps its vertex KERNEL_MARGIN of its length
    // scale inside the star's kernel (or where it is, if closer), so that no cell flattens;
    // a joint step keeps each cell's as much (or its current clearance, if smaller).
    let floors: Vec<f64> =
        owned.iter().map(|&c| (KERNEL_MARGIN * spec.cell_scale(c)).min(clearance(mesh, c))).collect();
    let mut x = cl.x0.clone();
    let mut best: Option<(Vec<f64>, f64)> = None;
    for &s in &STAGES {
        lbfgs(mesh, &mut prob, coll, s, &mut x)?;
        prob.set(mesh, &x);
        let w =
            gmax(coll, owned.iter().map(|&c| cell_badness(mesh, c, spec)).fold(f64::NEG_INFINITY, f64::max))?;
        let thin = owned.iter().zip(&floors).any(|(&c, &f)| !(clearance(mesh, c) >= f));
        if gmax(coll, thin as u8 as f64)? > 0.0 {
            continue;
        }
        if w.is_finite() && w < best.as_ref().map_or(worst_before, |b| b.1) {
            best = Some((x.clone(), w));
        }
    }
    let Some((xb, worst_after)) = best.filter(|b| b.1 < worst_before * (1.0 - 1e-12) - 1e-300) else {
        prob.set(mesh, &cl.x0);
        return Ok(None);
    };
    prob.set(mesh, &xb);
    let mut moved: Vec<usize> = (0..cl.verts.len())
        .filter(|&i| xb[i * dim..i * dim + dim] != cl.x0[i * dim..i * dim + dim])
        .filter_map(|i| cl.local[i])
        .collect();
    moved.sort_unstable();
    let mut cells: Vec<usize> = cl
        .local
        .iter()
        .flatten()
        .flat_map(|&v| mesh.cells_of(v).iter().map(|&c| c as usize))
        .filter(|&c| !mesh.is_frozen_cell(c))
        .collect();
    cells.sort_unstable();
    cells.dedup();
    let cells = cells.into_iter().map(|c| (c, cell_badness(mesh, c, spec))).collect();
    Ok(Some(JointMove { moved, cells, worst_before, worst_after }))
}

/// The clearance of cell `c`: the smallest distance from a node to the line or hyperplane of
/// the nodes its kernel halfspaces are built on in a placement (a simplex's altitudes; a
/// quad's distances from each corner to the lines of the edges not incident to it and to the
/// diagonal through its neighbours). 0 or less for a degenerate or inverted cell.
fn clearance(mesh: &Mesh, c: usize) -> f64 {
    fn simplex<const D: usize>(mesh: &Mesh, c: usize) -> f64 {
        use crate::quality::simplex::{det_volume, facet_measure, factorial};
        let n = mesh.cell(c);
        let mut p = [[0.0; D]; 8];
        for (k, &u) in n.iter().enumerate().take(D + 1) {
            p[k] = mesh.point::<D>(u as usize);
        }
        let p = &p[..D + 1];
        let v = det_volume(p) / factorial(D - 1);
        (0..=D).map(|i| v / facet_measure(p, i)).fold(f64::INFINITY, f64::min)
    }
    match mesh.kind(c) {
        CellKind::Quad => {
            let n = mesh.cell(c);
            let p = [0, 1, 2, 3].map(|k| mesh.point::<2>(n[k] as usize));
            let cross = |a: [f64; 2], b: [f64; 2], q: [f64; 2]| {
                let (u, w) = ([b[0] - a[0], b[1] - a[1]], [q[0] - a[0], q[1] - a[1]]);
                (u[0] * w[1] - u[1] * w[0]) / (u[0] * u[0] + u[1] * u[1]).sqrt()
            };
            let mut h = f64::INFINITY;
            for k in 0..4 {
                let (a, b) = (p[k], p[(k + 1) % 4]);
                // The far corners on the left of edge k, and corner k + 1 on the left of the
                // diagonal from its successor to its predecessor.
                h = h.min(cross(a, b, p[(k + 2) % 4])).min(cross(a, b, p[(k + 3) % 4]));
                h = h.min(cross(p[(k + 2) % 4], a, b));
            }
            h
        }
        _ => match mesh.dim() {
            2 => simplex::<2>(mesh, c),
            3 => simplex::<3>(mesh, c),
            4 => simplex::<4>(mesh, c),
            5 => simplex::<5>(mesh, c),
            6 => simplex::<6>(mesh, c),
            _ => f64::INFINITY,
        },
    }
}

/// The smooth-maximum program of one cluster.
struct Cluster<'a> {
    spec: &'a Spec,
    cl: &'a ClusterData,
    dim: usize,
    /// Scratch: one cell's pieces, and every owned cell's at its values' place (what the
    /// gradient pass reads).
    pieces: Vec<Piece>,
    at_values: Vec<Piece>,
    /// The assembled layouts: every piece's value, and its weighted gradient with respect to
    /// each node of its cell (D entries per node).
    values: Vec<f64>,
    grads: Vec<f64>,
}

/// What a corner piece is a multiple of: the corner's cotangent (the angle criteria) or the
/// inverse of its sine (the scaled Jacobian).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Term {
    Cot,
    InvSin,
}

/// One piece of a cell: its value (badness units) and what it is.
#[derive(Clone, Copy, Debug)]
struct Piece {
    value: f64,
    /// `Some((k, slope, term))`: the corner k's term, `slope` times the corner's cotangent or
    /// inverse sine plus a constant (gradient in closed form); `None`: the cell's badness
    /// (central differences).
    corner: Option<(usize, f64, Term)>,
}

impl Cluster<'_> {
    /// Writes the cluster's coordinates `x` into this process's copies.
    fn set(&self, mesh: &mut Mesh, x: &[f64]) {
        let d = self.dim;
        let coords = mesh.coords_mut();
        for (i, l) in self.cl.local.iter().enumerate() {
            if let Some(v) = *l {
                coords[v * d..v * d + d].copy_from_slice(&x[i * d..i * d + d]);
            }
        }
    }

    /// F_s at `x` and its gradient (into `g`); +inf when a cell is not valid. Every process
    /// evaluates the cells it owns into the layouts, which are then assembled, and reduces
    /// them in the cells' global order.
    fn eval(
        &mut self,
        mesh: &mut Mesh,
        coll: &mut dyn Collective,
        s: f64,
        x: &[f64],
        g: &mut [f64],
    ) -> Result<f64> {
        self.set(mesh, x);
        let cells = &self.cl.cells;
        let n_values = cells.last().map_or(0, |c| c.value_at + c.n_pieces);
        self.values.clear();
        self.values.resize(n_values, 0.0);
        self.at_values.clear();
        self.at_values.resize(n_values, Piece { value: 0.0, corner: None });
        for cell in cells {
            let Some(c) = cell.owned_here else { continue };
            self.pieces.clear();
            let at = &mut self.values[cell.value_at..cell.value_at + cell.n_pieces];
            if cell_pieces(mesh, c, self.spec, &mut self.pieces) {
                at.iter_mut().zip(&self.pieces).for_each(|(v, p)| *v = p.value);
                self.at_values[cell.value_at..cell.value_at + cell.n_pieces].copy_from_slice(&self.pieces);
            } else {
                at.fill(f64::INFINITY);
            }
        }
        assemble(coll, &mut self.values)?;
        if self.values.contains(&f64::INFINITY) {
            return Ok(f64::INFINITY);
        }
        // The log-sum-exp, shifted by the largest piece.
        let m = self.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = self.values.iter().map(|v| (s * (v - m)).exp()).sum();
        let f = m + sum.ln() / s;
        // Gradient: Σ_j w_j ∇b_j with w_j = exp(s (b_j − m)) / sum.
        let d = self.dim;
        let n_grads = cells.last().map_or(0, |c| c.grad_at + c.n_pieces * c.slots.len() * d);
        self.grads.clear();
        self.grads.resize(n_grads, 0.0);
        for cell in cells {
            let Some(c) = cell.owned_here else { continue };
            let mut nodes = [0u32; 8];
            let nn = mesh.cell(c).len().min(8);
            nodes[..nn].copy_from_slice(&mesh.cell(c)[..nn]);
            for (j, p) in self.at_values[cell.value_at..cell.value_at + cell.n_pieces].iter().enumerate() {
                let w = (s * (self.values[cell.value_at + j] - m)).exp() / sum;
                if w < 1e-300 {
                    continue;
                }
                let out = &mut self.grads[cell.grad_at + j * nn * d..cell.grad_at + (j + 1) * nn * d];
                match p.corner {
                    Some((k, slope, term)) => {
                        // u = next − o, v = prev − o; cot = (u·v) / (u×v), 1/sin = |u||v| / (u×v).
                        let (o, b, a) = (k, (k + 1) % nn, (k + nn - 1) % nn);
                        let (po, pb, pa) = (
                            mesh.point::<2>(nodes[o] as usize),
                            mesh.point::<2>(nodes[b] as usize),
                            mesh.point::<2>(nodes[a] as usize),
                        );
                        let u = [pb[0] - po[0], pb[1] - po[1]];
                        let v = [pa[0] - po[0], pa[1] - po[1]];
                        let cr = u[0] * v[1] - u[1] * v[0];
                        let (gu, gv) = match term {
                            Term::Cot => {
                                let dt = u[0] * v[0] + u[1] * v[1];
                                let q = w * slope / (cr * cr);
                                // d cot / du = (v cr − dt (v1, −v0)) / cr², d cot / dv = (u cr − dt (−u1, u0)) / cr².
                                (
                                    [q * (v[0] * cr - dt * v[1]), q * (v[1] * cr + dt * v[0])],
                                    [q * (u[0] * cr + dt * u[1]), q * (u[1] * cr - dt * u[0])],
                                )
                            }
                            Term::InvSin => {
                                let (lu, lv) =
                                    ((u[0] * u[0] + u[1] * u[1]).sqrt(), (v[0] * v[0] + v[1] * v[1]).sqrt());
                                let q = w * slope / cr;
                                let f = lu * lv / cr;
                                // d f / du = (|v| u / |u| − f (v1, −v0)) / cr, d f / dv = (|u| v / |v| − f (−u1, u0)) / cr.
                                (
                                    [q * (lv * u[0] / lu - f * v[1]), q * (lv * u[1] / lu + f * v[0])],
                                    [q * (lu * v[0] / lv + f * u[1]), q * (lu * v[1] / lv - f * u[0])],
                                )
                            }
                        };
                        out[b * 2..b * 2 + 2].copy_from_slice(&gu);
                        out[a * 2..a * 2 + 2].copy_from_slice(&gv);
                        out[o * 2] = -(gu[0] + gv[0]);
                        out[o * 2 + 1] = -(gu[1] + gv[1]);
                    }
                    None => {
                        for k in 0..nn {
                            let Some(i) = cell.slots[k] else { continue };
                            let u = nodes[k] as usize;
                            let h = FD_STEP * self.cl.scale[i];
                            for r in 0..d {
                                let at = u * d + r;
                                let x0 = mesh.coords()[at];
                                mesh.coords_mut()[at] = x0 + h;
                                let plus = cell_badness(mesh, c, self.spec);
                                mesh.coords_mut()[at] = x0 - h;
                                let minus = cell_badness(mesh, c, self.spec);
                                mesh.coords_mut()[at] = x0;
                                let db = (plus - minus) / (2.0 * h);
                                if db.is_finite() {
                                    out[k * d + r] = w * db;
                                }
                            }
                        }
                    }
                }
            }
        }
        assemble(coll, &mut self.grads)?;
        g.iter_mut().for_each(|v| *v = 0.0);
        for cell in cells {
            let nn = cell.slots.len();
            for j in 0..cell.n_pieces {
                let at = cell.grad_at + j * nn * d;
                for (k, slot) in cell.slots.iter().enumerate() {
                    let Some(i) = *slot else { continue };
                    for r in 0..d {
                        g[i * d + r] += self.grads[at + k * d + r];
                    }
                }
            }
        }
        Ok(f)
    }
}

/// Appends the pieces of cell `c` at the mesh's coordinates, in badness units (their maximum
/// is the cell's badness): for the planar angle criteria one per corner (that corner's term of
/// the badness), and the cell's badness once if another criterion takes part. `false` when the
/// cell is not valid (exact predicates).
fn cell_pieces(mesh: &Mesh, c: usize, spec: &Spec, out: &mut Vec<Piece>) -> bool {
    let whole = cell_badness(mesh, c, spec);
    if !whole.is_finite() {
        return false;
    }
    let kind = mesh.kind(c);
    let planar = matches!(kind, CellKind::Triangle | CellKind::Quad);
    let (cot, inv_sin, n) = if planar { corner_terms(mesh, c) } else { ([0.0; 4], [0.0; 4], 0) };
    let quad = kind == CellKind::Quad;
    let mut other = false;
    for &(crit, w) in spec.terms() {
        // value = base + slope · term, the corner's term of the cell's badness.
        let (base, slope, term) = match crit {
            Criterion::MinAngle if planar => {
                (if quad { w } else { 0.0 }, if quad { w } else { w * SQRT3 }, Term::Cot)
            }
            Criterion::MaxAngle if planar => {
                (if quad { w } else { 2.0 * w }, if quad { -w } else { -w * SQRT3 }, Term::Cot)
            }
            // A quad's scaled Jacobian is its smallest corner sine; a triangle's (mixed meshes)
            // that over sin 60°: the badness is the largest inverse.
            Criterion::MinScaledJacobian if planar => {
                (0.0, if quad { w } else { w * SQRT3 / 2.0 }, Term::InvSin)
            }
            _ => {
                other = true;
                continue;
            }
        };
        let values = if term == Term::Cot { &cot } else { &inv_sin };
        for (k, &t) in values[..n].iter().enumerate() {
            out.push(Piece { value: base + slope * t, corner: Some((k, slope, term)) });
        }
    }
    if other {
        out.push(Piece { value: whole, corner: None });
    }
    true
}

/// Whether `c`'s badness on a planar cell is the largest of per-corner terms that
/// [`cell_pieces`] gives with closed-form gradients.
fn corner_criterion(c: Criterion) -> bool {
    matches!(c, Criterion::MinAngle | Criterion::MaxAngle | Criterion::MinScaledJacobian)
}

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// The cotangents and the inverse sines of the corners of planar cell `c` (triangle or quad,
/// counter-clockwise), and how many corners it has.
fn corner_terms(mesh: &Mesh, c: usize) -> ([f64; 4], [f64; 4], usize) {
    let nodes = mesh.cell(c);
    let n = nodes.len().min(4);
    let p = |k: usize| mesh.point::<2>(nodes[k % n] as usize);
    let (mut cot, mut inv_sin) = ([0.0; 4], [0.0; 4]);
    for k in 0..n {
        let (a, o, b) = (p(k + n - 1), p(k), p(k + 1));
        let u = [b[0] - o[0], b[1] - o[1]];
        let v = [a[0] - o[0], a[1] - o[1]];
        let cross = u[0] * v[1] - u[1] * v[0];
        cot[k] = (u[0] * v[0] + u[1] * v[1]) / cross;
        inv_sin[k] = (u[0] * u[0] + u[1] * u[1]).sqrt() * (v[0] * v[0] + v[1] * v[1]).sqrt() / cross;
    }
    (cot, inv_sin, n)
}

/// Minimises F_s from `x` (updated in place) by L-BFGS with a backtracking line search.
fn lbfgs(
    mesh: &mut Mesh,
    prob: &mut Cluster<'_>,
    coll: &mut dyn Collective,
    s: f64,
    x: &mut [f64],
) -> Result<()> {
    let n = x.len();
    let mut g = vec![0.0; n];
    let mut f = prob.eval(mesh, coll, s, x, &mut g)?;
    if !f.is_finite() {
        return Ok(());
    }
    let mut hist: Vec<(Vec<f64>, Vec<f64>, f64)> = Vec::new();
    let (mut xn, mut gn) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..ITERATIONS {
        let mut d: Vec<f64> = g.iter().map(|v| -v).collect();
        // Two-loop recursion.
        let mut alpha = vec![0.0; hist.len()];
        for (k, (sk, yk, rho)) in hist.iter().enumerate().rev() {
            alpha[k] = rho * dot(sk, &d);
            axpy(-alpha[k], yk, &mut d);
        }
        if let Some((sk, yk, _)) = hist.last() {
            let gamma = dot(sk, yk) / dot(yk, yk);
            d.iter_mut().for_each(|v| *v *= gamma);
        } else {
            // First step: the fastest vertex moves FIRST_STEP of its length scale.
            let mut r = f64::INFINITY;
            for (i, v) in d.iter().enumerate() {
                if *v != 0.0 {
                    r = r.min(FIRST_STEP * prob.cl.scale[i / prob.dim] / v.abs());
                }
            }
            if !r.is_finite() {
                return Ok(());
            }
            d.iter_mut().for_each(|v| *v *= r);
        }
        for (k, (sk, yk, rho)) in hist.iter().enumerate() {
            let beta = rho * dot(yk, &d);
            axpy(alpha[k] - beta, sk, &mut d);
        }
        let mut slope = dot(&g, &d);
        if !(slope < 0.0) {
            hist.clear();
            d = g.iter().map(|v| -v).collect();
            slope = dot(&g, &d);
            if !(slope < 0.0) {
                return Ok(());
            }
        }
        let mut t = 1.0;
        let mut fnew = f64::INFINITY;
        for _ in 0..40 {
            for i in 0..n {
                xn[i] = x[i] + t * d[i];
            }
            fnew = prob.eval(mesh, coll, s, &xn, &mut gn)?;
            if fnew <= f + 1e-4 * t * slope {
                break;
            }
            t *= 0.5;
        }
        if !(fnew <= f + 1e-4 * t * slope) {
            return Ok(());
        }
        let sk: Vec<f64> = (0..n).map(|i| xn[i] - x[i]).collect();
        let yk: Vec<f64> = (0..n).map(|i| gn[i] - g[i]).collect();
        let sy = dot(&sk, &yk);
        if sy > 1e-12 * dot(&sk, &sk).sqrt() * dot(&yk, &yk).sqrt() {
            if hist.len() == HISTORY {
                hist.remove(0);
            }
            hist.push((sk, yk, 1.0 / sy));
        }
        let done = f - fnew <= 1e-13 * (1.0 + f.abs());
        x.copy_from_slice(&xn);
        g.copy_from_slice(&gn);
        f = fnew;
        if done {
            return Ok(());
        }
    }
    Ok(())
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{perturb, square_mixed};
    use crate::mesh::BuildOptions;

    /// The cluster against a direct construction of its definition (the worst cells by
    /// badness then id, their movable vertices in that order, then their stars' movable
    /// vertices, up to the bound), on a grid where the bound is reached, with the seeds
    /// gathered in one round and in many.
    #[test]
    fn the_cluster_follows_its_definition_in_one_round_or_many() {
        let (c, t, q) = square_mixed(30, 30);
        let (mut mesh, _) =
            Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
                .unwrap();
        perturb(&mut mesh, 0.3, 5);
        let terms = vec![("min-angle".to_string(), 1.0), ("max-edge".to_string(), 0.5)];
        let spec = Spec::parse(&terms, &mesh).unwrap();
        let bad: Vec<f64> = (0..mesh.n_cells()).map(|c| cell_badness(&mesh, c, &spec)).collect();
        let movable = |v: usize| !mesh.is_fixed(v) && v % 7 != 3;
        let part = Partition::whole(&mesh);
        for size in [1, 4] {
            // The definition, directly.
            let mut order: Vec<usize> = (0..mesh.n_cells()).filter(|&c| !mesh.is_frozen_cell(c)).collect();
            order.sort_by(|&a, &b| bad[b].total_cmp(&bad[a]).then(a.cmp(&b)));
            let k = ((order.len() as f64 * SEED_CELLS_SHARE).ceil() as usize).max(SEED_CELLS_MIN) * size;
            let mut verts: Vec<usize> = Vec::new();
            for &c in &order[..k.min(order.len())] {
                for &u in mesh.cell(c) {
                    let u = u as usize;
                    if verts.len() < MAX_CLUSTER_DIFFERENCES && movable(u) && !verts.contains(&u) {
                        verts.push(u);
                    }
                }
            }
            for v in verts.clone() {
                for &c in mesh.cells_of(v) {
                    for &u in mesh.cell(c as usize) {
                        let u = u as usize;
                        if verts.len() < MAX_CLUSTER_DIFFERENCES && movable(u) && !verts.contains(&u) {
                            verts.push(u);
                        }
                    }
                }
            }
            assert_eq!(verts.len(), MAX_CLUSTER_DIFFERENCES, "the bound is reached (size {size})");
            verts.sort_unstable();
            let mut cells: Vec<usize> = verts
                .iter()
                .flat_map(|&v| mesh.cells_of(v).iter().map(|&c| c as usize))
                .filter(|&c| !mesh.is_frozen_cell(c))
                .collect();
            cells.sort_unstable();
            cells.dedup();
            for chunk in [None, Some(1), Some(7)] {
                let cl = cluster(&mesh, &spec, &|c| bad[c], &movable, &part, &mut SingleProcess, size, chunk)
                    .unwrap()
                    .unwrap();
                let got: Vec<usize> = cl.verts.iter().map(|&g| g as usize).collect();
                assert_eq!(got, verts, "size {size}, chunk {chunk:?}");
                let got_cells: Vec<usize> = cl.cells.iter().map(|c| c.owned_here.unwrap()).collect();
                assert_eq!(got_cells, cells);
                assert!(cl.full);
                for (i, &v) in verts.iter().enumerate() {
                    assert_eq!(cl.local[i], Some(v));
                    assert_eq!(cl.x0[2 * i..2 * i + 2], mesh.point::<2>(v));
                    assert_eq!(cl.scale[i], spec.vertex_scale(v));
                }
            }
        }
    }

    /// Processes simulated by threads, in process order: every collective waits for all of
    /// them (a barrier), reduces or concatenates their contributions, and waits again.
    struct Threads {
        rank: usize,
        slots: std::sync::Arc<std::sync::Mutex<Vec<Vec<u64>>>>,
        barrier: std::sync::Arc<std::sync::Barrier>,
    }

    impl Threads {
        /// Every process's `mine`, in process order.
        fn gather(&mut self, mine: Vec<u64>) -> Vec<Vec<u64>> {
            self.slots.lock().unwrap()[self.rank] = mine;
            self.barrier.wait();
            let all = self.slots.lock().unwrap().clone();
            self.barrier.wait();
            all
        }
    }

    impl Collective for Threads {
        fn max_f64(&mut self, xs: &mut [f64]) -> Result<()> {
            let all = self.gather(xs.iter().map(|x| x.to_bits()).collect());
            for (i, x) in xs.iter_mut().enumerate() {
                *x = all.iter().map(|a| f64::from_bits(a[i])).fold(f64::NEG_INFINITY, f64::max);
            }
            Ok(())
        }
        fn sum_u64(&mut self, xs: &mut [u64]) -> Result<()> {
            let all = self.gather(xs.to_vec());
            for (i, x) in xs.iter_mut().enumerate() {
                *x = all.iter().map(|a| a[i]).sum();
            }
            Ok(())
        }
        fn sum_f64(&mut self, xs: &mut [f64]) -> Result<()> {
            let all = self.gather(xs.iter().map(|x| x.to_bits()).collect());
            for (i, x) in xs.iter_mut().enumerate() {
                *x = all.iter().fold(0.0, |acc, a| acc + f64::from_bits(a[i]));
            }
            Ok(())
        }
        fn exchange(&mut self, _: usize, _: usize, _: &[f64], _: &mut [f64]) -> Result<()> {
            unimplemented!("joint steps do not exchange")
        }
        fn allgather_u64(&mut self, mine: &[u64]) -> Result<Vec<u64>> {
            Ok(self.gather(mine.to_vec()).concat())
        }
    }

    /// On several processes (threads; each holds the whole mesh, owns every P-th vertex and
    /// every P-th cell, P = 3), with the seeds gathered in rounds of a few: the same cluster
    /// and the same joint step as on one process, bit for bit.
    #[test]
    fn a_joint_step_on_several_processes_is_the_one_process_step() {
        let (c, t, q) = square_mixed(12, 12);
        let (mut mesh, _) =
            Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
                .unwrap();
        perturb(&mut mesh, 0.3, 9);
        let n_proc = 3;
        for terms in [
            vec![("min-angle".to_string(), 1.0)],
            vec![("min-angle".to_string(), 1.0), ("max-edge".to_string(), 0.5)],
        ] {
            let spec = Spec::parse(&terms, &mesh).unwrap();
            let bad: Vec<f64> = (0..mesh.n_cells()).map(|c| cell_badness(&mesh, c, &spec)).collect();
            let movable: Vec<bool> = (0..mesh.n_vertices()).map(|v| !mesh.is_fixed(v)).collect();
            let whole = Partition::whole(&mesh);
            let mut one = mesh.clone();
            let reference =
                joint_step_in(&mut one, &spec, &|c| bad[c], &|v| movable[v], &whole, &mut SingleProcess)
                    .unwrap();
            let j = reference.as_ref().expect("the perturbed grid admits a joint step");
            assert!(j.worst_after < j.worst_before);
            for chunk in [Some(2), None] {
                let one_cluster =
                    cluster(&mesh, &spec, &|c| bad[c], &|v| movable[v], &whole, &mut SingleProcess, 4, chunk)
                        .unwrap()
                        .unwrap();
                let slots = std::sync::Arc::new(std::sync::Mutex::new(vec![Vec::new(); n_proc]));
                let barrier = std::sync::Arc::new(std::sync::Barrier::new(n_proc));
                let results: Vec<_> = std::thread::scope(|sc| {
                    let handles: Vec<_> = (0..n_proc)
                        .map(|rank| {
                            let (mesh, spec, bad, movable) = (&mesh, &spec, &bad, &movable);
                            let mut coll = Threads { rank, slots: slots.clone(), barrier: barrier.clone() };
                            sc.spawn(move || {
                                let mut part = Partition::whole(mesh);
                                part.owned = (0..mesh.n_vertices()).map(|v| v % n_proc == rank).collect();
                                part.owned_cells = (0..mesh.n_cells()).map(|c| c % n_proc == rank).collect();
                                let cl = cluster(
                                    mesh,
                                    spec,
                                    &|c| bad[c],
                                    &|v| movable[v],
                                    &part,
                                    &mut coll,
                                    4,
                                    chunk,
                                )
                                .unwrap()
                                .unwrap();
                                let mut m = mesh.clone();
                                let j = joint_step_in(
                                    &mut m,
                                    spec,
                                    &|c| bad[c],
                                    &|v| movable[v],
                                    &part,
                                    &mut coll,
                                )
                                .unwrap();
                                (
                                    cl.verts,
                                    cl.x0,
                                    cl.cells.len(),
                                    m.coords().to_vec(),
                                    j.map(|j| j.worst_after),
                                )
                            })
                        })
                        .collect();
                    handles.into_iter().map(|h| h.join().unwrap()).collect()
                });
                for (verts, x0, n_cells, coords, worst) in results {
                    assert_eq!(verts, one_cluster.verts, "{terms:?} chunk {chunk:?}");
                    assert_eq!(x0, one_cluster.x0);
                    assert_eq!(n_cells, one_cluster.cells.len());
                    assert_eq!(worst.map(f64::to_bits), Some(j.worst_after.to_bits()));
                    assert!(coords.iter().zip(one.coords()).all(|(a, b)| a.to_bits() == b.to_bits()));
                }
            }
        }
    }

    /// The corner pieces of the corner criteria are the terms of the cell's badness: their
    /// largest is the badness, on triangles and quads.
    #[test]
    fn the_largest_corner_piece_is_the_cells_badness() {
        let (c, t, q) = square_mixed(6, 6);
        let (mut mesh, _) =
            Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
                .unwrap();
        perturb(&mut mesh, 0.3, 3);
        for name in ["min-angle", "max-angle", "min-scaled-jacobian"] {
            let spec = Spec::parse(&[(name.to_string(), 0.7)], &mesh).unwrap();
            for c in 0..mesh.n_cells() {
                let mut pieces = Vec::new();
                assert!(cell_pieces(&mesh, c, &spec, &mut pieces));
                assert!(pieces.iter().all(|p| p.corner.is_some()), "{name}");
                let top = pieces.iter().map(|p| p.value).fold(f64::NEG_INFINITY, f64::max);
                let whole = cell_badness(&mesh, c, &spec);
                assert!((top - whole).abs() <= 1e-12 * whole.abs(), "{name} cell {c}: {top} against {whole}");
            }
        }
    }

    /// The gradient of the smooth maximum (closed-form corner terms, central differences of
    /// the other pieces) against central differences of the function itself.
    #[test]
    fn the_gradient_matches_differences_of_the_smooth_maximum() {
        let (c, t, q) = square_mixed(4, 4);
        let (mut mesh, _) =
            Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
                .unwrap();
        perturb(&mut mesh, 0.3, 11);
        for terms in [
            vec![("min-angle", 1.0)],
            vec![("max-angle", 1.0)],
            vec![("min-scaled-jacobian", 1.0)],
            vec![("min-angle", 1.0), ("max-edge", 0.7)],
            vec![("min-scaled-jacobian", 1.0), ("min-angle", 0.5)],
        ] {
            let terms: Vec<(String, f64)> = terms.iter().map(|&(n, w)| (n.to_string(), w)).collect();
            let spec = Spec::parse(&terms, &mesh).unwrap();
            let verts: Vec<usize> = (0..mesh.n_vertices()).filter(|&v| !mesh.is_fixed(v)).collect();
            let mut cells: Vec<usize> =
                verts.iter().flat_map(|&v| mesh.cells_of(v).iter().map(|&c| c as usize)).collect();
            cells.sort_unstable();
            cells.dedup();
            let gids: Vec<u64> = verts.iter().map(|&v| v as u64).collect();
            let x: Vec<f64> = verts.iter().flat_map(|&v| mesh.point::<2>(v)).collect();
            let nodes = |c: usize| mesh.cell(c).iter().map(|&u| u as u64).collect::<Vec<u64>>();
            let cl = ClusterData {
                local: verts.iter().map(|&v| Some(v)).collect(),
                x0: x.clone(),
                scale: verts.iter().map(|&v| spec.vertex_scale(v)).collect(),
                cells: layout(&spec, 2, &gids, cells.iter().map(|&c| (Some(c), nodes(c)))),
                verts: gids,
                full: true,
            };
            let mut prob = Cluster {
                spec: &spec,
                cl: &cl,
                dim: 2,
                pieces: Vec::new(),
                at_values: Vec::new(),
                values: Vec::new(),
                grads: Vec::new(),
            };
            let one = &mut SingleProcess;
            for s in [4.0, 64.0] {
                let mut g = vec![0.0; x.len()];
                prob.eval(&mut mesh, one, s, &x, &mut g).unwrap();
                let mut scratch = vec![0.0; x.len()];
                for i in 0..x.len() {
                    let h = 1e-6;
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[i] += h;
                    xm[i] -= h;
                    let fd = (prob.eval(&mut mesh, one, s, &xp, &mut scratch).unwrap()
                        - prob.eval(&mut mesh, one, s, &xm, &mut scratch).unwrap())
                        / (2.0 * h);
                    assert!(
                        (fd - g[i]).abs() <= 1e-5 * (1.0 + fd.abs()),
                        "{terms:?} s {s} coordinate {i}: {} against {fd}",
                        g[i]
                    );
                }
            }
            prob.set(&mut mesh, &x);
        }
    }
}
