"""meshio I/O, continued: gmsh files without (or with partial) physical groups, the files an
output replaces (mode, symbolic links, read-only files), cells a format cannot hold, and the
messages of formats meshio cannot write as asked."""

import importlib.util
import os
import stat
import warnings
from pathlib import Path

import meshio
import numpy as np
import pytest

from conftest import grid_tri, tet_cube, write_mesh_file
from qcsmooth import MeshFileError, QcsmoothWarning
from qcsmooth.io import check_writable, read_mesh, write_mesh


def _cells(mesh):
    return [(c.type, len(c.data)) for c in mesh.cells]


def _by_kind(mesh):
    """The cells of each kind, the blocks of one kind concatenated (MSH 2.2 has one block a kind)."""
    out = {}
    for c in mesh.cells:
        out.setdefault(c.type, []).append(np.asarray(c.data))
    return {k: np.concatenate(v) for k, v in out.items()}


def _same_cells(a, b):
    ka, kb = _by_kind(a), _by_kind(b)
    assert ka.keys() == kb.keys()
    for k in ka:
        np.testing.assert_array_equal(ka[k], kb[k])


def _quiet_read(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_mesh(path)


def _tri_with_marks():
    """A triangle mesh with the vertex and line cells a gmsh file carries next to it."""
    pts, tri = grid_tri(3, 0.2, seed=5)
    pts3 = np.column_stack([pts, np.zeros(len(pts))])
    lines = np.array([tri[0][[0, 1]], tri[0][[1, 2]]])
    return meshio.Mesh(pts3, [("vertex", np.array([[0]])), ("line", lines), ("triangle", tri)])


# ---------------------------------------------------------------- gmsh files


def _gmsh_file(path, dim, *, physical=False, save_all=False, version=4.1):
    """Writes a small gmsh mesh (a rectangle or a box) with gmsh itself."""
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("m")
        if dim == 2:
            gmsh.model.occ.addRectangle(0, 0, 0, 2, 1)
        else:
            gmsh.model.occ.addBox(0, 0, 0, 1, 1, 1)
        gmsh.model.occ.synchronize()
        if physical:
            # The top-dimensional entities and their boundary; with SaveAll the lower entities
            # are saved too, in no physical group.
            gmsh.model.addPhysicalGroup(dim, [t for _, t in gmsh.model.getEntities(dim)], 7)
            gmsh.model.addPhysicalGroup(dim - 1, [t for _, t in gmsh.model.getEntities(dim - 1)], 8)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.4 if dim == 2 else 0.5)
        gmsh.model.mesh.generate(dim)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        gmsh.option.setNumber("Mesh.SaveAll", 1 if save_all else 0)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    return Path(path)


def _gmsh_view(path):
    """(MSH version, physical groups, number of elements) as gmsh itself reads the file."""
    gmsh = pytest.importorskip("gmsh")
    version = Path(path).read_bytes().split(b"\n")[1].split()[0].decode()
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        groups = sorted(gmsh.model.getPhysicalGroups())
        n = sum(len(tags) for tags in gmsh.model.mesh.getElements()[1])
    finally:
        gmsh.finalize()
    return version, groups, n


@pytest.mark.parametrize("dim", [2, 3])
def test_msh41_without_physical_groups_writes_back(tmp_path, run_cli, dim):
    """gmsh's default MSH 4.1 output (no physical groups: every entity saved) could not be
    written back: meshio's MSH 4.1 writer needs a physical tag on every entity ("'gmsh:physical'"),
    and meshio's VTK/VTU writers failed on (3D: "index 6 is out of bounds") or wrote nonsense for
    the gmsh:bounding_entities cell set its MSH 4.1 reader makes. The .msh is written as MSH 2.2,
    still without physical groups; .vtu/.vtk keep the cells and tags, not the entity set."""
    src = _gmsh_file(tmp_path / "in.msh", dim)
    mesh = read_mesh(src)
    assert "gmsh:physical" not in mesh.cell_data and "gmsh:bounding_entities" in mesh.cell_sets
    for ext in (".msh", ".vtu", ".vtk"):
        out = tmp_path / f"o{ext}"
        with warnings.catch_warnings():
            warnings.simplefilter("error", QcsmoothWarning)  # no meshio chatter about cell sets
            warnings.filterwarnings("ignore", "meshio: VTK requires 3D vectors", QcsmoothWarning)
            write_mesh(out, mesh)
        back = _quiet_read(out)
        _same_cells(back, mesh)
        assert not any("bounding" in k for k in back.cell_data)
        np.testing.assert_array_equal(np.concatenate([np.ravel(b) for b in back.cell_data["gmsh:geometrical"]]),
                                      np.concatenate(mesh.cell_data["gmsh:geometrical"]))
    assert mesh.cell_sets.keys() == {"gmsh:bounding_entities"}  # the caller's mesh is left alone
    assert "gmsh:bounding_entities" not in mesh.cell_data
    before, after = _gmsh_view(src), _gmsh_view(tmp_path / "o.msh")
    assert after == ("2.2",) + before[1:] and before[1] == []
    for ext in (".msh", ".vtu"):
        rc, _, err = run_cli("smooth", src, tmp_path / f"s{ext}", "-q", "-s", "1")
        assert rc == 0 and err == "", err


@pytest.mark.parametrize("dim", [2, 3])
def test_msh41_with_physical_groups_stays_msh41(tmp_path, run_cli, dim):
    src = _gmsh_file(tmp_path / "in.msh", dim, physical=True)
    rc, _, err = run_cli("smooth", src, tmp_path / "o.msh", "-q", "-s", "1")
    assert rc == 0 and err == "", err
    before, after = _gmsh_view(src), _gmsh_view(tmp_path / "o.msh")
    assert after == before and after[0] == "4.1" and after[1]


def test_msh41_saved_with_save_all_reads(tmp_path, run_cli):
    """A MSH 4.1 file saved with Mesh.SaveAll=1 and physical groups on some entities only was
    unreadable ("Incompatible cell data 'gmsh:physical'"): meshio tagged those entities' blocks
    only. The others get the physical tag 0 ("none"), and the physical groups survive a round
    trip (as MSH 2.2)."""
    src = _gmsh_file(tmp_path / "all.msh", 3, physical=True, save_all=True)
    mesh = read_mesh(src)
    kinds = {c.type for c in mesh.cells}
    assert {"vertex", "line", "triangle", "tetra"} <= kinds
    phys = mesh.cell_data["gmsh:physical"]
    assert len(phys) == len(mesh.cells)
    for block, tags in zip(mesh.cells, phys):
        expected = {"tetra": 7, "triangle": 8}.get(block.type, 0)
        assert set(np.unique(tags)) == {expected}, block.type
    rc, _, err = run_cli("smooth", src, tmp_path / "o.msh", "-q", "-s", "1")
    assert rc == 0 and err == "", err
    before, after = _gmsh_view(src), _gmsh_view(tmp_path / "o.msh")
    assert after[1:] == before[1:] and before[1] == [(2, 8), (3, 7)]
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtu", "-q", "-s", "1")
    assert rc == 0 and err == "", err


def test_msh41_partial_physicals_unreadable_is_one_clear_line(tmp_path, monkeypatch):
    """Where meshio's reader cannot be helped (its internals changed), the message says what to
    do with the file."""
    src = tmp_path / "all.msh"
    src.write_text("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n")

    def fails(*a, **k):
        raise ValueError("Incompatible cell data 'gmsh:physical'. 31 cell blocks, but 'gmsh:physical' has 8 blocks.")

    monkeypatch.setattr(meshio, "read", fails)
    with pytest.raises(MeshFileError) as e:
        read_mesh(src)
    msg = str(e.value)
    assert "\n" not in msg and "SaveAll" in msg and "physical group" in msg


def test_gmsh_like_mesh_without_gmsh(tmp_path):
    """What meshio reads from a MSH 4.1 file without physical groups, built by hand (for
    machines without gmsh): entity tags per vertex, geometrical tags and bounding entities per
    block, no physical tags."""
    m = _tri_with_marks()
    n = len(m.points)
    mesh = meshio.Mesh(
        m.points, m.cells,
        point_data={"gmsh:dim_tags": np.column_stack([np.full(n, 2), np.ones(n, dtype=np.int64)])},
        cell_data={"gmsh:geometrical": [np.full(len(c.data), i + 1) for i, c in enumerate(m.cells)]},
        cell_sets={"gmsh:bounding_entities": [None, np.array([1, 2, 3, 4, 5, 6, 7]), np.array([1, 2, 3, 4])]},
    )
    for ext in (".msh", ".vtu", ".vtk"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QcsmoothWarning)
            write_mesh(tmp_path / f"o{ext}", mesh)
        back = _quiet_read(tmp_path / f"o{ext}")
        _same_cells(back, mesh)
        assert not any("bounding" in k for k in back.cell_data)
    back = _quiet_read(tmp_path / "o.msh")
    for b in back.cell_data["gmsh:physical"]:
        assert not np.any(b)


def test_vtu_writer_leaves_the_callers_cell_sets(tmp_path):
    """meshio's VTU writer turns the cell sets of the mesh it is given into cell data: the
    caller's mesh came back changed."""
    pts, tri = grid_tri(3, 0.2, seed=5)
    mesh = meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)],
                       cell_sets={"left": [np.arange(5)]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QcsmoothWarning)
        write_mesh(tmp_path / "o.vtu", mesh)
    assert list(mesh.cell_sets) == ["left"] and list(mesh.cell_data) == []
    assert "left" in read_mesh(tmp_path / "o.vtu").cell_data


# ---------------------------------------------------------------- the files an output replaces


def _small():
    pts, tri = grid_tri(2)
    return meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)])


def _mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def test_overwrite_keeps_the_mode(tmp_path):
    out = tmp_path / "o.vtk"
    out.write_text("old")
    out.chmod(0o600)
    write_mesh(out, _small())
    assert _mode(out) == 0o600 and len(read_mesh(out).points) == len(_small().points)
    out.chmod(0o640)
    write_mesh(out, _small())
    assert _mode(out) == 0o640


def test_overwrite_writes_through_a_symbolic_link(tmp_path):
    """A link was replaced by a regular file, its target left as it was."""
    other = tmp_path / "elsewhere"
    other.mkdir()
    target = other / "real.vtk"
    target.write_text("old")
    target.chmod(0o640)
    (tmp_path / "link.vtk").symlink_to(target)
    (tmp_path / "rel.vtu").symlink_to("elsewhere/new.vtu")  # dangling: the file is created
    write_mesh(tmp_path / "link.vtk", _small())
    write_mesh(tmp_path / "rel.vtu", _small())
    assert (tmp_path / "link.vtk").is_symlink() and (tmp_path / "rel.vtu").is_symlink()
    assert len(meshio.read(target).points) == len(_small().points) and _mode(target) == 0o640
    assert len(meshio.read(other / "new.vtu").points) == len(_small().points)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere", "link.vtk", "rel.vtu"]
    assert sorted(p.name for p in other.iterdir()) == ["new.vtu", "real.vtk"]
    # A link in the same directory, and one of TetGen's two files a link.
    (tmp_path / "same.vtk").symlink_to("link.vtk")
    write_mesh(tmp_path / "same.vtk", _small())
    assert (tmp_path / "same.vtk").is_symlink()
    p, t = tet_cube(2)
    tets = meshio.Mesh(p, [("tetra", t)])
    write_mesh(other / "c.node", tets)
    (tmp_path / "c.node").symlink_to(other / "c.node")
    write_mesh(tmp_path / "c.ele", tets)
    assert (tmp_path / "c.node").is_symlink() and (tmp_path / "c.ele").is_file()
    np.testing.assert_array_equal(read_mesh(tmp_path / "c.ele").cells[0].data, t)
    assert not [q for d in (tmp_path, other) for q in d.iterdir() if q.name.startswith(".qcsmooth-tmp")]


def test_read_only_output_is_refused(tmp_path, run_cli):
    """A mode-444 output was silently replaced (the rename needs only the directory's
    permission); `cp` and shell redirections refuse it."""
    out = tmp_path / "o.vtk"
    out.write_text("keep me")
    out.chmod(0o444)
    try:
        with pytest.raises(MeshFileError, match="read-only") as e:
            write_mesh(out, _small())
        assert "\n" not in str(e.value) and "o.vtk" in str(e.value)
        (tmp_path / "link.vtk").symlink_to(out)
        with pytest.raises(MeshFileError, match="read-only"):
            write_mesh(tmp_path / "link.vtk", _small())
        src = write_mesh_file(tmp_path / "in.vtk", *grid_tri(3)[:1], [("triangle", grid_tri(3)[1])])
        rc, out_text, err = run_cli("smooth", src, out, "-q")
        assert rc == 1 and "read-only" in err and len(err.strip().splitlines()) == 1, err
        assert out.read_text() == "keep me"
        # TetGen: the companion file counts too.
        p, t = tet_cube(2)
        ele = tmp_path / "c.ele"
        ele.write_text("old")
        ele.chmod(0o444)
        with pytest.raises(MeshFileError, match=r"c\.ele.*read-only"):
            write_mesh(tmp_path / "c.node", meshio.Mesh(p, [("tetra", t)]))
        assert not (tmp_path / "c.node").exists()
    finally:
        for f in tmp_path.iterdir():
            if not f.is_symlink():
                f.chmod(0o644)


# ---------------------------------------------------------------- cells a format cannot hold


@pytest.mark.parametrize("ext, fmt, lost", [
    (".stl", "stl", "1 vertex and 2 line cells"),
    (".off", "off", "1 vertex and 2 line cells"),
    (".wkt", "wkt", "1 vertex and 2 line cells"),
    (".ply", "ply", "1 vertex and 2 line cells"),
    (".obj", "obj", "1 vertex and 2 line cells"),
    (".mesh", "medit", "1 vertex cells"),
    (".inp", "abaqus", "1 vertex cells"),
    (".node", "tetgen", "1 vertex, 2 line and "),
    (".xml", "dolfin-xml", "1 vertex and 2 line cells"),
    (".dat", "tecplot", "1 vertex cells"),
])
def test_formats_refuse_vertex_and_line_cells(tmp_path, run_cli, ext, fmt, lost):
    """With the vertex and line cells of a gmsh file next to the triangles, STL, OFF, WKT and
    Medit dropped them silently, PLY wrote them as faces of one and two vertices, Abaqus failed
    with "'vertex'", WKT's warning was a literal '{", ".join(skip)}'. They are refused, as the
    README says, naming the cells and the format."""
    mesh = _tri_with_marks()
    with pytest.raises(MeshFileError) as e:
        write_mesh(tmp_path / f"o{ext}", mesh)
    msg = str(e.value)
    assert "\n" not in msg and f"as {fmt}:" in msg and lost in msg and "choose another format" in msg, msg
    src = tmp_path / "in.msh"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QcsmoothWarning)
        write_mesh(src, mesh)
    rc, _, err = run_cli("smooth", src, tmp_path / f"s{ext}", "-q")
    assert rc == 1 and lost in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.msh"]


def test_medit_keeps_line_cells(tmp_path):
    m = _tri_with_marks()
    mesh = meshio.Mesh(m.points, m.cells[1:])
    write_mesh(tmp_path / "o.mesh", mesh)
    _same_cells(read_mesh(tmp_path / "o.mesh"), mesh)


@pytest.mark.parametrize("ext", [".ply", ".obj"])
def test_stamped_formats_give_the_same_bytes(tmp_path, ext):
    # meshio writes the time into the header's comment: dropped, the file still reads.
    import time

    pts, tri = grid_tri(4, 0.2)
    mesh = meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)])
    write_mesh(tmp_path / f"a{ext}", mesh)
    time.sleep(0.01)
    write_mesh(tmp_path / f"b{ext}", mesh)
    a, b = (tmp_path / f"a{ext}").read_bytes(), (tmp_path / f"b{ext}").read_bytes()
    assert a == b and b"Created by meshio" in a
    back = read_mesh(tmp_path / f"a{ext}")
    assert np.array_equal(back.points[:, :2], pts) and np.array_equal(back.cells[0].data, tri)


def test_legacy_vtk_takes_two_column_point_data_without_a_warning(tmp_path):
    # (gmsh:dim_tags of every mesh read from MSH 4.1): written with a third column of zeros.
    pts, tri = grid_tri(3, 0.0)
    pts = np.column_stack([pts, np.zeros(len(pts))])
    tags = np.column_stack([np.arange(len(pts)), 2 * np.arange(len(pts))])
    mesh = meshio.Mesh(pts, [("triangle", tri)], point_data={"gmsh:dim_tags": tags})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_mesh(tmp_path / "o.vtk", mesh)
    back = read_mesh(tmp_path / "o.vtk").point_data["gmsh:dim_tags"]
    assert np.array_equal(back[:, :2], tags) and not back[:, 2].any()


def test_ugrid_output_reads_back_or_is_refused(tmp_path):
    # meshio's UGRID writer, under numpy 2, writes the counts' reprs into the header: a file
    # its reader cannot read. The write reads it back first: the same cells, or a clear error
    # and no file.
    pts, tets = tet_cube(2)
    mesh = meshio.Mesh(pts, [("tetra", tets)])
    out = tmp_path / "o.ugrid"
    try:
        write_mesh(out, mesh)
    except MeshFileError as exc:
        assert "choose another format" in str(exc)
        assert not out.exists() and list(tmp_path.iterdir()) == []
    else:
        _same_cells(read_mesh(out), mesh)


@pytest.mark.parametrize("ext, fmt, words", [
    (".su2", "su2", "meshio's SU2 writer takes tetra, hexahedron, wedge and pyramid cells only"),
    (".f3grid", "flac3d", "holds tetra, hexahedron, wedge and pyramid cells only"),
])
def test_solid_only_writers_refuse_triangles(tmp_path, ext, fmt, words):
    """A triangle mesh as .su2 failed with "cannot unpack non-iterable CellBlock object", as
    .f3grid with "AssertionError"; a tetrahedral one writes."""
    pts, tri = grid_tri(3)
    mesh = meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)])
    with pytest.raises(MeshFileError) as e:
        write_mesh(tmp_path / f"o{ext}", mesh)
    msg = str(e.value)
    assert "\n" not in msg and f"as {fmt}:" in msg and words in msg and f"{len(tri)} triangle cells" in msg, msg
    p, t = tet_cube(2)
    write_mesh(tmp_path / f"t{ext}", meshio.Mesh(p, [("tetra", t)]))
    (tb,) = [c for c in _quiet_read(tmp_path / f"t{ext}").cells if c.type == "tetra"]
    assert len(tb.data) == len(t)
    p, t = tet_cube(2)
    with pytest.raises(MeshFileError, match="3 triangle cells"):
        write_mesh(tmp_path / f"u{ext}", meshio.Mesh(p, [("triangle", t[:3, :3]), ("tetra", t)]))


def test_one_kind_and_one_dimension_formats(tmp_path):
    """DOLFIN XML holds one kind of cells (meshio dropped the triangles next to tetrahedra with
    a warning), Tecplot as meshio writes it cells of one dimension (the same)."""
    p, t = tet_cube(2)
    mesh = meshio.Mesh(p, [("triangle", t[:3, :3]), ("tetra", t)])
    with pytest.raises(MeshFileError, match="one kind of cells.*3 triangle and"):
        write_mesh(tmp_path / "o.xml", mesh)
    with pytest.raises(MeshFileError, match="one dimension.*3 triangle and"):
        write_mesh(tmp_path / "o.dat", mesh)


@pytest.mark.skipif(importlib.util.find_spec("h5py") is not None, reason="h5py is installed")
@pytest.mark.parametrize("ext", [".xdmf", ".h5m", ".med"])
def test_formats_that_need_h5py(tmp_path, run_cli, ext):
    """They failed with "No module named 'h5py'" (after the smoothing)."""
    with pytest.raises(MeshFileError) as e:
        write_mesh(tmp_path / f"o{ext}", _small())
    assert "needs the Python package h5py (pip install h5py)" in str(e.value)
    src = write_mesh_file(tmp_path / "in.vtk", *grid_tri(3)[:1], [("triangle", grid_tri(3)[1])])
    rc, _, err = run_cli("smooth", src, tmp_path / f"s{ext}", "-q")
    assert rc == 1 and "pip install h5py" in err and len(err.strip().splitlines()) == 1, err
    if ext != ".xdmf":  # an XDMF file needs h5py only for the HDF5 data it points to
        (tmp_path / f"r{ext}").write_bytes(b"\x89HDF\r\n\x1a\n")
        with pytest.raises(MeshFileError, match=r"needs the Python package h5py \(pip install h5py\)"):
            read_mesh(tmp_path / f"r{ext}")


def test_missing_module_inside_a_writer(tmp_path, monkeypatch):
    def fake(filename, mesh, file_format=None, **kw):
        raise ModuleNotFoundError("No module named 'lxml'", name="lxml")

    monkeypatch.setattr(meshio, "write", fake)
    with pytest.raises(MeshFileError, match=r"as vtu: the format needs the Python package lxml \(pip install lxml\)"):
        write_mesh(tmp_path / "o.vtu", _small())


def test_writer_failure_is_framed(tmp_path, monkeypatch):
    """A raw exception of a writer ('vertex', AssertionError) is said to be meshio's failure."""
    def fake(filename, mesh, file_format=None, **kw):
        raise AssertionError()

    monkeypatch.setattr(meshio, "write", fake)
    with pytest.raises(MeshFileError) as e:
        write_mesh(tmp_path / "o.vtu", _small())
    assert str(e.value) == (f"cannot write '{tmp_path / 'o.vtu'}' as vtu: meshio's writer failed on this mesh "
                            "(AssertionError); choose another format (.vtk, .vtu, .msh, ...)")


def test_check_writable_refuses_before_any_work(tmp_path):
    with pytest.raises(MeshFileError, match="1 vertex and 2 line cells"):
        check_writable(tmp_path / "o.stl", _tri_with_marks())


@pytest.mark.parametrize("ext", [".ply", ".mesh", ".vtu", ".obj"])
def test_big_endian_arrays_are_written_in_native_order(tmp_path, ext):
    """Legacy VTK files are big-endian, and some writers (PLY's, Medit's) look dtypes up in
    tables of native ones: a mesh read from one is written in any format, without warnings."""
    import warnings

    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=">f8")
    tri = np.array([[0, 1, 2], [0, 2, 3]], dtype=">i8")
    mesh = meshio.Mesh(pts, [("triangle", tri)])
    out = tmp_path / f"o{ext}"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_mesh(out, mesh)
    back = meshio.read(out)
    assert np.array_equal(np.asarray(back.points, float)[:, :3], pts.astype(float))
    assert np.array_equal(np.concatenate([c.data for c in back.cells if c.type == "triangle"]), tri.astype(int))
    assert mesh.points.dtype == np.dtype(">f8")  # the caller's mesh is left as it was


@pytest.mark.parametrize("ext,point,cell", [(".inp", True, True), (".obj", True, True), (".ply", False, True),
                                            (".vtu", False, False)])
def test_formats_that_drop_data_say_so(tmp_path, ext, point, cell):
    # meshio's writers of these formats drop point or cell data without a word: the write warns
    # with the arrays' names (the `fixed` array's loss spelled out), and the others stay silent.
    import warnings

    from qcsmooth.io import write_mesh

    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    mesh = meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2], [1, 3, 2]]))],
                       point_data={"fixed": np.array([1, 0, 0, 1]), "temp": np.arange(4.0)},
                       cell_data={"cid": [np.array([5, 6])]})
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        write_mesh(tmp_path / f"o{ext}", mesh)
    text = [str(w.message) for w in rec if issubclass(w.category, QcsmoothWarning)]
    said_point = [t for t in text if "no point data" in t]
    said_cell = [t for t in text if "no cell data" in t]
    assert bool(said_point) == point and bool(said_cell) == cell, text
    if point:
        assert "fixed, temp" in said_point[0] and "smoothed again" in said_point[0]
        assert not meshio.read(tmp_path / f"o{ext}").point_data  # (what the warning says)
    if cell:
        assert "cid" in said_cell[0]
