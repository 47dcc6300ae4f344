"""What one run of the command line prints and writes.

* :class:`SafeStream` wraps stdout or stderr so that printing never stops a run: a closed
  stream (``>&-``: ``sys.stdout`` is None), a full disk (``> /dev/full``) or a reader that went
  away (broken pipe) is recorded on the first failure, and later output is dropped. The run goes
  on (the mesh is smoothed and written) and :mod:`qcsmooth.cli.app` turns a failure of stdout
  into the exit status (1, or 141 for a broken pipe) with one line on stderr.
* :class:`Run` remembers the files the run may write, as they were when it started, so that
  every message (interrupted, error, stdout failure) says exactly which of them were written:
  a file counts as written when it is not the file it was at the start (the writes replace
  their targets by renaming a new file over them).
"""

from __future__ import annotations

import errno
import os
import sys
from typing import Any, List, Optional, Tuple

from . import PROG


def _silence(stream: Any) -> None:
    """Points the file descriptor of a failed stream at /dev/null, so that the interpreter's
    last flush of what is still buffered does not fail again at exit ("Exception ignored ...",
    exit status 120)."""
    try:
        fd = stream.fileno()
        devnull = os.open(os.devnull, os.O_WRONLY)
    except Exception:  # noqa: BLE001  (no file descriptor: an in-memory stream)
        return
    try:
        os.dup2(devnull, fd)
    except OSError:
        pass
    finally:
        os.close(devnull)


class SafeStream:
    """A text stream whose writes never raise; ``error`` is the first failure (None: none)."""

    def __init__(self, stream: Any):
        self.stream = stream
        self.error: Optional[BaseException] = None

    def write(self, text: str) -> int:
        if self.error is None and text:
            if self.stream is None:
                self.error = OSError(errno.EBADF, "it is closed")
            else:
                try:
                    self.stream.write(text)
                    self.stream.flush()
                except (OSError, ValueError, AttributeError) as exc:  # ValueError: a closed file
                    self.error = exc
                    _silence(self.stream)
        return len(text)

    def flush(self) -> None:
        if self.error is None and self.stream is not None:
            try:
                self.stream.flush()
            except (OSError, ValueError, AttributeError) as exc:
                self.error = exc
                _silence(self.stream)

    def isatty(self) -> bool:
        if self.error is not None or self.stream is None:
            return False
        try:
            return bool(self.stream.isatty())
        except Exception:  # noqa: BLE001
            return False

    @property
    def encoding(self) -> str:
        return getattr(self.stream, "encoding", None) or "utf-8"

    @property
    def broken_pipe(self) -> bool:
        """Whether the stream failed because its reader went away."""
        return isinstance(self.error, BrokenPipeError) or getattr(self.error, "errno", None) == errno.EPIPE

    def reason(self) -> str:
        """The failure in a few words."""
        exc = self.error
        if exc is None:
            return ""
        if isinstance(exc, OSError) and exc.strerror:
            return exc.strerror
        if isinstance(exc, ValueError):
            return "it is closed"
        return " ".join(str(exc).split()) or type(exc).__name__


def _identity(path: str) -> Optional[Tuple[int, int, int, int]]:
    try:
        st = os.lstat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_mtime_ns, st.st_size)


class Run:
    """The standard streams of one run and the files it may write."""

    def __init__(self, stdout: Any = None, stderr: Any = None):
        self.out = SafeStream(stdout)
        self.err = SafeStream(stderr)
        self._outputs: List[Tuple[str, Optional[Tuple[int, int, int, int]]]] = []

    def expect(self, *paths: Any) -> None:
        """Records ``paths`` as files this run may write, as they are now."""
        for p in paths:
            self._outputs.append((str(p), _identity(str(p))))

    def written(self) -> List[str]:
        """The expected files that have been written since :meth:`expect`."""
        return [p for p, ident in self._outputs if _identity(p) != ident]

    def not_written(self) -> List[str]:
        done = set(self.written())
        return [p for p, _ in self._outputs if p not in done]


#: The run in progress (:func:`begin` starts a new one).
current = Run(sys.stdout, sys.stderr)


def begin() -> Run:
    """Starts a run on the present ``sys.stdout`` and ``sys.stderr``."""
    global current
    current = Run(sys.stdout, sys.stderr)
    return current


def written_note(run: Optional[Run] = None) -> str:
    """`` (wrote A, B)`` when the run wrote files, else ``""``: for error messages."""
    run = run or current
    done = run.written()
    return f" ({', '.join(done)} written)" if done else ""


def interrupted_message(terminated: bool, run: Optional[Run] = None) -> str:
    """The line printed when a run is interrupted: what it wrote, truthfully."""
    run = run or current
    word = "terminated" if terminated else "interrupted"
    done = run.written()
    if not done:
        return f"{PROG}: {word}; nothing was written\n"
    missing = run.not_written()
    rest = f"; {', '.join(missing)} {'was' if len(missing) == 1 else 'were'} not written" if missing else ""
    return f"{PROG}: {word} after writing {', '.join(done)}{rest}\n"


__all__ = ["SafeStream", "Run", "begin", "current", "interrupted_message", "written_note"]
