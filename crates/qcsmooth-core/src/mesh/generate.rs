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

/// A perturbed n × n grid of quads of the unit square ([`square_quads`]; with `mixed`, of
/// quads and triangles, [`square_mixed`]), interior vertices moved by up to `amount` of the
/// spacing as [`perturb`] does.
pub fn perturbed_quad_square(n: usize, mixed: bool, amount: f64, seed: u64) -> Mesh {
    let (mut m, _) = if mixed {
        let (c, t, q) = square_mixed(n, n);
        Mesh::build(2, c, &[(CellKind::Triangle, &t), (CellKind::Quad, &q)], &BuildOptions::default())
    } else {
        let (c, q) = square_quads(n, n);
        Mesh::build(2, c, &[(CellKind::Quad, &q)], &BuildOptions::default())
    }
    .expect("generated square mesh is valid");
    perturb(&mut m, amount, seed);
    m
}

/// The unit square with its top side bulged to the parabola y = 1 + 4β x(1 − x); the top
/// side's vertices are moved along it at random and the interior perturbed (`n` × `n`
/// squares of two triangles; a curved boundary for surface tolerances).
pub fn bulged_square(n: usize, beta: f64, seed: u64) -> Mesh {
    let (mut c, t) = square_triangles(n, n);
    let mut rng = SplitMix64(seed);
    let h = 1.0 / n as f64;
    for i in 0..c.len() / 2 {
        let (mut x, y) = (c[2 * i], c[2 * i + 1]);
        if y == 1.0 && x > 0.0 && x < 1.0 {
            x += rng.uniform(-0.4, 0.4) * h;
        }
        c[2 * i] = x;
        c[2 * i + 1] = y + 4.0 * beta * x * (1.0 - x) * y;
    }
    let (mut m, _) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default())
        .expect("generated square mesh is valid");
    perturb(&mut m, 0.3, seed + 1);
    m
}

/// The unit cube with its top face bulged to z = 1 + 16β x(1 − x) y(1 − y), its vertices
/// moved along it at random, the interior perturbed (`n`³ cubes of Kuhn tetrahedra).
pub fn bulged_cube(n: usize, beta: f64, seed: u64) -> Mesh {
    let (mut c, t) = cube_tets(n);
    let mut rng = SplitMix64(seed);
    let h = 1.0 / n as f64;
    for i in 0..c.len() / 3 {
        let (mut x, mut y, z) = (c[3 * i], c[3 * i + 1], c[3 * i + 2]);
        if z == 1.0 && x > 0.0 && x < 1.0 && y > 0.0 && y < 1.0 {
            x += rng.uniform(-0.3, 0.3) * h;
            y += rng.uniform(-0.3, 0.3) * h;
        }
        c[3 * i] = x;
        c[3 * i + 1] = y;
        c[3 * i + 2] = z + 16.0 * beta * x * (1.0 - x) * y * (1.0 - y) * z;
    }
    let (mut m, _) = Mesh::build(3, c, &[(CellKind::Tetra, &t)], &BuildOptions::default())
        .expect("generated cube mesh is valid");
    perturb(&mut m, 0.25, seed + 1);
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

/// The 12 vertices and 20 faces (outward, counter-clockwise) of the icosahedron.
fn icosahedron() -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let v = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let f = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (v, f)
}

/// A star-shaped polyhedron for tests and benchmarks: a perturbed icosahedron (20 tets) or its subdivision (80 tets
/// when `fine`), link radii in [rmin, rmax], around one free vertex near the origin (vertex
/// 0). `thin`: one link vertex pulled far in, for a nearly degenerate kernel. Every tet
/// (x, a, b, c) positively oriented.
pub fn icosahedral_star(seed: u64, fine: bool, thin: bool) -> Mesh {
    let mut rng = SplitMix64(seed);
    loop {
        let (mut v, mut f) = icosahedron();
        if fine {
            // Split every face in four (edge midpoints projected to the sphere).
            let mut mids = std::collections::HashMap::new();
            let mut nf = Vec::new();
            for &[a, b, c] in &f {
                let mut mid = |i: usize, j: usize, v: &mut Vec<[f64; 3]>| -> usize {
                    let key = (i.min(j), i.max(j));
                    *mids.entry(key).or_insert_with(|| {
                        let m = [0, 1, 2].map(|k| (v[i][k] + v[j][k]) / 2.0);
                        v.push(m);
                        v.len() - 1
                    })
                };
                let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
                nf.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
            }
            f = nf;
        }
        let mut coords = vec![rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15)];
        let n = v.len();
        for (i, p) in v.iter().enumerate() {
            let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let mut r = rng.uniform(0.6, 1.4);
            if thin && i == n / 2 {
                r = 0.12;
            }
            for k in 0..3 {
                coords.push(r * (p[k] / len + rng.uniform(-0.12, 0.12)));
            }
        }
        let tets: Vec<i64> =
            f.iter().flat_map(|&[a, b, c]| [0i64, 1 + a as i64, 1 + b as i64, 1 + c as i64]).collect();
        if let Ok((m, _)) = Mesh::build(3, coords, &[(CellKind::Tetra, &tets)], &BuildOptions::default()) {
            if m.n_free() == 1 && !m.is_fixed(0) {
                return m;
            }
        }
    }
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

// Freudenthal (Kuhn) triangulations of hypercube grids, in any dimension.

use crate::geom::{orient_nd, Sign};

/// Number of points per side and in all of an `(n+1)^d` grid, checked.
fn grid_sizes(d: usize, n: usize) -> (usize, usize) {
    assert!(d >= 1 && n >= 1, "a grid needs d >= 1 and n >= 1 (got d = {d}, n = {n})");
    let m = n + 1;
    let count = u32::try_from(d).ok().and_then(|e| m.checked_pow(e)).expect("grid size overflows usize");
    (m, count)
}

/// Every permutation of `0..d` in lexicographic order, with whether it is odd.
fn permutations(d: usize) -> Vec<(Vec<usize>, bool)> {
    let mut out = Vec::new();
    let mut p: Vec<usize> = (0..d).collect();
    loop {
        let inversions = (0..d).map(|i| (i + 1..d).filter(|&j| p[j] < p[i]).count()).sum::<usize>();
        out.push((p.clone(), inversions % 2 == 1));
        // Next permutation in lexicographic order.
        let Some(i) = (1..d).rev().find(|&i| p[i - 1] < p[i]) else {
            return out;
        };
        let j = (i..d).rev().find(|&j| p[j] > p[i - 1]).expect("a larger element exists");
        p.swap(i - 1, j);
        p[i..].reverse();
    }
}

/// The unit hypercube `[0,1]^d` with `n` cells per side, each cube split into `d!` simplices
/// around its main diagonal (Freudenthal / Kuhn subdivision, conforming across cubes).
///
/// Returns (coords, cells): `(n+1)^d` points, flat (`d` coordinates each), point
/// `i_0 + i_1 (n+1) + ... + i_{d-1} (n+1)^(d-1)` at `(i_0/n, ..., i_{d-1}/n)` (the first
/// coordinate varies fastest, as in [`square_triangles`] and [`cube_tets`]); and `n^d d!`
/// simplices, flat (`d+1` point ids each). The simplex of a cube with corner `c` and permutation
/// `σ` of the axes is the lattice path `c, c + e_σ(0), c + e_σ(0) + e_σ(1), ...` to the opposite
/// corner; its determinant `det[p1-p0, ..., pd-p0]` is `sign(σ) / n^d`, so for odd `σ` ids 1 and
/// 2 are swapped: every simplex is positively oriented. Cubes are visited with the first
/// coordinate fastest and permutations in lexicographic order, so `kuhn_grid(3, n)` is exactly
/// [`cube_tets`]`(n)`.
///
/// # Panics
///
/// If `d == 0`, `n == 0`, or the sizes overflow `usize`.
pub fn kuhn_grid(d: usize, n: usize) -> (Vec<f64>, Vec<i64>) {
    let (m, n_points) = grid_sizes(d, n);
    let mut coords = Vec::with_capacity(n_points * d);
    for p in 0..n_points {
        let mut r = p;
        for _ in 0..d {
            coords.push((r % m) as f64 / n as f64);
            r /= m;
        }
    }
    let stride: Vec<usize> = (0..d).map(|k| m.pow(k as u32)).collect();
    let perms = permutations(d);
    let n_cubes = n.pow(d as u32);
    let mut cells = Vec::with_capacity(n_cubes * perms.len() * (d + 1));
    let mut simplex = vec![0i64; d + 1];
    for cube in 0..n_cubes {
        // Corner id of this cube: its multi-index (first axis fastest) in the point grid.
        let (mut r, mut corner) = (cube, 0);
        for s in &stride {
            corner += (r % n) * s;
            r /= n;
        }
        for (perm, odd) in &perms {
            let mut cur = corner;
            simplex[0] = cur as i64;
            for (s, &axis) in perm.iter().enumerate() {
                cur += stride[axis];
                simplex[s + 1] = cur as i64;
            }
            if *odd {
                simplex.swap(1, 2);
            }
            cells.extend_from_slice(&simplex);
        }
    }
    (coords, cells)
}

/// Which points of the grid of [`kuhn_grid`]`(d, n)` lie on the boundary of the cube (some
/// grid index is 0 or `n`): `(n+1)^d - (n-1)^d` of them.
///
/// # Panics
///
/// As [`kuhn_grid`].
pub fn grid_boundary(d: usize, n: usize) -> Vec<bool> {
    let (m, n_points) = grid_sizes(d, n);
    (0..n_points)
        .map(|p| {
            let mut r = p;
            (0..d).any(|_| {
                let i = r % m;
                r /= m;
                i == 0 || i == n
            })
        })
        .collect()
}

/// Moves every point not flagged in `boundary` (and used by some cell) by a uniform random
/// offset of at most `amount * h` per coordinate, `h` its shortest incident edge in the input
/// (the spacing `1/n` on a [`kuhn_grid`]); a move that would leave any of its cells not
/// positively oriented (exact [`fn@orient_nd`]) is halved, up to 8 times, then dropped. Cells that
/// are positively oriented stay so, whatever `amount`; points are visited in id order, the
/// offsets drawn from `SplitMix64(seed)`.
///
/// `coords` holds `d` coordinates per point, `cells` `d+1` point ids per simplex.
///
/// # Panics
///
/// If `d` is not in `1..=8`, the lengths of `coords`, `cells` and `boundary` do not fit `d` and
/// each other, or a cell names a point that does not exist.
pub fn perturb_points(
    coords: &mut [f64],
    d: usize,
    cells: &[i64],
    boundary: &[bool],
    amount: f64,
    seed: u64,
) {
    assert!(d >= 1 && coords.len() % d == 0, "coords must hold d = {d} values per point");
    assert_eq!(boundary.len(), coords.len() / d, "one boundary flag per point");
    assert_eq!(cells.len() % (d + 1), 0, "cells must hold d + 1 = {} ids each", d + 1);
    match d {
        1 => perturb_points_in::<1>(coords, cells, boundary, amount, seed),
        2 => perturb_points_in::<2>(coords, cells, boundary, amount, seed),
        3 => perturb_points_in::<3>(coords, cells, boundary, amount, seed),
        4 => perturb_points_in::<4>(coords, cells, boundary, amount, seed),
        5 => perturb_points_in::<5>(coords, cells, boundary, amount, seed),
        6 => perturb_points_in::<6>(coords, cells, boundary, amount, seed),
        7 => perturb_points_in::<7>(coords, cells, boundary, amount, seed),
        8 => perturb_points_in::<8>(coords, cells, boundary, amount, seed),
        _ => panic!("perturb_points supports d in 1..=8, got {d}"),
    }
}

/// [`perturb_points`] in dimension `D`.
fn perturb_points_in<const D: usize>(
    coords: &mut [f64],
    cells: &[i64],
    boundary: &[bool],
    amount: f64,
    seed: u64,
) {
    let n_points = boundary.len();
    let ids: Vec<usize> = cells
        .iter()
        .map(|&v| match usize::try_from(v) {
            Ok(v) if v < n_points => v,
            _ => panic!("cell names point {v}, but there are {n_points} points"),
        })
        .collect();
    // Cells around each point (CSR).
    let mut start = vec![0usize; n_points + 1];
    for &v in &ids {
        start[v + 1] += 1;
    }
    for v in 0..n_points {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut star = vec![0usize; ids.len()];
    for (k, &v) in ids.iter().enumerate() {
        star[fill[v]] = k / (D + 1);
        fill[v] += 1;
    }
    let point = |coords: &[f64], v: usize| -> [f64; D] { std::array::from_fn(|k| coords[v * D + k]) };
    // Spacing: shortest incident edge, in the input.
    let spacing: Vec<f64> = (0..n_points)
        .map(|v| {
            let p = point(coords, v);
            star[start[v]..start[v + 1]]
                .iter()
                .flat_map(|&c| &ids[c * (D + 1)..(c + 1) * (D + 1)])
                .filter(|&&w| w != v)
                .map(|&w| {
                    let q = point(coords, w);
                    (0..D).map(|k| (q[k] - p[k]) * (q[k] - p[k])).sum::<f64>().sqrt()
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut rng = SplitMix64(seed);
    for v in 0..n_points {
        let cells_of_v = &star[start[v]..start[v + 1]];
        if boundary[v] || cells_of_v.is_empty() {
            continue;
        }
        let base = point(coords, v);
        let mut off: [f64; D] = std::array::from_fn(|_| rng.uniform(-amount, amount) * spacing[v]);
        for _ in 0..=8 {
            let x: [f64; D] = std::array::from_fn(|k| base[k] + off[k]);
            let positive = cells_of_v.iter().all(|&c| {
                let simplex = &ids[c * (D + 1)..(c + 1) * (D + 1)];
                let pts: [[f64; D]; 9] = std::array::from_fn(|i| {
                    if i > D {
                        [0.0; D]
                    } else if simplex[i] == v {
                        x
                    } else {
                        point(coords, simplex[i])
                    }
                });
                orient_nd(&pts[..D + 1]) == Sign::Positive
            });
            if positive {
                coords[v * D..(v + 1) * D].copy_from_slice(&x);
                break;
            }
            off.iter_mut().for_each(|o| *o *= 0.5);
        }
    }
}

#[cfg(test)]
mod kuhn_tests {
    use super::*;
    use std::collections::HashMap;

    fn point<const D: usize>(coords: &[f64], v: i64) -> [f64; D] {
        std::array::from_fn(|k| coords[v as usize * D + k])
    }

    fn simplex<const D: usize>(coords: &[f64], cell: &[i64]) -> Vec<[f64; D]> {
        cell.iter().map(|&v| point::<D>(coords, v)).collect()
    }

    /// det[p1-p0, ..., pd-p0] in floating point (Gaussian elimination, partial pivoting).
    fn det<const D: usize>(pts: &[[f64; D]]) -> f64 {
        let mut a: Vec<[f64; D]> =
            pts[1..].iter().map(|p| std::array::from_fn(|k| p[k] - pts[0][k])).collect();
        let mut det = 1.0;
        for k in 0..D {
            let p = (k..D).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs())).unwrap();
            if p != k {
                a.swap(p, k);
                det = -det;
            }
            det *= a[k][k];
            if a[k][k] == 0.0 {
                return 0.0;
            }
            for i in k + 1..D {
                let l = a[i][k] / a[k][k];
                for j in k..D {
                    a[i][j] -= l * a[k][j];
                }
            }
        }
        det
    }

    fn all_positive<const D: usize>(coords: &[f64], cells: &[i64]) -> bool {
        cells.chunks_exact(D + 1).all(|c| orient_nd(&simplex::<D>(coords, c)) == Sign::Positive)
    }

    fn check_grid<const D: usize>(n: usize) {
        let (coords, cells) = kuhn_grid(D, n);
        let m = n + 1;
        let factorial: usize = (1..=D).product();
        assert_eq!(coords.len(), m.pow(D as u32) * D);
        assert_eq!(cells.len(), n.pow(D as u32) * factorial * (D + 1));
        assert!(all_positive::<D>(&coords, &cells));
        let volume: f64 =
            cells.chunks_exact(D + 1).map(|c| det::<D>(&simplex::<D>(&coords, c)).abs()).sum::<f64>()
                / factorial as f64;
        assert!((volume - 1.0).abs() < 1e-12, "d = {D}: volume {volume}");
        // Facets: shared by two simplices inside, by one on the boundary of the cube.
        let mut facets: HashMap<Vec<i64>, usize> = HashMap::new();
        for c in cells.chunks_exact(D + 1) {
            for skip in 0..=D {
                let mut f: Vec<i64> = (0..=D).filter(|&i| i != skip).map(|i| c[i]).collect();
                f.sort_unstable();
                *facets.entry(f).or_default() += 1;
            }
        }
        let index = |v: i64, k: usize| (v as usize / m.pow(k as u32)) % m;
        let mut n_boundary = 0;
        for (f, count) in &facets {
            let on_boundary =
                (0..D).any(|k| f.iter().all(|&v| index(v, k) == 0) || f.iter().all(|&v| index(v, k) == n));
            assert_eq!(*count, if on_boundary { 1 } else { 2 }, "d = {D}, facet {f:?}");
            n_boundary += on_boundary as usize;
        }
        // Each of the 2d faces of the cube holds n^(d-1) (d-1)! facets.
        assert_eq!(n_boundary, 2 * D * n.pow(D as u32 - 1) * factorial / D);
        let boundary = grid_boundary(D, n);
        assert_eq!(boundary.len(), m.pow(D as u32));
        assert_eq!(boundary.iter().filter(|&&b| b).count(), m.pow(D as u32) - (n - 1).pow(D as u32));
        for (v, &b) in boundary.iter().enumerate() {
            let p = point::<D>(&coords, v as i64);
            assert_eq!(b, p.iter().any(|&x| x == 0.0 || x == 1.0));
        }
    }

    #[test]
    fn kuhn_grid_counts_orientation_volume_and_facets() {
        check_grid::<1>(4);
        check_grid::<2>(5);
        check_grid::<2>(1);
        check_grid::<3>(3);
        check_grid::<4>(3);
        check_grid::<5>(2);
    }

    #[test]
    fn kuhn_grid_in_3d_is_cube_tets_and_in_2d_a_valid_mesh() {
        for n in 1..4 {
            assert_eq!(kuhn_grid(3, n), cube_tets(n));
        }
        let (c, t) = kuhn_grid(2, 4);
        let (m, d) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap();
        m.check_invariants().unwrap();
        assert_eq!(d.reoriented_cells, 0);
        assert!(d.inverted.is_empty() && d.degenerate.is_empty());
        assert_eq!(d.n_boundary_vertices, 16);
    }

    #[test]
    fn permutations_are_all_there_with_their_parity() {
        let p = permutations(4);
        assert_eq!(p.len(), 24);
        assert_eq!(p.iter().filter(|(_, odd)| *odd).count(), 12);
        let mut seen: Vec<&Vec<usize>> = p.iter().map(|(q, _)| q).collect();
        seen.dedup();
        assert_eq!(seen.len(), 24);
        assert_eq!(permutations(1), vec![(vec![0], false)]);
        assert_eq!(permutations(3)[1], (vec![0, 2, 1], true));
    }

    fn check_perturbed<const D: usize>(n: usize, amount: f64, seed: u64) {
        let (original, cells) = kuhn_grid(D, n);
        let boundary = grid_boundary(D, n);
        let mut coords = original.clone();
        perturb_points(&mut coords, D, &cells, &boundary, amount, seed);
        assert!(all_positive::<D>(&coords, &cells), "d = {D}, amount {amount}");
        let mut moved = 0;
        for (v, &b) in boundary.iter().enumerate() {
            let (p, q) = (point::<D>(&original, v as i64), point::<D>(&coords, v as i64));
            if b {
                assert_eq!(p, q);
                continue;
            }
            moved += (p != q) as usize;
            for k in 0..D {
                assert!((q[k] - p[k]).abs() <= amount / n as f64 * (1.0 + 1e-12), "{p:?} -> {q:?}");
            }
        }
        let interior = boundary.iter().filter(|&&b| !b).count();
        assert!(moved * 2 > interior, "d = {D}: {moved} of {interior} moved");
        let volume: f64 =
            cells.chunks_exact(D + 1).map(|c| det::<D>(&simplex::<D>(&coords, c)).abs()).sum::<f64>()
                / (1..=D).product::<usize>() as f64;
        assert!((volume - 1.0).abs() < 1e-12, "d = {D}: volume {volume}");
    }

    #[test]
    fn perturbed_kuhn_grids_stay_positive() {
        for (amount, seed) in [(0.1, 1), (0.4, 2), (0.9, 3)] {
            check_perturbed::<2>(8, amount, seed);
            check_perturbed::<3>(5, amount, seed);
            check_perturbed::<4>(4, amount, seed);
            check_perturbed::<5>(3, amount, seed);
        }
        check_perturbed::<1>(6, 0.9, 4);
        check_perturbed::<6>(2, 0.4, 5);
    }

    #[test]
    fn perturb_points_is_deterministic_and_keeps_large_moves_valid() {
        let (c, t) = kuhn_grid(3, 4);
        let b = grid_boundary(3, 4);
        let (mut x, mut y, mut z) = (c.clone(), c.clone(), c.clone());
        perturb_points(&mut x, 3, &t, &b, 0.3, 9);
        perturb_points(&mut y, 3, &t, &b, 0.3, 9);
        perturb_points(&mut z, 3, &t, &b, 0.3, 10);
        assert_eq!(x, y);
        assert_ne!(x, z);
        // Offsets far beyond the spacing: most are halved until valid, none inverts a cell.
        let mut w = c.clone();
        perturb_points(&mut w, 3, &t, &b, 5.0, 11);
        assert!(all_positive::<3>(&w, &t));
        // Twice over, from an already perturbed grid.
        perturb_points(&mut x, 3, &t, &b, 0.5, 12);
        assert!(all_positive::<3>(&x, &t));
    }
}
