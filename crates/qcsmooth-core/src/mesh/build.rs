//! Building and validating a [`Mesh`] from raw arrays.
//!
//! Checks, in order: empty mesh, non-finite coordinates, cell kinds for the dimension, index
//! range, repeated vertices in a cell, duplicated cells, non-manifold facets, orientation per
//! connected component (uniformly reversed components are normalised; cells whose orientation
//! disagrees with their component are inverted), degenerate cells.

use super::adjacency::{vertex_cells, vertex_neighbors};
use super::validity::{cell_validity, Validity};
use super::{CellKind, Mesh};
use crate::error::{format_ids, Error, Result};

/// Options of [`Mesh::build`].
#[derive(Clone, Debug, Default)]
pub struct BuildOptions {
    /// Keep going when the input has inverted cells (they and their vertices are left alone).
    pub allow_inverted: bool,
    /// Extra vertices that must not move, besides the boundary.
    pub fixed: Vec<usize>,
    /// The region of each cell (empty: one region). A facet between cells of two regions is
    /// an interface: its vertices are fixed like the boundary's, and those on a flat part of
    /// the interfaces (and of the boundary) slide within it ([`super::features`]), so every
    /// region keeps its shape.
    pub regions: Vec<u32>,
}

/// What [`Mesh::build`] found in the input (nothing here stops the build).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics {
    /// Number of connected components (cells joined through shared facets).
    pub n_components: usize,
    /// Number of components whose cells were all reversed and have been re-oriented.
    pub reoriented_components: usize,
    /// Number of cells whose node order was reversed by that normalisation.
    pub reoriented_cells: usize,
    /// Cells that repeat the vertex set of an earlier cell.
    pub duplicates: Vec<usize>,
    /// Cells with zero area / volume (or, quads, a straight corner).
    pub degenerate: Vec<usize>,
    /// Cells inverted (or, quads, non-convex) relative to their component's orientation.
    pub inverted: Vec<usize>,
    /// Number of boundary vertices.
    pub n_boundary_vertices: usize,
    /// Number of vertices of each [`super::VertexKind`], in the order of
    /// [`super::VertexKind::ALL`] (interior, segment, facet, feature-edge, corner).
    pub vertex_kinds: [usize; 5],
}

struct Dsu(Vec<u32>);
impl Dsu {
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[x as usize];
            self.0[x as usize] = self.0[p as usize];
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.0[hi as usize] = lo;
        }
    }
}

/// Largest number of nodes of a cell (a 6-simplex).
const MAXK: usize = super::MAX_MESH_DIM + 1;

fn reverse_cell(kind: CellKind, n: &mut [u32]) {
    match kind {
        CellKind::Quad => n.swap(1, 3),
        // Simplices: one transposition reverses the orientation.
        _ => n.swap(1, 2),
    }
}

/// Float sign of the orientation used to vote per component: +1, -1 or 0.
fn orientation_vote(kind: CellKind, coords: &[f64], n: &[u32]) -> i32 {
    use crate::geom::{orient2d, orient3d, point, Sign};
    let s = match kind {
        CellKind::Triangle => orient2d(
            point::<2>(coords, n[0] as usize),
            point::<2>(coords, n[1] as usize),
            point::<2>(coords, n[2] as usize),
        ),
        CellKind::Tetra => orient3d(
            point::<3>(coords, n[0] as usize),
            point::<3>(coords, n[1] as usize),
            point::<3>(coords, n[2] as usize),
            point::<3>(coords, n[3] as usize),
        ),
        CellKind::Simplex4 => simplex_orientation::<4>(coords, n),
        CellKind::Simplex5 => simplex_orientation::<5>(coords, n),
        CellKind::Simplex6 => simplex_orientation::<6>(coords, n),
        CellKind::Quad => {
            // Shoelace area: the sign of a (possibly non-convex) quad's orientation.
            let mut a = 0.0;
            for i in 0..4 {
                let p = point::<2>(coords, n[i] as usize);
                let q = point::<2>(coords, n[(i + 1) % 4] as usize);
                a += p[0] * q[1] - p[1] * q[0];
            }
            if a > 0.0 {
                Sign::Positive
            } else if a < 0.0 {
                Sign::Negative
            } else {
                Sign::Zero
            }
        }
    };
    match s {
        crate::geom::Sign::Positive => 1,
        crate::geom::Sign::Negative => -1,
        crate::geom::Sign::Zero => 0,
    }
}

/// Exact orientation of the simplex with nodes `n` (D+1 of them).
fn simplex_orientation<const D: usize>(coords: &[f64], n: &[u32]) -> crate::geom::Sign {
    let mut p = [[0.0; D]; 8];
    for (k, &u) in n.iter().enumerate() {
        p[k] = crate::geom::point::<D>(coords, u as usize);
    }
    crate::geom::orient_nd(&p[..D + 1])
}

impl Mesh {
    /// Builds and validates a mesh.
    ///
    /// - `dim`: 2 (triangles and quads) or 3 (tetrahedra); planar meshes given with three
    ///   coordinates are mapped to their plane first with [`super::frame::PlaneFrame`];
    /// - `coords`: `n_vertices * dim` coordinates;
    /// - `blocks`: cell blocks `(kind, connectivity)`, connectivity `#cells * kind.n_nodes()`.
    ///
    /// Returns the mesh and what was found in the input, or the first fatal problem.
    pub fn build(
        dim: usize,
        coords: Vec<f64>,
        blocks: &[(CellKind, &[i64])],
        opts: &BuildOptions,
    ) -> Result<(Mesh, Diagnostics)> {
        if !(2..=super::MAX_MESH_DIM).contains(&dim) {
            return Err(Error::Unsupported(format!(
                "{dim}-dimensional coordinates (supported: 2 to {})",
                super::MAX_MESH_DIM
            )));
        }
        if coords.is_empty() {
            return Err(Error::Empty("no vertices".into()));
        }
        if coords.len() % dim != 0 {
            return Err(Error::InvalidOption(format!(
                "coordinate array length {} is not a multiple of {dim}",
                coords.len()
            )));
        }
        let nv = coords.len() / dim;
        if let Some(i) = coords.iter().position(|x| !x.is_finite()) {
            return Err(Error::NonFinite { vertex: i / dim });
        }
        if let Some(i) = coords.iter().position(|x| x.abs() > super::MAX_COORD) {
            return Err(super::beyond_max_coord(i / dim));
        }
        let extent = (0..dim)
            .map(|k| {
                let axis = coords.iter().skip(k).step_by(dim);
                let (lo, hi) =
                    axis.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
                hi - lo
            })
            .fold(0.0, f64::max);
        if extent > 0.0 && extent < super::MIN_EXTENT {
            return Err(Error::CoordinateRange(format!(
                "the mesh spans only {extent:e}, less than {:e}, where its measures would underflow; scale the mesh",
                super::MIN_EXTENT
            )));
        }
        let mut kinds = Vec::new();
        let mut nodes: Vec<u32> = Vec::new();
        let mut cell_offsets = vec![0usize];
        for (kind, conn) in blocks {
            if kind.dim() != dim {
                let want = match dim {
                    2 => "triangle and quad".to_string(),
                    d => CellKind::simplex(d).map_or("simplex".to_string(), |k| k.name().to_string()),
                };
                return Err(Error::Unsupported(format!(
                    "{} cells in a {dim}-dimensional mesh (expected {want} cells)",
                    kind.name()
                )));
            }
            let k = kind.n_nodes();
            if conn.len() % k != 0 {
                return Err(Error::InvalidOption(format!(
                    "{} connectivity length {} is not a multiple of {k}",
                    kind.name(),
                    conn.len()
                )));
            }
            for cell in conn.chunks_exact(k) {
                let c = kinds.len();
                for (i, &ix) in cell.iter().enumerate() {
                    if ix < 0 || ix as u64 >= nv as u64 {
                        return Err(Error::IndexOutOfRange { cell: c, index: ix, n_vertices: nv });
                    }
                    if cell[..i].contains(&ix) {
                        return Err(Error::Unsupported(format!(
                            "cell {c} uses vertex {ix} twice (a collapsed {})",
                            kind.name()
                        )));
                    }
                    nodes.push(ix as u32);
                }
                kinds.push(*kind);
                cell_offsets.push(nodes.len());
            }
        }
        let nc = kinds.len();
        if !opts.regions.is_empty() && opts.regions.len() != nc {
            return Err(Error::InvalidOption(format!("{} cell regions for {nc} cells", opts.regions.len())));
        }
        let region = |c: usize| opts.regions.get(c).copied().unwrap_or(0);
        if nc == 0 {
            return Err(Error::Empty("no cells".into()));
        }
        if nc >= u32::MAX as usize || nv >= u32::MAX as usize {
            return Err(Error::Unsupported("more than 2^32 - 1 cells or vertices".into()));
        }
        let cell = |c: usize| &nodes[cell_offsets[c]..cell_offsets[c + 1]];

        // Duplicates: identical vertex sets.
        let mut keys: Vec<([u32; MAXK], u32)> = (0..nc)
            .map(|c| {
                let mut k = [u32::MAX; MAXK];
                k[..cell(c).len()].copy_from_slice(cell(c));
                k.sort_unstable();
                (k, c as u32)
            })
            .collect();
        keys.sort_unstable();
        let mut duplicate = vec![false; nc];
        for w in keys.windows(2) {
            if w[0].0 == w[1].0 {
                duplicate[w[1].1 as usize] = true;
            }
        }
        drop(keys);

        // Facets: boundary, non-manifold, components.
        let mut facets: Vec<([u32; MAXK - 1], u32)> = Vec::with_capacity(nc * (dim + 1));
        for c in 0..nc {
            if duplicate[c] {
                continue;
            }
            let cn = cell(c);
            for f in kinds[c].facets() {
                let mut k = [u32::MAX; MAXK - 1];
                for (i, &l) in f.iter().enumerate() {
                    k[i] = cn[l];
                }
                k.sort_unstable();
                facets.push((k, c as u32));
            }
        }
        facets.sort_unstable();
        let mut boundary = vec![false; nv];
        let mut dsu = Dsu((0..nc as u32).collect());
        let mut i = 0;
        while i < facets.len() {
            let mut j = i + 1;
            while j < facets.len() && facets[j].0 == facets[i].0 {
                j += 1;
            }
            match j - i {
                1 => {
                    for &v in facets[i].0.iter().filter(|&&v| v != u32::MAX) {
                        boundary[v as usize] = true;
                    }
                }
                2 => dsu.union(facets[i].1, facets[i + 1].1),
                m => {
                    let verts: Vec<usize> =
                        facets[i].0.iter().filter(|&&v| v != u32::MAX).map(|&v| v as usize).collect();
                    let cells: Vec<usize> = facets[i..j].iter().map(|f| f.1 as usize).collect();
                    let what = if dim == 2 { "edge" } else { "face" };
                    return Err(Error::NonManifold(format!(
                        "{what} ({}) is shared by {m} cells ({})",
                        format_ids(&verts, 3),
                        format_ids(&cells, 8)
                    )));
                }
            }
            i = j;
        }
        // The boundary facets and the cell of each, then the interfaces between regions (each
        // once, with the cell of the lower region: the side its cells lie on), whose vertices
        // are fixed like the boundary's.
        let mut interface = vec![false; nv];
        let (boundary_facets, boundary_cells): (Vec<[u32; MAXK - 1]>, Vec<u32>) = {
            let (mut out, mut of) = (Vec::new(), Vec::new());
            let (mut between, mut below) = (Vec::new(), Vec::new());
            let mut i = 0;
            while i < facets.len() {
                let mut j = i + 1;
                while j < facets.len() && facets[j].0 == facets[i].0 {
                    j += 1;
                }
                if j - i == 1 {
                    out.push(facets[i].0);
                    of.push(facets[i].1);
                } else if j - i == 2 {
                    let (a, b) = (facets[i].1, facets[i + 1].1);
                    if region(a as usize) != region(b as usize) {
                        between.push(facets[i].0);
                        below.push(if region(a as usize) < region(b as usize) { a } else { b });
                        for &v in facets[i].0.iter().filter(|&&v| v != u32::MAX) {
                            interface[v as usize] = true;
                        }
                    }
                }
                i = j;
            }
            out.extend(between);
            of.extend(below);
            (out, of)
        };
        drop(facets);

        // Orientation: vote per component, normalise uniformly reversed ones.
        let mut vote = vec![0i64; nc];
        let mut roots = vec![0u32; nc];
        for c in 0..nc {
            let r = dsu.find(c as u32);
            roots[c] = r;
            vote[r as usize] += orientation_vote(kinds[c], &coords, cell(c)) as i64;
        }
        let mut diag = Diagnostics {
            n_components: (0..nc).filter(|&c| roots[c] == c as u32).count(),
            reoriented_components: (0..nc).filter(|&c| roots[c] == c as u32 && vote[c] < 0).count(),
            ..Diagnostics::default()
        };
        for c in 0..nc {
            if vote[roots[c] as usize] < 0 {
                let (s, e) = (cell_offsets[c], cell_offsets[c + 1]);
                reverse_cell(kinds[c], &mut nodes[s..e]);
                diag.reoriented_cells += 1;
            }
        }
        drop(vote);
        drop(roots);

        let (vc_offsets, vc_cells) = vertex_cells(nv, &cell_offsets, &nodes);
        let (vv_offsets, vv_nbrs) =
            vertex_neighbors(nv, &kinds, &cell_offsets, &nodes, &vc_offsets, &vc_cells);
        let mut mesh = Mesh {
            dim,
            coords,
            kinds,
            cell_offsets,
            nodes,
            vc_offsets,
            vc_cells,
            vv_offsets,
            vv_nbrs,
            fixed: boundary.iter().zip(&interface).map(|(b, i)| *b || *i).collect(),
            boundary,
            region: opts.regions.clone(),
            frozen_cell: duplicate.clone(),
            vertex_kind: Vec::new(),
            held: vec![false; nv],
        };
        let opposite = |f: usize| {
            let c = boundary_cells[f] as usize;
            let facet = &boundary_facets[f];
            mesh.cell(c).iter().copied().find(|u| !facet.contains(u)).unwrap_or(u32::MAX)
        };
        let kinds_of = super::features::classify(dim, &mesh.coords, &boundary_facets, opposite);
        mesh.vertex_kind = kinds_of;
        drop(boundary_facets);
        drop(boundary_cells);
        for k in &mesh.vertex_kind {
            diag.vertex_kinds[*k as usize] += 1;
        }
        // An interface vertex that does not lie on a flat part of it (where regions meet along
        // a curve, or three of them) never moves: no surface tolerance applies to interfaces.
        for v in 0..nv {
            if interface[v] && !mesh.can_slide(v) {
                mesh.held[v] = true;
            }
        }
        drop(interface);
        for c in 0..nc {
            match cell_validity(&mesh, c) {
                Validity::Valid => {}
                Validity::Degenerate => diag.degenerate.push(c),
                Validity::Inverted => diag.inverted.push(c),
            }
        }
        diag.duplicates = (0..nc).filter(|&c| duplicate[c]).collect();
        if !diag.inverted.is_empty() && !opts.allow_inverted {
            return Err(Error::Inverted(format!(
                "{} inverted cell(s): {} (use allow_inverted / --allow-inverted to smooth the rest)",
                diag.inverted.len(),
                format_ids(&diag.inverted, 10)
            )));
        }
        for &c in diag.degenerate.iter().chain(&diag.inverted).chain(&diag.duplicates) {
            mesh.frozen_cell[c] = true;
            let (s, e) = (mesh.cell_offsets[c], mesh.cell_offsets[c + 1]);
            for i in s..e {
                let v = mesh.nodes[i] as usize;
                mesh.fixed[v] = true;
                mesh.held[v] = true;
            }
        }
        for &v in &opts.fixed {
            if v >= nv {
                return Err(Error::InvalidOption(format!(
                    "fixed vertex {v} is out of range (the mesh has {nv} vertices)"
                )));
            }
            mesh.fixed[v] = true;
            mesh.held[v] = true;
        }
        // Boundary vertices at the same point as another (the two sides of a crack, nodes split
        // on an interface) stay together: held.
        let mut on_boundary: Vec<u32> = (0..nv as u32).filter(|&v| mesh.boundary[v as usize]).collect();
        let at = |v: u32| -> [f64; 8] {
            // (−0.0 and 0.0 are the same point)
            let mut p = [0.0; 8];
            for (k, &c) in mesh.coords[v as usize * dim..(v as usize + 1) * dim].iter().enumerate() {
                p[k] = c + 0.0;
            }
            p
        };
        on_boundary.sort_unstable_by(|&a, &b| {
            let (pa, pb) = (at(a), at(b));
            pa.iter()
                .zip(&pb)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        for w in on_boundary.windows(2) {
            if at(w[0]) == at(w[1]) {
                for &v in w {
                    mesh.fixed[v as usize] = true;
                    mesh.held[v as usize] = true;
                }
            }
        }
        diag.n_boundary_vertices = mesh.boundary.iter().filter(|b| **b).count();
        Ok((mesh, diag))
    }
}
