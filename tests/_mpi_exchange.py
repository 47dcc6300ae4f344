"""Run under mpiexec by tests/test_distributed.py: rank 0 cuts a mesh, every rank sends the
global ids (and a second column derived from them) of its send vertices colour by colour and
checks that it receives exactly the global ids of its copies, in recv order; then the
all-vertex exchange and the distributed Jones--Plassmann colouring against the whole-mesh one.
Rank 0 prints "ok RANK BYTES" per rank."""

import sys

import meshio
import numpy as np
from mpi4py import MPI

from qcsmooth._cells import split_blocks
from qcsmooth.distributed.colouring import colour_vertices, jones_plassmann, vertex_graph
from qcsmooth.distributed.comm import MpiComm
from qcsmooth.distributed.partition import metis_parts, partition

comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
pieces = None
if rank == 0:
    mesh = meshio.read(sys.argv[1])
    blocks = split_blocks(mesh.cells).blocks
    n = len(mesh.points)
    colours, k = colour_vertices(n, blocks)
    parts = metis_parts(n, blocks, size)
    pieces = partition(np.asarray(mesh.points), blocks, np.zeros(n, bool), colours, k, parts, size)
piece = comm.scatter(pieces, root=0)
pc = MpiComm(comm, piece.plans, piece.all_plan)
g = piece.global_ids.astype(np.float64)
for c in range(piece.n_colours):
    rows = np.column_stack([g[piece.send[c]], 2.0 * g[piece.send[c]] + 1.0])
    got = pc.exchange(c, rows)
    want = np.column_stack([g[piece.recv[c]], 2.0 * g[piece.recv[c]] + 1.0])
    assert got.shape == want.shape and np.array_equal(got, want), (rank, c)
vals = np.where(piece.owned, g, -1.0)
full = pc.exchange_all(vals, piece.all_send, piece.all_recv)
assert np.array_equal(full, g), rank
# Distributed colouring: owned vertices coloured here, copies from their owners.
off, nb = vertex_graph(piece.n_local, piece.blocks)
col = jones_plassmann(off, nb, piece.global_ids, piece.owned,
                      exchange=lambda c: pc.exchange_all(c, piece.all_send, piece.all_recv),
                      any_left=lambda n: comm.allreduce(n) > 0)
assert np.array_equal(col.astype(np.uint32), piece.colours), (rank, "colouring")
s = pc.allreduce_sum(np.array([piece.owned.sum()], dtype=np.uint64))
assert int(s[0]) == comm.bcast(None if rank else int(len(np.unique(np.concatenate([d.ravel() for _, d in blocks])))))
sent = comm.gather(pc.bytes_sent["exchange"], root=0)
if rank == 0:
    for r, b in enumerate(sent):
        print("ok", r, b, flush=True)
