//! Optimal placement of one vertex: solve the star's quasi-convex program, then accept the
//! move only if exact predicates say every element of the star stays valid and the star's
//! worst badness does not rise (paper, section 3 and Theorem 1).
//!
//! Programs with a non-quasi-convex piece (`max-angle`, `max-circumradius`) are not LP-type.
//! When every piece's regions are halfplanes, disks or complements of disks
//! ([`Spec::lifted`]), they are solved to their global optimum by the lifting of
//! [`qcp::lifting`] (the paper's Theorem 5), with a certificate checked by
//! [`qcp::verify_lifted`]; otherwise, or when the lifting cannot decide, by the primal descent
//! method from the current position (a local improvement, flagged `local`).
//!
//! Acceptance rules, in order:
//! 1. fixed vertices never move ([`PlacementStatus::Fixed`]);
//! 2. if the program's optimum t* (including the x-independent floor) is not below the star's
//!    current worst badness by more than [`STAY_TOL`] (relative), the vertex is already optimal
//!    and stays ([`PlacementStatus::Optimal`]; [`PlacementStatus::Unsolved`] when the solve was
//!    only approximate) — so an optimal vertex never drifts;
//! 3. the candidate is mapped back to mesh coordinates and re-evaluated from scratch: every
//!    star element must be valid by exact orientation predicates and the star's worst badness
//!    (computed as [`crate::criteria::cell_badness`] does) must not exceed the current one; otherwise the
//!    vertex stays ([`PlacementStatus::Rejected`]).
//!
//! Together these make the mesh's worst badness non-increasing move after move.
//!
//! The sweep driver places vertices through [`place_vertex_in`]: the same rules, given the
//! star's current worst (which the driver keeps per cell) and reusing a [`PlaceWorkspace`];
//! the accepted move's per-cell badness comes back from the acceptance test, so the driver
//! does not evaluate the star again. Rule 3 decides validity of each cell once, by exact
//! predicates, and evaluates its badness with the one mesh-level function.

use super::program::{
    circle_family_role, moved_triangle_badness, star_badness, star_circles_into, star_program_into, RingCell,
    StarProgram,
};
use super::Role;
use crate::criteria::placement::MARGIN_ACTIVE_TOL;
use crate::criteria::{Criterion, Spec};
use crate::mesh::Mesh;
use crate::qcp::{self, Family, FamilyKind, Status};
use crate::{Error, Result};

/// Iteration cap (LP solves of [`qcp::solve_slp`]) of the local method for non-quasi-convex
/// planar and quad programs; it is seldom reached (each step solves a small LP, and the method
/// stops when that LP predicts no decrease).
pub const LOCAL_DESCENT_ITERS: usize = 200;

pub use crate::criteria::placement::{PlaceOptions, PlacementStatus, Solver, STAY_TOL};

/// A piece of the star program, as named in certificates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceId {
    /// Mesh cell.
    pub cell: usize,
    /// Criterion.
    pub criterion: Criterion,
    /// Angle / edge / ... of the cell.
    pub role: Role,
}

/// A list of a [`Placement`]'s certificate: up to three entries inline (more, which no
/// planar optimum has, spill to the heap); a slice by dereference.
pub type Certificate<T> = smallvec::SmallVec<[T; 3]>;

/// The placement of one vertex.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The vertex.
    pub vertex: usize,
    /// Where the vertex goes: the optimum when it moves, its current position otherwise.
    pub x: [f64; 2],
    /// The star's worst badness at `x`.
    pub t: f64,
    /// The star's worst badness at the current position.
    pub t_before: f64,
    /// The program's optimum: max(t*, floor of x-independent pieces) (NaN when not solved).
    pub t_opt: f64,
    /// The solver's optimum point in mesh coordinates (the current position when not solved).
    pub x_opt: [f64; 2],
    /// What happened.
    pub status: PlacementStatus,
    /// The solver's optimum sits on the kernel margin (see [`crate::criteria::KERNEL_MARGIN`]).
    pub on_margin: bool,
    /// The solver returned an optimal certificate and it verified independently ([`qcp::verify`],
    /// against the program the solver was given: the general pieces, or for a program solved
    /// by the circle solver its circle families, which are the pieces' own conversions).
    pub verified: bool,
    /// The solve was only approximate.
    pub approximate: bool,
    /// The program has non-quasi-convex pieces (e.g. `max-angle` mixed with `min-inradius`) and
    /// was solved by local descent from the current position, with no certificate of global
    /// optimality (a program of [`Spec::lifted`] is solved exactly by the lifting instead, and
    /// locally only where that cannot decide).
    pub local: bool,
    /// Basis of the certificate: indices into the star program's pieces. (The certificate's
    /// lists hold at most three entries, the dimension plus one, for an optimum: stored
    /// inline, a placement allocates nothing.)
    pub basis: Certificate<usize>,
    /// The basis pieces, named.
    pub basis_pieces: Certificate<PieceId>,
    /// Multipliers of the basis.
    pub lambda: Certificate<f64>,
    /// Kernel halfplanes active at the optimum (indices into the star's cells).
    pub active_halfspaces: Certificate<usize>,
    /// Multipliers of the active halfplanes.
    pub mu: Certificate<f64>,
    /// Accepted pivots of the solver.
    pub pivots: usize,
    /// Distance moved, relative to the vertex's mean incident edge length.
    pub moved_by: f64,
}

/// The global optimum placement of vertex `v` for `spec` with the default solver (the
/// LP-type driver; `seed` only matters for the randomised reference driver).
pub fn place_vertex(mesh: &Mesh, v: usize, spec: &Spec, seed: u64) -> Result<Placement> {
    place_vertex_with(mesh, v, spec, &PlaceOptions { solver: Solver::LpType, seed })
}

/// Solves the star program with the chosen solver; returns the raw solution.
///
/// With [`Solver::LpType`], an approximate result of the farthest-first driver is retried with
/// the seeded reference driver (a different pivot order often avoids the degenerate pivots of
/// tied optima, e.g. two angle halfplanes through one link vertex), and the better of the two
/// is kept (an optimal one first).
pub fn solve_star(prog: &StarProgram, opts: &PlaceOptions) -> qcp::Solution<2> {
    solve_star_hinted(prog, opts, &mut SupportHint::default())
}

/// A guessed support of a vertex's star program (see [`solve_star_circles_from`]): the
/// support of its previous solve, kept by sweep drivers between visits of the vertex.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SupportHint {
    ids: [u32; 3],
    n: u8,
    /// The placement that found this support moved the vertex to the solve's point, where
    /// the next solve's x0 then is (see [`qcp::circles::Start::at_hint`]). Set by
    /// [`place_vertex_in`]; a hint made from a bare support has it unset.
    at: bool,
}

impl SupportHint {
    /// The hint of the support `ids` (at most three; empty when an id does not fit; ids as
    /// the circle solver's, families first, then halfspaces).
    pub fn of_ids(ids: &[usize]) -> SupportHint {
        SupportHint::of(ids)
    }

    /// The hint of the support `ids` (at most three; empty when an id does not fit).
    fn of(ids: &[usize]) -> SupportHint {
        let mut h = SupportHint::default();
        if ids.len() <= 3 && ids.iter().all(|&i| i < u32::MAX as usize) {
            for (k, &i) in ids.iter().enumerate() {
                h.ids[k] = i as u32;
            }
            h.n = ids.len() as u8;
        }
        h
    }

    /// The guessed support (empty: no guess).
    pub fn ids(&self) -> ([usize; 3], usize) {
        (self.ids.map(|i| i as usize), self.n as usize)
    }

    /// The hint as two words (for drivers that keep hints in atomics);
    /// [`SupportHint::from_words`] gives it back.
    pub fn to_words(&self) -> [u64; 2] {
        let [a, b, c] = self.ids.map(u64::from);
        [a | b << 32, c | u64::from(self.n) << 32 | u64::from(self.at) << 40]
    }

    /// The hint of [`SupportHint::to_words`].
    pub fn from_words(w: [u64; 2]) -> SupportHint {
        SupportHint {
            ids: [w[0] as u32, (w[0] >> 32) as u32, w[1] as u32],
            n: (w[1] >> 32) as u8,
            at: (w[1] >> 40) & 1 == 1,
        }
    }
}

/// [`solve_star`] warm-started from `hint` (circle programs only; the answer is the same
/// certified optimum up to rounding), which it then updates to the new support.
pub fn solve_star_hinted(
    prog: &StarProgram,
    opts: &PlaceOptions,
    hint: &mut SupportHint,
) -> qcp::Solution<2> {
    let mut out = qcp::Solution::empty([0.0, 0.0]);
    solve_star_hinted_into(prog, opts, hint, &mut out);
    out
}

/// The general LP-type driver on `prog`, retried with the seeded reference driver when
/// approximate (see [`solve_star`]).
fn solve_general_into(prog: &StarProgram, so: &qcp::SolveOptions, out: &mut qcp::Solution<2>) {
    let x0 = [0.0, 0.0];
    GENERAL.with(|ws| qcp::solve_into(&mut ws.borrow_mut(), &prog.pieces, &prog.kernel, x0, so, out));
    if out.status == Status::Optimal {
        return;
    }
    let second = qcp::solve_reference(&prog.pieces, &prog.kernel, x0, so);
    if second.status == Status::Optimal || second.t < out.t {
        *out = second;
    }
}

thread_local! {
    /// The general LP-type driver's workspace of this thread's planar placements.
    static GENERAL: std::cell::RefCell<qcp::Workspace<2>> = std::cell::RefCell::new(qcp::Workspace::new());
}

/// [`solve_star_hinted`] writing into `out` (whose buffers are reused).
pub fn solve_star_hinted_into(
    prog: &StarProgram,
    opts: &PlaceOptions,
    hint: &mut SupportHint,
    out: &mut qcp::Solution<2>,
) {
    let x0 = [0.0, 0.0];
    let so = qcp::SolveOptions { seed: opts.seed, ..Default::default() };
    match opts.solver {
        Solver::LpType => {
            let (ids, n) = hint.ids();
            if let Some(warm) = solve_star_circles_warm_into(prog, &ids[..n], out) {
                *hint = warm;
                return;
            }
            *hint = SupportHint::default();
            solve_general_into(prog, &so, out);
        }
        Solver::Reference => *out = qcp::solve_reference(&prog.pieces, &prog.kernel, x0, &so),
        Solver::Descent => {
            *out = qcp::solve_descent(&prog.pieces, &prog.kernel, x0, &qcp::DescentOptions::default())
        }
    }
}

/// Half-width of the box of the circle solver, in the star's local units (mean incident edge
/// lengths): it must contain the star's kernel; a star reaching farther goes to the general
/// solver (the box then shows in the support).
const CIRCLE_BOX: f64 = 64.0;

/// Half-width of the box of the lifted programs ([`qcp::solve_lifted`]), in local units: the
/// circle solver's.
pub const LIFT_BOX: f64 = CIRCLE_BOX;

thread_local! {
    static CIRCLES: std::cell::RefCell<(Vec<qcp::CircleFamily>, qcp::CircleWorkspace)> =
        std::cell::RefCell::new((Vec::new(), qcp::CircleWorkspace::new()));
}

/// The dedicated solver of [`qcp::circles`] for programs whose pieces are all circle families
/// (min-angle, aspect ratio, Bank–Smith, areas, ...): `None` when some piece is not, or when it
/// does not certify an optimum (the general driver then solves the program).
pub fn solve_star_circles(prog: &StarProgram) -> Option<qcp::Solution<2>> {
    solve_star_circles_from(prog, &[])
}

/// [`solve_star_circles`] warm-started from a guessed support (see
/// [`qcp::circles::solve_circles_from`]: piece ids, then kernel halfplane k as
/// `prog.pieces.len() + k`), e.g. the warm support [`solve_star_circles_warm`] returns.
pub fn solve_star_circles_from(prog: &StarProgram, hint: &[usize]) -> Option<qcp::Solution<2>> {
    let mut sol = qcp::Solution::empty([0.0, 0.0]);
    solve_star_circles_warm_into(prog, hint, &mut sol).map(|_| sol)
}

/// [`solve_star_circles_from`] that also returns the support to warm-start the next solve of
/// the same star from (see [`qcp::CircleWorkspace::warm_support`]; the certificate's support
/// except after a slide along a segment of optima).
pub fn solve_star_circles_warm(prog: &StarProgram, hint: &[usize]) -> Option<(qcp::Solution<2>, Vec<usize>)> {
    let mut sol = qcp::Solution::empty([0.0, 0.0]);
    let warm = solve_star_circles_warm_into(prog, hint, &mut sol)?;
    let (ids, n) = warm.ids();
    Some((sol, ids[..n].to_vec()))
}

fn solve_star_circles_warm_into(
    prog: &StarProgram,
    hint: &[usize],
    out: &mut qcp::Solution<2>,
) -> Option<SupportHint> {
    with_circle_families(prog, |fams, shared, ws| {
        solve_circles_of(prog, fams, (hint, false), true, shared, ws, out)
    })
}

/// The circle solver on the families of `prog` over the halfspaces `hs` instead of its kernel
/// (the kernel first, in the order of `prog.kernel`, which the families' guards index; then
/// any others, e.g. the cuts of a convex constraint: [`crate::criteria::curved`]),
/// warm-started from `hint` (ids as in [`solve_star_circles_from`], halfspace k of `hs` as
/// `prog.pieces.len() + k`). `centred`: a cold start and a tied segment of optima go towards
/// the centroid of the link, as in [`solve_star_circles`]; otherwise towards x0 = 0, as the
/// general driver's tie-break. The support to warm-start the next solve from, or `None` when
/// the solver declines (some piece is not a circle family, or no certified optimum).
pub fn solve_star_circles_over(
    prog: &StarProgram,
    hs: &[qcp::Halfspace<2>],
    hint: &[usize],
    centred: bool,
    out: &mut qcp::Solution<2>,
) -> Option<SupportHint> {
    if hs.len() < prog.kernel.len() {
        return None;
    }
    with_circle_families(prog, |fams, shared, ws| {
        let start = qcp::circles::Start {
            hint,
            centre: centred.then_some(prog.centre),
            predict: true,
            at_hint: false,
        };
        qcp::circles::solve_valid_circles_from(fams, hs, [0.0, 0.0], CIRCLE_BOX, &start, shared, ws, out)
            .then(|| SupportHint::of(ws.warm_support()))
    })
}

/// `f` on the circle families of `prog`'s pieces (guards: its kernel halfplanes), whether
/// they share denominators, and the thread's circle workspace (`None` when a piece is not a
/// circle family).
fn with_circle_families<R>(
    prog: &StarProgram,
    f: impl FnOnce(&[qcp::CircleFamily], bool, &mut qcp::CircleWorkspace) -> Option<R>,
) -> Option<R> {
    CIRCLES.with(|cell| {
        let mut guard = cell.borrow_mut();
        let (fams, ws) = &mut *guard;
        fams.clear();
        let mut k = 0;
        for p in &prog.pieces {
            // Pieces come cell by cell in the order of `prog.cells` (= kernel halfplanes).
            while k < prog.cells.len() && prog.cells[k] != p.cell {
                k += 1;
            }
            if k == prog.cells.len() {
                k = prog.cells.iter().position(|&c| c == p.cell)?;
            }
            fams.push(p.circle_with_keys(k, prog.ring[k].keys)?);
        }
        let shared = qcp::circles::shares_denominators(fams);
        f(fams, shared, ws)
    })
}

/// The circle solver on the families `fams` of `prog` (its kernel, the box of
/// [`CIRCLE_BOX`], a cold start at the star's centre), warm-started from `hint.0` (first
/// updated by a prediction when `predict`: see [`qcp::circles::Start::predict`]; `hint.1`:
/// x0 is where the solve that found it put the point, [`qcp::circles::Start::at_hint`]; `shared`:
/// the families share denominators by triples, [`qcp::circles::shares_denominators`]): the
/// support to warm-start the next solve from, or `None` when it declines.
fn solve_circles_of(
    prog: &StarProgram,
    fams: &[qcp::CircleFamily],
    (hint, at_hint): (&[usize], bool),
    predict: bool,
    shared: bool,
    ws: &mut qcp::CircleWorkspace,
    out: &mut qcp::Solution<2>,
) -> Option<SupportHint> {
    let start = qcp::circles::Start { hint, centre: Some(prog.centre), predict, at_hint };
    // The builders make well-formed families (guard k < the kernel's size, s ≥ 0).
    qcp::circles::solve_valid_circles_from(
        fams,
        &prog.kernel,
        [0.0, 0.0],
        CIRCLE_BOX,
        &start,
        shared,
        ws,
        out,
    )
    .then(|| SupportHint::of(ws.warm_support()))
}

/// [`place_vertex`] with a choice of solver.
pub fn place_vertex_with(mesh: &Mesh, v: usize, spec: &Spec, opts: &PlaceOptions) -> Result<Placement> {
    check_vertex(mesh, v)?;
    // One workspace per thread, so that single placements reuse their buffers too (the
    // workspace holds no state that affects a result); a fresh one if it is in use.
    // (One call of `placement`, as the closure's tail: its result is then written where the
    // caller wants it, not copied from one arm's temporary.)
    WORKSPACE.with(|cell| {
        let (mut guard, mut fresh);
        let ws: &mut PlaceWorkspace = match cell.try_borrow_mut() {
            Ok(g) => {
                guard = g;
                &mut guard
            }
            Err(_) => {
                fresh = PlaceWorkspace::new();
                &mut fresh
            }
        };
        placement(mesh, v, spec, opts, ws)
    })
}

thread_local! {
    static WORKSPACE: std::cell::RefCell<PlaceWorkspace> = std::cell::RefCell::new(PlaceWorkspace::new());
}

/// [`place_vertex_in`] with the star's current worst computed, and with the certificate's
/// details, as a [`Placement`].
fn placement(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut PlaceWorkspace,
) -> Result<Placement> {
    let o = place_vertex_at(mesh, v, spec, opts, ws, None)?;
    // The certificate's parts, copied out of the workspace one by one; the result is then
    // built in one piece (no copies of a half-written struct).
    let (mut basis, mut basis_pieces, mut lambda) =
        (Certificate::new(), Certificate::new(), Certificate::new());
    let (mut active_halfspaces, mut mu, mut pivots) = (Certificate::new(), Certificate::new(), 0);
    if let Some(sol) = ws.solution() {
        let prog = &ws.prog;
        pivots = sol.pivots;
        // (A program solved by the circle solver has no general pieces: each basis family
        // names the piece it was converted from.)
        let piece = |i: usize| match prog.pieces.get(i) {
            Some(p) => Some((p.cell, p.criterion, p.role)),
            None if prog.pieces.is_empty() => circle_family_role(spec, prog, &ws.circles, i),
            None => None,
        };
        basis_pieces.extend(
            sol.basis.iter().filter_map(|&i| piece(i)).map(|(cell, criterion, role)| PieceId {
                cell: cell as usize,
                criterion,
                role,
            }),
        );
        basis = certificate_of(&sol.basis);
        lambda = certificate_of(&sol.lambda);
        active_halfspaces = certificate_of(&sol.active_halfspaces);
        mu = certificate_of(&sol.mu);
    }
    Ok(Placement {
        vertex: v,
        x: o.x,
        t: o.t,
        t_before: o.t_before,
        t_opt: o.t_opt,
        x_opt: o.x_opt,
        status: o.status,
        on_margin: o.on_margin,
        verified: o.verified,
        approximate: o.approximate,
        local: o.local,
        basis,
        basis_pieces,
        lambda,
        active_halfspaces,
        mu,
        pivots,
        moved_by: o.moved_by,
    })
}

/// A certificate list holding `s`: up to three entries by element, not by a copy of a
/// variable length (a call of `memcpy` for each list, more than the copy itself).
#[inline]
fn certificate_of<T: Copy + Default>(s: &[T]) -> Certificate<T> {
    if s.len() <= 3 {
        let at = |k: usize| s.get(k).copied().unwrap_or_default();
        Certificate::from_buf_and_len([at(0), at(1), at(2)], s.len())
    } else {
        Certificate::from_slice(s)
    }
}

fn check_vertex(mesh: &Mesh, v: usize) -> Result<()> {
    if v >= mesh.n_vertices() {
        return Err(Error::InvalidOption(format!(
            "vertex {v} does not exist (the mesh has {} vertices)",
            mesh.n_vertices()
        )));
    }
    Ok(())
}

/// Reusable state of [`place_vertex_in`]: the star program's buffers, the last solution and
/// the star's per-cell badness at an accepted position. Sweeps keep one and place every
/// vertex through it, so that no buffer of the placement itself is allocated per vertex.
#[derive(Clone, Debug)]
pub struct PlaceWorkspace {
    /// The program of the last vertex placed (meaningful when that vertex was free; without
    /// pieces when the circle solver solved it: its families are then in `circles`).
    pub prog: StarProgram,
    /// The solver's raw solution for the last vertex (meaningful when `solved`).
    solution: qcp::Solution<2>,
    /// The last vertex was solved.
    solved: bool,
    /// Badness of each cell of the last vertex's star (in [`Mesh::cells_of`] order; −inf for
    /// frozen cells) at its new position; filled only when the vertex moved.
    cell_badness: Vec<f64>,
    /// Per-vertex support hints (warm starts), when enabled by [`PlaceWorkspace::with_hints`].
    hints: Vec<SupportHint>,
    /// Whether certificates are verified independently (see [`PlaceOutcome::verified`]).
    check_certificates: bool,
    /// The circle families of the last program built by the circle fast path (piece i's
    /// conversion at index i, see [`super::program::star_circles_into`]).
    circles: Vec<qcp::CircleFamily>,
    /// The circle solver's buffers.
    circle_ws: qcp::CircleWorkspace,
    /// The lifted families of the last program solved by the lifting, and the piece of each.
    lifted: Vec<qcp::LiftedFamily>,
    lifted_piece: Vec<u32>,
    /// The lifting's buffers.
    lift_ws: qcp::LiftWorkspace,
    /// The lower level of the last lifted solve (`None`: not solved by the lifting).
    lift_cert: Option<qcp::LiftedCertificate>,
    /// The last lifted solve's certificate verified.
    lift_verified: bool,
    /// The last lifted solve's solution, its basis naming the lifted families.
    lift_solution: qcp::Solution<2>,
}

impl Default for PlaceWorkspace {
    fn default() -> Self {
        PlaceWorkspace {
            prog: StarProgram::default(),
            solution: qcp::Solution::empty([0.0, 0.0]),
            solved: false,
            cell_badness: Vec::new(),
            hints: Vec::new(),
            check_certificates: true,
            circles: Vec::new(),
            circle_ws: qcp::CircleWorkspace::new(),
            lifted: Vec::new(),
            lifted_piece: Vec::new(),
            lift_ws: qcp::LiftWorkspace::new(),
            lift_cert: None,
            lift_verified: false,
            lift_solution: qcp::Solution::empty([0.0, 0.0]),
        }
    }
}

impl PlaceWorkspace {
    /// A workspace with no buffers yet.
    pub fn new() -> PlaceWorkspace {
        PlaceWorkspace::default()
    }

    /// This workspace without the independent check of each certificate: placements then
    /// report `verified = false`. Sweep drivers use it: a move's safety never rests on the
    /// certificate (exact predicates and the star's recomputed worst accept or reject it), and
    /// the solvers' certificates are checked by the test suite. The placements are the same,
    /// bit for bit.
    pub fn without_certificate_checks(mut self) -> PlaceWorkspace {
        self.check_certificates = false;
        self
    }

    /// The solver's raw solution for the last vertex placed, when it was solved.
    pub fn solution(&self) -> Option<&qcp::Solution<2>> {
        self.solved.then_some(&self.solution)
    }

    /// When the last vertex placed was solved by the lifting ([`Spec::lifted`]): its lifted
    /// families, the program piece of each, the solution with its basis naming the families
    /// ([`PlaceWorkspace::solution`] names the pieces) and the lower level of its certificate:
    /// the input of [`qcp::verify_lifted`] (with the kernel of [`PlaceWorkspace::prog`] and
    /// the box [`LIFT_BOX`]).
    pub fn lifted(
        &self,
    ) -> Option<(&[qcp::LiftedFamily], &[u32], &qcp::Solution<2>, qcp::LiftedCertificate)> {
        self.lift_cert.map(|c| (&self.lifted[..], &self.lifted_piece[..], &self.lift_solution, c))
    }

    /// A workspace that remembers, for each of `n_vertices` vertices, the support of its last
    /// solve and warm-starts the next solve of that vertex from it (see [`SupportHint`]).
    /// Sweep drivers use one per run: placements then depend on the run's history only
    /// through rounding and the choice among tied optima, deterministically.
    pub fn with_hints(n_vertices: usize) -> PlaceWorkspace {
        PlaceWorkspace { hints: vec![SupportHint::default(); n_vertices], ..PlaceWorkspace::default() }
    }

    /// After a placement that moved its vertex: the badness of each cell of its star at the
    /// new position, in [`Mesh::cells_of`] order (−inf for frozen cells). Bit for bit what
    /// [`crate::criteria::cell_badness`] returns for those cells once the vertex is moved there.
    pub fn moved_cell_badness(&self) -> &[f64] {
        &self.cell_badness
    }
}

/// The outcome of [`place_vertex_in`]: a [`Placement`] without the certificate's details
/// (those stay in [`PlaceWorkspace::solution`] and [`PlaceWorkspace::prog`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceOutcome {
    /// Where the vertex goes: the optimum when it moves, its current position otherwise.
    pub x: [f64; 2],
    /// The star's worst badness at `x`.
    pub t: f64,
    /// The star's worst badness at the current position (as given).
    pub t_before: f64,
    /// The program's optimum: max(t*, floor of x-independent pieces) (NaN when not solved).
    pub t_opt: f64,
    /// The solver's optimum point in mesh coordinates (the current position when not solved).
    pub x_opt: [f64; 2],
    /// What happened.
    pub status: PlacementStatus,
    /// The solver's optimum sits on the kernel margin.
    pub on_margin: bool,
    /// The solver returned an optimal certificate and it verified independently (always
    /// false with a workspace made [`PlaceWorkspace::without_certificate_checks`]).
    pub verified: bool,
    /// The solve was only approximate.
    pub approximate: bool,
    /// The program has non-quasi-convex pieces and was solved by local descent.
    pub local: bool,
    /// Distance moved, relative to the vertex's mean incident edge length.
    pub moved_by: f64,
}

/// The placement of vertex `v` as [`place_vertex_with`] computes it, for callers that keep
/// the star's current worst badness: `t_before` must be the star's worst badness at the
/// current position — the maximum of [`crate::criteria::cell_badness`] over the non-frozen cells of
/// v's star, which is what [`star_badness`]`(mesh, v, None, spec)` returns — and the buffers
/// of `ws` are reused. Same acceptance rules and, for the same `t_before`, bit-identical
/// results to [`place_vertex_with`] (which is this function with `t_before` computed).
pub fn place_vertex_in(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut PlaceWorkspace,
    t_before: f64,
) -> Result<PlaceOutcome> {
    place_vertex_at(mesh, v, spec, opts, ws, Some(t_before))
}

/// [`place_vertex_in`] warm-started from, and updating, the caller's `hint` for `v` instead
/// of the workspace's per-vertex hints (the parallel sweeps keep one per vertex and run one
/// workspace per thread). With the hint a [`PlaceWorkspace::with_hints`] workspace would hold
/// for `v`, the same result bit for bit.
pub fn place_vertex_hinted(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut PlaceWorkspace,
    t_before: f64,
    hint: &mut SupportHint,
) -> Result<PlaceOutcome> {
    place_vertex_with_hint(mesh, v, spec, opts, ws, Some(t_before), hint)
}

/// [`place_vertex_in`] given the star's current worst (`Some`), or computing it (`None`):
/// from the program's ring once it is built ([`ring_badness`]: the same value, without
/// looking the star up in the mesh again), else by [`star_badness`].
fn place_vertex_at(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut PlaceWorkspace,
    t_before: Option<f64>,
) -> Result<PlaceOutcome> {
    let mut hint = ws.hints.get(v).copied().unwrap_or_default();
    let out = place_vertex_with_hint(mesh, v, spec, opts, ws, t_before, &mut hint);
    if let Some(h) = ws.hints.get_mut(v) {
        *h = hint;
    }
    out
}

/// [`place_vertex_at`] with the hint of `v` given.
fn place_vertex_with_hint(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    ws: &mut PlaceWorkspace,
    mut t_before: Option<f64>,
    hint: &mut SupportHint,
) -> Result<PlaceOutcome> {
    crate::criteria::weber::refuse_max_type(spec)?;
    let mut circles_declined = false;
    // (Once computed, the star's current worst serves the general path too, should the
    // circle solver decline.)
    if opts.solver == Solver::LpType && spec.circle_solvable() {
        if let Some(out) = place_by_circles(mesh, v, spec, ws, &mut t_before, hint)? {
            // (A moved vertex stands at the solve's point: the next solve's x0.)
            *hint = SupportHint { at: out.status.moved(), ..*hint };
            return Ok(out);
        }
        circles_declined = true;
    }
    let exact = opts.solver == Solver::LpType;
    solved_by_at(mesh, v, spec, ws, t_before, exact, |prog, local, sol| {
        if local {
            // Not an LP-type problem: only a local method applies (its certificate is a local
            // stationarity statement at best, so it is not reported as verified).
            let o = qcp::SlpOptions { max_iters: LOCAL_DESCENT_ITERS, ..Default::default() };
            *sol = qcp::solve_slp(&prog.pieces, &prog.kernel, [0.0, 0.0], &o)
        } else if circles_declined {
            // The circle solver has just declined this very program: straight to the general one.
            *hint = SupportHint::default();
            solve_general_into(prog, &qcp::SolveOptions { seed: opts.seed, ..Default::default() }, sol)
        } else {
            solve_star_hinted_into(prog, opts, hint, sol)
        }
    })
}

/// [`place_vertex_in`] with the solve supplied by the caller: `solve(prog, local, out)` writes
/// the solution of the star program `prog` into `out` (`local`: it has non-quasi-convex pieces, see
/// [`Placement::local`]). Everything around the solve — the program, the certificate check,
/// the exact acceptance rules — is as in [`place_vertex_in`], so whatever `solve` returns,
/// a move is accepted only if every star element stays valid and the star's worst badness
/// does not rise. Used to time that part alone (`examples/bench_place.rs`).
pub fn place_vertex_solved_by(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ws: &mut PlaceWorkspace,
    t_before: f64,
    solve: impl FnOnce(&StarProgram, bool, &mut qcp::Solution<2>),
) -> Result<PlaceOutcome> {
    solved_by_at(mesh, v, spec, ws, Some(t_before), false, solve)
}

/// [`place_vertex_solved_by`] given the star's current worst, or computing it (`None`, see
/// [`place_vertex_at`]); with `exact`, a program of [`Spec::lifted`] is first solved by the
/// lifting ([`place_lifted`]), and `solve` runs only when that cannot decide.
fn solved_by_at(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ws: &mut PlaceWorkspace,
    mut t_before: Option<f64>,
    exact: bool,
    solve: impl FnOnce(&StarProgram, bool, &mut qcp::Solution<2>),
) -> Result<PlaceOutcome> {
    let (mut out, free) = start(mesh, v, spec, ws, t_before)?;
    if !free {
        return Ok(out);
    }
    star_program_into(mesh, v, spec, &mut ws.prog)?;
    let prog = &ws.prog;
    settle_t_before(&mut t_before, &mut out, mesh, v, prog, spec);
    if prog.pieces.is_empty() {
        // Only x-independent pieces: nothing the vertex can change.
        out.status = PlacementStatus::Optimal;
        out.t_opt = prog.floor;
        return Ok(out);
    }
    // Only the non-quasi-convex criteria make non-quasi-convex pieces (and they always make
    // some), so the spec decides without scanning the pieces.
    out.local = !spec.quasi_convex();
    debug_assert_eq!(out.local, prog.pieces.iter().any(|p| p.kind() == FamilyKind::NotQuasiConvex));
    if exact && out.local && spec.lifted() && place_lifted(ws) {
        out.local = false;
        out.verified = ws.lift_verified;
        return Ok(accept(mesh, v, spec, ws, out));
    }
    let prog = &ws.prog;
    solve(prog, out.local, &mut ws.solution);
    ws.solved = true;
    let sol = &ws.solution;
    out.verified = ws.check_certificates
        && !out.local
        && sol.status == Status::Optimal
        && qcp::verify(&prog.pieces, &prog.kernel, sol, qcp::CERTIFICATE_TOL).is_ok();
    Ok(accept(mesh, v, spec, ws, out))
}

/// Solves the program in `ws.prog` by the lifting ([`qcp::solve_lifted`]) into
/// `ws.solution`, its basis named by the program's pieces, and checks its certificate
/// ([`qcp::verify_lifted`], when the workspace checks certificates; the result in
/// `ws.lift_verified`). `false` when some piece has no lifted form or the search cannot
/// decide (the caller then solves locally).
fn place_lifted(ws: &mut PlaceWorkspace) -> bool {
    let PlaceWorkspace { prog, solution, lifted, lifted_piece, lift_ws, .. } = ws;
    lifted.clear();
    lifted_piece.clear();
    let mut k = 0;
    for (i, p) in prog.pieces.iter().enumerate() {
        // Pieces come cell by cell in the order of `prog.cells` (= kernel halfplanes).
        while k < prog.cells.len() && prog.cells[k] != p.cell {
            k += 1;
        }
        if k == prog.cells.len() {
            match prog.cells.iter().position(|&c| c == p.cell) {
                Some(j) => k = j,
                None => return false,
            }
        }
        let complete = p.lifted(k, &mut |f| {
            lifted.push(f);
            lifted_piece.push(i as u32);
        });
        if !complete {
            return false;
        }
    }
    let Some(cert) =
        qcp::solve_lifted(lifted, &prog.kernel, [0.0, 0.0], prog.floor, LIFT_BOX, lift_ws, solution)
    else {
        return false;
    };
    ws.lift_verified = ws.check_certificates
        && qcp::verify_lifted(
            &ws.lifted,
            &ws.prog.kernel,
            LIFT_BOX,
            &ws.solution,
            &cert,
            qcp::CERTIFICATE_TOL,
        )
        .is_ok();
    ws.lift_solution.clone_from(&ws.solution);
    // The basis as piece ids (the two families of a circumradius are one piece).
    let sol = &mut ws.solution;
    let mut named: Certificate<(usize, f64)> = Certificate::new();
    for (&f, &l) in sol.basis.iter().zip(&sol.lambda) {
        let i = ws.lifted_piece[f] as usize;
        match named.iter_mut().find(|e| e.0 == i) {
            Some(e) => e.1 += l,
            None => named.push((i, l)),
        }
    }
    named.sort_by_key(|e| e.0);
    sol.basis.clear();
    sol.lambda.clear();
    for (i, l) in named {
        sol.basis.push(i);
        sol.lambda.push(l);
    }
    ws.lift_cert = Some(cert);
    ws.solved = true;
    true
}

/// The common start of a placement: checks the vertex, clears the last placement from `ws`
/// and returns the outcome of staying, with whether the vertex is free (not fixed, with cells).
/// Without `t_before`, the outcome of a free vertex holds NaN for it until the caller has
/// built the program and set it ([`settle_t_before`]); that of a vertex that is not free, the
/// value of [`star_badness`].
fn start(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ws: &mut PlaceWorkspace,
    t_before: Option<f64>,
) -> Result<(PlaceOutcome, bool)> {
    check_vertex(mesh, v)?;
    debug_assert!(
        t_before.is_none_or(|t_before| {
            let t = star_badness(mesh, v, None, spec);
            t.to_bits() == t_before.to_bits() || (t.is_nan() && t_before.is_nan())
        }),
        "t_before is not the star's current worst badness"
    );
    ws.solved = false;
    ws.lift_cert = None;
    ws.cell_badness.clear();
    let free = !(mesh.is_fixed(v) || mesh.cells_of(v).is_empty());
    let t_before = match t_before {
        Some(t) => t,
        None if free => f64::NAN,
        None => star_badness(mesh, v, None, spec),
    };
    Ok((unplaced(mesh, v, t_before), free))
}

/// The star's worst badness with the vertex where it is, from the program's ring:
/// [`star_badness`]`(mesh, v, None, spec)` bit for bit (each ring cell is judged as
/// [`crate::criteria::cell_badness_moved`] judges it, frozen cells at −inf).
fn ring_badness(mesh: &Mesh, v: usize, prog: &StarProgram, spec: &Spec) -> f64 {
    #[inline(always)]
    fn worst(ring: &[RingCell], judge: impl Fn(&RingCell) -> Option<f64>) -> f64 {
        ring.iter().map(|rc| judge(rc).unwrap_or(f64::INFINITY)).fold(f64::NEG_INFINITY, f64::max)
    }
    let x = prog.origin;
    let t = match spec.single() {
        Some((Criterion::MinAngle, w)) => worst(&prog.ring, |rc| rc.min_angle_badness_with(x, w)),
        _ => worst(&prog.ring, |rc| rc.badness_with(x, spec)),
    };
    debug_assert_eq!(t.to_bits(), star_badness(mesh, v, None, spec).to_bits());
    t
}

/// Once the program `prog` is built: the star's current worst of an outcome that has not
/// moved yet, when it was not given ([`start`] left NaN there), from the program's ring; it
/// is then kept in `t_before` for any later path of the same placement.
fn settle_t_before(
    t_before: &mut Option<f64>,
    out: &mut PlaceOutcome,
    mesh: &Mesh,
    v: usize,
    prog: &StarProgram,
    spec: &Spec,
) {
    if t_before.is_none() {
        let t = ring_badness(mesh, v, prog, spec);
        (out.t, out.t_before) = (t, t);
        *t_before = Some(t);
    }
}

/// The outcome of a vertex that is not (yet) placed: where it is, with its current worst.
fn unplaced(mesh: &Mesh, v: usize, t_before: f64) -> PlaceOutcome {
    let here: [f64; 2] = mesh.point(v);
    PlaceOutcome {
        x: here,
        t: t_before,
        t_before,
        t_opt: f64::NAN,
        x_opt: here,
        status: PlacementStatus::Fixed,
        on_margin: false,
        verified: false,
        approximate: false,
        local: false,
        moved_by: 0.0,
    }
}

/// The placement of a free vertex of a circle-criterion spec by the circle solver, on circle
/// families built straight from the star, without the general pieces (the certificate, when
/// checked, is checked on the families): `None` when the circle solver declines (the caller
/// then builds and solves the general program). `t_before`: the star's current worst when
/// known, else computed here once the families are built ([`settle_t_before`]).
fn place_by_circles(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ws: &mut PlaceWorkspace,
    t_before: &mut Option<f64>,
    hint: &mut SupportHint,
) -> Result<Option<PlaceOutcome>> {
    let (mut out, free) = start(mesh, v, spec, ws, *t_before)?;
    if !free {
        return Ok(Some(out));
    }
    let certify = ws.check_certificates;
    let complete = star_circles_into(mesh, v, spec, &mut ws.prog, &mut ws.circles)?;
    if !complete {
        return Ok(None);
    }
    settle_t_before(t_before, &mut out, mesh, v, &ws.prog, spec);
    if ws.circles.is_empty() {
        out.status = PlacementStatus::Optimal;
        out.t_opt = ws.prog.floor;
        return Ok(Some(out));
    }
    let (ids, n) = hint.ids();
    // (No prediction for the squares of `max-edge`: see `qcp::circles::Start::predict`.)
    let predict = !spec.squared_circles();
    let shared = spec.angle_triples();
    let Some(warm) = solve_circles_of(
        &ws.prog,
        &ws.circles,
        (&ids[..n], hint.at),
        predict,
        shared,
        &mut ws.circle_ws,
        &mut ws.solution,
    ) else {
        return Ok(None);
    };
    // The certificate of the program solved (on squares: before converting back).
    let verified = certify
        && ws.solution.status == Status::Optimal
        && qcp::verify(&ws.circles, &ws.prog.kernel, &ws.solution, qcp::CERTIFICATE_TOL).is_ok();
    if spec.squared_circles() && !unsquare(&mut ws.solution) {
        return Ok(None);
    }
    *hint = warm;
    ws.solved = true;
    out.verified = verified;
    Ok(Some(accept(mesh, v, spec, ws, out)))
}

/// The solution of a program solved on the squares of its pieces ([`Spec::squared_circles`])
/// as a solution of the program itself: the level t = √t², the same point, basis and family
/// multipliers (at the optimum every active square has the gradient 2t ∇q, a common factor
/// that the multipliers' normalisation to sum 1 removes), and the halfspace multipliers
/// divided by 2t. `false` when t² is not positive (no such optimum inside a kernel).
fn unsquare(sol: &mut qcp::Solution<2>) -> bool {
    if !(sol.t > 0.0) {
        return false;
    }
    sol.t = sol.t.sqrt();
    let inv = 0.5 / sol.t;
    for m in &mut sol.mu {
        *m *= inv;
    }
    true
}

/// The acceptance test of a solved placement (`ws.solution`, of `ws.prog`), shared by every
/// path: a move only if every star element stays valid and the star's worst does not rise.
fn accept(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ws: &mut PlaceWorkspace,
    mut out: PlaceOutcome,
) -> PlaceOutcome {
    let prog = &ws.prog;
    let sol = &ws.solution;
    let (here, t_before) = (out.x, out.t_before);
    // (A lifted program that fell back to the local method is an approximate solve: its
    // spec promises global optima.)
    out.approximate = (!out.local && sol.status != Status::Optimal) || (out.local && spec.lifted());
    let t_opt = sol.t.max(prog.floor);
    out.t_opt = t_opt;
    let y = sol.x;
    if !(y[0].is_finite() && y[1].is_finite() && t_opt.is_finite()) {
        out.status = PlacementStatus::Rejected;
        return out;
    }
    let cand = prog.to_global(&y);
    out.x_opt = cand;
    // (Some kernel slack at most the tolerance: `prog.kernel_slack(&y) <= MARGIN_ACTIVE_TOL`,
    // with an early exit.)
    out.on_margin = prog.kernel.iter().any(|hs| -hs.violation(&y) <= MARGIN_ACTIVE_TOL);
    if t_opt >= t_before - STAY_TOL * (1.0 + t_before.abs()) {
        out.status =
            if out.approximate || out.local { PlacementStatus::Unsolved } else { PlacementStatus::Optimal };
        return out;
    }
    // The star at the candidate, from scratch: exact validity of every judged cell, then its
    // badness by the mesh-level function (the values are kept for the caller).
    // (The program's ring holds each cell's fixed nodes and scales: no mesh lookups here.)
    debug_assert!(prog.ring.len() == mesh.cells_of(v).len());
    let judged = match spec.single() {
        Some((Criterion::MinAngle, w)) => judge_ring(mesh, v, prog, cand, spec, &mut ws.cell_badness, |rc| {
            rc.min_angle_badness_with(cand, w)
        }),
        _ => judge_ring(mesh, v, prog, cand, spec, &mut ws.cell_badness, |rc| rc.badness_with(cand, spec)),
    };
    let Some(t_after) = judged else {
        ws.cell_badness.clear();
        out.status = PlacementStatus::Rejected;
        return out;
    };
    if t_after.is_nan() || t_after > t_before || cand == here {
        ws.cell_badness.clear();
        out.status = PlacementStatus::Rejected;
        return out;
    }
    out.x = cand;
    out.t = t_after;
    // In local units the move is of order 1 (inside the star's kernel): no overflow.
    let d = [(cand[0] - here[0]) / prog.h, (cand[1] - here[1]) / prog.h];
    out.moved_by = (d[0] * d[0] + d[1] * d[1]).sqrt();
    out.status =
        if out.approximate || out.local { PlacementStatus::MovedApproximate } else { PlacementStatus::Moved };
    out
}

/// The badness of each ring cell of `prog` with the vertex at `cand`, by `judge` (the ring
/// cell's own evaluation), pushed onto `badness`; their maximum, or `None` as soon as a cell
/// would not be valid.
#[inline(always)]
fn judge_ring(
    mesh: &Mesh,
    v: usize,
    prog: &StarProgram,
    cand: [f64; 2],
    spec: &Spec,
    badness: &mut Vec<f64>,
    judge: impl Fn(&RingCell) -> Option<f64>,
) -> Option<f64> {
    let mut t_after = f64::NEG_INFINITY;
    for (rc, &c) in prog.ring.iter().zip(mesh.cells_of(v)) {
        debug_assert_eq!(
            judge(rc).map(f64::to_bits),
            if mesh.is_frozen_cell(c as usize) {
                Some(f64::NEG_INFINITY.to_bits())
            } else {
                moved_triangle_badness(mesh, c as usize, v, cand, spec).map(f64::to_bits)
            }
        );
        let b = judge(rc)?;
        badness.push(b);
        t_after = t_after.max(b);
    }
    Some(t_after)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A certificate list made by element holds the slice it was made from, at every length
    /// (inline up to three entries, on the heap beyond).
    #[test]
    fn certificate_lists_hold_their_slices() {
        for n in 0..=6 {
            let ids: Vec<usize> = (0..n).map(|k| 7 * k + 3).collect();
            let ws: Vec<f64> = (0..n).map(|k| 0.25 * k as f64 - 0.5).collect();
            let (c, d) = (certificate_of(&ids), certificate_of(&ws));
            assert_eq!((&c[..], &d[..]), (&ids[..], &ws[..]));
            assert_eq!(c.spilled(), n > 3);
        }
    }

    /// A hint comes back from its two words unchanged, whatever its ids and flags.
    #[test]
    fn support_hints_round_trip_through_words() {
        for ids in [vec![], vec![0], vec![5, u32::MAX as usize - 1], vec![1 << 31, 7, (1 << 32) - 2]] {
            for at in [false, true] {
                let h = SupportHint { at, ..SupportHint::of(&ids) };
                assert_eq!(h.ids().1, ids.len());
                assert_eq!(SupportHint::from_words(h.to_words()), h, "{ids:?} {at}");
            }
        }
    }
}
