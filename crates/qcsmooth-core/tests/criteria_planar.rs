//! Planar triangle criteria: level functions against independent closed forms, gradients and
//! Hessians against finite differences, fractional forms, and the quasi-convexity sampling test
//! (segments inside the valid halfplane; the notes' section C method).

use qcsmooth_core::criteria::planar::{triangle_badness, triangle_pieces, PlanarPiece};
use qcsmooth_core::criteria::{catalogue, Criterion};
use qcsmooth_core::qcp::{Family, FamilyKind};

/// Small deterministic generator (splitmix64), so that every run samples the same points.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unif(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn d(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

fn angle_at(p: [f64; 2], q: [f64; 2], r: [f64; 2]) -> f64 {
    let u = [q[0] - p[0], q[1] - p[1]];
    let v = [r[0] - p[0], r[1] - p[1]];
    let c = (u[0] * v[0] + u[1] * v[1]) / ((u[0].hypot(u[1])) * (v[0].hypot(v[1])));
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

fn heron(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (p, q, r) = (d(a, b), d(x, a), d(x, b));
    0.25 * ((p + q + r) * (-p + q + r) * (p - q + r) * (p + q - r)).max(0.0).sqrt()
}

/// Smallest enclosing circle of three points by enumeration: the smallest of the three
/// diameter circles and the circumcircle that contains all points.
fn enclosing_radius(x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let pts = [x, a, b];
    let mut best = f64::INFINITY;
    let contains = |c: [f64; 2], r: f64| pts.iter().all(|p| d(*p, c) <= r * (1.0 + 1e-12));
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let c = [(pts[i][0] + pts[j][0]) / 2.0, (pts[i][1] + pts[j][1]) / 2.0];
        let r = d(pts[i], pts[j]) / 2.0;
        if contains(c, r) {
            best = best.min(r);
        }
    }
    // Circumcentre.
    let (ax, ay, bx, by, cx, cy) = (x[0], x[1], a[0], a[1], b[0], b[1]);
    let dd = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by));
    let ux =
        ((ax * ax + ay * ay) * (by - cy) + (bx * bx + by * by) * (cy - ay) + (cx * cx + cy * cy) * (ay - by))
            / dd;
    let uy =
        ((ax * ax + ay * ay) * (cx - bx) + (bx * bx + by * by) * (ax - cx) + (cx * cx + cy * cy) * (bx - ax))
            / dd;
    let r = d([ux, uy], x);
    if contains([ux, uy], r) {
        best = best.min(r);
    }
    best
}

/// The user value of each criterion on (x, a, b), computed independently of the crate.
fn oracle_value(c: Criterion, x: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let k = heron(x, a, b);
    let (l, la, lb) = (d(a, b), d(x, a), d(x, b));
    let lmax = l.max(la).max(lb);
    let (tx, ta, tb) = (angle_at(x, a, b), angle_at(a, b, x), angle_at(b, x, a));
    match c {
        Criterion::MinAngle => tx.min(ta).min(tb),
        Criterion::MaxExternalAngle => ta.max(tb),
        Criterion::MinArea | Criterion::MaxArea => k,
        Criterion::MinAltitude => 2.0 * k / lmax,
        Criterion::MaxExternalAltitude => 2.0 * k / l,
        Criterion::MaxEdge => lmax,
        Criterion::MaxAspectRatio => lmax / (2.0 * k / lmax),
        Criterion::MaxPerimeter | Criterion::MinTotalEdgeLength => l + la + lb,
        Criterion::MaxContainingRadius => enclosing_radius(x, a, b),
        Criterion::MinInradius => k / ((l + la + lb) / 2.0),
        Criterion::MinAreaLengthRatio => 4.0 * 3f64.sqrt() * k / (l * l + la * la + lb * lb),
        Criterion::MaxAngle => tx.max(ta).max(tb),
        Criterion::MaxCircumradius => l * la * lb / (4.0 * k),
        // Simplex criteria: not planar (the loops above take `Criterion::for_dim(2)`).
        _ => unreachable!("{} is not a planar criterion", c.name()),
    }
}

fn random_triangle(rng: &mut Rng) -> ([f64; 2], [f64; 2], [f64; 2]) {
    loop {
        let a = [rng.unif(-2.0, 2.0), rng.unif(-2.0, 2.0)];
        let b = [rng.unif(-2.0, 2.0), rng.unif(-2.0, 2.0)];
        let x = [rng.unif(-2.0, 2.0), rng.unif(-2.0, 2.0)];
        let area2 = (b[0] - a[0]) * (x[1] - a[1]) - (b[1] - a[1]) * (x[0] - a[0]);
        let lmax = d(a, b).max(d(x, a)).max(d(x, b));
        // Reasonably shaped (smallest angle above ~3 degrees) so closed forms are accurate.
        if area2 > 0.1 * lmax * lmax {
            return (x, a, b);
        }
    }
}

#[test]
fn level_functions_match_closed_forms() {
    let mut rng = Rng(11);
    for _ in 0..2000 {
        let (x, a, b) = random_triangle(&mut rng);
        let h = rng.unif(0.3, 3.0);
        for c in Criterion::for_dim(2) {
            let t = triangle_badness(c, x, a, b, h);
            let got = c.absolute(t, h);
            let want = oracle_value(c, x, a, b);
            let rel = (got - want).abs() / want.abs().max(1e-300);
            assert!(rel < 1e-9, "{}: report {got} vs closed form {want} (x {x:?} a {a:?} b {b:?})", c.name());
            let back = c.badness_of(c.report(t));
            assert!(
                (back - t).abs() <= 1e-9 * t.abs().max(1.0),
                "{}: badness_of(report(t)) = {back} != {t}",
                c.name()
            );
        }
    }
}

#[test]
fn equilateral_triangle_of_side_h_has_badness_one() {
    for h in [0.5, 1.0, 3.0] {
        let a = [0.0, 0.0];
        let b = [h, 0.0];
        let x = [h / 2.0, h * 3f64.sqrt() / 2.0];
        for c in Criterion::for_dim(2) {
            let t = triangle_badness(c, x, a, b, h);
            assert!((t - 1.0).abs() < 1e-12, "{}: {t}", c.name());
        }
    }
}

#[test]
fn inverted_triangle_has_infinite_badness() {
    for c in Criterion::for_dim(2) {
        assert_eq!(
            triangle_badness(c, [0.5, -0.5], [0.0, 0.0], [1.0, 0.0], 1.0),
            f64::INFINITY,
            "{}",
            c.name()
        );
        assert_eq!(
            triangle_badness(c, [0.5, 0.0], [0.0, 0.0], [1.0, 0.0], 1.0),
            f64::INFINITY,
            "{}",
            c.name()
        );
    }
}

/// Whether x is within `tol` of a regime switch of the containing circle (right angles).
fn near_right_angle(x: [f64; 2], a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    let dotp = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        let u = [q[0] - p[0], q[1] - p[1]];
        let v = [r[0] - p[0], r[1] - p[1]];
        (u[0] * v[0] + u[1] * v[1]) / (u[0].hypot(u[1]) * v[0].hypot(v[1]))
    };
    dotp(x, a, b).abs() < tol || dotp(a, b, x).abs() < tol || dotp(b, a, x).abs() < tol
}

fn pieces(c: Criterion, a: [f64; 2], b: [f64; 2], h: f64, w: f64) -> Vec<PlanarPiece> {
    let mut out = Vec::new();
    triangle_pieces(c, a, b, h, w, 0, &mut out);
    out
}

#[test]
fn gradients_and_hessians_match_finite_differences() {
    let mut rng = Rng(12);
    let eps = 1e-6;
    for _ in 0..1500 {
        let (x, a, b) = random_triangle(&mut rng);
        if near_right_angle(x, a, b, 1e-3) {
            continue;
        }
        let h = rng.unif(0.3, 3.0);
        let w = rng.unif(0.2, 5.0);
        for c in Criterion::for_dim(2) {
            for p in pieces(c, a, b, h, w) {
                let g = p.grad(&x);
                let hs = p.hess(&x).expect("every planar piece gives its Hessian");
                let scale = p.value(&x).abs().max(1.0);
                for k in 0..2 {
                    let mut xp = x;
                    let mut xm = x;
                    xp[k] += eps;
                    xm[k] -= eps;
                    let fd = (p.value(&xp) - p.value(&xm)) / (2.0 * eps);
                    assert!(
                        (fd - g[k]).abs() <= 1e-6 * (scale + g[k].abs()),
                        "{} {:?}: grad[{k}] {} vs fd {fd}",
                        c.name(),
                        p.role,
                        g[k]
                    );
                    let (gp, gm) = (p.grad(&xp), p.grad(&xm));
                    let gnorm = g[0].abs() + g[1].abs();
                    for j in 0..2 {
                        let fdh = (gp[j] - gm[j]) / (2.0 * eps);
                        assert!(
                            (fdh - hs[k][j]).abs() <= 1e-5 * (scale + gnorm + hs[k][j].abs()),
                            "{} {:?}: hess[{k}][{j}] {} vs fd {fdh}",
                            c.name(),
                            p.role,
                            hs[k][j]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn fractional_forms_are_consistent() {
    let mut rng = Rng(13);
    let eps = 1e-6;
    let mut seen = 0;
    for _ in 0..500 {
        let (x, a, b) = random_triangle(&mut rng);
        let h = rng.unif(0.3, 3.0);
        for c in Criterion::for_dim(2) {
            for p in pieces(c, a, b, h, 1.7) {
                let Some(f) = p.fractional(&x) else { continue };
                seen += 1;
                assert!(f.d > 0.0, "{}: denominator {} must be positive on the valid side", c.name(), f.d);
                let q = p.value(&x);
                assert!(
                    (f.n / f.d - q).abs() <= 1e-12 * q.abs().max(1.0),
                    "{}: n/d {} vs value {q}",
                    c.name(),
                    f.n / f.d
                );
                for k in 0..2 {
                    let mut xp = x;
                    let mut xm = x;
                    xp[k] += eps;
                    xm[k] -= eps;
                    let (fp, fm) = (p.fractional(&xp).unwrap(), p.fractional(&xm).unwrap());
                    let tol = 1e-6 * (1.0 + f.n.abs() + f.d.abs());
                    assert!(((fp.n - fm.n) / (2.0 * eps) - f.gn[k]).abs() <= tol, "{}: gn", c.name());
                    assert!(((fp.d - fm.d) / (2.0 * eps) - f.gd[k]).abs() <= tol, "{}: gd", c.name());
                    for j in 0..2 {
                        assert!(
                            ((fp.gn[j] - fm.gn[j]) / (2.0 * eps) - f.hn[k][j]).abs()
                                <= 1e-5 * (1.0 + f.hn[k][j].abs())
                        );
                        assert!(((fp.gd[j] - fm.gd[j]) / (2.0 * eps) - f.hd[k][j]).abs() <= 1e-5);
                    }
                }
                // The numerator of a quasi-convex piece is convex: its Hessian is positive
                // semi-definite.
                if p.kind() == FamilyKind::NotQuasiConvex {
                    continue;
                }
                let (h00, h01, h11) = (f.hn[0][0], f.hn[0][1], f.hn[1][1]);
                assert!(h00 >= -1e-12 && h11 >= -1e-12 && h00 * h11 - h01 * h01 >= -1e-9 * (1.0 + h00 * h11));
            }
        }
    }
    assert!(seen > 1000);
}

/// The sampling test of quasi-convexity: random segments in the valid halfplane y > 0 of the
/// normalised element a = (0,0), b = (1,0), 70% of them near the element; a segment is flagged
/// when f exceeds the larger endpoint value somewhere inside. Returns (flagged, sampled).
fn sampling_violations(f: &dyn Fn([f64; 2]) -> f64, segments: usize, seed: u64) -> (usize, usize) {
    let mut rng = Rng(seed);
    let mut flagged = 0;
    let point = |rng: &mut Rng| {
        if rng.unif(0.0, 1.0) < 0.7 {
            [rng.unif(-1.0, 2.0), rng.unif(1e-3, 2.0)]
        } else {
            [rng.unif(-10.0, 10.0), rng.unif(1e-3, 10.0)]
        }
    };
    for _ in 0..segments {
        let p = point(&mut rng);
        let q = point(&mut rng);
        let (fp, fq) = (f(p), f(q));
        let ends = fp.max(fq);
        let tol = 1e-9 * ends.abs().max(1.0);
        let mut bad = false;
        for i in 1..32 {
            let s = i as f64 / 32.0;
            let x = [p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])];
            if f(x) > ends + tol {
                bad = true;
                break;
            }
        }
        flagged += bad as usize;
    }
    (flagged, segments)
}

#[test]
fn feasible_regions_are_convex() {
    let (a, b) = ([0.0, 0.0], [1.0, 0.0]);
    for c in Criterion::for_dim(2) {
        let elem = |x: [f64; 2]| triangle_badness(c, x, a, b, 1.0);
        let (bad, n) = sampling_violations(&elem, 1500, 21 + c as u64);
        if !c.quasi_convex() {
            // Claimed non-quasi-convex: the sampler must see it (and the pieces say so).
            assert!(bad > 0, "{}: no violation found although marked not quasi-convex", c.name());
            assert!(pieces(c, a, b, 1.0, 1.0).iter().any(|p| p.kind() == FamilyKind::NotQuasiConvex));
            continue;
        }
        assert_eq!(bad, 0, "{}: element badness not quasi-convex on {bad}/{n} segments", c.name());
        for (i, p) in pieces(c, a, b, 1.0, 1.0).into_iter().enumerate() {
            let f = |x: [f64; 2]| p.value(&x);
            let (bad, n) = sampling_violations(&f, 600, 100 + 16 * c as u64 + i as u64);
            assert_eq!(bad, 0, "{} piece {:?}: not quasi-convex on {bad}/{n} segments", c.name(), p.role);
            assert_ne!(p.kind(), FamilyKind::NotQuasiConvex);
        }
    }
}

#[test]
fn sampling_test_detects_non_quasi_convex_functions() {
    // Negative controls (the paper, section 3): the largest internal angle and the
    // circumradius have non-convex sublevel sets; the test must see it.
    let (a, b) = ([0.0, 0.0], [1.0, 0.0]);
    let max_angle = |x: [f64; 2]| angle_at(x, a, b).max(angle_at(a, b, x)).max(angle_at(b, x, a));
    let (bad, _) = sampling_violations(&max_angle, 6000, 7);
    assert!(bad >= 3, "max angle flagged on only {bad} segments");
    let circumradius = |x: [f64; 2]| d(x, a) * d(x, b) * d(a, b) / (4.0 * heron(x, a, b));
    let (bad, _) = sampling_violations(&circumradius, 6000, 8);
    assert!(bad >= 3, "circumradius flagged on only {bad} segments");
}

#[test]
fn weights_scale_pieces_linearly() {
    let mut rng = Rng(14);
    for _ in 0..200 {
        let (x, a, b) = random_triangle(&mut rng);
        for c in Criterion::for_dim(2) {
            let p1 = pieces(c, a, b, 1.3, 1.0);
            let p2 = pieces(c, a, b, 1.3, 2.5);
            for (u, v) in p1.iter().zip(&p2) {
                let (q1, q2) = (u.value(&x), v.value(&x));
                assert!((2.5 * q1 - q2).abs() <= 1e-12 * q2.abs().max(1.0), "{}", c.name());
            }
        }
    }
}

#[test]
fn catalogue_lists_every_criterion_once() {
    let cat = catalogue();
    assert_eq!(cat.len(), Criterion::ALL.len());
    for (info, c) in cat.iter().zip(Criterion::ALL) {
        assert_eq!(info.name, c.name());
        assert_eq!(Criterion::from_name(info.name), Some(c));
        assert_eq!(info.quasi_convex, c.quasi_convex());
        assert!(!info.description.is_empty());
        assert_eq!(info.dims.contains(&2), c.applies_to_dim(2) || c.applies_to_quads());
        assert_eq!(info.kinds.contains(&qcsmooth_core::CellKind::Quad), c.applies_to_quads());
        assert_eq!(info.dims.contains(&3), c.applies_to_dim(3));
    }
    let mut names: Vec<_> = cat.iter().map(|i| i.name).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), cat.len());
}

#[test]
fn level_functions_match_quality_measures() {
    use qcsmooth_core::quality::triangle::measure;
    use qcsmooth_core::quality::Measure;
    let pairs = [
        (Criterion::MinAngle, Measure::MinAngle),
        (Criterion::MinArea, Measure::Area),
        (Criterion::MaxArea, Measure::Area),
        (Criterion::MinAltitude, Measure::MinAltitude),
        (Criterion::MaxEdge, Measure::MaxEdge),
        (Criterion::MaxAspectRatio, Measure::AspectRatio),
        (Criterion::MaxPerimeter, Measure::Perimeter),
        (Criterion::MaxContainingRadius, Measure::ContainingRadius),
        (Criterion::MinInradius, Measure::Inradius),
        (Criterion::MinAreaLengthRatio, Measure::BankSmith),
        (Criterion::MaxAngle, Measure::MaxAngle),
    ];
    let mut rng = Rng(15);
    for _ in 0..2000 {
        let (x, a, b) = random_triangle(&mut rng);
        let h = rng.unif(0.3, 3.0);
        for (c, m) in pairs {
            let got = c.absolute(triangle_badness(c, x, a, b, h), h);
            let want = measure(&[x, a, b], m).unwrap();
            assert!((got - want).abs() <= 1e-9 * want.abs(), "{} vs {}: {got} vs {want}", c.name(), m.name());
        }
    }
}

#[test]
fn weights_far_from_one_are_refused_with_their_bounds() {
    use qcsmooth_core::criteria::{Spec, MAX_WEIGHT, MIN_WEIGHT};
    use qcsmooth_core::mesh::generate::perturbed_square;
    let m = perturbed_square(100, 0.2, 3);
    let spec = |w: f64| Spec::parse(&[("min-angle".to_string(), 1.0), ("max-edge".to_string(), w)], &m);
    for w in [MIN_WEIGHT, 1e-3, 1.0, 1e3, MAX_WEIGHT] {
        assert!(spec(w).is_ok(), "{w}");
    }
    for w in [MIN_WEIGHT / 2.0, 1e-300, 2.0 * MAX_WEIGHT, 1e308, 0.0, -1.0, f64::INFINITY, f64::NAN] {
        let e = spec(w).expect_err("refused").to_string();
        assert!(e.contains("max-edge") && !e.contains('\n'), "{e}");
    }
}
