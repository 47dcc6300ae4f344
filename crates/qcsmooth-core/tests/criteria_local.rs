//! The criteria that are not quasi-convex (`min-dihedral`, `min-sine-dihedral`, `max-dihedral`,
//! `min-radius-ratio`): level functions against the classical measures, pieces against the
//! mesh-level badness, gradients by finite differences (3D and 4D), a sampled witness that
//! the sublevel sets are not convex, and the local placement (valid, never worse, at least as
//! good as each of its starts, deterministic, labelled local) on random stars and in sweeps of
//! a perturbed Kuhn grid.

mod spatial_common;
use spatial_common::{local_criteria, star, Rng};

use qcsmooth_core::criteria::placement::PlacementStatus;
use qcsmooth_core::criteria::spatial::local::{solve_local, surrogate_terms};
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::program::simplex_star_program_terms_into;
use qcsmooth_core::criteria::spatial::{
    place_simplex_vertex, simplex_badness, simplex_star_program, SimplexProgram, SpatialPiece,
};
use qcsmooth_core::criteria::{catalogue, Criterion, PlaceOptions, Spec};
use qcsmooth_core::mesh::generate::{grid_boundary, kuhn_grid, perturb_points};
use qcsmooth_core::mesh::{BuildOptions, CellKind};
use qcsmooth_core::options::{Method, SmoothOptions};
use qcsmooth_core::qcp::{self, Family, FamilyKind};
use qcsmooth_core::quality::{simplex as sx, tetra};
use qcsmooth_core::smooth::optimal::{combined, optimal};
use qcsmooth_core::Mesh;

fn spec(items: &[(Criterion, f64)], m: &Mesh) -> Spec {
    let v: Vec<(String, f64)> = items.iter().map(|(c, w)| (c.name().to_string(), *w)).collect();
    Spec::parse(&v, m).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + a.abs().max(b.abs()))
}

fn random_tet(rng: &mut Rng) -> [[f64; 3]; 4] {
    loop {
        let p = [0; 4].map(|_| [rng.unif(-1.0, 1.0), rng.unif(-1.0, 1.0), rng.unif(-1.0, 1.0)]);
        if tetra::mean_ratio(&p) > 0.1 && tetra::six_signed_volume(&p) > 0.0 {
            return p;
        }
    }
}

fn regular_simplex<const D: usize>() -> Vec<[f64; D]> {
    // The standard simplex's vertices e_0..e_D in R^{D+1}, expressed in an orthonormal basis
    // of the hyperplane Σ = 1 (Gram–Schmidt on e_i − e_0), side √2: scaled to side 1.
    let n = D + 1;
    let pts: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| (i == j) as u8 as f64).collect()).collect();
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for i in 1..n {
        let mut u: Vec<f64> = (0..n).map(|j| pts[i][j] - pts[0][j]).collect();
        for b in &basis {
            let c: f64 = u.iter().zip(b).map(|(a, b)| a * b).sum();
            for j in 0..n {
                u[j] -= c * b[j];
            }
        }
        let l = u.iter().map(|a| a * a).sum::<f64>().sqrt();
        basis.push(u.iter().map(|a| a / l).collect());
    }
    let mut out: Vec<[f64; D]> = pts
        .iter()
        .map(|p| {
            let mut q = [0.0; D];
            for k in 0..D {
                q[k] = p.iter().zip(&basis[k]).map(|(a, b)| a * b).sum::<f64>() / 2f64.sqrt();
            }
            q
        })
        .collect();
    if sx::det_volume(&out) < 0.0 {
        out.swap(0, 1);
    }
    out
}

#[test]
fn reported_values_are_the_classical_measures() {
    let mut rng = Rng(31);
    for _ in 0..300 {
        let p = random_tet(&mut rng);
        let ang = tetra::dihedral_angles(&p);
        let min_d = ang.iter().copied().fold(f64::INFINITY, f64::min);
        let max_d = ang.iter().copied().fold(0.0, f64::max);
        let min_sin = ang.iter().map(|a| a.sin()).fold(f64::INFINITY, f64::min);
        let checks = [
            (Criterion::MinDihedral, min_d.to_degrees()),
            (Criterion::MaxDihedral, max_d.to_degrees()),
            (Criterion::MinSineDihedral, min_sin),
            (Criterion::MinRadiusRatio, tetra::radius_ratio(&p)),
        ];
        for (c, want) in checks {
            let t = simplex_badness(c, &p, 0.7);
            let got = c.report_in(t, 3);
            assert!(rel(got, want) < 1e-10, "{}: {got} vs {want}", c.name());
            assert!(rel(c.report(t), want) < 1e-10, "{}: report in 3D", c.name());
            assert!(rel(c.badness_of_in(got, 3), t) < 1e-9, "{}: badness_of_in inverts report_in", c.name());
        }
    }
}

#[test]
fn the_regular_simplex_has_badness_one_in_3d_to_6d() {
    fn check<const D: usize>() {
        let p = regular_simplex::<D>();
        for c in local_criteria() {
            let t = simplex_badness(c, &p, 1.0);
            assert!((t - 1.0).abs() < 1e-9, "{} in {D}D: {t}", c.name());
        }
    }
    check::<3>();
    check::<4>();
    check::<5>();
    check::<6>();
}

#[test]
fn four_simplex_measures_match_the_general_formulas() {
    // In 4D the mesh-level badness uses `quality::simplex`: check it against the angles
    // between the facet normals and the radius ratio from the circumcentre by least squares.
    let mut rng = Rng(5);
    let mut n = 0;
    while n < 100 {
        let p: Vec<[f64; 4]> = (0..5).map(|_| [0; 4].map(|_| rng.unif(-1.0, 1.0))).collect();
        if sx::det_volume(&p) <= 1e-2 {
            continue;
        }
        n += 1;
        let mut min_a = f64::INFINITY;
        for i in 0..5 {
            for j in i + 1..5 {
                let (a, b) = (sx::facet_normal(&p, i), sx::facet_normal(&p, j));
                let d: f64 = (0..4).map(|k| a[k] * b[k]).sum();
                let la = (0..4).map(|k| a[k] * a[k]).sum::<f64>().sqrt();
                let lb = (0..4).map(|k| b[k] * b[k]).sum::<f64>().sqrt();
                min_a = min_a.min((-d / (la * lb)).clamp(-1.0, 1.0).acos());
            }
        }
        let t = simplex_badness(Criterion::MinDihedral, &p, 1.0);
        assert!(rel(Criterion::MinDihedral.report_in(t, 4), min_a.to_degrees()) < 1e-8);
    }
}

/// A random point of the program's kernel (within the unit ball of the local frame).
fn kernel_point<const D: usize>(rng: &mut Rng, prog: &SimplexProgram<D>) -> [f64; D] {
    loop {
        let y = [0; D].map(|_| rng.unif(-1.0, 1.0));
        if prog.kernel_slack(&y) > 0.0 {
            return y;
        }
    }
}

fn kuhn_mesh(d: usize, n: usize, amount: f64, seed: u64) -> Mesh {
    let (mut c, t) = kuhn_grid(d, n);
    perturb_points(&mut c, d, &t, &grid_boundary(d, n), amount, seed);
    let kind = CellKind::simplex(d).unwrap();
    Mesh::build(d, c, &[(kind, &t)], &BuildOptions::default()).unwrap().0
}

/// The program's max of pieces equals the star's mesh-level worst at sampled kernel points,
/// and every local piece's gradient matches central differences.
fn pieces_and_gradients<const D: usize>(m: &Mesh, v: usize, rng: &mut Rng, samples: usize) {
    for c in local_criteria() {
        let s = spec(&[(c, 1.0)], m);
        let prog: SimplexProgram<D> = simplex_star_program(m, v, &s);
        assert!(prog.pieces.iter().any(|p| p.kind() == FamilyKind::NotQuasiConvex), "{}", c.name());
        for _ in 0..samples {
            let y = kernel_point(rng, &prog);
            let want = simplex_star_badness::<D>(m, v, Some(prog.to_global(&y)), &s);
            let got = prog.objective(&y).max(prog.floor);
            assert!(rel(got, want) < 1e-9, "{} ({D}D): program {got} vs mesh {want}", c.name());
            for p in &prog.pieces {
                let (q, g) = p.value_grad(&y);
                assert!(rel(q, p.value(&y)) < 1e-12);
                let h = 1e-6;
                for i in 0..D {
                    let (mut a, mut b) = (y, y);
                    a[i] += h;
                    b[i] -= h;
                    let fd = (p.value(&a) - p.value(&b)) / (2.0 * h);
                    assert!(
                        (fd - g[i]).abs() <= 1e-5 * (1.0 + fd.abs().max(g[i].abs()) + q.abs()),
                        "{} ({D}D) {:?}: d/dx{i} {} vs fd {fd}",
                        c.name(),
                        p.role,
                        g[i]
                    );
                }
            }
        }
    }
}

#[test]
fn pieces_match_the_mesh_level_badness_and_their_gradients_in_3d() {
    let mut rng = Rng(7);
    for k in 0..12 {
        let m = star(&mut rng, k % 3 == 0, k % 4 == 1);
        pieces_and_gradients::<3>(&m, 0, &mut rng, 6);
    }
}

#[test]
fn pieces_match_the_mesh_level_badness_and_their_gradients_in_4d() {
    let m = kuhn_mesh(4, 2, 0.25, 3);
    let mut rng = Rng(8);
    let v = (0..m.n_vertices()).find(|&v| !m.is_fixed(v)).unwrap();
    pieces_and_gradients::<4>(&m, v, &mut rng, 4);
}

/// The batched evaluations of a program's pieces (the dihedral pieces of one simplex share
/// its facet normals; in 3D one pass per tetrahedron) give every piece's `value_grad` bit for
/// bit, and the max of the values (capped: exact below the cap).
fn batched_equals_per_piece<const D: usize>(m: &Mesh, v: usize, rng: &mut Rng, samples: usize) {
    let mut specs: Vec<Spec> = local_criteria().into_iter().map(|c| spec(&[(c, 1.0)], m)).collect();
    specs.push(spec(&[(Criterion::MinDihedral, 1.0), (Criterion::MinSineDihedral, 0.5)], m));
    specs.push(spec(&[(Criterion::MinSineDihedral, 1.0), (Criterion::MaxEdge, 0.3)], m));
    for s in specs {
        let prog: SimplexProgram<D> = simplex_star_program(m, v, &s);
        let (mut vals, mut grads) = (Vec::new(), Vec::new());
        for _ in 0..samples {
            let y = kernel_point(rng, &prog);
            let max = Family::value_grad_all(&prog.pieces, &y, &mut vals, &mut grads);
            let each: Vec<(f64, [f64; D])> = prog.pieces.iter().map(|p| p.value_grad(&y)).collect();
            assert_eq!(vals.len(), each.len());
            for (i, (q, g)) in each.iter().enumerate() {
                assert_eq!(vals[i].to_bits(), q.to_bits(), "{} ({D}D) piece {i}", s.name());
                assert_eq!(grads[i].map(f64::to_bits), g.map(f64::to_bits), "{} ({D}D) piece {i}", s.name());
            }
            let want = each.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(max.map(f64::to_bits), Some(want.to_bits()));
            let by_value = prog.pieces.iter().map(|p| p.value(&y)).fold(prog.floor, f64::max);
            assert_eq!(Family::max_value(&prog.pieces, &y, prog.floor).to_bits(), by_value.to_bits());
            // capped: exact below the cap, at least the cap from it on
            let capped = |cap: f64| SpatialPiece::max_value_capped(&prog.pieces, &y, prog.floor, cap);
            let (lo, hi) = (by_value - 0.5 * by_value.abs() - 0.1, by_value + 0.5 * by_value.abs() + 0.1);
            assert_eq!(capped(hi).to_bits(), by_value.to_bits());
            assert!(capped(by_value) >= by_value && capped(lo) >= lo);
        }
    }
}

#[test]
fn batched_piece_evaluation_equals_the_per_piece_one() {
    let mut rng = Rng(9);
    for k in 0..6 {
        let m = star(&mut rng, k % 3 == 0, k % 4 == 1);
        batched_equals_per_piece::<3>(&m, 0, &mut rng, 4);
    }
    let m = kuhn_mesh(4, 2, 0.25, 3);
    let v = (0..m.n_vertices()).find(|&v| !m.is_fixed(v)).unwrap();
    batched_equals_per_piece::<4>(&m, v, &mut rng, 3);
}

#[test]
fn the_dihedral_pieces_are_not_quasi_convex() {
    // A witness per criterion: two kernel points whose midpoint is worse than both, for one
    // piece of a star (so the catalogue's "not quasi-convex" label is earned).
    let mut rng = Rng(21);
    for c in [
        Criterion::MinDihedral,
        Criterion::MinSineDihedral,
        Criterion::MaxDihedral,
        Criterion::MinRadiusRatio,
    ] {
        let mut found = false;
        'stars: for _ in 0..40 {
            let m = star(&mut rng, false, false);
            let prog: SimplexProgram<3> = simplex_star_program(&m, 0, &spec(&[(c, 1.0)], &m));
            for _ in 0..400 {
                let (a, b) = (kernel_point(&mut rng, &prog), kernel_point(&mut rng, &prog));
                let mid = [0, 1, 2].map(|i| 0.5 * (a[i] + b[i]));
                for p in prog.pieces.iter().filter(|p| p.kind() == FamilyKind::NotQuasiConvex) {
                    let (qa, qb, qm) = (p.value(&a), p.value(&b), p.value(&mid));
                    if qm > qa.max(qb) * (1.0 + 1e-6) + 1e-9 {
                        found = true;
                        break 'stars;
                    }
                }
            }
        }
        assert!(found, "{}: no sampled witness of non-quasi-convexity", c.name());
    }
}

#[test]
fn the_catalogue_marks_them_local() {
    for info in catalogue() {
        let c = Criterion::from_name(info.name).unwrap();
        if local_criteria().contains(&c) {
            assert!(!info.quasi_convex && info.dims == vec![3, 4, 5, 6], "{}", info.name);
        }
    }
    assert_eq!(local_criteria().len(), 4);
}

fn specs_of(m: &Mesh) -> Vec<Spec> {
    let mut out: Vec<Spec> = local_criteria().into_iter().map(|c| spec(&[(c, 1.0)], m)).collect();
    out.push(spec(&[(Criterion::MinDihedral, 1.0), (Criterion::MinSolidAngle, 0.5)], m));
    out.push(spec(&[(Criterion::MinSineDihedral, 1.0), (Criterion::MaxEdge, 0.3)], m));
    out
}

#[test]
fn local_placements_are_valid_never_worse_and_at_least_as_good_as_every_start() {
    let mut rng = Rng(41);
    let mut moved = 0;
    let mut total = 0;
    for k in 0..30 {
        let m = star(&mut rng, k % 5 == 0, k % 7 == 3);
        for s in specs_of(&m) {
            total += 1;
            let p = place_simplex_vertex::<3>(&m, 0, &s, &PlaceOptions::default()).unwrap();
            assert!(p.local && !p.verified, "{}: labelled local", s.name());
            assert!(matches!(
                p.status,
                PlacementStatus::MovedApproximate | PlacementStatus::Unsolved | PlacementStatus::Rejected
            ));
            assert!(p.t <= p.t_before, "{}: worse {} > {}", s.name(), p.t, p.t_before);
            let mut mm = m.clone();
            mm.set_point(0, p.x);
            mm.check_invariants().unwrap();
            assert_eq!(simplex_star_badness::<3>(&mm, 0, None, &s), p.t);
            if p.status.moved() {
                moved += 1;
                assert!(p.t < p.t_before);
            }
            // Deterministic.
            let again = place_simplex_vertex::<3>(&m, 0, &s, &PlaceOptions::default()).unwrap();
            assert_eq!(again.x, p.x);
            // The best start wins: the local optimum is no worse than the surrogate's optimum
            // or the current position, by the program's own objective.
            let prog: SimplexProgram<3> = simplex_star_program(&m, 0, &s);
            let mut terms = Vec::new();
            surrogate_terms(s.terms(), 3, &mut terms);
            let mut sur = SimplexProgram::default();
            simplex_star_program_terms_into(&m, 0, &s, &terms, &mut sur);
            let ys = qcp::solve(&sur.pieces, &sur.kernel, [0.0; 3], &Default::default()).x;
            let sol = solve_local(&prog, Some(ys));
            let t = prog.objective(&sol.x);
            assert!(t <= prog.objective(&[0.0; 3]) && t <= prog.objective(&ys), "{}", s.name());
            assert!(prog.kernel_slack(&sol.x) >= 0.0);
        }
    }
    assert!(moved * 2 > total, "most random stars improve: {moved} of {total}");
}

fn opts(items: &[(Criterion, f64)], sweeps: usize, method: Method) -> SmoothOptions {
    SmoothOptions {
        method,
        criterion: items.iter().map(|(c, w)| (c.name().to_string(), *w)).collect(),
        sweeps,
        ..Default::default()
    }
}

#[test]
fn sweeps_on_a_perturbed_kuhn_grid_never_lose_and_are_deterministic() {
    for (items, method) in [
        (vec![(Criterion::MinDihedral, 1.0)], Method::Optimal),
        (vec![(Criterion::MinSineDihedral, 1.0)], Method::Combined),
        (vec![(Criterion::MinDihedral, 1.0), (Criterion::MinSolidAngle, 0.5)], Method::Optimal),
        (vec![(Criterion::MinRadiusRatio, 1.0)], Method::Optimal),
        (vec![(Criterion::MaxDihedral, 1.0)], Method::Optimal),
    ] {
        let base = kuhn_mesh(3, 5, 0.3, 11);
        let o = opts(&items, 4, method);
        let s = Spec::parse(&o.criterion, &base).unwrap();
        let worst = |m: &Mesh| {
            (0..m.n_cells())
                .map(|c| qcsmooth_core::criteria::cell_badness(m, c, &s))
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let before = worst(&base);
        let mut m = base.clone();
        let mut log = Vec::new();
        let run = if method == Method::Optimal { optimal } else { combined };
        let rep = run(&mut m, &o, &mut |st| {
            log.push(st.worst);
            true
        })
        .unwrap();
        m.check_invariants().unwrap();
        let after = worst(&m);
        assert!(after < before, "{}: {after} vs {before}", s.name());
        if method == Method::Optimal {
            for w in log.windows(2) {
                assert!(!s.worse_than(w[1], w[0]), "{}: a sweep lost ground {:?}", s.name(), log);
            }
        }
        assert!(rep.local > 0, "{}: placements counted as local", s.name());
        let mut m2 = base.clone();
        run(&mut m2, &o, &mut |_| true).unwrap();
        for v in 0..m.n_vertices() {
            assert_eq!(m.point::<3>(v), m2.point::<3>(v), "deterministic");
        }
    }
}
