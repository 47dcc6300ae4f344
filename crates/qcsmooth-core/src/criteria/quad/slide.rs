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
//! the primal descent, the lifted programs ([`Spec::lifted`]: `max-angle`, alone or with the
//! circle criteria, `max-edge`, `max-diameter`) exactly on the line ([`solve_lifted_on_line`]:
//! not approximate, but without an independently verified certificate), the others (not
//! quasi-convex: `min-scaled-jacobian`, `max-cross-ratio`, `max-opposite-angle-sum`) by the
//! local descent from the current position (marked approximate: a local method). The
//! candidate is accepted by the rules of every placement: exact validity of every cell of the
//! star (triangles positively oriented, quads strictly convex), its worst badness does not
//! rise, and an optimal vertex stays.
//!
//! The mesh is not modified: the caller applies the move ([`Mesh::set_point`]) and takes the
//! star's new per-cell badness from [`SlidePlacement::cell_badness`].

use super::place::{lifted_of, INRADIUS_DESCENT_ITERS};
use super::program::{moved_cell_badness, quad_star_program_into, QuadStarProgram};
use super::{StarForm, StarPiece};
use crate::criteria::placement::{
    solve_with_fallbacks_in, PlaceOptions, PlacementStatus, SlidePlacement, MARGIN_ACTIVE_TOL, STAY_TOL,
};
use crate::criteria::planar::place::LOCAL_DESCENT_ITERS;
use crate::criteria::{Solver, Spec};
use crate::mesh::Mesh;
use crate::qcp::{self, Family, FamilyKind, Halfspace, LiftedFamily, Status};
use crate::{Error, Result};

/// Buffers of [`slide_quad_vertex_in`], reused from vertex to vertex (a sweep keeps one).
#[derive(Clone, Debug, Default)]
pub struct QuadSlideWorkspace {
    prog: QuadStarProgram,
    hs: Vec<Halfspace<1>>,
    lifted: Vec<LiftedFamily>,
    /// The program's pieces on the line, the solvers' workspace and the solution.
    restricted: qcp::RestrictBuf<StarPiece, 2, 1>,
    qws: qcp::Workspace<1>,
    sol: Option<qcp::Solution<1>>,
    /// Storage for the next placement's per-cell badness ([`Self::recycle`]).
    cells: Vec<f64>,
}

impl QuadSlideWorkspace {
    /// Hands back a placement's per-cell badness vector, whose storage the next placement
    /// reuses.
    pub fn recycle(&mut self, mut cell_badness: Vec<f64>) {
        cell_badness.clear();
        self.cells = cell_badness;
    }

    /// The program of the last vertex slid (its full planar program; the slide restricts it
    /// to the line).
    pub fn program(&self) -> &QuadStarProgram {
        &self.prog
    }
}

/// The two boundary neighbours of `v`: the other ends of the edges of its star's cells (a
/// cell's edges through v join it to the nodes before and after it in the cell) that belong
/// to one cell only, or to two of different regions (an interface), when there are exactly
/// two. (A quad's node opposite v is no edge neighbour.)
pub fn quad_boundary_neighbours(mesh: &Mesh, v: usize) -> Option<[usize; 2]> {
    // (the other end, how many cells use the edge, the first of them, whether two of
    // different regions do)
    let mut ends: smallvec::SmallVec<[(u32, u32, u32, bool); 16]> = smallvec::SmallVec::new();
    for &c in mesh.cells_of(v) {
        let n = mesh.cell(c as usize);
        let i = n.iter().position(|&u| u as usize == v)?;
        let k = n.len();
        for u in [n[(i + 1) % k], n[(i + k - 1) % k]] {
            match ends.iter_mut().find(|e| e.0 == u) {
                Some(e) => {
                    e.1 += 1;
                    e.3 = mesh.separates(e.2 as usize, c as usize);
                }
                None => ends.push((u, 1, c, false)),
            }
        }
    }
    let mut once = ends.iter().filter(|e| e.1 == 1 || (e.1 == 2 && e.3)).map(|e| e.0 as usize);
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
    out.cell_badness = std::mem::take(&mut ws.cells);
    let QuadSlideWorkspace { prog, hs, lifted, restricted, qws, sol: sol_buf, .. } = ws;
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
    let fams = restricted.take(&prog.pieces, [0.0, 0.0], [u]);
    let sol = sol_buf.get_or_insert_with(|| qcp::Solution::empty([0.0]));
    let mut local = prog.pieces.iter().any(|p| p.kind() == FamilyKind::NotQuasiConvex);
    let kinked = prog.pieces.iter().any(|p| matches!(p.form, StarForm::Inradius(_)));
    let exact = if local && spec.lifted() && opts.solver == Solver::LpType && lifted_of(prog, lifted) {
        let (lo, hi) = interval_of(hs);
        solve_lifted_on_line(lifted, u, lo, hi, prog.floor)
    } else {
        None
    };
    if let Some((s, t, _)) = exact {
        local = false;
        sol.reset([s]);
        sol.status = Status::Optimal;
        sol.t = t;
    } else if local {
        let o = qcp::DescentOptions { max_iters: LOCAL_DESCENT_ITERS, ..Default::default() };
        qcp::solve_descent_into(qws, &fams, hs, [0.0], &o, sol);
    } else if kinked && opts.solver == Solver::LpType {
        let o = qcp::DescentOptions { max_iters: INRADIUS_DESCENT_ITERS, ..Default::default() };
        qcp::solve_descent_into(qws, &fams, hs, [0.0], &o, sol);
    } else {
        solve_with_fallbacks_in(qws, &fams, hs, [0.0], opts, sol);
    }
    let sol = &*sol;
    // (A lifted program whose search could not decide fell back to the local descent.)
    out.approximate = local || sol.status != Status::Optimal;
    if check_certificate && exact.is_none() && !local && sol.status == Status::Optimal {
        out.verified = qcp::verify(&fams, hs, sol, qcp::CERTIFICATE_TOL).is_ok();
    }
    restricted.put(fams);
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
    // As for a free vertex: when the star's worst is an x-independent piece (the floor),
    // the slide still improves the pieces it moves.
    let improves = t_opt < t_here - STAY_TOL * (1.0 + t_here.abs())
        || (prog.floor > f64::NEG_INFINITY && {
            let (moved_opt, moved_here) = (prog.movable(&y), prog.movable(&[0.0, 0.0]));
            prog.floor >= moved_here && moved_opt < moved_here - STAY_TOL * (1.0 + moved_here.abs())
        });
    if !improves {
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

/// The interval [lo, hi] of the halfspaces a σ ≤ b of a program on a line.
fn interval_of(hs: &[Halfspace<1>]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for h in hs {
        let a = h.a[0];
        if a > 0.0 {
            hi = hi.min(h.b / a);
        } else if a < 0.0 {
            lo = lo.max(h.b / a);
        }
    }
    (lo, hi)
}

/// Disjoint intervals of a line (inline: there are rarely more than a few).
type Intervals = smallvec::SmallVec<[(f64, f64); 8]>;

/// The points σ of [lo, hi] where A σ² + B σ + C ≤ 0: at most two intervals, into `out`.
fn allowed(a: f64, b: f64, c: f64, lo: f64, hi: f64, out: &mut Intervals) {
    out.clear();
    let mut push = |l: f64, h: f64| {
        let (l, h) = (l.max(lo), h.min(hi));
        if l <= h {
            out.push((l, h));
        }
    };
    if a == 0.0 {
        if b > 0.0 {
            push(lo, -c / b);
        } else if b < 0.0 {
            push(-c / b, hi);
        } else if c <= 0.0 {
            push(lo, hi);
        }
        return;
    }
    let disc = b * b - 4.0 * a * c;
    if !(disc >= 0.0) {
        // No real root: the sign of A everywhere.
        if a < 0.0 {
            push(lo, hi);
        }
        return;
    }
    // Roots without cancellation.
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (r1, r2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    let (r1, r2) = (r1.min(r2), r1.max(r2));
    if a > 0.0 {
        push(r1, r2);
    } else {
        push(lo, r1);
        push(r2, hi);
    }
}

/// A point of [lo, hi] on the line x = σ d where every lifted family holds at level t, or
/// `None`: the intersection of each family's set on the line (at a fixed level a disk, the
/// complement of one or a halfplane meets the line in at most two intervals), exact up to the
/// rounding of the roots.
fn feasible_on_line(fams: &[LiftedFamily], d: [f64; 2], lo: f64, hi: f64, t: f64) -> Option<f64> {
    let mut cur = Intervals::new();
    cur.push((lo, hi));
    let (mut next, mut one) = (Intervals::new(), Intervals::new());
    for f in fams {
        // s |x|² + (p − u g)·x + (c − u e) on x = σ d, |d| = 1.
        let w = f.level.u(t);
        let pd = (f.p[0] - w * f.g[0]) * d[0] + (f.p[1] - w * f.g[1]) * d[1];
        allowed(f.s, pd, f.c - w * f.e, lo, hi, &mut one);
        next.clear();
        for &(a, b) in &cur {
            for &(c, e) in &one {
                let (l, h) = (a.max(c), b.min(e));
                if l <= h {
                    next.push((l, h));
                }
            }
        }
        std::mem::swap(&mut cur, &mut next);
        if cur.is_empty() {
            return None;
        }
    }
    // The widest piece's midpoint (clear of the rounding of its ends).
    cur.iter().copied().max_by(|p, q| (p.1 - p.0).total_cmp(&(q.1 - q.0))).map(|(a, b)| 0.5 * (a + b))
}

/// The exact optimum of a lifted program ([`crate::qcp::lifting`]) restricted to the line
/// x = σ d, σ in [lo, hi] (0 inside it: the current position), with x-independent floor
/// `floor`: (σ*, its level, a level at which no point of the line is feasible), or `None`
/// when the search cannot decide (the caller then solves locally). A bisection on the level
/// with an exact test on the line (the feasible sets grow with t), to
/// [`qcp::lifting::LEVEL_GAP`]; the answer's level is evaluated at its point.
pub fn solve_lifted_on_line(
    fams: &[LiftedFamily],
    d: [f64; 2],
    lo: f64,
    hi: f64,
    floor: f64,
) -> Option<(f64, f64, f64)> {
    let level = |s: f64| fams.iter().map(|f| f.value(&[s * d[0], s * d[1]])).fold(floor, f64::max);
    let t0 = level(0.0);
    if !(t0.is_finite() && lo <= 0.0 && 0.0 <= hi) || fams.is_empty() {
        return None;
    }
    // (The current position lies on the boundary of its worst family at t0: the rounding of
    // that family's roots may shave it off, so the first level is a hair above t0.)
    let mut t_hi = t0;
    let mut s_hi = None;
    for k in 0..8 {
        s_hi = feasible_on_line(fams, d, lo, hi, t_hi);
        if s_hi.is_some() {
            break;
        }
        t_hi = t0 + qcp::lifting::LEVEL_GAP * 10f64.powi(k) * (1.0 + t0.abs());
    }
    let mut s_hi = s_hi?;
    let mut t_lo;
    if floor.is_finite() {
        if let Some(s) = feasible_on_line(fams, d, lo, hi, floor) {
            return Some((s, level(s), floor));
        }
        t_lo = floor;
    } else {
        let mut span = 1.0 + t0.abs();
        loop {
            t_lo = t0 - span;
            match feasible_on_line(fams, d, lo, hi, t_lo) {
                Some(s) => {
                    (t_hi, s_hi) = (t_lo, s);
                    span *= 2.0;
                    if span > 1e30 {
                        return None;
                    }
                }
                None => break,
            }
        }
    }
    while t_hi - t_lo > qcp::lifting::LEVEL_GAP * (1.0 + t_hi.abs()) {
        let mid = 0.5 * (t_lo + t_hi);
        if !(mid > t_lo && mid < t_hi) {
            break;
        }
        match feasible_on_line(fams, d, lo, hi, mid) {
            Some(s) => (t_hi, s_hi) = (mid, s),
            None => t_lo = mid,
        }
    }
    let t = level(s_hi);
    t.is_finite().then_some((s_hi, t, t_lo))
}
