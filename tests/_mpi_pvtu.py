"""Run under mpiexec by tests/test_distributed.py: every rank reads its piece of a .pvtu set
(ghost layer, owners and colouring computed in parallel); rank 0 gathers the pieces and checks
them against the whole mesh (python -m ... SET.pvtu WHOLE.vtu). Prints "ok" on rank 0."""

import sys

import meshio
import numpy as np
from mpi4py import MPI

from qcsmooth._cells import split_blocks
from qcsmooth.distributed.colouring import sequential_greedy
from qcsmooth.distributed.partition import check_pieces
from qcsmooth.distributed.pvtu import read_piece

comm = MPI.COMM_WORLD
piece, info = read_piece(comm, sys.argv[1])
pieces = comm.gather(piece, root=0)
if comm.Get_rank() == 0:
    whole = meshio.read(sys.argv[2])
    blocks = split_blocks(whole.cells).blocks
    n = len(whole.points)
    problem = check_pieces(pieces, n, blocks)
    assert problem is None, problem
    ref = sequential_greedy(n, blocks, np.arange(n, dtype=np.uint64))
    for pc in pieces:
        assert np.array_equal(pc.colours.astype(np.int64), ref[pc.global_ids.astype(np.int64)]), pc.rank
        assert np.array_equal(pc.points[:, :2], np.asarray(whole.points)[pc.global_ids.astype(np.int64), :2])
    print("ok", [pc.n_local for pc in pieces], flush=True)
