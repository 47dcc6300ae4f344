"""The command line: every subcommand end to end on small files."""

import io
import json

import meshio
import numpy as np
import pytest

import qcsmooth
from qcsmooth._api import optimal_available
from conftest import DATA, boundary_mask_square, grid_tri, signed_areas, tet_cube, tilt, untilt, write_mesh_file
from qcsmooth.report import corner_angles


def _has_min_angle():
    return optimal_available() and "min-angle" in [c["name"] for c in qcsmooth.criteria()]


def test_help_and_version(run_cli):
    rc, out, err = run_cli("--help")
    assert rc == 0 and "examples:" in out and "smooth" in out and "exit status" in out
    for cmd in ("smooth", "quality", "report", "criteria", "measures", "demo"):
        rc, out, _ = run_cli(cmd, "--help")
        assert rc == 0 and "examples:" in out, cmd
    rc, out, _ = run_cli("smooth", "--help")
    for flag in ("-m METHOD, --method METHOD", "--measure NAME", "-c SPEC, --criterion SPEC", "-s N, --sweeps N",
                 "--tol T", "--fixed ARRAY_OR_FILE", "--only-below X", "--allow-inverted", "--report PNG", "-q, --quiet"):
        assert flag in out, flag
    rc, out, _ = run_cli("--version")
    assert rc == 0 and out.startswith("qcsmooth ")


def test_no_command_is_a_usage_error(run_cli):
    rc, out, err = run_cli()
    assert rc == 2 and "usage" in err


def test_smooth_end_to_end(run_cli, tri_file, tmp_path):
    before_bytes = tri_file.read_bytes()
    out_path = tmp_path / "out.vtk"
    rc, out, err = run_cli("smooth", tri_file, out_path, "-m", "smart-laplace")
    assert rc == 0, err
    assert tri_file.read_bytes() == before_bytes  # the input is never modified
    assert "min-angle" in out and "->" in out and "inverted" in out and "wrote" in out
    src, res = meshio.read(tri_file), meshio.read(out_path)
    b = boundary_mask_square(src.points[:, :2])
    assert np.array_equal(res.points[b], src.points[b])
    assert np.any(res.points[~b] != src.points[~b])
    assert np.all(signed_areas(res.points[:, :2], res.cells[0].data) > 0)
    assert corner_angles(res.points, res.cells[0].data).min() >= corner_angles(src.points, src.cells[0].data).min()
    np.testing.assert_array_equal(res.point_data["temperature"], src.point_data["temperature"])
    np.testing.assert_array_equal(res.cell_data["material"][0], src.cell_data["material"][0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.vtk", "tri.vtk"]


def test_smooth_quiet_prints_nothing(run_cli, tri_file, tmp_path):
    rc, out, err = run_cli("smooth", tri_file, tmp_path / "o.vtu", "-q")
    assert rc == 0 and out == "" and err == ""
    assert (tmp_path / "o.vtu").is_file()


@pytest.mark.parametrize("ext", [".vtu", ".msh", ".mesh", ".off", ".inp"])
def test_output_format_follows_extension(run_cli, tri_file, tmp_path, ext):
    out = tmp_path / f"o{ext}"
    rc, _, err = run_cli("smooth", tri_file, out, "-q")
    assert rc == 0, err
    res = qcsmooth.read_mesh(out)
    ref = meshio.read(tri_file)
    assert len(res.points) == len(ref.points)
    (tb,) = [c for c in res.cells if c.type == "triangle"]
    np.testing.assert_array_equal(tb.data, ref.cells[0].data)


def test_tet_mesh_through_node_ele(run_cli, tmp_path):
    p, t = tet_cube(3, 0.25, seed=4)
    src = write_mesh_file(tmp_path / "cube.vtk", p, [("tetra", t)])
    rc, out, err = run_cli("smooth", src, tmp_path / "res.node", "-m", "smart-laplace")
    assert rc == 0, err
    assert (tmp_path / "res.node").is_file() and (tmp_path / "res.ele").is_file()
    res = qcsmooth.read_mesh(tmp_path / "res.ele")
    np.testing.assert_array_equal(res.cells[0].data, t)
    assert "res.node, " in out and "res.ele" in out


def test_smooth_is_deterministic(run_cli, tri_file, tmp_path):
    args = ["-m", "optimal", "-c", "min-angle"] if _has_min_angle() else ["-m", "smart-laplace"]
    for name in ("a.vtk", "b.vtk"):
        rc, _, err = run_cli("smooth", tri_file, tmp_path / name, "-q", *args)
        assert rc == 0, err
    assert (tmp_path / "a.vtk").read_bytes() == (tmp_path / "b.vtk").read_bytes()


def test_fixed_file_and_array(run_cli, tmp_path):
    pts, tri = grid_tri(6, 0.35, seed=12)
    interior = np.flatnonzero(~boundary_mask_square(pts))
    pins = np.zeros(len(pts), np.int32)
    pins[interior[3]] = 1
    fixed = np.zeros(len(pts))
    fixed[interior[7]] = 1
    src = write_mesh_file(tmp_path / "m.vtk", pts, [("triangle", tri)], point_data={"pins": pins, "fixed": fixed})
    ids = tmp_path / "ids.txt"
    ids.write_text(f"# pinned\n{interior[0]} {interior[1]}\n")
    rc, _, err = run_cli("smooth", src, tmp_path / "a.vtk", "--fixed", ids, "-q", "-m", "laplace")
    assert rc == 0, err
    res = meshio.read(tmp_path / "a.vtk")
    keep = interior[[0, 1, 7]]  # the file's vertices and the 'fixed' array
    assert np.array_equal(res.points[keep], meshio.read(src).points[keep])
    rc, _, err = run_cli("smooth", src, tmp_path / "b.vtk", "-f", "pins", "-q", "-m", "laplace")
    assert rc == 0, err
    res = meshio.read(tmp_path / "b.vtk")
    keep = interior[[3, 7]]
    assert np.array_equal(res.points[keep], meshio.read(src).points[keep])
    moved = np.setdiff1d(interior, keep)
    assert np.any(res.points[moved] != meshio.read(src).points[moved])


def test_smooth_with_report_figure(run_cli, tri_file, tmp_path):
    rc, out, err = run_cli("smooth", tri_file, tmp_path / "o.vtk", "--report", tmp_path / "cmp.png")
    assert rc == 0, err
    assert (tmp_path / "cmp.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp.png", "o.vtk", "tri.vtk"]


def test_quality_table_and_json(run_cli, tri_file):
    rc, out, err = run_cli("quality", tri_file)
    assert rc == 0, err
    for word in ("min-angle", "p5", "p50", "p95", "worst cells", "inverted: 0", "degenerate: 0"):
        assert word in out, word
    rc, out, err = run_cli("quality", tri_file, "--json")
    assert rc == 0, err
    data = json.loads(out)
    q = qcsmooth.quality_mesh(meshio.read(tri_file))
    assert data["n_cells"] == q.n_cells and data["n_inverted"] == 0
    ma = data["measures"]["min-angle"]
    assert ma["min"] == pytest.approx(q.stats["min-angle"].min)
    assert ma["worst"] == q.stats["min-angle"].worst
    assert {"p5", "p50", "p95", "mean", "max"} <= set(ma)


def test_quality_json_of_inverted_mesh(run_cli, data_file):
    rc, out, err = run_cli("quality", data_file("tangled_tri.vtk"), "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert data["n_inverted"] > 0 and len(data["inverted"]) == data["n_inverted"]


def test_report_one_and_two_meshes(run_cli, tri_file, tmp_path):
    rc, _, err = run_cli("report", tri_file, "-o", tmp_path / "one.png")
    assert rc == 0, err
    out = tmp_path / "s.vtk"
    assert run_cli("smooth", tri_file, out, "-q")[0] == 0
    rc, stdout, err = run_cli("report", tri_file, out, "-o", tmp_path / "two.png")
    assert rc == 0, err
    assert "->" in stdout
    for name in ("one.png", "two.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"


def test_report_tetra(run_cli, tmp_path):
    p, t = tet_cube(2, 0.2)
    src = write_mesh_file(tmp_path / "c.vtu", p, [("tetra", t)])
    rc, _, err = run_cli("report", src, "-o", tmp_path / "t.png", "-q")
    assert rc == 0, err
    assert (tmp_path / "t.png").stat().st_size > 1000


def test_criteria_and_measures(run_cli):
    rc, out, err = run_cli("criteria", "--json")
    assert rc == 0 and json.loads(out) == qcsmooth.criteria()
    rc, out, err = run_cli("criteria")
    assert rc == 0
    for c in qcsmooth.criteria():
        assert c["name"] in out
    if not qcsmooth.criteria():
        assert "no optimisation criteria" in out
    rc, out, err = run_cli("measures", "--json")
    assert rc == 0 and json.loads(out) == qcsmooth.measures()
    rc, out, _ = run_cli("measures")
    assert all(m["name"] in out for m in qcsmooth.measures())


def test_demo(run_cli, tmp_path):
    rc, out, err = run_cli("demo", "--out", tmp_path / "demo")
    assert rc == 0, err
    smoothed = meshio.read(tmp_path / "demo" / "smoothed.vtk")
    assert (tmp_path / "demo" / "before_after.png").read_bytes()[:4] == b"\x89PNG"
    src = qcsmooth.demo.perturbed_plate()
    tri = src.cells[0].data
    assert np.array_equal(smoothed.cells[0].data, tri)
    before, after = corner_angles(src.points, tri).min(), corner_angles(smoothed.points, tri).min()
    assert after > before + 5.0
    assert "->" in out and "min-angle" in out
    if optimal_available():
        assert "optimal placement" in out
    else:
        assert "falls back on smart-laplace" in out


def test_shipped_demo_mesh_matches_its_generator():
    from qcsmooth.demo import data_path, perturbed_plate

    gen = perturbed_plate()
    for path in (data_path(), DATA.parent.parent / "examples" / "perturbed_plate.vtk"):
        if not path.is_file():
            continue
        shipped = meshio.read(path)
        # The same points up to the rounding of numpy's trigonometry, which differs between
        # numpy releases by an ulp (2.4.6 against the release the file was written with).
        np.testing.assert_allclose(shipped.points, gen.points, rtol=0.0, atol=1e-12)
        np.testing.assert_array_equal(shipped.cells[0].data, gen.cells[0].data)
    # Poor, but valid: no inverted triangle.
    assert np.all(signed_areas(gen.points[:, :2], gen.cells[0].data) > 0)
    assert corner_angles(gen.points, gen.cells[0].data).min() < 5.0


def test_progress_bar_only_after_a_delay(monkeypatch):
    from rich.console import Console

    from qcsmooth.cli import commands

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=100)
    bar = commands._ProgressBar(console, total=3, enabled=True, label="optimal")
    bar({"sweep": 1, "moved": 5, "visited": 9, "max_move": 0.1, "worst": 20.0})
    assert bar.bar is None  # quick runs show nothing
    monkeypatch.setattr(commands, "PROGRESS_DELAY", 0.0)
    bar({"sweep": 2, "moved": 4, "visited": 9, "max_move": 0.1, "worst": 25.0})
    assert bar.bar is not None
    bar({"sweep": 3, "moved": 0, "visited": 9, "max_move": 0.0, "worst": 26.0})
    bar.close()
    assert "optimal" in buf.getvalue()
    off = commands._ProgressBar(console, total=3, enabled=False, label="x")
    assert off({"sweep": 1}) is None and off.bar is None


def test_margin_note_is_printed():
    from rich.console import Console

    from qcsmooth._reports import SmoothReport
    from qcsmooth.cli.commands import _print_summary

    pts, tri = grid_tri(3)
    q = qcsmooth.quality(pts, tri)
    rep = SmoothReport(method="optimal", judged_by="area", stop="converged", sweeps=[], worst_before=1.0,
                       worst_after=1.0, on_margin=[4, 7], approximate=0, moved=0, max_displacement=0.0,
                       n_vertices=len(pts), n_cells=len(tri), n_fixed=0, diagnostics={})
    console = Console(file=io.StringIO(), width=200)
    _print_summary(console, rep, q, q, "t")
    text = console.file.getvalue()
    assert "note: 2 vertices ended on the safety margin" in text and "4, 7" in text


def test_margin_note_on_quads_names_a_size_criterion(run_cli, data_file, tmp_path):
    # On quads min-angle can shrink an edge to the kernel margin (the corners of a quad with one
    # edge shrunk to a point are all good angles): the note names a mixture that keeps edges,
    # and that mixture ends with no vertex on the margin and no edge shrunk.
    src = data_file("quad_disk_perturbed.vtk")

    def edge_ratio(path):
        m = meshio.read(path)
        p, q = m.points[:, :2], m.cells_dict["quad"]
        e = np.linalg.norm(p[q] - p[np.roll(q, -1, axis=1)], axis=2)
        return (e.min(axis=1) / e.max(axis=1)).min()

    rc, out, err = run_cli("smooth", src, tmp_path / "a.vtk", "-m", "optimal")
    assert rc == 0, err
    text = " ".join(out.split())
    assert "ended on the safety margin" in text and "-c min-angle,min-width:0.5" in text, text
    assert edge_ratio(tmp_path / "a.vtk") < 0.01
    rc, out, err = run_cli("smooth", src, tmp_path / "b.vtk", "-m", "optimal", "-c", "min-angle,min-width:0.5")
    assert rc == 0, err
    assert "safety margin" not in out
    assert edge_ratio(tmp_path / "b.vtk") > 0.1


def test_mesh_in_the_xz_plane(run_cli, data_file, tmp_path):
    src = data_file("tri_5_xz.vtk")
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk", "-q")
    assert rc == 0, err
    a, b = meshio.read(src), meshio.read(tmp_path / "o.vtk")
    assert np.all(b.points[:, 1] == a.points[0, 1])  # stays in its plane, exactly
    assert np.any(b.points != a.points)


def test_small_tet_mesh_with_fixed_array(run_cli, data_file, tmp_path):
    src = data_file("tet_2_with_bound.vtk")
    rc, out, err = run_cli("smooth", src, tmp_path / "o.vtu")
    assert rc == 0, err
    a, b = meshio.read(src), meshio.read(tmp_path / "o.vtu")
    fixed = np.asarray(a.point_data["fixed"]).ravel() != 0
    assert np.array_equal(b.points[fixed], a.points[fixed].astype(np.float64))
    assert "min-dihedral" in out


SHARED_NAMES = ["bad_circle_tri.vtk", "equil_tri2.vtk", "halfCirc.vtk", "hole_scheme.vtk",
                "horse20x10_2_4.vtk", "hybrid_3quad_1tri.vtk", "square_quad_10_rand.vtk", "tangled_quad.vtk",
                "tangled_tri.vtk", "tet_2_with_bound.vtk", "tet_4_tangled.vtk", "tri_5_xz.vtk", "two_tets_shape.vtk"]


@pytest.mark.parametrize("name", SHARED_NAMES)
def test_shared_meshes(run_cli, shared_mesh, tmp_path, name):
    """Every mesh of the shared collection: quality, then smoothing (around inverted cells)."""
    src = shared_mesh(name)
    rc, out, err = run_cli("quality", src, "--json")
    assert rc == 0, err
    q = json.loads(out)
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk", "--allow-inverted", "-q")
    assert rc == 0, err
    a, b = meshio.read(src), meshio.read(tmp_path / "o.vtk")
    fixed = np.asarray(a.point_data["fixed"]).ravel() != 0
    assert np.array_equal(b.points[fixed], a.points[fixed].astype(np.float64))
    after = qcsmooth.quality_mesh(b)
    assert after.n_inverted <= q["n_inverted"]
    key = "min-dihedral" if "tetra" in after.kinds else "min-angle"
    if q["n_inverted"] == 0 and after.stats[key].count:
        assert after.stats[key].min >= q["measures"][key]["min"] - 1e-9


def test_tilted_plane_file_is_written_back_in_its_plane(run_cli, tmp_path):
    pts2, tri = grid_tri(6, 0.35, seed=14)
    src = write_mesh_file(tmp_path / "tilted.vtu", tilt(pts2), [("triangle", tri)])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtu", "-q")
    assert rc == 0, err
    res = meshio.read(tmp_path / "o.vtu").points
    np.testing.assert_allclose(res[:, 2], res[:, 0] + res[:, 1], rtol=0, atol=1e-12)
    flat = untilt(res)
    assert np.all(signed_areas(flat, tri) > 0)
    assert corner_angles(res, tri).min() > corner_angles(tilt(pts2), tri).min()


def test_quality_counts_vertices_by_boundary_feature(tmp_path):
    # A structured square: 4 corners, straight sides, interior; the counts come from exact
    # predicates and are in the JSON output.
    from qcsmooth.cli import main

    n = 6
    g = np.linspace(0.0, 1.0, n + 1)
    pts = np.array([[x, y, 0.0] for y in g for x in g])
    tris = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            tris += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    path = tmp_path / "square.vtk"
    meshio.write(path, meshio.Mesh(pts, [("triangle", np.array(tris))]))
    import contextlib

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["quality", str(path), "--json"]) == 0
    kinds = json.loads(buf.getvalue())["vertex_kinds"]
    assert kinds == {"interior": 25, "segment": 20, "facet": 0, "feature-edge": 0, "corner": 4}


def test_boundary_slide_keeps_the_domain_and_lifts_the_worst(tmp_path):
    # A square whose side vertices sit unevenly on the sides: sliding them along the sides
    # raises the minimum angle above what a fixed boundary allows, keeps every side vertex on
    # its side exactly (axis-aligned), leaves the corners and the area as they were.
    from qcsmooth.cli import main

    n = 8
    g = np.linspace(0.0, 1.0, n + 1)
    rng = np.random.default_rng(5)
    pts = []
    for y in g:
        for x in g:
            px, py = x, y
            if y in (0.0, 1.0) and 0 < x < 1:
                px = x + rng.uniform(-0.4, 0.4) / n
            if x in (0.0, 1.0) and 0 < y < 1:
                py = y + rng.uniform(-0.4, 0.4) / n
            pts.append([px, py, 0.0])
    pts = np.array(pts)
    tris = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            tris += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    tris = np.array(tris)
    src = tmp_path / "square.vtk"
    meshio.write(src, meshio.Mesh(pts, [("triangle", tris)]))
    worst = {}
    for mode in ("fixed", "slide"):
        out = tmp_path / f"{mode}.vtk"
        assert main(["smooth", str(src), str(out), "-m", "optimal", "--boundary", mode, "-q"]) == 0
        p = meshio.read(out).points
        worst[mode] = qcsmooth.quality(p[:, :2], tris).stats["min-angle"].min
        side_x = (np.isin(pts[:, 1], (0.0, 1.0)))
        side_y = (np.isin(pts[:, 0], (0.0, 1.0)))
        assert np.array_equal(p[side_x, 1], pts[side_x, 1]) and np.array_equal(p[side_y, 0], pts[side_y, 0])
        corners = side_x & side_y
        assert np.array_equal(p[corners], pts[corners])
        a = p[tris]
        area = 0.5 * np.cross(a[:, 1, :2] - a[:, 0, :2], a[:, 2, :2] - a[:, 0, :2]).sum()
        assert area == pytest.approx(1.0, abs=1e-13)
    assert worst["slide"] > worst["fixed"] + 0.5
    # Tetrahedral meshes slide their facet and feature-edge vertices: the cube's faces keep
    # their coordinate, its volume stays 1.
    tet = tmp_path / "cube.vtk"
    tp, tt = tet_cube(3)
    write_mesh_file(tet, tp, [("tetra", tt)])
    out = tmp_path / "o.vtk"
    assert main(["smooth", str(tet), str(out), "-m", "optimal", "--boundary", "slide", "-q"]) == 0
    q = meshio.read(out).points
    on_face = np.isin(tp, (0.0, 1.0))
    assert np.array_equal(q[on_face], tp[on_face])
    e = q[tt]
    vol = np.einsum("ij,ij->i", e[:, 1] - e[:, 0], np.cross(e[:, 2] - e[:, 0], e[:, 3] - e[:, 0])).sum() / 6
    assert vol == pytest.approx(1.0, abs=1e-13)



def test_option_values_in_exponent_notation_may_be_negative(tmp_path, run_cli):
    """argparse takes '-1e-3' for an option (it only knows '-1' and '-0.5' as numbers): the CLI
    passes such a value to the option before it. No star's worst is below -1e-3, so nothing
    moves; a negative --tol reaches its own check instead of 'expected one argument'."""
    p, t = grid_tri(6, 0.3)
    src = write_mesh_file(tmp_path / "in.vtk", p, [("triangle", t)])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk", "--only-below", "-1e-3", "-q")
    assert rc == 0, err
    assert np.array_equal(meshio.read(tmp_path / "o.vtk").points[:, :2], p)
    rc, _, err = run_cli("smooth", src, tmp_path / "o2.vtk", "--tol", "-1e-3", "-q")
    assert rc == 2 and "--tol" in err and "expected one argument" not in err, err
    rc, _, err = run_cli("smooth", src, tmp_path / "o3.vtk", "-s", "-2e0", "-q")
    assert rc == 2 and "not an integer" in err, err
