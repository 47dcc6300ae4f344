"""Optimal min-angle smoothing against its peers on gmsh meshes (graded, non-convex, holed,
randomly perturbed): it must reach a minimum angle at least as high as Laplacian, smart
Laplacian and gmsh's Laplace2D and Relocate2D, with the same fixed boundary, and never invert.
The angles are measured independently of qcsmooth (numpy, in bench/peers.py)."""
import sys
from pathlib import Path

import pytest

gmsh = pytest.importorskip("gmsh")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import peers  # noqa: E402

PEERS = ["laplace", "smart-laplace", "gmsh-Laplace2D", "gmsh-Relocate2D"]


@pytest.mark.parametrize("name,h", [("holed-plate", 0.08), ("l-shape", 0.06), ("graded-disk", 0.12)])
@pytest.mark.parametrize("seed", [1, 2])
def test_min_angle_beats_every_peer_and_never_inverts(name, h, seed):
    r = peers.run_case(name, h, seed=seed)
    for ours in ("optimal", "combined"):
        angle, inverted = r[ours]
        assert inverted == 0, f"{ours} inverted {inverted} triangles"
        for peer in PEERS:
            assert angle >= r[peer][0] - 1e-9, f"{ours} {angle:.4f} < {peer} {r[peer][0]:.4f} on {name}"
        assert angle > r["input"][0]
