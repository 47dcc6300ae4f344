"""Bad input: a one-line ``qcsmooth: error: ...`` on stderr and exit status 1 (input) or 2
(usage), never a traceback; warnings for problems smoothing can live with; Ctrl-C gives 130
and leaves no output behind."""

import meshio
import numpy as np
import pytest

import qcsmooth
from conftest import boundary_mask_square, grid_tri, tet_cube, write_mesh_file


def _one_line_error(err, *words):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("qcsmooth: error: ")]
    assert len(errors) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w.lower() in errors[0].lower(), (w, errors[0])
    return errors[0]


def _files(d):
    return sorted(p.name for p in d.iterdir())


@pytest.fixture
def good(tmp_path):
    pts, tri = grid_tri(5, 0.3, seed=3)
    return write_mesh_file(tmp_path / "good.vtk", pts, [("triangle", tri)])


# ---------------------------------------------------------------- files


def test_missing_input(run_cli, tmp_path):
    rc, out, err = run_cli("smooth", tmp_path / "absent.vtk", tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, "no such file", "absent.vtk")
    assert _files(tmp_path) == []


def test_unreadable_input(run_cli, tmp_path):
    bad = tmp_path / "junk.vtk"
    bad.write_bytes(b"\x00\x01 definitely not a mesh")
    rc, _, err = run_cli("quality", bad)
    assert rc == 1
    _one_line_error(err, "cannot read", "junk.vtk")


def test_input_is_a_directory(run_cli, tmp_path):
    (tmp_path / "d.vtk").mkdir()
    rc, _, err = run_cli("quality", tmp_path / "d.vtk")
    assert rc == 1
    _one_line_error(err, "directory")


@pytest.mark.parametrize("name, text", [
    ("empty.node", ""),
    ("comments.node", "# nodes to come\n\n"),
    ("short.off", "OFF\n# counts to come\n"),
    ("short.ply", "ply\nformat ascii 1.0\nelement vertex 3\n"),
    ("short.mdpa", "Begin Nodes\n1 0.0 0.0 0.0\n"),
])
def test_empty_or_cut_short_input(tmp_path, name, text):
    """An empty file, or one that ends inside the header its reader looks for (meshio's OFF,
    PLY, TetGen and MDPA readers read empty lines forever there): a one-line error, promptly."""
    import subprocess
    import sys

    p = tmp_path / name
    p.write_text(text)
    if p.suffix == ".node":
        p.with_suffix(".ele").write_text("1 4 0\n1 1 2 3 4\n")
    proc = subprocess.run([sys.executable, "-m", "qcsmooth", "quality", str(p)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1, proc.stderr
    _one_line_error(proc.stderr, "cannot read", name)


@pytest.mark.parametrize("name, text", [("empty.stl", "solid empty\nendsolid empty\n"), ("empty.obj", "# nothing\n"),
                                        ("empty.inp", "*NODE\n")])
def test_input_without_vertices(run_cli, tmp_path, name, text):
    """A file meshio reads as no points at all is an empty mesh (exit 1), not a usage error."""
    p = tmp_path / name
    p.write_text(text)
    rc, _, err = run_cli("quality", p)
    assert rc == 1
    _one_line_error(err, "empty mesh", "no vertices")
    rc, _, err = run_cli("smooth", p, tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, "empty mesh")
    assert not (tmp_path / "o.vtk").exists()


def test_unknown_input_extension(run_cli, tmp_path):
    p = tmp_path / "mesh.foo"
    p.write_text("1 2 3")
    rc, _, err = run_cli("quality", p)
    assert rc == 1
    _one_line_error(err, "extension", ".foo")


def test_unknown_output_extension_is_a_usage_error(run_cli, good, tmp_path):
    rc, _, err = run_cli("smooth", good, tmp_path / "out.foo")
    assert rc == 2
    _one_line_error(err, ".foo")
    assert _files(tmp_path) == ["good.vtk"]


def test_output_directory_missing(run_cli, good, tmp_path):
    rc, _, err = run_cli("smooth", good, tmp_path / "no" / "out.vtk")
    assert rc == 1
    _one_line_error(err, "does not exist")


def test_output_must_not_overwrite_input(run_cli, good):
    data = good.read_bytes()
    rc, _, err = run_cli("smooth", good, good)
    assert rc == 2
    _one_line_error(err, "overwrite the input")
    assert good.read_bytes() == data


# ---------------------------------------------------------------- meshes


@pytest.mark.parametrize("kind, nodes", [("hexahedron", 8), ("triangle6", 6), ("wedge", 6)])
def test_unsupported_cell_types_are_named(run_cli, tmp_path, kind, nodes):
    pts = np.random.default_rng(0).random((nodes + 2, 3))
    src = write_mesh_file(tmp_path / "m.vtk", pts, [(kind, np.arange(nodes)[None, :])])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, kind)
    assert _files(tmp_path) == ["m.vtk"]


def test_cell_index_out_of_range(run_cli, tmp_path):
    pts, tri = grid_tri(3)
    tri = tri.copy()
    tri[2, 1] = len(pts) + 5
    src = write_mesh_file(tmp_path / "m.vtu", pts, [("triangle", tri)])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtu")
    assert rc == 1
    _one_line_error(err, str(len(pts) + 5))
    with pytest.raises(qcsmooth.IndexRangeError):
        qcsmooth.smooth(pts, tri)


def test_carried_cell_index_out_of_range(run_cli, tmp_path):
    pts, tri = grid_tri(3)
    src = write_mesh_file(tmp_path / "m.vtu", pts, [("triangle", tri), ("line", np.array([[0, 99]]))])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtu")
    assert rc == 1
    _one_line_error(err, "line", "99")


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates(run_cli, tmp_path, value):
    pts, tri = grid_tri(3)
    pts = pts.copy()
    pts[4, 1] = value
    src = write_mesh_file(tmp_path / "m.vtu", pts, [("triangle", tri)])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtu")
    assert rc == 1
    _one_line_error(err, "vertex 4")
    with pytest.raises(qcsmooth.NonFiniteError):
        qcsmooth.smooth(pts, tri)


def test_empty_meshes(run_cli, tmp_path):
    no_cells = write_mesh_file(tmp_path / "a.vtu", np.random.default_rng(1).random((4, 2)), [("triangle", np.zeros((0, 3), int))])
    rc, _, err = run_cli("smooth", no_cells, tmp_path / "o.vtu")
    assert rc == 1
    _one_line_error(err, "empty")
    lines_only = write_mesh_file(tmp_path / "b.vtu", np.random.default_rng(1).random((4, 2)), [("line", np.array([[0, 1], [1, 2]]))])
    rc, _, err = run_cli("quality", lines_only)
    assert rc == 1
    _one_line_error(err, "empty")
    with pytest.raises(qcsmooth.EmptyMeshError):
        qcsmooth.smooth(np.zeros((0, 2)), np.zeros((0, 3), int))


def test_duplicate_cells_warn_and_smoothing_proceeds(run_cli, tmp_path):
    pts, tri = grid_tri(5, 0.3, seed=4)
    dup = np.vstack([tri, tri[7:8]])
    src = write_mesh_file(tmp_path / "m.vtk", pts, [("triangle", dup)])
    rc, out, err = run_cli("smooth", src, tmp_path / "o.vtk", "-q", "-m", "smart-laplace")
    assert rc == 0, err
    assert "qcsmooth: warning: 1 duplicate cell(s): " + str(len(tri)) in err
    assert "Traceback" not in err
    res = meshio.read(tmp_path / "o.vtk")
    assert np.array_equal(res.points[tri[7]], pts_3d(pts)[tri[7]])  # the duplicated cell is left alone
    assert np.any(res.points != pts_3d(pts))


def pts_3d(p):
    return np.column_stack([p, np.zeros(len(p))])


def test_degenerate_cells_warn_and_smoothing_proceeds(run_cli, tmp_path):
    pts, tri = grid_tri(5, 0.0)
    pts = pts.copy()
    # Put an interior vertex on the segment between two neighbours: its cell(s) get zero area.
    a, b, c = tri[12]
    pts[c] = 0.5 * (pts[a] + pts[b])
    if boundary_mask_square(pts)[c]:
        pytest.skip("layout changed")
    src = write_mesh_file(tmp_path / "m.vtk", pts, [("triangle", tri)])
    rc, out, err = run_cli("smooth", src, tmp_path / "o.vtk", "--allow-inverted", "-q")
    assert "degenerate" in err and "qcsmooth: warning:" in err and "Traceback" not in err
    assert rc == 0, err


def test_non_manifold_edge(run_cli, tmp_path):
    pts = np.array([[0, 0], [1, 0], [0.5, 1], [0.5, -1], [1.5, 0.5]], float)
    tri = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])  # edge 0-1 in three triangles
    src = write_mesh_file(tmp_path / "m.vtk", pts, [("triangle", tri)])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, "non-manifold")


def test_non_manifold_face(run_cli, tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, 1], [0.2, 0.2, -1], [0.3, 0.3, 2]], float)
    tets = np.array([[0, 1, 2, 3], [0, 2, 1, 4], [0, 1, 2, 5]])  # face 0-1-2 in three tets
    src = write_mesh_file(tmp_path / "m.vtk", pts, [("tetra", tets)])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, "non-manifold")


def test_non_planar_surface(run_cli, tmp_path):
    pts, tri = grid_tri(4, 0.0)
    z = (pts[:, 0] - 0.5) ** 2 + (pts[:, 1] - 0.5) ** 2
    src = write_mesh_file(tmp_path / "m.vtk", np.column_stack([pts, z]), [("triangle", tri)])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, "planar")


def test_inverted_elements(run_cli, data_file, tmp_path):
    src = data_file("tangled_tri.vtk")
    before = src.read_bytes()
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, "inverted", "--allow-inverted")
    assert not (tmp_path / "o.vtk").exists()
    rc, out, err = run_cli("smooth", src, tmp_path / "o.vtk", "--allow-inverted")
    assert rc == 0, err
    assert "inverted" in err  # warned about
    q_in = qcsmooth.quality_mesh(meshio.read(src))
    res = meshio.read(tmp_path / "o.vtk")
    tri = res.cells[0].data
    for c in q_in.inverted:  # inverted cells and their vertices were not touched
        assert np.array_equal(res.points[tri[c]], meshio.read(src).points[tri[c]])
    assert qcsmooth.quality_mesh(res).n_inverted <= q_in.n_inverted
    assert src.read_bytes() == before


def test_bad_fixed_spec(run_cli, good, tmp_path):
    rc, _, err = run_cli("smooth", good, tmp_path / "o.vtk", "--fixed", "nothing")
    assert rc == 1
    _one_line_error(err, "--fixed")
    f = tmp_path / "ids.txt"
    f.write_text("99999\n")
    rc, _, err = run_cli("smooth", good, tmp_path / "o.vtk", "--fixed", f)
    assert rc == 1
    _one_line_error(err, "99999", "out of range")
    assert not (tmp_path / "o.vtk").exists()


# ---------------------------------------------------------------- options


@pytest.mark.parametrize("args, words", [
    (["-m", "fastest"], ["invalid choice"]),
    (["-s", "-1"], ["sweeps", ">= 1"]),
    (["-s", "0"], ["sweeps", ">= 1"]),
    (["-s", "many"], ["sweeps"]),
    (["-s", "1" + "0" * 21], ["sweeps"]),
    (["--threads", "100000"], ["threads", "1024"]),
    (["--threads", "1" + "0" * 25], ["threads"]),
    (["--tol", "abc"], ["tol"]),
    (["--tol", "nan"], ["tol"]),
    (["--only-below", "inf"], ["only-below"]),
    (["-m", "optimal", "-c", "min-angle:x"], ["weight"]),
    (["-m", "optimal", "-c", "min-angle:-2"], ["weight"]),
    (["-m", "optimal", "-c", "no-such-thing"], ["criterion"]),
    (["-m", "laplace", "-c", "min-angle"], ["--criterion"]),
    (["-m", "optimal", "--measure", "min-dihedral"], ["--measure", "-m optimal"]),
    (["--measure", "min-angel"], ["measure"]),
    (["--bogus"], ["unrecognized"]),
])
def test_bad_options_are_usage_errors(run_cli, good, tmp_path, args, words):
    rc, out, err = run_cli("smooth", good, tmp_path / "o.vtk", *args)
    assert rc == 2, err
    _one_line_error(err, *words)
    assert not (tmp_path / "o.vtk").exists()


def test_report_usage_errors(run_cli, good, tmp_path):
    rc, _, err = run_cli("report", good, good, good, "-o", tmp_path / "x.png")
    assert rc == 2
    _one_line_error(err, "one or two")
    rc, _, err = run_cli("report", good, "-o", tmp_path / "x.nofigure")
    assert rc == 2
    _one_line_error(err, "figure format")
    rc, _, err = run_cli("report", good)
    assert rc == 2
    _one_line_error(err, "-o")


def test_report_refuses_planar_against_tetra(run_cli, good, tmp_path):
    p, t = tet_cube(2)
    tets = write_mesh_file(tmp_path / "t.vtk", p, [("tetra", t)])
    rc, _, err = run_cli("report", good, tets, "-o", tmp_path / "x.png")
    assert rc == 1
    _one_line_error(err, "tetrahedral")
    assert not (tmp_path / "x.png").exists()


# ---------------------------------------------------------------- interrupts and internal errors


def test_ctrl_c_while_smoothing(run_cli, good, tmp_path, monkeypatch):
    from qcsmooth import _api

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(_api, "smooth_mesh_into", interrupted)
    rc, _, err = run_cli("smooth", good, tmp_path / "o.vtk", "--report", tmp_path / "r.png")
    assert rc == 130 and "interrupted" in err and "Traceback" not in err
    assert _files(tmp_path) == ["good.vtk"]


def test_ctrl_c_while_writing(run_cli, good, tmp_path, monkeypatch):
    def partial_then_interrupt(filename, mesh, file_format=None, **kw):
        with open(filename, "w") as fh:
            fh.write("# vtk DataFile Version 4.2\nhalf a mesh")
        raise KeyboardInterrupt

    monkeypatch.setattr(meshio, "write", partial_then_interrupt)
    data = good.read_bytes()
    rc, _, err = run_cli("smooth", good, tmp_path / "o.vtk")
    assert rc == 130
    assert _files(tmp_path) == ["good.vtk"]  # no output, no temporary file
    assert good.read_bytes() == data


def test_failure_while_writing_leaves_nothing(run_cli, good, tmp_path, monkeypatch):
    def partial_then_fail(filename, mesh, file_format=None, **kw):
        with open(filename, "w") as fh:
            fh.write("half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(meshio, "write", partial_then_fail)
    rc, _, err = run_cli("smooth", good, tmp_path / "o.vtk")
    assert rc == 1
    _one_line_error(err, "cannot write", "No space left")
    assert _files(tmp_path) == ["good.vtk"]


def test_internal_error_is_one_line(run_cli, good, monkeypatch):
    from qcsmooth import _api

    def bug(*a, **k):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(_api, "quality_mesh", bug)
    monkeypatch.delenv("QCSMOOTH_DEBUG", raising=False)
    rc, _, err = run_cli("quality", good)
    assert rc == 3 and "internal error" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def _signal_a_real_run(tmp_path, sig):
    """(exit status, stderr) of a long `qcsmooth smooth` process sent `sig` mid-run."""
    import os
    import subprocess
    import sys
    import time

    pts, tri = grid_tri(120, 0.15, seed=9)
    src = write_mesh_file(tmp_path / "big.vtu", pts, [("triangle", tri)])
    out = tmp_path / "out.vtu"
    proc = subprocess.Popen(
        [sys.executable, "-m", "qcsmooth", "smooth", str(src), str(out), "-m", "laplace",
         "-s", "1000000", "--tol", "0", "-q"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=dict(os.environ), text=True,
    )
    try:
        time.sleep(4.0)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err


def test_sigint_in_a_real_process(tmp_path):
    """Ctrl-C in the middle of a long run: exit status 130, nothing written, no temporaries."""
    import signal

    rc, err = _signal_a_real_run(tmp_path, signal.SIGINT)
    assert rc == 130, err
    assert "Traceback" not in err and "interrupted" in err
    assert _files(tmp_path) == ["big.vtu"]


def test_sigterm_in_a_real_process(tmp_path):
    """SIGTERM (kill, timeout, a batch scheduler) stops a run like Ctrl-C: exit status 143, one
    line, nothing written and no temporaries (the process died at once, status -15, leaving
    a write's temporary directory next to OUTPUT when it came during the write)."""
    import signal

    rc, err = _signal_a_real_run(tmp_path, signal.SIGTERM)
    assert rc == 143, err
    assert "Traceback" not in err and "terminated" in err and len(err.strip().splitlines()) == 1, err
    assert _files(tmp_path) == ["big.vtu"]



_PTS = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.6, 0.4]], float)
_TRI = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])


@pytest.mark.parametrize("kw, words", [
    (dict(method=5), ["method", "5"]),
    (dict(method="smart-laplace", measure=5), ["measure", "5"]),
    (dict(progress=5), ["progress", "callable"]),
    (dict(allow_inverted="no"), ["allow_inverted"]),
    (dict(method="laplace", criterion="max-edge"), ["criterion", "laplace"]),
    (dict(method="smart-laplace", criterion="min-angle"), ["criterion", "smart-laplace"]),
    (dict(method="optimal", measure="min-angle"), ["measure", "optimal"]),
    (dict(method="laplace", only_below=30.0), ["only_below", "laplace"]),
    (dict(method="smart-laplace", surface_tolerance=0.1, boundary="slide"), ["surface_tolerance", "smart-laplace"]),
])
def test_api_options_of_the_wrong_type_or_that_the_method_would_ignore_are_refused(kw, words):
    with pytest.raises(qcsmooth.InvalidOptionError) as e:
        qcsmooth.smooth(_PTS, _TRI, **kw)
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_api_entry_points_refuse_what_is_not_a_mesh_or_a_path(tmp_path):
    for f, args in [(qcsmooth.smooth_mesh, (5,)), (qcsmooth.quality_mesh, ("x.vtk",))]:
        with pytest.raises(qcsmooth.InvalidOptionError, match="meshio.Mesh"):
            f(*args)
    with pytest.raises(qcsmooth.MeshFileError, match="meshio.Mesh"):
        qcsmooth.write_mesh(tmp_path / "a.vtu", "notamesh")
    for bad in (123, None):
        with pytest.raises(qcsmooth.MeshFileError, match="file name"):
            qcsmooth.read_mesh(bad)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("scale, words", [(1e300, "coordinate beyond"), (2.0 ** -300, "spans only")])
def test_coordinates_out_of_range_are_refused_as_such(scale, words):
    """Coordinates beyond 1e100, or a mesh so small that its measures would underflow: one
    line, NonFiniteError (not an 'unsupported cells' error, nor NaN qualities)."""
    for f in (qcsmooth.smooth, lambda p, t: qcsmooth.quality(p, t)):
        with pytest.raises(qcsmooth.NonFiniteError) as e:
            f(_PTS * scale, _TRI)
        msg = str(e.value)
        assert msg.startswith("coordinates out of range: ") and words in msg and "\n" not in msg, msg
