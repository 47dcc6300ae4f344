"""The README's usage examples run as written (in a scratch directory with examples/)."""

import re
import shlex
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"


def _blocks(lang):
    text = README.read_text()
    return [m.group(1) for m in re.finditer(rf"```{lang}\n(.*?)```", text, flags=re.S)]


def _cli_lines():
    lines = []
    for block in _blocks("sh"):
        lines += [ln.strip() for ln in block.splitlines() if ln.strip().startswith("qcsmooth ")]
    return lines


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_readme_keeps_the_two_setup_commands():
    text = README.read_text()
    assert re.search(r"^make demo\b", text, flags=re.M) and re.search(r"^make test\b", text, flags=re.M)


def test_readme_cli_examples_run(scratch, run_cli):
    from qcsmooth._api import optimal_available

    lines = _cli_lines()
    assert len(lines) >= 5
    if any("-m optimal" in ln for ln in lines) and not optimal_available():
        pytest.skip("the README uses -m optimal, which this build does not have")
    for line in lines:
        argv = shlex.split(line)[1:]
        rc, out, err = run_cli(*argv)
        assert rc == 0, f"{line}: {err}"
    assert (scratch / "out" / "demo" / "smoothed.vtk").is_file()
    assert (scratch / "compare.png").is_file() and (scratch / "report.png").is_file()


def test_readme_python_examples_run(scratch, capsys):
    blocks = _blocks("python")
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
    assert (scratch / "plate_smoothed.vtu").is_file()


def test_readme_option_table_matches_the_parser(run_cli):
    rc, helptext, _ = run_cli("smooth", "--help")
    text = README.read_text()
    for flag in re.findall(r"^\| `(-[^`]+)`", text, flags=re.M):
        for part in re.split(r"[ ,]+", flag):
            if part.startswith("-"):
                assert part in helptext, part


def test_example_scripts_run(scratch):
    import runpy
    import sys

    scripts = sorted((scratch / "examples").glob("*.py"))
    assert scripts
    for script in scripts:
        argv = sys.argv
        sys.argv = [str(script), str(scratch / "out")]
        try:
            runpy.run_path(str(script), run_name="__main__")
        finally:
            sys.argv = argv
    assert (scratch / "out" / "plate_compare.png").is_file()
