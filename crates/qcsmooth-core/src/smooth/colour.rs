//! The vertex colouring of the parallel sweeps: no two vertices of one colour share a cell,
//! so the placements of one colour read disjoint stars and can run at once (the scheme of
//! Freitag, Jones and Plassmann).
//!
//! Greedy in a fixed order: each vertex takes the smallest colour that no vertex sharing a cell
//! with it and coming earlier in the order has. The order is increasing
//! ([`colour_key`]`(gid)`, gid), where gid is the vertex's global id (its index in a
//! single-process run): a pseudo-random order of the ids. It makes the colouring a function of
//! the global mesh alone, whatever its partition, so a distributed run can compute it in
//! rounds (Jones–Plassmann: a vertex is coloured once every earlier neighbour is, and then
//! takes the colour the greedy would) and get the same colours; random priorities also keep
//! the number of such rounds logarithmic, where id order on a structured mesh would make it
//! grow like the mesh's diameter. It uses about 7 colours on triangle grids and real planar
//! meshes, 10 to 12 on tetrahedral cubes (Delaunay and Kuhn).
//!
//! Computed by rounds in vertex order that give the greedy's colours (`greedy_rounds`), each
//! vertex's check a pass over its neighbours with a bit set of the colours taken (more than 64
//! colours fall back to a scan).

use crate::mesh::{CellKind, Mesh};

/// The colouring priority of global vertex id `gid` (SplitMix64's finaliser of the id): the
/// order of the greedy is increasing (key, gid).
#[inline]
pub fn colour_key(gid: u64) -> u64 {
    let mut z = gid.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A colouring of a mesh's vertices.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Colouring {
    /// Colour of each vertex.
    pub colour: Vec<u32>,
    /// Number of colours (one more than the largest).
    pub n_colours: usize,
}

impl Colouring {
    /// Whether no two vertices of one colour share a cell of `mesh`.
    pub fn is_proper(&self, mesh: &Mesh) -> bool {
        (0..mesh.n_cells()).all(|c| {
            let n = mesh.cell(c);
            n.iter()
                .enumerate()
                .all(|(i, &a)| n[i + 1..].iter().all(|&b| self.colour[a as usize] != self.colour[b as usize]))
        })
    }
}

/// The greedy colouring of `mesh` in the order of [`colour_key`] (see the module docs);
/// `gids` are the vertices' global ids (`None`: their indices).
pub fn colour_vertices(mesh: &Mesh, gids: Option<&[u64]>) -> Colouring {
    if mesh.kinds_present().contains(&CellKind::Quad) {
        // (opposite corners of a quad share a cell without an edge)
        greedy_rounds(mesh.n_vertices(), gids, |v: usize, f: &mut dyn FnMut(u32) -> bool| {
            for &c in mesh.cells_of(v) {
                for &u in mesh.cell(c as usize) {
                    if !f(u) {
                        return;
                    }
                }
            }
        })
    } else {
        // (two vertices of a simplex share an edge)
        greedy_rounds(mesh.n_vertices(), gids, |v: usize, f: &mut dyn FnMut(u32) -> bool| {
            for &u in mesh.neighbors(v) {
                if !f(u) {
                    return;
                }
            }
        })
    }
}

/// [`colour_vertices`] of the mesh whose cells are the rows of `blocks` (`(nodes per cell,
/// flat connectivity)`) over `n` vertices, without building the mesh (the same colours:
/// they depend only on which vertices share a cell). Node ids must be in `0..n`.
pub fn colour_blocks(n: usize, blocks: &[(usize, &[i64])], gids: Option<&[u64]>) -> Colouring {
    // Vertex -> cells, as CSR over the concatenated rows.
    let rows: Vec<&[i64]> = blocks.iter().flat_map(|&(k, c)| c.chunks_exact(k.max(1))).collect();
    let mut off = vec![0usize; n + 1];
    for r in &rows {
        for &u in *r {
            off[u as usize + 1] += 1;
        }
    }
    for v in 0..n {
        off[v + 1] += off[v];
    }
    let mut fill = off.clone();
    let mut of = vec![0u32; off[n]];
    for (c, r) in rows.iter().enumerate() {
        for &u in *r {
            of[fill[u as usize]] = c as u32;
            fill[u as usize] += 1;
        }
    }
    greedy_rounds(n, gids, |v: usize, f: &mut dyn FnMut(u32) -> bool| {
        for &c in &of[off[v]..off[v + 1]] {
            for &u in rows[c as usize] {
                if !f(u as u32) {
                    return;
                }
            }
        }
    })
}

/// The greedy colouring of `n` vertices in the order of [`colour_key`], by rounds in vertex
/// order (Jones–Plassmann on one thread): each round passes over the uncoloured vertices in
/// increasing index and colours every vertex whose earlier neighbours (in the greedy's
/// order) all have their colour, with the smallest colour none of them has. That is the
/// greedy's colour: its later neighbours have none yet, as each waits for it. The rounds
/// (about 15 on triangle grids, 20 on tetrahedral cubes) read the mesh in index order where
/// the greedy's order jumps about it: on 10^6 triangle vertices 0.15 s against 0.57 s.
/// `conflicts(v, f)` calls `f` on every vertex sharing a cell with v (v itself and repeats
/// allowed) until `f` returns `false`.
fn greedy_rounds<C: Fn(usize, &mut dyn FnMut(u32) -> bool)>(
    n: usize,
    gids: Option<&[u64]>,
    conflicts: C,
) -> Colouring {
    let gid = |v: usize| gids.map_or(v as u64, |g| g[v]);
    let keys: Vec<u64> = (0..n).map(|v| colour_key(gid(v))).collect();
    // (the index last: repeated global ids still make a strict order)
    let key = |v: usize| (keys[v], gid(v), v);
    const NONE: u32 = u32::MAX;
    let mut colour = vec![NONE; n];
    let mut n_colours = 0usize;
    let mut taken: Vec<u32> = Vec::new();
    let mut left: Vec<u32> = (0..n as u32).collect();
    let mut next: Vec<u32> = Vec::new();
    while !left.is_empty() {
        next.clear();
        for &v in &left {
            let v = v as usize;
            let kv = key(v);
            let mut small: u64 = 0;
            let mut ready = true;
            taken.clear();
            conflicts(v, &mut |u| {
                let u = u as usize;
                if u == v || key(u) > kv {
                    return true;
                }
                let k = colour[u];
                if k == NONE {
                    ready = false;
                } else if k < 64 {
                    small |= 1 << k;
                } else {
                    taken.push(k);
                }
                ready
            });
            if !ready {
                next.push(v as u32);
                continue;
            }
            let mut k = (!small).trailing_zeros();
            if k == 64 {
                taken.sort_unstable();
                taken.dedup();
                for &t in &taken {
                    if t == k {
                        k += 1;
                    } else if t > k {
                        break;
                    }
                }
            }
            colour[v] = k;
            n_colours = n_colours.max(k as usize + 1);
        }
        std::mem::swap(&mut left, &mut next);
    }
    Colouring { colour, n_colours }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate;
    use crate::mesh::BuildOptions;

    /// The greedy itself: the vertices in the order of their keys, each given the smallest
    /// colour that no vertex sharing a cell with it and coloured before it has.
    fn plain_greedy(mesh: &Mesh, gids: Option<&[u64]>) -> Colouring {
        let n = mesh.n_vertices();
        let gid = |v: usize| gids.map_or(v as u64, |g| g[v]);
        let mut order: Vec<(u64, u64, usize)> = (0..n).map(|v| (colour_key(gid(v)), gid(v), v)).collect();
        order.sort_unstable();
        let mut colour = vec![u32::MAX; n];
        for &(_, _, v) in &order {
            let mut used: Vec<u32> = mesh
                .cells_of(v)
                .iter()
                .flat_map(|&c| mesh.cell(c as usize).iter().map(|&u| colour[u as usize]))
                .filter(|&k| k != u32::MAX)
                .collect();
            used.sort_unstable();
            colour[v] = (0..).find(|k| used.binary_search(k).is_err()).unwrap();
        }
        let n_colours = colour.iter().map(|&k| k as usize + 1).max().unwrap_or(0);
        Colouring { colour, n_colours }
    }

    /// The rounds give the greedy's colours on triangles, quads (opposite corners), mixed
    /// meshes, tetrahedra and 4-simplices, with vertex ids and with renumbered global ids.
    #[test]
    fn the_rounds_give_the_greedy_colours_on_every_kind_of_mesh() {
        let (c4, s4) = generate::kuhn_grid(4, 4);
        let kuhn4 = Mesh::build(4, c4, &[(CellKind::Simplex4, &s4)], &BuildOptions::default()).unwrap().0;
        let meshes = [
            generate::perturbed_square(900, 0.2, 3),
            generate::perturbed_quad_square(20, false, 0.2, 3),
            generate::perturbed_quad_square(20, true, 0.2, 3),
            generate::perturbed_cube(729, 0.2, 3),
            kuhn4,
        ];
        for mesh in &meshes {
            let n = mesh.n_vertices() as u64;
            let gids: Vec<u64> = (0..n).map(|v| (v * 7919 + 11) % (8 * n)).collect();
            for g in [None, Some(&gids[..])] {
                let col = colour_vertices(mesh, g);
                assert!(col.is_proper(mesh));
                assert_eq!(col, plain_greedy(mesh, g));
            }
        }
    }

    #[test]
    fn greedy_colouring_is_proper_and_follows_the_key_order() {
        let mesh = generate::perturbed_square(120, 0.2, 7);
        let col = colour_vertices(&mesh, None);
        assert!(col.is_proper(&mesh));
        assert!(col.n_colours >= 3 && col.n_colours <= 12, "{} colours", col.n_colours);
        // Each vertex has the smallest colour its earlier neighbours leave free.
        for v in 0..mesh.n_vertices() {
            let kv = (colour_key(v as u64), v as u64);
            let mut used: Vec<u32> = mesh
                .neighbors(v)
                .iter()
                .filter(|&&u| (colour_key(u as u64), u as u64) < kv)
                .map(|&u| col.colour[u as usize])
                .collect();
            used.sort_unstable();
            used.dedup();
            let want = (0..).find(|k| !used.contains(k)).unwrap();
            assert_eq!(col.colour[v], want, "vertex {v}");
        }
        // Renumbered global ids give the colouring of the renumbered mesh.
        let gids: Vec<u64> = (0..mesh.n_vertices() as u64).map(|v| v * 7 + 3).collect();
        let col2 = colour_vertices(&mesh, Some(&gids));
        assert!(col2.is_proper(&mesh));
        // From the bare connectivity: the same colours.
        let conn: Vec<i64> =
            (0..mesh.n_cells()).flat_map(|c| mesh.cell(c).iter().map(|&u| u as i64)).collect();
        assert_eq!(colour_blocks(mesh.n_vertices(), &[(3, &conn)], None), col);
        assert_eq!(colour_blocks(mesh.n_vertices(), &[(3, &conn)], Some(&gids)), col2);
    }
}
