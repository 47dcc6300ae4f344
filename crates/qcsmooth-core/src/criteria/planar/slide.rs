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
//!
//! Programs of circle families ([`Spec::circle_solvable`]) are solved by the direct solver on
//! the line ([`crate::qcp::circles::line`]), with the buffers of a [`SlideWorkspace`] reused
//! from vertex to vertex; other criteria, and any program that solver declines, go to the
//! general LP-type driver through [`crate::qcp::OnAffine`].

use super::program::{cell_badness_moved, star_circles_into, star_program_into, StarProgram};
use super::PlanarPiece;
use crate::criteria::placement::{
    solve_with_fallbacks_in, PlaceOptions, PlacementStatus, MARGIN_ACTIVE_TOL, STAY_TOL,
};
use crate::criteria::{Solver, Spec};
use crate::mesh::Mesh;
use crate::qcp::circles::line::{solve_on_line, LineWorkspace};
use crate::qcp::{self, CircleFamily, Halfspace, OnAffine, Solution, Status};
use crate::{Error, Result};

/// What a slide of a planar vertex did.
pub type SlidePlacement = crate::criteria::placement::SlidePlacement<2>;

/// The two boundary neighbours of `v` (the other ends of its boundary edges, interfaces
/// between regions included), when it has exactly two.
pub fn boundary_neighbours(mesh: &Mesh, v: usize) -> Option<[usize; 2]> {
    let mut found = [usize::MAX; 2];
    let mut n = 0;
    for &u in mesh.neighbors(v) {
        // The edge vu lies on the boundary when exactly one cell of v's star contains u, on an
        // interface when two of different regions do.
        let mut on = mesh.cells_of(v).iter().filter(|&&c| mesh.cell(c as usize).contains(&u));
        let feature = match (on.next(), on.next(), on.next()) {
            (Some(_), None, _) => true,
            (Some(&a), Some(&b), None) => mesh.separates(a as usize, b as usize),
            _ => false,
        };
        if feature {
            if n == 2 {
                return None;
            }
            found[n] = u as usize;
            n += 1;
        }
    }
    (n == 2).then_some(found)
}

/// Buffers of [`slide_vertex_in`], reused from vertex to vertex (a sweep keeps one).
#[derive(Clone, Debug, Default)]
pub struct SlideWorkspace {
    prog: StarProgram,
    circles: Vec<CircleFamily>,
    hs: Vec<Halfspace<1>>,
    line: LineWorkspace,
    sol: Option<Solution<1>>,
    /// The general driver's program (the pieces on the line) and workspace.
    restricted: qcp::RestrictBuf<PlanarPiece, 2, 1>,
    qws: qcp::Workspace<1>,
    /// Storage for the next placement's per-cell badness ([`Self::recycle`]).
    cells: Vec<f64>,
}

impl SlideWorkspace {
    /// Hands back a placement's per-cell badness vector, whose storage the next placement
    /// reuses.
    pub fn recycle(&mut self, mut cell_badness: Vec<f64>) {
        cell_badness.clear();
        self.cells = cell_badness;
    }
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
    slide_vertex_in(mesh, v, spec, opts, t_before, check_certificate, &mut SlideWorkspace::default())
}

/// The line's halfspaces for a program in `prog`: the kernel on the line x = s u and the
/// segment's ends (local abscissae `sa` < `sb`) moved inside by the margin, into `hs`.
fn line_halfspaces(prog: &StarProgram, u: [f64; 2], sa: f64, sb: f64, hs: &mut Vec<Halfspace<1>>) {
    hs.clear();
    hs.extend(prog.kernel.iter().filter_map(|k| k.on_affine(&[0.0, 0.0], &[u])));
    hs.push(Halfspace { a: [1.0], b: sb - prog.margin.min(sb).max(0.0) });
    hs.push(Halfspace { a: [-1.0], b: -sa - prog.margin.min(-sa).max(0.0) });
}

/// The direct solve of a circle program on the line (see the module docs): `None` when the
/// program is not one or the solver declines (`ws.prog` then holds no general pieces).
fn slide_by_circles(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ends: [usize; 2],
    check_certificate: bool,
    ws: &mut SlideWorkspace,
) -> Result<Option<(Solution<1>, [f64; 2], bool)>> {
    if !star_circles_into(mesh, v, spec, &mut ws.prog, &mut ws.circles)? || ws.circles.is_empty() {
        return Ok(None);
    }
    let Some((u, sa, sb)) = line_of(mesh, v, &ws.prog, ends)? else { return Ok(None) };
    line_halfspaces(&ws.prog, u, sa, sb, &mut ws.hs);
    let mut sol = ws.sol.take().unwrap_or_else(|| Solution::empty([0.0]));
    if !solve_on_line(&ws.circles, &ws.hs, u, &mut ws.line, &mut sol) {
        ws.sol = Some(sol);
        return Ok(None);
    }
    // The certificate of the program solved (on squares for `max-edge`: before converting back).
    let verified = check_certificate && {
        let fams: Vec<OnAffine<'_, _, 2, 1>> =
            ws.circles.iter().map(|p| OnAffine { family: p, p0: [0.0, 0.0], basis: [u] }).collect();
        qcp::verify(&fams, &ws.hs, &sol, qcp::CERTIFICATE_TOL).is_ok()
    };
    if spec.squared_circles() {
        if !(sol.t > 0.0) {
            ws.sol = Some(sol);
            return Ok(None);
        }
        sol.t = sol.t.sqrt();
        let inv = 0.5 / sol.t;
        for m in &mut sol.mu {
            *m *= inv;
        }
    }
    Ok(Some((sol, u, verified)))
}

/// The unit direction u of the segment's line in the local frame of `prog` and the local
/// abscissae of its ends `ends` along u (`None`-free: an error when they coincide).
fn line_of(
    mesh: &Mesh,
    v: usize,
    prog: &StarProgram,
    [a, b]: [usize; 2],
) -> Result<Option<([f64; 2], f64, f64)>> {
    let local = |p: [f64; 2]| [(p[0] - prog.origin[0]) / prog.h, (p[1] - prog.origin[1]) / prog.h];
    let (la, lb) = (local(mesh.point(a)), local(mesh.point(b)));
    let e = [lb[0] - la[0], lb[1] - la[1]];
    let len = (e[0] * e[0] + e[1] * e[1]).sqrt();
    if !(len > 0.0) {
        return Err(Error::InvalidOption(format!("vertex {v}: its boundary neighbours coincide")));
    }
    let u = [e[0] / len, e[1] / len];
    let (sa, sb) = (la[0] * u[0] + la[1] * u[1], lb[0] * u[0] + lb[1] * u[1]);
    Ok(Some((u, sa, sb)))
}

/// [`slide_vertex`] with its buffers in `ws`.
pub fn slide_vertex_in(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
    ws: &mut SlideWorkspace,
) -> Result<SlidePlacement> {
    let here: [f64; 2] = mesh.point(v);
    let mut out = SlidePlacement::staying(here, t_before);
    if !mesh.can_slide(v) {
        return Ok(out);
    }
    let Some([a, b]) = boundary_neighbours(mesh, v) else { return Ok(out) };
    out.cell_badness = std::mem::take(&mut ws.cells);
    let direct = if opts.solver == Solver::LpType && spec.circle_solvable() {
        slide_by_circles(mesh, v, spec, [a, b], check_certificate, ws)?
    } else {
        None
    };
    if let Some((sol, u, verified)) = direct {
        out.verified = verified;
        // The program's objective at the current position (on squares for `max-edge`).
        let q0 = ws
            .circles
            .iter()
            .map(|f| f.num(&[0.0, 0.0]) / f.den(&[0.0, 0.0]))
            .fold(f64::NEG_INFINITY, f64::max);
        let q0 = if spec.squared_circles() { q0.sqrt() } else { q0 };
        let r = finish(mesh, v, spec, &ws.prog, &ws.hs, &sol, u, t_before, q0.max(ws.prog.floor), out);
        ws.sol = Some(sol);
        return r;
    }
    let prog = &mut ws.prog;
    star_program_into(mesh, v, spec, prog)?;
    let Some((u, sa, sb)) = line_of(mesh, v, prog, [a, b])? else { return Ok(out) };
    let fams = ws.restricted.take(&prog.pieces, [0.0, 0.0], [u]);
    // The kernel on the line, and the segment's ends moved inside by the margin.
    line_halfspaces(prog, u, sa, sb, &mut ws.hs);
    let mut sol = ws.sol.take().unwrap_or_else(|| Solution::empty([0.0]));
    solve_with_fallbacks_in(&mut ws.qws, &fams, &ws.hs, [0.0], opts, &mut sol);
    if check_certificate && sol.status == Status::Optimal {
        out.verified = qcp::verify(&fams, &ws.hs, &sol, qcp::CERTIFICATE_TOL).is_ok();
    }
    ws.restricted.put(fams);
    let obj_here = prog.objective(&[0.0, 0.0]);
    let r = finish(mesh, v, spec, prog, &ws.hs, &sol, u, t_before, obj_here, out);
    ws.sol = Some(sol);
    r
}

/// The placement from the solution `sol` of the slide program of `prog` on the line x = s u
/// with halfspaces `hs`: the exact acceptance rules (see the module docs).
#[allow(clippy::too_many_arguments)]
fn finish(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    prog: &StarProgram,
    hs: &[Halfspace<1>],
    sol: &Solution<1>,
    u: [f64; 2],
    t_before: f64,
    obj_here: f64,
    mut out: SlidePlacement,
) -> Result<SlidePlacement> {
    let here = out.x;
    out.approximate = sol.status != Status::Optimal;
    let t_opt = sol.t.max(prog.floor);
    out.t_opt = t_opt;
    let s = sol.x[0];
    if !(s.is_finite() && t_opt.is_finite()) {
        out.status = PlacementStatus::Rejected;
        return Ok(out);
    }
    out.on_margin = hs.iter().any(|h| -h.violation(&sol.x) <= MARGIN_ACTIVE_TOL * h.a[0].abs());
    let t_here = t_before.min(obj_here);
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
