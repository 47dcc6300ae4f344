//! The steps of a whole sweep ranked from the cells' badness.
//!
//! A sweep that visits every free vertex needs a star's worst only to pick the head (the
//! `n_head` worst stars, visited first) and to order the colours. [`Ctx::sweep_steps`] gets
//! them by computing every free vertex's star worst; [`Ctx::whole_sweep_steps`] makes the
//! same steps from passes over the cells instead:
//!
//! - a threshold L from a sample of the cells (as the passes over the worst stars of
//!   [`super::optimal`] take it), the free vertices of the cells at least as bad as L, and
//!   the star worsts of those alone. The k-th worst star worst T is at least L when at least
//!   k of them reach L, and every star whose worst is at least T has a cell at least L: the
//!   head is the k worst of that short list, ties in id order as in the full ranking;
//! - the worst of each colour's other vertices, which is the worst cell that has such a
//!   vertex: one pass over the cells and their nodes.
//!
//! Reading the cells in order and one byte per vertex replaces reading every star's cells,
//! scattered over the badness array, for each of the mesh's free vertices.

use rayon::prelude::*;

use super::partition::worse_key;
use super::{Ctx, Cut, Step, PAR_MIN};
use crate::mesh::Mesh;

/// One cell in this many is sampled for the head's threshold.
const HEAD_SAMPLE_STRIDE: usize = 8;

/// A free vertex's entry in [`HeadScratch::marks`] between calls (0: not free).
const FREE: u8 = 1;
/// A free vertex of a cell at least as bad as the threshold.
const LISTED: u8 = 2;
/// A vertex of the head.
const HEAD: u8 = 3;

/// The buffers of [`Ctx::whole_sweep_steps`], kept from sweep to sweep.
#[derive(Default)]
pub(crate) struct HeadScratch {
    /// [`FREE`] for the run's free vertices, 0 for the others (on entry and on return).
    marks: Vec<u8>,
    sample: Vec<u64>,
    flagged: Vec<u32>,
    listed: Vec<(usize, f64)>,
    keys: Vec<u64>,
}

impl HeadScratch {
    /// The buffers for the free vertices `free` of a mesh of `n_vertices` vertices.
    pub(crate) fn new(n_vertices: usize, free: &[usize]) -> HeadScratch {
        let mut marks = vec![0u8; n_vertices];
        free.iter().for_each(|&v| marks[v] = FREE);
        HeadScratch { marks, ..Default::default() }
    }
}

impl Ctx<'_> {
    /// The steps that [`Ctx::sweep_steps`] makes of every free vertex (`free`, in increasing
    /// id, the vertices marked in `scratch`) with its star worst, all visited and the `n_head`
    /// worst first, made from the cells' badness `bad` (see the module docs): the same steps,
    /// `None` where this does not apply (several processes, local ids not in global order,
    /// a head of every vertex, a sample too small or a threshold that lists too few stars;
    /// the caller ranks every star then).
    pub(crate) fn whole_sweep_steps(
        &mut self,
        mesh: &Mesh,
        free: &[usize],
        n_head: usize,
        bad: impl Fn(usize) -> f64 + Sync + Send,
        scratch: &mut HeadScratch,
    ) -> Option<Vec<Step>> {
        let gid = &self.part.global_ids;
        let increasing = *self.ids_increasing.get_or_insert_with(|| gid.windows(2).all(|w| w[0] < w[1]));
        let n_head = n_head.max(1);
        if !self.coll.is_single() || !increasing || n_head >= free.len() {
            return None;
        }
        let HeadScratch { marks, sample, flagged, listed, keys } = scratch;
        let star_worst =
            |v: usize| mesh.cells_of(v).iter().map(|&c| bad(c as usize)).fold(f64::NEG_INFINITY, f64::max);
        // The threshold L: of every HEAD_SAMPLE_STRIDE-th cell, the 2k / stride-th worst.
        let nc = mesh.n_cells();
        self.filter_map_range_into(
            nc.div_ceil(HEAD_SAMPLE_STRIDE),
            |i| Some(worse_key(bad(i * HEAD_SAMPLE_STRIDE))),
            sample,
        );
        let want = (2 * n_head).div_ceil(HEAD_SAMPLE_STRIDE).max(1);
        if sample.len() <= want {
            return None;
        }
        let lk = self.kth_smallest_in_place(sample, want);
        self.filter_map_range_into(nc, |c| (worse_key(bad(c)) <= lk).then_some(c as u32), flagged);
        for &c in flagged.iter() {
            for &u in mesh.cell(c as usize) {
                if marks[u as usize] == FREE {
                    marks[u as usize] = LISTED;
                }
            }
        }
        let m: &[u8] = marks;
        self.filter_map_range_into(m.len(), |v| (m[v] == LISTED).then(|| (v, star_worst(v))), listed);
        let n_in = listed.iter().filter(|&&(_, t)| worse_key(t) <= lk).count();
        if n_in < n_head {
            listed.iter().for_each(|&(v, _)| marks[v] = FREE);
            return None;
        }
        // The head: the n_head worst listed stars, ties in id order.
        keys.clear();
        keys.extend(listed.iter().map(|&(_, t)| worse_key(t)));
        let (lo, &mut w, _) = keys.select_nth_unstable(n_head - 1);
        let less = lo.iter().filter(|&&x| x < w).count();
        let mut cut = Cut { key: w, ties: n_head - less };
        let k = self.part.colouring.n_colours;
        let colour = &self.part.colouring.colour;
        let mut head: Vec<Vec<u32>> = vec![Vec::new(); k];
        let mut worst = vec![f64::NEG_INFINITY; 2 * k];
        for &(v, t) in listed.iter() {
            if cut.admits(worse_key(t)) {
                marks[v] = HEAD;
                let b = colour[v] as usize;
                head[b].push(v as u32);
                worst[b] = worst[b].max(t);
            } else {
                marks[v] = FREE;
            }
        }
        // The others by colour, in id order (chunks on the threads, concatenated in order),
        // and each colour's worst cell with such a vertex.
        let m: &[u8] = marks;
        let bucket = |vs: &[usize]| {
            let mut b: Vec<Vec<u32>> = vec![Vec::new(); k];
            for &v in vs.iter().filter(|&&v| m[v] == FREE) {
                b[colour[v] as usize].push(v as u32);
            }
            b
        };
        let cell_worsts = |lo: usize, hi: usize| {
            let mut w = vec![f64::NEG_INFINITY; k];
            for c in lo..hi {
                let b = bad(c);
                for &u in mesh.cell(c) {
                    if m[u as usize] == FREE {
                        let x = &mut w[colour[u as usize] as usize];
                        *x = x.max(b);
                    }
                }
            }
            w
        };
        let (rest, rest_worst) = match &self.pool {
            Some(pool) if free.len() >= 2 * PAR_MIN => {
                let threads = pool.current_num_threads();
                let chunk = free.len().div_ceil(4 * threads).max(PAR_MIN);
                let cell_chunk = nc.div_ceil(4 * threads).max(PAR_MIN);
                pool.install(|| {
                    let parts: Vec<Vec<Vec<u32>>> = free.par_chunks(chunk).map(bucket).collect();
                    let mut rest: Vec<Vec<u32>> =
                        (0..k).map(|b| Vec::with_capacity(parts.iter().map(|p| p[b].len()).sum())).collect();
                    for p in &parts {
                        for b in 0..k {
                            rest[b].extend_from_slice(&p[b]);
                        }
                    }
                    let ws: Vec<Vec<f64>> = (0..nc.div_ceil(cell_chunk))
                        .into_par_iter()
                        .map(|i| cell_worsts(i * cell_chunk, ((i + 1) * cell_chunk).min(nc)))
                        .collect();
                    let mut w = vec![f64::NEG_INFINITY; k];
                    for p in &ws {
                        for b in 0..k {
                            w[b] = w[b].max(p[b]);
                        }
                    }
                    (rest, w)
                })
            }
            _ => (bucket(free), cell_worsts(0, nc)),
        };
        worst[k..].copy_from_slice(&rest_worst);
        for vs in &head {
            vs.iter().for_each(|&v| marks[v as usize] = FREE);
        }
        // Buckets 0..k the head's colours, k..2k the others', ordered as by `sweep_steps`.
        let mut buckets: Vec<Vec<u32>> = head.into_iter().chain(rest).collect();
        let mut order: Vec<usize> = (0..2 * k).filter(|&b| !buckets[b].is_empty()).collect();
        order.sort_by(|&a, &b| (a >= k).cmp(&(b >= k)).then(worst[b].total_cmp(&worst[a])).then(a.cmp(&b)));
        Some(order.into_iter().map(|b| (b % k, std::mem::take(&mut buckets[b]))).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{perturbed_cube, perturbed_square};
    use crate::smooth::partition::{Partition, SingleProcess};

    /// The steps from the cells equal those of a full ranking of every free vertex's star
    /// worst, for random badness with many ties (and NaN and −inf cells), random free sets and
    /// head sizes, on 1 and 2 threads; the marks are as before after every call.
    #[test]
    fn whole_sweep_steps_equal_those_of_the_full_ranking() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let (mut made, mut declined) = (0, 0);
        for mesh in
            [perturbed_square(900, 0.2, 5), perturbed_square(40_000, 0.2, 6), perturbed_cube(4096, 0.2, 7)]
        {
            let part = Partition::whole(&mesh);
            for round in 0..10 {
                let levels = [3, 7, 1000][round % 3];
                let bad: Vec<f64> = (0..mesh.n_cells())
                    .map(|_| match rnd() % 200 {
                        0 => f64::NAN,
                        1 => f64::NEG_INFINITY,
                        r => ((r >> 1) % levels) as f64 * 0.25 - 0.5,
                    })
                    .collect();
                // (round % 3 == 2: a sweep's case, every vertex free and a 5% head)
                let keep = if round % 3 == 2 { 8 } else { 1 + rnd() % 8 };
                let free: Vec<usize> = (0..mesh.n_vertices()).filter(|_| rnd() % 8 < keep).collect();
                if free.len() < 2 {
                    continue;
                }
                let n_head = [1, 1 + rnd() as usize % free.len(), free.len() / 20][round % 3];
                let mut scratch = HeadScratch::new(mesh.n_vertices(), &free);
                let marks0 = scratch.marks.clone();
                for threads in [1, 2] {
                    let mut single = SingleProcess;
                    let mut ctx = Ctx::new(&part, &mut single, threads).unwrap();
                    let scored: Vec<(usize, f64)> = free
                        .iter()
                        .map(|&v| {
                            let t = mesh
                                .cells_of(v)
                                .iter()
                                .map(|&c| bad[c as usize])
                                .fold(f64::NEG_INFINITY, f64::max);
                            (v, t)
                        })
                        .collect();
                    let want = ctx.sweep_steps(&scored, free.len() as u64, n_head as u64).unwrap();
                    match ctx.whole_sweep_steps(&mesh, &free, n_head, |c| bad[c], &mut scratch) {
                        Some(got) => {
                            made += 1;
                            assert_eq!(got, want, "{threads} threads, head {n_head} of {}", free.len());
                        }
                        None => {
                            assert!(round % 3 != 2, "a sweep's case declined");
                            declined += 1
                        }
                    }
                    assert_eq!(scratch.marks, marks0);
                }
            }
        }
        // (Random heads may decline: a head of one star whose worst cells have no free
        // vertex, a head of most vertices.)
        assert!(made >= 2 * declined, "{made} made, {declined} declined");
    }
}
