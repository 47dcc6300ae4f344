"""Cutting a whole mesh into per-rank pieces: owned vertices, one ghost layer, exchange lists.

Given the cells' parts (METIS), each vertex is owned by the part of its lowest-numbered cell,
and each cell is counted (for the area / volume sums) by the owner of its lowest-numbered
vertex. Rank ``r``'s piece holds every cell that contains a vertex it owns (so the star of each
owned vertex is complete) and the vertices of those cells; the vertices it holds but does not
own are copies, updated from their owners after each colour.

Local numbering keeps the global order (vertices by increasing global id, cells by increasing
global index, in runs of one kind), so stars and neighbour lists come out in the same order as
in the whole mesh, and so does the arithmetic of the core.

Per colour ``c``: ``send[c]`` lists the owned vertices of colour ``c`` that some other rank
holds, by increasing global id; ``recv[c]`` the copies of colour ``c``, by (owner, global id).
:class:`Plan` says, per neighbour rank, which rows of ``send[c]`` it gets and which slice of
``recv[c]`` comes from it (both sides sort by global id, so they agree on the order).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .colouring import cell_csr

Blocks = List[Tuple[str, np.ndarray]]


@dataclass
class Plan:
    """Who exchanges what with whom, for one colour (or, ``colour=None``, every vertex)."""

    #: per neighbour rank: indices into the send list of the rows it receives, in order
    send: Dict[int, np.ndarray] = field(default_factory=dict)
    #: per neighbour rank: (start, count) of the rows of the recv list it sends
    recv: Dict[int, Tuple[int, int]] = field(default_factory=dict)


@dataclass
class Piece:
    """One rank's share of a mesh (all arrays local, in the global order)."""

    rank: int
    n_ranks: int
    global_ids: np.ndarray          # (n_local,) uint64
    points: np.ndarray              # (n_local, dim) float64
    blocks: Blocks                  # local connectivity
    cell_ids: np.ndarray            # (m_local,) int64 global cell index (in the smoothed blocks)
    fixed: np.ndarray               # (n_local,) bool
    owned: np.ndarray               # (n_local,) bool
    owned_cells: np.ndarray         # (m_local,) bool
    colours: np.ndarray             # (n_local,) uint32
    n_colours: int
    owner: np.ndarray               # (n_local,) int32 owner rank of each local vertex
    send: List[np.ndarray]          # per colour, uint32 local ids
    recv: List[np.ndarray]
    plans: List[Plan]               # per colour
    all_send: np.ndarray = None     # every owned vertex with copies (all colours)
    all_recv: np.ndarray = None     # every copy
    all_plan: Plan = None
    validity: Optional[np.ndarray] = None  # (m_local,) int8: the whole mesh's verdict on each cell
    regions: Optional[np.ndarray] = None   # (m_local,) uint32: each cell's region (None: one region)

    @property
    def n_local(self) -> int:
        return len(self.global_ids)


def vertex_owners(n_vertices: int, offsets: np.ndarray, nodes: np.ndarray, cell_part: np.ndarray) -> np.ndarray:
    """Owner rank of each vertex: the part of its lowest-numbered cell (-1: in no cell)."""
    m = len(offsets) - 1
    cell_of = np.repeat(np.arange(m, dtype=np.int64), np.diff(offsets))
    first = np.full(n_vertices, m, dtype=np.int64)
    np.minimum.at(first, nodes, cell_of)
    owner = np.full(n_vertices, -1, dtype=np.int32)
    used = first < m
    owner[used] = np.asarray(cell_part, dtype=np.int32)[first[used]]
    return owner


def cell_counters(offsets: np.ndarray, nodes: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """The rank that counts each cell: the owner of its lowest-numbered vertex."""
    m = len(offsets) - 1
    if m == 0:
        return np.zeros(0, dtype=np.int32)
    lowest = np.minimum.reduceat(nodes, offsets[:-1])
    return owner[lowest]


def metis_parts(n_vertices: int, blocks: Blocks, n_parts: int) -> np.ndarray:
    """Cell parts from METIS (pymetis) on the cell dual graph; deterministic (fixed seed)."""
    m = sum(len(d) for _, d in blocks)
    if n_parts <= 1 or m == 0:
        return np.zeros(m, dtype=np.int32)
    import pymetis

    kinds = {k for k, d in blocks if len(d)}
    ncommon = 3 if "tetra" in kinds else 2
    conn = [row for _, d in blocks for row in np.asarray(d, dtype=np.int64).tolist()]
    opts = pymetis.Options(seed=0, contig=0)
    res = pymetis.part_mesh(n_parts, conn, options=opts, gtype=pymetis.GType.DUAL, ncommon=ncommon)
    parts = np.asarray(res.element_part, dtype=np.int32)
    return parts


def _runs(kinds: np.ndarray, names: Sequence[str], offsets: np.ndarray, nodes: np.ndarray,
          cells: np.ndarray, local_of: np.ndarray) -> Blocks:
    """Local blocks: the cells ``cells`` (sorted) in runs of one kind, renumbered."""
    out: Blocks = []
    if not len(cells):
        return out
    k = kinds[cells]
    cut = np.flatnonzero(np.diff(k)) + 1
    for run in np.split(cells, cut):
        kind = names[int(kinds[run[0]])]
        w = int(offsets[run[0] + 1] - offsets[run[0]])
        idx = (offsets[run][:, None] + np.arange(w)[None, :]).ravel()
        out.append((kind, local_of[nodes[idx]].reshape(len(run), w).astype(np.int64)))
    return out


def partition(points: np.ndarray, blocks: Blocks, fixed: np.ndarray, colours: np.ndarray, n_colours: int,
              cell_part: np.ndarray, n_ranks: int) -> List[Piece]:
    """The pieces of a whole mesh for ``n_ranks`` ranks (``cell_part``: each cell's part)."""
    n = len(points)
    offsets, nodes = cell_csr(blocks)
    m = len(offsets) - 1
    names = [k for k, _ in blocks]
    kinds = np.repeat(np.arange(len(blocks)), [len(d) for _, d in blocks])
    # Runs are by kind name, not by block: two blocks of one kind side by side are one run.
    name_ids = {k: i for i, k in enumerate(dict.fromkeys(names))}
    kinds = np.asarray([name_ids[names[b]] for b in kinds], dtype=np.int64) if m else kinds
    uniq_names = list(name_ids)
    owner = vertex_owners(n, offsets, nodes, cell_part)
    counter = cell_counters(offsets, nodes, owner)
    cell_of = np.repeat(np.arange(m, dtype=np.int64), np.diff(offsets))
    # (cell, rank) pairs: the cell is in the piece of every owner of one of its vertices.
    cr = np.unique(cell_of * n_ranks + owner[nodes])
    cr_cell, cr_rank = cr // n_ranks, cr % n_ranks
    # (vertex, rank) pairs: the vertices of each piece's cells.
    width = np.diff(offsets)
    rep = np.repeat(np.arange(len(cr)), width[cr_cell])
    starts = offsets[cr_cell]
    within = np.arange(len(rep)) - np.repeat(np.cumsum(width[cr_cell]) - width[cr_cell], width[cr_cell])
    vr = np.unique(nodes[starts[rep] + within] * n_ranks + cr_rank[rep])
    vr_vert, vr_rank = vr // n_ranks, vr % n_ranks
    is_copy = owner[vr_vert] != vr_rank
    has_copy = np.zeros(n, dtype=bool)
    has_copy[vr_vert[is_copy]] = True
    # Copy pairs (vertex, rank holding a copy of it).
    cp_vert, cp_rank = vr_vert[is_copy], vr_rank[is_copy]

    pieces = []
    order_cr = np.argsort(cr_rank, kind="stable")
    order_vr = np.argsort(vr_rank, kind="stable")
    cr_bounds = np.searchsorted(cr_rank[order_cr], np.arange(n_ranks + 1))
    vr_bounds = np.searchsorted(vr_rank[order_vr], np.arange(n_ranks + 1))
    colours = np.asarray(colours, dtype=np.uint32)
    for r in range(n_ranks):
        cells = np.sort(cr_cell[order_cr[cr_bounds[r]:cr_bounds[r + 1]]])
        verts = np.sort(vr_vert[order_vr[vr_bounds[r]:vr_bounds[r + 1]]])
        local_of = np.full(n, -1, dtype=np.int64)
        local_of[verts] = np.arange(len(verts))
        lblocks = _runs(kinds, uniq_names, offsets, nodes, cells, local_of)
        own = owner[verts] == r
        lcol = colours[verts]
        # send: my owned vertices with copies elsewhere; per neighbour, those it holds.
        mine = (owner[cp_vert] == r)
        pv, pr = cp_vert[mine], cp_rank[mine]
        # recv: my copies, sorted by (owner, gid).
        cop = verts[~own]
        cop = cop[np.lexsort((cop, owner[cop]))]
        send, recv, plans = [], [], []
        for c in range(n_colours):
            s_glob = verts[own & has_copy[verts] & (lcol == c)]
            send.append(local_of[s_glob].astype(np.uint32))
            rc = cop[colours[cop] == c]
            recv.append(local_of[rc].astype(np.uint32))
            plan = Plan()
            sel = colours[pv] == c
            for q in np.unique(pr[sel]):
                got = np.sort(pv[sel & (pr == q)])
                plan.send[int(q)] = np.searchsorted(s_glob, got).astype(np.int64)
            own_rc = owner[rc]
            for p in np.unique(own_rc):
                lo, hi = np.searchsorted(own_rc, [p, p + 1])
                plan.recv[int(p)] = (int(lo), int(hi - lo))
            plans.append(plan)
        all_send_glob = verts[own & has_copy[verts]]
        all_plan = Plan()
        for q in np.unique(pr):
            got = np.sort(pv[pr == q])
            all_plan.send[int(q)] = np.searchsorted(all_send_glob, got).astype(np.int64)
        own_cop = owner[cop]
        for p in np.unique(own_cop):
            lo, hi = np.searchsorted(own_cop, [p, p + 1])
            all_plan.recv[int(p)] = (int(lo), int(hi - lo))
        pieces.append(Piece(
            rank=r, n_ranks=n_ranks, global_ids=verts.astype(np.uint64), points=np.ascontiguousarray(points[verts]),
            blocks=lblocks, cell_ids=cells, fixed=np.ascontiguousarray(fixed[verts]), owned=own,
            owned_cells=counter[cells] == r, colours=lcol, n_colours=n_colours, owner=owner[verts],
            send=send, recv=recv, plans=plans, all_send=local_of[all_send_glob].astype(np.uint32),
            all_recv=local_of[cop].astype(np.uint32), all_plan=all_plan,
        ))
    return pieces


def check_pieces(pieces: Sequence[Piece], n_vertices: int, blocks: Blocks) -> Optional[str]:
    """What is wrong with a set of pieces (None: nothing). Independent of how they were made:
    every used vertex owned once, every cell counted once, every star complete, each rank's
    recv rows from ``p`` equal (by global id) ``p``'s send rows to it."""
    offsets, nodes = cell_csr(blocks)
    m = len(offsets) - 1
    owners = np.zeros(n_vertices, dtype=np.int64)
    counted = np.zeros(m, dtype=np.int64)
    for pc in pieces:
        np.add.at(owners, pc.global_ids[pc.owned].astype(np.int64), 1)
        np.add.at(counted, pc.cell_ids[pc.owned_cells], 1)
    used = np.zeros(n_vertices, dtype=bool)
    used[nodes] = True
    if np.any(owners[used] != 1):
        return f"vertex {int(np.flatnonzero(used & (owners != 1))[0])} is owned {owners[used & (owners != 1)][0]} times"
    if np.any(counted != 1):
        return f"cell {int(np.flatnonzero(counted != 1)[0])} is counted {counted[counted != 1][0]} times"
    cell_of = np.repeat(np.arange(m), np.diff(offsets))
    for pc in pieces:
        present = np.zeros(m, dtype=bool)
        present[pc.cell_ids] = True
        ownedg = np.zeros(n_vertices, dtype=bool)
        ownedg[pc.global_ids[pc.owned].astype(np.int64)] = True
        need = np.unique(cell_of[ownedg[nodes]])
        if not present[need].all():
            return f"rank {pc.rank} lacks cell {int(need[~present[need]][0])} of an owned vertex"
        local_cells = np.concatenate([pc.global_ids[d].astype(np.int64).ravel() for _, d in pc.blocks]) if pc.blocks else []
        glob_cells = nodes[np.concatenate([np.arange(offsets[c], offsets[c + 1]) for c in pc.cell_ids])] \
            if len(pc.cell_ids) else []
        if not np.array_equal(local_cells, glob_cells):
            return f"rank {pc.rank}'s local cells do not match the global ones"
    for pc in pieces:
        for c in range(pc.n_colours):
            if np.any(pc.colours[pc.send[c]] != c) or np.any(pc.colours[pc.recv[c]] != c):
                return f"rank {pc.rank}: colour {c} lists hold vertices of other colours"
            if np.any(pc.owned[pc.recv[c]]) or not np.all(pc.owned[pc.send[c]]):
                return f"rank {pc.rank}: send lists must be owned vertices, recv lists copies"
            total = sum(cnt for _, cnt in pc.plans[c].recv.values())
            if total != len(pc.recv[c]):
                return f"rank {pc.rank}: colour {c}: the recv plan covers {total} of {len(pc.recv[c])} rows"
            for p, (lo, cnt) in pc.plans[c].recv.items():
                other = pieces[p]
                rows = other.plans[c].send.get(pc.rank)
                if rows is None or len(rows) != cnt:
                    return f"rank {pc.rank}: colour {c}: rank {p} sends {0 if rows is None else len(rows)} rows, {cnt} expected"
                sent = other.global_ids[other.send[c][rows]]
                got = pc.global_ids[pc.recv[c][lo:lo + cnt]]
                if not np.array_equal(sent, got):
                    return f"rank {pc.rank}: colour {c}: rows from rank {p} are not the vertices it sends"
        copies = pc.global_ids[~pc.owned]
        if not np.array_equal(np.sort(pc.global_ids[np.concatenate(pc.recv)] if pc.recv else []), np.sort(copies)):
            return f"rank {pc.rank}: the recv lists are not exactly its copies"
    return None


__all__ = ["Piece", "Plan", "partition", "metis_parts", "vertex_owners", "cell_counters", "check_pieces"]
