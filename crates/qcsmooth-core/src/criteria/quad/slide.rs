//! Sliding a boundary vertex of a quad or mixed triangle/quad mesh along its straight boundary
//! segment: the star's program ([`super::program`]) restricted to the segment's line.
//!
//! A segment vertex v (two boundary edges va and vb, a, v, b collinear, decided exactly by
//! [`crate::mesh::features`]; [`Mesh::can_slide`]) may move along the line ab without changing
//! the domain. Its program is the star's program of [`super::program::quad_star_program_into`]
//! — the same pieces, the same shrunk kernel and convexity halfplanes — composed with x = s u,
//! u the unit direction of b − a in the local frame ([`crate::qcp::OnAffine`]), plus the two
//! halfspaces that keep v strictly between a and b (moved inside by the kernel margin, never
//! past the current position): a program in one variable. It is solved as the star's own
//! program would be ([`super::place`]): quasi-convex programs by the general LP-type driver
//! with its fallbacks (LP-type of dimension 2, certified), programs with the inradius piece by
//! the primal descent, the others (not quasi-convex: `max-angle`, `min-scaled-jacobian`,
//! `max-cross-ratio`, `max-opposite-angle-sum`) by the local descent from the current position
//! (marked approximate: on a line the lifting has nothing to lift, and the descent is a local
//! method). The candidate is accepted by the rules of every placement: exact validity of every
//! cell of the star (triangles positively oriented, quads strictly convex), its worst badness
//! does not rise, and an optimal vertex stays.
//!
//! The mesh is not modified: the caller applies the move ([`Mesh::set_point`]) and takes the
//! star's new per-cell badness from [`SlidePlacement::cell_badness`].

use super::place::INRADIUS_DESCENT_ITERS;
use super::program::{moved_cell_badness, quad_star_program_into, QuadStarProgram};
use super::StarForm;
use crate::criteria::placement::{
    solve_with_fallbacks, PlaceOptions, PlacementStatus, SlidePlacement, MARGIN_ACTIVE_TOL, STAY_TOL,
};
use crate::criteria::planar::place::LOCAL_DESCENT_ITERS;
use crate::criteria::{Solver, Spec};
use crate::mesh::Mesh;
use crate::qcp::{self, Family, FamilyKind, Halfspace, OnAffine, Status};
use crate::{Error, Result};

/// Buffers of [`slide_quad_vertex_in`], reused from vertex to vertex (a sweep keeps one).
#[derive(Clone, Debug, Default)]
pub struct QuadSlideWorkspace {
    prog: QuadStarProgram,
    hs: Vec<Halfspace<1>>,
}

impl QuadSlideWorkspace {
    /// The program of the last vertex slid (its full planar program; the slide restricts it
    /// to the line).
    pub fn program(&self) -> &QuadStarProgram {
        &self.prog
    }
}

/// The two boundary neighbours of `v`: the other ends of the edges of its star's cells (a
/// cell's edges through v join it to the nodes before and after it in the cell) that belong
/// to one cell only, when there are exactly two. (A quad's node opposite v is no edge
/// neighbour.)
pub fn quad_boundary_neighbours(mesh: &Mesh, v: usize) -> Option<[usize; 2]> {
    let mut ends: Vec<(u32, u32)> = Vec::with_capacity(2 * mesh.cells_of(v).len());
    for &c in mesh.cells_of(v) {
        let n = mesh.cell(c as usize);
        let i = n.iter().position(|&u| u as usize == v)?;
        let k = n.len();
        for u in [n[(i + 1) % k], n[(i + k - 1) % k]] {
            match ends.iter_mut().find(|e| e.0 == u) {
                Some(e) => e.1 += 1,
                None => ends.push((u, 1)),
            }
        }
    }
    let mut once = ends.iter().filter(|e| e.1 == 1).map(|e| e.0 as usize);
    let (a, b) = (once.next()?, once.next()?);
    once.next().is_none().then_some([a, b])
}

/// The slide of segment vertex `v` of a quad or mixed mesh along its boundary line, given its
/// star's current worst `t_before` (the maximum of [`super::program::moved_cell_badness`]
/// over its non-frozen cells, as [`super::program::star_badness`] computes it), with buffers
/// in `ws`. `check_certificate` verifies a certified solve's certificate independently
/// ([`qcp::verify`], on the restricted program). The mesh is not modified. A vertex that
/// cannot slide ([`Mesh::can_slide`], or without exactly two boundary neighbours) stays with
/// status [`PlacementStatus::Fixed`].
pub fn slide_quad_vertex_in(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
    ws: &mut QuadSlideWorkspace,
) -> Result<SlidePlacement<2>> {
    if v >= mesh.n_vertices() {
        return Err(Error::InvalidOption(format!(
            "vertex {v} does not exist (the mesh has {} vertices)",
            mesh.n_vertices()
        )));
    }
    let here: [f64; 2] = mesh.point(v);
    let mut out = SlidePlacement::staying(here, t_before);
    if !mesh.can_slide(v) || mesh.cells_of(v).is_empty() {
        return Ok(out);
    }
    let Some([a, b]) = quad_boundary_neighbours(mesh, v) else { return Ok(out) };
    let QuadSlideWorkspace { prog, hs } = ws;
    quad_star_program_into(mesh, v, spec, prog)?;
    // The line in the local frame: direction u, abscissae sa < sb of the neighbours.
    let (la, lb) = (prog.to_local(&mesh.point(a)), prog.to_local(&mesh.point(b)));
    let e = [lb[0] - la[0], lb[1] - la[1]];
    let len = e[0].hypot(e[1]);
    if !(len > 0.0) {
        return Err(Error::InvalidOption(format!("vertex {v}: its boundary neighbours coincide")));
    }
    let u = [e[0] / len, e[1] / len];
    let (sa, sb) = (la[0] * u[0] + la[1] * u[1], lb[0] * u[0] + lb[1] * u[1]);
    hs.clear();
    hs.extend(prog.kernel.iter().filter_map(|k| k.on_affine(&[0.0, 0.0], &[u])));
    hs.push(Halfspace { a: [1.0], b: sb - prog.margin.min(sb).max(0.0) });
    hs.push(Halfspace { a: [-1.0], b: -sa - prog.margin.min(-sa).max(0.0) });
    if prog.pieces.is_empty() {
        out.status = PlacementStatus::Optimal;
        out.t_opt = prog.floor;
        return Ok(out);
    }
    let fams: Vec<OnAffine<'_, _, 2, 1>> =
        prog.pieces.iter().map(|p| OnAffine { family: p, p0: [0.0, 0.0], basis: [u] }).collect();
    let local = prog.pieces.iter().any(|p| p.kind() == FamilyKind::NotQuasiConvex);
    let kinked = prog.pieces.iter().any(|p| matches!(p.form, StarForm::Inradius(_)));
    let sol = if local {
        let o = qcp::DescentOptions { max_iters: LOCAL_DESCENT_ITERS, ..Default::default() };
        qcp::solve_descent(&fams, hs, [0.0], &o)
    } else if kinked && opts.solver == Solver::LpType {
        let o = qcp::DescentOptions { max_iters: INRADIUS_DESCENT_ITERS, ..Default::default() };
        qcp::solve_descent(&fams, hs, [0.0], &o)
    } else {
        solve_with_fallbacks(&fams, hs, [0.0], opts)
    };
    out.approximate = local || sol.status != Status::Optimal;
    if check_certificate && !local && sol.status == Status::Optimal {
        out.verified = qcp::verify(&fams, hs, &sol, qcp::CERTIFICATE_TOL).is_ok();
    }
    let s = sol.x[0];
    let y = [s * u[0], s * u[1]];
    let t_opt = prog.objective(&y);
    out.t_opt = t_opt;
    if !(s.is_finite() && t_opt.is_finite()) {
        out.status = PlacementStatus::Rejected;
        return Ok(out);
    }
    out.on_margin = hs.iter().any(|h| -h.violation(&sol.x) <= MARGIN_ACTIVE_TOL * h.a[0].abs());
    let t_here = t_before.min(prog.objective(&[0.0, 0.0]));
    if t_opt >= t_here - STAY_TOL * (1.0 + t_here.abs()) {
        out.status = if out.approximate { PlacementStatus::Unsolved } else { PlacementStatus::Optimal };
        return Ok(out);
    }
    let cand = prog.to_global(&y);
    let badness = mesh.cells_of(v).iter().map(|&c| {
        let c = c as usize;
        if mesh.is_frozen_cell(c) {
            f64::NEG_INFINITY
        } else {
            moved_cell_badness(mesh, c, v, cand, spec).unwrap_or(f64::INFINITY)
        }
    });
    Ok(out.judge(here, cand, prog.h, t_before, badness))
}
