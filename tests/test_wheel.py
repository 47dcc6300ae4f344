"""The wheel of `make wheel` (skipped until it is built): its tags and metadata, and that it
installs into a fresh virtual environment with no Rust toolchain on PATH and runs the demo."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
WHEELS = sorted((ROOT / "dist").glob("qcsmooth-*.whl"), key=lambda p: p.stat().st_mtime)

needs_wheel = pytest.mark.skipif(not WHEELS, reason="no wheel in dist/ (run `make wheel`)")


def _wheel() -> Path:
    return WHEELS[-1]


def _metadata(whl: Path) -> str:
    with zipfile.ZipFile(whl) as z:
        (name,) = [n for n in z.namelist() if n.endswith(".dist-info/METADATA")]
        return z.read(name).decode()


def test_requires_python_is_the_abi3_minimum():
    """pyproject's requires-python is the stable-ABI version pyo3 builds the extension for."""
    import re

    tomllib = pytest.importorskip("tomllib")
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text())
    features = cargo["workspace"]["dependencies"]["pyo3"]["features"]
    (abi3,) = [f for f in features if f.startswith("abi3-py")]
    minor = int(re.fullmatch(r"abi3-py3(\d+)", abi3).group(1))
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["requires-python"] == f">=3.{minor}"
    for lic in project["license-files"]:
        assert (ROOT / lic).is_file(), lic


@needs_wheel
def test_wheel_tags_and_metadata():
    whl = _wheel()
    name, version, py, abi, platform = whl.stem.split("-")
    assert name == "qcsmooth" and py == "cp39" and abi == "abi3", whl.name
    assert "linux" in platform, whl.name
    meta = _metadata(whl)
    assert "Requires-Python: >=3.9" in meta
    assert "License-Expression: MIT OR Apache-2.0" in meta
    for dep in ("numpy", "meshio", "matplotlib", "rich"):
        assert f"Requires-Dist: {dep}" in meta, dep
    assert "Classifier: Programming Language :: Rust" in meta
    with zipfile.ZipFile(whl) as z:
        names = z.namelist()
    for lic in ("LICENSE-MIT", "LICENSE-APACHE"):
        assert any(n.endswith(f"/licenses/{lic}") for n in names), lic
    assert any(n.startswith("qcsmooth/_core") and n.endswith(".so") for n in names)
    assert "qcsmooth/data/perturbed_plate.vtk" in names


#: pip's words for an unreachable package index (then the install test is skipped, not failed).
_OFFLINE = ("Failed to establish a new connection", "Temporary failure in name resolution", "NewConnectionError",
            "ProxyError", "Network is unreachable")


def _path_without_rust() -> str:
    keep = []
    for d in os.environ.get("PATH", "").split(os.pathsep):
        if not d or any(Path(d, tool).exists() for tool in ("cargo", "rustc", "rustup")):
            continue
        keep.append(d)
    return os.pathsep.join(keep)


@needs_wheel
def test_wheel_installs_and_runs_without_rust(tmp_path):
    path = _path_without_rust()
    assert shutil.which("cargo", path=path) is None and shutil.which("rustc", path=path) is None
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("CARGO", "RUSTUP", "RUSTC", "VIRTUAL_ENV", "PYTHON", "MATURIN"))}
    env["PATH"] = path
    venv = tmp_path / "venv"
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(venv)], check=True, env=env, cwd=tmp_path)
    py = venv / "bin" / "python"
    # Binary packages only: nothing may be compiled on the way in.
    pip = subprocess.run([str(py), "-m", "pip", "install", "-q", "--only-binary=:all:", str(_wheel())],
                         env=env, cwd=tmp_path, capture_output=True, text=True)
    if pip.returncode != 0 and any(m in pip.stderr for m in _OFFLINE):
        pytest.skip("the runtime dependencies cannot be downloaded here (no package index reachable)")
    assert pip.returncode == 0, pip.stderr[-2000:]
    where = subprocess.run([str(py), "-c", "import qcsmooth, qcsmooth._core; print(qcsmooth._core.__file__)"],
                           env=env, cwd=tmp_path, capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where).resolve().is_relative_to(venv.resolve()), where  # not the source tree
    out_dir = tmp_path / "demo"
    demo = subprocess.run([str(venv / "bin" / "qcsmooth"), "demo", "--out", str(out_dir)],
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert demo.returncode == 0, demo.stderr
    assert "min-angle" in demo.stdout and "wrote" in demo.stdout
    assert (out_dir / "smoothed.vtk").stat().st_size > 0
    assert (out_dir / "before_after.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
