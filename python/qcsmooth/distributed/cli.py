"""``qcsmooth smooth IN OUT --distributed`` (under ``mpirun -n P``): rank 0 prints, every rank
returns the same exit status."""

from __future__ import annotations

import json
import os
import sys
import time
from typing import Any, Optional

from ..cli import RANK_VARIABLES, launcher_rank  # noqa: F401  (the launchers' rank variables, for callers)
from ..errors import QcsmoothError


def quiet_rank() -> bool:
    """True on the ranks other than 0 of an MPI job (they print nothing): the rank in
    ``MPI.COMM_WORLD`` once MPI runs, the launcher's before (an error found before MPI starts,
    in the command line or in its paths, is printed once too)."""
    mpi = sys.modules.get("mpi4py.MPI")
    try:
        if mpi is not None and mpi.Is_initialized() and not mpi.Is_finalized():
            return bool(mpi.COMM_WORLD.Get_rank() != 0)
    except Exception:  # noqa: BLE001
        pass
    rank = launcher_rank()
    return rank is not None and rank != 0


def _check_pvtu_output(input_path: str, output_path: str, n_ranks: int) -> None:
    """A .pvtu OUTPUT set must not replace a file of the INPUT set (its .pvtu or a piece)."""
    from pathlib import Path

    from ..cli import UsageError
    from ..cli.commands import _check_output_dir, _same_file
    from .pvtu import _piece_name, piece_paths

    out = Path(output_path)
    ins = [Path(input_path)] + (piece_paths(input_path) if Path(input_path).exists() else [])
    outs = [out] + [out.parent / _piece_name(out, r) for r in range(n_ranks)]
    for o in outs:
        for i in ins:
            if _same_file(i, o):
                what = "the input" if i == Path(input_path) else f"the input's piece '{i}'"
                raise UsageError(f"OUTPUT '{output_path}' would overwrite {what}; choose another name")
    _check_output_dir(output_path)


def cmd_smooth_distributed(args: Any) -> int:
    from ..cli import UsageError
    from ..cli.commands import (_check_criterion_applies, _check_figure_path, _check_output, _console, _figure_input,
                                _print_summary, _progress, _write_figure)
    from .run import mpi_comm, smooth_file

    comm = mpi_comm()
    rank = comm.Get_rank()
    t_start = time.perf_counter()
    as_json = bool(getattr(args, "json", False))
    quiet = args.quiet or as_json or rank != 0
    console = _console(quiet)
    if args.criterion is not None and args.method in ("laplace", "smart-laplace"):
        raise UsageError(f"--criterion is used by -m optimal and -m combined, not by -m {args.method} (use --measure)")
    if args.surface_tolerance is not None:
        if args.method in ("laplace", "smart-laplace"):
            raise UsageError(f"--surface-tolerance is used by -m optimal and -m combined, not by -m {args.method}")
        if args.boundary != "slide":
            raise UsageError("--surface-tolerance needs --boundary slide")
    from .run import collective

    with collective(comm):
        if rank == 0:
            pvtu = [str(x).lower().endswith(".pvtu") for x in (args.input, args.output)]
            if any(pvtu) and not all(pvtu):
                raise UsageError("a .pvtu set is smoothed into a .pvtu set: give both INPUT and OUTPUT as .pvtu")
            if not any(pvtu):
                _check_output(args.input, args.output)
            else:
                _check_pvtu_output(args.input, args.output, comm.Get_size())
            if args.report:
                if any(pvtu):
                    raise UsageError("--report needs one mesh file, not a .pvtu set (draw it with `qcsmooth report`)")
                _check_figure_path(args.report)
    def check_kinds(mesh: Any) -> None:
        # (rank 0, the mesh just read: a criterion none of its cells takes is a usage error,
        # as in the single-process CLI)
        from .. import _api
        from .._cells import parse_criterion, split_blocks

        kinds = [k for k, d in split_blocks(mesh.cells).blocks if len(d)]
        criterion = parse_criterion(args.criterion)
        if (args.method or _api.default_method(kinds, criterion)) in ("optimal", "combined"):
            _check_criterion_applies(criterion, kinds)

    # (an MPI launcher forwards rank 0's output through a pipe: progress lines then, not a bar)
    with _progress(console, args.sweeps, quiet, args.method or "smooth", lines=True) as bar:
        result = smooth_file(
            args.input, args.output, method=args.method, measure=args.measure, criterion=args.criterion,
            sweeps=args.sweeps, tol=args.tol, fixed=args.fixed, only_below=args.only_below,
            allow_inverted=args.allow_inverted, boundary=args.boundary, surface_tolerance=args.surface_tolerance,
            progress=bar if rank == 0 else None, threads=getattr(args, "threads", None) or 1, comm=comm,
            joint=getattr(args, "joint", None), on_read=check_kinds,
        )
    if rank != 0:
        return 0
    report = result.report
    written = [str(args.output)]
    if result.mesh_in is None:  # .pvtu: no whole mesh on rank 0
        line = {"input": str(args.input), "output": str(args.output), "ranks": comm.Get_size(),
                "method": report.method, "worst_before": report.worst_before, "worst_after": report.worst_after,
                "sweeps": len(report.sweeps), "stop": report.stop, "seconds_total": time.perf_counter() - t_start}
        if as_json:
            sys.stdout.write(json.dumps(line, indent=2) + "\n")
        else:
            console.print(f"{args.input} -> {args.output} on {comm.Get_size()} ranks: {report.method}, worst "
                          f"{report.worst_before:.4g} -> {report.worst_after:.4g} in {len(report.sweeps)} sweeps")
            console.print(f"wrote {args.output}")
        return 0
    from .. import _api
    from ..cli.summary import run_summary

    before = _api.quality_mesh(result.mesh_in)
    after = _api.quality_mesh(result.mesh_out)
    if args.report:
        _write_figure([_figure_input("before", result.mesh_in, before), _figure_input("after", result.mesh_out, after)],
                      args.report)
        written.append(str(args.report))
    summary = run_summary(report, before, after, input=str(args.input), output=str(args.output), written=written,
                          seconds_total=time.perf_counter() - t_start)
    summary["ranks"] = comm.Get_size()
    if as_json:
        sys.stdout.write(json.dumps(summary, indent=2) + "\n")
        return 0
    _print_summary(console, report, before, after, title=f"{args.input} -> {args.output} ({comm.Get_size()} ranks)",
                   summary=summary)
    console.print(f"wrote {', '.join(written)}")
    return 0


__all__ = ["cmd_smooth_distributed", "quiet_rank", "launcher_rank"]
_ = QcsmoothError
