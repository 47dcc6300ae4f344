"""Figures and tables: the geometry behind the histograms against closed forms, and the
figures written for planar / tetrahedral meshes from synthetic quality data."""

import itertools
import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from conftest import grid_quad, grid_tri, tet_cube, tilt
from qcsmooth._reports import MeasureStats, QualityReport
from qcsmooth.report import (
    FigureInput,
    build_figure,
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


@pytest.mark.parametrize("ext", ["png", "pdf", "svg", "svgz", "eps", "ps"])
def test_figure_is_deterministic(tmp_path, ext):
    # The same bytes from two files of other names, a second apart (no date, file name or
    # random id in them).
    import time

    pts, tri = grid_tri(4, 0.3, seed=2)
    blocks = [("triangle", tri)]
    item = FigureInput("m", pts, blocks, _synthetic_quality(pts, blocks))
    plot_report([item], tmp_path / f"a.{ext}")
    if ext in ("eps", "ps"):
        time.sleep(1.1)
    plot_report([item], tmp_path / f"b.{ext}")
    assert (tmp_path / f"a.{ext}").read_bytes() == (tmp_path / f"b.{ext}").read_bytes()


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


# ---------------------------------------------------------------------------------------------
# What the figures show, inspected on the matplotlib objects (headless, Agg): the worst cells
# drawn are the worst ones computed here with numpy by other formulas, axes labelled, log scale.


def _oracle_min_dihedral(p, t):
    """Smallest dihedral angle (degrees) of each tet: at each edge, the angle between the other
    two vertices projected onto the plane orthogonal to the edge."""
    out = np.full(len(t), np.inf)
    for a, b in itertools.combinations(range(4), 2):
        c, d = [x for x in range(4) if x not in (a, b)]
        e = p[t[:, b]] - p[t[:, a]]
        e /= np.linalg.norm(e, axis=1)[:, None]
        u = p[t[:, c]] - p[t[:, a]]
        v = p[t[:, d]] - p[t[:, a]]
        u -= np.einsum("ij,ij->i", u, e)[:, None] * e
        v -= np.einsum("ij,ij->i", v, e)[:, None] * e
        cos = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        out = np.minimum(out, np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return out


def _oracle_min_angle(p, tri):
    """Smallest angle (degrees) of each triangle by the law of cosines on its edge lengths."""
    a = np.linalg.norm(p[tri[:, 1]] - p[tri[:, 2]], axis=1)
    b = np.linalg.norm(p[tri[:, 2]] - p[tri[:, 0]], axis=1)
    c = np.linalg.norm(p[tri[:, 0]] - p[tri[:, 1]], axis=1)
    angles = [np.arccos((y * y + z * z - x * x) / (2 * y * z)) for x, y, z in ((a, b, c), (b, c, a), (c, a, b))]
    return np.degrees(np.min(angles, axis=0))


def _worst_k(values):
    k = max(1, math.ceil(0.01 * len(values)))
    return np.argsort(values, kind="stable")[:k]


def _by_gid(ax, gid):
    return [c for c in ax.collections if c.get_gid() == gid]


def _real_item(label, points, kind, cells):
    import qcsmooth

    return FigureInput(label, points, [(kind, cells)], qcsmooth.quality(points, {kind: cells}))


def test_tetra_figure_shows_the_worst_tets_before_and_after():
    import matplotlib.pyplot as plt
    import qcsmooth
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    p, t = tet_cube(5, 0.3, seed=8)  # 750 tets: the worst 1% are 8
    new, _ = qcsmooth.smooth(p, t, method="smart-laplace")
    fig = build_figure([_real_item("before", p, "tetra", t), _real_item("after", new, "tetra", t)])
    try:
        fig.canvas.draw()
        worst = _worst_k(_oracle_min_dihedral(p, t))
        assert len(worst) == 8
        hist = [ax for ax in fig.axes if ax.get_xlabel() == "dihedral angle (°)"]
        assert len(hist) == 1 and hist[0].get_yscale() == "log" and "log" in hist[0].get_ylabel()
        cuts = sorted(ln.get_xdata()[0] for ln in hist[0].lines)
        expect = sorted([_oracle_min_dihedral(p, t)[worst].max(), np.sort(_oracle_min_dihedral(new, t))[7]])
        np.testing.assert_allclose(cuts, expect, atol=1e-9)
        panels = [ax for ax in fig.axes if ax.name == "3d"]
        assert len(panels) == 2
        near_expected = {i for i in range(len(t)) if set(t[i]) & set(t[worst].ravel())} - set(worst.tolist())
        edges = {tuple(sorted(e)) for i in near_expected for e in itertools.combinations(t[i], 2)}
        for ax in panels:
            assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x", "y", "z")
            (poly,) = _by_gid(ax, "worst-cells")
            assert isinstance(poly, Poly3DCollection)
            # The worst tets of the input, the same cells in both panels, four faces each.
            assert sorted(poly.cell_index.tolist()) == sorted(worst.tolist())
            assert len(poly.get_paths()) == 4 * len(worst)
            (lines,) = _by_gid(ax, "neighbourhood")
            assert set(lines.cell_index.tolist()) == near_expected
            assert len(lines.get_segments()) == len(edges)
        assert "worst" in panels[0].get_title() and "same" in panels[1].get_title()
        assert any("smallest dihedral" in ax.get_ylabel() for ax in fig.axes)  # the colour bar
    finally:
        plt.close(fig)


def test_planar_figure_outlines_the_worst_cells():
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgba

    pts, tri = grid_tri(15, 0.35, seed=13)  # 450 triangles: the worst 1% are 5
    good, _ = grid_tri(15, 0.1, seed=14)
    fig = build_figure([_real_item("before", pts, "triangle", tri), _real_item("after", good, "triangle", tri)])
    try:
        fig.canvas.draw()
        meshes = [ax for ax in fig.axes if _by_gid(ax, "worst-cells")]
        assert len(meshes) == 2
        for ax, p in zip(meshes, (pts, good)):
            (outline,) = _by_gid(ax, "worst-cells")
            worst = _worst_k(_oracle_min_angle(p, tri))
            assert len(worst) == 5
            assert outline.cell_index.tolist() == worst.tolist()
            assert len(outline.get_paths()) == 5
            for path, cell in zip(outline.get_paths(), worst):  # the outlines are those triangles
                np.testing.assert_allclose(path.vertices[:3], p[tri[cell]], atol=1e-12)
            assert np.allclose(outline.get_edgecolor()[0], to_rgba("red"))
            assert (ax.get_xlabel(), ax.get_ylabel()) == ("x", "y") and "worst 1%" in ax.get_title()
        (hist,) = [ax for ax in fig.axes if ax.get_xlabel() == "smallest angle of the element (°)"]
        assert hist.get_ylabel() == "elements"
        cuts = sorted(ln.get_xdata()[0] for ln in hist.lines)
        expect = sorted(_oracle_min_angle(p, tri)[_worst_k(_oracle_min_angle(p, tri))].max() for p in (pts, good))
        np.testing.assert_allclose(cuts, expect, atol=1e-9)
    finally:
        plt.close(fig)


def test_worst_cells_puts_invalid_cells_first():
    v = np.array([5.0, np.nan, 1.0, 3.0] + [50.0] * 196)
    from qcsmooth.report import worst_cells

    assert worst_cells(v).tolist() == [1, 2]  # ceil(1% of 200) = 2: the invalid cell, then the smallest
    assert worst_cells(-v, higher_is_better=False).tolist() == [1, 2]
    assert worst_cells(np.zeros(0)).tolist() == []


def test_tetra_figure_of_a_mesh_without_a_valid_tet_warns_nothing(tmp_path, run_cli):
    """A tetrahedral mesh whose tets are all flat: the dihedral histogram has nothing to show,
    and its log scale made matplotlib print a raw UserWarning (with its source line) under
    `qcsmooth report`; the figure is drawn with a linear scale, silently."""
    import warnings

    p, t = tet_cube(2)
    p = p.copy()
    p[:, 2] = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plot_report([_real_item("flat", p, "tetra", t)], tmp_path / "f.png")
    _check_png(tmp_path / "f.png")
    import meshio

    meshio.write(tmp_path / "flat.vtk", meshio.Mesh(p, [("tetra", t)]))
    rc, _, err = run_cli("report", tmp_path / "flat.vtk", "-o", tmp_path / "g.png")
    assert rc == 0 and err == "", err
