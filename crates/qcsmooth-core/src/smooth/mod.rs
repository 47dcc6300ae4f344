//! Sweep drivers: Laplacian, smart Laplacian, optimal placement, combined.
//!
//! Every driver runs Gauss-Seidel sweeps over the free vertices in increasing id order (unless
//! a schedule says otherwise), calls the progress callback after each sweep (returning `false`
//! there stops the run with [`crate::Error::Interrupted`]), and stops after `sweeps` sweeps or
//! when no vertex moved by more than `tol` times its mean incident edge length.

/// Statistics of one sweep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepStats {
    /// Sweep number, from 1.
    pub sweep: usize,
    /// Vertices that moved.
    pub moved: usize,
    /// Vertices visited.
    pub visited: usize,
    /// Largest move, relative to the vertex's mean incident edge length.
    pub max_move: f64,
    /// The mesh's worst quality after the sweep, in the judged measure's or criterion's
    /// reporting unit (e.g. degrees for `min-angle`).
    pub worst: f64,
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The sweep budget was used.
    Sweeps,
    /// No vertex moved by more than the tolerance.
    Converged,
    /// The worst quality stopped improving.
    Stalled,
    /// Nothing to do (no free vertex, or none worse than the `only_below` threshold).
    NothingToDo,
}

impl StopReason {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Sweeps => "sweeps",
            StopReason::Converged => "converged",
            StopReason::Stalled => "stalled",
            StopReason::NothingToDo => "nothing-to-do",
        }
    }
}

/// What a smoothing run did.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothReport {
    /// Per-sweep statistics.
    pub sweeps: Vec<SweepStats>,
    /// Why the run stopped.
    pub stop: StopReason,
    /// Worst quality before the run (same unit as [`SweepStats::worst`]).
    pub worst_before: f64,
    /// Name of the measure or criterion the worst values refer to.
    pub judged_by: String,
    /// Vertices whose optimum sat on the strict safety margin inside the star's kernel (the
    /// size-only criteria case of the paper's Fig. 1b); empty for the Laplacian methods.
    pub on_margin: Vec<usize>,
    /// Vertex placements that the solver could not certify optimal (approximate solves, and
    /// the local method of non-quasi-convex criteria). Such a move is still accepted only if
    /// exact predicates keep every element valid and the star's worst does not rise.
    pub approximate: usize,
    /// Vertex placements made by a local method because the spec has a criterion that is not
    /// quasi-convex (`max-angle`, `min-dihedral`, ...): a local improvement, never certified
    /// globally optimal (not counted in `approximate`). Visits that reuse an unchanged star's
    /// last outcome count like the placement they reuse.
    pub local: usize,
    /// What the run did to the domain (optimal placement and combined runs; `None` for the
    /// Laplacian methods, which keep the boundary fixed).
    pub domain: Option<DomainChange>,
}

/// What a run did to the domain: its area or volume, and how far vertices left the input
/// boundary surface under a surface tolerance.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DomainChange {
    /// Area (planar) or volume (tetrahedra) of the judged cells before the run.
    pub measure_before: f64,
    /// The same after.
    pub measure_after: f64,
    /// Boundary vertices that a surface tolerance let leave the surface (eligible ones,
    /// [`crate::mesh::surface::InputSurface::curved`]); 0 without one.
    pub curved_vertices: usize,
    /// Largest distance of such a vertex from its input boundary facets (an upper bound of its
    /// distance to the input surface), in mesh units; 0 when none moved. Vertices that slide
    /// on flat features stay on them to rounding and are not counted.
    pub max_surface_distance: f64,
    /// The same relative to each vertex's frozen local edge length (the unit of the tolerance).
    pub max_surface_distance_rel: f64,
}

/// Progress callback: called after every sweep; return `false` to interrupt.
pub type Progress<'a> = dyn FnMut(&SweepStats) -> bool + 'a;

pub mod laplace;
pub mod optimal;
pub mod schedule;
pub mod stop;

use crate::error::Result;
use crate::mesh::Mesh;
use crate::options::{Method, SmoothOptions};

/// Runs the smoothing method of `opts` on `mesh` (coordinates change, topology does not).
pub fn smooth(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress) -> Result<SmoothReport> {
    opts.validate()?;
    match opts.method {
        Method::Laplace => laplace::laplace(mesh, opts, progress),
        Method::SmartLaplace => laplace::smart_laplace(mesh, opts, progress),
        Method::Optimal => optimal::optimal(mesh, opts, progress),
        Method::Combined => optimal::combined(mesh, opts, progress),
    }
}
