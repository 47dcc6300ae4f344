//! A dedicated solver for programs whose families are quotients N / L by an affine function L
//! with convex sublevel sets (see below), first of all powers of a convex quadratic over one,
//!
//! `q(x) = w (α |x − m|² + β)^p / (k·x + k0)`, with w, α > 0, β ≥ 0, p ≥ 1,
//!
//! defined where k·x + k0 > 0: the volume-length ratio of a simplex with one moving vertex
//! (α = d, m the centroid of the fixed facet, p = d/2, k·x + k0 = d! V), hence the mean ratio's
//! programs (`min-mean-ratio` and `min-volume-length` in any dimension). The numerator is
//! strictly convex and the denominator affine, so every sublevel set {q ≤ t} = {N − t L ≤ 0}
//! is strictly convex, and q alone has one minimiser, in closed form: on the line through m
//! along k, where (2p − 1) α |k|² τ² + 2 α p L(m) τ − β = 0 (τ the position along k).
//!
//! The driver is generic over [`QuotFamily`]: any family N / L with L affine and convex
//! sublevel sets {N − t L ≤ 0}; the volume-length family [`PowQuad`] is the one with a
//! closed-form minimiser (the cold start below), and the criteria's pieces of that kind (the
//! solid angles', `crate::criteria::spatial::quotient`) have none, so their solves start from
//! a working set ([`solve_powquad_seeded_into`]: the support of a short sequential LP run).
//!
//! The driver is the farthest-first LP-type pivot of [`super::lp_type`] without its general
//! machinery (no bounding box, no floor, no proximal tie-break: each subproblem's optimum is
//! unique, and every family alone has a finite one):
//!
//! 1. start from the worst family at x0 alone (its closed-form minimiser), or from a guessed
//!    working set (a hint: the support of the same star's last solve), Newton from x0;
//! 2. add the most violated halfspace (as a distance), else the most violated family; when the
//!    working set already has d+1 members the one leaving is chosen by the ratio test of a dual
//!    simplex step on the linearisation;
//! 3. Newton on the KKT system of the working set (every member an equality, the fractional form
//!    N − t L for families): for d+1 members root finding on the d+1 equations alone, for fewer
//!    a step by the range space of Σν ∇²N (a d × d Cholesky factorisation and the small Schur
//!    complement of the multipliers and the level; the whole KKT matrix by LU where Σν ∇²N is
//!    not safely positive definite). A family entering a one-family working set starts where
//!    the two cross on the segment to its own minimiser (or settles alone at that minimiser if
//!    it holds the other); a line search that has to cut a step below 2⁻⁹ while the residual
//!    is still large gives the working set up at once. A member whose multiplier is negative
//!    where Newton converged, or where it stalled (a member that should not be active pulls the
//!    wrong way), leaves, and a member that left and is violated again comes back through the
//!    scan;
//! 4. stop when nothing is violated. The pivots before the last are loose (Newton to
//!    `LOOSE_TOL`, violations beyond `LOOSE_VIOLATION`): only the last working set needs
//!    the strict tolerances, to which it is then polished before a final strict scan.
//!
//! (A full working set whose ratio test finds no member to leave, the linearisation being poor
//! there, drops the member of least multiplier as a guess; a family outside its domain that
//! does not grow without bound towards it, the apex's solid angle, does not enter: its cell's
//! kernel wall does.) A working set whose Newton does not converge even without its negative
//! members, or more working-set changes than constraints plus `EXTRA_CHANGES`, are not
//! handled: the solve **declines** (returns `false`) and the caller runs the general driver. What it returns when it accepts is a
//! certificate in the sense of [`super::certificate`] (every family at most t, every halfspace
//! held, nonnegative multipliers summing to one, stationarity to [`super::NEWTON_TOL`]); by the
//! KKT sufficiency of quasi-convex programs it is the global optimum.
//!
//! A [`Hint`] (the support of the same star's last solve, two words per vertex in a sweep)
//! starts Newton from x0 on that working set instead; in a sweep this is the usual case, and
//! it settles in a few Newton iterations with no pivot.

use super::certificate::{Solution, Status};
use super::small::{self, Piv, MAXM};
use super::{Family, Frac, Halfspace, MAX_DIM, MULTIPLIER_TOL, NEWTON_STALL_TOL, NEWTON_TOL, VIOLATION_TOL};
use crate::geom::dot;

/// Largest working set: d+1 members, and one entering.
const MAXW: usize = MAX_DIM + 2;
/// Newton iterations per working set.
const MAX_NEWTON: usize = 30;
/// Newton iterations after which a full working set whose scaled residual is still above
/// [`VERTEX_HOPELESS`] is given up (its d+1 level surfaces most likely do not meet nearby).
const VERTEX_PATIENCE: usize = 8;
/// See [`VERTEX_PATIENCE`].
const VERTEX_HOPELESS: f64 = 1e-3;
/// Halvings of a Newton step's line search.
const MAX_HALVINGS: usize = 30;
/// Halvings of a Newton step's line search from a residual already below
/// [`NEWTON_STALL_TOL`]: there a full step that does not lower the merit has most likely met
/// the rounding floor, and the working set counts as converged either way.
const FLOOR_HALVINGS: usize = 3;
/// Halvings of a Newton step's line search from a residual above [`VERTEX_HOPELESS`]: a
/// direction that lowers the merit only for steps below 2⁻⁹ there has met a working set
/// whose Newton does not converge (a member that should leave), and further tiny steps only
/// delay the verdict (up to [`MAX_NEWTON`] iterations of [`MAX_HALVINGS`] evaluations).
const FAR_HALVINGS: usize = 10;
/// Newton tolerance (scaled KKT residual) of the pivots before the last working set.
const LOOSE_TOL: f64 = 1e-3;
/// Violation tolerance (relative, as [`VIOLATION_TOL`]) of the pivots before the polish.
const LOOSE_VIOLATION: f64 = 1e-3;
/// Working-set changes (pivots and leaves) per solve, beyond the number of constraints.
const EXTRA_CHANGES: usize = 16;

mod family;
mod newton;
mod walls;
mod working_set;

pub use family::{NumHess, PowQuad, QuotFamily, RadialHess};
use newton::*;
pub use walls::QuadBound;
use walls::Walls;
use working_set::*;

/// A member of a working set: a family or a halfspace, by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Member {
    /// Family i.
    Family(u32),
    /// Halfspace j.
    Wall(u32),
}

/// A working set guessed from an earlier solve, packed in two words (for drivers that keep
/// one per vertex in atomics): eight 16-bit slots, 0 empty, else the index plus one with the
/// top bit set for a halfspace. All zero: no hint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Hint {
    members: [Member; MAXW],
    n: usize,
}

impl Hint {
    /// The hint of a solution's support (empty when it does not fit: more than d+1 members
    /// or an index of 2^15 − 1 or more).
    pub fn of_support(families: &[usize], halfspaces: &[usize]) -> Hint {
        let mut h = Hint::default();
        if families.len() + halfspaces.len() > MAXW
            || families.iter().chain(halfspaces).any(|&i| i >= Self::LIMIT)
        {
            return h;
        }
        for &i in families {
            h.members[h.n] = Member::Family(i as u32);
            h.n += 1;
        }
        for &j in halfspaces {
            h.members[h.n] = Member::Wall(j as u32);
            h.n += 1;
        }
        h
    }
    const LIMIT: usize = (1 << 15) - 1;
    /// The guessed working set.
    pub fn members(&self) -> &[Member] {
        &self.members[..self.n]
    }
    /// The hint as two words.
    pub fn to_words(&self) -> [u64; 2] {
        let mut w = [0u64; 2];
        for (k, m) in self.members().iter().enumerate() {
            let slot = match *m {
                Member::Family(i) => i as u64 + 1,
                Member::Wall(j) => (j as u64 + 1) | 0x8000,
            };
            w[k / 4] |= slot << (16 * (k % 4));
        }
        w
    }
    /// The hint of [`Hint::to_words`].
    pub fn from_words(w: [u64; 2]) -> Hint {
        let mut h = Hint::default();
        for k in 0..MAXW {
            let slot = (w[k / 4] >> (16 * (k % 4))) & 0xffff;
            if slot == 0 {
                break;
            }
            let i = ((slot & 0x7fff) - 1) as u32;
            h.members[h.n] = if slot & 0x8000 != 0 { Member::Wall(i) } else { Member::Family(i) };
            h.n += 1;
        }
        h
    }
}

impl Default for Member {
    fn default() -> Self {
        Member::Family(0)
    }
}

/// Counts of a solve, for benchmarks and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PowQuadStats {
    /// Members added (pivots).
    pub pivots: usize,
    /// Newton iterations in all.
    pub newton: usize,
    /// Why the last solve declined (0: it did not).
    pub declined: u8,
}

/// Reasons to decline (values of [`PowQuadStats::declined`]).
pub mod decline {
    /// A family is outside the solver's class, or the input is not finite.
    pub const INPUT: u8 = 1;
    /// Newton on a working set did not converge.
    pub const NEWTON: u8 = 2;
    /// The ratio test found no member to leave.
    pub const RATIO: u8 = 3;
    /// Too many working-set changes.
    pub const CHANGES: u8 = 4;
    /// The last working set could not be polished to the strict tolerance.
    pub const POLISH: u8 = 5;
    /// No hint settled, and the worst family at x0 has no closed-form minimiser to start from.
    pub const START: u8 = 6;
}

/// The working set and its KKT point.
#[derive(Clone, Copy, Debug)]
struct State<const D: usize> {
    x: [f64; D],
    t: f64,
    n: usize,
    members: [Member; MAXW],
    /// Multipliers: ν of N − t L for families, μ for halfspaces.
    mult: [f64; MAXW],
}

/// Reusable storage of [`solve_powquad_into`] (none is needed between solves; the type keeps
/// the statistics of the last one).
#[derive(Clone, Debug, Default)]
pub struct PowQuadWorkspace {
    /// Counts of the last solve.
    pub stats: PowQuadStats,
}
/// Solves `min t s.t. q_i(x) ≤ t, a_j·x ≤ b_j` for [`PowQuad`] families (see the module docs),
/// writing the optimum and its certificate into `out`; `false` (and `out` unspecified) when it
/// declines. `x0` must be strictly inside the halfspaces; `hint`, a guessed working set (the
/// support of an earlier solve of the same star), is tried first and ignored when it does not
/// settle.
pub fn solve_powquad_into<const D: usize, F: QuotFamily<D>>(
    ws: &mut PowQuadWorkspace,
    fams: &[F],
    hs: &[Halfspace<D>],
    x0: [f64; D],
    hint: &[Member],
    out: &mut Solution<D>,
) -> bool {
    ws.stats = PowQuadStats::default();
    let r = drive(fams, &Walls { hs, quad: None }, x0, hint, &mut ws.stats, out);
    match r {
        Ok(()) => true,
        Err(r) => {
            ws.stats.declined = r;
            false
        }
    }
}

/// [`solve_powquad_into`] with one more convex constraint, the quadratic bound `quad`
/// (Q(x) ≤ level, Q(x0) < level): `min t s.t. q_i(x) ≤ t, a_j·x ≤ b_j, Q(x) ≤ level`, solved
/// as the polytope programs are, the bound a member `Wall(hs.len())` of the working sets (see
/// `walls`). Where the bound is in the support, `out.active_halfspaces` lists `hs.len()` for
/// it, with its multiplier μ for ∇φ (φ = √Q − √level): the halfspace ∇Q(x*)·(x − x*) ≤ 0
/// supports {Q ≤ level} at the optimum x* (on its boundary) and holds the feasible set, so the
/// solution is that of the program with it in place of the bound, a certificate in the sense
/// of [`super::certificate`] for those halfspaces ([`tangent_of_bound`]).
#[allow(clippy::too_many_arguments)]
pub fn solve_powquad_bounded_into<const D: usize, F: QuotFamily<D>>(
    ws: &mut PowQuadWorkspace,
    fams: &[F],
    hs: &[Halfspace<D>],
    quad: &QuadBound<D>,
    x0: [f64; D],
    hint: &[Member],
    out: &mut Solution<D>,
) -> bool {
    ws.stats = PowQuadStats::default();
    if !(quad.value(&x0) < 0.0) {
        ws.stats.declined = decline::INPUT;
        return false;
    }
    let r = drive(fams, &Walls { hs, quad: Some(quad) }, x0, hint, &mut ws.stats, out);
    match r {
        Ok(()) => true,
        Err(r) => {
            ws.stats.declined = r;
            false
        }
    }
}

/// The halfspace that stands for the bound in a certificate of
/// [`solve_powquad_bounded_into`] at its point x (unit normal ∇φ(x) / |∇φ(x)|, that of ∇Q,
/// through x), and the factor |∇φ(x)| that turns the bound's multiplier into the
/// halfspace's; `None` where ∇φ vanishes.
pub fn tangent_of_bound<const D: usize>(quad: &QuadBound<D>, x: &[f64; D]) -> Option<(Halfspace<D>, f64)> {
    let g = quad.grad(x);
    let n = dot(g, g).sqrt();
    if !(n > 0.0 && n.is_finite()) {
        return None;
    }
    let a = g.map(|v| v / n);
    Some((Halfspace { a, b: dot(a, *x) }, n))
}

/// [`solve_powquad_into`] started from the support of `seed_iters` iterations of the
/// sequential LP method from x0 ([`super::solve_slp_in`], the last LP for its support
/// alone): near the optimum (a sweep's vertex, or a star whose families have no minimiser to
/// start a cold solve from) that support is most often the optimum's own, or one pivot from
/// it. When the solver declines that start, it solves again from `fallback` when given (a
/// hint, or nothing for its cold start) unless that is the same start. `spare` receives the
/// sequential LP run's answer.
#[allow(clippy::too_many_arguments)]
pub fn solve_powquad_seeded_into<const D: usize, F: QuotFamily<D>>(
    ws: &mut PowQuadWorkspace,
    slp: &mut super::SlpWorkspace<D>,
    fams: &[F],
    hs: &[Halfspace<D>],
    x0: [f64; D],
    seed_iters: usize,
    fallback: Option<&[Member]>,
    out: &mut Solution<D>,
    spare: &mut Solution<D>,
) -> bool {
    let o =
        super::SlpOptions { max_iters: seed_iters, tol: 1e-6, support_only_last: true, ..Default::default() };
    super::solve_slp_in(slp, fams, hs, x0, &o, spare);
    let seed = Hint::of_support(&spare.basis, &spare.active_halfspaces);
    if !seed.members().is_empty() && solve_powquad_into(ws, fams, hs, x0, seed.members(), out) {
        return true;
    }
    match fallback {
        Some(h) if h != seed.members() => solve_powquad_into(ws, fams, hs, x0, h, out),
        _ => false,
    }
}

fn start_hinted<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    x0: [f64; D],
    hint: &[Member],
    stats: &mut PowQuadStats,
) -> Option<State<D>> {
    if hint.is_empty() || hint.len() > D + 1 {
        return None;
    }
    let mut st = State { x: x0, t: 0.0, n: 0, members: [Member::Wall(0); MAXW], mult: [0.0; MAXW] };
    for (k, &m) in hint.iter().enumerate() {
        let ok = match m {
            Member::Family(i) => (i as usize) < fams.len(),
            Member::Wall(j) => (j as usize) < hs.len(),
        };
        if !ok || hint[..k].contains(&m) {
            return None;
        }
        st.members[k] = m;
    }
    st.n = hint.len();
    let mut st = at_start(fams, &st, &x0)?;
    // The hint's members need not all be active any more: shed those that are not.
    if !shed(fams, hs, &mut st, LOOSE_TOL, stats) {
        return None;
    }
    Some(st)
}

fn drive<const D: usize, F: QuotFamily<D>>(
    fams: &[F],
    hs: &Walls<'_, D>,
    x0: [f64; D],
    hint: &[Member],
    stats: &mut PowQuadStats,
    out: &mut Solution<D>,
) -> Result<(), u8> {
    if fams.is_empty()
        || D > MAX_DIM
        || !fams.iter().all(|f| f.in_class())
        || !x0.iter().all(|c| c.is_finite())
    {
        return Err(decline::INPUT);
    }
    let mut st = match start_hinted(fams, hs, x0, hint, stats) {
        Some(st) => st,
        None => {
            // The worst family at x0 alone, at its minimiser (a family without one needs a
            // hint).
            let mut worst = (f64::NEG_INFINITY, 0usize);
            for (i, f) in fams.iter().enumerate() {
                let q = f.value(&x0);
                if q > worst.0 {
                    worst = (q, i);
                }
            }
            let f = &fams[worst.1];
            match f.minimiser() {
                Some(x) => {
                    let l = f.lin_at(&x);
                    if !(l > 0.0) {
                        return Err(decline::INPUT);
                    }
                    let mut st = State {
                        x,
                        t: f.value(&x),
                        n: 1,
                        members: [Member::Wall(0); MAXW],
                        mult: [0.0; MAXW],
                    };
                    st.members[0] = Member::Family(worst.1 as u32);
                    st.mult[0] = 1.0 / l;
                    st
                }
                None => return Err(decline::START),
            }
        }
    };
    let max_changes = fams.len() + hs.len() + EXTRA_CHANGES;
    let mut changes = 0;
    // Loose pivots first (Newton to LOOSE_TOL, violations beyond LOOSE_VIOLATION), then the
    // working set polished to NEWTON_TOL and pivoting resumed at the strict tolerances.
    let mut strict = false;
    loop {
        let vtol = if strict { VIOLATION_TOL } else { LOOSE_VIOLATION };
        let Some(e) = most_violated(fams, hs, &st, vtol) else {
            if strict {
                break;
            }
            strict = true;
            // (A member whose multiplier turns negative at the strict tolerance leaves; the
            // strict scan then checks it holds.)
            if !shed(fams, hs, &mut st, NEWTON_TOL, stats) {
                return Err(decline::POLISH);
            }
            continue;
        };
        changes += 1;
        if changes > max_changes {
            return Err(decline::CHANGES);
        }
        stats.pivots += 1;
        // The pool W + {e}; the first guess of its optimum's working set drops the member
        // the ratio test names when W is full, the halfspaces parallel to an entering
        // family's denominator (its own cell's kernel wall: inactive once the family is, as
        // the family grows without bound towards it), and the member the vertex of the
        // linearisation gives a negative multiplier.
        let mut pool = st;
        pool.members[pool.n] = e;
        pool.mult[pool.n] = 0.0;
        pool.n += 1;
        let mut guess = st;
        if let (true, Member::Family(j)) = (st.n <= CROSS_MEMBERS.min(D), e) {
            match entry_start(fams, &st, &fams[j as usize]) {
                EntryStart::Alone(x, t) => {
                    // The entering family's minimiser holds the others: the pool's optimum.
                    st.x = x;
                    st.t = t;
                    st.n = 1;
                    st.members[0] = e;
                    st.mult[0] = 1.0 / fams[j as usize].lin_at(&x);
                    continue;
                }
                EntryStart::Cross(x, t) => {
                    guess.x = x;
                    guess.t = t;
                }
                EntryStart::None => {}
            }
        }
        if guess.n == D + 1 {
            let k = match leaving(fams, hs, &guess, e) {
                Some(k) => k,
                // No member leaves by the ratio test (the linearisation is poor here): the
                // one of least multiplier, as a guess only (the pool's subsets follow).
                None => (0..guess.n)
                    .min_by(|&a, &b| {
                        scaled_mult(fams, hs, &guess, a).total_cmp(&scaled_mult(fams, hs, &guess, b))
                    })
                    .ok_or(decline::RATIO)?,
            };
            remove(&mut guess, k);
        }
        let grows = matches!(e, Member::Family(i) if fams[i as usize].grows_at_own_wall());
        if let (Member::Family(i), true) = (e, grows) {
            let k = fams[i as usize].lin_grad();
            let kk = dot(k, k);
            let mut j = 0;
            while j < guess.n {
                let par = match guess.members[j] {
                    Member::Wall(w) if hs.quad_at(w).is_none() => {
                        let a = hs.hs[w as usize].a;
                        let ak = dot(a, k);
                        ak < 0.0 && ak * ak >= (1.0 - 1e-12) * dot(a, a) * kk
                    }
                    _ => false,
                };
                if par {
                    remove(&mut guess, j);
                } else {
                    j += 1;
                }
            }
        }
        guess.members[guess.n] = e;
        guess.mult[guess.n] = 0.0;
        guess.n += 1;
        if let Some(k) = predicted_leaving(fams, hs, &guess) {
            remove(&mut guess, k);
        }
        let (tol, vtol) = if strict { (NEWTON_TOL, VIOLATION_TOL) } else { (LOOSE_TOL, LOOSE_VIOLATION) };
        st = settle(fams, hs, &x0, &pool, guess, tol, vtol, stats)?;
    }
    // The certificate: t the level at x, multipliers in q units.
    let mut t = f64::NEG_INFINITY;
    for f in fams {
        t = t.max(f.value(&st.x));
    }
    if !t.is_finite() {
        return Err(decline::NEWTON);
    }
    let mut fam: [(usize, f64); MAXW] = [(0, 0.0); MAXW];
    let mut wal: [(usize, f64); MAXW] = [(0, 0.0); MAXW];
    let (mut nf, mut nw) = (0, 0);
    for k in 0..st.n {
        match st.members[k] {
            Member::Family(i) => {
                fam[nf] = (i as usize, (st.mult[k] * fams[i as usize].lin_at(&st.x)).max(0.0));
                nf += 1;
            }
            Member::Wall(j) => {
                wal[nw] = (j as usize, st.mult[k].max(0.0));
                nw += 1;
            }
        }
    }
    out.x = st.x;
    out.t = t;
    out.pivots = stats.pivots;
    out.basis_calls = stats.pivots + 1;
    out.basis.clear();
    out.lambda.clear();
    out.active_halfspaces.clear();
    out.mu.clear();
    fam[..nf].sort_by_key(|e| e.0);
    wal[..nw].sort_by_key(|e| e.0);
    for &(i, l) in &fam[..nf] {
        out.basis.push(i);
        out.lambda.push(l);
    }
    for &(j, m) in &wal[..nw] {
        out.active_halfspaces.push(j);
        out.mu.push(m);
    }
    out.status = Status::Optimal;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::SplitMix64;
    use crate::qcp::{self, verify, CERTIFICATE_TOL};

    /// A random star of volume-length families about the origin: fixed facets of a perturbed
    /// icosahedron's faces, as the criteria build them (here with generic weights).
    fn random_program(rng: &mut SplitMix64, n: usize) -> (Vec<PowQuad<3>>, Vec<Halfspace<3>>) {
        let mut fams = Vec::new();
        let mut hs = Vec::new();
        while fams.len() < n {
            // a random facet whose plane passes at a positive distance below the origin
            let c = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let nc = dot(c, c).sqrt();
            if nc < 0.2 {
                continue;
            }
            let u = c.map(|v| v / nc);
            let d = rng.uniform(0.3, 1.0);
            // k·x + k0 > 0 on the origin's side: k = −u, k0 = d
            let k = u.map(|v| -v * rng.uniform(0.5, 2.0));
            let kn = dot(k, k).sqrt();
            let k0 = d * kn;
            let m = [u[0] * d, u[1] * d, u[2] * d];
            fams.push(PowQuad {
                w: rng.uniform(0.1, 1.0),
                alpha: 3.0,
                m,
                beta: rng.uniform(0.5, 3.0),
                p: 1.5,
                k,
                k0,
            });
            // kernel: k·x + k0 ≥ margin |k|  ⇔  −k·x ≤ k0 − margin |k|
            hs.push(Halfspace { a: k.map(|v| -v), b: k0 - 1e-3 * kn });
        }
        (fams, hs)
    }

    #[test]
    fn a_restriction_to_an_affine_subspace_is_the_family_on_it() {
        let mut rng = SplitMix64(5);
        for _ in 0..100 {
            let (fams, _) = random_program(&mut rng, 1);
            let f = &fams[0];
            // an orthonormal pair and a point
            let a = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let a = a.map(|v| v / dot(a, a).sqrt());
            let b0 = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let ab = dot(a, b0);
            let b = [b0[0] - ab * a[0], b0[1] - ab * a[1], b0[2] - ab * a[2]];
            let b = b.map(|v| v / dot(b, b).sqrt());
            let p0 = [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
            let r = f.on_affine(&p0, &[a, b]);
            for _ in 0..10 {
                let s = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)];
                let x = [0, 1, 2].map(|i| p0[i] + s[0] * a[i] + s[1] * b[i]);
                let (u, v) = (f.value(&x), r.value(&s));
                assert!(u == v || (u - v).abs() <= 1e-12 * (1.0 + u.abs()), "{u} against {v}");
            }
        }
    }

    #[test]
    fn the_closed_form_minimiser_is_stationary() {
        let mut rng = SplitMix64(7);
        for _ in 0..200 {
            let (fams, _) = random_program(&mut rng, 1);
            let f = &fams[0];
            let x = f.min_point();
            assert!(f.lin(&x) > 0.0);
            let (q, g) = f.value_grad(&x);
            let gn = dot(g, g).sqrt();
            assert!(gn <= 1e-9 * (1.0 + q), "gradient {gn} at the minimiser");
            // and no sampled point nearby is lower
            for _ in 0..20 {
                let y = [
                    x[0] + rng.uniform(-0.05, 0.05),
                    x[1] + rng.uniform(-0.05, 0.05),
                    x[2] + rng.uniform(-0.05, 0.05),
                ];
                assert!(f.value(&y) >= q - 1e-12);
            }
        }
    }

    /// A solve with a quadratic bound is the global optimum over the halfspaces and the
    /// bound: its certificate, with the bound's tangent halfspace at the optimum in its place,
    /// verifies (an optimum of a superset of the feasible set, itself feasible), and no
    /// sampled feasible point is lower. Ellipsoids, flat ones (a slab: A of rank 1) and
    /// cylinders (rank 2) about points near x0.
    #[test]
    fn bounded_solves_are_global_optima_certified_by_the_tangent_halfspace() {
        let mut rng = SplitMix64(13);
        let mut ws = PowQuadWorkspace::default();
        let (mut accepted, mut active, mut total) = (0, 0, 0);
        for trial in 0..300 {
            let (fams, hs) = random_program(&mut rng, 6 + trial % 24);
            // A = Σ u uᵀ over `rank` random directions, the centre p near 0, q(0) < 0.
            let rank = 1 + trial % 3;
            let mut a = [[0.0; 3]; 3];
            for _ in 0..rank {
                let u = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
                for i in 0..3 {
                    for j in 0..3 {
                        a[i][j] += u[i] * u[j];
                    }
                }
            }
            let p = [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)];
            let ap: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| a[i][j] * p[j]).sum());
            let r2 = dot(p, ap) + rng.uniform(0.001, 0.05);
            // Q(x) = (x − p)ᵀ A (x − p) = xᵀAx − 2 (Ap)ᵀx + pᵀAp ≤ r2
            let quad = QuadBound { a, b: ap, c: dot(p, ap), level: r2 };
            let x0 = [0.0; 3];
            let mut out = Solution::empty(x0);
            total += 1;
            if !solve_powquad_bounded_into(&mut ws, &fams, &hs, &quad, x0, &[], &mut out) {
                continue;
            }
            accepted += 1;
            let nk = hs.len();
            let mut with_tangent = hs.clone();
            if let Some(k) = out.active_halfspaces.iter().position(|&j| j == nk) {
                active += 1;
                assert!(quad.value(&out.x).abs() <= 1e-8, "on the bound: q = {}", quad.value(&out.x));
                let (h, scale) = tangent_of_bound(&quad, &out.x).unwrap();
                with_tangent.push(h);
                out.mu[k] *= scale;
            } else {
                assert!(quad.value(&out.x) <= 1e-10);
            }
            verify(&fams, &with_tangent, &out, CERTIFICATE_TOL).unwrap();
            // No feasible sample below t (the bound and the halfspaces held).
            for _ in 0..400 {
                let d = rng.uniform(0.0, 1.0).powi(3);
                let y = [rng.uniform(-d, d), rng.uniform(-d, d), rng.uniform(-d, d)];
                let y = [out.x[0] + y[0], out.x[1] + y[1], out.x[2] + y[2]];
                if quad.value(&y) <= 0.0 && hs.iter().all(|h| h.violation(&y) <= 0.0) {
                    let m = fams.iter().map(|f| f.value(&y)).fold(f64::NEG_INFINITY, f64::max);
                    assert!(m >= out.t - 1e-9 * (1.0 + out.t.abs()), "sample {m} below {}", out.t);
                }
            }
        }
        eprintln!("bounded: accepted {accepted} of {total}, the bound active in {active}");
        assert!(accepted * 100 >= total * 90, "accepted {accepted} of {total}");
        assert!(active * 3 >= accepted, "the bound active in {active} of {accepted}");
    }

    #[test]
    fn accepted_solves_are_certified_and_match_the_general_driver() {
        let mut rng = SplitMix64(11);
        let mut ws = PowQuadWorkspace::default();
        let (mut accepted, mut total, mut hinted_at_once) = (0, 0, 0);
        let mut reasons = [0usize; 8];
        for trial in 0..300 {
            let (fams, hs) = random_program(&mut rng, 6 + trial % 30);
            let x0 = [0.0; 3];
            let mut out = Solution::empty(x0);
            total += 1;
            let general = qcp::solve(&fams, &hs, x0, &Default::default());
            let ok = solve_powquad_into(&mut ws, &fams, &hs, x0, &[], &mut out);
            reasons[ws.stats.declined as usize] += 1;
            if ok {
                accepted += 1;
                verify(&fams, &hs, &out, CERTIFICATE_TOL).unwrap();
                assert_eq!(general.status, Status::Optimal);
                assert!(
                    (out.t - general.t).abs() <= 1e-9 * (1.0 + general.t.abs()),
                    "{} vs {}",
                    out.t,
                    general.t
                );
                // the hint of the solve's own support settles at once
                let mut hint = Vec::new();
                hint.extend(out.basis.iter().map(|&i| Member::Family(i as u32)));
                hint.extend(out.active_halfspaces.iter().map(|&j| Member::Wall(j as u32)));
                let mut again = Solution::empty(x0);
                assert!(solve_powquad_into(&mut ws, &fams, &hs, x0, &hint, &mut again));
                hinted_at_once += (ws.stats.pivots == 0) as usize;
                assert!((again.t - out.t).abs() <= 1e-10 * (1.0 + out.t.abs()));
            }
        }
        eprintln!("accepted {accepted} of {total}, {hinted_at_once} settled by their hint at once; by reason {reasons:?}");
        assert!(accepted * 100 >= total * 95, "accepted {accepted} of {total}");
        assert!(
            hinted_at_once * 100 >= accepted * 95,
            "{hinted_at_once} of {accepted} settled by their hint"
        );
    }
}
