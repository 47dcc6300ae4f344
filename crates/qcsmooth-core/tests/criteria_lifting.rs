//! The exact planar programs of the lifting (`max-angle`, `max-circumradius` and their
//! mixtures with circle criteria): on random stars, the placement is never worse than a dense
//! sampling of the star's (shrunk) kernel refined by a pattern search, nor than the local
//! descent; its certificate verifies, and the independent check rejects a wrong lower level.

mod criteria_common;
use criteria_common::{random_star, Rng};

use qcsmooth_core::criteria::planar::place::LIFT_BOX;
use qcsmooth_core::criteria::{
    place_vertex_in, place_vertex_with, star_badness, star_program, PlaceOptions, PlaceWorkspace, Solver,
    Spec,
};
use qcsmooth_core::qcp::{self, LiftedCertificate};
use qcsmooth_core::Mesh;

fn spec(items: &[(&str, f64)], m: &Mesh) -> Spec {
    let v: Vec<(String, f64)> = items.iter().map(|(n, w)| (n.to_string(), *w)).collect();
    Spec::parse(&v, m).unwrap()
}

/// The best star badness found by sampling the shrunk kernel on an n × n grid over its
/// bounding box (from the kernel's own vertices), then refining the best few samples by a
/// compass search that stays in the kernel: an upper bound of the global optimum that owes
/// nothing to the lifting.
fn oracle(m: &Mesh, s: &Spec, n: usize) -> f64 {
    let prog = star_program(m, 0, s).unwrap();
    // Bounding box of the kernel polygon: the pairwise crossings of its lines inside it.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let k = &prog.kernel;
    for i in 0..k.len() {
        for j in i + 1..k.len() {
            let (a, b) = (k[i], k[j]);
            let det = a.a[0] * b.a[1] - a.a[1] * b.a[0];
            if det.abs() < 1e-14 {
                continue;
            }
            let y = [(a.b * b.a[1] - b.b * a.a[1]) / det, (a.a[0] * b.b - b.a[0] * a.b) / det];
            if prog.kernel_slack(&y) >= -1e-12 {
                for d in 0..2 {
                    lo[d] = lo[d].min(y[d]);
                    hi[d] = hi[d].max(y[d]);
                }
            }
        }
    }
    let f = |y: &[f64; 2]| {
        if prog.kernel_slack(y) < 0.0 {
            return f64::INFINITY;
        }
        star_badness(m, 0, Some(prog.to_global(y)), s)
    };
    let mut samples: Vec<(f64, [f64; 2])> = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let y = [
                lo[0] + (hi[0] - lo[0]) * i as f64 / n as f64,
                lo[1] + (hi[1] - lo[1]) * j as f64 / n as f64,
            ];
            let v = f(&y);
            if v.is_finite() {
                samples.push((v, y));
            }
        }
    }
    samples.push((f(&[0.0, 0.0]), [0.0, 0.0]));
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = samples[0].0;
    let step0 = (hi[0] - lo[0]).max(hi[1] - lo[1]) / n as f64;
    for &(v0, y0) in samples.iter().take(6) {
        let (mut v, mut y, mut h) = (v0, y0, step0);
        while h > 1e-10 {
            let mut moved = false;
            for d in [
                [1.0, 0.0],
                [-1.0, 0.0],
                [0.0, 1.0],
                [0.0, -1.0],
                [0.7, 0.7],
                [-0.7, 0.7],
                [0.7, -0.7],
                [-0.7, -0.7],
            ] {
                let z = [y[0] + h * d[0], y[1] + h * d[1]];
                let w = f(&z);
                if w < v {
                    (v, y, moved) = (w, z, true);
                    break;
                }
            }
            if !moved {
                h *= 0.5;
            }
        }
        best = best.min(v);
    }
    best
}

fn lifted_specs(m: &Mesh) -> Vec<Spec> {
    vec![
        spec(&[("max-angle", 1.0)], m),
        spec(&[("max-circumradius", 1.0)], m),
        spec(&[("min-angle", 1.0), ("max-angle", 1.0)], m),
        spec(&[("max-angle", 1.0), ("max-edge", 0.6)], m),
        spec(&[("max-circumradius", 1.0), ("min-angle", 0.5)], m),
        spec(&[("max-angle", 1.0), ("max-aspect-ratio", 0.4), ("max-area", 0.3)], m),
    ]
}

/// Counts over the placements checked by [`check_star`].
#[derive(Default, Debug)]
struct Stats {
    n: usize,
    /// Certificates that did not verify (the placement is still judged by the exact
    /// acceptance test; the certificate's failure is the lifting's to report).
    unverified: usize,
    /// The local descent ended worse than the lifting.
    local_worse: usize,
    /// Largest (exact − oracle), negative when the lifting beats the sampling.
    worst_gap: f64,
    /// Feasibility tests of the searches, in all.
    tests: usize,
}

/// One placement by the lifting, checked: exact (not local), never worse than the sampling
/// oracle nor the local descent; a verified certificate's lower level is refuted a little
/// above the optimum and confirmed a little below by the independent exhaustive test.
fn check_star(m: &Mesh, s: &Spec, grid: usize, st: &mut Stats) {
    let mut ws = PlaceWorkspace::new();
    let opts = PlaceOptions { solver: Solver::LpType, seed: 1 };
    let t_before = star_badness(m, 0, None, s);
    let o = place_vertex_in(m, 0, s, &opts, &mut ws, t_before).unwrap();
    assert!(s.lifted() && !o.local, "{}: not solved by the lifting", s.name());
    assert!(o.t <= o.t_before, "{}: worst rose", s.name());
    st.n += 1;
    let (fams, _, sol, cert) = ws.lifted().expect("solved by the lifting");
    st.tests += cert.tests;
    let kernel = &ws.prog.kernel;
    let verified = qcp::verify_lifted(fams, kernel, LIFT_BOX, sol, &cert, qcp::CERTIFICATE_TOL);
    assert_eq!(verified.is_ok(), o.verified, "{}", s.name());
    if let Err(e) = &verified {
        st.unverified += 1;
        eprintln!("{}: {e} (t {}, lower {}, {} tests)", s.name(), sol.t, cert.t_lower, cert.tests);
    } else {
        // The independent exhaustive test finds no point a little below the lower level, and
        // a point a little above the optimum (whose level is then at most that).
        let gap = 1e-7 * (1.0 + sol.t.abs());
        assert!(
            qcp::crossing_point_at(fams, kernel, LIFT_BOX, cert.t_lower - gap).is_none(),
            "{}: a feasible point below the certified lower level",
            s.name()
        );
        if let Some(above) = qcp::crossing_point_at(fams, kernel, LIFT_BOX, sol.t + gap) {
            let level = fams.iter().map(|f| qcp::Family::value(f, &above)).fold(f64::NEG_INFINITY, f64::max);
            assert!(level <= sol.t + 1.001 * gap, "{}: the point found above is at level {level}", s.name());
        }
        let wrong = LiftedCertificate { t_lower: sol.t + gap, ..cert };
        assert!(qcp::verify_lifted(fams, kernel, LIFT_BOX, sol, &wrong, 1.0).is_err());
    }
    let t_exact = o.t_opt;
    let t_oracle = oracle(m, s, grid);
    let local = place_vertex_with(m, 0, s, &PlaceOptions { solver: Solver::Descent, seed: 1 }).unwrap();
    let t_local = if local.t_opt.is_finite() { local.t_opt } else { local.t_before };
    let tol = 1e-9 * (1.0 + t_exact.abs());
    assert!(
        t_exact <= t_oracle + tol,
        "{}: exact {t_exact} worse than the sampling oracle {t_oracle}",
        s.name()
    );
    assert!(t_exact <= t_local + tol, "{}: exact {t_exact} worse than local descent {t_local}", s.name());
    st.local_worse += (t_local > t_exact + 1e-7 * (1.0 + t_exact.abs())) as usize;
    st.worst_gap = st.worst_gap.max(t_exact - t_oracle);
}

#[test]
fn max_angle_never_worse_than_sampling_or_local() {
    let mut rng = Rng(27);
    let mut st = Stats { worst_gap: f64::NEG_INFINITY, ..Stats::default() };
    for _ in 0..2000 {
        let m = random_star(&mut rng);
        check_star(&m, &spec(&[("max-angle", 1.0)], &m), 24, &mut st);
    }
    eprintln!("max-angle: {st:?}");
    assert!(st.unverified * 100 <= st.n, "{}/{} certificates did not verify", st.unverified, st.n);
}

#[test]
fn lifted_mixtures_never_worse_than_sampling_or_local() {
    let mut rng = Rng(2705);
    let mut st = Stats { worst_gap: f64::NEG_INFINITY, ..Stats::default() };
    for _ in 0..150 {
        let m = random_star(&mut rng);
        for s in lifted_specs(&m) {
            check_star(&m, &s, 24, &mut st);
        }
    }
    eprintln!("mixtures: {st:?}");
    assert!(st.unverified * 100 <= st.n, "{}/{} certificates did not verify", st.unverified, st.n);
}

/// Reported placements: a `max-angle` spec is exact (not local) and verified; mixing it with a
/// criterion whose regions are not circles (here `min-inradius`) stays local.
#[test]
fn lifting_only_where_every_region_is_a_circle() {
    let mut rng = Rng(5);
    let m = random_star(&mut rng);
    let p = place_vertex_with(&m, 0, &spec(&[("max-angle", 1.0)], &m), &PlaceOptions::default()).unwrap();
    assert!(!p.local && p.verified);
    let mixed = spec(&[("max-angle", 1.0), ("min-inradius", 1.0)], &m);
    assert!(!mixed.lifted());
    let q = place_vertex_with(&m, 0, &mixed, &PlaceOptions::default()).unwrap();
    assert!(q.local && !q.verified);
}
