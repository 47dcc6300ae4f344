//! The baselines: Laplacian and smart Laplacian smoothing.
//!
//! The drivers ([`laplace`], [`smart_laplace`]) sweep colour by colour
//! ([`super::colour`]): the vertices of one colour share no cell, so their moves are computed
//! at once (in parallel) from the same positions and applied together, and the result does
//! not depend on the number of threads. [`laplace_sweep`] and [`smart_laplace_sweep`] are the
//! plain serial Gauss–Seidel sweeps in vertex order (benchmark baselines).
//!
//! - Laplacian: each free vertex moves to the centroid of its edge neighbours. Nothing is
//!   checked; elements can invert (that is the baseline's known weakness).
//! - Smart Laplacian: the centroid move (or, failing that, the move half and a quarter of the
//!   way there) is accepted only if exact predicates say every element of the star stays valid
//!   and the star's worst quality under the judged measure does not drop; in the first phase
//!   of [`super::optimal::combined`], also only if the star's worst badness under the run's
//!   criterion does not rise (so that `combined` never lowers the criterion's worst, as
//!   optimal placement does not, whatever measure its Laplacian phase judges).

use super::stop::StopRule;
use super::{Ctx, Progress, SmoothReport, StopReason, SweepStats};
use crate::criteria::Spec;
use crate::error::{Error, Result};
use crate::mesh::validity::Validity;
use crate::mesh::{Mesh, MAX_MESH_DIM};
use crate::options::SmoothOptions;
use crate::quality::{cell_measure, cell_measure_moved, cell_validity_and_measure_moved, score, Measure};

/// Step fractions tried by smart Laplacian, in order.
const SMART_STEPS: [f64; 3] = [1.0, 0.5, 0.25];

/// One Laplacian Gauss-Seidel sweep over the free vertices in increasing order; returns
/// (moved vertices, largest move relative to the mean incident edge length).
pub fn laplace_sweep(mesh: &mut Mesh) -> (usize, f64) {
    match mesh.dim() {
        2 => laplace_sweep_d::<2>(mesh),
        3 => laplace_sweep_d::<3>(mesh),
        4 => laplace_sweep_d::<4>(mesh),
        5 => laplace_sweep_d::<5>(mesh),
        _ => laplace_sweep_d::<6>(mesh),
    }
}

fn laplace_sweep_d<const D: usize>(mesh: &mut Mesh) -> (usize, f64) {
    let nv = mesh.n_vertices();
    let mut moved = 0;
    let mut max_move: f64 = 0.0;
    for v in 0..nv {
        if mesh.fixed[v] {
            continue;
        }
        let (s, e) = (mesh.vv_offsets[v], mesh.vv_offsets[v + 1]);
        if s == e {
            continue;
        }
        let mut c = [0.0; D];
        let mut len = 0.0;
        let p: [f64; D] = crate::geom::point(&mesh.coords, v);
        for &u in &mesh.vv_nbrs[s..e] {
            let q: [f64; D] = crate::geom::point(&mesh.coords, u as usize);
            let mut l2 = 0.0;
            for k in 0..D {
                c[k] += q[k];
                l2 += (q[k] - p[k]) * (q[k] - p[k]);
            }
            len += l2.sqrt();
        }
        let inv = 1.0 / (e - s) as f64;
        let mut m2 = 0.0;
        for k in 0..D {
            c[k] *= inv;
            m2 += (c[k] - p[k]) * (c[k] - p[k]);
        }
        if m2 > 0.0 {
            moved += 1;
            let rel = m2.sqrt() / (len * inv);
            if rel > max_move {
                max_move = rel;
            }
            mesh.coords[v * D..v * D + D].copy_from_slice(&c);
        }
    }
    (moved, max_move)
}

/// Resolves the measure judged by smart Laplacian (and reported by Laplacian) and checks that
/// it applies to every cell kind of the mesh.
pub fn judged_measure(mesh: &Mesh, opts: &SmoothOptions) -> Result<Measure> {
    let m = match &opts.measure {
        None => Measure::default_for_dim(mesh.dim()),
        Some(name) => Measure::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = Measure::all().iter().map(|m| m.name()).collect();
            Error::InvalidOption(format!("unknown measure '{name}' (known: {})", names.join(", ")))
        })?,
    };
    for k in mesh.kinds_present() {
        if !m.applies_to(k) {
            return Err(Error::InvalidOption(format!(
                "measure '{}' does not apply to {} cells",
                m.name(),
                k.name()
            )));
        }
    }
    Ok(m)
}

/// The mesh's worst value of `m` over cells that are judged (not frozen), in the measure's
/// unit: the minimum when higher is better, else the maximum. NaN when there is no such cell.
pub fn mesh_worst(mesh: &Mesh, m: Measure) -> f64 {
    // (An invalid cell's value is NaN, of score −inf: once met it stays the worst.)
    let mut best_score = f64::INFINITY;
    let mut worst = f64::NAN;
    let mut any = false;
    for c in 0..mesh.n_cells() {
        if mesh.is_frozen_cell(c) {
            continue;
        }
        if let Some(val) = cell_measure(mesh, c, m) {
            let s = score(m, val);
            if !any || s < best_score {
                any = true;
                best_score = s;
                worst = val;
            }
        }
    }
    worst
}

/// The lowest score ([`score`]: higher is better) of the judged cells: +inf when there is
/// none, −inf when one is invalid.
pub(crate) fn worst_score(mesh: &Mesh, m: Measure) -> f64 {
    (0..mesh.n_cells())
        .filter(|&c| !mesh.is_frozen_cell(c))
        .filter_map(|c| cell_measure(mesh, c, m))
        .map(|val| score(m, val))
        .fold(f64::INFINITY, f64::min)
}

/// Worst score (higher is better) of the star of `v` with `v` at `x`.
fn star_score(mesh: &Mesh, v: usize, x: &[f64], m: Measure) -> f64 {
    let mut s = f64::INFINITY;
    for &c in mesh.cells_of(v) {
        let c = c as usize;
        if mesh.is_frozen_cell(c) {
            continue;
        }
        if let Some(val) = cell_measure_moved(mesh, c, v, x, m) {
            s = s.min(score(m, val));
        }
    }
    s
}

/// Whether every cell of the star of `v`, with `v` at `x`, is valid (exact predicates) and
/// scores at least `s0` (a NaN score does not count, as in [`star_score`]): `star_valid_at(..)
/// && star_score(..) >= s0`, cell by cell, stopping
/// at the first cell that fails either.
fn star_valid_and_at_least(mesh: &Mesh, v: usize, x: &[f64], m: Measure, s0: f64) -> bool {
    mesh.cells_of(v).iter().all(|&c| {
        let c = c as usize;
        mesh.is_frozen_cell(c) || {
            let (valid, val) = cell_validity_and_measure_moved(mesh, c, v, x, m);
            valid == Validity::Valid && val.is_none_or(|val| !(score(m, val) < s0))
        }
    })
}

/// The worst badness under `spec` of the judged cells of `v`'s star with `v` at `x` (where it
/// is, for `None`); +inf when a cell would not be valid.
fn star_criterion_badness(mesh: &Mesh, v: usize, x: Option<&[f64]>, spec: &Spec) -> f64 {
    use crate::criteria::spatial::simplex_cell_badness;
    fn at<const D: usize>(x: &[f64]) -> [f64; D] {
        std::array::from_fn(|k| x[k])
    }
    let moved = |c: usize| -> f64 {
        let Some(x) = x else { return crate::criteria::cell_badness(mesh, c, spec) };
        match mesh.dim() {
            2 => crate::criteria::quad::program::moved_cell_badness(mesh, c, v, at::<2>(x), spec)
                .unwrap_or(f64::INFINITY),
            3 => simplex_cell_badness::<3>(mesh, c, spec, Some((v, at::<3>(x)))),
            4 => simplex_cell_badness::<4>(mesh, c, spec, Some((v, at::<4>(x)))),
            5 => simplex_cell_badness::<5>(mesh, c, spec, Some((v, at::<5>(x)))),
            6 => simplex_cell_badness::<6>(mesh, c, spec, Some((v, at::<6>(x)))),
            _ => f64::INFINITY,
        }
    };
    mesh.cells_of(v)
        .iter()
        .map(|&c| c as usize)
        .filter(|&c| !mesh.is_frozen_cell(c))
        .map(moved)
        .fold(f64::NEG_INFINITY, |a, b| if b.is_nan() { f64::INFINITY } else { a.max(b) })
}

fn centroid(mesh: &Mesh, v: usize, out: &mut [f64]) -> bool {
    let d = mesh.dim();
    let nb = mesh.neighbors(v);
    if nb.is_empty() {
        return false;
    }
    out.iter_mut().for_each(|x| *x = 0.0);
    for &u in nb {
        for k in 0..d {
            out[k] += mesh.coords[u as usize * d + k];
        }
    }
    out.iter_mut().for_each(|x| *x /= nb.len() as f64);
    true
}

/// Where Laplacian smoothing puts free vertex `v` (the centroid of its edge neighbours) and
/// the move relative to its mean incident edge length; `None` when it stays.
fn laplace_move(mesh: &Mesh, v: usize) -> Option<([f64; MAX_MESH_DIM], f64)> {
    let d = mesh.dim();
    let nb = mesh.neighbors(v);
    if nb.is_empty() {
        return None;
    }
    let mut c = [0.0; MAX_MESH_DIM];
    let mut len = 0.0;
    let p = &mesh.coords[v * d..v * d + d];
    for &u in nb {
        let q = &mesh.coords[u as usize * d..u as usize * d + d];
        let mut l2 = 0.0;
        for k in 0..d {
            c[k] += q[k];
            l2 += (q[k] - p[k]) * (q[k] - p[k]);
        }
        len += l2.sqrt();
    }
    let inv = 1.0 / nb.len() as f64;
    let mut m2 = 0.0;
    for k in 0..d {
        c[k] *= inv;
        m2 += (c[k] - p[k]) * (c[k] - p[k]);
    }
    (m2 > 0.0).then(|| (c, m2.sqrt() / (len * inv)))
}

/// The smart-Laplacian move of free vertex `v`: `None` when it is not visited (`only_below`),
/// else whether and where it moves (and by how much, relative to its mean edge length).
///
/// With `guard`, a move is also refused when it would raise the worst badness of the star
/// under that criterion (the Laplacian phase of `combined`).
fn smart_move(
    mesh: &Mesh,
    v: usize,
    m: Measure,
    only_below: Option<f64>,
    guard: Option<&Spec>,
) -> Option<Option<([f64; MAX_MESH_DIM], f64)>> {
    let d = mesh.dim();
    let mut c = [0.0f64; MAX_MESH_DIM];
    if !centroid(mesh, v, &mut c[..d]) {
        return None;
    }
    let mut p = [0.0f64; MAX_MESH_DIM];
    p[..d].copy_from_slice(&mesh.coords[v * d..v * d + d]);
    let p = &p[..d];
    let s0 = star_score(mesh, v, p, m);
    let b0 = guard.map(|spec| star_criterion_badness(mesh, v, None, spec));
    if let Some(th) = only_below {
        // Worst value of the star compared with the threshold: in the guard's unit when there
        // is one (`combined`, whose two phases take the same vertices), else in the measure's.
        let below = match guard.zip(b0) {
            Some((spec, b0)) => spec.worse_than(spec.report(b0), th),
            None => {
                let worst_val = if m.higher_is_better() { s0 } else { -s0 };
                if m.higher_is_better() {
                    worst_val < th
                } else {
                    worst_val > th
                }
            }
        };
        if !below {
            return None;
        }
    }
    let mut x = [0.0f64; MAX_MESH_DIM];
    for &f in &SMART_STEPS {
        for k in 0..d {
            x[k] = p[k] + f * (c[k] - p[k]);
        }
        if x[..d] == *p {
            break;
        }
        if star_valid_and_at_least(mesh, v, &x[..d], m, s0)
            && guard
                .zip(b0)
                .is_none_or(|(spec, b0)| star_criterion_badness(mesh, v, Some(&x[..d]), spec) <= b0)
        {
            let h = mesh.mean_edge_length(v);
            let m2: f64 = (0..d).map(|k| (x[k] - p[k]) * (x[k] - p[k])).sum();
            return Some(Some((x, if h > 0.0 { m2.sqrt() / h } else { 0.0 })));
        }
    }
    Some(None)
}

/// Coloured sweeps of Laplacian (`smart`: false) or smart-Laplacian moves on a piece of a
/// mesh (see the module docs).
///
/// With `stall`, the sweeps also end when the mesh's worst measure has not improved for
/// [`super::stop::STALL_SWEEPS`] sweeps ([`StopRule`]), as the optimal sweeps do. With
/// `guard`, a smart-Laplacian move must not raise the star's worst badness under it either.
#[allow(clippy::too_many_arguments)]
fn run_coloured(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    m: Measure,
    smart: bool,
    stall: bool,
    guard: Option<&Spec>,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress,
) -> Result<SmoothReport> {
    let worst_before = ctx.worst_measure(mesh, m)?;
    let mut report = SmoothReport {
        local: 0,
        sweeps: Vec::new(),
        stop: StopReason::Sweeps,
        worst_before,
        judged_by: m.name().to_string(),
        on_margin: Vec::new(),
        approximate: 0,
        domain: None,
        joint: 0,
    };
    let free: Vec<u32> = (0..mesh.n_vertices())
        .filter(|&v| ctx.part.owned[v] && !mesh.fixed[v] && !mesh.neighbors(v).is_empty())
        .map(|v| v as u32)
        .collect();
    let steps = ctx.colour_steps(&free)?;
    if steps.is_empty() {
        report.stop = StopReason::NothingToDo;
        return Ok(report);
    }
    let only_below = opts.only_below;
    let d = mesh.dim();
    let none = ctx.workers(|| ());
    // The rule reads a badness (lower is better).
    let badness = |w: f64| if m.higher_is_better() { -w } else { w };
    let mut rule = StopRule::new(opts.sweeps, opts.tol, badness(worst_before));
    for k in 1..=opts.sweeps {
        let mut stats = SweepStats { sweep: k, ..Default::default() };
        ctx.run_steps(
            mesh,
            &steps,
            &mut stats,
            &none,
            |mesh, _, _, v, _| {
                if smart {
                    smart_move(mesh, v, m, only_below, guard)
                } else {
                    Some(laplace_move(mesh, v))
                }
            },
            |mesh, stats, v, _, mv| {
                let Some(mv) = mv else { return Ok(()) };
                stats.visited += 1;
                if let Some((x, by)) = mv {
                    mesh.coords[v * d..v * d + d].copy_from_slice(&x[..d]);
                    stats.moved += 1;
                    stats.max_move = stats.max_move.max(by);
                }
                Ok(())
            },
            |_, _, _, _| {},
        )?;
        ctx.reduce_stats(&mut stats)?;
        stats.worst = ctx.worst_measure(mesh, m)?;
        let (max_move, worst) = (stats.max_move, stats.worst);
        let go_on = ctx.keep_going(progress(&stats))?;
        report.sweeps.push(stats);
        if !go_on {
            return Err(Error::Interrupted);
        }
        if max_move <= opts.tol {
            report.stop = StopReason::Converged;
            break;
        }
        if stall && rule.after_sweep(max_move, badness(worst)) == Some(StopReason::Stalled) {
            report.stop = StopReason::Stalled;
            break;
        }
    }
    Ok(report)
}

/// Plain Laplacian smoothing; the report's worst values use the measure of
/// [`judged_measure`] (for comparison only: Laplacian does not look at quality).
pub fn laplace(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress) -> Result<SmoothReport> {
    super::with_whole(mesh, opts, |mesh, ctx| laplace_in(mesh, opts, ctx, progress))
}

/// [`laplace`] on a piece of a mesh.
pub(crate) fn laplace_in(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress,
) -> Result<SmoothReport> {
    let m = judged_measure(mesh, opts)?;
    run_coloured(mesh, opts, m, false, false, None, ctx, progress)
}

/// One smart-Laplacian sweep; returns (moved, visited, largest relative move).
pub fn smart_laplace_sweep(mesh: &mut Mesh, m: Measure, only_below: Option<f64>) -> (usize, usize, f64) {
    let d = mesh.dim();
    let (mut moved, mut visited, mut max_move) = (0, 0, 0.0f64);
    for v in 0..mesh.n_vertices() {
        if mesh.fixed[v] {
            continue;
        }
        let Some(mv) = smart_move(mesh, v, m, only_below, None) else { continue };
        visited += 1;
        if let Some((x, by)) = mv {
            mesh.coords[v * d..v * d + d].copy_from_slice(&x[..d]);
            moved += 1;
            max_move = max_move.max(by);
        }
    }
    (moved, visited, max_move)
}

/// Smart Laplacian smoothing under the measure of [`judged_measure`].
pub fn smart_laplace(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress) -> Result<SmoothReport> {
    super::with_whole(mesh, opts, |mesh, ctx| smart_laplace_in(mesh, opts, false, None, ctx, progress))
}

/// [`smart_laplace`] on a piece of a mesh. With `stall` (the smart-Laplacian phase of
/// [`super::optimal::combined`]) the sweeps also end when the mesh's worst measure has
/// stalled: the optimal phase after it decides the worst elements, and further
/// smart-Laplacian sweeps would only polish the others, at the cost of a sweep each. With
/// `guard` (`combined`'s criterion) a move must not raise the star's worst badness under it
/// either.
pub(crate) fn smart_laplace_in(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    stall: bool,
    guard: Option<&Spec>,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress,
) -> Result<SmoothReport> {
    let m = judged_measure(mesh, opts)?;
    run_coloured(mesh, opts, m, true, stall, guard, ctx, progress)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::perturbed_square;

    /// The worst is the minimum over the cells (higher is better), and NaN as soon as one cell
    /// is invalid, wherever that cell comes in the cell order.
    #[test]
    fn mesh_worst_is_nan_with_an_invalid_cell() {
        let mut mesh = perturbed_square(100, 0.2, 1);
        let direct = (0..mesh.n_cells())
            .filter_map(|c| cell_measure(&mesh, c, Measure::MinAngle))
            .fold(f64::INFINITY, f64::min);
        assert_eq!(mesh_worst(&mesh, Measure::MinAngle), direct);
        // A free vertex of an early cell moved far: some cells invert, later ones stay valid.
        let v = (0..mesh.n_vertices()).find(|&v| !mesh.is_fixed(v) && mesh.cells_of(v)[0] < 40).unwrap();
        mesh.coords_mut()[2 * v] += 3.0;
        let first_bad = (0..mesh.n_cells())
            .find(|&c| cell_measure(&mesh, c, Measure::MinAngle).is_some_and(f64::is_nan))
            .expect("an inverted cell");
        assert!(first_bad + 1 < mesh.n_cells());
        assert!(mesh_worst(&mesh, Measure::MinAngle).is_nan());
        assert_eq!(worst_score(&mesh, Measure::MinAngle), f64::NEG_INFINITY);
    }
}
