//! The criteria of tetrahedra: level functions against the independent measures of
//! `quality::tetra`, the pieces against the mesh-level badness, gradients, convexity of the
//! sublevel sets, and certified optima of random star-shaped polyhedra (solvers agree, no
//! sampled kernel point beats the optimum).

mod spatial_common;
use spatial_common::{external, spatial_criteria, star, Rng};

use qcsmooth_core::criteria::planar::place::{PlaceOptions, PlacementStatus, Solver};
use qcsmooth_core::criteria::spatial::place::simplex_star_badness;
use qcsmooth_core::criteria::spatial::{
    place_simplex_vertex, simplex_badness, simplex_star_program, SimplexProgram,
};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::qcp::{self, Family};
use qcsmooth_core::quality::{simplex as sx, tetra};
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
        if tetra::mean_ratio(&p) > 0.15 && tetra::six_signed_volume(&p) > 0.0 {
            return p;
        }
    }
}

#[test]
fn simplex_measures_match_the_tetrahedron_measures() {
    let mut rng = Rng(11);
    for _ in 0..300 {
        let p = random_tet(&mut rng);
        assert!(rel(sx::signed_volume(&p), tetra::signed_volume(&p)) < 1e-13);
        assert!(rel(sx::mean_ratio(&p), tetra::mean_ratio(&p)) < 1e-12);
        assert!(rel(sx::containing_radius(&p), tetra::containing_radius(&p)) < 1e-11);
        let fa = tetra::face_areas(&p);
        for (i, a) in fa.iter().enumerate() {
            assert!(rel(sx::facet_measure(&p, i), *a) < 1e-12);
        }
        // Dihedral angles: the same multiset.
        let mut ours: Vec<f64> = (0..4)
            .flat_map(|i| (i + 1..4).map(move |j| (i, j)))
            .map(|(i, j)| sx::dihedral_angle(&p, i, j))
            .collect();
        let mut theirs = tetra::dihedral_angles(&p).to_vec();
        ours.sort_by(f64::total_cmp);
        theirs.sort_by(f64::total_cmp);
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a - b).abs() < 1e-11, "{a} vs {b}");
        }
        for (i, s) in tetra::solid_angles(&p).iter().enumerate() {
            assert!((sx::solid_angle_3(&p, i) - s).abs() < 1e-11);
        }
    }
}

#[test]
fn regular_tetrahedron_has_badness_one_for_every_criterion() {
    let s = 1.0 / 2f64.sqrt();
    let p =
        [[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]].map(|q| q.map(|c| c * s));
    let p = if tetra::six_signed_volume(&p) > 0.0 { p } else { [p[1], p[0], p[2], p[3]] };
    let h = tetra::edge_lengths(&p)[0];
    for c in spatial_criteria() {
        let b = simplex_badness(c, &p, h);
        assert!((b - 1.0).abs() < 1e-12, "{}: {b}", c.name());
    }
}

#[test]
fn reported_values_are_the_classical_measures() {
    let mut rng = Rng(12);
    for _ in 0..100 {
        let p = random_tet(&mut rng);
        let h = 0.7;
        let deg = |r: f64| r.to_degrees();
        let min_dihedral = tetra::dihedral_angles(&p).iter().copied().fold(f64::INFINITY, f64::min);
        let max_dihedral = tetra::dihedral_angles(&p).iter().copied().fold(0.0, f64::max);
        let min_solid = tetra::solid_angles(&p).iter().copied().fold(f64::INFINITY, f64::min);
        let checks = [
            (Criterion::MinMeanRatio, tetra::mean_ratio(&p)),
            (Criterion::MinExternalDihedral, deg(min_dihedral)),
            (Criterion::MaxExternalDihedral, deg(max_dihedral)),
            (Criterion::MinSolidAngle, min_solid),
            (Criterion::MinInteriorSolidAngle, min_solid),
        ];
        for (c, want) in checks {
            let got = c.report(simplex_badness(c, &p, h));
            assert!(rel(got, want) < 1e-10, "{}: {got} vs {want}", c.name());
        }
        let edges = tetra::edge_lengths(&p);
        let lmax = edges.iter().copied().fold(0.0, f64::max);
        let v = tetra::signed_volume(&p);
        let abs = [
            (Criterion::MaxEdge, lmax),
            (Criterion::MinVolume, v),
            (Criterion::MaxVolume, v),
            (Criterion::MaxContainingRadius, tetra::containing_radius(&p)),
            (Criterion::MinAltitude, tetra::altitudes(&p).iter().copied().fold(f64::INFINITY, f64::min)),
            (Criterion::MaxTotalEdgeLength, edges.iter().sum()),
            (Criterion::MaxTotalFaceArea, tetra::face_areas(&p).iter().sum()),
            (Criterion::MaxFaceArea, tetra::face_areas(&p).iter().copied().fold(0.0, f64::max)),
        ];
        for (c, want) in abs {
            let got = c.absolute_in(simplex_badness(c, &p, h), h, 3);
            assert!(rel(got, want) < 1e-10, "{}: {got} vs {want}", c.name());
        }
    }
}

/// A random point of the program's kernel (within the unit ball of the local frame).
fn kernel_point(rng: &mut Rng, prog: &SimplexProgram<3>) -> [f64; 3] {
    loop {
        let y = [rng.unif(-1.0, 1.0), rng.unif(-1.0, 1.0), rng.unif(-1.0, 1.0)];
        if prog.kernel_slack(&y) > 0.0 {
            return y;
        }
    }
}

#[test]
fn pieces_reproduce_the_mesh_level_badness() {
    let mut rng = Rng(21);
    for k in 0..12 {
        let m = star(&mut rng, k % 3 == 0, k % 4 == 1);
        for c in spatial_criteria() {
            let s = spec(&[(c, 1.0)], &m);
            let prog = simplex_star_program::<3>(&m, 0, &s);
            for _ in 0..20 {
                let y = kernel_point(&mut rng, &prog);
                let obj = prog.objective_badness(&y);
                let mesh_level = simplex_star_badness::<3>(&m, 0, Some(prog.to_global(&y)), &s);
                if external(c) {
                    assert!(obj <= mesh_level * (1.0 + 1e-9) + 1e-12, "{}: {obj} > {mesh_level}", c.name());
                } else {
                    assert!(rel(obj, mesh_level) < 1e-9, "{}: {obj} vs {mesh_level}", c.name());
                }
            }
        }
    }
}

#[test]
fn piece_gradients_match_finite_differences() {
    let mut rng = Rng(22);
    for k in 0..6 {
        let m = star(&mut rng, false, k == 2);
        for c in spatial_criteria() {
            let s = spec(&[(c, 1.0)], &m);
            let prog = simplex_star_program::<3>(&m, 0, &s);
            for _ in 0..5 {
                let y = kernel_point(&mut rng, &prog);
                if prog.kernel_slack(&y) < 1e-3 {
                    continue;
                }
                for p in &prog.pieces {
                    let (v, g) = p.value_grad(&y);
                    let e = 1e-6;
                    for i in 0..3 {
                        let (mut a, mut b) = (y, y);
                        a[i] += e;
                        b[i] -= e;
                        let fd = (p.value(&a) - p.value(&b)) / (2.0 * e);
                        assert!(
                            (fd - g[i]).abs() <= 1e-5 * (1.0 + v.abs() + g[i].abs()),
                            "{} {:?}: fd {fd} vs {}",
                            c.name(),
                            p.role,
                            g[i]
                        );
                    }
                    if let Some(fr) = p.fractional(&y) {
                        assert!(rel(fr.n / fr.d, v) < 1e-12);
                        // (value_grad skips the Hessians, by the same operations)
                        let q = fr.n / fr.d;
                        let gq: [f64; 3] = std::array::from_fn(|i| (fr.gn[i] - q * fr.gd[i]) / fr.d);
                        assert_eq!((v.to_bits(), g.map(f64::to_bits)), (q.to_bits(), gq.map(f64::to_bits)));
                    }
                }
            }
        }
    }
}

#[test]
fn sublevel_sets_are_convex() {
    // Quasi-convexity along segments: a piece's value inside a segment of the kernel never
    // exceeds the larger of its end values.
    let mut rng = Rng(23);
    for k in 0..8 {
        let m = star(&mut rng, false, k % 3 == 0);
        for c in spatial_criteria() {
            let s = spec(&[(c, 1.0)], &m);
            let prog = simplex_star_program::<3>(&m, 0, &s);
            for _ in 0..30 {
                let (a, b) = (kernel_point(&mut rng, &prog), kernel_point(&mut rng, &prog));
                for p in &prog.pieces {
                    let (fa, fb) = (p.value(&a), p.value(&b));
                    let top = fa.max(fb);
                    for i in 1..32 {
                        let t = i as f64 / 32.0;
                        let y = [0, 1, 2].map(|k| a[k] + t * (b[k] - a[k]));
                        let v = p.value(&y);
                        assert!(
                            v <= top + 1e-9 * (1.0 + top.abs()),
                            "{} {:?}: {v} > {top}",
                            c.name(),
                            p.role
                        );
                    }
                }
            }
        }
    }
}

fn place(m: &Mesh, s: &Spec, solver: Solver) -> qcsmooth_core::criteria::spatial::SpatialPlacement<3> {
    place_simplex_vertex::<3>(m, 0, s, &PlaceOptions { solver, seed: 7 }).unwrap()
}

#[test]
fn optima_are_certified_and_the_solvers_agree() {
    let mut rng = Rng(31);
    let mut stars = 0;
    for k in 0..10 {
        let m = star(&mut rng, k % 4 == 0, k % 3 == 1);
        stars += 1;
        for c in spatial_criteria() {
            let s = spec(&[(c, 1.0)], &m);
            let lp = place(&m, &s, Solver::LpType);
            assert!(!lp.approximate, "{}: approximate", c.name());
            assert!(lp.verified, "{}: certificate did not verify", c.name());
            let re = place(&m, &s, Solver::Reference);
            assert!(rel(lp.t_opt, re.t_opt) < 1e-9, "{}: {} vs {}", c.name(), lp.t_opt, re.t_opt);
            let de = place(&m, &s, Solver::Descent);
            // The descent is no better than the global optimum, and close to it.
            assert!(de.t_opt >= lp.t_opt - 1e-9 * (1.0 + lp.t_opt.abs()), "{}: descent beat it", c.name());
            assert!(rel(lp.t_opt, de.t_opt) < 1e-4, "{}: {} vs descent {}", c.name(), lp.t_opt, de.t_opt);
            // Never worse than the start, and no sampled kernel point is better.
            assert!(lp.t_opt <= lp.t_before * (1.0 + 1e-12) + 1e-12);
            let prog = simplex_star_program::<3>(&m, 0, &s);
            for _ in 0..400 {
                let y = kernel_point(&mut rng, &prog);
                assert!(
                    prog.objective_badness(&y) >= lp.t_opt - 1e-9 * (1.0 + lp.t_opt.abs()),
                    "{}",
                    c.name()
                );
            }
        }
    }
    assert_eq!(stars, 10);
}

#[test]
fn mixtures_are_one_program_of_weighted_pieces() {
    let mut rng = Rng(41);
    let m = star(&mut rng, false, false);
    let items = [(Criterion::MinSolidAngle, 1.0), (Criterion::MaxEdge, 0.5), (Criterion::MinMeanRatio, 0.7)];
    let s = spec(&items, &m);
    let prog = simplex_star_program::<3>(&m, 0, &s);
    let singles: Vec<SimplexProgram<3>> =
        items.iter().map(|&(c, _)| simplex_star_program::<3>(&m, 0, &spec(&[(c, 1.0)], &m))).collect();
    for _ in 0..50 {
        let y = kernel_point(&mut rng, &prog);
        let want = singles
            .iter()
            .zip(&items)
            .map(|(p, (_, w))| w * p.objective_badness(&y))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(rel(prog.objective_badness(&y), want) < 1e-12);
    }
    let p = place(&m, &s, Solver::LpType);
    assert!(p.verified && matches!(p.status, PlacementStatus::Moved | PlacementStatus::Optimal));
    let _ = qcp::CERTIFICATE_TOL;
}

#[test]
fn planar_criteria_are_refused_on_tetrahedra_and_spatial_ones_on_triangles() {
    let mut rng = Rng(42);
    let m = star(&mut rng, false, false);
    let err = Spec::parse(&[("min-angle".to_string(), 1.0)], &m).unwrap_err().to_string();
    assert!(err.contains("min-angle") && err.contains("does not apply"), "{err}");
    let coords = vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0];
    let (tri, _) = Mesh::build(
        2,
        coords,
        &[(qcsmooth_core::CellKind::Triangle, &[0, 1, 2])],
        &qcsmooth_core::mesh::BuildOptions::default(),
    )
    .unwrap();
    let err = Spec::parse(&[("min-solid-angle".to_string(), 1.0)], &tri).unwrap_err().to_string();
    assert!(err.contains("min-solid-angle"), "{err}");
    // Shared names apply to both.
    assert!(Spec::parse(&[("max-edge".to_string(), 1.0)], &m).is_ok());
    assert!(Spec::parse(&[("max-edge".to_string(), 1.0)], &tri).is_ok());
    // The default criterion of tetrahedra.
    assert_eq!(
        Spec::parse(&[], &m).unwrap().terms()[0].0,
        qcsmooth_core::criteria::DEFAULT_SPATIAL_CRITERION
    );
}
