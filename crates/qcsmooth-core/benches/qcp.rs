//! Quasi-convex program solver benchmarks: `solve` (farthest-first LP-type driver) against
//! `solve_descent` (steepest descent on the max) on random synthetic problems, and the number
//! of basis computations per solve.
//!
//! Problems: min-angle on random 6-triangle stars (18 families: 6 apex + 12 fixed-vertex angle
//! cotangents, 6 kernel halfspaces), vertex displaced from the centre; minimum enclosing ball
//! of 12 points in 2D; 8 linear-fractional families in 3D over a box.

#[path = "../tests/qcp_common/mod.rs"]
mod qcp_common;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use qcp_common::*;
use qcsmooth_core::qcp::*;
use std::hint::black_box;

fn star6(rng: &mut Rng) -> (Vec<Angle>, Vec<Halfspace<2>>, [f64; 2]) {
    loop {
        let link: Vec<[f64; 2]> = (0..6)
            .map(|k| {
                let a = (k as f64 + rng.uni(-0.25, 0.25)) * std::f64::consts::TAU / 6.0;
                let r = rng.uni(0.7, 1.3);
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let (f, h) = min_angle_star(&link);
        let x0 = [rng.uni(-0.3, 0.3), rng.uni(-0.3, 0.3)];
        if inside(&h, &x0) {
            return (f, h, x0);
        }
    }
}

type Star = (Vec<Angle>, Vec<Halfspace<2>>, [f64; 2]);

fn stars(n: usize) -> Vec<Star> {
    let mut rng = Rng(2024);
    (0..n).map(|_| star6(&mut rng)).collect()
}

fn report_calls(name: &str, probs: &[Star]) {
    let (mut calls, mut piv, mut worst) = (0usize, 0usize, 0usize);
    for (f, h, x0) in probs {
        let s = solve(f, h, *x0, &SolveOptions::default());
        assert_eq!(s.status, Status::Optimal);
        calls += s.basis_calls;
        piv += s.pivots;
        worst = worst.max(s.basis_calls);
    }
    let n = probs.len() as f64;
    eprintln!(
        "{name}: mean basis computations per solve {:.2} (max {worst}), mean pivots {:.2}",
        calls as f64 / n,
        piv as f64 / n
    );
}

fn bench_min_angle(c: &mut Criterion) {
    let probs = stars(64);
    report_calls("min-angle 6-star", &probs);
    let mut g = c.benchmark_group("qcp/min-angle-6-star");
    let mut ws = Workspace::new();
    let mut out = Solution::empty([0.0; 2]);
    g.bench_function(BenchmarkId::new("solve_into", 64), |b| {
        b.iter(|| {
            for (f, h, x0) in &probs {
                solve_into(&mut ws, f, h, *x0, &SolveOptions::default(), &mut out);
                black_box(out.t);
            }
        })
    });
    g.bench_function(BenchmarkId::new("solve_reference", 64), |b| {
        b.iter(|| {
            for (f, h, x0) in &probs {
                black_box(solve_reference(f, h, *x0, &SolveOptions::default()).t);
            }
        })
    });
    g.bench_function(BenchmarkId::new("solve_descent", 64), |b| {
        b.iter(|| {
            for (f, h, x0) in &probs {
                black_box(solve_descent(f, h, *x0, &DescentOptions::default()).t);
            }
        })
    });
    g.finish();
}

fn bench_meb(c: &mut Criterion) {
    let mut rng = Rng(7);
    let probs: Vec<(Vec<Ball<2>>, Vec<Halfspace<2>>)> = (0..64)
        .map(|_| {
            let f = (0..12).map(|_| Ball { c: rng.point::<2>(1.0), w: 1.0 }).collect();
            (f, boxed::<2>(4.0))
        })
        .collect();
    let mut g = c.benchmark_group("qcp/meb-2d-12");
    let mut ws = Workspace::new();
    let mut out = Solution::empty([0.0; 2]);
    g.bench_function(BenchmarkId::new("solve_into", 64), |b| {
        b.iter(|| {
            for (f, h) in &probs {
                solve_into(&mut ws, f, h, [0.0, 0.0], &SolveOptions::default(), &mut out);
                black_box(out.t);
            }
        })
    });
    g.bench_function(BenchmarkId::new("solve_descent", 64), |b| {
        b.iter(|| {
            for (f, h) in &probs {
                black_box(solve_descent(f, h, [0.0, 0.0], &DescentOptions::default()).t);
            }
        })
    });
    g.finish();
}

fn bench_linfrac3(c: &mut Criterion) {
    let mut rng = Rng(11);
    let probs: Vec<(Vec<LinFrac<3>>, Vec<Halfspace<3>>)> = (0..64)
        .map(|_| {
            let f = (0..8)
                .map(|_| LinFrac {
                    p: rng.point::<3>(1.0),
                    p0: rng.uni(-1.0, 1.0),
                    s: rng.point::<3>(0.3),
                    s0: rng.uni(1.0, 2.0),
                })
                .collect();
            (f, boxed::<3>(1.0))
        })
        .collect();
    let mut g = c.benchmark_group("qcp/linfrac-3d-8");
    let mut ws = Workspace::new();
    let mut out = Solution::empty([0.0; 3]);
    g.bench_function(BenchmarkId::new("solve_into", 64), |b| {
        b.iter(|| {
            for (f, h) in &probs {
                solve_into(&mut ws, f, h, [0.0; 3], &SolveOptions::default(), &mut out);
                black_box(out.t);
            }
        })
    });
    g.bench_function(BenchmarkId::new("solve_descent", 64), |b| {
        b.iter(|| {
            for (f, h) in &probs {
                black_box(solve_descent(f, h, [0.0; 3], &DescentOptions::default()).t);
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench_min_angle, bench_meb, bench_linfrac3);
criterion_main!(benches);
