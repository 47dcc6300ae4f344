"""Cell-block handling and criterion parsing (pure Python)."""

import meshio
import numpy as np
import pytest

from qcsmooth import InvalidOptionError, UnsupportedCellError, parse_criterion
from qcsmooth._cells import normalize_cells, split_blocks


def test_single_array_with_three_columns_means_triangles():
    pts = np.zeros((4, 2))
    (kind, data), = normalize_cells(np.array([[0, 1, 2], [0, 2, 3]]), pts)
    assert kind == "triangle" and data.dtype == np.int64 and data.shape == (2, 3)


def test_four_columns_in_2d_means_quads():
    (kind, _), = normalize_cells(np.array([[0, 1, 2, 3]]), np.random.default_rng(0).random((4, 2)))
    assert kind == "quad"


def test_four_columns_on_planar_3d_points_means_quads():
    pts = np.array([[0, 0, 0], [1, 0, 1], [1, 1, 2], [0, 1, 1], [0.5, 0.5, 1.0]], float)  # plane z = x + y
    (kind, _), = normalize_cells([[0, 1, 2, 3]], pts)
    assert kind == "quad"


def test_four_columns_on_solid_points_means_tetrahedra():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    (kind, _), = normalize_cells(np.array([[0, 1, 2, 3]]), pts)
    assert kind == "tetra"


def test_dict_and_list_forms_keep_order():
    pts = np.zeros((6, 2))
    tri, quad = np.array([[0, 1, 2]]), np.array([[2, 3, 4, 5]])
    a = normalize_cells({"quad": quad, "triangle": tri}, pts)
    b = normalize_cells([("quad", quad), ("triangle", tri)], pts)
    c = normalize_cells([meshio.CellBlock("quad", quad), meshio.CellBlock("triangle", tri)], pts)
    for blocks in (a, b, c):
        assert [k for k, _ in blocks] == ["quad", "triangle"]


def test_unknown_kind_is_refused_by_name():
    with pytest.raises(UnsupportedCellError, match="hexahedron"):
        normalize_cells({"hexahedron": np.zeros((1, 8), int)}, np.zeros((8, 3)))


def test_every_refused_kind_is_named_and_second_order_meshes_get_a_hint():
    # A gmsh second-order box: tetra10 with triangle6 boundary faces, no linear cell at all.
    blocks = [("triangle6", np.zeros((5, 6), int)), ("tetra10", np.zeros((7, 10), int)),
              ("triangle6", np.zeros((2, 6), int)), ("vertex", np.zeros((1, 1), int))]
    with pytest.raises(UnsupportedCellError) as e:
        split_blocks(blocks)
    msg = str(e.value)
    assert "'triangle6' (7 cells), 'tetra10' (7 cells)" in msg
    assert "tetrahedral mesh" in msg and "first-order" in msg and "\n" not in msg
    # A planar mesh with a hexahedron-free unsupported kind: no second-order hint.
    with pytest.raises(UnsupportedCellError) as e:
        split_blocks([("triangle", np.zeros((1, 3), int)), ("polygon", np.zeros((1, 5), int))])
    assert "'polygon' (1 cell)" in str(e.value) and "planar mesh" in str(e.value)
    assert "first-order" not in str(e.value)


def test_wrong_width_and_non_integer_cells_are_refused():
    with pytest.raises(InvalidOptionError, match="3 vertex indices"):
        normalize_cells({"triangle": np.zeros((2, 4), int)}, np.zeros((4, 2)))
    with pytest.raises(InvalidOptionError, match="integer"):
        normalize_cells({"triangle": np.array([[0.5, 1, 2]])}, np.zeros((4, 2)))
    with pytest.raises(InvalidOptionError):
        normalize_cells(np.zeros((3, 5), int), np.zeros((5, 2)))


def test_integral_float_cells_are_accepted():
    (_, data), = normalize_cells({"triangle": np.array([[0.0, 1.0, 2.0]])}, np.zeros((3, 2)))
    assert data.dtype == np.int64 and data.tolist() == [[0, 1, 2]]


def test_split_planar_keeps_lines_and_vertices_as_features():
    blocks = [
        meshio.CellBlock("line", np.array([[0, 1], [1, 2]])),
        meshio.CellBlock("triangle", np.array([[0, 1, 3], [1, 2, 3]])),
        meshio.CellBlock("vertex", np.array([[4]])),
        meshio.CellBlock("quad", np.array([[3, 4, 5, 6]])),
    ]
    s = split_blocks(blocks)
    assert [k for k, _ in s.blocks] == ["triangle", "quad"]
    assert [i for i, _, _ in s.carried] == [0, 2]
    # Global cell ids: 2 lines come first, then 2 triangles, 1 vertex, 1 quad.
    assert s.cell_ids.tolist() == [2, 3, 5]
    assert s.feature_vertices().tolist() == [0, 1, 2, 4]


def test_split_tetra_mesh_carries_triangles():
    blocks = [("triangle", np.array([[0, 1, 2]])), ("tetra", np.array([[0, 1, 2, 3]]))]
    s = split_blocks(blocks)
    assert [k for k, _ in s.blocks] == ["tetra"]
    assert s.feature_vertices().tolist() == [0, 1, 2]


@pytest.mark.parametrize("kind", ["hexahedron", "triangle6", "wedge", "line3", "pyramid"])
def test_split_refuses_other_cell_types_naming_them(kind):
    with pytest.raises(UnsupportedCellError, match=kind):
        split_blocks([("triangle", np.array([[0, 1, 2]])), (kind, np.zeros((1, 6), int))])


def test_split_ignores_empty_unknown_blocks():
    s = split_blocks([("triangle", np.array([[0, 1, 2]])), ("hexahedron", np.zeros((0, 8), int))])
    assert len(s.blocks) == 1


@pytest.mark.parametrize(
    "spec, expected",
    [
        ("min-angle", [("min-angle", 1.0)]),
        ("min-angle,max-aspect-ratio:0.5", [("min-angle", 1.0), ("max-aspect-ratio", 0.5)]),
        (" min-angle : 2 , area:1e-3 ", [("min-angle", 2.0), ("area", 1e-3)]),
        ([("min-angle", 1), ("max-angle", 0.25)], [("min-angle", 1.0), ("max-angle", 0.25)]),
        (["min-angle"], [("min-angle", 1.0)]),
        (None, None),
    ],
)
def test_parse_criterion(spec, expected):
    assert parse_criterion(spec) == expected


@pytest.mark.parametrize("spec", ["", ",", "min-angle,", "min-angle:x", "min-angle:0", "min-angle:-1",
                                  "min-angle:nan", "min-angle:inf", ":1", [("a", "b")], 5])
def test_parse_criterion_rejects(spec):
    with pytest.raises(InvalidOptionError):
        parse_criterion(spec)
