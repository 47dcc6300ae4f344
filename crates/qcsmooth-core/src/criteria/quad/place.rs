//! Optimal placement of one vertex of a quad or mixed mesh, under the rules of the triangle
//! placements ([`crate::criteria::planar::place`]):
//!
//! 1. fixed vertices never move;
//! 2. the star's program is solved: by the circle solver ([`crate::qcp::circles`]) when every
//!    piece is a circle family (`min-angle`, `min-area`, `max-area`; `max-edge` and
//!    `max-diameter` on the squares of their distances), else — or when it declines — by the
//!    general LP-type driver with the fallbacks of `solve_with_fallbacks`; programs that are
//!    not quasi-convex but whose every region is a halfplane, a disk or a disk's complement
//!    ([`Spec::lifted`]: `max-angle`, alone or with the circle criteria, `max-edge` and
//!    `max-diameter`) by the lifting ([`qcp::solve_lifted`], the triangles' exact method, its
//!    certificate checked by [`qcp::verify_lifted`]); the other programs with a
//!    non-quasi-convex piece (`min-scaled-jacobian`, `max-cross-ratio`,
//!    `max-opposite-angle-sum`), and a lifted program whose search cannot decide, by the local
//!    descent from the current position (flagged `local`);
//! 3. when the optimum does not improve on the star's current worst by more than
//!    [`STAY_TOL`], the vertex stays (an optimal vertex never moves);
//! 4. otherwise the candidate is judged by exact predicates (every triangle positively
//!    oriented, every quad strictly convex) and the mesh-level badness of each cell
//!    ([`super::program::moved_cell_badness`]); it moves only when all cells are valid and the
//!    star's worst does not rise.

use super::program::{moved_cell_badness, quad_star_program_into, star_badness, QuadStarProgram};
use super::PieceRole;
use crate::criteria::placement::{judge_cells, solve_with_fallbacks_in, MARGIN_ACTIVE_TOL};
use crate::criteria::planar::place::{LIFT_BOX, LOCAL_DESCENT_ITERS};
use crate::criteria::{Criterion, PlaceOptions, PlacementStatus, Solver, Spec, STAY_TOL};
use crate::mesh::Mesh;
use crate::qcp::{self, CircleFamily, Family, FamilyKind, Status};
use crate::{Error, Result};

/// Half-width of the circle solver's box in local units (as the triangles').
const CIRCLE_BOX: f64 = 64.0;

/// Which solver produced a placement's optimum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadSolver {
    /// Not solved (fixed vertex).
    None,
    /// The dedicated circle solver, on the pieces' circle families.
    Circles,
    /// The circle solver on the squares of distance pieces.
    SquaredCircles,
    /// The general LP-type driver (with its fallbacks).
    General,
    /// Local descent (non-quasi-convex program).
    Local,
    /// The lifting of [`qcp::lifting`] (exact, non-quasi-convex program of circles).
    Lifted,
    /// The primal descent method, certified by its KKT point (programs with the inradius
    /// piece, see [`INRADIUS_DESCENT_ITERS`]).
    Descent,
}

/// Iteration cap of the primal descent on programs with a quad inradius piece. That piece is
/// not smooth where the three edge lines touching the largest circle change (a tangential
/// quad, where its optimum tends to sit): there the LP-type drivers' smooth basis
/// computations stall. Measured on 40 random 4-quad stars (`examples/bench_quad.rs`
/// `min-inradius`): the farthest-first driver took up to 1.07 s per solve and left 16 of 40
/// uncertified; the descent capped at 200 iterations took at most 0.05 s, certified 31 and
/// reached a lower level on every uncertified one but two (within 1e-4).
pub const INRADIUS_DESCENT_ITERS: usize = 200;

/// The placement of one vertex of a quad or mixed mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadPlacement {
    /// The vertex.
    pub vertex: usize,
    /// Where the vertex goes (its current position unless it moved).
    pub x: [f64; 2],
    /// The star's worst badness at `x`.
    pub t: f64,
    /// The star's worst badness at the current position.
    pub t_before: f64,
    /// The program's optimum, max(objective at the solver's point, floor) (NaN if unsolved).
    pub t_opt: f64,
    /// The solver's point in mesh coordinates.
    pub x_opt: [f64; 2],
    /// What happened.
    pub status: PlacementStatus,
    /// Which solver.
    pub solver: QuadSolver,
    /// The solver's point sits on a margin of the kernel or convexity halfplanes.
    pub on_margin: bool,
    /// The certificate verified independently ([`qcp::verify`]; single placements only).
    pub verified: bool,
    /// The solve was approximate.
    pub approximate: bool,
    /// Solved by local descent (no global guarantee).
    pub local: bool,
    /// The basis pieces (cell, criterion, role).
    pub basis_pieces: crate::criteria::planar::place::Certificate<(u32, Criterion, PieceRole)>,
    /// Distance moved relative to the vertex's mean incident edge length.
    pub moved_by: f64,
}

/// Reusable buffers of [`place_quad_vertex_in`].
#[derive(Clone, Debug)]
pub struct QuadWorkspace {
    /// The program of the last vertex placed.
    pub prog: QuadStarProgram,
    /// The raw solution of the last solve.
    pub solution: qcp::Solution<2>,
    /// The circle families of the last circle solve.
    pub circles: Vec<CircleFamily>,
    circle_ws: qcp::CircleWorkspace,
    /// The lifted families of the last program solved by the lifting (one per piece).
    pub lifted: Vec<qcp::LiftedFamily>,
    lift_ws: qcp::LiftWorkspace,
    /// The lower level of the last lifted solve (`None`: not solved by the lifting).
    pub lift_cert: Option<qcp::LiftedCertificate>,
    qws: qcp::Workspace<2>,
    slp: qcp::SlpWorkspace<2>,
    cell_badness: Vec<f64>,
    check_certificates: bool,
}

impl Default for QuadWorkspace {
    fn default() -> Self {
        QuadWorkspace {
            prog: QuadStarProgram::default(),
            solution: qcp::Solution::empty([0.0, 0.0]),
            circles: Vec::new(),
            circle_ws: qcp::CircleWorkspace::new(),
            lifted: Vec::new(),
            lift_ws: qcp::LiftWorkspace::new(),
            qws: qcp::Workspace::new(),
            slp: Default::default(),
            lift_cert: None,
            cell_badness: Vec::new(),
            check_certificates: true,
        }
    }
}

impl QuadWorkspace {
    /// This workspace without the independent certificate check (sweeps: moves are judged
    /// by the exact acceptance test; the placements are the same).
    pub fn without_certificate_checks(mut self) -> Self {
        self.check_certificates = false;
        self
    }
    /// After a move: each star cell's badness at the new position (order of
    /// [`Mesh::cells_of`], −inf for frozen cells).
    pub fn moved_cell_badness(&self) -> &[f64] {
        &self.cell_badness
    }
}

/// Whether every term's pieces are distances (their squares are circle families).
fn distance_terms(spec: &Spec) -> bool {
    spec.terms().iter().all(|(c, _)| matches!(c, Criterion::MaxEdge | Criterion::MaxDiameter))
}

/// The circle families of `prog` (squared distances when `squared`), or `None` when some
/// piece is not one.
fn circles_of(prog: &QuadStarProgram, squared: bool, out: &mut Vec<CircleFamily>) -> bool {
    out.clear();
    for (k, p) in prog.pieces.iter().enumerate() {
        let g = prog.guards[k] as usize;
        let f = if squared { p.squared_circle(g) } else { p.circle(g, prog.keys[k]) };
        match f {
            Some(f) => out.push(f),
            None => return false,
        }
    }
    true
}

/// The lifted families of `prog` (one per piece, guarded by its guard halfplane), or `None`
/// when some piece has no lifted form ([`crate::criteria::PlanarPiece::lifted`]).
pub(super) fn lifted_of(prog: &QuadStarProgram, out: &mut Vec<qcp::LiftedFamily>) -> bool {
    out.clear();
    for (k, p) in prog.pieces.iter().enumerate() {
        let Some(pp) = p.planar() else { return false };
        let before = out.len();
        if !pp.lifted(prog.guards[k] as usize, &mut |f| out.push(f)) || out.len() != before + 1 {
            return false;
        }
    }
    true
}

/// The global optimum placement of `v` (local for non-quasi-convex criteria), with the
/// certificate verified.
pub fn place_quad_vertex(mesh: &Mesh, v: usize, spec: &Spec, opts: &PlaceOptions) -> Result<QuadPlacement> {
    let mut ws = QuadWorkspace::default();
    place_quad_vertex_at(mesh, v, spec, opts, &mut ws, None)
}

/// [`place_quad_vertex`] given the star's current worst `t_before` (the maximum of the
/// mesh-level badness over its non-frozen cells), reusing `ws`.
pub fn place_quad_vertex_in(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut QuadWorkspace,
    t_before: f64,
) -> Result<QuadPlacement> {
    place_quad_vertex_at(mesh, v, spec, opts, ws, Some(t_before))
}

fn place_quad_vertex_at(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut QuadWorkspace,
    t_before: Option<f64>,
) -> Result<QuadPlacement> {
    if v >= mesh.n_vertices() {
        return Err(Error::InvalidOption(format!(
            "vertex {v} does not exist (the mesh has {} vertices)",
            mesh.n_vertices()
        )));
    }
    let here: [f64; 2] = mesh.point(v);
    let t_before = t_before.unwrap_or_else(|| star_badness(mesh, v, None, spec));
    let mut out = QuadPlacement {
        vertex: v,
        x: here,
        t: t_before,
        t_before,
        t_opt: f64::NAN,
        x_opt: here,
        status: PlacementStatus::Fixed,
        solver: QuadSolver::None,
        on_margin: false,
        verified: false,
        approximate: false,
        local: false,
        basis_pieces: Default::default(),
        moved_by: 0.0,
    };
    ws.cell_badness.clear();
    ws.lift_cert = None;
    if mesh.is_fixed(v) || mesh.cells_of(v).is_empty() {
        return Ok(out);
    }
    quad_star_program_into(mesh, v, spec, &mut ws.prog)?;
    let prog = &ws.prog;
    let x0 = [0.0, 0.0];
    let mut local = prog.pieces.iter().any(|p| p.kind() == FamilyKind::NotQuasiConvex);
    let mut lift_verified = false;
    if local && spec.lifted() && opts.solver == Solver::LpType && lifted_of(prog, &mut ws.lifted) {
        // (Without the floor, an x-independent corner opposite the vertex: the movable
        // corners' optimum, which the vertex takes when that corner is the star's worst, as
        // the other solvers' placements do; see below.)
        ws.lift_cert = qcp::solve_lifted(
            &ws.lifted,
            &prog.kernel,
            x0,
            f64::NEG_INFINITY,
            LIFT_BOX,
            &mut ws.lift_ws,
            &mut ws.solution,
        );
        if let Some(cert) = &ws.lift_cert {
            local = false;
            // A point of the kernel whose level is at most the floor (an x-independent piece,
            // a lower bound of every point's) is optimal without further proof: there the
            // first-order part of the lifted certificate is about a level below the optimum.
            // (Within the certificates' tolerance, as `qcp::verify` judges levels.)
            let y = ws.solution.x;
            let at_floor = prog.objective(&y) <= prog.floor + qcp::CERTIFICATE_TOL * (1.0 + prog.floor.abs())
                && prog.kernel_slack(&y) >= 0.0;
            lift_verified = ws.check_certificates
                && (at_floor
                    || qcp::verify_lifted(
                        &ws.lifted,
                        &prog.kernel,
                        LIFT_BOX,
                        &ws.solution,
                        cert,
                        qcp::CERTIFICATE_TOL,
                    )
                    .is_ok());
        }
    }
    let lifted = ws.lift_cert.is_some();
    let kinked = prog.pieces.iter().any(|p| matches!(p.form, super::StarForm::Inradius(_)));
    let mut solver = QuadSolver::General;
    let mut by_circles = false;
    if lifted {
        solver = QuadSolver::Lifted;
    } else if kinked && !local && opts.solver == Solver::LpType {
        solver = QuadSolver::Descent;
        let o = qcp::DescentOptions { max_iters: INRADIUS_DESCENT_ITERS, ..Default::default() };
        qcp::solve_descent_into(&mut ws.qws, &prog.pieces, &prog.kernel, x0, &o, &mut ws.solution);
    } else if local {
        solver = QuadSolver::Local;
        let o = qcp::SlpOptions { max_iters: LOCAL_DESCENT_ITERS, ..Default::default() };
        qcp::solve_slp_in(&mut ws.slp, &prog.pieces, &prog.kernel, x0, &o, &mut ws.solution);
    } else {
        if opts.solver == Solver::LpType && !prog.pieces.is_empty() {
            let squared = distance_terms(spec);
            if circles_of(prog, squared, &mut ws.circles) {
                let start = qcp::circles::Start {
                    hint: &[],
                    centre: Some(prog.centre),
                    predict: true,
                    at_hint: false,
                };
                if qcp::circles::solve_circles_from(
                    &ws.circles,
                    &prog.kernel,
                    x0,
                    CIRCLE_BOX,
                    &start,
                    &mut ws.circle_ws,
                    &mut ws.solution,
                ) {
                    by_circles = true;
                    solver = if squared { QuadSolver::SquaredCircles } else { QuadSolver::Circles };
                }
            }
        }
        if !by_circles {
            if prog.pieces.is_empty() {
                ws.solution = qcp::Solution {
                    status: Status::Optimal,
                    t: f64::NEG_INFINITY,
                    ..qcp::Solution::empty(x0)
                };
            } else {
                solve_with_fallbacks_in(&mut ws.qws, &prog.pieces, &prog.kernel, x0, opts, &mut ws.solution);
            }
        }
    }
    let sol = &ws.solution;
    out.solver = solver;
    out.local = local;
    // (A lifted program that fell back to the local descent is an approximate solve.)
    out.approximate = (sol.status != Status::Optimal && !local) || (local && spec.lifted());
    if lifted {
        out.verified = lift_verified;
    } else if ws.check_certificates && sol.status == Status::Optimal && !local && !prog.pieces.is_empty() {
        out.verified = if by_circles {
            qcp::verify(&ws.circles, &prog.kernel, sol, qcp::CERTIFICATE_TOL).is_ok()
        } else {
            qcp::verify(&prog.pieces, &prog.kernel, sol, qcp::CERTIFICATE_TOL).is_ok()
        };
    }
    out.basis_pieces = if by_circles || !local {
        sol.basis.iter().filter_map(|&i| prog.pieces.get(i)).map(|p| (p.cell, p.criterion, p.role)).collect()
    } else {
        Default::default()
    };
    let y = sol.x;
    // (A circle solve's level is the pieces' maximum at its point; on squares, and for the
    // other solvers, the pieces are evaluated there.)
    let level = if solver == QuadSolver::Circles { sol.t } else { prog.movable(&y) };
    let t_opt = level.max(prog.floor);
    out.t_opt = t_opt;
    out.x_opt = prog.to_global(&y);
    out.on_margin = prog.kernel_slack(&y) <= MARGIN_ACTIVE_TOL;
    let stay = |approx: bool| if approx { PlacementStatus::Unsolved } else { PlacementStatus::Optimal };
    // The star's worst may be an x-independent piece (the floor: a quad's corner opposite the
    // vertex). No placement can lower it, but the vertex still improves what it moves: it is
    // placed when the pieces' maximum falls below their maximum where it stands, and the
    // exact judgement below keeps the star's worst from rising.
    let improves = t_opt < t_before - STAY_TOL * (1.0 + t_before.abs())
        || (prog.floor > f64::NEG_INFINITY && {
            let movable_before = prog.movable(&x0);
            prog.floor >= movable_before && level < movable_before - STAY_TOL * (1.0 + movable_before.abs())
        });
    if !improves {
        out.status = stay(out.approximate || local);
        return Ok(out);
    }
    // The exact acceptance test, cell by cell.
    let cand = out.x_opt;
    let badness = mesh.cells_of(v).iter().map(|&c| {
        let cu = c as usize;
        if mesh.is_frozen_cell(cu) {
            f64::NEG_INFINITY
        } else {
            moved_cell_badness(mesh, cu, v, cand, spec).unwrap_or(f64::INFINITY)
        }
    });
    let Some(t_after) = judge_cells(here, cand, t_before, badness, &mut ws.cell_badness) else {
        out.status = PlacementStatus::Rejected;
        return Ok(out);
    };
    out.x = cand;
    out.t = t_after;
    out.moved_by = ((cand[0] - here[0]) / prog.h).hypot((cand[1] - here[1]) / prog.h);
    out.status =
        if out.approximate || local { PlacementStatus::MovedApproximate } else { PlacementStatus::Moved };
    Ok(out)
}
