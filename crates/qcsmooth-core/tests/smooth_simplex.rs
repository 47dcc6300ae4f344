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
    for name in ["min-solid-angle", "min-angle"] {
        let e = Spec::parse(&[(name.to_string(), 1.0)], &m).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains("does not apply"), "{e}");
    }
    let e = Spec::parse(&[("min-solid-angle".to_string(), 1.0)], &m).unwrap_err().to_string();
    assert!(e.contains("min-interior-solid-angle") && e.contains("min-mean-ratio"), "{e}");
    // The interior solid angle applies up to 5D; a 6-simplex refuses it with a pointer.
    let mut c = vec![0.0; 7 * 6];
    for i in 0..6 {
        c[6 * (i + 1) + i] = 1.0;
    }
    let tri: Vec<i64> = (0..7).collect();
    let m6 = Mesh::build(6, c, &[(CellKind::Simplex6, &tri)], &BuildOptions::default()).unwrap().0;
    let e = Spec::parse(&[("min-interior-solid-angle".to_string(), 1.0)], &m6).unwrap_err().to_string();
    assert!(e.contains("does not apply") && e.contains("min-mean-ratio"), "{e}");
}

/// A perturbed cross-polytope star in R^D: a free vertex near the origin and the 2^D
/// simplices (x, ±r_1 e_1, .., ±r_D e_D), positively oriented.
fn cross_star<const D: usize>(seed: u64) -> Mesh {
    let mut rng = SplitMix64(seed);
    let mut c = vec![0.0; D];
    for x in c.iter_mut() {
        *x = rng.uniform(-0.05, 0.05);
    }
    // Off centre, so that the free vertex's own solid angles are poor.
    c[0] += 0.3;
    for i in 0..2 * D {
        let mut p = [0.0; D];
        for (k, pk) in p.iter_mut().enumerate() {
            *pk = rng.uniform(-0.2, 0.2);
            if k == i / 2 {
                *pk += if i % 2 == 0 { 1.0 } else { -1.0 } * rng.uniform(0.7, 1.3);
            }
        }
        c.extend_from_slice(&p);
    }
    let pt = |i: usize| -> [f64; D] { std::array::from_fn(|k| c[D * i + k]) };
    let mut cells: Vec<i64> = Vec::new();
    for mask in 0..(1usize << D) {
        let mut t: Vec<usize> =
            std::iter::once(0).chain((0..D).map(|k| 1 + 2 * k + (mask >> k & 1))).collect();
        let p: Vec<[f64; D]> = t.iter().map(|&i| pt(i)).collect();
        if qcsmooth_core::quality::simplex::signed_volume(&p) < 0.0 {
            t.swap(1, 2);
        }
        cells.extend(t.iter().map(|&i| i as i64));
    }
    let kind = CellKind::simplex(D).unwrap();
    Mesh::build(D, c, &[(kind, &cells)], &BuildOptions::default()).unwrap().0
}

/// The interior solid angle beyond 3D (an orthant probability by quadrature): its regions are
/// convex (Theorem 4; sampled), its placements certified, equal to the descent's and never
/// beaten by sampling the kernel, and its sweeps never invert nor lower the worst.
fn interior_solid_angle_star<const D: usize>(seed: u64) {
    let m = cross_star::<D>(seed);
    let s = spec("min-interior-solid-angle", &m);
    let mut rng = SplitMix64(seed + 100);
    let po = |solver| PlaceOptions { solver, seed: 3 };
    let lp = place_simplex_vertex::<D>(&m, 0, &s, &po(Solver::LpType)).unwrap();
    assert!(lp.verified, "d = {D}: not certified");
    assert!(lp.t <= lp.t_before, "d = {D}: {} -> {}", lp.t_before, lp.t);
    let de = place_simplex_vertex::<D>(&m, 0, &s, &po(Solver::Descent)).unwrap();
    let rel = (lp.t_opt - de.t_opt).abs() / (1.0 + lp.t_opt.abs());
    assert!(rel < 1e-5, "d = {D}: {} vs descent {}", lp.t_opt, de.t_opt);
    let prog = simplex_star_program::<D>(&m, 0, &s);
    let start = prog.objective_badness(&[0.0; D]);
    assert!(lp.t_opt < 0.9 * start, "d = {D}: the optimum {} does not beat the start {start}", lp.t_opt);
    let mut inside = Vec::new();
    while inside.len() < 100 {
        let y: [f64; D] = std::array::from_fn(|_| rng.uniform(-0.6, 0.6));
        if prog.kernel_slack(&y) <= 0.0 {
            continue;
        }
        let f = prog.objective_badness(&y);
        assert!(f >= lp.t_opt - 1e-9 * (1.0 + lp.t_opt.abs()), "d = {D}: sample {f} < {}", lp.t_opt);
        inside.push(y);
    }
    // Convex sublevel sets, piece by piece: the midpoint of two points of {q <= t} is in it.
    use qcsmooth_core::qcp::Family;
    for piece in &prog.pieces {
        for k in 0..inside.len() - 1 {
            let (a, b) = (inside[k], inside[k + 1]);
            let (qa, qb) = (piece.value(&a), piece.value(&b));
            let mid: [f64; D] = std::array::from_fn(|i| 0.5 * (a[i] + b[i]));
            assert!(piece.value(&mid) <= qa.max(qb) * (1.0 + 1e-12), "d = {D}: not quasi-convex");
        }
    }
    // A sweep: valid, the worst not lower, the free vertex's own angles better, deterministic.
    let o = SmoothOptions {
        method: Method::Optimal,
        criterion: vec![("min-interior-solid-angle".to_string(), 1.0)],
        sweeps: 2,
        ..Default::default()
    };
    let mut a = cross_star::<D>(seed);
    let before = worst(&a, &s);
    optimal(&mut a, &o, &mut |_: &SweepStats| true).unwrap();
    for c in 0..a.n_cells() {
        assert_eq!(cell_validity(&a, c), Validity::Valid);
    }
    assert!(worst(&a, &s) <= before, "d = {D}: the worst got worse");
    let own = |m: &Mesh| simplex_star_program::<D>(m, 0, &s).objective_badness(&[0.0; D]);
    assert!(own(&a) < 0.9 * start, "d = {D}: the sweep did not improve the free vertex's angles");
    let mut b = cross_star::<D>(seed);
    optimal(&mut b, &o, &mut |_: &SweepStats| true).unwrap();
    assert!(a.coords().iter().zip(b.coords()).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn interior_solid_angle_in_4d_and_5d() {
    interior_solid_angle_star::<4>(1);
    interior_solid_angle_star::<4>(2);
    interior_solid_angle_star::<5>(3);
}
