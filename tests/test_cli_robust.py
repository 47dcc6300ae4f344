"""The command line when things around it go wrong: interrupts while the outputs are written or
during start-up, closed, full or broken standard streams, option combinations that cannot do
what they say. Every message tells the truth about what was written."""

import errno
import os
import re
import signal
import subprocess
import sys
import time

import meshio
import numpy as np
import pytest

from conftest import grid_tri, tet_cube, write_mesh_file


def _files(d):
    return sorted(p.name for p in d.iterdir())


@pytest.fixture
def tri(tmp_path):
    pts, t = grid_tri(5, 0.3, seed=3)
    return write_mesh_file(tmp_path / "in.vtk", pts, [("triangle", t)])


@pytest.fixture
def dup(tmp_path):
    """A triangle mesh with one duplicated cell: smoothing warns (on stderr) and proceeds."""
    pts, t = grid_tri(5, 0.3, seed=4)
    return write_mesh_file(tmp_path / "dup.vtk", pts, [("triangle", np.vstack([t, t[7:8]]))])


def _cli(*argv, **kw):
    """Runs ``python -m qcsmooth *argv`` in a subprocess; returns the CompletedProcess."""
    return subprocess.run([sys.executable, "-m", "qcsmooth", *map(str, argv)], timeout=120, **kw)


# ---------------------------------------------------------------- interrupts and the report


def _interrupt(monkeypatch, obj, name):
    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(obj, name, stop)


def test_interrupt_while_drawing_the_report_writes_nothing(run_cli, tri, tmp_path, monkeypatch):
    """The figure is drawn before the mesh is written: Ctrl-C while drawing leaves neither (the
    mesh used to be on disk already, under 'nothing was written')."""
    from qcsmooth import report

    _interrupt(monkeypatch, report, "plot_report")
    rc, _, err = run_cli("smooth", tri, tmp_path / "o.vtk", "-m", "laplace", "-s", "1", "-q", "-r", tmp_path / "r.png")
    assert rc == 130 and err == "qcsmooth: interrupted; nothing was written\n"
    assert _files(tmp_path) == ["in.vtk"]  # no mesh, no figure, no temporary file


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_that_surfaces_as_another_error_is_still_the_interruption(run_cli, tri, tmp_path, monkeypatch, sig):
    """A signal inside an import or a C extension can come out as another exception (an
    ImportError 'initialization failed', as when SIGTERM lands while matplotlib loads): the run
    reports the interruption, not an internal error."""
    from qcsmooth import report

    def draw(*a, **k):
        try:
            os.kill(os.getpid(), sig)
            time.sleep(5)
        except KeyboardInterrupt:  # Terminated too
            raise ImportError("initialization failed") from None

    monkeypatch.setattr(report, "plot_report", draw)
    rc, _, err = run_cli("smooth", tri, tmp_path / "o.vtk", "-m", "laplace", "-s", "1", "-q", "-r", tmp_path / "r.png")
    want = "terminated" if sig == signal.SIGTERM else "interrupted"
    assert (rc, err) == (143 if sig == signal.SIGTERM else 130, f"qcsmooth: {want}; nothing was written\n")
    assert _files(tmp_path) == ["in.vtk"]


def test_interrupt_between_the_mesh_and_the_figure_says_what_was_written(run_cli, tri, tmp_path, monkeypatch):
    from qcsmooth.cli import commands

    _interrupt(monkeypatch, commands._Figure, "commit")
    out, rep = tmp_path / "o.vtk", tmp_path / "r.png"
    rc, _, err = run_cli("smooth", tri, out, "-m", "laplace", "-s", "1", "-q", "-r", rep)
    assert rc == 130
    assert err == f"qcsmooth: interrupted after writing {out}; {rep} was not written\n"
    assert _files(tmp_path) == ["in.vtk", "o.vtk"]
    assert len(meshio.read(out).points) == len(meshio.read(tri).points)


def test_interrupt_after_the_writes_says_so(run_cli, tri, tmp_path, monkeypatch):
    from qcsmooth.cli import commands

    _interrupt(monkeypatch, commands, "_print_summary")
    out, rep = tmp_path / "o.vtk", tmp_path / "r.png"
    rc, _, err = run_cli("smooth", tri, out, "-m", "laplace", "-s", "1", "-r", rep)
    assert rc == 130 and err == f"qcsmooth: interrupted after writing {out}, {rep}\n"
    assert _files(tmp_path) == ["in.vtk", "o.vtk", "r.png"]


def test_sigterm_while_drawing_the_report_in_a_real_process(tmp_path):
    """SIGTERM while the figure is drawn (after smoothing, the mesh not yet written): 143 and
    nothing on disk (the figure of a mesh this size takes seconds)."""
    pts, t = grid_tri(100, 0.2, seed=5)
    src = write_mesh_file(tmp_path / "big.vtu", pts, [("triangle", t)])
    proc = subprocess.Popen([sys.executable, "-m", "qcsmooth", "smooth", str(src), str(tmp_path / "o.vtu"),
                             "-m", "laplace", "-s", "1", "-q", "-r", str(tmp_path / "r.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not any(p.name.startswith(".qcsmooth-tmp-") and p.suffix == ".png"
                      for p in tmp_path.iterdir()):  # drawing the figure has begun
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.005)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if proc.returncode == 0:  # finished first: both written
        assert _files(tmp_path) == ["big.vtu", "o.vtu", "r.png"]
        return
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    if err == "qcsmooth: terminated; nothing was written\n":
        assert _files(tmp_path) == ["big.vtu"]
    else:  # the signal came as the files were moved into place: the message names them
        assert err.startswith("qcsmooth: terminated after writing "), err


# ---------------------------------------------------------------- the report path


@pytest.mark.parametrize("how", ["same", "relative", "symlink"])
def test_report_must_not_be_the_output(run_cli, tri, tmp_path, monkeypatch, how):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "x.svg"  # meshio writes .svg meshes, matplotlib .svg figures
    if how == "same":
        rep = out
    elif how == "relative":
        (tmp_path / "sub").mkdir()
        rep = "sub/../x.svg"
    else:
        os.symlink("x.svg", tmp_path / "link.svg")
        rep = tmp_path / "link.svg"
    rc, _, err = run_cli("smooth", tri, out, "-m", "laplace", "-s", "1", "-r", rep)
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1 and "--report" in err and "OUTPUT" in err
    assert not out.exists()


def test_report_must_not_be_the_input(run_cli, tmp_path):
    pts, t = grid_tri(4, 0.2, seed=1)
    # meshio does not read figure formats: a figure can only be the input through a link
    src = write_mesh_file(tmp_path / "in.vtk", pts, [("triangle", t)])
    os.symlink("in.vtk", tmp_path / "in.png")
    data = src.read_bytes()
    rc, _, err = run_cli("smooth", src, tmp_path / "o.vtk", "-r", tmp_path / "in.png")
    assert rc == 2 and "input" in err and len(err.strip().splitlines()) == 1
    assert src.read_bytes() == data and not (tmp_path / "o.vtk").exists()


# ---------------------------------------------------------------- standard streams


def _closed(fd):
    return lambda: os.close(fd)


def test_closed_stdout_quiet_run_succeeds(tri, tmp_path):
    p = _cli("smooth", tri, tmp_path / "o.vtk", "-q", preexec_fn=_closed(1), stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0 and p.stderr == ""
    assert (tmp_path / "o.vtk").is_file()


@pytest.mark.parametrize("opt", [[], ["--json"]])
def test_closed_stdout_keeps_the_mesh_and_says_so(tri, tmp_path, opt):
    p = _cli("smooth", tri, tmp_path / "o.vtk", *opt, preexec_fn=_closed(1), stderr=subprocess.PIPE, text=True)
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr and "internal error" not in p.stderr
    assert p.stderr.startswith("qcsmooth: error: cannot write to standard output") and "o.vtk written" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert len(meshio.read(tmp_path / "o.vtk").points) == len(meshio.read(tri).points)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_full_stdout_keeps_the_mesh_and_says_so(tri, tmp_path):
    with open("/dev/full", "w") as full:
        p = _cli("smooth", tri, tmp_path / "o.vtk", stdout=full, stderr=subprocess.PIPE, text=True)
    assert p.returncode == 1, p.stderr
    assert p.stderr == f"qcsmooth: error: cannot write to standard output: No space left on device " \
                       f"({tmp_path / 'o.vtk'} written)\n"
    assert (tmp_path / "o.vtk").is_file()


def test_closed_stderr_does_not_stop_a_run_that_warns(dup, tmp_path):
    p = _cli("smooth", dup, tmp_path / "o.vtk", "-q", preexec_fn=_closed(2), stdout=subprocess.PIPE, text=True)
    assert p.returncode == 0 and p.stdout == ""
    assert (tmp_path / "o.vtk").is_file()


def _broken_pipe():
    r, w = os.pipe()
    os.close(r)  # no reader: every write to w fails with EPIPE
    return w


def test_broken_pipes(dup, tmp_path):
    """stdout and stderr into a pipe whose reader has gone (``2>&1 | true``): a quiet run's
    warning is lost, the run succeeds; a run that prints ends with 141 (128 + SIGPIPE, as a
    tool stopped by the broken pipe), without a traceback, its mesh written."""
    w = _broken_pipe()
    try:
        p = _cli("smooth", dup, tmp_path / "q.vtk", "-q", stdout=w, stderr=w)
        assert p.returncode == 0
        assert (tmp_path / "q.vtk").is_file()
        p = _cli("smooth", dup, tmp_path / "o.vtk", stdout=w, stderr=w)
        assert p.returncode == 141
        assert (tmp_path / "o.vtk").is_file()
        p = _cli("quality", dup, stdout=w, stderr=subprocess.PIPE, text=True)
        assert p.returncode == 141 and p.stderr == ""  # not 120 ("Exception ignored ...") nor a traceback
    finally:
        os.close(w)


def test_stdout_failure_in_process_is_not_an_internal_error(run_cli, tri, tmp_path, monkeypatch):
    """The same inside a Python process (no file descriptor to redirect)."""

    class Full:
        encoding = "utf-8"

        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self):
            pass

        def isatty(self):
            return False

    monkeypatch.setattr(sys, "stdout", Full())
    rc, _, err = run_cli("smooth", tri, tmp_path / "o.vtk", "-m", "laplace", "-s", "1")
    assert rc == 1 and "cannot write to standard output: No space left on device" in err
    assert (tmp_path / "o.vtk").is_file()


# ---------------------------------------------------------------- Ctrl-C during start-up


#: The light modules run before qcsmooth.cli.main can hold signals back: their own imports
#: are the only code of qcsmooth a start-up interrupt may stop.
_LIGHT = re.compile(r"qcsmooth/(__init__|__main__|cli/__init__)\.py$")


def _before_the_entry_point(err: str) -> bool:
    """Whether ``err`` is the traceback of an interrupt that came before qcsmooth.cli.main
    started: in the interpreter's own start-up (``site``, the ``-m`` runner, the standard
    library they import, import hooks of installed packages) or in the module-level imports of
    the light modules, never in numpy, meshio, the core or the rest of qcsmooth (the
    imports the entry point holds signals back for)."""
    frames = re.findall(r'File "([^"]+)", line \d+, in (\S+)', err)
    if not frames:
        return False
    for path, func in frames:
        if "qcsmooth" in path:
            if not (_LIGHT.search(path.replace("\\", "/")) and func == "<module>"):
                return False
        elif "-packages" in path and "_distutils_hack" not in path:
            return False
    return True


def test_ctrl_c_during_start_up(tmp_path):
    """SIGINT within the first 0.3 s (the imports of numpy, meshio, the core, rich): exit status
    130 and one line, never a traceback (a KeyboardInterrupt, or numpy's ImportError wrapping
    it); 0 if the run had already finished. A signal before Python installs its own handler
    kills the interpreter (-SIGINT, nothing printed), as for any program."""
    import sys as _sys

    # (The package's names load lazily, so the entry point runs before numpy, meshio and the
    # core: it holds the signals back while they load.)
    probe = subprocess.run([_sys.executable, "-c", "import sys, qcsmooth.cli; print('numpy' in sys.modules)"],
                           capture_output=True, text=True, timeout=60)
    assert probe.stdout.strip() == "False", probe.stdout + probe.stderr
    pts, t = grid_tri(5, 0.3, seed=3)
    src = write_mesh_file(tmp_path / "in.vtk", pts, [("triangle", t)])
    for delay in (0.0, 0.03, 0.06, 0.1, 0.15, 0.2, 0.3):
        out = tmp_path / f"o{delay}.vtk"
        proc = subprocess.Popen([_sys.executable, "-m", "qcsmooth", "smooth", str(src), str(out), "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        rc = proc.returncode
        if (rc == -signal.SIGINT and err == "") or (rc in (1, -signal.SIGINT) and _before_the_entry_point(err)):
            continue  # the interpreter was stopped before the entry point ran
        assert "Traceback" not in err, (delay, err)
        assert rc in (0, 130), (delay, rc, err)
        if rc == 130:
            assert err == "qcsmooth: interrupted; nothing was written\n", (delay, err)
            assert not out.exists()


def test_entry_point_holds_signals_back_during_its_imports(monkeypatch, capsys):
    """qcsmooth.cli.main imports the command line with SIGINT held back: a Ctrl-C during the
    import is honoured after it, with 130 and one line."""
    import qcsmooth.cli as cli

    import builtins

    real_import = builtins.__import__

    def importing(name, globals=None, locals=None, fromlist=(), level=0):
        if fromlist and "app" in fromlist and (globals or {}).get("__name__") == "qcsmooth.cli":
            signal.raise_signal(signal.SIGINT)  # Ctrl-C in the middle of the heavy imports
        return real_import(name, globals, locals, fromlist, level)

    monkeypatch.setattr("builtins.__import__", importing)
    rc = cli.main(["smooth", "in.vtk", "out.vtk"])
    assert rc == 130
    assert capsys.readouterr().err == "qcsmooth: interrupted; nothing was written\n"


# ---------------------------------------------------------------- option combinations


def test_only_below_with_plain_laplace_is_refused(run_cli, tri, tmp_path):
    rc, _, err = run_cli("smooth", tri, tmp_path / "o.vtk", "-m", "laplace", "--only-below", "30")
    assert rc == 2 and "--only-below" in err and "-m laplace" in err and "smart-laplace" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o.vtk").exists()


def test_only_below_is_honoured_by_smart_laplace(run_cli, tri, tmp_path):
    """What the refusal points to: smart-laplace with a threshold below every star moves nothing."""
    rc, _, err = run_cli("smooth", tri, tmp_path / "o.vtk", "-m", "smart-laplace", "--only-below", "0.001", "-q")
    assert rc == 0, err
    np.testing.assert_array_equal(meshio.read(tmp_path / "o.vtk").points, meshio.read(tri).points)


@pytest.mark.parametrize("args, words", [
    (["--threads", "1025"], ["--threads", "1024", "every core"]),
    (["--threads", "0"], ["--threads", ">= 1"]),
    (["-s", "99999999999999999999"], ["-s/--sweeps", "at most"]),
    (["--joint", "1001"], ["--joint", "1000"]),
])
def test_limits_speak_of_the_cli_options(run_cli, tri, tmp_path, args, words):
    rc, _, err = run_cli("smooth", tri, tmp_path / "o.vtk", *args)
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "None" not in err  # the Python API's wording (threads=None)
    for w in words:
        assert w in err, (w, err)


def test_criterion_of_other_cells_is_a_usage_error(run_cli, tmp_path):
    """-c with a criterion of none of the mesh's element kinds: exit status 2, as --measure."""
    from qcsmooth._api import optimal_available

    if not optimal_available():
        pytest.skip("no optimal placement in this build")
    p, t = tet_cube(2, 0.1, seed=2)
    tets = write_mesh_file(tmp_path / "t.vtk", p, [("tetra", t)])
    for crit in ("min-angle", "min-mean-ratio,min-angle:0.5"):
        rc, _, err = run_cli("smooth", tets, tmp_path / "o.vtk", "-c", crit, "-q")
        assert rc == 2 and "min-angle" in err and "tetra" in err and len(err.strip().splitlines()) == 1, err
    rc, _, err = run_cli("smooth", tets, tmp_path / "o.vtk", "-m", "smart-laplace", "--measure", "min-angle", "-q")
    assert rc == 2, err
    pts, tri = grid_tri(4, 0.2, seed=1)
    tris = write_mesh_file(tmp_path / "tri.vtk", pts, [("triangle", tri)])
    rc, _, err = run_cli("smooth", tris, tmp_path / "o.vtk", "-c", "min-dihedral", "-q")
    assert rc == 2 and "min-dihedral" in err, err
    assert not (tmp_path / "o.vtk").exists()


def test_demo_refuses_an_empty_directory_name(run_cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_cli("demo", "--out", "", "-q")
    assert rc == 2 and "--out" in err and len(err.strip().splitlines()) == 1
    assert _files(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_commands_import_is_not_lost(monkeypatch, sig):
    # A signal that lands while the command line's heavy modules load is held back and raised
    # once they have loaded (raised inside the import, importlib could drop it and the run
    # would go on to write its output).
    import importlib.abc

    from qcsmooth.cli import Terminated, app

    class SignalOnImport(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == "qcsmooth.cli.commands":
                os.kill(os.getpid(), sig)
            return None

    import qcsmooth.cli

    monkeypatch.delitem(sys.modules, "qcsmooth.cli.commands", raising=False)
    monkeypatch.delattr(qcsmooth.cli, "commands", raising=False)
    monkeypatch.setattr(sys, "meta_path", [SignalOnImport(), *sys.meta_path])
    previous = signal.getsignal(sig)
    want = Terminated if sig == signal.SIGTERM else KeyboardInterrupt
    with pytest.raises(want):
        app._import_commands()
    assert "qcsmooth.cli.commands" in sys.modules
    assert signal.getsignal(sig) == previous  # the run's handler is back
