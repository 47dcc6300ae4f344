"""The vertex colouring of the coloured sweeps, in numpy: keys, graph, Jones--Plassmann.

The core colours greedily in a fixed order: vertex ``v`` takes the smallest colour that no vertex
sharing a cell with it and coming earlier in the order has, the order being increasing
``(splitmix64(gid), gid)``. Jones--Plassmann with the same priorities gives the same colours: a
vertex is coloured once every earlier neighbour is, with the smallest colour none of them has;
the vertices coloured in one round share no cell. :func:`jones_plassmann` runs it on one rank's
piece (its owned vertices), exchanging the new colours of each round with the ranks that hold
copies; with every vertex owned and no exchange it is the whole-mesh colouring.

:func:`colour_key` and :func:`colour_vertices` are the core's when the build has them
(``_core.colour_key``, ``_core.colour_vertices``), these numpy versions otherwise.
"""

from __future__ import annotations

from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def splitmix64(x: np.ndarray) -> np.ndarray:
    """splitmix64's output function of ``x + golden gamma`` (wrapping uint64 arithmetic)."""
    z = np.asarray(x, dtype=np.uint64) + _GAMMA
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def colour_key(global_ids: np.ndarray) -> np.ndarray:
    """The ordering keys of the colouring (the core's when it has them)."""
    from .. import _core

    gids = np.ascontiguousarray(global_ids, dtype=np.uint64)
    fn = getattr(_core, "colour_key", None)
    if fn is not None:
        return np.asarray(fn(gids), dtype=np.uint64)
    return splitmix64(gids)


def cell_csr(blocks: Sequence[Tuple[str, np.ndarray]]) -> Tuple[np.ndarray, np.ndarray]:
    """Cells of ``blocks`` (in block order) as CSR ``(offsets, nodes)``, int64."""
    sizes = [np.full(len(d), np.asarray(d).shape[1] if len(d) else 0, dtype=np.int64) for _, d in blocks]
    sizes_all = np.concatenate(sizes) if sizes else np.zeros(0, dtype=np.int64)
    offsets = np.zeros(len(sizes_all) + 1, dtype=np.int64)
    np.cumsum(sizes_all, out=offsets[1:])
    nodes = [np.asarray(d, dtype=np.int64).ravel() for _, d in blocks if len(d)]
    return offsets, (np.concatenate(nodes) if nodes else np.zeros(0, dtype=np.int64))


def vertex_graph(n_vertices: int, blocks: Sequence[Tuple[str, np.ndarray]]) -> Tuple[np.ndarray, np.ndarray]:
    """The graph of vertices sharing a cell, CSR ``(offsets, neighbours)``, sorted, no loops."""
    pairs = []
    for _, data in blocks:
        d = np.asarray(data, dtype=np.int64)
        if not len(d):
            continue
        k = d.shape[1]
        for i in range(k):
            for j in range(k):
                if i != j:
                    pairs.append(d[:, i] * n_vertices + d[:, j])
    if not pairs:
        return np.zeros(n_vertices + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    code = np.unique(np.concatenate(pairs))
    a, b = code // n_vertices, code % n_vertices
    offsets = np.zeros(n_vertices + 1, dtype=np.int64)
    np.cumsum(np.bincount(a, minlength=n_vertices), out=offsets[1:])
    return offsets, b


def _mex(groups: np.ndarray, values: np.ndarray, n_groups: int) -> np.ndarray:
    """Per group ``g`` in ``range(n_groups)``: the smallest integer >= 0 not among the values
    paired with ``g``."""
    out = np.zeros(n_groups, dtype=np.int64)
    if not len(groups):
        return out
    top = int(values.max()) + 2
    code = np.unique(groups.astype(np.int64) * top + values.astype(np.int64))
    g, v = code // top, code % top
    start = np.searchsorted(g, g, side="left")
    rank = np.arange(len(g)) - start  # position of v among its group's distinct values
    gap = v != rank  # the first such position is the mex; else the group's size
    counts = np.bincount(g, minlength=n_groups)
    out[:] = counts
    first_gap = np.full(n_groups, np.iinfo(np.int64).max)
    np.minimum.at(first_gap, g[gap], rank[gap])
    has = first_gap != np.iinfo(np.int64).max
    out[has] = first_gap[has]
    return out


def jones_plassmann(offsets: np.ndarray, nbrs: np.ndarray, global_ids: np.ndarray, owned: np.ndarray,
                    exchange: Optional[Callable[[np.ndarray], np.ndarray]] = None,
                    any_left: Optional[Callable[[int], bool]] = None) -> np.ndarray:
    """Greedy colours of the owned vertices of a piece (local CSR graph ``offsets, nbrs``).

    ``exchange(colours) -> colours`` gives back the array with the copies' colours updated
    from their owners (collective); ``any_left(n) -> bool`` says whether any rank still has
    uncoloured owned vertices (collective). Both default to the single-process case. Returns
    the colours (int64) of every local vertex (copies as their owners coloured them).
    """
    n = len(global_ids)
    gids = np.asarray(global_ids, dtype=np.uint64)
    keys = colour_key(gids)
    order = np.lexsort((gids, keys))  # rank in the global order, as a local permutation
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n)
    src = np.repeat(np.arange(n), np.diff(offsets))
    earlier = pos[nbrs] < pos[src]
    e_src, e_dst = src[earlier], nbrs[earlier]
    colours = np.full(n, -1, dtype=np.int64)
    owned = np.asarray(owned, dtype=bool)
    left = int(np.count_nonzero(owned))
    while (any_left(left) if any_left is not None else left > 0):
        blocked = np.zeros(n, dtype=bool)
        blocked[e_src[colours[e_dst] < 0]] = True
        ready = owned & (colours < 0) & ~blocked
        idx = np.flatnonzero(ready)
        if len(idx):
            sel = ready[e_src]
            local = np.full(n, -1, dtype=np.int64)
            local[idx] = np.arange(len(idx))
            colours[idx] = _mex(local[e_src[sel]], colours[e_dst[sel]], len(idx))
            left -= len(idx)
        if exchange is not None:
            colours = exchange(colours)
    return colours


def colour_vertices(n_vertices: int, blocks: Sequence[Tuple[str, np.ndarray]],
                    global_ids: Optional[np.ndarray] = None) -> Tuple[np.ndarray, int]:
    """The colouring of a whole mesh, ``(colours uint32, n_colours)`` (the core's when it has it)."""
    from .. import _core

    gids = np.arange(n_vertices, dtype=np.uint64) if global_ids is None else np.asarray(global_ids, dtype=np.uint64)
    fn = getattr(_core, "colour_vertices", None)
    if fn is not None:
        c, k = fn(n_vertices, [(kind, np.ascontiguousarray(d, dtype=np.int64)) for kind, d in blocks], gids)
        return np.asarray(c, dtype=np.uint32), int(k)
    return reference_colouring(n_vertices, blocks, gids)


def reference_colouring(n_vertices: int, blocks: Sequence[Tuple[str, np.ndarray]],
                        global_ids: np.ndarray) -> Tuple[np.ndarray, int]:
    """The greedy colouring computed here (numpy Jones--Plassmann on the whole mesh)."""
    off, nb = vertex_graph(n_vertices, blocks)
    used = np.zeros(n_vertices, dtype=bool)
    _, cn = cell_csr(blocks)
    used[cn] = True
    c = jones_plassmann(off, nb, global_ids, used)
    c[~used] = 0
    return c.astype(np.uint32), int(c.max()) + 1 if n_vertices else 0


def sequential_greedy(n_vertices: int, blocks: Sequence[Tuple[str, np.ndarray]],
                      global_ids: np.ndarray) -> np.ndarray:
    """The definition, one vertex at a time in the order (slow: an oracle for tests)."""
    off, nb = vertex_graph(n_vertices, blocks)
    gids = np.asarray(global_ids, dtype=np.uint64)
    keys = splitmix64(gids)
    order = np.lexsort((gids, keys))
    colours: List[int] = [-1] * n_vertices
    for v in order:
        taken = {colours[u] for u in nb[off[v]:off[v + 1]] if colours[u] >= 0}
        c = 0
        while c in taken:
            c += 1
        colours[v] = c
    return np.asarray(colours, dtype=np.int64)


__all__ = ["splitmix64", "colour_key", "cell_csr", "vertex_graph", "jones_plassmann", "colour_vertices",
           "reference_colouring", "sequential_greedy"]
