"""The public functions: :func:`smooth`, :func:`quality`, :func:`smooth_mesh`, :func:`quality_mesh`."""

from __future__ import annotations

import copy
import difflib
import functools
import time
import warnings
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core, _pyvista
from ._cells import (Blocks, as_points, cell_regions, meshio_cell_array, normalize_cells, parse_criterion,
                     split_blocks)
from ._reports import MeasureStats, QualityReport, SmoothReport
from .errors import EmptyMeshError, InvalidOptionError, QcsmoothError, QcsmoothWarning

#: Smoothing methods, fastest first.
METHODS = ("laplace", "smart-laplace", "optimal", "combined")
#: Default method where optimal placement handles every element kind of the mesh: on the
#: benchmark meshes of BENCHMARKS.md it reaches the best worst element for its time (README,
#: "Defaults"). The Rust core's own default stays smart-laplace; :func:`default_method` decides.
DEFAULT_METHOD = "combined"
#: Default method of the meshes with kinds of cells that optimal placement does not place (none
#: today), and of builds without optimal placement.
FALLBACK_METHOD = "smart-laplace"
#: The element kinds whose vertices optimal placement places (quads and mixed triangle/quad
#: meshes included).
OPTIMAL_KINDS = frozenset({"triangle", "quad", "tetra", "simplex4", "simplex5", "simplex6"})
#: Default sweep budget (the core's: see crates/qcsmooth-core/src/options.rs).
DEFAULT_SWEEPS = 20
#: Default move tolerance relative to the local edge length (same source).
DEFAULT_TOL = 1e-6
#: Largest surface tolerance, relative to the local edge length (same source).
MAX_SURFACE_TOLERANCE = 0.5
#: The most joint steps a run may ask for (the core's `options::MAX_JOINT`).
MAX_JOINT = 1000
#: The most threads a run may ask for (the core's `options::MAX_THREADS`).
MAX_THREADS = 1024
#: The most sweeps a run may ask for: what the core's sweep counter (64 bits) holds.
MAX_SWEEPS = 2**64 - 1
#: Joint steps of `optimal` on planar meshes when none are asked for: started from the input,
#: its one-vertex placements stall below Laplacian smoothing on structured quad grids, and
#: five steps lift them above every peer (BENCHMARKS.md, "Quad meshes against peers"). Not
#: for `combined` (its Laplacian start avoids those stalls), nor for tetrahedra (differenced
#: gradients: seconds for nothing on the benchmark meshes).
DEFAULT_JOINT = 5

Progress = Callable[[Dict[str, Any]], Optional[bool]]
CriterionSpec = Union[str, Sequence[Union[str, Tuple[str, float]]], None]


def measures() -> List[Dict[str, Any]]:
    """The quality measures of the core: dicts with name, kinds, higher_is_better, unit, description."""
    return [dict(m) for m in _core.measures()]


def criteria() -> List[Dict[str, Any]]:
    """The optimisation criteria of the core: dicts with name, kinds, dims, quasi_convex, description."""
    return [dict(c) for c in _core.criteria()]


@functools.lru_cache(maxsize=None)
def optimal_available() -> bool:
    """Whether this build can run ``method="optimal"`` (criteria present and the solver built in)."""
    if not _core.criteria():
        return False
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.6, 0.55]])
    tri = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]], dtype=np.int64)
    try:
        _core.Mesh(pts, [("triangle", tri)]).smooth(method="optimal", sweeps=1)
    except InvalidOptionError as exc:
        if "not available" in str(exc):
            return False
        raise
    return True


def default_method(kinds: Iterable[str], criterion: CriterionSpec = None) -> str:
    """The method a run uses when none is given, for a mesh whose smoothed cells are of ``kinds``.

    ``combined`` (:data:`DEFAULT_METHOD`) where optimal placement handles every kind and the
    build has it; smart Laplacian (:data:`FALLBACK_METHOD`) otherwise. A
    ``criterion`` asks for optimal placement, so it gets ``combined`` whatever the kinds (a
    kind the criterion does not apply to is then refused with a one-line error, not ignored).
    """
    if criterion is not None:
        return DEFAULT_METHOD
    kinds = set(kinds)
    if kinds and kinds <= OPTIMAL_KINDS and optimal_available():
        return DEFAULT_METHOD
    return FALLBACK_METHOD


def _suggest(name: str, known: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _check_options(method: str, measure: Optional[str], crit: Optional[List[Tuple[str, float]]],
                   sweeps: int, tol: float, only_below: Optional[float],
                   surface_tolerance: Optional[float] = None) -> None:
    if not isinstance(method, str):
        raise InvalidOptionError(f"method must be a name (one of {', '.join(METHODS)}), got {method!r}")
    if measure is not None and not isinstance(measure, str):
        raise InvalidOptionError(f"measure must be a name (`qcsmooth measures` lists them) or None, got {measure!r}")
    if method not in METHODS:
        raise InvalidOptionError(f"unknown method '{method}'{_suggest(method, METHODS)}; choose one of {', '.join(METHODS)}")
    if measure is not None:
        names = [m["name"] for m in _core.measures()]
        if measure not in names:
            raise InvalidOptionError(
                f"unknown measure '{measure}'{_suggest(measure, names)}; `qcsmooth measures` lists them"
            )
    if crit is not None:
        names = [c["name"] for c in _core.criteria()]
        for name, _ in crit:
            if name not in names:
                if not names:
                    raise InvalidOptionError(f"criterion '{name}' is not available: this build has no optimisation criteria")
                raise InvalidOptionError(
                    f"unknown criterion '{name}'{_suggest(name, names)}; `qcsmooth criteria` lists them"
                )
    if isinstance(sweeps, bool) or not isinstance(sweeps, (int, np.integer)) or not 1 <= sweeps <= MAX_SWEEPS:
        raise InvalidOptionError(f"sweeps must be an integer in [1, {MAX_SWEEPS}], got {sweeps!r}")
    if not _is_real(tol) or not np.isfinite(tol) or tol < 0:
        raise InvalidOptionError(f"tol must be a finite number >= 0, got {tol!r}")
    if only_below is not None and (not _is_real(only_below) or not np.isfinite(only_below)):
        raise InvalidOptionError(f"only_below must be a finite number, got {only_below!r}")
    # Options the method would ignore are refused (as on the command line).
    if crit is not None and method in ("laplace", "smart-laplace"):
        raise InvalidOptionError(f"criterion is used by the optimal and combined methods, not by {method} "
                                 "(its measure is `measure`)")
    if measure is not None and method == "optimal":
        raise InvalidOptionError("measure is used by smart-laplace, laplace (its report) and the Laplacian phase of "
                                 "combined, not by optimal (its criterion is `criterion`)")
    if only_below is not None and method == "laplace":
        raise InvalidOptionError("only_below is used by smart-laplace, optimal and combined, not by laplace "
                                 "(plain Laplacian smoothing has no quality threshold)")
    if surface_tolerance is not None and method in ("laplace", "smart-laplace"):
        raise InvalidOptionError(f"surface_tolerance is used by the optimal and combined methods, not by {method}")


def _is_real(x: Any) -> bool:
    """Whether ``x`` is a real number (int, float or numpy number; not a bool, a string or None)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


#: The largest seed: what the core's seed (64 bits, unsigned) holds.
MAX_SEED = 2**64 - 1


def check_seed(seed: Any) -> Optional[int]:
    """``seed`` (None: the default) as an int, or a one-line InvalidOptionError."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise InvalidOptionError(f"seed must be a whole number in [0, {MAX_SEED}], got {seed!r}")
    return int(seed)


def check_joint(joint: Any) -> Optional[int]:
    """``joint`` (the most joint steps of a run; None: the default) as an int or None, or a
    one-line InvalidOptionError."""
    if joint is None:
        return None
    if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) or not (0 <= joint <= MAX_JOINT):
        raise InvalidOptionError(f"joint must be a whole number in [0, {MAX_JOINT}], got {joint!r}")
    return int(joint)


def default_joint(method: str, kinds: Iterable[str], only_below: Optional[float] = None) -> int:
    """The joint steps of a run that asks for none: :data:`DEFAULT_JOINT` for ``optimal`` on a
    planar mesh (triangles, quads or both) without ``only_below``, 0 otherwise."""
    kinds = set(kinds)
    planar = bool(kinds) and kinds <= {"triangle", "quad"}
    return DEFAULT_JOINT if method == "optimal" and planar and only_below is None else 0


def _fixed_mask(fixed: Any, n: int) -> Optional[np.ndarray]:
    """``fixed`` (None, bool mask (n,) or vertex indices) as a bool mask, or None."""
    if fixed is None:
        return None
    arr = np.asarray(fixed)
    if arr.dtype == bool:
        if arr.shape != (n,):
            raise InvalidOptionError(f"a fixed mask must have shape ({n},), got {arr.shape}")
        return np.ascontiguousarray(arr)
    if arr.size == 0:
        return np.zeros(n, dtype=bool)
    if arr.dtype.kind not in "iu" or arr.ndim != 1:
        raise InvalidOptionError("fixed must be a bool mask (n,) or a 1-d array of vertex indices")
    if n > 2 and arr.shape == (n,) and np.all((arr == 0) | (arr == 1)) and np.any(arr == 0) and np.any(arr == 1):
        # Vertex indices would fix vertices 0 and 1 only, each many times over: a 0/1 array
        # of one entry per vertex (a 'fixed' point-data array) is a mask given as integers.
        raise InvalidOptionError(f"fixed is an integer array of 0s and 1s with one entry per vertex ({n}): pass a mask "
                                 "as bool (fixed.astype(bool)), or vertex indices")
    bad = arr[(arr < 0) | (arr >= n)]
    if bad.size:
        raise _core.IndexRangeError(f"fixed vertex {int(bad[0])} is out of range (the mesh has {n} vertices)")
    mask = np.zeros(n, dtype=bool)
    mask[arr] = True
    return mask


def _warn_diagnostics(diag: Dict[str, Any], cell_ids: Optional[np.ndarray] = None) -> None:
    def ids(lst: Sequence[int]) -> str:
        lst = [int(cell_ids[i]) if cell_ids is not None else int(i) for i in lst]
        shown = ", ".join(str(i) for i in lst[:10])
        return shown + (f" ... ({len(lst)} in all)" if len(lst) > 10 else "")

    for key, what in (("duplicates", "duplicate"), ("degenerate", "degenerate")):
        lst = list(diag.get(key, []))
        if lst:
            warnings.warn(
                f"{len(lst)} {what} cell(s): {ids(lst)}; they and their vertices are left alone",
                QcsmoothWarning,
                stacklevel=3,
            )
    inv = list(diag.get("inverted", []))
    if inv:
        warnings.warn(
            f"{len(inv)} inverted cell(s): {ids(inv)}; they and their vertices are left alone",
            QcsmoothWarning,
            stacklevel=3,
        )


def _used_mask(blocks: Blocks, n: int) -> np.ndarray:
    used = np.zeros(n, dtype=bool)
    for _, data in blocks:
        flat = data.ravel()
        flat = flat[(flat >= 0) & (flat < n)]  # the core reports out-of-range indices
        used[flat] = True
    return used


def _build(points: np.ndarray, blocks: Blocks, fixed: Optional[np.ndarray], allow_inverted: bool,
           regions: Optional[np.ndarray] = None) -> "_core.Mesh":
    if len(points) == 0:
        raise EmptyMeshError("empty mesh: no vertices")
    if not blocks or sum(len(d) for _, d in blocks) == 0:
        raise EmptyMeshError("empty mesh: no triangle, quad or tetra cells")
    # Vertices used by no cell have no star: keep them where they are.
    unused = ~_used_mask(blocks, len(points))
    if unused.any():
        fixed = unused if fixed is None else (fixed | unused)
    return _core.Mesh(points, blocks, fixed=fixed, allow_inverted=allow_inverted, regions=regions)


def _criterion_worst(points: np.ndarray, blocks: Blocks, crit: Optional[List[Tuple[str, float]]]) -> float:
    """The mesh's worst value of ``crit`` (None: the default criterion) in the criterion's
    reported unit, over the cells a run judges, as the core computes it when a run starts."""
    probe = _core.Mesh(points, blocks, fixed=np.ones(len(points), dtype=bool), allow_inverted=True)
    return float(dict(probe.smooth(method="optimal", criterion=crit, sweeps=1)).get("worst_before", float("nan")))


def _smooth_core(points: np.ndarray, blocks: Blocks, *, method: Optional[str], measure: Optional[str],
                 criterion: CriterionSpec, sweeps: int, tol: float, fixed: Optional[np.ndarray],
                 only_below: Optional[float], allow_inverted: bool, progress: Optional[Progress],
                 seed: Optional[int], cell_ids: Optional[np.ndarray],
                 boundary: str = "fixed",
                 surface_tolerance: Optional[float] = None,
                 threads: Optional[int] = None,
                 joint: Optional[int] = None,
                 regions: Optional[np.ndarray] = None) -> Tuple[np.ndarray, SmoothReport]:
    crit = parse_criterion(criterion)
    joint = check_joint(joint)
    seed = check_seed(seed)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                or not 1 <= threads <= MAX_THREADS):
        raise InvalidOptionError(
            f"threads must be a whole number in [1, {MAX_THREADS}] (or None: every core), got {threads!r}")
    if method is None:
        method = default_method((k for k, d in blocks if len(d)), crit)
    _check_options(method, measure, crit, sweeps, tol, only_below, surface_tolerance)
    if joint is None:
        joint = default_joint(method, (k for k, d in blocks if len(d)), only_below)
    if boundary not in ("fixed", "slide"):
        raise InvalidOptionError(f"unknown boundary '{boundary}' (known: fixed, slide)")
    if not isinstance(allow_inverted, (bool, np.bool_)):
        raise InvalidOptionError(f"allow_inverted must be True or False, got {allow_inverted!r}")
    if progress is not None and not callable(progress):
        raise InvalidOptionError(f"progress must be a callable (or None), got {progress!r}")
    if surface_tolerance is not None:
        if isinstance(surface_tolerance, bool) or not isinstance(surface_tolerance, (int, float, np.number)) \
                or not (0 < float(surface_tolerance) <= MAX_SURFACE_TOLERANCE):
            raise InvalidOptionError(
                f"surface_tolerance must be a number in (0, {MAX_SURFACE_TOLERANCE}], got {surface_tolerance!r}")
        if boundary != "slide":
            raise InvalidOptionError("surface_tolerance needs boundary='slide'")
        surface_tolerance = float(surface_tolerance)
    t0 = time.perf_counter()
    mesh = _build(points, blocks, fixed, allow_inverted, regions)
    diag = dict(mesh.diagnostics)
    _warn_diagnostics(diag, cell_ids)
    kwargs: Dict[str, Any] = dict(method=method, measure=measure, criterion=crit, sweeps=int(sweeps),
                                  tol=float(tol), only_below=only_below, progress=progress,
                                  boundary=boundary, surface_tolerance=surface_tolerance,
                                  threads=int(threads or 0), joint=int(joint))
    if seed is not None:
        kwargs["seed"] = seed
    raw = dict(mesh.smooth(**kwargs))
    new = mesh.points()
    moved_mask = np.any(new != points, axis=1)
    disp = float(np.sqrt(((new - points) ** 2).sum(axis=1)).max()) if len(points) else 0.0
    sweeps_out = [dict(s) for s in raw.get("sweeps", [])]
    worst_before = float(raw.get("worst_before", float("nan")))
    worst_after = float(sweeps_out[-1]["worst"]) if sweeps_out else worst_before
    if method == "combined" and sweeps_out and (str(raw.get("stop", "")) == "nothing-to-do" or only_below is not None):
        # The optimal stage may have found nothing to do (nothing left below the threshold
        # after the smart-Laplacian stage): then every sweep reported is a smart-Laplacian one,
        # whose worst is in the unit of the measure, not of the criterion.
        worst_after = _criterion_worst(new, blocks, crit)
    if cell_ids is not None:
        for key in ("duplicates", "degenerate", "inverted"):
            diag[key] = [int(cell_ids[i]) for i in diag.get(key, [])]
    report = SmoothReport(
        method=method,
        judged_by=str(raw.get("judged_by", "")),
        stop=str(raw.get("stop", "")),
        sweeps=sweeps_out,
        worst_before=worst_before,
        worst_after=worst_after,
        on_margin=[int(v) for v in raw.get("on_margin", [])],
        approximate=int(raw.get("approximate", 0)),
        domain=dict(raw["domain"]) if raw.get("domain") is not None else None,
        local=int(raw.get("local", 0)),
        joint=int(raw.get("joint", 0)),
        moved=int(moved_mask.sum()),
        max_displacement=disp,
        n_vertices=int(mesh.n_vertices),
        n_cells=int(mesh.n_cells),
        n_fixed=int(np.count_nonzero(mesh.fixed())),
        diagnostics=diag,
        seconds=time.perf_counter() - t0,
        criterion=[list(c) for c in crit] if crit else None,
        measure=measure,
    )
    return new, report


def smooth(
    points: Any,
    cells: Any,
    method: Optional[str] = None,
    measure: Optional[str] = None,
    criterion: CriterionSpec = None,
    sweeps: int = DEFAULT_SWEEPS,
    tol: float = DEFAULT_TOL,
    fixed: Any = None,
    only_below: Optional[float] = None,
    allow_inverted: bool = False,
    progress: Optional[Progress] = None,
    seed: Optional[int] = None,
    boundary: str = "slide",
    surface_tolerance: Optional[float] = None,
    threads: Optional[int] = None,
    joint: Optional[int] = None,
) -> Tuple[np.ndarray, SmoothReport]:
    """Smooths a triangle / quad / tetrahedral (or d-simplex) mesh; the domain never changes.

    Parameters
    ----------
    points : (n, 2|3) float
        Vertex coordinates. A planar mesh may be given with three coordinates in any plane; it
        is smoothed in that plane and returned in it.
    cells : dict {kind: (m, k) int} | list of (kind, (m, k) int) | (m, 3|4) int
        Cell blocks of kinds ``"triangle"``, ``"quad"``, ``"tetra"``. A single (m, 3) array means
        triangles; a single (m, 4) array means quads if the points are planar, else tetrahedra.
    method : {"laplace", "smart-laplace", "optimal", "combined"}, optional
        Default (None): :func:`default_method` of the mesh's kinds, ``combined`` for triangle,
        quad, mixed, tetrahedral and simplex meshes (the best worst element for its time on
        the benchmark meshes), and whenever a ``criterion`` is given. ``laplace`` moves each
        free vertex to the centroid of its neighbours; ``smart-laplace`` accepts such a move
        only if no element of the star inverts or gets worse (by ``measure``); ``optimal``
        puts each vertex where the worst element of its star is best (by ``criterion``), the
        global optimum of a quasi-convex program; ``combined`` runs smart Laplacian sweeps,
        then optimal placement on the worst stars.
    measure : str, optional
        Quality measure judged by ``smart-laplace`` (see :func:`measures`); default
        ``min-angle`` for planar meshes and ``min-dihedral`` for tetrahedra.
    criterion : str | list of (str, float), optional
        What ``optimal`` / ``combined`` optimise: ``"min-angle"``,
        ``"min-angle,max-aspect-ratio:0.5"`` (name:weight) or ``[("min-angle", 1.0), ...]``;
        see :func:`criteria`. Default ``min-angle`` for planar meshes, ``min-mean-ratio`` for
        tetrahedra and d-simplices.
    sweeps : int
        Maximum number of sweeps over the free vertices.
    tol : float
        Stop when no vertex moves by more than ``tol`` times its mean incident edge length.
    fixed : (n,) bool | (k,) int, optional
        Extra vertices that must not move, not even along the boundary: a bool mask or vertex
        indices (an integer array of 0s and 1s with one entry per vertex is refused as
        ambiguous: pass a mask as bool).
    only_below : float, optional
        Only smooth vertices whose star's worst quality is below this value (in the judged
        measure's unit, e.g. degrees).
    allow_inverted : bool
        Accept inverted input cells and leave them (and their vertices) alone instead of
        raising :class:`InvertedElementsError`.
    progress : callable(dict) -> bool | None, optional
        Called after each sweep with keys sweep, moved, visited, max_move, worst. Returning
        ``False`` abandons the run: :class:`StoppedError` is raised and nothing is returned.
        Ctrl-C raises ``KeyboardInterrupt`` the same way (checked between sweeps).
    seed : int, optional
        Seed of the randomised steps (the default is fixed, so runs are reproducible).
    boundary : {"slide", "fixed"}
        ``slide`` (the default): ``optimal`` and ``combined`` also move the boundary vertices on
        flat features (exact predicates): along their straight side (planar meshes), within
        their flat facet or along their straight feature edge (tetrahedra), to the optimum of
        their star restricted to it. The domain is unchanged; corners and fixed vertices never
        move. ``fixed``: every boundary vertex stays, bit for bit.
    surface_tolerance : float, optional
        Curved boundaries (with ``boundary="slide"``): a boundary vertex on a smooth curved
        part of the boundary (no two of its boundary faces more than 45° apart; sharper corners
        and ridges stay) may leave the input surface by at most this fraction of its local edge
        length, bounded by its quadric error about the planes of its input boundary faces (a
        convex constraint: the placement stays a global optimum). The area or volume then
        changes slightly; ``report.domain`` gives the change and the largest distance from the
        input surface. At most 0.5; default: curved boundaries stay.
    threads : int, optional
        Threads of the sweeps (default: one per core; at most 1024). The sweeps go colour by colour (no two
        vertices of a colour share a cell) and the output is the same, bit for bit, for any
        number of threads.
    joint : int, optional
        ``optimal`` / ``combined`` only: after the sweeps stop, up to this many joint steps,
        each batch followed by a new pass of at most 5 sweeps (at most ``sweeps``). A joint step moves the free
        interior vertices around
        the worst cells together (a smooth maximum of their cells' pieces, minimised by
        L-BFGS) and is kept only if the worst of the cells it changes gets better, every
        element valid. It lifts worst elements that depend on several vertices at their own
        stars' optimum, where one-vertex placements stall (structured quad grids). Default
        (None): :func:`default_joint`, 5 for ``optimal`` on triangle, quad and mixed meshes
        (without ``only_below``), 0 otherwise.

    Returns
    -------
    new_points : (n, 2|3) float
        Same shape as ``points``; vertices that did not move are bit-identical.
    report : SmoothReport

    Raises
    ------
    QcsmoothError
        (or a subclass) for bad meshes or options, with a one-line message.
    """
    pts = as_points(points)
    blocks = normalize_cells(cells, pts)
    mask = _fixed_mask(fixed, len(pts))
    return _smooth_core(pts, blocks, method=method, measure=measure, criterion=criterion, sweeps=sweeps,
                        tol=tol, fixed=mask, only_below=only_below, allow_inverted=allow_inverted,
                        progress=progress, seed=seed, cell_ids=None, boundary=boundary,
                        surface_tolerance=surface_tolerance, threads=threads, joint=joint)


def _quality_core(points: np.ndarray, blocks: Blocks, cell_ids: np.ndarray,
                  regions: Optional[np.ndarray] = None) -> QualityReport:
    mesh = _build(points, blocks, None, True, regions)
    kind_counts: Dict[str, int] = {}
    for k, d in blocks:
        if len(d):
            kind_counts[k] = kind_counts.get(k, 0) + len(d)
    kinds = list(kind_counts)
    present = set(kinds)
    validity = np.asarray(mesh.validity(), dtype=np.int8)
    values: Dict[str, np.ndarray] = {}
    info: Dict[str, Dict[str, Any]] = {}
    stats: Dict[str, MeasureStats] = {}
    for m in _core.measures():
        m = dict(m)
        if not present.intersection(m.get("kinds", [])):
            continue
        name = m["name"]
        v = np.asarray(mesh.quality(name), dtype=np.float64)
        values[name] = v
        info[name] = m
        stats[name] = MeasureStats.of(name, m, v, cell_ids)
    diag = dict(mesh.diagnostics)
    mapped = {k: [int(cell_ids[i]) for i in diag.get(k, [])] for k in ("inverted", "degenerate", "duplicates")}
    return QualityReport(
        n_vertices=int(mesh.n_vertices),
        n_cells=int(mesh.n_cells),
        dim=int(mesh.dim),
        input_dim=int(mesh.input_dim),
        kinds=kinds,
        cell_ids=cell_ids,
        validity=validity,
        values=values,
        info=info,
        stats=stats,
        inverted=mapped["inverted"],
        degenerate=mapped["degenerate"],
        duplicates=mapped["duplicates"],
        diagnostics=diag,
        kind_counts=kind_counts,
    )


def quality(points: Any, cells: Any) -> QualityReport:
    """Element quality of a mesh: every applicable measure per cell plus summary statistics.

    Parameters
    ----------
    points : (n, 2|3) float
    cells : dict {kind: (m, k) int} | list of (kind, (m, k) int) | (m, 3|4) int
        As for :func:`smooth`.

    Returns
    -------
    QualityReport
        ``report["min-angle"]`` is the (m,) array of that measure (NaN for invalid cells);
        ``report.stats["min-angle"]`` its min / max / mean / percentiles / worst ids;
        ``report.inverted`` and ``report.degenerate`` the invalid cells. Inverted input cells
        are reported, not refused.
    """
    pts = as_points(points)
    blocks = normalize_cells(cells, pts)
    n_cells = sum(len(d) for _, d in blocks)
    return _quality_core(pts, blocks, np.arange(n_cells, dtype=np.int64))


def _mesh_points(mesh: Any) -> np.ndarray:
    if not (hasattr(mesh, "points") and hasattr(mesh, "cells")):
        raise InvalidOptionError(f"expected a meshio.Mesh or a pyvista UnstructuredGrid / PolyData, got "
                                 f"{type(mesh).__name__} (read a file with qcsmooth.read_mesh)")
    return as_points(mesh.points)


def _smooth_split(pts: np.ndarray, split: Any, mask: np.ndarray, fixed: Any, tags_of: Any,
                  **kwargs: Any) -> Tuple[np.ndarray, SmoothReport]:
    """Smooths the split cells of a mesh: ``mask`` (the ``fixed`` point-data array), the
    vertices of carried cells and the user's ``fixed`` do not move; the facets where two
    regions meet (``tags_of``: the mesh's cell-data arrays, :func:`qcsmooth._cells.cell_regions`)
    are kept like the boundary."""
    feature = split.feature_vertices()
    bad = feature[(feature < 0) | (feature >= len(pts))]
    if bad.size:
        kinds = ", ".join(sorted({k for _, k, _ in split.carried}))
        raise _core.IndexRangeError(
            f"a {kinds} cell refers to vertex {int(bad[0])}, but the mesh has {len(pts)} vertices"
        )
    mask[feature] = True
    user = _fixed_mask(fixed, len(pts))
    if user is not None:
        mask |= user
    return _smooth_core(pts, split.blocks, fixed=mask, cell_ids=split.cell_ids,
                        regions=cell_regions(split, tags_of), **kwargs)


def smooth_mesh(
    mesh: Any,
    method: Optional[str] = None,
    measure: Optional[str] = None,
    criterion: CriterionSpec = None,
    sweeps: int = DEFAULT_SWEEPS,
    tol: float = DEFAULT_TOL,
    fixed: Any = None,
    only_below: Optional[float] = None,
    allow_inverted: bool = False,
    progress: Optional[Progress] = None,
    seed: Optional[int] = None,
    boundary: str = "slide",
    surface_tolerance: Optional[float] = None,
    threads: Optional[int] = None,
    joint: Optional[int] = None,
) -> Tuple[Any, SmoothReport]:
    """Smooths a :class:`meshio.Mesh`, or a ``pyvista.UnstructuredGrid`` / ``pyvista.PolyData``;
    returns a new mesh of the same type with the same cells and data.

    The triangle / quad cells (or, if present, the tetrahedra) are smoothed. Lower-dimensional
    cells (vertex and line cells, for pyvista also poly-vertex and poly-line cells; triangle and
    quad cells next to tetrahedra) are kept and their vertices fixed; any other cell type raises
    :class:`UnsupportedCellError`. Vertices with a nonzero entry in a point-data array named
    ``fixed`` do not move, nor do those in ``fixed`` (bool mask (n,) or vertex indices). Point
    data, cell data, field data and sets are carried over unchanged, as copies: the input mesh is
    not modified, and changing the result's arrays does not change it. Cell ids in the report count all cells of all blocks (for pyvista meshes, its
    cell ids). Other parameters as for :func:`smooth`.
    """
    return smooth_mesh_into(mesh, True, method=method, measure=measure, criterion=criterion, sweeps=sweeps,
                            tol=tol, fixed=fixed, only_below=only_below, allow_inverted=allow_inverted,
                            progress=progress, seed=seed, boundary=boundary,
                            surface_tolerance=surface_tolerance, threads=threads, joint=joint)


def smooth_mesh_into(mesh: Any, copy_data: bool, fixed: Any = None, **kwargs: Any) -> Tuple[Any, SmoothReport]:
    """:func:`smooth_mesh`; a meshio result shares the input's cells, data and sets unless
    ``copy_data`` (the CLI, which writes the result and drops the input, shares them: no copy
    of the cells of a large mesh)."""
    import inspect

    from .io import fixed_vertices

    # (the defaults of smooth_mesh for the options not given)
    bound = inspect.signature(smooth_mesh).bind(mesh, **kwargs)
    bound.apply_defaults()
    kwargs = {k: v for k, v in bound.arguments.items() if k not in ("mesh", "fixed")}
    if _pyvista.is_pyvista(mesh):
        _pyvista.check(mesh)
        pts = as_points(_pyvista.points(mesh))
        split = _pyvista.split(mesh)
        mask = fixed_vertices(_pyvista.PointDataView(mesh))
        new, report = _smooth_split(pts, split, mask, fixed, _pyvista.cell_array_of(mesh), **kwargs)
        return _pyvista.with_points(mesh, new), report

    pts = _mesh_points(mesh)
    split = split_blocks(mesh.cells)
    mask = fixed_vertices(mesh)
    new, report = _smooth_split(pts, split, mask, fixed, lambda name: meshio_cell_array(mesh, name), **kwargs)
    return with_points(mesh, new, copy_data), report


def with_points(mesh: Any, new: np.ndarray, copy_data: bool = True) -> Any:
    """A :class:`meshio.Mesh` like ``mesh`` with the points ``new``: cells, data and sets are
    copies (changing the result's arrays leaves ``mesh`` as it was), or with ``copy_data``
    false the same arrays."""
    import meshio

    def own(a: Any) -> Any:
        if not copy_data:
            return a
        return np.array(a, copy=True) if isinstance(a, np.ndarray) else copy.deepcopy(a)

    return meshio.Mesh(
        new,
        [meshio.CellBlock(b.type, own(np.asarray(b.data))) for b in mesh.cells],
        point_data={k: own(v) for k, v in mesh.point_data.items()},
        cell_data={k: [own(b) for b in v] for k, v in mesh.cell_data.items()},
        field_data={k: own(v) for k, v in mesh.field_data.items()},
        point_sets={k: own(v) for k, v in (getattr(mesh, "point_sets", {}) or {}).items()},
        cell_sets={k: [own(b) for b in v] for k, v in (getattr(mesh, "cell_sets", {}) or {}).items()},
    )


def quality_mesh(mesh: Any) -> QualityReport:
    """Element quality of a :class:`meshio.Mesh` or a ``pyvista.UnstructuredGrid`` /
    ``pyvista.PolyData`` (the cells :func:`smooth_mesh` would smooth).

    Cell ids in the report count all cells of all blocks (meshio / VTK order; for pyvista
    meshes, its cell ids).
    """
    if _pyvista.is_pyvista(mesh):
        _pyvista.check(mesh)
        pts = as_points(_pyvista.points(mesh))
        split = _pyvista.split(mesh)
        tags_of = _pyvista.cell_array_of(mesh)
    else:
        pts = _mesh_points(mesh)
        split = split_blocks(mesh.cells)
        tags_of = lambda name: meshio_cell_array(mesh, name)  # noqa: E731
    # (the vertex kinds count the interfaces between tagged regions as smooth_mesh does)
    return _quality_core(pts, split.blocks, split.cell_ids, cell_regions(split, tags_of))


__all__ = ["smooth", "quality", "smooth_mesh", "quality_mesh", "measures", "criteria", "default_method",
           "default_joint", "METHODS"]
_ = QcsmoothError  # re-exported by the package
