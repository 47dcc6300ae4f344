//! Optimal placement of one vertex of a simplex mesh: solve the star's quasi-convex program
//! (LP-type driver of combinatorial dimension d+1), verify its certificate, and accept the
//! move under the same rules as in the plane ([`crate::criteria::planar::place`]): fixed vertices
//! never move; a vertex whose optimum does not beat its star's current worst (or the
//! program's value where it stands, when that is lower) by more than [`STAY_TOL`] stays; a candidate is accepted only if exact predicates say every simplex of
//! the star stays valid and the star's worst badness, by the mesh-level function
//! ([`super::simplex_badness`]), does not rise.

use super::program::{
    simplex_star_families_into, simplex_star_program_into, simplex_star_programs_into, SimplexProgram,
};
use super::{simplex_cell_badness, SpatialRole};
use crate::criteria::placement::{PlaceOptions, PlacementStatus, Solver, MARGIN_ACTIVE_TOL, STAY_TOL};
use crate::criteria::{Criterion, Spec};
use crate::mesh::Mesh;
use crate::qcp::{self, Status};
use crate::{Error, Result};

/// A support's pieces, multipliers or halfspaces (d+1 at most): inline up to four, so that a
/// tetrahedral placement allocates nothing.
pub type Certificate<T> = smallvec::SmallVec<[T; 4]>;

/// The first bounding box of a solve reaches at least this fraction of the distance from the
/// vertex to the centroid of its link (see [`qcp::SolveOptions::first_box`]).
const FIRST_BOX_TO_CENTRE: f64 = 0.5;

/// Reusable buffers of spatial placements.
#[derive(Debug)]
pub struct SpatialWorkspace<const D: usize> {
    prog: SimplexProgram<D>,
    solution: qcp::Solution<D>,
    /// A second solution, for the fallbacks of an uncertified solve.
    spare: qcp::Solution<D>,
    qws: qcp::Workspace<D>,
    cell_badness: Vec<f64>,
    check_certificates: bool,
    /// The surrogate program of a local spec ([`super::local`]) and its terms.
    surrogate: SimplexProgram<D>,
    surrogate_terms: Vec<(Criterion, f64)>,
    /// Storage of the local method.
    slp: qcp::SlpWorkspace<D>,
    /// The program's pieces as families of the dedicated solver, when they all are of its
    /// class ([`qcp::powquad`]: the volume-length programs).
    powquad: Vec<qcp::powquad::PowQuad<D>>,
    pq_ws: qcp::powquad::PowQuadWorkspace,
}

impl<const D: usize> Default for SpatialWorkspace<D> {
    fn default() -> Self {
        SpatialWorkspace {
            prog: SimplexProgram::default(),
            solution: qcp::Solution::empty([0.0; D]),
            spare: qcp::Solution::empty([0.0; D]),
            qws: qcp::Workspace::new(),
            cell_badness: Vec::new(),
            check_certificates: true,
            surrogate: SimplexProgram::default(),
            surrogate_terms: Vec::new(),
            slp: qcp::SlpWorkspace::default(),
            powquad: Vec::new(),
            pq_ws: qcp::powquad::PowQuadWorkspace::default(),
        }
    }
}

impl<const D: usize> SpatialWorkspace<D> {
    /// A workspace that does not re-verify certificates (sweeps: every move is judged by the
    /// exact acceptance test anyway).
    pub fn without_certificate_checks(mut self) -> Self {
        self.check_certificates = false;
        self
    }
    /// The star's per-cell badness after the last accepted move, in the order of
    /// `mesh.cells_of(v)` (frozen cells: −inf).
    pub fn moved_cell_badness(&self) -> &[f64] {
        &self.cell_badness
    }
    /// The program of the last placement (in a workspace without certificate checks, a
    /// volume-length program solved by the dedicated solver has no pieces: its families were
    /// built directly).
    pub fn program(&self) -> &SimplexProgram<D> {
        &self.prog
    }
    /// The solution of the last placement's solve.
    pub fn solution(&self) -> &qcp::Solution<D> {
        &self.solution
    }
}

/// The placement of one vertex of a simplex mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialPlacement<const D: usize> {
    /// The vertex.
    pub vertex: usize,
    /// Where it goes (its current position unless it moved).
    pub x: [f64; D],
    /// The star's worst badness at `x`.
    pub t: f64,
    /// The star's worst badness at the current position.
    pub t_before: f64,
    /// The program's optimum max(t*, floor) (NaN when not solved).
    pub t_opt: f64,
    /// The solver's optimum in mesh coordinates.
    pub x_opt: [f64; D],
    /// What happened.
    pub status: PlacementStatus,
    /// The optimum sits on the kernel margin.
    pub on_margin: bool,
    /// The certificate verified independently ([`qcp::verify`]).
    pub verified: bool,
    /// The solve was only approximate.
    pub approximate: bool,
    /// The program has non-quasi-convex pieces (`min-dihedral`, ...): it was solved by the
    /// local method of [`super::local`], with no certificate of global optimality.
    pub local: bool,
    /// Basis pieces: (cell, criterion, role).
    pub basis_pieces: Certificate<(usize, Criterion, SpatialRole)>,
    /// Multipliers of the basis.
    pub lambda: Certificate<f64>,
    /// Active kernel halfspaces (indices into the star's judged cells).
    pub active_halfspaces: Certificate<usize>,
    /// Their multipliers.
    pub mu: Certificate<f64>,
    /// Accepted pivots.
    pub pivots: usize,
    /// Distance moved, relative to the vertex's mean incident edge length.
    pub moved_by: f64,
}

/// The options a placement solves its star's program `prog` with: the first bounding box
/// reaches at least half way to the link's centroid, near which the optimum of a shape
/// criterion usually lies (fewer doublings of the box than from the ball inscribed in the
/// kernel at the vertex alone, [`qcp::lp_type`]).
pub fn solve_options<const D: usize>(prog: &SimplexProgram<D>, seed: u64) -> qcp::SolveOptions {
    qcp::SolveOptions {
        seed,
        first_box: FIRST_BOX_TO_CENTRE * crate::geom::norm(prog.centre),
        ..Default::default()
    }
}

/// The worst badness of the star of `v` with `v` at `x` (or where it is), by the mesh-level
/// function; frozen cells skipped; +inf when a cell would not be valid.
pub fn simplex_star_badness<const D: usize>(mesh: &Mesh, v: usize, x: Option<[f64; D]>, spec: &Spec) -> f64 {
    mesh.cells_of(v)
        .iter()
        .filter(|&&c| !mesh.is_frozen_cell(c as usize))
        .map(|&c| simplex_cell_badness::<D>(mesh, c as usize, spec, x.map(|x| (v, x))))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The placement of vertex `v` (global optimum of its star's program, accepted under the
/// rules of the module docs).
pub fn place_simplex_vertex<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
) -> Result<SpatialPlacement<D>> {
    if v >= mesh.n_vertices() {
        return Err(Error::InvalidOption(format!(
            "vertex {v} does not exist (the mesh has {} vertices)",
            mesh.n_vertices()
        )));
    }
    let mut ws = SpatialWorkspace::default();
    let t_before = simplex_star_badness::<D>(mesh, v, None, spec);
    place_simplex_vertex_in(mesh, v, spec, opts, &mut ws, t_before)
}

/// [`place_simplex_vertex`] given the star's current worst `t_before` and a workspace.
pub fn place_simplex_vertex_in<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut SpatialWorkspace<D>,
    t_before: f64,
) -> Result<SpatialPlacement<D>> {
    place_simplex_vertex_hinted(mesh, v, spec, opts, ws, t_before, &mut [0; 2])
}

/// Iterations of the sequential LP method whose support starts the dedicated solver on a
/// volume-length program (then the hint, then its cold start): one. In sweeps that start
/// beats the support of the vertex's last solve (4 sweeps of the 10,648-vertex cube under
/// callgrind, 4.114 G → 3.365 G instructions); cold it is about even.
const VOLUME_LENGTH_SEED_ITERS: usize = 1;

/// [`place_simplex_vertex_in`] warm-started from `hint`, the support of the same vertex's
/// last solve as [`qcp::powquad::Hint::to_words`] (all zero: none), which it then sets to
/// this solve's support (all zero when it was not certified). Only the dedicated solver of
/// the volume-length programs reads it, after its start from a sequential LP step; the
/// optimum is the same up to rounding.
pub fn place_simplex_vertex_hinted<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut SpatialWorkspace<D>,
    t_before: f64,
    hint: &mut [u64; 2],
) -> Result<SpatialPlacement<D>> {
    debug_assert_eq!(mesh.dim(), D);
    crate::criteria::weber::refuse_max_type(spec)?;
    let here: [f64; D] = mesh.point(v);
    let mut out = SpatialPlacement {
        vertex: v,
        x: here,
        t: t_before,
        t_before,
        t_opt: f64::NAN,
        x_opt: here,
        status: PlacementStatus::Fixed,
        on_margin: false,
        verified: false,
        approximate: false,
        local: !spec.quasi_convex(),
        basis_pieces: Certificate::new(),
        lambda: Certificate::new(),
        active_halfspaces: Certificate::new(),
        mu: Certificate::new(),
        pivots: 0,
        moved_by: 0.0,
    };
    ws.cell_badness.clear();
    if mesh.is_fixed(v) || mesh.cells_of(v).is_empty() {
        return Ok(out);
    }
    // Without certificate checks (sweeps), a volume-length program goes to the dedicated
    // solver without its pieces: its families are built from the star directly, and the
    // pieces only when the solver declines (the general driver needs them).
    let mut direct = !out.local
        && opts.solver == Solver::LpType
        && !ws.check_certificates
        && simplex_star_families_into(mesh, v, spec, &mut ws.prog, &mut ws.powquad)
        && !ws.powquad.is_empty();
    if out.local {
        // The local criterion's program and its quasi-convex surrogate's, built in one pass
        // (the same frame, cells and kernel).
        super::local::surrogate_terms(spec.terms(), D, &mut ws.surrogate_terms);
        simplex_star_programs_into(
            mesh,
            v,
            spec,
            spec.terms(),
            &mut ws.prog,
            Some((&ws.surrogate_terms, &mut ws.surrogate)),
        );
    } else if !direct {
        simplex_star_program_into(mesh, v, spec, &mut ws.prog);
    }
    if !direct && ws.prog.pieces.is_empty() {
        // Only x-independent pieces: nothing to optimise.
        out.status = PlacementStatus::Optimal;
        out.t_opt = ws.prog.floor;
        return Ok(out);
    }
    let so = solve_options(&ws.prog, opts.seed);
    let x0 = [0.0; D];
    // The program's objective where the vertex stands (the local method evaluates it anyway).
    let mut t_x0 = None;
    if out.local {
        // Not LP-type: the multi-start local method, one start the optimum of the
        // quasi-convex surrogate program (solved by the same local method, which reaches the
        // global optimum of a quasi-convex program; not certified: it is only a start).
        let ys = if ws.surrogate.pieces.is_empty() {
            None
        } else if super::pieces::as_powquad_into(&ws.surrogate.pieces, &mut ws.powquad)
            && qcp::powquad::solve_powquad_into(
                &mut ws.pq_ws,
                &ws.powquad,
                &ws.surrogate.kernel,
                x0,
                &[],
                &mut ws.solution,
            )
        {
            // The mean-ratio surrogate of a local criterion alone: the dedicated solver.
            Some(ws.solution.x)
        } else {
            let o = qcp::SlpOptions::default();
            qcp::solve_slp_in(
                &mut ws.slp,
                &ws.surrogate.pieces,
                &ws.surrogate.kernel,
                x0,
                &o,
                &mut ws.solution,
            );
            Some(ws.solution.x)
        };
        t_x0 = Some(super::local::solve_local_in(&mut ws.slp, &ws.prog, ys, &mut ws.solution));
    }
    match opts.solver {
        _ if out.local => {}
        Solver::LpType => {
            let guess = qcp::powquad::Hint::from_words(*hint);
            let dedicated = if direct || super::pieces::as_powquad_into(&ws.prog.pieces, &mut ws.powquad) {
                // From the support of one sequential LP iteration from the vertex, then from
                // the hint (the support of its last solve) or cold.
                qcp::powquad::solve_powquad_seeded_into(
                    &mut ws.pq_ws,
                    &mut ws.slp,
                    &ws.powquad,
                    &ws.prog.kernel,
                    x0,
                    VOLUME_LENGTH_SEED_ITERS,
                    Some(guess.members()),
                    &mut ws.solution,
                    &mut ws.spare,
                )
            } else {
                // The solid angles' programs: the same solver on the pieces themselves, from a
                // short sequential LP run's support.
                super::quotient::quotient_program(&ws.prog.pieces)
                    && qcp::powquad::solve_powquad_seeded_into(
                        &mut ws.pq_ws,
                        &mut ws.slp,
                        &ws.prog.pieces,
                        &ws.prog.kernel,
                        x0,
                        super::quotient::SEED_SLP_ITERS,
                        None,
                        &mut ws.solution,
                        &mut ws.spare,
                    )
            };
            if !dedicated && direct {
                // The general driver takes the pieces (the same program, bit for bit).
                simplex_star_program_into(mesh, v, spec, &mut ws.prog);
                direct = false;
            }
            let prog = &ws.prog;
            if !dedicated {
                qcp::solve_into(&mut ws.qws, &prog.pieces, &prog.kernel, x0, &so, &mut ws.solution);
            }
            // A solve that could not be certified (degenerate pivots, a basis computation that
            // failed) is retried with the reference driver's pivot order, then with the primal
            // descent from x0; the first certified answer wins, else the lowest level met.
            // (Each is a feasible point: the exact acceptance test judges it like any other.)
            let good = |s: &qcp::Solution<D>| {
                s.status == Status::Optimal
                    && (!ws.check_certificates
                        || qcp::verify(&prog.pieces, &prog.kernel, s, qcp::CERTIFICATE_TOL).is_ok())
            };
            if !good(&ws.solution) {
                qcp::solve_reference_into(&mut ws.qws, &prog.pieces, &prog.kernel, x0, &so, &mut ws.spare);
                if good(&ws.spare) || ws.spare.t < ws.solution.t {
                    std::mem::swap(&mut ws.solution, &mut ws.spare);
                }
            }
            if !good(&ws.solution) {
                let o = Default::default();
                qcp::solve_descent_into(&mut ws.qws, &prog.pieces, &prog.kernel, x0, &o, &mut ws.spare);
                if good(&ws.spare) || ws.spare.t < ws.solution.t {
                    std::mem::swap(&mut ws.solution, &mut ws.spare);
                }
            }
        }
        Solver::Reference => ws.solution = qcp::solve_reference(&ws.prog.pieces, &ws.prog.kernel, x0, &so),
        Solver::Descent => {
            ws.solution = qcp::solve_descent(&ws.prog.pieces, &ws.prog.kernel, x0, &Default::default())
        }
    }
    let prog = &ws.prog;
    let sol = &ws.solution;
    *hint = if !out.local && sol.status == Status::Optimal {
        qcp::powquad::Hint::of_support(&sol.basis, &sol.active_halfspaces).to_words()
    } else {
        [0; 2]
    };
    out.pivots = sol.pivots;
    out.approximate = !out.local && sol.status != Status::Optimal;
    if ws.check_certificates && !out.local && sol.status == Status::Optimal {
        out.verified = qcp::verify(&prog.pieces, &prog.kernel, sol, qcp::CERTIFICATE_TOL).is_ok();
    }
    out.basis_pieces = if direct {
        // (family i is the one piece of cell prog.cells[i], of the volume-length criterion)
        sol.basis
            .iter()
            .filter_map(|&i| prog.cells.get(i))
            .map(|&c| (c as usize, Criterion::MinVolumeLength, SpatialRole::Cell))
            .collect()
    } else {
        sol.basis
            .iter()
            .filter_map(|&i| prog.pieces.get(i))
            .map(|p| (p.cell as usize, p.criterion, p.role))
            .collect()
    };
    out.lambda = sol.lambda.iter().copied().collect();
    out.active_halfspaces = sol.active_halfspaces.iter().copied().collect();
    out.mu = sol.mu.iter().copied().collect();
    let t_opt = prog.badness_of(sol.t.max(prog.floor));
    out.t_opt = t_opt;
    let y = sol.x;
    if !(y.iter().all(|c| c.is_finite()) && t_opt.is_finite()) {
        out.status = PlacementStatus::Rejected;
        return Ok(out);
    }
    let cand = prog.to_global(&y);
    out.x_opt = cand;
    out.on_margin = prog.kernel.iter().any(|hs| {
        let n = crate::geom::dot(hs.a, hs.a).sqrt();
        -hs.violation(&y) <= MARGIN_ACTIVE_TOL * n
    });
    // The gain is judged against the program's own value at the current position too: for
    // the external criteria the mesh-level worst counts every vertex or ridge, the program
    // only the moving vertex's, so a vertex at its program's optimum stays.
    // (Directly built families: their values are the pieces' bit for bit.)
    let objective_here = || {
        if direct {
            ws.powquad.iter().map(|f| qcp::Family::value(f, &x0)).fold(prog.floor, f64::max)
        } else {
            prog.objective(&x0)
        }
    };
    let t_here = t_before.min(prog.badness_of(t_x0.unwrap_or_else(objective_here)));
    if t_opt >= t_here - STAY_TOL * (1.0 + t_here.abs()) {
        out.status =
            if out.approximate || out.local { PlacementStatus::Unsolved } else { PlacementStatus::Optimal };
        return Ok(out);
    }
    // The star at the candidate, from scratch: exact validity and the mesh-level badness.
    let mut t_after = f64::NEG_INFINITY;
    for &c in mesh.cells_of(v) {
        let c = c as usize;
        let b = if mesh.is_frozen_cell(c) {
            f64::NEG_INFINITY
        } else {
            simplex_cell_badness::<D>(mesh, c, spec, Some((v, cand)))
        };
        if b == f64::INFINITY || b.is_nan() {
            ws.cell_badness.clear();
            out.status = PlacementStatus::Rejected;
            return Ok(out);
        }
        ws.cell_badness.push(b);
        t_after = t_after.max(b);
    }
    if t_after > t_before || cand == here {
        ws.cell_badness.clear();
        out.status = PlacementStatus::Rejected;
        return Ok(out);
    }
    out.x = cand;
    out.t = t_after;
    let mut d2 = 0.0;
    for i in 0..D {
        let d = (cand[i] - here[i]) / prog.h;
        d2 += d * d;
    }
    out.moved_by = d2.sqrt();
    out.status =
        if out.approximate || out.local { PlacementStatus::MovedApproximate } else { PlacementStatus::Moved };
    Ok(out)
}
