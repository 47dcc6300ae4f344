#!/usr/bin/env python3
"""Benchmark harness: runs the Rust throughput examples (and, when present, the planar and
tetrahedral peer comparisons) and writes BENCHMARKS.md with the machine, the command and the
figures.

Usage: python bench/run.py [--quick] [--out BENCHMARKS.md]

Every figure is a median over repeats measured in this run; ratios are to a baseline measured
in the same run (this machine is shared and noisy, absolute numbers drift). The binaries are the
profile-guided build of `bench/pgo.py` when it can be made (the report then also compares it with
the plain release build), the plain release build otherwise.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import re
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The folder of the benchmark binaries: the plain release build's, or the profile-guided
# build's (bench/pgo.py) when one can be made.
PLAIN = ROOT / "target" / "release" / "examples"
EXAMPLES = PLAIN


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(re.search(r"MemTotal:\s+(\d+)", Path("/proc/meminfo").read_text()).group(1))
        mem = f", {kb / 2**20:.0f} GiB RAM"
    except (OSError, AttributeError):
        pass
    rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
    return f"{cpu}, {os.cpu_count()} cores{mem}; {platform.system()} {platform.release()}; {rustc}; Python {platform.python_version()}"


def pin_to_one_core() -> None:
    """Pins this process (and so the examples it runs) to one allowed core, where the
    platform can: the timings are single-core, and migrations between cores add noise."""
    if hasattr(os, "sched_setaffinity"):
        cores = sorted(os.sched_getaffinity(0))
        if cores:
            os.sched_setaffinity(0, {cores[-1]})


def run_example(name: str, *args: str, folder: Path | None = None) -> dict:
    """Runs a release example (from `folder`, by default EXAMPLES) under /usr/bin/time -v;
    returns its JSON plus peak RSS (MiB)."""
    exe = (folder or EXAMPLES) / name
    cmd = [str(exe), *map(str, args)]
    timer = ["/usr/bin/time", "-v"] if Path("/usr/bin/time").exists() else []
    p = subprocess.run(timer + cmd, capture_output=True, text=True, cwd=ROOT)
    if p.returncode != 0:
        raise SystemExit(f"bench: {' '.join(cmd)} failed:\n{p.stderr}")
    out = json.loads(p.stdout.strip().splitlines()[-1])
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    out["peak_mib"] = int(m.group(1)) / 1024 if m else float("nan")
    return out


def paired(r: dict) -> dict:
    """An optimal run's ratios from its paired baselines (Laplacian sweeps timed right after
    each of its sweeps, see `examples/bench_sweeps.rs`), when it has them."""
    if r.get("paired_ratio") is not None:
        r["ratio"], r["first_ratio"] = r["paired_ratio"], r["paired_first_ratio"]
    return r


def between_baselines(run, laplace, before: dict) -> tuple[dict, dict]:
    """Runs `run()` (an optimal smoothing run) and then the Laplacian baseline `laplace()`.
    `around_ratio` is the run's median sweep over the mean of that baseline and `before`, the
    one measured just before it; its ratios are the paired ones. Returns the run and the new
    baseline (the next run's `before`)."""
    r = run()
    after = laplace()
    lap = 0.5 * (before["median_s"] + after["median_s"])
    r["around_ratio"] = r["median_s"] / lap
    return paired(r), after


def sweep_section(quick: bool) -> list[str]:
    sizes = [10_000, 100_000] if quick else [10_000, 100_000, 1_000_000]
    tet = 30_000 if quick else 110_000
    reps = 5 if quick else 9
    # Optimal runs: one smoothing run of this many sweeps per mesh size (its first sweep starts
    # cold; later sweeps warm-start each vertex from its previous support).
    # The same number of sweeps at every size, so that medians compare across sizes (early
    # sweeps cost more than later ones: supports change more while the mesh improves).
    opt_sweeps = {n: (4 if quick else 12) for n in sizes}
    # Optimal runs are repeated, each between two Laplacian baselines (L O L O L O L): the
    # machine's speed drifts over tens of seconds, so a ratio is taken against the baselines
    # measured right around its run, and the row shows the run with the median ratio.
    # (More runs where they are short.)
    opt_runs = {n: (2 if quick else (5 if n <= 100_000 else 3)) for n in sizes}
    rows = []
    # The median over the runs of the ratio to the baselines around each run, by mesh size.
    around: dict[int, float] = {}
    for kind, ns in (("tri", sizes), ("tet", [tet])):
        for n in ns:
            # The baseline is short (a tenth of a millisecond at 10^4 vertices), so one
            # hiccup of the machine moves a median of a few sweeps: more sweeps on small
            # meshes, and measured both before and after the other methods (the mean of the
            # two medians is the baseline).
            lap_reps = max(reps, 1_000_000 // n)

            def laplace():
                return run_example("bench_sweeps", "laplace", kind, n, lap_reps)

            base = laplace()
            rows.append(base)
            pending = []
            methods = ("smart-laplace", "optimal", "optimal-only-below") if kind == "tri" else ("smart-laplace",)
            for method in methods:
                if method == "optimal":
                    runs = []
                    before = base
                    for _ in range(opt_runs[n]):
                        r, before = between_baselines(
                            lambda: run_example("bench_sweeps", method, kind, n, opt_sweeps[n]), laplace, before
                        )
                        runs.append(r)
                    runs.sort(key=lambda r: r["ratio"])
                    chosen = runs[len(runs) // 2]
                    chosen["ratios"] = [r["ratio"] for r in runs]
                    around[n] = sorted(r["around_ratio"] for r in runs)[len(runs) // 2]
                    chosen["first_ratio"] = sorted(r["first_ratio"] for r in runs)[len(runs) // 2]
                    pending.append(chosen)
                    continue
                try:
                    r = run_example("bench_sweeps", method, kind, n, reps)
                except SystemExit as e:  # a method not available for this kind
                    print(e, file=sys.stderr)
                    continue
                pending.append(paired(r))
            after = laplace()
            base["median_s"] = 0.5 * (base["median_s"] + after["median_s"])
            base["min_s"] = min(base["min_s"], after["min_s"])
            base["updates_per_s"] = base["free"] / base["median_s"]
            base["repeats"] = base["sweeps"] = 2 * lap_reps
            for r in pending:
                if "ratio" not in r:
                    r["ratio"] = r["median_s"] / base["median_s"]
                    if r.get("first_s") is not None:
                        r["first_ratio"] = r["first_s"] / base["median_s"]
                rows.append(r)
    lines = [
        "## Sweep throughput",
        "",
        "Gauss-Seidel sweeps over every free vertex of a randomly perturbed structured mesh "
        "(unit square of triangles, unit cube of Kuhn tetrahedra) on one core (the whole benchmark "
        f"is pinned to one core where the platform allows it). Smart Laplacian: median over {reps} "
        "sweeps. Laplacian, the baseline: the mean of two medians of max(9, 10^6 / vertices) sweeps, "
        "measured before and after the other methods on the same mesh (its `sweeps` column counts "
        "both). `optimal`: an optimal `min-angle` smoothing run "
        "(worst-first schedule and the per-sweep quality evaluation included) of "
        + f"{opt_sweeps[sizes[0]]} sweeps at every size"
        + "; `first sweep` is its first sweep, which starts every vertex cold and includes the run's "
        "setup (the criterion's frozen scales, every cell's badness), `median sweep` the median over "
        "its later sweeps (which warm-start each vertex from the support of its previous solve). "
        + "It is run "
        + " / ".join(str(opt_runs[n]) for n in sizes)
        + " times (by mesh size), each between two further Laplacian baselines. Its ratios are paired: "
        "right after each of its sweeps (outside that sweep's timing) a few Laplacian sweeps of a copy "
        "of the input mesh are timed (at least 5, about 2·10^5 vertex updates), and a sweep's ratio is "
        "to their median; `x Laplace (median)` is the median of the later sweeps' ratios, `x Laplace "
        "(first)` the first sweep's. (This machine's speed can change by a factor of two from one "
        "second to the next; measured next to each other, a sweep and its baseline see the same "
        "state.) The row is the run with the median ratio, and `x Laplace` lists every run's ratio "
        "(the first-sweep ratio is the median of the runs'). "
        "`optimal-only-below` is the same (one run, paired ratios) with `--only-below 30` on a mesh "
        "whose elements are mostly good (one vertex in 97 badly placed); it stops once no star is "
        "below the threshold. `updates/s` counts free vertices per second at the median sweep; "
        "`x Laplace` is otherwise a sweep's time relative to the Laplacian sweep on the same mesh in "
        "this run. Peak memory "
        "is the whole process (mesh generation included). `min angle` is the mesh's minimum angle "
        "(degrees) after an optimal run.",
        "",
        "| method | mesh | vertices | cells | sweeps | first sweep (ms) | median sweep (ms) | updates/s | x Laplace (first) | x Laplace (median) | min angle | peak MiB |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ratio = f"{r['ratio']:.1f}" if "ratio" in r else "1.0"
        if len(r.get("ratios", [])) > 1:
            ratio += " (" + " / ".join(f"{x:.1f}" for x in r["ratios"]) + ")"
        first = f"{r['first_s'] * 1e3:.2f}" if r.get("first_s") is not None else ""
        first_ratio = f"{r['first_ratio']:.1f}" if "first_ratio" in r else ""
        worst = f"{r['worst']:.2f}" if r.get("worst") is not None else ""
        lines.append(
            f"| {r['method']} | {r['kind']} | {r['n_vertices']:,} | {r['n_cells']:,} | {r['sweeps']} | {first} | "
            f"{r['median_s'] * 1e3:.2f} | {r['updates_per_s'] / 1e6:.2f} M | {first_ratio} | {ratio} | {worst} | {r['peak_mib']:.0f} |"
        )
    if around:
        lines += [
            "",
            "The optimal runs' median sweeps against the mean of the two baselines around each run "
            "instead (the median over the runs): "
            + ", ".join(f"{around[n]:.1f}x at {n:,} vertices" for n in sizes if n in around)
            + ".",
        ]
    return lines


def criterion_sweep_section(quick: bool, names: list[str]) -> list[str]:
    """Optimal sweeps of each criterion on one mesh, as ratios to paired Laplacian sweeps."""
    n, sweeps = 10_000, (4 if quick else 6)
    rows = [paired(run_example("bench_sweeps", "optimal", "tri", n, sweeps, name)) for name in names]
    lines = [
        "### Optimal sweeps by criterion",
        "",
        f"An optimal smoothing run of {sweeps} sweeps with each criterion alone on the perturbed "
        f"unit square of {n:,} vertices above, its ratios paired as above. `first sweep` and `median "
        "sweep` as above; "
        "`worst` is the mesh's worst value of the criterion after the run, in its reporting unit "
        "(degrees for angles, multiples of the equilateral triangle's value otherwise). The circle "
        "solver takes the criteria whose pieces are disks and halfplanes, and `max-edge` (on the "
        "squares of its pieces); the others go to the general LP-type driver, and `max-angle`, not "
        "quasi-convex, to local descent.",
        "",
        "| criterion | first sweep (ms) | median sweep (ms) | x Laplace (first) | x Laplace (median) | worst |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        worst = f"{r['worst']:.4g}" if r.get("worst") is not None else ""
        lines.append(
            f"| {r['criterion']} | {r['first_s'] * 1e3:.2f} | {r['median_s'] * 1e3:.2f} | "
            f"{r['first_ratio']:.1f} | {r['ratio']:.1f} | {worst} |"
        )
    return lines


def run_lines(name: str, *args: str, folder: Path | None = None) -> list[dict]:
    exe = (folder or EXAMPLES) / name
    p = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    if p.returncode != 0:
        raise SystemExit(f"bench: {name} failed:\n{p.stderr}")
    return [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]


def placement_section(quick: bool) -> tuple[list[str], list[str]]:
    """The per-vertex placement tables, and the names of every criterion (from its rows)."""
    rows = run_lines("bench_place", 100 if quick else 400)
    names = [r["criterion"] for r in rows if r["bench"] == "criterion"]
    lines = [
        "## Per-vertex optimal placement",
        "",
        "One `place_vertex` call (build the star's program, solve it with the LP-type driver, "
        "verify the certificate on the program solved — the circle families for the criteria "
        "the circle solver takes, the general pieces otherwise —, check the move with exact "
        "predicates) on random star-shaped polygons around one free vertex; median over the "
        "stars. Target for `min-angle` on a 6-triangle star: under 1 microsecond.",
        "",
        "| criterion | triangles in star | median us / vertex |",
        "|---|---:|---:|",
    ]
    for r in rows:
        if r["bench"] in ("star-size", "criterion"):
            lines.append(f"| {r['criterion']} | {r['triangles']} | {r['median_us']:.2f} |")
    parts = {r["part"]: r["median_us"] for r in rows if r["bench"] == "parts"}
    lines += [
        "",
        "### Where a `min-angle` placement's time goes",
        "",
        "The same 6-triangle stars, measured in turn in one run (so the first row differs a little "
        "from the table above): the public call; the sweep driver's entry `place_vertex_in`, "
        "given the star's current worst and reusing one workspace; and that entry without the "
        "independent certificate check, as the sweeps run it (their moves are accepted by the "
        "exact acceptance test alone; the test suite checks the certificates).",
        "",
        "| call | median us / vertex |",
        "|---|---:|",
    ]
    for part, label in (
        ("place_vertex", "`place_vertex` (computes the star's current worst, checks the certificate)"),
        ("place_vertex_in", "`place_vertex_in` (the worst given, the certificate checked)"),
        ("place_vertex_in_unchecked", "`place_vertex_in`, no certificate check (as in a sweep)"),
    ):
        if part in parts:
            lines.append(f"| {label} | {parts[part]:.2f} |")
    lift = [r for r in rows if r["bench"] == "lifting"]
    if lift:
        lines += [
            "",
            "### Exact `max-angle` by the lifting (Theorem 5)",
            "",
            "`place_vertex_in` on random stars of 6 and 12 triangles: the exact placement by the "
            "lifting (search on t with the exact power-cell test; `tests`: mean feasibility tests "
            "per solve) without and with the independent certificate check, and the local descent "
            "it replaces, in the same run.",
            "",
            "| criterion | triangles | method | median us / vertex | tests |",
            "|---|---:|---|---:|---:|",
        ]
        for r in lift:
            lines.append(f"| {r['criterion']} | {r['triangles']} | {r['method']} | {r['median_us']:.2f} | "
                         f"{r['mean_tests']:.1f} |")
    lines += [
        "",
        "### LP-type driver against primal descent",
        "",
        "Raw solves of the same 6-triangle star programs. For the LP-type driver `pivots` are "
        "accepted pivots and `basis computations` the subproblems solved; for the descent "
        "method both count iterations.",
        "",
        "| criterion | solver | median us / solve | mean pivots | mean basis computations |",
        "|---|---|---:|---:|---:|",
    ]
    for r in rows:
        if r["bench"] == "solver":
            lines.append(
                f"| {r['criterion']} | {r['solver']} | {r['median_us']:.2f} | {r['mean_pivots']:.2f} | {r['mean_basis_calls']:.2f} |"
            )
    return lines, names


def spatial_section(quick: bool) -> list[str]:
    """Tetrahedra and 4-simplices: per-vertex placement by criterion, and optimal sweeps on a
    perturbed cube of Kuhn tetrahedra against a Laplacian sweep of the same mesh."""
    rows = run_lines("bench_place_tet", 2 if quick else 5)
    lines = [
        "## Tetrahedra and d-simplices",
        "",
        "### Per-vertex optimal placement",
        "",
        "One placement as a sweep makes it (`place_simplex_vertex_in`: build the star's program, "
        "solve it with the LP-type driver, check the move with exact predicates; certificates "
        "not re-verified) on random star-shaped polyhedra around one free vertex (a perturbed "
        "icosahedron, 20 tets, and its subdivision, 80 tets), on the interior vertices of a "
        "perturbed cube of Kuhn tetrahedra (24 tets each) and of a perturbed Kuhn triangulation "
        "of a 4-cube grid (120 4-simplices each); median over the stars, with the mean accepted "
        "pivots and basis computations (Newton solves of small KKT systems) per solve "
        "(`min-mean-ratio` and `min-volume-length` go to their dedicated solver `qcp::powquad`, "
        "whose pivots count the working sets it adds to and whose basis computations count the "
        "working sets it solves). Target for `min-solid-angle` and `min-mean-ratio` on a 20-tet "
        "star: under 5 us (not met: see the closing notes of the tetrahedra issue for what would "
        "close the gap).",
        "",
        "| criterion | stars | cells per star | median us / vertex | pivots | basis computations |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['criterion']} | {r['stars']} | {r['cells']:.0f} | {r['median_us']:.1f} | "
            f"{r['pivots']:.2f} | {r['basis_calls']:.2f} |"
        )
    slides = run_lines("bench_slide", 2 if quick else 5)
    lines += [
        "",
        "### Boundary slides against interior placements",
        "",
        "One placement with `--boundary slide` (`min-mean-ratio` on a perturbed cube of Kuhn "
        "tetrahedra, `min-angle` on a perturbed square of triangles): an interior vertex against "
        "a facet vertex (sliding in its plane), a feature-edge vertex (along its edge) and a "
        "planar segment vertex (along its side); median over the vertices of each kind, with "
        "their median star size. (Interior planar placements take the dedicated circle solver, "
        "planar segment slides its direct solver on the line, spatial slides the general "
        "driver.) The `bulged` rows: the same meshes with the top side (face) "
        "bulged, a curved boundary vertex there placed under `--surface-tolerance 0.1` from its "
        "input position and from where 3 sweeps put it (tetrahedra: one solve with the quadric "
        "bound in the dedicated solver's working sets; triangles: one or more solves, one "
        "supporting cut of the ellipsoid per extra solve), against the interior vertices of that "
        "mesh, and against its own star placed as an interior vertex's is, without the bound: "
        "`same star, solve` builds and solves that program (no acceptance test), `same star, "
        "placement` adds an interior placement's acceptance test (the program's value at the "
        "vertex's position, every cell's badness with exact validity at the optimum); `x` is the "
        "median of the per-vertex ratios. `warm` (tetrahedra): both placements warm-started from "
        "the support of a first placement of the same star, as a sweep's visit starts from the "
        "vertex's last one.",
        "",
        "| mesh | vertex kind | cells per star | median us / vertex | same star, solve (us) | x | same star, placement (us) | x | warm (us) | same star, warm placement (us) | x |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in slides:
        same = (f"{r['same_star_unbounded_us']:.2f} | {r['median_ratio']:.2f} | "
                f"{r['same_star_placement_us']:.2f} | {r['median_ratio_placement']:.2f}"
                if "same_star_placement_us" in r else " | | | ")
        warm = (f"{r['warm_us']:.2f} | {r['same_star_warm_placement_us']:.2f} | {r['median_ratio_warm']:.2f}"
                if "warm_us" in r else " | | ")
        lines.append(f"| {r['mesh']} | {r['kind']} | {r['cells']:.0f} | {r['median_us']:.2f} | {same} | {warm} |")
    sizes = [10_000] if quick else [10_000, 100_000]
    lines += [
        "",
        "### Optimal sweeps on tetrahedral meshes",
        "",
        "Optimal smoothing runs of 4 sweeps on a perturbed cube of Kuhn tetrahedra (boundary "
        "fixed), one core, each sweep's time paired with Laplacian sweeps of the input measured "
        "right after it (as in the sweep table above); `optimal-only-below` runs "
        "`--only-below 0.5` (mean ratio) on a mesh whose elements are mostly good (one vertex in "
        "97 badly placed). `worst` is the mesh's worst value after the run in the criterion's "
        "unit (mean ratio; solid angle in steradians). Target: within 100x of a Laplacian "
        "sweep for `min-solid-angle` and `min-mean-ratio`, linear in mesh size (the ratio is "
        "not met; the linearity is).",
        "",
        "| method | criterion | vertices | cells | first sweep (s) | median sweep (s) | updates/s | x Laplace (first) | x Laplace (median) | worst |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    runs = [("optimal", n, c) for n in sizes for c in ("min-mean-ratio", "min-solid-angle")]
    runs += [("optimal-only-below", sizes[-1], "min-mean-ratio")]
    for method, n, crit in runs:
        r = paired(run_example("bench_sweeps", method, "tet", n, 4, crit))
        worst = r.get("worst")
        lines.append(
            f"| {method} | {crit} | {r['n_vertices']:,} | {r['n_cells']:,} | {r['first_s']:.3f} | "
            f"{r['median_s']:.3f} | {r['updates_per_s'] / 1e3:.1f} k | {r.get('paired_first_ratio') or float('nan'):.0f} | "
            f"{r.get('paired_ratio') or float('nan'):.0f} | {'' if worst is None else f'{worst:.4f}'} |"
        )
    return lines


def quad_section(quick: bool) -> list[str]:
    """Quad placements (`examples/bench_quad.rs`) and the quad peer tables (bench/peers_quad.py)."""
    rows = run_lines("bench_quad", 100 if quick else 300, 100 if quick else 1000)
    base = next(r for r in rows if r["bench"] == "quad-place" and r.get("triangles") == 6)
    lines = [
        "## Quad meshes",
        "",
        "Per-vertex placement on random 4-quad stars (the sweeps' entry, no certificate check), "
        f"median over the stars, against `min-angle` on random 6-triangle stars in the same run "
        f"({base['median_us']:.2f} us):",
        "",
        "| criterion | us per vertex | ratio to 6-triangle min-angle | solver |",
        "|---|---:|---:|---|",
    ]
    for r in rows:
        if r["bench"] == "quad-place" and "quads" in r:
            lines.append(f"| {r['criterion']} | {r['median_us']:.2f} | {r['ratio_to_tri6']:.2f} | {r['solver']} |")
    for r in rows:
        if r["bench"] == "quad-sweep":
            lines += [
                "",
                f"One `min-angle` optimal sweep of a perturbed quad grid of {r['vertices']:,} vertices: "
                f"{r['optimal_min_angle_s']:.3f} s, {r['ratio']:.0f} times a Laplacian sweep "
                f"({r['laplace_s']:.4f} s); worst angle {r['worst_before_deg']:.2f} -> {r['worst_after_deg']:.2f} degrees.",
            ]
    try:
        import gmsh  # noqa: F401

        import peers_quad
    except ImportError as e:
        return lines + ["", f"Quad peers skipped: {e}."]
    return lines + [""] + peers_quad.table() + [""] + peers_quad.shared_table()


def build_comparison(quick: bool) -> list[str]:
    """The headline figures of the plain and the profile-guided build, measured alternately."""
    sizes = [10_000, 100_000] if quick else [10_000, 100_000, 1_000_000]
    builds = (("plain", PLAIN), ("profile-guided", EXAMPLES))
    sweep: dict[tuple[str, int], list[float]] = {}
    place: dict[str, list[float]] = {}
    for k in range(2 if quick else 3):
        for name, folder in builds if k % 2 == 0 else builds[::-1]:
            for n in sizes:
                if n < 1_000_000 or k < 2:
                    r = run_example("bench_sweeps", "optimal", "tri", n, 4 if quick else 12, folder=folder)
                    sweep.setdefault((name, n), []).append(r["paired_ratio"])
            rows = run_lines("bench_place", 100, folder=folder)
            place.setdefault(name, []).extend(
                r["median_us"] for r in rows if r["bench"] == "star-size" and r["triangles"] == 6
            )

    def cell(v: list[float], digits: int) -> str:
        """The median over the runs, then every run's value."""
        return f"{statistics.median(v):.{digits}f} (" + " / ".join(f"{x:.{digits}f}" for x in v) + ")"

    lines = [
        "## Profile-guided and plain builds",
        "",
        "The figures above are of the profile-guided build (`bench/pgo.py`: the release build "
        "optimised with the profile of `examples/pgo_train.rs`, a workload on inputs of its own, "
        "not the benchmarks'; `make pgo` builds the Python package with a profile of its own, from "
        "`bench/pgo_train.py`). Its results are bit-identical to the plain release build's "
        "(`bench/pgo.py` checks the training workload's results against it). The two builds' headline figures, measured "
        "alternately (the median over the runs; every run's value in brackets): an optimal "
        "`min-angle` run's median later sweep against its paired Laplacian sweeps (both built "
        "the same way), and the per-vertex `min-angle` time on 6-triangle stars (100 stars).",
        "",
        "| figure | plain | profile-guided |",
        "|---|---:|---:|",
    ]
    for n in sizes:
        a, b = sweep[("plain", n)], sweep[("profile-guided", n)]
        lines.append(f"| optimal sweep, {n:,} vertices (x Laplace) | {cell(a, 1)} | {cell(b, 1)} |")
    a, b = place["plain"], place["profile-guided"]
    lines.append(f"| `place_vertex`, min-angle, 6 triangles (us) | {cell(a, 2)} | {cell(b, 2)} |")
    return lines


def _peers_planar(quick: bool) -> list[str]:
    import peers

    return peers.table() + [""] + peers.shared_table()


def _peers3d(quick: bool) -> list[str]:
    import peers3d

    return peers3d.table(quick) + [""] + peers3d.race_table(repeats=1 if quick else 5)


def _curved(quick: bool) -> list[str]:
    import peers3d

    return peers3d.curved_table(quick)


def _threads(quick: bool) -> list[str]:
    import threads

    return threads.section(quick)


#: The sections `--sections` can regenerate on their own.
PARTS = {"peers": _peers_planar, "peers3d": _peers3d, "curved": _curved, "quad": quad_section,
         "threads": _threads}


def rerun_sections(names: list[str], quick: bool, out: Path) -> int:
    """Regenerates the named parts and replaces, in `out`, each `## ` section they produce (a
    heading and everything up to the next `## ` heading); sections new to the file go last.
    The header's note lists the parts regenerated with their command."""
    unknown = [n for n in names if n not in PARTS]
    if unknown:
        raise SystemExit(f"bench: unknown section(s) {', '.join(unknown)} (known: {', '.join(PARTS)})")
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "qcsmooth-core", "--examples"], cwd=ROOT, check=True)
    sys.path.insert(0, str(ROOT / "bench"))
    if "threads" not in names:
        pin_to_one_core()
    text = out.read_text().split("\n")

    def split(lines: list[str]) -> tuple[list[str], list[tuple[str, list[str]]]]:
        head, secs = [], []
        for line in lines:
            if line.startswith("## "):
                secs.append((line, [line]))
            elif secs:
                secs[-1][1].append(line)
            else:
                head.append(line)
        return head, secs

    head, secs = split(text)
    for name in names:
        fresh = PARTS[name](quick)
        for title, body in split(fresh)[1]:
            body = body + ([""] if body[-1] != "" else [])
            for i, (t, _) in enumerate(secs):
                if t == title:
                    secs[i] = (t, body)
                    break
            else:
                secs.append((title, body))
    cmd = "python bench/run.py --sections " + ",".join(names)
    note = f"Regenerated by `{cmd}` on {_dt.date.today().isoformat()}: " + ", ".join(names) + "."
    head = [line for line in head if not line.startswith("Regenerated by `python bench/run.py --sections " + ",".join(names) + "`")]
    i = next((k for k, line in enumerate(head) if line.startswith("Machine:")), len(head))
    head[i:i] = [note, ""]
    body = head + [line for _, b in secs for line in b]
    tmp = out.with_suffix(".md.tmp")
    tmp.write_text("\n".join(body))
    os.replace(tmp, out)
    print("\n".join(line for n in names for line in []) or f"bench: updated {out} ({', '.join(names)})")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller meshes, fewer repeats")
    ap.add_argument("--out", default=str(ROOT / "BENCHMARKS.md"))
    ap.add_argument("--sections", help="regenerate only these sections (comma-separated: " + ", ".join(PARTS)
                    + ") and put them in place of their headings in the existing --out file")
    args = ap.parse_args(argv)
    if args.sections:
        return rerun_sections(args.sections.split(","), args.quick, Path(args.out))
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "qcsmooth-core", "--examples"], cwd=ROOT, check=True)
    global EXAMPLES
    sys.path.insert(0, str(ROOT / "bench"))
    import pgo

    try:
        EXAMPLES = pgo.examples()
        build = (
            "the core's release build, profile-guided (`bench/pgo.py`, see the last section), "
            f"with `{pgo.profdata()}`"
        )
    except pgo.Unavailable as e:
        build = f"the core's plain release build (no profile-guided build: {e})"
    pin_to_one_core()
    sweeps = sweep_section(args.quick)
    placement, names = placement_section(args.quick)
    sections = [sweeps + [""] + criterion_sweep_section(args.quick, names), placement, spatial_section(args.quick)]
    try:
        import gmsh  # noqa: F401

        import peers
    except ImportError as e:  # gmsh or the built package missing: say so in the report
        sections.append(["## Minimum angle against peers", "", f"Skipped: {e}."])
    else:
        sections.append(peers.table() + [""] + peers.shared_table())
    import peers3d  # meshes whose generator (gmsh, tetgen) is missing are left out

    sections.append(peers3d.table(args.quick) + [""] + peers3d.race_table(repeats=1 if args.quick else 5))
    sections.append(peers3d.curved_table(args.quick))
    import local3d  # the criteria that are not quasi-convex: oracle, real meshes, time

    sections.append(local3d.section(args.quick))
    sections.append(quad_section(args.quick))
    if EXAMPLES != PLAIN:
        sections.append(build_comparison(args.quick))
    cmd = "make bench" + ("  (python bench/run.py --quick)" if args.quick else "")
    head = [
        "# Benchmarks",
        "",
        f"Produced by `{cmd}` on {_dt.date.today().isoformat()}.",
        "",
        f"Machine: {machine()}.",
        "",
        f"Build: {build}.",
        "",
        "This machine is shared and noisy: figures are medians, and the ratios to a baseline "
        "measured in the same run are what to compare across runs.",
        "",
    ]
    body = head + [line for s in sections for line in s + [""]]
    tmp = Path(args.out).with_suffix(".md.tmp")
    tmp.write_text("\n".join(body))
    os.replace(tmp, args.out)
    print("\n".join(body))
    return 0


if __name__ == "__main__":
    sys.exit(main())
