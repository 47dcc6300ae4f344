"""Implementations of the ``qcsmooth`` subcommands (each returns an exit status)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional

import numpy as np

from .. import _api
from .._cells import parse_criterion, split_blocks
from ..errors import MeshFileError, QcsmoothError, UnknownFormatError
from ..io import check_writable, companion_files, fixed_vertices, output_format, read_mesh, write_mesh
from . import PROG, UsageError, streams

#: Runs shorter than this (seconds) get no progress bar.
PROGRESS_DELAY = 1.0


def _stdout() -> streams.SafeStream:
    """The run's standard output: writing to it never raises (a closed or full stdout, a broken
    pipe; the run goes on and its exit status says so, see :mod:`qcsmooth.cli.streams`)."""
    run = streams.current
    if run.out.stream is not sys.stdout:  # called outside a run of main (sys.stdout replaced since)
        run.out = streams.SafeStream(sys.stdout)
    return run.out


def _console(quiet: bool = False):
    from rich.console import Console

    out = _stdout()
    tty = out.isatty()
    # Pipes and files get a wide table rather than wrapped cells.
    width = None if tty else max(160, shutil.get_terminal_size((160, 24)).columns)
    return Console(file=out, width=width, quiet=quiet, highlight=False, soft_wrap=False)


def _worst_text(stats: Dict[str, Any]) -> str:
    worst = stats.get("worst", float("nan"))
    return f"{worst:.4g}" if isinstance(worst, float) else str(worst)


class _ProgressBar:
    """Progress callback that shows a rich progress bar once a run has taken PROGRESS_DELAY s."""

    def __init__(self, console: Any, total: int, enabled: bool, label: str):
        self.console = console
        self.total = max(int(total), 1)
        self.enabled = enabled
        self.label = label
        self.start = time.monotonic()
        self.bar: Any = None
        self.task: Any = None

    def __call__(self, stats: Dict[str, Any]) -> Optional[bool]:
        if not self.enabled:
            return None
        if self.bar is None and time.monotonic() - self.start >= PROGRESS_DELAY:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self.bar = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("sweeps  worst {task.fields[worst]}  moved {task.fields[moved]}"),
                TimeRemainingColumn(),
                console=self.console,
                transient=True,
            )
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=self.total, worst="-", moved="-")
        if self.bar is not None:
            self.bar.update(self.task, completed=int(stats.get("sweep", 0)), worst=_worst_text(stats),
                            moved=str(stats.get("moved", "-")))
        return None

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


class _SweepLines:
    """Progress callback that writes one line per sweep to standard error, for runs whose
    standard output is no terminal but whose progress is wanted (an MPI job's rank 0: the
    launcher forwards its output through a pipe)."""

    def __init__(self, total: int, label: str):
        self.total, self.label = max(int(total), 1), label

    def __call__(self, stats: Dict[str, Any]) -> Optional[bool]:
        streams.current.err.write(f"{PROG}: {self.label}: sweep {int(stats.get('sweep', 0))} (at most {self.total}): "
                                  f"worst {_worst_text(stats)}, {stats.get('moved', '-')} moved\n")
        return None

    def close(self) -> None:
        pass


@contextlib.contextmanager
def _progress(console: Any, total: int, quiet: bool, label: str, lines: bool = False) -> Iterator[Any]:
    """The run's progress callback: a bar on a terminal; with ``lines``, elsewhere a line per
    sweep on standard error."""
    tty = _stdout().isatty()
    bar = _SweepLines(total, label) if lines and not quiet and not tty else \
        _ProgressBar(console, total, enabled=not quiet and tty, label=label)
    try:
        yield bar
    finally:
        bar.close()


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _check_output(input_path: str, output_path: str) -> None:
    try:
        output_format(output_path)
    except UnknownFormatError as exc:
        raise UsageError(str(exc)) from None
    ins = companion_files(input_path)
    for out in companion_files(output_path):
        for src in ins:
            if _same_file(Path(src), Path(out)):
                raise UsageError(f"OUTPUT '{output_path}' would overwrite the input; choose another file name")
    _check_output_dir(output_path)


def _check_output_dir(output_path: str) -> None:
    parent = Path(output_path).parent
    if not parent.is_dir():
        raise MeshFileError(f"cannot write '{output_path}': directory '{parent}' does not exist")


def _check_figure_path(path: str) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    from matplotlib.backend_bases import FigureCanvasBase

    ext = Path(path).suffix.lower().lstrip(".")
    formats = FigureCanvasBase.get_supported_filetypes()
    if ext not in formats:
        raise UsageError(f"cannot tell the figure format of '{path}'; use one of: .{' .'.join(sorted(formats))}")
    if not Path(path).parent.is_dir():
        raise MeshFileError(f"cannot write '{path}': directory '{Path(path).parent}' does not exist")


class _Figure:
    """A figure drawn into a temporary file in its target's directory; :meth:`commit` moves it
    into place (``os.replace``), :meth:`discard` removes it. Drawing first and committing last
    lets a run write its mesh and its figure together: interrupted or failing before, it leaves
    neither."""

    def __init__(self, items: List[Any], path: str, title: Optional[str] = None):
        from ..report import plot_report

        self.path = path
        self.target = Path(path)
        try:
            fd, self.tmp = tempfile.mkstemp(prefix=".qcsmooth-tmp-", suffix=self.target.suffix,
                                            dir=self.target.parent)
        except OSError as exc:
            raise MeshFileError(f"cannot write '{path}': {exc.strerror or exc}") from None
        os.close(fd)
        try:
            plot_report(items, self.tmp, title=title)
        except OSError as exc:
            self.discard()
            raise MeshFileError(f"cannot write '{path}': {exc.strerror or exc}") from None
        except BaseException:
            self.discard()
            raise

    def commit(self) -> None:
        if self.tmp is None:
            return
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self.tmp, 0o666 & ~umask)
            os.replace(self.tmp, self.target)
        except OSError as exc:
            self.discard()
            raise MeshFileError(f"cannot write '{self.path}': {exc.strerror or exc}") from None
        self.tmp = None

    def discard(self) -> None:
        if self.tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.tmp)
            self.tmp = None


def _write_figure(items: List[Any], path: str, title: Optional[str] = None) -> None:
    """Writes the figure atomically (temporary file in the target directory, then os.replace)."""
    fig = _Figure(items, path, title=title)
    try:
        fig.commit()
    finally:
        fig.discard()


def check_report_path(args: Any) -> None:
    """``smooth --report PATH``: refuses a figure that would overwrite OUTPUT or INPUT (the same
    file, also through symbolic links and relative paths, as OUTPUT is checked against INPUT)."""
    if not getattr(args, "report", None):
        return
    report = Path(args.report)
    for out in companion_files(args.output):
        if _same_file(report, Path(out)):
            raise UsageError(f"--report '{args.report}' is the same file as OUTPUT '{args.output}'; "
                             "choose another file name for the figure")
    for src in companion_files(args.input):
        if _same_file(report, Path(src)):
            raise UsageError(f"--report '{args.report}' would overwrite the input; choose another file name")


def _figure_input(label: str, mesh: Any, q: Any) -> Any:
    from ..report import FigureInput

    split = split_blocks(mesh.cells)
    return FigureInput(label=label, points=np.asarray(mesh.points, dtype=np.float64), blocks=split.blocks, quality=q)


def _print_summary(console: Any, report: Any, before: Any, after: Any, title: str,
                   summary: Optional[Dict[str, Any]] = None) -> None:
    from ..report import quality_table
    from .summary import run_summary, summary_lines

    extra = report.judged_by if report.judged_by in before.values else None
    console.print(quality_table(before, after, title=title, extra=extra))
    if summary is None:
        summary = run_summary(report, before, after)
    for line in summary_lines(summary):
        console.print(line)
    if report.on_margin:
        ids = ", ".join(str(v) for v in report.on_margin[:10])
        more = f" ... ({len(report.on_margin)} in all)" if len(report.on_margin) > 10 else ""
        if "quad" in getattr(before, "kinds", ()):
            # (a quad's angles do not bound its edge ratio: with one edge shrunk to a point it
            # is a triangle whose corners are all good angles)
            remedy = ("on quads angle criteria do not keep an edge from shrinking there; mixing in a size "
                      "criterion that does, such as -c min-angle,min-width:0.5 or min-angle,min-inradius:1, avoids that.")
        else:
            remedy = "a shape criterion such as min-angle avoids that."
        console.print(
            f"note: {len(report.on_margin)} vertices ended on the safety margin inside their star's kernel "
            f"(vertex {ids}{more}): the criterion would push them onto the kernel's boundary, where an "
            f"element would flatten; {remedy}"
        )
    if report.approximate:
        console.print(f"note: {report.approximate} placements could only be solved approximately; "
                      "those vertices were left where they were.")


def _check_criterion_applies(criterion: Any, kinds: List[str]) -> None:
    """A criterion none of the mesh's element kinds has is a usage error (exit status 2), as an
    inapplicable --measure is; mixtures of kinds are left to the core, which knows which planar
    criteria a mixed triangle/quad mesh takes."""
    if criterion is None or not kinds:
        return
    names = [criterion] if isinstance(criterion, str) else [n for n, _ in criterion]
    known = {c["name"]: c for c in _api.criteria()}
    for name in names:
        c = known.get(str(name).strip())
        if c is None:
            continue  # the core names the unknown ones
        applies = set(c.get("kinds", []))
        if applies and not applies.intersection(kinds):
            raise UsageError(f"criterion '{c['name']}' does not apply to {', '.join(kinds)} cells "
                             f"(it applies to {', '.join(c.get('kinds', []))}); `qcsmooth criteria` lists them")


def cmd_smooth(args: Any) -> int:
    t_start = time.perf_counter()
    as_json = bool(getattr(args, "json", False))
    # With --json, stdout carries the JSON alone (warnings and errors go to stderr).
    console = _console(args.quiet or as_json)
    _check_output(args.input, args.output)
    if args.report:
        _check_figure_path(args.report)
        check_report_path(args)
    criterion = parse_criterion(args.criterion)
    if criterion is not None and args.method in ("laplace", "smart-laplace"):
        raise UsageError(f"--criterion is used by -m optimal and -m combined, not by -m {args.method} (use --measure)")
    if args.measure is not None and args.method == "optimal":
        raise UsageError("--measure is used by -m smart-laplace, -m laplace (its report) and the Laplacian phase of "
                         "-m combined, not by -m optimal (use --criterion)")
    if args.only_below is not None and args.method == "laplace":
        raise UsageError("--only-below is used by -m smart-laplace, -m optimal and -m combined, not by -m laplace "
                         "(plain Laplacian smoothing has no quality threshold: every free vertex moves; "
                         "-m smart-laplace honours --only-below)")
    if args.surface_tolerance is not None:
        if args.method in ("laplace", "smart-laplace"):
            raise UsageError(f"--surface-tolerance is used by -m optimal and -m combined, not by -m {args.method}")
        if args.boundary != "slide":
            raise UsageError("--surface-tolerance needs --boundary slide")
    run = streams.current
    run.expect(*companion_files(args.output), *([args.report] if args.report else []))
    mesh = read_mesh(args.input)
    check_writable(args.output, mesh)
    extra_fixed = fixed_vertices(mesh, args.fixed)
    # A quiet run without --json or a figure prints nothing: the quality reports are skipped.
    reported = not args.quiet or as_json or bool(args.report)
    before = _api.quality_mesh(mesh) if reported else None
    kinds = before.kinds if before is not None else [k for k, d in split_blocks(mesh.cells).blocks if len(d)]
    method = args.method or _api.default_method(kinds, criterion)
    if method in ("optimal", "combined"):
        _check_criterion_applies(criterion, kinds)
    with _progress(console, args.sweeps, args.quiet or as_json, method) as bar:
        out, report = _api.smooth_mesh_into(
            mesh, False, method=method, measure=args.measure, criterion=criterion, sweeps=args.sweeps,
            tol=args.tol, fixed=extra_fixed, only_below=args.only_below, allow_inverted=args.allow_inverted,
            progress=bar, boundary=args.boundary, surface_tolerance=args.surface_tolerance,
            threads=args.threads, joint=args.joint,
        )
    if before is None:
        write_mesh(args.output, out)
        return 0
    after = _api.quality_mesh(out)
    # The figure is drawn first and moved into place right after the mesh: a run interrupted
    # (or failing) before leaves neither file.
    figure = _Figure([_figure_input("before", mesh, before), _figure_input("after", out, after)],
                     args.report) if args.report else None
    try:
        write_mesh(args.output, out)
        if figure is not None:
            figure.commit()
    finally:
        if figure is not None:
            figure.discard()
    written = [str(p) for p in companion_files(args.output)] + ([args.report] if args.report else [])
    from .summary import run_summary

    summary = run_summary(report, before, after, input=str(args.input), output=str(args.output), written=written,
                          seconds_total=time.perf_counter() - t_start)
    if as_json:
        _stdout().write(json.dumps(summary, indent=2) + "\n")
        return 0
    _print_summary(console, report, before, after, title=f"{args.input} -> {args.output}", summary=summary)
    console.print(f"wrote {', '.join(written)}")
    return 0


def _stats_table(q: Any, title: str) -> Any:
    from rich import box
    from rich.table import Table

    from ..report import fmt

    t = Table(title=title, box=box.SIMPLE_HEAD, title_justify="left", pad_edge=False,
              caption="better: + higher is better, - lower is better; worst cells: worst first", caption_justify="left")
    t.add_column("measure", no_wrap=True)
    t.add_column("unit", no_wrap=True)
    t.add_column("better", justify="center", no_wrap=True)
    for col in ("min", "p5", "p50", "mean", "p95", "max"):
        t.add_column(col, justify="right", no_wrap=True)
    t.add_column("worst cells", no_wrap=True)
    for name, s in q.stats.items():
        t.add_row(name, s.unit, "+" if s.higher_is_better else "-",
                  *(fmt(getattr(s, a), s.unit) for a in ("min", "p5", "p50", "mean", "p95", "max")),
                  ", ".join(str(i) for i in s.worst))
    return t


def _ids(lst: List[int], limit: int = 10) -> str:
    shown = ", ".join(str(i) for i in lst[:limit])
    return shown + (f" ... ({len(lst)} in all)" if len(lst) > limit else "")


def cmd_quality(args: Any) -> int:
    mesh = read_mesh(args.input)
    q = _api.quality_mesh(mesh)
    if args.json:
        data = {"file": str(args.input), **q.to_dict()}
        _stdout().write(json.dumps(data, indent=2) + "\n")
        return 0
    console = _console()
    kinds = ", ".join(f"{n} {k}" for k, n in q.kind_counts.items())
    console.print(f"{args.input}: {q.n_vertices} vertices, {q.n_cells} cells ({kinds}), dimension {q.dim}")
    vk = q.diagnostics.get("vertex_kinds", {})
    if vk:
        console.print("vertices: " + ", ".join(f"{n} {k}" for k, n in vk.items() if n))
    console.print(_stats_table(q, title="element quality"))
    console.print(f"inverted: {q.n_inverted}" + (f" (cells {_ids(q.inverted)})" if q.inverted else ""))
    console.print(f"degenerate: {q.n_degenerate}" + (f" (cells {_ids(q.degenerate)})" if q.degenerate else ""))
    if q.duplicates:
        console.print(f"duplicate: {len(q.duplicates)} (cells {_ids(q.duplicates)})")
    return 0


def cmd_report(args: Any) -> int:
    if len(args.inputs) > 2:
        raise UsageError(f"report takes one or two INPUT files, got {len(args.inputs)}")
    _check_figure_path(args.output)
    for path in args.inputs:
        if _same_file(Path(path), Path(args.output)):
            raise UsageError(f"-o '{args.output}' would overwrite the input '{path}'; choose another file name")
    streams.current.expect(args.output)
    items = []
    for i, path in enumerate(args.inputs):
        mesh = read_mesh(path)
        q = _api.quality_mesh(mesh)
        label = Path(path).name
        if len(args.inputs) == 2 and Path(args.inputs[0]).name == Path(args.inputs[1]).name:
            label = ("before", "after")[i]
        items.append(_figure_input(label, mesh, q))
    if len(items) == 2 and (("tetra" in items[0].quality.kinds) != ("tetra" in items[1].quality.kinds)):
        raise QcsmoothError("cannot compare a planar mesh with a tetrahedral one")
    _write_figure(items, args.output)
    if not args.quiet:
        console = _console()
        from ..report import quality_table

        before = items[0].quality
        after = items[1].quality if len(items) == 2 else None
        console.print(quality_table(before, after, title=" -> ".join(args.inputs)))
        console.print(f"wrote {args.output}")
    return 0


def cmd_criteria(args: Any) -> int:
    crits = _api.criteria()
    if args.json:
        _stdout().write(json.dumps(crits, indent=2) + "\n")
        return 0
    console = _console()
    if not crits:
        console.print("This build has no optimisation criteria: -m optimal and -m combined are unavailable.")
        return 0
    from rich import box
    from rich.table import Table

    t = Table(box=box.SIMPLE_HEAD, pad_edge=False)
    for col in ("criterion", "kinds", "dims", "quasi-convex", "description"):
        t.add_column(col)
    for c in crits:
        t.add_row(str(c["name"]), ", ".join(c.get("kinds", [])), ", ".join(str(d) for d in c.get("dims", [])),
                  "yes" if c.get("quasi_convex") else ("no (exact by lifting)" if c.get("liftable") else "no (local optimum)"),
                  str(c.get("description", "")))
    console.print(t)
    console.print("Use them as `qcsmooth smooth IN OUT -m optimal -c NAME[:WEIGHT][,NAME:WEIGHT...]`; "
                  "quasi-convex criteria are solved to their global optimum.")
    return 0


def cmd_measures(args: Any) -> int:
    ms = _api.measures()
    if args.json:
        _stdout().write(json.dumps(ms, indent=2) + "\n")
        return 0
    from rich import box
    from rich.table import Table

    t = Table(box=box.SIMPLE_HEAD, pad_edge=False)
    for col in ("measure", "kinds", "unit", "better", "description"):
        t.add_column(col)
    for m in ms:
        t.add_row(str(m["name"]), ", ".join(m.get("kinds", [])), str(m.get("unit", "")),
                  "higher" if m.get("higher_is_better") else "lower", str(m.get("description", "")))
    _console().print(t)
    return 0


def cmd_demo(args: Any) -> int:
    from ..demo import demo_mesh

    if not str(args.out).strip():
        raise UsageError("--out needs a directory name, got an empty one")
    console = _console(args.quiet)
    out_dir = Path(args.out)
    smoothed = out_dir / "smoothed.vtk"
    figure_path = out_dir / "before_after.png"
    streams.current.expect(smoothed, figure_path)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MeshFileError(f"cannot create '{out_dir}': {exc.strerror or exc}") from None
    mesh = demo_mesh()
    names = [c["name"] for c in _api.criteria()]
    if _api.optimal_available():
        # combined: smart-Laplacian sweeps, then optimal placement on the worst stars (on this
        # mesh it ends a few degrees above plain optimal sweeps).
        method = "combined"
        criterion = "min-angle" if "min-angle" in names else None
        console.print(
            f"demo: smart Laplacian, then optimal placement ({criterion or 'default criterion'}) "
            "on the worst stars of a perturbed plate with a hole"
        )
    else:
        method, criterion = "smart-laplace", None
        console.print("demo: optimal placement is not available in this build, so the demo falls back on smart-laplace")
    before = _api.quality_mesh(mesh)
    with _progress(console, _api.DEFAULT_SWEEPS, args.quiet, method) as bar:
        out, report = _api.smooth_mesh_into(mesh, False, method=method, criterion=criterion, progress=bar)
    after = _api.quality_mesh(out)
    figure = _Figure([_figure_input("before", mesh, before), _figure_input("after", out, after)], str(figure_path))
    try:
        write_mesh(smoothed, out)
        figure.commit()
    finally:
        figure.discard()
    _print_summary(console, report, before, after, title="perturbed plate: before -> after")
    console.print(f"wrote {smoothed}, {figure_path}")
    return 0
