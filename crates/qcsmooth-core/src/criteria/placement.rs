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

/// What a boundary slide did ([`super::planar::slide`], [`super::spatial::slide`]), in D
/// dimensions.
#[derive(Clone, Debug, PartialEq)]
pub struct SlidePlacement<const D: usize> {
    /// Where the vertex goes (its current position unless it moved).
    pub x: [f64; D],
    /// The star's worst badness at `x`.
    pub t: f64,
    /// The program's optimum (NaN when not solved).
    pub t_opt: f64,
    /// What happened.
    pub status: PlacementStatus,
    /// The certificate verified (when checked).
    pub verified: bool,
    /// The solve was only approximate.
    pub approximate: bool,
    /// The optimum sits on a margin (the kernel's or an end of the feature's).
    pub on_margin: bool,
    /// Distance moved, relative to the vertex's mean incident edge length.
    pub moved_by: f64,
    /// The star's per-cell badness at `x` when it moved (the order of `mesh.cells_of(v)`).
    pub cell_badness: Vec<f64>,
}

impl<const D: usize> SlidePlacement<D> {
    /// A vertex that stays at `here` with its star's worst `t_before` (status `Fixed` until
    /// told otherwise).
    pub fn staying(here: [f64; D], t_before: f64) -> Self {
        SlidePlacement {
            x: here,
            t: t_before,
            t_opt: f64::NAN,
            status: PlacementStatus::Fixed,
            verified: false,
            approximate: false,
            on_margin: false,
            moved_by: 0.0,
            cell_badness: Vec::new(),
        }
    }
}

impl<const D: usize> SlidePlacement<D> {
    /// Judges the candidate `cand` of a vertex now at `here` (frame scale `h`), its star's
    /// worst before `t_before`: `badness` gives each star cell's badness with the vertex at
    /// `cand` (+inf or NaN when exact predicates say the cell would not be valid, −inf for a
    /// frozen cell), in the order of the star. The move is accepted when every cell stays
    /// valid and the star's worst does not rise; otherwise the vertex stays (`Rejected`).
    pub fn judge(
        mut self,
        here: [f64; D],
        cand: [f64; D],
        h: f64,
        t_before: f64,
        badness: impl Iterator<Item = f64>,
    ) -> Self {
        let Some(t_after) = judge_cells(here, cand, t_before, badness, &mut self.cell_badness) else {
            self.status = PlacementStatus::Rejected;
            return self;
        };
        self.x = cand;
        self.t = t_after;
        self.moved_by = (0..D).map(|i| ((cand[i] - here[i]) / h).powi(2)).sum::<f64>().sqrt();
        self.status =
            if self.approximate { PlacementStatus::MovedApproximate } else { PlacementStatus::Moved };
        self
    }
}

/// The acceptance test every placement ends with: `badness` gives each star cell's badness
/// with the vertex at `cand` (+inf or NaN when exact predicates say the cell would not be
/// valid, −inf for a frozen cell), in the order of the star, and is collected into
/// `cell_badness`. The star's new worst when every cell stays valid, the worst does not rise
/// above `t_before` and the vertex moves (`cand` ≠ `here`); otherwise `None`, with
/// `cell_badness` cleared.
pub fn judge_cells<const D: usize>(
    here: [f64; D],
    cand: [f64; D],
    t_before: f64,
    badness: impl Iterator<Item = f64>,
    cell_badness: &mut Vec<f64>,
) -> Option<f64> {
    cell_badness.clear();
    let mut t_after = f64::NEG_INFINITY;
    for bad in badness {
        if bad == f64::INFINITY || bad.is_nan() {
            cell_badness.clear();
            return None;
        }
        cell_badness.push(bad);
        t_after = t_after.max(bad);
    }
    if t_after > t_before || cand == here {
        cell_badness.clear();
        return None;
    }
    Some(t_after)
}

/// Solves a program with the chosen solver; with [`Solver::LpType`] a solve that cannot be
/// certified is retried with the reference driver, then with the primal descent from x0, and
/// the first certified answer wins (else the lowest level met). Every answer is a feasible
/// point: the caller's exact acceptance test judges it like any other.
pub fn solve_with_fallbacks<const K: usize, F: crate::qcp::Family<K>>(
    fams: &[F],
    hs: &[crate::qcp::Halfspace<K>],
    x0: [f64; K],
    opts: &PlaceOptions,
) -> crate::qcp::Solution<K> {
    solve_with_fallbacks_walls(fams, hs, usize::MAX, x0, opts)
}

/// [`solve_with_fallbacks`] with a reused workspace of the LP-type driver, into `out` (the
/// usual case, a certified first solve, allocates nothing once both are warm).
pub fn solve_with_fallbacks_in<const K: usize, F: crate::qcp::Family<K>>(
    qws: &mut crate::qcp::Workspace<K>,
    fams: &[F],
    hs: &[crate::qcp::Halfspace<K>],
    x0: [f64; K],
    opts: &PlaceOptions,
    out: &mut crate::qcp::Solution<K>,
) {
    solve_with_fallbacks_walls_in(qws, fams, hs, usize::MAX, x0, opts, out)
}

/// [`solve_with_fallbacks_walls`] with a reused workspace of the LP-type driver, into `out`
/// (the usual case, a certified first solve, allocates nothing once both are warm).
pub fn solve_with_fallbacks_walls_in<const K: usize, F: crate::qcp::Family<K>>(
    qws: &mut crate::qcp::Workspace<K>,
    fams: &[F],
    hs: &[crate::qcp::Halfspace<K>],
    walls: usize,
    x0: [f64; K],
    opts: &PlaceOptions,
    out: &mut crate::qcp::Solution<K>,
) {
    use crate::qcp;
    if opts.solver != Solver::LpType {
        *out = solve_with_fallbacks_walls(fams, hs, walls, x0, opts);
        return;
    }
    let so = qcp::SolveOptions { seed: opts.seed, box_walls: walls, ..Default::default() };
    qcp::solve_into(qws, fams, hs, x0, &so, out);
    fall_back_in(qws, fams, hs, x0, &so, out);
}

/// [`fall_back`] with the solvers' workspace `qws` (no allocation once it is warm).
fn fall_back_in<const K: usize, F: crate::qcp::Family<K>>(
    qws: &mut crate::qcp::Workspace<K>,
    fams: &[F],
    hs: &[crate::qcp::Halfspace<K>],
    x0: [f64; K],
    so: &crate::qcp::SolveOptions,
    sol: &mut crate::qcp::Solution<K>,
) {
    use crate::qcp::{self, Status};
    if sol.status == Status::Optimal {
        return;
    }
    let mut other = qws.take_spare();
    qcp::solve_reference_into(qws, fams, hs, x0, so, &mut other);
    if other.status == Status::Optimal || other.t < sol.t {
        std::mem::swap(sol, &mut other);
    }
    if sol.status != Status::Optimal {
        qcp::solve_descent_into(qws, fams, hs, x0, &Default::default(), &mut other);
        if other.status == Status::Optimal || other.t < sol.t {
            std::mem::swap(sol, &mut other);
        }
    }
    qws.put_spare(other);
}

/// The fallbacks of an uncertified LP-type solve `sol`: the reference driver, then the primal
/// descent, the first certified answer winning, else the lowest level met.
fn fall_back<const K: usize, F: crate::qcp::Family<K>>(
    fams: &[F],
    hs: &[crate::qcp::Halfspace<K>],
    x0: [f64; K],
    so: &crate::qcp::SolveOptions,
    sol: &mut crate::qcp::Solution<K>,
) {
    use crate::qcp::{self, Status};
    if sol.status != Status::Optimal {
        let r = qcp::solve_reference(fams, hs, x0, so);
        if r.status == Status::Optimal || r.t < sol.t {
            *sol = r;
        }
    }
    if sol.status != Status::Optimal {
        let d = qcp::solve_descent(fams, hs, x0, &Default::default());
        if d.status == Status::Optimal || d.t < sol.t {
            *sol = d;
        }
    }
}

/// [`solve_with_fallbacks`] where only the first `walls` halfspaces size the LP-type
/// driver's first bounding box ([`crate::qcp::SolveOptions::box_walls`]).
pub fn solve_with_fallbacks_walls<const K: usize, F: crate::qcp::Family<K>>(
    fams: &[F],
    hs: &[crate::qcp::Halfspace<K>],
    walls: usize,
    x0: [f64; K],
    opts: &PlaceOptions,
) -> crate::qcp::Solution<K> {
    use crate::qcp;
    let so = qcp::SolveOptions { seed: opts.seed, box_walls: walls, ..Default::default() };
    let mut sol = match opts.solver {
        Solver::Descent => return qcp::solve_descent(fams, hs, x0, &Default::default()),
        Solver::Reference => return qcp::solve_reference(fams, hs, x0, &so),
        Solver::LpType => qcp::solve(fams, hs, x0, &so),
    };
    fall_back(fams, hs, x0, &so, &mut sol);
    sol
}
