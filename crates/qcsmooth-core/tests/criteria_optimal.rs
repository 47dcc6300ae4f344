//! The optimal-placement sweep driver: property tests with fixed seeds.

mod criteria_common;
use criteria_common::{jittered_grid, Rng};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use qcsmooth_core::criteria::{cell_badness, Criterion, Spec};
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::smooth::optimal::{mesh_worst, optimal};
use qcsmooth_core::smooth::{StopReason, SweepStats};
use qcsmooth_core::{CellKind, Error, Mesh};

fn opts(criterion: &[(&str, f64)], sweeps: usize) -> SmoothOptions {
    SmoothOptions {
        method: Method::Optimal,
        criterion: criterion.iter().map(|(n, w)| (n.to_string(), *w)).collect(),
        sweeps,
        ..Default::default()
    }
}

fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

fn worst_badness(m: &Mesh, s: &Spec) -> f64 {
    (0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max)
}

fn criterion_name() -> impl Strategy<Value = &'static str> {
    let planar: Vec<Criterion> = Criterion::for_dim(2).collect();
    (0..planar.len() + 1).prop_map(move |i| if i < planar.len() { planar[i].name() } else { "mix" })
}

fn items(name: &str) -> Vec<(&'static str, f64)> {
    if name == "mix" {
        vec![("min-angle", 1.0), ("max-edge", 0.5), ("max-aspect-ratio", 0.3)]
    } else {
        vec![(Criterion::ALL.iter().find(|c| c.name() == name).unwrap().name(), 1.0)]
    }
}

proptest! {
    #![proptest_config(config(24, 0x51))]

    #[test]
    fn never_inverts(seed in 0u64..1000, jitter in 0.0f64..0.35, name in criterion_name()) {
        let mut rng = Rng(seed);
        let mut m = jittered_grid(&mut rng, 6, jitter);
        let o = opts(&items(name), 4);
        let rep = optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
        for c in 0..m.n_cells() {
            prop_assert_eq!(cell_validity(&m, c), Validity::Valid, "{}: cell {} after {:?}", name, c, rep.stop);
        }
        m.check_invariants().unwrap();
    }

    #[test]
    fn worst_never_drops(seed in 0u64..1000, jitter in 0.0f64..0.35, name in criterion_name()) {
        let mut rng = Rng(seed);
        let mut m = jittered_grid(&mut rng, 6, jitter);
        let o = opts(&items(name), 6);
        let spec = Spec::parse(&o.criterion, &m).unwrap();
        let before = worst_badness(&m, &spec);
        let mut seen = Vec::new();
        let rep = optimal(&mut m, &o, &mut |s: &SweepStats| { seen.push(s.worst); true }).unwrap();
        // In badness (the program's unit) the worst never rises, sweep after sweep ...
        let after = worst_badness(&m, &spec);
        prop_assert!(after <= before, "{}: worst badness rose {} -> {}", name, before, after);
        // ... and in the reporting unit it never gets worse.
        let mut prev = rep.worst_before;
        for w in &seen {
            prop_assert!(!spec.worse_than(*w, prev), "{}: worst went from {} to {}", name, prev, w);
            prev = *w;
        }
        prop_assert_eq!(seen.len(), rep.sweeps.len());
    }

    #[test]
    fn deterministic(seed in 0u64..1000, name in criterion_name()) {
        let mut rng = Rng(seed);
        let m0 = jittered_grid(&mut rng, 5, 0.35);
        let o = opts(&items(name), 3);
        let (mut a, mut b) = (m0.clone(), m0.clone());
        let ra = optimal(&mut a, &o, &mut |_: &SweepStats| true).unwrap();
        let rb = optimal(&mut b, &o, &mut |_: &SweepStats| true).unwrap();
        prop_assert_eq!(ra, rb);
        let same = a.coords().iter().zip(b.coords()).all(|(x, y)| x.to_bits() == y.to_bits());
        prop_assert!(same, "coordinates differ between identical runs");
    }
}

#[test]
fn min_angle_improves_a_jittered_grid() {
    let mut rng = Rng(5);
    let mut m = jittered_grid(&mut rng, 8, 0.35);
    let o = opts(&[], 20);
    let spec = Spec::parse(&o.criterion, &m).unwrap();
    let before = mesh_worst(&m, &spec);
    let rep = optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    let after = mesh_worst(&m, &spec);
    assert_eq!(rep.judged_by, "min-angle");
    assert!((rep.worst_before - before).abs() < 1e-12);
    assert!(after > before + 5.0, "min angle {before} -> {after} degrees");
    let visits: usize = rep.sweeps.iter().map(|s| s.visited).sum();
    assert!(rep.approximate * 50 <= visits, "{} approximate solves in {visits} visits", rep.approximate);
    assert!(rep.on_margin.is_empty());
    eprintln!("min angle {before:.3} -> {after:.3} degrees in {} sweeps ({:?})", rep.sweeps.len(), rep.stop);
}

#[test]
fn only_below_leaves_good_stars_alone() {
    let mut rng = Rng(6);
    let m0 = jittered_grid(&mut rng, 6, 0.3);
    let spec = Spec::parse(&[], &m0).unwrap();
    let worst = mesh_worst(&m0, &spec);
    // Nothing is below a threshold under the worst angle.
    let mut m = m0.clone();
    let o = SmoothOptions { only_below: Some(worst - 1.0), ..opts(&[], 5) };
    let rep = optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    assert_eq!(rep.stop, StopReason::NothingToDo);
    assert_eq!(m.coords(), m0.coords());
    // With a threshold slightly above the worst, only stars with an angle below it may move.
    let thr = worst + 3.0;
    let mut m = m0.clone();
    let o = SmoothOptions { only_below: Some(thr), ..opts(&[], 1) };
    let rep = optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    assert!(rep.sweeps[0].moved > 0);
    let star_min = |mm: &Mesh, v: usize| {
        mm.cells_of(v)
            .iter()
            .map(|&c| spec.report(cell_badness(mm, c as usize, &spec)))
            .fold(f64::INFINITY, f64::min)
    };
    for v in 0..m.n_vertices() {
        let moved = m.point::<2>(v) != m0.point::<2>(v);
        if moved {
            // Gauss-Seidel: a vertex is selected on the sweep's starting mesh.
            assert!(star_min(&m0, v) < thr, "vertex {v} moved although its star was at {}", star_min(&m0, v));
        }
    }
    assert!(rep.sweeps[0].visited < m.n_free());
}

#[test]
fn progress_can_interrupt() {
    let mut rng = Rng(7);
    let mut m = jittered_grid(&mut rng, 5, 0.3);
    let mut calls = 0;
    let r = optimal(&mut m, &opts(&[], 10), &mut |_: &SweepStats| {
        calls += 1;
        false
    });
    assert_eq!(r.unwrap_err(), Error::Interrupted);
    assert_eq!(calls, 1);
}

#[test]
fn quads_take_quad_criteria_and_refuse_the_others() {
    let coords = vec![0.0, 0.0, 1.0, 0.0, 2.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0];
    let quads = [0i64, 1, 4, 3, 1, 2, 5, 4];
    let (mut m, _) = Mesh::build(2, coords, &[(CellKind::Quad, &quads)], &BuildOptions::default()).unwrap();
    let e = optimal(&mut m, &opts(&[("max-aspect-ratio", 1.0)], 3), &mut |_: &SweepStats| true).unwrap_err();
    assert!(matches!(e, Error::Unsupported(_)), "{e}");
    optimal(&mut m, &opts(&[("min-angle", 1.0)], 3), &mut |_: &SweepStats| true).unwrap();
}

#[test]
fn size_only_criteria_report_margin_vertices() {
    // max-edge alone on a strongly jittered grid: where a star's enclosing-circle centre lies
    // outside its kernel the optimum sits on the margin (paper, Fig. 1b); mixing in min-angle
    // keeps every optimum strictly inside.
    let mut hits = 0;
    for seed in 0..10 {
        let mut rng = Rng(100 + seed);
        let m0 = jittered_grid(&mut rng, 6, 0.35);
        let mut m = m0.clone();
        let rep = optimal(&mut m, &opts(&[("max-edge", 1.0)], 3), &mut |_: &SweepStats| true).unwrap();
        hits += rep.on_margin.len();
        for &v in &rep.on_margin {
            assert!(!m.is_fixed(v));
        }
        let mut m = m0.clone();
        let rep =
            optimal(&mut m, &opts(&[("max-edge", 1.0), ("min-angle", 1.0)], 3), &mut |_: &SweepStats| true)
                .unwrap();
        assert!(rep.on_margin.is_empty(), "mixture on the margin at {:?}", rep.on_margin);
    }
    eprintln!("max-edge alone: {hits} margin vertices over 10 meshes");
}

#[test]
fn combined_never_inverts_and_never_lowers_the_min_angle() {
    use qcsmooth_core::smooth::optimal::combined;
    for seed in 0..4 {
        let mut rng = Rng(200 + seed);
        let mut m = jittered_grid(&mut rng, 8, 0.35);
        let o = SmoothOptions { method: Method::Combined, ..opts(&[], 8) };
        let spec = Spec::parse(&o.criterion, &m).unwrap();
        let before = mesh_worst(&m, &spec);
        let mut seen = Vec::new();
        let rep = combined(&mut m, &o, &mut |s: &SweepStats| {
            seen.push(s.sweep);
            true
        })
        .unwrap();
        for c in 0..m.n_cells() {
            assert_eq!(cell_validity(&m, c), Validity::Valid);
        }
        let after = mesh_worst(&m, &spec);
        assert!(after >= before, "min angle {before} -> {after}");
        assert!((rep.worst_before - before).abs() < 1e-12);
        // Sweep numbers run on across both phases.
        assert_eq!(seen, (1..=seen.len()).collect::<Vec<_>>());
        assert_eq!(rep.sweeps.len(), seen.len());
    }
}
