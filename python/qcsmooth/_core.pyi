"""Type stubs of the compiled module ``qcsmooth._core`` (crates/qcsmooth-py)."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

class QcsmoothError(ValueError): ...
class EmptyMeshError(QcsmoothError): ...
class NonFiniteError(QcsmoothError): ...
class IndexRangeError(QcsmoothError): ...
class UnsupportedCellError(QcsmoothError): ...
class NotPlanarError(QcsmoothError): ...
class NonManifoldError(QcsmoothError): ...
class InvertedElementsError(QcsmoothError): ...
class InvalidOptionError(QcsmoothError): ...
class StoppedError(QcsmoothError): ...

class SweepStats(TypedDict):
    sweep: int
    moved: int
    visited: int
    max_move: float
    worst: float

class SmoothResult(TypedDict):
    sweeps: List[SweepStats]
    stop: str
    worst_before: float
    judged_by: str
    on_margin: List[int]
    approximate: int
    local: int
    joint: int

class Diagnostics(TypedDict):
    n_components: int
    reoriented_components: int
    reoriented_cells: int
    duplicates: List[int]
    degenerate: List[int]
    inverted: List[int]
    n_boundary_vertices: int

class MeasureInfo(TypedDict):
    name: str
    kinds: List[str]
    higher_is_better: bool
    unit: str
    description: str

class CriterionInfo(TypedDict):
    name: str
    kinds: List[str]
    dims: List[int]
    quasi_convex: bool
    liftable: bool
    size: bool
    unit: str
    description: str

class Mesh:
    """A validated triangle / quad (planar) or tetrahedral mesh.

    points: (n, 2) or (n, 3) float64; blocks: [(kind, (m, k) int64)], kinds "triangle",
    "quad", "tetra"; fixed: (n,) bool or None. Planar meshes given with three coordinates (any
    plane) are worked on in plane coordinates; non-planar surfaces raise NotPlanarError.
    """

    n_vertices: int
    n_cells: int
    dim: int
    input_dim: int
    kinds: List[str]
    diagnostics: Diagnostics
    def __init__(
        self,
        points: npt.NDArray[np.float64],
        blocks: Sequence[Tuple[str, npt.NDArray[np.int64]]],
        fixed: Optional[npt.NDArray[np.bool_]] = None,
        allow_inverted: bool = False,
        regions: Optional[npt.NDArray[np.uint32]] = None,
    ) -> None: ...
    def points(self) -> npt.NDArray[np.float64]:
        """(n, input_dim) coordinates in the input frame; unmoved vertices bit-identical."""
    def fixed(self) -> npt.NDArray[np.bool_]:
        """(n,) vertices that do not move (boundary, user-fixed, vertices of invalid cells)."""
    def held(self) -> npt.NDArray[np.bool_]:
        """(n,) vertices that never move, not even along a boundary feature."""
    def validity(self) -> npt.NDArray[np.int8]:
        """(n_cells,) 0 valid, 1 degenerate, 2 inverted (cell order = block order)."""
    def quality(self, measure: str) -> npt.NDArray[np.float64]:
        """(n_cells,) values of a measure; NaN for invalid cells and kinds it does not apply to."""
    def criterion_values(self, criterion: List[Tuple[str, float]]) -> npt.NDArray[np.float64]:
        """(n_cells,) weighted badness of a criterion mixture (lower is better; +inf if invalid)."""
    def place_vertex(
        self,
        v: int,
        criterion: List[Tuple[str, float]],
        solver: str = "lp-type",
        seed: int = ...,
    ) -> Dict[str, Any]:
        """Optimal placement of free vertex v (nothing moves): x, t, t_before, t_opt, x_opt,
        status, on_margin, verified, approximate, local, basis, basis_pieces, lambda,
        active_halfspaces, mu, pivots, moved_by. solver: "lp-type", "reference" or "descent"."""
    def smooth(
        self,
        method: str = "smart-laplace",
        measure: Optional[str] = None,
        criterion: Optional[List[Tuple[str, float]]] = None,
        sweeps: int = 20,
        tol: float = 1e-6,
        only_below: Optional[float] = None,
        seed: int = ...,
        progress: Optional[Callable[[SweepStats], Union[bool, None]]] = None,
        boundary: str = "fixed",
        surface_tolerance: Optional[float] = None,
        threads: int = 0,
        joint: int = 0,
    ) -> SmoothResult:
        """Smooths in place and returns the report. If the progress callback returns False
        (StoppedError), on Ctrl-C (KeyboardInterrupt) or any error, the coordinates are restored.
        threads: 0 for one per core; the output does not depend on it."""
    def smooth_partition(
        self,
        comm: Any,
        global_ids: np.ndarray,
        owned: np.ndarray,
        owned_cells: np.ndarray,
        cell_ids: np.ndarray,
        colours: np.ndarray,
        send: List[np.ndarray],
        recv: List[np.ndarray],
        method: str = "smart-laplace",
        measure: Optional[str] = None,
        criterion: Optional[List[Tuple[str, float]]] = None,
        sweeps: int = 20,
        tol: float = 1e-6,
        only_below: Optional[float] = None,
        seed: int = ...,
        progress: Optional[Callable[[SweepStats], Union[bool, None]]] = None,
        boundary: str = "fixed",
        surface_tolerance: Optional[float] = None,
        threads: int = 0,
        joint: int = 0,
    ) -> SmoothResult:
        """Smooths this mesh as one piece of a distributed mesh: comm has allreduce_max,
        allreduce_sum, allreduce_sum_f64, allgather_u64 and exchange(colour, rows); global_ids,
        owned, colours per local vertex, owned_cells and cell_ids (global, increasing) per
        local cell, send / recv per colour."""

def measures() -> List[MeasureInfo]: ...
def colour_vertices(n_vertices: int, blocks: List[Tuple[str, np.ndarray]],
                    global_ids: Optional[np.ndarray] = None) -> Tuple[np.ndarray, int]: ...
def colour_key(global_ids: np.ndarray) -> np.ndarray: ...
def criteria() -> List[CriterionInfo]: ...
