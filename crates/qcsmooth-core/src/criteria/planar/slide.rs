//! Sliding a boundary vertex along its straight boundary segment: the star's program restricted
//! to the segment's line.
//!
//! A segment vertex v (two boundary edges va, vb with a, v, b collinear, decided exactly,
//! [`crate::mesh::features`]) may move along the line ab without changing the domain. Its
//! program is the star's program ([`super::program::star_program_into`]: the same pieces and
//! the same shrunk kernel) restricted to x = s u, u the unit direction of b − a in the local
//! frame ([`crate::qcp::OnAffine`]), plus the two halfspaces that keep v strictly between a
//! and b (moved inside by the kernel margin, never past the current position): a program of
//! dimension 1, LP-type of dimension 2, solved to its global optimum with a certificate like any
//! other. The candidate is accepted by the rules of every placement (exact validity of the
//! star, its worst badness does not rise, an optimal vertex stays).

use super::program::{cell_badness_moved, star_program_into, StarProgram};
use crate::criteria::placement::{
    solve_with_fallbacks, PlaceOptions, PlacementStatus, MARGIN_ACTIVE_TOL, STAY_TOL,
};
use crate::criteria::Spec;
use crate::mesh::Mesh;
use crate::qcp::{self, Halfspace, OnAffine, Status};
use crate::{Error, Result};

/// What a slide of a planar vertex did.
pub type SlidePlacement = crate::criteria::placement::SlidePlacement<2>;

/// The two boundary neighbours of `v` (the other ends of its boundary edges), when it has
/// exactly two.
pub fn boundary_neighbours(mesh: &Mesh, v: usize) -> Option<[usize; 2]> {
    let mut found = [usize::MAX; 2];
    let mut n = 0;
    for &u in mesh.neighbors(v) {
        // The edge vu lies on the boundary when exactly one cell of v's star contains u.
        let uses = mesh.cells_of(v).iter().filter(|&&c| mesh.cell(c as usize).contains(&u)).count();
        if uses == 1 {
            if n == 2 {
                return None;
            }
            found[n] = u as usize;
            n += 1;
        }
    }
    (n == 2).then_some(found)
}

/// The placement of segment vertex `v` along its boundary line, given its star's current worst
/// `t_before` (see the module docs).
pub fn slide_vertex(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
) -> Result<SlidePlacement> {
    let here: [f64; 2] = mesh.point(v);
    let mut out = SlidePlacement::staying(here, t_before);
    if !mesh.can_slide(v) {
        return Ok(out);
    }
    let Some([a, b]) = boundary_neighbours(mesh, v) else { return Ok(out) };
    let mut prog = StarProgram::default();
    star_program_into(mesh, v, spec, &mut prog)?;
    let local = |p: [f64; 2]| [(p[0] - prog.origin[0]) / prog.h, (p[1] - prog.origin[1]) / prog.h];
    let (la, lb) = (local(mesh.point(a)), local(mesh.point(b)));
    let e = [lb[0] - la[0], lb[1] - la[1]];
    let len = (e[0] * e[0] + e[1] * e[1]).sqrt();
    if !(len > 0.0) {
        return Err(Error::InvalidOption(format!("vertex {v}: its boundary neighbours coincide")));
    }
    let u = [e[0] / len, e[1] / len];
    let fams: Vec<OnAffine<'_, _, 2, 1>> =
        prog.pieces.iter().map(|p| OnAffine { family: p, p0: [0.0, 0.0], basis: [u] }).collect();
    // The kernel on the line, and the segment's ends moved inside by the margin.
    let mut hs: Vec<Halfspace<1>> =
        prog.kernel.iter().filter_map(|k| k.on_affine(&[0.0, 0.0], &[u])).collect();
    let (sa, sb) = (la[0] * u[0] + la[1] * u[1], lb[0] * u[0] + lb[1] * u[1]);
    hs.push(Halfspace { a: [1.0], b: sb - prog.margin.min(sb).max(0.0) });
    hs.push(Halfspace { a: [-1.0], b: -sa - prog.margin.min(-sa).max(0.0) });
    let sol = solve_with_fallbacks(&fams, &hs, [0.0], opts);
    out.approximate = sol.status != Status::Optimal;
    if check_certificate && sol.status == Status::Optimal {
        out.verified = qcp::verify(&fams, &hs, &sol, qcp::CERTIFICATE_TOL).is_ok();
    }
    let t_opt = sol.t.max(prog.floor);
    out.t_opt = t_opt;
    let s = sol.x[0];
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
    let cand = prog.to_global(&[s * u[0], s * u[1]]);
    let badness = mesh.cells_of(v).iter().map(|&c| {
        let c = c as usize;
        if mesh.is_frozen_cell(c) {
            f64::NEG_INFINITY
        } else {
            cell_badness_moved(mesh, c, v, cand, spec)
        }
    });
    Ok(out.judge(here, cand, prog.h, t_before, badness))
}
