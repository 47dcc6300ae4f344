"""Threads: the coloured sweeps on 1 and 2 threads, and against the serial Gauss–Seidel
driver they replaced (same machine, same run, runs interleaved).

    python bench/threads.py [--baseline-rev REV] [--previous-rev REV] [--quick] [--wait-idle PCT]

Runs `examples/bench_sweeps optimal KIND N SWEEPS` (one optimal smoothing run, its later
sweeps' median time and the worst value after the run) with QCSMOOTH_THREADS=1 and =2, and,
with --baseline-rev, the same example built from that revision (the serial driver) in a
worktree of its own under target/bench-baseline; with --previous-rev, also an earlier revision
of the coloured sweeps on 1 and 2 threads (before and after a change, in the same run). Each
configuration runs REPEATS times, in turn, and the medians are compared. With --wait-idle, each run starts only once the machine's
cores have been idle for at least PCT percent of two seconds (on a shared machine a run
beside a compile measures the compile). Prints a Markdown section for BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "target" / "release" / "examples"


def build_baseline(rev: str) -> Path:
    """The bench_sweeps example of revision `rev`, built in a worktree of its own."""
    wt = ROOT / "target" / "bench-baseline" / rev
    if not wt.exists():
        subprocess.run(["git", "worktree", "add", "--detach", "-f", str(wt), rev], cwd=ROOT, check=True,
                       capture_output=True)
    env = dict(os.environ, CARGO_TARGET_DIR=str(ROOT / "target" / "bench-baseline" / "target"))
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "qcsmooth-core", "--example", "bench_sweeps"],
                   cwd=wt, env=env, check=True)
    return ROOT / "target" / "bench-baseline" / "target" / "release" / "examples" / "bench_sweeps"


def idle_percent(seconds: float) -> float:
    """The share of the cores' time spent idle over the next `seconds` (/proc/stat)."""
    def read() -> tuple[int, int]:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:9]]
        return sum(v), v[3] + v[4]
    t1, i1 = read()
    time.sleep(seconds)
    t2, i2 = read()
    return 100.0 * (i2 - i1) / max(1, t2 - t1)


LOADS: list[float] = []


def busy_ticks() -> tuple[int, int]:
    """(busy, total) clock ticks of every core so far (/proc/stat)."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    return sum(v) - v[3] - v[4], sum(v)


def run(exe: Path, threads: int, *args: str, wait_idle: float | None = None) -> dict:
    """One run; with `wait_idle`, started on idle cores and repeated while other processes
    took more than a tenth of the cores' time during it."""
    env = dict(os.environ, QCSMOOTH_THREADS=str(threads))
    while True:
        if wait_idle is not None:
            while idle_percent(2.0) < wait_idle:
                pass
        with open("/proc/loadavg") as f:
            load = float(f.read().split()[0])
        b0, t0 = busy_ticks()
        own0 = os.times()
        p = subprocess.run([str(exe), *args], capture_output=True, text=True, env=env, cwd=ROOT)
        own1 = os.times()
        b1, t1 = busy_ticks()
        if p.returncode != 0:
            raise SystemExit(f"threads bench: {exe} {' '.join(args)} failed:\n{p.stderr}")
        tick = os.sysconf("SC_CLK_TCK")
        own = (own1.children_user + own1.children_system - own0.children_user - own0.children_system) * tick
        others = max(0.0, (b1 - b0) - own) / max(1, t1 - t0)
        if wait_idle is None or others <= 0.1:
            break
        print(f"# rerun: other processes took {100 * others:.0f}% of the cores", file=sys.stderr)
    LOADS.append(load)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-rev", help="revision of the serial driver to compare with")
    ap.add_argument("--baseline-bin", help="its bench_sweeps example, already built")
    ap.add_argument("--previous-rev", help="an earlier revision of the coloured sweeps to compare with")
    ap.add_argument("--previous-bin", help="its bench_sweeps example, already built")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--wait-idle", type=float, metavar="PCT",
                    help="start each run once the cores are this idle; repeat runs that others disturbed")
    ap.add_argument("--kinds", nargs="+", choices=["tri", "tet"], help="only these meshes")
    a = ap.parse_args(argv)
    print("\n".join(section(a.quick, a.repeats, a.baseline_rev, a.baseline_bin, a.wait_idle, a.kinds,
                            a.previous_rev, a.previous_bin)))
    return 0


def section(quick: bool = False, repeats: int = 3, baseline_rev: str | None = None,
            baseline_bin: str | None = None, wait_idle: float | None = None,
            kinds: list[str] | None = None, previous_rev: str | None = None,
            previous_bin: str | None = None) -> list[str]:
    """The Markdown section (see the module docs)."""
    a = argparse.Namespace(quick=quick, repeats=repeats, baseline_rev=baseline_rev, baseline_bin=baseline_bin,
                           wait_idle=wait_idle, kinds=kinds, previous_rev=previous_rev, previous_bin=previous_bin)
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "qcsmooth-core", "--example", "bench_sweeps"],
                   cwd=ROOT, check=True)
    new = EXAMPLES / "bench_sweeps"
    old = Path(a.baseline_bin) if a.baseline_bin else build_baseline(a.baseline_rev) if a.baseline_rev else None
    prev = Path(a.previous_bin) if a.previous_bin else build_baseline(a.previous_rev) if a.previous_rev else None
    prev_name = f"coloured at {a.previous_rev}" if a.previous_rev else "coloured before"
    cases = [("tri", 100_000, 8), ("tet", 30_000, 6)] if a.quick else \
        [("tri", 10_000, 12), ("tri", 1_000_000, 8), ("tet", 110_592, 6)]
    if a.kinds:
        cases = [c for c in cases if c[0] in a.kinds]
    rows = []
    for kind, n, sweeps in cases:
        configs = [("coloured, 1 thread", new, 1), ("coloured, 2 threads", new, 2)]
        if prev is not None:
            configs[:0] = [(f"{prev_name}, 1 thread", prev, 1), (f"{prev_name}, 2 threads", prev, 2)]
        if old is not None:
            configs.insert(0, ("serial (before colouring)", old, 1))
        res: dict[str, list[dict]] = {name: [] for name, _, _ in configs}
        for rep in range(a.repeats):
            # The order rotates from repeat to repeat (and runs backwards on odd ones), so that
            # no configuration always runs first or last: the machine's speed drifts over a
            # rotation, which would otherwise bias the ratios by position.
            order = configs[rep % len(configs):] + configs[:rep % len(configs)]
            for name, exe, t in (order if rep % 2 == 0 else order[::-1]):
                res[name].append(run(exe, t, "optimal", kind, str(n), str(sweeps), wait_idle=wait_idle))
        med = {name: statistics.median(r["median_s"] for r in rs) for name, rs in res.items()}
        for name, _, _ in configs:
            r0 = res[name][0]
            # Relative to the one-thread run of the same build (the serial driver: to the
            # current build's).
            base1 = med[name.replace("2 threads", "1 thread")] if name.startswith(prev_name) else \
                med["coloured, 1 thread"]
            rows.append((kind, r0["n_vertices"], r0["n_cells"], sweeps, name, med[name] * 1e3,
                         base1 / med[name], r0["worst"], r0["criterion"]))
        print(f"# {kind} {n}: " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in med.items()), file=sys.stderr)
    lines = [
        "## Threads",
        "",
        f"Load average {min(LOADS):.1f} to {max(LOADS):.1f} at the starts of the runs"
        + (f" (each run started once the cores were {wait_idle:g}% idle over two seconds, and was repeated "
           "when other processes took more than 10% of the cores' time during it)." if wait_idle else "."),
        "",
        "One optimal smoothing run (`min-angle` on triangles, `min-mean-ratio` on tetrahedra; the perturbed "
        "unit square and cube of the sweep benchmark) per configuration, each repeated "
        f"{a.repeats} times in turn (the order rotated and reversed from repeat to repeat); `median sweep` is the median over the repeats of each run's median "
        "later sweep. `speed-up` is relative to the coloured sweeps on one thread in the same run (of "
        "the same build for the earlier coloured build's rows); "
        "`worst` is the mesh's worst value after the run (the minimum angle in degrees on triangles, the "
        "smallest mean ratio on tetrahedra: higher is better for both). The coloured output is the same for every thread count "
        "(tests/smooth_threads.rs). Command: `python bench/threads.py"
        + (" --quick" if a.quick else "")
        + (f" --baseline-rev {a.baseline_rev}" if a.baseline_rev else " --baseline-bin BIN" if a.baseline_bin else "")
        + (f" --previous-rev {a.previous_rev}" if a.previous_rev else " --previous-bin PREV" if a.previous_bin else "")
        + (f" --repeats {a.repeats}" if a.repeats != 3 else "")
        + (f" --wait-idle {a.wait_idle:g}" if a.wait_idle else "")
        + (f" --kinds {' '.join(a.kinds)}" if a.kinds else "")
        + "`" + (" (BIN: `examples/bench_sweeps` built before the colouring)" if a.baseline_bin else "")
        + (" (PREV: the same example built from an earlier revision of the coloured sweeps)" if a.previous_bin else "")
        + ".",
        "",
        "| mesh | vertices | cells | sweeps | driver | median sweep (ms) | speed-up | worst |",
        "|---|---:|---:|---:|---|---:|---:|---:|",
    ]
    for kind, nv, nc, sw, name, ms, sp, worst, crit in rows:
        lines.append(f"| {kind} | {nv:,} | {nc:,} | {sw} | {name} | {ms:.2f} | {sp:.2f} | {worst:.4g} |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
