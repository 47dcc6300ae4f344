"""The command line behind :func:`qcsmooth.cli.main`: the parser, the dispatch to
:mod:`qcsmooth.cli.commands` and the exit statuses (see :mod:`qcsmooth.cli`)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings
from typing import Any, List, NoReturn, Optional, Sequence

from .. import __version__
from .._api import (DEFAULT_METHOD, DEFAULT_SWEEPS, DEFAULT_TOL, FALLBACK_METHOD, MAX_JOINT, MAX_SURFACE_TOLERANCE,
                    MAX_SWEEPS, MAX_THREADS, METHODS)
from ..errors import InvalidOptionError, QcsmoothError, QcsmoothWarning
from . import (EXIT_BROKEN_PIPE, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED, EXIT_USAGE,
               PROG, Terminated, UsageError, streams)
from . import _say

class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``qcsmooth: error: ...`` and exit status 2."""

    def error(self, message: str) -> NoReturn:
        hint = f" (see '{self.prog} --help')"
        if not _quiet_rank():
            _say(f"{PROG}: error: {message}{hint}\n")
        raise SystemExit(EXIT_USAGE)


def _quiet_rank() -> bool:
    """Whether this process is a rank other than 0 of a `--distributed` MPI job (the rank from
    the launcher's environment: MPI has not started while the command line is parsed), which
    prints nothing: a usage error is printed once."""
    if "--distributed" not in sys.argv:
        return False
    from ..distributed.cli import quiet_rank

    return quiet_rank()


def _int_in(lo: int, hi: int, note: str = ""):
    """An argparse type: a whole number in [lo, hi] (``note`` follows the range in the message)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}{note}, got {v}")
        if v > hi:
            shown = text if len(text) <= 30 else text[:27] + "..."
            raise argparse.ArgumentTypeError(f"must be at most {hi}{note}, got {shown}")
        return v

    return parse


def _float_where(ok, must: str, not_a_number=lambda text: f"'{text}' is not a number"):
    """An argparse type: a float for which ``ok`` holds (else "must ..., got TEXT")."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(not_a_number(text)) from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"must {must}, got {text}")
        return v

    return parse


_nonneg_float = _float_where(lambda v: v >= 0 and v != float("inf"), "be a finite number >= 0")
_surface_tolerance = _float_where(lambda v: 0 < v <= MAX_SURFACE_TOLERANCE,
                                  f"be in (0, {MAX_SURFACE_TOLERANCE:g}]",
                                  lambda text: f"expected a number, got {text!r}")
_finite_float = _float_where(lambda v: v == v and v not in (float("inf"), float("-inf")), "be a finite number")


_SMOOTH_EPILOG = """\
examples:
  qcsmooth smooth in.vtk out.vtk                      combined (default), 20 sweeps
  qcsmooth smooth in.msh out.vtu -m optimal -c min-angle
  qcsmooth smooth in.vtk out.vtk -m optimal -c "min-angle,max-aspect-ratio:0.5"
  qcsmooth smooth in.mesh out.mesh --fixed corners.txt --report before_after.png
  qcsmooth smooth tangled.vtk out.vtk --allow-inverted -q
  qcsmooth smooth in.vtk out.vtk -m optimal --json > run.json

The domain never changes unless --surface-tolerance allows it: the boundary stays (with
--boundary slide, the default, its vertices on flat sides, facets and straight feature edges
slide within them; with --surface-tolerance EPS, vertices of smooth curved boundary parts may
also leave the surface by at most EPS times their local edge length). Vertices with a nonzero
point-data value 'fixed', those named by --fixed, and the vertices of vertex/line cells (and
of triangles next to tetrahedra), which are carried through unchanged, never move. Point and
cell data are kept.
The output format follows the extension of OUTPUT; OUTPUT is written atomically.
Methods: laplace, smart-laplace, optimal, combined; `qcsmooth criteria` lists the
criteria of -c, `qcsmooth measures` the measures of --measure.
Default: combined, the best worst element for its time on the benchmarks (BENCHMARKS.md, README "Defaults").
"""

_MAIN_EPILOG = """\
examples:
  qcsmooth demo --out out/demo                 smooth the shipped example mesh
  qcsmooth quality mesh.vtk                    quality statistics of a mesh
  qcsmooth smooth mesh.vtk smoothed.vtk -m optimal --report compare.png
  qcsmooth report mesh.vtk smoothed.vtk -o compare.png
  qcsmooth criteria                            what `-m optimal -c NAME` can optimise

exit status: 0 success, 1 bad input or an output that cannot be written (stdout included;
the files already written are named), 2 bad usage, 3 internal error, 130 interrupted,
141 stdout closed by its reader (broken pipe), 143 terminated; an interrupted run leaves
no output behind
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``qcsmooth``."""
    fmt = argparse.RawDescriptionHelpFormatter
    p = _Parser(
        prog=PROG,
        description="Mesh smoothing by optimal point placement (triangle, quad and tetrahedral meshes).",
        epilog=_MAIN_EPILOG,
        formatter_class=fmt,
    )
    p.add_argument("-V", "--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    s = sub.add_parser(
        "smooth",
        help="smooth a mesh file and write the result",
        description="Smooth the free vertices of INPUT and write OUTPUT; prints the quality before and after.",
        epilog=_SMOOTH_EPILOG,
        formatter_class=fmt,
    )
    s.add_argument("input", metavar="INPUT", help="mesh file (any format meshio reads)")
    s.add_argument("output", metavar="OUTPUT", help="mesh file to write (format from the extension)")
    s.add_argument("-m", "--method", choices=METHODS, default=None, metavar="METHOD",
                   help=f"{', '.join(METHODS)} (default: {DEFAULT_METHOD}; {FALLBACK_METHOD} in builds without optimal placement)")
    s.add_argument("--measure", metavar="NAME",
                   help="quality measure judged by smart-laplace (default: min-angle, or min-dihedral for tets)")
    s.add_argument("-c", "--criterion", metavar="SPEC",
                   help="criterion of optimal/combined: NAME or NAME:WEIGHT,NAME:WEIGHT (default: min-angle, "
                   "min-mean-ratio for tets)")
    s.add_argument("-s", "--sweeps", type=_int_in(1, MAX_SWEEPS), default=DEFAULT_SWEEPS, metavar="N",
                   help=f"maximum number of sweeps (default: {DEFAULT_SWEEPS}; combined: of each of its two phases; "
                   "joint steps add at most 5 after each of their batches)")
    s.add_argument("--tol", type=_nonneg_float, default=DEFAULT_TOL, metavar="T",
                   help=f"stop when no vertex moves more than T times its local edge length (default: {DEFAULT_TOL:g})")
    s.add_argument("-f", "--fixed", metavar="ARRAY_OR_FILE",
                   help="more fixed vertices: a text file of vertex indices, or the name of a point-data array (nonzero = fixed)")
    s.add_argument("--only-below", type=_finite_float, metavar="X",
                   help="only smooth vertices whose star's worst quality is worse than X: in the measure's unit "
                   "for smart-laplace, in the criterion's for optimal and combined (both of combined's "
                   "stages); plain laplace has no threshold")
    s.add_argument("--boundary", choices=("fixed", "slide"), default="slide",
                   help="fixed: the boundary stays; slide: optimal/combined also slide boundary vertices within "
                   "their flat sides, facets and straight feature edges (the domain is unchanged) (default: slide)")
    s.add_argument("--surface-tolerance", type=_surface_tolerance, metavar="EPS",
                   help="curved boundaries (with --boundary slide): a boundary vertex on a smooth curved part "
                   "(no two of its boundary faces more than 45 degrees apart) may leave the input surface by at "
                   f"most EPS times its local edge length, EPS in (0, {MAX_SURFACE_TOLERANCE:g}]; "
                   "corners and ridges stay (default: curved boundaries stay)")
    s.add_argument("--threads", type=_int_in(1, MAX_THREADS, " (leave --threads out to use every core)"), metavar="N",
                   help="threads of the sweeps, at most 1024 (default: every core); the output is the same for any N")
    s.add_argument("--joint", type=_int_in(0, MAX_JOINT), default=None, metavar="N",
                   help="optimal/combined: after the sweeps stop, up to N joint steps (the free "
                   "vertices around the worst cells move together, kept only if those cells' worst gets better), "
                   "each batch followed by at most 5 more sweeps; lifts worst elements on which one-vertex placements stall, as "
                   "on structured quad grids (default: 5 for -m optimal on triangle, quad and mixed meshes "
                   "without --only-below, 0 otherwise)")
    s.add_argument("--allow-inverted", action="store_true",
                   help="accept inverted input elements and leave them (and their vertices) alone")
    s.add_argument("--distributed", action="store_true",
                   help="run on every rank of an MPI job (mpirun -n P qcsmooth smooth IN OUT --distributed): "
                   "the mesh is cut with METIS, the output is bit-identical to the one-process run; a .pvtu "
                   "INPUT/OUTPUT is read and written piece by piece (needs the mpi extra)")
    s.add_argument("-r", "--report", metavar="PNG",
                   help="also write a before/after figure (not OUTPUT nor INPUT; written with OUTPUT: an "
                   "interrupted run leaves neither)")
    s.add_argument("-q", "--quiet", action="store_true", help="print nothing but warnings and errors")
    s.add_argument("--json", action="store_true",
                   help="print the run summary (sweeps, time, moves, worst before/after, placements, quality) "
                        "as JSON on stdout instead of tables")

    q = sub.add_parser(
        "quality",
        help="print quality statistics of a mesh",
        description="Per-measure min / 5th, 50th, 95th percentiles / mean / max, inverted and degenerate "
                    "elements, and the worst element ids (cell ids count all cells of the file).",
        epilog="examples:\n  qcsmooth quality mesh.vtk\n  qcsmooth quality mesh.msh --json > quality.json\n",
        formatter_class=fmt,
    )
    q.add_argument("input", metavar="INPUT", help="mesh file")
    q.add_argument("--json", action="store_true", help="print JSON instead of a table")

    r = sub.add_parser(
        "report",
        help="draw a quality figure of one mesh or a before/after pair",
        description="Planar meshes: the mesh coloured by each element's smallest angle with the worst 1% "
                    "outlined, and angle histograms; tetrahedral meshes: a dihedral-angle histogram (log counts, "
                    "the worst 1% marked), a table of key measures and a 3D picture of the worst tets and their "
                    "neighbourhoods. With two inputs, both are shown, the histograms overlaid, and the 3D "
                    "pictures show the first input's worst tets in both.",
        epilog="examples:\n  qcsmooth report mesh.vtk -o mesh.png\n  qcsmooth report before.vtk after.vtk -o compare.png\n",
        formatter_class=fmt,
    )
    r.add_argument("inputs", metavar="INPUT", nargs="+", help="one or two mesh files")
    r.add_argument("-o", "--output", metavar="PNG", required=True, help="figure to write (.png, .pdf, .svg)")
    r.add_argument("-q", "--quiet", action="store_true", help="print nothing but warnings and errors")

    c = sub.add_parser(
        "criteria",
        help="list the criteria optimal placement can optimise",
        description="Criteria of `smooth -m optimal -c NAME`: element kinds, dimension, whether the "
                    "criterion is quasi-convex (then the optimum found is global), description.",
        epilog="examples:\n  qcsmooth criteria\n  qcsmooth criteria --json\n",
        formatter_class=fmt,
    )
    c.add_argument("--json", action="store_true", help="print JSON")

    m = sub.add_parser(
        "measures",
        help="list the element quality measures",
        description="Quality measures of `quality`, `report` and `smooth --measure`.",
        epilog="examples:\n  qcsmooth measures\n  qcsmooth measures --json\n",
        formatter_class=fmt,
    )
    m.add_argument("--json", action="store_true", help="print JSON")

    d = sub.add_parser(
        "demo",
        help="smooth the shipped example mesh",
        description="Smooth the shipped example (a plate with a hole, interior vertices randomly perturbed) "
                    "with optimal placement (min-angle) and write DIR/smoothed.vtk and DIR/before_after.png.",
        epilog="examples:\n  qcsmooth demo\n  qcsmooth demo --out out/demo\n",
        formatter_class=fmt,
    )
    d.add_argument("-o", "--out", metavar="DIR", default="qcsmooth-demo", help="output directory (default: qcsmooth-demo)")
    d.add_argument("-q", "--quiet", action="store_true", help="print nothing but warnings and errors")
    return p


def _install_warning_printer(stream) -> object:
    original = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, QcsmoothWarning):
            stream.write(f"{PROG}: warning: {message}\n")
        else:
            original(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    return original


def _attach_negative_numbers(argv: list[str]) -> list[str]:
    """``--opt -1e-3`` as ``--opt=-1e-3`` (``-o -1e-3`` as ``-o-1e-3``): argparse takes a token
    that starts with '-' for an option unless it looks like a plain negative number (``-1``,
    ``-0.5``, not ``-1e-3``).
    A token that parses as a float is never one of the CLI's options, so after an option it is
    that option's value (or, after a flag, a usage error either way)."""
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        long_opt = prev.startswith("--") and "=" not in prev and prev != "--"
        short_opt = len(prev) == 2 and prev[0] == "-" and prev[1].isalpha()
        if tok.startswith("-") and (long_opt or short_opt) and _is_float(tok):
            out[-1] = f"{prev}={tok}" if long_opt else prev + tok
        else:
            out.append(tok)
    return out


def _is_float(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Runs the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status.
    (The console script calls :func:`qcsmooth.cli.main`, which imports this module with Ctrl-C
    and SIGTERM held back.)"""
    run = streams.begin()
    parser = build_parser()
    argv = list(argv) if argv is not None else sys.argv[1:]
    try:
        args = parser.parse_args(_attach_negative_numbers(argv))
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USAGE
    if not args.command:
        parser.print_help(run.err)  # type: ignore[arg-type]
        return EXIT_USAGE
    def command() -> int:
        commands = _import_commands()
        if args.command == "smooth":
            commands.check_report_path(args)
        if getattr(args, "distributed", False):
            from ..distributed.cli import cmd_smooth_distributed

            return cmd_smooth_distributed(args)
        return getattr(commands, f"cmd_{args.command}")(args)

    if getattr(args, "distributed", False):
        from ..distributed.cli import quiet_rank

        class _Quiet:
            def write(self, text: str) -> int:
                return len(text)

            def flush(self) -> None:
                pass

        status = _run_guarded(command, lambda: _Quiet() if quiet_rank() else run.err)
    else:
        status = _run_guarded(command, lambda: run.err)
    return _stdout_status(run, status)


def _stdout_status(run: "streams.Run", status: int) -> int:
    """``status``, or the status of a standard output that could not be written: 141 when its
    reader went away (as for tools a broken pipe stops), else 1 with one line on stderr. The
    run itself went on: what it wrote is on disk, and the message says so."""
    if run.out.error is None:
        return status
    if run.out.broken_pipe:
        return status if status != EXIT_OK else EXIT_BROKEN_PIPE
    run.err.write(f"{PROG}: error: cannot write to standard output: {run.out.reason()}{streams.written_note(run)}\n")
    return status if status != EXIT_OK else EXIT_INPUT


#: The signals the run's handlers raised on. A signal that lands inside an import or a C
#: extension can surface as another exception (an ImportError "initialization failed", say):
#: a failure after one is still reported as the interruption it is.
_SIGNALLED: List[int] = []


def _catch(sig: int, exc: type) -> Optional[object]:
    """Makes ``sig`` raise ``exc`` in the main thread, recorded in :data:`_SIGNALLED`: SIGTERM
    (``kill``, ``timeout``, a batch scheduler) raises :class:`Terminated`, so that a run stops
    as on Ctrl-C and leaves no temporary files behind (by default the process died at once,
    leaving a write's temporary directory next to OUTPUT); Ctrl-C raises KeyboardInterrupt as
    by default. Returns the previous handler, or None when it cannot be installed."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):  # noqa: ARG001
        _SIGNALLED.append(signum)
        raise exc()

    try:
        return signal.signal(sig, handler)
    except (ValueError, OSError):
        return None


def _import_commands() -> Any:
    """Imports :mod:`qcsmooth.cli.commands` (meshio, rich, the core) with Ctrl-C and SIGTERM
    held back, then raises what arrived meanwhile: an interrupt raised inside an import can be
    lost (importlib ignores exceptions in its callbacks), and the run would go on."""
    from . import hold_signals

    pending: List[int] = []
    held = hold_signals(pending)
    try:
        from . import commands
    finally:
        for sig, handler in held.items():
            if handler is not None:
                signal.signal(sig, handler)  # type: ignore[arg-type]
    if pending:
        _SIGNALLED.append(pending[-1])
        raise Terminated() if signal.SIGTERM in pending else KeyboardInterrupt()
    return commands


def _interrupted(stream) -> int:
    """The message and exit status of a run stopped by the last recorded signal."""
    terminated = _SIGNALLED[-1] == signal.SIGTERM
    stream().write(streams.interrupted_message(terminated))
    return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED


def _run_guarded(fn, stream) -> int:
    """Runs ``fn`` with the error handling of :func:`main`; messages go to ``stream()``. An
    error or an interrupt that comes once some of the run's outputs are written says which."""
    original = _install_warning_printer(streams.current.err)
    _SIGNALLED.clear()
    previous_term = _catch(signal.SIGTERM, Terminated)
    previous_int = _catch(signal.SIGINT, KeyboardInterrupt)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", QcsmoothWarning)
            return fn()
    except KeyboardInterrupt as exc:  # Terminated too
        terminated = isinstance(exc, Terminated)
        stream().write(streams.interrupted_message(terminated))
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    except UsageError as exc:
        stream().write(f"{PROG}: error: {exc}\n")
        return EXIT_USAGE
    except InvalidOptionError as exc:
        stream().write(f"{PROG}: error: {_line(exc)}\n")
        return EXIT_USAGE
    except QcsmoothError as exc:
        if _SIGNALLED:
            return _interrupted(stream)
        stream().write(f"{PROG}: error: {_line(exc)}{streams.written_note()}\n")
        return EXIT_INPUT
    except MemoryError:
        stream().write(f"{PROG}: error: out of memory{streams.written_note()}\n")
        return EXIT_INPUT
    except Exception as exc:  # a bug: one line; QCSMOOTH_DEBUG=1 shows the traceback
        if _SIGNALLED:
            # (what a signal inside an import or an extension became)
            return _interrupted(stream)
        if os.environ.get("QCSMOOTH_DEBUG"):
            raise
        stream().write(f"{PROG}: internal error: {type(exc).__name__}: {_line(exc)}{streams.written_note()} "
                       "(please report it; QCSMOOTH_DEBUG=1 shows the traceback)\n")
        return EXIT_INTERNAL
    finally:
        warnings.showwarning = original  # type: ignore[assignment]
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
        if previous_int is not None:
            signal.signal(signal.SIGINT, previous_int)


def _line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


__all__: List[str] = ["main", "build_parser"]
