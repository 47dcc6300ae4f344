"""Distributed smoothing of one mesh file: rank 0 reads, cuts and scatters; every rank smooths
its piece with the core's coloured sweeps (``Mesh.smooth_partition``), exchanging its interface
vertices after each colour; rank 0 gathers the owned vertices and writes the result atomically.

Errors are agreed on collectively: whatever fails on one rank (bad input, a refused option, an
interrupted run) is raised, with the same one-line message, on every rank, so that every rank
exits with the same status. Ctrl-C and SIGTERM (``kill``, a batch scheduler, ``mpiexec``
forwarding either) set a flag that the ranks compare after each sweep; they then stop together
and nothing is written (exit status 130, or 143 when any rank was terminated).
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
import warnings
from typing import Any, Callable, Dict, Iterator, List, Optional, Tuple

import numpy as np

from .. import _api, _core, errors
from .._cells import as_points, cell_regions, meshio_cell_array, parse_criterion, split_blocks
from .._reports import SmoothReport
from ..errors import QcsmoothError
from . import frame as _frame
from .colouring import colour_vertices
from .comm import MpiComm
from .partition import Piece, metis_parts, partition


class DistributedError(QcsmoothError):
    """A distributed run could not go on (an MPI problem, a rank that failed, a missing engine)."""


@contextlib.contextmanager
def _default_signals() -> Iterator[None]:
    """Ctrl-C and SIGTERM at their default action (the process ends at once) while MPI starts:
    its start waits for every rank, holding the interpreter's lock, so a rank interrupted before
    it (which never comes) would leave the others there for good, deaf to their own signals.
    Nothing is written before MPI has started."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            held[sig] = signal.signal(sig, signal.SIG_DFL)
        except (ValueError, OSError):
            pass
    try:
        yield
    finally:
        for sig, handler in held.items():
            signal.signal(sig, handler)


def mpi_comm() -> Any:
    """``MPI.COMM_WORLD``, or a one-line error when mpi4py or its MPI library is missing. A
    signal while MPI starts ends the process (:func:`_default_signals`)."""
    try:
        with _default_signals():
            from mpi4py import MPI
    except ImportError:
        raise DistributedError(
            "--distributed needs mpi4py and an MPI library: pip install 'qcsmooth[mpi]' (mpi4py, mpich, pymetis)"
        ) from None
    except Exception as exc:  # the MPI library itself did not load or start
        raise DistributedError(f"MPI did not start: {' '.join(str(exc).split())}") from None
    return MPI.COMM_WORLD


def have_engine() -> bool:
    """Whether this build has the core's distributed sweeps."""
    return hasattr(_core.Mesh, "smooth_partition")


# --- errors agreed on by every rank -------------------------------------------------------

def _error_class(name: str) -> type:
    from .. import cli

    for mod in (errors, _core, cli):
        cls = getattr(mod, name, None)
        if isinstance(cls, type) and issubclass(cls, BaseException):
            return cls
    return DistributedError if name != "KeyboardInterrupt" else KeyboardInterrupt


class CallbackError(DistributedError):
    """Another rank's progress callback raised: every rank stopped, nothing was written."""


def agree(comm: Any, exc: Optional[BaseException]) -> None:
    """Collective: raises, on every rank, the first failing rank's error (if any rank failed).
    An error the ranks already agreed on (``exc.agreed``: each rank raises its own, as for a
    progress callback that raised on one rank) is raised as it is."""
    mine = None if exc is None else (type(exc).__name__, " ".join(str(exc).split()))
    all_ = comm.allgather(mine)
    if exc is not None and getattr(exc, "agreed", False):
        raise exc
    for item in all_:
        if item is not None:
            if exc is not None and (type(exc).__name__, " ".join(str(exc).split())) == item:
                raise exc
            cls = _error_class(item[0])
            if cls is KeyboardInterrupt:
                raise KeyboardInterrupt
            raise cls(item[1])


@contextlib.contextmanager
def collective(comm: Any) -> Iterator[None]:
    """A block that either succeeds on every rank or raises the same error on every rank."""
    try:
        yield
    except BaseException as exc:  # noqa: BLE001 -- re-raised on every rank
        agree(comm, exc)
        raise
    agree(comm, None)


class _Interrupt:
    """Ctrl-C and SIGTERM set a flag (no exception mid-exchange); the ranks compare it after
    each sweep. ``hit``: either arrived; ``terminated``: SIGTERM did."""

    def __init__(self) -> None:
        self.hit = False
        self.terminated = False
        self.previous: Dict[int, Any] = {}

    def __enter__(self) -> "_Interrupt":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                with contextlib.suppress(ValueError, OSError):
                    self.previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:  # noqa: ARG002
        self.hit = True
        self.terminated = self.terminated or signum == signal.SIGTERM

    def stop(self, terminated: Optional[bool] = None) -> BaseException:
        """The exception that stops the run (``terminated``: whether any rank got SIGTERM;
        by default this one)."""
        from ..cli import Terminated

        return Terminated() if (self.terminated if terminated is None else terminated) else KeyboardInterrupt()

    def __exit__(self, *exc: Any) -> None:
        for sig, previous in self.previous.items():
            if previous is not None:
                signal.signal(sig, previous)


# --- rank 0: reading and cutting ------------------------------------------------------------

class Setup:
    """What rank 0 decides on the whole mesh before the run (also kept for the output)."""

    def __init__(self, mesh: Any, points: np.ndarray, split: Any, blocks: List[Tuple[str, np.ndarray]],
                 fixed: np.ndarray, method: str, crit: Any, frame: Optional[_frame.Frame],
                 work: np.ndarray, diag: Dict[str, Any], n_fixed: int, validity: np.ndarray,
                 regions: Optional[np.ndarray] = None):
        self.mesh, self.points, self.split, self.blocks = mesh, points, split, blocks
        self.fixed, self.method, self.crit, self.frame, self.work = fixed, method, crit, frame, work
        self.diag, self.n_fixed, self.validity, self.regions = diag, n_fixed, validity, regions


def check_options(method: Optional[str], measure: Optional[str], criterion: Any, sweeps: int, tol: float,
                  only_below: Optional[float], boundary: str, surface_tolerance: Optional[float],
                  kinds: List[str]) -> Tuple[str, Any, Optional[float]]:
    """The serial API's option checks; returns (method, parsed criterion, surface tolerance)."""
    crit = parse_criterion(criterion)
    if method is None:
        method = _api.default_method(kinds, crit)
    _api._check_options(method, measure, crit, sweeps, tol, only_below)
    if boundary not in ("fixed", "slide"):
        raise errors.InvalidOptionError(f"unknown boundary '{boundary}' (known: fixed, slide)")
    if surface_tolerance is not None:
        if not (0 < float(surface_tolerance) <= _api.MAX_SURFACE_TOLERANCE):
            raise errors.InvalidOptionError(
                f"surface_tolerance must be a number in (0, {_api.MAX_SURFACE_TOLERANCE}], got {surface_tolerance!r}")
        if boundary != "slide":
            raise errors.InvalidOptionError("surface_tolerance needs boundary='slide'")
        surface_tolerance = float(surface_tolerance)
    return method, crit, surface_tolerance


def check_threads(threads: Optional[int]) -> int:
    """The core's ``threads`` (0: every core) from the API's (None: every core)."""
    if threads is None:
        return 0
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise errors.InvalidOptionError(f"threads must be a whole number >= 1 (or None: every core), got {threads!r}")
    return int(threads)


def piece_options(method: str, measure: Optional[str], criterion: Any, sweeps: int, tol: float,
                  only_below: Optional[float], boundary: str, surface_tolerance: Optional[float],
                  threads: Optional[int], seed: Optional[int], joint: int) -> Dict[str, Any]:
    """The keyword options of a piece's run (:func:`run_piece`), in the core's types."""
    kw: Dict[str, Any] = dict(method=method, measure=measure, criterion=criterion, sweeps=int(sweeps),
                              tol=float(tol), only_below=only_below, boundary=boundary,
                              surface_tolerance=None if surface_tolerance is None else float(surface_tolerance),
                              threads=check_threads(threads), joint=int(joint))
    seed = _api.check_seed(seed)
    if seed is not None:
        kw["seed"] = seed
    return kw


def prepare(mesh: Any, extra_fixed: Optional[np.ndarray], allow_inverted: bool, **opts: Any) -> Setup:
    """Rank 0: what :func:`qcsmooth.smooth_mesh` decides before it calls the core, on the whole
    mesh (kinds, fixed vertices, validation, orientation, the plane frame)."""
    from ..io import fixed_vertices

    pts = as_points(mesh.points)
    split = split_blocks(mesh.cells)
    blocks = split.blocks
    mask = fixed_vertices(mesh)
    regions = cell_regions(split, lambda name: meshio_cell_array(mesh, name))
    feature = split.feature_vertices()
    bad = feature[(feature < 0) | (feature >= len(pts))]
    if bad.size:
        raise _core.IndexRangeError(f"a carried cell refers to vertex {int(bad[0])}, but the mesh has {len(pts)} vertices")
    mask[feature] = True
    if extra_fixed is not None:
        mask |= _api._fixed_mask(extra_fixed, len(pts))
    method, crit, _ = check_options(kinds=[k for k, d in blocks if len(d)], **opts)
    whole = _api._build(pts, blocks, mask, allow_inverted, regions)  # the serial validation and errors
    diag = dict(whole.diagnostics)
    _api._warn_diagnostics(diag, split.cell_ids)
    for key in ("duplicates", "degenerate", "inverted"):
        diag[key] = [int(split.cell_ids[i]) for i in diag.get(key, [])]
    used = _api._used_mask(blocks, len(pts))
    # What the whole mesh holds (the mask, unused vertices, and what a piece cannot see
    # alone, such as the copy of a coincident boundary vertex that another piece owns).
    fixed = np.asarray(whole.held(), dtype=bool)
    tetra = any(k != "triangle" and k != "quad" for k, d in blocks if len(d))
    work, fr = _frame.working_points(pts, tetra, used)
    return Setup(mesh, pts, split, blocks, fixed, method, crit, fr, np.ascontiguousarray(work), diag,
                 int(np.count_nonzero(whole.fixed())), np.asarray(whole.validity(), dtype=np.int8), regions)


def cut(setup: Setup, n_ranks: int) -> List[Piece]:
    """Rank 0: the global colouring, METIS parts and the pieces."""
    n = len(setup.work)
    colours, n_colours = colour_vertices(n, setup.blocks)
    parts = metis_parts(n, setup.blocks, n_ranks)
    pieces = partition(setup.work, setup.blocks, setup.fixed, colours, n_colours, parts, n_ranks)
    empty = [pc.rank for pc in pieces if not np.any(pc.owned)]
    if empty:
        raise errors.InvalidOptionError(
            f"the mesh is too small for {n_ranks} ranks (rank {empty[0]} would own no vertex); use fewer ranks")
    for pc in pieces:
        pc.validity = setup.validity[pc.cell_ids]
        pc.regions = None if setup.regions is None else np.ascontiguousarray(setup.regions[pc.cell_ids])
    return pieces


# --- every rank: the run --------------------------------------------------------------------

def local_mesh(piece: Piece, allow_inverted: bool) -> "_core.Mesh":
    """The core mesh of a piece; its cells must be judged as in the whole mesh."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = _core.Mesh(piece.points, piece.blocks, fixed=piece.fixed, allow_inverted=allow_inverted,
                       regions=getattr(piece, "regions", None))
    validity = getattr(piece, "validity", None)
    if validity is not None and not np.array_equal(np.asarray(m.validity(), dtype=np.int8), validity):
        raise DistributedError(
            "a piece orients its cells differently from the whole mesh (components with cells of both "
            "orientations); smooth this mesh on one process"
        )
    return m


def run_piece(comm: Any, piece: Piece, mesh: "_core.Mesh", pycomm: MpiComm, stop: _Interrupt,
              progress: Optional[Callable[[Dict[str, Any]], Optional[bool]]], **kw: Any) -> Dict[str, Any]:
    """Smooths one piece with the core's distributed sweeps (collective)."""
    rank = comm.Get_rank()
    state = {"user_stop": False, "interrupted": False, "terminated": False, "callback_failed": False}

    pycomm.sweep_log = []  # per sweep: seconds since the start, exchange bytes, exchanges, allreduces so far
    t0 = time.perf_counter()

    failed: List[BaseException] = []  # what this rank's progress callback raised

    def cb(stats: Dict[str, Any]) -> Optional[bool]:
        pycomm.sweep_log.append((time.perf_counter() - t0, pycomm.bytes_sent["exchange"],
                                 pycomm.calls["exchange"], pycomm.calls["allreduce"]))
        want = False
        if rank == 0 and progress is not None:
            try:
                want = progress(dict(stats)) is False
            except BaseException as exc:  # noqa: BLE001 -- every rank stops first, then it is raised here
                failed.append(exc)
        agreed = pycomm.allreduce_max(np.array([float(stop.hit), float(stop.terminated), float(want),
                                                float(bool(failed))]))
        if agreed[3] > 0:
            state["callback_failed"] = True
            return False
        if agreed[0] > 0:
            state["interrupted"] = True
            state["terminated"] = bool(agreed[1] > 0)
            return False
        if agreed[2] > 0:
            state["user_stop"] = True
            return False
        return None

    if not have_engine():
        raise DistributedError("this build of qcsmooth has no distributed sweeps (Mesh.smooth_partition)")
    try:
        raw = mesh.smooth_partition(
            pycomm, piece.global_ids, piece.owned, piece.owned_cells,
            np.ascontiguousarray(piece.cell_ids, dtype=np.uint64), piece.colours,
            piece.send, piece.recv, progress=cb, **kw)
    except errors.StoppedError:
        if state["callback_failed"]:
            raise _callback_error(comm, failed) from None
        if state["interrupted"]:
            raise stop.stop(state["terminated"]) from None
        raise
    if state["callback_failed"]:  # (the core had nothing left to stop)
        raise _callback_error(comm, failed)
    return dict(raw)


def _callback_error(comm: Any, failed: List[BaseException]) -> BaseException:
    """Collective, once every rank has stopped because a progress callback raised: the
    callback's own exception on the rank(s) where it was raised, a :class:`CallbackError`
    naming the first of them on the others (each marked ``agreed``: :func:`agree` raises it as
    it is)."""
    mine = None
    if failed:
        text = " ".join(str(failed[0]).split())
        mine = type(failed[0]).__name__ + (f": {text}" if text else "")
    where = [(q, m) for q, m in enumerate(comm.allgather(mine)) if m is not None]
    if failed:
        exc = failed[0]
    else:
        q, what = where[0]
        exc = CallbackError(f"stopped: the progress callback on rank {q} raised {what}; nothing was written")
    with contextlib.suppress(AttributeError, TypeError):  # (an exception type with slots)
        exc.agreed = True  # type: ignore[attr-defined]
    return exc


def smooth_file(input: str, output: str, *, method: Optional[str] = None, measure: Optional[str] = None,
                criterion: Any = None, sweeps: int = _api.DEFAULT_SWEEPS, tol: float = _api.DEFAULT_TOL,
                fixed: Any = None, only_below: Optional[float] = None, allow_inverted: bool = False,
                seed: Optional[int] = None, boundary: str = "slide", surface_tolerance: Optional[float] = None,
                progress: Optional[Callable[[Dict[str, Any]], Optional[bool]]] = None,
                threads: Optional[int] = 1, comm: Any = None,
                on_read: Optional[Callable[[Any], None]] = None, joint: Optional[int] = None) -> "DistributedResult":
    """Smooths ``input`` into ``output`` on every rank of ``comm`` (default ``MPI.COMM_WORLD``);
    collective. The output is bit-identical to ``qcsmooth.smooth_mesh`` of the same file with
    the same options, whatever the number of ranks. ``fixed``: a vertex-index file or a
    point-data array name (as ``qcsmooth smooth --fixed``) or a mask / indices. ``progress`` is
    called on rank 0 after each sweep with the global figures; returning False stops every
    rank (:class:`~qcsmooth.StoppedError`); an exception it raises stops every rank after that
    sweep and is raised on rank 0, with a :class:`CallbackError` on the others. ``threads``: threads of each rank's sweeps
    (default 1: one rank per core; None: every core). ``joint``: the most joint steps (as
    ``qcsmooth.smooth_mesh``, None: its default; each cluster is gathered on every rank). A ``.pvtu`` input is read piece by piece
    (:mod:`qcsmooth.distributed.pvtu`). Returns a :class:`DistributedResult` on every rank
    (its ``report`` on rank 0 only).
    """
    from ..io import fixed_vertices, read_mesh, write_mesh

    comm = comm if comm is not None else mpi_comm()
    with collective(comm):
        joint = _api.check_joint(joint)
    if str(input).lower().endswith(".pvtu") or str(output).lower().endswith(".pvtu"):
        from .pvtu import smooth_pvtu

        if fixed is not None:
            with collective(comm):
                raise errors.InvalidOptionError(
                    "fixed vertices of a .pvtu set come from its pieces' 'fixed' point data (no --fixed)")
        return smooth_pvtu(input, output, method=method, measure=measure, criterion=criterion, sweeps=sweeps,
                           tol=tol, only_below=only_below, allow_inverted=allow_inverted, seed=seed,
                           boundary=boundary, surface_tolerance=surface_tolerance, progress=progress,
                           threads=threads, comm=comm, joint=joint)
    rank, size = comm.Get_rank(), comm.Get_size()
    t0 = time.perf_counter()
    opts = dict(method=method, measure=measure, criterion=criterion, sweeps=sweeps, tol=tol,
                only_below=only_below, boundary=boundary, surface_tolerance=surface_tolerance)
    with _Interrupt() as stop:
        setup: Optional[Setup] = None
        pieces: Optional[List[Piece]] = None
        with collective(comm):
            if not have_engine():
                raise DistributedError("this build of qcsmooth has no distributed sweeps (Mesh.smooth_partition)")
            if rank == 0:
                from pathlib import Path

                from ..io import output_format

                output_format(output)  # an unknown extension or a missing folder fails now, not after the run
                if not Path(output).parent.is_dir():
                    raise errors.MeshFileError(
                        f"cannot write '{output}': directory '{Path(output).parent}' does not exist")
                mesh = read_mesh(input)
                if on_read is not None:
                    on_read(mesh)
                extra = None
                if fixed is not None:
                    if isinstance(fixed, (str, bytes)) or hasattr(fixed, "__fspath__"):
                        extra = fixed_vertices(mesh, fixed)
                    else:
                        extra = _api._fixed_mask(fixed, len(mesh.points))
                setup = prepare(mesh, extra, allow_inverted, **opts)
                pieces = cut(setup, size)
            if stop.hit:
                raise stop.stop()
        t_setup = time.perf_counter() - t0
        if rank == 0 and joint is None:
            joint = _api.default_joint(setup.method, [k for k, d in setup.blocks if len(d)], only_below)
        head = comm.bcast((setup.method, setup.crit, joint) if rank == 0 else None, root=0)
        piece: Piece = comm.scatter(pieces, root=0)
        pieces = None
        with collective(comm):
            lmesh = local_mesh(piece, allow_inverted)
        pycomm = MpiComm(comm, piece.plans, piece.all_plan)
        kw = piece_options(head[0], measure, head[1], sweeps, tol, only_below, boundary, surface_tolerance,
                           threads, seed, head[2])
        t1 = time.perf_counter()
        with collective(comm):
            raw = run_piece(comm, piece, lmesh, pycomm, stop, progress, **kw)
        t_run = time.perf_counter() - t1
        own = piece.owned
        new_local = np.asarray(lmesh.points(), dtype=np.float64)
        margin = [int(piece.global_ids[int(v)]) for v in raw.get("on_margin", [])]
        got = comm.gather((piece.global_ids[own], new_local[own], margin), root=0)
        result = DistributedResult(rank=rank, size=size, bytes_sent=dict(pycomm.bytes_sent),
                                   calls=dict(pycomm.calls), n_local=piece.n_local,
                                   sweep_log=list(getattr(pycomm, "sweep_log", [])), n_colours=piece.n_colours,
                                   n_owned=int(np.count_nonzero(own)), seconds_setup=t_setup, seconds_run=t_run)
        with collective(comm):
            if rank == 0:
                assert setup is not None
                work = setup.work.copy()
                margins: List[int] = []
                for gids, pts, mg in got:
                    work[gids.astype(np.int64)] = pts
                    margins.extend(mg)
                new = setup.frame.to_space(work, setup.points) if setup.frame is not None else work
                out = output_mesh(setup.mesh, new)
                result.report = make_report(setup, raw, new, sorted(margins), measure, time.perf_counter() - t0)
                result.mesh_in, result.mesh_out = setup.mesh, out
                if stop.hit:
                    raise stop.stop()
                write_mesh(output, out)
    return result


def output_mesh(mesh: Any, new: np.ndarray) -> Any:
    """The input mesh with new points, data and cells unchanged (as :func:`qcsmooth.smooth_mesh`),
    sharing the input's arrays: the input was read from a file here, not given by a caller, and
    rank 0 holds the whole mesh, whose cells are not copied."""
    return _api.with_points(mesh, new, copy_data=False)


def make_report(setup: Setup, raw: Dict[str, Any], new: np.ndarray, on_margin: List[int],
                measure: Optional[str], seconds: float) -> SmoothReport:
    """The run's :class:`SmoothReport`, as the serial API makes it."""
    pts = setup.points
    sweeps_out = [dict(s) for s in raw.get("sweeps", [])]
    worst_before = float(raw.get("worst_before", float("nan")))
    worst_after = float(sweeps_out[-1]["worst"]) if sweeps_out else worst_before
    if setup.method == "combined" and sweeps_out and str(raw.get("stop", "")) == "nothing-to-do":
        worst_after = _api._criterion_worst(new, setup.blocks, setup.crit)
    moved = np.any(new != pts, axis=1)
    disp = float(np.sqrt(((new - pts) ** 2).sum(axis=1)).max()) if len(pts) else 0.0
    return SmoothReport(
        method=setup.method, judged_by=str(raw.get("judged_by", "")), stop=str(raw.get("stop", "")),
        sweeps=sweeps_out, worst_before=worst_before, worst_after=worst_after, on_margin=on_margin,
        approximate=int(raw.get("approximate", 0)),
        domain=dict(raw["domain"]) if raw.get("domain") is not None else None,
        local=int(raw.get("local", 0)), joint=int(raw.get("joint", 0)), moved=int(moved.sum()), max_displacement=disp,
        n_vertices=len(pts), n_cells=sum(len(d) for _, d in setup.blocks), n_fixed=setup.n_fixed,
        diagnostics=setup.diag, seconds=seconds,
        criterion=[list(c) for c in setup.crit] if setup.crit else None, measure=measure,
    )


class DistributedResult:
    """What one rank did: its share, the bytes it sent, timings; ``report`` on rank 0."""

    def __init__(self, **kw: Any):
        self.report: Optional[SmoothReport] = None
        self.mesh_in: Any = None
        self.mesh_out: Any = None
        self.__dict__.update(kw)


__all__ = ["smooth_file", "DistributedError", "CallbackError", "DistributedResult", "mpi_comm", "have_engine", "agree",
           "collective", "prepare", "cut", "local_mesh"]
