//! Weighted mixtures over a vertex star: the program of one free vertex (paper, section 3,
//! "Mixtures of criteria" and Fig. 1a).
//!
//! For a free vertex v the program is: minimise t subject to w_i q_i(x) ≤ t for every piece of
//! every criterion on every triangle of v's star, and x in the star's *kernel* — the
//! intersection, over the incident triangles, of the open halfplanes on the valid side of the
//! line through the triangle's fixed edge (Fig. 1a) — here shrunk by a strict margin.
//!
//! # Local frame
//!
//! Everything is expressed in a frame centred on v's current position and scaled by its mean
//! incident edge length h (so the current position is the origin, typical distances are 1).
//! Cell reference lengths are converted to that frame, so the program's t is exactly the mesh
//! badness of [`cell_badness`].
//!
//! # Kernel margin
//!
//! Each kernel halfplane is shrunk to `dist(x, line ab) ≥ δ_ab` with
//! δ_ab = min([`KERNEL_MARGIN`] · h_v, clearance_ab), h_v the vertex's frozen reference length
//! ([`Spec::vertex_scale`]) and clearance_ab the current position's distance to the line: the
//! current position always satisfies the shrunk kernel (an element that is already thinner
//! than the margin may get fatter, never thinner), no output element is ever degenerate, and
//! the margin does not creep: a vertex that sits on it is optimal for the next program too. Size criteria alone can push
//! the optimum onto the kernel boundary (the paper's Fig. 1b: e.g. `max-area` shrinks the
//! largest triangle until another one flattens); the solution then sits on the margin, which is
//! reported (`on_margin`). The remedy is to mix in a scale-invariant criterion (e.g.
//! `min-angle:1, max-area:1`): its badness grows without bound as an element flattens, so the
//! optimum stays strictly inside.

use super::planar::{for_each_piece, Affine, PlanarPiece};
use super::Spec;
use crate::mesh::validity::{cell_validity, cell_validity_moved, Validity};
use crate::mesh::{CellKind, Mesh};
use crate::qcp::{Family, Halfspace};
use crate::{Error, Result};

/// Kernel margin, relative to the vertex's mean incident edge length: the moving vertex stays
/// at least this far from every line through a fixed edge of its star (see the module docs).
pub const KERNEL_MARGIN: f64 = 1e-3;

/// Slack (in local units, i.e. relative to h) below which a kernel halfplane counts as active
/// at the optimum, i.e. the optimum sits on the margin.
pub const MARGIN_ACTIVE_TOL: f64 = 1e-9;

/// The program of one vertex star in its local frame.
#[derive(Clone, Debug)]
pub struct StarProgram {
    /// The vertex.
    pub vertex: usize,
    /// Frame origin: the vertex's position when the program was built.
    pub origin: [f64; 2],
    /// Frame scale: the vertex's mean incident edge length.
    pub h: f64,
    /// The x-dependent pieces (weighted, local frame).
    pub pieces: Vec<PlanarPiece>,
    /// The largest x-independent piece (a lower bound of the optimum), −inf when none.
    pub floor: f64,
    /// The shrunk kernel, local frame.
    pub kernel: Vec<Halfspace<2>>,
    /// The nominal margin [`KERNEL_MARGIN`] · h_v, in local units (lines closer to the current
    /// position use its clearance instead).
    pub margin: f64,
    /// Cells of the star.
    pub cells: Vec<u32>,
}

impl StarProgram {
    /// Maps a local point to mesh coordinates.
    #[inline]
    pub fn to_global(&self, y: &[f64; 2]) -> [f64; 2] {
        [self.origin[0] + self.h * y[0], self.origin[1] + self.h * y[1]]
    }
    /// Maps mesh coordinates to the local frame.
    #[inline]
    pub fn to_local(&self, x: &[f64; 2]) -> [f64; 2] {
        [(x[0] - self.origin[0]) / self.h, (x[1] - self.origin[1]) / self.h]
    }
    /// The program's objective at local point y: max over pieces and the floor (+inf outside
    /// the domain of some piece).
    pub fn objective(&self, y: &[f64; 2]) -> f64 {
        self.pieces.iter().map(|p| p.value(y)).fold(self.floor, f64::max)
    }
    /// The smallest kernel slack b − a·y at local point y (negative when outside).
    pub fn kernel_slack(&self, y: &[f64; 2]) -> f64 {
        self.kernel.iter().map(|hs| -hs.violation(y)).fold(f64::INFINITY, f64::min)
    }
}

/// Rotates the triangle `n` so that `v` comes first; returns the two others (a, b) in order.
#[inline]
fn fixed_pair(n: &[u32], v: usize) -> Option<(usize, usize)> {
    let k = n.iter().position(|&u| u as usize == v)?;
    Some((n[(k + 1) % 3] as usize, n[(k + 2) % 3] as usize))
}

/// Builds the program of vertex `v` (which must have a star of triangles).
pub fn star_program(mesh: &Mesh, v: usize, spec: &Spec) -> Result<StarProgram> {
    if mesh.dim() != 2 {
        return Err(Error::Unsupported("planar criteria need a planar mesh".into()));
    }
    let origin: [f64; 2] = mesh.point(v);
    let h = mesh.mean_edge_length(v);
    if !(h > 0.0 && h.is_finite()) {
        return Err(Error::InvalidOption(format!("vertex {v} has no incident edge")));
    }
    let local = |p: [f64; 2]| [(p[0] - origin[0]) / h, (p[1] - origin[1]) / h];
    let cells: Vec<u32> = mesh.cells_of(v).to_vec();
    let mut pieces = Vec::with_capacity(cells.len() * 3 * spec.terms().len());
    let mut floor = f64::NEG_INFINITY;
    let mut lines = Vec::with_capacity(cells.len());
    for &c in &cells {
        let cu = c as usize;
        if mesh.kind(cu) != CellKind::Triangle {
            return Err(Error::Unsupported(format!(
                "criterion '{}' applies to triangle cells only; cell {cu} is a {}",
                spec.terms()[0].0.name(),
                mesh.kind(cu).name()
            )));
        }
        let (ia, ib) = fixed_pair(mesh.cell(cu), v).expect("star cell contains its vertex");
        let (a, b) = (local(mesh.point(ia)), local(mesh.point(ib)));
        let hc = spec.cell_scale(cu) / h;
        for &(crit, w) in spec.terms() {
            for_each_piece(crit, a, b, hc, w, c, &mut |p| {
                if p.is_constant() {
                    floor = floor.max(p.value(&[0.0, 0.0]));
                } else {
                    pieces.push(p);
                }
            });
        }
        // Unit inward normal of a→b (left side) and the current clearance.
        let e = [b[0] - a[0], b[1] - a[1]];
        let l = e[0].hypot(e[1]);
        let nrm = [-e[1] / l, e[0] / l];
        let clearance = -(nrm[0] * a[0] + nrm[1] * a[1]);
        lines.push((nrm, a, clearance));
    }
    let margin = KERNEL_MARGIN * spec.vertex_scale(v) / h;
    let kernel = lines
        .iter()
        .map(|&(nrm, a, clearance)| {
            // n·(y − a) ≥ δ  ⟺  (−n)·y ≤ −n·a − δ.
            let d = margin.min(clearance).max(0.0);
            Halfspace { a: [-nrm[0], -nrm[1]], b: -(nrm[0] * a[0] + nrm[1] * a[1]) - d }
        })
        .collect();
    Ok(StarProgram { vertex: v, origin, h, pieces, floor, kernel, margin, cells })
}

/// Badness of a triangle with vertices p (in the cell's node order), reference length `hc`:
/// evaluated in a frame centred on p[0] and scaled by hc.
fn triangle_badness_at(p: [[f64; 2]; 3], hc: f64, spec: &Spec, cell: u32) -> f64 {
    let o = p[0];
    let a = [(p[1][0] - o[0]) / hc, (p[1][1] - o[1]) / hc];
    let b = [(p[2][0] - o[0]) / hc, (p[2][1] - o[1]) / hc];
    let area2 = Affine::twice_area(a, b).at(&[0.0, 0.0]);
    if area2.is_nan() || area2 <= 0.0 {
        // Exact predicates said valid, but the floating-point area rounds to zero.
        return f64::INFINITY;
    }
    let mut worst = f64::NEG_INFINITY;
    for &(crit, w) in spec.terms() {
        for_each_piece(crit, a, b, 1.0, w, cell, &mut |pc| worst = worst.max(pc.value(&[0.0, 0.0])));
    }
    worst
}

/// The weighted badness of cell `c` (max over criteria and pieces); +inf when the exact
/// predicates say the cell is not valid.
pub fn cell_badness(mesh: &Mesh, c: usize, spec: &Spec) -> f64 {
    if mesh.kind(c) != CellKind::Triangle || cell_validity(mesh, c) != Validity::Valid {
        return f64::INFINITY;
    }
    let n = mesh.cell(c);
    let p = [mesh.point(n[0] as usize), mesh.point(n[1] as usize), mesh.point(n[2] as usize)];
    triangle_badness_at(p, spec.cell_scale(c), spec, c as u32)
}

/// The badness of cell `c` if vertex `v` (one of its nodes) stood at `x`.
pub fn cell_badness_moved(mesh: &Mesh, c: usize, v: usize, x: [f64; 2], spec: &Spec) -> f64 {
    if mesh.kind(c) != CellKind::Triangle || cell_validity_moved(mesh, c, v, &x) != Validity::Valid {
        return f64::INFINITY;
    }
    let n = mesh.cell(c);
    let pt = |u: u32| if u as usize == v { x } else { mesh.point(u as usize) };
    let p = [pt(n[0]), pt(n[1]), pt(n[2])];
    triangle_badness_at(p, spec.cell_scale(c), spec, c as u32)
}

/// The worst badness over the star of `v`, with `v` at `x` (or where it is, for `None`).
/// Frozen cells are skipped.
pub fn star_badness(mesh: &Mesh, v: usize, x: Option<[f64; 2]>, spec: &Spec) -> f64 {
    let at = x.unwrap_or_else(|| mesh.point(v));
    mesh.cells_of(v)
        .iter()
        .filter(|&&c| !mesh.is_frozen_cell(c as usize))
        .map(|&c| cell_badness_moved(mesh, c as usize, v, at, spec))
        .fold(f64::NEG_INFINITY, f64::max)
}
