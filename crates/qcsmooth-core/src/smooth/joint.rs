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
//! cell's corners for the planar angle criteria (`min-angle`, `max-angle`: each corner's term
//! of the cell's badness, with its gradient in closed form) and the cell's badness for every
//! other criterion and element kind (gradient by central differences). The sharpness s grows
//! over a few stages, each started where the previous one ended. The best configuration met
//! whose exact badness ([`crate::criteria::cell_badness`]: exact validity, strict convexity
//! of quads) has a lower worst over the cells it changes than before is kept; otherwise
//! nothing moves, and the step is tried again with [`GROWTH`] times as many seed cells, up to
//! every cell or [`MAX_CLUSTER`] vertices ([`MAX_CLUSTER_DIFFERENCES`] where gradients are
//! differences). So a joint step never inverts an element and never
//! lowers the mesh's worst quality, like a placement; unlike one, it may lower the worst of a
//! vertex's star while the cluster's worst rises.
//!
//! The seeds are the worst 10% of the judged cells (at least 32): a mesh's trapped cells are
//! spread over it, and a cluster that holds most of them lifts them together (on a perturbed
//! gmsh L-shape of 1,200 quads, five steps seeded by the worst 2% reach 87.7°, by the worst
//! 10% 89.0°, by all cells 90.0° in 2.5 times the time).

use crate::criteria::{cell_badness, Criterion, Spec};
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
    /// The vertices that moved (increasing ids).
    pub moved: Vec<usize>,
    /// The cells around them and their new badness (increasing ids).
    pub cells: Vec<(usize, f64)>,
    /// The worst badness of those cells before and after.
    pub worst_before: f64,
    /// See `worst_before`.
    pub worst_after: f64,
}

/// One joint step on `mesh` (module docs): `bad(c)` is cell c's current badness, `movable(v)`
/// says whether v may take part (free interior vertices). Moves the cluster's vertices and
/// returns what changed, or leaves the mesh as it was and returns `None`.
pub fn joint_step(
    mesh: &mut Mesh,
    spec: &Spec,
    bad: &dyn Fn(usize) -> f64,
    movable: &dyn Fn(usize) -> bool,
) -> Option<JointMove> {
    // Joint steps lift the mesh's worst: when a piece at its level depends on no vertex that
    // may move (a cell whose vertices are all held, a corner between held vertices), no step
    // can (the sweeps' stall is then not a trap).
    let judged = || (0..mesh.n_cells()).filter(|&c| !mesh.is_frozen_cell(c));
    let worst = judged().map(bad).fold(f64::NEG_INFINITY, f64::max);
    if !worst.is_finite() || judged().any(|c| bad(c) == worst && pinned(mesh, spec, c, movable)) {
        return None;
    }
    let mut size = 1;
    loop {
        let (verts, cells, all) = cluster(mesh, spec, bad, movable, size)?;
        if let Some(j) = joint_on(mesh, spec, bad, &verts, &cells) {
            return Some(j);
        }
        if all {
            return None;
        }
        size *= GROWTH;
    }
}

/// Does cell `c` keep its badness whatever the movable vertices do: none of its vertices
/// moves, or it is planar, its spec has only angle criteria, and a corner at its badness (to
/// rounding) has its vertex and both neighbours held?
fn pinned(mesh: &Mesh, spec: &Spec, c: usize, movable: &dyn Fn(usize) -> bool) -> bool {
    let nodes = mesh.cell(c);
    if !nodes.iter().any(|&u| movable(u as usize)) {
        return true;
    }
    let angles_only =
        spec.terms().iter().all(|&(t, _)| matches!(t, Criterion::MinAngle | Criterion::MaxAngle));
    if !angles_only || !matches!(mesh.kind(c), CellKind::Triangle | CellKind::Quad) {
        return false;
    }
    let mut pieces = Vec::new();
    if !cell_pieces(mesh, c, spec, &mut pieces) {
        return false;
    }
    let top = pieces.iter().map(|p| p.value).fold(f64::NEG_INFINITY, f64::max);
    let n = nodes.len();
    pieces.iter().any(|p| match p.corner {
        Some((k, _)) if p.value >= top - 1e-12 * (1.0 + top.abs()) => {
            ![k + n - 1, k, k + 1].iter().any(|&i| movable(nodes[i % n] as usize))
        }
        _ => false,
    })
}

/// The joint step on the cluster `verts` with the cells `cells` around them.
fn joint_on(
    mesh: &mut Mesh,
    spec: &Spec,
    bad: &dyn Fn(usize) -> f64,
    verts: &[usize],
    cells: &[usize],
) -> Option<JointMove> {
    let worst_before = cells.iter().map(|&c| bad(c)).fold(f64::NEG_INFINITY, f64::max);
    if !worst_before.is_finite() {
        return None;
    }
    let dim = mesh.dim();
    let x0: Vec<f64> =
        verts.iter().flat_map(|&v| mesh.coords()[v * dim..v * dim + dim].iter().copied()).collect();
    let scale: Vec<f64> = verts.iter().map(|&v| spec.vertex_scale(v)).collect();
    let mut prob = Cluster { spec, verts, cells, scale: &scale, dim, pieces: Vec::new(), starts: Vec::new() };
    let mut x = x0.clone();
    let mut best: Option<(Vec<f64>, f64)> = None;
    for &s in &STAGES {
        lbfgs(mesh, &mut prob, s, &mut x);
        prob.set(mesh, &x);
        let w = cells.iter().map(|&c| cell_badness(mesh, c, spec)).fold(f64::NEG_INFINITY, f64::max);
        if w.is_finite() && w < best.as_ref().map_or(worst_before, |b| b.1) {
            best = Some((x.clone(), w));
        }
    }
    let Some((xb, worst_after)) = best.filter(|b| b.1 < worst_before * (1.0 - 1e-12) - 1e-300) else {
        prob.set(mesh, &x0);
        return None;
    };
    prob.set(mesh, &xb);
    let moved = verts
        .iter()
        .enumerate()
        .filter(|&(i, _)| xb[i * dim..i * dim + dim] != x0[i * dim..i * dim + dim])
        .map(|(_, &v)| v)
        .collect();
    let cells = cells.iter().map(|&c| (c, cell_badness(mesh, c, spec))).collect();
    Some(JointMove { moved, cells, worst_before, worst_after })
}

/// The cluster of a joint step of `size` (1, then [`GROWTH`] times more at each retry): its
/// vertices and the judged cells around them (both in increasing id order), and whether it
/// holds every judged cell's movable vertices or the most a cluster may; `None` when no worst
/// cell has a movable vertex.
fn cluster(
    mesh: &Mesh,
    spec: &Spec,
    bad: &dyn Fn(usize) -> f64,
    movable: &dyn Fn(usize) -> bool,
    size: usize,
) -> Option<(Vec<usize>, Vec<usize>, bool)> {
    let mut judged: Vec<usize> = (0..mesh.n_cells()).filter(|&c| !mesh.is_frozen_cell(c)).collect();
    if judged.is_empty() {
        return None;
    }
    let k =
        ((judged.len() as f64 * SEED_CELLS_SHARE).ceil() as usize).max(SEED_CELLS_MIN).saturating_mul(size);
    let whole = k >= judged.len();
    let k = k.min(judged.len());
    // Worst first, ties in id order (a total order: the result does not depend on the sort).
    let worse = |a: &usize, b: &usize| bad(*b).total_cmp(&bad(*a)).then(a.cmp(b));
    judged.select_nth_unstable_by(k - 1, worse);
    judged.truncate(k);
    judged.sort_unstable_by(worse);
    let closed_form = mesh.dim() == 2
        && spec.terms().iter().all(|&(c, _)| matches!(c, Criterion::MinAngle | Criterion::MaxAngle));
    let cap = if closed_form { MAX_CLUSTER } else { MAX_CLUSTER_DIFFERENCES };
    let mut verts: Vec<usize> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut push = |v: usize, verts: &mut Vec<usize>| {
        if verts.len() < cap && movable(v) && seen.insert(v) {
            verts.push(v);
        }
    };
    for &c in &judged {
        for &v in mesh.cell(c) {
            push(v as usize, &mut verts);
        }
    }
    if verts.is_empty() {
        return None;
    }
    let seeds = verts.clone();
    for &v in &seeds {
        for &c in mesh.cells_of(v) {
            for &u in mesh.cell(c as usize) {
                push(u as usize, &mut verts);
            }
        }
    }
    let full = whole || verts.len() >= cap;
    verts.sort_unstable();
    let mut cells: Vec<usize> = verts
        .iter()
        .flat_map(|&v| mesh.cells_of(v).iter().map(|&c| c as usize))
        .filter(|&c| !mesh.is_frozen_cell(c))
        .collect();
    cells.sort_unstable();
    cells.dedup();
    Some((verts, cells, full))
}

/// The smooth-maximum program of one cluster.
struct Cluster<'a> {
    spec: &'a Spec,
    verts: &'a [usize],
    cells: &'a [usize],
    scale: &'a [f64],
    dim: usize,
    /// Scratch: the pieces of every cell, cell after cell, and where each cell's begin.
    pieces: Vec<Piece>,
    starts: Vec<usize>,
}

/// One piece of a cell: its value (badness units) and what it is.
#[derive(Clone, Copy, Debug)]
struct Piece {
    value: f64,
    /// `Some((k, slope))`: the corner k's term, `slope` times the corner's cotangent plus a
    /// constant (gradient in closed form); `None`: the cell's badness (central differences).
    corner: Option<(usize, f64)>,
}

impl Cluster<'_> {
    /// Writes the cluster's coordinates `x` into the mesh.
    fn set(&self, mesh: &mut Mesh, x: &[f64]) {
        let d = self.dim;
        let coords = mesh.coords_mut();
        for (i, &v) in self.verts.iter().enumerate() {
            coords[v * d..v * d + d].copy_from_slice(&x[i * d..i * d + d]);
        }
    }

    /// F_s at `x` and its gradient (into `g`); +inf when a cell is not valid.
    fn eval(&mut self, mesh: &mut Mesh, s: f64, x: &[f64], g: &mut [f64]) -> f64 {
        self.set(mesh, x);
        self.pieces.clear();
        self.starts.clear();
        for &c in self.cells {
            self.starts.push(self.pieces.len());
            if !cell_pieces(mesh, c, self.spec, &mut self.pieces) {
                return f64::INFINITY;
            }
        }
        self.starts.push(self.pieces.len());
        // The log-sum-exp, shifted by the largest piece.
        let m = self.pieces.iter().map(|p| p.value).fold(f64::NEG_INFINITY, f64::max);
        let sum: f64 = self.pieces.iter().map(|p| (s * (p.value - m)).exp()).sum();
        let f = m + sum.ln() / s;
        // Gradient: Σ_j w_j ∇b_j with w_j = exp(s (b_j − m)) / sum.
        g.iter_mut().for_each(|v| *v = 0.0);
        let d = self.dim;
        for (ci, &c) in self.cells.iter().enumerate() {
            let mut nodes = [0u32; 8];
            let nn = mesh.cell(c).len().min(8);
            nodes[..nn].copy_from_slice(&mesh.cell(c)[..nn]);
            let slot = |k: usize| self.verts.binary_search(&(nodes[k % nn] as usize)).ok();
            for p in &self.pieces[self.starts[ci]..self.starts[ci + 1]] {
                let w = (s * (p.value - m)).exp() / sum;
                if w < 1e-300 {
                    continue;
                }
                match p.corner {
                    Some((k, slope)) => {
                        // cot = (u·v) / (u×v), u = next − o, v = prev − o.
                        let (o, b, a) = (k, k + 1, k + nn - 1);
                        let (po, pb, pa) = (
                            mesh.point::<2>(nodes[o] as usize),
                            mesh.point::<2>(nodes[b % nn] as usize),
                            mesh.point::<2>(nodes[a % nn] as usize),
                        );
                        let u = [pb[0] - po[0], pb[1] - po[1]];
                        let v = [pa[0] - po[0], pa[1] - po[1]];
                        let (dt, cr) = (u[0] * v[0] + u[1] * v[1], u[0] * v[1] - u[1] * v[0]);
                        let q = w * slope / (cr * cr);
                        // d cot / du = (v cr − dt (v1, −v0)) / cr², d cot / dv = (u cr − dt (−u1, u0)) / cr².
                        let gu = [q * (v[0] * cr - dt * v[1]), q * (v[1] * cr + dt * v[0])];
                        let gv = [q * (u[0] * cr + dt * u[1]), q * (u[1] * cr - dt * u[0])];
                        if let Some(i) = slot(b) {
                            g[i * d] += gu[0];
                            g[i * d + 1] += gu[1];
                        }
                        if let Some(i) = slot(a) {
                            g[i * d] += gv[0];
                            g[i * d + 1] += gv[1];
                        }
                        if let Some(i) = slot(o) {
                            g[i * d] -= gu[0] + gv[0];
                            g[i * d + 1] -= gu[1] + gv[1];
                        }
                    }
                    None => {
                        for k in 0..nn {
                            let Some(i) = slot(k) else { continue };
                            let u = nodes[k] as usize;
                            let h = FD_STEP * self.scale[i];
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
                                    g[i * d + r] += w * db;
                                }
                            }
                        }
                    }
                }
            }
        }
        f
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
    let (cot, n) = if planar { corner_cotangents(mesh, c) } else { ([0.0; 4], 0) };
    let quad = kind == CellKind::Quad;
    let mut other = false;
    for &(crit, w) in spec.terms() {
        // value = base + slope · cot, the corner's term of the cell's badness.
        let (base, slope) = match crit {
            Criterion::MinAngle if planar => (if quad { w } else { 0.0 }, if quad { w } else { w * SQRT3 }),
            Criterion::MaxAngle if planar => {
                (if quad { w } else { 2.0 * w }, if quad { -w } else { -w * SQRT3 })
            }
            _ => {
                other = true;
                continue;
            }
        };
        for (k, &ct) in cot[..n].iter().enumerate() {
            out.push(Piece { value: base + slope * ct, corner: Some((k, slope)) });
        }
    }
    if other {
        out.push(Piece { value: whole, corner: None });
    }
    true
}

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// The cotangents of the corners of planar cell `c` (triangle or quad, counter-clockwise),
/// and how many corners it has.
fn corner_cotangents(mesh: &Mesh, c: usize) -> ([f64; 4], usize) {
    let nodes = mesh.cell(c);
    let n = nodes.len().min(4);
    let p = |k: usize| mesh.point::<2>(nodes[k % n] as usize);
    let mut cot = [0.0; 4];
    for (k, ct) in cot.iter_mut().enumerate().take(n) {
        let (a, o, b) = (p(k + n - 1), p(k), p(k + 1));
        let u = [b[0] - o[0], b[1] - o[1]];
        let v = [a[0] - o[0], a[1] - o[1]];
        let cross = u[0] * v[1] - u[1] * v[0];
        *ct = (u[0] * v[0] + u[1] * v[1]) / cross;
    }
    (cot, n)
}

/// Minimises F_s from `x` (updated in place) by L-BFGS with a backtracking line search.
fn lbfgs(mesh: &mut Mesh, prob: &mut Cluster<'_>, s: f64, x: &mut [f64]) {
    let n = x.len();
    let mut g = vec![0.0; n];
    let mut f = prob.eval(mesh, s, x, &mut g);
    if !f.is_finite() {
        return;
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
                    r = r.min(FIRST_STEP * prob.scale[i / prob.dim] / v.abs());
                }
            }
            if !r.is_finite() {
                return;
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
                return;
            }
        }
        let mut t = 1.0;
        let mut fnew = f64::INFINITY;
        for _ in 0..40 {
            for i in 0..n {
                xn[i] = x[i] + t * d[i];
            }
            fnew = prob.eval(mesh, s, &xn, &mut gn);
            if fnew <= f + 1e-4 * t * slope {
                break;
            }
            t *= 0.5;
        }
        if !(fnew <= f + 1e-4 * t * slope) {
            return;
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
            return;
        }
    }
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

    /// The gradient of the smooth maximum (closed-form corner terms, central differences of
    /// the other pieces) against central differences of the function itself.
    #[test]
    fn the_gradient_matches_differences_of_the_smooth_maximum() {
        let (c, t, q) = square_mixed(4, 4);
        let (mut mesh, _) =
            Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
                .unwrap();
        perturb(&mut mesh, 0.3, 11);
        for terms in
            [vec![("min-angle", 1.0)], vec![("max-angle", 1.0)], vec![("min-angle", 1.0), ("max-edge", 0.7)]]
        {
            let terms: Vec<(String, f64)> = terms.iter().map(|&(n, w)| (n.to_string(), w)).collect();
            let spec = Spec::parse(&terms, &mesh).unwrap();
            let verts: Vec<usize> = (0..mesh.n_vertices()).filter(|&v| !mesh.is_fixed(v)).collect();
            let mut cells: Vec<usize> =
                verts.iter().flat_map(|&v| mesh.cells_of(v).iter().map(|&c| c as usize)).collect();
            cells.sort_unstable();
            cells.dedup();
            let scale: Vec<f64> = verts.iter().map(|&v| spec.vertex_scale(v)).collect();
            let mut prob = Cluster {
                spec: &spec,
                verts: &verts,
                cells: &cells,
                scale: &scale,
                dim: 2,
                pieces: Vec::new(),
                starts: Vec::new(),
            };
            let x: Vec<f64> = verts.iter().flat_map(|&v| mesh.point::<2>(v)).collect();
            for s in [4.0, 64.0] {
                let mut g = vec![0.0; x.len()];
                prob.eval(&mut mesh, s, &x, &mut g);
                let mut scratch = vec![0.0; x.len()];
                for i in 0..x.len() {
                    let h = 1e-6;
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[i] += h;
                    xm[i] -= h;
                    let fd = (prob.eval(&mut mesh, s, &xp, &mut scratch)
                        - prob.eval(&mut mesh, s, &xm, &mut scratch))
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
