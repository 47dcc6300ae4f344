"""Result types: :class:`QualityReport` (what the elements are) and :class:`SmoothReport`
(what a smoothing run did). Both convert to plain JSON-ready dicts with ``to_dict()``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

#: Number of worst element ids kept per measure.
N_WORST = 5
#: Percentiles reported per measure.
PERCENTILES = (5, 50, 95)


def _num(x: Any) -> Any:
    """A float for JSON: NaN and infinities become ``None``."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


@dataclass
class MeasureStats:
    """Summary of one quality measure over the cells it applies to.

    ``count`` cells had a value (invalid cells and kinds the measure does not apply to have NaN
    and are left out); ``worst`` lists up to five cell ids, worst first (lowest value when
    ``higher_is_better``, highest otherwise). All values are NaN when ``count`` is 0.
    """

    name: str
    unit: str
    higher_is_better: bool
    count: int
    min: float
    max: float
    mean: float
    p5: float
    p50: float
    p95: float
    worst: List[int]

    @property
    def worst_value(self) -> float:
        """The worst value (``min`` or ``max`` depending on ``higher_is_better``)."""
        return self.min if self.higher_is_better else self.max

    @classmethod
    def of(cls, name: str, info: Dict[str, Any], values: np.ndarray, cell_ids: np.ndarray) -> "MeasureStats":
        hib = bool(info.get("higher_is_better", True))
        finite = np.isfinite(values)
        n = int(finite.sum())
        if n == 0:
            nan = float("nan")
            return cls(name, str(info.get("unit", "")), hib, 0, nan, nan, nan, nan, nan, nan, [])
        v = values[finite]
        p5, p50, p95 = (float(x) for x in np.percentile(v, PERCENTILES))
        idx = np.flatnonzero(finite)
        # The N_WORST worst, ties in cell order (deterministic worst lists): every value up to
        # the N_WORST-th smallest key, then a stable sort of those few.
        key = v if hib else -v
        if key.size > N_WORST:
            cut = np.partition(key, N_WORST - 1)[N_WORST - 1]
            few = np.flatnonzero(key <= cut)
            order = few[np.argsort(key[few], kind="stable")][:N_WORST]
        else:
            order = np.argsort(key, kind="stable")
        worst = [int(cell_ids[idx[i]]) for i in order]
        return cls(name, str(info.get("unit", "")), hib, n, float(v.min()), float(v.max()), float(v.mean()), p5, p50, p95, worst)

    def to_dict(self) -> Dict[str, Any]:
        return {
            "unit": self.unit,
            "higher_is_better": self.higher_is_better,
            "count": self.count,
            "min": _num(self.min),
            "max": _num(self.max),
            "mean": _num(self.mean),
            "p5": _num(self.p5),
            "p50": _num(self.p50),
            "p95": _num(self.p95),
            "worst": list(self.worst),
        }


@dataclass
class QualityReport:
    """Element quality of a mesh.

    Attributes
    ----------
    values : dict name -> (n_cells,) float
        Every applicable measure per cell (NaN for invalid cells and inapplicable kinds).
    stats : dict name -> MeasureStats
        min / max / mean / 5th, 50th, 95th percentiles and worst cell ids per measure.
    info : dict name -> dict
        The measure's description from :func:`qcsmooth.measures` (unit, higher_is_better, ...).
    validity : (n_cells,) int8
        0 valid, 1 degenerate, 2 inverted (cell order as ``cell_ids``).
    cell_ids : (n_cells,) int
        The id of each row among the cells of the input (for meshio meshes, the index among
        all cells of all blocks, which is what VTK / ParaView call the cell id).
    inverted, degenerate, duplicates : list of int
        Cell ids (same numbering as ``cell_ids``).
    diagnostics : dict
        What the core found in the input; ``diagnostics["vertex_kinds"]`` counts the vertices
        by what the boundary looks like around them (exact predicates): interior, segment (on
        a straight side, 2D), facet (in a flat face, 3D), feature-edge (on a straight crease
        between two flat faces, 3D) and corner (every other boundary vertex).
    """

    n_vertices: int
    n_cells: int
    dim: int
    input_dim: int
    kinds: List[str]
    cell_ids: np.ndarray
    validity: np.ndarray
    values: Dict[str, np.ndarray]
    info: Dict[str, Dict[str, Any]]
    stats: Dict[str, MeasureStats]
    inverted: List[int] = field(default_factory=list)
    degenerate: List[int] = field(default_factory=list)
    duplicates: List[int] = field(default_factory=list)
    diagnostics: Dict[str, Any] = field(default_factory=dict)
    kind_counts: Dict[str, int] = field(default_factory=dict)

    @property
    def n_inverted(self) -> int:
        """Number of inverted cells."""
        return len(self.inverted)

    @property
    def n_degenerate(self) -> int:
        """Number of degenerate (zero-size) cells."""
        return len(self.degenerate)

    @property
    def measures(self) -> List[str]:
        """Names of the measures evaluated, in :func:`qcsmooth.measures` order."""
        return list(self.values)

    def __getitem__(self, name: str) -> np.ndarray:
        """The per-cell values of measure ``name``."""
        try:
            return self.values[name]
        except KeyError:
            raise KeyError(f"measure '{name}' not evaluated for this mesh (have: {', '.join(self.values)})") from None

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def to_dict(self) -> Dict[str, Any]:
        """A JSON-ready summary (no per-cell arrays)."""
        return {
            "n_vertices": self.n_vertices,
            "n_cells": self.n_cells,
            "dim": self.dim,
            "kinds": list(self.kinds),
            "kind_counts": dict(self.kind_counts),
            "vertex_kinds": dict(self.diagnostics.get("vertex_kinds", {})),
            "n_inverted": self.n_inverted,
            "n_degenerate": self.n_degenerate,
            "n_duplicates": len(self.duplicates),
            "inverted": list(self.inverted),
            "degenerate": list(self.degenerate),
            "duplicates": list(self.duplicates),
            "measures": {k: s.to_dict() for k, s in self.stats.items()},
        }


@dataclass
class SmoothReport:
    """What a smoothing run did.

    ``sweeps`` holds one dict per sweep (sweep, moved, visited, max_move, worst);
    ``worst_before`` / ``worst_after`` are the mesh's worst quality in the unit of
    ``judged_by`` (the measure or criterion the run optimised); ``on_margin`` lists vertices
    whose optimum sat on the safety margin inside their star's kernel; ``moved`` counts the
    vertices whose coordinates changed and ``max_displacement`` is the largest move in the
    input's length unit. ``domain`` (optimal and combined runs; None for the Laplacian
    methods) holds the area or volume before and after (``measure_before``,
    ``measure_after``), the number of boundary vertices a surface tolerance let leave the
    surface (``curved_vertices``) and the largest distance of one from its input boundary
    faces (``max_surface_distance`` in the input's unit, ``max_surface_distance_rel`` relative
    to its local edge length, the unit of the tolerance). Items are also reachable as
    ``report["stop"]``.
    """

    method: str
    judged_by: str
    stop: str
    sweeps: List[Dict[str, Any]]
    worst_before: float
    worst_after: float
    on_margin: List[int]
    approximate: int
    moved: int
    max_displacement: float
    n_vertices: int
    n_cells: int
    n_fixed: int
    diagnostics: Dict[str, Any]
    seconds: float = 0.0
    criterion: Optional[List[Any]] = None
    measure: Optional[str] = None
    domain: Optional[Dict[str, Any]] = None
    #: Placements made by a local method (a criterion that is not quasi-convex: ``max-angle``,
    #: ``min-dihedral``, ...): local improvements, never certified globally optimal.
    local: int = 0
    #: Accepted joint steps (``joint=``): moves of the free vertices around the worst cells
    #: together, each kept only if the worst of the cells it changed got better.
    joint: int = 0

    def __getitem__(self, key: str) -> Any:
        if key not in self.__dataclass_fields__:
            raise KeyError(key)
        return getattr(self, key)

    def keys(self) -> List[str]:
        return list(self.__dataclass_fields__)

    def to_dict(self) -> Dict[str, Any]:
        """A JSON-ready dict."""
        out: Dict[str, Any] = {}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            if isinstance(v, float):
                v = _num(v)
            elif k == "sweeps":
                v = [{kk: (_num(vv) if isinstance(vv, float) else vv) for kk, vv in s.items()} for s in v]
            out[k] = v
        return out
