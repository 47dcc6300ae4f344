"""Smoothing with the criteria solved by the lifting (max-angle, max-circumradius), through the
Python API and the CLI: every element stays valid, the worst value never gets worse (measured
here from plain vector geometry), and runs are deterministic (bit-identical output)."""

import meshio
import numpy as np
import pytest

import qcsmooth
from conftest import grid_tri, signed_areas
from qcsmooth.report import corner_angles

CRITERIA = ["max-angle", "max-circumradius", "max-angle,min-angle"]


def _has(name):
    return all(any(c["name"] == n for c in qcsmooth.criteria()) for n in name.split(","))


def _circumradius_rel(pts, tri, ref):
    """Each triangle's circumradius over that of the equilateral triangle of side its
    reference length `ref` (as the core normalises size criteria)."""
    p = pts[tri]
    la = np.linalg.norm(p[:, 1] - p[:, 2], axis=1)
    lb = np.linalg.norm(p[:, 2] - p[:, 0], axis=1)
    lc = np.linalg.norm(p[:, 0] - p[:, 1], axis=1)
    area = signed_areas(pts, tri)
    return (la * lb * lc / (4 * area)) / (ref / np.sqrt(3.0))


def _reference_lengths(pts, tri):
    """Per cell: the mean over its vertices of the vertex's mean incident edge length."""
    e = np.sort(np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    length = np.linalg.norm(pts[e[:, 0]] - pts[e[:, 1]], axis=1)
    tot = np.bincount(e.ravel(), weights=np.repeat(length, 2), minlength=len(pts))
    cnt = np.bincount(e.ravel(), minlength=len(pts))
    hv = tot / np.maximum(cnt, 1)
    return hv[tri].mean(axis=1)


def _worst(crit, pts, tri):
    if crit.startswith("max-angle"):
        return corner_angles(pts, tri).max()
    return None


@pytest.mark.parametrize("crit", CRITERIA)
def test_api_smoothing_by_the_lifting(crit):
    if not _has(crit):
        pytest.skip(f"{crit} not in this build")
    pts, tri = grid_tri(7, 0.4, seed=31)
    new, rep = qcsmooth.smooth(pts, tri, method="optimal", criterion=crit, sweeps=4, boundary="fixed")
    again, _ = qcsmooth.smooth(pts, tri, method="optimal", criterion=crit, sweeps=4, boundary="fixed")
    assert np.array_equal(new, again)  # deterministic, bit for bit
    assert np.all(signed_areas(new, tri) > 0)
    assert rep.moved > 0
    assert rep.worst_after <= rep.worst_before + 1e-12 * abs(rep.worst_before)
    before, after = _worst(crit, pts, tri), _worst(crit, new, tri)
    if crit == "max-angle":
        assert after <= before + 1e-9
        assert after < before - 1.0  # it really improves this mesh
        assert rep.worst_after == pytest.approx(after, abs=1e-6)
    if crit == "max-circumradius":
        # Relative to the cells' reference lengths, frozen at the input.
        ref = _reference_lengths(pts, tri)
        r0, r1 = _circumradius_rel(pts, tri, ref).max(), _circumradius_rel(new, tri, ref).max()
        assert r1 <= r0 + 1e-9 and r1 < r0
        assert rep.worst_after == pytest.approx(r1, rel=1e-9)


@pytest.mark.parametrize("crit", ["max-angle", "max-circumradius"])
def test_cli_smoothing_by_the_lifting(run_cli, tmp_path, crit):
    if not _has(crit):
        pytest.skip(f"{crit} not in this build")
    pts, tri = grid_tri(6, 0.4, seed=32)
    src = tmp_path / "in.vtu"
    meshio.write(src, meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)]))
    outs = []
    for k in range(2):
        dst = tmp_path / f"out{k}.vtu"
        rc, out, err = run_cli("smooth", src, dst, "-m", "optimal", "-c", crit, "-s", "3", "--json")
        assert rc == 0, err
        outs.append(meshio.read(dst).points)
    assert np.array_equal(outs[0], outs[1])
    new = outs[0][:, :2]
    assert np.all(signed_areas(new, tri) > 0)
    if crit == "max-angle":
        assert corner_angles(new, tri).max() <= corner_angles(pts, tri).max() + 1e-9
