//! Sweep drivers: Laplacian, smart Laplacian, optimal placement, combined.
//!
//! Every driver sweeps colour by colour ([`colour`]): no two vertices of one colour share a
//! cell, so the moves of a colour step are computed in parallel from the same positions
//! (rayon, [`SmoothOptions::threads`] threads) and then applied in a fixed order; each step
//! sees the moves of the steps before it (Gauss–Seidel between colours). Nothing depends on
//! the number of threads, so the output is the same bit for bit for any number, 1 included.
//! The same steps run on a piece of a mesh ([`partition`]): a distributed run gives the
//! single-process result. Each driver calls the progress callback after each sweep
//! (returning `false` there stops the run with [`crate::Error::Interrupted`]) and stops after
//! `sweeps` sweeps or when no vertex moved by more than `tol` times its mean incident edge
//! length.

/// Statistics of one sweep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepStats {
    /// Sweep number, from 1.
    pub sweep: usize,
    /// Vertices that moved.
    pub moved: usize,
    /// Vertices visited.
    pub visited: usize,
    /// Largest move, relative to the vertex's mean incident edge length.
    pub max_move: f64,
    /// The mesh's worst quality after the sweep, in the judged measure's or criterion's
    /// reporting unit (e.g. degrees for `min-angle`).
    pub worst: f64,
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The sweep budget was used.
    Sweeps,
    /// No vertex moved by more than the tolerance.
    Converged,
    /// The worst quality stopped improving.
    Stalled,
    /// Nothing to do (no free vertex, or none worse than the `only_below` threshold).
    NothingToDo,
}

impl StopReason {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Sweeps => "sweeps",
            StopReason::Converged => "converged",
            StopReason::Stalled => "stalled",
            StopReason::NothingToDo => "nothing-to-do",
        }
    }
}

/// What a smoothing run did.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothReport {
    /// Per-sweep statistics.
    pub sweeps: Vec<SweepStats>,
    /// Why the run stopped.
    pub stop: StopReason,
    /// Worst quality before the run (same unit as [`SweepStats::worst`]).
    pub worst_before: f64,
    /// Name of the measure or criterion the worst values refer to.
    pub judged_by: String,
    /// Vertices whose optimum sat on the strict safety margin inside the star's kernel (the
    /// size-only criteria case of the paper's Fig. 1b); empty for the Laplacian methods.
    pub on_margin: Vec<usize>,
    /// Vertex placements that the solver could not certify optimal (approximate solves, and
    /// the local method of non-quasi-convex criteria). Such a move is still accepted only if
    /// exact predicates keep every element valid and the star's worst does not rise.
    pub approximate: usize,
    /// Vertex placements made by a local method because the spec has a criterion that is not
    /// quasi-convex (`max-angle`, `min-dihedral`, ...): a local improvement, never certified
    /// globally optimal (not counted in `approximate`). Visits that reuse an unchanged star's
    /// last outcome count like the placement they reuse.
    pub local: usize,
    /// What the run did to the domain (optimal placement and combined runs; `None` for the
    /// Laplacian methods, which keep the boundary fixed).
    pub domain: Option<DomainChange>,
    /// Accepted joint steps ([`joint`], [`crate::options::SmoothOptions::joint`]).
    pub joint: usize,
}

/// What a run did to the domain: its area or volume, and how far vertices left the input
/// boundary surface under a surface tolerance.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DomainChange {
    /// Area (planar) or volume (tetrahedra) of the judged cells before the run.
    pub measure_before: f64,
    /// The same after.
    pub measure_after: f64,
    /// Boundary vertices that a surface tolerance let leave the surface (eligible ones,
    /// [`crate::mesh::surface::InputSurface::curved`]); 0 without one.
    pub curved_vertices: usize,
    /// Largest distance of such a vertex from its input boundary facets (an upper bound of its
    /// distance to the input surface), in mesh units; 0 when none moved. Vertices that slide
    /// on flat features stay on them to rounding and are not counted.
    pub max_surface_distance: f64,
    /// The same relative to each vertex's frozen local edge length (the unit of the tolerance).
    pub max_surface_distance_rel: f64,
}

/// Progress callback: called after every sweep; return `false` to interrupt.
pub type Progress<'a> = dyn FnMut(&SweepStats) -> bool + 'a;

pub mod colour;
pub mod joint;
pub mod laplace;
pub mod optimal;
pub mod partition;
pub mod schedule;
pub mod stop;

use std::sync::Mutex;

use rayon::prelude::*;

use crate::criteria::Spec;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::options::{Method, SmoothOptions};
use crate::quality::Measure;
use partition::{kth_key, rank_key, worse_key, Collective, Partition, SingleProcess};

/// Runs the smoothing method of `opts` on `mesh` (coordinates change, topology does not).
pub fn smooth(mesh: &mut Mesh, opts: &SmoothOptions, progress: &mut Progress) -> Result<SmoothReport> {
    opts.validate()?;
    with_whole(mesh, opts, |mesh, ctx| smooth_in(mesh, opts, ctx, progress))
}

/// [`smooth`] on one piece of a distributed mesh: `part` says which vertices this process
/// owns and how it exchanges positions; `coll` performs the collective operations. Every
/// process of the run calls this with its piece and the same options; the owned vertices end
/// where the single-process run puts them (see [`partition`]). The report's counts and worst
/// values are global; [`SmoothReport::on_margin`] lists local (owned) vertices.
pub fn smooth_partitioned(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    part: &Partition,
    coll: &mut dyn Collective,
    progress: &mut Progress,
) -> Result<SmoothReport> {
    opts.validate()?;
    part.validate(mesh)?;
    let mut ctx = Ctx::new(part, coll, opts.threads)?;
    smooth_in(mesh, opts, &mut ctx, progress)
}

fn smooth_in(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    ctx: &mut Ctx<'_>,
    progress: &mut Progress,
) -> Result<SmoothReport> {
    match opts.method {
        Method::Laplace => laplace::laplace_in(mesh, opts, ctx, progress),
        Method::SmartLaplace => laplace::smart_laplace_in(mesh, opts, false, None, ctx, progress),
        Method::Optimal => optimal::optimal_in(mesh, opts, ctx, progress),
        Method::Combined => optimal::combined_in(mesh, opts, ctx, progress),
    }
}

/// Runs `f` with the single-process context of the whole mesh.
pub(crate) fn with_whole<R>(
    mesh: &mut Mesh,
    opts: &SmoothOptions,
    f: impl FnOnce(&mut Mesh, &mut Ctx<'_>) -> Result<R>,
) -> Result<R> {
    let part = Partition::whole(mesh);
    let mut single = SingleProcess;
    let mut ctx = Ctx::new(&part, &mut single, opts.threads)?;
    f(mesh, &mut ctx)
}

/// The pool of `threads` threads (0: one per core); `None` for one thread (the steps then run
/// on the caller's thread).
fn thread_pool(threads: usize) -> Result<Option<rayon::ThreadPool>> {
    let n = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
    if threads > crate::options::MAX_THREADS {
        return Err(Error::InvalidOption(format!(
            "threads must be at most {}, got {threads}",
            crate::options::MAX_THREADS
        )));
    }
    if n <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map(Some)
        .map_err(|e| Error::InvalidOption(format!("cannot start {n} threads: {e}")))
}

/// Locks a worker (a poisoned lock only means a placement panicked on another thread: its
/// scratch space is still usable).
fn lock<W>(w: &Mutex<W>) -> std::sync::MutexGuard<'_, W> {
    w.lock().unwrap_or_else(|e| e.into_inner())
}

/// Lists shorter than this are ranked and scored on one thread ([`Ctx::filter_map_into`]).
const PAR_MIN: usize = 8192;

/// Pieces per thread of a parallel wave (at most; the threads take them as they go).
const PIECES_PER_THREAD: usize = 64;

/// Visited vertices per block of the parallel waves ([`waves`]): a pass that visits a
/// fraction f of the vertices takes blocks of `WAVE_BLOCK / f` ids.
const WAVE_BLOCK: usize = 2048;

/// The largest difference between the ids of two vertices of one cell.
fn bandwidth(mesh: &Mesh) -> usize {
    (0..mesh.n_cells())
        .map(|c| {
            let n = mesh.cell(c);
            let lo = n.iter().copied().min().unwrap_or(0);
            let hi = n.iter().copied().max().unwrap_or(0);
            (hi - lo) as usize
        })
        .max()
        .unwrap_or(0)
}

/// A sweep's colour steps regrouped into waves of independent vertices that move through the
/// mesh in vertex order, for threads: the vertices of step s in block b (ids
/// `b·block..(b+1)·block`) go to wave `s·(span+1) + b`, where `span` is at least the largest
/// difference between the blocks of two vertices of one cell (⌈[`bandwidth`] / block⌉ is).
/// A vertex's earlier-step cell neighbours lie in blocks at most `span` before its own, so
/// they are in earlier waves, and two vertices of one wave that share a cell would be of one
/// step (one colour, impossible): the waves keep every dependency of the steps (the same
/// result), while each touches only a window of about `(steps + 1)·(span + 1)` blocks of
/// the mesh, which stays in the cache, where a colour step sweeps the whole mesh. Each
/// vertex with its step's index; a wave's vertices by step, then id.
fn waves(steps: &[Step], block: usize, span: usize, n_vertices: usize) -> Vec<Vec<(u32, u32)>> {
    let w = span + 1;
    let n_blocks = n_vertices.div_ceil(block).max(1);
    let n_waves = steps.len().saturating_sub(1) * w + n_blocks;
    let mut out: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n_waves];
    for (s, (_, vs)) in steps.iter().enumerate() {
        for &v in vs {
            out[s * w + v as usize / block].push((v, s as u32));
        }
    }
    out.retain(|wave| !wave.is_empty());
    out
}

/// What the one-thread execution of [`Ctx::run_steps`] keeps from call to call: each
/// vertex's step in the current call (`NONE` otherwise: all `NONE` between calls, each entry
/// reset when its vertex is visited; one byte, so that the search's reads of its neighbours'
/// entries stay in the cache), the vertices that share a cell with each vertex when they are
/// more than its edge neighbours (meshes with quads: the opposite corner), and the
/// depth-first stack.
#[derive(Default)]
struct SerialOrder {
    step_of: Vec<u8>,
    /// CSR of the cell neighbours (empty for simplicial meshes: [`Mesh::neighbors`]).
    offsets: Vec<usize>,
    nodes: Vec<u32>,
    /// (vertex, its step, next neighbour to look at).
    stack: Vec<(u32, u8, u32)>,
}

impl SerialOrder {
    const NONE: u8 = u8::MAX;

    fn new(mesh: &Mesh) -> SerialOrder {
        let mut o = SerialOrder { step_of: vec![Self::NONE; mesh.n_vertices()], ..Default::default() };
        if mesh.kinds_present().contains(&crate::mesh::CellKind::Quad) {
            o.offsets.push(0);
            let mut mark = vec![u32::MAX; mesh.n_vertices()];
            for v in 0..mesh.n_vertices() {
                for &c in mesh.cells_of(v) {
                    for &u in mesh.cell(c as usize) {
                        if u as usize != v && mark[u as usize] != v as u32 {
                            mark[u as usize] = v as u32;
                            o.nodes.push(u);
                        }
                    }
                }
                o.offsets.push(o.nodes.len());
            }
        }
        o
    }

    /// The vertices that share a cell with `v`.
    #[inline]
    fn around<'m>(&'m self, mesh: &'m Mesh, v: usize) -> &'m [u32] {
        if self.offsets.is_empty() {
            mesh.neighbors(v)
        } else {
            &self.nodes[self.offsets[v]..self.offsets[v + 1]]
        }
    }

    /// Calls `visit(mesh, v, step)` for every vertex of `steps` in an order that keeps every
    /// dependency of the steps (a vertex after the vertices of earlier steps that share a
    /// cell with it, before those of later steps), as close to increasing vertex id as that
    /// allows: the vertices in id order, each preceded by those of its cell neighbours of
    /// earlier steps not yet visited (depth first; the depth is at most the number of steps).
    /// Each vertex is visited right after the scan of its neighbours, while they are in the
    /// cache. (Calls of [`Self::NONE`] steps or more, which a colouring of that many colours
    /// would make, visit the steps one after the other instead.)
    fn visit(
        &mut self,
        mesh: &mut Mesh,
        steps: &[Step],
        mut visit: impl FnMut(&mut Mesh, usize, usize) -> Result<()>,
    ) -> Result<()> {
        if steps.len() >= Self::NONE as usize {
            for (s, (_, vs)) in steps.iter().enumerate() {
                for &v in vs {
                    visit(mesh, v as usize, s)?;
                }
            }
            return Ok(());
        }
        for (s, (_, vs)) in steps.iter().enumerate() {
            for &v in vs {
                self.step_of[v as usize] = s as u8;
            }
        }
        let r = self.visit_marked(mesh, &mut visit);
        if r.is_err() {
            // Back to all `NONE` for the next call.
            for (_, vs) in steps {
                vs.iter().for_each(|&v| self.step_of[v as usize] = Self::NONE);
            }
            self.stack.clear();
        }
        r
    }

    fn visit_marked(
        &mut self,
        mesh: &mut Mesh,
        visit: &mut impl FnMut(&mut Mesh, usize, usize) -> Result<()>,
    ) -> Result<()> {
        for v0 in 0..self.step_of.len() {
            let s0 = self.step_of[v0];
            if s0 == Self::NONE {
                continue;
            }
            self.stack.push((v0 as u32, s0, 0));
            while let Some(&(v, sv, k)) = self.stack.last() {
                // The first neighbour from the k-th on of an earlier step not yet visited
                // (visited ones and those outside the call are `NONE`, never earlier).
                let around = self.around(mesh, v as usize);
                let mut k = k as usize;
                while k < around.len() && self.step_of[around[k] as usize] >= sv {
                    k += 1;
                }
                if k < around.len() {
                    let u = around[k];
                    let su = self.step_of[u as usize];
                    self.stack.last_mut().expect("on the stack").2 = k as u32 + 1;
                    self.stack.push((u, su, 0));
                } else {
                    self.stack.pop();
                    self.step_of[v as usize] = Self::NONE;
                    visit(mesh, v as usize, sv as usize)?;
                }
            }
        }
        Ok(())
    }
}

/// One wave of independent vertices (no two share a cell; each with its step): computed in
/// parallel from the same state on the current thread pool (in place on one thread), then
/// applied in order. `results` is a buffer kept from wave to wave.
fn run_wave<S, W, T>(
    mesh: &mut Mesh,
    state: &mut S,
    workers: &[Mutex<W>],
    wave: &[(u32, u32)],
    compute: &(impl Fn(&Mesh, &S, &mut W, usize, usize) -> T + Sync + Send),
    apply: &mut impl FnMut(&mut Mesh, &mut S, usize, usize, T) -> Result<()>,
    results: &mut Vec<T>,
) -> Result<()>
where
    S: Sync,
    W: Send,
    T: Send,
{
    let (m, st): (&Mesh, &S) = (mesh, state);
    if wave.len() > 1 && rayon::current_num_threads() > 1 {
        // Pieces small enough that the threads finish a wave together (a vertex's cost
        // varies widely); each piece locks its thread's worker once.
        let max_len = (wave.len() / (PIECES_PER_THREAD * rayon::current_num_threads())).max(1);
        wave.par_iter()
            .with_max_len(max_len)
            .map_init(
                || lock(&workers[rayon::current_thread_index().unwrap_or(0) % workers.len()]),
                |w, &(v, step)| compute(m, st, w, v as usize, step as usize),
            )
            .collect_into_vec(results);
    } else {
        let mut w = lock(&workers[0]);
        results.clear();
        results.extend(wave.iter().map(|&(v, step)| compute(m, st, &mut w, v as usize, step as usize)));
    }
    for (&(v, step), what) in wave.iter().zip(results.drain(..)) {
        apply(mesh, state, v as usize, step as usize, what)?;
    }
    Ok(())
}

/// What the sweep drivers run in: the piece of the mesh, the collective, the threads.
pub(crate) struct Ctx<'a> {
    pub(crate) part: &'a Partition,
    pub(crate) coll: &'a mut dyn Collective,
    pool: Option<rayon::ThreadPool>,
    /// [`bandwidth`] of the mesh, once needed.
    bandwidth: Option<usize>,
    /// The one-thread execution's buffers, once needed.
    serial: Option<SerialOrder>,
    /// Whether the global ids increase with the local ones, once needed.
    ids_increasing: Option<bool>,
    /// The selection buffer of [`Ctx::sweep_steps`], kept from call to call.
    worse: Vec<u64>,
}

/// A cut of a ranking by [`worse_key`] with ties in list order: the keys below `key` pass,
/// and of those equal to it the first `ties`.
#[derive(Clone, Copy)]
struct Cut {
    key: u64,
    ties: usize,
}

impl Cut {
    /// Every key passes.
    const ALL: Cut = Cut { key: u64::MAX, ties: usize::MAX };

    /// Whether the next key of the list, `x`, passes.
    #[inline]
    fn admits(&mut self, x: u64) -> bool {
        if x < self.key {
            true
        } else if x == self.key && self.ties > 0 {
            self.ties -= 1;
            true
        } else {
            false
        }
    }
}

/// One colour step: the colour and its vertices, in increasing local id.
pub(crate) type Step = (usize, Vec<u32>);

impl<'a> Ctx<'a> {
    /// The context of piece `part` with `threads` threads (0: one per core).
    fn new(part: &'a Partition, coll: &'a mut dyn Collective, threads: usize) -> Result<Ctx<'a>> {
        Ok(Ctx {
            part,
            coll,
            pool: thread_pool(threads)?,
            bandwidth: None,
            serial: None,
            ids_increasing: None,
            worse: Vec::new(),
        })
    }

    /// One `W` per thread of the run (scratch space for [`Ctx::run_steps`]).
    pub(crate) fn workers<W>(&self, init: impl Fn() -> W) -> Vec<Mutex<W>> {
        let n = self.pool.as_ref().map_or(1, |p| p.current_num_threads());
        (0..n).map(|_| Mutex::new(init())).collect()
    }

    /// Runs one sweep's colour `steps`: `compute(mesh, state, worker, v, step)` finds what
    /// vertex v of step `step` does, `apply(mesh, state, v, step, what)` applies it. Every
    /// vertex sees the applied moves of the vertices of earlier steps that share a cell with
    /// it, and none of later steps.
    ///
    /// `compute` runs on any thread, at once with the vertices of its batch (see below): it
    /// reads the mesh and the state of v's star, and it may write v's own entries of `state`
    /// through atomics (those of v and of the cells of v's star), which no other vertex of
    /// its batch reads (two vertices of a batch share no cell); later batches see them. The
    /// drivers do everything there but the move of the coordinates, which `apply` makes
    /// (after the batch, in order, on one thread).
    ///
    /// Three executions, the same result bit for bit. A vertex's outcome depends only on the
    /// states of the vertices that share a cell with it, and in each of them those of earlier
    /// steps have moved and those of later steps have not:
    /// - several processes: the steps one after the other, the vertices of a step computed in
    ///   parallel and then applied in order; after each step the copies of vertices owned
    ///   elsewhere are updated ([`Ctx::exchange_positions`]) and handed to
    ///   `after_exchange(mesh, state, step, changed)`;
    /// - threads of one process: the same for the waves of [`waves`], which sweep the mesh in
    ///   vertex order (a colour step would visit the whole mesh once per colour, out of the
    ///   cache);
    /// - one thread: the vertices in the order of [`SerialOrder::visit`], each applied as soon as
    ///   computed.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run_steps<S, W, T>(
        &mut self,
        mesh: &mut Mesh,
        steps: &[Step],
        state: &mut S,
        workers: &[Mutex<W>],
        compute: impl Fn(&Mesh, &S, &mut W, usize, usize) -> T + Sync + Send,
        mut apply: impl FnMut(&mut Mesh, &mut S, usize, usize, T) -> Result<()> + Send,
        mut after_exchange: impl FnMut(&Mesh, &mut S, usize, &[u32]),
    ) -> Result<()>
    where
        S: Sync + Send,
        W: Send,
        T: Send,
    {
        if self.pool.is_none() && self.coll.is_single() {
            let mut w = lock(&workers[0]);
            let order = self.serial.get_or_insert_with(|| SerialOrder::new(mesh));
            return order.visit(mesh, steps, |mesh, v, step| {
                let what = compute(mesh, state, &mut w, v, step);
                apply(mesh, state, v, step, what)
            });
        }
        if self.coll.is_single() {
            // Threads of one process: waves of independent vertices that sweep the mesh in
            // vertex order (see [`waves`]), the whole sweep on the pool's threads (one of
            // them applies each wave's moves while the others wait for the next).
            let bw = *self.bandwidth.get_or_insert_with(|| bandwidth(mesh));
            let n_in: usize = steps.iter().map(|(_, vs)| vs.len()).sum();
            let block = WAVE_BLOCK * (mesh.n_vertices() / n_in.max(1)).max(1);
            let span = bw.div_ceil(block);
            let ws = waves(steps, block, span, mesh.n_vertices());
            let pool = self.pool.as_ref().expect("threads without a pool");
            return pool.install(|| {
                let mut results = Vec::new();
                for wave in &ws {
                    run_wave(mesh, state, workers, wave, &compute, &mut apply, &mut results)?;
                }
                Ok(())
            });
        }
        let mut changed = Vec::new();
        for (step, (colour, verts)) in steps.iter().enumerate() {
            let batch: Vec<(u32, u32)> = verts.iter().map(|&v| (v, step as u32)).collect();
            let mut results = Vec::new();
            match &self.pool {
                Some(pool) => pool
                    .install(|| run_wave(mesh, state, workers, &batch, &compute, &mut apply, &mut results))?,
                None => run_wave(mesh, state, workers, &batch, &compute, &mut apply, &mut results)?,
            }
            self.exchange_positions(mesh, *colour, &mut changed)?;
            after_exchange(mesh, state, step, &changed);
        }
        Ok(())
    }

    /// `out` becomes the `Some` values of `f` over `items`, in order: on the run's threads
    /// for long lists, in place on one thread (the same values either way).
    pub(crate) fn filter_map_into<I: Sync, U: Send>(
        &self,
        items: &[I],
        f: impl Fn(&I) -> Option<U> + Sync + Send,
        out: &mut Vec<U>,
    ) {
        out.clear();
        match &self.pool {
            Some(pool) if items.len() >= PAR_MIN => {
                pool.install(|| out.par_extend(items.par_iter().with_min_len(PAR_MIN / 2).filter_map(f)))
            }
            _ => out.extend(items.iter().filter_map(f)),
        }
    }

    /// `out` becomes the `Some` values of `f` over `0..n`, in order (as
    /// [`Ctx::filter_map_into`] over the indices).
    pub(crate) fn filter_map_range_into<U: Send>(
        &self,
        n: usize,
        f: impl Fn(usize) -> Option<U> + Sync + Send,
        out: &mut Vec<U>,
    ) {
        out.clear();
        match &self.pool {
            Some(pool) if n >= PAR_MIN => pool
                .install(|| out.par_extend((0..n).into_par_iter().with_min_len(PAR_MIN / 2).filter_map(f))),
            _ => out.extend((0..n).filter_map(f)),
        }
    }

    /// The largest of `f` over `0..n` (−inf for none; NaN values are passed over, as by
    /// `f64::max`): on the run's threads for long ranges, the same value either way.
    pub(crate) fn max_over_range(&self, n: usize, f: impl Fn(usize) -> f64 + Sync + Send) -> f64 {
        match &self.pool {
            Some(pool) if n >= PAR_MIN => pool.install(|| {
                (0..n)
                    .into_par_iter()
                    .with_min_len(PAR_MIN / 2)
                    .fold(|| f64::NEG_INFINITY, |m, i| m.max(f(i)))
                    .reduce(|| f64::NEG_INFINITY, f64::max)
            }),
            _ => (0..n).map(f).fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// The `k`-th smallest (from 1) of this process's `keys` (1 ≤ k ≤ their number), on a
    /// copy ([`Ctx::kth_smallest_in_place`]).
    fn kth_smallest_here<K: Ord + Copy + Send + Sync>(&self, keys: &[K], k: usize) -> K {
        self.kth_smallest_in_place(&mut keys.to_vec(), k)
    }

    /// The `k`-th smallest (from 1) of this process's `keys` (1 ≤ k ≤ their number), `keys`
    /// reordered: each thread's share selects its k smallest, then the union of those its k-th.
    pub(crate) fn kth_smallest_in_place<K: Ord + Copy + Send + Sync>(&self, keys: &mut [K], k: usize) -> K {
        match &self.pool {
            Some(pool) if keys.len() >= PAR_MIN => {
                let part = keys.len().div_ceil(pool.current_num_threads());
                let mut cands: Vec<K> = pool.install(|| {
                    keys.par_chunks_mut(part)
                        .flat_map_iter(|ch| {
                            if k < ch.len() {
                                ch.select_nth_unstable(k - 1);
                            }
                            ch[..k.min(ch.len())].to_vec()
                        })
                        .collect()
                });
                *cands.select_nth_unstable(k - 1).1
            }
            _ => *keys.select_nth_unstable(k - 1).1,
        }
    }

    /// The cut of the `k`-th smallest (from 1) of this process's `worse` keys (1 ≤ k ≤ their
    /// number; they may be reordered): the k-th key w, and how many of the keys equal to w
    /// are among the k smallest (the first ones in the keys' order make the cut exact).
    fn kth_cut_here(&self, worse: &mut [u64], k: usize) -> Cut {
        let (w, less) = match &self.pool {
            Some(pool) if worse.len() >= PAR_MIN => {
                let w = self.kth_smallest_here(worse, k);
                (w, pool.install(|| worse.par_iter().with_min_len(PAR_MIN / 2).filter(|&&x| x < w).count()))
            }
            _ => {
                // In place (no copy): the k - 1 keys before the k-th are the smaller ones.
                let (lo, &mut w, _) = worse.select_nth_unstable(k - 1);
                (w, lo.iter().filter(|&&x| x < w).count())
            }
        };
        Cut { key: w, ties: k - less }
    }

    /// The global maximum of `x`.
    pub(crate) fn max(&mut self, x: f64) -> Result<f64> {
        let mut a = [x];
        self.coll.max_f64(&mut a)?;
        Ok(a[0])
    }

    /// The global sum of `x`.
    pub(crate) fn sum(&mut self, x: u64) -> Result<u64> {
        let mut a = [x];
        self.coll.sum_u64(&mut a)?;
        Ok(a[0])
    }

    /// The global sum of `x` (a reported figure).
    pub(crate) fn sum_f64(&mut self, x: f64) -> Result<f64> {
        let mut a = [x];
        self.coll.sum_f64(&mut a)?;
        Ok(a[0])
    }

    /// A sweep's counts and largest move over every process.
    pub(crate) fn reduce_stats(&mut self, s: &mut SweepStats) -> Result<()> {
        if self.coll.is_single() {
            return Ok(());
        }
        let mut c = [s.moved as u64, s.visited as u64];
        self.coll.sum_u64(&mut c)?;
        (s.moved, s.visited) = (c[0] as usize, c[1] as usize);
        s.max_move = self.max(s.max_move)?;
        Ok(())
    }

    /// Whether every process goes on (any one's `false`, an interruption, stops all).
    pub(crate) fn keep_going(&mut self, mine: bool) -> Result<bool> {
        Ok(self.max(if mine { 0.0 } else { 1.0 })? == 0.0)
    }

    /// Area or volume of the mesh (each cell counted by one process).
    pub(crate) fn domain_measure(&mut self, mesh: &Mesh) -> Result<f64> {
        let cells = (!self.coll.is_single()).then_some(&self.part.owned_cells[..]);
        let x = optimal::domain_measure_of(mesh, cells);
        self.sum_f64(x)
    }

    /// The mesh's worst value of `spec` in its reporting unit (NaN when no cell is judged).
    pub(crate) fn worst_report(&mut self, mesh: &Mesh, spec: &Spec) -> Result<f64> {
        let t = self.max(optimal::worst_badness(mesh, spec))?;
        Ok(if t == f64::NEG_INFINITY { f64::NAN } else { spec.report(t) })
    }

    /// The mesh's worst value of measure `m` (as [`laplace::mesh_worst`]: NaN when no cell
    /// is judged or one is invalid).
    pub(crate) fn worst_measure(&mut self, mesh: &Mesh, m: Measure) -> Result<f64> {
        if self.coll.is_single() {
            return Ok(laplace::mesh_worst(mesh, m));
        }
        let s = -self.max(-laplace::worst_score(mesh, m))?;
        Ok(if !s.is_finite() {
            f64::NAN
        } else if m.higher_is_better() {
            s
        } else {
            -s
        })
    }

    /// The spec of `items` for this piece: on one process [`Spec::parse`]; on several, the
    /// cell kinds of the whole mesh and the owners' reference lengths of every local vertex,
    /// so that every piece judges its cells as the whole mesh would.
    pub(crate) fn spec(&mut self, items: &[(String, f64)], mesh: &Mesh) -> Result<Spec> {
        if self.coll.is_single() {
            return Spec::parse(items, mesh);
        }
        use crate::mesh::CellKind;
        let kinds = mesh.kinds_present();
        let mut has =
            [kinds.contains(&CellKind::Quad) as u8 as f64, kinds.contains(&CellKind::Triangle) as u8 as f64];
        self.coll.max_f64(&mut has)?;
        let cells = match (has[0] > 0.0, has[1] > 0.0) {
            (true, true) => crate::criteria::quad::Cells::Mixed,
            (true, false) => crate::criteria::quad::Cells::Quads,
            _ => crate::criteria::quad::Cells::Simplices,
        };
        let mut hv: Vec<f64> = (0..mesh.n_vertices()).map(|v| mesh.mean_edge_length(v)).collect();
        self.exchange_values(&mut hv)?;
        Spec::parse_with(items, mesh, cells, hv)
    }

    /// The vertices of `verts` (increasing local id) grouped by colour, the colours in
    /// increasing order; colours no process has a vertex of are left out.
    pub(crate) fn colour_steps(&mut self, verts: &[u32]) -> Result<Vec<Step>> {
        let k = self.part.colouring.n_colours;
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); k];
        for &v in verts {
            buckets[self.part.colouring.colour[v as usize] as usize].push(v);
        }
        let mut counts: Vec<u64> = buckets.iter().map(|b| b.len() as u64).collect();
        self.coll.sum_u64(&mut counts)?;
        Ok(buckets.into_iter().enumerate().filter(|(c, _)| counts[*c] > 0).collect())
    }

    /// A sweep's colour steps (see [`schedule`]): of the candidates `scored` (vertex, star
    /// badness; increasing vertex id), the `n_visit` worst over every process; the worst
    /// `n_head` of them first, colour by colour, then the others; within each part the colours
    /// in decreasing order of their worst vertex (ties by colour). Rankings break ties by
    /// global id.
    pub(crate) fn sweep_steps(
        &mut self,
        scored: &[(usize, f64)],
        n_visit: u64,
        n_head: u64,
    ) -> Result<Vec<Step>> {
        let part = self.part;
        let gid = &part.global_ids;
        let n_scored = self.sum(scored.len() as u64)?;
        // One process numbered like the whole mesh: the cuts from the badness alone (half
        // the keys' memory, no key kept per entry), ties by id order; otherwise from the
        // rank keys, selected across processes.
        let by_badness = self.coll.is_single()
            && *self.ids_increasing.get_or_insert_with(|| gid.windows(2).all(|w| w[0] < w[1]));
        let mut keys: Vec<u128> = Vec::new();
        let (mut visit_cut, mut head_cut) = (Cut::ALL, Cut::ALL);
        let (mut visit_key, mut head_key) = (u128::MAX, u128::MAX);
        if by_badness {
            let mut worse = std::mem::take(&mut self.worse);
            if n_visit < n_scored || n_head < n_visit {
                self.filter_map_into(scored, |&(_, t)| Some(worse_key(t)), &mut worse);
            }
            if n_visit < n_scored {
                visit_cut = self.kth_cut_here(&mut worse, n_visit as usize);
            }
            head_cut = if n_head >= n_visit {
                visit_cut
            } else {
                self.kth_cut_here(&mut worse, n_head.max(1) as usize)
            };
            self.worse = worse;
        } else {
            self.filter_map_into(scored, |&(v, t)| Some(rank_key(t, gid[v])), &mut keys);
            let single = self.coll.is_single();
            let mut kth = |k: u64| -> Result<u128> {
                if single {
                    Ok(self.kth_smallest_here(&keys, k as usize))
                } else {
                    kth_key(&keys, k, self.coll)
                }
            };
            if n_visit < n_scored {
                visit_key = kth(n_visit)?;
            }
            head_key = if n_head >= n_visit { visit_key } else { kth(n_head.max(1))? };
        }
        let k = part.colouring.n_colours;
        // Buckets 0..k: the head's colours; k..2k: the rest's. The entries `lo..hi` of
        // `scored` into buckets, with the cuts' states at `lo`.
        let bucket = |lo: usize, hi: usize, mut visit_cut: Cut, mut head_cut: Cut| {
            let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); 2 * k];
            let mut worst = vec![f64::NEG_INFINITY; 2 * k];
            for (i, &(v, t)) in scored.iter().enumerate().take(hi).skip(lo) {
                let (visited, head) = if by_badness {
                    // (In increasing id: ties at a cut are taken first come, as the rank keys
                    // would.)
                    let x = worse_key(t);
                    (visit_cut.admits(x), head_cut.admits(x))
                } else {
                    (keys[i] <= visit_key, keys[i] <= head_key)
                };
                if !visited {
                    continue;
                }
                let b = part.colouring.colour[v] as usize + if head { 0 } else { k };
                buckets[b].push(v as u32);
                worst[b] = worst[b].max(t);
            }
            (buckets, worst)
        };
        let (buckets, mut worst) = match &self.pool {
            Some(pool) if scored.len() >= 2 * PAR_MIN => {
                // In chunks on the threads, each starting with the ties its predecessors left
                // to each cut; concatenated in order, the buckets of the serial loop.
                let chunk = scored.len().div_ceil(4 * pool.current_num_threads()).max(PAR_MIN);
                let bounds: Vec<(usize, usize)> =
                    (0..scored.len()).step_by(chunk).map(|lo| (lo, (lo + chunk).min(scored.len()))).collect();
                let equal = |(lo, hi): (usize, usize), c: Cut| {
                    scored[lo..hi].iter().filter(|e| worse_key(e.1) == c.key).count()
                };
                let mut starts = Vec::with_capacity(bounds.len());
                let (mut vc, mut hc) = (visit_cut, head_cut);
                let eq: Vec<(usize, usize)> = if by_badness {
                    pool.install(|| {
                        bounds.par_iter().map(|&b| (equal(b, visit_cut), equal(b, head_cut))).collect()
                    })
                } else {
                    vec![(0, 0); bounds.len()]
                };
                for &(ev, eh) in &eq {
                    starts.push((vc, hc));
                    vc.ties = vc.ties.saturating_sub(ev);
                    hc.ties = hc.ties.saturating_sub(eh);
                }
                let parts: Vec<(Vec<Vec<u32>>, Vec<f64>)> = pool.install(|| {
                    bounds
                        .par_iter()
                        .zip(&starts)
                        .map(|(&(lo, hi), &(vc, hc))| bucket(lo, hi, vc, hc))
                        .collect()
                });
                let mut buckets: Vec<Vec<u32>> = (0..2 * k)
                    .map(|b| Vec::with_capacity(parts.iter().map(|p| p.0[b].len()).sum()))
                    .collect();
                let mut worst = vec![f64::NEG_INFINITY; 2 * k];
                for (pb, pw) in &parts {
                    for b in 0..2 * k {
                        buckets[b].extend_from_slice(&pb[b]);
                        worst[b] = worst[b].max(pw[b]);
                    }
                }
                (buckets, worst)
            }
            _ => bucket(0, scored.len(), visit_cut, head_cut),
        };
        let mut counts: Vec<u64> = buckets.iter().map(|b| b.len() as u64).collect();
        self.coll.sum_u64(&mut counts)?;
        self.coll.max_f64(&mut worst)?;
        let mut order: Vec<usize> = (0..2 * k).filter(|&b| counts[b] > 0).collect();
        order.sort_by(|&a, &b| (a >= k).cmp(&(b >= k)).then(worst[b].total_cmp(&worst[a])).then(a.cmp(&b)));
        let mut buckets: Vec<Option<Vec<u32>>> = buckets.into_iter().map(Some).collect();
        Ok(order.into_iter().map(|b| (b % k, buckets[b].take().unwrap_or_default())).collect())
    }

    /// After a step of `colour`: sends the owned interface vertices' positions, updates the
    /// local copies of the vertices moved elsewhere, and lists those that changed in
    /// `changed`.
    pub(crate) fn exchange_positions(
        &mut self,
        mesh: &mut Mesh,
        colour: usize,
        changed: &mut Vec<u32>,
    ) -> Result<()> {
        changed.clear();
        if self.coll.is_single() {
            return Ok(());
        }
        let d = mesh.dim();
        let (send, recv) = (&self.part.send[colour], &self.part.recv[colour]);
        let mut out = Vec::with_capacity(send.len() * d);
        for &v in send {
            out.extend_from_slice(&mesh.coords()[v as usize * d..v as usize * d + d]);
        }
        let mut inc = vec![0.0; recv.len() * d];
        self.coll.exchange(colour, d, &out, &mut inc)?;
        for (&v, x) in recv.iter().zip(inc.chunks_exact(d)) {
            let here = &mut mesh.coords_mut()[v as usize * d..v as usize * d + d];
            if here.iter().zip(x).any(|(a, b)| a.to_bits() != b.to_bits()) {
                here.copy_from_slice(x);
                changed.push(v);
            }
        }
        Ok(())
    }

    /// Overwrites the value of every local copy in `vals` (one per local vertex) with its
    /// owner's.
    pub(crate) fn exchange_values(&mut self, vals: &mut [f64]) -> Result<()> {
        if self.coll.is_single() {
            return Ok(());
        }
        for c in 0..self.part.colouring.n_colours {
            let out: Vec<f64> = self.part.send[c].iter().map(|&v| vals[v as usize]).collect();
            let mut inc = vec![0.0; self.part.recv[c].len()];
            self.coll.exchange(c, 1, &out, &mut inc)?;
            for (&v, x) in self.part.recv[c].iter().zip(inc) {
                vals[v as usize] = x;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{perturb, perturbed_cube, perturbed_square, square_mixed, square_quads};
    use crate::mesh::{BuildOptions, CellKind};
    use proptest::prelude::*;

    fn mesh_of(kind: usize) -> Mesh {
        match kind {
            0 => perturbed_square(400, 0.2, 3),
            1 | 2 => {
                let mut m = if kind == 1 {
                    let (c, q) = square_quads(14, 14);
                    Mesh::build(2, c, &[(CellKind::Quad, &q)], &BuildOptions::default()).unwrap().0
                } else {
                    let (c, t, q) = square_mixed(14, 14);
                    Mesh::build(
                        2,
                        c,
                        &[(CellKind::Triangle, &t), (CellKind::Quad, &q)],
                        &BuildOptions::default(),
                    )
                    .unwrap()
                    .0
                };
                perturb(&mut m, 0.2, 3);
                m
            }
            _ => perturbed_cube(300, 0.2, 3),
        }
    }

    /// Steps as a sweep builds them: a random subset of the vertices, split into a head and a
    /// rest, each by colour, the steps in a random order within each part.
    fn random_steps(mesh: &Mesh, seed: u64) -> Vec<Step> {
        let col = colour::colour_vertices(mesh, None);
        let mut x = seed | 1;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let k = col.n_colours;
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); 2 * k];
        for v in 0..mesh.n_vertices() {
            match rnd() % 10 {
                0..=1 => {}
                2 => buckets[col.colour[v] as usize].push(v as u32),
                _ => buckets[k + col.colour[v] as usize].push(v as u32),
            }
        }
        let mut order: Vec<(u64, usize)> =
            (0..2 * k).map(|b| ((b >= k) as u64 * (1 << 32) + rnd() % 1000, b)).collect();
        order.sort_unstable();
        order
            .into_iter()
            .filter(|&(_, b)| !buckets[b].is_empty())
            .map(|(_, b)| (b % k, buckets[b].clone()))
            .collect()
    }

    /// Whether `order` (vertex, step) visits every vertex of `steps` once with its step, and
    /// every two vertices of one cell in the order of their steps.
    fn keeps_dependencies(
        mesh: &Mesh,
        steps: &[Step],
        order: &[(usize, usize)],
    ) -> std::result::Result<(), String> {
        let n: usize = steps.iter().map(|(_, vs)| vs.len()).sum();
        if order.len() != n {
            return Err(format!("{} visits for {n} vertices", order.len()));
        }
        let mut pos = vec![usize::MAX; mesh.n_vertices()];
        let mut step = vec![usize::MAX; mesh.n_vertices()];
        for (s, (_, vs)) in steps.iter().enumerate() {
            vs.iter().for_each(|&v| step[v as usize] = s);
        }
        for (i, &(v, s)) in order.iter().enumerate() {
            if pos[v] != usize::MAX || step[v] != s {
                return Err(format!("vertex {v} visited twice or with step {s} instead of {}", step[v]));
            }
            pos[v] = i;
        }
        for c in 0..mesh.n_cells() {
            for &a in mesh.cell(c) {
                for &b in mesh.cell(c) {
                    let (a, b) = (a as usize, b as usize);
                    if step[a] != usize::MAX && step[b] != usize::MAX && step[a] < step[b] && pos[a] > pos[b]
                    {
                        return Err(format!(
                            "cell {c}: vertex {a} (step {}) after {b} (step {})",
                            step[a], step[b]
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The check above is not vacuous: visiting in plain id order breaks dependencies.
    #[test]
    fn plain_id_order_breaks_dependencies() {
        for kind in 0..4 {
            let mesh = mesh_of(kind);
            let steps = random_steps(&mesh, 11);
            let mut by_id: Vec<(usize, usize)> = steps
                .iter()
                .enumerate()
                .flat_map(|(s, (_, vs))| vs.iter().map(move |&v| (v as usize, s)))
                .collect();
            by_id.sort_unstable();
            assert!(keeps_dependencies(&mesh, &steps, &by_id).is_err(), "kind {kind}");
        }
    }

    /// Calls of more steps than the one-byte step marks hold visit the steps one after the
    /// other, which keeps every dependency too.
    #[test]
    fn serial_order_of_many_steps_keeps_the_dependencies() {
        let mut mesh = mesh_of(0);
        // One step per vertex, in a pseudo-random order.
        let mut vs: Vec<u32> = (0..mesh.n_vertices() as u32).collect();
        vs.sort_by_key(|&v| colour::colour_key(v as u64));
        let steps: Vec<Step> = vs.into_iter().map(|v| (0, vec![v])).collect();
        assert!(steps.len() >= SerialOrder::NONE as usize, "{} steps", steps.len());
        let mut order = SerialOrder::new(&mesh);
        let mut seen = Vec::new();
        order
            .visit(&mut mesh, &steps, |_, v, s| {
                seen.push((v, s));
                Ok(())
            })
            .unwrap();
        keeps_dependencies(&mesh, &steps, &seen).unwrap();
        assert!(order.step_of.iter().all(|&s| s == SerialOrder::NONE));
    }

    /// The cuts of one process's sweep steps found from the badness alone (ties by id) give
    /// the steps of the rank keys, on one thread and on two (the selection and the bucketing
    /// in parallel for long lists), and visit the `n_visit` first of a plain sort by rank key.
    #[test]
    fn sweep_steps_from_the_badness_equal_those_of_the_rank_keys() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for (n, threads) in [(900, 1), (12_000, 2), (40_000, 2)] {
            let mesh = perturbed_square(n, 0.2, 5);
            let part = Partition::whole(&mesh);
            for _ in 0..12 {
                // Few distinct values: many ties.
                let mut scored: Vec<(usize, f64)> = Vec::new();
                for v in 0..mesh.n_vertices() {
                    let r = rnd();
                    if r % 4 != 0 {
                        scored.push((v, ((r >> 8) % 7) as f64 * 0.25 - 0.5));
                    }
                }
                let n_visit = 1 + rnd() % scored.len() as u64;
                let n_head = 1 + rnd() % n_visit;
                let mut steps = Vec::new();
                for (by_keys, threads) in [(false, threads), (true, threads), (false, 1)] {
                    let mut single = SingleProcess;
                    let mut ctx = Ctx::new(&part, &mut single, threads).unwrap();
                    ctx.ids_increasing = by_keys.then_some(false);
                    steps.push(ctx.sweep_steps(&scored, n_visit, n_head).unwrap());
                }
                assert_eq!(steps[0], steps[1]);
                assert_eq!(steps[0], steps[2]);
                let mut ranked: Vec<u128> = scored.iter().map(|&(v, t)| rank_key(t, v as u64)).collect();
                ranked.sort_unstable();
                let mut want: Vec<u32> =
                    ranked[..n_visit as usize].iter().map(|&k| k as u64 as u32).collect();
                want.sort_unstable();
                let mut got: Vec<u32> = steps[0].iter().flat_map(|(_, vs)| vs.iter().copied()).collect();
                got.sort_unstable();
                assert_eq!(got, want);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

        /// The one-thread order keeps every dependency of the steps, on triangles, quads
        /// (whose opposite corners share a cell without an edge), mixed meshes and
        /// tetrahedra, call after call on the same buffers, also after a call that failed.
        #[test]
        fn serial_order_keeps_the_dependencies_of_the_steps(kind in 0usize..4, seed in any::<u64>()) {
            let mut mesh = mesh_of(kind);
            let mut order = SerialOrder::new(&mesh);
            for round in 0..3u64 {
                let steps = random_steps(&mesh, seed.wrapping_add(round));
                let mut seen = Vec::new();
                let fail_at = (round == 1).then(|| steps.iter().map(|(_, vs)| vs.len()).sum::<usize>() / 2);
                let r = order.visit(&mut mesh, &steps, |_, v, s| {
                    if Some(seen.len()) == fail_at {
                        return Err(Error::Interrupted);
                    }
                    seen.push((v, s));
                    Ok(())
                });
                prop_assert_eq!(r.is_err(), fail_at.is_some());
                prop_assert!(order.step_of.iter().all(|&s| s == SerialOrder::NONE));
                if fail_at.is_none() {
                    let ok = keeps_dependencies(&mesh, &steps, &seen);
                    prop_assert!(ok.is_ok(), "{}", ok.unwrap_err());
                }
            }
        }
    }
}
