//! Optimal-placement sweeps (paper, section 3 and Theorem 1): each free vertex in turn moves to
//! the global optimum of its star's quasi-convex program.
//!
//! Gauss-Seidel: a vertex sees its neighbours' latest positions. Each sweep visits the selected
//! free vertices, the worst stars first ([`super::schedule::sweep_order`]); a move is accepted
//! only under the rules of [`crate::criteria::place_vertex`] (exact validity, the star's worst never rises, an
//! optimal vertex stays), so the mesh's worst badness never rises, sweep after sweep. The run
//! stops by the rules of [`super::stop`].
//!
//! The driver keeps every cell's badness: a vertex is placed by
//! [`crate::criteria::place_vertex_in`] given its star's current worst, and an accepted move
//! hands back the star's new per-cell values. A vertex that stayed at its last placement and
//! whose star has not moved since is not placed again (the same program: it would stay again,
//! up to the rounding of a warm-started solve). `tests/place_fast_path.rs` checks the driver
//! against a plain loop of [`crate::criteria::place_vertex`] calls.
//!
//! `only_below`: only vertices whose star's worst value, in the criterion's reporting unit, is
//! worse than the threshold are smoothed (re-selected every sweep): for `min-X` criteria (and
//! `min-angle`, the default, in degrees) that is "below the threshold"; for `max-X` criteria,
//! whose reported value grows as quality drops, it is "above"; for a mixture, whose reporting
//! unit is its badness, also "above".
//!
//! The sweeps end at a Gauss–Seidel fixed point of the worst stars: every vertex of the
//! critical elements at its own optimum, none able to improve its star alone. Which fixed
//! point is reached depends on where tied optima are resolved. When a star's optimum is a
//! segment (two angles at a neighbour that sum to a constant), the placement takes its point
//! nearest the star's centre (see [`crate::qcp::circles`]). With the point nearest the
//! current position instead, plain sweeps on the demo plate (`examples/perturbed_plate.vtk`)
//! stopped at 26.29 degrees, below a Laplacian start (26.32 after 50 sweeps): a chain of
//! triangles at that angle, each free vertex on the bisector of an angle at a neighbour, so
//! that only a joint move of the chain could widen it, while the acceptance rule (a move must
//! improve the star) and the rule that an optimal vertex stays kept every vertex where it
//! was. Towards the centre the same sweeps reach 32.69 degrees (50 sweeps; [`combined`]
//! 32.72), and the 10^4 / 10^5 benchmark grids 40.54 / 39.21 instead of 38.33 / 36.72 after 12
//! sweeps. The visiting order only picks among fixed points and did not fix the chain (a
//! worst-first head of 5 / 10 / 20 / 30% of the visits ended at 26.29 / 26.73 / 29.78 / 31.25
//! degrees on the plate with the earlier tie rule).
//!
//! [`combined`] runs smart-Laplacian sweeps first and then optimal placement on the stars that
//! are still among the worst ([`COMBINED_WORST_FRACTION`] of the free vertices, re-selected
//! every sweep) — Freitag and Ollivier-Gooch's recipe of optimising only where it matters. The
//! smart-Laplacian phase ends by the optimal sweeps' rules (converged, or the mesh's worst
//! stalled for [`super::stop::STALL_SWEEPS`] sweeps): on Mesquite's cub_wedge_like, whose worst
//! tets touch the fixed boundary, it ran 17 sweeps to convergence with its worst flat after
//! the second; it now ends after the fifth, at the same optimal result in 1.9 instead of
//! 5.0 s of sweeps.

use super::partition::worse_key;
use super::schedule::{fraction_count, WORST_FIRST_HEAD, WORST_PASSES, WORST_PASS_FRACTION};
use super::stop::StopRule;
use super::{Ctx, DomainChange, Progress, SmoothReport, StopReason, SweepStats};
use crate::criteria::curved::{
    place_curved_planar_in, place_curved_spatial_in, CurvedWorkspace, SurfaceBound,
};
use crate::criteria::planar::place::{place_vertex_hinted, SupportHint};
use crate::criteria::planar::slide::{slide_vertex_in, SlideWorkspace};
use crate::criteria::quad::place::{place_quad_vertex_in, QuadWorkspace};
use crate::criteria::quad::slide::{slide_quad_vertex_in, QuadSlideWorkspace};
use crate::criteria::quad::Cells;
use crate::criteria::spatial::slide::{slide_simplex_vertex_in, SpatialSlideWorkspace};
use crate::criteria::spatial::{place_simplex_vertex_hinted, SpatialWorkspace};
use crate::criteria::{cell_badness, PlaceOptions, PlaceWorkspace, Solver, Spec};
use crate::mesh::surface::{FacetScratch, InputSurface};
use crate::mesh::{Mesh, MAX_MESH_DIM};
use crate::options::{Boundary, SmoothOptions};
use crate::{Error, Result};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};

/// Fraction of the free vertices, worst stars first, that [`combined`] optimises in each sweep
/// after the smart-Laplacian phase.
pub const COMBINED_WORST_FRACTION: f64 = 0.2;

/// Which free vertices a sweep visits.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Selection {
    /// All (subject to `only_below`).
    All,
    /// The given fraction with the worst stars (subject to `only_below`).
    Worst(f64),
}

/// The placement machinery of one mesh kind (one per thread: buffers only, no state that
/// carries from one vertex to the next).
enum Placer {
    Planar(Box<PlaceWorkspace>),
    /// Quad and mixed triangle/quad meshes ([`crate::criteria::quad`]).
    Quad(Box<QuadWorkspace>),
    Spatial3(Box<SpatialWorkspace<3>>),
    Spatial4(Box<SpatialWorkspace<4>>),
    Spatial5(Box<SpatialWorkspace<5>>),
    Spatial6(Box<SpatialWorkspace<6>>),
}

/// What one placement found (nothing recorded yet: the visit records it in the sweep's
/// state, and the move of the coordinates waits for the end of its batch).
struct Placed {
    moved: bool,
    approximate: bool,
    on_margin: bool,
    moved_by: f64,
    /// The new position (the first `dim` entries) when moved.
    x: [f64; MAX_MESH_DIM],
    /// Where the star's per-cell badness at `x` is in the worker's arena when moved (the
    /// order of `mesh.cells_of(v)`).
    bad: (u32, u32),
}

impl Placed {
    fn new<const D: usize>(
        moved: bool,
        approximate: bool,
        on_margin: bool,
        moved_by: f64,
        x: [f64; D],
        bad: &[f64],
        arena: &mut Vec<f64>,
    ) -> Placed {
        let mut xx = [0.0; MAX_MESH_DIM];
        xx[..D].copy_from_slice(&x);
        let at = arena.len() as u32;
        if moved {
            arena.extend_from_slice(bad);
        }
        Placed { moved, approximate, on_margin, moved_by, x: xx, bad: (at, arena.len() as u32 - at) }
    }

    /// A slide's or a curved placement's outcome, its per-cell badness copied into `arena`;
    /// with the badness vector, to hand back to its workspace.
    fn of_slide<const D: usize>(
        p: crate::criteria::placement::SlidePlacement<D>,
        arena: &mut Vec<f64>,
    ) -> (Placed, Vec<f64>) {
        let placed = Placed::new(
            p.status.moved(),
            p.approximate,
            p.on_margin,
            p.moved_by,
            p.x,
            &p.cell_badness,
            arena,
        );
        (placed, p.cell_badness)
    }
}

/// A spatial placement of `v` (warm-started from, and updating, `hint`).
#[allow(clippy::too_many_arguments)]
fn place_spatial<const D: usize>(
    ws: &mut SpatialWorkspace<D>,
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    hint: &mut [u64; 2],
    arena: &mut Vec<f64>,
) -> Result<Placed> {
    let p = place_simplex_vertex_hinted::<D>(mesh, v, spec, opts, ws, t_before, hint)?;
    let moved = p.status.moved();
    Ok(Placed::new(moved, p.approximate, p.on_margin, p.moved_by, p.x, ws.moved_cell_badness(), arena))
}

impl Placer {
    fn new(mesh: &Mesh, spec: &Spec) -> Placer {
        if spec.cells() != Cells::Simplices {
            return Placer::Quad(Box::new(QuadWorkspace::default().without_certificate_checks()));
        }
        match mesh.dim() {
            3 => Placer::Spatial3(Box::new(SpatialWorkspace::default().without_certificate_checks())),
            4 => Placer::Spatial4(Box::new(SpatialWorkspace::default().without_certificate_checks())),
            5 => Placer::Spatial5(Box::new(SpatialWorkspace::default().without_certificate_checks())),
            6 => Placer::Spatial6(Box::new(SpatialWorkspace::default().without_certificate_checks())),
            _ => Placer::Planar(Box::new(PlaceWorkspace::new().without_certificate_checks())),
        }
    }

    /// Places `v` (planar triangles and simplices: warm-started from, and updating, `hint`,
    /// the words of a [`SupportHint`] or a [`crate::qcp::powquad::Hint`]); a move's per-cell
    /// badness goes to `arena`.
    #[allow(clippy::too_many_arguments)]
    fn place(
        &mut self,
        mesh: &Mesh,
        v: usize,
        spec: &Spec,
        opts: &PlaceOptions,
        t_before: f64,
        hint: &mut [u64; 2],
        arena: &mut Vec<f64>,
    ) -> Result<Placed> {
        match self {
            Placer::Planar(ws) => {
                let mut h = SupportHint::from_words(*hint);
                let p = place_vertex_hinted(mesh, v, spec, opts, ws, t_before, &mut h)?;
                *hint = h.to_words();
                let moved = p.status.moved();
                Ok(Placed::new(
                    moved,
                    p.approximate,
                    p.on_margin,
                    p.moved_by,
                    p.x,
                    ws.moved_cell_badness(),
                    arena,
                ))
            }
            Placer::Quad(ws) => {
                let p = place_quad_vertex_in(mesh, v, spec, opts, ws, t_before)?;
                let moved = p.status.moved();
                Ok(Placed::new(
                    moved,
                    p.approximate,
                    p.on_margin,
                    p.moved_by,
                    p.x,
                    ws.moved_cell_badness(),
                    arena,
                ))
            }
            Placer::Spatial3(ws) => place_spatial(ws, mesh, v, spec, opts, t_before, hint, arena),
            Placer::Spatial4(ws) => place_spatial(ws, mesh, v, spec, opts, t_before, hint, arena),
            Placer::Spatial5(ws) => place_spatial(ws, mesh, v, spec, opts, t_before, hint, arena),
            Placer::Spatial6(ws) => place_spatial(ws, mesh, v, spec, opts, t_before, hint, arena),
        }
    }
}

/// The slide of boundary vertex `v` along its segment (planar: triangles, quads, mixed),
/// within its facet or along its feature edge (tetrahedra).
fn slide_on_boundary(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    w: &mut Worker,
) -> Result<Placed> {
    let arena = &mut w.arena;
    if spec.cells() != Cells::Simplices {
        let p = slide_quad_vertex_in(mesh, v, spec, opts, t_before, false, &mut w.quad_slide)?;
        let (placed, bad) = Placed::of_slide(p, arena);
        w.quad_slide.recycle(bad);
        return Ok(placed);
    }
    if mesh.dim() == 3 {
        let p = slide_simplex_vertex_in(mesh, v, spec, opts, t_before, false, &mut w.spatial_slide)?;
        let (placed, bad) = Placed::of_slide(p, arena);
        w.spatial_slide.recycle(bad);
        return Ok(placed);
    }
    let p = slide_vertex_in(mesh, v, spec, opts, t_before, false, &mut w.slide)?;
    let (placed, bad) = Placed::of_slide(p, arena);
    w.slide.recycle(bad);
    Ok(placed)
}

/// The placement of curved boundary vertex `v` under the surface bound
/// ([`crate::criteria::curved`]), warm-started from, and updating, `hint`.
#[allow(clippy::too_many_arguments)]
fn place_on_curved(
    mesh: &Mesh,
    bound: &SurfaceBound<'_>,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    hint: &mut [u64; 2],
    w: &mut Worker,
) -> Result<Placed> {
    let (ws, arena) = (&mut w.curved, &mut w.arena);
    if mesh.dim() == 3 {
        let p = place_curved_spatial_in(mesh, bound, v, spec, opts, t_before, false, hint, ws)?;
        let (placed, bad) = Placed::of_slide(p, arena);
        ws.recycle(bad);
        return Ok(placed);
    }
    let p = place_curved_planar_in(mesh, bound, v, spec, opts, t_before, false, hint, ws)?;
    let (placed, bad) = Placed::of_slide(p, arena);
    ws.recycle(bad);
    Ok(placed)
}

/// Area (planar) or volume of the judged cells.
pub fn domain_measure(mesh: &Mesh) -> f64 {
    domain_measure_of(mesh, None)
}

/// [`domain_measure`] over the cells of `cells` (`None`: all).
pub(crate) fn domain_measure_of(mesh: &Mesh, cells: Option<&[bool]>) -> f64 {
    use crate::quality::{quad, simplex::signed_volume};
    let counted = |c: usize| !mesh.is_frozen_cell(c) && cells.is_none_or(|m| m[c]);
    fn simplex_sum<const D: usize>(mesh: &Mesh, counted: &dyn Fn(usize) -> bool) -> f64 {
        let mut s = 0.0;
        for c in 0..mesh.n_cells() {
            let n = mesh.cell(c);
            if !counted(c) || n.len() != D + 1 {
                continue;
            }
            let mut p = [[0.0; D]; 7];
            for (k, &u) in n.iter().enumerate() {
                p[k] = mesh.point::<D>(u as usize);
            }
            s += signed_volume::<D>(&p[..D + 1]);
        }
        s
    }
    match mesh.dim() {
        2 => {
            let quads: f64 = (0..mesh.n_cells())
                .filter(|&c| counted(c) && mesh.cell(c).len() == 4)
                .map(|c| {
                    let n = mesh.cell(c);
                    quad::signed_area(&[0, 1, 2, 3].map(|i| mesh.point::<2>(n[i] as usize)))
                })
                .sum();
            simplex_sum::<2>(mesh, &counted) + quads
        }
        3 => simplex_sum::<3>(mesh, &counted),
        4 => simplex_sum::<4>(mesh, &counted),
        5 => simplex_sum::<5>(mesh, &counted),
        _ => simplex_sum::<6>(mesh, &counted),
    }
}

/// Badness of every cell (frozen cells: −inf, they are never judged).
fn all_badness(mesh: &Mesh, spec: &Spec) -> Vec<f64> {
    (0..mesh.n_cells()).map(|c| one_badness(mesh, c, spec)).collect()
}

/// Badness of cell `c` (frozen: −inf).
fn one_badness(mesh: &Mesh, c: usize, spec: &Spec) -> f64 {
    if mesh.is_frozen_cell(c) {
        f64::NEG_INFINITY
    } else {
        cell_badness(mesh, c, spec)
    }
}

/// The worst badness (−inf when no cell is judged).
fn worst_of(bad: &[f64]) -> f64 {
    bad.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// The mesh's worst badness for `spec` (−inf when no cell is judged).
pub(crate) fn worst_badness(mesh: &Mesh, spec: &Spec) -> f64 {
    worst_of(&all_badness(mesh, spec))
}

/// The mesh's worst value for `spec`, in its reporting unit (NaN when no cell is judged).
pub fn mesh_worst(mesh: &Mesh, spec: &Spec) -> f64 {
    let t = worst_badness(mesh, spec);
    if t == f64::NEG_INFINITY {
        f64::NAN
    } else {
        spec.report(t)
    }
}

/// Which vertices would certainly stay again: a placement is a deterministic function of the
/// positions of the vertex and of the nodes of its star (the program, the star's current
/// worst, the seeded solve and the acceptance test read nothing else; the spec is frozen)
/// and, through its warm start, of the support its last solve found — which changes the
/// optimum only by rounding. So a vertex that stayed and whose star has not moved since would
/// stay again. Placing it again is skipped; the sweep's statistics count it as before.
///
/// The clock counts colour steps (the same on every process): no two vertices of one step
/// share a cell, so "moved since" is well defined between steps.
///
/// The entries are atomics: a vertex's placement records its own entries on the thread that
/// made it, while the other vertices of its batch, which share no cell with it, read only
/// theirs and their stars' (see [`super::Ctx::run_steps`]).
struct StayMemo {
    /// Step of each vertex's last move (0: never moved).
    moved_at: Vec<AtomicU64>,
    /// Step of each vertex's last placement when it stayed (0: none, or it moved since).
    stayed_at: Vec<AtomicU64>,
    /// Whether that placement was an approximate solve.
    approximate: Vec<AtomicBool>,
}

impl StayMemo {
    fn new(n: usize) -> StayMemo {
        StayMemo {
            moved_at: (0..n).map(|_| AtomicU64::new(0)).collect(),
            stayed_at: (0..n).map(|_| AtomicU64::new(0)).collect(),
            approximate: (0..n).map(|_| AtomicBool::new(false)).collect(),
        }
    }

    /// If v stayed at its last placement and neither it nor any node of its star nor any
    /// neighbour has moved since, the approximate flag of that placement.
    fn unchanged_stay(&self, mesh: &Mesh, v: usize) -> Option<bool> {
        let s = self.stayed_at[v].load(Relaxed);
        if s == 0 {
            return None;
        }
        let moved_since = |u: u32| self.moved_at[u as usize].load(Relaxed) >= s;
        if mesh.neighbors(v).iter().any(|&u| moved_since(u))
            || mesh.cells_of(v).iter().any(|&c| mesh.cell(c as usize).iter().any(|&u| moved_since(u)))
        {
            return None;
        }
        Some(self.approximate[v].load(Relaxed))
    }

    /// Records a placement of v in step `step`.
    fn record(&self, v: usize, step: u64, moved: bool, approximate: bool) {
        if moved {
            self.moved_at[v].store(step, Relaxed);
            self.stayed_at[v].store(0, Relaxed);
        } else {
            self.stayed_at[v].store(step, Relaxed);
            self.approximate[v].store(approximate, Relaxed);
        }
    }
}

/// Every cell's badness, kept by the sweeps as in [`StayMemo`]: a move writes the cells of
/// its star, which no other vertex of its batch reads.
struct Badness(Vec<AtomicU64>);

impl Badness {
    fn new(bad: Vec<f64>) -> Badness {
        Badness(bad.into_iter().map(|b| AtomicU64::new(b.to_bits())).collect())
    }

    #[inline]
    fn get(&self, c: usize) -> f64 {
        f64::from_bits(self.0[c].load(Relaxed))
    }

    #[inline]
    fn set(&self, c: usize, b: f64) {
        self.0[c].store(b.to_bits(), Relaxed)
    }

    /// Star worst of v.
    fn star_worst(&self, mesh: &Mesh, v: usize) -> f64 {
        mesh.cells_of(v).iter().map(|&c| self.get(c as usize)).fold(f64::NEG_INFINITY, f64::max)
    }

    /// The worst badness (−inf when no cell is judged), on the run's threads.
    fn worst(&self, ctx: &Ctx<'_>) -> f64 {
        ctx.max_over_range(self.0.len(), |c| self.get(c))
    }
}

/// Optimal-placement sweeps over the free vertices (see the module docs).
pub fn optimal(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress<'_>) -> Result<SmoothReport> {
    super::with_whole(mesh, opts, |mesh, ctx| optimal_in(mesh, opts, ctx, progress))
}

/// [`optimal`] on a piece of a mesh.
pub(crate) fn optimal_in(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress<'_>,
) -> Result<SmoothReport> {
    opts.validate()?;
    let spec = ctx.spec(&opts.criterion, mesh)?;
    if spec.total_edge_length() {
        return total_edge_length_run(mesh, &spec, opts, ctx, progress);
    }
    run(mesh, &spec, opts, ctx, progress, Selection::All, 0)
}

/// Smart-Laplacian sweeps, then optimal placement on the stars still among the worst. The
/// smart-Laplacian moves also keep the star's worst badness under the criterion, so the
/// criterion's worst never rises, as under [`optimal`].
pub fn combined(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress<'_>) -> Result<SmoothReport> {
    super::with_whole(mesh, opts, |mesh, ctx| combined_in(mesh, opts, ctx, progress))
}

/// [`combined`] on a piece of a mesh.
pub(crate) fn combined_in(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress<'_>,
) -> Result<SmoothReport> {
    opts.validate()?;
    let spec = ctx.spec(&opts.criterion, mesh)?;
    if spec.total_edge_length() {
        // A Laplacian phase would not respect this criterion's acceptance (its sum may rise),
        // and every placement is cheap: combined is the plain loop.
        return total_edge_length_run(mesh, &spec, opts, ctx, progress);
    }
    let worst_before = ctx.worst_report(mesh, &spec)?;
    let lap = super::laplace::smart_laplace_in(mesh, opts, true, Some(&spec), ctx, progress)?;
    let mut rep =
        run(mesh, &spec, opts, ctx, progress, Selection::Worst(COMBINED_WORST_FRACTION), lap.sweeps.len())?;
    if rep.stop == StopReason::NothingToDo && lap.sweeps.iter().any(|s| s.moved > 0) {
        // (the smart-Laplacian phase left no star below the threshold)
        rep.stop = StopReason::Converged;
    }
    let mut sweeps = lap.sweeps;
    sweeps.append(&mut rep.sweeps);
    rep.sweeps = sweeps;
    rep.worst_before = worst_before;
    rep.approximate += lap.approximate;
    Ok(rep)
}

/// The sweeps of `min-total-edge-length` ([`crate::criteria::weber`]): every free vertex,
/// colour by colour, moves to the minimum of its edge-length sum in its star's shrunk
/// kernel when that lowers the sum and every cell of the star stays valid (exact predicates),
/// so the mesh's total edge length never rises. The reported value ([`SweepStats::worst`],
/// [`SmoothReport::worst_before`]) is the mesh's total edge length over its value at the
/// start (1 before the run). Vertices whose optimum has an active kernel halfspace are
/// listed in `on_margin`; placements whose certificate did not verify stay and count as
/// approximate. Stops when no vertex moves by more than `tol` (relative to its mean edge
/// length) or after `sweeps` sweeps; `only_below` and surface tolerances do not apply.
fn total_edge_length_run(
    mesh: &mut Mesh,
    spec: &Spec,
    opts: &SmoothOptions,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress<'_>,
) -> Result<SmoothReport> {
    use crate::criteria::weber::{place_weber_vertex_in, total_edge_length_of, WeberWorkspace};
    if opts.only_below.is_some() {
        return Err(Error::InvalidOption(
            "only_below does not apply to min-total-edge-length (it has no per-star worst value)".into(),
        ));
    }
    if opts.surface_tolerance.is_some() {
        return Err(Error::InvalidOption(
            "a surface tolerance does not apply to min-total-edge-length (it moves interior vertices only)"
                .into(),
        ));
    }
    let (owned, gids) = (ctx.part.owned.clone(), ctx.part.global_ids.clone());
    let total = |mesh: &Mesh, ctx: &mut Ctx<'_>| ctx.sum_f64(total_edge_length_of(mesh, &owned, &gids));
    let total0 = total(mesh, ctx)?;
    let rel = |t: f64| if total0 > 0.0 { t / total0 } else { f64::NAN };
    let measure_before = ctx.domain_measure(mesh)?;
    let mut report = SmoothReport {
        sweeps: Vec::new(),
        stop: StopReason::NothingToDo,
        worst_before: rel(total0),
        judged_by: spec.name(),
        on_margin: Vec::new(),
        approximate: 0,
        local: 0,
        domain: None,
        joint: 0,
    };
    let free: Vec<u32> = (0..mesh.n_vertices())
        .filter(|&v| {
            ctx.part.owned[v] && !mesh.is_fixed(v) && !mesh.is_boundary(v) && !mesh.cells_of(v).is_empty()
        })
        .map(|v| v as u32)
        .collect();
    let steps = ctx.colour_steps(&free)?;
    let workers = ctx.workers(WeberWorkspace::default);
    let mut margin = vec![false; mesh.n_vertices()];
    let dim = mesh.dim();
    if !steps.is_empty() {
        for k in 1..=opts.sweeps {
            let mut stats = SweepStats { sweep: k, ..Default::default() };
            let mut approximate = 0u64;
            let mut state = (stats, approximate, margin);
            ctx.run_steps(
                mesh,
                &steps,
                &mut state,
                &workers,
                |mesh, _, ws, v, _| place_weber_vertex_in(mesh, v, spec, ws),
                |mesh, (stats, approximate, margin), v, _, p| {
                    let p = p?;
                    stats.visited += 1;
                    if !p.verified {
                        *approximate += 1;
                    }
                    if p.moved {
                        let h = mesh.mean_edge_length(v);
                        let here = &mesh.coords()[v * dim..v * dim + dim];
                        let moved_by =
                            p.x.iter().zip(here).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt() / h;
                        mesh.coords_mut()[v * dim..v * dim + dim].copy_from_slice(&p.x);
                        stats.moved += 1;
                        stats.max_move = stats.max_move.max(moved_by);
                        if !p.active.is_empty() {
                            margin[v] = true;
                        }
                    }
                    Ok(())
                },
                |_, _, _, _| {},
            )?;
            (stats, approximate, margin) = state;
            ctx.reduce_stats(&mut stats)?;
            report.approximate += ctx.sum(approximate)? as usize;
            stats.worst = rel(total(mesh, ctx)?);
            let max_move = stats.max_move;
            let keep_going = ctx.keep_going(progress(&stats))?;
            report.sweeps.push(stats);
            if !keep_going {
                return Err(Error::Interrupted);
            }
            if max_move <= opts.tol {
                report.stop = StopReason::Converged;
                break;
            }
            report.stop = StopReason::Sweeps;
        }
    }
    report.on_margin = (0..margin.len()).filter(|&v| margin[v]).collect();
    report.domain =
        Some(DomainChange { measure_before, measure_after: ctx.domain_measure(mesh)?, ..Default::default() });
    Ok(report)
}

/// One thread's placement buffers.
struct Worker {
    placer: Placer,
    slide: SlideWorkspace,
    spatial_slide: SpatialSlideWorkspace,
    quad_slide: QuadSlideWorkspace,
    curved: CurvedWorkspace,
    /// The per-cell badness of the last placement's move.
    arena: Vec<f64>,
    /// What this thread's visits of the sweep did.
    tally: Tally,
}

/// Counts of a thread's visits (summed over the threads after each sweep; integers and a
/// maximum, the same in any order).
#[derive(Default)]
struct Tally {
    visited: usize,
    moved: usize,
    max_move: f64,
    n_local: u64,
    n_approx: u64,
}

/// What the sweeps of [`run`] keep per vertex and per cell (atomics written by the placing
/// thread; see [`StayMemo`]).
struct SweepState {
    bad: Badness,
    memo: StayMemo,
    /// Warm-start hints of planar and simplex placements, one per vertex (empty otherwise),
    /// as [`SupportHint::to_words`] or [`crate::qcp::powquad::Hint::to_words`].
    hints: Vec<[AtomicU64; 2]>,
    /// Vertices whose optimum sat on the kernel margin.
    margin: Vec<AtomicBool>,
    /// The memo's clock of the current [`super::Ctx::run_steps`]'s first step.
    clock0: u64,
}

impl SweepState {
    fn hint(&self, v: usize) -> [u64; 2] {
        self.hints.get(v).map_or([0; 2], |h| [h[0].load(Relaxed), h[1].load(Relaxed)])
    }

    fn set_hint(&self, v: usize, w: [u64; 2]) {
        if let Some(h) = self.hints.get(v) {
            h[0].store(w[0], Relaxed);
            h[1].store(w[1], Relaxed);
        }
    }
}

/// A visit's move, applied after its batch: the new position (the first `dim` entries).
type Moved = Option<[f64; MAX_MESH_DIM]>;

/// One cell in this many is sampled for the threshold of [`worst_stars_into`].
const WORST_SAMPLE_STRIDE: usize = 8;

/// The visited stars (`visited[v]` 1; v's entry is 2 on return when listed) that have a
/// cell at least as bad as a threshold L, with their star worst, in increasing vertex id,
/// in `out`; `true` when at least `k` of them have a star worst at least L (in the order of
/// [`worse_key`]). Then the `k` worst visited stars (ties by id) are the `k` worst of the
/// list: the k-th worst star worst T is at least L, and a star whose worst is at least T
/// has a cell at least L. On `false` (too few), the visited marks are 1 again.
///
/// L: of every [`WORST_SAMPLE_STRIDE`]-th cell, the 2k / stride-th worst (about 2k cells of
/// the mesh are as bad), so the list is a few k stars where ranking every visited star would
/// compute all their worsts. The scans of the cells and of the marks run on the run's
/// threads (`ctx`; the same list on any number); `flagged` holds the cells found.
#[allow(clippy::too_many_arguments)]
fn worst_stars_into(
    ctx: &Ctx<'_>,
    mesh: &Mesh,
    bad: &Badness,
    visited: &mut [u8],
    k: usize,
    sample: &mut Vec<u64>,
    flagged: &mut Vec<u32>,
    out: &mut Vec<(usize, f64)>,
) -> bool {
    let nc = bad.0.len();
    ctx.filter_map_range_into(
        nc.div_ceil(WORST_SAMPLE_STRIDE),
        |i| Some(worse_key(bad.get(i * WORST_SAMPLE_STRIDE))),
        sample,
    );
    let want = (2 * k).div_ceil(WORST_SAMPLE_STRIDE).max(1);
    if k == 0 || sample.len() <= want {
        return false;
    }
    let lk = ctx.kth_smallest_in_place(sample, want);
    ctx.filter_map_range_into(nc, |c| (worse_key(bad.get(c)) <= lk).then_some(c as u32), flagged);
    for &c in flagged.iter() {
        for &u in mesh.cell(c as usize) {
            if visited[u as usize] == 1 {
                visited[u as usize] = 2;
            }
        }
    }
    let marks: &[u8] = visited;
    ctx.filter_map_range_into(marks.len(), |v| (marks[v] == 2).then(|| (v, bad.star_worst(mesh, v))), out);
    let n_in = out.iter().filter(|&&(_, t)| worse_key(t) <= lk).count();
    if n_in < k {
        out.iter().for_each(|&(v, _)| visited[v] = 1);
        return false;
    }
    true
}

/// How many accepted joint steps may follow each other before the sweeps resume.
const JOINT_BATCH: usize = 4;

/// The sweeps after a batch of joint steps: at most this many (and at most the run's
/// `sweeps`): they settle the stars around the moved cluster, which takes a few sweeps,
/// without running the whole budget again on a large mesh.
const JOINT_PASS: usize = 5;

fn run(
    mesh: &mut Mesh,
    spec: &Spec,
    opts: &SmoothOptions,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress<'_>,
    select: Selection,
    first_sweep: usize,
) -> Result<SmoothReport> {
    let bad = all_badness(mesh, spec);
    let t0 = ctx.max(worst_of(&bad))?;
    let worst_before = if t0 == f64::NEG_INFINITY { f64::NAN } else { spec.report(t0) };
    let mut report = SmoothReport {
        sweeps: Vec::new(),
        stop: StopReason::NothingToDo,
        worst_before,
        judged_by: spec.name(),
        on_margin: Vec::new(),
        approximate: 0,
        local: 0,
        domain: None,
        joint: 0,
    };
    let measure_before = ctx.domain_measure(mesh)?;
    // With a surface tolerance, the boundary vertices of smooth curved parts take part too,
    // bounded by their quadric error about the input surface frozen here
    // ([`crate::criteria::curved`]).
    if opts.surface_tolerance.is_some() && (spec.cells() != Cells::Simplices || mesh.dim() > 3) {
        return Err(Error::Unsupported(
            "a surface tolerance applies to triangle and tetrahedral meshes; quad and mixed meshes keep curved boundaries fixed (their straight sides slide), simplex meshes of dimension 4 and more their whole boundary".into(),
        ));
    }
    let mut surface = opts.surface_tolerance.map(|eps| (eps, InputSurface::new(mesh)));
    let owned = ctx.part.owned.clone();
    let curved: Vec<bool> = match &surface {
        Some((_, s)) if opts.boundary == Boundary::Slide => {
            let mut scratch = FacetScratch::default();
            (0..mesh.n_vertices())
                .map(|v| owned[v] && mesh.is_boundary(v) && s.curved_in(mesh, v, &mut scratch))
                .collect()
        }
        _ => vec![false; mesh.n_vertices()],
    };
    if let Some((_, s)) = &mut surface {
        s.cache_facets(mesh, &curved);
    }
    let surface = surface;
    let n_curved = ctx.sum(curved.iter().filter(|&&c| c).count() as u64)? as usize;
    let finish = |mesh: &Mesh, ctx: &mut Ctx<'_>, report: &mut SmoothReport| -> Result<()> {
        let mut d = DomainChange {
            measure_before,
            measure_after: ctx.domain_measure(mesh)?,
            curved_vertices: n_curved,
            ..Default::default()
        };
        if let Some((_, s)) = &surface {
            let FacetScratch { keys, f2, f3 } = &mut FacetScratch::default();
            for v in (0..mesh.n_vertices()).filter(|&v| curved[v]) {
                let dist = match mesh.dim() {
                    3 => s.distance_in::<3>(mesh, v, &mesh.point::<3>(v), keys, f3),
                    _ => s.distance_in::<2>(mesh, v, &mesh.point::<2>(v), keys, f2),
                };
                d.max_surface_distance = d.max_surface_distance.max(dist);
                d.max_surface_distance_rel = d.max_surface_distance_rel.max(dist / spec.vertex_scale(v));
            }
        }
        d.max_surface_distance = ctx.max(d.max_surface_distance)?;
        d.max_surface_distance_rel = ctx.max(d.max_surface_distance_rel)?;
        report.domain = Some(d);
        Ok(())
    };
    // Every placement of a spec with a non-quasi-convex criterion that the lifting does not
    // solve is made by a local method (the planar descent, the spatial multi-start descent of
    // [`crate::criteria::spatial::local`]); boundary slides included. Lifted specs
    // (`max-angle`, `max-circumradius`) are global optima; where the lifting cannot decide,
    // the placement counts as approximate instead.
    let local = !spec.global();
    // With `Boundary::Slide`, boundary vertices on flat features take part too: they slide
    // along their segment (planar meshes, [`crate::criteria::planar::slide`]) or within their
    // facet or along their feature edge (tetrahedra, [`crate::criteria::spatial::slide`]);
    // on quad and mixed meshes along their segment ([`crate::criteria::quad::slide`]).
    let slide = opts.boundary == Boundary::Slide;
    let free: Vec<usize> = (0..mesh.n_vertices())
        .filter(|&v| {
            owned[v]
                && (!mesh.is_fixed(v) || (slide && mesh.can_slide(v)) || curved[v])
                && !mesh.cells_of(v).is_empty()
        })
        .collect();
    let n_free = ctx.sum(free.len() as u64)?;
    if n_free == 0 {
        finish(mesh, ctx, &mut report)?;
        return Ok(report);
    }
    let mut rule = StopRule::new(opts.sweeps, opts.tol, t0);
    let place_opts = PlaceOptions { solver: Solver::LpType, seed: opts.seed };
    let no_hint = SupportHint::default().to_words();
    debug_assert_eq!(no_hint, [0; 2], "an empty hint is all zero for every placer");
    let mut st = SweepState {
        bad: Badness::new(bad),
        memo: StayMemo::new(mesh.n_vertices()),
        // The warm-start hints of planar and simplex placements, one per vertex.
        hints: if !matches!(Placer::new(mesh, spec), Placer::Quad(_)) {
            (0..mesh.n_vertices()).map(|_| no_hint.map(AtomicU64::new)).collect()
        } else {
            Vec::new()
        },
        margin: (0..mesh.n_vertices()).map(|_| AtomicBool::new(false)).collect(),
        // (0 means "never" in the memo.)
        clock0: 1,
    };
    let workers = ctx.workers(|| Worker {
        placer: Placer::new(mesh, spec),
        slide: SlideWorkspace::default(),
        quad_slide: QuadSlideWorkspace::default(),
        spatial_slide: SpatialSlideWorkspace::default(),
        curved: CurvedWorkspace::default(),
        arena: Vec::new(),
        tally: Tally::default(),
    });
    let mut scored: Vec<(usize, f64)> = Vec::with_capacity(free.len());
    let mut again_scored: Vec<(usize, f64)> = Vec::with_capacity(free.len());
    // The vertices of the current sweep's steps (cleared as they are read).
    let mut in_sweep = vec![0u8; mesh.n_vertices()];
    // The sampled keys of [`worst_stars_into`].
    let mut sample: Vec<u64> = Vec::new();
    // The cells found by [`worst_stars_into`].
    let mut flagged: Vec<u32> = Vec::new();
    // The threshold in badness units, converted once and padded by far more than the
    // rounding of the conversion: stars whose worst badness is below it are certainly not
    // worse than the threshold (no inverse trigonometry for them).
    let below = opts.only_below.map(|thr| {
        let tb = spec.badness_threshold(thr);
        tb - 1e-9 * (1.0 + tb.abs())
    });
    let bound = surface.as_ref().map(|(eps, s)| SurfaceBound { surface: s, eps: *eps });
    let mut joint_left = opts.joint;
    let mut budget = opts.sweeps;
    loop {
        for k in 1..=budget {
            let bad = &st.bad;
            ctx.filter_map_into(
                &free,
                |&v| {
                    let t = bad.star_worst(mesh, v);
                    if let (Some(thr), Some(lo)) = (opts.only_below, below) {
                        // Cheap reject well below the threshold, the exact test in reported units
                        // near and past it.
                        if !(t >= lo) || !spec.worse_than(spec.report(t), thr) {
                            return None;
                        }
                    }
                    Some((v, t))
                },
                &mut scored,
            );
            let n_scored = ctx.sum(scored.len() as u64)?;
            if n_scored == 0 {
                report.stop = if k == 1 { StopReason::NothingToDo } else { StopReason::Converged };
                break;
            }
            let n_visit = match select {
                Selection::All => n_scored,
                Selection::Worst(f) => {
                    // The fraction is of all free vertices, not only of those below the threshold.
                    let keep = ((n_free as f64 * f).ceil() as u64).max(1);
                    fraction_count(n_scored as usize, keep as f64 / n_scored as f64) as u64
                }
            };
            let steps =
                ctx.sweep_steps(&scored, n_visit, fraction_count(n_visit as usize, WORST_FIRST_HEAD) as u64)?;
            // A visit places the vertex and records all but its move (see [`StayMemo`]); the
            // move is applied after its batch.
            let compute =
                |mesh: &Mesh, st: &SweepState, w: &mut Worker, v: usize, step: usize| -> Result<Moved> {
                    w.tally.visited += 1;
                    w.tally.n_local += local as u64;
                    if let Some(approximate) = st.memo.unchanged_stay(mesh, v) {
                        w.tally.n_approx += approximate as u64;
                        return Ok(None);
                    }
                    // The star's current worst from the maintained per-cell badness (earlier steps
                    // have updated the cells of the vertices they moved).
                    let t_before = st.bad.star_worst(mesh, v);
                    let mut hint = st.hint(v);
                    w.arena.clear();
                    let p = if curved[v] {
                        let b = bound.as_ref().expect("curved vertices need a surface");
                        place_on_curved(mesh, b, v, spec, &place_opts, t_before, &mut hint, w)?
                    } else if mesh.is_fixed(v) {
                        slide_on_boundary(mesh, v, spec, &place_opts, t_before, w)?
                    } else {
                        w.placer.place(mesh, v, spec, &place_opts, t_before, &mut hint, &mut w.arena)?
                    };
                    st.set_hint(v, hint);
                    st.memo.record(v, st.clock0 + step as u64, p.moved, p.approximate);
                    w.tally.n_approx += p.approximate as u64;
                    if !p.moved {
                        return Ok(None);
                    }
                    let (at, n) = (p.bad.0 as usize, p.bad.1 as usize);
                    for (&c, &b) in mesh.cells_of(v).iter().zip(&w.arena[at..at + n]) {
                        st.bad.set(c as usize, b);
                    }
                    w.tally.moved += 1;
                    w.tally.max_move = w.tally.max_move.max(p.moved_by);
                    if p.on_margin {
                        st.margin[v].store(true, Relaxed);
                    }
                    Ok(Some(p.x))
                };
            let apply = |mesh: &mut Mesh, _: &mut SweepState, v: usize, _: usize, moved: Result<Moved>| {
                if let Some(x) = moved? {
                    let dim = mesh.dim();
                    mesh.coords_mut()[v * dim..v * dim + dim].copy_from_slice(&x[..dim]);
                }
                Ok(())
            };
            // Copies of vertices moved elsewhere: their cells' badness, their move clock.
            let after_exchange = |mesh: &Mesh, st: &mut SweepState, step: usize, changed: &[u32]| {
                for &u in changed {
                    st.memo.moved_at[u as usize].store(st.clock0 + step as u64, Relaxed);
                    for &c in mesh.cells_of(u as usize) {
                        st.bad.set(c as usize, one_badness(mesh, c as usize, spec));
                    }
                }
            };
            let mut after_exchange = after_exchange;
            ctx.run_steps(mesh, &steps, &mut st, &workers, compute, apply, &mut after_exchange)?;
            st.clock0 += steps.len() as u64;
            // Then the worst stars again, in [`WORST_PASSES`] short passes, each ranked anew
            // (see [`super::schedule`]): a colour step moves the worst vertices of one colour
            // together, before their neighbours of later colours have moved, and these passes
            // let them answer those moves. One process ranks only the visited stars that have
            // a cell among the worst ([`worst_stars_into`]: the same first `n_again`), others
            // every visited star.
            let n_again = fraction_count(n_visit as usize, WORST_PASS_FRACTION) as u64;
            let all = n_visit == n_scored;
            let single = ctx.coll.is_single();
            // (The visited marks: 1 through the passes, 2 for a pass's listed stars.)
            for (_, vs) in steps.iter().filter(|_| single || !all) {
                vs.iter().for_each(|&v| in_sweep[v as usize] = 1);
            }
            for _ in 0..WORST_PASSES {
                let bad = &st.bad;
                let listed = single
                    && worst_stars_into(
                        ctx,
                        mesh,
                        bad,
                        &mut in_sweep,
                        n_again as usize,
                        &mut sample,
                        &mut flagged,
                        &mut again_scored,
                    );
                if listed {
                    again_scored.iter().for_each(|&(v, _)| in_sweep[v] = 1);
                } else {
                    ctx.filter_map_into(
                        &scored,
                        |&(v, _)| (all || in_sweep[v] != 0).then(|| (v, bad.star_worst(mesh, v))),
                        &mut again_scored,
                    );
                }
                let again = ctx.sweep_steps(&again_scored, n_again, n_again)?;
                ctx.run_steps(mesh, &again, &mut st, &workers, compute, apply, &mut after_exchange)?;
                st.clock0 += again.len() as u64;
            }
            for (_, vs) in steps.iter().filter(|_| single || !all) {
                vs.iter().for_each(|&v| in_sweep[v as usize] = 0);
            }
            let mut stats = SweepStats { sweep: first_sweep + report.sweeps.len() + 1, ..Default::default() };
            let (mut n_local, mut n_approx) = (0, 0);
            for w in &workers {
                let tally = std::mem::take(&mut super::lock(w).tally);
                stats.visited += tally.visited;
                stats.moved += tally.moved;
                stats.max_move = stats.max_move.max(tally.max_move);
                n_local += tally.n_local;
                n_approx += tally.n_approx;
            }
            ctx.reduce_stats(&mut stats)?;
            report.local += ctx.sum(n_local)? as usize;
            report.approximate += ctx.sum(n_approx)? as usize;
            let t = st.bad.worst(ctx);
            let t = ctx.max(t)?;
            stats.worst = spec.report(t);
            let max_move = stats.max_move;
            let keep_going = ctx.keep_going(progress(&stats))?;
            report.sweeps.push(stats);
            if !keep_going {
                return Err(Error::Interrupted);
            }
            if let Some(reason) = rule.after_sweep(max_move, t) {
                report.stop = reason;
                break;
            }
        }
        // Joint steps ([`super::joint`]): the free interior vertices around the worst cells
        // move together, then the sweeps resume.
        if joint_left == 0 || report.stop == StopReason::NothingToDo {
            break;
        }
        // As many joint steps in a row as they are accepted, at most JOINT_BATCH.
        // (The owners' verdict on every local vertex.)
        let movable = |v: usize| owned[v] && !mesh.is_fixed(v) && !curved[v] && !mesh.cells_of(v).is_empty();
        let mut movable: Vec<f64> = (0..mesh.n_vertices()).map(|v| movable(v) as u8 as f64).collect();
        ctx.exchange_values(&mut movable)?;
        let mut accepted = 0;
        while joint_left > 0 && accepted < JOINT_BATCH {
            joint_left -= 1;
            let bad = &st.bad;
            let j = super::joint::joint_step_in(
                mesh,
                spec,
                &|c| bad.get(c),
                &|v| movable[v] > 0.0,
                ctx.part,
                &mut *ctx.coll,
            )?;
            let Some(j) = j else {
                joint_left = 0;
                break;
            };
            for &(c, b) in &j.cells {
                st.bad.set(c, b);
            }
            for &u in &j.moved {
                st.memo.moved_at[u].store(st.clock0, Relaxed);
                st.set_hint(u, [0; 2]);
            }
            st.clock0 += 1;
            accepted += 1;
        }
        if accepted == 0 {
            break;
        }
        report.joint += accepted;
        budget = opts.sweeps.min(JOINT_PASS);
        let t = st.bad.worst(ctx);
        rule = StopRule::new(budget, opts.tol, ctx.max(t)?);
    }
    report.on_margin = (0..st.margin.len()).filter(|&v| st.margin[v].load(Relaxed)).collect();
    finish(mesh, ctx, &mut report)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::perturbed_square;
    use crate::smooth::partition::{Partition, SingleProcess};

    /// The short list of a pass over the worst holds the `k` worst visited stars (ties by id) of
    /// a full ranking, for random badness with many ties and random visited sets; when it
    /// declines, the marks are as before.
    #[test]
    fn the_worst_stars_list_holds_the_k_worst_visited_stars() {
        let mesh = perturbed_square(2500, 0.2, 9);
        let (nv, nc) = (mesh.n_vertices(), mesh.n_cells());
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let part = Partition::whole(&mesh);
        let (mut listed, mut declined) = (0, 0);
        for round in 0..60 {
            // (on one thread and on two: the same list)
            let threads = 1 + round % 2;
            // Few distinct values in some rounds (ties), all distinct in others.
            let levels = [3, 17, 1 << 30][round % 3];
            let bad = Badness::new((0..nc).map(|_| (rnd() % levels) as f64 * 0.125 - 1.0).collect());
            let share = 1 + rnd() % 4;
            let mut visited: Vec<u8> = (0..nv).map(|_| (rnd() % share == 0) as u8).collect();
            let n_vis = visited.iter().filter(|&&m| m == 1).count();
            let k = 1 + (rnd() as usize) % (n_vis / 10).max(1);
            let before = visited.clone();
            let (mut sample, mut flagged, mut out) = (Vec::new(), Vec::new(), Vec::new());
            let rank = |l: &[(usize, f64)]| {
                let mut r: Vec<(u64, usize)> = l.iter().map(|&(v, t)| (worse_key(t), v)).collect();
                r.sort_unstable();
                r.truncate(k);
                r
            };
            let full: Vec<(usize, f64)> =
                (0..nv).filter(|&v| before[v] == 1).map(|v| (v, bad.star_worst(&mesh, v))).collect();
            let mut single = SingleProcess;
            let ctx = Ctx::new(&part, &mut single, threads).unwrap();
            if worst_stars_into(&ctx, &mesh, &bad, &mut visited, k, &mut sample, &mut flagged, &mut out) {
                listed += 1;
                assert!(out.windows(2).all(|w| w[0].0 < w[1].0), "not in id order");
                assert!(out.iter().all(|&(v, t)| before[v] == 1 && t == bad.star_worst(&mesh, v)));
                assert!(out.len() < full.len() || k * 2 >= full.len(), "{} of {}", out.len(), full.len());
                assert_eq!(rank(&out), rank(&full), "round {round}");
                for v in 0..nv {
                    assert_eq!(visited[v] == 2, out.binary_search_by_key(&v, |e| e.0).is_ok());
                }
            } else {
                declined += 1;
                assert_eq!(visited, before);
            }
        }
        assert!(listed > 40 && declined < 20, "listed {listed}, declined {declined}");
    }
}
