//! Property tests of the tetrahedron measures on thousands of random tetrahedra: the solid angle
//! / dihedral relation Omega_i = sum_j theta_ij - pi, 3V = h_k A_k, dihedrals from edge-orthogonal
//! projections, circum- and in-centres by construction, and the smallest containing sphere
//! against a brute-force search over supports of 2, 3 and 4 vertices.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use qcsmooth_core::geom::{orient3d, solve_dense, Sign};
use qcsmooth_core::quality::tetra::{self, Tet, EDGES, FACES};
use qcsmooth_core::quality::{InvalidElement, Measure};
use qcsmooth_core::CellKind;
use std::f64::consts::PI;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 4000,
        rng_seed: RngSeed::Fixed(0x7e7_0003),
        failure_persistence: None,
        max_global_rejects: 100_000,
        ..ProptestConfig::default()
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    dot(sub(a, b), sub(a, b)).sqrt()
}
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// A random positively oriented tetrahedron at a random scale and offset; one in four is
/// flattened towards a sliver or a cap (a vertex near the opposite face).
fn valid_tet() -> impl Strategy<Value = Tet> {
    (
        prop::array::uniform4(prop::array::uniform3(-1.0f64..1.0)),
        -3.0f64..3.0,
        prop::array::uniform3(-3.0f64..3.0),
        0u8..4,
        -4.0f64..0.0,
    )
        .prop_filter_map("flat", |(mut p, e, o, kind, f)| {
            if kind == 0 {
                for q in p.iter_mut() {
                    q[2] *= 10f64.powf(f);
                }
            }
            let s = 10f64.powf(e);
            let mut t = p.map(|q| [0, 1, 2].map(|k| s * (q[k] + o[k])));
            match orient3d(t[0], t[1], t[2], t[3]) {
                Sign::Positive => Some(t),
                Sign::Negative => {
                    t.swap(1, 2);
                    Some(t)
                }
                Sign::Zero => None,
            }
        })
}

fn max_edge(p: &Tet) -> f64 {
    EDGES.iter().map(|[i, j]| dist(p[*i], p[*j])).fold(0.0, f64::max)
}

/// Centre of the sphere through `pts` with centre in their affine hull (2, 3 or 4 points),
/// from the linear system 2 (p_i - p_0) . c' = |p_i - p_0|^2 in the basis of the p_i - p_0.
fn circumsphere_of(pts: &[[f64; 3]]) -> Option<([f64; 3], f64)> {
    let n = pts.len() - 1;
    let v: Vec<[f64; 3]> = pts[1..].iter().map(|q| sub(*q, pts[0])).collect();
    // c' = sum_j s_j v_j with 2 sum_j (v_i . v_j) s_j = |v_i|^2.
    let mut a = vec![0.0; n * n];
    let mut b = vec![0.0; n];
    for i in 0..n {
        for j in 0..n {
            a[i * n + j] = 2.0 * dot(v[i], v[j]);
        }
        b[i] = dot(v[i], v[i]);
    }
    solve_dense(&mut a, &mut b, n)?;
    let mut c = pts[0];
    for j in 0..n {
        for k in 0..3 {
            c[k] += b[j] * v[j][k];
        }
    }
    Some((c, dist(c, pts[0])))
}

/// Brute-force smallest enclosing sphere over all supports of 2, 3 and 4 vertices.
fn brute_force_enclosing_radius(p: &Tet) -> f64 {
    let mut best = f64::INFINITY;
    let mut subsets: Vec<Vec<usize>> = Vec::new();
    for mask in 1u32..16 {
        if mask.count_ones() >= 2 {
            subsets.push((0..4).filter(|i| mask & (1 << i) != 0).collect());
        }
    }
    for s in subsets {
        let pts: Vec<[f64; 3]> = s.iter().map(|&i| p[i]).collect();
        if let Some((c, r)) = circumsphere_of(&pts) {
            if r < best && p.iter().all(|q| dist(*q, c) <= r * (1.0 + 1e-9)) {
                best = r;
            }
        }
    }
    best
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn solid_angle_is_sum_of_incident_dihedrals_minus_pi(p in valid_tet()) {
        let m = tetra::measures(&p).unwrap();
        for i in 0..4 {
            let s: f64 = EDGES.iter().enumerate().filter(|(_, e)| e.contains(&i)).map(|(k, _)| m.dihedral_angles[k]).sum();
            prop_assert!((m.solid_angles[i] - (s - PI)).abs() < 1e-9, "vertex {}: {} vs {}", i, m.solid_angles[i], s - PI);
            prop_assert!(m.solid_angles[i] >= 0.0 && m.solid_angles[i] <= 2.0 * PI);
        }
        prop_assert!(m.dihedral_angles.iter().all(|a| *a >= 0.0 && *a <= PI));
    }

    #[test]
    fn dihedral_angles_match_edge_orthogonal_projections(p in valid_tet()) {
        let m = tetra::measures(&p).unwrap();
        for (k, [i, j]) in EDGES.iter().enumerate() {
            let [a, b] = tetra::EDGE_OTHERS[k];
            let e = sub(p[*j], p[*i]);
            let ee = dot(e, e);
            let proj = |q: [f64; 3]| {
                let w = sub(q, p[*i]);
                let t = dot(w, e) / ee;
                [w[0] - t * e[0], w[1] - t * e[1], w[2] - t * e[2]]
            };
            let (u, w) = (proj(p[a]), proj(p[b]));
            let cos = dot(u, w) / (dot(u, u).sqrt() * dot(w, w).sqrt());
            prop_assert!((m.dihedral_angles[k].cos() - cos).abs() < 1e-8, "edge {}: {} vs {}", k, m.dihedral_angles[k].cos(), cos);
        }
    }

    #[test]
    fn dihedral_cotangents_and_sines_match_edge_orthogonal_projections(p in valid_tet()) {
        let (cots, sines) = (tetra::dihedral_cotangents(&p), tetra::dihedral_sines(&p));
        for (k, [i, j]) in EDGES.iter().enumerate() {
            let [a, b] = tetra::EDGE_OTHERS[k];
            let e = sub(p[*j], p[*i]);
            let ee = dot(e, e);
            let proj = |q: [f64; 3]| {
                let w = sub(q, p[*i]);
                let t = dot(w, e) / ee;
                [w[0] - t * e[0], w[1] - t * e[1], w[2] - t * e[2]]
            };
            let (u, w) = (proj(p[a]), proj(p[b]));
            let (lu, lw) = (dot(u, u).sqrt(), dot(w, w).sqrt());
            let cos = dot(u, w) / (lu * lw);
            let x = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
            let sin = dot(x, x).sqrt() / (lu * lw);
            prop_assert!((sines[k] - sin).abs() < 1e-8, "edge {}: sine {} vs {}", k, sines[k], sin);
            prop_assert!((cots[k] * sin - cos).abs() < 1e-8, "edge {}: cot {} vs {}", k, cots[k], cos / sin);
            prop_assert!(sines[k] > 0.0 && sines[k] <= 1.0);
        }
    }

    #[test]
    fn three_volumes_is_altitude_times_face_area(p in valid_tet()) {
        let m = tetra::measures(&p).unwrap();
        for k in 0..4 {
            prop_assert!(rel(m.altitudes[k] * m.face_areas[k], 3.0 * m.volume) < 1e-12);
            // Independent altitude: distance to the plane through the face, with the plane normal
            // from a 2x2 Gram system (foot of the perpendicular).
            let [a, b, c] = FACES[k];
            let (u, w, q) = (sub(p[b], p[a]), sub(p[c], p[a]), sub(p[k], p[a]));
            let mut g = vec![dot(u, u), dot(u, w), dot(u, w), dot(w, w)];
            let mut r = vec![dot(q, u), dot(q, w)];
            solve_dense(&mut g, &mut r, 2).unwrap();
            let foot = [0, 1, 2].map(|i| r[0] * u[i] + r[1] * w[i]);
            let h = dist(q, foot);
            prop_assert!((m.altitudes[k] - h).abs() <= 1e-9 * max_edge(&p), "{} vs {}", m.altitudes[k], h);
        }
        // Volume by the divergence theorem over the outward area vectors.
        let n = tetra::face_area_vectors(&p);
        let v: f64 = (0..4).map(|k| dot(n[k], p[FACES[k][0]])).sum::<f64>() / 6.0;
        prop_assert!((v - m.volume).abs() <= 1e-12 * max_edge(&p).powi(3), "{} vs {}", v, m.volume);
    }

    #[test]
    fn tetra_inradius_is_at_most_a_third_of_the_circumradius(p in valid_tet()) {
        let m = tetra::measures(&p).unwrap();
        prop_assert!(m.inradius <= m.circumradius / 3.0 * (1.0 + 1e-9));
        prop_assert!(m.radius_ratio > 0.0 && m.radius_ratio <= 1.0 + 1e-9);
        prop_assert!(m.mean_ratio > 0.0 && m.mean_ratio <= 1.0 + 1e-12);
        prop_assert!(rel(m.radius_ratio, 3.0 * m.inradius / m.circumradius) < 1e-12);
        prop_assert!(rel(m.aspect_ratio, m.max_edge() / m.min_altitude()) < 1e-14);
    }

    #[test]
    fn tetra_centres_are_at_their_radii(p in valid_tet()) {
        let m = tetra::measures(&p).unwrap();
        prop_assume!(m.mean_ratio > 1e-3);
        let c = tetra::circumcenter(&p);
        for q in p {
            prop_assert!(rel(dist(q, c), m.circumradius) < 1e-8);
        }
        // Incentre: area-weighted vertex average; at distance r from every face plane.
        let s: f64 = m.face_areas.iter().sum();
        let ic = [0, 1, 2].map(|k| (0..4).map(|i| m.face_areas[i] * p[i][k]).sum::<f64>() / s);
        let n = tetra::face_area_vectors(&p);
        for k in 0..4 {
            let dk = -dot(n[k], sub(ic, p[FACES[k][0]])) / dot(n[k], n[k]).sqrt();
            prop_assert!(rel(dk, m.inradius) < 1e-8, "face {}: {} vs {}", k, dk, m.inradius);
        }
    }

    #[test]
    fn containing_sphere_contains_all_vertices_and_is_minimal(p in valid_tet()) {
        let m = tetra::measures(&p).unwrap();
        let (c, r) = tetra::containing_sphere(&p);
        prop_assert!(rel(r, m.containing_radius) < 1e-9);
        for q in p {
            prop_assert!(dist(q, c) <= r * (1.0 + 1e-9), "vertex outside: {} > {}", dist(q, c), r);
        }
        prop_assert!(m.containing_radius <= m.circumradius * (1.0 + 1e-9));
        prop_assert!(m.containing_radius >= 0.5 * m.max_edge() * (1.0 - 1e-12));
        let brute = brute_force_enclosing_radius(&p);
        prop_assert!(rel(m.containing_radius, brute) < 1e-8, "{} vs brute force {}", m.containing_radius, brute);
    }

    #[test]
    fn tetra_named_measures_agree_with_the_full_set(p in valid_tet()) {
        let m = tetra::measures(&p).unwrap();
        for &q in Measure::all() {
            let v = tetra::measure(&p, q);
            prop_assert_eq!(v.is_some(), q.applies_to(CellKind::Tetra));
            let Some(v) = v else { continue };
            let e = match q {
                Measure::Volume => m.volume,
                Measure::MinEdge => m.min_edge(),
                Measure::MaxEdge => m.max_edge(),
                Measure::EdgeRatio => m.max_edge() / m.min_edge(),
                Measure::MinAltitude => m.min_altitude(),
                Measure::AspectRatio => m.aspect_ratio,
                Measure::Circumradius => m.circumradius,
                Measure::ContainingRadius => m.containing_radius,
                Measure::Inradius => m.inradius,
                Measure::RadiusRatio => m.radius_ratio,
                Measure::MinDihedral => m.min_dihedral().to_degrees(),
                Measure::MaxDihedral => m.max_dihedral().to_degrees(),
                Measure::MinSolidAngle => m.min_solid_angle(),
                Measure::MaxSolidAngle => m.max_solid_angle(),
                Measure::MinFaceArea => m.min_face_area(),
                Measure::MaxFaceArea => m.max_face_area(),
                Measure::MeanRatio => m.mean_ratio,
                other => panic!("{other} does not apply to tetrahedra"),
            };
            let ok = match q.unit() {
                "deg" => (v - e).abs() < 1e-10,
                "sr" => (v - e).abs() < 1e-12,
                _ => rel(v, e) < 1e-12,
            };
            prop_assert!(ok, "{}: {} vs {}", q, v, e);
        }
        prop_assert!(rel(tetra::signed_volume(&p), m.volume) < 1e-15);
        prop_assert!(rel(tetra::circumradius(&p), m.circumradius) < 1e-14);
        prop_assert!(rel(tetra::inradius(&p), m.inradius) < 1e-14);
        prop_assert!(rel(tetra::radius_ratio(&p), m.radius_ratio) < 1e-13);
        prop_assert!(rel(tetra::mean_ratio(&p), m.mean_ratio) < 1e-14);
        prop_assert!(rel(tetra::aspect_ratio(&p), m.aspect_ratio) < 1e-14);
        let (d, s, a, h) = (tetra::dihedral_angles(&p), tetra::solid_angles(&p), tetra::face_areas(&p), tetra::altitudes(&p));
        for k in 0..6 {
            prop_assert!((d[k] - m.dihedral_angles[k]).abs() < 1e-15);
        }
        for k in 0..4 {
            prop_assert!((s[k] - m.solid_angles[k]).abs() < 1e-15);
            prop_assert!(rel(a[k], m.face_areas[k]) < 1e-15);
            prop_assert!(rel(h[k], m.altitudes[k]) < 1e-14);
        }
    }

    #[test]
    fn reflected_tetrahedron_is_reported_inverted(p in valid_tet()) {
        let q: Tet = [p[0], p[2], p[1], p[3]];
        prop_assert_eq!(tetra::measures(&q), Err(InvalidElement::Inverted));
        for &m in Measure::all() {
            if let Some(v) = tetra::measure(&q, m) {
                prop_assert!(v.is_nan());
            }
        }
    }

    #[test]
    fn coplanar_tetrahedron_is_reported_degenerate(p in prop::array::uniform4(prop::array::uniform2(-64i32..64))) {
        // All four vertices in the plane z = x / 2 + y / 4 (exact in binary).
        let t: Tet = p.map(|q| {
            let (x, y) = (q[0] as f64 / 8.0, q[1] as f64 / 8.0);
            [x, y, x / 2.0 + y / 4.0]
        });
        prop_assert_eq!(orient3d(t[0], t[1], t[2], t[3]), Sign::Zero);
        prop_assert_eq!(tetra::measures(&t), Err(InvalidElement::Degenerate));
        prop_assert!(tetra::measure(&t, Measure::MinDihedral).unwrap().is_nan());
    }
}
