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
//!   the vertex, since both contain it): a feature-edge vertex; more: a corner.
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
/// `u32::MAX`) of a mesh of dimension `dim` with coordinates `coords`.
pub(crate) fn classify<const K: usize>(
    dim: usize,
    coords: &[f64],
    boundary_facets: &[[u32; K]],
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
            3 => facet_kind(coords, v, mine, boundary_facets),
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

fn facet_kind<const K: usize>(coords: &[f64], _v: usize, mine: &[u32], facets: &[[u32; K]]) -> VertexKind {
    let p = |u: u32| point::<3>(coords, u as usize);
    // The first triangle of each plane met so far (at most three are needed to decide).
    let mut planes: [[u32; 3]; 3] = [[0; 3]; 3];
    let mut n = 0;
    for &f in mine {
        let t = [facets[f as usize][0], facets[f as usize][1], facets[f as usize][2]];
        let on = |q: &[u32; 3]| t.iter().all(|&u| orient3d(p(q[0]), p(q[1]), p(q[2]), p(u)) == Sign::Zero);
        if planes[..n].iter().any(on) {
            continue;
        }
        if n == 2 {
            return VertexKind::Corner;
        }
        planes[n] = t;
        n += 1;
    }
    match n {
        1 => VertexKind::Facet,
        2 => VertexKind::FeatureEdge,
        _ => VertexKind::Corner,
    }
}
