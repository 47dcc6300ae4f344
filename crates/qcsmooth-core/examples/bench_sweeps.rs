//! Sweep throughput at scale, as JSON lines (run by `bench/run.py`, which adds peak memory):
//!
//! `cargo run --release --example bench_sweeps -- METHOD KIND N_VERTICES REPEATS`
//!
//! METHOD: laplace | smart-laplace | optimal; KIND: tri | tet. Prints one JSON object with
//! the median seconds per sweep and vertex updates per second (free vertices / sweep time).

use std::time::Instant;

use qcsmooth_core::mesh::generate::{perturbed_cube, perturbed_square};
use qcsmooth_core::smooth::laplace::{laplace_sweep, smart_laplace_sweep};
use qcsmooth_core::quality::Measure;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: bench_sweeps METHOD KIND N_VERTICES REPEATS");
        std::process::exit(2);
    }
    let method = args[0].as_str();
    let kind = args[1].as_str();
    let n: usize = args[2].parse().expect("N_VERTICES");
    let repeats: usize = args[3].parse().expect("REPEATS");
    let t0 = Instant::now();
    let base = match kind {
        "tri" => perturbed_square(n, 0.35, 7),
        "tet" => perturbed_cube(n, 0.25, 7),
        _ => panic!("KIND must be tri or tet"),
    };
    let build_s = t0.elapsed().as_secs_f64();
    let measure = Measure::default_for_dim(base.dim());
    let mut times = Vec::with_capacity(repeats);
    let mut mesh = base.clone();
    for _ in 0..repeats {
        let t = Instant::now();
        match method {
            "laplace" => {
                laplace_sweep(&mut mesh);
            }
            "smart-laplace" => {
                smart_laplace_sweep(&mut mesh, measure, None);
            }
            _ => panic!("unknown METHOD {method}"),
        }
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let free = base.n_free();
    println!(
        "{{\"method\":\"{method}\",\"kind\":\"{kind}\",\"n_vertices\":{},\"n_cells\":{},\"free\":{free},\"repeats\":{repeats},\"median_s\":{median:.6e},\"min_s\":{:.6e},\"updates_per_s\":{:.6e},\"build_s\":{build_s:.3}}}",
        base.n_vertices(),
        base.n_cells(),
        times[0],
        free as f64 / median
    );
}
