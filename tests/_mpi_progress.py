"""Run under mpiexec by tests/test_distributed_checks.py: smooth_file with a progress callback
that raises (or returns False) on a one-file input and on a .pvtu set; rank 0 prints one line
per case and rank, "CASE RANK EXCEPTION-CLASS MESSAGE" or "CASE RANK done".

python _mpi_progress.py IN.vtu OUT.vtu IN.pvtu OUT.pvtu"""

import sys

from mpi4py import MPI

from qcsmooth.distributed import smooth_file

comm = MPI.COMM_WORLD
rank = comm.Get_rank()


def boom(stats):
    raise RuntimeError("boom in sweep %d" % stats["sweep"])


def stop(stats):
    return False


for name, progress in (("raise", boom), ("stop", stop)):
    for src, out in ((sys.argv[1], sys.argv[2]), (sys.argv[3], sys.argv[4])):
        kind = "pvtu" if src.endswith(".pvtu") else "file"
        try:
            smooth_file(src, out, method="optimal", sweeps=3, progress=progress, comm=comm)
            line = "done"
        except BaseException as exc:  # noqa: BLE001
            line = f"{type(exc).__name__} {' '.join(str(exc).split())}"
        lines = comm.gather(f"{name}-{kind} {rank} {line}", root=0)
        if rank == 0:
            print("\n".join(lines), flush=True)
