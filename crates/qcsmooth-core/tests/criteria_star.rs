//! Star programs: the local frame, the shrunk kernel, the mesh-level badness and Spec parsing.

mod criteria_common;
use criteria_common::{jittered_grid, random_star, Rng};

use qcsmooth_core::criteria::{cell_badness, star_badness, star_program, Criterion, Spec, KERNEL_MARGIN};
use qcsmooth_core::mesh::validity::star_valid_at;
use qcsmooth_core::mesh::BuildOptions;
use qcsmooth_core::{CellKind, Error, Mesh};

fn spec(items: &[(&str, f64)], m: &Mesh) -> Spec {
    let v: Vec<(String, f64)> = items.iter().map(|(n, w)| (n.to_string(), *w)).collect();
    Spec::parse(&v, m).unwrap()
}

fn all_single_specs(m: &Mesh) -> Vec<Spec> {
    let mut out: Vec<Spec> = Criterion::for_dim(2)
        // (a sum, placed by the Weber solver: tests/criteria_weber.rs)
        .filter(|&c| c != Criterion::MinTotalEdgeLength)
        .map(|c| spec(&[(c.name(), 1.0)], m))
        .collect();
    out.push(spec(&[("min-angle", 1.0), ("max-edge", 0.7), ("min-area", 0.3)], m));
    out
}

#[test]
fn program_objective_equals_star_badness() {
    let mut rng = Rng(31);
    for _ in 0..200 {
        let m = random_star(&mut rng);
        for s in all_single_specs(&m) {
            let p = star_program(&m, 0, &s).unwrap();
            let want = star_badness(&m, 0, None, &s);
            let got = p.objective(&[0.0, 0.0]);
            assert!((got - want).abs() <= 1e-11 * want.abs().max(1.0), "{}: {got} vs {want}", s.name());
            for _ in 0..20 {
                let y = [rng.unif(-1.5, 1.5), rng.unif(-1.5, 1.5)];
                let x = p.to_global(&y);
                if star_valid_at(&m, 0, &x) {
                    let want = star_badness(&m, 0, Some(x), &s);
                    let got = p.objective(&y);
                    assert!(
                        (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                        "{}: {got} vs {want}",
                        s.name()
                    );
                }
            }
        }
    }
}

#[test]
fn shrunk_kernel_is_inside_the_valid_region_and_holds_the_current_position() {
    let mut rng = Rng(32);
    let s_default = |m: &Mesh| spec(&[], m);
    for _ in 0..300 {
        let m = random_star(&mut rng);
        let s = s_default(&m);
        let p = star_program(&m, 0, &s).unwrap();
        assert_eq!(p.kernel.len(), m.cells_of(0).len());
        assert!((p.margin - KERNEL_MARGIN).abs() <= 1e-15, "fresh spec: h_v is the current h");
        // The current position is always inside the shrunk kernel; a line is moved in by the
        // margin, or by the current clearance when that is smaller.
        assert!(p.kernel_slack(&[0.0, 0.0]) >= 0.0, "current position outside the shrunk kernel");
        for (hs, &c) in p.kernel.iter().zip(m.cells_of(0)) {
            let n = m.cell(c as usize);
            let k = n.iter().position(|&u| u == 0).unwrap();
            let (a, b): ([f64; 2], [f64; 2]) =
                (m.point(n[(k + 1) % 3] as usize), m.point(n[(k + 2) % 3] as usize));
            let (a, b) = (p.to_local(&a), p.to_local(&b));
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            let clearance = ((b[0] - a[0]) * (0.0 - a[1]) - (b[1] - a[1]) * (0.0 - a[0])) / l;
            let slack = -hs.violation(&[0.0, 0.0]);
            let want = (clearance - p.margin).max(0.0);
            assert!((slack - want).abs() <= 1e-12, "slack {slack} vs {want}");
        }
        let mut inside = 0;
        for i in 0..400 {
            let r = if i % 2 == 0 { 2.5 } else { 0.1 };
            let y = [rng.unif(-r, r), rng.unif(-r, r)];
            let x = p.to_global(&y);
            let slack = p.kernel_slack(&y);
            let valid = star_valid_at(&m, 0, &x);
            if slack >= 0.0 {
                inside += 1;
                assert!(valid, "a point of the shrunk kernel must keep the star valid");
                assert!(p.objective(&y).is_finite());
            }
            if valid {
                // Validity means the point is on the right side of every fixed-edge line.
                assert!(slack >= -p.margin - 1e-12, "valid point outside the unshrunk kernel: slack {slack}");
            }
        }
        assert!(inside > 0, "no sample fell in the shrunk kernel");
    }
}

#[test]
fn cell_badness_is_infinite_for_inverted_cells() {
    let mut rng = Rng(33);
    let mut m = jittered_grid(&mut rng, 3, 0.2);
    let s = spec(&[("min-angle", 1.0)], &m);
    for c in 0..m.n_cells() {
        assert!(cell_badness(&m, c, &s).is_finite());
    }
    // Push interior vertex 5 far away: some of its cells invert.
    let p: [f64; 2] = m.point(5);
    m.set_point(5, [p[0] + 5.0, p[1] + 5.0]);
    let inf = m.cells_of(5).iter().filter(|&&c| cell_badness(&m, c as usize, &s) == f64::INFINITY).count();
    assert!(inf > 0);
}

#[test]
fn single_criterion_reports_in_its_unit() {
    let mut rng = Rng(34);
    let m = jittered_grid(&mut rng, 3, 0.0);
    // Right isosceles triangles of the unit grid: min angle 45 degrees, longest edge sqrt 2.
    let s = spec(&[("min-angle", 2.0)], &m);
    for c in 0..m.n_cells() {
        let v = s.report(cell_badness(&m, c, &s));
        assert!((v - 45.0).abs() < 1e-10, "{v}");
    }
    let s = spec(&[("max-edge", 1.0)], &m);
    for c in 0..m.n_cells() {
        let v = s.absolute(cell_badness(&m, c, &s), c);
        assert!((v - 2f64.sqrt()).abs() < 1e-12, "{v}");
        let r = s.report(cell_badness(&m, c, &s));
        assert!((r - 2f64.sqrt() / s.cell_scale(c)).abs() < 1e-12, "{r}");
    }
    assert_eq!(s.unit(), "rel");
    assert!(!s.higher_is_better());
    let mix = spec(&[("min-angle", 1.0), ("max-edge", 1.0)], &m);
    assert_eq!(mix.unit(), "badness");
    assert!(mix.worse_than(2.0, 1.5) && !mix.worse_than(1.0, 1.5));
    let s = spec(&[("min-angle", 1.0)], &m);
    assert!(s.worse_than(20.0, 30.0) && !s.worse_than(40.0, 30.0));
}

#[test]
fn spec_parse_rejects_bad_input_with_clear_messages() {
    let mut rng = Rng(35);
    let m = jittered_grid(&mut rng, 2, 0.1);
    let parse = |items: &[(&str, f64)]| {
        let v: Vec<(String, f64)> = items.iter().map(|(n, w)| (n.to_string(), *w)).collect();
        Spec::parse(&v, &m)
    };
    let e = parse(&[("min-angel", 1.0)]).unwrap_err();
    assert!(
        matches!(e, Error::InvalidOption(_))
            && e.to_string().contains("min-angel")
            && e.to_string().contains("min-angle"),
        "{e}"
    );
    for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = parse(&[("min-angle", w)]).unwrap_err();
        assert!(e.to_string().contains("weight"), "{e}");
    }
    let e = parse(&[("max-edge", 1.0), ("max-edge", 2.0)]).unwrap_err();
    assert!(e.to_string().contains("more than once"), "{e}");
    let s = parse(&[]).unwrap();
    assert_eq!(s.terms(), &[(Criterion::MinAngle, 1.0)]);
    assert!(!e.to_string().contains('\n'));
}

#[test]
fn quads_are_refused_naming_criterion_and_kind() {
    let coords = vec![0.0, 0.0, 1.0, 0.0, 2.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 1.0];
    let quads = [0i64, 1, 4, 3, 1, 2, 5, 4];
    let (m, _) = Mesh::build(2, coords, &[(CellKind::Quad, &quads)], &BuildOptions::default()).unwrap();
    let e = Spec::parse(&[("max-aspect-ratio".to_string(), 1.0)], &m).unwrap_err();
    assert!(matches!(e, Error::Unsupported(_)));
    let msg = e.to_string();
    assert!(msg.contains("max-aspect-ratio") && msg.contains("quad"), "{msg}");
}

#[test]
fn cell_scale_is_the_mean_of_vertex_edge_scales() {
    let mut rng = Rng(36);
    let m = jittered_grid(&mut rng, 4, 0.2);
    let s = spec(&[("max-edge", 1.0)], &m);
    for c in 0..m.n_cells() {
        let want: f64 = m.cell(c).iter().map(|&u| m.mean_edge_length(u as usize)).sum::<f64>() / 3.0;
        assert!((s.cell_scale(c) - want).abs() < 1e-14);
    }
}
