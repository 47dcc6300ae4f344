"""The local (not quasi-convex) tetrahedral criteria: how far from the global optimum, what
they reach on real meshes, and what a placement costs (a section of bench/run.py; run alone
with `python bench/local3d.py [--quick]`, which prints the markdown).

(a) Oracle table: on random star-shaped polyhedra (the stars of tests/test_oracles_spatial.py),
    the share of stars where qcsmooth's placement reaches the best value of a dense multi-start
    oracle (kernel sampling plus Nelder-Mead from the best samples, tests/test_oracles_local.py)
    within 1e-6 relative, and the worst shortfall.
(b) Real-mesh table: the minimum dihedral angle after `min-dihedral` and `min-sine-dihedral`
    smoothing (optimal and combined) against the best quasi-convex criterion, Laplacian,
    smart Laplacian, gmsh Relocate3D and mmg3d moving vertices only, boundary fixed, on the
    comparison meshes of bench/peers3d.py.
(c) Per-vertex time of `min-dihedral` and `min-sine-dihedral` on 20-tet stars
    (examples/bench_place_tet.rs), against `min-solid-angle` measured in the same run.
(d) `--only sweeps`: the sweep time of each local criterion on a perturbed cube of 110,592
    vertices, one thread, over a Laplacian sweep of the same mesh timed next to it
    (examples/bench_sweeps.rs's paired ratios). Not part of `section()`: about ten minutes.
(e) `--only weber`: the per-vertex time of `min-total-edge-length` on 6- and 12-triangle
    and 20-tet stars against `min-angle` / `min-mean-ratio` on the same stars
    (examples/bench_weber.rs).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LOCAL = ["min-dihedral", "min-sine-dihedral", "max-dihedral", "min-radius-ratio"]
QC = ["min-mean-ratio", "min-solid-angle", "min-volume-length"]


def oracle_rows(n_stars: int) -> list[dict]:
    sys.path.insert(0, str(ROOT / "tests"))
    import test_oracles_local as o

    rows = []
    for crit in o.LOCAL:
        reached, worst, t0 = 0, 0.0, time.perf_counter()
        for k in range(n_stars):
            t_before, t, best, valid = o.compare(crit, k)
            assert valid and t <= t_before, (crit, k)
            short = (t - best) / abs(best)
            worst = max(worst, short)
            reached += short <= 1e-6
        rows.append({"criterion": crit, "stars": n_stars, "reached": reached, "worst": worst,
                     "seconds": time.perf_counter() - t0})
    return rows


def oracle_table(n_stars: int) -> list[str]:
    rows = oracle_rows(n_stars)
    lines = [
        "### Local criteria against a dense multi-start oracle",
        "",
        f"{n_stars} random star-shaped polyhedra per criterion (8 to 40 tets; the generator of "
        "`tests/test_oracles_spatial.py`, its three kinds in turn), one free vertex each. qcsmooth's "
        "placement (`place_vertex`: the multi-start local method of `criteria::spatial::local`) "
        "against the best value of an oracle re-implementing each badness with numpy: 4,000 "
        "samples of the shrunk kernel, then Nelder-Mead from the best five. `reached` counts the "
        "stars where qcsmooth is within 1e-6 (relative) of the oracle's best or better; the "
        "shortfall is (qcsmooth - oracle) / oracle, negative when qcsmooth is better. Every "
        "placement was valid and never worse than the input.",
        "",
        "| criterion | stars | reached the oracle's best | share | worst shortfall |",
        "|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['criterion']} | {r['stars']} | {r['reached']} | {r['reached'] / r['stars']:.0%} | "
                     f"{r['worst']:.2e} |")
    return lines


def mesh_rows(quick: bool) -> list[dict]:
    sys.path.insert(0, str(ROOT / "bench"))
    import peers3d

    cases = [c for c in peers3d.CASES if not (quick and c[2] is None)]
    skip = ("mmg3d-optim-surface", "optimal-slide", "combined-slide", "laplace-numpy")
    rows = []
    for name, kind, h in cases:
        try:
            case = peers3d.make_case(name, kind, h, amount=0.2, seed=1)
        except ImportError:
            continue
        if case is None:
            continue
        rows += peers3d.run_case(case, criteria=QC + ["min-dihedral", "min-sine-dihedral"], skip=skip, repeats=1)
    return rows


def mesh_table(quick: bool) -> list[str]:
    rows = mesh_rows(quick)
    lines = [
        "### Minimum dihedral angle after local-criterion smoothing",
        "",
        "The comparison meshes of the tetrahedral peers table (interior vertices perturbed, "
        "boundary held, 20 sweeps), minimum dihedral angle (degrees, numpy) after each smoother; "
        "`best quasi-convex` is the highest of the optimal and combined rows of `min-mean-ratio`, "
        "`min-solid-angle` and `min-volume-length`. One run each (time: wall seconds of the CLI "
        "process, file I/O included).",
        "",
        "| mesh | tets | input | Laplace | smart Laplace | gmsh Relocate3D | mmg3d move-only | best quasi-convex | optimal min-dihedral | combined min-dihedral | optimal min-sine-dihedral | combined min-sine-dihedral |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    by_mesh: dict[str, dict[str, dict]] = {}
    for r in rows:
        by_mesh.setdefault(r["mesh"], {})[r["method"]] = r

    def cell(r):
        if r is None:
            return "n/a"
        if r.get("error"):
            return "n/a"
        t = r.get("time_s", float("nan"))
        return f"{r['min_dihedral']:.2f}" + ("" if np.isnan(t) else f" ({t:.1f} s)")

    for mesh, m in by_mesh.items():
        qc = [m.get(f"{meth} {c}") for meth in ("optimal", "combined") for c in QC]
        qc = [r for r in qc if r and not r.get("error")]
        best = max(qc, key=lambda r: r["min_dihedral"], default=None)
        best_cell = "n/a" if best is None else f"{best['min_dihedral']:.2f} ({best['method']})"
        tets = next(iter(m.values()))["tets"]
        lines.append(
            f"| {mesh} | {tets:,} | {cell(m.get('input'))} | {cell(m.get('laplace'))} | {cell(m.get('smart-laplace'))} | "
            f"{cell(m.get('gmsh-Relocate3D'))} | {cell(m.get('mmg3d-optim'))} | {best_cell} | "
            f"{cell(m.get('optimal min-dihedral'))} | {cell(m.get('combined min-dihedral'))} | "
            f"{cell(m.get('optimal min-sine-dihedral'))} | {cell(m.get('combined min-sine-dihedral'))} |"
        )
    caps = {mesh: next(iter(m.values())).get("cap_dihedral") for mesh, m in by_mesh.items()}
    lines += ["", "Caps (the minimum dihedral of the tets whose four vertices are all fixed, which no "
              "smoother with a fixed boundary can exceed): "
              + "; ".join(f"{k} {v:.2f}" for k, v in caps.items() if v is not None and v == v) + "."]
    return lines


def timing_table(repeats: int, profile: str = "release") -> list[str]:
    exe = ROOT / "target" / profile / "examples" / "bench_place_tet"
    subprocess.run(["cargo", "build", "--profile", profile, "-q", "-p", "qcsmooth-core", "--example", "bench_place_tet"],
                   cwd=ROOT, check=True)
    out = subprocess.run([str(exe), str(repeats), "min-mean-ratio", "min-solid-angle", "min-dihedral", "min-sine-dihedral"],
                         capture_output=True, text=True, check=True).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    rows = [r for r in rows if r["stars"] != "kuhn4-120"]
    base = {r["stars"]: r["median_us"] for r in rows if r["criterion"] == "min-mean-ratio"}
    lines = [
        "### Per-vertex time of the local criteria",
        "",
        "`examples/bench_place_tet.rs` (one placement as a sweep makes it, surrogate solve and "
        "every descent included), median over the stars, against `min-mean-ratio` (the "
        "surrogate, a global LP-type solve) measured in the same run"
        + ("" if profile == "release" else f" (cargo profile `{profile}`)")
        + ". Target for `min-dihedral` and `min-sine-dihedral` on 20-tet stars: under 25 us.",
        "",
        "| criterion | stars | median us / vertex | x min-mean-ratio |",
        "|---|---|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['criterion']} | {r['stars']} | {r['median_us']:.1f} | {r['median_us'] / base[r['stars']]:.1f} |")
    return lines


def _example(name: str, args: list[str], profile: str, env: dict | None = None) -> list[dict]:
    import os

    subprocess.run(["cargo", "build", "--profile", profile, "-q", "-p", "qcsmooth-core", "--example", name],
                   cwd=ROOT, check=True)
    out = subprocess.run([str(ROOT / "target" / profile / "examples" / name), *args], capture_output=True, text=True,
                         check=True, env={**os.environ, **(env or {})}).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def sweep_table(n_vertices: int = 110592, repeats: int = 3, profile: str = "release") -> list[str]:
    lines = [
        "### Sweep time of the local criteria",
        "",
        f"`examples/bench_sweeps.rs optimal tet {n_vertices} {repeats} CRITERION` with `QCSMOOTH_THREADS=1`: "
        "one smoothing run on a perturbed cube of Kuhn tets, the median of the sweeps after the first, "
        "and each sweep over the median of a few Laplacian sweeps of the same mesh timed right after it "
        "(`paired_ratio`: the median of the later sweeps' ratios; `first`: the first sweep's, setup included).",
        "",
        "| criterion | vertices | free | s / sweep | vertex updates / s | x Laplacian (first) | x Laplacian (later) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for crit in LOCAL:
        (r,) = _example("bench_sweeps", ["optimal", "tet", str(n_vertices), str(repeats), crit], profile,
                        {"QCSMOOTH_THREADS": "1"})
        lines.append(f"| {crit} | {r['n_vertices']:,} | {r['free']:,} | {r['median_s']:.2f} | {r['updates_per_s']:,.0f} | "
                     f"{r['paired_first_ratio']:.0f} | {r['paired_ratio']:.0f} |")
    return lines


def weber_table(repeats: int = 10, profile: str = "release") -> list[str]:
    rows = _example("bench_weber", [str(repeats)], profile)
    lines = [
        "### Per-vertex time of min-total-edge-length",
        "",
        "`examples/bench_weber.rs`: `place_weber_vertex` (the kernel-constrained Weber problem, a barrier "
        "method) against the optimal placement of `min-angle` (triangles) or `min-mean-ratio` (tets) on "
        "the same stars in the same run, medians over the stars.",
        "",
        "| stars | min-total-edge-length us / vertex | baseline | baseline us / vertex | ratio |",
        "|---|---:|---|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['stars']} | {r['median_us']:.1f} | {r['baseline']} | {r['baseline_us']:.1f} | {r['ratio']:.1f} |")
    return lines


def section(quick: bool = False) -> list[str]:
    lines = ["## Local criteria (not quasi-convex)", ""]
    lines += oracle_table(6 if quick else 20) + [""]
    lines += timing_table(2 if quick else 5) + [""]
    lines += mesh_table(quick)
    return lines


def main(argv=None) -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=["oracle", "timing", "meshes", "sweeps", "weber"])
    ap.add_argument("--profile", default="release", help="cargo profile of the timing example")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.only == "oracle":
        lines = oracle_table(6 if args.quick else 20)
    elif args.only == "timing":
        lines = timing_table(2 if args.quick else 5, args.profile)
    elif args.only == "meshes":
        lines = mesh_table(args.quick)
    elif args.only == "sweeps":
        lines = sweep_table(profile=args.profile)
    elif args.only == "weber":
        lines = weber_table(profile=args.profile)
    else:
        lines = section(args.quick)
    print("\n".join(lines))
    print(f"\n({time.perf_counter() - t0:.0f} s in all)", file=sys.stderr)


if __name__ == "__main__":
    main()
