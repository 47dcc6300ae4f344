//! Stopping rules of the sweep drivers.
//!
//! A run stops, checked after every sweep in this order, when:
//! 1. no vertex moved by more than `tol` times its mean incident edge length
//!    ([`StopReason::Converged`]);
//! 2. the mesh's worst badness has not fallen by more than [`STALL_TOL`] (relative) for
//!    [`STALL_SWEEPS`] consecutive sweeps ([`StopReason::Stalled`]): the worst element is then
//!    pinned (by fixed vertices or by a star already at its optimum) and further sweeps only
//!    polish stars that do not decide the worst;
//! 3. the sweep budget is used ([`StopReason::Sweeps`]).

use super::StopReason;

/// Relative decrease of the worst badness below which a sweep does not count as improving.
pub const STALL_TOL: f64 = 1e-9;

/// Number of consecutive non-improving sweeps after which a run has stalled.
pub const STALL_SWEEPS: usize = 3;

/// Tracks the stopping rules over a run.
#[derive(Clone, Debug)]
pub struct StopRule {
    sweeps: usize,
    tol: f64,
    best: f64,
    flat: usize,
    done: usize,
}

impl StopRule {
    /// A rule for at most `sweeps` sweeps and move tolerance `tol`, starting from worst
    /// badness `worst`.
    pub fn new(sweeps: usize, tol: f64, worst: f64) -> StopRule {
        StopRule { sweeps, tol, best: worst, flat: 0, done: 0 }
    }

    /// Records a sweep (largest relative move, worst badness after it) and says whether to stop.
    pub fn after_sweep(&mut self, max_move: f64, worst: f64) -> Option<StopReason> {
        self.done += 1;
        if worst < self.best - STALL_TOL * (1.0 + self.best.abs())
            || (self.best.is_infinite() && worst < self.best)
        {
            self.best = worst;
            self.flat = 0;
        } else {
            self.flat += 1;
        }
        if max_move.is_nan() || max_move <= self.tol {
            Some(StopReason::Converged)
        } else if self.flat >= STALL_SWEEPS {
            Some(StopReason::Stalled)
        } else if self.done >= self.sweeps {
            Some(StopReason::Sweeps)
        } else {
            None
        }
    }
}
