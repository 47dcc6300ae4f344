//! Vertex-to-cell and vertex-to-vertex adjacency in CSR form, built in linear time
//! (counting sort on vertex ids; duplicates removed with a marker array).

use super::CellKind;

/// Builds (offsets, cells): the cells incident to each vertex, in increasing cell order.
pub(crate) fn vertex_cells(
    n_vertices: usize,
    cell_offsets: &[usize],
    nodes: &[u32],
) -> (Vec<usize>, Vec<u32>) {
    let mut count = vec![0usize; n_vertices + 1];
    for &v in nodes {
        count[v as usize + 1] += 1;
    }
    for i in 0..n_vertices {
        count[i + 1] += count[i];
    }
    let offsets = count.clone();
    let mut fill = count;
    let mut cells = vec![0u32; nodes.len()];
    for c in 0..cell_offsets.len() - 1 {
        for &v in &nodes[cell_offsets[c]..cell_offsets[c + 1]] {
            cells[fill[v as usize]] = c as u32;
            fill[v as usize] += 1;
        }
    }
    (offsets, cells)
}

/// Builds (offsets, neighbours): for each vertex the vertices joined to it by a cell edge,
/// sorted increasingly.
pub(crate) fn vertex_neighbors(
    n_vertices: usize,
    kinds: &[CellKind],
    cell_offsets: &[usize],
    nodes: &[u32],
    vc_offsets: &[usize],
    vc_cells: &[u32],
) -> (Vec<usize>, Vec<u32>) {
    let mut offsets = Vec::with_capacity(n_vertices + 1);
    offsets.push(0usize);
    let mut nbrs: Vec<u32> = Vec::with_capacity(nodes.len() * 2);
    let mut mark = vec![u32::MAX; n_vertices];
    for v in 0..n_vertices {
        let start = nbrs.len();
        for &c in &vc_cells[vc_offsets[v]..vc_offsets[v + 1]] {
            let c = c as usize;
            let cn = &nodes[cell_offsets[c]..cell_offsets[c + 1]];
            for e in kinds[c].edges() {
                let (a, b) = (cn[e[0]] as usize, cn[e[1]] as usize);
                let other = if a == v {
                    b
                } else if b == v {
                    a
                } else {
                    continue;
                };
                if mark[other] != v as u32 {
                    mark[other] = v as u32;
                    nbrs.push(other as u32);
                }
            }
        }
        nbrs[start..].sort_unstable();
        offsets.push(nbrs.len());
    }
    (offsets, nbrs)
}
