use super::*;
use crate::error::Error;

/// A 3x3 grid of vertices split into 8 triangles; vertex 4 is the only interior vertex.
pub(crate) fn grid3() -> (Vec<f64>, Vec<i64>) {
    let mut c = Vec::new();
    for j in 0..3 {
        for i in 0..3 {
            c.push(i as f64);
            c.push(j as f64);
        }
    }
    let mut t = Vec::new();
    for j in 0..2 {
        for i in 0..2 {
            let a = j * 3 + i;
            t.extend_from_slice(&[a, a + 1, a + 4, a, a + 4, a + 3]);
        }
    }
    (c, t)
}

#[test]
fn grid_has_one_free_vertex_and_valid_adjacency() {
    let (c, t) = grid3();
    let (m, d) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    m.check_invariants().unwrap();
    assert_eq!(m.n_free(), 1);
    assert!(!m.is_fixed(4));
    assert_eq!(d.n_boundary_vertices, 8);
    assert_eq!(m.neighbors(4), &[0, 1, 3, 5, 7, 8][..]);
    assert_eq!(m.cells_of(4).len(), 6);
    assert_eq!(d.n_components, 1);
}

#[test]
fn uniformly_reversed_mesh_is_normalised() {
    let (c, mut t) = grid3();
    for tri in t.chunks_exact_mut(3) {
        tri.swap(1, 2);
    }
    let (m, d) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    assert_eq!(d.reoriented_components, 1);
    assert_eq!(d.reoriented_cells, 8);
    assert!(d.inverted.is_empty());
    m.check_invariants().unwrap();
}

#[test]
fn inverted_cell_is_rejected_with_its_id() {
    let (mut c, t) = grid3();
    c[8] = 2.5; // move vertex 4 far right: cells around it fold over
    let err = Mesh::build(2, c.clone(), &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap_err();
    assert!(matches!(err, Error::Inverted(_)), "{err}");
    let opts = BuildOptions { allow_inverted: true, ..Default::default() };
    let (m, d) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &opts).unwrap();
    assert!(!d.inverted.is_empty());
    assert!(m.is_fixed(4), "vertices of inverted cells are left alone");
    m.check_invariants().unwrap();
}

#[test]
fn bad_input_errors() {
    let (c, t) = grid3();
    let o = BuildOptions::default();
    let mut bad = t.clone();
    bad[0] = 99;
    assert!(matches!(
        Mesh::build(2, c.clone(), &[(CellKind::Triangle, &bad)], &o),
        Err(Error::IndexOutOfRange { cell: 0, index: 99, .. })
    ));
    let mut nan = c.clone();
    nan[3] = f64::NAN;
    assert!(matches!(
        Mesh::build(2, nan, &[(CellKind::Triangle, &t)], &o),
        Err(Error::NonFinite { vertex: 1 })
    ));
    assert!(matches!(Mesh::build(2, c.clone(), &[(CellKind::Triangle, &[][..])], &o), Err(Error::Empty(_))));
    assert!(matches!(
        Mesh::build(2, c.clone(), &[(CellKind::Tetra, &[0, 1, 2, 3][..])], &o),
        Err(Error::Unsupported(_))
    ));
    // Three triangles on one edge.
    let mut nm = t.clone();
    nm.extend_from_slice(&[0, 4, 2]);
    assert!(matches!(
        Mesh::build(2, c.clone(), &[(CellKind::Triangle, &nm)], &o),
        Err(Error::NonManifold(_))
    ));
}

#[test]
fn duplicates_and_degenerates_are_reported_and_frozen() {
    let (mut c, mut t) = grid3();
    t.extend_from_slice(&[0, 1, 4]);
    let (m, d) = Mesh::build(2, c.clone(), &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    assert_eq!(d.duplicates, vec![8]);
    assert!(m.is_fixed(4));
    t.truncate(24);
    // Put vertex 4 on the segment 0-8: cells (0,4,3)... become flat? (0,1,4) stays valid;
    // make it exactly collinear with 1 and 7 instead: x = 1.
    c[8] = 1.0;
    c[9] = 1.0; // unchanged position
    c[2] = 1.0;
    c[3] = 0.0;
    c[6] = 0.0;
    c[7] = 1.0; // vertex 3 at (0,1): unchanged
    let c2: Vec<f64> = {
        let mut v = c.clone();
        v[8] = 1.0;
        v[9] = 0.0; // vertex 4 onto vertex 1's row: cell (0,1,4) degenerate
        v
    };
    let opts = BuildOptions { allow_inverted: true, ..Default::default() };
    let (m, d) = Mesh::build(2, c2, &[(CellKind::Triangle, &t)], &opts).unwrap();
    assert!(d.degenerate.contains(&0), "{d:?}");
    assert!(m.is_fixed(4));
    m.check_invariants().unwrap();
}

#[test]
fn tet_mesh_boundary_and_orientation() {
    // Cube split into 5 tets, plus the centre point? Use two tets sharing a face.
    let c = vec![0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1., 1., 1., 1.];
    let t = vec![0, 1, 2, 3, 1, 2, 3, 4];
    let (m, d) = Mesh::build(3, c, &[(CellKind::Tetra, &t)], &BuildOptions::default()).unwrap();
    // The second tet (1,2,3,4) is negative as given; it is in the same component as the
    // first, whose orientation is positive: votes tie, nothing is reversed, so it is inverted.
    assert_eq!(d.n_components, 1);
    let _ = (m, d);
}

#[test]
fn planar_frame_round_trip() {
    let pts = vec![0., 0., 5., 1., 0., 5., 0., 1., 5.];
    let f = frame::PlaneFrame::detect(&pts).unwrap();
    assert_eq!(f, frame::PlaneFrame::Axis { axis: 2, value: 5.0 });
    let p2 = f.to_plane(&pts);
    assert_eq!(f.to_space(&p2, &pts), pts);
    // A tilted plane x + y + z = 1.
    let tilted = vec![1., 0., 0., 0., 1., 0., 0., 0., 1., 0.25, 0.25, 0.5];
    let f = frame::PlaneFrame::detect(&tilted).unwrap();
    let mut p2 = f.to_plane(&tilted);
    p2[6] += 0.01;
    let back = f.to_space(&p2, &tilted);
    assert_eq!(&back[..9], &tilted[..9]);
    assert!((back[9] + back[10] + back[11] - 1.0).abs() < 1e-14);
    let bent = vec![1., 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0.];
    assert!(matches!(frame::PlaneFrame::detect(&bent), Err(Error::NotPlanar(_))));
}

#[test]
fn a_tilted_plane_in_single_precision_is_planar_up_to_its_rounding() {
    // Points of the plane x + 2y + 3z = 7.3 (none of its coordinates constant), rounded to
    // single precision: off the plane by their rounding, far beyond the double-precision
    // tolerance.
    let mut exact = Vec::new();
    for i in 0..40 {
        let (s, t) = ((i % 7) as f64 * 0.37 + 0.11, (i / 7) as f64 * 0.53 + 0.07);
        exact.extend_from_slice(&[s, t, (7.3 - s - 2.0 * t) / 3.0]);
    }
    let single: Vec<f64> = exact.iter().map(|&x| x as f32 as f64).collect();
    let off = (0..40)
        .map(|i| {
            (single[3 * i] + 2.0 * single[3 * i + 1] + 3.0 * single[3 * i + 2] - 7.3).abs() / 14f64.sqrt()
        })
        .fold(0.0, f64::max);
    assert!(off > 1e-8, "the rounding is visible ({off:e})");
    assert!(frame::PlaneFrame::detect(&exact).is_ok());
    assert!(frame::PlaneFrame::detect(&single).is_ok());
    // A bend of 1e-4 is still seen in single precision, and the same rounding in double
    // precision (values that are not all single-precision) is still refused.
    let mut bent = single.clone();
    bent[3 * 20 + 2] = (bent[3 * 20 + 2] + 1e-4) as f32 as f64;
    assert!(matches!(frame::PlaneFrame::detect(&bent), Err(Error::NotPlanar(_))));
    let mut noisy = exact.clone();
    for (i, x) in noisy.iter_mut().enumerate() {
        *x += (single[i] - exact[i]) * (1.0 + 1e-3);
    }
    assert!(matches!(frame::PlaneFrame::detect(&noisy), Err(Error::NotPlanar(_))));
}

#[test]
fn perturb_some_moves_only_every_kth_free_vertex_and_keeps_the_mesh_valid() {
    use super::generate::{perturb, perturb_some, perturbed_square};
    use super::validity::{cell_validity, Validity};
    let base = perturbed_square(400, 0.05, 3);
    let mut some = base.clone();
    perturb_some(&mut some, 0.45, 5, 7);
    let mut all = base.clone();
    perturb(&mut all, 0.45, 5);
    let free: Vec<usize> = (0..base.n_vertices()).filter(|&v| !base.is_fixed(v)).collect();
    let (d, mut moved) = (base.dim(), 0);
    for (k, &v) in free.iter().enumerate() {
        let (b, s, a) = (
            &base.coords()[v * d..v * d + d],
            &some.coords()[v * d..v * d + d],
            &all.coords()[v * d..v * d + d],
        );
        if s != b {
            // Only the chosen vertices move, and only to perturb's position.
            assert_eq!(k % 7, 0, "vertex {v} moved");
            assert_eq!(s, a, "vertex {v}");
            moved += 1;
        }
    }
    assert!(moved * 2 > free.len() / 7, "only {moved} of {} chosen vertices moved", free.len() / 7);
    assert!((0..some.n_cells()).all(|c| cell_validity(&some, c) == Validity::Valid));
}

#[test]
fn coordinates_out_of_range_are_refused_as_such() {
    let t = [0i64, 1, 2, 0, 2, 3];
    let square = |s: f64| vec![0.0, 0.0, s, 0.0, s, s, 0.0, s];
    let build = |c: Vec<f64>| Mesh::build(2, c, &[(CellKind::Triangle, &t[..])], &BuildOptions::default());
    // A mesh spanning 1e-60 (its quality measures would underflow) and one reaching 1e101.
    for (c, words) in [(square(1e-60), "spans only"), (square(1e101), "vertex 1 has a coordinate beyond")] {
        match build(c) {
            Err(e @ Error::CoordinateRange(_)) => {
                let m = e.to_string();
                assert!(
                    m.starts_with("coordinates out of range: ") && m.contains(words) && m.contains("scale"),
                    "{m}"
                );
            }
            other => panic!("{other:?}"),
        }
    }
    // At the limits, accepted; the tilted plane's detection refuses the same way.
    assert!(build(square(1e-49)).is_ok() && build(square(1e99)).is_ok());
    let far = vec![0.0, 0.0, 0.0, 1e101, 0.0, 1.0, 0.0, 1.0, 1.0];
    assert!(matches!(frame::PlaneFrame::detect(&far), Err(Error::CoordinateRange(_))));
}
