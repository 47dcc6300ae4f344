"""Distributed smoothing with MPI: ``mpirun -n P qcsmooth smooth IN OUT --distributed``.

The mesh is cut into one piece per rank (METIS on the cells' dual graph); each rank owns the
vertices of its part, holds one layer of ghost cells (every cell of an owned vertex) and moves
only its owned vertices, colour by colour, with the core's coloured sweeps; after each colour
the new positions of the interface vertices go to the ranks that hold copies of them. The
colouring is the whole mesh's, so the output is bit-identical to the single-process run for
any number of ranks.

* :func:`smooth_file` -- one mesh file (read by rank 0 and scattered), or a ``.pvtu`` set of
  pieces read and written in parallel (:mod:`.pvtu`).
* :mod:`.partition` -- cutting a mesh into pieces (pure numpy); :mod:`.colouring` -- the
  colouring's keys and Jones--Plassmann; :mod:`.comm` -- the communicator the core calls.

Needs the ``mpi`` extra (mpi4py, an MPI library, pymetis).
"""

from __future__ import annotations

from .run import CallbackError, DistributedError, DistributedResult, have_engine, mpi_comm, smooth_file

__all__ = ["smooth_file", "DistributedError", "CallbackError", "DistributedResult", "have_engine", "mpi_comm"]
