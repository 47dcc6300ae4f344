"""Smooth the example plate from Python and compare two methods.

Run from the repository root:  python examples/smooth_plate.py [OUT_DIR]
Writes OUT_DIR/plate_<method>.vtu for each method and OUT_DIR/plate_compare.png.
"""

import sys
from pathlib import Path

import qcsmooth
from qcsmooth._api import optimal_available
from qcsmooth.report import FigureInput, plot_report

here = Path(__file__).resolve().parent
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out")
out.mkdir(parents=True, exist_ok=True)

mesh = qcsmooth.read_mesh(here / "perturbed_plate.vtk")
before = qcsmooth.quality_mesh(mesh)
print(f"input: {before.n_cells} triangles, smallest angle {before.stats['min-angle'].min:.2f} deg")

methods = ["smart-laplace"] + (["optimal"] if optimal_available() else [])
items = [FigureInput("input", mesh.points, [("triangle", mesh.cells[0].data)], before)]
for method in methods:
    kw = {"criterion": "min-angle"} if method == "optimal" else {}
    smoothed, report = qcsmooth.smooth_mesh(mesh, method=method, **kw)
    q = qcsmooth.quality_mesh(smoothed)
    s = q.stats["min-angle"]
    print(f"{method:>13}: {len(report.sweeps)} sweeps ({report.stop}), smallest angle {s.min:.2f} deg, "
          f"median {s.p50:.2f} deg, {report.moved} vertices moved")
    qcsmooth.write_mesh(out / f"plate_{method}.vtu", smoothed)
    items.append(FigureInput(method, smoothed.points, [("triangle", smoothed.cells[0].data)], q))

plot_report([items[0], items[-1]], out / "plate_compare.png")
print(f"wrote {out / 'plate_compare.png'}")
