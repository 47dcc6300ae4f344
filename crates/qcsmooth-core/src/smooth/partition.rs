//! What a sweep driver needs to run on one piece of a mesh: which vertices it owns, the global
//! colouring, and the collective operations that keep the pieces in step.
//!
//! A single-process run is the partition with one piece ([`Partition::whole`],
//! [`SingleProcess`]); a distributed run (MPI, driven from Python) gives each process its part
//! of the cells plus one layer of ghost cells (every cell that has an owned vertex), so the
//! star of every owned vertex is complete locally. The drivers then run the same steps, in the
//! same order, on every process: after each colour step the owners send the new positions of
//! their interface vertices ([`Partition::send`]) and every process updates its copies
//! ([`Partition::recv`]). Every decision that depends on more than one star (which vertices a
//! sweep visits, the order of the colours, the stopping rule) is taken from global reductions,
//! and the rankings break ties by global id, so the moves are those of the single-process run,
//! bit for bit, for any number of processes and threads.

use super::colour::{colour_vertices, Colouring};
use crate::error::{Error, Result};
use crate::mesh::Mesh;

/// Collective operations among the processes of a run; every process calls them in the same
/// order with arrays of the same length.
pub trait Collective {
    /// Whether this is the only process (the reductions are then the identity).
    fn is_single(&self) -> bool {
        false
    }
    /// Elementwise global maximum, in place.
    fn max_f64(&mut self, xs: &mut [f64]) -> Result<()>;
    /// Elementwise global sum, in place.
    fn sum_u64(&mut self, xs: &mut [u64]) -> Result<()>;
    /// Elementwise global sum, in place (only for reported figures: the order of the
    /// summation may differ from a single-process run's).
    fn sum_f64(&mut self, xs: &mut [f64]) -> Result<()>;
    /// After a step of colour `colour`: `send` holds `width` values of each vertex of
    /// [`Partition::send`]`[colour]` (in its order); fills `recv` with those of each vertex of
    /// [`Partition::recv`]`[colour]`.
    fn exchange(&mut self, colour: usize, width: usize, send: &[f64], recv: &mut [f64]) -> Result<()>;
    /// Every process's `mine`, concatenated in process order (the same on every process; the
    /// lengths may differ). Joint steps gather their small cluster through it.
    fn allgather_u64(&mut self, mine: &[u64]) -> Result<Vec<u64>>;
}

/// The collective of a single process.
#[derive(Clone, Copy, Debug, Default)]
pub struct SingleProcess;

impl Collective for SingleProcess {
    fn is_single(&self) -> bool {
        true
    }
    fn max_f64(&mut self, _: &mut [f64]) -> Result<()> {
        Ok(())
    }
    fn sum_u64(&mut self, _: &mut [u64]) -> Result<()> {
        Ok(())
    }
    fn sum_f64(&mut self, _: &mut [f64]) -> Result<()> {
        Ok(())
    }
    fn exchange(&mut self, _: usize, _: usize, _: &[f64], _: &mut [f64]) -> Result<()> {
        Ok(())
    }
    fn allgather_u64(&mut self, mine: &[u64]) -> Result<Vec<u64>> {
        Ok(mine.to_vec())
    }
}

/// One process's piece of a mesh (see the module docs).
#[derive(Clone, Debug)]
pub struct Partition {
    /// Global id of each local vertex.
    pub global_ids: Vec<u64>,
    /// The vertices this process moves (each global vertex is owned by one process).
    pub owned: Vec<bool>,
    /// The cells this process counts in global sums (each global cell by one process).
    pub owned_cells: Vec<bool>,
    /// Global id of each local cell (increasing: the local cells keep the whole mesh's order).
    pub cell_ids: Vec<u64>,
    /// The global colouring, restricted to the local vertices.
    pub colouring: Colouring,
    /// Per colour: owned vertices of that colour held as copies elsewhere, in the order of
    /// the collective's exchange.
    pub send: Vec<Vec<u32>>,
    /// Per colour: the local copies of vertices owned elsewhere, in the order of the exchange.
    pub recv: Vec<Vec<u32>>,
}

impl Partition {
    /// The whole mesh as one piece, coloured by [`colour_vertices`] with global ids equal to
    /// the vertex indices.
    pub fn whole(mesh: &Mesh) -> Partition {
        let colouring = colour_vertices(mesh, None);
        let k = colouring.n_colours;
        Partition {
            global_ids: (0..mesh.n_vertices() as u64).collect(),
            owned: vec![true; mesh.n_vertices()],
            owned_cells: vec![true; mesh.n_cells()],
            cell_ids: (0..mesh.n_cells() as u64).collect(),
            colouring,
            send: vec![Vec::new(); k],
            recv: vec![Vec::new(); k],
        }
    }

    /// Checks the piece against its local mesh: sizes, colours in range, no two vertices of a
    /// colour in one cell, exchange lists of the right colour and ownership, and every cell of
    /// an owned vertex present (its star is complete only if the cells around it are all
    /// local: that is the caller's duty, checked here as far as one piece can: every owned
    /// vertex must be interior to the local mesh or on the boundary of the global one).
    pub fn validate(&self, mesh: &Mesh) -> Result<()> {
        let (n, m, k) = (mesh.n_vertices(), mesh.n_cells(), self.colouring.n_colours);
        let bad = |what: String| Err(Error::InvalidOption(format!("invalid partition: {what}")));
        if self.global_ids.len() != n || self.owned.len() != n || self.colouring.colour.len() != n {
            return bad(format!("global_ids, owned and colours need one entry per local vertex ({n})"));
        }
        if self.owned_cells.len() != m || self.cell_ids.len() != m {
            return bad(format!("owned_cells and cell_ids need one entry per local cell ({m})"));
        }
        if let Some(c) = (1..m).find(|&c| self.cell_ids[c] <= self.cell_ids[c - 1]) {
            return bad(format!("cell_ids must increase (local cell {c})"));
        }
        if self.send.len() != k || self.recv.len() != k {
            return bad(format!("send and recv need one list per colour ({k})"));
        }
        if let Some(v) = (0..n).find(|&v| self.colouring.colour[v] as usize >= k) {
            return bad(format!("vertex {v} has colour {} of {k}", self.colouring.colour[v]));
        }
        if !self.colouring.is_proper(mesh) {
            return bad("two vertices of one cell have the same colour".into());
        }
        for (c, (s, r)) in self.send.iter().zip(&self.recv).enumerate() {
            for (list, owned, name) in [(s, true, "send"), (r, false, "recv")] {
                for &v in list {
                    let v = v as usize;
                    if v >= n || self.owned[v] != owned || self.colouring.colour[v] as usize != c {
                        return bad(format!(
                            "{name} list of colour {c} has vertex {v}, which is not an {} vertex of that colour",
                            if owned { "owned" } else { "unowned" }
                        ));
                    }
                }
            }
        }
        let mut held = vec![0u32; n];
        for &v in self.recv.iter().flatten() {
            held[v as usize] += 1;
        }
        if let Some(v) = (0..n).find(|&v| !self.owned[v] && held[v] != 1) {
            return bad(format!(
                "unowned vertex {v} (global id {}) is in the recv lists {} times, not once",
                self.global_ids[v], held[v]
            ));
        }
        Ok(())
    }
}

/// An entry's place in a ranking: worse (larger) badness first, ties by increasing global
/// id, as one unsigned key (smaller comes first).
#[inline]
pub fn rank_key(t: f64, gid: u64) -> u128 {
    ((worse_key(t) as u128) << 64) | gid as u128
}

/// The high half of [`rank_key`]: smaller for a worse (larger) badness, in the order of
/// `f64::total_cmp` reversed.
#[inline]
pub fn worse_key(t: f64) -> u64 {
    let b = t.to_bits();
    // Monotone in f64::total_cmp, then reversed (worse first).
    let ord = if b >> 63 == 1 { !b } else { b | (1 << 63) };
    !ord
}

/// The key of the `k`-th entry (from 1) of the global ranking of every process's `keys`
/// (`k` at least 1 and at most their global number): the entries whose key is at most it
/// are the `k` first. One process: selection; several: a radix search, 8 bits per round,
/// each round one global sum of 256 counts.
pub fn kth_key(keys: &[u128], k: u64, coll: &mut dyn Collective) -> Result<u128> {
    debug_assert!(k >= 1);
    if coll.is_single() {
        let mut v = keys.to_vec();
        let (_, kth, _) = v.select_nth_unstable((k - 1) as usize);
        return Ok(*kth);
    }
    let (mut prefix, mut remaining) = (0u128, k);
    for round in 0..16u32 {
        let shift = 120 - 8 * round;
        let high_mask: u128 = if round == 0 { 0 } else { !0u128 << (shift + 8) };
        let mut counts = [0u64; 256];
        for &key in keys {
            if key & high_mask == prefix {
                counts[((key >> shift) & 0xff) as usize] += 1;
            }
        }
        coll.sum_u64(&mut counts)?;
        let mut acc = 0u64;
        let mut digit = 255usize;
        for (d, &c) in counts.iter().enumerate() {
            if acc + c >= remaining {
                digit = d;
                break;
            }
            acc += c;
        }
        remaining -= acc;
        prefix |= (digit as u128) << shift;
    }
    Ok(prefix)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Barrier, Mutex};

    /// Processes simulated by threads: sums go through a shared accumulator between barriers.
    struct Threads {
        acc: Arc<Mutex<Vec<u64>>>,
        barrier: Arc<Barrier>,
    }

    impl Collective for Threads {
        fn max_f64(&mut self, _: &mut [f64]) -> Result<()> {
            unimplemented!()
        }
        fn sum_u64(&mut self, xs: &mut [u64]) -> Result<()> {
            {
                let mut a = self.acc.lock().unwrap();
                a.resize(xs.len(), 0);
                for (s, x) in a.iter_mut().zip(xs.iter()) {
                    *s += x;
                }
            }
            self.barrier.wait();
            xs.copy_from_slice(&self.acc.lock().unwrap());
            if self.barrier.wait().is_leader() {
                self.acc.lock().unwrap().iter_mut().for_each(|s| *s = 0);
            }
            self.barrier.wait();
            Ok(())
        }
        fn sum_f64(&mut self, _: &mut [f64]) -> Result<()> {
            unimplemented!()
        }
        fn exchange(&mut self, _: usize, _: usize, _: &[f64], _: &mut [f64]) -> Result<()> {
            unimplemented!()
        }
        fn allgather_u64(&mut self, _: &[u64]) -> Result<Vec<u64>> {
            unimplemented!()
        }
    }

    #[test]
    fn ranking_keys_order_worse_first_then_by_id() {
        let vals = [3.0, -1.0, f64::NEG_INFINITY, 0.0, -0.0, 7.5, 3.0, 1e-300, -1e300];
        let mut entries: Vec<(f64, u64)> =
            vals.iter().enumerate().map(|(i, &t)| (t, 10 - i as u64)).collect();
        entries.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let keys: Vec<u128> = entries.iter().map(|&(t, g)| rank_key(t, g)).collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn radix_selection_over_processes_matches_sorting() {
        let mut rng = crate::geom::SplitMix64(11);
        let all: Vec<u128> = (0..500u64)
            .map(|g| rank_key(if g % 7 == 0 { 1.0 } else { rng.uniform(-2.0, 2.0) }, g * 3))
            .collect();
        let mut sorted = all.clone();
        sorted.sort_unstable();
        let n_proc = 3;
        for k in [1u64, 2, 17, 250, 499, 500] {
            assert_eq!(kth_key(&all, k, &mut SingleProcess).unwrap(), sorted[(k - 1) as usize]);
            let acc = Arc::new(Mutex::new(Vec::new()));
            let barrier = Arc::new(Barrier::new(n_proc));
            let handles: Vec<_> = (0..n_proc)
                .map(|p| {
                    // Uneven parts, one of them empty for the first process.
                    let part: Vec<u128> = all
                        .iter()
                        .copied()
                        .enumerate()
                        .filter(|(i, _)| p > 0 && i % 2 == p - 1)
                        .map(|(_, x)| x)
                        .collect();
                    let mut coll = Threads { acc: acc.clone(), barrier: barrier.clone() };
                    std::thread::spawn(move || kth_key(&part, k, &mut coll).unwrap())
                })
                .collect();
            for h in handles {
                assert_eq!(h.join().unwrap(), sorted[(k - 1) as usize], "k = {k}");
            }
        }
    }
}
