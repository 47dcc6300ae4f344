"""meshio I/O: one-line read errors, atomic writes, format round trips, fixed vertices."""

import codecs
import os
import warnings
from pathlib import Path

import meshio
import numpy as np
import pytest

from conftest import grid_tri, tet_cube, write_mesh_file
from qcsmooth import IndexRangeError, MeshFileError, QcsmoothWarning, UnknownFormatError
from qcsmooth.io import (
    companion_files,
    fixed_vertices,
    known_extensions,
    output_format,
    read_index_file,
    read_mesh,
    write_mesh,
)


def _tri_mesh(with_data=True):
    pts, tri = grid_tri(3, 0.2, seed=5)
    pts3 = np.column_stack([pts, np.zeros(len(pts))])
    pd = {"T": np.linspace(0.0, 1.0, len(pts))} if with_data else {}
    cd = {"mat": [(np.arange(len(tri)) % 4).astype(np.int32)]} if with_data else {}
    return meshio.Mesh(pts3, [("triangle", tri)], point_data=pd, cell_data=cd)


def _leftovers(directory: Path, keep=()):
    return sorted(p.name for p in directory.iterdir() if p.name not in keep)


# ---------------------------------------------------------------- reading


def test_missing_file(tmp_path):
    with pytest.raises(MeshFileError, match="no such file"):
        read_mesh(tmp_path / "nope.vtk")


def test_directory_is_not_a_mesh(tmp_path):
    (tmp_path / "d.vtk").mkdir()
    with pytest.raises(MeshFileError, match="directory"):
        read_mesh(tmp_path / "d.vtk")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root reads any file")
def test_unreadable_file(tmp_path):
    p = write_mesh_file(tmp_path / "m.vtk", *grid_tri(2)[:1], [("triangle", grid_tri(2)[1])])
    p.chmod(0)
    try:
        with pytest.raises(MeshFileError, match="permission"):
            read_mesh(p)
    finally:
        p.chmod(0o644)


def test_unknown_extension_lists_known_ones(tmp_path):
    p = tmp_path / "mesh.xyz123"
    p.write_text("whatever")
    with pytest.raises(UnknownFormatError) as e:
        read_mesh(p)
    msg = str(e.value)
    assert "\n" not in msg and ".vtk" in msg and ".xyz123" in msg


def test_garbage_content_is_a_one_line_error(tmp_path):
    p = tmp_path / "bad.vtk"
    p.write_bytes(b"this is not a vtk file\n\x00\x01\x02\n")
    with pytest.raises(MeshFileError) as e:
        read_mesh(p)
    assert "\n" not in str(e.value) and "bad.vtk" in str(e.value)


def test_truncated_file_is_a_one_line_error(tmp_path):
    good = tmp_path / "good.vtk"
    meshio.write(str(good), _tri_mesh(), binary=False)
    bad = tmp_path / "cut.vtk"
    bad.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    with pytest.raises(MeshFileError):
        read_mesh(bad)


def test_node_without_ele(tmp_path):
    p = tmp_path / "m.node"
    p.write_text("3 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n")
    with pytest.raises(MeshFileError, match=r"m\.ele"):
        read_mesh(p)


# ---------------------------------------------------------------- writing


def test_output_format_from_extension():
    assert output_format("a.vtk") == "vtk"
    assert output_format("a.VTU") == "vtu"
    assert output_format("x/b.msh").startswith("gmsh")
    assert output_format("m.node") == "tetgen"
    with pytest.raises(UnknownFormatError):
        output_format("a.unknownext")
    assert ".vtk" in known_extensions("write") and ".node" in known_extensions("read")


def test_companion_files():
    assert [p.name for p in companion_files("out/m.node")] == ["m.node", "m.ele"]
    assert [p.name for p in companion_files("m.vtk")] == ["m.vtk"]


def test_write_into_missing_directory(tmp_path):
    with pytest.raises(MeshFileError, match="does not exist"):
        write_mesh(tmp_path / "nodir" / "m.vtk", _tri_mesh())


def test_write_creates_file_and_no_temporaries(tmp_path):
    out = tmp_path / "m.vtu"
    written = write_mesh(out, _tri_mesh())
    assert written == [out] and out.is_file()
    assert _leftovers(tmp_path) == ["m.vtu"]
    mode = out.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask


def _failing_writer(exc):
    real = meshio.write

    def fake(filename, mesh, file_format=None, **kw):
        with open(filename, "wb") as fh:  # a partial file, then the failure
            fh.write(b"# vtk DataFile Version 4.2\npartial")
        raise exc

    return fake, real


@pytest.mark.parametrize("exc", [RuntimeError("disk on fire"), OSError(28, "No space left on device")])
def test_failed_write_leaves_no_output_and_no_temporary(tmp_path, monkeypatch, exc):
    fake, _ = _failing_writer(exc)
    monkeypatch.setattr(meshio, "write", fake)
    out = tmp_path / "m.vtk"
    with pytest.raises(MeshFileError) as e:
        write_mesh(out, _tri_mesh())
    assert "\n" not in str(e.value)
    assert _leftovers(tmp_path) == []


def test_failed_write_keeps_the_previous_file_intact(tmp_path, monkeypatch):
    out = tmp_path / "m.vtk"
    out.write_bytes(b"previous content")
    fake, _ = _failing_writer(RuntimeError("boom"))
    monkeypatch.setattr(meshio, "write", fake)
    with pytest.raises(MeshFileError):
        write_mesh(out, _tri_mesh())
    assert out.read_bytes() == b"previous content"
    assert _leftovers(tmp_path) == ["m.vtk"]


def test_interrupted_write_leaves_nothing(tmp_path, monkeypatch):
    fake, _ = _failing_writer(KeyboardInterrupt())
    monkeypatch.setattr(meshio, "write", fake)
    with pytest.raises(KeyboardInterrupt):
        write_mesh(tmp_path / "m.vtk", _tri_mesh())
    assert _leftovers(tmp_path) == []


def test_multi_file_format_writes_both_files_atomically(tmp_path, monkeypatch):
    p, t = tet_cube(2)
    mesh = meshio.Mesh(p, [("tetra", t)])
    written = write_mesh(tmp_path / "cube.ele", mesh)
    assert sorted(w.name for w in written) == ["cube.ele", "cube.node"]
    assert _leftovers(tmp_path) == ["cube.ele", "cube.node"]
    back = read_mesh(tmp_path / "cube.node")
    np.testing.assert_array_equal(back.points, p)
    np.testing.assert_array_equal(back.cells[0].data, t)

    # A failure after the first of the two files leaves neither behind.
    real = meshio.write

    def half(filename, m, file_format=None, **kw):
        Path(filename).with_suffix(".node").write_text("partial")
        raise RuntimeError("crash between .node and .ele")

    monkeypatch.setattr(meshio, "write", half)
    with pytest.raises(MeshFileError):
        write_mesh(tmp_path / "other.node", mesh)
    assert _leftovers(tmp_path) == ["cube.ele", "cube.node"]
    monkeypatch.setattr(meshio, "write", real)


# ---------------------------------------------------------------- round trips


@pytest.mark.parametrize("ext, keeps_point_data, keeps_cell_data", [
    (".vtk", True, True),
    (".vtu", True, True),
    (".msh", False, False),
    (".mesh", False, False),
    (".off", False, False),
    (".inp", False, False),
    (".ply", True, False),
])
def test_round_trip_planar(tmp_path, ext, keeps_point_data, keeps_cell_data):
    mesh = _tri_mesh()
    path = tmp_path / f"m{ext}"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QcsmoothWarning)  # e.g. PLY casting indices to 32 bits
        write_mesh(path, mesh)
    back = read_mesh(path)
    np.testing.assert_allclose(back.points[:, :2], mesh.points[:, :2], rtol=0, atol=1e-12)
    (tb,) = [c for c in back.cells if c.type == "triangle"]
    np.testing.assert_array_equal(tb.data, mesh.cells[0].data)
    if keeps_point_data:
        np.testing.assert_allclose(back.point_data["T"], mesh.point_data["T"])
    if keeps_cell_data:
        np.testing.assert_array_equal(np.ravel(back.cell_data["mat"][0]), mesh.cell_data["mat"][0])


@pytest.mark.parametrize("ext", [".vtk", ".vtu", ".msh", ".mesh", ".node", ".inp"])
def test_round_trip_tetra(tmp_path, ext):
    p, t = tet_cube(2)
    mesh = meshio.Mesh(p, [("tetra", t)])
    write_mesh(tmp_path / f"m{ext}", mesh)
    back = read_mesh(tmp_path / f"m{ext}")
    np.testing.assert_allclose(back.points, p, rtol=0, atol=1e-12)
    (tb,) = [c for c in back.cells if c.type == "tetra"]
    np.testing.assert_array_equal(tb.data, t)


def test_msh_of_several_blocks_without_entities(tmp_path, run_cli):
    """A triangle mesh with line cells read from VTK (or MSH 2.2: no gmsh:dim_tags) is written
    as .msh: meshio's MSH 4.1 writer refused it, so qcsmooth could not write such a mesh as
    .msh at all; it is written as MSH 2.2, cells, tags and data intact."""
    tri_mesh = _tri_mesh()
    tri = tri_mesh.cells[0].data
    lines = np.array([[0, 1], [1, 2]])
    mesh = meshio.Mesh(tri_mesh.points, [("line", lines), ("triangle", tri)], point_data=tri_mesh.point_data,
                       cell_data={"mat": [np.array([7, 8], dtype=np.int32), tri_mesh.cell_data["mat"][0]]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QcsmoothWarning)  # meshio: zeros for the missing gmsh tags
        write_mesh(tmp_path / "m.msh", mesh)
    back = read_mesh(tmp_path / "m.msh")
    assert [(c.type, len(c.data)) for c in back.cells] == [("line", 2), ("triangle", len(tri))]
    np.testing.assert_array_equal(back.cells[0].data, lines)
    np.testing.assert_array_equal(back.cells[1].data, tri)
    np.testing.assert_allclose(back.point_data["T"], mesh.point_data["T"])
    np.testing.assert_array_equal(back.cell_data["mat"][0], [7, 8])
    np.testing.assert_array_equal(back.cell_data["mat"][1], tri_mesh.cell_data["mat"][0])
    src = tmp_path / "m.vtk"
    write_mesh(src, mesh)
    rc, _, err = run_cli("smooth", src, tmp_path / "o.msh", "-q")
    assert rc == 0, err
    assert [(c.type, len(c.data)) for c in read_mesh(tmp_path / "o.msh").cells] == [("line", 2), ("triangle", len(tri))]
    # Cell data with the triangles before the lines: meshio's MSH 2.2 reader cannot read that
    # back, so it is refused rather than written.
    swapped = meshio.Mesh(mesh.points, [("triangle", tri), ("line", lines)],
                          cell_data={"mat": [np.zeros(len(tri)), np.zeros(2)]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QcsmoothWarning)
        with pytest.raises(MeshFileError, match="read back"):
            write_mesh(tmp_path / "s.msh", swapped)
    assert _leftovers(tmp_path) == ["m.msh", "m.vtk", "o.msh"]


def test_medit_output_of_a_mesh_with_two_column_integer_data(tmp_path, run_cli):
    """A mesh read from MSH 4.1 carries gmsh:dim_tags, an integer array of two columns, which
    meshio's Medit writer took for the vertex reference and failed on ("unsupported format
    string"): `qcsmooth smooth in.msh out.mesh` failed for every such input. The array is left
    out with a warning; the cells and their reference are written."""
    mesh = _tri_mesh(with_data=False)
    n, tri = len(mesh.points), mesh.cells[0].data
    mesh.point_data["gmsh:dim_tags"] = np.column_stack([np.full(n, 2), np.ones(n, dtype=np.int64)])
    mesh.cell_data["gmsh:physical"] = [np.full(len(tri), 5, dtype=np.int64)]
    mesh.cell_data["gmsh:geometrical"] = [np.ones(len(tri), dtype=np.int64)]
    src = tmp_path / "m.msh"
    write_mesh(src, mesh)
    assert "gmsh:dim_tags" in read_mesh(src).point_data
    rc, _, err = run_cli("smooth", src, tmp_path / "o.mesh", "-q")
    assert rc == 0, err
    assert "gmsh:dim_tags" in err and "not written" in err
    back = read_mesh(tmp_path / "o.mesh")
    np.testing.assert_array_equal(back.cells[0].data, tri)
    np.testing.assert_array_equal(back.cell_data["medit:ref"][0], 5)


def test_tetgen_output_reads_back_or_is_refused(tmp_path, run_cli):
    """meshio's TetGen reader takes .ele attributes for integers: float cell data (a region
    number read from VTU as float) made an .ele that could not be read back, with exit status
    0. Whole-number floats are written as integers; fractional ones, and arrays of several
    columns (meshio's writer failed on them), are refused before smoothing."""
    p, t = tet_cube(2)
    region = (np.arange(len(t)) % 3).astype(np.float64)
    src = tmp_path / "m.vtu"
    write_mesh(src, meshio.Mesh(p, [("tetra", t)], point_data={"T": np.arange(len(p)) * 0.5},
                                cell_data={"region": [region]}))
    rc, _, err = run_cli("smooth", src, tmp_path / "o.node", "-q")
    assert rc == 0, err
    back = read_mesh(tmp_path / "o.node")
    np.testing.assert_array_equal(back.cells[0].data, t)
    np.testing.assert_array_equal(back.cell_data["tetgen:ref"][0], region)
    np.testing.assert_allclose(back.point_data["tetgen:ref"], np.arange(len(p)) * 0.5)
    for name, mesh, words in [
        ("frac", meshio.Mesh(p, [("tetra", t)], cell_data={"region": [region + 0.5]}), "fractional"),
        ("cols", meshio.Mesh(p, [("tetra", t)], point_data={"V": np.ones((len(p), 3))}), "several columns"),
    ]:
        with pytest.raises(MeshFileError, match=words):
            write_mesh(tmp_path / f"{name}.node", mesh)
        src = tmp_path / f"{name}.vtu"
        write_mesh(src, mesh)
        rc, _, err = run_cli("smooth", src, tmp_path / f"{name}_out.ele", "-q")
        assert rc == 1 and words in err and "Traceback" not in err
    assert _leftovers(tmp_path) == ["cols.vtu", "frac.vtu", "m.vtu", "o.ele", "o.node"]


def test_boolean_data_is_written_as_uint8(tmp_path):
    mesh = _tri_mesh()
    flags = np.arange(len(mesh.points)) % 2 == 0
    mesh.point_data["flag"] = flags
    write_mesh(tmp_path / "b.vtk", mesh)
    back = read_mesh(tmp_path / "b.vtk")
    np.testing.assert_array_equal(back.point_data["flag"], flags.astype(np.uint8))
    assert mesh.point_data["flag"].dtype == bool  # the caller's mesh is left alone


# ---------------------------------------------------------------- fixed vertices


def test_fixed_from_point_data_array():
    mesh = _tri_mesh(False)
    flags = np.zeros(len(mesh.points))
    flags[[3, 7]] = 1.0
    mesh.point_data["fixed"] = flags
    assert np.flatnonzero(fixed_vertices(mesh)).tolist() == [3, 7]


def test_fixed_from_named_array_and_file_are_united(tmp_path):
    mesh = _tri_mesh(False)
    n = len(mesh.points)
    mesh.point_data["fixed"] = np.eye(1, n, 0).ravel()
    mesh.point_data["pins"] = np.eye(1, n, 5, dtype=np.int32).ravel()
    assert np.flatnonzero(fixed_vertices(mesh, "pins")).tolist() == [0, 5]
    f = tmp_path / "ids.txt"
    f.write_text("# corner vertices\n2, 4\n6 # and one more\n\n")
    assert np.flatnonzero(fixed_vertices(mesh, f)).tolist() == [0, 2, 4, 6]


def test_fixed_spec_that_is_neither_file_nor_array():
    mesh = _tri_mesh()
    with pytest.raises(MeshFileError, match="no such file.*arrays: T"):
        fixed_vertices(mesh, "nothing-here")


def test_fixed_file_errors(tmp_path):
    f = tmp_path / "ids.txt"
    f.write_text("1 2\nthree\n")
    with pytest.raises(MeshFileError, match=r"ids\.txt:2: 'three'"):
        read_index_file(f, 10)
    f.write_text("1 10\n")
    with pytest.raises(IndexRangeError, match="fixed vertex 10"):
        read_index_file(f, 10)
    f.write_text("-1\n")
    with pytest.raises(IndexRangeError):
        read_index_file(f, 10)


@pytest.mark.parametrize("encoding", ["utf-8-sig", "utf-16", "utf-16-le-bom", "utf-16-be-bom"])
def test_fixed_file_with_a_byte_order_mark(tmp_path, encoding):
    """A vertex-index file saved with a byte-order mark (Notepad's UTF-8, PowerShell's UTF-16
    '>'): its first index was refused as "'\ufeff3' is not a vertex index", UTF-16 as undecodable."""
    f = tmp_path / "ids.txt"
    text = "3 4\r\n# corner\r\n7\r\n"
    if encoding.endswith("-bom"):
        codec = encoding[:-4]
        data = (codecs.BOM_UTF16_LE if codec.endswith("le") else codecs.BOM_UTF16_BE) + text.encode(codec)
    else:
        data = text.encode(encoding)
    f.write_bytes(data)
    np.testing.assert_array_equal(np.flatnonzero(read_index_file(f, 10)), [3, 4, 7])


@pytest.mark.parametrize("ext", [".stl", ".off", ".wkt", ".ply"])
def test_face_only_formats_refuse_other_cells(tmp_path, run_cli, ext):
    """meshio's STL, OFF and WKT writers keep triangles only, its PLY writer triangles and quads:
    a tetrahedral mesh (and but for PLY a quad mesh) came out with no cells (at most a warning,
    exit 0). Writing it is refused; a mesh of the cells the format keeps still writes."""
    kept = "triangle and quad" if ext == ".ply" else "triangle"
    p, t = tet_cube(2)
    tets = meshio.Mesh(p, [("tetra", t)])
    with pytest.raises(MeshFileError, match=f"{ext[1:]}.*{kept} cells only.*{len(t)} tetra"):
        write_mesh(tmp_path / f"t{ext}", tets)
    quads = meshio.Mesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]), [("quad", np.array([[0, 1, 2, 3]]))])
    if ext == ".ply":
        write_mesh(tmp_path / f"q{ext}", quads)
        assert meshio.read(tmp_path / f"q{ext}").cells[0].type == "quad"
    else:
        with pytest.raises(MeshFileError, match="1 quad"):
            write_mesh(tmp_path / f"q{ext}", quads)
    assert _leftovers(tmp_path, keep=("q.ply",)) == []
    write_mesh(tmp_path / f"tri{ext}", _tri_mesh(with_data=False))
    assert len(meshio.read(tmp_path / f"tri{ext}").cells[0].data) == len(_tri_mesh().cells[0].data)
    src = write_mesh_file(tmp_path / "t.vtk", p, [("tetra", t)])
    rc, _, err = run_cli("smooth", src, tmp_path / f"o{ext}", "-q")
    assert rc == 1 and f"{kept} cells only" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / f"o{ext}").exists()


def test_tetgen_refuses_cells_other_than_tetrahedra(tmp_path, run_cli):
    """meshio's TetGen writer keeps tetrahedra only: a triangle mesh written as .node/.ele came
    out with no cells (and an .ele its reader never finished reading), the triangles next to
    tetrahedra were dropped, both with exit status 0. Writing them is refused."""
    with pytest.raises(MeshFileError, match=r"tetgen.*tetra cells only.*triangle"):
        write_mesh(tmp_path / "tri.node", _tri_mesh(with_data=False))
    p, t = tet_cube(2)
    src = write_mesh_file(tmp_path / "m.vtk", p, [("tetra", t), ("triangle", t[:3, :3])])
    rc, _, err = run_cli("smooth", src, tmp_path / "o.ele", "-q")
    assert rc == 1 and "tetra cells only" in err and "3 triangle" in err and len(err.strip().splitlines()) == 1, err
    assert _leftovers(tmp_path) == ["m.vtk"]
    write_mesh(tmp_path / "t.node", meshio.Mesh(p, [("tetra", t)]))
    np.testing.assert_array_equal(read_mesh(tmp_path / "t.node").cells[0].data, t)


def test_a_pvtu_set_outside_a_distributed_run_says_where_it_goes(run_cli, tmp_path):
    # One process reads no .pvtu set: the message names the distributed run that does.
    pts, t = grid_tri(4, 0.2, 1)
    src = tmp_path / "m.vtu"
    meshio.write(src, meshio.Mesh(np.c_[pts, np.zeros(len(pts))], [("triangle", t)]))
    (tmp_path / "s.pvtu").write_text("<VTKFile/>")
    for args in ((tmp_path / "s.pvtu", tmp_path / "o.vtu"), (src, tmp_path / "o.pvtu")):
        rc, _, err = run_cli("smooth", *args)
        assert rc in (1, 2) and err.count("\n") == 1 and "--distributed" in err, err
        assert not (tmp_path / "o.vtu").exists() and not (tmp_path / "o.pvtu").exists()
