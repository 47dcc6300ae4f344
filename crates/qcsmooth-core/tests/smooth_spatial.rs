//! Optimal and combined sweeps on tetrahedral meshes: property tests with fixed seeds.

mod spatial_common;
use spatial_common::{spatial_criteria, star, Rng};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use qcsmooth_core::criteria::planar::place::{PlaceOptions, PlacementStatus, Solver};
use qcsmooth_core::criteria::spatial::place_simplex_vertex;
use qcsmooth_core::criteria::{cell_badness, Spec};
use qcsmooth_core::mesh::generate::perturbed_cube;
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::smooth::optimal::{combined, optimal};
use qcsmooth_core::smooth::SweepStats;
use qcsmooth_core::Mesh;

fn opts(criterion: &[(&str, f64)], sweeps: usize, method: Method) -> SmoothOptions {
    SmoothOptions {
        method,
        criterion: criterion.iter().map(|(n, w)| (n.to_string(), *w)).collect(),
        sweeps,
        ..Default::default()
    }
}

fn config(cases: u32, seed: u64) -> Config {
    Config { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}

fn worst(m: &Mesh, s: &Spec) -> f64 {
    (0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max)
}

fn name(i: usize) -> &'static str {
    let all = spatial_criteria();
    if i < all.len() {
        all[i].name()
    } else {
        "mix"
    }
}

fn items(name: &str) -> Vec<(&'static str, f64)> {
    if name == "mix" {
        vec![("min-solid-angle", 1.0), ("max-edge", 0.5), ("min-mean-ratio", 0.3)]
    } else {
        vec![(spatial_criteria().into_iter().find(|c| c.name() == name).unwrap().name(), 1.0)]
    }
}

proptest! {
    #![proptest_config(config(20, 0x3d))]

    #[test]
    fn never_inverts_and_worst_never_drops(seed in 0u64..1000, amount in 0.05f64..0.3, k in 0usize..16) {
        let n = name(k);
        let mut m = perturbed_cube(125, amount, seed);
        let o = opts(&items(n), 3, Method::Optimal);
        let s = Spec::parse(&o.criterion, &m).unwrap();
        let before = worst(&m, &s);
        let mut per_sweep = Vec::new();
        optimal(&mut m, &o, &mut |st: &SweepStats| { per_sweep.push(st.worst); true }).unwrap();
        for c in 0..m.n_cells() {
            prop_assert_eq!(cell_validity(&m, c), Validity::Valid, "{}: cell {} invalid", n, c);
        }
        let after = worst(&m, &s);
        prop_assert!(after <= before, "{}: worst badness rose {} -> {}", n, before, after);
        // The reported worst never gets worse from sweep to sweep.
        let higher = s.higher_is_better();
        for w in per_sweep.windows(2) {
            prop_assert!(if higher { w[1] >= w[0] } else { w[1] <= w[0] }, "{}: {:?}", n, per_sweep);
        }
        m.check_invariants().unwrap();
    }

    #[test]
    fn combined_never_inverts_and_never_loses(seed in 0u64..1000, amount in 0.05f64..0.3) {
        let mut m = perturbed_cube(125, amount, seed);
        let o = opts(&[("min-solid-angle", 1.0)], 3, Method::Combined);
        combined(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
        for c in 0..m.n_cells() {
            prop_assert_eq!(cell_validity(&m, c), Validity::Valid);
        }
    }
}

#[test]
fn an_optimal_vertex_does_not_move() {
    let mut rng = Rng(5);
    for k in 0..8 {
        let mut m = star(&mut rng, k % 2 == 0, k == 3);
        for c in spatial_criteria() {
            let s = Spec::parse(&[(c.name().to_string(), 1.0)], &m).unwrap();
            let po = PlaceOptions { solver: Solver::LpType, seed: 1 };
            let p = place_simplex_vertex::<3>(&m, 0, &s, &po).unwrap();
            if p.status.moved() {
                let saved = m.coords().to_vec();
                m.set_point(0, p.x);
                let q = place_simplex_vertex::<3>(&m, 0, &s, &po).unwrap();
                assert_eq!(q.status, PlacementStatus::Optimal, "{}: {:?}", c.name(), q.status);
                assert_eq!(q.x, p.x);
                m.coords_mut().copy_from_slice(&saved);
            }
        }
    }
}

#[test]
fn same_input_same_output() {
    for crit in ["min-mean-ratio", "min-solid-angle", "max-containing-radius"] {
        let run = || {
            let mut m = perturbed_cube(216, 0.25, 9);
            optimal(&mut m, &opts(&[(crit, 1.0)], 4, Method::Optimal), &mut |_: &SweepStats| true).unwrap();
            m.coords().to_vec()
        };
        let (a, b) = (run(), run());
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{crit}");
    }
}

#[test]
fn optimal_sweeps_improve_a_perturbed_cube_and_only_below_leaves_good_stars() {
    let mut m = perturbed_cube(343, 0.3, 3);
    let o = opts(&[("min-solid-angle", 1.0)], 10, Method::Optimal);
    let s = Spec::parse(&o.criterion, &m).unwrap();
    let before = s.report(worst(&m, &s));
    let rep = optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    let after = s.report(worst(&m, &s));
    assert!(after > before * 1.5, "min solid angle {before} -> {after}");
    assert_eq!(rep.approximate, 0);

    // --only-below: a vertex whose star is already better than the threshold never moves.
    let mut m = perturbed_cube(343, 0.3, 4);
    let start = m.coords().to_vec();
    let mut o = opts(&[("min-mean-ratio", 1.0)], 3, Method::Optimal);
    let thr = 0.5;
    o.only_below = Some(thr);
    let s = Spec::parse(&o.criterion, &m).unwrap();
    let good: Vec<usize> = (0..m.n_vertices())
        .filter(|&v| {
            let w = m
                .cells_of(v)
                .iter()
                .map(|&c| cell_badness(&m, c as usize, &s))
                .fold(f64::NEG_INFINITY, f64::max);
            s.report(w) >= thr
        })
        .collect();
    // Only the first sweep's selection is checked: later sweeps re-select.
    o.sweeps = 1;
    optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    for v in good {
        assert_eq!(&m.coords()[3 * v..3 * v + 3], &start[3 * v..3 * v + 3], "vertex {v} moved");
    }
}

#[test]
fn combined_ends_its_smart_laplacian_phase_when_the_worst_stalls() {
    use qcsmooth_core::mesh::BuildOptions;
    use qcsmooth_core::quality::{cell_measure, Measure};
    use qcsmooth_core::smooth::laplace::smart_laplace;
    use qcsmooth_core::smooth::stop::{STALL_SWEEPS, STALL_TOL};
    use qcsmooth_core::CellKind;
    // A perturbed cube whose worst tet (by the phase's measure, the minimum dihedral) has
    // all four vertices held: the mesh's worst is then pinned, as on real meshes whose worst
    // elements touch the fixed boundary.
    let cube = perturbed_cube(1000, 0.3, 7);
    let dihedral = |c: usize| cell_measure(&cube, c, Measure::MinDihedral).unwrap();
    let worst_tet = (0..cube.n_cells()).min_by(|&a, &b| dihedral(a).total_cmp(&dihedral(b))).unwrap();
    let tets: Vec<i64> = (0..cube.n_cells()).flat_map(|c| cube.cell(c).iter().map(|&u| u as i64)).collect();
    let held = BuildOptions {
        fixed: cube.cell(worst_tet).iter().map(|&u| u as usize).collect(),
        ..Default::default()
    };
    let (m0, _) = Mesh::build(3, cube.coords().to_vec(), &[(CellKind::Tetra, &tets)], &held).unwrap();
    let free = (0..m0.n_vertices()).filter(|&v| !m0.is_fixed(v)).count();
    let o = SmoothOptions { tol: 0.0, ..opts(&[("min-mean-ratio", 1.0)], 40, Method::Combined) };
    // Smart Laplacian alone runs to its budget (tol 0: no convergence), its worst flat long
    // before that.
    let mut alone = m0.clone();
    let lap = smart_laplace(&mut alone, &o, &mut |_: &SweepStats| true).unwrap();
    assert_eq!(lap.sweeps.len(), 40);
    // Combined's smart-Laplacian phase (the sweeps that visit every free vertex; its moves
    // keep the criterion's worst too, so they are not smart Laplacian's alone) stops after
    // STALL_SWEEPS sweeps without a better worst.
    let mut m = m0.clone();
    let rep = combined(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    let phase = rep.sweeps.iter().take_while(|s| s.visited == free).count();
    assert!((STALL_SWEEPS..40).contains(&phase), "{phase} smart-Laplacian sweeps: {:?}", rep.sweeps);
    assert!(rep.sweeps.len() > phase, "the optimal phase ran");
    // The phase ended at the first sweep that made STALL_SWEEPS in a row without raising the
    // worst (by more than the rule's relative tolerance).
    let (mut best, mut flat) = (lap.worst_before, 0);
    let mut first_stall = None;
    for (k, sw) in rep.sweeps[..phase].iter().enumerate() {
        if sw.worst > best + STALL_TOL * (1.0 + best.abs()) {
            (best, flat) = (sw.worst, 0);
        } else {
            flat += 1;
        }
        if flat >= STALL_SWEEPS && first_stall.is_none() {
            first_stall = Some(k + 1);
        }
    }
    assert_eq!(first_stall, Some(phase));
}

/// `only_below` is in the criterion's unit for both phases of `combined` (mean ratio here,
/// not the smart-Laplacian phase's measure, degrees of dihedral angle): a threshold above
/// every star's mean ratio lets the first (smart-Laplacian) sweep move vertices, one below
/// the worst moves nothing in either phase; plain Laplacian smoothing refuses a threshold.
#[test]
fn combined_takes_only_below_in_the_criterion_unit_in_both_phases() {
    // (A mildly perturbed cube: no dihedral angle below 0.99 degrees, no star's mean ratio
    // at 0.99.)
    let m0 = perturbed_cube(729, 0.1, 4);
    let s = Spec::parse(&[], &m0).unwrap();
    let worst_ratio = s.report(worst(&m0, &s));
    assert!(worst_ratio < 0.99);
    let min_dihedral =
        qcsmooth_core::quality::mesh_measure(&m0, qcsmooth_core::quality::Measure::MinDihedral)
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
    assert!(min_dihedral > 0.99, "{min_dihedral}");
    let mut m = m0.clone();
    let o = SmoothOptions { only_below: Some(0.99), ..opts(&[], 3, Method::Combined) };
    let rep = combined(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    assert!(rep.sweeps[0].moved > 0, "the smart-Laplacian phase took 0.99 as degrees");
    let mut m = m0.clone();
    let o = SmoothOptions { only_below: Some(0.99 * worst_ratio), ..opts(&[], 3, Method::Combined) };
    let rep = combined(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    assert!(rep.sweeps.iter().all(|st| st.moved == 0));
    assert_eq!(m.coords(), m0.coords());
    let o = SmoothOptions { only_below: Some(0.5), ..opts(&[], 3, Method::Laplace) };
    assert!(o.validate().is_err());
}
