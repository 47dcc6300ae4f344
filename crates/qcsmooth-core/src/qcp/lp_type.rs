//! LP-type drivers (paper, section 2; Lemma 2: combinatorial dimension d+1).
//!
//! Both drivers keep a verified basis B and its optimum (x_B, t_B), look for a family violated
//! at x_B (q_j(x_B) > t_B + VIOLATION_TOL (1 + |t_B|); members of B are not tested), and
//! replace B by a basis of B + {j} computed by [`super::basis`]:
//!
//! - [`solve`] pivots on the *most* violated family (farthest first, ties to the lower id),
//!   starting from the worst family at x0 alone;
//! - [`solve_reference`] scans a seeded random permutation and pivots on the *first* violator,
//!   which it then moves to the front of the list (Welzl's move-to-front heuristic), starting
//!   from the first family of the permutation.
//!
//! A pivot is accepted when t strictly rises (t' > t + PIVOT_TOL (1 + |t|)). A pivot with t
//! level within LEVEL_TOL (1 + |t|) is a tie move (the optimal set of B is not a single point and
//! the violator cuts it; the tie-break moves along it) and is accepted too, at most `2 n + 8`
//! times in a row; every other outcome ends the solve with status `Approximate` and the best
//! verified feasible point met.
//!
//! **Bounding box** (the classic device of Seidel's LP, and the paper's bounding ball of
//! section 3): subproblems of a few families are often unbounded or have their optimum at an
//! extreme place (the cotangent of the angle at the moving apex decreases without bound towards
//! the opposite edge; a fixed-vertex angle alone is optimal at a kernel vertex). All subproblems
//! therefore live in the box |x_i - x0_i| <= r, first inside the ball inscribed in the
//! halfspaces at x0 (half of it: `BOX_START`), so that early bases sit near x0 where Newton
//! warm starts are good, or as wide as the caller's `SolveOptions::first_box`. When the final
//! basis leans on the box the box doubles and pivoting resumes from that basis (phases); when it
//! leans on the floor (the optimum may lie lower) the floor drops. The answer of the last phase
//! does not involve either: its certificate is the caller's problem's.
//!
//! A basis computation that fails even in its fallback (the subproblem's infimum may be
//! approached only at the edge of a family's domain, without a KKT point) is retried with the
//! family most violated where the fallback ended (at most `MAX_AUGMENT` times).

use super::basis::{compute_basis, inside, Cand, Problem, Workspace, FLOOR, MAXB};
use super::certificate::{Solution, Status};
use super::{Family, Halfspace, DEFAULT_SEED, FLOOR_SPAN, MAX_DIM, PIVOT_TOL, VIOLATION_TOL};

/// Options of the LP-type drivers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Seed of the reference driver's random permutation.
    pub seed: u64,
    /// A known lower bound of the optimal level (e.g. 0 for cotangents of angles of at most 90
    /// degrees); subproblems never go below it. `-inf`: automatic
    /// (`max_i q_i(x0) - FLOOR_SPAN (1 + |max_i q_i(x0)|)`). A floor that binds at the end is
    /// lowered, so a wrong bound costs time, not correctness.
    pub t_floor: f64,
    /// Maximum number of pivots.
    pub max_pivots: usize,
    /// How many of the leading halfspaces size the first bounding box (the walls that keep x
    /// inside the families' domains: a star's kernel); the others (e.g. cuts of a convex
    /// constraint, which may pass close to x0) only constrain. `usize::MAX`: all of them.
    pub box_walls: usize,
    /// A lower bound of the first bounding box's half-width (0: the automatic size alone): a
    /// caller that knows roughly how far the optimum may lie (a star's link centroid) saves the
    /// box's doublings.
    pub first_box: f64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            seed: DEFAULT_SEED,
            t_floor: f64::NEG_INFINITY,
            max_pivots: 1000,
            box_walls: usize::MAX,
            first_box: 0.0,
        }
    }
}

/// Pivot rule of a driver.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Rule {
    Farthest,
    MoveToFront,
}

/// Production driver: deterministic farthest-first pivoting from the worst family at x0.
///
/// `families`: the level functions (one common unit of t; value +inf outside the domain);
/// `halfspaces`: constant constraints a . x <= b (the kernel of the star), strictly feasible;
/// `x0`: a point strictly inside them (the vertex's current position), also the reference of
/// the tie-break. Returns the optimum with its certificate (see [`super::verify`]).
pub fn solve<const D: usize, F: Family<D>>(
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &SolveOptions,
) -> Solution<D> {
    let mut ws = Workspace::new();
    let mut sol = Solution::empty(x0);
    drive(&mut ws, families, halfspaces, x0, opts, Rule::Farthest, &mut sol);
    sol
}

/// [`solve`] with a reusable workspace and output (no heap allocation once both are warm).
pub fn solve_into<const D: usize, F: Family<D>>(
    ws: &mut Workspace<D>,
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &SolveOptions,
    out: &mut Solution<D>,
) {
    drive(ws, families, halfspaces, x0, opts, Rule::Farthest, out);
}

/// Reference driver: seeded randomised incremental pivoting (first violator in a random
/// order, move-to-front) over the same basis computation. Deterministic for a given seed.
pub fn solve_reference<const D: usize, F: Family<D>>(
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &SolveOptions,
) -> Solution<D> {
    let mut ws = Workspace::new();
    let mut sol = Solution::empty(x0);
    drive(&mut ws, families, halfspaces, x0, opts, Rule::MoveToFront, &mut sol);
    sol
}

/// [`solve_reference`] with a reusable workspace and output (no heap allocation once both are
/// warm).
pub fn solve_reference_into<const D: usize, F: Family<D>>(
    ws: &mut Workspace<D>,
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &SolveOptions,
    out: &mut Solution<D>,
) {
    drive(ws, families, halfspaces, x0, opts, Rule::MoveToFront, out);
}

fn finish_approx<const D: usize>(best: ([f64; D], f64), out: &mut Solution<D>) {
    out.status = Status::Approximate;
    out.x = best.0;
    out.t = best.1;
}

/// max_i q_i(x) (NaN counts as +inf) and its argmax.
fn level<const D: usize, F: Family<D>>(families: &[F], x: &[f64; D]) -> (f64, usize) {
    let mut m = f64::NEG_INFINITY;
    let mut a = 0;
    for (i, f) in families.iter().enumerate() {
        let q = f.value(x);
        let q = if q.is_nan() { f64::INFINITY } else { q };
        if q > m {
            m = q;
            a = i;
        }
    }
    (m, a)
}

/// How many times a floor that binds at the end is lowered before giving up.
const MAX_FLOOR_DROPS: usize = 12;
/// How many times the bounding box grows before giving up (unbounded program).
const MAX_BOX_GROWTHS: usize = 48;
/// Families added to a failed basis computation (see [`drive`]).
const MAX_AUGMENT: usize = 2;
/// Half-width of the first bounding box relative to the largest one inside the halfspaces at
/// x0 (small: the first bases stay near x0, where warm starts are good).
const BOX_START: f64 = 0.5;
/// Growth factor of the bounding box.
const BOX_GROWTH: f64 = 2.0;

/// Writes the faces of the box |x_i - x0_i| <= r after the caller's halfspaces.
fn set_box<const D: usize>(hs: &mut Vec<Halfspace<D>>, nuser: usize, x0: &[f64; D], r: f64) {
    hs.truncate(nuser);
    for i in 0..D {
        let mut a = [0.0; D];
        a[i] = 1.0;
        hs.push(Halfspace { a, b: x0[i] + r });
        a[i] = -1.0;
        hs.push(Halfspace { a, b: r - x0[i] });
    }
}

fn drive<const D: usize, F: Family<D>>(
    ws: &mut Workspace<D>,
    families: &[F],
    halfspaces: &[Halfspace<D>],
    x0: [f64; D],
    opts: &SolveOptions,
    rule: Rule,
    out: &mut Solution<D>,
) {
    out.reset(x0);
    let n = families.len();
    let (t0, w) = level(families, &x0);
    out.t = t0;
    if n == 0 || D > MAX_DIM || !t0.is_finite() || !inside(halfspaces, &x0) {
        if n == 0 {
            out.t = f64::NEG_INFINITY;
        }
        return;
    }
    let mut floor = if opts.t_floor.is_finite() && opts.t_floor < t0 {
        opts.t_floor
    } else {
        t0 - FLOOR_SPAN * (1.0 + t0.abs())
    };
    // bounding box: inside the ball inscribed in the halfspaces at x0, so that no wall (and no
    // domain boundary) lies in the first box
    let nuser = halfspaces.len();
    let mut rk = f64::INFINITY;
    for h in &halfspaces[..opts.box_walls.min(nuser)] {
        let na = crate::geom::norm(h.a);
        if na > 0.0 {
            rk = rk.min(-h.violation(&x0) / na);
        }
    }
    let mut radius = BOX_START * (rk / (D as f64).sqrt()).min(1.0);
    if !(radius > 0.0) {
        radius = 1.0;
    }
    if opts.first_box > radius && opts.first_box.is_finite() {
        radius = opts.first_box;
    }
    ws.hs.clear();
    ws.hs.extend_from_slice(halfspaces);
    set_box(&mut ws.hs, nuser, &x0, radius);
    let Workspace { order, hs: hs_all, desc, .. } = ws;

    let mut best = (x0, t0);
    let mut calls = 0usize;
    let start = match rule {
        Rule::Farthest => w,
        Rule::MoveToFront => {
            order.clear();
            order.extend(0..n);
            let mut rng = crate::geom::SplitMix64(opts.seed);
            for i in (1..n).rev() {
                let j = rng.below(i + 1);
                order.swap(i, j);
            }
            order[0]
        }
    };
    let first = {
        let p = Problem { fams: families, hs: hs_all, x0, floor };
        compute_basis(&p, desc, &[start], Some(start), None, &[], x0, &mut calls)
    };
    let mut cur: Cand<D> = match first {
        Ok(c) => c,
        Err(pt) => {
            consider(families, pt, &mut best);
            out.basis_calls = calls;
            finish_approx(best, out);
            return;
        }
    };
    let mut pivots = 0usize;
    let mut level_run = 0usize;
    let mut drops = 0usize;
    let mut growths = 0usize;
    let max_level = 2 * n + 8;
    loop {
        // violation scan at the basis optimum
        let lim = cur.t + VIOLATION_TOL * (1.0 + cur.t.abs());
        let mut obj = f64::NEG_INFINITY;
        let mut jv = usize::MAX;
        let mut worst = lim;
        let mut bad = false;
        for pos in 0..n {
            let i = if rule == Rule::MoveToFront { order[pos] } else { pos };
            let q = families[i].value(&cur.x);
            if q.is_nan() {
                bad = true;
            }
            obj = obj.max(q);
            if q > worst && !cur.fams().contains(&i) {
                match rule {
                    Rule::Farthest => {
                        worst = q;
                        jv = i;
                    }
                    Rule::MoveToFront => {
                        if jv == usize::MAX {
                            jv = i;
                        }
                    }
                }
            }
        }
        if bad {
            obj = f64::INFINITY;
        }
        if obj < best.1 && inside(halfspaces, &cur.x) {
            best = (cur.x, obj);
        }
        if jv == usize::MAX {
            // no violator: optimal unless the floor or the box binds
            let on_box = cur.lins().iter().any(|&id| id >= nuser && id != FLOOR);
            let on_floor = cur.has_floor();
            if on_box || on_floor {
                if on_box {
                    growths += 1;
                    if growths > MAX_BOX_GROWTHS {
                        break;
                    }
                    radius *= BOX_GROWTH;
                    set_box(hs_all, nuser, &x0, radius);
                }
                if on_floor {
                    drops += 1;
                    if drops > MAX_FLOOR_DROPS {
                        break;
                    }
                    floor = cur.t - FLOOR_SPAN * (1.0 + cur.t.abs()) * 4f64.powi(drops as i32);
                }
                let set = cur;
                let p = Problem { fams: families, hs: hs_all, x0, floor };
                let mut keep = [0usize; MAXB];
                let mut nk = 0;
                for &id in set.lins() {
                    if id < nuser {
                        keep[nk] = id;
                        nk += 1;
                    }
                }
                match compute_basis(&p, desc, set.fams(), None, None, &keep[..nk], set.x, &mut calls) {
                    Ok(c) => {
                        cur = c;
                        level_run = 0;
                        continue;
                    }
                    Err(pt) => {
                        consider(families, pt, &mut best);
                        break;
                    }
                }
            }
            out.status = Status::Optimal;
            out.x = cur.x;
            out.t = obj;
            let nf = cur.nf;
            let mut ord = [0usize; MAXB];
            for (k, o) in ord[..nf].iter_mut().enumerate() {
                *o = k;
            }
            ord[..nf].sort_by_key(|&k| cur.f[k]);
            for &k in &ord[..nf] {
                out.basis.push(cur.f[k]);
                out.lambda.push(cur.lq[k]);
            }
            let nh = cur.nh;
            for (k, o) in ord[..nh].iter_mut().enumerate() {
                *o = k;
            }
            ord[..nh].sort_by_key(|&k| cur.h[k]);
            for &k in &ord[..nh] {
                out.active_halfspaces.push(cur.h[k]);
                out.mu.push(cur.mu[k]);
            }
            out.pivots = pivots;
            out.basis_calls = calls;
            return;
        }
        if pivots >= opts.max_pivots {
            break;
        }
        let mut cset = [0usize; MAXB + 1 + MAX_AUGMENT];
        let mut nc = cur.nf + 1;
        cset[..cur.nf].copy_from_slice(cur.fams());
        cset[cur.nf] = jv;
        let p = Problem { fams: families, hs: hs_all, x0, floor };
        let mut res = compute_basis(&p, desc, &cset[..nc], Some(jv), Some(&cur), &[], cur.x, &mut calls);
        // a subproblem whose infimum is only approached at a domain boundary has no KKT point:
        // add the family most violated where the fallback ended and retry
        while nc < cur.nf + 1 + MAX_AUGMENT {
            let Err(Some(xf)) = res else { break };
            consider(families, Some(xf), &mut best);
            let mut ja = usize::MAX;
            let mut qa = f64::NEG_INFINITY;
            for (i, f) in families.iter().enumerate() {
                let q = f.value(&xf);
                let q = if q.is_nan() { f64::INFINITY } else { q };
                if q > qa && !cset[..nc].contains(&i) {
                    qa = q;
                    ja = i;
                }
            }
            if ja == usize::MAX {
                break;
            }
            cset[nc] = ja;
            nc += 1;
            res = compute_basis(&p, desc, &cset[..nc], Some(jv), Some(&cur), &[], cur.x, &mut calls);
        }
        match res {
            Ok(c) => {
                if c.t > cur.t + PIVOT_TOL * (1.0 + cur.t.abs()) {
                    level_run = 0;
                } else {
                    level_run += 1;
                    if level_run > max_level {
                        break;
                    }
                }
                cur = c;
                pivots += 1;
                if rule == Rule::MoveToFront {
                    if let Some(pos) = order.iter().position(|&i| i == jv) {
                        order[..=pos].rotate_right(1);
                    }
                }
            }
            Err(pt) => {
                consider(families, pt, &mut best);
                break;
            }
        }
    }
    out.pivots = pivots;
    out.basis_calls = calls;
    finish_approx(best, out);
}

/// Updates the best verified feasible point with a fallback point, if any.
fn consider<const D: usize, F: Family<D>>(families: &[F], pt: Option<[f64; D]>, best: &mut ([f64; D], f64)) {
    if let Some(x) = pt {
        let (m, _) = level(families, &x);
        if m < best.1 {
            *best = (x, m);
        }
    }
}
