"""Figures and tables: the geometry behind the histograms against closed forms, and the
figures written for planar / tetrahedral meshes from synthetic quality data."""

import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from conftest import grid_quad, grid_tri, tet_cube, tilt
from qcsmooth._reports import MeasureStats, QualityReport
from qcsmooth.report import (
    FigureInput,
    corner_angles,
    dihedral_angles,
    key_measures,
    plane_coords,
    plot_report,
    quality_table,
)


def test_corner_angles_closed_forms():
    eq = np.array([[0, 0], [1, 0], [0.5, math.sqrt(3) / 2]])
    np.testing.assert_allclose(corner_angles(eq, np.array([[0, 1, 2]])), [[60, 60, 60]], atol=1e-12)
    right = np.array([[0, 0], [1, 0], [0, 1]])
    np.testing.assert_allclose(corner_angles(right, np.array([[0, 1, 2]])), [[90, 45, 45]], atol=1e-12)
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]])
    np.testing.assert_allclose(corner_angles(sq, np.array([[0, 1, 2, 3]])), [[90] * 4], atol=1e-12)


def test_corner_angles_sum_to_polygon_total():
    pts, tri = grid_tri(5, 0.3, seed=7)
    np.testing.assert_allclose(corner_angles(pts, tri).sum(axis=1), 180.0, atol=1e-9)
    pts, quad = grid_quad(4, 0.15, seed=8)
    np.testing.assert_allclose(corner_angles(pts, quad).sum(axis=1), 360.0, atol=1e-9)


def test_corner_angles_do_not_depend_on_the_plane():
    pts, tri = grid_tri(4, 0.3, seed=9)
    tilted = tilt(pts)  # isometric copy in the plane z = x + y
    np.testing.assert_allclose(tilted[:, 2], tilted[:, 0] + tilted[:, 1], atol=1e-12)
    np.testing.assert_allclose(corner_angles(tilted, tri), corner_angles(pts, tri), atol=1e-9)


def test_plane_coords_is_an_isometry():
    pts, tri = grid_tri(4, 0.3, seed=10)
    tilted = np.column_stack([pts, pts[:, 0] + pts[:, 1]])
    q = plane_coords(tilted)
    d3 = np.linalg.norm(tilted[:, None] - tilted[None], axis=-1)
    d2 = np.linalg.norm(q[:, None] - q[None], axis=-1)
    np.testing.assert_allclose(d2, d3, atol=1e-12)
    flat = np.column_stack([pts, np.full(len(pts), -5.0)])
    np.testing.assert_array_equal(plane_coords(flat), pts)  # constant axis dropped exactly


def test_dihedral_angles_closed_forms():
    reg = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    np.testing.assert_allclose(dihedral_angles(reg, np.array([[0, 1, 2, 3]])), math.degrees(math.acos(1 / 3)), atol=1e-9)
    corner = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    d = dihedral_angles(corner, np.array([[0, 1, 2, 3]]))[0]
    # Edges 0-1, 0-2, 0-3 meet the coordinate planes at right angles; the other three are
    # between a coordinate plane and the face x + y + z = 1.
    np.testing.assert_allclose(d[:3], 90.0, atol=1e-9)
    np.testing.assert_allclose(d[3:], math.degrees(math.acos(1 / math.sqrt(3))), atol=1e-9)


def _synthetic_quality(points, blocks, dihedral=False):
    """A QualityReport built from numpy geometry only (no compiled core)."""
    if dihedral:
        tets = np.concatenate([d for _, d in blocks])
        ang = dihedral_angles(points, tets)
        values = {"min-dihedral": ang.min(axis=1), "max-dihedral": ang.max(axis=1)}
    else:
        mins = np.concatenate([corner_angles(points, d).min(axis=1) for _, d in blocks])
        maxs = np.concatenate([corner_angles(points, d).max(axis=1) for _, d in blocks])
        values = {"min-angle": mins, "max-angle": maxs}
    n = len(next(iter(values.values())))
    ids = np.arange(n)
    info = {k: {"name": k, "unit": "deg", "higher_is_better": k.startswith("min"), "kinds": []} for k in values}
    stats = {k: MeasureStats.of(k, info[k], v, ids) for k, v in values.items()}
    kinds = ["tetra"] if dihedral else sorted({k for k, _ in blocks})
    return QualityReport(n_vertices=len(points), n_cells=n, dim=3 if dihedral else 2, input_dim=points.shape[1],
                         kinds=kinds, cell_ids=ids, validity=np.zeros(n, np.int8), values=values, info=info,
                         stats=stats)


def _check_png(path, min_size=(300, 300)):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[0] >= min_size[0] and img.shape[1] >= min_size[1]
    assert img[..., :3].std() > 0.05  # not a blank canvas


def test_planar_figure_single_and_pair(tmp_path):
    pts, tri = grid_tri(6, 0.35, seed=1)
    blocks = [("triangle", tri)]
    before = FigureInput("before", pts, blocks, _synthetic_quality(pts, blocks))
    plot_report([before], tmp_path / "one.png")
    _check_png(tmp_path / "one.png")
    pts2, _ = grid_tri(6, 0.05, seed=1)
    after = FigureInput("after", pts2, blocks, _synthetic_quality(pts2, blocks))
    plot_report([before, after], tmp_path / "two.png")
    _check_png(tmp_path / "two.png")


def test_mixed_and_tilted_planar_figure(tmp_path):
    pts, quad = grid_quad(4, 0.2, seed=3)
    tilted = np.column_stack([pts, pts[:, 0] + pts[:, 1]])
    blocks = [("quad", quad[1:]), ("triangle", np.array([[quad[0][0], quad[0][1], quad[0][2]]]))]
    item = FigureInput("tilted", tilted, blocks, _synthetic_quality(tilted, blocks))
    plot_report([item], tmp_path / "q.svg")
    assert (tmp_path / "q.svg").read_text().lstrip().startswith("<?xml")


def test_tetra_figure(tmp_path):
    p, t = tet_cube(2, 0.2)
    blocks = [("tetra", t)]
    q = _synthetic_quality(p, blocks, dihedral=True)
    plot_report([FigureInput("cube", p, blocks, q), FigureInput("again", p, blocks, q)], tmp_path / "t.png")
    _check_png(tmp_path / "t.png")


def test_figure_is_deterministic(tmp_path):
    pts, tri = grid_tri(4, 0.3, seed=2)
    blocks = [("triangle", tri)]
    item = FigureInput("m", pts, blocks, _synthetic_quality(pts, blocks))
    plot_report([item], tmp_path / "a.png")
    plot_report([item], tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_quality_table_marks_before_and_after():
    from rich.console import Console

    pts, tri = grid_tri(5, 0.35, seed=4)
    good, _ = grid_tri(5, 0.0, seed=4)
    blocks = [("triangle", tri)]
    before, after = _synthetic_quality(pts, blocks), _synthetic_quality(good, blocks)
    assert key_measures(before) == ["min-angle", "max-angle"]
    console = Console(width=120, record=True, color_system=None)
    console.print(quality_table(before, after))
    text = console.export_text()
    s = before.stats["min-angle"]
    assert f"{s.min:.2f} -> 45.00" in text  # the unperturbed grid has 45-degree corners
    assert "inverted" in text and "0 -> 0" in text


def test_measure_stats_against_numpy():
    rng = np.random.default_rng(0)
    v = rng.random(101) * 60
    v[[3, 50]] = np.nan
    ids = np.arange(101) + 1000
    s = MeasureStats.of("min-angle", {"unit": "deg", "higher_is_better": True}, v, ids)
    f = v[np.isfinite(v)]
    assert s.count == 99
    assert (s.min, s.max, s.mean) == (f.min(), f.max(), pytest.approx(f.mean()))
    np.testing.assert_allclose([s.p5, s.p50, s.p95], np.percentile(f, [5, 50, 95]))
    order = np.argsort(np.where(np.isfinite(v), v, np.inf))[:5]
    assert s.worst == (order + 1000).tolist()
    s2 = MeasureStats.of("max-angle", {"unit": "deg", "higher_is_better": False}, v, ids)
    order = np.argsort(np.where(np.isfinite(v), -v, np.inf))[:5]
    assert s2.worst == (order + 1000).tolist()
    empty = MeasureStats.of("x", {}, np.full(3, np.nan), np.arange(3))
    assert empty.count == 0 and math.isnan(empty.min) and empty.worst == []
