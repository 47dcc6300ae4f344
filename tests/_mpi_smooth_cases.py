"""Run under mpiexec by tests/test_distributed.py: smooths each case of a JSON file
([{"input", "output", "method", ...options}]) with qcsmooth.distributed.smooth_file on every
rank; rank 0 prints one JSON line per case (the report's worst before / after and the bytes
sent). Rank 0 runs the cases in one job so that the test pays mpiexec's start once."""

import json
import sys

from mpi4py import MPI

from qcsmooth.cli.summary import judged_unit
from qcsmooth.distributed import smooth_file

comm = MPI.COMM_WORLD
cases = json.load(open(sys.argv[1]))
for case in cases:
    case = dict(case)
    res = smooth_file(case.pop("input"), case.pop("output"), comm=comm, **case)
    sent = comm.gather(res.bytes_sent["exchange"], root=0)
    if comm.Get_rank() == 0:
        r = res.report
        print(json.dumps({"worst_before": r.worst_before, "worst_after": r.worst_after, "stop": r.stop,
                          "judged_by": r.judged_by, "higher": judged_unit(r)[1], "moved": r.moved, "sent": sent,
                          "worsts": [s["worst"] for s in r.sweeps], "joint": r.joint}), flush=True)
