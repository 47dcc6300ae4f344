"""Run under mpiexec by tests/test_distributed.py: the distributed driver (smooth_file: read,
decide, cut, scatter, exchange, gather, write) with a stand-in engine written here -- coloured
Laplacian sweeps in numpy through the same communicator protocol as the core's
``Mesh.smooth_partition`` (moves of one colour from the same positions, then the exchange of
that colour) -- so that the driver is tested apart from the core. The test compares the output
with the same sweeps done on the whole mesh in one process (``serial_laplace`` below).

python _mpi_fake_engine.py IN OUT SWEEPS, or python _mpi_fake_engine.py --cli ARGS... (the
``qcsmooth`` command line with the stand-in engine)."""

import sys

import numpy as np

from qcsmooth.distributed import run
from qcsmooth.distributed.colouring import vertex_graph


def boundary_vertices(n, blocks):
    edges = []
    for _, d in blocks:
        k = d.shape[1]
        for i in range(k):
            a, b = d[:, i], d[:, (i + 1) % k]
            edges.append(np.sort(np.c_[a, b], axis=1))
    e = np.concatenate(edges)
    u, cnt = np.unique(e, axis=0, return_counts=True)
    out = np.zeros(n, dtype=bool)
    out[u[cnt == 1].ravel()] = True
    return out


def step(pts, off, nb, verts):
    new = pts.copy()
    for v in verts:
        new[v] = pts[nb[off[v]:off[v + 1]]].mean(axis=0)
    return new


def serial_laplace(pts, blocks, fixed, colours, n_colours, sweeps):
    n = len(pts)
    off, nb = vertex_graph(n, blocks)
    free = ~(fixed | boundary_vertices(n, blocks))
    for _ in range(sweeps):
        for c in range(n_colours):
            pts = step(pts, off, nb, np.flatnonzero(free & (colours == c)))
    return pts


class FakeMesh:
    def __init__(self, piece):
        self.piece = piece
        self.pts = piece.points.copy()

    def points(self):
        return self.pts

    def smooth_partition(self, comm, gids, owned, owned_cells, cell_ids, colours, send, recv, progress=None, sweeps=1, **kw):  # noqa: E501
        pc = self.piece
        off, nb = vertex_graph(pc.n_local, pc.blocks)
        free = owned & ~(pc.fixed | boundary_vertices(pc.n_local, pc.blocks))
        for s in range(sweeps):
            for c in range(len(send)):
                self.pts = step(self.pts, off, nb, np.flatnonzero(free & (colours == c)))
                got = comm.exchange(c, self.pts[send[c]])
                self.pts[recv[c]] = got
            if progress is not None and progress({"sweep": s + 1, "worst": 0.0}) is False:
                from qcsmooth.errors import StoppedError
                raise StoppedError("stopped")
        return {"sweeps": [{"sweep": s + 1, "worst": 0.0, "moved": 0, "visited": 0, "max_move": 0.0}
                           for s in range(sweeps)], "worst_before": 0.0, "stop": "sweeps", "judged_by": "fake"}


run.have_engine = lambda: True
run.local_mesh = lambda piece, allow_inverted: FakeMesh(piece)
_run_piece = run.run_piece


def run_piece(comm, piece, mesh, pycomm, stop, progress, **kw):
    return _run_piece(comm, piece, mesh, pycomm, stop, progress, sweeps=kw["sweeps"])


run.run_piece = run_piece

if __name__ == "__main__" and sys.argv[1] == "--cli":
    from qcsmooth.cli import main

    sys.exit(main(sys.argv[2:]))
elif __name__ == "__main__":
    res = run.smooth_file(sys.argv[1], sys.argv[2], method="laplace", sweeps=int(sys.argv[3]))
    if res.rank == 0:
        print("ok", res.report.moved, flush=True)
