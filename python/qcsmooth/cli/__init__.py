"""The ``qcsmooth`` command line: ``main(argv=None) -> int``.

Subcommands: ``smooth``, ``quality``, ``report``, ``criteria``, ``measures``, ``demo``.
Exit status: 0 success, 1 bad input (file, mesh) or an output that cannot be written (standard
output included), 2 usage (options), 3 internal error, 130 interrupted (Ctrl-C), 141 standard
output closed by its reader (broken pipe), 143 terminated (SIGTERM). An interrupted run leaves
no output behind; when it is stopped while its outputs are being moved into place, the message
names the files that were written.

This module is the console script's entry point and stays light: :func:`main` makes Ctrl-C and
SIGTERM wait while the rest of the command line (numpy, meshio, the compiled core, rich) is
imported, then runs it (:mod:`qcsmooth.cli.app`), so that an interrupt during start-up ends
with its exit status and one line, never a traceback.
"""

import sys

try:  # the C module behind `signal`, which imports enum: nothing here may cost time
    import _signal as _sig
except ImportError:  # pragma: no cover  (interpreters without it)
    import signal as _sig  # type: ignore[no-redef]

PROG = "qcsmooth"

#: The environment variables in which MPI launchers give a process its rank (MPICH's Hydra and
#: Intel MPI PMI_RANK, PMIx PMIX_RANK, Open MPI OMPI_COMM_WORLD_RANK, MVAPICH
#: MV2_COMM_WORLD_RANK).
RANK_VARIABLES = ("PMI_RANK", "PMIX_RANK", "OMPI_COMM_WORLD_RANK", "MV2_COMM_WORLD_RANK")

EXIT_OK = 0
EXIT_INPUT = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (exit status 143; like Ctrl-C, nothing is left behind)."""


class UsageError(Exception):
    """A problem with the command line itself (exit status 2)."""


def _raise_terminated(signum: int, frame: object) -> None:  # noqa: ARG001
    raise Terminated()


def _set(sig: int, handler: object) -> object:
    """Installs ``handler`` for ``sig``; returns the previous one (SIG_DFL when Python did not
    know it), or None when it cannot be installed (ValueError: not the main thread)."""
    try:
        previous = _sig.signal(sig, handler)
    except (ValueError, OSError):
        return None
    return _sig.SIG_DFL if previous is None else previous


def _say(text: str) -> None:
    """Writes ``text`` on stderr if it can (a closed or broken stderr is no reason to fail)."""
    try:
        sys.stderr.write(text)
        sys.stderr.flush()
    except Exception:  # noqa: BLE001  (None, closed, broken pipe, full disk)
        pass


def launcher_rank() -> "int | None":
    """This process's rank as its MPI launcher set it in the environment, without starting MPI
    (None outside a launcher): known before the command line is even parsed."""
    import os

    for name in RANK_VARIABLES:
        value = os.environ.get(name, "").strip()
        if value.isdigit():
            return int(value)
    return None


def _other_rank(argv: "Sequence[str] | None") -> bool:
    """Whether this is a rank other than 0 of a ``--distributed`` run, as the MPI launcher's
    environment says (such ranks print nothing; see ``qcsmooth.distributed.cli``)."""
    args = sys.argv[1:] if argv is None else argv
    rank = launcher_rank() if "--distributed" in args else None
    return rank is not None and rank != 0


def hold_signals(pending: "list[int]") -> "dict[int, object]":
    """Makes Ctrl-C and SIGTERM append their number to ``pending`` instead of acting; returns
    the previous handlers (None for a signal whose handler cannot be set: not the main
    thread)."""
    return {sig: _set(sig, lambda signum, frame: pending.append(signum)) for sig in (_sig.SIGINT, _sig.SIGTERM)}


def main(argv: "Sequence[str] | None" = None) -> int:
    """Runs the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    pending: "list[int]" = []
    sigint, sigterm = _sig.SIGINT, _sig.SIGTERM
    # Held back while the rest is imported (None: not the main thread, nothing installed).
    previous = hold_signals(pending)
    try:
        try:
            from . import app  # the heavy imports
        finally:
            if previous[sigint] is not None:
                _set(sigint, previous[sigint])
            if previous[sigterm] is not None:
                _set(sigterm, _raise_terminated)
        if pending:
            terminated = sigterm in pending
            if not _other_rank(argv):
                _say(f"{PROG}: {'terminated' if terminated else 'interrupted'}; nothing was written\n")
            return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
        try:
            return app.main(argv)
        except KeyboardInterrupt as exc:  # between app.main's own handlers and this frame
            from . import streams

            if not _other_rank(argv):
                _say(streams.interrupted_message(isinstance(exc, Terminated)))
            return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    finally:
        if previous[sigterm] is not None:
            _set(sigterm, previous[sigterm])


def __getattr__(name: str) -> object:
    # build_parser and the rest of the command line, imported when first asked for.
    if name in ("build_parser",):
        from . import app

        return getattr(app, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["main", "build_parser", "UsageError", "Terminated"]
