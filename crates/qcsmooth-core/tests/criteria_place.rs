//! Optimal placement of one vertex: certificates, the stay rule, agreement of the drivers,
//! sampling, the kernel margin.

mod criteria_common;
use criteria_common::{random_star, Rng};

use qcsmooth_core::criteria::{
    place_vertex, place_vertex_with, star_badness, star_program, Criterion, PlaceOptions, PlacementStatus, Solver,
    Spec,
};
use qcsmooth_core::mesh::validity::star_valid_at;
use qcsmooth_core::Mesh;

fn spec(items: &[(&str, f64)], m: &Mesh) -> Spec {
    let v: Vec<(String, f64)> = items.iter().map(|(n, w)| (n.to_string(), *w)).collect();
    Spec::parse(&v, m).unwrap()
}

fn specs(m: &Mesh) -> Vec<Spec> {
    let mut out: Vec<Spec> = Criterion::ALL.iter().map(|c| spec(&[(c.name(), 1.0)], m)).collect();
    out.push(spec(&[("min-angle", 1.0), ("max-edge", 0.7), ("min-area", 0.3)], m));
    out.push(spec(&[("max-aspect-ratio", 0.5), ("max-containing-radius", 1.0)], m));
    out
}

#[test]
fn every_certificate_verifies() {
    let mut rng = Rng(41);
    let (mut n, mut moved) = (0, 0);
    for _ in 0..150 {
        let m = random_star(&mut rng);
        for s in specs(&m) {
            let p = place_vertex(&m, 0, &s, 1).unwrap();
            n += 1;
            assert!(!p.approximate, "{}: approximate solve", s.name());
            assert!(p.verified, "{}: certificate did not verify ({:?})", s.name(), p.status);
            assert!(p.t <= p.t_before, "{}: worst rose {} -> {}", s.name(), p.t_before, p.t);
            assert!(p.basis.len() <= 3 && p.basis.len() == p.lambda.len());
            assert!(matches!(p.status, PlacementStatus::Moved | PlacementStatus::Optimal), "{}: {:?}", s.name(), p.status);
            if p.status.moved() {
                moved += 1;
                assert!(star_valid_at(&m, 0, &p.x));
                // The accepted value is the star's badness where the vertex goes.
                let t = star_badness(&m, 0, Some([p.x[0], p.x[1]]), &s);
                assert_eq!(t, p.t);
                assert!((p.t - p.t_opt).abs() <= 1e-9 * (1.0 + p.t.abs()), "{}: {} vs {}", s.name(), p.t, p.t_opt);
            }
        }
    }
    assert!(moved > n / 2, "only {moved}/{n} placements moved");
}

#[test]
fn optimal_vertex_does_not_move() {
    let mut rng = Rng(42);
    for _ in 0..80 {
        let mut m = random_star(&mut rng);
        for s in specs(&m) {
            let p = place_vertex(&m, 0, &s, 1).unwrap();
            if !p.status.moved() {
                continue;
            }
            let old: [f64; 2] = m.point(0);
            m.set_point(0, [p.x[0], p.x[1]]);
            let q = place_vertex(&m, 0, &s, 1).unwrap();
            assert_eq!(q.status, PlacementStatus::Optimal, "{}: placed again it {:?} (t {} -> {})", s.name(), q.status, q.t_before, q.t_opt);
            assert_eq!(q.x, p.x, "an optimal vertex must not move");
            m.set_point(0, old);
        }
    }
}

#[test]
fn fixed_vertices_never_move() {
    let mut rng = Rng(43);
    let m = random_star(&mut rng);
    let s = spec(&[], &m);
    let p = place_vertex(&m, 1, &s, 1).unwrap();
    assert_eq!(p.status, PlacementStatus::Fixed);
    assert_eq!(p.x, m.point::<2>(1).to_vec());
    assert!(place_vertex(&m, 99, &s, 1).is_err());
}

#[test]
fn optimum_beats_sampling_of_the_shrunk_kernel() {
    let mut rng = Rng(44);
    for _ in 0..100 {
        let m = random_star(&mut rng);
        for s in specs(&m) {
            let p = place_vertex(&m, 0, &s, 1).unwrap();
            let prog = star_program(&m, 0, &s).unwrap();
            for i in 0..400 {
                let r = if i % 2 == 0 { 2.0 } else { 0.2 };
                let y = [rng.unif(-r, r), rng.unif(-r, r)];
                if prog.kernel_slack(&y) < 0.0 {
                    continue;
                }
                let f = prog.objective(&y);
                assert!(p.t_opt <= f + 1e-9 * (1.0 + f.abs()), "{}: sample {f} beats optimum {}", s.name(), p.t_opt);
            }
        }
    }
}

#[test]
fn drivers_agree() {
    let mut rng = Rng(45);
    let mut worst_gap: f64 = 0.0;
    for _ in 0..60 {
        let m = random_star(&mut rng);
        for s in specs(&m) {
            let lp = place_vertex(&m, 0, &s, 1).unwrap();
            let rf = place_vertex_with(&m, 0, &s, &PlaceOptions { solver: Solver::Reference, seed: 7 }).unwrap();
            let de = place_vertex_with(&m, 0, &s, &PlaceOptions { solver: Solver::Descent, seed: 7 }).unwrap();
            let scale = 1.0 + lp.t_opt.abs();
            assert!((lp.t_opt - rf.t_opt).abs() <= 1e-9 * scale, "{}: lp {} vs reference {}", s.name(), lp.t_opt, rf.t_opt);
            assert!(lp.t_opt <= de.t_opt + 1e-9 * scale, "{}: descent {} below lp {}", s.name(), de.t_opt, lp.t_opt);
            worst_gap = worst_gap.max((de.t_opt - lp.t_opt) / scale);
            assert!(de.t_opt - lp.t_opt <= 1e-6 * scale, "{}: descent {} vs lp {}", s.name(), de.t_opt, lp.t_opt);
        }
    }
    eprintln!("largest relative gap descent - lp-type: {worst_gap:.2e}");
}

#[test]
fn deterministic() {
    let mut rng = Rng(46);
    for _ in 0..30 {
        let m = random_star(&mut rng);
        for s in specs(&m) {
            let a = place_vertex(&m, 0, &s, 1).unwrap();
            let b = place_vertex(&m, 0, &s, 1).unwrap();
            assert_eq!(a, b);
        }
    }
}

#[test]
fn size_criteria_alone_can_sit_on_the_margin_and_mixing_removes_it() {
    let mut rng = Rng(47);
    let (mut size_margin, mut mixed_margin, mut n) = (0, 0, 0);
    for _ in 0..300 {
        let m = random_star(&mut rng);
        for c in ["max-edge", "max-perimeter", "max-containing-radius"] {
            n += 1;
            let p = place_vertex(&m, 0, &spec(&[(c, 1.0)], &m), 1).unwrap();
            if p.on_margin {
                size_margin += 1;
                let prog = star_program(&m, 0, &spec(&[(c, 1.0)], &m)).unwrap();
                let y = prog.to_local(&[p.x_opt[0], p.x_opt[1]]);
                assert!(prog.kernel_slack(&y).abs() < 1e-8, "on_margin but slack {}", prog.kernel_slack(&y));
            }
            let q = place_vertex(&m, 0, &spec(&[(c, 1.0), ("min-angle", 1.0)], &m), 1).unwrap();
            mixed_margin += q.on_margin as usize;
        }
    }
    eprintln!("on margin: size alone {size_margin}/{n}, mixed with min-angle {mixed_margin}/{n}");
    assert!(size_margin > 0, "no size-only optimum on the margin among {n} stars");
    assert_eq!(mixed_margin, 0);
}
