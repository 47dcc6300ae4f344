//! Validity of a single cell, decided by exact predicates.

use super::{CellKind, Mesh};
use crate::geom::{orient2d, orient3d, Sign};

/// Validity of a cell, as decided by exact orientation predicates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Validity {
    /// Positively oriented (and, for quads, strictly convex).
    Valid,
    /// Zero area or volume, or (quads) a straight corner: collinear or coplanar vertices.
    Degenerate,
    /// Negatively oriented, or (quads) non-convex / self-intersecting.
    Inverted,
}

/// Exact validity of a triangle (a, b, c).
#[inline]
pub fn triangle_validity(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Validity {
    match orient2d(a, b, c) {
        Sign::Positive => Validity::Valid,
        Sign::Zero => Validity::Degenerate,
        Sign::Negative => Validity::Inverted,
    }
}

/// Exact validity of a quad (a, b, c, d) in cyclic order: valid when all four corner triangles
/// are positively oriented (strictly convex, counter-clockwise).
#[inline]
pub fn quad_validity(p: [[f64; 2]; 4]) -> Validity {
    let mut zero = false;
    for i in 0..4 {
        match orient2d(p[(i + 3) % 4], p[i], p[(i + 1) % 4]) {
            Sign::Negative => return Validity::Inverted,
            Sign::Zero => zero = true,
            Sign::Positive => {}
        }
    }
    if zero {
        Validity::Degenerate
    } else {
        Validity::Valid
    }
}

/// Exact validity of a tetrahedron (a, b, c, d): valid when det(b-a, c-a, d-a) > 0.
#[inline]
pub fn tetra_validity(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> Validity {
    match orient3d(a, b, c, d) {
        Sign::Positive => Validity::Valid,
        Sign::Zero => Validity::Degenerate,
        Sign::Negative => Validity::Inverted,
    }
}

/// Exact validity of cell `c` of `mesh` at the current coordinates.
pub fn cell_validity(mesh: &Mesh, c: usize) -> Validity {
    let n = mesh.cell(c);
    match mesh.kind(c) {
        CellKind::Triangle => {
            triangle_validity(mesh.point(n[0] as usize), mesh.point(n[1] as usize), mesh.point(n[2] as usize))
        }
        CellKind::Quad => quad_validity([
            mesh.point(n[0] as usize),
            mesh.point(n[1] as usize),
            mesh.point(n[2] as usize),
            mesh.point(n[3] as usize),
        ]),
        CellKind::Tetra => tetra_validity(
            mesh.point(n[0] as usize),
            mesh.point(n[1] as usize),
            mesh.point(n[2] as usize),
            mesh.point(n[3] as usize),
        ),
        CellKind::Simplex4 => simplex_cell_validity::<4>(mesh, n, None),
        CellKind::Simplex5 => simplex_cell_validity::<5>(mesh, n, None),
        CellKind::Simplex6 => simplex_cell_validity::<6>(mesh, n, None),
    }
}

/// Exact validity of a d-simplex: positive orientation (`orient_nd`).
pub fn simplex_validity<const D: usize>(p: &[[f64; D]]) -> Validity {
    match crate::geom::orient_nd(p) {
        Sign::Positive => Validity::Valid,
        Sign::Zero => Validity::Degenerate,
        Sign::Negative => Validity::Inverted,
    }
}

/// Validity of the simplex with nodes `n`, with vertex `moved.0` at `moved.1` when given.
fn simplex_cell_validity<const D: usize>(mesh: &Mesh, n: &[u32], moved: Option<(usize, &[f64])>) -> Validity {
    let mut p = [[0.0; D]; 8];
    for (k, &u) in n.iter().enumerate() {
        p[k] = match moved {
            Some((v, x)) if u as usize == v => {
                let mut q = [0.0; D];
                q.copy_from_slice(&x[..D]);
                q
            }
            _ => mesh.point(u as usize),
        };
    }
    simplex_validity(&p[..D + 1])
}

/// Exact validity of cell `c` if vertex `v` (one of its nodes) stood at `x` (length `dim`).
pub fn cell_validity_moved(mesh: &Mesh, c: usize, v: usize, x: &[f64]) -> Validity {
    let n = mesh.cell(c);
    let d = mesh.dim();
    let get = |i: usize| -> &[f64] {
        let u = n[i] as usize;
        if u == v {
            x
        } else {
            &mesh.coords[u * d..u * d + d]
        }
    };
    let p2 = |i: usize| -> [f64; 2] {
        let s = get(i);
        [s[0], s[1]]
    };
    let p3 = |i: usize| -> [f64; 3] {
        let s = get(i);
        [s[0], s[1], s[2]]
    };
    match mesh.kind(c) {
        CellKind::Triangle => triangle_validity(p2(0), p2(1), p2(2)),
        CellKind::Quad => quad_validity([p2(0), p2(1), p2(2), p2(3)]),
        CellKind::Tetra => tetra_validity(p3(0), p3(1), p3(2), p3(3)),
        CellKind::Simplex4 => simplex_cell_validity::<4>(mesh, n, Some((v, x))),
        CellKind::Simplex5 => simplex_cell_validity::<5>(mesh, n, Some((v, x))),
        CellKind::Simplex6 => simplex_cell_validity::<6>(mesh, n, Some((v, x))),
    }
}

/// Whether every non-frozen cell around `v` would stay valid with `v` at `x`.
pub fn star_valid_at(mesh: &Mesh, v: usize, x: &[f64]) -> bool {
    mesh.cells_of(v).iter().all(|&c| {
        let c = c as usize;
        mesh.is_frozen_cell(c) || cell_validity_moved(mesh, c, v, x) == Validity::Valid
    })
}
