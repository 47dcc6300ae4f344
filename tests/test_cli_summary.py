"""The run summary of `qcsmooth smooth`: the text lines under the quality table and `--json`,
checked against the written output file."""

import json

import meshio
import numpy as np
import pytest

import qcsmooth
from conftest import boundary_mask_square, grid_tri, tet_cube, write_mesh_file
from qcsmooth._api import optimal_available

needs_optimal = pytest.mark.skipif(not optimal_available(), reason="this build has no optimal placement")

KEYS = {"input", "output", "written", "method", "criterion", "measure", "judged_by", "judged_kind", "unit",
        "higher_is_better", "worst_before", "worst_after", "sweeps", "stop", "seconds", "seconds_total",
        "vertices", "cells", "fixed", "moved", "max_displacement", "placements", "joint_steps", "on_margin", "domain",
        "sweep_log",
        "diagnostics", "quality"}
PLACEMENT_KEYS = {"solved", "global_certified", "approximate_or_local", "approximate", "quasi_convex", "lifted",
                  "on_margin", "local", "note"}


def _smooth_json(run_cli, src, dst, *opts):
    rc, out, err = run_cli("smooth", src, dst, "--json", *opts)
    assert rc == 0, err
    data = json.loads(out)  # stdout holds the JSON and nothing else
    assert set(data) == KEYS and set(data["placements"]) == PLACEMENT_KEYS
    return data, err


def _check_against_files(data, src, dst, measure):
    a, b = meshio.read(src), meshio.read(dst)
    qa, qb = qcsmooth.quality_mesh(a), qcsmooth.quality_mesh(b)
    s_a, s_b = qa.stats[measure], qb.stats[measure]
    worst = (lambda s: s.min) if s_a.higher_is_better else (lambda s: s.max)
    assert data["worst_before"] == pytest.approx(worst(s_a), rel=1e-12)
    assert data["worst_after"] == pytest.approx(worst(s_b), rel=1e-12)
    assert data["quality"]["before"]["measures"][measure]["min"] == pytest.approx(s_a.min, rel=1e-15)
    assert data["quality"]["after"]["measures"][measure]["min"] == pytest.approx(s_b.min, rel=1e-15)
    moved = np.any(a.points != b.points, axis=1)
    assert data["moved"] == int(moved.sum()) > 0
    assert data["max_displacement"] == pytest.approx(np.linalg.norm(b.points - a.points, axis=1).max(), rel=1e-12)
    assert data["vertices"] == len(a.points) and data["cells"] == sum(len(c.data) for c in a.cells)
    assert data["sweeps"] == len(data["sweep_log"]) >= 1
    assert data["worst_after"] == pytest.approx(data["sweep_log"][-1]["worst"], rel=1e-12)
    assert data["output"] == str(dst) and data["written"] == [str(dst)] and data["input"] == str(src)
    assert 0 <= data["seconds"] <= data["seconds_total"]


@pytest.fixture
def tri_src(tmp_path):
    pts, tri = grid_tri(6, 0.3, seed=41)
    return write_mesh_file(tmp_path / "tri.vtu", pts, [("triangle", tri)])


@pytest.fixture
def tet_src(tmp_path):
    pts, tet = tet_cube(3, 0.3, seed=42)
    return write_mesh_file(tmp_path / "tet.vtu", pts, [("tetra", tet)])


def test_json_smart_laplace(run_cli, tri_src, tmp_path):
    dst = tmp_path / "o.vtu"
    data, err = _smooth_json(run_cli, tri_src, dst, "-m", "smart-laplace", "-s", "5")
    assert err == ""
    assert data["method"] == "smart-laplace" and data["judged_by"] == "min-angle"
    assert data["judged_kind"] == "measure" and data["unit"] == "deg" and data["higher_is_better"] is True
    _check_against_files(data, tri_src, dst, "min-angle")
    p = data["placements"]
    assert p["solved"] == 0 and p["global_certified"] == 0 and p["approximate_or_local"] == 0
    assert "no optimal placements" in p["note"]
    pts = meshio.read(tri_src).points
    assert data["fixed"] == int(boundary_mask_square(pts[:, :2]).sum())


@needs_optimal
def test_json_optimal_counts_placements(run_cli, tri_src, tmp_path):
    dst = tmp_path / "o.vtu"
    data, _ = _smooth_json(run_cli, tri_src, dst, "-m", "optimal", "-c", "min-angle", "-s", "4")
    assert data["judged_by"] == "min-angle" and data["unit"] == "deg" and data["judged_kind"] == "criterion"
    assert data["criterion"] == [["min-angle", 1.0]]
    _check_against_files(data, tri_src, dst, "min-angle")
    p = data["placements"]
    assert p["solved"] == sum(s["visited"] for s in data["sweep_log"]) > 0
    assert p["quasi_convex"] is True
    assert p["global_certified"] + p["approximate_or_local"] == p["solved"]
    assert p["approximate_or_local"] == p["approximate"]
    assert data["worst_after"] > data["worst_before"]


@needs_optimal
def test_json_combined_tets_in_the_criterion_unit(run_cli, tet_src, tmp_path):
    dst = tmp_path / "o.vtu"
    data, _ = _smooth_json(run_cli, tet_src, dst, "-m", "combined", "-s", "4")
    assert data["judged_by"] == "min-mean-ratio" and data["unit"] == "ratio" and data["higher_is_better"] is True
    _check_against_files(data, tet_src, dst, "mean-ratio")
    p = data["placements"]
    # The core's report of combined does not separate its two stages: not counted, and said so.
    assert p["solved"] is None and p["global_certified"] is None and "does not" in p["note"]
    assert p["approximate_or_local"] == p["approximate"]


@needs_optimal
def test_combined_whose_optimal_stage_has_nothing_to_do(run_cli, tet_src, tmp_path):
    """--only-below below every star's worst mean ratio: only the smart-Laplacian stage reports
    sweeps (in degrees of dihedral angle); the worst after is still in the criterion's unit."""
    dst = tmp_path / "o.vtu"
    data, _ = _smooth_json(run_cli, tet_src, dst, "-m", "combined", "--only-below", "0.01")
    assert data["stop"] == "nothing-to-do" and data["sweeps"] >= 1
    b = qcsmooth.quality_mesh(meshio.read(dst))
    assert data["worst_after"] == pytest.approx(b.stats["mean-ratio"].min, rel=1e-12)
    assert data["worst_after"] == pytest.approx(data["worst_before"], rel=1e-12)
    assert data["placements"]["solved"] == 0 and data["placements"]["global_certified"] == 0


@needs_optimal
def test_combined_whose_smart_laplacian_stage_fixed_everything(run_cli, tmp_path):
    """--only-below that the smart-Laplacian stage meets: the optimal stage finds nothing
    below it (the run stops converged), and the worst after is the criterion's (the largest
    angle), not the last smart-Laplacian sweep's smallest angle."""
    pts, tri = grid_tri(8, 0.36, seed=3)
    src, dst = tmp_path / "m.vtk", tmp_path / "o.vtk"
    meshio.write(src, meshio.Mesh(pts, [("triangle", tri)]))
    data, _ = _smooth_json(run_cli, src, dst, "-m", "combined", "-c", "max-angle", "--only-below", "120")
    b = qcsmooth.quality_mesh(meshio.read(dst))
    assert data["judged_by"] == "max-angle" and data["higher_is_better"] is False
    assert data["worst_after"] == pytest.approx(b.stats["max-angle"].max, rel=1e-12)
    assert data["worst_after"] <= 120 < data["worst_before"]


@needs_optimal
def test_mixed_mesh_angle_criteria_report_their_badness(run_cli, tmp_path):
    """On a mixed triangle and quad mesh min-angle's worst is a badness (1 on the equilateral
    triangle and the square, lower is better), not degrees."""
    from conftest import grid_quad

    pts, quads = grid_quad(6, 0.2)
    tris = np.concatenate([quads[:6, [0, 1, 2]], quads[:6, [0, 2, 3]]])
    src, dst = tmp_path / "m.vtk", tmp_path / "o.vtk"
    meshio.write(src, meshio.Mesh(pts, [("triangle", tris), ("quad", quads[6:])]))
    data, _ = _smooth_json(run_cli, src, dst, "-m", "optimal", "-c", "min-angle", "-s", "3")
    assert data["unit"] == "" and data["higher_is_better"] is False and data["judged_kind"] == "badness"
    assert 1.0 <= data["worst_after"] <= data["worst_before"]


@needs_optimal
def test_json_mixture_and_non_quasi_convex(run_cli, tri_src, tmp_path):
    data, _ = _smooth_json(run_cli, tri_src, tmp_path / "a.vtu", "-m", "optimal", "-c",
                           "min-angle,max-aspect-ratio:0.5", "-s", "2")
    assert data["judged_kind"] == "mixture" and data["higher_is_better"] is False and data["unit"] == ""
    assert data["criterion"] == [["min-angle", 1.0], ["max-aspect-ratio", 0.5]]
    assert data["worst_after"] < data["worst_before"]
    assert data["placements"]["quasi_convex"] is True
    data, _ = _smooth_json(run_cli, tri_src, tmp_path / "b.vtu", "-m", "optimal", "-c", "max-angle", "-s", "2")
    p = data["placements"]
    # max-angle is not quasi-convex, and solved exactly by the lifting: no local placements.
    assert p["quasi_convex"] is False and p["lifted"] is True and p["solved"] > 0 and p["local"] == 0
    assert p["global_certified"] == p["solved"] - p["approximate"] and p["approximate_or_local"] == p["approximate"]
    assert data["higher_is_better"] is False and data["unit"] == "deg"
    assert data["worst_after"] == pytest.approx(
        qcsmooth.quality_mesh(meshio.read(tmp_path / "b.vtu")).stats["max-angle"].max, rel=1e-12)
    # Mixed with a criterion whose regions are not circles: the local method.
    data, _ = _smooth_json(run_cli, tri_src, tmp_path / "c.vtu", "-m", "optimal", "-c", "max-angle,min-inradius",
                           "-s", "2")
    p = data["placements"]
    assert p["quasi_convex"] is False and p["lifted"] is False
    assert p["global_certified"] == 0 and p["approximate_or_local"] == p["solved"] > 0


def test_text_summary_keeps_the_quality_table(run_cli, tri_src, tmp_path):
    dst = tmp_path / "o.vtu"
    rc, out, err = run_cli("smooth", tri_src, dst, "-m", "smart-laplace", "-s", "5")
    assert rc == 0, err
    for word in ("min-angle", "mean", "inverted", "degenerate", "->", "wrote"):
        assert word in out, word
    data, _ = _smooth_json(run_cli, tri_src, tmp_path / "j.vtu", "-m", "smart-laplace", "-s", "5")
    assert f"{data['moved']} of {data['vertices']} vertices moved ({data['fixed']} on the boundary or fixed)" in out
    assert f"worst min-angle: {data['worst_before']:.4g} -> {data['worst_after']:.4g} deg (higher is better)" in out
    assert f"smart-laplace: {data['sweeps']} sweeps ({data['stop']})" in out
    assert "placements: none" in out


@needs_optimal
def test_text_summary_of_optimal(run_cli, tri_src, tmp_path):
    rc, out, err = run_cli("smooth", tri_src, tmp_path / "o.vtu", "-m", "optimal", "-s", "3")
    assert rc == 0, err
    data, _ = _smooth_json(run_cli, tri_src, tmp_path / "j.vtu", "-m", "optimal", "-s", "3")
    p = data["placements"]
    assert (f"placements: {p['solved']} solved, {p['global_certified']} global optima with a certificate, "
            f"{p['approximate_or_local']} approximate or local") in out
    rc, out, err = run_cli("smooth", tri_src, tmp_path / "c.vtu", "-m", "combined", "-s", "3")
    assert rc == 0, err
    assert "approximate or local; the others not counted" in out


def test_json_warnings_go_to_stderr(run_cli, tmp_path):
    pts, tri = grid_tri(5, 0.3, seed=43)
    src = write_mesh_file(tmp_path / "dup.vtu", pts, [("triangle", np.vstack([tri, tri[2:3]]))])
    data, err = _smooth_json(run_cli, src, tmp_path / "o.vtu", "-s", "3")
    assert "warning" in err and "duplicate" in err
    assert data["diagnostics"]["duplicates"] == [len(tri)]
    data_q, _ = _smooth_json(run_cli, src, tmp_path / "q.vtu", "-s", "3", "-q")
    assert data_q["worst_after"] == data["worst_after"]


def test_json_errors_leave_stdout_empty(run_cli, tmp_path):
    rc, out, err = run_cli("smooth", tmp_path / "missing.vtk", tmp_path / "o.vtk", "--json")
    assert rc == 1 and out == "" and "no such file" in err


def test_help_mentions_json(run_cli):
    rc, out, _ = run_cli("smooth", "--help")
    assert rc == 0 and "--json" in out
