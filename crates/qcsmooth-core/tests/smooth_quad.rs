//! Optimal and combined sweeps on quad and mixed triangle/quad meshes: property tests with
//! fixed seeds (never inverts or makes a quad non-convex, the worst never rises, deterministic)
//! and the gains over the start.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use qcsmooth_core::criteria::{cell_badness, Criterion, Spec};
use qcsmooth_core::mesh::generate::{perturb, square_mixed, square_quads};
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::options::{Boundary, Method, SmoothOptions};
use qcsmooth_core::smooth::optimal::{combined, mesh_worst, optimal};
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::{CellKind, Mesh};

fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

/// A perturbed quad grid (n × n cells), or a mixed one (every third cell cut in two).
fn grid(n: usize, mixed: bool, amount: f64, seed: u64) -> Mesh {
    let mut m = if mixed {
        let (c, t, q) = square_mixed(n, n);
        Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
            .unwrap()
            .0
    } else {
        let (c, q) = square_quads(n, n);
        Mesh::build(2, c, &[(CellKind::Quad, &q)], &BuildOptions::default()).unwrap().0
    };
    perturb(&mut m, amount, seed);
    m
}

fn opts(method: Method, name: &str, sweeps: usize) -> SmoothOptions {
    let criterion = if name == "mix" {
        vec![("min-angle".to_string(), 1.0), ("max-edge".to_string(), 0.5)]
    } else {
        vec![(name.to_string(), 1.0)]
    };
    SmoothOptions { method, criterion, sweeps, boundary: Boundary::Fixed, ..Default::default() }
}

fn names(mixed: bool) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = Criterion::ALL
        .into_iter()
        .filter(|&c| {
            c.applies_to_quads() && (!mixed || qcsmooth_core::criteria::quad::has_triangle_meaning(c))
        })
        .map(|c| c.name())
        .collect();
    v.push("mix");
    v
}

fn case() -> impl Strategy<Value = (u64, f64, bool, usize, bool)> {
    (0u64..1000, 0.05f64..0.45, any::<bool>(), 0usize..16, any::<bool>())
}

fn worst_badness(m: &Mesh, s: &Spec) -> f64 {
    (0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max)
}

fn run(
    method: Method,
    m: &mut Mesh,
    o: &SmoothOptions,
    seen: &mut Vec<f64>,
) -> qcsmooth_core::smooth::SmoothReport {
    let o = SmoothOptions { method, ..o.clone() };
    let mut cb = |s: &SweepStats| {
        seen.push(s.worst);
        true
    };
    match method {
        Method::Combined => combined(m, &o, &mut cb).unwrap(),
        _ => optimal(m, &o, &mut cb).unwrap(),
    }
}

proptest! {
    #![proptest_config(config(12, 0x28))]

    #[test]
    fn sweeps_keep_every_cell_valid_and_the_worst_never_rises(
        (seed, amount, mixed, pick, comb) in case()
    ) {
        let ns = names(mixed);
        let name = ns[pick % ns.len()];
        let method = if comb { Method::Combined } else { Method::Optimal };
        let mut m = grid(4, mixed, amount, seed);
        let o = opts(method, name, 3);
        let spec = Spec::parse(&o.criterion, &m).unwrap();
        let before = worst_badness(&m, &spec);
        let mut seen = Vec::new();
        let rep = run(method, &mut m, &o, &mut seen);
        for c in 0..m.n_cells() {
            // Exact: triangles positively oriented, quads strictly convex.
            prop_assert_eq!(cell_validity(&m, c), Validity::Valid, "{}: cell {}", name, c);
        }
        m.check_invariants().unwrap();
        let after = worst_badness(&m, &spec);
        prop_assert!(after <= before, "{}: worst badness rose {} -> {}", name, before, after);
        // Optimal sweeps never let the reported worst get worse (combined's smart-Laplacian
        // phase judges its own measure, so only its end is compared).
        if method == Method::Optimal {
            let mut prev = rep.worst_before;
            for w in &seen {
                prop_assert!(!spec.worse_than(*w, prev), "{}: worst went from {} to {}", name, prev, w);
                prev = *w;
            }
        }
    }

    #[test]
    fn sweeps_are_deterministic((seed, amount, mixed, pick, comb) in case()) {
        let ns = names(mixed);
        let name = ns[pick % ns.len()];
        let method = if comb { Method::Combined } else { Method::Optimal };
        let m0 = grid(4, mixed, amount, seed);
        let o = opts(method, name, 2);
        let (mut a, mut b) = (m0.clone(), m0.clone());
        let ra = run(method, &mut a, &o, &mut Vec::new());
        let rb = run(method, &mut b, &o, &mut Vec::new());
        prop_assert_eq!(ra, rb);
        let same = a.coords().iter().zip(b.coords()).all(|(x, y)| x.to_bits() == y.to_bits());
        prop_assert!(same, "coordinates differ between identical runs");
    }
}

#[test]
fn an_optimal_mesh_does_not_move() {
    // The unperturbed grid of squares is optimal for min-angle: no vertex moves.
    let m0 = grid(5, false, 0.0, 1);
    let mut m = m0.clone();
    let rep = optimal(&mut m, &opts(Method::Optimal, "min-angle", 3), &mut |_: &SweepStats| true).unwrap();
    assert_eq!(m.coords(), m0.coords());
    assert!(rep.sweeps.iter().all(|s| s.moved == 0), "{:?}", rep.sweeps);
}

#[test]
fn min_angle_sweeps_improve_a_perturbed_quad_grid() {
    for mixed in [false, true] {
        let mut m = grid(8, mixed, 0.4, 3);
        let o = opts(Method::Optimal, "min-angle", 20);
        let spec = Spec::parse(&o.criterion, &m).unwrap();
        let before = worst_badness(&m, &spec);
        let rep = optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
        let after = worst_badness(&m, &spec);
        assert!(after < before, "mixed {mixed}: {before} -> {after}");
        if !mixed {
            // A quad mesh reports degrees.
            assert_eq!(spec.unit(), "deg");
            assert!(
                mesh_worst(&m, &spec) > rep.worst_before + 5.0,
                "{} -> {}",
                rep.worst_before,
                mesh_worst(&m, &spec)
            );
        } else {
            assert_eq!(spec.unit(), "badness");
        }
    }
}

#[test]
fn the_local_and_lifted_quad_criteria_sweep_safely_and_improve() {
    for name in ["max-cross-ratio", "max-opposite-angle-sum", "max-angle"] {
        for method in [Method::Optimal, Method::Combined] {
            let m0 = grid(6, false, 0.35, 11);
            let mut m = m0.clone();
            let o = opts(method, name, 6);
            let spec = Spec::parse(&o.criterion, &m).unwrap();
            let before = worst_badness(&m, &spec);
            let rep = run(method, &mut m, &o, &mut Vec::new());
            for c in 0..m.n_cells() {
                assert_eq!(cell_validity(&m, c), Validity::Valid, "{name}: cell {c}");
            }
            let after = worst_badness(&m, &spec);
            assert!(after < before, "{name} {method:?}: worst {before} -> {after}");
            // Deterministic, bit for bit.
            let mut again = m0.clone();
            assert_eq!(run(method, &mut again, &o, &mut Vec::new()), rep);
            assert_eq!(again.coords(), m.coords());
            // max-angle is exact (the lifting), the other two local.
            if method == Method::Optimal {
                assert_eq!(rep.local == 0, name == "max-angle", "{name}: {} local placements", rep.local);
            }
        }
    }
}

/// The driver slides quad and mixed meshes' side vertices along their sides: they stay on
/// them exactly (axis-aligned sides keep their coordinate), the area is unchanged to
/// rounding, every cell stays valid, and the worst does not rise. (Sliding does not always
/// end better than a fixed boundary: on the first of these meshes the fixed run reaches
/// 77.56 degrees and the sliding one stops at 70.54, with the bottom row's side vertices
/// each at the optimum of its own star, a Gauss–Seidel fixed point.)
#[test]
fn quad_side_vertices_slide_along_their_sides() {
    for mixed in [false, true] {
        let n = 6;
        let mut m = grid(n, mixed, 0.3, 11);
        // Bunch the side vertices up along their sides (corners stay).
        let h = 1.0 / n as f64;
        for v in 0..m.n_vertices() {
            let [x, y] = m.point::<2>(v);
            let on = |t: f64| t == 0.0 || t == 1.0;
            let shift = 0.35 * h * if v % 2 == 0 { 1.0 } else { -1.0 };
            if on(y) && !on(x) {
                m.set_point(v, [x + shift, y]);
            } else if on(x) && !on(y) {
                m.set_point(v, [x, y + shift]);
            }
        }
        let area = |m: &Mesh| qcsmooth_core::smooth::optimal::domain_measure(m);
        let spec = Spec::parse(&[("min-angle".to_string(), 1.0)], &m).unwrap();
        let before = worst_badness(&m, &spec);
        for boundary in [Boundary::Fixed, Boundary::Slide] {
            let mut out = m.clone();
            let o = SmoothOptions { boundary, ..opts(Method::Optimal, "min-angle", 8) };
            optimal(&mut out, &o, &mut |_: &SweepStats| true).unwrap();
            for c in 0..out.n_cells() {
                assert_eq!(cell_validity(&out, c), Validity::Valid, "cell {c}");
            }
            let mut slid = 0;
            for v in 0..m.n_vertices() {
                let ([x0, y0], [x1, y1]) = (m.point::<2>(v), out.point::<2>(v));
                let on = |t: f64| t == 0.0 || t == 1.0;
                if on(x0) || on(y0) {
                    // On its side to the bit: the side's coordinate is kept.
                    assert!((on(x0) && x1 == x0) || (on(y0) && y1 == y0), "vertex {v} left its side");
                    assert!((0.0..=1.0).contains(&x1) && (0.0..=1.0).contains(&y1));
                    slid += (x1 != x0 || y1 != y0) as usize;
                }
            }
            assert!((area(&out) - area(&m)).abs() <= 1e-12, "area changed");
            let after = worst_badness(&out, &spec);
            assert!(after <= before);
            if boundary == Boundary::Fixed {
                assert_eq!(slid, 0);
            } else {
                assert!(slid > 0, "no side vertex slid (mixed: {mixed})");
            }
            // (In badness: a mixed mesh's triangles and quads are normalised apart, so one
            // reported angle would not compare them.)
            assert!(after < before, "{boundary:?} (mixed: {mixed}): {before} -> {after}");
        }
    }
}
