#!/usr/bin/env python3
"""Distributed smoothing on this machine (loopback MPI): strong and weak scaling on 1 to 4
ranks, the bytes each rank exchanges per sweep, the loopback latency and bandwidth, and a
model of the time per sweep for 10^9 cells on 1,000 ranks built from those figures. Prints a
Markdown section for BENCHMARKS.md.

Usage: python bench/distributed.py [--quick] [--ranks 1,2,3,4] [--repeats 3] [--out FILE]

Each configuration runs ``qcsmooth.distributed.smooth_file`` under ``mpiexec -n P`` (the
environment's, from the mpi extra); the time per sweep is the median over the sweeps of the
slowest rank's wall time between sweep ends (the setup on rank 0, reading, cutting and
scattering, and the writing are timed apart). This machine has 2 cores: beyond 2 ranks they
share cores, so the strong-scaling speed-up there measures the overhead, not a gain.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
BIN = Path(sys.executable).parent


def grid_tri(n: int, perturb: float = 0.2, seed: int = 1):
    xs = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(xs, xs, indexing="xy")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    rng = np.random.default_rng(seed)
    inner = (pts[:, 0] > 0) & (pts[:, 0] < 1) & (pts[:, 1] > 0) & (pts[:, 1] < 1)
    pts[inner] += (rng.random((inner.sum(), 2)) - 0.5) * 2 * perturb / n
    j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (j * (n + 1) + i).ravel()
    b, c, d = a + 1, a + n + 2, a + n + 1
    odd = ((i + j) % 2).ravel().astype(bool)
    t1 = np.where(odd[:, None], np.c_[a, b, c], np.c_[a, b, d])
    t2 = np.where(odd[:, None], np.c_[a, c, d], np.c_[b, c, d])
    return pts, np.vstack([t1, t2]).astype(np.int64)


def tet_cube(n: int, perturb: float = 0.15, seed: int = 3):
    """n^3 cubes, 6 Kuhn tets each, interior perturbed."""
    import itertools

    xs = np.linspace(0.0, 1.0, n + 1)
    pts = np.array(list(itertools.product(xs, xs, xs)))[:, ::-1].copy()
    rng = np.random.default_rng(seed)
    inner = np.all((pts > 0) & (pts < 1), axis=1)
    pts[inner] += (rng.random((inner.sum(), 3)) - 0.5) * 2 * perturb / n
    vid = lambda i, j, k: (k * (n + 1) + j) * (n + 1) + i  # noqa: E731
    tets = []
    for k in range(n):
        for j in range(n):
            for i in range(n):
                c = [vid(i + (q & 1), j + ((q >> 1) & 1), k + ((q >> 2) & 1)) for q in range(8)]
                for perm in itertools.permutations(range(3)):
                    path = [0]
                    for ax in perm:
                        path.append(path[-1] | (1 << ax))
                    t = [c[q] for q in path]
                    p = pts[t]
                    if np.linalg.det(p[1:] - p[0]) < 0:
                        t[1], t[2] = t[2], t[1]
                    tets.append(t)
    return pts, np.array(tets, dtype=np.int64)


# --- worker (under mpiexec) -------------------------------------------------------------------

def worker(cfg_path: str) -> None:
    from mpi4py import MPI

    from qcsmooth.distributed import smooth_file

    cfg = json.loads(Path(cfg_path).read_text())
    comm = MPI.COMM_WORLD
    if cfg.get("pingpong"):
        pingpong(comm)
        return
    # (joint=0: the sweeps alone are measured.)
    res = smooth_file(cfg["input"], cfg["output"], method=cfg["method"], sweeps=cfg["sweeps"], tol=0.0, comm=comm,
                      joint=0)
    info = dict(log=res.sweep_log, n_local=res.n_local, n_owned=res.n_owned, bytes=res.bytes_sent,
                calls=res.calls, setup=res.seconds_setup, run=res.seconds_run, n_colours=res.n_colours)
    allinfo = comm.gather(info, root=0)
    if comm.Get_rank() == 0:
        print("RESULT " + json.dumps(allinfo), flush=True)


def pingpong(comm) -> None:
    rank = comm.Get_rank()
    out = {}
    for size in (8, 8 * 1024, 1024 * 1024):
        buf = np.zeros(size // 8)
        reps = 2000 if size < 10000 else 50
        comm.Barrier()
        t0 = MPI_time()
        for _ in range(reps):
            if rank == 0:
                comm.Send(buf, dest=1)
                comm.Recv(buf, source=1)
            elif rank == 1:
                comm.Recv(buf, source=0)
                comm.Send(buf, dest=0)
        out[size] = (MPI_time() - t0) / (2 * reps)
    a = np.zeros(2)
    comm.Barrier()
    t0 = MPI_time()
    for _ in range(2000):
        comm.Allreduce(np.ones(2), a)
    out["allreduce"] = (MPI_time() - t0) / 2000
    if rank == 0:
        print("RESULT " + json.dumps({str(k): v for k, v in out.items()}), flush=True)


def MPI_time() -> float:
    from mpi4py import MPI

    return MPI.Wtime()


# --- driver -----------------------------------------------------------------------------------

def run(n_ranks: int, cfg: dict, tmp: Path) -> list:
    path = tmp / f"cfg-{os.getpid()}.json"
    path.write_text(json.dumps(cfg))
    mpiexec = str(BIN / "mpiexec") if (BIN / "mpiexec").exists() else "mpiexec"
    r = subprocess.run([mpiexec, "-n", str(n_ranks), sys.executable, __file__, "--worker", str(path)],
                       capture_output=True, text=True, timeout=3600)
    if r.returncode != 0:
        raise SystemExit(f"mpiexec -n {n_ranks} failed: {r.stderr.strip()[-2000:]}")
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


def per_sweep(ranks: list) -> tuple:
    """(median seconds per sweep of the slowest rank, median exchange bytes per sweep of the
    busiest rank, mean of those bytes over the ranks)."""
    logs = [r["log"] for r in ranks]
    k = min(len(lg) for lg in logs)
    times = [max(lg[i][0] - (lg[i - 1][0] if i else 0.0) for lg in logs) for i in range(1, k)]
    bytes_ = [[lg[i][1] - lg[i - 1][1] for i in range(1, k)] for lg in logs]
    busiest = statistics.median(max(b[i] for b in bytes_) for i in range(k - 1)) if k > 1 else 0
    mean = statistics.mean(statistics.median(b) for b in bytes_) if k > 1 else 0
    lg = logs[0]
    ex = statistics.median(lg[i][2] - lg[i - 1][2] for i in range(1, k)) if k > 1 else 0
    red = statistics.median(lg[i][3] - lg[i - 1][3] for i in range(1, k)) if k > 1 else 0
    return statistics.median(times), busiest, mean, ex, red


def measure(n_ranks: int, cfg: dict, tmp: Path, repeats: int) -> dict:
    runs = [run(n_ranks, cfg, tmp) for _ in range(repeats)]
    sweeps = [per_sweep(r) for r in runs]
    return dict(t=statistics.median(s[0] for s in sweeps), bytes_max=statistics.median(s[1] for s in sweeps),
                bytes_mean=statistics.median(s[2] for s in sweeps), exchanges=sweeps[0][3], reductions=sweeps[0][4],
                setup=statistics.median(r[0]["setup"] for r in runs),
                owned=[x["n_owned"] for x in runs[0]], local=[x["n_local"] for x in runs[0]],
                colours=runs[0][0]["n_colours"])


def write_mesh(tmp: Path, name: str, pts, cells, kind: str) -> str:
    import meshio

    p = tmp / f"{name}.vtu"
    if pts.shape[1] == 2:  # VTK points have three coordinates
        pts = np.column_stack([pts, np.zeros(len(pts))])
    meshio.write(p, meshio.Mesh(pts, [(kind, cells)]))
    return str(p)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worker")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--ranks", default="1,2,3,4")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    if args.worker:
        worker(args.worker)
        return
    ranks = [int(x) for x in args.ranks.split(",")]
    reps = 1 if args.quick else args.repeats
    n_strong = 100 if args.quick else 200
    n_weak = 60 if args.quick else 110
    sweeps = 4 if args.quick else 5
    lines = []
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        pp = run(2, {"pingpong": True}, tmp)
        lat, bw = pp["8"], (1024 * 1024) / pp[str(1024 * 1024)]
        red = pp["allreduce"]
        rows = {}
        pts, t = grid_tri(n_strong)
        src = write_mesh(tmp, "strong", pts, t, "triangle")
        n_cells = len(t)
        for method in ("laplace", "optimal"):
            for p in ranks:
                rows[("strong", method, p)] = measure(p, dict(input=src, output=str(tmp / "o.vtu"), method=method,
                                                              sweeps=sweeps), tmp, reps)
        weak_cells = {}
        for p in ranks:
            n = int(round(n_weak * np.sqrt(p)))
            pts, t = grid_tri(n)
            weak_cells[p] = len(t)
            src = write_mesh(tmp, f"weak{p}", pts, t, "triangle")
            rows[("weak", "optimal", p)] = measure(p, dict(input=src, output=str(tmp / "o.vtu"), method="optimal",
                                                           sweeps=sweeps), tmp, reps)
        nt = 8 if args.quick else 12
        pts, t = tet_cube(nt)
        src = write_mesh(tmp, "tets", pts, t, "tetra")
        tet_cells = len(t)
        for p in ranks:
            rows[("tets", "optimal", p)] = measure(p, dict(input=src, output=str(tmp / "o.vtu"), method="optimal",
                                                           sweeps=sweeps), tmp, reps)
    cmd = "python bench/distributed.py" + (" --quick" if args.quick else "")
    lines.append("## Distributed sweeps (MPI on loopback)\n")
    lines.append(f"`{cmd}` (MPICH from the mpi extra, {reps} run(s) per row, medians; this machine has 2 cores, "
                 "so 3 and 4 ranks share them). Time per sweep: the slowest rank's wall time between sweep ends; "
                 "bytes: positions sent to neighbour ranks per sweep (float64 rows, all colours), the busiest rank "
                 "and the mean over ranks. Loopback: latency %.1f µs (8-byte ping-pong), bandwidth %.2f GB/s "
                 "(1 MiB messages), a 2-value allreduce on 2 ranks %.1f µs. Load average (1 min) %.1f at the start, "
                 "%.1f at the end: above 2, other work shared the cores and the speed-ups understate.\n"
                 % (lat * 1e6, bw / 1e9, red * 1e6, load0, os.getloadavg()[0]))

    def table(title, key, method, cells_of):
        base = rows[(key, method, ranks[0])]["t"]
        out = [f"**{title}**\n", "| ranks | cells | owned vertices per rank | colours | s / sweep | speed-up | "
               "bytes / sweep (busiest rank) | bytes / sweep (mean) | exchanges + reductions / sweep |",
               "|---|---|---|---|---|---|---|---|---|"]
        for p in ranks:
            r = rows[(key, method, p)]
            out.append(f"| {p} | {cells_of(p)} | {min(r['owned'])}-{max(r['owned'])} | {r['colours']} | {r['t']:.3f} | "
                       f"{base / r['t']:.2f} | {int(r['bytes_max'])} | {int(r['bytes_mean'])} | "
                       f"{r['exchanges']:.0f} + {r['reductions']:.0f} |")
        return "\n".join(out) + "\n"

    lines.append(table(f"Strong scaling, planar triangles ({n_cells} cells), laplace", "strong", "laplace",
                       lambda p: n_cells))
    lines.append(table(f"Strong scaling, planar triangles ({n_cells} cells), optimal (min-angle)", "strong",
                       "optimal", lambda p: n_cells))
    lines.append(table("Weak scaling, planar triangles (~%d cells per rank), optimal" % weak_cells[ranks[0]],
                       "weak", "optimal", lambda p: weak_cells[p]))
    lines.append(table(f"Strong scaling, tetrahedra ({tet_cells} cells), optimal (min-mean-ratio)", "tets", "optimal",
                       lambda p: tet_cells))
    # The model: compute per cell from one rank, messages per colour, interface bytes.
    t1 = rows[("tets", "optimal", ranks[0])]["t"] / tet_cells
    t1p = rows[("strong", "optimal", ranks[0])]["t"] / n_cells
    p2 = max(ranks)
    b = rows[("tets", "optimal", p2)]["bytes_max"]
    cells_per = tet_cells / p2
    colours = rows[("tets", "optimal", p2)]["colours"]
    per_rank = 1e9 / 1000
    b_model = b * (per_rank / cells_per) ** (2 / 3)
    neighbours = 14  # a METIS part of a 3D mesh touches ~10-20 others
    t_comp = t1 * per_rank
    n_ex = rows[("tets", "optimal", p2)]["exchanges"]
    n_red = rows[("tets", "optimal", p2)]["reductions"]
    t_msg = n_ex * neighbours * lat + b_model / bw
    t_red = n_red * red * 10  # log2(1000) ~ 10 steps where the 2-rank allreduce takes one
    lines.append(
        "**Model: 10^9 tetrahedra on 1,000 ranks** (10^6 cells per rank, one rank per core). Compute: "
        f"{t1 * 1e6:.2f} µs per tetrahedron per optimal sweep on one rank here ({t1p * 1e6:.2f} µs per triangle), so "
        f"{t_comp:.1f} s per sweep. Exchange: {p2} ranks here send {int(b)} bytes per sweep from the busiest rank "
        f"for {cells_per:.0f} cells; interfaces grow as (cells per rank)^(2/3), so {b_model / 1e6:.1f} MB per sweep "
        f"per rank at 10^6 cells, in {n_ex:.0f} exchanges per sweep ({colours} colours) to ~{neighbours} "
        f"neighbours each: with this loopback's latency and bandwidth {t_msg * 1e3:.1f} ms per sweep (a network "
        f"of 1-2 µs and 10 GB/s is of the same order), plus {n_red:.0f} reductions per sweep at "
        f"{red * 1e6:.0f} µs times log2 P: {t_red * 1e3:.1f} ms. "
        f"Time per sweep: about {t_comp + t_msg + t_red:.1f} s, compute-bound (communication "
        f"{100 * (t_msg + t_red) / (t_comp + t_msg + t_red):.2f}%), as long as the parts are balanced; the load "
        "imbalance of the worst-first rankings (the combined method's head) is the term to watch.\n")
    text = "\n".join(lines)
    if args.out:
        Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
