//! Sliding a boundary vertex of a tetrahedral mesh within its flat facet or along its straight
//! feature edge: the star's program restricted to the plane or the line.
//!
//! A facet vertex ([`crate::mesh::VertexKind::Facet`]: its boundary triangles in one plane,
//! decided exactly) moves within that plane, a feature-edge vertex (two planes) along their
//! line, so the domain is unchanged. Its program is the star's program
//! ([`super::program::simplex_star_program_into`]: the same pieces and shrunk kernel) on
//! x = B s with B an orthonormal basis of the plane (K = 2) or the line's direction (K = 1)
//! ([`crate::qcp::OnAffine`]); a feature-edge vertex also stays strictly between its two
//! neighbours on the edge. The kernel keeps every tetrahedron of the star valid, and with them
//! the boundary triangles, which are their faces. Solved to its global optimum with a
//! certificate (LP-type of dimension K+1) and accepted by the rules of every placement.

use super::pieces::{as_powquad_into, SpatialPiece};
use super::program::{simplex_star_program_into, SimplexProgram};
use super::simplex_cell_badness;
use crate::criteria::placement::{
    solve_with_fallbacks_in, PlaceOptions, PlacementStatus, Solver, KERNEL_MARGIN, MARGIN_ACTIVE_TOL,
    STAY_TOL,
};
use crate::criteria::Spec;
use crate::geom::{orient3d, Sign};
use crate::mesh::{Mesh, VertexKind};
use crate::qcp::{self, Halfspace, Status};
use crate::Result;

/// What a slide of a tetrahedral mesh's vertex did.
pub type SpatialSlide = crate::criteria::placement::SlidePlacement<3>;

/// The boundary triangles around `v`: faces of its star used by one tetrahedron of it, or by
/// two of different regions (an interface, [`Mesh::separates`]).
fn boundary_faces_into(mesh: &Mesh, v: usize, faces: &mut Vec<([u32; 3], u32)>, out: &mut Vec<[u32; 3]>) {
    faces.clear();
    out.clear();
    for &c in mesh.cells_of(v) {
        let n = mesh.cell(c as usize);
        for f in crate::mesh::CellKind::Tetra.facets() {
            let t = [n[f[0]], n[f[1]], n[f[2]]];
            if t.contains(&(v as u32)) {
                let mut k = t;
                k.sort_unstable();
                faces.push((k, c));
            }
        }
    }
    faces.sort_unstable();
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j].0 == faces[i].0 {
            j += 1;
        }
        if j - i == 1 || (j - i == 2 && mesh.separates(faces[i].1 as usize, faces[i + 1].1 as usize)) {
            out.push(faces[i].0);
        }
        i = j;
    }
}

/// The neighbours of feature-edge vertex `v` on its edge: the other ends of the boundary edges
/// shared by two boundary triangles in different planes (exact predicates).
fn crease_neighbours(mesh: &Mesh, v: usize, faces: &[[u32; 3]]) -> smallvec::SmallVec<[usize; 4]> {
    let p = |u: u32| mesh.point::<3>(u as usize);
    let mut out = smallvec::SmallVec::new();
    for &u in mesh.neighbors(v) {
        let mut on = faces.iter().filter(|f| f.contains(&u));
        let (Some(f), Some(g), None) = (on.next(), on.next(), on.next()) else {
            continue;
        };
        let coplanar = g.iter().all(|&w| orient3d(p(f[0]), p(f[1]), p(f[2]), p(w)) == Sign::Zero);
        if !coplanar {
            out.push(u as usize);
        }
    }
    out
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// Solves the restricted program on x = B s (K columns) with extra halfspaces in s: the
/// solution, whether its certificate verified (when `check`), whether it sits on a margin.
/// The storage of the restricted programs of one subspace dimension K.
#[derive(Debug)]
struct OnSubspace<const K: usize> {
    hs: Vec<Halfspace<K>>,
    powquad: Vec<qcp::powquad::PowQuad<K>>,
    /// The program's pieces restricted to the subspace (general and local programs).
    restricted: qcp::RestrictBuf<SpatialPiece<3>, 3, K>,
    qws: qcp::Workspace<K>,
    sol: qcp::Solution<K>,
}

impl<const K: usize> Default for OnSubspace<K> {
    fn default() -> Self {
        OnSubspace {
            hs: Vec::new(),
            powquad: Vec::new(),
            restricted: Default::default(),
            qws: qcp::Workspace::new(),
            sol: qcp::Solution::empty([0.0; K]),
        }
    }
}

/// Reusable storage of [`slide_simplex_vertex_in`]: a sweep's slides of `min-mean-ratio` and
/// `min-volume-length` programs (the dedicated solver) allocate nothing once it is warm.
#[derive(Debug, Default)]
pub struct SpatialSlideWorkspace {
    prog: SimplexProgram<3>,
    faces: Vec<([u32; 3], u32)>,
    boundary: Vec<[u32; 3]>,
    full: Vec<qcp::powquad::PowQuad<3>>,
    pq: qcp::powquad::PowQuadWorkspace,
    plane: OnSubspace<2>,
    line: OnSubspace<1>,
    /// Storage for the next placement's per-cell badness ([`Self::recycle`]).
    cells: Vec<f64>,
}

impl SpatialSlideWorkspace {
    /// Hands back a placement's per-cell badness vector, whose storage the next placement
    /// reuses.
    pub fn recycle(&mut self, mut cell_badness: Vec<f64>) {
        cell_badness.clear();
        self.cells = cell_badness;
    }
}

/// The program restricted to the subspace spanned by `basis` through the vertex, with the
/// `extra` halfspaces, solved into `on.sol`; (verified, on_margin).
#[allow(clippy::too_many_arguments)]
fn solve_on<const K: usize>(
    prog: &SimplexProgram<3>,
    basis: [[f64; 3]; K],
    extra: &[Halfspace<K>],
    opts: &PlaceOptions,
    check: bool,
    full: &mut Vec<qcp::powquad::PowQuad<3>>,
    pq: &mut qcp::powquad::PowQuadWorkspace,
    on: &mut OnSubspace<K>,
) -> (bool, bool) {
    let OnSubspace { hs, powquad, restricted, qws, sol } = on;
    hs.clear();
    hs.extend(prog.kernel.iter().filter_map(|k| k.on_affine(&[0.0; 3], &basis)));
    hs.extend_from_slice(extra);
    // A program with non-quasi-convex pieces (`criteria::spatial::local`) is not LP-type:
    // the local descent from the current position, never certified.
    let local = prog.pieces.iter().any(|p| p.is_local());
    let mut general = None;
    if local {
        let o = qcp::DescentOptions { max_iters: super::local::LOCAL_ITERS, ..Default::default() };
        let fams = restricted.take(&prog.pieces, [0.0; 3], basis);
        qcp::solve_descent_into(qws, &fams, hs, [0.0; K], &o, sol);
        sol.status = Status::Approximate;
        general = Some(fams);
    } else {
        // A volume-length program restricted to the plane or line is again one
        // (`qcp::powquad`): its dedicated solver first, as for an interior vertex.
        let dedicated = opts.solver == Solver::LpType && as_powquad_into(&prog.pieces, full) && {
            powquad.clear();
            powquad.extend(full.iter().map(|f| f.on_affine(&[0.0; 3], &basis)));
            powquad.iter().all(|f| f.is_valid())
                && qcp::powquad::solve_powquad_into(pq, powquad, hs, [0.0; K], &[], sol)
        };
        if !dedicated {
            let fams = restricted.take(&prog.pieces, [0.0; 3], basis);
            solve_with_fallbacks_in(qws, &fams, hs, [0.0; K], opts, sol);
            general = Some(fams);
        }
    }
    let on_margin = hs.iter().any(|h| {
        let n = h.a.iter().map(|c| c * c).sum::<f64>().sqrt();
        -h.violation(&sol.x) <= MARGIN_ACTIVE_TOL * n
    });
    let verified = check && sol.status == Status::Optimal && {
        let fams = general.take().unwrap_or_else(|| restricted.take(&prog.pieces, [0.0; 3], basis));
        let ok = qcp::verify(&fams, hs, sol, qcp::CERTIFICATE_TOL).is_ok();
        general = Some(fams);
        ok
    };
    if let Some(fams) = general {
        restricted.put(fams);
    }
    (verified, on_margin)
}

/// The placement of facet or feature-edge vertex `v` of a tetrahedral mesh within its plane or
/// along its line, given its star's current worst `t_before` (see the module docs).
pub fn slide_simplex_vertex(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
) -> Result<SpatialSlide> {
    slide_simplex_vertex_in(mesh, v, spec, opts, t_before, check_certificate, &mut Default::default())
}

/// [`slide_simplex_vertex`] with reused storage.
pub fn slide_simplex_vertex_in(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
    ws: &mut SpatialSlideWorkspace,
) -> Result<SpatialSlide> {
    let here: [f64; 3] = mesh.point(v);
    let mut out = SpatialSlide::staying(here, t_before);
    if !mesh.can_slide(v) || mesh.dim() != 3 {
        return Ok(out);
    }
    out.cell_badness = std::mem::take(&mut ws.cells);
    let SpatialSlideWorkspace { prog, faces: scratch, boundary: faces, full, pq, plane, line, .. } = ws;
    boundary_faces_into(mesh, v, scratch, faces);
    let Some(first) = faces.first() else { return Ok(out) };
    simplex_star_program_into(mesh, v, spec, prog);
    let prog = &*prog;
    let margin = KERNEL_MARGIN * spec.vertex_scale(v) / prog.h;
    let local = |u: usize| {
        let p: [f64; 3] = mesh.point(u);
        [(p[0] - prog.origin[0]) / prog.h, (p[1] - prog.origin[1]) / prog.h, (p[2] - prog.origin[2]) / prog.h]
    };
    // (the solution's coordinates along the subspace's directions: two in a plane, one on a line)
    let (sol_x, t, approximate, verified, on_margin, dir): ([f64; 2], f64, bool, bool, bool, [[f64; 3]; 2]) =
        match mesh.vertex_kind(v) {
            VertexKind::Facet => {
                let mut others = first.iter().map(|&u| u as usize).filter(|&u| u != v);
                let (Some(oa), Some(ob)) = (others.next(), others.next()) else { return Ok(out) };
                let (a, b) = (local(oa), local(ob));
                // An orthonormal basis of the plane: the vertex is the frame's origin, a and b
                // two other vertices of one of its boundary triangles.
                let e1 = unit(a);
                let bd = b[0] * e1[0] + b[1] * e1[1] + b[2] * e1[2];
                let e2 = unit([b[0] - bd * e1[0], b[1] - bd * e1[1], b[2] - bd * e1[2]]);
                let (ver, m) = solve_on::<2>(prog, [e1, e2], &[], opts, check_certificate, full, pq, plane);
                let sol = &plane.sol;
                (sol.x, sol.t, sol.status != Status::Optimal, ver, m, [e1, e2])
            }
            VertexKind::FeatureEdge => {
                let ends = crease_neighbours(mesh, v, faces);
                if ends.len() != 2 {
                    return Ok(out);
                }
                let (a, b) = (local(ends[0]), local(ends[1]));
                let u = unit([b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
                let sa = a[0] * u[0] + a[1] * u[1] + a[2] * u[2];
                let sb = b[0] * u[0] + b[1] * u[1] + b[2] * u[2];
                // Strictly between the two neighbours on the edge (sa < 0 < sb), by the margin.
                let extra = [
                    Halfspace { a: [1.0], b: sb - margin.min(sb).max(0.0) },
                    Halfspace { a: [-1.0], b: -sa - margin.min(-sa).max(0.0) },
                ];
                let (ver, m) = solve_on::<1>(prog, [u], &extra, opts, check_certificate, full, pq, line);
                let sol = &line.sol;
                ([sol.x[0], 0.0], sol.t, sol.status != Status::Optimal, ver, m, [u, [0.0; 3]])
            }
            _ => return Ok(out),
        };
    out.approximate = approximate;
    out.verified = verified;
    out.on_margin = on_margin;
    let t_opt = prog.badness_of(t.max(prog.floor));
    out.t_opt = t_opt;
    if !(sol_x.iter().all(|c| c.is_finite()) && t_opt.is_finite()) {
        out.status = PlacementStatus::Rejected;
        return Ok(out);
    }
    let t_here = t_before.min(prog.objective_badness(&[0.0; 3]));
    if t_opt >= t_here - STAY_TOL * (1.0 + t_here.abs()) {
        out.status = if out.approximate { PlacementStatus::Unsolved } else { PlacementStatus::Optimal };
        return Ok(out);
    }
    let mut y = [0.0; 3];
    for (s, d) in sol_x.iter().zip(&dir) {
        for i in 0..3 {
            y[i] += s * d[i];
        }
    }
    let cand = prog.to_global(&y);
    let badness = mesh.cells_of(v).iter().map(|&c| {
        let c = c as usize;
        if mesh.is_frozen_cell(c) {
            f64::NEG_INFINITY
        } else {
            simplex_cell_badness::<3>(mesh, c, spec, Some((v, cand)))
        }
    });
    Ok(out.judge(here, cand, prog.h, t_before, badness))
}
