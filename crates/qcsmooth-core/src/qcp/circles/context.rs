//! The context of a solve ([`Ctx`]): the program's constraints by id (families, then halfspaces,
//! then the box faces) and whether one holds or is active at a point; the support and all-active
//! point that the searches write ([`Cand`]); small helpers shared by the other files.

use super::*;

/// Constraint ids: families `0..nf`, halfspaces `nf..nf+nh`, box faces after them.
pub(super) struct Ctx<'a> {
    pub(super) fams: &'a [CircleFamily],
    pub(super) lines: &'a [([f64; 2], f64)],
    pub(super) nf: usize,
    /// Whether the families come in consecutive triples with one denominator each (bit for
    /// bit), as the star builders make them for `min-angle` (the three angles of a triangle
    /// over its doubled area): the scans then evaluate each denominator once.
    pub(super) triples: bool,
}

/// A support and its all-active point with multipliers (q units for families, sum 1). (The
/// searches write it in place rather than return it: its copies were a measurable cost.)
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Cand {
    pub(super) x: [f64; 2],
    pub(super) t: f64,
    pub(super) ids: [usize; 3],
    pub(super) n: usize,
    pub(super) w: [f64; 3],
    /// The members' gradients (a family's) or normals (a line's) at x.
    pub(super) v: [[f64; 2]; 3],
    /// The members' values at x (a family's; −inf for a line).
    pub(super) q: [f64; 3],
}

impl Cand {
    pub(super) fn ids(&self) -> &[usize] {
        &self.ids[..self.n]
    }
}

/// Whether a family value q counts as active at level t (see [`ACTIVE_TOL`]).
#[inline]
pub(super) fn level_active(q: f64, t: f64) -> bool {
    (q - t).abs() <= ACTIVE_TOL * (1.0 + t.abs())
}

/// Whether x lies on the line (a, b) (unit a) to within [`ACTIVE_TOL`].
#[inline]
pub(super) fn line_active((a, b): ([f64; 2], f64), x: &[f64; 2]) -> bool {
    (dot(a, *x) - b).abs() <= ACTIVE_TOL
}

/// The larger of an accumulator that is never NaN and x: `acc.max(x)` there (a NaN x leaves
/// acc), without the NaN handling of `f64::max` (one instruction instead of several).
#[inline]
pub(super) fn acc_max(acc: f64, x: f64) -> f64 {
    if x > acc {
        x
    } else {
        acc
    }
}

#[inline]
pub(super) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl<'a> Ctx<'a> {
    /// The context of a solve over `fams` (the first `nf` constraint ids) and `lines`;
    /// `triples` as [`shares_denominators`] finds it.
    pub(super) fn new(
        fams: &'a [CircleFamily],
        lines: &'a [([f64; 2], f64)],
        nf: usize,
        triples: bool,
    ) -> Ctx<'a> {
        debug_assert!(!triples || shares_denominators(fams));
        Ctx { fams, lines, nf, triples }
    }

    #[inline]
    pub(super) fn is_fam(&self, id: usize) -> bool {
        id < self.nf
    }
    #[inline]
    pub(super) fn line(&self, id: usize) -> ([f64; 2], f64) {
        self.lines[id - self.nf]
    }
    /// Whether constraint `id` holds at (x, t) within the violation tolerance.
    #[inline]
    pub(super) fn holds(&self, id: usize, x: &[f64; 2], t: f64) -> bool {
        if self.is_fam(id) {
            // q(x) ≤ lim, multiplied through by D(x) > 0 (outside the domain q = +inf).
            let f = &self.fams[id];
            let d = f.den(x);
            d > 0.0 && f.num(x) <= (t + VIOLATION_TOL * (1.0 + t.abs())) * d
        } else {
            let (a, b) = self.line(id);
            dot(a, *x) - b <= VIOLATION_TOL
        }
    }
    /// The halfspaces' lines, without the box faces.
    #[inline]
    pub(super) fn halfspace_lines(&self) -> &[([f64; 2], f64)] {
        &self.lines[..self.lines.len() - BOX_FACES]
    }
    /// Whether x lies in the bounding box within the violation tolerance: [`Ctx::holds`] of
    /// each of its faces ([`BOX_FACES`], the last lines).
    #[inline]
    pub(super) fn in_box(&self, x: &[f64; 2]) -> bool {
        let faces = &self.lines[self.lines.len() - BOX_FACES..];
        faces.iter().fold(true, |ok, &(a, b)| ok & (dot(a, *x) - b <= VIOLATION_TOL))
    }
    /// Whether constraint `id` is active at (x, t): |q − t| ≤ [`ACTIVE_TOL`] (1 + |t|) for a
    /// family, a distance to the line of at most [`ACTIVE_TOL`] for a line.
    #[inline]
    pub(super) fn is_active(&self, id: usize, x: &[f64; 2], t: f64) -> bool {
        if self.is_fam(id) {
            level_active(self.fams[id].value(x), t)
        } else {
            line_active(self.line(id), x)
        }
    }
}

/// The first three ids of `ids` (at most three), 0 after its end: element by element, not
/// by a copy of a variable length (a call of `memcpy`).
#[inline]
pub(super) fn first_three(ids: &[usize]) -> [usize; 3] {
    debug_assert!(ids.len() <= 3, "a support of more than three members");
    let at = |k: usize| ids.get(k).copied().unwrap_or(0);
    [at(0), at(1), at(2)]
}

/// Families first, then lines, each ascending (the order [`Ctx::points`] expects).
pub(super) fn sorted(ids: &mut [usize], nf: usize) {
    let key = |i: usize| (i >= nf, i);
    // At most three ids (a support): compare and swap.
    let swap_if = |ids: &mut [usize], a: usize, b: usize| {
        if key(ids[b]) < key(ids[a]) {
            ids.swap(a, b);
        }
    };
    match ids.len() {
        0 | 1 => {}
        2 => swap_if(ids, 0, 1),
        3 => {
            swap_if(ids, 0, 1);
            swap_if(ids, 1, 2);
            swap_if(ids, 0, 1);
        }
        _ => ids.sort_by_key(|&i| key(i)),
    }
}
