//! Optimal placement of one vertex: certificates, the stay rule, agreement of the drivers,
//! sampling, the kernel margin.

mod criteria_common;
use criteria_common::{place_and_verify_on_pieces, random_star, Rng};

use qcsmooth_core::criteria::{
    place_vertex, place_vertex_with, star_badness, star_program, Criterion, PieceId, PlaceOptions,
    PlacementStatus, Solver, Spec,
};
use qcsmooth_core::mesh::validity::star_valid_at;
use qcsmooth_core::Mesh;

fn spec(items: &[(&str, f64)], m: &Mesh) -> Spec {
    let v: Vec<(String, f64)> = items.iter().map(|(n, w)| (n.to_string(), *w)).collect();
    Spec::parse(&v, m).unwrap()
}

fn specs(m: &Mesh) -> Vec<Spec> {
    let mut out: Vec<Spec> = Criterion::for_dim(2)
        // (a sum, placed by the Weber solver: tests/criteria_weber.rs)
        .filter(|&c| c != Criterion::MinTotalEdgeLength)
        .map(|c| spec(&[(c.name(), 1.0)], m))
        .collect();
    out.push(spec(&[("min-angle", 1.0), ("max-edge", 0.7), ("min-area", 0.3)], m));
    out.push(spec(&[("max-aspect-ratio", 0.5), ("max-containing-radius", 1.0)], m));
    out.push(spec(&[("min-angle", 1.0), ("max-angle", 1.0)], m));
    // Not quasi-convex and not all circles: local descent.
    out.push(spec(&[("max-angle", 1.0), ("min-inradius", 0.5)], m));
    out
}

/// Placements whose solve was only approximate or whose certificate did not verify, per
/// criterion, over `stars` random stars; every placement must respect the acceptance rules.
fn certificate_stats(stars: usize, seed: u64) -> (usize, usize, usize, usize) {
    let mut rng = Rng(seed);
    let (mut n, mut moved, mut approx, mut unverified, mut local) = (0, 0, 0, 0, 0);
    for _ in 0..stars {
        let m = random_star(&mut rng);
        for s in specs(&m) {
            let p = place_vertex(&m, 0, &s, 1).unwrap();
            n += 1;
            approx += p.approximate as usize;
            local += p.local as usize;
            assert_eq!(
                p.local,
                !s.global(),
                "{}: local descent exactly for the specs that are neither quasi-convex nor lifted",
                s.name()
            );
            unverified += (!p.approximate && !p.local && !p.verified) as usize;
            // The certificate also holds on the general pieces (the circle solver's is checked
            // at run time on the circle families it was given).
            let (o, on_pieces) = place_and_verify_on_pieces(&m, 0, &s);
            assert_eq!((o.x, o.verified), (p.x, p.verified), "{}", s.name());
            // (A lifted optimum at the program's floor, e.g. a circumradius at its least value L/2,
            // is certified by the floor: there the gradient of the piece is the rounding of
            // its vanishing part, not a stationarity residual.)
            let floor = star_program(&m, 0, &s).unwrap().floor;
            let at_floor = s.lifted() && (p.t_opt - floor).abs() <= 1e-9 * (1.0 + floor.abs());
            if p.verified && !at_floor {
                let r = on_pieces.expect("a verified placement has an optimal solution");
                assert!(r.is_ok(), "{}: not a certificate of the general program: {r:?}", s.name());
            }
            assert!(p.t <= p.t_before, "{}: worst rose {} -> {}", s.name(), p.t_before, p.t);
            // The star's worst before the move, taken from the program's ring: the mesh-level
            // value, bit for bit.
            let t_mesh = star_badness(&m, 0, None, &s);
            assert_eq!(p.t_before.to_bits(), t_mesh.to_bits(), "{}: t_before", s.name());
            assert!(p.basis.len() <= 3 && p.basis.len() == p.lambda.len());
            // The basis is named by the general program's pieces at its indices, whichever
            // solver served it (the circle solver builds no pieces).
            let prog = star_program(&m, 0, &s).unwrap();
            let named: Vec<PieceId> = p
                .basis
                .iter()
                .map(|&i| PieceId {
                    cell: prog.pieces[i].cell as usize,
                    criterion: prog.pieces[i].criterion,
                    role: prog.pieces[i].role,
                })
                .collect();
            assert_eq!(p.basis_pieces[..], named[..], "{}", s.name());
            assert!(
                p.status != PlacementStatus::Rejected,
                "{}: the solver's point failed the exact checks",
                s.name()
            );
            if p.status.moved() {
                moved += !p.local as usize;
                assert!(star_valid_at(&m, 0, &p.x));
                // The accepted value is the star's badness where the vertex goes.
                let t = star_badness(&m, 0, Some([p.x[0], p.x[1]]), &s);
                assert_eq!(t, p.t);
                assert!(
                    (p.t - p.t_opt).abs() <= 1e-9 * (1.0 + p.t.abs()),
                    "{}: {} vs {}",
                    s.name(),
                    p.t,
                    p.t_opt
                );
            }
            if p.approximate || p.local {
                assert!(!p.verified);
                assert!(matches!(p.status, PlacementStatus::MovedApproximate | PlacementStatus::Unsolved));
            } else {
                assert!(matches!(p.status, PlacementStatus::Moved | PlacementStatus::Optimal));
            }
        }
    }
    assert!(local > 0);
    (n - local, moved, approx, unverified)
}

#[test]
fn every_certificate_verifies() {
    let (n, moved, approx, unverified) = certificate_stats(150, 41);
    eprintln!("{n} placements: {moved} moved, {approx} approximate, {unverified} optimal but not verified");
    assert!(moved > n / 2, "only {moved}/{n} placements moved");
    // The solver's residual failure rate on these stars (mostly tied optima of min-altitude):
    // a regression guard, measured by `examples/placement_stats.rs`.
    assert!(approx * 50 <= n, "{approx}/{n} approximate solves");
    assert!(unverified * 200 <= n, "{unverified}/{n} optimal results whose certificate did not verify");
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
            if p.approximate || p.local {
                // From an uncertified point a better one may exist; but never a worse move.
                assert!(q.t <= q.t_before);
                m.set_point(0, old);
                continue;
            }
            assert!(
                !q.status.moved(),
                "{}: placed again it {:?} (t {} -> {})",
                s.name(),
                q.status,
                q.t_before,
                q.t_opt
            );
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
    assert_eq!(p.x, m.point::<2>(1));
    assert_eq!(p.t_before.to_bits(), star_badness(&m, 1, None, &s).to_bits());
    assert!(place_vertex(&m, 99, &s, 1).is_err());
}

#[test]
fn optimum_beats_sampling_of_the_shrunk_kernel() {
    let mut rng = Rng(44);
    for _ in 0..100 {
        let m = random_star(&mut rng);
        for s in specs(&m) {
            let p = place_vertex(&m, 0, &s, 1).unwrap();
            if !p.verified {
                continue;
            }
            let prog = star_program(&m, 0, &s).unwrap();
            for i in 0..400 {
                let r = if i % 2 == 0 { 2.0 } else { 0.2 };
                let y = [rng.unif(-r, r), rng.unif(-r, r)];
                if prog.kernel_slack(&y) < 0.0 {
                    continue;
                }
                let f = prog.objective(&y);
                assert!(
                    p.t_opt <= f + 1e-9 * (1.0 + f.abs()),
                    "{}: sample {f} beats optimum {}",
                    s.name(),
                    p.t_opt
                );
            }
        }
    }
}

#[test]
fn drivers_agree() {
    let mut rng = Rng(45);
    let (mut n, mut close, mut worst_gap) = (0usize, 0usize, 0.0f64);
    for _ in 0..16 {
        let m = random_star(&mut rng);
        for s in specs(&m) {
            let lp = place_vertex(&m, 0, &s, 1).unwrap();
            let rf =
                place_vertex_with(&m, 0, &s, &PlaceOptions { solver: Solver::Reference, seed: 7 }).unwrap();
            let de =
                place_vertex_with(&m, 0, &s, &PlaceOptions { solver: Solver::Descent, seed: 7 }).unwrap();
            let scale = 1.0 + lp.t_opt.abs();
            if !lp.verified {
                continue;
            }
            if rf.verified {
                assert!(
                    (lp.t_opt - rf.t_opt).abs() <= 1e-9 * scale,
                    "{}: lp {} vs reference {}",
                    s.name(),
                    lp.t_opt,
                    rf.t_opt
                );
            }
            // A certified optimum is global: the descent method can never beat it ...
            assert!(
                lp.t_opt <= de.t_opt + 1e-9 * scale,
                "{}: descent {} below lp {}",
                s.name(),
                de.t_opt,
                lp.t_opt
            );
            // ... and, on a quasi-convex program, usually reaches it (it can stall at kinks of the
            // max of curved pieces; on the lifted ones it is a local method).
            if !s.quasi_convex() {
                continue;
            }
            let gap = (de.t_opt - lp.t_opt) / scale;
            worst_gap = worst_gap.max(gap);
            n += 1;
            close += (gap <= 1e-6) as usize;
        }
    }
    eprintln!("descent within 1e-6 of lp-type on {close}/{n}; largest relative gap {worst_gap:.2e}");
    assert!(close * 10 >= n * 7, "descent agrees on only {close}/{n}");
    assert!(worst_gap <= 1e-2, "descent stalls {worst_gap:.2e} above the optimum");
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
