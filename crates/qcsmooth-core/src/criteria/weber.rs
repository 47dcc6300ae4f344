//! `min-total-edge-length`: the Weber problem of one vertex with the star's kernel as
//! constraints (issue 27, item 4).
//!
//! For a free interior vertex v with link vertices p_1, …, p_n (its mesh neighbours), minimise
//! f(x) = Σ_i |x − p_i| over the star's kernel shrunk by [`KERNEL_MARGIN`] — the same
//! halfspaces a_j·x ≤ b_j the other criteria build
//! ([`crate::criteria::planar::program::star_kernel_into`],
//! [`crate::criteria::spatial::program::simplex_star_program_terms_into`] with no terms).
//!
//! # Why a separate solver
//!
//! f is a *sum* of distances: convex, but not a maximum of quasi-convex pieces, so it is no
//! LP-type program and cannot be mixed with the max-type criteria (a weighted maximum of a sum
//! and maxima would mean nothing; [`crate::criteria::Spec::parse`] refuses the mixture). Being
//! convex over a convex set, its every local minimum is global.
//!
//! # Method
//!
//! Newton's method on the logarithmic barrier t f(x) − Σ_j log(b_j − a_j·x) along the
//! central path (t multiplied by [`T_STEP`] until the duality gap m / t is below
//! [`GAP_TOL`] in local units), with a backtracking line search that never leaves the open
//! kernel. The Hessian of f is Σ (I − u_i u_iᵀ) / |x − p_i|, u_i = (x − p_i) / |x − p_i|. A
//! strictly feasible start comes from a phase-1 barrier on (x, s) maximising the common slack
//! s; a kernel with no interior (possible only when the current position pins a margin to
//! zero) leaves the vertex where it is.
//!
//! Differentiability: f is not differentiable at a link vertex p_i. Every link vertex lies on
//! the fixed facet of a cell of the star, which the shrunk kernel keeps at a distance of at
//! least the margin δ > 0, so p_i is outside the shrunk kernel and f is smooth (analytic) on
//! it; the line search also rejects any point within 1e-300 of a p_i, which covers the
//! degenerate input whose margin is zero.
//!
//! # Certificate
//!
//! At the returned x, with slacks s_j = b_j − a_j·x, the central path gives multipliers
//! μ_j = 1 / (t s_j) ≥ 0 with ∇f(x) + Σ μ_j a_j ≈ 0, where ∇f(x) = Σ u_i, i.e.
//! −Σ u_i = Σ μ_j a_j (the active halfspaces carry the multipliers that matter; inactive ones
//! get μ_j ≈ 1/(t s_j) → 0 and are reported as zero). [`verify`] checks it independently of
//! the solve: feasibility, μ ≥ 0 and the Lagrangian lower bound that convexity gives for any
//! μ ≥ 0 and any feasible y,
//!
//! f(y) ≥ f(x) + ∇f(x)·(y − x) ≥ f(x) − Σ μ_j s_j − |r| R,
//!
//! with r = ∇f(x) + Σ μ_j a_j the stationarity residual and R = max_i |p_i − x| a bound of
//! |y − x| over the kernel (which lies in the star, inside the ball about x through its
//! farthest link vertex). The certificate holds when that lower bound is within
//! [`CERT_TOL`] (relative) of f(x).
//!
//! # Mesh-level meaning
//!
//! Moving v changes only the edges at v, so a move that lowers Σ_i |v − p_i| lowers the mesh's
//! total edge length by the same amount. A move is accepted when that sum strictly decreases
//! (computed in mesh coordinates) and every cell of the star stays valid by exact predicates.
//! Only free interior vertices are placed (boundary vertices stay: their stars are open and
//! the kernel alone does not bound the program).

#[cfg(doc)]
use crate::criteria::placement::KERNEL_MARGIN;
use crate::criteria::planar::program::{star_kernel_into, StarProgram};
use crate::criteria::spatial::program::{simplex_star_program_terms_into, SimplexProgram};
use crate::criteria::Spec;
use crate::geom::vec::solve_dense;
use crate::mesh::validity::{cell_validity_moved, Validity};
use crate::mesh::Mesh;
use crate::qcp::{Halfspace, MAX_DIM};
use crate::Result;
use smallvec::SmallVec;

/// A list of at most [`MAX_DIM`] entries (a certificate's active set), stored inline.
pub type Active<T> = SmallVec<[T; MAX_DIM]>;

/// Factor by which the barrier parameter grows between centerings.
pub const T_STEP: f64 = 16.0;
/// Duality gap m / t (local units, i.e. relative to the vertex's length scale) at which the
/// barrier path stops.
pub const GAP_TOL: f64 = 1e-10;
/// Relative tolerance of the certificate's lower bound (see [`verify`]).
pub const CERT_TOL: f64 = 1e-9;
/// Slack (local units) below which a halfspace counts as active in the certificate.
pub const ACTIVE_TOL: f64 = 1e-6;
/// Violation (local units) of a kernel halfspace that [`verify`] tolerates at a point solved
/// onto it (rounding of the KKT solve); the mesh-level acceptance decides validity exactly.
pub const FEAS_TOL: f64 = 1e-12;
/// Newton iterations per centering, at most.
const MAX_NEWTON: usize = 60;

/// The optimum of one Weber program with its optimality certificate (local frame).
#[derive(Clone, Debug, PartialEq)]
pub struct WeberSolution<const D: usize> {
    /// The minimiser.
    pub x: [f64; D],
    /// f(x) = Σ |x − p_i|.
    pub value: f64,
    /// Indices of the active kernel halfspaces (slack below [`ACTIVE_TOL`]; at most D).
    pub active: Active<usize>,
    /// Their multipliers μ_j ≥ 0, in the order of `active`.
    pub mu: Active<f64>,
    /// |∇f(x) + Σ μ_j a_j| over the active set.
    pub residual: f64,
    /// The certified lower bound of f over the kernel (see the module docs).
    pub lower_bound: f64,
}

/// f(x) = Σ_i |x − p_i|.
pub fn total_length<const D: usize>(x: &[f64; D], links: &[[f64; D]]) -> f64 {
    links.iter().map(|p| dist(x, p)).sum()
}

/// ∇f(x) = Σ_i (x − p_i) / |x − p_i| (`None` at a link vertex, where f has no gradient).
pub fn gradient<const D: usize>(x: &[f64; D], links: &[[f64; D]]) -> Option<[f64; D]> {
    let mut g = [0.0; D];
    for p in links {
        let r = dist(x, p);
        if !(r > 1e-300) {
            return None;
        }
        for k in 0..D {
            g[k] += (x[k] - p[k]) / r;
        }
    }
    Some(g)
}

fn dist<const D: usize>(x: &[f64; D], p: &[f64; D]) -> f64 {
    (0..D).map(|k| (x[k] - p[k]) * (x[k] - p[k])).sum::<f64>().sqrt()
}

fn slack<const D: usize>(h: &Halfspace<D>, x: &[f64]) -> f64 {
    h.b - (0..D).map(|k| h.a[k] * x[k]).sum::<f64>()
}

/// Largest number of unknowns of the Newton solves (D, or D + 1 in phase 1).
const NMAX: usize = MAX_DIM + 1;

/// A function's value, gradient and Hessian (row-major, stride n) at a point, in fixed
/// storage (no allocation per evaluation).
type Eval = (f64, [f64; NMAX], [f64; NMAX * NMAX]);

/// Damped Newton on a smooth convex function of the first `n` coordinates of `x`, given by
/// `eval(x)` → (value, gradient, Hessian), `None` outside its domain; stops when half the
/// squared Newton decrement is below `tol`.
/// `max_step(x, d)` bounds the step along d that stays in the domain (+inf: no bound known):
/// the line search starts below it instead of halving its way in from outside.
fn newton(
    x: &mut [f64; NMAX],
    n: usize,
    tol: f64,
    eval: &dyn Fn(&[f64]) -> Option<Eval>,
    max_step: &dyn Fn(&[f64], &[f64]) -> f64,
) -> bool {
    let Some((mut fx, mut g, mut h)) = eval(&x[..n]) else { return false };
    for _ in 0..MAX_NEWTON {
        let mut step = [0.0; NMAX];
        for i in 0..n {
            step[i] = -g[i];
        }
        let mut hh = h;
        if solve_dense(&mut hh[..n * n], &mut step[..n], n).is_none() {
            return false;
        }
        let dec: f64 = -(0..n).map(|i| g[i] * step[i]).sum::<f64>();
        // (below a few ulps of the value, no decrease is representable)
        if !(dec >= 0.0) || dec * 0.5 <= tol.max(4.0 * f64::EPSILON * fx.abs()) {
            return dec.is_finite();
        }
        let mut a = (0.99 * max_step(&x[..n], &step[..n])).min(1.0);
        if !(a > 0.0) {
            a = 1.0;
        }
        let mut done = false;
        for _ in 0..60 {
            let mut y = [0.0; NMAX];
            for i in 0..n {
                y[i] = x[i] + a * step[i];
            }
            if let Some((fy, gy, hy)) = eval(&y[..n]) {
                if fy <= fx - 0.25 * a * dec {
                    *x = y;
                    fx = fy;
                    g = gy;
                    h = hy;
                    done = true;
                    break;
                }
            }
            a *= 0.5;
        }
        if !done {
            // No decrease representable: at the minimum up to rounding.
            return true;
        }
    }
    true
}

/// A strictly interior point of the kernel (phase 1: maximise the common slack s of
/// a_j·x + s |a_j| ≤ b_j, s ≤ 1, by a barrier path from `start`); `None` when the kernel has
/// no interior.
fn interior_point<const D: usize>(
    kernel: &[Halfspace<D>],
    start: [f64; D],
    norms: &mut Vec<f64>,
) -> Option<[f64; D]> {
    norms.clear();
    norms.extend(kernel.iter().map(|h| (0..D).map(|k| h.a[k] * h.a[k]).sum::<f64>().sqrt()));
    let norms = &norms[..];
    let s_of =
        |x: &[f64]| kernel.iter().zip(norms).map(|(h, &l)| slack(h, x) / l).fold(f64::INFINITY, f64::min);
    let s0 = s_of(&start);
    if s0 > 1e-9 {
        return Some(start);
    }
    let mut z = [0.0; NMAX];
    z[..D].copy_from_slice(&start);
    z[D] = s0 - 1.0;
    let mut t = 1.0;
    for _ in 0..40 {
        let eval = |z: &[f64]| -> Option<Eval> {
            let n = D + 1;
            let s = z[D];
            let mut val = -t * s;
            let mut g = [0.0; NMAX];
            g[D] = -t;
            let mut hs = [0.0; NMAX * NMAX];
            let mut add = |c: &[f64], sl: f64, val: &mut f64| -> bool {
                if !(sl > 0.0) {
                    return false;
                }
                *val -= sl.ln();
                for i in 0..n {
                    g[i] += c[i] / sl;
                    for j in 0..n {
                        hs[i * n + j] += c[i] * c[j] / (sl * sl);
                    }
                }
                true
            };
            for (h, &l) in kernel.iter().zip(norms) {
                let mut c = [0.0; 8];
                c[..D].copy_from_slice(&h.a);
                c[D] = l;
                let sl = slack(h, z) - s * l;
                if !add(&c[..n], sl, &mut val) {
                    return None;
                }
            }
            let mut c = [0.0; 8];
            c[D] = 1.0;
            if !add(&c[..n], 1.0 - s, &mut val) {
                return None;
            }
            Some((val, g, hs))
        };
        if !newton(&mut z, D + 1, 1e-12, &eval, &|_, _| f64::INFINITY) {
            return None;
        }
        let mut x = [0.0; D];
        x.copy_from_slice(&z[..D]);
        if s_of(&x) > 1e-12 {
            return Some(x);
        }
        if (kernel.len() + 1) as f64 / t < 1e-14 {
            return None;
        }
        t *= T_STEP;
    }
    None
}

/// Minimises Σ |x − p_i| over the halfspaces `kernel` (a_j·x ≤ b_j), from `start`, and
/// certifies the optimum ([`verify`] is run; `None` when the kernel has no interior, the
/// solve fails or the certificate does not hold).
pub fn solve<const D: usize>(
    links: &[[f64; D]],
    kernel: &[Halfspace<D>],
    start: [f64; D],
) -> Option<WeberSolution<D>> {
    solve_in(links, kernel, start, &mut Vec::new())
}

/// [`solve`] with a scratch vector (of the kernel's size) that callers may reuse.
fn solve_in<const D: usize>(
    links: &[[f64; D]],
    kernel: &[Halfspace<D>],
    start: [f64; D],
    scratch: &mut Vec<f64>,
) -> Option<WeberSolution<D>> {
    if links.is_empty() || kernel.is_empty() {
        return None;
    }
    let x0 = interior_point(kernel, start, scratch)?;
    let mut x = [0.0; NMAX];
    x[..D].copy_from_slice(&x0);
    let m = kernel.len() as f64;
    let mut t = 1.0;
    loop {
        let eval = |y: &[f64]| -> Option<Eval> {
            let mut val = 0.0;
            let mut g = [0.0; NMAX];
            let mut hs = [0.0; NMAX * NMAX];
            for p in links {
                let mut d = [0.0; D];
                let mut r2 = 0.0;
                for k in 0..D {
                    d[k] = y[k] - p[k];
                    r2 += d[k] * d[k];
                }
                let r = r2.sqrt();
                if !(r > 1e-300) {
                    return None;
                }
                val += t * r;
                for i in 0..D {
                    let ui = d[i] / r;
                    g[i] += t * ui;
                    for j in 0..D {
                        let uj = d[j] / r;
                        hs[i * D + j] += t * ((i == j) as u8 as f64 - ui * uj) / r;
                    }
                }
            }
            for h in kernel {
                let sl = slack(h, y);
                if !(sl > 0.0) {
                    return None;
                }
                val -= sl.ln();
                for i in 0..D {
                    g[i] += h.a[i] / sl;
                    for j in 0..D {
                        hs[i * D + j] += h.a[i] * h.a[j] / (sl * sl);
                    }
                }
            }
            Some((val, g, hs))
        };
        // (the largest step along d inside every halfspace: slack / (a·d) over those it nears)
        let to_wall = |y: &[f64], d: &[f64]| {
            kernel.iter().fold(f64::INFINITY, |m, h| {
                let ad: f64 = (0..D).map(|k| h.a[k] * d[k]).sum();
                if ad > 0.0 {
                    m.min(slack(h, y) / ad)
                } else {
                    m
                }
            })
        };
        if !newton(&mut x, D, 1e-14, &eval, &to_wall) {
            return None;
        }
        if m / t < GAP_TOL {
            break;
        }
        t *= T_STEP;
    }
    let mut xs = [0.0; D];
    xs.copy_from_slice(&x[..D]);
    // Crossover: the active set of the barrier point (slack below ACTIVE_TOL, at most D of
    // them, smallest first) and Newton on its KKT system give the optimum to rounding and
    // exact multipliers; the barrier point's own multipliers 1/(t s_j) are the fallback.
    let mut order: SmallVec<[(f64, usize); 16]> =
        kernel.iter().enumerate().map(|(j, h)| (slack(h, &xs), j)).filter(|(s, _)| *s < ACTIVE_TOL).collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    order.truncate(D);
    let mut active: Active<usize> = order.iter().map(|&(_, j)| j).collect();
    active.sort_unstable();
    let barrier_mu: Active<f64> = active.iter().map(|&j| 1.0 / (t * slack(&kernel[j], &xs))).collect();
    if let Some((xp, mp)) = kkt_polish(links, kernel, xs, &active, &barrier_mu) {
        if let Some(sol) = certify(links, kernel, xp, active.clone(), mp) {
            if verify(links, kernel, &sol) {
                return Some(sol);
            }
        }
    }
    let sol = certify(links, kernel, xs, active, barrier_mu)?;
    verify(links, kernel, &sol).then_some(sol)
}

/// Newton on the KKT system of min f subject to a_j·x = b_j (j in `active`): the optimum and
/// its multipliers, when it converges with every μ_j ≥ 0 and x inside every other halfspace.
fn kkt_polish<const D: usize>(
    links: &[[f64; D]],
    kernel: &[Halfspace<D>],
    mut x: [f64; D],
    active: &[usize],
    mu0: &[f64],
) -> Option<([f64; D], Active<f64>)> {
    let k = active.len();
    let n = D + k;
    let mut mu: Active<f64> = mu0.iter().copied().collect();
    for _ in 0..40 {
        let mut hs = [0.0; (2 * MAX_DIM) * (2 * MAX_DIM)];
        let mut rhs = [0.0; 2 * MAX_DIM];
        let (hs, rhs) = (&mut hs[..n * n], &mut rhs[..n]);
        for p in links {
            let d: [f64; D] = std::array::from_fn(|i| x[i] - p[i]);
            let r = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(r > 1e-300) {
                return None;
            }
            for i in 0..D {
                let ui = d[i] / r;
                rhs[i] -= ui;
                for j in 0..D {
                    hs[i * n + j] += ((i == j) as u8 as f64 - ui * d[j] / r) / r;
                }
            }
        }
        for (c, &j) in active.iter().enumerate() {
            let h = &kernel[j];
            for i in 0..D {
                rhs[i] -= mu[c] * h.a[i];
                hs[i * n + D + c] = h.a[i];
                hs[(D + c) * n + i] = h.a[i];
            }
            rhs[D + c] = slack(h, &x);
        }
        let res = rhs.iter().map(|v| v * v).sum::<f64>().sqrt();
        if res < 1e-15 {
            break;
        }
        solve_dense(hs, rhs, n)?;
        for i in 0..D {
            x[i] += rhs[i];
        }
        for c in 0..k {
            mu[c] += rhs[D + c];
        }
    }
    let feasible = kernel.iter().enumerate().all(|(j, h)| active.contains(&j) || slack(h, &x) > 0.0);
    (feasible && mu.iter().all(|m| m.is_finite() && *m >= 0.0) && x.iter().all(|v| v.is_finite()))
        .then_some((x, mu))
}

/// Completes a certificate for (x, active set, μ): value, stationarity residual, lower bound.
fn certify<const D: usize>(
    links: &[[f64; D]],
    kernel: &[Halfspace<D>],
    x: [f64; D],
    active: Active<usize>,
    mu: Active<f64>,
) -> Option<WeberSolution<D>> {
    let value = total_length(&x, links);
    let (residual, lower_bound) = lower_bound(links, kernel, &x, &active, &mu)?;
    Some(WeberSolution { x, value, active, mu, residual, lower_bound })
}

/// The stationarity residual and the Lagrangian lower bound of the module docs.
fn lower_bound<const D: usize>(
    links: &[[f64; D]],
    kernel: &[Halfspace<D>],
    x: &[f64; D],
    active: &[usize],
    mu: &[f64],
) -> Option<(f64, f64)> {
    let mut r = gradient(x, links)?;
    let mut comp = 0.0;
    for (&j, &m) in active.iter().zip(mu) {
        let h = kernel.get(j)?;
        for k in 0..D {
            r[k] += m * h.a[k];
        }
        comp += m * slack(h, x);
    }
    let res = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let reach = links.iter().map(|p| dist(x, p)).fold(0.0, f64::max);
    Some((res, total_length(x, links) - comp - res * reach))
}

/// Checks a certificate independently of the solve: x inside the kernel, every μ_j ≥ 0 and
/// finite, active indices in range, and the Lagrangian lower bound (recomputed here from the
/// links and the kernel) within [`CERT_TOL`] relative of f(x). Valid for the kernel of a
/// closed star (interior vertex), which lies within max_i |p_i − x| of x.
pub fn verify<const D: usize>(links: &[[f64; D]], kernel: &[Halfspace<D>], sol: &WeberSolution<D>) -> bool {
    if kernel.iter().any(|h| !(slack(h, &sol.x) >= -FEAS_TOL)) {
        return false;
    }
    if sol.active.len() != sol.mu.len() || sol.mu.iter().any(|m| !(m.is_finite() && *m >= 0.0)) {
        return false;
    }
    let Some((_, lb)) = lower_bound(links, kernel, &sol.x, &sol.active, &sol.mu) else { return false };
    let f = total_length(&sol.x, links);
    f - lb <= CERT_TOL * f.max(1.0)
}

/// The outcome of placing one vertex by `min-total-edge-length`.
#[derive(Clone, Debug, PartialEq)]
pub struct WeberPlacement {
    /// The accepted position (mesh coordinates; the current one when the vertex stays).
    pub x: Active<f64>,
    /// The program's optimum (mesh coordinates; the current position when there is none).
    pub x_opt: Active<f64>,
    /// Σ of the vertex's edge lengths now and at `x` (mesh units).
    pub before: f64,
    /// Σ at the accepted position.
    pub after: f64,
    /// Whether the vertex moves.
    pub moved: bool,
    /// Whether the program was solved and its certificate verified.
    pub verified: bool,
    /// Active kernel halfspaces at the optimum (indices into the star's cells).
    pub active: Active<usize>,
    /// Their multipliers (local frame: lengths in units of the vertex's scale).
    pub mu: Active<f64>,
    /// The certificate's lower bound of the sum, mesh units.
    pub lower_bound: f64,
}

/// Σ of the lengths of the edges at v if v stood at `x` (mesh units).
pub fn vertex_edge_sum(mesh: &Mesh, v: usize, x: &[f64]) -> f64 {
    let d = mesh.dim();
    mesh.neighbors(v)
        .iter()
        .map(|&u| {
            let c = &mesh.coords()[u as usize * d..u as usize * d + d];
            (0..d).map(|k| (x[k] - c[k]) * (x[k] - c[k])).sum::<f64>().sqrt()
        })
        .sum()
}

/// The mesh's total edge length (every edge once).
pub fn total_edge_length(mesh: &Mesh) -> f64 {
    let d = mesh.dim();
    let mut s = 0.0;
    for v in 0..mesh.n_vertices() {
        let x = &mesh.coords()[v * d..v * d + d];
        for &u in mesh.neighbors(v) {
            if (u as usize) > v {
                let c = &mesh.coords()[u as usize * d..u as usize * d + d];
                s += (0..d).map(|k| (x[k] - c[k]) * (x[k] - c[k])).sum::<f64>().sqrt();
            }
        }
    }
    s
}

/// The part of [`total_edge_length`] a piece of a mesh counts: the edges from each `owned`
/// vertex to the neighbours of larger global id (`gids`), so that the pieces' parts add up
/// to the whole (one piece with ids in index order: the same sum, in the same order).
pub fn total_edge_length_of(mesh: &Mesh, owned: &[bool], gids: &[u64]) -> f64 {
    let d = mesh.dim();
    let mut s = 0.0;
    for v in (0..mesh.n_vertices()).filter(|&v| owned[v]) {
        let x = &mesh.coords()[v * d..v * d + d];
        for &u in mesh.neighbors(v) {
            if gids[u as usize] > gids[v] {
                let c = &mesh.coords()[u as usize * d..u as usize * d + d];
                s += (0..d).map(|k| (x[k] - c[k]) * (x[k] - c[k])).sum::<f64>().sqrt();
            }
        }
    }
    s
}

/// Refuses `spec` when it is `min-total-edge-length`, for the entry points of the max-type
/// programs: a sum is placed by [`place_weber_vertex`], not as a worst-piece program.
pub fn refuse_max_type(spec: &Spec) -> Result<()> {
    if spec.total_edge_length() {
        return Err(crate::Error::InvalidOption(
            "min-total-edge-length is a sum over the star, not a max-type program: place it with \
             criteria::weber::place_weber_vertex"
                .into(),
        ));
    }
    Ok(())
}

/// Places free interior vertex `v` at the minimum of its edge-length sum over its star's
/// shrunk kernel (nothing is moved). Boundary and held vertices stay.
pub fn place_weber_vertex(mesh: &Mesh, v: usize, spec: &Spec) -> Result<WeberPlacement> {
    // One workspace per thread, so that single placements reuse their buffers too (it holds
    // nothing that affects a result); a fresh one if it is in use.
    WORKSPACE.with(|cell| match cell.try_borrow_mut() {
        Ok(mut ws) => place_weber_vertex_in(mesh, v, spec, &mut ws),
        Err(_) => place_weber_vertex_in(mesh, v, spec, &mut WeberWorkspace::default()),
    })
}

thread_local! {
    static WORKSPACE: std::cell::RefCell<WeberWorkspace> = std::cell::RefCell::new(WeberWorkspace::default());
}

/// The buffers of Weber placements (the star's kernel and links, in the local frame of the
/// vertex's dimension), kept by a sweep's thread: once they have grown to the largest star,
/// a placement allocates nothing.
#[derive(Default)]
pub struct WeberWorkspace {
    /// A [`Parts`] of the dimension of the last placement.
    parts: Option<Box<dyn std::any::Any + Send>>,
}

/// The buffers of one dimension D.
#[derive(Default)]
struct Parts<const D: usize> {
    star: StarProgram,
    simplex: SimplexProgram<D>,
    kernel: Vec<Halfspace<D>>,
    links: Vec<[f64; D]>,
    scratch: Vec<f64>,
}

impl WeberWorkspace {
    /// The buffers of dimension D (made anew when the last placement had another dimension).
    fn parts<const D: usize>(&mut self) -> &mut Parts<D> {
        if !self.parts.as_ref().is_some_and(|p| p.is::<Parts<D>>()) {
            self.parts = Some(Box::<Parts<D>>::default());
        }
        self.parts.as_mut().and_then(|p| p.downcast_mut::<Parts<D>>()).expect("parts of dimension D")
    }
}

/// [`place_weber_vertex`] with the buffers of `ws` (the same result).
pub fn place_weber_vertex_in(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ws: &mut WeberWorkspace,
) -> Result<WeberPlacement> {
    match mesh.dim() {
        2 => place_dim::<2>(mesh, v, spec, ws.parts()),
        3 => place_dim::<3>(mesh, v, spec, ws.parts()),
        4 => place_dim::<4>(mesh, v, spec, ws.parts()),
        5 => place_dim::<5>(mesh, v, spec, ws.parts()),
        6 => place_dim::<6>(mesh, v, spec, ws.parts()),
        d => Err(crate::Error::Unsupported(format!(
            "criterion 'min-total-edge-length' does not apply to dimension {d}"
        ))),
    }
}

fn place_dim<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    ws: &mut Parts<D>,
) -> Result<WeberPlacement> {
    if v >= mesh.n_vertices() {
        return Err(crate::Error::InvalidOption(format!("vertex {v} out of range")));
    }
    let here: [f64; D] = mesh.point(v);
    let before = vertex_edge_sum(mesh, v, &here);
    let mut out = WeberPlacement {
        x: here.into_iter().collect(),
        x_opt: here.into_iter().collect(),
        before,
        after: before,
        moved: false,
        verified: false,
        active: Active::new(),
        mu: Active::new(),
        lower_bound: f64::NAN,
    };
    if mesh.is_boundary(v) || mesh.is_held(v) || mesh.cells_of(v).is_empty() {
        return Ok(out);
    }
    // The star's shrunk kernel in its local frame (origin at v, unit h).
    let (origin, h, kernel): ([f64; D], f64, &[Halfspace<D>]) = if D == 2 {
        let prog = &mut ws.star;
        star_kernel_into(mesh, v, spec, prog)?;
        ws.kernel.clear();
        ws.kernel
            .extend(prog.kernel.iter().map(|hs| Halfspace { a: std::array::from_fn(|i| hs.a[i]), b: hs.b }));
        (std::array::from_fn(|i| prog.origin[i]), prog.h, &ws.kernel)
    } else {
        let prog = &mut ws.simplex;
        simplex_star_program_terms_into(mesh, v, spec, &[], prog);
        (prog.origin, prog.h, &prog.kernel)
    };
    let inv_h = 1.0 / h;
    ws.links.clear();
    ws.links.extend(mesh.neighbors(v).iter().map(|&u| {
        let p: [f64; D] = mesh.point(u as usize);
        std::array::from_fn(|k| (p[k] - origin[k]) * inv_h)
    }));
    let Some(sol) = solve_in(&ws.links, kernel, [0.0; D], &mut ws.scratch) else { return Ok(out) };
    let x_opt: [f64; D] = std::array::from_fn(|k| origin[k] + h * sol.x[k]);
    out.x_opt = x_opt.into_iter().collect();
    out.verified = true;
    out.active = sol.active;
    out.mu = sol.mu;
    out.lower_bound = sol.lower_bound * h;
    let after = vertex_edge_sum(mesh, v, &x_opt);
    let valid =
        mesh.cells_of(v).iter().all(|&c| cell_validity_moved(mesh, c as usize, v, &x_opt) == Validity::Valid);
    if after < before && valid {
        out.x = out.x_opt.clone();
        out.after = after;
        out.moved = true;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The regular n-gon link about the origin with the kernel of its star shrunk by `d`.
    fn ngon(n: usize, d: f64) -> (Vec<[f64; 2]>, Vec<Halfspace<2>>) {
        let p: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / n as f64;
                [a.cos(), a.sin()]
            })
            .collect();
        let mut k = Vec::new();
        for i in 0..n {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let l = (e[0] * e[0] + e[1] * e[1]).sqrt();
            let nrm = [-e[1] / l, e[0] / l];
            k.push(Halfspace { a: [-nrm[0], -nrm[1]], b: -(nrm[0] * a[0] + nrm[1] * a[1]) - d });
        }
        (p, k)
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let links = [[1.0, 0.2, -0.3], [-0.7, 0.9, 0.1], [0.2, -1.1, 0.8], [0.1, 0.3, -1.2]];
        let x = [0.05, -0.1, 0.07];
        let g = gradient(&x, &links).unwrap();
        for k in 0..3 {
            let e = 1e-6;
            let mut xp = x;
            let mut xm = x;
            xp[k] += e;
            xm[k] -= e;
            let fd = (total_length(&xp, &links) - total_length(&xm, &links)) / (2.0 * e);
            assert!((fd - g[k]).abs() < 1e-8, "{k}: {fd} vs {}", g[k]);
        }
        assert!(gradient(&links[0], &links).is_none());
    }

    #[test]
    fn interior_optimum_is_the_symmetric_centre() {
        let (p, k) = ngon(6, 1e-3);
        let s = solve(&p, &k, [0.3, -0.2]).unwrap();
        assert!(s.x[0].abs() < 1e-6 && s.x[1].abs() < 1e-6, "{:?}", s.x);
        assert!(s.active.is_empty(), "{:?}", s.active);
        assert!((s.value - 6.0).abs() < 1e-10);
        assert!(verify(&p, &k, &s));
    }

    #[test]
    fn optimum_on_the_kernel_boundary_has_positive_multipliers() {
        // A pentagon-like star with one far-off cluster of link vertices pulls the optimum
        // against the kernel: the unconstrained Weber point lies outside.
        let p = vec![[1.0, 0.0], [0.9, 0.1], [0.95, -0.1], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
        // Kernel: a small box |x| ≤ 0.2, |y| ≤ 0.2 (as halfspaces).
        let k = vec![
            Halfspace { a: [1.0, 0.0], b: 0.2 },
            Halfspace { a: [-1.0, 0.0], b: 0.2 },
            Halfspace { a: [0.0, 1.0], b: 0.2 },
            Halfspace { a: [0.0, -1.0], b: 0.2 },
        ];
        let s = solve(&p, &k, [0.0, 0.0]).unwrap();
        assert!((s.x[0] - 0.2).abs() < 1e-9, "{:?}", s.x);
        // The KKT crossover, not the barrier point: stationarity to rounding.
        assert!(s.residual < 1e-12, "{}", s.residual);
        assert_eq!(s.active[..], [0]);
        assert!(s.mu[0] > 0.0);
        // The certificate: −Σ u_i = μ a (u_i unit vectors from x to the links).
        let g = gradient(&s.x, &p).unwrap();
        assert!((g[0] + s.mu[0]).abs() < 1e-7 && g[1].abs() < 1e-7, "{g:?} {:?}", s.mu);
        assert!(verify(&p, &k, &s));
        // A perturbed certificate fails the check.
        let mut bad = s.clone();
        bad.mu[0] *= 0.5;
        assert!(!verify(&p, &k, &bad));
        bad = s.clone();
        bad.x[0] -= 0.01;
        assert!(!verify(&p, &k, &bad));
    }

    #[test]
    fn optimum_beats_dense_sampling_in_3d() {
        // An octahedral star: links ±e_k, slightly perturbed; kernel = the 8 face halfspaces.
        let p = vec![
            [1.1, 0.0, 0.0],
            [-0.9, 0.05, 0.0],
            [0.0, 1.0, 0.1],
            [0.0, -1.2, 0.0],
            [0.1, 0.0, 0.8],
            [0.0, 0.0, -1.0],
        ];
        let mut k = Vec::new();
        for sx in [0usize, 1] {
            for sy in [2usize, 3] {
                for sz in [4usize, 5] {
                    let (a, b, c) = (p[sx], p[sy], p[sz]);
                    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                    let mut n: [f64; 3] =
                        [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
                    let off = n[0] * a[0] + n[1] * a[1] + n[2] * a[2];
                    if off < 0.0 {
                        n = [-n[0], -n[1], -n[2]];
                    }
                    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    let off = n[0] * a[0] + n[1] * a[1] + n[2] * a[2];
                    k.push(Halfspace { a: n, b: off - 1e-3 * l });
                }
            }
        }
        let s = solve(&p, &k, [0.0; 3]).unwrap();
        assert!(verify(&p, &k, &s));
        let mut rng = crate::geom::SplitMix64(7);
        for _ in 0..20000 {
            let y = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            if k.iter().all(|h| slack(h, &y) >= 0.0) {
                assert!(total_length(&y, &p) >= s.value - 1e-12);
            }
        }
    }

    #[test]
    fn kernel_without_interior_is_declined() {
        let p = vec![[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]];
        let k = vec![Halfspace { a: [1.0, 0.0], b: 0.0 }, Halfspace { a: [-1.0, 0.0], b: 0.0 }];
        assert!(solve(&p, &k, [0.0, 0.0]).is_none());
    }
}
