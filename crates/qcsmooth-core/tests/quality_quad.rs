//! Property tests of the quad measures: the paper's section 4 claim that the smallest containing
//! circle of a quadrilateral is the largest containing circle of its vertex triples, checked
//! against a brute-force enclosing circle; width and diameter against brute force; angle and
//! area identities; invalid (non-convex, clockwise, self-intersecting) quads reported as such.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use qcsmooth_core::mesh::validity::quad_validity;
use qcsmooth_core::mesh::Validity;
use qcsmooth_core::quality::quad::{self, Quad};
use qcsmooth_core::quality::{triangle, InvalidElement, Measure};
use qcsmooth_core::CellKind;
use std::f64::consts::PI;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 5000,
        rng_seed: RngSeed::Fixed(0x9ad_0004),
        failure_persistence: None,
        max_global_rejects: 100_000,
        ..ProptestConfig::default()
    }
}

fn scaled(p: [[f64; 2]; 4], e: f64, o: [f64; 2]) -> Quad {
    let s = 10f64.powf(e);
    p.map(|q| [s * (q[0] + o[0]), s * (q[1] + o[1])])
}

/// Four random points sorted by angle about their centroid, kept when they form a strictly
/// convex counter-clockwise quad (exact predicates).
fn valid_quad() -> impl Strategy<Value = Quad> {
    (
        prop::array::uniform4(prop::array::uniform2(-1.0f64..1.0)),
        -3.0f64..3.0,
        prop::array::uniform2(-3.0f64..3.0),
    )
        .prop_filter_map("not convex", |(p, e, o)| {
            let mut t = scaled(p, e, o);
            let c = [0, 1].map(|k| t.iter().map(|q| q[k]).sum::<f64>() / 4.0);
            t.sort_by(|a, b| {
                let ta = (a[1] - c[1]).atan2(a[0] - c[0]);
                let tb = (b[1] - c[1]).atan2(b[0] - c[0]);
                ta.partial_cmp(&tb).unwrap()
            });
            (quad_validity(t) == Validity::Valid).then_some(t)
        })
}

fn d(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Brute-force smallest enclosing circle: every circle on a pair as diameter or through a
/// triple (centre from the 2x2 perpendicular-bisector system), smallest one containing all.
fn brute_force_enclosing_radius(p: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    let mut consider = |c: [f64; 2], r: f64| {
        if r < best && p.iter().all(|q| d(*q, c) <= r * (1.0 + 1e-9)) {
            best = r;
        }
    };
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            consider([(p[i][0] + p[j][0]) / 2.0, (p[i][1] + p[j][1]) / 2.0], d(p[i], p[j]) / 2.0);
            for k in j + 1..p.len() {
                let (a, b, e) = (p[i], p[j], p[k]);
                // Solve [b-a; e-a] c' = [|b-a|^2/2; |e-a|^2/2] by Cramer's rule.
                let (m11, m12, m21, m22) = (b[0] - a[0], b[1] - a[1], e[0] - a[0], e[1] - a[1]);
                let r1 = 0.5 * (m11 * m11 + m12 * m12);
                let r2 = 0.5 * (m21 * m21 + m22 * m22);
                let det = m11 * m22 - m12 * m21;
                if det == 0.0 {
                    continue;
                }
                let cx = (r1 * m22 - m12 * r2) / det;
                let cy = (m11 * r2 - r1 * m21) / det;
                consider([a[0] + cx, a[1] + cy], (cx * cx + cy * cy).sqrt());
            }
        }
    }
    best
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn quad_containing_circle_is_the_largest_triple_circle_and_the_minimal_enclosing_circle(p in valid_quad()) {
        let m = quad::measures(&p).unwrap();
        let brute = brute_force_enclosing_radius(&p);
        prop_assert!(rel(m.containing_radius, brute) < 1e-9, "{} vs brute force {}", m.containing_radius, brute);
        let triples = (0..4).map(|s| triangle::containing_radius(&[p[(s + 1) % 4], p[(s + 2) % 4], p[(s + 3) % 4]]));
        let largest = triples.fold(0.0, f64::max);
        prop_assert!(rel(quad::containing_radius(&p), largest) < 1e-15);
        prop_assert!(m.containing_radius >= 0.5 * m.diameter * (1.0 - 1e-12));
        prop_assert!(rel(quad::measure(&p, Measure::ContainingRadius).unwrap(), m.containing_radius) < 1e-12);
    }

    #[test]
    fn containing_circle_claim_holds_for_any_four_points(p in prop::array::uniform4(prop::array::uniform2(-1.0f64..1.0))) {
        // The section 4 claim does not need convexity.
        let brute = brute_force_enclosing_radius(&p);
        prop_assert!(rel(quad::containing_radius(&p), brute) < 1e-9);
    }

    #[test]
    fn quad_angles_sum_to_two_pi_and_lie_in_zero_pi(p in valid_quad()) {
        let m = quad::measures(&p).unwrap();
        prop_assert!((m.angles.iter().sum::<f64>() - 2.0 * PI).abs() < 1e-12);
        prop_assert!(m.angles.iter().all(|a| *a > 0.0 && *a < PI));
        // Each corner angle is the matching angle of the corner triangle.
        for i in 0..4 {
            let t = [p[i], p[(i + 1) % 4], p[(i + 3) % 4]];
            prop_assert!((triangle::angles(&t)[0] - m.angles[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn quad_area_is_the_sum_of_either_diagonal_split(p in valid_quad()) {
        let m = quad::measures(&p).unwrap();
        let split0 = triangle::signed_area(&[p[0], p[1], p[2]]) + triangle::signed_area(&[p[0], p[2], p[3]]);
        let split1 = triangle::signed_area(&[p[1], p[2], p[3]]) + triangle::signed_area(&[p[1], p[3], p[0]]);
        prop_assert!(rel(m.area, split0) < 1e-10);
        prop_assert!(rel(m.area, split1) < 1e-10);
    }

    #[test]
    fn quad_width_is_the_smallest_vertex_to_opposite_edge_line_distance(p in valid_quad()) {
        let m = quad::measures(&p).unwrap();
        // Brute force by orthogonal projection onto each non-incident edge line.
        let mut w = f64::INFINITY;
        for j in 0..4 {
            let (a, b) = (p[j], p[(j + 1) % 4]);
            for (k, q) in p.iter().enumerate() {
                if k == j || k == (j + 1) % 4 {
                    continue;
                }
                let ab = [b[0] - a[0], b[1] - a[1]];
                let t = ((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1]);
                w = w.min(d(*q, [a[0] + t * ab[0], a[1] + t * ab[1]]));
            }
        }
        prop_assert!((m.width - w).abs() <= 1e-11 * m.diameter, "{} vs {}", m.width, w);
        // The corner triangle on the longest edge lies in the quad, so some vertex is within
        // twice the area over the longest edge of that edge's line.
        prop_assert!(m.width <= 2.0 * m.area / m.max_edge() * (1.0 + 1e-12));
    }

    #[test]
    fn quad_diameter_is_the_largest_vertex_distance(p in valid_quad()) {
        let m = quad::measures(&p).unwrap();
        let mut dm: f64 = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                dm = dm.max(d(p[i], p[j]));
            }
        }
        prop_assert!(rel(m.diameter, dm) < 1e-15);
        prop_assert!(rel(m.perimeter, (0..4).map(|i| d(p[i], p[(i + 1) % 4])).sum::<f64>()) < 1e-14);
    }

    #[test]
    fn quad_named_measures_agree_with_the_full_set(p in valid_quad()) {
        let m = quad::measures(&p).unwrap();
        for &q in Measure::all() {
            let v = quad::measure(&p, q);
            prop_assert_eq!(v.is_some(), q.applies_to(CellKind::Quad));
            let Some(v) = v else { continue };
            let e = match q {
                Measure::MinAngle => m.min_angle().to_degrees(),
                Measure::MaxAngle => m.max_angle().to_degrees(),
                Measure::Area => m.area,
                Measure::MinEdge => m.min_edge(),
                Measure::MaxEdge => m.max_edge(),
                Measure::EdgeRatio => m.max_edge() / m.min_edge(),
                Measure::Perimeter => m.perimeter,
                Measure::ContainingRadius => m.containing_radius,
                Measure::Width => m.width,
                Measure::Diameter => m.diameter,
                other => panic!("{other} does not apply to quads"),
            };
            let ok = if q.unit() == "deg" { (v - e).abs() < 1e-10 } else { rel(v, e) < 1e-12 };
            prop_assert!(ok, "{}: {} vs {}", q, v, e);
        }
    }

    #[test]
    fn clockwise_or_self_intersecting_quad_is_reported_inverted(p in valid_quad()) {
        let cw: Quad = [p[0], p[3], p[2], p[1]];
        let bowtie: Quad = [p[0], p[2], p[1], p[3]];
        for q in [cw, bowtie] {
            prop_assert_eq!(quad::measures(&q), Err(InvalidElement::Inverted));
            for &m in Measure::all() {
                if let Some(v) = quad::measure(&q, m) {
                    prop_assert!(v.is_nan());
                }
            }
        }
    }

    #[test]
    fn quad_with_a_reflex_corner_is_reported_inverted(p in valid_quad(), t in 0.05f64..0.95) {
        // Pull vertex 0 strictly inside the triangle p1 p2 p3: the quad becomes a dart.
        let c = [0, 1].map(|k| (p[1][k] + p[2][k] + p[3][k]) / 3.0);
        let x = [0, 1].map(|k| c[k] + t * (p[2][k] - c[k]) * 0.5);
        let q: Quad = [x, p[1], p[2], p[3]];
        prop_assert_eq!(quad::measures(&q), Err(InvalidElement::Inverted));
        prop_assert!(quad::measure(&q, Measure::MinAngle).unwrap().is_nan());
    }
}
