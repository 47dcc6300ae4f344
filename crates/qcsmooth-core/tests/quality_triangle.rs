//! Property tests of the triangle measures against identities and independent formulas
//! (law of cosines, Heron, incentre and circumcentre by construction, brute-force enclosing
//! circle), on thousands of random triangles.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use qcsmooth_core::geom::{orient2d, Sign};
use qcsmooth_core::quality::triangle::{self, Tri};
use qcsmooth_core::quality::{InvalidElement, Measure};
use qcsmooth_core::CellKind;
use std::f64::consts::PI;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 5000,
        rng_seed: RngSeed::Fixed(0x7121_a9c3),
        failure_persistence: None,
        max_global_rejects: 100_000,
        ..ProptestConfig::default()
    }
}

/// A random counter-clockwise, non-degenerate triangle at a random scale and offset.
fn valid_triangle() -> impl Strategy<Value = Tri> {
    (
        prop::array::uniform3(prop::array::uniform2(-1.0f64..1.0)),
        -3.0f64..3.0,
        prop::array::uniform2(-3.0f64..3.0),
    )
        .prop_filter_map("degenerate", |(p, e, o)| {
            let s = 10f64.powf(e);
            let mut t = p.map(|q| [s * (q[0] + o[0]), s * (q[1] + o[1])]);
            match orient2d(t[0], t[1], t[2]) {
                Sign::Positive => Some(t),
                Sign::Negative => {
                    t.swap(1, 2);
                    Some(t)
                }
                Sign::Zero => None,
            }
        })
}

fn d2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Brute-force smallest enclosing circle radius: over the circles on each pair as diameter and
/// each triple's circumcircle (centre from a 2x2 linear solve), the smallest containing all.
fn brute_force_enclosing_radius(p: &[[f64; 2]]) -> f64 {
    let mut cands: Vec<([f64; 2], f64)> = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let c = [(p[i][0] + p[j][0]) / 2.0, (p[i][1] + p[j][1]) / 2.0];
            cands.push((c, d2(p[i], p[j]).sqrt() / 2.0));
            for k in j + 1..p.len() {
                // 2 (b - a) . c' = |b - a|^2, 2 (d - a) . c' = |d - a|^2, c = a + c'.
                let (a, b, d) = (p[i], p[j], p[k]);
                let u = [b[0] - a[0], b[1] - a[1]];
                let w = [d[0] - a[0], d[1] - a[1]];
                let det = 2.0 * (u[0] * w[1] - u[1] * w[0]);
                if det.abs() < 1e-300 {
                    continue;
                }
                let (ru, rw) = (u[0] * u[0] + u[1] * u[1], w[0] * w[0] + w[1] * w[1]);
                let cx = (ru * w[1] - rw * u[1]) / det;
                let cy = (rw * u[0] - ru * w[0]) / det;
                let c = [a[0] + cx, a[1] + cy];
                cands.push((c, (cx * cx + cy * cy).sqrt()));
            }
        }
    }
    cands
        .into_iter()
        .filter(|(c, r)| p.iter().all(|q| d2(*q, *c).sqrt() <= r * (1.0 + 1e-9)))
        .map(|(_, r)| r)
        .fold(f64::INFINITY, f64::min)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn triangle_angles_sum_to_pi(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        prop_assert!((m.angles.iter().sum::<f64>() - PI).abs() < 1e-12, "{:?}", m.angles);
        prop_assert!(m.angles.iter().all(|a| *a >= 0.0 && *a <= PI));
    }

    #[test]
    fn triangle_angles_match_the_law_of_cosines(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        let l = m.edges;
        for i in 0..3 {
            let (a, b, c) = (l[i], l[(i + 1) % 3], l[(i + 2) % 3]);
            let cos = (b * b + c * c - a * a) / (2.0 * b * c);
            prop_assert!((m.angles[i].cos() - cos).abs() < 1e-9, "angle {}: {} vs {}", i, m.angles[i].cos(), cos);
        }
    }

    #[test]
    fn triangle_area_matches_herons_formula(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        // Kahan's stable Heron: edges sorted a >= b >= c.
        let mut l = m.edges;
        l.sort_by(|x, y| y.partial_cmp(x).unwrap());
        let (a, b, c) = (l[0], l[1], l[2]);
        let heron = 0.25 * ((a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c))).max(0.0).sqrt();
        // Heron's error grows like eps * (longest edge)^2; compare on that scale.
        prop_assert!((m.area - heron).abs() <= 1e-13 * a * a, "{} vs {}", m.area, heron);
    }

    #[test]
    fn triangle_altitude_times_edge_is_twice_the_area(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        for i in 0..3 {
            prop_assert!(rel(m.altitudes[i] * m.edges[i], 2.0 * m.area) < 1e-13);
            // Independent altitude: distance to the foot of the perpendicular.
            let (a, b, q) = (p[(i + 1) % 3], p[(i + 2) % 3], p[i]);
            let ab = [b[0] - a[0], b[1] - a[1]];
            let t = ((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1]);
            let f = [a[0] + t * ab[0], a[1] + t * ab[1]];
            let h = d2(q, f).sqrt();
            prop_assert!((m.altitudes[i] - h).abs() <= 1e-11 * m.edges.iter().copied().fold(0.0, f64::max),
                "{} vs {}", m.altitudes[i], h);
        }
    }

    #[test]
    fn triangle_inradius_is_at_most_half_the_circumradius(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        prop_assert!(m.inradius <= 0.5 * m.circumradius * (1.0 + 1e-12));
        prop_assert!(m.radius_ratio > 0.0 && m.radius_ratio <= 1.0 + 1e-12);
        prop_assert!(rel(m.radius_ratio, 2.0 * m.inradius / m.circumradius) < 1e-12);
        prop_assert!(m.bank_smith > 0.0 && m.bank_smith <= 1.0 + 1e-12);
        prop_assert!(m.aspect_ratio >= 2.0 / 3f64.sqrt() * (1.0 - 1e-12));
    }

    #[test]
    fn triangle_incentre_is_at_inradius_from_every_edge_line(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        let l = m.edges;
        let ic = [0, 1].map(|k| (l[0] * p[0][k] + l[1] * p[1][k] + l[2] * p[2][k]) / m.perimeter);
        let scale = l.iter().copied().fold(0.0, f64::max);
        for i in 0..3 {
            let (a, b) = (p[(i + 1) % 3], p[(i + 2) % 3]);
            let e = [b[0] - a[0], b[1] - a[1]];
            let dist = ((ic[0] - a[0]) * e[1] - (ic[1] - a[1]) * e[0]).abs() / l[i];
            prop_assert!((dist - m.inradius).abs() <= 1e-11 * scale, "{} vs {}", dist, m.inradius);
        }
    }

    #[test]
    fn triangle_circumcentre_is_at_circumradius_from_every_vertex(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        prop_assume!(m.min_angle() > 1e-6);
        let c = triangle::circumcenter(&p);
        for q in p {
            prop_assert!(rel(d2(q, c).sqrt(), m.circumradius) < 1e-8);
        }
    }

    #[test]
    fn triangle_containing_circle_is_the_minimal_enclosing_circle(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        let (c, r) = triangle::containing_circle(&p);
        prop_assert!(rel(r, m.containing_radius) < 1e-12);
        for q in p {
            prop_assert!(d2(q, c).sqrt() <= r * (1.0 + 1e-9), "vertex outside the containing circle");
        }
        prop_assert!(m.containing_radius <= m.circumradius * (1.0 + 1e-12));
        prop_assert!(m.containing_radius >= 0.5 * m.max_edge() * (1.0 - 1e-12));
        let brute = brute_force_enclosing_radius(&p);
        prop_assert!(rel(m.containing_radius, brute) < 1e-9, "{} vs brute force {}", m.containing_radius, brute);
    }

    #[test]
    fn triangle_measures_are_invariant_under_rotation_of_vertex_order(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        let q: Tri = [p[1], p[2], p[0]];
        let n = triangle::measures(&q).unwrap();
        for i in 0..3 {
            prop_assert!((m.angles[(i + 1) % 3] - n.angles[i]).abs() < 1e-12);
            prop_assert!(rel(m.edges[(i + 1) % 3], n.edges[i]) < 1e-14);
        }
        prop_assert!(rel(m.area, n.area) < 1e-12);
        prop_assert!(rel(m.containing_radius, n.containing_radius) < 1e-12);
    }

    #[test]
    fn triangle_named_measures_agree_with_the_full_set(p in valid_triangle()) {
        let m = triangle::measures(&p).unwrap();
        let expect = |q: Measure| -> f64 {
            match q {
                Measure::MinAngle => m.min_angle().to_degrees(),
                Measure::MaxAngle => m.max_angle().to_degrees(),
                Measure::Area => m.area,
                Measure::MinEdge => m.min_edge(),
                Measure::MaxEdge => m.max_edge(),
                Measure::EdgeRatio => m.max_edge() / m.min_edge(),
                Measure::MinAltitude => m.min_altitude(),
                Measure::AspectRatio => m.aspect_ratio,
                Measure::Perimeter => m.perimeter,
                Measure::Circumradius => m.circumradius,
                Measure::ContainingRadius => m.containing_radius,
                Measure::Inradius => m.inradius,
                Measure::RadiusRatio => m.radius_ratio,
                Measure::BankSmith => m.bank_smith,
                other => panic!("{other} does not apply to triangles"),
            }
        };
        for &q in Measure::all() {
            match triangle::measure(&p, q) {
                None => prop_assert!(!q.applies_to(CellKind::Triangle)),
                Some(v) => {
                    let e = expect(q);
                    // Angles: absolute degrees; others relative.
                    let ok = if q.unit() == "deg" { (v - e).abs() < 1e-10 } else { rel(v, e) < 1e-12 };
                    prop_assert!(ok, "{}: {} vs {}", q, v, e);
                }
            }
        }
        prop_assert!(rel(triangle::signed_area(&p), m.area) < 1e-15);
        prop_assert!(rel(triangle::perimeter(&p), m.perimeter) < 1e-15);
        prop_assert!(rel(triangle::inradius(&p), m.inradius) < 1e-15);
        prop_assert!(rel(triangle::circumradius(&p), m.circumradius) < 1e-15);
        prop_assert!(rel(triangle::radius_ratio(&p), m.radius_ratio) < 1e-14);
        prop_assert!(rel(triangle::bank_smith(&p), m.bank_smith) < 1e-15);
        prop_assert!(rel(triangle::aspect_ratio(&p), m.aspect_ratio) < 1e-15);
        prop_assert!(rel(triangle::containing_radius(&p), m.containing_radius) < 1e-15);
        let alt = triangle::altitudes(&p);
        let ang = triangle::angles(&p);
        for i in 0..3 {
            prop_assert!(rel(alt[i], m.altitudes[i]) < 1e-15);
            prop_assert!((ang[i] - m.angles[i]).abs() < 1e-15);
        }
    }

    #[test]
    fn reversed_triangle_is_reported_inverted(p in valid_triangle()) {
        let q: Tri = [p[0], p[2], p[1]];
        prop_assert_eq!(triangle::measures(&q), Err(InvalidElement::Inverted));
        for &m in Measure::all() {
            if let Some(v) = triangle::measure(&q, m) {
                prop_assert!(v.is_nan());
            }
        }
    }

    #[test]
    fn collinear_triangle_is_reported_degenerate(ai in prop::array::uniform2(-1024i32..1024), k in 1i32..8, j in 1i32..8) {
        // Exactly collinear (dyadic coordinates, no rounding): a, a + d k, a + d (k + j).
        let a = ai.map(|x| x as f64 / 1024.0);
        let d = [0.125, -0.375];
        let p: Tri = [
            [a[0], a[1]],
            [a[0] + d[0] * k as f64, a[1] + d[1] * k as f64],
            [a[0] + d[0] * (k + j) as f64, a[1] + d[1] * (k + j) as f64],
        ];
        prop_assume!(orient2d(p[0], p[1], p[2]) == Sign::Zero);
        prop_assert_eq!(triangle::measures(&p), Err(InvalidElement::Degenerate));
        prop_assert!(triangle::measure(&p, Measure::MinAngle).unwrap().is_nan());
    }
}
