"""The communicator the core's distributed sweeps call back into (mpi4py underneath).

The core calls, collectively on every rank and in the same order: ``allreduce_max`` (float64),
``allreduce_sum`` (uint64), ``allreduce_sum_f64`` (float64), ``allgather_u64`` (uint64, for
the joint steps' clusters) and ``exchange(colour, rows)``: the
rows of the rank's owned send-vertices of that colour go to the ranks holding copies, and the
rows of its copies come back in recv order. Exchanges are point-to-point (``Isend``/``Irecv``
with per-neighbour counts precomputed in :class:`~qcsmooth.distributed.partition.Plan`), so a
rank talks only to its neighbours whatever the number of ranks. Every call counts the bytes it
sends (``bytes_sent``, per kind), which the benchmark reports.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional

import numpy as np

from .partition import Plan

#: Tag base of the exchanges (one tag per colour; the all-vertex exchange uses TAG - 1).
TAG = 7100


class MpiComm:
    """mpi4py-backed communicator of one rank's piece (``plans[c]`` per colour)."""

    def __init__(self, comm: Any, plans: List[Plan], all_plan: Optional[Plan] = None):
        from mpi4py import MPI

        self.MPI = MPI
        self.comm = comm
        self.plans = plans
        self.all_plan = all_plan
        self.bytes_sent: Dict[str, int] = {"exchange": 0, "allreduce": 0}
        self.calls: Dict[str, int] = {"exchange": 0, "allreduce": 0}

    # --- collectives -------------------------------------------------------------------
    def _allreduce(self, a: np.ndarray, dtype: Any, op: Any) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=dtype)
        out = np.empty_like(a)
        self.comm.Allreduce(a, out, op=op)
        self.bytes_sent["allreduce"] += a.nbytes
        self.calls["allreduce"] += 1
        return out

    def allreduce_max(self, a: np.ndarray) -> np.ndarray:
        """Elementwise global maximum of a float64 array."""
        return self._allreduce(a, np.float64, self.MPI.MAX)

    def allreduce_sum(self, a: np.ndarray) -> np.ndarray:
        """Elementwise global sum of a uint64 array."""
        return self._allreduce(a, np.uint64, self.MPI.SUM)

    def allreduce_sum_f64(self, a: np.ndarray) -> np.ndarray:
        """Elementwise global sum of a float64 array (summed in rank order, so reproducible)."""
        a = np.ascontiguousarray(a, dtype=np.float64)
        # MPI's reduction order is unspecified; gather and add in rank order instead.
        parts = self.comm.allgather(a)
        self.bytes_sent["allreduce"] += a.nbytes * max(self.comm.Get_size() - 1, 1)
        self.calls["allreduce"] += 1
        out = np.zeros_like(a)
        for p in parts:
            out = out + p
        return out

    def allgather_u64(self, a: np.ndarray) -> np.ndarray:
        """Every rank's uint64 array (lengths may differ), concatenated in rank order."""
        a = np.ascontiguousarray(a, dtype=np.uint64)
        parts = self.comm.allgather(a)
        self.bytes_sent["allreduce"] += a.nbytes * max(self.comm.Get_size() - 1, 1)
        self.calls["allreduce"] += 1
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.uint64)

    def any(self, flag: bool) -> bool:
        """Whether ``flag`` is true on any rank."""
        return bool(self.allreduce_max(np.array([1.0 if flag else 0.0]))[0] > 0)

    # --- neighbour exchanges -------------------------------------------------------------
    def _exchange(self, plan: Plan, values: np.ndarray, n_recv: int, tag: int) -> np.ndarray:
        values = np.ascontiguousarray(values)
        w = values.shape[1] if values.ndim == 2 else 1
        shape = (n_recv, w) if values.ndim == 2 else (n_recv,)
        out = np.empty(shape, dtype=values.dtype)
        reqs = []
        for p, (lo, cnt) in plan.recv.items():
            if cnt:
                reqs.append(self.comm.Irecv(out[lo:lo + cnt], source=p, tag=tag))
        bufs = []
        for q, rows in plan.send.items():
            if len(rows):
                buf = np.ascontiguousarray(values[rows])
                bufs.append(buf)
                reqs.append(self.comm.Isend(buf, dest=q, tag=tag))
                self.bytes_sent["exchange"] += buf.nbytes
        self.MPI.Request.Waitall(reqs)
        self.calls["exchange"] += 1
        return out

    def exchange(self, colour: int, values: np.ndarray) -> np.ndarray:
        """Rows of the owned send-vertices of ``colour`` out, rows of its copies in (recv order)."""
        plan = self.plans[int(colour)]
        n_recv = sum(cnt for _, cnt in plan.recv.values())
        return self._exchange(plan, np.asarray(values, dtype=np.float64), n_recv, TAG + int(colour))

    def exchange_all(self, values: np.ndarray, send: np.ndarray, recv: np.ndarray) -> np.ndarray:
        """``values`` (per local vertex) with every copy's entry replaced by its owner's."""
        out = np.array(values, copy=True)
        got = self._exchange(self.all_plan, np.ascontiguousarray(values[send]), len(recv), TAG - 1)
        out[recv] = got
        return out


__all__ = ["MpiComm", "TAG"]
