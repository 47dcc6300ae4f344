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
//! every sweep) — Freitag and Ollivier-Gooch's recipe of optimising only where it matters.

use super::schedule::{fraction_count, sweep_order};
use super::stop::StopRule;
use super::{DomainChange, Progress, SmoothReport, StopReason, SweepStats};
use crate::criteria::curved::{place_curved_planar, place_curved_spatial, SurfaceBound};
use crate::criteria::planar::slide::{slide_vertex_in, SlideWorkspace};
use crate::criteria::quad::place::{place_quad_vertex_in, QuadWorkspace};
use crate::criteria::quad::Cells;
use crate::criteria::spatial::slide::slide_simplex_vertex;
use crate::criteria::spatial::{place_simplex_vertex_in, SpatialWorkspace};
use crate::criteria::{cell_badness, place_vertex_in, PlaceOptions, PlaceWorkspace, Solver, Spec};
use crate::mesh::surface::InputSurface;
use crate::mesh::Mesh;
use crate::options::{Boundary, SmoothOptions};
use crate::{Error, Result};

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

/// The placement machinery of one mesh kind: planar triangles or simplices in 3D.
enum Placer {
    Planar(Box<PlaceWorkspace>),
    /// Quad and mixed triangle/quad meshes ([`crate::criteria::quad`]).
    Quad(Box<QuadWorkspace>),
    Spatial3(Box<SpatialWorkspace<3>>),
    Spatial4(Box<SpatialWorkspace<4>>),
    Spatial5(Box<SpatialWorkspace<5>>),
    Spatial6(Box<SpatialWorkspace<6>>),
}

/// A spatial placement of `v`, its move applied.
fn place_spatial<const D: usize>(
    ws: &mut SpatialWorkspace<D>,
    mesh: &mut Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
) -> Result<Placed> {
    let p = place_simplex_vertex_in::<D>(mesh, v, spec, opts, ws, t_before)?;
    let moved = p.status.moved();
    if moved {
        mesh.set_point(v, p.x);
    }
    Ok(Placed { moved, approximate: p.approximate, on_margin: p.on_margin, moved_by: p.moved_by })
}

/// What a placement did (the move, if any, is already applied to the mesh).
struct Placed {
    moved: bool,
    approximate: bool,
    on_margin: bool,
    moved_by: f64,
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
            _ => Placer::Planar(Box::new(
                PlaceWorkspace::with_hints(mesh.n_vertices()).without_certificate_checks(),
            )),
        }
    }

    /// Places `v` and applies an accepted move.
    fn place(
        &mut self,
        mesh: &mut Mesh,
        v: usize,
        spec: &Spec,
        opts: &PlaceOptions,
        t_before: f64,
    ) -> Result<Placed> {
        match self {
            Placer::Planar(ws) => {
                let p = place_vertex_in(mesh, v, spec, opts, ws, t_before)?;
                let moved = p.status.moved();
                if moved {
                    mesh.set_point(v, p.x);
                }
                Ok(Placed { moved, approximate: p.approximate, on_margin: p.on_margin, moved_by: p.moved_by })
            }
            Placer::Quad(ws) => {
                let p = place_quad_vertex_in(mesh, v, spec, opts, ws, t_before)?;
                let moved = p.status.moved();
                if moved {
                    mesh.set_point(v, p.x);
                }
                Ok(Placed { moved, approximate: p.approximate, on_margin: p.on_margin, moved_by: p.moved_by })
            }
            Placer::Spatial3(ws) => place_spatial(ws, mesh, v, spec, opts, t_before),
            Placer::Spatial4(ws) => place_spatial(ws, mesh, v, spec, opts, t_before),
            Placer::Spatial5(ws) => place_spatial(ws, mesh, v, spec, opts, t_before),
            Placer::Spatial6(ws) => place_spatial(ws, mesh, v, spec, opts, t_before),
        }
    }

    /// The star's per-cell badness after the last accepted move.
    fn moved_cell_badness(&self) -> &[f64] {
        match self {
            Placer::Planar(ws) => ws.moved_cell_badness(),
            Placer::Quad(ws) => ws.moved_cell_badness(),
            Placer::Spatial3(ws) => ws.moved_cell_badness(),
            Placer::Spatial4(ws) => ws.moved_cell_badness(),
            Placer::Spatial5(ws) => ws.moved_cell_badness(),
            Placer::Spatial6(ws) => ws.moved_cell_badness(),
        }
    }
}

/// The slide of boundary vertex `v` along its segment, its move applied; the star's new
/// per-cell badness in `cell_badness`.
fn slide_on_boundary(
    mesh: &mut Mesh,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    cell_badness: &mut Vec<f64>,
    ws: &mut SlideWorkspace,
) -> Result<Placed> {
    if mesh.dim() == 3 {
        let p = slide_simplex_vertex(mesh, v, spec, opts, t_before, false)?;
        let moved = p.status.moved();
        if moved {
            mesh.set_point(v, p.x);
        }
        *cell_badness = p.cell_badness;
        return Ok(Placed {
            moved,
            approximate: p.approximate,
            on_margin: p.on_margin,
            moved_by: p.moved_by,
        });
    }
    let p = slide_vertex_in(mesh, v, spec, opts, t_before, false, ws)?;
    let moved = p.status.moved();
    if moved {
        mesh.set_point(v, p.x);
    }
    *cell_badness = p.cell_badness;
    Ok(Placed { moved, approximate: p.approximate, on_margin: p.on_margin, moved_by: p.moved_by })
}

/// The placement of curved boundary vertex `v` under the surface bound
/// ([`crate::criteria::curved`]), its move applied; the star's new per-cell badness in
/// `cell_badness`.
fn place_on_curved(
    mesh: &mut Mesh,
    bound: &SurfaceBound<'_>,
    v: usize,
    spec: &Spec,
    opts: &PlaceOptions,
    t_before: f64,
    cell_badness: &mut Vec<f64>,
) -> Result<Placed> {
    let (moved, approximate, on_margin, moved_by) = if mesh.dim() == 3 {
        let p = place_curved_spatial(mesh, bound, v, spec, opts, t_before, false)?;
        if p.status.moved() {
            mesh.set_point(v, p.x);
        }
        *cell_badness = p.cell_badness;
        (p.status.moved(), p.approximate, p.on_margin, p.moved_by)
    } else {
        let p = place_curved_planar(mesh, bound, v, spec, opts, t_before, false)?;
        if p.status.moved() {
            mesh.set_point(v, p.x);
        }
        *cell_badness = p.cell_badness;
        (p.status.moved(), p.approximate, p.on_margin, p.moved_by)
    };
    Ok(Placed { moved, approximate, on_margin, moved_by })
}

/// Area (planar) or volume of the judged cells.
pub fn domain_measure(mesh: &Mesh) -> f64 {
    use crate::quality::{quad, simplex::signed_volume};
    fn simplex_sum<const D: usize>(mesh: &Mesh) -> f64 {
        let mut s = 0.0;
        for c in 0..mesh.n_cells() {
            let n = mesh.cell(c);
            if mesh.is_frozen_cell(c) || n.len() != D + 1 {
                continue;
            }
            let p: Vec<[f64; D]> = n.iter().map(|&u| mesh.point::<D>(u as usize)).collect();
            s += signed_volume::<D>(&p);
        }
        s
    }
    match mesh.dim() {
        2 => {
            let quads: f64 = (0..mesh.n_cells())
                .filter(|&c| !mesh.is_frozen_cell(c) && mesh.cell(c).len() == 4)
                .map(|c| {
                    let n = mesh.cell(c);
                    quad::signed_area(&[0, 1, 2, 3].map(|i| mesh.point::<2>(n[i] as usize)))
                })
                .sum();
            simplex_sum::<2>(mesh) + quads
        }
        3 => simplex_sum::<3>(mesh),
        4 => simplex_sum::<4>(mesh),
        5 => simplex_sum::<5>(mesh),
        _ => simplex_sum::<6>(mesh),
    }
}

/// Badness of every cell (frozen cells: −inf, they are never judged).
fn all_badness(mesh: &Mesh, spec: &Spec) -> Vec<f64> {
    (0..mesh.n_cells())
        .map(|c| if mesh.is_frozen_cell(c) { f64::NEG_INFINITY } else { cell_badness(mesh, c, spec) })
        .collect()
}

/// The worst badness (−inf when no cell is judged).
fn worst_of(bad: &[f64]) -> f64 {
    bad.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// The mesh's worst value for `spec`, in its reporting unit (NaN when no cell is judged).
pub fn mesh_worst(mesh: &Mesh, spec: &Spec) -> f64 {
    let t = worst_of(&all_badness(mesh, spec));
    if t == f64::NEG_INFINITY {
        f64::NAN
    } else {
        spec.report(t)
    }
}

/// Star worst of v from the per-cell badness.
fn star_worst(mesh: &Mesh, v: usize, bad: &[f64]) -> f64 {
    mesh.cells_of(v).iter().map(|&c| bad[c as usize]).fold(f64::NEG_INFINITY, f64::max)
}

/// Which vertices would certainly stay again: a placement is a deterministic function of the
/// positions of the vertex and of the nodes of its star (the program, the star's current
/// worst, the seeded solve and the acceptance test read nothing else; the spec is frozen)
/// and, through its warm start, of the support its last solve found — which changes the
/// optimum only by rounding. So a vertex that stayed and whose star has not moved since would
/// stay again. Placing it again is skipped; the sweep's statistics count it as before.
struct StayMemo {
    /// Placements so far (the clock).
    clock: u64,
    /// Clock of each vertex's last move (0: never moved).
    moved_at: Vec<u64>,
    /// Clock of each vertex's last placement when it stayed (0: none, or it moved since).
    stayed_at: Vec<u64>,
    /// Whether that placement was an approximate solve.
    approximate: Vec<bool>,
}

impl StayMemo {
    fn new(n: usize) -> StayMemo {
        StayMemo { clock: 0, moved_at: vec![0; n], stayed_at: vec![0; n], approximate: vec![false; n] }
    }

    /// If v stayed at its last placement and neither it nor any node of its star nor any
    /// neighbour has moved since, the approximate flag of that placement.
    fn unchanged_stay(&self, mesh: &Mesh, v: usize) -> Option<bool> {
        let s = self.stayed_at[v];
        if s == 0 {
            return None;
        }
        let moved_since = |u: u32| self.moved_at[u as usize] >= s;
        if mesh.neighbors(v).iter().any(|&u| moved_since(u))
            || mesh.cells_of(v).iter().any(|&c| mesh.cell(c as usize).iter().any(|&u| moved_since(u)))
        {
            return None;
        }
        Some(self.approximate[v])
    }

    /// Records a placement of v.
    fn record(&mut self, v: usize, moved: bool, approximate: bool) {
        self.clock += 1;
        if moved {
            self.moved_at[v] = self.clock;
            self.stayed_at[v] = 0;
        } else {
            self.stayed_at[v] = self.clock;
            self.approximate[v] = approximate;
        }
    }
}

/// Optimal-placement sweeps over the free vertices (see the module docs).
pub fn optimal(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress<'_>) -> Result<SmoothReport> {
    opts.validate()?;
    let spec = Spec::parse(&opts.criterion, mesh)?;
    if spec.total_edge_length() {
        return total_edge_length_run(mesh, &spec, opts, progress);
    }
    run(mesh, &spec, opts, progress, Selection::All, 0)
}

/// Smart-Laplacian sweeps, then optimal placement on the stars still among the worst.
pub fn combined(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress<'_>) -> Result<SmoothReport> {
    opts.validate()?;
    let spec = Spec::parse(&opts.criterion, mesh)?;
    if spec.total_edge_length() {
        // A Laplacian phase would not respect this criterion's acceptance (its sum may rise),
        // and every placement is cheap: combined is the plain loop.
        return total_edge_length_run(mesh, &spec, opts, progress);
    }
    let worst_before = mesh_worst(mesh, &spec);
    let lap = super::laplace::smart_laplace(mesh, opts, progress)?;
    let mut rep =
        run(mesh, &spec, opts, progress, Selection::Worst(COMBINED_WORST_FRACTION), lap.sweeps.len())?;
    let mut sweeps = lap.sweeps;
    sweeps.append(&mut rep.sweeps);
    rep.sweeps = sweeps;
    rep.worst_before = worst_before;
    rep.approximate += lap.approximate;
    Ok(rep)
}

/// The sweeps of `min-total-edge-length` ([`crate::criteria::weber`]): every free vertex in
/// index order (Gauss–Seidel) moves to the minimum of its edge-length sum in its star's shrunk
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
    progress: &mut Progress<'_>,
) -> Result<SmoothReport> {
    use crate::criteria::weber::{place_weber_vertex, total_edge_length};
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
    let total0 = total_edge_length(mesh);
    let rel = |mesh: &Mesh| if total0 > 0.0 { total_edge_length(mesh) / total0 } else { f64::NAN };
    let measure_before = domain_measure(mesh);
    let mut report = SmoothReport {
        sweeps: Vec::new(),
        stop: StopReason::NothingToDo,
        worst_before: rel(mesh),
        judged_by: spec.name(),
        on_margin: Vec::new(),
        approximate: 0,
        local: 0,
        domain: None,
    };
    let free: Vec<usize> = (0..mesh.n_vertices())
        .filter(|&v| !mesh.is_fixed(v) && !mesh.is_boundary(v) && !mesh.cells_of(v).is_empty())
        .collect();
    let mut margin = vec![false; mesh.n_vertices()];
    if !free.is_empty() {
        for k in 1..=opts.sweeps {
            let mut stats = SweepStats { sweep: k, ..Default::default() };
            for &v in &free {
                stats.visited += 1;
                let p = place_weber_vertex(mesh, v, spec)?;
                if !p.verified {
                    report.approximate += 1;
                }
                if p.moved {
                    let h = mesh.mean_edge_length(v);
                    let dim = mesh.dim();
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
            }
            stats.worst = rel(mesh);
            let max_move = stats.max_move;
            let keep_going = progress(&stats);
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
        Some(DomainChange { measure_before, measure_after: domain_measure(mesh), ..Default::default() });
    Ok(report)
}

fn run(
    mesh: &mut Mesh,
    spec: &Spec,
    opts: &SmoothOptions,
    progress: &mut Progress<'_>,
    select: Selection,
    first_sweep: usize,
) -> Result<SmoothReport> {
    let mut bad = all_badness(mesh, spec);
    let t0 = worst_of(&bad);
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
    };
    let measure_before = domain_measure(mesh);
    // With a surface tolerance, the boundary vertices of smooth curved parts take part too,
    // bounded by their quadric error about the input surface frozen here
    // ([`crate::criteria::curved`]).
    let surface = opts.surface_tolerance.map(|eps| (eps, InputSurface::new(mesh)));
    let curved: Vec<bool> = match &surface {
        Some((_, s)) if opts.boundary == Boundary::Slide => {
            (0..mesh.n_vertices()).map(|v| mesh.is_boundary(v) && s.curved(mesh, v)).collect()
        }
        _ => vec![false; mesh.n_vertices()],
    };
    let n_curved = curved.iter().filter(|&&c| c).count();
    let finish = |mesh: &Mesh, report: &mut SmoothReport| {
        let mut d = DomainChange {
            measure_before,
            measure_after: domain_measure(mesh),
            curved_vertices: n_curved,
            ..Default::default()
        };
        if let Some((_, s)) = &surface {
            for v in (0..mesh.n_vertices()).filter(|&v| curved[v]) {
                let dist = match mesh.dim() {
                    3 => s.distance::<3>(mesh, v, &mesh.point::<3>(v)),
                    _ => s.distance::<2>(mesh, v, &mesh.point::<2>(v)),
                };
                d.max_surface_distance = d.max_surface_distance.max(dist);
                d.max_surface_distance_rel = d.max_surface_distance_rel.max(dist / spec.vertex_scale(v));
            }
        }
        report.domain = Some(d);
    };
    // Every placement of a spec with a non-quasi-convex criterion that the lifting does not
    // solve is made by a local method (the planar descent, the spatial multi-start descent of
    // [`crate::criteria::spatial::local`]); boundary slides included. Lifted specs
    // (`max-angle`, `max-circumradius`) are global optima; where the lifting cannot decide,
    // the placement counts as approximate instead.
    let local = !spec.global();
    // With `Boundary::Slide`, boundary vertices on flat features take part too: they slide
    // along their segment (planar meshes, [`crate::criteria::planar::slide`]) or within their
    // facet or along their feature edge (tetrahedra, [`crate::criteria::spatial::slide`]).
    // (Quad and mixed meshes hold their boundary vertices: their slide is not written yet.)
    let slide = opts.boundary == Boundary::Slide && spec.cells() == Cells::Simplices;
    let free: Vec<usize> = (0..mesh.n_vertices())
        .filter(|&v| {
            (!mesh.is_fixed(v) || (slide && mesh.can_slide(v)) || curved[v]) && !mesh.cells_of(v).is_empty()
        })
        .collect();
    if free.is_empty() {
        finish(mesh, &mut report);
        return Ok(report);
    }
    let mut rule = StopRule::new(opts.sweeps, opts.tol, t0);
    let mut margin = vec![false; mesh.n_vertices()];
    let place_opts = PlaceOptions { solver: Solver::LpType, seed: opts.seed };
    let mut placer = Placer::new(mesh, spec);
    let mut slid_badness: Vec<f64> = Vec::new();
    // (The planar slides' buffers, reused from vertex to vertex.)
    let mut slide_ws = SlideWorkspace::default();
    let mut memo = StayMemo::new(mesh.n_vertices());
    let mut scored: Vec<(usize, f64)> = Vec::with_capacity(free.len());
    // The threshold in badness units, converted once and padded by far more than the
    // rounding of the conversion: stars whose worst badness is below it are certainly not
    // worse than the threshold (no inverse trigonometry for them).
    let below = opts.only_below.map(|thr| {
        let tb = spec.badness_threshold(thr);
        tb - 1e-9 * (1.0 + tb.abs())
    });
    for k in 1..=opts.sweeps {
        scored.clear();
        for &v in &free {
            let t = star_worst(mesh, v, &bad);
            if let (Some(thr), Some(lo)) = (opts.only_below, below) {
                // Cheap reject well below the threshold, the exact test in reported units
                // near and past it.
                if !(t >= lo) || !spec.worse_than(spec.report(t), thr) {
                    continue;
                }
            }
            scored.push((v, t));
        }
        if scored.is_empty() {
            report.stop = if k == 1 { StopReason::NothingToDo } else { StopReason::Converged };
            break;
        }
        let n_visit = match select {
            Selection::All => scored.len(),
            Selection::Worst(f) => {
                // The fraction is of all free vertices, not only of those below the threshold.
                let keep = ((free.len() as f64 * f).ceil() as usize).max(1);
                fraction_count(scored.len(), keep as f64 / scored.len() as f64)
            }
        };
        sweep_order(&mut scored, n_visit);
        let mut stats = SweepStats { sweep: first_sweep + k, ..Default::default() };
        for &(v, _) in &scored[..n_visit] {
            stats.visited += 1;
            report.local += local as usize;
            if let Some(approximate) = memo.unchanged_stay(mesh, v) {
                // Same star as when it last stayed: the same program, the same outcome.
                report.approximate += approximate as usize;
                continue;
            }
            // The star's current worst from the maintained per-cell badness (neighbours that
            // moved earlier in the sweep have updated their cells).
            let t_before = star_worst(mesh, v, &bad);
            let p = if curved[v] {
                let (eps, s) = surface.as_ref().expect("curved vertices need a surface");
                let bound = SurfaceBound { surface: s, eps: *eps };
                place_on_curved(mesh, &bound, v, spec, &place_opts, t_before, &mut slid_badness)?
            } else if mesh.is_fixed(v) {
                slide_on_boundary(mesh, v, spec, &place_opts, t_before, &mut slid_badness, &mut slide_ws)?
            } else {
                placer.place(mesh, v, spec, &place_opts, t_before)?
            };
            memo.record(v, p.moved, p.approximate);
            if p.approximate {
                report.approximate += 1;
            }
            if p.moved {
                // The accepted move's per-cell badness, computed by its acceptance test.
                let moved_bad =
                    if mesh.is_fixed(v) { &slid_badness[..] } else { placer.moved_cell_badness() };
                for (&c, &b) in mesh.cells_of(v).iter().zip(moved_bad) {
                    bad[c as usize] = b;
                }
                stats.moved += 1;
                stats.max_move = stats.max_move.max(p.moved_by);
                if p.on_margin {
                    margin[v] = true;
                }
            }
        }
        let t = worst_of(&bad);
        stats.worst = spec.report(t);
        let (max_move, keep_going) = (stats.max_move, progress(&stats));
        report.sweeps.push(stats);
        if !keep_going {
            return Err(Error::Interrupted);
        }
        if let Some(reason) = rule.after_sweep(max_move, t) {
            report.stop = reason;
            break;
        }
    }
    report.on_margin = (0..margin.len()).filter(|&v| margin[v]).collect();
    finish(mesh, &mut report);
    Ok(report)
}
