//! `Mesh::check_invariants`: a self-check of the whole mesh, called by the tests after every
//! operation.

use super::validity::{cell_validity, Validity};
use super::Mesh;

impl Mesh {
    /// Checks every invariant listed on [`Mesh`]; returns the first violation found.
    pub fn check_invariants(&self) -> Result<(), String> {
        let nv = self.n_vertices();
        let nc = self.n_cells();
        if self.coords.len() != nv * self.dim {
            return Err("coords length is not n_vertices * dim".into());
        }
        if let Some(i) = self.coords.iter().position(|x| !x.is_finite()) {
            return Err(format!("coordinate {i} is not finite"));
        }
        if self.cell_offsets.len() != nc + 1 || *self.cell_offsets.last().unwrap() != self.nodes.len() {
            return Err("cell offsets do not match the node array".into());
        }
        for c in 0..nc {
            let k = self.kinds[c];
            let cn = self.cell(c);
            if k.dim() != self.dim {
                return Err(format!("cell {c} is a {} in a {}-dimensional mesh", k.name(), self.dim));
            }
            if cn.len() != k.n_nodes() {
                return Err(format!("cell {c} has {} nodes", cn.len()));
            }
            for (i, &v) in cn.iter().enumerate() {
                if v as usize >= nv {
                    return Err(format!("cell {c} refers to vertex {v} out of range"));
                }
                if cn[..i].contains(&v) {
                    return Err(format!("cell {c} repeats vertex {v}"));
                }
                if !self.cells_of(v as usize).contains(&(c as u32)) {
                    return Err(format!("vertex {v} does not list its cell {c}"));
                }
            }
            if !self.frozen_cell[c] {
                let val = cell_validity(self, c);
                if val != Validity::Valid {
                    return Err(format!("cell {c} is {val:?}"));
                }
            }
        }
        if self.vc_offsets.len() != nv + 1 || self.vv_offsets.len() != nv + 1 {
            return Err("adjacency offsets have the wrong length".into());
        }
        let mut total = 0;
        for v in 0..nv {
            let cs = self.cells_of(v);
            if cs.windows(2).any(|w| w[0] >= w[1]) {
                return Err(format!("cells of vertex {v} are not strictly increasing"));
            }
            for &c in cs {
                if !self.cell(c as usize).contains(&(v as u32)) {
                    return Err(format!("vertex {v} lists cell {c} that does not contain it"));
                }
            }
            total += cs.len();
            let nb = self.neighbors(v);
            if nb.windows(2).any(|w| w[0] >= w[1]) {
                return Err(format!("neighbours of vertex {v} are not strictly increasing"));
            }
            for &u in nb {
                if u as usize == v || self.neighbors(u as usize).binary_search(&(v as u32)).is_err() {
                    return Err(format!("neighbour lists of {v} and {u} are not symmetric"));
                }
            }
            if self.boundary[v] && !self.fixed[v] {
                return Err(format!("boundary vertex {v} is not fixed"));
            }
        }
        if total != self.nodes.len() {
            return Err("vertex-to-cell lists do not cover every node once".into());
        }
        for c in 0..nc {
            if self.frozen_cell[c] {
                for &v in self.cell(c) {
                    if !self.fixed[v as usize] {
                        return Err(format!("vertex {v} of frozen cell {c} is free"));
                    }
                }
            }
        }
        Ok(())
    }
}
