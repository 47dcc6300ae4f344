//! Deterministic synthetic meshes for tests, benchmarks and the demo: structured grids whose
//! interior vertices are randomly perturbed, each move kept only if exact predicates say no
//! cell inverts (so every generated mesh is valid).

use super::validity::star_valid_at;
use super::{BuildOptions, CellKind, Mesh};
pub use crate::geom::SplitMix64;

/// Moves every free vertex by a uniform random offset of at most `amount` times its mean edge
/// length per coordinate, halving the offset (up to 8 times) until its star stays valid.
pub fn perturb(mesh: &mut Mesh, amount: f64, seed: u64) {
    let mut rng = SplitMix64(seed);
    let d = mesh.dim();
    let mut x = [0.0; 3];
    for v in 0..mesh.n_vertices() {
        if mesh.is_fixed(v) {
            continue;
        }
        let h = mesh.mean_edge_length(v);
        let mut off = [0.0; 3];
        for o in off.iter_mut().take(d) {
            *o = rng.uniform(-amount, amount) * h;
        }
        for _ in 0..8 {
            for k in 0..d {
                x[k] = mesh.coords[v * d + k] + off[k];
            }
            if star_valid_at(mesh, v, &x[..d]) {
                mesh.coords[v * d..v * d + d].copy_from_slice(&x[..d]);
                break;
            }
            off.iter_mut().for_each(|o| *o *= 0.5);
        }
    }
}

/// Moves every `every`-th free vertex (counting from the first) to where [`perturb`]`(mesh,
/// amount, seed)` would put it, where its star stays valid there (the others stay): on a good
/// mesh, a few bad stars among good ones.
pub fn perturb_some(mesh: &mut Mesh, amount: f64, seed: u64, every: usize) {
    let mut moved = mesh.clone();
    perturb(&mut moved, amount, seed);
    let d = mesh.dim();
    let chosen: Vec<usize> =
        (0..mesh.n_vertices()).filter(|&v| !mesh.is_fixed(v)).step_by(every.max(1)).collect();
    for v in chosen {
        let p = &moved.coords[v * d..v * d + d];
        if star_valid_at(mesh, v, p) {
            mesh.coords[v * d..v * d + d].copy_from_slice(p);
        }
    }
}

/// Unit square split into `nx * ny` squares, each cut into two triangles along alternating
/// diagonals: `(nx+1)(ny+1)` vertices. Returns (coords, connectivity).
pub fn square_triangles(nx: usize, ny: usize) -> (Vec<f64>, Vec<i64>) {
    let mut c = Vec::with_capacity(2 * (nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            c.push(i as f64 / nx as f64);
            c.push(j as f64 / ny as f64);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as i64;
    let mut t = Vec::with_capacity(6 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, cc, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                t.extend_from_slice(&[a, b, cc, a, cc, d]);
            } else {
                t.extend_from_slice(&[a, b, d, b, cc, d]);
            }
        }
    }
    (c, t)
}

/// Unit square split into `nx * ny` quads. Returns (coords, connectivity).
pub fn square_quads(nx: usize, ny: usize) -> (Vec<f64>, Vec<i64>) {
    let (c, _) = square_triangles(nx, ny);
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as i64;
    let mut q = Vec::with_capacity(4 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            q.extend_from_slice(&[id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (c, q)
}

/// Unit square split into `nx * ny` cells: quads, except that every third one is cut into two
/// triangles (a mixed triangle + quad mesh). Returns (coords, triangles, quads).
pub fn square_mixed(nx: usize, ny: usize) -> (Vec<f64>, Vec<i64>, Vec<i64>) {
    let (c, q) = square_quads(nx, ny);
    let (mut tris, mut quads) = (Vec::new(), Vec::new());
    for (i, cell) in q.chunks_exact(4).enumerate() {
        if i % 3 == 0 {
            tris.extend_from_slice(&[cell[0], cell[1], cell[2], cell[0], cell[2], cell[3]]);
        } else {
            quads.extend_from_slice(cell);
        }
    }
    (c, tris, quads)
}

/// Unit cube split into `n^3` cubes, each cut into six tetrahedra around its main diagonal
/// (Kuhn subdivision, conforming): `(n+1)^3` vertices. Returns (coords, connectivity), every
/// tet positively oriented.
pub fn cube_tets(n: usize) -> (Vec<f64>, Vec<i64>) {
    let m = n + 1;
    let mut c = Vec::with_capacity(3 * m * m * m);
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                c.extend_from_slice(&[i as f64 / n as f64, j as f64 / n as f64, k as f64 / n as f64]);
            }
        }
    }
    let id = |i: usize, j: usize, k: usize| ((k * m + j) * m + i) as i64;
    // The six monotone lattice paths from corner (0,0,0) to (1,1,1).
    const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let mut t = Vec::with_capacity(24 * n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for p in PERMS {
                    let mut cur = [0usize; 3];
                    let mut tet = [id(i, j, k); 4];
                    for (s, &axis) in p.iter().enumerate() {
                        cur[axis] = 1;
                        tet[s + 1] = id(i + cur[0], j + cur[1], k + cur[2]);
                    }
                    // Orientation of this path's tet is the sign of the permutation.
                    let even = matches!(p, [0, 1, 2] | [1, 2, 0] | [2, 0, 1]);
                    if !even {
                        tet.swap(1, 2);
                    }
                    t.extend_from_slice(&tet);
                }
            }
        }
    }
    (c, t)
}

/// A perturbed triangle mesh of the unit square with about `n_vertices` vertices.
pub fn perturbed_square(n_vertices: usize, amount: f64, seed: u64) -> Mesh {
    let nx = ((n_vertices as f64).sqrt().round() as usize).max(2) - 1;
    let (c, t) = square_triangles(nx, nx);
    let (mut m, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default())
        .expect("generated square mesh is valid");
    perturb(&mut m, amount, seed);
    m
}

/// A perturbed tetrahedral mesh of the unit cube with about `n_vertices` vertices.
pub fn perturbed_cube(n_vertices: usize, amount: f64, seed: u64) -> Mesh {
    let n = ((n_vertices as f64).cbrt().round() as usize).max(2) - 1;
    let (c, t) = cube_tets(n);
    let (mut m, _) = Mesh::build(3, c, &[(CellKind::Tetra, &t)], &BuildOptions::default())
        .expect("generated cube mesh is valid");
    perturb(&mut m, amount, seed);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_meshes_are_valid_and_conforming() {
        let m = perturbed_square(400, 0.4, 1);
        m.check_invariants().unwrap();
        assert_eq!(m.n_vertices(), 400);
        let (c, q) = square_quads(5, 4);
        let (m, d) = Mesh::build(2, c, &[(CellKind::Quad, &q)], &BuildOptions::default()).unwrap();
        m.check_invariants().unwrap();
        assert_eq!(d.n_boundary_vertices, 18);
        let m = perturbed_cube(1000, 0.3, 2);
        m.check_invariants().unwrap();
        assert_eq!(m.n_free(), 8 * 8 * 8);
    }

    #[test]
    fn cube_tets_orientation_is_positive_before_normalisation() {
        let (c, t) = cube_tets(3);
        let (_, d) = Mesh::build(3, c, &[(CellKind::Tetra, &t)], &BuildOptions::default()).unwrap();
        assert_eq!(d.reoriented_cells, 0);
        assert!(d.inverted.is_empty() && d.degenerate.is_empty());
    }
}
