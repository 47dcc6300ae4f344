//! Sweep throughput at scale, as JSON lines (run by `bench/run.py`, which adds peak memory):
//!
//! `cargo run --release --example bench_sweeps -- METHOD KIND N_VERTICES REPEATS [CRITERION]`
//!
//! METHOD: laplace | smart-laplace | optimal | optimal-only-below; KIND: tri | tet. Prints one
//! JSON object with the median seconds per sweep and vertex updates per second (free vertices
//! / sweep time). `optimal` is one smoothing run of REPEATS sweeps of the optimal-placement
//! driver: `first_s` is its first sweep (setup included: the spec, every cell's badness), the
//! median is over the later sweeps (CRITERION, `min-angle` by default, worst-first schedule
//! and the per-sweep quality evaluation included; `worst` is the mesh's worst value after the
//! run in the criterion's unit, the minimum angle in degrees for `min-angle`);
//! `optimal-only-below` runs it with `only_below = 30` degrees (tetrahedra: a mean ratio of
//! 0.5) on a mesh whose elements are mostly good (a slightly perturbed grid with one vertex in 97 badly perturbed). After each
//! optimal sweep (outside its timing) a few Laplacian sweeps of a copy of the input are timed,
//! their median the sweep's paired baseline: `paired_first_ratio` is the first sweep over its
//! baseline, `paired_ratio` the median of the later sweeps' ratios. Measured next to each
//! other, the two see the same state of a shared machine, whose speed can change by a factor
//! of two from one second to the next.
//!
//! The optimal runs use `QCSMOOTH_THREADS` threads (default: every core the process may run
//! on; `bench/run.py` pins itself to one core).

use std::time::Instant;

use qcsmooth_core::mesh::generate::{perturb_some, perturbed_cube, perturbed_square};
use qcsmooth_core::mesh::Mesh;
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::quality::Measure;
use qcsmooth_core::smooth::laplace::{laplace_sweep, smart_laplace_sweep};
use qcsmooth_core::smooth::smooth;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: bench_sweeps METHOD KIND N_VERTICES REPEATS [CRITERION]");
        std::process::exit(2);
    }
    let method = args[0].as_str();
    let kind = args[1].as_str();
    let n: usize = args[2].parse().expect("N_VERTICES");
    let repeats: usize = args[3].parse().expect("REPEATS");
    let criterion =
        args.get(4).map_or(if kind == "tet" { "min-mean-ratio" } else { "min-angle" }, |c| c.as_str());
    let t0 = Instant::now();
    let base = match kind {
        "tri" if method == "optimal-only-below" => mostly_good(n),
        "tet" if method == "optimal-only-below" => mostly_good_cube(n),
        "tri" => perturbed_square(n, 0.35, 7),
        "tet" => perturbed_cube(n, 0.25, 7),
        _ => panic!("KIND must be tri or tet"),
    };
    let build_s = t0.elapsed().as_secs_f64();
    let measure = Measure::default_for_dim(base.dim());
    let (n_vertices, n_cells, free) = (base.n_vertices(), base.n_cells(), base.n_free());
    let mut times = Vec::with_capacity(repeats);
    let mut mesh = base.clone();
    let mut first_s = f64::NAN;
    let mut n_sweeps = repeats;
    let mut worst: Option<f64> = None;
    // The paired Laplacian baselines of the optimal sweeps (see the module docs).
    let mut paired: Vec<f64> = Vec::new();
    let (mut paired_first, mut paired_ratio): (Option<f64>, Option<f64>) = (None, None);
    if method.starts_with("optimal") {
        // One run of `repeats` sweeps, each timed by the progress callback: the first sweep
        // starts cold, later ones warm-start each vertex from its previous support.
        let only_below = if method == "optimal" { None } else { Some(threshold(kind)) };
        let opts = SmoothOptions {
            method: Method::Optimal,
            sweeps: repeats,
            tol: 0.0,
            only_below,
            criterion: vec![(criterion.to_string(), 1.0)],
            threads: std::env::var("QCSMOOTH_THREADS").ok().and_then(|t| t.parse().ok()).unwrap_or(0),
            ..Default::default()
        };
        // (The input itself: no third copy of the mesh in the peak memory.)
        let mut lap = base;
        // An odd count (a median without averaging), at least 5 and about 2·10^5 vertex updates.
        let k_lap = (200_000 / n.max(1)).max(5) | 1;
        let mut lap_times = Vec::with_capacity(k_lap);
        let mut last = Instant::now();
        let res = smooth(&mut mesh, &opts, &mut |st| {
            times.push(last.elapsed().as_secs_f64());
            worst = Some(st.worst);
            lap_times.clear();
            for _ in 0..k_lap {
                let t = Instant::now();
                laplace_sweep(&mut lap);
                lap_times.push(t.elapsed().as_secs_f64());
            }
            lap_times.sort_by(f64::total_cmp);
            paired.push(lap_times[k_lap / 2]);
            last = Instant::now();
            true
        });
        if let Err(e) = res {
            eprintln!("bench_sweeps: {method} on {kind}: {e}");
            std::process::exit(1);
        }
        first_s = times[0];
        // The median is over the later (warm) sweeps; the first is reported on its own.
        n_sweeps = times.len();
        let mut ratios: Vec<f64> = times.iter().zip(&paired).map(|(t, l)| t / l).collect();
        paired_first = Some(ratios[0]);
        if times.len() > 1 {
            times.remove(0);
            ratios.remove(0);
        }
        ratios.sort_by(f64::total_cmp);
        paired_ratio = Some(ratios[ratios.len() / 2]);
    }
    for _ in 0..if method.starts_with("optimal") { 0 } else { repeats } {
        let t = Instant::now();
        match method {
            "laplace" => {
                laplace_sweep(&mut mesh);
            }
            "smart-laplace" => {
                smart_laplace_sweep(&mut mesh, measure, None);
            }
            "optimal" | "optimal-only-below" => {
                let only_below = if method == "optimal" { None } else { Some(threshold(kind)) };
                let opts = SmoothOptions {
                    method: Method::Optimal,
                    sweeps: 1,
                    tol: 0.0,
                    only_below,
                    ..Default::default()
                };
                if let Err(e) = smooth(&mut mesh, &opts, &mut |_| true) {
                    eprintln!("bench_sweeps: {method} on {kind}: {e}");
                    std::process::exit(1);
                }
            }
            _ => panic!("unknown METHOD {method}"),
        }
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    // (A hash of the positions' bits: two builds that smoothed alike print the same.)
    let hash = mesh
        .coords()
        .iter()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, c| (h ^ c.to_bits()).wrapping_mul(0x100_0000_01b3));
    println!(
        "{{\"method\":\"{method}\",\"criterion\":\"{criterion}\",\"kind\":\"{kind}\",\"n_vertices\":{},\"n_cells\":{},\"free\":{free},\"repeats\":{repeats},\"median_s\":{median:.6e},\"min_s\":{:.6e},\"updates_per_s\":{:.6e},\"build_s\":{build_s:.3},\"first_s\":{},\"sweeps\":{},\"worst\":{},\"paired_first_ratio\":{},\"paired_ratio\":{},\"positions_hash\":\"{hash:016x}\"}}",
        n_vertices,
        n_cells,
        times[0],
        free as f64 / median,
        if first_s.is_nan() { "null".to_string() } else { format!("{first_s:.6e}") },
        n_sweeps,
        worst.map_or("null".to_string(), |w| format!("{w:.4}")),
        paired_first.map_or("null".to_string(), |r| format!("{r:.4}")),
        paired_ratio.map_or("null".to_string(), |r| format!("{r:.4}"))
    );
}

/// A slightly perturbed grid (min angle about 35 degrees) with every 97th free vertex moved a
/// lot: most stars are good, a few are bad.
/// A slightly perturbed cube of Kuhn tetrahedra with one vertex in 97 badly perturbed.
fn mostly_good_cube(n: usize) -> Mesh {
    let mut m = perturbed_cube(n, 0.04, 7);
    perturb_some(&mut m, 0.3, 11, 97);
    m
}

/// The `only_below` threshold of `optimal-only-below`: 30 degrees for `min-angle`, a mean ratio
/// of 0.5 for tetrahedra (the default criterion there).
fn threshold(kind: &str) -> f64 {
    if kind == "tet" {
        0.5
    } else {
        30.0
    }
}

fn mostly_good(n: usize) -> Mesh {
    let mut m = perturbed_square(n, 0.04, 7);
    perturb_some(&mut m, 0.45, 11, 97);
    m
}
