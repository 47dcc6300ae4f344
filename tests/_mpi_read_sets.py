"""Run under mpiexec by tests/test_distributed_checks.py: every rank reads its piece of each
.pvtu set named on the command line (qcsmooth.distributed.pvtu.read_piece, collective) and
prints (rank 0, for every rank) "SET RANK ok" or "SET RANK EXCEPTION-CLASS MESSAGE"."""

import sys
from pathlib import Path

from mpi4py import MPI

from qcsmooth.distributed.pvtu import read_piece

comm = MPI.COMM_WORLD
for path in sys.argv[1:]:
    try:
        read_piece(comm, path)
        line = "ok"
    except BaseException as exc:  # noqa: BLE001
        line = f"{type(exc).__name__} {' '.join(str(exc).split())}"
    lines = comm.gather(f"{Path(path).stem} {comm.Get_rank()} {line}", root=0)
    if comm.Get_rank() == 0:
        print("\n".join(lines), flush=True)
