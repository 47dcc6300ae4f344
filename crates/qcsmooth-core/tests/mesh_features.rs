//! Boundary features of the vertices (exact predicates): segment, facet, feature-edge and
//! corner vertices of squares, cubes, curved and bent boundaries.

use qcsmooth_core::mesh::generate::{
    cube_tets, icosahedral_star, perturbed_cube, perturbed_square, square_triangles,
};
use qcsmooth_core::mesh::{BuildOptions, VertexKind};
use qcsmooth_core::{CellKind, Mesh};

fn counts(m: &Mesh) -> [usize; 5] {
    let mut c = [0; 5];
    for v in 0..m.n_vertices() {
        c[m.vertex_kind(v) as usize] += 1;
    }
    c
}

#[test]
fn a_square_has_four_corners_and_segment_vertices_between() {
    let (c, t) = square_triangles(7, 5);
    let (m, d) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    // 8 x 6 grid points: 6 * 4 interior, 4 corners, the rest on the sides.
    assert_eq!(counts(&m), [24, 20, 0, 0, 4]);
    assert_eq!(d.vertex_kinds, counts(&m));
    // Perturbing the interior changes nothing on the boundary.
    let p = perturbed_square(400, 0.3, 3);
    let k = counts(&p);
    assert_eq!(k[VertexKind::Corner as usize], 4);
    assert_eq!(k[VertexKind::Segment as usize], 4 * 18);
}

#[test]
fn a_cube_has_corners_feature_edges_and_facets() {
    let n = 4;
    let (c, t) = cube_tets(n);
    let (m, d) = Mesh::build(3, c, &[(CellKind::Tetra, &t)], &BuildOptions::default()).unwrap();
    let k = counts(&m);
    assert_eq!(k, [(n - 1).pow(3), 0, 6 * (n - 1).pow(2), 12 * (n - 1), 8]);
    assert_eq!(d.vertex_kinds, k);
    assert_eq!(counts(&perturbed_cube(125, 0.3, 2)), [27, 0, 54, 36, 8]);
}

#[test]
fn curved_boundaries_are_corners_and_the_tiniest_bend_is_seen() {
    // A perturbed icosahedron: no two boundary triangles coplanar.
    let m = icosahedral_star(5, false, false);
    assert_eq!(counts(&m), [1, 0, 0, 0, 12]);
    // One side vertex of a square moved off its line by 1e-200 (exact arithmetic: no
    // tolerance hides it) becomes a corner, and so do its two neighbours on that side.
    let (mut c, t) = square_triangles(4, 4);
    let side = (0..c.len() / 2).find(|&i| c[2 * i + 1] == 0.0 && c[2 * i] == 0.5).unwrap();
    c[2 * side + 1] = -1e-200;
    let (m, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    assert_eq!(m.vertex_kind(side), VertexKind::Corner);
    let k = counts(&m);
    // The bent vertex and its two neighbours on that side are corners now.
    assert_eq!(k[VertexKind::Corner as usize], 4 + 3);
}

#[test]
fn a_vertex_beside_a_crack_or_a_folded_spike_is_a_corner() {
    // A fan about v = 0 slit along the positive x axis: its first and last vertices coincide
    // (a crack of duplicated vertices), so v's two boundary neighbours are collinear with it
    // (one point) but not on either side of it.
    let c = vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0, 1.0, 0.0];
    let t = [0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5];
    let (m, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    assert_eq!(m.vertex_kind(0), VertexKind::Corner);
    // The same fan slit with its two sides of different lengths: v's neighbours lie on one
    // side of it, at 1 and 2 along the line (a spike folded back): a corner too.
    let c = vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0, 2.0, 0.0];
    let (m, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
    assert_eq!(m.vertex_kind(0), VertexKind::Corner);
    // Straight through v (its neighbours on both sides): a segment vertex.
    let c = vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0];
    let (m, _) =
        Mesh::build(2, c, &[(CellKind::Triangle, &[0, 1, 2, 0, 2, 3])], &BuildOptions::default()).unwrap();
    assert_eq!(m.vertex_kind(0), VertexKind::Segment);
}
