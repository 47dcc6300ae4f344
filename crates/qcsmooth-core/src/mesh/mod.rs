//! The mesh model: vertices, cells, vertex stars (CSR), boundary, fixed flags, orientation.
//!
//! A [`Mesh`] is validated once, when it is built ([`Mesh::build`]); the sweep drivers then move
//! coordinates only, never topology.
//!
//! # Invariants (checked by [`Mesh::check_invariants`])
//! - `coords.len() == n_vertices * dim`, every coordinate finite;
//! - every cell has `kind.n_nodes()` distinct vertex ids `< n_vertices`;
//! - planar meshes (`dim == 2`) hold triangles and quads only, solid meshes (`dim == 3`) tets
//!   only, and meshes of dimension 4 to [`MAX_MESH_DIM`] simplices of their dimension only;
//! - every cell that was valid in the input is positively oriented (exact predicates), after the
//!   per-component normalisation done by `build`;
//! - the vertex-to-cell CSR lists each cell exactly once under each of its vertices, in
//!   increasing cell order; the vertex-to-vertex CSR is symmetric and sorted;
//! - boundary vertices (on a facet used by one cell) and vertices of input cells that were not
//!   valid are fixed.

mod adjacency;
mod build;
pub mod features;
pub mod frame;
pub mod generate;
mod invariants;
pub mod surface;
pub mod validity;

pub use build::{BuildOptions, Diagnostics};
pub use features::VertexKind;
pub use validity::{cell_validity, Validity};

/// Largest coordinate magnitude accepted: squared lengths and areas of such meshes stay
/// finite in double precision (beyond it, a mesh is refused, never silently mismeasured).
pub const MAX_COORD: f64 = 1e100;

/// Smallest extent (the largest side of the bounding box) of a mesh accepted: below it the
/// products of lengths that the quality measures take (up to the sixth power) underflow.
pub const MIN_EXTENT: f64 = 1e-50;

/// The range error of a mesh whose vertex `v` has a coordinate beyond [`MAX_COORD`].
pub(crate) fn beyond_max_coord(v: usize) -> crate::Error {
    crate::Error::CoordinateRange(format!(
        "vertex {v} has a coordinate beyond +-{MAX_COORD:e}; scale the mesh"
    ))
}

/// Kind of a mesh cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CellKind {
    /// 3-node planar triangle.
    Triangle,
    /// 4-node planar quadrilateral, nodes in cyclic order.
    Quad,
    /// 4-node tetrahedron.
    Tetra,
    /// 5-node 4-simplex (meshes given through the API: meshio has no such cell).
    Simplex4,
    /// 6-node 5-simplex.
    Simplex5,
    /// 7-node 6-simplex.
    Simplex6,
}

const SIMPLEX4_EDGES: &[[usize; 2]] =
    &[[0, 1], [0, 2], [0, 3], [0, 4], [1, 2], [1, 3], [1, 4], [2, 3], [2, 4], [3, 4]];
const SIMPLEX4_FACETS: &[&[usize]] =
    &[&[1, 2, 3, 4], &[0, 2, 3, 4], &[0, 1, 3, 4], &[0, 1, 2, 4], &[0, 1, 2, 3]];
const SIMPLEX5_EDGES: &[[usize; 2]] = &[
    [0, 1],
    [0, 2],
    [0, 3],
    [0, 4],
    [0, 5],
    [1, 2],
    [1, 3],
    [1, 4],
    [1, 5],
    [2, 3],
    [2, 4],
    [2, 5],
    [3, 4],
    [3, 5],
    [4, 5],
];
const SIMPLEX5_FACETS: &[&[usize]] = &[
    &[1, 2, 3, 4, 5],
    &[0, 2, 3, 4, 5],
    &[0, 1, 3, 4, 5],
    &[0, 1, 2, 4, 5],
    &[0, 1, 2, 3, 5],
    &[0, 1, 2, 3, 4],
];
const SIMPLEX6_EDGES: &[[usize; 2]] = &[
    [0, 1],
    [0, 2],
    [0, 3],
    [0, 4],
    [0, 5],
    [0, 6],
    [1, 2],
    [1, 3],
    [1, 4],
    [1, 5],
    [1, 6],
    [2, 3],
    [2, 4],
    [2, 5],
    [2, 6],
    [3, 4],
    [3, 5],
    [3, 6],
    [4, 5],
    [4, 6],
    [5, 6],
];
const SIMPLEX6_FACETS: &[&[usize]] = &[
    &[1, 2, 3, 4, 5, 6],
    &[0, 2, 3, 4, 5, 6],
    &[0, 1, 3, 4, 5, 6],
    &[0, 1, 2, 4, 5, 6],
    &[0, 1, 2, 3, 5, 6],
    &[0, 1, 2, 3, 4, 6],
    &[0, 1, 2, 3, 4, 5],
];

/// Largest simplex dimension of a mesh.
pub const MAX_MESH_DIM: usize = 6;

impl CellKind {
    /// Number of nodes of a cell of this kind.
    pub const fn n_nodes(self) -> usize {
        match self {
            CellKind::Triangle => 3,
            CellKind::Quad | CellKind::Tetra => 4,
            CellKind::Simplex4 => 5,
            CellKind::Simplex5 => 6,
            CellKind::Simplex6 => 7,
        }
    }
    /// The simplex kind of dimension `dim` (2: triangles, 3: tetrahedra, up to
    /// [`MAX_MESH_DIM`]).
    pub const fn simplex(dim: usize) -> Option<CellKind> {
        match dim {
            2 => Some(CellKind::Triangle),
            3 => Some(CellKind::Tetra),
            4 => Some(CellKind::Simplex4),
            5 => Some(CellKind::Simplex5),
            6 => Some(CellKind::Simplex6),
            _ => None,
        }
    }
    /// Dimension of the space the cell lives in (2 for planar cells, 3 for tets).
    pub const fn dim(self) -> usize {
        match self {
            CellKind::Triangle | CellKind::Quad => 2,
            CellKind::Tetra => 3,
            CellKind::Simplex4 => 4,
            CellKind::Simplex5 => 5,
            CellKind::Simplex6 => 6,
        }
    }
    /// The meshio name of the kind.
    pub const fn name(self) -> &'static str {
        match self {
            CellKind::Triangle => "triangle",
            CellKind::Quad => "quad",
            CellKind::Tetra => "tetra",
            CellKind::Simplex4 => "simplex4",
            CellKind::Simplex5 => "simplex5",
            CellKind::Simplex6 => "simplex6",
        }
    }
    /// Parses a meshio cell-type name.
    pub fn from_name(s: &str) -> Option<CellKind> {
        match s {
            "triangle" => Some(CellKind::Triangle),
            "quad" => Some(CellKind::Quad),
            "tetra" => Some(CellKind::Tetra),
            "simplex4" => Some(CellKind::Simplex4),
            "simplex5" => Some(CellKind::Simplex5),
            "simplex6" => Some(CellKind::Simplex6),
            _ => None,
        }
    }
    /// Local edges (pairs of local node indices) used for vertex neighbourhoods.
    pub const fn edges(self) -> &'static [[usize; 2]] {
        match self {
            CellKind::Triangle => &[[0, 1], [1, 2], [2, 0]],
            CellKind::Quad => &[[0, 1], [1, 2], [2, 3], [3, 0]],
            CellKind::Tetra => &[[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]],
            CellKind::Simplex4 => SIMPLEX4_EDGES,
            CellKind::Simplex5 => SIMPLEX5_EDGES,
            CellKind::Simplex6 => SIMPLEX6_EDGES,
        }
    }
    /// Local facets (boundary pieces of codimension one: edges in 2D, faces in 3D).
    pub const fn facets(self) -> &'static [&'static [usize]] {
        match self {
            CellKind::Triangle => &[&[0, 1], &[1, 2], &[2, 0]],
            CellKind::Quad => &[&[0, 1], &[1, 2], &[2, 3], &[3, 0]],
            CellKind::Tetra => &[&[1, 2, 3], &[0, 3, 2], &[0, 1, 3], &[0, 2, 1]],
            CellKind::Simplex4 => SIMPLEX4_FACETS,
            CellKind::Simplex5 => SIMPLEX5_FACETS,
            CellKind::Simplex6 => SIMPLEX6_FACETS,
        }
    }
}

/// A validated planar (triangle / quad / mixed) or tetrahedral mesh.
///
/// Coordinates are a flat `n_vertices * dim` array of f64 in the working frame (for planar
/// meshes given with three coordinates, the plane's own 2D frame: see [`frame`]).
#[derive(Clone, Debug)]
pub struct Mesh {
    pub(crate) dim: usize,
    pub(crate) coords: Vec<f64>,
    pub(crate) kinds: Vec<CellKind>,
    /// CSR offsets of cells into `nodes` (`n_cells + 1` entries).
    pub(crate) cell_offsets: Vec<usize>,
    pub(crate) nodes: Vec<u32>,
    /// Vertex -> incident cells.
    pub(crate) vc_offsets: Vec<usize>,
    pub(crate) vc_cells: Vec<u32>,
    /// Vertex -> edge-neighbour vertices.
    pub(crate) vv_offsets: Vec<usize>,
    pub(crate) vv_nbrs: Vec<u32>,
    pub(crate) boundary: Vec<bool>,
    pub(crate) fixed: Vec<bool>,
    /// Cells that were not valid in the input (degenerate, inverted or duplicated): never
    /// judged by their quality, their vertices never move.
    pub(crate) frozen_cell: Vec<bool>,
    /// The region of each cell (empty: one region; [`BuildOptions::regions`]).
    pub(crate) region: Vec<u32>,
    /// What the boundary looks like around each vertex ([`features`]).
    pub(crate) vertex_kind: Vec<VertexKind>,
    /// Vertices fixed for a reason other than lying on the boundary: given fixed by the
    /// caller (or a `fixed` array, or the vertices of lower-dimensional cells), or vertices of
    /// an invalid input cell. They never move, not even along a boundary feature.
    pub(crate) held: Vec<bool>,
}

impl Mesh {
    /// Working dimension (2 planar, 3 tetrahedra, 4 to [`MAX_MESH_DIM`] simplices).
    #[inline]
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of vertices.
    #[inline]
    pub fn n_vertices(&self) -> usize {
        self.coords.len() / self.dim
    }
    /// Number of cells.
    #[inline]
    pub fn n_cells(&self) -> usize {
        self.kinds.len()
    }
    /// Flat coordinates, `n_vertices * dim`.
    #[inline]
    pub fn coords(&self) -> &[f64] {
        &self.coords
    }
    /// Mutable flat coordinates (topology is fixed; callers keep cells valid).
    #[inline]
    pub fn coords_mut(&mut self) -> &mut [f64] {
        &mut self.coords
    }
    /// Point `v` as a const-size array (`D` must equal `dim`).
    #[inline]
    pub fn point<const D: usize>(&self, v: usize) -> [f64; D] {
        debug_assert_eq!(D, self.dim);
        crate::geom::point::<D>(&self.coords, v)
    }
    /// Sets point `v`.
    #[inline]
    pub fn set_point<const D: usize>(&mut self, v: usize, p: [f64; D]) {
        debug_assert_eq!(D, self.dim);
        self.coords[v * D..v * D + D].copy_from_slice(&p);
    }
    /// Kind of cell `c`.
    #[inline]
    pub fn kind(&self, c: usize) -> CellKind {
        self.kinds[c]
    }
    /// Vertex ids of cell `c` (positively oriented, see the type's invariants).
    #[inline]
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.nodes[self.cell_offsets[c]..self.cell_offsets[c + 1]]
    }
    /// Cells incident to vertex `v`, increasing.
    #[inline]
    pub fn cells_of(&self, v: usize) -> &[u32] {
        &self.vc_cells[self.vc_offsets[v]..self.vc_offsets[v + 1]]
    }
    /// Edge neighbours of vertex `v`, increasing.
    #[inline]
    pub fn neighbors(&self, v: usize) -> &[u32] {
        &self.vv_nbrs[self.vv_offsets[v]..self.vv_offsets[v + 1]]
    }
    /// Whether `v` lies on the mesh boundary.
    #[inline]
    pub fn is_boundary(&self, v: usize) -> bool {
        self.boundary[v]
    }
    /// Whether `v` must not move.
    #[inline]
    pub fn is_fixed(&self, v: usize) -> bool {
        self.fixed[v]
    }
    /// Whether cell `c` was invalid (degenerate, inverted, duplicated) in the input.
    #[inline]
    pub fn is_frozen_cell(&self, c: usize) -> bool {
        self.frozen_cell[c]
    }
    /// What the boundary looks like around vertex `v` (exact predicates, see [`features`]).
    #[inline]
    pub fn vertex_kind(&self, v: usize) -> VertexKind {
        self.vertex_kind[v]
    }
    /// Fixed flags of all vertices.
    pub fn fixed_flags(&self) -> &[bool] {
        &self.fixed
    }
    /// Marks vertex `v` fixed (held: it never moves, not even along a boundary feature).
    pub fn fix_vertex(&mut self, v: usize) {
        self.fixed[v] = true;
        self.held[v] = true;
    }
    /// Whether `v` is fixed for a reason other than lying on the boundary (see the field).
    #[inline]
    pub fn is_held(&self, v: usize) -> bool {
        self.held[v]
    }
    /// Whether boundary vertex `v` may slide within its boundary feature without changing the
    /// domain: a segment vertex of a planar mesh, a facet or feature-edge vertex of a
    /// tetrahedral one, that is not held.
    #[inline]
    pub fn can_slide(&self, v: usize) -> bool {
        matches!(self.vertex_kind[v], VertexKind::Segment | VertexKind::Facet | VertexKind::FeatureEdge)
            && !self.held[v]
    }
    /// Whether the facet that cells `a` and `b` share (when they do) is part of a boundary
    /// feature: an interface between two regions ([`BuildOptions::regions`]).
    #[inline]
    pub fn separates(&self, a: usize, b: usize) -> bool {
        !self.region.is_empty() && self.region[a] != self.region[b]
    }
    /// Number of free (movable) vertices.
    pub fn n_free(&self) -> usize {
        self.fixed.iter().filter(|f| !**f).count()
    }
    /// The distinct cell kinds present, in [`CellKind`] order.
    pub fn kinds_present(&self) -> Vec<CellKind> {
        let mut out = Vec::new();
        for k in [
            CellKind::Triangle,
            CellKind::Quad,
            CellKind::Tetra,
            CellKind::Simplex4,
            CellKind::Simplex5,
            CellKind::Simplex6,
        ] {
            if self.kinds.contains(&k) {
                out.push(k);
            }
        }
        out
    }
    /// Mean length of the edges from `v` to its neighbours (the local length scale h).
    pub fn mean_edge_length(&self, v: usize) -> f64 {
        // One routine for every dimension, specialised at compile time.
        match self.dim {
            2 => self.mean_edge_length_in::<2>(v),
            3 => self.mean_edge_length_in::<3>(v),
            4 => self.mean_edge_length_in::<4>(v),
            5 => self.mean_edge_length_in::<5>(v),
            _ => self.mean_edge_length_in::<6>(v),
        }
    }

    fn mean_edge_length_in<const D: usize>(&self, v: usize) -> f64 {
        let nb = self.neighbors(v);
        if nb.is_empty() {
            return 0.0;
        }
        let p: [f64; D] = self.point(v);
        let mut s = 0.0;
        for &u in nb {
            let q: [f64; D] = self.point(u as usize);
            let mut l2 = 0.0;
            for i in 0..D {
                l2 += (p[i] - q[i]) * (p[i] - q[i]);
            }
            s += l2.sqrt();
        }
        s / nb.len() as f64
    }
}

#[cfg(test)]
mod tests;
