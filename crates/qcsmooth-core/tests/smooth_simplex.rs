//! Simplex meshes of dimension 4 and 5 (perturbed Kuhn triangulations of hypercube grids):
//! the mesh model (boundary, validity, invariants), certified placements that agree with the
//! other solvers and beat sampling, and sweeps that never invert and never lower the worst.

use qcsmooth_core::criteria::planar::place::{PlaceOptions, Solver};
use qcsmooth_core::criteria::spatial::{place_simplex_vertex, simplex_star_program};
use qcsmooth_core::criteria::{cell_badness, Spec};
use qcsmooth_core::geom::SplitMix64;
use qcsmooth_core::mesh::generate::{grid_boundary, kuhn_grid, perturb_points};
use qcsmooth_core::mesh::validity::{cell_validity, Validity};
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::quality::{mesh_measure, Measure};
use qcsmooth_core::smooth::optimal::optimal;
use qcsmooth_core::smooth::{smooth, SweepStats};
use qcsmooth_core::{CellKind, Mesh};

fn grid(d: usize, n: usize, amount: f64, seed: u64) -> Mesh {
    let (mut c, t) = kuhn_grid(d, n);
    perturb_points(&mut c, d, &t, &grid_boundary(d, n), amount, seed);
    let kind = CellKind::simplex(d).unwrap();
    Mesh::build(d, c, &[(kind, &t)], &BuildOptions::default()).unwrap().0
}

fn spec(name: &str, m: &Mesh) -> Spec {
    Spec::parse(&[(name.to_string(), 1.0)], m).unwrap()
}

fn worst(m: &Mesh, s: &Spec) -> f64 {
    (0..m.n_cells()).map(|c| cell_badness(m, c, s)).fold(f64::NEG_INFINITY, f64::max)
}

const CRITERIA: [&str; 11] = [
    "min-volume",
    "max-volume",
    "min-altitude",
    "max-external-altitude",
    "max-edge",
    "max-face-area",
    "max-total-edge-length",
    "max-total-face-area",
    "min-external-dihedral",
    "min-mean-ratio",
    "min-volume-length",
];

#[test]
fn kuhn_meshes_build_with_their_boundary_and_valid_cells() {
    for (d, n) in [(4, 3), (5, 2)] {
        let m = grid(d, n, 0.3, 1);
        m.check_invariants().unwrap();
        assert_eq!(m.dim(), d);
        // Interior grid points are exactly the free vertices.
        assert_eq!(m.n_free(), (n - 1).pow(d as u32));
        for c in 0..m.n_cells() {
            assert_eq!(cell_validity(&m, c), Validity::Valid);
        }
        // Volumes sum to the unit cube's.
        let v: f64 = mesh_measure(&m, Measure::Volume).iter().sum();
        assert!((v - 1.0).abs() < 1e-12, "{v}");
    }
}

#[test]
fn inverted_simplices_are_found_by_exact_predicates() {
    let (mut c, t) = kuhn_grid(4, 2);
    // Push the centre (the one interior point) across a facet of one of its simplices.
    let centre = (0..c.len() / 4).find(|&i| c[4 * i..4 * i + 4].iter().all(|&x| x == 0.5)).unwrap();
    c[4 * centre] = 1.4;
    let err = Mesh::build(4, c, &[(CellKind::Simplex4, &t)], &BuildOptions::default()).unwrap_err();
    assert!(err.to_string().contains("inverted"), "{err}");
}

#[test]
fn placements_in_4d_are_certified_agree_and_beat_sampling() {
    let m = grid(4, 3, 0.35, 7);
    let mut rng = SplitMix64(11);
    let free: Vec<usize> = (0..m.n_vertices()).filter(|&v| !m.is_fixed(v)).collect();
    for name in CRITERIA {
        let s = spec(name, &m);
        for &v in free.iter().step_by(3) {
            let po = |solver| PlaceOptions { solver, seed: 3 };
            let lp = place_simplex_vertex::<4>(&m, v, &s, &po(Solver::LpType)).unwrap();
            assert!(lp.verified, "{name} vertex {v}: not certified");
            let de = place_simplex_vertex::<4>(&m, v, &s, &po(Solver::Descent)).unwrap();
            let rel = (lp.t_opt - de.t_opt).abs() / (1.0 + lp.t_opt.abs());
            assert!(rel < 1e-5, "{name} vertex {v}: {} vs descent {}", lp.t_opt, de.t_opt);
            let prog = simplex_star_program::<4>(&m, v, &s);
            let mut checked = 0;
            while checked < 300 {
                let y = [0; 4].map(|_| rng.uniform(-0.6, 0.6));
                if prog.kernel_slack(&y) <= 0.0 {
                    continue;
                }
                checked += 1;
                let f = prog.objective_badness(&y);
                assert!(f >= lp.t_opt - 1e-9 * (1.0 + lp.t_opt.abs()), "{name}: sample {f} < {}", lp.t_opt);
            }
        }
    }
}

#[test]
fn sweeps_in_4d_and_5d_never_invert_and_never_lower_the_worst() {
    for (d, n, crit) in [(4, 3, "min-mean-ratio"), (4, 3, "max-edge"), (5, 2, "min-volume-length")] {
        let mut m = grid(d, n, 0.35, 5);
        let o = SmoothOptions {
            method: Method::Optimal,
            criterion: vec![(crit.to_string(), 1.0)],
            sweeps: 4,
            ..Default::default()
        };
        let s = Spec::parse(&o.criterion, &m).unwrap();
        let before = worst(&m, &s);
        let first = m.coords().to_vec();
        optimal(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
        for c in 0..m.n_cells() {
            assert_eq!(cell_validity(&m, c), Validity::Valid, "{crit} d = {d}");
        }
        assert!(worst(&m, &s) <= before, "{crit} d = {d}");
        m.check_invariants().unwrap();
        // Deterministic.
        let mut again = grid(d, n, 0.35, 5);
        assert_eq!(again.coords(), &first[..]);
        optimal(&mut again, &o, &mut |_: &SweepStats| true).unwrap();
        assert!(again.coords().iter().zip(m.coords()).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
    // The baselines run in any dimension too, and smart Laplacian never lowers min-dihedral.
    let mut m = grid(4, 3, 0.35, 6);
    let before = mesh_measure(&m, Measure::MinDihedral).into_iter().fold(f64::INFINITY, f64::min);
    let o = SmoothOptions { method: Method::SmartLaplace, sweeps: 3, ..Default::default() };
    smooth(&mut m, &o, &mut |_: &SweepStats| true).unwrap();
    let after = mesh_measure(&m, Measure::MinDihedral).into_iter().fold(f64::INFINITY, f64::min);
    assert!(after >= before, "{before} -> {after}");
}

#[test]
fn criteria_without_a_higher_dimensional_form_are_refused_with_a_pointer() {
    let m = grid(4, 2, 0.1, 1);
    for name in ["min-solid-angle", "min-interior-solid-angle", "min-angle"] {
        let e = Spec::parse(&[(name.to_string(), 1.0)], &m).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("does not apply"), "{e}");
    }
    let e = Spec::parse(&[("min-solid-angle".to_string(), 1.0)], &m).unwrap_err().to_string();
    assert!(e.contains("min-mean-ratio"), "{e}");
}
