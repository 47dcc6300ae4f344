//! Joint steps (`SmoothOptions::joint`): the free vertices around the worst cells move
//! together after the sweeps stall. They lift a trapped quad grid above what one-vertex
//! sweeps reach; on every element kind they keep every cell valid, never let the worst rise,
//! and give the same bytes for any number of threads.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use qcsmooth_core::criteria::{cell_badness, Spec};
use qcsmooth_core::mesh::generate::{perturb, perturbed_cube, square_mixed, square_quads, square_triangles};
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::joint::joint_step;
use qcsmooth_core::smooth::optimal::{combined, optimal};
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::{CellKind, Mesh};

fn planar(kind: usize, n: usize, amount: f64, seed: u64) -> Mesh {
    let mut m = match kind {
        0 => {
            let (c, t) = square_triangles(n, n);
            Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap().0
        }
        1 => {
            let (c, q) = square_quads(n, n);
            Mesh::build(2, c, &[(CellKind::Quad, &q)], &BuildOptions::default()).unwrap().0
        }
        _ => {
            let (c, t, q) = square_mixed(n, n);
            Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
                .unwrap()
                .0
        }
    };
    perturb(&mut m, amount, seed);
    m
}

fn opts(method: Method, crit: &[(&str, f64)], sweeps: usize, joint: usize, threads: usize) -> SmoothOptions {
    SmoothOptions {
        method,
        criterion: crit.iter().map(|&(n, w)| (n.to_string(), w)).collect(),
        sweeps,
        boundary: Boundary::Fixed,
        joint,
        threads,
        ..Default::default()
    }
}

fn run(m: &mut Mesh, o: &SmoothOptions, seen: &mut Vec<f64>) -> qcsmooth_core::smooth::SmoothReport {
    let mut cb = |s: &SweepStats| {
        seen.push(s.worst);
        true
    };
    match o.method {
        Method::Combined => combined(m, o, &mut cb).unwrap(),
        _ => optimal(m, o, &mut cb).unwrap(),
    }
}

fn worst_badness(m: &Mesh, s: &Spec) -> f64 {
    (0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max)
}

/// The smallest corner angle of a quad mesh, in degrees (independent of the criteria).
fn min_quad_angle(m: &Mesh) -> f64 {
    let mut worst = f64::INFINITY;
    for c in 0..m.n_cells() {
        let n = m.cell(c);
        for k in 0..4 {
            let [a, o, b] = [n[(k + 3) % 4], n[k], n[(k + 1) % 4]].map(|v| m.point::<2>(v as usize));
            let (u, v) = ([a[0] - o[0], a[1] - o[1]], [b[0] - o[0], b[1] - o[1]]);
            let ang = (u[0] * v[1] - u[1] * v[0]).abs().atan2(u[0] * v[0] + u[1] * v[1]).to_degrees();
            worst = worst.min(ang);
        }
    }
    worst
}

#[test]
fn joint_steps_lift_a_quad_grid_where_the_sweeps_stall() {
    // Long enough runs that the one-vertex sweeps have stopped improving: their minimum
    // angle is then what placements alone reach, and the joint steps must beat it clearly.
    let m0 = planar(1, 10, 0.35, 3);
    let (mut a, mut b) = (m0.clone(), m0.clone());
    let ra = run(&mut a, &opts(Method::Optimal, &[("min-angle", 1.0)], 200, 0, 1), &mut Vec::new());
    let rb = run(&mut b, &opts(Method::Optimal, &[("min-angle", 1.0)], 200, 5, 1), &mut Vec::new());
    let (wa, wb) = (min_quad_angle(&a), min_quad_angle(&b));
    assert_eq!(ra.joint, 0);
    assert!(rb.joint >= 1, "no joint step was accepted: {:?}", rb.stop);
    assert!(wb > wa + 0.5, "joint steps reached {wb:.3} degrees, the sweeps alone {wa:.3}");
    for c in 0..b.n_cells() {
        assert_eq!(cell_validity(&b, c), Validity::Valid);
    }
}

#[test]
fn a_joint_step_keeps_what_it_reports_and_leaves_an_optimal_grid_alone() {
    let mut m = planar(1, 8, 0.35, 5);
    run(&mut m, &opts(Method::Optimal, &[("min-angle", 1.0)], 200, 0, 1), &mut Vec::new());
    let spec = Spec::parse(&[("min-angle".to_string(), 1.0)], &m).unwrap();
    let bad: Vec<f64> = (0..m.n_cells()).map(|c| cell_badness(&m, c, &spec)).collect();
    let before = m.clone();
    let movable: Vec<bool> = (0..m.n_vertices()).map(|v| !m.is_fixed(v)).collect();
    let j =
        joint_step(&mut m, &spec, &|c| bad[c], &|v| movable[v]).expect("a stalled grid admits a joint step");
    assert!(j.worst_after < j.worst_before);
    // The reported badness is the mesh's, and only the reported vertices moved.
    for &(c, b) in &j.cells {
        assert_eq!(b.to_bits(), cell_badness(&m, c, &spec).to_bits());
        assert_eq!(cell_validity(&m, c), Validity::Valid);
    }
    let worst = j.cells.iter().map(|&(_, b)| b).fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(worst.to_bits(), j.worst_after.to_bits());
    for v in 0..m.n_vertices() {
        let moved = m.point::<2>(v) != before.point::<2>(v);
        assert_eq!(moved, j.moved.contains(&v), "vertex {v}");
        assert!(!moved || movable[v], "vertex {v} is not movable");
    }
    assert!(worst_badness(&m, &spec) <= worst_badness(&before, &spec));

    // With the worst cell's vertices held, no joint step can lift the worst: none is made.
    let bad: Vec<f64> = (0..m.n_cells()).map(|c| cell_badness(&m, c, &spec)).collect();
    let w = (0..m.n_cells()).max_by(|&a, &b| bad[a].total_cmp(&bad[b])).unwrap();
    let held: Vec<usize> = m.cell(w).iter().map(|&u| u as usize).collect();
    let pinned = m.clone();
    assert!(joint_step(&mut m, &spec, &|c| bad[c], &|v| movable[v] && !held.contains(&v)).is_none());
    assert_eq!(m.coords(), pinned.coords());

    // The unperturbed grid of squares is optimal: nothing moves, bit for bit.
    let mut g = planar(1, 6, 0.0, 1);
    let g0 = g.clone();
    let bad: Vec<f64> = (0..g.n_cells()).map(|c| cell_badness(&g, c, &spec)).collect();
    let movable: Vec<bool> = (0..g.n_vertices()).map(|v| !g.is_fixed(v)).collect();
    assert!(joint_step(&mut g, &spec, &|c| bad[c], &|v| movable[v]).is_none());
    assert_eq!(g.coords(), g0.coords());
}

#[test]
fn joint_steps_are_refused_where_they_do_not_apply() {
    let mut m = planar(1, 4, 0.2, 1);
    for method in [Method::Laplace, Method::SmartLaplace] {
        let o = SmoothOptions { method, joint: 2, ..Default::default() };
        assert!(o.validate().is_err());
    }
    let o = SmoothOptions { joint: 2, only_below: Some(30.0), ..opts(Method::Optimal, &[], 2, 2, 1) };
    assert!(optimal(&mut m, &o, &mut |_: &SweepStats| true).is_err());
}

fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// A mesh of kind `kind` (0 triangles, 1 quads, 2 mixed, 3 tetrahedra) and a criterion for it.
fn case_mesh(kind: usize, amount: f64, seed: u64, pick: usize) -> (Mesh, Vec<(&'static str, f64)>) {
    if kind == 3 {
        let crits: [&[(&str, f64)]; 3] =
            [&[("min-mean-ratio", 1.0)], &[("min-solid-angle", 1.0)], &[("min-dihedral", 1.0)]];
        return (perturbed_cube(125, amount.min(0.3), seed), crits[pick % 3].to_vec());
    }
    let crits: [&[(&str, f64)]; 4] = [
        &[("min-angle", 1.0)],
        &[("max-angle", 1.0)],
        &[("min-angle", 1.0), ("max-edge", 0.5)],
        &[("max-edge", 1.0)],
    ];
    (planar(kind, 4, amount, seed), crits[pick % 4].to_vec())
}

proptest! {
    #![proptest_config(config(8, 0x10))]

    #[test]
    fn joint_runs_keep_every_cell_valid_never_let_the_worst_rise_and_ignore_threads(
        (kind, amount, seed, pick, comb) in (0usize..4, 0.05f64..0.45, 0u64..1000, 0usize..12, any::<bool>())
    ) {
        let (m0, crit) = case_mesh(kind, amount, seed, pick);
        let method = if comb { Method::Combined } else { Method::Optimal };
        let o = opts(method, &crit, 3, 2, 1);
        let spec = Spec::parse(&o.criterion, &m0).unwrap();
        let before = worst_badness(&m0, &spec);
        let mut m = m0.clone();
        let mut seen = Vec::new();
        let rep = run(&mut m, &o, &mut seen);
        prop_assert!(rep.joint <= 2);
        for c in 0..m.n_cells() {
            prop_assert_eq!(cell_validity(&m, c), Validity::Valid, "cell {}", c);
        }
        m.check_invariants().unwrap();
        prop_assert!(worst_badness(&m, &spec) <= before);
        if method == Method::Optimal {
            let mut prev = rep.worst_before;
            for w in &seen {
                prop_assert!(!spec.worse_than(*w, prev), "worst went from {} to {}", prev, w);
                prev = *w;
            }
        }
        for threads in [2, 3] {
            let mut t = m0.clone();
            let rt = run(&mut t, &SmoothOptions { threads, ..o.clone() }, &mut Vec::new());
            prop_assert_eq!(rt.joint, rep.joint);
            let same = t.coords().iter().zip(m.coords()).all(|(x, y)| x.to_bits() == y.to_bits());
            prop_assert!(same, "{} threads gave other coordinates", threads);
        }
    }
}

/// The smallest altitude of the mesh's triangles over its mean edge length.
fn min_relative_altitude(m: &Mesh) -> f64 {
    let mut h = 0.0;
    let mut edges = 0usize;
    let mut alt = f64::INFINITY;
    for c in 0..m.n_cells() {
        let n = m.cell(c);
        let p: Vec<[f64; 2]> = n.iter().map(|&u| m.point::<2>(u as usize)).collect();
        let a2 = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
        for k in 0..3 {
            let (a, b) = (p[k], p[(k + 1) % 3]);
            let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            h += l;
            edges += 1;
            alt = alt.min(a2 / l);
        }
    }
    alt / (h / edges as f64)
}

/// A criterion that rewards flat cells (the largest altitude from the moving vertex) must not
/// let a joint step flatten one: placements keep every vertex a margin inside its star's
/// kernel, and a joint step keeps every cell as far from degenerate. (The joint step of this
/// run once left a triangle of area 6.5e-19 in a unit square of 288 triangles, a 4e-15 degree
/// angle, which a rotation of the plane then turned inside out.)
#[test]
fn a_joint_step_does_not_flatten_cells() {
    for seed in [3, 4, 5] {
        let mut m = planar(0, 12, 0.2, seed);
        let before = min_relative_altitude(&m);
        assert!(before > 0.05, "seed {seed}: {before}");
        let o = opts(Method::Optimal, &[("max-external-altitude", 1.0)], 20, 5, 1);
        let rep = run(&mut m, &o, &mut Vec::new());
        let after = min_relative_altitude(&m);
        assert!(
            after > 1e-4,
            "seed {seed}: smallest altitude {after} of the mean edge length (joint steps {})",
            rep.joint
        );
        for c in 0..m.n_cells() {
            assert_eq!(cell_validity(&m, c), Validity::Valid);
        }
    }
}
