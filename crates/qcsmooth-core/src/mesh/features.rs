//! Boundary features of the vertices, decided by exact predicates: which boundary vertices lie
//! on a straight segment of the boundary (2D), inside a flat facet of it or on a straight
//! feature edge between two flat facets (3D), and which are corners (everything else: curved
//! boundary, the ends of features, vertices of simplex meshes of dimension 4 and more).
//!
//! - 2D: a boundary vertex with exactly two boundary edges whose other ends are collinear
//!   with it (`orient2d = 0`), one on each side of it, lies on a segment.
//! - 3D: the boundary triangles around a vertex are grouped by their plane (a triangle belongs
//!   to a group when its three vertices are coplanar with the group's first triangle,
//!   `orient3d = 0`); one plane: a facet vertex; two planes (which meet along a line through
//!   the vertex, since both contain it): a feature-edge vertex; more: a corner. The cells of
//!   one plane's triangles must all lie on the same side of it (the sign of `orient3d` of
//!   their opposite vertices): at the front of a crack (duplicated vertices on a plane, the
//!   cells on both sides of it) or where two parts of the domain touch the plane from both
//!   sides, the triangles are coplanar but the boundary folds back on itself, and the vertex
//!   is a corner.
//!
//! The facets classified include the interfaces between cell regions
//! ([`super::BuildOptions::regions`]), each once with the cell of its lower region: a vertex
//! of a flat interface is a facet (segment) vertex and slides within it, one where a flat
//! interface meets a flat side of the boundary a feature-edge vertex.
//!
//! Which vertices may move is decided elsewhere (fixed vertices never move, whatever their
//! kind); this module only says what the boundary looks like around each vertex.

use crate::geom::{orient2d, orient3d, point, Sign};

/// What the boundary looks like around a vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VertexKind {
    /// Not on the boundary.
    Interior,
    /// On a straight segment of a planar mesh's boundary.
    Segment,
    /// Inside a flat facet of a tetrahedral mesh's boundary.
    Facet,
    /// On a straight feature edge where two flat facets meet.
    FeatureEdge,
    /// Any other boundary vertex.
    Corner,
}

impl VertexKind {
    /// Every kind, in reporting order.
    pub const ALL: [VertexKind; 5] = [
        VertexKind::Interior,
        VertexKind::Segment,
        VertexKind::Facet,
        VertexKind::FeatureEdge,
        VertexKind::Corner,
    ];

    /// Short name.
    pub const fn name(self) -> &'static str {
        match self {
            VertexKind::Interior => "interior",
            VertexKind::Segment => "segment",
            VertexKind::Facet => "facet",
            VertexKind::FeatureEdge => "feature-edge",
            VertexKind::Corner => "corner",
        }
    }
}

/// The kind of every vertex, from the boundary facets (sorted vertex ids, unused entries
/// `u32::MAX`) of a mesh of dimension `dim` with coordinates `coords`; `opposite(f)` is the
/// node of facet f's cell that is not on it (3D; `u32::MAX` when there is none).
pub(crate) fn classify<const K: usize>(
    dim: usize,
    coords: &[f64],
    boundary_facets: &[[u32; K]],
    opposite: impl Fn(usize) -> u32,
) -> Vec<VertexKind> {
    let nv = coords.len() / dim;
    let mut kind = vec![VertexKind::Interior; nv];
    // Boundary facets per vertex (CSR).
    let mut off = vec![0usize; nv + 1];
    for f in boundary_facets {
        for &v in f.iter().filter(|&&v| v != u32::MAX) {
            off[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        off[v + 1] += off[v];
    }
    let mut fill = off.clone();
    let mut at = vec![0u32; off[nv]];
    for (i, f) in boundary_facets.iter().enumerate() {
        for &v in f.iter().filter(|&&v| v != u32::MAX) {
            at[fill[v as usize]] = i as u32;
            fill[v as usize] += 1;
        }
    }
    for v in 0..nv {
        let mine = &at[off[v]..off[v + 1]];
        if mine.is_empty() {
            continue;
        }
        kind[v] = match dim {
            2 => segment_or_corner(coords, v, mine, boundary_facets),
            3 => facet_kind(coords, mine, boundary_facets, &opposite),
            _ => VertexKind::Corner,
        };
    }
    kind
}

fn segment_or_corner<const K: usize>(
    coords: &[f64],
    v: usize,
    mine: &[u32],
    facets: &[[u32; K]],
) -> VertexKind {
    if mine.len() != 2 {
        return VertexKind::Corner;
    }
    let other = |f: u32| {
        let e = &facets[f as usize];
        if e[0] as usize == v {
            e[1]
        } else {
            e[0]
        }
    };
    let (a, b) = (other(mine[0]), other(mine[1]));
    let p = |u: u32| point::<2>(coords, u as usize);
    let (pa, pv, pb) = (p(a), p(v as u32), p(b));
    // Strictly between its neighbours along the line (exact: the signs of the coordinate
    // differences are): not a spike folded back on its side, nor next to a coincident copy
    // of a neighbour (a crack of duplicated vertices).
    let between = (0..2).all(|k| (pa[k] - pv[k]) * (pb[k] - pv[k]) <= 0.0)
        && (0..2).any(|k| (pa[k] - pv[k]) * (pb[k] - pv[k]) < 0.0);
    if between && orient2d(pa, pv, pb) == Sign::Zero {
        VertexKind::Segment
    } else {
        VertexKind::Corner
    }
}

fn facet_kind<const K: usize>(
    coords: &[f64],
    mine: &[u32],
    facets: &[[u32; K]],
    opposite: &impl Fn(usize) -> u32,
) -> VertexKind {
    let p = |u: u32| point::<3>(coords, u as usize);
    // The first triangle of each plane met so far (at most three are needed to decide), and
    // the side of that plane its cells lie on.
    let mut planes: [([u32; 3], Sign); 2] = [([0; 3], Sign::Zero); 2];
    let mut n = 0;
    for &f in mine {
        let t = [facets[f as usize][0], facets[f as usize][1], facets[f as usize][2]];
        let opp = opposite(f as usize);
        if opp == u32::MAX {
            return VertexKind::Corner;
        }
        let side = |q: &[u32; 3]| orient3d(p(q[0]), p(q[1]), p(q[2]), p(opp));
        let on = |q: &[u32; 3]| t.iter().all(|&u| orient3d(p(q[0]), p(q[1]), p(q[2]), p(u)) == Sign::Zero);
        if let Some((q, s)) = planes[..n].iter().find(|(q, _)| on(q)) {
            if side(q) != *s {
                // (coplanar, but its cell on the other side: the boundary folds back)
                return VertexKind::Corner;
            }
            continue;
        }
        if n == 2 {
            return VertexKind::Corner;
        }
        let s = side(&t);
        if s == Sign::Zero {
            return VertexKind::Corner;
        }
        planes[n] = (t, s);
        n += 1;
    }
    match n {
        1 => VertexKind::Facet,
        2 => VertexKind::FeatureEdge,
        _ => VertexKind::Corner,
    }
}

#[cfg(test)]
mod tests {
    use crate::mesh::generate::cube_tets;
    use crate::mesh::{BuildOptions, CellKind, Mesh, VertexKind};

    /// A crack in a Kuhn cube: the cells above the plane z = 1/2 with x < 1/2 take copies of
    /// that plane's vertices with x < 1/2. The front (x = 1/2 on the plane) has coplanar
    /// boundary triangles with cells on both sides: corners, also where it meets the outer
    /// faces y = 0 and y = 1 (there two planes, one of them folded). Both copies of a vertex
    /// inside the crack are facet vertices (one plane, one side each), and so are the outer
    /// faces' inner vertices.
    #[test]
    fn a_crack_front_is_a_corner() {
        let (mut c, mut t) = cube_tets(4);
        let nv = c.len() / 3;
        let pt = |c: &[f64], v: usize| [c[3 * v], c[3 * v + 1], c[3 * v + 2]];
        let mut copy = vec![usize::MAX; nv];
        for v in 0..nv {
            let p = pt(&c, v);
            if p[2] == 0.5 && p[0] < 0.5 {
                copy[v] = c.len() / 3;
                c.extend_from_slice(&p);
            }
        }
        for cell in t.chunks_mut(4) {
            let mean = |k: usize| cell.iter().map(|&u| c[3 * u as usize + k]).sum::<f64>() / 4.0;
            if mean(2) > 0.5 && mean(0) < 0.5 {
                for u in cell.iter_mut() {
                    if copy[*u as usize] != usize::MAX {
                        *u = copy[*u as usize] as i64;
                    }
                }
            }
        }
        let (m, _) = Mesh::build(3, c.clone(), &[(CellKind::Tetra, &t)], &BuildOptions::default()).unwrap();
        let (mut front, mut inside, mut outer) = (0, 0, 0);
        for v in 0..nv {
            let p = pt(&c, v);
            let open = |k: usize| p[k] > 0.0 && p[k] < 1.0;
            if p[2] == 0.5 && p[0] == 0.5 {
                assert_eq!(m.vertex_kind(v), VertexKind::Corner, "front {p:?}");
                front += 1;
            } else if p[2] == 0.5 && open(0) && p[0] < 0.5 && open(1) {
                assert_eq!(m.vertex_kind(v), VertexKind::Facet, "crack {p:?}");
                assert_eq!(m.vertex_kind(copy[v]), VertexKind::Facet, "crack copy {p:?}");
                inside += 1;
            } else if p[2] == 0.0 && open(0) && open(1) {
                assert_eq!(m.vertex_kind(v), VertexKind::Facet, "outer {p:?}");
                outer += 1;
            }
        }
        assert_eq!((front, inside, outer), (5, 3, 9));
        // The crack's two sides coincide: both copies are held (they never move apart), the
        // rest of the boundary is not.
        for v in 0..nv {
            assert_eq!(m.is_held(v), copy[v] != usize::MAX, "{:?}", pt(&c, v));
            if copy[v] != usize::MAX {
                assert!(m.is_held(copy[v]));
            }
        }
    }
}
