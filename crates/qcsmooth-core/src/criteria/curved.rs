//! A boundary vertex on a curved part of the boundary, under a surface tolerance: the star's
//! program with the vertex's quadric error bounded, Q(x) ≤ (ε h)².
//!
//! Which vertices are eligible and what Q is: [`crate::mesh::surface`] (corner-classified
//! boundary vertices whose input facets are all within 45° of each other; Q the sum of squared
//! distances to the planes, lines in 2D, of the vertex's input boundary facets, frozen when the
//! run starts; h the vertex's frozen length scale). The set E = {Q ≤ (ε h)²} is an ellipsoid,
//! or a degenerate one (a slab or an elliptic cylinder) when the facet normals do not span the
//! space (a vertex of a ruled part, e.g. a cylinder's side, whose normals all lie in one plane).
//! E is convex and t-independent, so the program min max_i q_i over kernel ∩ E stays
//! quasi-convex: every sublevel set is convex, and a KKT point is a global optimum.
//!
//! **At once, for volume-length programs** (`min-mean-ratio`, `min-volume-length`): the
//! dedicated solver takes the bound as one more member of its working sets
//! ([`SimplexSolver::solve_bounded`], [`qcp::powquad::solve_powquad_bounded_into`]), and its
//! certificate is that of the polytope program with the bound's tangent halfspace at the
//! optimum, which holds E'. In a sweep the solve starts from the vertex's last support
//! ([`place_curved_spatial_in`]), as an interior vertex's does (planar curved vertices
//! likewise start their first circle solve from it: [`place_curved_planar_in`]). A solve it declines, or
//! a bound too small for its tolerances ([`MIN_BOUND`]), goes to the cuts below.
//!
//! **Otherwise: outer approximation by supporting halfspaces** (Kelley's cutting
//! planes). Solve the program over kernel ∩ P, P a polytope containing E' (E shrunk by
//! [`SHELL`]). If the optimum x̄ lies in E, it is optimal for E' (P ⊇ E'), feasible for E, and
//! its certificate (that of the polytope program) stands. Otherwise add to P the halfspace
//! ∇Q(y)·(x − y) ≤ 0 supporting E' at a point y of its boundary (it contains E', Q being
//! convex, and it cuts x̄ off), drop the cuts that do not hold the last optimum (each contains
//! E' alone) and solve again. Any supporting cuts keep the guarantee; what they are decides the
//! number of solves:
//! - **Radial cuts**: y is where the segment from the input position (Q = 0 there: every input
//!   facet passes through it; the centre of E when its normals span the space) to x̄ leaves
//!   E'. A cut at the point of the segment from the current position x₀ instead, as at first,
//!   lies next to x₀ once the vertex sits on the bound, and the solves then creep along it.
//! - **A first cut before any solve** ([`WARM_CUT`]): a vertex already near the bound (its Q
//!   above a quarter of E''s) starts with the radial cut through its own position, since its
//!   optimum usually stays on the bound; one whose optimum lies inside E is not hindered (the cut
//!   contains E'). Other vertices (those at or near their input position) start with the
//!   radial cut towards their link's centroid, the Laplacian position: the optimum tends to
//!   leave E on that side (on the bulged benchmark meshes from the input, the solves per
//!   placement fall from 2.5 to 1.9 for tetrahedra and from 1.6 to 1.3 for triangles; after
//!   3 sweeps, for triangles, from 1.2 to 1.0). Where the optimum lies inside E the cut costs
//!   nothing but one halfspace more.
//! - **The first bounding box** of the LP-type driver is sized by the kernel alone
//!   ([`crate::qcp::SolveOptions::box_walls`]): a cut may pass close to x₀, and a box shrunk to
//!   that clearance takes many doublings to reach the optimum.
//!
//! Each point where the segment x₀x̄ crosses ∂E' is feasible (in E, and in the kernel, convex,
//! which contains x₀ and x̄); when [`MAX_CUTS`] cuts do not settle the solve the best of them is
//! proposed as an approximate move. The qcp solvers are unchanged: cuts are ordinary halfspaces.
//! In the plane the circle solver solves the polytope programs of circle criteria, each solve
//! after a cut warm-started from the last support with the new cut ([`planar_solver`]). For
//! simplices the dedicated solver of the volume-length programs ([`crate::qcp::powquad`]:
//! `min-mean-ratio`, `min-volume-length`) solves them as it solves an interior vertex's, the
//! first cold, each later one warm-started from the last support (its families, its halfspaces
//! still there) with the new cut ([`SimplexSolver`]); a solve it declines, or one that does not
//! move off the last point (the new cut went unfelt), hands the rest of the loop to the general
//! driver, as do programs of other criteria. Either way a solve's certificate is its own.
//! (A position accepted in the shell between E' and E is handled by cutting the ellipsoid
//! halfway between its level and E's instead of E'.) A single solve with the bound as one
//! more family, τ + K (Q/r² − 1) (a convex quadratic whose region at the level τ of x₀ is E),
//! gives the same guarantee only when K is steep enough that its region at the optimum still
//! holds E' (K ≈ 1000 (1 + |τ|)); the driver's Newton steps then fail on most stars, and its
//! fallbacks cost a hundred solves.
//!
//! **Tangential motion** is not bounded by E when it is degenerate (along a cylinder's axis E
//! is unbounded): there the star's kernel bounds it (moving a boundary vertex past its boundary
//! neighbours inverts the cells on their boundary facets, and the kernel intersected with the
//! slab of half-width ε h is bounded), as does the solver's bounding box. The bound on the
//! distance to the surface is checked at acceptance, not only through Q (Q bounds distances to
//! planes, not to the facets themselves): a move is accepted only when the distance from the
//! new position to the union of the vertex's input facets ([`crate::mesh::surface::distance_to_facets`],
//! an upper bound of its distance to the input surface) is at most ε h, besides the acceptance
//! rules of every placement (exact validity, the star's worst not rising).

use super::placement::{
    solve_with_fallbacks_walls_in, PlaceOptions, PlacementStatus, SlidePlacement, Solver, MARGIN_ACTIVE_TOL,
    STAY_TOL,
};
use super::planar::place::{solve_star_circles_over, SupportHint};
use super::planar::program::{cell_badness_moved, star_program_into, StarProgram};
use super::spatial::pieces::as_powquad_into;
use super::spatial::program::{simplex_star_families_into, simplex_star_program_into, SimplexProgram};
use super::spatial::simplex_cell_badness;
use super::Spec;
use crate::mesh::surface::{distance_to_facets, Facet, FacetScratch, InputSurface, Quadric};
use crate::mesh::Mesh;
use crate::qcp::{self, Family, Halfspace, Status};
use crate::Result;

/// The program bounds Q by (1 − SHELL)² (ε h)²: a solve stops when its point meets the full
/// bound, and the cuts close the shell in a few rounds.
pub const SHELL: f64 = 1e-3;

/// A cut counts as holding the optimum when its slack there is below this (local units).
const CUT_ACTIVE_TOL: f64 = 1e-9;

/// Most cuts per placement.
pub const MAX_CUTS: usize = 24;

/// The outcome of an ellipsoid-constrained solve (local frame).
#[derive(Clone, Debug)]
pub struct InEllipsoid<const D: usize> {
    /// The point (a feasible one: in the kernel and in E).
    pub x: [f64; D],
    /// The program's level there (max of the families).
    pub t: f64,
    /// Optimal for the program over kernel ∩ E' with a certificate (that of the last
    /// polytope program, left in [`EllipsoidBuffers`]).
    pub optimal: bool,
    /// How many of the final halfspaces ([`EllipsoidBuffers::halfspaces`]) come first from the
    /// kernel (the rest are cuts).
    pub kernel_len: usize,
    /// Number of cuts added (the first one before any solve when the vertex starts near the
    /// bound, see [`WARM_CUT`]).
    pub cuts: usize,
    /// Solves of the star's program.
    pub solves: usize,
}

/// What a cutting-plane solve ([`solve_in_ellipsoid_by`]) leaves behind, reused from one solve
/// to the next (no allocation once grown): the final polytope program's halfspaces (the kernel,
/// then the cuts) and its solution, whose certificate is for those halfspaces.
pub struct EllipsoidBuffers<const D: usize> {
    /// The final polytope program's halfspaces (kernel and cuts), for verification.
    pub halfspaces: Vec<Halfspace<D>>,
    /// The final polytope program's solution.
    pub solution: qcp::Solution<D>,
}

impl<const D: usize> Default for EllipsoidBuffers<D> {
    fn default() -> Self {
        EllipsoidBuffers { halfspaces: Vec::new(), solution: qcp::Solution::empty([0.0; D]) }
    }
}

/// A vertex whose quadric error is above this fraction of the cut ellipsoid's bound (it has
/// left the surface by about half of what it may) starts with the cut at its radial point
/// (see the module docs): near the bound, the optimum usually stays on it.
pub const WARM_CUT: f64 = 0.25;

/// The smallest λ ≥ 0 with Q(p + λ d) = `target`, given Q(p) < `target` (`None` when the ray
/// does not reach it).
fn crossing<const D: usize>(q: &Quadric<D>, p: &[f64; D], d: &[f64; D], target: f64) -> Option<f64> {
    // Q(p + λ d) = Q(p) + 2 β λ + α λ², β = ∇Q(p)/2 · d, α = dᵀAd; k = target − Q(p) > 0.
    let g = q.half_grad(p);
    let beta: f64 = (0..D).map(|i| g[i] * d[i]).sum();
    let mut alpha = 0.0;
    for i in 0..D {
        for j in 0..D {
            alpha += d[i] * q.a[i][j] * d[j];
        }
    }
    let k = target - q.value(p);
    if !(k > 0.0) {
        return None;
    }
    let disc = (beta * beta + alpha * k).max(0.0).sqrt();
    let lambda = if beta >= 0.0 { k / (beta + disc) } else { (disc - beta) / alpha };
    (lambda.is_finite() && lambda >= 0.0).then_some(lambda)
}

/// The supporting halfspace of {Q ≤ Q(y)} at y, unit normal (`None` at a minimum of Q).
fn cut_at<const D: usize>(q: &Quadric<D>, y: &[f64; D]) -> Option<Halfspace<D>> {
    let g = q.half_grad(y);
    let n = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(n > 0.0 && n.is_finite()) {
        return None;
    }
    let a = g.map(|v| v / n);
    let b: f64 = (0..D).map(|i| a[i] * y[i]).sum();
    Some(Halfspace { a, b })
}

/// The level of E' for a current position of quadric error `c`, under the bound `r2`: cuts
/// support E' while the current position is inside it; from a position accepted in the shell
/// between E' and E, they support the ellipsoid halfway between it and E: either contains E',
/// keeps x₀ strictly feasible, and lies inside E. `None` when x₀ is outside E.
fn shrunk_level(c: f64, r2: f64) -> Option<f64> {
    let inner = r2 * (1.0 - SHELL) * (1.0 - SHELL);
    if c < inner {
        Some(inner)
    } else if c < r2 {
        Some(0.5 * (c + r2))
    } else {
        None
    }
}

/// Minimises max_i q_i over `kernel` ∩ {Q ≤ r2} from the current position 0 (which must meet
/// Q(0) < r2; `None` otherwise), by supporting cuts (see the module docs). `centre` is a point
/// where Q is smallest (the input position: Q = 0 there); the cuts are taken where the
/// segment from it to the candidate leaves the cut ellipsoid. The final polytope program's
/// halfspaces and solution are left in `buf`.
#[allow(clippy::too_many_arguments)]
pub fn solve_in_ellipsoid<const D: usize, F: Family<D>>(
    fams: &[F],
    kernel: &[Halfspace<D>],
    q: &Quadric<D>,
    centre: &[f64; D],
    r2: f64,
    lead: Option<[f64; D]>,
    opts: &PlaceOptions,
    buf: &mut EllipsoidBuffers<D>,
) -> Option<InEllipsoid<D>> {
    let walls = kernel.len();
    let mut qws = qcp::Workspace::new();
    let solve = |hs: &[Halfspace<D>], out: &mut qcp::Solution<D>| {
        solve_with_fallbacks_walls_in(&mut qws, fams, hs, walls, [0.0; D], opts, out)
    };
    solve_in_ellipsoid_by(fams, kernel, q, centre, r2, lead, buf, solve)
}

/// [`solve_in_ellipsoid`] with the solver of the polytope programs given: `solve(hs, out)`
/// solves the star's program `fams` over the halfspaces `hs` (the kernel first, then the cuts)
/// from x₀ = 0 into `out` (all of it: `out` holds the last solve's leftovers), with a
/// certificate for `fams` and `hs` when optimal.
#[allow(clippy::too_many_arguments)]
pub fn solve_in_ellipsoid_by<const D: usize, F: Family<D>>(
    fams: &[F],
    kernel: &[Halfspace<D>],
    q: &Quadric<D>,
    centre: &[f64; D],
    r2: f64,
    lead: Option<[f64; D]>,
    buf: &mut EllipsoidBuffers<D>,
    mut solve: impl FnMut(&[Halfspace<D>], &mut qcp::Solution<D>),
) -> Option<InEllipsoid<D>> {
    let EllipsoidBuffers { halfspaces: hs, solution: sol } = buf;
    let x0 = [0.0; D];
    let c = q.value(&x0);
    let target = shrunk_level(c, r2)?;
    // Radial cuts from the centre, when it is inside the cut ellipsoid (else from x₀).
    let from = if q.value(centre) < target { *centre } else { x0 };
    let radial = |x: &[f64; D]| -> Option<[f64; D]> {
        let d: [f64; D] = std::array::from_fn(|i| x[i] - from[i]);
        let l = crossing(q, &from, &d, target)?;
        Some(std::array::from_fn(|i| from[i] + l * d[i]))
    };
    let level = |x: &[f64; D]| fams.iter().map(|f| f.value(x)).fold(f64::NEG_INFINITY, f64::max);
    hs.clear();
    hs.extend_from_slice(kernel);
    let mut cuts = 0;
    if c > WARM_CUT * target && from != x0 {
        if let Some(h) = radial(&x0).and_then(|y| cut_at(q, &y)) {
            hs.push(h);
            cuts += 1;
        }
    } else if let Some(p) = lead {
        // (Where the segment from the centre towards the lead point leaves E'.)
        if let Some(h) = radial(&p).and_then(|y| cut_at(q, &y)) {
            hs.push(h);
            cuts += 1;
        }
    }
    let mut best: Option<([f64; D], f64)> = None;
    for solves in 1..=MAX_CUTS + 1 {
        solve(hs, sol);
        let xb = sol.x;
        if !xb.iter().all(|v| v.is_finite()) {
            return None;
        }
        if q.value(&xb) <= r2 {
            let optimal = sol.status == Status::Optimal;
            let t = if optimal { sol.t } else { level(&xb) };
            let (x, t, optimal) = match best {
                Some((y, ty)) if !optimal && ty < t => (y, ty, false),
                _ => (xb, t, optimal),
            };
            return Some(InEllipsoid { x, t, optimal, kernel_len: kernel.len(), cuts, solves });
        }
        // The feasible point where the segment x₀ → xb leaves the cut ellipsoid (in the
        // kernel, which is convex and holds both ends): the answer if the cuts do not settle.
        let lambda = crossing(q, &x0, &xb, target)?.min(1.0);
        let y = xb.map(|v| lambda * v);
        let ty = level(&y);
        if best.is_none_or(|(_, tb)| ty < tb) {
            best = Some((y, ty));
        }
        if solves > MAX_CUTS {
            let (y, ty) = best?;
            return Some(InEllipsoid { x: y, t: ty, optimal: false, kernel_len: kernel.len(), cuts, solves });
        }
        let h = radial(&xb).and_then(|yc| cut_at(q, &yc)).or_else(|| cut_at(q, &y))?;
        // Cuts that do not hold the last optimum are dropped (each one contains E' on its
        // own, so what is left is still an outer approximation): fewer, less parallel
        // halfspaces for the next solve.
        let nk = kernel.len();
        let mut keep = nk;
        for i in nk..hs.len() {
            if -hs[i].violation(&xb) <= CUT_ACTIVE_TOL {
                hs[keep] = hs[i];
                keep += 1;
            }
        }
        hs.truncate(keep);
        hs.push(h);
        cuts += 1;
    }
    None
}

/// The input surface and the tolerance ε (relative to each vertex's frozen length scale) of a
/// run with curved boundaries.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceBound<'a> {
    /// The input surface, frozen when the run started.
    pub surface: &'a InputSurface,
    /// The tolerance ε.
    pub eps: f64,
}

/// `x` in the frame y = (x − origin) / h.
fn local_point<const D: usize>(x: &[f64; D], origin: &[f64; D], h: f64) -> [f64; D] {
    std::array::from_fn(|i| (x[i] - origin[i]) / h)
}

/// Whether the solve's point sits on one of the halfspaces `hs`.
fn on_some_halfspace<const D: usize>(hs: &[Halfspace<D>], x: &[f64; D]) -> bool {
    hs.iter().any(|h| {
        let n = h.a.iter().map(|c| c * c).sum::<f64>().sqrt();
        -h.violation(x) <= MARGIN_ACTIVE_TOL * n
    })
}

/// The solver of the polytope programs of a planar star `prog` (see [`solve_in_ellipsoid_by`]):
/// a program of circle families goes to the circle solver, as an interior vertex's does (the
/// cuts are halfplanes like the kernel's). The first solve is an interior vertex's (a cold
/// start, ties towards the link's centroid), which settles the vertices whose optimum lies in
/// E at the cost of an interior placement. Each later solve, after a cut, starts from the last
/// solve's support with the new cut in place of the old ones (usually the new support, or
/// one pivot from it), and resolves a tied segment of optima towards x₀, as the general
/// driver does: towards the link's centroid the cuts would walk such a segment one cut at a
/// time. Programs the circle solver declines take the general driver (with `qws`).
pub fn planar_solver<'a>(
    prog: &'a StarProgram,
    spec: &Spec,
    opts: &'a PlaceOptions,
    qws: &'a mut qcp::Workspace<2>,
) -> impl FnMut(&[Halfspace<2>], &mut qcp::Solution<2>) + 'a {
    let mut solver = PlanarSolver::new(prog, spec, opts, qws, None);
    move |hs: &[Halfspace<2>], sol: &mut qcp::Solution<2>| solver.solve(hs, sol)
}

/// The state of [`planar_solver`]'s solves.
pub struct PlanarSolver<'a> {
    prog: &'a StarProgram,
    opts: &'a PlaceOptions,
    qws: &'a mut qcp::Workspace<2>,
    /// Whether the circle solver still takes the solves.
    circles: bool,
    /// The last circle solve's support (families, kernel halfplanes and cuts, ids as the
    /// circle solver's), or the first solve's guess.
    last: Option<([usize; 3], usize)>,
    solves: usize,
}

impl<'a> PlanarSolver<'a> {
    /// The solver of `prog`'s polytope programs ([`planar_solver`]), its first solve started
    /// from `first` (the support of the vertex's last placement, families and kernel
    /// halfplanes) with the first cut; that solve still resolves a tied segment of optima
    /// towards the link's centroid.
    pub fn new(
        prog: &'a StarProgram,
        spec: &Spec,
        opts: &'a PlaceOptions,
        qws: &'a mut qcp::Workspace<2>,
        first: Option<([usize; 3], usize)>,
    ) -> Self {
        let circles = spec.circle_solvable() && !spec.squared_circles();
        PlanarSolver { prog, opts, qws, circles, last: first, solves: 0 }
    }

    /// Solves the star's program over `hs` (the kernel first, then the cuts) from x₀ = 0.
    pub fn solve(&mut self, hs: &[Halfspace<2>], sol: &mut qcp::Solution<2>) {
        let prog = self.prog;
        let (nf, nk) = (prog.pieces.len(), prog.kernel.len());
        self.solves += 1;
        if self.circles && self.solves > CIRCLE_SOLVES {
            self.circles = false;
        }
        if self.circles {
            let mut hint = [0usize; 3];
            let mut n = 0;
            let centred = self.solves == 1;
            if let Some((ids, m)) = self.last {
                // The cuts are renumbered between solves (and the last one is new): the
                // support's families and kernel halfplanes, then the newest cut.
                for &i in ids[..m].iter().filter(|&&i| i < nf + nk) {
                    hint[n] = i;
                    n += 1;
                }
                if n < 3 && hs.len() > nk {
                    hint[n] = nf + hs.len() - 1;
                    n += 1;
                }
            }
            sol.reset([0.0, 0.0]);
            match solve_star_circles_over(prog, hs, &hint[..n], centred, sol) {
                Some(h) => {
                    self.last = Some(h.ids());
                    return;
                }
                // (Declined: the general driver from now on.)
                None => self.circles = false,
            }
        }
        solve_with_fallbacks_walls_in(self.qws, &prog.pieces, hs, nk, [0.0; 2], self.opts, sol)
    }

    /// The families and kernel halfplanes of the last solve's support when the circle solver
    /// made it (the next placement's `first`), else `None`.
    pub fn support(&self) -> Option<([usize; 3], usize)> {
        let (nf, nk) = (self.prog.pieces.len(), self.prog.kernel.len());
        let (ids, m) = self.last.filter(|_| self.circles && self.solves > 0)?;
        let mut out = [0usize; 3];
        let mut n = 0;
        for &i in ids[..m].iter().filter(|&&i| i < nf + nk) {
            out[n] = i;
            n += 1;
        }
        (n > 0).then_some((out, n))
    }
}

/// The circle solver's share of the solves of a planar curved placement ([`planar_solver`]);
/// the later ones take the general driver. Where the optimum is a tied segment, its point
/// nearest x₀ may lie outside E however much of the segment lies inside, and the cuts then
/// walk the segment (the general driver's basis, which only leans towards x₀, stops inside).
pub const CIRCLE_SOLVES: usize = 3;

/// The reusable storage of a [`SimplexSolver`] (no allocation once grown).
pub struct SimplexSolverState<const D: usize> {
    /// The program as families of the dedicated solver (empty: not of its class, or given up).
    fams: Vec<qcp::powquad::PowQuad<D>>,
    ws: qcp::powquad::PowQuadWorkspace,
    /// The general driver's workspace.
    qws: qcp::Workspace<D>,
    /// Whether a dedicated solve ran; then its support: its families, its active halfspaces
    /// (by value) and its point.
    has_last: bool,
    last_basis: Vec<usize>,
    last_walls: Vec<Halfspace<D>>,
    last_x: [f64; D],
    /// The next solve's hint, and the kept cuts of the last support (scratch).
    hint: Vec<qcp::powquad::Member>,
    cuts: Vec<usize>,
}

impl<const D: usize> Default for SimplexSolverState<D> {
    fn default() -> Self {
        SimplexSolverState {
            fams: Vec::new(),
            ws: Default::default(),
            qws: qcp::Workspace::new(),
            has_last: false,
            last_basis: Vec::new(),
            last_walls: Vec::new(),
            last_x: [0.0; D],
            hint: Vec::new(),
            cuts: Vec::new(),
        }
    }
}

/// The solver of the polytope programs of a simplex star `prog` (see [`solve_in_ellipsoid_by`]),
/// as an interior vertex's program is solved: a volume-length program (`min-mean-ratio`,
/// `min-volume-length`: [`qcp::powquad`]) goes to the dedicated solver, cold at the first solve
/// (an interior placement's solve, with the first cut as one more halfspace), and after each cut
/// warm-started from the last solve's support: its families, its active halfspaces that are
/// still there (the kernel's, and the cuts kept because they hold the last optimum, found by
/// value since the cuts are renumbered), and the new cut, which the new optimum lies on (the
/// old one violates it, and the optimum is unique). When that is more than d+1 members the
/// old cuts go first, then the new cut (the solver's pivot brings it in from the old support).
/// A solve the dedicated solver declines, whose certificate does not verify when
/// `check_certificate` is set, or that lands where the last one did (within `STALL`: the new
/// cut went unfelt), goes to the general driver ([`solve_with_fallbacks_walls_in`]),
/// as do all later ones; other programs take the general driver throughout. Its storage is a
/// [`SimplexSolverState`], reused across placements.
pub struct SimplexSolver<'a, const D: usize> {
    prog: &'a SimplexProgram<D>,
    opts: &'a PlaceOptions,
    check_certificate: bool,
    st: &'a mut SimplexSolverState<D>,
    /// Solves the dedicated solver settled.
    pub dedicated: usize,
    /// Of those, the warm-started ones (after a cut).
    pub warm: usize,
    /// Solves the general driver took.
    pub general: usize,
}

impl<'a, const D: usize> SimplexSolver<'a, D> {
    /// [`Self::new`] with the dedicated solver's families already in `st` (built from the star
    /// directly, [`simplex_star_families_into`]: the ones [`Self::new`] would make of `prog`'s
    /// pieces, which may then be absent), without certificate checks (which need the pieces).
    pub fn with_families(
        prog: &'a SimplexProgram<D>,
        opts: &'a PlaceOptions,
        st: &'a mut SimplexSolverState<D>,
    ) -> Self {
        Self::start(prog, opts, false, st)
    }

    /// The solver of `prog`'s polytope programs (see the type's docs), in the storage `st`.
    pub fn new(
        prog: &'a SimplexProgram<D>,
        opts: &'a PlaceOptions,
        check_certificate: bool,
        st: &'a mut SimplexSolverState<D>,
    ) -> Self {
        if !(opts.solver == Solver::LpType && as_powquad_into(&prog.pieces, &mut st.fams)) {
            st.fams.clear();
        }
        Self::start(prog, opts, check_certificate, st)
    }

    fn start(
        prog: &'a SimplexProgram<D>,
        opts: &'a PlaceOptions,
        check_certificate: bool,
        st: &'a mut SimplexSolverState<D>,
    ) -> Self {
        st.has_last = false;
        SimplexSolver { prog, opts, check_certificate, st, dedicated: 0, warm: 0, general: 0 }
    }

    /// The dedicated solver's counts of its last solve.
    pub fn stats(&self) -> qcp::powquad::PowQuadStats {
        self.st.ws.stats
    }

    /// The star's program over kernel ∩ E' solved at once from x₀ = 0, when it is a
    /// volume-length program: the dedicated solver with the bound as one more member of its
    /// working sets ([`qcp::powquad::solve_powquad_bounded_into`]), E' as in
    /// [`solve_in_ellipsoid_by`] (the same level, `None` when x₀ is outside E). The result's
    /// polytope program, in `buf`, is the kernel plus, where the bound is in the support, its
    /// tangent halfspace at the optimum (one cut: it contains E', and the optimum is its
    /// program's, certified). `hint`, a guessed working set (the support of the same star's
    /// last bounded solve, the bound as `Wall(kernel.len())`), is tried first. `None` when the
    /// solver declines, E' is smaller than [`MIN_BOUND`], the point misses E by the solver's
    /// tolerance or, with `check_certificate`, the certificate does not verify: the
    /// cutting-plane loop then solves it.
    pub fn solve_bounded(
        &mut self,
        q: &Quadric<D>,
        r2: f64,
        hint: &[qcp::powquad::Member],
        buf: &mut EllipsoidBuffers<D>,
    ) -> Option<InEllipsoid<D>> {
        let st = &mut *self.st;
        if st.fams.is_empty() {
            return None;
        }
        let (prog, nk) = (self.prog, self.prog.kernel.len());
        let x0 = [0.0; D];
        let target = shrunk_level(q.value(&x0), r2)?;
        if !(target.sqrt() >= MIN_BOUND) {
            return None;
        }
        let quad = qcp::powquad::QuadBound { a: q.a, b: q.b, c: q.c, level: target };
        let EllipsoidBuffers { halfspaces: hs, solution: sol } = buf;
        sol.reset(x0);
        if !qcp::powquad::solve_powquad_bounded_into(&mut st.ws, &st.fams, &prog.kernel, &quad, x0, hint, sol)
        {
            return None;
        }
        hs.clear();
        hs.extend_from_slice(&prog.kernel);
        let mut cuts = 0;
        if let Some(k) = sol.active_halfspaces.iter().position(|&j| j == nk) {
            let (h, scale) = qcp::powquad::tangent_of_bound(&quad, &sol.x)?;
            hs.push(h);
            sol.mu[k] *= scale;
            cuts = 1;
        }
        if !(q.value(&sol.x) <= r2)
            || (self.check_certificate && qcp::verify(&prog.pieces, hs, sol, qcp::CERTIFICATE_TOL).is_err())
        {
            return None;
        }
        self.dedicated += 1;
        Some(InEllipsoid { x: sol.x, t: sol.t, optimal: true, kernel_len: nk, cuts, solves: 1 })
    }

    /// Solves the star's program over `hs` (the kernel first, then the cuts) from x₀ = 0.
    pub fn solve(&mut self, hs: &[Halfspace<D>]) -> qcp::Solution<D> {
        let mut sol = qcp::Solution::empty([0.0; D]);
        self.solve_into(hs, &mut sol);
        sol
    }

    /// [`Self::solve`] into `sol`.
    pub fn solve_into(&mut self, hs: &[Halfspace<D>], sol: &mut qcp::Solution<D>) {
        let (prog, nk) = (self.prog, self.prog.kernel.len());
        let st = &mut *self.st;
        if !st.fams.is_empty() {
            use qcp::powquad::Member;
            st.hint.clear();
            let warm = st.has_last;
            if warm {
                st.hint.extend(st.last_basis.iter().map(|&i| Member::Family(i as u32)));
                let newest = hs.len().checked_sub(1).filter(|&j| j >= nk);
                st.cuts.clear();
                for w in &st.last_walls {
                    let found = hs[..newest.unwrap_or(hs.len())].iter().position(|h| h == w);
                    match found {
                        Some(j) if j < nk => st.hint.push(Member::Wall(j as u32)),
                        Some(j) => st.cuts.push(j),
                        None => {}
                    }
                }
                // Old cuts first out when the support with the new cut overflows d+1.
                let room = (D + 1).saturating_sub(st.hint.len());
                let with_new = newest.is_some() && room > 0;
                let keep = room.saturating_sub(with_new as usize).min(st.cuts.len());
                st.hint.extend(st.cuts[st.cuts.len() - keep..].iter().map(|&j| Member::Wall(j as u32)));
                if let (true, Some(j)) = (with_new, newest) {
                    st.hint.push(Member::Wall(j as u32));
                }
            }
            sol.reset([0.0; D]);
            let ok = qcp::powquad::solve_powquad_into(&mut st.ws, &st.fams, hs, [0.0; D], &st.hint, sol)
                && (!self.check_certificate
                    || qcp::verify(&prog.pieces, hs, sol, qcp::CERTIFICATE_TOL).is_ok());
            // A re-solve that lands where the last one did has not felt the new cut (it cuts
            // the last point off by less than the solvers' tolerance, as where Q is steep at a
            // scale of rounding): the cuts would not progress, and the general driver takes
            // over (its point differs by rounding).
            let stalled = st.has_last
                && (0..D).map(|i| (sol.x[i] - st.last_x[i]).powi(2)).sum::<f64>() <= STALL * STALL;
            if ok && !stalled {
                self.dedicated += 1;
                self.warm += warm as usize;
                st.last_walls.clear();
                st.last_walls.extend(sol.active_halfspaces.iter().map(|&j| hs[j]));
                st.last_basis.clear();
                st.last_basis.extend_from_slice(&sol.basis);
                st.last_x = sol.x;
                st.has_last = true;
                return;
            }
            // (Declined, or stalled: the general driver from now on.)
            st.fams.clear();
        }
        self.general += 1;
        solve_with_fallbacks_walls_in(&mut st.qws, &prog.pieces, hs, nk, [0.0; D], self.opts, sol)
    }
}

/// The smallest radius of E' (√ of its level, local units) that [`SimplexSolver::solve_bounded`]
/// takes on: below it the solver's tolerances are as large as the bound (a vertex pinned to
/// its surface by rounding), and the cutting planes settle it.
pub const MIN_BOUND: f64 = 1e-6;

/// A dedicated re-solve whose point is within this of the last one's (local units) has stalled
/// ([`SimplexSolver`]).
const STALL: f64 = 1e-12;

/// Reusable storage of the curved placements ([`place_curved_planar_in`],
/// [`place_curved_spatial_in`]) of one sweep thread: a placement allocates nothing once it is
/// warm.
#[derive(Default)]
pub struct CurvedWorkspace {
    planar: StarProgram,
    spatial: SimplexProgram<3>,
    facets: FacetScratch,
    buf2: EllipsoidBuffers<2>,
    buf3: EllipsoidBuffers<3>,
    qws2: qcp::Workspace<2>,
    simplex: SimplexSolverState<3>,
    /// Storage for the next placement's per-cell badness ([`Self::recycle`]).
    cells: Vec<f64>,
}

impl CurvedWorkspace {
    /// Hands back a placement's per-cell badness vector, whose storage the next placement
    /// reuses.
    pub fn recycle(&mut self, mut cell_badness: Vec<f64>) {
        cell_badness.clear();
        self.cells = cell_badness;
    }
}

/// The placement of curved boundary vertex `v` of a planar mesh (eligible by
/// [`InputSurface::curved`]) under the surface bound, given its star's current worst.
pub fn place_curved_planar(
    mesh: &Mesh,
    bound: &SurfaceBound<'_>,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
) -> Result<SlidePlacement<2>> {
    let mut ws = CurvedWorkspace::default();
    place_curved_planar_in(mesh, bound, v, spec, opts, t_before, check_certificate, &mut [0; 2], &mut ws)
}

/// [`place_curved_planar`] in the reusable storage `ws` (hand the placement's `cell_badness`
/// back with [`CurvedWorkspace::recycle`]), its first circle solve started from `hint`, the
/// words of a [`SupportHint`] (the families and kernel halfplanes of the vertex's last
/// placement's support, as a sweep keeps one per vertex; all zero for none), which becomes
/// this placement's (zero when the circle solver did not make its last solve).
#[allow(clippy::too_many_arguments)]
pub fn place_curved_planar_in(
    mesh: &Mesh,
    bound: &SurfaceBound<'_>,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
    hint: &mut [u64; 2],
    ws: &mut CurvedWorkspace,
) -> Result<SlidePlacement<2>> {
    let here: [f64; 2] = mesh.point(v);
    let mut out = SlidePlacement::staying(here, t_before);
    let CurvedWorkspace {
        planar: prog,
        facets: FacetScratch { keys, f2: facets, .. },
        buf2: buf,
        qws2,
        cells,
        ..
    } = ws;
    let eps = bound.eps;
    bound.surface.facets_of_into::<2>(mesh, v, keys, facets);
    if facets.is_empty() {
        return Ok(out);
    }
    star_program_into(mesh, v, spec, prog)?;
    let prog = &*prog;
    let hv = spec.vertex_scale(v);
    let q = Quadric::local(facets, &prog.origin, prog.h);
    let r2 = (eps * hv / prog.h).powi(2);
    let centre = local_point(&bound.surface.input_point(v), &prog.origin, prog.h);
    let first = SupportHint::from_words(*hint).ids();
    *hint = [0; 2];
    let mut solver = PlanarSolver::new(prog, spec, opts, qws2, (first.1 > 0).then_some(first));
    let solve = |hs: &[Halfspace<2>], sol: &mut qcp::Solution<2>| solver.solve(hs, sol);
    let sol =
        solve_in_ellipsoid_by(&prog.pieces, &prog.kernel, &q, &centre, r2, Some(prog.centre), buf, solve);
    if let Some((ids, n)) = solver.support() {
        *hint = SupportHint::of_ids(&ids[..n]).to_words();
    }
    let Some(sol) = sol else {
        return Ok(out);
    };
    let t_opt = sol.t.max(prog.floor);
    let t_here = t_before.min(prog.objective(&[0.0, 0.0]));
    let cand = prog.to_global(&sol.x);
    out.cell_badness = std::mem::take(cells);
    Ok(conclude(
        out,
        &prog.pieces,
        &sol,
        buf,
        check_certificate,
        t_opt,
        t_here,
        cand,
        facets,
        eps * hv,
        prog.h,
        |c| {
            if mesh.is_frozen_cell(c) {
                f64::NEG_INFINITY
            } else {
                cell_badness_moved(mesh, c, v, cand, spec)
            }
        },
        mesh.cells_of(v),
    ))
}

/// The placement of curved boundary vertex `v` of a tetrahedral mesh (eligible by
/// [`InputSurface::curved`]) under the surface bound, given its star's current worst.
pub fn place_curved_spatial(
    mesh: &Mesh,
    bound: &SurfaceBound<'_>,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
) -> Result<SlidePlacement<3>> {
    let mut ws = CurvedWorkspace::default();
    place_curved_spatial_in(mesh, bound, v, spec, opts, t_before, check_certificate, &mut [0; 2], &mut ws)
}

/// [`place_curved_spatial`] in the reusable storage `ws` (hand the placement's `cell_badness`
/// back with [`CurvedWorkspace::recycle`]), warm-started from `hint`, the words of a
/// [`qcp::powquad::Hint`] (the support of the vertex's last bounded solve, as a sweep keeps
/// one per vertex; all zero for none), which becomes this solve's support (zero when the
/// bounded solve did not settle it).
#[allow(clippy::too_many_arguments)]
pub fn place_curved_spatial_in(
    mesh: &Mesh,
    bound: &SurfaceBound<'_>,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    check_certificate: bool,
    hint: &mut [u64; 2],
    ws: &mut CurvedWorkspace,
) -> Result<SlidePlacement<3>> {
    let here: [f64; 3] = mesh.point(v);
    let mut out = SlidePlacement::staying(here, t_before);
    let CurvedWorkspace {
        spatial: prog,
        facets: FacetScratch { keys, f3: facets, .. },
        buf3: buf,
        simplex,
        cells,
        ..
    } = ws;
    let eps = bound.eps;
    bound.surface.facets_of_into::<3>(mesh, v, keys, facets);
    if facets.is_empty() || mesh.dim() != 3 {
        return Ok(out);
    }
    // Without certificate checks (sweeps), a volume-length program's families are built from
    // the star directly, as an interior vertex's are, and its pieces only when the bounded
    // solve declines (the cutting planes and the general driver need them).
    let mut direct = !check_certificate
        && opts.solver == Solver::LpType
        && simplex_star_families_into(mesh, v, spec, prog, &mut simplex.fams)
        && !simplex.fams.is_empty();
    if !direct {
        simplex_star_program_into(mesh, v, spec, prog);
    }
    let hv = spec.vertex_scale(v);
    let q = Quadric::local(facets, &prog.origin, prog.h);
    let r2 = (eps * hv / prog.h).powi(2);
    let centre = local_point(&bound.surface.input_point(v), &prog.origin, prog.h);
    let guess = qcp::powquad::Hint::from_words(*hint);
    *hint = [0; 2];
    let bounded = if direct {
        SimplexSolver::with_families(prog, opts, simplex).solve_bounded(&q, r2, guess.members(), buf)
    } else {
        SimplexSolver::new(prog, opts, check_certificate, simplex).solve_bounded(&q, r2, guess.members(), buf)
    };
    let sol = match bounded {
        Some(sol) => {
            let s = &buf.solution;
            *hint = qcp::powquad::Hint::of_support(&s.basis, &s.active_halfspaces).to_words();
            Some(sol)
        }
        None => {
            if direct {
                // (the same program with its pieces, whose families are the direct ones bit
                // for bit)
                simplex_star_program_into(mesh, v, spec, prog);
                direct = false;
            }
            let prog = &*prog;
            let mut solver = SimplexSolver::new(prog, opts, check_certificate, simplex);
            let solve = |hs: &[Halfspace<3>], sol: &mut qcp::Solution<3>| solver.solve_into(hs, sol);
            solve_in_ellipsoid_by(&prog.pieces, &prog.kernel, &q, &centre, r2, Some(prog.centre), buf, solve)
        }
    };
    let Some(sol) = sol else {
        return Ok(out);
    };
    let prog = &*prog;
    let t_opt = prog.badness_of(sol.t.max(prog.floor));
    // (Directly built families: their values are the pieces' bit for bit.)
    let here_level = if direct {
        simplex.fams.iter().map(|f| f.value(&[0.0; 3])).fold(prog.floor, f64::max)
    } else {
        prog.objective(&[0.0; 3])
    };
    let t_here = t_before.min(prog.badness_of(here_level));
    let cand = prog.to_global(&sol.x);
    out.cell_badness = std::mem::take(cells);
    Ok(conclude(
        out,
        &prog.pieces,
        &sol,
        buf,
        check_certificate,
        t_opt,
        t_here,
        cand,
        facets,
        eps * hv,
        prog.h,
        |c| {
            if mesh.is_frozen_cell(c) {
                f64::NEG_INFINITY
            } else {
                simplex_cell_badness::<3>(mesh, c, spec, Some((v, cand)))
            }
        },
        mesh.cells_of(v),
    ))
}

/// What both placements do once the bounded program is solved (`t_opt` and `t_here` in
/// badness units, `cand` the optimum in mesh coordinates): the certificate check, the stay
/// rule, the surface bound on the candidate, then the shared acceptance
/// ([`SlidePlacement::judge`]) with `cell_badness` of each star cell at the candidate.
#[allow(clippy::too_many_arguments)]
fn conclude<const D: usize, F: Family<D>>(
    mut out: SlidePlacement<D>,
    pieces: &[F],
    sol: &InEllipsoid<D>,
    buf: &EllipsoidBuffers<D>,
    check_certificate: bool,
    t_opt: f64,
    t_here: f64,
    cand: [f64; D],
    facets: &[Facet<D>],
    bound: f64,
    h: f64,
    cell_badness: impl Fn(usize) -> f64,
    cells: &[u32],
) -> SlidePlacement<D> {
    out.approximate = !sol.optimal;
    if check_certificate && sol.optimal {
        out.verified = qcp::verify(pieces, &buf.halfspaces, &buf.solution, qcp::CERTIFICATE_TOL).is_ok();
    }
    // On the kernel's margin only: a point on a cut rests on its surface bound, not near an
    // element that would be flat.
    out.on_margin = on_some_halfspace(&buf.halfspaces[..sol.kernel_len], &sol.x);
    out.t_opt = t_opt;
    if !t_opt.is_finite() {
        out.status = PlacementStatus::Rejected;
        return out;
    }
    if t_opt >= t_here - STAY_TOL * (1.0 + t_here.abs()) {
        out.status = if out.approximate { PlacementStatus::Unsolved } else { PlacementStatus::Optimal };
        return out;
    }
    if !(distance_to_facets(&cand, facets) <= bound) {
        out.status = PlacementStatus::Rejected;
        return out;
    }
    let (here, t_before) = (out.x, out.t);
    out.judge(here, cand, h, t_before, cells.iter().map(|&c| cell_badness(c as usize)))
}
