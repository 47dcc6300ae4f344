//! What every placement shares, planar or spatial: the solver choice, the options, the outcome
//! of one vertex and the rule that an optimal vertex stays.

/// Kernel margin, relative to the vertex's mean incident edge length: the moving vertex stays
/// at least this far from every line through a fixed edge of its star (see [`super::planar::program`]).
pub const KERNEL_MARGIN: f64 = 1e-3;

/// Slack (in local units, i.e. relative to h) below which a kernel halfplane counts as active
/// at the optimum, i.e. the optimum sits on the margin.
pub const MARGIN_ACTIVE_TOL: f64 = 1e-9;

/// A vertex stays when t* ≥ t_before − STAY_TOL (1 + |t_before|): gains below this are within
/// the solver's tolerances and not worth a move.
pub const STAY_TOL: f64 = 1e-9;

/// What became of a vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlacementStatus {
    /// Moved to the certified optimum.
    Moved,
    /// Moved to an improving point that is not certified optimal (an approximate solve, or a
    /// local descent for a non-quasi-convex criterion; the exact acceptance checks held).
    MovedApproximate,
    /// Already optimal: stays.
    Optimal,
    /// The solver's point failed the exact acceptance checks: stays.
    Rejected,
    /// The solver could not certify an optimum (or, for a non-quasi-convex criterion, the
    /// local descent) found no improving point: stays.
    Unsolved,
    /// A fixed vertex: never moves.
    Fixed,
}

impl PlacementStatus {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            PlacementStatus::Moved => "moved",
            PlacementStatus::MovedApproximate => "moved-approximate",
            PlacementStatus::Optimal => "optimal",
            PlacementStatus::Rejected => "rejected",
            PlacementStatus::Unsolved => "unsolved",
            PlacementStatus::Fixed => "fixed",
        }
    }
    /// Whether the vertex moved.
    pub fn moved(self) -> bool {
        matches!(self, PlacementStatus::Moved | PlacementStatus::MovedApproximate)
    }
}

/// Which solver computes the placement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// The deterministic farthest-first LP-type driver ([`crate::qcp::solve`]), retried with the
    /// reference driver when approximate (see [`super::planar::place::solve_star`]; simplex meshes also fall back to the descent).
    LpType,
    /// The seeded randomised reference driver ([`crate::qcp::solve_reference`]).
    Reference,
    /// The primal descent method ([`crate::qcp::solve_descent`]).
    Descent,
}

impl Solver {
    /// Parses a name: `lp-type`, `reference`, `descent`.
    pub fn from_name(s: &str) -> Option<Solver> {
        match s {
            "lp-type" => Some(Solver::LpType),
            "reference" => Some(Solver::Reference),
            "descent" => Some(Solver::Descent),
            _ => None,
        }
    }
}

/// Options of a placement ([`super::place_vertex_with`], [`super::spatial::place_simplex_vertex`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceOptions {
    /// The solver.
    pub solver: Solver,
    /// Seed of the reference driver.
    pub seed: u64,
}

impl Default for PlaceOptions {
    fn default() -> Self {
        PlaceOptions { solver: Solver::LpType, seed: crate::options::DEFAULT_SEED }
    }
}
