//! The baselines: Laplacian and smart Laplacian smoothing (Gauss-Seidel sweeps).
//!
//! - Laplacian: each free vertex moves to the centroid of its edge neighbours. Nothing is
//!   checked; elements can invert (that is the baseline's known weakness).
//! - Smart Laplacian: the centroid move (or, failing that, the move half and a quarter of the
//!   way there) is accepted only if exact predicates say every element of the star stays valid
//!   and the star's worst quality under the judged measure does not drop.

use super::{Progress, SmoothReport, StopReason, SweepStats};
use crate::error::{Error, Result};
use crate::mesh::validity::star_valid_at;
use crate::mesh::Mesh;
use crate::options::SmoothOptions;
use crate::quality::{cell_measure, cell_measure_moved, score, Measure};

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
    let mut best_score = f64::INFINITY;
    let mut worst = f64::NAN;
    for c in 0..mesh.n_cells() {
        if mesh.is_frozen_cell(c) {
            continue;
        }
        if let Some(val) = cell_measure(mesh, c, m) {
            let s = score(m, val);
            if s < best_score || worst.is_nan() {
                best_score = s;
                worst = val;
            }
        }
    }
    worst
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

fn run_sweeps(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    m: Measure,
    progress: &mut Progress,
    mut sweep: impl FnMut(&mut Mesh) -> (usize, usize, f64),
) -> Result<SmoothReport> {
    let worst_before = mesh_worst(mesh, m);
    let mut report = SmoothReport {
        local: 0,
        sweeps: Vec::new(),
        stop: StopReason::Sweeps,
        worst_before,
        judged_by: m.name().to_string(),
        on_margin: Vec::new(),
        approximate: 0,
        domain: None,
    };
    if mesh.n_free() == 0 {
        report.stop = StopReason::NothingToDo;
        return Ok(report);
    }
    for k in 1..=opts.sweeps {
        let (moved, visited, max_move) = sweep(mesh);
        let stats = SweepStats { sweep: k, moved, visited, max_move, worst: mesh_worst(mesh, m) };
        let go_on = progress(&stats);
        report.sweeps.push(stats);
        if !go_on {
            return Err(Error::Interrupted);
        }
        if max_move <= opts.tol {
            report.stop = StopReason::Converged;
            break;
        }
    }
    Ok(report)
}

/// Plain Laplacian smoothing; the report's worst values use the measure of
/// [`judged_measure`] (for comparison only: Laplacian does not look at quality).
pub fn laplace(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress) -> Result<SmoothReport> {
    let m = judged_measure(mesh, opts)?;
    let free = mesh.n_free();
    run_sweeps(mesh, opts, m, progress, |mesh| {
        let (moved, mm) = laplace_sweep(mesh);
        (moved, free, mm)
    })
}

/// One smart-Laplacian sweep; returns (moved, visited, largest relative move).
pub fn smart_laplace_sweep(mesh: &mut Mesh, m: Measure, only_below: Option<f64>) -> (usize, usize, f64) {
    let d = mesh.dim();
    let mut c = [0.0f64; crate::mesh::MAX_MESH_DIM];
    let mut x = [0.0f64; crate::mesh::MAX_MESH_DIM];
    let (mut moved, mut visited, mut max_move) = (0, 0, 0.0f64);
    for v in 0..mesh.n_vertices() {
        if mesh.fixed[v] || !centroid(mesh, v, &mut c[..d]) {
            continue;
        }
        let mut p = [0.0f64; crate::mesh::MAX_MESH_DIM];
        p[..d].copy_from_slice(&mesh.coords[v * d..v * d + d]);
        let p = &p[..d];
        let s0 = star_score(mesh, v, p, m);
        if let Some(th) = only_below {
            // Worst value of the star in the measure's unit, compared with the threshold.
            let worst_val = if m.higher_is_better() { s0 } else { -s0 };
            let below = if m.higher_is_better() { worst_val < th } else { worst_val > th };
            if !below {
                continue;
            }
        }
        visited += 1;
        for &f in &SMART_STEPS {
            for k in 0..d {
                x[k] = p[k] + f * (c[k] - p[k]);
            }
            if x[..d] == *p {
                break;
            }
            if !star_valid_at(mesh, v, &x[..d]) {
                continue;
            }
            if star_score(mesh, v, &x[..d], m) >= s0 {
                let h = mesh.mean_edge_length(v);
                let mut m2 = 0.0;
                for k in 0..d {
                    m2 += (x[k] - p[k]) * (x[k] - p[k]);
                }
                mesh.coords[v * d..v * d + d].copy_from_slice(&x[..d]);
                moved += 1;
                if h > 0.0 {
                    max_move = max_move.max(m2.sqrt() / h);
                }
                break;
            }
        }
    }
    (moved, visited, max_move)
}

/// Smart Laplacian smoothing under the measure of [`judged_measure`].
pub fn smart_laplace(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress) -> Result<SmoothReport> {
    let m = judged_measure(mesh, opts)?;
    let only_below = opts.only_below;
    run_sweeps(mesh, opts, m, progress, |mesh| smart_laplace_sweep(mesh, m, only_below))
}
