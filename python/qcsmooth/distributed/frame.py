"""The plane frame of a planar mesh given with three coordinates, decided on the whole mesh.

The core picks the frame from the points of the cells (all the points when every one is in a
cell; crates/qcsmooth-core/src/mesh/frame.rs, called by the Python API's mesh build): a
constant axis is dropped, otherwise an orthonormal frame of the best plane is built from the
centroid, the point farthest from it and the point farthest from that line. A piece would pick
another frame from its own points, so rank 0 computes the whole mesh's frame here, with the
same operations in the same order (hence the same bits), hands every piece its plane
coordinates, and maps the result back the way the core does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np


@dataclass
class Frame:
    axis: Optional[int] = None
    value: float = 0.0
    origin: Optional[np.ndarray] = None
    u: Optional[np.ndarray] = None
    v: Optional[np.ndarray] = None

    def to_plane(self, q: np.ndarray) -> np.ndarray:
        if self.axis is not None:
            keep = [k for k in range(3) if k != self.axis]
            return np.ascontiguousarray(q[:, keep])
        d = q - self.origin  # sub, per component
        out = np.empty((len(q), 2))
        for j, w in enumerate((self.u, self.v)):
            s = np.zeros(len(q))
            for k in range(3):  # dot: ((0 + d0 w0) + d1 w1) + d2 w2
                s = s + d[:, k] * w[k]
            out[:, j] = s
        return out

    def to_space(self, plane: np.ndarray, original: np.ndarray) -> np.ndarray:
        """Plane coordinates back in 3D; unmoved points keep their input bits."""
        before = self.to_plane(original)
        same = (plane[:, 0] == before[:, 0]) & (plane[:, 1] == before[:, 1])
        out = np.array(original, dtype=np.float64, copy=True)
        moved = ~same
        p = plane[moved]
        if self.axis is not None:
            keep = [k for k in range(3) if k != self.axis]
            out[np.ix_(moved, keep)] = p
            out[moved, self.axis] = self.value
        else:
            for k in range(3):
                out[moved, k] = (self.origin[k] + p[:, 0] * self.u[k]) + p[:, 1] * self.v[k]
        return out


def _last_argmax(a: np.ndarray) -> int:
    """Index of the last maximum (Rust's ``Iterator::max_by``)."""
    return len(a) - 1 - int(np.argmax(a[::-1]))


def _norm(x: np.ndarray) -> np.ndarray:
    s = np.zeros(len(x))
    for k in range(3):
        s = s + x[:, k] * x[:, k]
    return np.sqrt(s)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def detect(points: np.ndarray) -> Frame:
    """The core's frame of ``points`` (n, 3); the planarity check is the core's (rank 0 builds
    the whole mesh first, which refuses non-planar input)."""
    q = np.asarray(points, dtype=np.float64)
    n = len(q)
    for axis in (2, 1, 0):
        if np.all(q[:, axis] == q[0, axis]):
            return Frame(axis=axis, value=float(q[0, axis]))
    c = np.array([np.add.accumulate(np.concatenate([[0.0], q[:, k] / float(n)]))[-1] for k in range(3)])
    d = q - c
    a = _last_argmax(_norm(d))
    ea = d[a]
    b = _last_argmax(_norm(_cross(np.broadcast_to(ea, d.shape), d)))
    nrm = _cross(ea, d[b])
    ln = float(_norm(nrm[None, :])[0])
    nrm = nrm * (1.0 / ln)
    u = ea * (1.0 / float(_norm(ea[None, :])[0]))
    v = _cross(nrm, u)
    return Frame(origin=c, u=u, v=v)


def working_points(points: np.ndarray, tetra: bool,
                   used: Optional[np.ndarray] = None) -> Tuple[np.ndarray, Optional[Frame]]:
    """The coordinates the core works in, and the frame (None when there is none). The frame
    is the cells' plane, as the core's: when ``used`` (a vertex mask) leaves some vertex out,
    only the vertices of cells decide it (an unused vertex never moves, and keeps its bits)."""
    if points.shape[1] == 3 and not tetra:
        some = used is not None and used.any() and not used.all()
        f = detect(points[used] if some else points)
        return f.to_plane(points), f
    return points, None


__all__ = ["Frame", "detect", "working_points"]
