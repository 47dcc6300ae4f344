"""The type stubs of the compiled module match it, and the Python defaults match the core's."""

import ast
from pathlib import Path

import numpy as np

import qcsmooth
from qcsmooth import _core
from conftest import grid_tri

STUB = Path(qcsmooth.__file__).with_name("_core.pyi")


def _stub_names():
    tree = ast.parse(STUB.read_text())
    top, mesh = set(), set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            if node.name == "Mesh":
                for item in node.body:
                    if isinstance(item, ast.FunctionDef) and not item.name.startswith("__"):
                        mesh.add(item.name)
                    elif isinstance(item, ast.AnnAssign):
                        mesh.add(item.target.id)
            top.add(node.name)
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
    typed_dicts = {"SweepStats", "SmoothResult", "Diagnostics", "MeasureInfo", "CriterionInfo"}
    return top - typed_dicts, mesh


def test_stub_lists_exactly_the_module_api():
    top, mesh = _stub_names()
    public = {n for n in dir(_core) if not n.startswith("_")}
    assert top == public
    assert mesh == {n for n in dir(_core.Mesh) if not n.startswith("_")}


def test_package_reexports_every_error():
    for name in dir(_core):
        if name.endswith("Error"):
            assert getattr(qcsmooth, name) is getattr(_core, name)
            assert issubclass(getattr(qcsmooth, name), qcsmooth.QcsmoothError)
    assert issubclass(qcsmooth.QcsmoothError, ValueError)
    assert issubclass(qcsmooth.MeshFileError, qcsmooth.QcsmoothError)


def test_python_defaults_match_the_core():
    """The Python API uses the core's sweep budget and tolerance; its method and boundary
    defaults are its own (combined with sliding boundaries on triangles)."""
    pts, tri = grid_tri(4, 0.3, seed=1)
    run = _core.Mesh(pts, [("triangle", tri)]).smooth(method="laplace", tol=0.0)
    assert run["stop"] == "sweeps" and len(run["sweeps"]) == qcsmooth.DEFAULT_SWEEPS
    a = _core.Mesh(pts, [("triangle", tri)])
    a.smooth(method=qcsmooth.default_method(["triangle"]), boundary="slide")
    b, _ = qcsmooth.smooth(pts, tri)
    assert np.array_equal(a.points(), b)  # same sweeps and tol by default
    c = _core.Mesh(pts, [("triangle", tri)])
    c.smooth(method=qcsmooth.default_method(["triangle"]), sweeps=qcsmooth.DEFAULT_SWEEPS,
             tol=qcsmooth.DEFAULT_TOL, boundary="slide")
    assert np.array_equal(a.points(), c.points())
